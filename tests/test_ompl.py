"""OMPL planners through nfz.plan: exact validity, never shorter than the optimum, quiet, clear errors."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from shapely.geometry import Polygon

import nfz
from nfz import NoPathError, plan

ompl = pytest.importorskip("ompl", reason="the optional `ompl` extra is not installed")

from .helpers import oracle_route_ok, oracle_shortest_length  # noqa: E402

OMPL = [name for name in nfz.planners() if name.startswith("ompl-")]
ZONES = [
    Polygon([(2, -3), (4, -3), (4, 3), (2, 3)]),
    Polygon([(6, -1), (9, -4), (10, 2), (8, 1), (7, 5)]),  # star-shaped, with a reflex vertex
]
WALLS = [
    [(-5, -5), (5, -5), (5, -4), (-5, -4)],
    [(4, -5), (5, -5), (5, 5), (4, 5)],
    [(-5, 4), (5, 4), (5, 5), (-5, 5)],
    [(-5, -5), (-4, -5), (-4, 5), (-5, 5)],
]


@pytest.mark.parametrize("planner", OMPL)
def test_route_is_exactly_valid_and_not_shorter_than_optimal(planner):
    start, goal = np.array([0.0, 0.5]), np.array([12.0, -0.5])
    route = plan(start, goal, ZONES, planner=planner, options={"time_limit": 1.0, "seed": 7})
    assert route.planner == planner
    assert np.array_equal(route.waypoints[0], start) and np.array_equal(route.waypoints[-1], goal)
    assert oracle_route_ok(route.waypoints, ZONES)
    assert route.length >= oracle_shortest_length(start, goal, ZONES) - 1e-9


def test_margin_and_boundary_are_respected():
    corridor = Polygon([(-2, -6), (14, -6), (14, 6), (-2, 6)])
    route = plan(
        (0, 0),
        (12, 0),
        ZONES,
        planner="ompl-rrtstar",
        margin=0.5,
        boundary=corridor,
        options={"time_limit": 0.3},
    )
    assert oracle_route_ok(route.waypoints, ZONES, margin=0.5 * (1 - 1e-9), boundary=corridor)


def test_enclosed_goal_raises_no_path():
    with pytest.raises(NoPathError, match="found no route"):
        plan((-10, 0), (0, 0), WALLS, planner="ompl-prmstar", options={"time_limit": 0.2})


def test_bad_options_raise_value_error():
    with pytest.raises(ValueError, match="accepts options"):
        plan((0, 0), (12, 0), ZONES, planner="ompl-rrtstar", options={"budget": 1})
    with pytest.raises(ValueError, match="time_limit"):
        plan((0, 0), (12, 0), ZONES, planner="ompl-rrtstar", options={"time_limit": -1})
    with pytest.raises(ValueError, match="seed"):
        plan((0, 0), (12, 0), ZONES, planner="ompl-rrtstar", options={"seed": 1.5})


def test_quiet_by_default():
    """Neither OMPL's console log nor nanobind's exit-time leak warnings reach the user."""
    code = (
        "import nfz; r = nfz.plan((0, 0), (12, 0), [[(2, -3), (4, -3), (4, 3), (2, 3)]], "
        "planner='ompl-bitstar', options={'time_limit': 2.0}); print(len(r) >= 2)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    assert out.stdout.strip() == "True"
    assert out.stderr == ""


@pytest.mark.parametrize(
    ("planner", "iterations"), [("ompl-rrtstar", 150), ("ompl-informedrrtstar", 150), ("ompl-bitstar", 3000)]
)
def test_seed_and_iterations_make_runs_reproducible(planner, iterations):
    """Issue 14: with a seed and an iteration budget (no time limit) two runs give the same route."""
    start, goal = np.array([0.0, 0.5]), np.array([12.0, -0.5])
    runs = [
        plan(start, goal, ZONES, planner=planner, options={"seed": seed, "iterations": iterations}).waypoints
        for seed in (11, 11, 11)
    ]
    assert all(np.array_equal(runs[0], r) for r in runs[1:])
    assert oracle_route_ok(runs[0], ZONES)


def test_iterations_are_checked_and_refused_for_prmstar():
    with pytest.raises(ValueError, match=r"`iterations` must be a positive integer, but found 0"):
        plan((0, 0), (12, 0), ZONES, planner="ompl-rrtstar", options={"iterations": 0})
    with pytest.raises(ValueError, match=r"`iterations` cannot make planner 'ompl-prmstar' reproducible"):
        plan((0, 0), (12, 0), ZONES, planner="ompl-prmstar", options={"iterations": 10, "seed": 1})


def test_a_time_limit_cutting_a_seeded_run_is_logged(caplog):
    with caplog.at_level("WARNING", logger="nfz"):
        plan(
            (0, 0), (12, 0), ZONES, planner="ompl-rrtstar",
            options={"seed": 3, "iterations": 10**9, "time_limit": 0.05},
        )  # fmt: skip
    assert "not reproducible" in caplog.text
