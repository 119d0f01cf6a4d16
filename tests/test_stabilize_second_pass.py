"""Odd but valid files and damaged ones, read by the readers and ``wcme stabilize``.

Each test feeds one such input and fails if it is read wrongly, written wrongly or refused
without a clear reason.
"""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import wcme
from wcme import capture as cap
from wcme import cli, datasets, stabilization

from conftest import move, random_rigid


@pytest.fixture
def face(rng):
    """41 markers in a face-sized box moving rigidly (frame 0 the reference), 50 Hz."""
    reference = rng.uniform(-0.08, 0.08, (41, 3))
    n_frames = 30
    rotation, translation = random_rigid(rng, n_frames, max_degrees=8)
    rotation[0], translation[0] = np.eye(3), 0.0
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-5, size=(n_frames, 41, 3))
    return wcme.Capture(points=frames, marker_names=[f"m{i}" for i in range(41)], frame_rate=50.0)


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def quiet(*argv):
    return [str(a) for a in argv] + ["-q"]


def trc_text(capture, *, num_frames=None, frames=None, times=None, rate=None, names=None):
    """A TRC table of ``capture`` in mm with the given header and Frame#/Time columns."""
    frames = np.arange(1, capture.n_frames + 1) if frames is None else frames
    times = capture.times if times is None else times
    names = capture.marker_names if names is None else names
    rate = capture.frame_rate if rate is None else rate
    num_frames = capture.n_frames if num_frames is None else num_frames
    lines = [
        "PathFileType\t4\t(X/Y/Z)\ttake.trc",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits",
        f"{rate}\t{rate}\t{num_frames}\t{len(names)}\tmm",
        "Frame#\tTime\t" + "\t".join(f"{n}\t\t" for n in names).rstrip("\t"),
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, len(names) + 1)),
    ]
    for number, moment, points in zip(frames, times, capture.points * 1000):
        lines.append(
            f"{int(number)}\t{float(moment)!r}\t" + "\t".join(repr(float(v)) for v in points.ravel())
        )
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ data lost or overwritten


def test_an_input_of_the_run_is_never_an_output_in_a_folder(tmp_path, face, capsys):
    """1. ``a``'s output a_stabilized.trc is another input of the same run."""
    folder = tmp_path / "d"
    folder.mkdir()
    cap.write_trc(folder / "a.trc", face)
    other = cap.write_trc(folder / "a_stabilized.trc", face)
    before = other.read_bytes()
    for extra in ([], ["--force"]):
        code, _, err = run(quiet("stabilize", folder, "-o", folder, "--formats", "trc", *extra), capsys)
        assert other.read_bytes() == before
        assert code == 1 and "a_stabilized.trc is an input of this run" in err


def test_non_ascii_labels_survive_a_c3d_round_trip(tmp_path, face):
    """2. UTF-8 labels are packed by bytes; the c3d package and ezc3d read the file."""
    import c3d
    import ezc3d

    names = ["Stirn_ä", "Nase_ß", "Kinn"] + face.marker_names[3:]
    labelled = wcme.Capture(points=face.points, marker_names=names, frame_rate=50.0)
    path = tmp_path / "labels.c3d"
    with path.open("wb") as handle:
        writer = cap.C3DWriter(handle, names, 50.0, face.n_frames)
        writer.write(face.points)
        writer.close()
    assert cap.read_c3d(path).marker_names == names
    with path.open("rb") as handle:
        reader = c3d.Reader(handle)
        assert reader.get("POINT:UNITS").string_value.strip() == "mm"
        assert [label.strip() for label in reader.point_labels] == names
    assert [label.strip() for label in ezc3d.c3d(str(path))["parameters"]["POINT"]["LABELS"]["value"]][
        :3
    ] == names[:3]
    assert cap.read_c3d(cap.write_c3d(tmp_path / "ez.c3d", labelled)).marker_names == names


