"""Facial deformation after rigid compensation (the paper's sections 2.3-2.4, Fig. 5-7).

Once the head motion is estimated, the deformation of frame ``f`` is the
compensated frame minus the reference. This module measures it per frame
(Fig. 5a), per vertex (the deformation map, Fig. 6), and decomposes it into
basis shapes by a singular value decomposition (Fig. 7). :func:`analyse`
compensates a generated talking face (:mod:`wcme.talking_face`) by WCME and
by predefined points, the starting point shared by the Fig. 5a, 5b, 6 and 7
notebooks.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .baselines import fit_points
from .estimator import ConvergenceWarning, estimate
from .motion import MotionEstimate
from .talking_face import TalkingFace


def compensated_deformation(reference: ArrayLike, frames: ArrayLike, result: MotionEstimate) -> np.ndarray:
    """Deformation left after removing the estimated rigid motion, ``(F, N, 3)``, metres.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array, metres
    result : MotionEstimate
        The rigid motion estimated from ``frames`` (any estimator).
    """
    reference = np.asarray(reference, float)
    compensated = result.compensate(frames)
    if compensated.shape[1:] != reference.shape:
        raise ValueError(
            f"reference of shape {reference.shape} does not match frames of shape "
            f"{compensated.shape}; pass the reference the motion was estimated against"
        )
    return compensated - reference[None]


def vertex_distances(deformation: ArrayLike) -> np.ndarray:
    """Euclidean length of each vertex's deformation, ``(F, N)``, metres (NaN where missing)."""
    deformation = np.asarray(deformation, float)
    if deformation.ndim != 3 or deformation.shape[2] != 3:
        raise ValueError(f"deformation has shape {deformation.shape}; it must be (F, N, 3)")
    return np.linalg.norm(deformation, axis=2)


def frame_distance_summary(deformation: ArrayLike) -> pd.DataFrame:
    """Maximum and mean vertex distance to the reference per frame (Fig. 5a), metres.

    Missing vertices (NaN) are skipped.
    """
    distances = vertex_distances(deformation)
    with np.errstate(invalid="ignore"):
        table = pd.DataFrame(
            {"max [m]": np.nanmax(distances, axis=1), "mean [m]": np.nanmean(distances, axis=1)}
        )
    table.index.name = "frame"
    return table


STATISTICS = ("mean", "rms", "max")


def deformation_map(deformation: ArrayLike, *, statistic: str = "mean", normalise: bool = True) -> np.ndarray:
    """Level of deformation of each vertex over the sequence (Fig. 6), ``(N,)``.

    Parameters
    ----------
    deformation : (F, N, 3) array, metres
    statistic : {"mean", "rms", "max"}
        How a vertex's distances over the frames are summarised (the paper
        does not say; the mean by default).
    normalise : bool
        Divide by the largest level so the map runs from 0 to 1, as in the
        paper's "normalized level of deformation"; otherwise metres.
    """
    if statistic not in STATISTICS:
        raise ValueError(f"statistic={statistic!r} is not known; use one of {STATISTICS}")
    distances = vertex_distances(deformation)
    with np.errstate(invalid="ignore"):
        if statistic == "mean":
            level = np.nanmean(distances, axis=0)
        elif statistic == "rms":
            level = np.sqrt(np.nanmean(distances**2, axis=0))
        else:
            level = np.nanmax(distances, axis=0)
    if normalise:
        top = np.nanmax(level)
        if not top > 0:
            raise ValueError(
                "the deformation is zero everywhere, so it cannot be normalised; pass normalise=False"
            )
        level = level / top
    return level


@dataclass(frozen=True)
class BasisShapes:
    """Eigen basis shapes of a deformation sequence.

    ``deformation[f] ≈ mean + Σ_k coefficients[f, k] · shapes[k]``

    Attributes
    ----------
    mean : (N, 3) array, metres (zeros when not centred)
    shapes : (K, N, 3) array
        Orthonormal basis shapes (as flattened vectors), most energy first.
    singular_values : (K,) array, metres
    coefficients : (F, K) array, metres
    centred : bool
    """

    mean: np.ndarray
    shapes: np.ndarray
    singular_values: np.ndarray
    coefficients: np.ndarray
    centred: bool

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        """Share of the total squared deformation each shape explains, ``(K,)``."""
        energy = self.singular_values**2
        return energy / energy.sum()

    def reconstruct(self, k: int) -> np.ndarray:
        """The sequence rebuilt from the first ``k`` shapes, ``(F, N, 3)``, metres."""
        k = int(k)
        if not 0 <= k <= self.shapes.shape[0]:
            raise ValueError(f"k={k} must lie between 0 and {self.shapes.shape[0]} (the rank)")
        flat = self.coefficients[:, :k] @ self.shapes[:k].reshape(k, self.mean.size)
        return self.mean[None] + flat.reshape((-1,) + self.mean.shape)


BASIS_METHODS = ("svd", "gram")


