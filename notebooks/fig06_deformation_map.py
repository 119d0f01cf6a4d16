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
# # Fig. 6: the deformation map
#
# **The paper's claim (Fig. 6, section 2.4).** After the head pose of every
# frame is compensated, the deformation of each vertex over the sequence,
# normalised to the largest, shows which parts of the face take part in
# speaking: a wide area around the mouth and the cheeks (red), little
# elsewhere (blue). Even the forehead vertices deform somewhat, so they are
# not a safe choice of rigid points on their own.
#
# **Our stand-in.** The generated talking face of `fig05a_deformation_error`
# (same seed and parameters), compensated by WCME. The paper does not say
# how a vertex's deformation is summed over the frames; we take the mean
# vertex distance to the reference (`deformation_map(statistic="mean")`)
# and show the RMS and the maximum as well. Because the truth is known, the
# map of the true, noise-free deformation is drawn beside it: the
# difference is what the sensor noise and the compensation add.

# %%
import matplotlib.pyplot as plt
import numpy as np

from wcme import deformation, measurements, plotting, talking_face, workbook
from wcme.studies import talking_face_study

RANDOM_SEED = 5
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %%
SEQUENCE = talking_face.WORKBOOK_SEQUENCE  # shared by the Fig. 5-7 notebooks (the paper: 200 fps)
FRAMES_PER_SECOND, NOISE, PAUSE_RESIDUAL = SEQUENCE["fps"], SEQUENCE["noise"], SEQUENCE["pause_residual"]
STATISTIC = "mean"  # how a vertex's distances are summarised over the frames
MOUTH_REGIONS = ("lips",)  # the "mouth" of the headline numbers

# %%
sequence = talking_face.make_sequence(rng, fps=FRAMES_PER_SECOND, noise=NOISE, pause_residual=PAUSE_RESIDUAL)
face = sequence.face
compensated = deformation.analyse(sequence)
print(f"{face.n_vertices} vertices, {sequence.n_frames} frames at {sequence.fps:g} fps")

# %% [markdown]
# The map from WCME's compensation, and from the true deformation.

# %%
level = deformation.deformation_map(compensated.deformation, statistic=STATISTIC)
true_level = deformation.deformation_map(sequence.deformation, statistic=STATISTIC)
level_mm = deformation.deformation_map(compensated.deformation, statistic=STATISTIC, normalise=False) * 1e3

# %%
vertices_cm = face.vertices * 100
fig, axes = plt.subplots(1, 2, figsize=(10, 5.5), sharey=True, layout="constrained")
for ax, values, title in zip(
    axes,
    (level, true_level),
    ("after WCME compensation\n(what a capture gives)", "true deformation, no noise\n(known here only)"),
):
    artist = plotting.draw_mesh(ax, vertices_cm, face.faces, values, cmap="coolwarm", vmin=0, vmax=1)
    plotting.decorate(ax, title=title, xlabel="x [cm]", ylabel="y [cm]" if ax is axes[0] else None)
    ax.title.set_fontsize(10)
fig.colorbar(artist, ax=axes, shrink=0.85, label=f"normalised level of deformation ({STATISTIC} distance)")
fig.suptitle("Fig. 6: deformation map of the counting sequence (red: more, blue: less)")
plotting.savefig("fig06_deformation_map")
# %% [markdown]
# ## Per region
# Mean and maximum normalised level of each region, measured (after WCME)
# and true; the mean distance in millimetres for scale.

# %%
regions = talking_face_study.region_table(level, true_level, level_mm, face.regions)
workbook.save_table(regions, "fig06_deformation_map", float_format="%.4g")

# %%
# NBVAL_CHECK_OUTPUT
print(regions.map(lambda value: f"{value:.3g}").to_string())

# %% [markdown]
# How much of the forehead's level is noise: the eyes do not move at all
# in the articulation model, so their level is the floor the noise sets.
# The same regions with the other two ways of summing over frames:

# %%
statistics = talking_face_study.levels_by_statistic(compensated.deformation, face.regions)

# %%
# NBVAL_CHECK_OUTPUT
print("mean normalised level per region, by statistic")
print(statistics.loc[regions.index].map(lambda value: f"{value:.3g}").to_string())

# %% [markdown]
# ## The level noise alone gives
#
# Is the forehead's level distinguishable from noise? The generator can say:
# the same face, head motion and noise with every articulator (and the pause
# residual) set to zero is a sequence with no deformation at all. Its
# forehead level after WCME, on the same scale as the map above (divided by
# the same most deformed vertex's mean distance), is what noise and the
# motion estimate give alone. `NOISE_ONLY_DRAWS` independent draws give its
# spread; the measured level is distinguishable from it when it lies above
# nearly all of them (a Monte-Carlo test, p = (1 + draws at or above it) /
# (1 + draws)).

