"""The one table of capture file types: which reader reads each file ending, and what is said of it.

Everything that lists the file types comes from :data:`READERS`: the suffix list
:data:`FILE_SUFFIXES`, the unknown-type error, the package docstring's list of formats
and the ``wcme stabilize`` command's folder expansion.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ._types import Capture
from .c3d import read_c3d
from .csv import read_csv
from .maya import read_maya_ascii
from .npy import read_npy
from .trc import read_trc


@dataclass(frozen=True)
class Reader:
    """One capture file type: its reader and the text that describes it.

    Attributes
    ----------
    name : str
        The format's name as the docs write it (``"C3D"``).
    read : callable
        ``read(path, *, units=None[, frame_rate=None]) -> Capture``.
    description : str
        What the reader reads, as reST (the package docstring's entry).
    takes_frame_rate : bool
        Whether ``read`` takes ``frame_rate`` (formats without their own timing).
    """

    name: str
    read: Callable[..., Capture]
    description: str
    takes_frame_rate: bool = False

    def __call__(
        self, path: str | Path, *, units: str | None = None, frame_rate: float | None = None
    ) -> Capture:
        """Read ``path`` with this reader, passing ``frame_rate`` only where the format takes it."""
        if self.takes_frame_rate:
            return self.read(path, units=units, frame_rate=frame_rate)
        return self.read(path, units=units)


_NUMPY = Reader(
    "NumPy arrays",
    read_npy,
    "``(F, N, 3)`` arrays of point tracks (no timing or unit: both are\ngiven). See :func:`read_npy`.",
    takes_frame_rate=True,
)

#: Capture file ending (lower case) -> its :class:`Reader`. A new format is one module with
#: its reader and one entry here.
READERS: dict[str, Reader] = {
    ".ma": Reader(
        "Maya ASCII",
        read_maya_ascii,
        "Maya ASCII scenes in which every marker has three ``animCurveTL`` nodes\n"
        "(its ``translateX|Y|Z`` curves), as in the AnimFace clips\n"
        "(:mod:`wcme.datasets`). The scene's ``currentUnit -l`` (linear unit) and\n"
        "``-t`` (time unit) are honoured. See :func:`read_maya_ascii`.",
    ),
    ".c3d": Reader(
        "C3D",
        read_c3d,
        "C3D marker files, read with the ``c3d`` package (frame by frame for long\n"
        "captures, :class:`C3DStream`); the ``POINT:UNITS`` parameter is\n"
        "honoured (also as one entry per marker), ``POINT:LABELS2``... continue\n"
        "the labels past 255. See :func:`read_c3d`.",
    ),
    ".trc": Reader(
        "TRC",
        read_trc,
        "Track Row Column marker tables (the OpenSim / Motion Analysis layout).\nSee :func:`read_trc`.",
    ),
    ".csv": Reader(
        "CSV",
        read_csv,
        "Wide marker tables, one row per frame (layout in :func:`read_csv`).",
        takes_frame_rate=True,
    ),
    ".npy": _NUMPY,
    ".npz": _NUMPY,
}

#: Mesh file endings, read as one mesh per frame by :func:`read_mesh_sequence` (a folder,
#: glob pattern or list of them is one capture).
MESH_SUFFIXES = (".obj", ".ply")

#: Capture file endings :func:`read_capture` dispatches on (besides mesh sequences); the
#: ``wcme stabilize`` command reads every file of a folder that ends in one of them.
FILE_SUFFIXES = tuple(READERS)


def format_names() -> list[str]:
    """The formats' names, once each, in table order (``["Maya ASCII", "C3D", ...]``)."""
    return list(dict.fromkeys(reader.name for reader in READERS.values()))


def format_list() -> str:
    """The formats as a reST definition list: the suffixes of one reader, then its description."""
    entries = []
    for reader in dict.fromkeys(READERS.values()):
        suffixes = ", ".join(f"``{suffix}``" for suffix, each in READERS.items() if each is reader)
        body = "\n".join("    " + line for line in reader.description.splitlines())
        entries.append(f"{suffixes}\n{body}")
    return "\n".join(entries)


def unknown_type_message(path: str | Path, suffix: str) -> str:
    """The error for a file whose ending is in neither :data:`READERS` nor :data:`MESH_SUFFIXES`."""
    return (
        f"{path}: unknown capture type {suffix or '(no extension)'!r}; supported are "
        f"{', '.join(FILE_SUFFIXES + MESH_SUFFIXES)} files, or a folder or glob pattern of "
        f"{'/'.join(MESH_SUFFIXES)} meshes"
    )
