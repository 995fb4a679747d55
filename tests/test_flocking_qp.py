"""The safety filter's shortcuts (flocking._qp, flocking._backup) against the general computation."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import flocking
from evaluation.safety_benchmark import lattice, setup_vehicle
from flocking import Pipeline, safety, vehicles
from flocking._backup import StopPlan
from flocking._qp import _clip, _enumerate, _surely_infeasible, _within
from flocking.safety import solve_qp

from .helpers import backup_by_steps


def _problems(seed, m, k, dim, jerk):
    """`m` random problems of `k` rows: unit normals, bounds from slack to hopeless (some within 1e-8 of
    the disks' reach, where the shortcut must not cut), padding anywhere among the rows."""
    rng = np.random.default_rng(seed)
    radius = float(rng.uniform(0.5, 3.0))
    g = rng.normal(size=(m, k, dim))
    g /= np.linalg.norm(g, axis=2, keepdims=True)
    b = rng.uniform(-1.3, 1.0, (m, k)) * radius
    centre = step = None
    if jerk:
        centre = rng.normal(size=(m, dim))
        centre *= (rng.uniform(0.0, 1.0, m) * radius / np.linalg.norm(centre, axis=1))[:, None]
        step = float(rng.uniform(0.05, 1.5)) * radius
    kind = rng.integers(0, 6, (m, k))
    edge = rng.uniform(-1e-8, 1e-8, (m, k)) * radius
    b = np.where(kind == 1, -radius + edge, b)  # at the first disk's reach
    if jerk:
        reach = np.einsum("mkd,md->mk", g, centre) - step
        b = np.where(kind == 2, reach + edge, b)  # at the second disk's reach
    b = np.where(kind == 3, -5.0 * radius, b)  # far beyond both
    pad = kind == 4
    g[pad], b[pad] = 0.0, np.inf
    nominal = rng.uniform(-2.0, 2.0, (m, dim)) * radius
    return nominal, g, b, radius, centre, math.inf if step is None else step


@settings(max_examples=150, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(1, 12),
    st.integers(0, 6),
    st.sampled_from([2, 3]),
    st.booleans(),
)
def test_shortcuts_are_bit_identical_to_the_enumeration(seed, m, k, dim, jerk):
    nominal, g, b, radius, centre, step = _problems(seed, m, k, dim, jerk)
    u, ok = solve_qp(nominal, g, b, radius, centre=centre, step=step)
    ref, ref_ok = _enumerate(nominal, g, b, radius, centre, step)
    np.testing.assert_array_equal(ok, ref_ok)
    np.testing.assert_array_equal(u, _within(ref, radius))


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.sampled_from([2, 3]), st.booleans())
def test_surely_infeasible_only_where_no_point_of_a_disk_fits(seed, k, dim, jerk):
    # the exact reach of a disk along a unit row is -r (first) or g . c - s (second); a flagged problem
    # has a row beyond one of them
    nominal, g, b, radius, centre, step = _problems(seed, 20, k, dim, jerk)
    flagged = _surely_infeasible(g, b, radius, centre, step)
    beyond = b < -radius
    if jerk:
        beyond |= b < np.einsum("mkd,md->mk", g, centre) - step
    assert not (flagged & ~beyond.any(axis=1)).any()
    _, ok = solve_qp(nominal, g, b, radius, centre=centre, step=step)
    assert not (flagged & ok).any()


def test_padding_between_rows_is_dropped():
    # the same problem with its rows spread over six slots among padding, and packed into two
    nominal = np.array([[1.0, 0.2]])
    g = np.zeros((1, 6, 2))
    b = np.full((1, 6), np.inf)
    g[0, 1], b[0, 1] = (1.0, 0.0), 0.3
    g[0, 4], b[0, 4] = (0.0, 1.0), -0.1
    u, ok = solve_qp(nominal, g, b, 1.0)
    packed, packed_ok = solve_qp(nominal, g[:, [1, 4]], b[:, [1, 4]], 1.0)
    assert ok[0] and packed_ok[0]
    np.testing.assert_array_equal(u, packed)
    np.testing.assert_allclose(u, [[0.3, -0.1]], rtol=0, atol=1e-15)


