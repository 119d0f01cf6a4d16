"""Every notebook's closing "What we found" is rendered from recorded numbers, none typed by hand."""

import ast
import importlib
from pathlib import Path

import jupytext
import pytest

from wcme import measurements

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
SCRIPTS = sorted(NOTEBOOKS.glob("*.py"))
HEADING = "## What we found"


def _study_aliases(script: Path) -> dict[str, str]:
    """``{name used: study module}`` of the script's ``from wcme.studies import X as Y``."""
    return {
        alias.asname or alias.name: alias.name
        for node in ast.walk(ast.parse(script.read_text(encoding="utf-8")))
        if isinstance(node, ast.ImportFrom) and node.module == "wcme.studies"
        for alias in node.names
    }


def closing_template(script: Path) -> str:
    """The template of the ``measurements.findings`` call that follows the closing heading."""
    cells = jupytext.read(script).cells
    heading = [
        i
        for i, cell in enumerate(cells)
        if cell.cell_type == "markdown" and cell.source.strip().startswith(HEADING)
    ]
    assert heading, f"{script.name} has no '{HEADING}' section"
    index = heading[-1]
    assert cells[index].source.strip() == HEADING, (
        f"{script.name}: the closing heading cell must hold only '{HEADING}'; put the text into "
        "measurements.findings(stem, template) in the next code cell"
    )
    cell = cells[index + 1]
    assert cell.cell_type == "code", f"{script.name}: the closing heading must be followed by code"
    for node in ast.walk(ast.parse(cell.source)):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "findings"
        ):
            stem, template = node.args[:2]
            assert stem.value == script.stem, f"{script.name} renders the findings of {stem.value!r}"
            if isinstance(template, ast.Attribute):  # kept in a study module: <module>.<NAME>
                module = _study_aliases(script).get(template.value.id, template.value.id)
                return getattr(importlib.import_module(f"wcme.studies.{module}"), template.attr)
            return template.value
    raise AssertionError(f"{script.name}: the closing cell does not call measurements.findings")


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_closing_text_has_no_hand_typed_number(script):
    template = closing_template(script)
    assert measurements.hand_typed_numbers(template) == [], (
        f"{script.name}'s closing text types numbers by hand; record them and use format fields"
    )


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_notebooks_speak_of_their_own_criteria(script):
    assert "the issue" not in script.read_text(encoding="utf-8").lower()


def test_the_rule_catches_typed_numbers_and_allows_references():
    bad = "WCME's error is 0.23° against {paper:.3f}°, in 51 % of the trials (Fig. 2)."
    assert measurements.hand_typed_numbers(bad) == ["0.23", "51"]
    good = (
        "WCME's error is {ours:.2f}° (Fig. 5a, Figs. 5-7, Table 1, Sec. 2.1, section 2.2; "
        "3-D residuals, cos² and cos^4, rule R1, `fig05a_deformation_error`)."
    )
    assert measurements.hand_typed_numbers(good) == []
    assert measurements.hand_typed_numbers("at k = 8 eigenvectors") == ["8"]
    assert measurements.hand_typed_numbers("Table 1 has 12 rows") == ["12"]


def test_findings_fill_fields_from_the_recordings(tmp_path, monkeypatch):
    monkeypatch.setattr(measurements, "FOLDER", tmp_path)
    monkeypatch.delenv(measurements.FULL_PRECISION_ENV, raising=False)
    measurements.record("nb", error=0.1234, parts={"a": 2})
    assert measurements.findings("nb", "{error:.2f} and {parts[a]}", folder=tmp_path).data == "0.12 and 2"
    with pytest.raises(KeyError, match="has not recorded 'other'"):
        measurements.findings("nb", "{other}", folder=tmp_path)
