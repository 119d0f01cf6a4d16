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
# # Fig. 2: line fitting with cos, cos², cos⁴ and cos⁸ weights
#
# **The paper's claim (Fig. 2, section 2.1).** On a line fit with outliers,
# WCME's weights control how much the outliers pull the fit; their pull only
# vanishes where their weight is zero. Measured against a fit that leaves the
# outliers out, cos² (the chosen weight) and cos⁴ reach the lowest error,
# cos⁸ deviates measurably, and cos never reaches the lowest error.
#
# The paper gives neither the data, nor the residual, nor what Fig. 2's x axis
# is. Our choices (all parameters below or of `wcme.linefit`):
#
# * 50 points at even x in [0, 10] on the line y = 0.5 x + 1, Gaussian noise
#   σ = 0.1 in y; 10 of them (20 %) are outliers pushed up by 5–30 σ
#   (arbitrary units);
# * residual: vertical, |y − (a x + b)|, since the paper writes the fit as
#   S = Σ w (y − f(x))²; the perpendicular distance is tried as well;
# * **error measure**: the sum over the 50 sample x positions of the distance
#   between the weighted line and the least-squares line on the inliers only,
#   Σᵢ |Δa xᵢ + Δb| (the paper's "total sum" of the Euclidean distance
#   between the two fits, read point by point at the samples);
# * the weight loop is WCME's own (`wcme.estimator.wcme_weights`): iteration 0
#   fits all points with weight 1, every later iteration re-weights from the
#   previous fit's residuals (cut at twice the mean residual of the rigid
#   points, w = cos^p(π e / 4ē)); **x axis = iteration of that loop**, run
#   until no residual changes (at most 100 iterations);
#   the other reading of the figure, **x axis = the outliers' offset**, with one
#   closed-form re-weighting at fixed offsets, is measured as well (last sections);
#   which power is lowest is decided on paired trials, ties reported and ignored;
# * 400 independent trials; we show medians and interquartile ranges.

# %%
import numpy as np

from wcme import linefit, measurements, plotting, workbook

RANDOM_SEED = 2
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %%
N_TRIALS = 400
N_POINTS = 50
N_OUTLIERS = 10
NOISE = 0.1
OUTLIER_OFFSET = (5.0, 30.0)  # in units of NOISE
N_ITERATIONS = 100
POWERS = linefit.POWERS
POWER_COLORS = {1: "tab:orange", 2: "tab:green", 4: "tab:blue", 8: "tab:purple"}

# %% [markdown]
# ## The paper-like setup: vertical residuals, 10 outliers in 50, iterated

# %%
samples = linefit.make_samples(
    rng,
    n_trials=N_TRIALS,
    n_points=N_POINTS,
    n_outliers=N_OUTLIERS,
    noise=NOISE,
    outlier_offset=OUTLIER_OFFSET,
)
histories = linefit.run_powers(samples, powers=POWERS, residual="vertical", n_iterations=N_ITERATIONS)
curves = linefit.compare_powers(histories)

# %% [markdown]
# How far the loop got: the share of trials whose residuals stopped changing
# before the cap, and how many points the trials end with.

# %%
# NBVAL_CHECK_OUTPUT
for power, history in histories.items():
    converged = np.mean(history.stopped_at < N_ITERATIONS)
    print(
        f"cos^{power}: {converged:.0%} converged, median iterations {np.median(history.stopped_at):.0f}, "
        f"median rigid points at the end {np.median(history.n_rigid[-1]):.0f} of {N_POINTS}"
    )

# %% [markdown]
# The figure: (a) one trial, (b) the error over the weight loop, (c) how many
# points stay rigid, (d) why the rigid set keeps shrinking (explained below).

# %%
trial = 0
cuts = linefit.scale_rule_cutoffs((1, 2, 3), n_iterations=30)
share_3d = linefit.rigid_share_3d(rng, n_iterations=30)
no_outliers = linefit.weight_loop(
    linefit.make_samples(rng, n_trials=N_TRIALS, n_points=N_POINTS, n_outliers=0, noise=NOISE),
    power=2,
    n_iterations=30,
)

