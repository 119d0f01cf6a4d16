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
:func:`default_goals` returns (or to a function it calls); ``source`` says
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

import math
import string
from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

VERDICTS = ("holds", "partly", "differs", "not resolved")

#: The colour of each verdict in the ledger's figure (and for anyone drawing one).
VERDICT_COLORS = {
    "holds": "tab:green",
    "partly": "tab:orange",
    "differs": "tab:red",
    "not resolved": "tab:gray",
}

#: The kinds of ledger rows, in the order the tallies give them; goals are kept apart.
KINDS = ("paper", "stand-in")
GOAL = "goal"

#: The level of every significance test behind a verdict: "holds" needs p < SIGNIFICANCE.
SIGNIFICANCE = 0.05

#: Columns of figures/claims.csv (and figures/goals.csv).
COLUMNS = (
    "claim",
    "kind",
    "source",
    "paper",
    "measured",
    "verdict",
    "verdict_range",
    "stable_over_seeds",
    "notebook",
)

#: Up to this many readings, ``verdict_range`` names the verdict of each.
LIST_READINGS = 4

#: What the two columns say for claims measured on real data.
REAL_DATA = "n/a (real data)"


class MissingMeasurementError(LookupError):
    """A claim needs a measurement that no notebook has recorded (yet)."""


def format_number(value: object, digits: int = 3) -> str:
    """A number to ``digits`` significant digits, without trailing noise (``0.012``, ``1.5e-05``)."""
    if value is None:
        return "none"
    if isinstance(value, (bool, str)):
        return str(value)
    value = float(value)
    if not math.isfinite(value):
        return str(value)
    if value == 0:
        return "0"
    return f"{value:.{digits}g}"


def _check_number(value, what):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{what} must be a number; got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Rule:
    """How a verdict is decided from the measured value (and the paper's value)."""

    def verdict(self, measured, paper) -> str:  # pragma: no cover - interface
        raise NotImplementedError

    def describe(self) -> str:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(frozen=True)
class WithinFactor(Rule):
    """Measured against a number the paper gives, as a ratio either way.

    ``factor = max(measured / paper, paper / measured)`` (both positive):
    holds when ``factor <= holds``, partly when ``factor <= partly``, differs
    otherwise (and when the measured value is missing or not positive).
    """

    holds: float = 1.25
    partly: float = math.sqrt(10.0)

    def __post_init__(self):
        if not 1 <= self.holds <= self.partly:
            raise ValueError(f"need 1 <= holds <= partly; got holds={self.holds}, partly={self.partly}")

    def verdict(self, measured, paper) -> str:
        paper = _check_number(paper, "the paper's value of a WithinFactor claim")
        if paper <= 0:
            raise ValueError(f"the paper's value {paper!r} must be positive to compare ratios")
        if measured is None:
            return "differs"
        measured = _check_number(measured, "the measured value")
        if not measured > 0:
            return "differs"
        # the limits are inclusive, with room for round-off (0.012 / 0.0096 is 1.25 + 2e-16)
        factor = max(measured / paper, paper / measured) * (1 - 1e-12)
        if factor <= self.holds:
            return "holds"
        return "partly" if factor <= self.partly else "differs"

    def describe(self) -> str:
        wide = (
            "√10 ≈ 3.16, the same order of magnitude"
            if math.isclose(self.partly, math.sqrt(10))
            else format_number(self.partly)
        )
        return (
            f"holds if the measured value is within a factor {format_number(self.holds)} of the "
            f"paper's (either way), partly if within a factor {wide}, differs otherwise"
        )


@dataclass(frozen=True)
class Threshold(Rule):
    """A stated comparison of the measured value with fixed limits.

    ``direction="below"``: holds when ``measured <= holds`` (``<`` when
    ``strict``), partly when ``measured <= partly``, differs otherwise.
    ``direction="above"``: the same with ``>=`` (``>``). A missing (None)
    measured value differs. ``meaning`` says in words what is compared.
    """

    direction: str
    holds: float
    partly: float
    meaning: str
    strict: bool = False

    def __post_init__(self):
        if self.direction not in ("below", "above"):
            raise ValueError(f"direction={self.direction!r} must be 'below' or 'above'")
        looser = self.partly >= self.holds if self.direction == "below" else self.partly <= self.holds
        if not looser:
            raise ValueError(
                f"the partly limit {self.partly} must be looser than the holds limit "
                f"{self.holds} for direction={self.direction!r}"
            )

    def _passes(self, measured, limit):
        if self.direction == "below":
            return measured < limit if self.strict else measured <= limit
        return measured > limit if self.strict else measured >= limit

    def verdict(self, measured, paper=None) -> str:
        if measured is None:
            return "differs"
        measured = _check_number(measured, "the measured value")
        if self._passes(measured, self.holds):
            return "holds"
        return "partly" if self._passes(measured, self.partly) else "differs"

    def describe(self) -> str:
        sign = {("below", False): "≤", ("below", True): "<", ("above", False): "≥", ("above", True): ">"}[
            (self.direction, self.strict)
        ]
        partly = f", partly if {sign} {format_number(self.partly)}" if self.partly != self.holds else ""
        return f"{self.meaning}: holds if {sign} {format_number(self.holds)}{partly}, differs otherwise"


def sign_test_p(wins: int, losses: int) -> float:
    """Two-sided sign test of ``wins`` against ``losses`` (ties left out): 1 when both are 0."""
    from scipy.stats import binomtest

    wins, losses = int(wins), int(losses)
    if wins < 0 or losses < 0:
        raise ValueError(f"wins={wins} and losses={losses} must be counts (0 or more)")
    return float(binomtest(wins, wins + losses).pvalue) if wins + losses else 1.0


def wins_losses(first, second, *, rtol: float = 1e-9) -> tuple[int, int]:
    """How often ``first`` is lower than ``second`` and how often higher, pairs within ``rtol`` tied.

    ``first`` and ``second`` are paired values (the same trials or seeds, in
    the same order), e.g. the errors of two methods.
    """
    first, second = list(first), list(second)
    if len(first) != len(second):
        raise ValueError(f"paired values need the same length; got {len(first)} and {len(second)}")
    wins = losses = 0
    for a, b in zip(first, second):
        if math.isclose(a, b, rel_tol=rtol, abs_tol=0.0):
            continue
        wins += a < b
        losses += a > b
    return wins, losses


@dataclass(frozen=True)
class SignTest(Rule):
    """ "A is lower than every other" over paired trials or seeds, decided by sign tests.

    The measured value is ``{other: (wins, losses)}``: A's wins and losses
    against each other on the untied pairs (see :func:`wins_losses`). Holds
    when A wins more often than it loses against every other, each with a
    two-sided sign test p < ``alpha`` (an intersection-union test: the
    claim needs all of them, so no correction for their number is needed);
    differs when some other beats A with p < ``alpha``; not resolved
    otherwise (including when no pair is untied).
    """

    meaning: str
    alpha: float = SIGNIFICANCE

    def __post_init__(self):
        if not 0 < self.alpha < 1:
            raise ValueError(f"alpha={self.alpha} must be between 0 and 1")

    def verdict(self, measured, paper=None) -> str:
        if not measured:
            return "not resolved"
        tests = {other: (int(w), int(v), sign_test_p(w, v)) for other, (w, v) in dict(measured).items()}
        if all(w > v and p < self.alpha for w, v, p in tests.values()):
            return "holds"
        if any(v > w and p < self.alpha for w, v, p in tests.values()):
            return "differs"
        return "not resolved"

    def describe(self) -> str:
        return (
            f"{self.meaning}: holds if it wins against every other with a two-sided sign test "
            f"p < {format_number(self.alpha)} each, differs if another beats it with p < "
            f"{format_number(self.alpha)}, not resolved otherwise"
        )


def sign_tests_text(measured: dict) -> str:
    """A :class:`SignTest`'s comparisons in words: ``136-110 vs cos⁴ (p = 0.11); ...``."""
    return "; ".join(
        f"{int(w)}-{int(v)} vs {other} ({_p_text(sign_test_p(w, v))})" for other, (w, v) in measured.items()
    )


def _p_text(p: float) -> str:
    return "p < 0.0001" if p < 1e-4 else f"p = {format_number(p, 2)}"


