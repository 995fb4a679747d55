"""Tests of evaluation/encounters.py and of the BlueSky peer's pure parts (no BlueSky needed)."""

from __future__ import annotations

import csv
import importlib.util
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from evaluation import encounters
from flocking import scenarios
from flocking.vehicles import PAV

RUN_BLUESKY = Path(encounters.__file__).resolve().parent / "peers" / "run_bluesky.py"


def _run_bluesky_module():
    spec = importlib.util.spec_from_file_location("run_bluesky", RUN_BLUESKY)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_scenarios_fly_the_pav_preset():
    names = encounters.scenario_names()
    assert names[:4] == ["circle-8", "circle-16", "circle-32", "circle-64"]
    for name in ("circle-8", "cross-90"):
        sc, _ = encounters.build(name)
        assert sc.vehicle is PAV and sc.params.max_accel == PAV.max_accel
    with pytest.raises(ValueError, match="`name` must be one of"):
        encounters.build("circle")


def test_pavnav_row_and_csv(tmp_path):
    sc = scenarios.circle_swap(3, 1_500.0)
    row = encounters.run_pavnav(sc, "off")
    assert set(row) == set(encounters.COLUMNS)
    assert row["agents"] == 3.0 and row["method"] == "pavnav safety off"
    # the row is the summary of the scenario run without its default safety layer
    off = replace(sc, pipeline=replace(sc.pipeline, safety=None))
    traj = off.run()
    s = off.summary(traj, baseline=off.run(alone=True))
    for key in ("los_events", "min_separation", "arrival_rate", "accel_max", "jerk_max", "extra_time_mean"):
        assert row[key] == pytest.approx(s[key], nan_ok=True), key
    assert row["accel_max"] <= PAV.max_accel * (1 + 1e-9)
    path = tmp_path / "enc.csv"
    encounters.write_csv([row], path)
    (back,) = csv.DictReader(path.open())
    assert float(back["min_separation"]) == pytest.approx(row["min_separation"])


def test_problems_flag_bounds_arrival_and_losses():
    sc = scenarios.circle_swap(3, 1_500.0)
    row = encounters.run_pavnav(sc, "on")
    assert encounters.problems(row) == []  # a sane run at the PAV's limits
    at_bounds = {**row, "speed_max": PAV.max_speed, "accel_max": PAV.max_accel, "jerk_max": PAV.max_jerk}
    assert encounters.problems(at_bounds) == []
    above = {**row, "accel_max": PAV.max_accel * (1 + 1e-6), "jerk_max": math.nan}
    found = encounters.problems(above)
    assert len(found) == 2 and found[0].startswith("accel_max 2.942 above") and "jerk_max nan" in found[1]
    lost = {**row, "arrival_rate": 0.75, "los_events": 2.0, "incursions": 1.0}
    assert encounters.problems(lost) == [
        "arrival_rate 0.750",
        "2 LoS with the safety layer",
        "1 zone incursions with the safety layer",
    ]
    # without the layer, losses of separation are the measurement, not a problem; BlueSky is not checked
    assert encounters.problems({**lost, "method": "pavnav safety off"}) == ["arrival_rate 0.750"]
    assert encounters.problems({**lost, "method": "bluesky mvp", "accel_max": 5.8}) == []


def test_bluesky_input_keeps_routes_speed_and_radii():
    sc = scenarios.crossing_streams(2, angle=60.0)
    item = encounters.bluesky_input(sc, (46.5, 6.6))
    assert item["speed"] == pytest.approx(PAV.cruise_speed)
    assert item["protected_radius"] == PAV.protected_radius
    assert len(item["routes"]) == 4
    for k, route in enumerate(item["routes"]):
        assert np.allclose(route, sc.routes.waypoints[k, : sc.routes.counts[k]])
    assert item["max_time"] == pytest.approx(sc.steps_for() * sc.params.dt)


def test_bluesky_frame_round_trip():
    """The peer's local frame: metres -> lat/lon -> metres is the identity, and 1 km north is 1 km."""
    rb = _run_bluesky_module()
    ref = (51.48, -0.24)
    xy = np.array([[0.0, 0.0], [1_000.0, 0.0], [0.0, 1_000.0], [-30_000.0, 25_000.0]])
    lat, lon = zip(*(rb.to_latlon(ref, p) for p in xy), strict=True)
    assert np.allclose(rb.to_xy(ref, np.array(lat), np.array(lon)), xy, atol=1e-6)
    assert (lat[2] - ref[0]) * math.pi / 180 * rb.R_EARTH == pytest.approx(1_000.0)


def _needs_bluesky() -> None:
    if not (encounters.BLUESKY_VENV / "bin" / "python").exists():
        pytest.skip("BlueSky's venv is absent (evaluation/peers/bluesky/.venv)")


def test_bluesky_head_on(tmp_path):
    """Only where BlueSky's venv exists (it is created by ``python -m evaluation.encounters``); the
    ``mvp-pav`` variant keeps the PAV's speed bound."""
    _needs_bluesky()
    sc = scenarios.encounter(180.0, length=1_500.0)
    items = [
        {**encounters.bluesky_input(sc, (46.5, 6.6), variant=v), "name": v, "alone": False}
        for v in encounters.BLUESKY_VARIANTS
    ]
    results = encounters.run_bluesky(items)
    for result in results.values():
        assert result["arrived"] == 1.0
        assert result["los_events"] == 0 and result["min_separation"] > 0.9 * PAV.protected_radius
    assert results["mvp-pav"]["speed_max"] <= PAV.max_speed


def test_bluesky_variants_fly_within_the_pav_bounds_or_say_not():
    sc = scenarios.crossing_streams(2, angle=60.0)
    mvp = encounters.bluesky_input(sc, (46.5, 6.6))
    pav = encounters.bluesky_input(sc, (46.5, 6.6), variant="mvp-pav")
    assert mvp["method"] == "BOTH" and mvp["bank"] is None
    assert pav["method"] == "HDG"
    # a coordinated turn at bank phi pulls g tan(phi): the bank limit is the PAV's max_accel
    assert encounters.G0 * math.tan(math.radians(pav["bank"])) == pytest.approx(PAV.max_accel)
    with pytest.raises(ValueError, match="`variant` must be one of"):
        encounters.bluesky_input(sc, (46.5, 6.6), variant="orca")


def test_bluesky_runs_do_not_depend_on_order():
    """A BlueSky run gives the same result first or after another run (BlueSky's timers keep their
    phase across ``sim.reset()``, so the peer starts each run in a fresh process; in one process this
    swap had 9 LoS first and 11 after)."""
    _needs_bluesky()
    swap = {**encounters.bluesky_input(scenarios.circle_swap(16), (46.5, 6.6)), "alone": False}
    results = encounters.run_bluesky([{**swap, "name": "first"}, {**swap, "name": "again"}])
    first, again = results["first"], results["again"]
    for key in ("los_events", "min_separation", "times", "speed_max", "accel_max"):
        assert first[key] == again[key], key