# %%
fig = plotting.line_fitting_figure(
    samples,
    histories,
    curves,
    no_outliers=no_outliers,
    share_3d=share_3d,
    cuts=cuts,
    power_colors=POWER_COLORS,
    trial=trial,
    n_iterations=N_ITERATIONS,
    n_outliers=N_OUTLIERS,
)
plotting.savefig("fig02_line_fitting", fig)

# %% [markdown]
# The median error at the stages of the loop (units of y, summed over the 50
# sample positions): the all-points fit, one re-weighting, the lowest point of
# the median curve and where it is, and the end of the loop.

# %%
# NBVAL_CHECK_OUTPUT
summary = linefit.summarise_curves(curves)
print(workbook.rounded(summary, 3).to_string())

# %% [markdown]
# At the end of the loop the differences between cos, cos² and cos⁴ are small
# against the trial-to-trial spread: the share of the (paired) trials in which
# the row's power ends with a lower error than the column's (equal errors,
# up to round-off, count for neither: often both loops end on the same two
# points).

# %%
# NBVAL_CHECK_OUTPUT
print("end of the loop:")
print(linefit.win_shares(histories).round(2).to_string())
print("after one re-weighting:")
print(linefit.win_shares(histories, iteration=1).round(2).to_string())

# %% [markdown]
# ## Why the error grows again: the scale rule on 1-D residuals
#
# WCME cuts a point when its residual is at least twice the mean residual of
# the rigid points. For a line the residual is one number per point, and the
# absolute value of 1-D Gaussian noise, |r|, has its density's **mode at
# zero**: below any cut c the density falls, so the mean of the kept points is
# always less than c/2, and the next cut 2ē is lower than the last. On pure
# noise the cut sinks without end (panel d, solid). For a 3-D residual norm
# the density grows like e² near zero, so for a small cut the kept mean is
# near 3c/4 and the next cut is *higher*: the rule settles at a fixed point.
# Refitting the line to the shrinking set lowers the kept residuals further,
# so the real loop falls faster than panel (d): the set shrinks until the line
# passes through two points (panel c), and the error against the inlier fit
# grows again (panel b). On the 3-D test model without deformation, the same
# estimator keeps about 98 % of the vertices from the second iteration on.

# %%
# NBVAL_CHECK_OUTPUT
for k in (1, 2, 3):
    part = cuts[cuts.dimensions == k].set_index("iteration")
    print(
        f"{k}-D: cut after 1, 5, 30 iterations = "
        + ", ".join(f"{part.cut[i]:.3f}" for i in (1, 5, 30))
        + f" σ (keeps {part.kept[30]:.1%} of noise points); "
        f"fixed point {linefit.fixed_point_cut(k):.3f} σ"
    )
print(f"3-D WCME on the rigid test model: {share_3d.kept.iloc[-1]:.1%} of vertices rigid after 30 iterations")
print(
    f"line without outliers: median {np.median(no_outliers.n_rigid[-1]):.0f} of {N_POINTS} points rigid "
    "after 30 iterations"
)

# %% [markdown]
# ## Does the paper's ordering hold? Other setups
#
# The same experiment with 5, 10 and 20 outliers of 50, vertical and
# perpendicular residuals, after one re-weighting and at the end of the loop.
# `paper_ordering` is True when the better of cos² and cos⁴ beats both cos
# and cos⁸.

# %%
setup_curves = linefit.compare_setups(
    rng,
    outlier_counts=(5, 10, 20),
    n_iterations=N_ITERATIONS,
    n_trials=N_TRIALS,
    n_points=N_POINTS,
    noise=NOISE,
    outlier_offset=OUTLIER_OFFSET,
)
setups = linefit.ordering_table(setup_curves)
workbook.save_table(setups, "fig02_line_fitting_setups", float_format="%.5g")

# %%
# NBVAL_CHECK_OUTPUT
print(workbook.rounded(setups, 3).to_string())

# %%
fig = plotting.line_fitting_setups_figure(
    setup_curves, power_colors=POWER_COLORS, n_points=N_POINTS, n_iterations=N_ITERATIONS
)
plotting.savefig("fig02_line_fitting_setups", fig)

