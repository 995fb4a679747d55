"""Tests of evaluation/experiments/cd_ablation.py: its geometry, its cross-stream metrics against a
hand-made trajectory, and its paired differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evaluation.experiments import cd_ablation as cd
from flocking import State, Trajectory
from flocking.vehicles import PAV


def _trajectory(positions: np.ndarray, velocities: np.ndarray, dt: float = 1.0) -> Trajectory:
    t, n = positions.shape[:2]
    return Trajectory(
        times=np.arange(t) * dt,
        ids=np.arange(n),
        positions=positions,
        velocities=velocities,
        arrival_times=np.full(n, np.nan),
        final=State(positions[-1]),
        steps=t - 1,
    )


def test_cross_metrics_against_a_hand_made_trajectory():
    """Agents 0, 1 (stream 0) and 2, 3 (stream 1), all flying +x at 10 m/s on parallel lines: agent 2
    flies 5 m beside agent 0 in frames 2-4 (joined), 500 m away otherwise; agent 3 flies 500 m off in
    the opposite direction (never joined); agent 1 with agent 0 throughout."""
    t, radius = 8, 20.0
    x = 10.0 * np.arange(t)
    pos = np.zeros((t, 4, 2))
    vel = np.zeros((t, 4, 2))
    pos[:, 0] = np.column_stack([x, np.zeros(t)])
    pos[:, 1] = np.column_stack([x, np.full(t, 10.0)])
    pos[:, 2] = np.column_stack([x, np.where((np.arange(t) >= 2) & (np.arange(t) <= 4), -5.0, -500.0)])
    pos[:, 3] = np.column_stack([-x, np.full(t, 500.0)])
    vel[:, :3] = [10.0, 0.0]
    vel[:, 3] = [-10.0, 0.0]
    out = cd.cross_metrics(_trajectory(pos, vel), np.array([0, 0, 1, 1]), radius=radius)
    # 0, 1 and 2 form one flock in frames 2-4: all three are joined then, 3 never
    assert out["join_fraction"] == pytest.approx(3 / 4)
    assert out["join_time_mean"] == pytest.approx(2.0)
    # within 20 m of the other stream in frames 2-4 (1 s each): agents 0 (5 m), 1 (15 m) and 2
    assert out["near_time_mean"] == pytest.approx((3 + 3 + 3 + 0) / 4)
    assert out["inter_min"] == pytest.approx(5.0)
    assert math.isnan(out["leave_delay_mean"])
    # forks at x = 25 and destinations at x = 100: past the fork from frame 3 (x = 30); last joined 4
    forks = np.array([[25.0, 0.0], [25.0, 10.0], [25.0, -5.0], [-25.0, 500.0]])
    dest = forks + np.array([[75.0, 0.0]] * 3 + [[-75.0, 0.0]])
    out = cd.cross_metrics(_trajectory(pos, vel), np.array([0, 0, 1, 1]), radius=radius, forks=forks,
                           destinations=dest)  # fmt: skip
    assert out["leave_delay_mean"] == pytest.approx(4.0 - 3.0)


def test_build_geometry_depends_on_the_seed_not_the_reading():
    for kind in cd.KINDS:
        on = cd.build(kind, "heading", 3, per_stream=3)
        off = cd.build(kind, "none", 3, per_stream=3)
        assert on.params.direction.value == "heading" and off.params.direction.value == "none"
        assert np.array_equal(on.routes.waypoints, off.routes.waypoints)
        assert not np.array_equal(
            on.routes.waypoints, cd.build(kind, "heading", 4, per_stream=3).routes.waypoints
        )
        assert on.groups.tolist() == [0, 0, 0, 1, 1, 1]
        assert on.pipeline.safety is not None and on.pipeline.arrive == on.routes.arrive
    with pytest.raises(ValueError, match="`kind` must be one of"):
        cd.build("roundabout", "heading", 0)


def test_streams_share_their_leg_or_lane():
    merge = cd.build("merge", "heading", 0, per_stream=3)
    w = merge.routes.waypoints
    assert np.allclose(w[:, 1], 0.0) and np.allclose(w[:, 2], w[0, 2])  # the shared leg, both streams
    head_on = cd.build("head-on", "heading", 0, per_stream=3)
    start, goal = head_on.routes.waypoints[:, 0], head_on.routes.waypoints[:, 1]
    assert np.all(np.sign(goal[:, 0] - start[:, 0]) == [1, 1, 1, -1, -1, -1])
    side = cd.build("side-by-side", "heading", 0, per_stream=3)
    s = side.routes.waypoints[:, 0]
    gap = s[3:, 1].min() - s[:3, 1].max()  # nearest rows of the two lanes
    assert gap == pytest.approx(cd.SIDE_GAP * side.params.d, rel=1e-12)


def test_paired_differences_and_their_verdict():
    rows = []
    for seed in range(5):
        base = {m: float(seed) for m in cd.METRICS}
        rows.append({"kind": "merge", "direction": "heading", "seed": seed, **base})
        rows.append(
            {"kind": "merge", "direction": "none", "seed": seed, **base, "extra_time_mean": seed + 2.0}
        )
    none = next(r for r in cd.summarise(rows) if r["direction"] == "none")
    assert none["extra_time_mean_diff"] == pytest.approx(2.0)
    assert cd.measurable(none, "extra_time_mean")
    assert none["min_separation_diff"] == 0.0 and not cd.measurable(none, "min_separation")
    # a consistent but rounding-level difference is not measurable: 1e-6 on a mean of 2
    for r in rows:
        r["accel_max"] = 2.0 + (1e-6 if r["direction"] == "none" else 0.0) + 1e-3 * r["seed"]
    none = next(r for r in cd.summarise(rows) if r["direction"] == "none")
    assert none["accel_max_diff_lo"] > 0 and not cd.measurable(none, "accel_max")
    text, files = cd.report(rows, None)  # type: ignore[arg-type]
    assert "**merge**" in text and "2.000*" in text and files == []


def test_tiny_run_rows():
    (row,) = cd.run("head-on", "none", 0, per_stream=2)
    for m in cd.METRICS:
        assert m in row
    assert row["arrival_rate"] == 1.0 and row["los_events"] == 0.0
    assert row["accel_max"] <= PAV.max_accel * (1 + 1e-9)
    assert len(cd.tasks("tiny")) == 2 * 2 * 2


def test_sweep_opposite_streams_meet():
    """The sweep's opposite streams come within the flocking range of each other, where c_d acts (they
    used to be two_streams' opposite streams, which pass 1.8 km apart at PAV scale)."""
    from evaluation.experiments import sweep

    sc = sweep.build("opposite-streams", "none-d=150", 0, size="tiny")
    assert sc.params.direction.value == "none"
    same = cd.build("head-on", "none", 0, per_stream=sweep._SIZES["tiny"]["per_stream"])
    assert np.array_equal(sc.routes.waypoints, same.routes.waypoints)
    traj = sc.run()
    cross = cd.cross_metrics(traj, sc.groups, radius=sc.params.r)
    assert cross["inter_min"] < sc.params.r and cross["near_time_mean"] > 0
