"""Checked notebook outputs print no more digits than a rerun on another machine keeps.

nbval compares what a ``# NBVAL_CHECK_OUTPUT`` cell printed, character by
character. A rerun on another CPU, BLAS kernel or thread count moves the
workbook's numbers in their last bits (by at most about 1e-10 of their value;
README, "Checked outputs"), so a checked number carries at most
:data:`wcme.measurements.SIGNIFICANT_DIGITS` significant digits, and the
perturbed pass of ``tasks.py test`` confirms that those digits do not move.
Whole numbers (counts, frame indices) are exact and are not limited.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from wcme.measurements import SIGNIFICANT_DIGITS

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

#: A number in printed text: a decimal point or an exponent makes it a float.
NUMBER = re.compile(r"(?<![\w.])[-+]?(?P<mantissa>\d+\.\d*|\.\d+|\d+)(?P<exponent>[eE][-+]?\d+)?(?![\w.])")


def significant_digits(mantissa: str, exponent: str | None) -> int:
    """Significant digits a printed float shows (trailing zeros of its fraction aside); 0 if whole."""
    if "." not in mantissa and not exponent:
        return 0
    if "." in mantissa:
        mantissa = mantissa.rstrip("0")
    return len(mantissa.replace(".", "").lstrip("0"))


def too_precise(text: str, limit: int = SIGNIFICANT_DIGITS) -> list[str]:
    """The printed floats in ``text`` with more than ``limit`` significant digits."""
    return [
        match.group(0)
        for match in NUMBER.finditer(text)
        if significant_digits(match.group("mantissa"), match.group("exponent")) > limit
    ]


def checked_outputs(path: Path) -> list[tuple[int, str]]:
    """``(cell index, printed text)`` of every checked cell of a saved notebook."""
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    found = []
    for index, cell in enumerate(cells):
        if cell["cell_type"] != "code" or "NBVAL_CHECK_OUTPUT" not in "".join(cell["source"]):
            continue
        text = []
        for output in cell.get("outputs", []):
            if "text" in output:
                text.append("".join(output["text"]))
            elif "text/plain" in output.get("data", {}):
                text.append("".join(output["data"]["text/plain"]))
        found.append((index, "\n".join(text)))
    return found


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("0.1234 12.34 1234.0 0.00001234", []),
        ("ratio 1.23456", ["1.23456"]),
        ("17.497 and 112.00 and 11.400", ["17.497"]),
        ("9.28889e-10 deg", ["9.28889e-10"]),
        ("1.235e-10 frames 72000 of 651 (fig05b)", []),
        ("-0.012345", ["-0.012345"]),
    ],
)
def test_the_rule_finds_numbers_with_too_many_digits(text, expected):
    assert too_precise(text) == expected


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.stem)
def test_checked_cells_print_at_most_the_supported_digits(path):
    offending = {index: too_precise(text) for index, text in checked_outputs(path)}
    offending = {index: numbers[:5] for index, numbers in offending.items() if numbers}
    assert not offending, (
        f"{path.name}: checked cells print more than {SIGNIFICANT_DIGITS} significant digits "
        f"(cell: numbers) {offending}; round them with wcme.workbook.rounded"
    )


def test_every_notebook_checks_some_output():
    unchecked = [path.stem for path in NOTEBOOKS if not checked_outputs(path)]
    assert not unchecked, f"notebooks without a # NBVAL_CHECK_OUTPUT cell: {unchecked}"
