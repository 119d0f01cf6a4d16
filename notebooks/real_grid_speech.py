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
#     - grid-mediapipe
# ---

# %% [markdown]
# # WCME on real speech: MediaPipe face meshes of GRID sentences
#
# **What the paper claims.** On a face captured while speaking, WCME keeps
# most points in the pauses and fewest at the peaks of deformation
# (Fig. 5b), leaves about as little deformation as a fit on a predefined set
# of rigid points (Fig. 5a), maps the deformation to the mouth and cheeks
# (Fig. 6), and a few basis shapes rebuild it: 0.42 mm mean error per vertex
# with 3, 0.26 mm with 8 (Fig. 7).
#
# **What we do here.** The same analysis on seven real talkers, each saying
# one GRID sentence, tracked from ordinary video by MediaPipe FaceMesh: 468
# landmarks that are the vertices of MediaPipe's canonical face mesh, 75
# frames at 25 fps. This is what many users have, so we also compare WCME's
# head pose with the usual answer for such tracks, MediaPipe's own weighted
# Procrustes fit on 33 fixed landmarks, and with a fit on all landmarks.
#
# **What the data are and are not.** The 3-D points are estimated by a
# neural network from single video frames. x and y are image pixels; z is
# the network's relative depth, not a measurement, and has no physical
# unit. To speak in millimetres we scale every clip so that its median
# distance between the outer eye corners (landmarks 33 and 263, in the image
# plane) equals an assumed `EYE_CORNER_DISTANCE_M` (9 cm): every "mm" below
# rests on that assumption, and z is scaled with x, not measured. Where z
# matters we repeat the analysis in the image plane only.
#
# **Data credit.** Video: the GRID audiovisual sentence corpus, Martin Cooke,
# Jon Barker, Stuart Cunningham and Xu Shao, "An audio-visual corpus for
# speech perception and automatic speech recognition", J. Acoust. Soc. Am.
# 120(5), 2421–2424 (2006), licensed **CC BY 4.0**; the seven clips as
# redistributed in github.com/rizkiarm/LipNet. Face mesh and head-pose
# weights: MediaPipe's `geometry_pipeline_metadata_landmarks.pbtxt`,
# © 2020 The MediaPipe Authors, **Apache-2.0**. The tracks were made with
# `scripts/mediapipe_facemesh.py` (see the README). The files are not in
# this repository: `wcme.datasets` reads them, hash-checked, from
# `$WCME_DATA_DIR/grid-mediapipe` or `../shared/data/grid-mediapipe`.

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from wcme import datasets, deformation, facemesh, headpose, measurements, plotting, workbook

RANDOM_SEED = 14
rng = np.random.default_rng(RANDOM_SEED)  # nothing here is random; kept for the skeleton
plotting.use_style()

# %%
print(datasets.GRID_CREDIT)
print(datasets.MEDIAPIPE_GEOMETRY_CREDIT)

# %% [markdown]
# ## Parameters

# %%
EYE_CORNER_DISTANCE_M = facemesh.ASSUMED_EYE_CORNER_DISTANCE_M  # 0.09 m: the assumed face size
REFERENCE_RULE = "lips_closed"  # reference = the frame with the lips most closed (a clip may
#                                 start mid-word); "first" (the paper's frame 0) is checked too
MAX_ITERATIONS = 2000  # WCME's iteration cap on real data
JITTER_CUTOFF_HZ = 5.0  # head-pose content above this counts as jitter (Nyquist: 12.5 Hz)
STILL_MAX_STEP_M = 0.0005  # lips "still": opening changes by at most 0.5 mm per frame ...
STILL_MIN_RUN = 6  # ... for at least 6 frames (0.24 s): the longest such stretch is the pause
PEAK_SHARE = 0.2  # Fig. 5b: the widest / narrowest 20 % of lip openings of a clip
KS = range(0, 31)  # numbers of basis shapes for Fig. 7
PAPER_KS = (3, 8)  # Fig. 7: the paper quotes the error with 3 and with 8 eigenvectors
THRESHOLD_MM = 0.3  # Fig. 7: the paper's "below 0.3 mm from 8 eigenvectors on"
CLIPS = datasets.GRID_CLIPS
LABEL_MM = f"mm (scale: {EYE_CORNER_DISTANCE_M * 100:g} cm between the outer eye corners, assumed)"
FOOTNOTE = (
    "Data: GRID corpus, Cooke, Barker, Cunningham & Shao 2006, CC BY 4.0; face mesh: "
    f"MediaPipe, Apache-2.0. Scale: {EYE_CORNER_DISTANCE_M * 100:g} cm between the outer "
    "eye corners (assumed); z is network depth, not measured."
)


def credit(fig):
    """The data credit and the scale assumption, under a figure."""
    fig.text(0.01, -0.01, FOOTNOTE, fontsize=7, color="0.3", ha="left", va="top")


# %% [markdown]
# ## MediaPipe's face geometry
# The package parses MediaPipe's geometry file itself (protobuf text
# format): the canonical mesh's vertices (cm) and triangles, and the 33
# landmarks and weights of MediaPipe's head-pose fit. Regions for the
# summaries are chosen on the canonical face: the forehead (at least 5 cm
# above its centre), the mouth (within 2.6 cm of the middle of the lips) and
# the outline (the mesh's open edge, where the network sees the face's
# silhouette).

