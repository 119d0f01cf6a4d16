"""Rules of the ``wcme`` command line that users and scripts rely on: argument parsing, output
names, batches of captures, --force, exit codes and the one-line messages.

Each test names the rule it pins; it fails when the rule is changed.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import re
import signal
import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

import wcme
from wcme import capture as cap
from wcme import cli, motion, options, stabilization


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def arguments(*extra):
    """The parsed arguments of ``wcme stabilize x.csv -o out`` plus ``extra``."""
    return cli.build_parser().parse_args(["stabilize", "x.csv", "-o", "out", *extra])


# ------------------------------------------------------------------ names of inputs and outputs


def test_an_output_is_named_after_the_capture_file_without_its_suffix(tmp_path):
    assert cli.output_stem(tmp_path / "take.v1.csv") == "take.v1"
    assert cli.output_stem("take") == "take"


def test_a_name_without_wildcards_keeps_its_punctuation_and_letters(tmp_path):
    """Only wildcards (and the separators they leave at the ends) are taken out of a name."""
    assert cli.output_stem(tmp_path / "Take_X_.csv") == "Take_X_"  # no such file, no pattern
    assert cli.output_stem(tmp_path / "take_X*.obj") == "take_X"


def test_a_folder_gives_its_whole_name_even_with_a_dot(tmp_path):
    folder = tmp_path / "meshes.v2"
    folder.mkdir()
    assert cli.output_stem(folder) == "meshes.v2"


def test_a_glob_pattern_gives_its_stem_without_wildcards(tmp_path):
    assert cli.output_stem(tmp_path / "frame_*.obj") == "frame"
    assert cli.output_stem(tmp_path / "frame[0-9]?.obj") == "frame"
    # a pattern that is only wildcards takes its folder's name, or "meshes" without one
    assert cli.output_stem(tmp_path / "talk" / "*.obj") == "talk"
    assert cli.output_stem("*.obj") == "meshes"


def test_an_existing_file_with_brackets_in_its_name_is_not_a_pattern(tmp_path):
    path = tmp_path / "take[1].csv"
    path.write_text("")
    assert cli.output_stem(path) == "take[1]"


def test_a_folder_of_captures_gives_each_capture_file_in_name_order(tmp_path):
    folder = tmp_path / "session"
    folder.mkdir()
    for name in ("b.TRC", "a.csv", "notes.txt", "c.c3d"):
        (folder / name).write_text("")
    (folder / "sub.csv").mkdir()  # a folder named like a capture is not a capture
    assert cli.expand_inputs([str(folder), "x.ma"]) == [
        str(folder / "a.csv"),
        str(folder / "b.TRC"),
        str(folder / "c.c3d"),
        "x.ma",
    ]


def test_a_folder_without_capture_files_is_one_mesh_sequence(tmp_path):
    folder = tmp_path / "meshes"
    folder.mkdir()
    (folder / "frame_0.obj").write_text("")
    assert cli.expand_inputs([str(folder)]) == [str(folder)]


# ------------------------------------------------------------------ argument values


def test_min_rigid_is_a_count_or_a_fraction():
    assert cli._min_rigid("5") == 5 and isinstance(cli._min_rigid("5"), int)
    assert cli._min_rigid("0.25") == 0.25 and isinstance(cli._min_rigid("0.25"), float)
    with pytest.raises(argparse.ArgumentTypeError) as error:
        cli._min_rigid("many")
    assert str(error.value) == "'many' is neither a count (e.g. 5) nor a fraction (e.g. 0.1)"


def test_predefined_markers_are_comma_separated_names_each_given_once():
    assert cli._marker_list(" a, b ,,c ") == ["a", "b", "c"]
    with pytest.raises(argparse.ArgumentTypeError) as error:
        cli._marker_list("b,a,b,a,c")
    assert str(error.value) == "a, b given more than once; name each marker of the rigid set once"
    with pytest.raises(argparse.ArgumentTypeError) as error:
        cli._marker_list("a, b,")
    assert str(error.value) == "2 marker(s) given; a rigid fit needs at least 3, comma separated"


def test_formats_are_case_insensitive_known_keys_given_once_in_order():
    assert cli._formats(" CSV,npz,csv, ") == ["csv", "npz"]
    for text in ("npz,pdf", " , "):
        with pytest.raises(argparse.ArgumentTypeError) as error:
            cli._formats(text)
        assert str(error.value) == f"{text!r}: choose from npz,csv,c3d,trc"


def test_the_documented_defaults():
    parsed = arguments()
    assert parsed.formats == ["npz", "csv", "c3d", "trc"]
    assert parsed.on_bad_frame == "skip" and parsed.reference_frame == 0
    assert parsed.power == wcme.options.DEFAULT_POWER and parsed.min_rigid == wcme.options.DEFAULT_MIN_RIGID
    assert parsed.max_iterations == wcme.options.DEFAULT_MAX_ITERATIONS
    assert parsed.tol == wcme.options.DEFAULT_TOL
    assert parsed.acceleration == wcme.options.DEFAULT_ACCELERATION
    assert parsed.chunk_frames == stabilization.DEFAULT_CHUNK_FRAMES and parsed.jobs == 1
    assert parsed.units is None and parsed.frame_rate is None and parsed.scheduler is None
    assert parsed.predefined is None
    assert not (parsed.force or parsed.sequence or parsed.quiet)
    assert parsed.run is cli._run_stabilize
    assert cli.ON_BAD_FRAME == ("skip", "fail") and cli.CLUSTER_CONNECT_SECONDS == 30


def test_each_option_is_parsed_into_its_value():
    parsed = arguments(
        "--force", "--formats", "npz", "--on-bad-frame", "fail", "--reference-frame", "-1",
        "--power", "4", "--min-rigid", "0.2", "--predefined", "a,b,c", "--sequence",
        "--acceleration", "anderson", "--max-iterations", "7", "--tol", "1e-6", "--units", "mm",
        "--frame-rate", "60", "--chunk-frames", "9", "--jobs", "3", "-q",
    )  # fmt: skip
    assert parsed.force and parsed.sequence and parsed.quiet
    assert parsed.formats == ["npz"] and parsed.on_bad_frame == "fail" and parsed.reference_frame == -1
    assert parsed.power == 4.0 and parsed.min_rigid == 0.2 and parsed.predefined == ["a", "b", "c"]
    assert parsed.acceleration == "anderson" and parsed.max_iterations == 7 and parsed.tol == 1e-6
    assert parsed.units == "mm" and parsed.frame_rate == 60.0 and parsed.chunk_frames == 9
    assert parsed.jobs == 3 and parsed.capture == ["x.csv"] and parsed.output == "out"
    info = cli.build_parser().parse_args(["info", "a.trc", "--units", "cm", "--frame-rate", "30"])
    assert (info.capture, info.units, info.frame_rate, info.run) == ("a.trc", "cm", 30.0, cli._run_info)


def test_the_help_documents_every_option_and_the_exit_statuses(capsys):
    code, out, _ = run(["stabilize", "--help"], capsys)
    assert code == 0
    text = " ".join(out.split())
    for phrase in (
        "usage: wcme stabilize",
        "Read captures, estimate the head pose",
        "Captures: Maya ASCII (.ma, animCurveTL marker curves), C3D (streamed a chunk at a time)",
        "give one output set each in the folder -o.",
        "frame status: ok, floor hit",
        "Frames that are too few points, degenerate or a scale mismatch get no pose (NaN).",
        "An input of the run is never an output, even with --force.",
        "the time column wins.",
        "exit status: 0 done, 1 bad input, a capture failed, or no frame besides the reference got",
        "130 interrupted (Ctrl-C), 128+N ended by signal N (SIGTERM, SIGHUP)",
        "capture file, a folder of capture files, or a folder / glob pattern of mesh files",
        "output path: writes OUT.npz, OUT_pose.csv, OUT_stabilized.c3d and OUT_stabilized.trc",
        "replace existing output files (never an input)",
        "output files to write (default npz,csv,c3d,trc)",
        "skip: frames that cannot be fitted get a NaN pose and are counted (default); fail: stop",
        "frame the head motion is measured against (default 0; negative counts from the end)",
        f"exponent of the cos^P weight function (default {options.DEFAULT_POWER:g}, the paper's)",
        "floor on the rigid set: a count (>= 3) or a fraction of the markers "
        f"(default {options.DEFAULT_MIN_RIGID:g})",
        "fit by least squares on these markers (at least 3, each once) instead of WCME",
        "choose the rigid markers from the whole sequence",
        f"refuses captures of more than {stabilization.SEQUENCE_MAX_SAMPLES:,} markers x frames",
        "none: the paper's plain weight loop (default); anderson:",
        "frames of real marker clips",
        f"cap on WCME iterations per frame (default {options.DEFAULT_MAX_ITERATIONS})",
        f"stopping tolerance, relative to the size of the reference (default {options.DEFAULT_TOL:g})",
        "length unit of the capture, overriding the file's: micrometer,",
        "frame rate for captures that do not declare one (meshes, CSV)",
        f"frames read and estimated per step (default {stabilization.DEFAULT_CHUNK_FRAMES}); "
        "bounds the memory",
        "stabilize N at a time in local processes (default 1: one after the other)",
        "on the Dask distributed scheduler at ADDRESS",
        "no progress bar or summary",
        "F[,F...]",
        "MARKER[,MARKER...]",
        "is not ok or floor hit, writing nothing",
        "-o OUT, --output OUT",
        "[--reference-frame F]",
        "[--power P]",
        "[--min-rigid M]",
        "CAPTURE [CAPTURE ...]",
    ):  # each a whole run of words: not inside a longer word
        assert re.search(rf"(?<!\w){re.escape(phrase)}(?!\w)", text), phrase
    for line in stabilization.OUTPUT_FORMAT.splitlines():  # the format table keeps its layout
        assert line in out.splitlines(), line
    code, out, _ = run(["--help"], capsys)
    words = " ".join(out.split())
    for phrase in (
        "Weight Compensated Motion Estimation (WCME) for facial captures.",
        "remove the rigid head motion from captures",
        "usage: wcme [-h] [--version] COMMAND",
    ):
        assert code == 0 and re.search(rf"(?<!\w){re.escape(phrase)}(?!\w)", words), phrase
    assert "describe a capture (frames, markers, frame rate)" in out
    code, out, _ = run(["info", "--help"], capsys)
    assert code == 0 and "Read a capture and print what it holds." in out
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.strip() == f"wcme {wcme.__version__}"


def test_units_are_listed_from_the_smallest_scale_up(capsys):
    """--units lists every unit in order of its size in metres (ties alphabetically)."""
    units = cap.LENGTH_UNITS
    listed = sorted(set(units), key=lambda unit: (units[unit], unit))
    code, out, _ = run(["stabilize", "--help"], capsys)
    assert ", ".join(listed) in " ".join(out.split())


def test_a_command_is_required(capsys):
    code, _, err = run([], capsys)
    assert code == 2 and "COMMAND" in err


# ------------------------------------------------------------------ option checks


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--power", "0"], "--power 0.0 must be"),
        (["--tol", "-1"], "--tol -1.0 must be"),
        (["--max-iterations", "0"], "--max-iterations 0 must be"),
        (["--min-rigid", "0"], "--min-rigid=0 must be a positive count"),
        (["--units", "furlong"], "--units: "),
        (["--chunk-frames", "0"], "--chunk-frames 0 must be at least 1"),
        (["--jobs", "0"], "--jobs 0 must be at least 1 (the number of processes)"),
    ],
)
def test_a_bad_option_is_refused_before_any_input_is_read(extra, message):
    with pytest.raises(ValueError) as error:
        cli._check_options(arguments(*extra))
    assert str(error.value).startswith(message), str(error.value)


def test_an_option_s_message_names_the_option_as_typed_and_keeps_the_rest():
    """Only the option's own name is respelled (tol= -> --tol); the '>=' of the reason stays."""
    with pytest.raises(ValueError) as error:
        cli._check_options(arguments("--tol", "-1"))
    assert str(error.value) == (
        f"--tol -1.0 must be a finite number >= 0 (relative to the size of the reference; default "
        f"{options.DEFAULT_TOL:g})"
    )


