"""The project's own fuzz suite (issue 11): hostile input through every reader, the CLI, the planners and
the flocking model, every route checked by the exact oracle of :mod:`tests.oracle` (no nfz code).

Properties: a mutated real file is read or refused with a ``ZoneFileError``, never a traceback, and no
zone is dropped without an issue; Z coordinates are dropped or refused, never misread; NaN/inf in any
numeric argument is a typed error naming the argument; every planner's route enters no zone and keeps
its margin exactly; ``planner="visibility"`` at margin 0 is the brute-force optimum.
"""

from __future__ import annotations

import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import traceback
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

import flocking
import nfz
from nfz.io import read_ed269, read_geojson, read_openair, read_wkt

from . import oracle
from .conftest import SHARED_DATA
from .strategies import small_scenes

ROOT = Path(__file__).resolve().parents[1]
FAST = settings(max_examples=40, deadline=None)
SLOW = settings(max_examples=12, deadline=None)

# --------------------------------------------------------------------------------------------------
# Counting the zones of a file independently of the readers


def count_json_zones(fmt: str, data: object) -> int | None:
    """Zones (or not-an-area records) a GeoJSON/ED-269 document holds: one per GeoJSON feature, one per
    element of an ED-269 feature's ``geometry`` list; ``None`` when the document has no such list."""
    if fmt == "geojson":
        if not isinstance(data, dict):
            return None
        if data.get("type") == "Feature":
            return 1
        feats = data.get("features")
        return len(feats) if data.get("type") == "FeatureCollection" and isinstance(feats, list) else None
    feats = data.get("features", data.get("UASZoneList")) if isinstance(data, dict) else data
    if not isinstance(feats, list):
        return None
    return sum(
        len(f["geometry"]) for f in feats if isinstance(f, dict) and isinstance(f.get("geometry"), list)
    )


def count_text_zones(fmt: str, text: str) -> int:
    """OpenAir: one per ``AC`` record; WKT: one per non-blank, non-comment line."""
    lines = [ln.strip().lstrip("\ufeff") for ln in text.splitlines()]
    if fmt == "openair":
        return sum(bool(re.match(r"AC(\s|$)", ln, re.IGNORECASE)) for ln in lines)
    return sum(bool(ln) and not ln.startswith("#") for ln in lines)


def count_zones(fmt: str, text: str) -> int | None:
    if fmt in ("openair", "wkt"):
        return count_text_zones(fmt, text)
    try:
        return count_json_zones(fmt, json.loads(text.lstrip("\ufeff")))
    except ValueError:
        return None


def accounted(zf: nfz.ZoneFile) -> int:
    """Zones read plus records reported as left out (a repaired zone is both read and reported)."""
    return len(zf.zones) + sum(i.kind != "repaired" for i in zf.issues)


# --------------------------------------------------------------------------------------------------
# The bundled files and their mutations

READERS = {"geojson": read_geojson, "ed269": read_ed269, "openair": read_openair, "wkt": read_wkt}
SUFFIX = {"geojson": ".geojson", "ed269": ".ed269.json", "openair": ".openair.txt", "wkt": ".wkt"}
SOURCES = {
    "geojson": "ch_lake_geneva_flyland2016.geojson",
    "geojson-uk": "uk_london_nats_eaip_20221229.geojson",
    "ed269": "ch_interuss_geo_awareness_synthetic.ed269.json",
    "openair": "ch_flyland2016.openair.txt",
    "wkt": "ch_lake_geneva_flyland2016.geojson",  # written as WKT lines below
}


def _source_text(key: str) -> str | None:
    path = SHARED_DATA / SOURCES[key]
    if not path.is_file():
        return None
    text = path.read_text(encoding="utf-8-sig")
    if key == "openair":  # the first 40 airspaces: every record kind, cheap enough for many mutants
        starts = [m.start() for m in re.finditer(r"^AC ", text, re.MULTILINE)]
        return text[: starts[40]]
    if key == "wkt":
        return "\n".join(
            shapely.to_wkt(shapely.geometry.shape(f["geometry"]), rounding_precision=-1)
            for f in json.loads(text)["features"]
        )
    return text