@dataclass(frozen=True)
class AboveNoise(Rule):
    """A level that "is there": distinguishable from the levels noise alone gives.

    The measured value is ``(level, noise_levels)``: the level measured and
    the same level measured on independent draws of the generator with
    noise alone (no deformation). Monte-Carlo p = (1 + draws at or above
    the level) / (1 + draws). Holds when p < ``alpha`` and the level is at
    least ``minimum``; differs when p < ``alpha`` but the level is below
    ``minimum``; not resolved when p >= ``alpha`` (the level could be noise).
    """

    meaning: str
    alpha: float = SIGNIFICANCE
    minimum: float = 0.0

    def __post_init__(self):
        if not 0 < self.alpha < 1:
            raise ValueError(f"alpha={self.alpha} must be between 0 and 1")

    @staticmethod
    def p_value(level, noise_levels) -> float:
        noise_levels = [float(x) for x in noise_levels]
        if not noise_levels:
            raise ValueError("AboveNoise needs at least one noise-only level to compare with")
        return (1 + sum(x >= float(level) for x in noise_levels)) / (1 + len(noise_levels))

    def verdict(self, measured, paper=None) -> str:
        if measured is None:
            return "not resolved"
        level, noise_levels = measured
        if self.p_value(level, noise_levels) >= self.alpha:
            return "not resolved"
        return "holds" if float(level) >= self.minimum else "differs"

    def describe(self) -> str:
        minimum = f" and at least {format_number(self.minimum)}" if self.minimum else ""
        return (
            f"{self.meaning}: holds if above the noise-only levels of the generator (Monte-Carlo "
            f"p < {format_number(self.alpha)}){minimum}, not resolved if not distinguishable from them"
        )


@dataclass(frozen=True)
class PassesNeeded(Rule):
    """ "``passes`` iterations are needed and suffice", from the gap each number of passes leaves.

    The measured value is ``{passes: gap}`` (the gap to the converged answer,
    relative to the error it would change). Holds when ``gap[passes] <=
    negligible`` and ``gap[passes - 1] > negligible``; partly when fewer
    passes are already negligible (they suffice, but are not needed);
    differs when ``gap[passes]`` is not negligible.
    """

    passes: int
    negligible: float
    meaning: str

    def verdict(self, measured, paper=None) -> str:
        gaps = {int(k): float(v) for k, v in dict(measured).items()}
        if self.passes not in gaps or self.passes - 1 not in gaps:
            raise ValueError(
                f"PassesNeeded needs the gaps at {self.passes - 1} and {self.passes} passes; "
                f"got {sorted(gaps)}"
            )
        if gaps[self.passes] > self.negligible:
            return "differs"
        return "holds" if gaps[self.passes - 1] > self.negligible else "partly"

    def describe(self) -> str:
        n = self.passes
        return (
            f"{self.meaning}: holds if {n} passes leave at most {format_number(self.negligible)} and "
            f"{n - 1} leave more, partly if {n - 1} already leave at most that, differs if {n} leave more"
        )


def _fields(template: str) -> list[str]:
    return [name for _, name, _, _ in string.Formatter().parse(template) if name]


@dataclass(frozen=True)
class Claim:
    """One checkable claim of the paper.

    Attributes
    ----------
    claim : str
        The claim in our words; ``{key}`` placeholders are filled from the
        notebook's measurements (e.g. the model size Table 1 was run with).
    source : str
        Where the paper makes it ("Table 1", "Fig. 7", "Sec. 2.1").
    paper : float or str
        The paper's value: a number the rule compares with, or words.
    notebook : str
        Stem of the notebook whose measurements are read.
    keys : tuple of str
        The measurement keys ``measure`` reads (checked before measuring).
    measure : callable
        ``measure(values) -> number or None``, ``values`` the notebook's dict.
    rule : Rule
    show : callable, optional
        ``show(values) -> str``: how the measured value is written in the
        ledger; by default the number to 3 significant digits.
    label : str, optional
        A short name for plots (default: the source).
    readings : callable, optional
        ``readings(values) -> {label: measured}``, the measured value under
        each plausible reading (see the module's docstring).
    per_seed : callable, optional
        ``per_seed(values) -> [measured, ...]``, one value per seed measured.
    data : {"generated", "real"}
        What the claim was measured on.
    kind : {"paper", "stand-in", "goal"}, optional
        Default: ``paper`` on generated data, ``stand-in`` on real data (see
        the module's docstring); ``goal`` for the workbook's own goals
        (:func:`default_goals`).
    """

    claim: str
    source: str
    paper: float | str
    notebook: str
    keys: tuple
    measure: Callable
    rule: Rule
    show: Callable | None = None
    label: str | None = None
    readings: Callable | None = None
    per_seed: Callable | None = None
    data: str = "generated"
    kind: str | None = None

    def __post_init__(self):
        if self.data not in ("generated", "real"):
            raise ValueError(f"data={self.data!r} must be 'generated' or 'real'")
        if self.kind is None:
            object.__setattr__(self, "kind", "stand-in" if self.data == "real" else "paper")
        if self.kind not in (*KINDS, GOAL):
            raise ValueError(f"kind={self.kind!r} must be one of {', '.join((*KINDS, GOAL))}")
        if self.kind == "paper" and self.data == "real":
            raise ValueError("a claim measured on real data is a 'stand-in' (or a 'goal'), not 'paper'")
        if self.data == "real" and (self.readings or self.per_seed):
            raise ValueError("a claim on real data has no readings or seeds to vary; leave them out")

    def _paper_number(self):
        return None if isinstance(self.paper, str) else self.paper

    def verdict_range(self, values: dict) -> str:
        """The verdicts under every reading the claim was measured at, in words."""
        if self.data == "real":
            return REAL_DATA
        if self.readings is None:
            return f"{self.rule.verdict(self.measure(values), self._paper_number())} (one reading measured)"
        verdicts = {
            label: self.rule.verdict(value, self._paper_number())
            for label, value in self.readings(values).items()
        }
        if not verdicts:
            raise ValueError(f"claim {self.claim!r}: its readings gave no values")
        if len(verdicts) <= LIST_READINGS:
            return "; ".join(f"{verdict} at {label}" for label, verdict in verdicts.items())
        counts = [(v, sum(1 for x in verdicts.values() if x == v)) for v in VERDICTS]
        summary = ", ".join(f"{v} in {n}" for v, n in counts if n) + f" of {len(verdicts)} readings"
        examples = [
            f"{v} at {next(label for label, x in verdicts.items() if x == v)}" for v, n in counts if n
        ]
        return f"{summary} (e.g. {'; '.join(examples)})"

    def stable_over_seeds(self, values: dict) -> str:
        """``yes`` when every seed measured gets the same verdict, ``no`` otherwise."""
        if self.data == "real":
            return REAL_DATA
        seeds = list(self.per_seed(values)) if self.per_seed is not None else []
        if len(seeds) < 2:
            return "n/a (one seed measured)"
        verdicts = {self.rule.verdict(value, self._paper_number()) for value in seeds}
        return "yes" if len(verdicts) == 1 else "no"

    def required_keys(self) -> tuple:
        """Every key this claim reads, including those of the claim text."""
        return tuple(dict.fromkeys((*self.keys, *_fields(self.claim))))

    def evaluate(self, values: dict) -> dict:
        """The ledger row of this claim from the notebook's measurements ``values``."""
        measured = self.measure(values)
        return {
            "claim": self.claim.format_map(values),
            "kind": self.kind,
            "source": self.source,
            "paper": self.paper if isinstance(self.paper, str) else format_number(self.paper),
            "measured": self.show(values) if self.show else format_number(measured),
            "verdict": self.rule.verdict(measured, self._paper_number()),
            "verdict_range": self.verdict_range(values),
            "stable_over_seeds": self.stable_over_seeds(values),
            "notebook": self.notebook,
        }


# --- the claims ---------------------------------------------------------------------------

#: A number the paper states: within 25 % holds, within the same order of magnitude partly.
PAPER_NUMBER = WithinFactor(holds=1.25, partly=math.sqrt(10.0))

#: "About as good as": our error at most 25 % above the other's holds, at most twice partly.
AS_GOOD_AS = Threshold("below", 1.25, 2.0, "ratio of WCME's error to the other method's")

#: "Fewer": the ratio at most 0.99 (at least 1 % fewer) holds, below 1 partly.
FEWER = Threshold("below", 0.99, 1.0, "ratio of vertex counts (deformed or peak / rest or pause)")

#: "Below 0.3 mm from 8 eigenvectors on": by 8 holds, by twice as many partly.
FIRST_K_BELOW = Threshold("below", 8, 16, "fewest eigenvectors below 0.3 mm")


