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
# # Beyond the paper: choosing the rigid points from the whole sequence
#
# **What the paper does.** WCME (section 2.1) decides in every frame on its
# own which points are rigid: a point whose residual exceeds twice the
# frame's mean residual is dropped. The paper shows on its synthetic test
# (Table 1, Fig. 3b) that this recovers the head motion.
#
# **What we ask here.** A point displaced by only a few noise levels looks
# like noise in one frame, so per-frame WCME keeps it, and on the workbook's
# synthetic test that band of weakly deforming points biases rot x to about
# three times the error of a fit on the truly rigid points (the *oracle*;
# the Table 1 notebook shows it). Over a sequence, though, deformation is
# coherent in time and noise is not. `wcme.estimate_sequence` has two ways
# of using that (its docstring gives both):
#
# * `method="energy"` (the default): one set of rigid points for the whole
#   sequence. For each point, the energy of its compensated residual in the
#   leading temporal components of the sequence (less the pose error of the
#   current fit, a rigid field shared by every point), over its own noise
#   level, is an F ratio when the point is rigid; the cut is where that
#   noise-only distribution ends for the number of points; then a
#   least-squares refit on the points kept, and the test again (a few
#   rounds).
# * `method="denoised"`: per-frame WCME again on frames denoised by a
#   low-rank (Gavish-Donoho) truncation, then a trimmed least-squares fit on
#   the raw frames.
#
# **Goals**, each measured below on seeds not used to choose the options:
#
# 1. synthetic test: the worst of the six rotation statistics (mean and
#    max of rot x, y, z) within 1.1× the oracle's, at handle-offset
#    directions 0° (straight out of the model's plane), ≈30° (the default)
#    and 90° (in the plane) and model widths 0.2 and 0.7 m;
# 2. the robustness study's grid: within 1.5× the oracle up to 65 %
#    flexible points, out of and in the plane, and where it breaks down;
# 3. no hand thresholds: every cut from a noise model estimated from the
#    data (the docstring states the rules), the options chosen on the tuning
#    seeds only;
# 4. speed: at least a fifth of per-frame WCME's throughput on the speed
#    benchmark's sequence (timed by `benchmarks/speed.py`, read here);
# 5. (beside the goals) the generated talking face: head-pose error below
#    per-frame WCME's and below the forehead-point fit's; and no collapse:
#    never fewer points than the rigid floor.
#
# The energy test first fits the pose error shared by the points it takes as
# rigid; its search for those points (`pose_search`) starts, by default, also
# from random sets of three points (`"elemental"`). The earlier search, from
# every point and from the points below the cut only (`"half"`), is shown
# beside it on goal 1's models as `sequence_half`.
#
# The real clips (AnimFace markers: jitter and agreement with the
# skull-marker fit; GRID speech: jitter and distance left against
# MediaPipe's own weights) are in the companion notebook
# `beyond_sequence_real`, which needs the data.

# %%
import itertools

import numpy as np
import pandas as pd

import wcme
from wcme import measurements, methods, plotting, robustness, synthetic, talking_face, workbook
from wcme.motion import resolve_count
from wcme.studies import sequence_study as study

RANDOM_SEED = 13
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %% [markdown]
# ## Parameters
#
# The options that have no answer before looking at data: for `"energy"`
# the expected number of rigid points beyond the cut (`false_rejections`;
# its rounds of test and refit stop when the chosen set no longer changes,
# capped at 5 for the cost, and 1-5 rounds are shown as a sensitivity), for
# `"denoised"` the number of passes and the temporal smoothing of the
# weights (`smooth_frames`). They are chosen on one set of data, the default synthetic model with the
# tuning seeds, by one rule: **the lowest worst-case ratio to the oracle**
# over the mean and max of the three rotation axes and the tuning seeds.
# Every goal is then measured on other seeds and other data. For
# `"denoised"`, two choices are fixed by design instead: the per-point offset
# is the median over the frames (the mean takes in the deformation), and
# the final fit is the trimmed least squares, because a plain least-squares
# fit is ruined by the few deforming points the selection may miss (the
# sensitivity printed below, and the talking face).