# %% [markdown]
# ## The ordering decided on paired trials, ties reported
#
# Medians hide that at the end of the loop many paired trials **tie**: two
# powers end on the same points with the same line. We count, for every
# pair of powers, the trials each wins, and the ties; the ordering is then
# decided on the untied trials only (a power beats another when it wins
# most of the trials where they differ; two-sided sign test beside it).
# `worst win share` is cos²'s lowest share of untied wins against any other
# power: above 0.5 it beats all of them. Seeds: the 400 trials in 4 blocks
# of 100 independent draws, each judged on its own.

# %%
N_BLOCKS = 4
end_errors = {p: histories[p].error[-1] for p in POWERS}
pairs_end = linefit.paired_comparison(end_errors)
blocks = np.array_split(np.arange(N_TRIALS), N_BLOCKS)
end_block_shares = [linefit.worst_win_share({p: e[b] for p, e in end_errors.items()}) for b in blocks]

# %%
# NBVAL_CHECK_OUTPUT
print(pairs_end[pairs_end.a == 2].round(3).to_string(index=False))
print(
    f"order on untied trials: {linefit.paired_order(end_errors)}; cos^2's worst win share "
    f"{linefit.worst_win_share(end_errors):.2f}; per block of 100: "
    + ", ".join(f"{v:.2f}" for v in end_block_shares)
)

# %% [markdown]
# ## The second reading: the outliers' offset on the x axis
#
# Fig. 2's x axis may instead be the outliers' offset: every outlier
# displaced by exactly the same amount (3-30 σ), the all-points fit
# re-weighted once in closed form, each power on the same samples.

# %%
OFFSETS = (3.0, 5.0, 10.0, 20.0, 30.0)
offset_table = linefit.offset_reading(
    rng, OFFSETS, n_trials=N_TRIALS, n_points=N_POINTS, n_outliers=N_OUTLIERS, noise=NOISE
)
offset_summary = offset_table.groupby(["offset_sigma", "power"]).error.median().unstack("power")
offset_shares = {
    k: linefit.worst_win_share(linefit.errors_by_power(offset_table, offset_sigma=k)) for k in OFFSETS
}
offset_orders = {
    k: linefit.paired_order(linefit.errors_by_power(offset_table, offset_sigma=k)) for k in OFFSETS
}
offset_ties = {
    k: float(
        linefit.paired_comparison(linefit.errors_by_power(offset_table, offset_sigma=k)).tied_share.max()
    )
    for k in OFFSETS
}
pooled = linefit.errors_by_power(offset_table)
offset_block_errors = [
    {
        p: offset_table[(offset_table.power == p) & offset_table.trial.isin(b)]
        .sort_values(["offset_sigma", "trial"])
        .error.to_numpy()
        for p in POWERS
    }
    for b in blocks
]
offset_block_shares = [linefit.worst_win_share(errors) for errors in offset_block_errors]

# %%
# NBVAL_CHECK_OUTPUT
print("median error after one re-weighting, by offset [sigma] and power:")
print(workbook.rounded(offset_summary, 3).to_string())
for k in OFFSETS:
    print(
        f"offset {k:g} sigma: {offset_orders[k]}; cos^2's worst win share {offset_shares[k]:.2f}; "
        f"largest tied share {offset_ties[k]:.0%}"
    )

# %%
fig = plotting.line_fitting_readings_figure(
    offset_summary,
    end_share=linefit.worst_win_share(end_errors),
    offset_shares=offset_shares,
    power_colors=POWER_COLORS,
)
plotting.savefig("fig02_line_fitting_readings", fig)

# %% [markdown]
# The headline numbers for the claims ledger (paper-like setup: vertical
# residuals, 10 outliers of 50, the loop run to its end).

# %%
final = summary["final"]
measurements.record(
    "fig02_line_fitting",
    **{f"final_error_cos{p}": final[p] for p in POWERS},
    best_power=int(final.idxmin()),
    **{f"single_reweighting_error_cos{p}": summary.loc[p, "single_reweighting"] for p in POWERS},
    single_reweighting_best_power=int(summary["single_reweighting"].idxmin()),
    **{f"lowest_error_cos{p}": summary.loc[p, "lowest"] for p in POWERS},
    lowest_error_best_power=int(summary["lowest"].idxmin()),
    lowest_error_min=float(summary["lowest"].min()),
    final_median_rigid_points=float(summary["final_rigid_points"].min()),
    final_cos2_beats_cos1_share=float(linefit.win_shares(histories).loc[2, 1]),
    final_cos2_beats_cos8_share=float(linefit.win_shares(histories).loc[2, 8]),
    cut_fixed_point_3d_sigma=linefit.fixed_point_cut(3),
    n_trials=N_TRIALS,
    n_outliers=N_OUTLIERS,
    n_points=N_POINTS,
)

