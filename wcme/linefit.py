"""The paper's line-fitting experiment (Fig. 2): WCME weights on a straight line.

The paper illustrates its weight rule on a line fit with outliers and
compares the weight functions cos, cos², cos⁴ and cos⁸ by the error "measured
as total sum in the form of a Euclidean distance between the weighted line
fitting and a line fitting with excluded outliers". It states neither the
data nor the residual nor what Fig. 2's x axis is. The choices here, each a
named parameter:

* data (:func:`make_samples`): ``n_points`` at evenly spaced x, Gaussian
  noise in y, ``n_outliers`` of them pushed up by a uniform offset of 5-30
  noise levels (one-sided, so they bias the fit);
* residual: ``"vertical"`` (``|y - (a x + b)|``, the paper's weighted least
  squares ``S = Σ w (y - f(x))²``) or ``"perpendicular"`` (distance to the
  line, with a weighted orthogonal fit);
* error (:func:`line_fit_error`): the sum over the sample x positions of the
  distance between the two lines at that x, ``Σ_i |Δa x_i + Δb|``, against
  the least-squares fit on the inliers only;
* the weight loop (:func:`weight_loop`) is WCME's, using
  :func:`wcme.estimator.wcme_weights` itself: iteration 0 fits every point
  with weight 1, each later iteration re-weights from the previous fit's
  absolute residuals (``ē`` = mean over the rigid points, cut at ``e ≥ 2ē``,
  ``w = cos^p(π e / 4ē)``); x axis of Fig. 2 = this iteration.

The trap (``docs/method.md``, "The traps"): a line's residuals are 1-D, and the
absolute value of 1-D Gaussian noise has its density's mode at zero. Then the
mean of the points kept below ``2ē`` is always less than half the cut, so
the cut moves in every iteration, and the rigid set shrinks until the line
passes through two points. For 3-D residual norms (density ``∝ e²`` near
zero) the same rule has a stable fixed point. :func:`scale_rule_cutoffs`
computes this without any fitting.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation
from scipy.special import gamma, gammainc

from .estimator import ConvergenceWarning, estimate, wcme_weights
from .options import DEFAULT_POWER
from .synthetic import make_model

#: How the residual of a point to a line is measured.
RESIDUALS = ("vertical", "perpendicular")

#: The weight exponents the paper compares in Fig. 2.
POWERS = (1, 2, 4, 8)


@dataclass(frozen=True)
class LineSamples:
    """Many noisy samples of one straight line, some of them outliers.

    Attributes
    ----------
    x : (N,) array
        Sample positions, shared by every trial (arbitrary length unit).
    y : (T, N) array
        Observed values, one row per trial.
    outlier : (T, N) bool array
        Which samples were pushed off the line.
    slope, intercept : float
        The true line ``y = slope · x + intercept``.
    noise : float
        Standard deviation of the Gaussian noise in y.
    """

    x: np.ndarray
    y: np.ndarray
    outlier: np.ndarray
    slope: float
    intercept: float
    noise: float

    @property
    def n_trials(self) -> int:
        return self.y.shape[0]

    def inlier_fit(self, residual: str = "vertical") -> tuple[np.ndarray, np.ndarray]:
        """The reference of the error: the least-squares line on the inliers only.

        Returns ``slope, intercept``, each ``(T,)``.
        """
        return fit_lines(self.x, self.y, (~self.outlier).astype(float), residual=residual)


def make_samples(
    rng: np.random.Generator,
    *,
    n_trials: int = 200,
    n_points: int = 50,
    n_outliers: int = 10,
    slope: float = 0.5,
    intercept: float = 1.0,
    x_max: float = 10.0,
    noise: float = 0.1,
    outlier_offset: tuple[float, float] = (5.0, 30.0),
    one_sided: bool = True,
) -> LineSamples:
    """Draw ``n_trials`` noisy line samples with outliers (the Fig. 2 data).

    Parameters
    ----------
    rng : numpy.random.Generator
    n_trials : int
        Independent repetitions (rows of ``y``).
    n_points : int
        Samples per trial, at evenly spaced x in ``[0, x_max]``.
    n_outliers : int
        Samples per trial, chosen at random, that get an extra offset.
    slope, intercept : float
        The true line.
    x_max : float
    noise : float
        Standard deviation of the Gaussian noise added to every y.
    outlier_offset : pair of float
        Range of the outliers' offset, in units of ``noise`` (uniform).
    one_sided : bool
        Offsets all upwards (default; they bias the fit) or with random sign.

    Returns
    -------
    LineSamples
    """
    if int(n_points) < 3:
        raise ValueError(f"n_points={n_points!r} must be at least 3 to tell a line from outliers")
    if not 0 <= int(n_outliers) <= int(n_points) - 2:
        raise ValueError(
            f"n_outliers={n_outliers!r} must lie in [0, n_points - 2] so that "
            "two inliers remain to fit the reference line"
        )
    if not noise > 0:
        raise ValueError(f"noise={noise!r} must be a positive standard deviation")
    low, high = (float(v) for v in outlier_offset)
    if not 0 <= low <= high:
        raise ValueError(f"outlier_offset={outlier_offset!r} must be (low, high) with 0 <= low <= high")
    n_trials, n_points, n_outliers = int(n_trials), int(n_points), int(n_outliers)
    x = np.linspace(0.0, x_max, n_points)
    y = slope * x + intercept + rng.normal(scale=noise, size=(n_trials, n_points))
    order = np.argsort(rng.random((n_trials, n_points)), axis=1)
    outlier = np.zeros((n_trials, n_points), bool)
    np.put_along_axis(outlier, order[:, :n_outliers], True, axis=1)
    offset = rng.uniform(low, high, size=(n_trials, n_points)) * noise
    if not one_sided:
        offset = offset * rng.choice([-1.0, 1.0], size=offset.shape)
    y = y + np.where(outlier, offset, 0.0)
    return LineSamples(
        x=x, y=y, outlier=outlier, slope=float(slope), intercept=float(intercept), noise=float(noise)
    )


def fit_lines(
    x: ArrayLike, y: ArrayLike, weights: ArrayLike, *, residual: str = "vertical"
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted least-squares line of every trial, in closed form.

    Parameters
    ----------
    x : (N,) array
    y : (T, N) array
    weights : (T, N) array, non-negative, at least two distinct x with positive weight per row
    residual : {"vertical", "perpendicular"}
        Minimise ``Σ w (y - a x - b)²`` (ordinary weighted least squares), or
        ``Σ w d²`` with ``d`` the distance to the line (the weighted principal
        axis of the points).

    Returns
    -------
    slope, intercept : (T,) arrays
    """
    if residual not in RESIDUALS:
        raise ValueError(f"residual={residual!r} is not known; use one of {RESIDUALS}")
    x = np.asarray(x, float)
    y = np.atleast_2d(np.asarray(y, float))
    weights = np.broadcast_to(np.asarray(weights, float), y.shape)
    total = weights.sum(axis=1)
    if np.any(total <= 0):
        raise ValueError("every trial needs points of positive weight to fit a line")
    mean_x = weights @ x / total
    mean_y = (weights * y).sum(axis=1) / total
    dx = x[None, :] - mean_x[:, None]
    dy = y - mean_y[:, None]
    sxx = (weights * dx * dx).sum(axis=1)
    sxy = (weights * dx * dy).sum(axis=1)
    if np.any(sxx <= 0):
        raise ValueError("a trial's weighted points share one x position; a line needs two")
    if residual == "vertical":
        slope = sxy / sxx
    else:
        syy = (weights * dy * dy).sum(axis=1)
        # Direction of the larger eigenvector of [[sxx, sxy], [sxy, syy]]:
        # slope = (A + S) / B = B / (S - A) with A = syy - sxx, B = 2 sxy,
        # S = sqrt(A² + B²); each form is used where it does not cancel.
        spread, coupling = syy - sxx, 2 * sxy
        root = np.hypot(spread, coupling)
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.where(spread <= 0, coupling / (root - spread), (spread + root) / coupling)
        if not np.all(np.isfinite(slope)):
            raise ValueError(
                "a trial's weighted points have no finite principal slope (they lie on a "
                "vertical line or spread alike in every direction)"
            )
    return slope, mean_y - slope * mean_x


