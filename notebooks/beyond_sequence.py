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
# coherent in time and across points, and noise is not.
# `wcme.estimate_sequence` uses that: first-pass WCME, a low-rank
# (Gavish-Donoho) denoising of the compensated displacements, WCME on the
# denoised sequence to choose the rigid points, and a trimmed least-squares
# fit on the raw frames (its docstring gives the method and the reasons).
#
# **Goals**, each measured below with the same seeds and data for every method:
#
# 1. synthetic test (the default model, with the handle offsets mostly out of
#    the model's plane: the hard case; and an in-plane variant; and the
#    robustness study's grid up to 65 % flexible points): within 1.1× of the
#    oracle on the mean and the max of every rotation axis;
# 2. generated talking face: head-pose error below per-frame WCME's and
#    below the forehead-point fit's;
# 3. no collapse: never fewer points than the rigid floor.
#
# The real AnimFace clips (jitter and agreement with the skull-marker fit)
# are in the companion notebook `beyond_sequence_real`, which needs the data.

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
# Two options of `estimate_sequence` have no answer before looking at
# data, the number of passes and the temporal smoothing of the weights
# (`smooth_frames`). They are chosen on one set of data, the default
# synthetic model with the tuning seeds, by one rule: **the lowest
# worst-case ratio to the oracle** over the mean and max of the three
# rotation axes and the tuning seeds. Every goal is then measured on other
# seeds and other data. Two choices are fixed by design instead: the
# per-point offset is the median over the frames (the mean takes in the
# deformation), and the final fit is the trimmed least squares, because a
# plain least-squares fit is ruined by the few deforming points the
# selection may miss. The tuning seeds alone would not have shown that:
# there plain least squares is about as good (see the sensitivity printed
# below), but on the talking face it is not (shown in goal 2).