def test_one_chunk_frame_and_one_job_are_allowed():
    cli._check_options(arguments("--chunk-frames", "1", "--jobs", "1", "--units", "mm"))


def test_a_wild_reference_sample_is_warned_about_naming_the_capture(small_capture, tmp_path, capsys):
    points = small_capture.points.copy()
    points[0, 5] = [1e3, 0.0, 0.0]
    source = cap.write_csv(
        tmp_path / "take.csv",
        wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0),
    )
    with pytest.warns(UserWarning) as caught:
        code, _, err = run(["stabilize", source, "-o", tmp_path / "o", "-q", "--formats", "npz"], capsys)
    assert code == 0, err
    assert str(caught[0].message).startswith(
        "take.csv: marker(s) m5 of the reference frame lie more than 10 times"
    )
    assert not np.load(tmp_path / "o.npz")["rigid_mask"][:, 5].any()


def test_bad_units_name_the_option_and_the_unit(small_capture, tmp_path, capsys):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "o", "--units", "furlong", "-q"], capsys)
    assert code == 1 and err.startswith("wcme stabilize: error: --units: ") and "furlong" in err
    assert not list(tmp_path.glob("o*"))


# ------------------------------------------------------------------ one capture


def test_outputs_go_into_a_folder_given_with_a_slash_or_existing(small_capture, tmp_path, capsys):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(["stabilize", source, "-o", f"{tmp_path / 'new'}{os.sep}", "-q"], capsys)
    assert code == 0, err
    assert (tmp_path / "new" / "take.npz").is_file()
    (tmp_path / "there").mkdir()
    code, _, err = run(["stabilize", source, "-o", tmp_path / "there", "-q", "--formats", "csv"], capsys)
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "there").iterdir()) == ["take_pose.csv"]


def test_an_output_ending_in_a_forward_slash_is_a_folder_where_the_separator_is_a_backslash(
    small_capture, tmp_path, capsys, monkeypatch
):
    """``-o OUT/`` names a folder on every system, also where os.sep is a backslash (Windows)."""
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    monkeypatch.setattr(os, "sep", "\\")
    code, _, err = run(["stabilize", source, "-o", f"{tmp_path / 'new'}/", "-q", "--formats", "csv"], capsys)
    monkeypatch.undo()
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == ["take_pose.csv"]


