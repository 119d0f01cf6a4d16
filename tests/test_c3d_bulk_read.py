"""Floating-point C3D files are read in bulk, and give what the frame-by-frame reader gives."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from wcme import capture as cap

N_MARKERS, N_FRAMES = 5, 20


@pytest.fixture
def c3d_with_analogs(tmp_path, rng):
    """A float C3D (ezc3d) with two analog channels at twice the point rate, and residual words
    at the edges of "invalid": -0.5 (valid: cast to an integer it is 0), -1 and -2 (invalid),
    NaN and infinity (invalid)."""
    ezc3d = pytest.importorskip("ezc3d", reason="writing the test file needs ezc3d (environment.txt)")
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(f"m{i}" for i in range(N_MARKERS))
    c3d["parameters"]["ANALOG"]["RATE"]["value"] = [200.0]
    c3d["parameters"]["ANALOG"]["LABELS"]["value"] = ("a0", "a1")
    points = np.ones((4, N_MARKERS, N_FRAMES))
    points[:3] = rng.normal(scale=100.0, size=(3, N_MARKERS, N_FRAMES))
    c3d["data"]["points"] = points
    c3d["data"]["analogs"] = rng.normal(size=(1, 2, 2 * N_FRAMES))
    path = tmp_path / "analogs.c3d"
    c3d.write(str(path))
    data = bytearray(path.read_bytes())
    data_block = struct.unpack("<H", data[16:18])[0]
    frame_bytes = 4 * (4 * N_MARKERS + 2 * 2)
    for (frame, marker), residual in {
        (1, 0): -0.5,
        (2, 1): -1.0,
        (3, 2): -2.0,
        (4, 3): float("nan"),
        (5, 4): float("inf"),
    }.items():
        offset = (data_block - 1) * 512 + frame * frame_bytes + (4 * marker + 3) * 4
        data[offset : offset + 4] = struct.pack("<f", residual)
    path.write_bytes(bytes(data))
    return path


def test_float_c3d_is_read_in_bulk(c3d_with_analogs):
    with cap.C3DStream(c3d_with_analogs) as stream:
        assert stream._float_layout() == (4 * (4 * N_MARKERS + 4), np.dtype("<f4"))


def test_bulk_read_gives_the_frame_by_frame_read(c3d_with_analogs, monkeypatch):
    with cap.C3DStream(c3d_with_analogs) as stream:
        bulk = np.concatenate(list(stream.chunks(7)))
    monkeypatch.setattr(cap.C3DStream, "_float_layout", lambda self: None)
    with cap.C3DStream(c3d_with_analogs) as stream:
        frame_by_frame = np.concatenate(list(stream.chunks(7)))
    np.testing.assert_array_equal(bulk, frame_by_frame)
    missing = np.isnan(bulk).any(axis=2)
    assert not missing[1, 0]  # residual -0.5 is valid, as in c3d.Reader
    assert missing[2, 1] and missing[3, 2] and missing[4, 3] and missing[5, 4]
    assert missing.sum() == 4
