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
# # Fig. 5a: deformation left after compensating the head motion
#
# **The paper's claim (Fig. 5a, section 2.3).** A person counts from "one"
# to "six" in front of a 200 fps capture rig. With the first frame as the
# reference, the head motion of every frame is estimated and removed; what
# remains is deformation (plus noise). Per frame, the maximum and the mean
# vertex distance to the reference are plotted for WCME and for a fit on a
# predefined set of rigid points, with dashed lines where each number is
# spoken. Between the numbers about 0.5 mm of mean deformation remains, and
# WCME performs almost like the predefined points.
#
# **Our stand-in.** The capture is not public, so we generate one
# (`wcme.talking_face`): a face-sized triangulated surface, a small
# articulation model (jaw rotation about a hinge, lip opening and rounding,
# cheek raise, and a slight brow raise that fades up into the forehead), a
# counting script of six words with one-second pauses in which the face
# settles to a rest posture 0.5 mm (mean) off neutral, smooth head motion of
# up to 3° and 1 cm, and sensor noise of 0.2 mm per axis on every frame,
# the reference included. The truth is kept, so beyond the paper we can also
# say how far each method's head pose is from the true one. The predefined
# set is the forehead, whose lower part moves a little with the brows.

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from wcme import deformation, measurements, plotting, talking_face, workbook
from wcme.studies import talking_face_study

RANDOM_SEED = 5
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %% [markdown]
# ## Parameters
# `FRAMES_PER_SECOND = 100` halves the paper's rate to keep the notebook fast
# (the script is timed in seconds, so nothing else changes); set it to 200
# for the paper's frame count (about twice the run time).

# %%
SEQUENCE = talking_face.WORKBOOK_SEQUENCE  # shared by the Fig. 5-7 notebooks (the paper: 200 fps)
FRAMES_PER_SECOND, NOISE, PAUSE_RESIDUAL = SEQUENCE["fps"], SEQUENCE["noise"], SEQUENCE["pause_residual"]
PREDEFINED_REGIONS = ("forehead",)
BROW_RAISES = (0.0, 0.0005, 0.001, 0.002)  # m, for the sensitivity of the forehead fit

# %%
sequence = talking_face.make_sequence(rng, fps=FRAMES_PER_SECOND, noise=NOISE, pause_residual=PAUSE_RESIDUAL)
face = sequence.face
onsets_s = sequence.word_onsets / sequence.fps
print(
    f"{face.n_vertices} vertices, {len(face.faces)} triangles, {sequence.n_frames} frames "
    f"({sequence.n_frames / sequence.fps:.2f} s at {sequence.fps:g} fps)"
)
print("word onsets [s]:", ", ".join(f"{word} {onset:.2f}" for word, onset in zip(sequence.words, onsets_s)))

# %% [markdown]
# The face and its regions; the predefined rigid set is the forehead.

# %%
vertices_cm = face.vertices * 100
region_colours = dict(zip(talking_face.REGIONS, plt.get_cmap("tab10").colors))
fig, (front, side) = plt.subplots(1, 2, figsize=(9, 5.5), gridspec_kw=dict(width_ratios=[1.5, 1]))
plotting.draw_mesh(front, vertices_cm, face.faces, color="0.95")
front.triplot(vertices_cm[:, 0], vertices_cm[:, 1], face.faces, color="0.75", lw=0.4)
for name, mask in face.regions.items():
    label = f"{name} (the predefined set)" if name in PREDEFINED_REGIONS else name
    front.scatter(*vertices_cm[mask, :2].T, s=5, color=region_colours[name], label=label)
    side.scatter(vertices_cm[mask, 2], vertices_cm[mask, 1], s=3, color=region_colours[name])
plotting.decorate(
    front, title=f"generated face: {face.n_vertices} vertices", xlabel="x [cm]", ylabel="y [cm]", legend=False
)
front.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5), markerscale=2)
side.set_aspect("equal")
plotting.decorate(side, title="side", xlabel="z [cm]", ylabel="y [cm]")
fig.tight_layout()
plotting.savefig("fig05a_deformation_error_face")
# %% [markdown]
# ## Compensation by WCME and by the forehead points
# Both fits map every frame onto frame 0; WCME with the paper's settings.

# %%
compensated = deformation.analyse(sequence, predefined_regions=PREDEFINED_REGIONS)
print(
    f"WCME: {int((~compensated.wcme.converged).sum())} frames hit the iteration cap, "
    f"{int(compensated.wcme.floor_hit.sum())} hit the rigid-set floor"
)

