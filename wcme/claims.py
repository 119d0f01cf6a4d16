"""The claims ledger: every checkable claim of the paper against what the notebooks measured.

Each :class:`Claim` names its source in the paper (figure, table or
section), the paper's value, the notebook whose recorded measurements
(:mod:`wcme.measurements`) it reads, a function of those measurements that
gives the measured value, and a :class:`Rule` that turns measured against
paper into a verdict, one of :data:`VERDICTS`. Nothing in the ledger is typed
by hand except the paper's side: the measured values come from
``figures/measurements/<notebook>.json`` and the verdicts from the rules.

Kinds (the ``kind`` column, :data:`KINDS`)
------------------------------------------
* ``paper`` - the paper's claim measured on the kind of data it used:
  the synthetic test model, or the generated talking face standing in for
  its capture (the generator knows the truth);
* ``stand-in`` - the same claim measured on other, real data (AnimFace
  markers, GRID speech): evidence about the method, not about the paper's
  own numbers.

The workbook's own goals beyond the paper are not claims of the paper; they
are declared the same way (a :class:`Claim` with ``kind="goal"``) in
:func:`default_goals` and written to ``figures/goals.csv`` with the same
columns. To add a goal, add a ``Claim(kind="goal", ...)`` to the list that
:func:`default_goals` (in :mod:`wcme.goal_data`) returns (or to a function it calls); ``source`` says
what the goal extends (e.g. ``"Beyond the paper (Sec. 2.1)"``) and ``paper``
states the goal (``"goal: ≤ 1.1x the oracle"``).

Verdicts (:data:`VERDICTS`, drawn in :data:`VERDICT_COLORS`)
------------------------------------------------------------
``holds``, ``partly``, ``differs``, and ``not resolved``: the measurement
cannot tell the claim from its alternative (a paired comparison that is not
significant at :data:`SIGNIFICANCE`, a level not distinguishable from the
level noise alone gives).

Rules (each prints itself in words, see :meth:`Rule.describe`):

* :class:`WithinFactor` - for a number the paper states: holds when the
  measured value is within a factor ``holds`` of it (either way), partly
  within a wider factor ``partly``, differs beyond;
* :class:`Threshold` - for a stated comparison ("fewer", "never down to",
  "below 0.3 mm"): holds when the measured value is on the right side of
  one limit, partly of a looser one, differs otherwise;
* :class:`SignTest` - "A is lower than B, C ..." over paired trials or
  seeds: holds only when A wins against every other significantly (two-sided
  sign test, p < :data:`SIGNIFICANCE` for each: an intersection-union test,
  which needs no correction for the number of comparisons), differs when
  one of them beats A significantly, not resolved otherwise;
* :class:`AboveNoise` - a level "is there": holds only when it lies above
  nearly all the levels the generator gives with noise alone (Monte-Carlo
  p < :data:`SIGNIFICANCE`), not resolved otherwise;
* :class:`PassesNeeded` - "n iterations are needed and suffice": holds when
  n leave a negligible gap and n - 1 do not, partly when fewer would do.

Where each part lives: the rules and :class:`Claim` in :mod:`wcme.claim_rules`,
the claims of the paper in :mod:`wcme.claim_data` (:func:`default_claims`), the
goals in :mod:`wcme.goal_data`; this module evaluates them, and every name of
the three is importable from here (``wcme.claims.PAPER_NUMBER``).

:func:`ledger` evaluates every claim (and names every missing notebook or
key at once), :func:`to_markdown` renders the table and its rules.
:data:`NOT_CLAIMS` names the recorded comparisons with the paper that are
deliberately not ledger rows, each with its reason; a test checks that every
recorded key that compares with the paper is either read by a row or named
there.

What a verdict rests on (two columns of the ledger)
---------------------------------------------------
A claim measured on generated data can say how its verdict depends on the
choices the paper leaves open and on the noise draw. Give the claim

* ``readings=lambda values: {label: measured, ...}``: the measured value
  under each plausible reading (e.g. ``"0.2 m, φ 0°, 20 mm"``); the column
  ``verdict_range`` then lists the verdicts the claim's rule gives them
  (all of them when there are at most :data:`LIST_READINGS`, else the
  counts and one example per verdict);
* ``per_seed=lambda values: [measured, ...]``: the measured value for every
  seed (noise draw) measured; ``stable_over_seeds`` is ``yes`` when the
  rule gives every seed the same verdict, else ``no``;
* ``data="real"`` for a claim measured on real recordings: both columns
  then read ``n/a (real data)``.

A generated-data claim without ``readings`` gets ``<verdict> (one reading
measured)``; without ``per_seed`` (or with a single seed),
``n/a (one seed measured)``. Both functions read the notebook's recorded
values, so a notebook adding a claim records its per-reading and per-seed
numbers (any JSON layout, e.g. ``per_seed={"key": [...]}``) and passes the
two lambdas; nothing else changes. Add the keys they read to ``keys`` so a
missing recording is named.
"""

