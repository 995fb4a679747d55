"""Any vector format GDAL reads (GeoPackage, Shapefile, KML, FlatGeobuf, GML, ...) through pyogrio, the
optional ``gis`` extra; and zones from a geopandas GeoDataFrame, validated like every other reader's.

pyogrio is imported on the first call: ``import nfz`` works without it, and a read without it raises an
:class:`ImportError` naming the extra to install.
"""

from __future__ import annotations

import io
import logging
import math
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from .._geointerface import feature_records, is_feature_source, to_lonlat
from ..errors import InvalidTypeError
from ._common import ReadIssue, ZoneBuilder, ZoneFile

__all__ = ["OGR_FORMATS", "from_geodataframe", "read_ogr"]

_LOG = logging.getLogger("nfz")

#: The GDAL-read formats :func:`nfz.io.read_zones` names, and the suffixes that say them.
OGR_FORMATS: dict[str, tuple[str, ...]] = {
    "gpkg": (".gpkg",),
    "shapefile": (".shp", ".shz", ".shp.zip"),
    "kml": (".kml", ".kmz"),
    "flatgeobuf": (".fgb",),
    "ogr": (".gml", ".gdb", ".tab", ".mif", ".sqlite", ".gpx", ".fgb.zip"),
}
#: Attribute names read as the zone's name, first match first.
_NAME_FIELDS = ("name", "Name", "NAME", "designator", "identifier", "id")


def _import_pyogrio() -> Any:
    try:
        import pyogrio
    except ImportError as err:
        raise ImportError(
            "reading GeoPackage, Shapefile, KML, FlatGeobuf and other GDAL formats needs the optional "
            "`pyogrio` package: install it with `pip install pavnav[gis]`"
        ) from err
    return pyogrio


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, bytes):
        return value.hex()
    return value


def _areas(geom: BaseGeometry | None) -> Polygon | MultiPolygon | None:
    """The polygonal part of a geometry (a KML MultiGeometry is a collection), None when it has none."""
    if geom is None or geom.is_empty:
        return None
    if isinstance(geom, Polygon | MultiPolygon):
        return geom
    parts = [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon | MultiPolygon)]
    polys = [p for g in parts for p in getattr(g, "geoms", [g])]
    if not polys:
        return None
    return polys[0] if len(polys) == 1 else MultiPolygon(polys)


def _add_record(
    builder: ZoneBuilder,
    geom: BaseGeometry | None,
    name: str | None,
    props: dict[str, Any],
    *,
    where: str,
    feature: str,
) -> None:
    """One feature (a shapely geometry and its attributes) into ``builder``: its polygonal part as a zone
    with the :mod:`nfz.filters` keys added to its properties, or a ``not-an-area`` issue when it has none."""
    from .geojson import _normalise

    area = _areas(geom)
    if area is None:
        kind = "no geometry" if geom is None else f"geometry is {geom.geom_type}"
        builder.issues.append(ReadIssue("not-an-area", where, name, kind))
        return
    try:
        normalised = _normalise(props)
    except ValueError as err:
        raise builder.error(str(err), feature=feature) from err
    builder.add(area, name, normalised, where=where, feature=feature)


def _name(props: dict[str, Any]) -> str | None:
    for key in _NAME_FIELDS:
        value = props.get(key)
        if isinstance(value, str) and value.strip():
            return value.strip()
    return None


def _lonlat_transform(crs: str | None) -> Any:
    """A function reprojecting (n, 2) coordinates from ``crs`` to WGS84 lon/lat, None if already so."""
    if not crs:
        return None  # KML, or a Shapefile without .prj: read as lon/lat (the builder checks the range)
    from pyproj import CRS, Transformer

    src = CRS.from_user_input(crs)
    if src.equals(CRS.from_epsg(4326), ignore_axis_order=True):
        return None
    _LOG.info("reprojecting zones from %s to EPSG:4326", src.name)
    tr = Transformer.from_crs(src, "EPSG:4326", always_xy=True)
    return lambda xy: np.column_stack(tr.transform(xy[:, 0], xy[:, 1]))


def _layer_records(pyogrio: Any, source: Any, layer: Any) -> Iterator[tuple[Any, dict[str, Any], Any]]:
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "File /vsimem/.*non conformant", RuntimeWarning)
        meta, _, wkb, fields = pyogrio.raw.read(source, layer=layer, datetime_as_string=True)
    transform = _lonlat_transform(meta.get("crs"))
    names = list(meta.get("fields", []))
    geoms = shapely.from_wkb(wkb) if wkb is not None else [None] * (len(fields[0]) if fields else 0)
    for i, geom in enumerate(geoms):
        props = {str(n): _plain(col[i]) for n, col in zip(names, fields, strict=True)}
        if geom is not None and transform is not None:
            geom = shapely.transform(geom, transform, include_z=False)
        yield i, props, geom