TEXTS = {key: _source_text(key) for key in SOURCES}
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
BAD_NUMBERS = ["NaN", "nan", "inf", "-inf", "1e400", "1e308", "-1", "-1e9", "99999999", "x", "", "1.2.3", "0"]
BAD_VALUES = [math.nan, math.inf, -math.inf, 1e308, -1.0, -1e9, 0, "x", "", None, [], {}, True, [1, 2]]


def mutate_lines(text: str, rng: random.Random) -> str:
    """Delete, duplicate or swap lines, replace a number, or truncate at a byte."""
    lines = text.splitlines()
    kind = rng.choice(["delete", "duplicate", "swap", "number", "number", "truncate"])
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    if kind == "delete":
        del lines[i]
    elif kind == "duplicate":
        lines.insert(i, lines[i])
    elif kind == "swap":
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == "number":
        hits = [(k, m) for k, ln in enumerate(lines) for m in NUMBER.finditer(ln)]
        if hits:
            k, m = rng.choice(hits)
            lines[k] = lines[k][: m.start()] + rng.choice(BAD_NUMBERS) + lines[k][m.end() :]
    else:
        return text[: rng.randrange(len(text))]
    return "\n".join(lines)


def _nodes(value: object, path: tuple = ()) -> list[tuple]:
    out = [path]
    if isinstance(value, dict):
        for k, v in value.items():
            out += _nodes(v, (*path, k))
    elif isinstance(value, list):
        for k, v in enumerate(value):
            out += _nodes(v, (*path, k))
    return out


def mutate_json(text: str, rng: random.Random) -> str:
    """Replace one JSON value (a number by NaN/inf/huge/negative/a string, or any value by another type),
    delete it, or duplicate a list element."""
    data = json.loads(text)
    paths = [p for p in _nodes(data) if p]
    numeric = [p for p in paths if isinstance(_get(data, p), int | float)]
    path = rng.choice(numeric if numeric and rng.random() < 0.5 else paths)
    parent, key = _get(data, path[:-1]), path[-1]
    kind = rng.choice(["replace", "replace", "replace", "delete", "duplicate"])
    if kind == "delete":
        del parent[key]
    elif kind == "duplicate" and isinstance(parent, list):
        parent.insert(key, parent[key])
    else:
        parent[key] = rng.choice(BAD_VALUES)
    return json.dumps(data)  # NaN and Infinity written as Python's json does


def _get(data: object, path: tuple) -> object:
    for k in path:
        data = data[k]  # type: ignore[index]
    return data


def mutant(key: str, rng: random.Random) -> str:
    text = TEXTS[key]
    assert text is not None
    fmt = key.split("-")[0]
    if fmt in ("geojson", "ed269") and rng.random() < 0.7:
        return mutate_json(text, rng)
    return mutate_lines(text, rng)


def read_both(fmt: str, text: str, invalid: str) -> nfz.ZoneFile | nfz.ZoneFileError:
    """Read the text with its reader and with ``nfz.read_zones`` from a file: they agree, and each either
    returns a ZoneFile or raises ZoneFileError (anything else fails the test)."""
    results = []
    try:
        results.append(READERS[fmt](text, invalid=invalid, text=True))
    except nfz.ZoneFileError as err:
        results.append(err)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"mutant{SUFFIX[fmt]}"
        path.write_text(text, encoding="utf-8")
        try:
            results.append(nfz.read_zones(path, invalid=invalid))
        except nfz.ZoneFileError as err:
            results.append(err)
    a, b = results
    assert type(a) is type(b), (a, b)
    if isinstance(a, nfz.ZoneFile):
        assert len(a.zones) == len(b.zones) and len(a.issues) == len(b.issues)
    return a


def _need(key: str) -> None:
    if TEXTS[key] is None:
        pytest.skip(f"shared data file {SOURCES[key]} not found in {SHARED_DATA}")


