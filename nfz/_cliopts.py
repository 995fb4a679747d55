"""The command line's interoperability options and habits (private to :mod:`nfz.cli`): ``--version``,
``-v``/``-q`` through the ``nfz`` logger, heights with units, ``-`` for standard input and output, the
route's export format, and seeded OMPL runs.

Errors are :class:`~nfz.InvalidArgumentError` naming the flag and the value; the command line reports
them with exit status 2.
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from importlib import metadata
from typing import IO, Any

from .errors import InvalidArgumentError
from .io import EXPORT_FORMATS, ROUTE_GEOMETRIES, export_format, write_route

__all__ = [
    "DEFAULT_ITERATIONS",
    "add_common_options",
    "add_options",
    "altitude_arg",
    "configure_logging",
    "ground_arg",
    "ompl_options",
    "version",
    "write_output",
    "zones_source",
]

#: The iteration budget of a seeded OMPL run when ``--iterations`` is not given.
DEFAULT_ITERATIONS = 2000
_FT = 0.3048
_REFS = {"AGL": "AGL", "AMSL": "AMSL", "MSL": "AMSL"}
_HEIGHT = re.compile(
    r"^(?:FL\s*(?P<fl>\d+(?:\.\d+)?)|(?P<v>[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:E[-+]?\d+)?)\s*(?P<unit>M|FT)?)"
    r"(?:\s*(?P<ref>AGL|AMSL|MSL))?$"
)


def version() -> str:
    """The installed ``pavnav`` distribution's version."""
    try:
        return metadata.version("pavnav")
    except metadata.PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def add_common_options(common: argparse.ArgumentParser) -> None:
    """Register ``-v``/``-q`` on the parent parser of the commands (before the commands are made)."""
    common.add_argument(
        "-v", "--verbose", action="count", default=0, help="say more on stderr (-vv: debugging detail)"
    )
    common.add_argument("-q", "--quiet", action="store_true", help="print errors only")


def add_options(parser: argparse.ArgumentParser, plan: Any) -> None:
    """Register ``--version`` on ``parser`` and the export and OMPL options of the ``plan`` command."""
    parser.add_argument("--version", action="version", version=f"pavnav {version()}")
    plan.add_argument(
        "--output-format",
        choices=EXPORT_FORMATS,
        help="format of -o (default: from its suffix, .geojson/.json, .gpx, .kml; GeoJSON for -)",
    )
    plan.add_argument(
        "--route-geometry",
        choices=ROUTE_GEOMETRIES,
        help="write the densified line, the turn points or both (default: line for GeoJSON, both for "
        "GPX and KML)",
    )
    plan.add_argument("--precision", type=int, metavar="N", help="decimals of the written coordinates (all)")
    plan.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="OMPL planners: seed their generators and stop after --iterations instead of a time, so "
        "that runs are reproducible",
    )
    plan.add_argument(
        "--iterations",
        type=int,
        metavar="K",
        help=f"OMPL planners: iteration budget ({DEFAULT_ITERATIONS} with --seed; --time-limit still "
        "caps it when given)",
    )


class _StderrHandler(logging.StreamHandler):  # type: ignore[type-arg]
    """Writes to whatever ``sys.stderr`` is when a record is emitted (pytest swaps it)."""

    @property  # type: ignore[override]
    def stream(self) -> IO[str]:
        return sys.stderr

    @stream.setter
    def stream(self, value: Any) -> None:
        pass


class _Formatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"pavnav: {record.levelname.lower()}: {record.getMessage()}"


def configure_logging(verbose: int, quiet: bool) -> None:
    """Show the ``nfz`` logger's records on stderr: warnings by default, info with ``-v``, debugging
    with ``-vv``, errors only with ``-q``.  Replaces the handler an earlier call added."""
    logger = logging.getLogger("nfz")
    for handler in [h for h in logger.handlers if isinstance(h, _StderrHandler)]:
        logger.removeHandler(handler)
    handler = _StderrHandler()
    handler.setFormatter(_Formatter())
    logger.addHandler(handler)
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logger.setLevel(level)


