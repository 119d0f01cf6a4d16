"""The whole-sequence study's pieces: statistics, fits from the registry, ratios, the grid's breakdown."""

import json
import math

import numpy as np
import pandas as pd
import pytest

import wcme
from wcme import baselines, methods, synthetic
from wcme.studies import sequence_study as study


@pytest.fixture(scope="module")
def sequence():
    return synthetic.make_sequence(np.random.default_rng(2), n_frames=16, rest_frames=4, deform_frames=4)


def test_the_studys_methods_labels_and_colours_come_from_the_registry():
    assert study.METHODS == methods.study("sequence")
    assert study.METHODS[:3] == ("wcme", "sequence", "denoised") and study.METHODS[-1] == "oracle"
    assert study.LABELS["wcme"] == "per-frame WCME" and study.LABELS["forehead"] == "forehead points"
    assert study.COLORS["forehead"] == methods.get("predefined").color
    assert set(study.TALKING_FACE_METHODS) <= set(study.LABELS)


def test_axis_errors_are_the_mean_and_max_of_each_rotation_axis(sequence):
    result = wcme.estimate(sequence.reference, sequence.frames)
    errors = study.axis_errors(sequence, result)
    table = sequence.pose_errors(result)
    assert len(errors) == 6
    assert errors[("mean", "rot y [deg]")] == table["rot y [deg]"].mean()
    assert errors[("max", "rot z [deg]")] == table["rot z [deg]"].max()


def test_fits_go_through_the_registry_with_the_sequences_inputs(sequence):
    results = study.fit_all(sequence, ("oracle", "denoised"))
    oracle = baselines.fit_oracle(sequence.reference, sequence.frames, sequence.rigid_mask)
    np.testing.assert_array_equal(results["oracle"].rotation, oracle.rotation)
    denoised = wcme.estimate_sequence(sequence.reference, sequence.frames, method="denoised")
    np.testing.assert_array_equal(results["denoised"].rotation, denoised.rotation)
    chosen = np.flatnonzero(sequence.rigid_mask)[:30]
    forehead = study.fit_one("forehead", sequence, predefined=chosen)
    np.testing.assert_array_equal(
        forehead.rotation, baselines.fit_points(sequence.reference, sequence.frames, chosen).rotation
    )


def test_ratios_to_the_oracle_divide_seed_by_seed():
    index = pd.MultiIndex.from_product([[0, 1], ["wcme", "oracle"]], names=["seed", "method"])
    columns = pd.MultiIndex.from_tuples(
        [("mean", "rot x [deg]"), ("max", "rot x [deg]"), ("min points used", "")]
    )
    table = pd.DataFrame(
        [[2.0, 4.0, 9], [1.0, 2.0, 9], [3.0, 3.0, 9], [3.0, 1.0, 9]], index=index, columns=columns
    )
    ratios = study.ratios_to_oracle(table)
    assert list(ratios.columns) == list(columns[:2])
    assert ratios.loc[(0, "wcme")].tolist() == [2.0, 2.0] and ratios.loc[(1, "wcme")].tolist() == [1.0, 3.0]
    assert study.worst_by_seed(ratios, "wcme", (0, 1)) == {"0": 2.0, "1": 3.0}


def test_models_and_their_names():
    models = study.models({"0°": 0.0, "90°": 90.0}, (0.2, 0.7))
    assert models[("90°", 0.7)] == dict(offset_direction_deg=90.0, width=0.7, height=pytest.approx(1.05))
    assert len(models) == 4
    assert study.model_name(("30° (default)", 0.2)) == "30deg_0.2m"


def test_breakdown_is_the_first_fraction_whose_worst_replicate_exceeds_the_goal():
    grid = pd.DataFrame(
        {
            "offsets": ["in plane"] * 6,
            "flexible fraction": [0.1, 0.1, 0.5, 0.5, 0.8, 0.8],
            "replicate": [0, 1] * 3,
            "method": ["sequence"] * 6,
            "worst ratio": [1.0, 1.2, 1.1, 1.6, 1.4, 2.0],
        }
    )
    assert study.breakdown_fraction(grid, "in plane", "sequence", 1.5) == 0.5
    assert math.isnan(study.breakdown_fraction(grid, "in plane", "sequence", 2.0))


def test_choose_takes_the_candidate_with_the_lowest_worst_ratio(sequence):
    sequences = {0: sequence}
    oracle = study.oracle_errors(sequences)
    candidates = [dict(rounds=1), dict(rounds=1, false_rejections=10.0)]
    scores = [study.worst_ratio(c, sequences, oracle) for c in candidates]
    chosen, table, worst = study.choose(candidates, sequences, oracle)
    assert scores[0] != scores[1]
    assert chosen == candidates[int(np.argmin(scores))] and worst == min(scores)
    assert table.tolist() == scores


def test_the_rule_is_checked_against_the_package_defaults():
    defaults = study.package_defaults()
    energy = {"false_rejections": defaults["false_rejections"]}
    denoised = {
        "method": "denoised",
        "passes": defaults["passes"],
        "smooth_frames": defaults["smooth_frames"],
    }
    assert study.rule_matches_defaults(energy, denoised)
    assert not study.rule_matches_defaults(energy, {**denoised, "passes": defaults["passes"] + 1})


def _benchmark_file(tmp_path, *, dated=True):
    timing = {
        "n_frames": 2000,
        "n_points": 651,
        "methods": {
            "wcme.estimate": {"seconds": 0.5},
            "wcme.estimate_sequence": {"seconds": 2.0},
            'wcme.estimate_sequence, method="denoised"': {"seconds": 4.0},
        },
    }
    if dated:
        timing["machine"] = {"date": "2026-12-18"}
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"speed": {}, "sequence": timing}))
    return path


def test_the_speed_reading_is_the_benchmarks_ratio_of_times_in_one_run(tmp_path):
    speed = study.recorded_speed(_benchmark_file(tmp_path))
    assert speed == {
        "speed_share_sequence": 0.25,
        "speed_share_sequence_best": 0.25,
        "speed_share_sequence_median": 0.25,
        "speed_share_sequence_denoised": 0.125,
        "speed_frames": 2000,
        "speed_points": 651,
        "speed_timed_on": "2026-12-18",
    }


@pytest.mark.parametrize("median_sequence, expected", [(2.5, 0.2), (1.6, 0.25)])
def test_the_speed_goal_reads_the_lower_of_the_best_and_the_median_runs_share(
    tmp_path, median_sequence, expected
):
    path = _benchmark_file(tmp_path)
    results = json.loads(path.read_text())
    results["sequence"]["methods"]["wcme.estimate"]["median_seconds"] = 0.5
    results["sequence"]["methods"]["wcme.estimate_sequence"]["median_seconds"] = median_sequence
    path.write_text(json.dumps(results))
    speed = study.recorded_speed(path)
    assert speed["speed_share_sequence_median"] == pytest.approx(0.5 / median_sequence)
    assert speed["speed_share_sequence"] == pytest.approx(expected)


def test_the_speed_reading_says_how_to_get_a_missing_or_undated_timing(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"run `python benchmarks/speed.py`"):
        study.recorded_speed(tmp_path / "absent.json")
    with pytest.raises(ValueError, match=r"no dated estimate_sequence timing.*--sequence-only --write"):
        study.recorded_speed(_benchmark_file(tmp_path, dated=False))
