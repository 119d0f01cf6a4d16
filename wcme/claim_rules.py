"""The rule engine of the claims ledger: verdicts, the rules that give them, and :class:`Claim`.

A :class:`Rule` turns a measured value (against the paper's) into one of
:data:`VERDICTS`; a :class:`Claim` ties a statement of the paper to the
notebook measurement it reads and the rule that judges it. The claims
themselves are declared in :mod:`wcme.claim_data` and :mod:`wcme.goal_data`;
:mod:`wcme.claims` evaluates them into the ledger.
"""

from __future__ import annotations

import math
import string
from collections.abc import Callable
from dataclasses import dataclass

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
        f"{int(w)}-{int(v)} vs {other} ({p_value_text(sign_test_p(w, v))})"
        for other, (w, v) in measured.items()
    )


def p_value_text(p: float) -> str:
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


def measured_key(name):
    """A ``measure`` that reads one recorded key: ``values[name]``."""
    return lambda values: values[name]


def measured_ratio(top, bottom):
    """A ``measure`` that divides two recorded keys: ``values[top] / values[bottom]``."""
    return lambda values: values[top] / values[bottom]
