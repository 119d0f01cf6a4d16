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
# # Beyond the paper: how robust is WCME, and against what?
#
# **What the paper claims.** WCME separates rigid head motion from facial
# deformation without being told which points are rigid (section 2.1), and on
# one synthetic sequence (section 2.2, Table 1, Fig. 3b–4) it recovers the
# motion to hundredths of a degree. The paper tests a single setting (about
# half the vertices flexible, σ = 1 mm noise) and compares WCME with nothing
# but a predefined point set (Fig. 5a).
#
# **What we ask here.** How does WCME fare when that setting changes, one
# factor at a time, against the estimators one would otherwise reach for?
#
# * factors: the share of flexible vertices (10–80 %), the noise σ
#   (0.1–3 mm), the peak deformation (none to 5 cm), and WCME's own weight
#   power p ∈ {1, 2, 4, 8} with each solver (closed form, and the paper's
#   linearised one with two Gauss-Newton passes);
# * methods: WCME; least squares on all points; on the truly rigid vertices
#   (the **oracle**, known only for synthetic data); on a **predefined set**
#   (the top 8 of 31 grid rows, 168 vertices, a forehead: truly rigid up to
#   74 % flexible rows, overlapping the flexible part beyond); IRLS with
#   Huber and with Tukey weights; RANSAC; least trimmed squares (LTS, half
#   the points kept);
# * scores: rotation and translation error against the truth, their ratio to
#   the oracle's on the same sequence, precision and recall of the vertices
#   each method classed rigid, iterations, and a **breakdown point**.
#
# Definitions (all parameters of `wcme.robustness`):
#
# * a vertex is **truly rigid in a frame** when its deformation there is at
#   most 1 mm (the paper's σ); vertices of the rigid part always are, a
#   flexible vertex is while it is at rest or where the deformation has faded
#   out. Precision: the share of the vertices a method kept that are truly
#   rigid; recall: the share of the truly rigid ones it kept (pooled over all
#   frames and vertices of a sequence);
# * the **breakdown point** of a method: the smallest swept flexible
#   fraction at which its median rotation error leaves the oracle's
#   neighbourhood, i.e. exceeds `NEIGHBOURHOOD` times the oracle's (3 by
#   default, since WCME is already at 2–2.5× at the paper's setting; the
#   sensitivity to this choice is shown below).
#
# The sequences are the package's synthetic test (`wcme.synthetic`): a
# face-sized 0.2 × 0.3 m model of 651 vertices, ±10° / ±1 cm sine motion, a
# thin-plate-spline deformation pulled by two "mouth corner" handles and
# pinned to the rigid part, so it fades out towards it. Within a replicate
# every setting gets the same noise draw (common random numbers).

# %%
import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from wcme import measurements, plotting, robustness, workbook

RANDOM_SEED = 6
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %% [markdown]
# ## Parameters
#
# The default study is sized to run in under a minute here: 5 seeds of 24
# frames (two rest and two deformation periods of 6 frames; more seeds of
# fewer frames, since much of the spread is between sequences: the noisy
# reference biases all frames of a sequence alike), RANSAC with 50 minimal
# sets and LTS with 3 random starts per frame. `FULL_STUDY = True`
# runs 10 seeds of 200 frames on finer grids with the baselines' default sizes
# (of the order of an hour here; set `SHOW_PROGRESS = True` for a progress bar).

# %%
FULL_STUDY = False
SHOW_PROGRESS = False
NEIGHBOURHOOD = 3.0  # a method is "near the oracle" while its error is at most this many times the oracle's
NEIGHBOURHOODS = (1.5, 2.0, 3.0, 5.0)  # for the sensitivity of the breakdown point

design = robustness.full_design() if FULL_STUDY else robustness.quick_design()

# %%
# NBVAL_CHECK_OUTPUT
print(
    f"{design.n_sequences} sequences: {design.n_seeds} seeds × {len(design.settings())} settings, "
    f"{design.n_frames} frames each ({design.rest_frames} rest / {design.deform_frames} deforming)"
)
print("flexible fractions:", design.flexible_fractions)
print("noise σ [mm]:", [1000 * n for n in design.noises])
print("peak deformation [mm]:", [1000 * d for d in design.max_deformations])
print("powers:", design.powers, "solvers:", design.solvers)