def read_ogr(
    source: str | Path | bytes | IO[bytes], /, *, layer: str | int | None = None, invalid: str = "raise"
) -> ZoneFile:
    """Read zones from any vector file GDAL reads, with pyogrio (``pip install pavnav[gis]``).

    Parameters
    ----------
    source : str, Path, bytes or binary stream
        A GeoPackage, Shapefile (``.shp`` beside its ``.dbf``/``.prj``, or zipped), KML/KMZ, FlatGeobuf,
        GML, ... file, or its content.
    layer : str or int, optional
        One layer; by default every layer (a KML folder, a GeoPackage table) that has features.
    invalid : {"raise", "repair", "skip"}, default "raise"
        What to do with an invalid polygon (see :func:`nfz.io.read_openair`).

    Returns
    -------
    ZoneFile
        One zone per polygonal feature (a KML MultiGeometry's polygons make one zone), in WGS84 lon/lat
        (reprojected from the layer's CRS when it has another one), named by its ``name`` (or ``Name``,
        ``designator``, ``identifier``, ``id``) attribute, every attribute kept in ``properties`` with the
        :mod:`nfz.filters` keys added as for GeoJSON (``lower``/``upper`` strings, ``restriction`` from
        ``restriction``, ``type`` or ``class``).  Features that are not areas are ``"not-an-area"``
        issues.  ``format`` is ``"ogr:"`` and the GDAL driver's name, e.g. ``"ogr:GPKG"``.

    Raises
    ------
    ImportError
        If pyogrio is not installed, naming the ``gis`` extra.
    ZoneFileError
        For a file GDAL cannot open or read, a malformed attribute, or an invalid polygon under
        ``invalid="raise"`` (naming the layer and feature).
    """

    pyogrio = _import_pyogrio()
    path = str(source) if isinstance(source, str | Path) else getattr(source, "name", None)
    builder = ZoneBuilder(path, invalid)
    if hasattr(source, "read"):
        source = source.read()  # type: ignore[union-attr]
    data = io.BytesIO(source) if isinstance(source, bytes) else source
    try:
        with warnings.catch_warnings():  # GDAL's remark that a buffer has no file extension
            warnings.filterwarnings("ignore", "File /vsimem/.*non conformant", RuntimeWarning)
            layers = [layer] if layer is not None else [str(n) for n, _ in pyogrio.list_layers(data)]
            if isinstance(data, io.BytesIO):
                data.seek(0)
            driver = str(pyogrio.read_info(data, layer=layers[0]).get("driver") or "") if layers else ""
        for lay in layers:
            if isinstance(data, io.BytesIO):
                data.seek(0)
            where_layer = f"layer {lay!r} " if len(layers) > 1 else ""
            for i, props, geom in _layer_records(pyogrio, data, lay):
                name = _name(props)
                label = f"{where_layer}#{i}" + (f" {name!r}" if name else "")
                _add_record(builder, geom, name, props, where=f"{where_layer}feature #{i}", feature=label)
            if isinstance(data, io.BytesIO):
                data.seek(0)
    except pyogrio.errors.DataSourceError as err:
        raise builder.error(f"GDAL cannot read it: {err}") from err
    except (pyogrio.errors.DataLayerError, pyogrio.errors.FieldError, pyogrio.errors.GeometryError) as err:
        raise builder.error(f"GDAL cannot read a layer: {err}") from err
    _LOG.info("read %d zones from %s (%s)", len(builder.zones), path or "a buffer", driver)
    return builder.result(f"ogr:{driver}", {"driver": driver, "layers": layers})


def from_geodataframe(frame: Any, /, *, invalid: str = "raise") -> ZoneFile:
    """Zones from a geopandas GeoDataFrame (or any object whose ``__geo_interface__`` is a
    FeatureCollection), validated like a file's: reprojected to lon/lat when its ``crs`` is another, the
    attributes kept as properties with the :mod:`nfz.filters` keys added as for GeoJSON.

    Raises
    ------
    InvalidTypeError
        If ``frame`` is not a collection of features.
    ZoneFileError
        For a malformed attribute or an invalid polygon under ``invalid="raise"``, naming the row.
    """

    if not is_feature_source(frame):
        raise InvalidTypeError(
            f"`frame` must be a GeoDataFrame (a FeatureCollection's __geo_interface__), but found "
            f"{type(frame).__name__}."
        )
    builder = ZoneBuilder(None, invalid)
    for i, (geom, label, props) in enumerate(
        feature_records(to_lonlat(frame, "frame"), "frame", missing=True)
    ):
        name = props.get("name") if isinstance(props.get("name"), str) else None
        _add_record(builder, geom, name, props, where=f"row #{i}", feature=f"#{i} {label!r}")
    return builder.result("geodataframe")
