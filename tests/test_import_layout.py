"""The package's modules import one another without a cycle, and never by name at run time.

Every import of a wcme module anywhere in a file (at the top, inside a
function, relative or absolute) is an edge of the import graph; the graph
must have no cycle, so that every module can be read (and tested) on top of
the modules below it. ``importlib.import_module`` or ``__import__`` of a
wcme module would hide an edge from this test and from a reader, so it is
not allowed either.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "wcme"
ROOT = Path(__file__).resolve().parent.parent / PACKAGE


def module_name(path: Path, root: Path = ROOT, package: str = PACKAGE) -> str:
    """Dotted name of the module in ``path`` (a package's ``__init__.py`` is the package)."""
    parts = [package, *path.relative_to(root).with_suffix("").parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(name: str, level: int, importer: str, is_package: bool) -> str:
    """Absolute name of ``from <level dots><name> import ...`` written in module ``importer``."""
    if level == 0:
        return name
    base = importer.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def imported_modules(source: str, importer: str, is_package: bool, modules: set[str], package: str = PACKAGE):
    """The modules of ``modules`` that ``source`` imports, and its run-time imports by name.

    Returns
    -------
    edges : set of str
        Every module of ``modules`` imported anywhere in the file: ``import
        a.b``, ``from a import b`` (``a.b`` when it is a module, else ``a``),
        relative or absolute, at any depth.
    dynamic : list of str
        Descriptions of ``importlib.import_module(...)`` / ``__import__(...)``
        calls whose first argument names the package (or is not a literal).
    """
    edges, dynamic = set(), []

    def owner(name):
        # the module a dotted name lives in: the longest prefix that is a module
        parts = name.split(".")
        for stop in range(len(parts), 0, -1):
            candidate = ".".join(parts[:stop])
            if candidate in modules:
                return candidate
        return None

    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found = owner(alias.name)
                if found:
                    edges.add(found)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(node.module or "", node.level, importer, is_package)
            for alias in node.names:
                found = owner(f"{base}.{alias.name}") or owner(base)
                if found:
                    edges.add(found)
        elif isinstance(node, ast.Call):
            function = node.func
            called = (
                function.attr
                if isinstance(function, ast.Attribute)
                else function.id
                if isinstance(function, ast.Name)
                else None
            )
            if called in ("import_module", "__import__"):
                argument = node.args[0] if node.args else None
                literal = isinstance(argument, ast.Constant) and isinstance(argument.value, str)
                if (
                    not literal
                    or argument.value.split(".")[0] in (package, "")
                    or argument.value.startswith(".")
                ):
                    text = ast.unparse(argument) if argument is not None else ""
                    dynamic.append(f"line {node.lineno}: {called}({text})")
    edges.discard(importer)
    return edges, dynamic


def import_graph(root: Path = ROOT, package: str = PACKAGE):
    """``{module: set of imported wcme modules}`` and ``{module: run-time imports}`` of every file."""
    paths = sorted(root.rglob("*.py"))
    modules = {module_name(path, root, package): path for path in paths}
    graph, dynamic = {}, {}
    for name, path in modules.items():
        edges, calls = imported_modules(
            path.read_text(encoding="utf-8"), name, path.name == "__init__.py", set(modules), package
        )
        graph[name] = edges
        if calls:
            dynamic[name] = calls
    return graph, dynamic


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle ``[a, b, ..., a]`` of ``graph``, or None."""
    state = {}  # 1: on the current path, 2: done
    path = []

    def visit(node):
        state[node] = 1
        path.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return path[path.index(target) :] + [target]
            if target not in state:
                found = visit(target)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_wcme_modules_import_one_another_without_a_cycle():
    graph, _ = import_graph()
    assert len(graph) > 20, f"found only {len(graph)} modules under {ROOT}"
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_wcme_module_is_imported_by_name_at_run_time():
    _, dynamic = import_graph()
    assert not dynamic, "wcme modules imported by importlib/__import__ (use a normal import): " + "; ".join(
        f"{module}: {', '.join(calls)}" for module, calls in sorted(dynamic.items())
    )


# The checks themselves, on small made-up packages.


def _graph_of(tmp_path, files: dict[str, str]):
    root = tmp_path / "pkg"
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return import_graph(root, "pkg")


def test_a_cycle_through_a_function_level_relative_import_is_found(tmp_path):
    graph, _ = _graph_of(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "from .b import thing\n",
            "b.py": "def f():\n    from . import c\n",
            "c.py": "import pkg.a\n",
            "d.py": "from pkg import a\n",
        },
    )
    assert graph["pkg.b"] == {"pkg.c"} and graph["pkg.c"] == {"pkg.a"} and graph["pkg.d"] == {"pkg.a"}
    assert find_cycle(graph) == ["pkg.a", "pkg.b", "pkg.c", "pkg.a"]


def test_a_layered_package_has_no_cycle(tmp_path):
    graph, dynamic = _graph_of(
        tmp_path,
        {
            "__init__.py": "from .top import run\n",
            "top.py": "from . import low\nfrom .sub.deep import x\nimport numpy\n",
            "sub/__init__.py": "",
            "sub/deep.py": "from ..low import y\nimport importlib\nimportlib.import_module('numpy')\n",
            "low.py": "import numpy\n",
        },
    )
    assert graph["pkg.top"] == {"pkg.low", "pkg.sub.deep"} and graph["pkg.sub.deep"] == {"pkg.low"}
    assert find_cycle(graph) is None
    assert dynamic == {}


@pytest.mark.parametrize(
    "call",
    [
        "importlib.import_module('pkg.a')",
        "import_module(name)",
        "__import__('pkg.a')",
        "import_module('.a', 'pkg')",
    ],
)
def test_an_import_by_name_of_a_package_module_is_reported(tmp_path, call):
    _, dynamic = _graph_of(tmp_path, {"__init__.py": "", "a.py": "", "b.py": f"def f(name):\n    {call}\n"})
    assert list(dynamic) == ["pkg.b"] and call.split("(")[0].split(".")[-1] in dynamic["pkg.b"][0]
