"""Tests of flocking._farpairs: the safety filter's Verlet list of far pairs holds every pair that a fresh
brute-force search finds, on random moving agents, and the filter's results do not change with it."""

from __future__ import annotations

import math
from dataclasses import replace as dataclass_replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from flocking import Params, SafetyFilter, State, simulate, step
from flocking import _farpairs as fp
from flocking import sim as sim_module
from flocking._backup import StopPlan
from flocking._braking import JerkPlan
from flocking._pairrows import _PairRows
from flocking._qp import _norms
from flocking.sim import Pipeline, select_stage, sense

LISTS = settings(max_examples=60, deadline=None)


def _pairs_within(q, group, radius, low=-np.inf):
    """All pairs i < j with ``low < |q_i - q_j| <= radius[group_i, group_j]``, O(n^2)."""
    i, j = np.triu_indices(len(q), 1)
    d = _norms(q[i] - q[j])
    keep = (d > low) & (d <= radius[group[i], group[j]])
    return set(zip(i[keep].tolist(), j[keep].tolist(), strict=True))


def _unordered(i, j):
    return set(zip(np.minimum(i, j).tolist(), np.maximum(i, j).tolist(), strict=True))


@LISTS
@given(
    st.integers(0, 2**32 - 1),
    st.integers(2, 80),
    st.floats(0.02, 0.5),
    st.floats(1.0, 20.0),
    st.floats(0.5, 5.0),
    st.integers(1, 4),
)
def test_list_holds_every_pair_while_it_covers_the_agents(seed, n, step_size, skin, speed, n_groups):
    # random agents moving and accelerating by random amounts (a fraction of the skins, heavy-tailed, with
    # a common drift, sometimes permuted): while the list covers them it lists every pair within the
    # build radii less the skin, and a step returns exactly its listed pairs now beyond `low`
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.0, 100.0, (n, 2))
    v = rng.normal(0.0, 5.0, (n, 2))
    groups = np.array_split(rng.permutation(n), n_groups)
    group = np.zeros(n, dtype=np.intp)
    for k, g in enumerate(groups):
        group[g] = k
    radius = rng.uniform(0.0, 40.0, (n_groups, n_groups))
    radius = np.maximum(radius, radius.T)
    low = 10.0
    far = fp.allocate(q, v, groups, radius, skin=skin, speed=speed)
    within = _pairs_within(q, group, radius)
    assert _unordered(far.i, far.j) == within and len(far.i) == len(within)
    for _ in range(12):
        scale = step_size * rng.exponential(1.0, (n, 1)) ** 2
        q = q + rng.normal(0.0, 1.0, q.shape) * scale * skin + rng.normal(0.0, 50.0, 2)
        v = v + rng.normal(0.0, 1.0, v.shape) * scale * speed + rng.normal(0.0, 5.0, 2)
        if rng.uniform() < 0.1:
            order = rng.permutation(n)
            q, v, group = q[order], v[order], group[order]
            groups = [np.flatnonzero(group == k) for k in range(n_groups)]
        if not fp.covers(far, q, v):
            far = fp.allocate(q, v, groups, radius, skin=skin, speed=speed)
            continue
        i, j, d = fp.candidates(far, q, low=low)
        beyond = _norms(q[far.i] - q[far.j]) > low
        assert _unordered(i, j) == _unordered(far.i[beyond], far.j[beyond])
        np.testing.assert_allclose(d, _norms(q[i] - q[j]))
        assert _pairs_within(q, group, radius - skin, low) <= _unordered(i, j)


def test_small_moves_keep_the_list():
    # the point of the list: moves within the skins do not rebuild it
    rng = np.random.default_rng(1)
    q = rng.uniform(0.0, 1000.0, (300, 2))
    v = rng.normal(0.0, 3.0, (300, 2))
    far = fp.allocate(q, v, [np.arange(300)], np.array([[100.0]]), skin=20.0, speed=2.0)
    for _ in range(5):
        q = q + rng.normal(0.0, 0.5, q.shape) + np.array([7.5, 0.0])
        v = v + rng.normal(0.0, 0.1, v.shape) + np.array([1.0, 0.0])
        assert fp.covers(far, q, v)
    moved, turned = q.copy(), v.copy()
    moved[0] += 11.0  # beyond half the position skin relative to the others
    turned[0] += 2.1  # beyond the velocity skin
    assert not fp.covers(far, moved, v) and not fp.covers(far, q, turned)
    assert not fp.covers(far, q, v, key=(1.0,))  # built for other parameters


