"""The safety filter's zone rows (private; a base of :class:`flocking.safety.SafetyFilter`).

Rows that keep each agent out of the zones' margins: convex zones as one row, non-convex ones through
their convex pieces (:mod:`flocking._pieces`) with one common direction where it certifies all of an
agent's rows; the argument is in the docstring of :mod:`flocking.safety`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ._pairrows import _closing_bound, _PairRows, _reach
from ._pieces import ZonePieces
from ._qp import _norms
from .obstacles import Obstacles
from .params import Params

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

__all__: list[str] = []  # private: used by flocking.safety


class _ZoneRows(_PairRows):
    """The zone rows of a :class:`~flocking.safety.SafetyFilter` (whose ``__init__`` sets the attributes
    used here)."""

    obstacles: Obstacles | None
    zone_margin: float
    _margin: float
    _pieces: ZonePieces | None
    _zone_memory: tuple[int, NDArray[np.int64], FloatArray] | None

    def _zone_rows(
        self, q: FloatArray, v: FloatArray, params: Params, vmax: float, acc: FloatArray | None = None
    ) -> tuple[IntArray, FloatArray, FloatArray, NDArray[np.bool_]]:
        """Rows of the zone constraints, one per (agent, zone) whose boundary is closer than the distance
        needed, from the nearest boundary point (:meth:`Obstacles.nearest`); agents inside a zone are
        outside the safe set. With a jerk bound, the rows of the jerk-limited braking barrier from the
        last accelerations `acc` (zero if ``None``)."""
        obs = self.obstacles
        dim = q.shape[1]
        if obs is None or len(q) == 0:
            return np.zeros(0, dtype=np.intp), np.zeros((0, dim)), np.zeros(0), np.zeros(0, dtype=bool)
        a_max, brake, _ = self._limits(params)
        if math.isfinite(params.max_jerk):
            return self._jerk_zone_rows(q, v, params, vmax, np.zeros_like(q) if acc is None else acc)
        ramp, extra = self._ramp(params)
        margin, horizon = self._margin + extra, params.dt + ramp
        within = _reach(vmax + a_max * params.dt, margin, brake, horizon)
        found = obs.nearest(q, within=within)
        walls, normal, wall_dist = self._facing_walls(q, within)
        agent = np.concatenate([found.agent, walls])
        n = np.zeros((len(agent), dim))
        n[:, :2] = np.concatenate([found.outward, normal])
        dist = np.concatenate([found.distance, wall_dist])
        inside = np.concatenate([found.inside, np.zeros(len(walls), dtype=bool)])
        c = -np.einsum("md,md->m", n, v[agent])
        gap = np.where(inside, -dist, dist) - margin
        closing = np.maximum(c, 0.0)
        outside = gap < closing**2 / (2.0 * brake) + ramp * closing - 1e-9 * max(1.0, self.zone_margin)
        b = (_closing_bound(gap, brake, horizon) - c) / params.dt
        return agent, -n, b, outside

    def _jerk_zone_rows(
        self, q: FloatArray, v: FloatArray, params: Params, vmax: float, acc: FloatArray
    ) -> tuple[IntArray, FloatArray, FloatArray, NDArray[np.bool_]]:
        """:meth:`_zone_rows` with a jerk bound: the agent takes the whole row of the braking barrier."""
        obs = self.obstacles
        assert obs is not None
        dim = q.shape[1]
        plan = self._plan(params)
        margin = self._margin
        if self._pieces is None:
            self._pieces = ZonePieces(obs.rings)
        pieces = self._pieces
        top = (float(_norms(acc).max()) if len(q) else 0.0) + params.max_jerk * params.dt
        within = plan.reach(vmax + params.max_accel * params.dt, margin, static=True, top=top)
        point, edge, foot, dist, _, _ = pieces.zoneset.edges_near(q[:, :2], within=within)
        piece = pieces.edge_piece[edge]
        keys = point.astype(np.int64) * pieces.n_pieces + piece
        # one row per (agent, piece), from the piece's nearest edge
        order = np.lexsort((dist, keys))
        first = np.ones(len(order), dtype=bool)
        first[1:] = keys[order][1:] != keys[order][:-1]
        pick = order[first]
        agent, piece, keys, foot, dist = point[pick], piece[pick], keys[pick], foot[pick], dist[pick]
        q2, v2, a2 = q[agent, :2], v[agent, :2], acc[agent, :2]
        # candidate directions: from the nearest point (the best separating line), and the last one used
        away = q2 - foot
        m = np.divide(away, dist[:, None], out=np.zeros_like(away), where=dist[:, None] > 0.0)
        m[dist == 0.0] = np.array([1.0, 0.0])

        def gap(m: FloatArray, r: IntArray) -> tuple[FloatArray, FloatArray, FloatArray]:
            """(s, c, alpha) of the rows `r` along the directions `m`."""
            s = np.einsum("rd,rd->r", m, q2[r]) - pieces.support(piece[r], m) - margin
            c = -np.einsum("rd,rd->r", m, v2[r]) + self.velocity_error
            return s, c, -np.einsum("rd,rd->r", m, a2[r])

        def barrier(m: FloatArray, r: IntArray) -> FloatArray:
            s, c, alpha = gap(m, r)
            return plan.barrier(s, c, alpha, np.zeros_like(alpha), static=True)

        # one direction for all the rows of an agent cannot squeeze it (the plan of every row is then the
        # same command): braking along the velocity (the walls of a notch ahead) or the mean of the
        # nearest directions, where it certifies every row of the agent; otherwise each row's best
        if len(agent):
            m[:] = self._common_directions(agent, m, v2, dist, len(q), barrier)
        mem = self._zone_memory
        if mem is not None and mem[0] == len(q) and len(mem[1]) and len(keys):
            at = np.minimum(np.searchsorted(mem[1], keys), len(mem[1]) - 1)
            hit = np.flatnonzero(mem[1][at] == keys)
            if len(hit):
                old = mem[2][at[hit]]
                better = barrier(old, hit) > barrier(m[hit], hit)
                m[hit[better]] = old[better]
        self._zone_memory = (len(q), keys, m)  # sorted by key already
        s, c, alpha = gap(m, np.arange(len(agent)))
        b, _, outside, free = plan.rows(s, c, alpha, np.zeros_like(alpha), static=True)
        n = np.zeros((len(agent), dim))
        n[:, :2] = m
        return agent, -n, np.where(free, np.inf, b), outside

    @staticmethod
    def _common_directions(
        agent: IntArray,
        m: FloatArray,
        v2: FloatArray,
        dist: FloatArray,
        n: int,
        barrier: Callable[[FloatArray, IntArray], FloatArray],
    ) -> FloatArray:
        """The directions of the (r,) zone rows: for each agent, one direction for all its rows where one
        certifies them all (``h >= 0``): braking along its velocity (the walls of a notch ahead) or the
        weighted mean of the rows' nearest directions `m`; the rows' own `m` elsewhere."""
        speed = _norms(v2)
        w = 1.0 / (1.0 + dist)
        mean = np.column_stack(
            [np.bincount(agent, weights=w * m[:, k], minlength=n)[agent] for k in range(2)]
        )
        rev = np.divide(-v2, speed[:, None], out=np.zeros_like(v2), where=speed[:, None] > 0.0)
        every = np.arange(len(agent))
        first_row = np.full(n, -1)
        first_row[agent[::-1]] = every[::-1]
        best = np.full(n, -np.inf)
        common = np.zeros((n, 2))
        for cand in (mean, rev):
            cn = _norms(cand)
            unit = np.divide(cand, cn[:, None], out=np.zeros_like(cand), where=cn[:, None] > 0.0)
            h = np.where(cn > 0.0, barrier(unit, every), -np.inf)
            low = np.full(n, np.inf)
            np.minimum.at(low, agent, h)
            take = np.flatnonzero((low >= 0.0) & (low > best))
            best[take] = low[take]
            common[take] = unit[first_row[take]]
        out = m.copy()
        h_out = barrier(out, every)
        for cand in (mean, rev):  # elsewhere each row's best of the three
            cn = _norms(cand)
            unit = np.divide(cand, cn[:, None], out=np.zeros_like(cand), where=cn[:, None] > 0.0)
            h = np.where(cn > 0.0, barrier(unit, every), -np.inf)
            better = h > h_out
            out[better], h_out[better] = unit[better], h[better]
        shared = best[agent] >= 0.0
        out[shared] = common[agent[shared]]
        return out

    def _facing_walls(self, q: FloatArray, within: float) -> tuple[IntArray, FloatArray, FloatArray]:
        """(agent, outward normal, distance) of every edge closer than `within` that the agent faces: on the
        outer side of its line, with its projection inside the edge. The distance to an edge is convex, so
        each is a valid constraint; for a convex zone the only one is the nearest point's, for a non-convex
        one they let an agent see the far wall of a notch before its nearest point jumps there."""
        obs = self.obstacles
        assert obs is not None
        agent, _, foot, dist, t, normal = obs.zoneset.edges_near(q[:, :2], within=within)
        facing = (t > 0.0) & (t < 1.0)
        facing &= np.einsum("md,md->m", q[agent, :2] - foot, normal) > 0.0
        return agent[facing], normal[facing], dist[facing]
