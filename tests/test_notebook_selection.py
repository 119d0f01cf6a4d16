"""The notebooks' run order and data requirements (wcme.workbook), and how tasks.py picks notebooks."""

from __future__ import annotations

import json
import os
import subprocess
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


# --- tasks.py mutants: the modules of mutation.toml ----------------------------------------------


def test_a_dotted_module_name_is_a_module_of_a_package():
    tasks = _tasks()
    assert tasks.module_path("capture.c3d") == "wcme/capture/c3d.py"
    assert tasks.module_path("capture._types") == "wcme/capture/_types.py"
    assert tasks.module_path("stabilization") == "wcme/stabilization.py"


def test_every_configured_module_is_a_file_and_every_equivalent_names_one():
    import tomllib

    tasks = _tasks()
    config = tomllib.loads(tasks.MUTATION.read_text(encoding="utf-8"))
    modules = tasks._mutation_modules(config)
    assert {"capture.c3d", "capture.trc", "capture._dispatch", "stabilization", "sequence"} <= set(modules)
    assert "capture" not in modules  # the package's __init__ only re-exports
    for name, module in modules.items():
        assert (ROOT / tasks.module_path(name)).is_file(), name
        assert module["tests"] and all((ROOT / test).is_file() for test in module["tests"]), name
    assert {entry["module"] for entry in config["equivalent"]} <= set(modules)


def test_an_equivalent_entry_names_a_mutant_by_its_function_and_a_line_it_writes_or_deletes():
    marks = _tasks()._marks
    entry = {"function": "x_f", "lines": ["y = 2", "y = 3"], "reason": "r"}
    assert marks(entry, "x_f", ["y = 3"], ["y = 1"])
    assert not marks(entry, "x_g", ["y = 3"], ["y = 1"])  # another function's mutant
    assert not marks(entry, "x_f", ["y = 4"], ["y = 1"])
    assert not marks(entry, "x_f", [], ["y = 2"])  # a deletion of the line is another mutant
    assert marks({"function": "x_f", "line": "y = 2"}, "x_f", ["y = 2"])
    deleted = {"function": "x_f", "deleted": ["z = 1,"], "reason": "r"}
    assert marks(deleted, "x_f", [], ["z = 1,"])
    assert not marks(deleted, "x_f", ["z = 2,"], ["z = 1,"])  # the mutant also writes a line
    assert not marks(deleted, "x_f", [], ["w = 1,"])
    assert not marks(deleted, "x_g", [], ["z = 1,"])


def test_every_equivalent_entry_has_a_reason_and_a_line_to_match():
    import tomllib

    tasks = _tasks()
    for entry in tomllib.loads(tasks.MUTATION.read_text(encoding="utf-8"))["equivalent"]:
        assert entry.get("reason", "").strip(), entry
        matched = entry.get("lines") or entry.get("deleted") or [entry.get("line")]
        assert all(isinstance(line, str) and line.strip() for line in matched), entry


def test_an_unknown_module_is_an_error_listing_the_known_ones(monkeypatch):
    tasks = _tasks()
    ran = []
    monkeypatch.setattr(tasks, "_mutate_module", lambda *args: ran.append(args) or 0)
    known = r"no module capture\.xyz in mutation\.toml; choose from: .*capture\.c3d"
    with pytest.raises(SystemExit, match=known):
        tasks.mutants(["capture.xyz"])
    assert not ran


def test_no_module_named_runs_every_module_with_its_equivalents(monkeypatch):
    tasks = _tasks()
    ran = {}

    def record(name, module, equivalent, resume):
        assert resume is False
        ran[name] = equivalent
        return 0

    monkeypatch.setattr(tasks, "_mutate_module", record)
    assert tasks.mutants([]) == 0
    assert "capture.trc" in ran and "stabilization" in ran and "estimator" in ran
    assert ran["sequence"] and all(entry["module"] == "sequence" for entry in ran["sequence"])
    ran.clear()
    tasks.mutants(["capture.npy"])
    assert list(ran) == ["capture.npy"]
    ran.clear()
    tasks.mutants(["capture", "capture.npy"])  # a package stands for its modules, each run once
    assert list(ran)[0] == "capture._types" and "capture.c3d" in ran and "cli" not in ran
    assert sorted(ran) == sorted(name for name in ran if name.startswith("capture.")) and len(ran) == 9


def test_a_module_without_a_file_or_an_equivalent_without_a_module_is_a_clear_error(tmp_path, monkeypatch):
    tasks = _tasks()
    config = tmp_path / "mutation.toml"
    monkeypatch.setattr(tasks, "MUTATION", config)
    config.write_text('[modules.capture.xyz]\ntests = ["tests/test_capture.py"]\n', encoding="utf-8")
    with pytest.raises(SystemExit, match=r"capture\.xyz, but no such file \(wcme/capture/xyz\.py\)"):
        tasks.mutants([])
    config.write_text(
        '[modules.capture.c3d]\ntests = ["tests/test_capture.py"]\n'
        '[[equivalent]]\nmodule = "capture"\nfunction = "x_f"\nlines = ["x"]\nreason = "r"\n',
        encoding="utf-8",
    )
    stray = r"name module capture, which has no \[modules\.NAME\] entry; use one of: capture\.c3d"
    with pytest.raises(SystemExit, match=stray):
        tasks.mutants([])


