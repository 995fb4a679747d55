"""The five-stage simulator of the report D5.5 §2 (Fig. 2), over whole arrays of agents.

One :func:`step` runs, for all agents at once,

1. neighbour selection (:func:`select_stage`, simulator layer): the pairs within sensor range;
2. sensors (:func:`sense`): what each agent measures of itself and its neighbours, optionally noisy;
3. autopilot (:func:`autopilot`): the flocking control ``u_i`` plus any extra control terms, turned into a
   velocity command by Euler integration ``v_c(t) = u dt + v(t - 1)`` (§3.1.3);
4. actuators (:func:`actuate`): a first-order lag towards the command, with bounded acceleration and speed;
5. dynamics (:func:`integrate`, simulator layer): semi-implicit Euler integration of velocity and position;

followed by :func:`arrive`, which removes the agents that reached their goal. Each stage is a plain function
of arrays; a :class:`Pipeline` names the six, so any of them can be replaced, and carries extra
:class:`ControlTerm` callables that the autopilot adds to ``u_i`` (for example a repulsion from no-fly zones).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from . import _checks
from ._checks import count, flag
from ._geometry import swept_gap_sq
from .errors import InvalidStateError, InvalidTypeError
from .model import flocking_control
from .neighbours import NeighbourSearch, select_neighbours
from .params import Params
from .state import State, Trajectory, _bounded, _too_large

if TYPE_CHECKING:
    from .safety import SafetyFilter

__all__ = [
    "DEFAULT_PIPELINE",
    "ControlTerm",
    "Observations",
    "Pipeline",
    "actuate",
    "arrive",
    "autopilot",
    "integrate",
    "select_stage",
    "sense",
    "simulate",
    "step",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class Observations:
    """What the agents' sensors report in one step: the input of the autopilot.

    Attributes
    ----------
    positions, velocities : (n, dim) ndarray
        Each agent's own position and velocity.
    targets : (n, dim) ndarray
        Each agent's current goal.
    i, j : (m,) int ndarray
        Observed pairs: agent ``i[k]`` sees neighbour ``j[k]``.
    dq, dp : (m, dim) ndarray
        Measured relative position ``q_j - q_i`` and velocity ``p_j - p_i``.
    mutual : bool
        Whether each pair also stands for the reverse observation (``j`` sees ``i`` at ``-dq``, ``-dp``),
        true when sensing is noise-free.
    accelerations : (n, dim) ndarray or None
        Each agent's own acceleration in the last step (what a jerk bound starts from); ``None`` means
        all zero.
    ids : (n,) int ndarray or None
        Each agent's id (:attr:`State.ids`), which lets a safety filter follow its agents when the rows
        are reordered or agents leave; ``None`` means unknown.
    """

    positions: FloatArray
    velocities: FloatArray
    targets: FloatArray
    i: IntArray
    j: IntArray
    dq: FloatArray
    dp: FloatArray
    mutual: bool
    accelerations: FloatArray | None = None
    ids: IntArray | None = None


class ControlTerm(Protocol):
    """An extra control term: accelerations (n, dim) that the autopilot adds to ``u_i``."""

    def __call__(self, observations: Observations, params: Params, /) -> FloatArray: ...


class SelectStage(Protocol):
    """Stage 1: ``(state, params, *, workers) -> (i, j)`` unordered neighbour pairs."""

    def __call__(self, state: State, params: Params, /, *, workers: int) -> tuple[IntArray, IntArray]: ...


class SenseStage(Protocol):
    """Stage 2: ``(state, pairs, params, *, rng) -> Observations``."""

    def __call__(
        self,
        state: State,
        pairs: tuple[IntArray, IntArray],
        params: Params,
        /,
        *,
        rng: np.random.Generator | None,
    ) -> Observations: ...


class AutopilotStage(Protocol):
    """Stage 3: ``(observations, params, *, terms, workers) -> (n, dim)`` velocity commands."""

    def __call__(
        self, observations: Observations, params: Params, /, *, terms: tuple[ControlTerm, ...], workers: int
    ) -> FloatArray: ...


class ActuateStage(Protocol):
    """Stage 4: ``(commands, state, params) -> (n, dim)`` accelerations."""

    def __call__(self, commands: FloatArray, state: State, params: Params, /) -> FloatArray: ...


class IntegrateStage(Protocol):
    """Stage 5: ``(state, accelerations, params) -> State`` one step later."""

    def __call__(self, state: State, accelerations: FloatArray, params: Params, /) -> State: ...


class ArriveStage(Protocol):
    """After stage 5: ``(state, params) -> State`` without the agents that arrived."""

    def __call__(self, state: State, params: Params, /) -> State: ...


def select_stage(state: State, params: Params, /, *, workers: int = 1) -> tuple[IntArray, IntArray]:
    """Stage 1, neighbour selection: the unordered pairs within ``min(r, sensor_range)`` of each other.

    Parameters
    ----------
    state : State
        The agents.
    params : Params
        Supplies the selection radius.
    workers : int, keyword-only
        Threads for the k-d tree search, 1 or 2.

    Returns
    -------
    i, j : (m,) int ndarray
        The pairs, ``i < j``.

    Raises
    ------
    InvalidStateError
        If the agents are too crowded: more candidate pairs than ``params.max_pairs(n, dim)`` (see
        ``Params.max_crowding``).

    Time complexity: O(n log n + m).
    """
    return select_neighbours(
        state.positions,
        params.selection_radius,
        workers=workers,
        max_pairs=params.max_pairs(state.n, state.dim),
    )


def sense(
    state: State,
    pairs: tuple[IntArray, IntArray],
    params: Params,
    /,
    *,
    rng: np.random.Generator | None = None,
) -> Observations:
    """Stage 2, sensors: relative positions and velocities of the selected neighbours.

    The sensors' range is the selection radius (stage 1). Without noise the measurements are exact and
    symmetric, and each unordered pair is reported once (``mutual=True``). With ``params.position_noise``
    or ``params.velocity_noise`` each agent measures each neighbour with its own independent Gaussian
    error, so both directions are reported (``mutual=False``).

    Parameters
    ----------
    state : State
        The agents.
    pairs : tuple of two (m,) int ndarray
        Unordered pairs from stage 1.
    params : Params
        Supplies the noise levels.
    rng : numpy.random.Generator or None, keyword-only
        Source of the noise; required when there is noise.

    Returns
    -------
    Observations
        The measurements.

    Raises
    ------
    InvalidTypeError
        If there is noise and `rng` is not a :class:`numpy.random.Generator`.
    """
    i, j = pairs
    q, p = state.positions, state.velocities
    dq = _differences(q, i, j)
    dp = _differences(p, i, j)
    if params.position_noise == 0.0 and params.velocity_noise == 0.0:
        return Observations(
            q, p, state.goals, i, j, dq, dp, mutual=True, accelerations=state.accelerations, ids=state.ids
        )
    if not isinstance(rng, np.random.Generator):
        raise InvalidTypeError(
            f"`rng` must be a numpy.random.Generator when sensors are noisy, but found {rng!r}."
        )
    i, j = np.concatenate([i, j]), np.concatenate([j, i])
    dq = np.concatenate([dq, -dq])
    dp = np.concatenate([dp, -dp])
    if params.position_noise:
        dq += rng.normal(0.0, params.position_noise, dq.shape)
    if params.velocity_noise:
        dp += rng.normal(0.0, params.velocity_noise, dp.shape)
    return Observations(
        q, p, state.goals, i, j, dq, dp, mutual=False, accelerations=state.accelerations, ids=state.ids
    )


def _differences(x: FloatArray, i: IntArray, j: IntArray) -> FloatArray:
    """``x[j] - x[i]`` as an (m, dim) array with contiguous columns: ``np.take`` per coordinate is much
    faster than fancy indexing of rows."""
    out = np.empty((x.shape[1], len(i)))
    for k in range(x.shape[1]):
        column = np.ascontiguousarray(x[:, k])
        np.subtract(np.take(column, j), np.take(column, i), out=out[k])
    return out.T


def autopilot(
    observations: Observations, params: Params, /, *, terms: tuple[ControlTerm, ...] = (), workers: int = 1
) -> FloatArray:
    """Stage 3, autopilot: the velocity command ``v_c = u dt + v(t - 1)`` (§3.1.3).

    ``u`` is :func:`~flocking.flocking_control` plus the sum of the extra `terms`.

    Parameters
    ----------
    observations : Observations
        Output of stage 2.
    params : Params
        Model parameters and ``dt``.
    terms : tuple of ControlTerm, keyword-only
        Extra accelerations to add to ``u``.
    workers : int, keyword-only
        Threads for the pair computations, 1 or 2.

    Returns
    -------
    (n, dim) ndarray
        Commanded velocities.

    Raises
    ------
    InvalidStateError
        If a term returns other than an (n, dim) array of finite reals within
        :data:`flocking.state.MAX_MAGNITUDE`.
    """
    o = observations
    u = flocking_control(
        o.positions,
        o.velocities,
        o.targets,
        o.i,
        o.j,
        o.dq,
        o.dp,
        params=params,
        mutual=o.mutual,
        workers=workers,
    )
    for term in terms:
        u += _term_output(term, term(o, params), u.shape)
    return o.velocities + params.dt * u


def _term_output(term: ControlTerm, extra: object, shape: tuple[int, ...]) -> FloatArray:
    """A control term's accelerations, checked: an (n, dim) array of finite reals within the bound of
    :data:`flocking.state.MAX_MAGNITUDE`."""
    try:
        array = np.asarray(extra, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidStateError(
            f"control term {term!r} must return an {shape} array of reals, but found {type(extra).__name__}."
        ) from err
    if array.shape != shape:
        raise InvalidStateError(
            f"control term {term!r} must return an {shape} array, but found {array.shape}."
        )
    if not _bounded(array):
        raise _too_large(f"the output of control term {term!r}", array)
    return array


def _clip_norm(vectors: FloatArray, bound: float) -> FloatArray:
    if not np.isfinite(bound) or len(vectors) == 0:
        return vectors
    norms = np.sqrt(np.einsum("ij,ij->i", vectors, vectors))
    scale = np.divide(bound, norms, out=np.ones_like(norms), where=norms > bound)
    return vectors * scale[:, None]


def actuate(commands: FloatArray, state: State, params: Params, /) -> FloatArray:
    """Stage 4, actuators: the accelerations that follow the velocity commands within the PAV's limits.

    The velocity follows the command through a first-order lag of time constant ``tau`` (solved exactly
    over a step: the velocity covers ``1 - exp(-dt / tau)`` of the gap; ``tau = 0`` reaches the command),
    the acceleration norm is clipped to ``max_accel``, then the new speed to ``max_speed``; with a finite
    ``max_jerk`` the acceleration then moves from the previous one (``state.accelerations``) towards that
    one by at most ``max_jerk * dt`` and is clipped to ``max_accel`` again (a projection onto a disk that
    holds the previous acceleration, so the jerk stays bounded). The jerk and acceleration bounds are
    hard; the speed bound is then the target that the ramp follows, and may be exceeded while it does.

    Parameters
    ----------
    commands : (n, dim) ndarray
        Commanded velocities from stage 3.
    state : State
        The agents (their current velocities).
    params : Params
        Supplies ``dt``, ``tau``, ``max_accel``, ``max_speed`` and ``max_jerk``.

    Returns
    -------
    (n, dim) ndarray
        Accelerations to apply during the step.
    """
    v = state.velocities
    gap = commands - v
    if params.tau > 0.0:
        gap = gap * -np.expm1(-params.dt / params.tau)
    accel = _clip_norm(gap / params.dt, params.max_accel)
    if np.isfinite(params.max_speed):
        accel = (_clip_norm(v + accel * params.dt, params.max_speed) - v) / params.dt
    if np.isfinite(params.max_jerk):
        previous = state.accelerations
        accel = previous + _clip_norm(accel - previous, params.max_jerk * params.dt)
        accel = _clip_norm(accel, params.max_accel)
    return accel


def integrate(state: State, accelerations: FloatArray, params: Params, /) -> State:
    """Stage 5, dynamics: ``p <- p + a dt``, then ``q <- q + p dt`` (semi-implicit Euler), ``t <- t + dt``.

    Parameters
    ----------
    state : State
        The agents.
    accelerations : (n, dim) ndarray
        From stage 4.
    params : Params
        Supplies ``dt``.

    Returns
    -------
    State
        The agents one step later.
    """
    velocities = state.velocities + params.dt * accelerations
    positions = state.positions + params.dt * velocities
    return State._trusted(
        positions, velocities, state.goals, state.ids, state.time + params.dt, accelerations
    )


def arrive(state: State, params: Params, /) -> State:
    """Remove the agents that came within ``arrival_radius`` of their goal during the last step.

    The test is swept: it uses the closest point to the goal of the straight segment flown in the step,
    from ``q - p dt`` to ``q`` (exact for :func:`integrate`), so a fast agent cannot jump over its goal.

    Parameters
    ----------
    state : State
        The agents after the dynamics stage.
    params : Params
        Supplies ``arrival_radius`` and ``dt``.

    Returns
    -------
    State
        The agents still flying (ids kept).
    """
    if state.n == 0:
        return state
    arrived = (
        swept_gap_sq(state.positions, state.velocities, params.dt, state.goals) <= params.arrival_radius**2
    )
    return state.take(~arrived) if arrived.any() else state


@dataclass(frozen=True, kw_only=True)
class Pipeline:
    """The stage functions of :func:`step`, any of which can be replaced, and extra control terms.

    Attributes
    ----------
    select, sense, autopilot, actuate, integrate, arrive : callables
        The stages; defaults :func:`select_stage`, :func:`sense`, :func:`autopilot`, :func:`actuate`,
        :func:`integrate` and :func:`arrive`.
    terms : tuple of ControlTerm
        Extra accelerations the autopilot adds to the flocking control, for example a no-fly-zone repulsion.
    workers : int
        Threads for neighbour selection and the autopilot's pair computations, 1 or 2.
    safety : SafetyFilter or None
        A safety filter applied in the autopilot stage: it changes the nominal accelerations (flocking
        control plus terms) as little as possible so that, within ``max_accel``, pairs keep the protected
        radius and agents the zones' margin (:class:`~flocking.SafetyFilter`); ``None`` (default) leaves
        the commands as they are.

    Raises
    ------
    InvalidParameterError
        If `workers` is not 1 or 2.
    InvalidTypeError
        If a stage or a term is not callable, `terms` is not iterable, or `safety` is not a filter.
    """

    select: SelectStage = select_stage
    sense: SenseStage = sense
    autopilot: AutopilotStage = autopilot
    actuate: ActuateStage = actuate
    integrate: IntegrateStage = integrate
    arrive: ArriveStage = arrive
    terms: tuple[ControlTerm, ...] = ()
    workers: int = 1
    safety: SafetyFilter | None = None

    def __post_init__(self) -> None:
        _checks.workers(self.workers)
        for name in ("select", "sense", "autopilot", "actuate", "integrate", "arrive"):
            if not callable(getattr(self, name)):
                raise InvalidTypeError(
                    f"`{name}` must be a callable stage, but found {getattr(self, name)!r}."
                )
        try:
            terms = tuple(self.terms)
        except TypeError as err:
            raise InvalidTypeError(
                f"`terms` must be a tuple of control terms, but found {self.terms!r}."
            ) from err
        for term in terms:
            if not callable(term):
                raise InvalidTypeError(f"`terms` must hold callable control terms, but found {term!r}.")
        if self.safety is not None and not callable(getattr(self.safety, "commands", None)):
            raise InvalidTypeError(
                f"`safety` must be a flocking.SafetyFilter or None, but found {type(self.safety).__name__}."
            )
        object.__setattr__(self, "terms", terms)


#: Below this many agents :func:`simulate` never reorders rows: everything fits in the cache anyway.
_RESORT_MIN = 5_000

#: The report's simulator: the six default stages, no extra terms, one thread.
DEFAULT_PIPELINE = Pipeline()


def _check_call(state: State, params: Params, pipeline: Pipeline) -> None:
    if not isinstance(state, State):
        raise InvalidTypeError(f"`state` must be a flocking.State, but found {type(state).__name__}.")
    if not isinstance(params, Params):
        raise InvalidTypeError(f"`params` must be a flocking.Params, but found {type(params).__name__}.")
    if not isinstance(pipeline, Pipeline):
        raise InvalidTypeError(
            f"`pipeline` must be a flocking.Pipeline, but found {type(pipeline).__name__}."
        )


def step(
    state: State,
    params: Params,
    /,
    *,
    rng: np.random.Generator | None = None,
    pipeline: Pipeline = DEFAULT_PIPELINE,
) -> State:
    """Advance every agent by one time step ``params.dt``: the five stages of §2, then departures.

    Pure: the input `state` is not modified.

    Parameters
    ----------
    state : State
        The agents.
    params : Params
        Model and simulator parameters.
    rng : numpy.random.Generator or None, keyword-only
        Randomness for noisy sensors (required only then).
    pipeline : Pipeline, keyword-only
        The stage functions and extra control terms.

    Returns
    -------
    State
        The agents one step later, without those that arrived.

    Raises
    ------
    InvalidStateError
        If the agents are too crowded (see ``Params.max_crowding``), a control term returns other than
        finite (n, dim) accelerations, or the step takes a position or velocity beyond
        :data:`flocking.state.MAX_MAGNITUDE` (a diverging simulation).
    InvalidTypeError
        If an argument is of the wrong type, or the sensors are noisy and `rng` is missing.

    Time complexity: O(n log n + m) for n agents and m neighbour pairs.

    Examples
    --------
    >>> s = State([[0.0, 0.0], [3.0, 0.0]], goals=[[0.0, 50.0], [3.0, 50.0]])
    >>> s1 = step(s, Params())
    >>> bool(s1.positions[1, 0] - s1.positions[0, 0] > 3.0), s1.time
    (True, 0.1)
    """
    _check_call(state, params, pipeline)
    pairs = pipeline.select(state, params, workers=pipeline.workers)
    observations = pipeline.sense(state, pairs, params, rng=rng)
    commands = pipeline.autopilot(observations, params, terms=pipeline.terms, workers=pipeline.workers)
    if pipeline.safety is not None:
        commands = pipeline.safety.commands(observations, commands, params)
    accelerations = pipeline.actuate(commands, state, params)
    return pipeline.arrive(pipeline.integrate(state, accelerations, params), params)


def simulate(
    state: State,
    params: Params,
    /,
    *,
    steps: int,
    rng: np.random.Generator | None = None,
    pipeline: Pipeline = DEFAULT_PIPELINE,
    save_every: int = 1,
    stop_when_arrived: bool = True,
    realtime: bool = False,
    callback: Callable[[State], None] | None = None,
    resort_every: int = 25,
) -> Trajectory:
    """Run up to `steps` steps, recording every `save_every`-th state, by default as fast as possible.

    Parameters
    ----------
    state : State
        Initial agents.
    params : Params
        Model and simulator parameters.
    steps : int, keyword-only
        Maximum number of steps, >= 0.
    rng : numpy.random.Generator or None, keyword-only
        Randomness for noisy sensors (required only then).
    pipeline : Pipeline, keyword-only
        Stage functions and extra control terms.
    save_every : int, keyword-only
        Record the state every this many steps (and always the last one), >= 1.
    stop_when_arrived : bool, keyword-only
        Stop as soon as no agent is left flying.
    realtime : bool, keyword-only
        Pace the loop so that simulated time does not run ahead of wall-clock time (for viewing);
        the default runs faster than real time.
    callback : callable or None, keyword-only
        Called with each new state, for example to draw it.
    resort_every : int, keyword-only
        Every this many steps the rows of the state are put in spatial order (by grid cell of side ``r``),
        which makes large simulations faster (it is skipped below 5,000 agents); 0 keeps the initial row
        order. Rows are matched to agents by ``ids``: the :class:`Trajectory` is indexed by the initial
        ids whatever the row order, but the rows of ``Trajectory.final`` may be permuted.

    Returns
    -------
    Trajectory
        Recorded frames, arrival times and the final state.

    Raises
    ------
    InvalidParameterError
        If `steps` is negative or `save_every` is not positive.
    InvalidStateError
        As :func:`step`.
    InvalidTypeError
        As :func:`step`, or if `stop_when_arrived` or `realtime` is not a bool or `callback` is not
        callable.

    Examples
    --------
    A lone agent starting at rest flies to its goal and leaves:

    >>> s = State([[0.0, 0.0]], goals=[[30.0, 40.0]])
    >>> traj = simulate(s, Params(), steps=1000)
    >>> traj.all_arrived, traj.final.n, float(traj.arrival_times[0]) < 100.0
    (True, 0, True)
    """
    _check_call(state, params, pipeline)
    count("steps", steps)
    count("save_every", save_every, low=1)
    count("resort_every", resort_every)
    flag("stop_when_arrived", stop_when_arrived)
    flag("realtime", realtime)
    if callback is not None and not callable(callback):
        raise InvalidTypeError(f"`callback` must be callable or None, but found {callback!r}.")
    ids = state.ids
    n0, dim = state.n, state.dim
    times: list[float] = []
    frames_q: list[FloatArray] = []
    frames_p: list[FloatArray] = []
    arrival = np.full(n0, np.nan)
    if n0 and 0 <= int(ids.min()) and int(ids.max()) < 4 * n0 + 64:  # small ids: a lookup table
        table = np.zeros(int(ids.max()) + 1, dtype=np.intp)
        table[ids] = np.arange(n0)

        def rows_of(current: State) -> NDArray[np.intp]:
            return np.take(table, current.ids)
    else:
        order = np.argsort(ids)

        def rows_of(current: State) -> NDArray[np.intp]:
            return order[np.searchsorted(ids[order], current.ids)]

    def record(current: State) -> None:
        q = np.full((n0, dim), np.nan)
        p = np.full((n0, dim), np.nan)
        rows = rows_of(current)
        q[rows] = current.positions
        p[rows] = current.velocities
        times.append(current.time)
        frames_q.append(q)
        frames_p.append(p)

    record(state)
    search = NeighbourSearch(params.selection_radius)
    start_wall, start_sim = _time.perf_counter(), state.time
    taken = 0
    while taken < steps and not (stop_when_arrived and state.n == 0):
        if resort_every and taken % resort_every == 0 and state.n > _RESORT_MIN:
            state = state.take(search.spatial_order(state.positions))
        new = step(state, params, rng=rng, pipeline=pipeline)
        taken += 1
        if new.n < state.n:
            left = rows_of(state)[~np.isin(state.ids, new.ids)]
            arrival[left] = new.time
        state = new
        if callback is not None:
            callback(state)
        if taken % save_every == 0:
            record(state)
        if realtime:
            ahead = (state.time - start_sim) - (_time.perf_counter() - start_wall)
            if ahead > 0.0:
                _time.sleep(ahead)
    if taken % save_every != 0:
        record(state)
    return Trajectory(
        times=np.array(times),
        ids=ids.copy(),
        positions=np.stack(frames_q),
        velocities=np.stack(frames_p),
        arrival_times=arrival,
        final=state,
        steps=taken,
    )
