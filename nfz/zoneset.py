"""A set of zones prepared for many exact, vectorised queries: crossings, containment, nearest boundary.

:class:`ZoneSet` answers, for many points or segments at once, which zones a segment enters, which zones
hold a point and where the nearest boundary point of each zone near a point is.  Route checking
(:func:`nfz.validate_route`), the planners' exact motion checks and :mod:`flocking`'s zone repulsion all
ask it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from .errors import InvalidArgumentError, InvalidZoneError
from .predicates import orient2d_many, segment_sides
from .zones import as_zones

__all__ = ["NearestBoundary", "ZoneSet", "as_ring"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Array elements per block of the dense (point, edge) and (item, bounding box) tests.
_BLOCK = 1 << 21


@dataclass(frozen=True)
class NearestBoundary:
    """Nearest boundary points of zones to query points: one row per (point, zone) pair found.

    Attributes
    ----------
    point, zone : (k,) int ndarray
        The query point (its row) and the zone.
    foot : (k, 2) ndarray
        The nearest point of the zone's boundary to the query point.
    distance : (k,) ndarray
        Euclidean distance from the query point to ``foot``.
    outward : (k, 2) ndarray
        Unit vector pointing out of the zone: from ``foot`` to the query point when that is outside the
        zone; when it is inside, the direction from the point to ``foot`` (the shortest way out), except
        at a reflex vertex where that direction would lead back into the zone past the vertex: there, the
        bisector of the exterior wedge at the vertex (still within 90 degrees of the shortest way out).
        At distance 0 it is the nearest edge's outward normal.
    inside : (k,) bool ndarray
        Whether the query point is strictly inside the zone.
    """

    point: IntArray
    zone: IntArray
    foot: FloatArray
    distance: FloatArray
    outward: FloatArray
    inside: NDArray[np.bool_]

    @classmethod
    def empty(cls) -> NearestBoundary:
        """No rows."""
        none, z2 = np.zeros(0, dtype=np.intp), np.zeros((0, 2))
        return cls(none, none, z2, np.zeros(0), z2, np.zeros(0, dtype=bool))


def _as_points(points: ArrayLike, argument: str = "points") -> FloatArray:
    """``points`` as a contiguous (n, 2) float64 array of finite coordinates (only the first two columns
    of an (n, dim) array are used)."""
    try:
        q = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidArgumentError(f"`{argument}` must be an (n, dim >= 2) array of reals: {err}.") from err
    if q.ndim != 2 or q.shape[1] < 2:
        raise InvalidArgumentError(f"`{argument}` must be an (n, dim >= 2) array, but found shape {q.shape}.")
    q = np.ascontiguousarray(q[:, :2])
    if not np.isfinite(q).all():
        row = int(np.flatnonzero(~np.isfinite(q).all(axis=1))[0])
        raise InvalidArgumentError(f"`{argument}` must be finite, but found {q[row].tolist()} at row {row}.")
    return q


def as_ring(ring: ArrayLike, /, *, argument: str = "ring") -> FloatArray:
    """A shell as a contiguous, counter-clockwise (m, 2) float64 array without repeated closing vertex.

    Parameters
    ----------
    ring : (m, 2) array_like
        At least 3 distinct finite vertices, in either orientation, closed or not.
    argument : str, keyword-only
        The name errors give the ring.

    Returns
    -------
    (m, 2) float64 ndarray

    Raises
    ------
    InvalidZoneError
        For non-finite or misshapen vertices or fewer than 3 distinct ones.

    Examples
    --------
    >>> as_ring([(0, 0), (0, 1), (1, 0), (0, 0)]).tolist()
    [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
    """
    arr = np.asarray(ring, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.isfinite(arr).all():
        raise InvalidZoneError(f"`{argument}` must have finite (m, 2) vertices, but found shape {arr.shape}")
    if len(arr) > 1 and np.array_equal(arr[0], arr[-1]):
        arr = arr[:-1]
    if len(np.unique(arr, axis=0)) < 3:
        raise InvalidZoneError(f"`{argument}` must have at least 3 distinct vertices")
    # the shoelace sum on coordinates scaled by a power of two (exact), so it cannot overflow near 1e300
    top = float(np.abs(arr).max())
    scaled = arr * 2.0 ** -math.frexp(top)[1] if top > 0 else arr
    x, y = scaled[:, 0], scaled[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    return np.ascontiguousarray(arr if area2 > 0 else arr[::-1])


def _check_positive(value: Any, argument: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InvalidArgumentError(f"`{argument}` must be a positive real, but found {value!r}.")
    if not (math.isfinite(value) and value > 0):
        raise InvalidArgumentError(f"`{argument}` must be a positive real, but found {value!r}.")
    return float(value)


def _pairs(rows: IntArray, cols: IntArray) -> IntArray:
    """The (2, k) array of (row, column) pairs sorted by row, then column."""
    order = np.lexsort((cols, rows))
    return np.stack((rows[order], cols[order])).astype(np.intp)


class ZoneSet:
    """Zones prepared for many exact, vectorised crossing, containment and nearest-boundary queries.

    Parameters
    ----------
    zones : iterable of Zone, shapely polygons or (n, 2) vertex arrays
        The zones (validated by :func:`nfz.as_zones`).
    piece : float or None, keyword-only
        Edges are cut into pieces at most this long, whose midpoints a k-d tree indexes for the
        nearest-boundary queries. ``None`` picks one twentieth of the median edge length, at least 1.
        Any value gives the same answers; it only trades index size against candidate pairs.

    Attributes
    ----------
    rings : tuple of (m_k, 2) float64 ndarray
        Every shell, counter-clockwise, without repeated closing vertex.
    ring_zone : (r,) int ndarray
        The zone each ring belongs to.
    n_zones : int
        Number of zones.
    bounds : (n_zones, 4) float64 ndarray
        Each zone's ``(minx, miny, maxx, maxy)``.
    reach : float
        No point is deeper inside a zone than this (half the smaller side of the largest ring's bounding
        box, an upper bound).

    Raises
    ------
    InvalidZoneError
        For an invalid zone, naming it.
    ValueError
        For a ``piece`` that is not a positive real.

    Notes
    -----
    Which zones hold a point and which zones a segment enters are decided exactly (orientation signs of
    :func:`nfz.orient2d_many`; :func:`nfz.segment_sides`). Zones are open sets: a point on a boundary is
    in no zone, and a segment along an edge or through a vertex enters none. The nearest boundary point
    and its distance are computed in floats; which side of the boundary a point is on is exact.

    Examples
    --------
    >>> zs = ZoneSet([[(0, 0), (10, 0), (10, 10), (0, 10)]])
    >>> zs.containing([[5.0, 5.0], [12.0, 5.0], [10.0, 5.0]]).tolist()
    [[0], [0]]
    >>> zs.crossed([[-1.0, 5.0], [-1.0, 0.0]], [[11.0, 5.0], [11.0, 0.0]]).tolist()
    [[0], [0]]
    >>> b = zs.nearest_boundary([[12.0, 5.0]], within=5.0)
    >>> b.foot.tolist(), b.distance.tolist(), b.outward.tolist()
    ([[10.0, 5.0]], [2.0], [[1.0, 0.0]])
    """

    def __init__(self, zones: Any, /, *, piece: float | None = None) -> None:
        zs = as_zones(zones)
        rings = [r for z in zs for r in z.rings]
        ring_zone = np.repeat(np.arange(len(zs)), [len(z.rings) for z in zs])
        self._prepare(rings, ring_zone, len(zs), piece)

    @classmethod
    def from_rings(
        cls, rings: Iterable[ArrayLike], /, *, zone: ArrayLike | None = None, piece: float | None = None
    ) -> ZoneSet:
        """A zone set from plain shells, without :class:`nfz.Zone` validation.

        Parameters
        ----------
        rings : iterable of (m_k, 2) array_like
            Shells with at least 3 distinct finite vertices, in either orientation (clockwise ones are
            reversed), with or without repeated closing vertex.
        zone : (r,) int array_like, optional
            The zone of each ring (default: one zone per ring); zones are numbered ``0 .. max(zone)``.
        piece : float or None, keyword-only
            As for :class:`ZoneSet`.

        Returns
        -------
        ZoneSet

        Raises
        ------
        InvalidZoneError
            For a ring with too few distinct or non-finite vertices, naming it.

        Notes
        -----
        Rings of one zone may overlap here; :meth:`containing` then counts a point in the zone when an
        odd number of its rings hold it, and :meth:`crossed` assumes interior-disjoint rings (as
        :class:`nfz.Zone` guarantees).
        """
        out = [as_ring(ring, argument=f"rings[{k}]") for k, ring in enumerate(rings)]
        ring_zone = np.arange(len(out)) if zone is None else np.asarray(zone, dtype=np.intp)
        if ring_zone.shape != (len(out),) or (len(out) and ring_zone.min() < 0):
            raise InvalidArgumentError(
                f"`zone` must be {len(out)} non-negative zone indices, but found {zone!r}."
            )
        self = cls.__new__(cls)
        self._prepare(out, ring_zone, int(ring_zone.max()) + 1 if len(out) else 0, piece)
        return self

    def _prepare(
        self, rings: Sequence[FloatArray], ring_zone: IntArray, n_zones: int, piece: float | None
    ) -> None:
        """Edge arrays, neighbours, normals, the k-d tree of edge pieces and the bounding boxes."""
        self.rings: tuple[FloatArray, ...] = tuple(rings)
        self.ring_zone = np.asarray(ring_zone, dtype=np.intp)
        self.n_zones = n_zones
        if rings:
            self._a = np.concatenate(rings)
            self._b = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
            sizes = np.array([len(r) for r in rings])
            self._edge_zone = np.repeat(self.ring_zone, sizes)
            self._edge_ring = np.repeat(np.arange(len(rings)), sizes)
            first = np.repeat(np.cumsum(sizes) - sizes, sizes)
            local = np.arange(len(self._a)) - first
            self._prev = first + (local - 1) % np.repeat(sizes, sizes)
            self._next = first + (local + 1) % np.repeat(sizes, sizes)
        else:
            self._a = self._b = np.zeros((0, 2))
            self._edge_zone = self._edge_ring = self._prev = self._next = np.zeros(0, dtype=np.intp)
        d = self._b - self._a
        self._len_sq = np.einsum("ij,ij->i", d, d)
        lengths = np.sqrt(self._len_sq)
        self._normal = np.divide(
            np.column_stack([d[:, 1], -d[:, 0]]),
            lengths[:, None],
            out=np.zeros_like(d),
            where=lengths[:, None] > 0,
        )
        if piece is None:
            typical = float(np.median(np.hypot(d[:, 0], d[:, 1]))) if len(d) else 20.0
            # a finite piece even when edge lengths overflow (coordinates near 1e308)
            piece = max(1.0, typical / 20.0) if math.isfinite(typical) else 1e300
        self.piece = _check_positive(piece, "piece")
        self._bbox = np.array(
            [[*r.min(axis=0), *r.max(axis=0)] for r in rings] if rings else np.zeros((0, 4))
        )
        # no point is deeper inside a ring than half the smaller side of the ring's bounding box
        self.reach = float((self._bbox[:, 2:] - self._bbox[:, :2]).min(axis=1).max()) / 2 if rings else 0.0
        lo, hi = np.full((n_zones, 2), np.inf), np.full((n_zones, 2), -np.inf)
        np.minimum.at(lo, self.ring_zone, self._bbox[:, :2])
        np.maximum.at(hi, self.ring_zone, self._bbox[:, 2:])
        self.bounds = np.hstack((lo, hi))
        by_zone = np.argsort(self.ring_zone, kind="stable")
        cuts = np.searchsorted(self.ring_zone[by_zone], np.arange(1, n_zones))
        self._zone_rings = [[rings[r] for r in part] for part in np.split(by_zone, cuts)] if n_zones else []

    @cached_property
    def _pieces(self) -> tuple[cKDTree | None, IntArray, float]:
        """A k-d tree of the midpoints of edge pieces at most :attr:`piece` long, each piece's edge and
        the largest half piece length (built on the first nearest-boundary query)."""
        d = self._b - self._a
        lengths = np.sqrt(self._len_sq)
        counts = np.maximum(1, np.ceil(lengths / self.piece)).astype(np.intp)
        piece_edge = np.repeat(np.arange(len(lengths)), counts)
        offset = np.arange(len(piece_edge)) - np.repeat(np.cumsum(counts) - counts, counts)
        t = (offset + 0.5) / counts[piece_edge]
        mid = self._a[piece_edge] + t[:, None] * d[piece_edge]
        half = float((lengths / counts).max()) / 2.0 if len(lengths) else 0.0
        return (cKDTree(mid) if len(mid) else None), piece_edge, half

    @property
    def n_edges(self) -> int:
        """Number of boundary edges."""
        return len(self._a)

    def __len__(self) -> int:
        return self.n_zones

    def __repr__(self) -> str:
        return f"ZoneSet({self.n_zones} zones, {self.n_edges} edges)"

    # ----------------------------------------------------------------------------------------------
    # Exact crossing and containment

    def _boxed(self, lo: FloatArray, hi: FloatArray, boxes: FloatArray) -> tuple[IntArray, IntArray]:
        """(item, box) pairs whose closed boxes ``lo[i] .. hi[i]`` and ``boxes[j]`` overlap, in blocks."""
        rows, cols = [], []
        step = max(1, _BLOCK // max(len(boxes), 1))
        for s in range(0, len(lo), step):
            a, b = lo[s : s + step, None, :], hi[s : s + step, None, :]
            hit = (
                (a[..., 0] <= boxes[:, 2])
                & (b[..., 0] >= boxes[:, 0])
                & (a[..., 1] <= boxes[:, 3])
                & (b[..., 1] >= boxes[:, 1])
            )
            i, j = np.nonzero(hit)
            rows.append(i + s)
            cols.append(j)
        if not rows:
            return np.zeros(0, np.intp), np.zeros(0, np.intp)
        return np.concatenate(rows), np.concatenate(cols)

    def in_bounds(self, points: ArrayLike, /) -> IntArray:
        """The (2, k) sorted (point, zone) pairs whose zone's closed bounding box holds the point: the
        candidates of every exact point query (``points`` and errors as for :meth:`containing`)."""
        q = _as_points(points)
        return _pairs(*self._boxed(q, q, self.bounds))

    def crossed(self, p: ArrayLike, q: ArrayLike, /) -> IntArray:
        """The (segment, zone) pairs whose closed segment ``p[k] q[k]`` meets the zone's open interior.

        Parameters
        ----------
        p, q : (m, 2) or (2,) array_like
            Segment endpoints (a single segment as two points).

        Returns
        -------
        (2, k) int ndarray
            Segment indices in the first row, zone indices in the second, sorted (as
            :meth:`shapely.STRtree.query` returns pairs).

        Raises
        ------
        ValueError
            For misshapen or non-finite endpoints, or ``p`` and ``q`` of different lengths.

        Time complexity: O(m z) vectorised bounding-box tests for z zones, then O(n_k) exact work per
        (segment, zone) pair whose boxes overlap.
        """
        p, q = _as_points(np.atleast_2d(p), "p"), _as_points(np.atleast_2d(q), "q")
        if len(p) != len(q):
            raise InvalidArgumentError(
                f"`p` and `q` must hold as many points, but found {len(p)} and {len(q)}."
            )
        seg, zone = self._boxed(np.minimum(p, q), np.maximum(p, q), self.bounds)
        hit = [
            bool(segment_sides(p[k], q[k], self._zone_rings[z])[0]) for k, z in zip(seg, zone, strict=True)
        ]
        keep = np.asarray(hit, dtype=bool)
        return _pairs(seg[keep], zone[keep])

    def enters(self, p: NDArray[np.float64], q: NDArray[np.float64], zone: int, /) -> bool:
        """Whether the closed segment ``p q`` meets the open interior of zone ``zone`` (exact; the scalar
        form of :meth:`crossed` for one segment and one zone, with its bounding-box shortcut).

        Parameters
        ----------
        p, q : (2,) float64 ndarray
            Finite segment endpoints (not checked).
        zone : int
            A zone index.

        Returns
        -------
        bool
        """
        lo, hi = np.minimum(p, q), np.maximum(p, q)
        x0, y0, x1, y1 = self.bounds[zone]
        if lo[0] > x1 or hi[0] < x0 or lo[1] > y1 or hi[1] < y0:
            return False
        return segment_sides(p, q, self._zone_rings[zone])[0]

    def _parity(self, q: FloatArray, rows: IntArray, r: int) -> NDArray[np.bool_]:
        """Even-odd crossing test of the points ``q[rows]`` against ring ``r`` with exact orientations
        (:func:`nfz.orient2d_many`); points on the boundary are outside."""
        ring = self.rings[r]
        a, b = ring, np.roll(ring, -1, axis=0)
        inside = np.zeros(len(rows), dtype=bool)
        step = max(1, _BLOCK // len(ring))
        for lo in range(0, len(rows), step):
            block = slice(lo, lo + step)
            p = q[rows[block]]
            py = p[:, None, 1]
            up = (a[None, :, 1] <= py) & (b[None, :, 1] > py)
            down = (b[None, :, 1] <= py) & (a[None, :, 1] > py)
            # every edge whose closed y-span holds the point: the crossings, and the edges it may lie on
            span = (np.minimum(a[:, 1], b[:, 1])[None, :] <= py) & (
                py <= np.maximum(a[:, 1], b[:, 1])[None, :]
            )
            pi, ei = np.nonzero(span)
            side = orient2d_many(a[ei], b[ei], p[pi])
            crossing = up[pi, ei] | down[pi, ei]
            cross = crossing & np.where(up[pi, ei], side > 0, side < 0)
            parity = np.bincount(pi[cross], minlength=len(p)) % 2 == 1
            # on an edge: collinear with it, within its y-span and its x-span
            on = side == 0
            lo_x = np.minimum(a[ei, 0], b[ei, 0]) <= p[pi, 0]
            hi_x = p[pi, 0] <= np.maximum(a[ei, 0], b[ei, 0])
            boundary = np.bincount(pi[on & lo_x & hi_x], minlength=len(p)) > 0
            inside[block] = parity & ~boundary
        return inside

    def containing(self, points: ArrayLike, /) -> IntArray:
        """The (point, zone) pairs whose zone's open interior holds the point (exact).

        Parameters
        ----------
        points : (n, dim) array_like
            Positions; only the first two coordinates are used.

        Returns
        -------
        (2, k) int ndarray
            Point indices in the first row, zone indices in the second, sorted.

        Raises
        ------
        ValueError
            For misshapen or non-finite points.

        Time complexity: O(n r) vectorised bounding-box tests for r rings, then O(v) per point inside a
        ring's bounding box for its v vertices.
        """
        q = _as_points(points)
        rows, ring = self._boxed(q, q, self._bbox)
        order = np.argsort(ring, kind="stable")
        rows, ring = rows[order], ring[order]
        cuts = np.flatnonzero(np.diff(ring)) + 1
        inside = np.zeros((len(q), self.n_zones), dtype=bool)
        for part_rows, part_ring in zip(np.split(rows, cuts), np.split(ring, cuts), strict=True):
            if len(part_rows):
                r = int(part_ring[0])
                inside[part_rows, self.ring_zone[r]] ^= self._parity(q, part_rows, r)
        point, zone = np.nonzero(inside)
        return np.stack((point, zone)).astype(np.intp)

    # ----------------------------------------------------------------------------------------------
    # Nearest boundary points

    def _project(
        self, q: FloatArray, agent: IntArray, edge: IntArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Nearest points ``foot`` of edges ``edge[k]`` to points ``q[agent[k]]``, the distances and the
        edge parameters ``t`` in [0, 1]."""
        a = self._a[edge]
        d = self._b[edge] - a
        t = np.einsum("ij,ij->i", q[agent] - a, d)
        t = np.clip(
            np.divide(t, self._len_sq[edge], out=np.zeros_like(t), where=self._len_sq[edge] > 0), 0, 1
        )
        foot = a + t[:, None] * d
        gap = q[agent] - foot
        dist = np.sqrt(np.einsum("ij,ij->i", gap, gap))
        return foot, dist, t

    def _inside_nearest(self, p: FloatArray, edge: IntArray, t: FloatArray) -> NDArray[np.bool_]:
        """Whether each point is strictly inside the zone of its nearest edge, from that nearest feature:
        left of the edge (rings are counter-clockwise) when the nearest point is inside the edge; at a
        vertex, left of both edges meeting there when the vertex is convex, of either when it is reflex.
        The signs are exact (:func:`nfz.orient2d_many`); which feature is nearest is decided in floats."""
        a, b = self._a, self._b
        at_start, at_end = t <= 0.0, t >= 1.0
        e1 = np.where(at_start, self._prev[edge], edge)  # edge into the vertex (or the edge itself)
        e2 = np.where(at_end, self._next[edge], edge)  # edge out of the vertex
        left1 = orient2d_many(a[e1], b[e1], p) > 0
        left2 = orient2d_many(a[e2], b[e2], p) > 0
        vertex = at_start | at_end
        inside = left1.copy()
        if vertex.any():
            v = np.flatnonzero(vertex)
            convex = orient2d_many(a[e1[v]], b[e1[v]], b[e2[v]]) >= 0
            inside[v] = np.where(convex, left1[v] & left2[v], left1[v] | left2[v])
        return inside

    def _outward(
        self,
        q: FloatArray,
        edge: IntArray,
        t: FloatArray,
        foot: FloatArray,
        dist: FloatArray,
        inside: NDArray,
    ) -> FloatArray:
        """The unit ``outward`` directions of :class:`NearestBoundary` (rows of one point each)."""
        gap = q - foot
        outward = np.divide(gap, dist[:, None], out=self._normal[edge].copy(), where=dist[:, None] > 0)
        outward[inside] *= -1.0
        # Inside and nearest to a reflex vertex: the way to the vertex may continue past it back into the
        # zone (the vertex's exterior wedge is narrower than the cone of points it is nearest to). There,
        # the wedge's bisector; it is within 90 degrees of the way to the vertex, so it still leads out.
        vertex = np.flatnonzero(inside & (dist > 0) & ((t <= 0.0) | (t >= 1.0)))
        if vertex.size:
            e = edge[vertex]
            e1 = np.where(t[vertex] <= 0.0, self._prev[e], e)
            e2 = np.where(t[vertex] >= 1.0, self._next[e], e)
            d1, d2 = self._b[e1] - self._a[e1], self._b[e2] - self._a[e2]
            o = outward[vertex]
            cross1 = d1[:, 0] * o[:, 1] - d1[:, 1] * o[:, 0]
            cross2 = d2[:, 0] * o[:, 1] - d2[:, 1] * o[:, 0]
            reflex = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] < 0
            # the exterior wedge at a reflex vertex: right of both edges' lines
            wrong = reflex & ((cross1 > 0) | (cross2 > 0))
            if wrong.any():
                u1 = d1[wrong] / np.hypot(*d1[wrong].T)[:, None]
                u2 = d2[wrong] / np.hypot(*d2[wrong].T)[:, None]
                mid = u2 - u1
                outward[vertex[wrong]] = mid / np.hypot(*mid.T)[:, None]
        return outward

    def edges_near(
        self, points: ArrayLike, /, *, within: float
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Every (point, edge) pair whose edge is closer than ``within`` to the point.

        Parameters
        ----------
        points : (n, dim) array_like
            Positions; only the first two coordinates are used.
        within : float, keyword-only
            Search radius, > 0.

        Returns
        -------
        point, edge : (k,) int ndarray
            The pairs, sorted by point then edge (edges numbered as the zones' rings, counter-clockwise).
        foot : (k, 2) float ndarray
            The nearest point of the edge to the point.
        distance, t : (k,) float ndarray
            The distance to it and its parameter along the edge, in [0, 1].
        normal : (k, 2) float ndarray
            The edge's unit outward normal (zero for a degenerate edge).

        Raises
        ------
        InvalidArgumentError
            For misshapen or non-finite points, or a ``within`` that is not a positive real.

        Time complexity: O(n log e + k) for e edge pieces and k candidate (point, piece) pairs.
        """
        q = _as_points(points)
        within = _check_positive(within, "within")
        if self._pieces[0] is None or len(q) == 0:
            empty = np.zeros(0, dtype=np.intp)
            return empty, empty, np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros((0, 2))
        point, edge, foot, dist, t = self._edge_candidates(q, within)
        keep = dist < within
        return point[keep], edge[keep], foot[keep], dist[keep], t[keep], self._normal[edge[keep]]

    def _edge_candidates(
        self, q: FloatArray, within: float
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray]:
        """The (point, edge) pairs, sorted, of every edge with a piece within ``within`` plus half a piece
        of a point, with the edge's nearest point, distance and parameter (a superset of the edges closer
        than ``within``)."""
        tree, piece_edge, half = self._pieces
        found = cKDTree(q).sparse_distance_matrix(tree, within + half, output_type="ndarray")
        n_edges = len(self._a)
        key = np.unique(found["i"].astype(np.intp) * n_edges + piece_edge[found["j"]])  # one per edge
        point, edge = key // n_edges, key % n_edges
        foot, dist, t = self._project(q, point, edge)
        return point, edge, foot, dist, t

    def nearest_boundary(self, points: ArrayLike, /, *, within: float) -> NearestBoundary:
        """For every point and every zone whose boundary is closer than ``within``, the nearest boundary
        point.

        Parameters
        ----------
        points : (n, dim) array_like
            Positions; only the first two coordinates are used.
        within : float, keyword-only
            Search radius, > 0.

        Returns
        -------
        NearestBoundary
            One row per (point, zone) pair closer than ``within``, sorted by point then zone.

        Raises
        ------
        InvalidArgumentError
            For misshapen or non-finite points, or a ``within`` that is not a positive real.

        Time complexity: O(n log e + k) for e edge pieces and k candidate (point, piece) pairs.
        """
        q = _as_points(points)
        within = _check_positive(within, "within")
        if self._pieces[0] is None or len(q) == 0:
            return NearestBoundary.empty()
        agent, edge, foot, dist, t = self._edge_candidates(q, within)
        zone = self._edge_zone[edge]
        order = np.lexsort((dist, zone, agent))
        first = np.ones(len(agent), dtype=bool)
        first[1:] = (agent[order][1:] != agent[order][:-1]) | (zone[order][1:] != zone[order][:-1])
        keep = order[first & (dist[order] < within)]
        agent, zone, edge, foot, dist, t = (
            agent[keep],
            zone[keep],
            edge[keep],
            foot[keep],
            dist[keep],
            t[keep],
        )
        inside = self._inside_nearest(q[agent], edge, t)
        outward = self._outward(q[agent], edge, t, foot, dist, inside)
        return NearestBoundary(agent, zone, foot, dist, outward, inside)

    def nearest_exit(self, points: ArrayLike, /) -> NearestBoundary:
        """For the points strictly inside a zone, however deep, the nearest point of the zones' boundaries.

        Parameters
        ----------
        points : (n, dim) array_like
            Positions (the first two coordinates), as for :meth:`containing`.

        Returns
        -------
        NearestBoundary
            One row per point found inside, sorted by point: the zone of the nearest boundary feature
            over all zones, which for disjoint zones is the zone holding the point. A point of
            overlapping zones whose nearest edge belongs to a zone that does not hold it is not found.

        Raises
        ------
        ValueError
            For misshapen or non-finite points.

        Notes
        -----
        Candidates are the points whose nearest edge piece is within :attr:`reach` (the deepest a point
        can be) and which :meth:`containing` finds inside a zone (exact); for each, the nearest boundary
        feature over all zones is found and its side decided exactly.

        Time complexity: O(n log e + k) for e edge pieces and k candidate (point, piece) pairs.
        """
        q = _as_points(points)
        tree, piece_edge, half = self._pieces
        if tree is None or not len(q):
            return NearestBoundary.empty()
        rows = np.arange(len(q))
        bound = (self.reach + half) * (1 + 1e-9) + 1e-9
        gap = tree.query(q, distance_upper_bound=bound)[0]
        near = np.isfinite(gap)
        rows, gap = rows[near], gap[near]
        held = np.unique(self.containing(q[rows])[0])  # exact, so no point inside a zone is missed
        rows, gap = rows[held], gap[held]
        if not len(rows):
            return NearestBoundary.empty()
        # the exact nearest edge: its nearest point is within gap + half, so a piece of it within gap + 2 half
        reach = gap + 2.0 * half
        pairs = cKDTree(q[rows]).sparse_distance_matrix(tree, float(reach.max()), output_type="ndarray")
        close = pairs["v"] <= reach[pairs["i"]]
        key = np.unique(pairs["i"][close] * len(self._a) + piece_edge[pairs["j"][close]])
        agent, edge = key // len(self._a), key % len(self._a)
        foot, dist, t = self._project(q[rows], agent, edge)
        order = np.lexsort((dist, agent))
        first = order[np.r_[True, agent[order][1:] != agent[order][:-1]]]
        agent, edge, foot, dist, t = agent[first], edge[first], foot[first], dist[first], t[first]
        p = q[rows[agent]]
        inside = self._inside_nearest(p, edge, t)
        agent, edge, foot, dist, t = agent[inside], edge[inside], foot[inside], dist[inside], t[inside]
        truth = np.ones(len(agent), dtype=bool)
        outward = self._outward(q[rows[agent]], edge, t, foot, dist, truth)
        return NearestBoundary(rows[agent], self._edge_zone[edge], foot, dist, outward, truth)

    def distance_to_boundary(self, points: ArrayLike, zone: ArrayLike, /) -> FloatArray:
        """Distance from each point to the boundary of its zone (the depth of an incursion when inside).

        Parameters
        ----------
        points : (k, dim) array_like
            Positions; only the first two coordinates are used.
        zone : (k,) int array_like
            The zone of each point.

        Returns
        -------
        (k,) float64 ndarray

        Raises
        ------
        ValueError
            For misshapen or non-finite points, or zone indices that are not integers in range.

        Time complexity: O(k e_z) for e_z edges of the zone of each point.
        """
        q = _as_points(points)
        zone = np.asarray(zone)
        if zone.shape != (len(q),) or (len(zone) and not np.issubdtype(zone.dtype, np.integer)):
            raise InvalidArgumentError(
                f"`zone` must be a ({len(q)},) array of zone indices, but found {zone.dtype} {zone.shape}."
            )
        bad = (zone < 0) | (zone >= self.n_zones)
        if bad.any():
            raise InvalidArgumentError(
                f"`zone` must hold indices in [0, {self.n_zones}), but found {int(zone[bad][0])}."
            )
        return self._foot(q, zone.astype(np.intp))[1]

    def _foot(self, q: FloatArray, zone: IntArray) -> tuple[FloatArray, FloatArray]:
        """Nearest point of the boundary of zone ``zone[k]`` to each point ``q[k]``, and the distance."""
        foot = np.zeros((len(q), 2))
        out = np.full(len(q), np.inf)
        for z in np.unique(zone):
            rows = np.flatnonzero(zone == z)
            edges = np.flatnonzero(self._edge_zone == z)
            step = max(1, _BLOCK // len(edges))
            for lo in range(0, len(rows), step):
                block = rows[lo : lo + step]
                agent = np.repeat(np.arange(len(block)), len(edges))
                points, dist, _ = self._project(q[block], agent, np.tile(edges, len(block)))
                dist = dist.reshape(len(block), len(edges))
                best = dist.argmin(axis=1)
                out[block] = dist[np.arange(len(block)), best]
                foot[block] = points.reshape(len(block), len(edges), 2)[np.arange(len(block)), best]
        return foot, out
