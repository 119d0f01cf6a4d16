"""Headline numbers of each notebook, saved for the claims ledger.

A notebook calls :func:`record` with the numbers it measured; they are kept in
``figures/measurements/<notebook>.json`` (merged with what is already there),
and the claims ledger reads them all back with :func:`load`. Nothing here is
typed by hand: every value is what a notebook computed.
"""

from __future__ import annotations

import json
import math
import os
import re
import string
from pathlib import Path
from typing import TYPE_CHECKING

from .paths import FIGURES, relative

if TYPE_CHECKING:  # IPython is imported when findings are rendered, not on import
    from IPython.display import Markdown

FOLDER = FIGURES / "measurements"

#: Significant digits of a recorded number, and of a number a checked notebook cell prints.
#: A rerun on another CPU, BLAS kernel or thread count moves the workbook's numbers by at most
#: about 1e-10 of their value (README, "Checked outputs"); the unit of the 4th significant digit
#: is at least 1e-4 of the value, a million times more, so a rerun elsewhere prints the same
#: digits. More digits would show round-off; the perturbed pass of ``tasks.py test`` checks it.
SIGNIFICANT_DIGITS = 4

#: When this environment variable names a folder, :func:`record` also writes every value there
#: unrounded (``<folder>/<notebook>.json``): ``tasks.py test`` uses it to measure how far a rerun
#: under another BLAS kernel and thread count moves each number.
FULL_PRECISION_ENV = "WCME_MEASUREMENTS_FULL_PRECISION"


def _plain(value, digits: int | None = SIGNIFICANT_DIGITS):
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"measured value {value!r} is not finite; record only real numbers")
        return value if digits is None else float(f"{value:.{digits}g}")
    if isinstance(value, (int, bool, str)) or value is None:
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v, digits) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v, digits) for k, v in value.items()}
    raise TypeError(f"cannot record a value of type {type(value).__name__}; use numbers or strings")


#: The key under which an unrounded measurement file lists the values recorded with fewer digits.
SIGNIFICANT_KEY = "__significant_digits__"


def record(notebook: str, /, *, significant: dict[str, int] | None = None, **values) -> None:
    """Save measured numbers under the notebook's stem and print where, relative to the repository.

    Floats are rounded to :data:`SIGNIFICANT_DIGITS` significant digits, the
    digits that survive a rerun on another CPU, BLAS kernel or thread count, so
    re-running an unchanged notebook anywhere leaves the file unchanged.
    ``significant`` gives fewer digits to the values named (``{name: digits}``,
    1 to :data:`SIGNIFICANT_DIGITS`): those that are themselves differences
    near round-off, such as the gap between two solvers of one problem, whose
    relative round-off is larger. Nothing is returned, so a notebook cell
    ending in this call shows one line, never a machine path.
    """
    if not notebook or "/" in notebook:
        raise ValueError(f"notebook={notebook!r} must be a notebook's file stem")
    significant = dict(significant or {})
    for key, digits in significant.items():
        if key not in values:
            raise ValueError(f"significant names {key!r}, which is not among the values recorded")
        if isinstance(digits, bool) or not isinstance(digits, int) or not 1 <= digits <= SIGNIFICANT_DIGITS:
            raise ValueError(
                f"significant[{key!r}]={digits!r} must be a whole number of digits "
                f"from 1 to {SIGNIFICANT_DIGITS}"
            )
    FOLDER.mkdir(parents=True, exist_ok=True)
    path = FOLDER / f"{notebook}.json"
    stored = json.loads(path.read_text()) if path.exists() else {}
    stored.update(
        {key: _plain(value, significant.get(key, SIGNIFICANT_DIGITS)) for key, value in values.items()}
    )
    path.write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n")
    full_folder = os.environ.get(FULL_PRECISION_ENV)
    if full_folder:
        full_path = Path(full_folder) / f"{notebook}.json"
        full_path.parent.mkdir(parents=True, exist_ok=True)
        full = json.loads(full_path.read_text()) if full_path.exists() else {}
        full.update({key: _plain(value, None) for key, value in values.items()})
        digits = full.pop(SIGNIFICANT_KEY, {})
        digits.update(significant)
        for key in values:
            if key not in significant:
                digits.pop(key, None)
        if digits:
            full[SIGNIFICANT_KEY] = digits
        full_path.write_text(json.dumps(full, indent=1, sort_keys=True) + "\n")
    print(f"recorded {relative(path)}")


def load(folder: Path | None = None) -> dict[str, dict]:
    """Every notebook's recorded numbers: ``{notebook stem: {name: value}}``."""
    folder = FOLDER if folder is None else Path(folder)
    return {path.stem: json.loads(path.read_text()) for path in sorted(folder.glob("*.json"))}


def findings(notebook: str, template: str, folder: Path | None = None) -> Markdown:
    """A notebook's closing "what we found", with every number filled in from its recordings.

    ``template`` is Markdown with :meth:`str.format` fields naming recorded
    values (``{wcme_mean_deg:.3f}``, nested: ``{clips[jaw]:.2f}``), so no
    number in the text is typed by hand: re-running the notebook re-renders
    the text from what it measured.

    Parameters
    ----------
    notebook : str
        The notebook's file stem, whose ``figures/measurements/<stem>.json`` is read.
    template : str
        Markdown text with format fields.

    Returns
    -------
    IPython.display.Markdown, shown as formatted text by Jupyter.

    Raises
    ------
    KeyError
        A field names a value the notebook has not recorded; the message lists what it has.
    """
    from IPython.display import Markdown

    values = load(folder).get(notebook)
    if values is None:
        raise KeyError(f"notebook {notebook!r} has recorded nothing yet; call measurements.record first")
    try:
        text = template.format(**values)
    except KeyError as error:
        raise KeyError(
            f"{notebook} has not recorded {error.args[0]!r}; recorded: {', '.join(sorted(values))}"
        ) from None
    return Markdown(text.strip())


#: What a closing text may hold with digits although no number was measured: references to the
#: paper's figures, tables and sections ("Fig. 5a", "Figs. 5-7", "Table 1", "Sec. 2.1",
#: "section 2.2"), dimension names ("3-D"), powers written with a caret ("cos^2") and the ledger's
#: rule names ("R1") and "log10". Superscripts (cos²) are not ASCII digits and need no exception.
ALLOWED_NUMBER_PATTERNS = (
    r"\b(?:Figs?|Tables?|Secs?|[Ss]ections?)\.?\s*\d+[a-z]?(?:\.\d+)*"
    r"(?:\s*(?:[-–,]|and)\s*\d+[a-z]?(?:\.\d+)*)*",
    r"\b\d-D\b",
    r"\^\d+",
    r"\bR\d+\b",
    r"\blog10\b",
)


def hand_typed_numbers(template: str) -> list[str]:
    """The numbers a closing-text template types by hand instead of taking from a format field.

    The rule: remove every format field (``{key:.3g}``), every inline code
    span (```name_with_digits_2```) and every match of
    :data:`ALLOWED_NUMBER_PATTERNS`; whatever still contains an ASCII digit
    is a hand-typed number. Returns those runs (e.g. ``["0.23", "51"]``),
    empty when the text is clean.
    """
    text = "".join(literal for literal, _, _, _ in string.Formatter().parse(template))
    text = re.sub(r"`[^`]*`", " ", text)
    for pattern in ALLOWED_NUMBER_PATTERNS:
        text = re.sub(pattern, " ", text)
    return re.findall(r"\d[\d.,]*", text)
