"""Comparing head-pose tracks of different estimators where there is no ground truth.

On a real capture nobody knows the true head motion, so estimators are
compared with each other and by how plausible their tracks are:

* :func:`rotation_angle_between` - per-frame angle between two estimates;
* :func:`pose_angles` - the head pose as Euler angles per frame;
* :func:`high_frequency_rms` - the jitter of a track: the RMS of what a
  high-pass filter lets through (a real head moves smoothly, so energy at
  high frequencies is mostly estimation noise);
* :func:`estimate_without_floor` - the paper's WCME loop as printed,
  :func:`wcme.estimate` with no floor on the rigid set, to show what the
  floor prevents.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy.signal import butter, detrend, sosfiltfilt
from scipy.spatial.transform import Rotation

from . import methods
from .estimator import estimate
from .motion import MotionEstimate
from .options import DEFAULT_MAX_ITERATIONS, DEFAULT_MIN_RIGID, DEFAULT_POWER, DEFAULT_TOL, NO_FLOOR


def _rotations(value) -> np.ndarray:
    if isinstance(value, MotionEstimate):
        return value.rotation
    rotation = np.asarray(value, float)
    if rotation.ndim != 3 or rotation.shape[1:] != (3, 3):
        raise ValueError(
            f"rotations have shape {rotation.shape}; pass (F, 3, 3) matrices or a MotionEstimate"
        )
    return rotation


def rotation_angle_between(
    first: MotionEstimate | ArrayLike, second: MotionEstimate | ArrayLike
) -> np.ndarray:
    """Angle of the rotation that takes one estimate to the other, per frame, degrees.

    Parameters
    ----------
    first, second : MotionEstimate or (F, 3, 3) rotation arrays
        Two estimates of the same frames. The angle is the same whether
        compensating rotations or head poses (their transposes) are compared.

    Returns
    -------
    (F,) array, degrees in [0, 180].
    """
    a, b = _rotations(first), _rotations(second)
    if a.shape != b.shape:
        raise ValueError(
            f"the estimates cover {a.shape[0]} and {b.shape[0]} frames; compare estimates of the same frames"
        )
    return np.degrees(Rotation.from_matrix(a @ b.transpose(0, 2, 1)).magnitude())


def pose_angles(result: MotionEstimate, *, seq: str = "xyz") -> np.ndarray:
    """Head pose (reference -> frame) as Euler angles, ``(F, 3)``, degrees.

    Parameters
    ----------
    result : MotionEstimate
    seq : str
        Extrinsic axis sequence for :class:`scipy.spatial.transform.Rotation`.
    """
    rotation, _ = result.pose()
    return Rotation.from_matrix(rotation).as_euler(seq, degrees=True)


def high_frequency_rms(
    tracks: ArrayLike, frame_rate: float, *, cutoff_hz: float = 5.0, order: int = 4
) -> np.ndarray | float:
    """RMS of the part of each track above ``cutoff_hz`` (the track's jitter).

    Each track's straight-line trend is removed, then it is high-pass
    filtered with a Butterworth filter of ``order`` run forwards and
    backwards (zero phase, :func:`scipy.signal.sosfiltfilt`), and the RMS of
    what passes is returned. A head moving smoothly leaves
    little above a few hertz, so this is mostly estimation noise. Constant
    offsets and straight drifts do not pass.

    Parameters
    ----------
    tracks : (F,) or (F, K) array
        Evenly sampled tracks (e.g. Euler angles in degrees), no NaN.
    frame_rate : float, Hz
    cutoff_hz : float, Hz
        Corner frequency of the high-pass filter. Default 5 Hz: the head
        movements of a performer doing facial exercises are slower.
    order : int
        Order of the Butterworth filter (applied twice).

    Returns
    -------
    (K,) array (a float for a 1-D track), in the unit of ``tracks``.
    """
    tracks = np.asarray(tracks, float)
    single = tracks.ndim == 1
    tracks = tracks[:, None] if single else tracks
    if tracks.ndim != 2 or tracks.shape[0] < 16 * int(order):
        raise ValueError(
            f"tracks have shape {tracks.shape}; pass (F,) or (F, K) with at least {16 * int(order)} frames"
        )
    if not np.isfinite(tracks).all():
        raise ValueError("tracks hold NaN or infinite values; fill or drop them first")
    if not (frame_rate > 0 and 0 < cutoff_hz < frame_rate / 2):
        raise ValueError(
            f"cutoff_hz={cutoff_hz} must lie in (0, {frame_rate / 2}) (the Nyquist "
            f"frequency of frame_rate={frame_rate} Hz)"
        )
    sections = butter(int(order), cutoff_hz, btype="highpass", fs=frame_rate, output="sos")
    high = sosfiltfilt(sections, detrend(tracks, axis=0, type="linear"), axis=0)
    rms = np.sqrt(np.mean(high**2, axis=0))
    return float(rms[0]) if single else rms


def estimate_without_floor(
    reference,
    frames,
    *,
    power: float = DEFAULT_POWER,
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> MotionEstimate:
    """The paper's WCME loop as printed: :func:`wcme.estimate` with :data:`wcme.options.NO_FLOOR`.

    No floor on the rigid set (``min_rigid=0``: it may shrink to a single
    point and is never checked for collinearity; a frame stops, with
    ``floor_hit``, only when no point would stay rigid) and no screen of
    wild samples; the same weights and stopping rule otherwise. With two or
    fewer rigid points the rotation is not determined, which is what the
    floor of :func:`wcme.estimate` prevents: for comparison only.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array, metres; NaN marks a missing point
    power, tol, max_iterations : as in :func:`wcme.estimate`
    """
    return estimate(reference, frames, power=power, tol=tol, max_iterations=max_iterations, **NO_FLOOR)


#: Estimators compared on real captures, in table order (names of :data:`wcme.methods.METHODS`).
CAPTURE_METHODS = ("wcme", "wcme_min3", "wcme_no_floor", "predefined", "all_points")
#: Their labels on marker captures, from the registry :mod:`wcme.methods`.
METHOD_LABELS = methods.labels(CAPTURE_METHODS, context="capture")


def fit_methods(
    reference: ArrayLike,
    frames: ArrayLike,
    predefined: ArrayLike,
    *,
    power: float = DEFAULT_POWER,
    min_rigid: int | float = DEFAULT_MIN_RIGID,
    low_min_rigid: int = 3,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> dict[str, MotionEstimate]:
    """Head motion of every frame by each estimator of :data:`CAPTURE_METHODS`.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array, metres
    predefined : int indices or (N,) bool mask
        The predefined rigid set (e.g. the skull markers).
    power : float
        Weight exponent of every WCME variant.
    min_rigid : int or float
        Floor of ``"wcme"`` (the library default, 10 % of the markers).
    low_min_rigid : int
        Floor of ``"wcme_min3"``, the lowest :func:`wcme.estimate` allows.
    max_iterations : int
        Iteration cap of every WCME variant (default
        :data:`wcme.options.DEFAULT_MAX_ITERATIONS`).

    Returns
    -------
    dict of method name -> MotionEstimate
    """
    wcme_options = {"power": power, "max_iterations": max_iterations}
    options = {
        "wcme": {**wcme_options, "min_rigid": min_rigid},
        "wcme_min3": {**wcme_options, "min_rigid": int(low_min_rigid)},
        "wcme_no_floor": wcme_options,
    }
    return {
        name: methods.fit(name, reference, frames, predefined=predefined, **options.get(name, {}))
        for name in CAPTURE_METHODS
    }


def compare_methods(
    results: dict[str, MotionEstimate],
    frame_rate: float,
    *,
    against: str = "predefined",
    cutoff_hz: float = 5.0,
    collapse_degrees: float = 10.0,
) -> pd.DataFrame:
    """One row per method: agreement with one of them, rigid sets, residuals and jitter.

    Parameters
    ----------
    results : dict of name -> MotionEstimate
        Estimates of the same frames (e.g. from :func:`fit_methods`).
    frame_rate : float, Hz
    against : str
        The method the others are compared with (default the predefined set).
    cutoff_hz : float, Hz
        Corner frequency of the jitter measure (:func:`high_frequency_rms`).
    collapse_degrees : float, degrees
        A frame whose rotation differs from ``against`` by more than this
        counts as a collapse (the head turns only a few degrees in these clips);
        so does a frame whose rigid set holds fewer than 3 points, because its
        rotation is not determined (about the line through two points any angle
        fits; which one the solver returns depends on round-off).

    Returns
    -------
    pandas.DataFrame indexed by method with columns: median / 95th percentile
    / max angle to ``against`` [deg], collapsed frames, undetermined frames
    (fewer than 3 rigid points), floor hits, min /
    median markers used, mean residual [mm] (mean over frames and markers of
    the distance to the reference after compensation), jitter [deg] (RMS
    length of the high-passed Euler-angle vector of the head pose), unsettled
    frames.
    """
    if against not in results:
        raise ValueError(f"against={against!r} is not among the methods {list(results)}")
    rows = {}
    for name, result in results.items():
        angle = rotation_angle_between(result, results[against])
        jitter = high_frequency_rms(pose_angles(result), frame_rate, cutoff_hz=cutoff_hz)
        rows[name] = {
            "median angle [deg]": float(np.median(angle)),
            "p95 angle [deg]": float(np.percentile(angle, 95)),
            "max angle [deg]": float(angle.max()),
            "collapsed frames": int(((angle > collapse_degrees) | (result.n_rigid < 3)).sum()),
            "undetermined frames": int((result.n_rigid < 3).sum()),
            "floor hits": int(result.floor_hit.sum()),
            "min markers used": int(result.n_rigid.min()),
            "median markers used": float(np.median(result.n_rigid)),
            "mean residual [mm]": float(np.nanmean(result.residuals) * 1000),
            "jitter [deg]": float(np.sqrt(np.sum(jitter**2))),
            "unsettled frames": int((~result.converged).sum()),
        }
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "method"
    return table


def compare_clips(
    results: dict[str, dict[str, MotionEstimate]],
    frame_rates: dict[str, float],
    **options,
) -> pd.DataFrame:
    """:func:`compare_methods` for several clips, one table indexed by ``(clip, method)``.

    Parameters
    ----------
    results : dict of clip -> dict of method -> MotionEstimate
    frame_rates : dict of clip -> float, Hz
    **options
        Passed to :func:`compare_methods` (``against``, ``cutoff_hz``, ``collapse_degrees``).
    """
    missing = sorted(set(results) - set(frame_rates))
    if missing:
        raise ValueError(f"no frame rate for the clips {missing}; give frame_rates for every clip")
    tables = {clip: compare_methods(results[clip], frame_rates[clip], **options) for clip in results}
    return pd.concat(tables, names=["clip", "method"])
