"""The rules of the shared capture types: what a :class:`wcme.capture.Capture` accepts and how it
reports what it refuses, the length units, the names given to unlabelled or repeated markers,
zeros as missing, and the small file checks every reader uses."""

from __future__ import annotations

import re

import numpy as np
import pytest

from wcme import capture as cap
from wcme.capture import _types


def _capture(n_frames=3, names=("a", "b"), **kwargs):
    points = np.arange(n_frames * len(names) * 3, dtype=float).reshape(n_frames, len(names), 3)
    return cap.Capture(points, list(names), kwargs.pop("frame_rate", 10.0), **kwargs)


def test_a_capture_keeps_floats_string_names_and_a_float_rate():
    points = np.ones((2, 2, 3), dtype=int)
    capture = cap.Capture(points, [1, "b"], 25)
    assert capture.points.dtype == float and capture.marker_names == ["1", "b"]
    assert isinstance(capture.frame_rate, float) and capture.frame_rate == 25.0
    assert (capture.n_frames, capture.n_markers) == (2, 2)
    assert capture.source == "" and capture.start_time == 0.0 and capture.faces is None


def test_masked_samples_are_missing():
    points = np.ma.masked_array(np.ones((2, 2, 3)), mask=np.zeros((2, 2, 3), bool))
    points.mask[1, 0, 2] = True
    capture = cap.Capture(points, ["a", "b"], 10.0)
    assert not isinstance(capture.points, np.ma.MaskedArray)
    np.testing.assert_array_equal(capture.missing, [[False, False], [True, False]])
    assert np.isnan(capture.points[1, 0, 2]) and capture.points[1, 0, 1] == 1.0


@pytest.mark.parametrize("shape", [(2, 3), (2, 2, 2), (2, 2, 4), (1, 2, 2, 3)])
def test_points_must_be_frames_by_markers_by_three(shape):
    with pytest.raises(ValueError, match=re.escape(f"points has shape {shape}; a capture needs (F, N, 3)")):
        cap.Capture(np.zeros(shape), ["a", "b"], 10.0)


def test_one_name_per_marker():
    message = "1 marker names for 2 markers; give one name per marker"
    with pytest.raises(ValueError, match=re.escape(message)):
        cap.Capture(np.zeros((1, 2, 3)), ["a"], 10.0)


def test_repeated_names_are_named_once_each_sorted_at_most_five():
    names = ["g", "f", "f", "e", "e", "e", "d", "d", "c", "c", "b", "b", "a", "a"]
    with pytest.raises(ValueError) as error:
        cap.Capture(np.zeros((1, len(names), 3)), names, 10.0)
    assert str(error.value) == "marker names repeat (a, b, c, d, e); every marker needs its own name"
    with pytest.raises(ValueError, match=r"marker names repeat \(x\); every"):
        cap.Capture(np.zeros((1, 3, 3)), ["x", "y", "x"], 10.0)


@pytest.mark.parametrize("rate", [0.0, -1.0, np.nan, np.inf])
def test_the_frame_rate_must_be_a_positive_number(rate):
    with pytest.raises(ValueError, match=re.escape(f"frame_rate={rate!r} must be a positive number of Hz")):
        _capture(frame_rate=rate)


def test_a_tiny_positive_frame_rate_is_accepted():
    assert _capture(frame_rate=1e-9).frame_rate == 1e-9


@pytest.mark.parametrize(
    "time",
    [[0.0, 0.1], [0.0, 0.1, 0.1], [0.0, 0.2, 0.1], [0.0, np.nan, 0.2], [0.0, 0.1, np.inf]],
)
def test_times_must_be_one_finite_increasing_second_per_frame(time):
    with pytest.raises(
        ValueError, match=re.escape("time must be 3 finite, increasing seconds (one per frame)")
    ):
        _capture(time=time)


def test_two_frames_must_also_be_in_time_order():
    with pytest.raises(ValueError, match="time must be 2 finite, increasing seconds"):
        _capture(n_frames=2, time=[0.2, 0.1])


def test_given_times_are_kept_as_floats_and_win_over_the_rate():
    capture = _capture(time=[0, 1, 5], start_time=9.0)
    assert capture.time.dtype == float
    np.testing.assert_array_equal(capture.times, [0.0, 1.0, 5.0])
    single = _capture(n_frames=1, time=[2.0])
    np.testing.assert_array_equal(single.times, [2.0])


def test_without_times_the_frames_are_evenly_spaced_from_the_start_time():
    np.testing.assert_allclose(_capture(n_frames=3, frame_rate=4.0, start_time=1.0).times, [1.0, 1.25, 1.5])


def test_missing_is_any_coordinate_not_finite():
    capture = _capture()
    points = capture.points.copy()
    points[0, 1, 0] = np.nan
    points[2, 0, 2] = np.inf
    missing = cap.Capture(points, ["a", "b"], 10.0).missing
    np.testing.assert_array_equal(missing, [[False, True], [False, False], [True, False]])


