"""The experiments of the evaluation suite and the tasks each runs at each size.

An :class:`Experiment` turns a size (``"tiny"`` for the tests, ``"quick"`` for the default run,
``"full"`` for RESULTS.md) into a list of :class:`evaluation.runner.Task`; its ``tables`` and ``plots``
read the rows back from the results folder.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..runner import Task
from ..scenes import FAMILIES

__all__ = ["EXPERIMENTS", "SIZES", "Experiment", "tasks_for"]

SIZES = ("tiny", "quick", "full")


@dataclass(frozen=True)
class Experiment:
    """One experiment: its name, a description and ``tasks(size, options) -> list[Task]``."""

    name: str
    description: str
    tasks: Callable[[str, dict[str, Any]], list[Task]]


def _planner_tasks(size: str, options: dict[str, Any]) -> list[Task]:
    from . import planners

    cfg = {
        "tiny": {"seeds": 1, "real_seeds": 1, "k": 4, "pairs": 2, "ompl_pairs": 1, "ompl_time": 0.05},
        "quick": {"seeds": 3, "real_seeds": 2, "k": 12, "pairs": 8, "ompl_pairs": 2, "ompl_time": 0.2},
        "full": {"seeds": 8, "real_seeds": 3, "k": 20, "pairs": 20, "ompl_pairs": 3, "ompl_time": 1.0},
    }[size]
    families = list(FAMILIES)
    if options.get("real_maps", True):
        from ..real_maps import available

        families += available()
    out = []
    for fam in families:
        real = fam.startswith("real-")
        for seed in range(cfg["real_seeds"] if real else cfg["seeds"]):
            kwargs = {k: cfg[k] for k in ("k", "pairs", "ompl_pairs", "ompl_time")}
            out.append(
                Task("planners", f"{fam}-s{seed}", f"{planners.__name__}:run_scene",
                     {"family": fam, "seed": seed, **kwargs})
            )  # fmt: skip
    return out


_SCALING = {
    "tiny": {"hull": [1_000, 4_000], "maps": [3, 6], "pairs": 3, "flocks": [100, 400], "budget": 0.2},
    "quick": {"hull": [10**3, 10**4, 10**5], "maps": [5, 10, 20, 40], "pairs": 10,
              "flocks": [100, 1_000, 10_000], "budget": 1.0},
    "full": {"hull": [10**3, 10**4, 10**5, 10**6], "maps": [5, 10, 20, 40, 80, 160], "pairs": 30,
             "flocks": [100, 1_000, 10_000, 100_000], "budget": 3.0},
}  # fmt: skip
_SCALING_FN = "evaluation.experiments.scaling"
#: The largest map the peers are timed on (extremitypathfinder takes about 30 s to prepare 80 zones).
PEERS_MAX_K = 80


def _hull_tasks(size: str, options: dict[str, Any]) -> list[Task]:
    return [
        Task("hull", f"n={n}", f"{_SCALING_FN}:hull_size", {"n": n}, serial=True)
        for n in _SCALING[size]["hull"]
    ]


def _map_tasks(size: str, options: dict[str, Any]) -> list[Task]:
    cfg, peers = _SCALING[size], bool(options.get("peers", size == "full"))
    return [
        Task(
            "maps",
            f"k={k}",
            f"{_SCALING_FN}:map_size",
            {"k": k, "pairs": cfg["pairs"], "peers": peers and k <= PEERS_MAX_K},
            serial=True,
        )
        for k in cfg["maps"]
    ]


def _flock_tasks(size: str, options: dict[str, Any]) -> list[Task]:
    cfg = _SCALING[size]
    dims = (2, 3) if size == "full" else (2,)
    return [
        Task("flocking-scaling", f"n={n}-d{d}", f"{_SCALING_FN}:flock_size",
             {"n": n, "dim": d, "budget": cfg["budget"]}, serial=True)
        for d in dims
        for n in cfg["flocks"]
    ]  # fmt: skip


def _sweep_tasks(size: str, options: dict[str, Any]) -> list[Task]:
    from . import sweep

    return sweep.tasks(size)


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "planners",
            "every planner on every scene family: solved, exactly valid, length ratio to the optimum, time",
            _planner_tasks,
        ),
        Experiment("hull", "convex hull time against n: Graham scan vs Qhull and GEOS", _hull_tasks),
        Experiment(
            "maps",
            "planner preparation and query time against map size, with extremitypathfinder and pyvisgraph",
            _map_tasks,
        ),
        Experiment(
            "flocking-scaling",
            "flocking agent-steps/s against N versus the dense O(N^2) reference",
            _flock_tasks,
        ),
        Experiment(
            "sweep",
            "flocking parameter grid x seeds on the many-PAV scenarios, metrics with bootstrap intervals",
            _sweep_tasks,
        ),
    )
}


def tasks_for(names: list[str], size: str, options: dict[str, Any] | None = None) -> list[Task]:
    """The tasks of the named experiments at ``size``."""
    out: list[Task] = []
    for name in names:
        out += EXPERIMENTS[name].tasks(size, dict(options or {}))
    return out