def line_residuals(
    x: ArrayLike, y: ArrayLike, slope: ArrayLike, intercept: ArrayLike, *, residual: str = "vertical"
) -> np.ndarray:
    """Absolute residual of every sample to its trial's line, ``(T, N)``.

    ``"vertical"``: ``|y - (a x + b)|``; ``"perpendicular"``: that divided by
    ``√(1 + a²)``, the distance to the line.
    """
    if residual not in RESIDUALS:
        raise ValueError(f"residual={residual!r} is not known; use one of {RESIDUALS}")
    slope = np.asarray(slope, float)[:, None]
    vertical = np.abs(
        np.atleast_2d(y) - (slope * np.asarray(x, float)[None, :] + np.asarray(intercept, float)[:, None])
    )
    return vertical if residual == "vertical" else vertical / np.sqrt(1 + slope**2)


def line_fit_error(
    x: ArrayLike,
    slope: ArrayLike,
    intercept: ArrayLike,
    reference_slope: ArrayLike,
    reference_intercept: ArrayLike,
) -> np.ndarray:
    """Fig. 2's error: distance between two lines summed over the sample positions, ``(T,)``.

    ``Σ_i |(a - a_ref) x_i + (b - b_ref)|``: at every sample x, the Euclidean
    distance between the point of the weighted line and the point of the
    reference line (the inlier fit) at that x, summed. Same unit as y.
    """
    x = np.asarray(x, float)[None, :]
    gap = (np.asarray(slope) - np.asarray(reference_slope))[:, None] * x + (
        np.asarray(intercept) - np.asarray(reference_intercept)
    )[:, None]
    return np.abs(gap).sum(axis=1)


