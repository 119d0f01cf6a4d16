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

from wcme import measurements, plotting, synthetic, workbook

RANDOM_SEED = 3
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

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
sequence = synthetic.make_sequence(rng)
result = synthetic.run_methods(sequence, ("wcme",))["wcme"]
used = result.n_rigid
rigid_count = int(sequence.rigid_mask.sum())
at_rest = ~sequence.deformed

# %%
# NBVAL_CHECK_OUTPUT
print(f"{len(sequence.flexible)} vertices, {rigid_count} truly rigid")
print(f"vertices used: at rest {used[at_rest].mean():.1f} on average, deformed {used[~at_rest].mean():.1f}, "
      f"fewest {used.min()} (frame {int(np.argmin(used))}, amplitude "
      f"{sequence.amplitude[np.argmin(used)] * 1e3:.1f} mm)")

# %%
print(f"frames that hit the floor on the rigid set: {int(result.floor_hit.sum())}; "
      f"frames that reached the iteration cap: {int((~result.converged).sum())}")

# %% [markdown]
# The same count for other peak amplitudes (100 frames each: a rest and a
# deformation period, same noise), to see how close it can come to the rigid
# count.

# %%
AMPLITUDES = (0.005, 0.02, 0.08)  # metres
counts_by_amplitude = {}
for amplitude in AMPLITUDES:
    variant = synthetic.make_sequence(np.random.default_rng(RANDOM_SEED), n_frames=100,
                                      max_deformation=amplitude)
    counts = synthetic.run_methods(variant, ("wcme",))["wcme"].n_rigid
    counts_by_amplitude[amplitude] = (variant.amplitude, counts)

# %%
fig, (by_frame, by_amplitude, by_peak) = plt.subplots(
    1, 3, figsize=(15, 4.5), gridspec_kw=dict(width_ratios=[2.2, 1, 1.2]))
frame = np.arange(sequence.n_frames)
by_frame.plot(frame, used, color=plotting.COLORS["applied"], lw=1.2, label="vertices used by WCME")
by_frame.axhline(rigid_count, color="k", ls="--", lw=1, label=f"truly rigid vertices ({rigid_count})")
by_frame.axhline(len(sequence.flexible), color="0.5", ls=":", lw=1,
                 label=f"all vertices ({len(sequence.flexible)})")
plotting.deformation_axis(by_frame, frame, sequence.amplitude * 1e3, fill=False)
plotting.decorate(by_frame, title="(a) vertices used per frame (blue), deformation (green)", xlabel="frame",
                  ylabel="vertices used", ylim=(0, 680), legend=False)
by_frame.legend(loc="lower left", fontsize=8)

by_amplitude.scatter(sequence.amplitude * 1e3, used, s=8, color=plotting.COLORS["applied"])
by_amplitude.axhline(rigid_count, color="k", ls="--", lw=1)
plotting.decorate(by_amplitude, title="(b) against the amplitude", xlabel="deformation amplitude [mm]",
                  ylabel="vertices used", ylim=(0, 680))

peak_colours = ("tab:olive", "tab:blue", "tab:purple")
for (amplitude, (wave, counts)), colour in zip(counts_by_amplitude.items(), peak_colours):
    by_peak.plot(wave * 1e3 / (amplitude * 1e3), counts, ".", ms=4, color=colour,
                      label=f"peak {amplitude * 1e3:g} mm (fewest {counts.min()})")
by_peak.axhline(rigid_count, color="k", ls="--", lw=1)
plotting.decorate(by_peak, title="(c) other peak amplitudes", xlabel="amplitude / peak amplitude",
                  ylabel="vertices used", ylim=(0, 680))
by_peak.legend(fontsize=8, loc="lower left")
fig.suptitle("Fig. 4: vertices WCME uses, against the applied deformation")
fig.tight_layout()
plotting.savefig("fig04_vertex_counts");

# %% [markdown]
# Mean count by band of amplitude, split into truly rigid vertices and
# flexible ones by their offset in that frame (σ = 1 mm): the count falls off
# only once the deformation is several noise levels large.

# %%
# NBVAL_CHECK_OUTPUT
composition = synthetic.rigid_set_composition(sequence, result, edges_in_noise=(1, 5))
bands = synthetic.mean_by_amplitude(composition, edges_mm=(0, 1, 2, 5, 10, 15, 20))
print(bands.round(1).to_string())
for amplitude, (_, counts) in counts_by_amplitude.items():
    print(f"peak {amplitude * 1e3:g} mm: fewest vertices used {counts.min()} (truly rigid: {rigid_count})")

# %%
measurements.record(
    "fig04_vertex_counts",
    min_vertices_used=int(used.min()),
    rigid_vertex_count=rigid_count,
    mean_used_at_rest=float(used[at_rest].mean()),
    mean_used_deformed=float(used[~at_rest].mean()),
    n_vertices=len(sequence.flexible),
    **{f"min_vertices_used_peak_{amplitude * 1e3:g}mm": int(counts.min())
       for amplitude, (_, counts) in counts_by_amplitude.items()},
);

# %% [markdown]
# ## What we found
#
# * **The paper's Fig. 4 holds on our sequence.** At rest WCME uses 636 of
#   651 vertices on average (the cut at twice the mean residual drops the
#   noise's tail, about 2 %, so never quite all); while deforming it uses
#   483 on average, and the fewest, 365 (at 17 mm), stays above the 315
#   truly rigid vertices. The floor on the rigid set was never hit.
# * The count follows the amplitude with a sharp step: up to 5 mm WCME still
#   uses about 635 vertices, although in the 2–5 mm band 67 of them are
#   flexible vertices displaced by 5 σ or more (the deformation is absorbed
#   by the first fit and not separated); between 5 and 10 mm the count
#   drops, and at 15–20 mm it is 375: 309 truly rigid, 21 flexible ones
#   displaced by less than 1 σ, 40 by 1–5 σ and 5 by more.
# * The gap to the rigid count is those flexible vertices with offsets of a
#   few noise levels; the Table 1 notebook shows that they are what biases
#   WCME. With an 80 mm peak more of them move further and the fewest comes
#   to 320, five above the rigid count; with a 5 mm peak it stays at 617. So
#   "never down to the rigid count" is what a smooth deformation and the
#   noise give, not a property of the method.

# %%
workbook.print_versions()
