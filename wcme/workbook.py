"""Cells every notebook of the workbook repeats: saving a table, the closing version cell.

Paths are printed relative to the repository (``figures/<name>.csv``), never
as the machine's absolute path, so saved notebook outputs stay portable.
Figures are saved by :func:`wcme.plotting.savefig`.
"""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version

import pandas as pd

from . import __version__
from .paths import figure_path, relative

#: The packages whose versions the closing cell of a notebook prints, in that order.
VERSIONED_PACKAGES = ("numpy", "scipy", "pandas", "matplotlib")


def save_table(table: pd.DataFrame | pd.Series, name: str, **to_csv) -> None:
    """Write ``table`` to ``figures/<name>.csv`` and print where, relative to the repository.

    Parameters
    ----------
    table : pandas.DataFrame or pandas.Series
    name : str
        File stem, conventionally the notebook's stem.
    **to_csv
        Passed to :meth:`pandas.DataFrame.to_csv` (``index=False``,
        ``float_format="%.6g"`` ...).

    Nothing is returned, so a cell ending in this call shows the printed
    line only (``saved figures/<name>.csv``).
    """
    if not isinstance(table, (pd.DataFrame, pd.Series)):
        raise TypeError(f"table is a {type(table).__name__}; pass a pandas DataFrame or Series")
    path = figure_path(name, ".csv")
    table.to_csv(path, **to_csv)
    print(f"saved {relative(path)}")


def save_text(text: str, name: str, suffix: str = ".md") -> None:
    """Write ``text`` to ``figures/<name><suffix>`` (UTF-8) and print where, like :func:`save_table`."""
    if not isinstance(text, str):
        raise TypeError(f"text is a {type(text).__name__}; pass the file's content as a str")
    path = figure_path(name, suffix)
    path.write_text(text, encoding="utf-8")
    print(f"saved {relative(path)}")


def versions(packages: tuple[str, ...] = VERSIONED_PACKAGES) -> dict[str, str]:
    """Versions of Python, ``packages`` and this workbook, ``{name: version}``.

    A package that is not installed is reported as ``"not installed"``.
    """
    found = {"python": platform.python_version()}
    for package in packages:
        try:
            found[package] = version(package)
        except PackageNotFoundError:
            found[package] = "not installed"
    found["wcme"] = __version__
    return found


def print_versions(packages: tuple[str, ...] = VERSIONED_PACKAGES) -> None:
    """Print :func:`versions` on one line: the closing cell of every notebook.

    The line changes with the environment, so its output is not compared by
    ``nbval --nbval-lax`` (which checks only cells marked
    ``# NBVAL_CHECK_OUTPUT``); the cell needs no marker.
    """
    print(", ".join(f"{name} {number}" for name, number in versions(packages).items()))
