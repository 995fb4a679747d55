"""evaluation.scenes as the one home of the suite's random zones: the maps of the ``maps`` experiment and of
``planner_benchmark`` are the ones its former generator drew, and the deprecated names still give them."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from evaluation import planner_benchmark, scenes


def former_random_zone(rng: np.random.Generator, convex: bool) -> Polygon:
    """``planner_benchmark.random_zone`` as it was before the move (the frozen reference)."""
    n = int(rng.integers(6, 31))
    r = float(rng.uniform(2_000, 7_000))
    c = rng.uniform(r, 100_000.0 - r, size=2)
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    radii = np.full(n, r) if convex else rng.uniform(0.35 * r, r, n)
    poly = Polygon(np.column_stack((c[0] + radii * np.cos(t), c[1] + radii * np.sin(t))))
    if convex:
        poly = poly.convex_hull
    return poly if poly.is_valid and len(poly.exterior.coords) >= 4 else former_random_zone(rng, convex)


@given(st.integers(0, 2**32 - 1), st.booleans())
def test_random_zone_is_the_former_zone(seed, convex):
    a, b = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(3):  # and leaves the generator where the former one did
        assert shapely.equals_exact(scenes.random_zone(a, convex=convex), former_random_zone(b, convex), 0.0)


@settings(max_examples=10)
@given(st.integers(0, 12), st.integers(0, 6), st.integers(0, 1000))
def test_random_map_is_seeded_disjoint_and_free(k, pairs, seed):
    sc = scenes.random_map(k, pairs, seed)
    assert sc == scenes.random_map(k, pairs, seed) and sc["k"] == k
    assert len(sc["zones"]) == k and len(sc["pairs"]) == pairs
    zones = [Polygon(z) for z in sc["zones"]]
    assert all(not a.intersects(b) for i, a in enumerate(zones) for b in zones[i + 1 :])
    union = shapely.union_all(zones)
    assert all(not union.intersects(Point(p)) for pair in sc["pairs"] for p in pair)


def test_random_map_zones_alternate_convex_and_star_shaped():
    zones = [Polygon(z) for z in scenes.random_map(8, 1, 8)["zones"]]
    assert all(z.convex_hull.equals(z) for z in zones[::2])


@pytest.mark.parametrize(("k", "pairs", "name"), [(-1, 2, "k"), (2, 1.5, "pairs"), (True, 2, "k")])
def test_random_map_bad_arguments_raise(k, pairs, name):
    with pytest.raises(ValueError, match=rf"`{name}` must be a non-negative integer, but found"):
        scenes.random_map(k, pairs, 0)


def test_planner_benchmark_names_are_deprecated_aliases():
    with pytest.deprecated_call(match="evaluation.scenes.random_map"):
        old = planner_benchmark.random_scene(5, 3, seed=5)
    assert old == scenes.random_map(5, 3, 5)
    with pytest.deprecated_call(match="evaluation.scenes.random_zone"):
        zone = planner_benchmark.random_zone(np.random.default_rng(1), convex=False)
    assert zone.equals(scenes.random_zone(np.random.default_rng(1), convex=False))


@given(st.integers(0, 2**32 - 1), st.booleans(), st.integers(3, 12))
def test_random_polygon_vertices_lie_in_its_annulus(seed, convex, most):
    rng = np.random.default_rng(seed)
    poly = scenes.random_polygon(rng, np.array([10.0, -5.0]), 3.0, convex=convex, vertices=(3, most))
    assert poly.is_valid and 4 <= len(poly.exterior.coords) <= most + 1
    distance = np.hypot(*(np.asarray(poly.exterior.coords) - (10.0, -5.0)).T)
    assert (distance <= 3.0 * (1 + 1e-12)).all() and (distance >= 0.35 * 3.0 * (1 - 1e-12)).all()