from __future__ import annotations

import pandas as pd

# The rules, the claims and the goals are importable from here, as ``wcme.claims.<name>``.
from .claim_data import (
    AGAINST_FLOOR,
    AS_GOOD_AS,
    COMPARISON_KEY,
    COMPONENT_NAMES,
    COS2_LOWEST,
    FEWER,
    FIRST_K_BELOW,
    NOT_CLAIMS,
    PAPER_NUMBER,
    POWERS,
    REAL_CLIPS,
    ROTATION_AXES,
    SPEECH_NOTEBOOK,
    TABLE1,
    TABLE1_NOTEBOOK,
    TWO_PASSES,
    default_claims,
)
from .claim_rules import (
    COLUMNS,
    GOAL,
    KINDS,
    LIST_READINGS,
    REAL_DATA,
    SIGNIFICANCE,
    VERDICT_COLORS,
    VERDICTS,
    AboveNoise,
    AgainstFloor,
    Claim,
    MissingMeasurementError,
    PassesNeeded,
    Rule,
    SignTest,
    Threshold,
    WithinFactor,
    format_number,
    measured_key,
    measured_ratio,
    p_value_text,
    sign_test_p,
    sign_tests_text,
    wins_losses,
)
from .goal_data import (
    BELOW_OTHERS,
    BELOW_WCME,
    NEAR_ORACLE,
    NEAR_ORACLE_GRID,
    NO_WORSE,
    NO_WORSE_THAN_MEDIAPIPE,
    SEQUENCE_NOTEBOOK,
    SEQUENCE_REAL_NOTEBOOK,
    default_goals,
)


def _not_claim_reason(notebook: str, key: str) -> str | None:
    import re

    for notebook_pattern, key_pattern, reason in NOT_CLAIMS:
        if re.fullmatch(notebook_pattern, notebook) and re.fullmatch(key_pattern, key):
            return reason
    return None


def unaccounted_comparisons(measurements: dict, claims: list[Claim] | None = None) -> list[tuple[str, str]]:
    """Recorded keys that look like comparisons but are neither read by a row nor in NOT_CLAIMS.

    ``claims`` defaults to every claim and goal. The ledger's own record
    (``claims_ledger``) is left out.
    """
    import re

    claims = [*default_claims(), *default_goals()] if claims is None else claims
    read = {(claim.notebook, key) for claim in claims for key in claim.required_keys()}
    return [
        (notebook, key)
        for notebook, values in measurements.items()
        if notebook != "claims_ledger"
        for key in values
        if re.search(COMPARISON_KEY, key)
        and (notebook, key) not in read
        and _not_claim_reason(notebook, key) is None
    ]


# --- evaluation and output ----------------------------------------------------------------


def missing_measurements(measurements: dict, claims: list[Claim] | None = None) -> list[tuple[str, str]]:
    """The (notebook, key) pairs the claims need and ``measurements`` lacks, in claim order."""
    claims = default_claims() if claims is None else claims
    missing = []
    for claim in claims:
        values = measurements.get(claim.notebook)
        for key in claim.required_keys():
            if (values is None or key not in values) and (claim.notebook, key) not in missing:
                missing.append((claim.notebook, key))
    return missing


