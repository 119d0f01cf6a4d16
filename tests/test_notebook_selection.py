"""The notebooks' run order and data requirements (wcme.workbook), and how tasks.py picks notebooks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wcme import workbook

from conftest import load_tasks

ROOT = Path(__file__).resolve().parents[1]


def _tasks():
    return load_tasks()


def test_ledger_runs_last():
    order = [path.stem for path in workbook.notebook_paths()]
    assert order, "no notebooks found"
    assert order[-1] == "claims_ledger"
    assert [path.stem for path in _tasks().notebooks()] == order


def test_real_data_notebook_declares_its_data():
    assert workbook.required_data("real_animface_markers") == ("animface",)
    assert workbook.required_data("fig04_vertex_counts") == ()


def test_missing_data_names_how_to_get_it(tmp_path, monkeypatch):
    monkeypatch.setenv("WCME_DATA_DIR", str(tmp_path))  # an empty folder: no data here
    reason = workbook.missing_data("real_animface_markers")
    assert reason and "WCME_DATA_DIR" in reason and "\n" not in reason
    assert workbook.missing_data("fig04_vertex_counts") is None


def test_bad_metadata_is_a_clear_error(tmp_path):
    path = tmp_path / "bad.ipynb"
    path.write_text(json.dumps({"cells": [], "metadata": {"wcme": {"requires_data": "animface"}}}))
    with pytest.raises(ValueError, match="list of dataset names"):
        workbook.required_data(path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        workbook.required_data("no_such_notebook")


def test_figures_name_reruns_the_ledger_after_it():
    tasks = _tasks()
    assert [p.stem for p in tasks._select(["fig04_vertex_counts"])] == [
        "fig04_vertex_counts",
        "claims_ledger",
    ]
    assert [p.stem for p in tasks._select(["notebooks/fig04_vertex_counts.py"])][0] == "fig04_vertex_counts"
    assert [p.stem for p in tasks._select(["claims_ledger"])] == ["claims_ledger"]
    with pytest.raises(SystemExit, match="no notebook named fig99"):
        tasks._select(["fig99"])


def _record_calls(monkeypatch, tasks, failing=()):
    calls = []

    def call(*args, env=None):
        command = [str(a) for a in args[1:]]
        calls.append(command)
        return 1 if any(command[:3] == ["-m", "ruff", name] for name in failing) else 0

    monkeypatch.setattr(tasks, "_call", call)
    return calls


def _no_perturbed_pass(monkeypatch, tasks, tmp_path, code=0):
    """Stand in for the perturbed pass: a finished process of exit ``code`` over this tree."""
    started = []

    class Finished:
        terminated = False

        def wait(self):
            return code

        def terminate(self):
            Finished.terminated = True

    def start(full_precision):
        started.append(full_precision)
        log = tmp_path / "perturbed.log"
        log.write_text("1 passed\n")
        return tasks.PerturbedPass(Finished(), tasks.ROOT, log, log.open(), full_precision)

    monkeypatch.setattr(tasks, "_start_perturbed_pass", start)
    monkeypatch.setattr(tasks, "FULL_PRECISION", tmp_path / "full-precision")
    return started


def test_test_job_runs_ruff_lint_and_format_before_pytest(monkeypatch, tmp_path):
    tasks = _tasks()
    calls = _record_calls(monkeypatch, tasks)
    started = _no_perturbed_pass(monkeypatch, tasks, tmp_path)
    assert tasks.test() == 0
    assert calls[0] == ["-m", "ruff", "check", "."]
    assert calls[1] == ["-m", "ruff", "format", "--check", "."]
    assert calls[2][:3] == ["-m", "pytest", "tests"] and "notebooks" in calls[2]
    assert len(started) == 1


def test_an_interrupt_stops_the_perturbed_pass_too(monkeypatch, tmp_path):
    tasks = _tasks()
    processes = []

    def interrupted(*args, env=None):
        if "pytest" in args:
            raise KeyboardInterrupt
        return 0

    monkeypatch.setattr(tasks, "_call", interrupted)
    start = _no_perturbed_pass(monkeypatch, tasks, tmp_path)
    original = tasks._start_perturbed_pass

    def recording(full_precision):
        started = original(full_precision)
        processes.append(started.process)
        return started

    monkeypatch.setattr(tasks, "_start_perturbed_pass", recording)
    with pytest.raises(KeyboardInterrupt):
        tasks.test()
    assert len(start) == 1 and processes[0].terminated


def test_a_failing_perturbed_pass_fails_the_test_job(monkeypatch, tmp_path):
    tasks = _tasks()
    _record_calls(monkeypatch, tasks)
    _no_perturbed_pass(monkeypatch, tasks, tmp_path, code=1)
    assert tasks.test() == 1


@pytest.mark.parametrize("failing", ["check", "format"])
def test_a_failing_style_check_fails_the_test_job_before_pytest(monkeypatch, tmp_path, failing):
    tasks = _tasks()
    calls = _record_calls(monkeypatch, tasks, failing=(failing,))
    started = _no_perturbed_pass(monkeypatch, tasks, tmp_path)
    assert tasks.test() == 1
    assert not any("pytest" in command for command in calls)
    assert not started


def test_unit_job_is_pytest_alone(monkeypatch):
    tasks = _tasks()
    calls = _record_calls(monkeypatch, tasks)
    assert tasks.unit() == 0
    assert calls == [["-m", "pytest", "tests", "-q"]]
