"""Dense encounters at PAV scale, safety layer off and on, and BlueSky's MVP on the same scenarios.

Run ``python -m evaluation.encounters [--quick] [--no-bluesky] [--safety off on]`` from the repository
root; it prints one table and writes ``results/encounters.csv``.

Scenarios, all flying the PAV preset (:data:`flocking.vehicles.PAV`: 30 m/s cruise, 0.3 g, 50 m
protected radius, 150 m lattice, the right-hand rule of :mod:`flocking.tiebreak`):

- ``circle-N``: N = 8, 16, 32, 64 PAVs swapping with their antipodes on a circle
  (:func:`flocking.scenarios.circle_swap`, default radius);
- ``cross-90``, ``cross-45``: two files of 8 PAVs crossing at 90 and 45 degrees
  (:func:`flocking.scenarios.crossing_streams`);
- ``lake-geneva``, ``london``: Fig. 18-style random traffic (:func:`flocking.scenarios.random_traffic`,
  16 PAVs, trips of 10-40 km) among the ground-level zones of the real maps (read as in
  :mod:`evaluation.real_maps`), planning margin 300 m (about the PAV's turn radius at 0.3 g,
  ``v^2 / a = 306`` m) and zone repulsion within 200 m.

Safety ``off`` is the flocking pipeline with the preset's acceleration bound; ``on`` adds
``flocking.SafetyFilter`` (when this checkout has it) as the pipeline's safety stage. Each pavnav row also
uses the run of every PAV alone without the safety layer (:func:`flocking.metrics.alone`) for the extra
time. The metrics are those of :meth:`flocking.scenarios.Scenario.summary` (``save_every=1``, so
accelerations and jerks resolve single steps). BlueSky 1.1.1 runs in a venv of its own
(``evaluation/peers/bluesky/.venv``, created on demand) through ``evaluation/peers/run_bluesky.py`` on the
same routes and speeds, each run in a fresh process, in the variants of :data:`BLUESKY_VARIANTS` (see
:func:`bluesky_input`): MVP resolution in the horizontal plane, protected zone = the preset's radius,
conflict look-ahead 60 s (BlueSky's default, 300 s, is made for airliners at 5 NM), no zones (MVP does not
know them; the routes already avoid them).

Measured (2026-12-16, 17:24 UTC on 6c9b1ab, safety on, the route following of
:class:`flocking.RouteFollowing`, the lattice gains derived from the PAV's limits, the stop backup and the
far-pair list): every scenario arrives (rate 1.00) with 0 LoS, 0 incursions and 0 fallbacks (closest
50.6 m, circle-64), peak speed, acceleration and jerk within the preset's bounds (34.1 m/s, 2.94 m/s^2,
2.00 m/s^3; :func:`problems` finds nothing), the sensors never short of the reach the filter needs
(``short_range`` 0); the swaps resolve in 45-163 s extra (circle-8 to -64, flown/planned 1.04-1.13), the
crossings in 40 s (cross-90) and 4 s (cross-45). Safety off loses separation in every swap and in both
crossings. BlueSky's MVP (``mvp``): 9-74 LoS in circle-16 to -64, 0 elsewhere, resolving at up to 72 m/s
and 5.9 m/s^2; held to heading-only resolution and the PAV's bank limit (``mvp-pav``): 1-86 LoS in every
swap, 91-94 % arrived in circle-32 and -64.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import shapely

import flocking
import nfz
from flocking import Trajectory, scenarios
from flocking.scenarios import Scenario
from flocking.vehicles import PAV, Vehicle

from . import real_maps
from .planner_benchmark import ensure_venv

__all__ = [
    "BLUESKY_VARIANTS",
    "COLUMNS",
    "build",
    "main",
    "problems",
    "run_bluesky",
    "run_pavnav",
    "scenario_names",
]

ROOT = Path(__file__).resolve().parent.parent
BLUESKY_DIR = Path(__file__).resolve().parent / "peers" / "bluesky"
BLUESKY_VENV = BLUESKY_DIR / ".venv"
BLUESKY_PACKAGES = ["bluesky-simulator==1.1.1"]
LOOKAHEAD = 60.0  # s
G0 = 9.80665  # m/s^2
#: BlueSky's resolution variants (see :func:`bluesky_input`).
BLUESKY_VARIANTS = ("mvp", "mvp-pav")
MAP_MARGIN, MAP_REPULSION = 300.0, 200.0  # m
MAP_FAMILIES = {"lake-geneva": "real-lake-geneva", "london": "real-london"}

COLUMNS = [
    "scenario",
    "method",
    "agents",
    "los_events",
    "min_separation",
    "incursions",
    "arrival_rate",
    "efficiency_mean",
    "extra_time_mean",
    "speed_max",
    "accel_max",
    "jerk_max",
    "fallbacks",
    "infeasible",
    "short_range",
    "wall_s",
]


def scenario_names(quick: bool = False) -> list[str]:
    """The scenarios in table order (``quick``: the small ones)."""
    circles = ["circle-8", "circle-16"] if quick else ["circle-8", "circle-16", "circle-32", "circle-64"]
    maps = [] if quick else ["lake-geneva", "london"]
    return [*circles, "cross-90", "cross-45", *maps]


def _map(family: str) -> tuple[list[Any], tuple[float, float]]:
    """The ground-level zones of a real map in metres (LocalFrame at their centroid) and that centre
    as (lat, lon)."""
    file, _, _ = real_maps.MAPS[family]
    path = real_maps.data_dir() / file
    if not path.is_file():
        raise FileNotFoundError(f"real map {family!r} needs {path}, which is absent")
    lonlat = [z for z in nfz.read_zones(path, invalid="repair") if z.properties.get("ground_level")]
    lon, lat = shapely.union_all([z.geometry for z in lonlat]).centroid.coords[0]
    frame = nfz.LocalFrame(lon, lat)
    return [frame.project(z.geometry) for z in lonlat], (lat, lon)


def build(name: str, *, vehicle: Vehicle = PAV) -> tuple[Scenario, tuple[float, float]]:
    """The scenario `name` (see :func:`scenario_names`) and the (lat, lon) its metres are relative to."""
    ref = (46.5, 6.6)  # synthetic scenarios: anywhere, BlueSky only needs a tangent point
    if name.startswith("circle-"):
        sc = scenarios.circle_swap(int(name.split("-")[1]), vehicle=vehicle)
        return replace(sc, name=name), ref
    if name.startswith("cross-"):
        sc = scenarios.crossing_streams(8, angle=float(name.split("-")[1]), vehicle=vehicle)
        return replace(sc, name=name), ref
    family = MAP_FAMILIES.get(name)
    if family is None:
        raise ValueError(f"`name` must be one of {scenario_names()}, but found {name!r}")
    zones, ref = _map(family)
    bounds = shapely.union_all(zones).bounds
    sc = scenarios.random_traffic(
        16,
        zones=zones,
        bounds=bounds,
        margin=MAP_MARGIN,
        repulsion_range=MAP_REPULSION,
        min_trip=10_000.0,
        max_trip=40_000.0,
        seed=1,
        vehicle=vehicle,
    )
    return replace(sc, name=name), ref


def run_pavnav(sc: Scenario, safety: str, *, baseline: Trajectory | None = None) -> dict[str, Any]:
    """One table row of pavnav's run of `sc` with the safety layer ``"off"`` or ``"on"``.

    The extra time is against `baseline`, by default every PAV of `sc` flying alone without the safety
    layer (which finds its own neighbours, so with it :func:`flocking.metrics.alone` would not be alone).
    """
    base = sc
    layer = sc.pipeline.safety if safety == "on" else None  # the builders' default layer, or none
    if safety == "on" and layer is None:
        raise RuntimeError(f"scenario {sc.name!r} has no safety layer: run with --safety off")
    sc = replace(sc, pipeline=replace(sc.pipeline, safety=layer))
    if baseline is None:
        baseline = base.run(alone=True)
    t = time.perf_counter()
    traj = sc.run()
    wall = time.perf_counter() - t
    s = sc.summary(traj, baseline=baseline)
    row = {"scenario": sc.name, "method": f"pavnav safety {safety}", "wall_s": wall}
    for key in COLUMNS[2:-4]:
        row[key] = s.get(key, math.nan)
    row["speed_max"] = float(np.nanmax(np.linalg.norm(traj.velocities, axis=-1)))
    if layer is not None:
        row["fallbacks"] = float(layer.record.fallbacks)
        row["infeasible"] = float(layer.record.infeasible_pairs + layer.record.infeasible_zones)
        row["short_range"] = float(layer.record.short_range)
    else:
        row["fallbacks"] = row["infeasible"] = row["short_range"] = math.nan
    return row


#: Relative slack on the vehicle's bounds in :func:`problems` (the peaks are finite differences of floats).
BOUND_SLACK = 1e-9


def problems(row: dict[str, Any], vehicle: Vehicle = PAV) -> list[str]:
    """What is wrong with a pavnav row of :func:`run_pavnav` (empty when the run is sane): a peak speed,
    acceleration or jerk above `vehicle`'s bound (beyond :data:`BOUND_SLACK`), a PAV that did not arrive,
    and with the safety layer a loss of separation or a zone incursion. BlueSky's rows are not checked
    (its MVP variant flies beyond a PAV by design)."""
    if not str(row["method"]).startswith("pavnav"):
        return []
    out = []
    for key, bound in (
        ("speed_max", vehicle.max_speed),
        ("accel_max", vehicle.max_accel),
        ("jerk_max", vehicle.max_jerk),
    ):
        if not row[key] <= bound * (1.0 + BOUND_SLACK):  # NaN is a problem too
            out.append(f"{key} {row[key]:.4g} above the bound {bound:.4g}")
    if not row["arrival_rate"] == 1.0:
        out.append(f"arrival_rate {row['arrival_rate']:.3f}")
    if row["method"] == "pavnav safety on":
        if row["los_events"] != 0:
            out.append(f"{row['los_events']:.0f} LoS with the safety layer")
        if row["incursions"] > 0:  # NaN: no zones
            out.append(f"{row['incursions']:.0f} zone incursions with the safety layer")
    return out


def _bluesky_python() -> Path:
    """BlueSky's venv, created with its pinned package on first use; returns its python."""
    return ensure_venv(BLUESKY_VENV, BLUESKY_PACKAGES)


