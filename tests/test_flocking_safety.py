"""Tests of flocking.safety: the safety filter keeps the protected radius and the zones' margin exactly on
whole trajectories within the acceleration bound, leaves safe commands alone, and resolves deadlocks."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import partialmethod

import numpy as np
import pytest
from hypothesis import Phase, assume, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize
from shapely.geometry import Point, Polygon

from flocking import (
    InfeasibleStartError,
    InvalidParameterError,
    Observations,
    Params,
    Pipeline,
    Routes,
    SafetyFilter,
    State,
    scenarios,
    simulate,
    step,
    vehicles,
)
from flocking._backup import StopPlan
from flocking._braking import JerkPlan, plan_distance, table_column
from flocking._pairrows import _PairRows
from flocking.safety import solve_qp
from flocking.sim import select_stage, sense

from .helpers import backup_by_steps
from .strategies import star_polygons

# whole simulations: no shrinking (minutes per failing example); a failure prints its example
EXAMPLES = settings(max_examples=15, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate))
ZONE_EXAMPLES = settings(EXAMPLES, max_examples=6)


def _observe(state: State, params: Params) -> Observations:
    return sense(state, select_stage(state, params), params)


def _min_pair_distance(positions: np.ndarray) -> float:
    """Smallest distance between two agents over all frames (NaN rows of arrived agents ignored)."""
    n = positions.shape[1]
    i, j = np.triu_indices(n, 1)
    d = np.linalg.norm(positions[:, i] - positions[:, j], axis=2)
    return float(np.nanmin(d)) if np.isfinite(d).any() else math.inf


def _peak_accel(traj, dt: float) -> float:
    a = np.linalg.norm(np.diff(traj.velocities, axis=0), axis=2) / dt
    return float(np.nanmax(a)) if np.isfinite(a).any() else 0.0


def _peak_jerk(traj, dt: float) -> float:
    """Largest norm of the change of the applied acceleration per second, from the recorded velocities
    (every step saved; the first step starts from the initial state's zero acceleration)."""
    a = np.diff(traj.velocities, axis=0) / dt
    a = np.concatenate([np.zeros_like(a[:1]), a])
    j = np.linalg.norm(np.diff(a, axis=0), axis=2) / dt
    return float(np.nanmax(j)) if np.isfinite(j).any() else 0.0


@st.composite
def encounters(draw, n: int, jerk: bool = False, max_speed: float = math.inf):
    """`n` agents in a 200 m box with random velocities and goals, a random acceleration bound, lag and
    protected radius (and with `jerk`, a jerk bound that reverses the acceleration in 0.2-2 s; with a
    finite `max_speed`, the filter's default flies the common stop backup), starting inside the filter's
    safe set."""
    a_max = draw(st.floats(1.0, 5.0))
    max_jerk = a_max * draw(st.floats(1.0, 10.0)) if jerk else math.inf
    ds = draw(st.floats(1.0, 8.0))
    tau = draw(st.sampled_from([0.0, 0.0, 0.3]))
    coords = st.floats(-100.0, 100.0)
    q = np.array([[draw(coords), draw(coords)] for _ in range(n)])
    goals = np.array([[draw(coords), draw(coords)] for _ in range(n)])
    speed = st.floats(-8.0, 8.0)
    v = np.array([[draw(speed), draw(speed)] for _ in range(n)])
    params = Params(
        max_accel=a_max, max_jerk=max_jerk, max_speed=max_speed, tau=tau, sensor_range=1e4, c1=0.1, c2=0.3
    )
    state = State(q, v, goals)
    filt = SafetyFilter(ds)
    assume(filt.check(state, params).count == 0)
    return state, params, filt


def _run(state, params, filt, steps=150):
    return simulate(state, params, steps=steps, pipeline=Pipeline(safety=filt), stop_when_arrived=True)


@EXAMPLES
@given(encounters(2))
def test_pairs_keep_protected_radius(case):
    state, params, filt = case
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_pairs == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)


@EXAMPLES
@given(encounters(2, jerk=True))
def test_pairs_keep_protected_radius_with_jerk_bound(case):
    # proved (module docstring): each agent has one row, whose braking plan is always admissible
    state, params, filt = case
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_pairs == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)
    assert _peak_jerk(traj, params.dt) <= params.max_jerk * (1 + 1e-9) + 1e-9


@EXAMPLES
@given(encounters(3, jerk=True, max_speed=20.0))
def test_three_agents_keep_protected_radius_with_jerk_bound(case):
    # the common stop backup (the default with a speed bound): proved for any number of rows
    state, params, filt = case
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_pairs == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    _assert_within_the_bounds(traj, params)


@settings(max_examples=8, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(encounters(6, jerk=True, max_speed=20.0))
def test_small_swarms_keep_protected_radius_with_jerk_bound(case):
    state, params, filt = case
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_pairs == 0
    assert filt.record.short_range == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    _assert_within_the_bounds(traj, params)


@settings(max_examples=20, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(encounters(6, jerk=True, max_speed=20.0))
def test_rows_beyond_the_cap_of_k_still_hold(case):
    # with k=1 each agent's first QP keeps one row; a command that breaks a row left out sends the agent
    # back to a QP with every row it has (circle-64 at the PAV preset left the safe set 8 times with
    # k=6 before that): the guarantee does not depend on the cap
    state, params, filt = case
    filt = SafetyFilter(filt.protected_radius, k=1)
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_pairs == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    _assert_within_the_bounds(traj, params)


@settings(max_examples=8, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(encounters(6, jerk=True))
def test_small_swarms_with_pair_plans_keep_protected_radius_without_fallback(case):
    # the per-pair plans (no speed bound): a single row is proved, but an agent squeezed between two
    # neighbours can have jointly infeasible rows (a fallback, counted; e.g. 2 in a six-agent case that
    # hypothesis found): without a fallback the protected radius holds
    state, params, filt = case
    traj = _run(state, params, filt)
    assert filt.backup == "auto" and not math.isfinite(params.max_speed)
    if filt.record.fallbacks == 0 and filt.record.infeasible_pairs == 0:
        assert _min_pair_distance(traj.positions) >= filt.protected_radius
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)
    assert _peak_jerk(traj, params.dt) <= params.max_jerk * (1 + 1e-9) + 1e-9


def _bounded_sense(position_error, velocity_error):
    """A sense stage whose every relative measurement errs by at most the given bounds (uniform in the
    disk): each agent measures each neighbour on its own."""

    def stage(state, pairs, params, *, rng=None):
        o = sense(state, pairs, params)
        i, j = np.concatenate([o.i, o.j]), np.concatenate([o.j, o.i])
        dq, dp = np.concatenate([o.dq, -o.dq]), np.concatenate([o.dp, -o.dp])

        def disk(n, radius):
            x = rng.normal(size=(n, 2))
            x /= np.linalg.norm(x, axis=1)[:, None]
            return x * radius * rng.uniform(0.0, 1.0, (n, 1)) ** 0.5

        dq, dp = dq + disk(len(i), position_error), dp + disk(len(i), velocity_error)
        return Observations(o.positions, o.velocities, o.targets, i, j, dq, dp, False, o.accelerations)

    return stage


@EXAMPLES
@given(encounters(3, jerk=True), st.floats(0.1, 2.0), st.floats(0.1, 2.0), st.integers(0, 2**32 - 1))
def test_bounded_sensor_errors_keep_protected_radius(case, position_error, velocity_error, seed):
    state, params, plain = case
    filt = SafetyFilter(plain.protected_radius, position_error=position_error, velocity_error=velocity_error)
    assume(filt.check(state, params).count == 0)
    pipeline = Pipeline(safety=filt, sense=_bounded_sense(position_error, velocity_error))
    rng = np.random.default_rng(seed)
    traj = simulate(state, params, steps=150, pipeline=pipeline, stop_when_arrived=True, rng=rng)
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)
    assert _peak_jerk(traj, params.dt) <= params.max_jerk * (1 + 1e-9) + 1e-9


def test_pav_circle_swap_keeps_separation_within_the_bounds():
    sc = scenarios.circle_swap(8)
    traj = sc.run()
    record = sc.pipeline.safety.record
    assert traj.all_arrived
    assert record.fallbacks == 0
    assert record.infeasible_pairs == 0
    assert _min_pair_distance(traj.positions) >= sc.protected_radius
    assert _peak_accel(traj, sc.params.dt) <= sc.params.max_accel * (1 + 1e-9)
    assert _peak_jerk(traj, sc.params.dt) <= sc.params.max_jerk * (1 + 1e-9) + 1e-9


@settings(max_examples=30, deadline=None)
@given(
    st.integers(0, 10_000),
    st.floats(0.02, 0.9),
    st.sampled_from([0.0, 0.5]),
    st.sampled_from([math.inf, 6.0]),
)
def test_jerk_never_exceeds_bound(seed, fraction, tau, max_speed):
    # the actuator alone, without a filter: any commands (the flocking control of a dense random crowd),
    # with a jerk bound below the unbounded run's peak so that it binds (a bound drawn on its own could
    # lie above that peak: hypothesis found one at 18 m/s^3 against a peak of 17.75)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-20, 20, (6, 2))
    v = rng.uniform(-5, 5, (6, 2))
    params = Params(max_accel=4.0, tau=tau, max_speed=max_speed, c1=0.3)
    goals = rng.uniform(-40, 40, (6, 2))
    loose = simulate(State(q, v, goals), params, steps=100)
    max_jerk = fraction * _peak_jerk(loose, params.dt)
    assume(max_jerk > 0.0)
    params = replace(params, max_jerk=max_jerk)
    traj = simulate(State(q, v, goals), params, steps=100)
    assert _peak_jerk(traj, params.dt) <= max_jerk * (1 + 1e-9) + 1e-9
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)


