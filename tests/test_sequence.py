"""estimate_sequence: rigid points chosen from the whole sequence (beyond the paper)."""

import warnings

import numpy as np
import pytest

import wcme
from wcme import baselines, sequence, synthetic

from conftest import move, random_rigid, rotation_error_degrees

#: In-plane handle offsets (outward and down, no z), the easy case of the synthetic test.
IN_PLANE = np.array([[-0.6, -0.8, 0.0], [0.6, -0.8, 0.0]])


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize(
    "options",
    [dict(method="energy")] + [dict(method="denoised", final_fit=fit) for fit in sequence.FINAL_FITS],
    ids=lambda options: "-".join(options.values()),
)
def test_noise_free_rigid_frames_are_recovered_exactly(seed, options):
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.1, size=(40, 3))
    rotation, translation = random_rigid(rng, 12)
    frames = move(reference, rotation, translation)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = wcme.estimate_sequence(reference, frames, **options)
    np.testing.assert_allclose(result.rotation, rotation.transpose(0, 2, 1), atol=1e-10)
    rotation_pose, translation_pose = result.pose()
    np.testing.assert_allclose(translation_pose, translation, atol=1e-12)
    assert result.method == "wcme_sequence"
    assert np.nanmax(result.residuals) < 1e-12


def _angle_and_shift(seq, result):
    return (seq.rotation_error_deg(result), np.linalg.norm(result.pose()[1] - seq.translation, axis=1))


def test_never_worse_than_all_points_on_the_synthetic_test():
    """The default (out-of-plane) test, judged by the angle of the rotation error and the
    translation error per frame (on a single Euler axis the fit on all points can win where
    the deformation does not act, the oracle's fit too)."""
    seq = synthetic.make_sequence(np.random.default_rng(4), n_frames=200)
    angle, shift = _angle_and_shift(seq, wcme.estimate_sequence(seq.reference, seq.frames))
    angle_all, shift_all = _angle_and_shift(seq, baselines.fit_all_points(seq.reference, seq.frames))
    assert angle.mean() <= angle_all.mean() and angle.max() <= angle_all.max()
    assert shift.mean() <= shift_all.mean() and shift.max() <= shift_all.max()


def test_in_plane_offsets_about_as_good_as_all_points():
    """Mirrored in-plane offsets hardly bias even the fit on all points: it is as good as the
    oracle there (its max angle is below the oracle's on this seed), so "never worse" is
    judged with a 10 % margin on the mean and the max."""
    seq = synthetic.make_sequence(np.random.default_rng(4), n_frames=200, handle_offsets=IN_PLANE)
    angle, _ = _angle_and_shift(seq, wcme.estimate_sequence(seq.reference, seq.frames))
    angle_all, _ = _angle_and_shift(seq, baselines.fit_all_points(seq.reference, seq.frames))
    assert angle.mean() <= 1.1 * angle_all.mean()
    assert angle.max() <= 1.1 * angle_all.max()


@pytest.mark.parametrize("method", sequence.METHODS)
def test_beats_per_frame_wcme_where_it_is_biased(method):
    """Out-of-plane offsets: per-frame WCME is several times the oracle on rot x; both sequence
    methods remove most of that bias, though not all on this seed with "denoised" (about 1.7x
    the oracle with 200 frames; the notebook beyond_sequence measures the goals)."""
    seq = synthetic.make_sequence(np.random.default_rng(5), n_frames=200)
    mean_rot_x = {
        name: seq.pose_errors(result)["rot x [deg]"].mean()
        for name, result in {
            "sequence": wcme.estimate_sequence(seq.reference, seq.frames, method=method),
            "wcme": wcme.estimate(seq.reference, seq.frames),
            "oracle": baselines.fit_oracle(seq.reference, seq.frames, seq.rigid_mask),
        }.items()
    }
    assert mean_rot_x["wcme"] > 2 * mean_rot_x["oracle"]
    assert mean_rot_x["sequence"] < 0.5 * mean_rot_x["wcme"]
    assert mean_rot_x["sequence"] < 2 * mean_rot_x["oracle"]