# %%
NOISE_ONLY_DRAWS = 39  # the smallest p this test can give is 1 / (1 + 39) = 0.025
scale_mm = float(level_mm.max())
forehead = face.mask("forehead")
noise_only_levels = talking_face_study.noise_only_levels(
    RANDOM_SEED, NOISE_ONLY_DRAWS, fps=FRAMES_PER_SECOND, noise=NOISE, statistic=STATISTIC, scale_mm=scale_mm
)
forehead_p = talking_face_study.monte_carlo_p(level[forehead].mean(), noise_only_levels)

# %%
# NBVAL_CHECK_OUTPUT
print(
    f"forehead level {level[forehead].mean():.3f}; noise alone: {noise_only_levels.mean():.3f} "
    f"(range {noise_only_levels.min():.3f}-{noise_only_levels.max():.3f} over {NOISE_ONLY_DRAWS} draws)"
)

# %%
mouth = face.mask(*MOUTH_REGIONS)
measurements.record(
    "fig06_deformation_map",
    forehead_level=level[forehead].mean(),
    mouth_level=level[mouth].mean(),
    max_forehead_level=level[forehead].max(),
    chin_level=level[face.mask("chin")].mean(),
    cheeks_level=level[face.mask("cheeks")].mean(),
    eyes_level=level[face.mask("eyes")].mean(),
    true_forehead_level=true_level[forehead].mean(),
    true_max_forehead_level=true_level[forehead].max(),
    true_mouth_level=true_level[mouth].mean(),
    statistic=STATISTIC,
    n_frames=sequence.n_frames,
    fps=sequence.fps,
    lips_level=level[face.mask("lips")].mean(),
    lips_max_level=level[face.mask("lips")].max(),
    cheeks_max_level=level[face.mask("cheeks")].max(),
    nose_level=level[face.mask("nose")].mean(),
    true_eyes_level=true_level[face.mask("eyes")].mean(),
    true_nose_level=true_level[face.mask("nose")].mean(),
    eyes_mean_distance_mm=float(regions.loc["eyes", "mean distance [mm]"]),
    noise_only_forehead_levels=noise_only_levels.tolist(),
    noise_only_forehead_level=float(noise_only_levels.mean()),
    noise_only_forehead_level_max=float(noise_only_levels.max()),
    noise_only_draws=NOISE_ONLY_DRAWS,
    forehead_above_noise_p=forehead_p,
    scale_mm=scale_mm,
    noise_mm=float(sequence.noise * 1e3),
    **{
        f"forehead_level_{statistic}": float(statistics.loc["forehead", statistic])
        for statistic in statistics.columns
    },
    **{
        f"eyes_level_{statistic}": float(statistics.loc["eyes", statistic])
        for statistic in statistics.columns
    },
)
# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "fig06_deformation_map",
    """
* **The map shows where the model speaks.** The chin is red (mean normalised level
  {chin_level:.3g}) and so is the lower lip (lips: mean {lips_level:.3g}, at most
  {lips_max_level:.3g}). The cheeks are mixed (mean {cheeks_level:.3g}, up to {cheeks_max_level:.3g}
  near the jaw line), and the rest of the face is blue. The jaw drives our generated deformation, so
  the red area is narrower than the paper's "wide area around the mouth and the cheeks": that comes
  from the generated articulators, not from the method.
* **"Even the forehead deforms": reproduced, but mostly noise.** The forehead's mean level is
  {forehead_level:.3g} (at most {max_forehead_level:.3g}). The eyes ({eyes_level:.3g}) and the nose
  ({nose_level:.3g}) come out the same, yet the model barely moves them (true levels
  {true_eyes_level:.2g} and {true_nose_level:.2g}): their level is the floor set by the
  {noise_mm:g} mm noise (a mean distance of {eyes_mean_distance_mm:.2g} mm). The true forehead level
  is {true_forehead_level:.2g} (at most {true_max_forehead_level:.2g}). The same face without any
  deformation gives a forehead level of {noise_only_forehead_level:.3g} (at most
  {noise_only_forehead_level_max:.3g} over {noise_only_draws} draws; Monte-Carlo p =
  {forehead_above_noise_p:.2g}). So a map of the mean distance cannot tell slight forehead motion
  from noise; the paper's remark needs a noise estimate before it proves forehead motion. That the forehead does move a little, and that this matters, is shown by
  the pose error in `fig05a_deformation_error`.
* Summing the frames by RMS or by maximum gives the same picture (forehead {forehead_level_rms:.3g}
  and {forehead_level_max:.3g}, eyes {eyes_level_rms:.3g} and {eyes_level_max:.3g}). The per-region
  table is in `figures/fig06_deformation_map.csv`.
""",
)

# %%
workbook.print_versions()