# %%
geometry = facemesh.load_geometry()
regions = facemesh.mesh_regions(geometry)
procrustes_weights = geometry.point_weights()

# %%
# NBVAL_CHECK_OUTPUT
print(
    f"{geometry.n_vertices} vertices, {len(geometry.triangles)} triangles, "
    f"{geometry.procrustes_ids.size} Procrustes landmarks, weights "
    f"{geometry.procrustes_weights.min():.4f}-{geometry.procrustes_weights.max():.4f} "
    f"(sum {geometry.procrustes_weights.sum():.3f})"
)
print({name: int(mask.sum()) for name, mask in regions.items()})

# %% [markdown]
# ## The clips
# Each clip's sentence is spelt by its GRID file name; the scale follows from
# the assumed eye-corner distance. The lip opening is the 13-14 distance in
# the image plane.

# %%
clips = {name: facemesh.load_clip(name, eye_corner_distance_m=EYE_CORNER_DISTANCE_M) for name in CLIPS}

# %%
# NBVAL_CHECK_OUTPUT
overview = pd.DataFrame(
    {
        name: {
            "sentence": clip.sentence,
            "frames": clip.capture.n_frames,
            "missing samples": int(clip.capture.missing.sum()),
            "mm per pixel": round(1000 * clip.metres_per_pixel, 3),
            "lip opening max [mm]": round(1000 * facemesh.lip_opening(clip.capture.points).max(), 1),
        }
        for name, clip in clips.items()
    }
).T
overview

# %% [markdown]
# ## Head pose three ways, and what each leaves
# Per clip: WCME (cos² weights, its default floor of 10 % of the points),
# MediaPipe's fixed 33-landmark weights, and all landmarks; every frame is
# fitted onto the clip's reference frame. The same again in the image plane
# only (z set to 0), and with the paper's reference, frame 0.

# %%
analyses = {
    name: facemesh.analyse_clip(
        clip,
        geometry,
        reference_rule=REFERENCE_RULE,
        max_iterations=MAX_ITERATIONS,
        still_max_step_m=STILL_MAX_STEP_M,
        still_min_run=STILL_MIN_RUN,
    )
    for name, clip in clips.items()
}
in_plane = {
    name: facemesh.analyse_clip(
        clip,
        geometry,
        reference_rule=REFERENCE_RULE,
        max_iterations=MAX_ITERATIONS,
        axes=(0, 1),
        still_max_step_m=STILL_MAX_STEP_M,
        still_min_run=STILL_MIN_RUN,
    )
    for name, clip in clips.items()
}
first_frame = {
    name: facemesh.analyse_clip(
        clip,
        geometry,
        reference_rule="first",
        max_iterations=MAX_ITERATIONS,
        still_max_step_m=STILL_MAX_STEP_M,
        still_min_run=STILL_MIN_RUN,
    )
    for name, clip in clips.items()
}


# %%
# NBVAL_CHECK_OUTPUT
def used_summary(analysis):
    used = analysis.results["wcme"].n_rigid
    lips = analysis.lip_opening
    wide = lips >= np.quantile(lips, 1 - PEAK_SHARE)
    narrow = lips <= np.quantile(lips, PEAK_SHARE)
    distance = {
        name: 1000 * float(np.nanmean(deformation.vertex_distances(d)))
        for name, d in analysis.deformation.items()
    }
    return {
        "reference frame": analysis.reference_index,
        "min used": int(used.min()),
        "median change per frame": float(np.median(np.abs(np.diff(used)))),
        "median used": float(np.median(used)),
        "used, widest lips": float(used[wide].mean()),
        "used, narrowest lips": float(used[narrow].mean()),
        "converged": bool(analysis.results["wcme"].converged.all()),
        "floor hits": int(analysis.results["wcme"].floor_hit.sum()),
        "mean distance WCME [mm]": distance["wcme"],
        "mean distance MediaPipe-33 [mm]": distance["mediapipe_procrustes"],
        "mean distance all [mm]": distance["all_points"],
    }


fig5 = pd.DataFrame({name: used_summary(a) for name, a in analyses.items()}).T
workbook.rounded(fig5, 3)

# %% [markdown]
# ## Fig. 5a and 5b on every clip
# Left: the mean (solid) and maximum (dotted) landmark distance to the
# reference after compensation, per frame, by WCME and by MediaPipe's
# 33-landmark fit (the predefined rigid set here). Right: landmarks WCME
# uses per frame. The grey line is the lip opening (right axis).