# %% [markdown]
# ## Run the study
#
# Every method is fitted to every sequence and scored against the truth; one
# row per factor, value, seed and method.

# %%
runs = robustness.run_study(rng, design, progress=SHOW_PROGRESS)
summary = robustness.summarise(runs)

# %%
workbook.save_table(robustness.rounded(summary), "beyond_robustness", index=False)

# %% [markdown]
# ## Error relative to the oracle, one factor at a time
#
# Lines are medians over the seeds, bands their full range. Below 1 a method
# beats the least-squares fit on the truly rigid vertices; the dotted line is
# the neighbourhood used for the breakdown point.

# %%
METHOD_STYLE = {
    "wcme": dict(color=plotting.COLORS["wcme"], lw=2.5),
    "wcme_linearised": dict(color=plotting.COLORS["wcme"], ls="--", lw=1.5),
    "all_points": dict(color=plotting.COLORS["all_points"]),
    "oracle": dict(color=plotting.COLORS["oracle"], lw=1),
    "predefined": dict(color=plotting.COLORS["predefined"]),
    "irls_huber": dict(color=plotting.COLORS["huber"]),
    "irls_tukey": dict(color=plotting.COLORS["tukey"], ls="--"),
    "ransac": dict(color=plotting.COLORS["ransac"]),
    "lts": dict(color=plotting.COLORS["lts"], lw=2),
}
SWEEPS = ("flexible_fraction", "noise", "max_deformation")


def draw_sweep(ax, factor, metric, *, methods=robustness.METHODS, band=True):
    """Median (line) and range over seeds (band) of one metric along one factor's sweep."""
    label, scale = robustness.FACTORS[factor]
    medians = robustness.sweep(summary, factor, metric)
    lows, highs = (robustness.sweep(summary, factor, metric, stat) for stat in ("min", "max"))
    x = medians.index.to_numpy() * scale
    for method in (m for m in methods if m in medians.columns):
        ax.plot(
            x,
            medians[method],
            marker="o",
            ms=3,
            label=robustness.METHOD_LABELS[method],
            **METHOD_STYLE[method],
        )
        if band:
            ax.fill_between(
                x, lows[method], highs[method], color=METHOD_STYLE[method]["color"], alpha=0.12, lw=0
            )
    ax.axvline(robustness.PAPER_SETTING[factor] * scale, color="0.6", lw=0.8, ls="-.")
    ax.set_xlabel(label)


# %%
fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
for ax, factor in zip(axes.flat, SWEEPS):
    draw_sweep(ax, factor, "rot_ratio")
    ax.axhline(1, color="k", lw=0.8)
    ax.axhline(NEIGHBOURHOOD, color="k", lw=0.8, ls=":")
    plotting.decorate(ax, ylabel="rotation error / oracle's", yscale="log", legend=False)
axes[0, 1].set_xscale("log")
axes[0, 0].set_title("(a) share of flexible vertices")
axes[0, 1].set_title("(b) noise")
axes[1, 0].set_title("(c) deformation amplitude")
ax = axes[1, 1]
power_ratio = robustness.sweep(summary, "power", "rot_ratio")
power_low = robustness.sweep(summary, "power", "rot_ratio", "min")
power_high = robustness.sweep(summary, "power", "rot_ratio", "max")
width = 0.38
for offset, method in zip((-width / 2, width / 2), ("wcme", "wcme_linearised")):
    position = np.arange(len(power_ratio)) + offset
    ax.bar(
        position,
        power_ratio[method],
        width,
        color=METHOD_STYLE[method]["color"],
        alpha=1.0 if method == "wcme" else 0.5,
        label=robustness.METHOD_LABELS[method],
    )
    ax.errorbar(
        position,
        power_ratio[method],
        yerr=[power_ratio[method] - power_low[method], power_high[method] - power_ratio[method]],
        fmt="none",
        ecolor="k",
        lw=0.8,
        capsize=3,
    )
