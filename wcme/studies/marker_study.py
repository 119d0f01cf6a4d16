"""The AnimFace marker study: the tables, figures and numbers on record of ``real_animface_markers``.

Three AnimFace clips of 41 facial markers, fitted by every method of
:func:`wcme.headpose.fit_methods` onto the first frame; this module draws the
agreement with the skull-marker fit, the floor on the rigid set, the residual,
the deformation map and the basis shapes, and condenses them into the numbers
on record. Lengths are in metres unless a name or column says ``mm`` or ``cm``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from wcme import deformation, headpose, plotting

#: The colours of the three floors on the rigid set in :func:`plot_floor`.
FLOOR_COLORS = {"wcme_no_floor": "tab:red", "wcme_min3": "tab:orange", "wcme": plotting.COLORS["wcme"]}

#: The notebook's closing "what we found", filled in from its recorded numbers.
FINDINGS = """
* **WCME agrees with the skull-marker fit to about a degree**: the median angle between the two
  rotations is {jaw_median_angle_to_skull_deg:.2f}° (jaw), {cheeks_median_angle_to_skull_deg:.2f}°
  (cheeks) and {eyebrows_median_angle_to_skull_deg:.2f}° (eyebrows); the {percentile}th percentile
  {jaw_p95_angle_to_skull_deg:.2g}°, {cheeks_p95_angle_to_skull_deg:.2g}° and
  {eyebrows_p95_angle_to_skull_deg:.2g}°. A fit on all markers is about as close in the median
  ({jaw_median_angle_all_points_to_skull_deg:.2f}°, {cheeks_median_angle_all_points_to_skull_deg:.2f}°,
  {eyebrows_median_angle_all_points_to_skull_deg:.2f}°) but strays further in the jaw clip, where the
  chin and mouth move by centimetres. With no ground truth the skull fit is a reference, not the
  truth: in the eyebrows clip the skull markers themselves deform.
* **Markers used**: WCME keeps a median of {jaw_median_markers_used:.0f}, {cheeks_median_markers_used:.0f}
  and {eyebrows_median_markers_used:.0f} markers and drops the ones that move, as the paper's Fig. 4
  and Fig. 5b describe; the fewest are {jaw_min_markers_used}, {cheeks_min_markers_used} and
  {eyebrows_min_markers_used}, and the floor on the rigid set stops the loop in {jaw_floor_hits},
  {cheeks_floor_hits} and {eyebrows_floor_hits} frames.
* **The floor is needed.** The paper's loop with no floor collapses (ends on fewer
  than three markers, so its rotation is not determined, or lands more than
  {collapse_threshold_deg:g}° from the skull fit) in {jaw_collapsed_frames_no_floor} (jaw),
  {cheeks_collapsed_frames_no_floor} (cheeks) and {eyebrows_collapsed_frames_no_floor} (eyebrows)
  frames. With the lowest floor `wcme.estimate` allows ({low_min_rigid} markers) it collapses in
  {jaw_collapsed_frames_min3}, {cheeks_collapsed_frames_min3} and {eyebrows_collapsed_frames_min3};
  with the default floor in {jaw_collapsed_frames_wcme}, {cheeks_collapsed_frames_wcme} and
  {eyebrows_collapsed_frames_wcme}. The collapses come from one- and two-marker sets.
* **Mean residual after compensation**: WCME {jaw_mean_residual_wcme_mm:.2f} /
  {cheeks_mean_residual_wcme_mm:.2f} / {eyebrows_mean_residual_wcme_mm:.2f} mm against
  {jaw_mean_residual_skull_mm:.2f} / {cheeks_mean_residual_skull_mm:.2f} /
  {eyebrows_mean_residual_skull_mm:.2f} mm for the skull fit, as in Fig. 5a; a fit on all markers
  leaves {jaw_mean_residual_all_points_mm:.2f} / {cheeks_mean_residual_all_points_mm:.2f} /
  {eyebrows_mean_residual_all_points_mm:.2f} mm, as least squares over all markers must: a lower
  residual is not a better head pose.
