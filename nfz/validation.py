"""Exact checks of a route against zones, a safety margin and a flying boundary."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any, NamedTuple

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ._checks import as_waypoints, check_margin
from .errors import NoPathError
from .predicates import orient2d_many, point_in_rings, segment_sides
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


def _dist2_exact(p: Sequence[float], a: Sequence[float], b: Sequence[float]) -> Fraction:
    """Exact squared distance from point ``p`` to the closed segment ``a b``."""
    px, py, ax, ay, bx, by = (Fraction(float(v)) for v in (*p, *a, *b))
    dx, dy, wx, wy = bx - ax, by - ay, px - ax, py - ay
    dd, t = dx * dx + dy * dy, wx * dx + wy * dy
    if dd == 0 or t <= 0:
        return wx * wx + wy * wy
    if t >= dd:
        return (px - bx) ** 2 + (py - by) ** 2
    return wx * wx + wy * wy - t * t / dd


def _dist_float(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Float distances from points ``p`` to segments ``a b`` (broadcast; may be inf or nan on overflow)."""
    d, w = b - a, p - a
    dd = np.sum(d * d, axis=-1)
    t = np.clip(np.sum(w * d, axis=-1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.hypot(*np.moveaxis(w - t[..., None] * d, -1, 0))


def _closest_approach(
    p: NDArray[np.float64], q: NDArray[np.float64], rings: Sequence[NDArray[np.float64]], margin: float
) -> float | None:
    """``None`` if the closed segment ``p q`` keeps at least ``margin`` from every edge of ``rings``
    (decided exactly), else an estimate of its smallest distance.

    A float filter with a generous error allowance settles all but the near-ties, which are decided with
    exact rational squared distances: the distance of two closed segments is zero if they cross properly,
    and otherwise the least of the four endpoint-to-segment distances.
    """
    a = np.concatenate(list(rings))
    b = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    with np.errstate(all="ignore"):
        dist = np.minimum.reduce(
            [_dist_float(p, a, b), _dist_float(q, a, b), _dist_float(a, p, q), _dist_float(b, p, q)]
        )
        scale = max(float(np.max(np.abs(a))), float(np.max(np.abs(p))), float(np.max(np.abs(q))))
        tol = 1e-10 * (margin + scale)
        # The float distances' error is a few ulps of the coordinates while nothing under- or overflows
        # (squared differences are used): outside that range every edge is decided exactly.
        in_range = 2.0**-400 < scale < 2.0**400
        safe = np.isfinite(dist) & (dist > margin + tol) & in_range
    if safe.all():
        return None
    if not np.array_equal(p, q):
        o1, o2 = orient2d_many(p, q, a), orient2d_many(p, q, b)
        o3, o4 = orient2d_many(a, b, p), orient2d_many(a, b, q)
        if np.any(~safe & (o1 * o2 < 0) & (o3 * o4 < 0)):
            return 0.0
    m2 = Fraction(margin) ** 2
    for i in np.nonzero(~safe)[0]:
        ai, bi = a[i].tolist(), b[i].tolist()
        pl, ql = p.tolist(), q.tolist()
        d2 = min(_dist2_exact(pl, ai, bi), _dist2_exact(ql, ai, bi), _dist2_exact(ai, pl, ql))
        d2 = min(d2, _dist2_exact(bi, pl, ql))
        if d2 < m2:
            # log of the big integers: float(d2) itself may overflow (or underflow) at extreme scales
            return 0.0 if d2 == 0 else math.exp((math.log(d2.numerator) - math.log(d2.denominator)) / 2)
    return None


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
        Empty when the route is valid.  A margin violation is reported once per zone, at the first
        segment that comes too close.

    Raises
    ------
    InvalidArgumentError
        If ``route`` is not an (m, 2) array of finite coordinates with ``m >= 2`` (a route needs a start
        and a goal: a one-point route is an error, a zero-length route repeats its point), or ``margin``
        is not a non-negative finite number.
    InvalidZoneError
        For an invalid zone or boundary, naming it.

    Notes
    -----
    Every check is exact: interior and boundary checks use the exact predicates of
    :mod:`nfz.predicates` (a route that runs along an edge or through a shared vertex is valid, one that
    crosses an interior is not, whatever the rounding), and a distance is compared with the margin in
    exact rational arithmetic whenever a float estimate is not clearly on one side of it.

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
    wp = as_waypoints(route)
    margin = check_margin(margin)
    zs = as_zones(zones)
    bnd = None if boundary is None else as_zones([boundary], argument="boundary")[0]
    crossed = ZoneSet(zs).crossed(wp[:-1], wp[1:]) if len(wp) > 1 else np.zeros((2, 0), np.intp)
    entered: list[list[int]] = [[] for _ in range(max(len(wp) - 1, 0))]
    for k, i in crossed.T.tolist():
        entered[k].append(i)
    out: list[Violation] = []
    first: dict[int, int] = {}  # zone -> the first segment entering it
    for k, (p, q) in enumerate(itertools.pairwise(wp)):
        for i in entered[k]:
            first.setdefault(i, k)
            out.append(Violation("interior", zs[i].label, k, f"segment {k} enters zone {zs[i].label}"))
        if leaves_boundary(p, q, bnd):
            out.append(Violation("boundary", "boundary", k, f"segment {k} leaves the boundary"))
    if margin > 0 and zs:
        tree = shapely.STRtree([z.geometry for z in zs])
        rings = [list(z.rings) for z in zs]
        margins = {i: (k, 0.0) for i, k in first.items()}  # inside a zone: at distance 0 from it
        reach = margin * (1 + 1e-6)
        for k, (p, q) in enumerate(itertools.pairwise(wp)):
            with np.errstate(over="ignore"):
                lo, hi = np.minimum(p, q) - reach, np.maximum(p, q) + reach
            box = shapely.box(*lo, *hi) if np.all(np.isfinite([lo, hi])) else None
            near = range(len(zs)) if box is None else np.sort(tree.query(box)).tolist()
            for i in near:
                if i not in margins or margins[i][0] > k:
                    d = _closest_approach(p, q, rings[i], margin)
                    if d is not None:
                        margins[i] = (k, d)
        for i, (k, d) in sorted(margins.items(), key=lambda item: (item[1][0], item[0])):
            label = zs[i].label
            out.append(Violation("margin", label, k, f"segment {k} comes within {d:.6g} of zone {label}"))
    return out


def _sliver_exit(
    which: str,
    p: NDArray[np.float64],
    around: Sequence[Zone],
    zones: Sequence[Zone],
    inflated: Sequence[Zone],
    margin: float,
    boundary: Zone | None,
) -> NDArray[np.float64]:
    """A point strictly outside every inflated zone, joined to the endpoint ``p`` by a straight segment
    that keeps the margin from every zone and stays in the boundary (both checked exactly).

    ``p`` keeps the margin from the zones ``around`` but lies in the sliver between their true offset
    and its outer polygonal approximation; the exit leads straight away from the nearest of them.

    Raises
    ------
    NoPathError
        If no such exit is found.
    """
    nearest = [
        np.asarray(shapely.shortest_line(z.geometry.boundary, shapely.Point(p)).coords[0]) for z in around
    ]
    away = p - min(nearest, key=lambda z: float(np.hypot(*(p - z))))
    away = away / np.hypot(*away)
    step = margin * 1e-3
    for _ in range(40):
        e = p + step * away
        if all(point_in_rings(e, list(big.rings)) < 0 for big in inflated):
            if not leaves_boundary(p, e, boundary) and all(
                _closest_approach(p, e, z.rings, margin) is None for z in zones
            ):
                return e
            break
        step *= 2
    raise NoPathError(
        f"`{which}` {tuple(p.tolist())} keeps the margin {margin:g}, but lies inside its polygonal "
        f"approximation around zone {around[0].label} and no straight exit from there keeps the "
        f"margin; a larger `quad_segs` makes the approximation tighter"
    )