# %%
TUNING_SEEDS = (0, 1, 2)  # default synthetic model: the options are chosen here
TEST_SEEDS = (3, 4, 5)  # the goals on the synthetic test are measured here
GOAL_RATIO = 1.1  # within 1.1x of the oracle
IN_PLANE_OFFSETS = ((-0.6, -0.8, 0.0), (0.6, -0.8, 0.0))  # mirrored, outward and down, no z
GRID_FRACTIONS = (0.1, 0.3, 0.5, 0.65)  # the robustness grid up to 65 % flexible rows
GRID_SEED = 6  # seeds the robustness grid's replicates (as the robustness notebook does)
TALKING_FACE_SEED = 5  # the talking face of the Fig. 5a notebook
PRIOR_SHARE = 0.9  # a simple alternative: keep points classed rigid in >= 90 % of frames
# the option grid the rule chooses from (one factor at a time around the first block)
FINAL_FITS = ("trimmed", "least_squares", "wcme")
PASSES = (1, 2)
VARIANT_PASSES = 3  # a sensitivity variant on the robustness grid (not a default)
SMOOTH_FRAMES = (1, 5, 9, 15)
OFFSETS = ("median", "mean")
AXES = ("rot x [deg]", "rot y [deg]", "rot z [deg]")
package_defaults = {
    name: p.default
    for name, p in inspect.signature(wcme.estimate_sequence).parameters.items()
    if p.default is not inspect.Parameter.empty
}
print({k: package_defaults[k] for k in ("final_fit", "passes", "smooth_frames", "offset", "rank")})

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
    "prior_90": with_prior,
    "all_points": lambda s: baselines.fit_all_points(s.reference, s.frames),
    "oracle": lambda s: baselines.fit_oracle(s.reference, s.frames, s.rigid_mask),
}
LABELS = {
    "wcme": "per-frame WCME",
    "sequence": "estimate_sequence",
    "prior_90": "prior (90 %)",
    "all_points": "all points",
    "oracle": "oracle",
    "forehead": "forehead points",
    "sequence_least_squares": "estimate_sequence, final_fit='least_squares'",
    "sequence_3_passes": "sequence, 3 passes, no smoothing",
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


candidates = [dict(passes=p, smooth_frames=w) for p, w in itertools.product(PASSES, SMOOTH_FRAMES)]
scores = {tuple(sorted(o.items())): worst_ratio(o) for o in candidates}
chosen = dict(min(scores, key=scores.get))
# sensitivity, not part of the choice: other final fits and offsets at the chosen setting
others = {f"final_fit={f}": {**chosen, "final_fit": f} for f in FINAL_FITS[1:]}
others.update({f"offset={o}": {**chosen, "offset": o} for o in OFFSETS[1:]})
sensitivity = pd.Series(
    {name: worst_ratio(o) for name, o in others.items()}, name="worst ratio to the oracle (tuning seeds)"
)
selection = pd.Series(
    {", ".join(f"{k}={v}" for k, v in key): value for key, value in scores.items()},
    name="worst ratio to the oracle (tuning seeds)",
)
rule_matches_defaults = all(
    package_defaults[k] == v for k, v in {"final_fit": "trimmed", "offset": "median", **chosen}.items()
)

# %%
# NBVAL_CHECK_OUTPUT
print(selection.round(3).to_string())
print("chosen by the rule:", chosen, "| the package defaults follow it:", rule_matches_defaults)
print("\nat the chosen setting, other choices (not chosen by the rule):")
print(sensitivity.round(3).to_string())

# %% [markdown]
# ## Goal 1a: the default synthetic model (out-of-plane offsets), test seeds
#
# Per seed: every method on the same sequence, the six statistics, and their
# ratio to the oracle's.


# %%
def synthetic_table(seeds, **sequence_options):
    """Rows (seed, method), columns the six statistics, and the fits of the first seed."""
    rows, first = {}, None
    for seed in seeds:
        sequence = synthetic.make_sequence(np.random.default_rng(seed), **sequence_options)
        results = fit_all(sequence, METHODS)
        first = first or (sequence, results)
        for name, result in results.items():
            rows[(seed, name)] = pd.concat(
                [axis_errors(sequence, result), pd.Series({("min points used", ""): result.n_rigid.min()})]
            )
    table = pd.DataFrame(rows).T
    table.index.names = ["seed", "method"]
    return table, first


def ratios_to_oracle(table):
    """Each method's statistics over the oracle's on the same seed (points used dropped)."""
    stats = table.loc[:, ["mean", "max"]]
    return stats.div(stats.xs("oracle", level="method"), level="seed")


out_of_plane, (example_sequence, example_results) = synthetic_table(TEST_SEEDS)
out_ratio = ratios_to_oracle(out_of_plane)

# %%
# NBVAL_CHECK_OUTPUT
summary_out = out_ratio.groupby(level="method").mean().loc[list(METHODS)]
summary_out.round(2)

# %% [markdown]
# The same, worst over the seeds (the goal must hold on each):

# %%
# NBVAL_CHECK_OUTPUT
worst_out = out_ratio.groupby(level="method").max().loc[list(METHODS)]
worst_out.round(2)

# %% [markdown]
# Where the excess error sits: the mean rotation error (angle) by band of
# deformation amplitude, pooled over the test seeds, as a ratio to the
# oracle's in the same frames; beside the defaults, the sequence method
# without the weight smoothing (a sensitivity, not the default).

# %%
BANDS_MM = (0, 2, 5, 10, 20)
band_tables = []
for seed in TEST_SEEDS:
    sequence = synthetic.make_sequence(np.random.default_rng(seed))
    band_results = fit_all(
        sequence,
        {
            "wcme": METHODS["wcme"],
            "sequence": METHODS["sequence"],
            "oracle": METHODS["oracle"],
            "sequence_no_smoothing": lambda s: wcme.estimate_sequence(s.reference, s.frames, smooth_frames=1),
        },
    )
    band_tables.append(table1.frame_errors(sequence, band_results))
by_band = table1.mean_by_amplitude(pd.concat(band_tables, ignore_index=True), edges_mm=BANDS_MM)
band_ratio = by_band.drop(columns=["frames", "oracle"]).div(by_band["oracle"], axis=0)

# %%
# NBVAL_CHECK_OUTPUT
band_ratio.assign(frames=by_band["frames"]).round(2)

# %% [markdown]
# ## Goal 1b: in-plane handle offsets (same seeds)

# %%
in_plane, _ = synthetic_table(TEST_SEEDS, handle_offsets=np.array(IN_PLANE_OFFSETS))
in_ratio = ratios_to_oracle(in_plane)

# %%
# NBVAL_CHECK_OUTPUT
worst_in = in_ratio.groupby(level="method").max().loc[list(METHODS)]
worst_in.round(2)

# %% [markdown]
# ## Goal 1c: the robustness grid, up to 65 % flexible points
#
# The robustness study's quick design (24 frames, two rest and two
# deformation periods of 6 frames, one motion cycle, 5 seeds per fraction):
# per-frame WCME and `estimate_sequence` against the oracle, both offset
# directions, worst ratio over the six statistics, per seed. Its bursts of
# deformation last 6 frames, against 50 in the tuning data, so the default
# smoothing window of 5 frames spans almost a whole burst; two variants that
# are *not* the defaults show what that costs: no smoothing, and no
# smoothing with three passes.

# %%
design = robustness.quick_design()
grid_seeds = [int(s) for s in np.random.default_rng(GRID_SEED).integers(0, 2**32, design.n_seeds)]
grid_methods = {k: METHODS[k] for k in ("wcme", "sequence", "oracle")}
# sensitivity (not the defaults): no smoothing, and no smoothing with three passes
grid_methods["sequence_no_smoothing"] = lambda s: wcme.estimate_sequence(
    s.reference, s.frames, smooth_frames=1
)
grid_methods["sequence_3_passes"] = lambda s: wcme.estimate_sequence(
    s.reference, s.frames, smooth_frames=1, passes=VARIANT_PASSES
)
grid_rows = []
for (direction, offsets), fraction, (replicate, seed) in itertools.product(
    (("out of plane", None), ("in plane", np.array(IN_PLANE_OFFSETS))), GRID_FRACTIONS, enumerate(grid_seeds)
):
    design_here = robustness.quick_design(sequence_options={"handle_offsets": offsets})
    sequence = robustness.make_study_sequence(
        seed, design_here, flexible_fraction=fraction, noise=0.001, max_deformation=0.02
    )
    stats = {name: axis_errors(sequence, result) for name, result in fit_all(sequence, grid_methods).items()}
    for name in ("wcme", "sequence", "sequence_no_smoothing", "sequence_3_passes"):
        grid_rows.append(
            {
                "offsets": direction,
                "flexible fraction": fraction,
                "replicate": replicate,
                "method": name,
                "worst ratio": float((stats[name] / stats["oracle"]).max()),
                "mean rot x ratio": float(
                    stats[name]["mean", "rot x [deg]"] / stats["oracle"]["mean", "rot x [deg]"]
                ),
            }
        )
grid = pd.DataFrame(grid_rows)
workbook.save_table(grid, "beyond_sequence_grid", index=False, float_format="%.4g")

# %%
# NBVAL_CHECK_OUTPUT
grid_table = grid.pivot_table(
    index=["offsets", "flexible fraction"], columns="method", values="worst ratio", aggfunc=["median", "max"]
)
grid_table.round(2)

# %% [markdown]
# ## Goal 2: the generated talking face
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
        "prior_90": with_prior,
        "sequence_least_squares": lambda s: wcme.estimate_sequence(
            s.reference, s.frames, final_fit="least_squares"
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
print(face_table.round(4).to_string())
print("floor:", face_floor)

# %% [markdown]
# ## Figures
# Left: rot x error per frame on the first test seed of the default model,
# with the deformation amplitude. Right: worst ratio to the oracle over the
# robustness grid (median over seeds, the bars their range).

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 4))
errors = {
    name: example_sequence.pose_errors(example_results[name])["rot x [deg]"]
    for name in ("wcme", "sequence", "oracle")
}
for name, series in errors.items():
    axes[0].plot(
        series.index, series, lw=0.9, label=LABELS[name], color=plotting.COLORS.get(name, "tab:purple")
    )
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
    title="Synthetic test (out-of-plane offsets): rot x error",
    xlabel="frame",
    ylabel="absolute error [deg]",
)
for (direction, name), style in zip(
    itertools.product(("out of plane", "in plane"), ("wcme", "sequence", "sequence_3_passes")),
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
        color={"wcme": plotting.COLORS["wcme"], "sequence": "tab:purple"}.get(name, "tab:olive"),
    )
