"""The decisions of the sequence method and of the frame screen, each pinned by a test that
fails when the decision is changed: the Gavish-Donoho threshold, the trim's share of noise,
smoothing along frames, the floor under trimming, the kept wild-sample status, and both
directions of the screen's scale check."""

import warnings

import numpy as np
import pytest
from scipy import integrate, optimize, stats
from scipy.ndimage import uniform_filter1d

import wcme
from wcme import motion, sequence

from conftest import move, random_rigid


def estimate_denoised(reference, frames, **options):
    """``estimate_sequence(method="denoised")``: these tests pin that method's decisions."""
    return wcme.estimate_sequence(reference, frames, **{"method": "denoised", **options})


# --- the Gavish-Donoho hard threshold for noise of unknown level ----------------------------------


def _marchenko_pastur_median(beta):
    """Median of the Marchenko-Pastur law of aspect ratio ``beta <= 1`` (unit noise variance)."""
    lower, upper = (1 - np.sqrt(beta)) ** 2, (1 + np.sqrt(beta)) ** 2

    def density(x):
        return np.sqrt(max((upper - x) * (x - lower), 0.0)) / (2 * np.pi * beta * x)

    def share_below(mu):
        return integrate.quad(density, lower, mu, limit=200)[0] - 0.5

    return optimize.brentq(share_below, lower + 1e-12, upper)


def _omega_exact(beta):
    """Gavish and Donoho's ω(β) = λ*(β) / √μ_β (their eq. for unknown noise level)."""
    lam = np.sqrt(2 * (beta + 1) + 8 * beta / ((beta + 1) + np.sqrt(beta**2 + 14 * beta + 1)))
    return lam / np.sqrt(_marchenko_pastur_median(beta))


def test_marchenko_pastur_helper_gives_the_published_square_case():
    """ω(1) = (4/√3)/√μ_1 ≈ 2.858, the value Gavish and Donoho quote for square matrices."""
    assert _omega_exact(1.0) == pytest.approx(2.858, abs=2e-3)


@pytest.mark.parametrize("shape", [(20, 400), (50, 200), (100, 100), (60, 90), (300, 30)])
def test_gavish_donoho_threshold_is_the_published_one(shape):
    """A singular value 3 % above ω(β)·median counts, one 3 % below does not (the cubic
    approximation is within 1 % of the exact ω(β) on 0 < β <= 1)."""
    beta = min(shape) / max(shape)
    omega = _omega_exact(beta)
    noise = np.ones(99)  # median 1 with the tested value added
    assert sequence.gavish_donoho_rank(np.r_[noise, 1.03 * omega], shape) == 1
    assert sequence.gavish_donoho_rank(np.r_[noise, 0.97 * omega], shape) == 0


def test_gavish_donoho_rank_counts_the_strong_values_in_any_order():
    values = np.r_[np.full(50, 2.0), [100.0, 50.0, 30.0]]
    shuffled = np.random.default_rng(1).permutation(values)
    assert sequence.gavish_donoho_rank(shuffled, (53, 300)) == 3


# --- the trim of the final fit: the share of points that noise alone exceeds ----------------------


def test_trim_factor_is_the_maxwell_999_quantile_over_the_median():
    """The length of a 3-D Gaussian vector exceeds the default limit in 0.1 % of cases."""
    ratio = stats.maxwell.ppf(0.999) / stats.maxwell.median()
    assert sequence.MAXWELL_Q999_OVER_MEDIAN == pytest.approx(ratio, rel=1e-4)
    limit = sequence.MAXWELL_Q999_OVER_MEDIAN * stats.maxwell.median()
    assert stats.maxwell.sf(limit) == pytest.approx(0.001, rel=1e-3)


def _noise_only(seed, n_frames=40, n_points=400, noise=1e-3):
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    rotation, translation = random_rigid(rng, n_frames)
    frames = move(reference, rotation, translation) + rng.normal(scale=noise, size=(n_frames, n_points, 3))
    return reference, frames


