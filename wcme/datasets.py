"""The real captures the workbook uses, by name, with their source and hash.

Three datasets (keys of :data:`DATASETS`):

``"animface"``
    Three optical facial motion-capture takes (41 markers, 60 Hz, Maya
    ASCII; by Miguel Ramos Carretero, CC BY-SA 4.0), downloadable from
    their source.
``"grid-mediapipe"``
    Seven GRID sentences (Cooke, Barker, Cunningham and Shao, 2006, CC BY
    4.0) tracked by MediaPipe FaceMesh (75 frames at 25 fps, 478 landmarks,
    pixels) and MediaPipe's face-geometry file (Apache-2.0). There is no
    download for these tracks: they are made from the GRID videos with
    ``scripts/mediapipe_facemesh.py`` (see the README).
``"c3d-samples"``
    Two C3D files written by capture vendors' own software (Qualisys, Vicon;
    whole-body captures with analog channels), from the test files of the
    ezc3d library (MIT licence): they check that the readers read what real
    tools write. No download: copy them from the source in
    :data:`C3D_SAMPLE_SOURCE`.

None is part of the repository. Where the files are looked for:

1. when the environment variable ``WCME_DATA_DIR`` is set, it names a data
   folder that holds one sub-folder per dataset (``animface/``,
   ``grid-mediapipe/``); a file not found in its sub-folder is also looked
   for directly in the data folder (the older layout, with the AnimFace files
   in ``$WCME_DATA_DIR`` itself, still works). The folder must exist: a
   variable naming no folder is an error (:class:`DataFolderError`), never
   created silently. A set variable replaces the next step;
2. otherwise ``../shared/data/<dataset>/`` beside the repository.

AnimFace files with no local copy are downloaded with ``pooch`` into the
dataset's folder under ``$WCME_DATA_DIR`` when it is set (the sub-folder
when it exists, else the data folder), else into the user cache.

Every local copy must match its recorded sha256. A copy that does not is
an error (:class:`DatasetCorruptedError`), also for :func:`is_available` and
:func:`missing_reason`: a damaged file is reported, never treated as absent.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from .capture import Capture, read_capture
from .paths import REPO_ROOT

#: Environment variable naming the data folder (holding ``animface/`` and ``grid-mediapipe/``).
ENV_VAR = "WCME_DATA_DIR"

#: The folder beside the repository where the project keeps read-only copies, one sub-folder each.
SHARED_ROOT = REPO_ROOT.parent / "shared" / "data"

#: The AnimFace folder beside the repository.
SHARED_FOLDER = SHARED_ROOT / "animface"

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
    'Facial motion capture: AnimFace by Miguel Ramos Carretero (thesis "Efficient Facial '
    "Animation Integrating Euclidean and Geodesic Distance-Based Algorithms into Radial Basis "
    'Function Interpolation", Bournemouth University, 2019), github.com/bigoMay/AnimFace '
    f"(MoCapData/, commit {ANIMFACE_COMMIT[:7]}), licensed CC BY-SA 4.0."
)

#: The MediaPipe face-geometry file (canonical mesh, triangles, weighted Procrustes basis).
GRID_GEOMETRY_FILE = "geometry_pipeline_metadata_landmarks.pbtxt"

#: sha256 of every file of the GRID MediaPipe dataset (as in its SHA256SUMS).
GRID_FILES = {
    "bbaf2n_mediapipe478.npy": "fb29557e671eb2739a0b88cc629b9fbd2cf401e6288ac3ba13d86da3626832f1",
    "brbk7n_mediapipe478.npy": "3546440e2116c63d4ac5865b9ea9957e06ca5c502fc61a6c5de7e3e57de11207",
    "lbax4n_mediapipe478.npy": "27b803638e5fae8d4e635794e8ad3a8cf8d7f51b1bf1232aefac196b8f580735",
    "lrwp9a_mediapipe478.npy": "d60a94b335895f7499d7c45ab259cdf5be923039f383bb37073721e90cc4b7c4",
    "pwij3p_mediapipe478.npy": "58e844fa30af860e0d22f5d25a2148b2d097b9852f87f8ac7045bb6bee874513",
    "sbwe5n_mediapipe478.npy": "4f1a65f0d915a013fbfa951ff6ffa0ab3bc35c1a6a17d0f7f129ac21f0b1772f",
    "swiz3n_mediapipe478.npy": "4432c68376f99ec9d5d76cee0a19ac4e6a4f8bac1c2d58a45de613916daf4a28",
    GRID_GEOMETRY_FILE: "55ca7c4c7bf195673b9d12a1b5d49d4b9c82b5ade8fed4b565496590866e359d",
}

#: Suffix of a GRID landmark-track file after the clip name.
GRID_TRACK_SUFFIX = "_mediapipe478.npy"

#: The GRID clips, by their GRID name (which spells the sentence, see :func:`grid_sentence`).
GRID_CLIPS = tuple(name[: -len(GRID_TRACK_SUFFIX)] for name in GRID_FILES if name.endswith(GRID_TRACK_SUFFIX))

#: Frame rate of the GRID videos, Hz.
GRID_FRAME_RATE = 25.0

#: Where the GRID videos the tracks were made from are taken (LipNet's copy of GRID samples).
GRID_VIDEO_SOURCE = (
    "github.com/rizkiarm/LipNet, commit bec592aa1e66378bc7ab33f6110f1c8a431b3b9a, "
    "folder evaluation/samples/GRID/ (<clip>.mpg)"
)

#: Credit lines to show wherever the GRID tracks or figures made from them appear.
GRID_CREDIT = (
    "Speech video: the GRID audiovisual sentence corpus by Martin Cooke, Jon Barker, Stuart "
    'Cunningham and Xu Shao ("An audio-visual corpus for speech perception and automatic speech '
    'recognition", J. Acoust. Soc. Am. 120(5), 2421-2424, 2006), licensed CC BY 4.0; the seven '
    "clips as redistributed in github.com/rizkiarm/LipNet (evaluation/samples/GRID/), tracked "
    "with MediaPipe FaceMesh 0.10.14."
)
MEDIAPIPE_GEOMETRY_CREDIT = (
    "Face mesh and head-pose weights: MediaPipe's face-geometry file "
    "geometry_pipeline_metadata_landmarks.pbtxt, copyright 2020 The MediaPipe Authors, "
    "licensed Apache-2.0 (github.com/google-ai-edge/mediapipe, commit fde35cd)."
)

#: Vendor-written C3D files and their sha256 (Qualisys: 340 frames x 55 markers at 200 Hz;
#: Vicon: 580 x 51 at 100 Hz, with missing samples; both with analog channels, in mm).
C3D_SAMPLE_FILES = {
    "Qualisys.c3d": "f0b18ab990203b57a43ee0db44dd3424890be6424dea06e55d8618e09a87979c",
    "Vicon.c3d": "bda1adf05508194dcc543b6eec2bc73991f9208d60bec5e7c6fdb03b7bfd6c15",
}

#: Where the vendor C3D samples are taken.
C3D_SAMPLE_SOURCE = (
    "github.com/pyomeca/ezc3d, commit da1b93ae304415260cadcfb4cc2f9637fb7b83fe, folder test/c3dFiles/"
)

#: Every dataset's files and their sha256.
FILES = {"animface": ANIMFACE_FILES, "grid-mediapipe": GRID_FILES, "c3d-samples": C3D_SAMPLE_FILES}

#: The real datasets a notebook can require, by name, and the files each needs.
DATASETS = {name: tuple(files) for name, files in FILES.items()}


class DatasetUnavailableError(OSError):
    """A data file is neither available locally nor downloadable."""


class DatasetCorruptedError(ValueError):
    """A local data file exists but its sha256 differs from the recorded one."""


class DataFolderError(NotADirectoryError):
    """``$WCME_DATA_DIR`` is set but names no existing folder."""


def file_name(name: str) -> str:
    """The AnimFace file name of a clip (``"jaw"`` or ``"JawMoCap.ma"`` -> ``"JawMoCap.ma"``)."""
    if name in ANIMFACE_FILES:
        return name
    key = str(name).lower()
    if key in ANIMFACE_CLIPS:
        return ANIMFACE_CLIPS[key]
    raise ValueError(
        f"{name!r} is not an AnimFace clip; use one of "
        f"{', '.join(ANIMFACE_CLIPS)} or {', '.join(ANIMFACE_FILES)}"
    )


def grid_file_name(name: str) -> str:
    """The file of a GRID clip (``"bbaf2n"`` -> ``"bbaf2n_mediapipe478.npy"``), or a GRID file name."""
    if name in GRID_FILES:
        return name
    if name in GRID_CLIPS:
        return name + GRID_TRACK_SUFFIX
    raise ValueError(f"{name!r} is not a GRID clip of the workbook; use one of {', '.join(GRID_CLIPS)}")


def _resolve(name: str) -> tuple[str, str]:
    """(dataset, file name) of an AnimFace clip or file, or a GRID clip or file."""
    for dataset, files in FILES.items():
        if name in files:
            return dataset, name
    if str(name).lower() in ANIMFACE_CLIPS:
        return "animface", file_name(name)
    if name in GRID_CLIPS:
        return "grid-mediapipe", grid_file_name(name)
    raise ValueError(
        f"{name!r} is not a file of any dataset; use an AnimFace clip "
        f"({', '.join(ANIMFACE_CLIPS)}), a GRID clip ({', '.join(GRID_CLIPS)}) or one "
        "of their file names"
    )


def url(name: str) -> str:
    """Source URL of an AnimFace file (pinned to :data:`ANIMFACE_COMMIT`)."""
    return ANIMFACE_URL.format(commit=ANIMFACE_COMMIT, name=file_name(name))


def data_root() -> Path | None:
    """The data folder: ``$WCME_DATA_DIR`` if set, else ``../shared/data`` (None if absent).

    Raises
    ------
    DataFolderError
        When the variable is set but names no existing folder (it is never created).
    """
    configured = os.environ.get(ENV_VAR)
    if configured:
        root = Path(configured).expanduser()
        if not root.is_dir():
            raise DataFolderError(
                f"{ENV_VAR}={configured} is not an existing folder; create it and put the data in "
                f"it (one sub-folder per dataset: {', '.join(DATASETS)}), or unset {ENV_VAR} to "
                "use ../shared/data beside the repository"
            )
        return root
    return SHARED_ROOT if SHARED_ROOT.is_dir() else None


def _candidate_folders(dataset: str) -> list[Path]:
    """Folders searched for a dataset's files, in order."""
    root = data_root()
    if root is None:
        return []
    if os.environ.get(ENV_VAR):
        return [root / dataset, root]  # the sub-folder, then the older flat layout
    return [root / dataset]


