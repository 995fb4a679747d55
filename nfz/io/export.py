"""Routes out: GeoJSON, GPX 1.1 and KML 2.2, with the densified line, the planner's turn points or both,
an optional altitude as the third coordinate, and a chosen number of decimals.

:func:`write_route` picks the format from the file's suffix (``.geojson``/``.json``, ``.gpx``, ``.kml``)
or takes it by name; ``"-"`` (or any object with ``write``) is a stream, for example standard output.

What the altitude means in each format: GeoJSON's third coordinate and GPX's ``<ele>`` are written as
the number given, and the reference (AGL or AMSL) is recorded beside it (the ``altitude_ref`` property,
the GPX ``<desc>``); KML says it itself, with ``<altitudeMode>`` ``relativeToGround`` (AGL) or
``absolute`` (AMSL).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any
from xml.sax.saxutils import escape

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidArgumentError

if TYPE_CHECKING:
    from ..geo import GeoRoute

__all__ = [
    "EXPORT_FORMATS",
    "ROUTE_GEOMETRIES",
    "export_format",
    "route_to_gpx",
    "route_to_kml",
    "trip_record",
    "write_route",
]

#: The formats :func:`write_route` writes.
EXPORT_FORMATS = ("geojson", "gpx", "kml")
#: What a route export holds: the densified line (the route as planned), the turn points, or both.
ROUTE_GEOMETRIES = ("line", "turns", "both")
_SUFFIXES = {".geojson": "geojson", ".json": "geojson", ".gpx": "gpx", ".kml": "kml"}
_REFS = ("AGL", "AMSL")
#: More decimals than a float64 degree holds would only print noise.
_MAX_PRECISION = 15


def export_format(path: str | Path, /, *, format: str | None = None) -> str:
    """The export format named by ``format``, or else guessed from the suffix of ``path``.

    ``"-"`` (standard output) is GeoJSON unless ``format`` says otherwise.

    Raises
    ------
    InvalidArgumentError
        For an unknown ``format``, or a suffix that names none of :data:`EXPORT_FORMATS`.

    Examples
    --------
    >>> export_format("trip.gpx"), export_format("-"), export_format("trip.txt", format="kml")
    ('gpx', 'geojson', 'kml')
    """
    if format is not None:
        if format not in EXPORT_FORMATS:
            raise InvalidArgumentError(
                f"`format` must be one of {list(EXPORT_FORMATS)}, but found {format!r}."
            )
        return format
    if str(path) == "-":
        return "geojson"
    suffix = Path(path).suffix.lower()
    if suffix not in _SUFFIXES:
        raise InvalidArgumentError(
            f"`path` must end in one of {sorted(_SUFFIXES)} (or name the format), but found {str(path)!r}."
        )
    return _SUFFIXES[suffix]


def check_options(
    geometry: str, altitude: Any, altitude_ref: str, precision: int | None
) -> tuple[float | None, int | None]:
    """The checked export options shared by every format (private): ``altitude`` as a float or None."""
    if geometry not in ROUTE_GEOMETRIES:
        raise InvalidArgumentError(
            f"`geometry` must be one of {list(ROUTE_GEOMETRIES)}, but found {geometry!r}."
        )
    if altitude_ref not in _REFS:
        raise InvalidArgumentError(
            f"`altitude_ref` must be one of {list(_REFS)}, but found {altitude_ref!r}."
        )
    if precision is not None and (
        not isinstance(precision, int) or isinstance(precision, bool) or not 0 <= precision <= _MAX_PRECISION
    ):
        raise InvalidArgumentError(
            f"`precision` must be an integer number of decimals in [0, {_MAX_PRECISION}], but found "
            f"{precision!r}."
        )
    if altitude is None:
        return None, precision
    if (
        isinstance(altitude, bool)
        or not isinstance(altitude, int | float | np.floating | np.integer)
        or not math.isfinite(altitude)
    ):
        raise InvalidArgumentError(f"`altitude` must be a finite number of metres, but found {altitude!r}.")
    return float(altitude), precision


def rounded(xy: NDArray[np.float64], precision: int | None) -> list[list[float]]:
    """Lon/lat rows as lists, rounded to ``precision`` decimals (private)."""
    rows = np.round(xy, precision) if precision is not None else xy
    return [[float(v) for v in row] for row in rows]


def trip_record(route: GeoRoute, /) -> dict[str, Any]:
    """What a trip planned under a profile (:func:`nfz.trips.plan_trip`) records beside the route:
    ``profile``, ``authorised``, ``obstacles`` (how many zones were), ``crossed`` (the zones met that
    were not obstacles: name, category, airspace_class, kind, and why passable: ``profile``,
    ``authorised`` or ``inactive``) and ``window`` (departure, arrival in ISO
    8601) when planned with one; empty for a route planned without a profile."""
    from ..semantics import describe

    info = route.info
    if "profile" not in info:
        return {}
    out: dict[str, Any] = {
        "profile": info["profile"],
        "authorised": list(info.get("authorised", ())),
        "obstacles": info.get("obstacles"),
    }
    if "crossed" in info:
        out["crossed"] = [
            {
                "name": z.name,
                "category": sem.category,
                "airspace_class": sem.airspace_class,
                "kind": sem.kind,
                "passable": why,
            }
            for z, why, sem in ((z, why, describe(z)) for z, why in info["crossed"])
        ]
    if "window" in info:
        out["window"] = [t.isoformat() for t in info["window"]]
    return out


def _description(route: GeoRoute, alt: float | None, altitude_ref: str) -> str:
    """The GPX ``<desc>`` and KML ``<description>``: planner, length, margin, altitude, profile,
    authorisations and the zones crossed under them."""
    text = f"{route.planner}, {route.length:.0f} m, margin {route.margin:g} m"
    text += "" if alt is None else f", altitude {alt:g} m {altitude_ref}"
    record = trip_record(route)
    if record:
        text += f", profile {record['profile']}"
        text += f", authorised {'; '.join(record['authorised'])}" if record["authorised"] else ""
        crossed = [
            f"{c['name'] or '?'} ({c['category']}, {c['passable']})" for c in record.get("crossed", [])
        ]
        text += f", crosses {'; '.join(crossed)}" if crossed else ""
        text += f", window {record['window'][0]} .. {record['window'][1]}" if "window" in record else ""
    return text


def _number(value: float, precision: int | None) -> str:
    return repr(float(value)) if precision is None else f"{value:.{precision}f}"


def _gpx_points(tag: str, xy: NDArray[np.float64], altitude: float | None, p: int | None, names: bool) -> str:
    out = []
    for k, (lon, lat) in enumerate(xy):
        inner = "" if altitude is None else f"<ele>{altitude!r}</ele>"
        inner += f"<name>turn {k}</name>" if names else ""
        out.append(f'   <{tag} lat="{_number(lat, p)}" lon="{_number(lon, p)}">{inner}</{tag}>')
    return "\n".join(out)


def route_to_gpx(
    route: GeoRoute,
    /,
    *,
    geometry: str = "both",
    altitude: float | None = None,
    altitude_ref: str = "AGL",
    precision: int | None = None,
    name: str = "pavnav route",
) -> str:
    """A lon/lat route as a GPX 1.1 document.

    Parameters
    ----------
    route : GeoRoute
    geometry : {"line", "turns", "both"}, default "both"
        ``"turns"`` writes a ``<rte>`` of the planner's turn points (:attr:`GeoRoute.turns`), ``"line"``
        a ``<trk>`` of the densified line (:attr:`GeoRoute.waypoints`), ``"both"`` both.
    altitude : float, optional
        Metres, written as every point's ``<ele>``; ``altitude_ref`` is said in the ``<desc>``.
    altitude_ref : {"AGL", "AMSL"}, default "AGL"
    precision : int, optional
        Decimals of the coordinates (7 is about a centimetre); all of them when not given.
    name : str, default "pavnav route"

    Returns
    -------
    str

    Raises
    ------
    InvalidArgumentError
        For a bad ``geometry``, ``altitude``, ``altitude_ref`` or ``precision``.
    """
    alt, precision = check_options(geometry, altitude, altitude_ref, precision)
    desc = _description(route, alt, altitude_ref)
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<gpx version="1.1" creator="pavnav" xmlns="http://www.topografix.com/GPX/1/1">',
        f" <metadata><name>{escape(name)}</name><desc>{escape(desc)}</desc></metadata>",
    ]
    if geometry in ("turns", "both"):
        parts += [
            f" <rte><name>{escape(name)}</name>",
            _gpx_points("rtept", route.turns, alt, precision, True),
        ]
        parts.append(" </rte>")
    if geometry in ("line", "both"):
        parts += [f" <trk><name>{escape(name)}</name>", "  <trkseg>"]
        parts += [_gpx_points("trkpt", route.waypoints, alt, precision, False), "  </trkseg>", " </trk>"]
    parts.append("</gpx>")
    return "\n".join(parts) + "\n"


def _kml_coordinates(xy: NDArray[np.float64], altitude: float | None, p: int | None) -> str:
    z = "" if altitude is None else f",{altitude!r}"
    return " ".join(f"{_number(lon, p)},{_number(lat, p)}{z}" for lon, lat in xy)


def route_to_kml(
    route: GeoRoute,
    /,
    *,
    geometry: str = "both",
    altitude: float | None = None,
    altitude_ref: str = "AGL",
    precision: int | None = None,
    name: str = "pavnav route",
) -> str:
    """A lon/lat route as a KML 2.2 document: a LineString Placemark of the densified line (``"line"``),
    Point Placemarks of the turn points (``"turns"``), or both.

    The parameters are those of :func:`route_to_gpx`; the altitude is each coordinate's third value, with
    ``<altitudeMode>`` ``relativeToGround`` for AGL and ``absolute`` for AMSL (``clampToGround`` without
    an altitude).

    Returns
    -------
    str

    Raises
    ------
    InvalidArgumentError
        For a bad ``geometry``, ``altitude``, ``altitude_ref`` or ``precision``.
    """
    alt, precision = check_options(geometry, altitude, altitude_ref, precision)
    mode = "clampToGround" if alt is None else ("relativeToGround" if altitude_ref == "AGL" else "absolute")
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<kml xmlns="http://www.opengis.net/kml/2.2">',
        f"<Document><name>{escape(name)}</name>",
    ]
    if geometry in ("line", "both"):
        desc = _description(route, alt, altitude_ref)
        parts.append(
            f" <Placemark><name>{escape(name)}</name><description>{escape(desc)}</description>"
            f"<LineString><tessellate>1</tessellate><altitudeMode>{mode}</altitudeMode>"
            f"<coordinates>{_kml_coordinates(route.waypoints, alt, precision)}</coordinates>"
            "</LineString></Placemark>"
        )
    if geometry in ("turns", "both"):
        for k, point in enumerate(route.turns):
            parts.append(
                f" <Placemark><name>turn {k}</name><Point><altitudeMode>{mode}</altitudeMode>"
                f"<coordinates>{_kml_coordinates(point[None], alt, precision)}</coordinates>"
                "</Point></Placemark>"
            )
    parts.append("</Document>\n</kml>")
    return "\n".join(parts) + "\n"


def write_route(
    route: GeoRoute,
    target: str | Path | IO[str],
    /,
    *,
    format: str | None = None,
    geometry: str | None = None,
    altitude: float | None = None,
    altitude_ref: str = "AGL",
    precision: int | None = None,
    properties: Mapping[str, Any] | None = None,
) -> str:
    """Write a lon/lat route as GeoJSON, GPX or KML to a file, to standard output (``"-"``) or to a text
    stream.

    Parameters
    ----------
    route : GeoRoute
    target : str, Path or text stream
    format : {"geojson", "gpx", "kml"}, optional
        Guessed from the suffix when not given (see :func:`export_format`).
    geometry : {"line", "turns", "both"}, optional
        Default ``"line"`` for GeoJSON (one LineString Feature, as :func:`nfz.io.route_to_geojson`),
        ``"both"`` for GPX and KML.
    altitude, altitude_ref, precision
        See :func:`route_to_gpx`.
    properties : mapping, optional
        Extra GeoJSON properties (ignored by GPX and KML).

    Returns
    -------
    str
        The format written.

    Raises
    ------
    InvalidArgumentError
        For a bad format, suffix or option.
    OSError
        If the file cannot be written.
    """
    from .geojson import route_to_geojson

    fmt = export_format(target if isinstance(target, str | Path) else "-", format=format)
    if fmt == "geojson":
        obj = route_to_geojson(
            route,
            properties=properties,
            geometry=geometry or "line",
            altitude=altitude,
            altitude_ref=altitude_ref,
            precision=precision,
        )
        text = json.dumps(obj, indent=1, allow_nan=False) + "\n"
    else:
        writer = route_to_gpx if fmt == "gpx" else route_to_kml
        text = writer(
            route,
            geometry=geometry or "both",
            altitude=altitude,
            altitude_ref=altitude_ref,
            precision=precision,
        )
    if isinstance(target, str | Path) and str(target) == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
    elif isinstance(target, str | Path):
        Path(target).write_text(text, encoding="utf-8")
    else:
        target.write(text)
    return fmt
