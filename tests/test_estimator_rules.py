"""The rules of the WCME driver (wcme.estimator), each pinned by a test: the checks of its own
arguments and their messages, masked inputs, the floor of the paper's unguarded loop, the
tolerance relative to the reference's size, the statuses a frame ends with, the warnings (their
counts, messages and the line they name), the pose of a frame without one, the backend chosen,
the default number of threads and the progress reports."""

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import wcme
from wcme import estimator
from wcme._backend import Result
from wcme.motion import BadFrameWarning
from wcme.options import check_options
from wcme.status import (
    STATUS_DEGENERATE,
    STATUS_FLOOR_HIT,
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    STATUS_SCALE,
    STATUS_TOO_FEW,
    STATUS_WILD,
)

from conftest import move, random_rigid


def _case(n_frames=6, n_points=12, seed=5, noise=1e-4):
    """A small noisy rigid motion of a point cloud the size of a face (metres)."""
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.05, size=(n_points, 3))
    rotation, translation = random_rigid(rng, n_frames)
    frames = move(reference, rotation, translation) + rng.normal(scale=noise, size=(n_frames, n_points, 3))
    return reference, frames


def _quiet(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return function(*args, **kwargs)


# --- wcme_weights: the re-weighting step of the paper ----------------------------------------------


def test_each_frame_is_weighted_by_its_own_mean_residual():
    # frame 0's residuals are ten times frame 1's: the weights are the same
    residuals = np.array([[1.0, 1.0, 3.0, 0.0], [0.1, 0.1, 0.3, 0.0]])
    rigid = np.ones((2, 4), dtype=bool)
    weights, new_rigid = wcme.wcme_weights(residuals, rigid)
    np.testing.assert_allclose(weights[0], weights[1], atol=1e-15)
    np.testing.assert_array_equal(new_rigid[0], new_rigid[1])
    # mean 1.25: x = e / 5, so 3.0 (x = 0.6) is non-rigid and 1.0 (x = 0.2) has weight cos²(0.2 π)
    np.testing.assert_allclose(weights[0], [np.cos(0.2 * np.pi) ** 2] * 2 + [0.0, 1.0], atol=1e-15)
    assert new_rigid[0].tolist() == [True, True, False, True]


def test_a_single_rigid_point_is_at_its_own_mean_and_keeps_weight_one_half():
    weights, new_rigid = wcme.wcme_weights(np.array([[2.0, 0.5]]), np.array([[False, True]]))
    np.testing.assert_allclose(weights, [[0.0, 0.5]], atol=1e-15)
    assert new_rigid.tolist() == [[False, True]]


def test_points_dropped_before_give_no_warning_at_any_power():
    residuals = np.array([[1.0, 1.0, 1.0, 2.0, 0.0, 3.0]])
    rigid = np.array([[True, True, True, True, True, False]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        weights, new_rigid = wcme.wcme_weights(residuals, rigid, power=2.5)
    np.testing.assert_allclose(weights[0], [0.5**1.25] * 3 + [0.0, 1.0, 0.0], atol=1e-15)
    assert new_rigid[0].tolist() == [True, True, True, False, True, False]


def test_residuals_below_the_resolution_count_as_the_resolution():
    # a noise-free frame: every residual is raised to the resolution, so all get the same weight
    weights, new_rigid = wcme.wcme_weights(
        np.array([[0.0, 1e-20, 2e-20]]), np.ones((1, 3), bool), resolution=1e-12
    )
    np.testing.assert_allclose(weights, np.cos(np.pi / 4) ** 2, atol=1e-15)
    assert new_rigid.all()


# --- check_min_rigid: a count above the points makes WCME a least-squares fit ---------------------


def test_min_rigid_may_equal_the_number_of_points_but_not_exceed_it():
    estimator.check_min_rigid(12, 12)
    estimator.check_min_rigid(np.int64(12), 12)
    with pytest.raises(ValueError) as error:
        estimator.check_min_rigid(13, 12)
    assert str(error.value) == (
        "min_rigid=13 is more than the 12 points of the reference, so no point could ever be "
        "dropped; give a count up to 12 or a fraction such as 0.1"
    )
    with pytest.raises(ValueError, match="min_rigid=13 is more than the 12 points"):
        estimator.check_min_rigid(np.int64(13), 12)


def test_min_rigid_fractions_and_flags_are_not_counts_of_points():
    # a fraction is of each frame's points, never more than all of them; True is no count
    # (wcme.options refuses it with its own message)
    estimator.check_min_rigid(0.99, 3)
    estimator.check_min_rigid(5.0, 3)
    estimator.check_min_rigid(True, 0)
    estimator.check_min_rigid(np.True_, 0)


def test_min_rigid_is_checked_against_the_points_finite_in_the_reference():
    reference, frames = _case()
    holey = reference.copy()
    holey[:2] = np.nan  # 10 finite points left
    _quiet(wcme.estimate, holey, frames, min_rigid=10)
    with pytest.raises(ValueError, match="min_rigid=11 is more than the 10 points of the reference"):
        wcme.estimate(holey, frames, min_rigid=11)


# --- estimate_with: its own arguments ---------------------------------------------------------


def test_estimate_with_wants_a_weight_options_object_and_says_how_to_build_one():
    reference, frames = _case()
    with pytest.raises(TypeError) as error:
        estimator.estimate_with(reference, frames, {"power": 2.0})
    assert str(error.value) == (
        "options={'power': 2.0} must be a WeightOptions; build it with "
        "wcme.options.check_options(power=..., tol=...)"
    )


@pytest.mark.parametrize("chunk_size", [0, -3, 2.5, True, np.True_, False])
def test_chunk_size_must_be_a_positive_whole_number(chunk_size):
    reference, frames = _case()
    with pytest.raises(ValueError) as error:
        wcme.estimate(reference, frames, chunk_size=chunk_size)
    assert str(error.value) == f"chunk_size={chunk_size!r} must be a positive whole number of frames"


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, np.True_, False])
def test_workers_must_be_a_positive_whole_number_or_none(workers):
    reference, frames = _case()
    with pytest.raises(ValueError) as error:
        wcme.estimate(reference, frames, workers=workers)
    assert str(error.value) == f"workers={workers!r} must be a positive whole number of threads or None"


def test_whole_numbers_of_any_type_are_accepted_as_chunk_size_and_workers():
    reference, frames = _case(n_frames=5)
    plain = wcme.estimate(reference, frames, backend="numpy")
    for chunk_size, workers in [(1, 1), (2.0, 2.0), (np.int64(3), np.int64(2)), (5, None)]:
        result = wcme.estimate(reference, frames, backend="numpy", chunk_size=chunk_size, workers=workers)
        np.testing.assert_array_equal(result.rotation, plain.rotation)
        np.testing.assert_array_equal(result.iterations, plain.iterations)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("chunk_size, workers", [(1, 1), (2, 1), (2, 3), (4, 2), (7, 1)])
def test_every_frame_is_screened_and_fitted_whatever_the_chunks_and_threads(backend, chunk_size, workers):
    if backend == "numba":
        pytest.importorskip("numba", reason="the numba backend needs numba (environment.txt)")
    reference, frames = _case(n_frames=7)
    frames[2, :10] = np.nan  # too few points
    frames[5] *= 10.0  # another scale
    result = _quiet(wcme.estimate, reference, frames, backend=backend, chunk_size=chunk_size, workers=workers)
    assert result.status.tolist() == [
        STATUS_OK,
        STATUS_OK,
        STATUS_TOO_FEW,
        STATUS_OK,
        STATUS_OK,
        STATUS_SCALE,
        STATUS_OK,
    ]
    one = _quiet(wcme.estimate, reference, frames, backend=backend, chunk_size=7, workers=1)
    np.testing.assert_array_equal(result.rotation, one.rotation)
    np.testing.assert_array_equal(result.missing, one.missing)
    assert (result.iterations[[0, 1, 3, 4, 6]] >= 2).all()


def test_anderson_acceleration_is_refused_where_the_numpy_backend_runs():
    reference, frames = _case()
    message = (
        "acceleration='anderson' runs in the numba backend only (solver='kabsch' with numba "
        "installed); use acceleration='none' for the numpy backend"
    )
    for options in [
        dict(backend="numpy"),
        dict(solver="linearised"),
        dict(backend="auto", solver="linearised"),
    ]:
        with pytest.raises(ValueError) as error:
            wcme.estimate(reference, frames, acceleration="anderson", **options)
        assert str(error.value) == message


# --- masked inputs ------------------------------------------------------------------------------


def test_masked_frame_entries_are_missing_points_like_nan():
    reference, frames = _case()
    mask = np.zeros(frames.shape, dtype=bool)
    mask[1, 3, 0] = True  # one coordinate masked: the whole point is missing
    mask[4, [0, 5], :] = True
    masked = np.ma.masked_array(frames, mask=mask)
    nan_frames = frames.copy()
    nan_frames[1, 3] = np.nan
    nan_frames[4, [0, 5]] = np.nan
    result = wcme.estimate(reference, masked)
    expected = wcme.estimate(reference, nan_frames)
    assert result.missing[1, 3] and result.missing[4, [0, 5]].all() and result.missing.sum() == 3
    np.testing.assert_array_equal(result.missing, expected.missing)
    np.testing.assert_array_equal(result.rotation, expected.rotation)
    assert np.isnan(result.residuals[1, 3]) and result.weights[1, 3] == 0


def test_a_mask_per_point_is_spread_over_its_coordinates():
    reference, frames = _case()
    mask = np.zeros(frames.shape[:2] + (1,), dtype=bool)
    mask[2, 7] = True
    result = wcme.estimate(reference, np.ma.masked_array(frames, mask=np.broadcast_to(mask, frames.shape)))
    assert result.missing[2, 7] and result.missing.sum() == 1


def test_an_all_false_mask_changes_nothing_and_the_masked_frames_are_not_modified():
    reference, frames = _case()
    masked = np.ma.masked_array(frames.copy(), mask=np.zeros(frames.shape, dtype=bool))
    masked[0, 1] = np.ma.masked
    before = masked.copy()
    result = wcme.estimate(reference, masked)
    np.testing.assert_array_equal(np.ma.getmaskarray(masked), np.ma.getmaskarray(before))
    np.testing.assert_array_equal(masked.data, before.data)
    assert result.missing.sum() == 1
    unmasked = np.ma.masked_array(frames, mask=False)
    np.testing.assert_array_equal(
        wcme.estimate(reference, unmasked).rotation, wcme.estimate(reference, frames).rotation
    )


def test_unmask_gives_the_data_as_floats_and_the_mask_only_when_something_is_masked():
    data, mask = estimator.unmask(np.ma.masked_array([[1, 2, 3]], mask=[[False, True, False]]))
    assert data.dtype == np.float64 and data.tolist() == [[1.0, 2.0, 3.0]]
    assert mask.tolist() == [[False, True, False]]
    data, mask = estimator.unmask(np.ma.masked_array([[1, 2, 3]], mask=False))
    assert data.dtype == np.float64 and mask is None
    plain = np.zeros((2, 3))
    data, mask = estimator.unmask(plain)
    assert data is plain and mask is None


def test_masked_reference_rows_become_nan_and_the_reference_is_not_modified():
    values = np.arange(12.0).reshape(4, 3)
    masked = np.ma.masked_array(values.copy(), mask=np.zeros((4, 3), dtype=bool))
    masked[1, 2] = np.ma.masked
    out = estimator.masked_as_nan(masked)
    assert np.isnan(out[1]).all() and np.isfinite(np.delete(out, 1, axis=0)).all()
    np.testing.assert_array_equal(np.delete(out, 1, axis=0), np.delete(values, 1, axis=0))
    assert masked.data[1, 2] == 5.0 and not np.ma.getmaskarray(masked)[0].any()
    plain = np.zeros((2, 3))
    assert estimator.masked_as_nan(plain) is plain


def test_a_masked_reference_point_is_missing_in_every_frame():
    reference, frames = _case()
    masked = np.ma.masked_array(reference, mask=np.zeros(reference.shape, dtype=bool))
    masked[4] = np.ma.masked
    result = wcme.estimate(masked, frames)
    assert result.missing[:, 4].all() and result.missing.sum() == frames.shape[0]


def test_a_masked_array_keeps_its_nan_points_missing_too():
    reference, frames = _case()
    data = frames.copy()
    data[3, 2] = np.nan  # not masked, but not a number either
    mask = np.zeros(frames.shape, dtype=bool)
    mask[3, 6] = True
    result = wcme.estimate(reference, np.ma.masked_array(data, mask=mask))
    assert result.missing[3, [2, 6]].all() and result.missing.sum() == 2
    assert np.isfinite(result.rotation).all()


# --- the loop's options as the kernel sees them ----------------------------------------------------


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_the_tolerance_is_relative_to_the_size_of_the_reference(backend):
    if backend == "numba":
        pytest.importorskip("numba", reason="the numba backend needs numba (environment.txt)")
    reference, frames = _case(n_frames=8, n_points=30, noise=2e-3)
    metres = wcme.estimate(reference, frames, backend=backend, tol=1e-6)
    millimetres = wcme.estimate(1000 * reference, 1000 * frames, backend=backend, tol=1e-6)
    np.testing.assert_array_equal(millimetres.iterations, metres.iterations)
    np.testing.assert_array_equal(millimetres.rigid, metres.rigid)
    np.testing.assert_allclose(millimetres.rotation, metres.rotation, atol=1e-12)
    # a looser tolerance stops earlier: tol is read at all
    loose = wcme.estimate(reference, frames, backend=backend, tol=1e-2)
    assert loose.iterations.sum() < metres.iterations.sum()


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_the_unguarded_loop_stops_only_when_no_point_would_stay_rigid(backend):
    """min_rigid=0: the paper's loop as printed; its floor is one point, not three."""
    if backend == "numba":
        pytest.importorskip("numba", reason="the numba backend needs numba (environment.txt)")
    rng = np.random.default_rng(3)
    reference = rng.normal(scale=0.05, size=(41, 3))
    directions = rng.normal(size=(41, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    frame = reference + directions * (1e-4 * 1.6 ** np.arange(41))[:, None]
    bare = _quiet(wcme.estimate, reference, frame, backend=backend, **wcme.estimator.NO_FLOOR)
    floored = _quiet(
        wcme.estimate,
        reference,
        frame,
        backend=backend,
        min_rigid=3,
        **dict(wild_factor=np.inf, scale_tolerance=np.inf),
    )
    assert bare.n_rigid[0] < 3 <= floored.n_rigid[0]


def test_the_linearised_solver_takes_its_gauss_newton_passes():
    reference, frames = _case(n_frames=3, n_points=20)
    results = [
        _quiet(
            wcme.estimate,
            reference,
            frames,
            solver="linearised",
            gauss_newton_iterations=passes,
            max_iterations=1,
        )
        for passes in (1, 2)
    ]
    assert not np.array_equal(results[0].rotation, results[1].rotation)


# --- the statuses a frame ends with -------------------------------------------------------------


def test_final_status_of_fitted_frames_follows_the_screen_then_the_floor_then_convergence():
    screened = np.array(["", "", "", "", STATUS_WILD, STATUS_WILD, STATUS_WILD])
    converged = np.array([True, True, False, False, True, True, False])
    floor_hit = np.array([False, True, False, True, False, True, True])
    before = screened.copy()
    status = estimator.final_status(screened, converged, floor_hit)
    assert status.tolist() == [
        STATUS_OK,
        STATUS_FLOOR_HIT,
        STATUS_NOT_CONVERGED,
        STATUS_NOT_CONVERGED,
        STATUS_WILD,  # the dropped samples are what the caller is told, floor hit or not
        STATUS_WILD,
        STATUS_NOT_CONVERGED,  # not converged says more than wild samples dropped
    ]
    np.testing.assert_array_equal(screened, before)


def test_final_status_keeps_the_screens_failures_whatever_the_loop_reports():
    screened = np.array([STATUS_TOO_FEW, STATUS_DEGENERATE, STATUS_SCALE] * 2, dtype="<U20")
    converged = np.array([False] * 3 + [True] * 3)
    floor_hit = np.array([True] * 3 + [False] * 3)
    status = estimator.final_status(screened, converged, floor_hit)
    assert status.tolist() == screened.tolist()


def test_estimate_reports_the_statuses_in_full():
    reference, frames = _case(n_frames=4)
    frames[1, :10] = np.nan
    frames[2] = frames[2, :1]  # every point at one place
    frames[3] *= 100.0
    result = _quiet(wcme.estimate, reference, frames)
    assert result.status.tolist() == [STATUS_OK, STATUS_TOO_FEW, STATUS_DEGENERATE, STATUS_SCALE]
    assert result.status.dtype.itemsize >= 4 * len(STATUS_SCALE)


# --- the warnings: counts, messages, and the caller's line ---------------------------------------


def test_bad_frames_are_counted_by_status_in_one_warning_naming_the_first():
    status = np.array([STATUS_OK, STATUS_WILD, STATUS_SCALE, STATUS_FLOOR_HIT, STATUS_TOO_FEW, STATUS_WILD])
    with pytest.warns(BadFrameWarning) as caught:
        estimator.warn_bad_frames(status)
    assert len(caught) == 1
    assert str(caught[0].message) == (
        "4 of 6 frames: 1 too few points, 1 scale mismatch, 2 wild samples dropped (first: frame 1); "
        "frames without a pose have NaN rotation and translation, see the result's status"
    )


def test_frames_that_are_ok_floor_hit_or_not_converged_give_no_bad_frame_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        estimator.warn_bad_frames(np.array([STATUS_OK, STATUS_FLOOR_HIT, STATUS_NOT_CONVERGED]))


def test_the_bad_frame_warning_names_the_first_bad_frame_even_when_it_is_frame_0():
    with pytest.warns(BadFrameWarning, match=r"1 of 2 frames: 1 degenerate \(first: frame 0\)"):
        estimator.warn_bad_frames(np.array([STATUS_DEGENERATE, STATUS_OK]))


def _capped_case():
    """One frame whose residuals have not settled after one iteration, one without enough points."""
    reference, frames = _case(n_frames=2, n_points=12, noise=2e-3)
    frames[1, :10] = np.nan
    return reference, frames


def test_the_convergence_warning_counts_the_fitted_frames_that_hit_the_cap():
    reference, frames = _capped_case()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = wcme.estimate(reference, frames, max_iterations=1)
    found = [w for w in caught if issubclass(w.category, wcme.ConvergenceWarning)]
    assert len(found) == 1
    assert str(found[0].message) == (
        "1 of 2 frames reached max_iterations=1 before their residuals settled to tol=1e-08 of the "
        "reference's size (first: frame 0); raise max_iterations or tol"
    )
    assert result.status.tolist() == [STATUS_NOT_CONVERGED, STATUS_TOO_FEW]
    assert not result.converged.any()


def test_frames_without_a_pose_never_count_as_not_converged():
    reference, frames = _case(n_frames=2)
    frames[0, :10] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("error", wcme.ConvergenceWarning)
        result = _quiet_bad(wcme.estimate, reference, frames)
    assert result.status.tolist() == [STATUS_TOO_FEW, STATUS_OK]
    assert result.converged.tolist() == [False, True]


def _quiet_bad(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BadFrameWarning)
        return function(*args, **kwargs)


def _warn_for_my_caller():
    warnings.warn("test", UserWarning, stacklevel=2)


def test_python_puts_a_warning_at_the_line_of_the_callers_call():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        line = sys._getframe().f_lineno + 1
        _warn_for_my_caller()
    assert (caught[0].filename, caught[0].lineno) == (__file__, line)


def test_the_spy_points_where_python_does_and_steps_over_a_mutation_tools_wrapper(warning_spy):
    line = sys._getframe().f_lineno + 1
    _warn_for_my_caller()
    assert warning_spy.where(UserWarning) == (__file__, line)
    namespace = {}  # a wrapper frame whose file is in a folder named mutmut, as the tool's are
    exec(
        compile("def wrapper(f):\n    return f()\n", str(Path("tool", "mutmut", "wrap.py")), "exec"),
        namespace,
    )
    line = sys._getframe().f_lineno + 1
    namespace["wrapper"](_warn_for_my_caller)
    assert [where for _, *where in warning_spy.of(UserWarning)][-1] == [__file__, line]


@pytest.mark.parametrize("category", [wcme.ConvergenceWarning, BadFrameWarning])
def test_the_warnings_name_the_line_that_called_estimate(warning_spy, category):
    reference, frames = _capped_case()
    line = sys._getframe().f_lineno + 1
    wcme.estimate(reference, frames, max_iterations=1)
    assert warning_spy.where(category) == (__file__, line)


@pytest.mark.parametrize("category", [wcme.ConvergenceWarning, BadFrameWarning])
def test_the_warnings_name_the_line_that_called_estimate_with(warning_spy, category):
    reference, frames = _capped_case()
    options = check_options(max_iterations=1)
    line = sys._getframe().f_lineno + 1
    estimator.estimate_with(reference, frames, options)
    assert warning_spy.where(category) == (__file__, line)


def _relay(reference, frames, options):
    """A caller of estimate_with that passes the warnings on to its own caller."""
    return estimator.estimate_with(reference, frames, options, stacklevel=2)


@pytest.mark.parametrize("category", [wcme.ConvergenceWarning, BadFrameWarning])
def test_a_caller_of_estimate_with_passes_the_warnings_on_to_its_own_caller(warning_spy, category):
    reference, frames = _capped_case()
    options = check_options(max_iterations=1)
    line = sys._getframe().f_lineno + 1
    _relay(reference, frames, options)
    assert warning_spy.where(category) == (__file__, line)


def _checker(status):
    """A caller of warn_bad_frames whose own caller is named by the warning (the default)."""
    estimator.warn_bad_frames(status)


def test_warn_bad_frames_names_the_caller_of_its_caller_by_default(warning_spy):
    line = sys._getframe().f_lineno + 1
    _checker(np.array([STATUS_TOO_FEW]))
    assert warning_spy.where(BadFrameWarning) == (__file__, line)


# --- frames without a pose --------------------------------------------------------------------


def _filled_result(n_frames=3, n_points=4):
    result = Result(n_frames, n_points)
    result.rotation[:] = np.eye(3)
    result.translation[:] = 1.0
    result.weights[:] = 0.5
    result.rigid[:] = True
    result.residuals[:] = 0.25
    result.iterations[:] = 7
    result.converged[:] = True
    result.floor_hit[:] = True
    return result


def test_a_failed_frame_gets_a_nan_pose_no_weights_no_rigid_points_and_no_iterations():
    result = _filled_result()
    estimator.mark_failed(result, np.array([False, True, False]))
    assert np.isnan(result.rotation[1]).all() and np.isnan(result.translation[1]).all()
    assert (result.weights[1] == 0).all() and not result.rigid[1].any()
    assert np.isnan(result.residuals[1]).all()
    assert result.iterations[1] == 0 and not result.converged[1] and not result.floor_hit[1]
    # the other frames keep what the loop gave them
    kept = _filled_result()
    for name in Result.FIELDS:
        np.testing.assert_array_equal(getattr(result, name)[[0, 2]], getattr(kept, name)[[0, 2]])


def test_marking_no_failed_frame_changes_nothing():
    result = _filled_result()
    estimator.mark_failed(result, np.zeros(3, dtype=bool))
    kept = _filled_result()
    for name in Result.FIELDS:
        np.testing.assert_array_equal(getattr(result, name), getattr(kept, name))


def test_estimate_gives_a_frame_without_a_pose_no_fit_at_all():
    reference, frames = _case(n_frames=3)
    frames[1, 2:] = np.nan
    result = _quiet(wcme.estimate, reference, frames)
    assert result.status[1] == STATUS_TOO_FEW
    assert np.isnan(result.rotation[1]).all() and np.isnan(result.translation[1]).all()
    assert (
        (result.weights[1] == 0).all() and not result.rigid[1].any() and np.isnan(result.residuals[1]).all()
    )
    assert result.iterations[1] == 0 and not result.converged[1] and not result.floor_hit[1]
    assert result.missing[1].sum() == 10 and np.isfinite(result.residuals[[0, 2]]).all()


# --- the backend -------------------------------------------------------------------------------


def test_the_numpy_path_is_taken_for_the_numpy_backend_and_for_auto_with_the_linearised_solver():
    assert estimator._numba_kernel("numpy", "kabsch") is None
    assert estimator._numba_kernel("numpy", "linearised") is None
    assert estimator._numba_kernel("auto", "linearised") is None


def test_the_numba_backend_runs_the_kabsch_solver_only():
    with pytest.raises(ValueError) as error:
        estimator._numba_kernel("numba", "linearised")
    assert str(error.value) == (
        "backend='numba' runs solver='kabsch' only, not solver='linearised'; "
        "use backend='numpy' or 'auto' for it"
    )


def test_an_unknown_backend_is_named_with_the_known_ones():
    with pytest.raises(ValueError) as error:
        estimator._numba_kernel("gpu", "kabsch")
    assert str(error.value) == "backend='gpu' is not known; use one of ('auto', 'numba', 'numpy')"


def test_auto_and_numba_take_the_compiled_kernel_when_numba_imports():
    pytest.importorskip("numba", reason="the numba backend needs numba (environment.txt)")
    from wcme._kernel import run_kernel

    assert estimator._numba_kernel("auto", "kabsch") is run_kernel
    assert estimator._numba_kernel("numba", "kabsch") is run_kernel


def test_without_numba_auto_falls_back_to_numpy_and_numba_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "wcme._kernel", None)  # importing it raises ImportError
    assert estimator._numba_kernel("auto", "kabsch") is None
    with pytest.raises(ValueError) as error:
        estimator._numba_kernel("numba", "kabsch")
    message = str(error.value)
    assert message.startswith("backend='numba' needs numba (") and "wcme._kernel" in message
    assert message.endswith("); install it or use backend='numpy'")
    assert isinstance(error.value.__cause__, ImportError)


# --- threads ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "cores, n_frames, chunk_size, expected",
    [
        (8, 10_000, 256, 4),  # at most 4 threads
        (2, 10_000, 256, 2),  # at most one per core
        (None, 10_000, 256, 1),  # cores unknown: one
        (8, 600, 256, 2),  # a full chunk each
        (8, 511, 256, 1),
        (8, 512, 256, 2),
        (8, 100, 256, 1),  # fewer frames than a chunk: still one
        (3, 10_000, 1, 3),
    ],
)
def test_by_default_one_thread_per_core_at_most_four_each_with_a_full_chunk(
    monkeypatch, cores, n_frames, chunk_size, expected
):
    monkeypatch.setattr(estimator.os, "cpu_count", lambda: cores)
    assert estimator.worker_count(None, n_frames, chunk_size) == expected


def test_a_given_number_of_workers_is_used_as_is():
    assert estimator.worker_count(3, 10, 256) == 3
    assert estimator.worker_count(np.int64(6), 10_000, 1) == 6
    assert type(estimator.worker_count(2.0, 10, 1)) is int


class _Pools:
    """Records the threads of every pool that estimate starts."""

    def __init__(self, monkeypatch):
        self.sizes = []
        real = estimator.ThreadPoolExecutor
        pools = self

        class Recording(real):
            def __init__(self, max_workers=None, *args, **kwargs):
                pools.sizes.append(max_workers)
                super().__init__(max_workers, *args, **kwargs)

        monkeypatch.setattr(estimator, "ThreadPoolExecutor", Recording)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("workers", [2, 3])
def test_the_given_number_of_threads_screens_then_fits_the_frames(monkeypatch, backend, workers):
    if backend == "numba":
        pytest.importorskip("numba", reason="the numba backend needs numba (environment.txt)")
    pools = _Pools(monkeypatch)
    reference, frames = _case(n_frames=10)
    wcme.estimate(reference, frames, backend=backend, chunk_size=2, workers=workers)
    assert pools.sizes == [workers, workers]


def test_one_thread_runs_without_a_pool(monkeypatch):
    pools = _Pools(monkeypatch)
    reference, frames = _case(n_frames=10)
    result = wcme.estimate(reference, frames, chunk_size=2, workers=1)
    assert pools.sizes == [] and result.converged.all()


# --- progress -------------------------------------------------------------------------------------


def test_progress_is_off_for_false_and_for_none():
    reference, frames = _case(n_frames=3)
    plain = wcme.estimate(reference, frames)
    for progress in (False, None):
        result = wcme.estimate(reference, frames, progress=progress)
        np.testing.assert_array_equal(result.rotation, plain.rotation)


def test_estimate_and_estimate_with_show_no_progress_unless_asked(monkeypatch):
    import tqdm.auto

    def no_bar(**kwargs):
        raise AssertionError(f"a progress bar was shown: {kwargs}")

    monkeypatch.setattr(tqdm.auto, "tqdm", no_bar)
    reference, frames = _case(n_frames=3)
    assert estimator.estimate_with(reference, frames, check_options()).converged.all()
    assert wcme.estimate(reference, frames).converged.all()


def test_a_progress_callable_gets_the_frames_done_so_far_and_the_total():
    calls = []
    report = estimator._progress_reporter(lambda done, total: calls.append((done, total)), 10)
    report(3)
    report(0)  # a step that finished no frame: not reported
    report(4)
    report(None)  # the end: nothing more to report
    assert calls == [(3, 10), (7, 10)]


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_estimate_reports_every_frame_once_failed_frames_first(backend):
    if backend == "numba":
        pytest.importorskip("numba", reason="the numba backend needs numba (environment.txt)")
    reference, frames = _case(n_frames=9)
    frames[[2, 6], :10] = np.nan
    calls = []
    _quiet(
        wcme.estimate,
        reference,
        frames,
        backend=backend,
        chunk_size=4,
        workers=1,
        progress=lambda done, total: calls.append((done, total)),
    )
    assert calls[0] == (2, 9) and calls[-1] == (9, 9)
    assert all(total == 9 for _, total in calls)
    done = [d for d, _ in calls]
    assert done == sorted(set(done))


def test_progress_from_several_threads_adds_up_to_every_frame():
    reference, frames = _case(n_frames=40)
    calls = []
    wcme.estimate(
        reference,
        frames,
        backend="numpy",
        chunk_size=4,
        workers=3,
        progress=lambda d, t: calls.append((d, t)),
    )
    assert calls[-1] == (40, 40) and [d for d, _ in calls] == sorted({d for d, _ in calls})


def test_progress_true_shows_a_bar_over_the_frames_and_closes_it(monkeypatch):
    import tqdm.auto

    bars = []

    class Bar:
        def __init__(self, **kwargs):
            self.kwargs, self.updates, self.closed = kwargs, [], False
            bars.append(self)

        def update(self, k):
            self.updates.append(k)

        def close(self):
            self.closed = True

    monkeypatch.setattr(tqdm.auto, "tqdm", Bar)
    report = estimator._progress_reporter(True, 12)
    report(5)
    report(7)
    assert not bars[0].closed
    report(None)
    assert bars[0].kwargs == {"total": 12, "unit": "frame", "desc": "wcme"}
    assert bars[0].updates == [5, 7] and bars[0].closed


@pytest.mark.parametrize("progress", ["yes", 1, 0])
def test_progress_that_is_neither_a_flag_nor_a_callable_is_refused(progress):
    with pytest.raises(ValueError) as error:
        estimator._progress_reporter(progress, 10)
    assert str(error.value) == f"progress={progress!r} must be True, False or a callable(done, total)"


# --- the solver and the acceleration reach the loop --------------------------------------------------


def test_the_numpy_backend_solves_kabsch_in_closed_form():
    """A noise-free frame turned by 150°: exact in closed form, not after one linearised iteration."""
    rng = np.random.default_rng(11)
    reference = rng.normal(scale=0.05, size=(20, 3))
    angle = np.radians(150.0)
    turn = np.array(
        [[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]]
    )
    frame = reference @ turn.T + 0.01
    closed = _quiet(wcme.estimate, reference, frame, backend="numpy", solver="kabsch", max_iterations=1)
    linear = _quiet(wcme.estimate, reference, frame, backend="numpy", solver="linearised", max_iterations=1)
    np.testing.assert_allclose(closed.rotation[0], turn.T, atol=1e-12)
    assert np.abs(linear.rotation[0] - turn.T).max() > 1e-3


def _anderson_case():
    from conftest import paper_like_case

    reference, frames, _, _, _ = paper_like_case(np.random.default_rng(4), n_frames=20)
    return reference, frames


def test_anderson_acceleration_reaches_the_loop_and_takes_fewer_fits():
    pytest.importorskip("numba", reason="acceleration='anderson' needs numba (environment.txt)")
    reference, frames = _anderson_case()
    plain = wcme.estimate(reference, frames, acceleration="none")
    fast = wcme.estimate(reference, frames, acceleration="anderson")
    assert fast.iterations.sum() < plain.iterations.sum()
    np.testing.assert_array_equal(fast.rigid, plain.rigid)


def test_the_plain_loop_is_the_same_in_both_backends():
    pytest.importorskip("numba", reason="the numba backend needs numba (environment.txt)")
    reference, frames = _anderson_case()
    compiled = wcme.estimate(reference, frames, backend="numba")
    pool = wcme.estimate(reference, frames, backend="numpy")
    np.testing.assert_array_equal(compiled.iterations, pool.iterations)
    np.testing.assert_array_equal(compiled.rigid, pool.rigid)


# --- every option of estimate reaches the loop -----------------------------------------------------


def test_wild_factor_reaches_the_screen():
    reference, frames = _case(n_frames=3)
    frames[1, 4] += 0.3  # one sample 30 cm off, on a shape 5 cm across
    assert _quiet(wcme.estimate, reference, frames).status.tolist() == [STATUS_OK, STATUS_WILD, STATUS_OK]
    kept = wcme.estimate(reference, frames, wild_factor=np.inf)
    assert kept.status.tolist() == [STATUS_OK] * 3 and not kept.missing[1, 4]


def test_scale_tolerance_reaches_the_screen():
    reference, frames = _case(n_frames=3)
    frames[2] *= 1.5
    assert wcme.estimate(reference, frames).status.tolist() == [STATUS_OK] * 3
    strict = _quiet(wcme.estimate, reference, frames, scale_tolerance=1.2)
    assert strict.status.tolist() == [STATUS_OK, STATUS_OK, STATUS_SCALE]


def test_anderson_depth_reaches_the_loop():
    pytest.importorskip("numba", reason="acceleration='anderson' needs numba (environment.txt)")
    reference, frames = _anderson_case()
    fits = {
        depth: wcme.estimate(
            reference, frames, acceleration="anderson", anderson_depth=depth
        ).iterations.sum()
        for depth in (1, 3)
    }
    assert fits[1] != fits[3]


def test_the_compiled_backend_reports_progress_after_every_chunk():
    pytest.importorskip("numba", reason="the numba backend needs numba (environment.txt)")
    reference, frames = _case(n_frames=5)
    for chunk_size, expected in [(1, [1, 2, 3, 4, 5]), (256, [5])]:
        calls = []
        wcme.estimate(
            reference, frames, backend="numba", chunk_size=chunk_size, workers=1, progress=_collect(calls)
        )
        assert calls == expected


def _collect(calls):
    """A progress callable that keeps the frames done."""
    return lambda done, total: calls.append(done)


def test_masked_entries_blank_whole_points_of_frames_too():
    values = np.arange(24.0).reshape(2, 4, 3)
    mask = np.zeros(values.shape, dtype=bool)
    mask[0, 1, 2] = mask[1, 3, 0] = True
    out = estimator.masked_as_nan(np.ma.masked_array(values, mask=mask))
    assert np.isnan(out).any(axis=2).tolist() == [[False, True, False, False], [False, False, False, True]]
    assert np.isnan(out[0, 1]).all() and np.isnan(out[1, 3]).all()


def test_the_result_names_the_method_and_keeps_the_options_it_ran_with():
    reference, frames = _case(n_frames=2)
    options = check_options(power=4.0, tol=1e-9)
    result = estimator.estimate_with(reference, frames, options)
    assert result.method == "wcme"
    assert result.options is options
    assert wcme.estimate(reference, frames, power=4.0, tol=1e-9).options == options