# %%
TUNING_SEEDS = (0, 1, 2)  # default synthetic model: the options are chosen here
TEST_SEEDS = (3, 4, 5)  # the goals on the synthetic test are measured here
GOAL_RATIO = 1.1  # goal 1: within 1.1x of the oracle
GRID_GOAL_RATIO = 1.5  # goal 2: within 1.5x of the oracle on the robustness grid
GOAL_GRID_FRACTION = 0.65  # ... up to 65 % flexible points
# goal 1's models: handle-offset direction (0: out of the plane; the default, about 30; 90: in
# the plane) and model width (height 1.5 x width), in metres
DIRECTIONS_DEG = {"0°": 0.0, "30° (default)": synthetic.DEFAULT_OFFSET_DIRECTION_DEG, "90°": 90.0}
WIDTHS_M = (0.2, 0.7)
GRID_FRACTIONS = (0.1, 0.3, 0.5, 0.65, 0.8)  # the robustness grid, and beyond 65 % to see it break
GRID_SEED = 6  # seeds the robustness grid's replicates (as the robustness notebook does)
TALKING_FACE_SEED = 5  # the talking face of the Fig. 5a notebook
# a simple alternative, the registry's "prior_90": keep points classed rigid in >= 90 % of frames
PRIOR_SHARE = methods.get("prior_90").options["share"]
# the option grids the rule chooses from
ROUNDS = (1, 2, 3, 4, 5)
FALSE_REJECTIONS = (0.1, 1.0, 10.0)
PASSES = (1, 2)
SMOOTH_FRAMES = (1, 5, 9, 15)
FINAL_FITS = ("trimmed", "least_squares", "wcme")
OFFSETS = ("median", "mean")
package_defaults = study.package_defaults()
print(
    {
        k: package_defaults[k]
        for k in ("method", "rounds", "false_rejections", "final_fit", "passes", "smooth_frames", "offset")
    }
)

# %% [markdown]
# The methods compared (from the method registry, `wcme.methods`, study `"sequence"`) and
# the statistics: the mean and max absolute error of each rotation axis (Table 1's
# columns), each as a ratio to the oracle's on the same sequence.

# %%
print(study.METHODS)
print(study.AXES)

# %% [markdown]
# ## Choosing the options (tuning seeds of the default model)

# %%
tuning = {seed: synthetic.make_sequence(np.random.default_rng(seed)) for seed in TUNING_SEEDS}
tuning_oracle = study.oracle_errors(tuning)

# %% [markdown]
# `"energy"`: the rule chooses `false_rejections`; the cap on the rounds is a sensitivity.

# %%
energy_chosen, energy_selection, energy_tuning_worst = study.choose(
    [dict(false_rejections=q) for q in FALSE_REJECTIONS], tuning, tuning_oracle
)
rounds_sensitivity = study.sensitivity(
    {f"rounds={r}": {**energy_chosen, "rounds": r} for r in ROUNDS}, tuning, tuning_oracle
)

# %% [markdown]
# `"denoised"`: the rule chooses the passes and the smoothing; the other final fits and
# offsets at its setting are a sensitivity.

# %%
denoised_candidates = [
    dict(method="denoised", passes=p, smooth_frames=w) for p, w in itertools.product(PASSES, SMOOTH_FRAMES)
]
denoised_chosen, denoised_selection, denoised_tuning_worst = study.choose(
    denoised_candidates, tuning, tuning_oracle
)
others = {f"final_fit={f}": {**denoised_chosen, "final_fit": f} for f in FINAL_FITS[1:]}
others.update({f"offset={o}": {**denoised_chosen, "offset": o} for o in OFFSETS[1:]})
sensitivity = study.sensitivity(others, tuning, tuning_oracle)
rule_matches_defaults = study.rule_matches_defaults(energy_chosen, denoised_chosen)

