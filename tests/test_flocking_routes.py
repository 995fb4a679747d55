"""Tests of flocking.routes: waypoint advance, arrival, id bookkeeping and the bounded migration term."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flocking
from evaluation.corners import to_route as _to_route  # brute-force distance to a polyline
from flocking import (
    InvalidParameterError,
    InvalidStateError,
    Migration,
    Params,
    RouteFollowing,
    Routes,
    State,
)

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


# --- RouteFollowing: the legs are held within the vehicle's limits (issue 13) --------------------------


def _fly_corner(vehicle, angle_deg: float, legs: tuple[float, float]):
    """A lone `vehicle` at cruise on the route (-l1, 0) -> (0, 0) -> l2 (cos, sin)(angle), with the
    preset's physics and route following; returns (trajectory, route, term)."""
    from flocking import vehicles

    params, migration = vehicles.physics(vehicle, dt=min(0.25, vehicle.tau))
    term = RouteFollowing.from_migration(Routes([[(0, 0), (1, 0)]]), migration)
    l1, l2 = legs[0] * term.lookahead, legs[1] * term.lookahead
    t = np.radians(angle_deg)
    route = np.array([(-l1, 0.0), (0.0, 0.0), (l2 * np.cos(t), l2 * np.sin(t))])
    routes = Routes([route], capture_radius=10.0 * vehicle.length_scale)
    term = routes.following(migration)
    steps = int(3.0 * (l1 + l2) / term.cruise_speed / params.dt)
    pipeline = routes.pipeline(terms=[term])
    traj = flocking.simulate(routes.start(speed=term.cruise_speed), params, steps=steps, pipeline=pipeline)
    return traj, route, term


@settings(max_examples=12, deadline=None)
@given(
    vehicle=st.sampled_from(["PAV", "SMALL_DRONE"]),
    angle=st.floats(-178.0, 178.0).filter(lambda a: abs(a) >= 1.0),
    legs=st.tuples(st.floats(2.0, 5.0), st.floats(3.0, 5.0)),
)
def test_following_holds_a_corner_within_the_limits(vehicle, angle, legs):
    """A lone vehicle turning a corner of `angle` degrees with the preset's route following: it arrives,
    its applied acceleration never exceeds the term's ``a_turn`` (the migration's share of max_accel),
    it turns the corner without orbiting (its heading varies by less than the turn plus 60 degrees; an
    orbit adds 360), and it stays within ``L sin(|angle| / 2)`` of the route, the depth of the chord
    between the route's points a lookahead ``L`` before and after the corner (measured: at most 0.57 of
    it, at small angles)."""
    from flocking import metrics, vehicles

    traj, route, term = _fly_corner(getattr(vehicles, vehicle), angle, legs)
    assert traj.all_arrived
    accel = float(np.nanmax(metrics.comfort(traj).accel_max))
    assert accel <= term.accel * (1.0 + 1e-9) <= getattr(vehicles, vehicle).max_accel
    q, v = traj.positions[:, 0], traj.velocities[:, 0]
    flown = np.isfinite(q[:, 0])
    heading = np.unwrap(np.arctan2(v[flown, 1], v[flown, 0]))
    assert np.degrees(np.abs(np.diff(heading)).sum()) < abs(angle) + 60.0
    bound = term.lookahead * np.sin(np.radians(abs(angle)) / 2.0)
    assert _to_route(q[flown], route).max() <= bound + 1.0


def test_following_settles_on_the_leg_after_a_corner():
    """After a 45 degree corner the PAV preset is back within 20 m of the new leg within 30 s (the
    migration alone took 292 s and overshot by 1,063 m; measured with the following: 105 m, 19 s)."""
    from flocking import vehicles

    traj, route, term = _fly_corner(vehicles.PAV, 45.0, (3.0, 5.0))
    q = traj.positions[:, 0]
    flown = np.isfinite(q[:, 0])
    far = _to_route(q[flown], route) >= 20.0
    corner = 3.0 * term.lookahead / term.cruise_speed  # when the agent would pass the corner at cruise
    assert traj.times[flown][far].max() - corner < 30.0


@settings(max_examples=20, deadline=None)
@given(route=polylines(max_points=5), point=st.tuples(st.floats(-50, 150), st.floats(-50, 150)),
       leg=st.integers(1, 4), distance=st.floats(0.0, 400.0))  # fmt: skip
def test_lookahead_is_on_the_route_distance_ahead(route, point, leg, distance):
    """:meth:`Routes.lookahead` against an arc-length oracle: the point at arc length ``s + distance``
    (``s`` the foot point's, clamped to the leg), clamped to the goal."""
    leg = min(leg, len(route) - 1)
    routes = Routes([route])
    q = np.array([point])
    got = routes.lookahead(q, route[leg][None], [0], distance=distance)[0]
    a, b = route[leg - 1], route[leg]
    u = (b - a) / np.linalg.norm(b - a)
    lengths = np.linalg.norm(np.diff(route, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(lengths)])
    target = min(s[leg - 1] + np.clip((q[0] - a) @ u, 0.0, lengths[leg - 1]) + distance, s[-1])
    k = min(int(np.searchsorted(s, target, side="right")), len(route) - 1)
    expected = route[k - 1] + (target - s[k - 1]) * (route[k] - route[k - 1]) / lengths[k - 1]
    assert np.allclose(got, expected, atol=1e-9 * (1.0 + s[-1]))


