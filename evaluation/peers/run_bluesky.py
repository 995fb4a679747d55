"""Run BlueSky 1.1.1 (MVP conflict resolution) on encounter scenarios from a JSON file; write its figures.

Runs in BlueSky's own venv (see ``evaluation/encounters.py``), so it imports nothing from pavnav.
Usage: ``python run_bluesky.py scenarios.json out.json``.

Input: a list of scenarios ``{"name", "ref": [lat, lon], "routes": [[[x, y], ...], ...] (metres east and
north of ref), "speed": m/s, "protected_radius": m, "arrival_radius": m, "dt": s, "max_time": s,
"lookahead": s, "actype": str, "alone": bool}``, optionally with ``"method"`` (``RMETHH``'s argument,
default ``"BOTH"``: heading and speed; ``"HDG"``: heading only) and ``"bank"`` (every aircraft's bank limit
in degrees, BlueSky's ``BANK``; default the type's own). Each aircraft is created at its route's start, at
one altitude (100 ft) and the given speed, heading for its second waypoint; its further waypoints are added
with ``ADDWPT``. Conflict detection is on (``ASAS ON``, state-based), resolution ``RESO MVP`` in the
horizontal plane only (``RMETHH`` as given, ``RMETHV OFF``), protected zone radius ``ZONER`` = the given
protected radius and a tiny vertical half-height (``ZONEDH 1`` ft), so every pair at the common altitude is
checked in 2-D. ``alone`` also runs the scenario with ``ASAS OFF``: without conflict resolution BlueSky's
aircraft do not interact, so that run is every aircraft flying alone, the baseline of extra time. BlueSky
steps in fast time (``bs.sim.step()`` in a loop, detached: no network) until every aircraft is within
``arrival_radius`` of its destination (it is then deleted) or ``max_time``. Every run starts BlueSky in a
fresh process (:func:`run_fresh`), so no run depends on the ones before it.

Output: per scenario ``{"los_events", "los_pairs", "min_separation", "arrived", "times": [s or null],
"wall": s}``: a LoS event is the start of an interval in which a pair is closer than the protected
radius (BlueSky's own ``lospairs_unique``); ``min_separation`` is the smallest distance between two
aircraft over all steps, in the same local frame; ``times`` are the arrival times; ``speed_max`` and
``accel_max`` are the largest ground speed (m/s) and the largest change of ground velocity over one step
divided by the step (m/s^2) of any aircraft, to set beside the PAV's bounds.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor

R_EARTH = 6_371_000.0
NM = 1852.0
FT = 0.3048
KTS = NM / 3600.0
ALT_FT = 100.0


def to_latlon(ref, xy):
    """Local east/north metres around `ref` (equirectangular) to (lat, lon) degrees."""
    lat0, lon0 = ref
    lat = lat0 + math.degrees(xy[1] / R_EARTH)
    lon = lon0 + math.degrees(xy[0] / (R_EARTH * math.cos(math.radians(lat0))))
    return lat, lon


def to_xy(ref, lat, lon):
    """The inverse of :func:`to_latlon`, vectorised over numpy arrays."""
    import numpy as np

    lat0, lon0 = ref
    x = np.radians(np.asarray(lon) - lon0) * R_EARTH * math.cos(math.radians(lat0))
    y = np.radians(np.asarray(lat) - lat0) * R_EARTH
    return np.column_stack([x, y])


_INITIALISED = [False]


def _bluesky():
    import bluesky as bs

    if not _INITIALISED[0]:
        bs.init(mode="sim", detached=True)
        _INITIALISED[0] = True
    return bs


def run(scenario, *, resolution=True):
    """One BlueSky run of `scenario`, with MVP conflict resolution or with conflict detection off."""
    import numpy as np

    bs = _bluesky()
    bs.sim.reset()
    ref, speed = scenario["ref"], scenario["speed"]
    routes = scenario["routes"]
    indices = list(range(len(routes)))
    # the methods first: selecting one makes a new instance with BlueSky's default zone (5 NM, 1000 ft)
    method = scenario.get("method", "BOTH")
    commands = ["ASAS ON", "RESO MVP", f"RMETHH {method}", "RMETHV OFF"] if resolution else ["ASAS OFF"]
    commands += [
        f"DT {scenario['dt']}",
        f"ZONER {scenario['protected_radius'] / NM}",
        "ZONEDH 1",
        f"DTLOOK {scenario['lookahead']}",
    ]
    spd_kts = speed / KTS
    for i in indices:
        route = routes[i]
        lat, lon = to_latlon(ref, route[0])
        dx, dy = route[1][0] - route[0][0], route[1][1] - route[0][1]
        hdg = math.degrees(math.atan2(dx, dy)) % 360.0
        acid = f"AC{i}"
        commands.append(
            f"CRE {acid} {scenario['actype']} {lat:.8f} {lon:.8f} {hdg:.4f} {ALT_FT} {spd_kts:.4f}"
        )
        for point in route[1:]:
            wlat, wlon = to_latlon(ref, point)
            commands.append(f"ADDWPT {acid} {wlat:.8f} {wlon:.8f} {ALT_FT} {spd_kts:.4f}")
        commands.append(f"LNAV {acid} ON")
        if scenario.get("bank") is not None:
            commands.append(f"BANK {acid} {scenario['bank']:.4f}")
    for c in commands:
        bs.stack.stack(c)
    goals = {f"AC{i}": np.asarray(routes[i][-1], dtype=float) for i in indices}
    arrived = {}
    seen_los: set = set()
    active_los: set = set()
    los_events = 0
    min_sep = math.inf
    speed_max = accel_max = 0.0
    previous: dict = {}  # acid -> ground velocity (east, north) at the previous step
    radius = scenario["arrival_radius"]
    t0 = time.perf_counter()
    bs.sim.step()  # processes the stack: the aircraft exist from here on
    while bs.sim.simt < scenario["max_time"] and len(arrived) < len(indices):
        bs.sim.step()
        traf = bs.traf
        if traf.ntraf == 0:
            break
        xy = to_xy(ref, traf.lat, traf.lon)
        if traf.ntraf > 1:
            diff = xy[:, None, :] - xy[None, :, :]
            dist = np.hypot(diff[..., 0], diff[..., 1])
            np.fill_diagonal(dist, np.inf)
            min_sep = min(min_sep, float(dist.min()))
        velocity = np.column_stack([traf.gseast, traf.gsnorth])
        if traf.ntraf:
            speed_max = max(speed_max, float(np.hypot(velocity[:, 0], velocity[:, 1]).max()))
        dt = float(bs.sim.simdt)
        for k, acid in enumerate(traf.id):
            before = previous.get(acid)
            if before is not None:
                accel_max = max(accel_max, math.hypot(*(velocity[k] - before)) / dt)
        previous = {acid: velocity[k] for k, acid in enumerate(traf.id)}
        now = {frozenset(p) for p in traf.cd.lospairs_unique}
        los_events += len(now - active_los)
        seen_los |= now
        active_los = now
        done = []
        for k, acid in enumerate(traf.id):
            g = goals.get(acid)
            if g is not None and math.hypot(*(xy[k] - g)) <= radius:
                arrived[acid] = float(bs.sim.simt)
                done.append(acid)
        for acid in done:
            bs.stack.stack(f"DEL {acid}")
    times = [arrived.get(f"AC{i}") for i in indices]
    return {
        "los_events": los_events,
        "los_pairs": len(seen_los),
        "min_separation": None if math.isinf(min_sep) else min_sep,
        "arrived": len(arrived) / max(len(indices), 1),
        "times": times,
        "speed_max": speed_max,
        "accel_max": accel_max,
        "wall": time.perf_counter() - t0,
        "sim_time": float(bs.sim.simt),
    }


def run_fresh(scenario, *, resolution=True):
    """:func:`run` in a process of its own: BlueSky's timers keep their phase across ``bs.sim.reset()``
    (``Timer.reset`` carries the old countdown over), so in one process a run's conflict detection would
    depend on the runs before it."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        return pool.submit(run, scenario, resolution=resolution).result()


def main() -> int:
    scenarios = json.load(open(sys.argv[1]))
    out = {}
    for sc in scenarios:
        result = run_fresh(sc)
        if sc.get("alone"):
            alone = run_fresh(sc, resolution=False)["times"]
            extra = [
                t - a for t, a in zip(result["times"], alone, strict=True) if t is not None and a is not None
            ]
            result["alone_times"] = alone
            result["extra_time_mean"] = sum(extra) / len(extra) if extra else None
            result["extra_time_max"] = max(extra) if extra else None
        out[sc["name"]] = result
        print(
            f"bluesky done {sc['name']}: {result['los_events']} LoS, {result['wall']:.1f} s", file=sys.stderr
        )
    json.dump(out, open(sys.argv[2], "w"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
