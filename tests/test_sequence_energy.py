"""estimate_sequence(method="energy"): the per-point test over the whole sequence."""

import numpy as np
import pytest
from scipy import signal

import wcme
from wcme import baselines, sequence, synthetic


def _rigid_fields_and_points(rng, n_points=200):
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    return reference, sequence.rigid_motion_fields(reference)


def test_known_noise_factor_is_four_over_root_three_for_a_square_matrix():
    assert sequence.gavish_donoho_known_noise_factor(1.0) == pytest.approx(4 / np.sqrt(3))
    assert sequence.gavish_donoho_known_noise_factor(0.1) < sequence.gavish_donoho_known_noise_factor(0.5)


def test_rigid_motion_fields_hold_a_small_rotation_and_are_orthonormal(rng):
    reference, fields = _rigid_fields_and_points(rng, 50)
    np.testing.assert_allclose(fields.T @ fields, np.eye(6), atol=1e-12)
    angle = 1e-6
    rotation = np.array([[1, -angle, 0], [angle, 1, 0], [0, 0, 1]])
    motion = (reference @ rotation.T + [1e-6, 0, 2e-6] - reference).ravel()
    left = motion - fields @ (fields.T @ motion)
    assert np.linalg.norm(left) < 1e-9 * np.linalg.norm(motion)
    bend = np.zeros_like(reference)
    bend[:, 2] = reference[:, 0] ** 2  # not a rigid motion
    assert np.linalg.norm(bend.ravel() - fields @ (fields.T @ bend.ravel())) > 0.5 * np.linalg.norm(bend)


def test_leading_components_match_the_full_svd(rng):
    matrix = rng.normal(size=(300, 3)) @ np.diag([50.0, 30.0, 20.0]) @ rng.normal(size=(3, 400))
    matrix += rng.normal(size=matrix.shape)
    vectors, values = sequence.leading_components(matrix, 3)
    u, s, _ = np.linalg.svd(matrix, full_matrices=False)
    np.testing.assert_allclose(values, s[:3], rtol=1e-3)
    np.testing.assert_allclose(np.abs(np.sum(vectors * u[:, :3], axis=0)), 1.0, atol=1e-3)


def test_white_noise_points_stay_below_the_cut_and_deforming_points_do_not(rng):
    n_frames, reference, fields = 300, *_rigid_fields_and_points(rng)
    n_points = reference.shape[0]
    residuals = rng.normal(scale=0.001, size=(n_frames, n_points, 3))
    deforming = np.zeros(n_points, bool)
    deforming[:30] = True
    time_course = np.sin(np.linspace(0, 4 * np.pi, n_frames))
    # about one noise level at the peak: invisible in a single frame
    residuals[:, deforming] += 0.001 * time_course[:, None, None] * rng.normal(size=(1, 30, 3))
    missing = np.zeros((n_frames, n_points), bool)
    test = sequence.energy_statistic(residuals, missing, fields, false_rejections=1.0)
    assert test.components >= 1
    assert test.deforming[deforming].mean() > 0.9
    assert test.deforming[~deforming].sum() <= 3  # one expected under the noise model
    pure = sequence.energy_statistic(
        residuals[:, ~deforming], missing[:, ~deforming], sequence.rigid_motion_fields(reference[~deforming])
    )
    assert pure.components == 0 and not pure.deforming.any()


def test_the_autoregressive_noise_model_accepts_smoothed_noise(rng):
    """Noise passed through a low-pass filter (as a tracker smooths its tracks) puts energy in the
    slow components: the white-noise test rejects rigid points for it, the AR model does not."""
    n_frames, reference, fields = 600, *_rigid_fields_and_points(rng)
    white = rng.normal(scale=0.001, size=(n_frames, reference.shape[0], 3))
    smoothed = signal.lfilter([1.0], [1.0, -0.8], white, axis=0)
    missing = np.zeros(smoothed.shape[:2], bool)
    as_white = sequence.energy_statistic(smoothed, missing, fields, noise_order=0)
    with_model = sequence.energy_statistic(smoothed, missing, fields, noise_order=1)
    assert as_white.deforming.mean() > 0.5
    assert with_model.deforming.sum() <= 3


