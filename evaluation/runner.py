"""Run independent, seeded evaluation tasks on a process pool or a Dask cluster, keeping every result.

A :class:`Task` names a function by its import path (``"evaluation.experiments.planners:run_scene"``) and
the keyword arguments it is called with; the function returns a list of result rows (dicts of plain
values).  :func:`run_tasks` runs a list of tasks and writes each task's rows to its own JSON file the
moment it finishes, so a run that is interrupted, or has a task that fails, loses nothing it finished:

``<out>/<experiment>/done/<key>.json``
    the rows of a finished task (written atomically: a temporary file, then a rename);
``<out>/<experiment>/failed/<key>.json``
    the traceback of a failed task (removed when a later run finishes it).

With ``resume=True`` the tasks that already have a ``done`` file are skipped.  Tasks marked ``serial``
(timing benchmarks, which must not share the cores with other work) run one at a time after the others.

Executors: ``"process"`` (a local :class:`concurrent.futures.ProcessPoolExecutor`, the default),
``"dask"`` with a scheduler address (``tcp://host:8786``) or ``"dask-local"`` (a
:class:`distributed.LocalCluster` started for the run), and ``"inline"`` (this process, for debugging).
Workers import the task functions by name, so the modules must be importable there: on a cluster of
your own, install pavnav on every worker (``pip install -e .`` installs ``evaluation`` too).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import importlib
import json
import math
import multiprocessing
import os
import re
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "EXECUTORS",
    "EvaluationError",
    "RunSummary",
    "Task",
    "execute",
    "load_failures",
    "load_rows",
    "run_tasks",
]

#: The executors :func:`run_tasks` accepts.
EXECUTORS = ("dask", "dask-local", "inline", "process")

_KEY = re.compile(r"^[A-Za-z0-9_.=+-]+$")


class EvaluationError(ValueError):
    """A bad argument to the evaluation suite (an unknown option, a malformed task)."""


@dataclass(frozen=True)
class Task:
    """One independent, seeded unit of work.

    Attributes
    ----------
    experiment : str
        The experiment it belongs to; its results go to ``<out>/<experiment>/``.
    key : str
        Unique within the experiment, made of letters, digits and ``_.=+-`` (it names the result file).
    function : str
        ``"module:function"``; the function is called as ``function(**kwargs)`` and returns a list of dicts.
    kwargs : dict
        JSON-serialisable keyword arguments (they are recorded with the results).
    serial : bool
        Run alone, after the parallel tasks (for timing measurements).
    """

    experiment: str
    key: str
    function: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    serial: bool = False

    def __post_init__(self) -> None:
        for name in ("experiment", "key"):
            value = getattr(self, name)
            if not isinstance(value, str) or not _KEY.match(value):
                raise EvaluationError(
                    f"Task `{name}` must be letters, digits and _.=+-, but found {value!r}."
                )
        if not isinstance(self.function, str) or self.function.count(":") != 1:
            raise EvaluationError(f"Task `function` must be 'module:function', but found {self.function!r}.")


@dataclass(frozen=True)
class RunSummary:
    """What a :func:`run_tasks` call did: keys of the tasks finished, skipped (resumed) and failed."""

    finished: tuple[str, ...]
    skipped: tuple[str, ...]
    failed: tuple[str, ...]
    seconds: float

    @property
    def ok(self) -> bool:
        """True when no task failed."""
        return not self.failed


def _resolve(function: str) -> Callable[..., list[dict[str, Any]]]:
    module, name = function.split(":")
    return getattr(importlib.import_module(module), name)


def execute(task: Task) -> tuple[str, Any, float]:
    """Run one task in the current process: ``("ok", rows, seconds)`` or ``("error", traceback, seconds)``.

    Never raises for a failure inside the task, so a failing task cannot take a worker down with it.
    """
    t0 = time.perf_counter()
    try:
        rows = _resolve(task.function)(**task.kwargs)
        rows = [dict(r) for r in rows]
        json.dumps(rows, default=_json_default)  # fail here, in the task, if a row cannot be stored
        return "ok", rows, time.perf_counter() - t0
    except Exception:  # recorded with its traceback; the run goes on
        return "error", traceback.format_exc(), time.perf_counter() - t0


def _json_default(value: object) -> object:
    """numpy scalars and arrays as plain JSON values."""
    if hasattr(value, "tolist"):
        return value.tolist()  # type: ignore[attr-defined]
    raise TypeError(f"cannot store {type(value).__name__} in a result row")


def _write_json(path: Path, payload: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(payload, f, default=_json_default, allow_nan=True)
    os.replace(tmp, path)


def _done_path(out: Path, task: Task) -> Path:
    return out / task.experiment / "done" / f"{task.key}.json"


def _failed_path(out: Path, task: Task) -> Path:
    return out / task.experiment / "failed" / f"{task.key}.json"


def _record(out: Path, task: Task, status: str, payload: Any, seconds: float) -> None:
    meta = {"key": task.key, "function": task.function, "kwargs": task.kwargs, "seconds": seconds}
    if status == "ok":
        _write_json(_done_path(out, task), {**meta, "rows": payload})
        _failed_path(out, task).unlink(missing_ok=True)
    else:
        _write_json(_failed_path(out, task), {**meta, "traceback": payload})


def load_rows(out: str | os.PathLike[str], experiment: str) -> list[dict[str, Any]]:
    """All result rows of an experiment's finished tasks, in key order, each with its ``task`` key."""
    rows: list[dict[str, Any]] = []
    for path in sorted((Path(out) / experiment / "done").glob("*.json")):
        record = json.loads(path.read_text())
        rows.extend({"task": record["key"], **r} for r in record["rows"])
    return rows


