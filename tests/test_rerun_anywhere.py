"""Reruns on another machine: recorded precision, the perturbed pass and how it compares runs."""

from __future__ import annotations

import json
import platform
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from wcme import measurements, workbook

from conftest import load_tasks

ROOT = Path(__file__).resolve().parents[1]


def _tasks():
    return load_tasks()


def test_recorded_numbers_keep_the_supported_digits(tmp_path, monkeypatch):
    monkeypatch.setattr(measurements, "FOLDER", tmp_path / "rounded")
    monkeypatch.setenv(measurements.FULL_PRECISION_ENV, str(tmp_path / "full"))
    measurements.record("nb", ratio=0.123456789, nested={"a": [1.98765, 7]}, count=np.int64(1590), flag=True)
    rounded = json.loads((tmp_path / "rounded" / "nb.json").read_text())
    full = json.loads((tmp_path / "full" / "nb.json").read_text())
    assert measurements.SIGNIFICANT_DIGITS == 4
    assert rounded == {"count": 1590, "flag": True, "nested": {"a": [1.988, 7]}, "ratio": 0.1235}
    assert full == {"count": 1590, "flag": True, "nested": {"a": [1.98765, 7]}, "ratio": 0.123456789}


def test_without_the_variable_nothing_unrounded_is_written(tmp_path, monkeypatch):
    monkeypatch.setattr(measurements, "FOLDER", tmp_path / "rounded")
    monkeypatch.delenv(measurements.FULL_PRECISION_ENV, raising=False)
    measurements.record("nb", ratio=0.5)
    assert sorted(path.name for path in tmp_path.iterdir()) == ["rounded"]


def test_tasks_and_the_package_name_the_same_variable():
    assert _tasks().FULL_PRECISION_ENV == measurements.FULL_PRECISION_ENV


def test_rounded_rounds_tables_to_significant_digits_and_leaves_the_input():
    table = pd.DataFrame({"error": [17.4973, 0.000123456], "frames": [1590, 72000], "name": ["a", "b"]})
    shown = workbook.rounded(table, 3)
    assert shown["error"].tolist() == [17.5, 0.000123]
    assert shown["frames"].tolist() == [1590, 72000] and shown["name"].tolist() == ["a", "b"]
    assert table["error"].tolist() == [17.4973, 0.000123456]
    assert workbook.rounded({"x": [np.float64(2.34567)]}) == {"x": [2.346]}


def test_the_perturbed_environment_changes_kernel_threads_and_cpu_target():
    env = _tasks().perturbed_environment()
    assert env["NUMBA_NUM_THREADS"] == "1"
    assert env["NUMBA_CPU_NAME"] == "generic"
    if platform.machine().lower() in ("x86_64", "amd64"):
        assert env["OPENBLAS_CORETYPE"] == "Prescott"
        assert "X86_V3" in env["NPY_DISABLE_CPU_FEATURES"].split()


def _write(folder: Path, name: str, values: dict) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.json").write_text(json.dumps(values))


def test_movements_are_relative_largest_first_and_flag_changed_decisions(tmp_path):
    tasks = _tasks()
    _write(tmp_path / "a", "nb", {"x": 1.0, "y": {"w": 0.021617904}, "same": 3, "flag": True, "zero": 0.0})
    moved = {"x": 1.0 + 1e-14, "y": {"w": 0.021613983}, "same": 3, "flag": False, "zero": 0.0}
    _write(tmp_path / "b", "nb", moved)
    _write(tmp_path / "a", "only_here", {"x": 1.0})
    rows = tasks._movements(tmp_path / "a", tmp_path / "b")
    by_name = {name: change for change, _, name, _, _ in rows}
    assert by_name["nb > flag"] == float("inf")
    assert by_name["nb > y > w"] == pytest.approx(1.8e-4, rel=0.01)
    assert by_name["nb > x"] == pytest.approx(1e-14, rel=0.01)
    assert by_name["nb > same"] == 0.0 and by_name["nb > zero"] == 0.0
    assert [name for _, _, name, _, _ in rows[:2]] == ["nb > flag", "nb > y > w"]
    assert not any(name.startswith("only_here") for name in by_name)
    over = [name for change, limit, name, _, _ in rows if change > limit]
    assert over == ["nb > flag", "nb > y > w"]
    assert all(limit == tasks.MOVEMENT_LIMIT for _, limit, _, _, _ in rows)


