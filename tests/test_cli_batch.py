"""``pavnav batch``: every trip's outcome written (bad rows, endpoints in zones, unreachable goals and all),
``--strict`` and repeated ids refused, ``--resume`` skipping finished trips (after a crash too), CSV,
GeoJSON and GeoPackage outputs, and a saved airspace read back as ZONES."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import shapely

import nfz
from nfz.cli import main

from .test_cli import write_zones

#: Trips west of Greenwich around a park, one inside it, one enclosed by four walls, two malformed.
TRIPS = [
    ("around", -0.35, 51.48, -0.20, 51.49),
    ("south", -0.35, 51.40, -0.20, 51.41),
    ("inside", -0.27, 51.48, -0.20, 51.48),
    ("enclosed", -0.35, 51.60, -0.45, 51.61),
    ("north", -0.35, 51.55, -0.20, 51.56),
]
BAD = ["nan-lat,-0.3,nan,-0.2,51.5", "words,-0.3,fifty,-0.2,51.5"]


@pytest.fixture
def files(tmp_path):
    walls = [(-0.50, 51.57, -0.40, 51.58), (-0.50, 51.64, -0.40, 51.65), (-0.50, 51.57, -0.49, 51.65)]
    walls.append((-0.41, 51.57, -0.40, 51.65))
    zones = write_zones(
        tmp_path / "zones.geojson",
        [("park", shapely.box(-0.30, 51.45, -0.25, 51.52), {})]
        + [(f"wall{k}", shapely.box(*w), {}) for k, w in enumerate(walls)],
    )
    trips = tmp_path / "trips.csv"
    rows = [",".join(map(str, t)) for t in TRIPS]
    trips.write_text("id,from_lon,from_lat,to_lon,to_lat,note\n" + "\n".join(rows + BAD) + "\n")
    return zones, str(trips), tmp_path


def _csv(path):
    with open(path, newline="") as f:
        return {r["id"]: r for r in csv.DictReader(f)}


def test_every_trip_is_recorded_with_its_outcome(files, capsys):
    zones, trips, tmp = files
    out = tmp / "routes.csv"
    assert main(["batch", zones, trips, "-o", str(out), "--no-progress"]) == 0
    cap = capsys.readouterr()
    assert "line 7 (id 'nan-lat'): `from_lat` must be finite degrees" in cap.err
    assert "line 8 (id 'words'): `from_lat` must be a number, but found 'fifty'" in cap.err
    rows = _csv(out)
    assert set(rows) == {t[0] for t in TRIPS} | {"nan-lat", "words"}
    status = {k: (r["status"], r["reason"]) for k, r in rows.items()}
    assert status == {
        "around": ("planned", ""),
        "south": ("planned", ""),
        "north": ("planned", ""),
        "inside": ("refused", "endpoint-in-zone"),
        "enclosed": ("refused", "no-path"),
        "nan-lat": ("refused", "bad-input"),
        "words": ("refused", "bad-input"),
    }
    assert "lies inside zone 'park'" in rows["inside"]["message"]
    assert "planned 3 of 7 trips (refused 4: bad-input 2, endpoint-in-zone 1, no-path 1)" in cap.out
    # The route written is the airspace's route, and it keeps the margin from the park.
    route = shapely.from_wkt(rows["around"]["wkt"])
    air = nfz.Airspace(nfz.read_zones(zones), margin=150)
    expected = air.route((-0.35, 51.48), (-0.20, 51.49))
    assert np.allclose(shapely.get_coordinates(route), expected.waypoints, rtol=0, atol=0)
    assert float(rows["around"]["length_m"]) == pytest.approx(expected.length, abs=1e-3)


def test_strict_stops_at_a_malformed_row(files, capsys):
    zones, trips, tmp = files
    out = tmp / "routes.csv"
    assert main(["batch", zones, trips, "-o", str(out), "--strict", "--no-progress"]) == 2
    assert "line 7 (id 'nan-lat')" in capsys.readouterr().err
    assert not out.exists()


def test_repeated_ids_are_an_error(files, capsys):
    zones, trips, tmp = files
    with open(trips, "a") as f:
        f.write("south,-0.1,51.4,-0.2,51.4\n")
    assert main(["batch", zones, trips, "-o", str(tmp / "r.csv")]) == 2
    assert "trip id 'south' is repeated (rows 3 and 9)" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--workers", "0"], "--workers must be a positive integer"),
        (["--margin", "-1"], "--margin must be a non-negative number"),
        (["-o", "routes.shp"], "-o/--output must end in one of"),
    ],
)
def test_bad_arguments_exit_2(files, capsys, extra, match):
    zones, trips, tmp = files
    args = ["batch", zones, trips, "-o", str(tmp / "r.csv"), *extra]
    if extra[0] == "-o":
        args = ["batch", zones, trips, "-o", str(tmp / extra[1])]
    assert main(args) == 2
    assert match in capsys.readouterr().err


def test_missing_columns_are_named(files, capsys):
    zones, _, tmp = files
    trips = tmp / "t.csv"
    trips.write_text("id,lon,lat\n1,0,0\n")
    assert main(["batch", zones, str(trips), "-o", str(tmp / "r.csv")]) == 2
    assert "lacks ['from_lon', 'from_lat', 'to_lon', 'to_lat']" in capsys.readouterr().err


def test_resume_skips_finished_trips_after_a_crash(files, capsys):
    zones, trips, tmp = files
    out = tmp / "routes.csv"
    assert main(["batch", zones, trips, "-o", str(out), "--no-progress"]) == 0
    assert main(["batch", zones, trips, "-o", str(out), "--no-progress"]) == 2  # exists: not overwritten
    assert "pass --resume" in capsys.readouterr().err
    # A crash: the last row cut short, and a mark on a finished row that re-planning would erase.
    text = out.read_text()
    text = text.replace("planned,,-0.35,51.4,", "planned,,-0.35,51.4000,", 1)
    out.write_text(text[: text.rfind("\n", 0, len(text) - 1) + 25])
    before = _csv(out)
    assert main(["batch", zones, trips, "-o", str(out), "--resume", "--no-progress"]) == 0
    after = _csv(out)
    assert set(after) == {t[0] for t in TRIPS} | {"nan-lat", "words"}
    assert after["south"]["from_lat"] == "51.4000"  # kept, not planned again
    summary = capsys.readouterr().out
    assert f"{len(before) - 1} already in" in summary  # the cut row was planned again
    assert "planned" in summary


def test_geojson_output_is_valid_after_each_write_and_resumes(files, capsys):
    zones, trips, tmp = files
    out = tmp / "routes.geojson"
    assert main(["batch", zones, trips, "-o", str(out), "--no-progress", "--workers", "2"]) == 0
    fc = json.loads(out.read_text())
    feats = {f["properties"]["id"]: f for f in fc["features"]}
    assert len(feats) == 7 and feats["around"]["geometry"]["type"] == "LineString"
    assert (
        feats["inside"]["geometry"] is None and feats["inside"]["properties"]["reason"] == "endpoint-in-zone"
    )
    lines = out.read_text().splitlines()
    out.write_text("\n".join(lines[:-3]) + "\n" + lines[-3][:20])  # a crash in the middle of a feature
    assert main(["batch", zones, trips, "-o", str(out), "--resume", "--no-progress"]) == 0
    again = json.loads(out.read_text())
    assert sorted(f["properties"]["id"] for f in again["features"]) == sorted(feats)
    assert "5 already in" in capsys.readouterr().out


def test_gpkg_output_and_a_saved_airspace(files, capsys):
    pytest.importorskip("pyogrio")
    from pyogrio import raw

    zones, trips, tmp = files
    saved = tmp / "air.pavnav"
    out = tmp / "routes.gpkg"
    assert (
        main(
            ["batch", zones, trips, "-o", str(tmp / "a.csv"), "--no-progress", "--save-airspace", str(saved)]
        )
        == 0
    )
    assert main(["batch", str(saved), trips, "-o", str(out), "--no-progress"]) == 0
    assert "prepared airspace" in capsys.readouterr().out
    meta, _, geoms, fields = raw.read(str(out), layer="routes")
    ids = list(fields[meta["fields"].tolist().index("id")])
    assert sorted(ids) == sorted([t[0] for t in TRIPS] + ["nan-lat", "words"])
    assert sum(g is not None for g in geoms) == 3
    assert main(["batch", str(saved), trips, "-o", str(tmp / "b.csv"), "--altitude", "120"]) == 2
    assert "already filtered" in capsys.readouterr().err


def test_profile_and_authorisations_reach_the_batch(shared_data, tmp_path, capsys):
    swiss = str(shared_data / "ch_flyland2016.openair.txt")
    trips = tmp_path / "trips.csv"
    trips.write_text("id,from_lon,from_lat,to_lon,to_lat\nsolothurn-bern,7.5379,47.2088,7.4391,46.9488\n")
    strict, atc = tmp_path / "strict.csv", tmp_path / "atc.csv"
    common = ["--invalid", "repair", "--no-progress"]
    assert main(["batch", swiss, str(trips), "-o", str(strict), *common]) == 0
    assert _csv(strict)["solothurn-bern"]["reason"] == "endpoint-in-zone"
    assert main(["batch", swiss, str(trips), "-o", str(atc), "--profile", "pav-atc", *common]) == 0
    row = _csv(atc)["solothurn-bern"]
    assert row["status"] == "planned" and 29_000 < float(row["length_m"]) < 31_000
    capsys.readouterr()
    assert (
        main(
            [
                "batch",
                swiss,
                str(trips),
                "-o",
                str(tmp_path / "x.csv"),
                "--authorised",
                "BERN CTR 12",
                *common,
            ]
        )
        == 2
    )
    assert "--authorised" in capsys.readouterr().err
