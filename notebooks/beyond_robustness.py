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
import numpy as np

from wcme import measurements, plotting, robustness, workbook
from wcme.studies import robustness_figures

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
fig = robustness_figures.robustness_ratio_figure(summary, neighbourhood=NEIGHBOURHOOD)
plotting.savefig("beyond_robustness", fig)

# %% [markdown]
# The same medians as numbers (rotation error / oracle's).

# %%
# NBVAL_CHECK_OUTPUT
for factor in (*robustness_figures.ROBUSTNESS_SWEEPS, "power"):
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
fig = robustness_figures.robustness_errors_figure(summary)
plotting.savefig("beyond_robustness_errors", fig)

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
fig = robustness_figures.robustness_rigid_set_figure(summary)
plotting.savefig("beyond_robustness_rigid_set", fig)

# %% [markdown]
# At the paper's setting: precision, recall, share of vertices used,
# iterations per frame and share of frames that converged (medians over
# seeds).

# %%
# NBVAL_CHECK_OUTPUT
at_paper = robustness.at_paper_setting(summary)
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
print(robustness.breakdown_table(summary, NEIGHBOURHOODS).to_string())

# %% [markdown]
# The breakdown points at the chosen neighbourhood, as bars.

# %%
points = robustness.breakdown_points(summary, neighbourhood=NEIGHBOURHOOD)
fig = robustness_figures.breakdown_figure(
    points, largest=max(design.flexible_fractions), neighbourhood=NEIGHBOURHOOD
)
plotting.savefig("beyond_robustness_breakdown", fig)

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

# %% [markdown]
# The count of seeds on which one of a pair has the lower rotation error
# (the sign test's statistic), for each other power against cos² and for
# WCME against the predefined set.

# %%
# NBVAL_CHECK_OUTPUT
cos2 = robustness.per_replicate(paired_runs, "power", 2.0, "wcme")
for power in (p for p in design.powers if p != 2):
    other = robustness.per_replicate(paired_runs, "power", float(power), "wcme")
    print(
        f"seeds where cos² has the lower error than power {power}: {robustness.count_lower(cos2, other)} of {len(cos2)}"
    )
setting = ("noise", robustness.PAPER_SETTING["noise"])
wcme_errors = robustness.per_replicate(paired_runs, *setting, "wcme")
predefined_errors = robustness.per_replicate(paired_runs, *setting, "predefined")
print(
    f"seeds where WCME beats the predefined set: {robustness.count_lower(wcme_errors, predefined_errors)} of {PAIRED_SEEDS}"
)

# %% [markdown]
# ## Record the headline numbers

# %%
headline = robustness.headline(
    summary, design, paired_runs, neighbourhood=NEIGHBOURHOOD, n_paired_seeds=PAIRED_SEEDS
)
measurements.record("beyond_robustness", **headline)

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
