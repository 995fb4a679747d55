"""Oracles and loaders shared by several test modules, independent of the code under test where they judge
it: shapely (GEOS) relations for route validity, a networkx visibility graph over every vertex for the
shortest length, and the real maps of ``../shared/data`` in a local metric frame."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

import nfz
from nfz import Route, Zone

__all__ = ["load_zones", "local_metres", "oracle_route_ok", "oracle_shortest_length", "validate_path"]


def assert_ring_filter_sound(table, p, q, p_own, q_own, blocked, near) -> None:
    """A visibility ring filter's answer checked against GEOS: every segment ``p[s] q[s]`` it calls
    ``blocked`` does cross a ring's interior, and every ring it left out of ``near`` (a set of (segment,
    ring) pairs) for an unblocked segment is not crossed, except a convex ring the segment ends on."""
    rings = [Polygon(x) for x in table.zone_rings]
    for s in range(len(p)):
        seg = LineString([p[s], q[s]])
        if blocked[s]:
            assert any(seg.relate_pattern(z, "T********") for z in rings), s
            continue
        for t, z in enumerate(rings):
            own = (p_own[s] == t or q_own[s] == t) and table.ring_convex[t]
            if (s, t) not in near and not own:
                assert not seg.relate_pattern(z, "T********"), (s, t)


def oracle_route_ok(waypoints, polygons, margin=0.0, boundary=None) -> bool:
    """No segment's interior meets a zone interior (GEOS relate) and the margin holds (GEOS distance)."""
    line = LineString(waypoints)
    for poly in polygons:
        if line.relate_pattern(poly, "T********"):
            return False
        if margin > 0 and shapely.distance(line, poly) < margin:
            return False
    return boundary is None or boundary.covers(line)


def oracle_shortest_length(start, goal, polygons) -> float:
    """Shortest path among polygons (margin 0) by brute force over *all* vertices, checked by GEOS."""
    nodes = [tuple(start), tuple(goal)]
    for p in polygons:
        nodes += [tuple(c) for c in np.asarray(p.exterior.coords)[:-1]]
    nodes = list(dict.fromkeys(nodes))
    g = nx.Graph()
    for a, b in itertools.combinations(nodes, 2):
        seg = LineString([a, b])
        if not any(seg.relate_pattern(p, "T********") for p in polygons):
            g.add_edge(a, b, weight=float(np.hypot(b[0] - a[0], b[1] - a[1])))
    return nx.dijkstra_path_length(g, tuple(start), tuple(goal))


def validate_path(route: Route, start, goal) -> None:
    """The route's endpoints are exact and its length is its polyline's length."""
    assert np.array_equal(route.waypoints[0], start) and np.array_equal(route.waypoints[-1], goal)
    assert route.length == pytest.approx(LineString(route.waypoints).length, rel=1e-12, abs=1e-12)


def local_metres(lon0, lat0):
    """The project's local metric frame (azimuthal equidistant, pyproj) centred at ``(lon0, lat0)``."""
    return nfz.LocalFrame(lon0, lat0).project


def load_zones(path, project, *, ground_only=True):
    """A GeoJSON file's zones (by default the ``ground_level`` ones), repaired, in ``project``'s frame."""
    zones = nfz.read_zones(path, invalid="repair")
    keep = [z for z in zones if not ground_only or z.properties.get("ground_level")]
    return [Zone(project(z.geometry), name=z.name, repair=True) for z in keep]


def backup_by_steps(plan, c, alpha):
    """The largest closing distance of a pair under both agents' stop backups (:class:`flocking._backup.
    StopPlan`), from closing speed `c` and closing acceleration `alpha`, stepped one ``dt`` at a time: an
    oracle of ``StopPlan.distance``."""
    m = np.array([[1.0 - plan.q * plan.dt, plan.p * plan.dt], [-plan.q, plan.p]])
    x = np.array([c, alpha], dtype=np.float64)
    best = total = 0.0
    for _ in range(int(80.0 / -math.log(plan.l1)) + 10):
        x = m @ x
        total += plan.dt * x[0]
        best = max(best, total)
    return best
