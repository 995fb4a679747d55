"""Visibility-graph shortest paths among zones: the optimal baseline the heuristics are measured against.

:class:`VisibilityGraph` prepares a map once (nodes and their exact mutual visibility) and then answers
many shortest-route queries; :func:`shortest_waypoints` is the one-off form kept for the roadmap's
fallback.  The ring and node tables behind it live in the private :mod:`nfz._rings` and
:mod:`nfz._tangency`.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from functools import cached_property
from typing import Any

import networkx as nx
import numpy as np
import scipy.sparse
import scipy.sparse.csgraph
from numpy.typing import ArrayLike, NDArray

from ._checks import as_point, check_endpoints, check_margin
from ._rings import Rings
from ._shadow import Pruned, Shadows
from ._tangency import Nodes
from .errors import NoPathError
from .route import Route
from .validation import _sliver_exit
from .zones import Zone, as_zones, inflate

__all__ = ["VisibilityGraph", "shortest_path_brute", "shortest_waypoints"]

#: Maps with fewer nodes test every node pair (the dense path); larger ones only the pruned candidates.
#: Measured crossover (evaluation/prepare_scaling.py, CPU seconds): dense is 1.75x faster at 1,166 nodes,
#: pruned 2.3x faster at 4,365 nodes; log-log interpolation puts them level near 2,000.
_PRUNE_MIN_NODES = 2000
#: A query's Dijkstra run first settles only the nodes within this many times the straight distance.
_FIRST_LIMIT = 1.5
#: Candidate segments per call of the exact visibility test (bounds its temporary tables).
_BLOCK = 1 << 16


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
    zones : iterable of Zone, shapely polygons or (n, 2) vertex arrays, or a GeoDataFrame (see as_zones)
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
    decided exactly and all at once by the zones' wedges at the contact points (as the scalar
    :func:`nfz.predicates.segment_sides` does one segment at a time; the boundary's by it).  A segment is
    compared with the vertices of only those chunks of 8 edges of a near ring whose own bounding
    circles it meets.  Zones are open sets: routes may
    run along edges and through a vertex shared by two zones.  No tolerance decides anything, so the
    result does not depend on the coordinate scale.

    On maps of at least ``_PRUNE_MIN_NODES`` nodes, node pairs are not all examined: each node's
    *shadow radii* (:mod:`nfz._shadow`: per angular bin, the distance beyond which inner disks and
    star-shaped zones certainly block every segment) bound which pairs can see each other, and only
    those pairs are enumerated (per direction wedge, by k-d trees, each from its end of smaller reach) and
    tested as above; the edges are the same as when every pair is tested.  Segments then meet only the
    rings a uniform grid finds near them (in the cells of their boxes, or for long segments the cells
    they pass through).

    A query first looks only within the ellipse of routes up to ``_FIRST_LIMIT`` (1.5) times the
    straight distance (the endpoints' candidate nodes inside it, Dijkstra up to that length) and falls
    back to the whole graph only when no route that short exists; the answer is the same optimum.

    All-pairs distances are not precomputed by default: at 1,166 nodes they cost about 0.3 s (more than
    the rest of the preparation), while one Dijkstra run per query costs a fraction of a millisecond.

    Time complexity: preparation O(n^2 + m r + c) vectorised for n nodes, m bitangent pairs, r rings and
    c (pair, vertex) candidates near them; with pruning O(p log p + m' + c') for the p (node, occluder)
    pairs within the nodes' shadow search radii and the m' unpruned candidate pairs (measured
    n^1.14 overall on random maps of constant density, 13,966 to 70,009 nodes, see
    ``evaluation/prepare_scaling.py``); a query
    O(n + s r + c_q + (n + e) log n) for the s nodes tangent from the endpoints, their c_q candidates
    and the graph's e edges.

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
        self._prepare_nodes(zones, margin, boundary, quad_segs)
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

    def _prepare_nodes(self, zones: Any, margin: float, boundary: Any, quad_segs: int) -> None:
        """The zones (validated), their inflation by the margin, the boundary, the rings and the nodes:
        the preparation every visibility planner shares (:class:`nfz.OnDemandGraph` stops here)."""
        margin = check_margin(margin)
        self.zones = as_zones(zones)
        self.margin = margin
        self.inflated = tuple(inflate(z, margin, quad_segs=quad_segs) for z in self.zones)
        self.boundary = None if boundary is None else as_zones([boundary], argument="boundary")[0]
        self._rings = Rings(self.inflated, self.boundary)
        self._nodes = Nodes(self._rings)
        self.nodes = self._nodes.nodes

    def _visible_pairs(self) -> tuple[tuple[NDArray[np.intp], NDArray[np.intp]], NDArray[np.float64]]:
        """The visibility edges: among the pruned candidates (:class:`nfz._shadow.Pruned`) on maps of
        at least ``_PRUNE_MIN_NODES`` nodes, else among all pairs (:meth:`_visible_pairs_dense`)."""
        self._pruned = None
        n = len(self.nodes)
        shadows = Shadows(self._rings) if n >= _PRUNE_MIN_NODES else None
        if shadows is None or not shadows.usable:
            return self._visible_pairs_dense()
        self._pruned = Pruned(self._nodes, self._rings, shadows)
        i, j = self._pruned.pairs
        src = self.nodes
        tangent = self._nodes.tangent_at(src[i], j) & self._nodes.tangent_at(src[j], i)
        i, j = i[tangent], j[tangent]
        owner = self._nodes.owner
        # In blocks, so that the visibility test's (segment, vertex) tables stay small.
        seen = np.zeros(len(i), bool)
        for s in range(0, len(i), _BLOCK):
            b = slice(s, s + _BLOCK)
            seen[b] = self._rings.visible(src[i[b]], src[j[b]], owner[i[b]], owner[j[b]])
        i, j = i[seen], j[seen]
        w = np.hypot(*(self.nodes[j] - self.nodes[i]).T)
        return (i, j), w

    def _visible_pairs_dense(self) -> tuple[tuple[NDArray[np.intp], NDArray[np.intp]], NDArray[np.float64]]:
        """The visibility edges among all node pairs (O(n^2) tangency matrix): the reference path."""
        n = len(self.nodes)
        if n >= 2:
            t = self._nodes.tangent_rows(self.nodes)
            t &= t.T
            i, j = np.nonzero(np.triu(t, 1))
            owner = self._nodes.owner
            seen = self._rings.visible(self.nodes[i], self.nodes[j], owner[i], owner[j])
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
    # Queries

    def _waypoints(
        self, start: NDArray[np.float64], goal: NDArray[np.float64], simple: NDArray[np.bool_] | None = None
    ) -> NDArray[np.float64]:
        """The shortest route's waypoints between two points already known to lie in free space
        (``simple``: the two points' :meth:`nfz._rings.Rings.free_points`, when known).

        One vectorised visibility test decides the direct segment and the tangent segments from both
        endpoints to the nodes; Dijkstra (scipy.sparse.csgraph) then runs from ``start`` over the
        prepared graph plus its visible nodes, and the goal is joined through the nodes it sees.

        This runs first within the ellipse of routes up to ``_FIRST_LIMIT`` times the straight
        distance: only the endpoints' candidate nodes inside it (with a relative slack far above
        rounding), and Dijkstra only up to that length.  Every node of a route no longer than the limit
        lies in the ellipse and within that distance of ``start``, so a best route found within the
        limit is the optimum (the same one, but for exact ties); otherwise the remaining candidates are
        tested and the search runs on the whole graph.
        """
        if np.array_equal(start, goal):
            return np.array([start, goal])
        if simple is None:
            simple = self._rings.free_points(np.stack((start, goal)))
        own = np.where(simple, -2, -1)
        cand = self._nodes.tangent_rows(np.stack((start, goal)))
        vx, vy = self._nodes.tangent_data[:2]
        cand[0, (vx == start[0]) & (vy == start[1])] = False
        cand[1, (vx == goal[0]) & (vy == goal[1])] = False
        ends = (start, goal)
        # Per endpoint: its candidate nodes, their distances to it, their ellipse sums, which were tested
        # and which it sees.
        idx = [np.flatnonzero(cand[t]) for t in (0, 1)]
        near = [np.hypot(*(self.nodes[idx[t]] - ends[t]).T) for t in (0, 1)]
        ellipse = [near[t] + np.hypot(*(self.nodes[idx[t]] - ends[1 - t]).T) for t in (0, 1)]
        tested = [np.zeros(len(i), bool) for i in idx]
        seen = [np.zeros(len(i), bool) for i in idx]
        straight = float(np.hypot(*(goal - start)))
        for first, limit in ((True, _FIRST_LIMIT * straight), (False, np.inf)):
            reach = limit * (1 + 1e-9)
            new = [np.flatnonzero(~tested[t] & (ellipse[t] <= reach)) for t in (0, 1)]
            for t in (0, 1):
                tested[t][new[t]] = True
            if self._pruned is not None:  # drop the nodes certainly shadowed from an endpoint
                keep = self._pruned.from_points(np.stack(ends), [idx[t][new[t]] for t in (0, 1)], reach=reach)
                new = [new[t][keep[t]] for t in (0, 1)]
            c = [idx[t][new[t]] for t in (0, 1)]
            d = int(first)  # the direct segment, tested once
            p = np.concatenate(
                (np.broadcast_to(start, (d + len(c[0]), 2)), np.broadcast_to(goal, (len(c[1]), 2)))
            )
            q = np.concatenate((np.broadcast_to(goal, (d, 2)), self.nodes[c[0]], self.nodes[c[1]]))
            p_own = np.repeat(own, (d + len(c[0]), len(c[1])))
            q_own = np.concatenate((own[1:].repeat(d), self._nodes.owner[c[0]], self._nodes.owner[c[1]]))
            vis = self._rings.visible(p, q, p_own, q_own)
            if first and vis[0]:
                return np.array([start, goal])
            vis = vis[d:]
            seen[0][new[0][vis[: len(c[0])]]] = True
            seen[1][new[1][vis[len(c[0]) :]]] = True
            chain = self._search(idx[0][seen[0]], idx[1][seen[1]], near[0][seen[0]], near[1][seen[1]], limit)
            if chain is not None:
                return np.concatenate((start[None], self.nodes[chain], goal[None]))
        raise self._no_path(start, goal)

    def _search(
        self,
        s_idx: NDArray[np.intp],
        g_idx: NDArray[np.intp],
        s_dist: NDArray[np.float64],
        g_dist: NDArray[np.float64],
        limit: float,
    ) -> list[int] | None:
        """The nodes of the shortest route through the graph from a start seeing nodes ``s_idx`` (at
        distances ``s_dist``) to a goal seeing ``g_idx`` (at ``g_dist``), if one is no longer than
        ``limit`` (Dijkstra only up to it, or the all-pairs table); else None."""
        if not (s_idx.size and g_idx.size):
            return None
        n = len(self.nodes)
        if self.all_pairs:
            total = s_dist[:, None] + self._dist[np.ix_(s_idx, g_idx)] + g_dist
            a, b = np.unravel_index(int(np.argmin(total)), total.shape)
            if not (np.isfinite(total[a, b]) and total[a, b] <= limit):
                return None
            first, chain = int(s_idx[a]), [int(g_idx[b])]
            while chain[-1] != first:
                chain.append(int(self._pred[first, chain[-1]]))
            return chain[::-1]
        data, indices, indptr = self._csr
        indptr = indptr.copy()
        indptr[-1] += len(s_idx)
        csr = scipy.sparse.csr_matrix(
            (np.concatenate((data, s_dist)), np.concatenate((indices, s_idx.astype(np.int32))), indptr),
            shape=(n + 1, n + 1),
        )
        dist, pred = scipy.sparse.csgraph.dijkstra(
            csr, directed=True, indices=n, return_predecessors=True, limit=limit
        )
        total = dist[g_idx] + g_dist
        best = int(np.argmin(total))
        if not (np.isfinite(total[best]) and total[best] <= limit):
            return None
        chain = [int(g_idx[best])]
        while pred[chain[-1]] != n:
            chain.append(int(pred[chain[-1]]))
        return chain[::-1]

    @staticmethod
    def _no_path(start: NDArray[np.float64], goal: NDArray[np.float64]) -> NoPathError:
        return NoPathError(
            f"goal {tuple(goal.tolist())} is not reachable from start {tuple(start.tolist())}: "
            "zones or the boundary separate them"
        )

    def waypoints(self, start: ArrayLike, goal: ArrayLike, /) -> NDArray[np.float64]:
        """The waypoints of the exact shortest route from ``start`` to ``goal`` on this map.

        Parameters
        ----------
        start, goal : (2,) array_like
            Endpoints; they may lie on a zone's boundary, not inside it or within its margin.

        Returns
        -------
        (m, 2) float64 ndarray
            From ``start`` to ``goal`` (both as given), bending only at :attr:`nodes`.

        Raises
        ------
        ValueError
            For non-finite or misshapen endpoints.
        EndpointInZoneError
            If an endpoint lies inside a zone, within its margin or outside the boundary.
        NoPathError
            If zones or the boundary separate ``goal`` from ``start``.

        Time complexity: O(n + s r + c_q + (n + e) log n), see the class.

        Examples
        --------
        >>> vg = VisibilityGraph([[(0, 0), (2, 0), (2, 2), (0, 2)]])
        >>> vg.waypoints((1, -1), (1, 3)).tolist()
        [[1.0, -1.0], [0.0, 0.0], [0.0, 2.0], [1.0, 3.0]]
        """
        points = {"start": as_point(start, "start"), "goal": as_point(goal, "goal")}
        simple = self._rings.free_points(np.stack(list(points.values())))
        ends = dict(points)
        for (which, p), free in zip(points.items(), simple, strict=True):
            if free:  # strictly outside every grown zone and inside the boundary: nothing to report
                continue
            near = self._rings.index.in_bounds(p[None])[1]
            zs = tuple(self.zones[int(k)] for k in near)
            big = tuple(self.inflated[int(k)] for k in near)
            sliver = check_endpoints({which: p}, zs, big, self.margin, self.boundary)[which]
            if sliver:  # keeps the true margin, inside its polygonal approximation: exit straight out
                around = [zs[i] for i in sliver]
                ends[which] = _sliver_exit(
                    which, p, around, self.zones, self.inflated, self.margin, self.boundary
                )
        if any(ends[w] is not points[w] for w in ends):
            simple = self._rings.free_points(np.stack(list(ends.values())))
        waypoints = self._waypoints(ends["start"], ends["goal"], simple)
        head = [points["start"]] if ends["start"] is not points["start"] else []
        tail = [points["goal"]] if ends["goal"] is not points["goal"] else []
        return np.concatenate([np.reshape(head, (-1, 2)), waypoints, np.reshape(tail, (-1, 2))])

    def shortest_path(self, start: ArrayLike, goal: ArrayLike, /) -> Route:
        """The exact shortest route from ``start`` to ``goal`` on this map, as a :class:`Route`.

        Parameters, errors and time complexity are those of :meth:`waypoints`.

        Returns
        -------
        Route
            The :meth:`waypoints`, planner ``"visibility"``, ``timings["plan"]`` in seconds, and ``info``
            with the graph size.
        """
        t0 = time.perf_counter()
        waypoints = self.waypoints(start, goal)
        info = {
            "nodes": len(self.nodes),
            "edges": len(self._weights),
            "scalar_checks": self._rings.scalar_checks,
        }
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


def shortest_waypoints(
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


def shortest_path_brute(
    start: NDArray[np.float64], goal: NDArray[np.float64], zones: Sequence[Zone], /, **options: Any
) -> NDArray[np.float64]:
    """Deprecated alias of :func:`shortest_waypoints` (it never was brute force); removed in the next
    release."""
    warnings.warn(
        "nfz.visibility.shortest_path_brute is deprecated; use nfz.visibility.shortest_waypoints",
        DeprecationWarning,
        stacklevel=2,
    )
    return shortest_waypoints(start, goal, zones, **options)