# %% [markdown]
# Per frame, the maximum and mean vertex distance to the reference after
# each compensation, and, for comparison, of the true (noise-free)
# deformation.

# %%
summaries = {
    "WCME": deformation.frame_distance_summary(compensated.deformation),
    "forehead points": deformation.frame_distance_summary(compensated.predefined_deformation),
    "truth, no noise": deformation.frame_distance_summary(sequence.deformation),
}
pose_error = {
    "WCME": sequence.rotation_error_deg(compensated.wcme),
    "forehead points": sequence.rotation_error_deg(compensated.predefined),
}

# %%
time_s = sequence.time
colours = {
    "WCME": plotting.COLORS["wcme"],
    "forehead points": plotting.COLORS["predefined"],
    "truth, no noise": "black",
}
fig, (max_ax, mean_ax, pose_ax) = plt.subplots(
    3, 1, figsize=(10, 8), sharex=True, gridspec_kw=dict(height_ratios=[1.3, 1.3, 1])
)
for name, summary in summaries.items():
    style = dict(
        color=colours[name],
        lw=0.8 if name == "truth, no noise" else 1.0,
        ls=":" if name == "truth, no noise" else "-",
        label=name,
    )
    max_ax.plot(time_s, summary["max [m]"] * 1e3, **style)
    mean_ax.plot(time_s, summary["mean [m]"] * 1e3, **style)
plotting.mark_onsets(max_ax, onsets_s, sequence.words)
plotting.mark_onsets(mean_ax, onsets_s, label=None)
plotting.decorate(max_ax, ylabel="max distance [mm]")
plotting.decorate(mean_ax, ylabel="mean distance [mm]", legend=False)
for name, error in pose_error.items():
    pose_ax.plot(time_s, error, color=colours[name], lw=0.8, label=name)
plotting.mark_onsets(pose_ax, onsets_s, label=None)
plotting.decorate(pose_ax, xlabel="time [s]", ylabel="rotation error [deg]")
fig.suptitle(
    "Fig. 5a: max and mean vertex distance to frame 0 after compensation (WCME green, "
    "forehead points blue);\nbottom: error of the estimated head rotation against the "
    "true pose",
    fontsize=10,
)
fig.tight_layout()
plotting.savefig("fig05a_deformation_error")
# %% [markdown]
# ## Headline numbers
# Means over frames; "pauses" are the settled frames between the words (and
# after the last), "speaking" the frames within a word, "before speaking"
# the neutral lead-in after frame 0 (pure noise: the face is exactly neutral).

# %%
pauses, speaking = sequence.pause_mask(), sequence.speaking_mask()
before = sequence.lead_in_mask()
table = talking_face_study.distance_table(summaries, pose_error, pauses, speaking, before)

# %%
# NBVAL_CHECK_OUTPUT
print(table.map(lambda value: f"{value:.3g}").to_string())

# %% [markdown]
# The noise alone gives a mean distance of about 2.26 × 0.2 mm = 0.45 mm
# (two noisy frames; the "before speaking" row), so the 0.5 mm rest posture
# shows up as about 0.8 mm in the pauses.
#
# ## The compromise of the forehead points
# The forehead moves a little with the brows. How much that biases the
# forehead fit, for brow raises from none to 2 mm (the rest of the sequence
# unchanged: same seed):

# %%
sweep = talking_face_study.brow_raise_sweep(
    RANDOM_SEED,
    BROW_RAISES,
    PREDEFINED_REGIONS,
    fps=FRAMES_PER_SECOND,
    noise=NOISE,
    pause_residual=PAUSE_RESIDUAL,
)

# %%
# NBVAL_CHECK_OUTPUT
print("forehead-points rotation error by brow raise")
print(pd.DataFrame(sweep).map(lambda value: f"{value:.3g}").to_string())

