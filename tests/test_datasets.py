"""Dataset lookup: local folders, hash checks, and fetch failures, without touching the network."""
from __future__ import annotations

import hashlib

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
        "MoCapData/JawMoCap.ma")
    assert set(datasets.ANIMFACE_CLIPS.values()) == set(datasets.ANIMFACE_FILES)
    assert all(len(digest) == 64 for digest in datasets.ANIMFACE_FILES.values())
    with pytest.raises(ValueError, match="not an AnimFace clip.*jaw"):
        datasets.file_name("mouth")


def test_shared_folder_is_beside_the_repository():
    assert datasets.SHARED_FOLDER == REPO_ROOT.parent / "shared" / "data" / "animface"


def test_empty_folder_and_no_network_names_url_and_variable(monkeypatch, tmp_path, no_network):
    monkeypatch.setenv(datasets.ENV_VAR, str(tmp_path))
    with pytest.raises(datasets.DatasetUnavailableError) as failure:
        datasets.fetch("jaw")
    message = str(failure.value)
    assert datasets.url("jaw") in message
    assert datasets.ENV_VAR in message
    assert "unreachable" in message
    # It tried once, into the folder the variable names, with the recorded hash.
    assert no_network == [dict(url=datasets.url("jaw"), fname="JawMoCap.ma", path=tmp_path,
                               known_hash="sha256:" + datasets.ANIMFACE_FILES["JawMoCap.ma"])]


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


def test_local_copy_with_wrong_hash_fails(fake_file, no_network):
    folder, content = fake_file
    (folder / "Fake.ma").write_bytes(content + b"changed")
    with pytest.raises(ValueError, match=r"Fake\.ma: sha256 .* differs from the recorded"):
        datasets.fetch("Fake.ma")
    assert not datasets.is_available("Fake.ma")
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
