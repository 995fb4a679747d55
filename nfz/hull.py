"""Exact convex hulls by the Graham scan of myCopter D5.5, §4.1.1.

The scan is the report's: take the lowest point ``p0`` (lowest y, then lowest x), sort the other points by
polar angle counter-clockwise around ``p0``, and walk them in that order, rejecting every point at which the
chain does not turn left.  Every decision is exact for finite float input:

* orientations come from :func:`nfz.predicates.orient2d` / :func:`~nfz.predicates.orient2d_many` (a Shewchuk
  float filter with an exact rational fallback);
* the polar sort is exact too (see :func:`_polar_order`): a float pre-sort by a pseudo-angle whose
  rounding error is rigorously bounded, after which every run of keys that are too close to call is
  re-sorted by exact integer keys (the pseudo-angle in exact arithmetic, then distance along the ray).

Because a convex hull's vertex sequence is unique (its extreme points, counter-clockwise from ``p0``), the
step-by-step scan, the vectorised fast path and any exact oracle must agree element for element.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._filter import surely_left
from .errors import InvalidArgumentError
from .predicates import orient2d, orient2d_many

__all__ = [
    "GrahamStep",
    "GrahamTrace",
    "graham_scan",
    "graham_scan_trace",
]

HullMethod = Literal["auto", "fast", "stepwise"]
_F = float | NDArray[np.float64]
_METHODS = ("auto", "fast", "stepwise")

# Absolute bound on the rounding error of the float pseudo-angle (see _pseudo_angle): 4u + O(u^2) + 2^-1074
# with u = 2^-53; we use 8u.  Keys whose computed gap is at most twice that may be out of order.
_KEY_ERR = 2.0**-50
_KEY_GAP = 2.0 * _KEY_ERR
# "auto" runs the stepwise scan below this many points; the fast path prefilters from _FAST_MIN points on and
# peels (vectorised) sorted sequences longer than _PEEL_MIN, scanning shorter ones (numpy calls cost more).
_AUTO_FAST = 256
_FAST_MIN = 64
_PEEL_MIN = 256
_PEEL_PASSES = 64


@dataclass(frozen=True)
class GrahamStep:
    """One step of the scan: the point considered, the points popped before it was pushed, the stack after.

    All entries are row indices into :attr:`GrahamTrace.points`.
    """

    point: int
    popped: tuple[int, ...]
    stack: tuple[int, ...]

    @property
    def accepted_directly(self) -> bool:
        """True when the chain turned left at the previous top, so nothing was rejected at this step."""
        return not self.popped


@dataclass(frozen=True, eq=False)
class GrahamTrace:
    """Record of one step-by-step Graham scan, as drawn in Figs 8-11 of the report (arrays are read-only).

    Attributes
    ----------
    points : (n, 2) float64 ndarray
        The validated input points (duplicates included); every index below refers to a row of it.
    p0 : int
        Index of the start point: lowest y, then lowest x (the first such row if it is repeated).
    order : (k,) int64 ndarray
        Indices of the distinct points other than ``p0``, in exact counter-clockwise polar order about ``p0``
        (ties in angle by increasing distance).  Duplicates are represented by their first row.
    steps : tuple of GrahamStep
        One step per entry of ``order``, in that order (the first is pushed onto ``[p0]`` unconditionally).
    hull : (h, 2) float64 ndarray
        The result, equal to ``graham_scan(points)``.
    """

    points: NDArray[np.float64]
    p0: int
    order: NDArray[np.int64]
    steps: tuple[GrahamStep, ...]
    hull: NDArray[np.float64]

    @property
    def hull_indices(self) -> tuple[int, ...]:
        """Indices of the hull vertices (the final stack), counter-clockwise from ``p0``."""
        return self.steps[-1].stack if self.steps else (self.p0,)

    @property
    def rejected(self) -> tuple[int, ...]:
        """Indices of every point the scan popped, in the order they were rejected."""
        return tuple(i for step in self.steps for i in step.popped)


def _as_points(points: ArrayLike) -> NDArray[np.float64]:
    """Validate ``points`` into an ``(n, 2)`` float64 array with ``n >= 1`` (a view when possible)."""
    try:
        arr = np.asarray(points)
        if arr.dtype.kind != "c":  # casting complex would silently drop the imaginary parts
            arr = arr.astype(np.float64, copy=False)
    except (TypeError, ValueError) as err:
        raise InvalidArgumentError(
            "`points` must be an (n, 2) array of finite floats, "
            f"but found {type(points).__name__} {points!r:.80}."
        ) from err
    if arr.dtype.kind == "c":
        bad = arr.ravel()[np.flatnonzero(arr.imag)]
        raise InvalidArgumentError(
            f"`points` must be real, but found complex values of dtype {arr.dtype}"
            + (f" (e.g. {complex(bad[0])!r})." if len(bad) else ".")
        )
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise InvalidArgumentError(
            f"`points` must be an (n, 2) array with n >= 1, but found shape {arr.shape}."
        )
    if not (np.isfinite(arr.min()) and np.isfinite(arr.max())):  # two fast reductions; NaN propagates
        bad = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise InvalidArgumentError(f"`points` must be finite, but found {arr[bad].tolist()} at row {bad}.")
    return arr


def _lowest(x: NDArray[np.float64], y: NDArray[np.float64]) -> int:
    """Index of the lowest point (lowest y, then lowest x, then first row)."""
    low = np.flatnonzero(y == y.min())
    return int(low[np.argmin(x[low])])


def _pseudo_angle(dx: NDArray[np.float64], dy: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Float pseudo-angle ``-dx / (|dx| + dy)`` in ``[-1, 1)``, strictly increasing with the polar angle.

    Valid for ``dy >= 0`` and ``(dx, dy) != 0`` (the points other than ``p0``).  If ``dx, dy`` carry relative
    errors of at most ``u = 2^-53`` (they are rounded differences; an underflowing difference is exact), the
    computed key differs from the true pseudo-angle of the exact differences by at most
    ``4u + O(u^2) + 2^-1074``, which is below ``_KEY_ERR = 8u``: the sum of two non-negative terms and the
    quotient each add one rounding, and ``|key| <= 1`` turns relative into absolute error.  Returns None when
    a difference or sum overflowed (coordinates beyond ~1e308), where no bound holds.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        s = np.abs(dx) + dy
        if not np.isfinite(s).all():
            return None
        return -dx / s


def _exact_ints(v: NDArray[np.float64], scale: int) -> list[int]:
    """The finite floats ``v`` times ``2**scale``, as exact Python integers (``scale`` must make them so).

    ``frexp`` writes ``v = m 2^e`` with ``|m|`` in ``[1/2, 1)``, so ``M = m 2^53`` is an integer (53
    significant bits, also for subnormals) and ``v 2^scale = M 2^(e - 53 + scale)``.
    """
    m, e = np.frexp(v)
    mant = (m * 2.0**53).astype(np.int64).tolist()
    return [k << s for k, s in zip(mant, (e.astype(np.int64) - 53 + scale).tolist(), strict=True)]


def _exact_sort(
    x: NDArray[np.float64], y: NDArray[np.float64], x0: float, y0: float, idx: NDArray[np.intp]
) -> NDArray[np.intp]:
    """Sort ``idx`` exactly by polar angle about ``(x0, y0)``, ties by distance, by exact integer keys.

    Every float is an integer multiple of ``2^-1074``, so after scaling all coordinates by one power of two
    (the smallest that makes them integers) the differences ``DX, DY`` from ``p0`` are exact integers.  The
    pseudo-angle ``-DX / (|DX| + DY)`` (see :func:`_pseudo_angle`) is strictly increasing with the angle in
    ``[0, pi)``.  Its denominators are at most ``2^B``, so two different values differ by at least
    ``2^-2B`` and the integer ``floor(-DX 2^P / (|DX| + DY))`` with ``P = 2B + 1`` orders the points
    exactly as the pseudo-angle does, equal keys meaning the same ray.  Along one ray the distance from
    ``p0`` orders the points as the lexicographic order of ``(y, x)`` does (y grows strictly, or the ray is
    horizontal and x grows), an exact float comparison.  The final index key keeps equal points in index
    order.  The keys are sorted by Python's library sort (Timsort).

    Time complexity: O(n log n) comparisons of O(b)-bit integers in the worst case, for any input order
    (``b`` <= about 4,300 bits: the span of float exponents).
    """
    xs, ys = x[idx], y[idx]
    _, ex = np.frexp(np.concatenate((xs, ys, [x0, y0])))
    scale = int(53 - ex.min())  # the largest 53 - e: every coordinate times 2^scale is an integer
    xi, yi = _exact_ints(xs, scale), _exact_ints(ys, scale)
    x0i, y0i = _exact_ints(np.array([x0, y0]), scale)
    dx = [v - x0i for v in xi]
    den = [abs(u) + v - y0i for u, v in zip(dx, yi, strict=True)]
    bits = 2 * max(d.bit_length() for d in den) + 1
    keys = [(-u << bits) // d for u, d in zip(dx, den, strict=True)]
    rows = sorted(zip(keys, ys.tolist(), xs.tolist(), idx.tolist(), strict=True))
    return np.array([row[3] for row in rows], dtype=np.intp)


def _polar_order(x: NDArray[np.float64], y: NDArray[np.float64], i0: int) -> NDArray[np.intp]:
    """Indices of the distinct points other than point ``i0``, in exact CCW polar order about it.

    Points on one ray from ``p0`` come by increasing distance; each group of equal points is represented by
    its lowest index.  ``p0 = (x[i0], y[i0])`` must be the lowest point, so that every other angle is in
    ``[0, pi)``.

    Proof of exactness: let ``k`` be the true pseudo-angle of a point (strictly increasing with its angle) and
    ``k'`` its computed value, ``|k - k'| <= e`` (:func:`_pseudo_angle`).  After sorting by ``k'``, cut the
    sequence wherever consecutive ``k'`` differ by more than ``2e``.  If ``a`` precedes ``b`` in the true
    order but not in the pre-sort, then ``k'(b) <= k'(a) <= k'(b) + 2e``, every key between them lies in that
    interval and no cut separates them.  Across a cut, ``k'(b) - k'(a) > 2e`` forces ``k(b) > k(a)``.  So the
    runs are in the right order, and re-sorting every run of two or more by exact keys
    (:func:`_exact_sort`) yields the exact order.  (The float gap test errs only towards joining runs:
    rounding is monotone and ``2e`` is a float.)  When the differences overflow no bound holds, and the whole
    set is sorted exactly.

    Time complexity: O(n log n) in the worst case, for any input order: a vectorised float sort, then an
    O(r log r) exact re-sort of each run of r nearly tied angles.
    """
    x0, y0 = float(x[i0]), float(y[i0])
    others = np.flatnonzero((x != x0) | (y != y0))
    if len(others) == 0:
        return others
    with np.errstate(over="ignore", invalid="ignore"):
        key = _pseudo_angle(x[others] - x0, y[others] - y0)
    if key is None:
        order = _exact_sort(x, y, x0, y0, others)
    else:
        pre = np.argsort(key, kind="stable")
        order = others[pre]
        close = np.diff(key[pre]) <= _KEY_GAP
        if close.any():
            edges = np.diff(np.concatenate(([0], close.view(np.int8), [0])))
            starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) + 1
            for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
                order[a:b] = _exact_sort(x, y, x0, y0, np.sort(order[a:b]))
    # The order is total up to equal points, which are therefore adjacent: keep the first of each group.
    keep = np.ones(len(order), dtype=bool)
    keep[1:] = (x[order[1:]] != x[order[:-1]]) | (y[order[1:]] != y[order[:-1]])
    return order[keep]


def _scan(
    xy: Sequence[Sequence[float]], seq: Sequence[int], recorder: list[GrahamStep] | None = None
) -> list[int]:
    """The report's scan over ``seq = [p0, *polar order]``: push each point after popping every non-left turn.

    ``xy[i]`` is the point with index ``i``.  When ``recorder`` is a list, one :class:`GrahamStep` per point
    of ``seq[1:]`` is appended to it.  Returns the final stack (the hull's indices, counter-clockwise from
    p0).
    """
    stack = [seq[0]]
    for i in seq[1:]:
        popped: list[int] = []
        p = xy[i]
        while len(stack) >= 2 and orient2d(xy[stack[-2]], xy[stack[-1]], p) <= 0:
            popped.append(stack.pop())
        stack.append(i)
        if recorder is not None:
            recorder.append(GrahamStep(point=i, popped=tuple(popped), stack=tuple(stack)))
    return stack


def _akl_toussaint(x: NDArray[np.float64], y: NDArray[np.float64], i0: int) -> NDArray[np.intp]:
    """Indices of the points that may be on the hull: all but those strictly inside an octagon of extremes.

    The octagon joins the points extreme in the 8 directions of the axes and diagonals, counter-clockwise.
    Its vertices are input points, and the diagonal extremes are found with rounded ``x + y`` and ``x - y``,
    so it may even be non-convex; that does not matter.  A point strictly left of every directed edge of a
    closed polygon is wound around positively, hence lies in the interior of the convex hull of the polygon's
    vertices, so it is not on the hull and may be dropped.  Points are dropped only when a float test with
    Shewchuk's error bound proves this, or when they are inside an axis-parallel box whose four corners were
    proved (exactly) strictly left of every edge (the box is in the intersection of those open half-planes, a
    convex set).

    Time complexity: O(n).
    """
    with np.errstate(over="ignore", invalid="ignore"):
        s, d = x + y, x - y
    picks = [
        i0,
        np.argmax(d),
        np.argmax(x),
        np.argmax(s),
        np.argmax(y),
        np.argmin(d),
        np.argmin(x),
        np.argmin(s),
    ]
    verts: list[int] = []
    for i in map(int, picks):
        if not verts or (x[i], y[i]) != (x[verts[-1]], y[verts[-1]]):
            verts.append(i)
    while len(verts) > 1 and (x[verts[0]], y[verts[0]]) == (x[verts[-1]], y[verts[-1]]):
        verts.pop()
    if len(verts) < 3:
        return np.arange(len(x))
    vx, vy = x[verts], y[verts]
    ax, ay, bx, by = vx, vy, np.roll(vx, -1), np.roll(vy, -1)
    edges = list(zip(ax.tolist(), ay.tolist(), bx.tolist(), by.tolist(), strict=True))

    inside = np.zeros(len(x), dtype=bool)
    candidates = None
    # the box spanned by the diagonal extremes (SE: max x - y, ...), shrunk a little, if proved inside
    se, ne, nw, sw = picks[1], picks[3], picks[5], picks[7]
    xlo, xhi = max(x[sw], x[nw]), min(x[se], x[ne])
    ylo, yhi = max(y[sw], y[se]), min(y[nw], y[ne])
    with np.errstate(over="ignore", invalid="ignore"):
        wx, wy = (xhi - xlo) * 2.0**-20, (yhi - ylo) * 2.0**-20
        xlo, xhi, ylo, yhi = xlo + wx, xhi - wx, ylo + wy, yhi - wy
    if np.isfinite([xlo, xhi, ylo, yhi]).all() and xlo < xhi and ylo < yhi:
        corners = np.array([[xlo, ylo], [xhi, ylo], [xhi, yhi], [xlo, yhi]])
        if (
            orient2d_many(np.column_stack((ax, ay))[:, None], np.column_stack((bx, by))[:, None], corners) > 0
        ).all():
            inbox = x > xlo
            inbox &= x < xhi
            inbox &= y > ylo
            inbox &= y < yhi
            inside = inbox
            candidates = np.flatnonzero(~inbox)
    if candidates is None:
        qx, qy, pos = x, y, np.arange(len(x))
    else:
        qx, qy, pos = x[candidates], y[candidates], candidates
    if len(pos) <= 4096:  # few candidates: all edges in one broadcast call
        sure = surely_left(ax[:, None], ay[:, None], bx[:, None], by[:, None], qx, qy).all(axis=0)
        pos = pos[sure]
    else:  # many (points in convex position): test edge by edge on the shrinking set still inside
        for ex in edges:
            sure = surely_left(*ex, qx, qy)
            qx, qy, pos = qx[sure], qy[sure], pos[sure]
    inside[pos] = True
    return np.flatnonzero(~inside)


def _peel(
    x: NDArray[np.float64], y: NDArray[np.float64], seq: NDArray[np.intp]
) -> tuple[NDArray[np.intp], bool]:
    """Vectorised Graham scan: repeatedly drop, all at once, every point where the polar chain turns non-left.

    ``seq`` is ``[p0, *exact polar order]`` of distinct points.  A point ``b`` with neighbours ``a, c`` at
    which ``orient2d(a, b, c) <= 0`` lies in the closed triangle ``p0 a c`` (it is angularly between ``a`` and
    ``c`` and not beyond their chord), so it is not an extreme point of the set; dropping any set of
    non-extreme points leaves the hull unchanged, so simultaneous drops are safe.  The last point (greatest
    angle, farthest on that ray) is always a hull vertex and is never tested.  Only the neighbours of dropped
    points need re-testing.  When nothing is left to drop, every remaining turn is strictly left around a
    star-shaped polygon, so it is convex and its vertices are exactly the hull's.  Returns the pair
    ``(seq, converged)``; if not converged within ``_PEEL_PASSES`` passes the caller finishes with the
    sequential scan (which is valid on any sorted subsequence).
    """
    pts = np.column_stack((x, y))
    dirty = np.ones(len(seq), dtype=bool)
    for _ in range(_PEEL_PASSES):
        dirty[0] = dirty[-1] = False
        pos = np.flatnonzero(dirty)
        if len(pos) == 0:
            return seq, True
        turn = orient2d_many(pts[seq[pos - 1]], pts[seq[pos]], pts[seq[pos + 1]])
        drop = pos[turn <= 0]
        if len(drop) == 0:
            return seq, True
        dropped = np.zeros(len(seq), dtype=bool)
        dropped[drop] = True
        near = np.zeros(len(seq), dtype=bool)
        near[:-1] |= dropped[1:]
        near[1:] |= dropped[:-1]
        kept = ~dropped
        seq, dirty = seq[kept], near[kept]
    return seq, False


def _check_method(method: str) -> None:
    if method not in _METHODS:
        raise InvalidArgumentError(
            f"`method` must be one of {', '.join(map(repr, _METHODS))}, but found {method!r}."
        )


def graham_scan(points: ArrayLike, /, *, method: HullMethod = "auto") -> NDArray[np.float64]:
    """Exact convex hull of a planar point set by the Graham scan (D5.5, §4.1.1).

    Parameters
    ----------
    points : (n, 2) array_like
        Finite coordinates, ``n >= 1``, converted to float64.  Duplicates are allowed.
    method : {"auto", "fast", "stepwise"}, keyword-only
        ``"stepwise"`` runs the report's scan point by point (the code path of :func:`graham_scan_trace`).
        ``"fast"`` first drops points proved inside an octagon of extreme points (Akl-Toussaint), then sorts
        the rest and removes non-left turns in vectorised passes.  ``"auto"`` uses ``"stepwise"`` for small
        inputs and ``"fast"`` otherwise.  All three return the identical array.

    Returns
    -------
    (h, 2) float64 ndarray
        The hull's vertices (rows of ``points``), counter-clockwise, starting at ``p0``, the lowest point
        (lowest y, then lowest x), without a repeated closing vertex.  Points in the relative interior of a
        hull edge are not vertices.  If all distinct points are collinear the result is their two extreme
        points ``[p0, q]`` (``h = 2``), and if there is only one distinct point it is that point (``h = 1``).

    Raises
    ------
    InvalidArgumentError
        If ``points`` is not a real ``(n, 2)`` array with ``n >= 1`` (complex input is refused, not cast),
        contains NaN or infinity, or if ``method`` is not one of the valid names.

    Notes
    -----
    Every orientation and every comparison of the polar sort is exact, so the result is the exact hull of the
    float input (no epsilon): nearly collinear triples are resolved correctly however close they are.

    Time complexity: O(n log n); the fast path is O(n) plus O(m log m) for the m points that survive the
    octagon filter (few for uniform inputs, all of them when the points are in convex position).

    Examples
    --------
    >>> graham_scan([(0, 0), (2, 0), (1, 1), (2, 2), (0, 2), (1, 0)])
    array([[0., 0.],
           [2., 0.],
           [2., 2.],
           [0., 2.]])
    >>> graham_scan([(3, 3), (1, 1), (2, 2)])  # collinear: the two extreme points
    array([[1., 1.],
           [3., 3.]])
    >>> graham_scan([(0, 0), (1, 1e-300), (2, 0)])  # a strictly left turn, however slight
    array([[0.e+000, 0.e+000],
           [2.e+000, 0.e+000],
           [1.e+000, 1.e-300]])
    """
    _check_method(method)
    pts = _as_points(points)
    if method == "stepwise" or (method == "auto" and len(pts) < _AUTO_FAST):
        return _stepwise(pts + 0.0)[0]  # + 0.0: a copy in which -0.0 is +0.0 (equal points, equal bits)
    return _fast(pts)


def _stepwise(
    pts: NDArray[np.float64], recorder: list[GrahamStep] | None = None
) -> tuple[NDArray[np.float64], int, NDArray[np.intp]]:
    """The report's scan on validated points without ``-0.0``: ``(hull, p0 index, polar order)``."""
    x, y = pts[:, 0], pts[:, 1]
    i0 = _lowest(x, y)
    order = _polar_order(x, y, i0)
    stack = _scan(pts.tolist(), [i0, *order.tolist()], recorder)
    return pts[stack], i0, order


