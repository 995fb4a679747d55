"""Tables, CSV files, plots and the Markdown report of an evaluation run, read back from its results folder.

Every experiment's rows go to ``<out>/<experiment>.csv``; :func:`build` makes the summary tables and the
plots (``<out>/plots/*.png``) and writes ``<out>/report.md``.  The same text, with the plots moved to
``docs/results/``, is the committed ``RESULTS.md`` (``python -m evaluation --full --publish``).
"""

from __future__ import annotations

import csv
import datetime as _dt
import math
import os
import platform
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .runner import load_failures, load_rows

__all__ = ["build", "machine", "markdown_table", "save_figure", "write_csv"]


def machine() -> dict[str, str]:
    """What the run ran on: CPU model and count, memory, OS, Python and the key library versions."""
    import matplotlib
    import networkx
    import scipy
    import shapely

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f"{kb / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    return {
        "cpu": f"{cpu} x {os.cpu_count()}",
        "memory": mem,
        "os": platform.platform(),
        "python": platform.python_version(),
        "libraries": (
            f"numpy {np.__version__}, scipy {scipy.__version__}, shapely {shapely.__version__} "
            f"(GEOS {shapely.geos_version_string}), networkx {networkx.__version__}, "
            f"matplotlib {matplotlib.__version__}"
        ),
        "load average (1, 5, 15 min) at report time": ", ".join(f"{x:.2f}" for x in os.getloadavg()),
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
    }


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """Rows as CSV, columns in first-seen order."""
    cols = list(dict.fromkeys(k for r in rows for k in r))
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
            return f"{v:.3g}"
        return f"{v:.4g}" if abs(v) < 10 else f"{v:.1f}"
    return str(v)


def markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    """A GitHub-flavoured Markdown table of ``rows`` (floats to 4 significant digits, NaN as ``-``)."""
    if not rows:
        return "(no rows)\n"
    cols = list(columns or dict.fromkeys(k for r in rows for k in r))
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------------
# Per-experiment sections: (markdown, plot paths)