axes[1].axhline(GOAL_RATIO, color="black", ls=":", lw=0.8, label="goal (1.1x)")
plotting.decorate(
    axes[1],
    title="Robustness grid: worst ratio to the oracle",
    xlabel="flexible vertices [%]",
    ylabel="worst of the 6 ratios",
    yscale="log",
)
fig.tight_layout()
plotting.savefig("beyond_sequence", fig)
# %%
fig, ax = plt.subplots(figsize=(10, 3.6))
for name in ("wcme", "forehead", "sequence"):
    ax.plot(
        face_errors.index,
        face_errors[name],
        lw=0.8,
        label=LABELS[name],
        color={
            "wcme": plotting.COLORS["wcme"],
            "forehead": plotting.COLORS["predefined"],
            "sequence": "tab:purple",
        }[name],
    )
plotting.mark_onsets(ax, face.time[face.word_onsets], face.words)
plotting.decorate(
    ax, title="Talking face: head rotation error against the truth", xlabel="time [s]", ylabel="angle [deg]"
)
fig.tight_layout()
plotting.savefig("beyond_sequence_talking_face", fig)

# %% [markdown]
# ## Headline numbers
# Worst ratios are over the six statistics (mean and max of rot x, y, z);
# per seed for the synthetic tests (for the stability of each verdict over
# seeds), and over seeds and fractions for the grid.


