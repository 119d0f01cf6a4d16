"""Rules of :mod:`wcme.stabilization` that callers rely on: reading a capture in chunks, the
reference frame, wild reference samples, the output names and their refusals, the C3D
timeline and the archive's layout.

Each test names the rule it pins; it fails when the rule is changed.
"""

from __future__ import annotations

import errno
import os
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

import wcme
from wcme import capture as cap
from wcme import stabilization


def source_of(capture, name="take.csv"):
    return stabilization.Source(
        name=name,
        marker_names=capture.marker_names,
        frame_rate=capture.frame_rate,
        n_frames=capture.n_frames,
        inputs=[],
        capture=capture,
    )


def timed(capture, time, start_time=0.0, source=""):
    return wcme.Capture(
        points=capture.points[: len(time)],
        marker_names=capture.marker_names,
        frame_rate=capture.frame_rate,
        time=None if time is None else np.asarray(time, float),
        start_time=start_time,
        source=source,
    )


# ------------------------------------------------------------------ reading in chunks


def test_a_capture_in_memory_is_read_in_chunks_in_frame_order(small_capture):
    chunks = list(source_of(small_capture).chunks(4))
    assert [start for start, _, _ in chunks] == [0, 4, 8]
    np.testing.assert_array_equal(np.concatenate([p for _, p, _ in chunks]), small_capture.points)
    np.testing.assert_array_equal(np.concatenate([t for _, _, t in chunks]), small_capture.times)
    assert [len(p) for _, p, _ in chunks] == [4, 4, 2]


def test_a_c3d_file_is_streamed_with_its_times_from_its_first_frame(small_capture, tmp_path):
    late = wcme.Capture(
        points=small_capture.points, marker_names=small_capture.marker_names, frame_rate=50.0, start_time=2.0
    )
    path = cap.write_c3d(tmp_path / "take.c3d", late).rename(tmp_path / "take.C3D")  # any case
    source = stabilization.open_source(path, units="cm")  # the caller's unit overrides the file's
    assert source.capture is None and source.stream_path == path and source.units == "cm"
    assert source.inputs == [path] and source.n_frames == 10 and source.frame_rate == 50.0
    assert source.start_time == pytest.approx(2.0) and source.name == "take.C3D"
    chunks = list(source.chunks(3))
    assert [start for start, _, _ in chunks] == [0, 3, 6, 9]
    np.testing.assert_allclose(np.concatenate([t for _, _, t in chunks]), 2.0 + np.arange(10) / 50.0)
    whole = wcme.read_capture(path, units="cm")
    np.testing.assert_allclose(np.concatenate([p for _, p, _ in chunks]), whole.points)
    np.testing.assert_allclose(whole.points, 10 * wcme.read_capture(path).points)
    np.testing.assert_allclose(source.frame(7), whole.points[7])


def test_a_frame_of_a_streamed_capture_is_found_in_any_chunk(small_capture, tmp_path, monkeypatch):
    path = cap.write_c3d(tmp_path / "take.c3d", small_capture)
    source = stabilization.open_source(path)
    monkeypatch.setattr(stabilization, "DEFAULT_CHUNK_FRAMES", 3)
    whole = wcme.read_capture(path)
    for index in (0, 2, 3, 9):
        np.testing.assert_allclose(source.frame(index), whole.points[index])
    with pytest.raises(ValueError, match="^frame 10 is outside the capture$"):
        source.frame(10)


def test_other_captures_are_read_whole_with_their_input_files(small_capture, tmp_path):
    path = cap.write_csv(tmp_path / "take.csv", small_capture)
    source = stabilization.open_source(path, frame_rate=50.0)
    assert source.capture is not None and source.stream_path is None
    assert source.inputs == [path] and source.name == "take.csv" and source.n_frames == 10
    np.testing.assert_allclose(source.frame(4), small_capture.points[4], atol=1e-9)


