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
# deformation pinned to the rigid part, peak 2 cm, handle offsets about 30°
# from the model's normal, σ = 1 mm), report mean and max absolute errors
# beside the paper's, and ask whether WCME is within 1.3× of a
# least-squares fit on the truly rigid vertices (the "oracle") on every row,
# the workbook's criterion for "WCME picks the rigid vertices by itself".
# Then we show why not, and how the answer depends on choices the paper does
# not state: the model's size, the direction of the two handle offsets and
# the peak amplitude (the *readings* of the paper's section 2.2), with the
# noise floor that no estimator can beat.

# %%
import numpy as np
import pandas as pd
from IPython.display import HTML

from wcme import claims, measurements, plotting, synthetic, table1, workbook

RANDOM_SEED = 1
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()
pd.set_option("display.width", 160)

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
SLOW_METHODS = table1.SLOW_METHODS  # the registry's slow methods among Table 1's
SEEDS_BY_METHOD = {} if FULL_RUN else {method: 1 for method in SLOW_METHODS}
FRAME_STEP_BY_METHOD = {} if FULL_RUN else {method: 10 for method in SLOW_METHODS}
SEQUENCE_OPTIONS = {}  # the generator's documented defaults
RATIO_LIMIT = 1.3  # the workbook's criterion: WCME within 1.3x of the oracle
GAP_FRAME_STEP = 1 if FULL_RUN else 4  # frames for the solver comparison
SENSITIVITY_FRAMES = 200  # two rest and two deformation periods per variant

# %% [markdown]
# The readings of section 2.2 to run, and the named values the text below refers to.

# %%
# The readings of section 2.2: every combination of model width (height 1.5x),
# direction phi of the handle offsets (0 = out of the plane, 90 = in it) and
# peak; 3 noise draws each, every 2nd frame of 400 (see the readings section).
READING_WIDTHS = (0.2, 0.5, 0.7, 1.0)
READING_DIRECTIONS = (0.0, synthetic.DEFAULT_OFFSET_DIRECTION_DEG, 60.0, 90.0)
READING_PEAKS_MM = (10.0, 20.0, 40.0)
READING_SEEDS = 10 if FULL_RUN else 3
READING_FRAME_STEP = 1 if FULL_RUN else 2
DEFAULT_WIDTH, DEFAULT_PEAK_MM = 0.2, 20.0  # the generator's defaults, as readings
OUT_OF_PLANE, IN_PLANE = 0.0, 90.0  # the two extreme offset directions, degrees from +z
SMALL_OFFSET_SIGMA = 5.0  # flexible vertices displaced by less than this many sigma, below

# %%
runs = table1.table1_runs(
    rng,
    n_seeds=N_SEEDS,
    seeds_by_method=SEEDS_BY_METHOD,
    frame_step_by_method=FRAME_STEP_BY_METHOD,
    **SEQUENCE_OPTIONS,
)
summary = table1.summarise_runs(runs)

# %%
# NBVAL_CHECK_OUTPUT
print(
    f"{N_SEEDS} seeds of "
    f"{runs.n_frames.max()} frames; RANSAC and LTS: {runs[runs.method == 'ransac'].seed.nunique()} "
    f"seed(s) of {runs[runs.method == 'ransac'].n_frames.max()} frames"
)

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
table1_paper = table1.table1_beside_paper(summary)
workbook.save_table(
    table1_paper.set_axis([f"{statistic} {name}" for statistic, name in table1_paper.columns], axis=1),
    "table1_synthetic_errors",
    float_format="%.6g",
)

# %%
# NBVAL_CHECK_OUTPUT
print(table1_paper.map(lambda v: f"{v:.3g}").to_string())

# %% [markdown]
# Is WCME within 1.3× of the truly-rigid fit on every row?

# %%
# NBVAL_CHECK_OUTPUT
ratios = table1_paper[[("mean", "ours / oracle"), ("max", "ours / oracle")]].droplevel(1, axis=1)
within = ratios <= RATIO_LIMIT
print(ratios.round(2).assign(**{"mean ok": within["mean"], "max ok": within["max"]}).to_string())
print(
    f"rows within {RATIO_LIMIT}x of the oracle: mean {within['mean'].sum()} of 6, "
    f"max {within['max'].sum()} of 6"
)

# %% [markdown]
# ## Every baseline, and the linearised solver
#
# The same table for every method: mean (top) and max (bottom) absolute
# error, mean over the seeds each method ran on.

