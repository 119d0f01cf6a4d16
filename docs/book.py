"""Build the workbook's HTML book from the executed notebooks, without executing them.

Run inside the workbook's virtual environment (``python3 tasks.py book``)::

    .venv/bin/python docs/book.py [--out build/book]

1. Stages a Sphinx source folder in ``build/book-src``: ``docs/`` (this
   configuration, the method and data pages), the executed notebooks
   (``notebooks/*.ipynb``, read by myst-nb with execution off, so every
   output is the one saved by ``python3 tasks.py figures``), the figure files
   (``figures/`` copied into the site as they are) and a landing page
   generated here from ``figures/claims.csv`` and the notebooks.
2. Runs Sphinx (HTML builder) into ``build/book``.
3. Prints the site's ``index.html`` path, relative to the repository, as
   the last line.

Nothing outside ``build/`` is written.
"""

from __future__ import annotations

import argparse
import csv
import html
import json
import re
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
NOTEBOOKS = ROOT / "notebooks"
FIGURES = ROOT / "figures"
STAGE = ROOT / "build" / "book-src"
OUT = ROOT / "build" / "book"

#: Notebooks that reproduce a figure or table of the paper are named after it (``fig…``,
#: ``table…``); the book shows them first, then the studies beyond the paper: real data,
#: then the other studies, and the claims ledger last.
PAPER_PREFIXES = ("fig", "table")
BEYOND_ORDER = ("real_", "beyond_", "claims_ledger")

#: Pages that teach the method, shown before everything else (they reproduce no figure).
INTRO = ("wcme_step_by_step",)

#: Verdicts in the order the landing page lists them; a verdict not named here is listed after them.
VERDICT_ORDER = ("holds", "partly", "not resolved", "differs")


def verdict_class(verdict: str) -> str:
    """The CSS class of a verdict badge: ``verdict-holds``, ``verdict-not-resolved`` ..."""
    return "verdict-" + re.sub(r"[^a-z0-9]+", "-", verdict.lower()).strip("-")


def claim_kind(row: dict) -> str:
    """What a ledger row is about: its ``kind`` column when the ledger has one, else its source's first part."""
    kind = (row.get("kind") or "").strip()
    return kind or row["source"].split(",")[0].strip()


def ordered_verdicts(verdicts) -> list[str]:
    """The distinct verdicts, in :data:`VERDICT_ORDER` first, any others after them in their order of appearance."""
    seen = list(dict.fromkeys(verdicts))
    return [v for v in VERDICT_ORDER if v in seen] + [v for v in seen if v not in VERDICT_ORDER]


def beyond(stems) -> list[str]:
    """The stems of the studies beyond the paper, in the book's order (see :data:`BEYOND_ORDER`)."""
    rest = [stem for stem in stems if not stem.startswith(PAPER_PREFIXES) and stem not in INTRO]
    rank = [next((i for i, p in enumerate(BEYOND_ORDER) if s.startswith(p)), len(BEYOND_ORDER)) for s in rest]
    return [stem for _, stem in sorted(zip(rank, rest, strict=True))]


_SAVED = re.compile(r"\bfigures/[\w./-]*\w")


def notebook_title(notebook: dict) -> str:
    """The first level-1 Markdown heading of a notebook (its page title)."""
    for cell in notebook["cells"]:
        if cell["cell_type"] != "markdown":
            continue
        for line in "".join(cell["source"]).splitlines():
            if line.startswith("# "):
                return line[2:].strip()
    raise ValueError("a notebook of the workbook has no level-1 heading; start it with '# Title'")


def paper_label(title: str) -> str:
    """``"Fig. 5a"`` from ``"Fig. 5a: ..."``; the studies beyond the paper get ``"beyond the paper"``."""
    match = re.match(r"((?:Fig\.|Table)\s*\w+)\s*:", title)
    return match.group(1) if match else "beyond the paper"


def sections(notebook: dict) -> list[tuple[int, str, list[int]]]:
    """``(level, title, cell numbers)`` for every heading of the notebook, in order.

    A cell belongs to the section of the last heading above it (or in it).
    """
    found = []
    for number, cell in enumerate(notebook["cells"]):
        if cell["cell_type"] == "markdown":
            for line in "".join(cell["source"]).splitlines():
                match = re.match(r"(#{1,3}) (.+)", line)
                if match:
                    found.append((len(match.group(1)), match.group(2).strip(), []))
        if found:
            found[-1][2].append(number)
    return found


