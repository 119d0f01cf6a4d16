"""The table of capture readers (``wcme.capture.READERS``) is the one list of file types: the
suffix list, the unknown-type error, the package docs, the command's folder expansion and the
docs' format lists all follow it."""

from __future__ import annotations

import re

import numpy as np
import pytest

from wcme import capture as cap
from wcme import cli
from wcme.paths import REPO_ROOT


def test_the_suffix_list_is_the_table():
    assert cap.FILE_SUFFIXES == tuple(cap.READERS)
    assert {".ma", ".c3d", ".trc", ".csv", ".npy", ".npz"} <= set(cap.READERS)
    assert not set(cap.READERS) & set(cap.MESH_SUFFIXES)


def test_the_package_docstring_lists_every_format_of_the_table():
    listed = re.findall(r"^((?:``\.\w+``(?:, )?)+)$", cap.__doc__, flags=re.M)
    suffixes = [s for line in listed for s in re.findall(r"``(\.\w+)``", line)]
    assert suffixes == list(cap.READERS)
    assert cap.__doc__.splitlines()[0].startswith("Reading and writing marker captures: Maya ASCII, C3D")


def test_the_unknown_type_error_names_every_type(tmp_path):
    path = tmp_path / "take.xyz"
    path.write_text("x")
    with pytest.raises(cap.CaptureError) as error:
        cap.read_capture(path)
    for suffix in cap.FILE_SUFFIXES + cap.MESH_SUFFIXES:
        assert suffix in str(error.value)


def test_a_folder_of_npy_files_expands_to_each_of_them(tmp_path):
    for name in ("b.npy", "a.npy", "c.npz"):
        np.save(tmp_path / name, np.zeros((2, 3, 3))) if name.endswith(".npy") else np.savez(
            tmp_path / name, points=np.zeros((2, 3, 3))
        )
    (tmp_path / "notes.txt").write_text("not a capture")
    assert cli.expand_inputs([str(tmp_path)]) == [str(tmp_path / n) for n in ("a.npy", "b.npy", "c.npz")]


def test_a_new_table_entry_is_read_and_expanded(tmp_path, monkeypatch):
    """One entry in the table is all a new format needs to be read and found in folders."""

    def read_xyz(path, *, units=None):
        return cap.Capture(points=np.zeros((1, 1, 3)), marker_names=["m"], frame_rate=10.0, source=path.name)

    monkeypatch.setitem(cap.READERS, ".xyz", cap.Reader("XYZ", read_xyz, "Test points."))
    path = tmp_path / "take.xyz"
    path.write_text("x")
    assert cap.read_capture(path).source == "take.xyz"
    assert cli.expand_inputs([str(tmp_path)]) == [str(path)]


def _folders_paragraph() -> str:
    text = (REPO_ROOT / "docs" / "stabilize.md").read_text(encoding="utf-8")
    start = text.index("- **Folders.**")
    return text[start : text.index("A folder or glob pattern", start)]


def test_the_stabilize_page_lists_the_formats_of_the_table():
    paragraph = " ".join(_folders_paragraph().split())
    assert re.findall(r"`(\.\w+)`", paragraph) == list(cap.READERS)
    names = re.findall(r"\(([^()`]+?)(?:,[^()]*)?\)", paragraph)
    assert names == cap.format_names()


def test_the_readme_lists_the_formats_of_the_table():
    readme = " ".join((REPO_ROOT / "README.md").read_text(encoding="utf-8").split())
    names = cap.format_names()
    assert f"own capture ({', '.join(names)} or a folder of meshes)" in readme