def _planners(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    import matplotlib.pyplot as plt

    from .experiments.planners import PLANNER_ORDER, summarise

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


def save_figure(fig: Any, path: Path) -> Path:
    """Lay out, write as PNG and close ``fig``; return ``path``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _loglog(
    ax: Any, groups: dict[str, tuple[list, list]], xlabel: str, ylabel: str, title: str
) -> dict[str, float]:
    from .experiments.scaling import fit_exponent

    slopes = {}
    for name, (x, y) in groups.items():
        alpha = fit_exponent(x, y)
        slopes[name] = alpha
        ax.loglog(x, y, "o-", label=f"{name} (slope {alpha:.2f})")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return slopes


def _hull(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(r["case"] for r in rows))
    table = []
    for case in cases:
        for n in sorted({r["n"] for r in rows if r["case"] == case}):
            t = {r["impl"]: r["seconds"] for r in rows if r["case"] == case and r["n"] == n}
            table.append(
                {"case": case, "n": n, "pavnav_ms": 1e3 * t["pavnav"], "qhull_ms": 1e3 * t["qhull"],
                 "geos_ms": 1e3 * t["geos"], "speedup_vs_qhull": t["qhull"] / t["pavnav"],
                 "speedup_vs_geos": t["geos"] / t["pavnav"],
                 "load": max(r["load"] for r in rows if r["case"] == case and r["n"] == n)}
            )  # fmt: skip
    fig, axes = plt.subplots(1, len(cases), figsize=(5 * len(cases), 3.8), squeeze=False)
    for ax, case in zip(axes[0], cases, strict=True):
        groups = {}
        for impl in ("pavnav", "qhull", "geos"):
            sel = sorted((r["n"], r["seconds"]) for r in rows if r["case"] == case and r["impl"] == impl)
            groups[impl] = ([s[0] for s in sel], [s[1] for s in sel])
        _loglog(ax, groups, "points n", "seconds (best of 3)", f"convex hull, {case} points")
    png = save_figure(fig, plots / "hull_scaling.png")
    return "Ratios above 1: `nfz.graham_scan` is faster.\n\n" + markdown_table(table), [png]


def _maps(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    import matplotlib.pyplot as plt

    impls = list(dict.fromkeys(r["impl"] for r in rows))
    table = sorted(rows, key=lambda r: (r["k"], impls.index(r["impl"])))
    cols = ["k", "nodes", "impl", "prepare_s", "query_s", "runs", "valid", "load"]
    if any("optimal" in r for r in rows):
        cols.append("optimal")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    prep, query = {}, {}
    for impl in impls:
        sel = sorted((r["nodes"], r["prepare_s"], r["query_s"]) for r in rows if r["impl"] == impl)
        if not all(math.isnan(s[1]) for s in sel):
            prep[impl] = ([s[0] for s in sel], [s[1] for s in sel])
        query[impl] = ([s[0] for s in sel], [s[2] for s in sel])
    a = _loglog(axes[0], prep, "visibility-graph nodes", "seconds", "preparation")
    b = _loglog(axes[1], query, "visibility-graph nodes", "seconds (median)", "one query")
    png = save_figure(fig, plots / "maps_scaling.png")
    slopes = [{"impl": i, "prepare_slope": a.get(i, math.nan), "query_slope": b[i]} for i in impls]
    ratio = []
    vis = {r["k"]: r for r in rows if r["impl"] == "visibility"}
    for r in sorted(rows, key=lambda r: (r["k"], r["impl"])):
        if r["impl"] in ("extremitypathfinder", "pyvisgraph"):
            v = vis[r["k"]]
            ratio.append({"k": r["k"], "peer": r["impl"], "prepare_speedup": r["prepare_s"] / v["prepare_s"],
                          "query_speedup": r["query_s"] / v["query_s"], "peer_valid": r["valid"],
                          "peer_optimal": r.get("optimal", math.nan)})  # fmt: skip
    text = (
        markdown_table(table, cols)
        + "\n**Fitted exponents** (time ~ nodes^slope)\n\n"
        + markdown_table(slopes)
    )
    if ratio:
        text += "\n**pavnav's visibility planner against the peers** (speed-ups above 1: pavnav faster)\n\n"
        text += markdown_table(ratio)
    return text, [png]


def _flock(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    import matplotlib.pyplot as plt

    table = []
    for d in sorted({r["dim"] for r in rows}):
        for n in sorted({r["n"] for r in rows if r["dim"] == d}):
            f = next(r for r in rows if r["dim"] == d and r["n"] == n and r["impl"] == "pavnav")
            g = next(r for r in rows if r["dim"] == d and r["n"] == n and r["impl"] == "dense")
            table.append(
                {"dim": d, "n": n, "agent_steps_per_s": f["agent_steps_per_s"],
                 "dense_agent_steps_per_s": g["agent_steps_per_s"], "dense_extrapolated": g["extrapolated"],
                 "speedup": f["agent_steps_per_s"] / g["agent_steps_per_s"],
                 "real_time_factor": f["real_time_factor"], "peak_mib": f["peak_mib"], "load": f["load"]}
            )  # fmt: skip
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    groups = {}
    for d in sorted({r["dim"] for r in rows}):
        for impl in ("pavnav", "dense"):
            sel = sorted(
                (r["n"], r["agent_steps_per_s"]) for r in rows if r["dim"] == d and r["impl"] == impl
            )
            groups[f"{impl} {d}-D"] = ([s[0] for s in sel], [s[1] for s in sel])
    _loglog(ax, groups, "agents N", "agent-steps per second", "flocking throughput (dt = 0.1 s)")
    ax.axhline(1e6, color="grey", ls=":", lw=1)
    png = save_figure(fig, plots / "flocking_scaling.png")
    text = (
        "About 10 neighbours per agent at every N. *real_time_factor* > 1 is faster than real time at "
        "dt = 0.1 s. The dense reference's time above its largest run is extrapolated as N^2.\n\n"
    )
    return text + markdown_table(table), [png]


def _sweep(rows: list[dict], plots: Path) -> tuple[str, list[Path]]:
    from .experiments import sweep

    return sweep.report(rows, plots)


SECTIONS: dict[str, tuple[str, Callable[[list[dict], Path], tuple[str, list[Path]]]]] = {
    "planners": ("Planners against the optimum", _planners),
    "hull": ("Convex hull against Qhull and GEOS", _hull),
    "maps": ("Planner time against map size", _maps),
    "flocking-scaling": ("Flocking throughput against N", _flock),
    "sweep": ("Flocking parameter sweep on the many-PAV scenarios", _sweep),
}


def _commands(out: Path, command: str) -> str:
    """The commands that made the results in ``out`` (``commands.txt``), or just ``command``."""
    log = out / "commands.txt"
    lines = log.read_text().split("\n") if log.is_file() else []
    lines = [line for line in dict.fromkeys(lines) if line]
    return "\n".join(lines or [command])


def build(
    out: str | os.PathLike[str],
    experiments: Sequence[str],
    *,
    command: str,
    publish: Path | None = None,
) -> str:
    """Write the CSVs, plots and ``report.md`` of a run in ``out``; return the report's text.

    With ``publish`` (a repository root), also write ``RESULTS.md`` there, with the plots copied to
    ``docs/results/``.
    """
    out = Path(out)
    plots = out / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    info = machine()
    parts = [
        "# pavnav evaluation results\n",
        f"Generated on {info['date']} by\n\n```\n{_commands(out, command)}\n```\n\n",
        "| machine | |\n|---|---|\n" + "".join(f"| {k} | {v} |\n" for k, v in info.items() if k != "date"),
    ]
    pngs: list[Path] = []
    for name in experiments:
        rows = load_rows(out, name)
        failures = load_failures(out, name)
        title, section = SECTIONS[name]
        parts.append(f"\n## {title} (`{name}`)\n")
        if rows:
            write_csv(out / f"{name}.csv", rows)
            text, files = section(rows, plots)
            parts.append(text)
            parts += [f"\n![{f.stem}](plots/{f.name})\n" for f in files]
            pngs += files
        else:
            parts.append("No task of this experiment finished.\n")
        if failures:
            parts.append(f"\n**{len(failures)} task(s) failed** (tracebacks in `{name}/failed/`):\n\n")
            parts += [f"- `{k}`: {tb.strip().splitlines()[-1]}\n" for k, tb in failures.items()]
    text = "".join(parts)
    (out / "report.md").write_text(text)
    if publish is not None:
        docs = publish / "docs" / "results"
        docs.mkdir(parents=True, exist_ok=True)
        for f in pngs:
            shutil.copy2(f, docs / f.name)
        (publish / "RESULTS.md").write_text(text.replace("](plots/", "](docs/results/"))
    return text
