"""Scenario tests of many PAVs flying routes together (report D5.5 §3.2, §4.5 and Fig. 18).

Each test runs a whole simulation and asserts on its metrics (:mod:`flocking.metrics`); the inputs that
vary (encounter angles and offsets, seeds) are drawn by hypothesis or parametrised. The report's own
findings are checked on the report-scale model (``vehicle=None``, asked for explicitly); the builders'
default, the PAV preset, is checked for its scales and its limits.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flocking
from flocking import InvalidParameterError, RightHandRule, Routes, SafetyFilter, metrics, scenarios
from flocking.scenarios import UnboundedDynamicsWarning
from flocking.vehicles import PAV, SMALL_DRONE

from .helpers import load_zones as _load_zones
from .helpers import local_metres as _local_metres

APPROACH, SHARED = 300.0, 600.0


@cache
def streams(opposite: bool, direction: str):
    sc = scenarios.two_streams(
        opposite=opposite, direction=direction, approach=APPROACH, shared=SHARED, vehicle=None
    )
    return sc, sc.run(steps=int(1.7 * (2 * APPROACH + SHARED) / 5.0 / sc.params.dt))


def median_flocks(sc, traj, windows):
    fl = metrics.flocks(traj, radius=1.5 * sc.params.r, heading_tolerance=30.0)
    out = []
    for lo, hi in windows:
        inside = (traj.times >= lo) & (traj.times <= hi)
        out.append(float(np.median(fl.count[inside])))
    return out


def cross_stream_time(sc, traj, radius):
    """Time pairs of agents from different streams spend closer than `radius` to each other."""
    near = metrics.losses_of_separation(traj, radius=radius)
    cross = sc.groups[near.first] != sc.groups[near.second]
    return float(near.duration[cross].sum())


def test_two_streams_join_on_the_shared_leg_and_split():
    sc, traj = streams(False, "heading")
    v = sc.migration.cruise_speed
    t_join, t_split = APPROACH / v, (APPROACH + SHARED) / v
    windows = [(0.0, 15.0), (t_join + 25.0, t_split - 15.0), (t_split + 25.0, t_split + 40.0)]
    assert median_flocks(sc, traj, windows) == [2.0, 1.0, 2.0]
    assert metrics.arrival_rate(traj) == 1.0
    assert np.nanmin(metrics.min_separation(traj)) > sc.protected_radius
    # on the shared leg the flock is ordered
    leg = (traj.times > t_join + 25.0) & (traj.times < t_split - 15.0)
    assert np.nanmean(metrics.polarisation(traj)[leg]) > 0.95


def test_direction_coefficient_keeps_opposite_traffic_apart():
    """With c_d = 1 (ablated) streams meeting head-on on the shared leg are pulled together and held; c_d
    lets them pass."""
    sc, with_cd = streams(True, "heading")
    _, without_cd = streams(True, "none")
    assert sc.params.direction == "heading"
    near = 1.5 * sc.params.r
    pulled, passed = cross_stream_time(sc, without_cd, near), cross_stream_time(sc, with_cd, near)
    assert pulled > 1.5 * passed
    limit = 1.5 * (2 * APPROACH + SHARED) / sc.migration.cruise_speed
    assert metrics.arrival_rate(with_cd, time_limit=limit) == 1.0
    assert metrics.arrival_rate(without_cd, time_limit=limit) < 1.0
    assert np.nanmin(metrics.min_separation(with_cd)) > sc.protected_radius


@settings(max_examples=8, deadline=None)
@given(st.sampled_from([180.0, 165.0, 135.0, 90.0, 60.0, 30.0]), st.floats(0.3, 3.0))
def test_encounters_keep_the_protected_radius(angle, offset):
    sc = scenarios.encounter(angle, offset=offset, length=80.0, vehicle=None)
    traj = sc.run()
    assert traj.all_arrived
    los = metrics.losses_of_separation(traj, radius=sc.protected_radius)
    assert los.count == 0, (np.nanmin(metrics.min_separation(traj)), los)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fig18_random_traffic_among_zones(seed):
    sc = scenarios.random_traffic(12, n_zones=5, extent=1000.0, min_trip=400.0, seed=seed, vehicle=None)
    traj = sc.run()
    assert traj.all_arrived
    assert metrics.zone_incursions(traj, sc.obstacles).count == 0
    assert np.nanmin(metrics.min_separation(traj)) > sc.protected_radius
    assert np.all(metrics.route_efficiency(traj, sc.routes) < 1.2)


def test_real_map_commuters_lake_geneva(shared_data):
    project = _local_metres(6.37, 46.32)
    zones = _load_zones(shared_data / "ch_lake_geneva_flyland2016.geojson", project)
    sc = scenarios.random_traffic(
        16,
        zones=zones,
        bounds=(-18_000.0, 0.0, 0.0, 18_000.0),
        margin=150.0,
        repulsion_range=100.0,
        scale=5.0,
        min_trip=4_000.0,
        max_trip=9_000.0,
        seed=1,
    )
    traj = sc.run(save_every=5)
    assert traj.all_arrived
    assert metrics.zone_incursions(traj, sc.obstacles).count == 0
    assert np.nanmin(metrics.min_separation(traj)) > sc.protected_radius


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: scenarios.two_streams(approach=0.0), "approach"),  # was a numpy divide warning
        (lambda: scenarios.two_streams(shared=float("nan")), "shared"),  # was `routes[0]`
        (lambda: scenarios.encounter(float("nan")), "angle"),
        (lambda: scenarios.encounter(90.0, length=-5.0), "length"),  # was silently flipped
        (lambda: scenarios.random_zones(-1), "count"),  # was a math domain error
        (lambda: scenarios.random_zones(3, extent=float("nan")), "extent"),  # was NaN zones
        (lambda: scenarios.random_traffic(-3), "`n`"),  # was numpy's negative dimensions
        (lambda: scenarios.random_traffic(3, margin=-1.0), "margin"),
        (lambda: scenarios.random_traffic(3, bounds=(0.0, 0.0, 1.0)), "bounds"),
        (lambda: scenarios.random_traffic(3, bounds=(0.0, 0.0, float("nan"), 5.0)), "bounds"),
        (lambda: scenarios.random_traffic(4, min_trip=500.0, max_trip=100.0), "max_trip"),  # was ignored
        (lambda: scenarios.random_traffic(1, extent=200.0, n_zones=0, min_trip=1e4), "min_trip"),  # ditto
        (lambda: scenarios.encounter(90.0, vehicle="PAV"), "`vehicle`"),
        (lambda: scenarios.circle_swap(0), "`n`"),
        (lambda: scenarios.circle_swap(4, -10.0), "`radius`"),
        (lambda: scenarios.circle_swap(4, 1e4, zones=[[(-1e4, -9), (-9e3, -9), (-9e3, 9)]]), "`zones`"),
        (lambda: scenarios.crossing_streams(1, zones=[[(1750, 300), (1850, 300), (1800, 399)]]), "margin=64"),
        (lambda: scenarios.crossing_streams(3, angle=float("nan")), "`angle`"),
        (lambda: scenarios.crossing_streams(3, spacing=0.0), "`spacing`"),
    ],
)
def test_bad_scenario_arguments_raise_typed_errors(build, match):
    with pytest.raises(InvalidParameterError, match=match):
        build()


def test_one_and_zero_agent_scenarios():
    """Regression: random_traffic(0) looped 200 rounds and raised "could not place 0 points"."""
    empty = scenarios.random_traffic(0, n_zones=2, vehicle=None)
    assert len(empty.routes) == 0 and empty.run(steps=5).positions.shape[1:] == (0, 2)
    assert scenarios.two_streams(per_stream=1, vehicle=None).run(steps=5).positions.shape[1] == 2


def _greedy_loop(n, bounds, obstacles, clearance, spacing, rng):
    """The reference placement: a Python loop over the candidates, each checked against every kept
    point (O(n^2); what ``random_traffic`` did before the k-d tree rounds)."""
    kept = []
    for _ in range(200):
        cand = rng.uniform(bounds[:2], bounds[2:], (4 * n, 2))
        if obstacles.n_zones:
            bad = obstacles.contains(cand).any(axis=1)
            bad[obstacles.nearest(cand, within=clearance).agent] = True
            cand = cand[~bad]
        for c in cand:
            if all(np.hypot(*(c - p)) >= spacing for p in kept):
                kept.append(c)
                if len(kept) == n:
                    return np.array(kept)
    return None


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(1, 100),
    extent=st.floats(100.0, 2000.0),
    cover=st.floats(0.001, 0.2),
    n_zones=st.integers(0, 5),
    seed=st.integers(0, 2**16),
)
def test_spaced_points_equal_the_greedy_loop(n, extent, cover, n_zones, seed):
    """The vectorised placement keeps exactly the points, in the order, of the greedy loop over the same
    candidates, and they keep the guarantees (checked by brute force: pairwise spacing, in the area,
    clear of the zones by shapely's distance)."""
    import shapely

    from flocking.obstacles import Obstacles

    spacing = extent * np.sqrt(4 * cover / (np.pi * n))  # discs of diameter `spacing` cover `cover`
    clearance = 0.5 * spacing
    zones = scenarios.random_zones(n_zones, extent=extent, radius=(extent / 20, extent / 8), seed=seed)
    obstacles = Obstacles(zones)
    bounds = (0.0, 0.0, extent, extent)
    want = _greedy_loop(n, np.array(bounds), obstacles, clearance, spacing, np.random.default_rng(seed))
    if want is None:
        with pytest.raises(InvalidParameterError, match=f"could not place {n} points"):
            scenarios._spaced_points(n, bounds, obstacles, clearance, spacing, np.random.default_rng(seed))
        return
    got = scenarios._spaced_points(n, bounds, obstacles, clearance, spacing, np.random.default_rng(seed))
    np.testing.assert_array_equal(got, want)
    gap = np.hypot(*(got[:, None, :] - got[None, :, :]).transpose(2, 0, 1))
    assert np.all(gap[~np.eye(n, dtype=bool)] >= spacing)
    assert np.all((got >= 0.0) & (got <= extent))
    for zone in zones:
        assert shapely.Polygon(zone).distance(shapely.points(got)).min() >= clearance * (1 - 1e-9)


def test_spaced_points_dense_and_saturated():
    """Near the packing limit the placement still matches the loop; past it, it says so (the loop took
    minutes for 10,000 points; the error names the count and the area)."""
    from flocking.obstacles import Obstacles

    none = Obstacles([])
    bounds = (0.0, 0.0, 1000.0, 1000.0)
    want = _greedy_loop(300, np.array(bounds), none, 0.0, 45.0, np.random.default_rng(5))
    got = scenarios._spaced_points(300, bounds, none, 0.0, 45.0, np.random.default_rng(5))
    np.testing.assert_array_equal(got, want)
    with pytest.raises(InvalidParameterError, match=r"could not place 1000 points 45 m apart .* \[0, 1000\]"):
        scenarios._spaced_points(1000, bounds, none, 0.0, 45.0, np.random.default_rng(5))


def test_random_traffic_many_pavs_keeps_its_guarantees():
    """1,000 PAVs (the placement alone took ~5 s as a loop): origins and destinations 3 d apart, in the
    area, clear of the zones by margin + d (brute force and shapely)."""
    import shapely

    sc = scenarios.random_traffic(1000, n_zones=6, extent=2 * 1600.0 * PAV.length_scale, seed=4)
    d = sc.params.d
    for points in (sc.routes.waypoints[:, 0], sc.routes.waypoints[:, -1]):
        gap = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
        assert np.all(gap[~np.eye(len(points), dtype=bool)] >= 3 * d)
        for zone in sc.zones:
            clear = shapely.Polygon(zone).distance(shapely.points(points)).min()
            assert clear >= (sc.margin + d) * (1 - 1e-9)


def builders(vehicle):
    return [
        scenarios.two_streams(per_stream=2, vehicle=vehicle),
        scenarios.encounter(90.0, vehicle=vehicle),
        scenarios.random_traffic(3, n_zones=2, vehicle=vehicle),
        scenarios.circle_swap(4, vehicle=vehicle),
        scenarios.crossing_streams(2, vehicle=vehicle),
    ]


def test_builders_default_to_the_pav_preset():
    for sc in builders(PAV):
        assert sc.vehicle is PAV and not sc.unbounded, sc.name
        assert sc.params.max_accel == PAV.max_accel and sc.params.max_speed == PAV.max_speed
        assert (
            sc.params.d == pytest.approx(PAV.lattice_distance) and sc.protected_radius == PAV.protected_radius
        )
        assert sc.migration.cruise_speed == pytest.approx(PAV.cruise_speed)
    defaults = [
        scenarios.two_streams(per_stream=2),
        scenarios.encounter(90.0),
        scenarios.random_traffic(3, n_zones=2),
        scenarios.circle_swap(4),
        scenarios.crossing_streams(2),
    ]
    for sc, explicit in zip(defaults, builders(PAV), strict=True):
        assert sc.params == explicit.params and np.array_equal(sc.routes.waypoints, explicit.routes.waypoints)
    # the geometry scales with the vehicle: the report-scale two streams, stretched by the length scale
    small, big = scenarios.two_streams(per_stream=1, vehicle=None), scenarios.two_streams(per_stream=1)
    assert big.routes.lengths == pytest.approx(small.routes.lengths * PAV.length_scale, rel=1e-3)


def test_unbounded_dynamics_only_when_asked():
    sc = scenarios.encounter(90.0, vehicle=None)
    assert sc.unbounded and sc.params.max_accel == np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc.run(steps=2)  # asked for explicitly: no warning
    silent = scenarios.Scenario(name="bare", routes=sc.routes, pipeline=sc.pipeline)
    with pytest.warns(UnboundedDynamicsWarning, match="unbounded acceleration"):
        silent.run(steps=2)


@pytest.mark.parametrize(("vehicle", "angle"), [(PAV, 180.0), (PAV, 90.0), (SMALL_DRONE, 135.0)])
def test_preset_encounters_stay_within_the_acceleration_bound(vehicle, angle):
    """With the safety layer (which keeps the separation at a lattice of 3 protected radii)."""
    sc = scenarios.encounter(angle, vehicle=vehicle, length=20.0 * vehicle.lattice_distance)
    sc = replace(sc, pipeline=replace(sc.pipeline, safety=SafetyFilter(sc.protected_radius)))
    traj = sc.run()
    assert traj.all_arrived
    peak = np.nanmax(metrics.comfort(traj).accel_max)
    assert peak <= vehicle.max_accel * (1 + 1e-9)
    assert metrics.losses_of_separation(traj, radius=sc.protected_radius).count == 0


def test_circle_swap_is_antipodal():
    sc = scenarios.circle_swap(8, 5_000.0, center=(100.0, -50.0))
    w = sc.routes.waypoints
    origins, goals = w[:, 0], w[:, -1]
    centre = np.array([100.0, -50.0])
    assert np.allclose(np.hypot(*(origins - centre).T), 5_000.0)
    assert np.allclose(origins + goals, 2 * centre)  # each goal is its origin's antipode
    gaps = np.hypot(*(origins - np.roll(origins, 1, axis=0)).T)
    assert np.allclose(gaps, 2 * 5_000.0 * np.sin(np.pi / 8))
    # default radius: neighbours start at least two lattice distances apart
    big = scenarios.circle_swap(64).routes.waypoints[:, 0]
    assert np.min(np.hypot(*(big - np.roll(big, 1, axis=0)).T)) >= 1.99 * PAV.lattice_distance


def test_circle_swap_with_a_zone_plans_around_it():
    zone = [(-800.0, -800.0), (800.0, -800.0), (800.0, 800.0), (-800.0, 800.0)]
    sc = scenarios.circle_swap(6, 6_000.0, zones=[zone], margin=100.0)
    assert sc.obstacles is not None and sc.obstacles.n_zones == 1
    assert np.all(sc.routes.lengths > 12_000.0)  # no route goes straight through the centre
    expected = Routes.plan(sc.routes.waypoints[:, 0], sc.routes.waypoints[:, -1], [zone], margin=100.0)
    assert sc.routes.lengths == pytest.approx(expected.lengths)


def test_crossing_streams_geometry():
    sc = scenarios.crossing_streams(3, angle=60.0, spacing=500.0, length=4_000.0)
    w = sc.routes.waypoints
    assert sc.groups.tolist() == [0, 0, 0, 1, 1, 1]
    assert np.allclose(sc.routes.lengths, 2 * 4_000.0 + 3 * 500.0)
    heading = (w[:, -1] - w[:, 0]) / sc.routes.lengths[:, None]
    assert np.allclose(heading[:3], [1.0, 0.0])
    assert np.allclose(heading[3:], [np.cos(np.pi / 3), np.sin(np.pi / 3)])
    # every track passes through the origin: the cross product of start and heading vanishes
    cross = w[:, 0, 0] * heading[:, 1] - w[:, 0, 1] * heading[:, 0]
    assert np.allclose(cross, 0.0, atol=1e-9)


def _safe_swap(sc: scenarios.Scenario, *, tie_break: bool = True) -> scenarios.Scenario:
    """`sc` with the safety layer, and without either right-hand rule (the term's and the filter's
    head-on bias) unless `tie_break`."""
    terms = (
        sc.pipeline.terms
        if tie_break
        else tuple(t for t in sc.pipeline.terms if not isinstance(t, RightHandRule))
    )
    layer = SafetyFilter(sc.protected_radius, bias=0.5 if tie_break else 0.0)
    return replace(sc, pipeline=replace(sc.pipeline, terms=terms, safety=layer))


def _check_resolved(sc: scenarios.Scenario, traj) -> None:
    assert traj.all_arrived
    # bounded time: within VEHICLE_SLACK times the straight flight (the run's step budget)
    assert traj.times[-1] < scenarios.VEHICLE_SLACK * float(sc.routes.lengths.max()) / PAV.cruise_speed
    assert metrics.losses_of_separation(traj, radius=sc.protected_radius).count == 0
    assert np.nanmax(metrics.comfort(traj).accel_max) <= PAV.max_accel * (1 + 1e-9)


def test_head_on_on_one_line_resolves():
    """Two PAVs exactly head-on on one line (no offset) pass each other by the right-hand rules; without
    them the flocking's face-to-face equilibrium holds them (a deadlock)."""
    sc = scenarios.encounter(180.0, offset=0.0, length=3_000.0)
    # exactly on the x axis (the builder's cos/sin of 180 degrees leave a 4e-13 m offset)
    line = [(-3e3, 0.0), (3e3, 0.0)]
    routes = Routes([line, line[::-1]], capture_radius=sc.routes.capture_radius)
    sc = sc.with_routes(routes)  # the route following holds its routes: rebound to these
    traj = _safe_swap(sc).run()
    _check_resolved(sc, traj)
    stuck = _safe_swap(sc, tie_break=False).run(steps=1_000)
    assert not stuck.all_arrived


def test_circle_swap_of_eight_resolves():
    """An antipodal swap of 8 PAVs (PAV preset, safety layer, dt 0.25 s) arrives, no loss of separation."""
    sc = scenarios.circle_swap(8)
    assert sc.params.dt == 0.25
    _check_resolved(sc, _safe_swap(sc).run())


def test_circle_swap_of_32_resolves_with_the_route_following_yielding():
    """Regression (issue 13): with the route following's cross-track feedback at full strength the
    right-hand rule could not turn a stalled ring into a roundabout, and 0 % of 32 (and 64) PAVs
    arrived; yielding to the rule when blocked they all arrive, no loss of separation."""
    sc = scenarios.circle_swap(32)
    following = sc.pipeline.terms[0]
    assert isinstance(following, flocking.RouteFollowing) and following.yield_to is sc.pipeline.terms[1]
    _check_resolved(sc, sc.run())


def test_with_sensor_noise_gives_the_filter_k_sigma_bounds():
    sc = scenarios.circle_swap(4, zones=[[(-100.0, 900.0), (100.0, 900.0), (0.0, 1000.0)]], margin=60.0)
    noisy = scenarios.with_sensor_noise(sc, 10.0, 1.0, sigmas=3.0)
    layer, old = noisy.pipeline.safety, sc.pipeline.safety
    assert (noisy.params.position_noise, noisy.params.velocity_noise) == (10.0, 1.0)
    assert (layer.position_error, layer.velocity_error) == (30.0, 3.0)
    assert layer is not old and (old.position_error, old.velocity_error) == (0.0, 0.0)
    for name in ("protected_radius", "obstacles", "zone_margin", "k", "bias", "share", "fallback"):
        assert getattr(layer, name) == getattr(old, name), name
    # the sensors still cover the barrier's reach, now with the errors
    reach = PAV.barrier_reach(sc.params.dt, position_error=30.0, velocity_error=3.0)
    assert noisy.params.sensor_range >= reach > sc.params.sensor_range
    default = scenarios.with_sensor_noise(sc, 10.0, 1.0)
    assert default.pipeline.safety.position_error == scenarios.NOISE_SIGMAS * 10.0
    report = scenarios.with_sensor_noise(scenarios.circle_swap(4, vehicle=None), 0.1, 0.0)
    assert report.pipeline.safety is None and report.params.position_noise == 0.1


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((-1.0, 0.0), {}, "`position_noise` must be finite >= 0, but found -1.0"),
        ((0.0, math.nan), {}, "`velocity_noise`"),
        ((1.0, 1.0), {"sigmas": 0.0}, "`sigmas` must be finite > 0"),
    ],
)
def test_with_sensor_noise_bad_values_raise(args, kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        scenarios.with_sensor_noise(scenarios.circle_swap(2), *args, **kwargs)
    with pytest.raises(InvalidParameterError, match="`scenario`"):
        scenarios.with_sensor_noise("circle", 1.0, 1.0)  # type: ignore[arg-type]


def _mid_leg_and_cross(sc, traj):
    """The largest distance from the shared leg (the x axis) of the agents on its middle 40 %, and the
    closest approach of the two streams."""
    q, g = traj.positions, sc.groups
    shared = sc.routes.waypoints[0, 2, 0]
    on = (q[..., 0] > 0.3 * shared) & (q[..., 0] < 0.7 * shared)
    off = float(np.nanmax(np.where(on, np.abs(q[..., 1]), np.nan)))
    gap = np.linalg.norm(q[:, g == 0, None] - q[:, None, g == 1], axis=-1)
    return off, float(np.nanmin(gap))


def test_opposite_streams_meet_on_the_shared_leg():
    """Regression (issue 13): with the migration's whole-velocity damping the opposite streams flew
    1.1 km off the leg on either side and never came closer than 1,846 m; with the route following
    they meet on the leg (closest approach below the flocking range, measured 139 m) and keep the
    protected radius."""
    sc = scenarios.two_streams(opposite=True, seed=0)
    traj = sc.run()
    off, cross = _mid_leg_and_cross(sc, traj)
    assert traj.all_arrived
    assert cross < sc.params.r
    assert sc.summary(traj)["min_separation"] >= sc.protected_radius
    assert off < 2.0 * sc.params.d  # measured 217 m: the streams pass each other on the leg


def test_merging_streams_fly_the_shared_leg_together():
    """Regression (issue 13): joining the shared leg at 45 degrees from either side, the streams flew
    up to 526 m to the side of it (means 264 and 203 m); now within one lattice distance (measured
    63 m)."""
    sc = scenarios.two_streams(seed=0)
    traj = sc.run()
    off, _ = _mid_leg_and_cross(sc, traj)
    assert traj.all_arrived
    assert off < sc.params.d
    assert sc.summary(traj)["min_separation"] >= sc.protected_radius
