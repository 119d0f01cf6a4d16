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

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from wcme import measurements, plotting, synthetic, workbook

RANDOM_SEED = 1
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()
pd.set_option("display.width", 160)

# %% [markdown]
# # Table 1: rotation and translation errors on the synthetic test
#
# **The paper's claim (Table 1, section 2.2).** On its synthetic sequence
# (section 2.2, Fig. 3) WCME recovers the head pose with mean absolute errors
# of about 0.01° per rotation axis (0.012, 0.013, 0.009°) and 0.06–0.07 mm
# per translation axis, and maxima of 0.04–0.07° and 0.25–0.32 mm.
#
# We run WCME (closed-form and the paper's linearised solver) and every
# baseline on several noise draws of our version of that sequence
# (`wcme.synthetic`; 0.2 × 0.3 m face-sized model, thin-plate-spline
# deformation pinned to the rigid part, peak 2 cm, σ = 1 mm), report mean
# and max absolute errors beside the paper's, and ask the question the issue
# poses: is WCME within 1.3× of a least-squares fit on the truly rigid
# vertices (the "oracle") on every row? Then we show why not, and how the
# answer depends on choices the paper does not state.

# %% [markdown]
# ## Parameters
#
# RANSAC and LTS are slow (about 30 ms per frame each), so in the quick run
# they are scored on the first seed only and on every 10th frame (40 frames);
# their mean is then an unbiased estimate and their max a lower bound. Set
# `FULL_RUN = True` for 10 seeds with every method on every frame (a few
# minutes).

# %%
FULL_RUN = False
N_SEEDS = 10 if FULL_RUN else 3
SLOW_METHODS = ("ransac", "lts")
SEEDS_BY_METHOD = {} if FULL_RUN else {method: 1 for method in SLOW_METHODS}
FRAME_STEP_BY_METHOD = {} if FULL_RUN else {method: 10 for method in SLOW_METHODS}
SEQUENCE_OPTIONS = {}  # the generator's documented defaults
RATIO_LIMIT = 1.3  # the criterion: WCME within 1.3x of the oracle
GAP_FRAME_STEP = 1 if FULL_RUN else 4  # frames for the solver comparison
SENSITIVITY_FRAMES = 200  # two rest and two deformation periods per variant

# %%
runs = synthetic.table1_runs(rng, n_seeds=N_SEEDS, seeds_by_method=SEEDS_BY_METHOD,
                             frame_step_by_method=FRAME_STEP_BY_METHOD, **SEQUENCE_OPTIONS)
summary = synthetic.summarise_runs(runs)

# %%
# NBVAL_CHECK_OUTPUT
print(f"{N_SEEDS} seeds of "
      f"{runs.n_frames.max()} frames; RANSAC and LTS: {runs[runs.method == 'ransac'].seed.nunique()} "
      f"seed(s) of {runs[runs.method == 'ransac'].n_frames.max()} frames")

# %% [markdown]
# WCME frames that reached the iteration cap (100) before their residuals
# settled (counted over all seeds; not checked by nbval, since whether a
# frame ends a hair above or below the tolerance may differ between
# machines):

# %%
print(int(runs[runs.method == "wcme"].not_converged.sum() / 2))

# %% [markdown]
# ## Table 1, ours beside the paper's
#
# Mean over seeds of each sequence's mean and max absolute error (sd over
# seeds beside it), the ratio to the paper's value, and the ratio to the
# oracle's.

# %%
table1 = synthetic.table1_beside_paper(summary)
workbook.save_table(table1.set_axis([f"{statistic} {name}" for statistic, name in table1.columns], axis=1),
                    "table1_synthetic_errors", float_format="%.6g")

# %%
# NBVAL_CHECK_OUTPUT
print(table1.map(lambda v: f"{v:.3g}").to_string())

# %% [markdown]
# Is WCME within 1.3× of the truly-rigid fit on every row?

# %%
# NBVAL_CHECK_OUTPUT
ratios = table1[[("mean", "ours / oracle"), ("max", "ours / oracle")]].droplevel(1, axis=1)
within = ratios <= RATIO_LIMIT
print(ratios.round(2).assign(**{"mean ok": within["mean"], "max ok": within["max"]}).to_string())
print(f"rows within {RATIO_LIMIT}x of the oracle: mean {within['mean'].sum()} of 6, "
      f"max {within['max'].sum()} of 6")

# %% [markdown]
# ## Every baseline, and the linearised solver
#
# The same table for every method: mean (top) and max (bottom) absolute
# error, mean over the seeds each method ran on.

