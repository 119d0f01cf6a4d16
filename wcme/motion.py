"""The result type shared by WCME and every baseline, and the input checks they share.

The frame statuses and per-frame field names (:mod:`wcme.status`) and the
frame screen (:mod:`wcme.screen`) have modules of their own; their public
names are importable from here as well.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from . import rigid as _rigid
from . import screen as _screen
from .options import SCALE_TOLERANCE, WILD_FACTOR
from .screen import (
    CLEARLY_SPREAD,
    QUICK_PASS_BOUND,
    QUICK_PASS_MARGIN,
    SCREEN_ANCHORS,
    FrameScreen,
    ScreenMeasures,
    ScreenResult,
    reference_size,
)
from .status import (
    BAD_STATUSES,
    FAILED_STATUSES,
    FIT_FIELDS,
    PER_FRAME_FIELDS,
    STATUS_DEGENERATE,
    STATUS_FLOOR_HIT,
    STATUS_NOT_CONVERGED,
    STATUS_OK,
    STATUS_SCALE,
    STATUS_TOO_FEW,
    STATUS_WIDTH,
    STATUS_WILD,
    STATUSES,
)

__all__ = [
    "BAD_STATUSES",
    "CLEARLY_SPREAD",
    "FAILED_STATUSES",
    "FIT_FIELDS",
    "PER_FRAME_FIELDS",
    "QUICK_PASS_BOUND",
    "QUICK_PASS_MARGIN",
    "SCALE_TOLERANCE",
    "SCREEN_ANCHORS",
    "STATUSES",
    "STATUS_DEGENERATE",
    "STATUS_FLOOR_HIT",
    "STATUS_NOT_CONVERGED",
    "STATUS_OK",
    "STATUS_SCALE",
    "STATUS_TOO_FEW",
    "STATUS_WILD",
    "WILD_FACTOR",
    "BadFrameWarning",
    "FrameScreen",
    "MotionEstimate",
    "PreparedInputs",
    "ScreenMeasures",
    "ScreenResult",
    "UsableCheck",
    "as_frames",
    "as_generator",
    "check_reference",
    "nan_where_missing",
    "prepare_inputs",
    "reference_size",
    "residual_resolution",
    "resolve_count",
    "usable_points",
]


class BadFrameWarning(UserWarning):
    """Some frames got no pose (too few points, degenerate, scale mismatch) or had wild samples."""


@dataclass(frozen=True)
class MotionEstimate:
    """Rigid motion of every frame onto the reference, and how it was found.

    For every frame ``f``::

        reference ≈ frames[f] @ rotation[f].T + translation[f]

    so ``rotation``/``translation`` *compensate* the head motion. The head
    pose itself (reference → frame) is :meth:`pose`.

    Attributes
    ----------
    rotation : (F, 3, 3) array
    translation : (F, 3) array, metres
    weights : (F, N) array
        Final weight of each point in the fit (0 for excluded or missing).
    rigid : (F, N) bool array
        Points classed rigid (used in the final fit with positive weight).
    residuals : (F, N) array, metres
        Distance of each point to the reference after compensation (NaN where
        the point is missing).
    iterations : (F,) int array
        Weight iterations after the first, all-points solve (0 for baselines
        that do not iterate).
    converged : (F,) bool array
        The stopping rule was met before the iteration cap.
    floor_hit : (F,) bool array
        WCME only: the rigid set would have dropped below its floor, and the
        last valid set was kept.
    missing : (F, N) bool array
        Points that were NaN or infinite in the frame or the reference.
    method : str
        Name of the estimator that made this result.
    options : Mapping
        The options it ran with, read as a mapping (``options["power"]``):
        for WCME the checked :class:`wcme.options.WeightOptions` (frozen), for
        the other estimators a dict of their own options.
    status : (F,) str array
        What happened to each frame, one of :data:`STATUSES` (``"ok"``,
        ``"floor hit"``, ``"wild samples dropped"``, ``"not converged"``,
        ``"too few points"``, ``"degenerate"``, ``"scale mismatch"``). Frames
        with a status in :data:`FAILED_STATUSES` have a NaN pose. When not
        given it is derived from ``converged`` and ``floor_hit``.
    outcome : object or None
        What the estimator found beside the motion, apart from its options:
        for :func:`wcme.estimate_sequence` a :class:`wcme.sequence.SequenceOutcome`
        (the energy test, the points chosen per round, the fallback ...);
        None for the other estimators.
    """

    rotation: np.ndarray
    translation: np.ndarray
    weights: np.ndarray
    rigid: np.ndarray
    residuals: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    floor_hit: np.ndarray
    missing: np.ndarray
    method: str
    options: Mapping = field(default_factory=dict)
    status: np.ndarray | None = None
    outcome: object | None = None

    def __post_init__(self):
        if self.status is None:
            status = np.where(
                self.floor_hit, STATUS_FLOOR_HIT, np.where(self.converged, STATUS_OK, STATUS_NOT_CONVERGED)
            )
        else:
            status = np.asarray(self.status)
        object.__setattr__(self, "status", np.asarray(status, dtype=f"<U{STATUS_WIDTH}"))

    @property
    def n_frames(self) -> int:
        return self.rotation.shape[0]

    @property
    def failed(self) -> np.ndarray:
        """Frames that got no pose (status in :data:`FAILED_STATUSES`), ``(F,)`` bool."""
        return np.isin(self.status, FAILED_STATUSES)

    @property
    def bad(self) -> np.ndarray:
        """Frames that need attention (status in :data:`BAD_STATUSES`), ``(F,)`` bool."""
        return np.isin(self.status, BAD_STATUSES)

    def summary(self) -> dict:
        """Number of frames with each status that occurs, in the order of :data:`STATUSES`."""
        names, counts = np.unique(self.status, return_counts=True)
        found = dict(zip(names.tolist(), counts.tolist()))
        return {name: found[name] for name in STATUSES if name in found}

    @property
    def n_rigid(self) -> np.ndarray:
        """Number of points used (classed rigid) per frame, ``(F,)``."""
        return self.rigid.sum(axis=1)

    def compensate(self, frames) -> np.ndarray:
        """Map ``frames`` into the reference pose (removes the rigid head motion).

        Parameters
        ----------
        frames : (F, N, 3) or (N, 3) array, metres
            The frames this estimate was made from (or points moving with them).

        Returns
        -------
        (F, N, 3) array, a new array; missing points stay NaN.
        """
        frames = np.asarray(frames, dtype=float)
        if frames.ndim == 2:
            frames = frames[None]
        if frames.ndim != 3 or frames.shape[0] != self.n_frames or frames.shape[2] != 3:
            raise ValueError(
                f"frames of shape {frames.shape} do not match this estimate of "
                f"{self.n_frames} frames; pass an (F, N, 3) array with F={self.n_frames}"
            )
        return _rigid.apply(self.rotation, self.translation, frames)

    def pose(self):
        """Head pose per frame, the inverse transform: ``frames[f] ≈ reference @ R.T + t``.

        Returns
        -------
        rotation : (F, 3, 3) array
        translation : (F, 3) array, metres
        """
        rotation = self.rotation.transpose(0, 2, 1)
        translation = -np.einsum("fij,fj->fi", rotation, self.translation)
        return rotation, translation

    def pose_table(self, seq: str = "xyz") -> pd.DataFrame:
        """Head pose per frame as a table: Euler angles in degrees and translation in metres.

        Parameters
        ----------
        seq : str
            Extrinsic Euler axis sequence for :class:`scipy.spatial.transform.Rotation`.
        """
        rotation, translation = self.pose()
        angles = np.full((self.n_frames, 3), np.nan)
        posed = np.isfinite(rotation).all(axis=(1, 2))
        if posed.any():
            angles[posed] = Rotation.from_matrix(rotation[posed]).as_euler(seq, degrees=True)
        table = pd.DataFrame(
            {
                f"rot {seq[0]} [deg]": angles[:, 0],
                f"rot {seq[1]} [deg]": angles[:, 1],
                f"rot {seq[2]} [deg]": angles[:, 2],
                "tran x [m]": translation[:, 0],
                "tran y [m]": translation[:, 1],
                "tran z [m]": translation[:, 2],
                "points used": self.n_rigid,
            }
        )
        table.index.name = "frame"
        return table


@dataclass(frozen=True)
class PreparedInputs:
    reference: np.ndarray  # (N, 3), NaN where missing
    frames: np.ndarray  # (F, N, 3), NaN where missing
    usable: np.ndarray  # (F, N) bool
    scale: float  # size of the data, metres


def check_reference(reference: ArrayLike) -> tuple[np.ndarray, np.ndarray, float]:
    """Check and copy a reference shape.

    Returns
    -------
    reference : (N, 3) float array, a copy, NaN in rows that are not finite
    finite : (N,) bool array, rows that are finite
    scale : float, metres, the largest absolute finite coordinate (the data's size)
    """
    reference = np.array(reference, dtype=float, copy=True)
    if reference.ndim != 2 or reference.shape[1] != 3:
        raise ValueError(
            f"reference has shape {reference.shape}; it must be (N, 3): one row of x, y, z per point"
        )
    finite = np.isfinite(reference).all(axis=1)
    reference[~finite] = np.nan
    finite_values = np.abs(reference[finite])
    scale = float(finite_values.max()) if finite_values.size else 1.0
    return reference, finite, max(scale, 1e-300)


#: Residuals below this many units of round-off of the data's size count as equal (see
#: :func:`residual_resolution`).
RESOLUTION_ULPS = 64


def residual_resolution(scale: float) -> float:
    """The smallest residual that is not round-off, metres: ``64 · eps · scale``.

    ``scale`` is the data's size (:func:`check_reference`'s largest absolute
    coordinate). A rigid fit of a frame that equals the reference leaves
    residuals of a few units of round-off of its coordinates, whose pattern
    depends on the CPU, its BLAS kernel and the thread count; every decision
    that compares residuals (the weight rule, the stopping rule, trimming)
    raises them to this floor first, so such a frame keeps every point and
    gets the same answer on every machine.
    """
    return RESOLUTION_ULPS * float(np.finfo(float).eps) * float(scale)


def as_frames(frames: ArrayLike, n_points: int) -> np.ndarray:
    """``frames`` as an (F, N, 3) array, without copying a float64 array (never modify it).

    A single (N, 3) frame becomes a sequence of one frame.
    """
    if isinstance(frames, np.ndarray) and frames.dtype == np.float64:
        view = frames
    else:
        view = np.asarray(frames, dtype=float)
    if view.ndim == 2:
        view = view[None]
    if view.ndim != 3 or view.shape[2] != 3:
        raise ValueError(f"frames has shape {view.shape}; it must be (F, N, 3) or a single (N, 3) frame")
    if view.shape[0] == 0:
        raise ValueError("frames is empty (F = 0); pass at least one frame")
    if view.shape[1] != n_points:
        raise ValueError(
            f"frames have {view.shape[1]} points but the reference has "
            f"{n_points}; every frame must list the same points in the same order"
        )
    return view


def usable_points(frames: np.ndarray, finite_reference: np.ndarray) -> np.ndarray:
    """Points finite in the frame and in the reference, ``(F, N)`` bool.

    One compiled pass over ``frames`` (:func:`wcme._screen_kernel.usable_points`)
    when numba imports and ``frames`` is a C-contiguous float64 (F, N, 3)
    array, else numpy (the same result).
    """
    kernel = _screen._compiled_screen()
    if (
        kernel is not None
        and isinstance(frames, np.ndarray)
        and frames.dtype == np.float64
        and frames.ndim == 3
        and frames.shape[2] == 3
        and frames.flags.c_contiguous
        and np.shape(finite_reference) == frames.shape[1:2]
    ):
        usable = np.empty(frames.shape[:2], dtype=bool)
        kernel.usable_points(frames, np.ascontiguousarray(finite_reference, dtype=bool), usable)
        return usable
    finite = np.isfinite(frames)
    return finite[..., 0] & finite[..., 1] & finite[..., 2] & finite_reference[None, :]


class UsableCheck:
    """Checks every frame's usable points, one chunk of frames at a time.

    Call :meth:`add` for consecutive chunks, then :meth:`raise_errors`; the
    errors name the first bad frame and count all of them, whatever the chunks.
    """

    def __init__(self, reference, finite_reference, minimum_points: int = 3):
        self.points = np.where(finite_reference[:, None], reference, 0.0)
        self.finite_reference = finite_reference
        self.minimum_points = minimum_points
        self._full_ratio = None
        self.few, self.flat = [], []  # (frame, usable count) of bad frames, in order
        self.n_few = self.n_flat = 0

    def add(self, usable, first_frame: int = 0):
        counts = usable.sum(axis=1)
        few = np.flatnonzero(counts < self.minimum_points)
        self.n_few += few.size
        if few.size and not self.few:
            self.few.append((first_frame + int(few[0]), int(counts[few[0]])))
        # A frame using every finite reference point has the ratio of the full set.
        partial = np.flatnonzero((usable != self.finite_reference[None, :]).any(axis=1))
        ratio = np.empty(usable.shape[0])
        if partial.size < usable.shape[0]:
            if self._full_ratio is None:
                self._full_ratio = _rigid.spread_ratio(
                    self.points, self.finite_reference[None].astype(float)
                )[0]
            ratio[:] = self._full_ratio
        if partial.size:
            ratio[partial] = _rigid.spread_ratio(self.points, usable[partial].astype(float))
        flat = np.flatnonzero(ratio < _rigid.DEGENERACY_RATIO)
        self.n_flat += flat.size
        if flat.size and not self.flat:
            self.flat.append((first_frame + int(flat[0]), int(counts[flat[0]])))
        return counts

    def raise_errors(self):
        if self.few:
            f, count = self.few[0]
            raise ValueError(
                f"frame {f} has only {count} usable points (finite in the frame and the "
                f"reference); at least {self.minimum_points} non-collinear points are needed"
                + (f" ({self.n_few} frames are affected)" if self.n_few > 1 else "")
            )
        if self.flat:
            f, count = self.flat[0]
            raise ValueError(
                f"frame {f}: its {count} usable points are collinear in the reference, so "
                "no rotation about that line can be found; add points off the line"
                + (f" ({self.n_flat} frames are affected)" if self.n_flat > 1 else "")
            )


def prepare_inputs(reference: ArrayLike, frames: ArrayLike, *, minimum_points: int = 3) -> PreparedInputs:
    """Check and copy the inputs of an estimator.

    Parameters
    ----------
    reference : (N, 3) array_like, metres
    frames : (F, N, 3) or (N, 3) array_like, metres
    minimum_points : int
        Fewest usable (finite in both) non-collinear points a frame may have.

    Raises
    ------
    ValueError
        When shapes do not match, or a frame has too few usable points, or its
        usable points are collinear; the message names the frame.
    """
    reference, finite_reference, scale = check_reference(reference)
    frames = np.array(as_frames(frames, reference.shape[0]), dtype=float, copy=True)
    usable = usable_points(frames, finite_reference)
    check = UsableCheck(reference, finite_reference, minimum_points)
    check.add(usable)
    check.raise_errors()
    frames[~usable] = np.nan
    return PreparedInputs(reference, frames, usable, scale)


def resolve_count(value: int | float, usable_counts: np.ndarray, name: str) -> np.ndarray:
    """Turn a count-or-fraction option into a per-frame count of at least 3.

    ``value`` is an int (a number of points) or a float in (0, 1) (a fraction
    of each frame's usable points, rounded up).
    """
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}={value!r} must be a count (int >= 3) or a fraction in (0, 1)")
    if isinstance(value, (int, np.integer)):
        if value < 1:
            raise ValueError(f"{name}={value!r} must be a positive count or a fraction in (0, 1)")
        counts = np.full(usable_counts.shape, int(value))
    elif isinstance(value, (float, np.floating)) and 0.0 < value < 1.0:
        counts = np.ceil(value * usable_counts - 1e-9).astype(int)
    else:
        raise ValueError(f"{name}={value!r} must be a count (int >= 3) or a fraction in (0, 1)")
    return np.maximum(counts, 3)


def nan_where_missing(values: np.ndarray, missing: np.ndarray) -> np.ndarray:
    """Copy of ``values`` (F, N) with NaN where ``missing``."""
    out = np.array(values, dtype=float, copy=True)
    out[missing] = np.nan
    return out


def as_generator(rng: np.random.Generator | int | None, default_seed: int = 0) -> np.random.Generator:
    """``rng`` as a :class:`numpy.random.Generator`.

    Accepts a Generator (used as is), an int seed (``default_rng(seed)``) or
    None (``default_rng(default_seed)``, so results are reproducible).

    Raises
    ------
    ValueError
        For anything else, e.g. a legacy ``RandomState`` or a float.
    """
    if rng is None:
        return np.random.default_rng(default_seed)
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, (bool, np.bool_)) and rng >= 0:
        return np.random.default_rng(int(rng))
    raise ValueError(
        f"rng={rng!r} must be a numpy.random.Generator or a non-negative int seed "
        "(e.g. rng=42 or rng=numpy.random.default_rng(42))"
    )
