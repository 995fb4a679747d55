"""Private engine of :class:`nfz.OnDemandGraph`: A* over the visibility graph whose edges are found
only when a search needs them.

A search from ``start`` to ``goal`` keeps, for every node it has *expanded* (closed with its exact
distance from ``start``), a sorted list of candidate edges to the nodes it may see, keyed by
``f = g(u) + |uv| + |vt|`` (``t`` the goal, Euclidean heuristic).  The candidates of ``u`` come from one
of two sources:

- its *bitangent list* (:class:`nfz._bitangents.Bitangents`: every node ``v`` with line ``uv`` tangent at
  both ends, built on first use and kept across queries), for a node more than ``_LIST_FROM`` grid cells
  from the goal on a map whose nodes have few bitangents (:func:`nfz._bitangents.list_size`);
- otherwise *rounds* of growing confocal ellipses ``|uv| + |vt| <= M_k`` around ``u`` and ``t``, from the
  cells of a grid of the nodes (:class:`NodeGrid`) that can meet them; the rest of ``u``'s candidates are
  one deferred queue entry of key ``g(u) + M_k``, a lower bound of all their keys.  The start always
  takes this source.

An edge's exact visibility (:meth:`nfz._rings.Rings.visible`, through :class:`SmallBatchRings`) is decided
only when the edge reaches the head of the queue (lazy A*), in one batch with the next undecided edges
the search is about to need, and node-to-node results are cached across queries.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ._bitangents import Bitangents, list_size
from ._filter import error_bound, sure_signs
from ._rings import Rings
from ._tangency import Nodes

__all__ = ["NodeGrid", "Search", "SmallBatchRings", "Tables", "goal_tangent_at", "shortest_chain"]

#: Nodes per occupied grid cell, about (the grid only bounds the candidate rounds' cost).
_CELL_NODES = 8
#: Relative slack of the float bounds that select grid cells (far above their rounding error).
_SLACK = 1e-9
#: First ellipse of a node's candidates: ``|uv| + |vt| <= h(u) * (1 + _FIRST) + 2 * cell``; each later round
#: doubles the excess over ``h(u)``.
_FIRST = 0.02
#: A node more than this many grid cells from the goal takes its candidates from its bitangent list, on a
#: map whose nodes have at most ``_LIST_MAX`` bitangents each, about (:func:`nfz._bitangents.list_size`;
#: more, and a list costs more than the ellipses: measured at K = 1,000, about 900 each).
_LIST_FROM, _LIST_MAX = 2.0, 200.0
#: A batch of exact visibility tests (see :meth:`Search._decide`): up to ``_HEAD`` next candidates of the
#: head edge's vertex and ``_PER_SLOT`` of each vertex among the queue's first ``_BATCH_SLOTS`` entries,
#: of keys at most ``_WINDOW`` of the trip's length above the head edge's.
_HEAD, _BATCH_SLOTS, _PER_SLOT, _WINDOW = 64, 16, 6, 0.05
#: Edges of the head edge's far node that join a batch (see :meth:`Search._ahead`).
_AHEAD = 16
#: Node-to-node visibility results kept across queries (the cache is cleared when it grows past this).
_CACHE_MAX = 4_000_000
#: Segments times rings up to which a batch of visibility tests filters its rings densely (see
#: :class:`SmallBatchRings`).
_DENSE_MAX = 1 << 16
#: Closed nodes of a search before the search from the other end is given the same budget (see
#: :func:`shortest_chain`); the budgets double.
_BUDGET = 256


class NodeGrid:
    """The nodes bucketed in a uniform grid; only the occupied cells are kept, each with the tight box of
    its nodes.

    Parameters
    ----------
    xy : (n, 2) float64 ndarray

    Attributes
    ----------
    side : float
        The cell side.
    lo, hi : (c, 2) float64 ndarray
        Each occupied cell's box (the bounds of its nodes).
    start : (c + 1,) int ndarray
        Cell ``k`` holds nodes ``order[start[k] : start[k + 1]]``.
    order : (n,) int ndarray

    Time complexity: O(n log n) to build.
    """

    def __init__(self, xy: NDArray[np.float64]) -> None:
        n = len(xy)
        if not n:
            self.side = 1.0
            self.lo = self.hi = np.empty((0, 2))
            self.start, self.order = np.zeros(1, np.intp), np.empty(0, np.intp)
            return
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        span = hi - lo
        tiny = max(float(span.max()), 1.0) / max(n, 1)
        area = float(max(span[0], tiny) * max(span[1], tiny))
        self.side = float(np.sqrt(area * _CELL_NODES / n))
        ij = np.floor((xy - lo) / self.side).astype(np.int64)
        shape = (int(ij[:, 0].max()) + 1, int(ij[:, 1].max()) + 1)
        key = ij[:, 0] * shape[1] + ij[:, 1]
        self.order = np.argsort(key, kind="stable").astype(np.intp)
        sk = key[self.order]
        first = np.flatnonzero(np.append(True, sk[1:] != sk[:-1]))
        self.start = np.append(first, n).astype(np.intp)
        pts = xy[self.order]
        self.lo = np.minimum.reduceat(pts, first, axis=0)
        self.hi = np.maximum.reduceat(pts, first, axis=0)
        self.extent = float(np.abs(np.concatenate((lo, hi))).max()) + float(span.max())
        self.origin = lo
        # Occupied cell ids on the dense grid (-1 for an empty cell), to find the cells in a box.
        self.cell_id = np.full(shape, -1, np.intp)
        self.cell_id.flat[sk[first]] = np.arange(len(first))

    def ellipse_cells(
        self, u: NDArray[np.float64], t: NDArray[np.float64], inner: float, outer: float
    ) -> tuple[NDArray[np.intp], bool]:
        """The nodes of the cells that may hold a point ``v`` with ``inner < |uv| + |vt| <= outer``
        (float bounds with a relative slack: a superset), and whether any node may lie beyond ``outer``.
        """
        if not len(self.lo):
            return np.empty(0, np.intp), False
        pad = _SLACK * (self.extent + outer)
        # The ellipse's box (semi-axes a, b about the foci's midpoint), padded, then its occupied cells.
        focal = float(np.hypot(*(t - u)))
        a = 0.5 * outer
        b = np.sqrt(max(a * a - 0.25 * focal * focal, 0.0))
        e = (t - u) / focal if focal > 0 else np.array([1.0, 0.0])
        half = np.hypot(a * e, b * e[::-1]) * (1 + _SLACK) + pad
        mid = 0.5 * (u + t)
        i0 = np.floor((mid - half - self.origin) / self.side).astype(np.int64)
        i1 = np.floor((mid + half - self.origin) / self.side).astype(np.int64)
        shape = np.array(self.cell_id.shape)
        i0, i1 = np.clip(i0, 0, shape - 1), np.clip(i1, 0, shape - 1)
        block = self.cell_id[i0[0] : i1[0] + 1, i0[1] : i1[1] + 1].ravel()
        cand = block[block >= 0]
        lo, hi = self.lo[cand], self.hi[cand]
        lo_sum = _box_dist(u, lo, hi, far=False) + _box_dist(t, lo, hi, far=False)
        hi_sum = _box_dist(u, lo, hi, far=True) + _box_dist(t, lo, hi, far=True)
        take = (lo_sum <= outer + pad) & (hi_sum >= inner - pad)
        # Nodes beyond the ellipse: in a cell outside its box, or in one reaching past it.
        more = len(cand) < len(self.lo) or bool(np.any(hi_sum > outer - pad))
        cells = cand[take]
        counts = self.start[cells + 1] - self.start[cells]
        run_first = np.cumsum(counts) - counts
        pos = np.arange(int(counts.sum())) - np.repeat(run_first - self.start[cells], counts)
        return self.order[pos], more


def _box_dist(
    p: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64], *, far: bool
) -> NDArray[np.float64]:
    """Float distances from point ``p`` to the nearest (or, with ``far``, the farthest) point of boxes."""
    if far:
        d = np.maximum(np.abs(p - lo), np.abs(hi - p))
    else:
        d = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.hypot(d[:, 0], d[:, 1])


class SmallBatchRings(Rings):
    """A view of a map's :class:`nfz._rings.Rings` (the same arrays, caches and counters) whose visibility
    test compares a small batch of segments with every ring at once: the dense matrices of the float ring
    filter, instead of the grid and its cost estimates, whose fixed cost dominates a batch of a few
    segments (UK, batches of 7 long segments: 0.26-0.31 ms a call, against 0.56-0.85 ms).

    The filter is the one :meth:`nfz._rings.Rings.near_rings` applies to its longest segments, so the
    pairs and the blocked segments it gives have the same guarantees (a superset of the rings each
    segment may meet; blocked only when certainly blocked); the exact tests that follow are the same.

    Parameters
    ----------
    rings : Rings
    """

    def __init__(self, rings: Rings) -> None:
        self.__dict__ = rings.__dict__  # a view: cached tables and counters are shared

    def near_rings(
        self,
        p: NDArray[np.float64],
        q: NDArray[np.float64],
        p_own: NDArray[np.intp],
        q_own: NDArray[np.intp],
        blocked: NDArray[np.bool_],
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """As :meth:`nfz._rings.Rings.near_rings`; by dense matrices when the batch is small."""
        if len(p) * self.n_rings > _DENSE_MAX:
            return super().near_rings(p, q, p_own, q_own, blocked)
        *_, ok, seg = self._segments(p, q, p_own, q_own)
        if not ok.all():
            return super().near_rings(p, q, p_own, q_own, blocked)
        k, r = self._near_dense(np.arange(len(p)), seg, blocked)
        live = ~blocked[k]
        return k[live], r[live]


class Tables:
    """A map's tables for on-demand searches: rings, nodes, their grid, and the cache of node-to-node
    visibility results that queries fill.

    Parameters
    ----------
    rings : Rings
    nodes : Nodes

    Attributes
    ----------
    cache : dict of int to bool
        Node-to-node visibility results, key ``i * n + j`` for ``i < j``.
    """

    def __init__(self, rings: Rings, nodes: Nodes) -> None:
        self.rings, self.nodes = rings, nodes
        self.small = SmallBatchRings(rings)
        self.grid = NodeGrid(nodes.nodes)
        self.list_size = list_size(nodes)
        self._bitangents: Bitangents | None = None
        self.cache: dict[int, bool] = {}

    @property
    def bitangents(self) -> Bitangents:
        """The nodes' bitangent lists, their line bins made on first use."""
        if self._bitangents is None:
            self._bitangents = Bitangents(self.nodes)
        return self._bitangents

    def clear(self) -> None:
        """Forget the visibility results and bitangent lists that queries found."""
        self.cache.clear()
        if self._bitangents is not None:
            self._bitangents.lists.clear()

    def __getstate__(self) -> dict[str, object]:
        state = dict(self.__dict__)
        state["cache"] = {}  # a cache is not shipped (to workers, or into a saved airspace)
        state["_bitangents"] = None  # nor the lists (remade on first use)
        del state["small"]
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self.small = SmallBatchRings(self.rings)
        if "list_size" not in state:  # tables saved before the bitangent lists
            self.list_size = list_size(self.nodes)
            self._bitangents = None