def test_the_summary_line_counts_statuses_markers_used_and_floor_hits(small_capture, tmp_path, capsys):
    points = small_capture.points.copy()
    points[4] = np.nan
    damaged = wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0)
    source = cap.write_csv(tmp_path / "take.csv", damaged)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "o", "--formats", "npz,csv"], capsys)
    assert code == 0, err
    archive = np.load(tmp_path / "o.npz")
    summary = json.loads(str(archive["summary"]))
    used = archive["rigid_mask"].sum(axis=1)[archive["status"] != "too few points"]
    median = int(np.sort(used)[(len(used) - 1) // 2])  # the lower median: half the frames use at most it
    counts = ", ".join(f"{name} {count}" for name, count in summary.items())
    lines = err.splitlines()
    assert lines[0] == (
        "wcme stabilize: warning: take.csv: 1 of 10 frames too few points "
        "(see the status column; frames without a pose have NaN)"
    )
    assert lines[1] == (
        f"take.csv: 10 frames ({counts}); markers used per frame {used.min()}-{used.max()} "
        f"(median {median}), floor hits {summary.get('floor hit', 0)}; wrote {tmp_path / 'o.npz'}, "
        f"{tmp_path / 'o_pose.csv'}"
    )
    assert len(lines) == 2


def test_the_median_of_markers_used_is_the_middle_frames_count():
    """The markers-used median is the count below which half the frames fall (ties: the lower)."""
    outcome = cli.Outcome(name="t", n_frames=4, summary={"ok": 4}, written=[Path("o.npz")])
    outcome.used = (3, 5, 9)
    assert "markers used per frame 3-9 (median 5), floor hits 0" in cli._describe(outcome)


def test_the_summary_line_leaves_out_markers_used_when_no_frame_was_fitted():
    outcome = cli.Outcome(name="t.csv", n_frames=2, summary={"too few points": 2}, written=[Path("o.npz")])
    assert cli._describe(outcome) == "t.csv: 2 frames (too few points 2), floor hits 0; wrote o.npz"


def test_markers_used_per_frame_from_a_run(small_capture, tmp_path, capsys):
    """min, median and max of the rigid-set sizes over the frames that got a pose."""
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    parsed = cli.build_parser().parse_args(
        ["stabilize", str(source), "-o", str(tmp_path / "o"), "-q", "--predefined", "m3,m4,m5,m6"]
    )
    outcome = cli.stabilize_one(source, tmp_path / "o", parsed)
    assert outcome.used == (4, 4, 4) and outcome.posed == 9 and outcome.n_frames == 10
    parsed = cli.build_parser().parse_args(
        ["stabilize", str(source), "-o", str(tmp_path / "w"), "-q", "--min-rigid", "5", "--chunk-frames", "3"]
    )
    outcome = cli.stabilize_one(source, tmp_path / "w", parsed)
    used = np.load(tmp_path / "w.npz")["rigid_mask"].sum(axis=1)
    counts = np.bincount(used)
    median = int(np.searchsorted(np.cumsum(counts), counts.sum() / 2))
    assert outcome.used == (int(used.min()), median, int(used.max()))
    assert outcome.posed == 9 and outcome.summary == json.loads(str(np.load(tmp_path / "w.npz")["summary"]))


def test_the_median_of_markers_used_is_the_lower_middle_of_the_fitted_frames(small_capture, tmp_path):
    """Fitted on all 12 markers where visible: 4 frames use 12, 4 use 3 and 2 use 4 -> (3, 4, 12)."""
    points = small_capture.points.copy()
    points[4:8, 3:] = np.nan
    points[8:, 4:] = np.nan
    source = cap.write_csv(
        tmp_path / "take.csv",
        wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0),
    )
    every = ",".join(small_capture.marker_names)
    parsed = cli.build_parser().parse_args(
        ["stabilize", str(source), "-o", str(tmp_path / "o"), "-q", "--predefined", every, "--formats", "npz"]
    )
    outcome = cli.stabilize_one(source, tmp_path / "o", parsed)
    assert outcome.used == (3, 4, 12) and outcome.posed == 9


def test_the_reference_frame_is_not_counted_as_posed(small_capture, tmp_path):
    """Only frames besides the reference count as posed, wherever the reference is."""
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    for frame, chunk in ((7, "3"), (6, "3"), (-1, "4"), (0, "20")):
        parsed = cli.build_parser().parse_args(
            ["stabilize", str(source), "-o", str(tmp_path / f"r{frame}"), "-q",
             "--reference-frame", str(frame), "--chunk-frames", chunk]
        )  # fmt: skip
        assert cli.stabilize_one(source, tmp_path / f"r{frame}", parsed).posed == 9


def test_a_capture_with_only_the_reference_posed_fails_after_writing(small_capture, tmp_path, capsys):
    points = small_capture.points.copy()
    points[1:, 2:] = np.nan  # only the reference frame has 3 markers or more
    damaged = wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0)
    source = cap.write_csv(tmp_path / "take.csv", damaged)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "o", "-q", "--formats", "npz,csv"], capsys)
    assert code == 1
    assert err.splitlines()[-1] == (
        "wcme stabilize: error: take.csv: no frame besides the reference got a pose "
        f"(ok 1, too few points 9); the outputs were written ({tmp_path / 'o.npz'}, "
        f"{tmp_path / 'o_pose.csv'}), but check --predefined, --min-rigid and the markers' visibility"
    )
    assert (tmp_path / "o.npz").is_file() and (tmp_path / "o_pose.csv").is_file()


def test_a_single_frame_capture_needs_no_other_posed_frame():
    cli.check_posed(cli.Outcome(name="one", n_frames=1, posed=0))
    cli.check_posed(cli.Outcome(name="two", n_frames=2, posed=1))
    with pytest.raises(
        ValueError,
        match=r"^two: no frame besides the reference got a pose \(\); the outputs were written \(\)",
    ):
        cli.check_posed(cli.Outcome(name="two", n_frames=2, posed=0))


def test_a_capture_without_frames_is_refused(tmp_path, capsys):
    (tmp_path / "empty.csv").write_text("m0_x,m0_y,m0_z,m1_x,m1_y,m1_z,m2_x,m2_y,m2_z\n")
    code, _, err = run(["stabilize", tmp_path / "empty.csv", "-o", tmp_path / "o", "-q"], capsys)
    assert code == 1 and err.count("\n") == 1
    assert not list(tmp_path.glob("o*"))


def test_no_frames_is_said_so(small_capture, tmp_path, monkeypatch):
    empty = stabilization.Source(name="nothing.csv", marker_names=["a", "b", "c"], frame_rate=1.0,
                                 n_frames=0, inputs=[])  # fmt: skip
    monkeypatch.setattr(cli, "open_source", lambda *a, **k: empty)
    with pytest.raises(ValueError, match="^nothing.csv holds no frames$"):
        cli.stabilize_one("nothing.csv", tmp_path / "o", arguments())


def test_unknown_predefined_markers_are_named_with_the_capture_s_first_markers(
    small_capture, tmp_path, capsys
):
    many = wcme.Capture(
        points=np.concatenate([small_capture.points, small_capture.points + 0.5], axis=1),
        marker_names=[f"m{i}" for i in range(24)],
        frame_rate=50.0,
    )
    source = cap.write_csv(tmp_path / "take.csv", many)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "o", "--predefined", "m1,X,Y"], capsys)
    shown = ", ".join(f"m{i}" for i in range(12))
    assert code == 1 and err == f"wcme stabilize: error: marker(s) X, Y not in take.csv; it has {shown} ...\n"
    source = cap.write_csv(tmp_path / "few.csv", small_capture)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "o", "--predefined", "m1,X,m2"], capsys)
    assert code == 1 and err == f"wcme stabilize: error: marker(s) X not in few.csv; it has {shown}\n"


def test_thirteen_markers_are_shown_as_twelve_and_more(small_capture, tmp_path, capsys):
    more = wcme.Capture(
        points=np.concatenate([small_capture.points, small_capture.points[:, :1] + 0.5], axis=1),
        marker_names=[f"m{i}" for i in range(13)],
        frame_rate=50.0,
    )
    source = cap.write_csv(tmp_path / "take.csv", more)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "o", "--predefined", "m1,X,m2"], capsys)
    shown = ", ".join(f"m{i}" for i in range(12))
    assert code == 1 and err == f"wcme stabilize: error: marker(s) X not in take.csv; it has {shown} ...\n"


def test_a_min_rigid_above_the_markers_is_refused_with_predefined_markers_too(
    small_capture, tmp_path, capsys
):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(
        ["stabilize", source, "-o", tmp_path / "o", "--min-rigid", "13", "--predefined", "m1,m2,m3"], capsys
    )
    assert code == 1 and "min_rigid=13 is more than the 12 points" in err
    assert not list(tmp_path.glob("o*"))


