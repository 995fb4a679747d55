"""Tests of flocking.tiebreak: the right-hand rule against a per-agent loop oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flocking import InvalidParameterError, Params, RightHandRule
from flocking.sim import Observations
from flocking.tiebreak import _sum_rows

PARAMS = Params(d=100.0, r=120.0, max_accel=3.0)


def observations(q, v, targets, *, mutual=True):
    """Every pair within r, observed as the simulator does (one row per unordered pair if mutual)."""
    n = len(q)
    pairs = [(a, b) for a in range(n) for b in range(n) if a != b and (not mutual or a < b)]
    pairs = [(a, b) for a, b in pairs if math.dist(q[a], q[b]) < PARAMS.r]
    i = np.array([a for a, _ in pairs], dtype=np.intp)
    j = np.array([b for _, b in pairs], dtype=np.intp)
    dq, dp = (q[j] - q[i]).reshape(-1, 2), (v[j] - v[i]).reshape(-1, 2)
    return Observations(q, v, targets, i, j, dq, dp, mutual)


def oracle(q, v, targets, rule):
    """The module docstring's formula, one agent at a time with plain floats."""
    out = np.zeros_like(q)
    for a in range(len(q)):
        gx, gy = targets[a] - q[a]
        norm = math.hypot(gx, gy)
        if norm == 0.0:
            continue
        gx, gy = gx / norm, gy / norm
        stalled = min(max(1.0 - (v[a, 0] * gx + v[a, 1] * gy) / (rule.stall * rule.cruise_speed), 0.0), 1.0)
        px = py = 0.0
        for b in range(len(q)):
            dist = math.dist(q[a], q[b])
            if b == a or dist >= PARAMS.r or dist == 0.0:
                continue
            s = max(dist - PARAMS.d, 0.0) / (PARAMS.r - PARAMS.d)
            weight = 0.5 * (1.0 + math.cos(math.pi * s)) if s < 1.0 else 0.0
            px += weight * (q[a, 0] - q[b, 0]) / dist
            py += weight * (q[a, 1] - q[b, 1]) / dist
        opposing = min(max(-(px * gx + py * gy), 0.0), 1.0)
        size = rule.strength * PARAMS.max_accel * stalled * opposing
        out[a] = size * gy, -size * gx
    return out


coords = st.floats(-150.0, 150.0, allow_nan=False)
speeds = st.floats(-40.0, 40.0, allow_nan=False)


@st.composite
def scenes(draw):
    n = draw(st.integers(1, 6))
    q = np.array([[draw(coords), draw(coords)] for _ in range(n)])
    v = np.array([[draw(speeds), draw(speeds)] for _ in range(n)])
    t = np.array([[draw(coords) * 10, draw(coords) * 10] for _ in range(n)])
    return q, v, t


@settings(max_examples=60, deadline=None)
@given(scenes(), st.booleans())
def test_matches_the_oracle(scene, mutual):
    q, v, t = scene
    rule = RightHandRule(cruise_speed=30.0)
    got = rule(observations(q, v, t, mutual=mutual), PARAMS)
    assert np.allclose(got, oracle(q, v, t, rule), rtol=1e-9, atol=1e-9)
    assert np.all(np.hypot(*got.T) <= rule.strength * PARAMS.max_accel * (1 + 1e-12))


@settings(max_examples=30, deadline=None)
@given(scenes(), st.randoms(use_true_random=False))
def test_permutations(scene, random):
    q, v, t = scene
    perm = np.array(random.sample(range(len(q)), len(q)))
    rule = RightHandRule(cruise_speed=30.0)
    base = rule(observations(q, v, t), PARAMS)
    permuted = rule(observations(q[perm], v[perm], t[perm]), PARAMS)
    assert np.allclose(permuted, base[perm], atol=1e-12)


