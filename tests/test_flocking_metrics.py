"""Tests of flocking.metrics on synthetic trajectories with known answers and against brute-force oracles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import flocking
from flocking import InvalidParameterError, InvalidStateError, State, Trajectory, metrics


def trajectory(positions, velocities=None, *, dt=1.0, arrival=None) -> Trajectory:
    q = np.asarray(positions, dtype=float)
    t, n, dim = q.shape
    if velocities is None:
        velocities = np.gradient(q, dt, axis=0) if t > 1 else np.zeros_like(q)
        velocities[np.isnan(q)] = np.nan
    return Trajectory(
        times=dt * np.arange(t),
        ids=np.arange(n),
        positions=q,
        velocities=np.asarray(velocities, dtype=float),
        arrival_times=np.full(n, np.nan) if arrival is None else np.asarray(arrival, dtype=float),
        final=State(np.zeros((0, dim))),
        steps=t - 1,
    )


@st.composite
def random_trajectories(draw):
    t, n = draw(st.integers(1, 6)), draw(st.integers(0, 7))
    q = draw(arrays(np.float64, (t, n, 2), elements=st.floats(-20, 20)))
    leave = draw(st.lists(st.integers(1, t + 1), min_size=n, max_size=n))
    for k, f in enumerate(leave):
        q[f:, k] = np.nan
    return trajectory(q)


@settings(max_examples=60, deadline=None)
@given(random_trajectories())
def test_min_separation_matches_brute_force(traj):
    got = metrics.min_separation(traj)
    for f, q in enumerate(traj.positions):
        alive = q[~np.isnan(q[:, 0])]
        pairs = [np.linalg.norm(a - b) for a, b in itertools.combinations(alive, 2)]
        if pairs:
            assert got[f] == pytest.approx(min(pairs), abs=1e-12)
        else:
            assert np.isnan(got[f])


@settings(max_examples=60, deadline=None)
@given(random_trajectories(), st.floats(0.5, 15.0))
def test_losses_of_separation_match_brute_force(traj, radius):
    los = metrics.losses_of_separation(traj, radius=radius)
    close = {}
    for f, q in enumerate(traj.positions):
        for a, b in itertools.combinations(range(q.shape[0]), 2):
            d = np.linalg.norm(q[a] - q[b])
            if d < radius:
                close.setdefault((a, b), []).append((f, d))
    # runs of consecutive frames per pair
    expected = []
    for (a, b), frames in close.items():
        run = [frames[0]]
        for f, d in frames[1:]:
            if f == run[-1][0] + 1:
                run.append((f, d))
            else:
                expected.append((a, b, run[0][0], min(x[1] for x in run)))
                run = [(f, d)]
        expected.append((a, b, run[0][0], min(x[1] for x in run)))
    got = sorted(
        zip(los.first.tolist(), los.second.tolist(), los.start.tolist(), los.extreme.tolist(), strict=True)
    )
    expected.sort()
    assert len(got) == len(expected) == los.count
    for g, e in zip(got, expected, strict=True):
        assert g[:3] == pytest.approx(e[:3]) and g[3] == pytest.approx(e[3], abs=1e-12)
    assert np.all((los.severity > 0) & (los.severity <= 1))


def test_loss_of_separation_events_time_and_severity():
    # two agents approach to 1 m twice, apart in between; protected radius 4 m
    gap = np.array([10, 3, 1, 3, 10, 10, 2, 10], dtype=float)
    q = np.zeros((8, 2, 2))
    q[:, 1, 0] = gap
    los = metrics.losses_of_separation(trajectory(q, dt=0.5), radius=4.0)
    assert los.count == 2
    assert los.start.tolist() == [0.5, 3.0] and los.end.tolist() == [1.5, 3.0]
    assert los.duration.tolist() == [1.5, 0.5] and los.total_time == 2.0
    assert los.severity.tolist() == [0.75, 0.5]


def test_zone_incursions_count_and_depth():
    square = [(0, 0), (10, 0), (10, 10), (0, 10)]
    x = np.array([-5, -1, 2, 5, 9, 12, 12, 4, 20], dtype=float)
    q = np.column_stack([x, np.full(9, 5.0)])[:, None, :]
    inc = metrics.zone_incursions(trajectory(q), [square])
    assert inc.count == 2
    assert inc.first.tolist() == [0, 0] and inc.second.tolist() == [0, 0]
    assert inc.extreme.tolist() == [5.0, 4.0]
    assert inc.start.tolist() == [2.0, 7.0] and inc.duration.tolist() == [3.0, 1.0]


def test_distance_efficiency_extra_time_and_arrival_rate():
    q = np.zeros((5, 2, 2))
    q[:, 0, 0] = np.arange(5) * 2.0  # straight, 8 m
    q[:, 1] = [[0, 0], [3, 4], [6, 0], [np.nan, np.nan], [np.nan, np.nan]]  # zig-zag, 10 m
    traj = trajectory(q, arrival=[4.0, 3.0])
    assert metrics.distance_flown(traj).tolist() == [8.0, 10.0]
    assert metrics.route_efficiency(traj, [8.0, 6.0]).tolist() == pytest.approx([1.0, 10 / 6])
    base = trajectory(q, arrival=[3.5, np.nan])
    assert metrics.extra_time(traj, base).tolist()[0] == 0.5 and np.isnan(metrics.extra_time(traj, base)[1])
    assert metrics.arrival_rate(traj) == 1.0
    assert metrics.arrival_rate(traj, time_limit=3.5) == 0.5


def test_route_efficiency_accepts_routes_by_id():
    routes = flocking.Routes([[(0, 0), (8, 0)], [(0, 0), (3, 4), (6, 0)]], ids=[1, 0])
    q = np.zeros((2, 2, 2))
    q[1, 0] = (10.0, 0.0)  # id 0 flies 10 m of its 10 m route
    q[1, 1] = (4.0, 0.0)  # id 1 flies 4 m of 8
    traj = trajectory(q)
    assert metrics.route_efficiency(traj, routes).tolist() == [1.0, 0.5]


def test_flocks_link_by_distance_and_heading():
    # frame 0: two groups of 3 far apart; frame 1: merged in one line; frame 2: same places, group B reversed
    a = np.array([[0, 0], [5, 0], [10, 0]], dtype=float)
    b = a + np.array([100.0, 0.0])
    east, west = np.tile([1.0, 0.0], (3, 1)), np.tile([-1.0, 0.0], (3, 1))
    q = np.stack(
        [
            np.vstack([a, b]),
            np.vstack([a, a + np.array([15.0, 0.0])]),
            np.vstack([a, a + np.array([15.0, 0.0])]),
        ]
    )
    p = np.stack([np.vstack([east, east]), np.vstack([east, east]), np.vstack([east, west])])
    fl = metrics.flocks(trajectory(q, p), radius=6.0, heading_tolerance=30.0)
    assert fl.count.tolist() == [2, 1, 2]
    assert fl.largest.tolist() == [3, 6, 3]
    assert fl.isolated.tolist() == [0, 0, 0]
    assert fl.labels[1].tolist() == [0] * 6 and fl.labels[2].tolist() == [0, 0, 0, 3, 3, 3]
    loose = metrics.flocks(trajectory(q, p), radius=6.0, heading_tolerance=180.0)
    assert loose.count.tolist() == [2, 1, 1]
    lonely = metrics.flocks(trajectory(q, p), radius=4.0)
    assert lonely.count.tolist() == [0, 0, 0] and lonely.isolated.tolist() == [6, 6, 6]


def test_order_parameters():
    q = np.array([[[0, 0], [5, 0], [0, 5]]], dtype=float)
    aligned = trajectory(q, np.array([[[1, 0], [2, 0], [3, 0]]], dtype=float))
    opposed = trajectory(q[:, :2], np.array([[[1, 0], [-1, 0]]], dtype=float))
    assert metrics.polarisation(aligned).tolist() == [1.0]
    assert metrics.polarisation(opposed).tolist() == [0.0]
    assert metrics.velocity_correlation(aligned, radius=6.0).tolist() == [1.0]
    assert metrics.velocity_correlation(opposed, radius=6.0).tolist() == [-1.0]
    assert np.isnan(metrics.velocity_correlation(opposed, radius=1.0)[0])


def test_deviation_energy_zero_on_a_lattice():
    d = 7.0
    tri = d * np.array([[0, 0], [1, 0], [0.5, np.sqrt(3) / 2]])
    assert metrics.deviation_energy(trajectory(tri[None]), d=d, r=8.4)[0] == pytest.approx(0.0, abs=1e-24)
    squeezed = metrics.deviation_energy(trajectory(0.5 * tri[None]), d=d, r=8.4)[0]
    assert squeezed == pytest.approx(3 * 0.25 / 4)


def test_comfort_of_constant_acceleration():
    t = np.arange(10) * 0.1
    p = np.zeros((10, 1, 2))
    p[:, 0, 0] = 3.0 * t  # a = 3 m/s^2, no jerk
    q = np.cumsum(p, axis=0) * 0.1
    c = metrics.comfort(trajectory(q, p, dt=0.1))
    assert c.accel_max[0] == pytest.approx(3.0) and c.accel_rms[0] == pytest.approx(3.0)
    assert c.jerk_max[0] == pytest.approx(0.0, abs=1e-9)


def test_summary_of_a_simulation_and_bad_arguments():
    routes = flocking.Routes([[(0, 0), (60, 0)], [(0, 7), (60, 7)]], capture_radius=5.0)
    params = flocking.Params(c1=0.0, max_speed=6.0)
    pipeline = routes.pipeline(terms=[flocking.Migration(c1=1.0, c2=0.2)])
    traj = flocking.simulate(routes.start(), params, steps=400, pipeline=pipeline)
    base = flocking.simulate(routes.start(), params, steps=400, pipeline=metrics.alone(pipeline))
    s = metrics.summary(
        traj, protected_radius=3.0, flock_radius=8.4, zones=[], routes=routes, baseline=base, d=7.0
    )
    assert s["arrival_rate"] == 1.0 and s["los_events"] == 0.0 and s["min_separation"] > 3.0
    assert s["incursions"] == 0.0 and s["efficiency_mean"] >= 0.98
    assert np.isfinite(s["extra_time_mean"]) and s["flocks_max"] == 1.0
    with pytest.raises(InvalidParameterError, match="radius"):
        metrics.losses_of_separation(traj, radius=0.0)
    with pytest.raises(InvalidParameterError, match="heading_tolerance"):
        metrics.flocks(traj, radius=1.0, heading_tolerance=200.0)


SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]


def everything(traj: Trajectory) -> dict[str, float]:
    return metrics.summary(traj, protected_radius=3.0, flock_radius=8.4, zones=[SQUARE], d=7.0)


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("shape", [(0, 0), (3, 0), (1, 2), (2, 1)])
def test_summary_of_degenerate_trajectories_without_warnings(shape):
    """Regression: no frames or no agents crashed zone_incursions; a single frame warned (all-NaN)."""
    t, n = shape
    s = everything(trajectory(np.arange(t * n * 2, dtype=float).reshape(t, n, 2) * 20.0))
    assert s["agents"] == n and s["los_events"] == 0.0 and s["incursions"] == 0.0
    assert np.isnan(s["accel_max"]) == (t < 2 or n == 0)
    assert np.isnan(s["arrival_rate"]) == (n == 0)


@pytest.mark.filterwarnings("error")
def test_everyone_arriving_at_the_first_step_is_measured():
    """Regression: with two frames comfort's jerk (no rows) crashed in numpy's max."""
    routes = flocking.Routes([[(0, 0), (0.5, 0)], [(20, 0), (20.5, 0)]])
    pipeline = routes.pipeline(terms=[flocking.Migration(c1=1.0, c2=0.2)])
    traj = flocking.simulate(
        routes.start(), flocking.Params(c1=0.0, max_speed=6.0), steps=5, pipeline=pipeline
    )
    assert traj.all_arrived and len(traj.times) == 2
    s = metrics.summary(traj, protected_radius=3.0, flock_radius=8.4, routes=routes, baseline=traj, d=7.0)
    assert s["arrival_rate"] == 1.0 and s["extra_time_max"] == 0.0 and np.isnan(s["jerk_max"])


def test_bad_metric_arguments_raise_typed_errors():
    traj = trajectory(np.zeros((3, 2, 2)), arrival=[1.0, np.nan])
    with pytest.raises(InvalidParameterError, match="time_limit"):
        metrics.arrival_rate(traj, time_limit=float("nan"))
    with pytest.raises(InvalidParameterError, match="time_limit"):
        metrics.arrival_rate(traj, time_limit=-1.0)
    with pytest.raises(InvalidParameterError, match="heading_tolerance"):
        metrics.flocks(traj, radius=1.0, heading_tolerance="wide")
    with pytest.raises(InvalidStateError, match="lengths"):
        metrics.route_efficiency(traj, [1.0])  # was broadcast silently
    with pytest.raises(InvalidStateError, match="agent id 1"):
        metrics.extra_time(traj, trajectory(np.zeros((3, 1, 2))))  # was matched to agent 0's row
    with pytest.raises(InvalidStateError, match="agent id 0"):
        metrics.extra_time(traj, trajectory(np.zeros((3, 0, 2))))
    stalled = Trajectory(
        np.array([0.0, 0.0, 1.0]),
        traj.ids,
        traj.positions,
        traj.velocities,
        traj.arrival_times,
        traj.final,
        2,
    )
    with pytest.raises(InvalidStateError, match="increasing"):
        metrics.comfort(stalled)
