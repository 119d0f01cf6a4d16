"""The claims ledger: every checkable claim of the paper against what the notebooks measured.

Each :class:`Claim` names its source in the paper (figure, table or
section), the paper's value, the notebook whose recorded measurements
(:mod:`wcme.measurements`) it reads, a function of those measurements that
gives the measured value, and a :class:`Rule` that turns measured against
paper into a verdict, one of :data:`VERDICTS`. Nothing in the ledger is typed
by hand except the paper's side: the measured values come from
``figures/measurements/<notebook>.json`` and the verdicts from the rules.

Rules (each prints itself in words, see :meth:`Rule.describe`):

* :class:`WithinFactor` - for a number the paper states: holds when the
  measured value is within a factor ``holds`` of it (either way), partly
  within a wider factor ``partly``, differs beyond;
* :class:`Threshold` - for a stated comparison ("fewer", "never down to",
  "below 0.3 mm"): holds when the measured value is on the right side of
  one limit, partly of a looser one, differs otherwise.

:func:`ledger` evaluates every claim (and names every missing notebook or
key at once), :func:`to_markdown` renders the table and its rules.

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

VERDICTS = ("holds", "partly", "differs")

#: Columns of figures/claims.csv.
COLUMNS = (
    "claim",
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

    def __post_init__(self):
        if self.data not in ("generated", "real"):
            raise ValueError(f"data={self.data!r} must be 'generated' or 'real'")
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
            claims.append(
                Claim(
                    claim=(
                        f"Synthetic test, paper-consistent reading ({{paper_consistent_reading}}, "
                        f"chosen as the reading closest to the paper's rotation rows), WCME's {word} "
                        f"absolute error of {label}"
                    ),
                    source="Table 1",
                    paper=entry[position],
                    notebook=TABLE1_NOTEBOOK,
                    keys=("readings", "paper_consistent_reading", "paper_consistent_per_seed"),
                    measure=lambda v, f=field: v["readings"][v["paper_consistent_reading"]][f],
                    rule=PAPER_NUMBER,
                    label=f"Table 1 (paper-consistent), {stat} {label}",
                    readings=_table1_readings(field),
                    per_seed=lambda v, f=field: v["paper_consistent_per_seed"][f"wcme_{f}"],
                )
            )
    for name, label in zip(COMPONENT_NAMES[:3], ("rot x", "rot y", "rot z")):
        claims.append(
            Claim(
                claim=(
                    f"Table 1's mean {label} error can be reached on a face-sized model "
                    "({model_width_m:g} m): the paper's value over the noise floor (least squares "
                    "on all points of the undeformed sequence, which no estimator beats on average)"
                ),
                source="Table 1",
                paper="≥ 1 (implied by a face model)",
                notebook=TABLE1_NOTEBOOK,
                keys=(f"paper_mean_{name}", f"noise_floor_mean_{name}", "noise_floor_per_seed"),
                measure=lambda v, n=name: v[f"paper_mean_{n}"] / v[f"noise_floor_mean_{n}"],
                rule=Threshold("above", 1.0, 0.8, "paper's value / noise floor"),
                label=f"Table 1, {label} against the face-sized noise floor",
                per_seed=lambda v, n=name: [
                    v[f"paper_mean_{n}"] / f for f in v["noise_floor_per_seed"][f"{n}_mean"]
                ],
                show=lambda v, n=name: (
                    f"{format_number(v[f'paper_mean_{n}'] / v[f'noise_floor_mean_{n}'])} "
                    f"({format_number(v[f'paper_mean_{n}'])}° / "
                    f"{format_number(v[f'noise_floor_mean_{n}'])}°)"
                ),
            )
        )
    return claims


def _mean_wcme_rotation_error(values):
    return sum(values[f"wcme_mean_{axis}"] for axis in ROTATION_AXES) / len(ROTATION_AXES)


def _gauss_newton_measure(values):
    return values["gauss_newton_gap_deg"]["2"] / _mean_wcme_rotation_error(values)


def _gauss_newton_show(values):
    gaps = values["gauss_newton_gap_deg"]
    passes = ", ".join(
        f"{k} pass{'es' if k != '1' else ''}: {format_number(gaps[k])}°" for k in sorted(gaps, key=int)
    )
    return (
        f"{format_number(_gauss_newton_measure(values))} (max gap to closed form {passes}; "
        f"WCME's mean error {format_number(_mean_wcme_rotation_error(values))}°)"
    )


def _oracle_ratio(values):
    wcme = sum(values[f"wcme_mean_{axis}"] for axis in ROTATION_AXES)
    return wcme / sum(values[f"oracle_mean_{axis}"] for axis in ROTATION_AXES)


def _line_errors(values, stage="final"):
    return {p: values[f"{stage}_error_cos{p}"] for p in POWERS}


def _cos2_to_best(values, stage="final"):
    errors = _line_errors(values, stage)
    return errors[2] / min(errors.values())


def _ordering(values, stage="final"):
    errors = _line_errors(values, stage)
    order = sorted(errors, key=errors.get)
    return " < ".join(f"cos^{p}" if p != 1 else "cos" for p in order)


def _cos2_to_best_show(values, stage="final"):
    best = values["best_power" if stage == "final" else f"{stage}_error_best_power"]
    return f"{format_number(_cos2_to_best(values, stage))} (best p = {best}; {_ordering(values, stage)})"


#: "cos² lowest", decided on paired trials: cos² wins most untied trials against every power.
PAIRED_WINS = Threshold(
    "above", 0.5, 0.4, "cos²'s lowest share of untied wins against any power", strict=True
)


def _fig2_readings(values):
    return {
        "the iteration axis (loop's end)": values["end_worst_win_share"],
        "the offset axis (one re-weighting)": values["offset_worst_win_share"],
    }


def _extremes_over_cos2(values):
    errors = _line_errors(values)
    return min(errors[1], errors[8]) / errors[2]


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
                paper="similar to a predefined set (≈ 1° expected)",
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
            paper="similar to a predefined set (≈ 1° expected)",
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

#: Never below the floor: the fewest points used over the floor, at least 1.
AT_FLOOR_OR_ABOVE = Threshold("above", 1.0, 1.0, "fewest points used / floor")


def _lower_ratio(key, *others):
    return lambda values: values[key] / min(values[other] for other in others)


#: The readings of the synthetic goals of estimate_sequence: handle offsets out of / in the plane.
_SEQUENCE_READINGS = {
    "out-of-plane offsets": "out_of_plane_worst_ratio_sequence",
    "in-plane offsets": "in_plane_worst_ratio_sequence",
}
_GRID_READINGS = {
    "out-of-plane offsets": "grid_worst_ratio_sequence_out_of_plane",
    "in-plane offsets": "grid_worst_ratio_sequence_in_plane",
}


def _sequence_claims():
    """Goals of estimate_sequence (beyond the paper), measured in beyond_sequence(_real)."""
    notebook = SEQUENCE_NOTEBOOK
    source = "Beyond the paper (Sec. 2.1)"
    claims = []
    for reading, label in (
        ("out_of_plane", "out-of-plane handle offsets, the default"),
        ("in_plane", "in-plane handle offsets"),
    ):
        key = f"{reading}_worst_ratio_sequence"
        claims.append(
            Claim(
                label=f"Sequence WCME: synthetic test ({reading.replace('_', '-')}) / oracle",
                claim=(
                    f"Synthetic test ({label}): estimate_sequence is within 1.1x of the oracle on "
                    "the mean and the max of every rotation axis (worst of the six ratios over "
                    "the test seeds; per-frame WCME: {" + f"{reading}_worst_ratio_wcme" + ":.3g})"
                ),
                source=source,
                paper="goal: ≤ 1.1x the oracle",
                notebook=notebook,
                keys=(key, f"{key}_by_seed", *_SEQUENCE_READINGS.values()),
                measure=_key(key),
                rule=NEAR_ORACLE,
                readings=lambda v: {label: v[k] for label, k in _SEQUENCE_READINGS.items()},
                per_seed=lambda v, k=f"{key}_by_seed": list(v[k].values()),
            )
        )
    for reading in ("out_of_plane", "in_plane"):
        key = f"grid_worst_ratio_sequence_{reading}"
        claims.append(
            Claim(
                label=f"Sequence WCME: robustness grid ({reading.replace('_', '-')}) / oracle",
                claim=(
                    f"Robustness grid up to 65 % flexible points ({reading.replace('_', '-')} "
                    "offsets, 24-frame sequences): estimate_sequence within 1.1x of the oracle "
                    "(worst ratio over seeds and fractions; per-frame WCME: {"
                    + f"grid_worst_ratio_wcme_{reading}"
                    + ":.3g})"
                ),
                source=source,
                paper="goal: ≤ 1.1x the oracle",
                notebook=notebook,
                keys=(key, *_GRID_READINGS.values()),
                measure=_key(key),
                rule=NEAR_ORACLE,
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
    for where in ("synthetic", "talking_face"):
        key = f"min_points_over_floor_{where}"
        claims.append(
            Claim(
                label=f"Sequence WCME: no collapse ({where.replace('_', ' ')})",
                claim=(
                    f"No collapse on the {where.replace('_', ' ')} test: estimate_sequence never "
                    "uses fewer points than the rigid floor (fewest used / floor)"
                ),
                source=source,
                paper="goal: never below the floor",
                notebook=notebook,
                keys=(key,),
                measure=_key(key),
                rule=AT_FLOOR_OR_ABOVE,
            )
        )
    real = SEQUENCE_REAL_NOTEBOOK
    for clip in REAL_CLIPS:
        jitter = (f"{clip}_jitter_sequence_deg", f"{clip}_jitter_wcme_deg", f"{clip}_jitter_skull_deg")
        claims.append(
            Claim(
                label=f"Sequence WCME: real {clip} jitter / best other",
                claim=(
                    f"Real capture, {clip} clip: estimate_sequence's head-pose jitter above "
                    "{jitter_cutoff_hz:g} Hz is below per-frame WCME's and the skull-marker fit's "
                    "(ratio to the lower of the two)"
                ),
                source=source,
                paper="goal: below both",
                notebook=real,
                data="real",
                keys=jitter,
                measure=_lower_ratio(*jitter),
                rule=BELOW_OTHERS,
                show=lambda v, j=jitter: (
                    f"{format_number(_lower_ratio(*j)(v))} ({format_number(v[j[0]])}° / WCME "
                    f"{format_number(v[j[1]])}°, skull {format_number(v[j[2]])}°)"
                ),
            )
        )
        angle = (f"{clip}_median_angle_sequence_deg", f"{clip}_median_angle_wcme_deg")
        claims.append(
            Claim(
                label=f"Sequence WCME: real {clip} agreement / WCME's",
                claim=(
                    f"Real capture, {clip} clip: estimate_sequence agrees with the skull-marker fit "
                    "no worse than per-frame WCME (ratio of the median angles to it)"
                ),
                source=source,
                paper="goal: no worse",
                notebook=real,
                data="real",
                keys=angle,
                measure=_ratio(*angle),
                rule=NO_WORSE,
                show=lambda v, a=angle: (
                    f"{format_number(v[a[0]] / v[a[1]])} "
                    f"({format_number(v[a[0]])}° / {format_number(v[a[1]])}°)"
                ),
            )
        )
        key = f"{clip}_min_markers_over_floor_sequence"
        claims.append(
            Claim(
                label=f"Sequence WCME: real {clip} no collapse",
                claim=(
                    f"Real capture, {clip} clip: estimate_sequence never uses fewer markers than "
                    "the floor (fewest used / floor; frames more than 10° from the skull fit: {"
                    + f"{clip}_collapsed_frames_sequence"
                    + "})"
                ),
                source=source,
                paper="goal: never below the floor",
                notebook=real,
                data="real",
                keys=(key,),
                measure=_key(key),
                rule=AT_FLOOR_OR_ABOVE,
            )
        )
    return claims


def default_claims() -> list[Claim]:
    """Every claim of the ledger, in the paper's order."""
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
            label="Two Gauss-Newton passes suffice",
            claim=(
                "Two Gauss-Newton passes of the linearised solver suffice: the largest rotation "
                "gap to the closed-form solve, relative to WCME's mean rotation error"
            ),
            source="Sec. 2.1",
            paper="2 passes suffice",
            notebook=TABLE1_NOTEBOOK,
            keys=(
                "gauss_newton_gap_deg",
                "gauss_newton_gap_2_passes_per_seed_deg",
                "per_seed",
                *(f"wcme_mean_{a}" for a in ROTATION_AXES),
            ),
            measure=_gauss_newton_measure,
            per_seed=lambda v: [
                gap / (sum(v["per_seed"][f"wcme_mean_{a}"][k] for a in ROTATION_AXES) / len(ROTATION_AXES))
                for k, gap in enumerate(v["gauss_newton_gap_2_passes_per_seed_deg"])
            ],
            rule=Threshold("below", 0.1, 1.0, "gap at 2 passes / WCME's mean error"),
            show=_gauss_newton_show,
        ),
        Claim(
            label="Fig. 2: cos² lowest (iteration axis, paired)",
            claim=(
                "Line fitting, Fig. 2 read with the weight loop's iteration on the x axis and "
                "judged at the loop's end: cos² reaches a lower error than cos, cos⁴ and cos⁸ "
                "on the same trials (cos²'s lowest share of wins against any other power, tied "
                "trials ignored)"
            ),
            source="Fig. 2",
            paper="cos² lowest (cos⁴ similar)",
            notebook="fig02_line_fitting",
            keys=(
                "end_worst_win_share",
                "end_worst_win_share_per_block",
                "end_paired_order",
                "end_tied_share_cos2_cos1",
                "offset_worst_win_share",
            ),
            measure=_key("end_worst_win_share"),
            rule=PAIRED_WINS,
            show=lambda v: (
                f"{format_number(v['end_worst_win_share'])} ({v['end_paired_order']}; "
                f"{v['end_tied_share_cos2_cos1']:.0%} of cos²/cos trials tie)"
            ),
            readings=_fig2_readings,
            per_seed=_key("end_worst_win_share_per_block"),
        ),
        Claim(
            label="Fig. 2: cos² lowest (offset axis, paired)",
            claim=(
                "Line fitting, Fig. 2 read with the outliers' offset on the x axis ({offset_min_sigma:g}"
                "-{offset_max_sigma:g} σ, one closed-form re-weighting, fixed offsets): cos² "
                "reaches a lower error than cos, cos⁴ and cos⁸ on the same trials (cos²'s lowest "
                "share of wins against any other power, tied trials ignored)"
            ),
            source="Fig. 2",
            paper="cos² lowest (cos⁴ similar)",
            notebook="fig02_line_fitting",
            keys=(
                "offset_worst_win_share",
                "offset_worst_win_share_per_block",
                "offset_paired_order",
                "end_worst_win_share",
            ),
            measure=_key("offset_worst_win_share"),
            rule=PAIRED_WINS,
            show=lambda v: f"{format_number(v['offset_worst_win_share'])} ({v['offset_paired_order']})",
            readings=_fig2_readings,
            per_seed=_key("offset_worst_win_share_per_block"),
        ),
        Claim(
            label="Fig. 2: cos² lowest at the loop's best iteration",
            claim=(
                "Line fitting, judged where the iterated weight loop comes closest to the "
                "inlier fit (its lowest median error, iterations 3-8) instead of where it "
                "stops: ratio of cos²'s error to the lowest"
            ),
            source="Fig. 2",
            paper="cos² lowest (cos⁴ similar)",
            notebook="fig02_line_fitting",
            keys=(*(f"lowest_error_cos{p}" for p in POWERS), "lowest_error_best_power"),
            measure=lambda v: _cos2_to_best(v, "lowest"),
            rule=Threshold("below", 1.0, 1.25, "cos² error / lowest error"),
            show=lambda v: _cos2_to_best_show(v, "lowest"),
        ),
        Claim(
            label="Fig. 2: cos and cos⁸ worse than cos²",
            claim=(
                "Line fitting: the flattest (cos) and the steepest (cos⁸) weighting both end "
                "above cos²; the lower of their final errors over cos²'s"
            ),
            source="Fig. 2",
            paper="cos and cos⁸ worse",
            notebook="fig02_line_fitting",
            keys=tuple(f"final_error_cos{p}" for p in POWERS),
            measure=_extremes_over_cos2,
            rule=Threshold("above", 1.0, 0.8, "min(cos, cos⁸ error) / cos² error", strict=True),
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
                "The vertices still used at the fewest lie on the forehead "
                "(share of them on the forehead / upper face)"
            ),
            source="Fig. 5b",
            paper="on the forehead",
            notebook="fig05b_vertices_used",
            keys=("min_used_upper_face_fraction",),
            measure=_key("min_used_upper_face_fraction"),
            rule=Threshold("above", 0.8, 0.5, "share on the upper face"),
        ),
        Claim(
            label="Fig. 6: forehead deforms too",
            claim=(
                "Even the forehead vertices deform (mean normalised deformation level of the "
                "forehead vertices, 1 = the most deformed vertex; it includes the noise and "
                "the error of the motion estimate: the synthetic face's true forehead level is "
                "{true_forehead_level:.2g})"
            ),
            source="Fig. 6",
            paper="some deformation",
            notebook="fig06_deformation_map",
            keys=("forehead_level",),
            measure=_key("forehead_level"),
            rule=Threshold("above", 0.1, 0.03, "forehead level"),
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
    claims += _sequence_claims()
    return claims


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
    """How many claims hold, partly hold and differ."""
    return table["verdict"].value_counts().reindex(list(VERDICTS), fill_value=0)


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
    counts = verdict_counts(table)
    lines += [
        "",
        f"{len(table)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + ".",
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
        "Claims on real data have neither (n/a).",
    ]
    return "\n".join(lines) + "\n"
