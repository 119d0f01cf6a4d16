"""Reading and writing marker captures: Maya ASCII, C3D, TRC, CSV and mesh sequences.

:func:`read_capture` reads any supported file into a :class:`Capture` with
points in metres, one name per marker and the frame rate in Hz, dispatching
on the file type:

``.ma``
    Maya ASCII scenes in which every marker has three ``animCurveTL`` nodes
    (its ``translateX|Y|Z`` curves), as in the AnimFace clips
    (:mod:`wcme.datasets`). The scene's ``currentUnit -l`` (linear unit) and
    ``-t`` (time unit) are honoured. See :func:`read_maya_ascii`.
``.c3d``
    C3D marker files, read with the ``c3d`` package (frame by frame for long
    captures, :class:`C3DStream`); the ``POINT:UNITS`` parameter is
    honoured (also as one entry per marker), ``POINT:LABELS2``... continue
    the labels past 255. See :func:`read_c3d`.
``.trc``
    Track Row Column marker tables (the OpenSim / Motion Analysis layout).
    See :func:`read_trc`.
``.csv``
    Wide marker tables, one row per frame (layout in :func:`read_csv`).
``.npy``, ``.npz``
    ``(F, N, 3)`` arrays of point tracks (no timing or unit: both are
    given). See :func:`read_npy`.
a folder, a glob pattern or a list of ``.obj`` / ``.ply`` files
    One mesh per frame with one topology, vertices exactly as listed in the
    files (OBJ parsed directly, PLY with ``trimesh`` unprocessed). See
    :func:`read_mesh_sequence`.

Missing samples become NaN (the estimators treat them as missing); an
infinite value in a table is an error. A file that cannot be read raises
:class:`CaptureError` (a ``ValueError``) naming the file and the problem; a
file that is read but disagrees with itself (a declared rate against its time
column, more TRC rows than ``NumFrames``) gets a :class:`CaptureWarning`
saying what won. Writers for C3D, TRC and CSV are here too.
"""

from __future__ import annotations

import csv
import glob
import io
import math
import re
import struct
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

#: Metres per length unit, under every spelling the readers accept (lower case).
LENGTH_UNITS = {
    "um": 1e-6,
    "µm": 1e-6,
    "μm": 1e-6,
    "micrometer": 1e-6,
    "micrometers": 1e-6,
    "micrometre": 1e-6,
    "micrometres": 1e-6,
    "micron": 1e-6,
    "microns": 1e-6,
    "mm": 1e-3,
    "millimeter": 1e-3,
    "millimeters": 1e-3,
    "millimetre": 1e-3,
    "millimetres": 1e-3,
    "cm": 1e-2,
    "centimeter": 1e-2,
    "centimeters": 1e-2,
    "centimetre": 1e-2,
    "centimetres": 1e-2,
    "m": 1.0,
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
    "km": 1e3,
    "kilometer": 1e3,
    "kilometre": 1e3,
    "in": 0.0254,
    "inch": 0.0254,
    "inches": 0.0254,
    "ft": 0.3048,
    "foot": 0.3048,
    "feet": 0.3048,
    "yd": 0.9144,
    "yard": 0.9144,
    "yards": 0.9144,
    "mi": 1609.344,
    "mile": 1609.344,
    "miles": 1609.344,
}

#: Maya's named time units, in units per second (``currentUnit -t``); ``<N>fps`` is read too.
MAYA_TIME_UNITS = {
    "game": 15.0,
    "film": 24.0,
    "pal": 25.0,
    "ntsc": 30.0,
    "show": 48.0,
    "palf": 50.0,
    "ntscf": 60.0,
    "hour": 1 / 3600,
    "min": 1 / 60,
    "sec": 1.0,
    "millisec": 1000.0,
    "2fps": 2.0,
    "3fps": 3.0,
    "4fps": 4.0,
    "5fps": 5.0,
    "6fps": 6.0,
    "8fps": 8.0,
    "10fps": 10.0,
    "12fps": 12.0,
    "16fps": 16.0,
    "20fps": 20.0,
    "40fps": 40.0,
    "75fps": 75.0,
    "80fps": 80.0,
    "100fps": 100.0,
    "120fps": 120.0,
    "125fps": 125.0,
    "150fps": 150.0,
    "200fps": 200.0,
    "240fps": 240.0,
    "250fps": 250.0,
    "300fps": 300.0,
    "375fps": 375.0,
    "400fps": 400.0,
    "500fps": 500.0,
    "600fps": 600.0,
    "750fps": 750.0,
    "1200fps": 1200.0,
    "1500fps": 1500.0,
    "2000fps": 2000.0,
    "3000fps": 3000.0,
    "6000fps": 6000.0,
    "23.976fps": 24000 / 1001,
    "29.97fps": 30000 / 1001,
    "29.97df": 30000 / 1001,
    "47.952fps": 48000 / 1001,
    "59.94fps": 60000 / 1001,
    "44100fps": 44100.0,
    "48000fps": 48000.0,
}

#: Maya's defaults when a scene declares no ``currentUnit``.
MAYA_DEFAULT_LINEAR_UNIT = "centimeter"
MAYA_DEFAULT_TIME_UNIT = "film"

#: Mesh file endings read by :func:`read_mesh_sequence`.
MESH_SUFFIXES = (".obj", ".ply")

#: Capture file endings :func:`read_capture` dispatches on (besides mesh sequences); the
#: ``wcme stabilize`` command reads every file of a folder that ends in one of them.
FILE_SUFFIXES = (".ma", ".c3d", ".trc", ".csv", ".npy", ".npz")

#: Relative difference between a declared frame rate and a time column's beyond which
#: :func:`read_csv` warns (the time column wins).
RATE_TOLERANCE = 1e-3

#: How far a key time may sit off the frame grid, as a fraction of the frame interval.
GRID_TOLERANCE = 1e-3

#: A Maya scene whose key times span more than this many times as many frames as have
#: a key is refused before its frames are allocated (a key far from the others, such as
#: one at t = 1e12, would otherwise ask for terabytes of empty frames).
MAYA_MAX_SPAN_RATIO = 10


class CaptureError(ValueError):
    """A capture file could not be read; the message names the file and the problem."""


class CaptureWarning(UserWarning):
    """A capture file was read, but something in it disagrees with itself (the message says what won)."""