def test_pairs_leaving_the_selection_radius_are_found():
    # a pair 7 m apart at the build (inside `low` = 10 m) whose agents move 2 m apart each is now 11 m
    # apart: a step looks at the pairs down to low - 2 max e at the build, and finds it
    q = np.vstack([[0.0, 0.0], [7.0, 0.0], np.column_stack([np.full(8, 500.0), 50.0 * np.arange(8)])])
    v = np.zeros_like(q)
    groups = [np.array([0, 1]), np.arange(2, 10)]
    far = fp.allocate(q, v, groups, np.array([[20.0, 0.0], [0.0, 0.0]]), skin=10.0, speed=1.0)
    q[0, 0], q[1, 0] = -2.0, 9.0
    assert fp.covers(far, q, v)
    assert _unordered(*fp.candidates(far, q, low=10.0)[:2]) == {(0, 1)}


def test_no_pairs_of_fewer_than_two_agents():
    plan = JerkPlan(2.0, 4.0, 0.25, brake=2.0 * (1 - 1e-3), share=0.5, disk=1 - 1e-9)
    options = {"plan": plan, "protected": 5.0, "low": 10.0, "radius": 100.0, "sensor_range": 100.0}
    for n in (0, 1):
        q = np.zeros((n, 2))
        far, f, j = fp.jerk_far_pairs(None, q, q, None, dt=0.25, max_jerk=4.0, **options)
        assert len(f) == len(j) == len(far.i) == 0


def test_wrong_shape_rebuilds():
    q = np.zeros((3, 2))
    far = fp.allocate(q, q, [np.arange(3)], np.ones((1, 1)), skin=1.0, speed=1.0)
    assert not fp.covers(far, np.zeros((4, 2)), np.zeros((4, 2)))
    assert not fp.covers(far, np.zeros((3, 3)), np.zeros((3, 3)))


def _brute_far_pairs(q, v, acc, plan, *, protected, low, radius, sensor_range, dt, max_jerk, velocity_error):
    """The far pairs by brute force, O(n^2): all pairs farther than `low` and within `radius` that the
    pair test of :func:`flocking._farpairs.jerk_far_pairs` keeps."""
    i, j = np.triu_indices(len(q), 1)
    d = _norms(q[i] - q[j])
    an = np.zeros(len(q)) if acc is None else _norms(acc)
    pair_top = np.minimum(np.maximum(an[i], an[j]) + max_jerk * dt, plan.a_max)
    c = (_norms(v[i] - v[j]) + 2.0 * dt * pair_top + velocity_error) * (1.0 + 1e-9) + 1e-9
    keep = (d > low) & (d <= radius) & (d - protected < plan.clear(c, pair_top))
    return i[keep], j[keep]


def test_pairs_at_the_edge_of_the_skins_are_found():
    # two agents at rest, beyond the reach of their relative speed at the build by half the position
    # skin, then close 0.98 of it, speed up towards each other by 0.99 of twice the velocity skin and
    # accelerate towards each other by 0.99 of the acceleration skin: the list, kept, holds them, and
    # they can bind
    a_max, jerk, dt, protected, low = 2.0, 4.0, 0.25, 5.0, 20.0
    plan = JerkPlan(a_max, jerk, dt, brake=a_max * (1 - 1e-3), share=0.5, disk=1 - 1e-9)
    rest = np.column_stack([np.full(10, 5000.0), 300.0 * np.arange(10)])
    options = {"plan": plan, "protected": protected, "low": low, "radius": 1e4, "sensor_range": 1e4}
    options |= {"dt": dt, "max_jerk": jerk, "skin": 0.5, "speed": 3.0, "accel": 0.5}
    q = np.vstack([[0.0, 0.0], [0.0, 2000.0], rest])
    v = np.zeros_like(q)
    acc = np.zeros_like(q)
    gap = fp.jerk_far_pairs(None, q, v, acc, **options)[0].skin
    edge = gap / 0.5  # the skin is half the largest query radius without it; all agents at rest
    q[1] = edge + 0.5 * gap, 0.0
    far, f, _ = fp.jerk_far_pairs(None, q, v, acc, **options)
    assert far.skin == gap and len(f) == 0
    q[0, 0], q[1, 0] = 0.49 * gap, edge + 0.01 * gap
    v[0, 0], v[1, 0] = 0.99 * 3.0, -0.99 * 3.0
    acc[0, 0], acc[1, 0] = 0.99 * 0.5, -0.99 * 0.5
    kept, f, j = fp.jerk_far_pairs(far, q, v, acc, **options)
    assert kept is far and _unordered(f, j) == {(0, 1)}
    acc[0, 0] = 0.51  # beyond the acceleration skin: kept, the agent's pairs searched apart
    kept, f, j = fp.jerk_far_pairs(far, q, v, acc, **options)
    assert kept.builds == 1 and _unordered(f, j) == {(0, 1)}


