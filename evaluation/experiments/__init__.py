"""The experiments of the evaluation suite, each defined in its own module with its tasks and report.

An :class:`Experiment` turns a size (``"tiny"`` for the tests, ``"quick"`` for the default run,
``"full"`` for RESULTS.md) into a list of :class:`evaluation.runner.Task`, and its ``report`` turns the
rows read back from the results folder into its section of the report.  Each module owns its
experiments: :mod:`~evaluation.experiments.planners` (``planners``),
:mod:`~evaluation.experiments.scaling` (``hull``, ``maps``, ``flocking-scaling``) and
:mod:`~evaluation.experiments.sweep` (``sweep``) and :mod:`~evaluation.experiments.cd_ablation` (``cd``);
this package only lists them.
"""

from __future__ import annotations

from typing import Any

from ..runner import Task
from . import cd_ablation, planners, scaling, sweep
from .base import SIZES, Experiment
from .scaling import PEERS_MAX_K

__all__ = ["EXPERIMENTS", "PEERS_MAX_K", "SIZES", "Experiment", "tasks_for"]

EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        planners.EXPERIMENT,
        scaling.HULL,
        scaling.MAPS,
        scaling.FLOCKING,
        sweep.EXPERIMENT,
        cd_ablation.EXPERIMENT,
    )
}


def tasks_for(names: list[str], size: str, options: dict[str, Any] | None = None) -> list[Task]:
    """The tasks of the named experiments at ``size``."""
    out: list[Task] = []
    for name in names:
        out += EXPERIMENTS[name].tasks(size, dict(options or {}))
    return out
