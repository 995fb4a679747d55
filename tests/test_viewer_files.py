"""Tests of flocking.viewer.files: a saved run reads back exactly; foreign and broken files are refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flocking import scenarios
from flocking.viewer import RunFileError, Scene, load_run, save_run


@pytest.fixture(scope="module")
def run():
    sc = scenarios.random_traffic(6, n_zones=2, seed=1)
    return sc, sc.run(steps=50, save_every=10)


def test_round_trip(run, tmp_path):
    sc, traj = run
    scene = Scene.from_scenario(sc)
    path = save_run(tmp_path / "run", traj, scene)
    assert path.name == "run.npz"
    back, scene2 = load_run(path)
    for name in ("times", "ids", "positions", "velocities", "arrival_times"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    np.testing.assert_array_equal(back.final.positions, traj.final.positions)
    assert back.final.time == traj.final.time and back.steps == traj.steps
    assert scene2.name == scene.name and len(scene2.zones) == len(scene.zones) == 2
    assert len(scene2.margins) >= 2 and scene2.protected_radius == scene.protected_radius
    for a, b in zip(scene2.routes, scene.routes, strict=True):
        np.testing.assert_allclose(a, b, atol=0.005)


def test_scene_margins_contain_their_zones(run):
    import shapely

    sc, _ = run
    scene = Scene.from_scenario(sc)
    for zone in scene.zones:
        grown = [shapely.Polygon(m) for m in scene.margins]
        assert any(g.buffer(1e-6).contains(shapely.Polygon(zone)) for g in grown)
        assert all(not shapely.Polygon(m).buffer(-sc.margin + 1.0).is_empty for m in scene.margins)


def test_degenerate_raises(run, tmp_path):
    sc, traj = run
    with pytest.raises(RunFileError, match="does not exist"):
        load_run(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(RunFileError, match="is not a readable pavnav-run file"):
        load_run(tmp_path / "junk.npz")
    (tmp_path / "notes.txt").write_text("root:x:0:0:root:/root:/bin/bash\n")  # regression: numpy's pickle
    with pytest.raises(RunFileError, match=r"not an \.npz archive") as err:  # advice to load it unsafely
        load_run(tmp_path / "notes.txt")
    assert "pickle" not in str(err.value)
    np.savez(tmp_path / "other.npz", meta=np.array(json.dumps({"format": "something"})))
    with pytest.raises(RunFileError, match="is not a pavnav-run file"):
        load_run(tmp_path / "other.npz")
    path = save_run(tmp_path / "run.npz", traj)
    with np.load(path) as z:
        data = dict(z)
    data["meta"] = np.array(json.dumps({"format": "pavnav-run", "version": 99}))
    np.savez(tmp_path / "newer.npz", **data)
    with pytest.raises(RunFileError, match="has version 99; this pavnav reads up to 1"):
        load_run(tmp_path / "newer.npz")
    with pytest.raises(RunFileError, match=r"`trajectory` must be a flocking.Trajectory"):
        save_run(tmp_path / "x.npz", sc)
    with pytest.raises(RunFileError, match="cannot be written"):
        save_run(tmp_path / "no" / "such" / "dir.npz", traj)
    assert not list(tmp_path.glob(".*tmp"))