def load_failures(out: str | os.PathLike[str], experiment: str) -> dict[str, str]:
    """Key -> traceback of an experiment's failed tasks."""
    failed = {}
    for path in sorted((Path(out) / experiment / "failed").glob("*.json")):
        record = json.loads(path.read_text())
        failed[record["key"]] = record["traceback"]
    return failed


class _Inline(cf.Executor):
    """An executor that runs each task when it is submitted, in this process."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        future.set_result(fn(*args, **kwargs))
        return future


@contextlib.contextmanager
def _executor(kind: str, workers: int, scheduler: str | None) -> Iterator[tuple[Any, Callable]]:
    """(submit(fn, arg) -> future, as_completed(futures)) for the chosen executor."""
    if kind == "inline":
        yield _Inline().submit, cf.as_completed
    elif kind == "process":
        # spawn, not fork: OMPL, BLAS and threads do not survive a fork reliably
        with cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            yield pool.submit, cf.as_completed
    else:
        try:
            import distributed
        except ImportError as err:  # pragma: no cover - dask is in the dev and evaluation extras
            raise ImportError(
                "the Dask executors need dask.distributed: pip install 'pavnav[evaluation]'"
            ) from err
        cluster = None
        if kind == "dask-local":
            cluster = distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            address: Any = cluster
        else:
            address = scheduler
        try:
            # the workers import the tasks' modules as installed packages (``pip install -e .`` puts
            # ``evaluation`` beside ``nfz`` and ``flocking``); a LocalCluster's spawned workers also
            # start with this process's import path
            with distributed.Client(address) as client:

                def submit(fn: Callable[..., Any], arg: Any) -> Any:
                    return client.submit(fn, arg, pure=False)

                yield submit, distributed.as_completed
        finally:
            if cluster is not None:
                cluster.close()


def run_tasks(
    tasks: Sequence[Task],
    out: str | os.PathLike[str],
    /,
    *,
    executor: str = "process",
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool | None = None,
) -> RunSummary:
    """Run ``tasks``, writing each one's rows (or its traceback) under ``out`` as soon as it ends.

    Parameters
    ----------
    tasks : sequence of Task
        Keys must be unique within each experiment.
    out : path
        The results folder (created).
    executor : {"process", "dask", "dask-local", "inline"}
        Where the tasks run; ``"dask"`` needs ``scheduler``.
    workers : int, optional
        Processes of the local pool or the LocalCluster (default: the CPU count).
    scheduler : str, optional
        A Dask scheduler address such as ``"tcp://10.0.0.5:8786"``.
    resume : bool
        Skip tasks that already have results in ``out``.
    progress : bool, optional
        Show a progress bar; by default only when standard error is a terminal.

    Returns
    -------
    RunSummary

    Raises
    ------
    EvaluationError
        For an unknown executor, a missing scheduler, a bad worker count or duplicate task keys.
    """
    if executor not in EXECUTORS:
        raise EvaluationError(f"`executor` must be one of {', '.join(EXECUTORS)}, but found {executor!r}.")
    if executor == "dask" and not scheduler:
        raise EvaluationError("`scheduler` must be given with executor='dask' (e.g. 'tcp://host:8786').")
    if workers is None:
        workers = os.cpu_count() or 1
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise EvaluationError(f"`workers` must be a positive integer, but found {workers!r}.")
    seen: set[tuple[str, str]] = set()
    for t in tasks:
        if (t.experiment, t.key) in seen:
            raise EvaluationError(f"duplicate task key {t.key!r} in experiment {t.experiment!r}")
        seen.add((t.experiment, t.key))
    out = Path(out)
    t0 = time.perf_counter()
    skipped = [t for t in tasks if resume and _done_path(out, t).exists()]
    todo = [t for t in tasks if not (resume and _done_path(out, t).exists())]
    finished: list[str] = []
    failed: list[str] = []
    bar = _progress(len(todo), progress)
    try:
        with _executor(executor, workers, scheduler) as (submit, as_completed):
            batches = [[t for t in todo if not t.serial]] + [[t] for t in todo if t.serial]
            for batch in batches:
                futures = {submit(execute, t): t for t in batch}
                pending = set(futures)
                for future in _interruptible(as_completed(futures), pending):
                    pending.discard(future)
                    task = futures[future]
                    try:
                        status, payload, seconds = future.result()
                    except Exception:  # a worker died (a crash, not a Python error)
                        status, payload, seconds = "error", traceback.format_exc(), math.nan
                    _record(out, task, status, payload, seconds)
                    (finished if status == "ok" else failed).append(f"{task.experiment}/{task.key}")
                    bar.set_postfix_str(f"{len(failed)} failed" if failed else "", refresh=False)
                    bar.update()
    finally:
        bar.close()
    return RunSummary(
        tuple(finished),
        tuple(f"{t.experiment}/{t.key}" for t in skipped),
        tuple(failed),
        time.perf_counter() - t0,
    )


def _interruptible(completed: Iterator[Any], pending: set[Any]) -> Iterator[Any]:
    """``completed``, cancelling the ``pending`` futures when the run is interrupted (Ctrl-C), so the
    pool's shutdown does not run them; what finished is already on disk."""
    try:
        yield from completed
    except BaseException:
        for future in pending:
            future.cancel()
        raise


def _progress(total: int, enabled: bool | None) -> Any:
    """A tqdm bar (quiet when not on a terminal, unless asked for), or a no-op stand-in without tqdm."""
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover
        enabled = False
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return _NoBar()
    return tqdm(total=total, unit="task", dynamic_ncols=True, file=sys.stderr)


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        pass
