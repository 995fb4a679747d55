"""Tests of flocking.obstacles against shapely as an independent oracle, and of the beta-agent repulsion."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

import flocking
import nfz
from flocking import InvalidParameterError, InvalidStateError, Observations, Obstacles, Params, ZoneRepulsion

from .strategies import star_polygons

NONE = np.zeros(0, dtype=np.intp)


def observe(q, p=None) -> Observations:
    q = np.asarray(q, dtype=float)
    p = np.zeros_like(q) if p is None else np.asarray(p, dtype=float)
    return Observations(q, p, q, NONE, NONE, np.zeros((0, q.shape[1])), np.zeros((0, q.shape[1])), True)


points_near = st.lists(
    st.tuples(st.floats(-80, 80, allow_nan=False), st.floats(-80, 80, allow_nan=False)),
    min_size=1,
    max_size=40,
)


@settings(max_examples=40, deadline=None)
@given(st.lists(star_polygons(), min_size=1, max_size=3), points_near, st.floats(1.0, 40.0))
# Regression: inside a zone and nearest to a reflex vertex whose exterior wedge is narrow, the direction
# to the vertex led past it back into the zone; outward is now the wedge's bisector there.
@example([Polygon([(0, 0), (10, 0), (10, 10), (5, 1), (0, 10)])], [(5.3, 0.8)], 5.0)
def test_nearest_matches_shapely(polys, points, within):
    obs = Obstacles(polys, piece=within / 3)
    q = np.array(points)
    found = obs.nearest(q, within=within)
    pairs = set(zip(found.agent.tolist(), found.zone.tolist(), strict=True))
    for k, point in enumerate(q):
        for z, poly in enumerate(polys):
            dist = poly.exterior.distance(Point(point))
            if dist < within - 1e-9:
                assert (k, z) in pairs
            elif dist > within + 1e-9:
                assert (k, z) not in pairs
    for a, z, foot, dist, out, inside in zip(
        found.agent, found.zone, found.points, found.distance, found.outward, found.inside, strict=True
    ):
        ring = polys[z].exterior
        assert dist == pytest.approx(ring.distance(Point(q[a])), abs=1e-9)
        assert ring.distance(Point(foot)) < 1e-9  # the beta-agent is on the boundary
        assert inside == polys[z].contains(Point(q[a]))
        if dist > 1e-9:  # outward points out of the zone
            assert (
                not polys[z].contains(Point(foot + 1e-6 * out))
                or polys[z].boundary.distance(Point(foot + 1e-6 * out)) < 1e-9
            )


@settings(max_examples=40, deadline=None)
@given(st.lists(star_polygons(), min_size=1, max_size=3), points_near)
def test_contains_matches_shapely(polys, points):
    obs = Obstacles(polys)
    q = np.array(points)
    expected = np.array([[p.contains(Point(x)) for p in polys] for x in q])
    assert np.array_equal(obs.contains(q), expected)


@settings(max_examples=30, deadline=None)
@given(star_polygons())
def test_boundary_points_are_outside(poly):
    """Vertices and edge midpoints on the integer grid (exact in floats) are on the boundary: outside."""
    v = np.asarray(poly.exterior.coords)[:-1]
    mids = (v + np.roll(v, -1, axis=0)) / 2
    obs = Obstacles([poly])
    assert not obs.contains(np.vstack([v, mids])).any()


def test_accepts_zones_polygons_and_arrays():
    square = [(0, 0), (10, 0), (10, 10), (0, 10)]
    shapes = [
        nfz.Zone(square),
        Polygon(square),
        np.array(square[::-1]),
        shapely.MultiPolygon([Polygon(square)]),
    ]
    for shape in shapes:
        obs = Obstacles([shape])
        assert obs.contains([[5.0, 5.0]]).tolist() == [[True]]
        assert obs.nearest([[5.0, 12.0]], within=3.0).distance.tolist() == [2.0]


def test_depth_is_distance_to_boundary():
    obs = Obstacles([[(0, 0), (10, 0), (10, 10), (0, 10)]])
    assert obs.depth([[5.0, 5.0], [1.0, 3.0], [12.0, 5.0]], [0, 0, 0]).tolist() == [5.0, 1.0, 2.0]


def test_bad_zones_raise():
    with pytest.raises(InvalidStateError, match=r"zones\[0\]"):
        Obstacles([[(0, 0), (1, 1)]])
    with pytest.raises(InvalidStateError, match=r"zones\[1\]"):
        Obstacles([[(0, 0), (1, 0), (0, 1)], [(0, 0), (np.inf, 0), (0, 1)]])
    with pytest.raises(InvalidParameterError, match="range"):
        ZoneRepulsion([[(0, 0), (1, 0), (0, 1)]], range=0.0)
    with pytest.raises(InvalidParameterError, match="within"):
        Obstacles([[(0, 0), (1, 0), (0, 1)]]).nearest([[0.0, 0.0]], within=-1.0)


@settings(max_examples=30, deadline=None)
@given(star_polygons(), points_near)
def test_repulsion_points_out_of_the_zone_and_vanishes_beyond_range(poly, points):
    term = ZoneRepulsion([poly], range=6.0)
    q = np.array(points)
    u = term(observe(q), Params())
    dist = np.array([poly.exterior.distance(Point(x)) for x in q])
    inside = np.array([poly.contains(Point(x)) for x in q])
    far = (dist > 6.0 + 1e-9) & ~inside
    assert np.all(u[far] == 0.0)
    near = (dist < 5.0) & (dist > 1e-6)
    for k in np.flatnonzero(near):
        # a small step along u increases the distance from the zone outside, decreases depth inside
        probe = Point(q[k] + 1e-4 * u[k] / np.linalg.norm(u[k]))
        if inside[k]:
            assert poly.exterior.distance(probe) < dist[k]
        else:
            assert poly.exterior.distance(probe) > dist[k] - 1e-9


def test_repulsion_strongest_at_the_boundary_and_damps_inward_speed():
    term = ZoneRepulsion([[(0, 0), (10, 0), (10, 10), (0, 10)]], range=5.0, c2=2.0)
    gaps = np.array([0.01, 1.0, 2.0, 4.0, 4.99])
    u = term(observe(np.column_stack([10.0 + gaps, np.full(5, 5.0)])), Params())
    assert np.all(np.diff(u[:, 0]) < 0) and np.all(u[:, 0] > 0) and np.all(u[:, 1] == 0)
    towards = term(observe([[12.0, 5.0]], [[-3.0, 0.0]]), Params())
    away = term(observe([[12.0, 5.0]], [[3.0, 0.0]]), Params())
    assert towards[0, 0] > away[0, 0] == term(observe([[12.0, 5.0]]), Params())[0, 0]
    inside = term(observe([[9.0, 5.0], [1.0, 5.0]]), Params())
    assert inside[0, 0] > 0 > inside[1, 0]  # out through the nearest side


def test_three_dimensional_agents_are_pushed_horizontally():
    term = ZoneRepulsion([[(0, 0), (10, 0), (10, 10), (0, 10)]], range=5.0)
    u = term(observe([[12.0, 5.0, 100.0]]), Params())
    assert u[0, 0] > 0 and u[0, 1] == 0 and u[0, 2] == 0


def test_agent_thrown_at_a_zone_stays_out():
    square = [(0, 0), (100, 0), (100, 100), (0, 100)]
    routes = flocking.Routes([[(-15, 50), (-15, 300)]], capture_radius=5.0)
    start = flocking.State([[-15.0, 50.0]], [[6.0, 0.0]], [[-15.0, 300.0]])  # flying straight at the zone
    pipeline = routes.pipeline(
        terms=[flocking.Migration(c1=1.0, c2=0.2), ZoneRepulsion([square], range=20.0)]
    )
    traj = flocking.simulate(start, Params(c1=0.0, max_speed=6.0), steps=800, pipeline=pipeline)
    assert traj.all_arrived
    assert flocking.metrics.zone_incursions(traj, [square]).count == 0
    alone = routes.pipeline(terms=[flocking.Migration(c1=1.0, c2=0.2)])
    without = flocking.simulate(start, Params(c1=0.0, max_speed=6.0), steps=800, pipeline=alone)
    assert flocking.metrics.zone_incursions(without, [square]).count == 1  # the test can fail


def test_flocking_imports_without_shapely_or_nfz():
    """The core and the routes import and run without them; the zone geometry is nfz.ZoneSet's, so
    building Obstacles imports nfz (when first used)."""
    code = (
        "import sys; sys.modules['shapely'] = None; sys.modules['nfz'] = None\n"
        "import flocking\n"
        "routes = flocking.Routes([[(0, 0), (10, 0)]])\n"
        "p = flocking.Params(c2=0.5)\n"
        "t = flocking.simulate(routes.start(), p, steps=400, pipeline=routes.pipeline())\n"
        "print(t.all_arrived)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"
    code = "import flocking\nprint(flocking.Obstacles([[(0, 0), (10, 0), (10, 10), (0, 10)]]))\n"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "Obstacles(1 zones, 4 edges)"


@settings(max_examples=25, deadline=None)
@given(star_polygons(), points_near)
def test_repulsion_pushes_every_agent_inside_a_zone_out_however_deep(poly, points):
    """Regression: agents deeper inside a zone than `range` saw no boundary and felt no push."""
    term = ZoneRepulsion([poly], range=2.0)
    q = np.array(points)
    u = term(observe(q), Params())
    assert np.isfinite(u).all()
    for k in np.flatnonzero([poly.contains(Point(x)) for x in q]):
        assert np.linalg.norm(u[k]) > 1.0
        probe = Point(q[k] + 1e-4 * u[k] / np.linalg.norm(u[k]))
        assert poly.exterior.distance(probe) < poly.exterior.distance(Point(q[k])) + 1e-9


def test_deep_inside_holes_and_centres_are_pushed_out():
    square = [(0, 0), (100, 0), (100, 100), (0, 100)]
    ring = Polygon(square, [[(40, 40), (60, 40), (60, 60), (40, 60)]])  # a hole does not make it passable
    u = ZoneRepulsion([square], range=5.0)(observe([[30.0, 50.0], [50.0, 50.0], [10.0, 50.0]]), Params())
    assert u[0, 0] < 0 and u[0, 1] == 0 and u[2, 0] < 0 and np.linalg.norm(u[1]) > 0
    assert np.linalg.norm(ZoneRepulsion([ring], range=5.0)(observe([[50.0, 50.0]]), Params())) > 0
    small = ZoneRepulsion([[(0, 0), (10, 0), (10, 10), (0, 10)]], range=5.0)  # centre exactly `range` deep
    assert np.linalg.norm(small(observe([[5.0, 5.0]]), Params())) > 0


def test_agent_deep_inside_a_zone_flies_out():
    square = [(0, 0), (100, 0), (100, 100), (0, 100)]
    routes = flocking.Routes([[(30, 50), (30, 300)]], capture_radius=5.0)
    pipeline = routes.pipeline(
        terms=[flocking.Migration(c1=1.0, c2=0.2), ZoneRepulsion([square], range=20.0)]
    )
    traj = flocking.simulate(routes.start(), Params(c1=0.0, max_speed=6.0), steps=300, pipeline=pipeline)
    inc = flocking.metrics.zone_incursions(traj, [square])
    assert inc.count == 1 and inc.end[0] < 10.0  # out within 10 s, not after flying 50 m up the inside


def test_bad_points_and_zone_indices_raise_typed_errors():
    obs = Obstacles([[(0, 0), (10, 0), (10, 10), (0, 10)]])
    with pytest.raises(InvalidStateError, match="finite"):
        obs.nearest([[np.nan, 1.0]], within=1.0)
    with pytest.raises(InvalidStateError, match="finite"):
        obs.contains([[np.inf, 1.0]])
    with pytest.raises(InvalidParameterError, match="within"):
        obs.nearest([[1.0, 1.0]], within="1")
    with pytest.raises(InvalidStateError, match=r"zone.*3"):
        obs.depth([[1.0, 1.0]], [3])