def test_the_archive_records_the_predefined_markers(small_capture, tmp_path, capsys):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(
        ["stabilize", source, "-o", tmp_path / "p", "-q", "--formats", "npz", "--predefined", "m9,m4,m6"],
        capsys,
    )
    assert code == 0, err
    assert json.loads(str(np.load(tmp_path / "p.npz")["options"]))["predefined"] == ["m9", "m4", "m6"]


def test_predefined_markers_are_fitted_in_the_order_given(small_capture, tmp_path, capsys):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "p", "-q", "--predefined", "m9,m4,m6"], capsys)
    assert code == 0, err
    archive = np.load(tmp_path / "p.npz")
    assert (np.flatnonzero(archive["rigid_mask"][3]) == [4, 6, 9]).all()
    assert str(archive["method"]) == "predefined"


def test_the_archive_records_every_option_of_the_run(small_capture, tmp_path, capsys):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(
        ["stabilize", source, "-o", tmp_path / "o", "-q", "--formats", "npz", "--reference-frame", "-2",
         "--power", "3", "--min-rigid", "4", "--max-iterations", "30", "--tol", "1e-6", "--units", "m",
         "--frame-rate", "50", "--acceleration", "anderson"],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    archive = np.load(tmp_path / "o.npz")
    assert json.loads(str(archive["options"])) == dict(
        capture="take.csv", reference_frame=-2, power=3.0, min_rigid=4, predefined=None,
        max_iterations=30, tol=1e-6, units="m", frame_rate=50.0, on_bad_frame="skip", sequence=False,
        acceleration="anderson",
    )  # fmt: skip
    assert int(archive["reference_frame"]) == 8 and str(archive["method"]) == "wcme"


def test_the_sequence_method_is_recorded_and_refuses_oversized_captures(
    small_capture, tmp_path, capsys, monkeypatch
):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(
        ["stabilize", source, "-o", tmp_path / "s", "-q", "--sequence", "--chunk-frames", "4"], capsys
    )
    assert code == 0, err
    archive = np.load(tmp_path / "s.npz")
    assert str(archive["method"]) == "wcme_sequence" and json.loads(str(archive["options"]))["sequence"]
    whole = wcme.estimate_sequence(small_capture.points[0], wcme.read_capture(source).points)
    np.testing.assert_allclose(archive["pose_rotation"], whole.pose()[0], atol=1e-9)
    monkeypatch.setattr(cli, "check_sequence_size", stabilization.check_sequence_size)
    monkeypatch.setattr(stabilization, "SEQUENCE_MAX_SAMPLES", 119)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "big", "-q", "--sequence"], capsys)
    assert code == 1 and "--sequence holds the whole capture in memory and 10 frames x 12 markers" in err
    assert not list(tmp_path.glob("big*"))


def test_the_fit_options_reach_the_estimate(small_capture, tmp_path, capsys, monkeypatch):
    seen = {}
    real = cli.estimate_chunk

    def spy(reference, points, **keywords):
        seen.update(keywords)
        seen["reference"] = reference
        return real(reference, points, **keywords)

    monkeypatch.setattr(cli, "estimate_chunk", spy)
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(
        ["stabilize", source, "-o", tmp_path / "o", "-q", "--power", "3", "--min-rigid", "4",
         "--max-iterations", "30", "--tol", "1e-6", "--acceleration", "anderson", "--reference-frame", "2"],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    assert seen["options"] == wcme.options.check_options(
        power=3.0, min_rigid=4, max_iterations=30, tol=1e-6, acceleration="anderson"
    )
    assert seen["predefined_indices"] is None
    np.testing.assert_array_equal(seen["reference"], wcme.read_capture(source).points[2])


def test_on_bad_frame_fail_names_the_first_bad_frame_of_the_whole_capture(small_capture, tmp_path, capsys):
    points = small_capture.points.copy()
    points[[7, 8], 2:] = np.nan
    damaged = wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0)
    source = cap.write_csv(tmp_path / "take.csv", damaged)
    code, _, err = run(
        ["stabilize", source, "-o", tmp_path / "f", "-q", "--on-bad-frame", "fail", "--chunk-frames", "3"],
        capsys,
    )
    assert code == 1
    assert err == (
        "wcme stabilize: error: take.csv: frame 7 is 'too few points' and --on-bad-frame fail stops "
        "there; nothing was written (use --on-bad-frame skip to give such frames a NaN pose)\n"
    )
    assert not list(tmp_path.glob("f*"))
    good = cap.write_csv(tmp_path / "good.csv", small_capture)
    code, _, err = run(["stabilize", good, "-o", tmp_path / "g", "-q", "--on-bad-frame", "fail"], capsys)
    assert code == 0, err


def test_units_and_frame_rate_reach_the_reader(small_capture, tmp_path, capsys):
    npy = tmp_path / "take.npy"
    np.save(npy, small_capture.points * 1000)
    code, _, err = run(["stabilize", npy, "-o", tmp_path / "n", "-q", "--formats", "npz", "--units", "mm",
                        "--frame-rate", "20"], capsys)  # fmt: skip
    assert code == 0, err
    archive = np.load(tmp_path / "n.npz")
    assert float(archive["frame_rate"]) == 20.0
    np.testing.assert_allclose(archive["time"], np.arange(10) / 20.0)
    np.testing.assert_allclose(archive["stabilized_points"][0], small_capture.points[0], atol=1e-9)


def test_the_progress_bar_of_one_capture_is_on_the_current_line(small_capture, tmp_path, capsys):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "b", "--chunk-frames", "3"], capsys)
    assert code == 0 and "/10 [" in err
    assert "\x1b[A" not in err and not err.startswith("\n")  # no cursor moves to another line


def test_a_progress_bar_only_for_captures_longer_than_a_chunk(small_capture, tmp_path, capsys):
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "a", "--chunk-frames", "10"], capsys)
    assert code == 0 and "frame/s" not in err and "/10 [" not in err
    code, _, err = run(["stabilize", source, "-o", tmp_path / "b", "--chunk-frames", "9"], capsys)
    assert code == 0 and "/10 [" in err and "\rtake.csv:" in err
    code, _, err = run(["stabilize", source, "-o", tmp_path / "c", "--chunk-frames", "9", "-q"], capsys)
    assert code == 0 and err == ""


def test_a_write_error_without_a_file_name_names_the_outputs(tmp_path):
    paths = {"npz": tmp_path / "o.npz", "csv": tmp_path / "o_pose.csv"}
    with pytest.raises(OSError) as error, cli._naming_outputs(paths):
        raise OSError(errno.ENOSPC, "No space left on device")
    assert error.value.errno == errno.ENOSPC
    assert str(error.value) == (
        f"[Errno {errno.ENOSPC}] No space left on device while writing {paths['npz']}, {paths['csv']}"
    )
    with pytest.raises(OSError) as error, cli._naming_outputs(paths):
        raise OSError(errno.ENOSPC, "")
    assert error.value.strerror == f"[Errno {errno.ENOSPC}]  while writing {paths['npz']}, {paths['csv']}"
    named = OSError(errno.EACCES, "Permission denied", "/x/y")
    with pytest.raises(OSError) as error, cli._naming_outputs(paths):
        raise named
    assert error.value is named
    bare = OSError("no errno")
    with pytest.raises(OSError) as error, cli._naming_outputs(paths):
        raise bare
    assert error.value is bare


def test_a_full_disk_while_writing_names_the_outputs_and_leaves_nothing(
    small_capture, tmp_path, capsys, monkeypatch
):
    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(stabilization.OutputSet, "write", full)
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    (tmp_path / "out").mkdir()
    code, _, err = run(["stabilize", source, "-o", tmp_path / "out" / "t", "-q", "--formats", "npz,trc",
                        "--chunk-frames", "4"], capsys)  # fmt: skip
    assert code == 1
    assert err == (
        f"wcme stabilize: error: [Errno {errno.ENOSPC}] No space left on device while writing "
        f"{tmp_path / 'out' / 't.npz'}, {tmp_path / 'out' / 't_stabilized.trc'}\n"
    )
    assert list((tmp_path / "out").iterdir()) == []