def _old_far_pairs(q, v, plan, *, protected, low, radius, top, dt, velocity_error):
    """The search before the list, O(n^2): pairs farther than `low` within the reach ``min(radius,
    protected + clear(2 (w + top dt), top))`` of the agent whose velocity deviates more from the mean."""
    n = len(q)
    w = _norms(v - v.mean(axis=0))
    reach = np.minimum(radius, protected + plan.clear(2.0 * (w + top * dt) + velocity_error, np.full(n, top)))
    i, j = np.triu_indices(n, 1)
    d = _norms(q[i] - q[j])
    keep = (d > low) & (d <= np.maximum(reach[i], reach[j]))
    return i[keep], j[keep]


@LISTS
@given(
    st.integers(0, 2**32 - 1),
    st.integers(2, 60),
    st.floats(0.5, 3.0),
    st.floats(0.0, 1.0),
    st.sampled_from([300.0, math.inf]),
    st.floats(0.01, 1.0),
)
def test_far_pairs_equal_a_fresh_brute_force_search(seed, n, a_max, velocity_error, sensor_range, wobble):
    # random agents moving and accelerating over several steps (the list kept or rebuilt): the far pairs
    # are exactly those of a brute-force search, each from the agent whose velocity deviates more from
    # the mean; they are among those the search before the list found, and the ones that search found
    # beyond them cannot bind (the filter's own test drops them)
    rng = np.random.default_rng(seed)
    jerk, dt, protected, low = 2.0 * a_max, 0.25, 5.0, 20.0
    plan = JerkPlan(a_max, jerk, dt, brake=a_max * (1 - 1e-3), share=0.5, disk=1 - 1e-9)
    q = rng.uniform(0.0, 400.0, (n, 2))
    v = rng.normal(0.0, 6.0, (n, 2))
    far = None
    for _ in range(8):
        acc = rng.normal(0.0, a_max / 2, (n, 2))
        acc *= np.minimum(1.0, a_max / np.maximum(_norms(acc), 1e-300))[:, None]
        top = float(_norms(acc).max()) + jerk * dt
        radius = min(sensor_range, 250.0 + rng.uniform(0.0, 50.0))
        common = {
            "protected": protected,
            "low": low,
            "radius": radius,
            "dt": dt,
            "velocity_error": velocity_error,
        }
        far, f, j = fp.jerk_far_pairs(
            far, q, v, acc, plan=plan, sensor_range=sensor_range, max_jerk=jerk, **common
        )
        found = _unordered(f, j)
        assert found == _unordered(
            *_brute_far_pairs(q, v, acc, plan, sensor_range=sensor_range, max_jerk=jerk, **common)
        )
        assert len(found) == len(f) and np.all(np.lexsort((j, f)) == np.arange(len(f)))
        w = _norms(v - v.mean(axis=0))
        assert np.all((w[f] > w[j]) | ((w[f] == w[j]) & (f < j)))
        old = _unordered(*_old_far_pairs(q, v, plan, top=top, **common))
        assert found <= old
        dropped = np.array(sorted(old - found), dtype=np.intp).reshape(-1, 2)
        a, b = dropped[:, 0], dropped[:, 1]
        dq, dv = q[a] - q[b], v[a] - v[b]
        dist = _norms(dq)
        c = -np.einsum("md,md->m", dq / dist[:, None], dv) + velocity_error
        an = _norms(acc)
        pair_top = np.minimum(np.maximum(an[a], an[b]) + jerk * dt, a_max)
        assert np.all(dist - protected >= plan.clear(c + 2.0 * dt * pair_top, pair_top))
        q = q + dt * v + rng.normal(0.0, 2.0 * wobble, q.shape) * rng.exponential(1.0, (n, 1)) ** 2
        v = v + rng.normal(0.0, wobble, v.shape) * rng.exponential(1.0, (n, 1)) ** 2


