"""Tests of flocking.viewer.server: the page's files, the stream to several clients, dropped connections,
commands, the port in use, and the missing extra."""

from __future__ import annotations

import json
import socket
import time
import urllib.request

import pytest

pytest.importorskip("starlette", reason="the viewer extra (starlette) is not installed")
pytest.importorskip("uvicorn", reason="the viewer extra (uvicorn) is not installed")
from websockets.sync.client import connect

from flocking import InvalidTypeError, scenarios
from flocking.viewer import LiveRun, MissingExtraError, PortError, Viewer, bind, decode_frame
from flocking.viewer import server as server_module


@pytest.fixture
def viewer():
    run = LiveRun(scenarios.encounter(90.0), speed=20.0)
    with Viewer(run) as v:
        yield v


def _next_frame(ws, timeout=10.0):
    """The next (status, frame) pair from the stream."""
    status = None
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        message = ws.recv(timeout=timeout)
        if isinstance(message, str):
            status = json.loads(message)
        elif status is not None:
            return status, decode_frame(message)
    raise AssertionError("no frame received")


def test_serves_the_page_offline(viewer):
    page = urllib.request.urlopen(viewer.url, timeout=5).read().decode()
    assert "viewer.js" in page and "http" not in page.replace(viewer.url, "")  # nothing from elsewhere
    script = urllib.request.urlopen(viewer.url + "viewer.js", timeout=5).read().decode()
    assert "new WebSocket" in script and "//cdn" not in script
    scene = json.load(urllib.request.urlopen(viewer.url + "scene", timeout=5))
    assert scene["kind"] == "live" and len(scene["routes"]) == 2
    assert viewer.url.startswith("http://127.0.0.1:")


def test_two_clients_watch_the_same_run_and_a_dropped_one_is_forgotten(viewer):
    with connect(viewer.url.replace("http", "ws") + "ws", max_queue=None, close_timeout=1) as first:
        status, frame = _next_frame(first)
        assert status["kind"] == "live" and frame.ids.tolist() == [0, 1]
        with connect(viewer.url.replace("http", "ws") + "ws", close_timeout=0.2) as second:
            s2, f2 = _next_frame(second)
            assert s2["name"] == status["name"] and f2.time >= frame.time
            assert viewer.clients == 2
            second.socket.shutdown(socket.SHUT_RDWR)  # dropped without a closing handshake
        t0 = _next_frame(first)[1].time
        time.sleep(0.5)
        t1 = _next_frame(first)[1].time
        assert t1 > t0  # the run goes on for the first client
        end = time.perf_counter() + 5
        while viewer.clients != 1 and time.perf_counter() < end:
            time.sleep(0.05)
        assert viewer.clients == 1
    assert not viewer.source.finished


def test_commands_over_the_socket(viewer):
    with connect(viewer.url.replace("http", "ws") + "ws") as ws:
        ws.send(json.dumps({"cmd": "pause"}))
        end = time.perf_counter() + 5
        while not viewer.source.paused and time.perf_counter() < end:
            time.sleep(0.01)
        assert viewer.source.paused
        ws.send(json.dumps({"cmd": "fly"}))
        ws.send("not json")
        errors = []
        end = time.perf_counter() + 5
        while len(errors) < 2 and time.perf_counter() < end:
            message = ws.recv(timeout=5)
            if isinstance(message, str) and json.loads(message)["type"] == "error":
                errors.append(json.loads(message)["message"])
        assert "`cmd` must be one of" in errors[0] and "fly" in errors[0]
        assert len(errors) == 2


def test_port_in_use_falls_back_or_says_which():
    taken, _ = bind()
    port = taken.getsockname()[1]
    try:
        sock, note = bind(port=port)
        assert sock.getsockname()[1] != port and f"port {port} is in use" in note
        sock.close()
        with pytest.raises(PortError, match=f"`port` {port} on 127.0.0.1 cannot be used"):
            bind(port=port, fallback=False)
    finally:
        taken.close()
    with pytest.raises(ValueError, match=r"`port` must be in \[0, 65535\], but found 70000"):
        bind(port=70000)


def test_missing_extra_names_it(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_uvicorn(name, *args, **kwargs):
        if name == "uvicorn":
            raise ImportError("No module named 'uvicorn'", name="uvicorn")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_uvicorn)
    with pytest.raises(MissingExtraError, match=r"optional `viewer` extra, but 'uvicorn' is not installed"):
        server_module._require()
    assert issubclass(MissingExtraError, ImportError)


def test_bad_source_raises():
    with pytest.raises(InvalidTypeError, match=r"`source` must be a flocking.viewer.LiveRun or Replay"):
        Viewer(scenarios.encounter(90.0))


def test_serve_saves_the_run_when_it_ends_and_replays_the_file(tmp_path):
    import threading

    from flocking.viewer import load_run, serve

    path, said = tmp_path / "run.npz", []
    done = threading.Event()
    result = {}

    def target():
        result["traj"] = serve(scenarios.encounter(90.0), steps=6, speed="max", save=path, until=done,
                               announce=said.append)  # fmt: skip

    thread = threading.Thread(target=target)
    thread.start()
    end = time.perf_counter() + 20
    while not path.exists() and time.perf_counter() < end:
        time.sleep(0.05)
    assert path.exists() and thread.is_alive()  # saved at the end of the run; still serving
    done.set()
    thread.join(20)
    traj, scene = load_run(path)
    assert traj.steps == 6 == result["traj"].steps and len(traj.times) == 7
    assert scene.name == "encounter at 90 degrees"
    assert any("http://127.0.0.1:" in line for line in said) and any("saved 6 steps" in line for line in said)
    replayed = threading.Event()
    replayed.set()  # returns at once: serving a file must at least load it and start
    assert serve(path, until=replayed, announce=said.append) is None
    with pytest.raises(InvalidTypeError, match="`what` must be a Scenario, a Trajectory, a saved run file"):
        serve(42, until=replayed)


def test_frames_are_not_compressed(viewer):
    """Regression: uvicorn's default permessage-deflate, which browsers and the websockets client offer,
    compressed every binary frame (320 kB for 10,000 PAVs): ~40 % of the frames at 10/s never reached
    headless Chromium. The handshake now declines it, and the frames arrive as they were encoded."""
    with connect(viewer.url.replace("http", "ws") + "ws", compression="deflate") as ws:
        assert "Sec-WebSocket-Extensions" not in ws.response.headers
        _, frame = _next_frame(ws)
        assert frame.positions.shape == (2, 2)
