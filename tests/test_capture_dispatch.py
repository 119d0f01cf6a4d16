"""How :func:`wcme.read_capture` picks a reader: mesh sequences given as a list, a folder, a glob
pattern or one mesh file get the caller's frame rate and unit (metres when none is given), and
every other file goes to the table's reader for its ending."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import wcme


def _meshes(folder, n_frames=2):
    """``n_frames`` OBJ files of one small mesh (vertices in file units) and their vertices."""
    base = trimesh.creation.icosphere(subdivisions=0)
    rng = np.random.default_rng(3)
    vertices, paths = [], []
    for f in range(n_frames):
        moved = 10.0 + base.vertices + rng.normal(scale=0.01, size=base.vertices.shape)
        path = folder / f"frame{f + 1}.obj"
        trimesh.Trimesh(moved, base.faces, process=False).export(path)
        vertices.append(moved)
        paths.append(path)
    return paths, np.stack(vertices)


def _sources(folder, paths):
    """Every way of naming a mesh sequence: list, tuple, folder, glob pattern, and one file."""
    return {
        "list": (list(paths), len(paths)),
        "tuple": (tuple(paths), len(paths)),
        "folder": (folder, len(paths)),
        "glob": (str(folder / "frame*.obj"), len(paths)),
        "one file": (paths[0], 1),
    }


@pytest.mark.parametrize("kind", ["list", "tuple", "folder", "glob", "one file"])
def test_a_mesh_sequence_gets_the_callers_unit_and_frame_rate(tmp_path, kind):
    paths, vertices = _meshes(tmp_path)
    source, n_frames = _sources(tmp_path, paths)[kind]
    in_mm = wcme.read_capture(source, units="mm", frame_rate=30.0)
    np.testing.assert_allclose(in_mm.points, vertices[:n_frames] / 1000.0, atol=1e-9)
    assert in_mm.frame_rate == 30.0
    in_metres = wcme.read_capture(source, frame_rate=48.0)  # no unit: metres
    np.testing.assert_allclose(in_metres.points, vertices[:n_frames], atol=1e-6)
    assert in_metres.frame_rate == 48.0


@pytest.mark.parametrize("kind", ["list", "folder", "one file"])
def test_a_mesh_sequence_without_a_frame_rate_is_an_error(tmp_path, kind):
    paths, _ = _meshes(tmp_path)
    source, _ = _sources(tmp_path, paths)[kind]
    with pytest.raises(ValueError, match="frame_rate"):
        wcme.read_capture(source)


def test_a_glob_character_in_an_existing_files_name_is_that_file(tmp_path):
    path = tmp_path / "take[1].csv"
    path.write_text("Frame,Time,A_X,A_Y,A_Z\n1,0.0,1,2,3\n2,0.01,1,2,3\n", encoding="utf-8")
    capture = wcme.read_capture(path, units="mm")
    np.testing.assert_allclose(capture.points[0, 0], [0.001, 0.002, 0.003])


def test_the_table_reader_gets_the_callers_unit_and_frame_rate(tmp_path):
    path = tmp_path / "take.npy"
    points = np.full((3, 2, 3), 7.0)
    np.save(path, points)
    capture = wcme.read_capture(path, units="cm", frame_rate=20.0)
    np.testing.assert_allclose(capture.points, points / 100.0)
    assert capture.frame_rate == 20.0


def test_an_upper_case_ending_is_read_by_its_reader(tmp_path):
    path = tmp_path / "TAKE.NPY"
    np.save(tmp_path / "take.npy", np.ones((2, 2, 3)))
    (tmp_path / "take.npy").rename(path)
    assert wcme.read_capture(path, units="m", frame_rate=10.0).points.shape == (2, 2, 3)


@pytest.mark.parametrize("name", ["gone.xyz", "GONE_X.c3d", "take-X.trc"])
def test_a_missing_file_is_named_before_its_type_is_judged(tmp_path, name):
    # only "*", "?" and "[" make a missing path a glob pattern of meshes
    with pytest.raises(FileNotFoundError, match=rf"{name.replace('.', '[.]')}: no such file"):
        wcme.read_capture(tmp_path / name)


def test_the_format_list_is_one_definition_per_reader(tmp_path):
    from wcme.capture import READERS, format_list

    readers = list(dict.fromkeys(READERS.values()))
    lines = format_list().split("\n")
    terms = [line for line in lines if not line.startswith(" ")]
    suffixes = [[s for s, each in READERS.items() if each is reader] for reader in readers]
    assert terms == [", ".join(f"``{s}``" for s in group) for group in suffixes]
    assert terms[-1] == "``.npy``, ``.npz``"  # one reader, two endings: one term
    bodies = [line for line in lines if line.startswith(" ")]
    assert bodies == ["    " + line for r in readers for line in r.description.splitlines()]
    assert lines[0] == terms[0] and lines[1] == bodies[0]  # each term, then its description


def test_the_unknown_type_message_names_the_ending_and_every_supported_one(tmp_path):
    from wcme.capture import FILE_SUFFIXES

    path = tmp_path / "notes"
    path.write_text("x", encoding="utf-8")
    with pytest.raises(ValueError) as error:
        wcme.read_capture(path)
    listed = ", ".join(FILE_SUFFIXES + (".obj", ".ply"))
    assert str(error.value) == (
        f"{path}: unknown capture type '(no extension)'; supported are {listed} files, "
        "or a folder or glob pattern of .obj/.ply meshes"
    )
