"""Scaling experiments: time against problem size, each implementation side by side with its peers.

Each task measures one size in one process, alone on the machine (the runner's ``serial`` tasks), so the
ratios between the implementations it times are fair:

- :func:`hull_size`: :func:`nfz.graham_scan` against Qhull (scipy) and GEOS (shapely) on ``n`` uniform
  points and ``n`` points on a circle;
- :func:`map_size`: visibility-graph preparation and median query time, and the furthest-vertex
  planners' median planning time (``max_depth=16``, as in the planners experiment), on a map of ``K``
  random zones; with ``peers=True`` also extremitypathfinder and pyvisgraph (in their own venv, see
  :mod:`evaluation.planner_benchmark`);
- :func:`flock_size`: :func:`flocking.simulate` agent-steps per second at ``N`` agents against the dense
  O(N^2) reference (:mod:`evaluation.flocking_scaling`; above ``dense_max`` the reference's time is
  extrapolated as N^2 from a smaller run, and marked so).

:func:`fit_exponent` fits ``time ~ size^alpha`` on log-log axes.
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np
import scipy.spatial
import shapely

import flocking
import nfz

from .. import flocking_scaling, hull_benchmark, planner_benchmark

__all__ = ["fit_exponent", "flock_size", "hull_size", "map_size"]


def hull_size(n: int, seed: int = 0, repeat: int = 3) -> list[dict[str, Any]]:
    """Rows ``{case, n, impl, seconds, vertices}`` for the three hull implementations at one size."""
    rng = np.random.default_rng([seed, n])
    t = np.sort(rng.random(n)) * 2 * np.pi
    cases = {"uniform": rng.random((n, 2)), "circle": np.column_stack((np.cos(t), np.sin(t)))}
    rows = []
    for case, pts in cases.items():
        ours, qhull = nfz.graham_scan(pts), scipy.spatial.ConvexHull(pts).vertices
        impls = {
            "pavnav": lambda pts=pts: nfz.graham_scan(pts),
            "qhull": lambda pts=pts: scipy.spatial.ConvexHull(pts),
            "geos": lambda pts=pts: shapely.convex_hull(shapely.MultiPoint(pts)),
        }
        for impl, fn in impls.items():
            rows.append(
                {
                    "case": case,
                    "n": n,
                    "impl": impl,
                    "seconds": hull_benchmark.best_time(fn, repeat),
                    "vertices": len(ours) if impl == "pavnav" else len(qhull),
                    "load": os.getloadavg()[0],
                }
            )
    return rows


def map_size(k: int, pairs: int = 20, seed: int | None = None, peers: bool = False) -> list[dict[str, Any]]:
    """Rows ``{k, nodes, impl, prepare_s, query_s, solved, valid}`` for each planner on one map size."""
    sc = planner_benchmark.random_scene(k, pairs, seed=k if seed is None else seed)
    zones, ends = sc["zones"], sc["pairs"]
    t0 = time.perf_counter()
    graph = nfz.VisibilityGraph(zones)
    prepare = time.perf_counter() - t0
    optimum, times = [], []
    for s, g in ends:
        t = time.perf_counter()
        optimum.append(graph.shortest_path(s, g).length)
        times.append(time.perf_counter() - t)
    rows = [_map_row(k, graph, "visibility", prepare, times, len(ends), len(ends))]
    for name in ("furthest-vertex", "furthest-vertex-robust"):
        times, valid = [], 0
        for s, g in ends:
            t = time.perf_counter()
            try:
                nfz.plan(s, g, zones, planner=name, max_depth=16)
                valid += 1
            except nfz.NoPathError:
                pass
            times.append(time.perf_counter() - t)
        rows.append(_map_row(k, graph, name, math.nan, times, len(ends), valid))
    if peers:
        sc["box"] = [-0.01 * planner_benchmark.SIDE, 1.01 * planner_benchmark.SIDE]
        zs = nfz.as_zones(zones)
        for name, result in planner_benchmark.run_peers([sc])[0].items():
            valid, lengths_ok = 0, 0
            for route, best in zip(result["routes"], optimum, strict=True):
                if route is None or len(route) < 2:
                    continue
                wp = np.asarray(route, dtype=float)
                if not nfz.validate_route(wp, zs):
                    valid += 1
                    length = float(np.sum(np.hypot(*np.diff(wp, axis=0).T)))
                    lengths_ok += abs(length - best) <= 1e-6 * best
            row = _map_row(k, graph, name, result["prepare"], result["queries"], len(ends), valid)
            row["optimal"] = lengths_ok
            rows.append(row)
    return rows


def _map_row(k: int, graph: Any, impl: str, prepare: float, times: list, runs: int, valid: int) -> dict:
    return {
        "k": k,
        "nodes": len(graph.nodes),
        "impl": impl,
        "prepare_s": prepare,
        "query_s": float(np.median(times)),
        "runs": runs,
        "valid": valid,
        "load": os.getloadavg()[0],
    }


def flock_size(
    n: int, dim: int = 2, budget: float = 2.0, dense_max: int = 5_000, precision: str = "float64"
) -> list[dict[str, Any]]:
    """Rows ``{n, dim, impl, steps_per_s, agent_steps_per_s, extrapolated}`` for the simulator and the
    dense reference at one population size."""
    params = flocking.Params(dt=0.1, precision=precision)
    state = flocking_scaling.scenario(n, dim, params)

    def fast(s: flocking.State, steps: int) -> flocking.State:
        return flocking.simulate(s, params, steps=steps, save_every=steps).final

    seconds, peak = flocking_scaling.rate(fast, state, budget)
    extrapolated = n > dense_max
    m = min(n, dense_max)
    small = flocking_scaling.scenario(m, dim, params)
    t0 = time.perf_counter()
    flocking_scaling.dense_step(small, params)
    dense_seconds = (time.perf_counter() - t0) * (n / m) ** 2
    base = {"n": n, "dim": dim, "precision": precision, "load": os.getloadavg()[0]}
    return [
        {**base, "impl": "pavnav", "step_s": seconds, "agent_steps_per_s": n / seconds,
         "real_time_factor": params.dt / seconds, "peak_mib": peak, "extrapolated": False},
        {**base, "impl": "dense", "step_s": dense_seconds, "agent_steps_per_s": n / dense_seconds,
         "real_time_factor": params.dt / dense_seconds, "peak_mib": math.nan, "extrapolated": extrapolated},
    ]  # fmt: skip


def fit_exponent(sizes: Any, seconds: Any) -> float:
    """The least-squares slope ``alpha`` of ``log(seconds)`` against ``log(sizes)`` (NaN for < 2 points)."""
    x, y = np.asarray(sizes, dtype=float), np.asarray(seconds, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])