def _height(text: str, what: str, *, flight_levels: bool) -> tuple[float, str | None]:
    """One height with an optional unit (``m``, ``ft``; metres without) or a flight level, and the
    reference it names (``None`` when it names none)."""
    s = text.strip().upper()
    m = _HEIGHT.match(s)
    if not m or (m["fl"] and not flight_levels):
        example = (
            "120, 120m, 400ft or FL65, optionally followed by AGL or AMSL"
            if flight_levels
            else ("420, 420m or 1380ft")
        )
        raise InvalidArgumentError(f"{what} must be a height such as {example}, but found {text!r}.")
    ref = _REFS[m["ref"]] if m["ref"] else None
    if m["fl"]:
        if ref == "AGL":
            raise InvalidArgumentError(f"{what}: a flight level is not above ground, but found {text!r}.")
        return round(float(m["fl"]) * 100 * _FT, 6), "AMSL"  # as the zone readers take FL: AMSL
    value = float(m["v"])
    if value != value or abs(value) == float("inf"):
        raise InvalidArgumentError(f"{what} must be finite, but found {text!r}.")
    return (round(value * _FT, 6) if m["unit"] == "FT" else value), ref


def altitude_arg(
    text: str | None, ref: str | None
) -> tuple[float | tuple[float, float] | None, str, str | None]:
    """``--altitude`` (a height or LOW,HIGH, each with a unit or a flight level) and ``--altitude-ref``
    as ``(metres or (low, high), reference, the metres as text)``.

    A reference written in the value (``120m AMSL``; a flight level is AMSL) is the reference, and must
    agree with ``--altitude-ref`` when that is given; otherwise ``--altitude-ref``, by default AGL.

    Raises
    ------
    InvalidArgumentError
        For a malformed height, an unknown unit, references that disagree, a negative AGL height, or
        LOW above HIGH.
    """
    if text is None:
        return None, ref or "AGL", None
    parts = [_height(p, "--altitude", flight_levels=True) for p in text.split(",")]
    if len(parts) > 2:
        raise InvalidArgumentError(f"--altitude must be a height or LOW,HIGH, but found {text!r}.")
    named = {r for _, r in parts if r is not None}
    if len(named) > 1 or (ref is not None and named and named != {ref}):
        said = sorted(named | ({ref} if ref else set()))
        raise InvalidArgumentError(
            f"--altitude {text!r} (with --altitude-ref {ref}) names more than one reference: {said}."
            if ref
            else f"--altitude {text!r} names more than one reference: {said}."
        )
    resolved = named.pop() if named else (ref or "AGL")
    values = [v for v, _ in parts]
    if resolved == "AGL" and min(values) < 0:
        raise InvalidArgumentError(
            f"--altitude must be at or above the ground when AGL (non-negative), but found {text!r}."
        )
    if len(values) == 2 and values[1] < values[0]:
        raise InvalidArgumentError(f"--altitude must be LOW,HIGH with LOW <= HIGH, but found {text!r}.")
    band = values[0] if len(values) == 1 else (values[0], values[1])
    return band, resolved, ",".join(f"{v:g}" for v in values)


def ground_arg(text: str | None) -> float | tuple[float, float] | None:
    """``--ground``: the ground elevation AMSL, a height or MIN,MAX, in metres or with a unit.

    Raises
    ------
    InvalidArgumentError
        For a malformed height, a flight level, an AGL reference, or MIN above MAX.
    """
    if text is None:
        return None
    parts = [_height(p, "--ground", flight_levels=False) for p in text.split(",")]
    if len(parts) > 2 or any(r == "AGL" for _, r in parts):
        raise InvalidArgumentError(f"--ground must be metres AMSL, a height or MIN,MAX, but found {text!r}.")
    values = [v for v, _ in parts]
    if len(values) == 2 and values[1] < values[0]:
        raise InvalidArgumentError(f"--ground must be MIN,MAX with MIN <= MAX, but found {text!r}.")
    return values[0] if len(values) == 1 else (values[0], values[1])


