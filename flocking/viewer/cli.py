"""``pavnav view``: the live viewer from the command line (registered by :mod:`nfz.cli`).

``pavnav view [--scenario fig18|two-streams|encounter|random-traffic] [--agents N] [--seed S]
[--zones FILE --from LON,LAT --to LON,LAT] [--speed 1|10|max] [--paused] [--steps N] [--port P]
[--save RUN.npz] [--open]`` simulates a scenario live; ``pavnav view --trajectory RUN.npz`` replays a
saved run. Ctrl-C stops the server (and saves the run first with ``--save``).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..errors import InvalidParameterError
from ..vehicles import PAV

__all__ = ["FIG18", "RANDOM_TRAFFIC_DENSITY", "SCENARIOS", "add_parser", "build_scenario", "run"]

#: The command line's scenarios.
SCENARIOS = ("fig18", "two-streams", "encounter", "random-traffic")

#: Fig. 18 as ``figures/fig_scenarios.py`` flies it: 30 PAVs among 6 random zones, trips of at least
#: 800 m in a 1600 m square (report scale, stretched by the PAV's length scale), seed 3.
FIG18 = {"n": 30, "n_zones": 6, "extent": 1600.0 * PAV.length_scale, "min_trip": 800.0 * PAV.length_scale,
         "seed": 3}  # fmt: skip

#: ``--scenario random-traffic``: PAVs per square of :func:`~flocking.scenarios.random_traffic`'s default
#: side (1600 m at report scale, 34 km for the PAV); with more ``--agents`` the side grows as their square
#: root, keeping this density (the square holds about 3,900 PAVs 3 d apart at most, so 10,000 cannot fit).
RANDOM_TRAFFIC_DENSITY = 1000


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Add the ``view`` subcommand to `sub` (an argparse subparsers object)."""
    p = sub.add_parser("view", help="watch a simulation live in the browser, or replay a saved run")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--scenario", choices=SCENARIOS, default=None, help="simulate this scenario (fig18)")
    what.add_argument("--trajectory", metavar="RUN.npz", help="replay a run saved with --save")
    p.add_argument("--agents", type=int, metavar="N", help="number of PAVs (scenario default)")
    p.add_argument("--seed", type=int, default=None, help="seed of the random scenarios")
    p.add_argument("--zones", metavar="ZONES", help="fly random traffic among the zones of this file")
    p.add_argument("--from", dest="start", metavar="LON,LAT", help="with --zones: a corner of the area")
    p.add_argument("--to", dest="goal", metavar="LON,LAT", help="with --zones: the opposite corner")
    p.add_argument("--speed", default="1", choices=["1", "10", "max"], help="initial speed (1: real time)")
    p.add_argument("--paused", action="store_true", help="start paused")
    p.add_argument("--steps", type=int, help="simulate at most this many steps")
    p.add_argument("--port", type=int, default=0, help="port on 127.0.0.1 (default: a free one)")
    p.add_argument("--save", metavar="RUN.npz", help="save the live run (at its end and on Ctrl-C)")
    p.add_argument("--save-every", type=int, default=1, metavar="K", help="with --save: every K steps (1)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    return p


def _real_map(path: str, start: str, goal: str, n: int, seed: int) -> Any:
    """Random traffic among the zones of a file, in the rectangle spanned by two lon/lat corners (of a file
    that marks its zones ``ground_level``, only those: the PAVs fly low)."""
    import shapely
    from shapely.geometry import box

    import nfz
    from nfz.filters import filter_zones

    from .. import scenarios

    corners = []
    for flag, text in (("--from", start), ("--to", goal)):
        try:
            lon, lat = (float(v) for v in text.replace(" ", "").split(","))
        except ValueError:
            raise InvalidParameterError(f"{flag} must be LON,LAT in degrees, but found {text!r}.") from None
        if not (math.isfinite(lon) and math.isfinite(lat) and abs(lat) <= 90 and abs(lon) <= 360):
            raise InvalidParameterError(f"{flag} must be LON,LAT in degrees, but found {text!r}.")
        corners.append((lon, lat))
    frame = nfz.LocalFrame.between(*corners)
    (x0, y0), (x1, y1) = frame.forward(corners)
    area = box(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))
    if area.area <= 0:
        raise InvalidParameterError(f"--from {start!r} and --to {goal!r} must span an area, but found none.")
    kept = filter_zones(nfz.read_zones(path, invalid="repair"))
    if any("ground_level" in z.properties for z in kept):  # a PAV flying low: the zones down to the ground
        kept = tuple(z for z in kept if z.properties.get("ground_level"))
    zones = []
    for zone in kept:
        shape = frame.project(zone.geometry)
        if shape.intersects(area):
            zones.extend(getattr(shape, "geoms", [shape]))
    merged = shapely.make_valid(shapely.union_all(zones)) if zones else None
    parts = [] if merged is None else getattr(merged, "geoms", [merged])
    zones = [z for z in parts if z.geom_type == "Polygon" and z.area > 0]
    return scenarios.random_traffic(n, zones=zones, bounds=area.bounds, seed=seed)


