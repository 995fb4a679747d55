"""A simulation running now: :class:`LiveRun` runs :func:`flocking.simulate` in a thread and does its
pacing, pausing and stepping in the ``callback`` hook: the callback blocks while paused, and sleeps so that
simulated time runs at `speed` times wall-clock time (``simulate(realtime=True)`` paces from the start of
the run, so after a pause it would race to catch up; the callback paces from the last play or change of
speed instead, and drops a lag of more than :data:`~flocking.viewer.source.MAX_LAG` rather than racing).
"""

from __future__ import annotations

import math
import threading
import time as _time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._checks import count
from ..errors import InvalidTypeError
from ..scenarios import Scenario
from ..sim import simulate
from ..state import State, Trajectory
from .frames import FLAG_FINISHED, FLAG_PAUSED, LiveMetrics, encode_frame, flock_labels
from .scene import Scene
from .source import MAX_LAG, MAX_PUBLISH_RATE, _Source, parse_speed

__all__ = ["LiveRun"]

FloatArray = NDArray[np.float64]


class _Stop(Exception):
    """Raised in the simulation's callback to end the run early."""


class LiveRun(_Source):
    """A scenario simulated now, in a thread, with pause, speed and single steps.

    Parameters
    ----------
    scenario : Scenario
    steps : int or None, keyword-only
        Steps to simulate at most (``None``: :meth:`Scenario.steps_for`).
    speed : float or "max", keyword-only
        Simulated seconds per wall-clock second (default 1, real time).
    paused : bool, keyword-only
        Start paused (showing the initial state).
    record_every : int or None, keyword-only
        Record every this many steps for :meth:`trajectory` (and so for saving); ``None`` records only
        the first and the last state reached.
    rng : numpy.random.Generator or None, keyword-only
        For noisy sensors.

    Attributes
    ----------
    scenario : Scenario
    scene : Scene
        What the page draws around the agents.
    metrics : LiveMetrics
        The live metrics, updated every step.
    error : Exception or None
        What stopped the simulation, if it failed (the server goes on and the page shows it).

    Raises
    ------
    InvalidTypeError
        If `scenario` is not a Scenario.
    InvalidParameterError
        If `steps` or `record_every` is out of range, or `speed` is not a positive number.

    Examples
    --------
    >>> from flocking import scenarios
    >>> run = LiveRun(scenarios.encounter(90.0), steps=5, speed="max").start()
    >>> run.join(30.0), run.trajectory().steps, run.snapshot().status["step"]
    (True, 5, 5)
    """

    kind = "live"

    def __init__(
        self,
        scenario: Scenario,
        /,
        *,
        steps: int | None = None,
        speed: float | str = 1.0,
        paused: bool = False,
        record_every: int | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        if not isinstance(scenario, Scenario):
            raise InvalidTypeError(
                f"`scenario` must be a flocking.scenarios.Scenario, but found {type(scenario).__name__}."
            )
        super().__init__(Scene.from_scenario(scenario), speed=parse_speed(speed), paused=paused)
        self.scenario = scenario
        self.steps = scenario.steps_for() if steps is None else count("steps", steps)
        self.record_every = None if record_every is None else count("record_every", record_every, low=1)
        self.rng = rng
        initial = scenario.start()
        self._initial = initial
        self.metrics = LiveMetrics(
            initial.n, protected_radius=scenario.protected_radius, search_radius=self.scene.flock_radius
        )
        self._state = initial
        self._step = 0
        self._step_budget = 0
        self._last_publish = -math.inf
        self._anchor_wall = _time.perf_counter()
        self._anchor_sim = initial.time
        self._rate_mark = (_time.perf_counter(), initial.time)
        self._realtime_factor = math.nan
        self._lock = threading.Lock()
        self._ids = initial.ids.copy()
        order = np.argsort(self._ids)
        self._order, self._sorted = order, self._ids[order]
        self._times: list[float] = []
        self._frames_q: list[FloatArray] = []
        self._frames_p: list[FloatArray] = []
        self._arrival = np.full(initial.n, np.nan)
        self._recorded_step = -1
        self.metrics.update(initial.positions, initial.ids)
        self._record(initial)
        self._publish(initial)

    # -- recording -------------------------------------------------------------------------------
    def _rows(self, state: State) -> NDArray[np.intp]:
        return self._order[np.searchsorted(self._sorted, state.ids)]

    def _record(self, state: State) -> None:
        with self._lock:
            q = np.full((len(self._ids), state.dim), np.nan)
            p = np.full_like(q, np.nan)
            rows = self._rows(state)
            q[rows], p[rows] = state.positions, state.velocities
            self._times.append(state.time)
            self._frames_q.append(q)
            self._frames_p.append(p)
            self._recorded_step = self._step

    def trajectory(self) -> Trajectory:
        """The recorded frames so far (initial state, every `record_every`-th step, and the last state
        reached), as a :class:`~flocking.Trajectory` indexed by the initial ids."""
        with self._lock:
            state, step = self._state, self._step
            times, fq, fp = list(self._times), list(self._frames_q), list(self._frames_p)
            if self._recorded_step != step:  # the last state reached, not yet recorded
                q = np.full_like(fq[0], np.nan)
                p = np.full_like(q, np.nan)
                rows = self._rows(state)
                q[rows], p[rows] = state.positions, state.velocities
                times.append(state.time)
                fq.append(q)
                fp.append(p)
            return Trajectory(
                times=np.array(times),
                ids=self._ids.copy(),
                positions=np.stack(fq),
                velocities=np.stack(fp),
                arrival_times=self._arrival.copy(),
                final=state,
                steps=step,
            )

    # -- publishing ------------------------------------------------------------------------------
    def _status(self) -> dict[str, Any]:
        m = self.metrics
        state = self._state
        return {
            "kind": self.kind,
            "name": self.scene.name,
            "time": state.time,
            "step": self._step,
            "steps": self.steps,
            "flying": state.n,
            "agents": m.n0,
            "arrived": m.arrived,
            "min_separation": m.min_separation,
            "losses_now": m.losses_now,
            "losses": m.losses,
            "flocks": getattr(self, "_flocks", 0),
            "isolated": getattr(self, "_isolated", state.n),
            "paused": self._paused,
            "speed": "max" if math.isinf(self._speed) else self._speed,
            "finished": self._finished,
            "realtime_factor": self._realtime_factor,
            "error": None if self.error is None else str(self.error),
        }

    def _publish(self, state: State) -> None:
        labels = flock_labels(
            state.positions, state.velocities, state.ids,
            radius=self.scene.flock_radius, heading_tolerance=self.scene.heading_tolerance,
            pairs=self.metrics.pairs,  # found by the metrics of this state
        )  # fmt: skip
        flocked = labels[labels >= 0]
        self._flocks = len(np.unique(flocked))
        self._isolated = int(state.n - len(flocked))
        flags = (FLAG_PAUSED if self._paused else 0) | (FLAG_FINISHED if self._finished else 0)
        frame = encode_frame(
            state.ids, state.positions, state.velocities, state.accelerations, labels,
            seq=self._seq + 1, step=self._step, time=state.time, flags=flags,
        )  # fmt: skip
        self._last_publish = _time.perf_counter()
        self._set(frame, self._status())

    def _restatus(self) -> None:
        self._set(None, self._status())

    # -- the simulation thread -------------------------------------------------------------------
    def _anchor(self, *, rate: bool = True) -> None:
        """Pace from now (and, with `rate`, measure the real-time factor from now)."""
        self._anchor_wall = _time.perf_counter()
        self._anchor_sim = self._state.time
        if rate:
            self._rate_mark = (self._anchor_wall, self._anchor_sim)

    def step_once(self) -> None:
        """While paused, simulate one step (and stay paused); while running, pause."""
        with self._cond:
            if self._paused:
                self._step_budget += 1
            self._paused = True
            self._cond.notify_all()
        self._restatus()

    def _after_step(self, state: State) -> None:
        """``simulate``'s callback: metrics, recording, publishing, then pausing and pacing."""
        with self._lock:
            if state.n < self._state.n:
                gone = self._rows(self._state)[~np.isin(self._state.ids, state.ids)]
                self._arrival[gone] = state.time
            self._state = state
            self._step += 1
        self.metrics.update(state.positions, state.ids)
        if self.record_every is not None and self._step % self.record_every == 0:
            self._record(state)
        now = _time.perf_counter()
        mark_wall, mark_sim = self._rate_mark
        if now - mark_wall >= 1.0:
            self._realtime_factor = (state.time - mark_sim) / (now - mark_wall)
            self._rate_mark = (now, state.time)
        stepped = False
        with self._cond:
            if self._step_budget > 0:
                self._step_budget -= 1
                stepped = True
        if stepped or self._paused or now - self._last_publish >= 1.0 / MAX_PUBLISH_RATE:
            self._publish(state)
        self._gate()

    def _gate(self) -> None:
        """Block while paused (until a step is asked for), then sleep until the step is due."""
        with self._cond:
            while True:
                if self._stopping:
                    raise _Stop
                if self._step_budget > 0:
                    return
                if self._paused:
                    self._cond.wait()
                    continue
                if math.isinf(self._speed):
                    return
                due = self._anchor_wall + (self._state.time - self._anchor_sim) / self._speed
                wait = due - _time.perf_counter()
                if wait < -MAX_LAG:  # fallen behind (a slow step): carry on from now, do not race
                    self._anchor(rate=False)
                    return
                if wait <= 0:
                    return
                self._cond.wait(wait)

    def _main(self) -> None:
        try:
            with self._cond:
                self._anchor()  # real time starts now, not when the run was made
            self._gate()
            simulate(
                self._initial,
                self.scenario.params,
                steps=self.steps,
                rng=self.rng,
                pipeline=self.scenario.pipeline,
                save_every=max(self.steps, 1),
                callback=self._after_step,
            )
        except _Stop:
            pass
        except Exception as err:  # shown on the page and kept for the caller; the server goes on
            self.error = err
        self._finished = True
        self._publish(self._state)
