"""The safety filter's two barriers with a jerk bound side by side: ``python -m evaluation.backup_compare``.

``stop`` is the common stop backup of every agent (:mod:`flocking._backup`, ``SafetyFilter(backup=
"stop")``), ``pair`` the per-pair braking plans (:mod:`flocking._braking`, ``backup="pair"``). Both fly
the encounters of :mod:`evaluation.encounters` (PAV preset; ``--scenarios`` picks a subset) with the
metrics of :func:`evaluation.encounters.run_pavnav` plus the filter's counts (fallbacks: QPs without a
solution, where the guarantee is not proved; backups: steps that flew the stop backup's command, proved),
and the jittered PAV lattice of :mod:`evaluation.safety_benchmark` settled for ``--settle`` steps
(``--lattice N``; 0 skips it): fallbacks and backups per step and seconds per step of the two in the
same process. ``--zones K`` also flies one agent straight at each of K random star-shaped zones (5-11
vertices at radii of 8-30 m, goal on the far side, 1-10 m/s, 1-4 m/s^2, a jerk bound reversing it in
0.2-2 s, max_speed twice the start speed plus room, margin 0-5 m; seed 0) with both barriers and counts
the runs with fallbacks and those that entered the margin. It prints the load average, the tables, and
writes ``results/backup_compare.csv``.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import shapely

import flocking
from flocking import Params, Pipeline, SafetyFilter, State, vehicles

from . import encounters, real_maps, safety_benchmark

__all__ = ["lattice_row", "main", "scenario_row", "with_backup", "zone_runs"]

ROOT = Path(__file__).resolve().parent.parent
BACKUPS = ("stop", "pair")
COLUMNS = [
    "scenario",
    "backup",
    "agents",
    "los_events",
    "min_separation",
    "incursions",
    "arrival_rate",
    "efficiency_mean",
    "extra_time_mean",
    "accel_max",
    "jerk_max",
    "fallbacks",
    "backups",
    "infeasible",
    "steps",
    "wall_s",
]


def with_backup(filt: SafetyFilter, backup: str) -> SafetyFilter:
    """A fresh filter with the options of `filt` and the barrier `backup`."""
    return filt.replace(backup=backup)


def scenario_row(name: str, backup: str) -> dict[str, Any]:
    """One encounter (:func:`evaluation.encounters.build`) flown with the barrier `backup`."""
    sc, _ = encounters.build(name)
    assert sc.pipeline.safety is not None
    filt = with_backup(sc.pipeline.safety, backup)
    sc = replace(sc, pipeline=replace(sc.pipeline, safety=filt))
    row = encounters.run_pavnav(sc, "on")
    row["backup"] = backup
    row["backups"] = float(filt.record.backups)
    row["steps"] = float(filt.record.steps)
    return row


def lattice_row(n: int, settle: int, backup: str) -> dict[str, Any]:
    """The PAV lattice of :mod:`evaluation.safety_benchmark` flown `settle` steps with the barrier `backup`:
    the filter's counts and the wall time per step."""
    params, terms, cruise, filt = safety_benchmark.setup_vehicle(vehicles.PAV)
    filt = with_backup(filt, backup)
    state = safety_benchmark.lattice(n, params, cruise)
    t = time.perf_counter()
    traj = flocking.simulate(state, params, steps=settle, pipeline=Pipeline(terms=terms, safety=filt))
    wall = time.perf_counter() - t
    rec = filt.record
    row: dict[str, Any] = dict.fromkeys(COLUMNS, float("nan"))
    q = traj.positions[-1]
    row.update(
        scenario=f"lattice-{n}",
        backup=backup,
        agents=float(n),
        fallbacks=float(rec.fallbacks),
        backups=float(rec.backups),
        infeasible=float(rec.infeasible_pairs),
        steps=float(rec.steps),
        wall_s=wall,
        min_separation=float(safety_benchmark.cKDTree(q).query(q, k=2)[0][:, 1].min()),
    )
    return row


