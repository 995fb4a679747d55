"""Properties of the functions of :mod:`flocking.model`, against the formulas of the report and paper."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad

import flocking
from flocking import Params

reals = st.floats(-50.0, 50.0, allow_nan=False)
vectors = st.lists(reals, min_size=2, max_size=3)
epsilons = st.floats(0.01, 1.0)


@given(vectors, epsilons)
def test_sigma_norm_follows_the_paper(z: list[float], eps: float) -> None:
    expected = (math.sqrt(1.0 + eps * sum(x * x for x in z)) - 1.0) / eps
    assert flocking.sigma_norm(z, eps=eps) == pytest.approx(expected, rel=1e-12, abs=1e-12)


@given(vectors, epsilons)
def test_sigma_grad_is_the_gradient_and_equals_the_reports_form(z: list[float], eps: float) -> None:
    z_ = np.array(z)
    grad = flocking.sigma_grad(z_, eps=eps)
    # the report's form z / (1 + eps ||z||_sigma)
    np.testing.assert_allclose(
        grad, z_ / (1.0 + eps * flocking.sigma_norm(z_, eps=eps)), rtol=1e-12, atol=1e-14
    )
    # central differences
    h = 1e-6
    numeric = [
        (flocking.sigma_norm(z_ + h * e, eps=eps) - flocking.sigma_norm(z_ - h * e, eps=eps)) / (2 * h)
        for e in np.eye(len(z))
    ]
    np.testing.assert_allclose(grad, numeric, rtol=1e-6, atol=1e-6)


def test_sigma_norm_is_vectorised_over_leading_axes() -> None:
    z = np.arange(24.0).reshape(2, 4, 3)
    assert flocking.sigma_norm(z).shape == (2, 4)
    assert flocking.sigma_grad(z).shape == (2, 4, 3)


@given(st.floats(-1.0, 2.0), st.floats(0.0, 0.95))
def test_bump_is_in_unit_interval_and_follows_the_definition(z: float, h: float) -> None:
    value = float(flocking.bump(z, h=h))
    assert 0.0 <= value <= 1.0
    if 0.0 <= z < h:
        assert value == 1.0
    elif h <= z < 1.0:
        assert value == pytest.approx(0.5 * (1.0 + math.cos(math.pi * (z - h) / (1.0 - h))))
    else:
        assert value == 0.0


@given(st.floats(0.1, 10.0), st.floats(0.1, 10.0))
def test_phi_vanishes_at_zero_and_has_limits_minus_b_and_a(x: float, y: float) -> None:
    a, b = min(x, y), max(x, y)
    assert abs(float(flocking.phi(0.0, a=a, b=b))) < 1e-12
    assert float(flocking.phi(1e9, a=a, b=b)) == pytest.approx(a, rel=1e-6)
    assert float(flocking.phi(-1e9, a=a, b=b)) == pytest.approx(-b, rel=1e-6)


@given(st.floats(0.0, 30.0))
def test_phi_alpha_is_repulsive_below_lattice_and_cut_off_at_range(z: float) -> None:
    p = Params()
    value = float(flocking.phi_alpha(z, params=p))
    if z < p.d_alpha:
        assert value < 0.0
    elif z >= p.r_alpha:
        assert value == 0.0
    else:
        assert value >= 0.0


@given(st.floats(0.0, 25.0), st.sampled_from([Params(), Params(a=2.0, b=7.0, h=0.5, d=3.0, r=5.0)]))
def test_psi_alpha_matches_quad_integral_of_phi_alpha(z: float, p: Params) -> None:
    lo, hi = sorted((p.d_alpha, z))
    kinks = [k for k in (p.h * p.r_alpha, p.r_alpha) if lo < k < hi]
    expected, _ = quad(
        lambda s: float(flocking.phi_alpha(s, params=p)),
        lo,
        hi,
        points=kinks or None,
        epsabs=1e-13,
        limit=200,
    )
    expected = expected if z >= p.d_alpha else -expected
    assert float(flocking.psi_alpha(z, params=p)) == pytest.approx(expected, rel=1e-10, abs=1e-10)


def test_psi_alpha_has_its_minimum_at_lattice_distance_and_is_constant_beyond_range() -> None:
    p = Params()
    z = np.linspace(0.0, 2 * p.r_alpha, 2001)
    psi = flocking.psi_alpha(z, params=p)
    assert psi.shape == z.shape
    assert psi.min() >= 0.0
    assert abs(z[np.argmin(psi)] - p.d_alpha) < z[1]
    beyond = psi[z >= p.r_alpha]
    np.testing.assert_allclose(beyond, beyond[0], rtol=1e-12)


def amplitude(distance: np.ndarray, p: Params) -> np.ndarray:
    """Signed norm of the motion-planning term for one neighbour with c_d = 1 (report Fig. 7)."""
    z = np.stack([distance, np.zeros_like(distance)], axis=-1)
    return flocking.phi_alpha(flocking.sigma_norm(z, eps=p.eps), params=p) * np.linalg.norm(
        flocking.sigma_grad(z, eps=p.eps), axis=-1
    )


@pytest.mark.parametrize("p", [Params(), Params(d=3.0), Params(d=20.0, r=25.0)])
def test_fig7_amplitude_zero_at_lattice_stronger_repulsion_zero_beyond_range(p: Params) -> None:
    assert p.r is not None
    assert abs(float(amplitude(np.array(p.d), p))) < 1e-12
    near = np.linspace(1e-3, p.d, 2000, endpoint=False)
    far = np.linspace(p.d, p.r, 2000)[1:-1]
    assert (amplitude(near, p) < 0.0).all() and (amplitude(far, p) > 0.0).all()
    assert -amplitude(near, p).min() > amplitude(far, p).max()
    assert (amplitude(np.linspace(p.r, 3 * p.r, 100), p) == 0.0).all()


@given(st.lists(reals, min_size=3, max_size=3), st.lists(reals, min_size=3, max_size=3))
def test_direction_coefficient_is_in_unit_interval_and_symmetric(u: list[float], v: list[float]) -> None:
    c = float(flocking.direction_coefficient(u, v))
    assert 0.0 <= c <= 1.0
    assert c == pytest.approx(float(flocking.direction_coefficient(v, u)))


def test_direction_coefficient_is_one_same_way_zero_opposite_half_when_undefined() -> None:
    c = flocking.direction_coefficient(
        [[1.0, 1.0], [1.0, 1.0], [0.0, 0.0]], [[2.0, 2.0], [-1.0, -1.0], [1.0, 0.0]]
    )
    np.testing.assert_allclose(c, [1.0, 0.0, 0.5])


def test_pair_kernel_bump_series_equals_the_cosine_and_is_exact_at_its_ends() -> None:
    from flocking import model

    x = np.linspace(0.0, 1.0, 100_001)
    w = x * x
    series = np.full_like(w, 1.0)
    for k, coefficient in enumerate(model._BUMP_SERIES, start=1):
        series += coefficient * w**k
    bump = ((1.0 - w) * series) ** 2
    np.testing.assert_allclose(bump, 0.5 * (1.0 + np.cos(np.pi * x)), rtol=0.0, atol=2e-15)
    assert bump[0] == 1.0 and bump[-1] == 0.0
    # and through the kernel: a pair at exactly r feels nothing, one below h r_alpha the full bump
    q = np.array([[0.0, 0.0], [8.4, 0.0]])
    i, j = np.array([0]), np.array([1])
    u = flocking.flocking_control(q, q, q, i, j, q[j] - q[i], np.ones((1, 2)), params=Params(c1=0.0))
    assert (u == 0.0).all()


@pytest.mark.parametrize("scale", [1e-131, 1e-100, 1e100, 1e150])
def test_direction_coefficient_of_tiny_and_huge_vectors_is_their_cosine(scale: float) -> None:
    """The squared norms' product under- or overflowed: c_d of parallel vectors came out 1/2, not 1."""
    u = np.array([[1.0, 1.0], [1.0, 0.0]]) * scale
    v = np.array([[3.0, 3.0], [0.0, -2.0]]) * scale
    np.testing.assert_allclose(flocking.direction_coefficient(u, v), [1.0, 0.5], rtol=1e-15)
