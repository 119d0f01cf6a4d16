"""CONTRIBUTING.md's layer table names every module once, and no module imports a layer above its own."""

from __future__ import annotations

import re
from pathlib import Path

from tests.test_import_layout import import_graph

CONTRIBUTING = Path(__file__).resolve().parent.parent / "CONTRIBUTING.md"


def layers(text: str) -> list[tuple[str, list[str]]]:
    """``[(layer, [module names])]`` of the "Layout" section's table, from the bottom layer up.

    A module cell names modules in backticks: ``name`` is ``wcme.name``, ``name/`` every
    module of the sub-package ``wcme.name``.
    """
    section = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and not line.startswith("| layer")]
    found = []
    for row in rows:
        cells = [cell.strip() for cell in row.strip("|").split("|")]
        found.append((cells[0], re.findall(r"`([\w/]+)`", cells[1])))
    return found


def layer_of(graph: dict, table: list[tuple[str, list[str]]]) -> dict[str, int]:
    """Each module of ``graph`` (but the package itself) to the index of its layer (0 = bottom)."""
    index: dict[str, int] = {}
    for position, (_, names) in enumerate(table):
        for name in names:
            if name.endswith("/"):
                package = "wcme." + name.rstrip("/")
                for module in graph:
                    if module == package or module.startswith(package + "."):
                        index[module] = position
            else:
                index["wcme." + name] = position
    return index


def upward_imports(graph: dict, index: dict[str, int]) -> list[str]:
    """``"a -> b"`` for every import of a module in a higher layer (the package's face excepted)."""
    return [
        f"{importer} ({index[importer]}) -> {target} ({index[target]})"
        for importer, targets in sorted(graph.items())
        if importer in index
        for target in sorted(targets)
        if target in index and index[target] > index[importer]
    ]


def test_the_layer_table_names_every_module_once():
    graph, _ = import_graph()
    table = layers(CONTRIBUTING.read_text(encoding="utf-8"))
    named = [name for _, names in table for name in names]
    assert len(named) == len(set(named)), f"named twice: {sorted({n for n in named if named.count(n) > 1})}"
    index = layer_of(graph, table)
    missing = sorted(set(graph) - set(index) - {"wcme"})
    assert not missing, f"CONTRIBUTING.md's layer table leaves out {missing}"
    unknown = sorted(set(index) - set(graph))
    assert not unknown, f"CONTRIBUTING.md's layer table names modules that do not exist: {unknown}"


def test_no_module_imports_a_layer_above_its_own():
    graph, _ = import_graph()
    index = layer_of(graph, layers(CONTRIBUTING.read_text(encoding="utf-8")))
    assert not upward_imports(graph, index)


def test_an_upward_import_is_seen():
    graph = {"wcme.low": {"wcme.high"}, "wcme.high": set()}
    table = [("bottom", ["low"]), ("top", ["high"])]
    assert upward_imports(graph, layer_of(graph, table)) == ["wcme.low (0) -> wcme.high (1)"]
    assert upward_imports({"wcme.low": set(), "wcme.high": {"wcme.low"}}, layer_of(graph, table)) == []