def test_latin1_labels_are_decoded(tmp_path, face):
    """2. A TRC or CSV written in Latin-1 keeps its labels (no replacement characters)."""
    names = ["Stirn_ä"] + face.marker_names[1:]
    path = tmp_path / "latin.trc"
    path.write_bytes(trc_text(face, names=names).encode("latin-1"))
    assert cap.read_trc(path).marker_names[0] == "Stirn_ä"
    table = cap.write_csv(tmp_path / "latin.csv", wcme.Capture(face.points, names, 50.0))
    table.write_bytes(table.read_text(encoding="utf-8").encode("latin-1"))
    assert cap.read_csv(table).marker_names[0] == "Stirn_ä"


def test_a_trc_with_more_rows_than_its_header_declares_keeps_every_row(tmp_path, face):
    """3. ``NumFrames 10`` over 30 rows: every row is read, with a warning."""
    path = tmp_path / "long.trc"
    path.write_text(trc_text(face, num_frames=10))
    with pytest.warns(UserWarning, match="NumFrames 10.*30 rows"):
        read = cap.read_trc(path)
    assert read.n_frames == face.n_frames
    np.testing.assert_allclose(read.points, face.points, atol=1e-12)


# ------------------------------------------------------------------ silently wrong


def test_unix_times_keep_full_precision(tmp_path, face, capsys):
    """4. A time column of Unix times (1.7e9 s) survives into _pose.csv, the TRC and the npz."""
    times = 1.7e9 + np.arange(face.n_frames) / 50.0
    stamped = wcme.Capture(points=face.points, marker_names=face.marker_names, frame_rate=50.0, time=times)
    source = cap.write_csv(tmp_path / "unix.csv", stamped)
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "s"), capsys)
    assert code == 0, err
    pose = pd.read_csv(tmp_path / "s_pose.csv")
    np.testing.assert_array_equal(pose["time [s]"].to_numpy(), times)
    np.testing.assert_array_equal(cap.read_trc(tmp_path / "s_stabilized.trc").times, times)
    np.testing.assert_array_equal(np.load(tmp_path / "s.npz")["time"], times)


@pytest.mark.parametrize("cell", ["inf", "-inf", "Infinity"])
def test_infinite_cells_are_refused_naming_the_cell(tmp_path, face, cell):
    """5. CSV and TRC cells holding infinity are an error (as in the npy reader), not data."""
    source = cap.write_csv(tmp_path / "take.csv", face)
    lines = source.read_text().splitlines()
    cells = lines[5].split(",")
    cells[4] = cell
    lines[5] = ",".join(cells)
    source.write_text("\n".join(lines) + "\n")
    with pytest.raises(cap.CaptureError, match=r"take\.csv.*infinite"):
        wcme.read_capture(source)
    trc = tmp_path / "take.trc"
    rows = trc_text(face).splitlines()
    cells = rows[6].split("\t")
    cells[3] = cell
    rows[6] = "\t".join(cells)
    trc.write_text("\n".join(rows) + "\n")
    with pytest.raises(cap.CaptureError, match=r"take\.trc.*infinite"):
        wcme.read_capture(trc)


def test_a_trc_with_a_gap_keeps_its_times(tmp_path, face):
    """6. Frames 11-20 absent from Frame#/Time: the times are the file's, not re-timed evenly."""
    kept = np.r_[0:10, 20:30]
    frames = kept + 1
    times = kept / 50.0
    part = wcme.Capture(points=face.points[kept], marker_names=face.marker_names, frame_rate=50.0)
    path = tmp_path / "gap.trc"
    path.write_text(trc_text(part, frames=frames, times=times))
    read = cap.read_trc(path)
    np.testing.assert_allclose(read.times, times, rtol=0, atol=1e-12)
    assert read.frame_rate == 50.0


