"""Reading and writing marker captures (the formats are listed below, from :data:`READERS`).

One module per format (:mod:`~wcme.capture.maya`, :mod:`~wcme.capture.c3d`,
:mod:`~wcme.capture.trc`, :mod:`~wcme.capture.csv`, :mod:`~wcme.capture.npy`,
:mod:`~wcme.capture.mesh`), the shared :class:`Capture` result, units and errors in
:mod:`~wcme.capture._types`, and one table of file types, :data:`READERS`
(:mod:`~wcme.capture._table`); every public name is importable from here.
"""

from __future__ import annotations

from ._dispatch import read_capture
from ._table import FILE_SUFFIXES, MESH_SUFFIXES, READERS, Reader, format_list, format_names
from ._types import (
    LENGTH_UNITS,
    Capture,
    CaptureError,
    CaptureWarning,
    length_unit_scale,
    unique_labels,
    zeros_as_missing,
)
from .c3d import C3D_ENTRIES_PER_PARAMETER, C3DStream, C3DWriter, read_c3d, write_c3d
from .csv import RATE_TOLERANCE, read_csv, write_csv
from .maya import (
    GRID_TOLERANCE,
    MAYA_DEFAULT_LINEAR_UNIT,
    MAYA_DEFAULT_TIME_UNIT,
    MAYA_MAX_SPAN_RATIO,
    MAYA_TIME_UNITS,
    maya_time_unit_rate,
    read_maya_ascii,
)
from .mesh import mesh_files, read_mesh_sequence, read_obj_vertices
from .npy import MISSING_FRAME_POLICIES, read_npy
from .trc import TRCWriter, read_trc, write_trc

__doc__ = f"""Reading and writing marker captures: {", ".join(format_names())} and mesh sequences.

:func:`read_capture` reads any supported file into a :class:`Capture` with
points in metres, one name per marker and the frame rate in Hz, dispatching
on the file type (the table :data:`READERS`):

{format_list()}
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

One module per format (:mod:`~wcme.capture.maya`, :mod:`~wcme.capture.c3d`,
:mod:`~wcme.capture.trc`, :mod:`~wcme.capture.csv`, :mod:`~wcme.capture.npy`,
:mod:`~wcme.capture.mesh`) holds its reader (and writers); the shared types are in
:mod:`~wcme.capture._types`.
"""

__all__ = [
    "C3D_ENTRIES_PER_PARAMETER",
    "FILE_SUFFIXES",
    "GRID_TOLERANCE",
    "LENGTH_UNITS",
    "MAYA_DEFAULT_LINEAR_UNIT",
    "MAYA_DEFAULT_TIME_UNIT",
    "MAYA_MAX_SPAN_RATIO",
    "MAYA_TIME_UNITS",
    "MESH_SUFFIXES",
    "MISSING_FRAME_POLICIES",
    "RATE_TOLERANCE",
    "READERS",
    "C3DStream",
    "C3DWriter",
    "Capture",
    "CaptureError",
    "CaptureWarning",
    "Reader",
    "TRCWriter",
    "format_list",
    "format_names",
    "length_unit_scale",
    "maya_time_unit_rate",
    "mesh_files",
    "read_c3d",
    "read_capture",
    "read_csv",
    "read_maya_ascii",
    "read_mesh_sequence",
    "read_npy",
    "read_obj_vertices",
    "read_trc",
    "unique_labels",
    "write_c3d",
    "write_csv",
    "write_trc",
    "zeros_as_missing",
]
