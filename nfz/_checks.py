"""Argument converters and checks shared by the public functions of :mod:`nfz` (private).

Each flexible argument has one converter here, called first by every public function that takes it, so
the checking and the error messages live in one place.  Every failure is an :class:`nfz.NFZError`
subclass naming the argument and showing what was found.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import EndpointInZoneError, InvalidArgumentError
from .predicates import point_in_rings
from .route import Route

if TYPE_CHECKING:
    from .zones import Zone

__all__ = [
    "MAX_COORDINATE",
    "MAX_QUAD_SEGS",
    "as_lonlat",
    "as_point",
    "as_points",
    "as_waypoints",
    "check_endpoints",
    "check_extent",
    "check_margin",
    "check_quad_segs",
]

#: Largest coordinate magnitude accepted for planning (and for inflated zones): products and sums in the
#: exact predicates stay far from overflow (GEOS squares differences; 2**500 squared is 2**1000).
MAX_COORDINATE = 2.0**500
#: Largest ``quad_segs`` accepted by :func:`nfz.inflate`: the chord error is then below 1e-5 of the margin,
#: and a corner already costs up to 4 * 256 vertices.
MAX_QUAD_SEGS = 256


def _as_floats(value: Any, argument: str, expected: str) -> NDArray[np.float64]:
    """``value`` as a float64 array, or :class:`InvalidArgumentError` saying what ``argument`` must be."""
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidArgumentError(f"`{argument}` must be {expected}, but found {value!r}.") from err


def as_point(value: Any, argument: str) -> NDArray[np.float64]:
    """``value`` as a finite ``(2,)`` float64 point, or :class:`InvalidArgumentError` naming ``argument``."""
    arr = _as_floats(value, argument, "a point (x, y)")
    if arr.shape != (2,):
        raise InvalidArgumentError(
            f"`{argument}` must be a point (x, y) of shape (2,), but found shape {arr.shape}."
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidArgumentError(
            f"`{argument}` must have finite coordinates, but found {tuple(arr.tolist())}."
        )
    return arr


def as_lonlat(value: Any, argument: str) -> NDArray[np.float64]:
    """``value`` as a finite ``(lon, lat)`` float64 point with ``|lon| <= 360`` and ``|lat| <= 90``."""
    arr = _as_floats(value, argument, "a (lon, lat) point")
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or abs(arr[1]) > 90 or abs(arr[0]) > 360:
        swap = arr.shape == (2,) and abs(arr[1]) > 90 and abs(arr[0]) <= 90  # (lat, lon) given?
        raise InvalidArgumentError(
            f"`{argument}` must be a finite (lon, lat) with |lon| <= 360 and |lat| <= 90, "
            f"but found {value!r}"
            + ("; it looks like (lat, lon): give the longitude first." if swap else ".")
        )
    return arr


def as_points(value: Any, argument: str) -> NDArray[np.float64]:
    """One point ``(2,)`` or points ``(n, 2)`` as an ``(n, 2)`` float64 array; anything else (three
    columns in particular) is refused rather than reshaped into wrong pairs."""
    arr = _as_floats(value, argument, "an (n, 2) array of points")
    if arr.shape == (2,):
        return arr.reshape(1, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InvalidArgumentError(
            f"`{argument}` must be an (n, 2) array of points, but found shape {arr.shape}."
        )
    return arr


def as_waypoints(route: Any) -> NDArray[np.float64]:
    """The ``route`` argument as an (m >= 2, 2) array of finite floats, or a typed error naming it."""
    if isinstance(route, Route):
        wp = route.waypoints
    else:
        wp = _as_floats(route, "route", "a Route or an (m, 2) array of waypoints")
    if wp.ndim != 2 or wp.shape[1] != 2:
        raise InvalidArgumentError(f"`route` must have shape (m, 2), but found shape {wp.shape}.")
    if len(wp) < 2:
        raise InvalidArgumentError(
            f"`route` must have at least 2 waypoints (a start and a goal; repeat the point for a "
            f"zero-length route), but found {len(wp)}."
        )
    bad = ~np.all(np.isfinite(wp), axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise InvalidArgumentError(
            f"`route` must have finite coordinates, but waypoint {k} is {tuple(wp[k].tolist())}."
        )
    return wp


def check_margin(margin: Any) -> float:
    """``margin`` as a non-negative finite float, or :class:`InvalidArgumentError` naming it."""
    if isinstance(margin, bool) or not isinstance(margin, numbers.Real):
        raise InvalidArgumentError(f"`margin` must be a non-negative real number, but found {margin!r}.")
    value = float(margin)
    if not math.isfinite(value) or value < 0:
        raise InvalidArgumentError(f"`margin` must be non-negative and finite, but found {margin!r}.")
    return value


def check_quad_segs(quad_segs: Any) -> int:
    """``quad_segs`` as an int in ``[1, MAX_QUAD_SEGS]``, or :class:`InvalidArgumentError` naming it."""
    if (
        isinstance(quad_segs, bool)
        or not isinstance(quad_segs, numbers.Integral)
        or not 1 <= quad_segs <= MAX_QUAD_SEGS
    ):
        raise InvalidArgumentError(
            f"`quad_segs` must be an integer in [1, {MAX_QUAD_SEGS}], but found {quad_segs!r}."
        )
    return int(quad_segs)


def check_extent(argument: str, coords: NDArray[np.float64], *, zone: Zone | None = None) -> None:
    """Refuse coordinates so large that differences, squares or predicate products could overflow."""
    worst = float(np.max(np.abs(coords))) if coords.size else 0.0
    if worst > MAX_COORDINATE:
        where = "" if zone is None else f" in zone {zone.label}"
        raise InvalidArgumentError(
            f"`{argument}` coordinates must be at most {MAX_COORDINATE:.3g} (2**500) in magnitude for "
            f"planning, so that differences and lengths cannot overflow, but found {worst!r}{where}."
        )


def check_endpoints(
    points: dict[str, NDArray[np.float64]],
    zones: tuple[Zone, ...],
    inflated: tuple[Zone, ...],
    margin: float,
    boundary: Zone | None,
) -> dict[str, list[int]]:
    """Refuse an endpoint inside a zone, closer than ``margin`` to one (true distance, exactly) or
    outside the boundary, with an :class:`EndpointInZoneError` whose ``.reason`` says which.

    Returns, per endpoint, the indices of the inflated zones whose interior holds it although its true
    distance is at least ``margin`` (it lies in the outer approximation's sliver; see
    :func:`nfz.plan`).
    """
    from .validation import _closest_approach  # route checking imports this module

    slivers: dict[str, list[int]] = {}
    for which, p in points.items():
        where = tuple(p.tolist())
        slivers[which] = []
        for i, (z, big) in enumerate(zip(zones, inflated, strict=True)):
            if point_in_rings(p, list(z.rings)) > 0:
                detail = f"{where} lies inside zone {z.label}."
                raise EndpointInZoneError(
                    f"`{which}` {detail}", zone=z, endpoint=which, reason="inside", detail=detail
                )
            if margin > 0 and point_in_rings(p, list(big.rings)) >= 0:
                d = _closest_approach(p, p, z.rings, margin)
                if d is not None:
                    detail = (
                        f"{where} lies within the safety margin {margin:g} of zone {z.label} "
                        f"(at distance {d:.6g})."
                    )
                    raise EndpointInZoneError(
                        f"`{which}` {detail}", zone=z, endpoint=which, reason="margin", detail=detail
                    )
                if point_in_rings(p, list(big.rings)) > 0:
                    slivers[which].append(i)
        if boundary is not None and point_in_rings(p, list(boundary.rings)) < 0:
            detail = f"{where} lies outside the boundary."
            raise EndpointInZoneError(f"`{which}` {detail}", endpoint=which, reason="boundary", detail=detail)
    return slivers
