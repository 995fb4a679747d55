"""Seeded scene families for the planner experiments, in metres.

Each family stresses one part of the problem the report's furthest-vertex roadmap (§4) has to solve:

================  ==========================================================================================
family            what it is
================  ==========================================================================================
one-convex        one convex zone between the endpoints (the report's Fig 12 case)
one-nonconvex     one star-shaped zone (the roadmap detours around its hull, §4.2)
many-convex       K disjoint convex zones (§4.4)
many-nonconvex    K disjoint star-shaped zones
overlapping       K zones that may overlap, touch or contain one another
hull-pocket       C-shaped zones with one endpoint inside the opening: inside the hull, outside the zone
corridor          zones inside a winding flying corridor (``boundary``, §4.5)
================  ==========================================================================================

:func:`scene` builds one; :func:`random_map` is the plain map of the ``maps`` experiment (``K`` disjoint
:func:`random_zone` zones).  This module is the one home of the suite's random zones (``flocking``'s
scenario maps, :func:`flocking.scenarios.random_zones`, belong to that package, which cannot import the
suite).  Every scene is a plain dict of lists (JSON-ready), so tasks can be shipped to other processes
and recorded with their results. Real maps come from :mod:`evaluation.real_maps`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

__all__ = ["FAMILIES", "as_scene", "free_points", "random_map", "random_polygon", "random_zone", "scene"]

#: Scene families and their one-line descriptions.
FAMILIES = {
    "one-convex": "one convex zone between the endpoints",
    "one-nonconvex": "one star-shaped zone between the endpoints",
    "many-convex": "K disjoint convex zones",
    "many-nonconvex": "K disjoint star-shaped zones",
    "overlapping": "K zones that may overlap, touch or contain each other",
    "hull-pocket": "C-shaped zones, one endpoint inside the opening (in the hull, outside the zone)",
    "corridor": "zones inside a winding flying corridor (a boundary)",
}

SIDE = 100_000.0  # metres
MARGIN = 100.0  # metres, the safety margin of the synthetic scenes


def _star(rng: np.random.Generator, centre: Any, radius: float, n: int, convex: bool) -> Polygon | None:
    """``n`` sorted random angles about ``centre`` at ``radius`` (convex: the hull of those points), or at
    radii drawn from ``[0.35 radius, radius]`` (star-shaped); None when the polygon is degenerate."""
    t = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
    radii = np.full(n, radius) if convex else rng.uniform(0.35 * radius, radius, n)
    poly = Polygon(np.column_stack((centre[0] + radii * np.cos(t), centre[1] + radii * np.sin(t))))
    if convex:
        poly = poly.convex_hull
    if poly.is_valid and isinstance(poly, Polygon) and len(poly.exterior.coords) >= 4:
        return poly
    return None


def random_polygon(
    rng: np.random.Generator, centre: np.ndarray, radius: float, *, convex: bool, vertices: tuple[int, int]
) -> Polygon:
    """A convex polygon or a star-shaped one about ``centre``, with a vertex count drawn from ``vertices``.

    Draws the vertex count, then the angles and radii; a degenerate polygon is drawn again (same
    ``centre`` and ``radius``).
    """
    while True:
        n = int(rng.integers(vertices[0], vertices[1] + 1))
        poly = _star(rng, centre, radius, n, convex)
        if poly is not None:
            return poly


def random_zone(
    rng: np.random.Generator,
    *,
    convex: bool,
    radius: tuple[float, float] = (2e3, 7e3),
    vertices: tuple[int, int] = (6, 30),
    side: float = SIDE,
) -> Polygon:
    """A :func:`random_polygon` anywhere in the square ``[0, side]^2``, with its radius drawn too.

    Draws the vertex count, the radius, the centre (the polygon stays inside the square), then the
    angles and radii; a degenerate polygon is drawn again from the vertex count on.  This is the zone of
    :func:`random_map` (and of ``evaluation.planner_benchmark``, whose scenes it keeps unchanged).
    """
    while True:
        n = int(rng.integers(vertices[0], vertices[1] + 1))
        r = float(rng.uniform(*radius))
        c = rng.uniform(r, side - r, size=2)
        poly = _star(rng, c, r, n, convex)
        if poly is not None:
            return poly


def random_map(k: int, pairs: int, seed: int) -> dict[str, Any]:
    """``k`` pairwise disjoint :func:`random_zone` zones (alternately convex and star-shaped) in the
    100 km square and ``pairs`` start/goal pairs outside every zone, margin 0.

    The scene of the ``maps`` experiment and of ``python -m evaluation.planner_benchmark``:
    ``{"k", "zones", "pairs"}`` (no margin, no boundary).

    Raises
    ------
    ValueError
        For a negative or non-integer ``k`` or ``pairs``.
    """
    for name, value in (("k", k), ("pairs", pairs)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise ValueError(f"`{name}` must be a non-negative integer, but found {value!r}")
    rng = np.random.default_rng(seed)
    zones: list[Polygon] = []
    while len(zones) < k:
        z = random_zone(rng, convex=len(zones) % 2 == 0)
        if not any(z.intersects(o) for o in zones):
            zones.append(z)
    union = shapely.union_all(zones)
    ends = []
    while len(ends) < 2 * pairs:
        p = rng.uniform(0, SIDE, size=2)
        if not union.intersects(Point(p)):
            ends.append(p.tolist())
    return {
        "k": k,
        "zones": [np.asarray(z.exterior.coords)[:-1].tolist() for z in zones],
        "pairs": [[ends[2 * i], ends[2 * i + 1]] for i in range(pairs)],
    }


def _c_shape(centre: np.ndarray, radius: float, opening: float, angle: float) -> Polygon:
    """An annular sector of width ``radius / 3`` around ``centre``, open over ``opening`` radians."""
    t = angle + np.linspace(opening / 2, 2 * np.pi - opening / 2, 24)
    outer = np.column_stack((np.cos(t), np.sin(t))) * radius
    inner = outer[::-1] * (2.0 / 3.0)
    return Polygon(np.vstack((outer, inner)) + centre)


def free_points(
    rng: np.random.Generator,
    count: int,
    obstacles: Any,
    *,
    clearance: float,
    region: Polygon,
    sampler: Any = None,
) -> list[list[float]]:
    """``count`` points of ``region`` farther than ``clearance`` from every obstacle."""
    tree = shapely.STRtree(list(obstacles))
    lo, hi = np.asarray(region.bounds[:2]), np.asarray(region.bounds[2:])
    inner = region.buffer(-clearance)
    out: list[list[float]] = []
    for _ in range(10_000 * count):
        p = sampler(rng) if sampler is not None else rng.uniform(lo, hi)
        pt = Point(p)
        if inner.contains(pt) and len(tree.query(pt, predicate="dwithin", distance=clearance)) == 0:
            out.append([float(p[0]), float(p[1])])
            if len(out) == count:
                return out
    raise RuntimeError(f"could not place {count} free points (found {len(out)})")


def _disjoint(
    rng: np.random.Generator, k: int, *, convex: bool | None, radius: tuple[float, float], gap: float
) -> list[Polygon]:
    zones: list[Polygon] = []
    for _ in range(1000 * k):
        r = float(rng.uniform(*radius))
        c = rng.uniform(r, SIDE - r, 2)
        kind = (len(zones) % 2 == 0) if convex is None else convex
        z = random_polygon(rng, c, r, convex=kind, vertices=(6, 30))
        if all(z.distance(o) > gap for o in zones):
            zones.append(z)
            if len(zones) == k:
                return zones
    raise RuntimeError(f"could not place {k} disjoint zones")


def scene(family: str, seed: int, *, k: int = 20, pairs: int = 10) -> dict[str, Any]:
    """One seeded scene of a family: ``{"family", "seed", "zones", "pairs", "margin", "boundary"}``.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    seed : int
        Seeds a :class:`numpy.random.Generator`; the same arguments give the same scene.
    k : int, default 20
        Zone count of the "many", "overlapping" and "corridor" families.
    pairs : int, default 10
        Start/goal pairs, all outside every zone's margin (and inside the boundary).

    Raises
    ------
    ValueError
        For an unknown family or a non-positive ``k`` or ``pairs``.
    """
    if family not in FAMILIES:
        raise ValueError(f"`family` must be one of {sorted(FAMILIES)}, but found {family!r}")
    for name, value in (("k", k), ("pairs", pairs)):
        if not isinstance(value, int) or value < 1:
            raise ValueError(f"`{name}` must be a positive integer, but found {value!r}")
    rng = np.random.default_rng([seed, list(FAMILIES).index(family)])
    square = Polygon([(0, 0), (SIDE, 0), (SIDE, SIDE), (0, SIDE)])
    clearance = 3.0 * MARGIN
    boundary = None
    ends: list[list[float]]
    if family in ("one-convex", "one-nonconvex"):
        c = np.array([SIDE / 2, SIDE / 2]) + rng.normal(0, 2_000, 2)
        zones = [
            random_polygon(
                rng, c, float(rng.uniform(15e3, 30e3)), convex=family == "one-convex", vertices=(6, 30)
            )
        ]

        def side_point(rng: np.random.Generator, left: list[bool] = [True]) -> np.ndarray:  # noqa: B006
            left[0] = not left[0]  # alternate the sides, so every pair faces the zone
            x = rng.uniform(0, 0.15 * SIDE)
            return np.array([x if left[0] else SIDE - x, rng.uniform(0.2 * SIDE, 0.8 * SIDE)])

        ends = free_points(rng, 2 * pairs, zones, clearance=clearance, region=square, sampler=side_point)
    elif family in ("many-convex", "many-nonconvex"):
        zones = _disjoint(rng, k, convex=family == "many-convex", radius=(2e3, 7e3), gap=3 * MARGIN)
        ends = free_points(rng, 2 * pairs, zones, clearance=clearance, region=square)
    elif family == "overlapping":
        zones = []
        for _ in range(k):
            r = float(rng.uniform(2e3, 9e3))
            zones.append(
                random_polygon(
                    rng, rng.uniform(r, SIDE - r, 2), r, convex=bool(rng.integers(2)), vertices=(6, 30)
                )
            )
        ends = free_points(rng, 2 * pairs, zones, clearance=clearance, region=square)
    elif family == "hull-pocket":
        zones, ends = [], []
        while len(zones) < pairs:
            r = float(rng.uniform(5e3, 12e3))
            c = rng.uniform(r + 2e3, SIDE - r - 2e3, 2)
            z = _c_shape(c, r, opening=float(rng.uniform(0.3, 1.2)), angle=float(rng.uniform(0, 2 * np.pi)))
            if all(z.distance(o) > 3 * MARGIN for o in zones):
                zones.append(z)
        for z in zones:  # one endpoint in each zone's pocket, the other anywhere free
            hull = z.convex_hull.buffer(-clearance)
            ctr = np.asarray(z.centroid.coords[0])
            pocket = free_points(
                rng,
                1,
                zones,
                clearance=clearance,
                region=square,
                sampler=lambda rng, ctr=ctr, hull=hull: _in(rng, hull, ctr),
            )
            other = free_points(rng, 1, zones, clearance=clearance, region=square)
            ends.extend(pocket + other if rng.integers(2) else other + pocket)
    else:  # corridor
        t = np.linspace(0.05, 0.95, 40) * SIDE
        spine = LineString(np.column_stack((t, SIDE / 2 + 0.25 * SIDE * np.sin(2 * np.pi * t / SIDE * 1.5))))
        corridor = spine.buffer(0.08 * SIDE, quad_segs=4)
        boundary = np.asarray(corridor.exterior.coords)[:-1].tolist()
        zones = []
        for _ in range(1000 * k):
            c = np.asarray(spine.interpolate(float(rng.uniform(0, spine.length))).coords[0])
            c = c + rng.normal(0, 0.03 * SIDE, 2)
            r = float(rng.uniform(1.5e3, 4e3))
            z = random_polygon(rng, c, r, convex=bool(rng.integers(2)), vertices=(6, 20))
            if corridor.buffer(-3 * MARGIN).contains(z) and all(z.distance(o) > 3 * MARGIN for o in zones):
                zones.append(z)
                if len(zones) == k:
                    break
        a, b = np.asarray(spine.coords[0]), np.asarray(spine.coords[-1])
        ends = []
        for _ in range(pairs):  # from one end of the corridor to the other
            for end in (a, b):
                ends += free_points(
                    rng, 1, zones, clearance=clearance, region=corridor,
                    sampler=lambda rng, end=end: end + rng.normal(0, 2e3, 2),
                )  # fmt: skip
    return as_scene(family, seed, MARGIN, zones, boundary, ends)


def as_scene(
    family: str, seed: int, margin: float, zones: list[Polygon], boundary: Any, ends: list[list[float]]
) -> dict[str, Any]:
    """The JSON-ready scene dict: zones as vertex lists, consecutive ``ends`` paired as start and goal."""
    return {
        "family": family,
        "seed": seed,
        "margin": margin,
        "zones": [np.asarray(z.exterior.coords)[:-1].tolist() for z in zones],
        "boundary": boundary,
        "pairs": [[ends[2 * i], ends[2 * i + 1]] for i in range(len(ends) // 2)],
    }


def _in(rng: np.random.Generator, region: Polygon, centre: np.ndarray) -> np.ndarray:
    """A point near ``centre`` inside ``region`` (rejection sampling in its bounding box)."""
    lo, hi = np.asarray(region.bounds[:2]), np.asarray(region.bounds[2:])
    for _ in range(1000):
        p = rng.uniform(lo, hi)
        if region.contains(Point(p)):
            return p
    return centre
