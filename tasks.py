#!/usr/bin/env python3
"""The workbook's jobs, runnable with nothing but Python 3.11.

    python3 tasks.py figures          # execute every notebook, regenerating figures/
    python3 tasks.py figures NAME...  # only the notebooks named (then the claims ledger)
    python3 tasks.py test             # ruff, the unit tests, then nbval over the saved notebooks
    python3 tasks.py unit             # the unit tests alone
    python3 tasks.py book             # the HTML book from the executed notebooks (build/book/)
    python3 tasks.py mutants [MODULE] # mutation testing of the decision modules (mutation.toml)
    python3 tasks.py mutants --resume MODULE  # go on from the module's last (interrupted) run

Each first makes a virtual environment in ``.venv`` from ``environment.txt``
(only when it is missing or ``environment.txt`` changed), then runs inside it.
Notebooks whose real data is missing are skipped, with the reason. The
claims ledger's notebook reads every other notebook's recorded numbers, so
it runs last, and ``figures NAME`` reruns it after the notebooks named.
Uses the standard library only.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import time
import tomllib
import venv
from pathlib import Path
from typing import NamedTuple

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


#: Notebooks that read what the others recorded, so they run after them in every job
#: (the same rule as ``wcme.workbook.RUN_LAST``, which nbval's ordering uses).
RUN_LAST = ("claims_ledger",)

#: Where the main job keeps each notebook's execution log (shown only when it fails).
LOGS = ROOT / "build" / "logs"


def notebooks() -> list[Path]:
    """Every notebook, in the order the main job runs them."""
    return sorted(NOTEBOOKS.glob("*.ipynb"), key=lambda path: (path.stem in RUN_LAST, path.name))


def _strip_timestamps(book: Path) -> None:
    """Drop per-cell execution timestamps so an unchanged notebook saves unchanged."""
    notebook = json.loads(book.read_text(encoding="utf-8"))
    for cell in notebook.get("cells", []):
        cell.get("metadata", {}).pop("execution", None)
    book.write_text(
        json.dumps(notebook, indent=1, sort_keys=True, ensure_ascii=False) + "\n", encoding="utf-8"
    )


def _quiet(*args: str | os.PathLike, log: Path | None = None) -> subprocess.CompletedProcess:
    """Run a command in the venv's environment, its output captured (into ``log`` when given)."""
    env = {**THREADS, **os.environ}
    result = subprocess.run(
        [str(a) for a in args], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(result.stdout, encoding="utf-8")
    return result


def _select(names: list[str]) -> list[Path]:
    """The notebooks named (stems or paths), plus the ledger when a notebook it reads is among them."""
    books = notebooks()
    if not names:
        return books
    by_stem = {book.stem: book for book in books}
    chosen, unknown = set(), []
    for name in names:
        stem = Path(name).stem
        (chosen.add(stem) if stem in by_stem else unknown.append(name))
    if unknown:
        raise SystemExit(f"no notebook named {', '.join(unknown)}; choose from: {', '.join(by_stem)}")
    # Every notebook records numbers that the ledger reads: rerun it after them.
    if chosen - set(RUN_LAST):
        chosen |= {stem for stem in RUN_LAST if stem in by_stem}
    return [book for book in books if book.stem in chosen]


def _missing_data(books: list[Path]) -> dict[str, str]:
    """``{stem: one-line reason}`` for the notebooks whose real data is not available here."""
    code = (
        "import json, sys; from wcme.workbook import missing_data; "
        "print(json.dumps({a: missing_data(a) for a in sys.argv[1:]}))"
    )
    result = _quiet(PYTHON, "-c", code, *(book.stem for book in books))
    if result.returncode != 0:
        raise SystemExit(f"could not read the notebooks' data requirements:\n{result.stdout}")
    reasons = json.loads(result.stdout.strip().splitlines()[-1])
    return {stem: reason for stem, reason in reasons.items() if reason}


def figures(names: list[str] | None = None) -> int:
    """Execute the notebooks in place (all, or those named); each writes its files to figures/.

    Prints one line per notebook (ran, skipped with the reason, or failed, and
    the time it took) and a summary; the log of a notebook is shown only when
    it fails. A failure does not stop the others; the exit code is 1 when any
    failed. A notebook whose real data is missing is skipped and keeps its
    last executed outputs; the ledger then reads its recorded numbers.
    """
    books = _select(list(names or []))
    if not books:
        print("no notebooks yet")
        return 0
    total = time.perf_counter()
    scripts = [
        book.with_suffix(".py").relative_to(ROOT) for book in books if book.with_suffix(".py").exists()
    ]
    if scripts:  # the paired py:percent source is the one people edit
        synced = _quiet(PYTHON, "-m", "jupytext", "--quiet", "--to", "ipynb", "--update", *scripts)
        if synced.returncode != 0:
            print(synced.stdout)
            raise SystemExit("jupytext could not update the notebooks from their .py scripts")
    missing = _missing_data(books)
    width = max(len(book.stem) for book in books)
    status = {"ran": [], "skipped": [], "failed": []}
    for number, book in enumerate(books, 1):
        print(f"[{number:>2}/{len(books)}] {book.stem:<{width}} ", end="", flush=True)
        if book.stem in missing:
            status["skipped"].append(book.stem)
            print(f"skipped   0.0 s  ({missing[book.stem]})", flush=True)
            continue
        start = time.perf_counter()
        log = LOGS / f"{book.stem}.log"
        result = _quiet(
            PYTHON,
            "-m",
            "jupyter",
            "nbconvert",
            "--to",
            "notebook",
            "--execute",
            "--inplace",
            "--ExecutePreprocessor.timeout=600",
            "--ExecutePreprocessor.record_timing=False",
            book.relative_to(ROOT),
            log=log,
        )
        seconds = time.perf_counter() - start
        if result.returncode == 0:
            _strip_timestamps(book)
            status["ran"].append(book.stem)
            print(f"ran     {seconds:5.1f} s", flush=True)
        else:
            status["failed"].append(book.stem)
            print(f"FAILED  {seconds:5.1f} s  (log: {log.relative_to(ROOT)}; its end follows)", flush=True)
            lines = result.stdout.rstrip().splitlines()
            # nbconvert's own call stack is noise: show from the failing cell on, when it names one
            first = next(
                (i for i, line in enumerate(lines) if "An error occurred while executing" in line), 0
            )
            shown = lines[first:][-80:] if first else lines[-60:]
            print("\n".join("    | " + line for line in shown), flush=True)
    if set(RUN_LAST) & set(status["ran"]):
        _show_ledger_in_readme()
    print(
        f"{len(books)} notebooks: {len(status['ran'])} ran, {len(status['skipped'])} skipped, "
        f"{len(status['failed'])} failed, in {time.perf_counter() - total:.0f} s"
        + (f"; failed: {', '.join(status['failed'])}" if status["failed"] else "")
    )
    return 1 if status["failed"] else 0


def _show_ledger_in_readme() -> None:
    """Copy figures/in_brief.md (rendered by the ledger notebook) between README's in-brief markers."""
    brief, readme = ROOT / "figures" / "in_brief.md", ROOT / "README.md"
    if not brief.exists():
        return
    start, end = "<!-- in-brief:start -->\n", "<!-- in-brief:end -->"
    text = readme.read_text(encoding="utf-8")
    if start not in text or end not in text:
        print("README.md has no in-brief markers; its summary is left as it is")
        return
    before, rest = text.split(start, 1)
    after = rest.split(end, 1)[1]
    body = brief.read_text(encoding="utf-8").strip()
    readme.write_text(f"{before}{start}{body}\n{end}{after}", encoding="utf-8")
    print("README.md shows the current summary of the claims ledger")


#: The environment variable through which ``wcme.measurements.record`` also writes unrounded values.
FULL_PRECISION_ENV = "WCME_MEASUREMENTS_FULL_PRECISION"
#: Where an unrounded measurement file lists the values recorded with fewer digits.
SIGNIFICANT_KEY = "__significant_digits__"

NBVAL = ["--nbval-lax", "--nbval-sanitize-with", "nbval_sanitize.cfg", "--nbval-cell-timeout=600"]


#: The style checks ``test`` runs first (configured in ``pyproject.toml``; the executed
#: ``.ipynb``, ``.venv/`` and ``build/`` are excluded there).
RUFF = (("check", "."), ("format", "--check", "."))


def perturbed_environment() -> dict[str, str]:
    """What the perturbed pass of ``test`` changes: the BLAS kernel, the CPU target, the threads.

    Another OpenBLAS kernel (``Prescott`` runs on any x86-64 CPU; elsewhere OpenBLAS's
    generic ``ARMV8``), numba compiled for a generic CPU (other vector widths, no fused
    multiply-add) on one thread, and numpy's baseline SIMD paths instead of the ones it
    dispatches to on this CPU. Together they stand in for another machine.
    """
    env = {"NUMBA_NUM_THREADS": "1", "NUMBA_CPU_NAME": "generic"}
    machine = platform.machine().lower()
    if machine in ("x86_64", "amd64"):
        env |= {"OPENBLAS_CORETYPE": "Prescott", "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"}
    elif machine in ("aarch64", "arm64"):
        env |= {"OPENBLAS_CORETYPE": "ARMV8"}
    return env


#: Where the perturbed pass runs: a copy of the working tree, so both passes can run at once.
PERTURBED_TREE = ROOT / "build" / "perturbed"
#: What the copy leaves out: the environment, caches, builds and version control.
COPY_IGNORE = (".venv", ".venv-*", ".git", "build", "__pycache__", ".pytest_cache", ".ruff_cache", "*.nbi")


def _recorded(tree: Path) -> dict[str, object]:
    """What a tree's notebooks recorded, and the ledger's verdicts: the numbers both passes must keep."""
    recorded: dict[str, object] = {}
    for path in sorted((tree / "figures" / "measurements").glob("*.json")):
        recorded[f"figures/measurements/{path.name}"] = json.loads(path.read_text(encoding="utf-8"))
    for name in ("claims.csv", "goals.csv"):
        path = tree / "figures" / name
        if path.exists():
            with path.open(encoding="utf-8", newline="") as handle:
                rows = list(csv.DictReader(handle))
            recorded[f"figures/{name} verdicts"] = {row.get("claim"): row.get("verdict") for row in rows}
    return recorded


def _differences(expected: dict[str, object], found: dict[str, object], prefix: str = "") -> list[str]:
    """One line per recorded value that is not the same in ``found`` (nested dicts by key)."""
    lines = []
    for key in sorted(set(expected) | set(found)):
        name = f"{prefix}{key}"
        if key not in found:
            lines.append(f"{name}: recorded {expected[key]!r}, not recorded again")
        elif key not in expected:
            lines.append(f"{name}: new, {found[key]!r}")
        elif isinstance(expected[key], dict) and isinstance(found[key], dict):
            lines += _differences(expected[key], found[key], f"{name} > ")
        elif expected[key] != found[key]:
            lines.append(f"{name}: recorded {expected[key]!r}, recomputed {found[key]!r}")
    return lines


#: Where each pass keeps its unrounded measurements (``wcme.measurements.FULL_PRECISION_ENV``).
FULL_PRECISION = ROOT / "build" / "full-precision"
#: The largest relative change of an unrounded measurement between the two passes that is
#: round-off: a thousand times the largest seen when the rule was set (about 1e-10), and a
#: thousand times below the unit of a recorded number's 4th significant digit. More means a
#: decision (a rigid set, a trimmed point) flipped on a near-tie: a defect, even where the
#: rounded numbers happen to agree.
MOVEMENT_LIMIT = 1e-7


def _flatten(values: object, prefix: str, out: dict[str, object]) -> dict[str, object]:
    if isinstance(values, dict):
        for key, value in values.items():
            _flatten(value, f"{prefix} > {key}" if prefix else str(key), out)
    elif isinstance(values, list):
        for index, value in enumerate(values):
            _flatten(value, f"{prefix}[{index}]", out)
    else:
        out[prefix] = values
    return out


def _movements(first: Path, second: Path) -> list[tuple[float, float, str, object, object]]:
    """``(relative change, its limit, name, first, second)`` of every unrounded measurement.

    Sorted by change over limit, largest first. A value recorded with ``d``
    significant digits may move by ``MOVEMENT_LIMIT · 10^(4 - d)`` of itself:
    a thousandth of the unit of its last recorded digit.
    """
    found = []
    for path in sorted(first.glob("*.json")):
        other = second / path.name
        if not other.exists():  # a notebook that one pass skipped is reported by the rounded check
            continue
        a_values = json.loads(path.read_text(encoding="utf-8"))
        b_values = json.loads(other.read_text(encoding="utf-8"))
        digits = a_values.pop(SIGNIFICANT_KEY, {})
        b_values.pop(SIGNIFICANT_KEY, None)
        for key in sorted(set(a_values) | set(b_values)):
            limit = MOVEMENT_LIMIT * 10.0 ** (4 - digits.get(key, 4))
            a = _flatten(a_values.get(key), f"{path.stem} > {key}", {})
            b = _flatten(b_values.get(key), f"{path.stem} > {key}", {})
            for name in sorted(set(a) | set(b)):
                x, y = a.get(name), b.get(name)
                if isinstance(x, bool) or isinstance(y, bool) or not isinstance(x, (int, float)):
                    change = 0.0 if x == y else float("inf")
                elif not isinstance(y, (int, float)):
                    change = float("inf")
                else:
                    size = max(abs(x), abs(y))
                    change = abs(x - y) / size if size else 0.0
                found.append((change, limit, name, x, y))
    return sorted(found, key=lambda row: row[0] / row[1], reverse=True)


def _copy_tree() -> Path:
    """A fresh copy of the working tree for the perturbed pass (its own figures and numba cache)."""
    if PERTURBED_TREE.exists():
        shutil.rmtree(PERTURBED_TREE)
    shutil.copytree(ROOT, PERTURBED_TREE, ignore=shutil.ignore_patterns(*COPY_IGNORE), symlinks=True)
    return PERTURBED_TREE


def _data_folder() -> str | None:
    """The data folder the working tree reads (for the copy, which has no ``../shared`` beside it)."""
    if os.environ.get("WCME_DATA_DIR"):
        return os.environ["WCME_DATA_DIR"]
    shared = ROOT.parent / "shared" / "data"
    return str(shared) if shared.is_dir() else None


def test() -> int:
    """Ruff's checks, then the unit tests and nbval, beside nbval again on a perturbed machine.

    A failing style check fails the job before any test runs. Then two passes
    run at once: the unit and property tests followed by nbval over the saved
    notebooks, here; and nbval over the same notebooks in a copy of the tree
    (``build/perturbed/``) under :func:`perturbed_environment`. Each pass must
    reproduce every checked output, every recorded measurement in
    ``figures/measurements/`` and every verdict of the ledger exactly as they
    were saved; any difference fails the job and is listed. Both passes also
    write their measurements unrounded (``build/full-precision/``): a number
    that moves between them by more than :data:`MOVEMENT_LIMIT` of its value
    fails the job too, since only a flipped decision moves a number that far.
    ``tests/conftest.py`` runs the ledger's notebook last and skips, with the
    reason, the cells of notebooks whose real data is missing.
    """
    for check in RUFF:
        code = _call(PYTHON, "-m", "ruff", *check)
        if code != 0:
            print(f"ruff {' '.join(check)} failed; run ruff format and ruff check --fix, then fix the rest")
            return code
    if not notebooks():
        return _call(PYTHON, "-m", "pytest", "tests", "-q")
    saved = _recorded(ROOT)
    if FULL_PRECISION.exists():
        shutil.rmtree(FULL_PRECISION)
    here = FULL_PRECISION / "this-machine"
    perturbed = _start_perturbed_pass(FULL_PRECISION / "perturbed")
    try:
        code = _call(
            PYTHON, "-m", "pytest", "tests", "-q", "notebooks", *NBVAL, env={FULL_PRECISION_ENV: str(here)}
        )
    except BaseException:  # an interrupt stops the perturbed pass too
        perturbed.process.terminate()
        raise
    finally:
        perturbed_code = perturbed.process.wait()
        perturbed.log_handle.close()
    return _compare_passes(saved, code, perturbed_code, perturbed, here)


class PerturbedPass(NamedTuple):
    """The perturbed pass of ``test``, running: its process, tree, log and unrounded measurements."""

    process: subprocess.Popen
    tree: Path
    log: Path
    log_handle: object
    full_precision: Path


def _start_perturbed_pass(full_precision: Path) -> PerturbedPass:
    """Copy the tree and start nbval there under :func:`perturbed_environment`, in the background."""
    tree = _copy_tree()
    env = {**THREADS, **os.environ, **perturbed_environment(), "PYTHONPATH": str(tree)}
    env[FULL_PRECISION_ENV] = str(full_precision)
    data = _data_folder()
    if data:
        env["WCME_DATA_DIR"] = data
    log = LOGS / "perturbed.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    shown = " ".join(f"{key}={value}" for key, value in perturbed_environment().items())
    print(f"perturbed pass (nbval in build/perturbed/, {shown}) runs alongside; log: {log.relative_to(ROOT)}")
    handle = log.open("w", encoding="utf-8")
    process = subprocess.Popen(
        [str(PYTHON), "-m", "pytest", "-p", "tests.conftest", "notebooks", "-q", *NBVAL],
        cwd=tree,
        env=env,
        stdout=handle,
        stderr=subprocess.STDOUT,
    )
    return PerturbedPass(process, tree, log, handle, full_precision)


def _compare_passes(saved: dict, code: int, perturbed_code: int, perturbed: PerturbedPass, here: Path) -> int:
    """The verdict of ``test``: both passes green, nothing recorded changed, nothing moved too far."""
    failures = 0
    for name, pass_code, where in (
        ("this machine", code, ROOT),
        ("perturbed", perturbed_code, perturbed.tree),
    ):
        differences = _differences(saved, _recorded(where))
        if differences:
            failures += 1
            print(f"{name}: {len(differences)} recorded numbers or verdicts differ from the saved ones:")
            print("\n".join("    " + line for line in differences[:60]))
        if pass_code != 0:
            failures += 1
    movements = _movements(here, perturbed.full_precision) if here.is_dir() else []
    if movements:
        change, limit, name, _, _ = movements[0]
        print(
            f"largest change of an unrounded measurement between the passes, against its limit: "
            f"{change:.1e} of its value, limit {limit:.0e} ({name})"
        )
        moved = [row for row in movements if row[0] > row[1]]
        if moved:
            failures += 1
            print(f"{len(moved)} measurements moved by more than their limit (a flipped decision?):")
            print(
                "\n".join(
                    f"    {name}: {x!r} -> {y!r} ({change:.1e} > {limit:.0e})"
                    for change, limit, name, x, y in moved[:40]
                )
            )
    lines = perturbed.log.read_text(encoding="utf-8").rstrip().splitlines()
    if perturbed_code != 0:
        print("perturbed pass failed; the end of its log:")
        print("\n".join("    | " + line for line in lines[-60:]))
    else:
        print(f"perturbed pass: {lines[-1] if lines else 'no output'}")
    return 1 if failures else 0


def unit() -> int:
    """The unit and property tests of the package alone (no notebooks)."""
    return _call(PYTHON, "-m", "pytest", "tests", "-q")


def book() -> int:
    """Build the HTML book from the executed notebooks (never re-executing them).

    The last line printed is the path of the site's ``index.html``.
    """
    return _call(PYTHON, ROOT / "docs" / "book.py")


#: Mutation testing: the modules, their tests and the equivalent mutants (see the file).
MUTATION = ROOT / "mutation.toml"


def mutants(names: list[str] | None = None) -> int:
    """Mutation testing with mutmut of the modules named (default: all in ``mutation.toml``).

    A module is named as in ``mutation.toml`` (``sequence``, ``capture.c3d``); a package's name
    (``capture``) stands for each of its modules there.

    One module at a time, at low priority (``nice -n 15``), one mutmut worker per core, in a
    copy of the package and tests under ``build/mutants/MODULE/`` (the working tree is never
    mutated), with only that module's tests. Prints, per module, the surviving mutants (each
    with its diff) and the counts killed / survived / equivalent / timeout / other, and writes
    the same to ``build/mutants/MODULE.txt``. A survivor listed under ``[[equivalent]]`` in
    ``mutation.toml`` is counted as equivalent, with its reason. Exit code 1 when a module has
    a survivor that is not marked equivalent, or mutants that were not checked (a run that
    stopped, or whose tests failed before any mutant ran).

    ``--resume`` keeps a module's last run (one that was stopped, or one whose survivors have
    new tests since): the copy is refreshed from the working tree, and mutmut tests again only
    the mutants without a result, those in functions whose code changed and, for tests added or
    edited, the mutants of the functions they cover. Without a last run it starts afresh.
    """
    names = list(names or [])
    resume = "--resume" in names
    names = [name for name in names if name != "--resume"]
    flags = [name for name in names if name.startswith("-")]
    if flags:
        raise SystemExit(f"tasks.py mutants: unknown option {', '.join(flags)}; the one option is --resume")
    config = tomllib.loads(MUTATION.read_text(encoding="utf-8"))
    modules = _mutation_modules(config)
    chosen = [  # a package's name (capture) stands for each of its modules (capture.c3d, ...)
        module
        for name in names or list(modules)
        for module in ([name] if name in modules else [m for m in modules if m.startswith(f"{name}.")])
    ]
    unknown = [
        name
        for name in names or []
        if name not in modules and not any(m.startswith(f"{name}.") for m in modules)
    ]
    if unknown:
        raise SystemExit(
            f"no module {', '.join(unknown)} in mutation.toml; choose from: {', '.join(modules)}"
        )
    code = 0
    for name in dict.fromkeys(chosen):
        code |= _mutate_module(
            name, modules[name], [e for e in config.get("equivalent", []) if e["module"] == name], resume
        )
    return code


def _mutation_modules(config: dict) -> dict[str, dict]:
    """The modules of ``mutation.toml`` by dotted name (``capture.c3d``), each file checked to exist.

    TOML reads ``[modules.capture.c3d]`` as a table nested in ``capture``: a table holding
    ``tests`` is a module, and the tables inside any table are modules named with a dot.
    """
    found: dict[str, dict] = {}

    def collect(prefix: str, table: dict) -> None:
        for key, value in table.items():
            if not isinstance(value, dict):
                continue
            name = f"{prefix}{key}"
            if "tests" in value:
                found[name] = value
            collect(f"{name}.", value)

    collect("", config.get("modules", {}))
    missing = [name for name in found if not (ROOT / module_path(name)).is_file()]
    if missing:
        raise SystemExit(
            f"mutation.toml names {', '.join(missing)}, but no such file "
            f"({', '.join(module_path(name) for name in missing)}): fix the [modules.NAME] entry"
        )
    stray = sorted({e["module"] for e in config.get("equivalent", []) if e["module"] not in found})
    if stray:
        raise SystemExit(
            f"mutation.toml: [[equivalent]] entries name module {', '.join(stray)}, which has no "
            f"[modules.NAME] entry; use one of: {', '.join(found)}"
        )
    return found


def module_path(name: str) -> str:
    """The file of a module named as in ``mutation.toml``: ``capture.c3d`` -> ``wcme/capture/c3d.py``."""
    return "wcme/" + name.replace(".", "/") + ".py"


def _mutate_module(name: str, module: dict, equivalent: list[dict], resume: bool = False) -> int:
    work = ROOT / "build" / "mutants" / name
    kept = resume and (work / "mutants").is_dir()
    if resume and not kept:
        print(f"no earlier run of {name} in {work.relative_to(ROOT)}: starting afresh", flush=True)
    if not kept:
        shutil.rmtree(work, ignore_errors=True)
    # The copy of the tree under test; on a resumed run it replaces the last one. copytree keeps
    # each file's time, by which mutmut tells an unchanged source file from an edited one.
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis")
    for folder in ("wcme", "tests", "docs"):  # docs and README: tests that check the docs
        shutil.rmtree(work / folder, ignore_errors=True)
        shutil.copytree(ROOT / folder, work / folder, ignore=ignore)
    shutil.copy2(ROOT / "README.md", work / "README.md")
    target = work / module_path(name)
    if module.get("interpreted"):  # mutmut skips decorated functions: run this module interpreted
        text = target.read_text(encoding="utf-8")
        target.write_text(re.sub(r"(?m)^[ \t]*@numba\.njit\b.*\n", "", text), encoding="utf-8")
        source = (ROOT / module_path(name)).stat()
        os.utime(target, ns=(source.st_atime_ns, source.st_mtime_ns))  # edited here, not in the tree
    tests = json.dumps(module["tests"])
    settings = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    settings += (
        "\n[tool.mutmut]\n"
        'source_paths = ["wcme"]\n'
        'also_copy = ["docs", "README.md"]\n'
        f'only_mutate = ["{module_path(name)}"]\n'
        f"pytest_add_cli_args_test_selection = {tests}\n"
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-p", "no:randomly", "-x", "-q"]\n'
        "use_git_change_detection = false\n"
    )
    (work / "pyproject.toml").write_text(settings, encoding="utf-8")
    env = {**THREADS, **os.environ}
    if module.get("jit_off"):  # numba.njit(f) called in the code: compile nothing, run f as Python
        env["NUMBA_DISABLE_JIT"] = "1"
    nice = ["nice", "-n", "15"] if os.name != "nt" else []
    print(f"mutants of {module_path(name)}, tests: {' '.join(module['tests'])}", flush=True)
    start = time.perf_counter()
    workers = str(os.cpu_count() or 1)
    subprocess.run([*nice, str(PYTHON), "-m", "mutmut", "run", "--max-children", workers], cwd=work, env=env)
    return _mutation_report(name, work, equivalent, time.perf_counter() - start)


def _marks(entry: dict, function: str, added: list[str], removed: list[str] = ()) -> bool:
    """Whether an ``[[equivalent]]`` entry of mutation.toml names this mutant: its function and a
    line the mutant writes (``lines``), or, for a mutant that only deletes, a line it deletes
    (``deleted``)."""
    if entry["function"] != function:
        return False
    if "deleted" in entry:
        return not added and any(line.strip() in removed for line in entry["deleted"])
    lines = entry["lines"] if "lines" in entry else [entry["line"]]
    return any(line.strip() in added for line in lines)


def _mutation_report(name: str, work: Path, equivalent: list[dict], seconds: float) -> int:
    """Read mutmut's results in ``work``: print and write the survivors and the counts."""
    env = {**THREADS, **os.environ}
    listed = subprocess.run(
        [str(PYTHON), "-m", "mutmut", "results", "--all", "true"],
        cwd=work,
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    ).stdout
    counts = {"killed": 0, "survived": 0, "equivalent": 0, "timeout": 0, "other": 0}
    lines, survivors, unchecked = [], [], 0
    for row in listed.splitlines():
        mutant, _, state = row.strip().rpartition(": ")
        if not mutant:
            continue
        state = state.strip()
        if state in ("killed", "timeout"):
            counts[state] += 1
        elif state in ("survived", "no tests"):
            survivors.append((mutant, state))
        else:  # suspicious, segfault, not checked...
            counts["other"] += 1
            unchecked += state == "not checked"
            lines.append(f"{state}: {mutant}")
    diffs = _mutant_diffs(work, [mutant for mutant, _ in survivors])
    for mutant, state in survivors:
        diff = diffs[mutant]
        added = [d[1:].strip() for d in diff.splitlines() if d.startswith("+") and not d.startswith("+++")]
        removed = [d[1:].strip() for d in diff.splitlines() if d.startswith("-") and not d.startswith("---")]
        function = mutant.split(".")[-1].split("__mutmut_")[0]
        reason = next((e["reason"] for e in equivalent if _marks(e, function, added, removed)), None)
        if reason:
            counts["equivalent"] += 1
            lines.append(f"equivalent: {mutant} ({reason})")
        else:
            counts["survived"] += 1
            lines.append(f"SURVIVED ({state}): {mutant}\n{diff.rstrip()}\n")
    decided = counts["killed"] + counts["survived"] + counts["timeout"]
    score = 100.0 * (counts["killed"] + counts["timeout"]) / decided if decided else float("nan")
    summary = (
        f"{module_path(name)}: score {score:.1f} % of non-equivalent mutants killed "
        f"({', '.join(f'{count} {state}' for state, count in counts.items())}), "
        f"{seconds:.0f} s"
    )
    if unchecked:  # a run that stopped, or whose tests could not even be collected, is no score
        summary += (
            f"\n{unchecked} mutants were not checked (the run stopped, or its tests failed before any "
            f"mutant ran: see above); run again, or delete build/mutants/{name} to start afresh"
        )
    report = "\n".join(lines + [summary]) + "\n"
    (ROOT / "build" / "mutants" / f"{name}.txt").write_text(report, encoding="utf-8")
    print(report, flush=True)
    return 1 if counts["survived"] or unchecked else 0


#: Prints the diff of every mutant named on the command line, as JSON (one mutmut process for all,
#: instead of one ``mutmut show`` each).
_DIFFS = """
import json, sys
from mutmut.__main__ import find_mutant, get_diff_for_mutant
print(json.dumps({name: get_diff_for_mutant(name, path=find_mutant(name).path) for name in sys.argv[1:]}))
"""


def _mutant_diffs(work: Path, mutants: list[str]) -> dict[str, str]:
    """The diff of each mutant (``{name: diff}``), read in one mutmut process in ``work``."""
    if not mutants:
        return {}
    shown = subprocess.run(
        [str(PYTHON), "-c", _DIFFS, *mutants],
        cwd=work,
        env={**THREADS, **os.environ},
        stdout=subprocess.PIPE,
        text=True,
        check=True,
    ).stdout
    return json.loads(shown.strip().splitlines()[-1])


def _call(*args: str | os.PathLike, env: dict[str, str] | None = None) -> int:
    return subprocess.run(
        [str(a) for a in args], cwd=ROOT, env={**THREADS, **os.environ, **(env or {})}
    ).returncode


JOBS = {"setup": setup, "figures": figures, "test": test, "unit": unit, "book": book, "mutants": mutants}
USAGE = "python3 tasks.py {setup | figures [NAME ...] | test | unit | book | mutants [MODULE ...]}"


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in JOBS or (argv[0] not in ("figures", "mutants") and len(argv) > 1):
        print(__doc__.strip())
        print(f"\nusage: {USAGE}", file=sys.stderr)
        return 2
    job, names = argv[0], argv[1:]
    try:
        setup()
        if job == "setup":
            return 0
        code = JOBS[job](names) if job in ("figures", "mutants") else JOBS[job]()
    except subprocess.CalledProcessError as error:
        return error.returncode or 1
    return code or 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
