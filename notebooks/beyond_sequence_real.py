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
# # Beyond the paper: rigid points from the whole sequence, on real markers
#
# **What the paper does.** WCME decides in each frame on its own which
# points are rigid (section 2.1). On the real AnimFace clips (notebook
# `real_animface_markers`) that makes its head track the most jittery of the
# methods compared: markers switch in and out of its rigid set from frame to
# frame.
#
# **What we ask here.** Does `wcme.estimate_sequence` (the rigid points
# chosen from the whole sequence, with its weights averaged over a few
# frames; see the notebook `beyond_sequence` and its docstring) give
#
# * a head-pose jitter (RMS above 5 Hz, as in `real_animface_markers`)
#   below per-frame WCME's and below the skull-marker fit's,
# * an agreement with the skull-marker fit (median angle) no worse than
#   per-frame WCME's,
# * and no collapse: never fewer markers than the floor, no frame more than
#   10° from the skull fit?
#
# Its options are the package defaults, chosen on the synthetic test; here
# only their sensitivity is shown (the smoothing window), nothing is tuned.
#
# **Data credit.** Motion capture from *AnimFace* by Miguel Ramos Carretero,
# github.com/bigoMay/AnimFace, folder `MoCapData/`, licensed **CC BY-SA
# 4.0**; the figures here are derived from it and carry the same licence.

# %%
import inspect

import matplotlib.pyplot as plt
import numpy as np

import wcme
from wcme import baselines, datasets, headpose, measurements, plotting, workbook
from wcme.motion import resolve_count

RANDOM_SEED = 14
rng = np.random.default_rng(RANDOM_SEED)  # nothing here is random; kept for the skeleton
plotting.use_style()

# %%
print(datasets.ANIMFACE_CREDIT)

# %% [markdown]
# ## Parameters

# %%
CLIPS = ("jaw", "cheeks", "eyebrows")
REFERENCE_FRAME = 0
MAX_ITERATIONS = 2000  # as in real_animface_markers: all frames settle within this cap
JITTER_CUTOFF_HZ = 5.0
COLLAPSE_DEGREES = 10.0
SMOOTH_FRAMES = (1, 5, 9, 15)  # sensitivity of the weight smoothing (default 5)
SKULL = datasets.SKULL_MARKERS

captures = {clip: datasets.load_clip(clip) for clip in CLIPS}

# %% [markdown]
# ## Every method on every clip
# Per-frame WCME (the library's defaults, floor 5 markers), the sequence
# method with its defaults and with other smoothing windows, the skull
# markers, all markers.


# %%
def fit_clip(capture):
    reference = capture.points[REFERENCE_FRAME]
    results = {
        "wcme": wcme.estimate(reference, capture.points, max_iterations=MAX_ITERATIONS),
        "predefined": baselines.fit_points(reference, capture.points, capture.marker_indices(SKULL)),
        "all_points": baselines.fit_all_points(reference, capture.points),
    }
    for window in SMOOTH_FRAMES:
        results[f"sequence_w{window}"] = wcme.estimate_sequence(
            reference, capture.points, max_iterations=MAX_ITERATIONS, smooth_frames=window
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
    "max angle [deg]",
    "collapsed frames",
    "min markers used",
    "median markers used",
    "jitter [deg]",
]
summary[columns].round(3)

# %% [markdown]
# ## Jitter and agreement per clip
# Top: jitter of the head pose above 5 Hz per method (log scale). Bottom:
# median angle to the skull-marker fit.

# %%
shown = ["wcme", *[f"sequence_w{w}" for w in SMOOTH_FRAMES], "predefined", "all_points"]
labels = {
    "wcme": "per-frame WCME",
    "predefined": "skull markers",
    "all_points": "all markers",
    **{f"sequence_w{w}": f"sequence, smooth {w}" for w in SMOOTH_FRAMES},
}
fig, axes = plt.subplots(2, 1, figsize=(10, 7))
for ax, column, scale, title in (
    (axes[0], "jitter [deg]", "log", f"Jitter of the head pose above {JITTER_CUTOFF_HZ:g} Hz"),
    (axes[1], "median angle [deg]", "linear", "Median angle to the skull-marker fit"),
):
    table = summary[column].unstack("method")[shown].loc[list(CLIPS)].rename(columns=labels)
    table.plot.bar(ax=ax, rot=0, logy=scale == "log", legend=ax is axes[0])
    plotting.decorate(ax, title=title, xlabel="clip", ylabel=column, legend=False)
axes[0].legend(ncols=3, fontsize=8)
fig.text(0.01, 0.0, "Data: AnimFace, Miguel Ramos Carretero, CC BY-SA 4.0", fontsize=8)
fig.tight_layout()
plotting.savefig("beyond_sequence_real", fig)
# %% [markdown]
# ## Headline numbers
# The sequence method with its default window; the other windows are the
# sensitivity.

