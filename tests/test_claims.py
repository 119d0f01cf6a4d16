"""The claims ledger: its columns, the verdict rules on made-up numbers, missing measurements."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from wcme import claims, synthetic
from wcme.claims import Threshold, WithinFactor


def made_up_measurements():
    """A complete, invented set of recorded measurements (no notebook has to have run)."""
    columns = ("rot_x_deg", "rot_y_deg", "rot_z_deg", "tran_x_m", "tran_y_m", "tran_z_m")
    table1 = {
        "model_width_m": 0.2,
        "model_height_m": 0.3,
        "n_seeds": 3,
        "gauss_newton_gap_deg": {"1": 0.01, "2": 1e-6, "3": 1e-9},
        "gauss_newton_gap_2_passes_per_seed_deg": [1e-6, 2e-6],
    }
    for method in ("wcme", "oracle"):
        for stat, scale in (("mean", 1.0), ("max", 4.0)):
            for column, value in (
                ("rot_x_deg", 0.012),
                ("rot_y_deg", 0.013),
                ("rot_z_deg", 0.009),
                ("tran_x_m", 6e-5),
                ("tran_y_m", 6e-5),
                ("tran_z_m", 7e-5),
            ):
                factor = 1.0 if method == "wcme" else 0.9
                table1[f"{method}_{stat}_{column}"] = value * scale * factor
    # the paper's maxima are not exactly 4 × the means: put them in where we want "holds"
    table1.update(
        {
            f"wcme_1m_model_mean_{column}": table1[f"wcme_mean_{column}"]
            for column in ("rot_x_deg", "rot_y_deg", "rot_z_deg", "tran_x_m", "tran_y_m", "tran_z_m")
        }
    )
    table1.update(
        wcme_max_rot_x_deg=0.053,
        wcme_max_rot_y_deg=0.065,
        wcme_max_rot_z_deg=0.042,
        wcme_max_tran_x_m=0.00025,
        wcme_max_tran_y_m=0.00031,
        wcme_max_tran_z_m=0.00032,
    )
    names = ("rot_x", "rot_y", "rot_z", "tran_x", "tran_y", "tran_z")
    reading = {
        f"{n}_{stat}": table1[f"wcme_{stat}_{column}"]
        for n, column in zip(names, columns)
        for stat in ("mean", "max")
    }
    reading.update({f"{k}_ratio": 1.0 for k in list(reading)})
    reading.update({f"oracle_{n}_mean": reading[f"{n}_mean"] for n in names})
    table1.update(
        default_offset_direction_deg=29.9,
        paper_consistent_reading="0.7 m, φ 90°, 10 mm",
        readings={
            "0.7 m, φ 90°, 10 mm": reading,
            "0.2 m, φ 0°, 20 mm": dict(reading),
            "noise floor": {k: v for k, v in reading.items() if not k.endswith("_ratio")},
        },
        per_seed={
            key: [value, value] for key, value in table1.items() if key.startswith(("wcme_", "oracle_"))
        },
        paper_consistent_per_seed={f"wcme_{k}": [v, v] for k, v in reading.items()},
        paper_consistent_choice_entries="rot x mean, rot y mean, rot z mean",
        paper_consistent_choice_seeds=1,
        paper_consistent_held_out_seeds=2,
        paper_consistent_held_out={f"wcme_{k}": v for k, v in reading.items()},
        paper_consistent_held_out_per_seed={f"wcme_{k}": [v, v] for k, v in reading.items()},
        **{f"paper_mean_{n}": v for n, v in zip(names, (0.012, 0.013, 0.009, 6e-5, 6e-5, 7e-5))},
        **{f"noise_floor_mean_{n}": v for n, v in zip(names, (0.01, 0.01, 0.008, 5e-5, 5e-5, 6e-5))},
        noise_floor_per_seed={
            f"{n}_mean": [v, 0.9 * v] for n, v in zip(names, (0.01, 0.01, 0.008, 5e-5, 5e-5, 6e-5))
        },
    )
    return {
        "table1_synthetic_errors": table1,
        "fig02_line_fitting": {
            "final_error_cos1": 0.5,
            "final_error_cos2": 0.1,
            "final_error_cos4": 0.11,
            "final_error_cos8": 0.3,
            "best_power": 2,
            "lowest_error_cos1": 0.08,
            "lowest_error_cos2": 0.05,
            "lowest_error_cos4": 0.055,
            "lowest_error_cos8": 0.2,
            "lowest_error_best_power": 2,
            "end_tied_share_cos2_cos1": 0.5,
            "end_wins_losses_cos2": {"1": [60, 20], "4": [55, 25], "8": [70, 10]},
            "end_wins_losses_cos2_per_block": [{"1": [30, 10], "4": [28, 12], "8": [35, 5]}] * 2,
            "lowest_wins_losses_cos2": {"1": [60, 20], "4": [55, 25], "8": [70, 10]},
            "offset_wins_losses_cos2": {"1": [300, 100], "4": [250, 150], "8": [390, 10]},
            "offset_wins_losses_cos2_per_block": [{"1": [150, 50], "4": [125, 75], "8": [195, 5]}] * 2,
            "offset_min_sigma": 3,
            "offset_max_sigma": 30,
        },
        "fig04_vertex_counts": {
            "min_vertices_used": 400,
            "rigid_vertex_count": 315,
            "mean_used_at_rest": 640.0,
            "mean_used_deformed": 520.0,
            "deformed_over_rest_by_reading": {"a": 0.8, "b": 0.9},
            "deformed_over_rest_per_seed": [0.8, 0.81],
            "fewest_over_rigid_by_reading": {"a": 1.2, "b": 1.1},
            "fewest_over_rigid_per_seed": [1.2, 1.3],
        },
        "fig05a_deformation_error": {
            "wcme_mean_distance_mm": 1.0,
            "predefined_mean_distance_mm": 1.0,
            "pause_residual_mm": 0.5,
            "wcme_pose_error_deg": 0.2,
            "true_pause_residual_mm": 0.5,
            "noise_only_mean_distance_mm": 0.45,
            "predefined_pose_error_deg": 0.3,
        },
        "fig05b_vertices_used": {
            "used_in_pauses_mean": 40.0,
            "used_at_peaks_mean": 20.0,
            "min_used": 12,
            "n_vertices": 41,
            "min_used_upper_face_fraction": 0.95,
            "min_used_forehead_fraction": 0.9,
            "min_used_forehead": 11,
            "frames_using_all_vertices": 12,
            "n_frames": 950,
            "used_in_pauses_max": 41,
        },
        "fig06_deformation_map": {
            "forehead_level": 0.15,
            "mouth_level": 0.8,
            "true_forehead_level": 0.1,
            "max_forehead_level": 0.3,
            "noise_only_forehead_levels": [0.05 + 0.001 * k for k in range(39)],
            "noise_only_forehead_level": 0.069,
            "noise_only_forehead_level_max": 0.088,
            "noise_only_draws": 39,
        },
        "beyond_robustness": {
            "n_seeds": 8,
            "n_paired_seeds": 8,
            "n_frames": 24,
            "wcme_over_predefined_rot_error": 1.0,
            "wcme_rot_error_paper_setting_deg": 0.2,
            "predefined_rot_error_paper_setting_deg": 0.2,
            "wcme_rot_error_paper_setting_per_seed_deg": [0.2] * 8,
            "predefined_rot_error_paper_setting_per_seed_deg": [0.21] * 8,
            "rot_ratio_paper_setting_wcme": 1.1,
            **{f"wcme_rot_error_power{p}_per_seed_deg": [0.1 * (1 + (p != 2))] * 8 for p in (1, 2, 4, 8)},
            **{f"wcme_rot_ratio_power{p}": 1 + (p != 2) for p in (1, 2, 4, 8)},
        },
        "fig07_eigen_reconstruction": {
            "error_k1_mm": 1.0,
            "error_k2_mm": 0.6,
            "error_k3_mm": 0.42,
            "error_k8_mm": 0.26,
            "first_k_below_0p3mm": 8,
            "noise_floor_mm": 0.1,
        },
        "real_animface_markers": {
            key: value
            for clip in claims.REAL_CLIPS
            for key, value in {
                f"{clip}_median_angle_to_skull_deg": 0.8,
                f"{clip}_floor_hits": 0,
                f"{clip}_min_markers_used": 10,
                f"{clip}_mean_residual_wcme_mm": 1.0,
                f"{clip}_mean_residual_skull_mm": 1.1,
                f"{clip}_error_k3_mm": 0.4,
                f"{clip}_error_k8_mm": 0.3,
                f"{clip}_first_k_below_0p3mm": 7,
            }.items()
        },
        "real_grid_speech": made_up_speech(),
        "beyond_sequence": {
            "out_of_plane_worst_ratio_sequence": 1.05,
            "out_of_plane_worst_ratio_wcme": 5.0,
            "out_of_plane_worst_ratio_sequence_by_seed": {"3": 1.0, "4": 1.05},
            "in_plane_worst_ratio_sequence_by_seed": {"3": 1.0, "4": 0.98},
            "in_plane_worst_ratio_sequence": 1.0,
            "in_plane_worst_ratio_wcme": 1.4,
            "grid_worst_ratio_sequence_out_of_plane": 1.08,
            "grid_worst_ratio_wcme_out_of_plane": 9.0,
            "grid_worst_ratio_sequence_in_plane": 1.02,
            "grid_worst_ratio_wcme_in_plane": 2.3,
            "talking_face_error_sequence_deg": 0.03,
            "talking_face_error_wcme_deg": 0.05,
            "talking_face_error_forehead_deg": 0.08,
            "models_worst_ratio_sequence": {
                "0deg_0.2m": 1.05,
                "0deg_0.7m": 1.08,
                "30deg_0.2m": 1.02,
                "30deg_0.7m": 1.0,
                "90deg_0.2m": 1.01,
                "90deg_0.7m": 1.0,
            },
            "models_max_worst_ratio_sequence": 1.08,
            "models_max_worst_ratio_wcme": 36.0,
            "models_max_worst_ratio_denoised": 22.0,
            "models_max_worst_ratio_sequence_half": 30.0,
            "chance_band_median_lowest": 1.08,
            "chance_band_median_highest": 1.11,
            "chance_band_quantile_percent": 90,
            "chance_band_above_count": 0,
            "chance_band_models": 6,
            "rule_matches_defaults": True,
            "chosen_options": "false_rejections=0.1",
            "chosen_options_denoised": "passes=1, smooth_frames=5",
            "tuning_worst_ratio_chosen": 1.06,
            "speed_share_sequence": 0.35,
            "speed_share_sequence_best": 0.36,
            "speed_share_sequence_median": 0.35,
            "speed_share_sequence_denoised": 0.3,
            "speed_frames": 2000,
            "speed_points": 651,
            "speed_timed_on": "2026-12-18",
        },
        "beyond_sequence_real": {
            "jitter_cutoff_hz": 5.0,
            "animface_worst_jitter_over_skull": 1.2,
            "grid_n_clips": 7,
            "grid_jitter_ratio_sequence": 0.95,
            "grid_distance_ratio_sequence": 1.0,
            **{
                key: value
                for clip in claims.REAL_CLIPS
                for key, value in {
                    f"{clip}_jitter_sequence_deg": 0.01,
                    f"{clip}_jitter_wcme_deg": 0.05,
                    f"{clip}_jitter_skull_deg": 0.02,
                    f"{clip}_median_angle_sequence_deg": 0.45,
                    f"{clip}_median_angle_wcme_deg": 0.5,
                }.items()
            },
        },
    }


def made_up_speech():
    """Invented measurements of the real-speech notebook, all on the paper's side."""
    return {
        "n_clips": 7,
        "n_procrustes": 33,
        "eye_corner_distance_cm": 9.0,
        "peak_share": 0.2,
        "wcme_mean_distance_mm": 1.2,
        "mediapipe_mean_distance_mm": 1.2,
        "used_widest_lips_mean": 200.0,
        "used_narrowest_lips_mean": 280.0,
        "clips_fewer_used_at_widest": 7,
        "mean_map_mouth_level": 0.5,
        "mean_map_forehead_level": 0.15,
        "clips_mouth_above_forehead": 7,
        "frame0_mean_map_mouth_level": 0.5,
        "frame0_mean_map_forehead_level": 0.2,
        "clips_mouth_above_forehead_frame0": 7,
        "error_k3_mm_mean": 0.42,
        "error_k8_mm_mean": 0.26,
        "first_k_below_0p3mm_median": 8.0,
        "first_k_below_0p3mm_min": 6,
        "first_k_below_0p3mm_max": 9,
        "median_angle_wcme_mediapipe_deg": 0.3,
    }


