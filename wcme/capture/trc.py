"""Track Row Column marker tables (``.trc``): the reader and the writers (a chunk at a time too)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ._types import (
    Capture,
    CaptureWarning,
    _check_file,
    _fail,
    _read_text,
    _refuse_infinite,
    _scale_or_fail,
    length_unit_scale,
    unique_labels,
    zeros_as_missing,
)


def read_trc(path: str | Path, *, units: str | None = None) -> Capture:
    """Read a TRC (Track Row Column) marker table.

    Layout (tab separated): a ``PathFileType`` line; a line of header names
    (``DataRate CameraRate NumFrames NumMarkers Units ...``) and a line of
    their values; a line ``Frame# Time <marker> <blank> <blank> <marker> ...``;
    a line ``<blank> <blank> X1 Y1 Z1 X2 ...``; then one row per frame. Empty
    cells are missing samples (NaN).

    The ``Time`` column gives every frame's time, so a table with frames left
    out keeps their times (gaps in ``Frame#``/``Time`` are not re-timed). Every
    row is read: when there are more rows than ``NumFrames`` says, a
    :class:`CaptureWarning` says so. The text is UTF-8, or Latin-1 (what
    older Windows tools write) when it is not valid UTF-8.

    Raises
    ------
    CaptureError
        A header that is not TRC, a frame rate that is not positive, a negative
        frame count, marker count not matching the header, fewer rows than the
        header declares or a row with too few cells (truncated file), a cell
        that is not a number or is infinite.
    """
    path = _check_file(path)
    lines = _read_text(path).splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise _fail(path, "is not a TRC file (its first line should start with PathFileType)")
    keys = [k.strip() for k in lines[1].split("\t")]
    values = [v.strip() for v in lines[2].split("\t")]
    header = dict(zip(keys, values))
    try:
        rate = float(header.get("DataRate") or header["CameraRate"])
        n_frames = int(header["NumFrames"])
        n_markers = int(header["NumMarkers"])
    except (KeyError, ValueError):
        raise _fail(path, "its header lacks DataRate, NumFrames or NumMarkers") from None
    if not (math.isfinite(rate) and rate > 0):
        raise _fail(
            path, f"its header gives DataRate {header.get('DataRate')!r}; a positive rate in Hz is needed"
        )
    if n_frames < 0 or n_markers < 1:
        raise _fail(
            path,
            f"its header gives NumFrames {n_frames} and NumMarkers {n_markers}; "
            "they must count the rows and markers of the table",
        )
    names = [n.strip() for n in lines[3].split("\t")[2:] if n.strip()]
    if len(names) != n_markers:
        raise _fail(path, f"header declares {n_markers} markers but names {len(names)}")
    names = unique_labels(names, n_markers)
    scale = _scale_or_fail(units or header.get("Units", "mm"), path)
    rows = [line for line in lines[5:] if line.strip()]
    if len(rows) < n_frames:
        raise _fail(path, f"holds {len(rows)} frames but its header declares {n_frames} (truncated file?)")
    if len(rows) > n_frames:
        warnings.warn(
            f"{path.name}: its header says NumFrames {n_frames} but the table has {len(rows)} rows; "
            "every row is read",
            CaptureWarning,
            stacklevel=2,
        )
        n_frames = len(rows)
    table = np.full((n_frames, 2 + 3 * n_markers), np.nan)
    for r, row in enumerate(rows[:n_frames]):
        cells = row.split("\t")
        # Short rows inside the table are padded (some writers drop trailing empty cells);
        # a short last row is a file cut off mid-row.
        if len(cells) < 2 + 3 * n_markers and r == len(rows) - 1:
            raise _fail(path, f"the last row has {len(cells)} of {2 + 3 * n_markers} cells (truncated file?)")
        try:
            numbers = [float(c) if c.strip() else np.nan for c in cells[: 2 + 3 * n_markers]]
        except ValueError:
            raise _fail(path, f"row {r + 6} holds a cell that is not a number") from None
        table[r, : len(numbers)] = numbers
    _refuse_infinite(path, table, lambda r, c: f"row {r + 6}, column {c + 1}")
    points = zeros_as_missing(table[:, 2:].reshape(n_frames, n_markers, 3) * scale)
    start_time = float(table[0, 1]) if n_frames and np.isfinite(table[0, 1]) else 0.0
    times = table[:, 1]
    if not (np.isfinite(times).all() and np.all(np.diff(times) > 0)):
        times = None  # no usable Time column: evenly spaced from the first time
    return Capture(
        points=points,
        marker_names=names,
        frame_rate=rate,
        source=path.name,
        start_time=start_time,
        time=times,
    )


class TRCWriter:
    """Write a TRC table a chunk of frames at a time (the layout of :func:`write_trc`).

    Parameters
    ----------
    handle : text file opened for writing
    name : str, the file name written in the first line
    marker_names : list of str
    frame_rate : float, Hz
    n_frames : int, the number of frames that will be written
    units : str, the length unit of the table (values are converted to it)
    first_frame : int, the number of the first frame (``OrigDataStartFrame``)
    """

    def __init__(
        self,
        handle,
        name,
        marker_names,
        frame_rate: float,
        n_frames: int,
        *,
        units: str = "mm",
        first_frame: int = 1,
    ):
        self.handle = handle
        self.scale = length_unit_scale(units)
        self.n_markers = len(marker_names)
        self.written = 0
        rate = repr(float(frame_rate))
        handle.write(
            "\n".join(
                [
                    f"PathFileType\t4\t(X/Y/Z)\t{name}",
                    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate"
                    "\tOrigDataStartFrame\tOrigNumFrames",
                    f"{rate}\t{rate}\t{n_frames}\t{self.n_markers}\t{units}\t{rate}\t{int(first_frame)}"
                    f"\t{n_frames}",
                    "Frame#\tTime\t" + "\t".join(f"{n}\t\t" for n in marker_names).rstrip("\t"),
                    "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, self.n_markers + 1)),
                ]
            )
            + "\n"
        )

    def write(self, points: ArrayLike, times: ArrayLike, frames: ArrayLike | None = None) -> None:
        """Append frames: ``(k, N, 3)`` points in metres (NaN = empty cell), ``(k,)`` times in s
        (written in full precision), and optionally their ``(k,)`` frame numbers (default
        counting on from 1)."""
        values = (np.asarray(points, dtype=float) / self.scale).reshape(len(points), -1)
        row = "%d\t%r\t"
        numbers = (
            np.arange(self.written + 1, self.written + 1 + len(values))
            if frames is None
            else np.asarray(frames, dtype=np.int64)
        )
        formatted = _g9_cells(values)
        if formatted is None:
            formatted = [""] * len(values), np.zeros(len(values), bool)
        bodies, exact = formatted
        for i in np.flatnonzero(~exact):  # rows left to Python (all of them without numba)
            bodies[i] = "\t".join("" if v != v else f"{v:.9g}" for v in values[i].tolist())
        text = "\n".join(
            row % (n, t) + body
            for n, t, body in zip(numbers.tolist(), np.asarray(times, float).tolist(), bodies)
        )
        self.handle.write(text + "\n")
        self.written += len(values)


#: 10**0 .. 10**22, the powers of ten that float64 holds exactly.
_POWERS_OF_TEN = 10.0 ** np.arange(23)


def _g9_rows_kernel(values, powers, out, exact):
    """Write the rows of ``values`` (k, c) into ``out`` (uint8) as Python's ``"%.9g"`` cells,
    tab separated, each row ended by a newline, NaN as an empty cell; returns the bytes written.

    ``exact[r]`` is set False for a row holding a cell this does not format (an infinity, a
    magnitude outside 1e-14 .. 1e31, or a 9th digit within 1e-6 of a rounding tie, about one
    cell in a million: one rounding error of the scaling, <= 1.2e-7, could not move a value
    across a tie farther away); such rows are to be formatted by Python. Compiled with numba.
    """
    k, c = values.shape
    digits = np.zeros(9, np.int64)
    at = 0
    for r in range(k):
        for j in range(c):
            if j:
                out[at] = 9  # tab
                at += 1
            v = values[r, j]
            if v != v:  # NaN: an empty cell
                continue
            if np.copysign(1.0, v) < 0:
                out[at] = 45  # -
                at += 1
            a = abs(v)
            if a == 0.0:
                out[at] = 48
                at += 1
                continue
            if not (1e-14 <= a < 1e31):
                exact[r] = False
                continue
            e = int(np.floor(np.log10(a)))
            scaled, m, ok = 0.0, 0.0, False
            for _ in range(3):  # the decimal exponent of the value rounded to 9 digits
                shift = 8 - e
                scaled = a * powers[shift] if shift >= 0 else a / powers[-shift]
                m = np.rint(scaled)
                if m >= 1e9:
                    e += 1
                elif m < 1e8:
                    e -= 1
                else:
                    ok = True
                    break
            if not ok or abs(scaled - np.floor(scaled) - 0.5) < 1e-6:
                exact[r] = False
                continue
            mantissa = np.int64(m)
            kept = 9
            for i in range(8, -1, -1):
                digits[i] = mantissa % 10
                mantissa //= 10
            while kept > 1 and digits[kept - 1] == 0:
                kept -= 1
            if -4 <= e < 9:
                if e >= 0:
                    for i in range(e + 1):
                        out[at] = 48 + digits[i]
                        at += 1
                    if kept > e + 1:
                        out[at] = 46  # .
                        at += 1
                        for i in range(e + 1, kept):
                            out[at] = 48 + digits[i]
                            at += 1
                else:
                    out[at] = 48
                    out[at + 1] = 46
                    at += 2
                    for _ in range(-e - 1):
                        out[at] = 48
                        at += 1
                    for i in range(kept):
                        out[at] = 48 + digits[i]
                        at += 1
            else:
                out[at] = 48 + digits[0]
                at += 1
                if kept > 1:
                    out[at] = 46
                    at += 1
                    for i in range(1, kept):
                        out[at] = 48 + digits[i]
                        at += 1
                out[at] = 101  # e
                out[at + 1] = 45 if e < 0 else 43
                size = abs(e)
                out[at + 2] = 48 + size // 10
                out[at + 3] = 48 + size % 10
                at += 4
        out[at] = 10  # newline
        at += 1
    return at


_G9_COMPILED = None


def _g9_cells(values: np.ndarray) -> tuple[list, np.ndarray] | None:
    """Rows of a ``(k, c)`` array as tab-separated ``"%.9g"`` cells (NaN: an empty cell), the
    text Python's ``%`` gives, by a numba kernel (:func:`_g9_rows_kernel`; several times faster
    than Python's formatting). Returns ``(rows, exact)``, where rows not ``exact`` are to be
    formatted by Python; None without numba.
    """
    global _G9_COMPILED
    if _G9_COMPILED is None:
        try:
            import numba
        except ImportError:  # numba is optional (pip install wcme[fast])
            _G9_COMPILED = False
        else:
            _G9_COMPILED = numba.njit(cache=True, nogil=True)(_g9_rows_kernel)
    if _G9_COMPILED is False:
        return None
    values = np.ascontiguousarray(values, dtype=np.float64)
    k, c = values.shape
    out = np.empty(k * (17 * c + 1) + 1, np.uint8)
    exact = np.ones(k, bool)
    length = _G9_COMPILED(values, _POWERS_OF_TEN, out, exact)
    return out[:length].tobytes().decode("ascii").split("\n")[:k], exact


def write_trc(path: str | Path, capture: Capture, *, units: str = "mm") -> Path:
    """Write a capture as a TRC table (tab separated, NaN as empty cells); see :func:`read_trc`."""
    scale = length_unit_scale(units)
    path = Path(path)
    n_frames, n_markers = capture.n_frames, capture.n_markers
    rate = repr(float(capture.frame_rate))
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{rate}\t{rate}\t{n_frames}\t{n_markers}\t{units}\t{rate}\t1\t{n_frames}",
        "Frame#\tTime\t" + "\t".join(f"{name}\t\t" for name in capture.marker_names).rstrip("\t"),
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, n_markers + 1)),
    ]
    values = capture.points / scale
    for f, time in enumerate(capture.times):
        cells = ["" if not math.isfinite(v) else repr(float(v)) for v in values[f].ravel()]
        lines.append(f"{f + 1}\t{float(time)!r}\t" + "\t".join(cells))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