# %%
methods_mean = synthetic.methods_table(summary, statistic="mean")
methods_max = synthetic.methods_table(summary, statistic="max")
methods_csv = summary.reset_index()
workbook.save_table(methods_csv, "table1_synthetic_errors_methods", index=False, float_format="%.6g")

# %%
# NBVAL_CHECK_OUTPUT
print("mean absolute error")
print(methods_mean.map(lambda v: f"{v:.3g}").to_string())
print("\nmax absolute error")
print(methods_max.map(lambda v: f"{v:.3g}").to_string())

# %% [markdown]
# The paper's linearised rotation with Gauss-Newton passes against the
# closed-form solve, inside the full WCME loop: the largest rotation gap over
# the frames (every 4th frame of one sequence in the quick run).

# %%
gap_sequence = synthetic.make_sequence(rng, **SEQUENCE_OPTIONS)
gap_sequence = gap_sequence.select_frames(slice(None, None, GAP_FRAME_STEP))
gaps = synthetic.solver_gaps_deg(gap_sequence, passes=(1, 2, 3))

# %%
# NBVAL_CHECK_OUTPUT
ROUND_OFF_DEG = 1e-8  # gaps below this are floating-point noise and differ between machines
for passes, gap in gaps.items():
    shown = f"{gap:.1e} deg" if gap >= ROUND_OFF_DEG else f"below {ROUND_OFF_DEG:.0e} deg (round-off)"
    print(f"{passes} Gauss-Newton pass(es): max gap to the closed form {shown} over "
          f"{gap_sequence.n_frames} frames")

# %% [markdown]
# ## Why WCME is not within 1.3× of the oracle here
#
# One sequence, three estimators, frame by frame: the rotation error against
# the deformation amplitude, which vertices WCME keeps, and what keeping them
# costs.

# %%
sequence = synthetic.make_sequence(rng, **SEQUENCE_OPTIONS)
results = synthetic.run_methods(sequence, ("wcme", "oracle", "all_points"))
model_params = sequence.params
per_frame = synthetic.frame_errors(sequence, results)
by_amplitude = synthetic.mean_by_amplitude(per_frame)
composition = synthetic.rigid_set_composition(sequence, results["wcme"], edges_in_noise=(1, 3, 5, 10))
kept = synthetic.kept_share_by_offset(sequence, results["wcme"])
localised = dict(kernel="gaussian", epsilon=20.0, degree=-1)
bump_sequence = synthetic.make_sequence(np.random.default_rng(RANDOM_SEED),
                                       **{**SEQUENCE_OPTIONS, **localised})
bump_errors = synthetic.frame_errors(bump_sequence, synthetic.run_methods(bump_sequence, ("wcme", "oracle")))
offset_fits = {
    "pinned thin-plate spline (default)": synthetic.small_offset_fits(sequence),
    "pinned Gaussian bump (ε = 20/m)": synthetic.small_offset_fits(bump_sequence),
}

# %% [markdown]
# Mean rotation error (angle of the residual rotation, degrees) by band of
# deformation amplitude:

# %%
# NBVAL_CHECK_OUTPUT
print(by_amplitude.round(3).to_string())

# %%
fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
names = {"wcme": "WCME", "oracle": "truly rigid vertices (oracle)", "all_points": "all points"}
ax = axes[0, 0]
for name in ("all_points", "oracle", "wcme"):
    ax.plot(per_frame.index, per_frame[name], color=plotting.COLORS[name], lw=0.8 if name != "wcme" else 1.2,
            label=names[name], zorder=3 if name == "wcme" else 2)
plotting.deformation_axis(ax, per_frame.index, per_frame.amplitude_mm)
plotting.decorate(ax, title="(a) rotation error per frame", xlabel="frame",
                  ylabel="rotation error [deg]", yscale="log")
ax.legend(fontsize=8, loc="upper left")

ax = axes[0, 1]
deformed = per_frame.amplitude_mm > 0
for name, label in names.items():
    ax.scatter(per_frame.amplitude_mm[deformed], per_frame[name][deformed], s=8,
               color=plotting.COLORS[name], label=label)
plotting.decorate(ax, title="(b) error against amplitude (deformed frames)",
                  xlabel="deformation amplitude [mm]", ylabel="rotation error [deg]", yscale="log",
                  legend=False)
ax.legend(fontsize=8, loc="upper right")

