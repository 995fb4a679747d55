"""Tests of flocking.routes: waypoint advance, arrival, id bookkeeping and the bounded migration term."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flocking
from flocking import InvalidParameterError, InvalidStateError, Migration, Params, Routes, State

PARAMS = Params(c1=0.0, c2=0.0, max_speed=6.0)
MIGRATION = Migration(c1=1.0, c2=0.2)


def fly(routes: Routes, *, steps: int, state: State | None = None, record_legs: bool = False):
    """Simulate `routes` with the bounded migration; optionally record every agent's leg at every step."""
    legs: list[dict[int, int]] = []

    def callback(s: State) -> None:
        legs.append(dict(zip(s.ids.tolist(), routes.legs(s).tolist(), strict=True)))

    traj = flocking.simulate(
        routes.start() if state is None else state,
        PARAMS,
        steps=steps,
        pipeline=routes.pipeline(terms=[MIGRATION]),
        callback=callback if record_legs else None,
    )
    return traj, legs


@st.composite
def polylines(draw, *, min_points=2, max_points=6):
    """A route of 2-6 waypoints on a 10 m grid with legs of at least 40 m."""
    n = draw(st.integers(min_points, max_points))
    points = [np.zeros(2)]
    for _ in range(n - 1):
        angle = draw(st.floats(0, 2 * np.pi))
        length = draw(st.integers(4, 12)) * 10.0
        points.append(points[-1] + length * np.array([np.cos(angle), np.sin(angle)]))
    return np.array(points)


@settings(max_examples=10, deadline=None)
@given(polylines())
def test_lone_agent_visits_every_waypoint_in_order_and_arrives(route):
    routes = Routes([route], capture_radius=10.0)
    traj, legs = fly(routes, steps=int(3 * routes.lengths[0] / 5.0 / PARAMS.dt) + 300, record_legs=True)
    assert traj.all_arrived
    seen = [frame[0] for frame in legs if 0 in frame]
    assert seen == sorted(seen)  # legs never go back
    path = traj.positions[:, 0][~np.isnan(traj.positions[:, 0, 0])]
    for k, w in enumerate(route[1:-1], start=1):
        # reached the capture disc, or crossed the bisector: either way it passed close to the corner
        assert np.linalg.norm(path - w, axis=1).min() < 25.0, k
    assert np.linalg.norm(path[-1] - route[-1]) < 5.0 + PARAMS.dt * PARAMS.max_speed


def test_start_state_flies_to_second_waypoint():
    routes = Routes([[(0, 0), (10, 0), (10, 10)], [(5, 5), (5, 50)]], ids=[7, 3], capture_radius=1.0)
    s = routes.start(speed=2.0)
    assert s.ids.tolist() == [7, 3]
    assert s.goals.tolist() == [[10.0, 0.0], [5.0, 50.0]]
    assert s.velocities.tolist() == [[2.0, 0.0], [0.0, 2.0]]
    assert routes.legs(s).tolist() == [1, 1]
    assert routes.lengths.tolist() == [20.0, 45.0]
    assert routes.waypoints.shape == (2, 3, 2)
    assert routes.waypoints[1, 2].tolist() == [5.0, 50.0]  # padded with the goal


def test_bisector_advances_an_agent_pushed_aside():
    """An agent far outside the capture radius but past the corner's bisector turns the corner."""
    routes = Routes([[(0, 0), (100, 0), (100, 100)]], capture_radius=1.0)
    # bisector of the corner (100, 0): normal (1, 1) / sqrt 2; (130, -20) is past it, 36 m from the corner
    s = State([[130.0, -20.0]], [[1.0, 0.0]], [[100.0, 0.0]])
    assert routes.legs(routes.advance(s, PARAMS)).tolist() == [2]
    s = State([[60.0, 30.0]], [[1.0, 0.0]], [[100.0, 0.0]])  # before the plane, outside the disc
    assert routes.legs(routes.advance(s, PARAMS)).tolist() == [1]


def test_capture_is_swept_over_the_step():
    routes = Routes([[(0, 0), (100, 0), (100, 100)]], capture_radius=2.0)
    # jumped from (95, 10) to (105, 10) in one step: passed 10 m from the waypoint, not within 2 m
    s = State([[105.0, -1.0]], [[100.0, 0.0]], [[100.0, 0.0]])  # flew from (95, -1): passes 1 m away
    far = State([[80.0, -10.0]], [[100.0, 0.0]], [[100.0, 0.0]])  # flew from (70, -10)
    assert routes.legs(routes.advance(s, PARAMS)).tolist() == [2]
    assert routes.legs(routes.advance(far, PARAMS)).tolist() == [1]


