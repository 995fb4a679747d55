"""Real trips on real airspace: :func:`plan_trip` plans under an operation profile with authorisations
over the whole flight window, and :func:`check_coverage` refuses endpoints that look swapped or lie
outside a file's coverage.

:func:`nfz.plan_lonlat` calls :func:`plan_trip` when it is given ``profile``, ``authorised`` or
``departure``.  The obstacles are :func:`nfz.obstacles` of the zones; the route is then checked exactly
against those remaining obstacles (:func:`nfz.check_lonlat_route`, inside :func:`nfz.plan_lonlat`).

The flight window: a zone is an obstacle if it is active at any moment from ``departure`` to the
arrival at ``speed``.  The window starts as the straight-line flight; when the planned route arrives
later, the window grows to that arrival and the route is planned again.  The obstacles only grow with
the window, and a route planned around the same obstacles is the same route, so the iteration stops
(after at most one more round than there are zones whose activity changes in the growing window), with
a route whose own window lies inside the window its obstacles were chosen for.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Iterable, Sequence
from datetime import datetime, timedelta
from typing import TYPE_CHECKING, Any

from pyproj import Geod
from shapely.geometry import LineString

from ._checks import as_lonlat
from .errors import EndpointInZoneError, InvalidArgumentError, NoPathError, OutsideCoverageError
from .semantics import PROFILES, Profile, describe, get_profile, obstacles
from .zones import Zone, as_zones

if TYPE_CHECKING:
    from .geo import GeoRoute

__all__ = [
    "DEFAULT_SPEED",
    "LonLatWarning",
    "OutsideCoverageError",
    "OutsideCoverageWarning",
    "allow_hint",
    "check_coverage",
    "check_swapped",
    "plan_trip",
    "warn_if_lonlat",
    "warn_if_outside",
]

#: Cruise speed (m/s) assumed for the flight window when none is given: 15 m/s (54 km/h), slow for a
#: PAV, so the window errs long (more zones count as active).
DEFAULT_SPEED = 15.0
#: An endpoint is outside a file's coverage when it is farther than this (km) from the file's bounding
#: box, or than a tenth of the box's diagonal if that is more.
COVERAGE_KM = 25.0
_GEOD = Geod(ellps="WGS84")


class LonLatWarning(UserWarning):
    """:func:`nfz.plan` was given what looks like lon/lat degrees with a margin in metres."""


class OutsideCoverageWarning(UserWarning):
    """An endpoint lies outside the coverage of the zone file planned on: zones beyond it are unknown."""


def warn_if_outside(endpoints: dict[str, Sequence[float]], zones: Any, /) -> None:
    """Warn (:class:`OutsideCoverageWarning`) when ``zones`` is a whole :class:`nfz.io.ZoneFile` and an
    endpoint lies outside its coverage (:func:`check_coverage`); the command line refuses such a trip
    unless ``--allow-outside``.  Other zone lists (often filtered) say nothing of the data's extent."""
    from .io import ZoneFile

    if not isinstance(zones, ZoneFile) or zones.bounds is None:
        return
    for text in check_coverage(endpoints, zones.bounds, allow_outside=True):
        warnings.warn(text, OutsideCoverageWarning, stacklevel=3)


def warn_if_lonlat(points: Any, zones: Sequence[Zone], margin: float) -> None:
    """Warn (:class:`LonLatWarning`) when every coordinate of ``points`` (an (n, 2) array) and
    ``zones`` is a plausible lon/lat and ``margin`` (at least 1) exceeds the whole scene's extent: a
    margin in metres on coordinates in degrees, for which :func:`nfz.plan_lonlat` is meant."""
    import numpy as np
    import shapely

    if not margin >= 1.0:
        return
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if zones:
        b = shapely.total_bounds([z.geometry for z in zones])
        pts = np.vstack([pts, b.reshape(2, 2)])
    lonlat = np.all(np.abs(pts[:, 0]) <= 180) and np.all(np.abs(pts[:, 1]) <= 90)
    span = float(np.max(np.ptp(pts, axis=0)))
    if lonlat and margin > span:
        warnings.warn(
            f"the coordinates look like lon/lat degrees (all within +-180, +-90, spanning {span:.3g}) "
            f"but `margin` is {margin:g}, more than the whole scene: for margins in metres on lon/lat "
            "zones use nfz.plan_lonlat",
            LonLatWarning,
            stacklevel=3,
        )