# %%
def worst_by_seed(ratio, method):
    return {str(seed): float(ratio.loc[(seed, method)].max()) for seed in TEST_SEEDS}


grid_worst = grid.groupby(["offsets", "method"])["worst ratio"].max()
headline = {
    "goal_ratio": GOAL_RATIO,
    "chosen_options": ", ".join(f"{k}={v}" for k, v in chosen.items()),
    "rule_matches_defaults": bool(rule_matches_defaults),
    "tuning_worst_ratio_chosen": float(min(scores.values())),
    "out_of_plane_worst_ratio_sequence": float(worst_out.loc["sequence"].max()),
    "out_of_plane_worst_ratio_wcme": float(worst_out.loc["wcme"].max()),
    "out_of_plane_worst_ratio_prior": float(worst_out.loc["prior_90"].max()),
    "out_of_plane_mean_rot_x_ratio_sequence": float(summary_out.loc["sequence", ("mean", "rot x [deg]")]),
    "out_of_plane_mean_rot_x_ratio_wcme": float(summary_out.loc["wcme", ("mean", "rot x [deg]")]),
    "out_of_plane_max_rot_x_ratio_sequence": float(summary_out.loc["sequence", ("max", "rot x [deg]")]),
    "out_of_plane_max_rot_x_ratio_wcme": float(summary_out.loc["wcme", ("max", "rot x [deg]")]),
    "out_of_plane_worst_ratio_sequence_by_seed": worst_by_seed(out_ratio, "sequence"),
    "band_ratio_sequence": {band: float(v) for band, v in band_ratio["sequence"].items()},
    "band_ratio_wcme": {band: float(v) for band, v in band_ratio["wcme"].items()},
    "band_ratio_sequence_low": float(band_ratio.loc["0-2 mm", "sequence"]),
    "band_ratio_sequence_2_5mm": float(band_ratio.loc["2-5 mm", "sequence"]),
    "band_ratio_sequence_5_10mm": float(band_ratio.loc["5-10 mm", "sequence"]),
    "band_ratio_sequence_no_smoothing_2_5mm": float(band_ratio.loc["2-5 mm", "sequence_no_smoothing"]),
    "band_ratio_sequence_no_smoothing_5_10mm": float(band_ratio.loc["5-10 mm", "sequence_no_smoothing"]),
    "band_ratio_sequence_rest": float(band_ratio.loc["rest", "sequence"]),
    "band_ratio_sequence_high": float(band_ratio.loc["10-20 mm", "sequence"]),
    "in_plane_worst_ratio_sequence": float(worst_in.loc["sequence"].max()),
    "in_plane_worst_ratio_wcme": float(worst_in.loc["wcme"].max()),
    "in_plane_worst_ratio_sequence_by_seed": worst_by_seed(in_ratio, "sequence"),
    "grid_worst_ratio_sequence_out_of_plane": float(grid_worst["out of plane", "sequence"]),
    "grid_worst_ratio_sequence_in_plane": float(grid_worst["in plane", "sequence"]),
    "grid_worst_ratio_wcme_out_of_plane": float(grid_worst["out of plane", "wcme"]),
    "grid_worst_ratio_wcme_in_plane": float(grid_worst["in plane", "wcme"]),
    "grid_worst_ratio_no_smoothing_out_of_plane": float(grid_worst["out of plane", "sequence_no_smoothing"]),
    "grid_worst_ratio_3_passes_out_of_plane": float(grid_worst["out of plane", "sequence_3_passes"]),
    "grid_worst_ratio_no_smoothing_in_plane": float(grid_worst["in plane", "sequence_no_smoothing"]),
    "grid_worst_ratio_3_passes_in_plane": float(grid_worst["in plane", "sequence_3_passes"]),
    "grid_worst_ratio_sequence_by_fraction_out_of_plane": {
        f"{f:g}": float(
            grid[
                (grid.method == "sequence")
                & (grid.offsets == "out of plane")
                & (grid["flexible fraction"] == f)
            ]["worst ratio"].max()
        )
        for f in GRID_FRACTIONS
    },
    "grid_median_worst_ratio_sequence": float(grid[grid.method == "sequence"]["worst ratio"].median()),
    "grid_share_within_goal_sequence": float(
        (grid[grid.method == "sequence"]["worst ratio"] <= GOAL_RATIO).mean()
    ),
    "grid_share_within_goal_wcme": float((grid[grid.method == "wcme"]["worst ratio"] <= GOAL_RATIO).mean()),
    "talking_face_error_sequence_deg": float(face_errors["sequence"].mean()),
    "talking_face_error_wcme_deg": float(face_errors["wcme"].mean()),
    "talking_face_error_forehead_deg": float(face_errors["forehead"].mean()),
    "talking_face_error_prior_deg": float(face_errors["prior_90"].mean()),
    "talking_face_error_sequence_least_squares_deg": float(face_errors["sequence_least_squares"].mean()),
    "talking_face_max_error_sequence_deg": float(face_errors["sequence"].max()),
    "talking_face_max_error_wcme_deg": float(face_errors["wcme"].max()),
    "min_points_over_floor_synthetic": float(
        min(
            (out_of_plane.xs("sequence", level="method")[("min points used", "")] / synthetic_floor).min(),
            (in_plane.xs("sequence", level="method")[("min points used", "")] / synthetic_floor).min(),
        )
    ),
    "min_points_over_floor_talking_face": float(face_results["sequence"].n_rigid.min() / face_floor),
}