ax = axes[0, 2]
columns = [c for c in composition.columns if c.endswith("used") and c != "used"]
colours = [plotting.COLORS["rigid"], "#fdd0a2", "#fdae6b", "#f16913", "#d94801", "#7f2704"]
ax.stackplot(composition.index, *[composition[c] for c in columns], labels=columns, colors=colours)
ax.axhline(sequence.rigid_mask.sum(), color="k", ls="--", lw=1, label="truly rigid vertices")
plotting.deformation_axis(ax, composition.index, composition.amplitude_mm, fill=False, lw=1)
plotting.decorate(ax, title="(c) vertices WCME uses, by offset (σ = 1 mm)", xlabel="frame",
                  ylabel="vertices used", legend=False)
ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.12))

ax = axes[1, 0]
centres = (kept.low_mm + kept.high_mm) / 2
ax.step(kept.high_mm, kept.kept_share, where="pre", color=plotting.COLORS["wcme"])
ax.scatter(centres, kept.kept_share, s=10, color=plotting.COLORS["wcme"])
plotting.decorate(ax, title="(d) flexible vertices WCME keeps, by their offset",
                  xlabel="offset of the vertex [mm]", ylabel="share kept (deformed frames)",
                  xscale="log", xlim=(0.4, 70))

ax = axes[1, 1]
for (label, table), colour in zip(offset_fits.items(), ("tab:red", "tab:purple")):
    ax.plot(table.threshold_sigma, table.deformed_error_deg, "o-", color=colour, label=label)
ax.axhline(per_frame.loc[deformed, "wcme"].mean(), color="tab:red", ls="--",
           label="WCME, thin-plate spline")
ax.axhline(bump_errors.loc[bump_sequence.deformed, "wcme"].mean(), color="tab:purple", ls="--",
           label="WCME, Gaussian bump")
ax.axhline(per_frame.loc[deformed, "oracle"].mean(), color=plotting.COLORS["oracle"], ls=":",
           label="oracle, thin-plate spline")
plotting.decorate(ax, title="(e) least squares on rigid + flexible offset < k σ",
                  xlabel="k [noise σ]", ylabel="mean rotation error, deformed [deg]")
ax.legend(fontsize=8)

ax = axes[1, 2]
x = np.arange(len(by_amplitude))
for i, (name, label) in enumerate(names.items()):
    ax.bar(x + (i - 1) * 0.27, by_amplitude[name], width=0.27, color=plotting.COLORS[name], label=label)
ax.set_xticks(x, by_amplitude.index, rotation=45, ha="right")
plotting.decorate(ax, title="(f) mean error by amplitude band", xlabel="deformation amplitude",
                  ylabel="mean rotation error [deg]", yscale="log")
fig.suptitle("Why WCME is not within 1.3× of the truly-rigid fit on the default synthetic sequence")
fig.tight_layout()
plotting.savefig("table1_synthetic_errors");

# %% [markdown]
# Reading the figure:
#
# * **(a), (b), (f):** at rest WCME beats the oracle (it keeps all 651
#   vertices, the oracle only 315). While the deformation is small (1–5 mm,
#   one to five noise levels) WCME's error is that of the all-points fit: a
#   coherent offset of a few noise levels is absorbed by the first,
#   all-points fit and the residuals of the two halves look alike, so nothing
#   is cut. From about 5 mm the loop separates the flexible part, but the
#   error stays 2–3× the oracle's.
# * **(c), (d):** what WCME still keeps while deformed: flexible vertices
#   whose offset is below a few noise levels (kept share above 90 % up to
#   4 mm, about half at 6 mm, none beyond 12 mm). With the thin-plate spline
#   pinned to the rigid part, every deformation fades through such offsets
#   next to the rigid part, so some always remain.
# * **(e):** those kept vertices carry the bias: a least-squares fit on the
#   truly rigid vertices plus the flexible ones displaced by less than 5 σ is
#   as wrong as WCME, for our default deformation. For a more local
#   deformation (a pinned Gaussian bump) the same small offsets bias far less.

# %%
# NBVAL_CHECK_OUTPUT
deformed_frames = sequence.deformed
print(f"deformed frames: WCME {per_frame.wcme[deformed_frames].mean():.3f} deg, oracle "
      f"{per_frame.oracle[deformed_frames].mean():.3f} deg, all points "
      f"{per_frame.all_points[deformed_frames].mean():.3f} deg")
print(f"at rest: WCME {per_frame.wcme[~deformed_frames].mean():.3f} deg, oracle "
      f"{per_frame.oracle[~deformed_frames].mean():.3f} deg")
print("mean vertices WCME uses while deformed:",
      composition[deformed_frames].drop(columns="amplitude_mm").mean().round(1).to_dict())
print("least squares on rigid + flexible offset < k sigma (deformed frames, deg):")
print(pd.DataFrame({label: table.set_index("threshold_sigma").deformed_error_deg
                    for label, table in offset_fits.items()}).round(3).to_string())