def test_noise_alone_is_trimmed_in_about_a_thousandth_of_the_points():
    """Rigid frames with Gaussian noise only: the trim drops about 0.1 % of the chosen points
    (the 99.9 % quantile of the noise), not 1 %."""
    reference, frames = _noise_only(3)
    options = dict(final_fit="trimmed", smooth_frames=1, min_rigid=0.1)
    trimmed = estimate_denoised(reference, frames, **options)
    untrimmed = estimate_denoised(reference, frames, **{**options, "final_fit": "least_squares"})
    chosen = untrimmed.rigid.sum()
    assert (trimmed.rigid <= untrimmed.rigid).all()
    share = (chosen - trimmed.rigid.sum()) / chosen
    assert 0.0002 < share < 0.004, share


# --- smoothing: each point's weight averaged over neighbouring frames --------------------------


def test_smoothing_averages_each_points_weight_over_frames():
    rng = np.random.default_rng(7)
    reference = rng.normal(scale=0.1, size=(30, 3))
    rotation, translation = random_rigid(rng, 24)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(24, 30, 3))
    # three points deform in bursts, so the chosen sets change from frame to frame
    frames[5:9, :3] += 0.02
    frames[14:16, 3:6] -= 0.03
    options = dict(final_fit="trimmed", passes=1)
    raw = estimate_denoised(reference, frames, smooth_frames=1, **options)
    smoothed = estimate_denoised(reference, frames, smooth_frames=5, **options)
    assert not (raw.weights == raw.weights[:1]).all(), "the test needs weights that change in time"
    expected = uniform_filter1d(raw.weights, size=5, axis=0, mode="nearest")
    np.testing.assert_allclose(smoothed.weights, expected, atol=1e-12)
    # a point chosen in every frame keeps its full weight (a filter along points would mix it)
    steady = raw.weights.min(axis=0) == 1.0
    assert steady.any() and (smoothed.weights[:, steady] == 1.0).all()


# --- the floor under the trim ------------------------------------------------------------------


@pytest.mark.parametrize("min_rigid", [36, 0.9], ids=["count", "fraction"])
def test_trim_never_goes_below_min_rigid(min_rigid):
    """8 of 40 points deform strongly; with ``min_rigid=36`` (or 0.9, the same share of each
    frame's 40 points) the trim may not drop them all."""
    rng = np.random.default_rng(11)
    reference = rng.normal(scale=0.1, size=(40, 3))
    rotation, translation = random_rigid(rng, 12)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(12, 40, 3))
    frames[:, :8] += rng.normal(scale=0.01, size=(12, 8, 3))
    free = estimate_denoised(reference, frames, final_fit="trimmed", smooth_frames=1, min_rigid=3)
    assert (free.rigid.sum(axis=1) < 36).any(), "the test needs a trim that would go below the floor"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.motion.BadFrameWarning)
        floored = estimate_denoised(
            reference, frames, final_fit="trimmed", smooth_frames=1, min_rigid=min_rigid
        )
    assert (floored.rigid.sum(axis=1) >= 36).all()


# --- the wild-sample status of the first pass is kept --------------------------------------------


def test_wild_samples_keep_their_status_and_are_announced():
    rng = np.random.default_rng(5)
    reference = rng.normal(scale=0.1, size=(30, 3))
    rotation, translation = random_rigid(rng, 10)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(10, 30, 3))
    frames[4, 7] = [1e6, 0.0, 0.0]
    with pytest.warns(motion.BadFrameWarning, match="wild"):
        result = estimate_denoised(reference, frames)
    assert result.status[4] == motion.STATUS_WILD
    assert (np.delete(result.status, 4) != motion.STATUS_WILD).all()
    assert np.isfinite(result.rotation[4]).all()


# --- the frame screen's scale check, both directions ---------------------------------------------


@pytest.mark.parametrize("factor", [1000.0, 1e-3, 3.0, 1 / 3.0])
def test_frames_at_another_scale_are_a_scale_mismatch(factor):
    """Frames in mm against a reference in m (×1000) and in m against mm (×1/1000) fail alike."""
    rng = np.random.default_rng(2)
    reference = rng.normal(scale=0.1, size=(20, 3))
    rotation, translation = random_rigid(rng, 4)
    frames = move(reference, rotation, translation)
    frames[2] *= factor
    with pytest.warns(motion.BadFrameWarning):
        result = wcme.estimate(reference, frames)
    assert result.status[2] == motion.STATUS_SCALE
    assert np.isnan(result.rotation[2]).all()
    assert (np.delete(result.status, 2) == motion.STATUS_OK).all()


