"""The straightforward WCME loop: one frame at a time, one closed-form solve per weight iteration.

This is the estimator written the way the paper describes it, without any
vectorisation over frames. It implements exactly the rules of
:func:`wcme.estimate` (the weight rule, the floor on the rigid set, the
resolution floor on the residuals and the stopping rule) and exists for two
reasons:

* the tests check that the fast, vectorised :func:`wcme.estimate` gives the
  same result (``tests/test_speed_equivalence.py``);
* the benchmark (``benchmarks/speed.py``) times it side by side with
  :func:`wcme.estimate`.

Use :func:`wcme.estimate` for real work; it is many times faster.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from . import motion as _motion
from . import rigid as _rigid
from ._numpy_backend import reweight
from .estimator import (
    ConvergenceWarning,
    check_min_rigid,
    check_options,
    final_status,
    masked_as_nan,
    unmask,
    warn_bad_frames,
)
from .motion import (
    MotionEstimate,
    as_frames,
    check_reference,
    nan_where_missing,
    residual_resolution,
    resolve_count,
    usable_points,
)
from .options import (
    DEFAULT_GAUSS_NEWTON_ITERATIONS,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_MIN_RIGID,
    DEFAULT_POWER,
    DEFAULT_SOLVER,
    DEFAULT_TOL,
    SCALE_TOLERANCE,
    WILD_FACTOR,
)
from .screen import FrameScreen, reference_size


def kabsch_frame(
    reference: np.ndarray, frame: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form weighted rigid fit of one frame: ``reference ≈ frame @ R.T + t``.

    Parameters
    ----------
    reference, frame : (n, 3) arrays, metres (only the points with weight > 0)
    weights : (n,) array, positive

    Returns
    -------
    rotation : (3, 3) array
    translation : (3,) array, metres
    """
    total = weights.sum()
    source_centre = weights @ frame / total
    target_centre = weights @ reference / total
    cross = ((frame - source_centre) * weights[:, None]).T @ (reference - target_centre)
    u, _, vt = np.linalg.svd(cross)
    d = 1.0 if np.linalg.det(vt.T @ u.T) >= 0 else -1.0
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rotation, target_centre - rotation @ source_centre