* **Jitter: WCME's head track is the roughest.** Above {jitter_cutoff_hz:g} Hz its RMS is
  {jaw_jitter_wcme_deg:.2g}°, {cheeks_jitter_wcme_deg:.2g}° and {eyebrows_jitter_wcme_deg:.2g}°, against
  {jaw_jitter_skull_deg:.2g}°, {cheeks_jitter_skull_deg:.2g}° and {eyebrows_jitter_skull_deg:.2g}° for
  the skull fit and {jaw_jitter_all_points_deg:.2g}°, {cheeks_jitter_all_points_deg:.2g}° and
  {eyebrows_jitter_all_points_deg:.2g}° for all markers: markers switching in and out of the rigid set
  from frame to frame make the pose jump. A user who needs a smooth track should filter WCME's pose
  or smooth its weights over time.
* **Basis shapes** (after WCME): the mean error per marker is {jaw_error_k3_mm:.2f} /
  {cheeks_error_k3_mm:.2f} / {eyebrows_error_k3_mm:.2f} mm with three shapes and {jaw_error_k8_mm:.2f} /
  {cheeks_error_k8_mm:.2f} / {eyebrows_error_k8_mm:.2f} mm with eight, and drops below
  {threshold_mm:g} mm at k = {jaw_first_k_below_0p3mm}, {cheeks_first_k_below_0p3mm} and
  {eyebrows_first_k_below_0p3mm}. The paper's Fig. 7 reaches {paper_error_k3_mm:g} mm with three and
  {paper_error_k8_mm:g} mm with eight on its own data; these real exercises need more shapes (marker
  noise and pose error are in the deformation too).
"""


def clip_overview(captures: Mapping) -> pd.DataFrame:
    """One row per clip: its file, frames, markers, rate, length, missing samples and face width."""
    return pd.DataFrame(
        {
            clip: {
                "file": c.source,
                "frames": c.n_frames,
                "markers": c.n_markers,
                "rate [Hz]": c.frame_rate,
                "seconds": round(c.n_frames / c.frame_rate, 2),
                "missing samples": int(c.missing.sum()),
                "face width [cm]": round(100 * float(np.ptp(c.points[0, :, 0])), 1),
            }
            for clip, c in captures.items()
        }
    ).T


def plot_agreement(captures: Mapping, results: Mapping, clips: Sequence[str]) -> Figure:
    """Per clip: the angle of WCME and of all markers to the skull-marker fit (left), markers used (right)."""
    fig, axes = plt.subplots(len(clips), 2, figsize=(11, 8), sharex="row")
    for row, clip in enumerate(clips):
        time = captures[clip].times
        for method in ("wcme", "all_points"):
            angle = headpose.rotation_angle_between(results[clip][method], results[clip]["predefined"])
            axes[row, 0].plot(
                time,
                angle,
                lw=0.8,
                color=plotting.COLORS[method],
                label=f"{headpose.METHOD_LABELS[method]} vs skull markers",
            )
        plotting.decorate(
            axes[row, 0],
            title=f"{clip}: rotation difference to the skull-marker fit",
            xlabel="time [s]",
            ylabel="angle [deg]",
            legend=row == 0,
        )
        used = results[clip]["wcme"].n_rigid
        axes[row, 1].plot(time, used, lw=0.8, color=plotting.COLORS["wcme"], label="WCME")
        axes[row, 1].axhline(5, color="black", ls="--", lw=0.8, label="floor (10 % = 5)")
        plotting.decorate(
            axes[row, 1],
            title=f"{clip}: markers used per frame",
            xlabel="time [s]",
            ylabel="markers classed rigid",
            ylim=(0, 45),
            legend=False,
        )
    axes[0, 1].legend(loc="upper right", ncols=2, frameon=True, framealpha=0.9)
    fig.text(0.01, -0.01, "Data: AnimFace, Miguel Ramos Carretero, CC BY-SA 4.0", fontsize=8)
    fig.tight_layout()
    return fig


def plot_floor(
    captures: Mapping,
    results: Mapping,
    clips: Sequence[str],
    collapse_degrees: float,
    angle_shown_from: float,
) -> Figure:
    """Per clip in ``clips``: the angle to the skull fit with no floor, the lowest floor and the default.

    Log scale; angles below ``angle_shown_from`` [deg] are drawn at it, and the frames where
    the unfloored loop collapses (under 3 rigid markers or over ``collapse_degrees``) are marked.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
    for ax, clip in zip(axes, clips):
        time = captures[clip].times
        for method in ("wcme_no_floor", "wcme_min3", "wcme"):
            angle = headpose.rotation_angle_between(results[clip][method], results[clip]["predefined"])
            ax.semilogy(
                time,
                np.maximum(angle, angle_shown_from),
                lw=0.8,
                label=headpose.METHOD_LABELS[method],
                color=FLOOR_COLORS[method],
            )
        unfloored = results[clip]["wcme_no_floor"]
        angle = headpose.rotation_angle_between(unfloored, results[clip]["predefined"])
        collapsed = (angle > collapse_degrees) | (unfloored.n_rigid < 3)
        ax.plot(
            time[collapsed],
            np.maximum(angle, angle_shown_from)[collapsed],
            "x",
            color="tab:red",
            ms=5,
            label=f"collapsed, no floor (< 3 rigid markers or > {collapse_degrees:g}° off)",
        )
        plotting.decorate(
            ax,
            title=f"{clip}: rotation difference to the skull-marker fit",
            xlabel="time [s]",
            ylabel=f"angle [deg] (log; below {angle_shown_from:g} drawn at it)",
            legend=clip == clips[0],
        )
    fig.tight_layout()
    return fig