# %% [markdown]
# `"energy"`: the expected number of rigid points beyond the cut; then, at
# the chosen setting, the cap on the rounds (not chosen by the rule).

# %%
# NBVAL_CHECK_OUTPUT
print(energy_selection.round(2).to_string())
print("chosen by the rule:", energy_chosen)
print("\nat the chosen setting, at most this many rounds:")
print(rounds_sensitivity.round(2).to_string())

# %% [markdown]
# `"denoised"`: passes and the smoothing window of the weights; then, at the
# chosen setting, the other final fits and offsets (not chosen by the rule).

# %%
# NBVAL_CHECK_OUTPUT
print(denoised_selection.round(2).to_string())
print("chosen by the rule:", {k: v for k, v in denoised_chosen.items() if k != "method"})
print("\nat the chosen setting, other choices (not chosen by the rule):")
print(sensitivity.round(2).to_string())
print("\nthe package defaults follow the rule:", rule_matches_defaults)

# %% [markdown]
# ## How the test separates the points
#
# On the first test seed of the default model, the last round's statistic
# of every point (log scale), the truly rigid and the flexible points
# apart, with the cut. A flexible point whose handle offset fades to a
# fraction of the noise is indistinguishable from a rigid one, and that is
# where any method must stop.

# %%
example_sequence = synthetic.make_sequence(np.random.default_rng(TEST_SEEDS[0]))
example_energy = wcme.estimate_sequence(example_sequence.reference, example_sequence.frames)
fig = plotting.sequence_statistic_figure(example_sequence, example_energy.outcome.test)
plotting.savefig("beyond_sequence_statistic", fig)

# %%
# NBVAL_CHECK_OUTPUT
example_kept = example_energy.rigid[0]
print(
    f"truly rigid points kept: {example_kept[example_sequence.rigid_mask].mean():.0%}; "
    f"flexible points kept: {example_kept[~example_sequence.rigid_mask].mean():.0%}"
)

# %% [markdown]
# ## Goal 1: the synthetic test at three offset directions and two model widths
#
# Per model and test seed: every method on the same sequence, the six
# statistics, and their ratio to the oracle's.


# %%
models = study.models(DIRECTIONS_DEG, WIDTHS_M)
model_fits = {key: study.synthetic_fits(TEST_SEEDS, **options) for key, options in models.items()}
model_tables = {key: table for key, (table, _) in model_fits.items()}
model_ratios = {key: study.ratios_to_oracle(table) for key, table in model_tables.items()}

# %% [markdown]
# The worst of the six ratios over the test seeds, per model and method.

# %%
goal1 = study.models_table(model_ratios)
workbook.save_table(goal1, "beyond_sequence_models", float_format="%.4g")

# %% [markdown]
# The worst of the six ratios to the oracle over the test seeds (goal: at
# most 1.1 for the default, `sequence`):

# %%
# NBVAL_CHECK_OUTPUT
goal1.drop(columns="oracle").round(2)

# %% [markdown]
# How far that reading moves by chance. On each sequence the default's set is some points
# off the truly rigid one (`points off`: the flexible points it keeps plus the rigid ones
# it drops; the largest over the test seeds is shown). Least squares on the truly rigid
# points less as many of them, drawn at random, is a set as far from the truth with no
# bias added: its worst of the six ratios, over the draws and test seeds (`band median`,
# `band quantile`), and over the draws of the worst test seed (`band quantile, worst seed`,
# the band of goal 1's reading itself), beside the default's (`sequence`); `above band`:
# the default's reading beyond that last quantile; `band within goal`: the share of the
# draws whose worst test seed meets goal 1.

