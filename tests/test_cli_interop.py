"""The command line's interoperability and habits (issue 14): --version, -v/-q, `-` for stdin/stdout,
route export formats, altitude units, --seed, and the map's labels, margin and scale bar."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import mapping

from nfz import Zone, check_lonlat_route, plan_lonlat
from nfz._climap import annotate_map
from nfz.cli import main

ROOT = Path(__file__).resolve().parents[1]
FROM, TO = ["--from", "-0.35,51.48"], ["--to", "-0.20,51.48"]


@pytest.fixture
def small_map(tmp_path):
    """A restricted park on the straight line (SFC - 1400 ft MSL) and a high TMA (2500 ft - FL95)."""
    feats = [
        {
            "type": "Feature",
            "properties": {"name": name, **props},
            "geometry": mapping(geom),
        }
        for name, geom, props in [
            (
                "park",
                shapely.box(-0.30, 51.45, -0.25, 51.52),
                {"type": "R", "lower": "SFC", "upper": "1400 FT MSL"},
            ),
            ("tma", shapely.box(-0.6, 51.3, 0.2, 51.4), {"type": "TMA", "lower": "2500 ft", "upper": "FL95"}),
        ]
    ]
    path = tmp_path / "small.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return str(path)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


def test_version_is_the_installed_distributions(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out == f"pavnav {metadata.version('pavnav')}"
    assert out == f"pavnav {tomllib.loads((ROOT / 'pyproject.toml').read_text())['project']['version']}"


def test_quiet_prints_nothing_and_verbose_says_more(small_map, capsys):
    code, out, err = run(capsys, "plan", small_map, *FROM, *TO, "-q")
    assert code == 0 and out == "" and err == ""
    code, out, err = run(capsys, "plan", small_map, *FROM, *TO)
    assert code == 0 and out.startswith("visibility: ") and "info:" not in err
    code, out, err = run(capsys, "plan", small_map, *FROM, *TO, "-v")
    assert code == 0 and "pavnav: info: read 2 zones (geojson)" in err and "pavnav: info: planned" in err
    assert "debug:" not in err
    code, out, err = run(capsys, "plan", small_map, *FROM, *TO, "-vv")
    assert "pavnav: debug: plan_lonlat: region" in err
    code, out, err = run(capsys, "plan", small_map, *FROM, "--to", "-0.27,51.48", "-q")
    assert code == 2 and out == "" and "lies inside zone 'park'" in err  # errors still print


def test_library_is_silent_by_default():
    """A warning of the library (a seeded OMPL run cut by its time limit) reaches no stream unless the
    application configures logging: the `nfz` logger has a NullHandler."""
    code = (
        "import nfz; nfz.plan((0, 0), (12, 0), [[(2, -3), (4, -3), (4, 3), (2, 3)]], planner='ompl-rrtstar', "
        "options={'seed': 1, 'iterations': 10**9, 'time_limit': 0.05}); print('ok')"
    )
    pytest.importorskip("ompl", reason="the optional `ompl` extra is not installed")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env)
    assert done.returncode == 0 and done.stdout == "ok\n" and done.stderr == ""


def test_stdin_zones_and_stdout_route(small_map):
    """`-` reads the zones from stdin (format from the content) and writes the route to stdout, the
    summary going to stderr so that stdout is only GeoJSON."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-m", "nfz", "plan", "-", *FROM, *TO, "--margin", "100", "-o", "-"],
        input=Path(small_map).read_bytes(), capture_output=True, timeout=120, env=env,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    route = json.loads(done.stdout)
    coords = np.array(route["geometry"]["coordinates"])
    assert route["properties"]["zones_file"] == "-"
    assert b"-> stdout" in done.stderr
    check_lonlat_route(coords, [Zone(shapely.box(-0.30, 51.45, -0.25, 51.52).buffer(0.0009))])  # ~100 m
    zones = subprocess.run(
        [sys.executable, "-m", "nfz", "zones", "-"],
        input=Path(small_map).read_bytes(), capture_output=True, text=False, timeout=60, env=env,
    )  # fmt: skip
    assert zones.returncode == 0 and zones.stdout.startswith(b"<stdin>: geojson, 2 zones")