@pytest.mark.parametrize("safety", [False, True])
def test_infinite_jerk_is_bit_identical(safety):
    # with max_jerk = inf the last acceleration is never read: a state carrying any gives the same run
    rng = np.random.default_rng(7)
    q = rng.uniform(-30, 30, (5, 2))
    v = rng.uniform(-3, 3, (5, 2))
    goals = -q
    params = Params(max_accel=2.5, sensor_range=1e4, c1=0.1, c2=0.3)
    pipeline = Pipeline(safety=SafetyFilter(2.0) if safety else None)
    a = simulate(State(q, v, goals), params, steps=80, pipeline=pipeline)
    b = simulate(
        State(q, v, goals, accelerations=rng.uniform(-9, 9, (5, 2))), params, steps=80, pipeline=pipeline
    )
    assert np.array_equal(a.positions, b.positions, equal_nan=True)
    assert np.array_equal(a.velocities, b.velocities, equal_nan=True)


@EXAMPLES
@given(encounters(3))
def test_three_agents_keep_protected_radius(case):
    state, params, filt = case
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)


@EXAMPLES
@given(
    star_polygons(center=(0, 0), radius=30, convex=True),
    st.floats(0.0, 5.0),
    st.floats(0.0, 2 * math.pi),
    st.floats(1.0, 10.0),
    st.floats(1.0, 4.0),
)
def test_zones_margin_never_entered(zone, margin, angle, speed, a_max):
    poly = Polygon(zone.exterior.coords)
    direction = np.array([math.cos(angle), math.sin(angle)])
    # start outside the zone, flying straight at it, goal on the far side
    start = direction * 80.0
    params = Params(max_accel=a_max, c1=0.2, c2=0.5, sensor_range=1e4)
    state = State([start], [-speed * direction], [-start])
    filt = SafetyFilter(1.0, zones=[np.asarray(zone.exterior.coords)], zone_margin=margin)
    assume(filt.check(state, params).count == 0)
    traj = simulate(state, params, steps=200, pipeline=Pipeline(safety=filt))
    points = traj.positions[:, 0]
    points = points[np.isfinite(points).all(axis=1)]
    assert filt.record.fallbacks == 0
    assert min(poly.distance(Point(p)) for p in points) >= margin
    assert not any(poly.contains(Point(p)) for p in points)
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)


def _zone_run(zone, margin, angle, speed, a_max, jerk, max_speed=math.inf, backup="auto"):
    """An agent flying straight at `zone` (goal on the far side) with the filter and a jerk bound of
    `jerk` times `a_max`: (clearance from the margin over the run, the filter), or None if the start is
    infeasible."""
    direction = np.array([math.cos(angle), math.sin(angle)])
    start = direction * 80.0
    params = Params(
        max_accel=a_max, max_jerk=jerk * a_max, max_speed=max_speed, c1=0.2, c2=0.5, sensor_range=1e4
    )
    state = State([start], [-speed * direction], [-start])
    zones = [np.asarray(zone.exterior.coords)]
    filt = SafetyFilter(1.0, zones=zones, zone_margin=margin, backup=backup)
    if filt.check(state, params).count:
        return None
    traj = simulate(state, params, steps=200, pipeline=Pipeline(safety=filt), save_every=1)
    points = traj.positions[:, 0]
    points = points[np.isfinite(points).all(axis=1)]
    poly = Polygon(zone.exterior.coords)
    clearance = min(poly.distance(Point(p)) for p in points) - margin
    assert not any(poly.contains(Point(p)) for p in points) or clearance < 0.0
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)
    assert _peak_jerk(traj, params.dt) <= params.max_jerk * (1 + 1e-9) + 1e-9
    speeds = np.linalg.norm(traj.velocities, axis=2)
    assert np.nanmax(speeds) <= params.max_speed * (1 + 1e-12)
    return clearance, filt


@ZONE_EXAMPLES
@given(
    star_polygons(center=(0, 0), radius=30, convex=True),
    st.floats(0.0, 5.0),
    st.floats(0.0, 2 * math.pi),
    st.floats(1.0, 10.0),
    st.floats(1.0, 4.0),
    st.floats(1.0, 10.0),
)
def test_zones_margin_never_entered_with_jerk_bound(zone, margin, angle, speed, a_max, jerk):
    # a convex zone is one piece, one row: proved (module docstring)
    run = _zone_run(zone, margin, angle, speed, a_max, jerk)
    assume(run is not None)
    clearance, filt = run
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_zones == 0
    assert clearance >= 0.0


@ZONE_EXAMPLES
@given(
    star_polygons(center=(0, 0), radius=30),
    st.floats(0.0, 5.0),
    st.floats(0.0, 2 * math.pi),
    st.floats(1.0, 10.0),
    st.floats(1.0, 4.0),
    st.floats(1.0, 10.0),
)
def test_nonconvex_zones_margin_never_entered_without_fallback(zone, margin, angle, speed, a_max, jerk):
    # each convex piece (triangle) is a valid row; rows of several pieces can squeeze an agent in a notch
    # (a fallback, counted: 3 of 187 adversarial runs, see the module docstring), otherwise the margin holds
    run = _zone_run(zone, margin, angle, speed, a_max, jerk)
    assume(run is not None)
    clearance, filt = run
    if filt.record.fallbacks == 0:
        assert clearance >= 0.0


