"""Zones from anything that speaks the ``__geo_interface__`` protocol as a collection of features: a
geopandas GeoDataFrame or GeoSeries, a Fiona collection, a FeatureCollection-like object (private; used
by :func:`nfz.as_zones` and :func:`nfz.plan_lonlat`).

geopandas is never imported here: a frame is recognised by its ``__geo_interface__`` and, for its
coordinate reference system, by its ``crs`` and ``to_crs``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import shapely.geometry
from shapely.geometry.base import BaseGeometry

from .errors import InvalidArgumentError, InvalidZoneError

__all__ = ["feature_records", "is_feature_source", "to_lonlat"]

_LOG = logging.getLogger("nfz")


def is_feature_source(obj: Any) -> bool:
    """True for an object whose ``__geo_interface__`` is a FeatureCollection (a GeoDataFrame, say)."""
    if isinstance(obj, BaseGeometry) or not hasattr(obj, "__geo_interface__"):
        return False
    try:
        kind = obj.__geo_interface__.get("type")
    except AttributeError:
        return False
    return kind == "FeatureCollection"


def _plain(value: Any) -> Any:
    """A property value with numpy scalars as Python ones and a missing (NaN) value as None."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def feature_records(
    obj: Any, argument: str, *, missing: bool = False
) -> Iterator[tuple[BaseGeometry | None, str, dict[str, Any]]]:
    """``(geometry, name, properties)`` of each feature of a feature source, named by its ``name``
    property when that is a non-empty string, else by its position (``"zones[3]"``); a feature without
    geometry gives ``None`` when ``missing`` is true.

    Raises
    ------
    InvalidZoneError
        For a feature without geometry (unless ``missing``), or whose geometry shapely cannot read,
        naming it.
    """
    features = obj.__geo_interface__.get("features") or []
    for i, feat in enumerate(features):
        props = {str(k): _plain(v) for k, v in (feat.get("properties") or {}).items()}
        name = props.get("name")
        label = name if isinstance(name, str) and name else f"{argument}[{i}]"
        geom = feat.get("geometry")
        if not geom and missing:
            yield None, label, props
            continue
        if not geom:
            raise InvalidZoneError(f"zone {label!r} (feature {i} of `{argument}`) has no geometry")
        try:
            shape = shapely.geometry.shape(geom)
        except (ValueError, TypeError, KeyError, AttributeError) as err:
            raise InvalidZoneError(
                f"zone {label!r} (feature {i} of `{argument}`) has a geometry shapely cannot read: {err}"
            ) from err
        yield shape, label, props


def to_lonlat(zones: Any, argument: str = "zones") -> Any:
    """A feature source with a coordinate reference system (a GeoDataFrame's ``crs``) reprojected to
    WGS84 lon/lat (EPSG:4326) when it is in another one; anything else as it is.

    Raises
    ------
    InvalidArgumentError
        If the frame's ``crs`` cannot be reprojected (it has ``crs`` but no ``to_crs``).
    """
    crs = getattr(zones, "crs", None)
    if crs is None or not is_feature_source(zones):
        return zones
    from pyproj import CRS

    if CRS.from_user_input(crs).equals(CRS.from_epsg(4326), ignore_axis_order=True):
        return zones
    if not hasattr(zones, "to_crs"):
        raise InvalidArgumentError(
            f"`{argument}` must be in lon/lat (EPSG:4326), but its crs is {CRS.from_user_input(crs).name!r}."
        )
    _LOG.info("reprojecting `%s` from %s to EPSG:4326", argument, CRS.from_user_input(crs).name)
    return zones.to_crs(4326)
