"""The rules of :func:`wcme.capture.read_csv` and :func:`~wcme.capture.write_csv`: which columns and
metadata lines it understands, where the unit and the frame rate come from, and every table it
refuses, with the whole message (the file's path first, then what is wrong and the fix)."""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest

from wcme import capture as cap

HEADER = "frame,time,A_x,A_y,A_z"


def _table(tmp_path, text, name="take.csv", encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


def _refused(path, **kwargs):
    with pytest.raises(ValueError) as error:
        cap.read_csv(path, **kwargs)
    return str(error.value)


@pytest.mark.parametrize("name", ["A_x", "A.x", "A:x", "A x", "Ax", "A_X", "AX"])
def test_a_coordinate_column_is_marker_separator_axis(tmp_path, name):
    columns = (
        [name[:-1] + axis for axis in ("x", "y", "z")] if name[-1] == "x" else [name[:-1] + a for a in "XYZ"]
    )
    path = _table(tmp_path, ",".join(columns) + "\n1,2,3\n")
    capture = cap.read_csv(path, frame_rate=10.0)
    assert capture.marker_names == ["A"]
    np.testing.assert_array_equal(capture.points[0, 0], [1.0, 2.0, 3.0])


def test_axes_in_any_order_and_frame_columns_ignored(tmp_path):
    path = _table(tmp_path, "Frame#,B_z,B_x,Frame_Index,B_y\n7,3,1,9,2\n")
    capture = cap.read_csv(path, frame_rate=10.0)
    np.testing.assert_array_equal(capture.points[0, 0], [1.0, 2.0, 3.0])


@pytest.mark.parametrize("time_name", ["time", "Time [s]", "TIME_S", "t"])
def test_every_time_column_spelling_gives_times_and_rate(tmp_path, time_name):
    path = _table(tmp_path, f"{time_name},A_x,A_y,A_z\n0.5,1,2,3\n0.75,1,2,3\n1.0,1,2,3\n")
    capture = cap.read_csv(path)
    assert capture.frame_rate == 4.0 and capture.start_time == 0.5
    np.testing.assert_array_equal(capture.times, [0.5, 0.75, 1.0])


@pytest.mark.parametrize("key", ["units", "Unit", "length_unit", "length unit", "LENGTH_UNITS"])
@pytest.mark.parametrize("separator", [":", "="])
def test_every_unit_line_spelling(tmp_path, key, separator):
    path = _table(tmp_path, f"#  {key} {separator} 'cm' \n# frame_rate: 10\nA_x,A_y,A_z\n1,2,3\n")
    np.testing.assert_allclose(cap.read_csv(path).points[0, 0], [0.01, 0.02, 0.03])


@pytest.mark.parametrize("key", ["frame_rate", "Frame Rate", "framerate", "rate", "FPS"])
def test_every_rate_line_spelling(tmp_path, key):
    path = _table(tmp_path, f'# {key}: "25"\nA_x,A_y,A_z\n1,2,3\n')
    assert cap.read_csv(path).frame_rate == 25.0


def test_the_callers_unit_wins_then_the_file_then_metres(tmp_path):
    path = _table(tmp_path, "# units: mm\n# fps: 10\nA_x,A_y,A_z\n1,2,3\n")
    np.testing.assert_allclose(cap.read_csv(path, units="m").points[0, 0], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(cap.read_csv(path).points[0, 0], [0.001, 0.002, 0.003])
    bare = _table(tmp_path, "# fps: 10\nA_x,A_y,A_z\n1,2,3\n", name="bare.csv")
    np.testing.assert_allclose(cap.read_csv(bare).points[0, 0], [1.0, 2.0, 3.0])
    assert _refused(bare, units="furlong").startswith(f"{bare}: length unit 'furlong' is not known")


def test_the_callers_rate_wins_over_the_files_line_without_a_time_column(tmp_path):
    path = _table(tmp_path, "# fps: 10\nA_x,A_y,A_z\n1,2,3\n")
    assert cap.read_csv(path, frame_rate=50.0).frame_rate == 50.0


def test_semicolons_and_latin1_and_blank_rows(tmp_path):
    text = "# units: mm\n# é\n\nA_x;A_y;A_z;B_x;B_y;B_z\n1.5;2;3;;;\n\n;;;;;\n4;5;6;7;8;9\n"
    path = _table(tmp_path, text, encoding="latin-1")
    capture = cap.read_csv(path, frame_rate=10.0)
    assert capture.n_frames == 2 and capture.marker_names == ["A", "B"]
    np.testing.assert_allclose(capture.points[0, 0], [0.0015, 0.002, 0.003])
    assert np.isnan(capture.points[0, 1]).all() and capture.source == "take.csv"


def test_a_header_with_as_many_semicolons_as_commas_is_comma_separated(tmp_path):
    path = _table(tmp_path, "A_x,A_y,A_z;B_x;B_y\n1,2,3;4;5\n")  # two of each: commas
    assert _refused(path, frame_rate=1.0).startswith(f"{path}: holds a cell that is not a number ('3;4;5')")


def test_a_declared_rate_that_differs_from_the_time_column_warns_and_the_column_wins(tmp_path):
    path = _table(tmp_path, "# frame_rate: 30\ntime,A_x,A_y,A_z\n0,1,2,3\n0.04,1,2,3\n")
    with pytest.warns(cap.CaptureWarning) as record:
        capture = cap.read_csv(path)
    assert capture.frame_rate == 25.0
    assert str(record[0].message) == (
        "take.csv: its frame_rate line says 30 Hz but its time column is spaced at 25 Hz; the time "
        "column wins (each frame keeps its time, and the rate written to outputs is the time column's)"
    )
    with pytest.warns(cap.CaptureWarning, match=r"^take\.csv: frame_rate=50 Hz but its time column"):
        cap.read_csv(path, frame_rate=50.0)
    bare = _table(tmp_path, "time,A_x,A_y,A_z\n0,1,2,3\n0.04,1,2,3\n", name="bare.csv")
    with pytest.warns(cap.CaptureWarning, match=r"^bare\.csv: frame_rate=50 Hz"):
        cap.read_csv(bare, frame_rate=50.0)


def test_the_rate_tolerance_is_relative_to_the_time_columns_rate(tmp_path):
    path = _table(tmp_path, "time,A_x,A_y,A_z\n0,1,2,3\n0.001,1,2,3\n")  # 1000 Hz
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cap.read_csv(path, frame_rate=1000.9).frame_rate == 1000.0  # within 1e-3 of 1000 Hz
        assert cap.read_csv(path, frame_rate=999.1).frame_rate == 1000.0
    with pytest.warns(cap.CaptureWarning):
        cap.read_csv(path, frame_rate=1001.1)
    with pytest.warns(cap.CaptureWarning):
        cap.read_csv(path, frame_rate=998.9)


def test_a_single_frame_with_a_time_column_needs_a_rate(tmp_path):
    path = _table(tmp_path, "time,A_x,A_y,A_z\n2.0,1,2,3\n")
    assert _refused(path) == f"{path}: has a single frame and no '# frame_rate:' line; pass frame_rate="
    capture = cap.read_csv(path, frame_rate=5.0)
    assert capture.frame_rate == 5.0 and capture.start_time == 2.0


def test_tables_that_are_refused_with_their_messages(tmp_path):
    cases = {
        "": "has no header row",
        "# units: mm\n\n": "has no header row",
        "A_x,A_y\n1,2\n": ("its header has 2 column(s) ('A_x,A_y'); columns must be separated by ',' or ';'"),
        "A_x\tA_y\tA_z\n": (
            "its header has 1 column(s) ('A_x\\tA_y\\tA_z'); columns must be separated by ',' or ';'"
        ),
        "A_x,A_y,A_z\n": "has a header but no frames",
        "A_x,A_y,A_z\n1,2,3\n4,5\n": (
            "line 3 has 2 cells but the header has 3 (truncated file, or a delimiter other than ','?)"
        ),
        "A_x,A_y,A_z\n1,2,3\n1,2,x3\n": (
            "holds a cell that is not a number ('x3'); use '.' as the decimal mark and ',' or ';' "
            "between cells"
        ),
        "A_x,A_y,A_z\n1,2,3\n1,-inf,3\n": (
            "the row of frame 1 (column 'A_y') holds an infinite value (-inf); mark missing samples "
            "with an empty cell or NaN"
        ),
        "A_x,A_y,A_z,speed\n1,2,3,4\n": "column 'speed' is not <marker>_x|y|z, time or frame",
        "A_x,A_y,A_z,A.x\n1,2,3,4\n": "marker 'A' has two x columns",
        "frame,time,t\n1,2,3\n": "has no marker columns (<marker>_x, <marker>_y, <marker>_z)",
        "A_x,A_z,B_y,B_x,B_z\n1,2,3,4,5\n": "marker 'A' lacks a column for y",
        "A_y,B_x,B_y,B_z\n1,3,4,5\n": "marker 'A' lacks a column for x/z",
        "# frame_rate: fast\nA_x,A_y,A_z\n1,2,3\n": "frame_rate 'fast' is not a number",
        "time,A_x,A_y,A_z\n0,1,2,3\n,1,2,3\n": (
            "its time column has empty or non-numeric cells; fill them or drop the column"
        ),
        "time,A_x,A_y,A_z\n0,1,2,3\n1,1,2,3\n1,1,2,3\n": (
            "its time column does not increase at frame 2; sort the rows or drop the column"
        ),
        "time,A_x,A_y,A_z\n0,1,2,3\n1,1,2,3\n2,1,2,3\n1.5,1,2,3\n": (
            "its time column does not increase at frame 3; sort the rows or drop the column"
        ),
        "A_x,A_y,A_z\n1,2,3\n": (
            "gives no frame rate (no time column or '# frame_rate:' line); pass frame_rate="
        ),
    }
    for index, (text, message) in enumerate(cases.items()):
        path = _table(tmp_path, text, name=f"bad{index}.csv")
        assert _refused(path) == f"{path}: {message}", text


def test_a_truncated_row_names_the_delimiter(tmp_path):
    path = _table(tmp_path, "A_x;A_y;A_z\n1;2;3\n4;5\n")
    assert _refused(path, frame_rate=1.0) == (
        f"{path}: line 3 has 2 cells but the header has 3 (truncated file, or a delimiter other than ';'?)"
    )


def test_the_writer_writes_what_the_reader_reads(tmp_path):
    points = np.array([[[1.0, 2.0, 3.0], [np.nan, np.nan, np.nan]], [[4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]])
    capture = cap.Capture(points, ["A", "B"], 25.0, start_time=0.5)
    path = cap.write_csv(tmp_path / "out.csv", capture, units="mm")
    assert path == tmp_path / "out.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[:3] == ["# units: mm", "# frame_rate: 25.0", "frame,time,A_x,A_y,A_z,B_x,B_y,B_z"]
    assert lines[3] == "0,0.5,1000.0,2000.0,3000.0,,,"
    back = cap.read_csv(path)
    np.testing.assert_allclose(back.points, points, equal_nan=True)
    assert back.frame_rate == 25.0 and back.start_time == 0.5


def test_long_headers_and_cells_are_cut_in_the_message(tmp_path):
    header = "M" * 70 + ",N_x"
    path = _table(tmp_path, header + "\n1,2\n")
    assert _refused(path) == (
        f"{path}: its header has 2 column(s) ({header[:60]!r}); columns must be separated by ',' or ';'"
    )
    cell = "q" * 40
    path = _table(tmp_path, f"A_x,A_y,A_z\n1,2,{cell}\n", name="cell.csv")
    assert _refused(path, frame_rate=1.0).startswith(
        f"{path}: holds a cell that is not a number ({cell[:30]!r});"
    )


def test_without_a_time_column_the_capture_starts_at_zero(tmp_path):
    capture = cap.read_csv(_table(tmp_path, "A_x,A_y,A_z\n1,2,3\n4,5,6\n"), frame_rate=2.0)
    assert capture.start_time == 0.0 and capture.time is None
    np.testing.assert_array_equal(capture.times, [0.0, 0.5])


def test_the_time_columns_rate_is_kept_to_six_decimals(tmp_path):
    path = _table(tmp_path, "time,A_x,A_y,A_z\n0,1,2,3\n0.4,1,2,3\n")
    assert cap.read_csv(path).frame_rate == 2.5
    path = _table(tmp_path, "time,A_x,A_y,A_z\n0,1,2,3\n0.03,1,2,3\n", name="thirty.csv")
    assert cap.read_csv(path).frame_rate == 33.333333


def test_uneven_times_are_kept_frame_by_frame(tmp_path):
    capture = cap.read_csv(_table(tmp_path, "time,A_x,A_y,A_z\n0,1,2,3\n0.25,1,2,3\n1.0,1,2,3\n"))
    np.testing.assert_array_equal(capture.time, [0.0, 0.25, 1.0])
    np.testing.assert_array_equal(capture.times, [0.0, 0.25, 1.0])


def test_the_rate_warning_points_at_the_caller(tmp_path, warning_spy):
    path = _table(tmp_path, "time,A_x,A_y,A_z\n0,1,2,3\n0.04,1,2,3\n")
    line = sys._getframe().f_lineno + 1
    cap.read_csv(path, frame_rate=50.0)
    assert warning_spy.where(cap.CaptureWarning) == (__file__, line)  # the caller's line


def test_a_rate_off_by_exactly_the_tolerance_is_the_time_columns_without_a_warning(tmp_path):
    """The declared rate disagrees only beyond the tolerance: 1001 Hz against a 1000 Hz time
    column is off by exactly 1e-3 of it (1 Hz, exact in binary), and is not warned about."""
    path = _table(tmp_path, "time,A_x,A_y,A_z\n0,1,2,3\n0.001,1,2,3\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cap.read_csv(path, frame_rate=1001.0).frame_rate == 1000.0
        assert cap.read_csv(path, frame_rate=999.0).frame_rate == 1000.0


def test_a_metadata_value_is_read_as_written_less_quotes_and_blanks_around_it(tmp_path):
    """Only quotes and blanks around a '# key: value' line's value are dropped: 'Xmm' is not 'mm'."""
    message = _refused(_table(tmp_path, "# units: Xmm\nA_x,A_y,A_z\n1,2,3\n"))
    assert "'Xmm'" in message
    quoted = _table(tmp_path, "# units: ' \"mm\" '\nA_x,A_y,A_z\n1,2,3\n", name="q.csv")
    np.testing.assert_allclose(cap.read_csv(quoted, frame_rate=1.0).points, [[[0.001, 0.002, 0.003]]])


def test_write_csv_writes_metres_by_default(tmp_path):
    capture = cap.Capture(np.ones((1, 1, 3)), ["A"], 10.0)
    path = cap.write_csv(tmp_path / "m.csv", capture)
    assert path.read_text(encoding="utf-8").splitlines()[:1] == ["# units: m"]
