"""The rules of the mesh-sequence reader: which files make a sequence and in what order, how an
OBJ file's vertices and faces are read, one topology for every frame, and every refusal with
its whole message (the file first, then what is wrong)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from wcme import capture as cap

TRIANGLES = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n"


def _obj(path, text=TRIANGLES):
    path.write_text(text, encoding="utf-8")
    return path


def _refused(source, **kwargs):
    with pytest.raises(ValueError) as error:
        cap.read_mesh_sequence(source, **{"frame_rate": 10.0, **kwargs})
    return str(error.value)


def test_a_folder_is_its_mesh_files_in_natural_order(tmp_path):
    for name in ("Frame10.obj", "frame2.OBJ", "frame1.ply", "notes.txt", "frame3.obj.bak"):
        (tmp_path / name).write_text("", encoding="utf-8")
    assert [p.name for p in cap.mesh_files(tmp_path)] == ["frame1.ply", "frame2.OBJ", "Frame10.obj"]
    assert [p.name for p in cap.mesh_files(str(tmp_path / "*rame*.obj"))] == ["Frame10.obj"]
    by_pattern = [p.name for p in cap.mesh_files(str(tmp_path / "frame?.*"))]
    assert by_pattern == ["frame1.ply", "frame2.OBJ", "frame3.obj.bak"]  # a pattern takes what it matches
    listed = [tmp_path / "b.obj", tmp_path / "a.obj"]
    assert cap.mesh_files(listed) == listed and cap.mesh_files(tuple(listed)) == listed
    assert cap.mesh_files(str(tmp_path / "one.obj")) == [tmp_path / "one.obj"]


def test_no_mesh_files_is_an_error_naming_the_other_types(tmp_path):
    with pytest.raises(cap.CaptureError) as error:
        cap.mesh_files(str(tmp_path / "*.obj"))
    assert str(error.value) == (
        f"{tmp_path / '*.obj'}: no .obj or .ply files found (a mesh sequence); captures of other "
        f"types ({', '.join(cap.FILE_SUFFIXES)}) are read one file at a time"
    )


def test_obj_vertices_and_faces_exactly_as_listed(tmp_path):
    text = "# a comment\nvn 0 0 1\nvt 0 0\nv 1 2 3 0.5\nv 4 5 6\nv 7 8 9\nv 1 1 1\n"
    text += "f 1/1/1 2//1 3 4\nf -1 -2 -3\n"
    vertices, faces = cap.read_obj_vertices(_obj(tmp_path / "m.obj", text))
    np.testing.assert_array_equal(vertices, [[1, 2, 3], [4, 5, 6], [7, 8, 9], [1, 1, 1]])
    np.testing.assert_array_equal(faces, [[0, 1, 2], [0, 2, 3], [3, 2, 1]])  # a fan; negative from the end
    assert vertices.dtype == float and faces.dtype == int
    empty_v, empty_f = cap.read_obj_vertices(_obj(tmp_path / "e.obj", "# nothing\n"))
    assert empty_v.shape == (0, 3) and empty_f.shape == (0, 3) and empty_f.dtype == int


def test_obj_lines_that_cannot_be_read(tmp_path):
    path = _obj(tmp_path / "v.obj", "v 0 0 0\nv 1 2\n")
    with pytest.raises(cap.CaptureError) as error:
        cap.read_obj_vertices(path)
    assert (
        str(error.value) == f"{path}: line 2 is a vertex ('v') line without three numbers (truncated file?)"
    )
    path = _obj(tmp_path / "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n")
    with pytest.raises(cap.CaptureError) as error:
        cap.read_obj_vertices(path)
    assert str(error.value) == (
        f"{path}: line 4 is a face ('f') line whose vertex indices are not whole numbers"
    )
    path = _obj(tmp_path / "n.obj", "v 0 0 zero\n")
    with pytest.raises(cap.CaptureError, match="line 1 is a vertex"):
        cap.read_obj_vertices(path)


def test_a_sequence_is_scaled_named_and_keeps_the_first_faces(tmp_path):
    first = _obj(tmp_path / "f1.obj")
    second = _obj(tmp_path / "f2.obj", TRIANGLES.replace("v 0 0 1", "v 0 0 2"))
    capture = cap.read_mesh_sequence([first, second], frame_rate=25.0, units="cm")
    assert capture.marker_names == ["v0", "v1", "v2", "v3"] and capture.frame_rate == 25.0
    assert capture.points[1, 3, 2] == pytest.approx(0.02)
    np.testing.assert_array_equal(capture.faces, [[0, 1, 2], [0, 2, 3]])
    assert capture.source == "f1.obj..f2.obj"
    assert cap.read_mesh_sequence([first], frame_rate=25.0).source == "f1.obj"
    assert cap.read_mesh_sequence([first], frame_rate=25.0).points[0, 1, 0] == 1.0  # metres by default


def test_ply_files_are_read_unprocessed(tmp_path):
    mesh = trimesh.creation.icosphere(subdivisions=0)
    mesh.export(tmp_path / "a.PLY")
    capture = cap.read_mesh_sequence([tmp_path / "a.PLY"], frame_rate=10.0)
    np.testing.assert_allclose(capture.points[0], mesh.vertices)
    np.testing.assert_array_equal(capture.faces, mesh.faces)


def test_sequences_that_are_refused_with_their_messages(tmp_path):
    first = _obj(tmp_path / "f1.obj")
    assert _refused([first], frame_rate=None) == f"{first}: mesh files carry no timing; pass frame_rate= (Hz)"
    with pytest.raises(FileNotFoundError, match=r"gone\.obj: no such file; check the path"):
        cap.read_mesh_sequence([first, tmp_path / "gone.obj"], frame_rate=10.0)
    text = _obj(tmp_path / "f.txt")
    assert _refused([first, text]) == f"{text}: is not a mesh file (.obj, .ply)"
    empty = _obj(tmp_path / "f0.obj", "# nothing\n")
    assert _refused([first, empty]) == f"{empty}: holds no vertices (empty or truncated file?)"
    assert _refused([empty]) == f"{empty}: holds no vertices (empty or truncated file?)"
    fewer = _obj(tmp_path / "f3.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert _refused([first, fewer]) == (
        f"{fewer}: has 3 vertices but f1.obj has 4; every mesh needs the same topology"
    )
    other_faces = _obj(tmp_path / "f4.obj", TRIANGLES.replace("f 1 3 4", "f 2 3 4"))
    same = _obj(tmp_path / "f5.obj")
    assert _refused([first, same, other_faces]) == (
        f"{other_faces}: its faces differ from those of f1.obj; every mesh needs the same topology"
    )
    broken = tmp_path / "bad.ply"
    broken.write_bytes(b"ply\nformat nonsense\n")
    assert _refused([broken]).startswith(f"{broken}: trimesh cannot read it (")
    with pytest.raises(ValueError, match="length unit 'zz' is not known"):
        cap.read_mesh_sequence([first], frame_rate=10.0, units="zz")


def test_three_files_are_named_first_to_last(tmp_path):
    files = [_obj(tmp_path / f"s{i}.obj") for i in (1, 2, 3)]
    assert cap.read_mesh_sequence(files, frame_rate=10.0).source == "s1.obj..s3.obj"


def test_an_obj_is_read_as_listed_even_with_texture_seams(tmp_path):
    # vertex 1 has two texture coordinates: a mesh library splits it, the reader does not
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt 0.5 0.5\n"
    text += "f 1/1 2/2 3/3\nf 2/5 4/4 3/3\n"
    for name in ("seam.obj", "SEAM.OBJ"):
        capture = cap.read_mesh_sequence([_obj(tmp_path / name, text)], frame_rate=10.0)
        assert capture.n_markers == 4, name
        np.testing.assert_array_equal(capture.faces, [[0, 1, 2], [1, 3, 2]])


def test_bytes_that_are_not_utf8_in_an_obj_comment_are_harmless(tmp_path):
    path = tmp_path / "latin.obj"
    path.write_bytes("# caf\xe9\n".encode("latin-1") + TRIANGLES.encode())
    vertices, faces = cap.read_obj_vertices(path)
    assert vertices.shape == (4, 3) and faces.shape == (2, 3)


def test_a_ply_keeps_repeated_and_unreferenced_vertices(tmp_path):
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0], [5, 5, 5]], float)
    trimesh.Trimesh(vertices, [[0, 1, 2]], process=False).export(tmp_path / "dup.ply")
    capture = cap.read_mesh_sequence([tmp_path / "dup.ply"], frame_rate=10.0)
    np.testing.assert_array_equal(capture.points[0], vertices)
    np.testing.assert_array_equal(capture.faces, [[0, 1, 2]])


def test_the_natural_order_compares_names_in_lower_case(tmp_path):
    for name in ("scanB.obj", "scan_1.obj", "Scan_2.obj"):
        (tmp_path / name).write_text("", encoding="utf-8")
    # in lower case "_" sorts before letters (in upper case it would sort after them)
    assert [p.name for p in cap.mesh_files(tmp_path)] == ["scan_1.obj", "Scan_2.obj", "scanB.obj"]


def test_a_name_without_glob_characters_is_one_file_even_if_missing(tmp_path):
    # only "*", "?" and "[" make a pattern
    assert cap.mesh_files(str(tmp_path / "TAKE_X.obj")) == [tmp_path / "TAKE_X.obj"]
