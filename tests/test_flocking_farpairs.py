"""Tests of flocking._farpairs: the safety filter's Verlet list of far pairs holds every pair that a fresh
brute-force search finds, on random moving agents, and the filter's results do not change with it."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flocking import Params, SafetyFilter, State, step
from flocking import _farpairs as fp
from flocking._braking import JerkPlan
from flocking._pairrows import _PairRows
from flocking._qp import _norms
from flocking.sim import Pipeline, select_stage, sense

LISTS = settings(max_examples=60, deadline=None)


def _brute_candidates(q, reach, low):
    """All pairs i < j with ``low < |q_i - q_j| <= max(reach_i, reach_j)``, O(n^2)."""
    i, j = np.triu_indices(len(q), 1)
    d = _norms(q[i] - q[j])
    keep = (d > low) & (d <= np.maximum(reach[i], reach[j]))
    return set(zip(i[keep].tolist(), j[keep].tolist(), strict=True))


def _unordered(i, j):
    return set(zip(np.minimum(i, j).tolist(), np.maximum(i, j).tolist(), strict=True))


@LISTS
@given(st.integers(0, 2**32 - 1), st.integers(2, 80), st.floats(0.02, 0.3), st.floats(1.0, 20.0))
def test_list_holds_every_pair_a_fresh_search_finds(seed, n, step_size, skin):
    # random agents moving by random amounts (a fraction of the skin, heavy-tailed, sometimes permuted):
    # after every update the list's candidates are exactly the brute-force pairs, rebuilt or kept
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.0, 100.0, (n, 2))
    reach = rng.uniform(0.0, 40.0, n)
    low = 10.0
    far = None
    for _ in range(12):
        far = fp.update(far, q, reach, skin=skin, low=low)
        i, j, d = fp.candidates(far, q, reach, low=low)
        assert _unordered(i, j) == _brute_candidates(q, reach, low)
        assert len(_unordered(i, j)) == len(i)  # each pair once
        np.testing.assert_allclose(d, _norms(q[i] - q[j]))
        # a few agents move far more than the others, and all of them drift together
        scale = step_size * skin * rng.exponential(1.0, (n, 1)) ** 2
        q = q + rng.normal(0.0, 1.0, q.shape) * scale + rng.normal(0.0, 50.0, 2)
        reach = np.maximum(reach + rng.normal(0.0, 1.0, n) * scale[:, 0], 0.0)
        if rng.uniform() < 0.1:
            order = rng.permutation(n)
            q, reach = q[order], reach[order]


def test_small_moves_keep_the_list():
    # the point of the list: moves within the skin neither rebuild it nor lose a pair
    rng = np.random.default_rng(1)
    q = rng.uniform(0.0, 1000.0, (300, 2))
    reach = rng.uniform(50.0, 150.0, 300)
    far = fp.allocate(q, reach, skin=20.0, low=60.0)
    for _ in range(5):
        q = q + rng.normal(0.0, 0.5, q.shape) + np.array([7.5, 0.0])
        assert fp.update(far, q, reach, skin=20.0, low=60.0) is far
        assert _unordered(*fp.candidates(far, q, reach, low=60.0)[:2]) == _brute_candidates(q, reach, 60.0)
    # a move beyond half the skin relative to the others rebuilds it
    q[0] += 11.0
    assert fp.update(far, q, reach, skin=20.0, low=60.0) is not far


def test_partner_move_counts():
    # the list keeps the pair (0, 1) within agent 0's grown reach although neither agent's own move and
    # growth exceed the skin: it is their sum that must not
    q = np.vstack([[0.0, 0.0], [41.0, 0.0], np.column_stack([np.full(8, 500.0), 50.0 * np.arange(8)])])
    reach = np.concatenate([[30.0], np.zeros(9)])
    far = fp.allocate(q, reach, skin=10.0, low=5.0)
    q[1, 0] -= 6.0  # 35 m from agent 0
    reach[0] = 35.0
    far = fp.update(far, q, reach, skin=10.0, low=5.0)
    assert (0, 1) in _unordered(*fp.candidates(far, q, reach, low=5.0)[:2])


def test_pairs_leaving_the_selection_radius_are_found():
    # a pair 7 m apart at the build (inside `low` = 10 m) whose agents move 2 m apart each is now 11 m
    # apart: the list looks at the pairs down to low - 2 max e at the build, and finds it
    q = np.vstack([[0.0, 0.0], [7.0, 0.0], np.column_stack([np.full(8, 500.0), 50.0 * np.arange(8)])])
    reach = np.concatenate([[20.0, 20.0], np.zeros(8)])
    far = fp.allocate(q, reach, skin=10.0, low=10.0)
    q[0, 0], q[1, 0] = -2.0, 9.0
    assert fp.update(far, q, reach, skin=10.0, low=10.0) is far
    assert _unordered(*fp.candidates(far, q, reach, low=10.0)[:2]) == {(0, 1)}


def test_wrong_shape_rebuilds():
    q = np.zeros((3, 2))
    far = fp.allocate(q, np.ones(3), skin=1.0, low=0.5)
    assert not fp.covers(far, np.zeros((4, 2)), np.ones(4))
    assert not fp.covers(far, np.zeros((3, 3)), np.ones(3))


def _brute_far_pairs(q, v, acc, plan, *, protected, low, radius, top, dt, max_jerk, velocity_error):
    """The old search, O(n^2): pairs farther than `low` within the reach of the agent whose velocity
    deviates more from the mean, ``min(radius, protected + clear(2 (w + top dt), top))``."""
    n = len(q)
    w = _norms(v - v.mean(axis=0))
    reach = np.minimum(radius, protected + plan.clear(2.0 * (w + top * dt) + velocity_error, np.full(n, top)))
    i, j = np.triu_indices(n, 1)
    d = _norms(q[i] - q[j])
    keep = (d > low) & (d <= np.maximum(reach[i], reach[j]))
    return i[keep], j[keep]


@LISTS
@given(st.integers(0, 2**32 - 1), st.integers(2, 60), st.floats(0.5, 3.0), st.floats(0.0, 1.0))
def test_far_pairs_are_the_binding_ones_of_a_brute_force_search(seed, n, a_max, velocity_error):
    # the pairs returned are those of a brute-force search that pass the pair test, and every pair the
    # test drops is one that the filter's free test drops too (it cannot bind in the step)
    rng = np.random.default_rng(seed)
    jerk, dt, protected, low = 2.0 * a_max, 0.25, 5.0, 20.0
    plan = JerkPlan(a_max, jerk, dt, brake=a_max * (1 - 1e-3), share=0.5, disk=1 - 1e-9)
    q = rng.uniform(0.0, 400.0, (n, 2))
    v = rng.normal(0.0, 6.0, (n, 2))
    acc = rng.normal(0.0, a_max / 2, (n, 2))
    acc *= np.minimum(1.0, a_max / np.maximum(_norms(acc), 1e-300))[:, None]
    far = None
    options = {
        "plan": plan,
        "protected": protected,
        "low": low,
        "radius": 300.0,
        "top": float(_norms(acc).max()) + jerk * dt,
        "dt": dt,
        "max_jerk": jerk,
        "velocity_error": velocity_error,
    }
    for _ in range(5):
        far, f, j = fp.jerk_far_pairs(far, q, v, acc, **options)
        bi, bj = _brute_far_pairs(q, v, acc, **options)
        found, brute = _unordered(f, j), _unordered(bi, bj)
        assert found <= brute and len(found) == len(f)
        w = _norms(v - v.mean(axis=0))
        assert np.all((w[f] > w[j]) | ((w[f] == w[j]) & (f < j)))  # from the faster agent
        dropped = np.array(sorted(brute - found), dtype=np.intp).reshape(-1, 2)
        a, b = dropped[:, 0], dropped[:, 1]
        dq, dv = q[a] - q[b], v[a] - v[b]
        dist = _norms(dq)
        c = -np.einsum("md,md->m", dq / dist[:, None], dv) + velocity_error
        an = _norms(acc)
        pair_top = np.minimum(np.maximum(an[a], an[b]) + jerk * dt, a_max)
        assert np.all(dist - protected >= plan.clear(c + 2.0 * dt * pair_top, pair_top))
        q = q + dt * v + rng.normal(0.0, 2.0, q.shape)
        v = v + rng.normal(0.0, 1.0, v.shape)


def _old_jerk_far_pairs(self, o, params, plan, radius, top):
    """The filter's far pairs from the brute-force search above (the reference), each from the agent whose
    velocity deviates more from the mean and sorted, as :func:`flocking._farpairs.jerk_far_pairs` gives
    them (the order of the rows changes the last bit of a QP's solution)."""
    i, j = _brute_far_pairs(
        o.positions,
        o.velocities,
        o.accelerations,
        plan,
        protected=self._ds,
        low=params.selection_radius,
        radius=radius,
        top=top,
        dt=params.dt,
        max_jerk=params.max_jerk,
        velocity_error=self.velocity_error,
    )
    w = _norms(o.velocities - o.velocities.mean(axis=0))
    swap = (w[j] > w[i]) | ((w[j] == w[i]) & (j < i))
    f, j = np.where(swap, j, i), np.where(swap, i, j)
    order = np.lexsort((j, f))
    return f[order], j[order]


def test_filter_results_unchanged_by_the_list(monkeypatch):
    # a jittery flock (a lattice with a wide velocity spread): the filter with the list and with the
    # brute-force search gives the same accelerations, step after step
    rng = np.random.default_rng(3)
    side, d = 12, 30.0
    x, y = np.meshgrid(np.arange(side) * d, np.arange(side) * d)
    q = np.column_stack([x.ravel(), y.ravel()]) + rng.uniform(-3.0, 3.0, (side * side, 2))
    v = np.array([10.0, 0.0]) + rng.normal(0.0, 4.0, q.shape)
    params = Params(d=30.0, max_accel=2.0, max_jerk=4.0, dt=0.25, sensor_range=400.0, c1=0.0, c2=0.1)
    state = State(q, v, q + np.array([5000.0, 0.0]))
    with_list, reference, driver = SafetyFilter(5.0), SafetyFilter(5.0), SafetyFilter(5.0)
    found = {"list": 0, "reference": 0}
    listed, old = _PairRows._jerk_far_pairs, _old_jerk_far_pairs

    def counted(name, search):
        def far_pairs(self, *args):
            f, j = search(self, *args)
            found[name] += len(f)
            return f, j

        return far_pairs

    for _ in range(12):
        o = sense(state, select_stage(state, params), params)
        nominal = rng.normal(0.0, 1.5, q.shape)
        with monkeypatch.context() as m:
            m.setattr(_PairRows, "_jerk_far_pairs", counted("list", listed))
            a = with_list.filter(o, nominal, params)
            m.setattr(_PairRows, "_jerk_far_pairs", counted("reference", old))
            b = reference.filter(o, nominal, params)
        np.testing.assert_array_equal(a.accelerations, b.accelerations)
        np.testing.assert_array_equal(a.changed, b.changed)
        assert a.infeasible_pairs == b.infeasible_pairs
        state = step(state, params, pipeline=Pipeline(safety=driver))
    # far pairs were found, the pair test dropped some, and the list was kept across steps
    assert 0 < found["list"] < found["reference"]
    assert with_list._far is not None and with_list._far.builds < 12
