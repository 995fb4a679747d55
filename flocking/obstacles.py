"""No-fly zones as obstacles in flight: nearest boundary points, containment and Olfati-Saber's beta-agents.

Routes planned by :mod:`nfz` keep a margin from every zone, but flocking forces can push an agent off its
route. :class:`ZoneRepulsion` is a :class:`~flocking.ControlTerm` that pushes agents away from the zones'
boundaries through Olfati-Saber's (2006, §VII) beta-agents: for each zone closer than a range, the agent
sees one virtual agent at the projection of its position onto the zone's boundary.

:class:`Obstacles` holds the zones' boundaries as an :class:`nfz.ZoneSet` (edge arrays with a k-d tree over
short pieces of the edges), so that the agents near a boundary are found without a loop over agents. It
accepts :class:`nfz.Zone` objects, shapely polygons or plain ``(m, 2)`` vertex arrays; :mod:`nfz` is
imported when the first :class:`Obstacles` is built, so ``import flocking`` needs neither nfz nor shapely.

Zones are planar: in three dimensions they are vertical prisms, and only the first two coordinates of the
agents are used; the repulsion is horizontal.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .control import ZoneRepulsion  # re-exported: its home is flocking.control
from .errors import InvalidParameterError, InvalidStateError
from .state import MAX_MAGNITUDE

__all__ = [
    "BoundaryPoints",
    "Obstacles",
    "ZoneRepulsion",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _shells(zone: Any, index: int) -> list[Any]:
    """The shells of one zone, unchecked: an :class:`nfz.Zone` (``.rings``), a shapely (Multi)Polygon or
    an (m, 2) vertex array; holes are ignored (a hole does not make a zone passable)."""
    if hasattr(zone, "rings"):
        return list(zone.rings)
    if hasattr(zone, "geoms"):
        return [g.exterior.coords for g in zone.geoms]
    if hasattr(zone, "exterior"):
        return [zone.exterior.coords]
    try:
        return [np.asarray(zone, dtype=np.float64)]
    except (TypeError, ValueError) as err:
        raise InvalidStateError(
            f"`zones[{index}]` must be a Zone, a polygon or an (m, 2) array, but found {zone!r}."
        ) from err


def _bounded_points(points: ArrayLike) -> ArrayLike:
    """``points`` unchanged when no coordinate exceeds :data:`~flocking.state.MAX_MAGNITUDE` (beyond it the
    flocking arithmetic overflows); nfz checks the shape and finiteness."""
    q = np.atleast_2d(np.asarray(points))
    if q.dtype.kind in "fiu" and q.ndim == 2:
        huge = (np.abs(q[:, :2]) > MAX_MAGNITUDE).any(axis=1)  # NaN is left to nfz's finiteness check
        if huge.any():
            row = int(np.flatnonzero(huge)[0])
            raise InvalidStateError(
                f"`points` must be finite and within {MAX_MAGNITUDE:g}, but found {q[row, :2].tolist()} "
                f"at row {row}."
            )
    return points


@contextmanager
def _state_errors() -> Iterator[None]:
    """nfz's ValueErrors about points, zone indices and rings, as flocking's InvalidStateError."""
    try:
        yield
    except ValueError as err:
        raise InvalidStateError(f"{str(err).rstrip('.')}.") from err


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

    A thin layer over :class:`nfz.ZoneSet` (built with :meth:`nfz.ZoneSet.from_rings`, so that any
    polygonal shape is accepted as it is), with :mod:`flocking`'s errors and agent positions of any
    dimension.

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
    zoneset : nfz.ZoneSet
        The zone set answering the queries.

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
        from nfz.zoneset import ZoneSet, as_ring  # lazy: flocking's core imports without nfz and shapely

        rings: list[FloatArray] = []
        ring_zone: list[int] = []
        for index, zone in enumerate(zones):
            for shell in _shells(zone, index):
                with _state_errors():
                    ring = as_ring(shell, argument=f"zones[{index}]")
                if not np.all(np.abs(ring) <= MAX_MAGNITUDE):  # beyond it the flocking arithmetic overflows
                    raise InvalidStateError(
                        f"`zones[{index}]` must have finite (m, 2) vertices within {MAX_MAGNITUDE:g}, "
                        f"but found a coordinate {float(np.abs(ring).max())!r}."
                    )
                rings.append(ring)
                ring_zone.append(index)
        if piece is not None and not (isinstance(piece, int | float) and 0 < piece <= MAX_MAGNITUDE):
            raise InvalidParameterError(f"`piece` must be a positive real, but found {piece!r}.")
        self.zoneset = ZoneSet.from_rings(rings, zone=np.asarray(ring_zone, dtype=np.intp), piece=piece)
        self.rings: tuple[FloatArray, ...] = self.zoneset.rings
        self.ring_zone = self.zoneset.ring_zone
        self.n_zones = self.zoneset.n_zones
        self.piece = self.zoneset.piece

    def __repr__(self) -> str:
        return f"Obstacles({self.n_zones} zones, {self.zoneset.n_edges} edges)"

    @property
    def _reach(self) -> float:
        """No point is deeper inside a zone than this (see :attr:`nfz.ZoneSet.reach`)."""
        return self.zoneset.reach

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
            One row per (point, zone) pair closer than `within`, sorted by point then zone (see
            :meth:`nfz.ZoneSet.nearest_boundary`).

        Time complexity: O(n log e + k) for e edge pieces and k candidate (point, piece) pairs.
        """
        if isinstance(within, bool) or not isinstance(within, int | float | np.floating | np.integer):
            raise InvalidParameterError(f"`within` must be a positive real, but found {within!r}.")
        if not 0 < within <= MAX_MAGNITUDE:
            raise InvalidParameterError(f"`within` must be a positive real, but found {within!r}.")
        with _state_errors():
            found = self.zoneset.nearest_boundary(_bounded_points(points), within=within)
        return BoundaryPoints(
            found.point, found.zone, found.foot, found.distance, found.outward, found.inside
        )

    def _deep_inside(
        self, q: FloatArray, rows: IntArray
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
        """The points ``q[rows]`` that are strictly inside a zone, however deep: (row, zone, nearest
        boundary point, distance to it), by :meth:`nfz.ZoneSet.nearest_exit`."""
        found = self.zoneset.nearest_exit(q[rows])
        return rows[found.point], found.zone, found.foot, found.distance

    def contains(self, points: ArrayLike, /) -> NDArray[np.bool_]:
        """Which points are strictly inside which zone (the boundary is outside, as for routes): the
        (n, dim) ``points`` of :meth:`nfz.ZoneSet.containing` as an (n, n_zones) bool ndarray.

        Time complexity: O(n v) in the worst case for v vertices, O(v) per point inside a zone's bounding
        box otherwise (see :meth:`nfz.ZoneSet.containing`).
        """
        with _state_errors():
            point, zone = self.zoneset.containing(_bounded_points(points))
        out = np.zeros((len(np.asarray(points)), self.n_zones), dtype=bool)
        out[point, zone] = True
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
        with _state_errors():
            return self.zoneset.distance_to_boundary(_bounded_points(points), zone)
