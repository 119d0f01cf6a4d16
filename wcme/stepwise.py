"""WCME one iteration at a time: the history of a single frame, for teaching and inspection.

:func:`frame_history` records what the weight loop of :func:`wcme.estimate`
does to one frame, pass by pass: the weights of every point, the mean
residual ``ē`` they were scaled by, the rigid set and the pose. It does not
run a loop of its own: the state after ``k`` passes is what
:func:`wcme.estimate` returns when its cap is ``max_iterations=k`` (the loop
is deterministic, so the first ``k`` passes of an uncapped run are the same),
and iteration 0 is the least-squares fit on every point
(:func:`wcme.baselines.fit_all_points`), the estimator's own first fit.

:func:`weight_of_ratio` is the weight rule written as a function of the
ratio ``e / ē`` alone, for plotting the weight function; the tests check it
against :func:`wcme.wcme_weights`. The drawing helpers
(:func:`draw_iteration`, :func:`iteration_animation`) show a history on the
synthetic model (:mod:`wcme.synthetic`).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from . import baselines
from ._backend import ACOS_SQRT_HALF
from .estimator import ConvergenceWarning, estimate_with
from .options import (
    DEFAULT_BACKEND,
    DEFAULT_GAUSS_NEWTON_ITERATIONS,
    DEFAULT_MIN_RIGID,
    DEFAULT_POWER,
    DEFAULT_SOLVER,
    DEFAULT_TOL,
    SCALE_TOLERANCE,
    WILD_FACTOR,
    WeightOptions,
    check_options,
)

#: The ratio ``e / ē`` at and beyond which a point leaves the rigid set (weight 0).
CUT_RATIO = 0.5 * np.pi / ACOS_SQRT_HALF

#: Cap on the passes :func:`frame_history` records (a frame of the synthetic test needs 10-40).
DEFAULT_HISTORY_CAP = 200


def weight_of_ratio(ratio: ArrayLike, power: float = DEFAULT_POWER) -> np.ndarray:
    """The WCME weight of a point whose residual is ``ratio`` times the mean residual ``ē``.

    ``w = cos^p(π x)`` with ``x = e / (4 ē)`` (the paper's ``norm = ē / acos(√0.5) · π``),
    and ``w = 0`` from ``e / ē = 2`` on (:data:`CUT_RATIO`), where the point stops
    being rigid. At ``e = ē`` the cos² weight is 0.5.

    Parameters
    ----------
    ratio : array, no unit
        Residual over the mean residual of the rigid points, ``e / ē`` (>= 0).
    power : float
        The exponent ``p`` (paper: 2).

    Returns
    -------
    array of the shape of ``ratio``, in [0, 1]
    """
    power = check_options(power=power).power
    ratio = np.asarray(ratio, dtype=float)
    if np.any(ratio < 0) or not np.all(np.isfinite(ratio)):
        raise ValueError("ratio must hold finite residual ratios e / ē >= 0")
    x = ratio * ACOS_SQRT_HALF / np.pi
    return np.where(x < 0.5, np.cos(np.pi * np.minimum(x, 0.5)) ** power, 0.0)


@dataclass(frozen=True)
class FrameHistory:
    """The weight loop on one frame, iteration by iteration (row ``k`` = after ``k`` passes).

    Attributes
    ----------
    weights : (K + 1, N) array in [0, 1]
        The weights of the fit of iteration ``k`` (row 0: 1 for every usable point).
    rigid : (K + 1, N) bool array
        The rigid set of iteration ``k`` (row 0: every usable point).
    mean_residual : (K + 1,) array, metres
        ``ē``, the mean residual of the previous iteration's rigid points, which
        scaled the weights of iteration ``k`` (row 0: NaN, no weights computed yet).
    residuals : (K + 1, N) array, metres
        Distance of every point to the reference after the fit of iteration ``k``.
    rotation : (K + 1, 3, 3) array
        The fitted rotation (frame → reference) of iteration ``k``.
    translation : (K + 1, 3) array, metres
    converged : bool
        Whether the loop stopped by its rule (not by the cap of the history).
    floor_hit : bool
        Whether it stopped because the rigid set would have fallen below its floor.
    options : WeightOptions
        The options of the weight loop (``max_iterations``: the cap of the history).
    """

    weights: np.ndarray
    rigid: np.ndarray
    mean_residual: np.ndarray
    residuals: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    converged: bool
    floor_hit: bool
    options: WeightOptions

    @property
    def n_iterations(self) -> int:
        """Passes of the loop recorded (``K``); there are ``K + 1`` rows."""
        return self.weights.shape[0] - 1

    @property
    def n_rigid(self) -> np.ndarray:
        """Size of the rigid set per iteration, ``(K + 1,)``."""
        return self.rigid.sum(axis=1)

    def rotation_error_deg(self, applied_rotation: ArrayLike) -> np.ndarray:
        """Angle between the estimated and the true rotation per iteration, ``(K + 1,)`` degrees.

        ``applied_rotation`` is the (3, 3) rotation applied to the model in this
        frame (``SyntheticSequence.rotation[f]``); the estimate maps the frame
        back, so a perfect estimate times it is the identity.
        """
        residual = np.einsum("kij,jl->kil", self.rotation, np.asarray(applied_rotation, float))
        return np.degrees(Rotation.from_matrix(residual).magnitude())

    def rigid_shares(self, truly_rigid: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """How the rigid set compares with the truly rigid points, per iteration.

        Returns
        -------
        purity : (K + 1,) array
            Share of the rigid set that is truly rigid.
        kept : (K + 1,) array
            Share of the truly rigid points still in the rigid set.
        """
        truly_rigid = np.asarray(truly_rigid, bool)
        both = (self.rigid & truly_rigid).sum(axis=1)
        return both / np.maximum(self.n_rigid, 1), both / max(int(truly_rigid.sum()), 1)


def frame_history(
    reference: ArrayLike,
    frame: ArrayLike,
    *,
    max_iterations: int = DEFAULT_HISTORY_CAP,
    power: float = DEFAULT_POWER,
    tol: float = DEFAULT_TOL,
    min_rigid: int | float = DEFAULT_MIN_RIGID,
    solver: str = DEFAULT_SOLVER,
    gauss_newton_iterations: int = DEFAULT_GAUSS_NEWTON_ITERATIONS,
    wild_factor: float = WILD_FACTOR,
    scale_tolerance: float = SCALE_TOLERANCE,
    backend: str = DEFAULT_BACKEND,
    acceleration: str = "none",
) -> FrameHistory:
    """Run :func:`wcme.estimate` on one frame and record every pass of its weight loop.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frame : (N, 3) array, metres
        One frame, points in the order of ``reference``.
    max_iterations : int
        The most passes recorded (default :data:`DEFAULT_HISTORY_CAP`); a frame
        that has not stopped by then has ``converged`` False.
    power, tol, min_rigid, solver, gauss_newton_iterations, wild_factor, scale_tolerance, backend
        As in :func:`wcme.estimate` (see :class:`wcme.options.WeightOptions`).
    acceleration : str
        Only ``"none"``: the history is of the plain loop.

    Returns
    -------
    FrameHistory

    Notes
    -----
    Pass ``k`` is :func:`wcme.estimate` capped at ``k`` passes, so recording
    ``K`` passes costs ``K (K + 1) / 2`` passes; meant for one frame, not a capture.
    """
    if acceleration != "none":
        raise ValueError(f"frame_history records the plain loop; leave out acceleration={acceleration!r}")
    frame = np.asarray(frame, dtype=float)
    if frame.ndim != 2:
        raise ValueError(f"frame has shape {frame.shape}; pass one (N, 3) frame")
    options = check_options(
        power=power,
        tol=tol,
        max_iterations=max_iterations,
        min_rigid=min_rigid,
        solver=solver,
        gauss_newton_iterations=gauss_newton_iterations,
        wild_factor=wild_factor,
        scale_tolerance=scale_tolerance,
        backend=backend,
    )
    start = baselines.fit_all_points(reference, frame)
    rows = [
        dict(
            weights=start.weights[0],
            rigid=start.weights[0] > 0,
            residuals=start.residuals[0],
            rotation=start.rotation[0],
            translation=start.translation[0],
        )
    ]
    converged = floor_hit = False
    for passes in range(1, options.max_iterations + 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            capped = dataclasses.replace(options, max_iterations=passes)
            result = estimate_with(reference, frame, capped, workers=1)
        if result.failed[0]:
            raise ValueError(f"wcme.estimate gave this frame no pose (status {result.status[0]!r})")
        if result.iterations[0] < passes:  # stopped before this pass: nothing new
            converged, floor_hit = True, bool(result.floor_hit[0])
            break
        rows.append(
            dict(
                weights=result.weights[0],
                rigid=result.rigid[0],
                residuals=result.residuals[0],
                rotation=result.rotation[0],
                translation=result.translation[0],
            )
        )
        if result.converged[0]:
            converged, floor_hit = True, bool(result.floor_hit[0])
            break
    stacked = {name: np.array([row[name] for row in rows]) for name in rows[0]}
    residuals = np.nan_to_num(stacked["residuals"])
    mean_residual = np.full(len(rows), np.nan)
    for k in range(1, len(rows)):
        previous = stacked["rigid"][k - 1]
        mean_residual[k] = residuals[k - 1][previous].mean()
    return FrameHistory(
        mean_residual=mean_residual,
        converged=converged,
        floor_hit=floor_hit,
        options=options,
        **stacked,
    )


def draw_iteration(
    axes,
    history: FrameHistory,
    iteration: int,
    vertices: ArrayLike,
    truly_rigid: ArrayLike,
    applied_rotation: ArrayLike,
) -> None:
    """Draw iteration ``iteration`` of ``history`` on four axes (cleared first).

    (a) the model (front view of ``vertices``), every vertex coloured by its weight,
    the vertices out of the rigid set as grey crosses; (b) the weight rule with
    every vertex at its ``e / ē`` (blue truly rigid, red flexible); (c) the
    rotation error per iteration; (d) the size of the rigid set per iteration
    against the number of truly rigid vertices.

    Parameters
    ----------
    axes : four matplotlib Axes
    history : FrameHistory
    iteration : int, 0 ... ``history.n_iterations``
    vertices : (N, 3) array, metres
        Where to draw the points (the undeformed model or the reference).
    truly_rigid : (N,) bool array
    applied_rotation : (3, 3) array, the rotation applied in this frame
    """
    from .plotting import COLORS, decorate

    model_ax, rule_ax, error_ax, count_ax = axes
    for ax in axes:
        ax.clear()
    k = int(iteration)
    if not 0 <= k <= history.n_iterations:
        raise ValueError(f"iteration={iteration!r} must lie in 0 ... {history.n_iterations}")
    vertices = np.asarray(vertices, float)
    truly_rigid = np.asarray(truly_rigid, bool)
    power = history.options.power
    rigid, weights = history.rigid[k], history.weights[k]
    model_ax.scatter(
        *vertices[~rigid, :2].T, s=10, marker="x", color="0.55", lw=0.8, label="not rigid (w = 0)"
    )
    shown = model_ax.scatter(
        *vertices[rigid, :2].T, c=weights[rigid], s=16, cmap="viridis", vmin=0, vmax=1, label="rigid"
    )
    boundary = 0.5 * (vertices[truly_rigid, 1].min() + vertices[~truly_rigid, 1].max())
    model_ax.axhline(boundary, color="k", lw=0.8, ls="--", label="truly rigid above")
    model_ax.set_aspect("equal")
    if not hasattr(model_ax, "_wcme_colorbar"):
        model_ax._wcme_colorbar = model_ax.figure.colorbar(shown, ax=model_ax, label="weight w (no unit)")
    decorate(model_ax, title=f"(a) iteration {k}: weights on the model", xlabel="x [m]", ylabel="y [m]")
    model_ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.08), ncol=3)

    ratio_axis = np.linspace(0, 1.25 * CUT_RATIO, 300)
    rule_ax.plot(
        ratio_axis,
        weight_of_ratio(ratio_axis, power),
        color="k",
        lw=1,
        label=rf"rule $\cos^{{{power:g}}}(\pi e / 4\bar{{e}})$",
    )
    scale = history.mean_residual[max(k, 1)]
    ratio = history.residuals[max(k - 1, 0)] / scale
    point_weights = np.where(rigid, weights, 0.0) if k else np.ones_like(ratio)
    for mask, colour, name in (
        (truly_rigid, COLORS["rigid"], "truly rigid"),
        (~truly_rigid, COLORS["flexible"], "flexible"),
    ):
        rule_ax.scatter(ratio[mask], point_weights[mask], s=6, color=colour, alpha=0.6, label=name)
    rule_ax.axvline(1.0, color="0.4", lw=0.8, ls=":")
    rule_ax.axvline(CUT_RATIO, color="0.4", lw=0.8, ls="--")
    at_mean = float(weight_of_ratio(1.0, power))
    rule_ax.text(1.0, 0.6, f" e = ē: w = {at_mean:.2g}", transform=rule_ax.get_xaxis_transform(), fontsize=8)
    rule_ax.text(CUT_RATIO, 0.3, " cut at 2ē", transform=rule_ax.get_xaxis_transform(), fontsize=8)
    decorate(
        rule_ax,
        title=f"(b) ē = {scale * 1e3:.2f} mm" + (" (weights not used yet)" if k == 0 else ""),
        xlabel="e / ē (no unit)",
        ylabel="weight w (no unit)",
        xlim=(0, 1.25 * CUT_RATIO),
        ylim=(-0.05, 1.1),
    )
    rule_ax.legend(fontsize=7, loc="upper right")

    steps = np.arange(history.n_iterations + 1)
    error = history.rotation_error_deg(applied_rotation)
    error_ax.plot(steps, error, color="0.8", lw=1)
    error_ax.plot(steps[: k + 1], error[: k + 1], color=COLORS["estimated"], marker="o", ms=3)
    decorate(
        error_ax,
        title=f"(c) rotation error {error[k]:.3f}°",
        xlabel="iteration",
        ylabel="rotation error [deg]",
        ylim=(0, 1.05 * error.max()),
    )
    counts = history.n_rigid
    count_ax.plot(steps, counts, color="0.8", lw=1)
    count_ax.plot(steps[: k + 1], counts[: k + 1], color=COLORS["rigid"], marker="o", ms=3, label="rigid set")
    count_ax.axhline(truly_rigid.sum(), color="k", ls="--", lw=0.8, label="truly rigid vertices")
    purity = history.rigid_shares(truly_rigid)[0][k]
    decorate(
        count_ax,
        title=f"(d) {counts[k]} rigid, {purity:.0%} of them truly rigid",
        xlabel="iteration",
        ylabel="vertices in the rigid set",
        ylim=(0, 1.05 * counts.max()),
    )
    count_ax.legend(fontsize=7, loc="upper right")


def iteration_figure(*, figsize=(9.5, 7)):
    """A figure with the four axes of :func:`draw_iteration`; returns ``(figure, axes)``."""
    import matplotlib.pyplot as plt

    fig, grid = plt.subplots(2, 2, figsize=figsize)
    fig.subplots_adjust(hspace=0.55, wspace=0.3, top=0.88)
    return fig, grid.ravel()


def iteration_animation(
    history: FrameHistory,
    vertices,
    truly_rigid,
    applied_rotation,
    *,
    iterations: Sequence[int] | None = None,
    interval_ms: int = 700,
):
    """The iterations of ``history`` as a matplotlib ``FuncAnimation`` (one frame per iteration shown).

    ``iterations`` chooses the iterations shown (default: every one). Show the
    animation in a notebook with :func:`wcme.plotting.animation_html`, which
    needs no kernel and no network.
    """
    from matplotlib.animation import FuncAnimation

    fig, axes = iteration_figure()

    def draw(k):
        draw_iteration(axes, history, k, vertices, truly_rigid, applied_rotation)

    shown = list(range(history.n_iterations + 1)) if iterations is None else [int(k) for k in iterations]
    return FuncAnimation(fig, draw, frames=shown, interval=interval_ms)


def settling_iterations(history: FrameHistory, *, extra: int = 2) -> list[int]:
    """The iterations worth showing: every one until the rigid set stops shrinking, ``extra`` more, the last.

    Past that point only the pose settles, by amounts too small to see.
    """
    counts = history.n_rigid
    changed = np.flatnonzero(np.diff(counts) != 0)
    settled = int(changed[-1]) + 1 if changed.size else 0
    shown = list(range(min(settled + extra, history.n_iterations) + 1))
    return shown if shown[-1] == history.n_iterations else [*shown, history.n_iterations]
