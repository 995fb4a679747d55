"""Tests of evaluation.runner: every executor, results written per task, resume and failures kept."""

from __future__ import annotations

import json

import pytest

from evaluation.runner import EvaluationError, Task, load_failures, load_rows, run_tasks

FN = "tests.evaluation_tasks"


def _squares(n: int, log=None, experiment: str = "sq") -> list[Task]:
    return [Task(experiment, f"x={i}", f"{FN}:square", {"x": i, "log": log}) for i in range(n)]


@pytest.mark.parametrize("executor", ["inline", "process"])
def test_rows_written_per_task(tmp_path, executor):
    summary = run_tasks(_squares(5), tmp_path, executor=executor, workers=2)
    assert summary.ok and len(summary.finished) == 5 and not summary.skipped
    rows = load_rows(tmp_path, "sq")
    assert sorted((r["x"], r["y"]) for r in rows) == [(i, i * i) for i in range(5)]
    record = json.loads((tmp_path / "sq" / "done" / "x=3.json").read_text())
    assert record["kwargs"]["x"] == 3 and record["seconds"] >= 0


def test_process_pool_uses_other_processes(tmp_path):
    import os

    run_tasks(_squares(4), tmp_path, executor="process", workers=2)
    assert os.getpid() not in {r["pid"] for r in load_rows(tmp_path, "sq")}


def test_failing_task_is_recorded_and_loses_nothing(tmp_path):
    tasks = [*_squares(3), Task("sq", "bad", f"{FN}:fail", {"x": 7}), Task("sq", "junk", f"{FN}:unstorable")]
    summary = run_tasks(tasks, tmp_path, executor="process", workers=2)
    assert not summary.ok
    assert sorted(summary.failed) == ["sq/bad", "sq/junk"]
    assert sorted(r["x"] for r in load_rows(tmp_path, "sq")) == [0, 1, 2]
    failures = load_failures(tmp_path, "sq")
    assert "RuntimeError: task 7 failed on purpose" in failures["bad"]
    assert "TypeError" in failures["junk"] and "Traceback" in failures["bad"]


def test_resume_skips_finished_tasks_and_retries_failed(tmp_path):
    log = tmp_path / "calls.txt"
    tasks = [*_squares(3, str(log)), Task("sq", "bad", f"{FN}:fail", {"x": 1})]
    run_tasks(tasks, tmp_path / "out", executor="inline")
    assert sorted(log.read_text().split()) == ["0", "1", "2"]
    # the failing task is now fixed; a resumed run reruns it alone
    fixed = [*_squares(3, str(log)), Task("sq", "bad", f"{FN}:square", {"x": 9, "log": str(log)})]
    summary = run_tasks(fixed, tmp_path / "out", executor="inline", resume=True)
    assert sorted(summary.skipped) == ["sq/x=0", "sq/x=1", "sq/x=2"] and summary.finished == ("sq/bad",)
    assert sorted(log.read_text().split()) == ["0", "1", "2", "9"]
    assert load_failures(tmp_path / "out", "sq") == {}
    # without resume everything runs again
    run_tasks(fixed, tmp_path / "out", executor="inline")
    assert len(log.read_text().split()) == 8


def test_serial_tasks_run_one_at_a_time_after_the_others(tmp_path):
    log = tmp_path / "order.txt"
    tasks = [
        Task("sq", f"s{i}", f"{FN}:square", {"x": 100 + i, "log": str(log)}, serial=True) for i in range(2)
    ]
    tasks += _squares(3, str(log))
    run_tasks(tasks, tmp_path, executor="process", workers=2)
    order = [int(v) for v in log.read_text().split()]
    assert sorted(order[:3]) == [0, 1, 2] and order[3:] == [100, 101]


def test_dask_local_cluster(tmp_path):
    pytest.importorskip("distributed")
    tasks = [*_squares(4), Task("sq", "bad", f"{FN}:fail", {"x": 2})]
    summary = run_tasks(tasks, tmp_path, executor="dask-local", workers=2)
    assert sorted(summary.failed) == ["sq/bad"] and len(summary.finished) == 4
    assert sorted(r["y"] for r in load_rows(tmp_path, "sq")) == [0, 1, 4, 9]
    assert "task 2 failed on purpose" in load_failures(tmp_path, "sq")["bad"]


def test_dask_scheduler_address(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster:
        summary = run_tasks(_squares(3), tmp_path, executor="dask", scheduler=cluster.scheduler_address)
    assert summary.ok and sorted(r["x"] for r in load_rows(tmp_path, "sq")) == [0, 1, 2]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"executor": "threads"}, "`executor` must be one of"),
        ({"executor": "dask"}, "`scheduler` must be given"),
        ({"workers": 0}, "`workers` must be a positive integer, but found 0"),
    ],
)
def test_bad_arguments_raise(tmp_path, kwargs, match):
    with pytest.raises(EvaluationError, match=match):
        run_tasks(_squares(1), tmp_path, **kwargs)


def test_bad_tasks_raise(tmp_path):
    with pytest.raises(EvaluationError, match="`key` must be"):
        Task("sq", "a/b", f"{FN}:square")
    with pytest.raises(EvaluationError, match="'module:function'"):
        Task("sq", "a", "square")
    with pytest.raises(EvaluationError, match="duplicate task key 'x=0'"):
        run_tasks(_squares(1) + _squares(1), tmp_path)


def test_interrupt_cancels_pending_futures():
    import concurrent.futures as cf

    from evaluation.runner import _interruptible

    done, waiting = cf.Future(), cf.Future()
    done.set_result(("ok", [], 0.0))

    def completed():
        yield done
        raise KeyboardInterrupt

    pending = {done, waiting}
    seen = []
    with pytest.raises(KeyboardInterrupt):
        for f in _interruptible(completed(), pending):
            pending.discard(f)
            seen.append(f)
    assert seen == [done] and waiting.cancelled() and not done.cancelled()