def test_reaches_the_oracle_on_the_out_of_plane_test():
    """A seed not used to choose the options: the worst of the six rotation statistics is close to
    the oracle's (the notebook beyond_sequence measures the goal of 1.1x on more seeds)."""
    seq = synthetic.make_sequence(np.random.default_rng(7))
    axes = ["rot x [deg]", "rot y [deg]", "rot z [deg]"]
    errors = {
        name: seq.pose_errors(result)[axes].agg(["mean", "max"])
        for name, result in {
            "energy": wcme.estimate_sequence(seq.reference, seq.frames),
            "wcme": wcme.estimate(seq.reference, seq.frames),
            "oracle": baselines.fit_oracle(seq.reference, seq.frames, seq.rigid_mask),
        }.items()
    }
    worst = float((errors["energy"] / errors["oracle"]).max().max())
    assert worst < 1.3
    assert worst < float((errors["wcme"] / errors["oracle"]).max().max()) / 2


def test_one_set_for_the_sequence_and_the_report_of_the_rounds():
    seq = synthetic.make_sequence(np.random.default_rng(8), n_frames=200)
    result = wcme.estimate_sequence(seq.reference, seq.frames)
    assert (result.rigid == result.rigid[0]).all()  # no point missing: the same set in every frame
    assert result.options["method"] == "energy"
    assert 1 <= len(result.outcome.chosen_by_round) <= result.options["rounds"]
    assert result.outcome.chosen_by_round[-1] == result.rigid[0].sum()
    assert result.outcome.fallback is None and not result.outcome.noise_model_rejected
    test = result.outcome.test
    assert test.statistic.shape == (seq.reference.shape[0],) and test.components >= 1
    # few truly rigid points are dropped, and most flexible points that move by more than noise are
    kept = result.rigid[0]
    assert kept[seq.rigid_mask].mean() > 0.95
    assert result.weights.max() == 1.0 and set(np.unique(result.weights)) <= {0.0, 1.0}


def test_missing_points_are_left_out_of_their_frames(rng):
    seq = synthetic.make_sequence(rng, n_frames=60)
    frames = seq.frames.copy()
    frames[10:20, :40] = np.nan
    result = wcme.estimate_sequence(seq.reference, frames)
    assert not result.rigid[10:20, :40].any()
    assert np.isfinite(result.rotation).all()
    complete = wcme.estimate_sequence(seq.reference, seq.frames)
    angle = np.degrees(
        np.arccos(np.clip((np.einsum("fij,fij->f", result.rotation, complete.rotation) - 1) / 2, -1, 1))
    )
    assert angle.max() < 0.5


def test_offsets_straight_out_of_the_plane_need_the_pose_removed():
    """Offsets along +z read to a rigid fit as a tilt, and per-frame WCME is tens of times the
    oracle: removing the pose error from the components (the default) still reaches the oracle,
    measuring the raw energy (remove_pose=False) does not."""
    seq = synthetic.make_sequence(np.random.default_rng(3), offset_direction_deg=0.0)
    axes = ["rot x [deg]", "rot y [deg]", "rot z [deg]"]
    oracle = seq.pose_errors(baselines.fit_oracle(seq.reference, seq.frames, seq.rigid_mask))[axes]

    def worst(result):
        errors = seq.pose_errors(result)[axes]
        return float(max((errors.mean() / oracle.mean()).max(), (errors.max() / oracle.max()).max()))

    assert worst(wcme.estimate_sequence(seq.reference, seq.frames)) < 1.3
    assert worst(wcme.estimate_sequence(seq.reference, seq.frames, remove_pose=False)) > 5


def test_when_no_point_looks_like_noise_the_denoised_method_answers(rng):
    """Smoothed noise on every point: the white-noise test rejects them all, and by default the
    result is method="denoised"'s; on_rejection="floor" keeps the floor's lowest statistics."""
    reference = rng.normal(scale=0.1, size=(60, 3))
    smooth = signal.lfilter([1.0], [1.0, -0.9], rng.normal(scale=0.001, size=(300, 60, 3)), axis=0)
    frames = reference + smooth
    result = wcme.estimate_sequence(reference, frames)
    assert result.outcome.fallback == "denoised" and result.outcome.noise_model_rejected
    # the denoised answer's options and what the energy test found before it
    assert result.options["method"] == "denoised" and result.outcome.test is not None
    assert len(result.outcome.components_kept) == 1 and result.outcome.chosen_by_round
    denoised = wcme.estimate_sequence(reference, frames, method="denoised")
    np.testing.assert_array_equal(result.rotation, denoised.rotation)
    floor = wcme.estimate_sequence(reference, frames, on_rejection="floor")
    assert floor.outcome.fallback is None and floor.outcome.noise_model_rejected
    assert floor.options["method"] == "energy"
    assert (floor.n_rigid == 6).all()  # 10 % of 60 points
