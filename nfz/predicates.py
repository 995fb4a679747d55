"""Exact planar predicates on float coordinates.

Every decision here is *exact* for finite float input: a fast floating-point evaluation is accepted only
when Shewchuk's forward error bound proves its sign, and otherwise the determinant is recomputed in exact
rational arithmetic (:class:`fractions.Fraction`, which represents every float exactly).  The filter is the
one of Shewchuk, "Adaptive precision floating-point arithmetic and fast robust geometric predicates"
(1997): ``|det| > (3 + 16 eps) eps (|l| + |r|) + tiny`` with ``eps = 2**-53`` (its one home is
``nfz._filter``).  Results whose magnitude may have under- or overflowed are always recomputed exactly, so
the bound's no-underflow assumption is never relied on.

A predicate has no meaningful answer for a NaN or infinite coordinate, so every function here raises
:class:`nfz.InvalidArgumentError` naming the argument instead (the check costs nothing on the fast path:
a non-finite input never passes the float filter).
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._filter import error_bound, sure_signs
from .errors import InvalidArgumentError

__all__ = [
    "orient2d",
    "orient2d_many",
    "point_in_rings",
    "segment_crosses_convex_interior",
    "segment_sides",
    "segments_intersect",
]


def _not_finite(value: Any, argument: str) -> InvalidArgumentError:
    shown = np.asarray(value, dtype=np.float64)
    bad = shown if shown.ndim <= 1 else shown[~np.all(np.isfinite(shown), axis=-1)][0]
    return InvalidArgumentError(
        f"`{argument}` must have finite coordinates, but found {tuple(bad.tolist())}."
    )


def _check_finite(**arrays: NDArray[np.float64]) -> None:
    """Raise :class:`InvalidArgumentError` naming the first argument holding a NaN or infinity."""
    for argument, arr in arrays.items():
        if not np.all(np.isfinite(arr)):
            raise _not_finite(arr, argument)


def _orient_exact(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> int:
    fax, fay = Fraction(ax), Fraction(ay)
    det = (Fraction(bx) - fax) * (Fraction(cy) - fay) - (Fraction(by) - fay) * (Fraction(cx) - fax)
    return (det > 0) - (det < 0)


def orient2d(a: ArrayLike, b: ArrayLike, c: ArrayLike, /) -> int:
    """Exact orientation of the triple ``(a, b, c)``.

    Parameters
    ----------
    a, b, c : (2,) array_like
        Points with finite float coordinates.

    Returns
    -------
    int
        ``1`` if ``c`` lies strictly left of the directed line ``a -> b`` (counter-clockwise turn),
        ``-1`` if strictly right, ``0`` if the three points are collinear (or any two coincide).

    Raises
    ------
    InvalidArgumentError
        If a coordinate is NaN or infinite.

    Time complexity: O(1); the exact fallback runs only when the float filter cannot decide.

    Examples
    --------
    >>> orient2d((0, 0), (1, 0), (0, 1))
    1
    >>> orient2d((0, 0), (1, 1), (2, 2))
    0
    >>> orient2d((0.5, 0.5), (12, 12), (24.00000000000001, 24))
    -1
    """
    ax, ay = float(a[0]), float(a[1])  # type: ignore[index]
    bx, by = float(b[0]), float(b[1])  # type: ignore[index]
    cx, cy = float(c[0]), float(c[1])  # type: ignore[index]
    d1x, d1y, d2x, d2y = bx - ax, by - ay, cx - ax, cy - ay
    left = d1x * d2y
    right = d1y * d2x
    det = left - right
    if abs(det) > error_bound(left, right):
        return 1 if det > 0 else -1
    for argument, x, y in (("a", ax, ay), ("b", bx, by), ("c", cx, cy)):
        if not (math.isfinite(x) and math.isfinite(y)):
            raise _not_finite((x, y), argument)
    # The sign of a rounded difference of floats is exact, so the signs of both products are known
    # exactly; when they differ (or one is exactly zero) the determinant's sign follows without rounding.
    sl = _sign(d1x) * _sign(d2y)
    sr = _sign(d1y) * _sign(d2x)
    if sl != sr or sl == 0:
        return sl if sl != 0 else -sr
    if all(v == 0.0 or _LO < abs(v) < _HI for v in (ax, ay, bx, by, cx, cy)):
        terms: list[float] = []
        for u, v, sg in ((bx, cy, 1), (bx, ay, -1), (ax, cy, -1), (by, cx, -1), (by, ax, 1), (ay, cx, 1)):
            x = u * v
            c = _SPLITTER * u
            uhi = c - (c - u)
            c = _SPLITTER * v
            vhi = c - (c - v)
            ulo, vlo = u - uhi, v - vhi
            terms += [sg * x, sg * (ulo * vlo - (((x - uhi * vhi) - ulo * vhi) - uhi * vlo))]
        return _sign(math.fsum(terms))
    return _orient_exact(ax, ay, bx, by, cx, cy)


def _sign(x: float) -> int:
    return (x > 0) - (x < 0)


def orient2d_many(a: ArrayLike, b: ArrayLike, c: ArrayLike, /) -> NDArray[np.int8]:
    """Vectorised exact orientation of many triples.

    Parameters
    ----------
    a, b, c : (..., 2) array_like
        Broadcastable arrays of points with finite float coordinates.

    Returns
    -------
    (...) int8 ndarray
        The sign of ``orient2d`` for each broadcast triple: ``1`` left turn, ``-1`` right turn, ``0``
        collinear.

    Raises
    ------
    InvalidArgumentError
        If a coordinate is NaN or infinite.

    Time complexity: O(n) vectorised, plus an exact rational evaluation for each triple the float filter
    cannot decide (only nearly collinear triples).

    Examples
    --------
    >>> orient2d_many([0, 0], [1, 0], [[0, 1], [2, 0], [0, -1]]).tolist()
    [1, 0, -1]
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        d1x, d1y = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
        d2x, d2y = c[..., 0] - a[..., 0], c[..., 1] - a[..., 1]
        det, sure = sure_signs(d1x * d2y, d1y * d2x)
    out = np.where(sure, np.sign(det), 0).astype(np.int8)
    if sure.all():
        return out
    _check_finite(a=a, b=b, c=c)
    # Exact signs of the two products (see orient2d): decisive when they differ or one is zero.
    sl = (np.sign(d1x) * np.sign(d2y)).astype(np.int8)
    sr = (np.sign(d1y) * np.sign(d2x)).astype(np.int8)
    by_sign = ~sure & ((sl != sr) | (sl == 0))
    out = np.where(by_sign, np.where(sl != 0, sl, -sr), out).astype(np.int8)
    unsure = ~sure & ~by_sign
    if not unsure.any():
        return out
    shape = det.shape
    av, bv, cv = (np.broadcast_to(x, (*shape, 2)) for x in (a, b, c))
    # Second stage, exact without rationals: the determinant expands into six products of input
    # coordinates, each the exact sum of its rounded value and its Dekker error term; the sign of that
    # sum of twelve floats is the sign of its correctly rounded value, math.fsum (Shewchuk's algorithm).
    idx = np.nonzero(unsure)
    terms, ok = _orient_terms(av[idx], bv[idx], cv[idx])
    signs = [_sign(math.fsum(row)) if good else 2 for row, good in zip(terms.T.tolist(), ok, strict=True)]
    for k, sg in enumerate(signs):
        at = tuple(i[k] for i in idx)
        out[at] = sg if sg != 2 else _orient_exact(*av[at], *bv[at], *cv[at])
    return out


