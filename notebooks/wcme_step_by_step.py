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
# # WCME step by step: how the weights find the rigid points
#
# **The paper's claim (section 2.1).** A face moves as a whole (the head turns
# and shifts) while parts of it deform (the mouth, the cheeks). Weight
# Compensated Motion Estimation (WCME) recovers the motion of the whole
# without being told which points are rigid: it fits the motion by weighted
# least squares, gives every point a weight from how badly the fit explains
# it, and fits again, until the weights stop changing. Points that deform end
# with weight 0; the rest carry the fit.
#
# This page shows that loop on one frame of the workbook's synthetic model,
# one iteration at a time. It assumes only that you know least squares.

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import HTML

from wcme import measurements, plotting, stepwise, synthetic, workbook
from wcme.studies import step_study

RANDOM_SEED = 3
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %% [markdown]
# ## The idea in one paragraph
#
# We have a reference shape, N points **v₀(n)** (n = 1 … N, in metres), and a
# later frame of the same points, **v_f(n)**. We look for the rotation **R** (a
# 3 × 3 rotation matrix) and the translation **t** (a 3-vector, metres) that
# carry the frame back onto the reference, v₀(n) ≈ R·v_f(n) + t.
# Least squares would minimise Σₙ |v₀(n) − (R·v_f(n) + t)|², but
# then the deforming points pull the answer towards their own motion. WCME
# minimises the *weighted* sum Σₙ w(n)·|v₀(n) − (R·v_f(n) + t)|²
# and chooses the weights **w(n)** from the fit itself: after each fit, the
# residual of point n, **e(n)** = |v₀(n) − (R·v_f(n) + t)| (a distance in
# metres), is compared with the mean residual **ē** of the points that are
# still counted as rigid. A point that fits much worse than average gets a
# small weight, or none; then the fit is repeated with the new weights. The
# first fit (iteration 0) gives every point weight 1, which is plain least
# squares.

# %% [markdown]
# ## The weight function
#
# The paper's rule, written with the ratio e / ē (how many mean residuals
# a point is off): with x = e / (4ē) (the paper writes the 4 as
# π / arccos √0.5),
#
# * w = cos^p(π·x) while x < 0.5, i.e. e < 2ē;
# * w = 0 from e = 2ē on: the point leaves the *rigid set* (the
#   points ē is averaged over) and never comes back in this frame.
#
# The exponent **p** shapes how fast the weight falls. The paper compared
# p = 1, 2, 4 and 8 (its Fig. 2) and chose p = 2: a point exactly at the mean
# residual then gets weight cos²(π/4) = 0.5.

# %%
POWERS = (1, 2, 4, 8)
ratio = np.linspace(0, 2.5, 501)
weights_by_power = {p: stepwise.weight_of_ratio(ratio, power=p) for p in POWERS}

# %%
fig, ax = plt.subplots(figsize=(7, 4))
for p, weights in weights_by_power.items():
    ax.plot(
        ratio, weights, lw=2.5 if p == 2 else 1.2, label=rf"$\cos^{p}$" + (" (the paper's)" if p == 2 else "")
    )
ax.axvline(1, color="0.4", ls=":", lw=1)
ax.axhline(0.5, color="0.4", ls=":", lw=1)
ax.axvline(stepwise.CUT_RATIO, color="k", ls="--", lw=1, label="cut: w = 0 from e = 2ē")
plotting.decorate(ax, xlabel="e / ē, residual over the mean residual (no unit)", ylabel="weight w (no unit)")
ax.set_title("The WCME weight function for p = 1, 2, 4, 8")
plotting.savefig("wcme_step_by_step")

# %%
# NBVAL_CHECK_OUTPUT
at_mean = {p: float(stepwise.weight_of_ratio(1.0, power=p)) for p in POWERS}
print("weight at e = ē:", ", ".join(f"p = {p}: {w:.3f}" for p, w in at_mean.items()))
print(f"the cut sits at e / ē = {stepwise.CUT_RATIO:.3f}")

# %% [markdown]
# ## One frame of the synthetic model
#
# The model (`wcme.synthetic`, the paper's Fig. 3a) is a grid of 651
# vertices bent into a face-sized cap. Its lower half is *flexible*: two
# vertices there are pushed by up to 2 cm and drag their neighbours along.
# The upper half is *truly rigid*. The whole model is rotated and shifted
# (within ±10° and ±1 cm), and every coordinate gets Gaussian noise with
# standard deviation σ = 1 mm. We take the frame where the deformation peaks
# and know the true rotation, so we can see how far each estimate is off.