def _tangent_both(nodes: Nodes, u: int, xy: NDArray[np.float64], idx: NDArray[np.intp]) -> NDArray[np.bool_]:
    """For segments from ``xy`` (node ``u``, or ``-1`` for a free point) to nodes ``idx``: whether the
    line is tangent at both ends (:meth:`nfz._tangency.Nodes.tangent_at` at each node end).

    The test at ``u`` comes first, in floats behind Shewchuk's filter (the signs of ``orient(u, w, v)``
    for ``u``'s ring neighbours ``w``; the exact orientations where it cannot decide); the exact test
    at the far ends then runs only on the segments it keeps."""
    m = len(idx)
    ok = np.ones(m, bool)
    if u >= 0 and nodes.simple[u] and m:
        ux, uy, e1x, e1y, e2x, e2y = (float(a[u]) for a in nodes.tangent_data)
        v = nodes.nodes[idx]
        dx, dy = v[:, 0] - ux, v[:, 1] - uy
        with np.errstate(over="ignore", invalid="ignore", under="ignore"):
            det1, sure1 = sure_signs(e1x * dy, e1y * dx)
            det2, sure2 = sure_signs(e2x * dy, e2y * dx)
        ok = (det1 > 0) == (det2 > 0)
        unsure = np.flatnonzero(~(sure1 & sure2))
        if unsure.size:
            ok[unsure] = nodes.tangent_at(v[unsure], np.full(unsure.size, u))
    keep = np.flatnonzero(ok)
    if keep.size:
        ok[keep] = nodes.tangent_at(np.broadcast_to(xy, (keep.size, 2)), idx[keep])
    return ok