@EXAMPLES
@given(
    st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=1, max_size=6),
    st.floats(0.0, 1.5),
)
def test_safe_command_unchanged(points, fraction):
    # agents far apart (more than the filter's reach) and any nominal within the bound: untouched
    q = np.array(points)
    keep = [0]
    for k in range(1, len(q)):
        if all(np.linalg.norm(q[k] - q[m]) > 60.0 for m in keep):
            keep.append(k)
    q = q[keep]
    rng = np.random.default_rng(len(q))
    v = rng.uniform(-3, 3, q.shape)
    params = Params(max_accel=2.0, sensor_range=1e4)
    state = State(q, v, q + 10.0)
    obs = _observe(state, params)
    nominal = rng.normal(size=q.shape)
    nominal *= fraction * params.max_accel / np.linalg.norm(nominal, axis=1)[:, None]
    filt = SafetyFilter(2.0)
    out = filt.filter(obs, nominal, params)
    norms = np.linalg.norm(nominal, axis=1)
    expected = nominal * np.minimum(1.0, params.max_accel / np.maximum(norms, 1e-300))[:, None]
    assert not out.changed.any()
    np.testing.assert_allclose(out.accelerations, expected, rtol=0, atol=1e-12)
    commands = v + params.dt * nominal
    assert filt.commands(obs, commands, params) is commands


def test_hook_absent_is_bit_identical():
    s = State([[0.0, 0.0], [3.0, 0.0], [1.0, 4.0]], [[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0]], [[30.0, 0.0]] * 3)
    a = step(s, Params())
    b = step(s, Params(), pipeline=Pipeline(safety=None))
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.velocities, b.velocities)


@EXAMPLES
@given(st.integers(0, 10_000), st.integers(2, 7))
def test_permutations(seed, n):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-15, 15, (n, 2))
    v = rng.uniform(-4, 4, (n, 2))
    goals = rng.uniform(-50, 50, (n, 2))
    nominal = rng.uniform(-3, 3, (n, 2))
    params = Params(max_accel=2.5, sensor_range=1e4)
    perm = rng.permutation(n)
    filt = SafetyFilter(1.0, k=8)
    a = filt.filter(_observe(State(q, v, goals), params), nominal, params)
    b = filt.filter(_observe(State(q[perm], v[perm], goals[perm]), params), nominal[perm], params)
    np.testing.assert_allclose(b.accelerations, a.accelerations[perm], rtol=0, atol=1e-9)
    assert np.array_equal(b.changed, a.changed[perm])


def _route_run(routes_xy, scale, a_max, ds, steps):
    params, migration = scenarios.pav_physics(scale)
    params = replace(params, max_accel=a_max, sensor_range=1e4)
    routes = Routes(routes_xy, capture_radius=10.0 * scale)
    filt = SafetyFilter(ds)
    pipeline = routes.pipeline(Pipeline(safety=filt), terms=[migration])
    traj = simulate(routes.start(speed=migration.cruise_speed), params, steps=steps, pipeline=pipeline)
    return traj, filt


@pytest.mark.parametrize("scale", [1.0, 5.0])
def test_head_on_resolves(scale):
    length = 80.0 * scale
    routes = [np.array([[-length, 0.0], [length, 0.0]]), np.array([[length, 0.0], [-length, 0.0]])]
    traj, filt = _route_run(routes, scale, 2.5, 3.0 * scale, 2000)
    assert traj.all_arrived
    assert traj.steps < 1000  # bounded: about twice the undisturbed flight
    assert _min_pair_distance(traj.positions) >= 3.0 * scale
    assert filt.record.fallbacks == 0


def test_circle_swap_resolves():
    n, scale = 8, 5.0
    angles = 2 * np.pi * np.arange(n) / n
    ends = 300.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    traj, filt = _route_run([np.vstack([e, -e]) for e in ends], scale, 2.5, 15.0, 3000)
    assert traj.all_arrived
    assert traj.steps < 1500
    assert _min_pair_distance(traj.positions) >= 15.0
    assert filt.record.fallbacks == 0
    assert _peak_accel(traj, 0.1) <= 2.5 * (1 + 1e-9)


def test_stopped_head_on_pair_resolves():
    # the flocking potential's own equilibrium: two agents at rest face to face, goals behind each other
    params = Params(max_accel=2.0, c1=0.1, c2=0.4, sensor_range=1e4)
    state = State([[0.0, 0.0], [6.0, 0.0]], goals=[[40.0, 0.0], [-34.0, 0.0]])
    plain = simulate(state, params, steps=1500)
    filt = SafetyFilter(2.0)
    traj = simulate(state, params, steps=1500, pipeline=Pipeline(safety=filt))
    assert not plain.all_arrived
    assert traj.all_arrived
    assert _min_pair_distance(traj.positions) >= 2.0


def _plan_by_steps(c, alpha, delta, beta, dt):
    """The largest closing distance of the braking plans, step by step (oracle of plan_distance)."""
    hold = [a if d == 0.0 else min(a, -beta) for a, d in zip(alpha, delta, strict=True)]
    best = total = 0.0
    for step_ in range(1, 1_000_000):
        acc = sum(max(a - step_ * d, k) for a, d, k in zip(alpha, delta, hold, strict=True))
        c += dt * acc
        total += dt * c
        best = max(best, total)
        if c < 0.0 and acc < 0.0:  # the contributions never rise again: closing is over
            return best
    raise AssertionError("the plan does not stop closing")


@settings(max_examples=300, deadline=None)
@given(
    c=st.floats(-60.0, 60.0),
    alpha=st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)),
    delta=st.tuples(st.floats(1e-3, 1.0), st.sampled_from([0.0, 0.01, 0.1, 0.5])),
    beta=st.floats(0.1, 3.0),
    dt=st.sampled_from([0.05, 0.1, 0.25, 1.0]),
)
def test_plan_distance_matches_plan_step_by_step(c, alpha, delta, beta, dt):
    alpha = (alpha[0], alpha[1] if delta[1] > 0.0 else 0.0)  # a static partner contributes nothing
    expected = _plan_by_steps(c, alpha, delta, beta, dt)
    one = np.ones(1)
    got = plan_distance(one * c, one * alpha[0], one * alpha[1], one * delta[0], one * delta[1], beta, dt)
    assert got[0] == pytest.approx(expected, rel=1e-9, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    a_max=st.floats(0.5, 5.0),
    jerk=st.floats(0.1, 50.0),
    share=st.floats(0.05, 1.0),
    dim=st.sampled_from([2, 3]),
)
def test_braking_plan_step_is_admissible(seed, a_max, jerk, share, dim):
    # the lemma behind feasibility: from any acceleration within the bound, the plan's next contribution
    # along any direction is reachable within the acceleration disk and the jerk disk of the QP
    rng = np.random.default_rng(seed)
    dt = 0.1
    plan = JerkPlan(a_max, jerk, dt, brake=a_max * (1 - 1e-3), share=share, disk=1 - 1e-9)
    m = 8
    previous = rng.normal(size=(m, dim))
    previous *= (a_max * rng.uniform(0.0, 1.0, m) ** 0.2 / np.linalg.norm(previous, axis=1))[:, None]
    previous[0] = -previous[0] / np.linalg.norm(previous[0]) * a_max  # on the bound
    unit = rng.normal(size=(m, dim))
    unit /= np.linalg.norm(unit, axis=1)[:, None]
    alpha = -np.einsum("md,md->m", unit, previous)
    kappa = np.minimum(alpha, -plan.beta)
    bound = np.maximum(alpha - plan.delta, kappa)
    g = -unit[:, None, :]
    _, ok = solve_qp(
        rng.normal(size=(m, dim)), g, bound[:, None], a_max * (1 - 1e-9),
        centre=previous, step=jerk * dt * (1 - 1e-9),
    )  # fmt: skip
    assert ok.all()


