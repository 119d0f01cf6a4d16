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
# 4. (beside the goals) the generated talking face: head-pose error below
#    per-frame WCME's and below the forehead-point fit's; and no collapse:
#    never fewer points than the rigid floor.
#
# The real clips (AnimFace markers: jitter and agreement with the
# skull-marker fit; GRID speech: jitter and distance left against
# MediaPipe's own weights) are in the companion notebook
# `beyond_sequence_real`, which needs the data.

# %%
import inspect
import itertools
import warnings

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import wcme
from wcme import baselines, measurements, plotting, robustness, synthetic, table1, talking_face, workbook
from wcme.motion import resolve_count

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
PRIOR_SHARE = 0.9  # a simple alternative: keep points classed rigid in >= 90 % of frames
# the option grids the rule chooses from
ROUNDS = (1, 2, 3, 4, 5)
FALSE_REJECTIONS = (0.1, 1.0, 10.0)
PASSES = (1, 2)
SMOOTH_FRAMES = (1, 5, 9, 15)
FINAL_FITS = ("trimmed", "least_squares", "wcme")
OFFSETS = ("median", "mean")
AXES = ("rot x [deg]", "rot y [deg]", "rot z [deg]")
package_defaults = {
    name: p.default
    for name, p in inspect.signature(wcme.estimate_sequence).parameters.items()
    if p.default is not inspect.Parameter.empty
}
print(
    {
        k: package_defaults[k]
        for k in ("method", "rounds", "false_rejections", "final_fit", "passes", "smooth_frames", "offset")
    }
)

# %% [markdown]
# Helpers: the mean and max absolute error of each rotation axis (Table 1's
# columns), and the ratio of each to the oracle's on the same sequence.


# %%
def axis_errors(sequence, result):
    """Mean and max absolute error per rotation axis, a Series of 6 (degrees)."""
    errors = sequence.pose_errors(result)[list(AXES)]
    return pd.concat({"mean": errors.mean(), "max": errors.max()})


