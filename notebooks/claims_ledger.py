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
# # The claims ledger: what the paper claims, what we measured
#
# One row for every checkable claim of the paper: the numbers of Table 1,
# the ordering of the weight functions (Fig. 2), the two Gauss-Newton passes
# (section 2.1), the vertex counts (Fig. 4, Fig. 5b), WCME against a
# predefined rigid set (Fig. 5a, and on the real captures), the deformation
# map (Fig. 6) and the eigenvector reconstruction (Fig. 7).
#
# Nothing measured is typed here: each notebook recorded its headline numbers
# in `figures/measurements/<notebook>.json` (`wcme.measurements.record`), and
# each claim of `wcme.claims` reads the keys it needs, computes the measured
# value and applies a verdict rule stated in words. This notebook runs last
# (`python3 tasks.py figures`); if a measurement is missing it stops and
# names the notebook and key.
#
# **The columns** of `figures/claims.csv` (and of `figures/goals.csv`):
# `claim`, `kind`, `source` (figure, table or section of the paper),
# `paper` (its value or statement), `measured`, `verdict`, `verdict_range`
# (the verdicts under every plausible reading of what the paper leaves
# open), `stable_over_seeds` (whether every noise draw measured gets the same
# verdict; claims on real data have neither) and `notebook`.
#
# **Kinds.** `paper`: the paper's claim on the kind of data it used (the
# synthetic model, or the generated talking face standing in for its
# capture, whose truth is known). `stand-in`: the same claim measured on
# other, real data (AnimFace markers, GRID speech). The workbook's own goals
# beyond the paper are not counted with them: they are `goal` rows in
# `figures/goals.csv`, declared the same way (`wcme.claims.default_goals`).
#
# **Verdicts** (`wcme.claims.VERDICTS`, colours `wcme.claims.VERDICT_COLORS`):
# holds (green), partly (orange), differs (red) and **not resolved** (grey):
# the measurement cannot tell the claim from its alternative. A comparison
# of methods over paired trials or seeds holds only with a sign test
# p < `wcme.claims.SIGNIFICANCE` (0.05) against every other; a level "is
# there" only when it lies above the levels the generator gives with noise
# alone. Every rule is tried on the alternative its claim excludes
# (`tests/test_ledger_rules.py`).

# %%
import numpy as np
import pandas as pd

from wcme import claims, measurements, plotting, workbook
from wcme.studies import ledger_summary

RANDOM_SEED = 0  # nothing here is random; kept for the common skeleton
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %% [markdown]
# ## The measurements on record

# %%
# NBVAL_CHECK_OUTPUT
recorded = measurements.load()
for notebook, values in recorded.items():
    print(f"{notebook}: {len(values)} keys")

# %% [markdown]
# ## Evaluate every claim

# %%
table = claims.ledger(recorded)
goals = claims.goals(recorded)
workbook.save_table(table[list(claims.COLUMNS)], "claims", index=False)
workbook.save_text(claims.to_markdown(table), "claims", ".md")
workbook.save_table(goals[list(claims.COLUMNS)], "goals", index=False)
workbook.save_text(claims.to_markdown(goals), "goals", ".md")

# %% [markdown]
# The tally per kind, the paper's own first:

# %%
# NBVAL_CHECK_OUTPUT
print(claims.tally(pd.concat([table, goals])).to_string())

# %%
# NBVAL_CHECK_OUTPUT
with pd.option_context("display.max_colwidth", 90, "display.width", 250):
    print(table.set_index("label")[["kind", "paper", "measured", "verdict", "stable_over_seeds"]].to_string())

# %% [markdown]
# What the verdicts of the claims on generated data rest on: the verdicts
# across the readings, and whether they are the same for every seed.

# %%
# NBVAL_CHECK_OUTPUT
with pd.option_context("display.max_colwidth", 140, "display.width", 250):
    print(table.set_index("label")[["verdict", "verdict_range"]].to_string())

# %% [markdown]
# A notebook that needs real data missing on this machine is not re-run by
# the main job: its rows show the numbers it recorded when it last ran.

# %%
# NBVAL_IGNORE_OUTPUT
ledger_summary.print_not_rerun(table)

# %% [markdown]
# The rules, numbered as in `figures/claims.md`:

# %%
# NBVAL_CHECK_OUTPUT
for number, rule in enumerate(dict.fromkeys(table["rule"]), 1):
    print(f"R{number}: {rule}")

