"""Each notebook's saved code is its paired py:percent script's code (jupytext pairing)."""

from pathlib import Path

import jupytext
import nbformat
import pytest

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
PAIRS = sorted(NOTEBOOKS.glob("*.ipynb"))


def code_cells(notebook):
    return [cell.source.strip() for cell in notebook.cells if cell.cell_type == "code"]


@pytest.mark.skipif(not PAIRS, reason="no notebooks yet")
@pytest.mark.parametrize("path", PAIRS, ids=lambda p: p.stem)
def test_notebook_matches_its_script(path):
    script = path.with_suffix(".py")
    assert script.exists(), f"{path.name} has no paired script {script.name}"
    saved = nbformat.read(path, as_version=4)
    assert code_cells(saved) == code_cells(jupytext.read(script)), (
        f"{path.name} is out of date with {script.name}; run python3 tasks.py figures"
    )
    unexecuted = [
        i
        for i, cell in enumerate(saved.cells)
        if cell.cell_type == "code" and cell.source.strip() and cell.execution_count is None
    ]
    assert not unexecuted, f"{path.name} has unexecuted cells {unexecuted}; run python3 tasks.py figures"