def test_the_input_files_of_a_folder_or_glob_are_its_mesh_files(tmp_path):
    folder = tmp_path / "meshes"
    folder.mkdir()
    for name in ("f0.obj", "f1.PLY", "notes.txt"):
        (folder / name).write_text("")
    assert sorted(p.name for p in stabilization.input_files(folder)) == ["f0.obj", "f1.PLY"]
    assert sorted(p.name for p in stabilization.input_files(str(folder / "f*"))) == ["f0.obj", "f1.PLY"]
    assert stabilization.input_files(folder / "notes.txt") == [folder / "notes.txt"]
    odd = tmp_path / "take[1].csv"
    odd.write_text("")
    assert stabilization.input_files(odd) == [odd]  # an existing name with brackets is no pattern


# ------------------------------------------------------------------ estimation


def test_the_sequence_size_limit_is_inclusive():
    limit = stabilization.SEQUENCE_MAX_SAMPLES
    stabilization.check_sequence_size(limit // 10, 10, "take")
    with pytest.raises(ValueError) as error:
        stabilization.check_sequence_size(limit // 10 + 1, 10, "take")
    assert str(error.value) == (
        f"take: --sequence holds the whole capture in memory and {limit // 10 + 1} frames x 10 markers "
        f"is more than the {limit:,} it accepts (about {limit * 270 / 1e9:.1f} GB); split the capture, "
        "or stabilize it frame by frame without --sequence"
    )


def test_stabilize_measures_against_the_reference_frame_given(small_capture):
    result = stabilization.stabilize(small_capture, reference_frame=-3)
    direct = wcme.estimate(small_capture.points[7], small_capture.points)
    np.testing.assert_allclose(result.rotation, direct.rotation, atol=1e-12)
    np.testing.assert_array_equal(result.rigid, direct.rigid)
    assert result.method == "wcme"


def test_stabilize_passes_every_fit_option(small_capture):
    keywords = dict(power=4.0, min_rigid=6, max_iterations=5, tol=1e-4, acceleration="anderson")
    result = stabilization.stabilize(small_capture, **keywords)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.estimator.ConvergenceWarning)  # 5 iterations are few
        direct = wcme.estimate(small_capture.points[0], small_capture.points, **keywords)
    np.testing.assert_allclose(result.rotation, direct.rotation, atol=1e-12)
    np.testing.assert_array_equal(result.iterations, direct.iterations)
    assert (result.rigid.sum(axis=1) >= 6).all()


def test_stabilize_with_predefined_markers_fits_those_only(small_capture):
    result = stabilization.stabilize(small_capture, predefined=["m9", "m4", "m6"])
    assert result.method == "predefined"
    assert (result.rigid == np.isin(np.arange(12), [4, 6, 9])[None]).all()


def test_stabilize_by_sequence_is_the_sequence_method(small_capture):
    keywords = dict(power=3.0, min_rigid=5, max_iterations=7, tol=1e-5, acceleration="anderson")
    result = stabilization.stabilize(small_capture, sequence=True, **keywords)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.estimator.ConvergenceWarning)
        direct = wcme.estimate_sequence(small_capture.points[0], small_capture.points, **keywords)
    assert result.options == direct.options  # every option reached the sequence method
    assert result.options.weight_options == wcme.options.check_options(**keywords)
    np.testing.assert_allclose(result.rotation, direct.rotation, atol=1e-12)
    assert result.method == "wcme_sequence"


def test_stabilize_refuses_an_oversized_sequence_naming_the_capture(small_capture, monkeypatch):
    monkeypatch.setattr(stabilization, "SEQUENCE_MAX_SAMPLES", 119)
    named = wcme.Capture(
        points=small_capture.points, marker_names=small_capture.marker_names, frame_rate=50.0, source="t.c3d"
    )
    with pytest.raises(ValueError, match="^t.c3d: --sequence holds the whole capture"):
        stabilization.stabilize(named, sequence=True)
    unnamed = wcme.Capture(
        points=small_capture.points, marker_names=small_capture.marker_names, frame_rate=50.0
    )
    with pytest.raises(ValueError, match="^the capture: --sequence holds"):
        stabilization.stabilize(unnamed, sequence=True)
    monkeypatch.setattr(stabilization, "SEQUENCE_MAX_SAMPLES", 120)
    stabilization.stabilize(named, sequence=True)


