"""Weighted rigid fits, vectorised over frames.

Every function here works on a whole sequence at once: ``frames`` is an
``(F, N, 3)`` array and ``weights`` an ``(F, N)`` array, and the fitted
transform of frame ``f`` maps that frame onto the reference,

    reference ≈ frames[f] @ rotation[f].T + translation[f].

Two solvers fit one weighted least-squares problem:

``"kabsch"``
    The closed-form weighted Kabsch/Umeyama solution (SVD of the weighted
    cross-covariance, reflections excluded). Exact, no small-angle assumption.
``"linearised"``
    The paper's route (section 2.1): the rotation is linearised,
    ``R ≈ (I + [δ]×) R_k``, the linear system for ``δ`` is solved, and the
    estimate is refined by Gauss-Newton passes (the paper found two enough).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

SOLVERS = ("kabsch", "linearised")

#: Relative size of the second singular value of a point set below which the
#: set is taken as collinear (or a single point). :func:`spread_ratio` takes
#: the square root of an eigenvalue ratio, so it cannot resolve ratios below
#: about 1e-8; the limit sits well above that, where points within a
#: millionth of the set's size of a line leave the rotation about that line
#: undetermined in practice.
DEGENERACY_RATIO = 1e-6


def weighted_centroids(points: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted mean of each frame's points.

    Parameters
    ----------
    points : (F, N, 3) array
    weights : (F, N) array, non-negative, every row with a positive sum.

    Returns
    -------
    (F, 3) array
    """
    total = weights.sum(axis=1)
    return (weights[:, None, :] @ points)[:, 0, :] / total[:, None]


def _broadcast_reference(reference, n_frames):
    if reference.ndim == 2:
        return np.broadcast_to(reference, (n_frames,) + reference.shape)
    return reference