@pytest.mark.parametrize("key", list(SOURCES))
def test_bundled_files_account_for_every_zone(key):
    _need(key)
    fmt = key.split("-")[0]
    zf = read_both(fmt, TEXTS[key], "skip")
    assert isinstance(zf, nfz.ZoneFile)
    assert accounted(zf) == count_zones(fmt, TEXTS[key]) > 0


@pytest.mark.parametrize("key", list(SOURCES))
@settings(max_examples=60, deadline=None)
@given(rng=st.randoms(use_true_random=False), invalid=st.sampled_from(["skip", "repair"]))
def test_mutants_are_read_or_refused_and_no_zone_is_dropped(key, rng, invalid):
    _need(key)
    fmt = key.split("-")[0]
    text = mutant(key, rng)
    got = read_both(fmt, text, invalid)
    if isinstance(got, nfz.ZoneFile):
        expected = count_zones(fmt, text)
        assert expected is not None, "a document without a zone list was read"
        assert accounted(got) == expected, [str(i) for i in got.issues]
        for z in got.zones:
            coords = shapely.get_coordinates(z.geometry)
            assert np.all(np.isfinite(coords))
            assert np.all(np.abs(coords[:, 1]) <= 90)


def test_geojson_schedule_with_a_non_list_day_is_a_zone_file_error():
    """Issue 11 item 4: ``"schedule": [{"day": 5}]`` was a TypeError traceback."""
    feat = {
        "type": "Feature",
        "properties": {"name": "Z", "applicability": [{"schedule": [{"day": 5}]}]},
        "geometry": shapely.geometry.mapping(shapely.box(6.0, 46.0, 6.1, 46.1)),
    }
    text = json.dumps({"type": "FeatureCollection", "features": [feat]})
    with pytest.raises(nfz.ZoneFileError, match="day"):
        read_geojson(text, text=True)


GOOD_DP = "46:35:00 N 006:35:00 E"


@given(
    garbage=st.sampled_from(["x", ".5", ".5.5", ":00", "5", " 46:30:00 N 006:30:00 E", "N", "E 1", ";"]),
    where=st.sampled_from(["lat", "lon", "before", "after"]),
)
@example(garbage=".5.5", where="lat")  # issue 11 item 5: read as latitude 5.5
@example(garbage=" 46:30:00 N 006:30:00 E", where="after")  # a second pair silently dropped
@FAST
def test_openair_coordinate_lines_match_their_grammar(garbage, where):
    """A DP line that is not exactly ``lat N/S lon E/W`` is an error naming the line (issue 11 item 5)."""
    # "46:35:00.5" (fractional seconds) and "46:35:005" are still the D:M:S grammar: not garbage there.
    assume(not (where in ("lat", "lon") and garbage in (".5", "5")))
    if where == "lat":
        dp = GOOD_DP.replace("46:35:00", "46:35:00" + garbage, 1)
    elif where == "lon":
        dp = GOOD_DP.replace("006:35:00", "006:35:00" + garbage, 1)
    elif where == "before":
        dp = garbage + " " + GOOD_DP
    else:
        dp = GOOD_DP + garbage
    text = f"AC R\nAN T\nAL GND\nAH 3000 ft\nDP 46:30:00 N 006:30:00 E\nDP 46:30:00 N 006:40:00 E\nDP {dp}\n"
    with pytest.raises(nfz.ZoneFileError, match="line 7"):
        read_openair(text, text=True)


# --------------------------------------------------------------------------------------------------
# The CLI on a fixed list of mutants (each run costs about a second)