# %%
N_FRAMES = 100  # the first rest and deformation periods of the sequence
sequence = synthetic.make_sequence(rng, n_frames=N_FRAMES)
frame = int(np.argmax(sequence.amplitude))
vertices, truly_rigid = sequence.mesh.vertices, sequence.rigid_mask

# %%
# NBVAL_CHECK_OUTPUT
print(f"{len(vertices)} vertices, {truly_rigid.sum()} truly rigid, {(~truly_rigid).sum()} flexible")
print(
    f"frame {frame}: deformation {sequence.amplitude[frame] * 1e3:.0f} mm, noise σ = {sequence.noise * 1e3:.0f} mm"
)

# %% [markdown]
# ## The loop, iteration by iteration
#
# `stepwise.frame_history` runs the workbook's estimator (`wcme.estimate`)
# on this frame and records each pass: the weights, ē, the rigid set and
# the pose. (It does not reimplement the loop: pass k is the estimator
# stopped after k passes.)

# %%
history = stepwise.frame_history(sequence.reference, sequence.frames[frame])
rotation_error = history.rotation_error_deg(sequence.rotation[frame])
purity, kept = history.rigid_shares(truly_rigid)

# %%
steps = pd.DataFrame(
    {
        "ē [mm]": history.mean_residual * 1e3,
        "rigid set": history.n_rigid,
        "truly rigid share": purity,
        "rotation error [deg]": rotation_error,
    }
).rename_axis("iteration")
steps.head(12).round(3)

# %% [markdown]
# Read it row by row. Iteration 0 is least squares on all points: the
# deformed chin drags the rotation by several degrees. Its residuals are
# large on the chin, so ē is large and the chin's points fall beyond 2ē and
# out of the rigid set. Each later fit is closer to the true motion, the
# residuals of the rigid part shrink, ē shrinks with them, and more flexible
# points fall beyond 2ē. After a few iterations the rigid set stops
# changing and only the pose settles. The animation below plays the same
# iterations: (a) each vertex coloured by its weight on the model (crosses:
# out of the rigid set; the dashed line separates the truly rigid upper half),
# (b) every vertex at its e / ē on the weight curve, (c) the rotation
# error and (d) the size of the rigid set.

# %%
animation = stepwise.iteration_animation(
    history, vertices, truly_rigid, sequence.rotation[frame], iterations=stepwise.settling_iterations(history)
)
HTML(plotting.animation_html(animation))

# %%
fig, axes = stepwise.iteration_figure()
stepwise.draw_iteration(axes, history, history.n_iterations, vertices, truly_rigid, sequence.rotation[frame])
fig.suptitle(f"The last iteration ({history.n_iterations}): WCME on frame {frame} of the synthetic model")
plotting.savefig("wcme_step_by_step_iterations")

# %%
# NBVAL_CHECK_OUTPUT
print(f"rotation error: {rotation_error[0]:.2g}° after least squares, {rotation_error[-1]:.2g}° after WCME")
print(
    f"rigid set: {purity[0]:.0%} truly rigid at the start, {purity[-1]:.0%} at the end; "
    f"{kept[-1]:.0%} of the truly rigid vertices kept"
)

# %% [markdown]
# The rigid set shrinks towards the truly rigid vertices but does not reach
# them: the flexible vertices next to the rigid part move by less than the
# noise, and no rule on residuals can tell them from rigid ones (the paper's
# Fig. 4 notes the same: the count never falls to the rigid count).
#
# ## Choose the power p and the noise
#
# The same frame, run for every p of the paper's Fig. 2 and three noise
# levels (the same random draw, scaled). Move the sliders: each picture is the
# last iteration of that run, drawn as above.

# %%
NOISES_MM = (0.5, 1.0, 2.0)
runs = {}
for noise_mm in NOISES_MM:
    noisy = synthetic.make_sequence(
        np.random.default_rng(RANDOM_SEED), n_frames=N_FRAMES, noise=noise_mm * 1e-3
    )
    for p in POWERS:
        runs[p, noise_mm] = (noisy, stepwise.frame_history(noisy.reference, noisy.frames[frame], power=p))


