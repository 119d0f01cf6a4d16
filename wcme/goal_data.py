"""The workbook's own goals beyond the paper (``figures/goals.csv``), declared like claims.

Each is a :class:`~wcme.claim_rules.Claim` with ``kind="goal"``, listed by
:func:`default_goals`; :mod:`wcme.claims` evaluates them (:func:`wcme.claims.goals`).
"""

from __future__ import annotations

from .claim_data import REAL_CLIPS
from .claim_rules import (
    GOAL,
    Claim,
    Threshold,
    format_number,
)
from .claim_rules import measured_key as _key
from .claim_rules import measured_ratio as _ratio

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

#: Options chosen by the stated rule: 1 when the package defaults are the rule's choice, else 0.
RULE_CHOSE_DEFAULTS = Threshold("above", 1.0, 1.0, "1 if the package defaults are the rule's choice, else 0")

#: The speed goal: at least a fifth of per-frame WCME's throughput (no partly).
SEQUENCE_SPEED = Threshold("above", 0.2, 0.2, "estimate_sequence's throughput over wcme.estimate's")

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
    (tests/test_sequence.py). The speed goal reads what ``benchmarks/speed.py``
    measured (:func:`wcme.studies.sequence_study.recorded_speed`).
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
                "{models_max_worst_ratio_denoised:.3g}, the energy test with its earlier search "
                "for the pose error: {models_max_worst_ratio_sequence_half:.3g}; least squares on "
                "sets as far from the truly rigid one, wrong at random with no bias: median "
                "{chance_band_median_lowest:.2f}-{chance_band_median_highest:.2f} over the models, "
                "the default above their {chance_band_quantile_percent} % quantile on "
                "{chance_band_above_count} of {chance_band_models})"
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
    claims.append(
        Claim(
            kind=GOAL,
            label="Sequence WCME: options chosen on the tuning seeds",
            claim=(
                "No hand-set options: the options of both sequence methods that have no answer "
                "before looking at data are those the notebook's rule (the lowest worst ratio to "
                "the oracle on the tuning seeds, {tuning_worst_ratio_chosen:.3g}) chooses, and the "
                "package's defaults follow it (the cuts themselves follow from noise models, as "
                "the docstrings state)"
            ),
            source=source,
            paper="goal: the defaults are the rule's choice",
            notebook=notebook,
            keys=("rule_matches_defaults", "chosen_options", "chosen_options_denoised"),
            measure=lambda v: float(bool(v["rule_matches_defaults"])),
            rule=RULE_CHOSE_DEFAULTS,
            show=lambda v: (
                f"{'yes' if v['rule_matches_defaults'] else 'no'} (energy: {v['chosen_options']}; "
                f"denoised: {v['chosen_options_denoised']})"
            ),
        )
    )
    claims.append(
        Claim(
            kind=GOAL,
            label="Sequence WCME: throughput / per-frame WCME's",
            claim=(
                "Speed: estimate_sequence's throughput at least a fifth of wcme.estimate's on the "
                "benchmark's synthetic sequence ({speed_frames} frames x {speed_points} points; "
                "benchmarks/speed.py, timed on {speed_timed_on}; the lower of the best runs' "
                "{speed_share_sequence_best:.2f} and the median runs' {speed_share_sequence_median:.2f}; "
                "the denoised method: {speed_share_sequence_denoised:.2g})"
            ),
            source=source,
            paper="goal: ≥ 0.2",
            notebook=notebook,
            keys=("speed_share_sequence",),
            measure=_key("speed_share_sequence"),
            rule=SEQUENCE_SPEED,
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


def default_goals() -> list[Claim]:
    """The workbook's own goals beyond the paper (``figures/goals.csv``), declared like claims.

    Each is a :class:`Claim` with ``kind="goal"``; add a goal by adding it to
    this list (or to a function whose list is added here).
    """
    return [*_sequence_goals()]
