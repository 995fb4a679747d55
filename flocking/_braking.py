"""The jerk-limited braking plan behind :class:`~flocking.SafetyFilter`'s barrier with a jerk bound.

Along a fixed unit direction ``m`` a pair (or an agent and a static zone's edge) is a one-dimensional
discrete-time system: the gap ``s`` (projection of the separation on ``m`` minus the protected radius),
the closing speed ``c`` and each agent's contribution ``alpha_k`` to the closing acceleration, the
projection of the acceleration it applied in the last step. One step with new contributions ``alpha'``
is (semi-implicit Euler, exactly as :func:`~flocking.integrate`)::

    c' = c + dt (alpha_i' + alpha_j'),    s' = s - dt c'.

The *braking plan* of agent ``k`` ramps its contribution down by ``delta_k`` per step to the hold level
``kappa_k = min(alpha_k, -beta)`` and holds it: ``alpha_k,l = max(alpha_k - l delta_k, kappa_k)`` for the
steps ``l = 1, 2, ...`` (``delta_k = 0`` is a static partner that contributes nothing). The plan is
time-consistent: after one planned step, the plan from the new state is the rest of the old one, and it
is monotone: a smaller contribution now gives smaller contributions in every later step. Under the plan
``c_n`` is concave in ``n`` and eventually decreasing, so the largest closing distance
``D = max_n dt (c_1 + ... + c_n)`` is reached at the last step with ``c_n > 0``; :func:`plan_distance`
finds it in closed form (the sums are polynomials in ``n`` on at most three pieces). The barrier is
``h = s - D``: ``h >= 0`` means the gap stays non-negative for ever under the plan.

Time complexity: O(m) for m rows; :func:`row_bounds` O(m k) for k bisection steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__: list[str] = []  # private: used by flocking.safety

_TABLE_CLOSING = 256.0  # closing speeds of JerkPlan.clear's table, m/s
_TABLE_ROWS = 1025
_TABLE_COLUMNS = 33


def backup_rate(beta: float, a_max: float) -> float:
    """The fraction ``rho`` of the jerk bound by which an agent can always move its acceleration's
    component along any unit ``m`` towards ``beta`` (``0 <= beta < a_max``) in one step, from any
    acceleration within ``a_max``: moving straight towards ``a_max m`` (inside the disk by convexity)
    raises the component by ``(a_max - x) / |a_max m - a|`` per unit of length, and ``|a_max m - a|^2 <=
    (a_max - x)^2 + a_max^2 - x^2 = 2 a_max (a_max - x)`` so the rate is at least ``sqrt((a_max - x) /
    (2 a_max)) >= sqrt((a_max - beta) / (2 a_max))`` while ``x < beta``."""
    return math.sqrt((a_max - beta) / (2.0 * a_max))


def _agent_sums(
    alpha: FloatArray, delta: FloatArray, kappa: FloatArray, last: FloatArray, n: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``A(n) = sum_{l<=n} alpha_l`` and ``B(n) = sum_{l<=n} A(l)`` of one agent's plan at integer `n`
    (as floats), with the ramp over the steps ``l <= last``."""
    ramp = np.minimum(n, last)
    a_ramp = ramp * alpha - delta * ramp * (ramp + 1.0) / 2.0
    b_ramp = alpha * ramp * (ramp + 1.0) / 2.0 - delta * ramp * (ramp + 1.0) * (ramp + 2.0) / 6.0
    rest = n - ramp
    return a_ramp + rest * kappa, b_ramp + rest * a_ramp + kappa * rest * (rest + 1.0) / 2.0


def _plan(alpha: FloatArray, delta: FloatArray, beta: float) -> tuple[FloatArray, FloatArray]:
    """Hold level and number of ramp steps of each agent's plan."""
    static = delta == 0.0
    kappa = np.where(static, alpha, np.minimum(alpha, -beta))
    with np.errstate(divide="ignore", invalid="ignore"):
        steps = np.ceil((alpha - kappa) / np.where(static, 1.0, delta)) - 1.0
    last = np.where(static | ~np.isfinite(steps), 0.0, np.maximum(steps, 0.0))
    return kappa, last


