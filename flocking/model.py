"""The flocking model of the report D5.5 §3 (after Olfati-Saber 2006), as vectorised functions over arrays.

The building blocks (:func:`sigma_norm`, :func:`sigma_grad`, :func:`bump`, :func:`phi`, :func:`phi_alpha`,
:func:`psi_alpha`, :func:`direction_coefficient`) act elementwise on arrays of any shape; vectors are along
the last axis. :func:`flocking_control` assembles them into the control input ``u_i`` of every agent from
a list of observed neighbour pairs.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import gain, unit_interval
from .errors import InvalidParameterError, InvalidStateError
from .params import Direction, Params

__all__ = [
    "bump",
    "direction_coefficient",
    "flocking_control",
    "phi",
    "phi_alpha",
    "psi_alpha",
    "sigma_grad",
    "sigma_norm",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

_DEFAULT = Params()

#: Pairs per block of the pair kernel: its temporaries then stay in the cache.
_BLOCK = 32_768

#: The pair kernel's bump: ``rho_h = (1 + cos(pi x)) / 2 = cos(pi x / 2)^2`` on the falling part, with
#: ``cos(pi x / 2) = (1 - x^2) R(x^2)`` and ``R(w) = 1 + sum_n r_n w^n``, ``r_n = -sum_{k > n} (-1)^k
#: (pi / 2)^(2k) / (2k)!``. R is entire and its series, cut after ``w^8``, is exact to rounding on
#: ``[0, 1]`` (about 4e-16 from ``np.cos``), twice as fast as ``np.cos``, and exactly 1 at ``x = 0`` and
#: exactly 0 at ``x = 1``.
_BUMP_SERIES = tuple(
    -math.fsum((-1) ** k * (math.pi / 2) ** (2 * k) / math.factorial(2 * k) for k in range(n + 1, 40))
    for n in range(1, 9)
)


def sigma_norm(z: ArrayLike, /, *, eps: float = 0.1) -> FloatArray:
    """The sigma-norm ``||z||_sigma = (sqrt(1 + eps ||z||^2) - 1) / eps`` of vectors along the last axis.

    Unlike the Euclidean norm it is differentiable at ``z = 0``. The report (§3.1.1) prints
    ``(sqrt(1 + ||z||^2) - 1) / eps``, without ``eps`` under the root: a typo, since its own gradient
    formula and Olfati-Saber (2006, eq. 8) both need ``eps ||z||^2``; this follows the paper.

    Parameters
    ----------
    z : (..., dim) array_like
        Vectors.
    eps : float, keyword-only
        The parameter epsilon > 0.

    Returns
    -------
    (...) ndarray
        The sigma-norms, >= 0.

    Raises
    ------
    InvalidParameterError
        If `eps` is not a positive real number.

    Examples
    --------
    >>> float(sigma_norm([3.0, 4.0], eps=0.1))  # (sqrt(1 + 2.5) - 1) / 0.1
    8.708286933869708
    """
    eps = gain("eps", eps, positive=True, high=np.inf)
    z = np.asarray(z, dtype=np.float64)
    sq = np.einsum("...i,...i->...", z, z)
    # (sqrt(1 + e s) - 1) / e == s / (sqrt(1 + e s) + 1): no cancellation for small s.
    return sq / (np.sqrt(1.0 + eps * sq) + 1.0)


def sigma_grad(z: ArrayLike, /, *, eps: float = 0.1) -> FloatArray:
    """The gradient of the sigma-norm, ``sigma_eps(z) = z / sqrt(1 + eps ||z||^2)``.

    The report writes it ``z / (1 + eps ||z||_sigma)``; the two are equal because
    ``1 + eps ||z||_sigma = sqrt(1 + eps ||z||^2)``. Its norm grows from 0 at ``z = 0`` towards
    ``1 / sqrt(eps)``. With ``z = q_j - q_i`` it is the vector ``n_ij`` of the gradient term.

    Parameters
    ----------
    z : (..., dim) array_like
        Vectors.
    eps : float, keyword-only
        The parameter epsilon > 0.

    Returns
    -------
    (..., dim) ndarray
        The gradients.

    Raises
    ------
    InvalidParameterError
        If `eps` is not a positive real number.

    Examples
    --------
    >>> sigma_grad([3.0, 4.0], eps=0.1).round(6)
    array([1.603567, 2.13809 ])
    """
    eps = gain("eps", eps, positive=True, high=np.inf)
    z = np.asarray(z, dtype=np.float64)
    sq = np.einsum("...i,...i->...", z, z)
    return z / np.sqrt(1.0 + eps * sq)[..., None]


def bump(z: ArrayLike, /, *, h: float = 0.2) -> FloatArray:
    """The bump function ``rho_h``, which falls smoothly from 1 at ``h`` to 0 at 1.

    ``rho_h(z)`` is 1 on ``[0, h)``, ``(1 + cos(pi (z - h) / (1 - h))) / 2`` on ``[h, 1)`` and 0 elsewhere; it
    is continuously differentiable on ``[0, inf)``.

    Parameters
    ----------
    z : array_like
        Scalars.
    h : float, keyword-only
        Where the fall starts, ``0 <= h < 1``.

    Returns
    -------
    ndarray
        ``rho_h(z)``, same shape as `z`, in ``[0, 1]``.

    Raises
    ------
    InvalidParameterError
        If `h` is not a real number in ``[0, 1)``.

    Examples
    --------
    >>> bump([-0.5, 0.1, 0.6, 1.0], h=0.2).tolist()
    [0.0, 1.0, 0.5, 0.0]
    """
    h = unit_interval("h", h)
    z = np.asarray(z, dtype=np.float64)
    falling = 0.5 * (1.0 + np.cos(np.pi * (z - h) / (1.0 - h)))
    return np.where((z >= 0.0) & (z < h), 1.0, np.where((z >= h) & (z < 1.0), falling, 0.0))


def phi(z: ArrayLike, /, *, a: float = 5.0, b: float = 5.0) -> FloatArray:
    """The uneven sigmoid ``phi(z) = ((a + b) sigma_1(z + c) + (a - b)) / 2``.

    Here ``sigma_1(s) = s / sqrt(1 + s^2)``.
    With ``0 < a <= b`` and ``c = |a - b| / sqrt(4ab)`` it satisfies ``phi(0) = 0``; it tends to ``-b``
    (repulsion) as ``z -> -inf`` and to ``a`` (attraction) as ``z -> inf``.

    Parameters
    ----------
    z : array_like
        Scalars.
    a, b : float, keyword-only
        ``0 < a <= b``.

    Returns
    -------
    ndarray
        ``phi(z)``, same shape as `z`.

    Raises
    ------
    InvalidParameterError
        If `a` or `b` is not a positive real number, or ``a > b``.

    Examples
    --------
    >>> abs(float(phi(0.0, a=2.0, b=5.0))) < 1e-15
    True
    """
    a = gain("a", a, positive=True, high=np.inf)
    b = gain("b", b, positive=True, high=np.inf)
    if a > b:
        raise InvalidParameterError(f"`a` must not exceed `b` (0 < a <= b), but found a={a!r}, b={b!r}.")
    z = np.asarray(z, dtype=np.float64)
    s = z + abs(a - b) / np.sqrt(4.0 * a * b)
    return 0.5 * ((a + b) * s / np.sqrt(1.0 + s * s) + (a - b))


def phi_alpha(z: ArrayLike, /, *, params: Params = _DEFAULT) -> FloatArray:
    """The action function ``phi_alpha(z) = rho_h(z / r_alpha) phi(z - d_alpha)`` of a sigma-distance `z`.

    Negative (repulsive) below ``d_alpha = ||d||_sigma``, zero at ``d_alpha`` and from
    ``r_alpha = ||r||_sigma`` on.

    Parameters
    ----------
    z : array_like
        Sigma-norms of relative positions, >= 0.
    params : Params, keyword-only
        Supplies ``h``, ``a``, ``b``, ``d_alpha`` and ``r_alpha``.

    Returns
    -------
    ndarray
        ``phi_alpha(z)``, same shape as `z`.

    Examples
    --------
    >>> p = Params()
    >>> float(phi_alpha(p.d_alpha, params=p)), float(phi_alpha(p.r_alpha, params=p))
    (0.0, 0.0)
    """
    z = np.asarray(z, dtype=np.float64)
    return bump(z / params.r_alpha, h=params.h) * phi(z - params.d_alpha, a=params.a, b=params.b)


_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(16)
_PANELS = 16


def _phi_antiderivative(t: FloatArray, params: Params) -> FloatArray:
    s = t + params.c
    return 0.5 * ((params.a + params.b) * np.sqrt(1.0 + s * s) + (params.a - params.b) * t)


def _phi_alpha_primitive(z: FloatArray, params: Params) -> FloatArray:
    """``F(z) = integral of phi_alpha from 0 to z``: closed form where the bump is 1, then composite
    Gauss-Legendre quadrature (16 panels of 16 points) where it falls, on which the integrand is analytic."""
    knee = params.h * params.r_alpha
    flat = _phi_antiderivative(np.minimum(z, knee) - params.d_alpha, params) - _phi_antiderivative(
        np.asarray(-params.d_alpha), params
    )
    top = np.clip(z, knee, params.r_alpha)
    width = (top - knee) / _PANELS
    starts = knee + width[..., None] * np.arange(_PANELS)  # (..., panels)
    nodes = starts[..., None] + 0.5 * width[..., None, None] * (_GL_NODES + 1.0)  # (..., panels, points)
    falling = (phi_alpha(nodes, params=params) * _GL_WEIGHTS).sum(axis=(-2, -1)) * (0.5 * width)
    return flat + falling


def psi_alpha(z: ArrayLike, /, *, params: Params = _DEFAULT) -> FloatArray:
    """The pairwise potential ``psi_alpha(z) = integral of phi_alpha from d_alpha to z``.

    It has its global minimum 0 at ``z = d_alpha`` and is constant from ``r_alpha`` on. The part where the
    bump is 1 is integrated in closed form, the rest by composite Gauss-Legendre quadrature (the integrand is
    analytic there), which agrees with :func:`scipy.integrate.quad` to about 1e-12.

    Parameters
    ----------
    z : array_like
        Sigma-norms of relative positions, >= 0.
    params : Params, keyword-only
        Supplies ``h``, ``a``, ``b``, ``d_alpha`` and ``r_alpha``.

    Returns
    -------
    ndarray
        ``psi_alpha(z)``, same shape as `z`, >= 0.

    Time complexity: O(n) for n values.

    Examples
    --------
    >>> p = Params()
    >>> float(psi_alpha(p.d_alpha, params=p))
    0.0
    >>> bool(psi_alpha(0.0, params=p) > psi_alpha(p.r_alpha, params=p) > 0.0)
    True
    """
    z = np.asarray(z, dtype=np.float64)
    return _phi_alpha_primitive(z, params) - _phi_alpha_primitive(np.asarray(params.d_alpha), params)


def _cosine(u: FloatArray, v: FloatArray) -> FloatArray:
    dot = np.einsum("...i,...i->...", u, v)
    uu, vv = np.einsum("...i,...i->...", u, u), np.einsum("...i,...i->...", v, v)
    with np.errstate(over="ignore", under="ignore"):
        product = uu * vv
    norms = np.sqrt(product)
    # where the product of the squares under- or overflows (norms below about 1e-77 or above 1e77), the
    # product of the norms instead
    lost = (product < np.finfo(np.float64).tiny) | ~np.isfinite(norms)
    if lost.any():
        norms = np.where(lost, np.sqrt(uu) * np.sqrt(vv), norms)
    cos = np.divide(dot, norms, out=np.zeros_like(dot), where=norms > 0.0)
    return np.clip(cos, -1.0, 1.0, out=cos)


def direction_coefficient(v_opt: ArrayLike, v_neighbour: ArrayLike, /) -> FloatArray:
    """The direction coefficient ``c_d = (cos(v_opt, v_neighbour) + 1) / 2`` of §3.1.3, in ``[0, 1]``.

    Where either vector is zero the cosine is taken as 0, so ``c_d = 1/2``.

    Parameters
    ----------
    v_opt : (..., dim) array_like
        Directions of the agents' goals (or next waypoints).
    v_neighbour : (..., dim) array_like
        The compared vectors: neighbours' velocities or bearings, see :class:`~flocking.Direction`.

    Returns
    -------
    (...) ndarray
        The coefficients.

    Examples
    --------
    >>> direction_coefficient([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]], [[2.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    array([1. , 0.5, 0.5])
    """
    u = np.asarray(v_opt, dtype=np.float64)
    v = np.asarray(v_neighbour, dtype=np.float64)
    return 0.5 * (_cosine(u, v) + 1.0)


def _unit_columns(vectors: FloatArray, dtype: np.dtype) -> list[FloatArray]:
    """Contiguous coordinate columns of the unit vectors of (n, dim) `vectors` (zero where a vector is 0),
    computed in double precision and returned as `dtype`."""
    cols = [np.ascontiguousarray(vectors[:, k]) for k in range(vectors.shape[1])]
    sq = cols[0] * cols[0]
    for col in cols[1:]:
        sq += col * col
    norm = np.sqrt(sq, out=sq)
    inverse = np.divide(1.0, norm, out=np.zeros_like(norm), where=norm > 0.0)
    return [(col * inverse).astype(dtype, copy=False) for col in cols]


@dataclass(frozen=True)
class _PairInputs:
    """Everything the per-pair kernel reads, as contiguous coordinate columns."""

    params: Params
    i: IntArray
    j: IntArray
    dq: list[FloatArray]  # dim columns of length m
    dp: list[FloatArray]
    sq: FloatArray | None  # squared distances ||q_j - q_i||^2, if already computed
    scale: FloatArray | None  # 1 / card(N_i) per agent, or None
    goal_dir: list[FloatArray] | None  # unit vectors towards the goals, per agent
    heading: list[FloatArray] | None  # unit velocity vectors per agent (mutual heading) or velocities
    mutual: bool


def _pair_block(x: _PairInputs, lo: int, hi: int, sums: list[FloatArray]) -> None:
    """Add the per-pair contributions of pairs ``lo:hi`` to the coordinate columns `sums` of ``u``: to
    ``u_i`` and, if mutual, the opposite to ``u_j``: ``c_ij phi_alpha n_ij / card(N_i) + c_d a_ij (p_j -
    p_i)``.

    Pairs are processed in blocks that fit in the cache, on contiguous 1-D columns with ``np.take``, which
    is several times faster than whole-array passes with fancy indexing or ``einsum``; every temporary is
    reused in place where the formula allows, and the block's contributions go straight into `sums`
    (``np.add.at``, in pair order), so no array of the size of all pairs is written.
    """
    prm = x.params
    dim = len(x.dq)
    i, j = x.i[lo:hi], x.j[lo:hi]
    dq = [col[lo:hi] for col in x.dq]
    dp = [col[lo:hi] for col in x.dp]
    if x.sq is not None:
        sq = x.sq[lo:hi]
    else:
        sq = dq[0] * dq[0]
        for col in dq[1:]:
            sq += col * col
    root = sq * prm.eps
    root += 1.0
    np.sqrt(root, out=root)  # sqrt(1 + eps ||q_j - q_i||^2)
    z = root + 1.0
    np.divide(sq, z, out=z)  # the sigma-norm (sqrt(1 + eps s) - 1) / eps = s / (sqrt(1 + eps s) + 1)
    # a_ij = rho_h(z / r_alpha) = cos(pi x / 2)^2 with x = (z / r_alpha - h) / (1 - h) clipped to [0, 1]:
    # exactly 1 below h and exactly 0 from 1 on (see _BUMP_SERIES)
    w = z * (1.0 / ((1.0 - prm.h) * prm.r_alpha))
    w -= prm.h / (1.0 - prm.h)
    np.clip(w, 0.0, 1.0, out=w)
    w *= w
    series = w * _BUMP_SERIES[-1]
    for coefficient in _BUMP_SERIES[-2::-1]:
        series += coefficient
        series *= w
    series += 1.0  # R(x^2)
    a_ij = np.subtract(1.0, w, out=w)
    a_ij *= series  # cos(pi x / 2)
    a_ij *= a_ij
    s = z + (prm.c - prm.d_alpha)
    g = s * s
    g += 1.0
    np.sqrt(g, out=g)
    np.divide(s, g, out=g)  # sigma_1(z - d_alpha + c)
    g *= 0.5 * (prm.a + prm.b)
    if prm.a != prm.b:
        g += 0.5 * (prm.a - prm.b)
    g *= a_ij
    g /= root  # phi_alpha(z) n_ij = g (q_j - q_i)

    def cosines(observer: IntArray, other: list[FloatArray], neighbour: IntArray | None = None) -> FloatArray:
        """cos(goal direction of `observer`, `other`): `other` holds unit vectors per agent, taken at
        `neighbour`, or (if `neighbour` is None) one vector per pair."""
        assert x.goal_dir is not None
        if neighbour is not None:
            dot = np.take(x.goal_dir[0], observer)
            dot *= np.take(other[0], neighbour)
            for k in range(1, dim):
                term = np.take(x.goal_dir[k], observer)
                term *= np.take(other[k], neighbour)
                dot += term
            return dot
        u = [np.take(x.goal_dir[k], observer) for k in range(dim)]
        dot, nv = u[0] * other[0], other[0] * other[0]
        for k in range(1, dim):
            dot += u[k] * other[k]
            nv += other[k] * other[k]
        norm = np.sqrt(nv)
        return np.divide(dot, norm, out=np.zeros_like(dot), where=norm > 0.0)

    direction = prm.direction
    if direction is Direction.NONE:
        c_fwd = c_bwd = None
    elif direction is Direction.HEADING and x.mutual:
        assert x.heading is not None
        c_fwd, c_bwd = cosines(i, x.heading, j), cosines(j, x.heading, i)
    elif direction is Direction.HEADING:  # measured: p_j = p_i + (p_j - p_i)
        assert x.heading is not None
        c_fwd = c_bwd = cosines(i, [np.take(x.heading[k], i) + dp[k] for k in range(dim)])
    else:  # bearing: cos(v_opt_i, q_j - q_i) and cos(v_opt_j, q_i - q_j)
        c_fwd = cosines(i, dq)
        c_bwd = -cosines(j, dq) if x.mutual else c_fwd
    sides = [(i, c_fwd, np.add), (j, c_bwd, np.subtract)] if x.mutual else [(i, c_fwd, np.add)]
    for observer, cos, accumulate in sides:
        if cos is None:  # c_d = 1
            w_grad, w_match = g, a_ij
        else:
            # The cosines are within rounding of [-1, 1], so c_d of [0, 1]. c_ij = 1 inside d_alpha, where
            # phi_alpha and so g are <= 0, and c_ij = c_d outside, where g >= 0: c_ij g = min(c_d g, g).
            c_d = cos  # a fresh array, used in place
            c_d *= 0.5
            c_d += 0.5
            w_grad = g * c_d
            np.minimum(w_grad, g, out=w_grad)
            w_match = c_d
            w_match *= a_ij
        if x.scale is not None:
            w_grad = w_grad * np.take(x.scale, observer)
        for k in range(dim):
            term = w_grad * dq[k]
            term += w_match * dp[k]
            accumulate.at(sums[k], observer, term.astype(np.float64, copy=False))  # fast path: same dtype


def _check_control_arrays(
    positions: FloatArray,
    velocities: FloatArray,
    targets: FloatArray,
    i: IntArray,
    j: IntArray,
    dq: FloatArray,
    dp: FloatArray,
) -> None:
    if np.ndim(positions) != 2:
        raise InvalidStateError(
            f"`positions` must be an (n, dim) array, but found shape {np.shape(positions)}."
        )
    for name, array in (("velocities", velocities), ("targets", targets)):
        if np.shape(array) != np.shape(positions):
            raise InvalidStateError(
                f"`{name}` must have shape {np.shape(positions)} as `positions`, but found {np.shape(array)}."
            )
    m = np.shape(i)
    if len(m) != 1 or np.shape(j) != m:
        raise InvalidStateError(f"`i` and `j` must be (m,) arrays, but found shapes {m} and {np.shape(j)}.")
    for name, array in (("dq", dq), ("dp", dp)):
        if np.shape(array) != (m[0], np.shape(positions)[1]):
            raise InvalidStateError(
                f"`{name}` must have shape {(m[0], np.shape(positions)[1])}, but found {np.shape(array)}."
            )


def flocking_control(
    positions: FloatArray,
    velocities: FloatArray,
    targets: FloatArray,
    i: IntArray,
    j: IntArray,
    dq: FloatArray,
    dp: FloatArray,
    /,
    *,
    params: Params = _DEFAULT,
    mutual: bool = False,
    workers: int = 1,
) -> FloatArray:
    """The control input ``u_i = u_mp + u_vm + u_gamma`` of every agent (§3.1.2-3.1.3).

    For agent ``i`` with neighbours ``N_i = {j : ||q_j - q_i|| < r}``::

        u_mp    = 1/card(N_i) sum_j c_ij phi_alpha(||q_j - q_i||_sigma) n_ij
        u_vm    =             sum_j c_d a_ij (p_j - p_i)
        u_gamma = -c1 (q_i - q_goal_i) - c2 p_i

    where ``n_ij = sigma_eps(q_j - q_i)`` and ``a_ij = rho_h(||q_j - q_i||_sigma / r_alpha)``,
    ``c_ij = 1`` inside the lattice distance (``||q_j - q_i||_sigma < d_alpha``: repulsion is never
    weakened) and ``c_ij = c_d`` outside. The report says ``c_d`` "replaces ``a_ij``" in the velocity term;
    we use ``c_d a_ij`` because replacing ``a_ij`` would remove the term's smooth cut-off at ``r`` (with
    ``c_d = 1`` it is Olfati-Saber's term exactly). The factor ``1/card(N_i)`` applies to ``u_mp`` only, as
    in the report, and only when ``params.normalise``; with ``params.direction = "none"`` and
    ``normalise=False`` this is Olfati-Saber's Algorithm 2 with a static gamma agent per agent.

    Parameters
    ----------
    positions, velocities : (n, dim) ndarray
        Each agent's own position ``q_i`` and velocity ``p_i`` (as its sensors see them).
    targets : (n, dim) ndarray
        Each agent's current goal ``q_goal_i`` (its destination or next waypoint), also the direction
        ``v_opt = q_goal_i - q_i`` of ``c_d``.
    i, j : (m,) int ndarray
        Observed pairs: agent ``i[k]`` observes neighbour ``j[k]``. Pairs at Euclidean distance ``>= r`` are
        allowed and ignored (they are not in ``N_i``).
    dq, dp : (m, dim) ndarray
        The observed relative position ``q_j - q_i`` and velocity ``p_j - p_i`` of each pair.
    params : Params, keyword-only
        Model parameters.
    mutual : bool, keyword-only
        If ``True`` every pair also stands for the reverse observation (``j`` observes ``i`` at ``-dq``,
        ``-dp``), which halves the work when sensing is symmetric (noise-free).
    workers : int, keyword-only
        Threads over which the blocks of pairs are shared (numpy releases the GIL in array operations;
        this only pays where the threads really run in parallel).

    Returns
    -------
    (n, dim) ndarray
        The control inputs (accelerations) ``u_i``.

    Raises
    ------
    InvalidStateError
        If the arrays' shapes do not agree.

    Time complexity: O(n + m).

    Examples
    --------
    Two agents 3 m apart, closer than ``d = 7``, repel each other:

    >>> q = np.array([[0.0, 0.0], [3.0, 0.0]])
    >>> i, j = np.array([0]), np.array([1])
    >>> u = flocking_control(q, np.zeros((2, 2)), q, i, j, q[j] - q[i], np.zeros((1, 2)), mutual=True)
    >>> bool(u[0, 0] < 0.0 < u[1, 0])
    True
    """
    _check_control_arrays(positions, velocities, targets, i, j, dq, dp)
    n, dim = positions.shape
    u = np.zeros((n, dim))
    m = len(i)
    if m:
        real = np.dtype(params.precision)
        dq_cols = [np.ascontiguousarray(dq[:, k], dtype=real) for k in range(dim)]
        scale = sq = None
        if params.normalise:  # 1 / card(N_i), N_i by Euclidean distance < r, strictly
            sq = dq_cols[0] * dq_cols[0]
            for col in dq_cols[1:]:
                sq += col * col
            count = np.bincount(i, minlength=n)
            if mutual:
                count += np.bincount(j, minlength=n)
            outside = np.flatnonzero(sq >= params.r**2)  # usually none: pairs at exactly r, or beyond
            if len(outside):
                count -= np.bincount(i[outside], minlength=n)
                if mutual:
                    count -= np.bincount(j[outside], minlength=n)
            scale = (1.0 / np.maximum(count, 1)).astype(real)
        goal_dir = heading = None
        if params.direction is not Direction.NONE:
            goal_dir = _unit_columns(targets - positions, real)
        if params.direction is Direction.HEADING:
            heading = (
                _unit_columns(velocities, real)
                if mutual
                else [np.ascontiguousarray(velocities[:, k], dtype=real) for k in range(dim)]
            )
        inputs = _PairInputs(
            params,
            i,
            j,
            dq_cols,
            [np.ascontiguousarray(dp[:, k], dtype=real) for k in range(dim)],
            sq,
            scale,
            goal_dir,
            heading,
            mutual,
        )
        blocks = [(lo, min(lo + _BLOCK, m)) for lo in range(0, m, _BLOCK)]

        def run(share: list[tuple[int, int]]) -> list[FloatArray]:
            sums = [np.zeros(n) for _ in range(dim)]  # in double precision whatever `real`
            for lo, hi in share:
                _pair_block(inputs, lo, hi, sums)
            return sums

        if workers == 1 or len(blocks) < 2:
            shares = [run(blocks)]
        else:  # every other block per thread, each into its own sums
            with ThreadPoolExecutor(max_workers=2) as pool:
                shares = list(pool.map(run, [blocks[0::2], blocks[1::2]]))
        for k in range(dim):
            u[:, k] = shares[0][k]
            for share in shares[1:]:
                u[:, k] += share[k]
    u -= params.c1 * (positions - targets)
    if params.c2:
        u -= params.c2 * velocities
    return u
