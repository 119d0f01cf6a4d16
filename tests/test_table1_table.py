"""Table 1 as an HTML table (wcme.table1.table1_html), from the Table 1 notebook's recorded measurements."""

from __future__ import annotations

import re

import pytest

from wcme import claims, measurements, table1


@pytest.fixture(scope="module")
def values():
    recorded = measurements.load()
    if "table1_synthetic_errors" not in recorded:
        pytest.skip("the Table 1 notebook has not recorded its measurements (run python3 tasks.py figures)")
    return recorded["table1_synthetic_errors"]


def test_every_number_of_ours_has_the_ledgers_verdict(values):
    verdicts = table1.table1_verdicts(values)
    entries = {f"{c}_{s}" for c in table1.COMPONENTS for s in ("mean", "max")}
    assert set(verdicts) == {(r, e) for r in ("default", "paper-consistent") for e in entries}
    rows = claims.ledger(measurements.load())
    table1_rows = rows[rows.notebook == claims.TABLE1_NOTEBOOK]
    assert sorted(verdicts.values()) == sorted(table1_rows.verdict[: len(verdicts)])


def test_the_table_has_the_papers_layout_and_our_numbers(values):
    text = table1.table1_html(values)
    cells = re.findall(r'<td [^>]*data-entry="(\w+)">(.*?)</td>', text)
    assert [entry for entry, _ in cells] == [
        f"{kind}_{axis}_{stat}" for kind in ("rot", "tran") for stat in ("mean", "max") for axis in "xyz"
    ]
    for entry, body in cells:
        shown = dict(
            re.findall(r'<span style="color:#555">([^<(]+?)(?: \([^)]*\))?</span><span>([^<]+)</span>', body)
        )
        assert set(shown) == {"paper", "default", "paper-consistent", "noise floor"}, body
        assert float(shown["paper"]) == pytest.approx(table1.paper_value(entry), rel=1e-3)
        chosen = values["readings"][values["paper_consistent_reading"]][entry]
        assert float(shown["paper-consistent"]) == pytest.approx(chosen, rel=5e-3)
        assert "no verdict" not in body


def test_an_unknown_verdict_is_named_and_greyed(values, monkeypatch):
    monkeypatch.setattr(table1, "table1_verdicts", lambda v: {("default", "rot_x_mean"): "not resolved"})
    text = table1.table1_html(values)
    assert "default (not resolved)" in text and table1.VERDICT_COLOURS["not resolved"] in text
    monkeypatch.setattr(table1, "table1_verdicts", lambda v: {("default", "rot_x_mean"): "unheard of"})
    assert table1.OTHER_VERDICT_COLOUR in table1.table1_html(values)


def test_missing_measurements_are_a_clear_error():
    with pytest.raises(KeyError, match="re-run table1_synthetic_errors"):
        table1.table1_html({"readings": {}})