# %%
fig, axes = plt.subplots(len(CLIPS), 2, figsize=(11, 2.0 * len(CLIPS)), sharex=True)
for row, (name, analysis) in zip(axes, analyses.items()):
    time = analysis.clip.capture.times
    for method, colour in (
        ("wcme", plotting.COLORS["wcme"]),
        ("mediapipe_procrustes", plotting.COLORS["mediapipe_procrustes"]),
    ):
        table = deformation.frame_distance_summary(analysis.deformation[method]) * 1000
        row[0].plot(time, table["mean [m]"], color=colour, label=f"{facemesh.POSE_METHODS[method]}, mean")
        row[0].plot(
            time, table["max [m]"], color=colour, ls=":", label=f"{facemesh.POSE_METHODS[method]}, max"
        )
    row[1].plot(
        time, analysis.results["wcme"].n_rigid, color=plotting.COLORS["wcme"], label="landmarks used by WCME"
    )
    for ax in row:
        lips = ax.twinx()
        (lips_line,) = lips.plot(
            time, analysis.lip_opening * 1000, color="0.6", lw=0.8, label="lip opening (right axis)"
        )
        lips.set_ylabel("lips [mm]", color="0.5")
        lips.grid(False)
    plotting.decorate(row[0], title=f"{name}: {analysis.clip.sentence}", ylabel="distance [mm]", legend=False)
    plotting.decorate(row[1], ylabel="landmarks", legend=False)
for ax in axes[-1]:
    ax.set_xlabel("time [s]")
handles = [h for ax in axes[0] for h in ax.get_legend_handles_labels()[0]] + [lips_line]
fig.suptitle(f"Fig. 5a/5b on real speech; distances in {LABEL_MM}", y=1.035)
fig.tight_layout()
fig.legend(
    handles,
    [h.get_label() for h in handles],
    loc="lower center",
    ncol=3,
    fontsize=8,
    bbox_to_anchor=(0.5, 0.985),
)
credit(fig)
plotting.savefig("real_grid_speech_fig5", fig)
# %% [markdown]
# How closely the number of landmarks WCME uses follows the lip opening
# (Spearman rank correlation per clip; the paper's Fig. 5b expects it
# negative: fewer points while the mouth moves):

# %%
# NBVAL_CHECK_OUTPUT
correlation = pd.Series(
    {
        name: pd.Series(a.results["wcme"].n_rigid).corr(pd.Series(a.lip_opening), method="spearman")
        for name, a in analyses.items()
    },
    name="Spearman(used, lip opening)",
)
correlation.round(2)

# %% [markdown]
# ## Fig. 6: the deformation map on the face mesh
# Each landmark's mean distance to the reference after WCME, normalised per
# clip (1 = the clip's most deformed landmark), drawn on MediaPipe's
# canonical face (triangles coloured by their vertices' levels), one panel
# per clip and their mean.

# %%
maps = {name: deformation.deformation_map(a.deformation["wcme"]) for name, a in analyses.items()}
maps["mean of the clips"] = np.mean([maps[name] for name in CLIPS], axis=0)
fig, axes = plt.subplots(2, 4, figsize=(12, 7))
for ax, (name, level) in zip(axes.ravel(), maps.items()):
    artist = plotting.draw_mesh(
        ax, geometry.vertices, geometry.triangles, level, vmin=0, vmax=1, shading="flat"
    )
    ax.set_title(name if name not in clips else f"{name}\n{clips[name].sentence}", fontsize=9)
    ax.axis("off")
fig.colorbar(artist, ax=axes, shrink=0.6, label="normalised level of deformation")
fig.suptitle("Fig. 6 on real speech: deformation left by WCME (canonical MediaPipe face)")
credit(fig)
plotting.savefig("real_grid_speech_fig6", fig)

# %% [markdown]
# The mean level per region, in 3-D, in the image plane only (fitted and
# mapped without z), and with frame 0 as the reference:


# %%
# NBVAL_CHECK_OUTPUT
def region_levels(analysis):
    level = deformation.deformation_map(analysis.deformation["wcme"])
    return deformation.region_summary(level, regions)["mean"]


levels = pd.concat(
    {
        "3-D": pd.DataFrame({name: region_levels(a) for name, a in analyses.items()}).T,
        "image plane": pd.DataFrame({name: region_levels(a) for name, a in in_plane.items()}).T,
        "frame 0 reference": pd.DataFrame({name: region_levels(a) for name, a in first_frame.items()}).T,
    },
    names=["analysis", "clip"],
)
levels["mouth > forehead"] = levels["mouth"] > levels["forehead"]
levels.round(2)

# %% [markdown]
# **The forehead is not always the quiet part.** With the lips-closed
# reference the mouth is the most deformed region in every clip, but the
# forehead and above all the face's outline still reach a good part of the
# mouth's level; with frame 0 as the reference (the paper's choice) the
# forehead and outline rise much further, and in a clip the forehead comes
# out above the mouth. Nothing on a forehead deforms that much while
# speaking. Two things of the tracker cause it: its first frame, and its
# noise at rest (further below).
#
# **The first frame is an outlier shape.** MediaPipe finds the face in the
# first frame with its detector and then tracks it from the previous
# landmarks, and the first frame's mesh differs from the rest. The step from
# frame 0 to frame 1 (after WCME's compensation, mean over a region's
# landmarks) against the median step between later frames:


# %%
# NBVAL_CHECK_OUTPUT
def first_steps_mm(analysis):
    compensated = analysis.results["wcme"].compensate(analysis.clip.mesh_points)
    row = {}
    for region in ("forehead", "outline", "mouth"):
        first, usual = facemesh.first_step(compensated, regions[region])
        row[f"{region}: 0 -> 1 [mm]"] = 1000 * first
        row[f"{region}: median step [mm]"] = 1000 * usual
    return row


