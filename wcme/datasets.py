"""The real captures the workbook uses, by name, with their source and hash.

The AnimFace clips (three optical facial motion-capture takes, 41 markers,
60 Hz, Maya ASCII; by Miguel Ramos Carretero, CC BY-SA 4.0) are not part of
the repository. :func:`fetch` finds a file, in this order:

1. in the folder named by the environment variable ``WCME_DATA_DIR`` when it
   is set (and only there: a set variable replaces the next step);
2. otherwise in ``../shared/data/animface`` beside the repository, when that
   folder exists;
3. otherwise it downloads the file from its source URL with ``pooch`` into
   a cache (``WCME_DATA_DIR`` when set, else the user cache folder).

A local copy must match the recorded sha256, and so must a download. With
no local copy and no network, :class:`DatasetUnavailableError` names the URL
and the environment variable.
"""
from __future__ import annotations

import os
from pathlib import Path

from .capture import Capture, read_capture
from .paths import REPO_ROOT

#: Environment variable naming a folder that holds (or receives) the data files.
ENV_VAR = "WCME_DATA_DIR"

#: The folder beside the repository where the project keeps a read-only copy.
SHARED_FOLDER = REPO_ROOT.parent / "shared" / "data" / "animface"

#: The commit of github.com/bigoMay/AnimFace the files come from.
ANIMFACE_COMMIT = "6b5063b8b5e7a5a10473647081b07d03b07042e7"
ANIMFACE_URL = "https://github.com/bigoMay/AnimFace/raw/{commit}/MoCapData/{name}"

#: sha256 of every AnimFace file.
ANIMFACE_FILES = {
    "JawMoCap.ma": "add7b96f256c1d47d7e20070381edecf1004a1c6f3d40b571fbb22b077db0c77",
    "CheeksMoCap.ma": "594a65446d5bff0bfedb95d3391e9bfdb54c2ac3a72acc1a4525c9337965c238",
    "EyebrowsMoCap.ma": "ee7b5b07b1aa9be66f33b1b6eba40e9ece6986e9dbd09ab58551f89cda39081f",
}

#: Short clip names and their files (what the performer does: jaw, cheek, eyebrow exercises).
ANIMFACE_CLIPS = {"jaw": "JawMoCap.ma", "cheeks": "CheeksMoCap.ma", "eyebrows": "EyebrowsMoCap.ma"}

#: Markers on the skull: the natural predefined rigid set of the AnimFace layout.
SKULL_MARKERS = ("ForeHead_L", "ForeHead_M", "ForeHead_R", "NoseTop", "NoseHead")

#: Credit line to show wherever the data or figures made from it appear.
ANIMFACE_CREDIT = (
    "Facial motion capture: AnimFace by Miguel Ramos Carretero (thesis \"Efficient Facial "
    "Animation Integrating Euclidean and Geodesic Distance-Based Algorithms into Radial Basis "
    "Function Interpolation\", Bournemouth University, 2019), github.com/bigoMay/AnimFace "
    f"(MoCapData/, commit {ANIMFACE_COMMIT[:7]}), licensed CC BY-SA 4.0."
)


class DatasetUnavailableError(OSError):
    """A data file is neither available locally nor downloadable."""


def file_name(name: str) -> str:
    """The AnimFace file name of a clip (``"jaw"`` or ``"JawMoCap.ma"`` -> ``"JawMoCap.ma"``)."""
    if name in ANIMFACE_FILES:
        return name
    key = str(name).lower()
    if key in ANIMFACE_CLIPS:
        return ANIMFACE_CLIPS[key]
    raise ValueError(f"{name!r} is not an AnimFace clip; use one of "
                     f"{', '.join(ANIMFACE_CLIPS)} or {', '.join(ANIMFACE_FILES)}")


def url(name: str) -> str:
    """Source URL of a file (pinned to :data:`ANIMFACE_COMMIT`)."""
    return ANIMFACE_URL.format(commit=ANIMFACE_COMMIT, name=file_name(name))


def local_folder() -> Path | None:
    """The folder searched for local copies: ``$WCME_DATA_DIR`` if set, else the shared folder.

    Returns None when the variable is unset and the shared folder does not exist.
    """
    configured = os.environ.get(ENV_VAR)
    if configured:
        return Path(configured).expanduser()
    return SHARED_FOLDER if SHARED_FOLDER.is_dir() else None