def test_output_c3d_keeps_the_timeline(tmp_path, face, capsys):
    """7. A C3D starting at frame 101, and a CSV with dropped frames: the output C3D says the same
    times as the npz (gaps written as frames of invalid samples)."""
    shifted = wcme.Capture(
        points=face.points, marker_names=face.marker_names, frame_rate=50.0, start_time=100 / 50.0
    )
    source = cap.write_c3d(tmp_path / "late.c3d", shifted)
    assert cap.read_c3d(source).start_time == pytest.approx(2.0)
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "late"), capsys)
    assert code == 0, err
    written = cap.read_c3d(tmp_path / "late_stabilized.c3d")
    np.testing.assert_allclose(written.times, np.load(tmp_path / "late.npz")["time"], atol=1e-9)

    kept = np.r_[0:10, 15:30]
    dropped = wcme.Capture(
        points=face.points[kept], marker_names=face.marker_names, frame_rate=50.0, time=kept / 50.0
    )
    source = cap.write_csv(tmp_path / "dropped.csv", dropped)
    with pytest.warns(UserWarning, match="5 frames"):
        code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "dropped"), capsys)
    assert code == 0, err
    archive = np.load(tmp_path / "dropped.npz")
    written = cap.read_c3d(tmp_path / "dropped_stabilized.c3d")
    assert written.n_frames == 30
    np.testing.assert_allclose(written.times[kept], archive["time"], atol=1e-9)
    np.testing.assert_allclose(written.points[kept], archive["stabilized_points"], atol=1e-6)
    assert np.isnan(written.points[10:15]).all()
    trc = cap.read_trc(tmp_path / "dropped_stabilized.trc")
    np.testing.assert_allclose(trc.times, archive["time"], atol=1e-12)

    stray = dropped.time.copy()
    stray[-1] = 1e4  # far from the others: not padded with half a million invalid frames
    source = cap.write_csv(
        tmp_path / "stray.csv", wcme.Capture(dropped.points, face.marker_names, 50.0, time=stray)
    )
    with pytest.warns(UserWarning, match="too sparse to pad"):
        code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "stray"), capsys)
    assert code == 0, err
    assert cap.read_c3d(tmp_path / "stray_stabilized.c3d").n_frames == dropped.n_frames


def test_a_wild_sample_in_the_reference_frame_leaves_it_the_identity(tmp_path, face, capsys):
    """8. 1e10 in the reference frame: that sample is dropped from the reference, frame 0 is the
    identity, and the other frames are fitted normally."""
    points = face.points.copy()
    points[0, 5] = 1e10
    wild = wcme.Capture(points=points, marker_names=face.marker_names, frame_rate=50.0)
    source = cap.write_csv(tmp_path / "wild.csv", wild)
    with pytest.warns(UserWarning, match="m5.*reference"):
        code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "s"), capsys)
    assert code == 0, err
    archive = np.load(tmp_path / "s.npz")
    np.testing.assert_allclose(archive["pose_rotation"][0], np.eye(3), atol=1e-9)
    assert (archive["status"] == "ok").sum() >= face.n_frames - 1
    result = stabilization.stabilize(wild)
    np.testing.assert_allclose(result.pose()[0][0], np.eye(3), atol=1e-9)
    assert (result.status != "wild samples dropped").all()


def test_a_declared_rate_against_the_time_column_warns_and_the_times_win(tmp_path, face):
    """9. ``# frame_rate: 100`` over 0.02 s steps: a warning naming both; the time column wins."""
    source = cap.write_csv(tmp_path / "take.csv", face)
    text = source.read_text().replace("# frame_rate: 50.0", "# frame_rate: 100")
    source.write_text(text)
    with pytest.warns(UserWarning, match=r"100 Hz.*50 Hz"):
        read = wcme.read_capture(source)
    assert read.frame_rate == 50.0


# ------------------------------------------------------------------ tracebacks and wrong refusals


@pytest.mark.parametrize("n_markers", [300, 478])
def test_more_than_255_markers_are_written_to_c3d(tmp_path, rng, n_markers):
    """10. Labels beyond 255 go to POINT:LABELS2 ...; both C3D writers; read back by all readers."""
    import ezc3d

    points = rng.uniform(-0.1, 0.1, (4, n_markers, 3))
    names = [f"v{i}" for i in range(n_markers)]
    mesh = wcme.Capture(points=points, marker_names=names, frame_rate=30.0)
    streamed = tmp_path / "streamed.c3d"
    with streamed.open("wb") as handle:
        writer = cap.C3DWriter(handle, names, 30.0, 4)
        writer.write(points)
        writer.close()
    for path in (streamed, cap.write_c3d(tmp_path / "ez.c3d", mesh)):
        read = cap.read_c3d(path)
        assert read.marker_names == names
        np.testing.assert_allclose(read.points, points, atol=1e-6)
        assert ezc3d.c3d(str(path))["parameters"]["POINT"]["USED"]["value"][0] == n_markers


