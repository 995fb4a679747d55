"""Task functions for the evaluation-runner tests (importable by spawned and Dask worker processes)."""

from __future__ import annotations

import os
from pathlib import Path


def square(x: int, log: str | None = None) -> list[dict]:
    """One row ``{x, y = x^2, pid}``; appends ``x`` to the file ``log`` so tests can count the calls."""
    if log is not None:
        with Path(log).open("a") as f:
            f.write(f"{x}\n")
    return [{"x": x, "y": x * x, "pid": os.getpid()}]


def fail(x: int) -> list[dict]:
    """Always raises, with ``x`` in the message."""
    raise RuntimeError(f"task {x} failed on purpose")


def unstorable() -> list[dict]:
    """Returns a row that cannot be written as JSON."""
    return [{"value": object()}]