ax.set_xticks(np.arange(len(power_ratio)), [f"cos$^{{{p:g}}}$" for p in power_ratio.index])
ax.axhline(1, color="k", lw=0.8)
plotting.decorate(
    ax,
    title="(d) WCME's weight power and solver (paper's setting)",
    xlabel="weight function",
    ylabel="rotation error / oracle's",
    legend=True,
)
handles, labels = axes[0, 0].get_legend_handles_labels()
fig.legend(handles, labels, loc="upper center", ncol=4, bbox_to_anchor=(0.5, 1.03))
fig.suptitle(
    "Rotation error relative to the oracle (median and range over seeds; dash-dot: the paper's setting)",
    y=1.06,
)
fig.tight_layout()
plotting.savefig("beyond_robustness")
# %% [markdown]
# The same medians as numbers (rotation error / oracle's).

# %%
# NBVAL_CHECK_OUTPUT
for factor in (*SWEEPS, "power"):
    print(
        robustness.sweep(summary, factor, "rot_ratio")
        .rename(columns=robustness.METHOD_LABELS)
        .map(lambda v: float(f"{v:.3g}"))
        .to_string(),
        end="\n\n",
    )

# %% [markdown]
# ## Absolute errors
#
# Rotation (top) and translation (bottom) errors, mean over the frames of a
# sequence, median over seeds.

# %%
fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharey="row")
for column, factor in enumerate(SWEEPS):
    draw_sweep(axes[0, column], factor, "rot_error_deg")
    draw_sweep(axes[1, column], factor, "tran_error_mm")
    for ax in axes[:, column]:
        ax.set_yscale("log")
        if factor == "noise":
            ax.set_xscale("log")
axes[0, 0].set_ylabel("mean rotation error [deg]")
axes[1, 0].set_ylabel("mean translation error [mm]")
for ax in axes[0]:
    ax.set_xlabel("")
handles, labels = axes[0, 0].get_legend_handles_labels()
fig.legend(handles, labels, loc="upper center", ncol=4, bbox_to_anchor=(0.5, 1.06))
fig.suptitle("Absolute errors against the truth (median and range over seeds)", y=1.09)
fig.tight_layout()
plotting.savefig("beyond_robustness_errors")
# %% [markdown]
# ## Which vertices each method keeps
#
# Precision and recall of the rigid set against the per-frame truth (a vertex
# is truly rigid while it deforms by at most 1 mm), along the flexible
# fraction and the deformation amplitude. All points and Huber keep every
# vertex (recall 1, precision = the share truly rigid); the oracle keeps only
# the rigid part (precision 1, and its recall falls with the share of
# flexible vertices, which are truly rigid at rest).

# %%
fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharey="row")
for column, factor in enumerate(("flexible_fraction", "max_deformation")):
    draw_sweep(axes[0, column], factor, "rigid_precision", band=False)
    draw_sweep(axes[1, column], factor, "rigid_recall", band=False)
    axes[0, column].set_xlabel("")
axes[0, 0].set_ylabel("precision of the rigid set")
axes[1, 0].set_ylabel("recall of the rigid set")
axes[0, 0].set_title("along the share of flexible vertices")
axes[0, 1].set_title("along the deformation amplitude")
handles, labels = axes[0, 0].get_legend_handles_labels()
fig.legend(handles, labels, loc="upper center", ncol=4, bbox_to_anchor=(0.5, 1.06))
fig.suptitle("Rigid set against the truth (median over seeds)", y=1.09)
fig.tight_layout()
plotting.savefig("beyond_robustness_rigid_set")
# %% [markdown]
# At the paper's setting: precision, recall, share of vertices used,
# iterations per frame and share of frames that converged (medians over
# seeds).

