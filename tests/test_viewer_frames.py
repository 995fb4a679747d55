"""Tests of flocking.viewer.frames: the binary frame layout, the flock labels and the live metrics, against
a brute-force union-find and flocking.metrics on the same frames."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import flocking
from flocking import InvalidStateError, metrics
from flocking.viewer import LiveMetrics, decode_frame, encode_frame, flock_labels
from flocking.viewer.frames import HEADER_BYTES, MAGIC

coords = st.floats(-5e4, 5e4, allow_nan=False, width=64)


@st.composite
def frames(draw, max_n=40):
    n = draw(st.integers(0, max_n))
    q = draw(arrays(np.float64, (n, 2), elements=coords))
    p = draw(arrays(np.float64, (n, 2), elements=st.floats(-50, 50)))
    a = draw(arrays(np.float64, (n, 2), elements=st.floats(-5, 5)))
    ids = np.array(draw(st.lists(st.integers(-(2**31), 2**31 - 1), min_size=n, max_size=n, unique=True)),
                   dtype=np.int64)  # fmt: skip
    labels = draw(arrays(np.int64, (n,), elements=st.integers(-1, 2**31 - 1)))
    return ids, q, p, a, labels


@settings(max_examples=60)
@given(frames(), st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1), st.floats(0, 1e7), st.integers(0, 7))
def test_round_trip(frame, seq, step, time, flags):
    ids, q, p, a, labels = frame
    raw = encode_frame(ids, q, p, a, labels, seq=seq, step=step, time=time, flags=flags)
    assert len(raw) == HEADER_BYTES + 32 * len(ids)
    f = decode_frame(raw)
    assert (f.seq, f.step, f.time, f.flags) == (seq, step, time, flags)
    assert f.ids.tolist() == ids.tolist()
    assert f.labels.tolist() == labels.tolist()
    np.testing.assert_array_equal(f.positions, q.astype(np.float32))
    np.testing.assert_array_equal(f.velocities, p.astype(np.float32))
    np.testing.assert_array_equal(f.accelerations, a.astype(np.float32))


def test_layout_is_the_documented_one():
    raw = encode_frame(
        [5, 9], [[1, 2], [3, 4]], [[5, 6], [7, 8]], None, [5, -1], seq=3, step=4, time=2.5, flags=1
    )
    magic, n, seq, step, time, flags, _ = struct.unpack_from("<IIIIdII", raw)
    assert (magic, n, seq, step, time, flags) == (MAGIC, 2, 3, 4, 2.5, 1)
    assert raw[:4] == b"PVF1"
    assert struct.unpack_from("<2i2i4f4f4f", raw, HEADER_BYTES) == (
        5, 9, 5, -1, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 0.0, 0.0, 0.0, 0.0
    )  # fmt: skip


def test_degenerate_raises():
    with pytest.raises(InvalidStateError, match="`positions` must be an \\(2, dim >= 2\\) array"):
        encode_frame([0, 1], [[0.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]])
    with pytest.raises(InvalidStateError, match="`ids` must fit in int32, but found 4294967296"):
        encode_frame([2**32], [[0.0, 0.0]], [[0.0, 0.0]])
    with pytest.raises(InvalidStateError, match="`ids` must be a 1-d array of integers"):
        encode_frame([0.5], [[0.0, 0.0]], [[0.0, 0.0]])
    with pytest.raises(InvalidStateError, match="frame magic number"):
        decode_frame(b"\0" * 40)
    with pytest.raises(InvalidStateError, match="must be 64 bytes for 1 agents, but found 63"):
        decode_frame(encode_frame([1], [[0.0, 0.0]], [[0.0, 0.0]])[:-1])


def _brute_labels(q, p, ids, radius, tolerance):
    """Union-find over all O(n^2) pairs, with the heading test written from its definition."""
    n = len(q)
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            if math.dist(q[i], q[j]) >= radius:
                continue
            ni, nj = np.linalg.norm(p[i]), np.linalg.norm(p[j])
            cos = float(p[i] @ p[j]) / (ni * nj) if ni > 0 and nj > 0 else 0.0
            if cos >= math.cos(math.radians(tolerance)) - 1e-12:
                parent[find(i)] = find(j)
    roots = [find(i) for i in range(n)]
    out = []
    for i in range(n):
        members = [k for k in range(n) if roots[k] == roots[i]]
        out.append(min(ids[k] for k in members) if len(members) > 1 else -1)
    return out


@settings(max_examples=60)
@given(st.integers(0, 25).flatmap(lambda n: st.tuples(
    arrays(np.float64, (n, 2), elements=st.floats(0, 40)),
    arrays(np.float64, (n, 2), elements=st.sampled_from([-1.0, 0.0, 0.5, 1.0, 2.0])),
)), st.sampled_from([0.0, 30.0, 90.0, 180.0]))  # fmt: skip
def test_flock_labels_match_brute_force(qp, tolerance):
    q, p = qp
    ids = np.arange(len(q))[::-1] * 3 + 7
    got = flock_labels(q, p, ids, radius=8.0, heading_tolerance=tolerance)
    assert got.tolist() == _brute_labels(q, p, ids, 8.0, tolerance)


def test_flock_labels_agree_with_metrics_flocks():
    sc = flocking.scenarios.two_streams(per_stream=6, vehicle=None)
    traj = sc.run(steps=400, save_every=40)
    fl = metrics.flocks(traj, radius=sc.params.r, heading_tolerance=30.0)
    for f in range(len(traj.times)):
        alive = ~np.isnan(traj.positions[f, :, 0])
        got = flock_labels(
            traj.positions[f, alive], traj.velocities[f, alive], traj.ids[alive], radius=sc.params.r
        )
        expected = np.where(fl.labels[f, alive] >= 0, traj.ids[np.maximum(fl.labels[f, alive], 0)], -1)
        assert got.tolist() == expected.tolist()
    assert fl.count.max() >= 1  # the check saw flocks


@st.composite
def trajectories(draw):
    """Random walks of a few agents on a small square (close encounters are common), agents leaving."""
    n = draw(st.integers(2, 8))
    t = draw(st.integers(1, 12))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    q = np.cumsum(rng.normal(0.0, 2.0, (t, n, 2)), axis=0) + rng.uniform(0, 10, (1, n, 2))
    leave = rng.integers(1, t + 2, n)  # agent k flies frames [0, leave_k)
    for k in range(n):
        q[leave[k] :, k] = np.nan
    times = np.arange(t) * 0.5
    return flocking.Trajectory(
        times=times,
        ids=np.arange(n) + 100,
        positions=q,
        velocities=np.zeros_like(q),
        arrival_times=np.full(n, np.nan),
        final=flocking.State(np.zeros((0, 2))),
    )


@settings(max_examples=80)
@given(trajectories(), st.sampled_from([None, 4.0, 50.0]))
def test_live_metrics_match_trajectory_metrics(traj, search_radius):
    live = LiveMetrics(len(traj.ids), protected_radius=3.0, search_radius=search_radius)
    separation = []
    for f in range(len(traj.times)):
        alive = ~np.isnan(traj.positions[f, :, 0])
        live.update(traj.positions[f, alive], traj.ids[alive])
        separation.append(live.min_separation)
        assert live.arrived == len(traj.ids) - alive.sum()
        q = traj.positions[f, alive]
        expected = sorted(
            (i, j)
            for i in range(len(q))
            for j in range(i + 1, len(q))
            if math.dist(q[i], q[j]) <= live.search_radius
        )
        assert sorted(map(tuple, live.pairs.tolist())) == expected
    np.testing.assert_allclose(separation, metrics.min_separation(traj), rtol=1e-12)
    assert live.losses == metrics.losses_of_separation(traj, radius=3.0).count


def test_flock_labels_with_known_pairs_are_the_same():
    rng = np.random.default_rng(5)
    q, p = rng.uniform(0, 60, (80, 2)), rng.normal(0, 1, (80, 2))
    ids = np.arange(80) + 10
    live = LiveMetrics(80, protected_radius=3.0, search_radius=8.0)
    live.update(q, ids)
    assert len(live.pairs) > 20
    got = flock_labels(q, p, ids, radius=8.0, heading_tolerance=60.0, pairs=live.pairs)
    assert got.tolist() == flock_labels(q, p, ids, radius=8.0, heading_tolerance=60.0).tolist()
    with pytest.raises(InvalidStateError, match=r"`pairs` must be an \(m, 2\) array of rows below 80"):
        flock_labels(q, p, ids, radius=8.0, pairs=np.array([[0, 80]]))


def test_live_metrics_options_raise():
    with pytest.raises(flocking.InvalidParameterError, match="`protected_radius`"):
        LiveMetrics(3, protected_radius=-1.0)
