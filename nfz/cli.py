"""The ``pavnav`` command line: plan a route on a published airspace file, or summarise the file.

``pavnav plan ZONES --from LON,LAT --to LON,LAT [--margin 150] [--planner visibility] [--altitude 120]
[--ground M|MIN,MAX] [--time 2026-12-12T17:00Z [--speed 15]] [--profile strict|drone-open|pav-atc]
[--authorised NAME ...] [--allow-outside] [-o route.geojson] [--plot route.png]`` and ``pavnav zones
ZONES`` (see :mod:`nfz.semantics` and :mod:`nfz.trips`).  Exit status: 0 ok, 2 bad arguments or
input, 1 no route (the reason is printed), including a planned route that fails the independent check of
:func:`nfz.geo.check_lonlat_route` (it is never written).
"""

from __future__ import annotations

import argparse
import collections
import math
import os
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from . import _cliopts
from ._climap import annotate_map
from ._clitrips import authorised_among, passable_zones, restriction_notes
from .errors import EndpointInZoneError, NFZError, NoPathError
from .filters import filter_zones
from .geo import GeoRoute, UnsafeRouteError, plan_lonlat
from .io import FORMATS, INVALID_POLICIES, ZoneFile, read_zones
from .planning import planners
from .semantics import PROFILES, authorised_zones, summarise
from .trips import DEFAULT_SPEED, allow_hint, check_coverage
from .zones import Zone

__all__ = ["main"]

#: The command line's names of :func:`nfz.plan_lonlat`'s endpoint arguments.
_FLAGS = {"start": "--from", "goal": "--to"}


class UsageError(Exception):
    """A bad argument value (exit status 2)."""