# %% [markdown]
# ## Sensitivity to choices the paper does not state
#
# Mean rotation error (angle, degrees) of WCME, the oracle and all points on
# one sequence of 200 frames (two rest and two deformation periods) per
# variant, all with the same noise: the model's size (the deformation stays
# 2 cm), the deformation amplitude, and the deformation model (the RBF
# kernel, whether the rigid part pins it, and a noise-free reference).
# "default" is the generator's default: 0.2 × 0.3 m, 20 mm, a thin-plate
# spline pinned to the rigid part, noisy reference.

# %%
DEFAULT = "default"
groups = {
    "model size": {DEFAULT: {}, **{f"{w:g} × {1.5 * w:g} m": dict(width=w, height=1.5 * w)
                                   for w in (0.5, 1.0)}},
    "amplitude": {f"{a * 1e3:g} mm": dict(max_deformation=a) for a in (0.0025, 0.005, 0.01)}
    | {DEFAULT: {}, "80 mm": dict(max_deformation=0.08)},
    "deformation model": {DEFAULT: {}, "pinned Gaussian bump": localised,
                          "unpinned Gaussian bump": dict(pin_rigid=False, **localised),
                          "clean reference": dict(noisy_reference=False)},
}
variants = {label: options for group in groups.values() for label, options in group.items()}
sensitivity_table = synthetic.sensitivity(rng, variants, n_frames=SENSITIVITY_FRAMES, **SEQUENCE_OPTIONS)
workbook.save_table(sensitivity_table, "table1_synthetic_errors_sensitivity", float_format="%.6g")

# %%
# NBVAL_CHECK_OUTPUT
print(sensitivity_table.round(4).to_string())

# %%
fig, axes = plt.subplots(1, 3, figsize=(15, 5.2))
for ax, (group, members) in zip(axes, groups.items()):
    labels = list(members)
    x = np.arange(len(labels))
    for i, name in enumerate(("wcme", "oracle", "all_points")):
        part = sensitivity_table.xs(name, level="method").reindex(labels)
        ax.bar(x + (i - 1) * 0.27, part["deformed"], width=0.27, color=plotting.COLORS[name],
               label=f"{names[name]}, deformed frames" if ax is axes[0] else None)
        ax.scatter(x + (i - 1) * 0.27, part["at rest"], marker="D", s=25, facecolor="white",
                   edgecolor="k", zorder=3,
                   label="at rest (on each method's bar)" if ax is axes[0] and i == 0 else None)
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    plotting.decorate(ax, title=group, ylabel="mean rotation error [deg]", yscale="log", legend=False)
fig.legend(loc="lower center", ncol=4, fontsize=8, bbox_to_anchor=(0.5, -0.02))
fig.suptitle("Sensitivity of WCME and the truly-rigid fit "
             f"({SENSITIVITY_FRAMES} frames per variant, same noise)")
fig.tight_layout(rect=(0, 0.05, 1, 1))
plotting.savefig("table1_synthetic_errors_sensitivity");

# %% [markdown]
# The model's size against the paper's Table 1: WCME and the oracle on a
# 1 × 1.5 m model (one seed), over all frames and over the frames at rest.

# %%
LARGE_MODEL = dict(width=1.0, height=1.5)
large = {phase: synthetic.summarise_runs(synthetic.table1_runs(
    np.random.default_rng(RANDOM_SEED), n_seeds=1, methods=("wcme", "oracle"), phase=phase,
    **{**SEQUENCE_OPTIONS, **LARGE_MODEL})) for phase in ("all", "rest")}
large_table = pd.DataFrame({
    ("paper", "mean"): synthetic.PAPER_TABLE1["mean"],
    **{(f"{method}, {phase} frames", "mean"): synthetic.methods_table(table).loc[method]
       for phase, table in large.items() for method in ("wcme", "oracle")},
})

# %%
# NBVAL_CHECK_OUTPUT
print(large_table.droplevel(1, axis=1).map(lambda v: f"{v:.3g}").to_string())

# %% [markdown]
# The headline numbers for the claims ledger.

# %%
column_keys = dict(zip(synthetic.TABLE1_COLUMNS,
                       ["rot_x_deg", "rot_y_deg", "rot_z_deg", "tran_x_m", "tran_y_m", "tran_z_m"]))
values = {f"{method}_{statistic}_{column_keys[column]}": row["mean"]
          for (method, statistic, column), row in summary.iterrows()}