def test_head_on_pair_turns_right():
    q = np.array([[0.0, 0.0], [90.0, 0.0]])
    t = np.array([[1e3, 0.0], [-1e3, 0.0]])
    got = RightHandRule(cruise_speed=30.0)(observations(q, np.zeros((2, 2)), t), PARAMS)
    assert got.tolist() == [[0.0, -1.5], [0.0, 1.5]]  # within d: fully blocked, both to their right


def test_agents_making_progress_or_alone_get_nothing():
    """A flock flying at cruise to its goal, and an agent at rest with no one ahead, are left alone."""
    q = np.array([[0.0, 0.0], [90.0, 0.0], [0.0, 90.0]])
    t = np.array([[1e4, 0.0], [1e4, 0.0], [1e4, 90.0]])
    v = np.tile([30.0, 0.0], (3, 1))
    rule = RightHandRule(cruise_speed=30.0)
    assert np.all(rule(observations(q, v, t), PARAMS) == 0.0)
    lone = np.array([[0.0, 0.0], [-90.0, 0.0]])  # the neighbour is behind
    goals = np.array([[1e3, 0.0], [1e3, 1.0]])
    assert np.all(rule(observations(lone, np.zeros((2, 2)), goals), PARAMS)[0] == 0.0)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"cruise_speed": 0.0}, "`cruise_speed` must be in"),
        ({"cruise_speed": math.inf}, "`cruise_speed` must be finite"),
        ({"cruise_speed": 30.0, "strength": 1.5}, r"`strength` must be in \(0, 1\], but found 1.5"),
        ({"cruise_speed": 30.0, "stall": float("nan")}, "`stall`"),
        ({"cruise_speed": 30.0, "strength": True}, "`strength` must be a real number"),
    ],
)
def test_bad_options_raise_typed_errors(options, match):
    with pytest.raises(InvalidParameterError, match=match):
        RightHandRule(**options)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.integers(0, 200), st.booleans())
def test_sums_equal_add_at_bit_for_bit(seed, n, m, mutual):
    # the per-agent sums of the blocking directions equal np.add.at's, in the same order, to the bit
    rng = np.random.default_rng(seed)
    i, j = rng.integers(0, n, m), rng.integers(0, n, m)
    away = rng.normal(0.0, 1.0, (m, 2)) * rng.exponential(1.0, (m, 1)) ** 4
    expected = np.zeros((n, 2))
    np.add.at(expected, i, -away)
    if mutual:
        np.add.at(expected, j, away)
    got = _sum_rows(i, j if mutual else None, away, (n, 2))
    np.testing.assert_array_equal(got, expected)


def test_blocked_is_computed_once_a_step_and_never_pickled():
    # RouteFollowing(yield_to=rule) and the rule itself both ask for the degrees in a step: the second
    # call returns the first's array; other observations or params are computed afresh
    import pickle

    q = np.array([[0.0, 0.0], [100.0, 0.0]])
    targets = np.array([[1000.0, 0.0], [-900.0, 0.0]])
    i, j = np.array([0]), np.array([1])
    obs = Observations(q, np.zeros((2, 2)), targets, i, j, q[j] - q[i], np.zeros((1, 2)), True)
    params = Params(d=100.0, r=120.0, max_accel=3.0)
    rule = RightHandRule(cruise_speed=30.0)
    w = rule.blocked(obs, params)
    assert rule.blocked(obs, params) is w
    assert np.array_equal(w, RightHandRule(cruise_speed=30.0).blocked(obs, params))
    assert w.tolist() == [1.0, 1.0]
    moved = Observations(q, np.zeros((2, 2)), -targets, i, j, q[j] - q[i], np.zeros((1, 2)), True)
    assert rule.blocked(moved, params).tolist() == [0.0, 0.0]  # goals behind: not blocked
    w = rule.blocked(obs, params)
    other = Params(d=100.0, r=120.0, max_accel=3.0)
    w2 = rule.blocked(obs, other)
    assert w2 is not w and np.array_equal(w2, w)
    assert pickle.loads(pickle.dumps(rule))._last is None
