"""Tests of flocking.safety: the safety filter keeps the protected radius and the zones' margin exactly on
whole trajectories within the acceleration bound, leaves safe commands alone, and resolves deadlocks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import Phase, assume, given, settings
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
)
from flocking._braking import JerkPlan, plan_distance
from flocking.safety import solve_qp
from flocking.sim import select_stage, sense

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
def encounters(draw, n: int, jerk: bool = False):
    """`n` agents in a 200 m box with random velocities and goals, a random acceleration bound, lag and
    protected radius (and with `jerk`, a jerk bound that reverses the acceleration in 0.2-2 s), starting
    inside the filter's safe set."""
    a_max = draw(st.floats(1.0, 5.0))
    max_jerk = a_max * draw(st.floats(1.0, 10.0)) if jerk else math.inf
    ds = draw(st.floats(1.0, 8.0))
    tau = draw(st.sampled_from([0.0, 0.0, 0.3]))
    coords = st.floats(-100.0, 100.0)
    q = np.array([[draw(coords), draw(coords)] for _ in range(n)])
    goals = np.array([[draw(coords), draw(coords)] for _ in range(n)])
    speed = st.floats(-8.0, 8.0)
    v = np.array([[draw(speed), draw(speed)] for _ in range(n)])
    params = Params(max_accel=a_max, max_jerk=max_jerk, tau=tau, sensor_range=1e4, c1=0.1, c2=0.3)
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
@given(encounters(3, jerk=True))
def test_three_agents_keep_protected_radius_with_jerk_bound(case):
    # every row's plan is admissible on its own; only an agent squeezed between two neighbours can have
    # jointly infeasible rows (a fallback), and then the guarantee is not proved: none is expected here
    state, params, filt = case
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_pairs == 0
    assert _min_pair_distance(traj.positions) >= filt.protected_radius
    assert _peak_accel(traj, params.dt) <= params.max_accel * (1 + 1e-9)
    assert _peak_jerk(traj, params.dt) <= params.max_jerk * (1 + 1e-9) + 1e-9


@settings(max_examples=8, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(encounters(6, jerk=True))
def test_small_swarms_keep_protected_radius_with_jerk_bound(case):
    state, params, filt = case
    traj = _run(state, params, filt)
    assert filt.record.fallbacks == 0
    assert filt.record.infeasible_pairs == 0
    assert filt.record.short_range == 0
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


def _zone_run(zone, margin, angle, speed, a_max, jerk):
    """An agent flying straight at `zone` (goal on the far side) with the filter and a jerk bound of
    `jerk` times `a_max`: (clearance from the margin over the run, the filter), or None if the start is
    infeasible."""
    direction = np.array([math.cos(angle), math.sin(angle)])
    start = direction * 80.0
    params = Params(max_accel=a_max, max_jerk=jerk * a_max, c1=0.2, c2=0.5, sensor_range=1e4)
    state = State([start], [-speed * direction], [-start])
    filt = SafetyFilter(1.0, zones=[np.asarray(zone.exterior.coords)], zone_margin=margin)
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
