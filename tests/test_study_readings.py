"""The functions that read the studies' results: paired replicates, the paper's setting,
breakdown tables, headline numbers, Fig. 4's counts and cos²'s wins and losses."""

import math

import numpy as np
import pandas as pd
import pytest

from tests.test_robustness import tiny_design
from wcme import linefit, robustness, synthetic, table1


@pytest.fixture(scope="module")
def study():
    design = tiny_design()
    runs = robustness.run_study(np.random.default_rng(7), design)
    return design, runs, robustness.summarise(runs)


def test_per_replicate_pairs_values_in_replicate_order():
    runs = pd.DataFrame(
        {
            "factor": ["power"] * 4,
            "value": [2.0, 2.0, 2.0, 8.0],
            "method": ["wcme"] * 4,
            "replicate": [1, 0, 2, 0],
            "rot_error_deg": [0.2, 0.1, 0.3, 9.0],
        }
    )
    assert robustness.per_replicate(runs, "power", 2.0, "wcme") == [0.1, 0.2, 0.3]
    assert robustness.count_lower([0.1, 0.5, 0.3], [0.2, 0.5, 0.1]) == 1  # a tie counts for neither
    with pytest.raises(ValueError, match="have 2 and 1 entries"):
        robustness.count_lower([1.0, 2.0], [1.0])


def test_the_papers_setting_is_the_noise_sweep_at_one_millimetre(study):
    _, _, summary = study
    rows = summary[(summary.factor == "noise") & (summary.value == 0.001)].set_index("method")
    assert robustness.paper_value(summary, "lts", "rot_ratio") == rows.loc["lts", "rot_ratio_median"]
    table = robustness.at_paper_setting(summary)
    assert list(table.columns) == list(robustness.SETTING_COLUMNS)
    assert table.loc["oracle (truly rigid)", "rot_ratio"] == 1.0  # the oracle over itself
    assert table.loc["LTS", "iterations"] == rows.loc["lts", "iterations_median"]


def test_breakdown_table_writes_percent_or_none(study):
    _, _, summary = study
    table = robustness.breakdown_table(summary, (1.0, 1e9))
    points = robustness.breakdown_points(summary, neighbourhood=1.0)
    expected = "none" if math.isnan(points["all_points"]) else f"{100 * points['all_points']:.0f} %"
    assert table.loc["all points", "≤ 1× oracle"] == expected
    assert set(table["≤ 1e+09× oracle"]) == {"none"}  # nothing leaves so wide a neighbourhood


def test_headline_reads_each_number_from_the_summary(study):
    design, runs, summary = study
    values = robustness.headline(summary, design, runs, neighbourhood=3.0, n_paired_seeds=2)
    assert values["n_seeds"] == 2 and values["breakdown_limit"] == 3.0
    assert values["wcme_iterations"] == robustness.paper_value(summary, "wcme", "iterations")
    for method in robustness.METHODS:
        assert values[f"rot_ratio_paper_setting_{method}"] == robustness.paper_value(
            summary, method, "rot_ratio"
        )
    ratio = robustness.sweep(summary, "flexible_fraction", "rot_ratio")
    assert (
        values["lowest_flexible_fraction_value"] == 30.0 and values["highest_flexible_fraction_value"] == 60.0
    )
    assert values["highest_flexible_fraction_wcme_rot_ratio"] == ratio["wcme"].iloc[-1]
    assert values["wcme_rot_error_power8_per_seed_deg"] == robustness.per_replicate(
        runs, "power", 8.0, "wcme"
    )
    assert values["wcme_best_power"] in (2.0, 8.0)


@pytest.fixture(scope="module")
def short_sequence():
    return synthetic.make_sequence(np.random.default_rng(4), n_frames=24, rest_frames=6, deform_frames=6)


def test_count_ratios_compare_deformed_with_rest_and_the_fewest_with_the_rigid(short_sequence):
    counts = table1.wcme_counts(short_sequence)
    rest = ~short_sequence.deformed
    fewer, floor = table1.count_ratios(short_sequence)
    assert fewer == pytest.approx(counts[~rest].mean() / counts[rest].mean())
    assert floor == pytest.approx(counts.min() / short_sequence.rigid_mask.sum())
    assert fewer < 1  # a deforming frame loses vertices