def anchor(title: str) -> str:
    """The HTML id Sphinx gives a section titled ``title``."""
    from docutils.nodes import make_id

    return make_id(title)


def cell_text(cell: dict) -> str:
    """A cell's source and the text of its outputs."""
    parts = ["".join(cell["source"])]
    for output in cell.get("outputs", []):
        parts.append("".join(output.get("text", "")))
        parts.append("".join(output.get("data", {}).get("text/plain", "")))
    return "\n".join(parts)


def measuring_section(notebook: dict, keys, source: str = "") -> str:
    """Title of the section that measures a claim.

    The rule, in order: a section (below the title) whose heading names the
    claim's source in the paper ("Table 1, ours beside the paper's" for a
    Table 1 claim); the section of the first code cell whose source or
    printed output names one of the claim's measurement keys (the cell that
    records them excepted); the notebook's "What we found" section, where
    every notebook states its numbers against the paper's claim; the title.
    """
    found = sections(notebook)
    label = source.split(",")[0].strip()
    if label:
        for level, title, _ in found:
            if level > 1 and re.search(rf"\b{re.escape(label)}(?![\w])", title):
                return title
    for key in keys:
        for level, title, cells in found:
            if level > 1 and any(
                re.search(rf"\b{re.escape(key)}\b", cell_text(notebook["cells"][c]))
                and "measurements.record(" not in "".join(notebook["cells"][c]["source"])
                for c in cells
                if notebook["cells"][c]["cell_type"] == "code"
            ):
                return title
    for _level, title, _ in found:
        if title.lower().startswith("what we found"):
            return title
    return found[0][1]


def saved_figures(notebook: dict) -> list[str]:
    """The figure and table files a notebook's outputs say it saved (``figures/...``), in order."""
    files = []
    for cell in notebook["cells"]:
        for output in cell.get("outputs", []):
            for line in "".join(output.get("text", "")).splitlines():
                if not line.startswith("saved "):
                    continue
                for path in _SAVED.findall(line):
                    if path not in files and not path.endswith(".svg"):
                        files.append(path)
    return files


def _claim_keys(rows: list[dict]) -> list[tuple]:
    """The measurement keys of each ledger row (rows follow ``wcme.claims.default_claims()``)."""
    try:
        from wcme import claims
    except ImportError:
        return [()] * len(rows)
    defined = claims.default_claims()
    if len(defined) != len(rows):
        return [()] * len(rows)
    return [
        tuple(claim.keys) if claim.notebook == row["notebook"] else () for claim, row in zip(defined, rows)
    ]


def _missing_data(stem: str) -> str | None:
    try:
        from wcme.workbook import missing_data
    except ImportError:
        return None
    return missing_data(stem)


def result_table(rows: list[dict]) -> str:
    """The claims' verdicts counted per kind of claim, as an HTML table (one row per kind)."""
    verdicts = ordered_verdicts(row["verdict"] for row in rows)
    kinds = list(dict.fromkeys(claim_kind(row) for row in rows))
    head = "".join(
        f'<th><span class="verdict {verdict_class(v)}">{html.escape(v)}</span></th>' for v in verdicts
    )
    body = []
    for kind in kinds:
        of_kind = [row for row in rows if claim_kind(row) == kind]
        cells = "".join(f"<td>{sum(row['verdict'] == v for row in of_kind) or ''}</td>" for v in verdicts)
        body.append(f"<tr><td>{html.escape(kind)}</td>{cells}<td>{len(of_kind)}</td></tr>")
    totals = "".join(f"<td>{sum(row['verdict'] == v for row in rows)}</td>" for v in verdicts)
    return (
        '<table class="result">'
        f"<thead><tr><th>claims about</th>{head}<th>claims</th></tr></thead>"
        f"<tbody>{''.join(body)}</tbody>"
        f"<tfoot><tr><td>all</td>{totals}<td>{len(rows)}</td></tr></tfoot></table>"
    )


def figure_grid(books: dict[str, dict], stems: list[str]) -> str:
    """Thumbnails of the first figure each page saved, each linking to its page (HTML)."""
    tiles = []
    for stem in stems:
        pictures = [path for path in saved_figures(books[stem]) if path.endswith(".png")]
        if not pictures:
            continue
        title = notebook_title(books[stem])
        tiles.append(
            f'<a class="figure-tile" href="notebooks/{stem}.html">'
            f'<img src="{html.escape(pictures[0])}" alt="{html.escape(title)}" loading="lazy">'
            f"<span>{html.escape(title)}</span></a>"
        )
    return f'<div class="figure-grid">{"".join(tiles)}</div>'