@dataclass(frozen=True)
class LoopHistory:
    """The WCME weight loop on line samples, every iteration kept.

    Row 0 is the all-points fit; row i the fit after the i-th re-weighting.
    A trial that stopped early (converged or floor reached) repeats its last
    state in later rows, so every row holds every trial.

    Attributes
    ----------
    error : (I + 1, T) array
        :func:`line_fit_error` against the inlier fit.
    n_rigid : (I + 1, T) int array
        Points classed rigid (positive weight) in each iteration's fit.
    outliers_rigid : (I + 1, T) int array
        Of those, how many are outliers.
    slope, intercept : (I + 1, T) arrays
    rigid : (T, N) bool array
        The rigid set at the end of the loop.
    stopped_at : (T,) int array
        Last iteration that changed the fit.
    floor_hit : (T,) bool array
        The loop stopped because fewer than ``min_points`` would stay rigid.
    power : float
    residual : str
    """

    error: np.ndarray
    n_rigid: np.ndarray
    outliers_rigid: np.ndarray
    slope: np.ndarray
    intercept: np.ndarray
    rigid: np.ndarray
    stopped_at: np.ndarray
    floor_hit: np.ndarray
    power: float
    residual: str

    @property
    def final_error(self) -> np.ndarray:
        """Error at the end of the loop, ``(T,)``."""
        return self.error[-1]


