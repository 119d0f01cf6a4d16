"""Beyond the paper: WCME that decides which points are rigid from the whole sequence.

Per-frame WCME (:func:`wcme.estimate`, the paper's section 2.1) judges each
point by one frame's residual against twice that frame's mean residual. A
point displaced by only a few noise levels looks like noise there and stays
rigid, and the band of such points biases the fit (on the default synthetic
test rot x is about 3× the truly-rigid fit's error). Over a sequence the two
differ: a point that deforms has a residual that follows the deformation in
time and across neighbouring points, while noise is independent from frame
to frame and from point to point.

:func:`estimate_sequence` offers two methods built on this.

``method="energy"`` (the default): one choice of rigid points for the whole
sequence, by a test of each point's residual against its own noise.

1. **First pass**: per-frame WCME on the raw frames (:func:`wcme.estimate`).
2. **Residuals**: every frame mapped into the reference pose with the current
   motion, minus the reference, minus each point's mean over the frames (the
   reference's own noise and any constant offset): a ``(F, 3N)`` matrix.
3. **Leading temporal components**: the left singular vectors of that
   matrix after each frame's best infinitesimal rigid motion (the six fields
   ``t + ω × v`` over all points) is projected out, so that a pose error of
   the current fit, which every rigid point shares, is not taken for
   deformation. They are found by a randomized range finder
   (:func:`leading_components`), and kept when their singular value exceeds
   the hard threshold of Gavish and Donoho for *known* noise ("The optimal
   hard threshold for singular values is 4/√3", IEEE Trans. Inf. Theory 60,
   2014), ``λ*(β) · √n · σ``, with the noise level ``σ`` estimated from the
   energy outside the ``K = max_components`` strongest components, per
   degree of freedom left: ``σ² = E_out / ((F - 1 - K)(3N - 6 - K))``, since
   each point's mean over the frames is taken out (``F - K`` for whitened
   frames, ``noise_order > 0``, which are not centred again).
4. **Statistic and cut** (:func:`energy_statistic`): for each point, the
   energy of its residual in the ``k`` kept components, over ``3k``,
   divided by its energy outside them, over ``3 (F_n - 1 - k)`` (``F_n`` the
   frames where it is present): its own noise level estimated from its own
   data. Before the energy is measured, the part of each component that is
   a pose error of the current fit (a rigid field ``t + ω × v``, fitted to
   the points taken as rigid) is removed from every point; the points taken
   as rigid start as the half of the points with the lowest statistics,
   refined until that half no longer changes (the concentration steps of
   least trimmed squares), then as the points below the cut, until those no
   longer change. For a rigid point with white noise of any level,
   isotropic or not between points, the statistic is an F ratio with
   ``(3k, 3 (F_n - 1 - k))`` degrees of freedom. **The cut is where that
   noise-only distribution ends** for ``N`` points: its upper
   ``false_rejections / N`` quantile (by default ``0.1 / N``: of ``N``
   rigid points, 0.1 are expected beyond it). Points beyond the cut are
   deforming, the rest rigid.
5. **Refit and iterate**: least squares on the raw frames on the rigid
   points (the oracle's estimator on the chosen set), then steps 2-5 again
   from that motion, until the set no longer changes (at most ``rounds``
   times, default 5). A first pass far off (handle offsets straight out of the
   plane make per-frame WCME tens of times the oracle) makes the pose error of
   step 4 large, and the concentration steps from every point can settle on a
   mix of rigid and deforming points; hence, by default
   (``pose_search="elemental"``), step 4 also starts from random sets of three
   points, as many as make missing every set of rigid points no likelier than
   the cut's own error rate when half of the points deform
   (:func:`elemental_start_count`), and keeps the start that leaves the most
   points below the cut. A point near the cut can then enter and leave the set
   in alternate rounds; the rounds also stop when the set below the cut
   repeats that of an earlier round (after the refit on it; not the floor's
   set when the data reject the noise model, which is no verdict of the
   test). ``pose_search="half"`` is the earlier search (the two starts only,
   and no stop at a cycle).

When fewer points than the floor fall below the cut, the data reject the
noise model (no point looks like noise), and by default the result is
that of ``method="denoised"`` instead (``on_rejection``).

No number in this chain is set by hand: the component threshold follows
from the estimated noise level, the cut from the F distribution that
the noise model gives, at the stated error rate, and the number of elemental
starts from the same error rate and the assumption that at most half of the
points deform. The floor: never fewer
than ``min_rigid`` points (the lowest statistics are kept if the cut would
leave fewer), and a frame with fewer than three usable chosen points, or
collinear ones, keeps its first-pass motion (``floor_hit``).

What it assumes, and where that fails: the noise is independent from frame
to frame and from point to point, and some points move with the head alone
(a tracker that smooths its tracks puts noise into the slow components, and
skin that slides over the skull moves every marker a little; either makes
the F ratio of every point too large and the cut rejects them all,
measured on real faces in ``beyond_sequence_real``); a point is rigid or deforming
for the whole sequence (a point rigid in the pauses and moving in the words
is dropped from all frames); and no more than about half of the points
deform (the start of step 4).

``method="denoised"``: the points chosen frame by frame on denoised frames,
in three steps:

1. **First pass**: per-frame WCME on the raw frames (:func:`wcme.estimate`).
2. **Denoise the compensated sequence**: each frame is mapped into the
   reference pose with the first-pass motion; the displacement of every point
   from the reference, minus its constant part over the sequence (the
   reference's own noise, ``offset``), is a ``(F, 3N)`` matrix. Deformation is
   of low rank (a few basis shapes times their time courses, the paper's
   Fig. 7) and so is the first pass's pose error (six rigid-motion patterns);
   white noise is spread over all singular values. A truncated SVD keeps the
   ``rank`` strongest components, by default those above the hard threshold
   of Gavish and Donoho (cited above) for noise of unknown level,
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

Why this design of ``method="denoised"`` and not the alternatives tried while building it (the notebook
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
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike
from scipy import linalg, stats
from scipy.ndimage import uniform_filter1d

from . import motion as _motion
from . import rigid as _rigid
from .estimator import (
    ConvergenceWarning,
    estimate_with,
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
from .options import (
    DEFAULT_ACCELERATION,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_MIN_RIGID,
    DEFAULT_POWER,
    DEFAULT_TOL,
    WeightOptions,
    _is_count,
    check_options,
)

#: The ways :func:`estimate_sequence` chooses the rigid points (see the module notes).
METHODS = ("energy", "denoised")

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


def rigid_motion_fields(reference: ArrayLike) -> np.ndarray:
    """Orthonormal basis of the infinitesimal rigid motions of a point set.

    The six fields ``t + ω × (v - centroid)`` (three translations, three
    rotations) evaluated at every point, flattened to ``3N`` coordinates and
    orthonormalised. A residual that is one of these fields in a frame is a
    pose error of that frame's fit, not deformation.

    Parameters
    ----------
    reference : (N, 3) array, metres; NaN rows count as zero (no field there)

    Returns
    -------
    (3N, 6) array with orthonormal columns.
    """
    points = np.asarray(reference, dtype=float)
    present = np.isfinite(points).all(axis=1)
    centred = np.where(present[:, None], points - np.nanmean(points[present], axis=0), 0.0)
    fields = np.zeros((points.shape[0], 3, 6))
    fields[present, :, :3] = np.eye(3)
    x, y, z = centred.T
    # ω × c for ω = e_x, e_y, e_z: (0, -z, y), (z, 0, -x), (-y, x, 0)
    fields[:, 1, 3], fields[:, 2, 3] = -z, y
    fields[:, 0, 4], fields[:, 2, 4] = z, -x
    fields[:, 0, 5], fields[:, 1, 5] = -y, x
    basis, _ = np.linalg.qr(fields.reshape(-1, 6))
    return basis


def gavish_donoho_known_noise_factor(beta: float) -> float:
    """``λ*(β)`` of the Gavish-Donoho hard threshold ``λ*(β) √n σ`` for noise of known level σ.

    ``β = m / n ≤ 1`` is the aspect ratio of the ``m × n`` matrix;
    ``λ*(β) = √(2(β + 1) + 8β / (β + 1 + √(β² + 14β + 1)))`` (4/√3 for a square matrix).
    """
    return float(np.sqrt(2 * (beta + 1) + 8 * beta / (beta + 1 + np.sqrt(beta**2 + 14 * beta + 1))))


def leading_components(
    matrix: np.ndarray, max_components: int, *, seed: int = 0, power_iterations: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """The strongest left singular vectors and singular values, by a randomized range finder.

    Halko, Martinsson and Tropp ("Finding structure with randomness", SIAM Review 53, 2011):
    the range of ``matrix @ Ω`` for a Gaussian ``Ω`` with ``max_components + 8`` columns,
    sharpened by ``power_iterations`` products with ``matrix @ matrix.T``, then an exact SVD
    of the small projected matrix. ``Ω`` comes from ``numpy.random.default_rng(seed)``, so
    the result is reproducible.

    Parameters
    ----------
    matrix : (F, D) array
    max_components : int, at least 1

    Returns
    -------
    vectors : (F, K) array, orthonormal columns, ``K = min(max_components, F, D)``
    values : (K,) array, descending
    """
    n_rows, n_columns = matrix.shape
    wanted = int(min(max_components, n_rows, n_columns))
    sketch = min(wanted + 8, n_rows, n_columns)
    omega = np.random.default_rng(seed).standard_normal((n_columns, sketch))
    basis, _ = np.linalg.qr(matrix @ omega)
    for _ in range(int(power_iterations)):
        basis, _ = np.linalg.qr(matrix @ (matrix.T @ basis))
    small_u, values, _ = np.linalg.svd(basis.T @ matrix, full_matrices=False)
    return basis @ small_u[:, :wanted], values[:wanted]


#: How :func:`energy_statistic` searches for the points the pose error is fitted to (``pose_search``).
POSE_SEARCHES = ("elemental", "half")

#: Default of ``pose_search``: the two starts of ``"half"`` and random elemental starts.
DEFAULT_POSE_SEARCH = "elemental"

#: Points that determine a rigid field ``t + ω × v`` (six unknowns, three coordinates a point;
#: two points leave the rotation about the line through them free).
ELEMENTAL_SIZE = 3

#: Share of deforming points the elemental starts are counted for: the method assumes no more
#: than about half of the points deform (the start of the search is the better half).
ELEMENTAL_CONTAMINATION = 0.5


def elemental_start_count(n_points: int, false_rejections: float) -> int:
    """Random elemental starts of ``pose_search="elemental"`` for ``n_points`` judged points.

    The count ``m`` for which all ``m`` random sets of :data:`ELEMENTAL_SIZE` points
    hold a deforming point with no more probability than the cut rejects a rigid point,
    ``false_rejections / n_points``, when a share :data:`ELEMENTAL_CONTAMINATION` of the
    points deforms: ``m = ⌈log(false_rejections / n_points) / log(1 - (1 - ε)^3)⌉``
    (the count of random starts of RANSAC and FAST-LTS), at least 1.
    """
    miss = false_rejections / max(int(n_points), 1)
    clean = (1.0 - ELEMENTAL_CONTAMINATION) ** ELEMENTAL_SIZE
    if miss >= 1.0:
        return 1
    return max(1, int(np.ceil(np.log(miss) / np.log1p(-clean))))


def elemental_sets(candidates: np.ndarray, n_points: int, count: int, seed: int) -> np.ndarray:
    """``count`` random sets of :data:`ELEMENTAL_SIZE` distinct points among ``candidates``.

    Returns a ``(count, n_points)`` bool array, a set a row, drawn (without
    replacement within a set) by a generator seeded from ``(seed, 1)``, so the
    range finder's seed also fixes the elemental starts.
    """
    generator = np.random.default_rng((int(seed), 1))
    sets = np.zeros((count, n_points), bool)
    for row in sets:
        row[generator.choice(candidates, ELEMENTAL_SIZE, replace=False)] = True
    return sets


@dataclasses.dataclass(frozen=True)
class EnergyTest:
    """The per-point test of :func:`energy_statistic` on one sequence.

    Attributes
    ----------
    statistic : (N,) array
        Each point's F ratio (NaN for a point with too few frames to be judged).
    cut : (N,) array
        Where the noise-only distribution of each point's statistic ends (its
        degrees of freedom depend on the frames where it is present); NaN
        where it cannot be judged, infinite if ``components`` is 0.
    components : int
        Temporal components above the noise threshold.
    noise_level : float, metres
        The noise level (per coordinate) that threshold was computed from.
    degrees_of_freedom : (N, 2) array
        Numerator and denominator degrees of freedom of each point's F ratio.
    """

    statistic: np.ndarray
    cut: np.ndarray
    components: int
    noise_level: float
    degrees_of_freedom: np.ndarray

    @property
    def deforming(self) -> np.ndarray:
        """(N,) bool: points whose statistic is beyond the cut."""
        return np.nan_to_num(self.statistic, nan=np.inf) > np.nan_to_num(self.cut, nan=-np.inf)


def energy_statistic(
    residuals: np.ndarray,
    missing: np.ndarray,
    fields: np.ndarray,
    *,
    max_components: int = 16,
    false_rejections: float = 1.0,
    noise_order: int = 0,
    remove_pose: bool = True,
    pose_iterations: int = 50,
    min_points: int = 3,
    seed: int = 0,
    pose_search: str = DEFAULT_POSE_SEARCH,
) -> EnergyTest:
    """Per-point energy in the leading temporal components over its noise level, and the cut.

    See the module notes (``method="energy"``, steps 2-4) for the rule.

    Parameters
    ----------
    residuals : (F, N, 3) array, metres
        Compensated frames minus the reference (any value where ``missing``).
    missing : (F, N) bool array
    fields : (3N, 6) array
        :func:`rigid_motion_fields` of the reference, projected out of every
        frame before the temporal components are found.
    max_components : int
        Most temporal components looked for; the noise level is taken from
        the energy outside them.
    false_rejections : float
        Expected number of rigid points beyond the cut under the noise model
        (the cut is the F distribution's upper ``false_rejections / N`` quantile).
    noise_order : int
        0 (default): the noise is white in time. ``p > 0``: one
        autoregressive process of order ``p`` for the noise of every point,
        fitted (Yule-Walker, pooled over all points) to what the leading
        components leave, and every point's residual passed through its
        inverse filter before the test. A whitened frame needs the ``p``
        frames before it: the first ``p`` frames are lost, and so, for each
        point, the ``p`` frames after each of its missing samples (they count
        neither in its energy nor in its degrees of freedom).
    remove_pose : bool
        True (default): the part of the leading components that is a pose
        error of the current fit (per component, a rigid field ``t + ω × v``
        fitted by least squares to the points taken as rigid) is removed from
        every point before its energy is measured. The points taken as rigid
        start as the half with the lowest statistics, updated until that
        half no longer changes, then as those below the cut, until they no
        longer change (in all at most ``pose_iterations`` updates, never
        fewer than ``min_points``). False: the energy of the residual as it
        is.
    pose_iterations, min_points : int
        See ``remove_pose``.
    seed : int
        Seed of the range finder's random matrix (:func:`leading_components`) and of the
        elemental starts (``pose_search``).
    pose_search : {"elemental", "half"}
        Where the search for the points taken as rigid (``remove_pose``) starts; of
        all starts, the one that leaves the most points below the cut is kept (the
        first on a tie). ``"half"``: two starts, every point (then trimmed to the
        better half) and the points below the cut as the current fit stands. The
        concentration steps find a local optimum only: when the current fit is far
        off and the deforming points move nearly as one rigid body (offsets straight
        out of the plane), the pose error fitted to every point is a mixture, and its
        better half mixes rigid and deforming points. ``"elemental"`` (default): those
        two, then :func:`elemental_start_count` starts from random sets of three
        judged points (FAST-LTS's elemental starts; Rousseeuw and Van Driessen,
        "Computing LTS regression for large data sets", Data Min. Knowl. Disc. 12,
        2006), as many as make missing every set of rigid points no likelier than
        the cut's error rate.

    Returns
    -------
    EnergyTest
    """
    if pose_search not in POSE_SEARCHES:
        raise ValueError(f"pose_search={pose_search!r} is not known; use one of {POSE_SEARCHES}")
    n_frames, n_points = missing.shape
    present = ~missing
    counts = present.sum(axis=0)
    if present.all():
        values = residuals - residuals.mean(axis=0)
    else:
        values = np.where(present[..., None], residuals, 0.0)
        mean = values.sum(axis=0) / np.maximum(counts, 1)[:, None]
        values = np.where(present[..., None], values - mean, 0.0)
    matrix = values.reshape(n_frames, 3 * n_points)
    projected = matrix - (matrix @ fields) @ fields.T
    looked_for = int(max(1, min(max_components, n_frames - 2, 3 * n_points - 7)))
    vectors, singular = leading_components(projected, looked_for, seed=seed)
    # each point's mean over the frames is taken out: a column has F - 1 degrees of freedom
    frame_dof = n_frames - 1
    if noise_order > 0:
        # the noise model: one autoregressive process of order p for every point's noise, fitted
        # (Yule-Walker) to what the leading components leave; its inverse filter whitens all
        noise = projected - vectors @ (vectors.T @ projected)
        autocovariance = np.array(
            [np.einsum("ij,ij->", noise[lag:], noise[: n_frames - lag]) for lag in range(noise_order + 1)]
        )
        coefficients = linalg.solve_toeplitz(autocovariance[:-1], autocovariance[1:])
        whitened = matrix[noise_order:].copy()
        for lag, coefficient in enumerate(coefficients, start=1):
            whitened -= coefficient * matrix[noise_order - lag : n_frames - lag]
        keep = present[noise_order:]
        for lag in range(1, noise_order + 1):
            keep = keep & present[noise_order - lag : n_frames - lag]
        # a frame whose filter reaches a missing sample is lost: it counts neither in the
        # point's energy nor in its degrees of freedom
        matrix = np.where(np.repeat(keep, 3, axis=1), whitened, 0.0)
        values = matrix.reshape(-1, n_points, 3)
        counts = keep.sum(axis=0)
        n_frames = matrix.shape[0]
        projected = matrix - (matrix @ fields) @ fields.T
        looked_for = int(max(1, min(max_components, n_frames - 2, 3 * n_points - 7)))
        vectors, singular = leading_components(projected, looked_for, seed=seed)
        frame_dof = n_frames  # the filtered frames are not centred again
    total = float(np.einsum("ij,ij->", projected, projected))
    small, large = sorted((n_frames, 3 * n_points - 6))
    outside = max(total - float(np.sum(singular**2)), 0.0)
    noise_level = float(np.sqrt(outside / max((frame_dof - looked_for) * (3 * n_points - 6 - looked_for), 1)))
    threshold = gavish_donoho_known_noise_factor(small / large) * np.sqrt(large) * noise_level
    components = int(np.count_nonzero(singular > threshold))
    numerator = np.full(n_points, 3.0 * components)
    denominator = 3.0 * (counts - 1 - components)
    degrees = np.stack([numerator, denominator], axis=1)
    if components == 0:
        return EnergyTest(np.zeros(n_points), np.full(n_points, np.inf), 0, noise_level, degrees)
    inside = (vectors[:, :components].T @ matrix).reshape(components, 3 * n_points).T  # (3N, k)
    outside_energy = np.einsum("fnc,fnc->n", values, values) - np.einsum(
        "nck,nck->n", inside.reshape(n_points, 3, components), inside.reshape(n_points, 3, components)
    )
    judged = (denominator > 0) & (outside_energy > 0)
    cut = np.full(n_points, np.nan)
    cut[judged] = stats.f.isf(false_rejections / n_points, numerator[judged], denominator[judged])
    shape = (n_points, 3, components)

    def statistics(rigid):
        """Each point's F ratio, with the pose error fitted to ``rigid`` removed (if asked)."""
        deviation = inside
        if remove_pose and rigid is not None:
            # the pose error of the current fit, per component: a rigid field fitted to the points
            # taken as rigid, and removed from every point
            rows = np.repeat(rigid, 3)
            pose, *_ = np.linalg.lstsq(fields[rows], inside[rows], rcond=None)
            deviation = inside - fields @ pose
        energy = np.einsum("nck,nck->n", deviation.reshape(shape), deviation.reshape(shape))
        values = np.full(n_points, np.nan)
        values[judged] = (energy[judged] / numerator[judged]) / (outside_energy[judged] / denominator[judged])
        return values

    if remove_pose and pose_search == "elemental":
        # the same fit through the normal equations, summed from each point's own 6 x 6 block,
        # for many sets at once, and each point's energy as a quadratic form in the pose: the
        # elemental starts (the best one's set is settled again by ``statistics``)
        point_fields = fields.reshape(n_points, 3, 6)
        blocks = np.einsum("nci,ncj->nij", point_fields, point_fields).reshape(n_points, 36)
        moments = np.einsum("nci,nck->nik", point_fields, inside.reshape(shape)).reshape(n_points, -1)
        inside_energy = np.einsum("nck,nck->n", inside.reshape(shape), inside.reshape(shape))
        noise_energy = np.where(judged, outside_energy / np.where(judged, denominator, 1.0), np.nan)

    def many_statistics(rigid):
        """:func:`statistics` of each row of ``rigid`` (S, N) by the normal equations."""
        weights = rigid.astype(float)
        gram = (weights @ blocks).reshape(-1, 6, 6)
        moment = (weights @ moments).reshape(-1, 6, components)
        try:
            pose = np.linalg.solve(gram, moment)  # (S, 6, k)
        except np.linalg.LinAlgError:  # a collinear set leaves a field free
            pose = np.linalg.pinv(gram) @ moment
        # |inside_n - F_n pose|^2 = |inside_n|^2 - 2 pose . F_n' inside_n + pose' F_n' F_n pose
        cross = pose.reshape(-1, 6 * components) @ moments.T
        square = (pose @ pose.transpose(0, 2, 1)).reshape(-1, 36) @ blocks.T
        energy = np.maximum(inside_energy - 2 * cross + square, 0.0)
        return (energy / numerator) / noise_energy

    def many_lowest(values, count):
        chosen = np.zeros(values.shape, bool)
        order = np.argpartition(np.where(judged, values, np.inf), count - 1, axis=1)[:, :count]
        np.put_along_axis(chosen, order, True, axis=1)
        return chosen

    def settle_many(rigid):
        """:func:`settle` of every row of ``rigid`` at once (each trimmed first); the best row's
        points taken as rigid (the most below the cut, the first on a tie)."""
        half = int(np.ceil(judged.sum() / 2))
        trimming = np.full(rigid.shape[0], half >= min_points)
        done = np.zeros(rigid.shape[0], bool)
        values = many_statistics(rigid)
        for _ in range(int(pose_iterations)):
            # starts that have reached the same set go on as one (the first of them)
            keys = np.packbits(np.column_stack([rigid, trimming, done]), axis=1)
            first = np.array(
                sorted({row.tobytes(): i for i, row in reversed(list(enumerate(keys)))}.values())
            )
            rigid, trimming, done, values = rigid[first], trimming[first], done[first], values[first]
            below = judged & (values <= cut)
            few = below.sum(axis=1) < min_points
            if few.any():  # too few for a pose: the lowest statistics
                below[few] = many_lowest(values[few], min_points)
            new = below
            if trimming.any():
                new[trimming] = many_lowest(values[trimming], half)
            unchanged = (new == rigid).all(axis=1)
            done |= ~trimming & unchanged
            trimming &= ~unchanged
            if done.all():
                break
            rigid[~done] = new[~done]
            values[~done] = many_statistics(rigid[~done])
        counts = (judged & (values <= cut)).sum(axis=1)
        return rigid[int(np.argmax(counts))]

    def lowest(values, count):
        chosen = np.zeros(n_points, bool)
        chosen[np.argsort(np.where(judged, values, np.inf))[:count]] = True
        return chosen

    def settle(rigid, trimming):
        """Update the points taken as rigid until they no longer change; their statistics."""
        half = int(np.ceil(judged.sum() / 2))
        trimming = trimming and half >= min_points
        values = statistics(rigid)
        for _ in range(int(pose_iterations)):
            if trimming:  # first the half with the lowest statistics (C-steps), then the cut
                new = lowest(values, half)
                trimming = not (new == rigid).all()
            else:
                new = judged & (values <= cut)
                if new.sum() < min_points:  # too few for a pose: the lowest statistics
                    new = lowest(values, min_points)
                if (new == rigid).all():
                    break
            rigid = new
            values = statistics(rigid)
        return values, int(np.count_nonzero(judged & (values <= cut)))

    raw = statistics(None)
    if not remove_pose:
        statistic = raw
    else:
        # two starts, and the one that leaves more points below the cut: every point (its pose
        # fit then trimmed to the better half), and the points below the cut as the current fit
        # stands (for a fit already close, whose pose error is then close to zero)
        trusting = judged & (raw <= cut)
        starts = [(judged.copy(), True)]
        if trusting.sum() >= min_points:
            starts.append((trusting, False))
        settled = [settle(rigid, trimming) for rigid, trimming in starts]
        candidates = np.flatnonzero(judged)
        if pose_search == "elemental" and candidates.size > ELEMENTAL_SIZE:
            # random elemental sets (FAST-LTS): with enough of them, one holds rigid points only;
            # the best is settled again by the same fit as the other starts
            count = elemental_start_count(candidates.size, false_rejections)
            elemental = elemental_sets(candidates, n_points, count, seed)
            settled.append(settle(settle_many(elemental), False))
        statistic = max(settled, key=lambda result: result[1])[0]
    return EnergyTest(statistic, cut, components, noise_level, degrees)


#: Default of ``method``: one choice of rigid points for the whole sequence by the energy test.
DEFAULT_METHOD = "energy"

#: Default of ``rounds`` (``"energy"``): a cap on the cost, not tuned.
DEFAULT_ROUNDS = 5

#: Default of ``max_components`` (``"energy"``): far more than the components above the noise
#: threshold in any data of the workbook.
DEFAULT_MAX_COMPONENTS = 16

#: Default of ``false_rejections`` (``"energy"``), chosen in the notebook ``beyond_sequence``.
DEFAULT_FALSE_REJECTIONS = 0.1

#: Default of ``noise_order`` (``"energy"``): white noise.
DEFAULT_NOISE_ORDER = 0

#: Default of ``remove_pose`` (``"energy"``).
DEFAULT_REMOVE_POSE = True

#: What ``"energy"`` can do when the data reject its noise model (``on_rejection``).
ON_REJECTIONS = ("denoised", "floor")

#: Default of ``on_rejection``: answer with ``method="denoised"``.
DEFAULT_ON_REJECTION = "denoised"

#: Default of ``rank`` (``"denoised"``): the Gavish-Donoho threshold.
DEFAULT_RANK = "auto"

#: Default of ``offset`` (``"denoised"``).
DEFAULT_OFFSET = "median"

#: Default of ``final_fit`` (``"denoised"``).
DEFAULT_FINAL_FIT = "trimmed"

#: Default of ``trim_factor`` (``"denoised"``): :data:`MAXWELL_Q999_OVER_MEDIAN`.
DEFAULT_TRIM_FACTOR = MAXWELL_Q999_OVER_MEDIAN

#: Default of ``trim_iterations`` (``"denoised"``).
DEFAULT_TRIM_ITERATIONS = 10

#: Default of ``passes`` (``"denoised"``), chosen in the notebook ``beyond_sequence``.
DEFAULT_PASSES = 1

#: Default of ``smooth_frames`` (``"denoised"``), chosen with ``passes``.
DEFAULT_SMOOTH_FRAMES = 5

#: The options of ``method="energy"`` a sequence estimate records, in order.
ENERGY_OPTIONS = (
    "method",
    "rounds",
    "max_components",
    "false_rejections",
    "noise_order",
    "remove_pose",
    "pose_search",
)

#: The options of ``method="denoised"`` a sequence estimate records, in order.
DENOISED_OPTIONS = (
    "method",
    "rank",
    "offset",
    "final_fit",
    "trim_factor",
    "trim_iterations",
    "passes",
    "smooth_frames",
)

#: The weight-loop options a sequence estimate records beside its own (the others keep their defaults).
RECORDED_WEIGHT_OPTIONS = ("power", "tol", "max_iterations", "min_rigid", "acceleration")


def _whole_at_least(value, least: int) -> bool:
    """Whether ``value`` is an int (Python or NumPy, not a bool) of at least ``least``."""
    return _is_count(value) and value >= least


@dataclasses.dataclass(frozen=True)
class SequenceOptions(Mapping):
    """The options of one run of :func:`estimate_sequence`, checked.

    Frozen, and a read-only mapping over what the run records: the options
    of its method (:data:`ENERGY_OPTIONS` or :data:`DENOISED_OPTIONS`) and
    the weight loop's :data:`RECORDED_WEIGHT_OPTIONS` (``options["power"]``,
    ``options["final_fit"]``). The attributes, their defaults (the
    ``DEFAULT_*`` constants of this module) and meanings are the parameters
    of :func:`estimate_sequence`; ``weight_options`` is the
    :class:`wcme.options.WeightOptions` of every WCME pass.

    It holds inputs only; what a run found (the energy test, the points
    chosen per round, the fallback ...) is its :class:`SequenceOutcome`.

    Raises
    ------
    ValueError
        A one-line reason naming the bad option.
    """

    method: str = DEFAULT_METHOD
    rounds: int = DEFAULT_ROUNDS
    max_components: int = DEFAULT_MAX_COMPONENTS
    false_rejections: float = DEFAULT_FALSE_REJECTIONS
    noise_order: int = DEFAULT_NOISE_ORDER
    remove_pose: bool = DEFAULT_REMOVE_POSE
    pose_search: str = DEFAULT_POSE_SEARCH
    on_rejection: str = DEFAULT_ON_REJECTION
    rank: int | str = DEFAULT_RANK
    offset: str = DEFAULT_OFFSET
    final_fit: str = DEFAULT_FINAL_FIT
    trim_factor: float = DEFAULT_TRIM_FACTOR
    trim_iterations: int = DEFAULT_TRIM_ITERATIONS
    passes: int = DEFAULT_PASSES
    smooth_frames: int = DEFAULT_SMOOTH_FRAMES
    weight_options: WeightOptions = dataclasses.field(default_factory=WeightOptions)

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method={self.method!r} is not known; use one of {METHODS}")
        if self.pose_search not in POSE_SEARCHES:
            raise ValueError(f"pose_search={self.pose_search!r} is not known; use one of {POSE_SEARCHES}")
        if self.on_rejection not in ON_REJECTIONS:
            raise ValueError(f"on_rejection={self.on_rejection!r} is not known; use 'denoised' or 'floor'")
        for name, value in (("rounds", self.rounds), ("max_components", self.max_components)):
            if not _whole_at_least(value, 1):
                raise ValueError(f"{name}={value!r} must be a whole number >= 1")
        if not _whole_at_least(self.noise_order, 0):
            raise ValueError(f"noise_order={self.noise_order!r} must be a whole number >= 0 (0: white noise)")
        if not (np.isfinite(self.false_rejections) and self.false_rejections > 0):
            raise ValueError(
                f"false_rejections={self.false_rejections!r} must be a positive, finite expected count of "
                f"rigid points beyond the cut (default {DEFAULT_FALSE_REJECTIONS})"
            )
        rank = self.rank
        if not (
            rank == "auto"
            or (isinstance(rank, (int, np.integer)) and not isinstance(rank, bool) and rank >= 1)
        ):
            raise ValueError(
                f"rank={rank!r} must be 'auto' (Gavish-Donoho threshold) or a whole number of components >= 1"
            )
        if self.offset not in OFFSETS:
            raise ValueError(f"offset={self.offset!r} is not known; use one of {OFFSETS}")
        if self.final_fit not in FINAL_FITS:
            raise ValueError(f"final_fit={self.final_fit!r} is not known; use one of {FINAL_FITS}")
        if not _whole_at_least(self.passes, 1):
            raise ValueError(f"passes={self.passes!r} must be a whole number >= 1")
        if not (np.isfinite(self.trim_factor) and self.trim_factor > 1):
            raise ValueError(
                f"trim_factor={self.trim_factor!r} must be a finite ratio > 1 (residual limit "
                "over the median residual of the chosen points)"
            )
        smooth_frames = self.smooth_frames
        if isinstance(smooth_frames, bool) or int(smooth_frames) != smooth_frames or smooth_frames < 1:
            raise ValueError(
                f"smooth_frames={smooth_frames!r} must be a whole number of frames >= 1 (1: no smoothing)"
            )
        trim_iterations = self.trim_iterations
        if (
            isinstance(trim_iterations, bool)
            or int(trim_iterations) != trim_iterations
            or trim_iterations < 1
        ):
            raise ValueError(f"trim_iterations={trim_iterations!r} must be a whole number >= 1")
        if not isinstance(self.weight_options, WeightOptions):
            raise TypeError(
                f"weight_options={self.weight_options!r} must be a wcme.options.WeightOptions; "
                "build it with wcme.options.check_options"
            )

    def _recorded(self) -> tuple[str, ...]:
        own = ENERGY_OPTIONS if self.method == "energy" else DENOISED_OPTIONS
        return own + RECORDED_WEIGHT_OPTIONS

    def __getitem__(self, name):
        if name not in self._recorded():
            raise KeyError(name)
        if name in RECORDED_WEIGHT_OPTIONS:
            return self.weight_options[name]
        return getattr(self, name)

    def __iter__(self):
        return iter(self._recorded())

    def __len__(self):
        return len(self._recorded())


@dataclasses.dataclass(frozen=True)
class SequenceOutcome:
    """What one run of :func:`estimate_sequence` found, apart from its options (``result.outcome``).

    Attributes
    ----------
    test : EnergyTest or None
        ``"energy"``: the last round's test (None for ``"denoised"``, or with
        two frames or fewer).
    chosen_by_round : tuple of int
        ``"energy"``: the number of points chosen in each round.
    noise_model_rejected : bool
        ``"energy"``: fewer points than the floor fell below the cut in the
        last round (no point looks like noise).
    fallback : str or None
        ``"denoised"`` when ``method="energy"`` answered with the denoised
        method because the data rejected its noise model (``on_rejection``),
        else None.
    components_kept : tuple of int
        ``"denoised"``: the components the denoising kept, one per pass.
    """

    test: EnergyTest | None = None
    chosen_by_round: tuple[int, ...] = ()
    noise_model_rejected: bool = False
    fallback: str | None = None
    components_kept: tuple[int, ...] = ()


def estimate_sequence(
    reference,
    frames,
    *,
    method: str = DEFAULT_METHOD,
    rounds: int = DEFAULT_ROUNDS,
    max_components: int = DEFAULT_MAX_COMPONENTS,
    false_rejections: float = DEFAULT_FALSE_REJECTIONS,
    noise_order: int = DEFAULT_NOISE_ORDER,
    remove_pose: bool = DEFAULT_REMOVE_POSE,
    pose_search: str = DEFAULT_POSE_SEARCH,
    on_rejection: str = DEFAULT_ON_REJECTION,
    rank=DEFAULT_RANK,
    offset: str = DEFAULT_OFFSET,
    final_fit: str = DEFAULT_FINAL_FIT,
    trim_factor: float = DEFAULT_TRIM_FACTOR,
    trim_iterations: int = DEFAULT_TRIM_ITERATIONS,
    passes: int = DEFAULT_PASSES,
    smooth_frames: int = DEFAULT_SMOOTH_FRAMES,
    power: float = DEFAULT_POWER,
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    min_rigid: int | float = DEFAULT_MIN_RIGID,
    workers: int | None = None,
    acceleration: str = DEFAULT_ACCELERATION,
) -> MotionEstimate:
    """Rigid motion of every frame, with the rigid points chosen from the whole sequence.

    See the module notes for the two methods: ``"energy"`` (default), one
    set of rigid points for the whole sequence from a per-point test of its
    residual's energy in the leading temporal components against its noise,
    cut where the noise-only F distribution ends, refitted and iterated; and
    ``"denoised"``: first-pass WCME, low-rank denoising of the compensated
    displacements, WCME on the denoised sequence to choose the rigid points
    frame by frame, and a final fit on the raw frames on those points.

    Parameters
    ----------
    reference : (N, 3) array, metres
        The reference shape (the paper uses the first frame).
    frames : (F, N, 3) array or a single (N, 3) frame, metres
        Points in the same order as ``reference``; NaN marks a missing point.
        Never modified.
    method : {"energy", "denoised"}
        How the rigid points are chosen (module notes). The options
        ``rounds``, ``max_components`` and ``false_rejections`` are those of
        ``"energy"``; ``rank`` to ``smooth_frames`` those of ``"denoised"``.
        With a single frame nothing can be learnt from time, and either
        gives the first pass's result.
    rounds : int
        ``"energy"``: most rounds of test and refit; they stop earlier
        when the chosen set no longer changes (two or three rounds on the
        default synthetic test), or, with ``pose_search="elemental"``, when
        the set below the cut repeats that of an earlier round (after the
        refit on it). Default 5, a cap on the cost, not tuned
        (the notebook ``beyond_sequence`` shows 1-5 rounds).
    max_components : int
        ``"energy"``: most temporal components looked for (default 16,
        far more than the handful above the noise threshold in any data of
        the workbook); the noise level of the component threshold is the
        energy outside them.
    false_rejections : float
        ``"energy"``: expected number of rigid points beyond the cut under
        the noise model: the cut is the upper ``false_rejections / N``
        quantile of the noise-only F distribution (at 1, where the largest
        of ``N`` noise statistics is expected to fall). Default 0.1, chosen
        in the notebook ``beyond_sequence`` on its tuning seeds (the lowest
        worst ratio to the oracle among 0.1, 1 and 10).
    noise_order : int
        ``"energy"``: order of the autoregressive noise model that whitens
        the residuals before the test (:func:`energy_statistic`); default 0,
        white noise (the synthetic data's; a sensitivity on real markers in
        ``beyond_sequence_real``).
    remove_pose : bool
        ``"energy"``: remove the current fit's pose error from the leading
        components before the test (default True; see
        :func:`energy_statistic`).
    pose_search : {"elemental", "half"}
        ``"energy"``: where the search for the points the pose error is fitted
        to starts (:func:`energy_statistic`). ``"elemental"`` (default): the two
        starts of ``"half"`` and random sets of three points, as many as
        :func:`elemental_start_count` gives, keeping the start that leaves the
        most points below the cut; ``"half"``: every point trimmed to the
        better half, and the points below the cut as the current fit stands
        (the earlier default; with handle offsets straight out of the plane
        it can settle on a mix of rigid and deforming points, and the data
        then reject the noise model).
    on_rejection : {"denoised", "floor"}
        ``"energy"``: what to do when the data reject its noise model, i.e.
        when fewer points than the floor ``min_rigid`` fall below the cut in
        the last round (no point looks like noise; measured on real faces in
        ``beyond_sequence_real``). ``"denoised"`` (default): the result of
        ``method="denoised"`` with its options, and ``outcome.fallback``
        says so; ``"floor"``: the floor's points with the lowest statistics.
    rank : "auto" or int
        Components of the denoising SVD (:func:`denoise_displacements`).
        ``"auto"`` (default): the Gavish-Donoho hard threshold, which needs
        no noise level and no tuning.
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
        weights (``"energy"``: 1 on the chosen points, 0 elsewhere;
        ``outcome.test`` holds the last round's :class:`EnergyTest` and
        ``outcome.chosen_by_round`` the number of points chosen in each
        round); ``options`` is the run's :class:`SequenceOptions` (those of
        ``method="denoised"`` when it answered for ``"energy"``) and
        ``outcome`` its :class:`SequenceOutcome`; ``iterations`` counts the
        WCME iterations of all passes per frame, ``converged`` is False where any of them reached the cap,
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
        A bad option, before anything else is done: first those of the weight
        loop (:func:`wcme.options.check_options`, the errors of
        :func:`wcme.estimate`), then this function's own
        (:class:`SequenceOptions`); then the errors of :func:`wcme.estimate`
        for the same bad input (checked by the first pass). Bad frames are
        not an error.
    """
    weight_options = check_options(
        power=power, tol=tol, max_iterations=max_iterations, min_rigid=min_rigid, acceleration=acceleration
    )
    options = SequenceOptions(
        method=method,
        rounds=rounds,
        max_components=max_components,
        false_rejections=false_rejections,
        noise_order=noise_order,
        remove_pose=remove_pose,
        pose_search=pose_search,
        on_rejection=on_rejection,
        rank=rank,
        offset=offset,
        final_fit=final_fit,
        trim_factor=trim_factor,
        trim_iterations=trim_iterations,
        passes=passes,
        smooth_frames=smooth_frames,
        weight_options=weight_options,
    )
    with warnings.catch_warnings():
        # frames that reach the cap, or have no pose, are counted and warned about once, below
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.simplefilter("ignore", BadFrameWarning)
        first = estimate_with(reference, frames, weight_options, workers=workers)
    reference, finite_reference, scale = check_reference(reference)
    frames = as_frames(frames, reference.shape[0])  # a read-only view: never written to
    failed = first.failed
    first_status, first_missing = first.status, first.missing
    good = np.flatnonzero(~failed)
    every_frame = first
    if failed.any():  # the sequence method runs on the frames that got a pose
        frames = frames[good]
        first = _frames_of(first, good)
    if good.size and method == "energy":
        result = _energy_from_first_pass(reference, finite_reference, frames, first, options, workers)
    # method="denoised", or "energy" falling back to it where the data reject its noise model
    fallback = (
        bool(good.size)
        and method == "energy"
        and on_rejection == "denoised"
        and result.outcome.noise_model_rejected
    )
    if good.size and (method == "denoised" or fallback):
        energy = result.outcome if fallback else None
        result = _from_first_pass(
            reference,
            finite_reference,
            frames,
            first,
            dataclasses.replace(options, method="denoised"),
            workers,
            residual_resolution(scale),
        )
        if fallback:  # the denoised answer, with what the energy test found
            outcome = dataclasses.replace(
                energy, fallback="denoised", components_kept=result.outcome.components_kept
            )
            result = dataclasses.replace(result, outcome=outcome)
    elif not good.size:  # no frame got a pose: nothing to learn from the sequence
        result = every_frame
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


def _energy_from_first_pass(reference, finite_reference, frames, first, options: SequenceOptions, workers):
    """``method="energy"``, steps 2-5, on frames that all got a pose in the first pass ``first``."""
    weight_options = options.weight_options
    missing = first.missing
    n_frames, n_points = missing.shape
    motion_rotation, motion_translation = first.rotation, first.translation
    weights, rigid, floor_hit = first.weights, first.rigid, first.floor_hit.copy()
    chosen_by_round, test, chosen, rejected = [], None, None, False
    earlier = set()  # the cut's sets of the rounds so far (pose_search="elemental": stop at a cycle)
    if n_frames > 2:
        reference_filled = np.where(finite_reference[:, None], reference, 0.0)
        fields = rigid_motion_fields(np.where(finite_reference[:, None], reference, np.nan))
        floor = int(
            resolve_count(weight_options.min_rigid, np.array([finite_reference.sum()]), "min_rigid")[0]
        )
        usable = ~missing
        complete = bool(usable.all())
        filled = frames if complete else np.where(usable[..., None], frames, 0.0)
        for _ in range(int(options.rounds)):
            residuals = _rigid.apply(motion_rotation, motion_translation, filled)
            residuals -= reference_filled
            test = energy_statistic(
                residuals,
                missing,
                fields,
                max_components=options.max_components,
                false_rejections=options.false_rejections,
                noise_order=options.noise_order,
                remove_pose=options.remove_pose,
                pose_search=options.pose_search,
                min_points=floor,
            )
            new = ~test.deforming & finite_reference
            rejected = bool(new.sum() < floor)
            if rejected:  # the floor: the points with the lowest statistics
                order = np.argsort(
                    np.where(finite_reference, np.nan_to_num(test.statistic, nan=np.inf), np.inf)
                )
                new = np.zeros(n_points, bool)
                new[order[:floor]] = True
            chosen_by_round.append(int(new.sum()))
            if chosen is not None and (new == chosen).all():
                break
            # the cut's set of an earlier round: a cycle, which further rounds would only repeat
            cycle = options.pose_search == "elemental" and not rejected and new.tobytes() in earlier
            chosen = new
            if not rejected:
                earlier.add(chosen.tobytes())
            rigid = usable & chosen[None, :]
            weights = rigid.astype(float)
            # a frame that cannot be fitted on the chosen points keeps its first-pass motion
            if complete:  # the same points in every frame: one check for all
                spread = _rigid.spread_ratio(reference_filled, weights[:1])
                fittable = np.full(n_frames, chosen.sum() >= 3 and spread[0] >= _rigid.DEGENERACY_RATIO)
            else:
                fittable = (rigid.sum(axis=1) >= 3) & (
                    _rigid.spread_ratio(reference_filled, weights) >= _rigid.DEGENERACY_RATIO
                )
            columns = np.flatnonzero(chosen)
            rotation, translation = (
                _rigid.kabsch(reference_filled[columns], frames[:, columns], weights[:, columns])
                if fittable.all()
                else _fit_where(reference_filled, frames, weights, fittable, first)
            )
            motion_rotation, motion_translation = rotation, translation
            floor_hit = ~fittable
            if cycle:
                break
        if chosen is not None:
            rigid = np.where(floor_hit[:, None], first.rigid, usable & chosen[None, :])
            weights = np.where(floor_hit[:, None], first.weights, rigid.astype(float))
    residual_norms = _rigid.residual_norms(reference, frames, motion_rotation, motion_translation)
    residual_norms[missing] = np.nan
    return MotionEstimate(
        rotation=motion_rotation,
        translation=motion_translation,
        weights=weights,
        rigid=rigid,
        residuals=residual_norms,
        iterations=first.iterations.copy(),
        converged=first.converged.copy(),
        floor_hit=floor_hit | (first.floor_hit if chosen is None else False),
        missing=missing,
        method="wcme_sequence",
        options=options,
        outcome=SequenceOutcome(
            test=test, chosen_by_round=tuple(chosen_by_round), noise_model_rejected=rejected
        ),
    )


def _fit_where(reference, frames, weights, fittable, first):
    """Least squares with ``weights`` in the ``fittable`` frames, the first pass's motion elsewhere."""
    rotation, translation = first.rotation.copy(), first.translation.copy()
    if fittable.any():
        rotation[fittable], translation[fittable] = _rigid.kabsch(
            reference, frames[fittable], weights[fittable]
        )
    return rotation, translation


def _from_first_pass(
    reference, finite_reference, frames, first, options: SequenceOptions, workers, resolution
):
    """Steps 2-3 (and the smoothing) on frames that all got a pose in the first pass ``first``."""
    weight_options = options.weight_options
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
        for _ in range(int(options.passes)):
            compensated = _rigid.apply(motion.rotation, motion.translation, frames)
            low_rank, constant, components = denoise_displacements(
                compensated - reference_filled, missing, rank=options.rank, offset=options.offset
            )
            kept.append(components)
            denoised_reference = np.where(finite_reference[:, None], reference + constant, np.nan)
            denoised = denoised_reference[None] + low_rank
            denoised[missing] = np.nan
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                warnings.simplefilter("ignore", BadFrameWarning)
                selection = estimate_with(denoised_reference, denoised, weight_options, workers=workers)
            chosen, floor_hit = selection.rigid, selection.floor_hit
            iterations += selection.iterations
            converged &= selection.converged
            floor = resolve_count(weight_options.min_rigid, (~missing).sum(axis=1), "min_rigid")
            motion = _final_fit(
                reference,
                frames,
                chosen,
                missing,
                options.final_fit,
                weight_options,
                workers,
                floor,
                options.trim_factor,
                options.trim_iterations,
                resolution,
            )
            if options.final_fit == "wcme":
                iterations += motion.iterations
                converged &= motion.converged
        if int(options.smooth_frames) > 1:
            motion = _smoothed_fit(reference, frames, motion, missing, int(options.smooth_frames))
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
        options=options,
        outcome=SequenceOutcome(components_kept=tuple(kept)),
    )


def _frames_of(result: MotionEstimate, frames) -> MotionEstimate:
    """The estimate of the given frame indices only."""
    fields = {name: getattr(result, name)[frames] for name in PER_FRAME_FIELDS}
    return MotionEstimate(method=result.method, options=result.options, outcome=result.outcome, **fields)


def _scattered(result: MotionEstimate, frames, n_frames: int) -> MotionEstimate:
    """``result`` of the given frame indices placed into ``n_frames`` frames (the rest empty)."""
    fields = {}
    for name in PER_FRAME_FIELDS:
        value = getattr(result, name)
        full = np.zeros((n_frames,) + value.shape[1:], dtype=value.dtype)
        full[frames] = value
        fields[name] = full
    return MotionEstimate(method=result.method, options=result.options, outcome=result.outcome, **fields)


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
    weight_options: WeightOptions,
    workers,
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
        return estimate_with(reference, restricted, weight_options, workers=workers)