def landing_page(books: dict[str, dict]) -> str:
    """The book's index page (MyST Markdown with raw HTML tables)."""
    later = beyond(books)
    intro = [stem for stem in INTRO if stem in books]
    paper = [stem for stem in books if stem not in later and stem not in intro]
    stems = intro + paper + later
    with (FIGURES / "claims.csv").open(encoding="utf-8", newline="") as handle:
        rows = list(csv.DictReader(handle))
    verdicts = ordered_verdicts(row["verdict"] for row in rows)
    counts = {verdict: sum(row["verdict"] == verdict for row in rows) for verdict in verdicts}

    figure_rows = []
    for stem in stems:
        title = notebook_title(books[stem])
        files = saved_figures(books[stem])
        links = []
        for path in files:
            name = Path(path).name
            link = f'<a class="figure-file" href="{html.escape(path)}">{html.escape(name)}</a>'
            vector = Path(path).with_suffix(".svg")
            if Path(path).suffix == ".png" and (ROOT / vector).exists():
                link += f' (<a href="{html.escape(vector.as_posix())}">SVG</a>)'
            links.append(link)
        label = "how WCME works" if stem in intro else paper_label(title)
        figure_rows.append(
            f'<tr data-notebook="{stem}"><td>{html.escape(label)}</td>'
            f'<td><a class="page-link" href="notebooks/{stem}.html">{html.escape(title)}</a></td>'
            f"<td>{'<br>'.join(links) or '—'}</td></tr>"
        )

    keys = _claim_keys(rows)
    ledger_rows = []
    for row, claim_keys in zip(rows, keys):
        stem = row["notebook"]
        book = books.get(stem)
        if book is not None:
            section = measuring_section(book, claim_keys, row["source"])
            where = (
                f'<a class="claim-link" href="notebooks/{stem}.html#{anchor(section)}">'
                f"{html.escape(paper_label(notebook_title(book)) if stem not in later else stem)}"
                f" § {html.escape(section)}</a>"
            )
        else:
            where = html.escape(stem)
        reason = _missing_data(stem)
        if reason:
            where += (
                '<br><span class="not-rerun" title="' + html.escape(reason) + '">recorded when the '
                "data was present; not re-run where this book was built</span>"
            )
        verdict = row["verdict"]
        ledger_rows.append(
            f'<tr class="claim"><td>{html.escape(row["claim"])}</td><td>{html.escape(row["source"])}</td>'
            f"<td>{html.escape(row['paper'])}</td><td>{html.escape(row['measured'])}</td>"
            f'<td><span class="verdict {verdict_class(verdict)}">{html.escape(verdict)}</span></td>'
            f"<td>{where}</td></tr>"
        )

    intro_pages = "\n".join(f"notebooks/{stem}" for stem in intro)
    pages = "\n".join(f"notebooks/{stem}" for stem in paper)
    beyond_pages = "\n".join(f"notebooks/{stem}" for stem in later)
    summary = ", ".join(
        f'<span class="verdict {verdict_class(v)}">{n} {html.escape(v)}</span>' for v, n in counts.items()
    )
    start = (
        f"New to the method? [{html.escape(notebook_title(books[intro[0]]))}](notebooks/{intro[0]}.ipynb) "
        "plays the weight loop on one frame, iteration by iteration."
        if intro
        else ""
    )
    return f"""# WCME: a reproduction workbook

**The paper.** J. Rurainsky, *Weight Compensated Motion Estimation for Facial
Deformation Analysis*, claims that a simple re-weighting separates the rigid
motion of a head from the deformation of the face, with no rigid points
chosen by hand: each frame's rotation and translation are fitted by weighted
least squares, and after every fit each point gets a cos²-shaped weight of
its residual, so points that deform fall out of the fit. On a synthetic
model the paper reports rotation errors near a hundredth of a degree
(Table 1) and fewer points used while the model deforms (Fig. 4); on a
captured talking face, results almost as good as a hand-picked set of
rigid points (Fig. 5), a deformation map concentrated around the mouth
(Fig. 6) and a compact eigen basis of the deformation (Fig. 7).
{start}

## The result

{len(rows)} claims were checked: {summary}. Per kind of claim:

{result_table(rows)}

Every verdict is computed by a stated rule of `wcme.claims` from the numbers
the notebooks recorded; the [full ledger](#the-claims-ledger) below lists
each claim, its numbers and the section that measures it.

## The figures, reproduced

{figure_grid(books, intro + paper)}

**This book** shows every notebook of the workbook as it was last executed
(`python3 tasks.py figures`), without running anything: each page states the
paper's claim, reproduces it and ends with what we found, in numbers the
notebook recorded. The [method](method.md) page restates the method, the
choices the paper leaves open with the package's defaults, and the traps;
the [data](data.md) page credits every real dataset.

## Figures and tables → pages

Every figure is saved as a PNG and, beside it, as an SVG for papers and
slides (files in `figures/` of the repository).

<table class="figure-map">
<thead><tr><th>paper</th><th>page</th><th>files</th></tr></thead>
<tbody>
{chr(10).join(figure_rows)}
</tbody>
</table>

The paper's Fig. 1 is not reproduced: it is one frame of the paper's own
capture (a face with markers seen by a high-speed camera through a double
mirror, two virtual views turned ±31° about the z axis), a picture of the
recording setup rather than a result, and the capture is not public. The
real-data pages run the analysis on public captures instead.

## The claims ledger

{len(rows)} claims: {summary}. Each row links to the page and section that
measures it. The verdicts are computed by the stated rules of
`wcme.claims` from the numbers the notebooks recorded
(`figures/claims.csv`); none is typed by hand. The rules are listed on the
[claims ledger page](notebooks/claims_ledger.ipynb).

<table class="ledger">
<thead><tr><th>claim</th><th>source</th><th>paper</th><th>measured</th><th>verdict</th><th>measured in</th></tr></thead>
<tbody>
{chr(10).join(ledger_rows)}
</tbody>
</table>

```{{toctree}}
:hidden:
:caption: Start here

{intro_pages}
```

```{{toctree}}
:hidden:
:caption: About

method
data
```

```{{toctree}}
:hidden:
:caption: The paper's figures and tables

{pages}
```

```{{toctree}}
:hidden:
:caption: Beyond the paper

{beyond_pages}
```
"""