def bluesky_input(
    sc: Scenario, ref: tuple[float, float], *, actype: str = "EC35", variant: str = "mvp"
) -> dict[str, Any]:
    """The JSON scenario of ``run_bluesky.py`` for `sc`: its routes, cruise speed and radii.

    ``EC35`` (OpenAP's Eurocopter EC135 rotorcraft, up to 72 m/s) stands in for a PAV: BlueSky's
    fixed-wing types cannot fly at 30 m/s. `variant` is one of :data:`BLUESKY_VARIANTS`: ``"mvp"``
    resolves with heading and speed within the EC135's own limits; ``"mvp-pav"`` with heading only (the
    speed stays at cruise, below the PAV's ``max_speed``) and a bank limit of ``atan(max_accel / g)``
    (16.7 degrees for the PAV: its turns stay within ``max_accel``)."""
    if variant not in BLUESKY_VARIANTS:
        raise ValueError(f"`variant` must be one of {BLUESKY_VARIANTS}, but found {variant!r}")
    routes = [sc.routes.waypoints[k, : sc.routes.counts[k]].tolist() for k in range(len(sc.routes))]
    return {
        "name": sc.name,
        "ref": list(ref),
        "routes": routes,
        "speed": min(sc.migration.cruise_speed, sc.params.max_speed),
        "protected_radius": sc.protected_radius,
        "arrival_radius": sc.params.arrival_radius,
        "dt": sc.params.dt,
        "max_time": sc.steps_for() * sc.params.dt,
        "lookahead": LOOKAHEAD,
        "actype": actype,
        "alone": True,
        "method": "BOTH" if variant == "mvp" else "HDG",
        "bank": None if variant == "mvp" else math.degrees(math.atan(sc.params.max_accel / G0)),
    }


