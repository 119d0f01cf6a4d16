"""The rules of :func:`wcme.capture.read_trc` and the TRC writers: where the rate and the unit come
from, the rows it reads, the times it keeps, and every table it refuses with the whole message
(the file's path first, then what is wrong)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from wcme import capture as cap

KEYS = "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits"


def _trc(
    tmp_path, rows, *, values="60\t60\t{n}\t2\tmm", names="Frame#\tTime\tA\t\t\tB", name="t.trc", keys=KEYS
):
    text = "\n".join(
        [
            "PathFileType\t4\t(X/Y/Z)\tt.trc",
            keys,
            values.format(n=len(rows)),
            names,
            "\t\tX1\tY1\tZ1\tX2\tY2\tZ2",
            *rows,
        ]
    )
    path = tmp_path / name
    path.write_text(text + "\n", encoding="utf-8")
    return path


ROWS = ["1\t0.0\t1\t2\t3\t4\t5\t6", "2\t0.5\t1\t2\t3\t4\t5\t6", "3\t0.75\t1\t2\t3\t4\t5\t6"]


def _refused(path, **kwargs):
    with pytest.raises(ValueError) as error:
        cap.read_trc(path, **kwargs)
    return str(error.value)


def test_a_table_is_read_with_its_times_rate_and_unit(tmp_path):
    capture = cap.read_trc(_trc(tmp_path, ROWS))
    assert capture.frame_rate == 60.0 and capture.marker_names == ["A", "B"] and capture.source == "t.trc"
    np.testing.assert_allclose(capture.points[0], [[0.001, 0.002, 0.003], [0.004, 0.005, 0.006]])
    np.testing.assert_array_equal(capture.times, [0.0, 0.5, 0.75])  # the Time column, gaps kept
    assert capture.start_time == 0.0


def test_the_camera_rate_stands_in_for_an_empty_data_rate(tmp_path):
    capture = cap.read_trc(_trc(tmp_path, ROWS, values="\t120\t{n}\t2\tmm"))
    assert capture.frame_rate == 120.0


def test_the_unit_is_the_callers_then_the_files_then_millimetres(tmp_path):
    in_cm = _trc(tmp_path, ROWS, values="60\t60\t{n}\t2\tcm", name="cm.trc")
    assert cap.read_trc(in_cm).points[0, 0, 0] == pytest.approx(0.01)
    assert cap.read_trc(in_cm, units="m").points[0, 0, 0] == 1.0
    bare = _trc(tmp_path, ROWS, values="60\t60\t{n}\t2", keys="DataRate\tCameraRate\tNumFrames\tNumMarkers")
    assert cap.read_trc(bare).points[0, 0, 0] == pytest.approx(0.001)
    assert _refused(in_cm, units="zz").startswith(f"{in_cm}: length unit 'zz' is not known")


def test_times_that_do_not_increase_are_not_kept(tmp_path):
    rows = ["1\t0.25\t1\t2\t3\t4\t5\t6", "2\t0.25\t1\t2\t3\t4\t5\t6", "3\t0.5\t1\t2\t3\t4\t5\t6"]
    capture = cap.read_trc(_trc(tmp_path, rows))
    assert capture.time is None and capture.start_time == 0.25
    np.testing.assert_allclose(capture.times, 0.25 + np.arange(3) / 60.0)
    rows[0] = "1\t\t1\t2\t3\t4\t5\t6"
    capture = cap.read_trc(_trc(tmp_path, rows, name="blank.trc"))
    assert capture.time is None and capture.start_time == 0.0


def test_blank_cells_and_the_origin_are_missing_and_more_rows_than_declared_warn(tmp_path):
    rows = ["1\t0.0\t\t\t\t0\t0\t0", "2\t0.1\t1\t2\t3\t4\t5\t6", "3\t0.2\t1\t2\t3\t4\t5\t6", ""]
    path = _trc(tmp_path, rows, values="60\t60\t2\t2\tmm")
    with pytest.warns(cap.CaptureWarning) as record:
        capture = cap.read_trc(path)
    assert str(record[0].message) == (
        "t.trc: its header says NumFrames 2 but the table has 3 rows; every row is read"
    )
    assert capture.n_frames == 3 and capture.missing[0].all() and not capture.missing[1:].any()


def test_repeated_or_blank_names_are_made_unique(tmp_path):
    path = _trc(tmp_path, ROWS, names="Frame#\tTime\tA\t\t\tA")
    assert cap.read_trc(path).marker_names == ["A", "A_2"]


def test_a_short_row_before_the_last_is_padded_with_missing_samples(tmp_path):
    rows = ["1\t0.0\t1\t2\t3", *ROWS[1:]]
    capture = cap.read_trc(_trc(tmp_path, rows))
    assert capture.missing[0].tolist() == [False, True]


def test_tables_that_are_refused_with_their_messages(tmp_path):
    path = tmp_path / "short.trc"
    path.write_text("PathFileType\t4\n1\n2\n3\n", encoding="utf-8")
    assert _refused(path) == f"{path}: is not a TRC file (its first line should start with PathFileType)"
    path = tmp_path / "other.trc"
    path.write_text("Path\n1\n2\n3\n4\n5\n", encoding="utf-8")
    assert _refused(path) == f"{path}: is not a TRC file (its first line should start with PathFileType)"
    cases = [
        ({"values": "fast\t60\t{n}\t2\tmm"}, "its header lacks DataRate, NumFrames or NumMarkers"),
        ({"values": "60\t60\tmany\t2\tmm"}, "its header lacks DataRate, NumFrames or NumMarkers"),
        ({"values": "60\t60\t{n}\t\tmm"}, "its header lacks DataRate, NumFrames or NumMarkers"),
        (
            {"keys": "DataRate\tNumFrames\tNumMarkers", "values": "\t{n}\t2"},
            "its header lacks DataRate, NumFrames or NumMarkers",
        ),
        ({"values": "0\t60\t{n}\t2\tmm"}, "its header gives DataRate '0'; a positive rate in Hz is needed"),
        ({"values": "-5\t60\t{n}\t2\tmm"}, "its header gives DataRate '-5'; a positive rate in Hz is needed"),
        (
            {"values": "inf\t60\t{n}\t2\tmm"},
            "its header gives DataRate 'inf'; a positive rate in Hz is needed",
        ),
        (
            {"values": "60\t60\t-1\t2\tmm"},
            "its header gives NumFrames -1 and NumMarkers 2; they must count "
            "the rows and markers of the table",
        ),
        (
            {"values": "60\t60\t{n}\t0\tmm"},
            "its header gives NumFrames 3 and NumMarkers 0; they must count "
            "the rows and markers of the table",
        ),
        ({"values": "60\t60\t{n}\t3\tmm"}, "header declares 3 markers but names 2"),
        ({"values": "60\t60\t4\t2\tmm"}, "holds 3 frames but its header declares 4 (truncated file?)"),
    ]
    for index, (kwargs, message) in enumerate(cases):
        path = _trc(tmp_path, ROWS, name=f"bad{index}.trc", **kwargs)
        assert _refused(path) == f"{path}: {message}", kwargs
    path = _trc(tmp_path, [*ROWS[:2], "3\t0.75\t1\t2"], name="cut.trc")
    assert _refused(path) == f"{path}: the last row has 4 of 8 cells (truncated file?)"
    path = _trc(tmp_path, [ROWS[0], "2\t0.5\t1\tx\t3\t4\t5\t6", ROWS[2]], name="text.trc")
    assert _refused(path) == f"{path}: row 7 holds a cell that is not a number"
    path = _trc(tmp_path, [ROWS[0], ROWS[1], "3\t0.75\t1\t2\t3\t4\tinf\t6"], name="inf.trc")
    assert _refused(path) == (
        f"{path}: row 8, column 7 holds an infinite value (inf); mark missing samples with an empty "
        "cell or NaN"
    )


def _capture():
    points = np.array(
        [[[0.001, 0.002, 0.003], [np.nan] * 3], [[0.004, 0.005, 0.006], [0.0071, 0.008, 0.009]]]
    )
    return cap.Capture(points, ["A", "B"], 50.0, start_time=0.25)


def test_write_trc_writes_the_layout_read_trc_reads(tmp_path):
    path = cap.write_trc(tmp_path / "out.trc", _capture(), units="mm")
    assert path == tmp_path / "out.trc"
    lines = path.read_text(encoding="utf-8").split("\n")
    assert lines[:5] == [
        "PathFileType\t4\t(X/Y/Z)\tout.trc",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        "50.0\t50.0\t2\t2\tmm\t50.0\t1\t2",
        "Frame#\tTime\tA\t\t\tB",
        "\t\tX1\tY1\tZ1\tX2\tY2\tZ2",
    ]
    assert lines[5] == "1\t0.25\t1.0\t2.0\t3.0\t\t\t"
    assert lines[6].startswith("2\t0.27\t4.0\t5.0\t6.0\t7.1") and lines[-1] == ""
    back = cap.read_trc(path)
    np.testing.assert_allclose(back.points, _capture().points, equal_nan=True)
    in_m = cap.read_trc(cap.write_trc(tmp_path / "m.trc", _capture(), units="m"))
    np.testing.assert_allclose(in_m.points, _capture().points, equal_nan=True)


@pytest.mark.parametrize("first_frame", [1, 7])
def test_the_streamed_writer_writes_the_same_header_and_numbers_frames(first_frame):
    capture = _capture()
    handle = io.StringIO()
    writer = cap.TRCWriter(
        handle, "out.trc", capture.marker_names, 50.0, 2, units="cm", first_frame=first_frame
    )
    writer.write(capture.points[:1], capture.times[:1])
    writer.write(capture.points[1:], capture.times[1:])
    lines = handle.getvalue().split("\n")
    assert lines[2] == f"50.0\t50.0\t2\t2\tcm\t50.0\t{first_frame}\t2"
    assert lines[3] == "Frame#\tTime\tA\t\t\tB" and lines[4] == "\t\tX1\tY1\tZ1\tX2\tY2\tZ2"
    assert lines[5] == "1\t0.25\t0.1\t0.2\t0.3\t\t\t"
    assert lines[6] == "2\t0.27\t0.4\t0.5\t0.6\t0.71\t0.8\t0.9"
    assert writer.written == 2
    handle = io.StringIO()
    writer = cap.TRCWriter(handle, "out.trc", capture.marker_names, 50.0, 2)
    writer.write(capture.points, capture.times, frames=[10, 12])
    assert [line.split("\t")[0] for line in handle.getvalue().split("\n")[5:7]] == ["10", "12"]
    assert handle.getvalue().split("\n")[2].split("\t")[4] == "mm"


def test_write_trc_defaults_to_millimetres_and_keeps_names_as_given(tmp_path):
    points = np.ones((1, 2, 3))
    capture = cap.Capture(points, ["A", "Chin X"], 10.0)
    lines = cap.write_trc(tmp_path / "n.trc", capture).read_text(encoding="utf-8").split("\n")
    assert (
        lines[2].split("\t")[4] == "mm"
        and lines[5] == "1\t0.0\t1000.0\t1000.0\t1000.0\t1000.0\t1000.0\t1000.0"
    )
    assert lines[3] == "Frame#\tTime\tA\t\t\tChin X"
    assert cap.read_trc(tmp_path / "n.trc").marker_names == ["A", "Chin X"]


def test_a_header_with_no_rows_is_a_capture_of_no_frames(tmp_path):
    path = tmp_path / "empty.trc"
    header = [
        "PathFileType\t4",
        KEYS,
        "60\t60\t0\t2\tmm",
        "Frame#\tTime\tA\t\t\tB",
        "\t\tX1\tY1\tZ1\tX2\tY2\tZ2",
    ]
    path.write_text("\n".join(header), encoding="utf-8")  # exactly the five header lines
    capture = cap.read_trc(path)
    assert capture.n_frames == 0 and capture.marker_names == ["A", "B"]


def test_header_keys_and_values_are_matched_tab_by_tab(tmp_path):
    path = _trc(tmp_path, ROWS, keys="DataRate\t\tNumFrames\tNumMarkers\tUnits", values="60\t99\t{n}\t2\tmm")
    capture = cap.read_trc(path)  # the unnamed column is skipped, not shifted onto NumFrames
    assert capture.n_frames == 3 and capture.frame_rate == 60.0


def test_a_rate_below_one_hertz_is_a_rate(tmp_path):
    assert cap.read_trc(_trc(tmp_path, ROWS, values="0.5\t0.5\t{n}\t2\tmm")).frame_rate == 0.5


def test_both_writers_keep_a_trailing_space_of_the_last_marker_name(tmp_path):
    """Only the empty cells after the last name are trimmed from the names line, not the name."""
    capture = cap.Capture(np.ones((1, 2, 3)), ["A", "Chin "], 10.0)
    lines = cap.write_trc(tmp_path / "n.trc", capture).read_text(encoding="utf-8").split("\n")
    assert lines[3] == "Frame#\tTime\tA\t\t\tChin "
    handle = io.StringIO()
    cap.TRCWriter(handle, "n.trc", capture.marker_names, 10.0, 1)
    assert handle.getvalue().split("\n")[3] == "Frame#\tTime\tA\t\t\tChin "


def test_write_trc_writes_utf8_whatever_the_locale(tmp_path):
    """A marker name outside ASCII is written as UTF-8 (what read_trc reads first), also where the
    locale's encoding is ASCII (a C locale, UTF-8 mode off)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import wcme

    path = tmp_path / "names.trc"
    code = (
        "import sys, numpy as np; from wcme import capture as cap; "
        "cap.write_trc(sys.argv[1], cap.Capture(np.ones((1, 2, 3)), ['L\\u00e8vre', '\\u0152il'], 10.0))"
    )
    env = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONCOERCECLOCALE": "0", "PYTHONUTF8": "0"}
    env["PYTHONPATH"] = os.pathsep.join([str(Path(wcme.__file__).parents[1]), env.get("PYTHONPATH", "")])
    done = subprocess.run(
        [sys.executable, "-X", "utf8=0", "-c", code, str(path)], env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert path.read_bytes().split(b"\n")[3] == "Frame#\tTime\tLèvre\t\t\tŒil".encode()
    assert cap.read_trc(path).marker_names == ["Lèvre", "Œil"]


def test_a_table_with_exactly_the_declared_rows_reads_without_a_warning(tmp_path):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cap.read_trc(_trc(tmp_path, ROWS)).n_frames == 3


def test_the_extra_rows_warning_points_at_the_caller(tmp_path):
    from pathlib import Path

    path = _trc(tmp_path, ROWS, values="60\t60\t2\t2\tmm")
    with pytest.warns(cap.CaptureWarning) as record:
        cap.read_trc(path)
    assert "capture" not in Path(record[0].filename).parts  # the caller's line, not the reader's


def test_cells_beyond_the_declared_markers_are_ignored(tmp_path):
    """A trailing tab or an extra column after the last marker's Z (some writers add one) is not
    read as data."""
    rows = [ROWS[0] + "\t", ROWS[1] + "\t9\t9\t9\t9", ROWS[2] + "\tnote"]
    capture = cap.read_trc(_trc(tmp_path, rows))
    assert capture.n_frames == 3 and capture.n_markers == 2
    np.testing.assert_allclose(capture.points[:, 1], [[0.004, 0.005, 0.006]] * 3)


def test_the_streamed_writer_writes_write_trcs_header_by_default(tmp_path):
    """TRCWriter with its defaults (millimetres, first frame 1) writes the five header lines that
    write_trc writes, names ending in X or a space kept as given."""
    capture = cap.Capture(np.ones((2, 3, 3)), ["A", "Chin X", "Jaw X"], 50.0)
    whole = cap.write_trc(tmp_path / "out.trc", capture).read_text(encoding="utf-8").split("\n")
    handle = io.StringIO()
    cap.TRCWriter(handle, "out.trc", capture.marker_names, 50.0, 2)
    assert handle.getvalue().split("\n")[:5] == whole[:5]
    assert whole[1].split("\t") == [
        "DataRate",
        "CameraRate",
        "NumFrames",
        "NumMarkers",
        "Units",
        "OrigDataRate",
        "OrigDataStartFrame",
        "OrigNumFrames",
    ]
    assert whole[2].split("\t")[6] == "1" and whole[3].endswith("\tJaw X")


def test_the_streamed_writer_scales_single_precision_points_in_double_precision():
    """Points given as float32 are written as their exact values in the table's unit: the cells
    are those of the same points as float64 (not rounded to float32 after scaling)."""
    points = np.array([[[0.1, 0.2, 0.3], [1.234567, -0.0071, 2.5e-5]]], dtype=np.float32)
    texts = []
    for given in (points, points.astype(np.float64)):
        handle = io.StringIO()
        cap.TRCWriter(handle, "out.trc", ["A", "B"], 50.0, 1).write(given, [0.0])
        texts.append(handle.getvalue())
    assert texts[0] == texts[1]
    assert texts[0].split("\n")[5].split("\t")[2] == f"{float(np.float32(0.1)) / 0.001:.9g}"


def test_the_streamed_writer_writes_whole_second_times_as_floats_like_write_trc(tmp_path):
    capture = cap.Capture(np.ones((2, 1, 3)), ["A"], 1.0)
    whole = cap.write_trc(tmp_path / "out.trc", capture).read_text(encoding="utf-8").split("\n")
    handle = io.StringIO()
    cap.TRCWriter(handle, "out.trc", ["A"], 1.0, 2).write(capture.points, [0, 1])  # integer times
    streamed = handle.getvalue().split("\n")
    assert [row.split("\t")[1] for row in streamed[5:7]] == ["0.0", "1.0"]
    assert [row.split("\t")[1] for row in whole[5:7]] == ["0.0", "1.0"]


def test_the_row_formatter_formats_magnitudes_from_1e_14_to_below_1e31_itself():
    """The formatter's range is 1e-14 <= |v| < 1e31, ends as documented: rows holding only such
    cells (or zeros, NaN) are exact; a cell outside leaves its row to Python's %.9g."""
    pytest.importorskip("numba", reason="the TRC row formatter needs numba (environment.txt)")
    from wcme.capture import trc

    inside = np.array([[1e-14], [-1e-14], [9.999999e30], [0.0], [np.nan]])
    outside = np.array([[np.nextafter(1e-14, 0.0)], [1e31], [-1e31], [np.inf]])
    for values, exact in ((inside, True), (outside, False)):
        bodies, flags = trc._g9_cells(values)
        assert flags.tolist() == [exact] * len(values), values
        if exact:
            assert bodies == ["" if v != v else f"{v:.9g}" for v in values[:, 0].tolist()]


def test_the_row_formatter_writes_pythons_g9_at_its_edges():
    """Each cell the formatter calls exact is Python's "%.9g" (NaN an empty cell, tab separated):
    signs and signed zeros, both notations and the switch between them (1e-4 and 1e9), trailing
    zeros dropped, a rounding that carries into a new digit, two-digit exponents of both signs."""
    pytest.importorskip("numba", reason="the TRC row formatter needs numba (environment.txt)")
    from wcme.capture import trc

    edges = [0.0, -0.0, 1.0, -1.0, 5.0, 10.0, 1.5, 0.1, 0.25, 123.456, 1e8, 123456789.0, 999999999.7]
    edges += [1e9, 1.5e9, 1234567891.0, 1e10, 1e15, -2.5e21, 9.87654321e30, 1e-4, 0.000123, 0.00012345678]
    edges += [1e-5, 1.23e-5, -4.5e-12, 1e-14, 0.01, 0.0123, 99999.99999, 0.999999999, 7.0e-3, 314159.2653589]
    rng = np.random.default_rng(30)
    spread = rng.normal(size=60) * 10.0 ** rng.integers(-13, 30, size=60)
    values = np.array(edges + spread.tolist() + [np.nan] * 3).reshape(-1, 3)  # rows of 3 cells
    bodies, exact = trc._g9_cells(values)
    expected = ["\t".join("" if v != v else f"{v:.9g}" for v in row) for row in values.tolist()]
    assert exact.mean() > 0.9
    assert [b for b, ok in zip(bodies, exact) if ok] == [e for e, ok in zip(expected, exact) if ok]
    assert bodies[0] == "0\t-0\t1" and bodies[3:5] == [
        "123.456\t100000000\t123456789",
        "1e+09\t1e+09\t1.5e+09",
    ]


def test_the_row_formatter_leaves_a_ninth_digit_at_a_rounding_tie_to_python():
    """A cell whose 9th significant digit sits at a rounding tie (10 digits ending in 5) leaves its
    row to Python: one rounding error of the scaling could put it on the wrong side. The writer
    still writes Python's "%.9g" there."""
    pytest.importorskip("numba", reason="the TRC row formatter needs numba (environment.txt)")
    from wcme.capture import trc

    ties = np.array([[1.234567885], [123456788.5], [-0.0001234567885], [2.000000005e20], [0.5]])
    bodies, exact = trc._g9_cells(ties)
    assert exact.tolist() == [False, False, False, False, True]
    handle = io.StringIO()
    cap.TRCWriter(handle, "t.trc", ["A"], 1.0, 2, units="m").write(
        ties[:2].repeat(3, axis=1)[:, None], [0.0, 1.0]
    )
    rows = handle.getvalue().split("\n")[5:7]
    assert rows == [
        f"{i + 1}\t{float(i)!r}\t" + "\t".join([f"{v:.9g}"] * 3) for i, v in enumerate(ties[:2, 0])
    ]


def test_without_numba_the_writer_formats_every_row_in_python(monkeypatch):
    """numba is optional: when it does not import, the row formatter is not built (None) and the
    streamed writer writes Python's "%.9g" itself."""
    import sys

    from wcme.capture import trc

    monkeypatch.setattr(trc, "_G9_COMPILED", None)
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba raises ImportError
    values = np.array([[0.1, -2.5e-5, 1e9], [np.nan, 123456789.0, 7.0]])
    assert trc._g9_cells(values) is None
    handle = io.StringIO()
    cap.TRCWriter(handle, "t.trc", ["A", "B"], 1.0, 2, units="m").write(values.reshape(2, 1, 3), [0.0, 1.0])
    assert handle.getvalue().split("\n")[5:7] == ["1\t0.0\t0.1\t-2.5e-05\t1e+09", "2\t1.0\t\t123456789\t7"]


def test_the_row_formatter_is_built_on_first_use():
    """numba is imported only when a TRC table is first written: the formatter is built then, and
    kept for the next calls."""
    pytest.importorskip("numba", reason="the TRC row formatter needs numba (environment.txt)")
    from wcme.capture import trc

    values = np.array([[0.1, -2.5e-5, 1e9]])
    previous = trc._G9_COMPILED
    try:
        trc._G9_COMPILED = None
        bodies, exact = trc._g9_cells(values)
        built = trc._G9_COMPILED
        assert callable(built) and exact.tolist() == [True] and bodies == ["0.1\t-2.5e-05\t1e+09"]
        trc._g9_cells(values)
        assert trc._G9_COMPILED is built
    finally:
        trc._G9_COMPILED = previous