def _oracle(nominal, g, b, radius, centre=None, step=math.inf):
    cons = [{"type": "ineq", "fun": lambda u, r=r: b[r] - g[r] @ u} for r in range(len(b))]
    cons.append({"type": "ineq", "fun": lambda u: radius**2 - u @ u})
    starts = [np.zeros_like(nominal), nominal, -g.sum(axis=0)]
    if centre is not None:
        cons.append({"type": "ineq", "fun": lambda u: step**2 - (u - centre) @ (u - centre)})
        starts += [
            centre,
            centre + 0.5 * step * (nominal - centre) / max(np.linalg.norm(nominal - centre), 1e-9),
        ]
    best = None
    for x0 in starts:
        res = minimize(
            lambda u: (u - nominal) @ (u - nominal),
            x0,
            constraints=cons,
            method="SLSQP",
            options={"ftol": 1e-14, "maxiter": 500},
        )
        ok = (g @ res.x <= b + 1e-7).all() and res.x @ res.x <= radius**2 + 1e-7
        if centre is not None:
            ok = ok and (res.x - centre) @ (res.x - centre) <= step**2 + 1e-7
        if ok and (best is None or res.fun < best):
            best = res.fun
    return best


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 100_000), st.integers(1, 4), st.sampled_from([2, 3]))
def test_solver_matches_oracle(seed, k, dim):
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(1, k, dim))
    g /= np.linalg.norm(g, axis=2, keepdims=True)
    b = rng.uniform(-1.2, 1.0, (1, k))
    nominal = rng.uniform(-2, 2, (1, dim))
    u, ok = solve_qp(nominal, g, b, 1.0)
    cost = float(((u[0] - nominal[0]) ** 2).sum())
    best = _oracle(nominal[0], g[0], b[0], 1.0)
    if ok[0]:
        assert np.linalg.norm(u[0]) <= 1.0
        assert (g[0] @ u[0] <= b[0] + 1e-9).all()
        if best is not None:
            assert cost <= best + 1e-6
            assert best <= cost + 1e-6
    else:
        assert best is None


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 100_000), st.integers(0, 4), st.sampled_from([2, 3]))
def test_solver_with_jerk_disk_matches_oracle(seed, k, dim):
    # the feasible set is the intersection of ||u|| <= 1 and ||u - centre|| <= step, and k half-spaces
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(1, k, dim))
    g /= np.linalg.norm(g, axis=2, keepdims=True)
    b = rng.uniform(-1.2, 1.0, (1, k))
    nominal = rng.uniform(-2, 2, (1, dim))
    centre = rng.normal(size=(1, dim))
    centre *= rng.uniform(0.0, 1.0) / np.linalg.norm(centre)
    step = float(rng.uniform(0.05, 1.5))
    u, ok = solve_qp(nominal, g, b, 1.0, centre=centre, step=step)
    cost = float(((u[0] - nominal[0]) ** 2).sum())
    best = _oracle(nominal[0], g[0], b[0], 1.0, centre[0], step)
    if ok[0]:
        assert np.linalg.norm(u[0]) <= 1.0
        assert np.linalg.norm(u[0] - centre[0]) <= step * (1 + 1e-9)
        assert (g[0] @ u[0] <= b[0] + 1e-9).all()
        if best is not None:
            assert cost <= best + 1e-6
            assert best <= cost + 1e-6
    else:
        assert best is None


def test_infeasible_start_recorded_and_raises():
    params = Params(max_accel=1.0, sensor_range=1e4)
    # closing at 10 m/s from 12 m: far inside the braking distance
    state = State([[0.0, 0.0], [12.0, 0.0]], [[5.0, 0.0], [-5.0, 0.0]], [[50.0, 0.0], [-50.0, 0.0]])
    filt = SafetyFilter(2.0)
    found = filt.check(state, params)
    assert found.pairs.tolist() == [[0, 1]]
    step(state, params, pipeline=Pipeline(safety=filt))
    assert filt.record.infeasible_pairs == 2  # once per agent
    strict = SafetyFilter(2.0, on_infeasible="raise")
    with pytest.raises(InfeasibleStartError):
        strict.check(state, params)
    with pytest.raises(InfeasibleStartError):
        step(state, params, pipeline=Pipeline(safety=strict))


@pytest.mark.parametrize("max_jerk", [math.inf, 3.0])
def test_brake_fallback_brakes_within_the_bounds(max_jerk):
    # an agent squeezed between two others closing on it: its QP is infeasible; it brakes towards a stop
    params = Params(max_accel=1.0, max_jerk=max_jerk, sensor_range=1e4)
    q = [[0.0, 0.0], [-12.0, 0.0], [12.0, 0.0]]
    v = [[0.5, 1.0], [6.0, 0.0], [-6.0, 0.0]]
    previous = np.array([[0.0, 0.9], [0.0, 0.0], [0.0, 0.0]])
    state = State(q, v, q, accelerations=previous)
    filt = SafetyFilter(2.0, fallback="brake")
    out = filt.filter(_observe(state, params), np.zeros((3, 2)), params)
    assert out.fallback[0]
    a = out.accelerations[0]
    target = -state.velocities[0] / np.linalg.norm(state.velocities[0]) * params.max_accel * (1 - 1e-9)
    assert np.linalg.norm(a) <= params.max_accel * (1 + 1e-12)
    if math.isfinite(max_jerk):  # ramps towards braking as fast as the jerk bound allows
        step_ = max_jerk * params.dt
        assert np.linalg.norm(a - previous[0]) == pytest.approx(step_, rel=1e-12)
        gain = np.linalg.norm(previous[0] - target) - np.linalg.norm(a - target)
        assert gain == pytest.approx(step_, rel=1e-9)
    else:
        assert a @ state.velocities[0] < 0.0
        np.testing.assert_allclose(a, target, rtol=1e-12)


def test_start_inside_zone_recorded():
    square = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)]
    state = State([[50.0, 50.0], [200.0, 50.0]])
    found = SafetyFilter(1.0, zones=[square], zone_margin=5.0).check(state, Params(max_accel=2.0))
    assert found.zone_agents.tolist() == [0]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"protected_radius": -1.0}, "`protected_radius` must be finite and positive, but found -1.0."),
        ({"zone_margin": -2.0}, "`zone_margin` must be finite and non-negative, but found -2.0."),
        ({"k": 0}, "`k` must be a positive integer, but found 0."),
        ({"bias": 2.0}, "`bias` must be in [0, 1], but found 2.0."),
        ({"share": 0.0}, "`share` must be finite and positive, but found 0.0."),
        (
            {"position_error": -1.0},
            "`position_error` must be finite and non-negative, but found -1.0.",
        ),
        ({"velocity_error": math.inf}, "`velocity_error` must be finite and non-negative, but found inf."),
        ({"on_infeasible": "x"}, "`on_infeasible` must be one of 'record', 'raise', but found 'x'."),
        (
            {"fallback": "stop"},
            "`fallback` must be one of 'least-violation', 'brake', but found 'stop'.",
        ),
    ],
)
def test_bad_arguments_raise(kwargs, message):
    radius = kwargs.pop("protected_radius", 1.0)
    with pytest.raises(InvalidParameterError) as err:
        SafetyFilter(radius, **kwargs)
    assert str(err.value) == message


def test_unbounded_acceleration_raises():
    state = State([[0.0, 0.0]])
    with pytest.raises(InvalidParameterError, match="finite `max_accel`"):
        step(state, Params(), pipeline=Pipeline(safety=SafetyFilter(1.0)))
    with pytest.raises(TypeError, match="`safety` must be"):
        Pipeline(safety=3.0)  # type: ignore[arg-type]


