"""A prepared airspace: zones read, filtered, projected, inflated and prepared once, then many routes.

:class:`Airspace` holds lon/lat zones (a whole country's file) and plans routes on them with the exact
visibility planner, returning the same :class:`~nfz.GeoRoute` as :func:`~nfz.plan_lonlat`, verified the
same two ways (exact margins in the planning frame, :func:`~nfz.check_lonlat_route` against the zones
as given).  What is prepared once:

- the zones, filtered once (altitude, time, restriction types as :func:`nfz.filter_zones`, then an
  optional ``select`` callable ``zones -> zones``; a ``profile=``/``authorised=`` pass-through of the
  zone-semantics work fits there);
- an index: the zones' vertices in Earth-centred (ECEF) metres, whose chord distance is a lower bound of
  the geodesic distance, so the zones that can matter to a planning disk are found without a geodesic
  computation per vertex of the country;
- **tiles**: planning frames on a fixed global grid.  A tile is a :class:`~nfz.LocalFrame` (azimuthal
  equidistant) at a grid point with a disk around it (radius: its level's, below); its zones are projected,
  inflated by the planar margin and prepared once into a :class:`~nfz.VisibilityGraph` (lazily, on the
  first trip that needs it, and cached).

Margins in true metres over the whole map: a tile's planar margin is ``margin * k + sag`` where ``k`` is
:meth:`LocalFrame.scale_bound` at 1.01 times the tile radius (the projection stretches distances by at
most ``k``, ``k - 1 ~ (r/R)^2 / 6``: 9.4e-5 at the default 150 km, 1.4 cm of a 150 m margin) and ``sag``
the largest bend of a zone edge in the frame (edges are split until it is below 1 m), exactly as
:func:`~nfz.plan_lonlat` does in its frame centred on the trip.  So every tile holds the margin in true
metres, whatever its place on the map; one frame over a whole country would not (the UK needs a 700 km
disk: ``k - 1 = 2e-3``, and lengths up to that much too long).

Which frame a trip uses: tiles come in levels (radius ``tile_radius``, half that, ... down to 20 km),
each level's grid points half its radius apart; a trip goes to the smallest level whose grid point
nearest its geodesic midpoint has a disk holding the disk :func:`~nfz.plan_lonlat` would plan in
(radius ``d/2 + max(d/2, 20 km)`` for a trip of length ``d``).  So a short trip uses a small tile, quick
to prepare on a dense map (the cost of a :class:`~nfz.VisibilityGraph` grows faster than its zones).
Longer trips, or ``tiles=False``, are planned by :func:`~nfz.plan_lonlat` itself on the zones the index
finds near the trip: bit for bit the route plan_lonlat gives on the whole file (``info["frame"]`` says
``"trip"``; tile routes say ``"tile"``; a tile route's ``zones`` are those within reach of the route, not
every zone of the tile).

What :meth:`Airspace.route` promises.  A tile route is the exact optimum of its tile's planar problem:
the shortest route in the tile's frame (``tile.frame``, centred on the grid point) inside its disk
(``tile.region``, radius ``tile.radius``) around the tile's zones inflated by ``tile.planar_margin``.  That
is the problem ``plan_lonlat(start, goal, airspace.zones, margin=margin, frame=tile.frame,
region=tile.radius)`` solves: the zones are chosen by the same function (``nfz.geo._frame_zones``, here
on the index's superset), so on an eager tile the two routes are equal bit for bit, and on a lazy tile
(:class:`~nfz.OnDemandGraph`) their lengths agree to 1e-12 (ties may pick other turns).  A trip-frame
route is plan_lonlat's own.  Either route keeps the margin in true metres.

How a tile route T compares with plan_lonlat's trip-centred route P: a derived bound, not a tolerance.
Write ``k_T``, ``k_P`` for the two frames' scale bounds (``info["scale_bound"]``:
:meth:`LocalFrame.scale_bound` at 1.01 times the disk's radius) and ``len`` for a route's planar length
(``GeoRoute.length``).  Three facts: within its disk a frame never shortens a curve and stretches it by at
most ``k``; a projected zone's edges lie within ``1.05 * sag`` of the zone's (the assumption the margin
itself rests on); and :func:`nfz.inflate` grows a zone by at most ``planar_margin / cos(3 pi / 64)`` (1.1
% more).  So a curve inside a frame's disk that keeps the true clearance ``info["comparison_margin"]`` of
that frame's route (about ``1.011 * margin * k + 2.1 * sag``; ``nfz.geo._feasible_margin``) from every
zone is feasible in that frame's planar problem, and there its planar length is at most ``k`` times its
true length, which is at most its planar length in the frame it was planned in.  Let ``P+`` be
plan_lonlat's route with margin ``T.info["comparison_margin"]``, and ``T+`` the tile's route with margin
``P.info["comparison_margin"]``.  Then, whenever ``P+`` lies in the tile's disk and ``T+`` in the trip's
(the trip's disk holds its ellipse-pruned region, which only drops curves longer than P's quick route):

    geodesic_length(T) <= len(T) <= k_T * len(P+)     and     geodesic_length(P) <= len(P) <= k_P * len(T+).

At a single margin no such bound holds: the two frames ask for planar margins that differ by the frames'
stretch and edge bend (millimetres to a metre), so the route of the frame asking more can be longer by
more than the stretch, and by a whole detour where a corridor between zones is open in one frame and
closed in the other.  Measured on trips across zones of the real maps (``python -m
evaluation.frame_bound``, margin 150 m; 28 in London, 28 in Switzerland, 26 in the UK file): T and P
differ by at most 1.0e-4, 2.0e-5 and 1.9e-4 relative (T the longer, but for 1.4e-8); the bound holds with
at least 2.0e-4 to spare; the naive ``len(T) <= k_T * len(P)`` fails on 2, 6 and 7 of them.

A prepared airspace is saved with :meth:`Airspace.save` and read with :meth:`Airspace.load` (a versioned
file; a foreign, corrupted or stale file raises :class:`AirspaceFileError`).  Batches are planned by
:meth:`Airspace.routes`, in this process, on local worker processes or on a Dask cluster
(:mod:`nfz.fleet`); every trip gets a :class:`TripOutcome`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import pickle
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from pyproj import Transformer
from shapely.geometry import Polygon

from ._checks import as_lonlat, check_margin
from .errors import (
    AirspaceFileError,
    EndpointInZoneError,
    InvalidArgumentError,
    InvalidTypeError,
    NFZError,
    NoPathError,
    ProjectionError,
    UnsafeRouteError,
)
from .filters import filter_zones
from .geo import (
    _GEOD,
    MAX_RADIUS,
    GeoRoute,
    LocalFrame,
    _densify,
    _feasible_margin,
    _frame_zones,
    _lonlat_endpoint_error,
    _planar_margin,
    _within_reach,
    check_lonlat_route,
    plan_lonlat,
)
from .ondemand import OnDemandGraph
from .predicates import orient2d_many
from .route import Route
from .semantics import authorised_zones, obstacles
from .validation import validate_route
from .visibility import VisibilityGraph
from .zones import Zone, as_zones

__all__ = ["FORMAT_VERSION", "GRAPHS", "REASONS", "Airspace", "AirspaceFileError", "TripOutcome"]

#: Version of the file format of :meth:`Airspace.save`.
FORMAT_VERSION = 1
_MAGIC = b"PAVNAV-AIRSPACE\n"
#: The values of :attr:`TripOutcome.reason`.
REASONS = ("no-path", "endpoint-in-zone", "bad-input", "too-far", "unsafe", "error")
#: Modules whose objects a saved airspace holds: a file prepared by other code is stale.
_FINGERPRINTED = (
    "airspace",
    "geo",
    "visibility",
    "ondemand",
    "_lazy",
    "_rings",
    "_tangency",
    "zones",
    "predicates",
    "route",
    "validation",
    "_checks",
)
#: The values of ``Airspace(graph=...)``.
GRAPHS = ("auto", "eager", "lazy")
#: With ``graph="auto"``, a tile of more nodes than this gets an :class:`OnDemandGraph` (measured:
#: ``evaluation/prepare_scaling.py``, see RESULTS.md "Preparation that scales").
_LAZY_MIN_NODES = 3000
_ECEF = Transformer.from_crs("EPSG:4326", "EPSG:4978", always_xy=True)
_M_PER_DEG = 111_320.0


@dataclass(frozen=True, eq=False)
class TripOutcome:
    """What became of one trip of a batch: a route, or the typed reason it was refused.

    Attributes
    ----------
    id : object
        The trip's id (its index in the batch unless ids were given).
    start, goal : (lon, lat) tuple, or None when not readable
    route : GeoRoute or None
        The route when one was planned.
    reason : str or None
        ``None`` for a route, else one of :data:`REASONS`: ``"no-path"`` (zones separate the ends),
        ``"endpoint-in-zone"`` (inside or within the margin of a zone), ``"bad-input"`` (not finite
        lon/lat), ``"too-far"`` (beyond one frame's ``max_radius``), ``"unsafe"`` (a route failed the
        independent check: a defect), ``"error"`` (any other exception: a defect).
    message : str
        The error's message ("" for a route).
    seconds : float
        Wall time spent on the trip.
    cpu_seconds : float
        CPU time of the planning process spent on the trip (what it costs on a machine of one's own).
    """

    id: Any
    start: tuple[float, float] | None
    goal: tuple[float, float] | None
    route: GeoRoute | None = None
    reason: str | None = None
    message: str = ""
    seconds: float = 0.0
    cpu_seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.route is not None


def _reason(err: BaseException) -> str:
    if isinstance(err, EndpointInZoneError):
        return "endpoint-in-zone"
    if isinstance(err, NoPathError):
        return "no-path"
    if isinstance(err, ProjectionError):
        return "too-far"
    if isinstance(err, UnsafeRouteError):
        return "unsafe"
    if isinstance(err, InvalidArgumentError | InvalidTypeError):
        return "bad-input"
    return "error"


def _region_radius(half: float) -> float:
    """The radius of :func:`plan_lonlat`'s default planning disk for a trip of length ``2 * half``."""
    return half + max(half, 20_000.0)


def _reach(z: Zone) -> float:
    """The longest edge of a zone in (approximate) metres, computed as :func:`plan_lonlat` does."""
    verts = shapely.get_coordinates(z.geometry)
    edges = np.diff(verts, axis=0)
    return float(
        np.max(
            np.hypot(edges[:, 0] * _M_PER_DEG * np.cos(np.radians(verts[:-1, 1])), edges[:, 1] * _M_PER_DEG)
        )
    )


@dataclass(eq=False)
class _Tile:
    """A planning frame prepared once: projected zones, planar margin, visibility graph."""

    key: tuple[int, int, int]
    frame: LocalFrame
    radius: float
    region: Polygon
    planar_margin: float
    scale_bound: float
    sag: float
    zones: tuple[Zone, ...]  # lon/lat, the obstacles of this tile
    projected: tuple[Zone, ...]  # the same in the frame's metres (not inflated)
    graph: VisibilityGraph
    seconds: float
    ids: tuple[int, ...] = ()  # the indices of ``zones`` in the airspace's zones
    _tree: Any = field(default=None, repr=False)

    @property
    def tree(self) -> shapely.STRtree:
        if self._tree is None:
            self._tree = shapely.STRtree([z.geometry for z in self.projected])
        return self._tree

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_tree": None}


class Airspace:
    """Lon/lat zones prepared once for many exact routes: filtered, indexed, projected, inflated.

    Parameters
    ----------
    zones : iterable of Zone (for example a :class:`nfz.io.ZoneFile`), in lon/lat degrees
    margin : float, default 0.0
        Clearance in true metres, held over the whole map.
    altitude, altitude_ref, ground, when, restrictions :
        Filters of :func:`nfz.filter_zones`, applied once (``None``: every zone is an obstacle, as for
        :func:`plan_lonlat` given the whole file).
    profile : str, default "strict"
        Operation profile (:data:`nfz.PROFILES`): which zone categories are obstacles, as in
        :func:`nfz.obstacles`.
    authorised : iterable of str
        Zone names, identifiers or categories made passable (:func:`nfz.obstacles`); each must match a
        zone of ``zones`` (before the filters: an authorised zone the filters leave out is no error).
    select : callable, optional
        ``zones -> zones``, applied last, after the filters, the profile and the authorisations.
    tiles : bool, default True
        Plan in prepared tiles; ``False`` plans each trip with :func:`plan_lonlat` in its own frame (the
        index still finds the zones near it).
    tile_radius : float, default 150,000
        Metres: the planning disk of the largest tiles.  Tiles come in levels of radius ``tile_radius``,
        half that, and so on down to 20 km, each level's grid points half its radius apart; a trip
        plans in the smallest tile that holds its planning disk (trips up to about
        ``0.64 * tile_radius`` long), so short trips use small, quickly prepared tiles.
    densify : float, default 1000.0
        Longest segment (metres) of the lon/lat output, as :func:`plan_lonlat`.
    max_radius : float, default 1,000 km
        As :func:`plan_lonlat`, for the trips planned in their own frame.
    graph : {"auto", "eager", "lazy"}, default "auto"
        A tile's planner: ``"eager"`` a :class:`VisibilityGraph` (every edge built with the tile, then
        quick queries), ``"lazy"`` an :class:`OnDemandGraph` (edges found per query: no preparation to
        speak of, slower queries), ``"auto"`` the lazy one for tiles of more than ``_LAZY_MIN_NODES``
        nodes (dense tiles, whose eager preparation would take minutes).  The routes' lengths are the
        same either way.

    Raises
    ------
    InvalidArgumentError
        For a bad margin, tile radius, densify step or ``graph``, or filter arguments.
    InvalidTypeError
        If ``select`` is not callable.

    Time complexity: O(V) to index V zone vertices; a tile costs what :class:`VisibilityGraph` costs on
    its zones, once; a query in a tile is :meth:`VisibilityGraph.waypoints` plus an exact check on the
    zones near the route.

    Examples
    --------
    >>> box = Zone([(6.60, 46.50), (6.62, 46.50), (6.62, 46.52), (6.60, 46.52)], name="box")
    >>> air = Airspace([box], margin=100)
    >>> r = air.route((6.59, 46.51), (6.63, 46.51))
    >>> round(r.geodesic_length) > 3100, r.planner, r.info["frame"]
    (True, 'visibility', 'tile')
    """

    def __init__(
        self,
        zones: Any,
        /,
        *,
        margin: float = 0.0,
        altitude: float | tuple[float, float] | None = None,
        altitude_ref: str = "AGL",
        ground: Any = None,
        when: datetime | None = None,
        restrictions: Iterable[str] | None = None,
        profile: str = "strict",
        authorised: Iterable[str] = (),
        select: Callable[[tuple[Zone, ...]], Iterable[Zone]] | None = None,
        tiles: bool = True,
        tile_radius: float = 150_000.0,
        densify: float = 1000.0,
        max_radius: float = MAX_RADIUS,
        graph: str = "auto",
    ) -> None:
        t0 = time.perf_counter()
        self.margin = check_margin(margin)
        if graph not in GRAPHS:
            raise InvalidArgumentError(
                f"`graph` must be one of {', '.join(map(repr, GRAPHS))}, but found {graph!r}."
            )
        self.graph = graph
        for name, value in (("tile_radius", tile_radius), ("densify", densify), ("max_radius", max_radius)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < math.inf:
                raise InvalidArgumentError(
                    f"`{name}` must be a positive finite number of metres, but found {value!r}."
                )
        if not 20_000.0 <= tile_radius <= max_radius:
            raise InvalidArgumentError(
                f"`tile_radius` must be between 20 km and `max_radius` ({max_radius:g} m), "
                f"but found {tile_radius!r}."
            )
        if select is not None and not callable(select):
            raise InvalidTypeError(f"`select` must be a callable zones -> zones, but found {select!r}.")
        self.tiles = bool(tiles)
        self.tile_radius = float(tile_radius)
        self.densify = float(densify)
        self.max_radius = float(max_radius)
        given = as_zones(zones)
        if isinstance(authorised, str):
            authorised = [authorised]
        authorised = tuple(authorised)
        passable = {id(given[i]) for i in authorised_zones(given, authorised)} if authorised else set()
        zs = filter_zones(
            given,
            altitude=altitude,
            altitude_ref=altitude_ref,
            ground=ground,
            when=when,
            restrictions=restrictions,
        )
        zs = tuple(z for z in obstacles(zs, profile=profile) if id(z) not in passable)
        self.profile, self.authorised = str(profile), authorised
        if select is not None:
            zs = as_zones(select(zs), argument="select(zones)")
        self.zones: tuple[Zone, ...] = tuple(zs)
        coords = [shapely.get_coordinates(z.geometry) for z in self.zones]
        self._offsets = np.cumsum([0, *(len(c) for c in coords)])[:-1].astype(np.intp)
        allc = np.concatenate(coords) if coords else np.zeros((0, 2))
        x, y, zc = _ECEF.transform(allc[:, 0], allc[:, 1], np.zeros(len(allc)))
        self._ecef = np.column_stack([x, y, zc])
        self._reach = np.array([_reach(z) for z in self.zones], dtype=np.float64)
        self._tiles: dict[tuple[int, int, int], _Tile] = {}
        self._tree_ll: shapely.STRtree | None = None
        self._index: dict[int, int] | None = None
        self.timings = {"index": time.perf_counter() - t0}

    # ----------------------------------------------------------------------------------------------
    # Pickling (worker shipping, save/load): the STRtrees are rebuilt on demand.

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_tree_ll": None, "_index": None}

    # Outcomes cross process boundaries without their frames and zones (a pyproj frame costs ~10 ms to
    # unpickle): the receiving side, which holds the same prepared airspace, puts its own back.

    def _pack(self, o: TripOutcome) -> tuple[TripOutcome, tuple[Any, ...] | None]:
        r = o.route
        if r is None:
            return o, None
        if self._index is None:
            self._index = {id(z): i for i, z in enumerate(self.zones)}
        ids = [self._index[id(z)] for z in r.zones]
        tiled = r.info.get("frame") == "tile"
        bare = TripOutcome(o.id, o.start, o.goal, None, o.reason, o.message, o.seconds, o.cpu_seconds)
        centre = None if tiled else tuple(r.frame.centre.tolist())
        return bare, (r.waypoints, r.metric, r.margin, ids, None if tiled else r.region, dict(r.info), centre)

    def _unpack(self, packed: tuple[TripOutcome, tuple[Any, ...] | None]) -> TripOutcome:
        bare, data = packed
        if data is None:
            return bare
        waypoints, metric, margin, ids, region, info, centre = data
        if centre is None:
            tile = self.tile(info["tile"])
            frame, region = tile.frame, tile.region
        else:
            frame = LocalFrame(*centre)
        route = GeoRoute(waypoints, metric, frame, margin, tuple(self.zones[i] for i in ids), region, info)
        return dataclasses.replace(bare, route=route)

    def __repr__(self) -> str:
        mode = f"tiles of {self.tile_radius / 1e3:g} km" if self.tiles else "a frame per trip"
        return (
            f"Airspace({len(self.zones)} zones, margin {self.margin:g} m, {mode}, "
            f"{len(self._tiles)} tiles prepared)"
        )

    @property
    def prepared(self) -> tuple[tuple[int, int, int], ...]:
        """The keys of the tiles prepared so far."""
        return tuple(self._tiles)

    @property
    def _lonlat_tree(self) -> shapely.STRtree:
        if self._tree_ll is None:
            self._tree_ll = shapely.STRtree([z.geometry for z in self.zones])
        return self._tree_ll

    # ----------------------------------------------------------------------------------------------
    # The index

    def _near(self, centre: NDArray[np.float64], radius: float, k: float) -> list[int]:
        """Indices, in order, of the zones that :func:`plan_lonlat`'s test could keep for a disk of
        ``radius`` around ``centre`` (scale bound ``k``): a superset of them, never missing one."""
        if not self.zones:
            return []
        x, y, zc = _ECEF.transform(centre[0], centre[1], 0.0)
        d2 = np.sum((self._ecef - np.array([x, y, zc])) ** 2, axis=1)
        chord = np.sqrt(np.minimum.reduceat(d2, self._offsets))
        # Chords are shorter than geodesics: a zone is far for plan_lonlat when its nearest vertex is
        # farther (geodesically) than this; its nearest chord being farther still (with 1 m for rounding)
        # makes it so.
        limit = radius + self.margin * k * 1.01 + self._reach * 1.01 + 1_000.0 + 1.0
        keep = chord <= limit
        for turn in (-360.0, 0.0, 360.0):  # zones holding the whole disk hold its centre
            pt = shapely.Point(centre[0] + turn, centre[1])
            keep[self._lonlat_tree.query(pt, predicate="covered_by")] = True
        return np.flatnonzero(keep).tolist()

    def _nearby_lonlat(self, lonlat: NDArray[np.float64]) -> list[Zone]:
        """The zones whose lon/lat box meets the route's box grown by more than
        :func:`check_lonlat_route` clips to: checking only these is checking all."""
        (x0, y0), (x1, y1) = lonlat.min(axis=0), lonlat.max(axis=0)
        lat = max(abs(y0), abs(y1)) + 0.1
        pad = 0.05 + 4.0 / (_M_PER_DEG * max(math.cos(math.radians(min(lat, 89.9))), 1e-3))
        found: set[int] = set()
        for turn in (-360.0, 0.0, 360.0):
            box = shapely.box(x0 - pad + turn, y0 - pad, x1 + pad + turn, y1 + pad)
            found.update(self._lonlat_tree.query(box).tolist())
        return [self.zones[i] for i in sorted(found)]

    # ----------------------------------------------------------------------------------------------
    # Tiles

    @property
    def levels(self) -> tuple[float, ...]:
        """The tile radii (metres), largest first: ``tile_radius`` halved while it stays >= 20 km."""
        out = [self.tile_radius]
        while out[-1] / 2 >= 20_000.0:
            out.append(out[-1] / 2)
        return tuple(out)

    def _key(self, level: int, lon: float, lat: float) -> tuple[int, int, int]:
        """The grid point of ``level`` nearest (lon, lat): rows every half the level's radius of latitude,
        columns every half its radius along the row's parallel."""
        step = self.levels[level] / 2 / _M_PER_DEG
        i = round(lat / step)
        lat_c = max(min(i * step, 89.0), -89.0)
        dlon = step / math.cos(math.radians(lat_c))
        lon = (lon + 180.0) % 360.0 - 180.0
        return level, i, round(lon / dlon)

    def _centre(self, key: tuple[int, int, int]) -> tuple[float, float]:
        step = self.levels[key[0]] / 2 / _M_PER_DEG
        lat_c = max(min(key[1] * step, 89.0), -89.0)
        dlon = step / math.cos(math.radians(lat_c))
        return key[2] * dlon, lat_c

    def tile(self, key: tuple[int, int, int], /) -> _Tile:
        """The tile at grid ``key`` (level, row, column), prepared on first use."""
        found = self._tiles.get(key)
        if found is None:
            found = self._tiles[key] = self._prepare_tile(key)
        return found

    def _prepare_tile(self, key: tuple[int, int, int]) -> _Tile:
        t0 = time.perf_counter()
        frame = LocalFrame(*self._centre(key))
        radius = self.levels[key[0]]
        k = frame.scale_bound(radius * 1.01)
        region = shapely.Point(0.0, 0.0).buffer(radius, quad_segs=16)
        # plan_lonlat's own choice of zones (nfz.geo._frame_zones) on the index's superset of them: the
        # tile's planar problem is plan_lonlat(..., frame=frame, region=radius)'s, bit for bit.
        near = self._near(frame.centre, radius, k)
        kept, metrics, sag = _frame_zones(frame, radius, tuple(self.zones[i] for i in near), self.margin, k)
        planar_margin = _planar_margin(self.margin, k, sag)
        used, projected = [], []
        for j in _within_reach(metrics, region, planar_margin, radius):
            i = near[kept[j]]
            z = self.zones[i]
            used.append(i)
            projected.append(Zone(metrics[j], name=z.name, properties=z.properties))
        graph = _tile_graph(projected, planar_margin, region, self.graph)
        return _Tile(
            key,
            frame,
            radius,
            region,
            planar_margin,
            k,
            sag,
            tuple(self.zones[i] for i in used),
            tuple(projected),
            graph,
            time.perf_counter() - t0,
            tuple(used),
        )

    def _adopt(self, tile: _Tile) -> None:
        """Keep a tile prepared elsewhere (by a worker), with this airspace's own zone objects."""
        tile.zones = tuple(self.zones[i] for i in tile.ids)
        self._tiles[tile.key] = tile

    def _tile_for(self, p0: NDArray[np.float64], p1: NDArray[np.float64]) -> tuple[int, int, int] | None:
        """The key of the smallest tile whose disk holds the trip's planning disk, or ``None`` when it
        needs a frame of its own."""
        if not self.tiles:
            return None
        az, _, dist = _GEOD.inv(p0[0], p0[1], p1[0], p1[1])
        lon, lat, _ = _GEOD.fwd(p0[0], p0[1], az, dist / 2)
        need = _region_radius(dist / 2)
        for level in range(len(self.levels) - 1, -1, -1):
            key = self._key(level, lon, lat)
            c = self._centre(key)
            off = float(_GEOD.inv(c[0], c[1], lon, lat)[2])
            if off + need <= self.levels[level] * (1 - 1e-9):
                return key
        return None

    def prepare(self, pairs: Iterable[tuple[ArrayLike, ArrayLike]] | None = None, /) -> Airspace:
        """Prepare the tiles that these trips need (with ``None``, every tile of the largest level
        meeting the zones' extent); returns ``self``.  Trips that are malformed or plan in a frame of
        their own are passed over.  (:meth:`routes` on several workers prepares them there.)"""
        for key in self.missing(pairs):
            self.tile(key)
        return self

    def missing(
        self, pairs: Iterable[tuple[ArrayLike, ArrayLike]] | None = None, /
    ) -> list[tuple[int, int, int]]:
        """The keys of the tiles :meth:`prepare` would prepare, in that order."""
        keys: dict[tuple[int, int, int], None] = {}
        if pairs is None:
            if self.tiles and self.zones:
                x0, y0, x1, y1 = shapely.total_bounds([z.geometry for z in self.zones])
                step = self.tile_radius / 2 / _M_PER_DEG
                for i in range(math.floor(y0 / step), math.ceil(y1 / step) + 1):
                    lat = max(min(i * step, 89.0), -89.0)
                    dlon = step / math.cos(math.radians(lat))
                    for j in range(math.floor(x0 / dlon), math.ceil(x1 / dlon) + 1):
                        keys[(0, i, j)] = None
        else:
            for a, b in pairs:
                try:
                    key = self._tile_for(as_lonlat(a, "start"), as_lonlat(b, "goal"))
                except NFZError:
                    continue
                if key is not None:
                    keys[key] = None
        return [k for k in keys if k not in self._tiles]

    # ----------------------------------------------------------------------------------------------
    # Routes

    def route(self, start: ArrayLike, goal: ArrayLike, /) -> GeoRoute:
        """The exact shortest route from ``start`` to ``goal`` (lon/lat), margins held in true metres.

        Returns
        -------
        GeoRoute
            As :func:`plan_lonlat`'s; ``info["frame"]`` is ``"tile"`` (with ``info["tile"]``, its key)
            or ``"trip"`` (planned by :func:`plan_lonlat` in a frame centred on the trip).  A tile route is
            the exact optimum in the tile's frame and disk: ``plan_lonlat(start, goal, self.zones,
            margin=self.margin, frame=tile.frame, region=tile.radius)``, bit for bit on an eager tile, to
            1e-12 in length on a lazy one; against plan_lonlat's trip-centred route it obeys the bound
            between frames of the module docstring.  Either kind keeps the margin in true metres.

        Raises
        ------
        InvalidArgumentError
            For endpoints that are not finite lon/lat.
        EndpointInZoneError
            If an endpoint lies in a zone or within the margin of one (named, in lon/lat).
        NoPathError
            If zones separate the endpoints within the planning disk.
        ProjectionError
            For a trip too long for one frame (``max_radius``).
        UnsafeRouteError
            If the route fails :func:`check_lonlat_route` (a defect).
        """
        p0, p1 = as_lonlat(start, "start"), as_lonlat(goal, "goal")
        key = self._tile_for(p0, p1)
        if key is None:
            return self._route_trip(p0, p1)
        return self._route_tile(self.tile(key), p0, p1)

    def _route_trip(self, p0: NDArray[np.float64], p1: NDArray[np.float64]) -> GeoRoute:
        frame = LocalFrame.between(p0, p1)
        half = float(frame.distance(p0)[0])
        radius = _region_radius(half)
        if radius > self.max_radius:  # plan_lonlat raises it; without scanning the zones first
            return plan_lonlat(p0, p1, [], margin=self.margin, max_radius=self.max_radius)
        near = [self.zones[i] for i in self._near(frame.centre, radius, frame.scale_bound(radius * 1.01))]
        route = plan_lonlat(
            p0, p1, near, margin=self.margin, densify=self.densify, max_radius=self.max_radius
        )
        return GeoRoute(
            route.waypoints,
            route.metric,
            route.frame,
            route.margin,
            route.zones,
            route.region,
            {**route.info, "frame": "trip"},
        )

    def _route_tile(self, tile: _Tile, p0: NDArray[np.float64], p1: NDArray[np.float64]) -> GeoRoute:
        frame = tile.frame
        s, g = frame.forward(np.stack([p0, p1]))
        t0 = time.perf_counter()
        try:
            waypoints = tile.graph.waypoints(s, g)
        except EndpointInZoneError as err:
            zone = err.zone
            if zone in tile.graph.zones:
                zone = tile.zones[tile.graph.zones.index(zone)]
            raise _lonlat_endpoint_error(err, p0, p1, zone, self.margin) from err
        except NoPathError as err:
            raise NoPathError(
                f"no route inside the {tile.radius / 1e3:.0f} km tile {tile.key} with margin "
                f"{self.margin:g} m ({len(tile.zones)} zones): {err}"
            ) from err
        t1 = time.perf_counter()
        # Exact verification against the zones within reach of the route (the others are farther than
        # the margin by more than 1 % and 1 m, in floating point).
        line = shapely.LineString(waypoints) if len(waypoints) > 1 else shapely.Point(waypoints[0])
        near = tile.tree.query(line, predicate="dwithin", distance=tile.planar_margin * 1.01 + 1.0)
        near = np.sort(near)
        checked = [tile.projected[i] for i in near]
        violations = validate_route(waypoints, checked, margin=tile.planar_margin)
        if violations:
            raise NoPathError(
                f"the tile's visibility graph returned an invalid route: {violations[0].detail}",
                zones=tuple(dict.fromkeys(v.zone for v in violations)),
            )
        # The region is a convex polygon (counter-clockwise): the route stays in it when its waypoints
        # do, decided exactly (orientation of each waypoint against each edge).
        ring = shapely.get_coordinates(tile.region.exterior)
        if not tile.region.exterior.is_ccw:
            ring = ring[::-1]
        sides = orient2d_many(ring[:-1, None, :], ring[1:, None, :], waypoints[None, :, :])
        if np.any(sides < 0):
            raise NoPathError(f"the tile's visibility graph returned a route leaving the tile {tile.key}")
        t2 = time.perf_counter()
        metric = Route(
            waypoints,
            planner="visibility",
            timings={"plan": t1 - t0, "verify": t2 - t1},
            info={"nodes": len(tile.graph.nodes), "violations": []},
        )
        dense = _densify(metric.waypoints, self.densify)
        lonlat = frame.inverse(dense)
        lon0 = frame.centre[0]
        for i, p in ((0, p0), (-1, p1)):  # the endpoints bit for bit, longitude unwrapped like the rest
            lonlat[i] = p
            if abs(p[0] - lon0) > 180.0:
                lonlat[i, 0] = lon0 + (p[0] - lon0 + 180.0) % 360.0 - 180.0
        t3 = time.perf_counter()
        check_lonlat_route(lonlat, self._nearby_lonlat(lonlat))  # the zones as given, in a frame of its own
        info = {
            "frame": "tile",
            "tile": tile.key,
            "check_seconds": time.perf_counter() - t3,
            "planar_margin": tile.planar_margin,
            "scale_bound": tile.scale_bound,
            "edge_sag": tile.sag,
            "comparison_margin": _feasible_margin(tile.planar_margin, tile.sag),
            "region_radius": tile.radius,
            "zones": len(checked),
        }
        used = tuple(tile.zones[i] for i in near)
        return GeoRoute(lonlat, metric, frame, self.margin, used, tile.region, info)

    def outcome(self, trip_id: Any, start: Any, goal: Any, /) -> TripOutcome:
        """:meth:`route` for one trip of a batch, never raising: the route or the typed reason."""
        t0, c0 = time.perf_counter(), time.process_time()
        ends: list[tuple[float, float] | None] = []
        for value in (start, goal):
            try:
                ends.append(tuple(float(v) for v in value))  # type: ignore[arg-type]
            except (TypeError, ValueError):
                ends.append(None)
        route, reason, message = None, None, ""
        try:
            route = self.route(start, goal)
        except Exception as err:  # one trip's failure never loses the others
            reason = _reason(err)
            message = str(err) if reason != "error" else f"{type(err).__name__}: {err}"
        t, c = time.perf_counter() - t0, time.process_time() - c0
        return TripOutcome(trip_id, ends[0], ends[1], route, reason, message, t, c)

    def routes(
        self,
        pairs: Iterable[Any],
        /,
        *,
        ids: Sequence[Any] | None = None,
        workers: int = 1,
        scheduler: Any = None,
        chunksize: int | None = None,
    ) -> list[TripOutcome]:
        """Plan a batch of trips; one :class:`TripOutcome` per trip, in the order given.

        Parameters
        ----------
        pairs : iterable of (start, goal)
            Lon/lat endpoints; a malformed trip gets reason ``"bad-input"``, the others still plan.
        ids : sequence, optional
            One id per trip (default: its index).
        workers : int, default 1
            Local processes (1: this process).  Ignored with ``scheduler``.
        scheduler : str or distributed.Client, optional
            A Dask scheduler address (``"tcp://host:8786"``) or client: the trips run on that cluster.
        chunksize : int, optional
            Trips per task (default: about 4 tasks per worker, at most 200 trips).

        Returns
        -------
        list of TripOutcome
            The same whatever the executor: each trip's result depends only on the prepared airspace.

        Raises
        ------
        InvalidArgumentError
            For ``ids`` of another length than ``pairs`` or repeated, or a bad ``workers``/``chunksize``.

        Every tile the trips need is prepared first (on the workers when there are several, then gathered
        here, so this airspace keeps them) and the airspace is shipped once to each worker (process
        initialiser, or a Dask broadcast).
        """
        from .fleet import iter_batch

        trips = _as_trips(pairs, ids)
        done = iter_batch(self, trips, workers=workers, scheduler=scheduler, chunksize=chunksize)
        found = {o.id: o for o in done}
        return [found[t[0]] for t in trips]

    # ----------------------------------------------------------------------------------------------
    # Files

    def save(self, path: str | Path, /) -> None:
        """Write the prepared airspace (zones, index and every tile prepared so far) to ``path``.

        The file is a header line, a JSON line (format version, code fingerprint, payload digest) and a
        pickle.  Load only files you trust: reading a pickle can run code.
        """
        payload = pickle.dumps(self, protocol=pickle.HIGHEST_PROTOCOL)
        header = {
            "format": FORMAT_VERSION,
            "code": _fingerprint(),
            "sha256": hashlib.sha256(payload).hexdigest(),
            "zones": len(self.zones),
            "tiles": len(self._tiles),
            "margin": self.margin,
        }
        with open(path, "wb") as f:
            f.write(_MAGIC + json.dumps(header).encode() + b"\n" + payload)

    @classmethod
    def load(cls, path: str | Path, /) -> Airspace:
        """Read an airspace written by :meth:`save`.

        Raises
        ------
        AirspaceFileError
            If the file is not an airspace file, is corrupted, or was written by another format version
            or by other code (stale: prepare it again).
        OSError
            If it cannot be read.
        """
        with open(path, "rb") as f:
            data = f.read()
        if not data.startswith(_MAGIC):
            raise AirspaceFileError(
                f"`path` {str(path)!r} is not a pavnav airspace file: it starts with {data[:16]!r}, "
                f"not {_MAGIC!r}."
            )
        line, _, payload = data[len(_MAGIC) :].partition(b"\n")
        try:
            header = json.loads(line)
            version, code, digest = header["format"], header["code"], header["sha256"]
        except (ValueError, KeyError, TypeError) as err:
            raise AirspaceFileError(
                f"`path` {str(path)!r}: corrupted airspace header {line[:80]!r}."
            ) from err
        if version != FORMAT_VERSION:
            raise AirspaceFileError(
                f"`path` {str(path)!r} has airspace format {version!r}, but this nfz reads format "
                f"{FORMAT_VERSION}: prepare it again."
            )
        if code != _fingerprint():
            raise AirspaceFileError(
                f"`path` {str(path)!r} is stale: it was prepared by other nfz code (fingerprint "
                f"{str(code)[:12]}, this is {_fingerprint()[:12]}): prepare it again."
            )
        if hashlib.sha256(payload).hexdigest() != digest:
            raise AirspaceFileError(
                f"`path` {str(path)!r} is corrupted: its payload does not match the digest in its header."
            )
        try:
            obj = pickle.load(io.BytesIO(payload))
        except Exception as err:
            raise AirspaceFileError(f"`path` {str(path)!r} is corrupted: {err}") from err
        if not isinstance(obj, cls):
            raise AirspaceFileError(f"`path` {str(path)!r} holds a {type(obj).__name__}, not an Airspace.")
        return obj


def _tile_graph(zones: Sequence[Zone], margin: float, region: Polygon, choice: str) -> VisibilityGraph:
    """A tile's planner as ``Airspace(graph=choice)`` says: eager, lazy, or by the node count."""
    if choice == "eager":
        return VisibilityGraph(zones, margin=margin, boundary=region)
    lazy = OnDemandGraph(zones, margin=margin, boundary=region)
    if choice == "lazy" or len(lazy.nodes) > _LAZY_MIN_NODES:
        return lazy
    return VisibilityGraph(zones, margin=margin, boundary=region)


def _fingerprint() -> str:
    """A digest of the source of the modules whose objects a saved airspace holds."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in _FINGERPRINTED:
        h.update(name.encode() + b"\0" + (here / f"{name}.py").read_bytes())
    return h.hexdigest()


def _as_trips(pairs: Iterable[Any], ids: Sequence[Any] | None) -> list[tuple[Any, Any, Any]]:
    """``(id, start, goal)`` per trip; a trip that is not a pair keeps its place (planned as bad input)."""
    items = list(pairs)
    if ids is None:
        ids = list(range(len(items)))
    elif len(ids) != len(items):
        raise InvalidArgumentError(
            f"`ids` must have one id per trip ({len(items)}), but found {len(ids)} ids."
        )
    seen: dict[Any, int] = {}
    for k, i in enumerate(ids):
        if i in seen:
            raise InvalidArgumentError(f"`ids` must be unique, but found {i!r} at {seen[i]} and {k}.")
        seen[i] = k
    out = []
    for i, item in zip(ids, items, strict=True):
        try:
            a, b = item
        except (TypeError, ValueError):
            a, b = item, None
        out.append((i, a, b))
    return out


def iter_outcomes(airspace: Airspace, trips: Iterable[tuple[Any, Any, Any]]) -> Iterator[TripOutcome]:
    """:meth:`Airspace.outcome` over ``(id, start, goal)`` trips, in order (the worker's loop)."""
    for i, a, b in trips:
        yield airspace.outcome(i, a, b)
