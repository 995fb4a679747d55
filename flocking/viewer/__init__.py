"""The live simulator viewer in the browser (report D5.5 §2, Fig. 1: the simulator's GUI).

:func:`serve` starts a local web server on 127.0.0.1 and streams a simulation *while it runs* (a
:class:`LiveRun` of a :class:`~flocking.scenarios.Scenario`) or a saved run (a :class:`Replay` of a
:class:`~flocking.Trajectory` file) to a page drawn with a canvas: zones with their margins, planned
routes, PAVs coloured by flock with their heading and trails, the time and live metrics (arrivals,
minimum separation, losses of separation, flocks). The page has play/pause, speed x1/x10/max, one step
while paused, click a PAV to follow it (its route, speed, acceleration and neighbours), pan, zoom, reset,
and a time slider in replays. ``pavnav view`` is the command line (:mod:`flocking.viewer.cli`).

The server needs the optional ``viewer`` extra (Starlette, uvicorn, websockets); the rest of this
package (sources, frames, run files) does not.
"""

from __future__ import annotations

import os
import threading
import time as _time
from collections.abc import Callable

from ..errors import InvalidTypeError
from ..scenarios import Scenario
from ..state import Trajectory
from .errors import MissingExtraError, PortError, RunFileError, ViewerError
from .files import _writable, load_run, save_run
from .frames import LiveMetrics, decode_frame, encode_frame, flock_labels
from .live import LiveRun
from .replay import Replay
from .scene import Scene
from .server import Viewer, bind
from .source import SPEEDS, Snapshot, _Source, parse_speed

__all__ = [
    "SPEEDS",
    "LiveMetrics",
    "LiveRun",
    "MissingExtraError",
    "PortError",
    "Replay",
    "RunFileError",
    "Scene",
    "Snapshot",
    "Viewer",
    "ViewerError",
    "bind",
    "decode_frame",
    "encode_frame",
    "flock_labels",
    "load_run",
    "parse_speed",
    "save_run",
    "serve",
]


def _source(
    what: object, *, speed: float | str, paused: bool, steps: int | None, record_every: int | None
) -> _Source:
    if isinstance(what, _Source):
        return what
    if isinstance(what, Scenario):
        return LiveRun(what, steps=steps, speed=speed, paused=paused, record_every=record_every)
    if isinstance(what, Trajectory):
        return Replay(what, speed=speed, paused=paused)
    if isinstance(what, str | os.PathLike):
        traj, scene = load_run(what)
        return Replay(traj, scene=scene, speed=speed, paused=paused)
    raise InvalidTypeError(
        "`what` must be a Scenario, a Trajectory, a saved run file, a LiveRun or a Replay, "
        f"but found {type(what).__name__}."
    )


def serve(
    what: Scenario | Trajectory | str | os.PathLike[str] | LiveRun | Replay,
    /,
    *,
    port: int = 0,
    host: str = "127.0.0.1",
    speed: float | str = 1.0,
    paused: bool = False,
    steps: int | None = None,
    save: str | os.PathLike[str] | None = None,
    record_every: int = 1,
    open_browser: bool = False,
    announce: Callable[[str], None] = print,
    until: threading.Event | None = None,
) -> Trajectory | None:
    """Serve `what` to a browser page until Ctrl-C (or `until` is set); returns the live run's trajectory.

    Parameters
    ----------
    what : Scenario, Trajectory, path of a saved run, LiveRun or Replay
        A scenario is simulated now; a trajectory or a file is replayed.
    port : int, keyword-only
        0 (default): a free port; a port in use falls back to a free one, and the message says so.
    host : str, keyword-only
        Default 127.0.0.1, this machine only.
    speed : float or "max", keyword-only
        Initial speed factor.
    paused : bool, keyword-only
        Start paused.
    steps : int or None, keyword-only
        Steps of a live run (default: :meth:`Scenario.steps_for`).
    save : path or None, keyword-only
        Save the live run here (:func:`save_run`) when it ends and when the server stops, so stopping
        with Ctrl-C keeps what was flown.
    record_every : int, keyword-only
        With `save`, record every this many steps.
    open_browser : bool, keyword-only
        Open the page in the default browser.
    announce : callable, keyword-only
        Told the URL and what happens (default :func:`print`).
    until : threading.Event or None, keyword-only
        Return when it is set (for tests and embedding).

    Returns
    -------
    Trajectory or None
        What a live run recorded (``None`` for a replay).

    Raises
    ------
    MissingExtraError
        If the ``viewer`` extra is not installed.
    ViewerError, RunFileError, InvalidTypeError, InvalidParameterError
        For a port that cannot be bound, an unreadable run file or bad arguments.
    """
    if save is not None:
        _writable(save)  # before the run: a run flown for an hour is not lost to a typo in the folder
    source = _source(
        what, speed=speed, paused=paused, steps=steps, record_every=record_every if save else None
    )
    viewer = Viewer(source, host=host, port=port)
    if viewer.note:
        announce(f"pavnav view: {viewer.note}")
    viewer.start()
    announce(f"pavnav view: {source.scene.name or source.kind} at {viewer.url} (Ctrl-C stops)")
    if open_browser:
        import webbrowser

        webbrowser.open(viewer.url)
    saved = False

    def keep() -> None:
        if save is not None and isinstance(source, LiveRun):
            path = save_run(save, source.trajectory(), source.scene)
            announce(f"pavnav view: saved {source.trajectory().steps} steps to {path}")

    try:
        while until is None or not until.is_set():
            if not saved and source.finished:
                keep()
                saved = True
            _time.sleep(0.1)
    except KeyboardInterrupt:
        announce("pavnav view: stopping")
    finally:
        viewer.stop()
        if not saved:
            keep()
    if isinstance(source, LiveRun):
        if source.error is not None:
            announce(f"pavnav view: the simulation stopped with an error: {source.error}")
        return source.trajectory()
    return None