# %% [markdown]
# ## At a glance
#
# Left, the verdicts per kind. Right, where the paper gives a number:
# measured over paper on a log scale (the shaded bands are the holds and
# partly ranges of the rule), coloured by verdict.

# %%
fig = ledger_summary.plot_at_a_glance(table, goals, recorded)
plotting.savefig("claims_ledger", fig)

# %%
# NBVAL_CHECK_OUTPUT
print(claims.tally_text(table))
print(
    pd.crosstab([table["kind"], table["source"]], table["verdict"])
    .reindex(columns=list(claims.VERDICTS), fill_value=0)
    .to_string()
)

# %% [markdown]
# The workbook's own goals (`figures/goals.csv`):

# %%
# NBVAL_CHECK_OUTPUT
print(claims.tally_text(goals))
with pd.option_context("display.max_colwidth", 90, "display.width", 250):
    print(goals.set_index("label")[["paper", "measured", "verdict"]].to_string())

# %% [markdown]
# The claims that do not fully hold, with what was measured:

# %%
# NBVAL_CHECK_OUTPUT
ledger_summary.print_disagreements(table)

# %% [markdown]
# The ledger's own summary numbers, recorded for the closing text (every
# value is counted from the table above or copied from a notebook's record).

# %%
measurements.record("claims_ledger", **ledger_summary.ledger_headline(table, goals, recorded))

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "claims_ledger",
    """
* **The paper's claims on its kind of data ({n_paper} rows): {n_paper_holds} hold, {n_paper_partly}
  partly, {n_paper_differs} differ, {n_paper_not_resolved} not resolved.** On stand-in real data
  ({n_standin} rows): {n_standin_holds} hold, {n_standin_partly} partly, {n_standin_differs} differ,
  {n_standin_not_resolved} not resolved. The workbook's own {n_goal} goals are counted apart
  (`figures/goals.csv`): {n_goal_holds} hold, {n_goal_partly} partly, {n_goal_differs} differ.
* **Table 1 under the default reading** ({default_reading}): of its {n_table1_rows} entries
  {default_table1_holds} hold, {default_table1_partly} partly, {default_table1_differs} differ.
  **The paper-consistent reading** ({paper_consistent_reading}) was chosen on the mean rotation
  errors of one noise draw; judged on the other draws and on the {n_consistent_judged} entries that did
  not choose it, {consistent_judged_holds} hold, {consistent_judged_partly} partly,
  {consistent_judged_differs} differ ({consistent_chose_holds} of the {n_consistent_chose} entries that
  chose it hold there too); {consistent_unstable} of its rows change verdict between draws.
* **The face-sized noise floor**: the paper's mean rotation errors are {floor_side_rot_x} /
  {floor_side_rot_y} / {floor_side_rot_z} the floor (x / y / z) of every noise draw, its mean
  translation errors {floor_side_tran_x} / {floor_side_tran_y} / {floor_side_tran_z} it ("within":
  between the draws' floors). A value below the floor of every draw cannot be reached on a
  face-sized model with the paper's noise, whatever the estimator.
* **Decided on paired trials** (sign tests, p < {significance:g}): Fig. 2's "cos² lowest" is
  {fig2_iteration_verdict} at the loop's end ({fig2_iteration_tests}) and {fig2_offset_verdict}
  with the outliers' offset on the x axis; "cos and cos⁸ worse than cos²" {fig2_extremes_verdict};
  in 3-D the robustness study's seeds leave "cos² best" {cos2_3d_verdict}.
* **Two Gauss-Newton passes**: {gauss_newton_verdict} ({gauss_newton_measured}). **Fig. 6's forehead**: {forehead_verdict}, {forehead_measured}.
* **WCME against the truly rigid vertices** on the synthetic test: {oracle_ratio_verdict} by
  default; across the readings: {oracle_ratio_range}.
* **Stability over seeds:** of the {n_generated} claims on generated data, {n_stable} get the same
  verdict for every seed measured, {n_unstable} do not, and {n_one_seed} were measured on one seed only.
* Every number is in `figures/claims.csv` and `figures/claims.md`, with the rule behind each verdict.
""",
)

# %% [markdown]
# ## The README's summary
#
# README's "in brief" is rendered here from the recorded measurements
# (`figures/in_brief.md`; `python3 tasks.py figures` copies it into README,
# and a test fails when README's copy is stale). No number in it is typed.

# %%
workbook.save_text(ledger_summary.in_brief(measurements.load()), "in_brief", ".md")

# %%
workbook.print_versions()
