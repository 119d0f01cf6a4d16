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
# # Fig. 4: how many vertices WCME uses per frame
#
# **The paper's claim (Fig. 4, section 2.2).** On the synthetic sequence WCME
# uses more vertices while the model is undeformed and fewer while it
# deforms, and the count never drops to the number of truly rigid vertices
# (the blue part of Fig. 3a).
#
# The sequence is the one of `fig03_synthetic_motion` (same seed and the
# generator's defaults: 651 vertices, 315 truly rigid, thin-plate-spline
# deformation pinned to the rigid part, peak 2 cm, σ = 1 mm).

# %%
import numpy as np

from wcme import measurements, plotting, synthetic, table1, workbook

RANDOM_SEED = 3
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %%
sequence = synthetic.make_sequence(rng)
result = table1.run_methods(sequence, ("wcme",))["wcme"]
used = result.n_rigid
rigid_count = int(sequence.rigid_mask.sum())
at_rest = ~sequence.deformed

# %%
# NBVAL_CHECK_OUTPUT
print(f"{len(sequence.flexible)} vertices, {rigid_count} truly rigid")
print(
    f"vertices used: at rest {used[at_rest].mean():.1f} on average, deformed {used[~at_rest].mean():.1f}, "
    f"fewest {used.min()} (frame {int(np.argmin(used))}, amplitude "
    f"{sequence.amplitude[np.argmin(used)] * 1e3:.1f} mm)"
)

# %%
print(
    f"frames that hit the floor on the rigid set: {int(result.floor_hit.sum())}; "
    f"frames that reached the iteration cap: {int((~result.converged).sum())}"
)

# %% [markdown]
# The same count for other peak amplitudes (100 frames each: a rest and a
# deformation period, same noise; the default peak is the 400-frame sequence
# above, so its fewest count is the one printed there), to see how close it
# can come to the rigid count.

# %%
AMPLITUDES = (0.005, 0.02, 0.08)  # metres
counts_by_amplitude = table1.counts_by_amplitude(sequence, used, AMPLITUDES, seed=RANDOM_SEED)

# %% [markdown]
# The counts per frame, against the amplitude, and for the other peaks.

# %%
fig = plotting.vertex_counts_figure(sequence, used, counts_by_amplitude)
plotting.savefig("fig04_vertex_counts", fig)

# %% [markdown]
# Mean count by band of amplitude, split into truly rigid vertices and
# flexible ones by their offset in that frame (σ = 1 mm): the count falls off
# only once the deformation is several noise levels large.

# %%
# NBVAL_CHECK_OUTPUT
composition = table1.rigid_set_composition(sequence, result, edges_in_noise=(1, 5))
bands = table1.mean_by_amplitude(composition, edges_mm=(0, 1, 2, 5, 10, 15, 20))
print(bands.round(1).to_string())
for amplitude, (_, counts) in counts_by_amplitude.items():
    print(f"peak {amplitude * 1e3:g} mm: fewest vertices used {counts.min()} (truly rigid: {rigid_count})")

# %% [markdown]
# ## The two claims over seeds and readings
#
# Both claims again on 3 noise draws of the default sequence, and under
# other readings of section 2.2 (model width 0.2 or 1 m, handle offsets out
# of the plane, φ = 0°, the default 29.9°, or in it, 90°; 20 mm peak, first
# noise draw): the mean count while deformed over the count at rest, and the
# fewest used over the truly rigid count.

# %%
READING_SEEDS = 3
READING_WIDTHS = (0.2, 1.0)
READING_DIRECTIONS = (0.0, synthetic.DEFAULT_OFFSET_DIRECTION_DEG, 90.0)


# %% [markdown]
# The two ratios on each noise draw, then under each reading.

# %%
seed_ratios = [
    table1.count_ratios(synthetic.make_sequence(np.random.default_rng([RANDOM_SEED, k])))
    for k in range(READING_SEEDS)
]
reading_ratios = {
    table1.reading_label(width, direction, 20): table1.count_ratios(
        synthetic.make_sequence(
            np.random.default_rng([RANDOM_SEED, 0]),
            width=width,
            height=1.5 * width,
            offset_direction_deg=direction,
        )
    )
    for width in READING_WIDTHS
    for direction in READING_DIRECTIONS
}

# %%
# NBVAL_CHECK_OUTPUT
for k, (fewer, floor) in enumerate(seed_ratios):
    print(f"seed {k}: deformed / rest {fewer:.3f}, fewest / rigid {floor:.3f}")
for label, (fewer, floor) in reading_ratios.items():
    print(f"{label}: deformed / rest {fewer:.3f}, fewest / rigid {floor:.3f}")

# %%
measurements.record(
    "fig04_vertex_counts",
    min_vertices_used=int(used.min()),
    rigid_vertex_count=rigid_count,
    mean_used_at_rest=float(used[at_rest].mean()),
    mean_used_deformed=float(used[~at_rest].mean()),
    n_vertices=len(sequence.flexible),
    **{
        f"min_vertices_used_peak_{amplitude * 1e3:g}mm": int(counts.min())
        for amplitude, (_, counts) in counts_by_amplitude.items()
    },
    deformed_over_rest_per_seed=[fewer for fewer, _ in seed_ratios],
    fewest_over_rigid_per_seed=[floor for _, floor in seed_ratios],
    deformed_over_rest_by_reading={label: fewer for label, (fewer, _) in reading_ratios.items()},
    fewest_over_rigid_by_reading={label: floor for label, (_, floor) in reading_ratios.items()},
    fewest_over_rigid_lowest_reading=min(floor for _, floor in reading_ratios.values()),
    deformed_over_rest_highest_reading=max(fewer for fewer, _ in reading_ratios.values()),
    min_used_amplitude_mm=float(sequence.amplitude[np.argmin(used)] * 1e3),
    floor_hits=int(result.floor_hit.sum()),
    n_readings=len(reading_ratios),
    n_seeds=READING_SEEDS,
)
# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "fig04_vertex_counts",
    """
* **The paper's Fig. 4 holds on our sequence.** At rest WCME uses {mean_used_at_rest:.0f} of
  {n_vertices} vertices on average (the cut at twice the mean residual drops the noise's tail, so
  never quite all); while deforming it uses {mean_used_deformed:.0f} on average, and the fewest,
  {min_vertices_used} (at {min_used_amplitude_mm:.0f} mm), stays above the {rigid_vertex_count}
  truly rigid vertices. Frames that hit the floor on the rigid set: {floor_hits}.
* **Over seeds and readings** ({n_seeds} noise draws; {n_readings} readings of model size and
  offset direction): the deformed / rest ratio is at most {deformed_over_rest_highest_reading:.2f}
  and the fewest / rigid ratio at least {fewest_over_rigid_lowest_reading:.2f}.
* The gap to the rigid count is flexible vertices with offsets of a few noise levels; the Table 1
  notebook shows that they are what biases WCME. With a larger peak more of them move further
  (fewest {min_vertices_used_peak_80mm} at the largest peak, {min_vertices_used_peak_5mm} at the
  smallest), so "never down to the rigid count" is what a smooth deformation and the noise give, not
  a property of the method.
""",
)

# %%
workbook.print_versions()