def _fast(pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """Akl-Toussaint prefilter, exact polar sort and vectorised peeling; exactly the stepwise result."""
    x, y = pts[:, 0] + 0.0, pts[:, 1] + 0.0  # contiguous copies in which -0.0 is +0.0
    i0 = _lowest(x, y)
    keep = _akl_toussaint(x, y, i0) if len(x) >= _FAST_MIN else np.arange(len(x))
    xs, ys = x[keep], y[keep]
    j0 = int(np.searchsorted(keep, i0))
    seq = np.concatenate(([j0], _polar_order(xs, ys, j0)))
    if len(seq) > 2:
        converged = False
        if len(seq) > _PEEL_MIN:
            seq, converged = _peel(xs, ys, seq)
        if not converged:
            sub = np.column_stack((xs[seq], ys[seq])).tolist()
            seq = seq[_scan(sub, range(len(seq)))]
    idx = keep[seq]
    return np.column_stack((x[idx], y[idx]))


def graham_scan_trace(points: ArrayLike, /) -> GrahamTrace:
    """Run the step-by-step Graham scan and record it (the data behind Figs 8-11 of D5.5).

    Parameters
    ----------
    points : (n, 2) array_like
        As for :func:`graham_scan`.

    Returns
    -------
    GrahamTrace
        ``p0``, the exact polar order, and for every point in that order the points it caused to be rejected
        and the stack after it was pushed.  ``trace.hull`` equals ``graham_scan(points)``.

    Raises
    ------
    InvalidArgumentError
        If ``points`` is not a finite ``(n, 2)`` array with ``n >= 1``.

    Time complexity: O(n log n).

    Examples
    --------
    >>> t = graham_scan_trace([(0, 0), (2, 0), (1, 0.5), (2, 2), (0, 2)])
    >>> t.p0, t.order.tolist()
    (0, [1, 2, 3, 4])
    >>> [(s.point, s.popped) for s in t.steps]  # (2, 0) -> (1, 0.5) -> (2, 2) turns right: reject 2
    [(1, ()), (2, ()), (3, (2,)), (4, ())]
    >>> t.hull_indices
    (0, 1, 3, 4)
    """
    pts = _as_points(points) + 0.0
    steps: list[GrahamStep] = []
    hull, i0, order = _stepwise(pts, steps)
    order = order.astype(np.int64)
    for arr in (pts, order, hull):
        arr.flags.writeable = False
    return GrahamTrace(points=pts, p0=i0, order=order, steps=tuple(steps), hull=hull)