# %%
CHANCE_DRAWS = 20  # random sets per test sequence
CHANCE_QUANTILE = 0.9  # the band's high quantile
CHANCE_SEED = RANDOM_SEED  # seeds the draws
chance = study.chance_band(
    {key: fits for key, (_, fits) in model_fits.items()},
    draws=CHANCE_DRAWS,
    quantile=CHANCE_QUANTILE,
    seed=CHANCE_SEED,
    goal=GOAL_RATIO,
)
chance_values = study.chance_band_headline(chance)

# %%
# NBVAL_CHECK_OUTPUT
print(f"band quantile: {CHANCE_QUANTILE:.0%}; {CHANCE_DRAWS} draws per test sequence")
chance.round(2)

# %% [markdown]
# Per axis on the default model (≈30°, 0.2 m), mean over the test seeds:

# %%
default_key = ("30° (default)", WIDTHS_M[0])
in_plane_key = ("90°", WIDTHS_M[0])
out_ratio, in_ratio = model_ratios[default_key], model_ratios[in_plane_key]
summary_out = study.by_method(out_ratio, "mean")

# %%
# NBVAL_CHECK_OUTPUT
summary_out.drop(index="oracle").round(2)

# %% [markdown]
# Where the excess error sits: the mean rotation error (angle) by band of
# deformation amplitude, pooled over the test seeds of the default model,
# as a ratio to the oracle's in the same frames.

# %%
BANDS_MM = (0, 2, 5, 10, 20)
by_band, band_ratio = study.band_ratios(TEST_SEEDS, BANDS_MM)

# %%
# NBVAL_CHECK_OUTPUT
band_ratio.assign(frames=by_band["frames"]).round(2)

# %% [markdown]
# ## Goal 2: the robustness grid, up to 65 % flexible points
#
# The robustness study's quick design (24 frames, two rest and two
# deformation periods of 6 frames, one motion cycle, 5 seeds per fraction):
# per-frame WCME and both sequence methods against the oracle, offsets out
# of the plane (the default direction) and in it (90°), worst ratio over the
# six statistics, per seed; and one fraction beyond the goal's 65 %, to see
# where it breaks down.

# %%
design = robustness.quick_design()
GRID_DIRECTIONS = {"out of plane": None, "in plane": 90.0}
grid = study.grid_table(GRID_SEED, GRID_FRACTIONS, GRID_DIRECTIONS)
workbook.save_table(grid, "beyond_sequence_grid", index=False, float_format="%.4g")

# %% [markdown]
# Worst ratio over the 5 seeds, per fraction (goal: at most 1.5 up to 65 %):

# %%
# NBVAL_CHECK_OUTPUT
grid_table = grid.pivot_table(
    index=["offsets", "flexible fraction"], columns="method", values="worst ratio", aggfunc="max"
)[["wcme", "sequence", "denoised"]]
grid_table.round(2)

# %% [markdown]
# ## Beside the goals: the generated talking face
#
# The counting sequence of the Fig. 5-7 notebooks (the same seed as Fig. 5a);
# error of the head rotation against the truth per frame, against per-frame
# WCME and a fit on the forehead points.

# %%
face = talking_face.make_sequence(np.random.default_rng(TALKING_FACE_SEED), **talking_face.WORKBOOK_SEQUENCE)
face_results = study.fit_all(face, study.TALKING_FACE_METHODS)
face_errors = pd.DataFrame(
    {name: face.rotation_error_deg(result) for name, result in face_results.items()}, index=face.time
)
face_floor = resolve_count(0.1, np.array([face.frames.shape[1]]), "min_rigid")[0]
synthetic_floor = resolve_count(0.1, np.array([example_sequence.frames.shape[1]]), "min_rigid")[0]

# %%
# NBVAL_CHECK_OUTPUT
face_table = pd.DataFrame(
    {
        "mean rotation error [deg]": face_errors.mean(),
        "max rotation error [deg]": face_errors.max(),
        "min points used": {n: int(r.n_rigid.min()) for n, r in face_results.items()},
    }
)
print(face_table.round(3).to_string())
print("floor:", face_floor)

