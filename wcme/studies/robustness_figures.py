"""Figures of the robustness study (:mod:`wcme.robustness`): the sweeps, the power bars and the breakdown.

Drawn with the shared chrome of :mod:`wcme.plotting`, in each method's registry style.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .. import robustness
from ..plotting import decorate

#: The three sweeps of the robustness study drawn along their factor.
ROBUSTNESS_SWEEPS = ("flexible_fraction", "noise", "max_deformation")


def draw_sweep(
    ax: Axes,
    summary,
    factor: str,
    metric: str,
    *,
    methods: Sequence[str] | None = None,
    band: bool = True,
) -> None:
    """Median (line) and range over seeds (band) of one metric along one factor's sweep.

    Parameters
    ----------
    ax : matplotlib Axes
    summary : pandas.DataFrame
        :func:`wcme.robustness.summarise` of the study's runs.
    factor, metric : str
        The swept factor (a key of :data:`wcme.robustness.FACTORS`) and the
        metric drawn (a column stem of the summary, e.g. ``"rot_ratio"``).
    methods : sequence of str, optional
        Default :data:`wcme.robustness.METHODS`; each drawn in its registry style.
    band : bool
        Shade the range over seeds.
    """
    methods = robustness.METHODS if methods is None else methods
    styles, labels = robustness.METHOD_STYLES, robustness.METHOD_LABELS
    label, scale = robustness.FACTORS[factor]
    medians = robustness.sweep(summary, factor, metric)
    lows, highs = (robustness.sweep(summary, factor, metric, stat) for stat in ("min", "max"))
    x = medians.index.to_numpy() * scale
    for method in (m for m in methods if m in medians.columns):
        ax.plot(x, medians[method], marker="o", ms=3, label=labels[method], **styles[method])
        if band:
            ax.fill_between(x, lows[method], highs[method], color=styles[method]["color"], alpha=0.12, lw=0)
    ax.axvline(robustness.PAPER_SETTING[factor] * scale, color="0.6", lw=0.8, ls="-.")
    ax.set_xlabel(label)


def _power_bars(ax: Axes, summary) -> None:
    """Panel (d) of :func:`robustness_ratio_figure`: WCME's error ratio by weight power and solver."""
    styles, labels = robustness.METHOD_STYLES, robustness.METHOD_LABELS
    power_ratio = robustness.sweep(summary, "power", "rot_ratio")
    power_low = robustness.sweep(summary, "power", "rot_ratio", "min")
    power_high = robustness.sweep(summary, "power", "rot_ratio", "max")
    width = 0.38
    for offset, method in zip((-width / 2, width / 2), ("wcme", "wcme_linearised")):
        position = np.arange(len(power_ratio)) + offset
        ax.bar(
            position,
            power_ratio[method],
            width,
            color=styles[method]["color"],
            alpha=1.0 if method == "wcme" else 0.5,
            label=labels[method],
        )
        ax.errorbar(
            position,
            power_ratio[method],
            yerr=[power_ratio[method] - power_low[method], power_high[method] - power_ratio[method]],
            fmt="none",
            ecolor="k",
            lw=0.8,
            capsize=3,
        )
    ax.set_xticks(np.arange(len(power_ratio)), [f"cos$^{{{p:g}}}$" for p in power_ratio.index])
    ax.axhline(1, color="k", lw=0.8)
    decorate(
        ax,
        title="(d) WCME's weight power and solver (paper's setting)",
        xlabel="weight function",
        ylabel="rotation error / oracle's",
        legend=True,
    )