def basis_shapes(deformation: ArrayLike, *, centre: bool = False, method: str = "svd") -> BasisShapes:
    """Basis shapes of a deformation sequence by singular value decomposition.

    Parameters
    ----------
    deformation : (F, N, 3) array, metres, no NaN
    centre : bool
        Subtract the mean deformation first (PCA). The default, False,
        decomposes the deformation relative to the reference (neutral) shape
        itself, so ``k = 0`` is the neutral face.
    method : {"svd", "gram"}
        ``"svd"`` (default): LAPACK's SVD of the ``(F, 3N)`` matrix.
        ``"gram"``: eigen-decomposition of the smaller of its two Gram
        matrices, several times faster for thousands of frames; the shapes
        agree with the SVD's to round-off except for singular values below
        about 1e-7 of the largest, which are dropped (so the rank may be
        lower), and the reconstruction at full rank is still exact to
        round-off.
    """
    if method not in BASIS_METHODS:
        raise ValueError(f"method={method!r} is not known; use one of {BASIS_METHODS}")
    deformation = np.asarray(deformation, float)
    if deformation.ndim != 3 or deformation.shape[2] != 3:
        raise ValueError(f"deformation has shape {deformation.shape}; it must be (F, N, 3)")
    if not np.isfinite(deformation).all():
        raise ValueError(
            "deformation holds NaN (missing points); fill the gaps or drop those "
            "points before computing basis shapes"
        )
    n_frames, n_points, _ = deformation.shape
    flat = deformation.reshape(n_frames, -1)
    mean = flat.mean(axis=0) if centre else np.zeros(flat.shape[1])
    if method == "svd":
        u, s, vt = np.linalg.svd(flat - mean, full_matrices=False)
    else:
        u, s, vt = _gram_svd(flat - mean)
    return BasisShapes(
        mean=mean.reshape(n_points, 3),
        shapes=vt.reshape(-1, n_points, 3),
        singular_values=s,
        coefficients=u * s,
        centred=centre,
    )


def _gram_svd(matrix, relative_floor=1e-7):
    """Thin SVD of ``matrix`` from the eigen-decomposition of its smaller Gram matrix."""
    tall = matrix.shape[0] >= matrix.shape[1]
    work = matrix.T if tall else matrix  # rows <= columns
    eigenvalues, vectors = np.linalg.eigh(work @ work.T)
    order = np.argsort(eigenvalues)[::-1]
    eigenvalues, vectors = eigenvalues[order], vectors[:, order]
    singular = np.sqrt(np.clip(eigenvalues, 0.0, None))
    keep = singular > relative_floor * (singular[0] if singular.size else 0.0)
    singular, vectors = singular[keep], vectors[:, keep]
    other = (vectors.T @ work) / singular[:, None]  # orthonormal rows, round-off aside
    if tall:
        return other.T, singular, vectors.T
    return vectors, singular, other


def reconstruction_error(
    deformation: ArrayLike, basis: BasisShapes, ks: Iterable[int] | None = None
) -> pd.Series:
    """Mean reconstruction error per vertex for each number of shapes ``k`` (Fig. 7).

    The error of a vertex in a frame is the Euclidean distance between its
    deformation and the reconstruction; the mean runs over every vertex and
    frame of the sequence.

    Parameters
    ----------
    deformation : (F, N, 3) array, metres
    basis : BasisShapes
    ks : iterable of int, optional
        Default: every k from 0 to the rank.

    Returns
    -------
    pandas.Series indexed by k, metres.
    """
    deformation = np.asarray(deformation, float)
    rank = basis.shapes.shape[0]
    wanted = sorted({int(k) for k in (range(rank + 1) if ks is None else ks)})
    if wanted and not 0 <= wanted[0] <= wanted[-1] <= rank:
        raise ValueError(f"every k must lie between 0 and {rank} (the rank); got {wanted}")
    # Peel the shapes off block by block: residual_k2 = residual_k1 - C[:, k1:k2] @ S[k1:k2].
    flat_shapes = basis.shapes.reshape(rank, -1)
    residual = (deformation - basis.mean[None]).reshape(deformation.shape[0], -1)
    errors, done = {}, 0
    for k in wanted:
        if k > done:
            residual = residual - basis.coefficients[:, done:k] @ flat_shapes[done:k]
            done = k
        errors[k] = _mean_length(residual.reshape(deformation.shape))
    series = pd.Series(errors, name="mean error per vertex [m]")
    series.index.name = "k"
    return series


def reconstruction_error_at(deformation: ArrayLike, basis: BasisShapes, k: int) -> float:
    """Mean reconstruction error per vertex with the first ``k`` shapes, metres.

    The same number as ``reconstruction_error(deformation, basis, [k])``,
    computed directly from :meth:`BasisShapes.reconstruct` (cheaper for a
    single large ``k``).
    """
    deformation = np.asarray(deformation, float)
    return _mean_length(deformation - basis.reconstruct(k))


