"""Panels of the talking-face figures: Fig. 5b's vertices used and Fig. 7's rebuilt face and error curves.

Each function draws one panel onto an axis it is given, so a notebook lays out
the figure and says what goes where; the data come from :mod:`wcme.talking_face`
and :mod:`wcme.deformation`. Lengths are in metres unless a name says ``cm`` or ``mm``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from wcme import plotting


def draw_used_counts(
    ax: Axes,
    sequence,
    used: np.ndarray,
    peaks: np.ndarray,
    true_mean_mm: np.ndarray,
    n_vertices: int,
    peak_fraction: float,
) -> None:
    """Fig. 5b's top panel: vertices WCME uses per frame, the peak frames, the words and the true deformation.

    Parameters
    ----------
    ax : Axes
    sequence : talking-face sequence
        Its ``time`` (s), ``word_onsets`` (frames), ``fps`` and ``words``.
    used : (F,) int array
        Vertices WCME uses per frame.
    peaks : (F,) bool array
        The peak frames (at least ``peak_fraction`` of their word's maximum deformation).
    true_mean_mm : (F,) array, mm
        The true mean deformation per frame, drawn on a second axis.
    n_vertices : int
        All vertices of the face.
    """
    time_s = sequence.time
    ax.plot(time_s, used, color=plotting.COLORS["rigid"], lw=1, label="vertices used by WCME")
    ax.axhline(n_vertices, color="0.5", lw=0.8, ls=":", label=f"all {n_vertices} vertices")
    ax.plot(
        time_s[peaks],
        used[peaks],
        ".",
        ms=3,
        color=plotting.COLORS["flexible"],
        label=f"peak frames (≥ {peak_fraction:.0%} of the word's maximum)",
    )
    plotting.mark_onsets(ax, sequence.word_onsets / sequence.fps, sequence.words)
    plotting.decorate(ax, xlabel="time [s]", ylabel="vertices used")
    ax.set_ylim(top=n_vertices * 1.06)
    ax.legend(fontsize=8, loc="upper center", ncol=4)
    plotting.deformation_axis(ax, time_s, true_mean_mm, ylabel="true mean deformation [mm]")


def draw_used_vertices(ax: Axes, face, rigid: np.ndarray, title: str) -> None:
    """The face's vertices in the frontal view [cm]: those WCME uses in one frame, and those it leaves out."""
    vertices_cm = face.vertices * 100
    plotting.draw_mesh(ax, vertices_cm, face.faces, color="0.93", edgecolor="0.8")
    ax.scatter(*vertices_cm[rigid, :2].T, s=4, color=plotting.COLORS["rigid"], label="used")
    ax.scatter(*vertices_cm[~rigid, :2].T, s=4, color=plotting.COLORS["flexible"], label="left out")
    plotting.decorate(ax, title=f"{title}: {rigid.sum()}", xlabel="x [cm]", ylabel="y [cm]", legend=False)
    ax.title.set_fontsize(9)


def draw_use_share(ax: Axes, face, share: np.ndarray) -> None:
    """Each vertex coloured by the share of speaking frames WCME uses it in, with its colour bar."""
    vertices_cm = face.vertices * 100
    artist = plotting.draw_mesh(ax, vertices_cm, face.faces, share, cmap="coolwarm_r", vmin=0, vmax=1)
    ax.figure.colorbar(artist, ax=ax, shrink=0.8, label="share of speaking frames used")
    plotting.decorate(
        ax, title="how often each vertex is used while speaking", xlabel="x [cm]", ylabel="y [cm]"
    )
    ax.title.set_fontsize(9)


def draw_rebuilt_face(
    ax: Axes,
    basis,
    k: int,
    frame: int,
    measured: np.ndarray,
    reference: np.ndarray,
    triangles: np.ndarray,
    *,
    enlarge: float,
    sequence_error_mm: float,
) -> None:
    """Fig. 7's top panels: one frame rebuilt from ``k`` basis shapes (grey) over the original (red).

    Parameters
    ----------
    basis : basis shapes
        :func:`wcme.deformation.basis_shapes` of ``measured``.
    measured : (F, N, 3) array, metres
        The deformation the basis was made from.
    reference : (N, 3) array, metres
        The neutral shape the displacements are drawn on.
    triangles : (T, 3) int array
        The triangles shown (the panel is cropped to their vertices).
    enlarge : float
        Displacements are drawn this many times enlarged.
    sequence_error_mm : float
        The mean error with ``k`` shapes over the whole sequence, for the title.
    """
    neutral_cm = reference * 100
    original_cm = neutral_cm + enlarge * measured[frame] * 100
    rebuilt = basis.reconstruct(k)[frame]
    rebuilt_cm = neutral_cm + enlarge * rebuilt * 100
    frame_error = np.linalg.norm(measured[frame] - rebuilt, axis=1).mean() * 1e3
    plotting.draw_mesh(ax, rebuilt_cm, triangles, color="0.72", edgecolor="0.72")
    ax.triplot(original_cm[:, 0], original_cm[:, 1], triangles, color=plotting.COLORS["flexible"], lw=0.35)
    shown = original_cm[np.unique(triangles)]
    ax.set(
        xlim=(shown[:, 0].min() - 1, shown[:, 0].max() + 1),
        ylim=(shown[:, 1].min() - 1, shown[:, 1].max() + 1),
    )
    plotting.decorate(
        ax,
        title=f"k = {k}: {frame_error:.2f} mm here,\n{sequence_error_mm:.3f} mm over the sequence",
        xlabel="x [cm]",
        ylabel="y [cm]",
    )
    ax.title.set_fontsize(9)


def draw_error_curves(
    ax: Axes,
    errors: Mapping[bool, pd.Series],
    centre: bool,
    paper_errors_mm: Mapping[int, float],
    threshold: float,
    noise_floor: float,
) -> None:
    """Fig. 7's error curve: the mean reconstruction error against k, centred and not, and the paper's.

    ``errors`` maps ``centre`` (the basis made about the mean shape or not) to the error
    [m] per k; ``centre`` is the one chosen, drawn in colour. ``threshold`` and
    ``noise_floor`` [m] are drawn as lines.
    """
    for centred, series in errors.items():
        label = ("centred (mean shape + k)" if centred else "not centred (k shapes)") + (
            ", our choice" if centred == centre else ""
        )
        ax.plot(
            series.index,
            series * 1e3,
            "o-",
            ms=3,
            lw=1,
            color="tab:green" if centred == centre else "tab:gray",
            label=label,
        )
    ax.plot(list(paper_errors_mm), list(paper_errors_mm.values()), "k*", ms=11, label="paper (its capture)")
    ax.axhline(threshold * 1e3, color="k", lw=0.8, ls="--", label="0.3 mm")
    ax.axhline(
        noise_floor * 1e3,
        color="tab:orange",
        lw=0.8,
        ls=":",
        label=f"noise floor σ√(8/π) = {noise_floor * 1e3:.2f} mm",
    )
    plotting.decorate(
        ax,
        title="mean reconstruction error per vertex, whole sequence",
        xlabel="number of eigenvectors k",
        ylabel="error [mm]",
        ylim=(0, 1.0),
    )
    ax.legend(fontsize=8)
    ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))


