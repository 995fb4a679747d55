"""Visibility-graph shortest paths among zones: the optimal baseline the heuristics are measured against.

:class:`VisibilityGraph` prepares a map once (nodes and their exact mutual visibility) and then answers
many shortest-route queries; :func:`shortest_path_brute` is the one-off form kept for the roadmap's
fallback.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from functools import cached_property
from typing import Any

import networkx as nx
import numpy as np
import scipy.sparse
import scipy.sparse.csgraph
import shapely
from numpy.typing import ArrayLike, NDArray

from ._checks import as_point, check_endpoints, check_margin
from ._filter import sure_signs
from .errors import NoPathError
from .predicates import orient2d_many
from .route import Route
from .validation import ZoneIndex, _sliver_exit, leaves_boundary
from .zones import Zone, as_zones, inflate

__all__ = ["VisibilityGraph", "shortest_path_brute"]

#: Array elements handled per vectorised chunk of the dense filters: small enough for the temporaries to
#: stay in cache (much faster than fresh megabyte arrays), large enough to amortise the calls.
_CHUNK = 1 << 16
#: Relative slack of the float filters that drop or block a (segment, ring) pair without an exact test.
#: It exceeds the rounding error of the few float operations involved a millionfold, so the filters'
#: decisions are certain; it only costs a few more exact tests near the filters' thresholds.
_SLACK = 1e-9
#: The float filters are used only for coordinates (relative to the map's centre) and segment lengths
#: within these magnitudes, where nothing they compute can under- or overflow.
_FILTER_LO, _FILTER_HI = 1e-100, 1e100


def _orient(ax: NDArray, ay: NDArray, bx: NDArray, by: NDArray, cx: NDArray, cy: NDArray) -> NDArray[np.int8]:
    """Exact orientation signs from separate coordinate arrays: the float filter of
    :func:`nfz.orient2d_many` inline, and ``orient2d_many`` itself for the triples it cannot decide."""
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        det, sure = sure_signs((bx - ax) * (cy - ay), (by - ay) * (cx - ax))
    out = np.sign(det).astype(np.int8)
    unsure = np.flatnonzero(~sure)
    if unsure.size:  # c coinciding with a or b is collinear: common here (shared vertices), and exact
        u = unsure
        same = ((cx[u] == ax[u]) & (cy[u] == ay[u])) | ((cx[u] == bx[u]) & (cy[u] == by[u]))
        out[u[same]] = 0
        unsure = u[~same]
    if unsure.size:
        out[unsure] = orient2d_many(
            np.column_stack((ax[unsure], ay[unsure])),
            np.column_stack((bx[unsure], by[unsure])),
            np.column_stack((cx[unsure], cy[unsure])),
        )
    return out


def _point_segments_distance(
    c: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Float distances from point(s) ``c`` to segments ``a[k] b[k]`` (used only with a safety slack)."""
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip(np.einsum("ij,ij->i", c - a, d) / dd, 0.0, 1.0)
    t = np.where(dd > 0, t, 0.0)
    e = a + t[:, None] * d - c
    return np.hypot(e[:, 0], e[:, 1])