workbook.print_headline(headline)

# %%
design_constants = dict(
    prior_percent=round(100 * PRIOR_SHARE),
    bands_mm=list(BANDS_MM),
    grid_frames=int(design.n_frames),
    grid_burst_frames=int(design.deform_frames),
    grid_percent_low=round(100 * min(GRID_FRACTIONS)),
    grid_percent_high=round(100 * max(GRID_FRACTIONS)),
    grid_percent_hard=round(100 * GRID_FRACTIONS[-2]),
    default_smooth_frames=int(package_defaults["smooth_frames"]),
    n_grid_passes=VARIANT_PASSES,
    goal_excess_percent=round(100 * (GOAL_RATIO - 1)),
)
measurements.record("beyond_sequence", **headline, **design_constants)

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "beyond_sequence",
    """
* **Options, chosen by the rule on the tuning seeds**: {chosen_options} (worst ratio to the
  oracle {tuning_worst_ratio_chosen:.3g} there; the package defaults follow the rule:
  {rule_matches_defaults}).
* **Default model, out-of-plane offsets (test seeds)**: per-frame WCME's mean rot x error is
  {out_of_plane_mean_rot_x_ratio_wcme:.2f}x the oracle's and its max {out_of_plane_max_rot_x_ratio_wcme:.2f}x;
  `estimate_sequence` brings them to {out_of_plane_mean_rot_x_ratio_sequence:.2f}x and
  {out_of_plane_max_rot_x_ratio_sequence:.2f}x. The worst of the six ratios over the seeds is
  {out_of_plane_worst_ratio_sequence:.2f} (WCME {out_of_plane_worst_ratio_wcme:.2f}, the {prior_percent} % prior
  {out_of_plane_worst_ratio_prior:.2f}); the goal is {goal_ratio:.2g}. The excess sits in the frames where
  a burst of deformation grows or fades through a few millimetres: the mean error is
  {band_ratio_sequence_2_5mm:.2f}x the oracle's at {bands_mm[1]}-{bands_mm[2]} mm and {band_ratio_sequence_5_10mm:.2f}x at
  {bands_mm[2]}-{bands_mm[3]} mm ({band_ratio_sequence_no_smoothing_2_5mm:.2f}x and
  {band_ratio_sequence_no_smoothing_5_10mm:.2f}x without the weight smoothing), against
  {band_ratio_sequence_low:.2f}x below {bands_mm[1]} mm, {band_ratio_sequence_high:.2f}x at {bands_mm[3]}-{bands_mm[4]} mm and
  {band_ratio_sequence_rest:.2f}x at rest. In those frames the points of the fading band are
  displaced by only one or two noise levels while the handles are not yet far off, and the
  selection keeps some of them.
* **In-plane offsets**: worst ratio {in_plane_worst_ratio_sequence:.2f} (WCME
  {in_plane_worst_ratio_wcme:.2f}). Here per-frame WCME already beats the oracle on rot x, because it
  keeps the flexible points at rest; the sequence method gives part of that up.
* **Robustness grid** ({grid_frames}-frame sequences, {grid_percent_low}-{grid_percent_high} % flexible): the worst ratio of the sequence method
  over all seeds and fractions is {grid_worst_ratio_sequence_out_of_plane:.2f} (out of plane) and
  {grid_worst_ratio_sequence_in_plane:.2f} (in plane), against {grid_worst_ratio_wcme_out_of_plane:.2f}
  and {grid_worst_ratio_wcme_in_plane:.2f} for WCME; {grid_share_within_goal_sequence:.0%} of its runs
  are within the goal (WCME {grid_share_within_goal_wcme:.0%}). Far from the goal at {grid_percent_hard}-{grid_percent_high} %
  flexible out of plane. Part of the reason is the default smoothing window: these bursts last {grid_burst_frames}
  frames and the {default_smooth_frames}-frame window blurs them; without smoothing the worst ratio is
  {grid_worst_ratio_no_smoothing_out_of_plane:.2f} (out of plane) and
  {grid_worst_ratio_no_smoothing_in_plane:.2f} (in plane), with {n_grid_passes} passes and no smoothing
  {grid_worst_ratio_3_passes_out_of_plane:.2f} and {grid_worst_ratio_3_passes_in_plane:.2f}. The window
  is in frames and suits deformations much slower than it; these variants are shown, not adopted.
  Another part is the max over only {grid_frames} frames: a single frame's error is noisy, and a method whose
  point set differs slightly from the oracle's differs from it by more than {goal_excess_percent} % in single frames.
* **Talking face**: mean head-rotation error {talking_face_error_sequence_deg:.3g}° against
  {talking_face_error_wcme_deg:.3g}° for per-frame WCME and {talking_face_error_forehead_deg:.3g}° for
  the forehead fit (the {prior_percent} % prior: {talking_face_error_prior_deg:.3g}°). With a plain
  least-squares final fit it would be {talking_face_error_sequence_least_squares_deg:.3g}°: the few
  deforming points the denoised selection keeps ruin an untrimmed fit.
* **No collapse**: the fewest points used are {min_points_over_floor_synthetic:.2g}x the floor on the
  synthetic tests and {min_points_over_floor_talking_face:.2g}x on the talking face (never below the floor:
  the chosen set is a WCME rigid set, which keeps its floor).
""",
)

# %%
workbook.print_versions()
