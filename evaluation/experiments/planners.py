"""Planners experiment: every planner on every scene family, against the visibility-graph optimum.

One task is one scene (a family and a seed, :func:`evaluation.scenes.scene`, or a real map): the
visibility graph is prepared once and gives the optimum of every start/goal pair; then every planner of
:func:`nfz.planners` plans every pair through :func:`nfz.plan` (OMPL's on the first ``ompl_pairs`` only,
with a time limit).  A row per (pair, planner) records

- ``solved``: the planner returned a route (valid or not);
- ``valid``: the route passed :func:`nfz.plan`'s exact verification (no zone interior entered, margin and
  boundary held);
- ``ratio``: its length over the optimum (valid routes only; ``>= 1 - 1e-9`` by construction);
- ``seconds``: planning time including :func:`nfz.plan`'s exact verification (for the visibility
  planner, the query on the prepared graph plus the same verification; its preparation time is in
  ``prepare_s``), and the error class when it failed.

The roadmap planners run with ``max_depth=16`` (the library's default is 64): on 36 pairs of the
hardest families (hull pockets, corridors, overlapping zones, both real maps) the faithful planner solved
the same 18 at either depth, and failed five times faster at 16.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

import nfz

from .. import scenes

__all__ = ["run_scene", "summarise"]

PLANNER_ORDER = [
    "visibility",
    "furthest-vertex",
    "furthest-vertex-robust",
    "ompl-rrtstar",
    "ompl-informedrrtstar",
    "ompl-prmstar",
    "ompl-bitstar",
]


def _ompl_available() -> bool:
    try:
        import ompl  # noqa: F401
    except ImportError:
        return False
    return True


def run_scene(
    family: str,
    seed: int,
    *,
    k: int = 20,
    pairs: int = 10,
    ompl_pairs: int = 2,
    ompl_time: float = 0.25,
    planners: list[str] | None = None,
    max_depth: int = 16,
) -> list[dict[str, Any]]:
    """Rows of one scene: a row per (pair, planner). See the module docstring for the columns."""
    if family.startswith("real-"):
        from .. import real_maps

        sc = real_maps.scene(family, seed, pairs=pairs)
    else:
        sc = scenes.scene(family, seed, k=k, pairs=pairs)
    names = planners or [n for n in PLANNER_ORDER if n in nfz.planners()]
    if not _ompl_available():
        names = [n for n in names if not n.startswith("ompl-")]
    zones, margin, boundary = sc["zones"], sc["margin"], sc["boundary"]
    t0 = time.perf_counter()
    graph = nfz.VisibilityGraph(zones, margin=margin, boundary=boundary)
    prepare = time.perf_counter() - t0
    base = {"family": family, "seed": seed, "zones": len(zones), "nodes": len(graph.nodes)}
    rows: list[dict[str, Any]] = []
    for i, (s, g) in enumerate(sc["pairs"]):
        t = time.perf_counter()
        optimum = graph.shortest_path(s, g)
        rows.append(
            {
                **base,
                "pair": i,
                "planner": "visibility",
                "solved": True,
                "valid": not nfz.validate_route(optimum.waypoints, zones, margin=margin, boundary=boundary),
                "length": optimum.length,
                "optimum": optimum.length,
                "ratio": 1.0,
                "seconds": time.perf_counter() - t,
                "prepare_s": prepare,
                "error": "",
                "fallback": False,
            }
        )
        for name in names:
            if name == "visibility":
                continue
            ompl = name.startswith("ompl-")
            if ompl and i >= ompl_pairs:
                continue
            options = {"time_limit": ompl_time, "seed": seed * 1000 + i + 1} if ompl else None
            rows.append({**base, "pair": i, **_one(name, s, g, sc, options, optimum.length, max_depth)})
    return rows


def _one(
    name: str, s: Any, g: Any, sc: dict, options: dict | None, best: float, max_depth: int
) -> dict[str, Any]:
    t = time.perf_counter()
    route, error = None, ""
    try:
        route = nfz.plan(
            s,
            g,
            sc["zones"],
            margin=sc["margin"],
            boundary=sc["boundary"],
            planner=name,
            options=options,
            max_depth=max_depth,
        )
        valid = True
    except nfz.NoPathError as err:
        route, valid, error = err.route, False, type(err).__name__
    seconds = time.perf_counter() - t
    length = route.length if route is not None else math.nan
    return {
        "planner": name,
        "solved": route is not None,
        "valid": valid,
        "length": length,
        "optimum": best,
        "ratio": length / best if valid and best > 0 else (1.0 if valid else math.nan),
        "seconds": seconds,
        "prepare_s": math.nan,
        "error": error,
        "fallback": bool(route is not None and route.info.get("fallback")),
    }


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A row per (family, planner): runs, solved and valid rates, length ratio (median, p95, max), time."""
    out = []
    families = list(dict.fromkeys(r["family"] for r in rows))
    planners = [p for p in PLANNER_ORDER if any(r["planner"] == p for r in rows)]
    for fam in families:
        for p in planners:
            sel = [r for r in rows if r["family"] == fam and r["planner"] == p]
            if not sel:
                continue
            ratios = np.array([r["ratio"] for r in sel if r["valid"]], dtype=float)
            secs = np.array([r["seconds"] for r in sel], dtype=float)
            out.append(
                {
                    "family": fam,
                    "planner": p,
                    "runs": len(sel),
                    "solved": sum(r["solved"] for r in sel) / len(sel),
                    "valid": sum(r["valid"] for r in sel) / len(sel),
                    "fallback": sum(r["fallback"] for r in sel) / len(sel),
                    "ratio_median": float(np.median(ratios)) if len(ratios) else math.nan,
                    "ratio_p95": float(np.percentile(ratios, 95)) if len(ratios) else math.nan,
                    "ratio_max": float(ratios.max()) if len(ratios) else math.nan,
                    "time_median_ms": 1e3 * float(np.median(secs)),
                }
            )
    return out