@dataclass(frozen=True)
class AgainstFloor(Rule):
    """A value against a floor measured on several noise draws: which side of it the value is on.

    The measured value is ``(value, floors)``. Holds when the value is above
    the floor of every draw, differs when below every one, not resolved when
    the draws disagree (the value is within the floor's spread).
    """

    meaning: str

    def verdict(self, measured, paper=None) -> str:
        value, floors = measured
        floors = [float(f) for f in floors]
        if not floors:
            raise ValueError("AgainstFloor needs the floor of at least one noise draw")
        if all(float(value) > f for f in floors):
            return "holds"
        if all(float(value) < f for f in floors):
            return "differs"
        return "not resolved"

    def describe(self) -> str:
        return (
            f"{self.meaning}: holds if above the floor of every noise draw, differs if below every "
            "one, not resolved if between them"
        )


#: The paper's value against a noise floor measured per noise draw.
AGAINST_FLOOR = AgainstFloor("the paper's value against the noise floor")

TABLE1_NOTEBOOK = "table1_synthetic_errors"
#: Table 1 of the paper: (column key, label, mean, max).
TABLE1 = (
    ("rot_x_deg", "rot x [deg]", 0.012, 0.053),
    ("rot_y_deg", "rot y [deg]", 0.013, 0.065),
    ("rot_z_deg", "rot z [deg]", 0.009, 0.042),
    ("tran_x_m", "tran x [m]", 0.00006, 0.00025),
    ("tran_y_m", "tran y [m]", 0.00006, 0.00031),
    ("tran_z_m", "tran z [m]", 0.00007, 0.00032),
)
ROTATION_AXES = ("rot_x_deg", "rot_y_deg", "rot_z_deg")
REAL_CLIPS = ("jaw", "cheeks", "eyebrows")
POWERS = (1, 2, 4, 8)


def _key(name):
    return lambda values: values[name]


def _ratio(top, bottom):
    return lambda values: values[top] / values[bottom]


COMPONENT_NAMES = ("rot_x", "rot_y", "rot_z", "tran_x", "tran_y", "tran_z")


def _table1_readings(entry):
    """``readings`` of a Table 1 claim: WCME's value of ``entry`` under every recorded reading."""
    return lambda values: {
        label: row[entry] for label, row in values["readings"].items() if label != "noise floor"
    }


def _table1_claims():
    claims = []
    for stat, position, word in (("mean", 2, "mean"), ("max", 3, "maximum")):
        for entry, name in zip(TABLE1, COMPONENT_NAMES):
            column, label = entry[0], entry[1]
            key = f"wcme_{stat}_{column}"
            claims.append(
                Claim(
                    claim=(
                        f"Synthetic test, default reading, WCME's {word} absolute error of {label} "
                        "(our model is {model_width_m:g} × {model_height_m:g} m, handle offsets "
                        "{default_offset_direction_deg:.0f}° from the model's normal; the paper "
                        "gives neither, and rotation errors scale with 1/size)"
                    ),
                    source="Table 1",
                    paper=entry[position],
                    notebook=TABLE1_NOTEBOOK,
                    keys=(key, "per_seed", "readings"),
                    measure=_key(key),
                    rule=PAPER_NUMBER,
                    label=f"Table 1, {stat} {label}",
                    readings=_table1_readings(f"{name}_{stat}"),
                    per_seed=lambda v, key=key: v["per_seed"][key],
                )
            )
    for stat, position, word in (("mean", 2, "mean"), ("max", 3, "maximum")):
        for entry, name in zip(TABLE1, COMPONENT_NAMES):
            label, field = entry[1], f"{name}_{stat}"
            chose = stat == "mean" and name.startswith("rot")
            claims.append(
                Claim(
                    claim=(
                        "Synthetic test, paper-consistent reading ({paper_consistent_reading}, chosen "
                        "as the closest to the paper's {paper_consistent_choice_entries} on the first "
                        "{paper_consistent_choice_seeds} noise draw(s)), judged on the "
                        f"{{paper_consistent_held_out_seeds}} held-out draws: WCME's {word} absolute "
                        f"error of {label}"
                        + (
                            " (this entry chose the reading: it agrees partly by construction)"
                            if chose
                            else ""
                        )
                    ),
                    source="Table 1",
                    paper=entry[position],
                    notebook=TABLE1_NOTEBOOK,
                    keys=(
                        "readings",
                        "paper_consistent_reading",
                        "paper_consistent_held_out",
                        "paper_consistent_held_out_per_seed",
                    ),
                    measure=lambda v, f=field: v["paper_consistent_held_out"][f"wcme_{f}"],
                    rule=PAPER_NUMBER,
                    label=f"Table 1 (paper-consistent, held out), {stat} {label}",
                    readings=_table1_readings(field),
                    per_seed=lambda v, f=field: v["paper_consistent_held_out_per_seed"][f"wcme_{f}"],
                )
            )
    for name, entry in zip(COMPONENT_NAMES, TABLE1):
        label, unit = entry[1].split(" [")[0], entry[1].split("[")[1].rstrip("]")
        unit_text = "°" if unit == "deg" else " m"
        claims.append(
            Claim(
                claim=(
                    f"Table 1's mean {label} error can be reached on a face-sized model "
                    "({model_width_m:g} m): the paper's value against the noise floor of each noise "
                    "draw (least squares on all points of the undeformed sequence, which no "
                    "estimator beats on average)"
                ),
                source="Table 1",
                paper="above the floor (implied by a face model)",
                notebook=TABLE1_NOTEBOOK,
                keys=(f"paper_mean_{name}", f"noise_floor_mean_{name}", "noise_floor_per_seed"),
                measure=lambda v, n=name: (v[f"paper_mean_{n}"], v["noise_floor_per_seed"][f"{n}_mean"]),
                rule=AGAINST_FLOOR,
                per_seed=lambda v, n=name: [
                    (v[f"paper_mean_{n}"], [floor]) for floor in v["noise_floor_per_seed"][f"{n}_mean"]
                ],
                label=f"Table 1, {label} against the face-sized noise floor",
                show=lambda v, n=name, u=unit_text: (
                    f"{format_number(v[f'paper_mean_{n}'] / v[f'noise_floor_mean_{n}'])} "
                    f"({format_number(v[f'paper_mean_{n}'])}{u} / mean floor "
                    f"{format_number(v[f'noise_floor_mean_{n}'])}{u}; per draw "
                    + ", ".join(format_number(f) for f in v["noise_floor_per_seed"][f"{n}_mean"])
                    + ")"
                ),
            )
        )
    return claims


def _mean_wcme_rotation_error(values):
    return sum(values[f"wcme_mean_{axis}"] for axis in ROTATION_AXES) / len(ROTATION_AXES)


def _gauss_newton_measure(values):
    error = _mean_wcme_rotation_error(values)
    return {int(k): gap / error for k, gap in values["gauss_newton_gap_deg"].items()}


#: "Two passes are sufficient": a gap is negligible at 1 % of the error it would change.
TWO_PASSES = PassesNeeded(2, 0.01, "the solver's rotation gap / WCME's mean rotation error")


def _gauss_newton_show(values):
    gaps = values["gauss_newton_gap_deg"]
    passes = ", ".join(
        f"{k} pass{'es' if k != '1' else ''}: {format_number(gaps[k])}°" for k in sorted(gaps, key=int)
    )
    ratios = sorted(_gauss_newton_measure(values).items())
    return (
        "gap / error "
        + ", ".join(f"{format_number(r, 2)} after {k}" for k, r in ratios)
        + f" pass(es) (max gap to closed form {passes}; "
        f"WCME's mean error {format_number(_mean_wcme_rotation_error(values))}°)"
    )


def _oracle_ratio(values):
    wcme = sum(values[f"wcme_mean_{axis}"] for axis in ROTATION_AXES)
    return wcme / sum(values[f"oracle_mean_{axis}"] for axis in ROTATION_AXES)


#: "cos² lowest", decided on paired trials: a sign test against every other power.
COS2_LOWEST = SignTest("cos² against every other power on paired trials")

_POWER_NAMES = {1: "cos", 2: "cos²", 4: "cos⁴", 8: "cos⁸"}


def _powers(pairs, powers=(1, 4, 8)):
    """``{"1": [wins, losses], ...}`` as recorded, keyed by the powers' names."""
    return {_POWER_NAMES[p]: tuple(pairs[str(p)]) for p in powers}


def _power_pairs_3d(values):
    errors = {p: values[f"wcme_rot_error_power{p}_per_seed_deg"] for p in POWERS}
    return {_POWER_NAMES[p]: wins_losses(errors[2], errors[p]) for p in POWERS if p != 2}


def _fig2_readings(values):
    return {
        "the iteration axis (loop's end)": _powers(values["end_wins_losses_cos2"]),
        "the offset axis (one re-weighting)": _powers(values["offset_wins_losses_cos2"]),
    }


