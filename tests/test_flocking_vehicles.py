"""Tests of flocking.vehicles: the presets' values, the derived lengths and the physics they fly."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flocking import (
    InvalidParameterError,
    Pipeline,
    RightHandRule,
    Routes,
    SafetyFilter,
    State,
    metrics,
    scenarios,
    simulate,
)
from flocking.model import phi_alpha, sigma_grad, sigma_norm
from flocking.scenarios import PAV_MIGRATION, PAV_PARAMS
from flocking.vehicles import LATTICE_SHARE, PAV, SMALL_DRONE, G, Vehicle, physics

vehicles = st.builds(
    lambda cruise, extra, accel, tau, radius: Vehicle(
        name="drawn",
        cruise_speed=cruise,
        max_speed=cruise + extra,
        max_accel=accel,
        tau=tau,
        max_jerk=5.0,
        max_climb_rate=3.0,
        max_vertical_accel=2.0,
        protected_radius=radius,
    ),
    st.floats(2.0, 60.0),
    st.floats(0.0, 20.0),
    st.floats(0.5, 10.0),
    st.floats(0.0, 2.0),
    st.floats(1.0, 100.0),
)


def test_presets_are_in_the_issue_ranges():
    assert 25.0 <= PAV.cruise_speed <= 40.0 and PAV.max_accel == pytest.approx(0.3 * G)
    assert 10.0 <= SMALL_DRONE.cruise_speed <= 15.0 and SMALL_DRONE.max_accel == pytest.approx(0.5 * G)
    for v in (PAV, SMALL_DRONE):
        assert v.max_speed >= v.cruise_speed and v.tau > 0 and v.max_jerk > 0
    # "a 7 m lattice at 30 m/s is not a PAV": the flock's spacing is a few protected radii, many times
    # 7 m, and the sensors (for the safety filter) cover a closing pair's braking
    assert PAV.lattice_distance == pytest.approx(3.0 * PAV.protected_radius) and PAV.lattice_distance > 70.0
    assert PAV.sensing_range > PAV.closing_stop_distance > PAV.braking_distance > 100.0


def closing_gap(v: Vehicle, start: float) -> float:
    """Independent oracle: two vehicles head-on at max speed, both braking at max_accel after tau (a fine
    explicit Euler integration of the 1-D relative motion); the gap when both have stopped."""
    dt = 1e-3
    gap, speed, t = start, v.max_speed, 0.0
    while speed > 0.0:
        gap -= 2.0 * speed * dt
        if t >= v.tau:
            speed -= v.max_accel * dt
        t += dt
    return gap


@settings(max_examples=20, deadline=None)
@given(vehicles)
def test_sensing_range_covers_a_closing_pair(v):
    """Two vehicles first sensing each other at r and both braking keep the protected radius."""
    assert closing_gap(v, v.sensing_range) >= v.protected_radius - 2.0 * v.max_speed * 2e-3
    assert v.lattice_distance == pytest.approx(3.0 * v.protected_radius)
    assert v.sensing_range >= 1.2 * v.lattice_distance
    assert v.braking_distance == pytest.approx(v.cruise_speed**2 / (2.0 * v.max_accel))


def _plan_closing_distance(plan, closing: float, dt: float) -> float:
    """Independent oracle of the barrier's reach: the two braking plans of :mod:`flocking._braking` run
    step by step from the worst contributions ``a_max`` (ramp down by ``delta`` a step, hold at
    ``-beta``), after one step at `closing`; the largest closing distance."""
    gap, c, alpha, most = dt * closing, closing, plan.a_max, dt * closing
    while c > 0.0:
        alpha = max(alpha - plan.delta, -plan.beta)
        c += 2.0 * dt * alpha
        gap += dt * c
        most = max(most, gap)
    return most


@settings(max_examples=10, deadline=None)
@given(st.one_of(st.sampled_from([PAV, SMALL_DRONE]), vehicles.filter(lambda v: v.tau == 0 or v.tau >= 0.05)))
def test_sensing_range_covers_the_barrier_reach(v):
    """The sensors see as far as either safety barrier (the per-pair plans and the common stop backup)
    needs for two vehicles closing head-on at their top speed (max_speed plus the jerk ramp's overshoot)
    plus a step at a_max."""
    params, _ = physics(v, dt=min(0.25, v.tau or 0.25))
    other, _ = physics(v, dt=min(0.1, v.tau) if v.tau > 0 else 0.1)
    top_speed = v.max_speed + v.max_accel**2 / (2.0 * v.max_jerk)
    for backup in ("pair", "stop"):
        layer = SafetyFilter(v.protected_radius, backup=backup)
        try:
            plan = layer._plan(params)
        except InvalidParameterError:  # no admissible stop backup within these limits
            assert backup == "stop"
            continue
        closing = 2.0 * (top_speed + v.max_accel * params.dt)
        assert params.sensor_range >= plan.reach(closing, layer._ds)
        if backup == "pair":
            most = _plan_closing_distance(plan, closing, params.dt)
            assert params.sensor_range >= v.protected_radius + most
        # and for any other admissible step
        closing = 2.0 * (top_speed + v.max_accel * other.dt)
        assert other.sensor_range >= layer._plan(other).reach(closing, layer._ds)


@pytest.mark.parametrize("v", [PAV, SMALL_DRONE])
def test_presets_cover_the_stop_backups_reach(v):
    """The presets' sensors also see as far as the default filter (the common stop backup) needs for two
    vehicles head-on at their top speed."""
    params, _ = physics(v)
    layer = SafetyFilter(v.protected_radius)
    top_speed = v.max_speed + v.max_accel**2 / (2.0 * v.max_jerk)
    closing = 2.0 * (top_speed + v.max_accel * params.dt)
    assert params.sensor_range >= layer._plan(params).reach(closing, layer._ds)


@pytest.mark.parametrize("n", [8, 16, 32])
def test_circle_swaps_stay_within_the_sensing_range(n):
    """In the antipodal swaps of PAVs the safety filter never needs to see beyond the sensors."""
    sc = scenarios.circle_swap(n)
    sc.run()
    record = sc.pipeline.safety.record
    assert record.steps > 0 and record.short_range == 0
    assert record.fallbacks == 0


def test_report_scale_vehicle_recovers_the_report_physics():
    """A vehicle with lattice 7 m and cruise 5 m/s is the report-scale model; only the lattice gains are
    derived from the vehicle's limits (their shape at d, a 0.35 m wide transition, is the report's)."""
    # d = 3 R = 7
    v = Vehicle(name="report", cruise_speed=5.0, max_speed=5.0, max_accel=25.0 / 6.4, tau=0.0,
                max_jerk=1.0, max_climb_rate=1.0, max_vertical_accel=1.0,
                protected_radius=7.0 / 3.0)  # fmt: skip
    assert v.length_scale == pytest.approx(1.0) and v.time_scale == pytest.approx(1.0)
    params, migration = physics(v, dt=0.1)
    for name in ("d", "r", "normalise", "c1", "c2"):
        assert getattr(params, name) == pytest.approx(getattr(PAV_PARAMS, name)), name
    assert (migration.c1, migration.c2) == pytest.approx((PAV_MIGRATION.c1, PAV_MIGRATION.c2))
    width = math.sqrt(1.0 + params.eps * params.d**2) / params.d
    report = math.sqrt(1.0 + PAV_PARAMS.eps * PAV_PARAMS.d**2) / PAV_PARAMS.d
    assert width == pytest.approx(report, rel=0.1)
    assert params.a / params.b == pytest.approx(PAV_PARAMS.a / PAV_PARAMS.b)


def _hexagon_term(params, offset):
    """Independent oracle: the gradient term of an agent displaced by `offset` from its site among the
    six neighbours of a hexagonal lattice of spacing d, from the model's elementwise functions."""
    angles = np.arange(6) * math.pi / 3.0
    dq = params.d * np.column_stack([np.cos(angles), np.sin(angles)]) - offset
    z = sigma_norm(dq, eps=params.eps)
    return (phi_alpha(z, params=params)[:, None] * sigma_grad(dq, eps=params.eps)).sum(axis=0)