def _mean_length(vectors) -> float:
    """Mean Euclidean length of the 3-vectors of an ``(F, N, 3)`` array."""
    return float(np.sqrt(np.einsum("fni,fni->fn", vectors, vectors)).mean())


def first_k_below(deformation: ArrayLike, basis: BasisShapes, threshold: float) -> int | None:
    """Smallest number of shapes whose mean reconstruction error per vertex is below ``threshold``.

    Found by a doubling search over ``k`` (1, 2, 4, ...) and then bisection
    (the error falls with ``k``: each shape removes the largest remaining
    share of the squared error), so the cost grows with the answer, not with
    the rank.

    Parameters
    ----------
    deformation : (F, N, 3) array, metres
    basis : BasisShapes
    threshold : float, metres

    Returns
    -------
    int, or None when even the full rank does not get below ``threshold``.
    """
    if not threshold > 0:
        raise ValueError(f"threshold={threshold!r} must be a positive distance in metres")
    rank = basis.shapes.shape[0]
    if reconstruction_error_at(deformation, basis, 0) < threshold:
        return 0
    low, high = 0, 1
    while reconstruction_error_at(deformation, basis, high) >= threshold:
        if high == rank:
            return None
        low, high = high, min(2 * high, rank)
    while high - low > 1:  # error(low) >= threshold > error(high)
        middle = (low + high) // 2
        if reconstruction_error_at(deformation, basis, middle) < threshold:
            high = middle
        else:
            low = middle
    return high


def region_summary(values: ArrayLike, regions: Mapping[str, ArrayLike]) -> pd.DataFrame:
    """Mean and maximum of per-vertex ``values`` in each region.

    Parameters
    ----------
    values : (N,) array
        E.g. a deformation map.
    regions : dict of name -> (N,) bool array

    Returns
    -------
    pandas.DataFrame indexed by region, columns ``mean``, ``max``, ``vertices``.
    """
    values = np.asarray(values, float)
    rows = {}
    for name, mask in regions.items():
        mask = np.asarray(mask, bool)
        if mask.shape != values.shape:
            raise ValueError(
                f"region {name!r} has a mask of shape {mask.shape}; it must match "
                f"the values' shape {values.shape}"
            )
        chosen = values[mask]
        rows[name] = dict(
            mean=float(np.nanmean(chosen)) if chosen.size else np.nan,
            max=float(np.nanmax(chosen)) if chosen.size else np.nan,
            vertices=int(mask.sum()),
        )
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "region"
    return table


# Compensating a talking face: the analysis shared by the Fig. 5a, 5b, 6 and 7 notebooks


@dataclass(frozen=True)
class CompensatedSequence:
    """A talking-face sequence with its rigid motion removed by WCME and by predefined points.

    Attributes
    ----------
    sequence : TalkingFace
    wcme : MotionEstimate
        WCME with the reference = frame 0.
    predefined : MotionEstimate
        Least squares on the predefined points (``predefined_mask``).
    predefined_mask : (N,) bool array
    deformation : (F, N, 3) array, metres
        What is left after WCME's compensation (deformation and noise).
    predefined_deformation : (F, N, 3) array, metres
        The same after the predefined-points compensation.
    """

    sequence: TalkingFace
    wcme: MotionEstimate
    predefined: MotionEstimate
    predefined_mask: np.ndarray
    deformation: np.ndarray
    predefined_deformation: np.ndarray


def analyse(
    sequence: TalkingFace, *, predefined_regions: tuple[str, ...] = ("forehead",), **estimate_options
) -> CompensatedSequence:
    """Compensate the head motion of ``sequence`` with WCME and with predefined points.

    Parameters
    ----------
    sequence : TalkingFace
    predefined_regions : tuple of str
        Regions whose vertices form the predefined rigid set (default the
        forehead, the usual choice for skull-fixed points).
    **estimate_options
        Passed to :func:`wcme.estimate` (paper defaults otherwise). Frames
        that reach the iteration cap are not warned about here; they are in
        ``result.wcme.converged``.

    Returns
    -------
    CompensatedSequence
        Both estimates and the ``(F, N, 3)`` deformation each leaves, metres.
    """
    mask = sequence.face.mask(*predefined_regions)
    with warnings.catch_warnings():
        # Frames that reach the iteration cap are reported in wcme.converged instead.
        warnings.simplefilter("ignore", ConvergenceWarning)
        wcme_result = estimate(sequence.reference, sequence.frames, **estimate_options)
    predefined = fit_points(sequence.reference, sequence.frames, mask)
    return CompensatedSequence(
        sequence=sequence,
        wcme=wcme_result,
        predefined=predefined,
        predefined_mask=mask,
        deformation=compensated_deformation(sequence.reference, sequence.frames, wcme_result),
        predefined_deformation=compensated_deformation(sequence.reference, sequence.frames, predefined),
    )