def test_stabilize_reports_progress_adding_up_to_the_frames(small_capture):
    for keywords in (
        dict(chunk_frames=3),
        dict(chunk_frames=1),
        dict(sequence=True),
        dict(predefined=["m1", "m2", "m3"]),
    ):
        steps = []
        stabilization.stabilize(small_capture, progress=steps.append, **keywords)
        assert sum(steps) == 10 and all(step > 0 for step in steps), keywords
    steps = []
    stabilization.stabilize(small_capture, progress=steps.append, chunk_frames=4)
    assert sorted(steps) == [2, 4, 4]  # one report per chunk of frames


def test_stabilize_refuses_a_chunk_of_no_frames(small_capture):
    with pytest.raises(ValueError, match=r"^chunk_frames=0 must be at least 1$"):
        stabilization.stabilize(small_capture, chunk_frames=0)


def test_stabilize_gives_bad_frames_a_status_without_warnings(small_capture):
    points = small_capture.points.copy()
    points[4, 2:] = np.nan
    damaged = wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for keywords in ({}, dict(max_iterations=1), dict(predefined=["m3", "m4", "m5"])):
            result = stabilization.stabilize(damaged, **keywords)
            assert result.status[4] == "too few points", keywords


# ------------------------------------------------------------------ the reference frame


def test_a_reference_frame_must_be_a_whole_frame_number_in_range(small_capture):
    points = small_capture.points
    assert stabilization.check_reference_frame(-1, points, 10, "ref") == 9
    assert stabilization.check_reference_frame(np.int64(-10), points, 10, "ref") == 0
    assert stabilization.check_reference_frame(9.0, points, 10, "ref") == 9
    for value in (True, np.bool_(False), 1.5):
        with pytest.raises(ValueError, match=f"^ref {value!r} must be a whole frame number$"):
            stabilization.check_reference_frame(value, points, 10, "ref")
    for value in (10, -11):
        with pytest.raises(ValueError) as error:
            stabilization.check_reference_frame(value, points, 10, "ref")
        assert str(error.value) == f"ref {value} is outside the capture's 10 frames (0..9)"


def test_a_reference_frame_needs_three_visible_markers(small_capture):
    points = small_capture.points.copy()
    points[2, 3:] = np.nan
    assert stabilization.check_reference_frame(2, points, 10, "ref") == 2
    points[2, 2] = np.nan
    with pytest.raises(ValueError, match="frame 2 has only 2 usable markers"):
        stabilization.check_reference_frame(2, points, 10, "ref")
    with pytest.raises(ValueError) as error:
        stabilization.check_reference_frame(-8, lambda index: points[index], 10, "--ref")
    assert str(error.value) == (
        "--ref -8: frame 2 has only 2 usable markers (at least 3 are needed); choose a frame where the "
        "markers are visible"
    )


# ------------------------------------------------------------------ wild reference samples


def test_a_wild_reference_sample_is_left_out_with_a_warning_naming_it(small_capture, warning_spy):
    reference = small_capture.points[0].copy()
    reference[5] = [1e3, 0.0, 0.0]
    kept = reference.copy()
    line = sys._getframe().f_lineno + 1
    cleaned = stabilization.drop_wild_reference_samples(reference, small_capture.marker_names, "take.csv")
    assert warning_spy.where(UserWarning) == (__file__, line)  # the warning points at the caller's line
    assert warning_spy.message(UserWarning) == (
        "take.csv: marker(s) m5 of the reference frame lie more than 10 times the median distance from "
        "the other markers (wild samples); they are left out of the reference, so no frame's fit uses them"
    )
    assert np.isnan(cleaned[5]).all() and np.isfinite(np.delete(cleaned, 5, axis=0)).all()
    np.testing.assert_array_equal(np.delete(cleaned, 5, axis=0), np.delete(kept, 5, axis=0))
    np.testing.assert_array_equal(reference, kept)  # the input is not modified


def test_stabilize_leaves_a_wild_reference_sample_out_naming_the_capture(small_capture):
    points = small_capture.points.copy()
    points[2, 5] = [1e3, 0.0, 0.0]
    capture = wcme.Capture(
        points=points, marker_names=small_capture.marker_names, frame_rate=50.0, source="t.csv"
    )
    with pytest.warns(UserWarning, match="^t.csv: marker.s. m5 of the reference frame"):
        result = stabilization.stabilize(capture, reference_frame=2)
    assert not result.rigid[:, 5].any() and result.status[2] == "ok"