def plan_distance(
    c: FloatArray,
    alpha_i: FloatArray,
    alpha_j: FloatArray,
    delta_i: FloatArray,
    delta_j: FloatArray,
    beta: float,
    dt: float,
) -> FloatArray:
    """The largest closing distance ``max_n dt (c_1 + ... + c_n)`` (``n >= 0``) under both braking plans
    (module docstring), for (m,) rows; `beta` > 0, `delta` >= 0 (0: a static partner with contribution
    `alpha` = 0).

    Time complexity: O(m).
    """
    c = np.asarray(c, dtype=np.float64)
    ki, li = _plan(alpha_i, delta_i, beta)
    kj, lj = _plan(alpha_j, delta_j, beta)
    lo_l, hi_l = np.minimum(li, lj), np.maximum(li, lj)
    best = np.full(c.shape, -1.0)
    for lo, hi in ((np.ones_like(c), lo_l), (lo_l + 1.0, hi_l), (hi_l + 1.0, np.full_like(c, np.inf))):
        # c_n = a2 n^2 + a1 n + a0 on this piece
        a2 = np.zeros_like(c)
        a1 = np.zeros_like(c)
        a0 = c.copy()
        for alpha, delta, kappa, last in ((alpha_i, delta_i, ki, li), (alpha_j, delta_j, kj, lj)):
            ramping = lo <= last
            at_last = last * alpha - delta * last * (last + 1.0) / 2.0
            a2 += np.where(ramping, -dt * delta / 2.0, 0.0)
            a1 += dt * np.where(ramping, alpha - delta / 2.0, kappa)
            a0 += np.where(ramping, 0.0, dt * (at_last - last * kappa))
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = a1 * a1 - 4.0 * a2 * a0
            quad = (a1 + np.sqrt(np.maximum(disc, 0.0))) / (-2.0 * a2)
            root = np.where(a2 < 0.0, np.where(disc >= 0.0, quad, -np.inf), -a0 / a1)
        root = np.where((a2 == 0.0) & (a1 >= 0.0), np.where(a0 > 0.0, np.inf, -np.inf), root)
        cand = np.minimum(hi, np.ceil(root) - 1.0)
        valid = (cand >= lo) & np.isfinite(cand)
        best = np.where(valid, np.maximum(best, cand), best)
    out = np.zeros_like(c)
    for shift in (-1.0, 0.0, 1.0):  # the root's rounding may be off by one step either way
        n = np.maximum(best + shift, 0.0)
        _, bi = _agent_sums(alpha_i, delta_i, ki, li, n)
        _, bj = _agent_sums(alpha_j, delta_j, kj, lj, n)
        d = dt * (n * c + dt * (bi + bj))
        out = np.where(best >= 0.0, np.maximum(out, d), out)
    return out


