"""What a user would otherwise pick instead of WCME, with the same result type.

* :func:`fit_all_points` - ordinary least squares on every point;
* :func:`fit_points` - least squares on a predefined point set (indices or a
  mask), e.g. forehead or skull markers;
* :func:`fit_oracle` - least squares on the truly rigid points (only known for
  synthetic data): the best a point selection can do;
* :func:`fit_irls` - iteratively re-weighted least squares with Huber or
  Tukey-biweight weights on the residual distances and a robust scale;
* :func:`fit_ransac` - RANSAC over minimal 3-point sets, then least squares on
  the inliers of the best set;
* :func:`fit_lts` - least trimmed squares by concentration steps.

All are closed-form (Kabsch) fits, vectorised over frames, and return a
:class:`~wcme.motion.MotionEstimate` with
``reference ≈ frames[f] @ rotation[f].T + translation[f]``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from . import rigid as _rigid
from .motion import (
    STATUS_DEGENERATE,
    STATUS_OK,
    STATUS_TOO_FEW,
    MotionEstimate,
    as_frames,
    as_generator,
    check_reference,
    nan_where_missing,
    prepare_inputs,
    usable_points,
)

#: Consistency factor of the median absolute deviation for a normal distribution.
MAD_FACTOR = 1.4826


def fit_result(
    method: str,
    reference: np.ndarray,
    frames: np.ndarray,
    usable: np.ndarray,
    rotation: np.ndarray,
    translation: np.ndarray,
    weights: np.ndarray,
    *,
    iterations: np.ndarray | None = None,
    converged: np.ndarray | None = None,
    options: dict | None = None,
) -> MotionEstimate:
    """The :class:`~wcme.motion.MotionEstimate` of a fixed-weight fit, its residuals computed here.

    Parameters
    ----------
    method : str
        The estimate's ``method`` name.
    reference : (N, 3) array, metres
    frames : (F, N, 3) array, metres
    usable : (F, N) bool array
        Points present in both frame and reference; the others are ``missing``
        and get a NaN residual.
    rotation : (F, 3, 3) array
    translation : (F, 3) array, metres
        The fit, ``reference ≈ frames[f] @ rotation[f].T + translation[f]``.
    weights : (F, N) array
        The weights of the fit; ``rigid`` marks the positive ones.
    iterations : (F,) int array, optional
        Default 0 (a closed-form fit).
    converged : (F,) bool array, optional
        Default all True.
    options : dict, optional
        The estimator's options, kept in the result.

    Returns
    -------
    MotionEstimate
        Never at the floor (``floor_hit`` all False).
    """
    n_frames = frames.shape[0]
    residuals = _rigid.residual_norms(reference, frames, rotation, translation)
    missing = ~usable
    return MotionEstimate(
        rotation=rotation,
        translation=translation,
        weights=weights,
        rigid=weights > 0,
        residuals=nan_where_missing(residuals, missing),
        iterations=np.zeros(n_frames, int) if iterations is None else iterations,
        converged=np.ones(n_frames, bool) if converged is None else converged,
        floor_hit=np.zeros(n_frames, bool),
        missing=missing,
        method=method,
        options=options or {},
    )


def weighted_fit(
    method: str,
    reference: np.ndarray,
    frames: np.ndarray,
    usable: np.ndarray,
    weights: np.ndarray,
    **result_options,
) -> MotionEstimate:
    """The closed-form (Kabsch) fit with fixed ``weights`` (F, N), as a :func:`fit_result`.

    ``result_options`` (``iterations``, ``converged``, ``options``) are passed
    to :func:`fit_result`; the other parameters are as there.
    """
    rotation, translation = _rigid.kabsch(reference, frames, weights)
    return fit_result(method, reference, frames, usable, rotation, translation, weights, **result_options)


def fit_all_points(reference: ArrayLike, frames: ArrayLike) -> MotionEstimate:
    """Least-squares rigid fit on every usable point (weight 1 each).

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array or (N, 3), metres; NaN marks a missing point
    """
    inputs = prepare_inputs(reference, frames)
    weights = inputs.usable.astype(float)
    return weighted_fit("all_points", inputs.reference, inputs.frames, inputs.usable, weights)


def point_mask(points: ArrayLike, n_frames: int, n_points: int) -> np.ndarray:
    """Turn indices, an (N,) mask or an (F, N) mask into an (F, N) bool mask."""
    points = np.asarray(points)
    if points.dtype == bool:
        if points.shape == (n_points,):
            return np.broadcast_to(points, (n_frames, n_points)).copy()
        if points.shape == (n_frames, n_points):
            return points.copy()
        raise ValueError(
            f"point mask of shape {points.shape} fits neither (N,) = ({n_points},) nor "
            f"(F, N) = ({n_frames}, {n_points})"
        )
    if points.ndim != 1 or not np.issubdtype(points.dtype, np.integer):
        raise ValueError(
            "points must be a list of point indices or a boolean mask; got an array of "
            f"dtype {points.dtype} and shape {points.shape}"
        )
    if points.size and (points.min() < -n_points or points.max() >= n_points):
        raise ValueError(f"point indices must lie in [0, {n_points}); got {points.min()}..{points.max()}")
    mask = np.zeros(n_points, bool)
    mask[points] = True
    return np.broadcast_to(mask, (n_frames, n_points)).copy()


def fit_points(
    reference: ArrayLike,
    frames: ArrayLike,
    points: ArrayLike,
    *,
    method: str = "predefined",
    on_bad_frame: str = "raise",
) -> MotionEstimate:
    """Least-squares rigid fit on a predefined point set.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array or (N, 3), metres
    points : int indices, (N,) bool mask or (F, N) bool mask
        The points to fit on (missing ones are skipped frame by frame).
    method : str
        Name recorded in the result.
    on_bad_frame : {"raise", "status"}
        What a frame with fewer than 3 usable (or only collinear) points of
        the set does: raise, or get status ``"too few points"`` /
        ``"degenerate"`` and a NaN pose (as in :func:`wcme.estimate`).

    Raises
    ------
    ValueError
        With ``on_bad_frame="raise"``, when a frame has fewer than 3 usable,
        non-collinear points in the set.
    """
    if on_bad_frame not in ("raise", "status"):
        raise ValueError(f"on_bad_frame={on_bad_frame!r} must be 'raise' or 'status'")
    if on_bad_frame == "raise":
        inputs = prepare_inputs(reference, frames)
        reference, frames, usable = inputs.reference, inputs.frames, inputs.usable
    else:
        reference, finite_reference, _ = check_reference(reference)
        frames = np.array(as_frames(frames, reference.shape[0]), dtype=float, copy=True)
        usable = usable_points(frames, finite_reference)
        frames[~usable] = np.nan
    n_frames, n_points = usable.shape
    chosen = point_mask(points, n_frames, n_points) & usable
    counts = chosen.sum(axis=1)
    ratio = _rigid.spread_ratio(np.nan_to_num(reference), chosen.astype(float))
    bad = (counts < 3) | (ratio < _rigid.DEGENERACY_RATIO)
    if bad.any() and on_bad_frame == "raise":
        f = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"frame {f}: the point set has {int(counts[f])} usable points"
            + (" (collinear)" if counts[f] >= 3 else "")
            + "; a rigid fit needs at least 3 non-collinear ones, so choose more points"
        )
    weights = chosen.astype(float)
    weights[bad] = 0.0
    good = ~bad
    rotation = np.full((n_frames, 3, 3), np.nan)
    translation = np.full((n_frames, 3), np.nan)
    if good.any():
        rotation[good], translation[good] = _rigid.kabsch(reference, frames[good], weights[good])
    status = np.where(counts < 3, STATUS_TOO_FEW, np.where(bad, STATUS_DEGENERATE, STATUS_OK))
    result = fit_result(
        method, reference, frames, usable, rotation, translation, weights, converged=good.copy()
    )
    if not bad.any():
        return result
    return dataclasses.replace(result, status=status)


def fit_oracle(reference: ArrayLike, frames: ArrayLike, rigid_mask: ArrayLike) -> MotionEstimate:
    """Least squares on the truly rigid points (synthetic data only), see :func:`fit_points`."""
    return fit_points(reference, frames, rigid_mask, method="oracle")


def robust_scale(residuals: np.ndarray, usable: np.ndarray) -> np.ndarray:
    """Robust scale of residual distances per frame: ``1.4826 · median(e)``, ``(F,)``.

    The median is taken over usable points; treating each distance as an
    absolute residual makes this the median absolute deviation about zero.
    """
    usable = np.asarray(usable, dtype=bool)
    if usable.all():
        return MAD_FACTOR * np.median(residuals, axis=1)
    # the same as np.nanmedian over the usable points, without its slow row loop
    masked = np.where(usable, residuals, np.inf)[:, None, :]
    return MAD_FACTOR * _row_medians(masked, usable.sum(axis=1))[:, 0]


def _huber(u, c):
    return np.where(u <= c, 1.0, c / np.maximum(u, c))


def _tukey(u, c):
    return np.where(u < c, (1.0 - (u / c) ** 2) ** 2, 0.0)


LOSSES = {"huber": (_huber, 1.345), "tukey": (_tukey, 4.685)}


def fit_irls(
    reference: ArrayLike,
    frames: ArrayLike,
    *,
    loss: str = "huber",
    tuning: float | None = None,
    tol: float = 1e-9,
    max_iterations: int = 50,
) -> MotionEstimate:
    """Iteratively re-weighted least squares with a robust loss on residual distances.

    Starts from the all-points fit. Each iteration scales the residual
    distances by :func:`robust_scale` and re-weights with the loss's weight
    function, until no residual moves by more than ``tol``.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array or (N, 3), metres
    loss : {"huber", "tukey"}
        Huber: ``w = min(1, c/u)``; Tukey biweight: ``w = (1 - (u/c)²)²`` for
        ``u < c``, else 0; with ``u = e / scale``.
    tuning : float, optional
        The constant ``c``; defaults 1.345 (Huber) and 4.685 (Tukey), the
        usual 95 %-efficiency constants.
    tol : float, metres
    max_iterations : int
    """
    if loss not in LOSSES:
        raise ValueError(f"loss={loss!r} is not known; use one of {tuple(LOSSES)}")
    weight_function, default_c = LOSSES[loss]
    c = default_c if tuning is None else float(tuning)
    if not c > 0:
        raise ValueError(f"tuning={tuning!r} must be positive")
    inputs = prepare_inputs(reference, frames)
    reference, frames, usable = inputs.reference, inputs.frames, inputs.usable
    n_frames = usable.shape[0]
    weights = usable.astype(float)
    rotation, translation = _rigid.kabsch(reference, frames, weights)
    residuals = np.where(usable, _rigid.residual_norms(reference, frames, rotation, translation), 0.0)
    iterations = np.zeros(n_frames, int)
    converged = np.zeros(n_frames, bool)
    resolution = 64 * np.finfo(float).eps * inputs.scale
    active = np.arange(n_frames)
    for _ in range(int(max_iterations)):
        if active.size == 0:
            break
        scale = np.maximum(robust_scale(residuals[active], usable[active]), resolution)
        new_weights = np.where(usable[active], weight_function(residuals[active] / scale[:, None], c), 0.0)
        bad = ((new_weights > 0).sum(axis=1) < 3) | (
            _rigid.spread_ratio(reference, new_weights) < _rigid.DEGENERACY_RATIO
        )
        converged[active[bad]] = True
        active, new_weights = active[~bad], new_weights[~bad]
        if active.size == 0:
            break
        new_rotation, new_translation = _rigid.kabsch(reference, frames[active], new_weights)
        new_residuals = np.where(
            usable[active],
            _rigid.residual_norms(reference, frames[active], new_rotation, new_translation),
            0.0,
        )
        change = np.abs(new_residuals - residuals[active]).max(axis=1)
        rotation[active], translation[active] = new_rotation, new_translation
        residuals[active], weights[active] = new_residuals, new_weights
        iterations[active] += 1
        settled = change <= tol
        converged[active[settled]] = True
        active = active[~settled]
    return fit_result(
        f"irls_{loss}",
        reference,
        frames,
        usable,
        rotation,
        translation,
        weights,
        iterations=iterations,
        converged=converged,
        options=dict(loss=loss, tuning=c, tol=tol, max_iterations=max_iterations),
    )


def _random_subsets(rng, usable, n_sets, size):
    """Indices (F, S, size) of random distinct usable points per frame and set."""
    keys = rng.random((usable.shape[0], n_sets, usable.shape[1]))
    if not usable.all():
        keys[~np.broadcast_to(usable[:, None, :], keys.shape)] = np.inf
    return np.argpartition(keys, size - 1, axis=2)[..., :size]


def _frame_chunks(n_frames, per_frame_cost, budget=4_000_000):
    step = max(1, int(budget // max(per_frame_cost, 1)))
    for start in range(0, n_frames, step):
        yield slice(start, min(start + step, n_frames))


def _kabsch_sets(reference, frames, weights):
    """Weighted rigid fits of many point sets per frame, ``(F, S, 3, 3)`` and ``(F, S, 3)``.

    ``reference`` (N, 3) finite, ``frames`` (F, N, 3) finite (0 where missing),
    ``weights`` (F, S, N) non-negative: one fit per frame and set, each
    computed from its own row only (the same centred formulas as
    :func:`wcme.rigid.kabsch`).
    """
    total = weights.sum(axis=2)  # (F, S)
    source_centre = (weights @ frames) / total[..., None]  # (F, S, 3)
    target_centre = (weights @ reference) / total[..., None]
    # H = Σ w x yᵀ - W cx cyᵀ
    cross = (frames.transpose(0, 2, 1)[:, None] * weights[:, :, None, :]) @ reference
    cross -= total[..., None, None] * source_centre[..., :, None] * target_centre[..., None, :]
    return _rotation_from_cross(cross, source_centre, target_centre)


def _rotation_from_cross(cross, source_centre, target_centre):
    u, _, vt = np.linalg.svd(cross)
    v = vt.swapaxes(-1, -2)
    ut = u.swapaxes(-1, -2)
    flip = np.linalg.det(v @ ut) < 0
    v[flip, :, 2] *= -1.0
    rotation = v @ ut
    translation = target_centre - (rotation @ source_centre[..., None])[..., 0]
    return rotation, translation


def _kabsch_triples(reference, frames, subsets):
    """Rigid fits on 3-point sets, ``subsets`` (F, S, 3) point indices, like :func:`_kabsch_sets`."""
    frame_index = np.arange(frames.shape[0])[:, None, None]
    source = frames[frame_index, subsets]  # (F, S, 3, 3): point, axis
    target = reference[subsets]
    source_centre = source.mean(axis=2)
    target_centre = target.mean(axis=2)
    cross = (source - source_centre[..., None, :]).swapaxes(-1, -2) @ (target - target_centre[..., None, :])
    return _rotation_from_cross(cross, source_centre, target_centre)


def _set_residuals(reference_rows, frame_rows, rotation, translation):
    """Distances (F, S, N) of every point after each set's fit; rows are (F, 3, N) and (3, N).

    Frame by frame, so the work stays in cache; each fit is its own small
    product (large single products would start BLAS threads, slow on a busy
    machine).
    """
    n_frames, n_sets = rotation.shape[:2]
    out = np.empty((n_frames, n_sets, reference_rows.shape[1]))
    for f in range(n_frames):
        mapped = rotation[f] @ frame_rows[f]  # (S, 3, N)
        mapped += translation[f][..., None]
        mapped -= reference_rows
        np.multiply(mapped, mapped, out=mapped)
        squared = out[f]
        np.add(mapped[:, 0], mapped[:, 1], out=squared)
        squared += mapped[:, 2]
        np.sqrt(squared, out=squared)
    return out


def _row_medians(values, counts):
    """Median of the first ``counts[f]`` sorted values of each row, ``values`` (F, S, N) with inf last.

    Equals ``np.median`` of each row's finite values (the mean of the two middle
    ones for an even count).
    """
    out = np.empty(values.shape[:2])
    for count in np.unique(counts):
        rows = np.flatnonzero(counts == count)
        low, high = (count - 1) // 2, count // 2
        part = np.partition(values[rows], [low, high], axis=2)
        if low == high:
            out[rows] = part[..., low]
        else:
            out[rows] = np.mean(part[..., [low, high]], axis=2)
    return out


def fit_ransac(
    reference: ArrayLike,
    frames: ArrayLike,
    *,
    rng: np.random.Generator | int | None = None,
    n_trials: int = 200,
    threshold: float | None = None,
    threshold_factor: float = 2.5,
) -> MotionEstimate:
    """RANSAC over minimal 3-point sets, then least squares on the best set's inliers.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array or (N, 3), metres
    rng : numpy.random.Generator or int seed, optional
        Draws the minimal sets; ``numpy.random.default_rng(0)`` if not given,
        so results are reproducible.
    n_trials : int
        Minimal sets tried per frame.
    threshold : float, metres, optional
        Inlier distance. By default it is set per frame from the data:
        ``threshold_factor`` times the least-median-of-squares scale
        ``1.4826 (1 + 5/(n - 3)) · min over sets of median(e)``.
    threshold_factor : float
    """
    rng = as_generator(rng)
    if int(n_trials) < 1:
        raise ValueError(f"n_trials={n_trials!r} must be at least 1")
    inputs = prepare_inputs(reference, frames)
    reference, frames, usable = inputs.reference, inputs.frames, inputs.usable
    n_frames, n_points = usable.shape
    n_trials = int(n_trials)
    safe_reference = np.nan_to_num(reference)
    reference_rows = np.ascontiguousarray(safe_reference.T)
    weights = np.zeros((n_frames, n_points))
    # The random draws are made chunk by chunk in frame order: a frame's draws depend only on
    # the frames before it and on the chunk size.
    for chunk in _frame_chunks(n_frames, n_trials * n_points):
        f_count = chunk.stop - chunk.start
        subsets = _random_subsets(rng, usable[chunk], n_trials, 3)  # (f, T, 3)
        chunk_usable = usable[chunk]
        safe_frames = np.where(chunk_usable[..., None], frames[chunk], 0.0)
        frame_rows = np.ascontiguousarray(safe_frames.transpose(0, 2, 1))
        rotation, translation = _kabsch_triples(safe_reference, safe_frames, subsets)
        residuals = _set_residuals(reference_rows, frame_rows, rotation, translation)
        if not chunk_usable.all():
            residuals[~np.broadcast_to(chunk_usable[:, None, :], residuals.shape)] = np.inf
        n_usable = chunk_usable.sum(axis=1)
        if threshold is None:
            medians = _row_medians(residuals, n_usable).min(axis=1)
            scale = MAD_FACTOR * (1 + 5 / np.maximum(n_usable - 3, 1)) * medians
            limit = threshold_factor * np.maximum(scale, 64 * np.finfo(float).eps * inputs.scale)
        else:
            limit = np.full(f_count, float(threshold))
        inliers = residuals <= limit[:, None, None]
        count = inliers.sum(axis=2)
        spread = np.where(inliers, residuals, 0.0).sum(axis=2)
        # Most inliers first; among equal counts, the smallest inlier residual sum
        # (that sum is below n_points * limit, so the tie-break stays under 0.5).
        tie_break = 0.5 * spread / (n_points * limit[:, None] + 1e-300)
        best = np.argmax(count - tie_break, axis=1)
        best_inliers = inliers[np.arange(f_count), best]
        # Fall back to all points where the best set has too few inliers to fit.
        too_few = best_inliers.sum(axis=1) < 3
        best_inliers[too_few] = chunk_usable[too_few]
        refit_rotation, refit_translation = _rigid.kabsch(
            reference, frames[chunk], best_inliers.astype(float)
        )
        refit_residuals = _rigid.residual_norms(reference, frames[chunk], refit_rotation, refit_translation)
        final = chunk_usable & (refit_residuals <= limit[:, None])
        keep_best = final.sum(axis=1) < 3
        final[keep_best] = best_inliers[keep_best]
        weights[chunk] = final.astype(float)
    bad = _rigid.spread_ratio(reference, weights) < _rigid.DEGENERACY_RATIO
    weights[bad] = usable[bad].astype(float)
    return weighted_fit(
        "ransac",
        reference,
        frames,
        usable,
        weights,
        options=dict(n_trials=n_trials, threshold=threshold, threshold_factor=threshold_factor),
    )


def _smallest(residuals, h):
    """Mask of the ``h[f]`` smallest values of each row, ties to the lower index (like a stable sort).

    ``residuals`` is (F, S, N), ``h`` (F,).
    """
    kth = np.empty(residuals.shape[:2] + (1,))
    for value in np.unique(h):
        rows = np.flatnonzero(h == value)
        kth[rows] = np.partition(residuals[rows], value - 1, axis=2)[..., value - 1 : value]
    below = residuals < kth
    tied = residuals == kth
    room = h[:, None] - below.sum(axis=2)
    return below | (tied & (np.cumsum(tied, axis=2) <= room[..., None]))


def fit_lts(
    reference: ArrayLike,
    frames: ArrayLike,
    *,
    rng: np.random.Generator | int | None = None,
    keep: float = 0.5,
    n_starts: int = 10,
    max_steps: int = 50,
) -> MotionEstimate:
    """Least trimmed squares: the fit whose ``h`` smallest squared residuals sum least.

    Runs concentration steps (fit on the ``h`` points with the smallest
    residuals, repeat until the set stops changing) from the all-points fit
    and from ``n_starts`` random minimal 3-point fits, and keeps the best.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array or (N, 3), metres
    rng : numpy.random.Generator or int seed, optional
        Draws the random starts; ``numpy.random.default_rng(0)`` if not given.
    keep : float in (0, 1]
        ``h = ceil(keep · usable points)``, at least 3 (0.5: the highest
        breakdown point).
    n_starts : int
        Random starts besides the all-points fit.
    max_steps : int
        Cap on concentration steps per start (``iterations`` reports the steps
        of the group of frames a frame was processed with).
    """
    rng = as_generator(rng)
    if not 0 < keep <= 1:
        raise ValueError(f"keep={keep!r} must be a fraction in (0, 1]")
    inputs = prepare_inputs(reference, frames)
    reference, frames, usable = inputs.reference, inputs.frames, inputs.usable
    n_frames, n_points = usable.shape
    n_sets = int(n_starts) + 1
    h = np.maximum(np.ceil(keep * usable.sum(axis=1) - 1e-9).astype(int), 3)
    safe_reference = np.nan_to_num(reference)
    reference_rows = np.ascontiguousarray(safe_reference.T)
    weights = np.zeros((n_frames, n_points))
    steps_used = np.zeros(n_frames, int)
    # Frames are processed in groups of a fixed cost; ``iterations`` counts the steps of a
    # frame's group, and the draws follow the group order.
    for chunk in _frame_chunks(n_frames, n_sets * n_points * 4):
        f_count = chunk.stop - chunk.start
        chunk_usable = usable[chunk]
        start_weights = np.zeros((f_count, n_sets, n_points))
        start_weights[:, 0, :] = chunk_usable
        if n_sets > 1:
            subsets = _random_subsets(rng, chunk_usable, n_sets - 1, 3)
            np.put_along_axis(start_weights[:, 1:, :], subsets, 1.0, axis=2)
        safe_frames = np.where(chunk_usable[..., None], frames[chunk], 0.0)
        frame_rows = np.ascontiguousarray(safe_frames.transpose(0, 2, 1))
        sets = start_weights  # (f, S, N), 0/1
        moving = np.ones((f_count, n_sets), dtype=bool)  # sets whose h-subset still changes
        for step in range(int(max_steps)):  # noqa: B007 (the count is read after the loop)
            # A set that stopped changing would refit to itself: only frames with a
            # set still changing are refitted.
            rows = np.flatnonzero(moving.any(axis=1))
            rotation, translation = _kabsch_sets(safe_reference, safe_frames[rows], sets[rows])
            residuals = _set_residuals(reference_rows, frame_rows[rows], rotation, translation)
            if not chunk_usable[rows].all():
                residuals[~np.broadcast_to(chunk_usable[rows][:, None, :], residuals.shape)] = np.inf
            chosen = _smallest(residuals, h[chunk][rows])
            same = (chosen == (sets[rows] > 0)).all(axis=2)
            sets[rows] = chosen
            moving[rows] = ~same
            if not moving.any():
                break
        steps_used[chunk] = step + 1
        rotation, translation = _kabsch_sets(safe_reference, safe_frames, sets)
        residuals = _set_residuals(reference_rows, frame_rows, rotation, translation)
        trimmed = np.where(sets > 0, residuals**2, 0.0).sum(axis=2)
        best = np.argmin(trimmed, axis=1)
        weights[chunk] = sets[np.arange(f_count), best]
    return weighted_fit(
        "lts",
        reference,
        frames,
        usable,
        weights,
        iterations=steps_used,
        options=dict(keep=keep, n_starts=n_starts, max_steps=max_steps),
    )
