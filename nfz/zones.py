"""No-fly zones: validated polygonal obstacles, and their safety-margin inflation (§4.3 of the report)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

# The planning limits are documented here as ``nfz.zones.MAX_COORDINATE`` / ``MAX_QUAD_SEGS``.
from ._checks import MAX_COORDINATE as MAX_COORDINATE
from ._checks import MAX_QUAD_SEGS as MAX_QUAD_SEGS
from ._checks import check_margin, check_quad_segs
from ._geointerface import feature_records, is_feature_source
from .errors import InflationError, InvalidArgumentError, InvalidTypeError, InvalidZoneError
from .hull import graham_scan
from .predicates import orient2d

__all__ = ["Zone", "as_zones", "inflate"]


def _polygonal_parts(geom: BaseGeometry) -> list[Polygon]:
    if isinstance(geom, Polygon):
        return [geom] if not geom.is_empty else []
    if isinstance(geom, MultiPolygon):
        return [g for g in geom.geoms if not g.is_empty]
    if hasattr(geom, "geoms"):  # GeometryCollection from make_valid
        return [p for g in geom.geoms for p in _polygonal_parts(g)]
    return []


def _fill_holes(geom: BaseGeometry) -> Polygon | MultiPolygon:
    """The zone as an obstacle: holes do not make a zone passable, so only the shells remain."""
    shells = [Polygon(p.exterior) for p in _polygonal_parts(geom)]
    merged = shapely.union_all(shells) if len(shells) > 1 else (shells[0] if shells else Polygon())
    parts = _polygonal_parts(merged)
    if len(parts) == 1:
        return parts[0]
    return MultiPolygon(parts)


def _as_planar(geom: Any, label: str) -> BaseGeometry:
    """The one converter where zone geometry enters: a shapely geometry or an ``(n, 2)`` / ``(n, 3)``
    vertex array, as a two-dimensional shapely geometry.

    A third coordinate (GeoJSON's and WKT's altitude, ``POLYGON Z``) is not a planar coordinate: it is
    dropped here, before any other step, so that every later step sees ``(x, y)`` pairs only.
    """
    if isinstance(geom, BaseGeometry):
        return shapely.force_2d(geom) if shapely.has_z(geom) else geom
    try:
        coords = np.asarray(geom, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidZoneError(
            f"zone {label} must be a shapely Polygon/MultiPolygon or an (n, 2) or (n, 3) array of "
            f"vertices, but found {type(geom).__name__}"
        ) from err
    if coords.ndim != 2 or coords.shape[1] not in (2, 3):
        raise InvalidZoneError(
            f"zone {label} vertices must have shape (n, 2), or (n, 3) with altitudes, but found shape "
            f"{coords.shape}"
        )
    coords = coords[:, :2]
    if not np.all(np.isfinite(coords)):
        raise InvalidZoneError(f"zone {label} has non-finite vertex coordinates")
    distinct = len(np.unique(coords, axis=0))
    if distinct < 3:
        raise InvalidZoneError(f"zone {label} needs at least 3 distinct vertices, but found {distinct}")
    return Polygon(coords)


@dataclass(frozen=True, eq=False)
class Zone:
    """A no-fly zone: an open polygonal region that no route may enter.

    Parameters
    ----------
    geometry : shapely Polygon or MultiPolygon, or (n, 2) or (n, 3) array_like
        The zone's shape; an array is read as the vertices of one polygon's shell.  A third coordinate
        (an altitude, as in GeoJSON ``[lon, lat, alt]`` or WKT ``POLYGON Z``) is dropped: zones are
        planar, and their vertical limits belong in ``properties``.
    name : str, optional
        A label used in error messages and plots.
    repair : bool, default False
        Repair invalid geometry with :func:`shapely.make_valid` instead of raising.
    properties : mapping, optional
        Free-form metadata kept with the zone (for example the attributes of a GeoJSON feature).

    Attributes
    ----------
    geometry : shapely Polygon or MultiPolygon
        The validated two-dimensional shape with its holes filled: a hole does not make a zone passable.
    rings : tuple of (n_k, 2) float64 ndarray
        The counter-clockwise shells, without repeated closing vertex, used by the exact predicates.
    hull : (h, 2) float64 ndarray
        The convex hull of the zone's vertices, counter-clockwise (:func:`nfz.graham_scan`).

    Raises
    ------
    InvalidZoneError
        If the geometry is empty, non-polygonal, has non-finite coordinates, fewer than three distinct
        vertices, zero area, or is invalid (self-intersecting) and ``repair`` is false.

    Examples
    --------
    >>> z = Zone([(0, 0), (4, 0), (4, 3), (0, 3)], name="airfield")
    >>> z.area, z.hull.shape
    (12.0, (4, 2))
    >>> Zone([(0, 0), (2, 2), (2, 0), (0, 2)], name="bow-tie")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nfz.errors.InvalidZoneError: zone 'bow-tie' is invalid: Self-intersection[1 1]; pass repair=True ...
    """

    geometry: Polygon | MultiPolygon
    name: str | None = None
    repair: bool = field(default=False, repr=False)
    properties: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        label = self.label
        geom = self.geometry
        if isinstance(geom, Zone):
            geom = geom.geometry
        geom = _as_planar(geom, label)
        if not isinstance(geom, Polygon | MultiPolygon):
            raise InvalidZoneError(f"zone {label} must be polygonal, but found a {geom.geom_type}")
        if geom.is_empty:
            raise InvalidZoneError(f"zone {label} is empty")
        if not np.all(np.isfinite(shapely.get_coordinates(geom))):
            raise InvalidZoneError(f"zone {label} has non-finite vertex coordinates")
        if not geom.is_valid:
            reason = shapely.is_valid_reason(geom)
            if not self.repair:
                raise InvalidZoneError(f"zone {label} is invalid: {reason}; pass repair=True to repair it")
            geom = shapely.make_valid(geom)
        filled = _fill_holes(geom)
        if filled.is_empty or filled.area <= 0.0:
            raise InvalidZoneError(f"zone {label} has zero area")
        object.__setattr__(self, "geometry", shapely.normalize(shapely.remove_repeated_points(filled)))
        object.__setattr__(self, "properties", dict(self.properties))

    @property
    def label(self) -> str:
        """The zone's name quoted, or a description of it when unnamed."""
        return repr(self.name) if self.name is not None else "(unnamed)"

    @cached_property
    def rings(self) -> tuple[NDArray[np.float64], ...]:
        out = []
        for poly in _polygonal_parts(self.geometry):
            ring = np.asarray(poly.exterior.coords, dtype=np.float64)[:-1]
            # Orientation decided exactly (GEOS's is_ccw overflows near 1e300): the lowest, then leftmost
            # vertex of a valid ring is strictly convex, so its turn is the ring's orientation.
            k = int(np.lexsort((ring[:, 0], ring[:, 1]))[0])
            if orient2d(ring[k - 1], ring[k], ring[(k + 1) % len(ring)]) < 0:
                ring = ring[::-1].copy()
            out.append(ring)
        return tuple(out)

    @cached_property
    def vertices(self) -> NDArray[np.float64]:
        """All shell vertices, (n, 2)."""
        return np.concatenate(self.rings)

    @cached_property
    def hull(self) -> NDArray[np.float64]:
        return graham_scan(self.vertices)

    @property
    def area(self) -> float:
        return float(self.geometry.area)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(minx, miny, maxx, maxy)``."""
        return tuple(self.geometry.bounds)  # type: ignore[return-value]

    @cached_property
    def is_convex(self) -> bool:
        """True when the zone is a single polygon equal to its convex hull."""
        return len(self.rings) == 1 and bool(
            shapely.equals(self.geometry, Polygon(self.hull)) and len(self.rings[0]) >= len(self.hull)
        )

    def inflate(self, margin: float, /, *, quad_segs: int = 8) -> Zone:
        """This zone grown by a safety margin: see :func:`inflate`."""
        return inflate(self, margin, quad_segs=quad_segs)

    @property
    def __geo_interface__(self) -> dict[str, Any]:
        """The zone as a GeoJSON Feature: its geometry, its properties made JSON-safe and its ``name``
        (:func:`nfz.io.zones_to_geojson`), so ``shapely.geometry.shape(zone)`` and geopandas'
        ``GeoDataFrame.from_features(zones)`` read it.

        Examples
        --------
        >>> import shapely.geometry
        >>> z = Zone([(0, 0), (1, 0), (1, 1)], name="a", properties={"upper_m": 120.0})
        >>> z.__geo_interface__["properties"], shapely.geometry.shape(z).equals(z.geometry)
        ({'upper_m': 120.0, 'name': 'a'}, True)
        """
        from .io.geojson import zone_to_feature

        return zone_to_feature(self)


#: The inflation's allowance for rounding, in units of the zone's coordinate magnitude (64 ulps) ...
_COORD_SLACK = 64 * 2.0**-52
#: ... may be at most this fraction of the margin: a smaller margin cannot be represented faithfully.
_MAX_SLACK_RATIO = 1e-3


def inflate(zone: Zone, margin: float, /, *, quad_segs: int = 8) -> Zone:
    """Grow a zone by ``margin`` with a polygonal *outer* approximation of its offset curve.

    A plain ``buffer(margin)`` approximates each rounded corner by chords whose vertices lie on the
    offset circle, so the chords cut *inside* it and a route touching them would come closer than
    ``margin``.  Here the buffer radius is enlarged so that every chord stays outside the circle of
    radius ``margin``: GEOS splits a corner of angle ``A`` into ``round(A / q)`` chords with
    ``q = pi / (2 quad_segs)``, so each spans at most ``1.5 q`` and the radius ``margin / cos(0.75 q)``
    suffices.  The result is then verified with GEOS distances (and grown further in the unlikely event
    that rounding breaks the bound), so every point on or outside the returned zone is at distance
    ``>= margin`` from the original.

    The allowance for rounding is relative to the margin: the radius exceeds the chord bound by
    ``1e-9 margin`` plus 64 units in the last place of the zone's coordinates, and a margin for which that
    last term would exceed ``1e-3 margin`` (a margin below the float resolution at the zone's position)
    is refused rather than silently inflated by many times itself.

    Parameters
    ----------
    zone : Zone
    margin : float
        Non-negative clearance, in the zone's coordinate units.
    quad_segs : int, default 8
        Chords per quarter circle of the rounded corners.

    Returns
    -------
    Zone
        The inflated zone (the same object when ``margin == 0``), with the same name and properties.

    Raises
    ------
    InvalidArgumentError
        If ``margin`` is not a number, negative, not finite, too small for the float resolution at the
        zone's coordinates, or so large that the inflated zone's coordinates would exceed
        :data:`MAX_COORDINATE`; or if ``quad_segs`` is not an integer in ``[1, MAX_QUAD_SEGS]``.

    Time complexity: O(n log n) for n vertices (the GEOS buffer).

    Examples
    --------
    >>> import shapely
    >>> z = Zone([(0, 0), (10, 0), (10, 10), (0, 10)])
    >>> big = inflate(z, 2.0)
    >>> bool(shapely.distance(big.geometry.exterior, z.geometry) >= 2.0)
    True
    """
    margin = check_margin(margin)
    quad_segs = check_quad_segs(quad_segs)
    if margin == 0.0:
        return zone
    quantum = math.pi / (2 * quad_segs)
    scale = float(np.max(np.abs(zone.vertices)))
    slack = _COORD_SLACK * scale
    if slack > _MAX_SLACK_RATIO * margin:
        raise InvalidArgumentError(
            f"`margin` must be at least {slack / _MAX_SLACK_RATIO:.3g} for zone {zone.label}, whose "
            f"coordinates reach {scale:.3g} (a smaller margin is below the float resolution there), "
            f"but found {margin!r}."
        )
    radius = margin / math.cos(0.75 * quantum) * (1 + 1e-9) + slack
    if scale + 2 * radius > MAX_COORDINATE:
        raise InvalidArgumentError(
            f"`margin` must keep the inflated zone {zone.label} within coordinates of magnitude "
            f"{MAX_COORDINATE:.3g} (2**500), but found {margin!r}."
        )
    for _ in range(8):
        grown = shapely.buffer(zone.geometry, radius, quad_segs=quad_segs)
        if float(shapely.distance(grown.boundary, zone.geometry)) >= margin:
            return Zone(grown, name=zone.name, properties=zone.properties)
        radius = radius * (1 + 1e-6) + slack
    raise InflationError(f"could not inflate zone {zone.label} by {margin} with guaranteed clearance.")


def as_zones(zones: Iterable[Any], /, *, argument: str = "zones") -> tuple[Zone, ...]:
    """Convert a collection of zones, polygons or vertex arrays to a tuple of :class:`Zone`.

    A single :class:`Zone`, polygon or MultiPolygon is accepted as a collection of one.  Unnamed
    inputs are named by their position (``"zone 3"``) so that errors can point at them.  A collection of
    features (an object whose ``__geo_interface__`` is a FeatureCollection, such as a geopandas
    GeoDataFrame) gives one zone per feature, named by its ``name`` attribute, with every attribute kept
    in ``properties`` (numpy scalars as Python numbers, missing values as ``None``).

    Raises
    ------
    InvalidZoneError
        For an invalid zone, naming it.
    InvalidTypeError
        If ``zones`` is not iterable (a ``TypeError``).
    """
    if isinstance(zones, Zone | Polygon | MultiPolygon):
        zones = [zones]
    if is_feature_source(zones):  # a GeoDataFrame: its rows, with their attributes as properties
        return tuple(Zone(g, name=n, properties=p) for g, n, p in feature_records(zones, argument))
    try:
        items = list(zones)
    except TypeError as err:
        raise InvalidTypeError(
            f"`{argument}` must be an iterable of zones, but found {type(zones).__name__}."
        ) from err
    out = []
    for i, z in enumerate(items):
        if isinstance(z, Zone):
            out.append(z)
        else:
            out.append(Zone(z, name=f"{argument}[{i}]"))
    return tuple(out)