first_steps = pd.DataFrame({name: first_steps_mm(a) for name, a in analyses.items()}).T
first_steps.round(2)

# %% [markdown]
# ## Fig. 7: reconstruction from basis shapes
# The WCME-compensated deformation of each clip decomposed by SVD (relative
# to the reference shape), and the mean error per landmark with the first
# k shapes.

# %%
errors_mm = pd.DataFrame(
    {
        name: deformation.reconstruction_error(
            a.deformation["wcme"], deformation.basis_shapes(a.deformation["wcme"]), ks=KS
        )
        * 1000
        for name, a in analyses.items()
    }
)
first_below = {
    name: deformation.first_k_below(
        a.deformation["wcme"], deformation.basis_shapes(a.deformation["wcme"]), THRESHOLD_MM / 1000
    )
    for name, a in analyses.items()
}
fig, ax = plt.subplots(figsize=(7, 4))
for name in CLIPS:
    ax.plot(errors_mm.index, errors_mm[name], lw=1, label=name)
ax.plot(errors_mm.index, errors_mm.mean(axis=1), color="black", lw=2.5, label="mean")
ax.axhline(THRESHOLD_MM, color="0.4", ls="--", lw=0.8)
ax.plot([3, 8], [0.42, 0.26], "kx", ms=8, label="paper, Fig. 7")
plotting.decorate(
    ax, title="Fig. 7 on real speech", xlabel="basis shapes k", ylabel="mean error per landmark [mm]"
)
ax.text(0.99, 0.98, LABEL_MM, transform=ax.transAxes, ha="right", va="top", fontsize=7)
credit(fig)
plotting.savefig("real_grid_speech_fig7", fig)
# %%
# NBVAL_CHECK_OUTPUT
fig7 = errors_mm.loc[[0, 1, 2, 3, 8]].T
fig7["first k below 0.3 mm"] = pd.Series(first_below)
fig7.round(3)

# %% [markdown]
# ## Head pose: WCME against MediaPipe's weights and against all landmarks
# Per clip: the angle between the methods' rotations per frame, and the
# jitter of each head track (RMS length of the Euler-angle vector above
# `JITTER_CUTOFF_HZ`, 5 Hz, well below the 12.5 Hz Nyquist frequency of
# 25 fps; a head turns slower than that, so it is mostly estimation noise).
# With no ground truth none of them is the truth.

# %%
pose = pd.concat(
    {
        name: headpose.compare_methods(
            a.results, a.clip.capture.frame_rate, against="mediapipe_procrustes", cutoff_hz=JITTER_CUTOFF_HZ
        )
        for name, a in analyses.items()
    },
    names=["clip", "method"],
)
workbook.save_table(pose, "real_grid_speech_pose", float_format="%.6g")

# %%
# NBVAL_CHECK_OUTPUT
pose[
    ["median angle [deg]", "p95 angle [deg]", "max angle [deg]", "median markers used", "jitter [deg]"]
].round(3)

# %% [markdown]
# The same comparison with the fits made in the image plane only (z set to
# 0, so only the in-plane rotation is estimated and the network's depth
# plays no part):

# %%
# NBVAL_CHECK_OUTPUT
pose_in_plane = pd.concat(
    {
        name: headpose.compare_methods(
            a.results, a.clip.capture.frame_rate, against="mediapipe_procrustes", cutoff_hz=JITTER_CUTOFF_HZ
        )
        for name, a in in_plane.items()
    },
    names=["clip", "method"],
)
pose_in_plane[["median angle [deg]", "p95 angle [deg]", "median markers used", "jitter [deg]"]].round(3)

# %% [markdown]
# Which landmarks each method relies on: the share of its total weight on
# each region (for WCME, its final weights summed over the frames and
# clips), and the share of MediaPipe's weight that falls on landmarks WCME
# keeps in at least half of the frames.

# %%
# NBVAL_CHECK_OUTPUT
wcme_weights = np.sum([a.results["wcme"].weights.sum(axis=0) for a in analyses.values()], axis=0)
kept_often = np.mean([a.results["wcme"].rigid.mean(axis=0) for a in analyses.values()], axis=0)
reliance = pd.DataFrame(
    {
        "WCME": facemesh.weight_share_by_region(wcme_weights, regions),
        "MediaPipe-33": facemesh.weight_share_by_region(procrustes_weights, regions),
        "all landmarks": facemesh.weight_share_by_region(np.ones(geometry.n_vertices), regions),
    }
)
mediapipe_on_kept = float(procrustes_weights[kept_often >= 0.5].sum() / procrustes_weights.sum())
print(reliance.round(3))
print(f"share of MediaPipe's weight on landmarks WCME keeps in >= half the frames: {mediapipe_on_kept:.2f}")

# %%
fig, axes = plt.subplots(1, 3, figsize=(12, 4.6))
clip_angles = {
    name: headpose.rotation_angle_between(a.results["wcme"], a.results["mediapipe_procrustes"])
    for name, a in analyses.items()
}
for name, angle in clip_angles.items():
    axes[0].plot(analyses[name].clip.capture.times, angle, lw=1, label=name)
