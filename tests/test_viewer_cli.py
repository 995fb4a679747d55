"""Tests of ``pavnav view`` (flocking.viewer.cli): the scenarios it builds, bad arguments, and Ctrl-C
ending a live run cleanly with the run saved."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.request
from argparse import Namespace

import pytest

from flocking.viewer import cli, load_run
from nfz.cli import main


def _args(**kw):
    base = {"scenario": None, "agents": None, "seed": None, "zones": None, "start": None, "goal": None}
    return Namespace(**(base | kw))


def test_fig18_is_the_figure_scripts_fig18():
    from figures.fig_scenarios import FIG18

    assert cli.FIG18 == FIG18
    sc = cli.build_scenario(_args(agents=4))
    assert len(sc.routes) == 4 and sc.obstacles.n_zones == 6


@pytest.mark.parametrize(
    ("kw", "n"), [({"scenario": "two-streams", "agents": 6}, 6), ({"scenario": "encounter"}, 2),
                  ({"scenario": "random-traffic", "agents": 5}, 5)],
)  # fmt: skip
def test_scenarios(kw, n):
    assert len(cli.build_scenario(_args(**kw)).routes) == n


def test_random_traffic_area_grows_with_the_agents(monkeypatch):
    """Regression: ``--scenario random-traffic --agents 10000`` searched for minutes, then failed: 10,000
    PAVs 3 d apart do not fit in the default square. Past the density the side grows as sqrt(agents)
    (checked at a density lowered to 100 to stay fast)."""
    from flocking.vehicles import PAV

    side = 1600.0 * PAV.length_scale
    monkeypatch.setattr(cli, "RANDOM_TRAFFIC_DENSITY", 100)
    small = cli.build_scenario(_args(scenario="random-traffic", agents=100)).routes.waypoints[:, 0]
    assert small.max() <= side
    start = cli.build_scenario(_args(scenario="random-traffic", agents=400)).routes.waypoints[:, 0]
    assert len(start) == 400 and start.max() <= 2 * side and start.max() > 1.5 * side


def test_real_map(shared_data):
    sc = cli.build_scenario(_args(agents=4, zones=str(shared_data / "ch_lake_geneva_flyland2016.geojson"),
                                  start="6.55,46.50", goal="6.70,46.58"))  # fmt: skip
    assert len(sc.routes) == 4 and sc.obstacles.n_zones >= 1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["view", "--agents", "0"], "--agents must be at least 1, but found 0"),
        (
            ["view", "--scenario", "encounter", "--agents", "3"],
            "--agents must be 2 for an encounter, but found 3",
        ),
        (["view", "--zones", "x.geojson"], "--zones needs --from LON,LAT and --to LON,LAT"),
        (["view", "--from", "6,46"], "--from and --to need --zones FILE"),
        (["view", "--steps", "-2"], "--steps must be non-negative, but found -2"),
        (["view", "--trajectory", "missing.npz"], "does not exist"),
        (["view", "--trajectory", "t.npz", "--agents", "3"], "--agents is for a live run"),
        # regressions: 3 flew 2 PAVs, and an encounter ignored --seed, silently
        (["view", "--scenario", "encounter", "--seed", "4"], "--seed is for the random scenarios"),
        (["view", "--scenario", "two-streams", "--agents", "3"], "--agents must be even and at least 2"),
    ],
)
def test_bad_arguments_exit_2(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["view", "--port", "70000"], "--port must be in [0, 65535], but found 70000"),
        (["view", "--save", "no/such/dir/run.npz"], "the folder 'no/such/dir' does not exist"),
    ],
)
def test_port_and_save_are_refused_before_building(argv, message, capsys):
    """Regression: the port and the save folder were checked only after building (and, for --save, after
    flying) the run."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert message in captured.err and "building" not in captured.out


def test_serve_checks_the_save_path_before_the_run(tmp_path):
    """Regression: ``serve(..., save=...)`` into a missing folder flew the whole run, then failed to save."""
    from flocking import scenarios
    from flocking.viewer import RunFileError, serve

    sc = scenarios.encounter(90.0)
    with pytest.raises(RunFileError, match="does not exist"):
        serve(sc, save=tmp_path / "missing" / "run.npz", steps=3)
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(RunFileError, match="a folder"):
        serve(sc, save=tmp_path / "dir.npz", steps=3)


def test_ctrl_c_ends_cleanly_and_keeps_the_run(tmp_path):
    pytest.importorskip("uvicorn", reason="the viewer extra (uvicorn) is not installed")
    from websockets.sync.client import connect

    from flocking.viewer import bind

    out = tmp_path / "run.npz"
    env = os.environ | {"PYTHONPATH": os.pathsep.join([os.getcwd(), *sys.path])}
    taken, _ = bind()  # the port asked for is in use: the viewer says so and takes another
    port = taken.getsockname()[1]
    argv = ["view", "--scenario", "encounter", "--speed", "10", "--save", str(out), "--port", str(port)]
    # A child inherits an ignored SIGINT across exec (a handler it does not). A suite started in the
    # background by a non-interactive shell, or under nohup, runs with SIGINT ignored (found so: the
    # viewer then never saw the Ctrl-C), so the child is started with Python's own handler.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "nfz", *argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        assert "building encounter" in proc.stdout.readline()
        note = proc.stdout.readline()
        assert f"port {port} is in use" in note, note + proc.stderr.read()
        line = proc.stdout.readline()
        assert "http://127.0.0.1:" in line, line + proc.stderr.read()
        url = line[line.index("http://") :].split()[0]
        assert f":{port}/" not in url
        with connect(url.replace("http", "ws") + "ws") as page:  # a page is open while Ctrl-C comes
            page.recv(timeout=10)
            end = time.perf_counter() + 20
            while json.load(urllib.request.urlopen(url + "status", timeout=5))["step"] < 8:
                assert time.perf_counter() < end
                time.sleep(0.1)
            proc.send_signal(signal.SIGINT)
            stdout, stderr = proc.communicate(timeout=20)
    finally:
        proc.kill()
        taken.close()
    assert proc.returncode == 0, stderr
    assert "stopping" in stdout and "saved" in stdout
    assert "Traceback" not in stderr
    traj, scene = load_run(out)
    assert traj.steps >= 8 and len(traj.times) == traj.steps + 1
    assert scene.name == "encounter at 90 degrees"