@dataclass(frozen=True)
class Capture:
    """Marker (or vertex) positions over time.

    Attributes
    ----------
    points : (F, N, 3) array, metres
        Position of every marker in every frame; NaN where a sample is missing.
    marker_names : list of str
        One name per marker, in the order of ``points``' second axis.
    frame_rate : float, Hz
        Samples per second.
    source : str
        File name the capture was read from (no folders), for labels.
    start_time : float, seconds
        Time of the first frame.
    faces : (M, 3) int array or None
        Triangles, for mesh sequences (one topology for every frame).
    time : (F,) array or None, seconds
        Time of every frame when the file gives it (e.g. a CSV time column,
        which need not be evenly spaced); None: ``start_time + f / frame_rate``.
    """

    points: np.ndarray
    marker_names: list
    frame_rate: float
    source: str = ""
    start_time: float = 0.0
    faces: np.ndarray | None = field(default=None, repr=False)
    time: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        if isinstance(self.points, np.ma.MaskedArray):  # masked samples are missing
            mask = np.ma.getmaskarray(self.points)
            object.__setattr__(self, "points", np.where(mask, np.nan, self.points.data))
        points = np.asarray(self.points, dtype=float)
        if points.ndim != 3 or points.shape[2] != 3:
            raise ValueError(f"points has shape {points.shape}; a capture needs (F, N, 3)")
        if len(self.marker_names) != points.shape[1]:
            raise ValueError(
                f"{len(self.marker_names)} marker names for {points.shape[1]} markers; give one "
                "name per marker"
            )
        if len(set(self.marker_names)) != len(self.marker_names):
            seen, repeated = set(), []
            for name in self.marker_names:
                if name in seen:
                    repeated.append(name)
                seen.add(name)
            raise ValueError(
                f"marker names repeat ({', '.join(sorted(set(repeated))[:5])}); "
                "every marker needs its own name"
            )
        if not (np.isfinite(self.frame_rate) and self.frame_rate > 0):
            raise ValueError(f"frame_rate={self.frame_rate!r} must be a positive number of Hz")
        if self.time is not None:
            time = np.asarray(self.time, dtype=float)
            if (
                time.shape != (points.shape[0],)
                or not np.isfinite(time).all()
                or (time.size > 1 and not np.all(np.diff(time) > 0))
            ):
                raise ValueError(f"time must be {points.shape[0]} finite, increasing seconds (one per frame)")
            object.__setattr__(self, "time", time)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "marker_names", [str(name) for name in self.marker_names])
        object.__setattr__(self, "frame_rate", float(self.frame_rate))

    @property
    def n_frames(self) -> int:
        return self.points.shape[0]

    @property
    def n_markers(self) -> int:
        return self.points.shape[1]

    @property
    def times(self) -> np.ndarray:
        """Time of every frame, ``(F,)``, seconds (``time`` when the file gave it)."""
        if self.time is not None:
            return self.time
        return self.start_time + np.arange(self.n_frames) / self.frame_rate

    @property
    def missing(self) -> np.ndarray:
        """Samples that are not finite, ``(F, N)`` bool."""
        return ~np.isfinite(self.points).all(axis=2)

    def marker_indices(self, names: Sequence[str]) -> np.ndarray:
        """Positions of the named markers in ``marker_names``, ``(K,)`` int.

        Raises
        ------
        ValueError
            Naming every marker that the capture does not have.
        """
        if isinstance(names, str):
            names = [names]
        lookup = {name: index for index, name in enumerate(self.marker_names)}
        unknown = [name for name in names if name not in lookup]
        if unknown:
            shown = ", ".join(self.marker_names[:12]) + (" ..." if self.n_markers > 12 else "")
            raise ValueError(
                f"marker(s) {', '.join(unknown)} not in {self.source or 'the capture'}; it has {shown}"
            )
        return np.array([lookup[name] for name in names], dtype=int)


def length_unit_scale(unit: str, where: str = "") -> float:
    """Metres per ``unit`` (``"mm"``, ``"centimeter"``, ``"in"`` ...).

    Raises
    ------
    ValueError
        For a unit not in :data:`LENGTH_UNITS`.
    """
    key = str(unit).strip().strip('"').lower()
    if key not in LENGTH_UNITS:
        raise ValueError(
            f"{where + ': ' if where else ''}length unit {unit!r} is not known; use one "
            f"of {', '.join(LENGTH_UNITS)}"
        )
    return LENGTH_UNITS[key]


def maya_time_unit_rate(unit: str, where: str = "") -> float:
    """Units per second of a Maya time unit (``"film"`` = 24, ``"ntscf"`` = 60, ``"90fps"`` = 90)."""
    key = str(unit).strip().strip('"').lower()
    if key in MAYA_TIME_UNITS:
        return MAYA_TIME_UNITS[key]
    match = re.fullmatch(r"(\d+(?:\.\d+)?)fps", key)
    if match and float(match.group(1)) > 0:
        return float(match.group(1))
    raise CaptureError(
        f"{where + ': ' if where else ''}Maya time unit {unit!r} is not known; "
        "expected game, film, pal, ntsc, show, palf, ntscf, sec, millisec or <N>fps"
    )


def unique_labels(labels: Sequence[str], n_markers: int) -> list[str]:
    """One distinct, non-empty name per marker from a file's labels.

    Empty (or absent) labels become ``point<i>`` (``i`` counting from 1);
    a label that repeats gets ``_2``, ``_3``... on its later occurrences, so
    files with blank or duplicate labels (common in C3D) can be read.
    """
    names = [str(label).strip() for label in list(labels)[:n_markers]]
    names += [""] * (n_markers - len(names))
    names = [name or f"point{i + 1}" for i, name in enumerate(names)]
    seen: dict[str, int] = {}
    taken = set(names)
    out = []
    for name in names:
        if name in seen:
            k = seen[name] + 1
            while f"{name}_{k}" in taken:
                k += 1
            seen[name] = k
            new = f"{name}_{k}"
            taken.add(new)
            out.append(new)
        else:
            seen[name] = 1
            out.append(name)
    return out


def zeros_as_missing(points: ArrayLike) -> np.ndarray:
    """Set samples at exactly (0, 0, 0) to NaN, in place; returns ``points``.

    Many capture tools (C3D and TRC exporters) write occluded markers as the
    origin instead of leaving them empty.
    """
    points[(points == 0.0).all(axis=-1)] = np.nan
    return points


def _fail(path, problem) -> CaptureError:
    return CaptureError(f"{path}: {problem}")


def _check_file(path) -> Path:
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file; check the path")
    if not path.is_file():
        raise _fail(path, "is not a file")
    return path


def _scale_or_fail(unit, path) -> float:
    try:
        return length_unit_scale(unit)
    except ValueError as error:
        raise _fail(path, str(error)) from None


# ---------------------------------------------------------------------------------------------
# Maya ASCII

_MAYA_AXES = {"tx": 0, "ty": 1, "tz": 2, "translatex": 0, "translatey": 1, "translatez": 2}
_CURVE_NAME = re.compile(r"^(?P<marker>.+?)_(?:translate|t)(?P<axis>[XYZxyz])$")
_KTV = re.compile(
    r"^setAttr\s+(?:-(?:s|size)\s+(?P<size>\d+)\s+)?(?:-\w+\s+(?:on|off|yes|no|true|false)\s+)*"
    r'"\.(?:ktv|keyTimeValue)(?:\[(?P<start>\d+)(?::(?P<stop>\d+))?\])?"\s*(?P<values>.*)$',
    re.S,
)
_NODE_NAME = re.compile(r'-n(?:ame)?\s+"([^"]+)"')
_MAYA_END = re.compile(r"(?m)^//\s*End of\b[^\n]*\s*\Z")
_CONNECT = re.compile(r'^connectAttr\s+(?:-\w+\s+)*"([^"]+)"\s+"([^"]+)"')


def _maya_statements(text: str):
    """Split Maya ASCII text into statements (``;``-terminated, quote-aware), comments dropped.

    Returns the statements and whatever text trails the last ``;``.
    """
    text = re.sub(r"(?m)^[ \t]*//[^\n]*", "", text)
    pieces = text.split(";")
    statements, pending, inside_string = [], [], False
    for piece in pieces[:-1]:
        pending.append(piece)
        quotes = piece.count('"') - piece.count('\\"')
        if quotes % 2:
            inside_string = not inside_string
        if not inside_string:
            statements.append(";".join(pending).strip())
            pending = []
    trailing = ";".join(pending + [pieces[-1]]).strip()
    return statements, trailing


