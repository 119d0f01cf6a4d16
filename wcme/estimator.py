"""Weight Compensated Motion Estimation (WCME), the paper's section 2.1.

For each frame, WCME fits a rigid transform onto the reference by weighted
least squares and re-weights the points from the residuals of the previous
fit, so that deforming points drop out of the rigid fit:

* iteration 0: every usable point is rigid with weight 1;
* iteration i > 0: with ``e`` the residual distances of the previous fit and
  ``ē`` their mean over the points rigid now, ``norm = ē / acos(√0.5) · π``
  (= 4 ē) and ``x = e / norm``; a point with ``x ≥ 0.5`` (``e ≥ 2 ē``) is
  non-rigid (weight 0), the others get ``w = cos^p(π x)`` (the paper: p = 2,
  so a point at the mean residual gets weight 0.5);
* stop when the residuals no longer change between two iterations.

Two guards that the paper does not need on its data but real data does
(see ``../shared/METHOD.md``, "what trying it showed"):

* a floor on the rigid set: when fewer than ``min_rigid`` points would stay
  rigid (or they would be collinear), the last valid set is kept and the
  frame stops (reported in ``floor_hit``);
* residuals below the numerical resolution of the data are treated as equal,
  so a frame identical to the reference or noise-free data gives the exact
  transform instead of dividing by zero.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from . import rigid as _rigid
from .motion import MotionEstimate, UsableCheck, as_frames, check_reference, resolve_count, usable_points

#: acos(√0.5) = π/4: the norm rule puts weight 0.5 at the mean residual for cos².
_ACOS_SQRT_HALF = float(np.arccos(np.sqrt(0.5)))


class ConvergenceWarning(UserWarning):
    """Some frames reached the iteration cap before their residuals settled."""


def wcme_weights(residuals, rigid, *, power=2.0, resolution=0.0):
    """One WCME re-weighting step: weights and rigid set from residuals.

    Parameters
    ----------
    residuals : (F, N) array, metres
        Distances after the previous fit (any value where not ``rigid``-eligible).
    rigid : (F, N) bool array
        Points rigid now; the mean residual ``ē`` is taken over these, and
        only these can stay rigid.
    power : float
        Exponent ``p`` of the weight function ``cos^p`` (paper: 2).
    resolution : float, metres
        Residuals below this are raised to it (numerical round-off floor).

    Returns
    -------
    weights : (F, N) array in [0, 1]
    new_rigid : (F, N) bool array
    """
    residuals = np.maximum(np.where(rigid, residuals, 0.0), resolution)
    count = rigid.sum(axis=1)
    mean = np.where(rigid, residuals, 0.0).sum(axis=1) / np.maximum(count, 1)
    norm = mean / _ACOS_SQRT_HALF * np.pi
    x = residuals / norm[:, None]
    new_rigid = rigid & (x < 0.5)
    weights = np.where(new_rigid, np.cos(np.pi * np.where(new_rigid, x, 0.0)) ** power, 0.0)
    return weights, new_rigid


#: Frames processed together by default (see ``chunk_size`` of :func:`estimate`).
DEFAULT_CHUNK_SIZE = 256


def estimate(
    reference,
    frames,
    *,
    power: float = 2.0,
    solver: str = "kabsch",
    gauss_newton_iterations: int = 2,
    tol: float = 1e-9,
    max_iterations: int = 100,
    min_rigid: int | float = 0.1,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    progress=False,
) -> MotionEstimate:
    """Estimate the rigid motion of every frame onto the reference with WCME.

    Each frame is fitted on its usable points with weight 1, then re-weighted
    (:func:`wcme_weights`) and re-fitted until it stops. One pass of the loop:

    1. new weights and rigid set from the last fit's residuals;
    2. the floor: if fewer than ``min_rigid`` points (or collinear ones) would
       stay rigid, the last fit is kept and the frame stops (``floor_hit``);
    3. the weighted fit, warm-started from the last rotation for the
       linearised solver, and the residuals of every usable point;
    4. the stopping rule: the frame stops when the rigid set was not changed
       by step 1 *and* no residual moved by more than ``tol``; it also stops
       after ``max_iterations`` passes (``converged`` False, with a warning).

    The rigid set can only shrink, and when it shrinks the mean residual that
    the weights are scaled by changes, so a step that drops a point is never
    the last one even when the fit barely moved (dropping a point of nearly
    zero weight moves it very little). :mod:`wcme.reference` is the same loop
    written one frame at a time, and gives the same result.

    Frames are independent and processed ``chunk_size`` at a time, so the
    extra memory is bounded by ``chunk_size``, not by the number of frames,
    and the result does not depend on ``chunk_size``.

    Parameters
    ----------
    reference : (N, 3) array, metres
        The reference shape (the paper uses the first frame).
    frames : (F, N, 3) array or a single (N, 3) frame, metres
        Points in the same order as ``reference``; NaN marks a missing point,
        which gets weight 0 and is reported in ``missing``. Not copied (and
        never modified) when it is a float64 array.
    power : float
        Exponent ``p`` of the weight function ``cos^p(π x)``; the paper chose
        2 and compared 1, 4 and 8 (Fig. 2). The norm rule (zero weight at
        twice the mean residual) is the same for every ``p``.
    solver : {"kabsch", "linearised"}
        How each weighted fit is solved: closed form, or the paper's
        linearised rotation with Gauss-Newton passes.
    gauss_newton_iterations : int
        Passes of the linearised solver per weighted fit (paper: 2). Every
        weighted fit after the first starts from the previous estimate.
    tol : float, metres
        The paper stops when the residuals are "the same" in two iterations;
        here, when no residual changed by more than ``tol`` and the rigid set
        did not change (step 4 above).
    max_iterations : int
        Cap on re-weighting iterations per frame; frames that reach it are
        reported in ``converged`` and a :class:`ConvergenceWarning` is issued.
    min_rigid : int or float
        Floor on the rigid set: a count (>= 3), or a fraction of each frame's
        usable points (rounded up, at least 3). Default 0.1: on 41 real
        markers this is 5, and on the 651-vertex test model 66. When fewer
        points would stay rigid, the last valid set is kept.
    chunk_size : int
        Frames worked on at once (default 256). The working memory is about
        ``chunk_size · N · 200`` bytes (33 MB for 651 points), whatever the
        length of the capture; the result is the same for every value.
    progress : bool or callable
        ``True`` shows a tqdm progress bar over the frames; a callable is
        called as ``progress(frames_done, n_frames)`` whenever frames finish.
        Off by default.

    Returns
    -------
    MotionEstimate
        ``reference ≈ frames[f] @ rotation[f].T + translation[f]``.

    Raises
    ------
    ValueError
        For mismatched shapes, a frame with fewer than 3 usable points or with
        collinear points (naming the frame), or an invalid option.
    """
    if solver not in _rigid.SOLVERS:
        raise ValueError(f"solver={solver!r} is not known; use one of {_rigid.SOLVERS}")
    if not np.isfinite(power) or power <= 0:
        raise ValueError(f"power={power!r} must be a positive number (the paper uses 2)")
    if not tol >= 0:
        raise ValueError(f"tol={tol!r} must be a non-negative distance in metres")
    if int(max_iterations) < 1:
        raise ValueError(f"max_iterations={max_iterations!r} must be at least 1")
    if solver == "linearised" and int(gauss_newton_iterations) < 1:
        raise ValueError(
            f"gauss_newton_iterations={gauss_newton_iterations!r} must be at least 1; "
            "the paper uses 2"
        )
    if isinstance(chunk_size, (bool, np.bool_)) or int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size={chunk_size!r} must be a positive whole number of frames")
    chunk_size = int(chunk_size)
    reference, finite_reference, scale = check_reference(reference)
    frames = as_frames(frames, reference.shape[0])
    n_frames, n_points = frames.shape[:2]

    # Check every frame first (chunk by chunk), so errors name the first bad frame.
    missing = np.empty((n_frames, n_points), dtype=bool)
    counts = np.empty(n_frames, dtype=int)
    check = UsableCheck(reference, finite_reference)
    for start in range(0, n_frames, chunk_size):
        stop = min(start + chunk_size, n_frames)
        usable = usable_points(frames[start:stop], finite_reference)
        counts[start:stop] = check.add(usable, start)
        missing[start:stop] = ~usable
    check.raise_errors()
    floor = resolve_count(min_rigid, counts, "min_rigid")

    result = _Result(n_frames, n_points)
    problem = _Problem(
        reference=reference, finite_reference=finite_reference, frames=frames, missing=missing,
        floor=floor, power=float(power), solver=solver,
        gauss_newton_iterations=int(gauss_newton_iterations), tol=float(tol),
        max_iterations=int(max_iterations), resolution=64 * np.finfo(float).eps * scale,
    )
    report = _progress_reporter(progress, n_frames)
    with np.errstate(divide="ignore", invalid="ignore"):
        _run_pool(problem, result, chunk_size, report)
    report(None)

    if not result.converged.all():
        unsettled = np.flatnonzero(~result.converged)
        warnings.warn(
            f"{unsettled.size} of {n_frames} frames reached max_iterations={max_iterations} before "
            f"their residuals settled to tol={tol:g} m (first: frame {int(unsettled[0])}); raise "
            "max_iterations or tol",
            ConvergenceWarning,
            stacklevel=2,
        )
    result.residuals[missing] = np.nan
    return MotionEstimate(
        rotation=result.rotation,
        translation=result.translation,
        weights=result.weights,
        rigid=result.rigid,
        residuals=result.residuals,
        iterations=result.iterations,
        converged=result.converged,
        floor_hit=result.floor_hit,
        missing=missing,
        method="wcme",
        options=dict(
            power=power, solver=solver, gauss_newton_iterations=gauss_newton_iterations,
            tol=tol, max_iterations=max_iterations, min_rigid=min_rigid,
        ),
    )


# ---------------------------------------------------------------------------
# The fast path. Frames are fitted in a pool of up to ``chunk_size`` slots; a
# slot whose frame has stopped is parked (its result written out, its weights
# frozen) and refilled with the next frame. Every quantity of a frame is
# computed from that frame's row alone (row-wise reductions, one small matrix
# product per frame), so the result does not depend on which slot or chunk a
# frame is in.
#
# Coordinates are shifted for accuracy: the reference by the centroid of its
# points, each frame by the centroid of its usable points. A fit in shifted
# coordinates has the same rotation, and the translation is shifted back.
# The weighted moments of a frame come from one product of (4, N) by (N, 4):
#   [x; 1] · diag(w) · [y, 1]  =  [[Σ w x yᵀ, Σ w x], [Σ w yᵀ, Σ w]],
# and the residuals from one product [R | t] · [x; 1].
# ---------------------------------------------------------------------------


@dataclass
class _Problem:
    reference: np.ndarray  # (N, 3), NaN rows where not finite
    finite_reference: np.ndarray  # (N,) bool
    frames: np.ndarray  # (F, N, 3), not copied
    missing: np.ndarray  # (F, N) bool
    floor: np.ndarray  # (F,) int
    power: float
    solver: str
    gauss_newton_iterations: int
    tol: float
    max_iterations: int
    resolution: float

    def __post_init__(self):
        finite = self.finite_reference
        self.reference_shift = self.reference[finite].mean(axis=0)
        shifted = np.where(finite[:, None], self.reference - self.reference_shift, 0.0)
        self.target_rows = np.ascontiguousarray(shifted.T)  # (3, N)
        self.target_ext = np.column_stack([shifted, np.ones(len(shifted))])  # (N, 4)


class _Result:
    def __init__(self, n_frames, n_points):
        self.rotation = np.zeros((n_frames, 3, 3))
        self.translation = np.zeros((n_frames, 3))
        self.weights = np.zeros((n_frames, n_points))
        self.rigid = np.zeros((n_frames, n_points), dtype=bool)
        self.residuals = np.zeros((n_frames, n_points))
        self.iterations = np.zeros(n_frames, dtype=int)
        self.converged = np.zeros(n_frames, dtype=bool)
        self.floor_hit = np.zeros(n_frames, dtype=bool)


def _progress_reporter(progress, n_frames):
    """A function ``report(k)`` telling that ``k`` more frames finished (``None``: all done)."""
    if progress is False or progress is None:
        return lambda k: None
    if progress is True:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_frames, unit="frame", desc="wcme")

        def report(k):
            if k is None:
                bar.close()
            else:
                bar.update(k)
        return report
    if not callable(progress):
        raise ValueError(f"progress={progress!r} must be True, False or a callable(done, total)")
    done = [0]

    def report(k):
        if k is not None:
            done[0] += k
            progress(done[0], n_frames)
    return report


def _fit_moments(problem, points, weights, initial_rotation, scratch):
    """Weighted fit of each slot in shifted coordinates: rotation (S, 3, 3), translation (S, 3).

    ``points`` is (S, 4, N): the shifted frame coordinates and a row of ones;
    ``scratch`` an (S, 4, N) buffer.
    """
    np.multiply(points, weights[:, None, :], out=scratch)
    moments = scratch @ problem.target_ext  # (S, 4, 4)
    total = moments[:, 3, 3]
    source_centre = moments[:, :3, 3] / total[:, None]
    target_centre = moments[:, 3, :3] / total[:, None]
    # H = Σ w (x - cx)(y - cy)ᵀ
    cross = moments[:, :3, :3] - moments[:, :3, 3, None] * target_centre[:, None, :]
    if problem.solver == "kabsch":
        u, _, vt = np.linalg.svd(cross)
        v = vt.transpose(0, 2, 1)
        ut = u.transpose(0, 2, 1)
        flip = np.linalg.det(v @ ut) < 0
        if flip.any():
            v[flip, :, 2] *= -1.0
        rotation = v @ ut
    else:
        # Gauss-Newton on the moments: with p = R x̃, Σ w p pᵀ = R S Rᵀ and
        # Σ w p × ỹ is the axial vector of R H - (R H)ᵀ.
        second = scratch[:, :3, :] @ points[:, :3, :].transpose(0, 2, 1)  # Σ w x xᵀ
        scatter = second - moments[:, :3, 3, None] * source_centre[:, None, :]
        trace = np.trace(scatter, axis1=1, axis2=2)
        rotation = np.array(initial_rotation, dtype=float, copy=True)
        eye = np.eye(3)
        for _ in range(problem.gauss_newton_iterations):
            turned = rotation @ cross
            rhs = np.stack([turned[:, 1, 2] - turned[:, 2, 1], turned[:, 2, 0] - turned[:, 0, 2],
                            turned[:, 0, 1] - turned[:, 1, 0]], axis=1)
            normal = trace[:, None, None] * eye - rotation @ scatter @ rotation.transpose(0, 2, 1)
            delta = np.linalg.solve(normal, rhs[..., None])[..., 0]
            rotation = Rotation.from_rotvec(delta).as_matrix() @ rotation
    translation = target_centre - (rotation @ source_centre[..., None])[..., 0]
    return rotation, translation


def _residuals(problem, points, usable, rotation, translation, mapped, out):
    """Distance of every point to the reference after the fit, (S, N); 0 where not usable.

    ``mapped`` is an (S, 3, N) buffer, ``out`` an (S, N) one.
    """
    transform = np.concatenate([rotation, translation[:, :, None]], axis=2)  # (S, 3, 4)
    np.matmul(transform, points, out=mapped)
    mapped -= problem.target_rows
    np.einsum("sin,sin->sn", mapped, mapped, out=out)
    np.sqrt(out, out=out)
    if not usable.all():
        out *= usable
    return out


def _weights_step(problem, residuals, rigid, count, floored, masked, weights, new_rigid):
    """:func:`wcme_weights` for the pool, into the given (S, N) buffers.

    The same operations as :func:`wcme_weights`, so the same numbers.
    """
    np.maximum(residuals, problem.resolution, out=floored)
    np.multiply(floored, rigid, out=masked)
    mean = masked.sum(axis=1) / np.maximum(count, 1)
    norm = mean / _ACOS_SQRT_HALF * np.pi
    x = np.divide(floored, norm[:, None], out=floored)
    np.less(x, 0.5, out=new_rigid)
    new_rigid &= rigid
    np.minimum(x, 0.5, out=x)  # only x < 0.5 is used; far points would slow cos down
    np.multiply(x, np.pi, out=x)
    np.cos(x, out=x)
    if problem.power == 2.0:
        np.multiply(x, x, out=x)
    else:
        x **= problem.power
    np.multiply(x, new_rigid, out=weights)
    return weights, new_rigid


class _Pool:
    """The frames being fitted, one per slot; every array has the slots as first axis."""

    #: Per-slot state: arrays moved together when the pool shrinks.
    STATE = ("frame", "live", "points", "source_shift", "usable", "rigid", "count", "weights",
             "residuals", "rotation", "translation", "iterations", "floor")

    def __init__(self, problem, capacity):
        n_points = problem.frames.shape[1]
        self.problem = problem
        self.capacity = capacity
        self.frame = np.full(capacity, -1)  # frame index per slot
        self.live = np.zeros(capacity, dtype=bool)  # still iterating (else parked)
        self.points = np.zeros((capacity, 4, n_points))  # shifted frame, and a row of ones
        self.points[:, 3] = 1.0
        self.source_shift = np.zeros((capacity, 3))
        self.usable = np.zeros((capacity, n_points), dtype=bool)
        self.rigid = np.zeros((capacity, n_points), dtype=bool)
        self.count = np.zeros(capacity, dtype=int)  # size of the rigid set
        self.weights = np.zeros((capacity, n_points))
        self.residuals = np.zeros((capacity, n_points))
        self.rotation = np.broadcast_to(np.eye(3), (capacity, 3, 3)).copy()
        self.translation = np.zeros((capacity, 3))
        self.iterations = np.zeros(capacity, dtype=int)
        self.floor = np.full(capacity, 3)
        self._buffers()

    def _buffers(self):
        shape = self.residuals.shape
        self.scratch = np.empty(self.points.shape)
        self.mapped = np.empty((shape[0], 3, shape[1]))
        self.floored, self.masked = np.empty(shape), np.empty(shape)
        self.new_weights, self.new_residuals = np.empty(shape), np.empty(shape)
        self.new_rigid = np.empty(shape, dtype=bool)

    def load(self, slots, frame_indices):
        """Put frames into parked slots and make their first, all-points fit."""
        problem = self.problem
        usable = ~problem.missing[frame_indices]
        raw = problem.frames[frame_indices]
        counts = usable.sum(axis=1)
        raw = np.where(usable[..., None], raw, 0.0)
        shift = raw.sum(axis=1) / counts[:, None]
        points = np.empty((len(slots), 4, raw.shape[1]))
        points[:, :3] = (raw - shift[:, None, :]).transpose(0, 2, 1)
        points[:, :3] *= usable[:, None, :]
        points[:, 3] = 1.0
        weights = usable.astype(float)
        initial = np.broadcast_to(np.eye(3), (len(slots), 3, 3))
        rotation, translation = _fit_moments(problem, points, weights, initial,
                                             np.empty_like(points))
        residuals = _residuals(problem, points, usable, rotation, translation,
                               np.empty((len(slots), 3, raw.shape[1])), np.empty(usable.shape))
        self.frame[slots] = frame_indices
        self.live[slots] = True
        self.points[slots] = points
        self.source_shift[slots] = shift
        self.usable[slots] = usable
        self.rigid[slots] = usable
        self.count[slots] = counts
        self.weights[slots] = weights
        self.residuals[slots] = residuals
        self.rotation[slots] = rotation
        self.translation[slots] = translation
        self.iterations[slots] = 0
        self.floor[slots] = problem.floor[frame_indices]

    def finish(self, slots, result, *, converged, floor_hit):
        """Write the current fit of these slots out and park them."""
        problem = self.problem
        frames = self.frame[slots]
        rotation = self.rotation[slots]
        result.rotation[frames] = rotation
        # back from shifted coordinates: t = t' + a - R b
        result.translation[frames] = (self.translation[slots] + problem.reference_shift
                                      - (rotation @ self.source_shift[slots][..., None])[..., 0])
        result.weights[frames] = self.weights[slots]
        result.rigid[frames] = self.rigid[slots]
        result.residuals[frames] = self.residuals[slots]
        result.iterations[frames] = self.iterations[slots]
        result.converged[frames] = converged
        result.floor_hit[frames] = floor_hit
        self.live[slots] = False

    def shrink(self):
        """Drop the parked slots (when no frames are left to load)."""
        keep = np.flatnonzero(self.live)
        for name in self.STATE:
            setattr(self, name, getattr(self, name)[keep])
        self.capacity = keep.size
        self._buffers()

    def step(self, result):
        """One re-weighting pass over every slot; returns how many frames finished."""
        problem = self.problem
        weights, rigid = _weights_step(problem, self.residuals, self.rigid, self.count,
                                       self.floored, self.masked, self.new_weights,
                                       self.new_rigid)
        count = rigid.sum(axis=1)
        changed = count < self.count
        too_few = count < self.floor
        stop = too_few
        check = np.flatnonzero(changed & ~too_few & self.live)
        if check.size:
            stop = too_few.copy()
            stop[check] = (_rigid.spread_ratio(problem.reference, rigid[check])
                           < _rigid.DEGENERACY_RATIO)
        at_floor = np.flatnonzero(stop & self.live)
        if at_floor.size:
            self.finish(at_floor, result, converged=True, floor_hit=True)
        frozen = np.flatnonzero(~self.live)
        if frozen.size:  # parked slots repeat their last fit (valid, and never read)
            weights[frozen] = self.weights[frozen]
            rigid[frozen] = self.rigid[frozen]
            count[frozen] = self.count[frozen]
        rotation, translation = _fit_moments(problem, self.points, weights, self.rotation,
                                             self.scratch)
        residuals = _residuals(problem, self.points, self.usable, rotation, translation,
                               self.mapped, self.new_residuals)
        np.subtract(residuals, self.residuals, out=self.floored)
        np.abs(self.floored, out=self.floored)
        change = self.floored.max(axis=1)
        # the new state becomes the current one; the old arrays are the next buffers
        self.new_residuals, self.residuals = self.residuals, residuals
        self.new_weights, self.weights = self.weights, weights
        self.new_rigid, self.rigid = self.rigid, rigid
        self.count = count
        self.rotation, self.translation = rotation, translation
        self.iterations += self.live
        settled = np.flatnonzero(self.live & (change <= problem.tol) & ~changed)
        if settled.size:
            self.finish(settled, result, converged=True, floor_hit=False)
        capped = np.flatnonzero(self.live & (self.iterations >= problem.max_iterations))
        if capped.size:
            self.finish(capped, result, converged=False, floor_hit=False)
        return at_floor.size + settled.size + capped.size


def _run_pool(problem, result, chunk_size, report):
    """Fit every frame: keep the pool full while frames are left, then let it drain."""
    n_frames = problem.frames.shape[0]
    pool = _Pool(problem, min(chunk_size, n_frames))
    next_frame = 0
    while True:
        parked = np.flatnonzero(~pool.live)
        if next_frame < n_frames:
            if parked.size >= max(1, pool.capacity // 8):
                slots = parked[: n_frames - next_frame]
                pool.load(slots, np.arange(next_frame, next_frame + slots.size))
                next_frame += slots.size
        elif parked.size == pool.capacity:
            return
        elif parked.size > pool.capacity // 2:
            pool.shrink()
        report(pool.step(result))
