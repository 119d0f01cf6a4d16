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
import numpy as np
import pandas as pd

from wcme import datasets, deformation, facemesh, measurements, plotting, workbook
from wcme.studies import speech_study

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
LABEL_MM = speech_study.millimetre_label(EYE_CORNER_DISTANCE_M)
FOOTNOTE = speech_study.footnote(EYE_CORNER_DISTANCE_M)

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
overview = speech_study.clip_overview(clips)
overview

# %% [markdown]
# ## Head pose three ways, and what each leaves
# Per clip: WCME (cos² weights, its default floor of 10 % of the points),
# MediaPipe's fixed 33-landmark weights, and all landmarks; every frame is
# fitted onto the clip's reference frame. The same again in the image plane
# only (z set to 0), and with the paper's reference, frame 0.

# %%
analyses = speech_study.analyse_clips(
    clips,
    geometry,
    reference_rule=REFERENCE_RULE,
    max_iterations=MAX_ITERATIONS,
    still_max_step_m=STILL_MAX_STEP_M,
    still_min_run=STILL_MIN_RUN,
)

# %% [markdown]
# The same fits in the image plane only (z set to 0):

# %%
in_plane = speech_study.analyse_clips(
    clips,
    geometry,
    reference_rule=REFERENCE_RULE,
    max_iterations=MAX_ITERATIONS,
    still_max_step_m=STILL_MAX_STEP_M,
    still_min_run=STILL_MIN_RUN,
    axes=(0, 1),
)

# %% [markdown]
# And in 3-D with the paper's reference, frame 0:

# %%
first_frame = speech_study.analyse_clips(
    clips,
    geometry,
    reference_rule="first",
    max_iterations=MAX_ITERATIONS,
    still_max_step_m=STILL_MAX_STEP_M,
    still_min_run=STILL_MIN_RUN,
)

# %% [markdown]
# Per clip: the reference frame, the landmarks WCME uses (fewest, median, at
# the widest and narrowest `PEAK_SHARE` of lip openings), whether every frame
# converged, and each method's mean landmark distance left:


# %%
# NBVAL_CHECK_OUTPUT
fig5 = pd.DataFrame({name: speech_study.used_summary(a, PEAK_SHARE) for name, a in analyses.items()}).T
workbook.rounded(fig5, 3)

# %% [markdown]
# ## Fig. 5a and 5b on every clip
# Left: the mean (solid) and maximum (dotted) landmark distance to the
# reference after compensation, per frame, by WCME and by MediaPipe's
# 33-landmark fit (the predefined rigid set here). Right: landmarks WCME
# uses per frame. The grey line is the lip opening (right axis).

# %%
fig = speech_study.plot_fig5(analyses, LABEL_MM, FOOTNOTE)
plotting.savefig("real_grid_speech_fig5", fig)
# %% [markdown]
# How closely the number of landmarks WCME uses follows the lip opening
# (Spearman rank correlation per clip; the paper's Fig. 5b expects it
# negative: fewer points while the mouth moves):

# %%
# NBVAL_CHECK_OUTPUT
correlation = speech_study.used_lips_correlation(analyses)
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

# %%
sentences = {name: clip.sentence for name, clip in clips.items()}
fig = speech_study.plot_fig6(maps, geometry, sentences, FOOTNOTE)
plotting.savefig("real_grid_speech_fig6", fig)

# %% [markdown]
# The mean level per region, in 3-D, in the image plane only (fitted and
# mapped without z), and with frame 0 as the reference:


# %%
# NBVAL_CHECK_OUTPUT
levels = speech_study.level_table(
    {"3-D": analyses, "image plane": in_plane, "frame 0 reference": first_frame}, regions
)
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
first_steps = pd.DataFrame({name: speech_study.first_steps_mm(a, regions) for name, a in analyses.items()}).T
first_steps.round(2)

# %% [markdown]
# ## Fig. 7: reconstruction from basis shapes
# The WCME-compensated deformation of each clip decomposed by SVD (relative
# to the reference shape), and the mean error per landmark with the first
# k shapes.

# %%
errors_mm = speech_study.reconstruction_errors_mm(analyses, KS)
first_below = speech_study.first_k_below(analyses, THRESHOLD_MM)

# %%
fig = speech_study.plot_fig7(errors_mm, THRESHOLD_MM, LABEL_MM, FOOTNOTE)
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
pose = speech_study.compare_poses(analyses, JITTER_CUTOFF_HZ)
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
pose_in_plane = speech_study.compare_poses(in_plane, JITTER_CUTOFF_HZ)
pose_in_plane[["median angle [deg]", "p95 angle [deg]", "median markers used", "jitter [deg]"]].round(3)

# %% [markdown]
# Which landmarks each method relies on: the share of its total weight on
# each region (for WCME, its final weights summed over the frames and
# clips), and the share of MediaPipe's weight that falls on landmarks WCME
# keeps in at least half of the frames.

# %%
# NBVAL_CHECK_OUTPUT
reliance, mediapipe_on_kept, kept_often = speech_study.weight_reliance(analyses, regions, procrustes_weights)
print(reliance.round(3))
print(f"share of MediaPipe's weight on landmarks WCME keeps in >= half the frames: {mediapipe_on_kept:.2f}")

# %%
fig = speech_study.plot_pose(analyses, geometry, kept_often, FOOTNOTE)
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
noise_table = pd.DataFrame({name: speech_study.noise_summary(a, regions) for name, a in analyses.items()}).T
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
bounds = pd.DataFrame(
    {name: speech_study.floors(a, pose, procrustes_weights) for name, a in analyses.items()}
).T
bounds.round(3)

# %%
fig = speech_study.plot_rest_noise(analyses, geometry, LABEL_MM, FOOTNOTE)
plotting.savefig("real_grid_speech_noise", fig)
# %% [markdown]
# Where the tracker moves most at rest is read off these maps and the
# per-region table above (the closing text gives the mean of each region
# over the clips); the depth moves less than the image-plane coordinates.

# %% [markdown]
# ## The numbers on record

# %%
per_clip = speech_study.per_clip_record(
    CLIPS,
    fig5=fig5,
    correlation=correlation,
    levels=levels,
    errors_mm=errors_mm,
    first_below=first_below,
    pose=pose,
    noise_table=noise_table,
)

# %%
headline = speech_study.speech_headline(
    clips,
    geometry,
    per_clip=per_clip,
    maps=maps,
    regions=regions,
    fig5=fig5,
    correlation=correlation,
    levels=levels,
    errors_mm=errors_mm,
    first_below=first_below,
    pose_in_plane=pose_in_plane,
    bounds=bounds,
    noise_table=noise_table,
    first_steps=first_steps,
    reliance=reliance,
    mediapipe_on_kept=mediapipe_on_kept,
    eye_corner_distance_m=EYE_CORNER_DISTANCE_M,
    jitter_cutoff_hz=JITTER_CUTOFF_HZ,
    peak_share=PEAK_SHARE,
)

# %%
# NBVAL_CHECK_OUTPUT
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
measurements.findings("real_grid_speech", speech_study.FINDINGS)


# %%
workbook.print_versions()
