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
from pathlib import Path
from typing import Any

import numpy as np

import nfz

from .. import scenes
from ..batch import Planned, plan_pairs
from ..runner import Task
from ..tables import markdown_table, save_figure
from .base import Experiment

__all__ = ["EXPERIMENT", "PLANNER_ORDER", "report", "run_scene", "summarise", "tasks"]

PLANNER_ORDER = [
    "visibility",
    "furthest-vertex",
    "furthest-vertex-robust",
    "ompl-rrtstar",
    "ompl-informedrrtstar",
    "ompl-prmstar",
    "ompl-bitstar",
]


_SIZES = {
    "tiny": {"seeds": 1, "real_seeds": 1, "k": 4, "pairs": 2, "ompl_pairs": 1, "ompl_time": 0.05},
    "quick": {"seeds": 3, "real_seeds": 2, "k": 12, "pairs": 8, "ompl_pairs": 2, "ompl_time": 0.2},
    "full": {"seeds": 8, "real_seeds": 3, "k": 20, "pairs": 20, "ompl_pairs": 3, "ompl_time": 1.0},
}


def _ompl_available() -> bool:
    try:
        import ompl  # noqa: F401
    except ImportError:
        return False
    return True


def tasks(size: str, options: dict[str, Any]) -> list[Task]:
    """A task per scene: every family of :data:`evaluation.scenes.FAMILIES` at a few seeds, and the real
    maps when ``options["real_maps"]`` (default True) and their data are present."""
    cfg = _SIZES[size]
    families = list(scenes.FAMILIES)
    if options.get("real_maps", True):
        from .. import real_maps

        families += real_maps.available()
    out = []
    for fam in families:
        real = fam.startswith("real-")
        for seed in range(cfg["real_seeds"] if real else cfg["seeds"]):
            kwargs = {k: cfg[k] for k in ("k", "pairs", "ompl_pairs", "ompl_time")}
            out.append(
                Task("planners", f"{fam}-s{seed}", f"{__name__}:run_scene",
                     {"family": fam, "seed": seed, **kwargs})
            )  # fmt: skip
    return out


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
    zones, margin, boundary, ends = sc["zones"], sc["margin"], sc["boundary"], sc["pairs"]
    vis = plan_pairs(zones, ends, planner="visibility", margin=margin, boundary=boundary, verify=True)
    for found in vis.results:
        if found.error is not None:  # the scenes' endpoints are free: the optimum always exists
            raise found.error
    assert vis.graph is not None
    others = {}
    for name in names:
        if name == "visibility":
            continue
        if name.startswith("ompl-"):
            few = ends[:ompl_pairs]
            opts = [{"time_limit": ompl_time, "seed": seed * 1000 + i + 1} for i in range(len(few))]
            others[name] = plan_pairs(
                zones, few, planner=name, margin=margin, boundary=boundary, options=opts, max_depth=max_depth
            ).results
        else:
            others[name] = plan_pairs(
                zones, ends, planner=name, margin=margin, boundary=boundary, max_depth=max_depth
            ).results
    base = {"family": family, "seed": seed, "zones": len(zones), "nodes": len(vis.graph.nodes)}
    rows: list[dict[str, Any]] = []
    for i, optimum in enumerate(vis.results):
        assert optimum.route is not None
        best = optimum.route.length
        rows.append(
            {
                **base,
                "pair": i,
                "planner": "visibility",
                "solved": True,
                "valid": optimum.valid,
                "length": best,
                "optimum": best,
                "ratio": 1.0,
                "seconds": optimum.seconds,
                "prepare_s": vis.prepare_s,
                "error": "",
                "fallback": False,
            }
        )
        for name, results in others.items():
            if i < len(results):
                rows.append({**base, "pair": i, **_row(name, results[i], best)})
    return rows


def _row(name: str, found: Planned, best: float) -> dict[str, Any]:
    route, valid = found.route, found.valid
    length = route.length if route is not None else math.nan
    return {
        "planner": name,
        "solved": route is not None,
        "valid": valid,
        "length": length,
        "optimum": best,
        "ratio": length / best if valid and best > 0 else (1.0 if valid else math.nan),
        "seconds": found.seconds,
        "prepare_s": math.nan,
        "error": "" if found.error is None else type(found.error).__name__,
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


def report(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    """The section: overall and per-family tables, box plots of the ratios and a validity heat map."""
    import matplotlib.pyplot as plt

    table = summarise(rows)
    fams = list(dict.fromkeys(r["family"] for r in rows))
    names = [p for p in PLANNER_ORDER if any(r["planner"] == p for r in rows)]
    overall = summarise([{**r, "family": "all"} for r in rows])
    overall_columns = ["planner", "runs", "valid", "ratio_median", "ratio_p95", "ratio_max", "time_median_ms"]
    ncols = min(3, len(fams))
    nrows = -(-len(fams) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.2 * nrows), sharey=True, squeeze=False)
    for ax in axes.flat[len(fams) :]:
        ax.set_visible(False)
    for ax, fam in zip(axes.flat, fams, strict=False):
        data = [
            [r["ratio"] for r in rows if r["family"] == fam and r["planner"] == p and r["valid"]] or [np.nan]
            for p in names
        ]
        ax.boxplot(data, whis=(0, 100), widths=0.6)
        short = [n.replace("furthest-vertex", "fv").replace("ompl-", "") for n in names]
        ax.set_xticks(range(1, len(names) + 1), short, rotation=70, fontsize=7)
        ax.set_title(fam, fontsize=8)
        ax.grid(alpha=0.3)
    for row in axes:
        row[0].set_ylabel("length / optimum")
    fig.suptitle("Length of valid routes relative to the visibility-graph optimum")
    ratio_png = save_figure(fig, plots / "planners_ratio.png")

    fig, ax = plt.subplots(figsize=(1.0 * len(names) + 3, 0.45 * len(fams) + 1.5))
    grid = np.array(
        [[next((t["valid"] for t in table if t["family"] == f and t["planner"] == p), np.nan) for p in names]
         for f in fams]
    )  # fmt: skip
    im = ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, "-" if np.isnan(v) else f"{100 * v:.0f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(names)), names, rotation=40, ha="right", fontsize=8)
    ax.set_yticks(range(len(fams)), fams, fontsize=8)
    ax.set_title("Exactly valid routes, % of runs")
    fig.colorbar(im, ax=ax, fraction=0.03)
    valid_png = save_figure(fig, plots / "planners_valid.png")
    text = (
        "Every planner on every scene family; a route is *valid* when it passes the exact verification of "
        "`nfz.plan` (no zone interior entered, margin and boundary held); ratios are over valid routes. "
        "*fallback*: the share of runs where `furthest-vertex-robust` handed over to the visibility graph. "
        "Times include the exact verification (for `visibility`: a query on the graph prepared once per "
        "scene, then the same verification).\n\n"
        "**All families**\n\n"
        + markdown_table(overall, overall_columns)
        + "\n**Per family**\n\n"
        + markdown_table(table)
    )
    return text, [ratio_png, valid_png]


EXPERIMENT = Experiment(
    "planners",
    "every planner on every scene family: solved, exactly valid, length ratio to the optimum, time",
    tasks,
    title="Planners against the optimum",
    report=report,
)