@pytest.mark.parametrize("fail_at", [0, 1, 2])
def test_a_failure_on_any_chunk_or_the_commit_names_the_outputs(
    small_capture, tmp_path, capsys, monkeypatch, fail_at
):
    """The first chunk's write, the last chunk's write, or the commit: the same one-line error."""
    calls = [0]
    write, commit = stabilization.OutputSet.write, stabilization.OutputSet.commit

    def counted(method):
        def wrapper(self, *args):
            calls[0] += 1
            if calls[0] == fail_at + 1:  # the chunks are calls 1 and 2, the commit 3
                raise OSError(errno.ENOSPC, "No space left on device")
            return method(self, *args)

        return wrapper

    monkeypatch.setattr(stabilization.OutputSet, "write", counted(write))
    monkeypatch.setattr(stabilization.OutputSet, "commit", counted(commit))
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "t", "-q", "--formats", "npz",
                        "--chunk-frames", "5"], capsys)  # fmt: skip
    assert code == 1
    assert err == (
        f"wcme stabilize: error: [Errno {errno.ENOSPC}] No space left on device while writing "
        f"{tmp_path / 't.npz'}\n"
    )
    assert not list(tmp_path.glob("t.*")) and not list(tmp_path.glob(".t*"))


# ------------------------------------------------------------------ batches


def _session(tmp_path, small_capture, names=("a.csv", "b.trc")):
    folder = tmp_path / "session"
    folder.mkdir()
    for name in names:
        if name.endswith(".csv"):
            cap.write_csv(folder / name, small_capture)
        elif name.endswith(".trc"):
            cap.write_trc(folder / name, small_capture)
        else:
            (folder / name).write_text("not a capture\n")
    return folder


def test_a_batch_into_a_file_is_refused(small_capture, tmp_path, capsys):
    folder = _session(tmp_path, small_capture)
    (tmp_path / "out").write_text("a file")
    code, _, err = run(["stabilize", folder, "-o", tmp_path / "out", "-q"], capsys)
    assert code == 1
    assert (
        err == f"wcme stabilize: error: -o {tmp_path / 'out'} must be a folder when stabilizing 2 captures\n"
    )


def test_captures_that_would_share_output_names_are_refused(small_capture, tmp_path, capsys):
    folder = _session(tmp_path, small_capture, ("a.csv", "b.csv", "a.trc", "b.trc", "c.csv"))
    code, _, err = run(["stabilize", folder, "-o", tmp_path / "out", "-q"], capsys)
    assert code == 1
    assert err == (
        f"wcme stabilize: error: captures a, b would share output names in {tmp_path / 'out'}; "
        "stabilize them into different folders\n"
    )
    assert not (tmp_path / "out").exists()


def test_a_batch_reports_each_capture_in_order_and_a_table(small_capture, tmp_path, capsys):
    points = small_capture.points.copy()
    points[3, 2:] = np.nan
    folder = _session(tmp_path, small_capture, ("a.csv", "c.csv"))
    cap.write_csv(
        folder / "b.csv",
        wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0),
    )
    (folder / "d.csv").write_text("not,a,capture\n1,2\n")
    code, _, err = run(["stabilize", folder, "-o", tmp_path / "out", "-q", "--formats", "npz"], capsys)
    assert code == 1
    lines = err.splitlines()
    assert lines[0] == (
        "wcme stabilize: warning: b.csv: 1 of 10 frames too few points "
        "(see the status column; frames without a pose have NaN)"
    )
    assert lines[1].startswith(f"wcme stabilize: error: {folder / 'd.csv'}") or lines[1].startswith(
        "wcme stabilize: error: "
    )
    header = "  ".join(["capture", "frames", *motion.STATUSES, "result"])
    widths = [max(len(c), 5) for c in ["capture", "frames", *motion.STATUSES]]
    assert lines[2].split() == header.split()
    rows = {line.split()[0]: line for line in lines[3:]}
    assert len(lines) == 7 and list(rows) == ["a.csv", "b.csv", "c.csv", "d.csv"]
    a_summary = json.loads(str(np.load(tmp_path / "out" / "a.npz")["summary"]))
    assert rows["a.csv"].split() == [
        "a.csv",
        "10",
        *(str(a_summary.get(s, 0)) for s in motion.STATUSES),
        "done",
    ]
    b_summary = json.loads(str(np.load(tmp_path / "out" / "b.npz")["summary"]))
    assert b_summary["too few points"] == 1
    b_counts = [str(b_summary.get(s, 0)) for s in motion.STATUSES]
    assert rows["b.csv"].split() == ["b.csv", "10", *b_counts, "done"]
    assert rows["d.csv"].split()[: 2 + len(motion.STATUSES)] == ["d.csv", "-"] + ["-"] * len(motion.STATUSES)
    assert rows["d.csv"].endswith(lines[1].removeprefix("wcme stabilize: error: "))
    assert "FAILED: " in rows["d.csv"]
    # columns line up: every row is as wide as the header up to the result column
    assert len(widths) == len(motion.STATUSES) + 2
    result_at = lines[2].index("result")
    assert all(line[result_at - 2 : result_at] == "  " and line[result_at] != " " for line in lines[3:])
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.npz", "b.npz", "c.npz"]


def test_a_batch_of_good_captures_exits_0_with_the_table_only(small_capture, tmp_path, capsys):
    folder = _session(tmp_path, small_capture)
    code, out, err = run(["stabilize", folder, "-o", tmp_path / "out", "--formats", "npz"], capsys)
    assert code == 0 and out == ""
    assert err.splitlines()[0].startswith("capture  frames  ok")
    assert len(err.splitlines()) == 3


def test_the_table_is_padded_to_the_longest_entry():
    """Each column is as wide as its longest entry or header, two spaces apart; result last."""
    outcomes = [
        cli.Outcome(name="a_long_capture_name.csv", n_frames=12345, summary={"ok": 12345}),
        cli.Outcome(name="b.csv", error="b.csv: broken"),
    ]
    lines = cli._summary_table(outcomes).splitlines()
    columns = ["capture", "frames", *motion.STATUSES]
    widths = [len("a_long_capture_name.csv"), 6, 5] + [len(name) for name in motion.STATUSES[1:]]
    assert lines[0] == "  ".join(c.ljust(w) for c, w in zip(columns, widths)) + "  result"
    cells = ["a_long_capture_name.csv", "12345", "12345"] + ["0"] * (len(columns) - 3)
    assert lines[1] == "  ".join(c.ljust(w) for c, w in zip(cells, widths)) + "  done"
    cells = ["b.csv"] + ["-"] * (len(columns) - 1)
    assert lines[2] == "  ".join(c.ljust(w) for c, w in zip(cells, widths)) + "  FAILED: b.csv: broken"
    assert len(lines) == 3


def test_an_input_of_any_capture_of_a_batch_is_never_an_output(small_capture, tmp_path, capsys):
    """b's outputs would replace a capture of the same run, a_pose.csv: refused even with --force."""
    folder = tmp_path / "session"
    folder.mkdir()
    cap.write_csv(folder / "a_pose.csv", small_capture)
    cap.write_csv(folder / "a.csv", small_capture)
    before = (folder / "a_pose.csv").read_bytes()
    code, _, err = run(
        ["stabilize", folder / "a.csv", folder / "a_pose.csv", "-o", folder, "-q", "--force"], capsys
    )
    assert code == 1 and "a_pose.csv is an input of this run" in err
    assert (folder / "a_pose.csv").read_bytes() == before