def test_an_npz_member_that_is_not_npy_is_refused(tmp_path):
    """11. An archive member that is not a .npy array."""
    path = tmp_path / "odd.npz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("points.txt", "hello")
    with pytest.raises(cap.CaptureError, match=r"odd\.npz.*not a \.npy array"):
        cap.read_npy(path, frame_rate=30, units="m")


def test_an_npz_with_a_bad_crc_is_refused(tmp_path, rng):
    """11. A damaged archive (CRC mismatch)."""
    path = tmp_path / "bad.npz"
    np.savez(path, points=rng.normal(size=(50, 4, 3)))
    data = bytearray(path.read_bytes())
    data[200] ^= 0xFF  # inside the stored array
    path.write_bytes(bytes(data))
    with pytest.raises(cap.CaptureError, match=r"bad\.npz.*damaged"):
        cap.read_npy(path, frame_rate=30, units="m")


def test_a_maya_key_far_from_the_rest_is_refused_before_allocating(tmp_path):
    """11. A key at t = 1e12 would need ~1e12 frames: refused by count, nothing allocated."""
    curves = []
    for axis in "XYZ":
        keys = " ".join(f"{t} {t * 0.1}" for t in range(1, 10)) + " 1000000000000 0.5"
        curves.append(
            f'createNode animCurveTL -n "Nose_translate{axis}";\n\tsetAttr -s 10 ".ktv[0:9]"  {keys};\n'
        )
    path = tmp_path / "far.ma"
    path.write_text("//Maya ASCII 2018 scene\n" + "".join(curves) + "// End of far.ma\n")
    with pytest.raises(cap.CaptureError, match=r"far\.ma.*frames"):
        cap.read_maya_ascii(path)


def test_an_interrupt_is_one_line_and_leaves_no_partial_files(tmp_path, face, capsys, monkeypatch):
    """11. Ctrl-C in the middle of a run: exit 130, one line, no .part files."""
    source = cap.write_csv(tmp_path / "take.csv", face)

    def interrupted(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cap.TRCWriter, "write", interrupted)
    try:
        code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "out" / "take"), capsys)
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt escaped from the command (a traceback for the user)")
    assert code == 130
    assert err.strip().count("\n") == 0 and "interrupted" in err
    assert os.listdir(tmp_path / "out") == []


def test_a_65535_frame_c3d_is_read(tmp_path, rng):
    """13. 65,535 frames (the largest 16-bit last frame): not refused as holding 0 frames."""
    points = rng.uniform(-0.1, 0.1, (65535, 3, 3))
    capture = wcme.Capture(points=points, marker_names=["a", "b", "c"], frame_rate=200.0)
    path = cap.write_c3d(tmp_path / "long.c3d", capture)
    with cap.C3DStream(path) as stream:
        assert stream.n_frames == 65535
        total = sum(len(chunk) for chunk in stream.chunks(20_000))
    assert total == 65535


# ------------------------------------------------------------------ files the vendors write