def kabsch(reference: np.ndarray, frames: np.ndarray, weights: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form weighted rigid fit of every frame onto the reference.

    Parameters
    ----------
    reference : (N, 3) or (F, N, 3) array, metres
    frames : (F, N, 3) array, metres, finite where ``weights > 0``
    weights : (F, N) array, non-negative; points of weight 0 may hold NaN

    Returns
    -------
    rotation : (F, 3, 3) array, proper rotations (det +1)
    translation : (F, 3) array, metres
    """
    weights = np.asarray(weights, dtype=float)
    source = _zero_where_unused(frames, weights)
    target = _zero_where_unused(reference, weights)
    total = weights.sum(axis=1)
    source_centre = (weights[:, None, :] @ source)[:, 0, :] / total[:, None]
    target_centre = (weights[:, None, :] @ target)[..., 0, :] / total[:, None]
    # Cross-covariance H = Σ w (x - cx)(y - cy)ᵀ; the fit is R = V diag(1, 1, d) Uᵀ.
    # Centre, then weight, then multiply: another order changes the last bits of every fit, and
    # with them the recorded measurements.
    weighted_source = (source - source_centre[:, None, :]) * weights[..., None]
    cross = weighted_source.transpose(0, 2, 1) @ (target - target_centre[:, None, :])
    u, _, vt = np.linalg.svd(cross)
    d = np.sign(np.linalg.det(vt.transpose(0, 2, 1) @ u.transpose(0, 2, 1)))
    d[d == 0] = 1.0
    correction = np.ones((len(d), 3))
    correction[:, 2] = d
    rotation = np.einsum("fji,fj,fkj->fik", vt, correction, u)
    translation = target_centre - np.einsum("fij,fj->fi", rotation, source_centre)
    return rotation, translation


def _zero_where_unused(points, weights):
    """``points`` (N, 3) or (F, N, 3) with 0 at points of weight 0 (which may hold NaN).

    Returned as given (not copied) when every coordinate is finite.
    """
    if np.isfinite(points).all():
        return points
    if points.ndim == 2:
        return np.where(np.isfinite(points), points, 0.0)
    return np.where((weights > 0)[..., None], points, 0.0)


def linearised(
    reference: np.ndarray,
    frames: np.ndarray,
    weights: ArrayLike,
    *,
    initial_rotation: np.ndarray | None = None,
    gauss_newton_iterations: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted rigid fit with a linearised rotation refined by Gauss-Newton.

    Each pass linearises the rotation about the current estimate ``R_k``,
    ``R ≈ exp([δ]×) R_k ≈ (I + [δ]×) R_k``, solves the weighted normal
    equations for the small rotation vector ``δ`` (3 × 3 per frame), and
    updates ``R_{k+1} = exp([δ]×) R_k``. The translation follows in closed
    form from the weighted centroids, so only the rotation is linearised.

    Parameters
    ----------
    reference : (N, 3) or (F, N, 3) array, metres
    frames : (F, N, 3) array, metres
    weights : (F, N) array, non-negative
    initial_rotation : (F, 3, 3) array, optional
        Where the linearisation starts; the identity by default (the paper's
        small-motion assumption).
    gauss_newton_iterations : int
        Number of linearise-and-solve passes (the paper: two are enough).

    Returns
    -------
    rotation : (F, 3, 3) array
    translation : (F, 3) array, metres
    """
    if int(gauss_newton_iterations) < 1:
        raise ValueError(
            f"gauss_newton_iterations={gauss_newton_iterations!r} must be at least 1; the paper uses 2"
        )
    n_frames = frames.shape[0]
    target = _broadcast_reference(reference, n_frames)
    used = weights > 0
    source = np.where(used[..., None], frames, 0.0)
    target = np.where(used[..., None], target, 0.0)
    source_centre = weighted_centroids(source, weights)
    target_centre = weighted_centroids(target, weights)
    source_c = source - source_centre[:, None, :]
    target_c = target - target_centre[:, None, :]
    if initial_rotation is None:
        rotation = np.broadcast_to(np.eye(3), (n_frames, 3, 3)).copy()
    else:
        rotation = np.array(initial_rotation, dtype=float, copy=True)
    eye = np.eye(3)
    for _ in range(int(gauss_newton_iterations)):
        rotated = np.einsum("fij,fnj->fni", rotation, source_c)
        # Minimise Σ w |y - p - δ × p|²: (Σ w (|p|² I - p pᵀ)) δ = Σ w p × y.
        squared = np.einsum("fn,fn->f", weights, np.einsum("fni,fni->fn", rotated, rotated))
        outer = np.einsum("fn,fni,fnj->fij", weights, rotated, rotated)
        normal = squared[:, None, None] * eye - outer
        rhs = np.einsum("fn,fni->fi", weights, np.cross(rotated, target_c))
        delta = np.linalg.solve(normal, rhs[..., None])[..., 0]
        rotation = Rotation.from_rotvec(delta).as_matrix() @ rotation
    translation = target_centre - np.einsum("fij,fj->fi", rotation, source_centre)
    return rotation, translation


def fit(
    reference: np.ndarray,
    frames: np.ndarray,
    weights: ArrayLike,
    *,
    solver: str = "kabsch",
    initial_rotation: np.ndarray | None = None,
    gauss_newton_iterations: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Dispatch one weighted rigid fit to the chosen solver (see module docs)."""
    if solver == "kabsch":
        return kabsch(reference, frames, weights)
    if solver == "linearised":
        return linearised(
            reference,
            frames,
            weights,
            initial_rotation=initial_rotation,
            gauss_newton_iterations=gauss_newton_iterations,
        )
    raise ValueError(f"solver={solver!r} is not known; use one of {SOLVERS}")


def apply(rotation: np.ndarray, translation: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Map frames into the reference pose: ``frames[f] @ rotation[f].T + translation[f]``.

    Parameters
    ----------
    rotation : (F, 3, 3) array
    translation : (F, 3) array
    frames : (F, N, 3) array

    Returns
    -------
    (F, N, 3) array (a new array)
    """
    return frames @ rotation.transpose(0, 2, 1) + translation[:, None, :]


def residual_norms(
    reference: np.ndarray, frames: np.ndarray, rotation: np.ndarray, translation: np.ndarray
) -> np.ndarray:
    """Euclidean distance of each point to the reference after the fit, ``(F, N)``."""
    mapped = apply(rotation, translation, frames)
    return np.linalg.norm(mapped - reference, axis=-1)


def spread_ratio(points: np.ndarray, weights: ArrayLike) -> np.ndarray:
    """Second over first singular value of each frame's weighted, centred point set.

    Close to zero when the points with positive weight are collinear or a
    single point, so no rotation can be fitted.

    Parameters
    ----------
    points : (N, 3) or (F, N, 3) array
    weights : (F, N) array, non-negative (only ``weights > 0`` matters)

    Returns
    -------
    (F,) array
    """
    mask = (np.asarray(weights) > 0).astype(float)
    points = np.asarray(points, dtype=float)
    if points.ndim == 2:
        # (3, N) rows of coordinates, shared by every frame
        rows = np.ascontiguousarray(np.where(np.isfinite(points), points, 0.0).T)[None]
    else:
        rows = np.ascontiguousarray(np.where(mask[..., None] > 0, points, 0.0).transpose(0, 2, 1))
    count = np.maximum(mask.sum(axis=1), 1.0)
    # One small matrix product per frame (rows never mix, whatever the batch).
    centre = (rows @ mask[:, :, None])[..., 0] / count[:, None]  # (F, 3)
    centred = rows - centre[:, :, None]
    centred *= mask[:, None, :]
    scatter = centred @ centred.transpose(0, 2, 1)
    singular = np.sqrt(np.clip(np.linalg.eigvalsh(scatter)[:, ::-1], 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(singular[:, 0] > 0, singular[:, 1] / singular[:, 0], 0.0)
    return ratio
