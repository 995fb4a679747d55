"""Shadow radii: how far a point can see in each direction before a zone certainly blocks the view
(private, the candidate pruning of :class:`nfz.VisibilityGraph`).

The directions around a point are cut into ``BINS`` equal angular bins.  Each zone ring whose centre lies
strictly inside it has an *inner disk* (:attr:`nfz._rings.Rings.ring_inner`, strictly inside the ring).
A disk of centre ``c`` and radius ``rho`` at distance ``d`` from a point ``v`` blocks every segment from
``v`` whose direction is within ``asin(rho / d)`` of the direction of ``c`` and whose length is at least
``d``: the foot of ``c`` on that segment lies on the segment and strictly inside the disk.  A ring that
is star-shaped about its centre blocks, likewise, every segment from a point outside it whose direction
is strictly inside the angular extent of its vertices and whose length reaches its farthest vertex
(each fan triangle from the centre holds the centre's direction, so such a direction is strictly inside
one triangle's extent, or runs along a fan edge through the interior).  Rings without such a polygon get
more inner disks.  When the union
of such angular intervals of the disks within distance ``r`` covers a whole bin, every segment from ``v``
in that bin longer than ``r`` is blocked: ``r`` is the bin's *shadow radius*.  A node pair farther apart
than the shadow radius of either end (in the bin of the other) is therefore never an edge, and pruning it
is exact.  Angles and distances are compared with slacks (1e-9 radians, relative 1e-9) far above their
rounding errors, and only for point pairs farther apart than ``1e-4`` of the map's extent, so every
pruning decision is certain; everything not pruned goes to the exact visibility test.

Candidate pairs are enumerated without looking at all ``n^2`` pairs: for each of ``WEDGES`` coarse
direction wedges, the points that need it (whose tangent directions meet it) query a k-d tree of the
points that need the opposite wedge, for those inside a thin box around the wedge up to their shadow
radius (capped by where the wedge leaves the nodes' bounding box).  Each pair is found only from its end
of smaller reach in the pair's wedges, so a point whose bin is still open (reach: the box's exit) looks
only among the points that reach as far back, in nested trees of the points by reach.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ._rings import _FILTER_HI, _FILTER_LO, Rings
from ._tangency import Nodes

__all__ = ["BINS", "WEDGES", "Pruned", "Shadows", "exit_radii"]

#: Angular bins of the shadow radii.
BINS = 256
#: Coarse wedges of the candidate enumeration (each ``BINS // WEDGES`` bins).
WEDGES = 64
_W = 2 * np.pi / BINS
_TWO_PI = 2 * np.pi
#: Angular slack (radians) and relative distance slack of every pruning decision.
_ANGLE_SLACK = 1e-9
_REL_SLACK = 1e-9
#: Point pairs closer than this fraction of the map's extent are never pruned (angles lose accuracy).
_NEAR = 1e-4
#: Inner disks kept per ring without an occluding polygon (besides the one about its centre).
_MORE_DISKS = 6
#: Vertices of the occluding polygon kept for a convex ring (more would cost more than they hide).
_OCCLUDER = 12
#: A convex ring's own angular extent is used only from points closer to its centre than this many
#: times its bounding radius (farther away its inner disk hides nearly as much, at a fraction of the cost).
_POLYGON_REACH = 4.0
#: Shadow radii are searched up to this many times the median spacing of the zone centres; a bin still
#: open there stays open (its pairs are then left to the exact test).
_MAX_SEARCH = 16.0
#: The shadow radii of a query's two endpoints are searched this much farther (they are only two points,
#: and each one bin closed prunes many long candidate segments).
_ENDPOINT_SEARCH = 8 * _MAX_SEARCH
#: Ratio of the largest to the smallest reach of the points that share one box query of the candidate
#: enumeration (smaller: more queries, less waste).
_GROUP = 2**0.5
#: Ratio of the reach thresholds of the nested target trees of the candidate enumeration.
_LEVEL = 4.0
#: Tolerance of GEOS's maximum inscribed circle, relative to the ring's bounding radius (its centre is
#: only a proposal: the disk's radius is its distance to the ring).
_MIC_TOLERANCE = 1e-2
#: Points per block of :meth:`Shadows.radii` (bounds its (point, occluder) tables).
_RADII_BLOCK = 512
#: Points per block of :func:`exit_radii` (its (point, bin) temporaries stay in cache).
_EXIT_BLOCK = 256
#: :meth:`Shadows.radii` tells the intervals that meet an open bin bin by bin while their bins are fewer
#: than this many times its table of open bins (a cumulative count per point).
_BY_BIN = 0.2
#: The first search radius of :meth:`Shadows.radii`, in occluder spacings.
_FIRST_SEARCH = 1.0
#: Ratio of successive search radii of :meth:`Shadows.radii` (a bin's radius is at most this much more
#: than the distance its cover needs).
_GROWTH = 1.5


def _runs(counts: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """For consecutive runs of ``counts[t]`` elements: each element's run and its offset in the run."""
    run = np.repeat(np.arange(len(counts)), counts)
    first = np.cumsum(counts) - counts
    return run, np.arange(len(run)) - first[run]


