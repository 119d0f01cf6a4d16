"""Every file :func:`wcme.capture.read_npy` refuses, with the whole message it gives: the file's
path first, then what is wrong and how to fix it (so a changed or lost word, or a message that
no longer names the file, fails here)."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from wcme import capture as cap

GOOD = {"frame_rate": 30.0, "units": "mm"}


def _save(path, array):
    np.save(path, array)
    return path


def _refused(path, **kwargs):
    with pytest.raises(ValueError) as error:
        cap.read_npy(path, **{**GOOD, **kwargs})
    return str(error.value)


@pytest.fixture
def good(tmp_path):
    return _save(tmp_path / "take.npy", np.ones((4, 2, 3)))


def test_the_caller_must_give_rate_and_unit(good):
    assert (
        _refused(good, frame_rate=None) == f"{good}: an array file carries no timing; pass frame_rate= (Hz)"
    )
    assert _refused(good, units=None) == (
        f"{good}: an array file carries no unit; pass units= (a length unit such as 'mm' or 'm', "
        "or metres per stored unit as a number)"
    )
    assert _refused(good, missing_frames="drop") == ("missing_frames='drop' must be one of ('keep', 'error')")


def test_a_unit_is_a_known_name_or_a_positive_finite_number(good):
    assert _refused(good, units="furlong").startswith(
        f"{good}: length unit 'furlong' is not known; use one of"
    )
    for units in (True, [1.0], "1e-3x"):
        message = _refused(good, units=units)
        assert message.startswith(f"{good}: "), units
    assert _refused(good, units=True) == (
        f"{good}: units=True must be a length unit name or a number of metres per stored unit"
    )
    for units in (0, 0.0, -1e-3, float("inf"), float("nan")):
        assert _refused(good, units=units) == (
            f"{good}: units={units!r} must be a positive, finite number of metres per stored unit"
        )
    assert cap.read_npy(good, frame_rate=30.0, units=np.float32(0.5)).points[0, 0, 0] == 0.5
    assert cap.read_npy(good, frame_rate=30.0, units=2).points[0, 0, 0] == 2.0


def test_files_that_are_not_numpy_files(tmp_path):
    text = tmp_path / "text.npy"
    text.write_text("x, y, z\n", encoding="utf-8")
    assert _refused(text) == (
        f"{text}: is not a .npy or .npz file (it does not start as numpy's array files or zip "
        "archives do); save the array with numpy.save or numpy.savez"
    )
    pickled = _save(tmp_path / "objects.npy", np.array([{"a": 1}], dtype=object))
    assert _refused(pickled) == (
        f"{pickled}: holds Python objects that numpy reads only by unpickling (never done here); "
        "save a plain numeric array"
    )
    not_zip = tmp_path / "broken.npz"
    not_zip.write_bytes(b"PK\x03\x04 not really a zip archive")
    assert _refused(not_zip).startswith(f"{not_zip}: is not a readable .npy/.npz file (BadZipFile: ")
    truncated = tmp_path / "cut.npy"
    truncated.write_bytes(_save(tmp_path / "full.npy", np.ones((4, 2, 3))).read_bytes()[:60])
    message = _refused(truncated)
    assert message.startswith(f"{truncated}: is not a readable .npy/.npz file (") and "truncated?)" in message


def test_archives_name_their_arrays(tmp_path):
    two = tmp_path / "two.npz"
    np.savez(two, a=np.ones((2, 1, 3)), b=np.ones((2, 1, 3)))
    assert _refused(two) == (
        f"{two}: holds 2 arrays (a, b); pass key= to wcme.capture.read_npy to choose one"
    )
    assert _refused(two, key="c") == f"{two}: holds no array 'c'; it has a, b"
    empty = tmp_path / "empty.npz"
    np.savez(empty)
    assert (
        _refused(empty) == f"{empty}: holds 0 arrays (none); pass key= to wcme.capture.read_npy to choose one"
    )
    assert _refused(empty, key="a") == f"{empty}: holds no array 'a'; it has none"
    single = _save(tmp_path / "one.npy", np.ones((2, 1, 3)))
    assert (
        _refused(single, key="a")
        == f"{single}: key='a' applies to .npz archives only; this is a single array"
    )


def test_archive_members_that_are_not_plain_arrays(tmp_path):
    other = tmp_path / "other.npz"
    with zipfile.ZipFile(other, "w") as archive:
        archive.writestr("notes.txt", "hello")
    assert _refused(other) == f"{other}: its member 'notes.txt' is not a .npy array; save it with numpy.savez"
    objects = tmp_path / "objects.npz"
    np.savez(objects, a=np.array([{"x": 1}], dtype=object))
    assert _refused(objects) == (
        f"{objects}: its array 'a' holds Python objects that numpy reads only by unpickling "
        "(never done here); save a plain numeric array"
    )
    bad_header = tmp_path / "header.npz"
    with zipfile.ZipFile(bad_header, "w") as archive:
        archive.writestr("a.npy", b"\x93NUMPY\x01\x00\x10\x00{'descr': 12345}   \n")
    message = _refused(bad_header)
    assert message.startswith(f"{bad_header}: its array 'a' cannot be read (") and message.endswith(
        "; truncated?)"
    )
    damaged = tmp_path / "damaged.npz"
    np.savez(damaged, a=np.arange(300.0).reshape(100, 1, 3))
    data = bytearray(damaged.read_bytes())
    data[600] ^= 0xFF  # inside the stored array: the member's checksum no longer matches
    damaged.write_bytes(bytes(data))
    message = _refused(damaged)
    assert message.startswith(f"{damaged}: its array 'a' is damaged (BadZipFile: ")
    assert message.endswith("; copy the file again")


@pytest.mark.parametrize(
    ("shape", "hint"),
    [
        ((5, 3), " (a single frame? add a frame axis)"),
        ((2, 4, 2), " (2-D tracks need a third coordinate)"),
        ((2, 4), ""),
        ((1, 2, 2, 3), ""),
        ((2, 4, 4), ""),
        ((2, 3, 2, 2), ""),
    ],
)
def test_the_shape_error_gives_the_hint_that_fits(tmp_path, shape, hint):
    path = _save(tmp_path / "shape.npy", np.ones(shape))
    assert _refused(path) == f"{path}: holds an array of shape {shape}; (frames, points, 3) is needed{hint}"


def test_the_array_holds_real_numbers_and_at_least_one_sample(tmp_path):
    flags = _save(tmp_path / "flags.npy", np.ones((2, 2, 3), dtype=bool))
    assert _refused(flags) == f"{flags}: holds an array of dtype bool; real numbers are needed"
    for shape in ((0, 2, 3), (2, 0, 3)):
        path = _save(tmp_path / "empty.npy", np.ones(shape))
        assert _refused(path) == f"{path}: holds an empty array of shape {shape}"
    one = _save(tmp_path / "one.npy", np.full((1, 1, 3), 2.0, dtype=np.int16))
    capture = cap.read_npy(one, frame_rate=10.0, units="m")
    assert capture.points.shape == (1, 1, 3) and capture.points.dtype == float
    assert capture.marker_names == ["p0"] and capture.source == "one.npy"


def test_the_point_count_must_match(good):
    assert _refused(good, n_points=478) == (
        f"{good}: has 2 points per frame but 478 are expected; check that the file comes from the "
        "expected tracker (or pass n_points=None)"
    )
    assert _refused(good, marker_names=["a", "b", "c"]) == (
        f"{good}: has 2 points per frame but 3 marker names were given; give one name per point"
    )
    assert cap.read_npy(good, **GOOD, n_points=2, marker_names=["a", "b"]).marker_names == ["a", "b"]


def test_missing_samples_must_be_whole_points_or_whole_frames(tmp_path):
    array = np.ones((7, 2, 3))
    array[1, 1, 2] = -np.inf
    path = _save(tmp_path / "inf.npy", array)
    assert (
        _refused(path) == f"{path}: frame 1, point 1 holds an infinite value; mark missing samples with NaN"
    )
    array = np.ones((7, 2, 3))
    array[2, 0, 1] = np.nan
    array[3, 1, 0] = np.nan
    path = _save(tmp_path / "partial.npy", array)
    assert _refused(path) == (
        f"{path}: frame 2, point 0 is NaN in some coordinates but not all (2 such samples); "
        "a missing point must be NaN in x, y and z"
    )
    path = _save(tmp_path / "none.npy", np.full((3, 2, 3), np.nan))
    assert _refused(path) == f"{path}: holds no finite point in any frame (every frame is missing)"
    array = np.full((9, 2, 3), np.nan)
    array[[0, 8]] = 1.0
    path = _save(tmp_path / "gaps.npy", array)
    assert _refused(path, missing_frames="error") == (
        f"{path}: 7 frame(s) have no point at all (first: 1, 2, 3, 4, 5); drop them, or pass "
        "missing_frames='keep' to keep them as NaN"
    )
    assert np.isnan(cap.read_npy(path, **GOOD).points[1:8]).all()