@EXAMPLES
@given(st.integers(0, 10_000))
def test_pairs_keep_protected_radius_in_3d(seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-60, 60, (2, 3))
    v = rng.uniform(-5, 5, (2, 3))  # within max_speed: the actuator would otherwise clip it in one step
    params = Params(max_accel=2.0, sensor_range=1e4, c1=0.1, c2=0.3, max_speed=9.0)
    state = State(q, v, q[::-1].copy())
    filt = SafetyFilter(3.0)
    assume(filt.check(state, params).count == 0)
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert _min_pair_distance(traj.positions) >= 3.0
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)
    speeds = np.linalg.norm(traj.velocities, axis=2)
    assert np.nanmax(speeds[1:]) <= params.max_speed * (1 + 1e-12)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(0.0, 2.0 * math.pi),
    st.floats(0.1, 200.0),
    st.floats(0.01, 30.0),
    st.floats(0.0, 5.0),
    st.integers(0, 2**32 - 1),
)
def test_direction_error_bounds_what_the_two_agents_disagree_on(angle, length, e_p, e_v, seed):
    """Oracle: two agents measure the same pair with their own errors within the bounds; the gap and
    closing-speed inflation of either agent's row covers the difference between the projections of the
    true relative position, the true relative velocity and any acceleration within a_max on their two
    directions."""
    rng = np.random.default_rng(seed)
    a_max, dt = 3.0, 0.25

    def within(radius):
        x = rng.normal(size=2)
        return x / np.linalg.norm(x) * radius * rng.uniform() ** 0.5

    x = length * np.array([math.cos(angle), math.sin(angle)])
    w = rng.uniform(-40.0, 40.0, 2)
    x_i, x_j = x + within(e_p), x + within(e_p)
    assume(np.linalg.norm(x_i) > 0.0 and np.linalg.norm(x_j) > 0.0)
    m_i, m_j = x_i / np.linalg.norm(x_i), x_j / np.linalg.norm(x_j)
    filt = SafetyFilter(1.0, position_error=e_p, velocity_error=e_v)
    w_i = w + within(e_v)
    gap, closing = filt._direction_error(np.array([np.linalg.norm(x_i)]), w_i[None, :], a_max, dt, 1)
    assert abs(m_i @ x - m_j @ x) <= gap[0] * (1 + 1e-9) + 1e-9
    diff = np.linalg.norm(m_i - m_j)
    assert abs((m_i - m_j) @ w) + 2.0 * diff * a_max * dt <= closing[0] * (1 + 1e-9) + 1e-9
    exact = SafetyFilter(1.0, velocity_error=e_v)
    exact = exact._direction_error(np.array([length]), w[None, :], a_max, dt, 2)
    assert not np.any(exact[0]) and not np.any(exact[1])  # exact positions: one direction for both


# ---------------------------------------------------------------------------------------------------------
# the common stop backup (flocking._backup)


def _backup_plan(a_max, jerk_factor, max_speed, dt=0.1):
    return StopPlan(a_max, a_max * jerk_factor, dt, max_speed)


@settings(EXAMPLES, max_examples=40)
@given(
    a_max=st.floats(0.5, 5.0),
    jerk_factor=st.floats(1.0, 10.0),
    max_speed=st.floats(2.0, 40.0),
    dt=st.sampled_from([0.1, 0.25]),
    seed=st.integers(0, 2**32 - 1),
)
def test_stop_backup_keeps_the_bounds(a_max, jerk_factor, max_speed, dt, seed):
    # the law run step by step from random states within v_row and a_max (some aligned, the worst case):
    # acceleration, jerk and speed stay within the bounds on the whole backup, and the agent stops.
    # (An agent at full acceleration along its velocity gains a_max^2 / (2 J) before it can reverse:
    # max_speed must leave room for that.)
    max_speed += 2.0 * a_max / jerk_factor
    plan = _backup_plan(a_max, jerk_factor, max_speed, dt)
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(16, 2))
    v *= (plan.v_row * rng.uniform(0.0, 1.0, 16) ** 0.2 / np.linalg.norm(v, axis=1))[:, None]
    a = rng.normal(size=(16, 2))
    a *= (a_max * rng.uniform(0.0, 1.0, 16) ** 0.2 / np.linalg.norm(a, axis=1))[:, None]
    v[0] *= plan.v_row / np.linalg.norm(v[0])
    a[0] = v[0] / np.linalg.norm(v[0]) * a_max  # full speed, full acceleration along it
    a[1] = -a[0]
    v[1] = v[0]
    steps = int(60.0 / -math.log(plan.l1)) + 10  # 60 time constants
    for _ in range(steps):
        new = plan.command(v, a)
        assert (np.linalg.norm(new, axis=1) <= a_max).all()
        assert (np.linalg.norm(new - a, axis=1) <= a_max * jerk_factor * dt).all()
        a, v = new, v + dt * new
        assert (np.linalg.norm(v, axis=1) <= max_speed).all()
    assert np.abs(v).max() < 1e-6 * max(1.0, max_speed)


@settings(EXAMPLES, max_examples=200)
@given(
    a_max=st.sampled_from([1.0, 2.94, 4.9]),
    jerk_factor=st.sampled_from([0.68, 2.0, 5.0]),
    max_speed=st.sampled_from([10.0, 36.0]),
    c=st.floats(-80.0, 80.0),
    alpha=st.floats(-10.0, 10.0),
)
def test_stop_backup_distance_matches_steps(a_max, jerk_factor, max_speed, c, alpha):
    plan = _backup_plan(a_max, max(jerk_factor, 1.0), max_speed, 0.25)
    got = float(plan.distance(np.array([c]), np.array([alpha]))[0])
    scale = abs(c) * plan.g1 + abs(alpha) * plan.g2 + 1.0
    assert got == pytest.approx(backup_by_steps(plan, c, alpha), rel=0, abs=1e-10 * scale)


@settings(EXAMPLES, max_examples=60)
@given(st.integers(0, 2**32 - 1), st.integers(2, 6), st.sampled_from([2, 3]))
@example(201744500, 4, 2)  # a command drawn beyond agent i's jerk reach (the test's own draw was wrong)
def test_backup_command_satisfies_every_row(seed, k, dim):
    # the lemma behind joint feasibility: an agent with k rows in random directions, each in the safe
    # set (h >= 0 now): its backup command satisfies all its rows at once, and both disks of its QP
    rng = np.random.default_rng(seed)
    a_max, jerk, dt, vmax = 2.5, 5.0, 0.1, 20.0
    plan = StopPlan(a_max, jerk, dt, vmax)

    def within(n, radius):
        x = rng.normal(size=(n, dim))
        return x * (radius * rng.uniform(0.0, 1.0, n) / np.linalg.norm(x, axis=1))[:, None]

    v_i, a_i = within(1, plan.v_row)[0], within(1, a_max)[0]
    v_j, a_j = within(k, plan.v_row), within(k, a_max)
    m = rng.normal(size=(k, dim))
    m /= np.linalg.norm(m, axis=1)[:, None]
    c_i, c_j = -m @ v_i, np.einsum("kd,kd->k", m, v_j)
    alpha_i, alpha_j = -m @ a_i, np.einsum("kd,kd->k", m, a_j)
    c = c_i + c_j
    s = plan.distance(c, alpha_i + alpha_j) + rng.uniform(0.0, 5.0, k) * rng.integers(0, 2, k)
    b_i, b_j, outside, _ = plan.rows(s, c, alpha_i, alpha_j, own=c_i)
    assert not outside.any()
    cmd = plan.command(v_i, a_i)
    assert (-m @ cmd <= b_i + 1e-12).all()
    assert (np.einsum("kd,kd->k", m, plan.command(v_j, a_j)) <= b_j + 1e-12).all()
    g = -m[None]
    _, ok = solve_qp(
        rng.normal(size=(1, dim)) * 3, g, b_i[None], a_max * (1 - 1e-9), centre=a_i[None],
        step=jerk * dt * (1 - 1e-9),
    )  # fmt: skip
    assert ok.all()
    # any commands within the rows and within each agent's reach in the step (the jerk bound: ``rows``
    # assumes ``alpha' <= min(a_max, alpha + jerk dt)``) keep h >= 0 after the step (the shared slack)
    reach_i, reach_j = np.minimum(a_max, alpha_i + plan.top), np.minimum(a_max, alpha_j + plan.top)
    for _ in range(20):
        alpha_i_new = np.minimum(b_i - rng.uniform(0.0, 1.0, k), reach_i)
        alpha_j_new = np.minimum(b_j - rng.uniform(0.0, 1.0, k), reach_j)
        sigma = alpha_i_new + alpha_j_new
        c1 = c + dt * sigma
        assert (s - dt * c1 - plan.distance(c1, sigma) >= -1e-9).all()