def test_ledger_has_the_columns_and_a_row_for_every_claim():
    table = claims.ledger(made_up_measurements())
    assert (
        tuple(table.columns[:9])
        == claims.COLUMNS
        == (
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
    )
    assert len(table) == len(claims.default_claims())
    assert set(table["verdict"]) <= set(claims.VERDICTS)
    for source in ("Fig. 2", "Fig. 4", "Fig. 5a", "Fig. 5b", "Fig. 6", "Fig. 7"):
        assert (table["source"] == source).any(), source
    assert table["claim"].is_unique
    assert table["label"].is_unique and all(c.label for c in claims.default_claims())
    assert set(table["kind"]) == set(claims.KINDS)
    real = table["notebook"].isin(["real_animface_markers", "real_grid_speech"])
    assert (table.loc[real, "kind"] == "stand-in").all() and (table.loc[~real, "kind"] == "paper").all()


def test_the_papers_own_numbers_hold():
    table = claims.ledger(made_up_measurements())
    assert (table["verdict"] == "holds").all(), table.loc[
        table["verdict"] != "holds", ["claim", "measured", "verdict"]
    ]


def test_table1_claims_name_the_model_size_they_ran_on():
    table = claims.ledger(made_up_measurements())
    rows = table[table["source"] == "Table 1"].head(12)
    assert rows["claim"].str.contains("our model is 0.2 × 0.3 m").all()
    assert rows["claim"].str.contains("the paper gives neither").all()
    assert list(rows["paper"][:3]) == ["0.012", "0.013", "0.009"]


def test_verdicts_follow_the_numbers():
    values = made_up_measurements()
    values["table1_synthetic_errors"]["wcme_mean_rot_x_deg"] = 0.06  # 5x the paper's 0.012
    values["table1_synthetic_errors"]["wcme_mean_rot_y_deg"] = 0.026  # 2x
    values["fig07_eigen_reconstruction"]["first_k_below_0p3mm"] = None  # never below
    values["fig04_vertex_counts"]["min_vertices_used"] = 315  # reaches the rigid count
    values["fig02_line_fitting"]["end_wins_losses_cos2"]["4"] = [20, 60]  # cos4 beats cos2
    table = claims.ledger(values).set_index("claim")
    verdict = table["verdict"]
    rot_x = next(c for c in verdict.index if "mean absolute error of rot x" in c)
    rot_y = next(c for c in verdict.index if "mean absolute error of rot y" in c)
    assert verdict[rot_x] == "differs" and verdict[rot_y] == "partly"
    first_k = next(c for c in verdict.index if "from 8 eigenvectors on" in c)
    assert verdict[first_k] == "differs" and table.loc[first_k, "measured"] == "never"
    rigid_count = next(c for c in verdict.index if "never falls" in c)
    assert verdict[rigid_count] == "partly"
    cos2 = next(c for c in verdict.index if "judged at the loop's end" in c)
    assert verdict[cos2] == "differs"
    assert table.loc[cos2, "verdict_range"] == (
        "differs at the iteration axis (loop's end); holds at the offset axis (one re-weighting)"
    )


def test_missing_measurements_name_notebook_and_key():
    values = made_up_measurements()
    del values["fig07_eigen_reconstruction"]
    del values["fig04_vertex_counts"]["rigid_vertex_count"]
    with pytest.raises(claims.MissingMeasurementError) as error:
        claims.ledger(values)
    message = str(error.value)
    assert (
        "notebooks/fig07_eigen_reconstruction.ipynb (nothing recorded: figures/measurements/"
        "fig07_eigen_reconstruction.json does not exist): error_k3_mm, noise_floor_mm, error_k8_mm"
    ) in message
    assert (
        "notebooks/fig04_vertex_counts.ipynb (recorded, but without these keys): rigid_vertex_count"
    ) in message
    assert "python3 tasks.py figures" in message
    assert ("fig04_vertex_counts", "rigid_vertex_count") in claims.missing_measurements(values)


def test_a_key_used_only_in_the_claim_text_is_required_too():
    values = made_up_measurements()
    del values["table1_synthetic_errors"]["model_width_m"]
    assert ("table1_synthetic_errors", "model_width_m") in claims.missing_measurements(values)


def test_markdown_has_every_row_and_states_each_rule():
    table = claims.ledger(made_up_measurements())
    text = claims.to_markdown(table)
    lines = text.splitlines()
    assert lines[0].startswith(
        "| claim | kind | source | paper | measured | verdict | verdict range | "
        "stable over seeds | rule | notebook |"
    )
    body = [line for line in lines[2:] if line.startswith("| ")]
    assert len(body) == len(table)
    n_rules = table["rule"].nunique()
    for number in range(1, n_rules + 1):
        assert f"- **R{number}**: " in text
    assert f"- **R{n_rules + 1}**" not in text
    kinds = table["kind"].value_counts()
    assert (
        f"{kinds['paper']} claims of the paper on its kind of data: {kinds['paper']} holds, 0 partly, "
        f"0 differs, 0 not resolved. {kinds['stand-in']} claims of the paper on stand-in real data:"
    ) in text
    assert "| claim | kind | source |" in text
    with pytest.raises(ValueError, match="no 'rule' column"):
        claims.to_markdown(table.drop(columns="rule"))


def test_markdown_escapes_pipes():
    table = claims.ledger(made_up_measurements()).head(1).copy()
    table.loc[0, "claim"] = "a | b"
    assert "a \\| b" in claims.to_markdown(table)


@pytest.mark.parametrize(
    "measured, verdict",
    [
        (0.012, "holds"),
        (0.015, "holds"),
        (0.0096, "holds"),
        (0.0151, "partly"),
        (0.037, "partly"),
        (0.0038, "partly"),
        (0.04, "differs"),
        (0.001, "differs"),
        (0.0, "differs"),
        (-1.0, "differs"),
        (None, "differs"),
    ],
)
def test_within_factor_rule(measured, verdict):
    assert WithinFactor(1.25, math.sqrt(10)).verdict(measured, 0.012) == verdict


@given(st.floats(1e-6, 1e6), st.floats(1e-6, 1e6))
def test_within_factor_is_symmetric_in_the_ratio(paper, factor):
    rule = WithinFactor(1.25, math.sqrt(10))
    assert rule.verdict(paper * factor, paper) == rule.verdict(paper / factor, paper)


def test_threshold_rules():
    below = Threshold("below", 1.25, 2.0, "ratio")
    assert [below.verdict(x) for x in (0.5, 1.25, 1.5, 2.0, 2.1, None)] == [
        "holds",
        "holds",
        "partly",
        "partly",
        "differs",
        "differs",
    ]
    above = Threshold("above", 1.0, 0.9, "ratio", strict=True)
    assert [above.verdict(x) for x in (1.2, 1.0, 0.95, 0.9, 0.5)] == [
        "holds",
        "partly",
        "partly",
        "differs",
        "differs",
    ]
    assert above.describe() == "ratio: holds if > 1, partly if > 0.9, differs otherwise"


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Threshold("sideways", 1, 2, "x"), "direction"),
        (lambda: Threshold("below", 2, 1, "x"), "looser"),
        (lambda: Threshold("above", 1, 2, "x"), "looser"),
        (lambda: WithinFactor(2.0, 1.5), "holds <= partly"),
    ],
)
def test_bad_rules_are_refused(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_rules_describe_themselves():
    text = claims.PAPER_NUMBER.describe()
    assert "factor 1.25" in text and "3.16" in text
    assert "≤ 1.25" in claims.AS_GOOD_AS.describe()


def test_format_number():
    assert [claims.format_number(v) for v in (0.012, 6e-05, 0.0, 1234.5, None, 3)] == [
        "0.012",
        "6e-05",
        "0",
        "1.23e+03",
        "none",
        "3",
    ]


def test_numeric_comparisons_are_the_claims_with_a_paper_number():
    values = made_up_measurements()
    values["fig07_eigen_reconstruction"]["error_k3_mm"] = 0.84
    table = claims.numeric_comparisons(values)
    numeric = [c for c in claims.default_claims() if not isinstance(c.paper, str)]
    assert len(table) == len(numeric) and list(table["label"]) == [c.label for c in numeric]
    row = table[table["label"] == "Fig. 7, error with 3 eigenvectors [mm]"].iloc[0]
    assert row["measured"] / row["paper"] == pytest.approx(2.0) and row["verdict"] == "partly"
    assert table["label"].str.startswith("Table 1, mean rot x").any()


def test_real_speech_claims_compute_their_verdicts():
    values = made_up_measurements()
    speech = values["real_grid_speech"]
    speech.update(
        frame0_mean_map_forehead_level=0.4,
        clips_mouth_above_forehead_frame0=5,
        error_k3_mm_mean=1.5,
        median_angle_wcme_mediapipe_deg=4.0,
        used_widest_lips_mean=280.0,
        first_k_below_0p3mm_median=None,
    )
    table = claims.ledger(values).set_index("label")
    speech_rows = table[table["notebook"] == "real_grid_speech"]
    # One row per real-speech claim, none dropped or repeated.
    declared = [c.label for c in claims.default_claims() if c.notebook == "real_grid_speech"]
    assert sorted(speech_rows.index) == sorted(declared)
    assert speech_rows["claim"].str.contains("7 GRID talkers").all()
    verdict = speech_rows["verdict"]
    assert verdict["Real speech, Fig. 6 with frame 0 as reference"] == "partly"  # ratio 1.25
    assert "5 of 7 clips" in speech_rows.loc["Real speech, Fig. 6 with frame 0 as reference", "measured"]
    assert verdict["Real speech, Fig. 7: error with 3 shapes [mm]"] == "differs"  # 3.6x
    assert verdict["Real speech: angle WCME to MediaPipe-33 [deg]"] == "differs"
    assert verdict["Real speech, Fig. 5b: fewer used at wide-open lips"] == "partly"  # ratio 1
    assert verdict["Real speech, Fig. 7: fewest shapes below 0.3 mm"] == "differs"
    assert speech_rows.loc["Real speech, Fig. 7: fewest shapes below 0.3 mm", "measured"] == "never"
    assert verdict["Real speech, Fig. 5a: distance WCME / MediaPipe-33"] == "holds"
    assert "approximate mm" in speech_rows.loc["Real speech, Fig. 7: error with 8 shapes [mm]", "claim"]


def _claim(**options):
    return claims.Claim(
        claim="made-up",
        source="Fig. 0",
        paper=1.0,
        notebook="nb",
        keys=("x",),
        measure=lambda v: v["x"],
        rule=claims.PAPER_NUMBER,
        **options,
    )


def test_stable_over_seeds_follows_the_per_seed_verdicts():
    assert _claim(per_seed=lambda v: [1.0, 1.1]).stable_over_seeds({"x": 1}) == "yes"
    assert _claim(per_seed=lambda v: [1.0, 2.0]).stable_over_seeds({"x": 1}) == "no"  # holds, partly
    assert _claim().stable_over_seeds({"x": 1}) == "n/a (one seed measured)"
    assert _claim(data="real").stable_over_seeds({"x": 1}) == "n/a (real data)"


def test_verdict_range_lists_few_readings_and_counts_many():
    few = _claim(readings=lambda v: {"a": 1.0, "b": 5.0})
    assert few.verdict_range({"x": 1}) == "holds at a; differs at b"
    many = _claim(readings=lambda v: {f"r{i}": value for i, value in enumerate((1, 1, 2, 9, 9))})
    assert many.verdict_range({"x": 1}) == (
        "holds in 2, partly in 1, differs in 2 of 5 readings (e.g. holds at r0; partly at r2; differs at r3)"
    )
    assert _claim().verdict_range({"x": 1}) == "holds (one reading measured)"
    with pytest.raises(ValueError, match="real data"):
        _claim(data="real", per_seed=lambda v: [1.0])


def test_every_generated_claim_gets_both_columns_and_real_ones_say_so():
    table = claims.ledger(made_up_measurements())
    real = table["notebook"].isin(["real_animface_markers", "real_grid_speech"])
    assert (table.loc[real, ["verdict_range", "stable_over_seeds"]] == claims.REAL_DATA).all().all()
    assert table.loc[~real, "verdict_range"].str.len().gt(0).all()
    assert table.loc[~real, "stable_over_seeds"].isin(["yes", "no", "n/a (one seed measured)"]).all()
    table1 = table[table["source"] == "Table 1"]
    assert table1["stable_over_seeds"].isin(["yes", "no"]).all()
    # Every per-entry claim (mean and max of each column, ours and the paper-consistent reading)
    # names the readings it was measured at.
    per_entry = table1[table1["label"].str.contains(r"\b(?:mean|max) (?:rot|tran)")]
    assert len(per_entry) == 2 * 2 * len(synthetic.TABLE1_COLUMNS)
    assert per_entry["verdict_range"].str.contains("at 0.7 m, φ 90°, 10 mm").all()


def test_the_saved_ledger_follows_from_the_recorded_numbers():
    from pathlib import Path

    import pandas as pd

    from wcme import measurements

    for name, rows in (("claims", claims.default_claims()), ("goals", claims.default_goals())):
        saved = Path(__file__).resolve().parents[1] / "figures" / f"{name}.csv"
        if not saved.exists():
            pytest.skip(f"figures/{name}.csv has not been written yet (run python3 tasks.py figures)")
        recomputed = claims.ledger(measurements.load(), rows)[list(claims.COLUMNS)]
        on_file = pd.read_csv(saved, dtype=str, keep_default_na=False)
        assert list(on_file.columns) == list(claims.COLUMNS)
        pd.testing.assert_frame_equal(on_file, recomputed.astype(str), check_dtype=False)


def test_sequence_goals_follow_the_numbers():
    values = made_up_measurements()
    assert set(claims.goals(values)["verdict"]) == {"holds"}
    values["beyond_sequence"]["models_max_worst_ratio_sequence"] = 1.3  # within 1.5x: partly
    values["beyond_sequence"]["grid_worst_ratio_sequence_in_plane"] = 1.6  # the grid's goal is 1.5x
    values["beyond_sequence"]["talking_face_error_sequence_deg"] = 0.05  # equal to WCME: not below
    values["beyond_sequence_real"]["jaw_median_angle_sequence_deg"] = 0.7  # 1.4x WCME's: differs
    values["beyond_sequence_real"]["cheeks_median_angle_sequence_deg"] = 0.5  # equal: not below
    values["beyond_sequence_real"]["grid_distance_ratio_sequence"] = 1.01  # a little worse: partly
    values["beyond_sequence_real"]["animface_worst_jitter_over_skull"] = 2.5
    values["beyond_sequence"]["speed_share_sequence"] = 0.19  # below a fifth: no partly
    table = claims.goals(values).set_index("label")["verdict"]
    assert table["Sequence WCME: synthetic models / oracle"] == "partly"
    assert table["Sequence WCME: robustness grid (in-plane) / oracle"] == "partly"
    assert table["Sequence WCME: robustness grid (out-of-plane) / oracle"] == "holds"
    assert table["Sequence WCME: talking-face pose error / best other"] == "partly"
    assert table["Sequence WCME: real jaw agreement / WCME's"] == "differs"
    assert table["Sequence WCME: real cheeks agreement / WCME's"] == "partly"
    assert table["Sequence WCME: real eyebrows jitter / WCME's"] == "holds"
    assert table["Sequence WCME: real speech distance / MediaPipe's weights"] == "partly"
    assert table["Sequence WCME: real speech jitter / MediaPipe's weights"] == "holds"
    assert table["Sequence WCME: real jitter / skull fit's (stretch)"] == "differs"
    assert table["Sequence WCME: throughput / per-frame WCME's"] == "differs"


@pytest.mark.parametrize("matches, verdict, shown", [(True, "holds", "yes"), (False, "differs", "no")])
def test_the_options_goal_holds_only_when_the_defaults_are_the_rules_choice(matches, verdict, shown):
    values = made_up_measurements()
    values["beyond_sequence"]["rule_matches_defaults"] = matches
    row = claims.goals(values).set_index("label").loc["Sequence WCME: options chosen on the tuning seeds"]
    assert row["verdict"] == verdict
    assert row["measured"] == f"{shown} (energy: false_rejections=0.1; denoised: passes=1, smooth_frames=5)"


@pytest.mark.parametrize("share, verdict", [(0.2, "holds"), (0.1999, "differs")])
def test_the_speed_goal_holds_from_a_fifth_of_per_frame_throughput_on(share, verdict):
    values = made_up_measurements()
    values["beyond_sequence"]["speed_share_sequence"] = share
    table = claims.goals(values).set_index("label")
    row = table.loc["Sequence WCME: throughput / per-frame WCME's"]
    assert row["verdict"] == verdict
    assert "2000 frames x 651 points" in row["claim"] and "timed on 2026-12-18" in row["claim"]