@pytest.mark.parametrize("method", sequence.METHODS)
def test_inputs_are_not_modified(rng, method):
    seq = synthetic.make_sequence(rng, n_frames=20)
    reference, frames = seq.reference.copy(), seq.frames.copy()
    frames[3, 5] = np.nan
    reference[7] = np.nan
    before_reference, before_frames = reference.copy(), frames.copy()
    result = wcme.estimate_sequence(reference, frames, method=method)
    np.testing.assert_array_equal(reference, before_reference)
    np.testing.assert_array_equal(frames, before_frames)
    assert result.missing[3, 5] and result.missing[:, 7].all()
    assert result.weights[3, 5] == 0 and not result.rigid[:, 7].any()
    assert np.isnan(result.residuals[3, 5])


@pytest.mark.parametrize("method", sequence.METHODS)
def test_reproducible(rng, method):
    seq = synthetic.make_sequence(rng, n_frames=30)
    first = wcme.estimate_sequence(seq.reference, seq.frames, method=method)
    second = wcme.estimate_sequence(seq.reference, seq.frames, method=method)
    np.testing.assert_array_equal(first.rotation, second.rotation)
    np.testing.assert_array_equal(first.translation, second.translation)
    np.testing.assert_array_equal(first.rigid, second.rigid)


@pytest.mark.parametrize("method", sequence.METHODS)
def test_never_below_the_floor_and_the_floor_is_respected(rng, method):
    seq = synthetic.make_sequence(rng, n_frames=30, flexible_fraction=0.8)
    for min_rigid, floor in ((0.1, 66), (0.3, 196), (100, 100)):
        result = wcme.estimate_sequence(seq.reference, seq.frames, min_rigid=min_rigid, method=method)
        assert result.n_rigid.min() >= floor


@pytest.mark.parametrize("method", sequence.METHODS)
def test_single_frame_is_the_per_frame_estimate(rng, method):
    seq = synthetic.make_sequence(rng, n_frames=3)
    one = wcme.estimate_sequence(seq.reference, seq.frames[1], method=method)
    per_frame = wcme.estimate(seq.reference, seq.frames[1])
    np.testing.assert_array_equal(one.rotation, per_frame.rotation)
    np.testing.assert_array_equal(one.rigid, per_frame.rigid)


def test_iteration_cap_warns_once_with_the_count(rng):
    seq = synthetic.make_sequence(rng, n_frames=10)
    with pytest.warns(wcme.ConvergenceWarning, match="of 10 frames reached max_iterations=1") as caught:
        result = wcme.estimate_sequence(seq.reference, seq.frames, max_iterations=1)
    assert len([w for w in caught if issubclass(w.category, wcme.ConvergenceWarning)]) == 1
    assert not result.converged.all()


def test_gavish_donoho_rank_finds_the_signal_and_not_the_noise():
    rng = np.random.default_rng(1)
    noise = rng.normal(size=(200, 600))
    assert sequence.gavish_donoho_rank(np.linalg.svd(noise, compute_uv=False), noise.shape) == 0
    signal = 3.0 * rng.normal(size=(200, 2)) @ rng.normal(size=(2, 600))
    values = np.linalg.svd(signal + noise, compute_uv=False)
    assert sequence.gavish_donoho_rank(values, noise.shape) == 2


def test_denoising_keeps_a_low_rank_displacement_and_removes_white_noise():
    rng = np.random.default_rng(2)
    shape = rng.normal(size=(50, 3)) * 0.002
    time_course = np.sin(np.linspace(0, 6, 300))
    clean = time_course[:, None, None] * shape[None] + 0.003  # plus a constant offset
    noisy = clean + rng.normal(scale=0.0005, size=clean.shape)
    low_rank, constant, kept = sequence.denoise_displacements(noisy, np.zeros((300, 50), bool), offset="mean")
    assert kept == 1
    truth = clean - clean.mean(axis=0)
    assert np.abs(low_rank - truth).std() < 0.2 * 0.0005
    np.testing.assert_allclose(constant, clean.mean(axis=0), atol=2e-4)


# --- the same bad-input errors as wcme.estimate ------------------------------------------------