def goal_tangent_at(nodes: Nodes, goal: tuple[float, float], u: int) -> bool:
    """Whether the line from ``goal`` (not node ``u``'s point) is tangent at node ``u``: as
    :meth:`nfz._tangency.Nodes.tangent_at` (false when ``goal`` is the node), in scalar floats behind
    Shewchuk's filter (the signs of ``orient(u, w, goal)`` for the ring neighbours ``w``), the exact test
    when the filter cannot decide."""
    vx, vy, e1x, e1y, e2x, e2y = (float(a[u]) for a in nodes.tangent_data)
    dx, dy = goal[0] - vx, goal[1] - vy
    if dx == 0 and dy == 0:
        return False
    if not nodes.simple[u]:
        return True
    a1, b1, a2, b2 = e1x * dy, e1y * dx, e2x * dy, e2y * dx
    det1, det2 = a1 - b1, a2 - b2
    if abs(det1) > error_bound(a1, b1) and abs(det2) > error_bound(a2, b2):
        return (det1 > 0) == (det2 > 0)
    return bool(nodes.tangent_at(np.array([goal]), np.array([u]))[0])


@dataclass
class _Slot:
    """An expanded vertex ``u`` (node index, or ``-1`` for the start) and its candidate edges: targets
    (node indices, ``n`` for the goal), their lengths ``d`` and keys ``f``, sorted by key, visibility
    ``vis`` (``-1`` not decided yet), the next candidate ``ptr`` and the ellipse bound ``m`` reached."""

    u: int
    xy: NDArray[np.float64]
    own: int
    g: float
    h: float
    m: float
    more: bool = True
    ptr: int = 0
    targets: NDArray[np.intp] = field(default_factory=lambda: np.empty(0, np.intp))
    d: NDArray[np.float64] = field(default_factory=lambda: np.empty(0))
    f: NDArray[np.float64] = field(default_factory=lambda: np.empty(0))
    vis: NDArray[np.int8] = field(default_factory=lambda: np.empty(0, np.int8))


