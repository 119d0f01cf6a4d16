"""The ``wcme stabilize`` command: output format, options, progress and bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

import wcme
from wcme import capture as cap
from wcme import cli, datasets, stabilization

from conftest import move, random_rigid


@pytest.fixture
def moving_face(rng):
    """40 markers moving rigidly, 10 of them also deforming in the second half; a CSV of it."""
    reference = rng.uniform(-0.08, 0.08, (40, 3))
    n_frames = 60
    rotation, translation = random_rigid(rng, n_frames, max_degrees=8)
    rotation[0], translation[0] = np.eye(3), 0.0
    frames = move(reference, rotation, translation)
    offsets = np.zeros_like(frames)
    offsets[30:, :10] = rng.normal(scale=0.01, size=(30, 10, 3))
    frames += np.einsum("fij,fnj->fni", rotation, offsets)
    frames += rng.normal(scale=1e-5, size=frames.shape)
    capture = wcme.Capture(points=frames, marker_names=[f"m{i}" for i in range(40)], frame_rate=50.0)
    return capture, rotation


def run(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_stabilize_writes_the_documented_files(tmp_path, moving_face, capsys):
    capture, rotation = moving_face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    code, _, err = run(["stabilize", str(source), "-o", str(tmp_path / "out" / "take"), "-q"], capsys)
    assert code == 0, err
    archive = np.load(tmp_path / "out" / "take.npz")
    assert set(archive.files) == {
        "marker_names",
        "frame_rate",
        "time",
        "reference_frame",
        "pose_rotation",
        "pose_translation",
        "stabilized_points",
        "rigid_mask",
        "weights",
        "residuals",
        "floor_hit",
        "converged",
        "status",
        "method",
        "options",
        "summary",
    }
    for name in archive.files:  # every name is documented in --help
        assert name in stabilization.OUTPUT_FORMAT
    assert archive["marker_names"].tolist() == capture.marker_names
    assert float(archive["frame_rate"]) == 50.0
    assert archive["stabilized_points"].shape == (60, 40, 3)
    assert archive["rigid_mask"].dtype == bool and archive["rigid_mask"].shape == (60, 40)
    assert str(archive["method"]) == "wcme"
    assert json.loads(str(archive["options"]))["capture"] == "take.csv"
    # The head pose is the applied motion; the stabilized rigid markers sit on the reference.
    error = Rotation.from_matrix(archive["pose_rotation"] @ rotation.transpose(0, 2, 1))
    assert np.degrees(error.magnitude()).max() < 0.05
    np.testing.assert_allclose(
        archive["stabilized_points"][:, 10:], capture.points[0, 10:][None].repeat(60, 0), atol=2e-4
    )
    # The deforming markers leave the rigid set once they move.
    assert archive["rigid_mask"][40:, :10].mean() < 0.2
    assert archive["rigid_mask"][:, 10:].mean() > 0.9
    table = pd.read_csv(tmp_path / "out" / "take_pose.csv")
    assert len(table) == 60
    assert list(table.columns[:3]) == ["frame", "time [s]", "rot x [deg]"]
    assert {"points used", "floor hit", "converged"} <= set(table.columns)
    np.testing.assert_allclose(table["time [s]"], np.arange(60) / 50.0)


def test_chunks_give_the_same_result_as_one_call(moving_face):
    capture, _ = moving_face
    steps = []
    chunked = stabilization.stabilize(capture, chunk_frames=7, progress=steps.append)
    whole = wcme.estimate(capture.points[0], capture.points, max_iterations=cli.DEFAULT_MAX_ITERATIONS)
    assert sum(steps) == 60 and min(steps) >= 1
    np.testing.assert_array_equal(chunked.rotation, whole.rotation)
    np.testing.assert_array_equal(chunked.rigid, whole.rigid)
    np.testing.assert_array_equal(chunked.iterations, whole.iterations)


def test_stabilize_sequence_uses_estimate_sequence(tmp_path, moving_face, capsys):
    """--sequence: the written pose is wcme.estimate_sequence's on the whole capture, also when
    the capture is read in several chunks."""
    capture, _ = moving_face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    out = tmp_path / "seq"
    code, _, err = run(
        [
            "stabilize",
            str(source),
            "-o",
            str(out),
            "-q",
            "--sequence",
            "--chunk-frames",
            "16",
            "--acceleration",
            "none",
        ],
        capsys,
    )
    assert code == 0, err
    archive = np.load(tmp_path / "seq.npz")
    read = cap.read_capture(source)
    expected = wcme.estimate_sequence(read.points[0], read.points)
    assert str(archive["method"]) == "wcme_sequence"
    assert json.loads(str(archive["options"]))["sequence"] is True
    np.testing.assert_allclose(archive["pose_rotation"], expected.pose()[0], atol=1e-12)
    np.testing.assert_array_equal(archive["rigid_mask"], expected.rigid)
    # and differs from the per-frame estimate, which is what --sequence changes
    per_frame = wcme.estimate(read.points[0], read.points)
    assert not np.array_equal(archive["rigid_mask"], per_frame.rigid)
    assert stabilization.stabilize(capture, sequence=True).method == "wcme_sequence"


def test_stabilize_sequence_refuses_captures_beyond_the_stated_size(
    tmp_path, moving_face, capsys, monkeypatch
):
    capture, _ = moving_face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    monkeypatch.setattr(stabilization, "SEQUENCE_MAX_SAMPLES", 60 * 40 - 1)
    code, _, err = run(["stabilize", str(source), "-o", str(tmp_path / "seq"), "-q", "--sequence"], capsys)
    assert code == 1
    assert "--sequence holds the whole capture in memory" in err
    assert not (tmp_path / "seq.npz").exists()
    with pytest.raises(ValueError, match="split the capture"):
        stabilization.stabilize(capture, sequence=True)
    # without --sequence the same capture is fine (frame by frame, streamed)
    code, _, err = run(["stabilize", str(source), "-o", str(tmp_path / "frames"), "-q"], capsys)
    assert code == 0, err


def test_acceleration_option_reaches_the_estimator(tmp_path, moving_face, capsys):
    pytest.importorskip("numba", reason="acceleration='anderson' needs numba (environment.txt)")
    capture, _ = moving_face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    for name in ("anderson", "none"):
        code, _, err = run(
            ["stabilize", str(source), "-o", str(tmp_path / name), "-q", "--acceleration", name], capsys
        )
        assert code == 0, err
        assert json.loads(str(np.load(tmp_path / f"{name}.npz")["options"]))["acceleration"] == name
    fast, plain = np.load(tmp_path / "anderson.npz"), np.load(tmp_path / "none.npz")
    np.testing.assert_array_equal(fast["rigid_mask"], plain["rigid_mask"])
    np.testing.assert_allclose(fast["pose_rotation"], plain["pose_rotation"], atol=1e-6)


def test_options_reach_the_estimator(tmp_path, moving_face, capsys):
    capture, _ = moving_face
    source = cap.write_c3d(tmp_path / "take.c3d", capture)
    out = tmp_path / "pre.npz"
    code, _, err = run(
        [
            "stabilize",
            str(source),
            "-o",
            str(out),
            "-q",
            "--reference-frame",
            "5",
            "--predefined",
            "m20,m21, m22,m30",
        ],
        capsys,
    )
    assert code == 0, err
    archive = np.load(out)
    assert str(archive["method"]) == "predefined"
    assert int(archive["reference_frame"]) == 5
    used = np.zeros(40, bool)
    used[[20, 21, 22, 30]] = True
    assert (archive["rigid_mask"] == used).all()
    np.testing.assert_allclose(archive["pose_rotation"][5], np.eye(3), atol=1e-6)
    code, _, err = run(
        ["stabilize", str(source), "-o", str(tmp_path / "p"), "-q", "--power", "8", "--min-rigid", "30"],
        capsys,
    )
    assert code == 0, err
    archive = np.load(tmp_path / "p.npz")
    assert archive["rigid_mask"].sum(axis=1).min() >= 30
    assert json.loads(str(archive["options"]))["power"] == 8.0


def test_progress_is_shown_on_long_captures(tmp_path, moving_face, capsys):
    capture, _ = moving_face
    source = cap.write_trc(tmp_path / "take.trc", capture)
    code, out, err = run(
        ["stabilize", str(source), "-o", str(tmp_path / "t"), "--chunk-frames", "10"], capsys
    )
    assert code == 0
    assert "/60 [" in err and "frame/s" in err  # the progress bar, on stderr
    assert "floor hits" in err and out == ""


@pytest.mark.parametrize(
    "argv, reason",
    [
        (["stabilize", "{tmp}/missing.c3d", "-o", "{tmp}/o"], "missing.c3d: no such file"),
        (["stabilize", "{tmp}/notes.txt", "-o", "{tmp}/o"], "unknown capture type '.txt'"),
        (["stabilize", "{tmp}/cut.csv", "-o", "{tmp}/o"], "truncated"),
        (["stabilize", "{tmp}/take.csv", "-o", "{tmp}/o", "--predefined", "m1,m2,Nose"], "Nose"),
        (
            ["stabilize", "{tmp}/take.csv", "-o", "{tmp}/o", "--reference-frame", "99"],
            "--reference-frame 99 is outside",
        ),
        (["stabilize", "{tmp}/take.csv", "-o", "{tmp}/o", "--power", "-1"], "--power"),
        (["stabilize", "{tmp}/take.csv", "-o", "{tmp}/o", "--min-rigid", "1.5"], "--min-rigid"),
    ],
)
def test_bad_input_exits_with_one_line(tmp_path, moving_face, capsys, argv, reason):
    capture, _ = moving_face
    text = cap.write_csv(tmp_path / "take.csv", capture).read_text()
    (tmp_path / "cut.csv").write_text(text[:-25])
    (tmp_path / "notes.txt").write_text("hello\n")
    code, out, err = run([a.format(tmp=tmp_path) for a in argv], capsys)
    assert code == 1
    assert err.count("\n") == 1 and err.startswith("wcme stabilize: error: ")
    assert reason in err
    assert "Traceback" not in err and out == ""
    assert not (tmp_path / "o.npz").exists()


def test_bad_command_line_is_a_usage_error(capsys):
    code, _, err = run(["stabilize", "x.ma"], capsys)
    assert code == 2 and "-o" in err
    code, out, _ = run(["stabilize", "--help"], capsys)
    assert code == 0 and "stabilized_points" in out and "--predefined" in out


def test_python_dash_m_wcme_runs(tmp_path, moving_face):
    capture, _ = moving_face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    done = subprocess.run(
        [sys.executable, "-m", "wcme", "stabilize", str(source), "-o", str(tmp_path / "m"), "-q"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "m.npz").exists() and (tmp_path / "m_pose.csv").exists()
    bad = subprocess.run(
        [sys.executable, "-m", "wcme", "stabilize", str(tmp_path / "no.ma"), "-o", str(tmp_path / "n")],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 1 and "Traceback" not in bad.stderr


def test_info_describes_a_capture(tmp_path, moving_face, capsys):
    capture, _ = moving_face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    code, out, _ = run(["info", str(source)], capsys)
    assert code == 0 and "60 frames x 40 markers at 50 Hz" in out


@pytest.mark.parametrize("clip", list(datasets.ANIMFACE_CLIPS))
def test_stabilize_each_real_clip(tmp_path, capsys, clip):
    if not datasets.is_available(clip):
        pytest.skip(f"AnimFace {clip} clip not available locally (set {datasets.ENV_VAR})")
    source = datasets.fetch(clip, download=False)
    code, _, err = run(["stabilize", str(source), "-o", str(tmp_path / clip), "-q"], capsys)
    assert code == 0, err
    archive = np.load(tmp_path / f"{clip}.npz")
    n_frames = {"jaw": 1590, "cheeks": 1499, "eyebrows": 902}[clip]
    assert archive["stabilized_points"].shape == (n_frames, 41, 3)
    # WCME never falls below its floor of 5 markers (10 % of 41).
    assert archive["rigid_mask"].sum(axis=1).min() >= 5
    assert archive["converged"].all()


def test_the_library_writes_what_the_command_writes(tmp_path, moving_face, capsys):
    """wcme.stabilization.stabilize + write_stabilized on a capture in memory give the command's files."""
    capture, _ = moving_face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    code, _, err = run(["stabilize", str(source), "-o", str(tmp_path / "command"), "-q"], capsys)
    assert code == 0, err
    read = wcme.read_capture(source)
    result = stabilization.stabilize(read)
    written = stabilization.write_stabilized(
        tmp_path / "library", read, result, reference_frame=0, options={}
    )
    assert [p.name for p in written] == [f"library{s}" for s in stabilization.OUTPUT_SUFFIXES.values()]
    command, library = np.load(tmp_path / "command.npz"), np.load(tmp_path / "library.npz")
    assert set(command.files) == set(library.files)
    for name in command.files:
        if name != "options":  # the command records its options and the input's name
            np.testing.assert_array_equal(library[name], command[name], err_msg=name)
    for suffix in ("_pose.csv", "_stabilized.trc"):
        command_text = (tmp_path / f"command{suffix}").read_text().replace("command_", "")
        assert (tmp_path / f"library{suffix}").read_text().replace("library_", "") == command_text
    with pytest.raises(ValueError, match="exists; pass --force"):
        stabilization.write_stabilized(tmp_path / "library", read, result, reference_frame=0, options={})


@pytest.mark.parametrize(
    "flags, keywords, method",
    [
        ((), {}, "wcme"),
        (("--sequence",), {"sequence": True}, "wcme_sequence"),
        (("--predefined", "m0,m1,m2,m3"), {"predefined": ["m0", "m1", "m2", "m3"]}, "predefined"),
    ],
    ids=["wcme", "sequence", "predefined"],
)
def test_the_library_records_the_method_the_command_records(
    tmp_path, moving_face, capsys, flags, keywords, method
):
    capture, _ = moving_face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    code, _, err = run(["stabilize", str(source), "-o", str(tmp_path / "command"), "-q", *flags], capsys)
    assert code == 0, err
    read = wcme.read_capture(source)
    result = stabilization.stabilize(read, **keywords)
    stabilization.write_stabilized(tmp_path / "library", read, result, reference_frame=0, options={})
    assert str(np.load(tmp_path / "command.npz")["method"]) == method
    assert str(np.load(tmp_path / "library.npz")["method"]) == method


def test_the_command_has_one_spelling(capsys):
    other = "stabili" + "se"  # the command is spelt with a z only
    code, _, err = run([other, "x.csv", "-o", "y"], capsys)
    assert code == 2 and "invalid choice" in err
    assert "stabilize" in err
