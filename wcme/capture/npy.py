"""NumPy arrays (``.npy``, ``.npz``) of point tracks, such as MediaPipe FaceMesh output."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._types import (
    Capture,
    _check_file,
    _fail,
    _scale_or_fail,
)

#: What :func:`read_npy` does with a frame in which every point is NaN.
MISSING_FRAME_POLICIES = ("keep", "error")


def read_npy(
    path: str | Path,
    *,
    frame_rate: float | None = None,
    units: str | float | None = None,
    key: str | None = None,
    marker_names: Sequence[str] | None = None,
    n_points: int | None = None,
    missing_frames: str = "keep",
) -> Capture:
    """Read an ``(F, N, 3)`` array of point tracks from ``.npy`` (or one array inside ``.npz``).

    The array is frame, point, (x, y, z), as written by
    ``scripts/mediapipe_facemesh.py``. An array file carries no timing and
    no unit, so both come from the caller.

    Missing data follows one rule:

    * a frame whose points are all NaN is a **missing frame** (e.g. no face
      found in that video frame): kept as NaN (``missing_frames="keep"``,
      the estimators then report that frame) or refused (``"error"``);
    * a point that is NaN in x, y and z, in a frame that has other points, is
      a **missing point** of that frame, kept as NaN;
    * a point with some coordinates NaN and others finite, any infinite
      value, or an array with no finite point at all is an error.

    Parameters
    ----------
    path : str or Path
        A ``.npy`` file, or a ``.npz`` archive holding the array.
    frame_rate : float, Hz
        Required: the array has no timing.
    units : str or float
        Required: the length unit of the stored numbers (``"mm"``, ``"m"``
        ...), or the metres per stored unit as a positive number. Landmark
        tracks in image pixels have no physical unit; an approximate
        metres-per-pixel factor (e.g. from an assumed outer-eye-corner
        distance, :func:`wcme.facemesh.metres_per_pixel`) gives them an
        approximate metric scale, and whoever uses it must say so.
    key : str, optional
        Name of the array inside a ``.npz`` archive; needed only when the
        archive holds more than one.
    marker_names : list of str, optional
        One name per point (default ``p0, p1, ...``); its length must be N.
    n_points : int, optional
        The number of points expected (e.g. 478 for MediaPipe FaceMesh with
        irises); a different N is an error.
    missing_frames : {"keep", "error"}

    Returns
    -------
    Capture, points in metres (float64), ``source`` the file name.

    Raises
    ------
    CaptureError (a ValueError)
        Naming the file and the problem: no frame rate or unit, not an
        ``(F, N, 3)`` numeric array, N differing from ``n_points`` or
        ``marker_names``, partly-NaN points, infinite values, no finite
        point, a missing frame with ``missing_frames="error"``, an ``.npz``
        archive with several arrays and no ``key``, a file that is not a
        NumPy file at all, an archive member that is not a ``.npy`` array,
        holds Python objects (never unpickled) or is damaged (bad checksum).
    FileNotFoundError
        When the file does not exist.
    """
    path = _check_file(path)
    if missing_frames not in MISSING_FRAME_POLICIES:
        raise ValueError(f"missing_frames={missing_frames!r} must be one of {MISSING_FRAME_POLICIES}")
    if frame_rate is None:
        raise _fail(path, "an array file carries no timing; pass frame_rate= (Hz)")
    if units is None:
        raise _fail(
            path,
            "an array file carries no unit; pass units= (a length unit such as 'mm' "
            "or 'm', or metres per stored unit as a number)",
        )
    if isinstance(units, str):
        scale = _scale_or_fail(units, path)
    else:
        if isinstance(units, bool) or not isinstance(units, (int, float, np.integer, np.floating)):
            raise _fail(
                path, f"units={units!r} must be a length unit name or a number of metres per stored unit"
            )
        scale = float(units)
        if not (math.isfinite(scale) and scale > 0):
            raise _fail(path, f"units={units!r} must be a positive, finite number of metres per stored unit")
    with path.open("rb") as handle:
        magic = handle.read(6)
    if not (magic.startswith(b"\x93NUMPY") or magic.startswith(b"PK")):
        raise _fail(
            path,
            "is not a .npy or .npz file (it does not start as numpy's array files or zip "
            "archives do); save the array with numpy.save or numpy.savez",
        )
    try:
        loaded = np.load(path, allow_pickle=False)
    except ValueError as error:
        if "pickle" in str(error):
            raise _fail(
                path,
                "holds Python objects that numpy reads only by unpickling (never "
                "done here); save a plain numeric array",
            ) from None
        raise _fail(path, f"is not a readable .npy/.npz file ({error}; truncated?)") from None
    except Exception as error:  # truncated or not an array file at all
        raise _fail(path, f"is not a readable .npy/.npz file ({type(error).__name__}: {error})") from None
    if isinstance(loaded, np.lib.npyio.NpzFile):
        with loaded:
            names = list(loaded.files)
            if key is None:
                if len(names) != 1:
                    raise _fail(
                        path,
                        f"holds {len(names)} arrays ({', '.join(names) or 'none'}); "
                        "pass key= to wcme.capture.read_npy to choose one",
                    )
                key = names[0]
            elif key not in names:
                raise _fail(path, f"holds no array {key!r}; it has {', '.join(names) or 'none'}")
            if f"{key}.npy" not in loaded.zip.namelist():
                raise _fail(path, f"its member {key!r} is not a .npy array; save it with numpy.savez")
            try:
                array = loaded[key]
            except ValueError as error:
                if "pickle" in str(error) or "Object arrays" in str(error):
                    raise _fail(
                        path,
                        f"its array {key!r} holds Python objects that numpy reads only by "
                        "unpickling (never done here); save a plain numeric array",
                    ) from None
                raise _fail(path, f"its array {key!r} cannot be read ({error}; truncated?)") from None
            except Exception as error:  # zipfile.BadZipFile (CRC mismatch), zlib.error, EOFError...
                raise _fail(
                    path,
                    f"its array {key!r} is damaged ({type(error).__name__}: {error}); copy the file again",
                ) from None
    else:
        if key is not None:
            raise _fail(path, f"key={key!r} applies to .npz archives only; this is a single array")
        array = loaded
    if array.dtype.kind not in "fiu":
        raise _fail(path, f"holds an array of dtype {array.dtype}; real numbers are needed")
    if array.ndim != 3 or array.shape[2] != 3:
        hint = (
            " (a single frame? add a frame axis)"
            if array.ndim == 2 and array.shape[-1] == 3
            else " (2-D tracks need a third coordinate)"
            if array.ndim == 3 and array.shape[2] == 2
            else ""
        )
        raise _fail(path, f"holds an array of shape {array.shape}; (frames, points, 3) is needed{hint}")
    n_frames, count, _ = array.shape
    if n_frames == 0 or count == 0:
        raise _fail(path, f"holds an empty array of shape {array.shape}")
    if n_points is not None and count != int(n_points):
        raise _fail(
            path,
            f"has {count} points per frame but {int(n_points)} are expected; check "
            "that the file comes from the expected tracker (or pass n_points=None)",
        )
    if marker_names is not None and len(marker_names) != count:
        raise _fail(
            path,
            f"has {count} points per frame but {len(marker_names)} marker names were "
            "given; give one name per point",
        )
    points = np.asarray(array, dtype=float)
    nan = np.isnan(points)
    if np.isinf(points).any():
        f, n = np.argwhere(np.isinf(points).any(axis=2))[0]
        raise _fail(path, f"frame {f}, point {n} holds an infinite value; mark missing samples with NaN")
    partial = nan.any(axis=2) & ~nan.all(axis=2)
    if partial.any():
        f, n = np.argwhere(partial)[0]
        raise _fail(
            path,
            f"frame {f}, point {n} is NaN in some coordinates but not all "
            f"({int(partial.sum())} such samples); a missing point must be NaN in "
            "x, y and z",
        )
    point_missing = nan.all(axis=2)
    frame_missing = point_missing.all(axis=1)
    if frame_missing.all():
        raise _fail(path, "holds no finite point in any frame (every frame is missing)")
    if missing_frames == "error" and frame_missing.any():
        shown = ", ".join(str(f) for f in np.flatnonzero(frame_missing)[:5])
        raise _fail(
            path,
            f"{int(frame_missing.sum())} frame(s) have no point at all (first: "
            f"{shown}); drop them, or pass missing_frames='keep' to keep them as NaN",
        )
    names = list(marker_names) if marker_names is not None else [f"p{i}" for i in range(count)]
    return Capture(points=points * scale, marker_names=names, frame_rate=frame_rate, source=path.name)
