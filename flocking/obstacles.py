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

from .errors import InvalidParameterError, InvalidStateError
from .params import Params
from .sim import Observations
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
                    rings.append(as_ring(shell, argument=f"zones[{index}]"))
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
            found = self.zoneset.nearest_boundary(points, within=within)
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
            point, zone = self.zoneset.containing(points)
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
            return self.zoneset.distance_to_boundary(points, zone)


def _check_gain(name: str, value: float, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InvalidParameterError(f"`{name}` must be a real number, but found {value!r}.")
    value = float(value)
    if not value <= MAX_MAGNITUDE or value < 0 or (positive and value == 0):
        kind = "positive" if positive else "non-negative"
        raise InvalidParameterError(
            f"`{name}` must be {kind} and finite (at most {MAX_MAGNITUDE:g}), but found {value!r}."
        )
    return value


class ZoneRepulsion:
    """Olfati-Saber's beta-agent repulsion from no-fly zones, as a :class:`~flocking.ControlTerm`.

    For each agent ``i`` and each zone ``k`` whose boundary is closer than `range`, a beta-agent sits at
    the projection ``q_ik`` of ``q_i`` onto the boundary, and the term adds::

        u_beta_i = sum_k  -c1 phi_beta(||q_ik - q_i||_sigma) a_ik  +  c2 b_ik (p_ik - p_i)

    with ``phi_beta(z) = rho_h(z / d_beta) (sigma_1(z - d_beta) - 1) <= 0`` (zero beyond ``d_beta``, the
    sigma-norm of `range`), ``b_ik = rho_h(||q_ik - q_i||_sigma / d_beta)`` and ``a_ik`` the unit vector
    out of the zone at the agent. Two documented changes to Olfati-Saber's Algorithm 3, both so that
    the push is strongest at the boundary and always points out of the zone:

    - the direction is the unit ``a_ik`` rather than ``sigma_eps(q_ik - q_i)``, whose norm vanishes at the
      boundary, and an agent inside a zone is pushed outwards at full strength (``z = 0``), towards the
      nearest boundary point however deep it is (even beyond `range`);
    - the beta-agent's velocity ``p_ik`` is ``p_i`` without its component *into* the zone (Olfati-Saber
      removes the whole normal component, which would also slow an agent leaving the zone).

    Parameters
    ----------
    zones : Obstacles or iterable of zones
        The zones (see :class:`Obstacles`).
    range : float, keyword-only
        Euclidean distance from a boundary within which it repels, > 0. Choose it below the planning
        margin so that an agent on its route feels nothing.
    c1 : float, keyword-only
        Gain of the position term, >= 0 (default 20: up to about 40 m/s^2 at the boundary).
    c2 : float, keyword-only
        Gain of the velocity term, >= 0 (default 2).
    h : float, keyword-only
        Bump parameter of ``rho_h``, in ``[0, 1)`` (Olfati-Saber: 0.9 for beta-agents).

    Examples
    --------
    >>> from flocking import Observations
    >>> term = ZoneRepulsion([[(0, 0), (10, 0), (10, 10), (0, 10)]], range=5.0)
    >>> q = np.array([[12.0, 5.0], [30.0, 5.0]])
    >>> none = np.zeros(0, dtype=np.intp)
    >>> obs = Observations(q, np.zeros_like(q), q, none, none, np.zeros((0, 2)), np.zeros((0, 2)), True)
    >>> u = term(obs, Params())
    >>> bool(u[0, 0] > 0.0), u[1].tolist()
    (True, [0.0, 0.0])
    """

    def __init__(
        self,
        zones: Obstacles | Iterable[Any],
        /,
        *,
        range: float,
        c1: float = 20.0,
        c2: float = 2.0,
        h: float = 0.9,
    ) -> None:
        self.obstacles = zones if isinstance(zones, Obstacles) else Obstacles(zones)
        self.range = _check_gain("range", range, positive=True)
        self.c1 = _check_gain("c1", c1)
        self.c2 = _check_gain("c2", c2)
        self.h = _check_gain("h", h)
        if self.h >= 1.0:
            raise InvalidParameterError(f"`h` must satisfy 0 <= h < 1, but found {h!r}.")

    def __repr__(self) -> str:
        return f"ZoneRepulsion({self.obstacles!r}, range={self.range}, c1={self.c1}, c2={self.c2})"

    def __call__(self, observations: Observations, params: Params, /) -> FloatArray:
        """The accelerations (n, dim) away from the zones, for the agents' observed positions."""
        q, p = observations.positions, observations.velocities
        u = np.zeros_like(q, dtype=np.float64)
        if len(q) == 0 or self.obstacles.n_zones == 0:
            return u
        found = self.obstacles.nearest(q, within=self.range)
        agent, inside, outward = found.agent, found.inside, found.outward
        if self.obstacles._reach >= self.range:
            # agents deeper inside a zone than `range` see no boundary: push them out to the nearest one
            rest = np.ones(len(q), dtype=bool)
            rest[agent] = False
            deep, _, foot, dist = self.obstacles._deep_inside(q[:, :2], np.flatnonzero(rest))
            if len(deep):
                out = (foot - q[deep, :2]) / dist[:, None]  # dist > range > 0
                agent, outward = np.concatenate([agent, deep]), np.concatenate([outward, out])
                inside = np.concatenate([inside, np.ones(len(deep), dtype=bool)])
                dist = np.concatenate([found.distance, dist])
            else:
                dist = found.distance
        else:
            dist = found.distance
        if not len(agent):
            return u
        eps = params.eps
        sig = lambda x: x * x / (np.sqrt(1.0 + eps * x * x) + 1.0)  # noqa: E731  sigma-norm of a distance
        d_beta = float(sig(np.float64(self.range)))
        z = np.where(inside, 0.0, sig(dist))
        t = np.clip(z / d_beta, self.h, 1.0)
        bump = 0.5 * (1.0 + np.cos(np.pi * (t - self.h) / (1.0 - self.h)))
        s = z - d_beta
        push = self.c1 * bump * (1.0 - s / np.sqrt(1.0 + s * s))  # -c1 phi_beta >= 0
        v = p[agent, :2]
        into = np.minimum(np.einsum("ij,ij->i", v, outward), 0.0)  # normal speed into the zone
        push -= self.c2 * bump * into
        force = push[:, None] * outward
        for k in range(2):
            u[:, k] = np.bincount(agent, weights=force[:, k], minlength=len(q))
        return u