# %%
# NBVAL_CHECK_OUTPUT
paper_setting = summary[
    (summary["factor"] == "noise") & (summary["value"] == robustness.PAPER_SETTING["noise"])
]
columns = [
    "rot_error_deg",
    "rot_ratio",
    "tran_error_mm",
    "rigid_precision",
    "rigid_recall",
    "used_fraction",
    "iterations",
    "converged_fraction",
]
at_paper = (
    paper_setting.set_index("method")[[f"{c}_median" for c in columns]]
    .set_axis(columns, axis=1)
    .rename(index=robustness.METHOD_LABELS)
)
print(at_paper.map(lambda v: float(f"{v:.3g}")).to_string())

# %% [markdown]
# WCME's iterations per frame and convergence by weight power and solver:
# steeper weights need more iterations, and the linearised solver follows the
# closed form iteration by iteration.

# %%
# NBVAL_CHECK_OUTPUT
for metric in ("iterations", "converged_fraction", "rot_error_deg"):
    table = robustness.sweep(summary, "power", metric)[["wcme", "wcme_linearised"]]
    print(metric, "\n", table.map(lambda v: float(f"{v:.3g}")).to_string(), end="\n\n")

# %% [markdown]
# ## Breakdown point
#
# The smallest flexible fraction at which each method's median error leaves
# the oracle's neighbourhood; "none": it never does in the sweep. The ratio
# is not monotone: the oracle itself degrades as the rigid part shrinks, so
# the all-points fit comes back to 5× at 80 %, and a method with an error
# that does not depend on the deformation (the predefined set) is *outside*
# at small fractions, where the oracle has most of the vertices.

# %%
# NBVAL_CHECK_OUTPUT
breakdown = {
    f"≤ {n:g}× oracle": robustness.breakdown_points(summary, neighbourhood=n) for n in NEIGHBOURHOODS
}
breakdown_table = (
    pd.DataFrame(breakdown)
    .rename(index=robustness.METHOD_LABELS)
    .map(lambda v: "none" if math.isnan(v) else f"{100 * v:.0f} %")
)
print(breakdown_table.to_string())

# %%
points = robustness.breakdown_points(summary, neighbourhood=NEIGHBOURHOOD)
largest = max(design.flexible_fractions)
fig, ax = plt.subplots(figsize=(7, 3.6))
order = list(points.index)
values = [100 * (largest + 0.05 if math.isnan(v) else v) for v in points]
bars = ax.barh(range(len(order)), values, color=[METHOD_STYLE[m]["color"] for m in order])
for bar, value in zip(bars, points):
    if math.isnan(value):  # no breakdown: a pale, hatched bar running off the sweep
        bar.set(alpha=0.3, hatch="//")
for position, value in enumerate(points):
    text = "none within the sweep" if math.isnan(value) else f"{100 * value:.0f} %"
    ax.text(values[position] + 1, position, text, va="center", fontsize=9)
ax.set_yticks(range(len(order)), [robustness.METHOD_LABELS[m] for m in order])
ax.invert_yaxis()
plotting.decorate(
    ax,
    title=f"Breakdown: first share with an error above {NEIGHBOURHOOD:g}× the oracle's",
    xlabel="share of flexible vertices [%]",
    xlim=(0, 100 * largest + 25),
)
plotting.savefig("beyond_robustness_breakdown")

# %% [markdown]
# ## A paired check at the paper's setting
#
# With five seeds a two-sided sign test cannot reach p < 0.05, whatever
# the seeds show. The weight powers and WCME against the predefined set are
# therefore compared once more on `PAIRED_SEEDS` sequences at the paper's
# setting alone, every method on the same sequences; the claims ledger
# decides them with sign tests on these pairs.

# %%
PAIRED_SEEDS = 20
paired_design = robustness.quick_design(
    n_seeds=PAIRED_SEEDS,
    flexible_fractions=(robustness.PAPER_SETTING["flexible_fraction"],),
    noises=(robustness.PAPER_SETTING["noise"],),
    max_deformations=(robustness.PAPER_SETTING["max_deformation"],),
    methods=("wcme", "predefined", "oracle"),
)
paired_runs = robustness.run_study(rng, paired_design)


