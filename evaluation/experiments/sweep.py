"""Flocking sweep: a grid over the model's parameters x seeds on the many-PAV scenarios, with bootstrap CIs.

Scenarios (:mod:`flocking.scenarios`):

- ``fig18``: PAVs with random origins and destinations among four random no-fly zones in a square of
  600-800 m times the PAV's length scale (13-17 km), dense enough that they meet, flying the exact
  shortest routes around the zones (the report's Fig 18, :func:`flocking.scenarios.random_traffic`);
- ``opposite-streams``: two flocks flying head-on along one lane (the ``head-on`` scenario of
  :mod:`evaluation.experiments.cd_ablation`), where the direction coefficient ``c_d`` is meant to keep
  opposite traffic from flocking together. (Until 2026-12-16 this was
  :func:`flocking.scenarios.two_streams` with ``opposite=True``, whose streams at PAV scale overshoot
  their 45 degree corners by about 1.2 km, each to its own side, and pass 1.8 km apart: they never came
  within the flocking range of each other, so ``c_d`` could not act. With the route following their
  streams meet again, 138 m apart at the closest; the sweep keeps the head-on flocks, the direct encounter.)

Every run flies the PAV preset (:data:`flocking.vehicles.PAV`: 30 m/s cruise, 0.3 g, 50 m protected
radius, lattice 150 m, the right-hand rule of :mod:`flocking.tiebreak`) with the safety layer
(:class:`flocking.SafetyFilter`, zone margin = the protected radius).

Variants: the full grid of the ``c_d`` reading (``heading``, ``bearing``, ``none`` = ablated) by the
lattice distance ``d`` in metres (``r = 1.2 d``), plus one-at-a-time changes from the baseline
(heading, the preset's ``d = 150`` m): a longer range ``r = 1.5 d``, twice the density (twice the PAVs
on the same map), speed bounds of 30 and 40 m/s (the preset's is 36), and noisy sensors (10 m on
relative positions, 1 m/s on relative velocities: GNSS-class errors at PAV scale), with the safety layer
planning with their 4-sigma bounds (:func:`flocking.scenarios.with_sensor_noise`: 40 m and 4 m/s).

Each task is one (scenario, variant, seed) run; its row holds :meth:`flocking.scenarios.Scenario.summary`.
:func:`summarise` gives the mean of each metric over seeds with a 95 % bootstrap confidence interval
(:func:`scipy.stats.bootstrap`, BCa; an interval of zero width when every seed agrees).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..runner import Task
from ..tables import markdown_table, save_figure
from . import cd_ablation
from .base import Experiment, bootstrap_interval

__all__ = ["EXPERIMENT", "METRICS", "SCENARIOS", "build", "report", "run", "summarise", "tasks", "variants"]

SCENARIOS = ("fig18", "opposite-streams")

#: The ``noise`` variant's sensor noise: standard deviations of relative positions (m) and velocities (m/s).
NOISE = (10.0, 1.0)

#: The metrics reported, with the direction that is better (+1 higher, -1 lower).
METRICS = {
    "min_separation": +1,
    "los_events": -1,
    "incursions": -1,
    "arrival_rate": +1,
    "efficiency_mean": +1,
    "flocks_max": 0,
    "polarisation_mean": 0,
    "correlation_mean": 0,
    "accel_rms": -1,
    "accel_max": -1,
    "jerk_rms": -1,
    "jerk_max": -1,
}

_SIZES = {
    "tiny": {"seeds": 2, "agents": 8, "extent": 600.0, "per_stream": 3, "d": (150.0,), "oat": ("noise",)},
    "quick": {
        "seeds": 3,
        "agents": 16,
        "extent": 800.0,
        "per_stream": 5,
        "d": (150.0,),
        "oat": ("r=1.5d", "density=2", "noise"),
    },
    "full": {
        "seeds": 8,
        "agents": 24,
        "extent": 800.0,
        "per_stream": 6,
        "d": (100.0, 150.0, 200.0),
        "oat": ("r=1.5d", "density=2", "speed=30", "speed=40", "noise"),
    },
}


def variants(size: str) -> dict[str, dict[str, Any]]:
    """Variant name -> settings ``{direction, d, r_factor, density, max_speed, noise}`` at ``size``."""
    cfg = _SIZES[size]
    base = {
        "direction": "heading",
        "d": 150.0,
        "r_factor": 1.2,
        "density": 1,
        "max_speed": None,
        "noise": False,
    }
    out = {}
    for direction in ("heading", "bearing", "none"):
        for d in cfg["d"]:
            out[f"{direction}-d={d:g}"] = {**base, "direction": direction, "d": d}
    changes = {
        "r=1.5d": {"r_factor": 1.5},
        "density=2": {"density": 2},
        "speed=30": {"max_speed": 30.0},
        "speed=40": {"max_speed": 40.0},
        "noise": {"noise": True},
    }
    for name in cfg["oat"]:
        out[name] = {**base, **changes[name]}
    return out


def tasks(size: str) -> list[Task]:
    """A task per (scenario, variant, seed)."""
    cfg = _SIZES[size]
    return [
        Task(
            "sweep",
            f"{scenario}-{name}-s{seed}",
            f"{__name__}:run",
            {"scenario": scenario, "variant": name, "seed": seed, "size": size},
        )
        for scenario in SCENARIOS
        for name in variants(size)
        for seed in range(cfg["seeds"])
    ]


def build(scenario: str, variant: str, seed: int, size: str = "quick") -> Any:
    """The :class:`flocking.scenarios.Scenario` of one task: `scenario` with the variant's settings."""
    from flocking import scenarios
    from flocking.vehicles import PAV

    if scenario not in SCENARIOS:
        raise ValueError(f"`scenario` must be one of {SCENARIOS}, but found {scenario!r}")
    cfg, v = _SIZES[size], variants(size)[variant]
    if scenario == "fig18":
        sc = scenarios.random_traffic(
            cfg["agents"] * v["density"], extent=cfg["extent"] * PAV.length_scale, n_zones=4, seed=seed
        )
    else:
        sc = cd_ablation.build("head-on", v["direction"], seed, per_stream=cfg["per_stream"] * v["density"])
    params = replace(
        sc.params,
        direction=v["direction"],
        d=v["d"],
        r=v["r_factor"] * v["d"],
        max_speed=sc.params.max_speed if v["max_speed"] is None else v["max_speed"],
    )
    sc = replace(sc, params=params)
    if v["noise"]:  # and the safety layer plans with 4-sigma bounds of it
        sc = scenarios.with_sensor_noise(sc, *NOISE)
    return sc


