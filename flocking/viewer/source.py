"""What the viewer shows is a *source*: :class:`~flocking.viewer.LiveRun` (a simulation running now) or
:class:`~flocking.viewer.Replay` (a saved run). A source publishes the latest frame as a
:class:`Snapshot`, takes commands (play, pause, speed, step, seek) and tells listeners when something
changed, so the server never waits on it and it never waits on the server (a slow or closed browser tab
cannot block the simulation). This module holds what both share.
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import InvalidParameterError, InvalidTypeError
from .scene import Scene

__all__ = [
    "MAX_LAG",
    "MAX_PUBLISH_RATE",
    "SPEEDS",
    "Snapshot",
    "parse_speed",
]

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
