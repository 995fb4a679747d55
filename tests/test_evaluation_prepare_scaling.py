"""evaluation.prepare_scaling: its maps are the benchmark's, and its tiny run compares the shipped
(pruned) preparation with the dense reference and the on-demand graph on the same maps, with identical
results."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from evaluation import prepare_scaling, scenes


def test_scaled_map_at_80_zones_is_the_planner_benchmark_map():
    ours = prepare_scaling.scaled_map(80, 3, seed=80)
    theirs = scenes.random_map(80, 3, seed=80)
    assert ours["zones"] == theirs["zones"]


def test_scaled_map_keeps_zones_disjoint_and_endpoints_free():
    sc = prepare_scaling.scaled_map(120, 10, seed=5)
    polys = [shapely.Polygon(z) for z in sc["zones"]]
    assert len(polys) == 120
    tree = shapely.STRtree(polys)
    a, b = tree.query(polys, predicate="intersects")
    assert np.all(a == b)
    assert sc["side"] == pytest.approx(100e3 * np.sqrt(120 / 80))
    for s, g in sc["pairs"]:
        for p in (s, g):
            assert not tree.query(shapely.Point(p), predicate="intersects").size


def test_fit_exponent_recovers_a_power_law():
    n = np.array([1e3, 3e3, 1e4, 3e4])
    assert prepare_scaling.fit_exponent(n, 2e-4 * n**1.25) == pytest.approx(1.25)


def test_tiny_run_agrees_with_the_dense_reference(tmp_path):
    assert prepare_scaling.main(["--tiny", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "prepare_scaling.json").read_text())["rows"]
    assert (tmp_path / "prepare_scaling.png").stat().st_size > 0
    by_map = {}
    for r in rows:
        by_map.setdefault(r["map"], {})[r["impl"]] = r
    assert len(by_map) == 2
    for impls in by_map.values():
        pruned, dense = impls["pruned"], impls["dense"]
        assert pruned["candidates"] is not None and dense["candidates"] is None
        assert (pruned["nodes"], pruned["edges"]) == (dense["nodes"], dense["edges"])
        assert dense["length_dev"] == 0.0 and dense["solved_both"] > 0
        assert pruned["invalid"] == dense["invalid"] == 0
        lazy = impls["ondemand"]
        assert lazy["nodes"] == pruned["nodes"] and lazy["edges"] <= pruned["edges"]
        assert lazy["length_dev"] <= 1e-12 and lazy["solved_both"] == dense["solved_both"]
        assert lazy["invalid"] == 0 and lazy["prepare_cpu_s"] >= 0 and lazy["break_even"] >= 0


def test_uk_tile_map_is_the_dense_manchester_tile(shared_data):
    sc = prepare_scaling.uk_tile_map(3, seed=1)
    assert sc is not None and sc["k"] > 200 and sc["margin"] > prepare_scaling.UK_MARGIN
    disk = shapely.Polygon(sc["boundary"])
    union = shapely.union_all([shapely.Polygon(z) for z in sc["zones"]])
    for s, g in sc["pairs"]:
        assert 5e3 <= np.hypot(*np.subtract(g, s)) <= 40e3
        for p in (s, g):
            assert disk.contains(shapely.Point(p)) and not union.contains(shapely.Point(p))
