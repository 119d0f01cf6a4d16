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

import numpy as np

from . import rigid as _rigid
from .motion import MotionEstimate, nan_where_missing, prepare_inputs, resolve_count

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
) -> MotionEstimate:
    """Estimate the rigid motion of every frame onto the reference with WCME.

    Parameters
    ----------
    reference : (N, 3) array, metres
        The reference shape (the paper uses the first frame).
    frames : (F, N, 3) array or a single (N, 3) frame, metres
        Points in the same order as ``reference``; NaN marks a missing point,
        which gets weight 0 and is reported in ``missing``.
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
        here, when no residual changed by more than ``tol``.
    max_iterations : int
        Cap on re-weighting iterations per frame; frames that reach it are
        reported in ``converged`` and a :class:`ConvergenceWarning` is issued.
    min_rigid : int or float
        Floor on the rigid set: a count (>= 3), or a fraction of each frame's
        usable points (rounded up, at least 3). Default 0.1: on 41 real
        markers this is 5, and on the 651-vertex test model 66. When fewer
        points would stay rigid, the last valid set is kept.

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
    inputs = prepare_inputs(reference, frames)
    reference, frames, usable = inputs.reference, inputs.frames, inputs.usable
    n_frames, n_points = usable.shape
    floor = resolve_count(min_rigid, usable.sum(axis=1), "min_rigid")
    resolution = 64 * np.finfo(float).eps * inputs.scale

    # Iteration 0: every usable point is rigid with weight 1.
    weights = usable.astype(float)
    rigid_set = usable.copy()
    rotation, translation = _rigid.fit(
        reference, frames, weights, solver=solver,
        gauss_newton_iterations=gauss_newton_iterations,
    )
    residuals = np.where(usable, _rigid.residual_norms(reference, frames, rotation, translation), 0.0)
    iterations = np.zeros(n_frames, dtype=int)
    converged = np.zeros(n_frames, dtype=bool)
    floor_hit = np.zeros(n_frames, dtype=bool)

    active = np.arange(n_frames)
    for _ in range(int(max_iterations)):
        if active.size == 0:
            break
        new_weights, new_rigid = wcme_weights(
            residuals[active], rigid_set[active], power=power, resolution=resolution
        )
        # Floor: keep the last valid set when too few points (or collinear ones) would stay.
        too_few = new_rigid.sum(axis=1) < floor[active]
        degenerate = _rigid.spread_ratio(reference, new_weights) < _rigid.DEGENERACY_RATIO
        stop_floor = too_few | degenerate
        floor_hit[active[stop_floor]] = True
        converged[active[stop_floor]] = True
        keep = ~stop_floor
        active, new_weights, new_rigid = active[keep], new_weights[keep], new_rigid[keep]
        if active.size == 0:
            break
        new_rotation, new_translation = _rigid.fit(
            reference, frames[active], new_weights, solver=solver,
            initial_rotation=rotation[active],
            gauss_newton_iterations=gauss_newton_iterations,
        )
        new_residuals = np.where(
            usable[active],
            _rigid.residual_norms(reference, frames[active], new_rotation, new_translation),
            0.0,
        )
        change = np.abs(new_residuals - residuals[active]).max(axis=1)
        rotation[active] = new_rotation
        translation[active] = new_translation
        residuals[active] = new_residuals
        weights[active] = new_weights
        rigid_set[active] = new_rigid
        iterations[active] += 1
        settled = change <= tol
        converged[active[settled]] = True
        active = active[~settled]

    if active.size:
        warnings.warn(
            f"{active.size} of {n_frames} frames reached max_iterations={max_iterations} before "
            f"their residuals settled to tol={tol:g} m (first: frame {int(active[0])}); raise "
            "max_iterations or tol",
            ConvergenceWarning,
            stacklevel=2,
        )
    missing = ~usable
    return MotionEstimate(
        rotation=rotation,
        translation=translation,
        weights=weights,
        rigid=rigid_set,
        residuals=nan_where_missing(residuals, missing),
        iterations=iterations,
        converged=converged,
        floor_hit=floor_hit,
        missing=missing,
        method="wcme",
        options=dict(
            power=power, solver=solver, gauss_newton_iterations=gauss_newton_iterations,
            tol=tol, max_iterations=max_iterations, min_rigid=min_rigid,
        ),
    )