def zone_runs(count: int, seed: int = 0) -> dict[str, dict[str, float]]:
    """`count` agents flown at random star-shaped zones (module docstring) with each barrier: per barrier
    the runs, those with fallbacks, those that entered the margin, the deepest entry (m) and the filter's
    backups."""
    rng = np.random.default_rng(seed)
    out = {
        b: {"runs": 0.0, "fallback_runs": 0.0, "entered": 0.0, "deepest": 0.0, "backups": 0.0}
        for b in BACKUPS
    }
    for _ in range(count):
        k = int(rng.integers(5, 12))
        angles = np.sort(rng.uniform(0.0, 2 * np.pi, k))
        ring = rng.uniform(8.0, 30.0, k)[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
        poly = shapely.Polygon(ring)
        if not poly.is_valid or poly.area < 1.0:
            continue
        margin, angle = rng.uniform(0.0, 5.0), rng.uniform(0.0, 2 * np.pi)
        speed, a_max, jerk = rng.uniform(1.0, 10.0), rng.uniform(1.0, 4.0), rng.uniform(1.0, 10.0)
        direction = np.array([np.cos(angle), np.sin(angle)])
        start = 80.0 * direction
        params = Params(
            max_accel=a_max,
            max_jerk=jerk * a_max,
            max_speed=2.0 * speed + 4.0 * a_max / jerk,
            c1=0.2,
            c2=0.5,
            sensor_range=1e4,
        )
        state = State([start], [-speed * direction], [-start])
        for backup in BACKUPS:
            filt = SafetyFilter(1.0, zones=[ring], zone_margin=margin, backup=backup)
            if filt.check(state, params).count:
                continue
            traj = flocking.simulate(state, params, steps=200, pipeline=Pipeline(safety=filt))
            points = traj.positions[:, 0]
            points = points[np.isfinite(points).all(axis=1)]
            clearance = float(shapely.distance(poly, shapely.points(points)).min()) - margin
            if shapely.contains(poly, shapely.points(points)).any():
                clearance = min(clearance, -margin)
            r = out[backup]
            r["runs"] += 1
            r["fallback_runs"] += float(filt.record.fallbacks > 0)
            r["entered"] += float(clearance < 0.0)
            r["deepest"] = max(r["deepest"], -clearance)
            r["backups"] += filt.record.backups
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.backup_compare", description=__doc__)
    parser.add_argument("--scenarios", nargs="*", default=None, help="encounters by name (default all)")
    parser.add_argument("--lattice", type=int, default=10_000, help="lattice size (0: none)")
    parser.add_argument("--settle", type=int, default=50, help="lattice steps")
    parser.add_argument("--zones", type=int, default=0, help="random star-shaped zone runs (0: none)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "backup_compare.csv")
    args = parser.parse_args(argv)
    names = encounters.scenario_names() if args.scenarios is None else args.scenarios
    available = real_maps.available()
    names = [n for n in names if n not in encounters.MAP_FAMILIES or encounters.MAP_FAMILIES[n] in available]
    print(f"load average at start: {os.getloadavg()} on {os.cpu_count()} cpus")
    rows = []
    for name in names:
        for backup in BACKUPS:
            rows.append(scenario_row(name, backup))
            print(f"  {name} {backup}: {rows[-1]['wall_s']:.1f} s", file=sys.stderr, flush=True)
    if args.lattice:
        for backup in BACKUPS:
            rows.append(lattice_row(args.lattice, args.settle, backup))
            print(f"  lattice {backup}: {rows[-1]['wall_s']:.1f} s", file=sys.stderr, flush=True)
    head = (
        f"{'scenario':<14}{'backup':<7}{'n':>6}{'LoS':>5}{'min sep':>9}{'incur':>6}{'arrived':>8}"
        f"{'flown/pl':>9}{'extra s':>9}{'acc max':>8}{'jerk max':>9}{'fallbk':>7}{'backup':>7}{'infeas':>7}"
        f"{'steps':>6}{'wall s':>8}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        print(
            f"{r['scenario']:<14}{r['backup']:<7}{r['agents']:>6.0f}{r['los_events']:>5.0f}"
            f"{r['min_separation']:>9.1f}{r['incursions']:>6.0f}{r['arrival_rate']:>8.2f}"
            f"{r['efficiency_mean']:>9.3f}{r['extra_time_mean']:>9.1f}{r['accel_max']:>8.2f}"
            f"{r['jerk_max']:>9.2f}{r['fallbacks']:>7.0f}{r['backups']:>7.0f}{r['infeasible']:>7.0f}"
            f"{r['steps']:>6.0f}{r['wall_s']:>8.1f}"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    if args.zones:
        print(
            f"{'backup':<7}{'runs':>6}{'with fallbacks':>16}{'entered margin':>16}{'deepest m':>10}"
            f"{'backups':>9}"
        )
        for backup, r in zone_runs(args.zones).items():
            print(
                f"{backup:<7}{r['runs']:>6.0f}{r['fallback_runs']:>16.0f}{r['entered']:>16.0f}"
                f"{max(r['deepest'], 0.0):>10.2f}{r['backups']:>9.0f}"
            )
    print(f"wrote {args.out}; load average at end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
