"""The report's furthest-vertex roadmap (§4.2-4.4), reproduced faithfully, and a robust variant.

Both planners work on zones already inflated by the safety margin (see :func:`nfz.inflate`); use
:func:`nfz.plan`, which inflates, calls them and verifies the route exactly.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from shapely.geometry import LineString, Polygon

from ._checks import as_point
from .errors import NoPathError, RecursionDepthError
from .hull import graham_scan
from .predicates import orient2d_many, segment_crosses_convex_interior
from .validation import leaves_boundary
from .visibility import shortest_waypoints
from .zones import Zone
from .zoneset import ZoneSet

__all__ = ["RoadmapStep", "RoadmapTrace", "furthest_vertex", "furthest_vertex_robust"]

Point = NDArray[np.float64]


@dataclass(frozen=True)
class RoadmapStep:
    """One recursion step of the furthest-vertex roadmap.

    Attributes
    ----------
    zone : int
        Index of the zone being avoided.
    depth : int
        Recursion depth (0 for the first split of a segment).
    segment : (2, 2) float64 ndarray
        The segment found to cross the zone.
    left, right : (2,) float64 ndarray
        The hull vertex furthest from the segment on its left and on its right.
    chosen : (2,) float64 ndarray
        The closer of the two furthest vertices: the new waypoint.
    """

    zone: int
    depth: int
    segment: NDArray[np.float64]
    left: NDArray[np.float64]
    right: NDArray[np.float64]
    chosen: NDArray[np.float64]


@dataclass
class RoadmapTrace:
    """Everything the furthest-vertex roadmap did, in order; the figure scripts draw from it."""

    steps: list[RoadmapStep] = field(default_factory=list)
    #: The route after each zone was handled (one zone after another, §4.4).
    routes: list[NDArray[np.float64]] = field(default_factory=list)


def _split_vertex(a: Point, b: Point, hull: NDArray[np.float64]) -> tuple[Point, Point, Point]:
    """The report's choice: the furthest hull vertex on each side of ``a b``, and the closer of the two.

    Sides are decided exactly; distances to the line are compared in floating point, ties going to the
    first vertex in counter-clockwise hull order (the choice is a heuristic, not a topological decision).
    """
    side = orient2d_many(a, b, hull)
    k = _unit_scale(a, b, hull)  # distances are only compared: scale them so that they cannot overflow
    sa, sb, sh = a * k, b * k, hull * k
    d = sb - sa
    dist = np.abs(d[0] * (sh[:, 1] - sa[1]) - d[1] * (sh[:, 0] - sa[0]))
    left_i = int(np.argmax(np.where(side > 0, dist, -1.0)))
    right_i = int(np.argmax(np.where(side < 0, dist, -1.0)))
    left, right = hull[left_i], hull[right_i]
    chosen = left if dist[left_i] <= dist[right_i] else right
    return left, right, chosen


def _unit_scale(*arrays: NDArray[np.float64]) -> float:
    """A power of two ``k`` that brings ``k * max|coordinate|`` near 1 (into ``[1/2, 1)`` unless extreme).

    Multiplying by ``k`` is exact except where it underflows tiny coordinates, so it only serves float
    *comparisons* (of distances and lengths, heuristic choices), which it keeps finite.
    """
    top = max(float(np.max(np.abs(x))) for x in arrays)
    return 1.0 if top == 0.0 else math.ldexp(1.0, min(1000, max(-1000, -math.frexp(top)[1])))


def furthest_vertex(
    start: Point,
    goal: Point,
    zones: Sequence[Zone],
    /,
    *,
    max_depth: int = 64,
    trace: RoadmapTrace | None = None,
) -> NDArray[np.float64]:
    """The report's furthest-vertex roadmap, exactly as published.

    For each zone in turn ("one zone after another", §4.4), every segment of the current route that
    crosses the zone is split at the hull vertex chosen by the report's rule (§4.2.1): among the zone's
    convex-hull vertices, the furthest from the segment on each side, and of those two the closer; the
    rule is applied recursively to both halves until no half crosses the zone.

    Crossing is detected exactly against the zone's true (inflated) shape, as the report's "intersection
    between the trajectory and a flying zone"; candidate waypoints are the hull vertices (§4.1).  Nothing
    here repairs the method's known failure modes (a later zone's detour re-entering an earlier zone, an
    endpoint in a hull pocket): :func:`nfz.plan` verifies the route and reports them.

    Parameters
    ----------
    start, goal : (2,) float64 ndarray
    zones : sequence of Zone
        Zones already inflated by the margin, handled in this order.
    max_depth : int, default 64
        Recursion depth guard.
    trace : RoadmapTrace, optional
        Filled with every step when given.

    Returns
    -------
    (m, 2) float64 ndarray
        The waypoints, start first and goal last.

    Raises
    ------
    RecursionDepthError
        When a segment still crosses its zone after ``max_depth`` nested splits, or the splits in all
        exceed ``4 max_depth (1 + total hull vertices)``: the recursion always terminates.

    Time complexity: O(k s h) for k zones, s route segments and h hull vertices per zone.
    """
    start, goal = as_point(start, "start"), as_point(goal, "goal")

    def split(a: Point, b: Point, zi: int, depth: int) -> list[Point]:
        zone = zones[zi]
        if not index.enters(a, b, zi):
            return [a, b]
        if depth >= max_depth or len(steps) >= budget:
            limit = f"max_depth={max_depth}" if depth >= max_depth else f"the budget of {budget} splits"
            raise RecursionDepthError(
                f"furthest-vertex recursion around zone {zone.label} exceeded {limit}",
                zones=(zone.label,),
            )
        left, right, w = _split_vertex(a, b, zone.hull)
        steps.append(zi)
        if trace is not None:
            trace.steps.append(RoadmapStep(zi, depth, np.array([a, b]), left, right, w))
        return split(a, w, zi, depth + 1)[:-1] + split(w, b, zi, depth + 1)

    index = ZoneSet(zones)
    # The depth guard bounds each branch; this bounds the whole (binary) recursion tree as well.
    budget = 4 * max_depth * (1 + sum(len(z.hull) for z in zones))
    steps: list[int] = []
    route: list[Point] = [start, goal]
    for zi in range(len(zones)):
        new: list[Point] = [route[0]]
        for a, b in itertools.pairwise(route):
            new.extend(split(a, b, zi, 0)[1:])
        route = new
        if trace is not None:
            trace.routes.append(np.array(route))
    return np.array(route, dtype=np.float64)


# --------------------------------------------------------------------------------------------------
# Robust variant


def _hulls_overlap(h1: NDArray[np.float64], h2: NDArray[np.float64]) -> bool:
    """Exactly: the open interiors of two convex polygons (CCW, >= 3 vertices) intersect.

    By the separating-axis theorem they are disjoint exactly when some edge of either polygon has the
    other polygon in its closed outer half-plane.
    """
    for a, b in ((h1, h2), (h2, h1)):
        nxt = np.roll(a, -1, axis=0)
        side = orient2d_many(a[:, None, :], nxt[:, None, :], b[None, :, :])
        if np.any(np.all(side <= 0, axis=1)):
            return False
    return True


@dataclass
class _Cluster:
    members: list[int]
    hull: NDArray[np.float64]
    pocket: bool = False  # an endpoint lies inside the hull: detour around the true shapes instead


def _clusters(zones: Sequence[Zone]) -> list[_Cluster]:
    """Merge zones whose hulls' interiors overlap, until the cluster hulls are interior-disjoint.

    Each round finds the overlapping pairs among bounding-box candidates (an STR-tree bulk query),
    merges connected groups (scipy's connected components), and recomputes the merged hulls; a merged
    hull can reach new zones, so rounds repeat until none merges.
    """
    clusters = [_Cluster([i], z.hull) for i, z in enumerate(zones)]
    while len(clusters) > 1:
        # GEOS only filters by envelope (exact float min/max comparisons); the decision is _hulls_overlap's
        tree = shapely.STRtree([Polygon(c.hull) for c in clusters])
        left, right = tree.query([Polygon(c.hull) for c in clusters])
        pairs = [
            (i, j)
            for i, j in zip(left.tolist(), right.tolist(), strict=True)
            if i < j and _hulls_overlap(clusters[i].hull, clusters[j].hull)
        ]
        if not pairs:
            break
        n = len(clusters)
        rows, cols = np.array(pairs).T
        adjacency = coo_matrix((np.ones(len(pairs)), (rows, cols)), shape=(n, n))
        _, labels = connected_components(adjacency, directed=False)
        new = []
        for label in np.unique(labels):
            group = np.nonzero(labels == label)[0].tolist()
            if len(group) == 1:
                new.append(clusters[group[0]])
                continue
            members = sorted(m for g in group for m in clusters[g].members)
            hull = graham_scan(np.concatenate([clusters[g].hull for g in group]))
            new.append(_Cluster(members, hull))
        clusters = new
    return clusters


def _side_chain(a: Point, b: Point, hull: NDArray[np.float64], sign: int) -> list[Point]:
    """The taut path from ``a`` to ``b`` around the hull vertices strictly on one side of ``a b``.

    It is the boundary of ``conv({a, b} U V_side)`` from ``a`` to ``b``: the shortest path around the
    convex hull on that side.
    """
    side = orient2d_many(a, b, hull)
    pts = np.concatenate([a[None], b[None], hull[side == sign]])
    ring = graham_scan(pts)
    ia = int(np.nonzero(np.all(ring == a, axis=1))[0][0])
    ib = int(np.nonzero(np.all(ring == b, axis=1))[0][0])
    n = len(ring)
    if sign < 0:  # CCW from a reaches the right-hand vertices first
        idx = [(ia + k) % n for k in range((ib - ia) % n + 1)]
    else:  # CCW from b passes the left-hand vertices back to a
        idx = [(ib + k) % n for k in range((ia - ib) % n + 1)][::-1]
    return [ring[k] for k in idx]


def _path_length(points: Sequence[Point]) -> float:
    arr = np.asarray(points)
    return float(np.sum(np.hypot(*np.diff(arr, axis=0).T)))


def furthest_vertex_robust(
    start: Point,
    goal: Point,
    zones: Sequence[Zone],
    /,
    *,
    boundary: Zone | None = None,
    max_depth: int = 64,
    info: dict[str, object] | None = None,
) -> NDArray[np.float64]:
    """An always-valid furthest-vertex roadmap ("furthest-vertex-robust").

    Improvements over the report's method, each a fix for one of its failure modes:

    1. zones whose (inflated) hulls overlap are merged into one cluster and avoided as one hull, so a
       detour around one zone cannot run into its neighbour's hull;
    2. a segment is detoured around the first cluster it crosses on *both* sides, keeping the shorter:
       the taut path around a convex hull, which for a single convex zone is the exact shortest path
       (the report's single-vertex split only approximates it);
    3. sub-segments are re-checked against *all* clusters until none is crossed, rather than one zone
       after another;
    4. a cluster whose hull holds the start or goal (an endpoint in a hull pocket) is avoided along its
       true shapes (a local exact visibility graph) instead of its hull;
    5. when the local detours do not converge within ``max_depth`` or the route leaves the boundary, the
       planner falls back to the exact visibility graph over all zones (``info["fallback"]`` says why).

    Parameters
    ----------
    start, goal : (2,) float64 ndarray
    zones : sequence of Zone
        Zones already inflated by the margin.
    boundary : Zone, optional
        Region the route must stay inside.
    max_depth : int, default 64
    info : dict, optional
        Receives ``"clusters"``, ``"pockets"``, ``"detours"`` and ``"fallback"`` (or None).

    Returns
    -------
    (m, 2) float64 ndarray

    Raises
    ------
    NoPathError
        If the goal is not reachable at all.

    Time complexity: O(d (log k + h log h)) for d detours, k zones and h hull vertices in a cluster,
    plus the visibility-graph fallback when it is taken.
    """
    start, goal = as_point(start, "start"), as_point(goal, "goal")
    info = {} if info is None else info
    clusters = _clusters(zones)
    for c in clusters:
        c.pocket = any(segment_crosses_convex_interior(p, p, c.hull) for p in (start, goal))
    info.update(clusters=len(clusters), pockets=sum(c.pocket for c in clusters), detours=0, fallback=None)
    index = ZoneSet(zones)
    budget = 4 * max_depth * (1 + len(clusters))
    # envelope candidates only (exact comparisons); every crossing and the entry order are exact predicates
    hull_tree = shapely.STRtree([Polygon(c.hull) for c in clusters])

    def crossed_clusters(a: Point, b: Point) -> list[int]:
        line = LineString([a, b])
        out = []
        for ci in np.sort(hull_tree.query(line)):
            c = clusters[int(ci)]
            if c.pocket:
                hit = bool(np.isin(c.members, index.crossed(a, b)[1]).any())
            else:
                hit = segment_crosses_convex_interior(a, b, c.hull)
            if hit:
                out.append(int(ci))
        return out

    def detour(a: Point, b: Point, c: _Cluster) -> list[Point]:
        if c.pocket:
            return list(shortest_waypoints(a, b, [zones[i] for i in c.members]))
        chains = [_side_chain(a, b, c.hull, s) for s in (1, -1)]
        k = _unit_scale(a, b, c.hull)  # lengths of the scaled chains cannot overflow; same comparison
        return min(chains, key=lambda chain: _path_length(np.asarray(chain) * k))

    def solve(a: Point, b: Point, depth: int) -> list[Point]:
        hits = crossed_clusters(a, b)
        if not hits:
            return [a, b]
        if depth >= max_depth or int(info["detours"]) >= budget:  # type: ignore[call-overload]
            raise RecursionDepthError(f"robust roadmap exceeded max_depth={max_depth} or {budget} detours")
        first = hits[0] if len(hits) == 1 else min(hits, key=lambda ci: _entry(a, b, clusters[ci].hull))
        path = detour(a, b, clusters[first])
        info["detours"] = int(info["detours"]) + 1  # type: ignore[call-overload]
        out: list[Point] = [a]
        for u, v in itertools.pairwise(path):
            out.extend(solve(u, v, depth + 1)[1:])
        return out

    try:
        route = np.array(solve(start, goal, 0), dtype=np.float64)
    except (RecursionDepthError, NoPathError) as err:
        info["fallback"] = f"local detours failed: {err}"
        return shortest_waypoints(start, goal, zones, boundary=boundary)
    if boundary is not None and any(leaves_boundary(p, q, boundary) for p, q in itertools.pairwise(route)):
        info["fallback"] = "route left the boundary"
        return shortest_waypoints(start, goal, zones, boundary=boundary)
    return route


def _entry(a: Point, b: Point, hull: NDArray[np.float64]) -> Fraction:
    """Exact parameter ``t`` in ``[0, 1]`` at which the segment ``a + t (b - a)`` enters the convex ``hull``.

    The segment must meet the open interior of ``hull`` (counter-clockwise, >= 3 vertices), as decided by
    :func:`~nfz.predicates.segment_crosses_convex_interior`.  With ``f_i(p)`` the orientation determinant of
    hull edge ``i`` and ``p`` (positive inside), ``f_i`` is affine along the segment and the interior is
    where every ``f_i > 0``; its closure on the segment starts at the largest root ``-f_i(a) / (f_i(b) -
    f_i(a))`` over the edges with ``f_i(a) <= 0`` (then ``f_i(b) > 0``, or the segment would miss the
    interior), or at ``0`` when ``a`` is inside.  Those edges are found by exact orientations and the roots
    computed in exact rational arithmetic, so the result agrees with the crossing decision; no rounded
    intersection point (which can be empty, or raise, where the exact test says the segment crosses) is
    involved.  Two interior-disjoint hulls crossed by one segment have different entries.

    Time complexity: O(h).
    """
    nxt = np.roll(hull, -1, axis=0)
    outside = np.flatnonzero(orient2d_many(hull, nxt, a) <= 0)
    if len(outside) == 0:
        return Fraction(0)
    ax, ay, bx, by = (Fraction(v) for v in (*a.tolist(), *b.tolist()))
    best = Fraction(0)
    for (ux, uy), (vx, vy) in zip(hull[outside].tolist(), nxt[outside].tolist(), strict=True):
        ex, ey = Fraction(vx) - Fraction(ux), Fraction(vy) - Fraction(uy)
        fa = ex * (ay - Fraction(uy)) - ey * (ax - Fraction(ux))
        fb = ex * (by - Fraction(uy)) - ey * (bx - Fraction(ux))
        if fb <= 0:
            raise AssertionError("_entry: the segment does not cross the hull's interior")
        best = max(best, -fa / (fb - fa))
    return best