def weight_loop(
    samples: LineSamples,
    *,
    power: float = DEFAULT_POWER,
    residual: str = "vertical",
    n_iterations: int = 30,
    tol: float = 1e-12,
    min_points: int = 2,
) -> LoopHistory:
    """Run WCME's weight loop on every trial's line fit.

    Parameters
    ----------
    samples : LineSamples
    power : float
        Exponent ``p`` of ``cos^p`` (paper: 1, 2, 4, 8 compared).
    residual : {"vertical", "perpendicular"}
        Residual that drives the weights and fit (see :func:`fit_lines`).
    n_iterations : int
        Re-weighting iterations after the all-points fit (a cap: trials stop
        earlier when no residual changes by more than ``tol``).
    tol : float
        Stopping tolerance on the residuals, in y units.
    min_points : int
        Floor on the rigid set (2: the fewest that fit a line). When fewer
        would stay rigid, the trial keeps its last set and stops.

    Returns
    -------
    LoopHistory
    """
    if residual not in RESIDUALS:
        raise ValueError(f"residual={residual!r} is not known; use one of {RESIDUALS}")
    if int(n_iterations) < 0:
        raise ValueError(f"n_iterations={n_iterations!r} must be at least 0")
    if int(min_points) < 2:
        raise ValueError(f"min_points={min_points!r} must be at least 2: a line needs two points")
    x, y = samples.x, samples.y
    n_trials, n_points = y.shape
    reference = samples.inlier_fit(residual)
    resolution = 64 * np.finfo(float).eps * max(np.abs(y).max(), np.abs(x).max(), 1e-300)

    rigid = np.ones((n_trials, n_points), bool)
    slope, intercept = fit_lines(x, y, rigid.astype(float), residual=residual)
    residuals = line_residuals(x, y, slope, intercept, residual=residual)
    rows = dict(
        slope=[slope.copy()],
        intercept=[intercept.copy()],
        n_rigid=[rigid.sum(axis=1)],
        outliers_rigid=[(rigid & samples.outlier).sum(axis=1)],
    )
    stopped_at = np.zeros(n_trials, int)
    floor_hit = np.zeros(n_trials, bool)
    active = np.ones(n_trials, bool)
    for iteration in range(1, int(n_iterations) + 1):
        weights, new_rigid = wcme_weights(residuals, rigid, power=power, resolution=resolution)
        too_few = active & (new_rigid.sum(axis=1) < int(min_points))
        floor_hit |= too_few
        active &= ~too_few
        if active.any():
            new_slope, new_intercept = fit_lines(x, y[active], weights[active], residual=residual)
            new_residuals = line_residuals(x, y[active], new_slope, new_intercept, residual=residual)
            change = np.abs(new_residuals - residuals[active]).max(axis=1)
            index = np.flatnonzero(active)
            slope[index], intercept[index] = new_slope, new_intercept
            residuals[index], rigid[index] = new_residuals, new_rigid[index]
            stopped_at[index] = iteration
            active[index[change <= tol]] = False
        rows["slope"].append(slope.copy())
        rows["intercept"].append(intercept.copy())
        rows["n_rigid"].append(rigid.sum(axis=1))
        rows["outliers_rigid"].append((rigid & samples.outlier).sum(axis=1))
    history = {key: np.array(value) for key, value in rows.items()}
    error = np.array(
        [line_fit_error(x, a, b, *reference) for a, b in zip(history["slope"], history["intercept"])]
    )
    return LoopHistory(
        error=error,
        rigid=rigid,
        stopped_at=stopped_at,
        floor_hit=floor_hit,
        power=float(power),
        residual=residual,
        **history,
    )


def run_powers(samples: LineSamples, *, powers: Sequence[float] = POWERS, **loop_options) -> dict:
    """:func:`weight_loop` for every weight power on the same samples: ``{power: LoopHistory}``."""
    return {power: weight_loop(samples, power=power, **loop_options) for power in powers}


