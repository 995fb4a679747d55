"""GeoJSON (RFC 7946) zones in and out: FeatureCollections of Polygons and MultiPolygons in lon/lat, and
routes written as LineString features."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from shapely.errors import GEOSException
from shapely.geometry import MultiPolygon, Polygon, mapping

from ..zones import Zone
from ._common import (
    FormatError,
    ReadIssue,
    ZoneBuilder,
    ZoneFile,
    float_or_nan,
    parse_altitude,
    positions,
    read_source,
)
from ._times import applicability_from_json, applicability_to_json

if TYPE_CHECKING:
    from ..geo import GeoRoute

__all__ = ["read_geojson", "route_to_geojson", "write_geojson", "zone_to_feature", "zones_to_geojson"]

_WGS84 = {
    "urn:ogc:def:crs:OGC:1.3:CRS84",
    "urn:ogc:def:crs:OGC::CRS84",
    "EPSG:4326",
    "urn:ogc:def:crs:EPSG::4326",
}


#: The ``lower_ref``/``upper_ref`` values read (the first three mean above ground).
_REFS = frozenset({"AGL", "GND", "SFC", "AMSL", "MSL", "FL", "UNL"})


def load_json(source: str | Path, text: bool, builder: ZoneBuilder) -> Any:
    """Parse JSON, turning a syntax error (a truncated file, say) into a ZoneFileError with its line."""
    content = read_source(source, text, builder)
    try:
        return json.loads(content)
    except json.JSONDecodeError as err:
        raise builder.error(f"malformed JSON: {err.msg} (column {err.colno})", line=err.lineno) from err
    except RecursionError as err:
        raise builder.error("malformed JSON: nested too deeply") from err
    except ValueError as err:  # an integer of more digits than Python converts
        raise builder.error(f"malformed JSON: {err}") from err


def _normalise(props: dict[str, Any]) -> dict[str, Any]:
    """Add the :mod:`nfz.filters` keys from what the feature has (metres and refs, or raw strings)."""
    out = dict(props)
    for which in ("lower", "upper"):
        value, ref = out.get(f"{which}_m"), out.get(f"{which}_ref")
        if value is None and isinstance(out.get(which), str):
            try:
                value, ref = parse_altitude(out[which])
            except ValueError:  # a description such as "see NOTAM": the zone is kept without this limit
                value, ref = None, None
        if value is None:
            out.pop(f"{which}_m", None)
            out.pop(f"{which}_ref", None)
            continue
        if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(float_or_nan(value)):
            raise FormatError(f"{which}_m must be a number of metres, but found {value!r}")
        if ref is None:
            ref = "AMSL"
        if not isinstance(ref, str) or ref.upper() not in _REFS:
            raise FormatError(f"{which}_ref must be one of {sorted(_REFS)}, but found {ref!r}")
        out[f"{which}_m"] = float(value)
        out[f"{which}_ref"] = "AGL" if ref.upper() in ("GND", "SFC", "AGL") else "AMSL"  # FL, MSL, AMSL
    for key in ("restriction", "type", "class"):
        if out.get(key) is not None:
            if not isinstance(out[key], str):
                raise FormatError(f"{key} must be a string, but found {out[key]!r}")
            out["restriction"] = out[key].upper()
            break
    if isinstance(out.get("applicability"), str) and out["applicability"].lstrip().startswith("["):
        try:  # ED-269's JSON form as text: how a GeoPackage or Shapefile column holds it
            out["applicability"] = json.loads(out["applicability"])
        except ValueError as err:
            raise FormatError(f"applicability is not valid JSON: {err}") from None
    if isinstance(out.get("applicability"), list):
        out["applicability"] = applicability_from_json(out["applicability"])
    elif out.get("applicability") is not None:  # the filters would fail on it later, with a traceback
        raise FormatError(f"applicability must be a list, but found {out['applicability']!r}")
    return out


def _polygon(kind: str, coords: Any) -> Polygon | MultiPolygon:
    """A GeoJSON Polygon's or MultiPolygon's ``coordinates`` as a shapely geometry (with Z when the
    positions have it); raises FormatError for anything but lists of rings of numeric positions of one
    dimension, each ring with at least 3 distinct points."""
    polys = [coords] if kind == "Polygon" else coords
    if not isinstance(polys, list) or not polys:
        raise FormatError(f"expected a non-empty list, but found {coords!r}")
    parts, dims = [], set()
    for rings in polys:
        if not isinstance(rings, list) or not rings:
            raise FormatError(f"a polygon must be a non-empty list of rings, but found {rings!r}")
        arrays = [positions(r, "a ring") for r in rings]
        for a in arrays:
            dims.add(a.shape[1])
            few = len(np.unique(a[:, :2], axis=0))
            if few < 3 and np.all(np.isfinite(a)):
                raise FormatError(f"a polygon ring has {few} distinct points, but needs at least 3")
        parts.append(arrays)
    if len(dims) > 1:
        raise FormatError("it mixes positions with and without Z (2 and 3 or more coordinates)")
    with warnings.catch_warnings():  # NaN coordinates are reported by the builder, by feature
        warnings.simplefilter("ignore", RuntimeWarning)
        made = [Polygon(a[0], a[1:]) for a in parts]
    return made[0] if kind == "Polygon" else MultiPolygon(made)


def features_to_zones(data: Any, builder: ZoneBuilder) -> ZoneFile:
    if not isinstance(data, dict) or data.get("type") not in ("FeatureCollection", "Feature"):
        found = data.get("type") if isinstance(data, dict) else type(data).__name__
        raise builder.error(f"expected a GeoJSON FeatureCollection or Feature, but found {found!r}")
    crs = data.get("crs")
    if isinstance(crs, dict):  # the 2008 GeoJSON form {"type": "name", "properties": {"name": ...}}
        crs = crs["properties"].get("name", crs) if isinstance(crs.get("properties"), dict) else crs
    if crs is not None and (not isinstance(crs, str) or crs not in _WGS84):
        raise builder.error(f"coordinates must be WGS84 lon/lat (RFC 7946), but the file's crs is {crs!r}")
    features = [data] if data["type"] == "Feature" else data.get("features")
    if not isinstance(features, list):
        raise builder.error("the FeatureCollection has no 'features' list")
    for i, feat in enumerate(features):
        if not isinstance(feat, dict) or feat.get("type") != "Feature":
            raise builder.error("not a GeoJSON Feature", feature=f"#{i}")
        props = {} if feat.get("properties") is None else feat["properties"]
        if not isinstance(props, dict):
            raise builder.error(f"properties must be an object or null, but found {props!r}", feature=f"#{i}")
        name = props.get("name")
        label = f"#{i}" + (f" {name!r}" if name else "")
        geom = feat.get("geometry")
        kind = geom.get("type") if isinstance(geom, dict) else None
        if kind not in ("Polygon", "MultiPolygon"):
            builder.issues.append(ReadIssue("not-an-area", f"feature #{i}", name, f"geometry is {kind}"))
            continue
        if "coordinates" not in geom:  # shapely's shape() raised KeyError
            raise builder.error(f"the {kind} geometry has no 'coordinates'", feature=label)
        try:
            poly = _polygon(kind, geom["coordinates"])
        except (ValueError, GEOSException) as err:
            raise builder.error(f"malformed {kind} coordinates: {err}", feature=label) from err
        try:
            normalised = _normalise(props)
        except ValueError as err:  # a malformed ``applicability`` or limit property
            raise builder.error(str(err), feature=label) from err
        builder.add(poly, name, normalised, where=f"feature #{i}", feature=label)
    meta = {k: v for k, v in data.items() if k not in ("features", "type")}
    return builder.result("geojson", meta)


def read_geojson(source: str | Path, /, *, invalid: str = "raise", text: bool = False) -> ZoneFile:
    """Read a GeoJSON FeatureCollection (or one Feature) of Polygons/MultiPolygons as zones.

    Parameters
    ----------
    source : str or Path
        The file, or the JSON text when ``text`` is true.
    invalid : {"raise", "repair", "skip"}, default "raise"
        What to do with an invalid polygon (see :func:`nfz.io.read_openair`).
    text : bool, default False

    Returns
    -------
    ZoneFile
        One zone per Polygon/MultiPolygon feature, named by its ``name`` property, with every property
        kept and the :mod:`nfz.filters` keys added (from ``lower_m``/``lower_ref``... or parsed from
        ``lower``/``upper`` strings; ``restriction`` from ``restriction``, ``type`` or ``class``).  Features
        of other geometry types are listed as ``"not-an-area"`` issues.

    Notes
    -----
    Positions may carry a third coordinate (Z, RFC 7946's altitude) and more (ignored).  The zones are 2-D
    (lon/lat): Z is never taken as a vertical limit.  It is kept in the properties as ``z_range_m``
    ``(min, max)``, and as ``z_values_m`` (the distinct values, sorted) when each ring has one constant Z
    and the feature has no ``lower``/``upper`` limit, so that a flat zone drawn at an altitude keeps it.
    Every position of a geometry must have the same number of coordinates, at least two.

    Raises
    ------
    ZoneFileError
        For an unreadable file, malformed JSON (with its line), a document that is not GeoJSON, a non-WGS84
        ``crs``, bad or non-finite coordinates (positions of fewer than 2 or of mixed dimensions included),
        a ring with fewer than 3 distinct points, a property of the wrong type (a ``name`` or ``type`` that
        is not a string, a limit that is not a number or a reference that is not one of AGL, GND, SFC,
        AMSL, MSL, FL, UNL, a malformed ``applicability``), or an invalid polygon under
        ``invalid="raise"`` (naming the feature).

    Examples
    --------
    >>> doc = '{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"name": "A",'
    >>> doc += ' "upper": "400 ft AGL"}, "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 0],'
    >>> doc += ' [1, 1], [0, 0]]]}}]}'
    >>> z = read_geojson(doc, text=True).zones[0]
    >>> z.name, z.properties["upper_m"], z.properties["upper_ref"]
    ('A', 121.92, 'AGL')
    """
    builder = ZoneBuilder(None if text else str(source), invalid)
    return features_to_zones(load_json(source, text, builder), builder)


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, tuple) and value and type(value[0]).__name__ == "Applicability":
        return applicability_to_json(value)
    if isinstance(value, Mapping):
        return {str(k): _json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_value(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def zones_to_geojson(zones: Iterable[Zone], /) -> dict[str, Any]:
    """Zones in lon/lat as a GeoJSON FeatureCollection: ``name`` is the zone's name (a different ``name``
    property is kept as ``source_name``), every property is kept, infinite limits are written as ``null``
    and schedules in ED-269's ``applicability`` form."""
    return {"type": "FeatureCollection", "features": [zone_to_feature(z) for z in zones]}


