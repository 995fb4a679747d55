"""Tests of flocking.animation: the GIF, the still and the metric plots are written from a short run."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

import flocking
from flocking import InvalidParameterError, InvalidStateError, animation


@pytest.fixture(scope="module")
def run():
    square = [(40, -30), (80, -30), (80, -5), (40, -5)]
    routes = flocking.Routes(
        [[(0, 0), (120, 0)], [(0, 8), (120, 8)], [(120, 30), (0, 30)]], capture_radius=5.0
    )
    pipeline = routes.pipeline(
        terms=[flocking.Migration(c1=1.0, c2=0.2), flocking.ZoneRepulsion([square], range=4.0)]
    )
    traj = flocking.simulate(routes.start(speed=5.0), flocking.Params(c1=0.0, max_speed=6.0), steps=200,
                             pipeline=pipeline, save_every=20)  # fmt: skip
    return traj, routes, [square]


def test_animate_writes_a_gif_with_one_frame_per_drawn_step(run, tmp_path: Path):
    traj, routes, zones = run
    path = animation.animate(
        traj, tmp_path / "run.gif", zones=zones, margin=2.0, routes=routes, flock_radius=12.0
    )
    with Image.open(path) as gif:
        assert gif.n_frames == len(traj.times)
    followed = animation.animate(traj, tmp_path / "follow.gif", follow=2, view=40.0, every=3, dpi=40)
    with Image.open(followed) as gif:
        assert gif.n_frames == len(range(0, len(traj.times), 3))


def test_animate_rejects_bad_arguments(run, tmp_path: Path):
    traj, _, _ = run
    with pytest.raises(InvalidParameterError, match="follow"):
        animation.animate(traj, tmp_path / "x.gif", follow=99)
    with pytest.raises(InvalidParameterError, match="path"):
        animation.animate(traj, tmp_path / "x.png")
    with pytest.raises(InvalidParameterError, match="every"):
        animation.animate(traj, tmp_path / "x.gif", every=0)


def test_still_and_metric_plots(run, tmp_path: Path):
    traj, routes, zones = run
    fig, ax = plt.subplots()
    animation.draw_paths(traj, ax, zones=zones, margin=2.0, routes=routes, flock_radius=12.0)
    assert len(ax.lines) >= len(traj.ids) and len(ax.patches) == 1
    plt.close(fig)
    path = animation.plot_metrics(traj, tmp_path / "m.png", protected_radius=3.0, flock_radius=12.0,
                                  compare={"again": traj})  # fmt: skip
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert np.isfinite(flocking.metrics.min_separation(traj)).any()


def test_fig18_figures_are_registered():
    from figures.__main__ import collect

    assert {"fig18_many_pavs", "fig18_metrics", "fig18_streams", "fig18_streams_metrics"} <= set(collect())


def test_degenerate_runs_and_arguments(run, tmp_path: Path):
    """Regressions: trail < 0, view <= 0 or NaN, and an empty trajectory failed deep in matplotlib."""
    traj, _, _ = run
    for kwargs, match in [({"trail": -1}, "trail"), ({"follow": 0, "view": 0.0}, "view"),
                          ({"follow": 0, "view": float("nan")}, "view"), ({"dpi": 0}, "dpi")]:  # fmt: skip
        with pytest.raises(InvalidParameterError, match=match):
            animation.animate(traj, tmp_path / "x.gif", **kwargs)
    empty = flocking.Trajectory(np.zeros(0), traj.ids, traj.positions[:0], traj.velocities[:0],
                                traj.arrival_times, traj.final, 0)  # fmt: skip
    with pytest.raises(InvalidStateError, match="frame"):
        animation.animate(empty, tmp_path / "x.gif")
    fig, ax = plt.subplots()
    with pytest.raises(InvalidStateError, match="frame"):
        animation.draw_paths(empty, ax)
    plt.close(fig)
    single = flocking.Trajectory(traj.times[:1], traj.ids, traj.positions[:1], traj.velocities[:1],
                                 traj.arrival_times, traj.final, 0)  # fmt: skip
    with Image.open(animation.animate(single, tmp_path / "one.gif", follow=0, trail=0, dpi=30)) as gif:
        assert gif.n_frames == 1