# %%
measurements.record(
    "fig05a_deformation_error",
    wcme_mean_distance_mm=table.loc["mean distance, all frames [mm]", "WCME"],
    predefined_mean_distance_mm=table.loc["mean distance, all frames [mm]", "forehead points"],
    true_mean_distance_mm=table.loc["mean distance, all frames [mm]", "truth, no noise"],
    pause_residual_mm=table.loc["mean distance, pauses [mm]", "WCME"],
    predefined_pause_residual_mm=table.loc["mean distance, pauses [mm]", "forehead points"],
    true_pause_residual_mm=table.loc["mean distance, pauses [mm]", "truth, no noise"],
    noise_only_mean_distance_mm=table.loc["mean distance, before speaking [mm]", "WCME"],
    wcme_pose_error_deg=table.loc["rotation error, all frames [deg]", "WCME"],
    predefined_pose_error_deg=table.loc["rotation error, all frames [deg]", "forehead points"],
    wcme_pose_error_speaking_deg=table.loc["rotation error, speaking [deg]", "WCME"],
    predefined_pose_error_speaking_deg=table.loc["rotation error, speaking [deg]", "forehead points"],
    wcme_pose_error_pauses_deg=table.loc["rotation error, pauses [deg]", "WCME"],
    predefined_pose_error_pauses_deg=table.loc["rotation error, pauses [deg]", "forehead points"],
    predefined_pose_error_no_brow_deg=sweep["0 mm"]["all frames [deg]"],
    n_frames=sequence.n_frames,
    n_vertices=face.n_vertices,
    fps=sequence.fps,
    noise_m=NOISE,
    model_pause_residual_m=PAUSE_RESIDUAL,
    wcme_max_distance_mm=table.loc["max distance, all frames [mm]", "WCME"],
    predefined_max_distance_mm=table.loc["max distance, all frames [mm]", "forehead points"],
    true_max_distance_mm=table.loc["max distance, all frames [mm]", "truth, no noise"],
    wcme_max_pose_error_deg=table.loc["rotation error, max [deg]", "WCME"],
    predefined_max_pose_error_deg=table.loc["rotation error, max [deg]", "forehead points"],
    noise_mm=NOISE * 1e3,
    model_pause_residual_mm=PAUSE_RESIDUAL * 1e3,
    paper_pause_residual_mm=0.5,
    noise_only_over_noise=table.loc["mean distance, before speaking [mm]", "WCME"] / (NOISE * 1e3),
    brow_raise_largest_mm=max(BROW_RAISES) * 1e3,
    predefined_pose_error_largest_brow_deg=sweep[f"{max(BROW_RAISES) * 1e3:g} mm"]["all frames [deg]"],
    predefined_pose_error_speaking_largest_brow_deg=sweep[f"{max(BROW_RAISES) * 1e3:g} mm"]["speaking [deg]"],
)
# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "fig05a_deformation_error",
    """
* **The distance curves of Fig. 5a look alike for both methods, as in the paper.** Mean over frames
  of the per-frame mean vertex distance: {wcme_mean_distance_mm:.3g} mm after WCME,
  {predefined_mean_distance_mm:.3g} mm after the forehead fit (the true, noise-free deformation:
  {true_mean_distance_mm:.3g} mm); mean of the per-frame maximum: {wcme_max_distance_mm:.3g} mm and
  {predefined_max_distance_mm:.3g} mm (truth {true_max_distance_mm:.3g} mm).
* **Pauses.** Between the words the mean distance is {pause_residual_mm:.3g} mm (WCME) and
  {predefined_pause_residual_mm:.3g} mm (forehead), where the model's rest posture is
  {model_pause_residual_mm:.2g} mm off neutral. The noise alone reads {noise_only_mean_distance_mm:.3g}
  mm on the neutral frames before the first word ({noise_only_over_noise:.3g} × {noise_mm:g} mm) and
  adds to the rest posture. The paper's "about {paper_pause_residual_mm:g} mm" is a measurement that
  includes its own noise, so the two numbers are not directly comparable.
* **Head pose (beyond the paper; the truth is known only here).** WCME's rotation error is
  {wcme_pose_error_deg:.2g}° on average (largest {wcme_max_pose_error_deg:.3g}°), the forehead fit's
  {predefined_pose_error_deg:.2g}° (largest {predefined_max_pose_error_deg:.3g}°); while a word is
  spoken {wcme_pose_error_speaking_deg:.2g}° against {predefined_pose_error_speaking_deg:.3g}°, because
  the brow raise carries up into the lower forehead and tilts the forehead fit. Without a brow raise
  the forehead fit's mean error is {predefined_pose_error_no_brow_deg:.2g}°, with a
  {brow_raise_largest_mm:g} mm raise {predefined_pose_error_largest_brow_deg:.3g}°
  ({predefined_pose_error_speaking_largest_brow_deg:.3g}° while speaking): the paper's point that
  forehead points are a compromise.
* **Where WCME is worse.** In the pauses WCME's error ({wcme_pose_error_pauses_deg:.2g}°) is above
  the forehead fit's ({predefined_pose_error_pauses_deg:.2g}°): the rest posture moves the lower face
  by a little less than twice the mean residual, so part of it stays in WCME's rigid set (see
  `fig05b_vertices_used`). WCME wins overall because it wins while the face moves.
* These numbers belong to our generated model (noise level, articulators, rest posture), not to the
  paper's capture.
""",
)

# %%
workbook.print_versions()
