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
# ---

# %% [markdown]
# # Fig. 5b: how many vertices WCME uses, frame by frame, and where they are
#
# **The paper's claim (Fig. 5b, section 2.3).** WCME keeps as many vertices
# in the rigid fit as it can: the most in the silent periods (sometimes all
# of them), the fewest where the face deforms most, and those few lie on the
# forehead.
#
# **Our stand-in.** The generated talking face of `fig05a_deformation_error`
# (same seed and parameters: six words, one-second pauses settling 0.5 mm
# off neutral, 0.2 mm sensor noise, head motion of up to 3° and 1 cm); see
# `wcme.talking_face`. Because the deformation is known, "peak deformation"
# is defined from the truth: the frames of each word whose true mean vertex
# displacement is at least 80 % of that word's maximum.

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from wcme import deformation, measurements, plotting, talking_face, workbook
from wcme.studies import face_figures

RANDOM_SEED = 5
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %%
SEQUENCE = talking_face.WORKBOOK_SEQUENCE  # shared by the Fig. 5-7 notebooks (the paper: 200 fps)
FRAMES_PER_SECOND, NOISE, PAUSE_RESIDUAL = SEQUENCE["fps"], SEQUENCE["noise"], SEQUENCE["pause_residual"]
PEAK_FRACTION = 0.8  # "peak": true mean displacement >= this share of the word's maximum

# %%
sequence = talking_face.make_sequence(rng, fps=FRAMES_PER_SECOND, noise=NOISE, pause_residual=PAUSE_RESIDUAL)
face = sequence.face
compensated = deformation.analyse(sequence)
result = compensated.wcme
print(f"{face.n_vertices} vertices, {sequence.n_frames} frames at {sequence.fps:g} fps")

# %% [markdown]
# The number of vertices WCME classes as rigid in each frame, against the
# true mean deformation.

# %%
used = result.n_rigid
pauses, peaks, lead_in = sequence.pause_mask(), sequence.peak_mask(PEAK_FRACTION), sequence.lead_in_mask()
true_mean_mm = sequence.true_distance.mean(axis=1) * 1e3
fewest = int(np.argmin(used))
pause_frames = np.flatnonzero(pauses)
most_in_pause = int(pause_frames[np.argmax(used[pauses])])

# %%
fig = plt.figure(figsize=(11, 8))
grid = fig.add_gridspec(2, 3, height_ratios=[1, 1.35])
face_figures.draw_used_counts(
    fig.add_subplot(grid[0, :]), sequence, used, peaks, true_mean_mm, face.n_vertices, PEAK_FRACTION
)
panels = [
    (most_in_pause, f"most used in a pause (t = {sequence.time[most_in_pause]:.2f} s)"),
    (fewest, f"fewest used (t = {sequence.time[fewest]:.2f} s)"),
]
for column, (frame, title) in enumerate(panels):
    ax = fig.add_subplot(grid[1, column])
    face_figures.draw_used_vertices(ax, face, result.rigid[frame], title)
ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
share_speaking = result.rigid[sequence.speaking_mask()].mean(axis=0)
face_figures.draw_use_share(fig.add_subplot(grid[1, 2]), face, share_speaking)
fig.suptitle("Fig. 5b: vertices used by WCME per frame (top) and where they lie (bottom)")
fig.tight_layout()
plotting.savefig("fig05b_vertices_used")
# %% [markdown]
# ## Headline numbers
# Counts of vertices used, and where the vertices used at the minimum lie.

# %%
rigid_at_fewest = result.rigid[fewest]
upper_face_share = (rigid_at_fewest & face.upper_face).sum() / rigid_at_fewest.sum()
by_region = pd.DataFrame(
    {
        "vertices": {name: int(mask.sum()) for name, mask in face.regions.items()},
        "used at the minimum": {
            name: int((mask & rigid_at_fewest).sum()) for name, mask in face.regions.items()
        },
        "used in pauses [share]": {
            name: result.rigid[pauses][:, mask].mean() for name, mask in face.regions.items()
        },
        "used at peaks [share]": {
            name: result.rigid[peaks][:, mask].mean() for name, mask in face.regions.items()
        },
    }
)