def _forehead_show(values):
    p = AboveNoise.p_value(values["forehead_level"], values["noise_only_forehead_levels"])
    return (
        f"{values['forehead_level']:.4f} (noise alone: mean {values['noise_only_forehead_level']:.4f}, "
        f"at most {values['noise_only_forehead_level_max']:.4f}; {_p_text(p)})"
    )


def _first_k_show(values):
    k = values["first_k_below_0p3mm"]
    return "never" if k is None else f"k = {k}"


def _real_capture_claims():
    claims = []
    notebook = "real_animface_markers"
    for clip in REAL_CLIPS:
        angle = f"{clip}_median_angle_to_skull_deg"
        claims.append(
            Claim(
                label=f"Real {clip}: angle to skull-marker fit [deg]",
                claim=(
                    f"Real capture, {clip} clip: WCME's head rotation agrees with a fit on the skull "
                    "markers (a predefined rigid set), median angle between them in degrees"
                ),
                source="Fig. 5a, Sec. 3",
                paper="similar to a predefined set (no angle given)",
                notebook=notebook,
                keys=(angle,),
                measure=_key(angle),
                rule=Threshold("below", 1.0, 3.0, "median angle in degrees"),
                data="real",
            )
        )
        wcme_key, skull_key = f"{clip}_mean_residual_wcme_mm", f"{clip}_mean_residual_skull_mm"
        claims.append(
            Claim(
                label=f"Real {clip}: residual WCME / skull markers",
                claim=(
                    f"Real capture, {clip} clip: WCME's mean marker residual after compensation is "
                    "about that of the skull-marker fit (ratio WCME / skull markers)"
                ),
                source="Fig. 5a, Sec. 3",
                paper="almost similar (ratio ≈ 1)",
                notebook=notebook,
                keys=(wcme_key, skull_key),
                measure=_ratio(wcme_key, skull_key),
                rule=AS_GOOD_AS,
                data="real",
                show=lambda v, w=wcme_key, s=skull_key: (
                    f"{format_number(v[w] / v[s])} ({format_number(v[w])} / {format_number(v[s])} mm)"
                ),
            )
        )
    for clip in REAL_CLIPS:
        for k, paper in ((3, 0.42), (8, 0.26)):
            key = f"{clip}_error_k{k}_mm"
            claims.append(
                Claim(
                    claim=(
                        f"Real capture, {clip} clip (not the paper's sequence): mean reconstruction "
                        f"error per marker from the first {k} eigenvectors, mm"
                    ),
                    source="Fig. 7",
                    paper=paper,
                    notebook=notebook,
                    keys=(key,),
                    measure=_key(key),
                    rule=PAPER_NUMBER,
                    label=f"Real {clip}: error with {k} eigenvectors [mm]",
                    data="real",
                )
            )
        key = f"{clip}_first_k_below_0p3mm"
        claims.append(
            Claim(
                label=f"Real {clip}: fewest eigenvectors below 0.3 mm",
                claim=(
                    f"Real capture, {clip} clip (not the paper's sequence): the fewest eigenvectors "
                    "with a mean reconstruction error below 0.3 mm"
                ),
                source="Fig. 7, Sec. 3",
                paper="k = 8",
                notebook=notebook,
                keys=(key,),
                measure=_key(key),
                rule=FIRST_K_BELOW,
                data="real",
                show=lambda v, key=key: "never" if v[key] is None else f"k = {v[key]}",
            )
        )
    return claims


SPEECH_NOTEBOOK = "real_grid_speech"
#: How the real-speech claims qualify their millimetres.
_SPEECH_SCALE = (
    "approximate mm: the tracks are in pixels, scaled by an assumed "
    "{eye_corner_distance_cm:g} cm between the outer eye corners"
)


def _real_speech_claims():
    """Fig. 5-7 measured on MediaPipe face meshes of real speech (GRID, notebook real_grid_speech)."""
    notebook = SPEECH_NOTEBOOK
    where = "Real speech ({n_clips} GRID talkers, MediaPipe face meshes)"
    return [
        Claim(
            label="Real speech, Fig. 5a: distance WCME / MediaPipe-33",
            claim=(
                f"{where}: WCME is about as good as a predefined rigid set, here MediaPipe's "
                "{n_procrustes} weighted head-pose landmarks: mean landmark distance after "
                "compensation, ratio WCME / MediaPipe (mean over clips)"
            ),
            source="Fig. 5a",
            paper="almost similar (ratio ≈ 1)",
            notebook=notebook,
            data="real",
            keys=("wcme_mean_distance_mm", "mediapipe_mean_distance_mm"),
            measure=_ratio("wcme_mean_distance_mm", "mediapipe_mean_distance_mm"),
            rule=AS_GOOD_AS,
            show=lambda v: (
                f"{format_number(v['wcme_mean_distance_mm'] / v['mediapipe_mean_distance_mm'])} "
                f"({format_number(v['wcme_mean_distance_mm'])} / "
                f"{format_number(v['mediapipe_mean_distance_mm'])} mm)"
            ),
        ),
        Claim(
            label="Real speech, Fig. 5b: fewer used at wide-open lips",
            claim=(
                f"{where}: fewest landmarks are used at the peaks of deformation (mean used at "
                "the widest {peak_share:.0%} of lip openings / at the narrowest, over clips)"
            ),
            source="Fig. 5b",
            paper="max in pauses, min at peaks",
            notebook=notebook,
            data="real",
            keys=("used_widest_lips_mean", "used_narrowest_lips_mean", "clips_fewer_used_at_widest"),
            measure=_ratio("used_widest_lips_mean", "used_narrowest_lips_mean"),
            rule=FEWER,
            show=lambda v: (
                f"{format_number(v['used_widest_lips_mean'] / v['used_narrowest_lips_mean'])} "
                f"({format_number(v['used_widest_lips_mean'], 4)} / "
                f"{format_number(v['used_narrowest_lips_mean'], 4)}; fewer in "
                f"{v['clips_fewer_used_at_widest']} of {v['n_clips']} clips)"
            ),
        ),
        Claim(
            label="Real speech, Fig. 6: mouth more than forehead",
            claim=(
                f"{where}: the deformation concentrates around the mouth (mean level of the "
                "mouth region / of the forehead on the mean map of the clips; reference = "
                "the frame with the lips most closed)"
            ),
            source="Fig. 6, Sec. 3",
            paper="mouth and cheeks most",
            notebook=notebook,
            data="real",
            keys=("mean_map_mouth_level", "mean_map_forehead_level", "clips_mouth_above_forehead"),
            measure=_ratio("mean_map_mouth_level", "mean_map_forehead_level"),
            rule=Threshold("above", 2.0, 1.0, "mouth level / forehead level", strict=True),
            show=lambda v: (
                f"{format_number(v['mean_map_mouth_level'] / v['mean_map_forehead_level'])} "
                f"(mouth above forehead in {v['clips_mouth_above_forehead']} of {v['n_clips']} clips)"
            ),
        ),
        Claim(
            label="Real speech, Fig. 6 with frame 0 as reference",
            claim=(
                f"{where}, with the paper's reference (frame 0, which MediaPipe tracks "
                "differently from the later frames): mean level of the mouth region / of the "
                "forehead, mean over clips"
            ),
            source="Fig. 6, Sec. 3",
            paper="mouth and cheeks most",
            notebook=notebook,
            data="real",
            keys=(
                "frame0_mean_map_mouth_level",
                "frame0_mean_map_forehead_level",
                "clips_mouth_above_forehead_frame0",
            ),
            measure=_ratio("frame0_mean_map_mouth_level", "frame0_mean_map_forehead_level"),
            rule=Threshold("above", 2.0, 1.0, "mouth level / forehead level", strict=True),
            show=lambda v: (
                f"{format_number(v['frame0_mean_map_mouth_level'] / v['frame0_mean_map_forehead_level'])} "
                f"(mouth above forehead in {v['clips_mouth_above_forehead_frame0']} of "
                f"{v['n_clips']} clips)"
            ),
        ),
        Claim(
            label="Real speech, Fig. 7: error with 3 shapes [mm]",
            claim=(
                f"{where}: mean reconstruction error per landmark from the first 3 basis "
                f"shapes, mean over clips ({_SPEECH_SCALE})"
            ),
            source="Fig. 7",
            paper=0.42,
            notebook=notebook,
            data="real",
            keys=("error_k3_mm_mean",),
            measure=_key("error_k3_mm_mean"),
            rule=PAPER_NUMBER,
        ),
        Claim(
            label="Real speech, Fig. 7: error with 8 shapes [mm]",
            claim=(
                f"{where}: mean reconstruction error per landmark from the first 8 basis "
                f"shapes, mean over clips ({_SPEECH_SCALE})"
            ),
            source="Fig. 7",
            paper=0.26,
            notebook=notebook,
            data="real",
            keys=("error_k8_mm_mean",),
            measure=_key("error_k8_mm_mean"),
            rule=PAPER_NUMBER,
        ),
        Claim(
            label="Real speech, Fig. 7: fewest shapes below 0.3 mm",
            claim=(
                f"{where}: the fewest basis shapes with a mean error below 0.3 mm, median over "
                f"clips ({_SPEECH_SCALE})"
            ),
            source="Fig. 7, Sec. 3",
            paper="k = 8",
            notebook=notebook,
            data="real",
            keys=("first_k_below_0p3mm_median", "first_k_below_0p3mm_min", "first_k_below_0p3mm_max"),
            measure=_key("first_k_below_0p3mm_median"),
            rule=FIRST_K_BELOW,
            show=lambda v: (
                "never"
                if v["first_k_below_0p3mm_median"] is None
                else f"k = {format_number(v['first_k_below_0p3mm_median'])} "
                f"({v['first_k_below_0p3mm_min']}-{v['first_k_below_0p3mm_max']})"
            ),
        ),
        Claim(
            label="Real speech: angle WCME to MediaPipe-33 [deg]",
            claim=(
                f"{where}: WCME's head rotation agrees with MediaPipe's own weighted "
                "{n_procrustes}-landmark Procrustes fit (median over clips of the median "
                "angle between them, degrees)"
            ),
            source="Fig. 5a, Sec. 3",
            paper="similar to a predefined set (no angle given)",
            notebook=notebook,
            data="real",
            keys=("median_angle_wcme_mediapipe_deg",),
            measure=_key("median_angle_wcme_mediapipe_deg"),
            rule=Threshold("below", 1.0, 3.0, "median angle in degrees"),
        ),
    ]