def ledger(measurements: dict, claims: list[Claim] | None = None) -> pd.DataFrame:
    """Evaluate every claim against the recorded measurements.

    Parameters
    ----------
    measurements : dict
        ``{notebook stem: {key: value}}``, as :func:`wcme.measurements.load` returns.
    claims : list of Claim, optional
        Default :func:`default_claims`.

    Returns
    -------
    pandas.DataFrame
        One row per claim with the columns :data:`COLUMNS` (numbers written
        to 3 significant digits), ``rule`` (the rule in words) and ``label``
        (a short name).

    Raises
    ------
    MissingMeasurementError
        Naming every notebook and key that is missing, and what to run.
    """
    claims = default_claims() if claims is None else claims
    missing = missing_measurements(measurements, claims)
    if missing:
        by_notebook: dict[str, list[str]] = {}
        for notebook, key in missing:
            by_notebook.setdefault(notebook, []).append(key)
        lines = []
        for notebook, keys in by_notebook.items():
            state = (
                f"nothing recorded: figures/measurements/{notebook}.json does not exist"
                if notebook not in measurements
                else "recorded, but without these keys"
            )
            lines.append(f"  - notebooks/{notebook}.ipynb ({state}): {', '.join(keys)}")
        raise MissingMeasurementError(
            f"the claims ledger needs {len(missing)} measurement(s) that no notebook has recorded "
            "yet:\n" + "\n".join(lines) + "\nRun those notebooks first (python3 tasks.py figures "
            "runs them all, this ledger last), or record the keys under these names."
        )
    rows = []
    for claim in claims:
        row = claim.evaluate(measurements[claim.notebook])
        row["rule"] = claim.rule.describe()
        row["label"] = claim.label or claim.source
        rows.append(row)
    return pd.DataFrame(rows, columns=[*COLUMNS, "rule", "label"])


def numeric_comparisons(measurements: dict, claims: list[Claim] | None = None) -> pd.DataFrame:
    """The claims with a number in the paper: label, paper, measured (numbers) and verdict.

    For a plot of measured over paper; raises like :func:`ledger` when a
    measurement is missing.
    """
    claims = default_claims() if claims is None else claims
    chosen = [c for c in claims if not isinstance(c.paper, str)]
    table = ledger(measurements, chosen)
    return pd.DataFrame(
        {
            "label": [c.label or c.source for c in chosen],
            "paper": [float(c.paper) for c in chosen],
            "measured": [c.measure(measurements[c.notebook]) for c in chosen],
            "verdict": list(table["verdict"]),
        }
    )


def verdict_counts(table: pd.DataFrame) -> pd.Series:
    """How many rows get each verdict, in the order of :data:`VERDICTS`."""
    return table["verdict"].value_counts().reindex(list(VERDICTS), fill_value=0)


def tally(table: pd.DataFrame) -> pd.DataFrame:
    """Verdict counts per kind: one row per kind present (``paper`` first), one column per verdict."""
    order = [k for k in (*KINDS, GOAL) if (table["kind"] == k).any()]
    counts = pd.crosstab(table["kind"], table["verdict"]).reindex(
        index=order, columns=list(VERDICTS), fill_value=0
    )
    counts.columns.name = None
    return counts.assign(total=counts.sum(axis=1))


#: How a kind is named in the tallies.
KIND_TEXT = {
    "paper": "claims of the paper on its kind of data",
    "stand-in": "claims of the paper on stand-in real data",
    GOAL: "goals of the workbook beyond the paper",
}


def tally_text(table: pd.DataFrame) -> str:
    """The per-kind tally in words, one sentence per kind, the paper's first."""
    sentences = []
    for kind, row in tally(table).iterrows():
        counts = ", ".join(f"{int(row[v])} {v}" for v in VERDICTS)
        sentences.append(f"{int(row['total'])} {KIND_TEXT[kind]}: {counts}.")
    return " ".join(sentences)


