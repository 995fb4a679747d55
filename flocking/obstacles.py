"""No-fly zones as obstacles in flight: nearest boundary points, containment and Olfati-Saber's beta-agents.

Routes planned by :mod:`nfz` keep a margin from every zone, but flocking forces can push an agent off its
route. :class:`ZoneRepulsion` is a :class:`~flocking.ControlTerm` that pushes agents away from the zones'
boundaries through Olfati-Saber's (2006, §VII) beta-agents: for each zone closer than a range, the agent
sees one virtual agent at the projection of its position onto the zone's boundary.

:class:`Obstacles` holds the zones' boundaries as edge arrays with a spatial index (a k-d tree over short
pieces of the edges), so that the agents near a boundary are found without a loop over agents. It accepts
:class:`nfz.Zone` objects, shapely polygons or plain ``(m, 2)`` vertex arrays, and needs neither shapely nor
:mod:`nfz` at import (containment uses :func:`nfz.orient2d_many`, imported when first needed).

Zones are planar: in three dimensions they are vertical prisms, and only the first two coordinates of the
agents are used; the repulsion is horizontal.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from .control import ZoneRepulsion  # re-exported: its home is flocking.control
from .errors import InvalidParameterError, InvalidStateError
from .state import MAX_MAGNITUDE, _bounded

__all__ = [
    "BoundaryPoints",
    "Obstacles",
    "ZoneRepulsion",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Points times edges per block of the containment test.
_BLOCK = 1 << 21


def _rings_of(zone: Any, index: int) -> list[FloatArray]:
    """The shells of one zone: an :class:`nfz.Zone` (``.rings``), a shapely (Multi)Polygon or an (m, 2)
    vertex array; holes are ignored (a hole does not make a zone passable)."""
    if hasattr(zone, "rings"):
        rings = [np.asarray(r, dtype=np.float64) for r in zone.rings]
    elif hasattr(zone, "geoms"):
        rings = [np.asarray(g.exterior.coords, dtype=np.float64) for g in zone.geoms]
    elif hasattr(zone, "exterior"):
        rings = [np.asarray(zone.exterior.coords, dtype=np.float64)]
    else:
        try:
            rings = [np.asarray(zone, dtype=np.float64)]
        except (TypeError, ValueError) as err:
            raise InvalidStateError(
                f"`zones[{index}]` must be a Zone, a polygon or an (m, 2) array, but found {zone!r}."
            ) from err
    out = []
    for ring in rings:
        if ring.ndim != 2 or ring.shape[1] != 2 or not _bounded(ring):
            raise InvalidStateError(
                f"`zones[{index}]` must have finite (m, 2) vertices within {MAX_MAGNITUDE:g}, but found "
                f"shape {ring.shape}" + (f" and a coordinate {np.abs(ring).max()!r}." if ring.size else ".")
            )
        if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
            ring = ring[:-1]
        if len(np.unique(ring, axis=0)) < 3:
            raise InvalidStateError(f"`zones[{index}]` must have at least 3 distinct vertices.")
        out.append(ring)
    return out


@dataclass(frozen=True)
class BoundaryPoints:
    """Nearest boundary points of zones to agents: one row per (agent, zone) pair found.

    Attributes
    ----------
    agent, zone : (k,) int ndarray
        The agent (row of the queried points) and the zone (index in :attr:`Obstacles.rings` order).
    points : (k, 2) ndarray
        The projection of the agent onto the zone's boundary (the beta-agent's position).
    distance : (k,) ndarray
        Euclidean distance from the agent to that point.
    outward : (k, 2) ndarray
        Unit vector pointing out of the zone at the agent: from the boundary point to the agent when
        the agent is outside, the reverse when it is inside (the edge's outward normal at distance 0).
    inside : (k,) bool ndarray
        Whether the agent is strictly inside the zone.
    """

    agent: IntArray
    zone: IntArray
    points: FloatArray
    distance: FloatArray
    outward: FloatArray
    inside: NDArray[np.bool_]


class Obstacles:
    """The boundaries of no-fly zones, prepared for many nearest-point and containment queries.

    Parameters
    ----------
    zones : iterable of nfz.Zone, shapely Polygon/MultiPolygon or (m, 2) array_like
        The zones (not inflated: flight is checked against their true shapes).
    piece : float or None, keyword-only
        Edges are cut into pieces at most this long, whose midpoints a k-d tree indexes. ``None`` picks
        one twentieth of the median edge length, at least 1 m. Any value gives the same answers; it only
        trades index size against candidate pairs.

    Attributes
    ----------
    rings : tuple of (m_k, 2) ndarray
        Every shell, counter-clockwise, without repeated closing vertex.
    ring_zone : (r,) int ndarray
        The zone each ring belongs to.
    n_zones : int
        Number of zones.

    Raises
    ------
    InvalidStateError
        If a zone is not polygonal, has non-finite or fewer than 3 distinct vertices.

    Examples
    --------
    >>> obs = Obstacles([[(0, 0), (10, 0), (10, 10), (0, 10)]])
    >>> obs.contains([[5.0, 5.0], [12.0, 5.0], [10.0, 5.0]])[:, 0].tolist()
    [True, False, False]
    >>> b = obs.nearest([[12.0, 5.0]], within=5.0)
    >>> b.points.tolist(), b.distance.tolist(), b.outward.tolist()
    ([[10.0, 5.0]], [2.0], [[1.0, 0.0]])
    """

    def __init__(self, zones: Iterable[Any], /, *, piece: float | None = None) -> None:
        rings: list[FloatArray] = []
        ring_zone: list[int] = []
        n_zones = 0
        for index, zone in enumerate(zones):
            for ring in _rings_of(zone, index):
                x, y = ring[:, 0], ring[:, 1]
                area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
                rings.append(np.ascontiguousarray(ring if area2 > 0 else ring[::-1]))
                ring_zone.append(index)
            n_zones = index + 1
        self.rings: tuple[FloatArray, ...] = tuple(rings)
        self.ring_zone = np.asarray(ring_zone, dtype=np.intp)
        self.n_zones = n_zones
        if rings:
            self._a = np.concatenate(rings)
            self._b = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
            self._edge_zone = np.repeat(self.ring_zone, [len(r) for r in rings])
            self._edge_ring = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
            sizes = np.array([len(r) for r in rings])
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
            piece = max(1.0, float(np.median(lengths)) / 20.0) if len(lengths) else 1.0
        if not (isinstance(piece, int | float) and 0 < piece <= MAX_MAGNITUDE):
            raise InvalidParameterError(f"`piece` must be a positive real, but found {piece!r}.")
        self.piece = float(piece)
        counts = np.maximum(1, np.ceil(lengths / self.piece)).astype(np.intp)
        self._piece_edge = np.repeat(np.arange(len(lengths)), counts)
        offset = np.arange(len(self._piece_edge)) - np.repeat(np.cumsum(counts) - counts, counts)
        t = (offset + 0.5) / counts[self._piece_edge]
        mid = self._a[self._piece_edge] + t[:, None] * d[self._piece_edge]
        self._half = float((lengths / counts).max()) / 2.0 if len(lengths) else 0.0
        self._tree = cKDTree(mid) if len(mid) else None
        self._bbox = np.array(
            [[*r.min(axis=0), *r.max(axis=0)] for r in rings] if rings else np.zeros((0, 4))
        )
        # no point is deeper inside a ring than half the smaller side of the ring's bounding box
        self._reach = float((self._bbox[:, 2:] - self._bbox[:, :2]).min(axis=1).max()) / 2 if rings else 0.0

    def __repr__(self) -> str:
        return f"Obstacles({self.n_zones} zones, {len(self._a)} edges)"

    @staticmethod
    def _as_points(points: ArrayLike) -> FloatArray:
        try:
            q = np.asarray(points, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise InvalidStateError(f"`points` must be an (n, dim >= 2) array of reals: {err}") from err
        if q.ndim != 2 or q.shape[1] < 2:
            raise InvalidStateError(f"`points` must be an (n, dim >= 2) array, but found shape {q.shape}.")
        q = np.ascontiguousarray(q[:, :2])
        if not _bounded(q):
            row = int(np.flatnonzero(~(np.abs(q) <= MAX_MAGNITUDE).all(axis=1))[0])
            raise InvalidStateError(
                f"`points` must be finite and within {MAX_MAGNITUDE:g}, but found {q[row].tolist()} "
                f"at row {row}."
            )
        return q

    def _project(
        self, q: FloatArray, agent: IntArray, edge: IntArray, *, with_t: bool = False
    ) -> tuple[FloatArray, ...]:
        a = self._a[edge]
        d = self._b[edge] - a
        t = np.einsum("ij,ij->i", q[agent] - a, d)
        t = np.clip(
            np.divide(t, self._len_sq[edge], out=np.zeros_like(t), where=self._len_sq[edge] > 0), 0, 1
        )
        foot = a + t[:, None] * d
        gap = q[agent] - foot
        dist = np.sqrt(np.einsum("ij,ij->i", gap, gap))
        return (foot, dist, t) if with_t else (foot, dist)

    def _inside_nearest(self, p: FloatArray, edge: IntArray, t: FloatArray) -> NDArray[np.bool_]:
        """Whether each point is strictly inside the zone of its nearest edge, from that nearest feature:
        left of the edge (rings are counter-clockwise) when the nearest point is inside the edge; at a
        vertex, left of both edges meeting there when the vertex is convex, of either when it is reflex.
        The signs are exact (:func:`nfz.orient2d_many`); which feature is nearest is decided in floats."""
        from nfz.predicates import orient2d_many  # lazy: flocking imports without nfz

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

    def nearest(self, points: ArrayLike, /, *, within: float) -> BoundaryPoints:
        """For every point and every zone whose boundary is closer than `within`, the nearest boundary point.

        Parameters
        ----------
        points : (n, dim) array_like
            Agent positions; only the first two coordinates are used.
        within : float, keyword-only
            Search radius, > 0.

        Returns
        -------
        BoundaryPoints
            One row per (point, zone) pair closer than `within`, sorted by point then zone.

        Time complexity: O(n log e + k) for e edge pieces and k candidate (point, piece) pairs.
        """
        q = self._as_points(points)
        if isinstance(within, bool) or not isinstance(within, int | float | np.floating | np.integer):
            raise InvalidParameterError(f"`within` must be a positive real, but found {within!r}.")
        if not 0 < within <= MAX_MAGNITUDE:
            raise InvalidParameterError(f"`within` must be a positive real, but found {within!r}.")
        empty_i = np.zeros(0, dtype=np.intp)
        if self._tree is None or len(q) == 0:
            z2 = np.zeros((0, 2))
            return BoundaryPoints(empty_i, empty_i, z2, np.zeros(0), z2, np.zeros(0, dtype=bool))
        found = cKDTree(q).sparse_distance_matrix(self._tree, within + self._half, output_type="ndarray")
        agent = found["i"].astype(np.intp)
        edge = self._piece_edge[found["j"]]
        # several pieces of one edge: keep one
        key = np.unique(agent * len(self._a) + edge)
        agent, edge = key // len(self._a), key % len(self._a)
        foot, dist, t = self._project(q, agent, edge, with_t=True)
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
        gap = q[agent] - foot
        outward = np.divide(gap, dist[:, None], out=self._normal[edge].copy(), where=dist[:, None] > 0)
        outward[inside] *= -1.0
        return BoundaryPoints(agent, zone, foot, dist, outward, inside)

    def _deep_inside(
        self, q: FloatArray, rows: IntArray
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
        """The points ``q[rows]`` (all farther than any search radius from every boundary) that are strictly
        inside a zone: (row, zone, nearest boundary point, distance to it).

        Candidates are the points whose nearest edge piece is within :attr:`_reach` (the deepest a point
        can be) and which lie in the bounding box of that piece's ring and inside its edge by the
        nearest-feature test; each candidate is then decided exactly, as in :meth:`nearest`, from its
        nearest boundary feature over all zones (which, for disjoint zones, belongs to the zone holding
        it). A point of overlapping zones whose nearest edge belongs to a zone that does not hold it is
        not found.
        """
        empty = np.zeros(0, dtype=np.intp)
        if self._tree is None or not len(rows):
            return empty, empty, np.zeros((0, 2)), np.zeros(0)
        bound = (self._reach + self._half) * (1 + 1e-9) + 1e-9
        gap, piece = self._tree.query(q[rows], distance_upper_bound=bound)
        near = np.isfinite(gap)
        rows, edge = rows[near], self._piece_edge[piece[near]]
        box, p = self._bbox[self._edge_ring[edge]], q[rows]  # inside a ring is inside its bounding box
        boxed = (
            (box[:, 0] <= p[:, 0]) & (p[:, 0] <= box[:, 2]) & (box[:, 1] <= p[:, 1]) & (p[:, 1] <= box[:, 3])
        )
        rows, edge = rows[boxed], edge[boxed]
        if not len(rows):
            return empty, empty, np.zeros((0, 2)), np.zeros(0)
        _, _, t = self._project(q, rows, edge, with_t=True)
        maybe = self._inside_nearest(q[rows], edge, t)
        rows, gap = rows[maybe], gap[near][boxed][maybe]
        if not len(rows):
            return empty, empty, np.zeros((0, 2)), np.zeros(0)
        # the exact nearest edge: its nearest point is within gap + half, so a piece of it within gap + 2 half
        reach = gap + 2.0 * self._half
        pairs = cKDTree(q[rows]).sparse_distance_matrix(self._tree, float(reach.max()), output_type="ndarray")
        close = pairs["v"] <= reach[pairs["i"]]
        key = np.unique(pairs["i"][close] * len(self._a) + self._piece_edge[pairs["j"][close]])
        agent, edge = key // len(self._a), key % len(self._a)
        foot, dist, t = self._project(q[rows], agent, edge, with_t=True)
        order = np.lexsort((dist, agent))
        first = order[np.r_[True, agent[order][1:] != agent[order][:-1]]]
        agent, edge, foot, dist, t = agent[first], edge[first], foot[first], dist[first], t[first]
        inside = self._inside_nearest(q[rows[agent]], edge, t)
        return rows[agent[inside]], self._edge_zone[edge[inside]], foot[inside], dist[inside]

    def _contains_zone(self, q: FloatArray, z: int) -> NDArray[np.bool_]:
        """Even-odd crossing test of points against the rings of zone `z`, with exact orientations
        (:func:`nfz.orient2d_many`); points on the boundary are outside."""
        from nfz.predicates import orient2d_many  # lazy: flocking imports without nfz

        inside = np.zeros(len(q), dtype=bool)
        for r in np.flatnonzero(self.ring_zone == z):
            ring = self.rings[r]
            x0, y0, x1, y1 = self._bbox[r]
            cand = np.flatnonzero((q[:, 0] >= x0) & (q[:, 0] <= x1) & (q[:, 1] >= y0) & (q[:, 1] <= y1))
            if not len(cand):
                continue
            a, b = ring, np.roll(ring, -1, axis=0)
            step = max(1, _BLOCK // len(ring))
            for lo in range(0, len(cand), step):
                rows = cand[lo : lo + step]
                p = q[rows]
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
                parity = np.bincount(pi[cross], minlength=len(rows)) % 2 == 1
                # on an edge: collinear with it, within its y-span and its x-span
                on = side == 0
                lo_x = np.minimum(a[ei, 0], b[ei, 0]) <= p[pi, 0]
                hi_x = p[pi, 0] <= np.maximum(a[ei, 0], b[ei, 0])
                boundary = np.bincount(pi[on & lo_x & hi_x], minlength=len(rows)) > 0
                inside[rows] ^= parity & ~boundary
        return inside

    def contains(self, points: ArrayLike, /) -> NDArray[np.bool_]:
        """Which points are strictly inside which zone (the boundary is outside, as for routes).

        Parameters
        ----------
        points : (n, dim) array_like
            Positions; only the first two coordinates are used.

        Returns
        -------
        (n, n_zones) bool ndarray

        Time complexity: O(n v) in the worst case for v vertices, O(v) per point inside a zone's bounding
        box otherwise.
        """
        q = self._as_points(points)
        out = np.zeros((len(q), self.n_zones), dtype=bool)
        for z in range(self.n_zones):
            out[:, z] = self._contains_zone(q, z)
        return out

    def depth(self, points: ArrayLike, zone: ArrayLike, /) -> FloatArray:
        """Distance from each point to the boundary of its zone (the depth of an incursion when inside).

        Parameters
        ----------
        points : (k, dim) array_like
            Positions.
        zone : (k,) int array_like
            The zone of each point.

        Returns
        -------
        (k,) ndarray
            Euclidean distances to the zones' boundaries.
        """
        q = self._as_points(points)
        zone = np.asarray(zone)
        if zone.shape != (len(q),) or (len(zone) and not np.issubdtype(zone.dtype, np.integer)):
            raise InvalidStateError(
                f"`zone` must be a ({len(q)},) array of zone indices, but found {zone.dtype} {zone.shape}."
            )
        bad = (zone < 0) | (zone >= self.n_zones)
        if bad.any():
            raise InvalidStateError(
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
            for lo in range(0, len(rows), max(1, _BLOCK // len(edges))):
                block = rows[lo : lo + max(1, _BLOCK // len(edges))]
                agent = np.repeat(np.arange(len(block)), len(edges))
                points, dist = self._project(q[block], agent, np.tile(edges, len(block)))
                dist = dist.reshape(len(block), len(edges))
                best = dist.argmin(axis=1)
                out[block] = dist[np.arange(len(block)), best]
                foot[block] = points.reshape(len(block), len(edges), 2)[np.arange(len(block)), best]
        return foot, out