def test_counts_by_amplitude_reuses_the_main_sequence_for_its_own_peak(short_sequence):
    counts = table1.wcme_counts(short_sequence)
    peak = short_sequence.params["max_deformation"]
    by_peak = table1.counts_by_amplitude(short_sequence, counts, (peak, 0.08), seed=1, n_frames=100)
    assert by_peak[peak][1] is counts and by_peak[peak][0] is short_sequence.amplitude
    wave, other = by_peak[0.08]
    assert len(wave) == len(other) == 100 and wave.max() == pytest.approx(0.08, rel=0.01)


def test_wins_losses_counts_cos2_against_each_other_power():
    errors = {
        1: np.array([1.0, 1.0, 2.0, 3.0]),
        2: np.array([2.0, 1.0, 1.0, 1.0]),
        4: np.array([3.0, 3, 3, 3]),
    }
    # cos² against cos: lower on trials 2 and 3, higher on trial 0, tied on 1
    assert linefit.wins_losses(errors) == {"1": [2, 1], "4": [4, 0]}


@pytest.fixture(scope="module")
def table1_results():
    runs = table1.table1_runs(
        np.random.default_rng(3),
        n_seeds=2,
        methods=("wcme", "oracle"),
        n_frames=12,
        rest_frames=3,
        deform_frames=3,
    )
    return runs, table1.summarise_runs(runs)


def test_recorded_errors_are_the_mean_over_seeds_and_each_seed(table1_results):
    runs, summary = table1_results
    values = table1.recorded_errors(summary, runs)
    assert values["wcme_mean_rot_x_deg"] == summary.loc[("wcme", "mean", "rot x [deg]"), "mean"]
    per_seed = values["per_seed"]["oracle_max_tran_z_m"]
    part = runs[(runs.method == "oracle") & (runs.statistic == "max")].sort_values("seed")
    assert per_seed == part["tran z [m]"].tolist() and len(per_seed) == 2
    assert np.mean(values["per_seed"]["wcme_mean_rot_y_deg"]) == pytest.approx(values["wcme_mean_rot_y_deg"])


def test_oracle_ratio_values_name_each_row_and_statistic():
    ratios = pd.DataFrame({"mean": np.arange(6.0), "max": np.arange(6.0) + 10}, index=table1.TABLE1_COLUMNS)
    values = table1.oracle_ratio_values(ratios)
    assert len(values) == 12
    assert values["wcme_over_oracle_mean_rot_y"] == 1.0 and values["wcme_over_oracle_max_tran_z"] == 15.0


def test_recorded_readings_leave_out_the_paper_consistent_row_and_the_floors_ratios():
    entries = [f"{c}_{s}" for s in ("mean", "max") for c in table1.COMPONENTS]
    columns = entries + [f"{e}_ratio" for e in entries]
    by_reading = pd.DataFrame(1.0, index=["r1", "noise floor", "paper-consistent"], columns=columns)
    reading_runs = pd.DataFrame(
        {"reading": ["r1", "r1", "r1"], "method": ["oracle", "oracle", "wcme"], "seed": [0, 1, 0]}
        | {f"{c}_mean": [1.0, 3.0, 7.0] for c in table1.COMPONENTS}
    )
    recorded = table1.recorded_readings(by_reading, reading_runs, entries)
    assert set(recorded) == {"r1", "noise floor"}
    assert recorded["r1"]["oracle_rot_x_mean"] == 2.0  # mean over the oracle's seeds only
    assert "rot_x_mean_ratio" in recorded["r1"] and "rot_x_mean_ratio" not in recorded["noise floor"]
    assert "oracle_rot_x_mean" not in recorded["noise floor"]
    per_seed = table1.per_seed_entries(reading_runs.iloc[::-1], "r1", ("oracle",), ["rot_x_mean"])
    assert per_seed == {"oracle_rot_x_mean": [1.0, 3.0]}  # in seed order