def row_bounds(
    s: FloatArray,
    c: FloatArray,
    alpha_i: FloatArray,
    alpha_j: FloatArray,
    top_i: FloatArray,
    top_j: FloatArray,
    delta_i: FloatArray,
    delta_j: FloatArray,
    beta: float,
    dt: float,
    *,
    iterations: int = 16,
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_]]:
    """The bounds ``alpha_i' <= b_i``, ``alpha_j' <= b_j`` of the step, shared between the two agents, that
    keep the barrier ``h >= 0`` after it, for (m,) rows.

    Each agent's bound is its planned next contribution ``B_k = max(alpha_k - delta_k, kappa_k)`` plus the
    same slack ``lam >= 0``, the largest (to the bisection's resolution, rounding down) for which the
    state after the step with contributions ``min(B_k + lam, top_k)`` (``top_k`` what agent ``k`` can
    reach at most: its jerk and acceleration bounds) still has ``h >= 0``. ``h`` after the step decreases
    with both contributions, so any contributions within the bounds keep ``h >= 0``; ``lam = 0`` is the
    plan itself, which keeps ``h >= 0`` whenever it holds now (time consistency).

    Returns
    -------
    b_i, b_j : (m,) ndarray
        The bounds.
    outside : (m,) bool ndarray
        Rows where even the plan fails (``h < 0`` now, outside the safe set): the bounds are the plan's.
    free : (m,) bool ndarray
        Rows that cannot bind (``h >= 0`` after any reachable contributions).
    """
    ki, _ = _plan(alpha_i, delta_i, beta)
    kj, _ = _plan(alpha_j, delta_j, beta)
    plan_i = np.maximum(alpha_i - delta_i, ki)
    plan_j = np.maximum(alpha_j - delta_j, kj)

    def h_after(lam: FloatArray) -> FloatArray:
        ai = np.minimum(plan_i + lam, np.maximum(top_i, plan_i))
        aj = np.minimum(plan_j + lam, np.maximum(top_j, plan_j))
        c1 = c + dt * (ai + aj)
        return s - dt * c1 - plan_distance(c1, ai, aj, delta_i, delta_j, beta, dt)

    hi = np.maximum(np.maximum(top_i - plan_i, top_j - plan_j), 0.0)
    free = h_after(hi) >= 0.0
    outside = ~free & (h_after(np.zeros_like(hi)) < 0.0)
    lo = np.zeros_like(hi)
    work = np.flatnonzero(~free & ~outside)
    if len(work):
        wl, wh = lo[work], hi[work]
        pi, pj, ti, tj = plan_i[work], plan_j[work], top_i[work], top_j[work]
        cw, sw, di, dj = c[work], s[work], delta_i[work], delta_j[work]
        for _ in range(iterations):
            mid = 0.5 * (wl + wh)
            ai = np.minimum(pi + mid, np.maximum(ti, pi))
            aj = np.minimum(pj + mid, np.maximum(tj, pj))
            c1 = cw + dt * (ai + aj)
            ok = sw - dt * c1 - plan_distance(c1, ai, aj, di, dj, beta, dt) >= 0.0
            wl = np.where(ok, mid, wl)
            wh = np.where(ok, wh, mid)
        lo[work] = wl
    return plan_i + lo, plan_j + lo, outside, free


def tabled_clear(
    tables: dict[bool, FloatArray],
    static: bool,
    exact: Callable[[FloatArray, FloatArray], FloatArray],
    closing: FloatArray,
    top: FloatArray,
    a_max: float,
) -> FloatArray:
    """An upper bound of ``exact(closing, top)``, a distance non-decreasing in both arguments, read from a
    table (made once in ``tables[static]``) at the grid point above each row: closing speeds up to 256
    m/s in 1,024 steps, `top` up to `a_max` in 32; ``inf`` beyond the table.  Both plans' ``clear`` use
    it to drop rows that cannot bind, where an upper bound only keeps a few more rows.

    Time complexity: O(m) for m rows (the table once: 1025 x 33 exact evaluations).
    """
    if static not in tables:
        grid_c = np.linspace(0.0, _TABLE_CLOSING, _TABLE_ROWS)
        grid_t = np.linspace(0.0, a_max, _TABLE_COLUMNS)
        cc, tt = (x.ravel() for x in np.meshgrid(grid_c, grid_t, indexing="ij"))
        tables[static] = exact(cc, tt).reshape(len(grid_c), len(grid_t))
    table = tables[static]
    kc = np.ceil(np.maximum(closing, 0.0) * ((_TABLE_ROWS - 1) / _TABLE_CLOSING))
    kt = table_column(top, a_max)
    inside = kc < _TABLE_ROWS
    kc = np.where(inside, kc, 0).astype(np.intp)
    return np.where(inside, table[kc, kt] * (1.0 + 1e-12), np.inf)


