"""The rules of the C3D reader and writers: the unit (one, one per marker, or the caller's), the
start time from the first frame number, the frame numbers and counts written, and the refusals
with their whole messages (the file's path first, then what is wrong)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from wcme import capture as cap

ezc3d = pytest.importorskip("ezc3d", reason="the C3D tests need ezc3d: pip install ezc3d")
pytest.importorskip("c3d", reason="the C3D tests need the c3d package: pip install c3d")


def _ezc3d_file(path, *, units=None, n_markers=3, n_frames=4, rate=50.0, first_frame=None):
    """A float C3D file written by ezc3d, coordinates 1, 2, 3 (+ marker index) in file units."""
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(f"m{i}" for i in range(n_markers))
    if units is not None:
        c3d.add_parameter("POINT", "UNITS", list(units))
    if first_frame is not None:
        c3d["header"]["points"]["first_frame"] = first_frame
    data = np.ones((4, n_markers, n_frames))
    data[:3] = (np.array([1.0, 2.0, 3.0])[:, None] + np.arange(n_markers)[None, :])[:, :, None]
    c3d["data"]["points"] = data
    c3d.write(str(path))
    return path


def test_one_unit_repeated_per_marker_is_one_unit(tmp_path):
    path = _ezc3d_file(tmp_path / "a.c3d", units=["cm", " cm", "cm "])
    capture = cap.read_c3d(path)
    np.testing.assert_allclose(capture.points[0, 0], [0.01, 0.02, 0.03])
    blank = _ezc3d_file(tmp_path / "b.c3d", units=[" "])
    np.testing.assert_allclose(cap.read_c3d(blank).points[0, 0], [0.001, 0.002, 0.003])  # C3D's mm


def test_different_units_per_marker_scale_each_marker(tmp_path):
    path = _ezc3d_file(tmp_path / "a.c3d", units=["mm", "m", "cm"])
    points = cap.read_c3d(path).points[0]
    np.testing.assert_allclose(points[:, 0], [0.001, 2.0, 0.03])
    with cap.C3DStream(path) as stream:
        assert stream.scale.shape == (3, 1)
    extra = _ezc3d_file(tmp_path / "b.c3d", units=["mm", "m", "", "cm"])  # a blank entry is mm
    np.testing.assert_allclose(cap.read_c3d(extra).points[0, :, 0], [0.001, 2.0, 0.003])
    np.testing.assert_allclose(cap.read_c3d(path, units="m").points[0, :, 0], [1.0, 2.0, 3.0])


def test_fewer_different_units_than_markers_is_an_error(tmp_path):
    path = _ezc3d_file(tmp_path / "a.c3d", units=["mm", "m"])
    with pytest.raises(ValueError) as error:
        cap.read_c3d(path)
    assert str(error.value) == (
        f"{path}: POINT:UNITS lists 2 different units (m, mm) for 3 markers; pass units= to say "
        "which one applies"
    )
    assert cap.read_c3d(path, units="cm").points[0, 0, 0] == pytest.approx(0.01)


def test_an_unknown_unit_names_the_file(tmp_path):
    path = _ezc3d_file(tmp_path / "a.c3d", units=["furlong"])
    with pytest.raises(ValueError, match=rf"^{path}: length unit 'furlong' is not known"):
        cap.read_c3d(path)


@pytest.mark.parametrize(("first_frame", "start_time"), [(None, 0.0), (9, 0.18)])
def test_the_start_time_is_the_first_frame_number_less_one_over_the_rate(tmp_path, first_frame, start_time):
    capture = cap.read_c3d(_ezc3d_file(tmp_path / "a.c3d", first_frame=first_frame))
    assert capture.start_time == pytest.approx(start_time)
    assert capture.n_frames == 4 and capture.frame_rate == 50.0 and capture.source == "a.c3d"


def test_write_c3d_numbers_the_first_frame_from_the_start_time(tmp_path):
    points = np.ones((3, 2, 3))
    for start_time, first in [(0.0, 0), (0.5, 5), (0.54, 5), (-1.0, 0), (7000.0, 0)]:
        capture = cap.Capture(points, ["a", "b"], 10.0, start_time=start_time)
        path = cap.write_c3d(tmp_path / "w.c3d", capture, units="cm")
        assert path == tmp_path / "w.c3d"
        written = ezc3d.c3d(str(path))
        assert written["header"]["points"]["first_frame"] == first, start_time
        assert written["parameters"]["POINT"]["UNITS"]["value"] == ["cm"]
        np.testing.assert_allclose(written["data"]["points"][:3, :, 0].T, [[100.0] * 3] * 2)
    default = cap.write_c3d(tmp_path / "d.c3d", cap.Capture(points, ["a", "b"], 10.0))
    assert ezc3d.c3d(str(default))["parameters"]["POINT"]["UNITS"]["value"] == ["mm"]


def test_the_stream_writer_counts_its_frames_and_pads_the_last_block():
    handle = io.BytesIO()
    writer = cap.C3DWriter(handle, ["a", "b"], 30.0, 2)
    writer.write(np.zeros((1, 2, 3)))
    with pytest.raises(ValueError) as error:
        writer.close()
    assert str(error.value) == "C3DWriter: 1 frames written but 2 declared"
    writer.write(np.ones((1, 2, 3)))
    writer.close()
    assert len(handle.getvalue()) % 512 == 0 and writer.written == 2


def test_a_label_longer_than_255_bytes_is_refused():
    name = "é" * 130  # 260 bytes in UTF-8
    with pytest.raises(ValueError) as error:
        cap.C3DWriter(io.BytesIO(), ["a", name], 30.0, 1)
    assert str(error.value) == f"LABELS entry {name[:40]!r}... is 260 bytes long; C3D holds at most 255"
    cap.C3DWriter(io.BytesIO(), ["a", "x" * 255], 30.0, 1)  # 255 bytes fit


def test_files_that_are_refused_with_their_messages(tmp_path):
    junk = tmp_path / "junk.c3d"
    junk.write_bytes(b"\x00" * 100)
    with pytest.raises(ValueError) as error:
        cap.read_c3d(junk)
    assert str(error.value).startswith(f"{junk}: is not a readable C3D file (")


def _stream_file(path, names, n_frames=1):
    with open(path, "wb") as handle:
        writer = cap.C3DWriter(handle, names, 30.0, n_frames)
        writer.write(np.ones((n_frames, len(names), 3)))
        writer.close()
    return path


def test_labels_past_255_continue_in_labels2_and_are_read_back(tmp_path):
    import c3d

    names = [f"m{i}" for i in range(300)]
    path = _stream_file(tmp_path / "many.c3d", names)
    assert cap.read_c3d(path).marker_names == names
    with open(path, "rb") as handle:
        reader = c3d.Reader(handle)
        assert reader.get("POINT:LABELS").dimensions == [4, 255]
        assert reader.get("POINT:LABELS2").dimensions == [4, 45]
        assert reader.get("POINT:LABELS3") is None and reader.get("POINT:LABELS0") is None


def test_labels_are_padded_to_the_longest_in_bytes(tmp_path):
    import c3d

    path = _stream_file(tmp_path / "short.c3d", ["a", "b"])
    with open(path, "rb") as handle:
        assert c3d.Reader(handle).get("POINT:LABELS").dimensions == [1, 2]
    with pytest.raises(ValueError, match="is 256 bytes long; C3D holds at most 255"):
        cap.C3DWriter(io.BytesIO(), ["x" * 256], 30.0, 1)


def test_a_missing_sample_is_written_as_zeros_with_residual_minus_one():
    handle = io.BytesIO()
    writer = cap.C3DWriter(handle, ["a", "b"], 30.0, 1)
    start = handle.tell()
    writer.write(np.array([[[0.001, 0.002, 0.003], [np.nan, 0.5, 0.5]]]))
    raw = np.frombuffer(handle.getvalue()[start : start + 32], "<f4").reshape(2, 4)
    np.testing.assert_allclose(raw, [[1.0, 2.0, 3.0, 0.0], [0.0, 0.0, 0.0, -1.0]], rtol=1e-6)


def test_the_stream_writers_parameters_and_defaults(tmp_path):
    import c3d

    path = _stream_file(tmp_path / "p.c3d", ["a", "b"], n_frames=3)
    with open(path, "rb") as handle:
        reader = c3d.Reader(handle)
        point, analog = reader.get("POINT"), reader.get("ANALOG")
        described = {name: param.desc for name, param in point.param_items()}
        assert described["USED"] == "Number of point samples" and point.get("USED").uint16_value == 2
        assert described["FRAMES"] == "Total frame count" and point.get("FRAMES").uint16_value == 3
        assert "LONG_FRAMES" not in point.param_keys()
        assert described["SCALE"] == "Point data scaling factor" and point.get("SCALE").float_value == -1.0
        assert described["RATE"] == "Point data sample rate" and point.get("RATE").float_value == 30.0
        assert described["UNITS"] == "Units used for point data measurements."
        assert point.get("UNITS").string_value.strip() == "mm"
        assert described["LABELS"] == "Point labels." and described["DESCRIPTIONS"] == "Channel descriptions."
        assert described["DATA_START"] == "First data block containing frame samples."
        assert point.get("DATA_START").uint16_value == reader.header.data_block
        assert analog.get("USED").uint16_value == 0 and analog.get("USED").desc == "Analog channel count"
        assert (
            analog.get("RATE").float_value == 0.0 and analog.get("RATE").desc == "Analog samples per second"
        )
        assert analog.get("DESCRIPTIONS").desc == "Channel descriptions."
        assert analog.get("DESCRIPTIONS").dimensions == [1, 0]
        assert reader.first_frame == 1 and reader.last_frame == 3
    capture = cap.read_c3d(path)
    assert capture.n_frames == 3 and capture.points[0, 0, 0] == pytest.approx(1.0)


@pytest.mark.parametrize(("n_frames", "long"), [(65534, False), (65535, True), (70_000, True)])
def test_long_captures_also_write_long_frames(tmp_path, n_frames, long):
    import c3d

    path = _stream_file(tmp_path / "long.c3d", ["a"], n_frames=n_frames)
    with open(path, "rb") as handle:
        point = c3d.Reader(handle).get("POINT")
        assert point.get("FRAMES").uint16_value == min(n_frames, 65535)
        assert ("LONG_FRAMES" in point.param_keys()) is long
        if long:
            assert point.get("LONG_FRAMES").float_value == n_frames
            assert point.get("LONG_FRAMES").desc == "Total frame count"


def test_a_float_file_is_read_in_chunks_of_ten_thousand_frames_in_bulk(tmp_path, monkeypatch):
    import c3d

    path = _stream_file(tmp_path / "bulk.c3d", ["a"], n_frames=10_001)
    monkeypatch.setattr(c3d.Reader, "read_frames", lambda *a, **k: pytest.fail("read frame by frame"))
    with cap.C3DStream(path) as stream:
        assert [len(chunk) for chunk in stream.chunks()] == [10_000, 1]


def test_frame_by_frame_reading_gives_chunks_of_the_size_asked(tmp_path, monkeypatch):
    path = _stream_file(tmp_path / "ff.c3d", ["a", "b"], n_frames=5)
    with cap.C3DStream(path) as stream:
        bulk = np.concatenate(list(stream.chunks(2)))
    monkeypatch.setattr(cap.C3DStream, "_float_layout", lambda self: None)
    with cap.C3DStream(path) as stream:
        chunks = list(stream.chunks(2))
    assert [len(chunk) for chunk in chunks] == [2, 2, 1]
    np.testing.assert_array_equal(np.concatenate(chunks), bulk)


def test_one_frame_one_marker_and_a_slow_rate_are_a_capture(tmp_path):
    path = tmp_path / "one.c3d"
    with open(path, "wb") as handle:
        writer = cap.C3DWriter(handle, ["a"], 0.5, 1)
        writer.write(np.full((1, 1, 3), 0.25))
        writer.close()
    capture = cap.read_c3d(path)
    assert capture.points.shape == (1, 1, 3) and capture.frame_rate == 0.5
    np.testing.assert_allclose(capture.points[0, 0], [0.25] * 3, rtol=1e-6)


def test_unknown_units_name_the_file_whoever_gives_them(tmp_path):
    path = _ezc3d_file(tmp_path / "a.c3d", units=["mm", "furlong", "cm"])
    with pytest.raises(ValueError, match=rf"^{path}: length unit 'furlong' is not known"):
        cap.read_c3d(path)
    with pytest.raises(ValueError, match=rf"^{path}: length unit 'zz' is not known"):
        cap.read_c3d(path, units="zz")


def test_a_first_frame_beyond_the_header_field_is_not_written(tmp_path):
    """Frame 65536 (1-based) does not fit the header's 16 bits: the file starts at frame 1."""
    import c3d

    capture = cap.Capture(np.ones((2, 1, 3)), ["a"], 10.0, start_time=6553.5)  # frame 65535, 0-based
    written = ezc3d.c3d(str(cap.write_c3d(tmp_path / "w.c3d", capture)))
    assert written["header"]["points"]["first_frame"] == 0
    with open(tmp_path / "w.c3d", "rb") as handle:
        reader = c3d.Reader(handle)
        assert (reader.first_frame, reader.last_frame) == (1, 2)