def pavnav(*args: str) -> subprocess.CompletedProcess:
    exe = shutil.which("pavnav", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "nfz"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([*cmd, *args], capture_output=True, text=True, env=env, timeout=120)


def check_exit(done: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in done.stderr + done.stdout, done.stderr
    assert done.returncode in (0, 1, 2), done
    if done.returncode:
        errors = [ln for ln in done.stderr.splitlines() if not ln.startswith("pavnav: note:")]
        assert len(errors) == 1 and errors[0].startswith("pavnav: "), done.stderr


CLI_MUTANTS = [(key, seed) for key in ("geojson", "ed269", "openair", "wkt") for seed in range(3)]


@pytest.mark.parametrize(("key", "seed"), CLI_MUTANTS)
def test_cli_zones_on_mutants_exits_cleanly_and_lists_every_zone(key, seed, tmp_path):
    _need(key)
    fmt = key.split("-")[0]
    text = mutant(key, random.Random(seed))
    path = tmp_path / f"mutant{SUFFIX[fmt]}"
    path.write_text(text)
    done = pavnav("zones", str(path))
    check_exit(done)
    if done.returncode == 0:
        read = int(re.search(r", (\d+) zones", done.stdout)[1])
        left_out = len(re.findall(r"^  .*: (?:rejected|not-an-area): ", done.stdout, re.MULTILINE))
        assert read + left_out == count_zones(fmt, text), done.stdout


@pytest.mark.parametrize("seed", range(4))
def test_cli_plan_on_mutants_exits_cleanly_with_a_valid_route(seed, tmp_path):
    _need("geojson")
    text = mutant("geojson", random.Random(100 + seed))
    path, out = tmp_path / "m.geojson", tmp_path / "route.geojson"
    path.write_text(text)
    done = pavnav(
        "plan", str(path), "--from", "6.10,46.20", "--to", "6.60,46.45", "--margin", "150", "-o", str(out)
    )
    check_exit(done)
    if done.returncode == 0:
        route = json.loads(out.read_text())["geometry"]["coordinates"]
        zones = read_geojson(text, text=True, invalid="repair")
        live = [z.geometry for z in zones if z.properties.get("lower_m") == 0.0]
        assert not oracle.route_enters(route, live)


# --------------------------------------------------------------------------------------------------
# Z coordinates in every format


def box_ring(x0, y0, x1, y1, k):
    """A counter-clockwise rectangle with ``k`` >= 4 vertices (extra ones on its bottom edge)."""
    bottom = [(x0 + (x1 - x0) * i / (k - 3), y0) for i in range(k - 3)]
    return [*bottom, (x1, y0), (x1, y1), (x0, y1)]


def with_z(ring, alt):
    return [(x, y, alt) for x, y in ring]


ALTS = st.sampled_from([0.0, 100.0, 1000.0, -5.0, 1e4])
LONLAT_BAND = box_ring(0.0, 50.0, 2.0, 50.05, 4)


def zone_file_text(fmt, ring):
    closed = [*ring, ring[0]]
    if fmt == "wkt":
        dims = " Z" if len(ring[0]) == 3 else ""
        return f"POLYGON{dims} ((" + ", ".join(" ".join(repr(c) for c in p) for p in closed) + "))\n"
    coords = [list(p) for p in closed]
    if fmt == "geojson":
        geom = {"type": "Polygon", "coordinates": [coords]}
        return json.dumps(
            {
                "type": "FeatureCollection",
                "features": [{"type": "Feature", "properties": {"name": "z"}, "geometry": geom}],
            }
        )
    part = {
        "uomDimensions": "M", "lowerLimit": 0, "lowerVerticalReference": "AGL", "upperLimit": 120,
        "upperVerticalReference": "AGL", "horizontalProjection": {"type": "Polygon", "coordinates": [coords]},
    }  # fmt: skip
    return json.dumps({"features": [{"identifier": "z", "restriction": "PROHIBITED", "geometry": [part]}]})


@given(fmt=st.sampled_from(["wkt", "geojson", "ed269"]), k=st.integers(4, 7), alt=ALTS)
@example(fmt="wkt", k=4, alt=1000.0)  # issue 11 item 1: the route flew through the zone with exit 0
@example(fmt="wkt", k=5, alt=100.0)  # IndexError in geo.py
@example(fmt="geojson", k=6, alt=100.0)  # reshape ValueError
@SLOW
def test_z_zones_from_files_are_the_2d_zones_or_refused(fmt, k, alt):
    ring = box_ring(0.0, 50.0, 2.0, 50.05, k)
    flat = READERS[fmt](zone_file_text(fmt, ring), text=True)
    try:
        zf = READERS[fmt](zone_file_text(fmt, with_z(ring, alt)), text=True)
    except nfz.NFZError:
        return
    assert len(zf) == len(flat) == 1
    assert np.array_equal(shapely.get_coordinates(zf[0].geometry), shapely.get_coordinates(flat[0].geometry))
    try:
        route = nfz.plan_lonlat((-0.3, 49.999), (2.3, 49.999), zf, margin=150.0)
    except nfz.NFZError:
        return
    assert not oracle.route_enters(route.waypoints, [Polygon(ring)])
    expected = nfz.plan_lonlat((-0.3, 49.999), (2.3, 49.999), flat, margin=150.0)
    assert np.allclose(route.waypoints, expected.waypoints, rtol=0, atol=1e-9)


def test_cli_plans_around_a_polygon_z_or_refuses_it(tmp_path):
    """Issue 11 item 1 through the CLI: exit 0 with a route through the zone."""
    path, out = tmp_path / "z.wkt", tmp_path / "z.geojson"
    path.write_text(zone_file_text("wkt", with_z(LONLAT_BAND, 1000.0)))
    done = pavnav(
        "plan", str(path), "--from", "-0.3,49.999", "--to", "2.3,49.999", "--margin", "150", "-o", str(out)
    )
    check_exit(done)
    assert done.returncode in (0, 2)
    if done.returncode == 0:
        route = json.loads(out.read_text())["geometry"]["coordinates"]
        assert not oracle.route_enters(route, [Polygon(LONLAT_BAND)])


def _z_forms(ring3):
    return {
        "array": lambda: np.array(ring3, float),
        "shapely": lambda: Polygon(ring3),
        "zone": lambda: nfz.Zone(Polygon(ring3)),
    }


@given(
    form=st.sampled_from(["array", "shapely", "zone"]),
    k=st.integers(4, 7),
    alt=ALTS,
    planner=st.sampled_from(["visibility", "furthest-vertex", "furthest-vertex-robust"]),
    margin=st.sampled_from([0.0, 0.5]),
)
@FAST
def test_z_zones_plan_and_validate_like_2d_zones_or_are_refused(form, k, alt, planner, margin):
    ring = box_ring(0.0, 0.0, 10.0, 4.0, k)
    start, goal = (-3.0, 1.0), (13.0, 2.0)
    expected = nfz.plan(start, goal, [ring], planner=planner, margin=margin)
    through = np.array([start, goal])
    try:
        zone3 = _z_forms(with_z(ring, alt))[form]()
        route = nfz.plan(start, goal, [zone3], planner=planner, margin=margin)
        violations = nfz.validate_route(through, [zone3])
    except nfz.NFZError:
        return
    assert not oracle.route_enters(route.waypoints, [ring])
    assert np.array_equal(route.waypoints, expected.waypoints)
    assert violations, "a route straight through a Z zone was called valid"


# --------------------------------------------------------------------------------------------------
# NaN, inf and huge values in every numeric argument

SQUARE = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]
LL_ZONE = [(6.50, 46.50), (6.52, 46.50), (6.52, 46.52), (6.50, 46.52)]


def _pt(bad):
    return (bad, 1.0)


def _state(**kw):
    q = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    parts = {"positions": q, "velocities": np.zeros_like(q), "goals": q + 50.0, **kw}
    return flocking.State(parts["positions"], parts["velocities"], parts["goals"], time=kw.get("time", 0.0))


def _with_bad(arr, bad):
    a = np.array(arr, dtype=float)
    a.flat[1] = bad
    return a


SQ = [nfz.Zone(SQUARE)]


def _lonlat(**kw):
    return nfz.plan_lonlat((6.4, 46.51), (6.6, 46.51), [LL_ZONE], **kw)


P = flocking.Params
NAN_CASES = {
    # name: (the argument the message must name, call with the bad value)
    "plan-start": ("start", lambda b: nfz.plan(_pt(b), (3, 1), [SQUARE])),
    "plan-goal": ("goal", lambda b: nfz.plan((-1, 1), _pt(b), [SQUARE])),
    "plan-margin": ("margin", lambda b: nfz.plan((-1, 1), (3, 1), [SQUARE], margin=b)),
    "plan-quad_segs": ("quad_segs", lambda b: nfz.plan((-1, 1), (3, 1), [SQUARE], margin=0.1, quad_segs=b)),
    "plan-max_depth": ("max_depth", lambda b: nfz.plan((-1, 1), (3, 1), [SQUARE], max_depth=b)),
    "plan-zone": ("zone", lambda b: nfz.plan((-1, 1), (3, 1), [_with_bad(SQUARE, b)])),
    "validate-route": ("route", lambda b: nfz.validate_route([(-1, 1), _pt(b)], [SQUARE])),
    "validate-margin": ("margin", lambda b: nfz.validate_route([(-1, 3), (3, 3)], [SQUARE], margin=b)),
    "zone": ("zone", lambda b: nfz.Zone(_with_bad(SQUARE, b))),
    "inflate": ("margin", lambda b: nfz.inflate(nfz.Zone(SQUARE), b)),
    "zone-inflate": ("margin", lambda b: nfz.Zone(SQUARE).inflate(b)),
    "graham_scan": ("points", lambda b: nfz.graham_scan(_with_bad(SQUARE, b))),
    "orient2d": ("a", lambda b: nfz.orient2d(_pt(b), (1, 0), (0, 1))),
    "orient2d_many": ("a", lambda b: nfz.orient2d_many([_pt(b)], [(1, 0)], [(0, 1)])),
    "segments_intersect": ("p", lambda b: nfz.segments_intersect(_pt(b), (1, 0), (0, 1), (1, 1))),
    "point_in_rings": ("point", lambda b: nfz.point_in_rings(_pt(b), [np.array(SQUARE)])),
    "segment_sides": ("p", lambda b: nfz.segment_sides(_pt(b), (3, 1), [np.array(SQUARE)])),
    "crosses_convex": ("p", lambda b: nfz.segment_crosses_convex_interior(_pt(b), (3, 1), np.array(SQUARE))),
    "visibility-graph": ("zone", lambda b: nfz.VisibilityGraph([_with_bad(SQUARE, b)])),
    "shortest_path": ("start", lambda b: nfz.VisibilityGraph([SQUARE]).shortest_path(_pt(b), (3, 1))),
    "furthest_vertex": ("start", lambda b: nfz.furthest_vertex(np.array(_pt(b)), np.array((3.0, 1.0)), SQ)),
    "lonlat-start": ("start", lambda b: nfz.plan_lonlat((b, 46.51), (6.6, 46.51), [LL_ZONE])),
    "lonlat-margin": ("margin", lambda b: _lonlat(margin=b)),
    "lonlat-region": ("region", lambda b: _lonlat(region=b)),
    "lonlat-densify": ("densify", lambda b: _lonlat(densify=b)),
    "lonlat-max_radius": ("max_radius", lambda b: _lonlat(max_radius=b)),
    "frame": ("a", lambda b: nfz.LocalFrame.between((b, 46.5), (6.6, 46.5))),
    "altitude": ("band", lambda b: nfz.applies_at_altitude(nfz.Zone(SQUARE), b)),
    **{f"params-{f}": (f, lambda b, f=f: P(**{f: b})) for f in (
        "eps", "h", "a", "b", "d", "r", "c1", "c2", "dt", "arrival_radius", "max_speed", "max_accel",
        "tau", "sensor_range", "position_noise", "velocity_noise")},
    "state-positions": ("positions", lambda b: _state(positions=_with_bad(np.zeros((3, 2)), b))),
    "state-velocities": ("velocities", lambda b: _state(velocities=_with_bad(np.zeros((3, 2)), b))),
    "state-goals": ("goals", lambda b: _state(goals=_with_bad(np.zeros((3, 2)), b))),
    "state-time": ("time", lambda b: _state(time=b)),
    "sigma_norm-eps": ("eps", lambda b: flocking.sigma_norm(np.ones((2, 2)), eps=b)),
    "bump-h": ("h", lambda b: flocking.bump(np.ones(2), h=b)),
    "phi-a": ("a", lambda b: flocking.phi(np.ones(2), a=b)),
    "select_neighbours": ("radius", lambda b: flocking.select_neighbours(np.zeros((3, 2)), b)),
    "dense_neighbours": ("radius", lambda b: flocking.dense_neighbours(np.zeros((3, 2)), b)),
    "simulate-steps": ("steps", lambda b: flocking.simulate(_state(), P(), steps=b)),
    "obstacles": ("zone", lambda b: flocking.Obstacles([_with_bad(SQUARE, b)])),
}  # fmt: skip
#: Arguments documented to accept infinity (and ``densify``/``dense_neighbours``, where inf reads as "no
#: split" and "every pair" like ``select_neighbours``'s documented inf).
INF_OK = {
    "params-max_speed", "params-max_accel", "params-sensor_range", "lonlat-max_radius", "lonlat-region",
    "select_neighbours", "dense_neighbours", "lonlat-densify",
}  # fmt: skip


def assert_typed_error(err: BaseException, name: str) -> None:
    """A ValueError/TypeError raised by nfz or flocking itself (not deep inside numpy/shapely/scipy),
    naming the argument; nfz's and flocking's own errors are instances of their base classes."""
    assert isinstance(err, ValueError | TypeError), f"{type(err).__module__}.{type(err).__name__}: {err}"
    if isinstance(err, nfz.NFZError | flocking.FlockingError):
        pass
    else:
        assert not type(err).__module__.startswith(("numpy", "shapely", "scipy")), repr(err)
        innermost = traceback.extract_tb(err.__traceback__)[-1].filename
        assert str(ROOT) in innermost and "site-packages" not in innermost, f"{err!r} raised in {innermost}"
    assert name in str(err), f"the message does not name `{name}`: {err}"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("case", list(NAN_CASES))
def test_non_finite_arguments_are_typed_errors_naming_the_argument(case, bad):
    name, call = NAN_CASES[case]
    if bad == math.inf and case in INF_OK:
        pytest.skip(f"{name}=inf is documented as valid")
    with pytest.raises(Exception) as info:
        call(bad)
    assert_typed_error(info.value, name)


@pytest.mark.parametrize("bad", [1e308, -1e308, 1e300], ids=["1e308", "-1e308", "1e300"])
@pytest.mark.parametrize(
    "case", [c for c in NAN_CASES if not c.startswith(("simulate", "plan-max", "plan-quad"))]
)
def test_huge_arguments_give_a_result_or_a_typed_error(case, bad):
    name, call = NAN_CASES[case]
    try:
        call(bad)
    except Exception as err:  # what kind it is is the property
        assert_typed_error(err, name)


def test_validate_route_refuses_broken_routes_and_margins():
    """Issue 11 item 6: a NaN waypoint, an empty or one-point route, margin nan/-1/"1"."""
    for route, name in (([(math.nan, 0.0), (3.0, 3.0)], "route"), ([], "route"), ([(5.0, 5.0)], "route")):
        with pytest.raises(ValueError) as info:
            nfz.validate_route(np.array(route, float).reshape(-1, 2), [SQUARE])
        assert_typed_error(info.value, name)
    for margin in (math.nan, -1.0, "1"):
        with pytest.raises((ValueError, TypeError)) as info:
            nfz.validate_route([(-1, 3), (3, 3)], [SQUARE], margin=margin)
        assert_typed_error(info.value, "margin")


def test_an_endpoint_just_outside_the_margin_is_accepted():
    """Issue 11 item 7: 0.505 from a square was refused as "within the safety margin" 0.5 (the check used the
    inflated polygon, which reaches 1.011 x margin, not the true distance)."""
    route = nfz.plan((-0.505, 1.0), (2.505, 1.0), [SQUARE], margin=0.5, planner="visibility")
    assert not oracle.route_enters(route.waypoints, [SQUARE])
    assert oracle.route_min_dist2(route.waypoints, [SQUARE]) >= Fraction(0.5) ** 2


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: nfz.plan((-1, 3), (3, 3), [SQUARE], margin=1e308), "margin"),
        (lambda: nfz.graham_scan(np.array(SQUARE) + 1j), "points"),
    ],
    ids=["margin-1e308", "complex-points"],
)
def test_numeric_edges_are_typed_errors(call, name):
    """Issue 11 item 7: ``margin=1e308`` raised a GEOSException; complex points lost their imaginary part."""
    with pytest.raises(Exception) as info:
        call()
    assert_typed_error(info.value, name)