def _angle(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Directions of vectors in ``[0, 2 pi)``."""
    return np.mod(np.arctan2(v[:, 1], v[:, 0]), _TWO_PI)


def _bins_of(theta: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The bins of directions ``theta`` pushed back and forth by the angular slack (equal unless
    ``theta`` lies near a bin edge)."""
    lo = np.floor((theta - _ANGLE_SLACK) / _W).astype(np.intp) % BINS
    hi = np.floor((theta + _ANGLE_SLACK) / _W).astype(np.intp) % BINS
    return lo, hi


class Shadows:
    """The occluders of a map for shadow radii of points: each ring's inner disk, its occluding polygon
    when star-shaped about its centre (:meth:`_occluders`), and more inner disks for the rings without
    one (:meth:`_more_disks`), all in coordinates relative to the map's centre.

    Parameters
    ----------
    rings : Rings
        The map's ring tables.

    Attributes
    ----------
    usable : bool
        Whether the float filters apply (the map's extent is within their range and it has occluders);
        if not, nothing may be pruned.
    centre, radius : (o,) float64 ndarrays
        Occluder centres ((o, 2)) and inner-disk radii (0 for none), rings first.
    star : (o,) bool ndarray
        Whether the occluder's polygon (``verts[off[i] : off[i] + len[i]]``) is used.
    """

    def __init__(self, rings: Rings) -> None:
        self.rings = rings
        nr = rings.n_rings
        self.usable = bool(nr) and _FILTER_LO < getattr(rings, "extent", 0.0) < _FILTER_HI
        if not self.usable:
            return
        self.extent = rings.extent
        # Occluders: every ring's inner disk (when not tiny) and its occluding polygon (_occluders).
        disk = rings.ring_inner > _NEAR * self.extent
        self.centre = rings.ring_centre
        self.radius = np.where(disk, rings.ring_inner * (1 - 1e-7), 0.0)
        self.outer = rings.ring_radius
        self._occluders(rings)
        self.spacing = (
            float(np.median(cKDTree(self.centre).query(self.centre, k=2)[0][:, 1])) if nr > 1 else self.extent
        )
        self._more_disks(rings)
        self.usable = bool((self.radius > 0).any() or self.star.any())
        if self.usable:
            self.tree = cKDTree(self.centre)
        # Contiguous coordinate columns for the gathers of :meth:`_intervals`.
        self.cx, self.cy = (np.ascontiguousarray(x) for x in self.centre.T)
        self.vx, self.vy = (np.ascontiguousarray(x) for x in self.verts.T)

    def _more_disks(self, rings: Rings) -> None:
        """More inner disks for the rings that have no occluding polygon: around the centre of GEOS's
        maximum inscribed circle and of the triangles of a constrained Delaunay triangulation (only
        proposals), each with radius ``(1 - _SLACK)`` times its float distance to the ring (GEOS's: its
        rounding is far below that slack wherever the disk is not tiny) and kept when its centre is
        exactly inside and the disk not tiny: the ``_MORE_DISKS`` largest per ring (among the
        ``2 * _MORE_DISKS`` largest proposals).  They are appended to the occluder tables as disks
        without polygon."""
        todo = np.flatnonzero(~self.star)
        if not todo.size:
            return
        shells = [self.rings.zone_rings[r] - rings.origin for r in todo]
        polys = [shapely.Polygon(x) for x in shells]
        centres, owner = [], []
        mic = shapely.get_coordinates(
            shapely.get_point(shapely.maximum_inscribed_circle(polys, _MIC_TOLERANCE * self.outer[todo]), 0)
        )
        centres.append(mic)
        owner.append(np.arange(len(todo)))
        tri = shapely.constrained_delaunay_triangles(polys)
        parts, index = shapely.get_parts(tri, return_index=True)
        centres.append(shapely.get_coordinates(shapely.centroid(parts)))
        owner.append(index)
        c, k = np.concatenate(centres), np.concatenate(owner)
        lines = np.array([shapely.LinearRing(x) for x in shells], dtype=object)
        dist = shapely.distance(shapely.points(c), lines[k]) * (1 - 1e-9)
        ring = todo[k]
        keep = np.isfinite(dist) & (dist > max(_NEAR * self.extent, 0.0))
        c, ring, dist = c[keep], ring[keep], dist[keep]

        def best(count: int) -> NDArray[np.bool_]:
            order = np.lexsort((-dist, ring))
            rank = np.arange(len(ring)) - np.searchsorted(ring[order], ring[order])
            out = np.zeros(len(ring), bool)
            out[order[rank < count]] = True
            return out

        keep = best(2 * _MORE_DISKS)
        c, ring, dist = c[keep], ring[keep], dist[keep]
        sv = self.rings.verts - rings.origin
        keep = rings.locate(np.arange(len(c)), ring, points=c, verts=sv) > 0
        c, ring, dist = c[keep], ring[keep], dist[keep]
        keep = best(_MORE_DISKS)
        c, dist = c[keep], dist[keep] * (1 - 1e-7)
        m = len(c)
        self.centre = np.concatenate((self.centre, c))
        self.radius = np.concatenate((self.radius, dist))
        self.outer = np.concatenate((self.outer, dist))
        self.star = np.concatenate((self.star, np.zeros(m, bool)))
        self.len = np.concatenate((self.len, np.zeros(m, self.len.dtype)))
        self.off = np.concatenate((self.off, np.zeros(m, self.off.dtype)))

    def _occluders(self, rings: Rings) -> None:
        """Each ring's occluding polygon: the ring itself, or for a convex ring of more than ``_OCCLUDER``
        vertices that many of its vertices evenly spaced (a convex polygon inside it), or none for a
        larger non-convex ring; kept (``star``) when certainly star-shaped about the ring's centre
        (every edge turns clearly left seen from it, by a relative margin far above rounding), so that
        the triangles fanning from the centre to its edges make it up."""
        lens, off = rings.ring_len, rings.ring_off
        small = lens <= _OCCLUDER
        count = np.where(small, lens, np.where(rings.ring_convex, _OCCLUDER, 0))
        ring, k = _runs(count)
        pick = off[ring] + np.where(small[ring], k, (k * lens[ring]) // np.maximum(count[ring], 1))
        self.verts = rings.verts[pick] - rings.origin
        self.len = count
        self.off = np.cumsum(count) - count
        nxt = np.arange(1, len(pick) + 1)
        last = self.off + count - 1
        nxt[last[count > 0]] = self.off[count > 0]
        c = self.centre[ring]
        a, b = self.verts - c, self.verts[nxt] - c
        det = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        sure = det > 1e-6 * np.hypot(a[:, 0], a[:, 1]) * np.hypot(b[:, 0], b[:, 1])
        star = np.zeros(len(lens), bool)
        has = count > 0
        if has.any():
            star[has] = np.minimum.reduceat(sure, self.off[has])
        self.star = star

    def _intervals(
        self, points: NDArray[np.float64], pt: NDArray[np.intp], ring: NDArray[np.intp]
    ) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Angular intervals ``(point, middle, half-width, reach)`` blocked by occluder ``ring[t]`` for
        the segments from ``points[pt[t]]`` longer than ``reach``: its inner disk's (reach: the centre's
        distance), and for a ring star-shaped about its centre (within ``_POLYGON_REACH`` of its outer
        radius) its own angular extent (reach: its farthest vertex), both shrunk by the slack and the
        polygon's reach grown by it."""
        px, py = np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1])
        rx, ry = self.cx[ring] - px[pt], self.cy[ring] - py[pt]
        d = np.hypot(rx, ry)
        phi = np.mod(np.arctan2(ry, rx), _TWO_PI)
        # Inner disks: the segments from the point within asin(radius / d) of the centre's direction
        # and at least d long pass through the disk.
        radius = self.radius[ring]
        disk = np.flatnonzero((radius > 0) & (d > radius * (1 + 1e-6)))
        half = np.arcsin(np.minimum(radius[disk] / d[disk], 1.0)) - _ANGLE_SLACK
        out_pt, out_mid, out_half, out_reach = [pt[disk]], [phi[disk]], [half], [d[disk]]
        # Star-shaped rings: every fan triangle (centre, edge) holds the centre's direction in its angular
        # extent, so a ray strictly inside the extent of the vertices is strictly inside one triangle's
        # (or runs along a fan edge through the interior) and enters the zone before the farthest vertex.
        cv = np.flatnonzero(self.star[ring] & (d > 0) & (d < _POLYGON_REACH * self.outer[ring]))
        if cv.size:
            lens = self.len[ring[cv]]
            run, k = _runs(lens)
            vert = self.off[ring[cv]][run] + k
            bx, by = rx[cv][run], ry[cv][run]
            p_cv = pt[cv][run]
            wx, wy = self.vx[vert] - px[p_cv], self.vy[vert] - py[p_cv]
            a = np.arctan2(bx * wy - by * wx, bx * wx + by * wy)
            first = np.cumsum(lens) - lens
            amin, amax = np.minimum.reduceat(a, first), np.maximum.reduceat(a, first)
            dmax = np.maximum.reduceat(np.hypot(wx, wy), first)
            ok = amax - amin < np.pi - 1e-6
            cv, amin, amax, dmax = cv[ok], amin[ok], amax[ok], dmax[ok]
            out_pt.append(pt[cv])
            out_mid.append(phi[cv] + 0.5 * (amin + amax))
            out_half.append(0.5 * (amax - amin) - _ANGLE_SLACK)
            out_reach.append(np.maximum(dmax, d[cv]) * (1 + 1e-6))
        pt, mid, half, reach = (np.concatenate(x) for x in (out_pt, out_mid, out_half, out_reach))
        good = half > 0
        return pt[good], mid[good], half[good], reach[good]

    def radii(
        self,
        points: NDArray[np.float64],
        needed: NDArray[np.bool_],
        cap: NDArray[np.float64],
        *,
        reach: float = _MAX_SEARCH,
    ) -> NDArray[np.float32]:
        """Shadow radii of ``points`` (relative to the map's centre, (m, 2)) in their needed bins.

        The search radius ``r`` grows by ``_GROWTH`` from ``_FIRST_SEARCH`` occluder spacings; a bin's radius
        is (just over) the first ``r`` at which the intervals of the occluders that block beyond ``r``
        cover it.  Each round looks up only the occluders new to the annulus it adds, and keeps only the
        intervals that meet a bin still open (needed, uncovered, ``cap`` beyond ``r``): a bin's cover
        needs no interval that misses it.

        Parameters
        ----------
        points : (m, 2) float64 ndarray
        needed : (m, BINS) bool ndarray
            The bins that matter for each point; the others are left infinite.
        cap : (m, BINS) float64 ndarray
            Stop searching a bin once ``cap <= r`` there (it is then left infinite).
        reach : float, default ``_MAX_SEARCH``
            Stop searching at this many times the occluders' spacing (``inf``: only at ``cap``).

        Returns
        -------
        (m, BINS) float32 ndarray
            Each needed bin's shadow radius, rounded up; ``inf`` where no occluder within reach covers it.

        Time complexity: O(p log p) for the p (point, occluder) pairs within the final search radii.
        """
        m = len(points)
        out = np.full((m, BINS), np.inf, np.float32)
        if not (self.usable and m):
            return out
        # In blocks of points (each point's radii are its own), which bounds the tables of a round.
        for s in range(0, m, _RADII_BLOCK):
            b = slice(s, s + _RADII_BLOCK)
            self._radii_block(points[b], needed[b], cap[b], out[b], reach * self.spacing)
        return out

    def _radii_block(
        self,
        points: NDArray[np.float64],
        needed: NDArray[np.bool_],
        cap: NDArray[np.float64],
        out: NDArray[np.float32],
        limit: float,
    ) -> None:
        """:meth:`radii` of a block of points up to the search radius ``limit``, written into ``out`` (its
        rows, all infinite)."""
        m = len(points)
        todo = np.arange(m)
        # Intervals carried from round to round: point (index into ``points``), start, end, reach.
        keep = (np.empty(0, np.intp), np.empty(0), np.empty(0), np.empty(0))
        inner, r = -np.inf, _FIRST_SEARCH * self.spacing
        # The open bins of the rows ``todo``: needed, not covered yet (:meth:`_cover` clears them), and
        # with a cap beyond the search radius so far.
        open_ = needed & np.isinf(out)
        while todo.size and r < limit:
            open_ &= cap[todo] > inner
            alive = open_.any(axis=1)
            todo, open_ = todo[alive], open_[alive]
            if not todo.size:
                break
            pos = np.full(m, -1, np.intp)
            pos[todo] = np.arange(len(todo))
            # The occluders whose centres entered the search disk this round (the annulus, padded inwards
            # far beyond the k-d tree's rounding, so none is missed; a repeat is harmless).
            pairs = cKDTree(points[todo]).sparse_distance_matrix(self.tree, r, output_type="ndarray")
            new = pairs["v"] > inner * (1 - 1e-9)
            pt, phi, half, reach = self._intervals(points, todo[pairs["i"][new]], pairs["j"][new])
            lo = np.mod(phi - half, _TWO_PI)
            hi = lo + 2 * half
            wrap = hi > _TWO_PI
            pt = np.concatenate((keep[0], pt, pt[wrap]))
            lo = np.concatenate((keep[1], lo, np.zeros(int(wrap.sum()))))
            hi = np.concatenate((keep[2], np.minimum(hi, _TWO_PI), hi[wrap] - _TWO_PI))
            reach = np.concatenate((keep[3], reach, reach[wrap]))
            row = pos[pt]
            live = row >= 0
            pt, lo, hi, reach, row = pt[live], lo[live], hi[live], reach[live], row[live]
            # Only intervals meeting an open bin matter (to it or to any other open bin): by a table of
            # each row's open bins so far, or bin by bin when the intervals' bins are fewer.
            b_lo = np.minimum(np.floor(lo / _W).astype(np.intp), BINS - 1)
            b_hi = np.minimum(np.floor(hi / _W).astype(np.intp), BINS - 1)
            width = b_hi - b_lo + 1
            if int(width.sum()) < _BY_BIN * len(todo) * (BINS + 1):
                run, k = _runs(width)
                meets = np.zeros(len(row), bool)
                meets[run[open_[row[run], b_lo[run] + k]]] = True
            else:
                count = np.zeros((len(todo), BINS + 1), np.int16)
                np.cumsum(open_, axis=1, out=count[:, 1:])
                meets = count[row, b_hi + 1] > count[row, b_lo]
            pt, lo, hi, reach, row = pt[meets], lo[meets], hi[meets], reach[meets], row[meets]
            act = reach < r
            self._cover(out, todo, open_, row[act], lo[act], hi[act], r)
            keep = (pt, lo, hi, reach)
            inner, r = r, r * _GROWTH

    @staticmethod
    def _cover(
        out: NDArray[np.float32],
        todo: NDArray[np.intp],
        open_: NDArray[np.bool_],
        row: NDArray[np.intp],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        r: float,
    ) -> None:
        """Sets ``out[todo[t], b] = r`` (rounded up) for each open bin ``open_[t, b]`` that the union of
        the intervals ``lo .. hi`` of row ``t`` covers, shrunk by the angular slack, and closes it in
        ``open_``."""
        if not row.size:
            return
        # The union of each row's intervals: sort by start; a new run starts past the running end.
        order = np.lexsort((lo, row))
        row, lo, hi = row[order], lo[order], hi[order]
        shift = row * 8.0  # rows apart: every interval lies in [0, 2 pi]
        reach = np.maximum.accumulate(hi + shift) - shift
        start = np.ones(len(row), bool)
        start[1:] = (row[1:] != row[:-1]) | (lo[1:] > reach[:-1])
        s = np.flatnonzero(start)
        e = np.append(s[1:], len(row)) - 1
        b0 = np.ceil((lo[s] + _ANGLE_SLACK) / _W).astype(np.intp)
        b1 = np.floor((reach[e] - _ANGLE_SLACK) / _W).astype(np.intp) - 1
        ok = b1 >= b0
        rs, b0, b1 = row[s][ok], b0[ok], b1[ok]
        # The covered bins, run by run (the runs of a row are disjoint).
        run, k = _runs(b1 - b0 + 1)
        t, b = rs[run], b0[run] + k
        hit = open_[t, b]
        out[todo[t[hit]], b[hit]] = np.float32(r * (1 + 1e-6))
        open_[t[hit], b[hit]] = False