def test_a_wild_reference_warning_names_at_most_five_markers_and_no_empty_capture(small_capture):
    reference = np.concatenate([small_capture.points[0], small_capture.points[0][:2] * 0.01])
    names = [f"m{i}" for i in range(14)]
    reference[:6] = 1e3 * (1 + np.arange(6))[:, None]  # six wild samples among 14
    with pytest.warns(UserWarning) as caught:
        cleaned = stabilization.drop_wild_reference_samples(reference, names)
    assert str(caught[0].message).startswith("marker(s) m0, m1, m2, m3, m4 of the reference frame")
    assert np.isnan(cleaned[:6]).all() and np.isfinite(cleaned[6:]).all()


def test_the_wild_factor_is_a_parameter(small_capture):
    reference = small_capture.points[0].copy()
    centre = np.median(reference, axis=0)
    typical = np.median(np.linalg.norm(reference - centre, axis=1))
    reference[5] = centre + [4 * typical, 0.0, 0.0]  # 4 median distances out (the median moves a little)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        same = stabilization.drop_wild_reference_samples(reference, small_capture.marker_names)
    np.testing.assert_array_equal(same, reference)
    with pytest.warns(UserWarning, match="more than 2 times the median distance"):
        cleaned = stabilization.drop_wild_reference_samples(reference, small_capture.marker_names, factor=2.0)
    assert np.isnan(cleaned[5]).all()
    assert stabilization.REFERENCE_WILD_FACTOR == 10.0


def test_no_wild_samples_are_judged_on_fewer_than_four_points_or_none_left(small_capture):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        three = np.array([[0.0, 0, 0], [1, 0, 0], [1e6, 0, 0]])
        np.testing.assert_array_equal(stabilization.drop_wild_reference_samples(three, list("abc")), three)
        four = np.array([[0.0, 0, 0], [1e-3, 0, 0], [1e6, 0, 0], [np.nan, 0, 0], [2e6, 0, 0]])
        same = stabilization.drop_wild_reference_samples(four, list("abcde"))
        np.testing.assert_array_equal(same, four)
        coinciding = np.zeros((5, 3))
        coinciding[4] = 1.0  # the median distance is 0: nothing is judged wild
        np.testing.assert_array_equal(
            stabilization.drop_wild_reference_samples(coinciding, list("abcde")), coinciding
        )
    four_finite = np.array([[0.0, 0, 0], [1e-3, 0, 0], [0, 1e-3, 0], [1e6, 0, 0]])
    with pytest.warns(UserWarning):
        cleaned = stabilization.drop_wild_reference_samples(four_finite, list("abcd"))
    assert np.isnan(cleaned[3]).all()


# ------------------------------------------------------------------ slices and output names


def test_a_frame_range_slices_every_per_frame_array(small_capture):
    result = stabilization.stabilize(small_capture)
    part = stabilization.frame_range(result, 3, 7)
    for name in ("rotation", "translation", "weights", "rigid", "residuals", "status", "converged"):
        np.testing.assert_array_equal(getattr(part, name), getattr(result, name)[3:7])
    assert part.method == result.method and part.options == result.options


def test_output_names_add_each_format_s_suffix_to_out(tmp_path):
    assert stabilization.output_paths(tmp_path / "take.npz") == {
        "npz": tmp_path / "take.npz",
        "csv": tmp_path / "take_pose.csv",
        "c3d": tmp_path / "take_stabilized.c3d",
        "trc": tmp_path / "take_stabilized.trc",
    }
    assert stabilization.output_paths(tmp_path / "take.v1", ("trc", "npz")) == {
        "trc": tmp_path / "take.v1_stabilized.trc",
        "npz": tmp_path / "take.v1.npz",
    }


def test_an_output_that_is_an_input_is_refused_before_any_other_check(tmp_path):
    source = tmp_path / "take_pose.csv"
    source.write_text("x")
    with pytest.raises(ValueError) as error:
        stabilization.check_outputs([source], [tmp_path / "missing.csv", source], force=True)
    assert (
        str(error.value)
        == f"{source} is an input of this run; choose another -o so the capture is not overwritten"
    )
    linked = tmp_path / "hard.csv"
    os.link(source, linked)  # the same file under another name
    with pytest.raises(ValueError, match="is an input of this run"):
        stabilization.check_outputs([linked], [source], force=True)


