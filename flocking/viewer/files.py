"""Saved runs: a :class:`~flocking.Trajectory` and the :class:`~flocking.viewer.Scene` it flew in, in one
``.npz`` file that :func:`load_run` reads back (for a replay with ``pavnav view --trajectory FILE``).

The file holds the trajectory's arrays, its final state, and the scene as JSON, with a format name and a
version number: a file of another format or a newer version is refused with :class:`RunFileError`.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from ..state import State, Trajectory
from .errors import RunFileError
from .scene import Scene

__all__ = [
    "FORMAT",
    "VERSION",
    "load_run",
    "save_run",
]

#: The ``format`` entry of a run file.
FORMAT = "pavnav-run"
#: The version this module writes and the newest it reads.
VERSION = 1

_ARRAYS = ("times", "ids", "positions", "velocities", "arrival_times")
_FINAL = ("positions", "velocities", "goals", "ids", "accelerations")


def save_run(path: str | os.PathLike[str], trajectory: Trajectory, /, scene: Scene | None = None) -> Path:
    """Write `trajectory` (and the `scene` to draw it in) to `path`, atomically (a temporary file renamed,
    so an interrupted save never leaves half a file under the name).

    Parameters
    ----------
    path : str or PathLike
        The file; ``.npz`` is appended if it has another suffix.
    trajectory : Trajectory
    scene : Scene or None
        ``None``: an empty scene.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    RunFileError
        If `trajectory` is not a Trajectory or the file cannot be written.
    """
    if not isinstance(trajectory, Trajectory):
        raise RunFileError(
            f"`trajectory` must be a flocking.Trajectory, but found {type(trajectory).__name__}."
        )
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    scene = Scene() if scene is None else scene
    data = {name: np.asarray(getattr(trajectory, name)) for name in _ARRAYS}
    final = trajectory.final
    data |= {f"final_{name}": np.asarray(getattr(final, name)) for name in _FINAL}
    meta = {"format": FORMAT, "version": VERSION, "steps": int(trajectory.steps), "final_time": final.time}
    data["meta"] = np.array(json.dumps(meta))
    data["scene"] = np.array(json.dumps(scene.to_json()))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, **data)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise RunFileError(f"`path` {str(path)!r} cannot be written: {err.strerror or err}.") from err
    return path


def _writable(path: str | os.PathLike[str]) -> Path:
    """The file :func:`save_run` would write for `path`, checked before a run starts: its folder exists
    and can be written, and it is not a folder itself.

    Raises
    ------
    RunFileError
        If the file could not be written.
    """
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    folder = path.parent
    if path.is_dir():
        raise RunFileError(f"`save` must be a file to write, but found {str(path)!r}, a folder.")
    if not folder.is_dir():
        raise RunFileError(
            f"`save` {str(path)!r} cannot be written: the folder {str(folder)!r} does not exist."
        )
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise RunFileError(f"`save` {str(path)!r} cannot be written: permission denied.")
    return path


def load_run(path: str | os.PathLike[str], /) -> tuple[Trajectory, Scene]:
    """Read a file written by :func:`save_run`.

    Returns
    -------
    (Trajectory, Scene)

    Raises
    ------
    RunFileError
        If the file is missing, not a run file, of a newer version, or its arrays are inconsistent.
    """
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"`path` must be a saved run file, but found {str(path)!r}, which does not exist.")
    if not zipfile.is_zipfile(path):  # else numpy takes it for a pickle and suggests loading it unsafely
        raise RunFileError(f"`path` {str(path)!r} is not a readable {FORMAT} file: not an .npz archive.")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != FORMAT:
                raise RunFileError(
                    f"`path` {str(path)!r} is not a {FORMAT} file (format {meta.get('format')!r})."
                )
            if not isinstance(meta.get("version"), int) or meta["version"] > VERSION:
                raise RunFileError(
                    f"`path` {str(path)!r} has version {meta.get('version')!r}; "
                    f"this pavnav reads up to {VERSION}."
                )
            arrays = {name: z[name] for name in _ARRAYS}
            final = {name: z[f"final_{name}"] for name in _FINAL}
            scene = Scene.from_json(json.loads(str(z["scene"])))
    except RunFileError:
        raise
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        reason = str(err).rstrip(".")
        raise RunFileError(f"`path` {str(path)!r} is not a readable {FORMAT} file: {reason}.") from err
    t, n = len(arrays["times"]), len(arrays["ids"])
    if arrays["positions"].shape[:2] != (t, n) or arrays["velocities"].shape != arrays["positions"].shape:
        raise RunFileError(
            f"`path` {str(path)!r} is inconsistent: {t} times and {n} ids but positions of shape "
            f"{arrays['positions'].shape}."
        )
    try:
        state = State(time=meta.get("final_time", 0.0), **final)
    except ValueError as err:
        raise RunFileError(f"`path` {str(path)!r} has an invalid final state: {err}") from err
    traj = Trajectory(final=state, steps=int(meta.get("steps", 0)), **arrays)
    return traj, scene