def align_vectors_frame(
    reference: np.ndarray, frame: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The same fit as :func:`kabsch_frame` through :meth:`scipy.spatial.transform.Rotation.align_vectors`."""
    total = weights.sum()
    source_centre = weights @ frame / total
    target_centre = weights @ reference / total
    rotation = Rotation.align_vectors(reference - target_centre, frame - source_centre, weights)[
        0
    ].as_matrix()
    return rotation, target_centre - rotation @ source_centre


def linearised_frame(
    reference: np.ndarray,
    frame: np.ndarray,
    weights: np.ndarray,
    initial_rotation: np.ndarray,
    gauss_newton_iterations: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's linearised fit of one frame, refined by Gauss-Newton passes.

    Parameters as :func:`kabsch_frame`, plus the rotation the linearisation
    starts from, ``(3, 3)``, and the number of passes.
    """
    total = weights.sum()
    source_centre = weights @ frame / total
    target_centre = weights @ reference / total
    source = frame - source_centre
    target = reference - target_centre
    rotation = np.array(initial_rotation, dtype=float)
    for _ in range(int(gauss_newton_iterations)):
        rotated = source @ rotation.T
        normal = (weights @ (rotated**2).sum(axis=1)) * np.eye(3) - (rotated * weights[:, None]).T @ rotated
        rhs = weights @ np.cross(rotated, target)
        delta = np.linalg.solve(normal, rhs)
        rotation = Rotation.from_rotvec(delta).as_matrix() @ rotation
    return rotation, target_centre - rotation @ source_centre


def weight_rule(
    residuals: np.ndarray, rigid: np.ndarray, power: float, resolution: float
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`wcme.wcme_weights` for one frame, ``(N,)`` arrays, computed as :func:`wcme.estimate` does."""
    residuals = np.where(rigid, residuals, 0.0)[None]
    rigid = rigid[None]
    shape = residuals.shape
    weights, new_rigid = reweight(
        residuals,
        rigid,
        rigid.sum(axis=1),
        float(power),
        resolution,
        np.empty(shape),
        np.empty(shape),
        np.empty(shape, dtype=bool),
    )
    return weights[0], new_rigid[0]


def estimate(
    reference: ArrayLike,
    frames: ArrayLike,
    *,
    power: float = DEFAULT_POWER,
    solver: str = DEFAULT_SOLVER,
    gauss_newton_iterations: int = DEFAULT_GAUSS_NEWTON_ITERATIONS,
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    min_rigid: int | float = DEFAULT_MIN_RIGID,
    rotation_fit: str = "svd",
    wild_factor: float = WILD_FACTOR,
    scale_tolerance: float = SCALE_TOLERANCE,
) -> MotionEstimate:
    """WCME, frame by frame; same parameters, rules and result as :func:`wcme.estimate`.

    ``rotation_fit`` chooses the closed-form solve of the ``"kabsch"`` solver:
    ``"svd"`` (numpy's SVD of the weighted cross-covariance, as
    :func:`kabsch_frame`) or ``"align_vectors"`` (scipy's
    :meth:`~scipy.spatial.transform.Rotation.align_vectors`).

    Every frame is first screened (:class:`wcme.screen.FrameScreen`, the same
    screen as :func:`wcme.estimate`); frames it fails get their status and a
    NaN pose. For each other frame: fit on every usable point, then repeat

    1. new weights and rigid set from the last residuals (:func:`wcme.wcme_weights`,
       computed as in :func:`wcme.estimate`, see :func:`weight_rule`);
    2. if fewer than the floor's count of points (or collinear ones) would stay
       rigid, keep the last fit and stop (``floor_hit``);
    3. fit with the new weights (warm-started from the last rotation for the
       linearised solver) and compute the residuals of every point;
    4. stop when the rigid set did not change in step 1 and no residual moved
       by more than ``tol`` times the reference's size; or after
       ``max_iterations`` passes.
    """
    options = check_options(
        power=power,
        solver=solver,
        gauss_newton_iterations=gauss_newton_iterations,
        tol=tol,
        max_iterations=max_iterations,
        min_rigid=min_rigid,
        wild_factor=wild_factor,
        scale_tolerance=scale_tolerance,
    )
    power, solver, tol, max_iterations = options.power, options.solver, options.tol, options.max_iterations
    closed_form = {"svd": kabsch_frame, "align_vectors": align_vectors_frame}.get(rotation_fit)
    if closed_form is None:
        raise ValueError(f"rotation_fit={rotation_fit!r} is not known; use 'svd' or 'align_vectors'")
    reference, finite_reference, scale = check_reference(masked_as_nan(reference))
    check_min_rigid(options.min_rigid, int(finite_reference.sum()))
    frames, masked = unmask(frames)
    frames = np.array(as_frames(frames, reference.shape[0]), dtype=float, copy=True)
    usable = usable_points(frames, finite_reference)
    if masked is not None:
        usable &= ~np.broadcast_to(masked, frames.shape).any(axis=2)
    screened = FrameScreen(
        reference, finite_reference, wild_factor=options.wild_factor, scale_tolerance=options.scale_tolerance
    ).screen(frames, usable)
    usable = screened.usable
    frames[~usable] = np.nan
    failed = np.isin(screened.status, _motion.FAILED_STATUSES)
    n_frames, n_points = usable.shape
    floor = resolve_count(options.min_rigid, usable.sum(axis=1), "min_rigid")
    resolution = residual_resolution(scale)
    distance_tol = tol * reference_size(reference, finite_reference)

    rotation = np.zeros((n_frames, 3, 3))
    translation = np.zeros((n_frames, 3))
    weights = np.zeros((n_frames, n_points))
    rigid_set = np.zeros((n_frames, n_points), dtype=bool)
    residuals = np.zeros((n_frames, n_points))
    iterations = np.zeros(n_frames, dtype=int)
    converged = np.zeros(n_frames, dtype=bool)
    floor_hit = np.zeros(n_frames, dtype=bool)

    def fit(f, frame_weights, start):
        used = frame_weights > 0
        if solver == "kabsch":
            return closed_form(reference[used], frames[f, used], frame_weights[used])
        return linearised_frame(
            reference[used], frames[f, used], frame_weights[used], start, options.gauss_newton_iterations
        )

    def residuals_of(f, frame_rotation, frame_translation):
        mapped = frames[f] @ frame_rotation.T + frame_translation
        return np.where(usable[f], np.linalg.norm(mapped - reference, axis=1), 0.0)

    for f in np.flatnonzero(~failed):
        # Iteration 0: every usable point is rigid with weight 1.
        frame_weights = usable[f].astype(float)
        frame_rigid = usable[f].copy()
        frame_rotation, frame_translation = fit(f, frame_weights, np.eye(3))
        frame_residuals = residuals_of(f, frame_rotation, frame_translation)
        for _ in range(int(max_iterations)):
            new_weights, new_rigid = weight_rule(frame_residuals, frame_rigid, power, resolution)
            set_changed = new_rigid.sum() < frame_rigid.sum()
            # An unchanged set was checked for collinearity before (or by the screen).
            if new_rigid.sum() < floor[f] or (
                set_changed
                and _rigid.spread_ratio(reference, new_rigid[None].astype(float))[0] < _rigid.DEGENERACY_RATIO
            ):
                floor_hit[f] = converged[f] = True
                break
            new_rotation, new_translation = fit(f, new_weights, frame_rotation)
            new_residuals = residuals_of(f, new_rotation, new_translation)
            change = np.abs(new_residuals - frame_residuals).max()
            frame_rotation, frame_translation = new_rotation, new_translation
            frame_residuals, frame_weights, frame_rigid = new_residuals, new_weights, new_rigid
            iterations[f] += 1
            if change <= distance_tol and not set_changed:
                converged[f] = True
                break
        rotation[f], translation[f] = frame_rotation, frame_translation
        weights[f], rigid_set[f], residuals[f] = frame_weights, frame_rigid, frame_residuals

    unsettled = np.flatnonzero(~converged & ~failed)
    if unsettled.size:
        warnings.warn(
            f"{unsettled.size} of {n_frames} frames reached max_iterations="
            f"{max_iterations} before their residuals settled to tol={tol:g} of the reference's "
            f"size (first: frame {int(unsettled[0])}); raise max_iterations or tol",
            ConvergenceWarning,
            stacklevel=2,
        )
    status = final_status(screened.status, converged, floor_hit)
    warn_bad_frames(status, stacklevel=2)
    rotation[failed] = np.nan
    translation[failed] = np.nan
    missing = ~usable
    residuals = nan_where_missing(residuals, missing)
    residuals[failed] = np.nan
    return MotionEstimate(
        rotation=rotation,
        translation=translation,
        weights=weights,
        rigid=rigid_set,
        residuals=residuals,
        iterations=iterations,
        converged=converged,
        floor_hit=floor_hit,
        missing=missing,
        method="wcme",
        options=options,
        status=status,
    )