def _key(zone: Zone) -> str:
    """What ``authorised`` should name to make ``zone`` passable: its name, identifier or category."""
    if zone.name:
        return zone.name
    for k in ("identifier", "ident", "id"):
        if zone.properties.get(k):
            return str(zone.properties[k])
    return describe(zone).category


def allow_hint(zones: Zone | Sequence[Zone], profile: str | Profile = "strict", *, cli: bool = False) -> str:
    """How to allow a trip that starts or ends in ``zones``: the authorisations naming them, and the
    profiles under which none of them is an obstacle, as API arguments or (``cli``) command-line flags.

    Examples
    --------
    >>> ctr = Zone([(0, 0), (1, 0), (1, 1)], name="BERN CTR 121.025", properties={"class": "D"})
    >>> allow_hint(ctr, cli=True)
    "add --authorised 'BERN CTR 121.025' (or --profile pav-atc)"
    """
    zs = [zones] if isinstance(zones, Zone) else list(zones)
    keys = list(dict.fromkeys(_key(z) for z in zs))
    current = get_profile(profile).name
    others = [
        p
        for p, prof in PROFILES.items()
        if p != current and not any(prof.is_obstacle(describe(z)) for z in zs)
    ]
    if cli:
        flags = " ".join(f"--authorised {_quote(k)}" for k in keys)
        alt = f" (or --profile {' / '.join(others)})" if others else ""
        return f"add {flags}{alt}"
    alt = f" (or profile={' / '.join(repr(p) for p in others)})" if others else ""
    return f"pass authorised={keys!r}{alt}"


def _quote(text: str) -> str:
    """``text`` quoted for a POSIX shell."""
    return "'" + text.replace("'", "'\\''") + "'"


def _blocking(zones: Sequence[Zone], point: Sequence[float], margin: float) -> list[Zone]:
    """The zones that contain the lon/lat ``point`` or come within ``margin`` metres of it (measured in
    an azimuthal equidistant frame at the point, exact in distance from it): for the hint only."""
    import shapely

    from .geo import LocalFrame

    frame = LocalFrame(float(point[0]), float(point[1]))
    reach = (margin + 2_000.0) / 110_000.0
    wide = reach / max(math.cos(math.radians(float(point[1]))), 1e-3)
    box = shapely.box(point[0] - wide, point[1] - reach, point[0] + wide, point[1] + reach)
    origin = shapely.Point(0.0, 0.0)
    return [
        z
        for z in zones
        if z.geometry.intersects(box) and frame.project(z.geometry).distance(origin) <= margin * (1 + 1e-9)
    ]


def _check_speed(speed: Any) -> float:
    if isinstance(speed, bool) or not isinstance(speed, int | float) or not (0 < speed < math.inf):
        raise InvalidArgumentError(f"`speed` must be a positive number of m/s, but found {speed!r}.")
    return float(speed)


