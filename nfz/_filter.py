"""Shewchuk's float filter for the orientation determinant: the one home of its constants (private).

The orientation of ``(a, b, c)`` is the sign of ``det = left - right`` with ``left = (bx - ax)(cy - ay)``
and ``right = (by - ay)(cx - ax)``.  Evaluated in floats, its sign is certain when

    ``|det| > (3 + 16 eps) eps (|left| + |right|) + TINY``,  ``eps = 2**-53``

(Shewchuk, "Adaptive precision floating-point arithmetic and fast robust geometric predicates", 1997).
The bound assumes that nothing under- or overflowed.  The added ``TINY`` leaves undecided every value small
enough to have lost precision to underflow (the few absolute errors of gradual underflow are far below it,
and ``|det| <= |left| + |right|``), and an overflow gives an infinity or a NaN, for which the comparison
fails.  So an input holding a NaN or an infinity is never decided by the filter either: the callers check
finiteness and run their exact stages only for what the filter leaves undecided.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["CCW_ERRBOUND", "EPS", "TINY", "error_bound", "sure_signs", "surely_left"]

#: Unit roundoff of float64.
EPS = 2.0**-53
#: Shewchuk's error-bound coefficient of the float orientation determinant.
CCW_ERRBOUND = (3.0 + 16.0 * EPS) * EPS
#: Absolute allowance for underflow: a determinant of at most this magnitude is never decided in floats.
TINY = 2.0**-900

_F = float | NDArray[np.float64]


def error_bound(left: _F, right: _F) -> _F:
    """The bound that ``|left - right|`` must exceed for its float sign to be certain (broadcasting).

    Works on floats and arrays alike; with arrays, call it under ``np.errstate(over="ignore",
    invalid="ignore")`` when the products may have overflowed.
    """
    return CCW_ERRBOUND * (abs(left) + abs(right)) + TINY


def sure_signs(left: NDArray[np.float64], right: NDArray[np.float64]) -> tuple[NDArray, NDArray[np.bool_]]:
    """``det = left - right`` and where its float sign is certain (broadcasting).

    Parameters
    ----------
    left, right : (...) float64 ndarray
        The two rounded products of the orientation determinant.

    Returns
    -------
    det : (...) float64 ndarray
    sure : (...) bool ndarray
        True where ``sign(det)`` is the exact sign of the determinant; False where an exact stage must
        decide (near-collinear, possibly under- or overflowed, or non-finite).
    """
    det = left - right
    return det, np.abs(det) > error_bound(left, right)


def surely_left(ax: _F, ay: _F, bx: _F, by: _F, qx: _F, qy: _F) -> NDArray[np.bool_]:
    """True only where ``q`` is certainly strictly left of the directed line ``a -> b`` (broadcasting).

    The conservative half of the filter for callers that only need "certainly left": False both where
    ``q`` is right of or on the line and where the filter cannot decide.  Written with in-place operations
    (the hull's prefilter calls it on millions of points).
    """
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        left = (bx - ax) * (qy - ay)
        right = (by - ay) * (qx - ax)
        bound = np.abs(left)
        bound += np.abs(right)
        bound *= CCW_ERRBOUND
        bound += TINY
        left -= right
        return left > bound