def test_existing_outputs_are_replaced_only_with_force_and_only_files(tmp_path):
    existing = tmp_path / "o.npz"
    existing.write_text("x")
    stabilization.check_outputs([existing], [tmp_path / "missing.csv"], force=True)  # a missing input
    with pytest.raises(ValueError) as error:
        stabilization.check_outputs([existing], [], force=False)
    assert str(error.value) == f"{existing} exists; pass --force to replace it, or choose another -o"
    stabilization.check_outputs([existing, tmp_path / "new.npz"], [], force=True)
    (tmp_path / "d.npz").mkdir()
    with pytest.raises(ValueError) as error:
        stabilization.check_outputs([tmp_path / "d.npz"], [], force=True)
    assert str(error.value) == f"{tmp_path / 'd.npz'} exists and is not a file; choose another -o"


def test_a_symbolic_link_is_never_an_output_even_dangling(tmp_path):
    link = tmp_path / "o_pose.csv"
    link.symlink_to(tmp_path / "nowhere")
    with pytest.raises(ValueError) as error:
        stabilization.check_outputs([link], [], force=True)
    assert str(error.value) == (
        f"{link} is a symbolic link; outputs are never written through links, so remove it or "
        "choose another -o"
    )


# ------------------------------------------------------------------ the C3D timeline


def test_the_first_frame_number_comes_from_the_first_time(small_capture):
    source = source_of(timed(small_capture, 2.0 + np.arange(10) / 50.0))
    assert stabilization.frame_timeline(source) == (101, None)
    streamed = stabilization.Source(
        name="s.c3d",
        marker_names=small_capture.marker_names,
        frame_rate=50.0,
        n_frames=10,
        inputs=[],
        start_time=0.5,
    )
    assert stabilization.frame_timeline(streamed) == (26, None)
    one = source_of(timed(small_capture, [3.0]))
    assert stabilization.frame_timeline(one) == (151, None)


@pytest.mark.parametrize("start, first", [(-0.02, 0), (65535 / 50.0, 65536)])
def test_a_first_frame_outside_the_c3d_range_becomes_1_with_a_warning(
    small_capture, start, first, warning_spy
):
    source = source_of(timed(small_capture, start + np.arange(10) / 50.0))
    line = sys._getframe().f_lineno + 1
    assert stabilization.frame_timeline(source) == (1, None)
    assert warning_spy.where(UserWarning) == (__file__, line)
    assert warning_spy.message(UserWarning) == (
        f"take.csv: the first frame is at {start:g} s, which is frame {first} at 50 Hz, outside the C3D "
        "output's first frame numbers (1 to 65535); it starts at frame 1 (the times are in the npz, CSV "
        "and TRC outputs)"
    )
    assert stabilization.frame_timeline(source, warn=False) == (1, None)
    assert len(warning_spy.of(UserWarning)) == 1  # warn=False: no second warning


def test_the_first_frames_1_and_65535_are_kept(small_capture):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for start, first in ((0.0, 1), (65534 / 50.0, 65535)):
            source = source_of(timed(small_capture, start + np.arange(10) / 50.0))
            assert stabilization.frame_timeline(source) == (first, None)


def test_frames_left_out_of_the_timeline_get_their_place_on_the_grid(small_capture):
    time = np.array([0, 1, 2, 5, 6, 7, 8, 9, 10, 12]) / 50.0
    first, positions = stabilization.frame_timeline(source_of(timed(small_capture, time)))
    assert first == 1 and positions.tolist() == [0, 1, 2, 5, 6, 7, 8, 9, 10, 12]
    assert positions.dtype == np.int64


def test_two_frames_with_a_gap_keep_their_places(small_capture):
    first, positions = stabilization.frame_timeline(source_of(timed(small_capture, [0.0, 3 / 50.0])))
    assert first == 1 and positions.tolist() == [0, 3]