def _old_jerk_far_pairs(self, o, params, plan, radius, top, deviations=None):
    """The filter's far pairs from the search before the list (the reference, a superset), each from the
    agent whose velocity deviates more from the mean and sorted, as
    :func:`flocking._farpairs.jerk_far_pairs` gives them (the order of the rows changes the last bit of a
    QP's solution)."""
    i, j = _old_far_pairs(
        o.positions,
        o.velocities,
        plan,
        protected=self._ds,
        low=params.selection_radius,
        radius=radius,
        top=top,
        dt=params.dt,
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


def _far_options(a_max, velocity_error, sensor_range, radius):
    jerk, dt = 2.0 * a_max, 0.25
    plan = JerkPlan(a_max, jerk, dt, brake=a_max * (1 - 1e-3), share=0.5, disk=1 - 1e-9)
    return {
        "plan": plan,
        "protected": 5.0,
        "low": 20.0,
        "radius": radius,
        "sensor_range": sensor_range,
        "dt": dt,
        "max_jerk": jerk,
        "velocity_error": velocity_error,
    }


@LISTS
@given(
    st.integers(0, 2**32 - 1),
    st.integers(2, 60),
    st.floats(0.5, 3.0),
    st.floats(0.0, 1.0),
    st.sampled_from([300.0, math.inf]),
    st.floats(0.0, 0.3),
)
def test_followed_list_equals_a_fresh_brute_force_search(
    seed, n, a_max, velocity_error, sensor_range, wobble
):
    # agents flying on with small random changes of velocity and acceleration, a few now and then
    # kicked beyond the skins, their rows permuted (simulate's spatial order), some leaving (arrivals)
    # and now and then a new one joining: the far pairs of the list that follows the ids are exactly
    # those of a brute-force search on the current rows, and exactly those of a list without ids
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.0, 400.0, (n, 2))
    v = rng.normal(0.0, 3.0, (n, 2))
    acc = rng.normal(0.0, a_max / 4, (n, 2))
    ids = np.arange(n, dtype=np.int64)
    options = _far_options(a_max, velocity_error, sensor_range, min(sensor_range, 280.0))
    far = plain = None
    for _ in range(10):
        acc = acc + rng.normal(0.0, wobble, acc.shape)
        acc *= np.minimum(1.0, a_max / np.maximum(_norms(acc), 1e-300))[:, None]
        far, f, j = fp.jerk_far_pairs(far, q, v, acc, ids=ids, **options)
        plain, pf, pj = fp.jerk_far_pairs(plain, q, v, acc, **options)
        np.testing.assert_array_equal(f, pf)
        np.testing.assert_array_equal(j, pj)
        assert _unordered(f, j) == _unordered(*_brute_far_pairs(q, v, acc, **options))
        dt = options["dt"]
        v = v + dt * acc
        q = q + dt * v
        if rng.uniform() < 0.3:  # a few agents kicked beyond the skins (searched apart from the list)
            kicked = rng.choice(len(q), min(len(q), int(rng.integers(1, 20))), replace=False)
            v[kicked] += rng.normal(0.0, 4.0, (len(kicked), 2))
            q[kicked] += rng.normal(0.0, 10.0, (len(kicked), 2))
            acc[kicked] = rng.normal(0.0, a_max / 2, (len(kicked), 2))
        change = rng.uniform()
        if change < 0.3:  # re-sorted rows
            rows = rng.permutation(len(q))
        elif change < 0.5 and len(q) > 2:  # some agents arrived
            rows = np.sort(rng.choice(len(q), len(q) - int(rng.integers(1, 3)), replace=False))
        else:
            rows = np.arange(len(q))
        q, v, acc, ids = q[rows], v[rows], acc[rows], ids[rows]
        if rng.uniform() < 0.1:  # a new agent joins
            q = np.vstack([q, rng.uniform(0.0, 400.0, (1, 2))])
            v, acc = np.vstack([v, np.zeros((1, 2))]), np.vstack([acc, np.zeros((1, 2))])
            ids = np.append(ids, ids.max() + 1)


