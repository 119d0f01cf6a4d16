"""The rules of the shared result type and input checks (wcme.motion), each pinned by a test:
the status a result derives, its pose table, the copies made of the inputs, the data's size
and round-off floor, the usable-point checks and their messages, count-or-fraction options
and the random generator a seed stands for."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wcme import motion
from wcme.status import STATUS_FLOOR_HIT, STATUS_NOT_CONVERGED, STATUS_OK, STATUS_WIDTH

# Four points spread in 3-D, and a fifth on the line through the first two.
SPREAD = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1], [0.2, 0.0, 0.0]])


def _estimate(rotation, translation, converged, floor_hit, status=None, n_points=4):
    n_frames = rotation.shape[0]
    return motion.MotionEstimate(
        rotation=rotation,
        translation=translation,
        weights=np.ones((n_frames, n_points)),
        rigid=np.ones((n_frames, n_points), dtype=bool),
        residuals=np.zeros((n_frames, n_points)),
        iterations=np.zeros(n_frames, dtype=int),
        converged=np.asarray(converged),
        floor_hit=np.asarray(floor_hit),
        missing=np.zeros((n_frames, n_points), dtype=bool),
        method="test",
        status=status,
    )


def _identity(n_frames):
    return np.repeat(np.eye(3)[None], n_frames, axis=0), np.zeros((n_frames, 3))


def test_status_is_derived_from_floor_hit_then_converged():
    rotation, translation = _identity(4)
    result = _estimate(rotation, translation, [True, False, True, False], [False, False, True, True])
    assert result.status.tolist() == [STATUS_OK, STATUS_NOT_CONVERGED, STATUS_FLOOR_HIT, STATUS_FLOOR_HIT]
    # wide enough for every status, whatever the statuses present
    assert result.status.dtype == np.dtype(f"<U{STATUS_WIDTH}")
    given = _estimate(rotation[:1], translation[:1], [True], [False], status=["ok"])
    assert given.status.dtype == np.dtype(f"<U{STATUS_WIDTH}")


def test_summary_counts_statuses_in_the_order_of_statuses():
    rotation, translation = _identity(3)
    result = _estimate(rotation, translation, [False, True, False], [False, False, False])
    assert result.summary() == {STATUS_OK: 1, STATUS_NOT_CONVERGED: 2}


def test_compensate_takes_a_single_frame_for_a_one_frame_estimate():
    rotation, translation = _identity(1)
    translation[0] = [0.01, 0.02, 0.03]
    result = _estimate(rotation, translation, [True], [False])
    moved = result.compensate(SPREAD[:4])
    np.testing.assert_allclose(moved, SPREAD[None, :4] + translation[0], atol=1e-15)


def test_pose_table_names_each_column_and_skips_frames_without_pose():
    rotation = Rotation.from_euler("xyz", [[10.0, 20.0, 30.0], [0.0, 0.0, 0.0]], degrees=True).as_matrix()
    rotation[1] = np.nan
    pose_translation = np.array([[0.01, 0.02, 0.03], [np.nan] * 3])
    # compensation = inverse of the pose: R_c = R_p.T, t_c = -R_p.T t_p
    comp_rotation = rotation.transpose(0, 2, 1)
    comp_translation = -np.einsum("fij,fj->fi", comp_rotation, pose_translation)
    result = _estimate(comp_rotation, comp_translation, [True, True], [False, False])
    table = result.pose_table()
    assert list(table.columns) == [
        "rot x [deg]",
        "rot y [deg]",
        "rot z [deg]",
        "tran x [m]",
        "tran y [m]",
        "tran z [m]",
        "points used",
    ]
    assert table.index.name == "frame"
    np.testing.assert_allclose(table.iloc[0, :3].to_numpy(), [10.0, 20.0, 30.0], atol=1e-9)
    np.testing.assert_allclose(table.iloc[0, 3:6].to_numpy(dtype=float), [0.01, 0.02, 0.03], atol=1e-15)
    assert table.iloc[1, :6].isna().all()
    assert table["points used"].tolist() == [4, 4]


def test_check_reference_copies_to_float_and_sizes_the_data():
    reference = np.array([[0.001, -0.002, 0.0], [np.inf, 0.0, 0.0], [0.0005, 0.0, 0.0]])
    before = reference.copy()
    checked, finite, scale = motion.check_reference(reference)
    np.testing.assert_array_equal(reference, before)  # the caller's array is never modified
    assert finite.tolist() == [True, False, True]
    assert np.isnan(checked[1]).all()
    assert scale == 0.002  # the largest absolute finite coordinate, even below 1 m
    ints, _, int_scale = motion.check_reference([[1, 2, 3], [4, 5, 6]])
    assert ints.dtype == np.float64 and int_scale == 6.0
    _, _, empty_scale = motion.check_reference(np.full((2, 3), np.nan))
    assert empty_scale == 1.0  # no finite coordinate: a size of 1


def test_residual_resolution_is_64_units_of_round_off_of_the_size():
    assert motion.residual_resolution(2.0) == 64 * np.finfo(float).eps * 2.0
    assert motion.residual_resolution(0.5) == 64 * np.finfo(float).eps * 0.5


def test_as_frames_reads_lists_and_ints_as_float_and_keeps_float64_uncopied():
    listed = motion.as_frames(SPREAD[:4].tolist(), 4)
    assert listed.dtype == np.float64 and listed.shape == (1, 4, 3)
    ints = motion.as_frames(np.ones((2, 4, 3), dtype=int), 4)
    assert ints.dtype == np.float64
    floats = np.ones((2, 4, 3))
    assert np.shares_memory(motion.as_frames(floats, 4), floats)
    with pytest.raises(ValueError, match=r"^frames is empty \(F = 0\); pass at least one frame$"):
        motion.as_frames(np.ones((0, 4, 3)), 4)


def test_usable_points_uses_the_compiled_pass_on_contiguous_float64(monkeypatch):
    calls = []

    class Kernel:
        @staticmethod
        def usable_points(frames, finite_reference, usable):
            calls.append(finite_reference.dtype)
            usable[:] = True

    monkeypatch.setattr(motion._screen, "_compiled_screen", lambda: Kernel)
    frames = np.zeros((2, 4, 3))
    finite = np.ones(4, dtype=bool)
    motion.usable_points(frames, finite)
    assert calls == [np.dtype(bool)]
    # anything else goes through numpy: float32, (F, N, 4), a non-contiguous view, a wrong-length mask
    for other, mask in [
        (frames.astype(np.float32), finite),
        (np.zeros((2, 4, 4)), finite),
        (np.zeros((2, 8, 3))[:, ::2], finite),
    ]:
        expected = np.isfinite(other[..., :3]).all(axis=-1) & mask
        if other.shape[2] == 3:
            np.testing.assert_array_equal(motion.usable_points(other, mask), expected)
        else:
            motion.usable_points(other, mask)
    assert len(calls) == 1


def _check(reference, usable_chunks, minimum_points=3):
    reference = np.asarray(reference, dtype=float)
    finite = np.isfinite(reference).all(axis=1)
    check = motion.UsableCheck(reference, finite, minimum_points)
    first = 0
    for usable in usable_chunks:
        usable = np.asarray(usable, dtype=bool)
        counts = check.add(usable, first_frame=first)
        np.testing.assert_array_equal(counts, usable.sum(axis=1))
        first += usable.shape[0]
    return check


def test_exactly_the_minimum_of_spread_points_passes():
    check = _check(SPREAD[:4], [[[True, True, True, False]] * 5])
    check.raise_errors()
    assert check.n_few == 0 and check.n_flat == 0


def test_too_few_names_the_first_bad_frame_across_chunks_and_counts_all():
    good = [True] * 4
    few = [True, True, False, False]
    check = _check(SPREAD[:4], [[good, good], [good, few, few, good]])
    assert check.n_few == 2
    message = (
        r"^frame 3 has only 2 usable points \(finite in the frame and the reference\); "
        r"at least 3 non-collinear points are needed \(2 frames are affected\)$"
    )
    with pytest.raises(ValueError, match=message):
        check.raise_errors()
    single = _check(SPREAD[:4], [[good, good, good], [good, few]])
    with pytest.raises(ValueError, match=r"^frame 4 has only 2 usable points .* are needed$"):
        single.raise_errors()


def test_minimum_points_is_the_callers():
    check = _check(SPREAD[:4], [[[True, True, True, False]]], minimum_points=4)
    with pytest.raises(ValueError, match="^frame 0 has only 3 usable points .*at least 4 non-collinear"):
        check.raise_errors()


def test_collinear_usable_points_are_caught_in_full_and_partial_frames():
    # points 0, 1, 4 lie on the x axis; with 2 and 3 missing in a frame, that frame is flat
    good = [True] * 5
    line = [True, True, False, False, True]
    check = _check(SPREAD, [[good, good, good], [good, good, line, good, line, good, good]])
    assert check.n_flat == 2 and check.n_few == 0
    message = (
        r"^frame 5: its 3 usable points are collinear in the reference, so no rotation about that "
        r"line can be found; add points off the line \(2 frames are affected\)$"
    )
    with pytest.raises(ValueError, match=message):
        check.raise_errors()
    single = _check(SPREAD, [[good, good, good], [good, line]])
    with pytest.raises(ValueError, match=r"^frame 4: its 3 usable points .*add points off the line$"):
        single.raise_errors()
    # a reference that is a line is flat in every frame that uses all its points
    on_line = SPREAD[[0, 1, 4]]
    full = _check(on_line, [[[True] * 3] * 4, [[True] * 3] * 2])
    assert full.n_flat == 6
    with pytest.raises(
        ValueError, match=r"^frame 0: its 3 usable points are collinear.*\(6 frames are affected\)$"
    ):
        full.raise_errors()


def test_prepare_inputs_copies_the_frames_and_checks_minimum_points():
    frames = np.repeat(SPREAD[None, :4], 2, axis=0)
    frames[1, 3] = np.inf
    before = frames.copy()
    prepared = motion.prepare_inputs(SPREAD[:4], frames)
    np.testing.assert_array_equal(frames, before)  # the caller's array is never modified
    assert np.isnan(prepared.frames[1, 3]).all()
    assert prepared.usable.tolist() == [[True] * 4, [True, True, True, False]]
    with pytest.raises(ValueError, match="^frame 1 has only 3 usable points .*at least 4 non-collinear"):
        motion.prepare_inputs(SPREAD[:4], frames, minimum_points=4)


def test_resolve_count_reads_counts_and_fractions():
    usable = np.array([10, 7])
    assert motion.resolve_count(1, usable, "floor").tolist() == [3, 3]  # never below 3
    assert motion.resolve_count(3, usable, "floor").tolist() == [3, 3]
    assert motion.resolve_count(5, usable, "floor").tolist() == [5, 5]
    half = motion.resolve_count(0.5, usable, "floor")
    assert half.tolist() == [5, 4]  # 0.5 · 10 is 5 exactly, 0.5 · 7 rounds up
    assert np.issubdtype(half.dtype, np.integer)
    assert motion.resolve_count(0.9, usable, "floor").tolist() == [9, 7]
    for bad in [0, -2]:
        with pytest.raises(
            ValueError, match=rf"^floor={bad} must be a positive count or a fraction in \(0, 1\)$"
        ):
            motion.resolve_count(bad, usable, "floor")
    for bad in [True, 0.0, 1.0, 1.5, "3"]:
        with pytest.raises(ValueError, match=r"must be a count \(int >= 3\) or a fraction in \(0, 1\)$"):
            motion.resolve_count(bad, usable, "floor")


def test_nan_where_missing_copies_to_float():
    values = np.arange(4).reshape(2, 2)
    missing = np.array([[False, True], [False, False]])
    out = motion.nan_where_missing(values, missing)
    assert out.dtype == np.float64 and np.isnan(out[0, 1]) and out[1, 1] == 3.0
    floats = np.ones((2, 2))
    motion.nan_where_missing(floats, missing)
    assert np.isfinite(floats).all()  # the caller's array is never modified


def test_as_generator_seeds_reproducibly_and_rejects_other_things():
    assert motion.as_generator(None).random() == np.random.default_rng(0).random()
    assert motion.as_generator(None, default_seed=5).random() == np.random.default_rng(5).random()
    assert motion.as_generator(0).random() == np.random.default_rng(0).random()
    assert motion.as_generator(7).random() == np.random.default_rng(7).random()
    assert motion.as_generator(np.int64(7)).random() == np.random.default_rng(7).random()
    generator = np.random.default_rng(3)
    assert motion.as_generator(generator) is generator
    message = (
        r"must be a numpy\.random\.Generator or a non-negative int seed "
        r"\(e\.g\. rng=42 or rng=numpy\.random\.default_rng\(42\)\)$"
    )
    for bad in [-1, True, 1.5, np.random.RandomState(0)]:
        with pytest.raises(ValueError, match=message):
            motion.as_generator(bad)


def test_the_default_minimum_is_three_points():
    reference = SPREAD[:4]
    check = motion.UsableCheck(reference, np.ones(4, dtype=bool))
    check.add(np.array([[True, True, True, False]]))
    check.raise_errors()
    assert check.minimum_points == 3


def test_bad_frames_are_counted_over_every_chunk():
    good = [True] * 4
    few = [True, True, False, False]
    check = _check(SPREAD[:4], [[few, good], [good, few], [few]])
    assert check.n_few == 3
    with pytest.raises(ValueError, match=r"^frame 0 has only 2 usable points .*\(3 frames are affected\)$"):
        check.raise_errors()


def test_full_frames_get_the_full_ratio_when_more_frames_are_partial_than_points():
    # every frame using all the reference's points gets the full set's ratio, however many
    # partial frames share its chunk: flat for a line reference, not flat for a spread one
    on_line = np.vstack([SPREAD[[0, 1, 4]], [[0.3, 0.0, 0.0]]])
    partial = [[False, True, True, True], [True, False, True, True], [True, True, False, True]] * 2
    for n_full in [1, 2, 5, 50, 30000]:
        for reference, flat in [(on_line, True), (SPREAD[:4], False), (on_line, True)]:
            check = _check(reference, [partial + [[True] * 4] * n_full])
            assert check.n_flat == (6 + n_full if flat else 0)