def ompl_options(args: argparse.Namespace) -> dict[str, Any] | None:
    """The planner options of ``--time-limit``, ``--seed`` and ``--iterations``.

    Raises
    ------
    InvalidArgumentError
        For a seed or budget that is not positive, or ``--seed`` with ``ompl-prmstar``.
    """
    for flag, value in (("--seed", args.seed), ("--iterations", args.iterations)):
        if value is not None and value <= 0:
            raise InvalidArgumentError(f"{flag} must be a positive integer, but found {value!r}.")
    if not args.planner.startswith("ompl-"):
        if args.seed is not None or args.iterations is not None:
            logging.getLogger("nfz").warning(
                "--seed and --iterations apply to the OMPL planners only; %r is deterministic", args.planner
            )
        return None
    if args.planner == "ompl-prmstar" and (args.seed is not None or args.iterations is not None):
        raise InvalidArgumentError(
            "--seed and --iterations cannot make ompl-prmstar reproducible (OMPL's PRM* grows its roadmap "
            "in a second thread): use ompl-rrtstar, ompl-informedrrtstar or ompl-bitstar."
        )
    options: dict[str, Any] = {}
    if args.time_limit is not None or (args.seed is None and args.iterations is None):
        options["time_limit"] = 1.0 if args.time_limit is None else args.time_limit
    if args.seed is not None:
        options["seed"] = args.seed
        options["iterations"] = args.iterations or DEFAULT_ITERATIONS
    elif args.iterations is not None:
        options["iterations"] = args.iterations
    return options


def zones_source(path: str) -> Any:
    """``-`` is standard input (read as bytes, its format guessed from its content)."""
    return sys.stdin.buffer if path == "-" else path


def check_output(args: argparse.Namespace) -> str | None:
    """The export format of ``-o``, checked before planning (``None`` without ``-o``).

    Raises
    ------
    InvalidArgumentError
        For a suffix that names no format, or a bad ``--precision``.
    """
    if args.precision is not None and not 0 <= args.precision <= 15:
        raise InvalidArgumentError(f"--precision must be 0 to 15 decimals, but found {args.precision!r}.")
    if args.output is None:
        return None
    try:
        return export_format(args.output, format=args.output_format)
    except InvalidArgumentError:
        raise InvalidArgumentError(
            f"-o/--output {args.output!r} must end in .geojson, .json, .gpx or .kml, or give --output-format "
            f"{{{','.join(EXPORT_FORMATS)}}}."
        ) from None


def check_written(route: Any, fmt: str, geometry: str | None, precision: int | None) -> None:
    """Refuse to write coordinates that :func:`nfz.check_lonlat_route` would not pass against the
    obstacles near the route: the densified line rounded to ``precision`` decimals, and the turn points
    flown as geodesic legs when they are written.

    Raises
    ------
    InvalidArgumentError
        Naming ``--precision`` or ``--route-geometry`` and the zone entered.
    """
    import numpy as np

    from .geo import UnsafeRouteError, check_lonlat_route

    geometry = geometry or ("line" if fmt == "geojson" else "both")
    paths = [("line", route.waypoints)] + ([("turns", route.turns)] if geometry != "line" else [])
    for what, xy in paths:
        written = np.round(xy, precision) if precision is not None else xy
        try:
            check_lonlat_route(written, route.zones)
        except UnsafeRouteError as err:
            if precision is not None and what == "line":
                raise InvalidArgumentError(
                    f"--precision {precision} would write a route that enters zone {err.zone.label} by "
                    f"{err.depth:.1f} m: give more decimals."
                ) from None
            raise InvalidArgumentError(
                f"the turn points{'' if precision is None else f' at --precision {precision}'}, flown as "
                f"geodesic legs, enter zone {err.zone.label} by {err.depth:.1f} m: write --route-geometry "
                "line (or more decimals)."
            ) from None


def write_output(route: Any, args: argparse.Namespace, altitude: Any, properties: dict[str, Any]) -> str:
    """Write the route to ``-o`` (``-``: standard output) in its format, after :func:`check_written`;
    returns the format."""
    check_written(
        route, export_format(args.output, format=args.output_format), args.route_geometry, args.precision
    )
    return write_route(
        route,
        args.output,
        format=args.output_format,
        geometry=args.route_geometry,
        altitude=altitude if isinstance(altitude, float | int) else None,
        altitude_ref=args.altitude_ref,
        precision=args.precision,
        properties=properties,
    )