def _pair(text: str, what: str) -> tuple[float, float]:
    parts = text.replace(" ", "").split(",")
    try:
        a, b = (float(p) for p in parts)
    except ValueError:
        raise UsageError(f"{what} must be two numbers separated by a comma, but found {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise UsageError(f"{what} must be finite, but found {text!r}")
    return a, b


def _lonlat(text: str, what: str) -> tuple[float, float]:
    lon, lat = _pair(text, f"{what} (LON,LAT)")
    if abs(lat) > 90 or abs(lon) > 360:
        raise UsageError(f"{what} must be LON,LAT in degrees (|lat| <= 90), but found {text!r}")
    return lon, lat


def _when(text: str | None) -> datetime | None:
    if text is None:
        return None
    try:
        value = datetime.fromisoformat(text.strip().replace("Z", "+00:00").replace("z", "+00:00"))
    except ValueError:
        raise UsageError(f"--time must be ISO 8601 such as 2026-12-12T17:00Z, but found {text!r}") from None
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value


def _output(path: str | None, what: str) -> None:
    """Refuse, before planning, an output path that cannot be written (a directory, a missing folder, or
    for ``--plot`` an extension matplotlib cannot write: it would append ``.png`` to the name)."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{what} must be a file name, but {path!r} is a directory")
    if not p.parent.is_dir():
        raise UsageError(f"{what} {path!r}: the folder {str(p.parent)!r} does not exist")
    if not os.access(p.parent, os.W_OK):
        raise UsageError(f"{what} {path!r}: the folder {str(p.parent)!r} is not writable")
    if what == "--plot":
        from matplotlib.backend_bases import FigureCanvasBase

        kinds = FigureCanvasBase.get_supported_filetypes()
        if p.suffix.lower().lstrip(".") not in kinds:
            raise UsageError(
                f"--plot must name an image file ending in one of {sorted('.' + k for k in kinds)}, "
                f"but found {path!r}"
            )


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pavnav",
        description="Route drones and PAVs around no-fly zones from GeoJSON, OpenAir, ED-269 or WKT files.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "zones", metavar="ZONES", help="zone file (.geojson, OpenAir .txt/.air, ED-269 .json, .wkt)"
    )
    common.add_argument("--format", choices=FORMATS, help="the file's format (default: guessed)")
    common.add_argument(
        "--invalid",
        choices=INVALID_POLICIES,
        help="invalid (self-intersecting) zones: refuse the file, repair them, or leave them out "
        "(default: raise for plan, repair for zones)",
    )
    _cliopts.add_common_options(common)

    p = sub.add_parser("plan", parents=[common], help="plan a route; writes GeoJSON and a map if asked")
    p.add_argument("--from", dest="start", required=True, metavar="LON,LAT", help="start, degrees")
    p.add_argument("--to", dest="goal", required=True, metavar="LON,LAT", help="goal, degrees")
    p.add_argument("--margin", type=float, default=150.0, help="clearance from every zone, metres (150)")
    p.add_argument("--planner", default="visibility", choices=sorted(planners()), help="planner (visibility)")
    p.add_argument(
        "--altitude",
        metavar="M|LOW,HIGH",
        help="flight altitude or band: metres, or 120m, 400ft, FL65 (AGL unless --altitude-ref AMSL or the "
        "value says AMSL); zones whose floor-ceiling "
        "it cannot overlap are not obstacles (default: every zone is, at any altitude)",
    )
    p.add_argument("--altitude-ref", choices=["AGL", "AMSL"], help="reference of --altitude (AGL)")
    p.add_argument(
        "--ground",
        metavar="M|MIN,MAX",
        help="ground elevation in metres AMSL under the route (a range is safest); without it, a zone "
        "whose limits are on the other reference than --altitude is assumed to apply",
    )
    p.add_argument(
        "--time",
        metavar="ISO",
        help="departure, e.g. 2026-12-12T17:00Z (UTC if no zone): zones active at any moment of the "
        "flight (to the arrival at --speed) are obstacles (default: every zone, whatever its times)",
    )
    p.add_argument("--speed", type=float, default=DEFAULT_SPEED, help="cruise speed for --time, m/s (15)")
    p.add_argument(
        "--profile",
        choices=sorted(PROFILES),
        default="strict",
        help="which zone categories are obstacles: strict (all), drone-open (EU 2019/947 open "
        "category), pav-atc (with an ATC clearance: controlled airspace crossable) (strict)",
    )
    p.add_argument(
        "--authorised",
        action="append",
        default=[],
        metavar="NAME|ID|CATEGORY",
        help="a zone (by name or identifier) or a category the flight is authorised in; repeatable",
    )
    p.add_argument(
        "--allow-outside",
        action="store_true",
        help="plan even when an endpoint lies outside the zone file's coverage (a warning instead)",
    )
    p.add_argument(
        "--restrictions",
        metavar="T1,T2",
        help="only zones of these raw restriction types or categories (prohibited, danger, ...) are "
        "obstacles (default: all but NO_RESTRICTION)",
    )
    p.add_argument(
        "--region", type=float, metavar="KM", help="radius of the planning disk, km (default: auto)"
    )
    p.add_argument("--time-limit", type=float, help="seconds for the OMPL planners (1.0; none with --seed)")
    p.add_argument(
        "-o", "--output", metavar="ROUTE", help="write the route: .geojson, .gpx, .kml, or - for stdout"
    )
    p.add_argument("--plot", metavar="MAP.png", help="draw the zones and the route")
    _cliopts.add_options(parser, p)

    sub.add_parser(
        "zones", parents=[common], help="summarise a zone file: counts by type, invalid ones, bbox"
    )
    sub.add_parser("planners", help="list the planners")
    from flocking.viewer.cli import add_parser as add_view_parser

    add_view_parser(sub)
    from .cli_batch import add_parser as add_batch  # `pavnav batch`: many trips on one prepared airspace

    add_batch(sub, common)
    return parser


def _read(args: argparse.Namespace, default_invalid: str) -> ZoneFile:
    source = _cliopts.zones_source(args.zones)
    return read_zones(source, format=args.format, invalid=args.invalid or default_invalid)


def _cmd_zones(args: argparse.Namespace) -> int:
    zf = _read(args, "repair")
    bad = {i.index for i in zf.issues_of("repaired")}
    rows: dict[str, list[int]] = collections.defaultdict(lambda: [0, 0, 0])
    for k, z in enumerate(zf):
        row = rows[str(z.properties.get("restriction", "-"))]
        row[0] += 1
        row[1] += z.properties.get("lower_m") == 0.0 and z.properties.get("lower_ref") == "AGL"
        row[2] += k in bad
    print(f"{zf.path}: {zf.format}, {len(zf)} zones")
    width = max([11, *(len(k) for k in rows)])
    print(f"{'restriction':<{width}}  {'zones':>5}  {'from-ground':>11}  {'invalid':>7}")
    for key, (n, ground, invalid) in sorted(rows.items(), key=lambda kv: (-kv[1][0], kv[0])):
        print(f"{key:<{width}}  {n:>5}  {ground:>11}  {invalid:>7}")
    print(f"{'total':<{width}}  {len(zf):>5}  {sum(r[1] for r in rows.values()):>11}  {len(bad):>7}")
    if zf.bounds is not None:
        x0, y0, x1, y1 = zf.bounds
        print(f"bbox: lon {x0:.4f} .. {x1:.4f}, lat {y0:.4f} .. {y1:.4f}")
    print(f"{'category':<22}  {'zones':>5}  class / kind")
    for category, n, detail in summarise(zf):
        print(f"{category:<22}  {n:>5}  {detail}")
    for issue in zf.issues:
        print(f"  {issue}")
    return 0


def _notes(zf: ZoneFile) -> None:
    """One line per kind of read issue on stderr, naming the first few."""
    what = {
        "repaired": "invalid zones repaired",
        "rejected": "invalid zones left out",
        "not-an-area": "records that are not areas left out",
    }
    for kind, text in what.items():
        found = zf.issues_of(kind)
        if found:
            first = "; ".join(str(i) for i in found[:2])
            more = f"; and {len(found) - 2} more (`pavnav zones` lists them)" if len(found) > 2 else ""
            print(f"pavnav: note: {len(found)} {text}: {first}{more}", file=sys.stderr)


def _hint(zone: Zone | None, args: argparse.Namespace) -> str:
    if zone is None or args.ground is not None or args.altitude is None:
        return ""
    refs = {zone.properties.get("lower_ref"), zone.properties.get("upper_ref")}
    if refs - {args.altitude_ref, None}:
        lo, hi = zone.properties.get("lower", "?"), zone.properties.get("upper", "?")
        return (
            f" Its limits are {lo} - {hi}: without --ground the ground elevation is unknown, so it may apply "
            f"at {args.altitude} m {args.altitude_ref}; give --ground M or MIN,MAX in metres AMSL."
        )
    return ""


def _plot(path: str, route: GeoRoute, zones: Sequence[Zone], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import shapely

    w = route.waypoints
    pad = 0.2 * max(float(np.ptp(w[:, 0])), float(np.ptp(w[:, 1])), 0.02)
    bx0, bx1 = w[:, 0].min() - pad, w[:, 0].max() + pad
    by0, by1 = w[:, 1].min() - pad, w[:, 1].max() + pad
    aspect = 1.0 / math.cos(math.radians(float(route.frame.centre[1])))
    height = min(9.0, max(4.0, 8.0 * (by1 - by0) * aspect / (bx1 - bx0) + 1.3))
    fig, ax = plt.subplots(figsize=(9, height), dpi=110)
    lon0 = float(route.frame.centre[0])
    passable = passable_zones(route, zones)  # crossable under the profile, authorised or inactive
    grey = {"facecolor": "none", "edgecolor": "#7f7f7f", "lw": 0.6, "ls": ":"}
    for z in zones:
        for part in getattr(z.geometry, "geoms", [z.geometry]):
            xy = shapely.get_coordinates(part.exterior)
            xy[:, 0] = lon0 + (xy[:, 0] - lon0 + 180.0) % 360.0 - 180.0  # beside the (unwrapped) route
            red = {"facecolor": "#d62728", "alpha": 0.25, "edgecolor": "#a01010", "lw": 0.7}
            ax.fill(xy[:, 0], xy[:, 1], **(grey if id(z) in passable else red))
    if passable:
        ax.fill([], [], **grey, label=f"not obstacles ({route.info['profile']}, authorised, inactive)")
    ax.plot(w[[0, -1], 0], w[[0, -1], 1], ls="--", color="#777777", lw=1.0, label="straight line")
    ax.plot(w[:, 0], w[:, 1], color="#1f3fbf", lw=2.0, label=f"{route.planner}: {route.length / 1e3:.2f} km")
    ax.plot(*w[0], "o", color="#2ca02c", ms=8, label="start")
    ax.plot(*w[-1], "s", color="#111111", ms=7, label="goal")
    ax.set_xlim(bx0, bx1)
    ax.set_ylim(by0, by1)
    ax.set_aspect(aspect)
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    ax.set_title(title, fontsize=9)
    annotate_map(ax, route, zones)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _cmd_plan(args: argparse.Namespace) -> int:
    start, goal = _lonlat(args.start, "--from"), _lonlat(args.goal, "--to")
    altitude, args.altitude_ref, args.altitude = _cliopts.altitude_arg(args.altitude, args.altitude_ref)
    ground = _cliopts.ground_arg(args.ground)
    when = _when(args.time)
    restrictions = None if args.restrictions is None else [r for r in args.restrictions.split(",") if r]
    if restrictions == []:
        raise UsageError(f"--restrictions must name at least one type, but found {args.restrictions!r}")
    if not (math.isfinite(args.margin) and args.margin >= 0):
        raise UsageError(f"--margin must be a non-negative number of metres, but found {args.margin!r}")
    _output(args.output, "-o/--output")
    _output(args.plot, "--plot")
    _cliopts.check_output(args)
    for what, path in (("-o/--output", args.output), ("--plot", args.plot)):
        if path not in (None, "-") and Path(path).resolve() == Path(args.zones).resolve():
            raise UsageError(f"{what} {path!r} is the zone file itself: it would be overwritten")
    if args.region is not None and not args.region > 0:
        raise UsageError(f"--region must be a positive number of km, but found {args.region!r}")
    if args.region is not None:  # plan_lonlat would say it in metres, of a `region` the user did not type
        from pyproj import Geod

        half = Geod(ellps="WGS84").inv(start[0], start[1], goal[0], goal[1])[2] / 2e3
        if not args.region > half:
            raise UsageError(
                f"--region must be more than half the distance, {half:.1f} km, but found {args.region!r}"
            )
    if args.planner.startswith("ompl-") and args.time_limit is not None and not args.time_limit > 0:
        raise UsageError(f"--time-limit must be positive, but found {args.time_limit!r}")
    if not (math.isfinite(args.speed) and args.speed > 0):  # checked with or without --time
        raise UsageError(f"--speed must be a positive number of m/s, but found {args.speed!r}")
    t0 = time.perf_counter()
    zf = _read(args, "raise")
    if not args.quiet:
        _notes(zf)
    for text in check_coverage(
        {"--from": start, "--to": goal}, zf.bounds, allow_outside=args.allow_outside, flag="--allow-outside"
    ):
        if not args.quiet:  # -q: errors only
            print(f"pavnav: warning: {text}", file=sys.stderr)
    authorised_zones(zf, args.authorised, argument="--authorised")  # unknown names: exit 2, close matches
    notes = restriction_notes(zf.zones, restrictions, args.restrictions) if restrictions else []
    for note in [] if args.quiet else notes:
        print(f"pavnav: note: {note}", file=sys.stderr)
    zones = filter_zones(
        zf,
        altitude=altitude,
        altitude_ref=args.altitude_ref,
        ground=ground,
        restrictions=restrictions,
    )
    options = _cliopts.ompl_options(args)
    try:
        route = plan_lonlat(
            start,
            goal,
            zones,
            margin=args.margin,
            planner=args.planner,
            region=None if args.region is None else args.region * 1e3,
            options=options,
            profile=args.profile,
            authorised=authorised_among(zones, args.authorised),  # checked against the whole file above
            departure=when,
            speed=args.speed,
        )
    except EndpointInZoneError as err:
        flag = _FLAGS.get(err.endpoint or "")  # the shell's name of the argument
        text = str(err) if flag is None else f"{flag} {err.detail}"
        if isinstance(err.zone, Zone) and flag is not None:
            hint = allow_hint(getattr(err, "blocking", [err.zone]), args.profile, cli=True)
            text = f"{text.rstrip('.')}; to allow the trip {hint}."
        raise EndpointInZoneError(
            f"{text}{_hint(err.zone, args)}",
            zone=err.zone,
            endpoint=err.endpoint,
            reason=err.reason,
            detail=err.detail,
        ) from err
    elapsed = time.perf_counter() - t0
    summary = (
        f"{route.planner}: {route.length / 1e3:.2f} km (geodesic {route.geodesic_length / 1e3:.2f} km), "
        f"{len(route.metric)} waypoints, {route.info['obstacles']} obstacles of {len(zf)} zones "
        f"({len(route.zones)} near), margin {args.margin:g} m, {elapsed:.2f} s"
    )
    if args.output:
        props: dict[str, Any] = {
            "from": list(start),
            "to": list(goal),
            "zones_file": str(args.zones),
            "obstacles": route.info["obstacles"],  # after the profile and the flight window
            "obstacles_near": len(route.zones),
            "altitude_m": altitude,
            "altitude_ref": args.altitude_ref if altitude is not None else None,
            "ground_m": ground,
            "time": when.isoformat() if when else None,
            "profile": args.profile,
            "authorised": list(args.authorised),
        }
        try:
            _cliopts.write_output(route, args, altitude, props)
        except OSError as err:
            raise UsageError(f"-o/--output {args.output!r}: cannot write: {err.strerror or err}") from err
        summary += f" -> {'stdout' if args.output == '-' else args.output}"
    if args.plot:
        head = f"{Path(args.zones).name}, margin {args.margin:g} m" + (
            f", altitude {args.altitude} m {args.altitude_ref}" if altitude is not None else ""
        )
        _plot(args.plot, route, zones, f"{head}\n{summary.split(', margin')[0]}")
        summary += f", map {args.plot}"
    if not args.quiet:
        print(summary, file=sys.stderr if args.output == "-" else sys.stdout)
    return 0


def _merge_signed(argv: Sequence[str]) -> list[str]:
    """``--from -0.51,51.43``: argparse would take the value for an option; join it as ``--from=...``."""
    out: list[str] = []
    it = iter(argv)
    for token in it:
        if token in ("--from", "--to", "--altitude", "--ground"):
            value = next(it, None)
            out.append(token if value is None else f"{token}={value}")
        else:
            out.append(token)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 no route, 2 bad arguments or input)."""
    parser = _parser()
    args = parser.parse_args(_merge_signed(sys.argv[1:] if argv is None else argv))
    _cliopts.configure_logging(getattr(args, "verbose", 0), getattr(args, "quiet", False))
    try:
        if args.command == "planners":
            for name, description in planners().items():
                print(f"{name:<24} {description}")
            return 0
        if args.command == "view":
            from flocking.viewer.cli import run as view

            return view(args)
        if args.command == "batch":
            from .cli_batch import run

            return run(args)
        return _cmd_zones(args) if args.command == "zones" else _cmd_plan(args)
    except NoPathError as err:
        hint = ""
        if getattr(args, "altitude", "") is None:  # every zone was a wall at any height
            hint = "; --altitude (with --ground) leaves out the zones above or below the flight"
        print(f"pavnav: no route: {err}{hint}", file=sys.stderr)
        return 1
    except UnsafeRouteError as err:  # a defect caught by the second line of defence: nothing is written
        print(f"pavnav: error: no safe route: {err}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # `pavnav zones FILE | head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (UsageError, NFZError, ValueError, ImportError, OSError) as err:
        print(f"pavnav: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
