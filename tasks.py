#!/usr/bin/env python3
"""The workbook's two jobs, runnable with nothing but Python 3.11.

    python3 tasks.py figures   # set up .venv, then execute every notebook, regenerating figures/
    python3 tasks.py test      # set up .venv, then run the unit tests and nbval over the notebooks

Both first make a virtual environment in ``.venv`` from ``environment.txt``
(only when it is missing or ``environment.txt`` changed), then run inside it.
Uses the standard library only.
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
PYTHON = VENV / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
STAMP = VENV / ".environment.sha256"
REQUIREMENTS = ROOT / "environment.txt"
NOTEBOOKS = ROOT / "notebooks"


#: Single-threaded BLAS for the jobs: the matrices here are small, two threads per
#: process on a two-core machine only contend, and one thread gives the same
#: floating-point results run after run. Set them yourself to override.
THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _run(*args: str | os.PathLike) -> None:
    print("+", " ".join(str(a) for a in args), flush=True)
    env = {**THREADS, **os.environ}
    subprocess.run([str(a) for a in args], cwd=ROOT, check=True, env=env)


def setup() -> None:
    """Create ``.venv`` and install ``environment.txt`` into it, unless already done."""
    digest = hashlib.sha256(REQUIREMENTS.read_bytes()).hexdigest()
    if PYTHON.exists() and STAMP.exists() and STAMP.read_text().strip() == digest:
        return
    if not PYTHON.exists():
        print(f"creating the virtual environment {VENV.name}/", flush=True)
        venv.create(VENV, with_pip=True)
    _run(PYTHON, "-m", "pip", "install", "--disable-pip-version-check", "-q", "-r", REQUIREMENTS)
    STAMP.write_text(digest + "\n")


#: Notebooks that read what the others wrote, so they run after them.
RUN_LAST = ("claims_ledger",)


def notebooks() -> list[Path]:
    """Every notebook, in the order the main job runs them."""
    return sorted(NOTEBOOKS.glob("*.ipynb"), key=lambda path: (path.stem in RUN_LAST, path.name))


def _strip_timestamps(book: Path) -> None:
    """Drop per-cell execution timestamps so an unchanged notebook saves unchanged."""
    notebook = json.loads(book.read_text(encoding="utf-8"))
    for cell in notebook.get("cells", []):
        cell.get("metadata", {}).pop("execution", None)
    book.write_text(json.dumps(notebook, indent=1, sort_keys=True, ensure_ascii=False) + "\n", encoding="utf-8")


def figures() -> None:
    """Execute every notebook in place; each writes its figures and tables to figures/."""
    books = notebooks()
    if not books:
        print("no notebooks yet")
        return
    total = time.perf_counter()
    for number, book in enumerate(books, 1):
        start = time.perf_counter()
        print(f"[{number}/{len(books)}] {book.relative_to(ROOT)}", flush=True)
        script = book.with_suffix(".py")
        if script.exists():  # the paired py:percent source is the one people edit
            _run(PYTHON, "-m", "jupytext", "--quiet", "--to", "ipynb", "--update",
                 script.relative_to(ROOT))
        _run(PYTHON, "-m", "jupyter", "nbconvert", "--to", "notebook", "--execute", "--inplace",
             "--ExecutePreprocessor.timeout=600", "--ExecutePreprocessor.record_timing=False",
             book.relative_to(ROOT))
        _strip_timestamps(book)
        print(f"    {time.perf_counter() - start:.1f} s", flush=True)
    print(f"all {len(books)} notebooks executed in {time.perf_counter() - total:.0f} s")
    _show_ledger_in_readme()


def _show_ledger_in_readme() -> None:
    """Copy figures/claims.md (written by the ledger notebook) between README's ledger markers."""
    ledger, readme = ROOT / "figures" / "claims.md", ROOT / "README.md"
    if not ledger.exists():
        return
    start, end = "<!-- ledger:start -->\n", "<!-- ledger:end -->"
    text = readme.read_text(encoding="utf-8")
    if start not in text or end not in text:
        print("README.md has no ledger markers; the ledger is left out of it")
        return
    before, rest = text.split(start, 1)
    after = rest.split(end, 1)[1]
    body = ledger.read_text(encoding="utf-8").strip()
    readme.write_text(f"{before}{start}{body}\n{end}{after}", encoding="utf-8")
    print("README.md shows the current claims ledger")


def test() -> None:
    """Unit and property tests of the package, then nbval over the saved notebooks."""
    args = [PYTHON, "-m", "pytest", "tests", "-q"]
    if notebooks():
        args += ["notebooks", "--nbval-lax", "--nbval-sanitize-with", "nbval_sanitize.cfg",
                 "--nbval-cell-timeout=600"]
    _run(*args)


JOBS = {"setup": setup, "figures": figures, "test": test}


def main(argv: list[str]) -> int:
    if len(argv) != 1 or argv[0] not in JOBS:
        print(__doc__.strip())
        print(f"\nusage: python3 tasks.py {{{'|'.join(JOBS)}}}", file=sys.stderr)
        return 2
    setup()
    if argv[0] != "setup":
        try:
            JOBS[argv[0]]()
        except subprocess.CalledProcessError as error:
            return error.returncode or 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