def test_a_value_recorded_with_fewer_digits_may_move_further(tmp_path, monkeypatch):
    """A solver gap near round-off, recorded with 1 digit, may move by 1e-4 of itself, not 1e-7."""
    tasks = _tasks()
    monkeypatch.setattr(measurements, "FOLDER", tmp_path / "rounded")
    for side, gap in (("a", 9.28893e-10), ("b", 9.28909e-10)):
        monkeypatch.setenv(measurements.FULL_PRECISION_ENV, str(tmp_path / side))
        measurements.record("nb", significant={"gap": 1}, gap=gap, ratio=2.0)
    assert json.loads((tmp_path / "rounded" / "nb.json").read_text())["gap"] == 9e-10
    rows = {
        name: (change, limit)
        for change, limit, name, _, _ in tasks._movements(tmp_path / "a", tmp_path / "b")
    }
    change, limit = rows["nb > gap"]
    assert limit == pytest.approx(tasks.MOVEMENT_LIMIT * 1000) and 1e-5 < change < limit
    assert rows["nb > ratio"] == (0.0, tasks.MOVEMENT_LIMIT)
    assert tasks.SIGNIFICANT_KEY == measurements.SIGNIFICANT_KEY


@pytest.mark.parametrize(
    ("significant", "message"),
    [({"other": 2}, "not among the values"), ({"gap": 0}, "from 1 to 4"), ({"gap": 5}, "from 1 to 4")],
)
def test_bad_digit_overrides_are_named(tmp_path, monkeypatch, significant, message):
    monkeypatch.setattr(measurements, "FOLDER", tmp_path)
    with pytest.raises(ValueError, match=message):
        measurements.record("nb", significant=significant, gap=1e-9)


def test_recorded_differences_name_every_changed_value_and_verdict(tmp_path):
    tasks = _tasks()
    (tmp_path / "figures" / "measurements").mkdir(parents=True)
    _write(tmp_path / "figures" / "measurements", "nb", {"x": 0.1235, "d": {"k": 2}})
    (tmp_path / "figures" / "claims.csv").write_text("claim,verdict\nA,holds\nB,differs\n")
    saved = tasks._recorded(tmp_path)
    assert tasks._differences(saved, tasks._recorded(tmp_path)) == []
    _write(tmp_path / "figures" / "measurements", "nb", {"x": 0.1234, "d": {"k": 3}, "new": 1})
    (tmp_path / "figures" / "claims.csv").write_text("claim,verdict\nA,holds\nB,partly\n")
    lines = tasks._differences(saved, tasks._recorded(tmp_path))
    assert len(lines) == 4
    text = "\n".join(lines)
    assert "x: recorded 0.1235, recomputed 0.1234" in text and "k: recorded 2, recomputed 3" in text
    assert "new: new, 1" in text
    assert "figures/claims.csv verdicts > B: recorded 'differs', recomputed 'partly'" in text


def test_readme_states_the_rule_the_code_applies():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Checked outputs", 1)[1].split("\n## ", 1)[0]
    assert f"**{measurements.SIGNIFICANT_DIGITS} significant digits**" in section
    limit = section.split("by more than **", 1)[1].split("**", 1)[0]
    assert float(limit) == _tasks().MOVEMENT_LIMIT
    for name, value in _tasks().perturbed_environment().items():
        assert f"{name}={value}" in section or f'{name}="{value}"' in section, name