def run_bluesky(items: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """BlueSky's results on the JSON scenarios, from its own venv."""
    python = _bluesky_python()
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "scenarios.json", Path(tmp) / "out.json"
        src.write_text(json.dumps(items))
        subprocess.run([python, BLUESKY_DIR.parent / "run_bluesky.py", src, dst], check=True, cwd=tmp)
        return json.loads(dst.read_text())


def _bluesky_row(name: str, variant: str, agents: int, result: dict[str, Any]) -> dict[str, Any]:
    row = dict.fromkeys(COLUMNS, math.nan)
    row.update(
        scenario=name,
        method=f"bluesky {variant}",
        agents=float(agents),
        los_events=float(result["los_events"]),
        min_separation=math.nan if result["min_separation"] is None else result["min_separation"],
        arrival_rate=result["arrived"],
        extra_time_mean=math.nan if result.get("extra_time_mean") is None else result["extra_time_mean"],
        wall_s=result["wall"],
        speed_max=result.get("speed_max", math.nan),
        accel_max=result.get("accel_max", math.nan),
    )
    return row


def print_table(rows: list[dict[str, Any]]) -> None:
    head = (
        f"{'scenario':<13}{'method':<19}{'n':>4}{'LoS':>6}{'min sep':>9}{'incur':>6}{'arrived':>8}"
        f"{'flown/pl':>9}{'extra s':>9}{'spd max':>8}{'acc max':>8}{'jerk max':>9}{'fallbk':>7}{'infeas':>7}"
        f"{'short':>6}{'wall s':>8}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        print(
            f"{r['scenario']:<13}{r['method']:<19}{r['agents']:>4.0f}{r['los_events']:>6.0f}"
            f"{r['min_separation']:>9.1f}{r['incursions']:>6.0f}{r['arrival_rate']:>8.2f}"
            f"{r['efficiency_mean']:>9.3f}{r['extra_time_mean']:>9.1f}{r['speed_max']:>8.1f}{r['accel_max']:>8.2f}"
            f"{r['jerk_max']:>9.2f}{r['fallbacks']:>7.0f}{r['infeasible']:>7.0f}{r['short_range']:>6.0f}"
            f"{r['wall_s']:>8.1f}"
        )


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.encounters", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="the small scenarios only")
    parser.add_argument("--scenarios", nargs="*", help="a subset of the scenarios, by name")
    parser.add_argument("--safety", nargs="*", default=None, choices=["off", "on"])
    parser.add_argument("--no-bluesky", action="store_true", help="skip BlueSky")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "encounters.csv")
    args = parser.parse_args(argv)
    names = args.scenarios or scenario_names(args.quick)
    safety = args.safety or (["off", "on"] if hasattr(flocking, "SafetyFilter") else ["off"])
    missing = [n for n in names if n in MAP_FAMILIES and MAP_FAMILIES[n] not in real_maps.available()]
    if missing:
        print(f"skipping {missing}: their map files are absent from {real_maps.data_dir()}")
    names = [n for n in names if n not in missing]
    print(f"load average at start: {os.getloadavg()} on {os.cpu_count()} cpus; safety {safety}")
    print(f"vehicle {PAV}")
    rows, inputs = [], []
    for name in names:
        sc, ref = build(name)
        baseline = sc.run(alone=True)
        for mode in safety:
            rows.append(run_pavnav(sc, mode, baseline=baseline))
            print(f"  {name} safety {mode}: done in {rows[-1]['wall_s']:.1f} s", file=sys.stderr, flush=True)
        for variant in BLUESKY_VARIANTS:
            inputs.append((variant, {**bluesky_input(sc, ref, variant=variant), "name": f"{name}/{variant}"}))
    if not args.no_bluesky:
        results = run_bluesky([item for _, item in inputs])
        for variant, item in inputs:
            name = item["name"].rsplit("/", 1)[0]
            rows.append(_bluesky_row(name, variant, len(item["routes"]), results[item["name"]]))
    order = {n: k for k, n in enumerate(names)}
    rows.sort(key=lambda r: (order.get(r["scenario"], len(order)), r["method"]))
    print_table(rows)
    bad = [f"{r['scenario']} {r['method']}: {', '.join(p)}" for r in rows if (p := problems(r))]
    print("problems: " + ("; ".join(bad) if bad else f"none (every pavnav row within {PAV.name}'s bounds)"))
    write_csv(rows, args.out)
    print(f"wrote {args.out}; load average at end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
