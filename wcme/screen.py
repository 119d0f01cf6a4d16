"""The frame screen: which frames can be fitted, and which samples are wild, before any fit.

:class:`FrameScreen` gives every frame that cannot be fitted its status (too
few points, degenerate, scale mismatch) and drops wild samples (the robust
start of :func:`wcme.estimate`); :func:`reference_size` is the size its
rules and the stopping rule of the weight loop measure distances in. Its
compiled parts are in :mod:`wcme._screen_kernel`, used when numba imports.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from . import rigid as _rigid
from .options import SCALE_TOLERANCE, WILD_FACTOR
from .status import STATUS_DEGENERATE, STATUS_SCALE, STATUS_TOO_FEW, STATUS_WIDTH, STATUS_WILD

#: Anchor points the robust screen measures each point's distances to.
SCREEN_ANCHORS = 16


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
        status = np.full(n_frames, "", dtype=f"<U{STATUS_WIDTH}")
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
