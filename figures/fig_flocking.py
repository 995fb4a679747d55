"""Figures 3-7 of the report D5.5 (§3.1), drawn from :mod:`flocking`'s own functions and short simulations."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

import flocking
from flocking import Params, State

__all__ = ["FIGURES"]


def _paths(ax: plt.Axes, traj: flocking.Trajectory, *, every: int = 10) -> None:
    """Each agent's path, its start (circle) and its velocity arrows every `every` frames."""
    colours = plt.get_cmap("tab10")
    for k in range(len(traj.ids)):
        q, p = traj.positions[:, k], traj.velocities[:, k]
        alive = ~np.isnan(q[:, 0])
        colour = colours(k % 10)
        ax.plot(q[alive, 0], q[alive, 1], color=colour, lw=1.2)
        ax.plot(*q[0], "o", color=colour)
        frames = np.flatnonzero(alive)[::every]
        ax.quiver(
            q[frames, 0], q[frames, 1], p[frames, 0], p[frames, 1], color=colour, angles="xy", width=0.004
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _pair_distance(traj: flocking.Trajectory) -> np.ndarray:
    return np.linalg.norm(traj.positions[:, 1] - traj.positions[:, 0], axis=1)


def _finish(fig: Figure, right: Axes, path: Path, *, ylabel: str, title: str, legend: bool = True) -> None:
    """Label the time axis of the right panel, add the title, write ``path`` and close the figure."""
    right.set_xlabel("time [s]")
    right.set_ylabel(ylabel)
    if legend:
        right.legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig03_separation(path: Path) -> None:
    """Two agents closer than the lattice distance d push each other apart.

    The repulsion's work exceeds the depth of the attraction well between d and r, so the undamped pair of
    the report (c2 = 0) flies apart for good; even with a velocity damping c2 it stops beyond r.
    """
    q = np.array([[0.0, 0.0], [2.5, 1.0]])
    start = State(q, goals=q + np.array([0.0, 1e4]))
    report = Params(c1=0.0)
    traj = flocking.simulate(start, report, steps=150)
    damped = flocking.simulate(start, Params(c1=0.0, c2=2.0), steps=150)
    first = flocking.simulate(start, report, steps=12)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    _paths(left, first, every=3)
    left.set_title("Separation: paths and velocities, first 1.2 s")
    right.plot(traj.times, _pair_distance(traj), color="k", label="report (c2 = 0)")
    right.plot(damped.times, _pair_distance(damped), color="tab:orange", label="with damping c2 = 2")
    right.axhline(report.d, color="tab:green", ls="--", label="lattice distance d")
    right.axhline(report.r, color="tab:gray", ls=":", label="range r")  # type: ignore[arg-type]
    right.set_ylim(0.0, 30.0)
    _finish(fig, right, path, ylabel="distance between the agents [m]", title="Fig. 3 - separation principle")


def fig04_cohesion(path: Path) -> None:
    """An agent beyond d but within r of a flock is drawn towards it."""
    prm = Params(c1=0.0, c2=0.0, direction="none")
    flock = 7.0 * np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    newcomer = flock[1] + 8.2 * np.array([np.cos(-0.4), np.sin(-0.4)])
    q = np.vstack([flock, newcomer])
    traj = flocking.simulate(State(q, goals=q + np.array([0.0, 1e4])), prm, steps=400)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    _paths(left, traj, every=40)
    circle = plt.Circle(tuple(flock[1]), prm.r, color="tab:gray", fill=False, ls=":", label="range r")  # type: ignore[arg-type]
    left.add_patch(circle)
    left.legend(loc="upper left")
    left.set_title("Cohesion: the newcomer (red) joins")
    gap = np.linalg.norm(traj.positions[:, 3, None] - traj.positions[:, :3], axis=2).min(axis=1)
    right.plot(traj.times, gap, color="tab:red", label="newcomer to nearest flock member")
    right.axhline(prm.d, color="tab:green", ls="--", label="d")
    right.axhline(prm.r, color="tab:gray", ls=":", label="r")  # type: ignore[arg-type]
    _finish(fig, right, path, ylabel="distance [m]", title="Fig. 4 - cohesion principle")


def fig05_alignment(path: Path) -> None:
    """The velocities of a connected flock converge to a common velocity."""
    prm = Params(c1=0.0, c2=0.0, direction="none")
    rng = np.random.default_rng(5)
    angles = np.arange(6) * np.pi / 3
    q = 7.0 * np.vstack([[0.0, 0.0], np.c_[np.cos(angles), np.sin(angles)]])
    p = np.array([2.0, 0.5]) + rng.uniform(-1.0, 1.0, q.shape)
    traj = flocking.simulate(State(q, p, q + 1e6), prm, steps=300)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    _paths(left, traj, every=60)
    left.set_title("Alignment: paths and velocities")
    for k in range(len(traj.ids)):
        right.plot(traj.times, np.degrees(np.arctan2(traj.velocities[:, k, 1], traj.velocities[:, k, 0])))
    _finish(
        fig,
        right,
        path,
        ylabel="heading of each agent [deg]",
        title="Fig. 5 - velocity alignment principle",
        legend=False,
    )


def fig06_migration(path: Path) -> None:
    """A lone agent flies to its own goal and leaves.

    With the report's c2 = 0 nothing damps it: started with a sideways velocity it orbits its goal.
    """
    goal = np.array([60.0, 40.0])
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for label, prm, colour in [
        ("report: c2 = 0", Params(), "tab:blue"),
        ("with damping c2 = 0.4", Params(c2=0.4), "tab:orange"),
    ]:
        traj = flocking.simulate(State([[0.0, 0.0]], [[0.0, 8.0]], [goal]), prm, steps=600)
        alive = ~np.isnan(traj.positions[:, 0, 0])
        left.plot(traj.positions[alive, 0, 0], traj.positions[alive, 0, 1], color=colour, label=label)
        speed = np.linalg.norm(traj.velocities[alive, 0], axis=1)
        right.plot(
            traj.times[alive], speed, color=colour, label=f"{label}, arrives at {traj.arrival_times[0]:.1f} s"
        )
    left.plot(0.0, 0.0, "ko")
    left.plot(*goal, "k*", ms=14, label="goal")
    left.set_aspect("equal")
    left.set_xlabel("x [m]")
    left.set_ylabel("y [m]")
    left.legend()
    left.set_title("Migration: start with a sideways velocity")
    _finish(fig, right, path, ylabel="speed [m/s]", title="Fig. 6 - migration principle")


def fig07_amplitude(path: Path) -> None:
    """Amplitude of the motion-planning term for a single neighbour with c_d = 1, and its factors."""
    prm = Params()
    assert prm.r is not None
    distance = np.linspace(0.0, 1.25 * prm.r, 1000)
    z = np.c_[distance, np.zeros_like(distance)]
    sigma = flocking.sigma_norm(z, eps=prm.eps)
    phi_alpha = flocking.phi_alpha(sigma, params=prm)
    n_norm = np.linalg.norm(flocking.sigma_grad(z, eps=prm.eps), axis=1)
    a_ij = flocking.bump(sigma / prm.r_alpha, h=prm.h)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(
        distance,
        phi_alpha * n_norm,
        color="magenta",
        lw=2.5,
        label=r"$\phi_\alpha(\|z\|_\sigma)\,\|n_{ij}\|$",
    )
    ax.plot(distance, phi_alpha, color="tab:green", label=r"$\phi_\alpha(\|z\|_\sigma) = a_{ij}\,\phi$")
    ax.plot(distance, a_ij, color="tab:blue", ls="--", label=r"$a_{ij} = \rho_h(\|z\|_\sigma / r_\alpha)$")
    ax.plot(distance, n_norm, color="tab:gray", ls=":", label=r"$\|n_{ij}\| = \|\sigma_\epsilon(z)\|$")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.axvline(prm.d, color="k", ls="--", lw=0.8)
    ax.axvline(prm.r, color="k", ls=":", lw=0.8)
    ax.text(prm.d, ax.get_ylim()[1] * 0.9, " d", va="top")
    ax.text(prm.r, ax.get_ylim()[1] * 0.9, " r", va="top")
    ax.set_xlabel(r"distance $\|q_j - q_i\|$ [m]")
    ax.set_ylabel("amplitude (negative: repulsion)")
    ax.set_title(
        f"Fig. 7 - motion-planning term, one neighbour, $c_d = 1$ (a = b = {prm.a:g}, d = {prm.d:g})"
    )
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


FIGURES: dict[str, Callable[[Path], None]] = {
    "fig03_separation": fig03_separation,
    "fig04_cohesion": fig04_cohesion,
    "fig05_alignment": fig05_alignment,
    "fig06_migration": fig06_migration,
    "fig07_amplitude": fig07_amplitude,
}