def draw_noise_sensitivity(
    ax: Axes,
    curves: Mapping[float, pd.Series],
    paper_errors_mm: Mapping[int, float],
    threshold: float,
    fps: float,
) -> None:
    """Fig. 7's sensitivity panel: the error curve [mm] per sensor noise level [m], with its noise floor."""
    for level, series in curves.items():
        (line,) = ax.plot(series.index, series * 1e3, "o-", ms=3, lw=1, label=f"noise {level * 1e3:g} mm")
        ax.axhline(level * np.sqrt(8 / np.pi) * 1e3, color=line.get_color(), lw=0.7, ls=":")
    ax.plot(list(paper_errors_mm), list(paper_errors_mm.values()), "k*", ms=11, label="paper")
    ax.axhline(threshold * 1e3, color="k", lw=0.8, ls="--")
    plotting.decorate(
        ax,
        title=f"sensitivity to the sensor noise (true compensation, {fps} fps)",
        xlabel="number of eigenvectors k",
        ylabel="error [mm]",
        ylim=(0, 1.0),
    )
    ax.legend(fontsize=8)


def shown_frame_errors_mm(basis, measured: np.ndarray, frame: int, ks: Sequence[int]) -> dict[int, float]:
    """The mean error per vertex [mm] of one frame rebuilt from each number of shapes in ``ks``."""
    return {
        k: float(np.linalg.norm(measured[frame] - basis.reconstruct(k)[frame], axis=1).mean() * 1e3)
        for k in ks
    }