plotting.decorate(
    axes[0],
    title="WCME vs MediaPipe-33, per frame",
    xlabel="time [s]",
    ylabel="angle between rotations [deg]",
)
artist = plotting.draw_mesh(
    axes[1], geometry.vertices, geometry.triangles, kept_often, vmin=0, vmax=1, cmap="viridis", shading="flat"
)
fig.colorbar(artist, ax=axes[1], shrink=0.7, label="share of frames kept by WCME")
axes[1].set_title("landmarks WCME relies on")
plotting.draw_mesh(axes[2], geometry.vertices, geometry.triangles)
ids = geometry.procrustes_ids
axes[2].scatter(
    geometry.vertices[ids, 0],
    geometry.vertices[ids, 1],
    s=1500 * geometry.procrustes_weights,
    color=plotting.COLORS["predefined"],
    zorder=3,
)
axes[2].set_title("MediaPipe's 33 landmarks (size = weight)")
for ax in axes[1:]:
    ax.axis("off")
fig.tight_layout()
credit(fig)
plotting.savefig("real_grid_speech_pose", fig)

# %% [markdown]
# ## The network's own noise, and what it allows a rigid split to do
# In the longest stretch of still lips of each clip (the opening changing by
# at most 0.5 mm per frame for at least 6 frames: a pause, as far as the
# lips tell), every landmark's remaining movement after WCME's compensation
# is the tracker's own non-rigid noise, plus whatever the face does at rest
# (blinks, brows). Per axis in the image plane (x, y) and in depth (z), and
# the 3-D movement by region:


# %%
# NBVAL_CHECK_OUTPUT
def noise_summary(analysis):
    noise = analysis.rest_noise * 1000
    total = np.linalg.norm(noise, axis=1)
    row = {
        "still frames": int(analysis.still.sum()),
        "x, y per axis [mm]": float(np.sqrt(np.mean(noise[:, :2] ** 2, axis=1)).mean()),
        "depth z [mm]": float(noise[:, 2].mean()),
    }
    row.update({f"{region} [mm]": float(total[mask].mean()) for region, mask in regions.items()})
    return row


noise_table = pd.DataFrame({name: noise_summary(a) for name, a in analyses.items()}).T
noise_table.round(3)

# %% [markdown]
# The bound. A rigid fit can tell deformation from noise only where the
# deformation is larger than the noise: WCME drops a point once its residual
# passes twice the mean, so landmarks that jitter more than the others at
# rest are classed as deforming, wherever they sit. And no weighting of
# these points can make the head pose steadier than the noise allows: for
# independent noise the first-order floor of each method's rotation error
# (`facemesh.rotation_noise_floor_deg`, with WCME's mean weights in the
# pause) is compared with the jitter measured above.


# %%
# NBVAL_CHECK_OUTPUT
def floors(analysis):
    noise = analysis.rest_noise
    wcme_rest = analysis.results["wcme"].weights[analysis.still].mean(axis=0)
    return {
        "floor WCME [deg]": facemesh.rotation_noise_floor_deg(analysis.reference, wcme_rest, noise),
        "floor MediaPipe-33 [deg]": facemesh.rotation_noise_floor_deg(
            analysis.reference, procrustes_weights, noise
        ),
        "floor all [deg]": facemesh.rotation_noise_floor_deg(
            analysis.reference, np.ones(geometry.n_vertices), noise
        ),
        "jitter WCME [deg]": pose.loc[(analysis.clip.name, "wcme"), "jitter [deg]"],
        "jitter MediaPipe-33 [deg]": pose.loc[(analysis.clip.name, "mediapipe_procrustes"), "jitter [deg]"],
        "jitter all [deg]": pose.loc[(analysis.clip.name, "all_points"), "jitter [deg]"],
        "rest residual WCME [mm]": 1000
        * float(np.nanmean(analysis.results["wcme"].residuals[analysis.still])),
    }


bounds = pd.DataFrame({name: floors(a) for name, a in analyses.items()}).T
bounds.round(3)

# %%
rest_total = np.mean([np.linalg.norm(a.rest_noise, axis=1) for a in analyses.values()], axis=0) * 1000
rest_depth = np.mean([a.rest_noise[:, 2] for a in analyses.values()], axis=0) * 1000
fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
top = float(np.percentile(rest_total, 98))
for ax, values, title in ((axes[0], rest_total, "3-D"), (axes[1], rest_depth, "depth (z) only")):
    artist = plotting.draw_mesh(
        ax, geometry.vertices, geometry.triangles, values, vmin=0, vmax=top, cmap="magma", shading="flat"
    )
    ax.set_title(f"movement at rest, {title}\n(mean of the clips)")
    ax.axis("off")
fig.colorbar(artist, ax=axes, shrink=0.7, label="RMS movement in the pause [mm]")
fig.suptitle(f"The tracker's own movement at rest; {LABEL_MM}", fontsize=10)
credit(fig)
plotting.savefig("real_grid_speech_noise", fig)
# %% [markdown]
# Where the tracker moves most at rest is read off these maps and the
# per-region table above (the closing text gives the mean of each region
# over the clips); the depth moves less than the image-plane coordinates.