def test_marker_indices_by_name_and_the_error_for_unknown_names():
    capture = _capture(names=tuple(f"m{i}" for i in range(14)), source="take.c3d")
    np.testing.assert_array_equal(capture.marker_indices(["m3", "m0"]), [3, 0])
    assert capture.marker_indices("m5").tolist() == [5]
    assert capture.marker_indices(["m1"]).dtype == int
    shown = ", ".join(f"m{i}" for i in range(12)) + " ..."
    with pytest.raises(ValueError) as error:
        capture.marker_indices(["zz", "m2", "yy"])
    assert str(error.value) == f"marker(s) zz, yy not in take.c3d; it has {shown}"
    small = _capture(names=("a", "b"))
    with pytest.raises(ValueError, match=r"^marker\(s\) c not in the capture; it has a, b$"):
        small.marker_indices(["c"])


@pytest.mark.parametrize(
    ("unit", "metres"),
    [
        ("mm", 1e-3),
        (" MM ", 1e-3),
        ('"cm"', 1e-2),
        ("Metres", 1.0),
        ("in", 0.0254),
        ("ft", 0.3048),
        ("um", 1e-6),
    ],
)
def test_length_units_in_any_case_and_quoted(unit, metres):
    assert cap.length_unit_scale(unit) == metres


def test_only_whitespace_and_double_quotes_are_stripped_from_a_unit():
    for spelling in ("Xmm", "'mm'", "mm."):
        with pytest.raises(ValueError, match="is not known"):
            cap.length_unit_scale(spelling)


def test_an_unknown_length_unit_names_where_and_the_known_ones():
    with pytest.raises(ValueError) as error:
        cap.length_unit_scale("furlong", "take.trc")
    assert str(error.value) == (
        f"take.trc: length unit 'furlong' is not known; use one of {', '.join(cap.LENGTH_UNITS)}"
    )
    with pytest.raises(ValueError, match=r"^length unit 'parsec' is not known; use one of um, "):
        cap.length_unit_scale("parsec")


def test_unique_labels_fill_blanks_and_number_repeats():
    assert cap.unique_labels(["a", " ", "a", "b", "a"], 5) == ["a", "point2", "a_2", "b", "a_3"]
    assert cap.unique_labels(["a", "b", "c"], 2) == ["a", "b"]  # more labels than markers
    assert cap.unique_labels(["x"], 3) == ["x", "point2", "point3"]  # fewer labels
    assert cap.unique_labels(["a", "a_2", "a"], 3) == ["a", "a_2", "a_3"]  # a suffix already taken
    assert cap.unique_labels([" a ", "a"], 2) == ["a", "a_2"]
    assert cap.unique_labels(["a", "a", "a_3", "a"], 4) == ["a", "a_2", "a_3", "a_4"]


def test_only_samples_exactly_at_the_origin_become_missing():
    points = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1e-12], [1.0, 0.0, 0.0]]])
    result = cap.zeros_as_missing(points)
    assert result is points
    assert np.isnan(points[0, 0]).all() and np.isfinite(points[0, 1:]).all()


def test_the_file_checks_name_the_file(tmp_path):
    with pytest.raises(
        FileNotFoundError, match=re.escape(f"{tmp_path / 'x.trc'}: no such file; check the path")
    ):
        _types._check_file(tmp_path / "x.trc")
    with pytest.raises(cap.CaptureError, match=re.escape(f"{tmp_path}: is not a file")):
        _types._check_file(tmp_path)
    path = tmp_path / "y.trc"
    path.write_text("x", encoding="utf-8")
    assert _types._check_file(str(path)) == path
    with pytest.raises(cap.CaptureError, match=re.escape(f"{path}: length unit 'zz' is not known")):
        _types._scale_or_fail("zz", path)
    assert _types._scale_or_fail("cm", path) == 0.01


def test_text_is_utf8_with_or_without_a_mark_else_latin1(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes("\ufeffé".encode())
    assert _types._read_text(path) == "é"
    path.write_bytes("é".encode())
    assert _types._read_text(path) == "é"
    path.write_bytes("é".encode("latin-1"))
    assert _types._read_text(path) == "é"


def test_an_infinite_cell_is_named_with_its_value():
    table = np.array([[1.0, np.nan], [2.0, -np.inf], [np.inf, 0.0]])
    with pytest.raises(cap.CaptureError) as error:
        _types._refuse_infinite("t.csv", table, lambda r, c: f"row {r} column {c}")
    assert str(error.value) == (
        "t.csv: row 1 column 1 holds an infinite value (-inf); mark missing samples with an empty cell or NaN"
    )
    _types._refuse_infinite("t.csv", np.array([[np.nan, 1.0]]), lambda r, c: "never")


@pytest.mark.parametrize(("n_markers", "more"), [(12, ""), (13, " ...")])
def test_the_unknown_marker_error_shows_twelve_names_then_dots(n_markers, more):
    capture = _capture(names=tuple(f"m{i}" for i in range(n_markers)))
    shown = ", ".join(f"m{i}" for i in range(12)) + more
    with pytest.raises(ValueError) as error:
        capture.marker_indices(["zz"])
    assert str(error.value) == f"marker(s) zz not in the capture; it has {shown}"