def goals(measurements: dict) -> pd.DataFrame:
    """:func:`ledger` of :func:`default_goals` (``figures/goals.csv``)."""
    return ledger(measurements, default_goals())


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def to_markdown(table: pd.DataFrame) -> str:
    """The ledger as a Markdown table, followed by the verdict rules it used.

    Each distinct rule gets a number (R1, R2 ...) in order of first use; the
    table's ``rule`` column refers to it and the section below states it.
    """
    if "rule" not in table.columns:
        raise ValueError("the table has no 'rule' column; pass the output of claims.ledger()")
    numbers: dict[str, str] = {}
    for text in table["rule"]:
        numbers.setdefault(text, f"R{len(numbers) + 1}")
    header = [
        "claim",
        "kind",
        "source",
        "paper",
        "measured",
        "verdict",
        "verdict range",
        "stable over seeds",
        "rule",
        "notebook",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for _, row in table.iterrows():
        cells = [
            row["claim"],
            row["kind"],
            row["source"],
            row["paper"],
            row["measured"],
            f"**{row['verdict']}**",
            row["verdict_range"],
            row["stable_over_seeds"],
            numbers[row["rule"]],
            f"`{row['notebook']}`",
        ]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    lines += [
        "",
        tally_text(table),
        "",
        "Verdict rules (computed from the measured numbers, never typed):",
        "",
    ]
    lines += [f"- **{number}**: {text}." for text, number in numbers.items()]
    lines += [
        "",
        "*verdict range*: the verdict of the same rule under each plausible reading of what "
        "the paper leaves open (model size, direction and size of the deformation; for Fig. 2 "
        "what its x axis is); *stable over seeds*: yes when every noise draw measured gets the "
        "same verdict; n/a (one seed measured) where the notebook measured one noise draw. "
        "Claims on real data have neither (n/a). *kind*: paper (the paper's claim on its kind of "
        "data: the synthetic model, or the generated talking face standing in for its capture), "
        "stand-in (the same claim on other, real data), goal (the workbook's own goals beyond the "
        f"paper). *not resolved*: the measurement cannot tell the claim from its alternative at "
        f"p < {format_number(SIGNIFICANCE)}.",
    ]
    return "\n".join(lines) + "\n"


__all__ = [
    "AGAINST_FLOOR",
    "AS_GOOD_AS",
    "AboveNoise",
    "AgainstFloor",
    "BELOW_OTHERS",
    "BELOW_WCME",
    "COLUMNS",
    "COMPARISON_KEY",
    "COMPONENT_NAMES",
    "COS2_LOWEST",
    "Claim",
    "FEWER",
    "FIRST_K_BELOW",
    "GOAL",
    "KINDS",
    "KIND_TEXT",
    "LIST_READINGS",
    "MissingMeasurementError",
    "NEAR_ORACLE",
    "NEAR_ORACLE_GRID",
    "NOT_CLAIMS",
    "NO_WORSE",
    "NO_WORSE_THAN_MEDIAPIPE",
    "PAPER_NUMBER",
    "POWERS",
    "PassesNeeded",
    "REAL_CLIPS",
    "REAL_DATA",
    "ROTATION_AXES",
    "Rule",
    "SEQUENCE_NOTEBOOK",
    "SEQUENCE_REAL_NOTEBOOK",
    "SIGNIFICANCE",
    "SPEECH_NOTEBOOK",
    "SignTest",
    "TABLE1",
    "TABLE1_NOTEBOOK",
    "TWO_PASSES",
    "Threshold",
    "VERDICTS",
    "VERDICT_COLORS",
    "WithinFactor",
    "default_claims",
    "default_goals",
    "format_number",
    "goals",
    "ledger",
    "measured_key",
    "measured_ratio",
    "missing_measurements",
    "numeric_comparisons",
    "p_value_text",
    "sign_test_p",
    "sign_tests_text",
    "tally",
    "tally_text",
    "to_markdown",
    "unaccounted_comparisons",
    "verdict_counts",
    "wins_losses",
]
