"""The notebooks' run order and data requirements (wcme.workbook), and how tasks.py picks notebooks."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from wcme import workbook

ROOT = Path(__file__).resolve().parents[1]


def _tasks():
    spec = importlib.util.spec_from_file_location("wcme_tasks", ROOT / "tasks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
