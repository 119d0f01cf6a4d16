"""The claims ledger's summaries, checked against what the workbook has on record."""

from __future__ import annotations

import pandas as pd
import pytest

from wcme import claims, measurements, paths, workbook
from wcme.studies import ledger_summary


@pytest.fixture(scope="module")
def recorded():
    values = measurements.load()
    if "claims_ledger" not in values:
        pytest.skip("no recorded measurements in figures/measurements; run python3 tasks.py figures")
    return values


def test_headline_is_what_the_ledger_recorded(recorded):
    table, goals = claims.ledger(recorded), claims.goals(recorded)
    headline = ledger_summary.ledger_headline(table, goals, recorded)
    assert workbook.rounded(headline) == workbook.rounded(recorded["claims_ledger"])
    kinds = claims.tally(pd.concat([table, goals]))
    assert headline["n_paper"] == int(kinds.loc["paper", "total"])


def test_headline_counts_follow_the_table(recorded):
    table, goals = claims.ledger(recorded), claims.goals(recorded)
    flipped = table.copy()
    flipped.loc[flipped["kind"] == "paper", "verdict"] = "differs"
    headline = ledger_summary.ledger_headline(flipped, goals, recorded)
    assert headline["n_paper_differs"] == int((table["kind"] == "paper").sum())
    assert headline.get("n_paper_holds", 0) == 0


def test_in_brief_is_the_saved_summary(recorded):
    assert ledger_summary.in_brief(recorded) == (paths.FIGURES / "in_brief.md").read_text(encoding="utf-8")


def test_not_rerun_names_only_notebooks_that_cannot_run(recorded, monkeypatch):
    table = pd.DataFrame({"notebook": ["a", "b", "a"]})
    monkeypatch.setattr(workbook, "missing_data", lambda name: "get the data" if name == "b" else None)
    assert ledger_summary.not_rerun(table) == {"b": "get the data"}