def test_two_times_on_one_grid_step_are_off_the_grid(small_capture):
    time = np.arange(10) / 50.0
    time[1] = 1e-6 / 50.0  # within the grid tolerance of frame 0's time
    with pytest.warns(UserWarning, match="not on an even grid of 1/50 s"):
        assert stabilization.frame_timeline(source_of(timed(small_capture, time))) == (1, None)


def test_times_off_the_grid_give_consecutive_c3d_frames_with_a_warning(small_capture):
    time = np.array([0, 1, 2, 3.4, 4, 5, 6, 7, 8, 9]) / 50.0
    with pytest.warns(UserWarning) as caught:
        assert stabilization.frame_timeline(source_of(timed(small_capture, time))) == (1, None)
    assert str(caught[0].message) == (
        "take.csv: its frame times are not on an even grid of 1/50 s, which is all C3D holds; the C3D "
        "output has its frames one after another (the times are in the npz, CSV and TRC outputs)"
    )
    within = np.arange(10) / 50.0
    within[4] += 0.5 * cap.GRID_TOLERANCE / 50.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert stabilization.frame_timeline(source_of(timed(small_capture, within))) == (1, None)


def test_a_timeline_too_sparse_to_pad_gives_consecutive_frames_with_a_warning(small_capture):
    ratio = stabilization.C3D_MAX_GAP_RATIO
    time = np.r_[np.arange(9), 10 * ratio - 1] / 50.0  # spans exactly ratio x 10 frames: padded
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, positions = stabilization.frame_timeline(source_of(timed(small_capture, time)))
    assert positions[-1] == 10 * ratio - 1
    time = np.r_[np.arange(9), 10 * ratio] / 50.0
    with pytest.warns(UserWarning) as caught:
        assert stabilization.frame_timeline(source_of(timed(small_capture, time))) == (1, None)
    assert str(caught[0].message) == (
        f"take.csv: its frames span {10 * ratio + 1:,} frame intervals, more than {ratio} times its 10 "
        "frames, too sparse to pad; the C3D output has its frames one after another (the times are in "
        "the npz, CSV and TRC outputs)"
    )


# ------------------------------------------------------------------ the outputs


