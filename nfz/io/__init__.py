"""Reading published airspace: GeoJSON, OpenAir, ED-269 and WKT files (and shapely objects) to zones in
lon/lat degrees, validated, with a report of what was repaired, rejected or not an area; and writing zones
and routes as GeoJSON.

:func:`read_zones` picks the reader from the file's name or content.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import InvalidArgumentError, ZoneFileError
from ._common import INVALID_POLICIES, ReadIssue, ZoneFile, parse_altitude
from .ed269 import read_ed269
from .geojson import read_geojson, route_to_geojson, write_geojson, zones_to_geojson
from .openair import read_openair
from .wkt import from_shapely, read_wkt

__all__ = [
    "FORMATS",
    "INVALID_POLICIES",
    "ReadIssue",
    "ZoneFile",
    "from_shapely",
    "guess_format",
    "parse_altitude",
    "read_ed269",
    "read_geojson",
    "read_openair",
    "read_wkt",
    "read_zones",
    "route_to_geojson",
    "write_geojson",
    "zones_to_geojson",
]

FORMATS = ("geojson", "openair", "ed269", "wkt")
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
    if "ed269" in name or "ed-269" in name:
        return "ed269"
    if name.endswith(".geojson"):
        return "geojson"
    if name.endswith((".air", ".openair", ".openair.txt")):
        return "openair"
    if name.endswith(".wkt"):
        return "wkt"
    try:
        head = p.read_text(encoding="utf-8-sig", errors="replace")[:65536]
    except OSError as err:
        raise ZoneFileError(f"cannot read the file: {err.strerror}", path=str(path)) from err
    stripped = head.lstrip()
    if stripped.startswith(("{", "[")):
        try:
            data = json.loads(p.read_text(encoding="utf-8-sig"))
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
    raise ZoneFileError(f"cannot tell the format; name it as one of {list(FORMATS)}", path=str(path))


def read_zones(path: str | Path, /, *, format: str | None = None, invalid: str = "raise") -> ZoneFile:
    """Read a zone file of any supported format (see :func:`guess_format`).

    Parameters
    ----------
    path : str or Path
    format : {"geojson", "openair", "ed269", "wkt"}, optional
        Guessed when not given.
    invalid : {"raise", "repair", "skip"}, default "raise"
        What to do with an invalid polygon.

    Raises
    ------
    ZoneFileError
        If the file is missing, unreadable, of unknown format or malformed (naming the line or feature).
    """
    if format is not None and format not in _READERS:
        raise InvalidArgumentError(f"`format` must be one of {list(FORMATS)}, but found {format!r}.")
    if not Path(path).is_file():
        raise ZoneFileError(
            "a directory, not a file" if Path(path).is_dir() else "no such file", path=str(path)
        )
    fmt = format or guess_format(path)
    try:
        return _READERS[fmt](path, invalid=invalid)
    except UnicodeDecodeError as err:
        raise ZoneFileError(f"not a text file: {err.reason}", path=str(path)) from err