def test_several_waypoints_in_one_step():
    routes = Routes([[(0, 0), (1, 0), (2, 0), (3, 0), (100, 0)]], capture_radius=0.1)
    s = State([[3.5, 0.0]], [[1.0, 0.0]], [[1.0, 0.0]])
    assert routes.legs(routes.advance(s, PARAMS)).tolist() == [4]


def test_final_waypoint_is_the_goal_and_arrival_removes_the_agent():
    routes = Routes([[(0, 0), (50, 0)], [(0, 20), (20, 20), (20, 60)]], capture_radius=5.0)
    traj, _ = fly(routes, steps=1000)
    assert traj.all_arrived and traj.final.n == 0
    assert traj.arrival_times[0] < traj.arrival_times[1]


def test_pushed_agent_does_not_orbit():
    """Without damping an agent with sideways velocity orbits its waypoint; c2 > 0 lets it settle."""
    routes = Routes([[(0, 0), (60, 0), (60, 200)]], capture_radius=0.5)
    s = State([[0.0, 0.0]], [[0.0, 6.0]], [[60.0, 0.0]])
    traj, _ = fly(routes, steps=1500, state=s)
    assert traj.all_arrived


@settings(max_examples=10, deadline=None)
@given(st.permutations(range(6)), st.integers(0, 2**32 - 1))
def test_rows_follow_ids_through_permutations(perm, seed):
    rng = np.random.default_rng(seed)
    waypoints = [np.cumsum(rng.uniform(-50, 50, (4, 2)), axis=0) for _ in range(6)]
    routes = Routes(waypoints, ids=np.arange(10, 16), capture_radius=5.0)
    s = routes.start(speed=1.0)
    moved = State(s.positions + rng.normal(0, 30, s.positions.shape), s.velocities, s.goals, s.ids)
    straight = routes.advance(moved, PARAMS)
    shuffled = routes.advance(moved.take(np.array(perm)), PARAMS)
    assert np.array_equal(shuffled.goals, straight.goals[list(perm)])
    assert np.array_equal(routes.legs(shuffled), routes.legs(straight)[list(perm)])


def test_ids_survive_removals():
    # agent 5 arrives first; agent 9 keeps its own route afterwards
    routes = Routes([[(0, 0), (20, 0)], [(0, 30), (100, 30), (100, 130)]], ids=[5, 9], capture_radius=5.0)
    traj, legs = fly(routes, steps=1200, record_legs=True)
    assert traj.all_arrived
    assert traj.arrival_times[0] < traj.arrival_times[1]
    after = [frame[9] for frame in legs if 5 not in frame and 9 in frame]
    assert after and after == sorted(after) and set(after) <= {1, 2}


def test_zero_length_route_arrives_at_once():
    routes = Routes([[(3, 4)]], capture_radius=1.0)
    traj, _ = fly(routes, steps=3)
    assert traj.all_arrived and traj.steps == 1


def test_plan_routes_around_zones_are_valid():
    import nfz

    square = [(100, -50), (200, -50), (200, 50), (100, 50)]
    routes = Routes.plan([(0, 0), (0, 10)], [(300, 0), (300, 20)], [square], margin=10.0)
    for w, count in zip(routes.waypoints, routes.counts, strict=True):
        assert nfz.validate_route(w[:count], [square], margin=10.0) == []
    robust = Routes.plan([(0, 0)], [(300, 0)], [square], margin=10.0, planner="furthest-vertex-robust")
    assert robust.lengths[0] >= routes.lengths[0] - 1e-9


def test_migration_cruises_at_c1_over_c2():
    routes = Routes([[(0, 0), (2000, 0)]], capture_radius=5.0)
    traj, _ = fly(routes, steps=600)
    speed = np.linalg.norm(traj.velocities[-1, 0])
    assert speed == pytest.approx(MIGRATION.cruise_speed, rel=1e-3)


def test_migration_refuses_the_linear_term():
    routes = Routes([[(0, 0), (20, 0)]])
    with pytest.raises(InvalidParameterError, match=r"c1=0\.05"):
        flocking.simulate(routes.start(), Params(), steps=1, pipeline=routes.pipeline(terms=[MIGRATION]))