SEQUENCE_NOTEBOOK = "beyond_sequence"
SEQUENCE_REAL_NOTEBOOK = "beyond_sequence_real"

#: Beyond the paper: within 1.1x of the oracle holds, within 1.5x partly.
NEAR_ORACLE = Threshold("below", 1.1, 1.5, "worst ratio to the oracle over the mean and max of rot x, y, z")

#: "Below the others": a ratio under 1 holds, up to 1.25 partly.
BELOW_OTHERS = Threshold("below", 1.0, 1.25, "ratio to the better of the methods compared", strict=True)

#: "No worse than": a ratio up to 1 holds, up to 1.25 partly.
NO_WORSE = Threshold("below", 1.0, 1.25, "ratio to per-frame WCME's")

#: "Below per-frame WCME's": a ratio under 1 holds, up to 1.25 partly.
BELOW_WCME = Threshold("below", 1.0, 1.25, "ratio to per-frame WCME's", strict=True)

#: "No worse than MediaPipe's own weights": a ratio up to 1 holds, up to 1.25 partly.
NO_WORSE_THAN_MEDIAPIPE = Threshold("below", 1.0, 1.25, "ratio to MediaPipe's 33-landmark weighted fit")


def _lower_ratio(key, *others):
    return lambda values: values[key] / min(values[other] for other in others)


#: Beyond the paper: the robustness grid's goal, within 1.5x of the oracle (partly within 2x).
NEAR_ORACLE_GRID = Threshold("below", 1.5, 2.0, "worst ratio to the oracle over seeds and fractions to 65 %")

#: The synthetic models of the sequence goal: handle-offset direction and model width.
_MODEL_READINGS = {
    "0°, 0.2 m": "0deg_0.2m",
    "0°, 0.7 m": "0deg_0.7m",
    "30°, 0.2 m (default)": "30deg_0.2m",
    "30°, 0.7 m": "30deg_0.7m",
    "90°, 0.2 m": "90deg_0.2m",
    "90°, 0.7 m": "90deg_0.7m",
}
_GRID_READINGS = {
    "out-of-plane offsets": "grid_worst_ratio_sequence_out_of_plane",
    "in-plane offsets": "grid_worst_ratio_sequence_in_plane",
}


def _sequence_goals():
    """Goals of estimate_sequence (beyond the paper), measured in beyond_sequence(_real).

    Measured on seeds and clips not used to choose the method's options (the
    notebooks say which). "Never fewer points than the floor" is not a goal
    here: it holds by construction and the unit tests check it
    (tests/test_sequence.py); nor is the method's speed, which
    ``benchmarks/speed.py`` judges against its goal in the same run.
    """
    notebook = SEQUENCE_NOTEBOOK
    source = "Beyond the paper (Sec. 2.1)"
    claims = [
        Claim(
            kind=GOAL,
            label="Sequence WCME: synthetic models / oracle",
            claim=(
                "Synthetic test at handle-offset directions 0°, 30° and 90° and model widths 0.2 "
                "and 0.7 m: estimate_sequence within 1.1x of the oracle on the mean and the max of "
                "every rotation axis (the worst of the six ratios, worst model; per-frame WCME: "
                "{models_max_worst_ratio_wcme:.3g}, the earlier method: "
                "{models_max_worst_ratio_denoised:.3g})"
            ),
            source=source,
            paper="goal: ≤ 1.1x the oracle",
            notebook=notebook,
            keys=("models_max_worst_ratio_sequence", "models_worst_ratio_sequence"),
            measure=_key("models_max_worst_ratio_sequence"),
            rule=NEAR_ORACLE,
            readings=lambda v: {
                label: v["models_worst_ratio_sequence"][key] for label, key in _MODEL_READINGS.items()
            },
        )
    ]
    for reading in ("out_of_plane", "in_plane"):
        key = f"grid_worst_ratio_sequence_{reading}"
        claims.append(
            Claim(
                kind=GOAL,
                label=f"Sequence WCME: robustness grid ({reading.replace('_', '-')}) / oracle",
                claim=(
                    f"Robustness grid up to 65 % flexible points ({reading.replace('_', '-')} "
                    "offsets, 24-frame sequences): estimate_sequence within 1.5x of the oracle "
                    "(worst ratio over seeds and fractions; per-frame WCME: {"
                    + f"grid_worst_ratio_wcme_{reading}"
                    + ":.3g})"
                ),
                source=source,
                paper="goal: ≤ 1.5x the oracle",
                notebook=notebook,
                keys=(key, *_GRID_READINGS.values()),
                measure=_key(key),
                rule=NEAR_ORACLE_GRID,
                readings=lambda v: {label: v[k] for label, k in _GRID_READINGS.items()},
            )
        )
    face = (
        "talking_face_error_sequence_deg",
        "talking_face_error_wcme_deg",
        "talking_face_error_forehead_deg",
    )
    claims.append(
        Claim(
            kind=GOAL,
            label="Sequence WCME: talking-face pose error / best other",
            claim=(
                "Talking face: estimate_sequence's mean head-rotation error is below per-frame "
                "WCME's and the forehead fit's (ratio to the lower of the two)"
            ),
            source=source,
            paper="goal: below both",
            notebook=notebook,
            keys=face,
            measure=_lower_ratio(*face),
            rule=BELOW_OTHERS,
            show=lambda v: (
                f"{format_number(_lower_ratio(*face)(v))} ({format_number(v[face[0]])}° / "
                f"WCME {format_number(v[face[1]])}°, forehead {format_number(v[face[2]])}°)"
            ),
        )
    )
    real = SEQUENCE_REAL_NOTEBOOK
    for clip in REAL_CLIPS:
        for what, noun, short in (
            ("jitter", "head-pose jitter above {jitter_cutoff_hz:g} Hz", "jitter"),
            ("median_angle", "", "agreement"),
        ):
            pair = (f"{clip}_{what}_sequence_deg", f"{clip}_{what}_wcme_deg")
            text = (
                f"Real capture, {clip} clip: estimate_sequence's {noun} is below per-frame WCME's"
                if what == "jitter"
                else f"Real capture, {clip} clip: estimate_sequence agrees with the skull-marker fit "
                "better than per-frame WCME (ratio of the median angles to it)"
            )
            claims.append(
                Claim(
                    kind=GOAL,
                    label=f"Sequence WCME: real {clip} {short} / WCME's",
                    claim=text,
                    source=source,
                    paper="goal: below WCME's",
                    notebook=real,
                    data="real",
                    keys=pair,
                    measure=_ratio(*pair),
                    rule=BELOW_WCME,
                    show=lambda v, a=pair: (
                        f"{format_number(v[a[0]] / v[a[1]])} "
                        f"({format_number(v[a[0]])}° / {format_number(v[a[1]])}°)"
                    ),
                )
            )
    claims.append(
        Claim(
            kind=GOAL,
            label="Sequence WCME: real jitter / skull fit's (stretch)",
            claim=(
                "Real capture, every clip: estimate_sequence's jitter within 1.5x of the "
                "skull-marker fit's (the worst clip's ratio)"
            ),
            source=source,
            paper="goal (stretch): ≤ 1.5x",
            notebook=real,
            data="real",
            keys=("animface_worst_jitter_over_skull",),
            measure=_key("animface_worst_jitter_over_skull"),
            rule=Threshold("below", 1.5, 2.0, "worst clip's jitter over the skull-marker fit's"),
        )
    )
    for what in ("jitter", "distance"):
        key = f"grid_{what}_ratio_sequence"
        noun = "head-pose jitter" if what == "jitter" else "mean distance left after compensation"
        claims.append(
            Claim(
                kind=GOAL,
                label=f"Sequence WCME: real speech {what} / MediaPipe's weights",
                claim=(
                    f"Real speech (GRID, {{grid_n_clips}} clips): estimate_sequence's {noun} no worse "
                    "than MediaPipe's own 33-landmark weighted fit, which it is not given"
                ),
                source=source,
                paper="goal: no worse",
                notebook=real,
                data="real",
                keys=(key,),
                measure=_key(key),
                rule=NO_WORSE_THAN_MEDIAPIPE,
            )
        )
    return claims


