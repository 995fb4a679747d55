"""Small geometric helpers shared by the simulator's stages (private)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "swept_gap_sq",
]

FloatArray = NDArray[np.float64]


def swept_gap_sq(positions: FloatArray, velocities: FloatArray, dt: float, targets: FloatArray) -> FloatArray:
    """Squared distance from each target to the segment flown in the last step, ``q - p dt -> q``: the
    swept arrival test of :func:`arrive` and of route following (:meth:`flocking.Routes.arrive`).

    Parameters
    ----------
    positions, velocities : (n, dim) ndarray
        The agents after the dynamics stage.
    dt : float
        The step.
    targets : (n, dim) ndarray
        One target (goal or waypoint) per agent.

    Returns
    -------
    (n,) ndarray
        The squared distances.

    Time complexity: O(n dim).
    """
    dim = positions.shape[1]
    # coordinate by coordinate: much faster than row sums of (n, dim) arrays
    flown = [dt * velocities[:, k] for k in range(dim)]
    start = [targets[:, k] - positions[:, k] + flown[k] for k in range(dim)]  # target - start
    length_sq = sum(f * f for f in flown)
    dot = sum(g * f for g, f in zip(start, flown, strict=True))
    along = np.divide(dot, length_sq, out=np.zeros(len(positions)), where=length_sq > 0.0)
    np.clip(along, 0.0, 1.0, out=along)
    return sum((g - along * f) ** 2 for g, f in zip(start, flown, strict=True))
