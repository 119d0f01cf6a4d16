"""Dataset lookup: local folders, hash checks, and fetch failures, without touching the network."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pooch
import pytest

from wcme import datasets
from wcme.paths import REPO_ROOT


@pytest.fixture
def no_network(monkeypatch):
    """Make every pooch download fail as an unreachable network would, and count the attempts."""
    calls = []

    def unreachable(url, known_hash=None, fname=None, path=None, **kwargs):
        calls.append(dict(url=url, known_hash=known_hash, fname=fname, path=path))
        raise ConnectionError(f"network is unreachable (test) for {url}")

    monkeypatch.setattr(pooch, "retrieve", unreachable)
    return calls


@pytest.fixture
def fake_file(monkeypatch, tmp_path):
    """A registered data file with known content, held in a folder named by WCME_DATA_DIR."""
    content = b"//Maya ASCII test\n"
    monkeypatch.setitem(datasets.ANIMFACE_FILES, "Fake.ma", hashlib.sha256(content).hexdigest())
    folder = tmp_path / "data"
    folder.mkdir()
    monkeypatch.setenv(datasets.ENV_VAR, str(folder))
    return folder, content


def test_names_and_urls():
    assert datasets.file_name("jaw") == "JawMoCap.ma"
    assert datasets.file_name("Cheeks") == "CheeksMoCap.ma"
    assert datasets.file_name("EyebrowsMoCap.ma") == "EyebrowsMoCap.ma"
    assert datasets.url("jaw") == (
        "https://github.com/bigoMay/AnimFace/raw/6b5063b8b5e7a5a10473647081b07d03b07042e7/"
        "MoCapData/JawMoCap.ma"
    )
    assert set(datasets.ANIMFACE_CLIPS.values()) == set(datasets.ANIMFACE_FILES)
    assert all(len(digest) == 64 for digest in datasets.ANIMFACE_FILES.values())
    with pytest.raises(ValueError, match="not an AnimFace clip.*jaw"):
        datasets.file_name("mouth")


def _find_in_a_copy(root: Path, content: bytes) -> dict:
    """Copy the package to ``root/repo`` and, with WCME_DATA_DIR unset, look a registered file up there."""
    shutil.copytree(REPO_ROOT / "wcme", root / "repo" / "wcme", ignore=shutil.ignore_patterns("__pycache__"))
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); import wcme; from wcme import datasets; "
        f"datasets.ANIMFACE_FILES['Fake.ma'] = {hashlib.sha256(content).hexdigest()!r}; "
        "found = datasets.find_local('Fake.ma'); "
        "print(json.dumps(dict(package=wcme.__file__, found=found and str(found))))"
    )
    env = {key: value for key, value in os.environ.items() if key != datasets.ENV_VAR}
    result = subprocess.run(
        [sys.executable, "-c", code, str(root / "repo")], env=env, check=True, capture_output=True, text=True
    )
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_without_the_variable_files_are_found_in_the_shared_folder_beside_the_repository(tmp_path):
    content = b"//Maya ASCII test\n"
    (tmp_path / "shared" / "data" / "animface").mkdir(parents=True)
    (tmp_path / "shared" / "data" / "animface" / "Fake.ma").write_bytes(content)
    (tmp_path / "repo").mkdir()
    seen = _find_in_a_copy(tmp_path, content)
    assert Path(seen["package"]).is_relative_to(tmp_path / "repo")  # the copy, not this checkout
    assert seen["found"] == str(tmp_path / "shared" / "data" / "animface" / "Fake.ma")


def test_without_the_variable_or_a_shared_folder_nothing_is_found(tmp_path):
    (tmp_path / "repo").mkdir()
    (tmp_path / "elsewhere" / "animface").mkdir(parents=True)
    (tmp_path / "elsewhere" / "animface" / "Fake.ma").write_bytes(b"x")
    assert _find_in_a_copy(tmp_path, b"x")["found"] is None


def test_empty_folder_and_no_network_names_url_and_variable(monkeypatch, tmp_path, no_network):
    monkeypatch.setenv(datasets.ENV_VAR, str(tmp_path))
    with pytest.raises(datasets.DatasetUnavailableError) as failure:
        datasets.fetch("jaw")
    message = str(failure.value)
    assert datasets.url("jaw") in message
    assert datasets.ENV_VAR in message
    assert "unreachable" in message
    # It tried once, into the folder the variable names, with the recorded hash.
    assert no_network == [
        dict(
            url=datasets.url("jaw"),
            fname="JawMoCap.ma",
            path=tmp_path,
            known_hash="sha256:" + datasets.ANIMFACE_FILES["JawMoCap.ma"],
        )
    ]


def test_download_false_never_fetches(monkeypatch, tmp_path, no_network):
    monkeypatch.setenv(datasets.ENV_VAR, str(tmp_path))
    with pytest.raises(datasets.DatasetUnavailableError, match=datasets.ENV_VAR):
        datasets.fetch("cheeks", download=False)
    assert not datasets.is_available("cheeks")
    assert no_network == []


def test_set_variable_replaces_the_shared_folder(monkeypatch, tmp_path, no_network):
    monkeypatch.setenv(datasets.ENV_VAR, str(tmp_path))
    assert datasets.local_folder() == tmp_path
    assert datasets.cache_folder() == tmp_path
    assert datasets.find_local("jaw") is None


def test_local_copy_is_used_without_network(fake_file, no_network):
    folder, content = fake_file
    (folder / "Fake.ma").write_bytes(content)
    assert datasets.fetch("Fake.ma") == folder / "Fake.ma"
    assert datasets.is_available("Fake.ma")
    assert no_network == []


def test_local_copy_with_wrong_hash_fails(fake_file, no_network, monkeypatch):
    folder, content = fake_file
    monkeypatch.setitem(datasets.DATASETS, "animface", ("Fake.ma",))
    (folder / "Fake.ma").write_bytes(content + b"changed")
    with pytest.raises(
        datasets.DatasetCorruptedError, match=r"Fake\.ma: sha256 .* differs from the recorded"
    ):
        datasets.fetch("Fake.ma")
    # A damaged file is an error everywhere, never "not available" (a test would skip and hide it).
    with pytest.raises(datasets.DatasetCorruptedError, match="damaged or different file"):
        datasets.is_available("Fake.ma")
    with pytest.raises(datasets.DatasetCorruptedError, match="Fake.ma"):
        datasets.missing_reason("animface")
    assert no_network == []


def test_fetch_downloads_into_the_cache_when_there_is_no_local_copy(monkeypatch, fake_file):
    folder, content = fake_file

    def download(url, known_hash=None, fname=None, path=None, **kwargs):
        target = path / fname
        target.write_bytes(content)
        return str(target)

    monkeypatch.setattr(pooch, "retrieve", download)
    assert datasets.fetch("Fake.ma") == folder / "Fake.ma"


def test_user_cache_when_the_variable_is_unset(monkeypatch):
    monkeypatch.delenv(datasets.ENV_VAR, raising=False)
    assert datasets.cache_folder().name == "animface"
    assert datasets.cache_folder().parent.name == "wcme"


def test_shared_folder_is_found_from_the_repository(monkeypatch, no_network):
    monkeypatch.delenv(datasets.ENV_VAR, raising=False)
    if not datasets.SHARED_FOLDER.is_dir():
        pytest.skip("no ../shared/data/animface beside the repository")
    assert datasets.local_folder() == datasets.SHARED_FOLDER
    for clip in datasets.ANIMFACE_CLIPS:
        assert datasets.fetch(clip) == datasets.SHARED_FOLDER / datasets.file_name(clip)
    assert no_network == []


def test_load_clip_reads_the_real_eyebrows_clip(no_network):
    if not datasets.is_available("eyebrows"):
        pytest.skip(f"AnimFace eyebrows clip not available locally (set {datasets.ENV_VAR})")
    capture = datasets.load_clip("eyebrows", download=False)
    assert capture.points.shape == (902, 41, 3)
    assert no_network == []


# --------------------------------------------------------------------------- the data folder


def test_a_missing_data_folder_is_an_error_and_never_created(monkeypatch, tmp_path, no_network):
    absent = tmp_path / "nowhere"
    monkeypatch.setenv(datasets.ENV_VAR, str(absent))
    for call in (
        lambda: datasets.fetch("jaw"),
        lambda: datasets.is_available("jaw"),
        lambda: datasets.missing_reason("grid-mediapipe"),
        datasets.cache_folder,
    ):
        with pytest.raises(
            datasets.DataFolderError,
            match=f"{datasets.ENV_VAR}=.*nowhere is not an existing folder; create it",
        ):
            call()
    assert not absent.exists()
    assert no_network == []


def test_data_folder_with_one_sub_folder_per_dataset(monkeypatch, tmp_path, no_network):
    content = b"//Maya ASCII test\n"
    monkeypatch.setitem(datasets.ANIMFACE_FILES, "Fake.ma", hashlib.sha256(content).hexdigest())
    (tmp_path / "animface").mkdir()
    (tmp_path / "animface" / "Fake.ma").write_bytes(content)
    monkeypatch.setenv(datasets.ENV_VAR, str(tmp_path))
    assert datasets.local_folder("animface") == tmp_path / "animface"
    assert datasets.fetch("Fake.ma") == tmp_path / "animface" / "Fake.ma"
    assert datasets.cache_folder() == tmp_path / "animface"
    # The older flat layout still works: files directly in the data folder.
    (tmp_path / "animface" / "Fake.ma").unlink()
    (tmp_path / "Fake.ma").write_bytes(content)
    assert datasets.fetch("Fake.ma") == tmp_path / "Fake.ma"
    assert no_network == []


def test_grid_files_are_registered_with_hashes():
    assert len(datasets.GRID_CLIPS) == 7
    assert set(datasets.DATASETS) == {"animface", "grid-mediapipe", "c3d-samples"}
    assert len(datasets.DATASETS["grid-mediapipe"]) == 8
    assert all(len(digest) == 64 for digest in datasets.GRID_FILES.values())
    assert datasets.grid_file_name("bbaf2n") == "bbaf2n_mediapipe478.npy"
    with pytest.raises(ValueError, match="not a GRID clip"):
        datasets.grid_file_name("jaw")


def test_grid_sentence_spells_the_file_name():
    assert datasets.grid_sentence("bbaf2n") == "bin blue at f two now"
    assert datasets.grid_sentence("pwij3p") == "place white in j three please"
    assert datasets.grid_sentence("swiz3n") == "set white in z three now"
    with pytest.raises(ValueError, match="'x' is not a word code"):
        datasets.grid_sentence("xbaf2n")
    with pytest.raises(ValueError, match="six characters"):
        datasets.grid_sentence("bba")


def test_grid_without_local_files_gives_a_reason_and_no_download(monkeypatch, tmp_path, no_network):
    monkeypatch.setenv(datasets.ENV_VAR, str(tmp_path))
    reason = datasets.missing_reason("grid-mediapipe")
    assert reason.startswith("grid-mediapipe data not found (bbaf2n_mediapipe478.npy")
    assert "scripts/mediapipe_facemesh.py" in reason and datasets.ENV_VAR in reason
    assert "\n" not in reason
    with pytest.raises(datasets.DatasetUnavailableError, match="scripts/mediapipe_facemesh.py"):
        datasets.fetch("bbaf2n")
    assert no_network == []


def test_a_damaged_grid_file_is_reported_not_skipped(monkeypatch, tmp_path):
    folder = tmp_path / "grid-mediapipe"
    folder.mkdir()
    (folder / datasets.GRID_GEOMETRY_FILE).write_text("input_source: FACE_LANDMARK_PIPELINE\n")
    monkeypatch.setenv(datasets.ENV_VAR, str(tmp_path))
    with pytest.raises(datasets.DatasetCorruptedError, match=datasets.GRID_GEOMETRY_FILE):
        datasets.missing_reason("grid-mediapipe")


def test_the_shared_grid_files_match_their_hashes(monkeypatch):
    monkeypatch.delenv(datasets.ENV_VAR, raising=False)
    reason = datasets.missing_reason("grid-mediapipe")
    if reason is not None:
        pytest.skip(reason)
    for name in datasets.DATASETS["grid-mediapipe"]:
        assert datasets.fetch(name, download=False).parent == datasets.SHARED_ROOT / "grid-mediapipe"