ESTIMATORS = pytest.mark.parametrize(
    "estimator", [wcme.estimate, wcme.estimate_sequence], ids=["estimate", "estimate_sequence"]
)


@ESTIMATORS
@pytest.mark.parametrize(
    "reference, frames, message",
    [
        (np.zeros((5, 2)), np.zeros((1, 5, 2)), "reference has shape"),
        (np.zeros((5, 3)), np.zeros((2, 6, 3)), "frames have 6 points but the reference has 5"),
        (np.zeros((5, 3)), np.zeros((0, 5, 3)), "F = 0"),
        (np.zeros((5, 3)), np.zeros((2, 5, 3, 1)), "frames has shape"),
    ],
)
def test_shape_errors_name_the_problem(estimator, reference, frames, message):
    with pytest.raises(ValueError, match=message):
        estimator(reference, frames)


def _bad_frame_result(estimator, reference, frames, expected_warning):
    """The estimate with its one BadFrameWarning checked (the message counts and names frames)."""
    with pytest.warns(wcme.BadFrameWarning, match=expected_warning) as caught:
        result = estimator(reference, frames)
    assert len([w for w in caught if issubclass(w.category, wcme.BadFrameWarning)]) == 1
    return result


def _assert_only_frame_failed(result, bad_frame, status, reference, frames):
    """The bad frame has its status, a NaN pose and no rigid points; the others are fitted."""
    assert result.status[bad_frame] == status
    assert np.isnan(result.rotation[bad_frame]).all()
    assert np.isnan(result.translation[bad_frame]).all()
    assert not result.rigid[bad_frame].any()
    assert not result.converged[bad_frame]
    others = np.setdiff1d(np.arange(len(frames)), [bad_frame])
    assert (result.status[others] == "ok").all()
    # the other frames are the reference itself, so their pose is the identity
    np.testing.assert_allclose(
        result.rotation[others], np.broadcast_to(np.eye(3), (others.size, 3, 3)), atol=1e-12
    )
    np.testing.assert_allclose(result.translation[others], 0.0, atol=1e-12)


@ESTIMATORS
def test_too_few_usable_points_give_the_frame_its_status(estimator, rng):
    reference = rng.normal(size=(5, 3))
    frames = np.stack([reference, reference, reference])
    frames[1, :3] = np.nan
    result = _bad_frame_result(
        estimator, reference, frames, r"1 of 3 frames: 1 too few points \(first: frame 1\)"
    )
    _assert_only_frame_failed(result, 1, "too few points", reference, frames)
    assert result.missing[1, :3].all()


@ESTIMATORS
def test_collinear_points_give_the_frame_its_status(estimator):
    reference = np.column_stack([np.arange(6.0), np.zeros(6), np.zeros(6)])
    reference[5] = [0.0, 1.0, 0.0]
    frames = np.stack([reference, reference, reference])
    frames[2, 5] = np.nan
    result = _bad_frame_result(
        estimator, reference, frames, r"1 of 3 frames: 1 degenerate \(first: frame 2\)"
    )
    _assert_only_frame_failed(result, 2, "degenerate", reference, frames)


@pytest.mark.parametrize("method", sequence.METHODS)
def test_sequence_statuses_follow_the_first_pass_on_a_longer_sequence(rng, method):
    """A bad frame in the middle of a sequence: it keeps its status and NaN pose, the others get
    the sequence method (the same result as on the sequence without it)."""
    seq = synthetic.make_sequence(rng, n_frames=40)
    frames = seq.frames.copy()
    frames[17, 5:] = np.nan  # 5 usable points are fine for the screen; make it too few
    frames[17, 2:] = np.nan
    with pytest.warns(wcme.BadFrameWarning, match="1 too few points"):
        result = wcme.estimate_sequence(seq.reference, frames, method=method)
    assert result.status[17] == "too few points" and np.isnan(result.rotation[17]).all()
    good = np.setdiff1d(np.arange(40), [17])
    without = wcme.estimate_sequence(seq.reference, seq.frames[good], method=method)
    np.testing.assert_array_equal(result.status[good], without.status)
    np.testing.assert_allclose(result.rotation[good], without.rotation, atol=1e-12)
    np.testing.assert_array_equal(result.rigid[good], without.rigid)


