"""An exact shortest-route planner whose visibility edges are found on demand, per query.

:class:`OnDemandGraph` answers the same queries as :class:`nfz.VisibilityGraph`, with the same lengths,
but prepares only what costs O(n log n) (inflated zones, ring tables, nodes, a grid of the nodes); each
query runs A* and tests only the edges its search reaches.  The engine is :mod:`nfz._lazy` (with the
nodes' bitangent lists of :mod:`nfz._bitangents`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._lazy import Tables, shortest_chain
from .route import Route
from .visibility import VisibilityGraph

__all__ = ["OnDemandGraph"]


class OnDemandGraph(VisibilityGraph):
    """A map of zones prepared for exact shortest routes, its visibility edges found only when a query
    needs them.

    The routes are those of :class:`nfz.VisibilityGraph` on the same zones (same nodes, same edges,
    same lengths), and so are the arguments, the endpoint rules and the errors; it derives from it, so
    it fits wherever a visibility graph is expected.  Preparation is cheap and a query costs more; use it
    on large maps, or maps queried a few times, where building every edge first would dominate.

    Parameters
    ----------
    zones : iterable of Zone, shapely polygons or (n, 2) vertex arrays, or a GeoDataFrame (see as_zones)
        The zones' true shapes; they may overlap or touch.
    margin : float, default 0.0
        Safety margin: zones are grown by :func:`nfz.inflate`.
    boundary : Zone or polygon, optional
        A flying corridor every route must stay inside.
    quad_segs : int, default 8
        Chords per quarter circle of the inflated zones' rounded corners.

    Attributes
    ----------
    zones, inflated, boundary, nodes
        As for :class:`nfz.VisibilityGraph`.
    timings : dict of str to float
        Seconds spent preparing: ``"nodes"`` (zones, rings, nodes and their grid); ``"edges"`` is 0.
    work : dict of str to int
        The last query's ``expanded`` nodes and exact ``visibility_tests``.

    Raises
    ------
    InvalidZoneError
        For an invalid zone or boundary, naming it.
    ValueError
        For a negative or non-finite margin.

    Notes
    -----
    *Algorithm.*  A query runs A* from ``start`` with the Euclidean heuristic ``h(v) = |v goal|``.  When a
    vertex ``u`` is closed, its candidate edges are the nodes ``v`` tangent at both ends (the exact
    orientation test of :class:`nfz.VisibilityGraph`; at ``start`` only at ``v``), plus ``goal`` when
    the line from the goal is tangent at ``u``.  A node far from the goal (more than two cells of the
    nodes' grid) on a map whose nodes have few bitangents (about ``n p^2`` for the mean share ``p`` of
    directions their arcs of tangent lines cover; 200 at most) takes them all from its *bitangent
    list*, which does not depend on the query: it is found once by line bins (tangent lines binned by
    direction and sorted by offset, binary searches, then the exact test) and kept.  Otherwise they are
    generated in rounds of confocal ellipses ``|uv| + |v goal| <= M_k`` (``M_k`` growing geometrically
    beyond ``h(u)``) from a grid of the nodes; the ones not generated yet wait behind one queue entry of
    key ``g(u) + M_k``.  A candidate enters the queue with key ``g(u) + |uv| + h(v)`` *before* its
    visibility is known; only when it reaches the head is its exact visibility decided
    (:meth:`nfz._rings.Rings.visible`, with the dense ring filter for small batches), in one batch with
    the next candidates of the queue's first vertices and of the head edge's far node within 5 % of the
    trip's length, cached across queries; a blocked edge is dropped (lazy A*).  A search from the goal
    takes turns with it, with doubling budgets, so that an endpoint cut off in a small pocket costs
    that pocket's size.

    *Exactness.*  The graph searched is exactly the prepared graph of :class:`nfz.VisibilityGraph`: the
    same tangency and visibility predicates decide every edge (float filters only where Shewchuk's error
    bound proves their sign, the exact predicate elsewhere).  The heuristic is consistent, so A* closes
    each node at its shortest distance; lazy evaluation only postpones each edge's test to when its key
    (a lower bound of any route through it) is the smallest in the queue, and a deferred entry's key is
    a lower bound of every candidate not generated yet, so no edge that could shorten the route is
    skipped.  The grid's cell selection and the line bins use float bounds padded far above their
    rounding error and so return supersets, which the exact test decides.  Lengths equal those of the
    eager graph up to the order of the float additions (ties between equally long routes may pick
    different waypoints).

    Time complexity: preparation O(n log n) for n ring vertices (Rings, Nodes, the grid).  A query
    O(E (C + c_e) + T (r + c)) for the E nodes closed (those with ``g + h`` below the route's length:
    inside its ellipse), C occupied grid cells, the c_e candidates of each closed node (its ellipses'
    nodes, or its bitangent list, built once in O(b log b) for the b candidates its line bins give), and
    the T edges tested exactly against r near rings and c candidate vertices.

    Examples
    --------
    >>> g = OnDemandGraph([[(0, 0), (2, 0), (2, 2), (0, 2)]])
    >>> route = g.shortest_path((-1, 1.5), (3, 1.5))
    >>> route.waypoints.tolist(), round(route.length, 6)
    ([[-1.0, 1.5], [0.0, 2.0], [2.0, 2.0], [3.0, 1.5]], 4.236068)
    """

    def __init__(
        self,
        zones: Any,
        /,
        *,
        margin: float = 0.0,
        boundary: Any = None,
        quad_segs: int = 8,
    ) -> None:
        t0 = time.perf_counter()
        self._prepare_nodes(zones, margin, boundary, quad_segs)
        self._tables = Tables(self._rings, self._nodes)
        self._pruned = None
        self.all_pairs = False
        self.work = {"expanded": 0, "visibility_tests": 0}
        self.timings = {"nodes": time.perf_counter() - t0, "edges": 0.0}

    def _waypoints(
        self, start: NDArray[np.float64], goal: NDArray[np.float64], simple: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float64]:
        """The shortest route's waypoints between two points already known to lie in free space, by the
        lazy A* of :func:`nfz._lazy.shortest_chain`."""
        if np.array_equal(start, goal):
            return np.array([start, goal])
        if simple is None:
            simple = self._rings.free_points(np.stack((start, goal)))
        own_s, own_g = (int(o) for o in np.where(simple, -2, -1))
        chain, self.work = shortest_chain(self._tables, start, goal, own_s, own_g)
        if chain is None:
            raise self._no_path(start, goal)
        return np.concatenate(
            (start[None], self.nodes[np.asarray(chain, np.intp)].reshape(-1, 2), goal[None])
        )

    def shortest_path(self, start: Any, goal: Any, /) -> Route:
        """The exact shortest route from ``start`` to ``goal``, as :meth:`nfz.VisibilityGraph.shortest_path`
        (planner ``"visibility"``), with ``info`` giving the search's work.

        Time complexity: see the class.
        """
        t0 = time.perf_counter()
        waypoints = self.waypoints(start, goal)
        info = {"nodes": len(self.nodes), **self.work, "scalar_checks": self._rings.scalar_checks}
        return Route(waypoints, planner="visibility", timings={"plan": time.perf_counter() - t0}, info=info)

    @property
    def _pairs(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:  # type: ignore[override]
        """The node pairs ``i < j`` found visible so far (the queries' cache)."""
        n = max(len(self.nodes), 1)
        keys = np.array(sorted(k for k, ok in self._tables.cache.items() if ok), np.int64)
        return (keys // n).astype(np.intp), (keys % n).astype(np.intp)

    @property
    def _weights(self) -> NDArray[np.float64]:  # type: ignore[override]
        i, j = self._pairs
        return np.hypot(*(self.nodes[j] - self.nodes[i]).T)

    @property
    def edges(self) -> NDArray[np.intp]:
        """(e, 2) int ndarray: the visibility edges ``i < j`` found by the queries so far (a subset of
        :attr:`nfz.VisibilityGraph.edges`)."""
        return np.column_stack(self._pairs)

    def __repr__(self) -> str:
        return f"OnDemandGraph({len(self.zones)} zones, {len(self.nodes)} nodes)"