def test_per_marker_point_units_are_read(tmp_path, face):
    """14. POINT:UNITS holding one unit per marker (as Optotrak writes): ``mm mm mm ...``."""
    import ezc3d

    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [50.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(face.marker_names)
    c3d.add_parameter("POINT", "UNITS", ["mm"] * face.n_markers)
    data = np.ones((4, face.n_markers, face.n_frames))
    data[:3] = (face.points * 1000).transpose(2, 1, 0)
    c3d["data"]["points"] = data
    path = tmp_path / "per_marker.c3d"
    c3d.write(str(path))
    read = cap.read_c3d(path)
    np.testing.assert_allclose(read.points, face.points, atol=1e-6)

    mixed = ezc3d.c3d(str(path))
    mixed.add_parameter("POINT", "UNITS", ["m"] + ["mm"] * (face.n_markers - 1))
    mixed_path = tmp_path / "mixed.c3d"
    mixed.write(str(mixed_path))
    read = cap.read_c3d(mixed_path)
    np.testing.assert_allclose(read.points[:, 1:], face.points[:, 1:], atol=1e-6)
    np.testing.assert_allclose(read.points[:, 0], face.points[:, 0] * 1000, rtol=1e-6)


VENDOR_SAMPLES = {"Qualisys.c3d": (340, 55, 200.0), "Vicon.c3d": (580, 51, 100.0)}


def vendor_sample(name) -> Path:
    path = datasets.find_local(name)
    if path is None:
        pytest.skip(datasets.missing_reason("c3d-samples"))
    return path


@pytest.mark.parametrize("name", sorted(VENDOR_SAMPLES))
def test_vendor_c3d_samples_read_as_ezc3d_reads_them(name):
    """14. The readers read what the vendors' software writes (Qualisys, Vicon samples of ezc3d)."""
    import ezc3d

    path = vendor_sample(name)
    n_frames, n_markers, rate = VENDOR_SAMPLES[name]
    read = cap.read_c3d(path)
    assert (read.n_frames, read.n_markers, read.frame_rate) == (n_frames, n_markers, rate)
    reference = ezc3d.c3d(str(path))
    labels = [label.strip() for label in reference["parameters"]["POINT"]["LABELS"]["value"]]
    assert read.marker_names == cap.unique_labels(labels, n_markers)
    expected = reference["data"]["points"][:3].transpose(2, 1, 0) / 1000.0
    invalid = reference["data"]["meta_points"]["residuals"][0].T < 0
    expected[invalid] = np.nan
    expected[(expected == 0).all(axis=2)] = np.nan
    np.testing.assert_allclose(read.points, expected, atol=1e-9)
    np.testing.assert_array_equal(read.missing, ~np.isfinite(expected).all(axis=2))


@pytest.mark.parametrize("name", sorted(VENDOR_SAMPLES))
def test_vendor_c3d_samples_are_stabilized(tmp_path, name, capsys):
    """14. The command runs on a vendor file and its C3D output reads back with the same labels."""
    path = vendor_sample(name)
    code, _, err = run(quiet("stabilize", path, "-o", tmp_path / "s", "--formats", "npz,c3d"), capsys)
    assert code == 0, err
    written = cap.read_c3d(tmp_path / "s_stabilized.c3d")
    assert written.marker_names == cap.read_c3d(path).marker_names
    np.testing.assert_allclose(written.times, np.load(tmp_path / "s.npz")["time"], atol=1e-9)


# ------------------------------------------------------------------ smaller


def test_outputs_follow_the_umask(tmp_path, face, capsys):
    """15. Outputs are created with the permissions the umask gives, not 0600."""
    source = cap.write_csv(tmp_path / "take.csv", face)
    old = os.umask(0o022)
    try:
        code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "s"), capsys)
    finally:
        os.umask(old)
    assert code == 0, err
    for path in tmp_path.glob("s*"):
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path


@pytest.mark.parametrize("signal_number", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_termination_removes_partial_files(tmp_path, rng, signal_number):
    """15. SIGTERM / SIGHUP (and 11. SIGINT) in the middle of a long run: no hidden .part files
    are left, one line and no traceback on stderr, exit 128 + N (130 for SIGINT)."""
    n_frames = 60_000
    reference = rng.uniform(-0.08, 0.08, (41, 3))
    points = np.broadcast_to(reference, (n_frames, 41, 3)) + rng.normal(scale=1e-4, size=(n_frames, 41, 3))
    source = cap.write_c3d(
        tmp_path / "long.c3d",
        wcme.Capture(points=points, marker_names=[f"m{i}" for i in range(41)], frame_rate=200.0),
    )
    out = tmp_path / "out"
    out.mkdir()
    environment = dict(os.environ, PYTHONPATH=str(Path(cli.__file__).parents[1]))
    process = subprocess.Popen(
        [sys.executable, "-m", "wcme", "stabilize", str(source), "-o", str(out / "s"), "-q"],
        stderr=subprocess.PIPE,
        text=True,
        env=environment,
        # a background shell may start the tests with SIGINT ignored; the command gets it as a user would
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while not any(p.name.endswith(".part") for p in out.iterdir()):
        assert process.poll() is None and time.monotonic() < deadline, "the run ended too soon"
        time.sleep(0.05)
    time.sleep(0.3)
    process.send_signal(signal_number)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 128 + signal_number, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("unit", ["um", "µm", "micrometre", "micrometers", "micron"])
def test_micrometres_are_accepted(tmp_path, face, unit, capsys):
    """16. ``--units um`` and its spellings give the result in metres."""
    source = cap.write_csv(tmp_path / "take.csv", face)
    assert cap.length_unit_scale(unit) == 1e-6
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "s", "--units", unit), capsys)
    assert code == 0, err