def _maya_current_unit(statement: str, path):
    """Linear and time unit of a ``currentUnit`` statement (None for those not given)."""
    tokens = statement.split()
    linear = time = None
    for flag, value in zip(tokens[1:], tokens[2:]):
        if flag in ("-l", "-linear"):
            linear = value.strip('"')
        elif flag in ("-t", "-time"):
            time = value.strip('"')
    return linear, time


def _parse_key_values(match, node, path):
    """(indices, times, values) of one ``.ktv`` statement of node ``node``."""
    numbers = match.group("values").split()
    try:
        values = np.array(numbers, dtype=float)
    except ValueError:
        raise _fail(path, f"curve {node!r} has a key list that is not numbers") from None
    if values.size % 2:
        raise _fail(
            path,
            f"curve {node!r} has an odd number of values in a key list "
            "(time-value pairs expected; truncated file?)",
        )
    start = int(match.group("start") or 0)
    stop = int(match.group("stop") or (start + values.size // 2 - 1))
    if stop - start + 1 != values.size // 2:
        raise _fail(
            path,
            f"curve {node!r} declares keys [{start}:{stop}] but lists {values.size // 2} (truncated file?)",
        )
    return np.arange(start, stop + 1), values[0::2], values[1::2]


def read_maya_ascii(path: str | Path, *, units: str | None = None) -> Capture:
    """Read marker curves from a Maya ASCII scene.

    Every ``animCurveTL`` node that drives a ``translateX|Y|Z`` attribute
    (found from its ``connectAttr``, or else from a node name
    ``<Marker>_translateX|Y|Z``) is one coordinate of the marker it drives.
    Key times are converted with the scene's ``currentUnit -t`` (Maya's
    default, film = 24 per second, when absent) and must lie on one grid of
    evenly spaced frames; the frame rate is the inverse of that spacing.
    Values are converted with ``currentUnit -l`` (default centimetres). The
    values are the curves' own (local translation); parent transforms are
    not applied.

    Frames a marker has no key for are NaN. The three curves of one marker
    must have the same key times.

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Overrides the scene's linear unit.

    Returns
    -------
    Capture, markers in the order their first curve appears in the scene.

    Raises
    ------
    CaptureError
        No marker curves; a marker without all three curves; curves of one
        marker of unequal length (or with different key times); key times off
        an even grid; key times spanning more than :data:`MAYA_MAX_SPAN_RATIO`
        times as many frames as hold keys (a stray key, refused before the
        frames are allocated); a key list that does not match its declared
        size or range, or a statement cut off at the end (truncated file).
    """
    path = _check_file(path)
    text = path.read_text(encoding="utf-8", errors="replace")
    if text.startswith("//Maya ASCII") and _MAYA_END.search(text) is None:
        raise _fail(
            path,
            "has no closing '// End of <name>.ma' line, which Maya writes last; "
            "the file looks truncated (copy it again)",
        )
    statements, trailing = _maya_statements(text)
    if trailing:
        raise _fail(path, f"ends inside a statement ({trailing[:40]!r}...); the file looks truncated")
    linear_unit, time_unit = MAYA_DEFAULT_LINEAR_UNIT, MAYA_DEFAULT_TIME_UNIT
    curves: dict[str, dict] = {}
    connections: dict[str, str] = {}
    current = None  # the animCurveTL node that relative setAttr statements apply to
    for statement in statements:
        head = statement[:16]
        if head.startswith("currentUnit"):
            linear, time = _maya_current_unit(statement, path)
            linear_unit = linear or linear_unit
            time_unit = time or time_unit
        elif head.startswith("createNode") or head.startswith("select"):
            current = None
            if statement.split(None, 2)[1:2] == ["animCurveTL"]:
                name = _NODE_NAME.search(statement)
                if name is None:
                    raise _fail(path, f"an animCurveTL node has no name ({statement[:60]!r})")
                current = curves.setdefault(name.group(1), {"size": None, "keys": []})
        elif current is not None and head.startswith("setAttr"):
            match = _KTV.match(statement)
            if match is None:
                continue
            if match.group("start") is None and not match.group("values").strip():
                current["size"] = int(match.group("size")) if match.group("size") else None
            else:
                current["keys"].append(match)
        elif head.startswith("connectAttr"):
            match = _CONNECT.match(statement)
            if match:
                source, target = match.groups()
                node, _, attribute = source.rpartition(".")
                if attribute in ("o", "output"):
                    connections[node.split("|")[-1]] = target

    # Which marker coordinate does each curve drive?
    coordinates: dict[str, dict[int, str]] = {}
    for node in curves:
        marker = axis = None
        target = connections.get(node)
        if target is not None:
            target_node, _, attribute = target.rpartition(".")
            if attribute.lower() in _MAYA_AXES:
                marker, axis = target_node.split("|")[-1], _MAYA_AXES[attribute.lower()]
        if marker is None:
            match = _CURVE_NAME.match(node)
            if match:
                marker, axis = match.group("marker"), "xyz".index(match.group("axis").lower())
        if marker is None:
            continue  # an animCurveTL that drives something other than a translation
        axes = coordinates.setdefault(marker, {})
        if axis in axes:
            raise _fail(
                path, f"marker {marker!r} has two curves for axis {'xyz'[axis]} ({axes[axis]!r} and {node!r})"
            )
        axes[axis] = node
    if not coordinates:
        raise _fail(
            path,
            "holds no marker curves (animCurveTL nodes driving translateX|Y|Z); "
            "is it a motion-capture scene?",
        )

    time_rate = maya_time_unit_rate(time_unit, str(path))
    scale = length_unit_scale(units, str(path)) if units else _scale_or_fail(linear_unit, path)

    # Keys of every curve: check against its declared size and index range.
    samples: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for marker, axes in coordinates.items():
        missing_axes = [("X", "Y", "Z")[a] for a in range(3) if a not in axes]
        if missing_axes:
            raise _fail(
                path, f"marker {marker!r} has no translate{'/'.join(missing_axes)} curve (truncated file?)"
            )
        for axis in range(3):
            node = axes[axis]
            parsed = [_parse_key_values(match, node, path) for match in curves[node]["keys"]]
            if not parsed:
                raise _fail(path, f"curve {node!r} has no keys")
            indices = np.concatenate([p[0] for p in parsed])
            times = np.concatenate([p[1] for p in parsed])
            values = np.concatenate([p[2] for p in parsed])
            size = curves[node]["size"]
            if size is not None and (
                indices.size != size or not np.array_equal(np.sort(indices), np.arange(size))
            ):
                raise _fail(
                    path, f"curve {node!r} declares {size} keys but holds {indices.size} (truncated file?)"
                )
            order = np.argsort(times, kind="stable")
            samples[node] = times[order], values[order]
        lengths = [samples[axes[a]][0].size for a in range(3)]
        if len(set(lengths)) > 1:
            raise _fail(
                path,
                f"curves of unequal length for marker {marker!r}: "
                + ", ".join(f"{axes[a]} has {n} keys" for a, n in enumerate(lengths)),
            )
        if not (
            np.array_equal(samples[axes[0]][0], samples[axes[1]][0])
            and np.array_equal(samples[axes[0]][0], samples[axes[2]][0])
        ):
            raise _fail(path, f"the X, Y and Z curves of marker {marker!r} have different key times")

    # One frame grid for all curves.
    all_times = [samples[axes[0]][0] for axes in coordinates.values()]
    spacings = np.concatenate([np.diff(times) for times in all_times])
    if np.any(spacings <= 0):
        raise _fail(path, "a curve has two keys at the same time")
    if spacings.size == 0:
        raise _fail(path, "every curve has a single key, so no frame rate can be found")
    step = float(np.median(spacings))
    start = min(float(times[0]) for times in all_times)
    positions = [(times - start) / step for times in all_times]
    off_grid = [np.abs(p - np.round(p)).max() for p in positions]
    if max(off_grid) > GRID_TOLERANCE:
        marker = list(coordinates)[int(np.argmax(off_grid))]
        raise _fail(
            path,
            f"key times of marker {marker!r} are not on an even grid of frames {step:g} {time_unit} apart",
        )
    frame_indices = [np.round(p).astype(np.int64) for p in positions]
    n_frames = max(int(index[-1]) for index in frame_indices) + 1
    keyed = int(np.unique(np.concatenate(frame_indices)).size)
    if n_frames > MAYA_MAX_SPAN_RATIO * keyed:
        last = max(float(times[-1]) for times in all_times)
        raise _fail(
            path,
            f"its key times span {n_frames:,} frames of {step:g} {time_unit} but only {keyed:,} "
            f"of them have keys (a key far from the others, at {last:g} {time_unit}?); "
            "remove the stray key",
        )
    points = np.full((n_frames, len(coordinates), 3), np.nan)
    for m, (axes, index) in enumerate(zip(coordinates.values(), frame_indices)):
        for axis in range(3):
            points[index, m, axis] = samples[axes[axis]][1] * scale
    frame_rate = float(np.round(time_rate / step, 6))
    return Capture(
        points=points,
        marker_names=list(coordinates),
        frame_rate=frame_rate,
        source=path.name,
        start_time=start / time_rate,
    )


# ---------------------------------------------------------------------------------------------
# C3D


def _ezc3d():
    try:
        import ezc3d
    except ImportError:  # pragma: no cover - ezc3d is pinned in environment.txt
        raise ImportError(
            "reading C3D files needs ezc3d: pip install ezc3d (or pip install wcme[capture])"
        ) from None
    return ezc3d


def _c3d_declared_frames(path: Path) -> int | None:
    """Frame count in the raw C3D header (ezc3d reports what it could read instead).

    None when the header cannot be decoded; 16-bit header fields saturate on
    very long captures, which only makes the truncation check lenient.
    """
    try:
        with path.open("rb") as handle:
            header = handle.read(512)
            handle.seek((header[0] - 1) * 512)
            parameter_header = handle.read(4)
        endian = ">" if parameter_header[3] - 83 == 3 else "<"  # 3 = MIPS (big-endian)
        first, last = struct.unpack(endian + "HH", header[6:10])
    except (OSError, IndexError, struct.error):
        return None
    return last - first + 1 if last >= first else None


def _c3d_strings(reader, name: str) -> list[str]:
    """Entries of a C3D string parameter and its continuations (``LABELS``, ``LABELS2``, ...).

    The c3d package decodes each entry as UTF-8 (else Latin-1); a file with
    more than 255 entries continues the list in ``<NAME>2``, ``<NAME>3``...
    """
    entries: list[str] = []
    for k in range(1, 1000):
        param = reader.get(name if k == 1 else f"{name}{k}")
        if param is None:
            break
        if not param.dimensions or 0 in param.dimensions:
            continue
        entries.extend(str(entry).rstrip() for entry in np.ravel(param.string_array))
    return entries


_READER_CLASSES: dict = {}


def _c3d_reader_class(c3d):
    """``c3d.Reader`` with the first and last frame as Python integers.

    The package returns them as 16-bit integers, so ``last_frame + 1`` (its
    frame loop) and its ``frame_count`` wrap around to 0 at 65,535 frames.
    """
    if c3d not in _READER_CLASSES:

        class Reader(c3d.Reader):
            @property
            def first_frame(self):
                return int(super().first_frame)

            @property
            def last_frame(self):
                return int(super().last_frame)

        _READER_CLASSES[c3d] = Reader
    return _READER_CLASSES[c3d]


def _c3d_package():
    try:
        import c3d
    except ImportError:  # pragma: no cover - c3d is pinned in environment.txt
        raise ImportError("reading C3D files frame by frame needs the c3d package: pip install c3d") from None
    return c3d


#: Float32 layout of the frames of a floating-point C3D file, by its processor type (read in bulk
#: by :class:`C3DStream`; DEC files, whose floats are not IEEE, are read frame by frame).
_C3D_FLOAT_DTYPES = {"INTEL": "<f4", "MIPS": ">f4"}


class C3DStream:
    """A C3D file's 3-D points, read a chunk of frames at a time (the ``c3d`` package).

    Only the header and parameters are read on opening; :meth:`chunks` then
    reads the frames in order, so the memory needed is that of one chunk
    whatever the length of the capture. Floating-point Intel files (what
    most tools and :func:`write_c3d` write) are read a chunk per call; other
    encodings frame by frame through ``c3d.Reader.read_frames``.

    Attributes
    ----------
    marker_names : list of str
        ``POINT:LABELS`` (with ``LABELS2``...), blanks and repeats made
        distinct by :func:`unique_labels`.
    frame_rate : float, Hz
    n_frames, n_markers : int
    start_time : float, seconds
    scale : float, metres per file unit (``POINT:UNITS``, default mm); an ``(N, 1)``
        array when ``POINT:UNITS`` holds a different unit for some markers (one entry
        per marker, as Optotrak software writes it; entries all alike are one unit)
    source : str, the file name

    Samples flagged invalid (negative residual), not finite, or at exactly
    (0, 0, 0) are NaN.
    """

    def __init__(self, path, *, units: str | None = None):
        self.path = path = _check_file(path)
        c3d = _c3d_package()
        self._handle = path.open("rb")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._reader = reader = _c3d_reader_class(c3d)(self._handle)
            self.n_markers = int(reader.point_used)
            self.frame_rate = float(reader.point_rate)
            # Python integers: the package's frame_count wraps around in 16 bits at 65,535 frames
            first_frame, last_frame = int(reader.first_frame), int(reader.last_frame)
            labels = _c3d_strings(reader, "POINT:LABELS") if self.n_markers else []
            declared_units = _c3d_strings(reader, "POINT:UNITS")
        except CaptureError:
            self.close()
            raise
        except Exception as error:  # the c3d package raises many kinds on junk input
            self.close()
            raise _fail(path, f"is not a readable C3D file ({error})") from None
        if self.n_markers == 0:
            self.close()
            raise _fail(path, "holds no 3-D points")
        if last_frame < first_frame:
            self.close()
            raise _fail(
                path,
                f"declares first frame {first_frame} after last frame {last_frame} (header or "
                "POINT:FRAMES damaged); it cannot be read",
            )
        self.n_frames = last_frame - first_frame + 1
        if not (np.isfinite(self.frame_rate) and self.frame_rate > 0):
            self.close()
            raise _fail(
                path, f"declares a POINT:RATE of {self.frame_rate!r} Hz; pass a file with a positive rate"
            )
        self.marker_names = unique_labels(labels, self.n_markers)
        try:
            self.scale = self._point_scale(units, declared_units)
        except CaptureError:
            self.close()
            raise
        self.start_time = max(first_frame - 1, 0) / self.frame_rate
        self.source = path.name

    def _point_scale(self, units, declared):
        """Metres per file unit: one number, or ``(N, 1)`` when POINT:UNITS differs per marker."""
        if units:
            return _scale_or_fail(units, self.path)
        named = [unit.strip() for unit in declared if unit.strip()]
        if len(set(named)) <= 1:  # one unit, possibly repeated once per marker (Optotrak)
            return _scale_or_fail(named[0] if named else "mm", self.path)
        if len(declared) < self.n_markers:
            raise _fail(
                self.path,
                f"POINT:UNITS lists {len(declared)} different units ({', '.join(sorted(set(named)))}) "
                f"for {self.n_markers} markers; pass units= to say which one applies",
            )
        scales = [_scale_or_fail(unit.strip() or "mm", self.path) for unit in declared[: self.n_markers]]
        return np.array(scales)[:, None]

    def close(self) -> None:
        self._handle.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _float_layout(self):
        """(bytes per frame, float32 dtype) when the frames can be read in bulk, else None.

        IEEE floating-point files (Intel: little-endian, MIPS: big-endian) are read in bulk;
        integer and DEC files frame by frame (``c3d.Reader.proc_type`` is the processor's name).
        """
        reader = self._reader
        dtype = _C3D_FLOAT_DTYPES.get(str(reader.proc_type).upper())
        if reader.point_scale >= 0 or dtype is None:
            return None
        analog_words = int(reader.analog_used) * int(reader.analog_per_frame)
        return 4 * (4 * self.n_markers + analog_words), np.dtype(dtype)

    def chunks(self, chunk_frames: int = 10_000) -> Iterator[np.ndarray]:
        """Yield the frames in order as ``(k, N, 3)`` float arrays in metres, ``k <= chunk_frames``.

        Raises
        ------
        CaptureError
            When the file ends before the frame count its header declares.
        """
        reader, n_markers = self._reader, self.n_markers
        layout = self._float_layout()
        done = 0
        if layout is not None:
            frame_bytes, dtype = layout
            self._handle.seek((int(reader.header.data_block) - 1) * 512)
            while done < self.n_frames:
                k = min(chunk_frames, self.n_frames - done)
                raw = self._handle.read(k * frame_bytes)
                got = len(raw) // frame_bytes
                if got:
                    words = np.frombuffer(raw[: got * frame_bytes], dtype=dtype).reshape(got, -1)
                    block = words[:, : 4 * n_markers].reshape(got, n_markers, 4)
                    # invalid as c3d.Reader.read_frames has it: the fourth word, cast to a
                    # 32-bit integer, is negative (<= -1), or it is not finite
                    residual = block[..., 3]
                    yield self._points(block[..., :3], ~(np.isfinite(residual) & (residual > -1)))
                    done += got
                if got < k:
                    break
        else:
            buffer, invalid, count = [], [], 0
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for _, points, _ in reader.read_frames(copy=False):
                    buffer.append(np.array(points[:, :3], dtype=float))
                    invalid.append(points[:, 3] < 0)
                    count += 1
                    if len(buffer) == chunk_frames:
                        yield self._points(np.stack(buffer), np.stack(invalid))
                        done += len(buffer)
                        buffer, invalid = [], []
            if buffer:
                yield self._points(np.stack(buffer), np.stack(invalid))
                done += len(buffer)
        if done < self.n_frames:
            raise _fail(
                self.path, f"holds {done} frames but its header declares {self.n_frames} (truncated file?)"
            )

    def _points(self, xyz, invalid):
        points = np.asarray(xyz, dtype=float) * self.scale
        points[invalid] = np.nan
        points[~np.isfinite(points).all(axis=2)] = np.nan
        return zeros_as_missing(points)


def read_c3d(path: str | Path, *, units: str | None = None) -> Capture:
    """Read the 3-D points of a C3D file (with :class:`C3DStream`).

    The ``POINT:UNITS`` parameter gives the unit (C3D's usual ``mm`` when it
    is empty; one entry per marker, as Optotrak software writes it, is read
    too, and entries that differ scale each marker by its own),
    ``POINT:RATE`` the frame rate, the first frame number the start time,
    and ``POINT:LABELS`` (with ``LABELS2``... for long lists) the names; empty labels become
    ``point<i>`` and repeated ones get ``_2``, ``_3``... (:func:`unique_labels`).
    Samples that are not finite, have a negative residual (C3D's "invalid"
    flag) or sit at exactly (0, 0, 0) (many tools' way of writing an occluded
    marker) are NaN.

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Overrides ``POINT:UNITS``.

    Raises
    ------
    CaptureError
        When the file is not a readable C3D file, holds no points, declares
        its first frame after its last, or has fewer frames than its header
        declares (truncated file).
    """
    with C3DStream(path, units=units) as stream:
        chunks = list(stream.chunks(max(1, stream.n_frames)))
        points = np.concatenate(chunks) if chunks else np.zeros((0, stream.n_markers, 3))
        return Capture(
            points=points,
            marker_names=stream.marker_names,
            frame_rate=stream.frame_rate,
            source=stream.source,
            start_time=stream.start_time,
        )


#: Entries of one C3D string parameter (its dimensions are bytes); longer lists continue
#: in ``<NAME>2``, ``<NAME>3``... (as ``POINT:LABELS2`` in files of many markers).
C3D_ENTRIES_PER_PARAMETER = 255


def _add_c3d_strings(group, name: str, description: str, entries: list[str]) -> None:
    """Add a C3D string-array parameter, packed by bytes (UTF-8), continued past 255 entries."""
    encoded = [str(entry).encode("utf-8") for entry in entries]
    width = max([1] + [len(entry) for entry in encoded])
    if width > 255:
        long = next(entry for entry in entries if len(str(entry).encode("utf-8")) == width)
        raise ValueError(f"{name} entry {long[:40]!r}... is {width} bytes long; C3D holds at most 255")
    step = C3D_ENTRIES_PER_PARAMETER
    for k, start in enumerate(range(0, max(len(encoded), 1), step), 1):
        part = encoded[start : start + step]
        group.add_param(
            name if k == 1 else f"{name}{k}",
            desc=description,
            bytes_per_element=-1,
            bytes=b"".join(entry.ljust(width) for entry in part),
            dimensions=[width, len(part)],
        )


class C3DWriter:
    """Write a C3D file (floating point, Intel) a chunk of frames at a time.

    The header and parameters (labels, rate, units, frame count) are written
    on opening through the ``c3d`` package's :class:`c3d.Writer`; then
    :meth:`write` appends frames. NaN samples are written as invalid
    (residual -1, coordinates 0). Labels are written as UTF-8 bytes, each
    padded to the longest in bytes (C3D's standard asks for ASCII; readers
    that decode UTF-8, as ezc3d and the ``c3d`` package do, read any name
    back), and more than 255 of them continue in ``POINT:LABELS2``...

    Parameters
    ----------
    handle : binary file opened for writing
    marker_names : list of str
    frame_rate : float, Hz
    n_frames : int, the number of frames that will be written
    units : str, written to ``POINT:UNITS`` (values are converted to it)
    first_frame : int, the file's first frame number (1-based)
    """

    def __init__(
        self,
        handle,
        marker_names,
        frame_rate: float,
        n_frames: int,
        *,
        units: str = "mm",
        first_frame: int = 1,
    ):
        c3d = _c3d_package()
        self.handle = handle
        self.n_markers = len(marker_names)
        self.n_frames = int(n_frames)
        self.scale = length_unit_scale(units)
        self.written = 0
        writer = c3d.Writer(point_rate=float(frame_rate), point_units=units)
        group = writer.point_group
        _add_c3d_strings(group, "LABELS", "Point labels.", list(marker_names))
        nframes = self.n_frames
        group.set("USED", "Number of point samples", 2, "<H", self.n_markers)
        group.set("FRAMES", "Total frame count", 2, "<H", min(65535, nframes))
        if nframes >= 65535:
            group.set("LONG_FRAMES", "Total frame count", 4, "<f", np.float32(nframes))
        group.set("DATA_START", "First data block containing frame samples.", 2, "<H", 0)
        group.set("SCALE", "Point data scaling factor", 4, "<f", np.float32(-1.0))
        group.set("RATE", "Point data sample rate", 4, "<f", np.float32(frame_rate))
        group.add_str("UNITS", "Units used for point data measurements.", units, len(units))
        _add_c3d_strings(group, "DESCRIPTIONS", "Channel descriptions.", [""] * self.n_markers)
        analog = writer.analog_group
        analog.set("USED", "Analog channel count", 2, "<H", 0)
        analog.set("RATE", "Analog samples per second", 4, "<f", np.float32(0.0))
        writer.set_analog_scales(None)
        writer.set_analog_offsets(None)
        analog.add_str("DESCRIPTIONS", "Channel descriptions.", "", 1, 0)
        writer.set_start_frame(int(first_frame))
        writer._set_last_frame(int(first_frame) + nframes - 1)
        blocks = writer.parameter_blocks()
        writer.get("POINT:DATA_START").bytes = struct.pack("<H", 2 + blocks)
        writer._header.data_block = np.uint16(2 + blocks)
        writer._header.point_count = np.uint16(self.n_markers)
        writer._header.analog_count = np.uint16(0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "No analog data found in file"
            writer._write_metadata(handle)
        self._writer = writer

    def write(self, points: ArrayLike) -> None:
        """Append frames, ``(k, N, 3)`` float array in metres (NaN = missing)."""
        points = np.asarray(points, dtype=float)
        raw = np.zeros(points.shape[:2] + (4,), dtype="<f4")
        valid = np.isfinite(points).all(axis=2)
        raw[..., :3] = np.where(valid[..., None], points / self.scale, 0.0)
        raw[..., 3] = np.where(valid, 0.0, -1.0)
        self.handle.write(raw.tobytes())
        self.written += points.shape[0]

    def close(self) -> None:
        """Pad the last block; the frame count written must match the declared one."""
        if self.written != self.n_frames:
            raise ValueError(f"C3DWriter: {self.written} frames written but {self.n_frames} declared")
        extra = self.handle.tell() % 512
        if extra:
            self.handle.write(b"\x00" * (512 - extra))


def write_c3d(path: str | Path, capture: Capture, *, units: str = "mm") -> Path:
    """Write a capture's points to a C3D file with ezc3d (floating point, NaN = invalid).

    The first frame's number is ``round(start_time * frame_rate) + 1`` (when it
    is 1..65535; else 1); frames are evenly spaced (``capture.time`` is not written).

    Parameters
    ----------
    path : str or Path
    capture : Capture
    units : str
        Unit written to ``POINT:UNITS`` (the values are converted to it).
    """
    ezc3d = _ezc3d()
    scale = length_unit_scale(units)
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [capture.frame_rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(capture.marker_names)
    c3d.add_parameter("POINT", "UNITS", [units])
    first_frame = int(round(capture.start_time * capture.frame_rate))  # 0-based in ezc3d
    if 0 <= first_frame < 65535:
        c3d["header"]["points"]["first_frame"] = first_frame
    data = np.ones((4, capture.n_markers, capture.n_frames))
    data[:3] = (capture.points / scale).transpose(2, 1, 0)
    c3d["data"]["points"] = data
    path = Path(path)
    c3d.write(str(path))
    return path


# ---------------------------------------------------------------------------------------------
# TRC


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


def _read_text(path: Path) -> str:
    """A text file's contents: UTF-8 (with or without a byte-order mark), else Latin-1."""
    data = path.read_bytes()
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _refuse_infinite(path, table, where) -> None:
    """Raise naming the first infinite cell of a table (missing samples are empty or NaN)."""
    infinite = np.isinf(table)
    if infinite.any():
        r, c = np.argwhere(infinite)[0]
        raise _fail(
            path,
            f"{where(int(r), int(c))} holds an infinite value ({table[r, c]:g}); mark missing "
            "samples with an empty cell or NaN",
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


# ---------------------------------------------------------------------------------------------
# CSV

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


# ---------------------------------------------------------------------------------------------
# Mesh sequences


def _natural_key(path: Path):
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def mesh_files(source: str | Path) -> list[Path]:
    """The mesh files of a sequence, in natural order (``frame2`` before ``frame10``).

    Parameters
    ----------
    source : folder, glob pattern (``"scan_*.obj"``) or list of paths
    """
    if isinstance(source, (list, tuple)):
        files = [Path(p) for p in source]
    elif Path(source).is_dir():
        files = sorted(
            (p for p in Path(source).iterdir() if p.suffix.lower() in MESH_SUFFIXES), key=_natural_key
        )
    elif any(char in str(source) for char in "*?["):
        files = sorted((Path(p) for p in glob.glob(str(source))), key=_natural_key)
    else:
        files = [Path(source)]
    if not files:
        raise CaptureError(
            f"{source}: no {' or '.join(MESH_SUFFIXES)} files found (a mesh sequence); captures "
            f"of other types ({', '.join(FILE_SUFFIXES)}) are read one file at a time"
        )
    return files


def read_obj_vertices(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of an OBJ file exactly as listed in it.

    Only ``v`` lines (the first three numbers of each) and ``f`` lines (the
    vertex index of each corner, 1-based or negative; polygons split into a
    fan of triangles) are read, so the vertex order and count are the file's:
    no vertex is split at texture seams or dropped for being unreferenced.

    Returns
    -------
    vertices : (V, 3) float array, file units
    faces : (M, 3) int array of 0-based vertex indices
    """
    path = Path(path)
    vertices, faces = [], []
    with path.open(encoding="utf-8", errors="replace") as handle:
        for number, line in enumerate(handle, 1):
            if line.startswith("v "):
                parts = line.split()
                try:
                    vertices.append([float(parts[1]), float(parts[2]), float(parts[3])])
                except (IndexError, ValueError):
                    raise _fail(
                        path, f"line {number} is a vertex ('v') line without three numbers (truncated file?)"
                    ) from None
            elif line.startswith("f "):
                try:
                    corners = [int(part.split("/")[0]) for part in line.split()[1:]]
                except ValueError:
                    raise _fail(
                        path, f"line {number} is a face ('f') line whose vertex indices are not whole numbers"
                    ) from None
                corners = [c - 1 if c > 0 else len(vertices) + c for c in corners]
                for k in range(1, len(corners) - 1):
                    faces.append([corners[0], corners[k], corners[k + 1]])
    return np.array(vertices, float).reshape(-1, 3), np.array(faces, int).reshape(-1, 3)


def _read_mesh(file) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of one OBJ or PLY file, vertices in the file's order and number."""
    if file.suffix.lower() == ".obj":
        return read_obj_vertices(file)
    import trimesh

    try:
        mesh = trimesh.load(file, process=False, maintain_order=True, force="mesh")
    except Exception as error:
        raise _fail(file, f"trimesh cannot read it ({error})") from None
    return np.asarray(mesh.vertices, float), np.asarray(mesh.faces, int).reshape(-1, 3)


def read_mesh_sequence(source: str | Path, *, frame_rate: float | None = None, units: str = "m") -> Capture:
    """Read one mesh per frame (OBJ/PLY, one topology); vertices become markers.

    The vertices are those listed in each file, in its order and number (OBJ
    files are parsed directly, see :func:`read_obj_vertices`; PLY files are
    read with trimesh without any processing), so vertex ``n`` is the same
    point in every frame.

    Parameters
    ----------
    source : folder, glob pattern or list of paths (see :func:`mesh_files`)
    frame_rate : float, Hz
        Mesh files carry no timing, so it must be given.
    units : str
        Unit of the vertex coordinates (default metres).

    Returns
    -------
    Capture with marker names ``v0, v1, ...`` and the first mesh's ``faces``.

    Raises
    ------
    CaptureError
        A file that cannot be read, or meshes whose vertex counts (as listed
        in the files) or faces differ.
    """
    files = mesh_files(source)
    if frame_rate is None:
        raise CaptureError(f"{files[0]}: mesh files carry no timing; pass frame_rate= (Hz)")
    scale = length_unit_scale(units)
    vertices, faces = [], None
    for file in files:
        _check_file(file)
        if file.suffix.lower() not in MESH_SUFFIXES:
            raise _fail(file, f"is not a mesh file ({', '.join(MESH_SUFFIXES)})")
        mesh_vertices, mesh_faces = _read_mesh(file)
        if len(mesh_vertices) == 0:
            raise _fail(file, "holds no vertices (empty or truncated file?)")
        if faces is None:
            faces = mesh_faces
        elif len(mesh_vertices) != vertices[0].shape[0]:
            raise _fail(
                file,
                f"has {len(mesh_vertices)} vertices but {files[0].name} has "
                f"{vertices[0].shape[0]}; every mesh needs the same topology",
            )
        elif not np.array_equal(mesh_faces, faces):
            raise _fail(
                file, f"its faces differ from those of {files[0].name}; every mesh needs the same topology"
            )
        vertices.append(mesh_vertices)
    points = np.stack(vertices) * scale
    names = [f"v{i}" for i in range(points.shape[1])]
    return Capture(
        points=points,
        marker_names=names,
        frame_rate=frame_rate,
        source=files[0].name if len(files) == 1 else f"{files[0].name}..{files[-1].name}",
        faces=faces,
    )


# ---------------------------------------------------------------------------------------------
# Dispatch


def read_capture(path: str | Path, *, units: str | None = None, frame_rate: float | None = None) -> Capture:
    """Read any supported capture (see the module docs), points in metres.

    Parameters
    ----------
    path : str or Path, or a list of mesh paths
        A ``.ma``, ``.c3d``, ``.trc``, ``.csv``, ``.npy`` or ``.npz`` file
        (:data:`FILE_SUFFIXES`); or a mesh sequence: a
        folder of ``.obj``/``.ply`` files, a glob pattern, a list of paths or
        a single mesh file.
    units : str, optional
        Length unit overriding what the file declares (``"mm"``, ``"cm"``,
        ``"m"``...); for mesh sequences and undeclared CSV it defaults to metres.
    frame_rate : float, optional, Hz
        Needed for mesh sequences, arrays and CSV tables without timing;
        ignored for formats that declare their rate (a CSV time column wins
        over it, with a warning when they differ).

    Returns
    -------
    Capture

    Raises
    ------
    FileNotFoundError
        When the path does not exist.
    CaptureError (a ValueError)
        For an unknown file type or a file that cannot be read, naming the
        file and the problem.
    """
    if isinstance(path, (list, tuple)):
        return read_mesh_sequence(path, frame_rate=frame_rate, units=units or "m")
    text = str(path)
    target = Path(path)
    if target.is_dir() or (any(char in text for char in "*?[") and not target.exists()):
        return read_mesh_sequence(path, frame_rate=frame_rate, units=units or "m")
    suffix = target.suffix.lower()
    if suffix in MESH_SUFFIXES:
        return read_mesh_sequence([target], frame_rate=frame_rate, units=units or "m")
    if not target.exists():
        raise FileNotFoundError(f"{path}: no such file; check the path")
    if suffix == ".ma":
        return read_maya_ascii(target, units=units)
    if suffix == ".c3d":
        return read_c3d(target, units=units)
    if suffix == ".trc":
        return read_trc(target, units=units)
    if suffix == ".csv":
        return read_csv(target, units=units, frame_rate=frame_rate)
    if suffix in (".npy", ".npz"):
        return read_npy(target, units=units, frame_rate=frame_rate)
    raise CaptureError(
        f"{path}: unknown capture type {suffix or '(no extension)'!r}; supported are "
        f"{', '.join(FILE_SUFFIXES + MESH_SUFFIXES)} files, or a folder or glob pattern of "
        f"{'/'.join(MESH_SUFFIXES)} meshes"
    )


# ---------------------------------------------------------------------------------------------
# NumPy arrays (.npy, .npz): landmark tracks such as MediaPipe FaceMesh output

#: What :func:`read_npy` does with a frame in which every point is NaN.
MISSING_FRAME_POLICIES = ("keep", "error")


def read_npy(
    path: str | Path,
    *,
    frame_rate: float | None = None,
    units: str | float | None = None,
    key: str | None = None,
    marker_names: Sequence[str] | None = None,
    n_points: int | None = None,
    missing_frames: str = "keep",
) -> Capture:
    """Read an ``(F, N, 3)`` array of point tracks from ``.npy`` (or one array inside ``.npz``).

    The array is frame, point, (x, y, z), as written by
    ``scripts/mediapipe_facemesh.py``. An array file carries no timing and
    no unit, so both come from the caller.

    Missing data follows one rule:

    * a frame whose points are all NaN is a **missing frame** (e.g. no face
      found in that video frame): kept as NaN (``missing_frames="keep"``,
      the estimators then report that frame) or refused (``"error"``);
    * a point that is NaN in x, y and z, in a frame that has other points, is
      a **missing point** of that frame, kept as NaN;
    * a point with some coordinates NaN and others finite, any infinite
      value, or an array with no finite point at all is an error.

    Parameters
    ----------
    path : str or Path
        A ``.npy`` file, or a ``.npz`` archive holding the array.
    frame_rate : float, Hz
        Required: the array has no timing.
    units : str or float
        Required: the length unit of the stored numbers (``"mm"``, ``"m"``
        ...), or the metres per stored unit as a positive number. Landmark
        tracks in image pixels have no physical unit; an approximate
        metres-per-pixel factor (e.g. from an assumed outer-eye-corner
        distance, :func:`wcme.facemesh.metres_per_pixel`) gives them an
        approximate metric scale, and whoever uses it must say so.
    key : str, optional
        Name of the array inside a ``.npz`` archive; needed only when the
        archive holds more than one.
    marker_names : list of str, optional
        One name per point (default ``p0, p1, ...``); its length must be N.
    n_points : int, optional
        The number of points expected (e.g. 478 for MediaPipe FaceMesh with
        irises); a different N is an error.
    missing_frames : {"keep", "error"}

    Returns
    -------
    Capture, points in metres (float64), ``source`` the file name.

    Raises
    ------
    CaptureError (a ValueError)
        Naming the file and the problem: no frame rate or unit, not an
        ``(F, N, 3)`` numeric array, N differing from ``n_points`` or
        ``marker_names``, partly-NaN points, infinite values, no finite
        point, a missing frame with ``missing_frames="error"``, an ``.npz``
        archive with several arrays and no ``key``, a file that is not a
        NumPy file at all, an archive member that is not a ``.npy`` array,
        holds Python objects (never unpickled) or is damaged (bad checksum).
    FileNotFoundError
        When the file does not exist.
    """
    path = _check_file(path)
    if missing_frames not in MISSING_FRAME_POLICIES:
        raise ValueError(f"missing_frames={missing_frames!r} must be one of {MISSING_FRAME_POLICIES}")
    if frame_rate is None:
        raise _fail(path, "an array file carries no timing; pass frame_rate= (Hz)")
    if units is None:
        raise _fail(
            path,
            "an array file carries no unit; pass units= (a length unit such as 'mm' "
            "or 'm', or metres per stored unit as a number)",
        )
    if isinstance(units, str):
        scale = _scale_or_fail(units, path)
    else:
        if isinstance(units, bool) or not isinstance(units, (int, float, np.integer, np.floating)):
            raise _fail(
                path, f"units={units!r} must be a length unit name or a number of metres per stored unit"
            )
        scale = float(units)
        if not (math.isfinite(scale) and scale > 0):
            raise _fail(path, f"units={units!r} must be a positive, finite number of metres per stored unit")
    with path.open("rb") as handle:
        magic = handle.read(6)
    if not (magic.startswith(b"\x93NUMPY") or magic.startswith(b"PK")):
        raise _fail(
            path,
            "is not a .npy or .npz file (it does not start as numpy's array files or zip "
            "archives do); save the array with numpy.save or numpy.savez",
        )
    try:
        loaded = np.load(path, allow_pickle=False)
    except ValueError as error:
        if "pickle" in str(error):
            raise _fail(
                path,
                "holds Python objects that numpy reads only by unpickling (never "
                "done here); save a plain numeric array",
            ) from None
        raise _fail(path, f"is not a readable .npy/.npz file ({error}; truncated?)") from None
    except Exception as error:  # truncated or not an array file at all
        raise _fail(path, f"is not a readable .npy/.npz file ({type(error).__name__}: {error})") from None
    if isinstance(loaded, np.lib.npyio.NpzFile):
        with loaded:
            names = list(loaded.files)
            if key is None:
                if len(names) != 1:
                    raise _fail(
                        path,
                        f"holds {len(names)} arrays ({', '.join(names) or 'none'}); "
                        "pass key= to wcme.capture.read_npy to choose one",
                    )
                key = names[0]
            elif key not in names:
                raise _fail(path, f"holds no array {key!r}; it has {', '.join(names) or 'none'}")
            if f"{key}.npy" not in loaded.zip.namelist():
                raise _fail(path, f"its member {key!r} is not a .npy array; save it with numpy.savez")
            try:
                array = loaded[key]
            except ValueError as error:
                if "pickle" in str(error) or "Object arrays" in str(error):
                    raise _fail(
                        path,
                        f"its array {key!r} holds Python objects that numpy reads only by "
                        "unpickling (never done here); save a plain numeric array",
                    ) from None
                raise _fail(path, f"its array {key!r} cannot be read ({error}; truncated?)") from None
            except Exception as error:  # zipfile.BadZipFile (CRC mismatch), zlib.error, EOFError...
                raise _fail(
                    path,
                    f"its array {key!r} is damaged ({type(error).__name__}: {error}); copy the file again",
                ) from None
    else:
        if key is not None:
            raise _fail(path, f"key={key!r} applies to .npz archives only; this is a single array")
        array = loaded
    if array.dtype.kind not in "fiu":
        raise _fail(path, f"holds an array of dtype {array.dtype}; real numbers are needed")
    if array.ndim != 3 or array.shape[2] != 3:
        hint = (
            " (a single frame? add a frame axis)"
            if array.ndim == 2 and array.shape[-1] == 3
            else " (2-D tracks need a third coordinate)"
            if array.ndim == 3 and array.shape[2] == 2
            else ""
        )
        raise _fail(path, f"holds an array of shape {array.shape}; (frames, points, 3) is needed{hint}")
    n_frames, count, _ = array.shape
    if n_frames == 0 or count == 0:
        raise _fail(path, f"holds an empty array of shape {array.shape}")
    if n_points is not None and count != int(n_points):
        raise _fail(
            path,
            f"has {count} points per frame but {int(n_points)} are expected; check "
            "that the file comes from the expected tracker (or pass n_points=None)",
        )
    if marker_names is not None and len(marker_names) != count:
        raise _fail(
            path,
            f"has {count} points per frame but {len(marker_names)} marker names were "
            "given; give one name per point",
        )
    points = np.asarray(array, dtype=float)
    nan = np.isnan(points)
    if np.isinf(points).any():
        f, n = np.argwhere(np.isinf(points).any(axis=2))[0]
        raise _fail(path, f"frame {f}, point {n} holds an infinite value; mark missing samples with NaN")
    partial = nan.any(axis=2) & ~nan.all(axis=2)
    if partial.any():
        f, n = np.argwhere(partial)[0]
        raise _fail(
            path,
            f"frame {f}, point {n} is NaN in some coordinates but not all "
            f"({int(partial.sum())} such samples); a missing point must be NaN in "
            "x, y and z",
        )
    point_missing = nan.all(axis=2)
    frame_missing = point_missing.all(axis=1)
    if frame_missing.all():
        raise _fail(path, "holds no finite point in any frame (every frame is missing)")
    if missing_frames == "error" and frame_missing.any():
        shown = ", ".join(str(f) for f in np.flatnonzero(frame_missing)[:5])
        raise _fail(
            path,
            f"{int(frame_missing.sum())} frame(s) have no point at all (first: "
            f"{shown}); drop them, or pass missing_frames='keep' to keep them as NaN",
        )
    names = list(marker_names) if marker_names is not None else [f"p{i}" for i in range(count)]
    return Capture(points=points * scale, marker_names=names, frame_rate=frame_rate, source=path.name)