# %%
methods_mean = table1.methods_table(summary, statistic="mean")
methods_max = table1.methods_table(summary, statistic="max")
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
gaps = table1.solver_gaps_deg(gap_sequence, passes=(1, 2, 3))

# %% [markdown]
# Two passes on further noise draws, for the ledger's stability column.

# %%
gaps_per_seed = [
    table1.solver_gaps_deg(
        synthetic.make_sequence(np.random.default_rng([RANDOM_SEED, k]), **SEQUENCE_OPTIONS).select_frames(
            slice(None, None, GAP_FRAME_STEP)
        ),
        passes=(2,),
    )[2]
    for k in range(N_SEEDS)
]

# %%
# NBVAL_CHECK_OUTPUT
ROUND_OFF_DEG = 1e-8  # gaps below this are floating-point noise and differ between machines
for passes, gap in gaps.items():
    shown = f"{gap:.1e} deg" if gap >= ROUND_OFF_DEG else f"below {ROUND_OFF_DEG:.0e} deg (round-off)"
    print(
        f"{passes} Gauss-Newton pass(es): max gap to the closed form {shown} over "
        f"{gap_sequence.n_frames} frames"
    )

# %% [markdown]
# ## Why WCME is not within 1.3× of the oracle here
#
# One sequence, three estimators, frame by frame: the rotation error against
# the deformation amplitude, which vertices WCME keeps, and what keeping them
# costs.

# %%
sequence = synthetic.make_sequence(rng, **SEQUENCE_OPTIONS)
results = table1.run_methods(sequence, ("wcme", "oracle", "all_points"))
model_params = sequence.params
per_frame = table1.frame_errors(sequence, results)
by_amplitude = table1.mean_by_amplitude(per_frame)
composition = table1.rigid_set_composition(sequence, results["wcme"], edges_in_noise=(1, 3, 5, 10))
kept = table1.kept_share_by_offset(sequence, results["wcme"])

# %% [markdown]
# The same for a more local deformation, and least squares on the truly rigid vertices
# plus the flexible ones displaced by less than k noise levels, for both.

# %%
# A local bump: a Gaussian of width 1/60 m pinned to the rigid part (condition number
# about 1e5; at 20/m it would be about 1e18, and the field would rest on round-off).
localised = dict(kernel="gaussian", epsilon=60.0, degree=-1)
bump_sequence = synthetic.make_sequence(
    np.random.default_rng(RANDOM_SEED), **{**SEQUENCE_OPTIONS, **localised}
)
bump_errors = table1.frame_errors(bump_sequence, table1.run_methods(bump_sequence, ("wcme", "oracle")))
offset_fits = {
    "pinned thin-plate spline (default)": table1.small_offset_fits(sequence),
    "pinned Gaussian bump (ε = 60/m)": table1.small_offset_fits(bump_sequence),
}

# %% [markdown]
# Mean rotation error (angle of the residual rotation, degrees) by band of
# deformation amplitude:

# %%
# NBVAL_CHECK_OUTPUT
print(by_amplitude.round(3).to_string())

# %%
fig = plotting.table1_why_figure(
    sequence, per_frame, composition, kept, by_amplitude, offset_fits, bump_sequence, bump_errors
)
plotting.savefig("table1_synthetic_errors", fig)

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
#   (The Gaussian bump is 1/60 m wide: pinned to the 315 rigid vertices at
#   the wider 1/20 m its interpolation system has a condition number near
#   1e18 and its field would rest on round-off, so the generator refuses it.)