def test_route_formats_from_the_suffix_or_the_flag(small_map, tmp_path, capsys):
    for name in ("r.gpx", "r.kml", "r.json"):
        code, out, err = run(capsys, "plan", small_map, *FROM, *TO, "-o", str(tmp_path / name))
        assert code == 0, err
    gpx = ET.parse(tmp_path / "r.gpx").getroot()
    assert gpx.tag == "{http://www.topografix.com/GPX/1/1}gpx" and len(gpx) == 3  # metadata, rte, trk
    assert ET.parse(tmp_path / "r.kml").getroot().tag == "{http://www.opengis.net/kml/2.2}kml"
    assert json.loads((tmp_path / "r.json").read_text())["type"] == "Feature"
    code, _, err = run(
        capsys, "plan", small_map, *FROM, *TO, "-o", str(tmp_path / "r.txt"), "--output-format", "kml"
    )
    assert code == 0 and ET.parse(tmp_path / "r.txt").getroot().tag.endswith("kml")
    code, out, err = run(capsys, "plan", small_map, *FROM, *TO, "-o", str(tmp_path / "r.csv"))
    assert code == 2 and "-o/--output '" in err and "must end in .geojson, .json, .gpx or .kml" in err
    assert not (tmp_path / "r.csv").exists() and out == ""


def test_turns_both_and_precision(small_map, tmp_path, capsys):
    path = tmp_path / "r.geojson"
    code, _, err = run(
        capsys, "plan", small_map, *FROM, *TO, "-o", str(path), "--route-geometry", "both", "--precision", "5"
    )
    assert code == 0, err
    doc = json.loads(path.read_text())
    assert doc["type"] == "FeatureCollection"
    line, *turns = doc["features"]
    dense = np.array(line["geometry"]["coordinates"])
    assert np.all(np.abs(dense * 1e5 - np.round(dense * 1e5)) < 1e-6)
    assert len(turns) == line["properties"]["waypoints"] >= 3
    assert turns[0]["geometry"]["coordinates"] == [-0.35, 51.48]
    code, _, err = run(capsys, "plan", small_map, *FROM, *TO, "-o", str(path), "--precision", "16")
    assert code == 2 and "--precision must be 0 to 15 decimals, but found 16" in err


@pytest.mark.parametrize(
    ("value", "extra", "metres", "ref", "obstacles"),
    [
        ("120", [], 120.0, "AGL", 2),  # no --ground: both zones' AMSL limits may apply
        ("400ft", [], 121.92, "AGL", 2),
        ("120m AMSL", [], 120.0, "AMSL", 1),  # below the TMA's floor (762 m)
        ("FL65", [], 1981.2, "AMSL", 1),  # above the park (427 m), inside the TMA
        ("100m,400ft", ["--altitude-ref", "AMSL"], [100.0, 121.92], "AMSL", 1),
        ("1500 ft", ["--altitude-ref", "AMSL"], 457.2, "AMSL", 0),  # above the park, below the TMA
    ],
)
def test_altitude_units(small_map, tmp_path, capsys, value, extra, metres, ref, obstacles):
    path = tmp_path / "r.geojson"
    code, out, err = run(capsys, "plan", small_map, *FROM, *TO, "--altitude", value, *extra, "-o", str(path))
    assert code == 0, err
    props = json.loads(path.read_text())["properties"]
    assert props["altitude_m"] == metres and props["altitude_ref"] == ref
    assert f", {obstacles} obstacles of 2 zones" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--altitude", "400yd"],
            r"--altitude must be a height such as 120, 120m, 400ft or FL65.*but found '400yd'",
        ),
        (["--altitude", "high"], r"--altitude must be a height .* but found 'high'"),
        (["--altitude", "FL65 AGL"], r"--altitude: a flight level is not above ground, but found 'FL65 AGL'"),
        (
            ["--altitude", "FL65", "--altitude-ref", "AGL"],
            r"--altitude 'FL65' \(with --altitude-ref AGL\) names",
        ),
        (["--altitude", "120m AGL,FL70"], r"names more than one reference: \['AGL', 'AMSL'\]"),
        (
            ["--altitude", "400ft,100m"],
            r"--altitude must be LOW,HIGH with LOW <= HIGH, but found '400ft,100m'",
        ),
        (["--altitude", "1,2,3"], r"--altitude must be a height or LOW,HIGH, but found '1,2,3'"),
        (["--ground", "FL10"], r"--ground must be a height such as 420, 420m or 1380ft, but found 'FL10'"),
        (["--ground", "400m AGL"], r"--ground must be metres AMSL"),
        (["--altitude", "nan"], r"--altitude must be a height"),
        # below the ground was accepted (every AGL zone floor then lay above the flight)
        (["--altitude", "-5"], r"--altitude must be at or above the ground when AGL .*, but found '-5'"),
        (["--altitude", "-10ft,100"], r"--altitude must be at or above the ground when AGL"),
    ],
)
def test_bad_altitudes_are_usage_errors(small_map, capsys, argv, message):
    code, out, err = run(capsys, "plan", small_map, *FROM, *TO, *argv)
    assert code == 2 and out == ""
    assert re.search(message, err), err