# %% [markdown]
# ## Goal 4: speed
#
# Timings move with the machine and its load, so they are the benchmark's
# to measure, both methods and per-frame WCME in one run on its 2,000-frame
# sequence; this reads what it recorded.

# %%
# NBVAL_CHECK_OUTPUT
speed = study.recorded_speed()
print(
    f"estimate_sequence's throughput over wcme.estimate's: {speed['speed_share_sequence_best']:.2f} "
    f"in the best runs, {speed['speed_share_sequence_median']:.2f} in the median runs "
    f"(denoised: {speed['speed_share_sequence_denoised']:.2f}); "
    f"{speed['speed_frames']} frames x {speed['speed_points']} points, timed on {speed['speed_timed_on']}"
)

# %% [markdown]
# ## Figures
# Left: rot x error per frame on the first test seed of the default model,
# with the deformation amplitude. Right: worst ratio to the oracle over the
# robustness grid (median over seeds, the bars their range).

# %%
example_results = study.fit_all(example_sequence, ("wcme", "denoised", "oracle"))
example_results["sequence"] = example_energy
fig = study.sequence_study_figure(example_sequence, example_results, grid, grid_goal_ratio=GRID_GOAL_RATIO)
plotting.savefig("beyond_sequence", fig)

# %% [markdown]
# The talking face: rotation error per frame of four of the fits.

# %%
fig = study.talking_face_errors_figure(face, face_errors, ("wcme", "forehead", "denoised", "sequence"))
plotting.savefig("beyond_sequence_talking_face", fig)

# %% [markdown]
# ## Headline numbers and verdicts
# Worst ratios are over the six statistics (mean and max of rot x, y, z);
# per seed for the synthetic tests (for the stability of each verdict over
# seeds), and over seeds and fractions for the grid. `sequence` is the
# default method (`"energy"`), `denoised` the other.


# %%
headline = study.headline(
    goals={"goal_ratio": GOAL_RATIO, "grid_goal_ratio": GRID_GOAL_RATIO},
    chosen={
        "energy": (energy_chosen, energy_tuning_worst),
        "denoised": (denoised_chosen, denoised_tuning_worst),
    },
    rule_matches=rule_matches_defaults,
    goal1=goal1,
    model_tables=model_tables,
    default_ratio=out_ratio,
    in_plane_ratio=in_ratio,
    test_seeds=TEST_SEEDS,
    band_ratio=band_ratio,
    grid=grid,
    goal_grid_fraction=GOAL_GRID_FRACTION,
    face_errors=face_errors,
    face_results=face_results,
    floors={"synthetic": synthetic_floor, "talking_face": face_floor},
    example_kept_shares=(
        example_kept[example_sequence.rigid_mask].mean(),
        example_kept[~example_sequence.rigid_mask].mean(),
    ),
)
workbook.print_headline(headline)

# %%
design_constants = dict(
    prior_percent=round(100 * PRIOR_SHARE),
    bands_mm=list(BANDS_MM),
    grid_frames=int(design.n_frames),
    grid_burst_frames=int(design.deform_frames),
    grid_percent_low=round(100 * min(GRID_FRACTIONS)),
    grid_percent_goal=round(100 * GOAL_GRID_FRACTION),
    grid_percent_beyond=round(100 * GRID_FRACTIONS[-1]),
    widths_m=list(WIDTHS_M),
)
measurements.record(
    "beyond_sequence",
    **headline,
    **design_constants,
    **speed,
    **chance_values,
    chance_band_draws=CHANCE_DRAWS,
    chance_band_quantile_percent=round(100 * CHANCE_QUANTILE),
)

# %% [markdown]
# ## What we found

# %%
measurements.findings("beyond_sequence", study.FINDINGS)

# %%
workbook.print_versions()
