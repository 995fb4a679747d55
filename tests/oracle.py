"""An exact oracle for routes around polygonal zones, sharing no code with :mod:`nfz`.

Every quantity is a :class:`fractions.Fraction` built from the float input (exactly), so each answer is
the true answer for the float coordinates given, whatever the rounding of nfz's fast paths.  A zone is
given as a list of shells (one per polygon part, holes ignored since nfz fills them), each a sequence of
``(x, y)`` floats with or without the closing vertex.  Only the standard library is used, plus
``shapely`` in :func:`shells_of` to read a geometry's coordinates (no constructions).

Conventions: zones are open regions.  A route may run along an edge or through a vertex, but must not
enter a zone's open interior; a route keeps ``margin`` when the exact squared distance of every segment
to every zone (its closed region) is at least ``margin**2``.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterable, Sequence
from fractions import Fraction
from typing import Any

__all__ = [
    "FPoint",
    "convex_hull",
    "orientation",
    "point_in_shell",
    "point_segment_dist2",
    "route_enters",
    "route_min_dist2",
    "segment_enters_interior",
    "segment_segment_dist2",
    "segment_zone_dist2",
    "segments_intersect",
    "shells_of",
    "shortest_path_length",
]

FPoint = tuple[Fraction, Fraction]
Shell = list[FPoint]


def _fp(p: Sequence[float]) -> FPoint:
    return Fraction(p[0]), Fraction(p[1])


def _shell(ring: Iterable[Sequence[float]]) -> Shell:
    pts = [_fp(p) for p in ring]
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts.pop()
    return pts


def shells_of(zone: Any) -> list[list[tuple[float, float]]]:
    """The 2-D shells of a shapely Polygon/MultiPolygon or an ``(n, 2+)`` vertex list (extra coordinates,
    such as an altitude, are dropped)."""
    if hasattr(zone, "geom_type"):
        parts = getattr(zone, "geoms", [zone])
        return [[(float(x), float(y)) for x, y, *_ in p.exterior.coords] for p in parts]
    return [[(float(p[0]), float(p[1])) for p in zone]]


def orientation(a: FPoint, b: FPoint, c: FPoint) -> int:
    """Sign of the turn a -> b -> c: +1 left (counter-clockwise), -1 right, 0 collinear, exactly."""
    d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (d > 0) - (d < 0)


def _on_segment(p: FPoint, a: FPoint, b: FPoint) -> bool:
    return (
        orientation(a, b, p) == 0
        and min(a[0], b[0]) <= p[0] <= max(a[0], b[0])
        and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])
    )


def segments_intersect(p: FPoint, q: FPoint, a: FPoint, b: FPoint) -> bool:
    """Whether the closed segments pq and ab share a point."""
    d1, d2 = orientation(a, b, p), orientation(a, b, q)
    d3, d4 = orientation(p, q, a), orientation(p, q, b)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    return (
        (d1 == 0 and _on_segment(p, a, b))
        or (d2 == 0 and _on_segment(q, a, b))
        or (d3 == 0 and _on_segment(a, p, q))
        or (d4 == 0 and _on_segment(b, p, q))
    )


def point_in_shell(pt: FPoint, shell: Shell) -> int:
    """+1 strictly inside the simple polygon ``shell``, 0 on its boundary, -1 outside (crossing rule)."""
    n = len(shell)
    inside = False
    for i in range(n):
        a, b = shell[i], shell[(i + 1) % n]
        if _on_segment(pt, a, b):
            return 0
        if (a[1] > pt[1]) != (b[1] > pt[1]):
            # x of the edge at height pt.y, compared exactly
            x = a[0] + (pt[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if x > pt[0]:
                inside = not inside
    return 1 if inside else -1


def _bbox(pts: Sequence[FPoint]) -> tuple[Fraction, Fraction, Fraction, Fraction]:
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    return min(xs), min(ys), max(xs), max(ys)


def _breaks(p: FPoint, q: FPoint, a: FPoint, b: FPoint) -> list[Fraction]:
    """Parameters t in [0, 1] of p + t (q - p) where pq meets the closed edge ab (the ends of an overlap)."""
    rx, ry = q[0] - p[0], q[1] - p[1]
    sx, sy = b[0] - a[0], b[1] - a[1]
    den = rx * sy - ry * sx
    wx, wy = a[0] - p[0], a[1] - p[1]
    if den != 0:
        t = (wx * sy - wy * sx) / den
        u = (wx * ry - wy * rx) / den
        return [t] if 0 <= t <= 1 and 0 <= u <= 1 else []
    if wx * ry - wy * rx != 0:  # parallel, not collinear
        return []
    rr = rx * rx + ry * ry
    out = []
    for e in (a, b):
        t = ((e[0] - p[0]) * rx + (e[1] - p[1]) * ry) / rr
        if 0 <= t <= 1:
            out.append(t)
    return out


def segment_enters_interior(p: FPoint, q: FPoint, shell: Shell) -> bool:
    """Whether the closed segment pq has a point in the open interior of the simple polygon ``shell``.

    The boundary cuts pq at finitely many parameters (or along overlaps, whose ends are cuts too); each
    piece between consecutive cuts is wholly inside, or wholly outside or on the boundary, so testing the
    midpoint of each piece decides it.
    """
    if p == q:
        return point_in_shell(p, shell) == 1
    x0, y0, x1, y1 = _bbox(shell)
    if max(p[0], q[0]) <= x0 or min(p[0], q[0]) >= x1 or max(p[1], q[1]) <= y0 or min(p[1], q[1]) >= y1:
        return False
    ts = {Fraction(0), Fraction(1)}
    n = len(shell)
    for i in range(n):
        ts.update(_breaks(p, q, shell[i], shell[(i + 1) % n]))
    cuts = sorted(ts)
    for t0, t1 in itertools.pairwise(cuts):
        t = (t0 + t1) / 2
        m = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
        if point_in_shell(m, shell) == 1:
            return True
    return False


def point_segment_dist2(pt: FPoint, a: FPoint, b: FPoint) -> Fraction:
    """Exact squared distance from ``pt`` to the closed segment ab."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    dd = dx * dx + dy * dy
    t = Fraction(0) if dd == 0 else ((pt[0] - a[0]) * dx + (pt[1] - a[1]) * dy) / dd
    t = min(Fraction(1), max(Fraction(0), t))
    ex, ey = a[0] + t * dx - pt[0], a[1] + t * dy - pt[1]
    return ex * ex + ey * ey