@pytest.mark.parametrize(
    ("package", "message"),
    [
        ("c3d", "reading C3D files frame by frame needs the c3d package: pip install c3d"),
        ("ezc3d", "reading C3D files needs ezc3d: pip install ezc3d (or pip install wcme[capture])"),
    ],
)
def test_a_missing_package_says_how_to_install_it(monkeypatch, package, message):
    import sys

    from wcme.capture import c3d as module

    monkeypatch.setitem(sys.modules, package, None)
    load = module._c3d_package if package == "c3d" else module._ezc3d
    with pytest.raises(ImportError) as error:
        load()
    assert str(error.value) == message


def test_the_stream_writers_labels_are_c3d_text_padded_on_the_right(tmp_path):
    """POINT:LABELS is a character parameter (C3D type -1), each label padded with spaces on its
    right to the longest, and ezc3d reads the names back as written; POINT:DESCRIPTIONS is blank."""
    import c3d

    path = _stream_file(tmp_path / "labels.c3d", ["a", "bbb"])
    with open(path, "rb") as handle:
        reader = c3d.Reader(handle)
        labels = reader.get("POINT:LABELS")
        assert labels.bytes == b"a  bbb" and labels.bytes_per_element == -1
        descriptions = reader.get("POINT:DESCRIPTIONS")
        assert descriptions.bytes == b"  " and descriptions.bytes_per_element == -1
    point = ezc3d.c3d(str(path))["parameters"]["POINT"]
    assert point["LABELS"]["type"] == -1 and point["LABELS"]["value"] == ["a", "bbb"]
    assert point["DESCRIPTIONS"]["value"] == ["", ""]