class Search:
    """One lazy A* search from ``start`` to ``goal`` over the visibility graph of ``nodes``; it can be
    run in slices (:meth:`run` with a budget) and resumed.

    Parameters
    ----------
    nodes, rings, grid
        The map's tables.
    cache : dict of int to bool
        Node-to-node visibility results (key ``i * n + j`` for ``i < j``), shared across searches.
    start, goal : (2,) float64 ndarray
        Distinct points outside every zone's interior and inside the boundary.
    own_start, own_goal : int
        ``-2`` for a point strictly outside every zone and inside the boundary, else ``-1``.
    """

    def __init__(
        self,
        tables: Tables,
        start: NDArray[np.float64],
        goal: NDArray[np.float64],
        own_start: int,
        own_goal: int,
    ) -> None:
        self.tables = tables
        self.nodes, self.rings, self.grid, self.cache = tables.nodes, tables.small, tables.grid, tables.cache
        self.xy = tables.nodes.nodes
        n = self.n = len(self.xy)
        self.start, self.goal, self.own_goal = start, goal, own_goal
        self.goal_xy = (float(goal[0]), float(goal[1]))
        self.closed = np.zeros(n, bool)
        self.parent = np.full(n, -2, np.intp)
        self.slots: list[_Slot] = []
        self.heap: list[tuple[float, int, int, bool]] = []
        self.seq = 0
        self.expanded = 0
        self.visibility_tests = 0
        self.result: list[int] | None = None
        self.done = False
        self.lists_on = tables.list_size <= _LIST_MAX
        h = self.span = float(np.hypot(*(goal - start)))
        # A long trip batches its visibility tests across the queue (a short one only per vertex).
        self.long = h > _LIST_FROM * self.grid.side
        self._expand(-1, start, own_start, 0.0, h)

    # ----------------------------------------------------------------------------------------------

    def _push(self, key: float, slot: int, deferred: bool) -> None:
        heapq.heappush(self.heap, (key, self.seq, slot, deferred))
        self.seq += 1

    def _expand(self, u: int, xy: NDArray[np.float64], own: int, g: float, h: float) -> None:
        """Close ``u`` and queue its first round of candidates."""
        if u >= 0:
            self.closed[u] = True
            self.expanded += 1
        slot = _Slot(u, xy, own, g, h, m=-np.inf)
        self.slots.append(slot)
        if u >= 0 and self._use_list(h):
            self._from_list(len(self.slots) - 1)
        else:
            self._round(len(self.slots) - 1)

    def _use_list(self, h: float) -> bool:
        """Whether a node ``h`` from the goal takes its candidates from its bitangent list (kept across
        queries) rather than from ellipses of the grid: when the first ellipse would be large."""
        return self.lists_on and h > _LIST_FROM * self.grid.side

    def _from_list(self, k: int) -> None:
        """Slot ``k``'s candidates: its node's bitangents not closed yet (and the goal when the line from
        the goal is tangent there), sorted by key; queues the slot's head."""
        s = self.slots[k]
        idx, d = self.tables.bitangents.of(s.u)
        keep = ~self.closed[idx]
        idx, d = idx[keep], d[keep]
        pv = self.xy[idx]
        key = d + np.hypot(self.goal[0] - pv[:, 0], self.goal[1] - pv[:, 1])
        if self._sees_goal_along_tangent(s):
            idx = np.append(idx, self.n)
            d = np.append(d, s.h)
            key = np.append(key, s.h)
        order = np.argsort(key, kind="stable")
        s.targets, s.d, s.f = idx[order], d[order], s.g + key[order]
        s.vis = np.full(len(idx), -1, np.int8)
        s.more, s.m = False, np.inf
        if len(s.targets):
            self._push(float(s.f[0]), k, False)

    def _round(self, k: int) -> None:
        """The next ellipse of slot ``k``'s candidates, merged into its sorted list; queues the slot's
        head and, when nodes remain beyond the ellipse, the deferred entry of the next round."""
        s = self.slots[k]
        inner = s.m
        excess = s.h * _FIRST + 2 * self.grid.side if inner == -np.inf else 2 * (inner - s.h)
        outer = s.h + excess
        idx, s.more = self.grid.ellipse_cells(s.xy, self.goal, inner, outer)
        s.m = outer
        pv = self.xy[idx]
        d = np.hypot(pv[:, 0] - s.xy[0], pv[:, 1] - s.xy[1])
        key = d + np.hypot(self.goal[0] - pv[:, 0], self.goal[1] - pv[:, 1])
        keep = (key > inner) & (key <= outer) & ~self.closed[idx]
        if s.u >= 0:
            keep &= idx != s.u
        else:
            keep &= ~((pv[:, 0] == s.xy[0]) & (pv[:, 1] == s.xy[1]))
        idx, d, key = idx[keep], d[keep], key[keep]
        if idx.size:
            keep = _tangent_both(self.nodes, s.u, s.xy, idx)
            idx, d, key = idx[keep], d[keep], key[keep]
        if inner == -np.inf and self._sees_goal_along_tangent(s):
            idx = np.append(idx, self.n)
            d = np.append(d, s.h)
            key = np.append(key, s.h)
        f = s.g + key
        rest = slice(s.ptr, None)
        had_rest = s.ptr < len(s.targets)
        targets = np.concatenate((s.targets[rest], idx))
        order = np.argsort(np.concatenate((s.f[rest], f)), kind="stable")
        s.targets = targets[order]
        s.d = np.concatenate((s.d[rest], d))[order]
        s.f = np.concatenate((s.f[rest], f))[order]
        s.vis = np.concatenate((s.vis[rest], np.full(len(idx), -1, np.int8)))[order]
        s.ptr = 0
        # A slot with candidates left already has its head queued (the new ones all come after it).
        if len(s.targets) and not had_rest:
            self._push(float(s.f[0]), k, False)
        if s.more:
            self._push(s.g + outer, k, True)

    def _sees_goal_along_tangent(self, s: _Slot) -> bool:
        """Whether the edge ``u -> goal`` is a candidate: ``u`` is the start, or a node not at the goal
        that the line from the goal is tangent at."""
        if s.u < 0:
            return True
        return goal_tangent_at(self.nodes, self.goal_xy, s.u)

    def _undecided(
        self, s: _Slot, i: int, count: int, limit: float, *, first: bool = False
    ) -> tuple[list[int], list[int]]:
        """Up to ``count`` positions from ``i`` on of slot ``s``'s candidates (with ``first``, ``i``
        always) whose
        visibility is not decided, whose target is open and whose key is at most ``limit``, with their
        targets; the ones the cache knows are filled in instead."""
        stop = min(len(s.targets), i + count)
        pos = np.arange(i, stop)
        tg = s.targets[pos]
        open_ = (s.vis[pos] < 0) & (s.f[pos] <= limit)
        node = tg < self.n
        open_[node] &= ~self.closed[tg[node]]
        open_[0] |= first
        out_p, out_v = [], []
        n, u, cache = self.n, s.u, self.cache
        for p, v in zip(pos[open_].tolist(), tg[open_].tolist(), strict=True):
            if u >= 0 and v < n:
                known = cache.get(u * n + v if u < v else v * n + u)
                if known is not None:
                    s.vis[p] = known
                    continue
            out_p.append(p)
            out_v.append(v)
        return out_p, out_v

    def _decide(self, s: _Slot, i: int) -> None:
        """Exact visibility of slot ``s``'s candidate ``i``, from the cache or in one batch with the next
        undecided candidates (keys within ``_WINDOW`` of the trip's length above it) of ``s`` and of the
        slots at the queue's first entries, which the search is about to need."""
        limit = float(s.f[i]) + _WINDOW * self.span
        batch: list[tuple[_Slot, list[int], list[int]]] = []
        p_idx, v_idx = self._undecided(s, i, _HEAD, limit, first=True)
        if not p_idx:
            return
        batch.append((s, p_idx, v_idx))
        seen_slots = {id(s)}
        for _, _, k, deferred in self.heap[: _BATCH_SLOTS if self.long else 0]:
            t = self.slots[k]
            if deferred or id(t) in seen_slots or t.ptr >= len(t.targets):
                continue
            seen_slots.add(id(t))
            if t.f[t.ptr] > limit:
                continue
            pp, vv = self._undecided(t, t.ptr, _PER_SLOT, limit)
            if pp:
                batch.append((t, pp, vv))
        ahead = self._ahead(s, i, limit) if self.long else (-1, [])
        n = self.n
        v_all = np.array([v for _, _, vv in batch for v in vv] + ahead[1], np.intp)
        m = len(v_all)
        p = np.empty((m, 2))
        p_own = np.empty(m, np.intp)
        at = 0
        for t, pp, _ in batch:
            p[at : at + len(pp)] = t.xy
            p_own[at : at + len(pp)] = t.own
            at += len(pp)
        if ahead[1]:
            p[at:] = self.xy[ahead[0]]
            p_own[at:] = self.nodes.owner[ahead[0]]
        goal = v_all == n
        q = np.empty((m, 2))
        q[goal] = self.goal
        q[~goal] = self.xy[v_all[~goal]]
        q_own = np.full(m, self.own_goal, np.intp)
        q_own[~goal] = self.nodes.owner[v_all[~goal]]
        seen = self.rings.visible(p, q, p_own, q_own)
        self.visibility_tests += m
        if len(self.cache) > _CACHE_MAX:
            self.cache.clear()
        at = 0
        cache = self.cache
        for t, pp, vv in batch:
            ok = seen[at : at + len(pp)]
            at += len(pp)
            t.vis[pp] = ok
            if t.u >= 0:
                u = t.u
                for v, o in zip(vv, ok.tolist(), strict=True):
                    if v < n:
                        cache[u * n + v if u < v else v * n + u] = o
        u = ahead[0]
        for v, o in zip(ahead[1], seen[at:].tolist(), strict=True):
            cache[u * n + v if u < v else v * n + u] = o

    def _ahead(self, s: _Slot, i: int, limit: float) -> tuple[int, list[int]]:
        """The node ``v`` of slot ``s``'s candidate ``i`` and up to ``_AHEAD`` of its bitangents not
        closed, of keys (through ``v``) at most ``limit`` and not in the cache: the edges the search
        needs next if ``v`` is seen (only for a node that takes its candidates from its list)."""
        v = int(s.targets[i])
        if v >= self.n:
            return -1, []
        xy = self.xy[v]
        h = float(np.hypot(self.goal[0] - xy[0], self.goal[1] - xy[1]))
        if not self._use_list(h):
            return -1, []
        idx, d = self.tables.bitangents.of(v)
        pw = self.xy[idx]
        key = float(s.g + s.d[i]) + d + np.hypot(self.goal[0] - pw[:, 0], self.goal[1] - pw[:, 1])
        take = np.flatnonzero((key <= limit) & ~self.closed[idx])
        take = take[np.argsort(key[take], kind="stable")[:_AHEAD]]
        n, cache = self.n, self.cache
        out = [w for w in idx[take].tolist() if w != s.u and (v * n + w if v < w else w * n + v) not in cache]
        return v, out

    def run(self, budget: int) -> bool:
        """Advance until the goal is reached, the queue runs dry, or ``budget`` more nodes are closed;
        returns whether the search is finished (then :attr:`result` is the node chain, or None when the
        goal cannot be reached)."""
        stop = self.expanded + budget
        heap = self.heap
        while heap and self.expanded < stop:
            _, _, k, deferred = heapq.heappop(heap)
            s = self.slots[k]
            if deferred:
                self._round(k)
                continue
            i = s.ptr
            s.ptr += 1
            if s.ptr < len(s.targets):
                self._push(float(s.f[s.ptr]), k, False)
            v = int(s.targets[i])
            if v < self.n and self.closed[v]:
                continue
            if s.vis[i] < 0:
                self._decide(s, i)
            if not s.vis[i]:
                continue
            if v == self.n:
                chain, u = [], s.u
                while u >= 0:
                    chain.append(u)
                    u = int(self.parent[u])
                self.result = chain[::-1]
                self.done = True
                return True
            self.parent[v] = s.u
            xy = self.xy[v]
            h = float(np.hypot(self.goal[0] - xy[0], self.goal[1] - xy[1]))
            self._expand(v, xy, int(self.nodes.owner[v]), s.g + float(s.d[i]), h)
        if not heap:
            self.done = True
        return self.done


def shortest_chain(
    tables: Tables,
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    own_start: int,
    own_goal: int,
) -> tuple[list[int] | None, dict[str, int]]:
    """The node chain of a shortest route from ``start`` to ``goal`` (None when there is none) and the
    searches' work (``expanded`` nodes, ``visibility_tests``).

    A search from ``start`` and one from ``goal`` (the graph is symmetric) run in turn with doubling
    budgets of closed nodes; the first to finish answers.  Both are exact, so this only bounds the cost
    of a goal (or start) cut off in a small pocket by that pocket's size.
    """
    fwd = Search(tables, start, goal, own_start, own_goal)
    budget = _BUDGET
    bwd: Search | None = None
    while True:
        if fwd.run(budget):
            found = fwd.result
            break
        if bwd is None:
            bwd = Search(tables, goal, start, own_goal, own_start)
        if bwd.run(budget):
            found = None if bwd.result is None else bwd.result[::-1]
            break
        budget *= 2
    work = {
        "expanded": fwd.expanded + (bwd.expanded if bwd else 0),
        "visibility_tests": fwd.visibility_tests + (bwd.visibility_tests if bwd else 0),
    }
    return found, work
