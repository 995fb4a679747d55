"""ED-269 (EUROCAE UAS geographical zones) JSON to zones in lon/lat.

Each element of a feature's ``geometry`` list becomes one zone (they differ in vertical limits), with the
feature's ``restriction``, ``applicability`` and other attributes as properties.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from pyproj import Geod
from shapely.errors import GEOSException
from shapely.geometry import Polygon

from ..errors import InvalidArgumentError
from ._common import FormatError, ZoneBuilder, ZoneFile, float_or_nan, positions
from ._times import applicability_from_json
from .geojson import load_json

__all__ = ["read_ed269"]

_GEOD = Geod(ellps="WGS84")
_UNITS = {"M": 1.0, "FT": 0.3048}
_REFS = ("AGL", "AMSL")
#: The largest circle radius read (10,000 km, a quarter meridian): a larger "circle" is drawn around the
#: antipode, with no meaningful inside.
MAX_RADIUS_M = 1e7


def _circle(centre: Any, radius: float, n: int) -> Polygon:
    az = np.arange(n) * (360.0 / n)
    lon, lat, _ = _GEOD.fwd(
        np.full(n, float(centre[0])), np.full(n, float(centre[1])), az, np.full(n, radius)
    )
    lon = float(centre[0]) + (np.asarray(lon) - float(centre[0]) + 180.0) % 360.0 - 180.0  # no wrap at 180
    return Polygon(np.column_stack([lon, lat]))


def _number(value: Any, key: str) -> float:
    """A JSON number (or numeric string) as a float; raises FormatError naming ``key`` otherwise."""
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(float_or_nan(value)):
        raise FormatError(f"{key} must be a number, but found {value!r}")
    return float(value)


def _part(item: Any, n: int) -> tuple[Polygon, dict[str, Any]]:
    """One ED-269 geometry element as (polygon, vertical-limit properties); raises FormatError."""
    if not isinstance(item, dict):
        raise FormatError(f"geometry element must be an object, but found {item!r}")
    uom = str(item.get("uomDimensions", "M")).upper()
    if uom not in _UNITS:
        raise FormatError(
            f"uomDimensions must be one of {list(_UNITS)}, but found {item.get('uomDimensions')!r}"
        )
    props: dict[str, Any] = {"uomDimensions": uom}
    for which, key in (("lower", "lowerLimit"), ("upper", "upperLimit")):
        ref = str(item.get(f"{which}VerticalReference", "")).upper()
        if key not in item or ref not in _REFS:
            raise FormatError(f"{key} and {which}VerticalReference (one of {list(_REFS)}) are required")
        value = _number(item[key], key)
        props.update(
            {which: f"{item[key]} {uom} {ref}", f"{which}_m": value * _UNITS[uom], f"{which}_ref": ref}
        )
    if props["lower_ref"] == props["upper_ref"] and props["lower_m"] > props["upper_m"]:
        raise FormatError(f"lowerLimit {props['lower']!r} is above upperLimit {props['upper']!r}")
    hp = item.get("horizontalProjection")
    kind = hp.get("type") if isinstance(hp, dict) else None
    if kind == "Polygon":
        rings = hp.get("coordinates")
        if not isinstance(rings, list) or not rings:
            raise FormatError("Polygon horizontalProjection has no coordinates")
        arrays = [positions(r, "Polygon coordinates") for r in rings]
        if len({a.shape[1] for a in arrays}) > 1:
            raise FormatError("Polygon coordinates mix positions with and without an altitude")
        distinct = len(np.unique(arrays[0][:, :2], axis=0))
        if distinct < 3 and np.all(np.isfinite(arrays[0])):
            raise FormatError(f"a polygon ring has {distinct} distinct points, but needs at least 3")
        with warnings.catch_warnings():  # NaN coordinates are reported by the builder, by feature
            warnings.simplefilter("ignore", RuntimeWarning)
            return Polygon(arrays[0], arrays[1:]), props
    if kind == "Circle":
        centre, radius = hp.get("center"), _number(hp.get("radius"), "Circle radius") * _UNITS[uom]
        if not (0 < radius <= MAX_RADIUS_M):
            raise FormatError(f"Circle needs a positive radius (finite), but found {hp.get('radius')!r}")
        (position,) = positions([centre], "Circle center")
        lon, lat = float(position[0]), float(position[1])
        if not (math.isfinite(lon) and math.isfinite(lat) and abs(lat) <= 90):
            raise FormatError(
                f"Circle center must be a finite [lon, lat] with |lat| <= 90, but found {centre!r}"
            )
        props.update({"circle_center": [lon, lat], "circle_radius_m": radius})
        if len(position) > 2:
            if not math.isfinite(position[2]):
                raise FormatError(f"Circle center has a non-finite altitude: {centre!r}")
            props["z_range_m"] = (float(position[2]), float(position[2]))
        return _circle((lon, lat), radius, n), props
    raise FormatError(f"horizontalProjection type must be 'Polygon' or 'Circle', but found {kind!r}")


def read_ed269(
    source: str | Path, /, *, invalid: str = "raise", circle_vertices: int = 64, text: bool = False
) -> ZoneFile:
    """Read ED-269 UAS-zone JSON as zones in lon/lat degrees.

    Parameters
    ----------
    source : str or Path
        The file, or the JSON text when ``text`` is true.
    invalid : {"raise", "repair", "skip"}, default "raise"
        What to do with an invalid polygon (see :func:`nfz.io.read_openair`).
    circle_vertices : int, default 64
        Vertices of the geodesic polygon drawn for a ``Circle`` projection.
    text : bool, default False

    Returns
    -------
    ZoneFile
        One zone per element of each feature's ``geometry`` list, named ``identifier`` (with ``[k]`` when
        the feature has several), with properties: the feature's attributes (``identifier``, ``name``,
        ``type``, ``restriction``, ``reason``, ``message``, ...), ``applicability`` as a tuple of
        :class:`nfz.filters.Applicability` (empty when permanent), the :mod:`nfz.filters` limit keys
        (``uomDimensions`` ``M`` or ``FT`` converted to metres; the unit also applies to a circle's
        radius), and ``part``.

    Notes
    -----
    Positions (polygon vertices, a circle's ``center``) may carry an altitude as a third coordinate.  The
    zones are 2-D and their limits are ``lowerLimit``/``upperLimit`` only: the altitude is kept as
    ``z_range_m`` ``(min, max)``, never as a limit (``z_values_m`` is not set, since every ED-269 zone has
    limits).  Every position of a polygon must have the same number of coordinates, at least two.

    Raises
    ------
    ZoneFileError
        For an unreadable file, malformed JSON, a missing or malformed (or wrongly typed) feature,
        identifier, limit, unit, reference, projection (a radius up to 10,000 km), position or
        schedule (an unknown sun event), naming the feature; or an invalid polygon
        under ``invalid="raise"``.

    Examples
    --------
    >>> doc = '''{"features": [{"identifier": "Z1", "restriction": "PROHIBITED",
    ...   "applicability": [{"permanent": "YES"}], "geometry": [{"uomDimensions": "FT",
    ...   "lowerLimit": 0, "lowerVerticalReference": "AGL",
    ...   "upperLimit": 400, "upperVerticalReference": "AGL",
    ...   "horizontalProjection": {"type": "Circle", "center": [6.6, 46.5], "radius": 1000}}]}]}'''
    >>> z = read_ed269(doc, text=True).zones[0]
    >>> z.name, z.properties["restriction"], round(z.properties["circle_radius_m"], 1)
    ('Z1', 'PROHIBITED', 304.8)
    """
    if not isinstance(circle_vertices, int) or circle_vertices < 8:
        raise InvalidArgumentError(
            f"`circle_vertices` must be an integer >= 8, but found {circle_vertices!r}."
        )
    builder = ZoneBuilder(None if text else str(source), invalid)
    data = load_json(source, text, builder)
    features = data.get("features", data.get("UASZoneList")) if isinstance(data, dict) else data
    if not isinstance(features, list):
        raise builder.error("expected an ED-269 document with a 'features' (or 'UASZoneList') list")
    for i, feat in enumerate(features):
        ident = feat.get("identifier") if isinstance(feat, dict) else None
        label = f"#{i}" + (f" {ident!r}" if ident else "")
        try:
            if (
                not isinstance(feat, dict)
                or not isinstance(feat.get("geometry"), list)
                or not feat["geometry"]
            ):
                raise FormatError("a feature needs a non-empty 'geometry' list")
            if ident is not None and not isinstance(ident, str):
                raise FormatError(f"identifier (the zone's name) must be a string, but found {ident!r}")
            base = {k: v for k, v in feat.items() if k not in ("geometry", "applicability")}
            if "restriction" in base:
                if not isinstance(base["restriction"], str):
                    raise FormatError(f"restriction must be a string, but found {base['restriction']!r}")
                base["restriction"] = base["restriction"].upper()
            base["applicability"] = applicability_from_json(
                [] if feat.get("applicability") is None else feat["applicability"]
            )
            parts = [_part(item, circle_vertices) for item in feat["geometry"]]
        except (ValueError, TypeError, GEOSException) as err:  # GEOS: a hole that is not a ring
            raise builder.error(str(err), feature=label) from err
        many = len(parts) > 1
        for k, (poly, limits) in enumerate(parts):
            name = f"{ident}[{k}]" if many else ident
            props = {**base, **limits, "part": k}
            builder.add(poly, name, props, where=f"feature {label} geometry[{k}]", feature=label)
    meta = {k: v for k, v in data.items() if k != "features"} if isinstance(data, dict) else {}
    return builder.result("ed269", meta)
