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
#     - grid-mediapipe
# ---

# %% [markdown]
# # Beyond the paper: rigid points from the whole sequence, on real faces
#
# **What the paper does.** WCME decides in each frame on its own which
# points are rigid (section 2.1). On the real AnimFace clips (notebook
# `real_animface_markers`) that makes its head track the most jittery of the
# methods compared: markers switch in and out of its rigid set from frame to
# frame.
#
# **What we ask here.** `wcme.estimate_sequence` chooses the rigid points
# from the whole sequence (the notebook `beyond_sequence` and its docstring):
# by default (`method="energy"`) one set for the whole clip, from a test of
# each point's residual against its own noise; or (`method="denoised"`)
# frame by frame on low-rank denoised frames, with its weights averaged over
# a few frames. Neither filters the pose itself: each frame's pose is its
# own fit, so a lower jitter says something about the points chosen. Goals:
#
# 3. **AnimFace markers**, every clip: jitter (RMS above 5 Hz, as in
#    `real_animface_markers`) below per-frame WCME's, and median angle to the
#    skull-marker fit below per-frame WCME's; as a stretch, jitter within
#    1.5× the skull fit's;
# 4. **GRID speech** (MediaPipe face-mesh tracks, notebook
#    `real_grid_speech`): jitter and mean distance left after compensation
#    no worse than with MediaPipe's own 33-landmark weights, which the
#    method is not given;
#
# and no collapse: never fewer markers than the floor, no frame more than
# 10° from the skull fit. The options are the package defaults, chosen on
# the synthetic test; nothing is tuned here (one sensitivity is shown: an
# autoregressive noise model instead of white noise).
#
# **Data credit.** Motion capture from *AnimFace* by Miguel Ramos Carretero,
# github.com/bigoMay/AnimFace, folder `MoCapData/`, licensed **CC BY-SA
# 4.0**; the figures here are derived from it and carry the same licence.
# GRID audio-visual corpus (Cooke, Barker, Cunningham & Shao 2006, CC BY
# 4.0), face mesh by MediaPipe (Apache-2.0).

# %%
import numpy as np
import pandas as pd

from wcme import datasets, facemesh, measurements, plotting, workbook
from wcme.studies import marker_study, real_sequence_study

RANDOM_SEED = 14
rng = np.random.default_rng(RANDOM_SEED)  # nothing here is random; kept for the skeleton
plotting.use_style()

# %%
print(datasets.ANIMFACE_CREDIT)
print(datasets.GRID_CREDIT)
print(datasets.MEDIAPIPE_GEOMETRY_CREDIT)

# %% [markdown]
# ## Parameters

# %%
CLIPS = ("jaw", "cheeks", "eyebrows")
REFERENCE_FRAME = 0
MAX_ITERATIONS = 2000  # as in real_animface_markers: all frames settle within this cap
JITTER_CUTOFF_HZ = 5.0
COLLAPSE_DEGREES = 10.0
STRETCH_JITTER_RATIO = 1.5  # goal 3's stretch: jitter within 1.5x the skull fit's
NOISE_ORDER = 2  # sensitivity: an AR(2) noise model instead of white noise (not the default)
SKULL = datasets.SKULL_MARKERS
# GRID: as in real_grid_speech
GRID_CLIPS = datasets.GRID_CLIPS
EYE_CORNER_DISTANCE_M = facemesh.ASSUMED_EYE_CORNER_DISTANCE_M
GRID_REFERENCE_RULE = "lips_closed"

captures = {clip: datasets.load_clip(clip) for clip in CLIPS}

# %% [markdown]
# ## Every method on every AnimFace clip
# Per-frame WCME (the library's defaults, floor 5 markers), both sequence
# methods with their defaults; the default's own choice when its noise
# model is rejected (`on_rejection="floor"`, below), also with an AR noise
# model; the skull markers, all markers.

# %%
SEQUENCE_METHODS = {
    "sequence": dict(),
    "denoised": dict(method="denoised"),
    f"sequence_ar{NOISE_ORDER}": dict(noise_order=NOISE_ORDER, on_rejection="floor"),
    "sequence_floor": dict(on_rejection="floor"),
}
LABELS = {
    "wcme": "per-frame WCME",
    "sequence": "sequence (energy, default)",
    "denoised": "sequence (denoised)",
    f"sequence_ar{NOISE_ORDER}": f"sequence (energy, AR({NOISE_ORDER}) noise, floor)",
    "sequence_floor": "sequence (energy, floor on rejection)",
    "predefined": "skull markers",
    "all_points": "all markers",
    "mediapipe_procrustes": "MediaPipe's 33 weights",
}

# %% [markdown]
# Every method on each clip, onto the first frame:

# %%
results = {
    clip: real_sequence_study.fit_clip(
        c, SEQUENCE_METHODS, reference_frame=REFERENCE_FRAME, max_iterations=MAX_ITERATIONS, skull=SKULL
    )
    for clip, c in captures.items()
}

# %% [markdown]
# Each method against the skull-marker fit: the angle between the rotations,
# collapses, the markers used and the jitter above `JITTER_CUTOFF_HZ`:

# %%
summary = marker_study.compare_with_skull(
    results, captures, CLIPS, cutoff_hz=JITTER_CUTOFF_HZ, collapse_degrees=COLLAPSE_DEGREES
)
workbook.save_table(summary, "beyond_sequence_real", float_format="%.6g")

