"""Route following: every agent flies its own list of waypoints (from :func:`nfz.plan` or any planner).

A :class:`Routes` holds the waypoints of many agents padded into one ``(k, w, dim)`` array, keyed by agent
id, so they stay attached to the agents when arrived ones leave or :func:`~flocking.simulate` reorders
rows. The only per-agent route state in flight is :attr:`State.goals <flocking.State.goals>`: it holds the
waypoint each agent currently flies to, so the migration term ``-c1 (q_i - q_goal_i)`` and the direction
coefficient's ``v_opt`` (the report's "direction of its goal (or its next waypoint)", §3.1.3) both target
it with no change to the model. :meth:`Routes.arrive` replaces the simulator's arrival stage: it advances
waypoints, then removes the agents that reached the last one.

The advance rule: an agent flying to waypoint ``w_k`` (not the last) switches to ``w_{k+1}`` when, during
the step, it came within `capture_radius` of ``w_k`` (the swept test of :func:`~flocking.arrive`), **or**
it is past ``w_k``'s bisector plane: the plane through ``w_k`` normal to ``u_in + u_out``, the sum of the
unit directions of the legs in and out (normal to ``u_in`` at a U-turn), and no more than `capture_radius`
short of ``w_k`` along ``u_in``. An agent pushed aside by its flock therefore turns the corner instead of
orbiting the waypoint; the start of a leg is never past the plane of its end; and at a sharp turn, whose
bisector plane is nearly parallel to the leg in, an agent a little to the outer side of the leg does not
skip the corner from far before it. It may advance over several waypoints in one step. The last
waypoint is the goal: an agent arrives, and leaves, as in :func:`~flocking.arrive` (within
``params.arrival_radius``).

Damping: with the report's ``c2 = 0`` nothing damps a lone agent, and one with a sideways velocity orbits
its waypoint. Route following therefore needs ``c2 > 0``. The report's migration term is also linear in
the distance to the goal, so with waypoints hundreds of metres away it dwarfs the flocking repulsion
(``c1 = 0.05`` pulls at 10 m/s^2 from 200 m) and agents fly through each other. :class:`Migration` is
Olfati-Saber's (2006, Algorithm 2) bounded form ``-c1 sigma_1(q_i - q_goal_i) - c2 p_i`` as a control
term: the pull never exceeds ``c1``, the cruise speed is ``c1 / c2``, and the repulsion stays in charge at
close range. Use it with ``Params(c1=0.0, c2=0.0)`` (it refuses to run on top of the linear term).

Holding the legs: :class:`Migration` damps the whole velocity, so at a vehicle's scale (``c2 = 0.056``
1/s for the PAV preset) a corner's cross-leg velocity dies out over minutes and the agent flies far off
the new leg. :class:`~flocking.RouteFollowing` (:meth:`Routes.following`) steers towards a gamma-agent
on the route a turn radius ahead (:meth:`Routes.lookahead`) and damps the velocity *error*; the
scenario builders fly it with every vehicle preset.

Routes should be planned with a margin wider than the capture radius plus the flock's spread, since a
captured corner is cut by up to the capture radius. A turn also overshoots, on its outer side (away from
the zone a route wraps around): with a pull of 1 m/s^2 at 5 m/s a right-angle corner overshoots by about
15 m with a 5 m capture radius, 5 m with a 20 m one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import gain, real
from ._geometry import swept_gap_sq
from .control import Migration, RouteFollowing  # re-exported: their home is flocking.control
from .errors import InvalidParameterError, InvalidStateError
from .params import Params
from .sim import DEFAULT_PIPELINE, ControlTerm, Pipeline
from .state import MAX_MAGNITUDE, State, _bounded

__all__ = [
    "Migration",
    "RouteFollowing",
    "Routes",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


class Routes:
    """The waypoint lists of many agents, padded into arrays and keyed by agent id.

    Parameters
    ----------
    routes : sequence of nfz.Route or (m_k, dim) array_like
        One route per agent, start first and goal last (``m_k >= 1``; consecutive repeated waypoints are
        dropped). All routes have the same dimension.
    ids : (k,) array_like of int or None, keyword-only
        The agents' ids; ``None`` means ``0, ..., k - 1`` (the ids of :meth:`start`).
    capture_radius : float, keyword-only
        An agent within this distance of its current waypoint moves on to the next one, >= 0.

    Attributes
    ----------
    ids : (k,) int ndarray
        The agents' ids.
    waypoints : (k, w, dim) ndarray
        The waypoints, each route padded with copies of its goal up to the longest one's ``w``.
    counts : (k,) int ndarray
        Number of waypoints of each route.
    lengths : (k,) ndarray
        Planned length of each route.
    capture_radius : float

    Raises
    ------
    InvalidStateError
        If a route is empty, not finite, of another dimension, or revisits a waypoint other than its
        start (the current waypoint is found from ``State.goals``, so it must be unique), or the ids are
        not distinct integers.
    InvalidParameterError
        If `capture_radius` is negative or not finite.

    Examples
    --------
    >>> import flocking
    >>> routes = Routes([[(0, 0), (100, 0), (100, 100)]], capture_radius=20.0)
    >>> state = routes.start()
    >>> state.goals.tolist(), routes.legs(state).tolist()
    ([[100.0, 0.0]], [1])
    >>> params = flocking.Params(c1=0.0, c2=0.0, max_speed=6.0)
    >>> pipeline = routes.pipeline(terms=[Migration(c1=1.0, c2=0.2)])  # cruise at 5 m/s
    >>> traj = flocking.simulate(state, params, steps=600, pipeline=pipeline)
    >>> traj.all_arrived, float(np.nanmax(traj.positions[:, 0, 0])) < 106.0  # overshoots the corner by < 6 m
    (True, True)
    """

    def __init__(
        self, routes: Sequence[Any], /, *, ids: ArrayLike | None = None, capture_radius: float = 10.0
    ) -> None:
        self.capture_radius = gain("capture_radius", capture_radius)
        lists: list[FloatArray] = []
        dim = None
        for index, route in enumerate(routes):
            try:
                w = np.asarray(getattr(route, "waypoints", route), dtype=np.float64)
            except (TypeError, ValueError) as err:
                raise InvalidStateError(
                    f"`routes[{index}]` must be an (m, dim) array of reals, "
                    f"but found {type(route).__name__} ({err})."
                ) from err
            if w.ndim != 2 or len(w) == 0 or w.shape[1] < 1:
                raise InvalidStateError(
                    f"`routes[{index}]` must be an (m, dim) array, but found shape {w.shape}."
                )
            if not _bounded(w):
                raise InvalidStateError(
                    f"`routes[{index}]` must be finite and within {MAX_MAGNITUDE:g}, but found "
                    f"{np.abs(w).max()!r}."
                )
            if dim is not None and w.shape[1] != dim:
                raise InvalidStateError(
                    f"`routes[{index}]` must have dimension {dim} like `routes[0]`, but found {w.shape[1]}."
                )
            dim = w.shape[1]
            keep = np.ones(len(w), dtype=bool)
            keep[1:] = (w[1:] != w[:-1]).any(axis=1)
            w = w[keep]
            if len(w) == 1:
                w = np.vstack([w, w])  # start == goal: one zero-length leg
            if len(np.unique(w[1:], axis=0)) != len(w) - 1:
                raise InvalidStateError(
                    f"`routes[{index}]` revisits a waypoint; split it into routes that do not."
                )
            lists.append(w)
        k = len(lists)
        dim = dim or 2
        self.counts = np.array([len(w) for w in lists], dtype=np.intp)
        width = int(self.counts.max()) if k else 2
        self.waypoints = np.empty((k, width, dim))
        for row, w in enumerate(lists):
            self.waypoints[row, : len(w)] = w
            self.waypoints[row, len(w) :] = w[-1]
        legs = np.diff(self.waypoints, axis=1)  # (k, w - 1, dim), zero on the padding
        norm = np.linalg.norm(legs, axis=2, keepdims=True)
        unit = np.divide(legs, norm, out=np.zeros_like(legs), where=norm > 0)
        self.lengths = norm[..., 0].sum(axis=1)
        # bisector normals of the interior waypoints 1 .. count - 2; zero elsewhere (never tested)
        self._normals = np.zeros_like(self.waypoints)
        bis = unit[:, :-1] + unit[:, 1:]
        uturn = np.linalg.norm(bis, axis=2) < 1e-9
        bis[uturn] = unit[:, :-1][uturn]
        self._normals[:, 1:-1] = bis
        self._incoming = np.zeros_like(self.waypoints)  # u_in of each waypoint 1 .. count - 1
        self._incoming[:, 1:] = unit
        self._leg_lengths = np.zeros(self.waypoints.shape[:2])  # length of the leg into each waypoint
        self._leg_lengths[:, 1:] = norm[..., 0]
        if ids is None:
            self.ids = np.arange(k, dtype=np.int64)
        else:
            self.ids = np.asarray(ids)
            if self.ids.shape != (k,) or (k and not np.issubdtype(self.ids.dtype, np.integer)):
                raise InvalidStateError(
                    f"`ids` must be a ({k},) array of integers, but found {self.ids.dtype} {self.ids.shape}."
                )
            if (
                k
                and np.issubdtype(self.ids.dtype, np.unsignedinteger)
                and self.ids.max() > np.iinfo(np.int64).max
            ):
                raise InvalidStateError(f"`ids` must fit in int64, but found {int(self.ids.max())}.")
            self.ids = self.ids.astype(np.int64)
            if len(np.unique(self.ids)) != k:
                raise InvalidStateError(f"`ids` must be distinct, but found {self.ids.tolist()[:20]!r}.")
        self._order = np.argsort(self.ids)
        # id -> row table when the ids are dense enough (the usual 0..k-1): a gather instead of a search
        self._lookup: IntArray | None = None
        if k and int(self.ids.max()) - int(self.ids.min()) < 4 * k + 16:
            self._lookup = np.full(int(self.ids.max()) - int(self.ids.min()) + 1, -1, dtype=np.intp)
            self._lookup[self.ids - self.ids.min()] = np.arange(k)

    def __len__(self) -> int:
        return len(self.ids)

    def __repr__(self) -> str:
        return f"Routes({len(self)} routes, up to {self.waypoints.shape[1]} waypoints)"

    @classmethod
    def plan(
        cls,
        origins: ArrayLike,
        destinations: ArrayLike,
        zones: Any,
        /,
        *,
        margin: float,
        planner: str = "visibility",
        capture_radius: float = 10.0,
        ids: ArrayLike | None = None,
    ) -> Routes:
        """Plan one route per origin/destination pair around `zones` with :mod:`nfz`, then wrap them.

        With ``planner="visibility"`` the map is prepared once (:class:`nfz.VisibilityGraph`) and every
        route is the exact shortest path; any other name goes through :func:`nfz.plan`.

        Parameters
        ----------
        origins, destinations : (k, 2) array_like
            Start and goal of each agent.
        zones : iterable of nfz.Zone or polygon
            The no-fly zones.
        margin : float, keyword-only
            Clearance the routes keep from the zones.
        planner : str, keyword-only
            An :func:`nfz.planners` name.
        capture_radius, ids : keyword-only
            As for :class:`Routes`.

        Returns
        -------
        Routes

        Raises
        ------
        InvalidStateError
            If `origins` and `destinations` are not finite (k, 2) arrays of one shape.
        InvalidParameterError
            If `margin` is negative or not finite, or `planner` is not an :func:`nfz.planners` name.
        nfz.NFZError
            As :func:`nfz.plan` (an endpoint in a zone, no path, ...).
        """
        import nfz  # lazy: flocking imports without nfz

        starts = np.asarray(origins, dtype=np.float64)
        goals = np.asarray(destinations, dtype=np.float64)
        if starts.shape != goals.shape or starts.ndim != 2 or starts.shape[1] != 2:
            raise InvalidStateError(
                f"`origins` and `destinations` must be (k, 2) arrays of one shape, "
                f"but found {starts.shape} and {goals.shape}."
            )
        for name, points in (("origins", starts), ("destinations", goals)):
            if not np.isfinite(points).all():
                row = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0])
                raise InvalidStateError(
                    f"`{name}` must be finite, but found {points[row].tolist()} at row {row}."
                )
        gain("margin", margin, high=math.inf)
        if planner not in nfz.planners():
            raise InvalidParameterError(
                f"`planner` must be one of {sorted(nfz.planners())}, but found {planner!r}."
            )
        zones = nfz.as_zones(zones)
        if planner == "visibility":
            graph = nfz.VisibilityGraph(zones, margin=margin)
            found = [graph.shortest_path(s, g) for s, g in zip(starts, goals, strict=True)]
        else:
            found = [
                nfz.plan(s, g, zones, margin=margin, planner=planner)
                for s, g in zip(starts, goals, strict=True)
            ]
        return cls(found, ids=ids, capture_radius=capture_radius)

    def rows(self, ids: ArrayLike, /) -> IntArray:
        """Rows of :attr:`waypoints` of the agents with these ids.

        Raises
        ------
        InvalidStateError
            If an id has no route.
        """
        ids = np.asarray(ids, dtype=np.int64)
        if not len(self.ids):
            if len(ids):
                raise InvalidStateError(f"agent id {int(ids[0])} has no route.")
            return np.zeros(0, dtype=np.intp)
        if self._lookup is not None:
            offset = ids - self.ids.min()
            inside = (offset >= 0) & (offset < len(self._lookup))
            rows = self._lookup[np.where(inside, offset, 0)]
            bad = ~inside | (rows < 0)
            if bad.any():
                raise InvalidStateError(f"agent id {int(ids[bad][0])} has no route.")
            return rows
        at = np.minimum(np.searchsorted(self.ids, ids, sorter=self._order), len(self.ids) - 1)
        rows = self._order[at]
        bad = self.ids[rows] != ids
        if bad.any():
            raise InvalidStateError(f"agent id {int(ids[bad][0])} has no route.")
        return rows

    def start(self, *, speed: float = 0.0, time: float = 0.0) -> State:
        """The agents at the start of their routes, flying to their second waypoint.

        Parameters
        ----------
        speed : float, keyword-only
            Initial speed along the first leg (default at rest).
        time : float, keyword-only
            Initial time.

        Returns
        -------
        State
            Rows in the order of the routes, ids :attr:`ids`.

        Raises
        ------
        InvalidParameterError
            If `speed` is negative or not finite, or `time` not finite.
        """
        gain("speed", speed, high=math.inf)
        real("time", time)
        q = self.waypoints[:, 0].copy()
        goals = self.waypoints[:, 1].copy()
        leg = goals - q
        norm = np.linalg.norm(leg, axis=1, keepdims=True)
        p = speed * np.divide(leg, norm, out=np.zeros_like(leg), where=norm > 0)
        return State(q, p, goals, self.ids.copy(), time)

    def legs(self, state: State, /) -> IntArray:
        """Index of the waypoint each agent of `state` flies to (>= 1), found from ``state.goals``.

        Raises
        ------
        InvalidStateError
            If an agent has no route or its goal is none of its route's waypoints.
        """
        return self._legs(self.rows(state.ids), state)

    def _legs(self, rows: IntArray, state: State) -> IntArray:
        return self._legs_of(rows, state.goals, state.ids)

    def _legs_of(self, rows: IntArray, goals: FloatArray, ids: IntArray) -> IntArray:
        if not len(rows):
            return np.zeros(0, dtype=np.intp)
        match = (self.waypoints[rows, 1:] == goals[:, None, :]).all(axis=2)
        legs = match.argmax(axis=1) + 1
        bad = ~match[np.arange(len(rows)), legs - 1]
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InvalidStateError(
                f"agent id {int(ids[k])} flies to {goals[k].tolist()}, which is not on its route."
            )
        return legs

    def lookahead(
        self, positions: ArrayLike, goals: ArrayLike, ids: ArrayLike, /, *, distance: float
    ) -> FloatArray:
        """The points `distance` ahead along each agent's route from its foot point on its current leg.

        The current leg of an agent is the one into its goal (``goals[k]``, a waypoint of its route, as
        :attr:`State.goals <flocking.State.goals>`); its foot point is the projection of its position onto
        that leg, clamped to the leg. The point returned lies on the route `distance` further along it
        (over the following legs if the current one ends sooner), or is the route's goal.

        Parameters
        ----------
        positions, goals : (n, dim) array_like
            The agents' positions and current goals.
        ids : (n,) array_like of int
            The agents' ids.
        distance : float, keyword-only
            How far ahead along the route, >= 0.

        Returns
        -------
        (n, dim) ndarray

        Raises
        ------
        InvalidStateError
            If an agent has no route or its goal is none of its route's waypoints.
        InvalidParameterError
            If `distance` is negative or not finite.

        Time complexity: O(n w dim) for n agents and routes of up to w waypoints.

        Examples
        --------
        >>> routes = Routes([[(0, 0), (100, 0), (100, 100)]])
        >>> routes.lookahead([[30.0, 5.0]], [[100.0, 0.0]], [0], distance=120.0).tolist()
        [[100.0, 50.0]]
        """
        distance = gain("distance", distance)
        q = np.asarray(positions, dtype=np.float64)
        goal = np.asarray(goals, dtype=np.float64)
        ids_ = np.asarray(ids)
        rows = self.rows(ids_)
        legs = self._legs_of(rows, goal, ids_)
        return self._lookahead(rows, legs, q, distance)

    def _lookahead(self, rows: IntArray, legs: IntArray, q: FloatArray, distance: float) -> FloatArray:
        start = self.waypoints[rows, legs - 1]
        unit = self._incoming[rows, legs]
        length = self._leg_lengths[rows, legs]
        along = np.clip(np.einsum("ij,ij->i", q - start, unit), 0.0, length)
        ahead = along + distance  # the distance along the current leg to cover
        point = start + np.minimum(ahead, length)[:, None] * unit
        left = ahead - length
        last = self.counts[rows] - 1
        k = legs.copy()
        for _ in range(self.waypoints.shape[1]):
            more = np.flatnonzero((left > 0.0) & (k < last))
            if not len(more):
                break
            k[more] += 1
            r, kk = rows[more], k[more]
            step = np.minimum(left[more], self._leg_lengths[r, kk])
            point[more] = self.waypoints[r, kk - 1] + step[:, None] * self._incoming[r, kk]
            left[more] -= self._leg_lengths[r, kk]
        return point

    def advance(self, state: State, params: Params, /) -> State:
        """Move each agent's goal on along its route by the advance rule (see the module docstring).

        Parameters
        ----------
        state : State
            The agents after the dynamics stage (``positions - dt * velocities`` is where they started
            the step).
        params : Params
            Supplies ``dt``.

        Returns
        -------
        State
            The same agents, with ``goals`` at their current waypoints.

        Time complexity: O(n w dim) for n agents and routes of up to w waypoints.
        """
        return self._advance(state, params)[0]

    def _advance(self, state: State, params: Params) -> tuple[State, IntArray, IntArray]:
        rows = self.rows(state.ids)
        legs = self._legs(rows, state)
        last = self.counts[rows] - 1
        q = state.positions
        moved = False
        for _ in range(self.waypoints.shape[1]):
            active = np.flatnonzero(legs < last)
            if not len(active):
                break
            r, k = rows[active], legs[active]
            target = self.waypoints[r, k]
            rel = q[active] - target
            passed = np.einsum("ij,ij->i", rel, self._normals[r, k]) >= 0.0
            passed &= np.einsum("ij,ij->i", rel, self._incoming[r, k]) >= -self.capture_radius
            swept = swept_gap_sq(q[active], state.velocities[active], params.dt, target)
            passed |= swept <= self.capture_radius**2
            if not passed.any():
                break
            legs[active[passed]] += 1
            moved = True
        if moved:
            state = State._trusted(
                q, state.velocities, self.waypoints[rows, legs], state.ids, state.time, state.accelerations
            )
        return state, rows, legs

    def arrive(self, state: State, params: Params, /) -> State:
        """Arrival stage for route following: :meth:`advance`, then remove the agents that came within
        ``params.arrival_radius`` of their last waypoint during the step (swept, as :func:`~flocking.arrive`).

        Parameters
        ----------
        state : State
            The agents after the dynamics stage.
        params : Params
            Supplies ``dt`` and ``arrival_radius``.

        Returns
        -------
        State
            The agents still flying, goals moved on.
        """
        if state.n == 0:
            return state
        state, rows, legs = self._advance(state, params)
        final = legs == self.counts[rows] - 1
        swept = swept_gap_sq(state.positions, state.velocities, params.dt, state.goals)
        arrived = final & (swept <= params.arrival_radius**2)
        return state.take(~arrived) if arrived.any() else state

    def following(self, migration: Migration, /, *, yield_to: Any = None) -> RouteFollowing:
        """The :class:`~flocking.RouteFollowing` term that holds these routes' legs, with `migration`'s
        cruise speed and pull, yielding to the right-hand rule `yield_to` (a
        :class:`~flocking.RightHandRule` or ``None``; :meth:`RouteFollowing.from_migration`).

        Returns
        -------
        RouteFollowing
        """
        return RouteFollowing.from_migration(self, migration, yield_to=yield_to)

    def pipeline(
        self, base: Pipeline = DEFAULT_PIPELINE, /, *, terms: Sequence[ControlTerm] = ()
    ) -> Pipeline:
        """`base` (default :data:`~flocking.DEFAULT_PIPELINE`) with :meth:`arrive` as its arrival stage and
        `terms` added to its control terms.

        Returns
        -------
        Pipeline
        """
        return replace(base, arrive=self.arrive, terms=(*base.terms, *terms))