# %%
# NBVAL_CHECK_OUTPUT
deformed_frames = sequence.deformed
print(
    f"deformed frames: WCME {per_frame.wcme[deformed_frames].mean():.3f} deg, oracle "
    f"{per_frame.oracle[deformed_frames].mean():.3f} deg, all points "
    f"{per_frame.all_points[deformed_frames].mean():.3f} deg"
)
print(
    f"at rest: WCME {per_frame.wcme[~deformed_frames].mean():.3f} deg, oracle "
    f"{per_frame.oracle[~deformed_frames].mean():.3f} deg"
)
print(
    "mean vertices WCME uses while deformed:",
    composition[deformed_frames].drop(columns="amplitude_mm").mean().round(1).to_dict(),
)
print("least squares on rigid + flexible offset < k sigma (deformed frames, deg):")
print(
    pd.DataFrame(
        {label: table.set_index("threshold_sigma").deformed_error_deg for label, table in offset_fits.items()}
    )
    .round(3)
    .to_string()
)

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
    "model size": {
        DEFAULT: {},
        **{f"{w:g} × {1.5 * w:g} m": dict(width=w, height=1.5 * w) for w in (0.5, 1.0)},
    },
    "amplitude": {f"{a * 1e3:g} mm": dict(max_deformation=a) for a in (0.0025, 0.005, 0.01)}
    | {DEFAULT: {}, "80 mm": dict(max_deformation=0.08)},
    "deformation model": {
        DEFAULT: {},
        "pinned Gaussian bump": localised,
        "unpinned Gaussian bump": dict(pin_rigid=False, kernel="gaussian", epsilon=20.0, degree=-1),
        "clean reference": dict(noisy_reference=False),
    },
}
variants = {label: options for group in groups.values() for label, options in group.items()}

# %% [markdown]
# Every variant on one sequence of `SENSITIVITY_FRAMES` frames, all with the same noise.

# %%
sensitivity_table = table1.sensitivity(rng, variants, n_frames=SENSITIVITY_FRAMES, **SEQUENCE_OPTIONS)
workbook.save_table(sensitivity_table, "table1_synthetic_errors_sensitivity", float_format="%.6g")

# %%
# NBVAL_CHECK_OUTPUT
print(workbook.rounded(sensitivity_table, 3).to_string())

# %%
fig = plotting.table1_sensitivity_figure(sensitivity_table, groups, n_frames=SENSITIVITY_FRAMES)
plotting.savefig("table1_synthetic_errors_sensitivity", fig)

# %% [markdown]
# ## Table 1 under the plausible readings of section 2.2
#
# Section 2.2 does not give the model's size, which way the two handle
# vertices move, or how far. All three matter: rotation errors scale with
# 1/size for a given noise, and a deformation pushed out of the model's plane
# (φ = 0°) looks to a rigid fit like a tilt about x, while one in the plane
# (φ = 90°) does not. We run WCME and the oracle on every combination of
# width (0.2, 0.5, 0.7, 1 m; height 1.5 × width), direction φ (0°, the
# default 29.9°, 60°, 90°) and peak (10, 20, 40 mm), on 3 noise draws each
# (the same draws for every reading), scoring every 2nd frame of 400 to keep
# the run short (each frame is estimated on its own, so thinning changes no
# estimate; `FULL_RUN` uses every frame and 10 draws).
#
# The **noise floor**: least squares on all points of the undeformed
# face-sized sequence. With nothing deforming, every vertex is rigid and this
# fit uses them all: no estimator does better on average at that size and
# noise.
#
# The **paper-consistent** reading is chosen by one computed rule on one
# part of the results and judged on the rest: the smallest RMS of
# log10(ours / paper) over Table 1's three mean rotation errors
# (`table1.paper_distance(columns=CHOICE_ENTRIES)`), on the first
# `CHOICE_SEEDS` noise draws only. The maxima and the translations are not
# used to choose it, and the other draws are held out: how the reading fares
# there is a test, not a fit. The claims ledger judges it on the held-out
# draws; its mean rotation rows agree partly by construction.

# %%
reading_runs = table1.readings_runs(
    RANDOM_SEED,
    widths=READING_WIDTHS,
    directions_deg=READING_DIRECTIONS,
    peaks_mm=READING_PEAKS_MM,
    n_seeds=READING_SEEDS,
    frame_step=READING_FRAME_STEP,
)
floor_runs = table1.noise_floor_runs(RANDOM_SEED, n_seeds=READING_SEEDS, frame_step=READING_FRAME_STEP)

# %% [markdown]
# The paper-consistent reading: chosen on the first draws, judged on the others.

# %%
CHOICE_ENTRIES = ("rot_x_mean", "rot_y_mean", "rot_z_mean")  # what the reading is chosen on
CHOICE_SEEDS = 1  # the noise draws it is chosen on; the others are held out
choice_readings = table1.readings_table(reading_runs[reading_runs.seed < CHOICE_SEEDS])
held_out_runs = reading_runs[reading_runs.seed >= CHOICE_SEEDS]

# %% [markdown]
# The distance of each reading to the paper on the choice draws, the closest reading, and
# the readings table with it marked.