def segment_segment_dist2(p: FPoint, q: FPoint, a: FPoint, b: FPoint) -> Fraction:
    """Exact squared distance of two closed segments: 0 if they meet, else attained at an endpoint."""
    if segments_intersect(p, q, a, b):
        return Fraction(0)
    return min(
        point_segment_dist2(p, a, b),
        point_segment_dist2(q, a, b),
        point_segment_dist2(a, p, q),
        point_segment_dist2(b, p, q),
    )


def segment_zone_dist2(p: FPoint, q: FPoint, shells: Sequence[Shell]) -> Fraction:
    """Exact squared distance of the segment pq to the closed region of a zone (0 if it meets it)."""
    best: Fraction | None = None
    for shell in shells:
        if point_in_shell(p, shell) >= 0:
            return Fraction(0)
        n = len(shell)
        for i in range(n):
            d = segment_segment_dist2(p, q, shell[i], shell[(i + 1) % n])
            if best is None or d < best:
                best = d
            if d == 0:
                return d
    assert best is not None
    return best


def _route(route: Iterable[Sequence[float]]) -> list[FPoint]:
    return [_fp(p) for p in route]


def _zones(zones: Iterable[Any]) -> list[list[Shell]]:
    return [[_shell(s) for s in shells_of(z)] for z in zones]


def route_enters(route: Iterable[Sequence[float]], zones: Iterable[Any]) -> list[tuple[int, int]]:
    """``(segment, zone)`` index pairs where the route's segment enters the zone's open interior.

    A one-point route is checked as that point.
    """
    pts, zs = _route(route), _zones(zones)
    segs = list(itertools.pairwise(pts)) or [(pts[0], pts[0])]
    return [
        (i, k)
        for i, (p, q) in enumerate(segs)
        for k, shells in enumerate(zs)
        if any(segment_enters_interior(p, q, s) for s in shells)
    ]