def plan_trip(
    start: Any,
    goal: Any,
    zones: Any,
    /,
    *,
    profile: str | Profile = "strict",
    authorised: Iterable[str] = (),
    departure: datetime | None = None,
    speed: float = DEFAULT_SPEED,
    **options: Any,
) -> GeoRoute:
    """Plan a lon/lat trip around the obstacles of ``profile`` (see :func:`nfz.obstacles`), with
    ``authorised`` zones passable, over the whole flight window from ``departure`` at ``speed``.

    Parameters
    ----------
    start, goal : (lon, lat)
    zones : iterable of Zone in lon/lat degrees, or a GeoDataFrame (reprojected to EPSG:4326)
    profile : str or Profile, default "strict"
    authorised : iterable of str
        Zone names, identifiers or categories (:func:`nfz.semantics.authorised_zones`).
    departure : aware datetime, optional
        ``None`` ignores the zones' times (every zone counts, active or not).
    speed : float, default 15.0
        Cruise speed in m/s: arrival is ``departure + geodesic length / speed``.
    **options
        Passed to :func:`nfz.plan_lonlat` (``margin``, ``planner``, ``region``, ...).

    Returns
    -------
    GeoRoute
        Its ``info`` adds ``profile``, ``authorised`` (the names given), ``obstacles`` (how many zones
        were), ``crossed`` ((zone, why) pairs: the zones that were not obstacles and that the route
        meets, such as the control zones a ``pav-atc`` flight crosses, with ``"profile"``,
        ``"authorised"`` or ``"inactive"``), and with a departure ``window`` (departure,
        arrival) and ``window_rounds``.

    Raises
    ------
    EndpointInZoneError
        If an endpoint lies in (or within the margin of) an obstacle; the message names the zone, its
        category and the authorisation or profile that would allow the trip.
    InvalidArgumentError
        For an unknown profile or authorisation, a bad speed or a naive departure.

    Examples
    --------
    >>> ctr = Zone([(7.40, 46.90), (7.50, 46.90), (7.50, 47.00), (7.40, 47.00)], name="BERN CTR",
    ...            properties={"class": "D"})
    >>> plan_trip((7.45, 46.95), (7.60, 46.95), [ctr])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nfz.errors.EndpointInZoneError: ... (controlled: class D CTR); ...=['BERN CTR'] (or profile='pav-atc').
    >>> round(plan_trip((7.45, 46.95), (7.60, 46.95), [ctr], profile="pav-atc").geodesic_length)
    11419
    """
    from ._geointerface import to_lonlat
    from .filters import _as_utc
    from .geo import plan_lonlat

    prof = get_profile(profile)
    names = [authorised] if isinstance(authorised, str) else list(authorised)
    zs = as_zones(to_lonlat(zones))  # a GeoDataFrame in another CRS: reprojected first
    ends = {"start": as_lonlat(start, "start"), "goal": as_lonlat(goal, "goal")}
    check_swapped(ends, zs)
    warn_if_outside(ends, zones)
    window: tuple[datetime, datetime] | None = None
    speed = _check_speed(speed)  # with or without a departure: a bad value is never ignored
    if departure is not None:
        departure = _as_utc(departure, "departure")
        p, q = as_lonlat(start, "start"), as_lonlat(goal, "goal")
        straight = float(_GEOD.inv(p[0], p[1], q[0], q[1])[2])
        window = (departure, departure + timedelta(seconds=straight / speed))
    rounds = 0
    while True:
        rounds += 1
        obs = obstacles(zs, profile=prof, authorised=names, window=window)
        try:
            route = plan_lonlat(start, goal, obs, **options)
        except EndpointInZoneError as err:
            raise _explained(err, prof, obs, (start, goal), float(options.get("margin", 0.0))) from err
        except NoPathError as err:  # which obstacles were walls: the profile's, at every altitude given
            raise NoPathError(
                f"{str(err).rstrip('.')}; under profile {prof.name!r} {len(obs)} of {len(zs)} zones are "
                "obstacles (a zone counts at every altitude unless the zones were filtered by altitude)",
                route=err.route,
                zones=err.zones,
            ) from err
        if window is None:
            break
        arrival = window[0] + timedelta(seconds=route.geodesic_length / speed)
        if arrival <= window[1]:
            break
        if rounds > len(zs) + 2:  # cannot happen (see the module notes): a guard, not a limit
            raise NoPathError(f"the flight window did not settle after {rounds} rounds")
        window = (window[0], arrival)
    info: dict[str, Any] = {
        **route.info,
        "profile": prof.name,
        "authorised": tuple(names),
        "obstacles": len(obs),
        "crossed": _crossed(route, zs, obs, prof, names),
    }
    if window is not None:
        info["window"] = (window[0], window[0] + timedelta(seconds=route.geodesic_length / speed))
        info["window_rounds"] = rounds
        info["obstacle_window"] = window  # the window the obstacles were chosen for (contains `window`)
    return dataclasses.replace(route, info=info)


