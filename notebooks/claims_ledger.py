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
# predefined rigid set (Fig. 5a, and on the real capture), the deformation
# map (Fig. 6) and the eigenvector reconstruction (Fig. 7).
#
# Nothing measured is typed here: each notebook recorded its headline numbers
# in `figures/measurements/<notebook>.json` (`wcme.measurements.record`), and
# each claim of `wcme.claims` reads the keys it needs, computes the measured
# value and applies a verdict rule stated in words (holds / partly /
# differs). This notebook runs last (`python3 tasks.py figures`); if a
# measurement is missing it stops and names the notebook and key.
#
# Table 1's numbers depend on choices the paper does not state: the size of
# the test model (rotation errors scale with 1/size), the direction and the
# size of the deformation. The ledger gives Table 1 under the generator's
# default reading and under the reading closest to the paper's rotation rows,
# and two columns say what each verdict rests on: `verdict_range`, the
# verdicts under every plausible reading measured, and `stable_over_seeds`,
# whether every noise draw measured gets the same verdict (claims on real
# data have neither).

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from wcme import claims, measurements, plotting, workbook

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
workbook.save_table(table[list(claims.COLUMNS)], "claims", index=False)
workbook.save_text(claims.to_markdown(table), "claims", ".md")

# %%
# NBVAL_CHECK_OUTPUT
with pd.option_context("display.max_colwidth", 90, "display.width", 250):
    print(table.set_index("label")[["paper", "measured", "verdict", "stable_over_seeds"]].to_string())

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
not_rerun = {notebook: workbook.missing_data(notebook) for notebook in table["notebook"].unique()}
not_rerun = {notebook: reason for notebook, reason in not_rerun.items() if reason}
for notebook, reason in not_rerun.items():
    count = int((table["notebook"] == notebook).sum())
    print(f"{notebook} ({count} claims): not re-run here, its recorded numbers are shown; {reason}")
print(
    f"{'every other' if not_rerun else 'every'} row's notebook can run here "
    "(python3 tasks.py figures re-runs it)"
)

# %% [markdown]
# The rules, numbered as in `figures/claims.md`:

# %%
# NBVAL_CHECK_OUTPUT
for number, rule in enumerate(dict.fromkeys(table["rule"]), 1):
    print(f"R{number}: {rule}")

# %% [markdown]
# ## At a glance
#
# Where the paper gives a number, measured over paper on a log scale (the
# shaded bands are the holds and partly ranges of the rule); elsewhere the
# verdict alone.

# %%
VERDICT_COLORS = {"holds": "tab:green", "partly": "tab:orange", "differs": "tab:red"}
numeric = claims.numeric_comparisons(recorded)
ratio = numeric["measured"] / numeric["paper"]
fig, ax = plt.subplots(figsize=(8, 0.3 * len(numeric) + 1.5))
position = np.arange(len(numeric))
ax.axvspan(
    1 / claims.PAPER_NUMBER.partly,
    claims.PAPER_NUMBER.partly,
    color="tab:orange",
    alpha=0.1,
    label=f"partly: within ×{claims.PAPER_NUMBER.partly:.2f}",
)
ax.axvspan(
    1 / claims.PAPER_NUMBER.holds,
    claims.PAPER_NUMBER.holds,
    color="tab:green",
    alpha=0.15,
    label=f"holds: within ×{claims.PAPER_NUMBER.holds:g}",
)
ax.axvline(1, color="k", lw=0.8)
for verdict, color in VERDICT_COLORS.items():
    chosen = (numeric["verdict"] == verdict).to_numpy()
    ax.scatter(ratio[chosen], position[chosen], color=color, zorder=3, label=verdict)
ax.set_yticks(position, numeric["label"])
ax.invert_yaxis()
ax.set_xscale("log")
low, high = min(ratio.min(), 0.25), max(ratio.max(), 4.0)
ax.set_xlim(low / 1.3, high * 1.3)
ticks = [t for t in (0.01, 0.03, 0.1, 0.3, 1, 3, 10, 30, 100) if low / 1.3 <= t <= high * 1.3]
ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
ax.xaxis.set_minor_formatter(plt.NullFormatter())
plotting.decorate(
    ax,
    title="Claims with a number in the paper: measured / paper's value",
    xlabel="measured / paper's value (log scale)",
)
ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
plotting.savefig("claims_ledger")
# %%
# NBVAL_CHECK_OUTPUT
counts = claims.verdict_counts(table)
print(f"{len(table)} claims:", ", ".join(f"{n} {verdict}" for verdict, n in counts.items()))
print(
    pd.crosstab(table["source"], table["verdict"])
    .reindex(columns=list(claims.VERDICTS), fill_value=0)
    .to_string()
)