def compare_powers(
    samples_or_histories: LineSamples | dict, *, powers: Sequence[float] = POWERS, **loop_options
) -> pd.DataFrame:
    """The error over the weight loop for every weight power (Fig. 2).

    Parameters
    ----------
    samples_or_histories : LineSamples or dict of {power: LoopHistory}
        Samples to run :func:`run_powers` on, or its result.
    powers, **loop_options
        Passed to :func:`run_powers` when samples are given.

    Returns
    -------
    pandas.DataFrame
        One row per power and iteration: ``power``, ``iteration``, the
        ``median``, ``q25`` and ``q75`` of the error over the trials,
        ``mean_error``, and the median number of rigid points ``n_rigid``
        and of rigid outliers ``outliers_rigid``.
    """
    histories = samples_or_histories
    if isinstance(histories, LineSamples):
        histories = run_powers(histories, powers=powers, **loop_options)
    parts = []
    for power, history in histories.items():
        parts.append(
            pd.DataFrame(
                {
                    "power": power,
                    "iteration": np.arange(history.error.shape[0]),
                    "median": np.median(history.error, axis=1),
                    "q25": np.quantile(history.error, 0.25, axis=1),
                    "q75": np.quantile(history.error, 0.75, axis=1),
                    "mean_error": history.error.mean(axis=1),
                    "n_rigid": np.median(history.n_rigid, axis=1),
                    "outliers_rigid": np.median(history.outliers_rigid, axis=1),
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def compare_setups(
    rng: np.random.Generator,
    *,
    outlier_counts: Sequence[int] = (5, 10, 20),
    residuals: Sequence[str] = RESIDUALS,
    powers: Sequence[float] = POWERS,
    n_iterations: int = 30,
    **sample_options,
) -> pd.DataFrame:
    """:func:`compare_powers` for several outlier counts and both residuals.

    Parameters
    ----------
    rng : numpy.random.Generator
        One sample set is drawn per outlier count from it; both residuals are
        run on the same samples.
    outlier_counts : sequence of int
    residuals : sequence of {"vertical", "perpendicular"}
    powers : sequence of float
    n_iterations : int
    **sample_options
        Passed to :func:`make_samples`.

    Returns
    -------
    pandas.DataFrame
        The rows of :func:`compare_powers` with ``n_outliers`` and ``residual``.
    """
    parts = []
    for n_outliers in outlier_counts:
        samples = make_samples(rng, n_outliers=n_outliers, **sample_options)
        for residual in residuals:
            curves = compare_powers(samples, powers=powers, residual=residual, n_iterations=n_iterations)
            parts.append(curves.assign(n_outliers=n_outliers, residual=residual))
    return pd.concat(parts, ignore_index=True)


def ordering_table(setup_curves: pd.DataFrame, *, stages: dict[str, int] | None = None) -> pd.DataFrame:
    """Median error of every weight power per setup and stage, and which power wins.

    Parameters
    ----------
    setup_curves : pandas.DataFrame
        From :func:`compare_setups`.
    stages : dict of {name: iteration}, optional
        Which iterations of the loop to report; default
        ``{"single re-weighting": 1, "end of loop": last iteration}``.

    Returns
    -------
    pandas.DataFrame
        Index (``n_outliers``, ``residual``, ``stage``); one column of median
        error per power (``cos1`` ...), then ``best_power`` and
        ``paper_ordering`` (:func:`paper_ordering`).
    """
    last = int(setup_curves.iteration.max())
    stages = {"single re-weighting": 1, "end of loop": last} if stages is None else stages
    rows = []
    for (n_outliers, residual), group in setup_curves.groupby(["n_outliers", "residual"], sort=False):
        for stage, iteration in stages.items():
            at = group[group.iteration == iteration]
            medians = dict(zip(at.power, at["median"]))
            row = dict(n_outliers=n_outliers, residual=residual, stage=stage)
            row.update({f"cos{p}": float(value) for p, value in medians.items()})
            row["best_power"] = min(medians, key=medians.get)
            row["paper_ordering"] = paper_ordering(medians)
            rows.append(row)
    return pd.DataFrame(rows).set_index(["n_outliers", "residual", "stage"])


def paper_ordering(errors: dict) -> bool:
    """Whether errors by power follow the paper's Fig. 2 reading.

    The paper: cos² is chosen, cos⁴ behaves alike, cos⁸ deviates measurably and
    cos does not reach the lowest error. Taken here as: the best of {2, 4} is
    lower than both cos (p = 1) and cos⁸ (p = 8).

    Parameters
    ----------
    errors : dict of {power: error}, with keys 1, 2, 4 and 8
    """
    missing = {1, 2, 4, 8} - set(errors)
    if missing:
        raise ValueError(f"errors lacks the powers {sorted(missing)}; give all of 1, 2, 4 and 8")
    best_middle = min(errors[2], errors[4])
    return bool(best_middle < errors[1] and best_middle < errors[8])


def truncated_mean(cut: ArrayLike, dimensions: int) -> np.ndarray:
    """Mean of the norm of ``dimensions``-D standard Gaussian noise, given it is below ``cut``.

    The norm follows a chi distribution with ``dimensions`` degrees of
    freedom (1: the half-normal of ``|r|``; 3: the Maxwell distribution of a
    3-D residual's length). ``cut = inf`` gives the plain mean.

    Parameters
    ----------
    cut : array_like, in units of the noise's standard deviation
    dimensions : int >= 1
    """
    if int(dimensions) < 1:
        raise ValueError(f"dimensions={dimensions!r} must be a positive integer")
    k = float(int(dimensions))
    cut = np.asarray(cut, float)
    mean = np.sqrt(2) * gamma((k + 1) / 2) / gamma(k / 2)
    half_square = np.where(np.isinf(cut), np.inf, cut**2 / 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        return mean * gammainc((k + 1) / 2, half_square) / gammainc(k / 2, half_square)


def scale_rule_cutoffs(dimensions: Sequence[int] = (1, 2, 3), *, n_iterations: int = 30) -> pd.DataFrame:
    """Where WCME's cut ``e ≥ 2ē`` lands, iterated on pure Gaussian noise (no fitting).

    Start with every point rigid; the cut is twice the mean residual of the
    rigid points, and the next rigid set is the points below it. For noise in
    ``k`` dimensions the cut follows ``c_{i+1} = 2 E[e | e < c_i]`` with
    ``e`` chi-distributed. In 1-D that map lies below the diagonal for every
    cut (the density of ``|r|`` is largest at 0), so the cut falls towards 0;
    for ``k >= 2`` it crosses the diagonal at a stable fixed point. Refitting
    the model to the shrinking set (as the real loop does) only lowers the
    residuals further.

    Returns
    -------
    pandas.DataFrame
        One row per dimension and iteration: ``cut`` (in noise standard
        deviations) and ``kept`` (the share of noise points below the cut).
    """
    rows = []
    for k in dimensions:
        cut = np.inf
        for iteration in range(1, int(n_iterations) + 1):
            cut = float(2 * truncated_mean(cut, k))
            rows.append(
                dict(dimensions=int(k), iteration=iteration, cut=cut, kept=float(gammainc(k / 2, cut**2 / 2)))
            )
    return pd.DataFrame(rows)


def fixed_point_cut(dimensions: int) -> float:
    """The stable cut ``c = 2 E[e | e < c]`` of the scale rule, in noise standard deviations.

    Returns 0.0 for 1-D residuals, where there is no positive fixed point.
    """
    from scipy.optimize import brentq

    def gap(c):
        return 2 * truncated_mean(c, dimensions) - c

    if int(dimensions) == 1:
        return 0.0
    return float(brentq(gap, 1e-6, 20.0))


def rigid_share_3d(
    rng: np.random.Generator,
    *,
    n_frames: int = 10,
    n_iterations: int = 30,
    noise: float = 0.001,
    **model_options,
) -> pd.DataFrame:
    """Share of points WCME keeps rigid per iteration on rigid, noisy 3-D frames.

    The contrast to the line: the same scale rule on 3-D residual norms. The
    synthetic test model (:func:`wcme.synthetic.make_model`) is moved by
    random rotations up to 10° and translations up to 1 cm, with Gaussian
    noise on every axis and no deformation; :func:`wcme.estimate` is run with
    ``max_iterations`` = 1, 2, ... so each row is the real estimator's state
    after that many re-weightings.

    Returns
    -------
    pandas.DataFrame
        ``iteration`` (0 = all points) and ``kept`` (mean share of points
        classed rigid over the frames).
    """
    mesh, _ = make_model(**model_options)
    model = np.asarray(mesh.vertices)
    rotation = Rotation.from_rotvec(rng.uniform(-1, 1, (n_frames, 3)) * np.radians(10) / np.sqrt(3))
    translation = rng.uniform(-0.01, 0.01, (n_frames, 3))
    frames = np.einsum("fij,nj->fni", rotation.as_matrix(), model) + translation[:, None, :]
    frames = frames + rng.normal(scale=noise, size=frames.shape)
    reference = model + rng.normal(scale=noise, size=model.shape)
    rows = [dict(iteration=0, kept=1.0)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        for iteration in range(1, int(n_iterations) + 1):
            result = estimate(reference, frames, max_iterations=iteration)
            rows.append(dict(iteration=iteration, kept=float(result.rigid.mean())))
    return pd.DataFrame(rows)


def summarise_curves(curves: pd.DataFrame) -> pd.DataFrame:
    """Headline numbers of :func:`compare_powers` per power.

    Returns
    -------
    pandas.DataFrame
        Index ``power``; median error of the all-points fit (``all_points``),
        after one re-weighting (``single_reweighting``), the lowest median over
        the loop (``lowest``) and the iteration it occurs (``lowest_at``), at
        the end of the loop (``final``), and the median rigid points at the end
        (``final_rigid_points``).
    """
    rows = {}
    for power, curve in curves.groupby("power"):
        curve = curve.sort_values("iteration")
        lowest = curve["median"].idxmin()
        rows[power] = dict(
            all_points=curve["median"].iloc[0],
            single_reweighting=curve["median"].iloc[1],
            lowest=curve.loc[lowest, "median"],
            lowest_at=int(curve.loc[lowest, "iteration"]),
            final=curve["median"].iloc[-1],
            final_rigid_points=curve["n_rigid"].iloc[-1],
        )
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "power"
    return table


def win_shares(histories: dict, *, iteration: int = -1, rtol: float = 1e-9) -> pd.DataFrame:
    """Share of trials in which the row's power has a lower error than the column's.

    Ties count for neither, so ``share[a, b] + share[b, a]`` can be below 1.
    Errors within ``rtol`` of each other are ties: when two loops end on the
    same two points their lines agree up to floating-point round-off, and
    which one is "lower" would differ between machines.

    Parameters
    ----------
    histories : dict of {power: LoopHistory}
        Loops run on the same samples (paired trials).
    iteration : int
        Which row of the loop to compare (default the end).
    """
    powers = list(histories)
    errors = {p: histories[p].error[iteration] for p in powers}

    def beats(a, b):
        margin = rtol * np.maximum(np.abs(errors[a]), np.abs(errors[b]))
        return float(np.mean(errors[a] < errors[b] - margin))

    shares = [[beats(a, b) if a != b else np.nan for b in powers] for a in powers]
    return pd.DataFrame(shares, index=pd.Index(powers, name="power"), columns=powers)


def _untied(errors_a, errors_b, rtol):
    margin = rtol * np.maximum(np.abs(errors_a), np.abs(errors_b))
    return errors_a < errors_b - margin, errors_b < errors_a - margin


def paired_comparison(errors: dict, *, rtol: float = 1e-9) -> pd.DataFrame:
    """Every pair of powers compared trial by trial, ties reported and then ignored.

    Parameters
    ----------
    errors : dict of {power: (T,) array}
        Each power's error on the same T trials (paired).
    rtol : float
        Errors within this relative distance are ties (both loops on the same
        points give the same line up to round-off).

    Returns
    -------
    pandas.DataFrame
        One row per ordered pair ``(a, b)``, ``a != b``: ``wins`` (trials with
        a lower error for ``a``), ``losses``, ``ties``, ``tied_share``,
        ``win_share`` (wins over the untied trials; NaN when all tie) and
        ``p_value`` (two-sided sign test on the untied trials).
    """
    from scipy.stats import binomtest

    powers = list(errors)
    rows = []
    for a in powers:
        for b in powers:
            if a == b:
                continue
            lower, higher = _untied(np.asarray(errors[a]), np.asarray(errors[b]), rtol)
            wins, losses = int(lower.sum()), int(higher.sum())
            ties = len(errors[a]) - wins - losses
            rows.append(
                dict(
                    a=a,
                    b=b,
                    wins=wins,
                    losses=losses,
                    ties=ties,
                    tied_share=ties / len(errors[a]),
                    win_share=wins / (wins + losses) if wins + losses else np.nan,
                    p_value=binomtest(wins, wins + losses).pvalue if wins + losses else 1.0,
                )
            )
    return pd.DataFrame(rows)


def worst_win_share(errors: dict, power: float = DEFAULT_POWER, *, rtol: float = 1e-9) -> float:
    """``power``'s lowest win share (untied trials) against any other power.

    Above 0.5 ``power`` beats every other power in most trials where they
    differ; this is how the workbook decides "cos² is lowest" on paired trials.
    """
    table = paired_comparison(errors, rtol=rtol)
    return float(table[table.a == power].win_share.min())


def paired_order(errors: dict, *, rtol: float = 1e-9) -> str:
    """Powers ordered by their paired wins (untied trials), e.g. ``"cos < cos^2 < cos^4"``.

    Each power scores the number of other powers it beats in most untied
    trials; the order is by that score, ties in score by median error.
    """
    table = paired_comparison(errors, rtol=rtol)
    score = {p: int((table[table.a == p].win_share > 0.5).sum()) for p in errors}
    order = sorted(errors, key=lambda p: (-score[p], float(np.median(errors[p]))))
    return " < ".join("cos" if p == 1 else f"cos^{p:g}" for p in order)


def offset_reading(
    rng: np.random.Generator,
    offsets_in_noise: Sequence[float] = (3, 5, 10, 20, 30),
    *,
    powers: Sequence[float] = POWERS,
    n_trials: int = 400,
    residual: str = "vertical",
    **sample_options,
) -> pd.DataFrame:
    """Fig. 2 read with the outliers' offset on the x axis: one closed-form re-weighting.

    For each offset ``k`` every outlier is displaced by exactly ``k`` noise
    σ; the all-points fit is re-weighted once with ``cos^p`` weights (the
    loop's iteration 1) and scored against the inlier fit. All powers see
    the same samples (paired trials).

    Parameters
    ----------
    rng : numpy.random.Generator
    offsets_in_noise : sequence of float
    powers : sequence of float
    n_trials : int
    residual : {"vertical", "perpendicular"}
    **sample_options
        Passed to :func:`make_samples` (``n_points``, ``n_outliers``, ``noise``).

    Returns
    -------
    pandas.DataFrame
        One row per offset, power and trial: ``offset_sigma``, ``power``,
        ``trial``, ``error``.
    """
    rows = []
    for k in offsets_in_noise:
        samples = make_samples(rng, n_trials=n_trials, outlier_offset=(float(k), float(k)), **sample_options)
        for power in powers:
            history = weight_loop(samples, power=power, residual=residual, n_iterations=1)
            rows.append(
                pd.DataFrame(
                    dict(
                        offset_sigma=float(k), power=power, trial=np.arange(n_trials), error=history.error[1]
                    )
                )
            )
    return pd.concat(rows, ignore_index=True)


def errors_by_power(table: pd.DataFrame, **where) -> dict:
    """``{power: (T,) errors}`` from :func:`offset_reading`'s table, filtered by column values."""
    for column, value in where.items():
        table = table[table[column] == value]
    return {
        p: part.sort_values(["offset_sigma", "trial"]).error.to_numpy() for p, part in table.groupby("power")
    }


# ---------------------------------------------------------------------------------------------
# Sign-test counts for the claims ledger


def wins_losses(errors: dict) -> dict:
    """cos²'s wins and losses against every other power on the untied trials.

    Parameters
    ----------
    errors : dict of {power: (T,) array}
        Paired errors per power (as for :func:`paired_comparison`); must include power 2.

    Returns
    -------
    dict of {str(power): [wins, losses]}
        For each other power ``b``, the trials where cos² has the lower error
        and those where it has the higher one.
    """
    pairs = paired_comparison(errors)
    return {f"{int(b)}": [int(w), int(v)] for b, w, v in pairs[pairs.a == 2][["b", "wins", "losses"]].values}