def per_replicate(factor, value, method, metric="rot_error_deg", runs=paired_runs):
    """One metric per replicate (seed), in replicate order: the paired values of a comparison."""
    chosen = runs[(runs.factor == factor) & (runs.value == value) & (runs.method == method)]
    return chosen.sort_values("replicate")[metric].astype(float).tolist()


# %%
# NBVAL_CHECK_OUTPUT
cos2 = per_replicate("power", 2.0, "wcme")
for power in design.powers:
    if power != 2:
        other = per_replicate("power", float(power), "wcme")
        print(
            f"seeds where cos² has the lower error than power {power}: {sum(a < b for a, b in zip(cos2, other))} of {len(cos2)}"
        )
setting = ("noise", robustness.PAPER_SETTING["noise"])
wcme_errors, predefined_errors = per_replicate(*setting, "wcme"), per_replicate(*setting, "predefined")
print(
    f"seeds where WCME beats the predefined set: {sum(a < b for a, b in zip(wcme_errors, predefined_errors))} of {PAIRED_SEEDS}"
)

# %% [markdown]
# ## Record the headline numbers


# %%
def paper_value(method, metric):
    return float(paper_setting.set_index("method").loc[method, f"{metric}_median"])


def finite_or_none(value):
    return None if math.isnan(value) else float(value)


power_ratio_wcme = robustness.sweep(summary, "power", "rot_ratio")["wcme"]

