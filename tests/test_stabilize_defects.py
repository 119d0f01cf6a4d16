"""Defects found by running ``wcme stabilize`` and ``read_capture`` on ordinary and damaged files.

Each test names a defect and feeds the input that shows it; it fails if the defect is there.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation
from test_capture import maya_scene

import wcme
from wcme import baselines, cli, datasets, estimator, headpose, motion, reference, stabilization
from wcme import capture as cap

from conftest import move, random_rigid


@pytest.fixture
def face(rng):
    """41 markers in a face-sized box, moving rigidly, 8 of them deforming in frames 20+."""
    reference = rng.uniform(-0.08, 0.08, (41, 3))
    n_frames = 40
    rotation, translation = random_rigid(rng, n_frames, max_degrees=8)
    rotation[0], translation[0] = np.eye(3), 0.0
    frames = move(reference, rotation, translation)
    offsets = np.zeros_like(frames)
    offsets[20:, :8] = rng.normal(scale=0.01, size=(20, 8, 3))
    frames += np.einsum("fij,fnj->fni", rotation, offsets)
    frames += rng.normal(scale=1e-5, size=frames.shape)
    capture = wcme.Capture(
        points=frames, marker_names=[f"m{i}" for i in range(41)], frame_rate=50.0, source="face"
    )
    return capture, rotation


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def quiet(*argv):
    return list(argv) + ["-q"]


def angle_degrees(a, b):
    return np.degrees(Rotation.from_matrix(a @ np.swapaxes(b, -1, -2)).magnitude())


# ------------------------------------------------------------------ 1. inputs and outputs


def test_an_input_named_like_an_output_is_never_overwritten(tmp_path, face, capsys):
    capture, _ = face
    source = cap.write_csv(tmp_path / "take_pose.csv", capture)
    before = source.read_bytes()
    for extra in ([], ["--force"]):
        code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "take", *extra), capsys)
        assert code == 1 and "is an input of this run" in err
        assert source.read_bytes() == before
    assert not (tmp_path / "take.npz").exists()


def test_existing_outputs_need_force(tmp_path, face, capsys):
    capture, _ = face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    (tmp_path / "out.npz").write_bytes(b"precious")
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "out"), capsys)
    assert code == 1 and "out.npz exists; pass --force" in err
    assert (tmp_path / "out.npz").read_bytes() == b"precious"
    assert not (tmp_path / "out_pose.csv").exists()  # nothing of the run landed
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "out", "--force"), capsys)
    assert code == 0, err
    assert np.load(tmp_path / "out.npz")["stabilized_points"].shape == (40, 41, 3)


def test_a_symlinked_output_is_refused_even_with_force(tmp_path, face, capsys):
    capture, _ = face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    target = tmp_path / "elsewhere.txt"
    target.write_text("keep me")
    (tmp_path / "out_pose.csv").symlink_to(target)
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "out", "--force"), capsys)
    assert code == 1 and "symbolic link" in err
    assert target.read_text() == "keep me"
    assert not (tmp_path / "out.npz").exists()


def test_a_failure_while_writing_leaves_no_partial_outputs(tmp_path, face, capsys, monkeypatch):
    capture, _ = face
    source = cap.write_csv(tmp_path / "take.csv", capture)

    def broken(self, *args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(cap.TRCWriter, "write", broken)
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "out" / "take"), capsys)
    assert code == 1 and "disk full" in err
    assert sorted(os.listdir(tmp_path / "out")) == []  # no lone npz, no temporary files


# ------------------------------------------------------------------ 2. mesh vertices

OBJ_WITH_SEAMS = """\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0.5 0.5 1
v 2 2 2
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vt 0.5 0.5
vt 0.2 0.2
f 1/1 2/2 5/5
f 2/2 3/3 5/5
f 3/3 4/4 5/6
f 4/4 1/1 5/6
"""


def test_obj_vertices_are_read_as_listed(tmp_path):
    # 6 vertices (the last unreferenced), texture seams at vertex 5: trimesh made 8 of them
    for k in range(3):
        (tmp_path / f"frame{k}.obj").write_text(OBJ_WITH_SEAMS.replace("v 2 2 2", f"v 2 2 {k}"))
    capture = wcme.read_capture(tmp_path, frame_rate=30.0)
    assert capture.n_markers == 6
    np.testing.assert_array_equal(capture.points[2, 5], [2, 2, 2])
    np.testing.assert_array_equal(
        capture.points[0, :5], [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]]
    )
    assert capture.faces.tolist() == [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]


def test_meshes_with_different_raw_vertex_counts_fail(tmp_path):
    (tmp_path / "a.obj").write_text(OBJ_WITH_SEAMS)
    (tmp_path / "b.obj").write_text(OBJ_WITH_SEAMS.replace("v 2 2 2\n", ""))  # 5 vertices
    with pytest.raises(ValueError, match="has 5 vertices but a.obj has 6"):
        wcme.read_capture(tmp_path, frame_rate=30.0)


# ------------------------------------------------------------------ 3. bad frames


def test_bad_frames_get_a_status_and_the_run_goes_on(tmp_path, face, capsys):
    capture, _ = face
    points = capture.points.copy()
    points[5] = np.nan  # every marker missing
    points[9, 2:] = np.nan  # two markers left
    damaged = wcme.Capture(points=points, marker_names=capture.marker_names, frame_rate=50.0)
    source = cap.write_csv(tmp_path / "take.csv", damaged)
    code, _, err = run(["stabilize", source, "-o", tmp_path / "out"], capsys)
    assert code == 0, err
    assert "2 of 40 frames too few points" in err
    archive = np.load(tmp_path / "out.npz")
    assert archive["status"][[5, 9]].tolist() == ["too few points"] * 2
    assert np.isnan(archive["pose_rotation"][[5, 9]]).all()
    assert np.isfinite(archive["pose_rotation"][[0, 6, 10]]).all()
    table = pd.read_csv(tmp_path / "out_pose.csv")
    assert table["status"][5] == "too few points" and np.isnan(table["rot x [deg]"][5])
    code, _, err = run(
        quiet("stabilize", source, "-o", tmp_path / "strict", "--on-bad-frame", "fail"), capsys
    )
    assert code == 1 and "frame 5 is 'too few points'" in err
    assert not list(tmp_path.glob("strict*"))


def test_an_occluded_predefined_marker_is_that_frames_status(tmp_path, face, capsys):
    capture, _ = face
    points = capture.points.copy()
    points[7, 20] = np.nan
    damaged = wcme.Capture(points=points, marker_names=capture.marker_names, frame_rate=50.0)
    source = cap.write_csv(tmp_path / "take.csv", damaged)
    code, _, err = run(
        quiet("stabilize", source, "-o", tmp_path / "p", "--predefined", "m20,m21,m22"), capsys
    )
    assert code == 0, err
    archive = np.load(tmp_path / "p.npz")
    assert archive["status"][7] == "too few points"
    assert (archive["status"][np.arange(40) != 7] == "ok").all()


def test_reference_frame_without_markers_names_that_frame(tmp_path, face, capsys):
    capture, _ = face
    points = capture.points.copy()
    points[30] = np.nan
    source = cap.write_csv(
        tmp_path / "take.csv", wcme.Capture(points=points, marker_names=capture.marker_names, frame_rate=50.0)
    )
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "o", "--reference-frame", 30), capsys)
    assert code == 1 and "frame 30 has only 0 usable markers" in err and "frame 0" not in err


# ------------------------------------------------------------------ 4, 5. CSV time and units


def test_csv_time_column_is_kept_when_rows_are_dropped(tmp_path, face):
    capture, _ = face
    path = cap.write_csv(tmp_path / "take.csv", capture)  # writes '# frame_rate: 50.0'
    lines = path.read_text().splitlines()
    header_at = next(i for i, line in enumerate(lines) if line.startswith("frame,"))
    kept = lines[: header_at + 1] + [
        line for k, line in enumerate(lines[header_at + 1 :]) if not 10 <= k < 20
    ]
    path.write_text("\n".join(kept) + "\n")
    read = wcme.read_capture(path)
    expected = np.r_[np.arange(10), np.arange(20, 40)] / 50.0
    np.testing.assert_allclose(read.times, expected)
    assert read.frame_rate == 50.0


@pytest.mark.parametrize("line", ["# unit: mm", "# units = mm", "#Units: millimetres"])
def test_csv_unit_lines_are_honoured(tmp_path, line):
    path = tmp_path / "mm.csv"
    path.write_text(f"{line}\n# frame_rate: 10\nA_x,A_y,A_z\n1000,2000,3000\n")
    np.testing.assert_allclose(wcme.read_capture(path).points[0, 0], [1.0, 2.0, 3.0])


def test_csv_unknown_unit_is_rejected(tmp_path):
    path = tmp_path / "odd.csv"
    path.write_text("# units: furlong\n# frame_rate: 10\nA_x,A_y,A_z\n1,2,3\n")
    with pytest.raises(ValueError, match="odd.csv.*length unit 'furlong' is not known"):
        wcme.read_capture(path)


def test_a_reference_in_metres_against_frames_in_millimetres_is_a_scale_mismatch(face):
    capture, _ = face
    with pytest.warns(motion.BadFrameWarning, match="scale mismatch"):
        result = wcme.estimate(capture.points[0], capture.points * 1000.0)
    assert (result.status == "scale mismatch").all()
    assert np.isnan(result.rotation).all()


@pytest.mark.parametrize("delimiter, bom", [(";", False), (",", True), (";", True)])
def test_csv_semicolons_and_a_byte_order_mark_are_read(tmp_path, delimiter, bom):
    text = (
        f"# frame_rate: 10\ntime{delimiter}A_x{delimiter}A_y{delimiter}A_z\n"
        f"0{delimiter}1{delimiter}2{delimiter}3\n0.1{delimiter}4{delimiter}5{delimiter}6\n"
    )
    path = tmp_path / "semi.csv"
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    read = wcme.read_capture(path)
    np.testing.assert_allclose(read.points[:, 0], [[1, 2, 3], [4, 5, 6]])


def test_csv_with_decimal_commas_names_the_cell(tmp_path):
    path = tmp_path / "comma.csv"
    path.write_text("# frame_rate: 10\nA_x;A_y;A_z\n1,5;2;3\n")
    with pytest.raises(ValueError, match=r"not a number \('1,5'\); use '\.' as the decimal"):
        wcme.read_capture(path)


# ------------------------------------------------------------------ 6. degenerate frames, zeros


def test_a_frame_of_zeros_is_degenerate_not_a_confident_pose(face):
    capture, _ = face
    frames = capture.points.copy()
    frames[3] = 0.0
    with pytest.warns(motion.BadFrameWarning, match="1 degenerate"):
        result = wcme.estimate(frames[0], frames)
    assert result.status[3] == "degenerate" and np.isnan(result.rotation[3]).all()
    assert result.n_rigid[3] == 0 and not result.converged[3]


def test_zero_samples_in_trc_and_c3d_are_missing(tmp_path, face):
    capture, _ = face
    points = capture.points.copy()
    points[4, 6] = 0.0
    zeroed = wcme.Capture(points=points, marker_names=capture.marker_names, frame_rate=50.0)
    for path in (cap.write_trc(tmp_path / "z.trc", zeroed), cap.write_c3d(tmp_path / "z.c3d", zeroed)):
        read = wcme.read_capture(path)
        assert read.missing[4, 6] and read.missing.sum() == 1, path.name


# ------------------------------------------------------------------ 7. truncated Maya files


def test_a_maya_file_cut_between_marker_curves_fails(tmp_path):
    markers = {
        name: np.random.default_rng(k).normal(size=(5, 3)) for k, name in enumerate(["A", "B", "C", "D"])
    }
    text = maya_scene(markers, times=np.arange(5.0))
    cut = text[: text.index('createNode transform -n "C"')]
    path = tmp_path / "cut.ma"
    path.write_text(cut)
    with pytest.raises(ValueError, match=r"cut\.ma.*'// End of <name>\.ma'.*truncated"):
        wcme.read_capture(path)


def test_a_real_maya_file_cut_between_curves_fails(tmp_path):
    if not datasets.is_available("jaw"):
        pytest.skip(datasets.missing_reason("animface"))
    text = datasets.fetch("jaw", download=False).read_text(errors="replace")
    curves = [i for i in range(len(text)) if text.startswith("createNode animCurveTL", i)][:30]
    path = tmp_path / "jaw_cut.ma"
    path.write_text(text[: curves[21]])  # 7 whole markers, then the cut
    with pytest.raises(ValueError, match="truncated"):
        wcme.read_capture(path)


# ------------------------------------------------------------------ 8. wild samples


@pytest.mark.parametrize("value", [1e10, 1e15, -3e12])
def test_one_wild_sample_does_not_hijack_its_frame(face, value):
    capture, rotation = face
    frames = capture.points.copy()
    frames[12, 17] = value
    with pytest.warns(motion.BadFrameWarning, match="wild samples dropped"):
        result = wcme.estimate(frames[0], frames)
    assert result.status[12] == "wild samples dropped"
    assert result.missing[12, 17] and not result.rigid[12, 17]
    pose, _ = result.pose()
    assert angle_degrees(pose[12], rotation[12]) < 0.05
    clean = wcme.estimate(capture.points[0], capture.points)
    np.testing.assert_array_equal(np.delete(result.status, 12), np.delete(clean.status, 12))


# ------------------------------------------------------------------ 9. parameter validation


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(power=1e4), r"power=10000\.0 must be a number in \(0, 64\]"),
        (dict(power="2"), r"power='2' must be a number"),
        (dict(power=True), "power=True"),
        (dict(tol=None), r"tol=None must be a finite number"),
        (dict(tol=float("nan")), "tol=nan"),
        (dict(max_iterations=1e20), "max_iterations=1e\\+20 must be a whole number"),
        (dict(max_iterations=10**19), "max_iterations=10000000000000000000"),
        (dict(max_iterations=2.5), "max_iterations=2.5"),
        (dict(min_rigid=50), "min_rigid=50 is more than the 41 points"),
    ],
)
def test_bad_options_get_one_clear_error(face, options, message):
    capture, _ = face
    with pytest.raises(ValueError, match=message):
        wcme.estimate(capture.points[0], capture.points[:3], **options)
    with pytest.raises(ValueError, match=message):
        reference.estimate(capture.points[0], capture.points[:3], **options)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--power", "1e4"], "--power 10000.0 must be a number in (0, 64]"),
        (["--max-iterations", str(10**19)], "--max-iterations 10000000000000000000 must be"),
        (["--min-rigid", "50"], "min_rigid=50 is more than the 41 points"),
        (["--tol", "-1"], "--tol -1.0 must be"),
    ],
)
def test_bad_command_line_values_exit_with_one_line(tmp_path, face, capsys, argv, message):
    capture, _ = face
    source = cap.write_csv(tmp_path / "take.csv", capture)
    code, out, err = run(["stabilize", source, "-o", tmp_path / "o"] + argv, capsys)
    assert code == 1 and message in err and err.count("\n") == 1, err
    assert "Traceback" not in err


@pytest.mark.parametrize("rng_value", [42, np.random.default_rng(42), None])
def test_random_baselines_accept_seeds_and_generators(face, rng_value):
    capture, _ = face
    for fit in (baselines.fit_ransac, baselines.fit_lts):
        result = fit(capture.points[0], capture.points[:4], rng=rng_value)
        assert np.isfinite(result.rotation).all()
    same = [baselines.fit_ransac(capture.points[0], capture.points[:4], rng=7).rotation for _ in range(2)]
    np.testing.assert_array_equal(*same)
    with pytest.raises(ValueError, match="rng=1.5 must be a numpy.random.Generator"):
        baselines.fit_ransac(capture.points[0], capture.points[:4], rng=1.5)


# ------------------------------------------------------------------ 10. unit-free tolerance


def test_the_same_capture_in_m_mm_and_um_gives_the_same_result(face):
    capture, _ = face
    results = [
        wcme.estimate(capture.points[0] * scale, capture.points * scale) for scale in (1.0, 1e-3, 1e-6)
    ]
    for other in results[1:]:
        np.testing.assert_array_equal(other.rigid, results[0].rigid)
        np.testing.assert_array_equal(other.iterations, results[0].iterations)
        assert angle_degrees(other.rotation, results[0].rotation).max() < 1e-6


def test_the_same_real_clip_in_m_mm_and_um_gives_the_same_result():
    if not datasets.is_available("eyebrows"):
        pytest.skip(datasets.missing_reason("animface"))
    points = wcme.read_capture(datasets.fetch("eyebrows", download=False)).points[:300]
    results = [wcme.estimate(points[0] * scale, points * scale) for scale in (1.0, 1e3, 1e-3)]
    for other in results[1:]:
        np.testing.assert_array_equal(other.rigid, results[0].rigid)
        assert angle_degrees(other.rotation, results[0].rotation).max() < 1e-6


# ------------------------------------------------------------------ 11. one iteration default


def test_one_iteration_default_everywhere():
    import inspect

    DEFAULT_MAX_ITERATIONS = estimator.DEFAULT_MAX_ITERATIONS
    assert DEFAULT_MAX_ITERATIONS >= 988  # the eyebrows clip needs up to 988
    for function in (
        wcme.estimate,
        reference.estimate,
        headpose.estimate_without_floor,
        headpose.fit_methods,
        stabilization.stabilize,
    ):
        default = inspect.signature(function).parameters["max_iterations"].default
        assert default == DEFAULT_MAX_ITERATIONS, function.__qualname__
    assert (
        cli.build_parser().parse_args(["stabilize", "x", "-o", "y"]).max_iterations == DEFAULT_MAX_ITERATIONS
    )


# ------------------------------------------------------------------ 12. smaller ones


def test_c3d_with_blank_and_repeated_labels_is_read(tmp_path, face):
    capture, _ = face
    labels = ["Nose", "", "Nose"] + capture.marker_names[3:]
    with (tmp_path / "labels.c3d").open("wb") as handle:
        writer = cap.C3DWriter(handle, labels, 50.0, capture.n_frames)
        writer.write(capture.points)
        writer.close()
    read = wcme.read_capture(tmp_path / "labels.c3d")
    assert read.marker_names[:3] == ["Nose", "point2", "Nose_2"]
    np.testing.assert_allclose(read.points, capture.points, atol=1e-6)


def test_info_into_a_closed_pipe_prints_no_error(tmp_path, face):
    capture, _ = face
    big = wcme.Capture(
        points=capture.points,
        frame_rate=50.0,
        marker_names=[f"a_marker_with_a_long_name_{i}" * 100 for i in range(41)],
    )
    source = cap.write_csv(tmp_path / "take.csv", big)
    shell = (
        f'{sys.executable} -m wcme info {source} | head -c 10 >/dev/null; echo "status ${{PIPESTATUS[0]}}"'
    )
    done = subprocess.run(["bash", "-c", shell], capture_output=True, text=True, timeout=120)
    assert "Broken pipe" not in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert "status 0" in done.stdout


def test_numpy_masked_samples_are_missing(face):
    capture, _ = face
    masked = np.ma.masked_array(capture.points.copy(), mask=False)
    masked.data[6, 3] = 1e6  # garbage under the mask
    masked[6, 3] = np.ma.masked
    result = wcme.estimate(capture.points[0], masked)
    assert result.missing[6, 3] and result.status[6] == "ok"
    clean = capture.points.copy()
    clean[6, 3] = np.nan
    np.testing.assert_allclose(result.rotation, wcme.estimate(clean[0], clean).rotation, atol=1e-12)
    held = wcme.Capture(points=masked, marker_names=capture.marker_names, frame_rate=50.0)
    assert held.missing[6, 3] and held.missing.sum() == 1


# ------------------------------------------------------------------ outputs and several captures


def test_stabilized_c3d_and_trc_keep_labels_and_rate(tmp_path, face, capsys):
    capture, _ = face
    source = cap.write_c3d(tmp_path / "take.c3d", capture)
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "s"), capsys)
    assert code == 0, err
    archive = np.load(tmp_path / "s.npz")
    for path in (tmp_path / "s_stabilized.c3d", tmp_path / "s_stabilized.trc"):
        read = wcme.read_capture(path)
        assert read.marker_names == capture.marker_names and read.frame_rate == 50.0
        np.testing.assert_allclose(read.points, archive["stabilized_points"], atol=1e-6)


def test_several_captures_give_one_output_set_each_and_a_table(tmp_path, face, capsys):
    capture, _ = face
    folder = tmp_path / "session"
    folder.mkdir()
    cap.write_csv(folder / "a.csv", capture)
    cap.write_trc(folder / "b.trc", capture)
    (folder / "c.csv").write_text("not,a,capture\n1,2\n")
    code, _, err = run(["stabilize", folder, "-o", tmp_path / "out", "-q"], capsys)
    assert code == 1  # c.csv failed
    assert (tmp_path / "out" / "a.npz").exists() and (tmp_path / "out" / "b_pose.csv").exists()
    assert not list((tmp_path / "out").glob("c*"))
    table = err.splitlines()
    header = next(line for line in table if line.startswith("capture"))
    assert "frames" in header and "too few points" in header
    assert any(line.startswith("a.csv") and line.endswith("done") for line in table)
    assert any(line.startswith("c.csv") and "FAILED" in line for line in table)
    code, _, err = run(
        ["stabilize", folder / "a.csv", folder / "b.trc", "-o", tmp_path / "two", "-q"], capsys
    )
    assert code == 0, err
    assert (tmp_path / "two" / "b_stabilized.c3d").exists()


def test_streamed_c3d_gives_the_in_memory_result(tmp_path, face, capsys):
    capture, _ = face
    source = cap.write_c3d(tmp_path / "take.c3d", capture)
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "stream", "--chunk-frames", 7), capsys)
    assert code == 0, err
    streamed = np.load(tmp_path / "stream.npz")
    whole = stabilization.stabilize(wcme.read_capture(source))
    np.testing.assert_array_equal(streamed["rigid_mask"], whole.rigid)
    np.testing.assert_allclose(streamed["pose_rotation"], whole.pose()[0], atol=1e-12)
