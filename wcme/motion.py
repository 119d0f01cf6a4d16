"""The result type shared by WCME and every baseline, and the input checks they share."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from . import rigid as _rigid

# ---------------------------------------------------------------------------
# Per-frame status of an estimate.
# ---------------------------------------------------------------------------

#: The frame was fitted and its stopping rule met.
STATUS_OK = "ok"
#: Fitted; WCME kept the last rigid set because fewer than ``min_rigid`` points would stay.
STATUS_FLOOR_HIT = "floor hit"
#: Fitted, but the weights had not settled at ``max_iterations``: the pose is the last iterate.
STATUS_NOT_CONVERGED = "not converged"
#: Fitted after samples far from where the rest of the frame puts them were dropped as missing.
STATUS_WILD = "wild samples dropped"
#: No pose: fewer than 3 usable points (finite in the frame and the reference).
STATUS_TOO_FEW = "too few points"
#: No pose: the usable points are collinear or coincide (e.g. a frame of zeros).
STATUS_DEGENERATE = "degenerate"
#: No pose: the frame's distances between points are not those of the reference
#: (more than :data:`SCALE_TOLERANCE` times larger or smaller), e.g. mixed units.
STATUS_SCALE = "scale mismatch"

#: Every status, best first.
STATUSES = (
    STATUS_OK,
    STATUS_FLOOR_HIT,
    STATUS_WILD,
    STATUS_NOT_CONVERGED,
    STATUS_TOO_FEW,
    STATUS_DEGENERATE,
    STATUS_SCALE,
)
#: Statuses of frames that got no pose (NaN rotation and translation).
FAILED_STATUSES = (STATUS_TOO_FEW, STATUS_DEGENERATE, STATUS_SCALE)
#: Statuses that need attention (``wcme stabilize --on-bad-frame fail`` stops on them).
BAD_STATUSES = (STATUS_WILD, STATUS_NOT_CONVERGED) + FAILED_STATUSES

#: How much larger or smaller a frame's point distances may be than the reference's
#: (median ratio over point pairs) before the frame is a "scale mismatch". A rigid
#: motion keeps every distance, and facial deformation changes them by a few per cent.
SCALE_TOLERANCE = 2.0

#: Default of ``wild_factor``: a sample whose median change of distance to the
#: other points exceeds this many reference sizes (RMS distance of the reference
#: points to their centroid) is dropped as a wild sample before the first fit.
WILD_FACTOR = 1.0

#: Anchor points the robust screen measures each point's distances to.
SCREEN_ANCHORS = 16


class BadFrameWarning(UserWarning):
    """Some frames got no pose (too few points, degenerate, scale mismatch) or had wild samples."""


#: The per-frame arrays every estimator fills (first axis: frames).
FIT_FIELDS = (
    "rotation",
    "translation",
    "weights",
    "rigid",
    "residuals",
    "iterations",
    "converged",
    "floor_hit",
)
#: Every per-frame array of a :class:`MotionEstimate`.
PER_FRAME_FIELDS = (*FIT_FIELDS, "missing", "status")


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
    options : dict
        The options it ran with.
    status : (F,) str array
        What happened to each frame, one of :data:`STATUSES` (``"ok"``,
        ``"floor hit"``, ``"wild samples dropped"``, ``"not converged"``,
        ``"too few points"``, ``"degenerate"``, ``"scale mismatch"``). Frames
        with a status in :data:`FAILED_STATUSES` have a NaN pose. When not
        given it is derived from ``converged`` and ``floor_hit``.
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
    options: dict = field(default_factory=dict)
    status: np.ndarray | None = None

    def __post_init__(self):
        if self.status is None:
            status = np.where(
                self.floor_hit, STATUS_FLOOR_HIT, np.where(self.converged, STATUS_OK, STATUS_NOT_CONVERGED)
            )
        else:
            status = np.asarray(self.status)
        object.__setattr__(self, "status", np.asarray(status, dtype=f"<U{_STATUS_WIDTH}"))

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


_STATUS_WIDTH = max(len(name) for name in STATUSES)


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
    kernel = _compiled_screen()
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


@functools.cache
def _compiled_screen():
    """:mod:`wcme._screen_kernel`, or None when numba does not import (the numpy path is used).

    numba is an optional dependency, so the module is imported here, on first
    use. Both paths give the same usable points and screen statuses.
    """
    try:
        from . import _screen_kernel
    except ImportError:
        return None
    return _screen_kernel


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


def _row_nanmedian(values) -> np.ndarray:
    """Median of each row of a 2-D array ignoring NaN (NaN for all-NaN rows); fast for full rows."""
    out = np.full(values.shape[0], np.nan)
    holes = np.isnan(values).any(axis=1)
    if (~holes).any():
        out[~holes] = np.median(values[~holes], axis=1)
    # rows with a value but holes; all-NaN rows (too few points) stay NaN without numpy's warning
    # (not silenced by warnings.catch_warnings, which is not thread-safe: the screen runs on threads)
    partial = holes & ~np.isnan(values).all(axis=1)
    if partial.any():
        out[partial] = np.nanmedian(values[partial], axis=1)
    return out


def reference_size(reference: ArrayLike, finite_reference: np.ndarray) -> float:
    """Size of a reference shape: RMS distance of its finite points to their centroid, metres.

    The unit-free stopping rule of :func:`wcme.estimate` and the wild-sample
    screen measure distances in this size. 0 when fewer than 2 points are finite.
    """
    points = np.asarray(reference, dtype=float)[finite_reference]
    if points.shape[0] < 2:
        return 0.0
    return float(np.sqrt(((points - points.mean(axis=0)) ** 2).sum(axis=1).mean()))


@dataclass
class ScreenResult:
    usable: np.ndarray  # (F, N) bool, after dropping wild samples
    wild: np.ndarray  # (F, N) bool, samples dropped as wild
    status: np.ndarray  # (F,) str: a failed status, STATUS_WILD, or "" (to be fitted)


#: The quick pass of :class:`FrameScreen` counts residuals this much larger, for round-off.
QUICK_PASS_MARGIN = 0.9
#: Frames with a coordinate this large skip the quick pass (its fit would overflow).
QUICK_PASS_BOUND = 1e100
#: The compiled screen shows a point set not collinear when its spread ratio is
#: at least this many times :data:`~wcme.rigid.DEGENERACY_RATIO` (far enough that
#: round-off cannot put :func:`wcme.rigid.spread_ratio` below the threshold); the
#: ratios of other sets are computed by :func:`wcme.rigid.spread_ratio`.
CLEARLY_SPREAD = 100.0


@dataclass
class ScreenMeasures:
    """What :class:`FrameScreen` measures of each frame of a chunk before screening it, ``(F,)`` arrays."""

    counts: np.ndarray  # usable points
    full: np.ndarray  # bool: the usable points are the finite reference points, and at least 3
    largest: np.ndarray  # largest residual of the all-points fit of a full frame; inf: no fit
    frame_spread: np.ndarray  # bool: the usable points are certainly not collinear (False: not known)
    reference_spread: np.ndarray  # bool: the same of the reference at the usable points (not full frames)


class FrameScreen:
    """Checks frames before any fit and gives each one that cannot be fitted its status.

    In order, for each frame:

    1. fewer than 3 usable points: ``"too few points"``;
    2. the median, over pairs of a point and an anchor (up to
       :data:`SCREEN_ANCHORS` reference points spread over the index range),
       of the ratio of their distance in the frame to that in the reference:
       near 0 (below :data:`~wcme.rigid.DEGENERACY_RATIO`) the points coincide
       (``"degenerate"``, e.g. a frame of zeros), outside ``[1/scale_tolerance,
       scale_tolerance]`` the frame is not the reference's shape at its scale
       (``"scale mismatch"``, e.g. millimetres against metres);
    3. the robust start: a usable point whose median change of distance to the
       anchors exceeds ``wild_factor`` times the reference's size
       (:func:`reference_size`) is a wild sample and is dropped (treated as
       missing). Distances are unchanged by any rigid motion, and a median
       over anchors is not moved by a few wild anchors, so a sample at 1e10 m
       cannot steer the all-points first fit of WCME;
    4. again fewer than 3 points, or usable points collinear in the reference
       or in the frame: ``"too few points"`` / ``"degenerate"``.

    Frames that pass get status ``""`` (or ``"wild samples dropped"``).
    """

    def __init__(
        self,
        reference,
        finite_reference,
        *,
        wild_factor: float = WILD_FACTOR,
        scale_tolerance: float = SCALE_TOLERANCE,
        minimum_points: int = 3,
    ):
        self.reference = np.where(finite_reference[:, None], reference, 0.0)
        self.finite_reference = finite_reference
        self.size = reference_size(reference, finite_reference)
        self.wild_factor = float(wild_factor)
        self.scale_tolerance = float(scale_tolerance)
        self.minimum_points = int(minimum_points)
        n_points = self.reference.shape[0]
        finite = np.flatnonzero(finite_reference)
        pick = (
            np.unique(
                np.linspace(0, max(finite.size - 1, 0), min(finite.size, SCREEN_ANCHORS)).round().astype(int)
            )
            if finite.size
            else np.zeros(0, int)
        )
        self.anchors = finite[pick]
        # reference distance of every point to every anchor, (N, A)
        self.reference_distance = np.linalg.norm(
            self.reference[:, None, :] - self.reference[self.anchors][None], axis=2
        )
        self.self_anchor = np.arange(n_points)[:, None] == self.anchors[None, :]
        # for the quick pass: the reference distances of the pairs the median of step 2 runs over
        # in a frame with every point usable (self pairs count as ratio 1; coinciding points not at all)
        used = self.reference_distance[finite_reference]
        self._self_pairs = int(self.self_anchor[finite_reference].sum())
        self._pair_distances = np.sort(used[used > 0])
        # the reference's spread ratio at the points of a full frame (the same for every full frame)
        self._full_ratio = _rigid.spread_ratio(self.reference, finite_reference[None].astype(float))[0]
        # for the compiled screen: the reference minus the centroid of its finite points, (3, N)
        centre = self.reference[finite_reference].mean(axis=0) if finite.size else np.zeros(3)
        self._centred_reference = np.ascontiguousarray(
            np.where(finite_reference[:, None], self.reference - centre, 0.0).T
        )

    def screen(self, frames, usable) -> ScreenResult:
        """Screen a chunk of frames, ``(F, N, 3)`` with their ``(F, N)`` usable mask."""
        n_frames, n_points = usable.shape
        usable = usable.copy()
        wild = np.zeros_like(usable)
        status = np.full(n_frames, "", dtype=f"<U{_STATUS_WIDTH}")
        measures = self._measure(frames, usable)
        counts = measures.counts.copy()
        status[counts < self.minimum_points] = STATUS_TOO_FEW
        n_anchors = self.anchors.size
        # the pairwise screen only where the quick pass cannot show that it would change nothing
        rest = np.flatnonzero(~self._quick_pass(frames, usable, measures) & (status == ""))
        step = max(1, 2_000_000 // max(1, n_points * n_anchors))
        for start in range(0, rest.size, step):
            part = rest[start : start + step]
            part_usable, part_wild, part_status = usable[part], wild[part], status[part]
            self._screen_part(frames[part], part_usable, part_wild, part_status)
            usable[part], wild[part], status[part] = part_usable, part_wild, part_status
        # only the pairwise screen drops points (wild samples)
        changed = np.zeros(n_frames, dtype=bool)
        changed[rest] = wild[rest].any(axis=1)
        counts[changed] = usable[changed].sum(axis=1)
        status[(status == "") & (counts < self.minimum_points)] = STATUS_TOO_FEW
        open_ = np.flatnonzero(status == "")
        if open_.size:
            status[open_[self._collinear(frames, usable, open_, measures, changed)]] = STATUS_DEGENERATE
        status[(status == "") & changed] = STATUS_WILD
        return ScreenResult(usable=usable, wild=wild, status=status)

    def _measure(self, frames, usable) -> ScreenMeasures:
        """The :class:`ScreenMeasures` of a chunk of frames, in one compiled pass when numba imports.

        With numba, :func:`wcme._screen_kernel.measure_frames` gives every
        field; without it, numpy gives the counts, ``full`` and the fits of
        the full frames (:func:`wcme.rigid.kabsch`), and no point set is shown
        not collinear (``frame_spread`` and ``reference_spread`` False), so
        :meth:`_collinear` computes every spread ratio it needs.
        """
        n_frames = len(frames)
        kernel = _compiled_screen()
        if kernel is not None:
            measures = ScreenMeasures(
                counts=np.empty(n_frames, dtype=np.int64),
                full=np.empty(n_frames, dtype=bool),
                largest=np.empty(n_frames),
                frame_spread=np.empty(n_frames, dtype=bool),
                reference_spread=np.empty(n_frames, dtype=bool),
            )
            # (a copy only of frames that are not contiguous float64: one compiled version)
            kernel.measure_frames(
                np.ascontiguousarray(frames, dtype=float),
                np.ascontiguousarray(usable, dtype=bool),
                np.ascontiguousarray(self.finite_reference, dtype=bool),
                self.reference,
                self._centred_reference,
                QUICK_PASS_BOUND,
                CLEARLY_SPREAD * _rigid.DEGENERACY_RATIO,
                measures.counts,
                measures.full,
                measures.largest,
                measures.frame_spread,
                measures.reference_spread,
            )
            return measures
        counts = usable.sum(axis=1)
        full = (usable == self.finite_reference[None]).all(axis=1) & (counts >= 3)
        largest = np.full(n_frames, np.inf)
        with np.errstate(all="ignore"):
            bounded = full & (
                np.abs(np.where(usable[..., None], frames, 0.0)).max(axis=(1, 2)) < QUICK_PASS_BOUND
            )
        candidates = np.flatnonzero(bounded)
        if candidates.size:
            finite = self.finite_reference
            reference = self.reference[finite]
            points = frames[candidates][:, finite]
            rotation, translation = _rigid.kabsch(reference, points, np.ones(points.shape[:2]))
            largest[candidates] = _rigid.residual_norms(reference, points, rotation, translation).max(axis=1)
        unknown = np.zeros(n_frames, dtype=bool)
        return ScreenMeasures(counts, full, largest, unknown, unknown.copy())

    def _quick_pass(self, frames, usable, measures: ScreenMeasures | None = None) -> np.ndarray:
        """Frames that steps 2 and 3 provably pass unchanged, ``(F,)`` bool, from one all-points fit.

        For a frame with every reference point usable, fit all points (the
        Kabsch fit of :func:`wcme.rigid.kabsch`) and take the largest residual
        ``r``. Any pair distance then
        differs from the reference's by at most ``2 r`` (triangle inequality),
        so no point's median change can exceed ``wild_factor`` times the size
        when ``2 r`` is below it, and the ratio of a pair whose reference
        distance is at least ``2 r / (1 - 1 / scale_tolerance)`` lies inside
        ``[1 / scale_tolerance, scale_tolerance]``; when more than half of the
        pairs are such, so is their median. A wild sample inflates ``r``, so
        its frame goes to the full pairwise screen. A margin of
        :data:`QUICK_PASS_MARGIN` covers round-off, including that between
        the two places ``r`` is computed: :meth:`_measure` (given as
        ``measures``, or computed here) fits the frames in
        :func:`wcme._screen_kernel.measure_frames` when numba imports, else
        with :func:`wcme.rigid.kabsch` and :func:`wcme.rigid.residual_norms`.
        The rule itself is applied here, in numpy, either way.
        """
        if measures is None:
            measures = self._measure(frames, usable)
        passed = np.zeros(len(frames), bool)
        candidates = np.flatnonzero(np.isfinite(measures.largest))
        if candidates.size == 0 or self._pair_distances.size == 0:
            return passed
        largest = measures.largest[candidates] / QUICK_PASS_MARGIN
        no_wild = 2.0 * largest <= self.wild_factor * self.size
        with np.errstate(divide="ignore"):
            threshold = 2.0 * largest / (1.0 - 1.0 / self.scale_tolerance)
        n_pairs = self._self_pairs + self._pair_distances.size
        safe = self._self_pairs + self._pair_distances.size - np.searchsorted(self._pair_distances, threshold)
        passed[candidates] = no_wild & (safe >= n_pairs // 2 + 1) & np.isfinite(largest)
        return passed

    def _collinear(self, frames, usable, open_, measures: ScreenMeasures, changed) -> np.ndarray:
        """Which frames ``open_`` have usable points collinear in the reference or the frame, bool.

        Collinear: a spread ratio (:func:`wcme.rigid.spread_ratio`) below
        :data:`~wcme.rigid.DEGENERACY_RATIO`. The reference's ratio at the
        points of a full frame is the one computed in ``__init__``; a point
        set that :meth:`_measure` showed not collinear (``frame_spread``,
        ``reference_spread``; only where the frame's usable points were not
        ``changed`` since) needs no ratio; every other ratio is computed here
        with :func:`wcme.rigid.spread_ratio`.
        """
        limit = _rigid.DEGENERACY_RATIO
        kept = ~changed[open_]
        full = measures.full[open_] & kept
        flat = np.zeros(open_.size, dtype=bool)
        # in the reference
        flat[full] = self._full_ratio < limit
        again = ~full & ~(kept & measures.reference_spread[open_])
        if again.any():
            flat[again] = _rigid.spread_ratio(self.reference, usable[open_[again]].astype(float)) < limit
        # in the frame
        again = ~(kept & measures.frame_spread[open_])
        if again.any():
            mask = usable[open_[again]]
            points = np.where(mask[..., None], frames[open_[again]], 0.0)
            flat[again] |= _rigid.spread_ratio(points, mask.astype(float)) < limit
        return flat

    def _screen_part(self, frames, usable, wild, status):
        anchors = self.anchors
        anchor_usable = usable[:, anchors]  # (F, A)
        # pairs of a usable point and a usable anchor; a point paired with itself counts as
        # unchanged (ratio 1, change 0), which keeps full frames on the fast median path
        pair = usable[:, :, None] & anchor_usable[:, None, :]
        points = np.where(usable[..., None], frames, 0.0)
        with np.errstate(invalid="ignore", over="ignore"):
            difference = points[:, :, None, :] - points[:, anchors][:, None]
            distance = np.sqrt(np.einsum("fnai,fnai->fna", difference, difference))
            positive = self.reference_distance > 0
            ratio = np.where(pair, distance / np.where(positive, self.reference_distance, 1.0)[None], np.nan)
            ratio[:, ~positive & self.self_anchor] = 1.0
            ratio[:, ~positive & ~self.self_anchor] = np.nan  # coinciding reference points
            ratio[~pair] = np.nan
            change = np.where(pair, np.abs(distance - self.reference_distance[None]), np.nan)
        scale = _row_nanmedian(ratio.reshape(len(frames), -1))
        typical = _row_nanmedian(change.reshape(-1, change.shape[2])).reshape(change.shape[:2])
        pending = status == ""
        degenerate = pending & (scale < _rigid.DEGENERACY_RATIO)
        mismatch = (
            pending & ~degenerate & ((scale > self.scale_tolerance) | (scale < 1.0 / self.scale_tolerance))
        )
        status[degenerate] = STATUS_DEGENERATE
        status[mismatch] = STATUS_SCALE
        limit = self.wild_factor * self.size
        dropped = (status == "")[:, None] & usable & (typical > limit)
        wild |= dropped
        usable &= ~dropped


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
