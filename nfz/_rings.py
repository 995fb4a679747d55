"""Private ring tables of :class:`nfz.VisibilityGraph`: every zone and boundary ring as flat vertex
arrays, their float filters (bounding circles, inner disks) and the exact, vectorised visibility test of
many segments at once.

Nothing here is public: :mod:`nfz.visibility` builds one :class:`Rings` per map and asks it which
segments are visible and which points are free.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from numpy.typing import NDArray

from ._filter import CCW_ERRBOUND, TINY
from ._grid import BoxGrid
from .predicates import orient2d_many
from .validation import leaves_boundary
from .zones import Zone
from .zoneset import ZoneSet

#: Array elements handled per vectorised chunk of the dense filters: small enough for the temporaries to
#: stay in cache (much faster than fresh megabyte arrays), large enough to amortise the calls.
_CHUNK = 1 << 16
#: Relative slack of the float filters that drop or block a (segment, ring) pair without an exact test.
#: It exceeds the rounding error of the few float operations involved a millionfold, so the filters'
#: decisions are certain; it only costs a few more exact tests near the filters' thresholds.
_SLACK = 1e-9
#: A segment is compared with the rings of :attr:`Rings.ring_grid` near its box, not with every ring, when
#: that many times the (cell, ring) incidences its box meets is below the number of rings (a measured
#: cost ratio of the pair filters to the dense matrix ones).
_GRID_COST = 16
#: Edges per ring chunk: the exact test of a segment near a ring looks only at the chunks of the ring
#: whose own bounding circles it meets (a long segment passing a large ring meets few of them).
_CHUNK_EDGES = 8
#: The float filters are used only for coordinates (relative to the map's centre) and segment lengths
#: within these magnitudes, where nothing they compute can under- or overflow.
_FILTER_LO, _FILTER_HI = 1e-100, 1e100
#: Rings of more vertices than this are located against by slabs of about ``_SLAB_EDGES`` edges each.
_SLAB_MIN, _SLAB_EDGES = 32, 4


def _orient(ax: NDArray, ay: NDArray, bx: NDArray, by: NDArray, cx: NDArray, cy: NDArray) -> NDArray[np.int8]:
    """Exact orientation signs from separate coordinate arrays: the float filter of
    :func:`nfz.orient2d_many` inline, and ``orient2d_many`` itself for the triples it cannot decide."""
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        # sure_signs in place: det = left - right, sure where |det| > CCW_ERRBOUND (|left| + |right|) + TINY
        left, right = (bx - ax) * (cy - ay), (by - ay) * (cx - ax)
        det = left - right
        bound = np.abs(left, out=left)
        bound += np.abs(right, out=right)
        bound *= CCW_ERRBOUND
        bound += TINY
        sure = np.abs(det, out=right) > bound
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


def _wedge_enters(
    c: NDArray[np.float64],
    w0: NDArray[np.float64],
    w1: NDArray[np.float64],
    t: NDArray[np.float64],
    turn: NDArray,
) -> NDArray[np.bool_]:
    """Whether the ray ``c[k] -> t[k]`` leaves vertex ``c[k]`` of a counter-clockwise ring (neighbours
    ``w0[k] -> c[k] -> w1[k]``, exact turn ``turn[k]``) into the ring's open interior (not along an
    incident edge): the vectorised wedge test of :func:`nfz.predicates.segment_sides`, exact.

    Along an incident edge the ray and the edge are collinear, and they point the same way exactly
    when their coordinate differences have the same signs (float subtraction keeps the sign).
    """
    o_in = _orient(w0[:, 0], w0[:, 1], c[:, 0], c[:, 1], t[:, 0], t[:, 1])
    o_out = _orient(c[:, 0], c[:, 1], w1[:, 0], w1[:, 1], t[:, 0], t[:, 1])
    d = np.sign(t - c)
    forward = np.einsum("ij,ij->i", d, np.sign(w1 - c)) > 0
    backward = np.einsum("ij,ij->i", d, np.sign(w0 - c)) > 0
    along = ((o_out == 0) & forward) | ((o_in == 0) & backward)
    inside = np.where(
        turn > 0, (o_in > 0) & (o_out > 0), np.where(turn < 0, (o_in > 0) | (o_out > 0), o_out > 0)
    )
    return inside & ~along


@dataclass(frozen=True)
class _Segments:
    """Segments relative to the map's centre, as :meth:`Rings.near_rings` filters them: start ``sp``,
    direction ``d``, length ``dl`` and its square ``dl2``, the filters' ``slack``, the endpoints' rings."""

    sp: NDArray[np.float64]
    d: NDArray[np.float64]
    dl: NDArray[np.float64]
    dl2: NDArray[np.float64]
    slack: NDArray[np.float64]
    p_own: NDArray[np.intp]
    q_own: NDArray[np.intp]

    @cached_property
    def spx(self) -> NDArray[np.float64]:
        return np.ascontiguousarray(self.sp[:, 0])

    @cached_property
    def spy(self) -> NDArray[np.float64]:
        return np.ascontiguousarray(self.sp[:, 1])

    @cached_property
    def dx(self) -> NDArray[np.float64]:
        return np.ascontiguousarray(self.d[:, 0])

    @cached_property
    def dy(self) -> NDArray[np.float64]:
        return np.ascontiguousarray(self.d[:, 1])


class _Slabs:
    """The edges of each ring of more than ``_SLAB_MIN`` vertices in horizontal slabs of equal height
    (about ``_SLAB_EDGES`` edges each), so that locating a point against the ring looks only at the edges
    of its slab.

    An edge is listed in every slab from the one of its lower end's height to the one of its upper end's;
    a point's slab is found by the same float formula, which is monotone in the height, so every edge
    whose closed height range holds the point's is in the point's slab (exactly, whatever the rounding).

    Parameters
    ----------
    verts : (v, 2) float64 ndarray
        Every ring vertex; ``vnext`` gives each one's successor on its ring.
    off, lens : (r,) int ndarray
        Each ring's first vertex and vertex count.

    Time complexity: building O(v + s) for the s (slab, edge) incidences; :meth:`edges` O(m + k) for m
    (point, ring) pairs and the k edges listed in their slabs.
    """

    def __init__(
        self,
        verts: NDArray[np.float64],
        vnext: NDArray[np.intp],
        off: NDArray[np.intp],
        lens: NDArray[np.intp],
    ) -> None:
        self.off, self.lens = off, lens
        count = np.zeros(len(lens), np.intp)
        self.low, self.height = np.zeros(len(lens)), np.ones(len(lens))
        big = np.flatnonzero(lens > _SLAB_MIN)
        if big.size:
            y = verts[:, 1]
            low = np.minimum.reduceat(y, off[big]) if len(y) else np.empty(0)
            top = np.maximum.reduceat(y, off[big]) if len(y) else np.empty(0)
            n = np.maximum(lens[big] // _SLAB_EDGES, 1)
            with np.errstate(over="ignore", invalid="ignore"):
                height = (top - low) / n
            usable = np.isfinite(height) & (height > 0)
            big, low, height, n = big[usable], low[usable], height[usable], n[usable]
            count[big], self.low[big], self.height[big] = n, low, height
        self.count = count
        self.base = np.cumsum(count) - count
        ring, e = _expand(off[big], lens[big])
        ring = big[ring]
        uy, wy = verts[e, 1], verts[vnext[e], 1]
        b0 = self._slab(ring, np.minimum(uy, wy))
        b1 = self._slab(ring, np.maximum(uy, wy))
        run, slab = _expand(self.base[ring] + b0, b1 - b0 + 1)
        order = np.argsort(slab, kind="stable")
        self.items = e[run][order]
        self.start = np.searchsorted(slab[order], np.arange(int(count.sum()) + 1))

    def _slab(self, ring: NDArray[np.intp], y: NDArray[np.float64]) -> NDArray[np.intp]:
        """The slab (within its ring) of heights ``y`` on rings ``ring`` that have slabs."""
        with np.errstate(over="ignore", invalid="ignore"):
            t = np.floor((y - self.low[ring]) / self.height[ring])
        return np.clip(np.nan_to_num(t, nan=0.0), 0, self.count[ring] - 1).astype(np.intp)

    def edges(
        self, point_idx: NDArray[np.intp], ring_idx: NDArray[np.intp], points: NDArray[np.float64]
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """``(pair, edge)``: for each pair ``(points[point_idx[k]], ring_idx[k])`` the edges (start
        vertices) of its ring that may hold the point's height: those of its slab, or every edge of a
        ring without slabs."""
        sliced = self.count[ring_idx] > 0
        plain = np.flatnonzero(~sliced)
        run, e = _expand(self.off[ring_idx[plain]], self.lens[ring_idx[plain]])
        cut = np.flatnonzero(sliced)
        if not cut.size:
            return plain[run], e
        r = ring_idx[cut]
        slab = self.base[r] + self._slab(r, points[point_idx[cut], 1])
        run2, k = _expand(self.start[slab], self.start[slab + 1] - self.start[slab])
        return np.concatenate((plain[run], cut[run2])), np.concatenate((e, self.items[k]))


class Rings:
    """The rings of a map's zones (already inflated) and of its boundary, prepared for exact,
    vectorised point location and segment visibility.

    Parameters
    ----------
    zones : sequence of Zone
        The obstacles.
    boundary : Zone or None
        The flying corridor.

    Attributes
    ----------
    verts : (v, 2) float64 ndarray
        Every ring vertex, zone rings first, then the boundary's; ``vnext``, ``vprev`` and ``vring``
        give each vertex's ring neighbours and its ring, ``turn`` its exact turn (+1 left, -1 right).
    n_rings : int
        Number of zone rings (the boundary's rings follow them).
    zone_rings : list of (m, 2) ndarray
    scalar_checks : int
        How many segments :meth:`visible` had to decide with the exact scalar test so far (only
        against the boundary, and only segments touching it other than at a simple end they leave
        inwards: touching contacts with zones are decided vectorised).
    """

    def __init__(self, zones: Sequence[Zone], boundary: Zone | None) -> None:
        """Flat vertex arrays of every ring (zone rings first, then the boundary's) with each vertex's
        ring, neighbours and exact turn; per zone ring its bounding circle and inner disk (in coordinates
        relative to the map's centre, for the filters of :meth:`near_rings`); a tree of boundary edges."""
        self.boundary = boundary
        self.index = ZoneSet(zones)
        self.scalar_checks = 0
        rings = [r for z in zones for r in z.rings]
        brings = list(boundary.rings) if boundary is not None else []
        self.n_rings, allr = len(rings), rings + brings
        self.ring_zone = np.repeat(np.arange(len(zones)), [len(z.rings) for z in zones]).astype(np.intp)
        lens = np.array([len(r) for r in allr], dtype=np.intp)
        off = (np.cumsum(lens) - lens).astype(np.intp)
        v = np.concatenate(allr) if allr else np.empty((0, 2))
        nv = len(v)
        nxt, prv = np.arange(1, nv + 1), np.arange(-1, nv - 1)
        nxt[off + lens - 1], prv[off] = off, off + lens - 1
        self.verts, self.vnext, self.vprev = v, nxt, prv
        self.vring = np.repeat(np.arange(len(allr)), lens)
        self.zone_rings, self.ring_len_all, self.ring_off_all = rings, lens, off
        self.turn = orient2d_many(v[prv], v, v[nxt]) if nv else np.empty(0, np.int8)
        nr, nze = self.n_rings, int(lens[: self.n_rings].sum())
        self.ring_len, self.ring_off, self.n_zone_edges = lens[:nr], off[:nr], nze
        self.ring_convex = np.minimum.reduceat(self.turn[:nze], off[:nr]) >= 0 if nr else np.empty(0, bool)
        if nr:
            zv = v[:nze]
            self.origin = 0.5 * (zv.min(axis=0) + zv.max(axis=0))
            sv = zv - self.origin
            self.extent = float(np.abs(sv).max())
            centre = np.add.reduceat(sv, off[:nr], axis=0) / lens[:nr, None]
            c_of = centre[self.vring[:nze]]
            self.ring_radius = np.maximum.reduceat(np.hypot(*(sv - c_of).T), off[:nr])
            dist = np.minimum.reduceat(_point_segments_distance(c_of, sv, sv[nxt[:nze]]), off[:nr])
            inside = self.locate(np.arange(nr), np.arange(nr), points=centre, verts=sv) > 0
            # A disk strictly inside the ring when the centre is (else none): a segment passing well
            # within it certainly meets the interior.
            self.ring_inner = np.where(inside, (1 - _SLACK) * dist, 0.0)
            self.ring_centre = centre
            self.ring_cx, self.ring_cy = (np.ascontiguousarray(x) for x in centre.T)
            self._chunks(sv)
        nb = nze
        self.bnd_tree = (
            shapely.STRtree(shapely.linestrings(np.stack((v[nb:], v[nxt[nb:]]), axis=1))) if brings else None
        )

        self.ring_tree = shapely.STRtree([shapely.Polygon(r) for r in rings]) if self.n_rings else None

    def _chunks(self, sv: NDArray[np.float64]) -> None:
        """Each zone ring's edges cut into runs of at most ``_CHUNK_EDGES`` consecutive ones: per chunk
        its ring, first edge (the index of its start vertex), edge count and the bounding circle of its
        vertices (the last edge's end included), relative to the map's centre like :attr:`ring_centre`."""
        lens, off = self.ring_len, self.ring_off
        count = (lens + _CHUNK_EDGES - 1) // _CHUNK_EDGES
        ring, k = _expand(np.zeros(len(lens), np.intp), count)
        first = off[ring] + k * _CHUNK_EDGES
        n_edges = np.minimum(_CHUNK_EDGES, off[ring] + lens[ring] - first)
        self.chunk_ring, self.chunk_off, self.chunk_len = ring, first, n_edges
        chunk, vert = self._chunk_vertices(np.arange(len(ring)))
        centre = (
            np.add.reduceat(sv[vert], np.cumsum(n_edges + 1) - n_edges - 1, axis=0) / (n_edges + 1)[:, None]
        )
        self.chunk_centre = centre
        self.chunk_cx, self.chunk_cy = (np.ascontiguousarray(x) for x in centre.T)
        self.chunk_radius = np.maximum.reduceat(
            np.hypot(*(sv[vert] - centre[chunk]).T), np.cumsum(n_edges + 1) - n_edges - 1
        )

    def _chunk_vertices(self, chunks: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """For chunks ``chunks``: each of their vertices (edge starts in order, then the last edge's end)
        as ``(position in chunks, vertex index)``."""
        n_edges = self.chunk_len[chunks]
        run, vert = _expand(self.chunk_off[chunks], n_edges + 1)
        ends = np.cumsum(n_edges + 1) - 1
        vert[ends] = self.vnext[vert[ends] - 1]
        return run, vert

    def near_chunks(
        self, p: NDArray[np.float64], q: NDArray[np.float64], k: NDArray[np.intp], r: NDArray[np.intp]
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """``(segment, chunk)`` pairs: the chunks of the near rings ``(k, r)`` (from :meth:`near_rings`)
        whose bounding circles the segments ``p[k] q[k]`` may meet, by the float filter of
        :meth:`near_rings` with its slack (every chunk of a segment the filter cannot judge).  Every
        edge of ring ``r`` that meets the closed segment is in one of them."""
        o = self.origin
        first = np.searchsorted(self.chunk_ring, r)
        count = np.searchsorted(self.chunk_ring, r, side="right") - first
        pair, c = _expand(first, count)
        g = k[pair]
        # Per segment once (the same values as per pair), then gathered for the (segment, chunk) pairs.
        sp, sq = p - o, q - o
        d = sq - sp
        dl2 = np.einsum("ij,ij->i", d, d)
        dl = np.sqrt(dl2)
        mag = np.maximum(np.abs(sp).max(axis=1), np.abs(sq).max(axis=1))
        ok = (dl > _FILTER_LO) & (mag < _FILTER_HI) & (_FILTER_LO < self.extent < _FILTER_HI)
        slack = _SLACK * dl * (self.extent + mag)
        spx, spy, dx, dy = (np.ascontiguousarray(a) for a in (sp[:, 0], sp[:, 1], d[:, 0], d[:, 1]))
        dx_g, dy_g, dl_g = dx[g], dy[g], dl[g]
        rel_x = self.chunk_cx[c] - spx[g]
        rel_y = self.chunk_cy[c] - spy[g]
        cross = np.abs(dx_g * rel_y - dy_g * rel_x)
        dot = dx_g * rel_x + dy_g * rel_y
        reach = dl_g * self.chunk_radius[c] + slack[g]
        far = (cross > reach) | (dot < -reach) | (dot > dl2[g] + reach)
        far &= ok[g]
        return g[~far], c[~far]

    def locate(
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
        v = self.verts if verts is None else verts
        out = np.full(len(point_idx), -1, np.int8)
        if not len(point_idx):
            return out
        if verts is None:
            pair, e = self.slabs.edges(point_idx, ring_idx, points)
        else:
            pair, e = _expand(self.ring_off_all[ring_idx], self.ring_len_all[ring_idx])
        u, w, p = v[e], v[self.vnext[e]], points[point_idx[pair]]
        # Only an edge whose closed y range holds the point's can hold the point or cross its ray.
        span = (np.minimum(u[:, 1], w[:, 1]) <= p[:, 1]) & (p[:, 1] <= np.maximum(u[:, 1], w[:, 1]))
        pair, u, w, p = pair[span], u[span], w[span], p[span]
        o = _orient(u[:, 0], u[:, 1], w[:, 0], w[:, 1], p[:, 0], p[:, 1])
        box = np.all((np.minimum(u, w) <= p) & (p <= np.maximum(u, w)), axis=1)
        on = np.bincount(pair[(o == 0) & box], minlength=len(point_idx)) > 0
        up = (u[:, 1] <= p[:, 1]) & (w[:, 1] > p[:, 1]) & (o > 0)
        down = (w[:, 1] <= p[:, 1]) & (u[:, 1] > p[:, 1]) & (o < 0)
        winding = np.bincount(pair, weights=up.astype(float) - down, minlength=len(point_idx))
        out[winding != 0] = 1
        out[on] = 0
        return out

    def _segments(
        self,
        p: NDArray[np.float64],
        q: NDArray[np.float64],
        p_own: NDArray[np.intp],
        q_own: NDArray[np.intp],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], _Segments]:
        """The segments ``p -> q`` shifted to the origin, as :meth:`near_rings`' filters use them:
        ``(sp, sq, mag, ok, seg)`` with ``mag`` the largest coordinate magnitude of each, ``ok`` where the
        float filter applies (length and magnitudes within its range) and ``seg`` their filter values."""
        o = self.origin
        sp, sq = p - o, q - o
        d = sq - sp
        dl2 = np.einsum("ij,ij->i", d, d)
        dl = np.sqrt(dl2)
        mag = np.maximum(
            np.maximum(np.abs(sp[:, 0]), np.abs(sp[:, 1])), np.maximum(np.abs(sq[:, 0]), np.abs(sq[:, 1]))
        )
        ok = (dl > _FILTER_LO) & (mag < _FILTER_HI) & (_FILTER_LO < self.extent < _FILTER_HI)
        slack = _SLACK * dl * (self.extent + mag)  # in units of the cross and dot products
        return sp, sq, mag, ok, _Segments(sp, d, dl, dl2, slack, p_own, q_own)

    def near_rings(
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
        its bounding circle, both by the slack ``_SLACK`` relative to the coordinates' magnitude.  Only
        the rings that :attr:`ring_grid` finds near a segment's box are compared with it.

        Time complexity: O(m + c log c) for m segments and the c (segment, ring) pairs of the grid.
        """
        nr = self.n_rings
        sp, sq, mag, ok, seg = self._segments(p, q, p_own, q_own)
        bad = np.flatnonzero(~ok)  # no float filter: every ring is a candidate
        out_k, out_r = [np.repeat(bad, nr)], [np.tile(np.arange(nr), bad.size)]
        good = np.flatnonzero(ok)
        # Short segments: the rings whose bounding circle's box meets the segment's box (padded far beyond
        # rounding), from the grid; long ones (whose boxes cover many cells): every ring, as matrices.
        grid = self.ring_grid
        pad = (2 * _SLACK * (self.extent + mag[good]))[:, None]
        lo = np.minimum(sp[good], sq[good]) - pad
        hi = np.maximum(sp[good], sq[good]) + pad
        box_cost = grid.incidences(lo, hi)
        line_cost = grid.along_incidences(sp[good], sq[good], pad[:, 0])
        short = (box_cost * _GRID_COST < nr) & (box_cost <= line_cost)
        lo_s, hi_s, good_s = lo[short], hi[short], good[short]
        for s in range(0, len(good_s), _CHUNK):
            sl = slice(s, s + _CHUNK)
            kk, rr = grid.pairs(lo_s[sl], hi_s[sl])
            k, r = self._near_pairs(good_s[sl][kk], rr, seg, blocked)
            out_k.append(k)
            out_r.append(r)
        # Longer segments: the rings of the cells along them (each pair once), unless that costs more
        # than the dense matrices.
        long, pad_l, cost = good[~short], pad[~short, 0], line_cost[~short]
        line = cost * _GRID_COST < nr
        long_l, pad_l, cost = long[line], pad_l[line], cost[line]
        edges = np.searchsorted(
            np.cumsum(cost), np.arange(1, int(cost.sum() // (4 * _CHUNK)) + 1) * 4 * _CHUNK
        )
        for part in np.split(np.arange(len(long_l)), edges):
            if not part.size:
                continue
            kk, rr = grid.along(sp[long_l[part]], sq[long_l[part]], pad_l[part])
            k, r = self._near_pairs(long_l[part][kk], rr, seg, blocked)
            key = np.unique(k.astype(np.int64) * nr + r)
            out_k.append((key // nr).astype(np.intp))
            out_r.append((key % nr).astype(np.intp))
        k, r = self._near_dense(long[~line], seg, blocked)
        out_k.append(k)
        out_r.append(r)
        k, r = np.concatenate(out_k), np.concatenate(out_r)
        live = ~blocked[k]
        return k[live], r[live]

    def _near_dense(
        self, long: NDArray[np.intp], seg: _Segments, blocked: NDArray[np.bool_]
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """The filters of :meth:`_near_pairs` for segments ``long`` against every ring (cheaper than the
        grid for segments whose boxes cover much of the map): first only the lateral one, as one small
        matrix product per block of segments, then :meth:`_near_pairs` on the pairs it keeps.

        The lateral filter compares the distance from each ring's centre to the segment's line, along
        the unit normal ``d / |d|``, with the ring's radius plus ``slack / |d|`` (the slack of
        :meth:`_near_pairs` in these units).  Its rounding, like theirs, is far below that slack, so a
        pair it drops misses the bounding circle; the pairs it keeps get the full filters."""
        nr, sp, d = self.n_rings, seg.sp[long], seg.d[long]
        with np.errstate(invalid="ignore", divide="ignore"):
            n = d / seg.dl[long, None]
        # |n x (c - sp)| for every ring centre c: (n_x, -n_y, n_y sp_x - n_x sp_y) . (c_y, c_x, 1).
        lhs = np.column_stack((n[:, 0], -n[:, 1], n[:, 1] * sp[:, 0] - n[:, 0] * sp[:, 1]))
        c = self.ring_centre
        rhs = np.vstack((c[:, 1], c[:, 0], np.ones(nr)))
        tol = seg.slack[long] / seg.dl[long]
        radius = self.ring_radius
        out_k, out_r = [np.empty(0, np.intp)], [np.empty(0, np.intp)]
        rows = max(1, _CHUNK // max(nr, 1))
        for s in range(0, len(long), rows):
            b = slice(s, s + rows)
            lateral = lhs[b] @ rhs
            np.abs(lateral, out=lateral)
            lateral -= radius
            kk, rr = np.nonzero(lateral <= tol[b, None])
            k, r = self._near_pairs(long[b][kk], rr, seg, blocked)
            out_k.append(k)
            out_r.append(r)
        return np.concatenate(out_k), np.concatenate(out_r)

    def _near_pairs(
        self, g: NDArray[np.intp], rr: NDArray[np.intp], seg: _Segments, blocked: NDArray[np.bool_]
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """The float filters of :meth:`near_rings` on (segment ``g[t]``, ring ``rr[t]``) pairs: marks
        the segments through an inner disk in ``blocked``; returns the pairs near a bounding circle."""
        # cross = d x (c - sp) and dot = d . (c - sp) for each pair (gathered column by column).
        rel_x, rel_y = self.ring_cx[rr] - seg.spx[g], self.ring_cy[rr] - seg.spy[g]
        dx, dy = seg.dx[g], seg.dy[g]
        cross = np.abs(dx * rel_y - dy * rel_x)
        dot = dx * rel_x + dy * rel_y
        dli, sli, dl2i = seg.dl[g], seg.slack[g], seg.dl2[g]
        # Through an inner disk: the line passes within it and the foot of the centre lies on the
        # segment, both with the slack.
        through = (cross < dli * self.ring_inner[rr] - sli) & (dot > sli) & (dot < dl2i - sli)
        blocked[g[through]] = True
        # Near the bounding circle: the line meets it and the projection reaches it (with the slack).
        reach = dli * self.ring_radius[rr] + sli
        far = (cross > reach) | (dot < -reach) | (dot > dl2i + reach)
        own = ((seg.p_own[g] == rr) | (seg.q_own[g] == rr)) & self.ring_convex[rr]
        keep = ~far & ~own & ~blocked[g]
        return g[keep], rr[keep]

    @cached_property
    def slabs(self) -> _Slabs:
        """The edges of every ring (the boundary's too) bucketed by height, for :meth:`locate`."""
        return _Slabs(self.verts, self.vnext, self.ring_off_all, self.ring_len_all)

    @cached_property
    def ring_grid(self) -> BoxGrid:
        """A grid of the zone rings' bounding-circle boxes (relative to the map's centre), padded."""
        pad = (self.ring_radius * 1e-12 + 1e-12 * self.extent)[:, None]
        reach = self.ring_radius[:, None] + pad
        return BoxGrid(self.ring_centre - reach, self.ring_centre + reach)

    @cached_property
    def ring_boxes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """((r, 2), (r, 2)) float64: each zone ring's exact bounding box, lower and upper corners."""
        zv, off = self.verts[: self.n_zone_edges], self.ring_off
        if not self.n_rings:
            return np.empty((0, 2)), np.empty((0, 2))
        return np.minimum.reduceat(zv, off, axis=0), np.maximum.reduceat(zv, off, axis=0)

    @cached_property
    def vert_cols(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Contiguous x and y coordinates of every ring vertex."""
        return np.ascontiguousarray(self.verts[:, 0]), np.ascontiguousarray(self.verts[:, 1])

    def visible(
        self, p: NDArray[np.float64], q: NDArray[np.float64], p_own: NDArray[np.intp], q_own: NDArray[np.intp]
    ) -> NDArray[np.bool_]:
        """Whether each closed segment ``p[k] q[k]`` misses every zone interior and the boundary's
        exterior.  ``p_own[k] >= 0`` says ``p[k]`` is a simple node of that ring whose tangency was checked,
        so contacts with its own two edges at ``p[k]`` are harmless; ``-2`` marks a free point strictly
        outside every zone and inside the boundary; ``-1`` anything else (likewise for ``q``)."""
        m = len(p)
        if m == 0 or len(self.verts) == 0:
            return np.ones(m, bool)
        p_simple, q_simple = p_own != -1, q_own != -1
        degenerate = ~(p_simple & q_simple)
        blocked = np.zeros(m, bool)
        cols = [np.ascontiguousarray(x) for x in (p[:, 0], p[:, 1], q[:, 0], q[:, 1])]
        vx_all, vy_all = self.vert_cols
        parts = []  # (segment, edge start vertex, orientation of edge start, of edge end)
        near_k = near_r = np.empty(0, np.intp)
        if self.n_rings:
            near_k, near_r = self.near_rings(p, q, p_own, q_own, blocked)
            k, c = self.near_chunks(p, q, near_k, near_r)
            # Orientation of every vertex of each near chunk once; an edge takes those of its two ends.
            pair, vert = self._chunk_vertices(c)
            seg = k[pair]
            px, py, qx, qy = (col[seg] for col in cols)
            o_v = _orient(px, py, qx, qy, vx_all[vert], vy_all[vert])
            edge = np.ones(len(vert), bool)
            edge[np.cumsum(self.chunk_len[c] + 1) - 1] = False
            at = np.flatnonzero(edge)
            parts.append((seg[at], vert[at], o_v[at], o_v[at + 1]))
        # Segments with a contact with the boundary that their ends' tangency does not settle.
        bnd_contact, bnd_part = np.zeros(m, bool), len(parts)
        if self.bnd_tree is not None:
            alive = np.flatnonzero(~blocked)
            lines = shapely.linestrings(np.stack((p[alive], q[alive]), axis=1))
            kk, e = self.bnd_tree.query(lines)
            seg, vert = alive[kk], e + self.n_zone_edges
            px, py, qx, qy = (c[seg] for c in cols)
            a, b = vert, self.vnext[vert]
            parts.append(
                (
                    seg,
                    vert,
                    _orient(px, py, qx, qy, vx_all[a], vy_all[a]),
                    _orient(px, py, qx, qy, vx_all[b], vy_all[b]),
                )
            )
        for part, (seg, vert, oa, ob) in enumerate(parts):
            oa, ob = oa.astype(np.int16), ob.astype(np.int16)
            side = oa * ob
            # The other two orientations are needed only where the edge's ends are not strictly on
            # one side of the segment's line.
            live = np.flatnonzero(side <= 0)
            k, oa, ob, side, vert = seg[live], oa[live], ob[live], side[live], vert[live]
            b = self.vnext[vert]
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
            if part == bnd_part:
                bnd_contact[k[touch & ~harmless]] = True
        todo = np.flatnonzero(degenerate & ~blocked)
        if todo.size and self.n_rings:
            # The degenerate contacts with zone rings, decided exactly and at once (no edge is crossed).
            seg, vert, o_a, o_b = parts[0]
            pending = np.zeros(m, bool)
            pending[todo] = True
            rows, mine = pending[seg], pending[near_k]
            enters = self._enters_touching(
                p, q, todo, (seg[rows], vert[rows], o_a[rows], o_b[rows]), near_k[mine], near_r[mine]
            )
            blocked[todo[enters]] = True
            todo = todo[~enters]
        if self.boundary is not None and todo.size:
            # A segment meeting no boundary edge but at a simple end it leaves inwards stays in one face
            # of the boundary: inside when an end lies strictly inside a boundary ring (exact location).
            clear = todo[~bnd_contact[todo]]
            inside = self.inside_boundary(p[clear]) | self.inside_boundary(q[clear])
            todo = np.concatenate((todo[bnd_contact[todo]], clear[~inside]))
            for k in todo:
                self.scalar_checks += 1
                blocked[k] = leaves_boundary(p[k], q[k], self.boundary)
        return ~blocked

    def _enters_touching(
        self,
        p: NDArray[np.float64],
        q: NDArray[np.float64],
        todo: NDArray[np.intp],
        contacts: tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int8], NDArray[np.int8]],
        pair_k: NDArray[np.intp],
        pair_r: NDArray[np.intp],
    ) -> NDArray[np.bool_]:
        """(t,) bool: whether each closed segment ``p[todo[t]] q[todo[t]]``, which properly crosses no
        edge of its near rings, meets the interior of one of them (exact, vectorised).

        ``contacts`` holds the segments' near ring edges ``(seg, vert, o_a, o_b)``: segment, the edge's
        start vertex and the exact orientations ``orient(p, q, .)`` of its start and its end;
        ``(pair_k, pair_r)`` the segments' near rings.

        A segment that crosses no edge of a ring meets the ring's boundary only at *contacts*: the
        ring's vertices on it, and its endpoints when they lie on an edge.  Between two consecutive
        contacts it stays in one face, which the ring's wedge at either contact decides exactly
        (:func:`nfz.predicates.segment_sides` does the same for one segment, contact by contact); so it
        meets the interior when, at some contact, the direction to ``p`` or to ``q`` enters the ring, or,
        touching nothing, when ``p`` lies strictly inside.
        """
        pos = np.full(len(p), -1, np.intp)
        pos[todo] = np.arange(len(todo))
        enters = np.zeros(len(todo), bool)
        seg, vert, o_v, o_w = contacts
        v = self.verts
        # A ring vertex on the closed segment: the ring's wedge at it, towards p and towards q.
        c = v[vert]
        on = (o_v == 0) & np.all(
            (np.minimum(p[seg], q[seg]) <= c) & (c <= np.maximum(p[seg], q[seg])), axis=1
        )
        k, c_idx = seg[on], vert[on]
        for t in (p[k], q[k]):
            away = np.any(t != v[c_idx], axis=1)
            hit = _wedge_enters(
                v[c_idx[away]],
                v[self.vprev[c_idx[away]]],
                v[self.vnext[c_idx[away]]],
                t[away],
                self.turn[c_idx[away]],
            )
            enters[pos[k[away][hit]]] = True
        # An endpoint inside an edge (not at its ends): the edge's side of the other endpoint.
        nxt = self.vnext[vert]
        straddle = o_v.astype(np.int16) * o_w <= 0
        k, a, b = seg[straddle], vert[straddle], nxt[straddle]
        ax, ay, bx, by = v[a, 0], v[a, 1], v[b, 0], v[b, 1]
        for s, t in ((p[k], q[k]), (q[k], p[k])):
            o_s = _orient(ax, ay, bx, by, s[:, 0], s[:, 1])
            inside_edge = (
                (o_s == 0)
                & np.all((np.minimum(v[a], v[b]) <= s) & (s <= np.maximum(v[a], v[b])), axis=1)
                & np.any(s != v[a], axis=1)
                & np.any(s != v[b], axis=1)
            )
            i = np.flatnonzero(inside_edge)
            o_t = _orient(ax[i], ay[i], bx[i], by[i], t[i, 0], t[i, 1])
            enters[pos[k[i[o_t > 0]]]] = True
        # p strictly inside a ring (possible only when the segment touches nothing of it): exact location
        # against the rings whose exact bounding box holds p.
        lo, hi = self.ring_boxes
        pk = p[pair_k]
        inbox = np.all((lo[pair_r] <= pk) & (pk <= hi[pair_r]), axis=1)
        kk, rr = pair_k[inbox], pair_r[inbox]
        inside = self.locate(kk, rr, points=p) > 0
        enters[pos[kk[inside]]] = True
        return enters

    def free_points(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(m,) bool: whether each point lies strictly outside every zone and strictly inside the
        boundary (so that no edge meets it)."""
        simple = np.ones(len(points), bool)
        if self.n_rings:
            # Rings whose bounding circle may hold the point (float filter with the slack), then exact.
            sp = points - self.origin
            mag = np.abs(sp).max(axis=1, keepdims=True)
            c = self.ring_centre
            dist = np.hypot(sp[:, :1] - c[:, 0], sp[:, 1:] - c[:, 1])
            far = dist > self.ring_radius + _SLACK * (self.extent + mag)
            if not (_FILTER_LO < self.extent < _FILTER_HI):
                far[:] = False
            far &= mag < _FILTER_HI
            pi, ri = np.nonzero(~far)
            simple[pi[self.locate(pi, ri, points=points) >= 0]] = False
        if self.boundary is not None:
            simple &= self.inside_boundary(points)
        return simple

    def inside_boundary(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(m,) bool: whether each point lies strictly inside one of the boundary's rings (exact; all
        true without a boundary)."""
        if self.boundary is None or not len(points):
            return np.ones(len(points), bool)
        nb = len(self.boundary.rings)
        pi = np.repeat(np.arange(len(points)), nb)
        ri = np.tile(np.arange(self.n_rings, self.n_rings + nb), len(points))
        return np.any(self.locate(pi, ri, points=points).reshape(len(points), nb) > 0, axis=1)
