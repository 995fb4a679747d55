"""Reading published airspace: GeoJSON, OpenAir, ED-269 and WKT files, any vector format GDAL reads
(GeoPackage, Shapefile, KML, FlatGeobuf, ... with the optional ``gis`` extra), shapely objects and
GeoDataFrames, to zones in lon/lat degrees, validated, with a report of what was repaired, rejected or
not an area; and writing zones as GeoJSON and routes as GeoJSON, GPX or KML.

:func:`read_zones` picks the reader from the file's name or content.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO

from ..errors import InvalidArgumentError, ZoneFileError
from ._common import INVALID_POLICIES, ReadIssue, ZoneFile, parse_altitude
from .ed269 import read_ed269
from .export import EXPORT_FORMATS, ROUTE_GEOMETRIES, export_format, route_to_gpx, route_to_kml, write_route
from .geojson import read_geojson, route_to_geojson, write_geojson, zone_to_feature, zones_to_geojson
from .ogr import OGR_FORMATS, from_geodataframe, read_ogr
from .openair import read_openair
from .wkt import from_shapely, read_wkt

__all__ = [
    "EXPORT_FORMATS",
    "FORMATS",
    "INVALID_POLICIES",
    "OGR_FORMATS",
    "ROUTE_GEOMETRIES",
    "ReadIssue",
    "ZoneFile",
    "export_format",
    "from_geodataframe",
    "from_shapely",
    "guess_format",
    "parse_altitude",
    "read_ed269",
    "read_geojson",
    "read_ogr",
    "read_openair",
    "read_wkt",
    "read_zones",
    "route_to_geojson",
    "route_to_gpx",
    "route_to_kml",
    "write_geojson",
    "write_route",
    "zone_to_feature",
    "zones_to_geojson",
]

_LOG = logging.getLogger("nfz")
FORMATS = ("geojson", "openair", "ed269", "wkt", *OGR_FORMATS)
_READERS = {"geojson": read_geojson, "openair": read_openair, "ed269": read_ed269, "wkt": read_wkt}


def guess_format(path: str | Path, /) -> str:
    """The format of a zone file from its name (``.geojson``, ``.ed269.json``, ``.txt``/``.air``/
    ``.openair``, ``.wkt``) or else its first characters.

    Raises
    ------
    ZoneFileError
        If the file cannot be read or its format recognised.
    """
    p = Path(path)
    name = p.name.lower()
    for fmt, suffixes in OGR_FORMATS.items():
        if name.endswith(suffixes):
            return fmt
    if "ed269" in name or "ed-269" in name:
        return "ed269"
    if name.endswith(".geojson"):
        return "geojson"
    if name.endswith((".air", ".openair", ".openair.txt")):
        return "openair"
    if name.endswith(".wkt"):
        return "wkt"
    try:
        with p.open("rb") as f:
            magic = f.read(16)
        head = p.read_text(encoding="utf-8-sig", errors="replace")[:65536]
    except OSError as err:
        raise ZoneFileError(f"cannot read the file: {err.strerror}", path=str(path)) from err
    return _sniff(magic, head, lambda: p.read_text(encoding="utf-8-sig"), str(path))


def _sniff(magic: bytes, head: str, content: Callable[[], str], path: str | None) -> str:
    """The format from a file's first bytes and characters (``content`` gives the whole text)."""
    if magic.startswith((b"SQLite format 3", b"fgb")):
        return "gpkg" if magic.startswith(b"SQLite") else "flatgeobuf"
    stripped = head.lstrip()
    if stripped.startswith("<") and "<kml" in head[:4096]:
        return "kml"
    if stripped.startswith(("{", "[")):
        try:
            data = json.loads(content())
        except (ValueError, RecursionError):  # JSONDecodeError is a ValueError
            return "geojson"  # the reader reports the syntax error with its line
        if isinstance(data, dict) and data.get("type") in ("FeatureCollection", "Feature"):
            return "geojson"
        return "ed269"
    if stripped.upper().startswith(("POLYGON", "MULTIPOLYGON")):
        return "wkt"
    lines = [ln.strip().upper() for ln in head.splitlines()]
    if any(ln.startswith("AC ") for ln in lines):
        return "openair"
    raise ZoneFileError(f"cannot tell the format; name it as one of {list(FORMATS)}", path=path)


def read_zones(
    path: str | Path | IO[bytes], /, *, format: str | None = None, invalid: str = "raise"
) -> ZoneFile:
    """Read a zone file of any supported format (see :func:`guess_format`).

    Parameters
    ----------
    path : str, Path or binary stream
        A file, or a stream such as ``sys.stdin.buffer`` (its format guessed from its content).
    format : {"geojson", "openair", "ed269", "wkt", "gpkg", "shapefile", "kml", "flatgeobuf", "ogr"}, optional
        Guessed when not given.  The last five are read by GDAL through pyogrio (:func:`read_ogr`,
        ``pip install pavnav[gis]``).
    invalid : {"raise", "repair", "skip"}, default "raise"
        What to do with an invalid polygon.

    Raises
    ------
    ZoneFileError
        If the file is missing, unreadable, of unknown format or malformed (naming the line or feature).
    ImportError
        For a GDAL format without pyogrio installed, naming the ``gis`` extra.
    """
    if format is not None and format not in FORMATS:
        raise InvalidArgumentError(f"`format` must be one of {list(FORMATS)}, but found {format!r}.")
    if hasattr(path, "read"):
        return _read_stream(path, format, invalid)  # type: ignore[arg-type]
    hint = format or next(
        (f for f, ends in OGR_FORMATS.items() if Path(path).name.lower().endswith(ends)), None
    )
    if not Path(path).is_file() and not (hint in OGR_FORMATS and Path(path).is_dir()):  # a FileGDB folder
        raise ZoneFileError(
            "a directory, not a file" if Path(path).is_dir() else "no such file", path=str(path)
        )
    fmt = format or guess_format(path)
    t0 = time.perf_counter()
    if fmt in OGR_FORMATS:
        return read_ogr(path, invalid=invalid)
    try:
        zf = _READERS[fmt](path, invalid=invalid)
    except UnicodeDecodeError as err:
        raise ZoneFileError(f"not a text file: {err.reason}", path=str(path)) from err
    _LOG.info("read %d zones (%s) from %s in %.2f s", len(zf), fmt, path, time.perf_counter() - t0)
    return zf


def _read_stream(stream: IO[bytes], format: str | None, invalid: str) -> ZoneFile:
    """A zone file read from a stream: binary (GDAL) formats from its bytes, the others from its text."""
    name = getattr(stream, "name", None)
    where = name if isinstance(name, str) else "<stream>"
    data = stream.read()
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = None
    fmt = format or _sniff(raw[:16], raw[:65536].decode("utf-8", "replace"), lambda: text or "", where)
    if fmt == "openair" and text is None:  # as from a file: OpenAir names are often Latin-1
        text = raw.decode("utf-8-sig", errors="replace")
    if fmt in OGR_FORMATS:
        zf = read_ogr(raw, invalid=invalid)
    elif text is None:
        raise ZoneFileError(f"not a {fmt} text file (not UTF-8)", path=where)
    else:
        zf = _READERS[fmt](text, invalid=invalid, text=True)
    _LOG.info("read %d zones (%s) from %s", len(zf), fmt, where)
    return ZoneFile(zf.zones, zf.issues, zf.format, where, zf.metadata)