def test_a_square_spanning_1e308_is_not_a_false_no_path():
    """Issue 11 item 7: the route's length overflows, which must not read as "no path"."""
    big = [(-1e308, -1e308), (1e308, -1e308), (1e308, 1e308), (-1e308, 1e308)]
    try:
        route = nfz.plan((-1.5e308, 0.0), (1.5e308, 0.0), [big], planner="visibility")
    except nfz.NFZError as err:
        assert not isinstance(err, nfz.NoPathError), f"a false NoPathError: {err}"
    else:
        assert not oracle.route_enters(route.waypoints, [big])


@pytest.mark.parametrize(
    "make",
    [
        lambda: (P(eps=1e-18), _state()),
        lambda: (P(d=1e160), _state()),
        lambda: (P(), _state(positions=np.array([[1e300, 0.0], [-1e300, 0.0], [0.0, 1e300]]))),
    ],
    ids=["eps-1e-18", "d-1e160", "positions-1e300"],
)
def test_flocking_extreme_parameters_are_refused_or_step(make):
    """Issue 11 item 8: ZeroDivisionError, OverflowError and a scipy ValueError from the model."""
    try:
        params, state = make()
        out = flocking.step(state, params, rng=np.random.default_rng(0))
    except Exception as err:  # what kind it is is the property
        assert isinstance(err, flocking.FlockingError), f"{type(err).__module__}.{type(err).__name__}: {err}"
    else:
        assert np.all(np.isfinite(out.positions)) and np.all(np.isfinite(out.velocities))


