"""``python -m evaluation``: the evaluation suite of pavnav.

With no arguments it runs the quick suite (every experiment at a small size, a few minutes on 2 cores)
on the bundled generated scenes and on the real maps of ``../shared/data/`` when they are present,
prints the tables and writes ``results/quick/`` (a CSV per experiment, ``report.md``, PNG plots).

Examples::

    python -m evaluation                       # the quick suite
    python -m evaluation planners hull         # two experiments only
    python -m evaluation --full --publish      # the large version, written to RESULTS.md
    python -m evaluation sweep --dask-local    # on a local Dask cluster
    python -m evaluation --full --resume       # carry on after an interruption or a failure
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import sys
from pathlib import Path

from .experiments import EXPERIMENTS, tasks_for
from .report import build
from .runner import run_tasks

ROOT = Path(__file__).resolve().parent.parent


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m evaluation",
        description="Measure pavnav's planners and flocks side by side, with their peers.",
        epilog="experiments: " + "; ".join(f"{e.name}: {e.description}" for e in EXPERIMENTS.values()),
    )
    p.add_argument(
        "experiments", nargs="*", metavar="EXPERIMENT", help=f"any of {', '.join(EXPERIMENTS)} (default: all)"
    )
    size = p.add_mutually_exclusive_group()
    size.add_argument("--full", action="store_const", const="full", dest="size", help="the large version")
    size.add_argument("--tiny", action="store_const", const="tiny", dest="size", help="a smoke-test size")
    p.set_defaults(size="quick")
    p.add_argument("--out", type=Path, help="results folder (default: results/<size>)")
    p.add_argument("--resume", action="store_true", help="skip the tasks that already have results")
    p.add_argument("--workers", type=int, help="local processes (default: the CPU count)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--dask-local", action="store_true", help="run on a Dask LocalCluster")
    where.add_argument("--inline", action="store_true", help="run in this process (debugging)")
    peers = p.add_mutually_exclusive_group()
    peers.add_argument(
        "--peers", action="store_true", default=None, help="time extremitypathfinder/pyvisgraph"
    )
    peers.add_argument("--no-peers", action="store_false", dest="peers")
    p.add_argument("--no-real-maps", action="store_true", help="skip the ../shared/data maps")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None)
    p.add_argument("--publish", action="store_true", help="also write RESULTS.md and docs/results/")
    return p


def main(argv: list[str] | None = None) -> int:
    cli = parser()
    args = cli.parse_args(argv)
    names = args.experiments or list(EXPERIMENTS)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        cli.error(f"unknown experiment {unknown[0]!r}; choose from {', '.join(EXPERIMENTS)}")
    if args.workers is not None and args.workers < 1:
        cli.error(f"--workers must be a positive integer, but found {args.workers}")
    out = args.out or ROOT / "results" / args.size
    options = {"real_maps": not args.no_real_maps}
    if args.peers is not None:
        options["peers"] = args.peers
    tasks = tasks_for(names, args.size, options)
    if not args.resume:  # a fresh run: old results of these experiments would mix into the tables
        for name in names:
            shutil.rmtree(out / name, ignore_errors=True)
        if set(names) == set(EXPERIMENTS):
            (out / "commands.txt").unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    executor = (
        "dask"
        if args.scheduler
        else "dask-local"
        if args.dask_local
        else "inline"
        if args.inline
        else "process"
    )
    print(f"{len(tasks)} tasks ({', '.join(names)}; {args.size}) on {executor} -> {out}", file=sys.stderr)
    summary = run_tasks(
        tasks,
        out,
        executor=executor,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=args.progress,
    )
    command = ("python -m evaluation " + shlex.join(argv if argv is not None else sys.argv[1:])).strip()
    with (out / "commands.txt").open("a") as f:
        f.write(command + "\n")
    # the report covers every experiment with results in `out`, from this run or an earlier one
    present = [n for n in EXPERIMENTS if (out / n).is_dir()]
    text = build(out, present, command=command, publish=ROOT if args.publish else None)
    print(text)
    print(
        f"{len(summary.finished)} finished, {len(summary.skipped)} resumed, {len(summary.failed)} failed "
        f"in {summary.seconds:.0f} s; results in {out}",
        file=sys.stderr,
    )
    for key in summary.failed:
        print(f"failed: {key} (traceback in {out}/{key.split('/')[0]}/failed/)", file=sys.stderr)
    return 1 if summary.failed else 0


if __name__ == "__main__":
    sys.exit(main())