def exit_radii(
    points: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(m, BINS): for points inside the box ``lo .. hi``, an upper bound on the distance to any point of
    the box in each bin (the farthest of the bin's two edge rays' exits and the box corners in it)."""
    m = len(points)
    out = np.empty((m, BINS))
    # Each bin edge's ray: its exit from the box, for small blocks of points at once (point-major, so
    # that nothing is transposed and the temporaries stay in cache).
    edge = np.arange(BINS) * _W
    c, s = np.cos(edge), np.sin(edge)
    wall_x = np.where(c > 0, hi[0], lo[0])
    wall_y = np.where(s > 0, hi[1], lo[1])
    cx_ok, cy_ok = c != 0, s != 0
    for b in range(0, m, _EXIT_BLOCK):
        x, y = points[b : b + _EXIT_BLOCK, 0, None], points[b : b + _EXIT_BLOCK, 1, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(cx_ok, (wall_x - x) / c, np.inf)
            ty = np.where(cy_ok, (wall_y - y) / s, np.inf)
        t = np.minimum(tx, ty, out=tx)
        np.maximum(t, 0.0, out=t)
        block = out[b : b + _EXIT_BLOCK]
        np.maximum(t[:, :-1], t[:, 1:], out=block[:, :-1])
        np.maximum(t[:, -1], t[:, 0], out=block[:, -1])
    rows = np.arange(m)
    for cx in (lo[0], hi[0]):
        for cy in (lo[1], hi[1]):
            rel = np.array([cx, cy]) - points
            d = np.hypot(rel[:, 0], rel[:, 1])
            for b in _bins_of(_angle(rel)):
                out[rows, b] = np.maximum(out[rows, b], d)
    out *= 1 + 1e-6
    out += 1e-9 * float(np.abs(np.concatenate((lo, hi))).max())
    return out


def _wedge_of_cones(
    v: NDArray[np.float64], prev: NDArray[np.float64], nxt: NDArray[np.float64], extent: float
) -> NDArray[np.bool_]:
    """(n, BINS): the bins meeting the directions in which a line through node ``v`` is tangent at it
    (between ``v - prev`` and ``nxt - v``, the smaller way round, and the opposite cone), widened by a
    slack; every bin where the neighbours are too close to ``v`` for accurate angles."""
    n = len(v)
    u1, u2 = v - prev, nxt - v
    cross = u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0]
    dot = u1[:, 0] * u2[:, 0] + u1[:, 1] * u2[:, 1]
    delta = np.arctan2(cross, dot)
    first = np.where(delta >= 0, _angle(u1), _angle(u2))
    width = np.abs(delta)
    out = np.zeros((n, BINS), bool)
    for turn in (0.0, np.pi):
        a = first + turn - 1e-7
        b0 = np.floor(a / _W).astype(np.intp)
        b1 = np.floor((a + width + 2e-7) / _W).astype(np.intp)
        run, k = _runs(b1 - b0 + 1)
        out[run, (b0[run] + k) % BINS] = True
    short = np.minimum(np.hypot(u1[:, 0], u1[:, 1]), np.hypot(u2[:, 0], u2[:, 1])) < 1e-6 * extent
    out[short] = True
    return out


def _check_pairs(
    i: NDArray[np.intp],
    j: NDArray[np.intp],
    pi: NDArray[np.float64],
    pj: NDArray[np.float64],
    ri: NDArray[np.float32],
    rj: NDArray[np.float32] | None,
    extent: float,
    *,
    needed_i: NDArray[np.bool_] | None = None,
    needed_j: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    """Pairs ``(pi[t], pj[t])`` not pruned: closer than ``_NEAR`` of the extent, or within the shadow
    radii ``ri[i]`` (of ``pi``, towards ``pj``) and ``rj[j]`` (of ``pj``, towards ``pi``) and, when
    given, in a needed bin (:func:`_wedge_of_cones`: the only directions in which a line can be
    tangent at the node) of ``needed_i[i]`` and ``needed_j[j]``.

    The bins towards ``pi`` are those towards ``pj`` turned by half a turn: the true direction's bin
    is among the two bins of the float direction pushed by the angular slack, and so is the true
    opposite direction's among theirs turned (half a turn is ``BINS / 2`` bins; the float bin width's
    rounding moves the bin edges by far less than the slack)."""
    rel_x, rel_y = pj[:, 0] - pi[:, 0], pj[:, 1] - pi[:, 1]
    dist = np.hypot(rel_x, rel_y)
    theta = np.mod(np.arctan2(rel_y, rel_x), _TWO_PI)
    b1, b2 = _bins_of(theta)
    at = i * BINS
    near = dist * (1 - _REL_SLACK)
    flat_i = ri.reshape(-1)
    keep = near <= np.maximum(flat_i[at + b1], flat_i[at + b2])
    if needed_i is not None:
        flat = needed_i.reshape(-1)
        keep &= flat[at + b1] | flat[at + b2]
    if rj is not None or needed_j is not None:
        half = BINS // 2
        at = j * BINS
        c1, c2 = at + (b1 + half) % BINS, at + (b2 + half) % BINS
        if rj is not None:
            flat_j = rj.reshape(-1)
            keep &= near <= np.maximum(flat_j[c1], flat_j[c2])
        if needed_j is not None:
            flat = needed_j.reshape(-1)
            keep &= flat[c1] | flat[c2]
    return keep | (dist < _NEAR * extent)


class Pruned:
    """The candidate node pairs of a map: a superset of its visibility edges, found without looking at
    every pair.

    Parameters
    ----------
    nodes : Nodes
        The map's node table.
    rings : Rings
        Its ring tables.
    shadows : Shadows, optional
        Its occluders, when already built (they must be usable).

    Attributes
    ----------
    pairs : (2, c) int ndarray
        Candidate node pairs ``i < j``, each once, tangent at both ends by the float directions (with
        slack), not shadowed at either end.
    radii : (n, BINS) float32 ndarray
        The nodes' shadow radii (infinite in the bins not needed).
    needed : (n, BINS) bool ndarray
        The bins in which a line can be tangent at each node (all of them for a node not simple).
    """

    def __init__(self, nodes: Nodes, rings: Rings, shadows: Shadows | None = None) -> None:
        self.shadows = Shadows(rings) if shadows is None else shadows
        self.origin = rings.origin
        self.extent = self.shadows.extent
        p = nodes.nodes - self.origin
        self.points = p
        n = len(p)
        needed = _wedge_of_cones(p, nodes.prev - self.origin, nodes.next - self.origin, self.extent)
        needed[~nodes.simple] = True
        self.box = (p.min(axis=0), p.max(axis=0))
        cap = exit_radii(p, *self.box).astype(np.float32)
        self.needed = needed
        self.radii = self.shadows.radii(p, needed, cap)
        reach = np.where(needed, np.minimum(self.radii, cap), 0.0).astype(np.float32)
        per = BINS // WEDGES
        # Wedge-major (each wedge's column contiguous).
        need_w = np.ascontiguousarray(needed.reshape(n, WEDGES, per).any(axis=2).T)
        reach_w = np.ascontiguousarray(reach.reshape(n, WEDGES, per).max(axis=2).T)
        found_i, found_j = [], []
        half = np.pi / WEDGES
        t = np.tan(half) * (1 + 1e-6) + 1e-9
        scale = 1.0 / (2.0 * t)
        pad = 1e-9 * self.extent * max(1.0, scale)
        # Each edge is enumerated from the end of smaller reach.  An edge's true direction from an end
        # lies in one wedge ``w``, its opposite in the opposite wedge ``w'`` at the other end; there the
        # direction's true bin is needed and its reach (radius and cap) gets to the other end, and the
        # sector, widened far beyond rounding, holds it.  So the end whose key (its reach in that
        # wedge, then its index) is the smaller finds the pair in that wedge among the targets whose
        # reach back is at least its own, and keeps it; the other end's key in ``w'`` is the same
        # comparison, seen from the other side.  A pair found again in a neighbouring wedge is kept once.
        for w in range(WEDGES):
            w_back = (w + WEDGES // 2) % WEDGES
            q = np.flatnonzero(need_w[w] & (reach_w[w] > 0))
            tgt = np.flatnonzero(need_w[w_back] & (reach_w[w_back] > 0))
            if not (q.size and tgt.size):
                continue
            phi = (w + 0.5) * 2 * half
            e, f = np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)])
            fx, fy = p @ e, (p @ f) * scale
            frame = np.column_stack((fx, fy))
            own_q, back = reach_w[w, q], reach_w[w_back, tgt]
            reach_q = own_q.astype(np.float64) * (1 + 1e-6) + pad
            # Queries grouped by radius (within a factor _GROUP), each group one sparse distance matrix
            # against a tree of the targets whose reach back is at least the group's smallest reach (of
            # nested levels, a factor _LEVEL apart).
            group = np.floor(np.log2(np.maximum(reach_q, 1e-300)) / np.log2(_GROUP)).astype(np.int64)
            order = np.argsort(back, kind="stable")
            back_sorted = back[order]
            trees: dict[int, tuple[cKDTree, NDArray[np.intp]]] = {}
            found_a, found_b = [], []
            for g in np.unique(group):
                sel = np.flatnonzero(group == g)
                low = float(own_q[sel].min())
                level = max(int(np.floor(np.log2(low / float(back_sorted[0])) / np.log2(_LEVEL))), 0)
                if level not in trees:
                    # The level's threshold is at most ``low`` (clamped, as the logarithm may round; and
                    # rounding it to float32 keeps it so, ``low`` being a float32).
                    at = min(float(back_sorted[0]) * _LEVEL**level, low)
                    members = order[np.searchsorted(back_sorted, np.float32(at), side="left") :]
                    trees[level] = (cKDTree(frame[tgt[members]]) if members.size else None, members)
                tree, members = trees[level]
                if tree is None:
                    continue
                r = float(reach_q[sel].max()) * 0.5
                centre = frame[q[sel]] + np.array([r, 0.0])
                pairs = cKDTree(centre).sparse_distance_matrix(tree, r + pad, p=np.inf, output_type="ndarray")
                found_a.append(sel[pairs["i"]])
                found_b.append(members[pairs["j"]])
            if not found_a:
                continue
            a, b = np.concatenate(found_a), np.concatenate(found_b)
            # Keep a pair only from its end of smaller key, and only when it lies in the query's sector
            # (the wedge widened far beyond rounding, up to its reach), which the box holds with about
            # as much again around it.  A pair closer than ``_NEAR`` is kept below.
            i, j = q[a], tgt[b]
            mine = ((own_q[a] < back[b]) & (i != j)) | ((own_q[a] == back[b]) & (i < j))
            a, b, i, j = a[mine], b[mine], i[mine], j[mine]
            dx = fx[j] - fx[i]
            dy = (fy[j] - fy[i]) / scale
            inside = (
                (dx > -pad) & (np.abs(dy) <= dx * t + pad) & (dx * dx + dy * dy <= (reach_q[a] + pad) ** 2)
            )
            i, j = i[inside], j[inside]
            keep = _check_pairs(
                i, j, p[i], p[j], self.radii, self.radii, self.extent, needed_i=needed, needed_j=needed
            )
            found_i.append(i[keep])
            found_j.append(j[keep])
        near = cKDTree(p).query_pairs(2 * _NEAR * self.extent, output_type="ndarray")
        i = np.concatenate([*found_i, near[:, 0]])
        j = np.concatenate([*found_j, near[:, 1]])
        key = np.sort(np.minimum(i, j).astype(np.int64) * n + np.maximum(i, j))
        key = key[np.append(True, key[1:] != key[:-1])] if key.size else key
        self.pairs = np.stack((key // n, key % n)).astype(np.intp)

    def from_points(
        self, points: NDArray[np.float64], cand: list[NDArray[np.intp]], *, reach: float = np.inf
    ) -> list[NDArray[np.bool_]]:
        """For each endpoint ``points[t]`` (absolute coordinates, outside every zone's interior): which
        nodes ``cand[t]`` (all within ``reach`` of it) it may see, not shadowed at either end and in a
        direction that can be tangent at the node."""
        s = points - self.origin
        lo, hi = self.box
        corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]])
        far = np.max(
            np.hypot(corners[None, :, 0] - s[:, None, 0], corners[None, :, 1] - s[:, None, 1]), axis=1
        )
        cap = np.repeat((np.minimum(far, reach) * (1 + 1e-6))[:, None], BINS, axis=1).astype(np.float32)
        rs = self.shadows.radii(s, np.ones((len(s), BINS), bool), cap, reach=_ENDPOINT_SEARCH)
        out = []
        for t, c in enumerate(cand):
            row = np.full(len(c), t, np.intp)
            out.append(
                _check_pairs(
                    row,
                    c,
                    np.broadcast_to(s[t], (len(c), 2)),
                    self.points[c],
                    rs,
                    self.radii,
                    self.extent,
                    needed_j=self.needed,
                )
            )
        return out