def test_existing_outputs_need_force_in_a_batch_too(small_capture, tmp_path, capsys):
    folder = _session(tmp_path, small_capture)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "a.npz").write_bytes(b"precious")
    code, _, err = run(["stabilize", folder, "-o", tmp_path / "out", "-q", "--formats", "npz"], capsys)
    assert code == 1 and f"{tmp_path / 'out' / 'a.npz'} exists; pass --force" in err
    assert (tmp_path / "out" / "a.npz").read_bytes() == b"precious"
    assert (tmp_path / "out" / "b.npz").is_file()
    code, _, err = run(
        ["stabilize", folder, "-o", tmp_path / "out", "-q", "--formats", "npz", "--force"], capsys
    )
    assert code == 0, err
    assert "stabilized_points" in np.load(tmp_path / "out" / "a.npz").files


def test_a_failed_capture_s_reason_is_one_line_and_names_unexpected_errors(tmp_path, monkeypatch):
    parsed = arguments()

    def bad(reason):
        def stabilize_one(spec, target, arguments, progress=True):
            assert progress is False
            raise reason

        return stabilize_one

    for error, reason in (
        (ValueError("bad\n  input"), "bad input"),
        (OSError("gone"), "gone"),
        (ImportError("no lib"), "no lib"),
        (KeyError("x"), "dir/a.csv: unexpected KeyError: 'x'"),
        (RuntimeError(""), "dir/a.csv: unexpected RuntimeError: RuntimeError"),
    ):
        monkeypatch.setattr(cli, "stabilize_one", bad(error))
        outcome, messages = cli._stabilize_task("dir/a.csv", tmp_path / "a", parsed, progress=False)
        assert outcome.name == "a.csv" and outcome.error == reason and outcome.summary is None
        assert messages == [f"wcme stabilize: error: {reason}"]


def test_a_good_capture_s_task_gives_its_outcome_and_warnings(small_capture, tmp_path, monkeypatch):
    points = small_capture.points.copy()
    points[2] = np.nan
    source = cap.write_csv(
        tmp_path / "a.csv",
        wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0),
    )
    seen = {}
    real = cli.stabilize_one

    def spy(spec, target, arguments, *, progress=True):
        seen["progress"] = progress
        return real(spec, target, arguments, progress=progress)

    monkeypatch.setattr(cli, "stabilize_one", spy)
    outcome, messages = cli._stabilize_task(source, tmp_path / "o", arguments("--formats", "npz", "-q"))
    assert seen["progress"] is True and outcome.error is None and outcome.n_frames == 10
    assert messages == [
        "wcme stabilize: warning: a.csv: 1 of 10 frames too few points "
        "(see the status column; frames without a pose have NaN)"
    ]
    assert outcome.written == [tmp_path / "o.npz"]


def test_a_task_that_died_is_that_capture_s_failure():
    def died():
        raise RuntimeError("worker\nkilled")

    outcome, messages = cli._task_result("in/a.csv", died)
    assert (
        outcome.name == "a.csv"
        and outcome.error == "in/a.csv: its worker stopped (RuntimeError: worker killed)"
    )
    assert messages == ["wcme stabilize: error: in/a.csv: its worker stopped (RuntimeError: worker killed)"]
    done = (cli.Outcome(name="b"), ["m"])
    assert cli._task_result("b", lambda: done) is done


def test_only_bad_statuses_are_warned_about_in_their_order():
    outcome = cli.Outcome(
        name="t.csv", n_frames=20,
        summary={"ok": 10, "floor hit": 3, "degenerate": 2, "wild samples dropped": 1, "not converged": 4},
    )  # fmt: skip
    assert cli._bad_frame_messages(outcome) == [
        "wcme stabilize: warning: t.csv: 2 of 20 frames degenerate, 1 of 20 frames wild samples dropped, "
        "4 of 20 frames not converged (see the status column; frames without a pose have NaN)"
    ]
    assert cli._bad_frame_messages(cli.Outcome(name="t", summary={"ok": 3, "floor hit": 1})) == []
    assert cli._bad_frame_messages(cli.Outcome(name="t")) == []


def test_messages_are_one_line():
    assert cli._one_line(ValueError("a\n b\t c  ")) == "a b c"
    assert cli._one_line(ValueError()) == "ValueError"


