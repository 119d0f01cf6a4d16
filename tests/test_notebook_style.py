"""Notebooks hold parameters, calls and prose; the computation lives in the package.

Four rules over every py:percent notebook source in ``notebooks/`` (a code cell is a
``# %%`` cell that is not ``[markdown]``), each tried on a bad example too:
no function or class defined in a cell, no long cell, a short median cell, no cell
copied between notebooks.
"""

from __future__ import annotations

import ast
import statistics
from pathlib import Path

import jupytext
import pytest

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
SOURCES = sorted(NOTEBOOKS.glob("*.py"))

#: Longest code cell allowed, in lines: past about a screenful a cell does more than one
#: step, and its steps belong in the package or in cells of their own.
MAX_CELL_LINES = 40
#: Largest median code-cell length over all notebooks, in lines: a notebook reads as small
#: steps with a sentence each (the models in the style notes have medians of 2-8 lines).
MAX_MEDIAN_CELL_LINES = 8
#: Shortest cell counted as copied when it appears word for word in two notebooks: one- and
#: two-line cells (an import, a ``print_versions()`` call) are the shared skeleton, not logic.
MIN_COPIED_CELL_LINES = 3
#: Names the opening cell of every notebook sets by design (imports, ``RANDOM_SEED``, ``rng``
#: and the plot style, in that order): a cell of only these is the skeleton, not a copy.
SKELETON_NAMES = ("RANDOM_SEED", "rng")
SKELETON_CALLS = ("plotting.use_style",)


def code_cells(text: str) -> list[str]:
    """The code cells' sources of one py:percent notebook text, in order."""
    notebook = jupytext.reads(text, fmt="py:percent")
    return [cell.source for cell in notebook.cells if cell.cell_type == "code"]


def cell_lines(source: str) -> int:
    """Length of a cell in lines (blank and comment lines included, trailing blanks not)."""
    return len(source.rstrip().splitlines())


def definitions(source: str) -> list[str]:
    """Names of the functions and classes a cell defines (lambdas are expressions, allowed)."""
    lines = [line for line in source.splitlines() if not line.lstrip().startswith(("%", "!"))]
    tree = ast.parse("\n".join(lines))
    kinds = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
    return [node.name for node in ast.walk(tree) if isinstance(node, kinds)]


def long_cells(cells: list[str], limit: int = MAX_CELL_LINES) -> list[tuple[int, int]]:
    """(code-cell index, length) of every cell longer than ``limit`` lines."""
    return [(i, cell_lines(c)) for i, c in enumerate(cells) if cell_lines(c) > limit]


def median_length(notebooks: dict[str, list[str]]) -> float:
    """Median code-cell length over all cells of all notebooks."""
    return statistics.median(cell_lines(c) for cells in notebooks.values() for c in cells)


def is_skeleton(source: str) -> bool:
    """Whether a cell holds only the notebook skeleton: imports, the seed, ``rng``, the style."""
    for statement in ast.parse(source).body:
        if isinstance(statement, (ast.Import, ast.ImportFrom)):
            continue
        if isinstance(statement, ast.Assign) and all(
            isinstance(t, ast.Name) and t.id in SKELETON_NAMES for t in statement.targets
        ):
            continue
        call = statement.value if isinstance(statement, ast.Expr) else None
        if isinstance(call, ast.Call) and ast.unparse(call.func) in SKELETON_CALLS:
            continue
        return False
    return True


def copied_cells(notebooks: dict[str, list[str]], min_lines: int = MIN_COPIED_CELL_LINES) -> list[list[str]]:
    """Groups of notebooks sharing an identical code cell of at least ``min_lines`` lines."""
    where: dict[str, set[str]] = {}
    for name, cells in notebooks.items():
        for cell in cells:
            text = "\n".join(line.rstrip() for line in cell.strip().splitlines())
            if cell_lines(text) >= min_lines and not is_skeleton(text):
                where.setdefault(text, set()).add(name)
    return [sorted(names) for names in where.values() if len(names) > 1]


@pytest.fixture(scope="module")
def notebooks() -> dict[str, list[str]]:
    if not SOURCES:
        pytest.skip("no notebook sources in notebooks/")
    return {path.stem: code_cells(path.read_text(encoding="utf-8")) for path in SOURCES}


# --- the rules on the workbook's notebooks ---------------------------------------------


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.stem)
def test_no_function_or_class_in_a_cell(path):
    found = {
        i: names
        for i, c in enumerate(code_cells(path.read_text(encoding="utf-8")))
        if (names := definitions(c))
    }
    assert not found, (
        f"{path.name} defines {found} (code-cell index: names) in its cells; "
        "move them into a module of the wcme package and call them from the notebook"
    )


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.stem)
def test_no_long_cell(path):
    found = long_cells(code_cells(path.read_text(encoding="utf-8")))
    assert not found, (
        f"{path.name} has code cells over {MAX_CELL_LINES} lines (index, lines): {found}; "
        "split them into one step per cell or move the work into the package"
    )


def test_median_cell_is_short(notebooks):
    median = median_length(notebooks)
    assert median <= MAX_MEDIAN_CELL_LINES, (
        f"the median code cell is {median} lines over all notebooks (at most {MAX_MEDIAN_CELL_LINES}); "
        "split long cells into steps, each with a sentence of markdown"
    )


def test_no_cell_copied_between_notebooks(notebooks):
    found = copied_cells(notebooks)
    assert not found, (
        f"these notebooks share an identical code cell: {found}; "
        "make it one package function that each notebook calls"
    )


# --- each rule can fail -------------------------------------------------------------------

BAD = """\
# %% [markdown]
# # A notebook with logic in it

# %%
def helper(x):
    return 2 * x


# %%
class Holder:
    pass

# %%
%matplotlib inline
value = helper(1)
"""


def test_a_defining_cell_is_found():
    cells = code_cells(BAD)
    assert [definitions(c) for c in cells] == [["helper"], ["Holder"], []]


def test_a_lambda_is_not_a_definition():
    assert definitions("table.to_string(float_format=lambda v: f'{v:.2g}')") == []


def test_a_long_cell_is_found():
    cells = ["x = 1\n" * (MAX_CELL_LINES + 1), "y = 2\n" * MAX_CELL_LINES]
    assert long_cells(cells) == [(0, MAX_CELL_LINES + 1)]


def test_a_long_median_is_found():
    notebooks = {"a": ["x = 1\n" * 9, "x = 1\n" * 9, "x"], "b": ["x = 1\n" * 10]}
    assert median_length(notebooks) == 9 > MAX_MEDIAN_CELL_LINES


def test_a_copied_cell_is_found():
    shared = "a = 1\nb = 2\nc = a + b\n"
    notebooks = {"one": [shared, "print(1)"], "two": ["x = 0", shared + "   \n"], "three": ["print(1)"]}
    assert copied_cells(notebooks) == [["one", "two"]]


def test_the_skeleton_cell_is_not_a_copy():
    skeleton = "\n".join(
        [
            "import numpy as np",
            "",
            "RANDOM_SEED = 5",
            "rng = np.random.default_rng(RANDOM_SEED)",
            "plotting.use_style()",
        ]
    )
    assert is_skeleton(skeleton)
    assert not is_skeleton(skeleton + "\npoints = rng.normal(size=3)")
    assert copied_cells({"one": [skeleton], "two": [skeleton]}) == []


def test_a_short_shared_cell_is_not_a_copy():
    notebooks = {"one": ["workbook.print_versions()"], "two": ["workbook.print_versions()"]}
    assert copied_cells(notebooks) == []