@st.composite
def squeezes(draw, n: int):
    """`n` agents with a speed bound, the first one between two neighbours closing on it from opposite
    sides (a squeeze), the others random; a random acceleration, jerk and speed bound and protected
    radius; starting inside the filter's safe set."""
    a_max = draw(st.floats(1.0, 5.0))
    max_jerk = a_max * draw(st.floats(1.0, 10.0))
    max_speed = draw(st.floats(6.0, 14.0))
    ds = draw(st.floats(1.0, 8.0))
    tau = draw(st.sampled_from([0.0, 0.3]))
    gap = draw(st.floats(10.0, 120.0))
    angle = draw(st.floats(0.0, math.pi))
    axis = np.array([math.cos(angle), math.sin(angle)])
    closing = draw(st.floats(0.0, 0.6)) * max_speed
    q = [np.zeros(2), -gap * axis, gap * axis]
    v = [np.zeros(2), closing * axis, -closing * axis]
    coords = st.floats(-100.0, 100.0)
    speed = st.floats(-0.6 * max_speed / math.sqrt(2), 0.6 * max_speed / math.sqrt(2))
    for _ in range(n - 3):
        q.append(np.array([draw(coords), draw(coords)]))
        v.append(np.array([draw(speed), draw(speed)]))
    # goals pull the outer agents through the middle one
    goals = np.array([[draw(coords), draw(coords)], *(-2 * p for p in q[1:3])] + [
        [draw(coords), draw(coords)] for _ in range(n - 3)
    ])  # fmt: skip
    params = Params(
        max_accel=a_max, max_jerk=max_jerk, max_speed=max_speed, tau=tau, sensor_range=1e4, c1=0.1, c2=0.3
    )
    state = State(np.array(q), np.array(v), goals)
    filt = SafetyFilter(ds, backup="stop")
    assume(filt.check(state, params).count == 0)
    return state, params, filt


def _assert_within_the_bounds(traj, params):
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)
    assert _peak_jerk(traj, params.dt) <= params.max_jerk * (1 + 1e-9) + 1e-9
    speeds = np.linalg.norm(traj.velocities, axis=2)
    assert np.nanmax(speeds) <= params.max_speed * (1 + 1e-12)


@EXAMPLES
@given(st.integers(3, 6).flatmap(squeezes))
def test_squeezed_agents_keep_protected_radius_with_stop_backup(case):
    # proved (flocking._backup): the backup command satisfies all of an agent's rows, so no QP of an agent
    # in the safe set is infeasible, whatever its number of rows
    state, params, filt = case
    traj = simulate(state, params, steps=200, pipeline=Pipeline(safety=filt), save_every=1)
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_pairs == 0
    assert filt.record.short_range == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    _assert_within_the_bounds(traj, params)


@ZONE_EXAMPLES
@given(
    star_polygons(center=(0, 0), radius=30),
    st.floats(0.0, 5.0),
    st.floats(0.0, 2 * math.pi),
    st.floats(1.0, 10.0),
    st.floats(1.0, 4.0),
    st.floats(1.0, 10.0),
)
def test_nonconvex_zones_margin_never_entered_with_stop_backup(zone, margin, angle, speed, a_max, jerk):
    # in a notch the rows of several pieces all hold under the one backup command: no fallback, proved
    run = _zone_run(zone, margin, angle, speed, a_max, jerk, max_speed=2.0 * speed + 4.0 * a_max / jerk)
    assume(run is not None)
    clearance, filt = run
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_zones == 0
    assert clearance >= 0.0


def test_pav_head_on_resolves_with_stop_backup():
    # two PAVs exactly head-on on one line (the preset: jerk and speed bounds, so the stop backup)
    sc = scenarios.circle_swap(2)
    traj = sc.run()
    record = sc.pipeline.safety.record
    assert sc.pipeline.safety.backup == "auto" and math.isfinite(sc.params.max_speed)
    assert traj.all_arrived
    assert record.fallbacks == 0
    assert record.infeasible_pairs == 0
    assert _min_pair_distance(traj.positions) >= sc.protected_radius
    _assert_within_the_bounds(traj, sc.params)


def _stop_params():
    return Params(max_accel=2.5, max_jerk=6.0, max_speed=10.0, sensor_range=1e4)


@EXAMPLES
@given(st.integers(0, 10_000), st.integers(2, 7))
def test_permutations_with_stop_backup(seed, n):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-30, 30, (n, 2))
    v = rng.uniform(-4, 4, (n, 2))
    acc = rng.uniform(-1.5, 1.5, (n, 2))
    goals = rng.uniform(-50, 50, (n, 2))
    nominal = rng.uniform(-3, 3, (n, 2))
    params = _stop_params()
    perm = rng.permutation(n)
    a = SafetyFilter(1.0, k=8, backup="stop").filter(
        _observe(State(q, v, goals, accelerations=acc), params), nominal, params
    )
    b = SafetyFilter(1.0, k=8, backup="stop").filter(
        _observe(State(q[perm], v[perm], goals[perm], accelerations=acc[perm]), params), nominal[perm], params
    )
    np.testing.assert_allclose(b.accelerations, a.accelerations[perm], rtol=0, atol=1e-9)
    assert np.array_equal(b.changed, a.changed[perm])


@EXAMPLES
@given(
    st.one_of(encounters(2, jerk=True), encounters(3, jerk=True)),
    st.floats(0.05, 0.5),
    st.floats(0.02, 0.5),
    st.integers(0, 2**32 - 1),
)
def test_noise_within_the_k_sigma_bounds_keeps_protected_radius(case, position_noise, velocity_noise, seed):
    """Errors uniform within the bounds that flocking.scenarios.with_sensor_noise derives from Gaussian
    noise (k = NOISE_SIGMAS standard deviations, up to 2 protected radii): no loss of separation."""
    state, params, plain = case
    k = scenarios.NOISE_SIGMAS
    e_p, e_v = k * position_noise * plain.protected_radius, k * velocity_noise
    filt = SafetyFilter(plain.protected_radius, position_error=e_p, velocity_error=e_v)
    assume(filt.check(state, params).count == 0)
    pipeline = Pipeline(safety=filt, sense=_bounded_sense(e_p, e_v))
    rng = np.random.default_rng(seed)
    traj = simulate(state, params, steps=150, pipeline=pipeline, stop_when_arrived=True, rng=rng)
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)
    assert _peak_jerk(traj, params.dt) <= params.max_jerk * (1 + 1e-9) + 1e-9


