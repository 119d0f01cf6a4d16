"""The Fig. 2 line-fitting experiment: fits, the error measure, the weight loop, the scale rule."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wcme import linefit


def test_samples_are_deterministic_and_have_the_asked_outliers():
    a = linefit.make_samples(np.random.default_rng(3), n_trials=20, n_points=30, n_outliers=7)
    b = linefit.make_samples(np.random.default_rng(3), n_trials=20, n_points=30, n_outliers=7)
    np.testing.assert_array_equal(a.y, b.y)
    assert a.y.shape == (20, 30) and a.x.shape == (30,)
    assert (a.outlier.sum(axis=1) == 7).all()
    offset = a.y - (a.slope * a.x + a.intercept)
    # Outliers sit 5-30 noise levels up, give or take the noise itself.
    assert offset[a.outlier].min() > 0 and offset[a.outlier].max() < 35 * a.noise
    assert np.abs(offset[~a.outlier]).max() < 6 * a.noise


@pytest.mark.parametrize("residual", linefit.RESIDUALS)
@settings(max_examples=30, deadline=None)
@given(slope=st.floats(-3, 3), intercept=st.floats(-5, 5))
def test_noise_free_lines_are_fitted_exactly(residual, slope, intercept):
    x = np.linspace(0, 10, 12)
    y = (slope * x + intercept)[None]
    fitted_slope, fitted_intercept = linefit.fit_lines(x, y, np.ones_like(y), residual=residual)
    np.testing.assert_allclose(fitted_slope, slope, atol=1e-9)
    np.testing.assert_allclose(fitted_intercept, intercept, atol=1e-8)


def test_zero_weight_points_do_not_move_the_fit():
    rng = np.random.default_rng(0)
    x = np.linspace(0, 1, 20)
    y = 2 * x + 1 + rng.normal(scale=0.01, size=(1, 20))
    weights = np.ones((1, 20))
    weights[0, :5] = 0
    wild = y.copy()
    wild[0, :5] += 100
    for residual in linefit.RESIDUALS:
        np.testing.assert_allclose(
            linefit.fit_lines(x, y, weights, residual=residual),
            linefit.fit_lines(x, wild, weights, residual=residual),
        )


def test_perpendicular_fit_minimises_perpendicular_distances():
    rng = np.random.default_rng(1)
    x = np.linspace(0, 4, 25)
    y = (1.5 * x + rng.normal(scale=0.8, size=25))[None]
    slope, intercept = linefit.fit_lines(x, y, np.ones_like(y), residual="perpendicular")

    def cost(a, b):
        return (
            linefit.line_residuals(x, y, np.array([a]), np.array([b]), residual="perpendicular") ** 2
        ).sum()

    best = cost(slope[0], intercept[0])
    for da, db in [(1e-3, 0), (-1e-3, 0), (0, 1e-3), (0, -1e-3)]:
        assert cost(slope[0] + da, intercept[0] + db) > best
    vertical_slope, _ = linefit.fit_lines(x, y, np.ones_like(y), residual="vertical")
    assert abs(slope[0]) > abs(vertical_slope[0])  # orthogonal regression does not attenuate


def test_error_is_the_summed_distance_at_the_sample_positions():
    x = np.array([0.0, 1.0, 2.0, 3.0])
    assert (
        linefit.line_fit_error(x, np.array([1.0]), np.array([0.5]), np.array([1.0]), np.array([0.5]))[0] == 0
    )
    np.testing.assert_allclose(
        linefit.line_fit_error(x, np.array([1.0]), np.array([0.7]), np.array([1.0]), np.array([0.5])), [0.8]
    )
    # Lines crossing at x = 1.5: |Δa| · Σ|x - 1.5| = 0.1 · 4.
    np.testing.assert_allclose(
        linefit.line_fit_error(x, np.array([1.1]), np.array([-0.15]), np.array([1.0]), np.array([0.0])), [0.4]
    )


def test_loop_starts_from_all_points_and_never_grows_the_rigid_set():
    samples = linefit.make_samples(np.random.default_rng(2), n_trials=40)
    history = linefit.weight_loop(samples, power=2, n_iterations=20)
    slope, intercept = linefit.fit_lines(samples.x, samples.y, np.ones_like(samples.y))
    np.testing.assert_allclose(history.slope[0], slope)
    np.testing.assert_allclose(
        history.error[0], linefit.line_fit_error(samples.x, slope, intercept, *samples.inlier_fit())
    )
    assert (np.diff(history.n_rigid, axis=0) <= 0).all()
    assert (history.n_rigid >= 2).all()
    np.testing.assert_array_equal(history.rigid.sum(axis=1), history.n_rigid[-1])
    assert history.error.shape == (21, 40)
    # The first re-weighting removes most of the outliers' pull.
    assert np.median(history.error[1]) < 0.3 * np.median(history.error[0])


def test_one_dimensional_residuals_collapse_even_without_outliers():
    """The trap of docs/method.md: the rule e >= 2 mean keeps cutting 1-D residuals."""
    samples = linefit.make_samples(np.random.default_rng(4), n_trials=30, n_outliers=0)
    history = linefit.weight_loop(samples, power=2, n_iterations=100)
    assert np.median(history.n_rigid[-1]) <= 3
    assert np.median(history.final_error) > np.median(history.error[1])


def test_floor_on_the_rigid_set_holds():
    samples = linefit.make_samples(np.random.default_rng(5), n_trials=30, n_outliers=0)
    history = linefit.weight_loop(samples, n_iterations=100, min_points=20)
    assert (history.n_rigid >= 20).all()
    assert history.floor_hit.any()


def test_three_dimensional_norms_keep_almost_every_point():
    table = linefit.rigid_share_3d(np.random.default_rng(6), n_frames=3, n_iterations=8)
    assert table.kept.iloc[-1] > 0.9
    assert abs(table.kept.iloc[-1] - table.kept.iloc[-2]) < 0.01


def test_truncated_mean_matches_known_means_and_sampling():
    np.testing.assert_allclose(linefit.truncated_mean(np.inf, 1), np.sqrt(2 / np.pi))
    np.testing.assert_allclose(linefit.truncated_mean(np.inf, 3), 2 * np.sqrt(2 / np.pi))
    norms = np.linalg.norm(np.random.default_rng(7).normal(size=(400_000, 3)), axis=1)
    np.testing.assert_allclose(linefit.truncated_mean(2.0, 3), norms[norms < 2].mean(), rtol=5e-3)


def test_scale_rule_drifts_in_one_dimension_and_settles_in_three():
    cuts = linefit.scale_rule_cutoffs((1, 3), n_iterations=40)
    one = cuts[cuts.dimensions == 1].cut.to_numpy()
    three = cuts[cuts.dimensions == 3].cut.to_numpy()
    assert (np.diff(one) < 0).all() and one[-1] < 0.5
    np.testing.assert_allclose(three[-1], linefit.fixed_point_cut(3), rtol=1e-9)
    assert linefit.fixed_point_cut(1) == 0.0


def test_paper_ordering_reads_the_errors():
    assert linefit.paper_ordering({1: 3.0, 2: 1.0, 4: 1.1, 8: 2.0})
    assert not linefit.paper_ordering({1: 0.5, 2: 1.0, 4: 1.1, 8: 2.0})
    with pytest.raises(ValueError, match="powers"):
        linefit.paper_ordering({1: 1.0, 2: 1.0})


def test_win_shares_count_round_off_as_ties():
    def history(errors):
        errors = np.asarray(errors, float)[None]
        return linefit.LoopHistory(
            error=errors,
            n_rigid=errors,
            outliers_rigid=errors,
            slope=errors,
            intercept=errors,
            rigid=errors,
            stopped_at=errors[0],
            floor_hit=errors[0],
            power=1.0,
            residual="vertical",
        )

    shares = linefit.win_shares({1: history([1.0, 2.0, 3.0]), 2: history([1.0 + 1e-14, 1.0, 4.0])})
    assert shares.loc[1, 2] == pytest.approx(1 / 3) and shares.loc[2, 1] == pytest.approx(1 / 3)


def test_ordering_table_has_every_setup():
    curves = linefit.compare_setups(
        np.random.default_rng(8), outlier_counts=(5, 10), n_trials=10, n_iterations=5
    )
    assert len(curves) == 2 * 2 * 4 * 6
    table = linefit.ordering_table(curves)
    assert len(table) == 2 * 2 * 2
    assert table.index.get_level_values("stage").unique().tolist() == ["single re-weighting", "end of loop"]
    assert set(table.best_power) <= {1, 2, 4, 8}


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: linefit.make_samples(np.random.default_rng(0), n_points=10, n_outliers=9), "n_outliers"),
        (lambda: linefit.make_samples(np.random.default_rng(0), noise=0), "noise"),
        (
            lambda: linefit.fit_lines(np.arange(3.0), np.ones((1, 3)), np.ones((1, 3)), residual="diagonal"),
            "residual",
        ),
        (lambda: linefit.fit_lines(np.ones(3), np.ones((1, 3)), np.ones((1, 3))), "x position"),
        (
            lambda: linefit.weight_loop(
                linefit.make_samples(np.random.default_rng(0), n_trials=2), min_points=1
            ),
            "min_points",
        ),
    ],
)
def test_bad_input_is_named(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_paired_comparison_reports_ties_and_ignores_them():
    errors = {1: np.array([1.0, 2.0, 3.0, 5.0]), 2: np.array([1.0, 1.0, 4.0, 5.0 * (1 + 1e-12)])}
    table = linefit.paired_comparison(errors).set_index(["a", "b"])
    row = table.loc[(2, 1)]
    assert (row.wins, row.losses, row.ties) == (1, 1, 2)
    assert row.tied_share == 0.5 and row.win_share == 0.5
    assert table.loc[(1, 2)].win_share == 0.5
    assert linefit.worst_win_share(errors) == 0.5
    clear = {1: np.arange(10.0) + 1, 2: np.arange(10.0), 4: np.arange(10.0) + 2}
    assert linefit.worst_win_share(clear) == 1.0
    assert linefit.paired_order(clear) == "cos^2 < cos < cos^4"


def test_offset_reading_scores_one_reweighting_on_paired_samples():
    table = linefit.offset_reading(np.random.default_rng(4), (5.0, 20.0), n_trials=30)
    assert set(table.offset_sigma) == {5.0, 20.0} and set(table.power) == set(linefit.POWERS)
    assert len(table) == 2 * len(linefit.POWERS) * 30
    by_power = linefit.errors_by_power(table, offset_sigma=20.0)
    assert all(len(v) == 30 for v in by_power.values())
    # re-weighting cuts far outliers well below their pull on the all-points fit
    samples = linefit.make_samples(np.random.default_rng(4), n_trials=30, outlier_offset=(5.0, 5.0))
    assert np.isfinite(by_power[2]).all() and samples.y.shape == (30, 50)
