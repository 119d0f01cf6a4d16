"""The saved figures are usable: small enough to open, and every axis says what it measures.

Read from the SVG files in ``figures/`` (matplotlib writes every text of a
figure into its SVG as a comment beside the drawn glyphs, and every axis as a
group holding its ticks and its label), so the check sees exactly what a
reader sees:

* every SVG is under :data:`MAX_SVG_BYTES` (shaded meshes are rasterised
  inside the vector file by ``wcme.plotting.draw_mesh``);
* every axis whose tick labels are numbers has a label, unless it repeats the
  ticks of a labelled axis of the same figure and direction (an axis shared by
  a row or a column of panels, labelled once);
* every such label names its unit (``[mm]``, ``(arbitrary units)``, ``(no unit)``)
  or is a count or a ratio (:data:`UNITLESS`), which have none.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "figures"
SVGS = sorted(FIGURES.glob("*.svg"))

#: Largest SVG accepted, bytes.
MAX_SVG_BYTES = 1_000_000

_SVG = "{http://www.w3.org/2000/svg}"
_TEXT = re.compile(r'<g id="(text_\d+)">\s*<!--\s*(.*?)\s*-->', re.S)
_NUMBER = re.compile(r"^[\s−\-+0-9.,eE×^{}%°]*$")

#: A label names a unit: in brackets, or in parentheses with a unit word.
_UNIT = re.compile(
    r"\[[^\]]+\]|\((?:[^)]*\b(?:arbitrary units|no unit|fraction[^)]*|mm|cm|m|deg|s|px|%))\)|arbitrary units",
)

#: Words of labels that count something or divide like by like, so have no unit.
UNITLESS = re.compile(
    r"\b(?:frame|iteration|number of|vertices|markers|landmarks|points|basis shapes|eigenvectors|k|"
    r"share|ratio|precision|recall|normalised|log10|worst of)\b|/|\bclip\b",
    re.IGNORECASE,
)


def axes_of(svg_text: str) -> list[dict]:
    """Every axis of a matplotlib SVG: ``{"axes", "direction", "ticks", "label"}`` (label "" when none)."""
    comments = dict(_TEXT.findall(svg_text))
    root = ET.fromstring(svg_text)
    found = []
    for axes in root.iter(f"{_SVG}g"):
        if not axes.get("id", "").startswith("axes_"):
            continue
        for axis in axes:
            if not axis.get("id", "").startswith("matplotlib.axis_"):
                continue
            tick_groups = [g for g in axis if g.get("id", "").startswith(("xtick_", "ytick_"))]
            if not tick_groups:
                continue
            ticks = [
                comments.get(text.get("id"), "")
                for group in tick_groups
                for text in group.iter(f"{_SVG}g")
                if text.get("id", "").startswith("text_")
            ]
            labels = [comments.get(g.get("id"), "") for g in axis if g.get("id", "").startswith("text_")]
            found.append(
                {
                    "axes": axes.get("id"),
                    "direction": tick_groups[0].get("id")[0],
                    "ticks": tuple(ticks),
                    "label": " ".join(labels).strip(),
                }
            )
    return found


def _numeric(ticks) -> bool:
    return any(_NUMBER.match(re.sub(r"\\mathdefault|[$]", "", tick)) for tick in ticks if tick)


def label_problems(svg_text: str) -> list[str]:
    """What is wrong with the axis labels of one SVG figure (empty when nothing)."""
    axes = [axis for axis in axes_of(svg_text) if _numeric(axis["ticks"])]
    labelled = {(axis["direction"], axis["ticks"]) for axis in axes if axis["label"]}
    problems = []
    for axis in axes:
        where = f"{axis['axes']} {axis['direction']} axis"
        if not axis["label"]:
            if (axis["direction"], axis["ticks"]) not in labelled:
                problems.append(f"{where} (ticks {', '.join(axis['ticks'][:3])} ...) has no label")
        elif not (_UNIT.search(axis["label"]) or UNITLESS.search(axis["label"])):
            problems.append(f"{where} label {axis['label']!r} names no unit")
    return problems


def _figure_svg(tmp_path, build) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2)
    build(axes)
    path = tmp_path / "figure.svg"
    fig.savefig(path)
    plt.close(fig)
    return path.read_text(encoding="utf-8")


def test_the_check_finds_a_missing_label_and_a_missing_unit(tmp_path):
    def unlabelled(axes):
        axes[0].plot([0, 1], [0, 2])
        axes[0].set(xlabel="time [s]", ylabel="error")
        axes[1].plot([0, 3], [5, 7])

    problems = label_problems(_figure_svg(tmp_path, unlabelled))
    assert any("axes_1 y axis label 'error' names no unit" in p for p in problems), problems
    assert sum("has no label" in p for p in problems) == 2, problems

    def labelled(axes):
        for ax in axes:
            ax.plot([0, 1], [0, 2])
        axes[0].set(xlabel="time [s]", ylabel="y (arbitrary units)")
        axes[1].set(xlabel="time [s]", ylabel="vertices used")

    assert label_problems(_figure_svg(tmp_path, labelled)) == []


def test_a_shared_axis_needs_one_label(tmp_path):
    def shared(axes):
        for ax in axes:
            ax.plot([0, 1], [0, 2])
            ax.set_xlabel("x [m]")
        axes[0].set_ylabel("y [m]")

    assert label_problems(_figure_svg(tmp_path, shared)) == []


@pytest.mark.skipif(not SVGS, reason="no figures yet (run python3 tasks.py figures)")
@pytest.mark.parametrize("path", SVGS, ids=lambda p: p.stem)
def test_svg_is_small_enough(path):
    size = path.stat().st_size
    assert size < MAX_SVG_BYTES, (
        f"{path.name} is {size / 1e6:.1f} MB; rasterise its dense artists "
        "(draw_mesh does; set_rasterized(True) on large scatters) and re-run its notebook"
    )


@pytest.mark.skipif(not SVGS, reason="no figures yet (run python3 tasks.py figures)")
@pytest.mark.parametrize("path", SVGS, ids=lambda p: p.stem)
def test_every_axis_is_labelled_with_its_unit(path):
    problems = label_problems(path.read_text(encoding="utf-8"))
    assert not problems, f"{path.name}: {'; '.join(problems)}"
