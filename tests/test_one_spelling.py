"""One spelling: "stabilize" (with a z) in names, outputs, docs and tests."""

from __future__ import annotations

import re

from wcme.paths import REPO_ROOT

#: The other spelling, assembled so that this file does not hold it.
OTHER = re.compile("stabili" + "[s]", re.IGNORECASE)

#: Where the product's text lives.
CHECKED = ["wcme", "tests", "docs", "benchmarks", "README.md", "notebooks"]


def _files():
    for name in CHECKED:
        path = REPO_ROOT / name
        if path.is_file():
            yield path
        elif name == "notebooks":
            yield from sorted(path.glob("*.py"))
        else:
            yield from (
                p
                for p in sorted(path.rglob("*"))
                if p.is_file()
                and "__pycache__" not in p.parts
                and "_build" not in p.parts
                and p.suffix in {".py", ".md", ".json", ".txt", ".toml", ".cfg", ".rst", ".csv"}
            )


def test_the_files_checked_are_there():
    files = list(_files())
    assert REPO_ROOT / "wcme" / "cli.py" in files and REPO_ROOT / "docs" / "stabilize.md" in files


def test_stabilize_is_spelt_one_way():
    found = [
        f"{path.relative_to(REPO_ROOT)}:{number}"
        for path in _files()
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
        if OTHER.search(line)
    ]
    assert not found, "write 'stabilize' (with a z) in " + ", ".join(found[:10])


def test_the_check_finds_the_other_spelling():
    assert OTHER.search("Stabili" + "sed points") and not OTHER.search("stabilized points")
