"""The two things the viewer shows: a simulation running now (:class:`LiveRun`) and a saved run played
back (:class:`Replay`). Both are *sources*: they publish the latest frame, take commands (play, pause,
speed, step, seek) and tell listeners when something changed, so the server never waits on them and they
never wait on the server (a slow or closed browser tab cannot block the simulation).

:class:`LiveRun` runs :func:`flocking.simulate` in a thread and does its pacing, pausing and stepping in
the ``callback`` hook: the callback blocks while paused, and sleeps so that simulated time runs at
`speed` times wall-clock time (``simulate(realtime=True)`` paces from the start of the run, so after a
pause it would race to catch up; the callback paces from the last play or change of speed instead).
"""

from __future__ import annotations

import json
import math
import threading
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import metrics
from .._checks import count
from ..errors import InvalidParameterError, InvalidTypeError
from ..scenarios import Scenario
from ..sim import simulate
from ..state import State, Trajectory
from .frames import FLAG_FINISHED, FLAG_PAUSED, FLAG_REPLAY, LiveMetrics, encode_frame, flock_labels
from .scene import Scene

__all__ = [
    "SPEEDS",
    "LiveRun",
    "Replay",
    "Snapshot",
    "parse_speed",
]

FloatArray = NDArray[np.float64]

#: The page's speed buttons: real time, ten times real time, as fast as possible.
SPEEDS = (1.0, 10.0, math.inf)

#: A live run that falls more than this many seconds of wall-clock time behind its speed carries on from
#: where it is instead of racing to catch up.
MAX_LAG = 0.5

#: A live run publishes at most this many frames per second of wall-clock time (every step is still
#: simulated and counted in the metrics; the page draws the latest frame).
MAX_PUBLISH_RATE = 60.0


def parse_speed(value: object) -> float:
    """A speed factor: a positive number, ``inf`` or the string ``"max"``.

    Raises
    ------
    InvalidParameterError
        Otherwise.

    Examples
    --------
    >>> parse_speed("max"), parse_speed(10)
    (inf, 10.0)
    """
    if value == "max":
        return math.inf
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise InvalidParameterError(f"`speed` must be a positive number or 'max', but found {value!r}.")
    try:
        speed = float(value)
    except ValueError:
        raise InvalidParameterError(
            f"`speed` must be a positive number or 'max', but found {value!r}."
        ) from None
    if not speed > 0:  # also NaN
        raise InvalidParameterError(f"`speed` must be a positive number or 'max', but found {value!r}.")
    return speed


@dataclass(frozen=True)
class Snapshot:
    """What a source shows now: `version` grows with every change; `frame` is the latest binary frame
    (its sequence number is `seq`), `status` the page's panel (time, metrics, controls) as a dict."""

    version: int
    seq: int
    frame: bytes
    status: dict[str, Any]

    def status_json(self) -> str:
        """`status` as JSON text (NaN written as null)."""
        clean = {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in self.status.items()
        }
        return json.dumps({"type": "status", **clean})