# %% [markdown]
# The claims that do not fully hold, with what was measured:

# %%
# NBVAL_CHECK_OUTPUT
for verdict in ("differs", "partly"):
    rows = table[table["verdict"] == verdict]
    print(f"{verdict} ({len(rows)}):")
    for _, row in rows.iterrows():
        print(f"  {row['label']}: paper {row['paper']}, measured {row['measured']}")

# %% [markdown]
# The ledger's own summary numbers, recorded for the closing text (every
# value is counted from the table above or copied from a notebook's record).

# %%
by_label = table.set_index("label")
default_rows = by_label[by_label.index.str.match(r"Table 1, (mean|max) ")]
consistent_rows = by_label[by_label.index.str.startswith("Table 1 (paper-consistent)")]
floor_rows = by_label[by_label.index.str.endswith("against the face-sized noise floor")]
generated = table[table["stable_over_seeds"] != claims.REAL_DATA]
table1_values = recorded["table1_synthetic_errors"]
fig2 = by_label.loc[
    ["Fig. 2: cos² lowest (iteration axis, paired)", "Fig. 2: cos² lowest (offset axis, paired)"], "verdict"
]
measurements.record(
    "claims_ledger",
    n_claims=len(table),
    **{f"n_{verdict}": int(n) for verdict, n in counts.items()},
    **{
        f"default_table1_{verdict}": int((default_rows.verdict == verdict).sum())
        for verdict in claims.VERDICTS
    },
    **{
        f"consistent_table1_{verdict}": int((consistent_rows.verdict == verdict).sum())
        for verdict in claims.VERDICTS
    },
    n_table1_rows=len(default_rows),
    paper_consistent_reading=table1_values["paper_consistent_reading"],
    default_reading=table1_values["default_reading"],
    n_below_noise_floor=int((floor_rows.verdict == "differs").sum()),
    n_floor_claims=len(floor_rows),
    n_generated=len(generated),
    n_stable=int((generated.stable_over_seeds == "yes").sum()),
    n_unstable=int((generated.stable_over_seeds == "no").sum()),
    n_one_seed=int(generated.stable_over_seeds.str.startswith("n/a").sum()),
    unstable_claims="; ".join(generated.loc[generated.stable_over_seeds == "no", "label"]) or "none",
    fig2_iteration_verdict=fig2.iloc[0],
    fig2_offset_verdict=fig2.iloc[1],
    oracle_ratio_verdict=by_label.loc["Synthetic: WCME / oracle rotation error", "verdict"],
    oracle_ratio_range=by_label.loc["Synthetic: WCME / oracle rotation error", "verdict_range"],
    n_real=int((table.stable_over_seeds == claims.REAL_DATA).sum()),
)
# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "claims_ledger",
    """
* **{n_claims} claims: {n_holds} hold, {n_partly} partly, {n_differs} differ.**
* **Table 1 under the default reading** ({default_reading}): of its {n_table1_rows} entries
  {default_table1_holds} hold, {default_table1_partly} partly, {default_table1_differs} differ. Under
  the paper-consistent reading ({paper_consistent_reading}, the reading closest to the paper's
  rotation rows) {consistent_table1_holds} hold, {consistent_table1_partly} partly,
  {consistent_table1_differs} differ. The paper's mean rotation errors are below the face-sized noise
  floor on {n_below_noise_floor} of {n_floor_claims} axes: no estimator reaches them on a face-sized
  model with the paper's noise, so the paper's model was larger or its noise lower.
* **WCME against the truly rigid vertices** on the synthetic test: {oracle_ratio_verdict} by
  default; across the readings: {oracle_ratio_range}.
* **Fig. 2, decided on paired trials with ties ignored:** {fig2_iteration_verdict} with the loop's
  iteration on the x axis, {fig2_offset_verdict} with the outliers' offset on it.
* **Stability over seeds:** of the {n_generated} claims on generated data, {n_stable} get the same
  verdict for every seed measured, {n_unstable} do not ({unstable_claims}), and {n_one_seed} were
  measured on one seed only. The {n_real} claims on the real capture have one recording each.
* Every number is in `figures/claims.csv` and `figures/claims.md`, with the rule behind each verdict.
""",
)

# %%
workbook.print_versions()
