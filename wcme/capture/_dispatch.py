"""Reading any capture: :func:`read_capture` picks the reader by file type, or reads a mesh sequence."""

from __future__ import annotations

from pathlib import Path

from ._table import MESH_SUFFIXES, READERS, unknown_type_message
from ._types import Capture, CaptureError
from .mesh import read_mesh_sequence


def read_capture(path: str | Path, *, units: str | None = None, frame_rate: float | None = None) -> Capture:
    """Read any supported capture (see the module docs), points in metres.

    Parameters
    ----------
    path : str or Path, or a list of mesh paths
        A file whose ending is one of :data:`FILE_SUFFIXES` (the keys of
        :data:`READERS`); or a mesh sequence: a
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
    if suffix not in READERS:
        raise CaptureError(unknown_type_message(path, suffix))
    return READERS[suffix](target, units=units, frame_rate=frame_rate)
