#!/usr/bin/env python3
"""Track a face in videos with MediaPipe FaceMesh and save the landmarks as ``.npy`` arrays.

This is how the workbook's GRID tracks (``../shared/data/grid-mediapipe``)
were made, and how to make such tracks from your own videos. MediaPipe
0.10.14 ships its face models but needs numpy < 2, so it runs in an
environment of its own, not the workbook's::

    python3 -m venv .venv-mediapipe
    .venv-mediapipe/bin/pip install -r scripts/requirements-mediapipe.txt
    .venv-mediapipe/bin/python scripts/mediapipe_facemesh.py talk.mp4 -o tracks/

Each video ``<name>.<ext>`` gives ``tracks/<name>_mediapipe478.npy``: a
float32 array of shape (frames, 478, 3), frame by landmark by (x, y, z):

* x = MediaPipe's normalised x × video width, y = normalised y × height
  (image pixels, y pointing down); z = MediaPipe's z × width (the network's
  relative depth on x's scale: it is estimated, not measured, and not metric);
* landmarks 0-467 are the vertices of MediaPipe's canonical face mesh,
  468-477 the irises (``refine_landmarks=True``);
* a frame in which no face is found is NaN throughout (a missing frame for
  ``wcme.read_capture``).

Settings (those used for the GRID tracks): the legacy FaceMesh solution,
``static_image_mode=False``, ``max_num_faces=1``, ``refine_landmarks=True``,
frames decoded with OpenCV and passed as RGB, each video read once from start
to end by a fresh FaceMesh object (no tracking state shared between videos).

Read the result in the workbook with::

    wcme.read_capture("tracks/talk_mediapipe478.npy", frame_rate=25, units=metres_per_pixel)

or ``wcme.facemesh.read_clip(path, frame_rate=25)``, which sets an approximate
metric scale from an assumed outer-eye-corner distance. Existing outputs are
never overwritten unless ``--force`` is given; each file is written to a
temporary name and renamed, so a failed run leaves no partial file.

This script imports only numpy, OpenCV and MediaPipe (not the workbook).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

#: Landmarks per face with ``refine_landmarks=True`` (468 mesh vertices and 10 iris points).
N_LANDMARKS = 478
#: Appended to a video's stem to name its output file.
OUTPUT_SUFFIX = "_mediapipe478.npy"

#: The FaceMesh settings of the workbook's GRID tracks.
FACE_MESH_OPTIONS = dict(
    static_image_mode=False,
    max_num_faces=1,
    refine_landmarks=True,
    min_detection_confidence=0.5,
    min_tracking_confidence=0.5,
)


def landmarks_to_pixels(landmarks, width: int, height: int, n_landmarks: int = N_LANDMARKS) -> np.ndarray:
    """One face's landmarks as an ``(n_landmarks, 3)`` float32 array: x·width, y·height, z·width.

    Parameters
    ----------
    landmarks : sequence of objects with ``x``, ``y``, ``z`` (MediaPipe's
        ``NormalizedLandmark``), normalised image coordinates.
    width, height : int, pixels
        Size of the video frame.
    n_landmarks : int
        The count expected (478 with irises, 468 without).
    """
    if width <= 0 or height <= 0:
        raise ValueError(f"frame size {width} x {height} must be positive")
    if len(landmarks) != n_landmarks:
        raise ValueError(
            f"the face has {len(landmarks)} landmarks but {n_landmarks} are expected "
            "(refine_landmarks=True gives 478)"
        )
    values = np.array([[point.x, point.y, point.z] for point in landmarks], dtype=np.float64)
    return (values * np.array([width, height, width])).astype(np.float32)


def track_frames(frames, process, *, n_landmarks: int = N_LANDMARKS) -> np.ndarray:
    """Landmarks of every frame, ``(F, n_landmarks, 3)`` float32 pixels, NaN where no face is found.

    Parameters
    ----------
    frames : iterable of (height, width, 3) uint8 RGB images
    process : callable
        ``process(rgb)`` returning an object with ``multi_face_landmarks``
        (a list of faces, each with ``.landmark``; None when there is none),
        as ``mediapipe.solutions.face_mesh.FaceMesh.process`` does. The first
        face is kept.
    """
    rows = []
    for rgb in frames:
        height, width = rgb.shape[:2]
        result = process(rgb)
        faces = getattr(result, "multi_face_landmarks", None)
        if not faces:
            rows.append(np.full((n_landmarks, 3), np.nan, dtype=np.float32))
        else:
            rows.append(landmarks_to_pixels(faces[0].landmark, width, height, n_landmarks))
    if not rows:
        raise ValueError("the video has no frames")
    return np.stack(rows)


def video_frames(path):
    """Decode a video with OpenCV, yielding RGB frames (OpenCV decodes to BGR)."""
    import cv2

    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise OSError(f"{path}: OpenCV cannot open this video; check the file and its codec")
    try:
        while True:
            ok, bgr = capture.read()
            if not ok:
                break
            yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    finally:
        capture.release()


def track_video(path) -> np.ndarray:
    """Run MediaPipe FaceMesh (:data:`FACE_MESH_OPTIONS`) over a video, front to back.

    Each call starts a fresh tracker.
    """
    import mediapipe as mp

    with mp.solutions.face_mesh.FaceMesh(**FACE_MESH_OPTIONS) as face_mesh:
        return track_frames(video_frames(path), face_mesh.process)


def output_path(video, folder) -> Path:
    """Where a video's track goes: ``folder/<video stem>_mediapipe478.npy``."""
    return Path(folder) / (Path(video).stem + OUTPUT_SUFFIX)


def save_tracks(path, tracks, *, force: bool = False) -> Path:
    """Write an ``(F, N, 3)`` track atomically; refuse to replace an existing file unless ``force``."""
    path = Path(path)
    tracks = np.asarray(tracks, dtype=np.float32)
    if tracks.ndim != 3 or tracks.shape[2] != 3:
        raise ValueError(f"tracks have shape {tracks.shape}; (frames, landmarks, 3) is needed")
    if path.is_symlink() or (path.exists() and not force):
        raise FileExistsError(f"{path} already exists; pass --force to replace it")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"{path.parent} is not a folder; create it first")
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            np.save(stream, tracks)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def main(argv=None, *, track=track_video) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("videos", nargs="+", type=Path, help="video files (any format OpenCV reads)")
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        help="folder for the <video>_mediapipe478.npy files (must exist)",
    )
    parser.add_argument("--force", action="store_true", help="replace existing output files")
    args = parser.parse_args(argv)
    if not args.output.is_dir():
        parser.error(f"{args.output} is not a folder; create it first")
    targets = [output_path(video, args.output) for video in args.videos]
    clashes = [str(target) for target in targets if target.exists() and not args.force]
    if clashes:
        parser.error(f"{', '.join(clashes)} already exist(s); pass --force to replace")
    if len(set(targets)) != len(targets):
        parser.error("two videos have the same name, so their outputs would collide")
    failed = 0
    for video, target in zip(args.videos, targets):
        if video.resolve() == target.resolve():
            print(f"{video}: the output would replace the input; skipped", file=sys.stderr)
            failed += 1
            continue
        try:
            tracks = track(video)
            save_tracks(target, tracks, force=args.force)
        except (OSError, ValueError) as error:
            print(f"{video}: {error}", file=sys.stderr)
            failed += 1
            continue
        missing = int(np.isnan(tracks).all(axis=(1, 2)).sum())
        print(f"{target}: {tracks.shape[0]} frames, {tracks.shape[1]} landmarks, {missing} without a face")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