# %%
distance = table1.paper_distance(choice_readings, columns=CHOICE_ENTRIES).set_axis(choice_readings.reading)
paper_consistent = distance.idxmin()
held_out = table1.readings_table(held_out_runs).set_index("reading").loc[paper_consistent]
readings = table1.readings_table(reading_runs, floor_runs, paper_consistent=paper_consistent)
workbook.save_table(readings, "table1_readings", index=False, float_format="%.6g")
by_reading = readings.set_index("reading")

# %% [markdown]
# The readings closest to the paper's mean rotation errors on the choice
# draws (distance 0 = an exact match, 0.1 about 26 % off on average), with
# the errors and WCME / oracle on rot x over all draws:

# %%
# NBVAL_CHECK_OUTPUT
ranked = by_reading.loc[distance.sort_values().index].assign(paper_distance=distance.sort_values())
print(f"paper-consistent reading: {paper_consistent}")
print(
    ranked[["paper_distance", "rot_x_mean", "rot_y_mean", "rot_z_mean", "rot_x_mean_ratio"]]
    .head(6)
    .map(lambda v: f"{v:.3g}")
    .to_string()
)

# %% [markdown]
# ## The headline: WCME / oracle per axis, beside the paper and the noise floor
#
# For the default reading (face-sized, φ = 29.9°, 20 mm) and the
# paper-consistent one: WCME's mean absolute error, its ratio to the
# oracle's, and the face-sized noise floor. A paper value below the noise
# floor is below what any estimator reaches on a face-sized model with 1 mm
# noise.

# %%
components = list(table1.COMPONENTS)
paper_row = pd.Series({c: table1.paper_value(f"{c}_mean") for c in components})
floor_row = pd.Series({c: by_reading.loc["noise floor", f"{c}_mean"] for c in components})
default_wcme = pd.Series(
    {c: summary.loc[("wcme", "mean", col), "mean"] for c, col in zip(components, synthetic.TABLE1_COLUMNS)}
)
default_oracle = pd.Series(
    {c: summary.loc[("oracle", "mean", col), "mean"] for c, col in zip(components, synthetic.TABLE1_COLUMNS)}
)

# %% [markdown]
# The headline table.

# %%
chosen = by_reading.loc["paper-consistent"]
below_floor = [c for c in components if paper_row[c] < floor_row[c]]

# %% [markdown]
# The headline table, one row per Table 1 row.

# %%
headline = pd.DataFrame(
    {
        "paper": paper_row,
        "noise floor (0.2 m, undeformed)": floor_row,
        "WCME, default": default_wcme,
        "WCME / oracle, default": default_wcme / default_oracle,
        "WCME, paper-consistent": pd.Series({c: chosen[f"{c}_mean"] for c in components}),
        "WCME / oracle, paper-consistent": pd.Series({c: chosen[f"{c}_mean_ratio"] for c in components}),
    }
)

# %%
# NBVAL_CHECK_OUTPUT
print(headline.T.map(lambda v: f"{v:.3g}").to_string())
print("paper values below the face-sized noise floor:", ", ".join(below_floor) or "none")

# %% [markdown]
# Which of the paper's twelve entries hold under each reading (rule R1 of
# the ledger: within a factor 1.25 holds, within √10 partly), and how
# WCME / oracle on rot x and the distance to the paper depend on the
# direction, the size and the peak.

# %%
entries = [f"{c}_{s}" for s in ("mean", "max") for c in components]
shown = [r for r in by_reading.index if r != "noise floor"]
verdicts = pd.DataFrame(
    {
        entry: [
            claims.PAPER_NUMBER.verdict(by_reading.loc[r, entry], table1.paper_value(entry)) for r in shown
        ]
        for entry in entries
    },
    index=shown,
)

# %%
# NBVAL_CHECK_OUTPUT
print(verdicts.loc[["paper-consistent"]].T.to_string())

# %%
fig = plotting.table1_verdict_figure(verdicts, entries)
plotting.savefig("table1_synthetic_errors_readings")

# %% [markdown]
# How WCME / oracle on rot x and the distance to the paper depend on the
# direction, the size and the peak.

# %%
fig = plotting.table1_readings_figure(
    by_reading,
    distance,
    shown=shown,
    widths=READING_WIDTHS,
    peaks_mm=READING_PEAKS_MM,
    default_peak_mm=DEFAULT_PEAK_MM,
    ratio_limit=RATIO_LIMIT,
    paper_consistent=paper_consistent,
)
plotting.savefig("table1_synthetic_errors_readings_trends", fig)