measurements.record(
    "table1_synthetic_errors",
    **values,
    gauss_newton_gap_deg={str(k): v for k, v in gaps.items()},
    n_seeds=N_SEEDS,
    n_seeds_ransac_lts=int(runs[runs.method == "ransac"].seed.nunique()),
    n_frames=int(runs.n_frames.max()),
    n_frames_ransac_lts=int(runs[runs.method == "ransac"].n_frames.max()),
    model_width_m=model_params["width"],
    model_height_m=model_params["height"],
    rows_within_1p3x_oracle_mean=int(within["mean"].sum()),
    rows_within_1p3x_oracle_max=int(within["max"].sum()),
    wcme_over_oracle_mean_rot_x=ratios.loc["rot x [deg]", "mean"],
    wcme_deformed_rotation_error_deg=per_frame.wcme[deformed_frames].mean(),
    oracle_deformed_rotation_error_deg=per_frame.oracle[deformed_frames].mean(),
    wcme_rest_rotation_error_deg=per_frame.wcme[~deformed_frames].mean(),
    oracle_rest_rotation_error_deg=per_frame.oracle[~deformed_frames].mean(),
    wcme_rest_rotation_error_1m_model_deg=sensitivity_table.loc[("1 × 1.5 m", "wcme"), "at rest"],
    **{f"wcme_1m_model_rest_mean_{column_keys[c]}": v
       for c, v in synthetic.methods_table(large["rest"]).loc["wcme"].items()},
    **{f"wcme_1m_model_mean_{column_keys[c]}": v
       for c, v in synthetic.methods_table(large["all"]).loc["wcme"].items()},
    wcme_over_oracle_all_frames_gaussian_bump=sensitivity_table.loc[
        ("pinned Gaussian bump", "wcme"), "vs_oracle"],
);

# %% [markdown]
# ## What we found
#
# * **Not within 1.3× of the oracle on every row.** With the default
#   generator (3 seeds of 400 frames) WCME's mean errors are 0.232° (rot x),
#   0.053° (y), 0.033° (z) and 0.10 / 0.26 / 0.36 mm. Against the fit on the
#   truly rigid vertices that is 3.1× about x and 3.2× and 2.9× in tran y and
#   z, while rot y, rot z and tran x are within 1.3× (0.86–1.18×): 3 of 6
#   mean rows and 2 of 6 max rows (rot y 1.26×, rot z 1.03×) pass.
# * **Baselines:** all points, Huber and Tukey IRLS and RANSAC are all near
#   1.4° about x, six times worse than WCME: with a third of the vertices
#   displaced by centimetres their robust scales and consensus sets follow
#   the biased all-points fit. LTS (50 % trimmed) is on a par with WCME
#   (0.22° about x, but worse about y and z). The paper's linearised solver
#   gives the same table as the closed form: two Gauss-Newton passes differ
#   from it by at most 1.3e-7° (one pass 7.2e-3°, three passes below 1e-8°,
#   floating-point round-off).
# * **Against the paper's numbers** our errors are 3.7–19× larger in rotation
#   and 1.6–5.2× in translation. The model's size sets the rotation error for
#   a given noise: on a 1 × 1.5 m model WCME's error at rest is 0.006 /
#   0.010 / 0.005° and 0.05 mm per axis, the paper's order (0.012 / 0.013 /
#   0.009°, 0.06–0.07 mm); over all frames rot x and tran z stay 4–5× the
#   paper's. We keep the face-sized default and show the dependence.
# * **Why:** (1) while the deformation is 1–5 mm (one to five noise levels)
#   it is absorbed by the first, all-points fit and WCME has the all-points
#   error (0.46–1.07° against 0.45–1.18°); (2) once it separates (from about
#   8 mm) WCME still keeps the flexible vertices displaced by less than about
#   5 mm (on average 176 flexible of 486 used vertices while deformed), and a
#   least-squares fit on the rigid vertices plus exactly the flexible ones
#   displaced by less than 5 σ is as biased as WCME (0.55° against 0.55° in
#   deformed frames; the oracle 0.11°). At rest WCME beats the oracle (0.073°
#   against 0.105°) because it keeps the flexible half too.
# * **Sensitivity** (200 frames per variant, over all frames): the ratio to
#   the oracle does not depend on the model's size (2.0–2.1× for 0.2 to 1 m,
#   though every error scales with 1/size); it is largest at 5 mm amplitude
#   (2.8×) and falls to 1.4× at 80 mm; and it depends most on the
#   deformation model: with a local Gaussian bump pinned to the rigid part
#   WCME is as good as the oracle (0.94×), unpinned it is 2.2×; a clean
#   reference lowers every error but not the ratio (1.9×). So the issue's
#   1.3× criterion holds for some deformations the paper's description
#   allows and not for others; we keep the smooth thin-plate spline default
#   and report both.

# %%
workbook.print_versions()
