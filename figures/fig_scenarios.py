"""Figure 18 of the report D5.5 (§4.5): many PAVs flying their routes among no-fly zones, and the §3.2
two-stream scenario (joining and leaving flocks, with and without the direction coefficient c_d).

``python -m figures fig18_many_pavs`` writes the still and, beside it, the animation
``fig18_many_pavs.gif`` (and ``fig18_follow.gif``, following one PAV); ``fig18_streams`` also writes
``fig18_streams.gif`` (agents coloured by flock). Every run flies the PAV preset
(:data:`flocking.vehicles.PAV`: 30 m/s, 0.3 g) with the safety layer, on the report's geometry stretched
by its length scale. Every caption gives the closest approach beside the protected radius and the peak
acceleration and jerk beside the vehicle's bounds, measured on every step (the drawings use every fifth).

The two streams are :func:`flocking.scenarios.two_streams` (seed 0): each stream turns onto the shared
leg at 45 degrees, and the second flies it the same way (joining and leaving) or head-on. With the route
following of the vehicle presets (:class:`flocking.RouteFollowing`) the streams hold the leg, so their
flocks meet (before it, each overshot its corner by about 1 km and the opposite streams passed 1.8 km
apart, which is why these figures used :mod:`evaluation.experiments.cd_ablation`'s geometry).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from functools import cache
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt

from flocking import Trajectory, animation, scenarios
from flocking.scenarios import Scenario
from flocking.vehicles import PAV

__all__ = ["FIGURES"]

#: The Fig. 18 scenario: 30 PAVs with random origins and destinations among 6 zones (the report-scale
#: extent and trips, 1600 m and 800 m, stretched by the PAV's length scale).
FIG18 = {"n": 30, "n_zones": 6, "extent": 1600.0 * PAV.length_scale, "min_trip": 800.0 * PAV.length_scale,
         "seed": 3}  # fmt: skip


#: The PAV-scale runs take about 1.4 times the steps of the report-scale ones (dynamics 3.6 times slower
#: at a 2.5 times longer step, lattice 150 m): the animations keep the frames they kept then.
STRIDE = 1


#: Recorded frames per drawn frame: the runs record every step (so that the peak acceleration and jerk
#: resolve single steps), the drawings and animations use every fifth.
DRAW_EVERY = 5


def _drawn(traj: Trajectory) -> Trajectory:
    """Every :data:`DRAW_EVERY`-th frame of `traj` (and its last), for drawing."""
    keep = sorted({*range(0, len(traj.times), DRAW_EVERY), len(traj.times) - 1})
    return replace(
        traj, times=traj.times[keep], positions=traj.positions[keep], velocities=traj.velocities[keep]
    )


def caption(sc: Scenario, summary: dict[str, float], *, sep: str = ", ") -> str:
    """The closest approach against the protected radius and the peak acceleration and jerk against the
    vehicle's bounds, for a figure's caption (`sep` between the separation and the peaks)."""
    return (
        f"min sep {summary['min_separation']:.1f} m (protected {sc.protected_radius:g} m){sep}peak accel "
        f"{summary['accel_max']:.2f} m/s^2 (bound {sc.params.max_accel:.2f}), peak jerk "
        f"{summary['jerk_max']:.2f} m/s^3 (bound {sc.params.max_jerk:.2f})"
    )


@cache
def _fig18() -> tuple[Scenario, Trajectory]:
    sc = scenarios.random_traffic(FIG18["n"], n_zones=FIG18["n_zones"], extent=FIG18["extent"],
                                  min_trip=FIG18["min_trip"], seed=FIG18["seed"])  # fmt: skip
    return sc, sc.run()


@cache
def _streams(opposite: bool, direction: str) -> tuple[Scenario, Trajectory]:
    """The two streams of :func:`flocking.scenarios.two_streams`, head-on if `opposite`, seed 0 (PAV
    preset, safety layer on)."""
    sc = scenarios.two_streams(opposite=opposite, direction=direction, seed=0)
    return sc, sc.run()


def fig18_many_pavs(path: Path) -> None:
    """Fig. 18: paths of 30 PAVs among 6 zones (margins dashed, routes thin, flocked stretches coloured);
    also writes the animation of the run and one following a single PAV."""
    sc, full = _fig18()
    traj = _drawn(full)
    assert sc.params.r is not None
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    animation.draw_paths(
        traj, ax, zones=sc.zones, margin=sc.margin, routes=sc.routes, flock_radius=1.5 * sc.params.r
    )
    summary = sc.summary(full)
    ax.set_title(
        f"Fig. 18 - {sc.name}: all arrived {summary['arrival_rate'] == 1.0}, "
        f"{summary['incursions']:.0f} incursions, {summary['los_events']:.0f} LoS, route efficiency "
        f"{summary['efficiency_mean']:.3f} (safety layer on),\n{caption(sc, summary)}",
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    common = {"zones": sc.zones, "margin": sc.margin, "routes": sc.routes, "flock_radius": 1.5 * sc.params.r}
    animation.animate(
        traj, path.with_suffix(".gif"), every=6 * STRIDE, fps=12, title="Fig. 18", dpi=60,
        **common,  # type: ignore[arg-type]
    )  # fmt: skip
    animation.animate(
        traj, path.with_name("fig18_follow.gif"), every=6 * STRIDE, fps=12, follow=int(traj.ids[0]),
        view=250.0 * PAV.length_scale, title="following PAV 0", dpi=60, **common,  # type: ignore[arg-type]
    )  # fmt: skip


def fig18_metrics(path: Path) -> None:
    """Metrics over time of the Fig. 18 run: flocks, minimum separation, order, agents flying."""
    sc, traj = _fig18()
    assert sc.params.r is not None
    numbers = caption(sc, sc.summary(traj), sep="\n")
    animation.plot_metrics(
        _drawn(traj), path, protected_radius=sc.protected_radius, flock_radius=1.5 * sc.params.r,
        title=f"{sc.name}: {numbers}",
    )  # fmt: skip


def fig18_streams(path: Path) -> None:
    """§3.2: two streams sharing a leg, the same way (top) and head-on (bottom), with the direction
    coefficient c_d (left) and without it (c_d = 1, right); flocked stretches coloured by flock."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    for row, opposite in enumerate((False, True)):
        for col, direction in enumerate(("heading", "none")):
            sc, full = _streams(opposite, direction)
            assert sc.params.r is not None
            ax = axes[row, col]
            animation.draw_paths(_drawn(full), ax, routes=sc.routes, flock_radius=1.5 * sc.params.r)
            s = sc.summary(full)
            cd = "on" if direction == "heading" else "off (= 1)"
            numbers = caption(sc, s, sep="\n")
            ax.set_title(
                f"{'head-on' if opposite else 'same way'}, c_d {cd}: arrived {s['arrival_rate']:.0%}, "
                f"{s['los_events']:.0f} LoS\n{numbers}",
                fontsize=8,
            )
    fig.suptitle("Two streams on a shared leg (flocks coloured, alone grey)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    sc, traj = _streams(True, "heading")
    assert sc.params.r is not None
    animation.animate(
        _drawn(traj), path.with_suffix(".gif"), routes=sc.routes, flock_radius=1.5 * sc.params.r,
        every=4 * STRIDE, fps=12, title="head-on streams, c_d on", dpi=60,
    )  # fmt: skip


def fig18_streams_metrics(path: Path) -> None:
    """Flock count and separation over time of the two streams: same way (c_d on), head-on with c_d on
    and off (dashed)."""
    sc, same = _streams(False, "heading")
    _, on = _streams(True, "heading")
    _, off = _streams(True, "none")
    assert sc.params.r is not None
    peaks = ", ".join(f"{sc.summary(t)['accel_max']:.2f}" for t in (same, on, off))
    seps = ", ".join(f"{sc.summary(t)['min_separation']:.1f}" for t in (same, on, off))
    animation.plot_metrics(
        _drawn(same),
        path,
        protected_radius=sc.protected_radius,
        flock_radius=1.5 * sc.params.r,
        title=(
            "two streams: same way (c_d on), head-on (c_d on), head-on (c_d off)\n"
            f"min sep {seps} m (protected {sc.protected_radius:g} m); peak accel {peaks} m/s^2 "
            f"(bound {sc.params.max_accel:.2f})"
        ),
        compare={"head-on, c_d on": _drawn(on), "head-on, c_d off": _drawn(off)},
    )


FIGURES: dict[str, Callable[[Path], None]] = {
    "fig18_many_pavs": fig18_many_pavs,
    "fig18_metrics": fig18_metrics,
    "fig18_streams": fig18_streams,
    "fig18_streams_metrics": fig18_streams_metrics,
}
