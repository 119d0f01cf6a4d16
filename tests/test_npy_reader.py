"""wcme.capture.read_npy: (F, N, 3) arrays in .npy and .npz, with caller-given rate and units."""

from __future__ import annotations

import numpy as np
import pytest

import wcme
from wcme.capture import CaptureError, read_npy


@pytest.fixture
def tracks(rng):
    return rng.normal(size=(5, 4, 3)).astype(np.float32)


def test_npy_reads_shape_rate_units_and_names(tmp_path, tracks):
    path = tmp_path / "take.npy"
    np.save(path, tracks)
    capture = read_npy(path, frame_rate=25, units="mm")
    assert capture.points.shape == (5, 4, 3) and capture.points.dtype == float
    np.testing.assert_allclose(capture.points, tracks.astype(float) * 1e-3)
    assert capture.frame_rate == 25.0 and capture.source == "take.npy"
    assert capture.marker_names == ["p0", "p1", "p2", "p3"]
    np.testing.assert_allclose(capture.times, np.arange(5) / 25)


def test_a_number_is_metres_per_stored_unit(tmp_path, tracks):
    path = tmp_path / "take.npy"
    np.save(path, tracks)
    capture = read_npy(path, frame_rate=25, units=0.0014, marker_names=list("abcd"))
    np.testing.assert_allclose(capture.points, tracks.astype(float) * 0.0014)
    assert capture.marker_names == list("abcd")


def test_read_capture_dispatches_npy_and_npz(tmp_path, tracks):
    np.save(tmp_path / "a.npy", tracks)
    np.savez(tmp_path / "b.npz", landmarks=tracks)
    one = wcme.read_capture(tmp_path / "a.npy", frame_rate=30, units="m")
    two = wcme.read_capture(tmp_path / "b.npz", frame_rate=30, units="m")
    np.testing.assert_array_equal(one.points, two.points)
    assert two.frame_rate == 30.0


def test_npz_with_several_arrays_needs_a_key(tmp_path, tracks):
    path = tmp_path / "several.npz"
    np.savez(path, first=tracks, second=tracks * 2)
    with pytest.raises(CaptureError, match=r"holds 2 arrays \(first, second\); pass key="):
        read_npy(path, frame_rate=25, units="m")
    np.testing.assert_allclose(
        read_npy(path, frame_rate=25, units="m", key="second").points, tracks.astype(float) * 2
    )
    with pytest.raises(CaptureError, match="holds no array 'third'; it has first, second"):
        read_npy(path, frame_rate=25, units="m", key="third")


def test_rate_and_unit_are_required(tmp_path, tracks):
    path = tmp_path / "take.npy"
    np.save(path, tracks)
    with pytest.raises(CaptureError, match="carries no timing; pass frame_rate="):
        read_npy(path, units="m")
    with pytest.raises(CaptureError, match="carries no unit; pass units="):
        read_npy(path, frame_rate=25)
    with pytest.raises(CaptureError, match="length unit 'parsec' is not known"):
        read_npy(path, frame_rate=25, units="parsec")
    with pytest.raises(CaptureError, match="positive, finite number"):
        read_npy(path, frame_rate=25, units=-1.0)


@pytest.mark.parametrize(
    "shape, hint",
    [((5, 4), ""), ((4, 3), "single frame"), ((5, 4, 2), "third coordinate"), ((2, 5, 4, 3), "")],
)
def test_wrong_rank_or_width_is_refused(tmp_path, shape, hint):
    path = tmp_path / "bad.npy"
    np.save(path, np.zeros(shape))
    with pytest.raises(
        CaptureError,
        match=rf"shape \({', '.join(map(str, shape))},?\).*"
        rf"\(frames, points, 3\).*{hint}",
    ):
        read_npy(path, frame_rate=25, units="m")


def test_n_mismatch_is_refused(tmp_path, tracks):
    path = tmp_path / "take.npy"
    np.save(path, tracks)
    with pytest.raises(CaptureError, match="has 4 points per frame but 478 are expected"):
        read_npy(path, frame_rate=25, units="m", n_points=478)
    with pytest.raises(CaptureError, match="has 4 points per frame but 3 marker names"):
        read_npy(path, frame_rate=25, units="m", marker_names=["a", "b", "c"])


def test_missing_frames_and_points_follow_the_stated_rule(tmp_path, tracks):
    data = tracks.astype(float)
    data[2] = np.nan  # a frame with no face: a missing frame
    data[3, 1] = np.nan  # one landmark missing in a frame
    path = tmp_path / "gaps.npy"
    np.save(path, data)
    capture = read_npy(path, frame_rate=25, units="m")
    assert capture.missing[2].all() and capture.missing[3, 1] and capture.missing.sum() == 5
    with pytest.raises(CaptureError, match=r"1 frame\(s\) have no point at all \(first: 2\)"):
        read_npy(path, frame_rate=25, units="m", missing_frames="error")


def test_partly_nan_points_infinite_values_and_all_nan_are_refused(tmp_path, tracks):
    data = tracks.astype(float)
    data[1, 2, 0] = np.nan
    np.save(tmp_path / "partial.npy", data)
    with pytest.raises(CaptureError, match="frame 1, point 2 is NaN in some coordinates but not all"):
        read_npy(tmp_path / "partial.npy", frame_rate=25, units="m")
    data = tracks.astype(float)
    data[4, 0, 2] = np.inf
    np.save(tmp_path / "inf.npy", data)
    with pytest.raises(CaptureError, match="frame 4, point 0 holds an infinite value"):
        read_npy(tmp_path / "inf.npy", frame_rate=25, units="m")
    np.save(tmp_path / "empty.npy", np.full((3, 4, 3), np.nan))
    with pytest.raises(CaptureError, match="no finite point in any frame"):
        read_npy(tmp_path / "empty.npy", frame_rate=25, units="m")


def test_non_numeric_truncated_and_pickled_files_are_refused(tmp_path, tracks):
    np.save(tmp_path / "text.npy", np.array([[["a", "b", "c"]]]))
    with pytest.raises(CaptureError, match="dtype <U1; real numbers are needed"):
        read_npy(tmp_path / "text.npy", frame_rate=25, units="m")
    np.save(tmp_path / "objects.npy", np.array([[[1, 2, None]]], dtype=object), allow_pickle=True)
    with pytest.raises(CaptureError, match="only by unpickling"):
        read_npy(tmp_path / "objects.npy", frame_rate=25, units="m")
    np.save(tmp_path / "whole.npy", tracks)
    (tmp_path / "cut.npy").write_bytes((tmp_path / "whole.npy").read_bytes()[:150])
    with pytest.raises(CaptureError, match="cut.npy: is not a readable"):
        read_npy(tmp_path / "cut.npy", frame_rate=25, units="m")
    with pytest.raises(FileNotFoundError, match="no such file"):
        read_npy(tmp_path / "absent.npy", frame_rate=25, units="m")