@settings(max_examples=40, deadline=None)
@given(
    st.sampled_from([PAV, SMALL_DRONE]) | vehicles.filter(lambda v: v.tau == 0 or v.tau >= 0.05),
    st.floats(0.0, 2.0 * math.pi),
    st.floats(0.0, 1.0),
)
def test_lattice_term_stays_within_its_share_of_max_accel(v, angle, shift):
    """An agent displaced by up to 5 % of d (one transition width) from its site in a hexagonal lattice
    gets at most LATTICE_SHARE max_accel from its six neighbours, the bound is reached, and a neighbour's
    term never exceeds b / sqrt(eps)."""
    params, _ = physics(v, dt=min(0.25, v.tau) if v.tau > 0 else 0.25)
    share = LATTICE_SHARE * v.max_accel
    assert params.a / params.b == pytest.approx(PAV_PARAMS.a / PAV_PARAMS.b)
    assert params.eps == pytest.approx((0.05 * params.d) ** 2)
    offset = shift * 0.05 * params.d * np.array([math.cos(angle), math.sin(angle)])
    assert np.linalg.norm(_hexagon_term(params, offset)) <= share * (1 + 1e-3)
    rim = [np.linalg.norm(_hexagon_term(params, 0.05 * params.d * np.array([math.cos(t), math.sin(t)])))
           for t in np.linspace(0.0, 2.0 * math.pi, 73)]  # fmt: skip
    assert max(rim) == pytest.approx(share, rel=1e-3)
    s = np.linspace(1e-3, 1.5, 2001)[:, None] * params.d * np.array([[1.0, 0.0]])
    term = phi_alpha(sigma_norm(s, eps=params.eps), params=params)[:, None] * sigma_grad(s, eps=params.eps)
    assert np.max(np.abs(term)) <= params.b / math.sqrt(params.eps) * (1 + 1e-9)