def local_folder(dataset: str = "animface") -> Path | None:
    """The folder a dataset's files are read from first (and AnimFace downloads go to).

    With ``$WCME_DATA_DIR`` set: its sub-folder ``<dataset>/`` when that exists,
    else the data folder itself. Without it: ``../shared/data/<dataset>`` when
    it exists, else None.
    """
    if dataset not in DATASETS:
        raise ValueError(f"{dataset!r} is not a dataset of the workbook; use one of {', '.join(DATASETS)}")
    candidates = _candidate_folders(dataset)
    for folder in candidates:
        if folder.is_dir():
            return folder
    return None


def cache_folder() -> Path:
    """Where AnimFace downloads go: :func:`local_folder` under ``$WCME_DATA_DIR``, else the user cache."""
    if os.environ.get(ENV_VAR):
        return local_folder("animface")
    import pooch

    return Path(pooch.os_cache("wcme")) / "animface"


_VERIFIED: dict[tuple, str] = {}


def _sha256(path: Path) -> str:
    """sha256 of a file, remembered while its size and modification time stay the same."""
    status = path.stat()
    key = (str(path.resolve()), status.st_size, status.st_mtime_ns)
    if key not in _VERIFIED:
        digest = hashlib.sha256()
        with path.open("rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        _VERIFIED[key] = digest.hexdigest()
    return _VERIFIED[key]


def _how_to_get(dataset: str, name: str) -> str:
    if dataset == "animface":
        return f"download it from {url(name)}"
    if dataset == "c3d-samples":
        return f"copy it from {C3D_SAMPLE_SOURCE}"
    return (
        f"make it with scripts/mediapipe_facemesh.py from the GRID video ({GRID_VIDEO_SOURCE}; "
        "see the README's GRID section)"
    )


def find_local(name: str) -> Path | None:
    """A verified local copy of a data file, or None when there is none (never downloads).

    Parameters
    ----------
    name : str
        An AnimFace clip or file name, a GRID clip (``"bbaf2n"``) or a GRID file name.

    Raises
    ------
    DatasetCorruptedError (a ValueError)
        When a local copy exists but its sha256 differs from the recorded one.
    DataFolderError
        When ``$WCME_DATA_DIR`` names no existing folder.
    """
    dataset, name = _resolve(name)
    for folder in _candidate_folders(dataset):
        path = folder / name
        if not path.is_file():
            continue
        found, expected = _sha256(path), FILES[dataset][name]
        if found != expected:
            raise DatasetCorruptedError(
                f"{path}: sha256 {found} differs from the recorded {expected} (damaged or "
                f"different file); replace it ({_how_to_get(dataset, name)}), or point {ENV_VAR} "
                "at a folder holding the right one"
            )
        return path
    return None


def is_available(name: str) -> bool:
    """True when a verified local copy exists (no network access).

    Raises (rather than answering False) when the copy is damaged or
    ``$WCME_DATA_DIR`` is wrong, so a test that skips on False never hides
    a corrupted file: see :func:`find_local`.
    """
    return find_local(name) is not None


def fetch(name: str, *, download: bool = True) -> Path:
    """Path to a verified copy of a data file, downloading AnimFace files when there is no local copy.

    Parameters
    ----------
    name : str
        AnimFace clip (``"jaw"``, ``"cheeks"``, ``"eyebrows"``) or file name
        (``"JawMoCap.ma"``), or a GRID clip (``"bbaf2n"``) or file name.
    download : bool
        Fetch an AnimFace file from its source URL (with ``pooch``,
        hash-checked, cached) when there is no local copy; with False only
        local copies are used. GRID files have no download.

    Raises
    ------
    DatasetUnavailableError
        No local copy and the download failed, was not allowed or does not
        exist; the message says how to get the file and names :data:`ENV_VAR`.
    DatasetCorruptedError (a ValueError)
        A local copy with the wrong sha256.
    DataFolderError
        ``$WCME_DATA_DIR`` names no existing folder.
    """
    dataset, name = _resolve(name)
    local = find_local(name)
    if local is not None:
        return local
    if dataset != "animface":
        raise DatasetUnavailableError(
            f"{name} has no local copy: {_how_to_get(dataset, name)}, put it in a folder "
            f"{dataset}/ and set {ENV_VAR} to the folder holding that, or use "
            f"../shared/data/{dataset} beside the repository"
        )
    source = url(name)
    hint = (
        f"download it from {source} into a folder and set {ENV_VAR} to that folder "
        "(or make ../shared/data/animface beside the repository)"
    )
    if not download:
        raise DatasetUnavailableError(f"{name} has no local copy and download=False; {hint}")
    import pooch

    try:
        path = pooch.retrieve(
            source,
            known_hash=f"sha256:{ANIMFACE_FILES[name]}",
            fname=name,
            path=cache_folder(),
            progressbar=False,
        )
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


_GRID_WORDS = (
    {"b": "bin", "l": "lay", "p": "place", "s": "set"},
    {"b": "blue", "g": "green", "r": "red", "w": "white"},
    {"a": "at", "b": "by", "i": "in", "w": "with"},
    {letter: letter for letter in "abcdefghijklmnopqrstuvxyz"},
    {
        "z": "zero",
        "1": "one",
        "2": "two",
        "3": "three",
        "4": "four",
        "5": "five",
        "6": "six",
        "7": "seven",
        "8": "eight",
        "9": "nine",
    },
    {"a": "again", "n": "now", "p": "please", "s": "soon"},
)


def grid_sentence(clip: str) -> str:
    """The sentence a GRID file name spells, one character per word.

    E.g. ``"bbaf2n"`` -> ``"bin blue at f two now"``.

    GRID sentences are command, colour, preposition, letter (not w), digit, adverb.
    """
    if not re.fullmatch(r"[a-z0-9]{6}", str(clip)):
        raise ValueError(f"{clip!r} is not a GRID clip name (six characters, e.g. 'bbaf2n')")
    try:
        return " ".join(words[character] for words, character in zip(_GRID_WORDS, clip))
    except KeyError as error:
        raise ValueError(
            f"{clip!r} is not a GRID clip name: {error.args[0]!r} is not a word code at its place"
        ) from None


def missing_reason(dataset: str) -> str | None:
    """Why a dataset cannot be used here, in one line, or None when every file is available locally.

    Never downloads. A notebook that needs the data (its metadata says
    ``wcme: requires_data: [...]``) is skipped with this reason when it is not None.

    Parameters
    ----------
    dataset : str
        A key of :data:`DATASETS` (``"animface"``, ``"grid-mediapipe"``, ``"c3d-samples"``).

    Raises
    ------
    DatasetCorruptedError
        When a file is there but damaged: that is an error to fix, not a reason to skip.
    DataFolderError
        When ``$WCME_DATA_DIR`` names no existing folder.
    """
    if dataset not in DATASETS:
        raise ValueError(f"{dataset!r} is not a dataset of the workbook; use one of {', '.join(DATASETS)}")
    missing = [name for name in DATASETS[dataset] if find_local(name) is None]
    if not missing:
        return None
    where = (
        f"put the files in a folder {dataset}/ and set {ENV_VAR} to the folder holding it, or "
        f"place them in ../shared/data/{dataset} beside the repository"
    )
    if dataset == "animface":
        source = f"sources and hashes: wcme.datasets; e.g. {url(missing[0])}"
    elif dataset == "c3d-samples":
        source = f"hashes: wcme.datasets; copy them from {C3D_SAMPLE_SOURCE}"
    else:
        source = (
            "hashes: wcme.datasets; the tracks are made with scripts/mediapipe_facemesh.py "
            "from the GRID videos, see the README"
        )
    return f"{dataset} data not found ({', '.join(missing)}): {where} ({source})"