def zone_to_feature(zone: Zone, /) -> dict[str, Any]:
    """One zone as a GeoJSON Feature (its ``__geo_interface__``): see :func:`zones_to_geojson`."""
    props = _json_value(dict(zone.properties))
    if props.get("name") not in (None, zone.name):
        props["source_name"] = props["name"]  # e.g. ED-269's "name" beside its "identifier"
    props["name"] = zone.name
    if not zone.properties.get("applicability"):
        props.pop("applicability", None)
    return {"type": "Feature", "properties": props, "geometry": mapping(zone.geometry)}


def route_to_geojson(
    route: GeoRoute,
    /,
    *,
    properties: Mapping[str, Any] | None = None,
    geometry: str = "line",
    altitude: float | None = None,
    altitude_ref: str = "AGL",
    precision: int | None = None,
) -> dict[str, Any]:
    """A lon/lat route as GeoJSON.

    Parameters
    ----------
    route : GeoRoute
    properties : mapping, optional
        Added to the route's properties: ``length_m`` (in the local metric frame), ``geodesic_length_m``
        (on WGS84), ``planner``, ``margin_m``, ``waypoints`` (the planner's turns, with the endpoints),
        ``points`` (after densifying) and, for a trip planned under a profile, ``profile``,
        ``authorised``, ``obstacles``, ``crossed`` and ``window`` (:func:`nfz.io.export.trip_record`).
    geometry : {"line", "turns", "both"}, default "line"
        ``"line"``: one Feature, a LineString of the densified route (:attr:`GeoRoute.waypoints`);
        ``"turns"``: one Feature, a LineString of the turn points only (:attr:`GeoRoute.turns`; the legs
        between them are straight in the planner's frame, which the densified line follows);
        ``"both"``: a FeatureCollection of the densified line and one Point Feature per turn (``turn``:
        its index).
    altitude : float, optional
        Metres, written as every position's third coordinate, with ``altitude_m`` and ``altitude_ref``
        in the properties.
    altitude_ref : {"AGL", "AMSL"}, default "AGL"
    precision : int, optional
        Decimals of the coordinates (7 is about a centimetre); all of them when not given.

    Raises
    ------
    InvalidArgumentError
        For a bad ``geometry``, ``altitude``, ``altitude_ref`` or ``precision``.
    """
    from .export import check_options, rounded, trip_record

    alt, precision = check_options(geometry, altitude, altitude_ref, precision)
    props = {
        "planner": route.planner,
        "length_m": round(route.length, 3),
        "geodesic_length_m": round(route.geodesic_length, 3),
        "margin_m": route.margin,
        "waypoints": len(route.metric.waypoints),
        "points": len(route.waypoints),
        **({} if alt is None else {"altitude_m": alt, "altitude_ref": altitude_ref}),
        **trip_record(route),  # profile, authorised, obstacles, crossed, window (planned with a profile)
        **_json_value(dict(properties or {})),
    }

    def coords(xy: Any) -> list[list[float]]:
        rows = rounded(xy, precision)
        return rows if alt is None else [[*row, alt] for row in rows]

    line = route.turns if geometry == "turns" else route.waypoints
    feature = {
        "type": "Feature",
        "properties": props,
        "geometry": {"type": "LineString", "coordinates": coords(line)},
    }
    if geometry != "both":
        return feature
    turns = [
        {"type": "Feature", "properties": {"turn": k}, "geometry": {"type": "Point", "coordinates": c}}
        for k, c in enumerate(coords(route.turns))
    ]
    return {"type": "FeatureCollection", "features": [feature, *turns]}


def write_geojson(obj: Mapping[str, Any], path: str | Path, /) -> None:
    """Write a GeoJSON mapping (from :func:`zones_to_geojson` or :func:`route_to_geojson`) to ``path``."""
    Path(path).write_text(json.dumps(obj, indent=1, allow_nan=False) + "\n", encoding="utf-8")