def table_column(top: FloatArray, a_max: float) -> NDArray[np.intp]:
    """The column of :func:`tabled_clear`'s table that rows with contributions `top` are read from (the
    grid point above, in 32 steps up to `a_max`); non-decreasing in `top`, so a pair's column is the larger
    of its two agents' where its ``top`` is the larger of theirs."""
    kt = np.ceil(np.clip(top, 0.0, a_max) * ((_TABLE_COLUMNS - 1) / a_max))
    return np.minimum(kt, _TABLE_COLUMNS - 1).astype(np.intp)


def clear_lines(table: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Lines above a :func:`tabled_clear` table, one per column of ``top``: ``(intercept, slope)``, each
    (33,), such that ``intercept[l] + slope[l] * C >= tabled_clear(C, T)`` for every closing speed ``0 <= C
    <= 256`` m/s and every ``T`` read from column ``l`` (``ceil(T * 32 / a_max) == l``), so a row is
    surely clear beyond the line without the table's lookup.

    The table's value at ``C`` is its entry at the grid point above, ``k = ceil(C / h)`` (``h`` = 0.25
    m/s), with ``C > (k - 1) h`` for ``k >= 1``: the intercept is the larger of the entries at ``k = 0``
    and ``1`` and the slope the largest ``(entry_k - intercept) / ((k - 1) h)`` over ``k >= 2``, both with
    the table's factor ``1 + 1e-12`` (a plan whose ``clear`` is linear in ``C``, as the stop backup's is,
    gets a line within one grid step of the table).

    Time complexity: O(1) (1025 x 33 entries).
    """
    entries = table * (1.0 + 1e-12)
    intercept = np.maximum(entries[0], entries[1])
    step = _TABLE_CLOSING / (_TABLE_ROWS - 1)
    run = step * np.arange(1.0, _TABLE_ROWS - 1)[:, None]  # (k - 1) h for k = 2 .. 1024
    slope = np.maximum(((entries[2:] - intercept) / run).max(axis=0), 0.0)
    return intercept, slope


def largest_within(reach: Callable[[float], float], distance: float) -> float:
    """The largest closing speed ``c >= 0`` with ``reach(c) <= distance`` for a non-decreasing `reach`
    (0 if none): doubling, then 60 bisection steps, rounded down (so ``reach`` of the result is within
    `distance`)."""
    if reach(0.0) > distance:
        return 0.0
    lo, hi = 0.0, 1.0
    while reach(hi) <= distance:
        lo, hi = hi, 2.0 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if reach(mid) <= distance else (lo, mid)
    return lo


class _TabledPlan:
    """What :class:`JerkPlan` and :class:`flocking._backup.StopPlan` share: the lines above their
    :meth:`clear` tables. A subclass sets ``_tables`` and ``_lines`` (dicts keyed by ``static``) and
    defines ``clear(closing, top, *, static=False)``, which fills ``_tables``."""

    _tables: dict[bool, FloatArray]
    _lines: dict[bool, tuple[FloatArray, FloatArray]]

    def clear_lines(self, *, static: bool = False) -> tuple[FloatArray, FloatArray]:
        """Lines above :meth:`clear`, one per column of its table (:func:`flocking._braking.clear_lines`):
        ``intercept[l] + slope[l] * C >= clear(C, T)`` for ``0 <= C <= 256`` and the ``T`` of column ``l``
        (:func:`flocking._braking.table_column`); cached."""
        if static not in self._lines:
            self.clear(np.zeros(0), np.zeros(0), static=static)  # makes the table
            self._lines[static] = clear_lines(self._tables[static])
        return self._lines[static]


class JerkPlan(_TabledPlan):
    """The braking plan of agents with acceleration bound `a_max` and jerk bound `jerk` (steps of `dt`):
    hold level ``beta = share * brake`` (``brake`` slightly below `a_max`), ramp ``delta = 0.99 rho jerk
    dt * disk`` per step with ``rho`` from :func:`backup_rate` (``disk`` the QP's jerk disk as a fraction).
    """

    def __init__(self, a_max: float, jerk: float, dt: float, *, brake: float, share: float, disk: float):
        self.a_max, self.dt = a_max, dt
        self.beta = share * brake
        self.top = jerk * dt  # how far a contribution can rise in one step
        self.delta = 0.99 * backup_rate(self.beta, a_max * disk) * jerk * dt * disk
        #: what the plan's bounds depend on (a cache built with another key is not reused)
        self.key = ("pair", a_max, dt, self.top, self.beta, self.delta)
        self._inverse: dict[tuple[float, float, bool], float] = {}
        self._tables: dict[bool, FloatArray] = {}
        self._lines: dict[bool, tuple[FloatArray, FloatArray]] = {}

    def _deltas(self, m: int, static: bool) -> tuple[FloatArray, FloatArray]:
        return np.full(m, self.delta), np.full(m, 0.0 if static else self.delta)

    def barrier(
        self, s: FloatArray, c: FloatArray, alpha_i: FloatArray, alpha_j: FloatArray, *, static: bool = False
    ) -> FloatArray:
        """``h = s - D`` of (m,) rows (`static`: the partner is a zone, `alpha_j` = 0)."""
        di, dj = self._deltas(len(s), static)
        return s - plan_distance(c, alpha_i, alpha_j, di, dj, self.beta, self.dt)

    def rows(
        self,
        s: FloatArray,
        c: FloatArray,
        alpha_i: FloatArray,
        alpha_j: FloatArray,
        *,
        static: bool = False,
        own: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_]]:
        """:func:`row_bounds` of (m,) rows, each agent reaching at most ``min(a_max, alpha + jerk dt)``
        (`own`, agent ``i``'s part of the closing speed, is not needed: the plans depend on the
        contributions only)."""
        di, dj = self._deltas(len(s), static)
        top_i = np.minimum(self.a_max, alpha_i + self.top)
        top_j = np.zeros_like(alpha_j) if static else np.minimum(self.a_max, alpha_j + self.top)
        return row_bounds(s, c, alpha_i, alpha_j, top_i, top_j, di, dj, self.beta, self.dt)

    def reach(
        self, closing: float, protected: float, *, static: bool = False, top: float | None = None
    ) -> float:
        """Distance beyond which a row cannot bind in the step when the closing speed after the step is at
        most `closing` and every contribution after it at most `top` (default ``a_max``): ``protected +
        dt closing + D(closing, top, top)``."""
        top = self.a_max if top is None else min(top, self.a_max)
        one = np.ones(1)
        partner = 0.0 if static else top
        d = plan_distance(
            one * closing, one * top, one * partner, *self._deltas(1, static), self.beta, self.dt
        )
        return protected + self.dt * closing + float(d[0])

    def clear(self, closing: FloatArray, top: FloatArray, *, static: bool = False) -> FloatArray:
        """A distance beyond which (gap without the protected radius) rows cannot bind in the step, for
        (m,) rows whose closing speed after the step is at most `closing` and whose contributions after
        it are at most `top` each: ``dt C + D(C, T, T)`` read from a table at the grid point above
        (``C``, ``T``) (``D`` grows with both; ``inf`` beyond the table's closing speeds).

        Time complexity: O(m) (the table, once: O(1) plan evaluations of ``1025 x 33`` rows).
        """

        def exact(cc: FloatArray, tt: FloatArray) -> FloatArray:
            partner = np.zeros_like(tt) if static else tt
            di, dj = self._deltas(len(cc), static)
            return self.dt * cc + plan_distance(cc, tt, partner, di, dj, self.beta, self.dt)

        return tabled_clear(self._tables, static, exact, closing, top, self.a_max)

    def closing_within(self, distance: float, protected: float) -> float:
        """The largest closing speed whose pair :meth:`reach` is at most `distance` (0 if none), by
        bisection (cached)."""
        key = (distance, protected, False)
        if key not in self._inverse:
            self._inverse[key] = largest_within(lambda c: self.reach(c, protected), distance)
        return self._inverse[key]
