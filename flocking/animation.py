"""Seeing a run: an animation of a recorded trajectory, a still of the paths, and metrics over time.

Everything here draws with matplotlib, imported when a function is called (the simulator itself never
needs it). Zones are filled, their planning margins outlined, routes drawn thin, and agents coloured by the
flock they are in (:func:`flocking.metrics.flocks`; grey when alone). :func:`animate` writes a GIF with
pillow (or an MP4 with ffmpeg) and can follow one agent, like the report's GUI that could follow one PAV or
roam freely.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _checks, metrics
from .errors import InvalidParameterError, InvalidStateError
from .obstacles import Obstacles
from .state import Trajectory

__all__ = [
    "animate",
    "draw_paths",
    "plot_metrics",
]


def _pyplot() -> Any:
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _flock_colours(labels: NDArray[np.intp]) -> NDArray[np.float64]:
    """RGBA per label: a stable colour per flock label, grey for -1."""
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    palette = np.asarray(cmap(np.r_[0:14, 16:20]), dtype=np.float64)  # without tab20's two greys
    rgba = palette[(labels * 7) % len(palette)]
    rgba[labels < 0] = (0.55, 0.55, 0.55, 1.0)
    return rgba


def _draw_map(
    ax: Any, zones: Obstacles | Iterable[Any] | None, margin: float, routes: Any, *, route_alpha: float = 0.35
) -> None:
    from matplotlib.patches import Polygon as Patch

    if zones is not None:
        obstacles = zones if isinstance(zones, Obstacles) else Obstacles(zones)
        for ring in obstacles.rings:
            ax.add_patch(Patch(ring, closed=True, facecolor="tab:red", alpha=0.25, edgecolor="tab:red", lw=1))
            if margin > 0:
                import shapely

                grown = shapely.Polygon(ring).buffer(margin, quad_segs=8)
                for part in getattr(grown, "geoms", [grown]):
                    x, y = part.exterior.xy
                    ax.plot(x, y, color="tab:red", lw=0.6, ls="--", alpha=0.7)
    if routes is not None:
        for w, count in zip(routes.waypoints, routes.counts, strict=True):
            ax.plot(w[:count, 0], w[:count, 1], color="k", lw=0.5, alpha=route_alpha)


def _flock_labels(traj: Trajectory, flock_radius: float | None, heading_tolerance: float) -> NDArray[np.intp]:
    if flock_radius is None:
        return np.full(traj.positions.shape[:2], -1, dtype=np.intp)
    return metrics.flocks(traj, radius=flock_radius, heading_tolerance=heading_tolerance).labels


def draw_paths(
    traj: Trajectory,
    ax: Any,
    /,
    *,
    zones: Obstacles | Iterable[Any] | None = None,
    margin: float = 0.0,
    routes: Any = None,
    flock_radius: float | None = None,
    heading_tolerance: float = 30.0,
) -> None:
    """Draw zones, margins, routes and every agent's flown path on `ax` (grey, with the stretches flown in
    a flock coloured by flock; origins as circles, the final positions of agents still flying as x).

    Parameters
    ----------
    traj : Trajectory
    ax : matplotlib Axes
    zones, margin, routes, flock_radius, heading_tolerance : keyword-only
        As for :func:`animate`.

    Raises
    ------
    InvalidStateError
        If `traj` has no frame.
    """
    if not len(traj.times):
        raise InvalidStateError("`traj` must have at least one frame to draw, but found none.")
    _draw_map(ax, zones, margin, routes, route_alpha=0.25)
    labels = _flock_labels(traj, flock_radius, heading_tolerance)
    q = traj.positions
    for k in range(q.shape[1]):
        alive = ~np.isnan(q[:, k, 0])
        if not alive.any():
            continue
        ax.plot(q[alive, k, 0], q[alive, k, 1], color="0.55", lw=0.7, alpha=0.8)
        flocked = alive & (labels[:, k] >= 0)
        if flocked.any():
            colours = _flock_colours(labels[flocked, k])
            ax.scatter(q[flocked, k, 0], q[flocked, k, 1], s=2.5, c=colours, linewidths=0, zorder=2)
        first = np.flatnonzero(alive)[0]
        ax.plot(*q[first, k, :2], "o", color="k", ms=2.5)
    still = ~np.isnan(q[-1, :, 0])
    ax.plot(q[-1, still, 0], q[-1, still, 1], "x", color="k", ms=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_metrics(
    traj: Trajectory,
    path: str | Path,
    /,
    *,
    protected_radius: float,
    flock_radius: float,
    heading_tolerance: float = 30.0,
    title: str = "",
    compare: dict[str, Trajectory] | None = None,
) -> Path:
    """Plot metrics over time into a PNG: flock count and isolated agents, minimum separation against the
    protected radius, polarisation and local velocity correlation, agents still flying.

    Parameters
    ----------
    traj : Trajectory
    path : str or Path
        Output PNG.
    protected_radius, flock_radius, heading_tolerance : float, keyword-only
        Radii of the safety and flocking metrics.
    title : str, keyword-only
    compare : dict of str to Trajectory, keyword-only
        Further runs of the same scenario (for example an ablation) drawn dashed, by label.

    Returns
    -------
    Path
    """
    plt = _pyplot()
    runs = {"run": traj, **(compare or {})}
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for n, (label, tr) in enumerate(runs.items()):
        style = {"ls": "-" if n == 0 else "--", "lw": 1.2}
        fl = metrics.flocks(tr, radius=flock_radius, heading_tolerance=heading_tolerance)
        axes[0].plot(tr.times, fl.count, label=f"flocks ({label})", **style)
        axes[0].plot(tr.times, fl.isolated, label=f"isolated ({label})", alpha=0.6, **style)
        axes[1].plot(tr.times, metrics.min_separation(tr), label=label, **style)
        axes[2].plot(tr.times, metrics.polarisation(tr), label=f"polarisation ({label})", **style)
        axes[2].plot(
            tr.times,
            metrics.velocity_correlation(tr, radius=flock_radius),
            label=f"local correlation ({label})",
            alpha=0.6,
            **style,
        )
        axes[3].plot(tr.times, (~np.isnan(tr.positions[..., 0])).sum(axis=1), label=label, **style)
    axes[1].axhline(protected_radius, color="tab:red", ls=":", label="protected radius")
    axes[0].set_ylabel("count")
    axes[1].set_ylabel("min separation [m]")
    axes[1].set_yscale("log")
    axes[2].set_ylabel("order")
    axes[3].set_ylabel("agents flying")
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(fontsize=7, loc="best")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def animate(
    traj: Trajectory,
    path: str | Path,
    /,
    *,
    zones: Obstacles | Iterable[Any] | None = None,
    margin: float = 0.0,
    routes: Any = None,
    flock_radius: float | None = None,
    heading_tolerance: float = 30.0,
    follow: int | None = None,
    view: float = 200.0,
    every: int = 1,
    fps: int = 20,
    trail: int = 10,
    title: str = "",
    dpi: int = 90,
) -> Path:
    """Animate a recorded run into a GIF (pillow) or, for a ``.mp4`` path, an MP4 (ffmpeg).

    Parameters
    ----------
    traj : Trajectory
        The run (frames as saved by :func:`~flocking.simulate`).
    path : str or Path
        Output file, ``.gif`` or ``.mp4``.
    zones : Obstacles or iterable of zones, keyword-only
        Zones to fill.
    margin : float, keyword-only
        Planning margin, outlined around each zone (needs shapely).
    routes : Routes, keyword-only
        Planned routes, drawn thin.
    flock_radius : float or None, keyword-only
        Colour agents by flock (:func:`flocking.metrics.flocks` with this radius); ``None``: one colour.
    heading_tolerance : float, keyword-only
        Heading tolerance of the flocks, degrees.
    follow : int or None, keyword-only
        Id of an agent to follow with a window of side `view`; ``None`` shows the whole area.
    view : float, keyword-only
        Side of the followed window, metres.
    every : int, keyword-only
        Draw every this many recorded frames.
    fps : int, keyword-only
        Frames per second of the file.
    trail : int, keyword-only
        Length of each agent's trail, in drawn frames.
    title : str, keyword-only
    dpi : int, keyword-only

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InvalidParameterError
        If `follow` is not an id of the trajectory, or `every`, `fps`, `dpi`, `view` are not positive, or
        `trail` is negative, or the suffix is neither ``.gif`` nor ``.mp4``.
    InvalidStateError
        If `traj` has no frame.
    """
    path = Path(path)
    if path.suffix not in (".gif", ".mp4"):
        raise InvalidParameterError(f"`path` must end in .gif or .mp4, but found {str(path)!r}.")
    for name, value, low in (("every", every, 1), ("fps", fps, 1), ("dpi", dpi, 1), ("trail", trail, 0)):
        _checks.count(name, value, low=low)
    _checks.gain("view", view, positive=True, high=math.inf)
    if not len(traj.times):
        raise InvalidStateError("`traj` must have at least one frame to animate, but found none.")
    column = None
    if follow is not None:
        hit = np.flatnonzero(traj.ids == follow)
        if not len(hit):
            raise InvalidParameterError(
                f"`follow` must be an agent id of the trajectory, but found {follow!r}."
            )
        column = int(hit[0])
    plt = _pyplot()
    from matplotlib import animation

    frames = np.arange(0, len(traj.times), every)
    q = traj.positions
    labels = _flock_labels(traj, flock_radius, heading_tolerance)
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    _draw_map(ax, zones, margin, routes)
    finite = q[~np.isnan(q[..., 0])]
    if len(finite):
        lo, hi = finite[:, :2].min(axis=0), finite[:, :2].max(axis=0)
        pad = 0.05 * float((hi - lo).max() or 1.0)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    dots = ax.scatter([], [], s=14, zorder=3)
    (trails,) = ax.plot([], [], color="k", lw=0.4, alpha=0.4, zorder=2)
    text = ax.set_title(title)

    def draw(f: int) -> tuple[Any, ...]:
        alive = ~np.isnan(q[f, :, 0])
        dots.set_offsets(q[f, alive, :2] if alive.any() else np.zeros((0, 2)))
        dots.set_facecolor(_flock_colours(labels[f, alive]))
        if column is not None:
            dots.set_sizes(np.where(np.flatnonzero(alive) == column, 40.0, 14.0))
        start = frames[max(0, int(np.searchsorted(frames, f)) - trail)]
        seg = q[start : f + 1, alive, :2]
        if len(seg) > 1:  # one polyline with NaN breaks between agents
            xy = np.concatenate([seg.transpose(1, 0, 2), np.full((seg.shape[1], 1, 2), np.nan)], axis=1)
            trails.set_data(xy[..., 0].ravel(), xy[..., 1].ravel())
        if column is not None and alive[column]:
            cx, cy = q[f, column, :2]
            ax.set_xlim(cx - view / 2, cx + view / 2)
            ax.set_ylim(cy - view / 2, cy + view / 2)
        count = int(alive.sum())
        text.set_text(f"{title}  t = {traj.times[f]:.0f} s, {count} flying".strip())
        return dots, trails, text

    anim = animation.FuncAnimation(fig, draw, frames=frames, blit=False)
    writer = animation.PillowWriter(fps=fps) if path.suffix == ".gif" else animation.FFMpegWriter(fps=fps)
    anim.save(path, writer=writer, dpi=dpi)
    plt.close(fig)
    return path