@pytest.mark.parametrize(
    ("build", "error", "match"),
    [
        (lambda: Routes([[(0, 0), (1, 0), (2, 0), (1, 0), (5, 5)]]), InvalidStateError, "revisits"),
        (lambda: Routes([[(0, 0), (np.nan, 0)]]), InvalidStateError, "finite"),
        (lambda: Routes([[(0, 0), (1, 0)], [(0, 0, 0), (1, 0, 0)]]), InvalidStateError, "dimension 2"),
        (lambda: Routes([[(0, 0), (1, 0)]], capture_radius=-1.0), InvalidParameterError, "capture_radius"),
        (lambda: Routes([[(0, 0), (1, 0)]] * 2, ids=[1, 1]), InvalidStateError, "distinct"),
        (
            lambda: Routes([[(0, 0), (1, 0)]], ids=np.array([2**63 + 5], dtype=np.uint64)),
            InvalidStateError,
            "int64",
        ),
        (lambda: Migration(c1=1.0, c2=0.0), InvalidParameterError, "c2"),
        # regressions: these raised numpy's ValueError, or flew backwards / failed deep in nfz
        (lambda: Routes([[(0, 0), (1,)]]), InvalidStateError, r"routes\[0\]"),
        (lambda: Routes([["a", "b"]]), InvalidStateError, r"routes\[0\]"),
        (lambda: Routes([[(0, 0), (1, 0)]]).start(speed=-1.0), InvalidParameterError, "speed"),
        (lambda: Routes([[(0, 0), (1, 0)]]).start(speed=np.nan), InvalidParameterError, "speed"),
        (lambda: Routes.plan([(0, 0, 0)], [(9, 0, 0)], [], margin=1.0), InvalidStateError, r"\(k, 2\)"),
        (lambda: Routes.plan([(np.nan, 0)], [(9, 0)], [], margin=1.0), InvalidStateError, "origins"),
        (lambda: Routes.plan([(0, 0)], [(9, 0)], [], margin=-1.0), InvalidParameterError, "margin"),
        (
            lambda: Routes.plan([(0, 0)], [(9, 0)], [], margin=1.0, planner="nope"),
            InvalidParameterError,
            "nope",
        ),
    ],
)
def test_bad_arguments_raise(build, error, match):
    with pytest.raises(error, match=match):
        build()


def test_unknown_agent_or_goal_raises():
    routes = Routes([[(0, 0), (10, 0)]], ids=[4])
    with pytest.raises(InvalidStateError, match="agent id 5 has no route"):
        routes.legs(State([[0.0, 0.0]], goals=[[10.0, 0.0]], ids=[5]))
    with pytest.raises(InvalidStateError, match="not on its route"):
        routes.legs(State([[0.0, 0.0]], goals=[[11.0, 0.0]], ids=[4]))


def test_three_dimensional_routes():
    routes = Routes([[(0, 0, 0), (50, 0, 20), (50, 50, 20)]], capture_radius=10.0)
    traj, _ = fly(routes, steps=1000)
    assert traj.all_arrived


def test_direction_coefficient_aims_at_the_current_waypoint():
    """The autopilot sees the current waypoint as the target: c_d compares neighbours with v_opt towards it,
    not towards the destination."""
    # agent 0 flies north to its first waypoint, then east; agent 1 beside it flies north
    routes = Routes([[(0, 0), (0, 100), (100, 100)], [(7.5, 0), (7.5, 200)]], capture_radius=5.0)
    s = routes.start(speed=5.0)
    obs = flocking.sense(s, flocking.select_stage(s, PARAMS), PARAMS)
    assert obs.targets[0].tolist() == [0.0, 100.0]
    u_route = flocking.flocking_control(
        obs.positions, obs.velocities, obs.targets, obs.i, obs.j, obs.dq, obs.dp, params=PARAMS, mutual=True
    )
    destination = np.array([[100.0, 100.0], [7.5, 200.0]])
    u_goal = flocking.flocking_control(
        obs.positions, obs.velocities, destination, obs.i, obs.j, obs.dq, obs.dp, params=PARAMS, mutual=True
    )
    # towards the waypoint the neighbour flies the same way (c_d = 1): stronger attraction towards it (+x)
    assert u_route[0, 0] > u_goal[0, 0] > 0.0


@pytest.mark.parametrize("ids", [[2, 0, 1], [10**12, 5, -7]])
def test_rows_by_id_dense_and_sparse(ids):
    routes = Routes([[(0, 0), (1, 0)], [(0, 5), (1, 5)], [(0, 9), (1, 9)]], ids=ids)
    assert routes.rows(ids[::-1]).tolist() == [2, 1, 0]
    with pytest.raises(InvalidStateError, match="agent id 3 has no route"):
        routes.rows([ids[0], 3])


def test_sharp_turn_is_not_skipped_from_the_outer_side():
    """Regression (found by hypothesis): at a 172-degree turn the bisector plane is nearly parallel to the
    leg in, and an agent 2.4 m to its outer side counted as past the corner 32 m before it."""
    route = [(0.0, 0.0), (21.61209223, 33.65883939), (61.61209223, 33.65883939), (22.01239237, 39.30363971)]
    routes = Routes([route], capture_radius=10.0)
    traj, _ = fly(routes, steps=2000)
    path = traj.positions[:, 0][~np.isnan(traj.positions[:, 0, 0])]
    assert traj.all_arrived
    assert np.linalg.norm(path - route[2], axis=1).min() < 10.0  # was 28 m