# --------------------------------------------------------------------------------------------------
# Random scenes through every planner but OMPL's, checked by the oracle

PLANNERS = sorted(p for p in nfz.planners() if not p.startswith("ompl"))
MARGINS = st.sampled_from([0.0, 0.0, 0.25, 1.0, 2.5])
ISSUE_2 = (
    (-1.0, 1.0),
    (7.0, 1.0000000000000002),
    [[(0.0, 1.0), (6.0, 1.0), (3.0, 1.0000000000000002)]],
)


@pytest.mark.parametrize("planner", PLANNERS)
@given(scene=small_scenes(), margin=MARGINS)
@example(scene=ISSUE_2, margin=0.0)  # issue 11 item 2: a numpy error in furthest-vertex-robust
@settings(max_examples=40, deadline=None)
def test_every_route_enters_no_zone_and_keeps_its_margin_exactly(planner, scene, margin):
    start, goal, zones = scene
    try:
        route = nfz.plan(start, goal, zones, planner=planner, margin=margin)
    except (nfz.NoPathError, nfz.EndpointInZoneError):
        return
    wp = route.waypoints
    assert np.array_equal(wp[0], start) and np.array_equal(wp[-1], goal)
    assert not oracle.route_enters(wp, zones)
    if margin > 0:
        assert oracle.route_min_dist2(wp, zones) >= Fraction(margin) ** 2


@given(scene=small_scenes())
@example(scene=ISSUE_2)
@settings(max_examples=40, deadline=None)
def test_visibility_is_the_brute_force_optimum_at_margin_0(scene):
    start, goal, zones = scene
    best = oracle.shortest_path_length(start, goal, zones)
    try:
        route = nfz.plan(start, goal, zones, planner="visibility")
    except nfz.NoPathError:
        assert best == math.inf
        return
    assert not oracle.route_enters(route.waypoints, zones)
    assert math.isclose(route.length, best, rel_tol=1e-9, abs_tol=0.0)


@given(pts=st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6)), min_size=1, max_size=30))
@FAST
def test_graham_scan_equals_the_fraction_monotone_chain(pts):
    hull = nfz.graham_scan(np.array(pts, float))
    assert [tuple(p) for p in hull.tolist()] == oracle.convex_hull(pts)
