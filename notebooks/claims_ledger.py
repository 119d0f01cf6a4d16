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

import wcme
from wcme import claims, measurements, plotting, workbook
from wcme.paths import figure_path, relative

RANDOM_SEED = 0  # nothing here is random; kept for the common skeleton
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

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
# Table 1's numbers depend on the size of the test model, which the paper
# does not give (rotation errors scale with 1/size): the claim text names the
# size our Table 1 notebook used.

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
    print(table.set_index("label")[["paper", "measured", "verdict"]].to_string())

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
print(f"{'every other' if not_rerun else 'every'} row's notebook can run here "
      "(python3 tasks.py figures re-runs it)")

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
ax.axvspan(1 / claims.PAPER_NUMBER.partly, claims.PAPER_NUMBER.partly, color="tab:orange", alpha=0.1,
           label=f"partly: within ×{claims.PAPER_NUMBER.partly:.2f}")
ax.axvspan(1 / claims.PAPER_NUMBER.holds, claims.PAPER_NUMBER.holds, color="tab:green", alpha=0.15,
           label=f"holds: within ×{claims.PAPER_NUMBER.holds:g}")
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
plotting.decorate(ax, title="Claims with a number in the paper: measured / paper's value",
                  xlabel="measured / paper's value (log scale)")
ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
plotting.savefig("claims_ledger");

# %%
# NBVAL_CHECK_OUTPUT
counts = claims.verdict_counts(table)
print(f"{len(table)} claims:", ", ".join(f"{n} {verdict}" for verdict, n in counts.items()))
print(pd.crosstab(table["source"], table["verdict"]).reindex(columns=list(claims.VERDICTS), fill_value=0)
      .to_string())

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
# ## What we found
#
# * **Table 1 does not hold on a face-sized model.** On our 0.2 × 0.3 m
#   model WCME's mean rotation errors are 0.23° / 0.053° / 0.033° (x / y / z)
#   against the paper's 0.012° / 0.013° / 0.009°, and the maxima 3.6–25 times
#   the paper's; translations are 1.6–6 times the paper's. On a 1 m model
#   the y and z rotation errors come near the paper's (0.011°, 0.006°), x
#   stays 4 times higher. The paper does not give its model's size, so
#   Table 1 cannot be checked more closely: 12 of its 12 numbers differ or
#   only partly hold on our model.
# * **WCME is not as good as the truly rigid vertices on the synthetic test**
#   (summed mean rotation error 1.8 times the oracle's; `table1_synthetic_errors`
#   and `beyond_robustness` say why: the deformation fades into the rigid
#   part). Two Gauss-Newton passes do suffice: the linearised solver is then
#   within 1.3·10⁻⁷ degrees of the closed form.
# * **The vertex counts behave as the paper says** (Fig. 4: 483 vertices used
#   on average while deforming against 636 at rest, never fewer than 365,
#   above the 315 truly rigid ones; Fig. 5b: fewest at the peaks), but the
#   vertices left at the fewest lie only 61 % on the upper face, not all on
#   the forehead.
# * **Fig. 2's ordering holds only weakly** (cos² lowest at the end of the
#   loop, but cos within 5 %; see `fig02_line_fitting` for where it reverses).
# * **WCME is about as good as a predefined set** on the talking face (mean
#   distance ratio 0.96, pose error ratio 0.64) and on the real capture
#   (median angle to the skull-marker fit 0.2–1.1°, residuals 0.70–0.97 of
#   the skull markers'). In the robustness study's synthetic test, a
#   forehead set beats it (`beyond_robustness`).
# * **The eigenvector claims (Fig. 7) depend on the noise.** On the talking
#   face, 3 eigenvectors give 0.33 mm and 8 give 0.32 mm, but the noise alone
#   costs 0.32 mm, so 0.3 mm is reached only at k = 51; on the real clips 8
#   eigenvectors give 0.39–0.76 mm, and 0.3 mm is reached at k = 13–28.
# * The counts above are the ledger's verdicts; every number is in
#   `figures/claims.csv` and `figures/claims.md`.

# %%
workbook.print_versions()