# %% [markdown]
# For the claims ledger: the paired comparisons at the end of the loop, cos²'s wins and losses
# (untied trials) against each other power, from which its sign test is computed.

# %%
measurements.record(
    "fig02_line_fitting",
    end_worst_win_share=linefit.worst_win_share(end_errors),
    end_worst_win_share_per_block=end_block_shares,
    end_paired_order=linefit.paired_order(end_errors),
    end_tied_share_cos2_cos1=float(pairs_end.query("a == 2 and b == 1").tied_share.iloc[0]),
    end_tied_share_cos2_cos8=float(pairs_end.query("a == 2 and b == 8").tied_share.iloc[0]),
    end_win_share_cos2_cos1=float(pairs_end.query("a == 2 and b == 1").win_share.iloc[0]),
    end_wins_losses_cos2=linefit.wins_losses(end_errors),
    end_wins_losses_cos2_per_block=[
        linefit.wins_losses({p: e[b] for p, e in end_errors.items()}) for b in blocks
    ],
    lowest_wins_losses_cos2=linefit.wins_losses(
        {p: histories[p].error[int(summary.loc[p, "lowest_at"])] for p in POWERS}
    ),
    n_blocks=N_BLOCKS,
    trials_per_block=N_TRIALS // N_BLOCKS,
)

# %% [markdown]
# The same for the second reading (the outliers' offset on the x axis).

# %%
measurements.record(
    "fig02_line_fitting",
    offset_wins_losses_cos2=linefit.wins_losses(pooled),
    offset_wins_losses_cos2_per_block=[linefit.wins_losses(errors) for errors in offset_block_errors],
    offset_worst_win_share=linefit.worst_win_share(pooled),
    offset_worst_win_share_per_block=offset_block_shares,
    offset_worst_win_share_by_offset={f"{k:g}": v for k, v in offset_shares.items()},
    offset_paired_order=linefit.paired_order(pooled),
    offset_orders={f"{k:g}": v for k, v in offset_orders.items()},
    offset_min_sigma=min(OFFSETS),
    offset_max_sigma=max(OFFSETS),
)

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "fig02_line_fitting",
    """
* **Two readings of Fig. 2, opposite answers.** Read with the iteration of the weight loop on the
  x axis and judged at its end (the paper's stopping rule), the medians put cos² lowest (best power
  {best_power}), but many paired trials tie: cos² and cos end on the same line in
  {end_tied_share_cos2_cos1:.0%} of the trials, cos² and cos⁸ in {end_tied_share_cos2_cos8:.0%}.
  Ignoring ties, the paired order is {end_paired_order}, and cos²'s lowest win share against any
  other power is {end_worst_win_share:.2f} (per block of {trials_per_block} trials:
  {end_worst_win_share_per_block[0]:.2f}, {end_worst_win_share_per_block[1]:.2f},
  {end_worst_win_share_per_block[2]:.2f}, {end_worst_win_share_per_block[3]:.2f}).
* Read with the **outliers' offset on the x axis** ({offset_min_sigma:g}-{offset_max_sigma:g} σ, one
  closed-form re-weighting, fixed offsets), the paired order over all offsets is
  {offset_paired_order}, and cos²'s lowest win share is {offset_worst_win_share:.2f}.
* **The weight loop does not settle at its best fit.** The lowest median error along the loop is
  {lowest_error_min:.2f}; the loop ends at {final_error_cos2:.2f} (cos²) to {final_error_cos8:.2f}
  (cos⁸), while the rigid set shrinks to about {final_median_rigid_points:.0f} points. WCME's cut at
  twice the mean residual has a fixed point for 3-D residual norms ({cut_fixed_point_3d_sigma:.2f} σ)
  but none for 1-D residuals, whose absolute values have their density's mode at zero.
""",
)

# %%
workbook.print_versions()