def _crossed(
    route: GeoRoute, zones: Sequence[Zone], obstacles: Sequence[Zone], profile: Profile, names: Sequence[str]
) -> tuple[tuple[Zone, str], ...]:
    """The zones given that are not obstacles and that the route's densified lon/lat line meets, each
    with why it is passable: ``"authorised"``, ``"profile"`` (not an obstacle under it) or
    ``"inactive"`` (outside its times for the whole window).  For the record, not a safety check: the
    line's 1 km chords may stray by metres from the route near a zone's boundary."""
    import numpy as np
    import shapely

    from .semantics import authorised_zones

    kept = {id(z) for z in obstacles}
    others = [(i, z) for i, z in enumerate(zones) if id(z) not in kept]
    if not others:
        return ()
    hit = shapely.intersects(LineString(route.waypoints), [z.geometry for _, z in others])
    passable = authorised_zones(zones, names)
    out = []
    for i, z in (others[k] for k in np.flatnonzero(hit)):
        why = (
            "authorised"
            if i in passable
            else "profile"
            if not profile.is_obstacle(describe(z))
            else "inactive"
        )
        out.append((z, why))
    return tuple(out)


def _explained(
    err: EndpointInZoneError, profile: Profile, zones: Sequence[Zone], ends: tuple[Any, Any], margin: float
) -> EndpointInZoneError:
    """``err`` with the zone's category and how to allow the trip: the authorisations for every obstacle
    at either endpoint, kept as ``.blocking`` (``detail`` has the category only, so that the command
    line can add its own flags)."""
    zone = err.zone
    if zone is None or not isinstance(zone, Zone):
        return err
    blocking = [zone]
    for p in ends:
        blocking += [z for z in _blocking(zones, p, margin) if z not in blocking]
    detail = f"{err.detail.rstrip('.')} ({describe(zone)})."
    which = err.endpoint or "endpoint"
    message = f"`{which}` {detail.rstrip('.')}; to allow the trip {allow_hint(blocking, profile)}."
    out = EndpointInZoneError(message, zone=zone, endpoint=err.endpoint, reason=err.reason, detail=detail)
    out.blocking = tuple(blocking)  # type: ignore[attr-defined]
    return out


def _km(dlon: float, dlat: float, lat: float) -> float:
    """Equirectangular kilometres, for the coverage test only."""
    return math.hypot(dlon * 111.32 * math.cos(math.radians(max(min(lat, 89.0), -89.0))), dlat * 110.57)


def _inside(p: Sequence[float], box: tuple[float, float, float, float]) -> bool:
    """Whether ``p`` lies within the coverage of the bounding box ``box`` (see :data:`COVERAGE_KM`)."""
    x0, y0, x1, y1 = box
    dlon = min(max(x0 - lon, lon - x1, 0.0) for lon in (p[0] - 360.0, p[0], p[0] + 360.0))
    dlat = max(y0 - p[1], p[1] - y1, 0.0)
    reach = max(COVERAGE_KM, 0.1 * _km(x1 - x0, y1 - y0, (y0 + y1) / 2))
    return _km(dlon, dlat, p[1]) <= reach