# ---------------------------------------------------------------------------------------------------------
# the stop backup's batches (flocking._backup): the rows whose closing speed changes sign, and the rows
# that can bind, are computed on their own; a batch must give what each row gives alone


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([(2.94, 2.0, 0.25, 36.0), (4.9, 9.8, 0.1, 15.0)]))
def test_backup_distance_of_a_batch_is_each_rows(seed, vehicle):
    plan = StopPlan(*vehicle)
    rng = np.random.default_rng(seed)
    c = rng.uniform(-40.0, 40.0, 24)
    alpha = rng.uniform(-6.0, 6.0, 24)
    c[:4], alpha[:4] = 0.0, [0.0, 1.0, -1.0, 0.0]  # no motion, pure acceleration
    got = plan.distance(c, alpha)
    alone = np.array([plan.distance(c[[r]], alpha[[r]])[0] for r in range(24)])
    np.testing.assert_array_equal(got, alone)
    scale = np.abs(c) * plan.g1 + np.abs(alpha) * plan.g2 + 1.0
    oracle = np.array([backup_by_steps(plan, x, y) for x, y in zip(c, alpha, strict=True)])
    np.testing.assert_allclose(got, oracle, rtol=0, atol=1e-10 * scale.max())


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_backup_rows_of_a_batch_are_each_rows(seed, static):
    plan = StopPlan(2.94, 2.0, 0.25, 36.0)
    rng = np.random.default_rng(seed)
    m = 16
    s = rng.uniform(-100.0, 900.0, m)  # inside and outside the safe set, bound and free
    c = rng.uniform(-20.0, 40.0, m)
    alpha_i, alpha_j = rng.uniform(-2.9, 2.9, (2, m))
    own = c * rng.uniform(0.0, 1.0, m)
    got = plan.rows(s, c, alpha_i, alpha_j, static=static, own=own)
    for r in range(m):
        one = plan.rows(s[[r]], c[[r]], alpha_i[[r]], alpha_j[[r]], static=static, own=own[[r]])
        for x, y in zip(got, one, strict=True):
            np.testing.assert_array_equal(x[[r]], y)
    _, _, outside, free = got
    # outside: not free, and even both backups' step leaves h' < 0, so h < 0 (time-consistency)
    h = plan.barrier(s, c, alpha_i, alpha_j, static=static)
    assert not (outside & free).any()
    assert (h[outside] < 0.0).all()


def test_filter_is_bit_identical_with_the_plain_enumeration(monkeypatch):
    # a fresh jittered PAV lattice (agents faster than the backup's v_row, pairs outside the safe set,
    # agents with 0-3 rows): the filter's trajectory with the shortcuts and with every problem enumerated
    def plain(nominal, g, b, radius, /, *, centre=None, step=math.inf):
        out, found = _enumerate(nominal, g, b, radius, centre if math.isfinite(step) else None, step)
        return _within(out, radius), found

    params, terms, cruise, _ = setup_vehicle(vehicles.PAV)
    start = lattice(400, params, cruise, 0.1)
    runs = []
    for solver in (solve_qp, plain):
        monkeypatch.setattr(safety, "solve_qp", solver)
        filt = safety.SafetyFilter(vehicles.PAV.protected_radius)
        traj = flocking.simulate(start, params, steps=12, pipeline=Pipeline(terms=terms, safety=filt))
        runs.append((traj, filt.record))
    (ours, rec), (theirs, ref) = runs
    assert rec.backups > 0 and rec.infeasible_pairs > 0 and rec.changed > 0  # the shortcuts were taken
    assert rec == ref
    np.testing.assert_array_equal(ours.positions, theirs.positions)
    np.testing.assert_array_equal(ours.final.accelerations, theirs.final.accelerations)


@settings(max_examples=100, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.sampled_from([(40, 2), (30, 3), (6, 7, 2), (0, 2)]),
    st.sampled_from([0.5, 1.0, 2.94, math.inf]),
)
def test_clip_scales_only_the_long_rows_bit_for_bit(seed, shape, bound):
    # the clip multiplies only the rows longer than the bound: the same bits as scaling every row by
    # min(1, bound / norm), zeros, signed zeros and rows at the bound included; a copy, never `x` itself
    rng = np.random.default_rng(seed)
    x = rng.normal(size=shape) * rng.uniform(0.0, 3.0, (*shape[:-1], 1))
    flat = x.reshape(-1, shape[-1])
    if len(flat) >= 3:
        flat[0], flat[1] = 0.0, -0.0
        flat[2] *= bound / np.linalg.norm(flat[2]) if math.isfinite(bound) else 1.0
    norms = np.sqrt(np.einsum("...i,...i->...", x, x))
    scale = np.divide(bound, norms, out=np.ones_like(norms), where=norms > bound)
    got = _clip(x, bound)
    assert got is not x and got.shape == x.shape
    np.testing.assert_array_equal(got.view(np.int64), (x * scale[..., None]).view(np.int64))