class _Pool:
    """A stand-in for ProcessPoolExecutor that runs each task in the calling thread."""

    made = []

    def __init__(self, workers, mp_context=None):
        self.workers, self.context, self.futures = workers, mp_context, []
        _Pool.made.append(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def submit(self, function, *args, **kwargs):
        from concurrent.futures import Future

        future = Future()
        try:
            future.set_result(function(*args, **kwargs))
        except Exception as error:  # noqa: BLE001 - a task's failure is its future's
            future.set_exception(error)
        self.futures.append((function, args, kwargs, future))
        return future


def test_jobs_run_at_most_one_process_per_capture_without_progress_bars(
    small_capture, tmp_path, capsys, monkeypatch
):
    import concurrent.futures

    _Pool.made.clear()
    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", _Pool)
    folder = _session(tmp_path, small_capture, ("a.csv", "b.trc", "c.csv"))
    code, _, serial = run(["stabilize", folder, "-o", tmp_path / "serial", "--formats", "npz"], capsys)
    code_jobs, _, parallel = run(
        ["stabilize", folder, "-o", tmp_path / "jobs", "--formats", "npz", "--jobs", "8"], capsys
    )
    assert code == code_jobs == 0 and serial == parallel
    (pool,) = _Pool.made
    assert pool.workers == 3 and pool.context.get_start_method() == "spawn"
    assert [args[0] for _, args, _, _ in pool.futures] == cli.expand_inputs([str(folder)])
    assert all(f is cli._stabilize_task and k == {"progress": False} for f, _, k, _ in pool.futures)
    _Pool.made.clear()
    run(["stabilize", folder, "-o", tmp_path / "two", "--formats", "npz", "--jobs", "2"], capsys)
    assert _Pool.made[0].workers == 2


def test_a_crashed_process_is_only_its_capture_s_failure(small_capture, tmp_path, capsys, monkeypatch):
    import concurrent.futures

    class Crashing(_Pool):
        def submit(self, function, *args, **kwargs):
            if Path(args[0]).name == "b.trc":
                from concurrent.futures import Future
                from concurrent.futures.process import BrokenProcessPool

                future = Future()
                future.set_exception(BrokenProcessPool("killed"))
                return future
            return super().submit(function, *args, **kwargs)

    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", Crashing)
    _only_b_fails(tmp_path, small_capture, capsys, ["--jobs", "2"], "BrokenProcessPool: killed")


def _only_b_fails(tmp_path, small_capture, capsys, flags, reason):
    """A batch of a.csv, b.trc and c.csv whose worker for b.trc is lost: exit status 1, the first
    error line names b.trc and the reason, and the other two captures are written."""
    folder = _session(tmp_path, small_capture, ("a.csv", "b.trc", "c.csv"))
    code, _, err = run(["stabilize", folder, "-o", tmp_path / "out", "--formats", "npz", *flags], capsys)
    assert code == 1
    assert err.splitlines()[0] == f"wcme stabilize: error: {folder / 'b.trc'}: its worker stopped ({reason})"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.npz", "c.npz"]


def test_an_interrupted_batch_cancels_the_captures_not_yet_run(small_capture, tmp_path, monkeypatch):
    import concurrent.futures

    _Pool.made.clear()
    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", _Pool)
    folder = _session(tmp_path, small_capture, ("a.csv", "b.trc", "c.csv"))
    captures = cli.expand_inputs([str(folder)])
    targets = [tmp_path / "out" / cli.output_stem(c) for c in captures]
    results = cli._run_in_processes(captures, targets, arguments("--formats", "npz", "-q", "--jobs", "2"))
    first, _ = next(results)
    assert first.name == "a.csv"
    cancelled = []
    for _, _, _, future in _Pool.made[0].futures:
        future.cancel = lambda cancelled=cancelled, future=future: cancelled.append(future)
    results.close()
    assert len(cancelled) == 3


# ------------------------------------------------------------------ a Dask cluster (stand-in)


def _fake_distributed(monkeypatch, *, fail=None, dies=()):
    """A stand-in ``distributed`` module whose Client runs each task where it is submitted;
    the tasks of the capture files named in ``dies`` lose their worker."""
    made = []

    class Future:
        def __init__(self, function, args):
            self.function, self.args = function, args

        def result(self):
            if Path(self.args[0]).name in dies:
                raise RuntimeError("worker lost")
            return self.function(*self.args)

    class Client:
        def __init__(self, address, timeout):
            if fail is not None:
                raise fail
            self.address, self.timeout, self.submitted, self.cancelled, self.closed = (
                address,
                timeout,
                [],
                [],
                False,
            )
            made.append(self)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.closed = True

        def submit(self, function, *args, key, pure):
            self.submitted.append((function, args, key, pure))
            return Future(function, args)

        def cancel(self, futures):
            self.cancelled.extend(futures)

    monkeypatch.setitem(sys.modules, "distributed", types.SimpleNamespace(Client=Client))
    return made


def test_a_cluster_runs_one_uniquely_named_task_per_capture_with_absolute_paths(
    small_capture, tmp_path, capsys, monkeypatch
):
    made = _fake_distributed(monkeypatch)
    folder = _session(tmp_path, small_capture, ("a.csv", "b.trc"))
    monkeypatch.chdir(tmp_path)
    code, _, serial = run(["stabilize", "session", "-o", "serial", "--formats", "npz"], capsys)
    code_cluster, _, err = run(["stabilize", "session", "-o", "cluster", "--formats", "npz",
                                "--scheduler", "tcp://h:1"], capsys)  # fmt: skip
    assert code == code_cluster == 0 and err == serial
    (client,) = made
    assert client.address == "tcp://h:1" and client.timeout == cli.CLUSTER_CONNECT_SECONDS and client.closed
    keys = [key for _, _, key, _ in client.submitted]
    assert keys[0].startswith("wcme-stabilize-0-a.csv-") and keys[1].startswith("wcme-stabilize-1-b.trc-")
    assert keys[0].split("-")[-1] == keys[1].split("-")[-1] and len(keys[0].split("-")[-1]) == 32
    assert all(function is cli._cluster_task and pure is False for function, _, _, pure in client.submitted)
    assert [str(args[0]) for _, args, _, _ in client.submitted] == [
        os.path.join("session", "a.csv"),
        os.path.join("session", "b.trc"),
    ]
    assert len(client.cancelled) == 2
    run(["stabilize", "session", "-o", "again", "--formats", "npz", "--scheduler", "tcp://h:1"], capsys)
    assert made[1].submitted[0][2] != keys[0]  # a new run, new task names
    assert (folder.parent / "cluster" / "a.npz").is_file()


def test_a_lost_cluster_worker_is_only_its_capture_s_failure(small_capture, tmp_path, capsys, monkeypatch):
    _fake_distributed(monkeypatch, dies=("b.trc",))
    _only_b_fails(tmp_path, small_capture, capsys, ["--scheduler", "tcp://h:1"], "RuntimeError: worker lost")


def test_a_cluster_task_s_failure_names_the_capture_as_given(tmp_path, monkeypatch):
    """The task runs on absolute paths; its reason names the capture's path as the user gave it."""
    monkeypatch.chdir(tmp_path)

    def defect(spec, target, arguments, *, progress=True):
        assert Path(spec).is_absolute() and Path(target).is_absolute()
        raise KeyError("x")

    monkeypatch.setattr(cli, "stabilize_one", defect)
    outcome, messages = cli._cluster_task(os.path.join("in", "a.csv"), "out", arguments())
    reason = f"{os.path.join('in', 'a.csv')}: unexpected KeyError: 'x'"
    assert outcome.error == reason and messages == [f"wcme stabilize: error: {reason}"]


def test_a_cluster_task_reports_the_paths_as_given(small_capture, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cap.write_csv(tmp_path / "a.csv", small_capture)
    (tmp_path / "bad.csv").write_text("not,a,capture\n1,2\n")
    seen = []
    real = cli._stabilize_task

    def spy(spec, target, arguments, *, progress=True):
        seen.append((spec, target, progress))
        return real(spec, target, arguments, progress=progress)

    monkeypatch.setattr(cli, "_stabilize_task", spy)
    points = small_capture.points.copy()
    points[1] = np.nan
    cap.write_csv(
        tmp_path / "c.csv",
        wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=50.0),
    )
    outcome, messages = cli._cluster_task("c.csv", "out/c", arguments("--formats", "npz,csv", "-q"))
    assert seen[-1] == (str(tmp_path / "c.csv"), str(tmp_path / "out" / "c"), False)
    assert outcome.written == [Path("out/c.npz"), Path("out/c_pose.csv")]
    assert messages == [
        "wcme stabilize: warning: c.csv: 1 of 10 frames too few points "
        "(see the status column; frames without a pose have NaN)"
    ]
    outcome, messages = cli._cluster_task(
        "a.csv", "a_pose", arguments("--formats", "npz,csv", "-q", "--units", "m")
    )
    assert outcome.written == [Path("a_pose.npz"), Path("a_pose_pose.csv")]
    (tmp_path / "exists.npz").write_text("x")
    outcome, messages = cli._cluster_task("a.csv", "exists", arguments("--formats", "npz", "-q"))
    assert outcome.error == "exists.npz exists; pass --force to replace it, or choose another -o"
    assert messages == [f"wcme stabilize: error: {outcome.error}"]
    assert str(tmp_path) not in outcome.error


def test_without_dask_the_scheduler_option_says_what_to_install(small_capture, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed raises ImportError
    folder = _session(tmp_path, small_capture)
    code, _, err = run(["stabilize", folder, "-o", tmp_path / "out", "--scheduler", "tcp://h:1"], capsys)
    assert code == 1
    assert err == (
        "wcme stabilize: error: --scheduler needs Dask distributed: pip install 'dask[distributed]' "
        "(or pip install wcme[cluster])\n"
    )


@pytest.mark.parametrize("failure", [OSError("refused"), TimeoutError("timed out")])
def test_a_scheduler_that_does_not_answer_is_one_line(small_capture, tmp_path, capsys, monkeypatch, failure):
    _fake_distributed(monkeypatch, fail=failure)
    folder = _session(tmp_path, small_capture)
    code, _, err = run(["stabilize", folder, "-o", tmp_path / "out", "--scheduler", "tcp://h:1"], capsys)
    assert code == 1
    assert err == (
        f"wcme stabilize: error: --scheduler tcp://h:1: no Dask scheduler answered ({failure}); "
        "check the address (e.g. tcp://host:8786) and that the scheduler is running\n"
    )
    assert not (tmp_path / "out").exists()


def test_one_capture_ignores_the_batch_options(small_capture, tmp_path, capsys, monkeypatch):
    _fake_distributed(monkeypatch, fail=OSError("must not connect"))
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "o", "-q", "--scheduler", "tcp://h:1"], capsys)
    assert code == 0, err
    code, _, err = run(["stabilize", source, "-o", tmp_path / "p", "-q", "--jobs", "4"], capsys)
    assert code == 0, err


# ------------------------------------------------------------------ exit statuses and signals