@ESTIMATORS
@pytest.mark.parametrize(
    "options, message",
    [
        (dict(power=0), "power=0"),
        (dict(tol=-1.0), "tol=-1.0"),
        (dict(max_iterations=0), "max_iterations=0"),
        (dict(min_rigid=1.5), "min_rigid=1.5"),
        (dict(workers=0), "workers=0"),
    ],
)
def test_bad_options_are_named(estimator, rng, options, message):
    reference = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match=message):
        estimator(reference, reference[None] + 0.01 * rng.normal(size=(2, 10, 3)), **options)


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(rank=0), "rank=0"),
        (dict(rank="many"), "rank='many'"),
        (dict(offset="mode"), "offset='mode'"),
        (dict(final_fit="ransac"), "final_fit='ransac'"),
        (dict(passes=0), "passes=0"),
        (dict(trim_factor=1.0), "trim_factor=1.0"),
        (dict(trim_iterations=0), "trim_iterations=0"),
        (dict(method="pca"), "method='pca'"),
        (dict(rounds=0), "rounds=0"),
        (dict(max_components=0), "max_components=0"),
        (dict(false_rejections=0.0), "false_rejections=0.0"),
        (dict(noise_order=-1), "noise_order=-1"),
        (dict(on_rejection="median"), "on_rejection='median'"),
    ],
)
def test_own_bad_options_are_named(rng, options, message):
    reference = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match=message):
        wcme.estimate_sequence(reference, reference[None] + 0.01 * rng.normal(size=(2, 10, 3)), **options)


def test_rotation_errors_are_small_on_a_moving_rigid_sequence_with_noise(rng):
    reference = rng.normal(scale=0.1, size=(60, 3))
    rotation, translation = random_rigid(rng, 40)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(40, 60, 3))
    result = wcme.estimate_sequence(reference, frames)
    oracle = baselines.fit_all_points(reference, frames)
    error = rotation_error_degrees(result.rotation, rotation)
    assert error.mean() <= 1.2 * rotation_error_degrees(oracle.rotation, rotation).mean()


def test_a_frame_equal_to_the_reference_keeps_its_points_whatever_the_round_off():
    """The reference frame is fitted exactly; its trim must not pick points by round-off.

    Real clips take the reference from frame 0, so frame 0's residuals after
    the final fit are a few units of round-off whose pattern depends on the
    CPU, the BLAS kernel and the thread count. Those residuals are raised to
    the data's resolution before the trim, so perturbing frame 0 by a few ulps
    in any pattern leaves its rigid set (and so every pose the smoothing
    touches) unchanged.
    """
    rng = np.random.default_rng(5)
    seq = synthetic.make_sequence(rng, n_frames=40)
    frames = seq.frames.copy()
    frames[0] = seq.reference
    sets, rotations = [], []
    for seed in range(4):
        jittered = frames.copy()
        ulps = np.random.default_rng(seed).integers(-4, 5, size=seq.reference.shape)
        jittered[0] = seq.reference + ulps * np.spacing(np.abs(seq.reference))
        result = wcme.estimate_sequence(seq.reference, jittered)
        sets.append(result.rigid[0])
        rotations.append(result.rotation[:3])
    assert sets[0].sum() > 0.5 * sets[0].size
    for rigid, rotation in zip(sets[1:], rotations[1:]):
        np.testing.assert_array_equal(rigid, sets[0])
        np.testing.assert_allclose(rotation, rotations[0], atol=1e-13)


@pytest.mark.parametrize("method", wcme.sequence.METHODS)
def test_no_frame_with_a_pose_gives_every_frame_its_status(method):
    """Every frame at another scale than the reference: no pose anywhere, each frame says why."""
    rng = np.random.default_rng(3)
    reference = rng.normal(scale=0.1, size=(20, 3))
    frames = np.stack([reference * 1000.0] * 4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = wcme.estimate_sequence(reference, frames, method=method)
    assert result.rotation.shape == (4, 3, 3) and np.isnan(result.rotation).all()
    assert list(result.status) == ["scale mismatch"] * 4