_SPLITTER = 2.0**27 + 1.0
# Dekker's product error is exact when nothing under- or overflows: with every coordinate's magnitude
# zero or in (2^-480, 2^500), every product, split and error term stays a normal float.
_LO, _HI = 2.0**-480, 2.0**500


def _split(v: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    c = _SPLITTER * v
    hi = c - (c - v)
    return hi, v - hi


def _two_product(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Dekker's TwoProduct: ``x + e == a * b`` exactly, with ``x = fl(a * b)`` (no FMA needed)."""
    x = a * b
    ahi, alo = _split(a)
    bhi, blo = _split(b)
    return x, alo * blo - (((x - ahi * bhi) - alo * bhi) - ahi * blo)


def _orient_terms(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Twelve floats per triple whose exact sum is the orientation determinant; ``ok`` where exact.

    ``det = bx cy - bx ay - ax cy - by cx + by ax + ay cx`` (the ``ax ay`` terms cancel).
    """
    ax, ay, bx, by, cx, cy = a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1]
    coords = np.abs(np.stack([ax, ay, bx, by, cx, cy]))
    ok = np.all((coords == 0) | ((coords > _LO) & (coords < _HI)), axis=0)
    with np.errstate(all="ignore"):
        parts = []
        for u, v, sign in ((bx, cy, 1), (bx, ay, -1), (ax, cy, -1), (by, cx, -1), (by, ax, 1), (ay, cx, 1)):
            x, e = _two_product(u, v)
            parts += [sign * x, sign * e]
    return np.stack(parts), ok


def _on_closed_segment(p: ArrayLike, q: ArrayLike, r: ArrayLike) -> bool:
    """``r`` collinear with ``p q`` (assumed) lies on the closed segment ``p q``."""
    return bool(
        min(p[0], q[0]) <= r[0] <= max(p[0], q[0])  # type: ignore[index]
        and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])  # type: ignore[index]
    )


def segments_intersect(p: ArrayLike, q: ArrayLike, a: ArrayLike, b: ArrayLike, /) -> bool:
    """Exactly decide whether the closed segments ``p q`` and ``a b`` share a point.

    Touching at an endpoint and collinear overlap count as intersecting.

    Raises
    ------
    InvalidArgumentError
        If a coordinate is NaN or infinite.

    Examples
    --------
    >>> segments_intersect((0, 0), (2, 2), (0, 2), (2, 0))
    True
    >>> segments_intersect((0, 0), (1, 1), (1, 1), (2, 0))
    True
    >>> segments_intersect((0, 0), (1, 0), (2, 0), (3, 0))
    False
    """
    _check_finite(p=np.asarray(p, np.float64), q=np.asarray(q, np.float64))
    _check_finite(a=np.asarray(a, np.float64), b=np.asarray(b, np.float64))
    o1, o2 = orient2d(p, q, a), orient2d(p, q, b)
    o3, o4 = orient2d(a, b, p), orient2d(a, b, q)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return (
        (o1 == 0 and _on_closed_segment(p, q, a))
        or (o2 == 0 and _on_closed_segment(p, q, b))
        or (o3 == 0 and _on_closed_segment(a, b, p))
        or (o4 == 0 and _on_closed_segment(a, b, q))
    )


def segment_crosses_convex_interior(p: ArrayLike, q: ArrayLike, hull: ArrayLike, /) -> bool:
    """Exactly decide whether the closed segment ``p q`` meets the open interior of a convex polygon.

    A segment that only touches the polygon (grazes a vertex, runs along an edge, ends on the boundary)
    does **not** meet the interior: zones are open sets.

    Parameters
    ----------
    p, q : (2,) array_like
        Segment endpoints.
    hull : (h, 2) array_like
        Vertices of a convex polygon in counter-clockwise order without a repeated closing vertex, as
        returned by :func:`nfz.graham_scan`.  With fewer than 3 vertices the interior is empty.

    Returns
    -------
    bool

    Raises
    ------
    InvalidArgumentError
        If a coordinate is NaN or infinite.

    Notes
    -----
    By the separating-axis theorem for a closed convex set and an open convex polygon, the two are
    disjoint exactly when the segment lies in the closed outer half-plane of some hull edge, or the hull
    lies in one closed half-plane of the segment's supporting line.  All tests are exact orientations.

    Time complexity: O(h).

    Examples
    --------
    >>> square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    >>> segment_crosses_convex_interior((-1, 0.5), (2, 0.5), square)
    True
    >>> segment_crosses_convex_interior((-1, 0), (2, 0), square)  # along an edge
    False
    >>> segment_crosses_convex_interior((0, 0), (1, 1), square)  # a diagonal
    True
    """
    h = np.asarray(hull, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    _check_finite(p=p, q=q, hull=h)
    if len(h) < 3:
        return False
    nxt = np.roll(h, -1, axis=0)
    op = orient2d_many(h, nxt, p)
    oq = orient2d_many(h, nxt, q)
    if np.any((op <= 0) & (oq <= 0)):
        return False  # an edge's closed outer half-plane holds the whole segment
    if np.array_equal(p, q):
        return bool(np.all(op > 0))
    side = orient2d_many(p, q, h)
    return not (np.all(side >= 0) or np.all(side <= 0))


def _ring_edges(rings: list[NDArray[np.float64]]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    starts = np.concatenate(rings) if rings else np.empty((0, 2))
    ends = np.concatenate([np.roll(r, -1, axis=0) for r in rings]) if rings else np.empty((0, 2))
    return starts, ends


def point_in_rings(point: ArrayLike, rings: list[NDArray[np.float64]], /) -> int:
    """Exact location of a point relative to the union of simple polygons given by their rings.

    Parameters
    ----------
    point : (2,) array_like
    rings : list of (n_k, 2) float64 ndarray
        Closed rings without a repeated closing vertex, each the shell of a simple polygon.

    Returns
    -------
    int
        ``1`` strictly inside some ring, ``0`` on the boundary of some ring (and inside none),
        ``-1`` outside all of them.

    Raises
    ------
    InvalidArgumentError
        If a coordinate of ``point`` or of a ring is NaN or infinite.

    Time complexity: O(n) in the total number of vertices.

    Examples
    --------
    >>> import numpy as np
    >>> square = [np.array([(0, 0), (2, 0), (2, 2), (0, 2)], dtype=float)]
    >>> point_in_rings((1, 1), square), point_in_rings((2, 1), square), point_in_rings((3, 1), square)
    (1, 0, -1)
    """
    p = np.asarray(point, dtype=np.float64)
    _check_finite(point=p)
    on_boundary = False
    for ring in rings:
        _check_finite(rings=ring)
        u, v = ring, np.roll(ring, -1, axis=0)
        o = orient2d_many(u, v, p)
        box = (
            (np.minimum(u[:, 0], v[:, 0]) <= p[0])
            & (p[0] <= np.maximum(u[:, 0], v[:, 0]))
            & (np.minimum(u[:, 1], v[:, 1]) <= p[1])
            & (p[1] <= np.maximum(u[:, 1], v[:, 1]))
        )
        if np.any((o == 0) & box):
            on_boundary = True
            continue
        up = (u[:, 1] <= p[1]) & (v[:, 1] > p[1]) & (o > 0)
        down = (v[:, 1] <= p[1]) & (u[:, 1] > p[1]) & (o < 0)
        if int(np.count_nonzero(up)) - int(np.count_nonzero(down)) != 0:
            return 1
    return 0 if on_boundary else -1


def _direction_side(v: NDArray[np.float64], w0: NDArray, w1: NDArray, t: NDArray) -> int:
    """Side of the ray ``v -> t`` at vertex ``v`` of a CCW ring with neighbours ``w0 -> v -> w1``.

    ``1`` into the interior, ``0`` along an incident edge, ``-1`` into the exterior.
    """
    o_in, o_out = orient2d(w0, v, t), orient2d(v, w1, t)
    forward = np.dot(t - v, w1 - v) > 0
    backward = np.dot(t - v, w0 - v) > 0
    if (o_out == 0 and forward) or (o_in == 0 and backward):
        return 0
    turn = orient2d(w0, v, w1)
    if turn > 0:
        inside = o_in > 0 and o_out > 0
    elif turn < 0:
        inside = o_in > 0 or o_out > 0
    else:
        inside = o_out > 0
    return 1 if inside else -1


def segment_sides(p: ArrayLike, q: ArrayLike, rings: list[NDArray[np.float64]], /) -> tuple[bool, bool]:
    """Exactly decide whether the closed segment ``p q`` meets the interior and the exterior of polygons.

    Parameters
    ----------
    p, q : (2,) array_like
        Segment endpoints.
    rings : list of (n_k, 2) float64 ndarray
        Counter-clockwise shells of interior-disjoint simple polygons, without repeated closing vertex
        (as held by :attr:`nfz.Zone.rings`).

    Returns
    -------
    meets_interior, meets_exterior : bool
        Whether some point of the segment lies in the open interior of the union of the polygons, and
        whether some point lies strictly outside all of them.  Points on a boundary count for neither,
        so a segment along an edge, through a vertex or touching the boundary meets neither side there.

    Raises
    ------
    InvalidArgumentError
        If a coordinate is NaN or infinite.

    Notes
    -----
    A proper crossing of an edge (strict orientations on both segments) meets both sides.  Otherwise
    the segment touches the boundary only at *contact points* that are float points: polygon vertices on
    the segment and the segment's own endpoints.  Between consecutive contacts (sorted exactly along the
    segment's dominant axis) the open piece lies in a single face, decided at its first contact by exact
    wedge tests.  No intersection point is ever rounded.

    Time complexity: O(n + k n_k) for n edges and k contact points.

    Examples
    --------
    >>> import numpy as np
    >>> square = [np.array([(0, 0), (2, 0), (2, 2), (0, 2)], dtype=float)]
    >>> segment_sides((-1, 1), (3, 1), square)
    (True, True)
    >>> segment_sides((-1, 0), (3, 0), square)  # along an edge
    (False, True)
    >>> segment_sides((0, 0), (2, 2), square)  # the diagonal, vertex to vertex
    (True, False)
    """
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    _check_finite(p=p, q=q)
    for ring in rings:
        _check_finite(rings=ring)
    if np.array_equal(p, q):
        loc = point_in_rings(p, rings)
        return loc > 0, loc < 0
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    near = [r for r in rings if not (np.any(r.min(axis=0) > hi) or np.any(r.max(axis=0) < lo))]
    if not near:
        return False, True
    u, v = _ring_edges(near)
    o_u = orient2d_many(p, q, u)
    o_v = orient2d_many(p, q, v)
    cand = np.nonzero(o_u * o_v < 0)[0]
    if cand.size:
        o_p = orient2d_many(u[cand], v[cand], p)
        o_q = orient2d_many(u[cand], v[cand], q)
        if np.any(o_p * o_q < 0):
            return True, True
    # Contact points: the endpoints and the vertices lying on the closed segment.
    on = (o_u == 0) & np.all(u >= lo, axis=1) & np.all(u <= hi, axis=1)
    axis = int(np.argmax(np.abs(q - p)))
    points = np.concatenate([p[None], q[None], u[on]])
    keys = points[:, axis] if q[axis] > p[axis] else -points[:, axis]
    points = np.unique(points[np.argsort(keys, kind="stable")], axis=0)
    keys = points[:, axis] if q[axis] > p[axis] else -points[:, axis]
    points = points[np.argsort(keys, kind="stable")]
    sides: set[int] = {point_in_rings(p, near), point_in_rings(q, near)}
    for c, t in itertools.pairwise(points):
        sides.add(_piece_side(c, t, near))
        if len(sides - {0}) == 2:
            break
    return 1 in sides, -1 in sides


def _piece_side(c: NDArray[np.float64], t: NDArray[np.float64], rings: list[NDArray[np.float64]]) -> int:
    """Face of the open piece ``(c, t)`` of a segment that touches no boundary strictly between them."""
    found: list[int] = []
    for ring in rings:
        nxt, prv = np.roll(ring, -1, axis=0), np.roll(ring, 1, axis=0)
        at_vertex = np.nonzero(np.all(ring == c, axis=1))[0]
        for i in at_vertex:
            found.append(_direction_side(c, prv[i], nxt[i], t))
        o = orient2d_many(ring, nxt, c)
        inside_edge = (
            (o == 0)
            & np.all(np.minimum(ring, nxt) <= c, axis=1)
            & np.all(np.maximum(ring, nxt) >= c, axis=1)
            & ~np.all(ring == c, axis=1)
            & ~np.all(nxt == c, axis=1)
        )
        for i in np.nonzero(inside_edge)[0]:
            found.append(orient2d(ring[i], nxt[i], t))
    if not found:
        return point_in_rings(c, rings)
    if 1 in found:
        return 1
    return 0 if 0 in found else -1