def fit_all(sequence, methods):
    """Every method's MotionEstimate on one sequence (convergence warnings off: counted in results)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.ConvergenceWarning)
        return {name: method(sequence) for name, method in methods.items()}


def with_prior(sequence, share=PRIOR_SHARE):
    """Two-pass per-point prior: WCME again on the points rigid in >= share of the first pass."""
    first = wcme.estimate(sequence.reference, sequence.frames)
    frames = sequence.frames.copy()
    frames[:, first.rigid.mean(axis=0) < share] = np.nan
    return wcme.estimate(sequence.reference, frames)


METHODS = {
    "wcme": lambda s: wcme.estimate(s.reference, s.frames),
    "sequence": lambda s: wcme.estimate_sequence(s.reference, s.frames),
    "denoised": lambda s: wcme.estimate_sequence(s.reference, s.frames, method="denoised"),
    "prior_90": with_prior,
    "all_points": lambda s: baselines.fit_all_points(s.reference, s.frames),
    "oracle": lambda s: baselines.fit_oracle(s.reference, s.frames, s.rigid_mask),
}
LABELS = {
    "wcme": "per-frame WCME",
    "sequence": "estimate_sequence (energy, default)",
    "denoised": "estimate_sequence (denoised)",
    "prior_90": "prior (90 %)",
    "all_points": "all points",
    "oracle": "oracle",
    "forehead": "forehead points",
    "denoised_least_squares": "denoised, final_fit='least_squares'",
}
COLORS = {
    "wcme": plotting.COLORS["wcme"],
    "sequence": "tab:purple",
    "denoised": "tab:olive",
    "oracle": plotting.COLORS.get("oracle", "black"),
    "forehead": plotting.COLORS["predefined"],
}

# %% [markdown]
# ## Choosing the options (tuning seeds of the default model)

# %%
tuning = {seed: synthetic.make_sequence(np.random.default_rng(seed)) for seed in TUNING_SEEDS}
tuning_oracle = {seed: axis_errors(s, METHODS["oracle"](s)) for seed, s in tuning.items()}


def worst_ratio(options):
    """Worst ratio to the oracle over the six statistics and the tuning seeds."""
    ratios = [
        axis_errors(s, wcme.estimate_sequence(s.reference, s.frames, **options)) / tuning_oracle[seed]
        for seed, s in tuning.items()
    ]
    return float(pd.concat(ratios).max())


def choose(candidates):
    """The rule: the candidate with the lowest worst ratio (the first listed on a tie)."""
    scores = {tuple(sorted(o.items())): worst_ratio(o) for o in candidates}
    table = pd.Series(
        {", ".join(f"{k}={v}" for k, v in key if k != "method"): v for key, v in scores.items()},
        name="worst ratio to the oracle (tuning seeds)",
    )
    return dict(min(scores, key=scores.get)), table, min(scores.values())


energy_chosen, energy_selection, energy_tuning_worst = choose(
    [dict(false_rejections=q) for q in FALSE_REJECTIONS]
)
# sensitivity, not part of the choice: fewer rounds at the chosen setting
rounds_sensitivity = pd.Series(
    {f"rounds={r}": worst_ratio({**energy_chosen, "rounds": r}) for r in ROUNDS},
    name="worst ratio to the oracle (tuning seeds)",
)
denoised_chosen, denoised_selection, denoised_tuning_worst = choose(
    [dict(method="denoised", passes=p, smooth_frames=w) for p, w in itertools.product(PASSES, SMOOTH_FRAMES)]
)
# sensitivity, not part of the choice: other final fits and offsets of "denoised" at its setting
others = {f"final_fit={f}": {**denoised_chosen, "final_fit": f} for f in FINAL_FITS[1:]}
others.update({f"offset={o}": {**denoised_chosen, "offset": o} for o in OFFSETS[1:]})
sensitivity = pd.Series(
    {name: worst_ratio(o) for name, o in others.items()}, name="worst ratio to the oracle (tuning seeds)"
)
rule_matches_defaults = all(
    package_defaults[k] == v
    for k, v in {
        "method": "energy",
        **energy_chosen,
        "final_fit": "trimmed",
        "offset": "median",
        **{k: v for k, v in denoised_chosen.items() if k != "method"},
    }.items()
)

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
example_test = example_energy.options["test"]
fig, ax = plt.subplots(figsize=(8, 3.6))
bins = np.logspace(
    np.log10(np.nanmin(example_test.statistic)), np.log10(np.nanmax(example_test.statistic)), 60
)
for mask, label, color in (
    (example_sequence.rigid_mask, "truly rigid points", plotting.COLORS["rigid"]),
    (~example_sequence.rigid_mask, "flexible points", plotting.COLORS["flexible"]),
):
    ax.hist(example_test.statistic[mask], bins=bins, alpha=0.6, label=label, color=color)
ax.axvline(
    np.nanmedian(example_test.cut), color="black", ls="--", lw=1, label="cut (end of the noise-only F)"
)
plotting.decorate(
    ax,
    title=f"Per-point statistic, {example_test.components} temporal components",
    xlabel="energy in the leading components / noise level (F ratio)",
    ylabel="points",
    xscale="log",
)
fig.tight_layout()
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
def synthetic_table(seeds, **sequence_options):
    """Rows (seed, method), columns the six statistics and the fewest points used."""
    rows = {}
    for seed in seeds:
        sequence = synthetic.make_sequence(np.random.default_rng(seed), **sequence_options)
        for name, result in fit_all(sequence, METHODS).items():
            rows[(seed, name)] = pd.concat(
                [axis_errors(sequence, result), pd.Series({("min points used", ""): result.n_rigid.min()})]
            )
    table = pd.DataFrame(rows).T
    table.index.names = ["seed", "method"]
    return table


def ratios_to_oracle(table):
    """Each method's statistics over the oracle's on the same seed (points used dropped)."""
    stats = table.loc[:, ["mean", "max"]]
    return stats.div(stats.xs("oracle", level="method"), level="seed")


models = {
    (direction, width): dict(offset_direction_deg=angle, width=width, height=1.5 * width)
    for (direction, angle), width in itertools.product(DIRECTIONS_DEG.items(), WIDTHS_M)
}
model_tables = {key: synthetic_table(TEST_SEEDS, **options) for key, options in models.items()}
model_ratios = {key: ratios_to_oracle(table) for key, table in model_tables.items()}
# worst of the six ratios over the test seeds, per model and method
goal1 = pd.DataFrame(
    {key: ratio.max(axis=1).groupby(level="method").max() for key, ratio in model_ratios.items()}
).T.loc[:, list(METHODS)]
goal1.index.names = ["offset direction", "width [m]"]
workbook.save_table(goal1, "beyond_sequence_models", float_format="%.4g")

# %% [markdown]
# The worst of the six ratios to the oracle over the test seeds (goal: at
# most 1.1 for the default, `sequence`):

# %%
# NBVAL_CHECK_OUTPUT
goal1.drop(columns="oracle").round(2)

# %% [markdown]
# Per axis on the default model (≈30°, 0.2 m), mean over the test seeds:

# %%
default_key = ("30° (default)", WIDTHS_M[0])
in_plane_key = ("90°", WIDTHS_M[0])
out_ratio, in_ratio = model_ratios[default_key], model_ratios[in_plane_key]
summary_out = out_ratio.groupby(level="method").mean().loc[list(METHODS)]
worst_out = out_ratio.groupby(level="method").max().loc[list(METHODS)]
worst_in = in_ratio.groupby(level="method").max().loc[list(METHODS)]

# %%
# NBVAL_CHECK_OUTPUT
summary_out.drop(index="oracle").round(2)

# %% [markdown]
# Where the excess error sits: the mean rotation error (angle) by band of
# deformation amplitude, pooled over the test seeds of the default model,
# as a ratio to the oracle's in the same frames.

# %%
BANDS_MM = (0, 2, 5, 10, 20)
band_tables = []
for seed in TEST_SEEDS:
    sequence = synthetic.make_sequence(np.random.default_rng(seed))
    band_results = fit_all(sequence, {k: METHODS[k] for k in ("wcme", "sequence", "denoised", "oracle")})
    band_tables.append(table1.frame_errors(sequence, band_results))
by_band = table1.mean_by_amplitude(pd.concat(band_tables, ignore_index=True), edges_mm=BANDS_MM)
band_ratio = by_band.drop(columns=["frames", "oracle"]).div(by_band["oracle"], axis=0)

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
grid_seeds = [int(s) for s in np.random.default_rng(GRID_SEED).integers(0, 2**32, design.n_seeds)]
grid_methods = {k: METHODS[k] for k in ("wcme", "sequence", "denoised", "oracle")}
GRID_DIRECTIONS = {"out of plane": None, "in plane": 90.0}
grid_rows = []
for (direction, angle), fraction, (replicate, seed) in itertools.product(
    GRID_DIRECTIONS.items(), GRID_FRACTIONS, enumerate(grid_seeds)
):
    design_here = robustness.quick_design(sequence_options={"offset_direction_deg": angle})
    sequence = robustness.make_study_sequence(
        seed, design_here, flexible_fraction=fraction, noise=0.001, max_deformation=0.02
    )
    stats = {name: axis_errors(sequence, result) for name, result in fit_all(sequence, grid_methods).items()}
    for name in ("wcme", "sequence", "denoised"):
        grid_rows.append(
            {
                "offsets": direction,
                "flexible fraction": fraction,
                "replicate": replicate,
                "method": name,
                "worst ratio": float((stats[name] / stats["oracle"]).max()),
            }
        )
grid = pd.DataFrame(grid_rows)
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
face_results = fit_all(
    face,
    {
        "wcme": METHODS["wcme"],
        "sequence": METHODS["sequence"],
        "denoised": METHODS["denoised"],
        "prior_90": with_prior,
        "denoised_least_squares": lambda s: wcme.estimate_sequence(
            s.reference, s.frames, method="denoised", final_fit="least_squares"
        ),
        "forehead": lambda s: baselines.fit_points(s.reference, s.frames, s.face.mask("forehead")),
    },
)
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
# ## Figures
# Left: rot x error per frame on the first test seed of the default model,
# with the deformation amplitude. Right: worst ratio to the oracle over the
# robustness grid (median over seeds, the bars their range).

# %%
example_results = fit_all(example_sequence, {k: METHODS[k] for k in ("wcme", "denoised", "oracle")})
example_results["sequence"] = example_energy
fig, axes = plt.subplots(1, 2, figsize=(12, 4))
for name in ("wcme", "denoised", "sequence", "oracle"):
    series = example_sequence.pose_errors(example_results[name])["rot x [deg]"]
    axes[0].plot(series.index, series, lw=0.9, label=LABELS[name], color=COLORS[name])
twin = plotting.deformation_axis(
    axes[0],
    np.arange(example_sequence.n_frames),
    1000 * example_sequence.amplitude,
    ylabel="handle offset [mm]",
)
axes[0].set_zorder(twin.get_zorder() + 1)
axes[0].patch.set_visible(False)
plotting.decorate(
    axes[0],
    title="Synthetic test (default offsets): rot x error",
    xlabel="frame",
    ylabel="absolute error [deg]",
)
for (direction, name), style in zip(
    itertools.product(("out of plane", "in plane"), ("wcme", "sequence", "denoised")),
    ("-o", "-s", "-^", "--o", "--s", "--^"),
):
    part = grid[(grid.offsets == direction) & (grid.method == name)].groupby("flexible fraction")
    median, low, high = (part["worst ratio"].median(), part["worst ratio"].min(), part["worst ratio"].max())
    axes[1].errorbar(
        100 * median.index,
        median,
        yerr=[median - low, high - median],
        fmt=style,
        capsize=3,
        ms=4,
        label=f"{LABELS[name]}, {direction}",
        color=COLORS[name],
    )
axes[1].axhline(GRID_GOAL_RATIO, color="black", ls=":", lw=0.8, label=f"goal ({GRID_GOAL_RATIO:g}x)")
plotting.decorate(
    axes[1],
    title="Robustness grid: worst ratio to the oracle",
    xlabel="flexible vertices [%]",
    ylabel="worst of the 6 ratios",
    yscale="log",
)
axes[1].legend(fontsize=7)
fig.tight_layout()
plotting.savefig("beyond_sequence", fig)
# %%
fig, ax = plt.subplots(figsize=(10, 3.6))
for name in ("wcme", "forehead", "denoised", "sequence"):
    ax.plot(face_errors.index, face_errors[name], lw=0.8, label=LABELS[name], color=COLORS[name])
plotting.mark_onsets(ax, face.time[face.word_onsets], face.words)
plotting.decorate(
    ax, title="Talking face: head rotation error against the truth", xlabel="time [s]", ylabel="angle [deg]"
)
fig.tight_layout()
plotting.savefig("beyond_sequence_talking_face", fig)

# %% [markdown]
# ## Headline numbers and verdicts
# Worst ratios are over the six statistics (mean and max of rot x, y, z);
# per seed for the synthetic tests (for the stability of each verdict over
# seeds), and over seeds and fractions for the grid. `sequence` is the
# default method (`"energy"`), `denoised` the other.


# %%
def worst_by_seed(ratio, method):
    return {str(seed): float(ratio.loc[(seed, method)].max()) for seed in TEST_SEEDS}


def model_name(key):
    direction, width = key
    return f"{direction.split('°')[0]}deg_{width:g}m"


grid_worst = grid.groupby(["offsets", "method"])["worst ratio"].max()
in_goal_range = grid[grid["flexible fraction"] <= GOAL_GRID_FRACTION]
grid_goal_worst = in_goal_range.groupby(["offsets", "method"])["worst ratio"].max()
by_fraction = grid.groupby(["offsets", "method", "flexible fraction"])["worst ratio"].max()


def breakdown_fraction(direction, method):
    """The smallest flexible fraction where the worst ratio exceeds the grid goal (NaN: nowhere)."""
    over = [f for f in GRID_FRACTIONS if by_fraction[direction, method, f] > GRID_GOAL_RATIO]
    return float(min(over)) if over else float("nan")


headline = {
    "goal_ratio": GOAL_RATIO,
    "grid_goal_ratio": GRID_GOAL_RATIO,
    "chosen_options": ", ".join(f"{k}={v}" for k, v in energy_chosen.items()),
    "chosen_options_denoised": ", ".join(f"{k}={v}" for k, v in denoised_chosen.items() if k != "method"),
    "rule_matches_defaults": bool(rule_matches_defaults),
    "tuning_worst_ratio_chosen": float(energy_tuning_worst),
    "tuning_worst_ratio_chosen_denoised": float(denoised_tuning_worst),
    "models_worst_ratio_sequence": {model_name(k): float(v) for k, v in goal1["sequence"].items()},
    "models_worst_ratio_denoised": {model_name(k): float(v) for k, v in goal1["denoised"].items()},
    "models_worst_ratio_wcme": {model_name(k): float(v) for k, v in goal1["wcme"].items()},
    "models_max_worst_ratio_sequence": float(goal1["sequence"].max()),
    "models_max_worst_ratio_denoised": float(goal1["denoised"].max()),
    "models_max_worst_ratio_wcme": float(goal1["wcme"].max()),
    "models_worst_model_sequence": model_name(goal1["sequence"].idxmax()),
    "goal1_met": bool(goal1["sequence"].max() <= GOAL_RATIO),
    "out_of_plane_worst_ratio_sequence": float(worst_out.loc["sequence"].max()),
    "out_of_plane_worst_ratio_denoised": float(worst_out.loc["denoised"].max()),
    "out_of_plane_worst_ratio_wcme": float(worst_out.loc["wcme"].max()),
    "out_of_plane_worst_ratio_prior": float(worst_out.loc["prior_90"].max()),
    "out_of_plane_mean_rot_x_ratio_sequence": float(summary_out.loc["sequence", ("mean", "rot x [deg]")]),
    "out_of_plane_mean_rot_x_ratio_denoised": float(summary_out.loc["denoised", ("mean", "rot x [deg]")]),
    "out_of_plane_mean_rot_x_ratio_wcme": float(summary_out.loc["wcme", ("mean", "rot x [deg]")]),
    "out_of_plane_worst_ratio_sequence_by_seed": worst_by_seed(out_ratio, "sequence"),
    "in_plane_worst_ratio_sequence": float(worst_in.loc["sequence"].max()),
    "in_plane_worst_ratio_denoised": float(worst_in.loc["denoised"].max()),
    "in_plane_worst_ratio_wcme": float(worst_in.loc["wcme"].max()),
    "in_plane_worst_ratio_sequence_by_seed": worst_by_seed(in_ratio, "sequence"),
    "band_ratio_sequence": {band: float(v) for band, v in band_ratio["sequence"].items()},
    "band_ratio_denoised": {band: float(v) for band, v in band_ratio["denoised"].items()},
    "band_ratio_wcme": {band: float(v) for band, v in band_ratio["wcme"].items()},
    "grid_worst_ratio_sequence_out_of_plane": float(grid_goal_worst["out of plane", "sequence"]),
    "grid_worst_ratio_sequence_in_plane": float(grid_goal_worst["in plane", "sequence"]),
    "grid_worst_ratio_denoised_out_of_plane": float(grid_goal_worst["out of plane", "denoised"]),
    "grid_worst_ratio_denoised_in_plane": float(grid_goal_worst["in plane", "denoised"]),
    "grid_worst_ratio_wcme_out_of_plane": float(grid_goal_worst["out of plane", "wcme"]),
    "grid_worst_ratio_wcme_in_plane": float(grid_goal_worst["in plane", "wcme"]),
    "grid_beyond_worst_ratio_sequence_out_of_plane": float(
        by_fraction["out of plane", "sequence", GRID_FRACTIONS[-1]]
    ),
    "grid_beyond_worst_ratio_sequence_in_plane": float(
        by_fraction["in plane", "sequence", GRID_FRACTIONS[-1]]
    ),
    "grid_breakdown_fraction_sequence_out_of_plane": breakdown_fraction("out of plane", "sequence"),
    "grid_breakdown_fraction_sequence_in_plane": breakdown_fraction("in plane", "sequence"),
    "grid_worst_ratio_sequence_by_fraction_out_of_plane": {
        f"{f:g}": float(by_fraction["out of plane", "sequence", f]) for f in GRID_FRACTIONS
    },
    "grid_worst_ratio_sequence_by_fraction_in_plane": {
        f"{f:g}": float(by_fraction["in plane", "sequence", f]) for f in GRID_FRACTIONS
    },
    "goal2_met": bool(
        max(grid_goal_worst["out of plane", "sequence"], grid_goal_worst["in plane", "sequence"])
        <= GRID_GOAL_RATIO
    ),
    "talking_face_error_sequence_deg": float(face_errors["sequence"].mean()),
    "talking_face_error_denoised_deg": float(face_errors["denoised"].mean()),
    "talking_face_error_wcme_deg": float(face_errors["wcme"].mean()),
    "talking_face_error_forehead_deg": float(face_errors["forehead"].mean()),
    "talking_face_error_prior_deg": float(face_errors["prior_90"].mean()),
    "talking_face_error_denoised_least_squares_deg": float(face_errors["denoised_least_squares"].mean()),
    "talking_face_max_error_sequence_deg": float(face_errors["sequence"].max()),
    "talking_face_max_error_wcme_deg": float(face_errors["wcme"].max()),
    "min_points_over_floor_synthetic": float(
        min(
            (table.xs("sequence", level="method")[("min points used", "")] / synthetic_floor).min()
            for table in model_tables.values()
        )
    ),
    "min_points_over_floor_talking_face": float(face_results["sequence"].n_rigid.min() / face_floor),
    "example_rigid_kept_share": float(example_kept[example_sequence.rigid_mask].mean()),
    "example_flexible_kept_share": float(example_kept[~example_sequence.rigid_mask].mean()),
}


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
measurements.record("beyond_sequence", **headline, **design_constants)

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "beyond_sequence",
    """