# %%
# NBVAL_CHECK_OUTPUT
DEFAULT_WINDOW = inspect.signature(wcme.estimate_sequence).parameters["smooth_frames"].default
DEFAULT = f"sequence_w{DEFAULT_WINDOW}"
headline = {}
for clip in CLIPS:
    rows = summary.loc[clip]
    floor = resolve_count(0.1, np.array([captures[clip].n_markers]), "min_rigid")[0]
    headline.update(
        {
            f"{clip}_jitter_sequence_deg": rows.loc[DEFAULT, "jitter [deg]"],
            f"{clip}_jitter_wcme_deg": rows.loc["wcme", "jitter [deg]"],
            f"{clip}_jitter_skull_deg": rows.loc["predefined", "jitter [deg]"],
            f"{clip}_median_angle_sequence_deg": rows.loc[DEFAULT, "median angle [deg]"],
            f"{clip}_median_angle_wcme_deg": rows.loc["wcme", "median angle [deg]"],
            f"{clip}_median_markers_sequence": rows.loc[DEFAULT, "median markers used"],
            f"{clip}_median_markers_wcme": rows.loc["wcme", "median markers used"],
            f"{clip}_collapsed_frames_sequence": int(rows.loc[DEFAULT, "collapsed frames"]),
            f"{clip}_min_markers_over_floor_sequence": float(rows.loc[DEFAULT, "min markers used"] / floor),
            f"{clip}_jitter_below_wcme": bool(
                rows.loc[DEFAULT, "jitter [deg]"] < rows.loc["wcme", "jitter [deg]"]
            ),
            f"{clip}_jitter_below_skull": bool(
                rows.loc[DEFAULT, "jitter [deg]"] < rows.loc["predefined", "jitter [deg]"]
            ),
            f"{clip}_agreement_no_worse": bool(
                rows.loc[DEFAULT, "median angle [deg]"] <= rows.loc["wcme", "median angle [deg]"]
            ),
            f"{clip}_jitter_sequence_widest_deg": rows.loc[f"sequence_w{SMOOTH_FRAMES[-1]}", "jitter [deg]"],
            f"{clip}_jitter_sequence_by_window_deg": {
                str(w): rows.loc[f"sequence_w{w}", "jitter [deg]"] for w in SMOOTH_FRAMES
            },
            f"{clip}_median_angle_sequence_by_window_deg": {
                str(w): rows.loc[f"sequence_w{w}", "median angle [deg]"] for w in SMOOTH_FRAMES
            },
        }
    )
headline["jitter_cutoff_hz"] = JITTER_CUTOFF_HZ
headline["default_smooth_frames"] = int(DEFAULT_WINDOW)
headline["widest_smooth_frames"] = int(SMOOTH_FRAMES[-1])


workbook.print_headline(headline)

# %%
measurements.record("beyond_sequence_real", **headline, collapse_degrees=COLLAPSE_DEGREES)

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "beyond_sequence_real",
    """
* **Jitter above {jitter_cutoff_hz:g} Hz** (RMS, degrees), sequence method / per-frame WCME / skull
  markers: jaw {jaw_jitter_sequence_deg:.3g} / {jaw_jitter_wcme_deg:.3g} / {jaw_jitter_skull_deg:.3g},
  cheeks {cheeks_jitter_sequence_deg:.3g} / {cheeks_jitter_wcme_deg:.3g} / {cheeks_jitter_skull_deg:.3g},
  eyebrows {eyebrows_jitter_sequence_deg:.3g} / {eyebrows_jitter_wcme_deg:.3g} /
  {eyebrows_jitter_skull_deg:.3g}. Below per-frame WCME's (jaw, cheeks, eyebrows):
  {jaw_jitter_below_wcme}, {cheeks_jitter_below_wcme}, {eyebrows_jitter_below_wcme}; below the skull
  fit's: {jaw_jitter_below_skull}, {cheeks_jitter_below_skull}, {eyebrows_jitter_below_skull}. The
  five skull markers are a fixed set on smooth (apparently low-pass filtered) tracks, and a method
  whose point set changes over time jitters more unless the change is slow; a wider window
  ({widest_smooth_frames} frames instead of {default_smooth_frames}: jaw
  {jaw_jitter_sequence_widest_deg:.3g}, cheeks {cheeks_jitter_sequence_widest_deg:.3g}, eyebrows
  {eyebrows_jitter_sequence_widest_deg:.3g}) comes closer, but the default was chosen on the
  synthetic test, not here.
* **Agreement with the skull fit** (median angle, degrees), sequence / per-frame WCME: jaw
  {jaw_median_angle_sequence_deg:.3g} / {jaw_median_angle_wcme_deg:.3g}, cheeks
  {cheeks_median_angle_sequence_deg:.3g} / {cheeks_median_angle_wcme_deg:.3g}, eyebrows
  {eyebrows_median_angle_sequence_deg:.3g} / {eyebrows_median_angle_wcme_deg:.3g}; no worse than
  per-frame WCME's: {jaw_agreement_no_worse}, {cheeks_agreement_no_worse},
  {eyebrows_agreement_no_worse}. With no ground truth the skull fit is a reference, not the truth:
  the sequence method keeps a median of {jaw_median_markers_sequence:.3g}, {cheeks_median_markers_sequence:.3g}
  and {eyebrows_median_markers_sequence:.3g} markers against per-frame WCME's {jaw_median_markers_wcme:.3g},
  {cheeks_median_markers_wcme:.3g} and {eyebrows_median_markers_wcme:.3g}, and a pose from fewer markers
  can move away from the skull fit's without being worse.
* **No collapse**: {jaw_collapsed_frames_sequence}, {cheeks_collapsed_frames_sequence} and
  {eyebrows_collapsed_frames_sequence} frames more than {collapse_degrees:g}° from the skull fit; the fewest markers used
  are {jaw_min_markers_over_floor_sequence:.2g}x, {cheeks_min_markers_over_floor_sequence:.2g}x and
  {eyebrows_min_markers_over_floor_sequence:.2g}x the floor.
""",
)

# %%
workbook.print_versions()