# %% [markdown]
# The headline numbers for the claims ledger: the default reading (mean over
# seeds and per seed), every reading of section 2.2 (mean over its seeds),
# the paper-consistent reading per seed, the noise floor and the paper's
# values quoted below.

# %%
measurements.record(
    "table1_synthetic_errors",
    **table1.recorded_errors(summary, runs),
    **table1.oracle_ratio_values(ratios),
    n_seeds=N_SEEDS,
    n_seeds_ransac_lts=int(runs[runs.method == "ransac"].seed.nunique()),
    n_frames=int(runs.n_frames.max()),
    n_frames_ransac_lts=int(runs[runs.method == "ransac"].n_frames.max()),
    model_width_m=model_params["width"],
    model_height_m=model_params["height"],
    rows_within_1p3x_oracle_mean=int(within["mean"].sum()),
    rows_within_1p3x_oracle_max=int(within["max"].sum()),
    ratio_limit=RATIO_LIMIT,
    noise_mm=sequence.noise * 1e3,
    n_table_rows=len(components),
    n_table_entries=len(entries),
)

# %% [markdown]
# The readings of section 2.2 and the paper-consistent one.

# %%
measurements.record(
    "table1_synthetic_errors",
    readings=table1.recorded_readings(by_reading, reading_runs, entries),
    paper_consistent_reading=paper_consistent,
    paper_consistent_per_seed=table1.per_seed_entries(
        reading_runs, paper_consistent, ("wcme", "oracle"), entries
    ),
    paper_distance={reading: d for reading, d in distance.items()},
    paper_consistent_distance=distance[paper_consistent],
    paper_consistent_choice_entries=", ".join(e.replace("_", " ") for e in CHOICE_ENTRIES),
    paper_consistent_choice_seeds=CHOICE_SEEDS,
    paper_consistent_held_out_seeds=READING_SEEDS - CHOICE_SEEDS,
    paper_consistent_held_out={f"wcme_{entry}": float(held_out[entry]) for entry in entries},
    paper_consistent_held_out_per_seed=table1.per_seed_entries(
        held_out_runs, paper_consistent, ("wcme",), entries
    ),
    default_reading=table1.reading_label(
        DEFAULT_WIDTH, synthetic.DEFAULT_OFFSET_DIRECTION_DEG, DEFAULT_PEAK_MM
    ),
    default_offset_direction_deg=synthetic.DEFAULT_OFFSET_DIRECTION_DEG,
    n_readings=len(distance),
    n_seeds_readings=READING_SEEDS,
    n_frames_readings=int(len(range(0, 400, READING_FRAME_STEP))),
    paper_consistent_holds=int((verdicts.loc["paper-consistent"] == "holds").sum()),
    paper_consistent_partly=int((verdicts.loc["paper-consistent"] == "partly").sum()),
    paper_consistent_differs=int((verdicts.loc["paper-consistent"] == "differs").sum()),
    paper_consistent_rot_x_ratio=chosen["rot_x_mean_ratio"],
    ratio_rot_x_0p2m_phi0=by_reading.loc[
        table1.reading_label(DEFAULT_WIDTH, OUT_OF_PLANE, DEFAULT_PEAK_MM), "rot_x_mean_ratio"
    ],
    ratio_rot_x_0p2m_phi90=by_reading.loc[
        table1.reading_label(DEFAULT_WIDTH, IN_PLANE, DEFAULT_PEAK_MM), "rot_x_mean_ratio"
    ],
)

# %% [markdown]
# The paper's values, the noise floor, and the size-free ratio of rot x to rot y error.

# %%
measurements.record(
    "table1_synthetic_errors",
    **{f"paper_mean_{c}": paper_row[c] for c in components},
    **{f"paper_max_{c}": table1.paper_value(f"{c}_max") for c in components},
    **{f"noise_floor_mean_{c}": floor_row[c] for c in components},
    noise_floor_per_seed={
        f"{c}_mean": floor_runs.sort_values("seed")[f"{c}_mean"].tolist() for c in components
    },
    paper_below_floor=", ".join(c.replace("_", " ") for c in below_floor) or "none",
    n_paper_below_floor=len(below_floor),
    paper_rot_x_over_rot_y=paper_row["rot_x"] / paper_row["rot_y"],
    floor_rot_x_over_rot_y=floor_row["rot_x"] / floor_row["rot_y"],
    default_rot_x_over_rot_y=default_wcme["rot_x"] / default_wcme["rot_y"],
    paper_consistent_rot_x_over_rot_y=chosen["rot_x_mean"] / chosen["rot_y_mean"],
    default_width_m=DEFAULT_WIDTH,
    default_peak_mm=DEFAULT_PEAK_MM,
    phi_out_of_plane=OUT_OF_PLANE,
    phi_in_plane=IN_PLANE,
)