@EXAMPLES
@given(
    st.lists(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), min_size=1, max_size=6),
    st.floats(0.0, 1.0),
)
def test_safe_command_unchanged_with_stop_backup(points, fraction):
    # agents far apart (beyond the backup's reach), slower than v_row, and a nominal within the jerk
    # step: the filter returns it as the actuators would apply it
    q = np.array(points)
    keep = [0]
    for k in range(1, len(q)):
        if all(np.linalg.norm(q[k] - q[m]) > 900.0 for m in keep):
            keep.append(k)
    q = q[keep]
    rng = np.random.default_rng(len(q))
    v = rng.uniform(-3, 3, q.shape)
    params = _stop_params()
    acc = rng.uniform(-1.0, 1.0, q.shape)
    state = State(q, v, q + 10.0, accelerations=acc)
    obs = _observe(state, params)
    nominal = rng.normal(size=q.shape)
    nominal *= fraction * params.max_jerk * params.dt / np.linalg.norm(nominal, axis=1)[:, None]
    nominal += acc
    filt = SafetyFilter(2.0, backup="stop")
    assert filt.check(state, params).count == 0
    out = filt.filter(obs, nominal, params)
    assert not out.changed.any()
    expected = filt._applied(nominal, acc, params)
    np.testing.assert_allclose(out.accelerations, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.accelerations, nominal, rtol=0, atol=1e-12)


def test_stop_backup_needs_a_speed_bound():
    state = State([[0.0, 0.0], [30.0, 0.0]])
    params = Params(max_accel=2.0, max_jerk=4.0)
    with pytest.raises(InvalidParameterError, match=r"`backup='stop'` needs a finite `max_speed`"):
        step(state, params, pipeline=Pipeline(safety=SafetyFilter(1.0, backup="stop")))
    with pytest.raises(InvalidParameterError, match="`backup` must be one of 'auto', 'stop', 'pair'"):
        SafetyFilter(1.0, backup="brake")
    # a start faster than the speed the backup is proved from is reported
    fast = State([[0.0, 0.0], [3000.0, 0.0]], [[9.5, 0.0], [0.0, 0.0]])
    found = SafetyFilter(1.0).check(fast, replace(params, max_speed=10.0))
    assert found.fast_agents.tolist() == [0]
    assert found.count == 1
    assert SafetyFilter(1.0, backup="pair").check(fast, replace(params, max_speed=10.0)).count == 0


def test_arrivals_keep_remembered_directions():
    # an agent that arrives leaves the state and shifts the rows: the pairs' remembered directions follow
    # their agents (a hypothesis case in which a pair's barrier dropped to -5e-5 m when they were lost)
    q = [[-51.8769654, 100.0], [56.3514591, 25.0137821], [-18.6262899, 0.0], [0.0, 9.27834616],
         [0.0, -52.1048723], [28.7627644, 61.0666776]]  # fmt: skip
    v = [[-4.17475676, 4.72461855], [6.57163235, 0.0], [0.0, 4.6314966], [2.72615369, -2.32477999],
         [6.49780886, 0.0], [-2.30010609, 5.6128312]]  # fmt: skip
    goals = [[66.1280094, 18.8547708], [-94.2417523, 38.893214], [0.0, 100.0], [56.531744, 60.4078153],
             [-31.7258674, -52.8619532], [0.0, 0.0]]  # fmt: skip
    params = Params(
        max_accel=2.0, max_jerk=9.862439337393141, max_speed=20.0, sensor_range=1e4, c1=0.1, c2=0.3
    )
    filt = SafetyFilter(2.407084254481246)
    state = State(q, v, goals)
    assert filt.check(state, params).count == 0
    traj = simulate(state, params, steps=150, pipeline=Pipeline(safety=filt), save_every=1)
    assert np.isnan(traj.positions[-1]).any()  # an agent arrived on the way
    assert filt.record.infeasible_pairs == 0
    assert filt.record.fallbacks == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    _assert_within_the_bounds(traj, params)


def test_replace_keeps_every_option_but_the_changed_ones():
    zones = [[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]]
    old = SafetyFilter(
        3.0,
        zones=zones,
        zone_margin=2.0,
        k=4,
        bias=0.25,
        share=0.75,
        on_infeasible="raise",
        fallback="brake",
        position_error=0.5,
        velocity_error=0.25,
        backup="pair",
    )
    old.record.steps = 7
    new = old.replace(velocity_error=1.0)
    names = (
        "protected_radius",
        "obstacles",
        "zone_margin",
        "k",
        "bias",
        "share",
        "on_infeasible",
        "fallback",
        "position_error",
        "backup",
    )
    assert all(getattr(new, n) == getattr(old, n) for n in names)
    assert new.velocity_error == 1.0 and new.record.steps == 0
    assert old.replace(protected_radius=5.0).protected_radius == 5.0
    with pytest.raises(InvalidParameterError, match=r"`replace` takes the options .*\['radius'\]"):
        old.replace(radius=1.0)
    with pytest.raises(InvalidParameterError, match="`k`"):
        old.replace(k=0)


def test_with_sensor_noise_keeps_the_filters_barrier():
    sc = scenarios.circle_swap(8)
    sc = replace(sc, pipeline=replace(sc.pipeline, safety=sc.pipeline.safety.replace(backup="pair")))
    noisy = scenarios.with_sensor_noise(sc, 0.1, 0.1)
    assert noisy.pipeline.safety.backup == "pair"
    assert noisy.pipeline.safety.position_error > 0.0


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.5, 6.0),
    st.floats(0.5, 10.0),
    st.sampled_from([0.1, 0.25]),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_tabled_clear_bounds_the_exact_distance_from_above(a_max, jerk, dt, static, seed):
    """Both plans' `clear` (a table read at the grid point above) is at least the exact distance, and
    close to it; beyond the table it is inf (every row kept)."""
    rng = np.random.default_rng(seed)
    closing, top = rng.uniform(0.0, 300.0, 200), rng.uniform(0.0, a_max, 200)
    plans = [JerkPlan(a_max, jerk, dt, brake=0.999 * a_max, share=0.5, disk=1 - 1e-9)]
    try:
        plans.append(StopPlan(a_max, jerk, dt, max_speed=36.0))
    except ValueError:  # no admissible stop backup within these limits
        pass
    for plan in plans:
        bound = plan.clear(closing, top, static=static)
        if isinstance(plan, StopPlan):
            exact = dt * closing + plan.distance(closing, top if static else 2.0 * top)
        else:
            partner = np.zeros_like(top) if static else top
            di, dj = plan._deltas(len(top), static)
            exact = dt * closing + plan_distance(closing, top, partner, di, dj, plan.beta, dt)
        inside = closing <= 256.0
        assert np.all(bound[inside] >= exact[inside])
        assert np.all(np.isinf(bound[~inside]))
        assert np.all(bound[inside] <= exact[inside] * 1.2 + 60.0 * dt + 50.0)


# ---------------------------------------------------------------------------------------------------------
# the shortcut of the observed pair rows (flocking._pairrows._PairRows._surely_clear)