# %% [markdown]
# ## The numbers on record

# %%
# NBVAL_CHECK_OUTPUT
mean_map_levels = deformation.region_summary(maps["mean of the clips"], regions)["mean"]
per_clip = {
    name: {
        "min_used": int(fig5.loc[name, "min used"]),
        "median_used": float(fig5.loc[name, "median used"]),
        "spearman_used_lips": float(correlation[name]),
        "forehead_level": float(levels.loc[("3-D", name), "forehead"]),
        "mouth_level": float(levels.loc[("3-D", name), "mouth"]),
        "outline_level": float(levels.loc[("3-D", name), "outline"]),
        "error_k3_mm": float(errors_mm.loc[3, name]),
        "error_k8_mm": float(errors_mm.loc[8, name]),
        "first_k_below_0p3mm": first_below[name],
        "median_angle_wcme_mediapipe_deg": float(pose.loc[(name, "wcme"), "median angle [deg]"]),
        "median_angle_all_mediapipe_deg": float(pose.loc[(name, "all_points"), "median angle [deg]"]),
        "rest_noise_forehead_mm": float(noise_table.loc[name, "forehead [mm]"]),
        "rest_noise_mouth_mm": float(noise_table.loc[name, "mouth [mm]"]),
    }
    for name in CLIPS
}
finite_k = [k for k in first_below.values() if k is not None]
headline = {
    "n_clips": len(CLIPS),
    "n_frames": int(clips[CLIPS[0]].capture.n_frames),
    "n_landmarks": int(geometry.n_vertices),
    "n_triangles": int(len(geometry.triangles)),
    "n_procrustes": int(geometry.procrustes_ids.size),
    "eye_corner_distance_m": EYE_CORNER_DISTANCE_M,
    "eye_corner_distance_cm": EYE_CORNER_DISTANCE_M * 100,
    "jitter_cutoff_hz": JITTER_CUTOFF_HZ,
    "peak_share": PEAK_SHARE,
    "min_used_over_clips": int(fig5["min used"].min()),
    "max_min_used_over_clips": int(fig5["min used"].max()),
    "median_used_low": float(fig5["median used"].min()),
    "median_used_high": float(fig5["median used"].max()),
    "used_widest_lips_mean": float(fig5["used, widest lips"].mean()),
    "used_narrowest_lips_mean": float(fig5["used, narrowest lips"].mean()),
    "clips_fewer_used_at_widest": int((fig5["used, widest lips"] < fig5["used, narrowest lips"]).sum()),
    "spearman_used_lips_median": float(correlation.median()),
    "used_change_per_frame_median": float(fig5["median change per frame"].median()),
    "wcme_mean_distance_mm": float(fig5["mean distance WCME [mm]"].mean()),
    "mediapipe_mean_distance_mm": float(fig5["mean distance MediaPipe-33 [mm]"].mean()),
    "all_mean_distance_mm": float(fig5["mean distance all [mm]"].mean()),
    "mean_map_mouth_level": float(mean_map_levels["mouth"]),
    "mean_map_forehead_level": float(mean_map_levels["forehead"]),
    "mean_map_outline_level": float(mean_map_levels["outline"]),
    "clips_mouth_above_forehead": int(levels.loc["3-D", "mouth > forehead"].sum()),
    "clips_mouth_above_forehead_in_plane": int(levels.loc["image plane", "mouth > forehead"].sum()),
    "clips_mouth_above_forehead_frame0": int(levels.loc["frame 0 reference", "mouth > forehead"].sum()),
    "error_k0_mm_mean": float(errors_mm.loc[0].mean()),
    "error_k3_mm_mean": float(errors_mm.loc[3].mean()),
    "error_k8_mm_mean": float(errors_mm.loc[8].mean()),
    "first_k_below_0p3mm_median": float(np.median(finite_k)) if len(finite_k) == len(CLIPS) else None,
    "first_k_below_0p3mm_min": int(min(finite_k)) if finite_k else None,
    "first_k_below_0p3mm_max": int(max(finite_k)) if len(finite_k) == len(CLIPS) else None,
    "median_angle_wcme_mediapipe_deg": float(
        np.median([per_clip[name]["median_angle_wcme_mediapipe_deg"] for name in CLIPS])
    ),
    "median_angle_all_mediapipe_deg": float(
        np.median([per_clip[name]["median_angle_all_mediapipe_deg"] for name in CLIPS])
    ),
    "in_plane_median_angle_wcme_mediapipe_deg": float(
        np.median([pose_in_plane.loc[(name, "wcme"), "median angle [deg]"] for name in CLIPS])
    ),
    "in_plane_jitter_wcme_deg_mean": float(
        np.mean([pose_in_plane.loc[(name, "wcme"), "jitter [deg]"] for name in CLIPS])
    ),
    "in_plane_jitter_mediapipe_deg_mean": float(
        np.mean([pose_in_plane.loc[(name, "mediapipe_procrustes"), "jitter [deg]"] for name in CLIPS])
    ),
    "jitter_wcme_deg_mean": float(bounds["jitter WCME [deg]"].mean()),
    "jitter_mediapipe_deg_mean": float(bounds["jitter MediaPipe-33 [deg]"].mean()),
    "jitter_all_deg_mean": float(bounds["jitter all [deg]"].mean()),
    "floor_wcme_deg_mean": float(bounds["floor WCME [deg]"].mean()),
    "floor_mediapipe_deg_mean": float(bounds["floor MediaPipe-33 [deg]"].mean()),
    "floor_all_deg_mean": float(bounds["floor all [deg]"].mean()),
    "rest_noise_xy_per_axis_mm_mean": float(noise_table["x, y per axis [mm]"].mean()),
    "rest_noise_depth_mm_mean": float(noise_table["depth z [mm]"].mean()),
    "first_step_forehead_ratio_mean": float(
        (first_steps["forehead: 0 -> 1 [mm]"] / first_steps["forehead: median step [mm]"]).mean()
    ),
    "first_step_outline_ratio_mean": float(
        (first_steps["outline: 0 -> 1 [mm]"] / first_steps["outline: median step [mm]"]).mean()
    ),
    "first_step_mouth_ratio_mean": float(
        (first_steps["mouth: 0 -> 1 [mm]"] / first_steps["mouth: median step [mm]"]).mean()
    ),
    "frame0_mean_map_forehead_level": float(levels.loc["frame 0 reference", "forehead"].mean()),
    "frame0_mean_map_outline_level": float(levels.loc["frame 0 reference", "outline"].mean()),
    "frame0_mean_map_mouth_level": float(levels.loc["frame 0 reference", "mouth"].mean()),
    "lips_closed_forehead_level_mean": float(levels.loc["3-D", "forehead"].mean()),
    "lips_closed_outline_level_mean": float(levels.loc["3-D", "outline"].mean()),
    "lips_closed_mouth_level_mean": float(levels.loc["3-D", "mouth"].mean()),
    "jitter_over_floor_all": float((bounds["jitter all [deg]"] / bounds["floor all [deg]"]).mean()),
    "jitter_over_floor_mediapipe": float(
        (bounds["jitter MediaPipe-33 [deg]"] / bounds["floor MediaPipe-33 [deg]"]).mean()
    ),
    "floor_ratio_mediapipe_to_all": float(
        (bounds["floor MediaPipe-33 [deg]"] / bounds["floor all [deg]"]).mean()
    ),
    "jitter_ratio_mediapipe_to_all": float(
        (bounds["jitter MediaPipe-33 [deg]"] / bounds["jitter all [deg]"]).mean()
    ),
    "wcme_to_mediapipe_distance_ratio": float(
        fig5["mean distance WCME [mm]"].mean() / fig5["mean distance MediaPipe-33 [mm]"].mean()
    ),
    "rest_noise_forehead_mm_mean": float(noise_table["forehead [mm]"].mean()),
    "rest_noise_mouth_mm_mean": float(noise_table["mouth [mm]"].mean()),
    "rest_noise_outline_mm_mean": float(noise_table["outline [mm]"].mean()),
    "rest_noise_rest_mm_mean": float(noise_table["rest [mm]"].mean()),
    "wcme_weight_share_forehead": float(reliance.loc["forehead", "WCME"]),
    "wcme_weight_share_mouth": float(reliance.loc["mouth", "WCME"]),
    "mediapipe_weight_share_forehead": float(reliance.loc["forehead", "MediaPipe-33"]),
    "mediapipe_weight_share_mouth": float(reliance.loc["mouth", "MediaPipe-33"]),
    "mediapipe_weight_on_wcme_kept": mediapipe_on_kept,
    "paper_error_k3_mm": 0.42,
    "paper_error_k8_mm": 0.26,
    "per_clip": per_clip,
}
for key, value in headline.items():
    if key != "per_clip":
        print(f"{key:40s} {value:.4g}" if isinstance(value, float) else f"{key:40s} {value}")

