"""The safety filter's solver (private; :func:`flocking.safety.solve_qp` is its public name).

Each agent's rows ``G a <= b`` with the acceleration disk (and, with a jerk bound, the jerk disk) form a
small strictly convex QP; :func:`solve_qp` solves a batch of them exactly by enumerating active sets, and
:func:`_least_violation` is the counted fallback of the infeasible ones (see :mod:`flocking.safety`).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

__all__: list[str] = []  # private: used by flocking.safety

FloatArray = NDArray[np.float64]


def _norms(x: FloatArray) -> FloatArray:
    return np.sqrt(np.einsum("...i,...i->...", x, x))


def _clip(x: FloatArray, bound: float) -> FloatArray:
    """A copy of `x` (..., dim) with the rows longer than `bound` scaled to it: only those rows are
    multiplied (times 1 the others would stay as they are, bit for bit), so a batch of mostly short rows
    costs a copy and a norm."""
    norms = _norms(x)
    over = norms > bound
    out = np.array(x, dtype=np.float64)
    if over.any():
        out[over] = out[over] * (bound / norms[over])[..., None]
    return out


def _on_sphere(
    nominal: FloatArray,
    centre: FloatArray,
    radius: float,
    gs: FloatArray,
    hs: FloatArray,
    gram: FloatArray,
    valid: NDArray[np.bool_],
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The point of the sphere ``||x - centre|| = radius`` within the affine set ``gs x = hs`` nearest to
    `nominal` (for (m, s, dim) rows with an invertible `gram` where `valid`), and where it exists."""
    # the affine set's point nearest to the sphere's centre, and the projection of nominal onto it
    off = np.einsum("msd,md->ms", gs, centre) - hs
    foot = centre - np.einsum("msd,ms->md", gs, np.linalg.solve(gram, off[..., None])[..., 0])
    resid = np.einsum("msd,md->ms", gs, nominal) - hs
    proj = nominal - np.einsum("msd,ms->md", gs, np.linalg.solve(gram, resid[..., None])[..., 0])
    rho_sq = radius * radius - np.einsum("md,md->m", foot - centre, foot - centre)
    w = proj - foot
    wn = _norms(w)
    ok = valid & (rho_sq >= 0.0) & (wn > 0.0)
    x = foot + np.sqrt(np.maximum(rho_sq, 0.0))[:, None] * np.divide(
        w, wn[:, None], out=np.zeros_like(w), where=wn[:, None] > 0.0
    )
    return x, ok


def _into(x: FloatArray, radius: float, centre: FloatArray | None, step: float) -> FloatArray:
    """`x` clipped to the disk of `radius`, then (with a finite `step`) to the disk of `step` around
    `centre`."""
    x = _clip(x, radius)
    if math.isfinite(step):
        assert centre is not None
        x = centre + _clip(x - centre, step)
    return x


def _surely_infeasible(
    g: FloatArray, b: FloatArray, radius: float, centre: FloatArray | None, step: float
) -> NDArray[np.bool_]:
    """The (m,) problems with a row ``g_r . u <= b_r`` that no point of the first disk, or none of the
    second, meets even within the tolerance ``tol`` of :func:`_enumerate`'s feasibility test: there
    ``g_r . u >= -|g_r| (radius + tol)`` and ``g_r . u >= g_r . centre - |g_r| (step + tol)``, and a slack of
    a relative 1e-12 covers the rounding of both sides (some 1e-15). :func:`_enumerate` finds no feasible
    candidate for them."""
    tol = 1e-9 * max(radius, 1e-300)
    gn = _norms(g)
    with np.errstate(invalid="ignore", over="ignore"):
        extra = 0.0 if centre is None else _norms(centre)[:, None]
        slack = 1e-12 * gn * (radius + (step if math.isfinite(step) else 0.0) + extra)
        low = -gn * (radius + tol)
        if centre is not None and math.isfinite(step):
            low = np.maximum(low, np.einsum("mkd,md->mk", g, centre) - gn * (step + tol))
        return (b + tol < low - slack).any(axis=1)


