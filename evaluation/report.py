"""The Markdown report of an evaluation run, assembled from its results folder.

Every experiment's rows go to ``<out>/<experiment>.csv``; :func:`build` asks each experiment for its
section (its ``report``: summary tables and plots in ``<out>/plots/*.png``,
:mod:`evaluation.experiments`) and writes ``<out>/report.md``.  The same text, with the plots moved to
``docs/results/``, is the committed ``RESULTS.md`` (``python -m evaluation --full --publish``).
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .experiments import EXPERIMENTS
from .runner import load_failures, load_rows
from .tables import markdown_table, save_figure, write_csv

__all__ = ["build", "machine", "markdown_table", "save_figure", "write_csv"]


def machine() -> dict[str, str]:
    """What the run ran on: CPU model and count, memory, OS, Python and the key library versions."""
    import matplotlib
    import networkx
    import scipy
    import shapely

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f"{kb / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    return {
        "cpu": f"{cpu} x {os.cpu_count()}",
        "memory": mem,
        "os": platform.platform(),
        "python": platform.python_version(),
        "libraries": (
            f"numpy {np.__version__}, scipy {scipy.__version__}, shapely {shapely.__version__} "
            f"(GEOS {shapely.geos_version_string}), networkx {networkx.__version__}, "
            f"matplotlib {matplotlib.__version__}"
        ),
        "load average (1, 5, 15 min) at report time": ", ".join(f"{x:.2f}" for x in os.getloadavg()),
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
    }


#: experiment -> (section title, section function); each experiment's own ``title`` and ``report``.
SECTIONS: dict[str, tuple[str, Callable[[list[dict], Path], tuple[str, list[Path]]]]] = {
    name: (e.heading, e.report) for name, e in EXPERIMENTS.items()
}


def _commands(out: Path, command: str) -> str:
    """The commands that made the results in ``out`` (``commands.txt``), or just ``command``."""
    log = out / "commands.txt"
    lines = log.read_text().split("\n") if log.is_file() else []
    lines = [line for line in dict.fromkeys(lines) if line]
    return "\n".join(lines or [command])


def build(
    out: str | os.PathLike[str],
    experiments: Sequence[str],
    *,
    command: str,
    publish: Path | None = None,
) -> str:
    """Write the CSVs, plots and ``report.md`` of a run in ``out``; return the report's text.

    With ``publish`` (a repository root), also write ``RESULTS.md`` there, with the plots copied to
    ``docs/results/``.
    """
    out = Path(out)
    plots = out / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    info = machine()
    parts = [
        "# pavnav evaluation results\n",
        f"Generated on {info['date']} by\n\n```\n{_commands(out, command)}\n```\n\n",
        "| machine | |\n|---|---|\n" + "".join(f"| {k} | {v} |\n" for k, v in info.items() if k != "date"),
    ]
    pngs: list[Path] = []
    for name in experiments:
        rows = load_rows(out, name)
        failures = load_failures(out, name)
        experiment = EXPERIMENTS[name]
        parts.append(f"\n## {experiment.heading} (`{name}`)\n")
        if rows:
            write_csv(out / f"{name}.csv", rows)
            text, files = experiment.report(rows, plots)
            parts.append(text)
            parts += [f"\n![{f.stem}](plots/{f.name})\n" for f in files]
            pngs += files
        else:
            parts.append("No task of this experiment finished.\n")
        if failures:
            parts.append(f"\n**{len(failures)} task(s) failed** (tracebacks in `{name}/failed/`):\n\n")
            parts += [f"- `{k}`: {tb.strip().splitlines()[-1]}\n" for k, tb in failures.items()]
    text = "".join(parts)
    (out / "report.md").write_text(text)
    if publish is not None:
        docs = publish / "docs" / "results"
        docs.mkdir(parents=True, exist_ok=True)
        for f in pngs:
            shutil.copy2(f, docs / f.name)
        (publish / "RESULTS.md").write_text(text.replace("](plots/", "](docs/results/"))
    return text