def test_list_follows_its_agents_to_new_rows():
    # a re-sort and an arrival move the rows: the list follows them (no rebuild), with the pairs of the
    # agent that left dropped; an agent it has not seen rebuilds it
    rng = np.random.default_rng(5)
    n = 40
    q = rng.uniform(0.0, 400.0, (n, 2))
    v = rng.normal(0.0, 6.0, (n, 2))
    acc = np.zeros((n, 2))
    ids = np.arange(100, 100 + n, dtype=np.int64)
    options = _far_options(2.0, 0.0, 300.0, 280.0)
    far, f, j = fp.jerk_far_pairs(None, q, v, acc, ids=ids, **options)
    rows = rng.permutation(np.setdiff1d(np.arange(n), far.i[:1]))  # a listed agent leaves
    gone = int(ids[far.i[0]])
    kept, f2, j2 = fp.jerk_far_pairs(far, q[rows], v[rows], acc[rows], ids=ids[rows], **options)
    assert kept.builds == 1 and kept.follows == 1 and len(kept.i) < len(far.i)
    assert gone not in ids[rows][np.concatenate([kept.i, kept.j])]
    moved = {(int(ids[rows][a]), int(ids[rows][b])) for a, b in zip(f2, j2, strict=True)}
    before = {(int(ids[a]), int(ids[b])) for a, b in zip(f, j, strict=True) if gone not in (ids[a], ids[b])}
    assert before and {tuple(sorted(p)) for p in moved} == {tuple(sorted(p)) for p in before}
    new_ids = ids[rows].copy()
    new_ids[0] = 7  # not there at the build
    assert fp.follow(kept, new_ids) is None
    assert fp.jerk_far_pairs(kept, q[rows], v[rows], acc[rows], ids=new_ids, **options)[0].builds == 2


def test_simulate_results_unchanged_by_following(monkeypatch):
    # a jittery flock re-sorted at every step (simulate's spatial order, forced at this size) with agents
    # arriving: the filter whose observations carry ids (its list follows the rows) and one whose
    # observations carry none (its list is rebuilt at each change of rows) fly the same trajectory, bit
    # for bit, and the first rebuilds less
    monkeypatch.setattr(sim_module, "_RESORT_MIN", 0)
    rng = np.random.default_rng(4)
    side, d = 10, 30.0
    x, y = np.meshgrid(np.arange(side) * d, np.arange(side) * d)
    q = np.column_stack([x.ravel(), y.ravel()]) + rng.uniform(-3.0, 3.0, (side * side, 2))
    v = np.array([10.0, 0.0]) + rng.normal(0.0, 1.0, q.shape)
    goals = q + np.array([120.0, 0.0]) + rng.uniform(0.0, 300.0, (side * side, 1)) * [1.0, 0.0]
    params = Params(d=30.0, max_accel=2.0, max_jerk=4.0, dt=0.25, sensor_range=400.0, arrival_radius=10.0)
    state = State(q, v, goals)

    def blind(state, pairs, params, /, *, rng):
        return dataclass_replace(sense(state, pairs, params, rng=rng), ids=None)

    runs = {}
    for name, stage in (("ids", sense), ("blind", blind)):
        filt = SafetyFilter(5.0)
        pipe = Pipeline(safety=filt, sense=stage)
        runs[name] = (simulate(state, params, steps=40, pipeline=pipe, resort_every=1), filt)
    (a, with_ids), (b, without) = runs["ids"], runs["blind"]
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.arrival_times, b.arrival_times)
    assert np.isfinite(a.arrival_times).any()  # agents arrived
    assert with_ids._far.follows > 0 and with_ids._far.builds < without._far.builds


