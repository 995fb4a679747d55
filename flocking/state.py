"""The state of a population of agents, and the trajectory a simulation records.

Agents that reach their goal leave the simulation: :func:`~flocking.step` removes their rows from the
:class:`State`, and every agent keeps its integer id for life, so a row of a later state is found by its id.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ._checks import MAX_MAGNITUDE, as_vectors, bounded, too_large
from .errors import InvalidStateError

__all__ = [
    "MAX_MAGNITUDE",
    "State",
    "Trajectory",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# The array checks live in ._checks; the old private names stay for the modules that still import them.
_too_large = too_large
_bounded = bounded


@dataclass(frozen=True)
class State:
    """Positions, velocities and goals of ``n`` agents in ``dim`` dimensions, at one time.

    The dimension comes from `positions` (2 and 3 are the cases of interest; any ``dim >= 1`` works).

    Parameters
    ----------
    positions : (n, dim) array_like
        Positions ``q_i``, finite and at most :data:`MAX_MAGNITUDE` (1e150) in magnitude.
    velocities : (n, dim) array_like or None
        Velocities ``p_i``, likewise; ``None`` means all zero.
    goals : (n, dim) array_like or None
        Each agent's current goal ``q_goal_i``: its destination, or the next waypoint of a route (a later
        stage may move it), likewise bounded. ``None`` means the agents' own positions.
    ids : (n,) array_like of int or None
        Distinct ids that follow the agents when arrived ones leave; ``None`` means ``0, ..., n - 1``.
    time : float
        Simulated time in seconds.
    accelerations : (n, dim) array_like or None
        The accelerations applied in the step that led to this state (what a jerk bound,
        ``Params.max_jerk``, starts from), likewise bounded; ``None`` means all zero.

    Raises
    ------
    InvalidStateError
        If an array has the wrong shape or an entry that is not finite or exceeds :data:`MAX_MAGNITUDE`,
        or the ids are not distinct integers.

    Examples
    --------
    >>> s = State([[0.0, 0.0], [10.0, 0.0]], goals=[[50.0, 0.0], [50.0, 0.0]])
    >>> s.n, s.dim, s.ids.tolist(), s.velocities.tolist()
    (2, 2, [0, 1], [[0.0, 0.0], [0.0, 0.0]])
    >>> State([[0.0, float("nan")]])
    Traceback (most recent call last):
    ...
    flocking.errors.InvalidStateError: `positions` must be finite, but found np.float64(nan) at index (0, 1).
    >>> State([[1e300, 0.0]])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flocking.errors.InvalidStateError: `positions` must be at most 1e+150 in magnitude, but found ...
    """

    positions: FloatArray
    velocities: FloatArray = None  # type: ignore[assignment]
    goals: FloatArray = None  # type: ignore[assignment]
    ids: IntArray = None  # type: ignore[assignment]
    time: float = 0.0
    accelerations: FloatArray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        positions = as_vectors("positions", self.positions)
        shape = positions.shape
        velocities = (
            np.zeros(shape) if self.velocities is None else as_vectors("velocities", self.velocities, shape)
        )
        goals = positions.copy() if self.goals is None else as_vectors("goals", self.goals, shape)
        accelerations = (
            np.zeros(shape)
            if self.accelerations is None
            else as_vectors("accelerations", self.accelerations, shape)
        )
        if self.ids is None:
            ids = np.arange(shape[0], dtype=np.int64)
        else:
            ids = np.asarray(self.ids)
            if ids.shape != (shape[0],) or (ids.size and not np.issubdtype(ids.dtype, np.integer)):
                raise InvalidStateError(
                    f"`ids` must be an ({shape[0]},) array of integers, "
                    f"but found dtype {ids.dtype} and shape {ids.shape}."
                )
            if (
                ids.size
                and np.issubdtype(ids.dtype, np.unsignedinteger)
                and ids.max() > np.iinfo(np.int64).max
            ):
                raise InvalidStateError(f"`ids` must fit in int64, but found {int(ids.max())}.")
            ids = ids.astype(np.int64)
            if len(np.unique(ids)) != len(ids):
                raise InvalidStateError(f"`ids` must be distinct, but found {ids.tolist()[:20]!r}.")
        time = float(self.time)
        if not np.isfinite(time):
            raise InvalidStateError(f"`time` must be finite, but found {self.time!r}.")
        for name, value in (
            ("positions", positions),
            ("velocities", velocities),
            ("goals", goals),
            ("ids", ids),
            ("accelerations", accelerations),
        ):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "time", time)

    @property
    def n(self) -> int:
        """Number of agents still flying."""
        return int(self.positions.shape[0])

    @property
    def dim(self) -> int:
        """Dimension of space."""
        return int(self.positions.shape[1])

    @classmethod
    def _trusted(
        cls,
        positions: FloatArray,
        velocities: FloatArray,
        goals: FloatArray,
        ids: IntArray,
        time: float,
        accelerations: FloatArray | None = None,
    ) -> State:
        """A state from arrays already of the right shapes and dtypes and ids already distinct (the
        simulator's own results): only that positions and velocities are finite and within
        ``MAX_MAGNITUDE`` is checked, so a diverging simulation still fails loudly. `accelerations`
        ``None`` means all zero."""
        for name, value in (("positions", positions), ("velocities", velocities)):
            if not bounded(value):
                raise too_large(name, value)
        new = object.__new__(cls)
        for name, value in (
            ("positions", positions),
            ("velocities", velocities),
            ("goals", goals),
            ("ids", ids),
            ("time", float(time)),
            ("accelerations", np.zeros(positions.shape) if accelerations is None else accelerations),
        ):
            object.__setattr__(new, name, value)
        return new

    def take(self, rows: NDArray[np.bool_] | NDArray[np.intp], /) -> State:
        """The sub-population at `rows` (a boolean mask or row indices), ids and time kept.

        Parameters
        ----------
        rows : (n,) bool ndarray or (k,) int ndarray
            Rows to keep.

        Returns
        -------
        State
            The agents selected.
        """
        return State._trusted(
            self.positions[rows],
            self.velocities[rows],
            self.goals[rows],
            self.ids[rows],
            self.time,
            self.accelerations[rows],
        )


@dataclass(frozen=True)
class Trajectory:
    """What :func:`~flocking.simulate` records: states at the saved steps, by agent id.

    Attributes
    ----------
    times : (t,) ndarray
        Simulated time of each saved frame (the initial state is frame 0).
    ids : (n0,) int ndarray
        Ids of the initial agents; row ``k`` of the arrays below is agent ``ids[k]``.
    positions, velocities : (t, n0, dim) ndarray
        Per frame and agent; NaN once the agent has left.
    arrival_times : (n0,) ndarray
        When each agent reached its goal and left; NaN if it had not arrived by the end.
    final : State
        The state after the last step (without the agents that left).
    steps : int
        Number of steps taken.
    """

    times: FloatArray
    ids: IntArray
    positions: FloatArray
    velocities: FloatArray
    arrival_times: FloatArray
    final: State
    steps: int = field(default=0)

    @property
    def all_arrived(self) -> bool:
        """Whether every initial agent reached its goal."""
        return bool(np.isfinite(self.arrival_times).all())
