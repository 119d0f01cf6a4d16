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


def test_the_raw_header_frame_count(tmp_path):
    from wcme.capture.c3d import _c3d_declared_frames

    assert _c3d_declared_frames(_ezc3d_file(tmp_path / "a.c3d", n_frames=7)) == 7
    assert _c3d_declared_frames(_ezc3d_file(tmp_path / "b.c3d", n_frames=5, first_frame=9)) == 5
    short = tmp_path / "short.c3d"
    short.write_bytes(b"\x02")
    assert _c3d_declared_frames(short) is None
    assert _c3d_declared_frames(tmp_path / "missing.c3d") is None
    backwards = bytearray(_ezc3d_file(tmp_path / "c.c3d").read_bytes())
    backwards[6:10] = (9).to_bytes(2, "little") + (3).to_bytes(2, "little")  # first 9, last 3
    (tmp_path / "d.c3d").write_bytes(bytes(backwards))
    assert _c3d_declared_frames(tmp_path / "d.c3d") is None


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


@pytest.mark.parametrize(("n_frames", "long"), [(65534, False), (65535, True)])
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
    capture = cap.Capture(np.ones((2, 1, 3)), ["a"], 10.0, start_time=6553.5)  # frame 65535
    written = ezc3d.c3d(str(cap.write_c3d(tmp_path / "w.c3d", capture)))
    assert written["header"]["points"]["first_frame"] == 0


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
