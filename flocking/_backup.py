"""The common backup of :class:`~flocking.SafetyFilter` with a jerk and a speed bound: every agent brakes
to a stop by one linear law, and every row (pair or zone piece) is a barrier under those backups.

The *backup* of an agent is the feedback law on its velocity ``v`` and last applied acceleration ``a``::

    a+ = p a - q v,     v+ = v + dt a+,     q+ = q + dt v+       (p = l1 l2, q dt = (1 - l1)(1 - l2))

(the simulator's semi-implicit Euler step), a linear system ``x+ = M x`` on ``x = (v, a)`` with the real
poles ``0 < l2 < l1 < 1``. It is *one* manoeuvre per agent, whatever its neighbours, and it is:

- *admissible*: the poles are chosen (:func:`design`, the fastest time constant that passes) so that from
  every ``|v| <= v_row`` and ``|a| <= a_max`` the whole backup keeps ``|a| <= 0.999 a_max``, every change of
  ``a`` within ``0.999 J dt`` and ``|v| <= max_speed`` (each bound is ``sup_l |(M^l)_{kv}| v_row +
  |(M^l)_{ka}| a_max``, exact for a linear law since ``v`` and ``a`` may be aligned). A state on a backup
  started from such a state stays admissible (the rest of the backup is a backup);
- *linear*, so it commutes with projections: along a fixed unit ``m`` the projected state ``(m . v,
  m . a)`` follows the same 1-D system, and a *pair* follows it in its relative state ``(c, alpha)``
  (closing speed ``c = -m . (v_i - v_j)``, closing acceleration ``alpha = -m . (a_i - a_j)``), since both
  agents run the same law. Under both backups the largest closing distance along ``m`` is
  ``D(c, alpha) = max_n dt (c_1 + ... + c_n)`` with ``c_l = A l1^l + B l2^l`` (``(A, B)`` linear in
  ``(c, alpha)``): a sum of two exponentials changes sign at most once, so the maximum is at ``n = 0``,
  at the last ``n`` before the sign change (in closed form) or in the limit, :meth:`StopPlan.distance`;
- *monotone*: every partial sum is a non-negative combination of ``c`` and ``alpha`` (the responses of
  the velocity to a unit velocity and to a unit acceleration are positive for real positive poles;
  :func:`design` checks it), so ``D`` is non-decreasing in both.

The barrier of a row along ``m`` is ``h = s - D(c, alpha)`` (``s`` the projected gap beyond the protected
radius or the margin; a zone piece is a static partner, ``alpha_j = c_j = 0``). After a step with new
contributions ``alpha_i'``, ``alpha_j'`` (``alpha' = alpha_i' + alpha_j'``)::

    h' = s - dt c' - D(c', alpha'),     c' = c + dt alpha',

strictly decreasing in ``alpha'``. Each agent's own backup command ``a_k^b = p a_k - q v_k`` contributes
``B_k = p alpha_k - q c_k`` (``c_i = -m . v_i``, ``c_j = m . v_j``), and the *backup is time-consistent*:
``h'(B_i + B_j) >= h`` (the backup from the state after one backup step is the rest of the backup, and
``D(c, alpha) >= dt c_1 + D(c_1, alpha_1)``). The rows of the step are ``alpha_k' <= B_k + lam`` with the
same slack ``lam`` for both agents, the largest (bisection, rounded down) with ``h' >= 0``: any pair of
commands within their rows keeps ``h' >= 0``, both agents compute the same ``lam`` from the same
measurements, and ``lam >= 0`` whenever ``h >= 0``. So **the backup command of an agent satisfies every
one of its rows at once** (pairs and zone pieces alike, whatever their directions), and also both disks
of its QP: the QP of an agent in the safe set is never infeasible for lack of a common point. ``h >= 0``
gives ``|q_i - q_j| >= m . (q_i - q_j) >= Ds`` (``n = 0``). The speed row of the filter keeps the agents
it constrains within ``v_row`` (so their state stays admissible); where it cannot be met together with
the rows, the filter applies the backup command, which satisfies them all and keeps ``|v| <= max_speed``.

The price is conservatism at low closing speeds: a linear law brakes from every speed with the same time
constant, about ``G1 = D(1, 0)`` seconds of closing per m/s (11 s for the PAV preset, where the per-pair
plans of :mod:`flocking._braking` close ``c^2 / (2 a)``).

Time complexity: O(m) for m rows (:meth:`StopPlan.rows`: O(m k) for k bisection steps).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ._braking import _TabledPlan, largest_within, tabled_clear

FloatArray = NDArray[np.float64]

__all__: list[str] = []  # private: used by flocking.safety

_MARGIN = 0.999  # the backup keeps this fraction of the acceleration and jerk bounds
# the speed limits of the filter's speed row tried, as fractions of max_speed
_V_ROWS = (0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1)
_RATIO = 0.95  # time constant of the second pole, as a fraction of the first's


def _matrix(l1: float, l2: float, dt: float) -> FloatArray:
    p, q = l1 * l2, (1.0 - l1) * (1.0 - l2) / dt
    return np.array([[1.0 - q * dt, p * dt], [-q, p]])


def _powers(l1: float, l2: float, dt: float) -> FloatArray:
    """``M^l`` for ``l = 0 .. L`` with ``L`` the steps until ``l1^L < 1e-17``, (L + 1, 2, 2), from the
    eigenvectors of ``M``."""
    steps = math.ceil(math.log(1e-17) / math.log(l1)) + 2
    m = _matrix(l1, l2, dt)
    basis = np.array([[m[0, 1], m[0, 1]], [l1 - m[0, 0], l2 - m[0, 0]]])
    inv = np.linalg.inv(basis)
    k = np.arange(steps + 1.0)
    lam = np.stack([l1**k, l2**k], axis=1)  # (L + 1, 2)
    return np.einsum("ik,lk,kj->lij", basis, lam, inv)


def _admissible(
    l1: float, l2: float, dt: float, a_max: float, jerk: float, v_row: float, vmax: float
) -> bool:
    """Whether the backup with poles `l1`, `l2` keeps the bounds from every ``|v| <= v_row``, ``|a| <=
    a_max`` (module docstring), and its velocity responses are non-negative (monotone ``D``)."""
    x = _powers(l1, l2, dt)
    acc = np.abs(x[1:, 1, 0]) * v_row + np.abs(x[1:, 1, 1]) * a_max
    change = np.diff(x[:, 1, :], axis=0)
    jerk_step = np.abs(change[:, 0]) * v_row + np.abs(change[:, 1]) * a_max
    speed = np.abs(x[1:, 0, 0]) * v_row + np.abs(x[1:, 0, 1]) * a_max
    return bool(
        acc.max() <= _MARGIN * a_max
        and jerk_step.max() <= _MARGIN * jerk * dt
        and speed.max() <= vmax
        and (x[1:, 0, :] >= -1e-15).all()
    )


def design(a_max: float, jerk: float, dt: float, max_speed: float) -> tuple[float, float, float]:
    """The poles ``(l1, l2)`` of the fastest admissible backup (time constants ``T`` and ``0.95 T``) and
    the speed ``v_row`` it is admissible from: the largest of ``(0.9, 0.8, ..., 0.1) max_speed`` for which
    some ``T`` on a geometric grid from ``dt`` to ``1000 dt`` passes, then the smallest such ``T`` by 12
    bisection steps below the first grid point that passes (module docstring).

    Raises
    ------
    ValueError
        If no grid point passes.

    Time complexity: O(G L) for G trials and L steps of the slowest response.
    """

    def poles(t: float) -> tuple[float, float]:
        return math.exp(-dt / t), math.exp(-dt / (_RATIO * t))

    grid = np.geomspace(dt, 1000.0 * dt, 121)
    for frac in _V_ROWS:
        v_row = frac * max_speed
        k = next(
            (k for k, t in enumerate(grid) if _admissible(*poles(t), dt, a_max, jerk, v_row, max_speed)), -1
        )
        if k < 0:
            continue
        hi = float(grid[k])
        lo = float(grid[k - 1]) if k else 0.5 * dt
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            if _admissible(*poles(mid), dt, a_max, jerk, v_row, max_speed):
                hi = mid
            else:
                lo = mid
        return (*poles(hi), v_row)
    raise ValueError(
        f"no admissible stop backup for max_accel {a_max!r}, max_jerk {jerk!r}, max_speed {max_speed!r}"
    )


class StopPlan(_TabledPlan):
    """The common stop backup of agents with acceleration bound `a_max`, jerk bound `jerk` and speed bound
    `max_speed` (steps of `dt`); the same interface as :class:`flocking._braking.JerkPlan`.

    Attributes
    ----------
    p, q : float
        The law ``a+ = p a - q v``.
    v_row : float
        The speed the filter's speed row keeps constrained agents within.
    g1, g2 : float
        ``D(1, 0)`` and ``D(0, 1)``: closing distance per unit closing speed and acceleration.
    """

    def __init__(self, a_max: float, jerk: float, dt: float, max_speed: float) -> None:
        self.a_max, self.dt, self.max_speed = a_max, dt, max_speed
        self.top = jerk * dt
        l1, l2, self.v_row = design(a_max, jerk, dt, max_speed)
        self.l1, self.l2 = l1, l2
        self.p, self.q = l1 * l2, (1.0 - l1) * (1.0 - l2) / dt
        #: what the plan's bounds depend on (a cache built with another key is not reused)
        self.key = ("stop", a_max, dt, self.top, self.p, self.q, self.v_row)
        # eigenvectors of M: c_l = A l1^l + B l2^l with (A, B) = (e1 . P)(P^-1 (c, alpha))
        m = _matrix(l1, l2, dt)
        basis = np.array([[m[0, 1], m[0, 1]], [l1 - m[0, 0], l2 - m[0, 0]]])  # columns: eigenvectors
        inv = np.linalg.inv(basis)
        self._ab = basis[0, :, None] * inv  # (A, B) = _ab @ (c, alpha)
        self.g1, self.g2 = (float(x) for x in self.distance(np.array([1.0, 0.0]), np.array([0.0, 1.0])))
        self._inverse: dict[tuple[float, float], float] = {}
        self._tables: dict[bool, FloatArray] = {}
        self._lines: dict[bool, tuple[FloatArray, FloatArray]] = {}

    def command(self, v: FloatArray, a: FloatArray) -> FloatArray:
        """The backup's next acceleration ``p a - q v`` of (n, dim) agents."""
        return self.p * a - self.q * v

    def distance(self, c: FloatArray, alpha: FloatArray) -> FloatArray:
        """``D(c, alpha)``: the largest closing distance under both backups, for (m,) rows (module
        docstring); non-decreasing in both.

        Time complexity: O(m).
        """
        c = np.asarray(c, dtype=np.float64)
        alpha = np.asarray(alpha, dtype=np.float64)
        l1, l2, dt = self.l1, self.l2, self.dt
        a = self._ab[0, 0] * c + self._ab[0, 1] * alpha
        b = self._ab[1, 0] * c + self._ab[1, 1] * alpha
        w1, w2 = l1 / (1.0 - l1), l2 / (1.0 - l2)
        out = np.maximum(dt * (a * w1 + b * w2), 0.0)  # the limit, and n = 0
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = -b / a
            root = np.log(ratio) / math.log(l1 / l2)
        ok = (ratio > 0.0) & np.isfinite(root) & (root >= 0.0)
        at = np.flatnonzero(ok)  # the rows whose closing speed changes sign (the others: the limit or 0)
        if len(at):
            a, b = a.ravel()[at], b.ravel()[at]
            base = np.floor(np.minimum(root.ravel()[at], 1e12))
            flat = np.array(out, dtype=np.float64).reshape(-1)  # a copy
            best = flat[at]
            for shift in (-1.0, 0.0, 1.0):  # the root's rounding may be off by one step either way
                n = np.maximum(base + shift, 0.0)
                part = dt * (a * w1 * -np.expm1(n * math.log(l1)) + b * w2 * -np.expm1(n * math.log(l2)))
                best = np.maximum(best, part)
            flat[at] = best
            out = flat.reshape(np.shape(out))
        return out

    def barrier(
        self, s: FloatArray, c: FloatArray, alpha_i: FloatArray, alpha_j: FloatArray, *, static: bool = False
    ) -> FloatArray:
        """``h = s - D(c, alpha_i + alpha_j)`` of (m,) rows (`static`: the partner is a zone)."""
        return s - self.distance(c, alpha_i + (0.0 if static else alpha_j))

    def rows(
        self,
        s: FloatArray,
        c: FloatArray,
        alpha_i: FloatArray,
        alpha_j: FloatArray,
        *,
        static: bool = False,
        own: FloatArray | None = None,
        iterations: int = 16,
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_]]:
        """The bounds ``alpha_i' <= B_i + lam``, ``alpha_j' <= B_j + lam`` of (m,) rows (module docstring),
        with `own` agent ``i``'s part ``c_i = -m . v_i`` of the closing speed (``c_j = c - c_i``; for a
        static partner ``c_i = c``), and each agent reaching at most ``min(a_max, alpha + jerk dt)``.

        Returns
        -------
        b_i, b_j : (m,) ndarray
            The bounds.
        outside : (m,) bool ndarray
            Rows where even the backups fail (``h < 0``, outside the safe set): the bounds are the backups'.
        free : (m,) bool ndarray
            Rows that cannot bind (``h' >= 0`` after any reachable contributions).
        """
        c = np.asarray(c, dtype=np.float64)
        c_i = c if (static or own is None) else own
        plan_i = self.p * alpha_i - self.q * c_i
        if static:
            plan_j = np.zeros_like(c)
            top_j = np.zeros_like(c)
        else:
            plan_j = self.p * alpha_j - self.q * (c - c_i)
            top_j = np.maximum(np.minimum(self.a_max, alpha_j + self.top), plan_j)
        top_i = np.maximum(np.minimum(self.a_max, alpha_i + self.top), plan_i)
        dt = self.dt

        def h_after(lam: FloatArray, pi: FloatArray, pj: FloatArray, ti: FloatArray, tj: FloatArray,
                    cw: FloatArray, sw: FloatArray) -> FloatArray:  # fmt: skip
            sigma = np.minimum(pi + lam, ti) + np.minimum(pj + lam, tj)
            c1 = cw + dt * sigma
            return sw - dt * c1 - self.distance(c1, sigma)

        hi = np.maximum(top_i - plan_i, top_j - plan_j)
        free = h_after(hi, plan_i, plan_j, top_i, top_j, c, s) >= 0.0
        # on the boundary (h = 0) rounding can put the backup's own step a few ulps outside: within
        # 1e-12 of the gap's scale the bounds are the backups' (the guard bands of the filter absorb it)
        tol = 1e-12 * (np.abs(s) + self.dt * np.abs(c) + 1.0)
        outside = np.zeros_like(free)
        bind = np.flatnonzero(~free)
        if len(bind):
            args0 = (plan_i[bind], plan_j[bind], top_i[bind], top_j[bind], c[bind], s[bind])
            outside[bind] = h_after(np.zeros(len(bind)), *args0) < -tol[bind]
        lo = np.zeros_like(hi)
        work = np.flatnonzero(~free & ~outside)
        if len(work):
            args = (plan_i[work], plan_j[work], top_i[work], top_j[work], c[work], s[work])
            wl, wh = lo[work], hi[work]
            for _ in range(iterations):
                mid = 0.5 * (wl + wh)
                ok = h_after(mid, *args) >= 0.0
                wl = np.where(ok, mid, wl)
                wh = np.where(ok, wh, mid)
            lo[work] = wl
        return plan_i + lo, plan_j + lo, outside, free

    def reach(
        self, closing: float, protected: float, *, static: bool = False, top: float | None = None
    ) -> float:
        """Distance beyond which a row cannot bind in the step when the closing speed after the step is at
        most `closing` and every contribution after it at most `top` (default ``a_max``)."""
        top = self.a_max if top is None else min(top, self.a_max)
        alpha = top if static else 2.0 * top
        d = self.distance(np.array([closing]), np.array([alpha]))
        return protected + self.dt * closing + float(d[0])

    def clear(self, closing: FloatArray, top: FloatArray, *, static: bool = False) -> FloatArray:
        """A distance beyond which (gap without the protected radius) rows cannot bind in the step, for
        (m,) rows whose closing speed after the step is at most `closing` and whose contributions after it
        are at most `top` each: ``dt C + D(C, 2 T)`` (``D(C, T)`` for a static partner), read from a table at
        the grid point above (``C``, ``T``) (:func:`flocking._braking.tabled_clear`: ``D`` grows with both;
        ``inf`` beyond the table's closing speeds).

        Time complexity: O(m) (the table once).
        """

        def exact(cc: FloatArray, tt: FloatArray) -> FloatArray:
            return self.dt * cc + self.distance(cc, tt if static else 2.0 * tt)

        return tabled_clear(self._tables, static, exact, closing, top, self.a_max)

    def closing_within(self, distance: float, protected: float) -> float:
        """The largest closing speed whose pair :meth:`reach` is at most `distance` (0 if none), by
        bisection (cached)."""
        key = (distance, protected)
        if key not in self._inverse:
            self._inverse[key] = largest_within(lambda c: self.reach(c, protected), distance)
        return self._inverse[key]
