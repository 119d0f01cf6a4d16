"""No saved output shows a path of the machine that made it.

Checked: every output of every saved notebook, the text metadata of every
PNG, the text of every SVG, and the CSV / JSON / Markdown files in figures/.
A machine path is a ``PosixPath(...)``/``WindowsPath(...)`` repr, a string
that starts at the filesystem root (``/home/...``, ``C:\\...``; URLs are not
paths), or this checkout's own location.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "figures"
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

_URL = re.compile(r"[a-z][a-z0-9+.-]*://[^\s\"'<>)]*", re.IGNORECASE)
_ABSOLUTE = re.compile(
    r"(?:PosixPath|WindowsPath|PurePosixPath|PureWindowsPath)\("  # a pathlib repr
    r"|(?:^|[\s'\"(\[=,:;])/[A-Za-z0-9_.~-]+/"  # /dir/... at a token's start
    r"|(?:^|[\s'\"(\[=,;])[A-Za-z]:[\\/][A-Za-z0-9_.~-]"  # C:\... or C:/...
)


def machine_paths(text: str) -> list[str]:
    """The pieces of ``text`` that look like absolute paths of a machine (URLs excepted)."""
    text = _URL.sub("URL", text)
    found = [match.group(0).strip() for match in _ABSOLUTE.finditer(text)]
    found += [str(place) for place in (ROOT, ROOT.parent) if str(place) in text and str(place) != "/"]
    return found


def test_machine_paths_catches_paths_and_spares_urls():
    assert machine_paths("PosixPath('figures/x.png')")
    assert machine_paths("saved /home/someone/wcme/figures/x.png")
    assert machine_paths("'/tmp/x/clone/figures/a.png'")
    assert machine_paths(r"written to C:\Users\someone\x.png")
    assert machine_paths(f"in {ROOT / 'figures'}")
    assert not machine_paths("see https://github.com/bigoMay/AnimFace/raw/6b5063b/MoCapData/a.ma")
    assert not machine_paths("saved figures/fig02_line_fitting.png (vector: figures/fig02_line_fitting.svg)")
    assert not machine_paths("ratio 0.959 / 1 mm, rot x / y / z, 12 m/s, cos/cos²")


def _output_texts(output: dict):
    if "text" in output:
        yield "".join(output["text"])
    for kind, value in output.get("data", {}).items():
        if kind.startswith("text/") or kind.endswith("json"):
            yield (
                value
                if isinstance(value, str)
                else "".join(value)
                if isinstance(value, list)
                else json.dumps(value)
            )
    if "traceback" in output:
        yield "\n".join(output["traceback"])


@pytest.mark.skipif(not NOTEBOOKS, reason="no notebooks yet")
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_outputs_show_no_machine_path(path):
    notebook = json.loads(path.read_text(encoding="utf-8"))
    bad = []
    for number, cell in enumerate(notebook["cells"]):
        for output in cell.get("outputs", []):
            for text in _output_texts(output):
                bad += [f"cell {number}: {piece}" for piece in machine_paths(text)]
    assert not bad, f"{path.name} shows machine paths in its outputs: {bad[:5]}"


def _figure_files(*suffixes):
    return sorted(p for p in FIGURES.rglob("*") if p.suffix in suffixes)


@pytest.mark.parametrize("path", _figure_files(".png"), ids=lambda p: p.name)
def test_png_metadata_shows_no_machine_path(path):
    with Image.open(path) as image:
        texts = [
            f"{key}={value}"
            for key, value in {**image.info, **getattr(image, "text", {})}.items()
            if isinstance(value, (str, bytes))
        ]
    bad = [piece for text in texts for piece in machine_paths(str(text))]
    assert not bad, f"{path.name} carries machine paths in its metadata: {bad}"


@pytest.mark.parametrize("path", _figure_files(".svg", ".csv", ".json", ".md"), ids=lambda p: p.name)
def test_figure_text_files_show_no_machine_path(path):
    bad = machine_paths(path.read_text(encoding="utf-8"))
    assert not bad, f"{path.relative_to(ROOT)} holds machine paths: {bad[:5]}"
