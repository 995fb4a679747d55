"""evaluation.batch.plan_pairs, the one prepare-once/plan-many loop: the same routes as planning each pair
directly, failures recorded per pair, bad arguments named; and the evaluation package's import structure
(experiments own their report sections, nothing imports the report back)."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import evaluation
import nfz
from evaluation import scenes
from evaluation.batch import plan_pairs
from evaluation.experiments import EXPERIMENTS
from evaluation.runner import EvaluationError

from .helpers import oracle_route_ok

#: A ring of four overlapping walls around (5, 5): the inside is unreachable from outside.
RING = [
    [(0, 0), (10, 0), (10, 1), (0, 1)],
    [(9, 0), (10, 0), (10, 10), (9, 10)],
    [(0, 9), (10, 9), (10, 10), (0, 10)],
    [(0, 0), (1, 0), (1, 10), (0, 10)],
]


@settings(max_examples=8)
@given(st.integers(1, 8), st.integers(0, 100))
def test_visibility_batch_is_each_pair_planned(k, seed):
    sc = scenes.random_map(k, 4, seed)
    batch = plan_pairs(sc["zones"], sc["pairs"], planner="visibility", verify=True)
    assert batch.planner == "visibility" and batch.prepare_s > 0 and batch.graph is not None
    assert len(batch.results) == 4 and len(batch.seconds) == 4
    for (s, g), found in zip(sc["pairs"], batch.results, strict=True):
        direct = nfz.plan(s, g, sc["zones"], planner="visibility")
        assert found.valid and found.error is None and found.seconds > 0
        np.testing.assert_array_equal(found.route.waypoints, direct.waypoints)
        assert oracle_route_ok(found.route.waypoints, [nfz.Zone(z).geometry for z in sc["zones"]])


@settings(max_examples=5)
@given(st.integers(1, 6), st.integers(0, 100), st.sampled_from(["furthest-vertex", "furthest-vertex-robust"]))
def test_roadmap_batch_is_each_pair_planned(k, seed, planner):
    sc = scenes.random_map(k, 3, seed)
    batch = plan_pairs(sc["zones"], sc["pairs"], planner=planner, max_depth=16)
    assert math.isnan(batch.prepare_s) and batch.graph is None
    for (s, g), found in zip(sc["pairs"], batch.results, strict=True):
        try:
            direct = nfz.plan(s, g, sc["zones"], planner=planner, max_depth=16)
        except nfz.NoPathError as err:
            assert not found.valid and type(found.error) is type(err)
            continue
        assert found.valid and found.error is None
        np.testing.assert_array_equal(found.route.waypoints, direct.waypoints)


@pytest.mark.parametrize("planner", ["visibility", "furthest-vertex-robust"])
def test_unreachable_pair_is_recorded_not_raised(planner):
    batch = plan_pairs(RING, [((-5, 5), (15, 5)), ((-5, 5), (5, 5))], planner=planner)
    reachable, enclosed = batch.results
    assert reachable.valid and reachable.error is None
    assert not enclosed.valid and isinstance(enclosed.error, nfz.NoPathError) and enclosed.seconds >= 0


def test_visibility_preparations_are_repeated_and_all_pairs_kept():
    batch = plan_pairs(RING, [((-5, 5), (15, 5))], all_pairs=True, repeat=3)
    assert batch.graph is not None and batch.prepare_s > 0
    plain = plan_pairs(RING, [((-5, 5), (15, 5))])
    assert batch.results[0].route.length == plain.results[0].route.length


def test_per_pair_options_reach_the_planner():
    pytest.importorskip("ompl")
    pairs = [((-5, 5), (15, 5))] * 2
    batch = plan_pairs(
        RING, pairs, planner="ompl-rrtstar", options=[{"time_limit": 0.2, "seed": i} for i in (1, 2)]
    )
    assert all(found.route is not None for found in batch.results)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"planner": "a-star"}, r"`planner` must be one of .*visibility.*, but found 'a-star'\."),
        ({"repeat": 0}, r"`repeat` must be a positive integer, but found 0\."),
        ({"repeat": True}, r"`repeat` must be a positive integer, but found True\."),
        ({"options": [None]}, r"`options` must be one mapping or one per pair \(2\), but found 1\."),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(EvaluationError, match=match) as info:
        plan_pairs(RING, [((-5, 5), (15, 5))] * 2, **kwargs)
    assert isinstance(info.value, ValueError)


def test_every_experiment_owns_its_section():
    for name, experiment in EXPERIMENTS.items():
        assert experiment.name == name and experiment.title and experiment.heading == experiment.title
        assert experiment.report.__module__.startswith("evaluation.experiments.")


def _imports(path: Path, package: str) -> set[str]:
    """Every module ``path`` imports anywhere (inside functions too), relative imports resolved."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            found.add(module)
            found |= {f"{module}.{alias.name}" for alias in node.names}
    return found


def test_nothing_imports_the_report_back():
    """The report assembles the experiments' sections: no module of the suite but ``__main__`` imports
    :mod:`evaluation.report`, not even inside a function (the former report <-> sweep cycle)."""
    root = Path(evaluation.__file__).parent
    for path in sorted(root.rglob("*.py")):
        if path.name in ("report.py", "__main__.py") or "peers" in path.parts:
            continue
        package = ".".join(path.relative_to(root.parent).with_suffix("").parts[:-1])
        assert "evaluation.report" not in _imports(path, package), path