def build_scenario(args: argparse.Namespace) -> Any:
    """The scenario the arguments ask for.

    Raises
    ------
    InvalidParameterError
        If an argument is out of range or the options do not fit together.
    """
    from .. import scenarios

    name = args.scenario or "fig18"
    agents = args.agents
    if agents is not None and agents < 1:
        raise InvalidParameterError(f"--agents must be at least 1, but found {agents}.")
    if args.zones is not None:
        if args.start is None or args.goal is None:
            raise InvalidParameterError(
                "--zones needs --from LON,LAT and --to LON,LAT: the corners of the area."
            )
        if name not in ("fig18", "random-traffic"):
            raise InvalidParameterError(f"--zones flies random traffic, but found --scenario {name}.")
        return _real_map(args.zones, args.start, args.goal, agents or FIG18["n"], args.seed or 0)
    if args.start is not None or args.goal is not None:
        raise InvalidParameterError("--from and --to need --zones FILE.")
    if name == "fig18":
        cfg = (
            FIG18
            | ({} if agents is None else {"n": agents})
            | ({} if args.seed is None else {"seed": args.seed})
        )
        n = cfg.pop("n")
        return scenarios.random_traffic(n, **cfg)
    if name == "random-traffic":
        n = agents or 30
        side = 1600.0 * PAV.length_scale * max(1.0, math.sqrt(n / RANDOM_TRAFFIC_DENSITY))
        return scenarios.random_traffic(n, extent=side, seed=args.seed or 0)
    if name == "two-streams":
        if agents is not None and (agents < 2 or agents % 2):
            raise InvalidParameterError(
                f"--agents must be even and at least 2 for two-streams (two equal streams), "
                f"but found {agents}."
            )
        return scenarios.two_streams(per_stream=(agents or 10) // 2, seed=args.seed or 0)
    if agents not in (None, 2):
        raise InvalidParameterError(f"--agents must be 2 for an encounter, but found {agents}.")
    if args.seed is not None:  # it was ignored silently
        raise InvalidParameterError(
            f"--seed is for the random scenarios, not an encounter, but found {args.seed}."
        )
    return scenarios.encounter(90.0)


def run(args: argparse.Namespace) -> int:
    """Run ``pavnav view``; returns the exit status (0 ok, 130 interrupted before the server started; bad
    input raises, and :mod:`nfz.cli` exits 2)."""
    try:
        return _run(args)
    except KeyboardInterrupt:  # Ctrl-C while the scenario is built: nothing flown, nothing to save
        print("pavnav view: interrupted", flush=True)
        return 130


def _run(args: argparse.Namespace) -> int:
    from . import serve
    from .server import _require

    _require()  # before building a scenario: say at once that the extra is missing
    if args.steps is not None and args.steps < 0:
        raise InvalidParameterError(f"--steps must be non-negative, but found {args.steps}.")
    if args.save_every < 1:
        raise InvalidParameterError(f"--save-every must be at least 1, but found {args.save_every}.")
    if not 0 <= args.port <= 65535:  # before building a scenario, which can take seconds
        raise InvalidParameterError(f"--port must be in [0, 65535], but found {args.port}.")
    if args.trajectory is not None:
        for flag, value in (("--agents", args.agents), ("--zones", args.zones), ("--save", args.save)):
            if value is not None:
                raise InvalidParameterError(f"{flag} is for a live run, not with --trajectory.")
        what: Any = args.trajectory
    else:
        if args.save is not None:
            from .files import _writable

            _writable(args.save)  # before building and flying: the run would be lost at its end
        print(f"pavnav view: building {args.scenario or 'fig18'} ...", flush=True)
        what = build_scenario(args)
    serve(
        what,
        port=args.port,
        speed=args.speed,
        paused=args.paused,
        steps=args.steps,
        save=args.save,
        record_every=args.save_every,
        open_browser=args.open,
        announce=lambda text: print(text, flush=True),
    )
    return 0