def _preset_lattice(vehicle, n, seed=0):
    """`n` agents of `vehicle` on a hexagonal lattice at its d jittered by a tenth of d, flying east at
    cruise with a 10 % velocity spread (as :func:`evaluation.safety_benchmark.lattice`)."""
    params, migration = physics(vehicle)
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n))
    j, i = np.divmod(np.arange(n), side)
    q = np.column_stack([(i + 0.5 * (j % 2)) * params.d, j * params.d * math.sqrt(3) / 2])
    q += rng.uniform(-0.1, 0.1, q.shape) * params.d
    v = np.column_stack([np.full(n, vehicle.cruise_speed), np.zeros(n)])
    v += rng.normal(0.0, 0.1 * vehicle.cruise_speed, (n, 2))
    terms = (migration, RightHandRule(cruise_speed=migration.cruise_speed))
    return State(q, v, q + np.array([1000.0 * params.d, 0.0])), params, Pipeline(terms=terms)


@pytest.mark.parametrize("vehicle", [PAV, SMALL_DRONE])
def test_settled_preset_lattice_is_calm(vehicle):
    """After 100 steps a 300-agent lattice of the preset holds still: at most 2 % of the agents accelerate
    at more than half the bound and neighbours fly within 2 m/s of each other on average (PAVs: 0 % and
    0.75 m/s). The stretched report gains (a = 5 / T^2, b = 20 / T^2, eps = 0.1 / L^2) fail it: they
    left 75 % of PAVs and 45 % of small drones above half the bound and neighbours 11.1 and 6.5 m/s
    apart, a relay on the actuator."""
    state, params, pipeline = _preset_lattice(vehicle, 300)
    final = simulate(state, params, steps=100, pipeline=pipeline, save_every=100).final
    accel = np.linalg.norm(final.accelerations, axis=1)
    assert np.mean(accel > 0.5 * vehicle.max_accel) <= 0.02
    i, j = np.nonzero(
        np.triu(np.linalg.norm(final.positions[:, None] - final.positions, axis=2) < params.r, 1)
    )
    assert len(i) > 2 * len(accel)  # still a lattice: about three neighbour pairs an agent
    assert np.mean(np.linalg.norm(final.velocities[i] - final.velocities[j], axis=1)) < 2.0


@pytest.mark.parametrize("vehicle", [PAV, SMALL_DRONE])
def test_lone_vehicle_cruises_within_its_limits(vehicle):
    params, migration = physics(vehicle)
    assert params.max_accel == vehicle.max_accel and params.max_speed == vehicle.max_speed
    assert params.tau == vehicle.tau and params.r == pytest.approx(1.2 * vehicle.lattice_distance)
    assert params.sensor_range == vehicle.sensing_range
    leg = 40.0 * vehicle.lattice_distance
    routes = Routes([[(0.0, 0.0), (leg, 0.0)]], capture_radius=10.0)
    traj = simulate(routes.start(speed=0.0), params, steps=int(1.5 * leg / vehicle.cruise_speed / params.dt),
                    pipeline=routes.pipeline(terms=[migration]))  # fmt: skip
    assert traj.all_arrived
    speed = np.hypot(*traj.velocities[:, 0].T)
    assert np.nanmax(speed) == pytest.approx(vehicle.cruise_speed, rel=0.04)  # from rest, damping 1/c2
    assert np.nanmax(metrics.comfort(traj).accel_max) <= vehicle.max_accel * (1 + 1e-9)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"max_accel": -1.0}, "`max_accel` must be positive"),
        ({"max_accel": 0.0}, "`max_accel`"),
        ({"cruise_speed": float("nan")}, "`cruise_speed`"),
        ({"tau": -0.1}, "`tau` must be non-negative"),
        ({"protected_radius": True}, "`protected_radius` must be a real number"),
        ({"max_speed": 20.0}, "`max_speed` must be >= cruise_speed=30.0, but found 20.0"),
        ({"max_jerk": math.inf}, "`max_jerk`"),
    ],
)
def test_bad_vehicle_values_raise_typed_errors(change, match):
    with pytest.raises(InvalidParameterError, match=match):
        dataclasses.replace(PAV, **change)


def test_physics_bad_arguments():
    with pytest.raises(InvalidParameterError, match="`vehicle`"):
        physics("PAV")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match=r"`dt` must be at most the vehicle's tau=1\.0"):
        physics(PAV, dt=2.0)
    with pytest.raises(InvalidParameterError, match="`dt`"):
        physics(PAV, dt=-0.1)


def test_vehicle_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAV.max_accel = 100.0  # type: ignore[misc]