def residual_per_frame(captures: Mapping, results: Mapping, clips: Sequence[str]) -> dict[str, pd.DataFrame]:
    """Per clip, the mean marker distance to the reference after compensation [mm], per frame and method."""
    return {
        clip: pd.DataFrame(
            {
                method: np.nanmean(results[clip][method].residuals, axis=1) * 1000
                for method in ("wcme", "predefined", "all_points")
            },
            index=captures[clip].times,
        )
        for clip in clips
    }


def plot_residual(residuals: Mapping[str, pd.DataFrame], clips: Sequence[str]) -> Figure:
    """Fig. 5a on real markers: each method's mean marker distance left per frame [mm], one panel per clip."""
    fig, axes = plt.subplots(len(clips), 1, figsize=(9, 7.5), sharex=True)
    for ax, clip in zip(axes, clips):
        for method, series in residuals[clip].items():
            label = "skull markers" if method == "predefined" else headpose.METHOD_LABELS[method]
            ax.plot(series.index, series, lw=0.8, color=plotting.COLORS[method], label=label)
        plotting.decorate(
            ax,
            title=f"{clip}: mean marker distance to the reference after compensation",
            ylabel="distance [mm]",
            legend=clip == clips[0],
        )
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def compensated_by(
    captures: Mapping, results: Mapping, clips: Sequence[str], method: str, reference_frame: int
) -> dict[str, np.ndarray]:
    """Per clip, the deformation left after ``method``'s compensation onto ``reference_frame``: (F, N, 3)."""
    return {
        clip: deformation.compensated_deformation(
            captures[clip].points[reference_frame], captures[clip].points, results[clip][method]
        )
        for clip in clips
    }