def default_claims() -> list[Claim]:
    """Every claim of the paper in the ledger, in the paper's order (goals: :func:`default_goals`)."""
    claims = _table1_claims()
    claims += [
        Claim(
            label="Synthetic: WCME / oracle rotation error",
            claim=(
                "WCME picks the rigid vertices by itself: its mean rotation error on the "
                "synthetic test is about that of a fit on the truly rigid vertices "
                "(ratio of the mean errors summed over the three axes, WCME / oracle)"
            ),
            source="Sec. 2.1-2.2",
            paper="implied (ratio ≈ 1)",
            notebook=TABLE1_NOTEBOOK,
            keys=tuple(f"{m}_mean_{a}" for m in ("wcme", "oracle") for a in ROTATION_AXES),
            measure=_oracle_ratio,
            rule=AS_GOOD_AS,
            readings=lambda v: {
                label: sum(row[f"{c}_mean"] for c in COMPONENT_NAMES[:3])
                / sum(row[f"oracle_{c}_mean"] for c in COMPONENT_NAMES[:3])
                for label, row in v["readings"].items()
                if label != "noise floor"
            },
            per_seed=lambda v: [
                sum(v["per_seed"][f"wcme_mean_{a}"][k] for a in ROTATION_AXES)
                / sum(v["per_seed"][f"oracle_mean_{a}"][k] for a in ROTATION_AXES)
                for k in range(len(v["per_seed"]["wcme_mean_rot_x_deg"]))
            ],
        ),
        Claim(
            label="Robustness: WCME / oracle rotation error",
            claim=(
                "WCME picks the rigid vertices by itself, on the synthetic robustness study at the "
                "paper's setting ({n_seeds} seeds of {n_frames} frames): its median rotation error "
                "over that of a fit on the truly rigid vertices"
            ),
            source="Sec. 2.1-2.2",
            paper="implied (ratio ≈ 1)",
            notebook="beyond_robustness",
            keys=("rot_ratio_paper_setting_wcme",),
            measure=_key("rot_ratio_paper_setting_wcme"),
            rule=AS_GOOD_AS,
        ),
        Claim(
            label="Two Gauss-Newton passes suffice",
            claim=(
                "Two Gauss-Newton passes of the linearised solver are sufficient (and one is not): "
                "the largest rotation gap to the closed-form solve after each number of passes, "
                "relative to WCME's mean rotation error"
            ),
            source="Sec. 2.1",
            paper="2 passes suffice",
            notebook=TABLE1_NOTEBOOK,
            keys=("gauss_newton_gap_deg", *(f"wcme_mean_{a}" for a in ROTATION_AXES)),
            measure=_gauss_newton_measure,
            rule=TWO_PASSES,
            show=_gauss_newton_show,
        ),
        Claim(
            label="Fig. 2: cos² lowest (iteration axis, paired)",
            claim=(
                "Line fitting, Fig. 2 read with the weight loop's iteration on the x axis and "
                "judged at the loop's end: cos² reaches a lower error than cos, cos⁴ and cos⁸ "
                "on the same trials (cos²'s wins-losses against each, tied trials ignored; "
                "{end_tied_share_cos2_cos1:.0%} of the cos²/cos trials tie)"
            ),
            source="Fig. 2",
            paper="cos² lowest (cos⁴ similar)",
            notebook="fig02_line_fitting",
            keys=(
                "end_wins_losses_cos2",
                "end_wins_losses_cos2_per_block",
                "end_tied_share_cos2_cos1",
                "offset_wins_losses_cos2",
            ),
            measure=lambda v: _powers(v["end_wins_losses_cos2"]),
            rule=COS2_LOWEST,
            show=lambda v: sign_tests_text(_powers(v["end_wins_losses_cos2"])),
            readings=_fig2_readings,
            per_seed=lambda v: [_powers(b) for b in v["end_wins_losses_cos2_per_block"]],
        ),
        Claim(
            label="Fig. 2: cos² lowest (offset axis, paired)",
            claim=(
                "Line fitting, Fig. 2 read with the outliers' offset on the x axis ({offset_min_sigma:g}"
                "-{offset_max_sigma:g} σ, one closed-form re-weighting, fixed offsets): cos² "
                "reaches a lower error than cos, cos⁴ and cos⁸ on the same trials (cos²'s "
                "wins-losses against each, tied trials ignored)"
            ),
            source="Fig. 2",
            paper="cos² lowest (cos⁴ similar)",
            notebook="fig02_line_fitting",
            keys=("offset_wins_losses_cos2", "offset_wins_losses_cos2_per_block", "end_wins_losses_cos2"),
            measure=lambda v: _powers(v["offset_wins_losses_cos2"]),
            rule=COS2_LOWEST,
            show=lambda v: sign_tests_text(_powers(v["offset_wins_losses_cos2"])),
            readings=_fig2_readings,
            per_seed=lambda v: [_powers(b) for b in v["offset_wins_losses_cos2_per_block"]],
        ),
        Claim(
            label="Fig. 2: cos² lowest at the loop's best iteration",
            claim=(
                "Line fitting, judged where the iterated weight loop comes closest to the "
                "inlier fit (each power at the iteration of its lowest median error) instead of "
                "where it stops: cos²'s wins-losses against each other power on the same trials"
            ),
            source="Fig. 2",
            paper="cos² lowest (cos⁴ similar)",
            notebook="fig02_line_fitting",
            keys=("lowest_wins_losses_cos2",),
            measure=lambda v: _powers(v["lowest_wins_losses_cos2"]),
            rule=COS2_LOWEST,
            show=lambda v: sign_tests_text(_powers(v["lowest_wins_losses_cos2"])),
        ),
        Claim(
            label="Fig. 2: cos and cos⁸ worse than cos²",
            claim=(
                "Line fitting: the flattest (cos) and the steepest (cos⁸) weighting both end "
                "above cos² (cos²'s wins-losses against each at the loop's end, tied trials ignored)"
            ),
            source="Fig. 2",
            paper="cos and cos⁸ worse",
            notebook="fig02_line_fitting",
            keys=("end_wins_losses_cos2", "end_wins_losses_cos2_per_block"),
            measure=lambda v: _powers(v["end_wins_losses_cos2"], (1, 8)),
            rule=SignTest("cos² against cos and cos⁸ on paired trials"),
            show=lambda v: sign_tests_text(_powers(v["end_wins_losses_cos2"], (1, 8))),
            per_seed=lambda v: [_powers(b, (1, 8)) for b in v["end_wins_losses_cos2_per_block"]],
        ),
        Claim(
            label="3-D: cos² the best weight power",
            claim=(
                "WCME in 3-D (robustness study's paired check at the paper's setting, "
                "{n_paired_seeds} seeds): cos² gives a lower mean rotation error than cos, cos⁴ and "
                "cos⁸ on the same sequences (cos²'s wins-losses against each over the seeds)"
            ),
            source="Fig. 2, Sec. 2.1",
            paper="cos² chosen",
            notebook="beyond_robustness",
            keys=(
                *(f"wcme_rot_error_power{p}_per_seed_deg" for p in POWERS),
                *(f"wcme_rot_ratio_power{p}" for p in POWERS),
            ),
            measure=_power_pairs_3d,
            rule=COS2_LOWEST,
            show=lambda v: (
                sign_tests_text(_power_pairs_3d(v))
                + "; median error / oracle's over the main study's seeds: "
                + ", ".join(f"{_POWER_NAMES[p]} {v[f'wcme_rot_ratio_power{p}']:.3g}" for p in POWERS)
            ),
        ),
        Claim(
            label="Fig. 4: fewer vertices when deformed",
            claim=(
                "Fewer vertices are used while the model deforms than at rest "
                "(mean used while deformed / at rest)"
            ),
            source="Fig. 4",
            paper="fewer under deformation",
            notebook="fig04_vertex_counts",
            keys=(
                "mean_used_deformed",
                "mean_used_at_rest",
                "deformed_over_rest_by_reading",
                "deformed_over_rest_per_seed",
            ),
            measure=_ratio("mean_used_deformed", "mean_used_at_rest"),
            rule=FEWER,
            readings=_key("deformed_over_rest_by_reading"),
            per_seed=_key("deformed_over_rest_per_seed"),
            show=lambda v: (
                f"{format_number(v['mean_used_deformed'] / v['mean_used_at_rest'])} "
                f"({format_number(v['mean_used_deformed'], 4)} / "
                f"{format_number(v['mean_used_at_rest'], 4)})"
            ),
        ),
        Claim(
            label="Fig. 4: never down to the rigid count",
            claim=(
                "The number of vertices used never falls to the number of truly rigid vertices "
                "(fewest used / rigid count)"
            ),
            source="Fig. 4",
            paper="never reached",
            notebook="fig04_vertex_counts",
            keys=(
                "min_vertices_used",
                "rigid_vertex_count",
                "fewest_over_rigid_by_reading",
                "fewest_over_rigid_per_seed",
            ),
            measure=_ratio("min_vertices_used", "rigid_vertex_count"),
            readings=_key("fewest_over_rigid_by_reading"),
            per_seed=_key("fewest_over_rigid_per_seed"),
            rule=Threshold("above", 1.0, 0.9, "fewest used / rigid count", strict=True),
            show=lambda v: (
                f"{format_number(v['min_vertices_used'] / v['rigid_vertex_count'])} "
                f"({v['min_vertices_used']} / {v['rigid_vertex_count']})"
            ),
        ),
        Claim(
            label="Fig. 5a: distance WCME / predefined",
            claim=(
                "WCME is about as good as a predefined set of rigid points: mean vertex distance "
                "after compensation (ratio WCME / predefined set)"
            ),
            source="Fig. 5a",
            paper="almost similar (ratio ≈ 1)",
            notebook="fig05a_deformation_error",
            keys=("wcme_mean_distance_mm", "predefined_mean_distance_mm"),
            measure=_ratio("wcme_mean_distance_mm", "predefined_mean_distance_mm"),
            rule=AS_GOOD_AS,
            show=lambda v: (
                f"{format_number(v['wcme_mean_distance_mm'] / v['predefined_mean_distance_mm'])} "
                f"({format_number(v['wcme_mean_distance_mm'])} / "
                f"{format_number(v['predefined_mean_distance_mm'])} mm)"
            ),
        ),
        Claim(
            label="Fig. 5a: pose error WCME / predefined",
            claim=(
                "WCME is about as good as a predefined set of rigid points: mean rotation error "
                "against the true head pose (ratio WCME / predefined set)"
            ),
            source="Fig. 5a",
            paper="almost similar (ratio ≈ 1)",
            notebook="fig05a_deformation_error",
            keys=("wcme_pose_error_deg", "predefined_pose_error_deg"),
            measure=_ratio("wcme_pose_error_deg", "predefined_pose_error_deg"),
            rule=AS_GOOD_AS,
            show=lambda v: (
                f"{format_number(v['wcme_pose_error_deg'] / v['predefined_pose_error_deg'])} "
                f"({format_number(v['wcme_pose_error_deg'])}° / "
                f"{format_number(v['predefined_pose_error_deg'])}°)"
            ),
        ),
        Claim(
            label="Robustness: rotation error WCME / predefined",
            claim=(
                "WCME is about as good as a predefined set of rigid points on the synthetic "
                "robustness study at the paper's setting ({n_seeds} seeds): mean rotation error, "
                "ratio WCME / predefined set (a fixed set of rigid vertices; its stability over "
                "seeds from the {n_paired_seeds} seeds of the paired check)"
            ),
            source="Fig. 5a",
            paper="almost similar (ratio ≈ 1)",
            notebook="beyond_robustness",
            keys=(
                "wcme_over_predefined_rot_error",
                "wcme_rot_error_paper_setting_per_seed_deg",
                "predefined_rot_error_paper_setting_per_seed_deg",
                "wcme_rot_error_paper_setting_deg",
                "predefined_rot_error_paper_setting_deg",
            ),
            measure=_key("wcme_over_predefined_rot_error"),
            rule=AS_GOOD_AS,
            per_seed=lambda v: [
                w / p
                for w, p in zip(
                    v["wcme_rot_error_paper_setting_per_seed_deg"],
                    v["predefined_rot_error_paper_setting_per_seed_deg"],
                )
            ],
            show=lambda v: (
                f"{format_number(v['wcme_over_predefined_rot_error'])} (medians "
                f"{format_number(v['wcme_rot_error_paper_setting_deg'])}° / "
                f"{format_number(v['predefined_rot_error_paper_setting_deg'])}°)"
            ),
        ),
        Claim(
            label="Fig. 5a: residual in pauses [mm]",
            claim=(
                "Between the words about 0.5 mm of deformation remains, mean vertex distance in "
                "the pauses after WCME, mm (a property of the data: our talking face is built "
                "with {true_pause_residual_mm:g} mm, and its noise alone gives "
                "{noise_only_mean_distance_mm:.2g} mm)"
            ),
            source="Fig. 5a",
            paper=0.5,
            notebook="fig05a_deformation_error",
            keys=("pause_residual_mm",),
            measure=_key("pause_residual_mm"),
            rule=PAPER_NUMBER,
        ),
        Claim(
            label="Fig. 5b: fewest used at peaks",
            claim=(
                "Most vertices are used in pauses, fewest at peaks of deformation "
                "(mean used at peaks / in pauses)"
            ),
            source="Fig. 5b",
            paper="max in pauses, min at peaks",
            notebook="fig05b_vertices_used",
            keys=("used_at_peaks_mean", "used_in_pauses_mean"),
            measure=_ratio("used_at_peaks_mean", "used_in_pauses_mean"),
            rule=FEWER,
            show=lambda v: (
                f"{format_number(v['used_at_peaks_mean'] / v['used_in_pauses_mean'])} "
                f"({format_number(v['used_at_peaks_mean'], 4)} / "
                f"{format_number(v['used_in_pauses_mean'], 4)})"
            ),
        ),
        Claim(
            label="Fig. 5b: the last used are on the forehead",
            claim=(
                "The vertices still used at the fewest lie on the forehead (share of them on the "
                "forehead itself; with the brows, eyes and nose, the upper face, it is "
                "{min_used_upper_face_fraction:.2f})"
            ),
            source="Fig. 5b",
            paper="on the forehead",
            notebook="fig05b_vertices_used",
            keys=(
                "min_used_forehead_fraction",
                "min_used_upper_face_fraction",
                "min_used_forehead",
                "min_used",
            ),
            measure=_key("min_used_forehead_fraction"),
            rule=Threshold("above", 0.8, 0.5, "share on the forehead"),
            show=lambda v: (
                f"{format_number(v['min_used_forehead_fraction'])} ({v['min_used_forehead']} of "
                f"{v['min_used']} used)"
            ),
        ),
        Claim(
            label="Fig. 5b: all vertices sometimes used",
            claim=(
                "In silent periods all vertices are sometimes used (frames, of {n_frames}, in which "
                "every one of the {n_vertices} vertices is used; most used in a pause: "
                "{used_in_pauses_max})"
            ),
            source="Fig. 5b",
            paper="sometimes all vertices",
            notebook="fig05b_vertices_used",
            keys=("frames_using_all_vertices",),
            measure=_key("frames_using_all_vertices"),
            rule=Threshold("above", 1, 1, "frames using every vertex"),
        ),
        Claim(
            label="Fig. 6: forehead deforms too",
            claim=(
                "Even the forehead vertices deform (mean normalised deformation level of the "
                "forehead vertices, 1 = the most deformed vertex, against the same level on "
                "{noise_only_draws} draws of the face with no deformation, noise alone; the "
                "generated face's true forehead level is {true_forehead_level:.2g})"
            ),
            source="Fig. 6",
            paper="some deformation",
            notebook="fig06_deformation_map",
            keys=(
                "forehead_level",
                "noise_only_forehead_levels",
                "noise_only_forehead_level",
                "noise_only_forehead_level_max",
            ),
            measure=lambda v: (v["forehead_level"], v["noise_only_forehead_levels"]),
            rule=AboveNoise("forehead level"),
            show=_forehead_show,
        ),
        Claim(
            label="Fig. 6: mouth more than forehead",
            claim=(
                "The deformation concentrates around the mouth and cheeks "
                "(mean level of the mouth vertices / of the forehead vertices)"
            ),
            source="Fig. 6, Sec. 3",
            paper="mouth and cheeks most",
            notebook="fig06_deformation_map",
            keys=("mouth_level", "forehead_level"),
            measure=_ratio("mouth_level", "forehead_level"),
            rule=Threshold("above", 2.0, 1.0, "mouth level / forehead level", strict=True),
        ),
        Claim(
            claim=(
                "Mean reconstruction error per vertex from the first 3 eigenvectors, mm "
                "(talking face; its noise alone gives {noise_floor_mm:.2g} mm)"
            ),
            source="Fig. 7",
            paper=0.42,
            notebook="fig07_eigen_reconstruction",
            keys=("error_k3_mm",),
            measure=_key("error_k3_mm"),
            rule=PAPER_NUMBER,
            label="Fig. 7, error with 3 eigenvectors [mm]",
        ),
        Claim(
            claim=(
                "Mean reconstruction error per vertex from the first 8 eigenvectors, mm "
                "(talking face; its noise alone gives {noise_floor_mm:.2g} mm)"
            ),
            source="Fig. 7",
            paper=0.26,
            notebook="fig07_eigen_reconstruction",
            keys=("error_k8_mm",),
            measure=_key("error_k8_mm"),
            rule=PAPER_NUMBER,
            label="Fig. 7, error with 8 eigenvectors [mm]",
        ),
        Claim(
            label="Fig. 7: below 0.3 mm from k = 8",
            claim=(
                "The mean reconstruction error is below 0.3 mm from 8 eigenvectors on "
                "(the fewest eigenvectors that reach it; talking face, noise floor "
                "{noise_floor_mm:.2g} mm)"
            ),
            source="Fig. 7, Sec. 3",
            paper="k = 8",
            notebook="fig07_eigen_reconstruction",
            keys=("first_k_below_0p3mm",),
            measure=_key("first_k_below_0p3mm"),
            rule=FIRST_K_BELOW,
            show=_first_k_show,
        ),
    ]
    claims += _real_capture_claims()
    claims += _real_speech_claims()
    return claims


