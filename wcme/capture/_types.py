"""What every capture reader and writer shares: the :class:`Capture` result, units, errors, small checks."""

from __future__ import annotations

from collections.abc import Sequence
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
