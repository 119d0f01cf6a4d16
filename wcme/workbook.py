"""What every notebook of the workbook shares: run order, data requirements, saved tables, versions.

A notebook that needs real data says so in its notebook metadata (in the
jupytext header of its ``.py``)::

    wcme:
      requires_data: [animface]

The names are keys of :data:`wcme.datasets.DATASETS`. The main job
(``python3 tasks.py figures``), nbval (``tests/conftest.py``) and the claims
ledger use :func:`missing_data` to skip such a notebook, with a one-line
reason, where the data is not available.

Paths are printed relative to the repository (``figures/<name>.csv``), never
as the machine's absolute path, so saved notebook outputs stay portable.
Figures are saved by :func:`wcme.plotting.savefig`.
"""

from __future__ import annotations

import json
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__
from .datasets import missing_reason
from .measurements import SIGNIFICANT_DIGITS
from .paths import NOTEBOOKS, figure_path, relative

#: Notebooks that read what the others recorded, so every job runs them last.
RUN_LAST = ("claims_ledger",)


def notebook_paths(folder: Path | None = None) -> list[Path]:
    """Every executed notebook (``.ipynb``), in the order the jobs run them (:data:`RUN_LAST` last)."""
    folder = NOTEBOOKS if folder is None else Path(folder)
    return sorted(folder.glob("*.ipynb"), key=lambda path: (path.stem in RUN_LAST, path.name))


def _path(notebook: str | Path) -> Path:
    path = Path(notebook)
    if path.suffix != ".ipynb":
        path = NOTEBOOKS / f"{path.stem}.ipynb"
    return path


def required_data(notebook: str | Path) -> tuple[str, ...]:
    """The datasets a notebook declares in its metadata (``wcme.requires_data``); empty when none.

    Parameters
    ----------
    notebook : str or Path
        A notebook's stem (``"real_animface_markers"``) or the path of its ``.ipynb``.

    Raises
    ------
    FileNotFoundError
        When the notebook does not exist.
    ValueError
        When ``requires_data`` is not a list of dataset names.
    """
    path = _path(notebook)
    if not path.is_file():
        raise FileNotFoundError(f"{path.name} does not exist in notebooks/; give a notebook's stem")
    metadata = json.loads(path.read_text(encoding="utf-8")).get("metadata", {})
    required = (metadata.get("wcme") or {}).get("requires_data") or []
    if isinstance(required, str) or not all(isinstance(name, str) for name in required):
        raise ValueError(
            f"{path.name}: metadata wcme.requires_data must be a list of dataset names, "
            f"e.g. [animface], not {required!r}"
        )
    return tuple(required)


def missing_data(notebook: str | Path) -> str | None:
    """Why a notebook cannot run here (one line naming how to get the data), or None when it can.

    Never downloads; see :func:`wcme.datasets.missing_reason`.
    """
    for dataset in required_data(notebook):
        reason = missing_reason(dataset)
        if reason is not None:
            return reason
    return None


def rounded(value: object, digits: int = SIGNIFICANT_DIGITS) -> object:
    """``value`` with every float rounded to ``digits`` significant digits.

    Dicts, lists and tuples are rounded item by item, and a pandas DataFrame
    or Series in every float column (a new object; the input is unchanged).
    What a notebook prints in a ``# NBVAL_CHECK_OUTPUT`` cell is compared by
    nbval; rounding to :data:`wcme.measurements.SIGNIFICANT_DIGITS` keeps that
    comparison to the digits that survive another CPU, BLAS kernel or thread
    count (unlike ``DataFrame.round(decimals)``, which keeps every digit of a
    large number).
    """
    if isinstance(value, pd.DataFrame):
        return value.apply(lambda column: rounded(column, digits))
    if isinstance(value, pd.Series):
        if pd.api.types.is_float_dtype(value.dtype):
            return value.map(lambda item: rounded(float(item), digits))
        if value.dtype == object:
            return value.map(lambda item: rounded(item, digits))
        return value.copy()
    if isinstance(value, dict):
        return {key: rounded(item, digits) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(rounded(item, digits) for item in value)
    if isinstance(value, (float, np.floating)):
        return float(f"{float(value):.{digits}g}")
    return value


def print_headline(values: dict, digits: int = SIGNIFICANT_DIGITS) -> None:
    """Print a notebook's headline numbers, one ``name value`` line each, rounded by :func:`rounded`."""
    width = max((len(str(key)) for key in values), default=0) + 2
    for key, value in values.items():
        print(f"{key:{width}s}{rounded(value, digits)}")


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