def check_coverage(
    endpoints: dict[str, Sequence[float]],
    bounds: tuple[float, float, float, float] | None,
    /,
    *,
    allow_outside: bool = False,
    flag: str = "allow_outside=True",
) -> list[str]:
    """Refuse endpoints that look swapped or lie outside a zone file's coverage; return the warnings.

    Parameters
    ----------
    endpoints : dict of str to (lon, lat)
        By the name to show (``"start"``, or ``"--from"`` on the command line).
    bounds : (min_lon, min_lat, max_lon, max_lat) or None
        The file's coverage (:attr:`nfz.io.ZoneFile.bounds`), grown by 25 km or a tenth of its
        diagonal, whichever is more; ``None`` checks only the latitude.
    allow_outside : bool, default False
        Plan anyway outside the coverage (a warning is returned instead of an error); never for swapped
        coordinates.
    flag : str
        How the caller spells ``allow_outside`` in the messages.

    Raises
    ------
    OutsideCoverageError
        For a latitude beyond +-90 (naming the swap that would fix it), an endpoint outside the
        coverage whose swap lies inside it, or (without ``allow_outside``) any endpoint outside it.

    Examples
    --------
    >>> london = (-0.69, 51.24, 0.21, 51.69)
    >>> check_coverage({"start": (51.434, -0.51)}, london)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nfz.errors.OutsideCoverageError: `start` (51.434, -0.51) looks like LAT,LON: ...
    >>> check_coverage({"start": (-0.51, 51.434)}, london)
    []
    """
    warnings = []
    for key, p in endpoints.items():
        name = key if key.startswith("-") else f"`{key}`"  # a command-line flag as typed
        lon, lat = float(p[0]), float(p[1])
        swapped = (lat, lon)
        if abs(lat) > 90:
            fix = f"; did you mean ({lat:g}, {lon:g})?" if abs(lon) <= 90 else ""
            raise OutsideCoverageError(f"{name} must be (lon, lat) with |lat| <= 90, but found {p!r}{fix}")
        if bounds is None or _inside((lon, lat), bounds):
            continue
        x0, y0, x1, y1 = bounds
        where = f"the zone file's coverage (lon {x0:.2f} .. {x1:.2f}, lat {y0:.2f} .. {y1:.2f})"
        if abs(lon) <= 90 and _inside(swapped, bounds):
            raise OutsideCoverageError(
                f"{name} ({lon:g}, {lat:g}) looks like LAT,LON: it lies outside {where}, but "
                f"({lat:g}, {lon:g}) lies inside; give longitude first"
            )
        text = f"{name} ({lon:g}, {lat:g}) lies outside {where}: zones beyond it are unknown"
        if not allow_outside:
            raise OutsideCoverageError(f"{text}; pass {flag} to plan anyway")
        warnings.append(text)
    return warnings


def check_swapped(endpoints: dict[str, Sequence[float]], zones: Sequence[Zone], /) -> None:
    """Refuse endpoints that look like swapped latitude and longitude given ``zones``: an endpoint
    outside the zones' coverage (their bounding box grown as in :func:`check_coverage`) whose swap lies
    inside it.  Endpoints merely outside are accepted: a list of zones (often already filtered) says
    nothing of where its file's data ends.

    Parameters
    ----------
    endpoints : dict of str to (lon, lat)
        By argument name, such as ``{"start": (lon, lat), "goal": (lon, lat)}``.
    zones : sequence of Zone
        In lon/lat degrees; no zones, no check.

    Raises
    ------
    OutsideCoverageError
        Naming the endpoint, the coverage and the swapped point.

    Time complexity: O(v) for v zone vertices.

    Examples
    --------
    >>> box = Zone([(-0.6, 51.3), (0.2, 51.3), (0.2, 51.6)], name="London")
    >>> check_swapped({"start": (-0.51, 51.434)}, [box])
    >>> check_swapped({"start": (51.434, -0.51)}, [box])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    nfz.errors.OutsideCoverageError: `start` (51.434, -0.51) looks like LAT,LON: ...
    """
    import shapely

    if not zones:
        return
    bounds = tuple(float(b) for b in shapely.total_bounds([z.geometry for z in zones]))
    check_coverage(endpoints, bounds, allow_outside=True)  # type: ignore[arg-type]
