"""Streaming input and output: floating-point C3D files read in bulk give what the frame-by-frame
reader gives; TRC cells formatted by the compiled kernel are the text Python writes."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from wcme import capture as cap
from wcme.capture import trc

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


def python_trc_rows(values):
    """The marker cells of a TRC row as Python's "%.9g" writes them (NaN: empty)."""
    return ["\t".join("" if np.isnan(v) else f"{v:.9g}" for v in row) for row in values.tolist()]


def tricky_values(rng):
    """Values at the edges of "%.9g": ties of the 9th digit, powers of ten, the switch to the
    exponent form (1e-4 and 1e9), signed zeros, infinities, NaN, subnormals, large exponents."""
    edges = [0.0, -0.0, 1.0, 10.0, 100.0, 1e8, 1e9, 999999999.5, 999999999.4, 9.9999999995e-5]
    edges += [1e-4, 1e-5, 123456789.0, 1234567890.0, -1e-14, 1e30, 1e31, np.inf, -np.inf, np.nan]
    edges += [5e-324, 1.7976931348623157e308, 0.5, 2.5, 0.125, 1.0000000005, 0.00012345678949999]
    rows = [
        rng.normal(scale=80.0, size=(300, 123)),  # millimetres of a face
        rng.normal(size=(300, 40)) * 10.0 ** rng.integers(-16, 33, size=(300, 40)),
        np.round(rng.normal(scale=100.0, size=(300, 40)), 3),
        rng.integers(-(10**6), 10**6, size=(300, 40)) / 8.0,  # exact binary fractions
        np.array(edges)[None, :],
    ]
    rows[0][rng.random(rows[0].shape) < 0.01] = np.nan
    return rows


def test_trc_cells_are_python_s_g9(rng):
    pytest.importorskip("numba", reason="the TRC kernel needs numba (environment.txt)")
    done = []
    for values in tricky_values(rng):
        bodies, exact = trc._g9_cells(values)
        expected = python_trc_rows(values)
        assert [b for b, ok in zip(bodies, exact) if ok] == [e for e, ok in zip(expected, exact) if ok]
        done.extend(exact)
    assert np.mean(done) > 0.5  # the kernel does the work
    edges = np.array([[0.0, -0.0, 1.0, 1e-4, 9.9999999995e-5, 1e9, 123456789.0, 0.125, np.nan, 2.5]])
    bodies, exact = trc._g9_cells(edges)
    assert exact.all() and bodies == python_trc_rows(edges)


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "python"])
def test_trc_writer_writes_python_s_g9_in_every_row(rng, tmp_path, monkeypatch, kernel):
    """Rows the kernel leaves to Python are written too, in their place; without numba, every
    row is written by Python."""
    if not kernel:
        monkeypatch.setattr(trc, "_G9_COMPILED", False)
    values = np.concatenate([np.pad(v, ((0, 0), (0, 123 - v.shape[1]))) for v in tricky_values(rng)])
    values = values[:, :123].reshape(len(values), 41, 3)
    path = tmp_path / "t.trc"
    with path.open("w", encoding="utf-8") as handle:
        writer = cap.TRCWriter(handle, "t.trc", [f"m{i}" for i in range(41)], 100.0, len(values), units="m")
        writer.write(values[:500], np.arange(500) / 100.0)
        writer.write(values[500:], np.arange(500, len(values)) / 100.0)
    rows = path.read_text(encoding="utf-8").splitlines()[5:]
    assert len(rows) == len(values)
    cells = python_trc_rows(values.reshape(len(values), -1))
    times = np.arange(len(values)) / 100.0
    # times are written in full (repr), the marker cells as Python's %.9g
    assert rows == [f"{i + 1}\t{t!r}\t{c}" for i, (t, c) in enumerate(zip(times.tolist(), cells))]
