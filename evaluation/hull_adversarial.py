"""Benchmark :func:`nfz.graham_scan` on the adversarial polar order of issue 11 (item 3), old vs new sort.

Run ``python -m evaluation.hull_adversarial`` from the repository root.

Every point but ``p0 = (0, 0)`` lies in one run of polar keys too close for the float pre-sort to call, so
the whole set reaches the exact re-sort.  ``killer(n)`` orders them so that a quicksort with the middle
element as pivot is quadratic; that was the old re-sort, kept here (and only here) for the comparison.
The same points in a random order are the control.  ``scale=1e200`` puts the points where the exact
orientation needs rational arithmetic (the old re-sort's fallback).  Old and new run side by side in
this process on the same arrays; each time is the best of ``--repeat`` runs (old: one run).  Ratios
above 1 mean the new sort is faster.
"""

from __future__ import annotations

import argparse
import time
from unittest import mock

import numpy as np
from numpy.typing import NDArray

import nfz
from evaluation.hull_benchmark import best_time
from nfz import hull
from nfz.predicates import orient2d_many


def old_exact_sort(
    x: NDArray[np.float64], y: NDArray[np.float64], x0: float, y0: float, idx: NDArray[np.intp]
) -> NDArray[np.intp]:
    """The pre-fix exact re-sort (vectorised 3-way quicksort, middle pivot): quadratic on ``killer``."""
    p0 = np.array([x0, y0])
    out: list[NDArray[np.intp]] = []
    todo: list[tuple[NDArray[np.intp], bool]] = [(idx, False)]
    while todo:
        piece, done = todo.pop()
        if done or len(piece) <= 1:
            out.append(piece)
            continue
        pivot = piece[len(piece) // 2]
        side = orient2d_many(p0, np.array([x[pivot], y[pivot]]), np.column_stack((x[piece], y[piece])))
        ray = piece[side == 0]
        todo.append((piece[side > 0], False))
        todo.append((ray[np.lexsort((x[ray], y[ray]))], True))
        todo.append((piece[side < 0], False))
    return np.concatenate(out)


def killer(n: int) -> NDArray[np.float64]:
    """The issue's order: each middle-element pivot is the next smallest key."""
    s, r = list(range(n)), [0] * n
    for k in range(n):
        r[s.pop(len(s) // 2)] = k
    return np.array(r, dtype=float)


def adversarial(n: int, scale: float) -> NDArray[np.float64]:
    """The issue's reproducer: ``p0`` and ``(1, k 2^-52)`` in killer order, times ``scale``."""
    k = killer(n)
    return np.vstack(([[0.0, 0.0]], np.column_stack((np.ones_like(k), k * 2.0**-52)))) * scale


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m evaluation.hull_adversarial", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--sizes", type=int, nargs="*", default=[10**4, 3 * 10**4, 10**5])
    parser.add_argument("--huge-sizes", type=int, nargs="*", default=[1001])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--old-limit", type=int, default=3 * 10**4, help="old sort only up to this n (quadratic)"
    )
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)

    header = f"{'case':<24}{'n':>8}{'hull':>6}{'new ms':>10}{'old ms':>11}{'old/new':>10}"
    print(header)
    print("-" * len(header))
    runs = [(n, 1.0) for n in args.sizes] + [(n, 1e200) for n in args.huge_sizes]
    for n, scale in runs:
        pts = adversarial(n, scale)
        shuffled = np.vstack((pts[:1], rng.permutation(pts[1:])))
        for order, arr in (("killer", pts), ("random", shuffled)):
            name = f"{order} scale={scale:.0e}"
            new = nfz.graham_scan(arr)
            t_new = best_time(lambda arr=arr: nfz.graham_scan(arr), args.repeat)
            if n <= args.old_limit:
                with mock.patch.object(hull, "_exact_sort", old_exact_sort):
                    t0 = time.perf_counter()
                    old = nfz.graham_scan(arr)
                    t_old = time.perf_counter() - t0
                assert np.array_equal(old, new), "old and new sorts disagree"
                tail = f"{t_old * 1e3:>11.1f}{t_old / t_new:>9.1f}x"
            else:
                tail = f"{'not run':>11}{'':>10}"
            print(f"{name:<24}{n:>8}{len(new):>6}{t_new * 1e3:>10.1f}{tail}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