def robustness_ratio_figure(summary, *, neighbourhood: float) -> Figure:
    """Rotation error over the oracle's along each sweep (a-c) and by WCME's weight power (d).

    ``neighbourhood`` (times the oracle's error) is drawn as a dotted line.
    """
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    for ax, factor in zip(axes.flat, ROBUSTNESS_SWEEPS):
        draw_sweep(ax, summary, factor, "rot_ratio")
        ax.axhline(1, color="k", lw=0.8)
        ax.axhline(neighbourhood, color="k", lw=0.8, ls=":")
        decorate(ax, ylabel="rotation error / oracle's", yscale="log", legend=False)
    axes[0, 1].set_xscale("log")
    axes[0, 0].set_title("(a) share of flexible vertices")
    axes[0, 1].set_title("(b) noise")
    axes[1, 0].set_title("(c) deformation amplitude")
    _power_bars(axes[1, 1], summary)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=4, bbox_to_anchor=(0.5, 1.03))
    fig.suptitle(
        "Rotation error relative to the oracle (median and range over seeds; dash-dot: the paper's setting)",
        y=1.06,
    )
    fig.tight_layout()
    return fig


def robustness_errors_figure(summary) -> Figure:
    """Absolute rotation (top) and translation (bottom) errors along each sweep."""
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharey="row")
    for column, factor in enumerate(ROBUSTNESS_SWEEPS):
        draw_sweep(axes[0, column], summary, factor, "rot_error_deg")
        draw_sweep(axes[1, column], summary, factor, "tran_error_mm")
        for ax in axes[:, column]:
            ax.set_yscale("log")
            if factor == "noise":
                ax.set_xscale("log")
    axes[0, 0].set_ylabel("mean rotation error [deg]")
    axes[1, 0].set_ylabel("mean translation error [mm]")
    for ax in axes[0]:
        ax.set_xlabel("")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=4, bbox_to_anchor=(0.5, 1.06))
    fig.suptitle("Absolute errors against the truth (median and range over seeds)", y=1.09)
    fig.tight_layout()
    return fig


def robustness_rigid_set_figure(summary) -> Figure:
    """Precision (top) and recall (bottom) of each method's rigid set along two sweeps."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharey="row")
    for column, factor in enumerate(("flexible_fraction", "max_deformation")):
        draw_sweep(axes[0, column], summary, factor, "rigid_precision", band=False)
        draw_sweep(axes[1, column], summary, factor, "rigid_recall", band=False)
        axes[0, column].set_xlabel("")
    axes[0, 0].set_ylabel("precision of the rigid set")
    axes[1, 0].set_ylabel("recall of the rigid set")
    axes[0, 0].set_title("along the share of flexible vertices")
    axes[0, 1].set_title("along the deformation amplitude")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=4, bbox_to_anchor=(0.5, 1.06))
    fig.suptitle("Rigid set against the truth (median over seeds)", y=1.09)
    fig.tight_layout()
    return fig


def breakdown_figure(points, *, largest: float, neighbourhood: float) -> Figure:
    """Each method's breakdown point as a bar; a method without one runs off the sweep, pale and hatched.

    Parameters
    ----------
    points : pandas.Series
        :func:`wcme.robustness.breakdown_points` (NaN: no breakdown).
    largest : float
        The largest swept flexible fraction.
    neighbourhood : float
        The criterion, for the title.
    """
    styles, labels = robustness.METHOD_STYLES, robustness.METHOD_LABELS
    fig, ax = plt.subplots(figsize=(7, 3.6))
    order = list(points.index)
    values = [100 * (largest + 0.05 if math.isnan(v) else v) for v in points]
    bars = ax.barh(range(len(order)), values, color=[styles[m]["color"] for m in order])
    for bar, value in zip(bars, points):
        if math.isnan(value):  # no breakdown: a pale, hatched bar running off the sweep
            bar.set(alpha=0.3, hatch="//")
    for position, value in enumerate(points):
        text = "none within the sweep" if math.isnan(value) else f"{100 * value:.0f} %"
        ax.text(values[position] + 1, position, text, va="center", fontsize=9)
    ax.set_yticks(range(len(order)), [labels[m] for m in order])
    ax.invert_yaxis()
    decorate(
        ax,
        title=f"Breakdown: first share with an error above {neighbourhood:g}× the oracle's",
        xlabel="share of flexible vertices [%]",
        xlim=(0, 100 * largest + 25),
    )
    return fig