* **Options, chosen by the rule on the tuning seeds**: `"energy"` {chosen_options} (worst ratio
  to the oracle {tuning_worst_ratio_chosen:.3g} there), `"denoised"` {chosen_options_denoised}
  ({tuning_worst_ratio_chosen_denoised:.3g}); the package defaults follow the rule:
  {rule_matches_defaults}.
* **Synthetic models (test seeds)**: the worst of the six ratios to the oracle over the
  three offset directions and two widths is {models_max_worst_ratio_sequence:.2f} for the default
  method (worst model: {models_worst_model_sequence}), {models_max_worst_ratio_denoised:.2f} for
  `"denoised"` and {models_max_worst_ratio_wcme:.2f} for per-frame WCME; the goal is
  {goal_ratio:.2g}, met: {goal1_met}. Per model (direction_width): {models_worst_ratio_sequence}.
  On the default model the mean rot x error is {out_of_plane_mean_rot_x_ratio_sequence:.2f}x the
  oracle's (per-frame WCME {out_of_plane_mean_rot_x_ratio_wcme:.2f}x, `"denoised"`
  {out_of_plane_mean_rot_x_ratio_denoised:.2f}x). On the first test seed the test keeps
  {example_rigid_kept_share:.0%} of the truly rigid points and {example_flexible_kept_share:.0%}
  of the flexible ones: those whose offset fades to a fraction of the noise, which no
  statistic can tell from noise and which bias the fit less than the noise does.
