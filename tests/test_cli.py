"""The pavnav command line: outputs, exit codes (0 ok, 2 bad input, 1 no route) and no tracebacks."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, mapping

from nfz import validate_route
from nfz.cli import main
from nfz.io import read_geojson


def write_zones(path, zones):
    """zones: (name, shapely geometry, properties) triples, written as a GeoJSON FeatureCollection."""
    feats = [
        {"type": "Feature", "properties": {"name": name, **props}, "geometry": mapping(geom)}
        for name, geom, props in zones
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return str(path)


@pytest.fixture
def small_map(tmp_path):
    """West of Greenwich (negative longitudes), a box on the straight line and a high TMA."""
    return write_zones(
        tmp_path / "small.geojson",
        [
            (
                "park",
                shapely.box(-0.30, 51.45, -0.25, 51.52),
                {"type": "R", "lower": "SFC", "upper": "1400 FT MSL"},
            ),
            ("tma", shapely.box(-0.6, 51.3, 0.2, 51.4), {"type": "TMA", "lower": "2500 ft", "upper": "FL95"}),
        ],
    )


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


def test_plan_writes_route_and_map(small_map, tmp_path, capsys):
    out_path, png = tmp_path / "route.geojson", tmp_path / "route.png"
    code, out, err = run(
        capsys, "plan", small_map, "--from", "-0.35,51.48", "--to", "-0.20,51.48", "--margin", "100",
        "-o", str(out_path), "--plot", str(png),
    )  # fmt: skip
    assert code == 0, err
    assert len(out.strip().splitlines()) == 1 and out.startswith("visibility: ")
    feature = json.loads(out_path.read_text())
    assert feature["geometry"]["type"] == "LineString" and feature["properties"]["planner"] == "visibility"
    coords = np.array(feature["geometry"]["coordinates"])
    assert coords[0].tolist() == [-0.35, 51.48] and coords[-1].tolist() == [-0.2, 51.48]
    assert f"{feature['properties']['length_m'] / 1e3:.2f} km" in out
    assert f"{feature['properties']['waypoints']} waypoints" in out
    assert feature["properties"]["points"] == len(coords) >= feature["properties"]["waypoints"]
    assert validate_route(coords, read_geojson(small_map)) == []
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_altitude_ground_and_restrictions(small_map, capsys):
    base = ["plan", small_map, "--from", "-0.35,51.35", "--to", "-0.20,51.35"]  # inside the TMA's footprint
    code, _, err = run(capsys, *base, "--altitude", "120")
    assert code == 2 and "lies inside zone 'tma'" in err and "give --ground" in err
    code, out, _ = run(capsys, *base, "--altitude", "120", "--ground", "0,200")
    assert code == 0 and "1 obstacles of 2 zones" in out  # 2500 ft floor is above 200 + 120 m
    code, out, _ = run(capsys, *base, "--restrictions", "R")
    assert code == 0


def test_plan_time_filter(tmp_path, capsys):
    ed269 = {
        "features": [
            {
                "identifier": "WEEKEND",
                "restriction": "PROHIBITED",
                "applicability": [{"permanent": "NO", "schedule": [{"day": ["SAT", "SUN"]}]}],
                "geometry": [
                    {
                        "uomDimensions": "M",
                        "lowerLimit": 0,
                        "lowerVerticalReference": "AGL",
                        "upperLimit": 120,
                        "upperVerticalReference": "AGL",
                        "horizontalProjection": {"type": "Circle", "center": [6.6, 46.5], "radius": 2000},
                    }
                ],
            }
        ]
    }
    path = tmp_path / "zones.ed269.json"
    path.write_text(json.dumps(ed269))
    base = ["plan", str(path), "--from", "6.55,46.5", "--to", "6.65,46.5", "--margin", "0", "-o"]
    lengths = {}
    for day in ("2026-12-12T17:00Z", "2026-12-14T17:00Z"):  # a Saturday, a Monday
        out_path = tmp_path / f"{day[:10]}.geojson"
        code, _, err = run(capsys, *base, str(out_path), "--time", day)
        assert code == 0, err
        lengths[day] = json.loads(out_path.read_text())["properties"]["length_m"]
    assert lengths["2026-12-12T17:00Z"] > lengths["2026-12-14T17:00Z"] + 100


def test_no_route_exits_1(tmp_path, capsys):
    annulus = shapely.difference(shapely.Point(6.6, 46.5).buffer(0.1), shapely.Point(6.6, 46.5).buffer(0.05))
    halves = [
        (name, annulus.intersection(shapely.box(6.4, y0, 6.8, y1)), {})
        for y0, y1, name in [(46.3, 46.5, "south"), (46.5, 46.7, "north")]
    ]
    path = write_zones(tmp_path / "ring.geojson", halves)
    code, out, err = run(capsys, "plan", path, "--from", "6.3,46.5", "--to", "6.6,46.5", "--margin", "0")
    assert code == 1 and out == "" and err.startswith("pavnav: no route: no route inside the")


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--from", "west", "--to", "6.2,46.6"], "--from"),
        (["--from", "6.9,95", "--to", "6.2,46.6"], r"\|lat\| <= 90"),
        (["--from", "6.9,46.4", "--to", "6.2,46.6", "--altitude", "high"], "--altitude"),
        (["--from", "6.9,46.4", "--to", "6.2,46.6", "--time", "teatime"], "--time"),
        (["--from", "6.9,46.4", "--to", "6.2,46.6", "--margin", "-5"], "margin"),
        (["--from", "6.9,46.4", "--to", "50.0,10.0", "--allow-outside"], "max_radius"),
        (["--from", "-0.27,51.48", "--to", "-0.2,51.48"], r"--from \(-0.27, 51.48\) lies inside zone 'park'"),
        (["--from", "-0.2,51.48", "--to", "-0.27,51.48"], r"--to \(-0.27, 51.48\) lies inside zone 'park'"),
    ],
)
def test_bad_input_exits_2(small_map, capsys, args, match):
    code, out, err = run(capsys, "plan", small_map, *args)
    assert code == 2 and out == ""
    assert err.splitlines()[-1].startswith("pavnav: error: ")  # after a warning (--allow-outside)
    assert re.search(match, err), err


@pytest.mark.parametrize(
    ("args", "match"),
    [
        # matplotlib appended ".png" to these and the summary named a map that was not there
        (["--plot", "TMP"], r"--plot must be a file name, but '.*' is a directory"),
        (["--plot", "TMP/map"], r"--plot must name an image file ending in one of \[.*'\.png'"),
        (["-o", "TMP"], r"-o/--output must be a file name"),
        (
            ["-o", "TMP/absent/route.geojson"],
            r"-o/--output '.*route.geojson': the folder '.*absent' does not",
        ),
        (["-o", "TMP/small.geojson"], r"-o/--output '.*small.geojson' is the zone file itself"),
        (["--margin", "-1"], r"--margin must be a non-negative number of metres, but found -1.0"),
        (["--margin", "nan"], r"--margin must be"),
        (["--region", "0.001"], r"--region must be more than half the distance, 5.2 km, but found 0.001"),
        # a mistyped type left every zone out, and the route went straight through them with exit 0
        (
            ["--restrictions", "RR"],
            r"--restrictions 'RR': no zone in the file has these types; .*\['R', 'TMA'\]",
        ),
        (["--restrictions", ","], r"--restrictions must name at least one type"),
    ],
)
def test_bad_outputs_and_filters_exit_2_before_planning(small_map, tmp_path, capsys, args, match):
    args = [a.replace("TMP", str(tmp_path)) for a in args]
    code, out, err = run(capsys, "plan", small_map, "--from", "-0.35,51.48", "--to", "-0.20,51.48", *args)
    assert code == 2 and out == "" and re.search(match, err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.geojson"]  # nothing written


def test_unmatched_restriction_type_is_noted(small_map, capsys):
    code, out, err = run(
        capsys, "plan", small_map, "--from", "-0.35,51.48", "--to", "-0.20,51.48", "--restrictions", "R,RR"
    )
    assert code == 0 and "no zone in the file has restriction type ['RR']" in err and "1 obstacles" in out


def test_bad_files_exit_2(tmp_path, capsys):
    cut = tmp_path / "cut.geojson"
    cut.write_text('{"type": "FeatureCollection", "features": [\n{"type": "Feature", ')
    code, _, err = run(capsys, "plan", str(cut), "--from", "0,0", "--to", "0.1,0")
    assert code == 2 and "cut.geojson, line 2: malformed JSON" in err
    code, _, err = run(capsys, "zones", str(tmp_path / "absent.txt"))
    assert code == 2 and "no such file" in err
    openair = tmp_path / "x.txt"
    openair.write_text("AC R\nAN X\nZZ 1\n")
    code, _, err = run(capsys, "zones", str(openair))
    assert code == 2 and "line 3: unknown record 'ZZ'" in err
    bow = write_zones(
        tmp_path / "bow.geojson", [("bow", shapely.Polygon([(0, 0), (0.1, 0.1), (0.1, 0), (0, 0.1)]), {})]
    )
    code, _, err = run(capsys, "plan", bow, "--from", "-1,0", "--to", "1,0")
    assert code == 2 and "Self-intersection" in err and "--invalid repair" in err
    code, _, err = run(
        capsys, "plan", bow, "--from", "-1,0", "--to", "1,0", "--invalid", "repair", "--allow-outside"
    )
    assert code == 0 and "1 invalid zones repaired" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "SMALL", "--from", "0,0"],  # no --to
        ["plan", "SMALL", "--from", "0,0", "--to", "1,1", "--planner", "a*"],
        ["plan", "SMALL", "--from", "0,0", "--to", "1,1", "--invalid", "ignore"],
        ["fly"],
        [],
    ],
)
def test_argparse_errors_exit_2(small_map, capsys, argv):
    with pytest.raises(SystemExit) as info:
        main([small_map if a == "SMALL" else a for a in argv])
    assert info.value.code == 2 and "usage: pavnav" in capsys.readouterr().err


def test_zones_summary(tmp_path, capsys):
    path = tmp_path / "mixed.geojson"
    feats = [
        ("a", shapely.box(6.0, 46.0, 6.1, 46.1), {"type": "R", "lower": "GND", "upper": "1000 ft"}),
        ("b", shapely.box(6.2, 46.0, 6.3, 46.1), {"type": "R", "lower": "2000 ft", "upper": "3000 ft"}),
        ("c", shapely.Polygon([(7, 47), (7.1, 47.1), (7.1, 47), (7, 47.1)]), {"type": "TMA"}),
        ("c", shapely.box(7.0, 46.0, 7.1, 46.1), {"type": "TMA"}),  # same name, valid: counted apart
    ]
    write_zones(path, feats)
    data = json.loads(path.read_text())
    data["features"].append(
        {"type": "Feature", "properties": {"name": "mast"}, "geometry": mapping(shapely.Point(6, 46))}
    )
    path.write_text(json.dumps(data))
    code, out, _ = run(capsys, "zones", str(path))
    assert code == 0
    lines = out.splitlines()
    assert lines[0].endswith("geojson, 4 zones")
    assert lines[2].split() == ["R", "2", "1", "0"] and lines[3].split() == ["TMA", "2", "0", "1"]
    assert lines[4].split() == ["total", "4", "1", "1"]
    assert lines[5] == "bbox: lon 6.0000 .. 7.1000, lat 46.0000 .. 47.1000"
    assert "repaired: Self-intersection" in out and "mast" in out and "not-an-area" in out


def test_real_london_route(shared_data, tmp_path, capsys):
    out_path = tmp_path / "london.geojson"
    code, out, err = run(
        capsys, "plan", str(shared_data / "uk_london_nats_eaip_20221229.geojson"),
        "--from", "-0.5100,51.4340", "--to", "0.0810,51.5360", "--altitude", "120", "-o", str(out_path),
    )  # fmt: skip
    assert code == 0, err
    coords = np.array(json.loads(out_path.read_text())["geometry"]["coordinates"])
    assert np.all(coords[:, 2] == 120.0)  # the altitude is the Z of every position (issue 14)
    zones = read_geojson(shared_data / "uk_london_nats_eaip_20221229.geojson")
    assert validate_route(coords[:, :2], zones) == []
    assert "39 obstacles of 39 zones" in out


def test_module_and_entry_point(small_map):
    done = subprocess.run([sys.executable, "-m", "nfz", "zones", small_map], capture_output=True, text=True)
    assert done.returncode == 0 and "2 zones" in done.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "nfz", "zones", small_map + ".nope"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and "no such file" in bad.stderr
    exe = shutil.which("pavnav", path=str(Path(sys.executable).parent)) or shutil.which("pavnav")
    if exe is None:
        pytest.skip("the pavnav entry point is not installed (pip install -e .)")
    listed = subprocess.run([exe, "planners"], capture_output=True, text=True)
    assert listed.returncode == 0 and "visibility" in listed.stdout


def test_map_draws_zones_split_at_180_beside_the_route(tmp_path, capsys, monkeypatch):
    """The route's longitudes are unwrapped (180.2); the zone's west half at -180 was drawn off the map."""
    import matplotlib.axes

    drawn = []
    fill = matplotlib.axes.Axes.fill
    monkeypatch.setattr(
        matplotlib.axes.Axes, "fill", lambda ax, x, y, **kw: drawn.append(x) or fill(ax, x, y, **kw)
    )
    split = shapely.MultiPolygon([shapely.box(179.9, 0.0, 180.0, 0.1), shapely.box(-180.0, 0.0, -179.9, 0.1)])
    path = write_zones(tmp_path / "split.geojson", [("split", split, {})])
    png = tmp_path / "map.png"
    code, _, err = run(
        capsys, "plan", path, "--from", "179.8,0.05", "--to", "-179.8,0.05", "--plot", str(png)
    )
    assert code == 0 and png.is_file(), err
    assert len(drawn) == 2 and all(179.8 < float(np.min(x)) and float(np.max(x)) < 180.2 for x in drawn)


# ---------------------------------------------------------------------------------------------------
# Zones with altitudes (issue 11, item 1): `POLYGON Z` was flown through with exit 0


def _band_wkt(n, altitudes):
    """The issue's band 0-2 E, 50-50.05 N as WKT POLYGON Z with n vertices."""
    xy = {
        4: [(0, 50), (2, 50), (2, 50.05), (0, 50.05)],
        5: [(0, 50), (2, 50), (2, 50.05), (1, 50.05), (0, 50.05)],
        6: [(0, 50), (1, 50), (2, 50), (2, 50.05), (1, 50.05), (0, 50.05)],
    }[n]
    alt = [1000.0] * n if altitudes == "1000" else np.linspace(0, 100, n).tolist()
    ring = [*zip(xy, alt, strict=True), (xy[0], alt[0])]
    return xy, "POLYGON Z ((" + ", ".join(f"{x} {y} {a}" for (x, y), a in ring) + "))"


