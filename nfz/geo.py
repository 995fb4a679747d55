"""Planning in longitude/latitude: a local metric frame (azimuthal equidistant on WGS84, pyproj) centred
on the query, so that margins and lengths are metres while zones and routes stay in lon/lat.

Why this is faithful: the azimuthal equidistant projection keeps distances from its centre exactly and
stretches the perpendicular direction by ``s / (R sin(s / R))`` at distance ``s`` (on the sphere; within
1e-3 of that on the ellipsoid), so planar distances are never shorter than true ones by more than that
factor ``k``.  :func:`plan_lonlat` plans inside a disk of radius ``r`` around the centre and asks the
planar planner for a clearance of ``margin * k(r)`` plus the largest sag of a zone edge (the
lon/lat-straight edge against its projected chord; edges bending more than 1 m are split first, see
:meth:`LocalFrame.straighten`), so the true clearance is at least ``margin``.  Lon/lat output is
unwrapped around the centre, so a route over the antimeridian has continuous longitudes (some beyond
+-180); past ``max_radius`` (default 1,000 km, where ``k - 1 = 4e-3``) it refuses with
:class:`~nfz.ProjectionError`.

A second line of defence: before returning, :func:`plan_lonlat` checks the final lon/lat route against
every zone it was given, as given, in a transverse Mercator frame of its own (:func:`check_lonlat_route`),
and raises :class:`UnsafeRouteError` rather than return a route that enters one.  Zones reach this module
two-dimensional (:class:`~nfz.Zone` drops an altitude coordinate), and rings are always read as ``(x, y)``
pairs, never reshaped.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from functools import cached_property
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS, Geod, Transformer
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from ._checks import as_lonlat, as_points, check_margin
from ._geointerface import feature_records, is_feature_source, to_lonlat
from .errors import (
    EndpointInZoneError,
    InvalidArgumentError,
    InvalidTypeError,
    NoPathError,
    ProjectionError,
    UnsafeRouteError,
)
from .planning import plan
from .route import Route
from .semantics import Profile
from .trips import LonLatWarning, _check_speed, check_swapped, warn_if_outside
from .zones import Zone, as_zones

__all__ = ["GeoRoute", "LocalFrame", "UnsafeRouteError", "check_lonlat_route", "plan_lonlat"]

_GEOD = Geod(ellps="WGS84")
_LOG = logging.getLogger("nfz")
_R = 6_371_008.8
#: Default upper bound on the planning region's radius, metres.
MAX_RADIUS = 1_000_000.0
#: Zone edges that bend more than this (metres) in the frame are split before projecting
#: (:meth:`LocalFrame.straighten`), which keeps the sag added to the margin small.
_SAG_TOLERANCE = 1.0
#: The independent check of :func:`check_lonlat_route`: depth (metres) a route may reach inside a zone,
#: the geodesic step (metres) that densifies the route, and the step (degrees) that densifies zone edges.
CHECK_TOLERANCE = 0.5
_CHECK_STEP = 100.0
_CHECK_ZONE_STEP = 0.01


class LocalFrame:
    """An azimuthal equidistant projection on WGS84 centred at ``(lon, lat)``: metres east and north.

    Parameters
    ----------
    lon, lat : float
        The centre, degrees.

    Examples
    --------
    >>> f = LocalFrame(6.57, 46.52)
    >>> xy = f.forward([(6.57, 46.52), (6.57, 46.53)])
    >>> xy.round(1).tolist()
    [[0.0, 0.0], [0.0, 1111.6]]
    >>> f.inverse(xy).round(6).tolist()
    [[6.57, 46.52], [6.57, 46.53]]
    """

    def __init__(self, lon: float, lat: float) -> None:
        self.centre = as_lonlat((lon, lat), "centre")
        lon0, lat0 = (float(v) for v in self.centre)
        crs = CRS.from_proj4(f"+proj=aeqd +lat_0={lat0!r} +lon_0={lon0!r} +datum=WGS84 +units=m +no_defs")
        self.crs = crs
        self._fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        self._inv = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)

    @classmethod
    def between(cls, a: ArrayLike, b: ArrayLike, /) -> LocalFrame:
        """The frame centred at the geodesic midpoint of two (lon, lat) points."""
        p, q = as_lonlat(a, "a"), as_lonlat(b, "b")
        az, _, dist = _GEOD.inv(p[0], p[1], q[0], q[1])
        lon, lat, _ = _GEOD.fwd(p[0], p[1], az, dist / 2)
        return cls(lon, lat)

    def __repr__(self) -> str:
        return f"LocalFrame({self.centre[0]:.6f}, {self.centre[1]:.6f})"

    def forward(self, lonlat: ArrayLike, /) -> NDArray[np.float64]:
        """(n, 2) lon/lat degrees to (n, 2) metres."""
        arr = as_points(lonlat, "lonlat")
        x, y = self._fwd.transform(arr[:, 0], arr[:, 1])
        return np.column_stack([x, y])

    def inverse(self, xy: ArrayLike, /) -> NDArray[np.float64]:
        """(n, 2) metres to (n, 2) lon/lat, longitudes within 180 degrees of the centre's."""
        arr = as_points(xy, "xy")
        lon, lat = self._inv.transform(arr[:, 0], arr[:, 1])
        lon0 = self.centre[0]
        return np.column_stack([lon0 + (np.asarray(lon) - lon0 + 180.0) % 360.0 - 180.0, lat])

    def project(self, geom: BaseGeometry, /) -> BaseGeometry:
        """A lon/lat shapely geometry in this frame's metres (vertices projected; a third coordinate is
        dropped)."""
        return shapely.transform(geom, self.forward)

    def unproject(self, geom: BaseGeometry, /) -> BaseGeometry:
        return shapely.transform(geom, self.inverse)

    def distance(self, lonlat: ArrayLike, /) -> NDArray[np.float64]:
        """Geodesic distances (metres) from the centre to (n, 2) lon/lat points."""
        arr = as_points(lonlat, "lonlat")
        n = len(arr)
        _, _, d = _GEOD.inv(np.full(n, self.centre[0]), np.full(n, self.centre[1]), arr[:, 0], arr[:, 1])
        return np.asarray(d, dtype=np.float64)

    @staticmethod
    def scale_bound(radius: float, /) -> float:
        """An upper bound of the planar/true distance ratio within ``radius`` metres of the centre."""
        x = min(radius / _R, math.pi / 2)
        return (x / math.sin(x) if x > 0 else 1.0) * (1 + 2e-3 * x * x) + 1e-9

    def _ring_sags(self, ring: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per edge of a closed lon/lat ring: the distance (metres) from its projected midpoint to the
        chord between its projected ends."""
        a, b = ring[:-1], ring[1:]
        mid = (a + b) / 2
        mid[:, 0] = a[:, 0] + ((b[:, 0] - a[:, 0] + 180.0) % 360.0 - 180.0) / 2  # across 180 too
        pa, pb, pm = self.forward(a), self.forward(b), self.forward(mid)
        d = pb - pa
        cross = np.abs(d[:, 0] * (pm - pa)[:, 1] - d[:, 1] * (pm - pa)[:, 0])
        norm = np.hypot(d[:, 0], d[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(norm > 0, cross / norm, 0.0)

    def edge_sag(self, geom: BaseGeometry, /) -> float:
        """The largest distance (metres) between a lon/lat polygon edge's midpoint, projected, and the
        projected edge's chord: how far straight lines in degrees bend in this frame."""
        sags = [self._ring_sags(shapely.get_coordinates(r)) for r in _rings(geom)]
        return max((float(np.max(x)) for x in sags if x.size), default=0.0)

    def straighten(self, geom: BaseGeometry, /, *, tolerance: float = 1.0) -> BaseGeometry:
        """A lon/lat polygon with every edge that bends more than ``tolerance`` metres in this frame split
        evenly (in degrees) into enough parts that none does (the sag falls with the square of the length).
        The result is two-dimensional: a third coordinate (altitude) is dropped, never paired up.
        """
        parts = []
        for poly in getattr(geom, "geoms", [geom]):
            rings = []
            for r in [poly.exterior, *poly.interiors]:
                ring = shapely.get_coordinates(r)
                sags = self._ring_sags(ring)
                pieces = np.maximum(1, np.ceil(np.sqrt(sags / tolerance) * 1.05)).astype(int)
                out = [ring[:1]]
                for k, n in enumerate(pieces):
                    t = np.linspace(0.0, 1.0, n + 1)[1:-1, None]
                    out += [ring[k] + t * (ring[k + 1] - ring[k]), ring[k + 1 : k + 2]]  # ends exact
                rings.append(np.concatenate(out))
            parts.append(Polygon(rings[0], rings[1:]))
        return parts[0] if len(parts) == 1 else shapely.MultiPolygon(parts)


def _polygons(geom: BaseGeometry) -> list[Polygon]:
    """The non-empty polygons of a (multi)polygon or collection (such as a clipped zone)."""
    if isinstance(geom, Polygon):
        return [] if geom.is_empty else [geom]
    return [p for g in getattr(geom, "geoms", []) for p in _polygons(g)]


def _project_zone(frame: LocalFrame, geometry: BaseGeometry) -> tuple[BaseGeometry, float]:
    """A lon/lat zone's geometry in `frame`'s metres and the largest sag of its projected edges.

    Edges that bend by more than ``_SAG_TOLERANCE`` in the frame are split first.  A zone split at 180
    degrees (RFC 7946) comes back as the union of its parts.  A valid zone can also project to a polygon
    that is not valid: edges that nearly touch in lon/lat may cross by a rounding-sized amount in
    metres (found by hypothesis on a star-shaped zone near Lausanne).  Such a polygon is repaired with
    ``shapely.make_valid`` (the union of every face its rings enclose, so no covered point is lost); the
    routes planned around it are still checked against the zones as given, in lon/lat
    (:func:`check_lonlat_route`).
    """
    fine, bend = geometry, frame.edge_sag(geometry)
    if bend > _SAG_TOLERANCE:  # long edges bend in the frame: split those first
        fine = frame.straighten(geometry, tolerance=_SAG_TOLERANCE)
        bend = frame.edge_sag(fine)
    metric = frame.project(fine)
    if metric.is_valid:
        return metric, bend
    if metric.geom_type == "MultiPolygon" and all(p.is_valid for p in metric.geoms):
        return shapely.union_all(list(metric.geoms)), bend  # parts split at 180 degrees meet here
    parts = [q for part in shapely.get_parts(shapely.make_valid(metric)) for q in _polygons(part)]
    return shapely.union_all(parts), bend


def _rings(geom: BaseGeometry) -> list[Any]:
    return [r for p in getattr(geom, "geoms", [geom]) for r in [p.exterior, *p.interiors]]


@dataclass(frozen=True, eq=False)
class GeoRoute:
    """A route in lon/lat planned in a :class:`LocalFrame`.

    Attributes
    ----------
    waypoints : (m, 2) float64 ndarray
        Lon/lat, start first and goal last (exactly as given, up to 360 degrees of longitude), densified
        so that no segment is longer than the ``densify`` step of :func:`plan_lonlat`; longitudes are
        continuous (unwrapped).
    metric : Route
        The planner's route in the frame's metres (its ``waypoints`` are the turns).
    frame : LocalFrame
    margin : float
        The clearance asked for, metres (the planar planner used ``info["planar_margin"]``).
    zones : tuple of Zone
        The lon/lat zones that were obstacles (those meeting the planning region).
    region : shapely Polygon
        The planning region in metres: the route stays inside it.
    """

    waypoints: NDArray[np.float64]
    metric: Route
    frame: LocalFrame
    margin: float
    zones: tuple[Zone, ...] = ()
    region: Polygon | None = None
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        wp = np.array(self.waypoints, dtype=np.float64)
        wp.setflags(write=False)
        object.__setattr__(self, "waypoints", wp)

    @property
    def planner(self) -> str:
        return self.metric.planner

    @property
    def timings(self) -> Mapping[str, float]:
        return self.metric.timings

    @property
    def length(self) -> float:
        """Length in metres in the local frame (the planar route's length)."""
        return self.metric.length

    @cached_property
    def geodesic_length(self) -> float:
        """Length in metres on the WGS84 ellipsoid of the lon/lat polyline."""
        return float(_GEOD.line_length(self.waypoints[:, 0], self.waypoints[:, 1]))

    @property
    def linestring(self) -> LineString:
        return LineString(self.waypoints)

    @cached_property
    def turns(self) -> NDArray[np.float64]:
        """(t, 2) lon/lat of the planner's turn points (:attr:`metric` waypoints mapped back), the start
        and goal exactly as in :attr:`waypoints`, longitudes continuous with theirs; read-only."""
        out = self.frame.inverse(self.metric.waypoints)
        out[0], out[-1] = self.waypoints[0], self.waypoints[-1]
        out.setflags(write=False)
        return out

    @property
    def __geo_interface__(self) -> dict[str, Any]:
        """The route as a GeoJSON Feature (:func:`nfz.io.route_to_geojson`): a LineString in lon/lat."""
        from .io.geojson import route_to_geojson

        return route_to_geojson(self)


def _ellipse(f0: NDArray[np.float64], f1: NDArray[np.float64], major: float, n: int = 64) -> Polygon:
    """A polygon containing the ellipse with foci ``f0``, ``f1`` and major axis ``major`` (the affine image
    of a regular n-gon circumscribing the unit circle)."""
    centre, d = (f0 + f1) / 2, f1 - f0
    c = float(np.hypot(*d)) / 2
    a = major / 2
    b = math.sqrt(max(a * a - c * c, 0.0))
    t = np.arange(n) * (2 * math.pi / n)
    r = 1.0 / math.cos(math.pi / n) * (1 + 1e-9)
    u = d / (2 * c) if c > 0 else np.array([1.0, 0.0])
    v = np.array([-u[1], u[0]])
    pts = centre + np.outer(a * r * np.cos(t), u) + np.outer(b * r * np.sin(t), v)
    return Polygon(pts)


def _densify(xy: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    out = [xy[:1]]
    for p, q in itertools.pairwise(xy):
        n = max(1, math.ceil(float(np.hypot(*(q - p))) / step))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(p + t * (q - p))
    return np.concatenate(out)


def _geodesic_densify(lonlat: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """Points every ``step`` metres or less along the geodesics between consecutive (lon, lat) points,
    longitudes unwrapped to stay continuous with the first point of each segment."""
    out = [lonlat[:1]]
    for a, b in itertools.pairwise(lonlat):
        dist = float(_GEOD.inv(a[0], a[1], b[0], b[1])[2])
        n = math.ceil(dist / step) - 1
        if n > 0:
            mid = np.array(_GEOD.npts(a[0], a[1], b[0], b[1], n), dtype=np.float64).reshape(-1, 2)
            mid[:, 0] = a[0] + (mid[:, 0] - a[0] + 180.0) % 360.0 - 180.0
            out.append(mid)
        out.append(b[None])
    return np.concatenate(out)


def _as_lonlat_polygon(zone: Any) -> BaseGeometry:
    """The lon/lat polygon of a zone as the caller gave it, without :class:`Zone`'s conversion (an
    independent reading for the check): a Zone's geometry, a shapely geometry, or the first two columns
    of a vertex array."""
    if isinstance(zone, Zone):
        return zone.geometry
    if isinstance(zone, BaseGeometry):
        return zone
    return Polygon(np.asarray(zone, dtype=np.float64)[:, :2])


def check_lonlat_route(waypoints: ArrayLike, zones: Any, /, *, tolerance: float = CHECK_TOLERANCE) -> None:
    """Check a lon/lat route against lon/lat zones in a frame of its own: the second line of defence of
    :func:`plan_lonlat`.

    The route is the sequence of geodesics between consecutive waypoints (densified every 100 m with
    pyproj's :meth:`~pyproj.Geod.npts`); a zone's edges are straight in lon/lat degrees, as the planner
    reads them (densified every 0.01 degree).  Both are projected to a transverse Mercator frame on WGS84
    centred on the route, a projection independent of the planner's azimuthal-equidistant
    :class:`LocalFrame` (no code or frame shared with projection, zone selection or edge bending), and
    the route must not meet the zone shrunk by ``tolerance`` (a GEOS negative buffer, whose chords lie
    inside the exact shrunk zone, so the test errs towards passing only within 2 % of ``tolerance``).

    What is guaranteed: no point of the route is more than ``tolerance`` (times the transverse Mercator
    scale, within 1.3 % of 1 inside 1,000 km) inside any zone's interior.  Why ``tolerance`` is needed:
    the planner's segments are straight in its own frame, not geodesics (with the default 1 km
    ``densify`` of :func:`plan_lonlat` they differ by at most 2 mm within 1,000 km of the frame's centre;
    a 50 km ``densify`` would allow 5 m), and the densified zone edges bend by centimetres in the check
    frame; so a valid route with ``margin=0``, which may touch a zone's
    boundary, passes with the default 0.5 m, and with a margin ``m > 0`` it keeps ``m`` from every zone,
    far from the 0.5 m this check allows.  The margin itself is not re-checked here (the planner's exact
    predicates hold it in the planning frame): this check is about never entering a zone.

    Parameters
    ----------
    waypoints : (m, 2) array_like
        Lon/lat degrees; longitudes may be unwrapped beyond +-180.
    zones : iterable of Zone, shapely polygons or vertex arrays, in lon/lat degrees
    tolerance : float, default 0.5
        Metres.  With ``tolerance=0`` any meeting of the route with a zone's open interior (GEOS) fails.

    Raises
    ------
    UnsafeRouteError
        If the route goes deeper than ``tolerance`` into a zone; it names the zone, the depth (at the
        deepest of the route points 100 m apart) and the length inside (metres), and that (lon, lat).
    InvalidArgumentError
        For waypoints that are not finite (m >= 1, 2) lon/lat or a negative ``tolerance``.

    Time complexity: O(p log p + v) for p route points and v densified vertices of the zones whose
    bounding box meets the route's.

    Examples
    --------
    >>> box = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)], name="box")
    >>> check_lonlat_route([(6.59, 46.49), (6.63, 46.49)], [box])  # 1 km south of it: passes
    >>> check_lonlat_route([(6.59, 46.51), (6.63, 46.51)], [box])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nfz.errors.UnsafeRouteError: the route enters zone 'box' by 718.0 m (1535 m of it inside) near ...
    """
    wp = as_points(waypoints, "waypoints")
    if len(wp) == 0 or not np.all(np.isfinite(wp)) or np.any(np.abs(wp[:, 1]) > 90):
        raise InvalidArgumentError(
            f"`waypoints` must be one or more finite (lon, lat) with |lat| <= 90, but found {waypoints!r}."
        )
    if not (isinstance(tolerance, int | float) and math.isfinite(tolerance) and tolerance >= 0):
        raise InvalidArgumentError(
            f"`tolerance` must be a non-negative number of metres, but found {tolerance!r}."
        )
    if isinstance(zones, Zone | BaseGeometry):
        zones = [zones]
    if is_feature_source(zones):  # a GeoDataFrame: its geometries, in lon/lat
        zones = [geom for geom, _, _ in feature_records(to_lonlat(zones), "zones")]
    items = [(z, _as_lonlat_polygon(z)) for z in zones]  # labelled as `as_zones` would: "zones[3]"
    dense = _geodesic_densify(wp, _CHECK_STEP)
    pad = 1e-3  # degrees: more than the geodesics bulge between points 100 m apart
    (x0, y0), (x1, y1) = dense.min(axis=0) - pad, dense.max(axis=0) + pad
    lon0 = (float(dense[:, 0].mean()) + 180.0) % 360.0 - 180.0
    lat0 = float(y0 + y1) / 2
    # The pipeline of Transformer.from_crs("EPSG:4326", tmerc on WGS84, always_xy=True), bit for bit, built
    # without the CRS database look-up (8 ms a call, which dominated checking a short route).
    tm = Transformer.from_pipeline(
        "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
        f"+step +proj=tmerc +lat_0={lat0!r} +lon_0={lon0!r} +k=1 +x_0=0 +y_0=0 +ellps=WGS84"
    )

    def to_tm(c: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.column_stack(tm.transform(c[:, 0], c[:, 1]))

    points = to_tm(dense)
    line = LineString(points) if len(points) > 1 else shapely.Point(points[0])
    shapely.prepare(line)
    # Zones are clipped (in degrees, where their edges are straight) to the route's box grown by `clip`,
    # more than 1 km and than the tolerance: the cut edges are too far from the route to matter.
    clip = 0.01 + 2.0 * tolerance / (111_000.0 * max(math.cos(math.radians(max(abs(y0), abs(y1)))), 1e-3))
    for i, (zone, geom) in enumerate(items):
        bx0, by0, bx1, by1 = shapely.bounds(geom)
        if by1 < y0 or by0 > y1:
            continue  # the zone's edges are straight in degrees: it lies within its lon/lat box
        shifts = [t for t in (-360.0, 0.0, 360.0) if bx0 + t <= x1 and bx1 + t >= x0]

        def projected(pad: float, geom: BaseGeometry = geom, shifts: list[float] = shifts) -> list[Polygon]:
            pieces = [
                shapely.clip_by_rect(geom, x0 - t - pad, y0 - pad, x1 - t + pad, y1 + pad) for t in shifts
            ]
            return [
                shapely.transform(shapely.segmentize(p, _CHECK_ZONE_STEP), to_tm)
                for piece in pieces
                for p in _polygons(piece)
            ]

        for metric in projected(clip):
            if tolerance > 0:
                hit = shapely.intersects(line, shapely.buffer(metric, -tolerance))
            else:
                hit = shapely.relate_pattern(line, metric, "T********")
            if not hit:
                continue
            # The report: depth below the boundary of the whole zone (its parts joined, clipped 1 degree
            # around the route: "at least" when the cut is nearer than the zone's edge), the length inside.
            whole = shapely.union_all(projected(1.0))
            inside = shapely.contains_xy(whole, points[:, 0], points[:, 1])
            depths = np.where(inside, shapely.distance(shapely.points(points), whole.boundary), 0.0)
            k = int(np.argmax(depths))
            frame = shapely.box(x0 - 1.0, max(y0 - 1.0, -90.0), x1 + 1.0, min(y1 + 1.0, 90.0))
            cut = shapely.transform(shapely.segmentize(frame.exterior, _CHECK_ZONE_STEP), to_tm)
            bound = (
                ""
                if depths[k] < shapely.distance(shapely.Point(points[k]), cut) * (1 - 1e-6)
                else " at least"
            )
            length = float(shapely.intersection(line, whole).length)
            label = zone.label if isinstance(zone, Zone) else repr(f"zones[{i}]")
            where = (round(float(dense[k, 0]), 6), round(float(dense[k, 1]), 6))
            raise UnsafeRouteError(
                f"the route enters zone {label} by{bound} {depths[k]:.1f} m ({length:.0f} m of it inside) "
                f"near {where}, beyond the {tolerance:g} m tolerance of the independent check: a defect, "
                "please report it",
                zone=zone,
                point=where,
                depth=float(depths[k]),
            )


def _lonlat_endpoint_error(
    err: EndpointInZoneError, p0: NDArray[np.float64], p1: NDArray[np.float64], zone: Any, margin: float
) -> EndpointInZoneError:
    """The planner's :class:`EndpointInZoneError` (in a local frame's metres, about a projected zone)
    told again in lon/lat about the zone as given: ``p0``/``p1`` are the lon/lat start and goal."""
    which = err.endpoint or "endpoint"
    where = tuple((p0 if which == "start" else p1).tolist())
    label = zone.label if zone is not None else "the planning region"
    if err.reason == "inside":
        detail = f"{where} lies inside zone {label}."
    elif err.reason == "boundary":
        detail = f"{where} lies outside {label}."
    else:
        detail = f"{where} lies within the {margin:g} m margin of zone {label}."
    return EndpointInZoneError(
        f"`{which}` {detail}", zone=zone, endpoint=which, reason=err.reason, detail=detail
    )


def _frame_zones(
    frame: LocalFrame, radius: float, zones: tuple[Zone, ...], margin: float, k: float
) -> tuple[list[int], list[BaseGeometry], float]:
    """The zones that can matter to the disk of ``radius`` metres around ``frame``'s centre: their
    indices in ``zones`` (in order), their geometries in the frame's metres (:func:`_project_zone`) and
    the largest sag of their projected edges.

    A zone is passed over when every vertex is farther (geodesically) from the centre than ``radius``
    plus its margin (``margin * k``, 1 % more), its longest edge (1 % more) and 1 km, and it does not
    cover the centre: then its boundary stays outside the disk and so does the zone.  :func:`plan_lonlat`
    and :class:`nfz.Airspace`'s tiles both choose their zones here, so the same frame, disk and zones give
    the same planar problem, bit for bit.

    Time complexity: O(V) geodesic distances for V vertices, plus the projection of the zones kept.
    """
    if not zones:
        return [], [], 0.0
    geoms = np.empty(len(zones), dtype=object)
    geoms[:] = [z.geometry for z in zones]
    counts = shapely.get_num_coordinates(geoms)
    verts = shapely.get_coordinates(geoms)
    starts = np.cumsum(counts) - counts
    nearest = np.minimum.reduceat(frame.distance(verts), starts)
    edges = np.diff(verts, axis=0)
    lengths = np.hypot(edges[:, 0] * 111_320 * np.cos(np.radians(verts[:-1, 1])), edges[:, 1] * 111_320)
    lengths[(starts + counts - 1)[:-1]] = -np.inf  # the step from one zone's last vertex to the next zone
    reach = np.maximum.reduceat(lengths, starts)
    far = nearest > radius + margin * k * 1.01 + reach * 1.01 + 1_000.0
    if np.any(far):  # a far zone still counts if it holds the whole disk (then it covers the centre)
        holds = np.zeros(int(np.count_nonzero(far)), dtype=bool)
        for turn in (-360.0, 0.0, 360.0):
            holds |= shapely.covers(geoms[far], shapely.Point(frame.centre[0] + turn, frame.centre[1]))
        far[np.flatnonzero(far)[holds]] = False
    kept = np.flatnonzero(~far).tolist()
    metrics, sag = [], 0.0
    for i in kept:
        metric, bend = _project_zone(frame, zones[i].geometry)
        sag = max(sag, bend)
        metrics.append(metric)
    return kept, metrics, sag


def _planar_margin(margin: float, k: float, sag: float) -> float:
    """The clearance asked of the planar planner so that ``margin`` holds in true metres: the frame's
    stretch ``k`` and the zone edges' bend ``sag`` (5 % and 1 mm more) on top."""
    return margin * k + (sag * 1.05 + 1e-3 if sag > 0 else 0.0)


def _feasible_margin(planar_margin: float, sag: float) -> float:
    """A true clearance (metres) that makes a curve feasible in a frame's planar problem of
    ``planar_margin`` and edge bend ``sag``: a curve that keeps it from every zone, in true metres, keeps
    ``planar_margin / cos(3 pi / 64)`` (the radius to which :func:`nfz.inflate` grows a zone, its
    rounding allowances included) from the projected zones in the frame's metres, where distances are
    never shorter than true ones and a projected zone's edges are within ``1.05 * sag`` of the zone's.
    The comparison margin of :class:`nfz.Airspace`'s bound between frames."""
    return planar_margin / math.cos(0.75 * math.pi / 16) * (1 + 1e-5) + 1e-6 + 1.05 * sag


def _within_reach(
    geoms: list[BaseGeometry], boundary: BaseGeometry, planar_margin: float, radius: float
) -> list[int]:
    """The indices of the projected zones that a route inside ``boundary`` (in a disk of ``radius``) could
    enter or come within ``planar_margin`` of (1 % and ``1e-6 * radius`` more, for rounding)."""
    if not geoms:
        return []
    reach = planar_margin * 1.01 + 1e-6 * radius
    arr = np.empty(len(geoms), dtype=object)
    arr[:] = geoms
    return np.flatnonzero(shapely.dwithin(arr, boundary, reach)).tolist()


def _frame_radius(frame: Any, p0: NDArray[np.float64], p1: NDArray[np.float64], region: Any) -> float:
    """The radius of :func:`plan_lonlat`'s planning disk around a given ``frame``'s centre: ``region``,
    checked to hold both endpoints, or by default the smallest disk there holding the trip's own default
    disk (its distance from the trip's geodesic midpoint plus ``d/2 + max(d/2, 20 km)`` for a trip of
    length ``d``: what :class:`nfz.Airspace` asks of the tile it gives a trip)."""
    if not isinstance(frame, LocalFrame):
        raise InvalidTypeError(f"`frame` must be a nfz.LocalFrame, but found {frame!r}.")
    far = float(np.max(frame.distance(np.stack([p0, p1]))))
    if region is None:
        az, _, dist = _GEOD.inv(p0[0], p0[1], p1[0], p1[1])
        lon, lat, _ = _GEOD.fwd(p0[0], p0[1], az, dist / 2)
        off = float(frame.distance([(lon, lat)])[0])
        return off + dist / 2 + max(dist / 2, 20_000.0)
    radius = float(region) if isinstance(region, int | float) and not isinstance(region, bool) else math.nan
    if not (math.isfinite(radius) and radius > far):
        raise InvalidArgumentError(
            f"`region` must be a radius in metres larger than {far:.0f} (the farther endpoint's distance "
            f"from the centre of `frame`), but found {region!r}."
        )
    return radius


def plan_lonlat(
    start: ArrayLike,
    goal: ArrayLike,
    zones: Any,
    /,
    *,
    margin: float = 0.0,
    planner: str = "visibility",
    region: float | None = None,
    frame: LocalFrame | None = None,
    max_radius: float = MAX_RADIUS,
    densify: float = 1000.0,
    max_depth: int = 64,
    options: Mapping[str, Any] | None = None,
    profile: str | Profile | None = None,
    authorised: Iterable[str] = (),
    departure: datetime | None = None,
    speed: float | None = None,
) -> GeoRoute:
    """Plan a route between two lon/lat points around lon/lat zones, with margins in metres.

    Parameters
    ----------
    start, goal : (lon, lat)
    zones : iterable of Zone (for example a :class:`nfz.io.ZoneFile`) in lon/lat degrees, or a GeoDataFrame
        (reprojected to EPSG:4326 when its ``crs`` is another)
    margin : float, default 0.0
        Clearance in metres.
    planner : str, default "visibility"
        Any of :func:`nfz.planners`.
    region : float, optional
        Radius in metres of the disk (around the frame's centre) the route must stay in; zones
        farther than the margin from it are not considered.  Default: half the distance plus
        ``max(half the distance, 20 km)`` (with ``frame``: that disk around the geodesic midpoint, grown
        to be centred on the frame's centre); then for ``planner="visibility"`` the region shrinks,
        exactly, to the part of that disk in the ellipse with foci start and goal whose major axis is the
        length of a quick ``"furthest-vertex-robust"`` route (``timings["prune"]``): the shortest route
        lies inside it.  A ``region`` given is planned in whole.
    frame : LocalFrame, optional
        The planning frame.  Default: ``LocalFrame.between(start, goal)``, centred on the trip.  Given,
        the route is planned in that frame's metres, in the disk of ``region`` around its centre (which
        must hold both endpoints); the planar margin is ``margin * k + sag`` for that frame and disk.
        With ``frame=tile.frame, region=tile.radius`` for a tile of :class:`nfz.Airspace` (and its
        ``zones``) this is the planar problem of that tile: the same route, bit for bit, as
        :meth:`nfz.Airspace.route` on an eager tile.  The frame fixes the horizontal metric only; a
        vertical profile would come as an argument of its own.
    max_radius : float, default 1,000 km
        Refuse a larger region (the frame's scale error grows as ``(r/R)^2 / 6``).
    densify : float, default 1000.0
        Longest segment (metres) of the lon/lat output: the turns are kept and straight runs split.
    max_depth : int, default 64
        Recursion guard of the furthest-vertex planners (see :func:`nfz.plan`).
    options : mapping, optional
        Planner options (for example ``{"time_limit": 1.0}`` for the OMPL planners).
    profile : {"strict", "drone-open", "pav-atc"} or nfz.Profile, optional
        Only the zones that are obstacles under this operation profile count (:func:`nfz.obstacles`);
        ``None`` (and no ``authorised`` or ``departure``): every zone given is an obstacle.
    authorised : iterable of str, optional
        Zone names, identifiers or categories that are passable (:mod:`nfz.semantics`).
    departure : aware datetime, optional
        A zone counts if it is active at any moment of the flight from ``departure`` to the arrival at
        ``speed`` (m/s, default 15), iterated until route and window agree (:func:`nfz.trips.plan_trip`).

    Returns
    -------
    GeoRoute
        ``info`` holds ``planar_margin``, ``scale_bound``, ``edge_sag``, ``region_radius``, the number of
        zones used, the projected zones (``metric_zones``), ``comparison_margin`` (a true clearance that
        makes a route feasible in this frame's planar problem: the margin of the bound between frames,
        :mod:`nfz.airspace`) and ``check_seconds``, the time of the final :func:`check_lonlat_route`;
        ``region`` is the region planned in.

    Raises
    ------
    InvalidArgumentError
        For bad endpoints, margin, planner or region (with ``frame``, a region not holding both ends).
    InvalidTypeError
        If ``frame`` is not a :class:`LocalFrame`.
    OutsideCoverageError
        If an endpoint lies outside the zones' coverage but would lie inside with latitude and longitude
        swapped (:func:`nfz.trips.check_swapped`).

    Warns
    -----
    OutsideCoverageWarning
        When ``zones`` is a :class:`nfz.io.ZoneFile` and an endpoint lies outside its coverage.
    ProjectionError
        If the region is larger than ``max_radius``.
    UnsafeRouteError
        If the final lon/lat route fails :func:`check_lonlat_route` against ``zones`` (a defect).
    EndpointInZoneError
        If an endpoint lies in a zone or within the margin of one (named, in lon/lat).
    NoPathError
        If no route exists inside the region, with the reason.

    Examples
    --------
    >>> box = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)], name="box")
    >>> r = plan_lonlat((6.59, 46.51), (6.63, 46.51), [box], margin=100)
    >>> round(r.geodesic_length) > 3100, r.planner
    (True, 'visibility')
    """
    if speed is not None:  # a bad speed is refused even when nothing uses it
        _check_speed(speed)
    if profile is not None or authorised or departure is not None:  # the semantics: see nfz.trips
        from .trips import DEFAULT_SPEED, plan_trip

        return plan_trip(
            start, goal, zones, profile=profile or "strict", authorised=authorised, departure=departure,
            speed=DEFAULT_SPEED if speed is None else speed, margin=margin, planner=planner, region=region,
            max_radius=max_radius, densify=densify, max_depth=max_depth, options=options,
        )  # fmt: skip
    p0, p1 = as_lonlat(start, "start"), as_lonlat(goal, "goal")
    zs = as_zones(to_lonlat(zones))
    check_swapped({"start": p0, "goal": p1}, zs)
    warn_if_outside({"start": p0, "goal": p1}, zones)
    if not (isinstance(max_radius, int | float) and max_radius > 0):  # NaN fails the comparison
        raise InvalidArgumentError(
            f"`max_radius` must be a positive number of metres, but found {max_radius!r}."
        )
    margin = check_margin(margin)
    if not (isinstance(densify, int | float) and densify > 0):
        raise InvalidArgumentError(f"`densify` must be a positive number of metres, but found {densify!r}.")
    if frame is None:
        frame = LocalFrame.between(p0, p1)
        half = float(frame.distance(p0)[0])
        radius = half + max(half, 20_000.0) if region is None else float(region)
        if not (math.isfinite(radius) and radius > half):
            raise InvalidArgumentError(
                f"`region` must be a radius in metres larger than {half:.0f}, but found {region!r}."
            )
    else:
        radius = _frame_radius(frame, p0, p1, region)
    if radius > max_radius:
        raise ProjectionError(
            f"the planning region needs a radius of {radius / 1e3:.0f} km around "
            f"({frame.centre[0]:.4f}, {frame.centre[1]:.4f}), more than `max_radius` "
            f"{max_radius / 1e3:.0f} km: one local metric frame would distort it too much; plan shorter legs"
        )
    disk = shapely.Point(0.0, 0.0).buffer(radius, quad_segs=16)
    k = frame.scale_bound(radius * 1.01)
    kept, metrics, sag = _frame_zones(frame, radius, zs, margin, k)
    candidates = [(zs[i], metric) for i, metric in zip(kept, metrics, strict=True)]
    planar_margin = _planar_margin(margin, k, sag)
    s, g = frame.forward(p0)[0], frame.forward(p1)[0]

    def select(boundary: BaseGeometry) -> tuple[list[Zone], list[Zone]]:
        """The zones a route inside ``boundary`` could enter or come within the margin of."""
        near = _within_reach([geom for _, geom in candidates], boundary, planar_margin, radius)
        used = [candidates[i][0] for i in near]
        projected = [
            Zone(candidates[i][1], name=z.name, properties=z.properties)
            for i, z in zip(near, used, strict=True)
        ]
        return used, projected

    def run(name: str, boundary: BaseGeometry, projected: list[Zone], used: list[Zone], what: str) -> Route:
        try:
            with warnings.catch_warnings():  # metres here, however small the scene
                warnings.simplefilter("ignore", LonLatWarning)
                return plan(
                    s,
                    g,
                    projected,
                    margin=planar_margin,
                    planner=name,
                    boundary=boundary,
                    max_depth=max_depth,
                    options=options if name == planner else None,
                )
        except EndpointInZoneError as err:
            zone = used[projected.index(err.zone)] if err.zone in projected else err.zone
            raise _lonlat_endpoint_error(err, p0, p1, zone, margin) from err
        except NoPathError as err:
            text = str(err)  # the planner's points are in the local frame's metres: shown in lon/lat
            for key, planar, point in (("goal", g, p1), ("start", s, p0)):
                text = text.replace(f"{key} {tuple(planar.tolist())}", f"`{key}` {tuple(point.tolist())}")
            raise NoPathError(
                f"no route inside {what} with margin {margin:g} m ({len(projected)} zones): {text}",
                route=err.route,
                zones=err.zones,
            ) from err

    region_text = f"the {radius / 1e3:.1f} km planning region"
    boundary: BaseGeometry = disk
    used, projected = select(disk)
    timings = {}
    if region is None and planner == "visibility" and not np.array_equal(s, g):
        # The shortest route is no longer than a valid one, so it lies in the ellipse with foci start and
        # goal whose major axis is that length: plan a quick valid route, then only zones near that ellipse
        # matter (exact pruning; not for the sampling planners, whose longer routes would not fit).
        t0 = time.perf_counter()
        quick = run("furthest-vertex-robust", disk, projected, used, region_text)
        boundary = shapely.intersection(disk, _ellipse(s, g, quick.length * (1 + 1e-9) + 1e-6 * radius))
        used, projected = select(boundary)
        region_text = f"the ellipse of a {quick.length / 1e3:.1f} km route"
        timings["prune"] = time.perf_counter() - t0
    metric = run(planner, boundary, projected, used, region_text)
    if timings:
        metric = Route(
            metric.waypoints, planner=metric.planner, timings={**timings, **metric.timings}, info=metric.info
        )
    dense = _densify(metric.waypoints, float(densify))
    lonlat = frame.inverse(dense)
    lon0 = frame.centre[0]
    for i, p in ((0, p0), (-1, p1)):  # the endpoints bit for bit (longitude unwrapped like the rest)
        lonlat[i] = p
        if abs(p[0] - lon0) > 180.0:
            lonlat[i, 0] = lon0 + (p[0] - lon0 + 180.0) % 360.0 - 180.0
    _LOG.debug(
        "plan_lonlat: region %.1f km, %d of %d zones near it, planar margin %.3f m (scale %.6f, sag %.3f m)",
        radius / 1e3,
        len(projected),
        len(zs),
        planar_margin,
        k,
        sag,
    )
    t0 = time.perf_counter()
    check_lonlat_route(lonlat, zs)  # the second line of defence, against the zones as given
    _LOG.info(
        "planned %s: %.0f m, %d turns, %d zones near; checked in %.2f s",
        metric.planner,
        metric.length,
        len(metric.waypoints),
        len(projected),
        time.perf_counter() - t0,
    )
    info = {
        "check_seconds": time.perf_counter() - t0,
        "planar_margin": planar_margin,
        "scale_bound": k,
        "edge_sag": sag,
        "comparison_margin": _feasible_margin(planar_margin, sag),
        "region_radius": radius,
        "zones": len(projected),
        "metric_zones": tuple(projected),
    }
    return GeoRoute(lonlat, metric, frame, margin, tuple(used), boundary, info)