def run(scenario: str, variant: str, seed: int, size: str = "quick") -> list[dict[str, Any]]:
    """One run: the scenario's metrics summary with the variant's settings."""
    sc = build(scenario, variant, seed, size)
    v = variants(size)[variant]
    layer = sc.pipeline.safety  # the builders' layer: zone margin = the protected radius
    traj = sc.run(save_every=5, rng=np.random.default_rng([seed, 99]))
    summary = sc.summary(traj)
    safety = {"fallbacks": layer.record.fallbacks, "short_range": layer.record.short_range}
    return [{"scenario": scenario, "variant": variant, "seed": seed, **v, **summary, **safety}]


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A row per (scenario, variant): runs, and for every metric its mean, ``_lo`` and ``_hi`` (95 % CI)."""
    out = []
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        for variant in dict.fromkeys(r["variant"] for r in rows if r["scenario"] == scenario):
            sel = [r for r in rows if r["scenario"] == scenario and r["variant"] == variant]
            row: dict[str, Any] = {"scenario": scenario, "variant": variant, "runs": len(sel)}
            for m in METRICS:
                mean, lo, hi = bootstrap_interval(np.array([r.get(m, math.nan) for r in sel], dtype=float))
                row[m], row[f"{m}_lo"], row[f"{m}_hi"] = mean, lo, hi
            out.append(row)
    return out


def _ci(row: dict[str, Any], m: str) -> str:
    mean, lo, hi = row[m], row[f"{m}_lo"], row[f"{m}_hi"]
    if not math.isfinite(mean):
        return "-"
    digits = 3 if abs(mean) < 10 else 1
    if lo == hi:
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def report(rows: list[dict[str, Any]], plots: Path) -> tuple[str, list[Path]]:
    """Markdown tables (mean [95 % CI] per metric) and heatmaps of the direction x d grid."""
    import matplotlib.pyplot as plt

    table = summarise(rows)
    parts = [
        "Mean over seeds with a 95 % bootstrap confidence interval. Variants named `<c_d reading>-d=<d>` "
        "form the grid (`none` is c_d ablated, i.e. c_d = 1); the others change one setting of "
        "`heading-d=150`. PAV preset, safety layer on.\n"
    ]
    for scenario in dict.fromkeys(t["scenario"] for t in table):
        sel = [t for t in table if t["scenario"] == scenario]
        shown = [{"variant": t["variant"], "runs": t["runs"], **{m: _ci(t, m) for m in METRICS}} for t in sel]
        parts.append(f"\n**{scenario}**\n\n" + markdown_table(shown))
    files = []
    grid = [t for t in table if "-d=" in t["variant"]]
    if grid:
        ds = sorted({float(t["variant"].split("-d=")[1]) for t in grid})
        dirs = ["heading", "bearing", "none"]
        scen = list(dict.fromkeys(t["scenario"] for t in grid))
        shown_metrics = ["min_separation", "arrival_rate", "correlation_mean"]
        fig, axes = plt.subplots(len(scen), 3, figsize=(11, 2.4 * len(scen) + 0.6), squeeze=False)
        for i, s in enumerate(scen):
            for j, m in enumerate(shown_metrics):
                ax = axes[i][j]
                z = np.full((len(dirs), len(ds)), np.nan)
                for t in grid:
                    if t["scenario"] == s:
                        name, d = t["variant"].split("-d=")
                        z[dirs.index(name), ds.index(float(d))] = t[m]
                im = ax.imshow(z, cmap="viridis", aspect="auto")
                for (a, b), val in np.ndenumerate(z):
                    ax.text(b, a, "-" if np.isnan(val) else f"{val:.2f}", ha="center", va="center",
                            color="w", fontsize=8)  # fmt: skip
                ax.set_xticks(range(len(ds)), [f"d={d:g}" for d in ds], fontsize=8)
                ax.set_yticks(range(len(dirs)), [f"c_d {x}" for x in dirs], fontsize=8)
                ax.set_title(f"{s}: {m}", fontsize=8)
                fig.colorbar(im, ax=ax, fraction=0.04)
        files.append(save_figure(fig, plots / "sweep_heatmaps.png"))
    return "".join(parts), files


EXPERIMENT = Experiment(
    "sweep",
    "flocking parameter grid x seeds on the many-PAV scenarios, metrics with bootstrap intervals",
    lambda size, options: tasks(size),
    title="Flocking parameter sweep on the many-PAV scenarios",
    report=report,
)