def _patched(path, old, new, name):
    """A copy of a C3D file with every occurrence of the bytes ``old`` replaced by ``new``."""
    raw = path.read_bytes()
    assert raw.count(old) == 2, "the header and the parameter each hold the value once"
    copy = path.with_name(name)
    copy.write_bytes(raw.replace(old, new))
    return copy


def test_files_refused_for_their_points_frames_or_rate_with_their_messages(tmp_path):
    """No 3-D points, a first frame after the last, a rate that is not a positive number: each is
    refused with the file's path and what is wrong."""
    import struct

    empty = _stream_file(tmp_path / "empty.c3d", [])
    with pytest.raises(cap.CaptureError) as error:
        cap.read_c3d(empty)
    assert str(error.value) == f"{empty}: holds no 3-D points"
    with open(tmp_path / "backwards.c3d", "wb") as handle:
        cap.C3DWriter(handle, ["a"], 30.0, 0, first_frame=5).close()  # frames 5 to 4
    with pytest.raises(cap.CaptureError) as error:
        cap.read_c3d(tmp_path / "backwards.c3d")
    assert str(error.value) == (
        f"{tmp_path / 'backwards.c3d'}: declares first frame 5 after last frame 4 (header or "
        "POINT:FRAMES damaged); it cannot be read"
    )
    with open(tmp_path / "rate.c3d", "wb") as handle:
        writer = cap.C3DWriter(handle, ["a"], 37.0, 1)
        writer.write(np.ones((1, 1, 3)))
        writer.close()
    for rate in (0.0, -5.0, np.inf):
        path = _patched(
            tmp_path / "rate.c3d", struct.pack("<f", 37.0), struct.pack("<f", rate), f"r{rate}.c3d"
        )
        with pytest.raises(cap.CaptureError) as error:
            cap.read_c3d(path)
        assert (
            str(error.value)
            == f"{path}: declares a POINT:RATE of {rate!r} Hz; pass a file with a positive rate"
        )
    assert cap.read_c3d(tmp_path / "rate.c3d").frame_rate == 37.0


