"""Wide marker tables (``.csv``), one row per frame: the reader and the writer."""

from __future__ import annotations

import csv
import io
import math
import re
import warnings
from pathlib import Path

import numpy as np

from ._types import (
    Capture,
    CaptureWarning,
    _check_file,
    _fail,
    _read_text,
    _refuse_infinite,
    _scale_or_fail,
    length_unit_scale,
)

#: Relative difference between a declared frame rate and a time column's beyond which
#: :func:`read_csv` warns (the time column wins).
RATE_TOLERANCE = 1e-3


_AXIS_SUFFIX = re.compile(r"^(?P<marker>.+?)[ _.:]?(?P<axis>[XYZxyz])$")
_TIME_COLUMNS = ("time", "time [s]", "time_s", "t")
_FRAME_COLUMNS = ("frame", "frame#", "frame_index")


_UNIT_KEYS = ("units", "unit", "length_unit", "length unit", "length_units")
_RATE_KEYS = ("frame_rate", "frame rate", "framerate", "rate", "fps")
_METADATA = re.compile(r"^#\s*(?P<key>[^:=]+?)\s*[:=]\s*(?P<value>.*?)\s*$")


def read_csv(path: str | Path, *, units: str | None = None, frame_rate: float | None = None) -> Capture:
    """Read a wide CSV marker table.

    Accepted layout (one row per frame, comma or semicolon separated, UTF-8
    with or without a byte-order mark, or Latin-1)::

        # units: mm            <- optional metadata lines starting with '#',
        # frame_rate: 60       <-   "key: value" or "key = value"
        frame,time,Nose_x,Nose_y,Nose_z,Chin_x,Chin_y,Chin_z
        0,0.0,1.5,2.0,3.1,,,   <- empty cells (or NaN) are missing samples

    * ``frame`` (optional) is ignored; ``time`` (optional) is in seconds and,
      when present, gives every frame's time (it need not be evenly spaced,
      so frames dropped from a table keep their times);
    * every other column is one coordinate, named ``<marker><sep><axis>``
      with ``sep`` one of ``_ . : space`` or nothing, and ``axis`` x, y or z
      (either case); each marker needs all three, in any column order;
    * the length unit comes from the ``units`` argument, else a ``# units:``
      (or ``# unit:``) line, else metres; an unknown unit is an error;
    * with a ``time`` column, the frame rate is its median spacing: a
      ``frame_rate`` argument or ``# frame_rate:`` line that differs from it
      by more than :data:`RATE_TOLERANCE` gets a :class:`CaptureWarning`, and
      the time column wins; without one, the rate comes from the
      ``frame_rate`` argument, else the metadata;
    * an infinite cell (``inf``) is an error: missing samples are empty or NaN.

    Raises
    ------
    CaptureError
        Columns that are not marker coordinates, a marker missing an axis, a
        row with a different number of cells than the header (a truncated
        file), a cell that is not a number, an unknown unit, a time column
        that does not increase, or no way to know the frame rate.
    """
    path = _check_file(path)
    metadata, header, rows, delimiter = {}, None, [], ","
    with io.StringIO(_read_text(path), newline="") as handle:
        lines = iter(handle)
        for header_line, line in enumerate(lines, 1):  # noqa: B007 (read after the loop)
            stripped = line.strip()
            if not stripped:
                continue
            if stripped.startswith("#"):
                match = _METADATA.match(stripped)
                if match:
                    metadata[match.group("key").strip().lower()] = match.group("value").strip("\"' ")
                continue
            delimiter = ";" if stripped.count(";") > stripped.count(",") else ","
            header = [cell.strip() for cell in next(csv.reader([stripped], delimiter=delimiter))]
            break
        if header is not None:
            for line_number, row in enumerate(csv.reader(lines, delimiter=delimiter), header_line + 1):
                if not row or not "".join(row).strip():
                    continue
                if len(row) != len(header):
                    raise _fail(
                        path,
                        f"line {line_number} has {len(row)} cells but the header "
                        f"has {len(header)} (truncated file, or a delimiter other "
                        f"than {delimiter!r}?)",
                    )
                rows.append(row)
    if header is None:
        raise _fail(path, "has no header row")
    if len(header) < 3:
        raise _fail(
            path,
            f"its header has {len(header)} column(s) ({','.join(header)[:60]!r}); "
            "columns must be separated by ',' or ';'",
        )
    if not rows:
        raise _fail(path, "has a header but no frames")
    try:
        table = np.array([[float(c) if c.strip() else np.nan for c in row] for row in rows])
    except ValueError:
        bad = next(c for row in rows for c in row if c.strip() and not _is_float(c))
        raise _fail(
            path,
            f"holds a cell that is not a number ({bad[:30]!r}); use '.' as the "
            "decimal mark and ',' or ';' between cells",
        ) from None
    _refuse_infinite(path, table, lambda r, c: f"the row of frame {r} (column {header[c]!r})")

    time_column = None
    markers: dict[str, dict[int, int]] = {}
    for column, name in enumerate(header):
        lowered = name.lower()
        if lowered in _TIME_COLUMNS:
            time_column = column
            continue
        if lowered in _FRAME_COLUMNS:
            continue
        match = _AXIS_SUFFIX.match(name)
        if match is None:
            raise _fail(path, f"column {name!r} is not <marker>_x|y|z, time or frame")
        axes = markers.setdefault(match.group("marker"), {})
        axis = "xyz".index(match.group("axis").lower())
        if axis in axes:
            raise _fail(path, f"marker {match.group('marker')!r} has two {'xyz'[axis]} columns")
        axes[axis] = column
    if not markers:
        raise _fail(path, "has no marker columns (<marker>_x, <marker>_y, <marker>_z)")
    for marker, axes in markers.items():
        if len(axes) != 3:
            raise _fail(
                path,
                f"marker {marker!r} lacks a column for "
                + "/".join("xyz"[a] for a in range(3) if a not in axes),
            )
    columns = np.array([[axes[a] for a in range(3)] for axes in markers.values()])
    declared_unit = next((metadata[key] for key in _UNIT_KEYS if key in metadata), None)
    scale = _scale_or_fail(units or declared_unit or "m", path)
    points = table[:, columns] * scale
    declared_rate = next((metadata[key] for key in _RATE_KEYS if key in metadata), None)
    if frame_rate is None and declared_rate is not None:
        try:
            frame_rate = float(declared_rate)
        except ValueError:
            raise _fail(path, f"frame_rate {declared_rate!r} is not a number") from None
    times = None
    start_time = 0.0
    if time_column is not None:
        times = table[:, time_column]
        if not np.isfinite(times).all():
            raise _fail(path, "its time column has empty or non-numeric cells; fill them or drop the column")
        spacing = np.diff(times)
        if not np.all(spacing > 0):
            row = int(np.flatnonzero(spacing <= 0)[0]) + 1
            raise _fail(
                path, f"its time column does not increase at frame {row}; sort the rows or drop the column"
            )
        start_time = float(times[0])
        if spacing.size:
            column_rate = float(np.round(1.0 / float(np.median(spacing)), 6))
            if frame_rate is not None and abs(frame_rate - column_rate) > RATE_TOLERANCE * column_rate:
                given = "frame_rate=" if declared_rate is None or frame_rate != float(declared_rate) else ""
                warnings.warn(
                    f"{path.name}: {given or 'its frame_rate line says '}{frame_rate:g} Hz but its time "
                    f"column is spaced at {column_rate:g} Hz; the time column wins (each frame keeps "
                    "its time, and the rate written to outputs is the time column's)",
                    CaptureWarning,
                    stacklevel=2,
                )
            frame_rate = column_rate
        elif frame_rate is None:
            raise _fail(path, "has a single frame and no '# frame_rate:' line; pass frame_rate=")
    if frame_rate is None:
        raise _fail(path, "gives no frame rate (no time column or '# frame_rate:' line); pass frame_rate=")
    return Capture(
        points=points,
        marker_names=list(markers),
        frame_rate=frame_rate,
        source=path.name,
        start_time=start_time,
        time=times,
    )


def _is_float(text) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def write_csv(path: str | Path, capture: Capture, *, units: str = "m") -> Path:
    """Write a capture as a wide CSV table in the layout :func:`read_csv` reads."""
    scale = length_unit_scale(units)
    path = Path(path)
    values = (capture.points / scale).reshape(capture.n_frames, -1)
    with path.open("w", newline="", encoding="utf-8") as handle:
        handle.write(f"# units: {units}\n# frame_rate: {capture.frame_rate!r}\n")
        writer = csv.writer(handle)
        writer.writerow(
            ["frame", "time"] + [f"{name}_{axis}" for name in capture.marker_names for axis in "xyz"]
        )
        for f, time in enumerate(capture.times):
            writer.writerow(
                [f, repr(float(time))] + ["" if not math.isfinite(v) else repr(float(v)) for v in values[f]]
            )
    return path
