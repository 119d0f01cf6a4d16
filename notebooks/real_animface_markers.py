# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
#   wcme:
#     requires_data:
#     - animface
# ---

# %% [markdown]
# # WCME on real facial markers (AnimFace)
#
# **What the paper claims.** WCME finds the rigid head motion without being
# told which points are rigid: it keeps most points while the face is at
# rest and drops the deforming ones (Fig. 4, Fig. 5b), and its compensation
# leaves less deformation than a fit on a predefined set of rigid points
# (Fig. 5a). The compensated deformation is then mapped over the face
# (Fig. 6) and decomposed into basis shapes, a few of which rebuild it to
# a fraction of a millimetre (Fig. 7). The paper shows this on its own
# sequences only.
#
# **What we do here.** The same analysis on three real optical facial
# motion-capture clips with 41 markers at 60 Hz (jaw, cheek and eyebrow
# exercises), comparing WCME with a least-squares fit on the five skull
# markers (forehead left/middle/right, nose top, nose tip) and with a fit on
# all markers. There is no ground truth, so the methods are compared with
# each other, by the deformation they leave, and by how smooth their head
# tracks are. We also test the floor on the rigid set that `wcme.estimate`
# adds to the paper's loop.
#
# **Data credit.** Motion capture from *AnimFace* by Miguel Ramos Carretero
# (thesis "Efficient Facial Animation Integrating Euclidean and Geodesic
# Distance-Based Algorithms into Radial Basis Function Interpolation",
# Bournemouth University, 2019), github.com/bigoMay/AnimFace, folder
# `MoCapData/`, licensed **CC BY-SA 4.0**. The figures of this notebook are
# derived from it and carry the same licence. The files are not in this
# repository: `wcme.datasets` reads them from `$WCME_DATA_DIR` or
# `../shared/data/animface`, or downloads them (hash-checked).

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import wcme
from wcme import datasets, deformation, headpose, measurements, plotting, workbook
from wcme.plotting import marker_layout_triangles

RANDOM_SEED = 5
rng = np.random.default_rng(RANDOM_SEED)  # nothing here is random; kept for the skeleton
plotting.use_style()

# %%
print(datasets.ANIMFACE_CREDIT)

# %% [markdown]
# ## Parameters

# %%
CLIPS = ("jaw", "cheeks", "eyebrows")
REFERENCE_FRAME = 0  # the paper's reference: the first frame
POWER = 2.0  # cos² weights, the paper's choice
MIN_RIGID = 0.1  # wcme.estimate's default floor: 10 % of 41 markers = 5
LOW_MIN_RIGID = 3  # the lowest floor wcme.estimate allows
MAX_ITERATIONS = wcme.estimator.DEFAULT_MAX_ITERATIONS  # the library's cap (2000); these
#                        clips need up to about 1,000 iterations
COLLAPSE_DEGREES = 10.0  # a frame this far from the skull fit is a collapse
JITTER_CUTOFF_HZ = 5.0  # head-pose content above this counts as jitter
JITTER_CUTOFFS_HZ = (2.0, 5.0, 10.0)  # sensitivity of the jitter ranking
KS = range(0, 41)  # numbers of basis shapes for the reconstruction error
SKULL = datasets.SKULL_MARKERS

# %% [markdown]
# ## The clips
# Each clip is read from its Maya ASCII scene (centimetres, converted to metres).

# %%
captures = {clip: datasets.load_clip(clip) for clip in CLIPS}

