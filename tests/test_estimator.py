"""WCME itself: accuracy on a paper-like case, exactness, invariances, guards, errors."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import wcme
from wcme import baselines
from wcme.motion import BadFrameWarning

from conftest import move, paper_like_case, random_rigid, rotation_error_degrees


def test_paper_like_case_is_close_to_oracle_and_far_better_than_all_points(rng):
    reference, frames, rotation, _, rigid_truth = paper_like_case(rng)
    errors = {}
    for name, result in {
        "wcme": wcme.estimate(reference, frames),
        "oracle": baselines.fit_oracle(reference, frames, rigid_truth),
        "all": baselines.fit_all_points(reference, frames),
    }.items():
        errors[name] = rotation_error_degrees(result.rotation, rotation).mean()
    assert errors["wcme"] <= 1.3 * errors["oracle"]
    assert errors["wcme"] * 3 <= errors["all"]


def test_moderate_deformation_is_not_separated(rng):
    """A coherent deformation of 2.5-5 mm (a few noise levels) is absorbed by the
    first, all-points fit, the residuals of both halves look alike, and WCME stays
    near the all-points solution instead of the oracle (a finding, not a bug)."""
    reference, frames, rotation, _, rigid_truth = paper_like_case(rng, n_frames=40, deformation=0.005)
    deformed = (np.arange(40) // 20) % 2 == 1
    wcme_error = rotation_error_degrees(wcme.estimate(reference, frames).rotation, rotation)[deformed]
    oracle_error = rotation_error_degrees(
        baselines.fit_oracle(reference, frames, rigid_truth).rotation, rotation
    )[deformed]
    all_error = rotation_error_degrees(baselines.fit_all_points(reference, frames).rotation, rotation)[
        deformed
    ]
    assert wcme_error.mean() > 3 * oracle_error.mean()
    assert wcme_error.mean() > 0.5 * all_error.mean()


def test_smooth_falloff_case():
    """The package's default synthetic sequence: deformation fades into the rigid part.

    Flexible vertices near the rigid part move by about the noise level, stay
    in WCME's rigid set and bias it, so here WCME is *not* within 1.3x of the
    oracle while deforming (about 3.5x in deformed frames, 2x over the whole
    sequence; the Table 1 notebook shows it). What holds: WCME beats the fit
    on all points by far, and at rest it beats the oracle because it keeps
    the flexible vertices.
    """
    from wcme.synthetic import make_sequence

    sequence = make_sequence(np.random.default_rng(0))
    at_rest = sequence.amplitude == 0
    errors = {
        name: sequence.rotation_error_deg(result)
        for name, result in {
            "wcme": wcme.estimate(sequence.reference, sequence.frames),
            "oracle": baselines.fit_oracle(sequence.reference, sequence.frames, sequence.rigid_mask),
            "all": baselines.fit_all_points(sequence.reference, sequence.frames),
        }.items()
    }
    assert errors["wcme"].mean() * 3 <= errors["all"].mean()
    assert errors["wcme"][at_rest].mean() < errors["oracle"][at_rest].mean()
    assert errors["wcme"][~at_rest].mean() > 1.3 * errors["oracle"][~at_rest].mean()


@pytest.mark.parametrize("solver", ["kabsch", "linearised"])
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_noise_free_rigid_frames_are_recovered_exactly(solver, seed):
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.1, size=(40, 3))
    rotation, translation = random_rigid(rng, 6)
    frames = move(reference, rotation, translation)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = wcme.estimate(reference, frames, solver=solver)
    np.testing.assert_allclose(result.rotation, rotation.transpose(0, 2, 1), atol=1e-10)
    np.testing.assert_allclose(
        result.compensate(frames), np.broadcast_to(reference, frames.shape), atol=1e-10
    )
    assert result.converged.all()


def test_frame_identical_to_reference_gives_identity_without_warning(rng):
    reference = rng.normal(size=(30, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = wcme.estimate(reference, reference)
    np.testing.assert_allclose(result.rotation[0], np.eye(3), atol=1e-14)
    np.testing.assert_allclose(result.translation[0], 0, atol=1e-14)
    assert result.rigid.all() and not result.floor_hit.any()


def test_noise_free_deformation_is_excluded_and_motion_exact(rng):
    reference = rng.normal(scale=0.1, size=(60, 3))
    rotation, translation = random_rigid(rng, 4)
    frames = move(reference, rotation, translation)
    moved = np.arange(60) < 15
    frames[:, moved] += 0.01 * rng.normal(size=(4, 15, 3))
    result = wcme.estimate(reference, frames)
    np.testing.assert_allclose(result.rotation, rotation.transpose(0, 2, 1), atol=1e-10)
    assert not result.rigid[:, moved].any()
    assert result.rigid[:, ~moved].all()


@pytest.mark.parametrize("solver", ["kabsch", "linearised"])
def test_estimate_follows_a_rigid_motion_applied_to_the_frames(rng, solver):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=20)
    first = wcme.estimate(reference, frames, solver=solver)
    extra_rotation, extra_translation = random_rigid(rng, 20)
    moved = np.einsum("fij,fnj->fni", extra_rotation, frames) + extra_translation[:, None]
    second = wcme.estimate(reference, moved, solver=solver, tol=1e-13)
    # frames = Q⁻¹(moved - s), so the compensation of moved is R Qᵀ and t - R Qᵀ s
    expected_rotation = first.rotation @ extra_rotation.transpose(0, 2, 1)
    expected_translation = first.translation - np.einsum("fij,fj->fi", expected_rotation, extra_translation)
    np.testing.assert_allclose(second.rotation, expected_rotation, atol=1e-8)
    np.testing.assert_allclose(second.translation, expected_translation, atol=1e-9)
    np.testing.assert_array_equal(second.rigid, first.rigid)


def test_order_of_vertices_does_not_matter(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=15)
    order = rng.permutation(reference.shape[0])
    plain = wcme.estimate(reference, frames)
    shuffled = wcme.estimate(reference[order], frames[:, order])
    np.testing.assert_allclose(shuffled.rotation, plain.rotation, atol=1e-10)
    np.testing.assert_allclose(shuffled.translation, plain.translation, atol=1e-12)
    np.testing.assert_allclose(shuffled.weights, plain.weights[:, order], atol=1e-8)


def test_both_solvers_agree_in_the_papers_regime(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=40)
    closed = wcme.estimate(reference, frames, solver="kabsch", tol=1e-12)
    linear = wcme.estimate(reference, frames, solver="linearised", tol=1e-12)
    gap = np.degrees(Rotation.from_matrix(closed.rotation @ linear.rotation.transpose(0, 2, 1)).magnitude())
    assert gap.max() < 1e-7
    np.testing.assert_allclose(linear.translation, closed.translation, atol=1e-10)


def test_missing_points_get_zero_weight_and_match_deleting_them(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=3)
    gone = rng.choice(reference.shape[0], 40, replace=False)
    holey = frames.copy()
    holey[1, gone] = np.nan
    result = wcme.estimate(reference, holey)
    assert np.isfinite(result.rotation).all() and np.isfinite(result.translation).all()
    assert result.missing[1, gone].all() and result.missing.sum() == 40
    assert (result.weights[1, gone] == 0).all() and not result.rigid[1, gone].any()
    keep = np.setdiff1d(np.arange(reference.shape[0]), gone)
    alone = wcme.estimate(reference[keep], frames[1, keep])
    np.testing.assert_allclose(result.rotation[1], alone.rotation[0], atol=1e-12)
    assert np.isnan(result.residuals[1, gone]).all()


def test_missing_reference_points_are_missing_in_every_frame(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=2)
    reference = reference.copy()
    reference[[3, 7]] = np.nan
    result = wcme.estimate(reference, frames)
    assert result.missing[:, [3, 7]].all()


def test_inputs_are_not_modified(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=4)
    frames[0, 5] = np.nan
    before_reference, before_frames = reference.copy(), frames.copy()
    wcme.estimate(reference, frames)
    baselines.fit_ransac(reference, frames, n_trials=5)
    np.testing.assert_array_equal(reference, before_reference)
    np.testing.assert_array_equal(frames, before_frames)


def test_single_frame_input(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=1)
    result = wcme.estimate(reference, frames[0])
    assert result.rotation.shape == (1, 3, 3) and result.weights.shape == (1, reference.shape[0])


#: Options that switch the frame screen's scale and wild-sample checks off, for the
#: constructed cases below whose points move by up to kilometres on purpose.
UNSCREENED = dict(wild_factor=np.inf, scale_tolerance=np.inf)


def collapsing_case(n_points=41):
    """Residuals that grow geometrically: each re-weighting halves the rigid set.

    Most points move by more than the shape's size (up to 15 km), which the
    frame screen would report; pass :data:`UNSCREENED` to study the loop itself.
    """
    rng = np.random.default_rng(3)
    reference = rng.normal(scale=0.05, size=(n_points, 3))
    frame = reference.copy()
    directions = rng.normal(size=(n_points, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    frame += directions * (1e-4 * 1.6 ** np.arange(n_points))[:, None]
    return reference, frame


def test_unguarded_loop_collapses_and_the_floor_holds():
    reference, frame = collapsing_case()
    bare = wcme.estimate(reference, frame, min_rigid=3, **UNSCREENED)
    assert bare.n_rigid[0] <= 5  # the plain rule keeps cutting the rigid set down
    guarded = wcme.estimate(reference, frame, min_rigid=12, **UNSCREENED)
    assert guarded.floor_hit[0]
    assert guarded.n_rigid[0] >= 12
    fraction = wcme.estimate(reference, frame, min_rigid=0.5, **UNSCREENED)
    assert fraction.n_rigid[0] >= 21


def test_iteration_cap_warns_with_the_count():
    reference, frame = collapsing_case()
    with pytest.warns(wcme.ConvergenceWarning, match="1 of 1 frames"):
        result = wcme.estimate(reference, frame, max_iterations=1, min_rigid=3, **UNSCREENED)
    assert not result.converged[0]
    assert result.status.tolist() == ["not converged"]


def test_weight_is_half_at_the_mean_and_zero_at_twice_the_mean():
    residuals = np.array([[1.0, 1.0, 1.0, 2.0, 0.0, 3.0]])
    rigid = np.array([[True, True, True, True, True, False]])
    weights, new_rigid = wcme.wcme_weights(residuals, rigid)
    mean = residuals[0, :5].mean()  # 1.0, over the points rigid now
    assert mean == 1.0
    np.testing.assert_allclose(weights[0, :3], 0.5)
    assert weights[0, 3] == 0 and not new_rigid[0, 3]  # at 2 ē: non-rigid
    assert weights[0, 4] == 1.0
    assert weights[0, 5] == 0 and not new_rigid[0, 5]  # was non-rigid: stays out


@pytest.mark.parametrize(
    "reference, frames, message",
    [
        (np.zeros((5, 2)), np.zeros((1, 5, 2)), "reference has shape"),
        (np.zeros((5, 3)), np.zeros((2, 6, 3)), "frames have 6 points but the reference has 5"),
        (np.zeros((5, 3)), np.zeros((0, 5, 3)), "F = 0"),
        (np.zeros((5, 3)), np.zeros((2, 5, 3, 1)), "frames has shape"),
    ],
)
def test_shape_errors_name_the_problem(reference, frames, message):
    with pytest.raises(ValueError, match=message):
        wcme.estimate(reference, frames)


def test_a_frame_with_too_few_usable_points_gets_its_status_and_no_pose(rng):
    reference = rng.normal(size=(5, 3))
    frames = np.stack([reference, reference])
    frames[1, :3] = np.nan
    with pytest.warns(BadFrameWarning, match=r"1 too few points \(first: frame 1\)"):
        result = wcme.estimate(reference, frames)
    assert result.status.tolist() == ["ok", "too few points"]
    assert np.isnan(result.rotation[1]).all() and np.isnan(result.translation[1]).all()
    assert not result.rigid[1].any() and not result.converged[1]
    np.testing.assert_allclose(result.rotation[0], np.eye(3), atol=1e-12)


def test_collinear_points_make_the_frame_degenerate():
    reference = np.column_stack([np.arange(6.0), np.zeros(6), np.zeros(6)])
    reference[5] = [0.0, 1.0, 0.0]
    frames = np.stack([reference, reference, reference])
    frames[2, 5] = np.nan  # the only point off the line goes missing in frame 2
    with pytest.warns(BadFrameWarning, match="1 degenerate"):
        result = wcme.estimate(reference, frames)
    assert result.status.tolist() == ["ok", "ok", "degenerate"]
    assert np.isnan(result.rotation[2]).all()


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(power=0), "power=0"),
        (dict(solver="svd"), "solver='svd'"),
        (dict(tol=-1.0), "tol=-1.0"),
        (dict(max_iterations=0), "max_iterations=0"),
        (dict(min_rigid=1.5), "min_rigid=1.5"),
        (dict(gauss_newton_iterations=0, solver="linearised"), "gauss_newton_iterations=0"),
    ],
)
def test_bad_options_are_named(rng, options, message):
    reference = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match=message):
        wcme.estimate(reference, reference[None] + 0.01 * rng.normal(size=(1, 10, 3)), **options)


def test_pose_is_the_inverse_of_compensation(rng):
    reference, frames, rotation, translation, _ = paper_like_case(rng, n_frames=5, noise=0.0, deformation=0.0)
    result = wcme.estimate(reference, frames)
    pose_rotation, pose_translation = result.pose()
    np.testing.assert_allclose(pose_rotation, rotation, atol=1e-10)
    np.testing.assert_allclose(pose_translation, translation, atol=1e-10)
    table = result.pose_table()
    expected = Rotation.from_matrix(rotation).as_euler("xyz", degrees=True)
    np.testing.assert_allclose(
        table[["rot x [deg]", "rot y [deg]", "rot z [deg]"]].to_numpy(), expected, atol=1e-8
    )


def test_compensate_rejects_frames_of_another_length(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=3)
    result = wcme.estimate(reference, frames)
    with pytest.raises(ValueError, match="3 frames"):
        result.compensate(frames[:2])
