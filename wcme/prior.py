"""A two-pass per-point prior on WCME: refit on the points that the first pass kept in most frames."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .estimator import estimate
from .motion import MotionEstimate

#: Share of frames in which a point must be classed rigid by the first pass to stay in the second.
DEFAULT_PRIOR_SHARE = 0.9


def fit_with_prior(
    reference: ArrayLike, frames: ArrayLike, *, share: float = DEFAULT_PRIOR_SHARE
) -> MotionEstimate:
    """Per-frame WCME twice: the second pass only on the points rigid in ``share`` of the first's frames.

    A simple use of the whole sequence (a per-point prior): points that the
    first pass of :func:`wcme.estimate` classed rigid in fewer than
    ``share`` of the frames are marked missing in every frame, and WCME
    runs again on the rest. The inputs are not modified.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array, metres; NaN marks a missing point
    share : float in [0, 1]
        Least share of frames in which a point must be rigid in the first pass.

    Returns
    -------
    MotionEstimate
        The second pass.
    """
    if not 0.0 <= float(share) <= 1.0:
        raise ValueError(f"share={share!r} must be a share of frames between 0 and 1")
    first = estimate(reference, frames)
    kept_frames = np.array(frames, dtype=float)
    kept_frames[:, first.rigid.mean(axis=0) < share] = np.nan
    return estimate(reference, kept_frames)