deformation_ratio = robustness.sweep(summary, "max_deformation", "rot_ratio")
solver_gap = robustness.sweep(summary, "power", "rot_error_deg").pipe(
    lambda t: (t["wcme_linearised"] / t["wcme"] - 1).abs().max()
)
measurements.record(
    "beyond_robustness",
    n_seeds=design.n_seeds,
    n_frames=design.n_frames,
    neighbourhood=NEIGHBOURHOOD,
    rigid_tolerance_mm=1000 * design.rigid_tolerance,
    **{f"breakdown_flexible_fraction_{m}": finite_or_none(v) for m, v in points.items()},
    **{f"rot_ratio_paper_setting_{m}": paper_value(m, "rot_ratio") for m in robustness.METHODS},
    wcme_rigid_precision=paper_value("wcme", "rigid_precision"),
    wcme_rigid_recall=paper_value("wcme", "rigid_recall"),
    wcme_iterations=paper_value("wcme", "iterations"),
    wcme_rot_ratio_no_deformation=float(deformation_ratio.loc[0.0, "wcme"]),
    wcme_over_predefined_rot_error=(
        paper_value("wcme", "rot_error_deg") / paper_value("predefined", "rot_error_deg")
    ),
    wcme_best_power=float(power_ratio_wcme.idxmin()),
    n_paired_seeds=PAIRED_SEEDS,
    **{
        f"wcme_rot_error_power{p:g}_per_seed_deg": per_replicate("power", p, "wcme")
        for p in power_ratio_wcme.index
    },
    wcme_rot_error_paper_setting_per_seed_deg=per_replicate(
        "noise", robustness.PAPER_SETTING["noise"], "wcme"
    ),
    predefined_rot_error_paper_setting_per_seed_deg=per_replicate(
        "noise", robustness.PAPER_SETTING["noise"], "predefined"
    ),
    **{f"wcme_rot_ratio_power{p:g}": float(r) for p, r in power_ratio_wcme.items()},
    linearised_vs_closed_form_max_relative_gap=float(solver_gap),
    wcme_rot_error_paper_setting_deg=paper_value("wcme", "rot_error_deg"),
    oracle_rot_error_paper_setting_deg=paper_value("oracle", "rot_error_deg"),
    predefined_rot_error_paper_setting_deg=paper_value("predefined", "rot_error_deg"),
    **{
        f"{end}_{factor}_{label}": float(value)
        for factor in ("flexible_fraction", "noise", "max_deformation")
        for end, position in (("lowest", 0), ("highest", -1))
        for label, value in (
            (
                "value",
                robustness.sweep(summary, factor, "rot_ratio").index[position]
                * robustness.FACTORS[factor][1],
            ),
            ("wcme_rot_ratio", robustness.sweep(summary, factor, "rot_ratio")["wcme"].iloc[position]),
            (
                "all_points_rot_ratio",
                robustness.sweep(summary, factor, "rot_ratio")["all_points"].iloc[position],
            ),
        )
    },
    breakdown_limit=NEIGHBOURHOOD,
)
# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "beyond_robustness",
    """
({n_seeds} seeds of {n_frames} frames, medians over seeds, on the generator's default reading: a
face-sized model with the handle offsets mostly out of its plane, the hard case of
`table1_synthetic_errors`. The spread between seeds is wide, so read the second digit with care;
`FULL_STUDY = True` gives tighter numbers.)

* **At the paper's setting WCME's rotation error is {rot_ratio_paper_setting_wcme:.2f} times the
  oracle's** ({wcme_rot_error_paper_setting_deg:.2g}° against {oracle_rot_error_paper_setting_deg:.2g}°).
  Flexible vertices that move by about the noise level stay in WCME's rigid set: precision
  {wcme_rigid_precision:.2f}, recall {wcme_rigid_recall:.2f}. It is the best automatic method there
  together with LTS ({rot_ratio_paper_setting_lts:.2f}×). The fit on all points, IRLS Huber, IRLS Tukey
  and RANSAC are at {rot_ratio_paper_setting_all_points:.1f}×, {rot_ratio_paper_setting_irls_huber:.1f}×,
  {rot_ratio_paper_setting_irls_tukey:.1f}× and {rot_ratio_paper_setting_ransac:.1f}×: their robust
  scales come from the residuals of the all-points fit, which the deforming half inflates.
* **The predefined forehead set beats WCME at the paper's setting**
  ({predefined_rot_error_paper_setting_deg:.2g}°, {rot_ratio_paper_setting_predefined:.2f}× the oracle;
  WCME / predefined = {wcme_over_predefined_rot_error:.2f}): on this model the paper's "about as good
  as a predefined set" (Fig. 5a) only partly holds.
* **Share of flexible vertices.** WCME is {lowest_flexible_fraction_wcme_rot_ratio:.2f}× the oracle at
  {lowest_flexible_fraction_value:.0f} % flexible and {highest_flexible_fraction_wcme_rot_ratio:.2f}× at
  {highest_flexible_fraction_value:.0f} % (all points {highest_flexible_fraction_all_points_rot_ratio:.2f}×).
  First share above {breakdown_limit:g}× the oracle: WCME {breakdown_flexible_fraction_wcme:.0%}, IRLS
  Huber {breakdown_flexible_fraction_irls_huber:.0%}, RANSAC {breakdown_flexible_fraction_ransac:.0%},
  all points {breakdown_flexible_fraction_all_points:.0%}; LTS none within the sweep.
* **Noise.** At σ = {lowest_noise_value:g} mm WCME is {lowest_noise_wcme_rot_ratio:.2f}× the oracle, at
  {highest_noise_value:g} mm {highest_noise_wcme_rot_ratio:.2f}×: low noise makes the small deformation
  near the rigid part stand out (the all-points fit is {lowest_noise_all_points_rot_ratio:.0f}× at the
  lowest noise).
* **Deformation amplitude.** Without deformation WCME beats the oracle
  ({wcme_rot_ratio_no_deformation:.2f}×) by keeping the flexible vertices; at the largest peak
  ({highest_max_deformation_value:g} mm) it is {highest_max_deformation_wcme_rot_ratio:.2f}×.
* **Weight power and solver.** The ratio is {wcme_rot_ratio_power1:.2f}× with cos,
  {wcme_rot_ratio_power2:.2f}× with cos², {wcme_rot_ratio_power4:.2f}× with cos⁴ and
  {wcme_rot_ratio_power8:.2f}× with cos⁸: in 3-D the steeper weights are slightly better here, within
  the spread over seeds. The linearised solver with two Gauss-Newton passes differs from the closed
  form by at most {linearised_vs_closed_form_max_relative_gap:.1e} (relative) at every power.
""",
)

# %%
workbook.print_versions()