# %% [markdown]
# Why WCME trails the oracle, and the sensitivity to the unstated choices.

# %%
deformed_used = composition[deformed_frames]
measurements.record(
    "table1_synthetic_errors",
    small_offset_sigma=SMALL_OFFSET_SIGMA,
    sensitivity_frames=SENSITIVITY_FRAMES,
    large_peak_mm=80.0,
    wcme_deformed_rotation_error_deg=per_frame.wcme[deformed_frames].mean(),
    oracle_deformed_rotation_error_deg=per_frame.oracle[deformed_frames].mean(),
    wcme_rest_rotation_error_deg=per_frame.wcme[~deformed_frames].mean(),
    oracle_rest_rotation_error_deg=per_frame.oracle[~deformed_frames].mean(),
    wcme_rest_rotation_error_1m_model_deg=sensitivity_table.loc[("1 × 1.5 m", "wcme"), "at rest"],
    wcme_over_oracle_all_frames_gaussian_bump=sensitivity_table.loc[
        ("pinned Gaussian bump", "wcme"), "vs_oracle"
    ],
    wcme_over_oracle_all_frames_unpinned_bump=sensitivity_table.loc[
        ("unpinned Gaussian bump", "wcme"), "vs_oracle"
    ],
    wcme_over_oracle_all_frames_default=sensitivity_table.loc[(DEFAULT, "wcme"), "vs_oracle"],
    wcme_over_oracle_all_frames_80mm=sensitivity_table.loc[("80 mm", "wcme"), "vs_oracle"],
    wcme_over_oracle_all_frames_clean_reference=sensitivity_table.loc[
        ("clean reference", "wcme"), "vs_oracle"
    ],
    least_squares_5sigma_deformed_deg=offset_fits["pinned thin-plate spline (default)"]
    .set_index("threshold_sigma")
    .deformed_error_deg[SMALL_OFFSET_SIGMA],
    mean_flexible_used_deformed=float(
        deformed_used.drop(columns=["amplitude_mm", "used", "rigid used"]).sum(axis=1).mean()
    ),
    mean_used_deformed=float(composition.used[deformed_frames].mean()),
)

# %% [markdown]
# The solver gaps are differences of two fits of one problem, and the 3-pass gap is round-off
# itself: they are recorded with the digits that survive another BLAS kernel (1 and 2).

# %%
GAP_DIGITS = {
    "gauss_newton_gap_deg": 1,
    "gauss_newton_gap_2_passes_deg": 2,
    "gauss_newton_gap_2_passes_per_seed_deg": 2,
}
measurements.record(
    "table1_synthetic_errors",
    significant=GAP_DIGITS,
    gauss_newton_gap_deg={str(k): v for k, v in gaps.items()},
    gauss_newton_gap_2_passes_deg=gaps[2],
    gauss_newton_gap_2_passes_per_seed_deg=gaps_per_seed,
)
# %% [markdown]
# ## Table 1 as a table
#
# The paper's layout (rotation and translation; mean and maximum absolute
# error per axis), every cell with the paper's value, ours on the default
# reading, ours on the paper-consistent reading and the noise floor; ours
# are coloured by the claims ledger's verdict on them (rule R1, computed from
# the numbers just recorded).