def plot_map(
    captures: Mapping,
    levels: Mapping[str, np.ndarray],
    used_share: Mapping[str, np.ndarray],
    triangles: np.ndarray,
    skull_index: np.ndarray,
    clips: Sequence[str],
    reference_frame: int,
) -> Figure:
    """Fig. 6 on real markers: per clip the normalised deformation level (top) and WCME's use (bottom).

    Frontal view of the reference frame; the skull markers are ringed.
    """
    fig, axes = plt.subplots(2, len(clips), figsize=(12, 8.5))
    for col, clip in enumerate(clips):
        reference = captures[clip].points[reference_frame]
        for row, (values, label, cmap) in enumerate(
            [
                (levels[clip], "normalised level of deformation", "coolwarm"),
                (used_share[clip], "share of frames used by WCME", "viridis"),
            ]
        ):
            ax = axes[row, col]
            artist = plotting.draw_mesh(
                ax, reference, triangles, values, cmap=cmap, vmin=0, vmax=1, edgecolor="0.3"
            )
            ax.scatter(*reference[:, :2].T, s=8, color="black")
            ax.scatter(
                *reference[skull_index, :2].T,
                s=70,
                facecolors="none",
                edgecolors="black",
                label="skull markers (ringed)" if (row, col) == (0, 0) else None,
            )
            ax.axis("off")
            plotting.decorate(ax, title=f"{clip}: {label}", legend=False)
            fig.colorbar(artist, ax=ax, shrink=0.7, label=label)
    fig.legend(loc="lower right")
    fig.text(
        0.01,
        0.0,
        "Data: AnimFace, Miguel Ramos Carretero, CC BY-SA 4.0. Frontal view of the "
        "reference frame (x, y); dots are markers.",
        fontsize=8,
    )
    fig.tight_layout()
    return fig


def map_table(
    names: np.ndarray,
    levels: Mapping[str, np.ndarray],
    used_share: Mapping[str, np.ndarray],
    skull_index: np.ndarray,
    clips: Sequence[str],
) -> pd.DataFrame:
    """Per clip: the three most deformed markers, and the skull markers' mean level and share used.

    ``names`` are the markers' names (the clips share one layout); the share used by the
    other markers is given beside the skull markers'.
    """
    return pd.DataFrame(
        {
            clip: {
                "most deformed": ", ".join(names[np.argsort(levels[clip])[::-1][:3]]),
                "skull markers' mean level": round(float(levels[clip][skull_index].mean()), 3),
                "skull markers' share used": round(float(used_share[clip][skull_index].mean()), 3),
                "other markers' share used": round(float(np.delete(used_share[clip], skull_index).mean()), 3),
            }
            for clip in clips
        }
    ).T


def reconstruction_errors_mm(
    compensated: Mapping[str, np.ndarray], ks: Sequence[int], bases: Mapping | None = None
) -> pd.DataFrame:
    """Fig. 7 per clip: the mean error per marker [mm] rebuilding ``compensated`` from k basis shapes.

    Rows are ``ks``, columns the clips; ``bases`` (per clip) are made with
    :func:`wcme.deformation.basis_shapes` when not given.
    """
    if bases is None:
        bases = {clip: deformation.basis_shapes(values) for clip, values in compensated.items()}
    return pd.DataFrame(
        {
            clip: deformation.reconstruction_error(values, bases[clip], ks=ks) * 1000
            for clip, values in compensated.items()
        }
    )


