"""The decisions of the capture readers and writers, each pinned by a test that fails when the
decision is changed: C3D's invalid flag (a negative residual) on reading and on writing, as
another C3D program sees it, and the caller's ``units=`` over the file's unit for every reader."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import trimesh

import wcme
from wcme import capture as cap

ezc3d = pytest.importorskip("ezc3d", reason="the C3D tests need ezc3d: pip install ezc3d")
c3d = pytest.importorskip("c3d", reason="the C3D tests need the c3d package: pip install c3d")

NAMES = ["A", "B", "C"]


def _points(seed=0, n_frames=5):
    """(F, 3, 3) marker positions in metres, none near the origin."""
    rng = np.random.default_rng(seed)
    return 0.5 + rng.uniform(-0.1, 0.1, (n_frames, len(NAMES), 3))


def _write_stream_c3d(path, points, units="mm"):
    """A C3D file written by :class:`wcme.capture.C3DWriter` (what ``wcme stabilize`` writes)."""
    with open(path, "wb") as handle:
        writer = cap.C3DWriter(handle, NAMES, 60.0, len(points), units=units)
        writer.write(points)
        writer.close()
    return path


# --- C3D: a negative residual marks a sample invalid ----------------------------------------------


def test_invalid_sample_with_real_coordinates_is_read_as_missing(tmp_path):
    """C3D's invalid flag is the residual's sign, not the coordinates: a sample flagged
    invalid whose coordinates are real numbers (not 0, 0, 0) is still missing."""
    points = _points()
    path = _write_stream_c3d(tmp_path / "take.c3d", points)
    with open(path, "rb") as handle, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found in file"
        data_block = int(c3d.Reader(handle).header.data_block)
    frame, marker = 2, 1
    offset = (data_block - 1) * 512 + (frame * len(NAMES) + marker) * 16 + 12  # x, y, z, residual
    data = bytearray(path.read_bytes())
    data[offset : offset + 4] = np.float32(-1.0).tobytes()
    path.write_bytes(bytes(data))
    # another C3D program agrees that the sample is invalid while its coordinates are real
    other = ezc3d.c3d(str(path))
    assert np.isnan(other["data"]["points"][:3, marker, frame]).all()
    back = wcme.read_capture(path)
    assert np.isnan(back.points[frame, marker]).all()
    expected = points.copy()
    expected[frame, marker] = np.nan
    np.testing.assert_allclose(back.points, expected, atol=1e-6)


@pytest.mark.parametrize("write", ["stream", "ezc3d"])
def test_written_missing_samples_are_invalid_for_ezc3d(tmp_path, write):
    """A missing sample is written with C3D's invalid flag, so other programs see no marker
    there (not a valid marker at the origin)."""
    points = _points()
    points[3, 0] = np.nan
    path = tmp_path / "take.c3d"
    if write == "stream":
        _write_stream_c3d(path, points)
    else:
        capture = wcme.Capture(points=points, marker_names=NAMES, frame_rate=60.0, source="test")
        cap.write_c3d(path, capture)
    other = ezc3d.c3d(str(path))
    read = other["data"]["points"][:3].transpose(2, 1, 0) / 1000.0  # (F, N, 3), mm in the file
    valid = np.ones(points.shape[:2], bool)
    valid[3, 0] = False
    assert np.isnan(read[3, 0]).all()
    np.testing.assert_allclose(read[valid], points[valid], atol=1e-6)
    # the flag itself, as stored: a negative residual for the missing sample only
    with open(path, "rb") as handle, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found in file"
        residuals = np.array([frame[:, 3] for _, frame, _ in c3d.Reader(handle).read_frames()])
    assert residuals[3, 0] < 0
    assert (residuals[valid] >= 0).all()


# --- units=: the caller's unit overrides the file's, for every reader -----------------------------


def _maya_scene(values, linear):
    """A Maya ASCII scene with one animCurveTL per marker axis, keys at frames 0..F-1 (film)."""
    lines = ["//Maya ASCII 2017ff05 scene", f"currentUnit -l {linear} -a degree -t film;"]
    for index, name in enumerate(NAMES):
        lines.append(f'createNode transform -n "{name}";')
        for axis, letter in enumerate("XYZ"):
            curve = f"{name}_translate{letter}"
            pairs = " ".join(f"{float(t)!r} {float(v)!r}" for t, v in enumerate(values[:, index, axis]))
            lines += [
                f'createNode animCurveTL -n "{curve}";',
                f'\tsetAttr -s {len(values)} ".ktv";',
                f'\tsetAttr ".ktv[0:{len(values) - 1}]"  {pairs};',
            ]
    for name in NAMES:
        lines += [f'connectAttr "{name}_translate{a}.o" "{name}.t{a.lower()}";' for a in "XYZ"]
    lines.append("// End of take.ma")
    return "\n".join(lines) + "\n"


def _write(kind, folder, points):
    """A file of ``kind`` holding ``points`` (metres) with its numbers in mm, where it can say so.

    Returns the path and the numbers as stored, (F, N, 3).
    """
    capture = wcme.Capture(points=points, marker_names=NAMES, frame_rate=60.0, source="test")
    stored = points * 1000.0
    if kind == "c3d":
        return cap.write_c3d(folder / "take.c3d", capture, units="mm"), stored
    if kind == "trc":
        return cap.write_trc(folder / "take.trc", capture, units="mm"), stored
    if kind == "csv":
        return cap.write_csv(folder / "take.csv", capture, units="mm"), stored
    if kind == "maya":
        path = folder / "take.ma"
        path.write_text(_maya_scene(stored, "millimeter"))
        return path, stored
    if kind == "npy":  # an array file declares no unit; units= is its only source
        path = folder / "take.npy"
        np.save(path, stored)
        return path, stored
    if kind == "mesh":  # mesh files declare no unit; the default is metres
        folder = folder / "meshes"
        folder.mkdir()
        faces = np.array([[0, 1, 2]])
        for index, frame in enumerate(stored):
            trimesh.Trimesh(frame, faces, process=False).export(folder / f"frame{index + 1}.obj")
        return folder, stored
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["c3d", "trc", "csv", "maya", "npy", "mesh"])
@pytest.mark.parametrize("units, metres", [("cm", 0.01), ("m", 1.0), ("in", 0.0254)])
def test_units_argument_overrides_the_file_for_every_reader(tmp_path, kind, units, metres):
    path, stored = _write(kind, tmp_path, _points())
    back = wcme.read_capture(path, units=units, frame_rate=60.0)
    np.testing.assert_allclose(back.points, stored * metres, rtol=1e-6)