def test_following_holds_its_gains_and_refuses_bad_input():
    routes = Routes([[(0, 0), (3000, 0)]])
    term = RouteFollowing(routes, cruise_speed=30.0, accel=1.5)
    assert (term.lookahead, term.turn_radius, term.gain) == (600.0, 600.0, pytest.approx(0.2))
    assert term.for_routes(Routes([[(0, 0), (1, 0)]])).gain == term.gain
    for kwargs, name in (
        ({"cruise_speed": 0.0, "accel": 1.0}, "cruise_speed"),
        ({"cruise_speed": 1.0, "accel": -1.0}, "accel"),
        ({"cruise_speed": 1.0, "accel": 1.0, "lookahead": np.nan}, "lookahead"),
        ({"cruise_speed": 1.0, "accel": 1.0, "gain": 0.0}, "gain"),
    ):
        with pytest.raises(InvalidParameterError, match=f"`{name}`"):
            RouteFollowing(routes, **kwargs)
    with pytest.raises(InvalidParameterError, match="`routes`"):
        RouteFollowing([[(0, 0), (1, 0)]], cruise_speed=1.0, accel=1.0)
    with pytest.raises(InvalidParameterError, match="`migration`"):
        RouteFollowing.from_migration(routes, "fast")
    with pytest.raises(InvalidParameterError, match="`distance`"):
        routes.lookahead([[0.0, 0.0]], [[3000.0, 0.0]], [0], distance=-1.0)
    q = np.zeros((1, 2))
    none = np.zeros(0, dtype=np.intp)
    blind = flocking.Observations(q, q, np.array([[3000.0, 0.0]]), none, none, q[:0], q[:0], True)
    with pytest.raises(InvalidStateError, match="ids"):
        term(blind, PARAMS)
    with pytest.raises(InvalidParameterError, match=r"c1=0\.05"):
        term(blind, Params())


def test_following_is_permutation_invariant_and_follows_ids():
    """The term's output follows the agents by id whatever the order of the rows."""
    routes = Routes([[(0, 0), (1000, 0), (1000, 900)], [(0, 50), (-800, 50)], [(5, 5), (5, 700)]])
    term = RouteFollowing(routes, cruise_speed=10.0, accel=1.0)
    rng = np.random.default_rng(3)
    q = rng.uniform(-100, 100, (3, 2))
    p = rng.uniform(-5, 5, (3, 2))
    goals = np.array([[1000.0, 0.0], [-800.0, 50.0], [5.0, 700.0]])
    none = np.zeros(0, dtype=np.intp)

    def call(order):
        obs = flocking.Observations(q[order], p[order], goals[order], none, none, q[:0], q[:0], True,
                                    ids=np.arange(3)[order])  # fmt: skip
        return term(obs, PARAMS)

    base = call(np.arange(3))
    order = np.array([2, 0, 1])
    assert np.array_equal(call(order), base[order])


def test_following_yields_to_the_right_hand_rule_when_blocked():
    """A stalled agent with a neighbour between it and its goal (blocked to a degree of 1/2 or more)
    gets the migration of the same cruise and pull; an agent making progress gets the route following;
    without `yield_to` both get the route following."""
    routes = Routes([[(0, 0), (5000, 0)], [(150, 0), (-5000, 0)]])
    rule = flocking.RightHandRule(cruise_speed=30.0)
    term = RouteFollowing(routes, cruise_speed=30.0, accel=1.5, yield_to=rule)
    plain = RouteFollowing(routes, cruise_speed=30.0, accel=1.5)
    params = Params(c1=0.0, c2=0.0, d=150.0, r=180.0, max_accel=3.0, tau=1.0, dt=0.25)
    q = np.array([[0.0, 0.0], [120.0, 0.0]])
    goals = np.array([[5000.0, 0.0], [-5000.0, 0.0]])
    i, j = np.array([0]), np.array([1])
    for p, blocked in ((np.zeros((2, 2)), True), (np.array([[30.0, 0.0], [-30.0, 0.0]]), False)):
        obs = flocking.Observations(q, p, goals, i, j, q[j] - q[i], p[j] - p[i], True, ids=np.arange(2))
        assert (rule.blocked(obs, params) >= 0.5).all() == blocked
        expected = term.migration(obs, params) if blocked else plain(obs, params)
        assert np.allclose(term(obs, params), expected, rtol=0.0, atol=1e-12)
    with pytest.raises(InvalidParameterError, match="`yield_to`"):
        RouteFollowing(routes, cruise_speed=30.0, accel=1.5, yield_to="right")