def cache_folder() -> Path:
    """Where downloads go: ``$WCME_DATA_DIR`` if set, else the user cache (``…/wcme/animface``)."""
    configured = os.environ.get(ENV_VAR)
    if configured:
        return Path(configured).expanduser()
    import pooch

    return Path(pooch.os_cache("wcme")) / "animface"


def _sha256(path: Path) -> str:
    import pooch

    return pooch.file_hash(str(path), alg="sha256")


def find_local(name: str) -> Path | None:
    """A verified local copy of the file, or None when there is none (never downloads).

    Raises
    ------
    ValueError
        When a local copy exists but its sha256 differs from the recorded one.
    """
    name = file_name(name)
    folder = local_folder()
    if folder is None or not (folder / name).is_file():
        return None
    path = folder / name
    found, expected = _sha256(path), ANIMFACE_FILES[name]
    if found != expected:
        raise ValueError(
            f"{path}: sha256 {found} differs from the recorded {expected}; replace the file with "
            f"the one from {url(name)}, or point {ENV_VAR} at a folder holding the right one"
        )
    return path


def is_available(name: str) -> bool:
    """True when a verified local copy exists (no network access)."""
    try:
        return find_local(name) is not None
    except ValueError:
        return False


def fetch(name: str, *, download: bool = True) -> Path:
    """Path to a verified copy of an AnimFace file, downloading it when there is no local copy.

    Parameters
    ----------
    name : str
        Clip (``"jaw"``, ``"cheeks"``, ``"eyebrows"``) or file name (``"JawMoCap.ma"``).
    download : bool
        Fetch from the source URL (with ``pooch``, hash-checked, cached) when
        there is no local copy; with False only local copies are used.

    Raises
    ------
    DatasetUnavailableError
        No local copy and the download failed (or was not allowed); the
        message names the URL and :data:`ENV_VAR`.
    ValueError
        A local copy with the wrong sha256.
    """
    name = file_name(name)
    local = find_local(name)
    if local is not None:
        return local
    source = url(name)
    hint = (f"download it from {source} into a folder and set {ENV_VAR} to that folder "
            "(or make ../shared/data/animface beside the repository)")
    if not download:
        raise DatasetUnavailableError(f"{name} has no local copy and download=False; {hint}")
    import pooch

    try:
        path = pooch.retrieve(source, known_hash=f"sha256:{ANIMFACE_FILES[name]}", fname=name,
                              path=cache_folder(), progressbar=False)
    except Exception as error:  # network, HTTP, hash or file-system failures
        raise DatasetUnavailableError(
            f"{name} is not available locally and fetching {source} failed "
            f"({type(error).__name__}: {error}); {hint}"
        ) from error
    return Path(path)


def load_clip(name: str, *, download: bool = True) -> Capture:
    """Read an AnimFace clip (see :func:`fetch` for where it comes from).

    Returns
    -------
    Capture of 41 markers in metres at 60 Hz.
    """
    return read_capture(fetch(name, download=download))


#: The real datasets a notebook can require, by name, and the files each needs.
DATASETS = {"animface": tuple(ANIMFACE_FILES)}


def missing_reason(dataset: str) -> str | None:
    """Why a dataset cannot be used here, in one line, or None when every file is available locally.

    Never downloads. A notebook that needs the data (its metadata says
    ``wcme: requires_data: [...]``) is skipped with this reason when it is not None.

    Parameters
    ----------
    dataset : str
        A key of :data:`DATASETS` (``"animface"``).
    """
    if dataset not in DATASETS:
        raise ValueError(f"{dataset!r} is not a dataset of the workbook; use one of {', '.join(DATASETS)}")
    missing = [name for name in DATASETS[dataset] if find_local(name) is None]
    if not missing:
        return None
    return (f"{dataset} data not found ({', '.join(missing)}): put the files in a folder and set "
            f"{ENV_VAR} to it, or place them in ../shared/data/{dataset} beside the repository "
            f"(sources and hashes: wcme.datasets; e.g. {url(missing[0])})")