* **Robustness grid** ({grid_frames}-frame sequences, {grid_percent_low}-{grid_percent_goal} %
  flexible): worst ratio {grid_worst_ratio_sequence_out_of_plane:.2f} out of the plane and
  {grid_worst_ratio_sequence_in_plane:.2f} in it (`"denoised"`
  {grid_worst_ratio_denoised_out_of_plane:.2f} and {grid_worst_ratio_denoised_in_plane:.2f}, per-frame
  WCME {grid_worst_ratio_wcme_out_of_plane:.2f} and {grid_worst_ratio_wcme_in_plane:.2f}); the goal is
  {grid_goal_ratio:.2g}, met: {goal2_met}. By fraction out of the plane:
  {grid_worst_ratio_sequence_by_fraction_out_of_plane}; in the plane:
  {grid_worst_ratio_sequence_by_fraction_in_plane}. It first exceeds the goal at a flexible
  fraction of {grid_breakdown_fraction_sequence_out_of_plane:.2g} out of the plane and
  {grid_breakdown_fraction_sequence_in_plane:.2g} in it (nan: nowhere up to {grid_percent_beyond} %).
  With {grid_frames} frames the test has few degrees of freedom and the max over a few frames is
  noisy.
* **No hand thresholds**: the number of temporal components follows from the noise level
  estimated from the data (Gavish-Donoho, known noise), the cut from the noise-only F
  distribution at the stated error rate; the options were chosen on the tuning seeds above.
* **Talking face** (beside the goals): mean head-rotation error {talking_face_error_sequence_deg:.3g}°
  against {talking_face_error_wcme_deg:.3g}° for per-frame WCME, {talking_face_error_forehead_deg:.3g}°
  for the forehead fit and {talking_face_error_denoised_deg:.3g}° for `"denoised"` (the
  {prior_percent} % prior: {talking_face_error_prior_deg:.3g}°; `"denoised"` with a plain
  least-squares final fit: {talking_face_error_denoised_least_squares_deg:.3g}°).
* **No collapse**: the fewest points used are {min_points_over_floor_synthetic:.2g}x the floor on the
  synthetic models and {min_points_over_floor_talking_face:.2g}x on the talking face.
""",
)

# %%
workbook.print_versions()
