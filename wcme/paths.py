"""Where things live: every path in the workbook is resolved here, from this file."""

from __future__ import annotations

from pathlib import Path

#: The repository root (the folder holding ``wcme/``, ``notebooks/`` and ``figures/``).
REPO_ROOT = Path(__file__).resolve().parents[1]
#: Where every figure and table file is written.
FIGURES = REPO_ROOT / "figures"
#: The notebooks, one per figure or table of the paper.
NOTEBOOKS = REPO_ROOT / "notebooks"
#: What ``benchmarks/speed.py`` last wrote (its speed readings).
BENCHMARK_RESULTS = REPO_ROOT / "benchmarks" / "results.json"


def figure_path(name: str, suffix: str = ".png") -> Path:
    """Return ``figures/<name><suffix>``, creating ``figures/`` if needed.

    Parameters
    ----------
    name : str
        File stem, conventionally the notebook's stem (``fig05a_vertex_distance``).
    suffix : str
        File ending including the dot.
    """
    if not name or "/" in name or "\\" in name:
        raise ValueError(f"figure name {name!r} must be a plain file stem without folders")
    FIGURES.mkdir(parents=True, exist_ok=True)
    return FIGURES / f"{name}{suffix}"


def relative(path: Path | str) -> str:
    """Return ``path`` relative to the repository root, for printing without machine paths."""
    path = Path(path).resolve()
    try:
        return path.relative_to(REPO_ROOT).as_posix()
    except ValueError:
        return path.name
