"""Mesh sequences (a folder, glob or list of ``.obj`` / ``.ply`` files, one mesh per frame)."""

from __future__ import annotations

import glob
import re
from pathlib import Path

import numpy as np

from ._table import FILE_SUFFIXES, MESH_SUFFIXES
from ._types import (
    Capture,
    CaptureError,
    _check_file,
    _fail,
    length_unit_scale,
)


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