def test_the_unknown_unit_hint_lists_every_accepted_unit():
    """16. The hint is made from the one table of units."""
    with pytest.raises(ValueError) as raised:
        cap.length_unit_scale("furlong")
    for unit in cap.LENGTH_UNITS:
        assert unit in str(raised.value)


def test_repeated_predefined_markers_are_refused(tmp_path, face, capsys):
    """17. ``--predefined M00,M00,M01`` names two markers, too few for a rigid fit."""
    source = cap.write_csv(tmp_path / "take.csv", face)
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "s", "--predefined", "m0,m0,m1"), capsys)
    assert code == 2 and "m0" in err and "more than once" in err
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "s", "--predefined", "m0,m1"), capsys)
    assert code == 2 and "at least 3" in err
    assert not list(tmp_path.glob("s*"))


def test_a_capture_whose_every_frame_fails_exits_1(tmp_path, face, capsys):
    """17. No frame besides the reference got a pose: a failed run (exit 1), outputs still written."""
    points = face.points.copy()
    points[1:, 2] = np.nan  # a predefined marker lost after the reference frame
    source = cap.write_csv(tmp_path / "take.csv", wcme.Capture(points, face.marker_names, 50.0))
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "s", "--predefined", "m0,m1,m3"), capsys)
    assert code == 0, err  # other markers are fine
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "t", "--predefined", "m0,m1,m2"), capsys)
    assert code == 1 and "no frame besides the reference got a pose" in err
    assert (tmp_path / "t.npz").exists()


def test_a_folder_of_npy_files_is_a_batch(tmp_path, face, capsys):
    """18. ``.npy`` / ``.npz`` files of a folder are captures, and the unknown-type hint names them."""
    folder = tmp_path / "tracks"
    folder.mkdir()
    np.save(folder / "a.npy", face.points)
    np.savez(folder / "b.npz", points=face.points)
    code, _, err = run(
        quiet("stabilize", folder, "-o", tmp_path / "out", "--units", "m", "--frame-rate", 50), capsys
    )
    assert code == 0, err
    assert (tmp_path / "out" / "a.npz").exists() and (tmp_path / "out" / "b.npz").exists()
    (tmp_path / "x.xyz").write_text("1 2 3\n")
    with pytest.raises(cap.CaptureError) as raised:
        wcme.read_capture(tmp_path / "x.xyz")
    for suffix in cap.FILE_SUFFIXES + cap.MESH_SUFFIXES:
        assert suffix in str(raised.value)
    assert ".npy" in cap.FILE_SUFFIXES and ".npz" in cap.FILE_SUFFIXES


def test_an_output_ending_in_a_slash_is_a_new_folder(tmp_path, face, capsys):
    """18. ``-o newdir/`` writes into newdir, not newdir.npz beside it."""
    source = cap.write_csv(tmp_path / "take.csv", face)
    code, _, err = run(quiet("stabilize", source, "-o", f"{tmp_path / 'newdir'}{os.sep}"), capsys)
    assert code == 0, err
    assert (tmp_path / "newdir" / "take.npz").exists()
    assert not (tmp_path / "newdir.npz").exists()