def _expand(starts: NDArray[np.intp], counts: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """For runs ``starts[t] .. starts[t] + counts[t] - 1``: the run of each element and the element."""
    run = np.repeat(np.arange(len(counts)), counts)
    first = np.cumsum(counts) - counts
    return run, np.arange(int(counts.sum())) - first[run] + starts[run]


class VisibilityGraph:
    """A map of zones prepared once for exact shortest routes between many start/goal pairs.

    The shortest route among polygonal obstacles bends only at convex vertices of the obstacles and
    reflex vertices of the flying boundary, and each of its segments is tangent to the obstacle at both
    ends.  Preparation keeps exactly those vertices as nodes (dropping any inside another zone or outside
    the boundary) and joins the pairs that see each other along a bitangent; a query connects ``start``
    and ``goal`` to the nodes they see along tangents and runs Dijkstra (scipy.sparse.csgraph) from
    ``start`` over the prepared graph.

    Parameters
    ----------
    zones : iterable of Zone, shapely polygons or (n, 2) vertex arrays
        The zones' true shapes; they may overlap or touch.
    margin : float, default 0.0
        Safety margin: zones are grown by :func:`nfz.inflate` (an outer polygonal approximation).
    boundary : Zone or polygon, optional
        A flying corridor every route must stay inside (running along its edge is allowed).
    quad_segs : int, default 8
        Chords per quarter circle of the inflated zones' rounded corners.
    all_pairs : bool, default False
        Also precompute all-pairs shortest distances among the nodes (12 n^2 bytes), so that a query
        only combines the nodes seen from ``start`` and from ``goal`` instead of running Dijkstra.  It
        costs about as much as one Dijkstra run per node (0.3 s at 1,166 nodes) and saves about 0.3 ms
        per query there, so it pays off beyond about a thousand queries.  Ignored above
        ``ALL_PAIRS_MAX_NODES`` (8,000) nodes.

    Attributes
    ----------
    zones : tuple of Zone
        The zones as given (validated).
    inflated : tuple of Zone
        The zones grown by the margin; these are the obstacles.
    boundary : Zone or None
    nodes : (n, 2) float64 ndarray
        The graph's vertices.
    timings : dict of str to float
        Seconds spent preparing: ``"nodes"`` (zones, rings and nodes), ``"edges"`` (visibility) and,
        with ``all_pairs``, ``"distances"``.
    all_pairs : bool
        Whether queries use the precomputed all-pairs distances.

    Raises
    ------
    InvalidZoneError
        For an invalid zone or boundary, naming it.
    ValueError
        For a negative or non-finite margin.

    Notes
    -----
    Every visibility decision is exact.  Tangency at both ends is decided for all node pairs at once by
    orientation signs behind Shewchuk's float filter (exact fallback for the undecided ones).  A segment
    is then compared with each zone ring through the ring's bounding circle and an inner disk: float
    tests with a relative slack far above rounding drop the rings it certainly misses and block the
    segments that certainly pass through a ring's interior.  Against the remaining rings, a proper
    crossing of an edge (strict orientations, exact) blocks a segment; a segment leaving a node is
    checked against that node's own wedge by the tangency test; the rare degenerate contacts (a vertex
    strictly inside the segment, a segment along an edge, an endpoint on another zone's boundary) are
    decided by the exact scalar :func:`nfz.predicates.segment_sides`.  Zones are open sets: routes may
    run along edges and through a vertex shared by two zones.  No tolerance decides anything, so the
    result does not depend on the coordinate scale.

    All-pairs distances are not precomputed by default: at 1,166 nodes they cost about 0.3 s (more than
    the rest of the preparation), while one Dijkstra run per query costs a fraction of a millisecond.

    Time complexity: preparation O(n^2 + m r + c) vectorised for n nodes, m bitangent pairs, r rings and
    c (pair, vertex) candidates near them; a query O(n + s r + c_q + (n + e) log n) for the s nodes
    tangent from the endpoints, their c_q candidates and the graph's e edges.

    Examples
    --------
    >>> vg = VisibilityGraph([[(0, 0), (2, 0), (2, 2), (0, 2)]])
    >>> route = vg.shortest_path((-1, 1.5), (3, 1.5))
    >>> route.waypoints.tolist(), round(route.length, 6)
    ([[-1.0, 1.5], [0.0, 2.0], [2.0, 2.0], [3.0, 1.5]], 4.236068)
    >>> vg.graph.number_of_nodes(), vg.graph.number_of_edges()
    (4, 4)
    """

    #: Above this many nodes ``all_pairs`` is ignored (the tables would take 12 n^2 bytes: 768 MB).
    ALL_PAIRS_MAX_NODES = 8000

    def __init__(
        self,
        zones: Any,
        /,
        *,
        margin: float = 0.0,
        boundary: Any = None,
        quad_segs: int = 8,
        all_pairs: bool = False,
    ) -> None:
        t0 = time.perf_counter()
        margin = check_margin(margin)
        self.zones = as_zones(zones)
        self.margin = margin
        self.inflated = tuple(inflate(z, margin, quad_segs=quad_segs) for z in self.zones)
        self.boundary = None if boundary is None else as_zones([boundary], argument="boundary")[0]
        self._index = ZoneIndex(self.inflated)
        self._zone_tree = self._index.tree
        self._scalar_checks = 0
        self._prepare_rings()
        self._prepare_nodes()
        t1 = time.perf_counter()
        self._pairs, self._weights = self._visible_pairs()
        self._prepare_csr()
        t2 = time.perf_counter()
        self.timings = {"nodes": t1 - t0, "edges": t2 - t1}
        self.all_pairs = bool(all_pairs) and len(self.nodes) <= self.ALL_PAIRS_MAX_NODES
        if self.all_pairs:
            n = len(self.nodes)
            data, indices, indptr = self._csr
            csr = scipy.sparse.csr_matrix((data, indices, indptr[:-1]), shape=(n, n))
            self._dist, self._pred = scipy.sparse.csgraph.shortest_path(
                csr, method="D", directed=True, return_predecessors=True
            )
            self.timings["distances"] = time.perf_counter() - t2

    # ----------------------------------------------------------------------------------------------
    # Preparation

    def _prepare_rings(self) -> None:
        """Flat vertex arrays of every ring (zone rings first, then the boundary's) with each vertex's
        ring, neighbours and exact turn; per zone ring its bounding circle and inner disk (in coordinates
        relative to the map's centre, for the filters of :meth:`_near_rings`); a tree of boundary edges."""
        rings = [r for z in self.inflated for r in z.rings]
        brings = list(self.boundary.rings) if self.boundary is not None else []
        self._n_rings, allr = len(rings), rings + brings
        lens = np.array([len(r) for r in allr], dtype=np.intp)
        off = (np.cumsum(lens) - lens).astype(np.intp)
        v = np.concatenate(allr) if allr else np.empty((0, 2))
        nv = len(v)
        nxt, prv = np.arange(1, nv + 1), np.arange(-1, nv - 1)
        nxt[off + lens - 1], prv[off] = off, off + lens - 1
        self._verts, self._vnext, self._vprev = v, nxt, prv
        self._vring = np.repeat(np.arange(len(allr)), lens)
        self._zone_rings, self._ring_len_all, self._ring_off_all = rings, lens, off
        self._turn = orient2d_many(v[prv], v, v[nxt]) if nv else np.empty(0, np.int8)
        nr, nze = self._n_rings, int(lens[: self._n_rings].sum())
        self._ring_len, self._ring_off, self._n_zone_edges = lens[:nr], off[:nr], nze
        self._ring_convex = np.minimum.reduceat(self._turn[:nze], off[:nr]) >= 0 if nr else np.empty(0, bool)
        if nr:
            zv = v[:nze]
            self._origin = 0.5 * (zv.min(axis=0) + zv.max(axis=0))
            sv = zv - self._origin
            self._extent = float(np.abs(sv).max())
            centre = np.add.reduceat(sv, off[:nr], axis=0) / lens[:nr, None]
            c_of = centre[self._vring[:nze]]
            self._ring_radius = np.maximum.reduceat(np.hypot(*(sv - c_of).T), off[:nr])
            dist = np.minimum.reduceat(_point_segments_distance(c_of, sv, sv[nxt[:nze]]), off[:nr])
            inside = self._locate(np.arange(nr), np.arange(nr), points=centre, verts=sv) > 0
            # A disk strictly inside the ring when the centre is (else none): a segment passing well
            # within it certainly meets the interior.
            self._ring_inner = np.where(inside, (1 - _SLACK) * dist, 0.0)
            self._ring_centre = centre
        nb = nze
        self._bnd_tree = (
            shapely.STRtree(shapely.linestrings(np.stack((v[nb:], v[nxt[nb:]]), axis=1))) if brings else None
        )

    def _locate(
        self,
        point_idx: NDArray[np.intp],
        ring_idx: NDArray[np.intp],
        *,
        points: NDArray[np.float64],
        verts: NDArray[np.float64] | None = None,
    ) -> NDArray[np.int8]:
        """Exact location of ``points[point_idx[k]]`` against ring ``ring_idx[k]``: ``1`` strictly
        inside, ``0`` on its boundary, ``-1`` outside (the vectorised :func:`nfz.point_in_rings` for
        one ring).  ``verts`` replaces the ring vertices (same layout), e.g. shifted ones."""
        v = self._verts if verts is None else verts
        out = np.full(len(point_idx), -1, np.int8)
        if not len(point_idx):
            return out
        pair, e = _expand(self._ring_off_all[ring_idx], self._ring_len_all[ring_idx])
        u, w, p = v[e], v[self._vnext[e]], points[point_idx[pair]]
        o = _orient(u[:, 0], u[:, 1], w[:, 0], w[:, 1], p[:, 0], p[:, 1])
        box = np.all((np.minimum(u, w) <= p) & (p <= np.maximum(u, w)), axis=1)
        on = np.bincount(pair[(o == 0) & box], minlength=len(point_idx)) > 0
        up = (u[:, 1] <= p[:, 1]) & (w[:, 1] > p[:, 1]) & (o > 0)
        down = (w[:, 1] <= p[:, 1]) & (u[:, 1] > p[:, 1]) & (o < 0)
        winding = np.bincount(pair, weights=up.astype(float) - down, minlength=len(point_idx))
        out[winding != 0] = 1
        out[on] = 0
        return out

    def _prepare_nodes(self) -> None:
        """Nodes, and for each whether it is *simple*: the vertex of exactly one ring and off every other
        boundary, so that its two ring neighbours decide both tangency and its own wedge."""
        v, nr = self._verts, self._n_rings
        self._ring_tree = shapely.STRtree([shapely.Polygon(r) for r in self._zone_rings]) if nr else None
        if not len(v):
            self.nodes = np.empty((0, 2))
            self._simple = np.empty(0, bool)
            self._prev = self._next = np.empty((0, 2))
            self._owner = self._not_simple = np.empty(0, np.intp)
            return
        rid = self._vring
        elig = np.where(rid < nr, self._turn == 1, self._turn == -1)
        uniq, inverse, counts = np.unique(v, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        keep_u = np.zeros(len(uniq), bool)
        keep_u[inverse[elig]] = True
        first = np.full(len(uniq), -1)
        first[inverse[::-1]] = np.arange(len(v))[::-1]
        ids = np.flatnonzero(keep_u)
        occ = first[ids]
        nodes, simple = uniq[ids], counts[ids] == 1
        owner = rid[occ]
        keep = np.ones(len(ids), bool)
        # Locate each node against the zones' rings (envelope candidates, then exact, vectorised).
        if nr:
            ni, ri = self._ring_tree.query(shapely.points(nodes))
            need = ~((ri == owner[ni]) & simple[ni])
            ni, ri = ni[need], ri[need]
            loc = self._locate(ni, ri, points=nodes)
            keep[ni[loc > 0]] = False
            simple[ni[(loc == 0) & (ri != owner[ni])]] = False
        if self.boundary is not None:
            nb = len(self.boundary.rings)
            cand = np.flatnonzero((owner < nr) & keep)
            pi, bi = np.repeat(cand, nb), np.tile(np.arange(nr, nr + nb), len(cand))
            loc = self._locate(pi, bi, points=nodes).reshape(len(cand), nb)
            # Rings of a zone do not nest: a point is inside the boundary when inside one of its rings.
            keep[cand[np.all(loc < 0, axis=1)]] = False
            simple[cand[np.any(loc == 0, axis=1) & ~np.any(loc > 0, axis=1)]] = False
        self.nodes = nodes[keep]
        self._simple = simple[keep]
        self._prev = v[self._vprev[occ]][keep]
        self._next = v[self._vnext[occ]][keep]
        self._owner = np.where(self._simple, owner[keep], -1)
        self._not_simple = np.flatnonzero(~self._simple)

    def _tangent_at(self, src: NDArray, dst: NDArray) -> NDArray[np.bool_]:
        """For segments ``src[k] -> nodes[dst[k]]``: whether the line is tangent at the node (its two ring
        neighbours on one closed side), or the node is not simple (then nothing is pruned)."""
        v, pv, nx_ = self.nodes[dst], self._prev[dst], self._next[dst]
        s1 = _orient(src[:, 0], src[:, 1], v[:, 0], v[:, 1], pv[:, 0], pv[:, 1])
        s2 = _orient(src[:, 0], src[:, 1], v[:, 0], v[:, 1], nx_[:, 0], nx_[:, 1])
        return (s1.astype(np.int16) * s2 >= 0) | ~self._simple[dst]

    def _tangent_rows(self, src: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(m, n) bool: ``[i, j]`` whether the line from ``src[i]`` is tangent at node ``j`` (as
        :meth:`_tangent_at`; true where ``src[i]`` is the node), by orientations ``orient(v_j, w_j,
        src_i)`` for the node's ring neighbours ``w_j`` (the same signs as ``orient(src_i, v_j, w_j)``)
        behind Shewchuk's filter, with the exact :meth:`_tangent_at` for the undecided entries."""
        n = len(self.nodes)
        vx, vy, e1x, e1y, e2x, e2y = self._tangent_data
        out = np.empty((len(src), n), bool)
        rows = max(1, _CHUNK // max(n, 1))
        with np.errstate(over="ignore", invalid="ignore", under="ignore"):
            for s in range(0, len(src), rows):
                block_src = src[s : s + rows]
                dx = block_src[:, 0, None] - vx
                dy = block_src[:, 1, None] - vy
                det1, sure1 = sure_signs(e1x * dy, e1y * dx)
                det2, sure2 = sure_signs(e2x * dy, e2y * dx)
                block = out[s : s + rows]
                np.equal(det1 > 0, det2 > 0, out=block)
                flat = np.flatnonzero(~(sure1 & sure2))
                if flat.size:
                    ii, jj = np.divmod(flat, n)
                    same = (dx.ravel()[flat] == 0) & (dy.ravel()[flat] == 0)
                    block[ii[same], jj[same]] = True
                    ii, jj = ii[~same], jj[~same]
                    block[ii, jj] = self._tangent_at(block_src[ii], jj)
        out[:, self._not_simple] = True
        return out

    @cached_property
    def _tangent_data(self) -> tuple[NDArray[np.float64], ...]:
        """Contiguous node coordinates and the differences to their ring neighbours (the very
        differences the filter's formula rounds)."""
        v = self.nodes
        e1, e2 = self._prev - v, self._next - v
        return tuple(
            np.ascontiguousarray(a) for a in (v[:, 0], v[:, 1], e1[:, 0], e1[:, 1], e2[:, 0], e2[:, 1])
        )

    def _visible_pairs(self) -> tuple[tuple[NDArray[np.intp], NDArray[np.intp]], NDArray[np.float64]]:
        n = len(self.nodes)
        if n >= 2:
            t = self._tangent_rows(self.nodes)
            t &= t.T
            i, j = np.nonzero(np.triu(t, 1))
            seen = self._visible(self.nodes[i], self.nodes[j], self._owner[i], self._owner[j])
            i, j = i[seen], j[seen]
        else:
            i = j = np.empty(0, np.intp)
        w = np.hypot(*(self.nodes[j] - self.nodes[i]).T)
        return (i, j), w

    def _prepare_csr(self) -> None:
        """The graph as CSR arrays (both directions) with one extra, empty row for a query's start."""
        n = len(self.nodes)
        i, j = self._pairs
        sym = scipy.sparse.csr_matrix(
            (
                np.concatenate((self._weights, self._weights)),
                (np.concatenate((i, j)), np.concatenate((j, i))),
            ),
            shape=(n + 1, n + 1),
        )
        self._csr = (sym.data, sym.indices.astype(np.int32), sym.indptr.astype(np.int32))

    # ----------------------------------------------------------------------------------------------
    # The exact, vectorised visibility test

    def _near_rings(
        self,
        p: NDArray[np.float64],
        q: NDArray[np.float64],
        p_own: NDArray[np.intp],
        q_own: NDArray[np.intp],
        blocked: NDArray[np.bool_],
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """``(segment, ring)`` pairs that may touch, marking in ``blocked`` the segments certainly blocked.

        The pairs are a superset of every zone ring meeting each closed segment not marked blocked,
        except a convex ring ``p_own[k]`` / ``q_own[k]`` the segment leaves tangentially from one of its
        simple nodes (it cannot reach that ring's interior).  A segment is certainly blocked when it
        passes within a ring's inner disk, and a ring certainly missed when the segment stays out of
        its bounding circle, both by the slack ``_SLACK`` relative to the coordinates' magnitude.
        """
        m, nr = len(p), self._n_rings
        o = self._origin
        sp, sq = p - o, q - o
        d = sq - sp
        dl2 = np.einsum("ij,ij->i", d, d)
        dl = np.sqrt(dl2)
        mag = np.maximum(
            np.maximum(np.abs(sp[:, 0]), np.abs(sp[:, 1])), np.maximum(np.abs(sq[:, 0]), np.abs(sq[:, 1]))
        )
        ok = (dl > _FILTER_LO) & (mag < _FILTER_HI) & (_FILTER_LO < self._extent < _FILTER_HI)
        slack = _SLACK * dl * (self._extent + mag)  # in units of the cross and dot products below
        # cross[k, r] = d_k x (c_r - sp_k) and dot[k, r] = d_k . (c_r - sp_k), as small matrix products.
        lhs_cross = np.column_stack((d[:, 0], -d[:, 1], d[:, 1] * sp[:, 0] - d[:, 0] * sp[:, 1]))
        lhs_dot = np.column_stack((d[:, 0], d[:, 1], -(d[:, 0] * sp[:, 0] + d[:, 1] * sp[:, 1])))
        rhs_cross, rhs_dot = self._ring_rhs
        radius, inner, convex = self._ring_radius, self._ring_inner, self._ring_convex
        out_k, out_r = [], []
        rows = max(1, _CHUNK // max(nr, 1))
        for s in range(0, m, rows):
            sl = slice(s, s + rows)
            idx = np.flatnonzero(ok[sl]) + s
            bad = np.flatnonzero(~ok[sl]) + s
            if bad.size:  # no float filter: every ring is a candidate
                out_k.append(np.repeat(bad, nr))
                out_r.append(np.tile(np.arange(nr), bad.size))
            if not idx.size:
                continue
            cross = np.abs(np.einsum("ik,kj->ij", lhs_cross[idx], rhs_cross))
            dot = np.einsum("ik,kj->ij", lhs_dot[idx], rhs_dot)
            dli, sli, dl2i = dl[idx, None], slack[idx, None], dl2[idx, None]
            # Through an inner disk: the line passes within it and the foot of the centre lies on the
            # segment, both with the slack.
            through = (cross < dli * inner - sli) & (dot > sli) & (dot < dl2i - sli)
            hit = through.any(axis=1)
            blocked[idx[hit]] = True
            live = ~hit
            idx, cross, dot, dli, sli, dl2i = (
                idx[live],
                cross[live],
                dot[live],
                dli[live],
                sli[live],
                dl2i[live],
            )
            # Near the bounding circle: the line meets it and the projection reaches it (with the slack).
            reach = dli * radius + sli
            far = (cross > reach) | (dot < -reach) | (dot > dl2i + reach)
            kk, rr = np.divmod(np.flatnonzero(~far), nr)
            g = idx[kk]
            own = ((p_own[g] == rr) | (q_own[g] == rr)) & convex[rr]
            out_k.append(g[~own])
            out_r.append(rr[~own])
        if not out_k:
            return np.empty(0, np.intp), np.empty(0, np.intp)
        k, r = np.concatenate(out_k), np.concatenate(out_r)
        live = ~blocked[k]
        return k[live], r[live]

    @cached_property
    def _ring_rhs(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The (3, r) right-hand factors of the cross and dot products in :meth:`_near_rings`."""
        c, one = self._ring_centre, np.ones(self._n_rings)
        return np.vstack((c[:, 1], c[:, 0], one)), np.vstack((c[:, 0], c[:, 1], one))

    @cached_property
    def _vert_cols(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Contiguous x and y coordinates of every ring vertex."""
        return np.ascontiguousarray(self._verts[:, 0]), np.ascontiguousarray(self._verts[:, 1])

    def _visible(
        self, p: NDArray[np.float64], q: NDArray[np.float64], p_own: NDArray[np.intp], q_own: NDArray[np.intp]
    ) -> NDArray[np.bool_]:
        """Whether each closed segment ``p[k] q[k]`` misses every zone interior and the boundary's
        exterior.  ``p_own[k] >= 0`` says ``p[k]`` is a simple node of that ring whose tangency was checked,
        so contacts with its own two edges at ``p[k]`` are harmless; ``-2`` marks a free point strictly
        outside every zone and inside the boundary; ``-1`` anything else (likewise for ``q``)."""
        m = len(p)
        if m == 0 or len(self._verts) == 0:
            return np.ones(m, bool)
        p_simple, q_simple = p_own != -1, q_own != -1
        degenerate = ~(p_simple & q_simple)
        blocked = np.zeros(m, bool)
        cols = [np.ascontiguousarray(x) for x in (p[:, 0], p[:, 1], q[:, 0], q[:, 1])]
        vx_all, vy_all = self._vert_cols
        parts = []  # (segment, edge start vertex, orientation of edge start, of edge end)
        if self._n_rings:
            k, r = self._near_rings(p, q, p_own, q_own, blocked)
            # Orientation of every vertex of each near ring once; an edge takes those of its two ends.
            pair, vert = _expand(self._ring_off[r], self._ring_len[r])
            seg = k[pair]
            px, py, qx, qy = (c[seg] for c in cols)
            o_v = _orient(px, py, qx, qy, vx_all[vert], vy_all[vert])
            nxt = np.arange(1, len(vert) + 1)
            ends = np.cumsum(self._ring_len[r]) - 1
            nxt[ends] = ends - self._ring_len[r] + 1
            parts.append((seg, vert, o_v, o_v[nxt]))
        if self._bnd_tree is not None:
            alive = np.flatnonzero(~blocked)
            lines = shapely.linestrings(np.stack((p[alive], q[alive]), axis=1))
            kk, e = self._bnd_tree.query(lines)
            seg, vert = alive[kk], e + self._n_zone_edges
            px, py, qx, qy = (c[seg] for c in cols)
            a, b = vert, self._vnext[vert]
            parts.append(
                (
                    seg,
                    vert,
                    _orient(px, py, qx, qy, vx_all[a], vy_all[a]),
                    _orient(px, py, qx, qy, vx_all[b], vy_all[b]),
                )
            )
        for seg, vert, oa, ob in parts:
            oa, ob = oa.astype(np.int16), ob.astype(np.int16)
            side = oa * ob
            # The other two orientations are needed only where the edge's ends are not strictly on
            # one side of the segment's line.
            live = np.flatnonzero(side <= 0)
            k, oa, ob, side, vert = seg[live], oa[live], ob[live], side[live], vert[live]
            b = self._vnext[vert]
            ax, ay, bx, by = vx_all[vert], vy_all[vert], vx_all[b], vy_all[b]
            px, py, qx, qy = (c[k] for c in cols)
            op = _orient(ax, ay, bx, by, px, py).astype(np.int16)
            oq = _orient(ax, ay, bx, by, qx, qy).astype(np.int16)
            ends = op * oq
            crossing = (side < 0) & (ends < 0)
            blocked[k[crossing]] = True
            touch = (ends <= 0) & ~crossing
            a_is_p = (ax == px) & (ay == py)
            b_is_p = (bx == px) & (by == py)
            a_is_q = (ax == qx) & (ay == qy)
            b_is_q = (bx == qx) & (by == qy)
            # An edge meeting the segment only at a simple endpoint it is incident to: the tangency test
            # at that node already proved the segment leaves it outside the zone.
            at_p = (a_is_p & (ob != 0)) | (b_is_p & (oa != 0))
            at_q = (a_is_q & (ob != 0)) | (b_is_q & (oa != 0))
            # The segment *is* a zone edge (between two simple nodes): it runs along the boundary.
            along = ((a_is_p & b_is_q) | (a_is_q & b_is_p)) & p_simple[k] & q_simple[k]
            harmless = (at_p & p_simple[k]) | (at_q & q_simple[k]) | along
            degenerate[k[touch & ~harmless]] = True
        for k in np.flatnonzero(degenerate & ~blocked):
            self._scalar_checks += 1
            blocked[k] = bool(self._index.crossed(p[k], q[k])) or leaves_boundary(p[k], q[k], self.boundary)
        return ~blocked

    def _simple_points(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(m,) bool: whether each point lies strictly outside every zone and strictly inside the
        boundary (so that no edge meets it)."""
        simple = np.ones(len(points), bool)
        if self._n_rings:
            # Rings whose bounding circle may hold the point (float filter with the slack), then exact.
            sp = points - self._origin
            mag = np.abs(sp).max(axis=1, keepdims=True)
            c = self._ring_centre
            dist = np.hypot(sp[:, :1] - c[:, 0], sp[:, 1:] - c[:, 1])
            far = dist > self._ring_radius + _SLACK * (self._extent + mag)
            if not (_FILTER_LO < self._extent < _FILTER_HI):
                far[:] = False
            far &= mag < _FILTER_HI
            pi, ri = np.nonzero(~far)
            simple[pi[self._locate(pi, ri, points=points) >= 0]] = False
        if self.boundary is not None:
            nb = len(self.boundary.rings)
            pi = np.repeat(np.arange(len(points)), nb)
            ri = np.tile(np.arange(self._n_rings, self._n_rings + nb), len(points))
            simple &= np.any(self._locate(pi, ri, points=points).reshape(len(points), nb) > 0, axis=1)
        return simple

    # ----------------------------------------------------------------------------------------------
    # Queries

    def _waypoints(
        self, start: NDArray[np.float64], goal: NDArray[np.float64], simple: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float64]:
        """The shortest route's waypoints between two points already known to lie in free space
        (``simple``: the two points' :meth:`_simple_points`, when known).

        One vectorised visibility test decides the direct segment and the tangent segments from both
        endpoints to the nodes; Dijkstra (scipy.sparse.csgraph) then runs from ``start`` over the
        prepared graph plus its visible nodes, and the goal is joined through the nodes it sees.
        """
        if np.array_equal(start, goal):
            return np.array([start, goal])
        n = len(self.nodes)
        if simple is None:
            simple = self._simple_points(np.stack((start, goal)))
        own_s, own_g = np.where(simple, -2, -1)
        cand = self._tangent_rows(np.stack((start, goal)))
        cand[0, np.all(self.nodes == start, axis=1)] = False
        cand[1, np.all(self.nodes == goal, axis=1)] = False
        cs, cg = np.flatnonzero(cand[0]), np.flatnonzero(cand[1])
        p = np.concatenate(
            (start[None], np.broadcast_to(start, (len(cs), 2)), np.broadcast_to(goal, (len(cg), 2)))
        )
        q = np.concatenate((goal[None], self.nodes[cs], self.nodes[cg]))
        p_own = np.concatenate(([own_s], np.full(len(cs), own_s), np.full(len(cg), own_g)))
        q_own = np.concatenate(([own_g], self._owner[cs], self._owner[cg]))
        seen = self._visible(p, q, p_own, q_own)
        if seen[0]:
            return np.array([start, goal])
        s_idx, g_idx = cs[seen[1 : 1 + len(cs)]], cg[seen[1 + len(cs) :]]
        if s_idx.size and g_idx.size:
            s_dist = np.hypot(*(self.nodes[s_idx] - start).T)
            g_dist = np.hypot(*(self.nodes[g_idx] - goal).T)
            if self.all_pairs:
                total = s_dist[:, None] + self._dist[np.ix_(s_idx, g_idx)] + g_dist
                a, b = np.unravel_index(int(np.argmin(total)), total.shape)
                if np.isfinite(total[a, b]):
                    first, chain = int(s_idx[a]), [int(g_idx[b])]
                    while chain[-1] != first:
                        chain.append(int(self._pred[first, chain[-1]]))
                    return np.concatenate((start[None], self.nodes[chain[::-1]], goal[None]))
                raise self._no_path(start, goal)
            data, indices, indptr = self._csr
            indptr = indptr.copy()
            indptr[-1] += len(s_idx)
            csr = scipy.sparse.csr_matrix(
                (np.concatenate((data, s_dist)), np.concatenate((indices, s_idx.astype(np.int32))), indptr),
                shape=(n + 1, n + 1),
            )
            dist, pred = scipy.sparse.csgraph.dijkstra(
                csr, directed=True, indices=n, return_predecessors=True
            )
            total = dist[g_idx] + g_dist
            best = int(np.argmin(total))
            if np.isfinite(total[best]):
                chain = [int(g_idx[best])]
                while pred[chain[-1]] != n:
                    chain.append(int(pred[chain[-1]]))
                return np.concatenate((start[None], self.nodes[chain[::-1]], goal[None]))
        raise self._no_path(start, goal)

    @staticmethod
    def _no_path(start: NDArray[np.float64], goal: NDArray[np.float64]) -> NoPathError:
        return NoPathError(
            f"goal {tuple(goal.tolist())} is not reachable from start {tuple(start.tolist())}: "
            "zones or the boundary separate them"
        )

    def shortest_path(self, start: ArrayLike, goal: ArrayLike, /) -> Route:
        """The exact shortest route from ``start`` to ``goal`` on this map.

        Parameters
        ----------
        start, goal : (2,) array_like
            Endpoints; they may lie on a zone's boundary, not inside it or within its margin.

        Returns
        -------
        Route
            Planner ``"visibility"``, ``timings["plan"]`` in seconds, and ``info`` with the graph size.

        Raises
        ------
        ValueError
            For non-finite or misshapen endpoints.
        EndpointInZoneError
            If an endpoint lies inside a zone, within its margin or outside the boundary.
        NoPathError
            If zones or the boundary separate ``goal`` from ``start``.

        Time complexity: O(n + s r + c_q + (n + e) log n), see the class.
        """

        t0 = time.perf_counter()
        points = {"start": as_point(start, "start"), "goal": as_point(goal, "goal")}
        simple = self._simple_points(np.stack(list(points.values())))
        ends = dict(points)
        for (which, p), free in zip(points.items(), simple, strict=True):
            if free:  # strictly outside every grown zone and inside the boundary: nothing to report
                continue
            near = self._zone_tree.query(shapely.Point(p))
            zs = tuple(self.zones[int(k)] for k in np.sort(near))
            big = tuple(self.inflated[int(k)] for k in np.sort(near))
            sliver = check_endpoints({which: p}, zs, big, self.margin, self.boundary)[which]
            if sliver:  # keeps the true margin, inside its polygonal approximation: exit straight out
                around = [zs[i] for i in sliver]
                ends[which] = _sliver_exit(
                    which, p, around, self.zones, self.inflated, self.margin, self.boundary
                )
        if any(ends[w] is not points[w] for w in ends):
            simple = self._simple_points(np.stack(list(ends.values())))
        waypoints = self._waypoints(ends["start"], ends["goal"], simple)
        head = [points["start"]] if ends["start"] is not points["start"] else []
        tail = [points["goal"]] if ends["goal"] is not points["goal"] else []
        waypoints = np.concatenate([np.reshape(head, (-1, 2)), waypoints, np.reshape(tail, (-1, 2))])
        info = {"nodes": len(self.nodes), "edges": len(self._weights), "scalar_checks": self._scalar_checks}
        return Route(waypoints, planner="visibility", timings={"plan": time.perf_counter() - t0}, info=info)

    @property
    def edges(self) -> NDArray[np.intp]:
        """(e, 2) int ndarray: the node index pairs ``i < j`` joined by a visibility edge."""
        return np.column_stack(self._pairs)

    @cached_property
    def graph(self) -> nx.Graph:
        """The visibility graph: nodes ``0 .. n-1`` with attribute ``pos`` (x, y), edges with ``weight``."""
        g = nx.Graph()
        g.add_nodes_from((k, {"pos": (float(x), float(y))}) for k, (x, y) in enumerate(self.nodes))
        i, j = self._pairs
        g.add_weighted_edges_from(zip(i.tolist(), j.tolist(), self._weights.tolist(), strict=True))
        return g

    def __repr__(self) -> str:
        n, e = len(self.nodes), len(self._weights)
        return f"VisibilityGraph({len(self.zones)} zones, {n} nodes, {e} edges)"


def shortest_path_brute(
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    zones: Sequence[Zone],
    /,
    *,
    boundary: Zone | None = None,
) -> NDArray[np.float64]:
    """Exact shortest route between two free points, preparing a :class:`VisibilityGraph` for one query.

    Parameters
    ----------
    start, goal : (2,) float64 ndarray
        Points outside every zone's interior and inside the boundary (not checked here).
    zones : sequence of Zone
        Zones already inflated by the margin.
    boundary : Zone, optional

    Returns
    -------
    (m, 2) float64 ndarray

    Raises
    ------
    NoPathError
        If the goal cannot be reached from the start.

    Time complexity: that of preparing a :class:`VisibilityGraph` plus one query.
    """
    return VisibilityGraph(zones, boundary=boundary)._waypoints(
        np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    )