def _integer_file(path, scale):
    """An integer-coded C3D file (POINT:SCALE > 0: coordinates stored as 16-bit integers times the
    scale), written by the c3d package: 3 frames of 2 markers, in mm."""
    import warnings

    import c3d

    writer = c3d.Writer(point_rate=30.0, point_scale=scale)
    points = np.zeros((2, 5))
    points[:, :3] = [[10.0, 20.0, 30.0], [1.5, 2.5, -3.5]]
    writer.add_frames([(points + k, np.zeros((0, 0))) for k in range(3)])
    writer.set_point_labels(["a", "b"])
    with open(path, "wb") as handle, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        writer.write(handle)
    return path


def _read_frames(path):
    """The points as the c3d package's own frame loop reads them, in metres (NaN where invalid)."""
    import warnings

    import c3d

    with open(path, "rb") as handle, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        frames = [points.copy() for _, points, _ in c3d.Reader(handle).read_frames()]
    points = np.stack(frames)
    xyz = points[..., :3] / 1000.0
    xyz[points[..., 3] < 0] = np.nan
    xyz[(xyz == 0).all(axis=2)] = np.nan
    return xyz


def test_integer_coded_files_are_read_as_the_c3d_package_reads_them(tmp_path):
    """A positive POINT:SCALE (0.1 here, or 0: anything not negative) marks 16-bit integer
    coordinates, which are read frame by frame as integers times the scale, not as floats."""
    import struct

    path = _integer_file(tmp_path / "int.c3d", 0.1)
    expected = _read_frames(path)
    assert np.isfinite(expected).all() and expected[0, 0, 2] == pytest.approx(0.03, abs=2e-4)
    np.testing.assert_allclose(cap.read_c3d(path).points, expected, rtol=1e-6)
    zero = _patched(path, struct.pack("<f", 0.1), struct.pack("<f", 0.0), "zero.c3d")
    assert np.isnan(_read_frames(zero)).all()  # every coordinate times 0: at the origin, missing
    assert np.isnan(cap.read_c3d(zero).points).all()