# %%
# NBVAL_CHECK_OUTPUT
columns = [
    "median angle [deg]",
    "p95 angle [deg]",
    "collapsed frames",
    "min markers used",
    "median markers used",
    "jitter [deg]",
]
summary[columns].round(3)

# %% [markdown]
# What the test saw: the number of temporal components above the noise
# threshold, the markers below the cut, and the lowest statistic against
# the cut. On real markers the noise-only model does not hold: even the
# lowest statistic is far beyond the cut (markers that move with the skin,
# or tracks smoothed in time, would both do this). With fewer markers below
# the cut than the floor, the default answers with `method="denoised"`
# (`on_rejection`); `on_rejection="floor"` keeps the floor's markers with
# the lowest statistics instead.

# %%
energy_tests = pd.DataFrame(
    {
        (clip, name): real_sequence_study.energy_test_summary(results[clip][name])
        for clip in CLIPS
        for name in ("sequence", f"sequence_ar{NOISE_ORDER}")
    }
).T

# %%
# NBVAL_CHECK_OUTPUT
print(energy_tests.to_string(float_format=lambda v: f"{v:.2g}"))
skull_kept = {
    clip: int(results[clip]["sequence_floor"].rigid.any(axis=0)[captures[clip].marker_indices(SKULL)].sum())
    for clip in CLIPS
}
print(f"skull markers (of {len(SKULL)}) among the floor's markers:", skull_kept)

# %% [markdown]
# Why the noise model does not hold: the test's own quantities under the
# skull-marker fit, the motion under which the skull markers are as rigid
# as the data make them. Per clip: the temporal components above the noise
# threshold against those looked for, the test's noise level against the
# level of the frame-to-frame differences (the median over the markers;
# white noise gives both the same), the spread of the latter over the
# markers, the lag-1 autocorrelation of what the leading components leave
# (0 for white noise), and the skull markers' median statistic over the
# cut and their median ranks (0 the lowest) by the statistic and by the
# residual's RMS.

# %%
diagnosis = real_sequence_study.diagnose_clips(
    captures, results, CLIPS, reference_frame=REFERENCE_FRAME, skull=SKULL
)

# %%
# NBVAL_CHECK_OUTPUT
print(diagnosis.to_string(float_format=lambda v: f"{v:.2g}"))

# %% [markdown]
# ## Jitter and agreement per clip
# Top: jitter of the head pose above 5 Hz per method (log scale). Bottom:
# median angle to the skull-marker fit.

# %%
shown = ["wcme", *SEQUENCE_METHODS, "predefined", "all_points"]
fig = real_sequence_study.plot_jitter_and_agreement(summary, shown, CLIPS, LABELS, JITTER_CUTOFF_HZ)
plotting.savefig("beyond_sequence_real", fig)

# %% [markdown]
# ## GRID speech: against MediaPipe's own weights
#
# The seven GRID clips as in `real_grid_speech` (468 mesh landmarks, the
# reference the frame with the lips most closed, the scale from an assumed
# eye-corner distance): per-frame WCME, MediaPipe's fixed 33-landmark
# weights and all landmarks (`facemesh.analyse_clip`), and both sequence
# methods, which are given the landmarks only. Per clip: the jitter above
# 5 Hz, and the mean landmark distance to the reference after compensation
# (the paper's Fig. 5a measure).

# %%
geometry = facemesh.load_geometry()
grid_table, grid_fallback = real_sequence_study.grid_comparison(
    geometry,
    GRID_CLIPS,
    SEQUENCE_METHODS,
    eye_corner_distance_m=EYE_CORNER_DISTANCE_M,
    reference_rule=GRID_REFERENCE_RULE,
    max_iterations=MAX_ITERATIONS,
    jitter_cutoff_hz=JITTER_CUTOFF_HZ,
)
workbook.save_table(grid_table, "beyond_sequence_real_grid", float_format="%.6g")
grid_mean = grid_table.groupby(level="method").mean()

# %% [markdown]
# Means over the clips:

# %%
# NBVAL_CHECK_OUTPUT
workbook.rounded(grid_mean, 3)

# %% [markdown]
# Per clip, the jitter of the default over MediaPipe's:

# %%
# NBVAL_CHECK_OUTPUT
jitter_by_clip = grid_table["jitter [deg]"].unstack("method")
(jitter_by_clip["sequence"] / jitter_by_clip["mediapipe_procrustes"]).round(2)

# %% [markdown]
# ## Headline numbers and verdicts
# `sequence` is the default method, `denoised` the other.

# %%
headline = real_sequence_study.sequence_headline(
    summary,
    energy_tests,
    skull_kept,
    grid_mean,
    jitter_by_clip,
    grid_fallback,
    clips=CLIPS,
    n_markers={clip: captures[clip].n_markers for clip in CLIPS},
    grid_clips=GRID_CLIPS,
    jitter_cutoff_hz=JITTER_CUTOFF_HZ,
    stretch_jitter_ratio=STRETCH_JITTER_RATIO,
    noise_order=NOISE_ORDER,
)
workbook.print_headline(headline)

# %%
measurements.record(
    "beyond_sequence_real",
    **headline,
    **real_sequence_study.diagnosis_headline(diagnosis),
    collapse_degrees=COLLAPSE_DEGREES,
)

# %% [markdown]
# ## What we found

# %%
measurements.findings("beyond_sequence_real", real_sequence_study.FINDINGS)

# %%
workbook.print_versions()
