"""The claims of the paper in the ledger: each :class:`~wcme.claim_rules.Claim` declared, with its rule.

:func:`default_claims` lists them in the paper's order; :data:`NOT_CLAIMS`
names the recorded comparisons with the paper that are deliberately not
ledger rows, each with its reason. The rules are :mod:`wcme.claim_rules`;
the evaluation, :mod:`wcme.claims`.
"""

from __future__ import annotations

import math

from .claim_rules import (
    AboveNoise,
    AgainstFloor,
    Claim,
    PassesNeeded,
    SignTest,
    Threshold,
    WithinFactor,
    format_number,
    p_value_text,
    sign_tests_text,
    wins_losses,
)
from .claim_rules import measured_key as _key
from .claim_rules import measured_ratio as _ratio

# --- the claims ---------------------------------------------------------------------------

#: A number the paper states: within 25 % holds, within the same order of magnitude partly.
PAPER_NUMBER = WithinFactor(holds=1.25, partly=math.sqrt(10.0))

#: "About as good as": our error at most 25 % above the other's holds, at most twice partly.
AS_GOOD_AS = Threshold("below", 1.25, 2.0, "ratio of WCME's error to the other method's")

#: "Fewer": the ratio at most 0.99 (at least 1 % fewer) holds, below 1 partly.
FEWER = Threshold("below", 0.99, 1.0, "ratio of vertex counts (deformed or peak / rest or pause)")

#: "Below 0.3 mm from 8 eigenvectors on": by 8 holds, by twice as many partly.
FIRST_K_BELOW = Threshold("below", 8, 16, "fewest eigenvectors below 0.3 mm")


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
        f"at most {values['noise_only_forehead_level_max']:.4f}; {p_value_text(p)})"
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