def _tree(root: Path, source: str) -> None:
    for folder in ("wcme", "tests", "docs"):
        (root / folder).mkdir(parents=True, exist_ok=True)
    (root / "wcme" / "rule.py").write_text(source, encoding="utf-8")
    (root / "tests" / "test_rule.py").write_text("def test_x():\n    pass\n", encoding="utf-8")
    (root / "README.md").write_text("readme\n", encoding="utf-8")
    (root / "pyproject.toml").write_text("[project]\nname = 'x'\n", encoding="utf-8")


def _run_mutate(tasks, monkeypatch, tmp_path, resume):
    calls = []
    monkeypatch.setattr(tasks, "ROOT", tmp_path)
    monkeypatch.setattr(tasks.subprocess, "run", lambda args, **kw: calls.append(args))
    monkeypatch.setattr(tasks, "_mutation_report", lambda name, work, eq, seconds: 0)
    assert tasks._mutate_module("rule", {"tests": ["tests/test_rule.py"]}, [], resume) == 0
    return calls


def test_a_resumed_mutation_run_keeps_the_last_results_and_refreshes_the_tree(monkeypatch, tmp_path):
    tasks = _tasks()
    _tree(tmp_path, "A = 1\n")
    work = tmp_path / "build" / "mutants" / "rule"
    (work / "mutants").mkdir(parents=True)
    (work / "mutants" / "rule.py.meta").write_text("{}", encoding="utf-8")  # mutmut's results
    (work / "wcme").mkdir()
    (work / "wcme" / "gone.py").write_text("", encoding="utf-8")  # removed from the tree since
    calls = _run_mutate(tasks, monkeypatch, tmp_path, resume=True)
    assert (work / "mutants" / "rule.py.meta").is_file()  # the last run's results stand
    assert not (work / "wcme" / "gone.py").exists()  # the copy is the tree as it is now
    assert (work / "wcme" / "rule.py").read_text(encoding="utf-8") == "A = 1\n"
    source_time = (tmp_path / "wcme" / "rule.py").stat().st_mtime_ns
    assert (work / "wcme" / "rule.py").stat().st_mtime_ns == source_time
    assert calls and calls[-1][-2:] == ["--max-children", str(os.cpu_count() or 1)]
    _run_mutate(tasks, monkeypatch, tmp_path, resume=False)  # a fresh run starts from nothing
    assert not (work / "mutants").exists()


def test_an_interpreted_copy_keeps_the_source_time_so_a_resumed_run_sees_it_unchanged(monkeypatch, tmp_path):
    tasks = _tasks()
    _tree(tmp_path, "import numba\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return x\n")
    calls = []
    monkeypatch.setattr(tasks, "ROOT", tmp_path)
    monkeypatch.setattr(tasks.subprocess, "run", lambda args, **kw: calls.append(args))
    monkeypatch.setattr(tasks, "_mutation_report", lambda name, work, eq, seconds: 0)
    tasks._mutate_module("rule", {"tests": ["tests/test_rule.py"], "interpreted": True}, [])
    copy = tmp_path / "build" / "mutants" / "rule" / "wcme" / "rule.py"
    assert "@numba.njit" not in copy.read_text(encoding="utf-8")
    assert copy.stat().st_mtime_ns == (tmp_path / "wcme" / "rule.py").stat().st_mtime_ns


def test_resume_without_a_last_run_starts_afresh_and_an_unknown_option_is_refused(
    monkeypatch, tmp_path, capsys
):
    tasks = _tasks()
    ran = []
    with monkeypatch.context() as patch:
        patch.setattr(tasks, "_mutate_module", lambda *args: ran.append(args) or 0)
        with pytest.raises(SystemExit, match="unknown option --fresh; the one option is --resume"):
            tasks.mutants(["--fresh", "options"])
        assert not ran
        assert tasks.mutants(["--resume", "options"]) == 0
        assert [(args[0], args[-1]) for args in ran] == [("options", True)]
    _tree(tmp_path, "A = 1\n")
    calls = _run_mutate(tasks, monkeypatch, tmp_path, resume=True)
    assert "no earlier run of rule" in capsys.readouterr().out and calls


@pytest.mark.parametrize(
    "states, code",
    [
        (["killed", "killed"], 0),
        (["killed", "suspicious"], 0),  # a mutant that crashes its runner is no survivor
        (["killed", "not checked"], 1),  # a run that stopped is no score
        (["not checked", "not checked"], 1),  # nor one whose tests failed before any mutant ran
    ],
)
def test_a_mutation_report_fails_while_mutants_are_not_checked(monkeypatch, tmp_path, capsys, states, code):
    tasks = _tasks()
    monkeypatch.setattr(tasks, "ROOT", tmp_path)
    (tmp_path / "build" / "mutants").mkdir(parents=True)
    listed = "".join(f"    wcme.rule.x_f__mutmut_{i}: {state}\n" for i, state in enumerate(states, 1))
    monkeypatch.setattr(
        tasks.subprocess, "run", lambda args, **kw: subprocess.CompletedProcess(args, 0, stdout=listed)
    )
    assert tasks._mutation_report("rule", tmp_path, [], 1.0) == code
    report = (tmp_path / "build" / "mutants" / "rule.txt").read_text(encoding="utf-8")
    assert ("were not checked" in report) == bool(code)
    assert ("delete build/mutants/rule to start afresh" in capsys.readouterr().out) == bool(code)