class _Source:
    """What :class:`LiveRun` and :class:`Replay` share: the snapshot, the listeners, speed and pause."""

    kind = "source"

    def __init__(self, scene: Scene, *, speed: float, paused: bool) -> None:
        if not isinstance(scene, Scene):
            raise InvalidTypeError(
                f"`scene` must be a flocking.viewer.Scene, but found {type(scene).__name__}."
            )
        self.scene = scene
        self._cond = threading.Condition()
        self._listeners: list[Callable[[], None]] = []
        self._speed = parse_speed(speed)
        self._paused = bool(paused)
        self._stopping = False
        self._finished = False
        self._version = 0
        self._seq = 0
        self._snapshot = Snapshot(0, 0, b"", {})
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    # -- listeners -------------------------------------------------------------------------------
    def subscribe(self, listener: Callable[[], None], /) -> None:
        """Call `listener()` (from the source's thread; it must not block) after every change."""
        with self._cond:
            self._listeners.append(listener)

    def unsubscribe(self, listener: Callable[[], None], /) -> None:
        """Stop calling `listener` (no error if it was not subscribed)."""
        with self._cond:
            if listener in self._listeners:
                self._listeners.remove(listener)

    def _notify(self) -> None:
        for listener in list(self._listeners):
            try:
                listener()
            except Exception:  # a listener whose loop has closed: forget it, keep running
                self.unsubscribe(listener)

    def snapshot(self) -> Snapshot:
        """The latest frame and status."""
        return self._snapshot

    def _set(self, frame: bytes | None, status: dict[str, Any]) -> None:
        with self._cond:
            self._version += 1
            if frame is not None:
                self._seq += 1
            else:
                frame = self._snapshot.frame
            self._snapshot = Snapshot(self._version, self._seq, frame, status)
        self._notify()

    # -- controls --------------------------------------------------------------------------------
    @property
    def paused(self) -> bool:
        """Whether the source is paused."""
        return self._paused

    @property
    def speed(self) -> float:
        """The speed factor (``inf``: as fast as possible)."""
        return self._speed

    @property
    def finished(self) -> bool:
        """Whether a live run has ended (all arrived, out of steps, stopped or failed)."""
        return self._finished

    def pause(self) -> None:
        """Pause (the frame shown stays)."""
        with self._cond:
            self._paused = True
            self._cond.notify_all()
        self._restatus()

    def play(self) -> None:
        """Resume at the current speed."""
        with self._cond:
            self._paused = False
            self._anchor()
            self._cond.notify_all()
        self._restatus()

    def set_speed(self, speed: object) -> None:
        """Run at `speed` times real time (see :func:`parse_speed`)."""
        value = parse_speed(speed)
        with self._cond:
            self._speed = value
            self._anchor()
            self._cond.notify_all()
        self._restatus()

    def command(self, message: dict[str, Any], /) -> None:
        """Apply a command from the page: ``{"cmd": "play" | "pause" | "toggle" | "step" | "speed" |
        "seek", "value": ...}``.

        Raises
        ------
        InvalidParameterError
            If the command or its value is not one of these.
        """
        if not isinstance(message, dict):
            raise InvalidParameterError(f"`message` must be a JSON object, but found {message!r}.")
        cmd = message.get("cmd")
        if cmd == "play":
            self.play()
        elif cmd == "pause":
            self.pause()
        elif cmd == "toggle":
            self.play() if self._paused else self.pause()
        elif cmd == "step":
            self.step_once()
        elif cmd == "speed":
            self.set_speed(message.get("value"))
        elif cmd == "seek":
            self.seek(message.get("value"))
        else:
            raise InvalidParameterError(
                f"`cmd` must be one of 'play', 'pause', 'toggle', 'step', 'speed', 'seek', but found {cmd!r}."
            )

    def step_once(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def seek(self, frame: object) -> None:
        """Show saved frame `frame` (replays only)."""
        raise InvalidParameterError("`seek` needs a replay of a saved run; a live run cannot go back.")

    def _anchor(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _restatus(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    # -- thread ----------------------------------------------------------------------------------
    def start(self) -> _Source:
        """Start the source's thread (once); returns the source."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._main, name=f"pavnav-{self.kind}", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float | None = 10.0) -> None:
        """Stop the thread and wait up to `timeout` s for it."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the thread to end by itself; returns whether it has."""
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def _main(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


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
        self.metrics = LiveMetrics(initial.n, protected_radius=scenario.protected_radius)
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


class Replay(_Source):
    """A saved trajectory played back, with pause, speed, single frames and seeking.

    Parameters
    ----------
    trajectory : Trajectory
        At least one frame.
    scene : Scene or None, keyword-only
        What to draw around the agents (``None``: nothing).
    speed : float or "max", keyword-only
    paused : bool, keyword-only
        Start paused on frame 0.

    Raises
    ------
    InvalidTypeError
        If `trajectory` is not a Trajectory.
    InvalidParameterError
        If it has no frame, or `speed` is out of range.
    """

    kind = "replay"

    def __init__(
        self,
        trajectory: Trajectory,
        /,
        *,
        scene: Scene | None = None,
        speed: float | str = 1.0,
        paused: bool = False,
    ) -> None:
        if not isinstance(trajectory, Trajectory):
            raise InvalidTypeError(
                f"`trajectory` must be a flocking.Trajectory, but found {type(trajectory).__name__}."
            )
        if not len(trajectory.times):
            raise InvalidParameterError("`trajectory` must have at least one frame, but found none.")
        super().__init__(Scene() if scene is None else scene, speed=parse_speed(speed), paused=paused)
        self.trajectory = trajectory
        sc = self.scene
        self._min_sep = metrics.min_separation(trajectory)
        self._loss_starts = np.sort(
            metrics.losses_of_separation(trajectory, radius=sc.protected_radius).start
        )
        fl = metrics.flocks(trajectory, radius=sc.flock_radius, heading_tolerance=sc.heading_tolerance)
        self._labels = np.where(fl.labels >= 0, trajectory.ids[np.maximum(fl.labels, 0)], -1)
        self._flocks, self._isolated = fl.count, fl.isolated
        v = trajectory.velocities
        gaps = np.diff(trajectory.times)
        acc = np.zeros_like(v)
        if len(gaps):
            acc[1:] = np.diff(v, axis=0) / np.where(gaps > 0, gaps, np.inf)[:, None, None]
        self._acc = np.nan_to_num(acc)
        self._frame = 0
        self._anchor_wall = _time.perf_counter()
        self._anchor_sim = float(trajectory.times[0])
        self._show(0)

    @property
    def frame(self) -> int:
        """The index of the frame shown."""
        return self._frame

    def _status(self) -> dict[str, Any]:
        traj, f = self.trajectory, self._frame
        alive = ~np.isnan(traj.positions[f, :, 0])
        t = float(traj.times[f])
        arrived = int(np.sum(traj.arrival_times <= t + 1e-9))
        return {
            "kind": self.kind,
            "name": self.scene.name,
            "time": t,
            "step": f,
            "frame": f,
            "frames": len(traj.times),
            "flying": int(alive.sum()),
            "agents": len(traj.ids),
            "arrived": arrived,
            "min_separation": float(self._min_sep[f]),
            "losses_now": None,
            "losses": int(np.searchsorted(self._loss_starts, t, side="right")),
            "flocks": int(self._flocks[f]),
            "isolated": int(self._isolated[f]),
            "paused": self._paused,
            "speed": "max" if math.isinf(self._speed) else self._speed,
            "finished": f == len(traj.times) - 1,
            "realtime_factor": None,
            "error": None,
        }

    def _show(self, f: int) -> None:
        traj = self.trajectory
        self._frame = f
        alive = ~np.isnan(traj.positions[f, :, 0])
        flags = FLAG_REPLAY | (FLAG_PAUSED if self._paused else 0)
        flags |= FLAG_FINISHED if f == len(traj.times) - 1 else 0
        frame = encode_frame(
            traj.ids[alive], traj.positions[f, alive], traj.velocities[f, alive], self._acc[f, alive],
            self._labels[f, alive], seq=self._seq + 1, step=f, time=float(traj.times[f]), flags=flags,
        )  # fmt: skip
        self._set(frame, self._status())

    def _restatus(self) -> None:
        self._set(None, self._status())

    def _anchor(self) -> None:
        self._anchor_wall = _time.perf_counter()
        self._anchor_sim = float(self.trajectory.times[self._frame])

    def seek(self, frame: object) -> None:
        """Show frame `frame` (0 to the last), keeping play or pause.

        Raises
        ------
        InvalidParameterError
            If `frame` is not an index of the trajectory's frames.
        """
        last = len(self.trajectory.times) - 1
        if isinstance(frame, bool) or not isinstance(frame, int | np.integer) or not 0 <= frame <= last:
            raise InvalidParameterError(f"`frame` must be an integer in [0, {last}], but found {frame!r}.")
        with self._cond:
            self._show(int(frame))
            self._anchor()
            self._cond.notify_all()

    def step_once(self) -> None:
        """Pause and show the next frame (the last one stays)."""
        with self._cond:
            self._paused = True
            self._show(min(self._frame + 1, len(self.trajectory.times) - 1))
            self._cond.notify_all()

    def _main(self) -> None:
        times = self.trajectory.times
        with self._cond:
            while not self._stopping:
                if self._paused or self._frame >= len(times) - 1:
                    self._cond.wait(0.5)
                    continue
                if math.isinf(self._speed):
                    target = self._frame + 1
                else:
                    sim = self._anchor_sim + (_time.perf_counter() - self._anchor_wall) * self._speed
                    target = int(np.searchsorted(times, sim, side="right")) - 1
                if target > self._frame:
                    self._show(min(target, len(times) - 1))
                    if math.isinf(self._speed):
                        self._cond.wait(1.0 / MAX_PUBLISH_RATE)
                    continue
                wait = (times[self._frame + 1] - self._anchor_sim) / self._speed - (
                    _time.perf_counter() - self._anchor_wall
                )
                self._cond.wait(max(wait, 0.001))