def test_list_follows_agents_along_their_velocities_over_its_horizon():
    # two agents flying head-on at 5 m/s each towards each other, far apart among agents at rest: the
    # list extrapolates them along their velocities at the build, so it is kept for the whole horizon
    # although they fly 25 m each, and it gives the pair (exactly as a brute-force search) once it
    # can bind
    options = _far_options(2.0, 0.0, math.inf, 1e4)
    rest = np.column_stack([np.full(10, 5000.0), 400.0 * np.arange(10)])
    t = options["max_jerk"] * options["dt"]  # the pair's T: at rest, no acceleration
    c = (10.0 + 2.0 * options["dt"] * t) * (1.0 + 1e-9) + 1e-9
    binds = options["protected"] + float(options["plan"].clear(np.array([c]), np.array([t]))[0])
    q = np.vstack([[0.0, 0.0], [binds + 40.0, 0.0], rest])  # they close 50 m in the 5 s
    v = np.zeros_like(q)
    v[0, 0], v[1, 0] = 5.0, -5.0
    acc = np.zeros_like(q)
    far, f, j = fp.jerk_far_pairs(None, q, v, acc, horizon=5.0, **options)
    found = []
    for _ in range(20):  # 5 s
        q = q + options["dt"] * v
        far, f, j = fp.jerk_far_pairs(far, q, v, acc, horizon=5.0, **options)
        assert _unordered(f, j) == _unordered(*_brute_far_pairs(q, v, acc, **options))
        found.append(len(f))
    assert far.builds == 1 and found[0] == 0 and found[-1] == 1
    assert len(fp._valid(far, q, v, far.key, _norms(acc), hot=fp._HOT)[1]) == 0  # nobody beyond a skin
    still = fp.jerk_far_pairs(None, q, v, acc, horizon=0.0, **options)[0]
    for _ in range(20):  # without a horizon the two drift beyond the position skin
        q = q + options["dt"] * v
    assert fp._valid(still, q, v, still.key, _norms(acc), hot=fp._HOT)[1].tolist() == [0, 1]


def test_agents_beyond_the_skins_are_searched_apart_until_too_many():
    # a settled grid flying east: one agent swerves beyond the velocity skin towards a neighbour far
    # away; the list is kept and the pair found (by brute force, exactly as a fresh search), until more
    # agents than fp._HOT are beyond a skin, which rebuilds it
    options = _far_options(2.0, 0.0, math.inf, 1e4)
    x, y = np.meshgrid(np.arange(8) * 150.0, np.arange(8) * 150.0)
    q = np.column_stack([x.ravel(), y.ravel()])
    v = np.tile([30.0, 0.0], (len(q), 1))
    acc = np.zeros_like(q)
    far, f, _ = fp.jerk_far_pairs(None, q, v, acc, **options)
    assert len(f) == 0
    v[0] = [30.0, 40.0]  # towards row 8 (150 m north) and beyond it
    far, f, j = fp.jerk_far_pairs(far, q, v, acc, **options)
    assert far.builds == 1 and len(f) > 0
    assert _unordered(f, j) == _unordered(*_brute_far_pairs(q, v, acc, **options))
    v[1 : fp._HOT + 1] += [0.0, 15.0]
    assert fp.jerk_far_pairs(far, q, v, acc, **options)[0].builds == 2


@LISTS
@given(st.integers(0, 2**32 - 1), st.integers(2, 80), st.integers(1, 30), st.floats(0.0, 5.0))
def test_hot_pairs_equal_a_brute_force_search(seed, n, kicked, flown):
    # agents flown on for a while along their velocities, their rows permuted and some gone, a few
    # kicked: the pairs of the agents beyond a skin found in the build's trees are exactly all their
    # pairs farther than `low` and within `radius`, each once
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.0, 600.0, (n, 2))
    v = rng.normal(0.0, 4.0, (n, 2))
    acc = np.zeros((n, 2))
    ids = np.arange(n, dtype=np.int64)
    options = _far_options(2.0, 0.0, math.inf, 250.0)
    far = fp.jerk_far_pairs(None, q, v, acc, ids=ids, **options)[0]
    q = q + flown * v + rng.normal(0.0, 0.5, q.shape)
    rows = rng.permutation(n)[: max(2, n - int(rng.integers(0, 4)))]
    q, v, acc, ids = q[rows], v[rows], acc[rows], ids[rows]
    kick = rng.choice(len(q), min(kicked, len(q)), replace=False)
    q[kick] += rng.normal(0.0, 100.0, (len(kick), 2))
    v[kick] += rng.normal(0.0, 10.0, (len(kick), 2))
    far = fp.follow(far, ids)
    valid = fp._valid(far, q, v, far.key, _norms(acc), hot=len(q))
    assert valid is not None
    drift, hot, fit, shift = valid
    assert len(hot) and len(far.trees)
    low, radius = options["low"], options["radius"]
    i, j, d = fp._hot_pairs(far, hot, q, low=low, radius=radius, drift=drift, fit=fit, shift=shift)
    a, b = np.triu_indices(len(q), 1)
    dist = _norms(q[a] - q[b])
    mine = np.isin(a, hot) | np.isin(b, hot)
    expected = (dist > low) & (dist <= radius) & mine
    assert len(i) == expected.sum()
    assert _unordered(i, j) == _unordered(a[expected], b[expected])
    np.testing.assert_allclose(d, _norms(q[i] - q[j]), rtol=1e-12)