# %%
# NBVAL_CHECK_OUTPUT
overview = pd.DataFrame(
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
overview

# %% [markdown]
# ## Head motion by every method
# For each clip: WCME with its default floor (5 markers), WCME with the
# lowest floor the library allows (3), the paper's loop with no floor at
# all, the skull markers, and all markers.

# %%
results = {
    clip: headpose.fit_methods(
        c.points[REFERENCE_FRAME],
        c.points,
        c.marker_indices(SKULL),
        power=POWER,
        min_rigid=MIN_RIGID,
        low_min_rigid=LOW_MIN_RIGID,
        max_iterations=MAX_ITERATIONS,
    )
    for clip, c in captures.items()
}

# %% [markdown]
# One row per clip and method: the angle between its rotation and the skull
# fit's per frame (median, 95th percentile, max), frames more than 10° off,
# floor hits, markers used, the mean residual after compensation (mean over
# frames and all 41 markers of the distance to the reference), and the
# jitter of the head track.

# %%
summary = headpose.compare_clips(
    {clip: results[clip] for clip in CLIPS},
    {clip: captures[clip].frame_rate for clip in CLIPS},
    against="predefined",
    cutoff_hz=JITTER_CUTOFF_HZ,
    collapse_degrees=COLLAPSE_DEGREES,
)
workbook.save_table(summary, "real_animface_markers", float_format="%.6g")

# %%
# NBVAL_CHECK_OUTPUT
workbook.rounded(summary, 3)

# %% [markdown]
# ## Agreement with the skull markers, and markers used per frame
# Left: the angle between each method's head rotation and the skull fit's,
# per frame. Right: how many markers WCME keeps as rigid, with its floor.

# %%
fig, axes = plt.subplots(len(CLIPS), 2, figsize=(11, 8), sharex="row")
for row, clip in enumerate(CLIPS):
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
plotting.savefig("real_animface_markers", fig)
# %% [markdown]
# ## The floor on the rigid set
# The paper's loop has no floor. Without one, the rigid set shrinks in some
# frames to two markers, which leave the rotation about the line through them
# undetermined: any angle about that line fits them equally well, and which
# one the solver returns depends on round-off (it can be far from the head's
# pose, or by chance close to it). Such frames count as collapsed whatever
# angle they land on. A floor of 3 already stops this, and the default floor
# of 5 too.

# %%
# NBVAL_CHECK_OUTPUT
floor_table = summary.loc[
    [(clip, method) for clip in CLIPS for method in ("wcme_no_floor", "wcme_min3", "wcme")],
    ["collapsed frames", "max angle [deg]", "floor hits", "min markers used", "unsettled frames"],
]
floor_table.round(2)

# %%
ANGLE_SHOWN_FROM = 1e-3  # degrees: smaller angles (frame 0 is the reference: 0) are drawn at this
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
for ax, clip in zip(axes, ("jaw", "cheeks")):
    time = captures[clip].times
    for method in ("wcme_no_floor", "wcme_min3", "wcme"):
        angle = headpose.rotation_angle_between(results[clip][method], results[clip]["predefined"])
        ax.semilogy(
            time,
            np.maximum(angle, ANGLE_SHOWN_FROM),
            lw=0.8,
            label=headpose.METHOD_LABELS[method],
            color={"wcme_no_floor": "tab:red", "wcme_min3": "tab:orange", "wcme": plotting.COLORS["wcme"]}[
                method
            ],
        )
    unfloored = results[clip]["wcme_no_floor"]
    angle = headpose.rotation_angle_between(unfloored, results[clip]["predefined"])
    collapsed = (angle > COLLAPSE_DEGREES) | (unfloored.n_rigid < 3)
    ax.plot(
        time[collapsed],
        np.maximum(angle, ANGLE_SHOWN_FROM)[collapsed],
        "x",
        color="tab:red",
        ms=5,
        label=f"collapsed, no floor (< 3 rigid markers or > {COLLAPSE_DEGREES:g}° off)",
    )
    plotting.decorate(
        ax,
        title=f"{clip}: rotation difference to the skull-marker fit",
        xlabel="time [s]",
        ylabel=f"angle [deg] (log; below {ANGLE_SHOWN_FROM:g} drawn at it)",
        legend=clip == "jaw",
    )
fig.tight_layout()
plotting.savefig("real_animface_markers_floor", fig)
# %% [markdown]
# ## Deformation left after compensation (Fig. 5a on real markers)
# The mean distance of the 41 markers to the reference pose per frame, after
# removing each method's head motion. What remains is the facial deformation
# plus whatever head motion the method missed.

# %%
residual_per_frame = {
    clip: pd.DataFrame(
        {
            method: np.nanmean(results[clip][method].residuals, axis=1) * 1000
            for method in ("wcme", "predefined", "all_points")
        },
        index=captures[clip].times,
    )
    for clip in CLIPS
}

# %%
fig, axes = plt.subplots(len(CLIPS), 1, figsize=(9, 7.5), sharex=True)
for ax, clip in zip(axes, CLIPS):
    for method, series in residual_per_frame[clip].items():
        label = "skull markers" if method == "predefined" else headpose.METHOD_LABELS[method]
        ax.plot(series.index, series, lw=0.8, color=plotting.COLORS[method], label=label)
    plotting.decorate(
        ax,
        title=f"{clip}: mean marker distance to the reference after compensation",
        ylabel="distance [mm]",
        legend=clip == CLIPS[0],
    )
axes[-1].set_xlabel("time [s]")
fig.tight_layout()
plotting.savefig("real_animface_markers_residual", fig)
# %% [markdown]
# ## Deformation map over the 41 markers (Fig. 6 on real markers)
# The compensated deformation (after WCME) of each marker, averaged over the
# clip and normalised to the largest, drawn on a Delaunay triangulation of
# the frontal (x, y) projection of the reference frame. Below it: the share
# of frames in which WCME used each marker. The five skull markers are ringed.

# %%
compensated = {
    clip: deformation.compensated_deformation(
        captures[clip].points[REFERENCE_FRAME], captures[clip].points, results[clip]["wcme"]
    )
    for clip in CLIPS
}
levels = {clip: deformation.deformation_map(compensated[clip]) for clip in CLIPS}
used_share = {clip: results[clip]["wcme"].rigid.mean(axis=0) for clip in CLIPS}
layout = captures["jaw"].points[REFERENCE_FRAME]
triangles = marker_layout_triangles(layout, axes=(0, 1))
skull_index = captures["jaw"].marker_indices(SKULL)

# %%
fig, axes = plt.subplots(2, len(CLIPS), figsize=(12, 8.5))
for col, clip in enumerate(CLIPS):
    reference = captures[clip].points[REFERENCE_FRAME]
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
plotting.savefig("real_animface_markers_map", fig)
# %% [markdown]
# The markers that deform most, and how much the skull markers deform, per clip:

# %%
# NBVAL_CHECK_OUTPUT
names = np.array(captures["jaw"].marker_names)
map_table = pd.DataFrame(
    {
        clip: {
            "most deformed": ", ".join(names[np.argsort(levels[clip])[::-1][:3]]),
            "skull markers' mean level": round(float(levels[clip][skull_index].mean()), 3),
            "skull markers' share used": round(float(used_share[clip][skull_index].mean()), 3),
            "other markers' share used": round(float(np.delete(used_share[clip], skull_index).mean()), 3),
        }
        for clip in CLIPS
    }
).T
map_table

# %% [markdown]
# ## Basis shapes and reconstruction error against k (Fig. 7 on real markers)
# An SVD of each clip's compensated deformation (after WCME and, for
# comparison, after the skull fit); the mean error per marker when the
# deformation is rebuilt from the first k shapes.

# %%
bases = {clip: deformation.basis_shapes(compensated[clip]) for clip in CLIPS}
errors_mm = pd.DataFrame(
    {clip: deformation.reconstruction_error(compensated[clip], bases[clip], ks=KS) * 1000 for clip in CLIPS}
)
skull_compensated = {
    clip: deformation.compensated_deformation(
        captures[clip].points[REFERENCE_FRAME], captures[clip].points, results[clip]["predefined"]
    )
    for clip in CLIPS
}
skull_errors_mm = pd.DataFrame(
    {
        clip: deformation.reconstruction_error(
            skull_compensated[clip], deformation.basis_shapes(skull_compensated[clip]), ks=KS
        )
        * 1000
        for clip in CLIPS
    }
)

# %%
# NBVAL_CHECK_OUTPUT
first_below = {clip: int(errors_mm.index[errors_mm[clip] < 0.3][0]) for clip in CLIPS}
print("mean error per marker [mm], WCME-compensated:")
print(errors_mm.loc[[0, 1, 2, 3, 8]].round(3).to_string())
print("first k below 0.3 mm:", first_below)

# %%
fig = plt.figure(figsize=(12, 7.5))
grid = fig.add_gridspec(2, 3, height_ratios=(1, 1.1))
ax = fig.add_subplot(grid[0, :])
for clip, color in zip(CLIPS, ("tab:blue", "tab:orange", "tab:green")):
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
jaw_reference = captures["jaw"].points[REFERENCE_FRAME]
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
plotting.savefig("real_animface_markers_basis", fig)
# %% [markdown]
# ## Jitter of the head-pose tracks
# A real head moves smoothly; what a 5 Hz high-pass filter lets through a
# head-pose track is mostly estimation noise. Top: the head's rotation about
# the x axis (nodding) in the jaw clip. Bottom: the jitter (RMS length of the
# high-passed Euler-angle vector) per method and clip; the loop without a
# floor is left out (on its collapsed frames the rotation is not determined).

# %%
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
shown = ["wcme", "wcme_min3", "predefined", "all_points"]
jitter = summary["jitter [deg]"].unstack("method")[shown].loc[list(CLIPS)]
jitter.rename(columns=lambda m: "skull markers" if m == "predefined" else headpose.METHOD_LABELS[m]).plot.bar(
    ax=axes[1], logy=True, rot=0, color=[plotting.COLORS.get(m, "tab:olive") for m in shown]
)
plotting.decorate(
    axes[1],
    title=f"Jitter of the head pose above {JITTER_CUTOFF_HZ:g} Hz",
    xlabel="clip",
    ylabel="RMS [deg] (log)",
)
fig.tight_layout()
plotting.savefig("real_animface_markers_jitter", fig)
# %% [markdown]
# How the jitter depends on the cutoff (RMS in degrees):

# %%
# NBVAL_CHECK_OUTPUT
sensitivity = pd.DataFrame(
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
        for clip in CLIPS
        for cutoff in JITTER_CUTOFFS_HZ
    }
)
sensitivity.round(4)

# %% [markdown]
# ## Headline numbers

# %%
# NBVAL_CHECK_OUTPUT
headline = {}
for clip in CLIPS:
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
headline["jitter_cutoff_hz"] = JITTER_CUTOFF_HZ
headline["collapse_threshold_deg"] = COLLAPSE_DEGREES
headline["low_min_rigid"] = LOW_MIN_RIGID
headline["percentile"] = 95  # the "p95 angle" column of the summary
headline["threshold_mm"] = 0.3
headline.update(paper_error_k3_mm=0.42, paper_error_k8_mm=0.26, paper_first_k_below=8)
for key, value in headline.items():
    print(f"{key:48s} {value:.4g}" if isinstance(value, float) else f"{key:48s} {value}")

# %%
measurements.record("real_animface_markers", **headline)

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "real_animface_markers",
    """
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
""",
)

# %%
workbook.print_versions()