def test_seed_makes_ompl_runs_reproducible(small_map, tmp_path, capsys):
    pytest.importorskip("ompl", reason="the optional `ompl` extra is not installed")
    paths = [tmp_path / f"run{k}.geojson" for k in range(2)]
    for path in paths:
        code, _, err = run(
            capsys, "plan", small_map, *FROM, *TO, "--planner", "ompl-rrtstar", "--seed", "5",
            "--iterations", "150", "-o", str(path),
        )  # fmt: skip
        assert code == 0, err
    assert paths[0].read_bytes() == paths[1].read_bytes()
    code, _, err = run(capsys, "plan", small_map, *FROM, *TO, "--planner", "ompl-prmstar", "--seed", "5")
    assert code == 2 and "cannot make ompl-prmstar reproducible" in err
    code, _, err = run(capsys, "plan", small_map, *FROM, *TO, "--planner", "ompl-rrtstar", "--seed", "0")
    assert code == 2 and "--seed must be a positive integer, but found 0" in err
    code, _, err = run(capsys, "plan", small_map, *FROM, *TO, "--seed", "5")
    assert code == 0 and "apply to the OMPL planners only" in err


def test_map_labels_zones_draws_margin_and_scale_bar(small_map, tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    figures = []
    save = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(
        matplotlib.figure.Figure, "savefig", lambda f, *a, **k: figures.append(f) or save(f, *a, **k)
    )
    png = tmp_path / "map.png"
    code, _, err = run(capsys, "plan", small_map, *FROM, *TO, "--margin", "100", "--plot", str(png))
    assert code == 0 and png.is_file(), err
    (ax,) = figures[0].axes
    texts = [t.get_text() for t in ax.texts]
    assert "park" in texts  # the zone beside the route is named
    assert any(t.endswith((" km", " m")) and t.split()[0].replace(".", "").isdigit() for t in texts)  # scale
    assert any(line.get_label() == "margin 100 m" for line in ax.lines)


def test_annotate_map_scale_bar_length_is_true(capsys):
    """The scale bar's two ends are as far apart on WGS84 as its label says."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from pyproj import Geod

    box = Zone(shapely.box(6.60, 46.50, 6.62, 46.52), name="box")
    route = plan_lonlat((6.59, 46.51), (6.63, 46.51), [box], margin=100)
    fig, ax = plt.subplots()
    ax.set_xlim(6.55, 6.67)
    ax.set_ylim(46.47, 46.55)
    annotate_map(ax, route, [box])
    label = next(t for t in ax.texts if t.get_text().endswith("km") or t.get_text().endswith(" m"))
    metres = float(label.get_text().split()[0]) * (1000 if label.get_text().endswith("km") else 1)
    bar = max(ax.lines, key=lambda line: line.get_linewidth())
    (x0, x1), (y0, y1) = bar.get_xdata(), bar.get_ydata()
    assert abs(Geod(ellps="WGS84").inv(x0, y0, x1, y1)[2] - metres) < 1e-6 * metres
    assert [t.get_text() for t in ax.texts].count("box") == 1
    plt.close(fig)


def test_rounded_coordinates_that_would_enter_a_zone_are_not_written(tmp_path, capsys):
    """Rounding is checked like the route: with margin 0 the route touches the zone's corners, and
    three decimals (about 100 m) would move it inside; nothing is written."""
    odd = shapely.box(-0.30123, 51.45371, -0.24891, 51.51637)  # corners off the 0.001-degree grid
    zones = tmp_path / "odd.geojson"
    feature = {"type": "Feature", "properties": {"name": "odd"}, "geometry": mapping(odd)}
    zones.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))
    path = tmp_path / "r.gpx"
    argv = ["plan", str(zones), *FROM, *TO, "--margin", "0", "-o", str(path)]
    code, out, err = run(capsys, *argv, "--precision", "3")
    assert code == 2 and "--precision 3 would write a route that enters zone 'odd' by" in err
    assert not path.exists() and out == ""
    code, _, err = run(capsys, *argv, "--precision", "9")
    assert code == 0 and path.exists(), err