@st.composite
def pav_flocks(draw):
    """A few dozen agents of the PAV preset on a jittered lattice of random spacing, with a random velocity
    spread, some slow agents, accelerations within the bound (some at it) and random filter options;
    observed with exact sensors, or each agent on its own with velocity errors (and sometimes position
    errors, where the shortcut does not apply)."""
    n = draw(st.integers(2, 40))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    params, _ = vehicles.physics(vehicles.PAV)
    spacing = draw(st.floats(40.0, 400.0))
    side = math.ceil(math.sqrt(n))
    k = np.arange(n)
    q = np.column_stack([k % side, k // side]) * spacing + rng.uniform(-0.3, 0.3, (n, 2)) * spacing
    v = np.array([30.0, 0.0]) + rng.normal(0.0, draw(st.floats(0.0, 15.0)), (n, 2))
    slow = rng.uniform(size=n) < draw(st.sampled_from([0.0, 0.0, 0.3]))
    v[slow] = rng.normal(0.0, 1.0, (int(slow.sum()), 2))
    a = rng.normal(size=(n, 2))
    a *= (params.max_accel * rng.uniform(0.0, 1.0, n) ** 0.3 / np.linalg.norm(a, axis=1))[:, None]
    a[rng.uniform(size=n) < 0.2] *= params.max_accel / np.linalg.norm(a[0])
    state = State(q, v, q + np.array([50_000.0, 0.0]), accelerations=a)
    options = {
        "backup": draw(st.sampled_from(["auto", "pair"])),
        "velocity_error": draw(st.sampled_from([0.0, 0.0, 0.7])),
        "position_error": draw(st.sampled_from([0.0, 0.0, 0.0, 2.0])),
    }
    filt = SafetyFilter(draw(st.floats(20.0, 80.0)), **options)
    mutual = options["velocity_error"] == 0.0 and options["position_error"] == 0.0
    return state, params, filt, mutual, int(rng.integers(2**32))


def _pav_observe(state, params, filt, mutual, seed):
    if mutual:
        return _observe(state, params)
    stage = _bounded_sense(filt.position_error, filt.velocity_error)
    return stage(state, select_stage(state, params), params, rng=np.random.default_rng(seed))


@settings(max_examples=120, deadline=None)
@given(pav_flocks())
def test_shortcut_rows_are_bit_identical(case):
    # two steps (the second reads the directions remembered in the first): the pair rows, the rows
    # outside the safe set and the remembered directions are the same with and without the shortcut
    state, params, filt, mutual, seed = case
    fast, plain = filt.replace(), filt.replace()
    for _ in range(2):
        o = _pav_observe(state, params, filt, mutual, seed)
        got = fast._jerk_pair_rows(o, params)
        want = plain._jerk_pair_rows(o, params, shortcut=False)
        for x, y in zip(got, want, strict=True):
            np.testing.assert_array_equal(x, y)
        assert fast._memory[0] == plain._memory[0]
        np.testing.assert_array_equal(fast._memory[1], plain._memory[1])
        np.testing.assert_array_equal(fast._memory[2], plain._memory[2])
        state = replace(state, positions=state.positions + params.dt * state.velocities)


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    backup=st.sampled_from(["stop", "pair"]),
    velocity_error=st.sampled_from([0.0, 0.7]),
    scale=st.floats(20.0, 600.0),
    speed=st.floats(0.0, 80.0),
)
def test_surely_clear_rows_are_free_by_a_margin(seed, backup, velocity_error, scale, speed):
    # random observed rows (any gaps and relative velocities, coincident agents, accelerations within the
    # bound): every row the shortcut leaves out passes the table test it stands for, and cannot bind
    # whatever both agents do within their jerk reach (the plan's own free test, along the current
    # direction); with a position error the shortcut is off
    rng = np.random.default_rng(seed)
    params, _ = vehicles.physics(vehicles.PAV)
    n, m = 30, 600
    acc = rng.normal(size=(n, 2))
    acc *= (params.max_accel * rng.uniform(0.0, 1.0, n) ** 0.5 / np.linalg.norm(acc, axis=1))[:, None]
    i, j = rng.integers(0, n, m), rng.integers(0, n, m)
    dq = rng.normal(size=(m, 2)) * scale
    dq[:5] = 0.0
    dp = rng.normal(size=(m, 2)) * speed
    q = rng.uniform(0.0, 1000.0, (n, 2))
    o = Observations(q, rng.normal(size=(n, 2)), q, i, j, dq, dp, True, acc)
    filt = SafetyFilter(50.0, backup=backup, velocity_error=velocity_error)
    plan = filt._plan(params)
    assert (
        filt.replace(position_error=1.0)._surely_clear(o, plan, params, np.linalg.norm(acc, axis=1)) is None
    )
    clear = filt._surely_clear(o, plan, params, np.linalg.norm(acc, axis=1))
    assert not clear[:5].any()
    if not clear.any():
        return
    i, j = i[clear], j[clear]
    dq, dv = -dq[clear], -dp[clear]
    dist = np.linalg.norm(dq, axis=1)
    unit = dq / dist[:, None]
    an = np.linalg.norm(acc, axis=1)
    top = np.minimum(np.maximum(an[i], an[j]) + params.max_jerk * params.dt, params.max_accel)
    c = -np.einsum("md,md->m", unit, dv) + velocity_error
    table = plan.clear(c + 2.0 * params.dt * top, top)
    assert (dist - filt._ds >= table * (1.0 + 1e-9)).all()
    alpha_i, alpha_j = -np.einsum("md,md->m", unit, acc[i]), np.einsum("md,md->m", unit, acc[j])
    own = -np.einsum("md,md->m", unit, o.velocities[i])
    assert plan.rows(dist - filt._ds, c, alpha_i, alpha_j, own=own)[3].all()


@pytest.mark.parametrize("backup", ["stop", "pair"])
def test_clear_lines_lie_above_the_table(backup):
    # the lines of each column of the clear table lie above every value read from it, at the grid points,
    # just above them and in between
    params, _ = vehicles.physics(vehicles.PAV)
    plan = SafetyFilter(50.0, backup=backup)._plan(params)
    intercept, slope = plan.clear_lines()
    rng = np.random.default_rng(5)
    grid = np.arange(1025) * 0.25
    closing = np.concatenate([grid, np.nextafter(grid, np.inf), rng.uniform(0.0, 256.0, 4000)])
    closing = closing[closing <= 256.0]
    for t in np.concatenate([np.arange(33) * (params.max_accel / 32), rng.uniform(0, params.max_accel, 8)]):
        top = np.full(len(closing), t)
        col = table_column(top, params.max_accel)
        assert (intercept[col] + slope[col] * closing >= plan.clear(closing, top)).all()
    if backup == "stop":  # linear in the closing speed: the line is within a grid step of the table
        top = np.full(len(closing), params.max_accel)
        col = table_column(top, params.max_accel)
        assert (intercept[col] + slope[col] * closing <= plan.clear(closing + 0.25, top) * (1 + 1e-9)).all()


def test_shortcut_leaves_out_most_rows_of_a_lattice(monkeypatch):
    # the jittered PAV lattice from its start, flown 12 steps with and without the shortcut: the same
    # trajectory bit for bit, and the shortcut left out most of the observed rows (fewer in the first
    # steps, while the accelerations ramp up)
    from evaluation.safety_benchmark import lattice, setup_vehicle

    params, terms, cruise, filt = setup_vehicle(vehicles.PAV)
    state = lattice(400, params, cruise, spread=0.03, seed=2)
    cleared = []
    surely = _PairRows._surely_clear

    def counted(self, o, *args):
        out = surely(self, o, *args)
        cleared.append(out.mean())
        return out

    runs = []
    for shortcut in (True, False):
        with monkeypatch.context() as m:
            m.setattr(_PairRows, "_surely_clear", counted)
            if not shortcut:
                plain = partialmethod(_PairRows._jerk_pair_rows, shortcut=False)
                m.setattr(_PairRows, "_jerk_pair_rows", plain)
            f = filt.replace()
            runs.append((simulate(state, params, steps=12, pipeline=Pipeline(terms=terms, safety=f)), f))
    (a, fa), (b, fb) = runs
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    assert fa.record == fb.record
    assert len(cleared) == 12 and np.mean(cleared) > 0.8
