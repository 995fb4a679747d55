"""Shared output helpers of the evaluation suite: CSV files, Markdown tables, plots and power-law fits.

Every experiment's report section (``report`` in :mod:`evaluation.experiments`) and the report assembly
(:mod:`evaluation.report`) write through these, so the formats live in one place.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["fit_exponent", "loglog", "markdown_table", "save_figure", "write_csv"]


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """Rows as CSV, columns in first-seen order."""
    cols = list(dict.fromkeys(k for r in rows for k in r))
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
            return f"{v:.3g}"
        return f"{v:.4g}" if abs(v) < 10 else f"{v:.1f}"
    return str(v)


def markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    """A GitHub-flavoured Markdown table of ``rows`` (floats to 4 significant digits, NaN as ``-``)."""
    if not rows:
        return "(no rows)\n"
    cols = list(columns or dict.fromkeys(k for r in rows for k in r))
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def save_figure(fig: Any, path: Path) -> Path:
    """Lay out, write as PNG and close ``fig``; return ``path``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def fit_exponent(sizes: Any, seconds: Any) -> float:
    """The least-squares slope ``alpha`` of ``log(seconds)`` against ``log(sizes)`` (NaN for < 2 points)."""
    x, y = np.asarray(sizes, dtype=float), np.asarray(seconds, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def loglog(
    ax: Any, groups: dict[str, tuple[list, list]], xlabel: str, ylabel: str, title: str
) -> dict[str, float]:
    """Plot each ``name -> (sizes, values)`` group on log-log ``ax`` with its fitted slope; return the
    slopes."""
    slopes = {}
    for name, (x, y) in groups.items():
        alpha = fit_exponent(x, y)
        slopes[name] = alpha
        ax.loglog(x, y, "o-", label=f"{name} (slope {alpha:.2f})")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return slopes