@pytest.mark.parametrize(
    ("n", "altitudes", "fmt"),
    [
        (4, "1000", "wkt"),
        (5, "0-100", "wkt"),
        (4, "0-100", "wkt"),
        (6, "0-100", "wkt"),
        (5, "0-100", "geojson"),
    ],
)
def test_zones_with_altitudes_are_avoided(tmp_path, capsys, n, altitudes, fmt):
    """Exit 0 with a route 118 km inside the zone (4 vertices, alt 1000), an IndexError (5 vertices, alt
    0-100) or a reshape ValueError (4, 6): now the route keeps the margin, checked in UTM 31N."""
    from pyproj import Transformer

    xy, wkt = _band_wkt(n, altitudes)
    if fmt == "wkt":
        path = tmp_path / "z.wkt"
        path.write_text(wkt + "\n")
    else:
        path = write_zones(tmp_path / "z.geojson", [("band", shapely.from_wkt(wkt), {})])
    out_path = tmp_path / "route.geojson"
    code, _, err = run(
        capsys, "plan", str(path), "--from", "-0.3,49.999", "--to", "2.3,49.999", "--margin", "150",
        "-o", str(out_path),
    )  # fmt: skip
    assert code == 0, err
    utm = Transformer.from_crs("EPSG:4326", "EPSG:32631", always_xy=True)
    to_utm = lambda c: np.column_stack(utm.transform(c[:, 0], c[:, 1]))  # noqa: E731
    route = shapely.transform(LineString(json.loads(out_path.read_text())["geometry"]["coordinates"]), to_utm)
    zone = shapely.transform(shapely.segmentize(shapely.Polygon(xy), 0.005), to_utm)
    assert shapely.intersection(route, zone).length == 0.0
    assert shapely.distance(route, zone) >= 150.0 * (1 - 1e-3)


def test_a_route_failing_the_independent_check_exits_1_and_is_not_written(
    small_map, tmp_path, capsys, monkeypatch
):
    """A projection fault (zones projected 20 km south) makes the planner fly through the park; the
    second line of defence refuses the route."""
    from nfz.geo import LocalFrame

    project = LocalFrame.project
    monkeypatch.setattr(
        LocalFrame, "project", lambda self, g: shapely.affinity.translate(project(self, g), 0.0, -20_000.0)
    )
    out_path = tmp_path / "route.geojson"
    code, out, err = run(
        capsys, "plan", small_map, "--from", "-0.35,51.48", "--to", "-0.2,51.48", "-o", str(out_path)
    )
    assert code == 1 and out == "" and not out_path.exists()
    assert err.startswith("pavnav: error: no safe route: the route enters zone 'park' by ")