def test_a_glob_capture_in_a_batch_is_named_without_wildcards(tmp_path, face, capsys):
    """18. A glob pattern of meshes stabilized into a folder gives ``frame.npz``, not ``frame*.npz``."""
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    for f in range(6):
        vertices = face.points[f, :10]
        (meshes / f"frame{f:03d}.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in vertices))
    take = cap.write_csv(tmp_path / "take.csv", face)
    code, _, err = run(
        quiet("stabilize", str(meshes / "frame*.obj"), take, "-o", tmp_path / "out", "--frame-rate", 50),
        capsys,
    )
    assert code == 0, err
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert "frame.npz" in names and not any("*" in name for name in names)


def test_an_ntsc_rate_is_written_in_full(tmp_path, face):
    """18. ``DataRate 59.94005994`` is written as given, not as 59.9401."""
    rate = 60000 / 1001
    ntsc = wcme.Capture(points=face.points, marker_names=face.marker_names, frame_rate=rate)
    path = cap.write_trc(tmp_path / "ntsc.trc", ntsc)
    assert cap.read_trc(path).frame_rate == rate
    with (tmp_path / "streamed.trc").open("w") as handle:
        writer = cap.TRCWriter(handle, "streamed.trc", face.marker_names, rate, face.n_frames)
        writer.write(face.points, ntsc.times)
    assert cap.read_trc(tmp_path / "streamed.trc").frame_rate == rate


def _trc_with_header(tmp_path, face, num_frames="30", rate="50"):
    path = tmp_path / "header.trc"
    text = trc_text(face).splitlines()
    text[2] = f"{rate}\t{rate}\t{num_frames}\t41\tmm"
    path.write_text("\n".join(text) + "\n")
    return path


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda tmp, face: _trc_with_header(tmp, face, num_frames="-1"), "NumFrames -1"),
        (lambda tmp, face: _trc_with_header(tmp, face, rate="0"), "DataRate"),
    ],
)
def test_trc_header_errors_name_the_file(tmp_path, face, make, message):
    """19. TRC ``NumFrames -1`` and rate 0: errors naming the file."""
    path = make(tmp_path, face)
    with pytest.raises(cap.CaptureError, match=rf"header\.trc.*{message}"):
        cap.read_trc(path)


def test_an_object_npz_member_names_the_file(tmp_path):
    """19. An archive member holding Python objects."""
    path = tmp_path / "objects.npz"
    np.savez(path, points=np.array([{"a": 1}, None], dtype=object))
    with pytest.raises(cap.CaptureError, match=r"objects\.npz.*Python objects"):
        cap.read_npy(path, frame_rate=30, units="m")


def test_random_bytes_named_npy_are_not_called_python_objects(tmp_path, rng):
    """19. A file of random bytes is not an array file; the message says so and names it."""
    path = tmp_path / "noise.npy"
    path.write_bytes(rng.bytes(4096))
    with pytest.raises(cap.CaptureError, match=r"noise\.npy.*not a \.npy") as raised:
        cap.read_npy(path, frame_rate=30, units="m")
    assert "Python objects" not in str(raised.value)


def test_a_c3d_whose_first_frame_is_after_its_last_names_the_file(tmp_path, face):
    """19. Header first frame 50, last frame 10."""
    path = cap.write_c3d(tmp_path / "order.c3d", face)
    data = bytearray(path.read_bytes())
    data[6:10] = np.array([50, 10], dtype="<u2").tobytes()
    path.write_bytes(bytes(data))
    with pytest.raises(cap.CaptureError, match=r"order\.c3d.*first frame 50 after last frame"):
        cap.read_c3d(path)


def test_a_full_disk_names_the_file(tmp_path, face, capsys, monkeypatch):
    """19. ``[Errno 28]`` from a write says which output could not be written."""
    source = cap.write_csv(tmp_path / "take.csv", face)

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(cap.TRCWriter, "write", full)
    code, _, err = run(quiet("stabilize", source, "-o", tmp_path / "out" / "take"), capsys)
    assert code == 1 and "take_stabilized.trc" in err and "No space left" in err
    assert os.listdir(tmp_path / "out") == []
