"""Cost of the second line of defence, :func:`nfz.geo.check_lonlat_route`, on the README's CLI examples.

Run ``python -m evaluation.route_check_cost`` from the repository root (needs ``../shared/data``).

For the London and Swiss ``pavnav plan`` commands of the README, in this process: the best of
``--repeat`` runs of the whole command (reading, filtering, planning and the check, no output files),
and the best of ``--repeat`` runs of the check alone on the command's final route against the same
obstacles, which is the time the check adds.  The ratio is check / command.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import sys
from pathlib import Path

import nfz
from evaluation.hull_benchmark import best_time
from nfz.cli import main as pavnav
from nfz.geo import check_lonlat_route

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

#: name: (file, --from, --to, --ground, extra CLI arguments), as in the README.
EXAMPLES = {
    "london": ("uk_london_nats_eaip_20221229.geojson", (-0.5100, 51.4340), (0.0810, 51.5360), None, []),
    "swiss": (
        "ch_flyland2016.openair.txt",
        (6.9106, 46.4312),
        (6.2300, 46.6100),
        (370.0, 1700.0),
        ["--ground", "370,1700", "--invalid", "repair"],
    ),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per timing; the best is kept (5)")
    args = parser.parse_args(argv)
    if not DATA.is_dir():
        print(f"shared data not found at {DATA}", file=sys.stderr)
        return 2
    print(f"{'example':<8} {'command s':>10} {'check s':>8} {'check/command':>14}")
    for name, (filename, start, goal, ground, extra) in EXAMPLES.items():
        argv_cli = [
            "plan",
            str(DATA / filename),
            "--from",
            "{},{}".format(*start),
            "--to",
            "{},{}".format(*goal),
        ]
        argv_cli += ["--altitude", "120", *extra]

        def command(argv_cli: list[str] = argv_cli) -> None:
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                if pavnav(argv_cli) != 0:
                    raise RuntimeError(f"pavnav {' '.join(argv_cli)} failed")

        zones = nfz.filter_zones(
            nfz.read_zones(DATA / filename, invalid="repair"), altitude=120.0, ground=ground
        )
        route = nfz.plan_lonlat(start, goal, zones, margin=150.0)
        whole = best_time(command, args.repeat)
        check = best_time(functools.partial(check_lonlat_route, route.waypoints, zones), args.repeat)
        print(f"{name:<8} {whole:>10.3f} {check:>8.3f} {check / whole:>14.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