# %%
HTML(table1.table1_html(measurements.load()["table1_synthetic_errors"]))

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "table1_synthetic_errors",
    """
* **Below the noise floor at face size.** On the undeformed {model_width_m:g} × {model_height_m:g} m
  model with {noise_mm:g} mm noise, least squares on all points has mean rotation errors of
  {noise_floor_mean_rot_x:.3f} / {noise_floor_mean_rot_y:.3f} / {noise_floor_mean_rot_z:.3f}° against
  the paper's {paper_mean_rot_x:.3f} / {paper_mean_rot_y:.3f} / {paper_mean_rot_z:.3f}°: the paper's
  values for {paper_below_floor} are below what any estimator reaches at face size, so the paper's
  model cannot have been face-sized at this noise.
* **WCME / oracle, default reading** ({default_reading}, {n_seeds} seeds of {n_frames} frames): mean
  rot x {wcme_over_oracle_mean_rot_x:.2f}×, rot y {wcme_over_oracle_mean_rot_y:.2f}×, rot z
  {wcme_over_oracle_mean_rot_z:.2f}×, tran x / y / z {wcme_over_oracle_mean_tran_x:.2f} /
  {wcme_over_oracle_mean_tran_y:.2f} / {wcme_over_oracle_mean_tran_z:.2f}×; within {ratio_limit:g}×
  on {rows_within_1p3x_oracle_mean} of {n_table_rows} mean rows and {rows_within_1p3x_oracle_max} of {n_table_rows} max rows.
  WCME's mean errors are {wcme_mean_rot_x_deg:.3f} / {wcme_mean_rot_y_deg:.3f} /
  {wcme_mean_rot_z_deg:.3f}°.
* **The direction of the handle offsets decides WCME / oracle on rot x**: at {default_width_m:g} m and {default_peak_mm:g} mm it is
  {ratio_rot_x_0p2m_phi0:.2g}× with the offsets straight out of the plane (φ = {phi_out_of_plane:g}°) and
  {ratio_rot_x_0p2m_phi90:.2g}× in the plane (φ = {phi_in_plane:g}°). The size-free ratio of mean rot x to rot y
  error is {paper_rot_x_over_rot_y:.2f} in the paper, {floor_rot_x_over_rot_y:.2f} on undeformed
  data, {default_rot_x_over_rot_y:.2f} in our default: the paper's own pattern argues against an
  out-of-plane deformation.
* **Paper-consistent reading** (smallest RMS of log10(ours / paper) over the
  {paper_consistent_choice_entries} entries on the first {paper_consistent_choice_seeds} noise draw(s),
  {n_readings} readings): **{paper_consistent_reading}**, distance {paper_consistent_distance:.3f}.
  Over all draws {paper_consistent_holds} of the paper's {n_table_entries} entries hold there,
  {paper_consistent_partly} partly, {paper_consistent_differs} differ (the verdicts printed above; the
  claims ledger judges it on the {paper_consistent_held_out_seeds} held-out draws); WCME / oracle on rot x is {paper_consistent_rot_x_ratio:.2f}× and rot x / rot y
  {paper_consistent_rot_x_over_rot_y:.2f}.
""",
)

# %%
measurements.findings(
    "table1_synthetic_errors",
    """
* **Why WCME trails the oracle in the default reading:** while the deformation is a few noise levels
  it is absorbed by the first, all-points fit; once it separates, WCME still keeps flexible vertices
  displaced by less than about {small_offset_sigma:g} σ (on average {mean_flexible_used_deformed:.0f} flexible of
  {mean_used_deformed:.0f} used vertices while deformed), and least squares on the rigid vertices
  plus exactly the flexible ones below {small_offset_sigma:g} σ is as biased ({least_squares_5sigma_deformed_deg:.2f}°
  against WCME's {wcme_deformed_rotation_error_deg:.2f}° in deformed frames; the oracle
  {oracle_deformed_rotation_error_deg:.2f}°). At rest WCME beats the oracle
  ({wcme_rest_rotation_error_deg:.3f}° against {oracle_rest_rotation_error_deg:.3f}°) because it
  keeps the flexible half too.
* **Sensitivity** (one sequence of {sensitivity_frames} frames per variant, all frames): WCME / oracle is
  {wcme_over_oracle_all_frames_default:.2f}× by default, {wcme_over_oracle_all_frames_80mm:.2f}× at
  {large_peak_mm:g} mm, {wcme_over_oracle_all_frames_gaussian_bump:.2f}× for a local Gaussian bump pinned to the
  rigid part, {wcme_over_oracle_all_frames_unpinned_bump:.2f}× for a wider unpinned one, and
  {wcme_over_oracle_all_frames_clean_reference:.2f}× with a clean reference. The two Gauss-Newton
  passes of the paper's linearised solver differ from the closed form by at most
  {gauss_newton_gap_2_passes_deg:.1e}°.
* **The generator's default stays** face-sized and mostly out of the plane (φ =
  {default_offset_direction_deg:.1f}°): the rule is that a default is never chosen by how well it
  matches the paper's numbers. It is the hard case among the readings; the paper-consistent reading
  is reported beside it.
""",
)

# %%
workbook.print_versions()