def plot_basis(
    captures: Mapping,
    errors_mm: pd.DataFrame,
    skull_errors_mm: pd.DataFrame,
    bases: Mapping,
    triangles: np.ndarray,
    clips: Sequence[str],
    reference_frame: int,
) -> Figure:
    """Fig. 7 on real markers: the error against k after WCME and after the skull fit (top), and the
    jaw clip's first three basis shapes as arrows at their RMS amplitude (bottom)."""
    fig = plt.figure(figsize=(12, 7.5))
    grid = fig.add_gridspec(2, 3, height_ratios=(1, 1.1))
    ax = fig.add_subplot(grid[0, :])
    for clip, color in zip(clips, ("tab:blue", "tab:orange", "tab:green")):
        ax.plot(errors_mm.index, errors_mm[clip], "-o", ms=3, color=color, label=f"{clip}, WCME")
        ax.plot(
            skull_errors_mm.index,
            skull_errors_mm[clip],
            "--",
            color=color,
            lw=0.8,
            label=f"{clip}, skull markers",
        )
    ax.axhline(0.3, color="black", ls=":", lw=0.8, label="0.3 mm")
    plotting.decorate(
        ax,
        title="Reconstruction from the first k basis shapes",
        xlabel="number of basis shapes k",
        ylabel="mean error per marker [mm]",
        yscale="log",
    )
    jaw_reference = captures["jaw"].points[reference_frame]
    rms_coefficient = bases["jaw"].singular_values / np.sqrt(captures["jaw"].n_frames)
    for k in range(3):
        ax = fig.add_subplot(grid[1, k])
        plotting.draw_mesh(ax, jaw_reference, triangles, edgecolor="0.6")
        shape_mm = bases["jaw"].shapes[k] * rms_coefficient[k] * 1000
        longest_mm = float(np.linalg.norm(shape_mm[:, :2], axis=1).max())
        key_mm = float(f"{longest_mm / 2:.0g}")
        arrows = ax.quiver(
            *jaw_reference[:, :2].T,
            *shape_mm[:, :2].T,
            angles="xy",
            scale_units="xy",
            scale=longest_mm / 0.03,
            color="tab:red",
            width=0.006,
        )
        ax.quiverkey(arrows, 0.1, 0.03, key_mm, f"{key_mm:g} mm", labelpos="E", coordinates="axes")
        ax.axis("off")
        share = bases["jaw"].explained_variance_ratio[k]
        plotting.decorate(ax, title=f"jaw: basis shape {k + 1} ({share:.0%} of the energy)")
    fig.text(
        0.01,
        0.0,
        "Arrows: frontal (x, y) part of each shape at its RMS amplitude over the clip "
        "(own scale per panel). Data: AnimFace, M. Ramos Carretero, CC BY-SA 4.0.",
        fontsize=8,
    )
    fig.tight_layout()
    return fig