def _enumerate(
    nominal: FloatArray,
    g: FloatArray,
    b: FloatArray,
    radius: float,
    centre: FloatArray | None,
    step: float,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The general solver behind :func:`solve_qp`, every active set of every problem (its arguments,
    without the final clip into the disk)."""
    m, k, dim = g.shape
    scale = max(radius, 1e-300)
    tol = 1e-9 * scale
    two = math.isfinite(step)
    if two:
        assert centre is not None
        # the radical plane of the two spheres, as a unit row (none for concentric ones)
        cn = _norms(centre)
        g_rad = np.divide(centre, cn[:, None], out=np.zeros_like(centre), where=cn[:, None] > 0.0)
        b_rad = np.divide(
            radius * radius - step * step + cn * cn, 2.0 * cn, out=np.full(m, np.inf), where=cn > 0.0
        )
        g_all = np.concatenate([g, g_rad[:, None, :]], axis=1)
        b_all = np.concatenate([b, b_rad[:, None]], axis=1)
    else:
        g_all, b_all = g, b
    origin = np.zeros((m, dim))
    best = np.full(m, np.inf)

    out = _into(nominal, radius, centre, step)
    found = np.zeros(m, dtype=bool)

    def consider(x: FloatArray, valid: NDArray[np.bool_]) -> None:
        ok = valid & np.isfinite(x).all(axis=1)
        ok &= _norms(x) <= radius + tol
        if two:
            ok &= _norms(x - centre) <= step + tol
        ok &= (np.einsum("mkd,md->mk", g, np.where(ok[:, None], x, 0.0)) <= b + tol).all(axis=1)
        cost = np.einsum("md,md->m", x - nominal, x - nominal)
        take = ok & (cost < best)
        best[take] = cost[take]
        out[take] = x[take]
        found[take] = True

    every = np.ones(m, dtype=bool)
    consider(nominal, every)
    consider(_clip(nominal, radius), every)
    if two:
        consider(centre + _clip(nominal - centre, step), every)
    for size in range(1, min(k + two, dim) + 1):
        for rows in itertools.combinations(range(k + two), size):
            radical = two and rows[-1] == k
            gs = g_all[:, rows, :]  # (m, s, d)
            hs = b_all[:, rows]
            valid = np.isfinite(hs).all(axis=1)
            gram = np.einsum("msd,mtd->mst", gs, gs)
            det = np.linalg.det(gram)
            valid &= np.abs(det) > 1e-12
            gram[~valid] = np.eye(size)
            hs = np.where(valid[:, None], hs, 0.0)
            if radical:  # both spheres (and the other rows) active: the first sphere within the radical plane
                if size < dim:
                    consider(*_on_sphere(nominal, origin, radius, gs, hs, gram, valid))
                continue
            resid = np.einsum("msd,md->ms", gs, nominal) - hs
            proj = nominal - np.einsum("msd,ms->md", gs, np.linalg.solve(gram, resid[..., None])[..., 0])
            consider(proj, valid)
            if size < dim:  # a sphere within the affine set
                consider(*_on_sphere(nominal, origin, radius, gs, hs, gram, valid))
                if two:
                    assert centre is not None
                    consider(*_on_sphere(nominal, centre, step, gs, hs, gram, valid))
    return out, found


def solve_qp(
    nominal: FloatArray,
    g: FloatArray,
    b: FloatArray,
    radius: float,
    /,
    *,
    centre: FloatArray | None = None,
    step: float = math.inf,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Batched exact least-squares projection, ``argmin ||u - nominal||`` s.t. ``g u <= b``, ``||u|| <= r``
    and, with a finite `step`, ``||u - centre|| <= step`` (a jerk bound around the last acceleration).

    The optimum of this strictly convex problem is the point nearest to `nominal` of the face of one active
    set: at most ``dim`` planes, or one sphere and at most ``dim - 1`` planes, or both spheres and at most
    ``dim - 2`` planes (the two spheres meet on a sphere within their radical plane
    ``2 centre . u = r^2 - step^2 + |centre|^2``). Every such candidate is computed for every problem at
    once; the feasible one nearest to `nominal` is returned.

    Parameters
    ----------
    nominal : (m, dim) ndarray
        The points to project.
    g : (m, k, dim) ndarray
        Constraint normals; rows of zeros with ``b = inf`` are padding.
    b : (m, k) ndarray
        Constraint bounds.
    radius : float
        Radius of the disk, > 0.
    centre : (m, dim) ndarray or None, keyword-only
        Centre of the second disk (needed with a finite `step`).
    step : float, keyword-only
        Radius of the second disk, > 0, may be ``inf`` (default: no second disk).

    Returns
    -------
    u : (m, dim) ndarray
        The solutions (where infeasible, `nominal` clipped to the disk, then to the second one).
    feasible : (m,) bool ndarray
        Whether each problem had a feasible point (to a relative tolerance of 1e-9).

    Time complexity: O(m C(k' + 2, dim) dim^3) for at most k' rows that are not padding per problem.
    """
    nominal = np.asarray(nominal, dtype=np.float64)
    g = np.asarray(g, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    m, _, dim = g.shape
    two = math.isfinite(step)
    if two:
        assert centre is not None
        centre = np.asarray(centre, dtype=np.float64)
    else:
        centre = None
    out = np.empty((m, dim))
    found = np.zeros(m, dtype=bool)
    hopeless = _surely_infeasible(g, b, radius, centre, step)
    if hopeless.any():  # what the enumeration gives them: no candidate, the nominal put into the disks
        out[hopeless] = _into(nominal[hopeless], radius, None if centre is None else centre[hopeless], step)
    # padding (b = inf with a finite normal) takes part in no active set and every point meets it
    live = ~(np.isposinf(b) & np.isfinite(g).all(axis=2))
    count = live.sum(axis=1)
    for c in np.unique(count[~hopeless]):
        sel = np.flatnonzero(~hopeless & (count == c))
        order = np.argsort(~live[sel], axis=1, kind="stable")[:, :c]  # the live rows, in their order
        gs = np.take_along_axis(g[sel], order[:, :, None], axis=1)
        bs = np.take_along_axis(b[sel], order, axis=1)
        cs = None if centre is None else centre[sel]
        out[sel], found[sel] = _enumerate(nominal[sel], gs, bs, radius, cs, step)
    return _within(out, radius), found


def _within(out: FloatArray, radius: float) -> FloatArray:
    """Candidates that may sit on the sphere up to rounding, put within it (a few ulps inside)."""
    out = _clip(out, radius)
    norms = _norms(out)
    over = norms > radius * (1.0 - 2.0**-50)
    out[over] *= (radius * (1.0 - 2.0**-49) / norms[over])[:, None]
    return out


def _least_violation(
    g: FloatArray, b: FloatArray, radius: float, centre: FloatArray, step: float
) -> FloatArray:
    """The fallback of infeasible QPs: the acceleration within the disk of `radius` (and within `step` of
    `centre`) that minimises the largest violation ``max_k (g_k . u - b_k)``, among 72 directions in the
    plane of the first two axes and the directions ``-g_k`` of full braking along each constraint, taken
    from the origin and (with a finite `step`) from `centre` (a discrete minimax, for (m, k, dim) rows)."""
    m, _, dim = g.shape
    angles = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
    ring = np.zeros((72, dim))
    ring[:, 0], ring[:, 1 % dim] = np.cos(angles), np.sin(angles)
    unit = np.concatenate([np.broadcast_to(ring, (m, 72, dim)), -g], axis=1)  # (m, 72 + k, dim)
    dirs = unit * radius
    if math.isfinite(step):
        dirs = np.concatenate([dirs, centre[:, None, :] + unit * step], axis=1)
        dirs = centre[:, None, :] + _clip(dirs - centre[:, None, :], step)
        dirs = _clip(dirs, radius)
    finite = np.isfinite(b)
    excess = np.einsum("mcd,mkd->mck", dirs, g) - np.where(finite, b, 0.0)[:, None, :]
    worst = np.where(finite[:, None, :], excess, -np.inf).max(axis=2)
    pick = np.argmin(worst, axis=1)
    return dirs[np.arange(m), pick]