@pytest.mark.parametrize(("source", "named"), [("t.csv", "t.csv"), ("", "the capture")])
def test_a_c3d_output_holds_the_absent_frames_as_invalid_ones_with_a_warning(
    small_capture, tmp_path, source, named
):
    """The warning names the capture (a capture without a source name is "the capture")."""
    time = np.array([0, 1, 2, 5, 6, 7, 8, 9, 10, 12]) / 50.0
    capture = timed(small_capture, time, source=source)
    result = stabilization.stabilize(capture)
    with pytest.warns(UserWarning) as caught:
        stabilization.write_stabilized(tmp_path / "o", capture, result, reference_frame=0, options={})
    assert [str(w.message) for w in caught] == [
        f"{named}: 3 frames are absent from its timeline; the C3D output (evenly spaced frames) holds "
        "them as frames of invalid samples"
    ]
    read = wcme.read_capture(tmp_path / "o_stabilized.c3d")
    assert read.n_frames == 13
    assert np.isnan(read.points[[3, 4, 11]]).all()
    np.testing.assert_allclose(
        read.points[[0, 5, 12]], result.compensate(capture.points)[[0, 3, 9]], atol=1e-5
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # without a C3D output, no word about its timeline
        stabilization.write_stabilized(
            tmp_path / "t", capture, result, reference_frame=0, options={}, formats=("trc",)
        )
    trc = wcme.read_capture(tmp_path / "t_stabilized.trc")
    np.testing.assert_allclose(trc.times, time, atol=1e-9)
    rows = (tmp_path / "t_stabilized.trc").read_text().splitlines()[5:]
    assert [int(row.split("\t")[0]) for row in rows] == [1, 2, 3, 6, 7, 8, 9, 10, 11, 13]  # Frame#


def test_without_a_c3d_output_times_off_the_grid_are_not_warned_about(small_capture, tmp_path):
    time = np.array([0, 1, 2, 3.4, 4, 5, 6, 7, 8, 9]) / 50.0
    capture = timed(small_capture, time, source="t.csv")
    result = stabilization.stabilize(capture)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        stabilization.write_stabilized(
            tmp_path / "t", capture, result, reference_frame=0, options={}, formats=("trc", "npz")
        )
    with pytest.warns(UserWarning, match="not on an even grid"):
        stabilization.write_stabilized(tmp_path / "c", capture, result, reference_frame=0, options={})


def test_long_gaps_are_padded_a_chunk_at_a_time(small_capture, tmp_path, monkeypatch):
    monkeypatch.setattr(stabilization, "DEFAULT_CHUNK_FRAMES", 2)
    time = np.array([0, 1, 2, 8, 9, 10, 11, 12, 13, 14]) / 50.0
    capture = timed(small_capture, time)
    result = stabilization.stabilize(capture)
    with pytest.warns(UserWarning):
        stabilization.write_stabilized(
            tmp_path / "o", capture, result, reference_frame=0, options={}, formats=("c3d",)
        )
    read = wcme.read_capture(tmp_path / "o_stabilized.c3d")
    assert read.n_frames == 15 and np.isnan(read.points[3:8]).all() and np.isfinite(read.points[8:]).all()


def test_the_archive_is_stored_uncompressed_with_fixed_dates(small_capture, tmp_path):
    result = stabilization.stabilize(small_capture)
    stabilization.write_stabilized(
        tmp_path / "o", small_capture, result, reference_frame=-1, options={"b": 1, "a": 2}, formats=("npz",)
    )
    with zipfile.ZipFile(tmp_path / "o.npz") as archive:
        members = archive.infolist()
    assert {m.compress_type for m in members} == {zipfile.ZIP_STORED}
    assert {m.date_time for m in members} == {stabilization.NPZ_MEMBER_DATE} == {(1980, 1, 1, 0, 0, 0)}
    assert [m.filename for m in members][:6] == [
        "marker_names.npy", "frame_rate.npy", "reference_frame.npy", "method.npy", "options.npy",
        "summary.npy",
    ]  # fmt: skip
    data = np.load(tmp_path / "o.npz")
    assert int(data["reference_frame"]) == 9 and data["reference_frame"].dtype == np.int64
    assert data["frame_rate"].dtype == np.float64 and str(data["options"]) == '{"a": 2, "b": 1}'
    assert data["status"].dtype == np.dtype(f"<U{max(len(s) for s in wcme.motion.STATUSES)}")
    assert (
        data["rigid_mask"].dtype == bool
        and data["floor_hit"].dtype == bool
        and data["converged"].dtype == bool
    )
    assert str(data["method"]) == "wcme" and os.listdir(tmp_path) == ["o.npz"]


def test_a_full_disk_while_writing_the_archive_leaves_no_partial_file(small_capture, tmp_path, monkeypatch):
    """The archive is the last file finished: a failure there removes its temporary file too."""
    result = stabilization.stabilize(small_capture)
    (tmp_path / "o.npz").write_bytes(b"previous")

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(stabilization.shutil, "copyfileobj", full)
    with pytest.raises(OSError, match="No space left"):
        stabilization.write_stabilized(
            tmp_path / "o", small_capture, result, reference_frame=0, options={}, force=True
        )
    assert os.listdir(tmp_path) == ["o.npz"] and (tmp_path / "o.npz").read_bytes() == b"previous"


def test_written_outputs_are_complete_and_leave_no_temporary_files(small_capture, tmp_path):
    result = stabilization.stabilize(small_capture)
    written = stabilization.write_stabilized(
        tmp_path / "sub" / "o", small_capture, result, reference_frame=0, options={}
    )
    assert written == [tmp_path / "sub" / f"o{s}" for s in stabilization.OUTPUT_SUFFIXES.values()]
    assert sorted(os.listdir(tmp_path / "sub")) == sorted(p.name for p in written)


def test_an_aborted_output_set_leaves_the_previous_files_and_no_temporary_ones(small_capture, tmp_path):
    (tmp_path / "o.npz").write_bytes(b"previous")
    paths = stabilization.output_paths(tmp_path / "o")
    outputs = stabilization.OutputSet(
        paths, source_of(small_capture), reference_frame=0, method="wcme", options={}
    )
    result = stabilization.stabilize(small_capture)
    outputs.write(
        0, small_capture.points[:4], small_capture.times[:4], stabilization.frame_range(result, 0, 4)
    )
    outputs.abort()
    assert os.listdir(tmp_path) == ["o.npz"] and (tmp_path / "o.npz").read_bytes() == b"previous"


def test_an_archive_short_of_frames_is_refused(small_capture, tmp_path):
    paths = stabilization.output_paths(tmp_path / "o", ("npz",))
    outputs = stabilization.OutputSet(
        paths, source_of(small_capture), reference_frame=0, method="wcme", options={}
    )
    result = stabilization.stabilize(small_capture)
    outputs.write(
        0, small_capture.points[:4], small_capture.times[:4], stabilization.frame_range(result, 0, 4)
    )
    with pytest.raises(ValueError, match="^internal: 4 of 10 frames written to time$"):
        outputs.commit()
    assert os.listdir(tmp_path) == []


def test_outputs_written_a_chunk_at_a_time_are_those_written_at_once(small_capture, tmp_path):
    result = stabilization.stabilize(small_capture)
    stabilization.write_stabilized(tmp_path / "whole", small_capture, result, reference_frame=0, options={})
    paths = stabilization.output_paths(tmp_path / "parts")
    outputs = stabilization.OutputSet(
        paths, source_of(small_capture, name=None), reference_frame=0, method="wcme", options={}
    )
    for start in range(0, 10, 3):
        stop = min(start + 3, 10)
        outputs.write(
            start,
            small_capture.points[start:stop],
            small_capture.times[start:stop],
            stabilization.frame_range(result, start, stop),
        )
    outputs.commit()
    whole, parts = np.load(tmp_path / "whole.npz"), np.load(tmp_path / "parts.npz")
    for name in whole.files:
        np.testing.assert_array_equal(whole[name], parts[name], err_msg=name)
    for suffix in ("_pose.csv", "_stabilized.trc"):
        assert (tmp_path / f"parts{suffix}").read_text().replace("parts_", "") == (
            (tmp_path / f"whole{suffix}").read_text().replace("whole_", "")
        )
    c3d_whole = wcme.read_capture(tmp_path / "whole_stabilized.c3d")
    c3d_parts = wcme.read_capture(tmp_path / "parts_stabilized.c3d")
    np.testing.assert_array_equal(c3d_whole.points, c3d_parts.points)


def test_write_stabilized_refuses_existing_outputs_without_force(small_capture, tmp_path):
    result = stabilization.stabilize(small_capture)
    stabilization.write_stabilized(
        tmp_path / "o", small_capture, result, reference_frame=0, options={}, formats=("csv",)
    )
    with pytest.raises(ValueError, match="o_pose.csv exists; pass --force"):
        stabilization.write_stabilized(
            tmp_path / "o", small_capture, result, reference_frame=0, options={}, formats=("csv",)
        )
    stabilization.write_stabilized(
        tmp_path / "o", small_capture, result, reference_frame=0, options={}, formats=("csv",), force=True
    )


def test_the_pose_table_keeps_full_time_precision_and_frame_numbers(small_capture, tmp_path):
    capture = timed(small_capture, 1e9 + np.arange(10) / 50.0)
    result = stabilization.stabilize(capture)
    with pytest.warns(UserWarning):
        stabilization.write_stabilized(
            tmp_path / "o", capture, result, reference_frame=0, options={}, formats=("csv", "c3d")
        )
    import pandas as pd

    table = pd.read_csv(tmp_path / "o_pose.csv")
    assert table["frame"].tolist() == list(range(10))
    np.testing.assert_array_equal(table["time [s]"].to_numpy(), capture.times)
    assert table["status"].tolist() == result.status.tolist()
    assert table["floor hit"].tolist() == result.floor_hit.tolist()
    assert table["converged"].tolist() == result.converged.tolist()


def test_new_outputs_get_the_permissions_the_umask_gives(small_capture, tmp_path):
    result = stabilization.stabilize(small_capture)
    previous = os.umask(0o027)
    try:
        written = stabilization.write_stabilized(
            tmp_path / "o", small_capture, result, reference_frame=0, options={}
        )
        assert os.umask(0o027) == 0o027  # the umask is put back
    finally:
        os.umask(previous)
    assert {os.stat(path).st_mode & 0o777 for path in written} == {0o640}
    assert Path(written[0]).is_file()