def plot_jitter(
    captures: Mapping,
    results: Mapping,
    summary: pd.DataFrame,
    shown: Sequence[str],
    clips: Sequence[str],
    jitter_cutoff_hz: float,
) -> Figure:
    """The jaw clip's head rotation about x per method (top), every clip's jitter per method (bottom, log)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 7))
    jaw_time = captures["jaw"].times
    for method in ("predefined", "all_points", "wcme"):
        label = "skull markers" if method == "predefined" else headpose.METHOD_LABELS[method]
        axes[0].plot(
            jaw_time,
            headpose.pose_angles(results["jaw"][method])[:, 0],
            lw=0.8,
            color=plotting.COLORS[method],
            label=label,
        )
    plotting.decorate(axes[0], title="jaw: head rotation about x", xlabel="time [s]", ylabel="rot x [deg]")
    jitter = summary["jitter [deg]"].unstack("method")[list(shown)].loc[list(clips)]
    jitter.rename(
        columns=lambda m: "skull markers" if m == "predefined" else headpose.METHOD_LABELS[m]
    ).plot.bar(ax=axes[1], logy=True, rot=0, color=[plotting.COLORS.get(m, "tab:olive") for m in shown])
    plotting.decorate(
        axes[1],
        title=f"Jitter of the head pose above {jitter_cutoff_hz:g} Hz",
        xlabel="clip",
        ylabel="RMS [deg] (log)",
    )
    fig.tight_layout()
    return fig


def jitter_sensitivity(
    captures: Mapping,
    results: Mapping,
    shown: Sequence[str],
    clips: Sequence[str],
    cutoffs_hz: Sequence[float],
) -> pd.DataFrame:
    """The jitter [deg] of each method in ``shown`` (rows) per clip and cutoff frequency (columns)."""
    return pd.DataFrame(
        {
            (clip, f"{cutoff:g} Hz"): {
                method: float(
                    np.linalg.norm(
                        headpose.high_frequency_rms(
                            headpose.pose_angles(results[clip][method]),
                            captures[clip].frame_rate,
                            cutoff_hz=cutoff,
                        )
                    )
                )
                for method in shown
            }
            for clip in clips
            for cutoff in cutoffs_hz
        }
    )


def marker_headline(
    summary: pd.DataFrame,
    errors_mm: pd.DataFrame,
    first_below: Mapping[str, int],
    clips: Sequence[str],
    *,
    jitter_cutoff_hz: float,
    collapse_degrees: float,
    low_min_rigid: int,
    threshold_mm: float,
) -> dict:
    """The notebook's numbers on record: per clip, from :func:`wcme.headpose.compare_clips`'s ``summary``
    (by clip and method) and the reconstruction errors, then the parameters and the paper's Fig. 7 values."""
    headline = {}
    for clip in clips:
        rows = summary.loc[clip]
        headline.update(
            {
                f"{clip}_median_angle_to_skull_deg": rows.loc["wcme", "median angle [deg]"],
                f"{clip}_p95_angle_to_skull_deg": rows.loc["wcme", "p95 angle [deg]"],
                f"{clip}_median_angle_all_points_to_skull_deg": rows.loc["all_points", "median angle [deg]"],
                f"{clip}_floor_hits": int(rows.loc["wcme", "floor hits"]),
                f"{clip}_floor_hits_min3": int(rows.loc["wcme_min3", "floor hits"]),
                f"{clip}_min_markers_used": int(rows.loc["wcme", "min markers used"]),
                f"{clip}_median_markers_used": rows.loc["wcme", "median markers used"],
                f"{clip}_collapsed_frames_wcme": int(rows.loc["wcme", "collapsed frames"]),
                f"{clip}_collapsed_frames_min3": int(rows.loc["wcme_min3", "collapsed frames"]),
                f"{clip}_collapsed_frames_no_floor": int(rows.loc["wcme_no_floor", "collapsed frames"]),
                f"{clip}_mean_residual_wcme_mm": rows.loc["wcme", "mean residual [mm]"],
                f"{clip}_mean_residual_skull_mm": rows.loc["predefined", "mean residual [mm]"],
                f"{clip}_mean_residual_all_points_mm": rows.loc["all_points", "mean residual [mm]"],
                f"{clip}_jitter_wcme_deg": rows.loc["wcme", "jitter [deg]"],
                f"{clip}_jitter_skull_deg": rows.loc["predefined", "jitter [deg]"],
                f"{clip}_jitter_all_points_deg": rows.loc["all_points", "jitter [deg]"],
                f"{clip}_error_k3_mm": errors_mm.loc[3, clip],
                f"{clip}_error_k8_mm": errors_mm.loc[8, clip],
                f"{clip}_first_k_below_0p3mm": first_below[clip],
            }
        )
    headline["jitter_cutoff_hz"] = jitter_cutoff_hz
    headline["collapse_threshold_deg"] = collapse_degrees
    headline["low_min_rigid"] = low_min_rigid
    headline["percentile"] = 95  # the "p95 angle" column of the summary
    headline["threshold_mm"] = threshold_mm
    headline.update(paper_error_k3_mm=0.42, paper_error_k8_mm=0.26, paper_first_k_below=8)
    return headline


def compare_with_skull(
    results: Mapping[str, Mapping],
    captures: Mapping,
    clips: Sequence[str],
    *,
    cutoff_hz: float,
    collapse_degrees: float,
) -> pd.DataFrame:
    """Every method of every marker clip against the skull-marker fit, indexed by (clip, method).

    :func:`wcme.headpose.compare_clips` with ``against="predefined"`` (the skull markers'
    fit): the angle between the rotations, collapses (frames over ``collapse_degrees``),
    the markers used, and the jitter above ``cutoff_hz``.
    """
    return headpose.compare_clips(
        {clip: results[clip] for clip in clips},
        {clip: captures[clip].frame_rate for clip in clips},
        against="predefined",
        cutoff_hz=cutoff_hz,
        collapse_degrees=collapse_degrees,
    )