# %%
images = {
    key: step_study.last_iteration_png(noisy, run, vertices, truly_rigid, frame)
    for key, (noisy, run) in runs.items()
}
HTML(plotting.image_slider(images, [("power p", POWERS), ("noise σ [mm]", NOISES_MM)]))

# %%
outcome = step_study.outcome_table(runs, truly_rigid, frame)
outcome.round(3)

# %% [markdown]
# ## Exercises
#
# Each is answered by changing a cell above and running the page again.
#
# 1. **p = 8.** In the loop cell, call `stepwise.frame_history(..., power=8)`.
#    Does the loop need more or fewer iterations, and does the final rotation
#    error go up or down? Look at panel (b) to see why.
#
# <details><summary>Answer</summary>
#
# More iterations: with cos⁸ a point at the mean residual already has a
# small weight (cos⁸(π/4), printed under the weight function), so the fit rests on the few best points, moves in smaller steps and
# settles later (the table above lists the iterations per p). The cut at
# 2ē is the same for every p, so the rigid set ends at about the same size.
# Whether the final error is lower depends on the noise: compare the rows of
# p = 2 and p = 8 at each noise level in the table. A steep weight lets a
# handful of points decide the pose, which helps when the rigid set still
# holds many slightly moved flexible points and hurts when their noise
# dominates; the paper's ordering of the powers (its Fig. 2) is a finding
# to test, not a rule.
#
# </details>
#
# 2. **Twice the noise.** Make the sequence with `noise=0.002`. What happens
#    to ē, to the rigid set and to the rotation error?
#
# <details><summary>Answer</summary>
#
# ē roughly doubles, so 2ē doubles too and flexible vertices that moved by
# less than about twice the new noise stay in the rigid set: it ends larger
# and less pure, and the rotation error grows (compare the rows with noise
# 2 mm in the table above). WCME can only reject what moves clearly more
# than the noise.
#
# </details>
#
# 3. **80 % flexible points.** Make the sequence with `flexible_fraction=0.8`
#    (only the top fifth of the model is rigid). Does WCME still find the
#    rigid part?
#
# <details><summary>Answer</summary>
#
# Not with cos²: the first fit follows the majority, which now deforms, so
# the rigid top gets the large residuals and the loop keeps almost every
# vertex; the rotation error barely falls. WCME assumes that most weight sits
# on points that do not deform. A steeper weight (p = 8) helps somewhat, by
# letting the best few points decide, but nothing in the rule can tell a
# small rigid part from a large deforming one.
#
# </details>
#
# 4. **No noise.** Make the sequence with `noise=0`. What is ē after the loop,
#    and why does the estimator need a floor on the residuals
#    (`resolution` in `wcme.wcme_weights`)?
#
# <details><summary>Answer</summary>
#
# The truly rigid vertices then fit exactly, so their residuals and ē go to
# zero (round-off only), and e / ē would divide by zero. The estimator
# raises residuals below the numerical resolution of the data to that
# resolution, which makes the weights of the rigid points 1 and returns the
# exact pose.
#
# </details>

# %%
measurements.record(
    "wcme_step_by_step",
    frame=frame,
    n_iterations=history.n_iterations,
    rotation_error_start_deg=float(rotation_error[0]),
    rotation_error_end_deg=float(rotation_error[-1]),
    rigid_start=int(history.n_rigid[0]),
    rigid_end=int(history.n_rigid[-1]),
    truly_rigid=int(truly_rigid.sum()),
    truly_rigid_share_end=float(purity[-1]),
    iterations_p8=int(runs[8, 1.0][1].n_iterations),
)

# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "wcme_step_by_step",
    """
* On frame {frame} of the synthetic model, least squares on all points is off by
  {rotation_error_start_deg:.2g}°; WCME's loop brings this to {rotation_error_end_deg:.2g}° in
  {n_iterations} iterations (cos², the paper's weight).
* The rigid set shrinks from {rigid_start} vertices to {rigid_end}, of which
  {truly_rigid_share_end:.0%} are truly rigid ({truly_rigid} vertices are); the rest move by
  less than the noise can reveal.
* With cos⁸ the same frame needs {iterations_p8} iterations.
""",
)

# %%
workbook.print_versions()
