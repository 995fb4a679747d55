"""A saved run played back: :class:`Replay` shows the frames of a :class:`~flocking.Trajectory` at a
speed, one at a time, or any one of them (the page's time slider), with the metrics of each frame
(:mod:`flocking.metrics` on the whole trajectory, computed once).
"""

from __future__ import annotations

import math
import time as _time
from typing import Any

import numpy as np

from .. import metrics
from ..errors import InvalidParameterError, InvalidTypeError
from ..state import Trajectory
from .frames import FLAG_FINISHED, FLAG_PAUSED, FLAG_REPLAY, encode_frame
from .scene import Scene
from .source import MAX_PUBLISH_RATE, _Source, parse_speed

__all__ = ["Replay"]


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
