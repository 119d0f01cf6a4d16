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
        timing["goal_share"] = 0.2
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
        "speed_goal_share": 0.2,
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


def test_points_off_counts_the_flexible_points_kept_and_the_rigid_points_dropped():
    rigid = np.array([True] * 8 + [False] * 4)
    chosen = rigid.copy()
    chosen[[0, 1, 2]] = False  # 3 rigid points dropped
    chosen[[9, 10]] = True  # 2 flexible points kept
    assert study.points_off(chosen, rigid) == 5
    assert study.points_off(rigid, rigid) == 0
    per_frame = np.stack([rigid, chosen, rigid])
    assert study.points_off(per_frame, rigid) == 5  # the largest difference over the frames
    with pytest.raises(ValueError, match="boolean masks"):
        study.points_off(chosen.astype(int), rigid)
    with pytest.raises(ValueError, match="same number of points"):
        study.points_off(chosen[:-1], rigid)


def _fits_choosing(sequence, chosen):
    """Fits of one sequence as synthetic_fits gives them, the default method choosing ``chosen``."""
    return {
        "sequence": baselines.fit_points(sequence.reference, sequence.frames, chosen),
        "oracle": study.fit_one("oracle", sequence),
    }


@pytest.fixture(scope="module")
def thinned(sequence):
    """The truly rigid set less 5 points: a set 5 points from the truth, wrong at random."""
    chosen = sequence.rigid_mask.copy()
    chosen[np.flatnonzero(chosen)[::40][:5]] = False
    return {"model": {2: (sequence, _fits_choosing(sequence, chosen))}}


def test_the_chance_band_of_the_truth_itself_is_exactly_one(sequence):
    fits = {"model": {2: (sequence, _fits_choosing(sequence, sequence.rigid_mask.copy()))}}
    band = study.chance_band(fits, draws=3)
    assert band.loc["model", "points off"] == 0
    assert band.loc["model", ["sequence", "band median", "band quantile"]].tolist() == [1.0, 1.0, 1.0]
    assert not band.loc["model", "above band"]


def test_an_unbiased_set_as_far_from_the_truth_lies_in_a_band_around_one(sequence, thinned):
    band = study.chance_band(thinned, draws=20, seed=1)
    row = band.loc["model"]
    assert row["points off"] == 5
    assert 0.9 < row["band median"] < 1.2  # thinning alone moves the statistic little ...
    assert row["band median"] <= row["band quantile"] <= row["band quantile, worst seed"]
    assert row["band quantile"] > 1.0  # ... but it does move it
    ratios = study.chance_ratios(sequence, 5, 200, np.random.default_rng(0))
    # the set chosen here is one more draw from the same law: not beyond its far tail
    assert row["sequence"] <= np.quantile(ratios, 0.995)
    assert row["above band"] == (row["sequence"] > row["band quantile, worst seed"])


def test_the_chance_draws_are_seeded(thinned):
    first, again = study.chance_band(thinned, draws=5, seed=3), study.chance_band(thinned, draws=5, seed=3)
    pd.testing.assert_frame_equal(first, again)
    other = study.chance_band(thinned, draws=5, seed=4)
    assert other.loc["model", "band median"] != first.loc["model", "band median"]


def test_the_chance_band_says_what_is_wrong_with_its_parameters(sequence, thinned):
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="draws=.*positive whole number"):
            study.chance_band(thinned, draws=bad)
    with pytest.raises(ValueError, match="quantile=.*between 0 and 1"):
        study.chance_band(thinned, quantile=90)
    with pytest.raises(ValueError, match="fits is empty"):
        study.chance_band({})
    with pytest.raises(ValueError, match=r"no \['denoised'\].*choose method="):
        study.chance_band(thinned, method="denoised")
    n_rigid = int(sequence.rigid_mask.sum())
    with pytest.raises(ValueError, match=f"m must be in 0..{n_rigid - 3}"):
        study.chance_ratios(sequence, n_rigid - 2, 1, np.random.default_rng(0))


def test_synthetic_fits_keep_what_the_table_was_computed_from():
    options = dict(n_frames=12, rest_frames=3, deform_frames=3)
    table, fits = study.synthetic_fits((7,), **options)
    pd.testing.assert_frame_equal(table, study.synthetic_table((7,), **options))
    sequence, results = fits[7]
    assert tuple(results) == study.METHODS
    assert (
        table.loc[(7, "sequence"), ("mean", "rot x [deg]")]
        == study.axis_errors(sequence, results["sequence"])[("mean", "rot x [deg]")]
    )


def test_the_chance_bands_share_within_the_goal_and_its_recorded_numbers(sequence, thinned):
    fits = {("30° (default)", 0.2): thinned["model"]}
    band = study.chance_band(fits, draws=10, seed=1, goal=1.1)
    loose = study.chance_band(fits, draws=10, seed=1, goal=10.0)
    assert loose.iloc[0]["band within goal"] == 1.0 and 0.0 <= band.iloc[0]["band within goal"] < 1.0
    values = study.chance_band_headline(band)
    assert values["models_chance_band_median"] == {"30deg_0.2m": band.iloc[0]["band median"]}
    assert values["models_chance_points_off"] == {"30deg_0.2m": 5}
    assert values["chance_band_quantile_highest"] == band.iloc[0]["band quantile"]
    assert values["chance_band_within_goal_lowest"] == band.iloc[0]["band within goal"]
    assert "chance_band_within_goal_lowest" not in study.chance_band_headline(
        band.drop(columns="band within goal")
    )
    assert (
        values["chance_band_above_count"] == int(band.iloc[0]["above band"])
        and values["chance_band_models"] == 1
    )
    json.dumps(values)  # measurements are saved as JSON