@pytest.mark.parametrize("factor", [1.9, 1 / 1.9])
def test_frames_just_inside_the_scale_tolerance_are_fitted(factor):
    rng = np.random.default_rng(2)
    reference = rng.normal(scale=0.1, size=(20, 3))
    rotation, translation = random_rigid(rng, 4)
    frames = move(reference, rotation, translation)
    frames[2] *= factor
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", motion.BadFrameWarning)  # the screen may drop wild samples
        result = wcme.estimate(reference, frames)
    assert result.status[2] != motion.STATUS_SCALE
    assert np.isfinite(result.rotation[2]).all()


# --- the denoising step: offsets, missing entries, the kept components ------------------------


def _low_rank_displacements(seed=0, n_frames=30, n_points=12, rank=2):
    """Displacements (F, N, 3) of exact rank ``rank`` plus a constant offset per point."""
    rng = np.random.default_rng(seed)
    courses = rng.normal(size=(n_frames, rank)) * np.array([3.0, 1.0][:rank])
    shapes = rng.normal(size=(rank, 3 * n_points))
    offset = rng.normal(size=(n_points, 3))
    changing = (courses @ shapes).reshape(n_frames, n_points, 3)
    return changing, offset


@pytest.mark.parametrize("offset", ["median", "mean", "none"])
def test_denoising_removes_the_named_constant_part(offset):
    changing, constant = _low_rank_displacements()
    displacement = changing + constant
    missing = np.zeros(changing.shape[:2], bool)
    _, removed, _ = sequence.denoise_displacements(displacement, missing, rank=2, offset=offset)
    expected = {
        "median": np.median(displacement, axis=0),
        "mean": displacement.mean(axis=0),
        "none": np.zeros_like(constant),
    }[offset]
    np.testing.assert_allclose(removed, expected, atol=1e-12)


def test_denoising_offset_defaults_to_the_median():
    changing, constant = _low_rank_displacements()
    missing = np.zeros(changing.shape[:2], bool)
    _, removed, _ = sequence.denoise_displacements(changing + constant, missing, rank=2)
    np.testing.assert_allclose(removed, np.median(changing + constant, axis=0), atol=1e-12)


@pytest.mark.parametrize("n_frames", [30, 36, 60])  # fewer, as many and more frames than 3N values
def test_denoising_keeps_the_strongest_components(n_frames):
    """A noise-free rank-2 displacement is kept whole with rank=2; rank=1 keeps the stronger
    component only (the best rank-1 approximation, from the SVD)."""
    changing, _ = _low_rank_displacements(n_frames=n_frames)
    missing = np.zeros(changing.shape[:2], bool)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # round-off below zero must not reach a square root
        whole, _, kept = sequence.denoise_displacements(changing, missing, rank=2, offset="none")
    assert kept == 2
    np.testing.assert_allclose(whole, changing, atol=1e-9)
    one, _, kept_one = sequence.denoise_displacements(changing, missing, rank=1, offset="none")
    matrix = changing.reshape(n_frames, -1)
    u, s, vt = np.linalg.svd(matrix, full_matrices=False)
    assert kept_one == 1
    np.testing.assert_allclose(one.reshape(n_frames, -1), s[0] * np.outer(u[:, 0], vt[0]), atol=1e-9)


def test_denoising_ignores_what_missing_entries_hold():
    changing, constant = _low_rank_displacements()
    missing = np.zeros(changing.shape[:2], bool)
    missing[[2, 5, 9], [1, 4, 7]] = True
    first, second = changing + constant, changing + constant
    second = second.copy()
    second[missing] = 1e3
    a = sequence.denoise_displacements(first, missing, rank=2)
    b = sequence.denoise_displacements(second, missing, rank=2)
    np.testing.assert_allclose(a[0], b[0], atol=1e-12)
    np.testing.assert_allclose(a[1], b[1], atol=1e-12)
    assert (a[0][missing] == 0).all()


# --- what reaches the caller: the options, and the final fit's own options --------------------


