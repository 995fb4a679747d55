"""The safety filter's pair rows (private; a base of :class:`flocking.safety.SafetyFilter`).

The braking-barrier rows of agent pairs, without a jerk bound (the discrete-time barrier) and with one
(:mod:`flocking._braking`), the far pairs that can bind beyond the flocking range, and the right-hand
tie-break; the argument is in the docstring of :mod:`flocking.safety`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ._backup import StopPlan
from ._braking import JerkPlan, table_column
from ._farpairs import FarList, jerk_far_pairs, moved_rows
from ._pieces import ZonePieces
from ._qp import _clip, _norms
from .errors import InvalidParameterError
from .neighbours import select_neighbours
from .params import Params
from .sim import Observations

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

__all__: list[str] = []  # private: used by flocking.safety

_BRAKE = 1.0 - 1e-3  # braking capability assumed by the barrier, as a fraction of max_accel
_DISK = 1.0 - 1e-9  # radius of the QP's acceleration disk, as a fraction of max_accel
_HEAD_ON = math.cos(math.radians(15.0))


def _closing_bound(gap: FloatArray, brake: float, dt: float) -> FloatArray:
    """``c*``: the root of ``c^2 / (2 brake) + dt c = gap`` (0 where ``gap <= 0``), computed stably."""
    gap = np.maximum(gap, 0.0)
    return 2.0 * gap / (dt + np.sqrt(dt * dt + 2.0 * gap / brake))


def _reach(closing: float, protected: float, brake: float, dt: float) -> float:
    """Distance beyond which a constraint of braking capability `brake` cannot bind within a step at a
    closing speed of at most `closing` (after the step)."""
    return protected + closing * closing / (2.0 * brake) + dt * closing


_CHUNK = 32768  # rows of _PairRows._surely_clear's test at a time


def _clear_rows(
    i: IntArray,
    j: IntArray,
    dq: FloatArray,
    dp: FloatArray,
    column: IntArray,
    base: FloatArray,
    slope: FloatArray,
    cap: float,
) -> NDArray[np.bool_]:
    """:meth:`_PairRows._surely_clear`'s test of rows ``(i, j)`` with relative positions and velocities
    `dq`, `dp` (m, dim), the agents' table columns, and each column's line ``base + slope * C`` (slacks
    included): ``dist >= base_l + slope_l C`` with ``C = max(-(dq . dp) / dist, 0) + 1e-9 (1 + |dp|^2)
    <= cap``; in place, a coordinate at a time (the temporaries are as long as the rows)."""
    lane = np.maximum(column[i], column[j])
    dq, dp = dq.T, dp.T
    dist, closing, speed = dq[0] * dq[0], dq[0] * dp[0], dp[0] * dp[0]
    for k in range(1, len(dq)):
        dist += dq[k] * dq[k]
        closing += dq[k] * dp[k]  # (q_j - q_i) . (v_j - v_i) = dq . dv
        speed += dp[k] * dp[k]
    np.sqrt(dist, out=dist)
    with np.errstate(divide="ignore", invalid="ignore"):  # coincident agents: nan, not clear
        np.divide(closing, dist, out=closing)
    np.negative(closing, out=closing)
    np.maximum(closing, 0.0, out=closing)
    speed += 1.0
    speed *= 1e-9
    closing += speed
    reach = slope[lane]
    reach *= closing
    reach += base[lane]
    clear = dist >= reach
    clear &= closing <= cap
    return clear


class _PairRows:
    """The limits, braking plans and pair rows of a :class:`~flocking.safety.SafetyFilter` (whose
    ``__init__`` sets the attributes used here)."""

    share: float
    bias: float
    position_error: float
    velocity_error: float
    protected_radius: float
    _ds: float
    _plans: tuple[tuple[float | None, ...], JerkPlan | StopPlan] | None
    backup: str
    _memory: tuple[int, NDArray[np.int64], FloatArray] | None
    _far: FarList | None = None  # the far pairs' Verlet list (flocking._farpairs)
    _zone_memory: tuple[int, NDArray[np.int64], FloatArray] | None
    _pieces: ZonePieces | None
    _predicted: FloatArray | None
    _ids: NDArray[np.int64] | None

    @staticmethod
    def _limits(params: Params) -> tuple[float, float, float]:
        a_max = params.max_accel
        if not math.isfinite(a_max):
            raise InvalidParameterError(
                f"A SafetyFilter needs a finite `max_accel` in `params`, but found {a_max!r}."
            )
        return a_max, _BRAKE * a_max, _DISK * a_max

    @staticmethod
    def _ramp(params: Params) -> tuple[float, float]:
        """``(T, E)`` of the jerk bound (module docstring): the time ``2 a_max / max_jerk`` to reverse an
        acceleration, and the extra distance ``(2/3) a_max^3 / max_jerk^2`` one agent covers while it does
        (0 and 0 without a jerk bound)."""
        jerk = params.max_jerk
        if not math.isfinite(jerk):
            return 0.0, 0.0
        a_max = params.max_accel
        return 2.0 * a_max / jerk, (2.0 / 3.0) * a_max**3 / jerk**2

    @staticmethod
    def _applied(nominal: FloatArray, previous: FloatArray, params: Params) -> FloatArray:
        """What :func:`~flocking.actuate` makes of the accelerations `nominal` (before its speed clip):
        clipped to ``max_accel``, then (with a jerk bound) moved from `previous` by at most
        ``max_jerk dt`` and clipped again."""
        a = _clip(nominal, params.max_accel)
        if math.isfinite(params.max_jerk):
            a = _clip(previous + _clip(a - previous, params.max_jerk * params.dt), params.max_accel)
        return a

    def _pair_rows(
        self, o: Observations, params: Params
    ) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray, int, bool]:
        """Rows ``g . a_agent <= b`` of the pair constraints that can bind (``b < max_accel``) or take part in
        the tie-break: (agent, g, b, relative velocity and distance for the tie-break, number of rows
        outside the safe set, whether the sensors fall short of the distance the guarantee needs).

        The pairs are those within ``min(sensor_range, Ds + (c + A dt)^2 / (2A) + dt c)`` with ``c = 2 (w +
        a_max dt)`` and ``w`` the largest deviation of an agent's velocity from the mean velocity: a bound on
        any relative speed after the step, so that farther pairs cannot bind (and flocks flying together
        need not look far)."""
        if math.isfinite(params.max_jerk):
            return self._jerk_pair_rows(o, params)
        a_max, brake, _ = self._limits(params)
        q, v = o.positions, o.velocities
        n, dim = q.shape
        big = 2.0 * brake * self.share
        ramp, extra = self._ramp(params)
        ds, horizon = self._ds + 2.0 * extra, params.dt + ramp
        spread = float(_norms(v - v.mean(axis=0)).max()) if n else 0.0
        need = _reach(2.0 * (spread + a_max * params.dt), ds, big, horizon)
        radius = min(params.sensor_range, need)
        short = params.sensor_range < need
        # what the autopilot's sensors report (noisy ones report both directions)
        i, j = o.i, o.j
        dq = [-o.dq[:, d] for d in range(dim)]
        dv = [-o.dp[:, d] for d in range(dim)]
        if o.mutual and radius > params.selection_radius:  # and the farther pairs that could bind
            fi, fj = self._far_pairs(o, params, radius, big)
            i, j = np.concatenate([i, fi]), np.concatenate([j, fj])
            dq = [np.concatenate([x, q[fi, d] - q[fj, d]]) for d, x in enumerate(dq)]
            dv = [np.concatenate([x, v[fi, d] - v[fj, d]]) for d, x in enumerate(dv)]
        dist = np.sqrt(sum(x * x for x in dq))
        safe_dist = np.where(dist > 0.0, dist, 1.0)
        c = -sum(x * y for x, y in zip(dq, dv, strict=True)) / safe_dist + self.velocity_error
        gap = dist - ds
        b = (_closing_bound(gap, big, horizon) - c) / (2.0 * params.dt)
        assert params.r is not None
        slow = _norms(v) < a_max * 1.0
        keep = (b < a_max) | ((dist < params.r) & (slow[i] | slow[j]))
        closing = np.maximum(c, 0.0)
        outside = gap < closing**2 / (2.0 * big) + ramp * closing - 1e-9 * max(1.0, self.protected_radius)
        n_outside = int(outside.sum()) * (2 if o.mutual else 1)
        rows = np.flatnonzero(keep)
        i, j, dist, b = i[rows], j[rows], dist[rows], b[rows]
        unit = np.column_stack([x[rows] for x in dq]) / np.where(dist > 0.0, dist, 1.0)[:, None]
        unit[dist == 0.0] = np.eye(dim)[0]  # coincident: any direction, deterministically
        rel = np.column_stack([x[rows] for x in dv])
        if o.mutual:  # the reverse observation of each pair
            i = np.concatenate([i, j])
            unit, rel = np.concatenate([unit, -unit]), np.concatenate([rel, -rel])
            b, dist = np.concatenate([b, b]), np.concatenate([dist, dist])
        return i, -unit, b, rel, dist, n_outside, short

    def _plan(self, params: Params) -> JerkPlan | StopPlan:
        """The jerk-limited plan of `params` (cached): the common stop backup
        (:class:`~flocking._backup.StopPlan`) with ``backup="stop"``, or with ``"auto"`` and a finite
        ``max_speed``; the per-pair braking plans (:class:`~flocking._braking.JerkPlan`) otherwise.

        Raises
        ------
        InvalidParameterError
            With ``backup="stop"`` and an infinite ``params.max_speed``, or bounds no stop backup can keep.
        """
        stop = self.backup == "stop" or (self.backup == "auto" and math.isfinite(params.max_speed))
        key = (params.max_accel, params.max_jerk, params.dt, params.max_speed if stop else None)
        if self._plans is None or self._plans[0] != key:
            self._plans = (key, self._new_plan(params, stop))
        return self._plans[1]

    def _new_plan(self, params: Params, stop: bool) -> JerkPlan | StopPlan:
        a_max, brake, _ = self._limits(params)
        if not stop:
            return JerkPlan(a_max, params.max_jerk, params.dt, brake=brake, share=self.share, disk=_DISK)
        if not math.isfinite(params.max_speed):
            raise InvalidParameterError(
                f"`backup='stop'` needs a finite `max_speed` in `params`, but found {params.max_speed!r}."
            )
        try:
            return StopPlan(a_max, params.max_jerk, params.dt, params.max_speed)
        except ValueError as err:
            raise InvalidParameterError(f"{err}; use `backup='pair'`.") from err

    def _jerk_pair_rows(
        self, o: Observations, params: Params, *, shortcut: bool = True
    ) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray, int, bool]:
        """:meth:`_pair_rows` with a jerk bound: the rows of the jerk-limited braking barrier (module
        docstring) along each pair's certified direction, the better of the current one and the one used
        in the last step.

        With `shortcut` the observed pairs that :meth:`_surely_clear` finds clear are left out before
        anything else is computed for them: the table test below would find each of them free, so the
        result is the same bit for bit (``shortcut=False`` is the plain computation, for tests)."""
        a_max, _, _ = self._limits(params)
        plan = self._plan(params)
        q, v = o.positions, o.velocities
        n, dim = q.shape
        acc = np.zeros((n, dim)) if o.accelerations is None else o.accelerations
        ds = self._ds
        w = _norms(v - v.mean(axis=0)) if n else np.zeros(0)  # each agent's deviation from the mean
        spread = float(w.max()) if n else 0.0
        an = _norms(acc)
        top = (float(an.max()) if n else 0.0) + params.max_jerk * params.dt
        need = plan.reach(2.0 * (spread + a_max * params.dt), ds, top=top)
        radius = min(params.sensor_range, need)
        short = params.sensor_range < need
        assert params.r is not None
        slow = _norms(v) < a_max * 1.0
        look: IntArray | slice = slice(None)  # the observed rows computed
        if shortcut:
            clear = self._surely_clear(o, plan, params, an)
            if clear is not None:
                if slow.any():  # rows of slow agents are kept near each other even when free
                    clear &= ~(slow[o.i] | slow[o.j])
                look = np.flatnonzero(~clear)
        i, j = o.i[look], o.j[look]
        dq, dv = -o.dq[look], -o.dp[look]  # q_i - q_j, v_i - v_j as agent i measures them
        observed = len(i)
        if radius > params.selection_radius:
            fi, fj = self._jerk_far_pairs(o, params, plan, radius, top, w)
            if not o.mutual:  # each agent's own row (from the broadcast states, see Sensor errors)
                fi, fj = np.concatenate([fi, fj]), np.concatenate([fj, fi])
            i, j = np.concatenate([i, fi]), np.concatenate([j, fj])
            dq = np.concatenate([dq, q[fi] - q[fj]])
            dv = np.concatenate([dv, v[fi] - v[fj]])
        dist = _norms(dq)
        unit = dq / np.where(dist > 0.0, dist, 1.0)[:, None]
        unit[dist == 0.0] = np.eye(dim)[0]  # coincident: any direction, deterministically
        keys = i.astype(np.int64) * n + j
        # rows that cannot bind whatever either agent does in the step, from a table (most of a flock)
        pair_top = np.minimum(np.maximum(an[i], an[j]) + params.max_jerk * params.dt, a_max)
        c = -np.einsum("md,md->m", unit, dv) + self.velocity_error
        noisy = observed if not o.mutual else 0  # rows measured by each agent on its own
        gap_error, closing_error = self._direction_error(dist[:noisy], dv[:noisy], a_max, params.dt, len(i))
        c = c + closing_error
        free = dist - ds - gap_error >= plan.clear(c + 2.0 * params.dt * pair_top, pair_top)
        near = np.flatnonzero(~free)
        d = unit
        b_i, b_j = np.full(len(i), np.inf), np.full(len(i), np.inf)
        outside = np.zeros(len(i), dtype=bool)
        if len(near):
            d = unit.copy()
            dn, vn, ai, aj = unit[near], dv[near], acc[i[near]], acc[j[near]]
            h = self._jerk_pair_barrier(plan, dn, dq[near], vn, ai, aj)
            mem = self._memory
            if mem is not None and mem[0] == n and len(mem[1]):
                at = np.minimum(np.searchsorted(mem[1], keys[near]), len(mem[1]) - 1)
                hit = np.flatnonzero(mem[1][at] == keys[near])
                if len(hit):
                    old = mem[2][at[hit]]
                    h_old = self._jerk_pair_barrier(plan, old, dq[near[hit]], vn[hit], ai[hit], aj[hit])
                    better = h_old > h[hit]
                    dn = dn.copy()
                    dn[hit[better]] = old[better]
            d[near] = dn
            s = np.einsum("md,md->m", dn, dq[near]) - ds - gap_error[near]
            cn = -np.einsum("md,md->m", dn, vn) + self.velocity_error + closing_error[near]
            alpha_i = -np.einsum("md,md->m", dn, ai)
            alpha_j = np.einsum("md,md->m", dn, aj)
            own = -np.einsum("md,md->m", dn, v[i[near]])  # agent i's part of the closing speed
            bi, bj, out, fr = plan.rows(s, cn, alpha_i, alpha_j, own=own)
            b_i[near] = np.where(fr, np.inf, bi)
            b_j[near] = np.where(fr, np.inf, bj)
            outside[near] = out
            free[near] = fr
        keep = ~free | ((dist < params.r) & (slow[i] | slow[j]))
        n_outside = int(outside.sum()) * (2 if o.mutual else 1)
        near_i, near_j, near_d = i[near], j[near], d[near]
        rows = np.flatnonzero(keep)  # the kept pairs, taken before the rows are made (most are free)
        i, j, d, b_i, b_j, dv, dist = i[rows], j[rows], d[rows], b_i[rows], b_j[rows], dv[rows], dist[rows]
        if o.mutual:  # both observations of each pair, and the directions to remember
            agent = np.concatenate([i, j])
            g = np.concatenate([-d, d])
            b = np.concatenate([b_i, b_j])
            rel, dd = np.concatenate([dv, -dv]), np.concatenate([dist, dist])
            all_keys = np.concatenate([keys[near], near_j.astype(np.int64) * n + near_i])
            all_dirs = np.concatenate([near_d, -near_d])
        else:
            agent, g, b, rel, dd = i, -d, b_i, dv, dist
            all_keys, all_dirs = keys[near], near_d
        # remembered: the rows that could bind (the others are certified along the current direction
        # after any step)
        order = np.argsort(all_keys, kind="stable")
        self._memory = (n, all_keys[order], all_dirs[order])
        return agent, g, b, rel, dd, n_outside, short

    def _surely_clear(
        self, o: Observations, plan: JerkPlan | StopPlan, params: Params, accel_norms: FloatArray
    ) -> NDArray[np.bool_] | None:
        """The observed rows ``(o.i, o.j)`` that the table test of :meth:`_jerk_pair_rows` would find free,
        by a test that needs neither their unit directions nor the table (``None`` where the shortcut does
        not apply: with a `position_error` the rows' gaps carry the direction errors).

        That test frees a row when ``dist - Ds >= clear(c + e_v + 2 dt T, T)`` with ``c = -u . dv`` its
        closing speed along the unit direction ``u``, ``T = max(T_i, T_j)``, ``T_k = min(|a_k| + J dt,
        a_max)`` (the same floats) and ``clear`` read from the table column ``l = max(l_i, l_j)`` of
        ``T`` (monotone). Above that column's line (:meth:`~flocking._backup.StopPlan.clear_lines`), with
        ``T <= l a_max / 32`` and ``C = max(-(dq . dv) / dist, 0) + 1e-9 (1 + |dv|^2)`` (the second term
        exceeds twice ``1e-9 |dv|``, far more than the few ulps of ``|dv|`` by which the two ways of
        computing ``c`` can differ)::

            dist >= (Ds + I_l + S_l (C + e_v + 2 dt l a_max / 32)) (1 + 1e-9)

        implies it for closing speeds within the table (``C + e_v + 2 dt a_max <= 255``); the relative
        1e-9 covers the rounding of the distances and lines. Computed a coordinate at a time: no (m, dim)
        temporaries.

        Time complexity: O(m) for m observed rows.
        """
        if self.position_error != 0.0 or not len(o.i):
            return None
        a_max, dt = plan.a_max, params.dt
        intercept, slope = plan.clear_lines()
        column = table_column(np.minimum(accel_norms + params.max_jerk * dt, a_max), a_max)
        tops = np.arange(len(intercept)) * (a_max / (len(intercept) - 1))  # the largest T of each column
        base = (self._ds + intercept + slope * (self.velocity_error + 2.0 * dt * tops)) * (1.0 + 1e-9)
        slope = slope * (1.0 + 1e-9)
        cap = 255.0 - self.velocity_error - 2.0 * dt * a_max
        clear = np.empty(len(o.i), dtype=bool)
        for start in range(0, len(o.i), _CHUNK):  # in chunks that stay in the cache
            rows = slice(start, start + _CHUNK)
            clear[rows] = _clear_rows(o.i[rows], o.j[rows], o.dq[rows], o.dp[rows], column, base, slope, cap)
        return clear

    def _direction_error(
        self, dist: FloatArray, dv: FloatArray, a_max: float, dt: float, rows: int
    ) -> tuple[FloatArray, FloatArray]:
        """What the two agents of a noisy pair can disagree on by measuring its direction each on its own
        (module docstring, "Sensor errors"), for the measured distances and relative velocities of the
        first rows, zero for the other `rows`: the gap ``(rho + e_p) (1 - cos phi)`` and the closing speed
        ``theta (|w| + e_v) + 2 theta a_max dt``, with ``phi = asin(e_p / (rho - e_p))`` (``pi`` where
        ``rho <= 2 e_p``) and ``theta = 2 phi``."""
        gap, closing = np.zeros(rows), np.zeros(rows)
        e_p = self.position_error
        if e_p == 0.0 or not len(dist):
            return gap, closing
        low = dist - e_p
        with np.errstate(divide="ignore", invalid="ignore"):
            phi = np.where(low > e_p, np.arcsin(np.minimum(e_p / low, 1.0)), math.pi)
        theta = np.minimum(2.0 * phi, math.pi)
        gap[: len(dist)] = (dist + e_p) * (1.0 - np.cos(phi))
        closing[: len(dist)] = theta * (_norms(dv) + self.velocity_error + 2.0 * a_max * dt)
        return gap, closing

    def _jerk_far_pairs(
        self,
        o: Observations,
        params: Params,
        plan: JerkPlan | StopPlan,
        radius: float,
        top: float,
        deviations: FloatArray | None = None,
    ) -> tuple[IntArray, IntArray]:
        """:meth:`_far_pairs` with a jerk bound: each unordered pair farther than the selection radius
        that can bind, from the Verlet list the filter keeps (:func:`flocking._farpairs.jerk_far_pairs`).

        Time complexity: O(n + c) for c listed pairs, O(n log n + c) when the list is rebuilt.
        """
        self._far, f, j = jerk_far_pairs(
            self._far,
            o.positions,
            o.velocities,
            o.accelerations,
            plan=plan,
            protected=self._ds,
            low=params.selection_radius,
            radius=radius,
            sensor_range=params.sensor_range,
            dt=params.dt,
            max_jerk=params.max_jerk,
            velocity_error=self.velocity_error,
            ids=o.ids,
            deviations=deviations,
        )
        return f, j

    def _jerk_pair_barrier(
        self,
        plan: JerkPlan | StopPlan,
        d: FloatArray,
        dq: FloatArray,
        dv: FloatArray,
        a_i: FloatArray,
        a_j: FloatArray,
    ) -> FloatArray:
        """The barrier ``h`` (without the protected radius) of pairs along the directions `d`."""
        s = np.einsum("md,md->m", d, dq)
        c = -np.einsum("md,md->m", d, dv) + self.velocity_error
        return plan.barrier(s, c, -np.einsum("md,md->m", d, a_i), np.einsum("md,md->m", d, a_j))

    def _far_pairs(
        self, o: Observations, params: Params, radius: float, big: float
    ) -> tuple[IntArray, IntArray]:
        """The unordered pairs farther than the selection radius (whose pairs are observed) and within
        `radius` that could bind: those of the agents whose velocity deviates from the mean by more than
        ``w0``, half the
        relative speed that a pair at the selection radius needs to bind (a pair farther away can only bind
        if one of its agents deviates that much), found among the agents in a slab around each.

        Time complexity: O(n log n + c) for c candidates in the slabs.
        """
        q, v = o.positions, o.velocities
        a_max, dt = params.max_accel, params.dt
        sel = params.selection_radius
        if math.isfinite(params.max_jerk):
            w0 = 0.5 * self._plan(params).closing_within(sel, self._ds) - a_max * dt
        else:
            gap = np.float64(sel - self._ds)
            w0 = 0.5 * (float(_closing_bound(gap, big, dt)) - 2.0 * a_max * dt)
        fast = np.flatnonzero(_norms(v - v.mean(axis=0)) > w0)
        if w0 <= 0.0 or 4 * len(fast) > len(q):
            i, j = select_neighbours(q, radius)
            far = _norms(q[i] - q[j]) > sel
            return i[far], j[far]
        if not len(fast):
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        # candidates in the slab |x - x_f| <= radius of each fast agent, from the agents sorted by x
        order = np.argsort(q[:, 0], kind="stable")
        xs = q[order, 0]
        lo = np.searchsorted(xs, q[fast, 0] - radius, side="left")
        hi = np.searchsorted(xs, q[fast, 0] + radius, side="right")
        counts = hi - lo
        f = np.repeat(fast, counts)
        j = order[np.repeat(lo - np.cumsum(counts) + counts, counts) + np.arange(int(counts.sum()))]
        d = _norms(q[f] - q[j])
        inside = d <= radius
        f, j, d = f[inside], j[inside], d[inside]
        is_fast = np.zeros(len(q), dtype=bool)
        is_fast[fast] = True
        extra = (d > sel) & (~is_fast[j] | (f < j))  # not observed, each pair once
        return f[extra], j[extra]

    def _remap_memory(self, q: FloatArray, ids: NDArray[np.integer] | None = None) -> None:
        """Carry the remembered pair and zone directions over a change of the agents' rows (agents that
        arrived are removed from the state, which shifts the rows, and :func:`flocking.simulate` re-orders
        large flocks spatially every ``resort_every`` steps). With the agents' `ids`
        (:attr:`Observations.ids`, set by :func:`flocking.sim.sense`) in this step and the last, each
        current row is matched to the last step's row of the same id. Without them, it is matched to the
        row whose position this filter predicted for it after the last step (to 1e-9 of the scale), and
        rows are taken as unchanged while their number is (a re-ordering then loses the memory, which is
        still safe: a remembered direction is used only where it gives a larger barrier). The entries of
        agents that left are dropped. A pair's remembered direction is what keeps its barrier ``h >= 0``
        from one step to the next (flocking._braking, flocking._backup), so losing it would let a pair
        that the filter kept safe be judged along a worse direction.

        Time complexity: O(n log n + m) for m remembered entries.
        """
        old_ids = self._ids
        self._ids = None if ids is None else np.array(ids, dtype=np.int64)
        old = self._predicted
        if old is None:
            return
        if ids is not None and old_ids is not None and len(old_ids) == len(old):
            if len(old_ids) == len(q) and np.array_equal(old_ids, ids):
                return
            self._predicted = None
            new_of_old = moved_rows(old_ids, np.asarray(ids)).astype(np.int64)
        else:
            if len(old) == len(q):
                return
            self._predicted = None
            tol = 1e-9 * (1.0 + float(np.abs(old).max(initial=0.0)))
            new_of_old = np.full(len(old), -1, dtype=np.int64)
            if len(q) and len(old):
                dist, at = cKDTree(old).query(q, distance_upper_bound=tol)
                hit = np.isfinite(dist)
                new_of_old[at[hit]] = np.flatnonzero(hit)
        n_old, n_new = len(old), len(q)
        mem = self._memory
        if mem is not None and mem[0] == n_old:
            i, j = new_of_old[mem[1] // n_old], new_of_old[mem[1] % n_old]
            ok = (i >= 0) & (j >= 0)
            keys = i[ok] * n_new + j[ok]
            order = np.argsort(keys, kind="stable")
            self._memory = (n_new, keys[order], mem[2][ok][order])
        else:
            self._memory = None
        zmem, pieces = self._zone_memory, self._pieces
        if zmem is not None and zmem[0] == n_old and pieces is not None:
            agent = new_of_old[zmem[1] // pieces.n_pieces]
            ok = agent >= 0
            keys = agent[ok] * pieces.n_pieces + zmem[1][ok] % pieces.n_pieces
            order = np.argsort(keys, kind="stable")
            self._zone_memory = (n_new, keys[order], zmem[2][ok][order])
        else:
            self._zone_memory = None

    def _tie_break(
        self,
        o: Observations,
        params: Params,
        a0: FloatArray,
        agent: IntArray,
        towards: FloatArray,
        violated: NDArray[np.bool_],
        dv: FloatArray,
        dist: FloatArray,
    ) -> FloatArray:
        """The right-hand bias (n, dim) of the nominal accelerations, from the pair rows (`towards` is the
        unit vector to the neighbour): where the constraint is violated and the approach (relative
        velocity, or the nominal when at relative rest) is within 15 degrees of head-on, or where a slow
        agent (speed below ``max_accel`` times 1 s) has its goal beyond a neighbour within the flocking
        range ``r`` within 15 degrees (the flocking potential's own head-on equilibrium)."""
        n, dim = a0.shape
        push = np.zeros((n, dim))
        if self.bias == 0.0 or not len(agent) or dim < 2:
            return push
        a_max = params.max_accel
        speed = _norms(dv)
        ref = np.where((speed > 1e-9 * max(1.0, a_max))[:, None], dv, a0[agent])
        refn = _norms(ref)
        cos = np.divide(np.einsum("md,md->m", ref, towards), refn, out=np.zeros(len(agent)), where=refn > 0)
        active = violated & (cos > _HEAD_ON)
        goal = o.targets[agent] - o.positions[agent]
        goal_dist = _norms(goal)
        cos_goal = np.divide(
            np.einsum("md,md->m", goal, towards), goal_dist, out=np.zeros(len(agent)), where=goal_dist > 0
        )
        assert params.r is not None
        slow = _norms(o.velocities[agent]) < a_max * 1.0
        stuck = slow & (dist < params.r) & (goal_dist > dist) & (cos_goal > _HEAD_ON)
        rows = np.flatnonzero(active | stuck)
        if not len(rows):
            return push
        t = towards[rows]
        right = np.zeros_like(t)
        right[:, 0], right[:, 1] = t[:, 1], -t[:, 0]
        rn = _norms(right)
        vertical = rn == 0.0
        right[vertical, 0], rn[vertical] = 1.0, 1.0
        right /= rn[:, None]
        for d in range(dim):
            push[:, d] = np.bincount(agent[rows], weights=right[:, d], minlength=n)
        return _clip(push * (self.bias * a_max), self.bias * a_max)