def test_ctrl_c_exits_130_and_says_no_partial_outputs_are_left(monkeypatch, capsys):
    def interrupted(arguments):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_run_info", interrupted)
    code, _, err = run(["info", "x.csv"], capsys)
    assert code == 130 and err == "wcme info: interrupted; no partial outputs left\n"


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="SIGHUP is a POSIX signal")
def test_sigterm_and_sighup_exit_128_plus_the_signal_and_restore_the_handlers(monkeypatch, capsys):
    assert cli.TERMINATING_SIGNALS == (signal.SIGTERM, signal.SIGHUP)
    before = {number: signal.getsignal(number) for number in cli.TERMINATING_SIGNALS}
    for number in cli.TERMINATING_SIGNALS:

        def stopped(arguments, number=number):
            assert signal.getsignal(number) is cli._terminate
            os.kill(os.getpid(), number)
            raise AssertionError("the signal did not stop the run")

        monkeypatch.setattr(cli, "_run_info", stopped)
        code, _, err = run(["info", "x.csv"], capsys)
        name = signal.Signals(number).name
        assert code == 128 + number and err == f"wcme info: ended by {name}; no partial outputs left\n"
        assert {n: signal.getsignal(n) for n in cli.TERMINATING_SIGNALS} == before


def test_terminated_carries_its_signal():
    stop = cli.Terminated(15)
    assert stop.signal_number == 15 and stop.args == (15,)
    assert not isinstance(stop, Exception)  # unwinds past `except Exception`, as Ctrl-C does
    with pytest.raises(cli.Terminated) as raised:
        cli._terminate(1, None)
    assert raised.value.signal_number == 1


def test_warnings_print_as_one_line_while_a_command_runs_and_are_restored_after(capsys):
    format_warning = warnings.formatwarning
    with cli._clean_exits("stabilize"):
        assert warnings.formatwarning(UserWarning("odd file"), UserWarning, "f.py", 1) == (
            "wcme stabilize: warning: odd file\n"
        )
    assert warnings.formatwarning is format_warning


def test_a_warning_while_a_command_runs_names_that_command(monkeypatch):
    seen = []

    def warning_line(arguments):
        seen.append(warnings.formatwarning(UserWarning("odd file"), UserWarning, "f.py", 1))
        return 0

    monkeypatch.setattr(cli, "_run_info", warning_line)
    assert cli.main(["info", "x.csv"]) == 0
    assert seen == ["wcme info: warning: odd file\n"]


def test_signal_handlers_are_left_alone_off_the_main_thread():
    import threading

    seen = []

    def body():
        with cli._clean_exits("info"):
            seen.append(signal.getsignal(signal.SIGTERM))

    before = signal.getsignal(signal.SIGTERM)
    thread = threading.Thread(target=body)
    thread.start()
    thread.join()
    assert seen == [before]


def test_a_reader_leaving_the_pipe_is_not_an_error(monkeypatch, capsys):
    """stdout is pointed at the null device (so closing it cannot fail again) and the exit is 0."""

    def broken(arguments):
        raise BrokenPipeError

    monkeypatch.setattr(cli, "_run_info", broken)
    dup2 = []
    with monkeypatch.context() as patch:  # undone before pytest's own capture uses dup2 again
        patch.setattr(os, "dup2", lambda a, b: dup2.append((os.fstat(a), b)))
        patch.setattr(sys.stdout, "fileno", lambda: 1, raising=False)
        assert cli.main(["info", "x.csv"]) == 0
    ((opened, target),) = dup2
    null = os.stat(os.devnull)
    assert target == 1 and (opened.st_dev, opened.st_ino) == (null.st_dev, null.st_ino)


@pytest.mark.parametrize(
    "failure", [OSError(errno.EBADF, "bad file"), ValueError("I/O operation on closed file")]
)
def test_a_stdout_that_cannot_be_redirected_after_a_broken_pipe_is_still_exit_0(monkeypatch, failure):
    def broken(arguments):
        raise BrokenPipeError

    def dup2(a, b):
        raise failure

    monkeypatch.setattr(cli, "_run_info", broken)
    with monkeypatch.context() as patch:  # undone before pytest's own capture uses dup2 again
        patch.setattr(sys.stdout, "fileno", lambda: 1, raising=False)
        patch.setattr(os, "dup2", dup2)
        code = cli.main(["info", "x.csv"])
    assert code == 0


@pytest.mark.parametrize("error", [ValueError("bad\nvalue"), OSError("no disk"), ImportError("no module")])
def test_bad_input_exits_1_with_one_line_naming_the_command(monkeypatch, capsys, error):
    def failing(arguments):
        raise error

    monkeypatch.setattr(cli, "_run_info", failing)
    code, out, err = run(["info", "x.csv"], capsys)
    assert code == 1 and out == "" and err == f"wcme info: error: {cli._one_line(error)}\n"


def test_another_exception_is_not_swallowed(monkeypatch):
    def failing(arguments):
        raise TypeError("a defect")

    monkeypatch.setattr(cli, "_run_info", failing)
    with pytest.raises(TypeError, match="a defect"):
        cli.main(["info", "x.csv"])


def test_version_and_usage_errors_give_their_exit_status(capsys):
    assert cli.main(["--version"]) == 0
    assert cli.main(["stabilize"]) == 2
    assert cli.main(["nonsense"]) == 2


# ------------------------------------------------------------------ info


def test_info_counts_missing_samples_and_the_duration(small_capture, tmp_path, capsys):
    points = small_capture.points.copy()
    points[2, 1] = np.nan
    points[3, 1:4] = np.nan
    source = cap.write_csv(
        tmp_path / "take.csv",
        wcme.Capture(points=points, marker_names=small_capture.marker_names, frame_rate=4.0),
    )
    code, out, _ = run(["info", source], capsys)
    assert code == 0
    assert out.splitlines() == [
        "take.csv: 10 frames x 12 markers at 4 Hz (2.50 s), 4 missing samples",
        "markers: " + ", ".join(small_capture.marker_names),
    ]
    npy = tmp_path / "take.npy"
    np.save(npy, points * 1000)
    code, out, _ = run(["info", npy, "--units", "mm", "--frame-rate", "20"], capsys)
    assert code == 0 and out.startswith(
        "take.npy: 10 frames x 12 markers at 20 Hz (0.50 s), 4 missing samples"
    )


def test_the_progress_bar_names_the_capture_on_its_own_line_and_is_cleared(
    small_capture, tmp_path, monkeypatch
):
    """A capture longer than one chunk shows a bar on stderr named after the capture, counting its
    frames, on the line given (one per capture with --jobs), refreshed at most twice a second and
    cleared when done."""
    import tqdm

    made = []

    class Bar:
        def __init__(self, **settings):
            made.append(settings)
            self.n = 0

        def update(self, n):
            self.n += n

        def close(self):
            made.append(self.n)

    monkeypatch.setattr(tqdm, "tqdm", Bar)
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    outcome = cli.stabilize_one(
        source, tmp_path / "s", arguments("--chunk-frames", "4", "--formats", "csv"), progress_position=3
    )
    assert outcome.error is None and outcome.n_frames == 10
    assert made == [
        {
            "total": 10,
            "unit": "frame",
            "file": sys.stderr,
            "desc": "take.csv",
            "leave": False,
            "mininterval": 0.5,
            "position": 3,
        },
        10,
    ]


def test_predefined_markers_win_over_sequence(small_capture, tmp_path):
    """--predefined with --sequence fits the predefined markers (least squares on them, every
    frame), not WCME on the whole sequence."""
    source = cap.write_csv(tmp_path / "take.csv", small_capture)
    given = ["m3", "m4", "m5", "m6"]
    options = arguments("--sequence", "--predefined", ",".join(given), "--formats", "npz", "-q")
    outcome = cli.stabilize_one(source, tmp_path / "s", options)
    assert outcome.error is None and outcome.used == (4, 4, 4)
    archive = np.load(tmp_path / "s.npz")
    assert str(archive["method"]) == "predefined"
    np.testing.assert_array_equal(
        archive["rigid_mask"], np.isin(small_capture.marker_names, given)[None].repeat(10, 0)
    )