# %%
# NBVAL_CHECK_OUTPUT
print(f"vertices: {face.n_vertices}")
print(f"used before speaking (neutral, noise only): mean {used[lead_in].mean():.1f}")
print(f"used in pauses: mean {used[pauses].mean():.1f}, max {used[pauses].max()}")
print(f"used at peaks:  mean {used[peaks].mean():.1f}")
print(f"fewest used: {used.min()} (frame {fewest}, {sequence.word_at(fewest)!r})")
print(f"frames after frame 0 using every vertex: {int((used[1:] == face.n_vertices).sum())}")
print(
    f"share of the vertices used at the minimum on the upper face "
    f"({', '.join(talking_face.UPPER_FACE)}): {upper_face_share:.3f}"
)
print(by_region.map(lambda value: f"{value:.3g}").to_string())

# %%
measurements.record(
    "fig05b_vertices_used",
    used_in_pauses_mean=used[pauses].mean(),
    used_at_peaks_mean=used[peaks].mean(),
    used_before_speaking_mean=used[lead_in].mean(),
    min_used=int(used.min()),
    n_vertices=face.n_vertices,
    min_used_upper_face_fraction=upper_face_share,
    min_used_forehead_fraction=(rigid_at_fewest & face.mask("forehead")).sum() / rigid_at_fewest.sum(),
    frames_using_all_vertices=int((used[1:] == face.n_vertices).sum()),
    n_frames=sequence.n_frames,
    fps=sequence.fps,
    used_before_speaking_share=used[lead_in].mean() / face.n_vertices,
    used_in_pauses_max=int(used[pauses].max()),
    min_used_frame=fewest,
    min_used_word=str(sequence.word_at(fewest)),
    **{f"min_used_{name}": int((mask & rigid_at_fewest).sum()) for name, mask in face.regions.items()},
    **{f"region_size_{name}": int(mask.sum()) for name, mask in face.regions.items()},
    **{
        f"pause_share_used_{name}": float(result.rigid[pauses][:, mask].mean())
        for name, mask in face.regions.items()
    },
)
# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "fig05b_vertices_used",
    """
* **Most vertices in the silence, fewest at the peaks, as in the paper.** On the neutral lead-in
  WCME uses {used_before_speaking_mean:.1f} of {n_vertices} vertices on average
  ({used_before_speaking_share:.1%}: the cut at twice the mean residual drops the tail of the noise).
  In the pauses between the words it uses {used_in_pauses_mean:.1f} (at most {used_in_pauses_max}), at
  the peaks {used_at_peaks_mean:.1f}, and {min_used} at the fewest (frame {min_used_frame}, in
  "{min_used_word}").
* **Never every vertex.** Frames after the first that use all {n_vertices} vertices:
  {frames_using_all_vertices}; the paper saw that sometimes in silent periods. With the noise, a few
  vertices always exceed twice the mean residual, and after the first word the face rests slightly
  off the reference, mostly as a slightly open jaw, so chin and lips stay out in the pauses (chin used
  in {pause_share_used_chin:.0%} of the pause frames, lips in {pause_share_used_lips:.0%}).
* **Where the fewest lie.** At the minimum WCME keeps {min_used_forehead} of {region_size_forehead}
  forehead, {min_used_brows} of {region_size_brows} brow, {min_used_eyes} of {region_size_eyes} eye and
  {min_used_nose} of {region_size_nose} nose vertices, {min_used_cheeks} of {region_size_cheeks} cheek
  vertices, {min_used_lips} lip and {min_used_chin} chin vertices: {min_used_upper_face_fraction:.1%}
  on the upper face (forehead, brows, eyes) and {min_used_forehead_fraction:.1%} on the forehead
  alone. The paper places its minimum set on the forehead; ours also keeps the nose and the upper
  cheeks, because the generated articulation leaves them still.
* WCME's set follows the articulation without being told the regions: the bottom-right panel is close
  to a map of where the model does not move (compare `fig06_deformation_map`).
""",
)

# %%
workbook.print_versions()
