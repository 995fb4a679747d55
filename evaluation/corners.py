"""How well a lone vehicle holds its route through a corner: ``python -m evaluation.corners``.

A lone vehicle of each preset (:data:`flocking.vehicles.PAV`, :data:`flocking.vehicles.SMALL_DRONE`,
with :func:`flocking.vehicles.physics`) flies at cruise along a leg of ``--legs`` turn radii
(``v^2 / c1``, the migration's pull) to a corner of each of ``--angles`` degrees and on along a leg
as long, with two route followers: ``migration`` (:class:`flocking.Migration`, which damps the whole
velocity) and ``following`` (:class:`flocking.RouteFollowing`, the scenarios' default with a vehicle).
It prints, per run: the peak cross-track error (distance to the route polyline, over the whole
flight), the time after the vehicle would pass the corner at cruise until it stays within ``--within``
metres of the route, the peak acceleration and jerk (finite differences of the recorded velocities,
:func:`flocking.metrics.comfort`) beside the preset's bounds, whether it arrived, and the process CPU
time and load average.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import time

import numpy as np

import flocking
from flocking import Routes, metrics, vehicles

#: The presets flown, by name.
VEHICLES = {"PAV": vehicles.PAV, "drone": vehicles.SMALL_DRONE}


def to_route(q: np.ndarray, route: np.ndarray) -> np.ndarray:
    """Distance of each point of `q` (t, 2) to the polyline `route` (m, 2)."""
    best = np.full(len(q), np.inf)
    for a, b in itertools.pairwise(route):
        ab = b - a
        t = np.clip(((q - a) @ ab) / (ab @ ab), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(q - (a + t[:, None] * ab), axis=1))
    return best


def corner(
    vehicle: vehicles.Vehicle, angle: float, *, follower: str, legs: float = 15.0, within: float = 20.0
) -> dict[str, float]:
    """Fly one corner of `angle` degrees with `follower` (``"migration"`` or ``"following"``) and return
    the metrics of the module docstring (``xtrack``, ``settle``, ``accel``, ``jerk``, ``arrived``)."""
    params, migration = vehicles.physics(vehicle, dt=min(0.25, vehicle.tau or 0.25))
    leg = legs * migration.cruise_speed**2 / migration.c1
    t = math.radians(angle)
    route = np.array([(-leg, 0.0), (0.0, 0.0), (leg * math.cos(t), leg * math.sin(t))])
    routes = Routes([route], capture_radius=10.0 * vehicle.length_scale)
    term = migration if follower == "migration" else routes.following(migration)
    steps = math.ceil(3.0 * 2.0 * leg / migration.cruise_speed / params.dt)
    traj = flocking.simulate(
        routes.start(speed=migration.cruise_speed),
        params,
        steps=steps,
        pipeline=routes.pipeline(terms=[term]),
    )
    q = traj.positions[:, 0]
    flown = np.isfinite(q[:, 0])
    gap = to_route(q[flown], route)
    far = traj.times[flown][gap >= within]
    passed = leg / migration.cruise_speed
    comfort = metrics.comfort(traj)
    return {
        "xtrack": float(gap.max()),
        "settle": float(far.max() - passed) if len(far) else -passed,
        "accel": float(np.nanmax(comfort.accel_max)),
        "jerk": float(np.nanmax(comfort.jerk_max)),
        "arrived": float(traj.all_arrived),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.corners", description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", nargs="*", choices=sorted(VEHICLES), default=["PAV", "drone"])
    parser.add_argument("--angles", type=float, nargs="*", default=[20.0, 45.0, 90.0, 135.0])
    parser.add_argument("--legs", type=float, default=15.0, help="leg length in turn radii (> 1)")
    parser.add_argument("--within", type=float, default=20.0, help="settling distance, m (> 0)")
    args = parser.parse_args(argv)
    if not args.legs > 1.0:
        parser.error(f"`--legs` must be more than 1, but found {args.legs}.")
    if not args.within > 0.0:
        parser.error(f"`--within` must be positive, but found {args.within}.")
    start = time.process_time()
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(f"{'vehicle':>7} {'angle':>5} {'follower':>9} {'xtrack m':>8} {'settle s':>8} {'accel':>5} "
          f"{'bound':>5} {'jerk':>5} {'bound':>5} arrived")  # fmt: skip
    for name in args.vehicles:
        vehicle = VEHICLES[name]
        for angle in args.angles:
            for follower in ("migration", "following"):
                m = corner(vehicle, angle, follower=follower, legs=args.legs, within=args.within)
                print(
                    f"{name:>7} {angle:>5g} {follower:>9} {m['xtrack']:>8.1f} {m['settle']:>8.1f} "
                    f"{m['accel']:>5.2f} {vehicle.max_accel:>5.2f} {m['jerk']:>5.2f} "
                    f"{vehicle.max_jerk:>5.2f} {bool(m['arrived'])}"
                )
    print(f"CPU {time.process_time() - start:.1f} s; load average now " + ", ".join(
        f"{x:.2f}" for x in os.getloadavg()))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
