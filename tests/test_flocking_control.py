"""Tests of flocking.control: the control terms (Migration, ZoneRepulsion) against the formulas written out
by hand, as they were implemented before the terms were built on flocking.model (issue 12)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flocking
from flocking import (
    InvalidParameterError,
    Migration,
    Observations,
    Obstacles,
    Params,
    ZoneRepulsion,
    control,
    obstacles,
    routes,
)


def observations(q: np.ndarray, p: np.ndarray, targets: np.ndarray) -> Observations:
    none = np.zeros(0, dtype=np.intp)
    empty = np.zeros((0, q.shape[1]))
    return Observations(q, p, targets, none, none, empty, empty, True)


def migration_by_hand(q: np.ndarray, p: np.ndarray, goals: np.ndarray, c1: float, c2: float) -> np.ndarray:
    """``-c1 z / sqrt(1 + ||z||^2) - c2 p`` with ``z = q - q_goal``."""
    z = q - goals
    scale = c1 / np.sqrt(1.0 + np.einsum("ij,ij->i", z, z))
    return -scale[:, None] * z - c2 * p


def _foot(q: np.ndarray, ring: np.ndarray) -> tuple[np.ndarray, float]:
    """Nearest point of the closed polygon `ring` to `q`, and the distance, over every edge."""
    a, b = ring, np.roll(ring, -1, axis=0)
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", q - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    feet = a + t[:, None] * d
    dist = np.sqrt(np.einsum("ij,ij->i", q - feet, q - feet))
    k = int(np.argmin(dist))
    return feet[k], float(dist[k])


def zone_repulsion_by_hand(term: ZoneRepulsion, q: np.ndarray, p: np.ndarray, prm: Params) -> np.ndarray:
    """Olfati-Saber's beta-agent term as documented, by brute force over agents, zones and edges, with the
    sigma-norm, the bump and sigma_1 written out."""
    obs = term.obstacles
    inside = obs.contains(q)
    u = np.zeros_like(q)
    sig = lambda x: x * x / (np.sqrt(1.0 + prm.eps * x * x) + 1.0)  # noqa: E731
    d_beta = sig(term.range)
    for i in range(len(q)):
        for zone in range(obs.n_zones):
            (ring,) = [r for r, z in zip(obs.rings, obs.ring_zone, strict=True) if z == zone]
            foot, dist = _foot(q[i, :2], ring)
            if not (inside[i, zone] or dist < term.range):
                continue
            out = (foot - q[i, :2]) / dist if inside[i, zone] else (q[i, :2] - foot) / dist
            z = 0.0 if inside[i, zone] else sig(dist)
            t = min(max(z / d_beta, term.h), 1.0)
            bump = 0.5 * (1.0 + np.cos(np.pi * (t - term.h) / (1.0 - term.h)))
            s = z - d_beta
            push = term.c1 * bump * (1.0 - s / np.sqrt(1.0 + s * s))
            push -= term.c2 * bump * min(float(p[i, :2] @ out), 0.0)
            u[i, :2] += push * out
    return u


def test_terms_have_one_home_and_keep_their_old_names() -> None:
    assert flocking.Migration is routes.Migration is control.Migration
    assert flocking.ZoneRepulsion is obstacles.ZoneRepulsion is control.ZoneRepulsion


@settings(max_examples=40)
@given(
    st.integers(1, 30),
    st.sampled_from([1, 2, 3]),
    st.floats(0.0, 20.0),
    st.floats(0.01, 20.0),
    st.integers(0, 2**32 - 1),
)
def test_migration_matches_the_formula_to_1e_12(n: int, dim: int, c1: float, c2: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.normal(0.0, 10.0 ** rng.uniform(-2, 4), (n, dim))
    p, goals = rng.normal(0.0, 5.0, (n, dim)), rng.normal(0.0, 100.0, (n, dim))
    u = Migration(c1=c1, c2=c2)(observations(q, p, goals), Params(c1=0.0))
    np.testing.assert_allclose(u, migration_by_hand(q, p, goals, c1, c2), rtol=1e-12, atol=1e-12)


#: Disjoint zones: a square, a triangle and a concave "L".
ZONES = [
    [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)],
    [(30.0, 0.0), (50.0, 5.0), (35.0, 25.0)],
    [(0.0, 30.0), (20.0, 30.0), (20.0, 36.0), (6.0, 36.0), (6.0, 55.0), (0.0, 55.0)],
]


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 60),
    st.sampled_from([2, 3]),
    st.floats(0.5, 12.0),
    st.floats(0.0, 40.0),
    st.floats(0.0, 5.0),
    st.floats(0.0, 0.95),
    st.floats(0.01, 1.0),
    st.integers(0, 2**32 - 1),
)
def test_zone_repulsion_matches_the_formula_to_1e_12(
    n: int, dim: int, reach: float, c1: float, c2: float, h: float, eps: float, seed: int
) -> None:
    """Agents around, near and deep inside the zones (deeper than `range` too)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-15.0, 60.0, (n, dim))
    p = rng.normal(0.0, 5.0, (n, dim))
    prm = Params(eps=eps)
    term = ZoneRepulsion(ZONES, range=reach, c1=c1, c2=c2, h=h)
    u = term(observations(q, p, q), prm)
    expected = zone_repulsion_by_hand(term, q, p, prm)
    np.testing.assert_allclose(u, expected, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(expected).max()))


def test_zone_repulsion_takes_prepared_obstacles_and_checks_its_gains() -> None:
    prepared = Obstacles(ZONES)
    assert ZoneRepulsion(prepared, range=5.0).obstacles is prepared
    for kwargs, name in (({"h": 1.0}, "`h`"), ({"h": -0.1}, "`h`"), ({"c1": np.nan}, "`c1`")):
        with pytest.raises(InvalidParameterError, match=name):
            ZoneRepulsion(ZONES, range=5.0, **kwargs)