def test_an_empty_part_of_a_string_list_is_skipped_not_its_end():
    """A LABELS part with no entries (dimensions [w, 0]) is skipped, and the list goes on in
    LABELS2; a part that is absent ends it."""
    import c3d

    from wcme.capture.c3d import _c3d_strings

    writer = c3d.Writer()
    group = writer.point_group
    group.add_param("LABELS", bytes_per_element=-1, bytes=b"", dimensions=[2, 0])
    group.add_param("LABELS2", bytes_per_element=-1, bytes=b"a bb", dimensions=[2, 2])
    group.add_param("LABELS4", bytes_per_element=-1, bytes=b"cc", dimensions=[2, 1])
    assert _c3d_strings(writer, "POINT:LABELS") == ["a", "bb"]


def test_the_reader_class_is_made_once_per_c3d_package_and_reused(monkeypatch):
    """The c3d.Reader subclass (frame numbers as Python integers) is made on first use and the
    same class is returned after."""
    import c3d

    from wcme.capture import c3d as module

    monkeypatch.setattr(module, "_READER_CLASSES", {})
    made = module._c3d_reader_class(c3d)
    assert isinstance(made, type) and issubclass(made, c3d.Reader)
    assert module._c3d_reader_class(c3d) is made and module._READER_CLASSES == {c3d: made}
