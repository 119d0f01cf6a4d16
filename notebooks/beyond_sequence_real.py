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
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import wcme
from wcme import baselines, datasets, deformation, facemesh, headpose, measurements, plotting, workbook
from wcme.motion import resolve_count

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


def fit_clip(capture):
    reference = capture.points[REFERENCE_FRAME]
    results = {
        "wcme": wcme.estimate(reference, capture.points, max_iterations=MAX_ITERATIONS),
        "predefined": baselines.fit_points(reference, capture.points, capture.marker_indices(SKULL)),
        "all_points": baselines.fit_all_points(reference, capture.points),
    }
    for name, options in SEQUENCE_METHODS.items():
        results[name] = wcme.estimate_sequence(
            reference, capture.points, max_iterations=MAX_ITERATIONS, **options
        )
    return results


results = {clip: fit_clip(c) for clip, c in captures.items()}
summary = headpose.compare_clips(
    {clip: results[clip] for clip in CLIPS},
    {clip: captures[clip].frame_rate for clip in CLIPS},
    against="predefined",
    cutoff_hz=JITTER_CUTOFF_HZ,
    collapse_degrees=COLLAPSE_DEGREES,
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
def test_summary(result):
    test = result.options["test"]
    return {
        "components": test.components,
        "markers below the cut": int((~test.deforming).sum()),
        "lowest statistic / cut": float(np.nanmin(test.statistic) / np.nanmedian(test.cut)),
        "answered by denoised": result.options.get("fallback") == "denoised",
    }


energy_tests = pd.DataFrame(
    {
        (clip, name): test_summary(results[clip][name])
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
# ## Jitter and agreement per clip
# Top: jitter of the head pose above 5 Hz per method (log scale). Bottom:
# median angle to the skull-marker fit.

# %%
shown = ["wcme", *SEQUENCE_METHODS, "predefined", "all_points"]
fig, axes = plt.subplots(2, 1, figsize=(10, 7))
for ax, column, scale, title in (
    (axes[0], "jitter [deg]", "log", f"Jitter of the head pose above {JITTER_CUTOFF_HZ:g} Hz"),
    (axes[1], "median angle [deg]", "linear", "Median angle to the skull-marker fit"),
):
    table = summary[column].unstack("method")[shown].loc[list(CLIPS)].rename(columns=LABELS)
    table.plot.bar(ax=ax, rot=0, logy=scale == "log", legend=ax is axes[0])
    plotting.decorate(ax, title=title, xlabel="clip", ylabel=column, legend=False)
axes[0].legend(ncols=3, fontsize=8)
fig.text(0.01, 0.0, "Data: AnimFace, Miguel Ramos Carretero, CC BY-SA 4.0", fontsize=8)
fig.tight_layout()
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
grid_rows, grid_fallback = [], {}
for name in GRID_CLIPS:
    clip = facemesh.load_clip(name, eye_corner_distance_m=EYE_CORNER_DISTANCE_M)
    analysis = facemesh.analyse_clip(
        clip, geometry, reference_rule=GRID_REFERENCE_RULE, max_iterations=MAX_ITERATIONS
    )
    points = np.array(clip.mesh_points, float)
    grid_results = dict(analysis.results)
    for method_name, options in SEQUENCE_METHODS.items():
        grid_results[method_name] = wcme.estimate_sequence(
            analysis.reference, points, max_iterations=MAX_ITERATIONS, **options
        )
    grid_fallback[name] = grid_results["sequence"].options.get("fallback") == "denoised"
    pose = headpose.compare_methods(
        grid_results, clip.capture.frame_rate, against="mediapipe_procrustes", cutoff_hz=JITTER_CUTOFF_HZ
    )
    for method_name, result in grid_results.items():
        left = deformation.compensated_deformation(analysis.reference, points, result)
        grid_rows.append(
            {
                "clip": name,
                "method": method_name,
                "jitter [deg]": pose.loc[method_name, "jitter [deg]"],
                "mean distance [mm]": 1000 * float(np.nanmean(deformation.vertex_distances(left))),
                "median landmarks used": pose.loc[method_name, "median markers used"],
            }
        )
grid_table = pd.DataFrame(grid_rows).set_index(["clip", "method"])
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
headline = {}
for clip in CLIPS:
    rows = summary.loc[clip]
    floor = resolve_count(0.1, np.array([captures[clip].n_markers]), "min_rigid")[0]
    for method in ("sequence", "denoised"):
        suffix = "" if method == "sequence" else "_denoised"
        headline.update(
            {
                f"{clip}_jitter_sequence{suffix}_deg": rows.loc[method, "jitter [deg]"],
                f"{clip}_median_angle_sequence{suffix}_deg": rows.loc[method, "median angle [deg]"],
                f"{clip}_median_markers_sequence{suffix}": rows.loc[method, "median markers used"],
                f"{clip}_jitter_below_wcme{suffix}": bool(
                    rows.loc[method, "jitter [deg]"] < rows.loc["wcme", "jitter [deg]"]
                ),
                f"{clip}_angle_below_wcme{suffix}": bool(
                    rows.loc[method, "median angle [deg]"] < rows.loc["wcme", "median angle [deg]"]
                ),
                f"{clip}_jitter_over_skull{suffix}": float(
                    rows.loc[method, "jitter [deg]"] / rows.loc["predefined", "jitter [deg]"]
                ),
            }
        )
    headline.update(
        {
            f"{clip}_jitter_wcme_deg": rows.loc["wcme", "jitter [deg]"],
            f"{clip}_jitter_skull_deg": rows.loc["predefined", "jitter [deg]"],
            f"{clip}_median_angle_wcme_deg": rows.loc["wcme", "median angle [deg]"],
            f"{clip}_median_markers_wcme": rows.loc["wcme", "median markers used"],
            f"{clip}_collapsed_frames_sequence": int(rows.loc["sequence", "collapsed frames"]),
            f"{clip}_min_markers_over_floor_sequence": float(
                rows.loc["sequence", "min markers used"] / floor
            ),
            f"{clip}_jitter_sequence_ar_deg": rows.loc[f"sequence_ar{NOISE_ORDER}", "jitter [deg]"],
            f"{clip}_median_angle_sequence_ar_deg": rows.loc[
                f"sequence_ar{NOISE_ORDER}", "median angle [deg]"
            ],
            f"{clip}_skull_markers_kept": skull_kept[clip],
            f"{clip}_fallback": bool(energy_tests.loc[(clip, "sequence"), "answered by denoised"]),
            f"{clip}_jitter_sequence_floor_deg": rows.loc["sequence_floor", "jitter [deg]"],
            f"{clip}_median_angle_sequence_floor_deg": rows.loc["sequence_floor", "median angle [deg]"],
            f"{clip}_lowest_statistic_over_cut": float(
                energy_tests.loc[(clip, "sequence"), "lowest statistic / cut"]
            ),
        }
    )
for suffix in ("", "_denoised"):
    headline[f"animface_goal_met{suffix}"] = bool(
        all(
            headline[f"{c}_jitter_below_wcme{suffix}"] and headline[f"{c}_angle_below_wcme{suffix}"]
            for c in CLIPS
        )
    )
    headline[f"animface_worst_jitter_over_skull{suffix}"] = max(
        headline[f"{c}_jitter_over_skull{suffix}"] for c in CLIPS
    )
    headline[f"animface_stretch_met{suffix}"] = bool(
        headline[f"animface_worst_jitter_over_skull{suffix}"] <= STRETCH_JITTER_RATIO
    )
for method in ("sequence", "denoised", "sequence_floor", "wcme", "mediapipe_procrustes", "all_points"):
    headline[f"grid_jitter_{method}_deg"] = float(grid_mean.loc[method, "jitter [deg]"])
    headline[f"grid_distance_{method}_mm"] = float(grid_mean.loc[method, "mean distance [mm]"])
for method in ("sequence", "denoised"):
    headline[f"grid_jitter_ratio_{method}"] = (
        headline[f"grid_jitter_{method}_deg"] / headline["grid_jitter_mediapipe_procrustes_deg"]
    )
    headline[f"grid_distance_ratio_{method}"] = (
        headline[f"grid_distance_{method}_mm"] / headline["grid_distance_mediapipe_procrustes_mm"]
    )
    headline[f"grid_goal_met_{method}"] = bool(
        headline[f"grid_jitter_ratio_{method}"] <= 1 and headline[f"grid_distance_ratio_{method}"] <= 1
    )
headline["grid_clips_jitter_no_worse_sequence"] = int(
    (jitter_by_clip["sequence"] <= jitter_by_clip["mediapipe_procrustes"]).sum()
)
headline["grid_median_landmarks_sequence_floor"] = float(
    grid_mean.loc["sequence_floor", "median landmarks used"]
)
headline["grid_fallbacks"] = int(sum(grid_fallback.values()))
headline["grid_n_clips"] = len(GRID_CLIPS)
headline["jitter_cutoff_hz"] = JITTER_CUTOFF_HZ
headline["stretch_jitter_ratio"] = STRETCH_JITTER_RATIO
headline["noise_order"] = NOISE_ORDER

workbook.print_headline(headline)

# %%
measurements.record("beyond_sequence_real", **headline, collapse_degrees=COLLAPSE_DEGREES)

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "beyond_sequence_real",
    """
* **AnimFace jitter above {jitter_cutoff_hz:g} Hz** (RMS, degrees), default / `"denoised"` /
  per-frame WCME / skull markers: jaw {jaw_jitter_sequence_deg:.3g} / {jaw_jitter_sequence_denoised_deg:.3g} /
  {jaw_jitter_wcme_deg:.3g} / {jaw_jitter_skull_deg:.3g}, cheeks {cheeks_jitter_sequence_deg:.3g} /
  {cheeks_jitter_sequence_denoised_deg:.3g} / {cheeks_jitter_wcme_deg:.3g} / {cheeks_jitter_skull_deg:.3g},
  eyebrows {eyebrows_jitter_sequence_deg:.3g} / {eyebrows_jitter_sequence_denoised_deg:.3g} /
  {eyebrows_jitter_wcme_deg:.3g} / {eyebrows_jitter_skull_deg:.3g}. Below per-frame WCME's (jaw, cheeks,
  eyebrows): {jaw_jitter_below_wcme}, {cheeks_jitter_below_wcme}, {eyebrows_jitter_below_wcme}
  (`"denoised"`: {jaw_jitter_below_wcme_denoised}, {cheeks_jitter_below_wcme_denoised},
  {eyebrows_jitter_below_wcme_denoised}). Stretch, within {stretch_jitter_ratio:g}x the skull fit's:
  worst ratio {animface_worst_jitter_over_skull:.2f}, met: {animface_stretch_met} (`"denoised"`
  {animface_worst_jitter_over_skull_denoised:.2f}, {animface_stretch_met_denoised}).
* **AnimFace agreement with the skull fit** (median angle, degrees), default / `"denoised"` / per-frame
  WCME: jaw {jaw_median_angle_sequence_deg:.3g} / {jaw_median_angle_sequence_denoised_deg:.3g} /
  {jaw_median_angle_wcme_deg:.3g}, cheeks {cheeks_median_angle_sequence_deg:.3g} /
  {cheeks_median_angle_sequence_denoised_deg:.3g} / {cheeks_median_angle_wcme_deg:.3g}, eyebrows
  {eyebrows_median_angle_sequence_deg:.3g} / {eyebrows_median_angle_sequence_denoised_deg:.3g} /
  {eyebrows_median_angle_wcme_deg:.3g}; below per-frame WCME's: {jaw_angle_below_wcme},
  {cheeks_angle_below_wcme}, {eyebrows_angle_below_wcme} (`"denoised"`: {jaw_angle_below_wcme_denoised},
  {cheeks_angle_below_wcme_denoised}, {eyebrows_angle_below_wcme_denoised}). Both AnimFace goals met by the default:
  {animface_goal_met}; by `"denoised"`: {animface_goal_met_denoised}.
* **Why the energy test cannot choose here**: its noise model (white noise, independent from
  frame to frame and from marker to marker) does not hold on these markers. The lowest statistic
  of any marker is {jaw_lowest_statistic_over_cut:.3g}x (jaw), {cheeks_lowest_statistic_over_cut:.3g}x
  (cheeks) and {eyebrows_lowest_statistic_over_cut:.3g}x (eyebrows) the cut, so no marker passes it
  and the default answers with `"denoised"` (jaw, cheeks, eyebrows: {jaw_fallback},
  {cheeks_fallback}, {eyebrows_fallback}). Its own choice, the floor's markers with the lowest
  statistics (`on_rejection="floor"`), is a fixed set, hence a low jitter ({jaw_jitter_sequence_floor_deg:.3g},
  {cheeks_jitter_sequence_floor_deg:.3g}, {eyebrows_jitter_sequence_floor_deg:.3g}), but of these
  markers {jaw_skull_markers_kept}, {cheeks_skull_markers_kept} and {eyebrows_skull_markers_kept}
  are skull markers, and its median angles to the skull fit are {jaw_median_angle_sequence_floor_deg:.3g},
  {cheeks_median_angle_sequence_floor_deg:.3g} and {eyebrows_median_angle_sequence_floor_deg:.3g}; an
  AR({noise_order}) noise model gives {jaw_median_angle_sequence_ar_deg:.3g},
  {cheeks_median_angle_sequence_ar_deg:.3g} and {eyebrows_median_angle_sequence_ar_deg:.3g}. Choosing
  per segment (rigid in the pauses, moving in the words) would not change this: the lowest
  statistic is far beyond the cut on whole clips. With no ground truth the skull fit is a
  reference, not the truth.
* **GRID speech** (means over {grid_n_clips} clips): jitter default {grid_jitter_sequence_deg:.3g}°,
  `"denoised"` {grid_jitter_denoised_deg:.3g}°, per-frame WCME {grid_jitter_wcme_deg:.3g}°, MediaPipe's
  weights {grid_jitter_mediapipe_procrustes_deg:.3g}°, all landmarks {grid_jitter_all_points_deg:.3g}°;
  mean distance left {grid_distance_sequence_mm:.3g} / {grid_distance_denoised_mm:.3g} /
  {grid_distance_wcme_mm:.3g} / {grid_distance_mediapipe_procrustes_mm:.3g} /
  {grid_distance_all_points_mm:.3g} mm. Ratios to MediaPipe's, default: jitter
  {grid_jitter_ratio_sequence:.3g}, distance {grid_distance_ratio_sequence:.3g} (met:
  {grid_goal_met_sequence}; jitter no worse on {grid_clips_jitter_no_worse_sequence} of {grid_n_clips}
  clips); `"denoised"`: {grid_jitter_ratio_denoised:.3g}, {grid_distance_ratio_denoised:.3g} (met:
  {grid_goal_met_denoised}). On {grid_fallbacks} of {grid_n_clips} clips no landmark passes the cut
  and the default answers with `"denoised"`; the test's own floor choice
  ({grid_median_landmarks_sequence_floor:.3g} landmarks) gives jitter
  {grid_jitter_sequence_floor_deg:.3g}° and distance {grid_distance_sequence_floor_mm:.3g} mm.
* **No collapse**: {jaw_collapsed_frames_sequence}, {cheeks_collapsed_frames_sequence} and
  {eyebrows_collapsed_frames_sequence} frames more than {collapse_degrees:g}° from the skull fit; the fewest markers used
  are {jaw_min_markers_over_floor_sequence:.2g}x, {cheeks_min_markers_over_floor_sequence:.2g}x and
  {eyebrows_min_markers_over_floor_sequence:.2g}x the floor.
""",
)

# %%
workbook.print_versions()
