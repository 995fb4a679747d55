"""Zones from WKT text (one geometry per line) and from shapely geometries."""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import shapely
from shapely.errors import GEOSException
from shapely.geometry.base import BaseGeometry

from ..errors import InvalidTypeError
from ._common import ReadIssue, ZoneBuilder, ZoneFile, read_source

__all__ = ["from_shapely", "read_wkt"]


def read_wkt(source: str | Path, /, *, invalid: str = "raise", text: bool = False) -> ZoneFile:
    """Read zones from WKT, one ``POLYGON``/``MULTIPOLYGON`` per line, in lon/lat degrees.

    Blank lines and lines starting with ``#`` are skipped; zones are named ``"line n"``.  Other geometry
    types are listed as ``"not-an-area"`` issues.

    ``POLYGON Z``, ``POLYGON M``, ``POLYGON ZM`` (and the ``MULTIPOLYGON`` forms) are read as 2-D zones.
    M (a measure) is dropped; Z is never taken as a vertical limit but kept as ``z_range_m`` ``(min, max)``
    and, when every ring has one constant Z, ``z_values_m`` (the distinct values, sorted).

    Raises
    ------
    ZoneFileError
        For an unreadable file, a line that is not WKT (positions of mixed dimensions included), non-finite
        coordinates (Z too), or an invalid polygon under ``invalid="raise"`` (naming the line).

    Examples
    --------
    >>> zf = read_wkt("POLYGON ((0 0, 1 0, 1 1, 0 0))\\nLINESTRING (0 0, 1 1)", text=True)
    >>> len(zf), [i.kind for i in zf.issues]
    (1, ['not-an-area'])
    """
    builder = ZoneBuilder(None if text else str(source), invalid)
    content = read_source(source, text, builder)
    for number, raw in enumerate(content.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        try:
            with warnings.catch_warnings():  # NaN coordinates are reported by the builder, by line
                warnings.simplefilter("ignore", RuntimeWarning)
                geom = shapely.from_wkt(line)
        except (GEOSException, ValueError) as err:
            raise builder.error(f"not WKT: {err}", line=number) from err
        name = f"line {number}"
        if geom.geom_type not in ("Polygon", "MultiPolygon"):
            builder.issues.append(ReadIssue("not-an-area", name, name, f"geometry is {geom.geom_type}"))
            continue
        builder.add(geom, name, {}, where=name, line=number)
    return builder.result("wkt")


def from_shapely(
    geoms: BaseGeometry | Iterable[BaseGeometry],
    /,
    *,
    names: Sequence[str | None] | None = None,
    properties: Sequence[Mapping[str, Any]] | None = None,
    invalid: str = "raise",
) -> ZoneFile:
    """Zones from shapely Polygons/MultiPolygons in lon/lat, validated like the file readers.

    Geometries with Z or M are made 2-D as :func:`read_wkt` does (Z kept as ``z_range_m`` and, when
    constant per ring and the properties have no ``lower_m``/``upper_m``, ``z_values_m``).

    Examples
    --------
    >>> from shapely.geometry import Polygon
    >>> zf = from_shapely([Polygon([(0, 0), (2, 2), (2, 0), (0, 2)])], names=["bow"], invalid="repair")
    >>> zf.issues[0].kind, zf.issues[0].reason
    ('repaired', 'Self-intersection[1 1]')
    """
    items = [geoms] if isinstance(geoms, BaseGeometry) else list(geoms)
    builder = ZoneBuilder(None, invalid)
    for i, geom in enumerate(items):
        name = names[i] if names is not None else f"geometry {i}"
        props = dict(properties[i]) if properties is not None else {}
        if not isinstance(geom, BaseGeometry):
            raise InvalidTypeError(
                f"`geoms[{i}]` must be a shapely geometry, but found {type(geom).__name__}."
            )
        if geom.geom_type not in ("Polygon", "MultiPolygon"):
            builder.issues.append(
                ReadIssue("not-an-area", f"geometry {i}", name, f"geometry is {geom.geom_type}")
            )
            continue
        builder.add(geom, name, props, where=f"geometry {i}", feature=str(i))
    return builder.result("shapely")