def default_goals() -> list[Claim]:
    """The workbook's own goals beyond the paper (``figures/goals.csv``), declared like claims.

    Each is a :class:`Claim` with ``kind="goal"``; add a goal by adding it to
    this list (or to a function whose list is added here).
    """
    return [*_sequence_goals()]


# --- what is deliberately not a claim ------------------------------------------------------

#: A recorded key looks like a comparison (with the paper, between methods, or against a
#: limit) when its name matches this; each such key is read by a claim or goal, or named in
#: NOT_CLAIMS with the reason.
COMPARISON_KEY = (
    r"paper|_over_|ratio|best_power|using_all|fraction|share|beats|below|above|_vs_|no_worse|better|worse"
)

_PAPER_VALUE = "the paper's own value, recorded beside the measurement (a test checks it equals the ledger's)"

#: ``(notebook pattern, key pattern, reason)``: recorded comparisons that are not ledger rows.
NOT_CLAIMS = (
    (
        "wcme_step_by_step",
        r".*",
        (
            "the teaching page follows one frame through the loop to show how WCME works; "
            "the claims it illustrates are measured over whole sequences in the other notebooks"
        ),
    ),
    (
        "beyond_sequence.*",
        r"min_(points|markers)_over_floor.*",
        (
            "holds by construction: estimate_sequence's set is a WCME rigid set, which keeps its floor "
            "(tests/test_sequence.py checks it)"
        ),
    ),
    (
        "beyond_sequence.*",
        r".*",
        (
            "detail of the workbook's own sequence method, beyond the paper; "
            "its goals are in figures/goals.csv"
        ),
    ),
    (
        "beyond_robustness",
        r"breakdown_flexible_fraction_.*|(highest|lowest)_.*|wcme_rot_ratio_no_deformation",
        ("the robustness sweeps away from the paper's setting: the paper states nothing about them"),
    ),
    (
        "beyond_robustness",
        r"rot_ratio_paper_setting_(all_points|irls_huber|irls_tukey|lts|ransac|predefined|oracle)",
        ("methods the paper does not compare with (the WCME / predefined row reads the rotation errors)"),
    ),
    (
        "beyond_robustness",
        r"linearised_vs_closed_form_max_relative_gap",
        ("the same comparison as the Gauss-Newton row (Table 1's test), on the robustness study"),
    ),
    (
        "beyond_robustness",
        r"wcme_best_power",
        "the median order; the 3-D cos² row decides it on paired seeds",
    ),
    (
        "beyond_robustness",
        r"wcme_iterations|.*_paper_setting_deg",
        "not a comparison (a count or one side of a row's ratio)",
    ),
    (
        "fig02_line_fitting",
        r"(lowest_error_|single_reweighting_)?best_power",
        ("the order of the medians; the Fig. 2 rows decide the same claims with paired sign tests"),
    ),
    (
        "fig02_line_fitting",
        r".*win_share.*|.*tied_share.*|final_cos2_beats_.*",
        ("summaries of the paired trials; the Fig. 2 rows test the wins and losses they come from"),
    ),
    (
        "fig04_vertex_counts",
        r"deformed_over_rest_highest_reading|fewest_over_rigid_lowest_reading",
        ("the extremes over the readings; the rows' verdict range gives every reading"),
    ),
    (
        "fig05a_deformation_error",
        r"noise_only_over_noise",
        "a property of the generator's noise, not a claim",
    ),
    (
        "fig05b_vertices_used",
        r"pause_share_used_.*|used_before_speaking_share",
        (
            "which regions are used in pauses: the paper states nothing per region; the 'all vertices "
            "sometimes used' row judges what it does state"
        ),
    ),
    (
        "fig06_deformation_map",
        r"forehead_above_noise_p",
        "the p value the forehead row recomputes from the noise-only levels",
    ),
    (
        "fig07_eigen_reconstruction",
        r"centred_first_k_below_0p3mm|first_k_below_0p3mm_half_frames",
        ("other readings of Fig. 7 (a centred basis, half the frames), shown in the notebook"),
    ),
    (
        "fig07_eigen_reconstruction",
        r"floor_over_sigma|k3_over_floor|paper_k8_implied_noise_mm",
        ("the generator's noise floor and what the paper's value implies about its noise: no claim"),
    ),
    (
        ".*",
        r"paper_(error_k3_mm|error_k8_mm|first_k_below|pause_residual_mm|(mean|max)_(rot|tran)_[xyz])",
        _PAPER_VALUE,
    ),
    (
        "real_grid_speech",
        r"clips_mouth_above_forehead_in_plane|first_step_.*|(max_)?min_used_over_clips",
        ("per-clip and per-step detail of the real-speech rows"),
    ),
    (
        "real_grid_speech",
        r"floor_ratio_.*|jitter_.*|.*_weight_share_.*",
        ("head-pose jitter and where the weights fall: the paper makes no claim on them"),
    ),
    (
        "real_grid_speech",
        r"wcme_to_mediapipe_distance_ratio",
        "the real-speech Fig. 5a row's ratio, recomputed from its two distances",
    ),
    (
        "table1_synthetic_errors",
        r"wcme_over_oracle_(mean|max)_.*",
        ("per-component detail of the WCME / oracle row (which sums the rotation axes)"),
    ),
    (
        "table1_synthetic_errors",
        r"wcme_over_oracle_all_frames_.*",
        (
            "variants of the synthetic model (sensitivity), shown in the notebook; "
            "the paper's setting is the row"
        ),
    ),
    (
        "table1_synthetic_errors",
        r"paper_consistent_(holds|partly|differs|distance|per_seed|rot_x_ratio|rot_x_over_rot_y)|paper_distance",
        (
            "how the paper-consistent reading was chosen and how it fares on the draws that chose it; the "
            "ledger judges it on the held-out draws"
        ),
    ),
    (
        "table1_synthetic_errors",
        r".*rot_x_over_rot_y|ratio_rot_x_0p2m_phi.*|ratio_limit",
        ("diagnostics of the offsets' direction and a parameter, not claims"),
    ),
    (
        "table1_synthetic_errors",
        r"n_paper_below_floor|paper_below_floor",
        "the noise-floor rows recompute it per draw",
    ),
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