def title_first(notebook: dict) -> dict:
    """The notebook with its title cell first, for the page: a leading imports cell without output
    moves below the title and the paper's claim (the saved notebook is not changed)."""
    cells = notebook["cells"]
    if (
        len(cells) > 1
        and cells[0]["cell_type"] == "code"
        and not cells[0].get("outputs")
        and cells[1]["cell_type"] == "markdown"
        and "".join(cells[1]["source"]).startswith("# ")
    ):
        notebook = {**notebook, "cells": [cells[1], cells[0], *cells[2:]]}
    return notebook


def stage() -> None:
    """Lay out the Sphinx source folder in :data:`STAGE` (replacing an earlier one)."""
    if STAGE.exists():
        shutil.rmtree(STAGE)
    shutil.copytree(DOCS, STAGE, ignore=shutil.ignore_patterns("book.py", "__pycache__"))
    (STAGE / "notebooks").mkdir()
    books = {}
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        notebook = json.loads(path.read_text(encoding="utf-8"))
        books[path.stem] = notebook
        (STAGE / "notebooks" / path.name).write_text(json.dumps(title_first(notebook)), encoding="utf-8")
    extra = STAGE / "_extra" / "figures"
    shutil.copytree(FIGURES, extra)
    (STAGE / "index.md").write_text(landing_page(books), encoding="utf-8")


def build(out: Path = OUT) -> Path:
    """Stage and build the book; returns the path of its ``index.html``."""
    from sphinx.cmd.build import build_main

    stage()
    if out.exists():
        shutil.rmtree(out)
    code = build_main(
        [
            "-b",
            "html",
            "-q",
            "-W",
            "--keep-going",
            "-d",
            str(ROOT / "build" / "book-doctrees"),
            str(STAGE),
            str(out),
        ]
    )
    if code != 0:
        raise SystemExit(f"sphinx could not build the book (exit {code}); see its messages above")
    return out / "index.html"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="output folder (default build/book)")
    args = parser.parse_args(argv)
    index = build(args.out.resolve())
    try:
        shown = index.relative_to(Path.cwd())
    except ValueError:
        shown = index
    print(shown.as_posix())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
