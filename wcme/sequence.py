"""Beyond the paper: WCME that decides which points are rigid from the whole sequence.

Per-frame WCME (:func:`wcme.estimate`, the paper's section 2.1) judges each
point by one frame's residual against twice that frame's mean residual. A
point displaced by only a few noise levels looks like noise there and stays
rigid, and the band of such points biases the fit (on the default synthetic
test rot x is about 3× the truly-rigid fit's error). Over a sequence the two
differ: a point that deforms has a residual that follows the deformation in
time and across neighbouring points, while noise is independent from frame
to frame and from point to point.

:func:`estimate_sequence` uses this in three steps, built on the public
estimators and without changing them:

1. **First pass**: per-frame WCME on the raw frames (:func:`wcme.estimate`).
2. **Denoise the compensated sequence**: each frame is mapped into the
   reference pose with the first-pass motion; the displacement of every point
   from the reference, minus its constant part over the sequence (the
   reference's own noise, ``offset``), is a ``(F, 3N)`` matrix. Deformation is
   of low rank (a few basis shapes times their time courses, the paper's
   Fig. 7) and so is the first pass's pose error (six rigid-motion patterns);
   white noise is spread over all singular values. A truncated SVD keeps the
   ``rank`` strongest components, by default those above the hard threshold
   of Gavish and Donoho ("The optimal hard threshold for singular values is
   4/√3", IEEE Trans. Inf. Theory 60, 2014) for noise of unknown level,
   ``ω(β) · median singular value``. What remains is the deformation plus the
   first pass's pose error, with the noise reduced by about
   ``√(k/F + k/3N)``.
3. **Select and refit**: per-frame WCME on the denoised sequence (the
   reference plus the constant offsets, and each denoised frame) classes
   the points rigid again; with the noise mostly gone it drops points that
   deform by a fraction of the noise level, and the pose-error pattern,
   being a rigid motion, is what that fit removes. Its rigid sets (at least
   ``min_rigid`` non-collinear points per frame, WCME's floor) are the
   candidates, and the final motion is fitted to the *raw* frames on them
   (``final_fit``: by default least squares trimmed of the chosen points
   whose residual is beyond what noise gives; or plain least squares; or
   WCME restricted to them).
   ``passes > 1`` repeats steps 2-3 from the refined motion. Last,
   optionally (``smooth_frames``), each point's weight is averaged over a
   few neighbouring frames and the motion refitted: a hysteresis in time,
   so that points entering or leaving the set move the pose gradually (on
   real markers, switching points are what makes per-frame WCME's head
   track jitter).

Why this and not the alternatives tried while building it (the notebook
``beyond_sequence`` shows the prior and the other final fits): a per-point
prior (keep points classed rigid in most frames of the first pass)
removes the worst points but keeps the weakly deforming band, since the
first pass cannot see it either; thresholding the
denoised displacement directly (or a moving average of it) settles on a
wrong but self-consistent set, because the first pass's pose error makes
rigid points far from the rotation axis look displaced while the band,
which caused that error, looks still. Re-running WCME on the denoised
frames separates the two: a pose error is a rigid motion, deformation is
not. The final least-squares fit on raw data is the oracle's estimator on
the chosen set; WCME's re-weighting inside the set would drop points for
their noise alone; plain least squares is ruined by the few deforming
points the low-rank model misses (on the generated talking face it is
worse than per-frame WCME), hence the trim at the 99.9 % quantile of the
noise.

Where it falls short (measured in ``beyond_sequence``): the smoothing
window is counted in frames, and on sequences whose deformation bursts
last only a few frames it blurs them; with short sequences the low-rank
denoising has few frames to work with.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
from numpy.typing import ArrayLike
from scipy.ndimage import uniform_filter1d

from . import motion as _motion
from . import rigid as _rigid
from .estimator import (
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_TOL,
    ConvergenceWarning,
    estimate,
    final_status,
    mark_failed,
    warn_bad_frames,
)
from .motion import (
    PER_FRAME_FIELDS,
    BadFrameWarning,
    MotionEstimate,
    as_frames,
    check_reference,
    residual_resolution,
    resolve_count,
)

#: How the constant part of each point's displacement is taken out (see :func:`estimate_sequence`).
OFFSETS = ("median", "mean", "none")

#: How the final motion is fitted on the chosen points.
FINAL_FITS = ("trimmed", "least_squares", "wcme")

#: Ratio of the 99.9 % quantile of a Maxwell distribution (the length of a 3-D Gaussian
#: vector) to its median: residuals beyond this many times the median of the chosen
#: points' residuals are not noise (see ``final_fit="trimmed"``).
MAXWELL_Q999_OVER_MEDIAN = 4.0331 / 1.5382


def gavish_donoho_rank(singular_values: ArrayLike, shape: tuple[int, int]) -> int:
    """Number of singular values above the Gavish-Donoho hard threshold for unknown noise.

    The threshold is ``ω(β) · median(singular_values)`` with ``β`` the aspect
    ratio ``min(shape) / max(shape)`` and the approximation
    ``ω(β) ≈ 0.56 β³ - 0.95 β² + 1.82 β + 1.43`` of the paper cited in the
    module notes (optimal in mean squared error for white noise).

    Parameters
    ----------
    singular_values : (K,) array, in any order
    shape : pair of int
        Shape of the matrix the singular values come from.

    Returns
    -------
    int, between 0 and K.
    """
    values = np.asarray(singular_values, dtype=float)
    beta = min(shape) / max(shape)
    omega = 0.56 * beta**3 - 0.95 * beta**2 + 1.82 * beta + 1.43
    return int(np.count_nonzero(values > omega * np.median(values)))


def denoise_displacements(
    displacement: np.ndarray, missing: np.ndarray, *, rank: int | str = "auto", offset: str = "median"
) -> tuple[np.ndarray, np.ndarray, int]:
    """Low-rank part of each point's displacement from the reference over a sequence.

    Parameters
    ----------
    displacement : (F, N, 3) array, metres
        Compensated frames minus the reference (any value where ``missing``).
    missing : (F, N) bool array
    rank : "auto" or int
        Components kept: ``"auto"`` by :func:`gavish_donoho_rank`, or a count
        (at least 1, at most ``min(F, 3N)``).
    offset : {"median", "mean", "none"}
        The constant part of each point's displacement over the frames that
        is removed first (its median or mean over the frames where it is
        present), and returned separately.

    Returns
    -------
    low_rank : (F, N, 3) array, metres
        The denoised, time-varying displacement (0 where ``missing``).
    constant : (N, 3) array, metres
    kept : int
        Number of components kept.
    """
    displacement = np.where(missing[..., None], np.nan, displacement)
    n_frames, n_points = missing.shape
    if offset == "median":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a point missing in every frame
            constant = np.nanmedian(displacement, axis=0)
    elif offset == "mean":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            constant = np.nanmean(displacement, axis=0)
    else:
        constant = np.zeros((n_points, 3))
    constant = np.nan_to_num(constant)
    # missing entries enter the SVD as zero displacement (no evidence either way)
    matrix = np.nan_to_num(displacement - constant).reshape(n_frames, 3 * n_points)
    # The SVD through the smaller Gram matrix (eigenvalues = squared singular values):
    # the kept components are the strong ones, where squaring loses nothing that matters.
    wide = matrix.shape[0] <= matrix.shape[1]
    gram = matrix @ matrix.T if wide else matrix.T @ matrix
    eigenvalues, vectors = np.linalg.eigh(gram)
    order = np.argsort(eigenvalues)[::-1]
    singular = np.sqrt(np.clip(eigenvalues[order], 0.0, None))
    vectors = vectors[:, order]
    kept = gavish_donoho_rank(singular, matrix.shape) if rank == "auto" else int(rank)
    kept = min(kept, singular.size)
    basis = vectors[:, :kept]
    # projection onto the kept singular vectors of the smaller side
    projected = basis @ (basis.T @ matrix) if wide else (matrix @ basis) @ basis.T
    low_rank = projected.reshape(n_frames, n_points, 3)
    low_rank[missing] = 0.0
    return low_rank, constant, kept


def _check_options(rank, offset, final_fit, passes):
    if not (
        rank == "auto" or (isinstance(rank, (int, np.integer)) and not isinstance(rank, bool) and rank >= 1)
    ):
        raise ValueError(
            f"rank={rank!r} must be 'auto' (Gavish-Donoho threshold) or a whole number of components >= 1"
        )
    if offset not in OFFSETS:
        raise ValueError(f"offset={offset!r} is not known; use one of {OFFSETS}")
    if final_fit not in FINAL_FITS:
        raise ValueError(f"final_fit={final_fit!r} is not known; use one of {FINAL_FITS}")
    if isinstance(passes, bool) or not isinstance(passes, (int, np.integer)) or passes < 1:
        raise ValueError(f"passes={passes!r} must be a whole number >= 1")


def estimate_sequence(
    reference,
    frames,
    *,
    rank="auto",
    offset: str = "median",
    final_fit: str = "trimmed",
    trim_factor: float = MAXWELL_Q999_OVER_MEDIAN,
    trim_iterations: int = 10,
    passes: int = 1,
    smooth_frames: int = 5,
    power: float = 2.0,
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    min_rigid: int | float = 0.1,
    workers: int | None = None,
    acceleration: str = "none",
) -> MotionEstimate:
    """Rigid motion of every frame, with the rigid points chosen from the whole sequence.

    See the module notes for the method and why it was chosen: first-pass
    WCME, low-rank denoising of the compensated displacements, WCME on the
    denoised sequence to choose the rigid points, and a final fit on the raw
    frames on those points.

    Parameters
    ----------
    reference : (N, 3) array, metres
        The reference shape (the paper uses the first frame).
    frames : (F, N, 3) array or a single (N, 3) frame, metres
        Points in the same order as ``reference``; NaN marks a missing point.
        Never modified.
    rank : "auto" or int
        Components of the denoising SVD (:func:`denoise_displacements`).
        ``"auto"`` (default): the Gavish-Donoho hard threshold, which needs
        no noise level and no tuning. With a single frame nothing can be
        learnt from time, and the result is the first pass's.
    offset : {"median", "mean", "none"}
        The constant part of each point's displacement removed before
        denoising (mostly the reference's own noise, which is the same in
        every frame). Default the median over the frames, which ignores
        deformation present in fewer than half of them.
    final_fit : {"trimmed", "least_squares", "wcme"}
        The final fit on the raw frames. ``"least_squares"``: on the chosen
        points (the oracle's estimator on the chosen set). ``"trimmed"``
        (default): the same, then chosen points whose residual exceeds
        ``trim_factor`` times the median residual of the chosen points are
        dropped and the fit repeated, until nothing changes (at most
        ``trim_iterations`` times, never below the floor): it removes the
        few deforming points the low-rank model missed, and only those,
        since noise alone exceeds the limit in 0.1 % of the points.
        ``"wcme"``: :func:`wcme.estimate` with every other point treated as
        missing (its weights drop points for their noise too).
    trim_factor : float
        Residual limit of ``final_fit="trimmed"`` over the median residual of
        the chosen points. Default 2.62: the 99.9 % quantile of a Maxwell
        distribution (the length of a 3-D Gaussian noise vector) over its
        median.
    trim_iterations : int
        Most refits of ``final_fit="trimmed"`` (default 10).
    passes : int
        Times steps 2-3 run, each from the last motion (default 1, chosen in
        the notebook ``beyond_sequence`` by a stated rule on the default
        synthetic test).
    smooth_frames : int
        Hysteresis in time: with more than 1, each point's final weight is
        averaged over this many neighbouring frames (centred) and the motion
        refitted with those weights, so a point that drops in and out of the
        chosen set moves the pose gradually instead of by a jump; 1 turns it
        off. Default 5, chosen with ``passes`` by the rule of the notebook
        ``beyond_sequence`` (lowest worst ratio to the oracle on the tuning
        seeds of the default synthetic test).
    power, tol, max_iterations, min_rigid, workers, acceleration
        Passed to every :func:`wcme.estimate` call (see there, same
        defaults); ``min_rigid`` is also the floor of the chosen set in every
        frame.

    Returns
    -------
    MotionEstimate
        ``method="wcme_sequence"``: ``rigid`` holds the chosen points (the
        final fit's, for ``final_fit="wcme"``), ``weights`` the final fit's
        weights; ``iterations`` counts the WCME iterations of all passes per
        frame, ``converged`` is False where any of them reached the cap,
        ``floor_hit`` marks frames where the choice of points stopped at the
        floor. ``status`` follows :func:`wcme.estimate`: frames the first
        pass's screen cannot fit (too few points, degenerate, scale
        mismatch) keep that status and a NaN pose and take no part in the
        rest (the denoising works on the other frames); the others are
        ``"ok"``, ``"floor hit"``, ``"not converged"`` (in any pass) or
        ``"wild samples dropped"`` (by the first pass's screen). Frames
        without a pose or with wild samples are announced by one
        :class:`wcme.motion.BadFrameWarning`.

    Raises
    ------
    ValueError
        The errors of :func:`wcme.estimate` for the same bad input or option
        (checked by the first pass, before anything else is done), or a bad
        option of this function. Bad frames are not an error.
    """
    _check_options(rank, offset, final_fit, passes)
    if not (np.isfinite(trim_factor) and trim_factor > 1):
        raise ValueError(
            f"trim_factor={trim_factor!r} must be a finite ratio > 1 (residual limit "
            "over the median residual of the chosen points)"
        )
    if isinstance(smooth_frames, bool) or int(smooth_frames) != smooth_frames or smooth_frames < 1:
        raise ValueError(
            f"smooth_frames={smooth_frames!r} must be a whole number of frames >= 1 (1: no smoothing)"
        )
    if isinstance(trim_iterations, bool) or int(trim_iterations) != trim_iterations or trim_iterations < 1:
        raise ValueError(f"trim_iterations={trim_iterations!r} must be a whole number >= 1")
    estimate_options = dict(
        power=power,
        tol=tol,
        max_iterations=max_iterations,
        min_rigid=min_rigid,
        workers=workers,
        acceleration=acceleration,
    )
    with warnings.catch_warnings():
        # frames that reach the cap, or have no pose, are counted and warned about once, below
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.simplefilter("ignore", BadFrameWarning)
        first = estimate(reference, frames, **estimate_options)
    reference, finite_reference, scale = check_reference(reference)
    frames = as_frames(frames, reference.shape[0])  # a read-only view: never written to
    failed = first.failed
    first_status, first_missing = first.status, first.missing
    good = np.flatnonzero(~failed)
    if failed.any():  # the sequence method runs on the frames that got a pose
        frames = frames[good]
        first = _frames_of(first, good)
    if good.size:
        result = _from_first_pass(
            reference,
            finite_reference,
            frames,
            first,
            rank,
            offset,
            final_fit,
            trim_factor,
            trim_iterations,
            passes,
            smooth_frames,
            estimate_options,
            min_rigid,
            residual_resolution(scale),
        )
    else:  # no frame got a pose: nothing to learn from the sequence
        result = first
    if failed.any() and good.size:
        result = _scattered(result, good, failed.size)
    # the screen's verdicts stay (no pose; wild samples dropped), the rest follows from the passes
    screened = np.where(failed | (first_status == _motion.STATUS_WILD), first_status, "")
    status = final_status(screened, result.converged, result.floor_hit)
    if not result.converged[~failed].all():
        unsettled = np.flatnonzero(~result.converged & ~failed)
        warnings.warn(
            f"{unsettled.size} of {failed.size} frames reached max_iterations={max_iterations} in "
            f"at least one WCME pass (first: frame {int(unsettled[0])}); raise max_iterations or "
            "tol",
            ConvergenceWarning,
            stacklevel=2,
        )
    warn_bad_frames(status, stacklevel=2)
    mark_failed(result, failed)
    return dataclasses.replace(result, missing=first_missing, method="wcme_sequence", status=status)


def _from_first_pass(
    reference,
    finite_reference,
    frames,
    first,
    rank,
    offset,
    final_fit,
    trim_factor,
    trim_iterations,
    passes,
    smooth_frames,
    estimate_options,
    min_rigid,
    resolution,
):
    """Steps 2-3 (and the smoothing) on frames that all got a pose in the first pass ``first``."""
    power, tol, max_iterations = (estimate_options[name] for name in ("power", "tol", "max_iterations"))
    missing = first.missing
    n_frames = frames.shape[0]
    iterations = first.iterations.copy()
    converged = first.converged.copy()
    motion = first
    chosen = first.rigid
    floor_hit = first.floor_hit.copy()
    kept = []
    if n_frames > 1:
        reference_filled = np.where(finite_reference[:, None], reference, 0.0)
        for _ in range(int(passes)):
            compensated = _rigid.apply(motion.rotation, motion.translation, frames)
            low_rank, constant, components = denoise_displacements(
                compensated - reference_filled, missing, rank=rank, offset=offset
            )
            kept.append(components)
            denoised_reference = np.where(finite_reference[:, None], reference + constant, np.nan)
            denoised = denoised_reference[None] + low_rank
            denoised[missing] = np.nan
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                warnings.simplefilter("ignore", BadFrameWarning)
                selection = estimate(denoised_reference, denoised, **estimate_options)
            chosen, floor_hit = selection.rigid, selection.floor_hit
            iterations += selection.iterations
            converged &= selection.converged
            floor = resolve_count(min_rigid, (~missing).sum(axis=1), "min_rigid")
            motion = _final_fit(
                reference,
                frames,
                chosen,
                missing,
                final_fit,
                estimate_options,
                floor,
                trim_factor,
                trim_iterations,
                resolution,
            )
            if final_fit == "wcme":
                iterations += motion.iterations
                converged &= motion.converged
        if int(smooth_frames) > 1:
            motion = _smoothed_fit(reference, frames, motion, missing, int(smooth_frames))
    residuals = _rigid.residual_norms(reference, frames, motion.rotation, motion.translation)
    residuals[missing] = np.nan
    return MotionEstimate(
        rotation=motion.rotation,
        translation=motion.translation,
        weights=motion.weights,
        rigid=motion.rigid,
        residuals=residuals,
        iterations=iterations,
        converged=converged,
        floor_hit=floor_hit,
        missing=missing,
        method="wcme_sequence",
        options=dict(
            rank=rank,
            offset=offset,
            final_fit=final_fit,
            trim_factor=trim_factor,
            trim_iterations=trim_iterations,
            passes=passes,
            smooth_frames=smooth_frames,
            power=power,
            tol=tol,
            max_iterations=max_iterations,
            min_rigid=min_rigid,
            acceleration=estimate_options["acceleration"],
            components_kept=kept,
        ),
    )


def _frames_of(result: MotionEstimate, frames) -> MotionEstimate:
    """The estimate of the given frame indices only."""
    fields = {name: getattr(result, name)[frames] for name in PER_FRAME_FIELDS}
    return MotionEstimate(method=result.method, options=result.options, **fields)


def _scattered(result: MotionEstimate, frames, n_frames: int) -> MotionEstimate:
    """``result`` of the given frame indices placed into ``n_frames`` frames (the rest empty)."""
    fields = {}
    for name in PER_FRAME_FIELDS:
        value = getattr(result, name)
        full = np.zeros((n_frames,) + value.shape[1:], dtype=value.dtype)
        full[frames] = value
        fields[name] = full
    return MotionEstimate(method=result.method, options=result.options, **fields)


def _smoothed_fit(reference, frames, motion, missing, window):
    """Least squares with each point's final weights averaged over ``window`` frames."""
    weights = uniform_filter1d(motion.weights, size=window, axis=0, mode="nearest")
    weights[missing] = 0.0
    weights[weights < 1e-12] = 0.0
    rotation, translation = _rigid.kabsch(reference, frames, weights)
    return MotionEstimate(
        rotation=rotation,
        translation=translation,
        weights=weights,
        rigid=motion.rigid,
        residuals=motion.residuals,
        iterations=motion.iterations,
        converged=motion.converged,
        floor_hit=motion.floor_hit,
        missing=missing,
        method=motion.method,
    )


def _final_fit(
    reference,
    frames,
    chosen,
    missing,
    final_fit,
    estimate_options,
    floor,
    trim_factor,
    trim_iterations,
    resolution=0.0,
):
    """The motion fitted to the raw frames on the chosen points only.

    The trim compares residuals raised to ``resolution``
    (:func:`wcme.motion.residual_resolution`): a frame that the chosen points
    fit exactly (the reference frame itself) keeps them all, instead of a
    subset picked by round-off.
    """
    chosen = chosen & ~missing
    if final_fit in ("least_squares", "trimmed"):
        weights = chosen.astype(float)
        rotation, translation = _rigid.kabsch(reference, frames, weights)
        for _ in range(int(trim_iterations) if final_fit == "trimmed" else 0):
            distances = _rigid.residual_norms(reference, frames, rotation, translation)
            distances = np.maximum(distances, resolution)
            residuals = np.where(chosen, distances, np.nan)
            limit = trim_factor * np.nanmedian(residuals, axis=1)
            keep = chosen & (residuals <= limit[:, None])
            # the floor: never fewer than the floor (or collinear points); else keep the last set
            ok = (keep.sum(axis=1) >= np.minimum(floor, chosen.sum(axis=1))) & (
                _rigid.spread_ratio(np.nan_to_num(reference), keep.astype(float)) >= _rigid.DEGENERACY_RATIO
            )
            keep[~ok] = chosen[~ok]
            if (keep == chosen).all():
                break
            chosen = keep
            weights = chosen.astype(float)
            rotation, translation = _rigid.kabsch(reference, frames, weights)
        return MotionEstimate(
            rotation=rotation,
            translation=translation,
            weights=weights,
            rigid=chosen,
            residuals=np.empty(0),
            iterations=np.zeros(len(chosen), int),
            converged=np.ones(len(chosen), bool),
            floor_hit=np.zeros(len(chosen), bool),
            missing=missing,
            method="least_squares",
        )
    restricted = np.where(chosen[..., None], frames, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return estimate(reference, restricted, **estimate_options)
