"""MediaPipe's head-pose rule: a weighted least-squares rigid fit with fixed per-landmark weights."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .baselines import weighted_fit
from .motion import MotionEstimate, prepare_inputs


def fit_procrustes(
    reference: ArrayLike, frames: ArrayLike, weights: ArrayLike, *, method: str = "mediapipe_procrustes"
) -> MotionEstimate:
    """Weighted least-squares rigid fit with fixed per-landmark weights (MediaPipe's head-pose rule).

    Every frame is fitted onto the reference by the closed-form weighted
    Kabsch solve of :func:`wcme.rigid.kabsch` with the same weights in every
    frame (missing landmarks get weight 0). With
    :meth:`FaceGeometry.point_weights` these are the 33 landmarks and weights
    of MediaPipe's face-geometry pipeline. MediaPipe fits the canonical mesh
    to each frame and estimates a scale as well; here, as for WCME, each
    frame is fitted onto the first one with rotation and translation only,
    so the two differ only in how the points are weighted.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array, metres; NaN marks a missing point
    weights : (N,) array, non-negative
    method : str
        Name recorded in the result.

    Returns
    -------
    MotionEstimate (``rigid`` marks the points of positive weight).

    Raises
    ------
    ValueError
        For weights of the wrong shape or sign, or a frame with fewer than
        3 usable points of positive weight.
    """
    inputs = prepare_inputs(reference, frames)
    n_frames, n_points = inputs.usable.shape
    weights = np.asarray(weights, float)
    if weights.shape != (n_points,) or not np.isfinite(weights).all() or (weights < 0).any():
        raise ValueError(
            f"weights of shape {weights.shape} must be ({n_points},), finite and non-negative, one per point"
        )
    per_frame = np.where(inputs.usable, weights[None, :], 0.0)
    counts = (per_frame > 0).sum(axis=1)
    if (counts < 3).any():
        f = int(np.flatnonzero(counts < 3)[0])
        raise ValueError(
            f"frame {f} has {int(counts[f])} usable points of positive weight; a rigid fit needs at least 3"
        )
    return weighted_fit(method, inputs.reference, inputs.frames, inputs.usable, per_frame)