def route_min_dist2(route: Iterable[Sequence[float]], zones: Iterable[Any]) -> Fraction | None:
    """Exact squared distance of the route (all its segments) to the nearest zone; ``None`` without zones."""
    pts, zs = _route(route), _zones(zones)
    segs = list(itertools.pairwise(pts)) or [(pts[0], pts[0])]
    dists = [segment_zone_dist2(p, q, shells) for p, q in segs for shells in zs]
    return min(dists) if dists else None


def convex_hull(points: Iterable[Sequence[float]]) -> list[tuple[float, float]]:
    """Andrew's monotone chain on exact coordinates: the strict hull vertices, counter-clockwise, from the
    lowest-then-leftmost point; collinear and duplicate points dropped (two points when all collinear)."""
    pts = sorted(set(_fp(p) for p in points))
    if len(pts) <= 2:
        out = pts
    else:

        def chain(seq: list[FPoint]) -> list[FPoint]:
            h: list[FPoint] = []
            for p in seq:
                while len(h) >= 2 and orientation(h[-2], h[-1], p) <= 0:
                    h.pop()
                h.append(p)
            return h

        lower, upper = chain(pts), chain(pts[::-1])
        out = lower[:-1] + upper[:-1]
    if not out:
        return []
    k = min(range(len(out)), key=lambda i: (out[i][1], out[i][0]))
    out = out[k:] + out[:k]
    return [(float(x), float(y)) for x, y in out]


def shortest_path_length(start: Sequence[float], goal: Sequence[float], zones: Iterable[Any]) -> float:
    """Length of the shortest route from ``start`` to ``goal`` that enters no zone's open interior, by
    Dijkstra over every zone vertex (an edge is kept when the exact test says it enters no zone);
    ``math.inf`` when there is none.

    Time complexity: O(V^2 E) exact tests for V vertices and E zone edges (small scenes only).
    """
    zs = _zones(zones)
    nodes = [_fp(start), _fp(goal), *dict.fromkeys(p for shells in zs for s in shells for p in s)]
    flat = [s for shells in zs for s in shells]
    free = [not any(point_in_shell(v, s) == 1 for s in flat) for v in nodes]

    def visible(i: int, j: int) -> bool:
        return not any(segment_enters_interior(nodes[i], nodes[j], s) for s in flat)

    fl = [(float(x), float(y)) for x, y in nodes]
    dist = [math.inf] * len(nodes)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = [False] * len(nodes)
    while heap:
        d, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            return d
        for j in range(len(nodes)):
            if done[j] or not free[j]:
                continue
            nd = d + math.hypot(fl[j][0] - fl[i][0], fl[j][1] - fl[i][1])
            if nd < dist[j] and visible(i, j):
                dist[j] = nd
                heapq.heappush(heap, (nd, j))
    return math.inf


# Exact squared distance between a polyline and a polygon's boundary (used by the margin tests).


def _point_segment_d2_f(p, a, b) -> Fraction:
    (px, py), (ax, ay), (bx, by) = ((Fraction(x), Fraction(y)) for x, y in (p, a, b))
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    t = Fraction(0) if dd == 0 else min(max(((px - ax) * dx + (py - ay) * dy) / dd, Fraction(0)), Fraction(1))
    ex, ey = px - ax - t * dx, py - ay - t * dy
    return ex * ex + ey * ey


def _cross_f(o, a, b) -> Fraction:
    (ox, oy), (ax, ay), (bx, by) = ((Fraction(x), Fraction(y)) for x, y in (o, a, b))
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


def polyline_boundary_dist2(route, polygon) -> Fraction:
    """Exact squared distance between a polyline and a polygon's boundary (0 when they cross)."""
    best = None
    ring = list(polygon)
    for p, q in itertools.pairwise(route):
        for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
            c1, c2, c3, c4 = _cross_f(p, q, a), _cross_f(p, q, b), _cross_f(a, b, p), _cross_f(a, b, q)
            if c1 * c2 < 0 and c3 * c4 < 0:
                return Fraction(0)
            d = min(_point_segment_d2_f(p, a, b), _point_segment_d2_f(q, a, b))
            d = min(d, _point_segment_d2_f(a, p, q), _point_segment_d2_f(b, p, q))
            best = d if best is None else min(best, d)
    return best
