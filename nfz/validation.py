"""Exact checks of a route against zones, a safety margin and a flying boundary."""

from __future__ import annotations

import itertools
from typing import Any, NamedTuple

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import LineString

from .errors import EndpointInZoneError
from .predicates import point_in_rings, segment_sides
from .route import Route
from .zones import Zone, as_zones
from .zoneset import ZoneSet

__all__ = ["Violation", "validate_route"]


class Violation(NamedTuple):
    """One way a route breaks the rules.

    ``kind`` is ``"interior"`` (a segment enters a zone's open interior), ``"margin"`` (the route comes
    closer than the margin to a zone) or ``"boundary"`` (the route leaves the flying boundary).
    """

    kind: str
    zone: str
    segment: int
    detail: str


def leaves_boundary(p: NDArray[np.float64], q: NDArray[np.float64], boundary: Zone | None) -> bool:
    """Whether the closed segment meets the open exterior of the flying boundary (exact)."""
    return boundary is not None and segment_sides(p, q, list(boundary.rings))[1]


def validate_route(
    route: Route | ArrayLike,
    zones: Any,
    /,
    *,
    margin: float = 0.0,
    boundary: Any = None,
) -> list[Violation]:
    """Every violation of the rules by a route, checked exactly.

    Parameters
    ----------
    route : Route or (m, 2) array_like
        The route or its waypoints.
    zones : iterable of Zone or polygon
        The zones, *not* inflated: the margin is checked against their true shapes.
    margin : float, default 0.0
        The clearance every point of the route must keep from every zone.
    boundary : Zone or polygon, optional
        A region the route must stay inside (touching its boundary is allowed).

    Returns
    -------
    list of Violation
        Empty when the route is valid.

    Notes
    -----
    Interior and boundary checks use the exact predicates of :mod:`nfz.predicates`: a route that runs
    along an edge or through a shared vertex is valid, one that crosses an interior is not, whatever the
    rounding.  The margin is checked with GEOS distances (a route touching an inflated zone made by
    :func:`nfz.inflate` keeps at least the margin by construction, with room for rounding).

    Time complexity: O(m log k + m n) for m segments, k zones and n vertices of the zones each segment
    may meet.

    Examples
    --------
    >>> square = [(0, 0), (2, 0), (2, 2), (0, 2)]
    >>> validate_route([(-1, 1), (3, 1)], [square])[0].kind
    'interior'
    >>> validate_route([(-1, 0), (3, 0)], [square])  # along an edge: valid
    []
    >>> [v.kind for v in validate_route([(-1, 0), (3, 0)], [square], margin=0.5)]
    ['margin']
    """
    wp = route.waypoints if isinstance(route, Route) else np.asarray(route, dtype=np.float64)
    zs = as_zones(zones)
    bnd = None if boundary is None else as_zones([boundary], argument="boundary")[0]
    crossed = ZoneSet(zs).crossed(wp[:-1], wp[1:]) if len(wp) > 1 else np.zeros((2, 0), np.intp)
    entered: list[list[int]] = [[] for _ in range(max(len(wp) - 1, 0))]
    for k, i in crossed.T.tolist():
        entered[k].append(i)
    out: list[Violation] = []
    for k, (p, q) in enumerate(itertools.pairwise(wp)):
        for i in entered[k]:
            out.append(Violation("interior", zs[i].label, k, f"segment {k} enters zone {zs[i].label}"))
        if leaves_boundary(p, q, bnd):
            out.append(Violation("boundary", "boundary", k, f"segment {k} leaves the boundary"))
    if margin > 0 and zs:
        line = LineString(wp) if len(np.unique(wp, axis=0)) > 1 else shapely.Point(wp[0])
        tree = shapely.STRtree([z.geometry for z in zs])
        for i in tree.query(line, predicate="dwithin", distance=margin):
            d = float(shapely.distance(line, zs[i].geometry))
            if d < margin:
                out.append(
                    Violation("margin", zs[i].label, -1, f"route comes within {d:.6g} of zone {zs[i].label}")
                )
    return out


def _as_point(value: Any, argument: str) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"`{argument}` must be a point (x, y), but found {value!r}") from err
    if arr.shape != (2,):
        raise ValueError(f"`{argument}` must be a point (x, y) of shape (2,), but found shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{argument}` must have finite coordinates, but found {tuple(arr.tolist())}")
    return arr


def _check_endpoints(
    points: dict[str, NDArray[np.float64]],
    zones: tuple[Zone, ...],
    inflated: tuple[Zone, ...],
    margin: float,
    boundary: Zone | None,
) -> None:
    for which, p in points.items():
        where = tuple(p.tolist())
        for z, big in zip(zones, inflated, strict=True):
            if point_in_rings(p, list(z.rings)) > 0:
                raise EndpointInZoneError(
                    f"`{which}` {where} lies inside zone {z.label}", zone=z, endpoint=which
                )
            if margin > 0 and point_in_rings(p, list(big.rings)) > 0:
                raise EndpointInZoneError(
                    f"`{which}` {where} lies within the safety margin {margin:g} of zone {z.label}",
                    zone=z,
                    endpoint=which,
                )
        if boundary is not None and point_in_rings(p, list(boundary.rings)) < 0:
            raise EndpointInZoneError(f"`{which}` {where} lies outside the boundary", endpoint=which)
