"""The workbook's notebooks: the order they run in and the real data each needs.

A notebook that needs real data says so in its notebook metadata (in the
jupytext header of its ``.py``)::

    wcme:
      requires_data: [animface]

The names are keys of :data:`wcme.datasets.DATASETS`. The main job
(``python3 tasks.py figures``), nbval (``tests/conftest.py``) and the claims
ledger use :func:`missing_data` to skip such a notebook, with a one-line
reason, where the data is not available.
"""
from __future__ import annotations

import json
from pathlib import Path

from .paths import NOTEBOOKS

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
        raise ValueError(f"{path.name}: metadata wcme.requires_data must be a list of dataset names, "
                         f"e.g. [animface], not {required!r}")
    return tuple(required)


def missing_data(notebook: str | Path) -> str | None:
    """Why a notebook cannot run here (one line naming how to get the data), or None when it can.

    Never downloads; see :func:`wcme.datasets.missing_reason`.
    """
    from .datasets import missing_reason

    for dataset in required_data(notebook):
        reason = missing_reason(dataset)
        if reason is not None:
            return reason
    return None
