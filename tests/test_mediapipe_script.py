"""scripts/mediapipe_facemesh.py without MediaPipe: the writer, the frame loop and the command line.

MediaPipe runs in an environment of its own (scripts/requirements-mediapipe.txt), so these tests
feed the script's code fake landmarks in place of the network's output.
"""

from __future__ import annotations

import importlib.util
from types import SimpleNamespace

import numpy as np
import pytest

import wcme
from wcme import facemesh
from wcme.paths import REPO_ROOT

SCRIPT = REPO_ROOT / "scripts" / "mediapipe_facemesh.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("mediapipe_facemesh", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def fake_face(rng, n=478):
    """A MediaPipe-like result: normalised landmarks with x, y, z attributes."""
    values = rng.uniform(0.2, 0.8, size=(n, 3))
    values[:, 2] -= 0.5
    face = SimpleNamespace(landmark=[SimpleNamespace(x=x, y=y, z=z) for x, y, z in values])
    return face, values


def test_landmarks_become_pixels(script, rng):
    face, values = fake_face(rng)
    pixels = script.landmarks_to_pixels(face.landmark, 360, 288)
    assert pixels.shape == (478, 3) and pixels.dtype == np.float32
    np.testing.assert_allclose(pixels, values * [360, 288, 360], rtol=1e-6)
    with pytest.raises(ValueError, match="the face has 468 landmarks but 478"):
        script.landmarks_to_pixels(face.landmark[:468], 360, 288)


def test_frames_without_a_face_are_nan(script, rng):
    faces = [fake_face(rng) for _ in range(3)]
    answers = iter(
        [
            SimpleNamespace(multi_face_landmarks=[faces[0][0]]),
            SimpleNamespace(multi_face_landmarks=None),
            SimpleNamespace(multi_face_landmarks=[faces[2][0], faces[1][0]]),
        ]
    )
    frames = [np.zeros((288, 360, 3), np.uint8)] * 3
    tracks = script.track_frames(frames, lambda rgb: next(answers))
    assert tracks.shape == (3, 478, 3)
    assert np.isnan(tracks[1]).all() and np.isfinite(tracks[[0, 2]]).all()
    np.testing.assert_allclose(tracks[2], faces[2][1] * [360, 288, 360], rtol=1e-6)  # first face
    with pytest.raises(ValueError, match="no frames"):
        script.track_frames([], lambda rgb: None)


def test_saved_tracks_read_back_in_the_workbook(script, tmp_path, rng):
    tracks = np.stack([script.landmarks_to_pixels(fake_face(rng)[0].landmark, 360, 288) for _ in range(4)])
    tracks[2] = np.nan
    path = script.save_tracks(tmp_path / "talk_mediapipe478.npy", tracks)
    capture = wcme.read_capture(path, frame_rate=25, units=1.0)
    np.testing.assert_array_equal(capture.points, tracks.astype(float))
    assert capture.missing[2].all() and not capture.missing[[0, 1, 3]].any()
    clip = facemesh.read_clip(path, frame_rate=25)
    assert clip.capture.points.shape == (4, 478, 3)


def test_save_never_overwrites_without_force(script, tmp_path):
    path = tmp_path / "out.npy"
    path.write_bytes(b"keep me")
    with pytest.raises(FileExistsError, match="pass --force"):
        script.save_tracks(path, np.zeros((2, 478, 3)))
    assert path.read_bytes() == b"keep me"
    script.save_tracks(path, np.zeros((2, 478, 3)), force=True)
    assert np.load(path).shape == (2, 478, 3)
    assert [p.name for p in tmp_path.iterdir()] == ["out.npy"]  # no temporary left
    with pytest.raises(ValueError, match="shape"):
        script.save_tracks(tmp_path / "flat.npy", np.zeros((2, 478)))


def test_command_line_writes_one_file_per_video_and_refuses_clashes(script, tmp_path, rng, capsys):
    videos = [tmp_path / "a.mpg", tmp_path / "b.mp4"]
    for video in videos:
        video.write_bytes(b"not really a video")
    out = tmp_path / "tracks"
    out.mkdir()
    fake = lambda video: np.zeros((5, 478, 3), np.float32)  # noqa: E731
    assert script.main([str(v) for v in videos] + ["-o", str(out)], track=fake) == 0
    assert sorted(p.name for p in out.iterdir()) == ["a_mediapipe478.npy", "b_mediapipe478.npy"]
    assert "5 frames, 478 landmarks, 0 without a face" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        script.main([str(videos[0]), "-o", str(out)], track=fake)
    assert "already exist" in capsys.readouterr().err
    assert script.main([str(videos[0]), "-o", str(out), "--force"], track=fake) == 0

    def broken(video):
        raise OSError(f"{video}: OpenCV cannot open this video")

    assert script.main([str(videos[1]), "-o", str(out), "--force"], track=broken) == 1
    assert "OpenCV cannot open" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        script.main([str(videos[0]), "-o", str(tmp_path / "absent")], track=fake)


def test_requirements_pin_mediapipe_with_numpy_below_2():
    lines = [
        line.strip()
        for line in (REPO_ROOT / "scripts" / "requirements-mediapipe.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    assert "mediapipe==0.10.14" in lines
    numpy_pin = next(line for line in lines if line.startswith("numpy"))
    assert numpy_pin.startswith("numpy==1.")
