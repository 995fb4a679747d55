"""The :class:`Experiment` record every experiment module defines, and the sizes it is run at."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..runner import Task
from ..tables import markdown_table

__all__ = ["SIZES", "Experiment", "bootstrap_interval", "plain_report"]

SIZES = ("tiny", "quick", "full")


def plain_report(rows: list[dict[str, Any]], plots: Path) -> tuple[str, list[Path]]:
    """The rows as one Markdown table, no plot: the section of an experiment without its own."""
    return markdown_table(rows), []


@dataclass(frozen=True)
class Experiment:
    """One experiment: its tasks at each size and its section of the report.

    Attributes
    ----------
    name : str
        Its name on the command line and its results folder.
    description : str
        One line for ``--help``.
    tasks : callable
        ``tasks(size, options) -> list[Task]``, ``size`` one of :data:`SIZES`.
    title : str
        The heading of its report section (default: the name).
    report : callable
        ``report(rows, plots) -> (markdown, plot paths)``: its section, from the rows read back from the
        results folder, with its plots written to the folder ``plots``.
    """

    name: str
    description: str
    tasks: Callable[[str, dict[str, Any]], list[Task]]
    title: str = ""
    report: Callable[[list[dict[str, Any]], Path], tuple[str, list[Path]]] = plain_report

    @property
    def heading(self) -> str:
        """The section heading: ``title`` or else ``name``."""
        return self.title or self.name


def bootstrap_interval(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, low, high): the mean of the finite `values` with its 95 % bootstrap (BCa) confidence interval
    (of zero width when they all agree; NaN when there are none)."""
    from scipy.stats import bootstrap

    x = values[np.isfinite(values)]
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    if len(x) < 2 or np.ptp(x) == 0:
        return mean, mean, mean
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # BCa warns on tiny, near-degenerate samples; we fall back below
        res = bootstrap((x,), np.mean, confidence_level=0.95, n_resamples=2000, method="BCa", random_state=0)
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        lo, hi = float(x.min()), float(x.max())
    return mean, lo, hi
