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
import numpy as np

import wcme
from wcme import datasets, deformation, headpose, measurements, plotting, workbook
from wcme.plotting import marker_layout_triangles
from wcme.studies import marker_study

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
overview = marker_study.clip_overview(captures)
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
summary = marker_study.compare_with_skull(
    results, captures, CLIPS, cutoff_hz=JITTER_CUTOFF_HZ, collapse_degrees=COLLAPSE_DEGREES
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
fig = marker_study.plot_agreement(captures, results, CLIPS)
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
fig = marker_study.plot_floor(captures, results, ("jaw", "cheeks"), COLLAPSE_DEGREES, ANGLE_SHOWN_FROM)
plotting.savefig("real_animface_markers_floor", fig)
# %% [markdown]
# ## Deformation left after compensation (Fig. 5a on real markers)
# The mean distance of the 41 markers to the reference pose per frame, after
# removing each method's head motion. What remains is the facial deformation
# plus whatever head motion the method missed.

# %%
residual_per_frame = marker_study.residual_per_frame(captures, results, CLIPS)

# %%
fig = marker_study.plot_residual(residual_per_frame, CLIPS)
plotting.savefig("real_animface_markers_residual", fig)
# %% [markdown]
# ## Deformation map over the 41 markers (Fig. 6 on real markers)
# The compensated deformation (after WCME) of each marker, averaged over the
# clip and normalised to the largest, drawn on a Delaunay triangulation of
# the frontal (x, y) projection of the reference frame. Below it: the share
# of frames in which WCME used each marker. The five skull markers are ringed.

# %%
compensated = marker_study.compensated_by(captures, results, CLIPS, "wcme", REFERENCE_FRAME)
levels = {clip: deformation.deformation_map(compensated[clip]) for clip in CLIPS}
used_share = {clip: results[clip]["wcme"].rigid.mean(axis=0) for clip in CLIPS}
layout = captures["jaw"].points[REFERENCE_FRAME]
triangles = marker_layout_triangles(layout, axes=(0, 1))
skull_index = captures["jaw"].marker_indices(SKULL)

# %%
fig = marker_study.plot_map(captures, levels, used_share, triangles, skull_index, CLIPS, REFERENCE_FRAME)
plotting.savefig("real_animface_markers_map", fig)
# %% [markdown]
# The markers that deform most, and how much the skull markers deform, per clip:

# %%
# NBVAL_CHECK_OUTPUT
names = np.array(captures["jaw"].marker_names)
map_table = marker_study.map_table(names, levels, used_share, skull_index, CLIPS)
map_table

# %% [markdown]
# ## Basis shapes and reconstruction error against k (Fig. 7 on real markers)
# An SVD of each clip's compensated deformation (after WCME and, for
# comparison, after the skull fit); the mean error per marker when the
# deformation is rebuilt from the first k shapes.

# %%
bases = {clip: deformation.basis_shapes(compensated[clip]) for clip in CLIPS}
errors_mm = marker_study.reconstruction_errors_mm(compensated, KS, bases)
skull_compensated = marker_study.compensated_by(captures, results, CLIPS, "predefined", REFERENCE_FRAME)
skull_errors_mm = marker_study.reconstruction_errors_mm(skull_compensated, KS)

# %%
# NBVAL_CHECK_OUTPUT
first_below = {clip: int(errors_mm.index[errors_mm[clip] < 0.3][0]) for clip in CLIPS}
print("mean error per marker [mm], WCME-compensated:")
print(errors_mm.loc[[0, 1, 2, 3, 8]].round(3).to_string())
print("first k below 0.3 mm:", first_below)

# %%
fig = marker_study.plot_basis(captures, errors_mm, skull_errors_mm, bases, triangles, CLIPS, REFERENCE_FRAME)
plotting.savefig("real_animface_markers_basis", fig)
# %% [markdown]
# ## Jitter of the head-pose tracks
# A real head moves smoothly; what a 5 Hz high-pass filter lets through a
# head-pose track is mostly estimation noise. Top: the head's rotation about
# the x axis (nodding) in the jaw clip. Bottom: the jitter (RMS length of the
# high-passed Euler-angle vector) per method and clip; the loop without a
# floor is left out (on its collapsed frames the rotation is not determined).

# %%
shown = ["wcme", "wcme_min3", "predefined", "all_points"]
fig = marker_study.plot_jitter(captures, results, summary, shown, CLIPS, JITTER_CUTOFF_HZ)
plotting.savefig("real_animface_markers_jitter", fig)
# %% [markdown]
# How the jitter depends on the cutoff (RMS in degrees):

# %%
# NBVAL_CHECK_OUTPUT
sensitivity = marker_study.jitter_sensitivity(captures, results, shown, CLIPS, JITTER_CUTOFFS_HZ)
sensitivity.round(4)

# %% [markdown]
# ## Headline numbers

# %%
# NBVAL_CHECK_OUTPUT
headline = marker_study.marker_headline(
    summary,
    errors_mm,
    first_below,
    CLIPS,
    jitter_cutoff_hz=JITTER_CUTOFF_HZ,
    collapse_degrees=COLLAPSE_DEGREES,
    low_min_rigid=LOW_MIN_RIGID,
    threshold_mm=0.3,
)
for key, value in headline.items():
    print(f"{key:48s} {value:.4g}" if isinstance(value, float) else f"{key:48s} {value}")

# %%
measurements.record("real_animface_markers", **headline)

# %% [markdown]
# ## What we found

# %%
measurements.findings("real_animface_markers", marker_study.FINDINGS)

# %%
workbook.print_versions()