def test_options_are_reported_when_some_frames_get_no_pose():
    rng = np.random.default_rng(5)
    reference = rng.normal(scale=0.1, size=(30, 3))
    rotation, translation = random_rigid(rng, 10)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(10, 30, 3))
    frames[3] *= 1000.0  # a scale mismatch: no pose
    with pytest.warns(motion.BadFrameWarning):
        result = estimate_denoised(reference, frames, final_fit="trimmed", smooth_frames=3)
    assert result.status[3] == motion.STATUS_SCALE
    assert result.options["final_fit"] == "trimmed" and result.options["smooth_frames"] == 3


def test_the_wcme_final_fit_uses_the_callers_weight_power():
    rng = np.random.default_rng(8)
    reference = rng.normal(scale=0.1, size=(30, 3))
    rotation, translation = random_rigid(rng, 8)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-3, size=(8, 30, 3))
    options = dict(final_fit="wcme", smooth_frames=1)
    square = estimate_denoised(reference, frames, power=2.0, **options)
    eighth = estimate_denoised(reference, frames, power=8.0, **options)
    assert not np.allclose(square.weights, eighth.weights)
    # a rigid point at the mean residual gets weight cos^p(pi/4): 0.5 for p=2, 0.0625 for p=8
    assert eighth.weights[eighth.rigid].mean() < square.weights[square.rigid].mean()


def _small_sequence(seed=9, n_frames=10, n_points=30):
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    rotation, translation = random_rigid(rng, n_frames)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-3, size=(n_frames, n_points, 3))
    frames[4:7, :4] += 0.01
    return reference, frames


def test_the_result_reports_every_option_it_ran_with():
    reference, frames = _small_sequence()
    options = dict(
        rank=3,
        offset="mean",
        final_fit="trimmed",
        trim_factor=3.0,
        trim_iterations=4,
        passes=2,
        smooth_frames=3,
        power=4.0,
        tol=1e-9,
        max_iterations=300,
        min_rigid=5,
        acceleration="none",
    )
    result = estimate_denoised(reference, frames, **options)
    assert result.method == "wcme_sequence"
    assert {key: result.options[key] for key in options} == options
    assert result.outcome.components_kept == (3, 3)  # one entry per pass
    assert result.options["method"] == "denoised"
    assert set(result.options) == set(options) | {"method"}


def test_iterations_count_every_wcme_pass():
    """``iterations`` adds the first pass, each selection pass and a WCME final fit."""
    reference, frames = _small_sequence()
    first = wcme.estimate(reference, frames)
    one = estimate_denoised(reference, frames, final_fit="trimmed", passes=1)
    two = estimate_denoised(reference, frames, final_fit="trimmed", passes=2)
    with_wcme = estimate_denoised(reference, frames, final_fit="wcme", passes=1)
    assert (one.iterations > first.iterations).all()
    assert (two.iterations > one.iterations).all()
    assert (with_wcme.iterations > one.iterations).all()
    assert one.converged.all() and with_wcme.converged.all()


def test_documented_defaults():
    """The defaults the docstring gives and the notebook ``beyond_sequence`` chose."""
    import inspect

    defaults = {
        name: parameter.default
        for name, parameter in inspect.signature(wcme.estimate_sequence).parameters.items()
        if parameter.default is not inspect.Parameter.empty
    }
    assert defaults["trim_iterations"] == 10
    assert defaults["passes"] == 1
    assert defaults["smooth_frames"] == 5
    assert defaults["trim_factor"] == sequence.MAXWELL_Q999_OVER_MEDIAN
    # and the values a call without them runs with
    reference, frames = _small_sequence()
    ran = estimate_denoised(reference, frames).options
    assert (ran["trim_iterations"], ran["passes"], ran["smooth_frames"]) == (10, 1, 5)


def test_smallest_allowed_options_are_accepted():
    reference, frames = _small_sequence()
    result = estimate_denoised(
        reference, frames, rank=1, trim_factor=1.5, trim_iterations=1, passes=1, smooth_frames=2
    )
    assert result.outcome.components_kept == (1,)
    assert np.isfinite(result.rotation).all()


@pytest.mark.parametrize(
    "options",
    [dict(smooth_frames=2.5), dict(trim_iterations=2.5), dict(passes=2.5), dict(trim_factor=1.0)],
)
def test_options_that_are_not_whole_or_too_small_are_refused(options):
    reference, frames = _small_sequence()
    name = next(iter(options))
    with pytest.raises(ValueError, match=name):
        estimate_denoised(reference, frames, **options)
