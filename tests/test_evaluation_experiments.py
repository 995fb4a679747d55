"""Each evaluation experiment at its tiny size: the schema of its rows, and what the numbers must satisfy."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from evaluation import real_maps, scenes
from evaluation.__main__ import main
from evaluation.experiments import EXPERIMENTS, tasks_for
from evaluation.experiments.planners import run_scene
from evaluation.experiments.scaling import fit_exponent, flock_size, hull_size, map_size
from evaluation.report import build, markdown_table
from evaluation.runner import load_rows, run_tasks

PLANNER_COLUMNS = {
    "family", "seed", "zones", "nodes", "pair", "planner", "solved", "valid", "length", "optimum", "ratio",
    "seconds", "prepare_s", "error", "fallback",
}  # fmt: skip


@pytest.mark.parametrize("family", list(scenes.FAMILIES))
def test_scene_families_are_seeded_and_free(family):
    a, b = scenes.scene(family, 3, k=5, pairs=3), scenes.scene(family, 3, k=5, pairs=3)
    assert a == b and len(a["pairs"]) == 3
    assert scenes.scene(family, 4, k=5, pairs=3)["pairs"] != a["pairs"]


def test_scene_bad_arguments():
    with pytest.raises(ValueError, match="`family` must be one of"):
        scenes.scene("maze", 0)
    with pytest.raises(ValueError, match="`pairs` must be a positive integer, but found 0"):
        scenes.scene("one-convex", 0, pairs=0)


@pytest.mark.parametrize("family", ["hull-pocket", "corridor", "overlapping"])
def test_planner_rows_against_the_optimum(family):
    rows = run_scene(family, 0, k=5, pairs=3, ompl_pairs=1, ompl_time=0.05)
    assert all(set(r) == PLANNER_COLUMNS for r in rows)
    vis = [r for r in rows if r["planner"] == "visibility"]
    assert len(vis) == 3 and all(r["valid"] and r["ratio"] == 1.0 for r in vis)
    for r in rows:
        assert r["seconds"] >= 0 and r["optimum"] > 0
        if r["valid"]:  # nothing valid beats the optimum
            assert r["ratio"] >= 1 - 1e-9 and not math.isnan(r["length"])
        else:
            assert math.isnan(r["ratio"]) and r["error"]
    robust = [r for r in rows if r["planner"] == "furthest-vertex-robust"]
    assert all(r["valid"] for r in robust)


def test_hull_rows_agree_on_the_hull():
    rows = hull_size(2_000, repeat=1)
    for case in ("uniform", "circle"):
        sel = [r for r in rows if r["case"] == case]
        assert {r["impl"] for r in sel} == {"pavnav", "qhull", "geos"}
        assert len({r["vertices"] for r in sel}) == 1 and all(r["seconds"] > 0 for r in sel)


def test_map_rows():
    rows = map_size(3, pairs=2)
    assert [r["impl"] for r in rows] == ["visibility", "furthest-vertex", "furthest-vertex-robust"]
    assert rows[0]["prepare_s"] > 0 and rows[0]["valid"] == 2 and all(r["query_s"] > 0 for r in rows)


def test_flock_rows():
    rows = flock_size(200, budget=0.05, dense_max=100)
    fast, dense = rows
    assert fast["impl"] == "pavnav" and dense["extrapolated"] and not fast["extrapolated"]
    assert fast["agent_steps_per_s"] == pytest.approx(200 / fast["step_s"])
    assert all(np.isfinite(r["agent_steps_per_s"]) for r in rows)


def test_fit_exponent_recovers_a_power_law():
    x = np.array([10, 100, 1000.0])
    assert fit_exponent(x, 3 * x**1.5) == pytest.approx(1.5)
    assert math.isnan(fit_exponent([10], [1.0]))


def test_markdown_table():
    text = markdown_table([{"a": 1.0, "b": float("nan"), "c": True}])
    assert text.splitlines() == ["| a | b | c |", "|---|---|---|", "| 1 | - | yes |"]


def test_every_experiment_has_tiny_tasks():
    for name in EXPERIMENTS:
        tasks = tasks_for([name], "tiny", {"real_maps": False})
        assert tasks and all(t.experiment for t in tasks)
        assert len({(t.experiment, t.key) for t in tasks}) == len(tasks)


def test_report_from_a_run(tmp_path):
    tasks = tasks_for(["hull", "maps"], "tiny")
    assert run_tasks(tasks, tmp_path, executor="inline").ok
    text = build(tmp_path, ["hull", "maps"], command="test")
    assert "## Convex hull" in text and "## Planner time against map size" in text
    for png in ("hull_scaling.png", "maps_scaling.png"):
        assert (tmp_path / "plots" / png).stat().st_size > 1000
    with (tmp_path / "hull.csv").open() as f:
        assert len(list(csv.DictReader(f))) == len(load_rows(tmp_path, "hull"))


def test_main_runs_and_resumes(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["hull", "--tiny", "--inline", "--out", str(out), "--no-real-maps"]) == 0
    first = (out / "hull" / "done" / "n=1000.json").stat().st_mtime_ns
    assert main(["hull", "--tiny", "--inline", "--out", str(out), "--resume"]) == 0
    assert (out / "hull" / "done" / "n=1000.json").stat().st_mtime_ns == first
    assert "Convex hull" in (out / "report.md").read_text()
    assert "2 resumed" in capsys.readouterr().err


def test_main_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["mazes", "--tiny"])
    assert exc.value.code == 2 and "unknown experiment 'mazes'" in capsys.readouterr().err


def test_real_map_scene(shared_data):
    if "real-london" not in real_maps.available():
        pytest.skip("the London map is absent")
    sc = real_maps.scene("real-london", 0, pairs=2)
    assert len(sc["zones"]) == 39 and len(sc["pairs"]) == 2
    # the suggested route: Staines to Barking is about 42.6 km as the crow flies
    (s, g), _ = sc["pairs"]
    assert np.hypot(*np.subtract(g, s)) == pytest.approx(42_600, rel=0.01)


def test_sweep_run_rows():
    from evaluation.experiments import sweep

    (row,) = sweep.run("fig18", "noise", 0, size="tiny")
    assert row["scenario"] == "fig18" and row["noise"] and row["agents"] == 8
    for m in sweep.METRICS:
        assert m in row
    assert row["arrival_rate"] == 1.0 and row["incursions"] == 0.0 and row["min_separation"] > 0
    with pytest.raises(ValueError, match="`scenario` must be one of"):
        sweep.run("rush-hour", "noise", 0, size="tiny")


def test_sweep_summary_bootstrap_intervals(tmp_path):
    from evaluation.experiments import sweep

    rng = np.random.default_rng(0)
    rows = [
        {"scenario": "s", "variant": v, "seed": i, **{m: float(x) for m in sweep.METRICS}}
        for v, values in (("spread", rng.normal(5.0, 1.0, 12)), ("flat", np.full(4, 2.0)))
        for i, x in enumerate(values)
    ]
    spread, flat = sweep.summarise(rows)
    assert spread["runs"] == 12 and flat["runs"] == 4
    m = "min_separation"
    assert spread[f"{m}_lo"] < spread[m] < spread[f"{m}_hi"]
    assert spread[f"{m}_hi"] - spread[f"{m}_lo"] < 2.0  # about 2 * 1.96 / sqrt(12)
    assert flat[f"{m}_lo"] == flat[m] == flat[f"{m}_hi"] == 2.0
    grid = [dict(r, variant="heading-d=7") for r in rows[:3]] + [
        dict(r, variant="none-d=7") for r in rows[3:6]
    ]
    text, files = sweep.report(grid, tmp_path)
    assert "heading-d=7" in text and files[0].stat().st_size > 1000