# %%
measurements.record(
    "real_grid_speech", **headline, k_small=PAPER_KS[0], k_large=PAPER_KS[1], threshold_mm=THRESHOLD_MM
)

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "real_grid_speech",
    """
* **Data.** {n_clips} talkers, {n_landmarks} mesh landmarks each, on MediaPipe's canonical mesh
  ({n_triangles} triangles; {n_procrustes} weighted landmarks for its head pose). Millimetres
  rest on an assumed {eye_corner_distance_cm:g} cm between the outer eye corners; z is network
  depth scaled like x, not a measurement.
* **Fig. 5b (landmarks used).** WCME keeps at least {min_used_over_clips}-{max_min_used_over_clips}
  landmarks per clip (median {median_used_low:.0f}-{median_used_high:.0f} of {n_landmarks}).
  At the widest {peak_share:.0%} of lip openings it uses {used_widest_lips_mean:.0f} on average,
  at the narrowest {used_narrowest_lips_mean:.0f}; fewer at the peaks in
  {clips_fewer_used_at_widest} of {n_clips} clips (median Spearman correlation of used landmarks
  with the lip opening {spearman_used_lips_median:.2f}). The count is restless: it changes by a
  median {used_change_per_frame_median:.0f} landmarks from one frame to the next. The lip opening is only a rough measure of articulation
  (the closed lips of a "b" or a "p" are articulation too).
* **Fig. 5a (distance left).** Mean landmark distance after compensation: WCME
  {wcme_mean_distance_mm:.2f} mm, MediaPipe's {n_procrustes} weighted landmarks
  {mediapipe_mean_distance_mm:.2f} mm, all landmarks {all_mean_distance_mm:.2f} mm (means over
  clips; WCME / MediaPipe {wcme_to_mediapipe_distance_ratio:.2f}).
* **Fig. 6 (map).** On the mean of the clips the mouth region's level is
  {mean_map_mouth_level:.2f} against the forehead's {mean_map_forehead_level:.2f} and the face
  outline's {mean_map_outline_level:.2f}; the mouth is above the forehead in
  {clips_mouth_above_forehead} of {n_clips} clips, and in {clips_mouth_above_forehead_in_plane}
  of {n_clips} when fitting and mapping in the image plane only. The reference matters: with
  the first frame as the reference (the paper's choice) the mean forehead level rises from
  {lips_closed_forehead_level_mean:.2f} to {frame0_mean_map_forehead_level:.2f}, the outline's
  from {lips_closed_outline_level_mean:.2f} to {frame0_mean_map_outline_level:.2f}, and the mouth
  stays above the forehead in only {clips_mouth_above_forehead_frame0} of {n_clips} clips.
  MediaPipe's first frame is an outlier shape: the step from the first frame to the second is
  {first_step_forehead_ratio_mean:.1f} times the median later step on the forehead and
  {first_step_outline_ratio_mean:.1f} times on the outline (mouth: {first_step_mouth_ratio_mean:.1f}).
* **Noise at rest.** In the pauses the landmarks still move: RMS {rest_noise_forehead_mm_mean:.2f}
  mm on the forehead, {rest_noise_outline_mm_mean:.2f} mm on the outline,
  {rest_noise_rest_mm_mean:.2f} mm on the rest of the face (mouth {rest_noise_mouth_mm_mean:.2f}
  mm), {rest_noise_xy_per_axis_mm_mean:.2f} mm per image axis against
  {rest_noise_depth_mm_mean:.2f} mm in depth (all landmarks): the movement is larger in the image
  plane than in depth, so it is not only the network's depth. WCME drops any landmark whose
  residual passes twice the mean, so landmarks that move at rest are classed as deforming
  wherever they sit.
* **Fig. 7 (basis shapes).** Mean error per landmark {error_k0_mm_mean:.2f} mm with no shape,
  {error_k3_mm_mean:.2f} mm with {k_small} (paper {paper_error_k3_mm} mm) and {error_k8_mm_mean:.2f} mm
  with {k_large} (paper {paper_error_k8_mm} mm); below {threshold_mm:g} mm from k = {first_k_below_0p3mm_min} to
  {first_k_below_0p3mm_max} (median {first_k_below_0p3mm_median:g}). These are other data than the paper's, at an
  assumed scale, and with {n_frames} frames and the noise at rest above, much of what the
  later shapes rebuild is tracker noise: a close number here is no sign of the same face model.
* **Head pose.** WCME's rotation is a median {median_angle_wcme_mediapipe_deg:.2f}° from
  MediaPipe's {n_procrustes}-landmark fit (all landmarks: {median_angle_all_mediapipe_deg:.2f}°).
  WCME puts {wcme_weight_share_mouth:.0%} of its weight on the mouth region and
  {wcme_weight_share_forehead:.0%} on the forehead; MediaPipe puts
  {mediapipe_weight_share_mouth:.0%} and {mediapipe_weight_share_forehead:.0%}, and
  {mediapipe_weight_on_wcme_kept:.0%} of MediaPipe's weight sits on landmarks WCME keeps in at
  least half of the frames. Jitter above {jitter_cutoff_hz:g} Hz: WCME {jitter_wcme_deg_mean:.3f}°,
  MediaPipe {jitter_mediapipe_deg_mean:.3f}°, all landmarks {jitter_all_deg_mean:.3f}°: WCME's
  track is the roughest, its rigid set changing from frame to frame. In the image plane only
  (no network depth) WCME is a median {in_plane_median_angle_wcme_mediapipe_deg:.2f}° from
  MediaPipe's fit, with jitter {in_plane_jitter_wcme_deg_mean:.3f}° against
  {in_plane_jitter_mediapipe_deg_mean:.3f}°.
* **The bound.** Were the noise seen in the pauses independent from landmark to landmark, a fit
  on all landmarks would have a rotation error of {floor_all_deg_mean:.3f}° and MediaPipe's
  {n_procrustes} landmarks {floor_ratio_mediapipe_to_all:.1f} times more. Measured, the jitter of
  all landmarks is {jitter_over_floor_all:.0f} times their floor, MediaPipe's {n_procrustes}-landmark
  fit {jitter_over_floor_mediapipe:.1f} times its own, and MediaPipe's jitter is
  {jitter_ratio_mediapipe_to_all:.2f} times the all-landmark jitter. So much of the network's error is
  shared by many landmarks at once (or the head really moves this fast): a shared error looks
  like head motion to a rigid fit, and a rigid split cannot be more precise than that on such
  tracks.
""",
)


# %%
workbook.print_versions()