@LISTS
@given(
    st.integers(0, 2**32 - 1),
    st.integers(2, 60),
    st.floats(0.5, 3.0),
    st.sampled_from([0.0, 0.7]),
    st.booleans(),
    st.floats(0.01, 1.0),
)
def test_shortcut_gives_the_same_far_pairs(seed, n, a_max, velocity_error, stop, wobble):
    # random agents over several steps, each run with its own list: the far pairs with the line test
    # before the table are those without it, in the same order, for both plans
    rng = np.random.default_rng(seed)
    jerk, dt, protected, low = 2.0 * a_max, 0.25, 5.0, 20.0
    if stop:
        plan = StopPlan(a_max, jerk, dt, 30.0)
    else:
        plan = JerkPlan(a_max, jerk, dt, brake=a_max * (1 - 1e-3), share=0.5, disk=1 - 1e-9)
    q = rng.uniform(0.0, 600.0, (n, 2))
    v = rng.normal(0.0, 6.0, (n, 2))
    lists = {True: None, False: None}
    for _ in range(8):
        acc = rng.normal(0.0, a_max / 2, (n, 2))
        acc *= np.minimum(1.0, a_max / np.maximum(_norms(acc), 1e-300))[:, None]
        common = {"protected": protected, "low": low, "radius": 500.0, "dt": dt, "max_jerk": jerk}
        found = {}
        for shortcut in (True, False):
            lists[shortcut], f, j = fp.jerk_far_pairs(
                lists[shortcut], q, v, acc, plan=plan, sensor_range=500.0, velocity_error=velocity_error,
                shortcut=shortcut, **common,
            )  # fmt: skip
            found[shortcut] = (f, j)
        np.testing.assert_array_equal(found[True][0], found[False][0])
        np.testing.assert_array_equal(found[True][1], found[False][1])
        q = q + dt * v + rng.normal(0.0, 2.0 * wobble, q.shape) * rng.exponential(1.0, (n, 1)) ** 2
        v = v + rng.normal(0.0, wobble, v.shape) * rng.exponential(1.0, (n, 1)) ** 2


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.sampled_from([0.0, 0.7]), st.floats(1.0, 80.0))
def test_surely_clear_pairs_fail_the_table_test(seed, stop, velocity_error, speed):
    # random pairs at random distances and relative speeds: every pair the line test drops is dropped by
    # the table test it stands for, by a margin
    rng = np.random.default_rng(seed)
    a_max, jerk, dt, protected = 2.94, 2.0, 0.25, 50.0
    if stop:
        plan = StopPlan(a_max, jerk, dt, 36.0)
    else:
        plan = JerkPlan(a_max, jerk, dt, brake=a_max * (1 - 1e-3), share=0.5, disk=1 - 1e-9)
    n, m = 40, 500
    v = rng.normal(0.0, speed, (n, 2))
    an = a_max * rng.uniform(0.0, 1.0, n)
    i, j = rng.integers(0, n, m), rng.integers(0, n, m)
    d = rng.uniform(0.0, 3000.0, m)
    clear = fp._surely_clear(plan, i, j, d, v, an, protected, jerk, dt, velocity_error)
    top = np.minimum(np.maximum(an[i], an[j]) + jerk * dt, a_max)
    c = (_norms(v[i] - v[j]) + 2.0 * dt * top + velocity_error) * (1.0 + 1e-9) + 1e-9
    assert np.all(d[clear] - protected >= plan.clear(c[clear], top[clear]) * (1.0 + 1e-9))
