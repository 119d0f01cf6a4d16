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
# # Fig. 3: the synthetic test model and the rotation WCME recovers
#
# **The paper's claim (Fig. 3, section 2.2).** The test model has 651
# vertices and 1200 triangles; about half of them are flexible (3a, red) and
# the rest only move rigidly (blue). A sine-shaped rotation, phase-shifted
# between the axes and within ±10°, is applied to the whole model, and the
# rotation WCME estimates follows the applied one on every axis (3b).
#
# The model's shape and size are not given. Ours (`wcme.synthetic`): a 21 × 31
# vertex grid (exactly 651 vertices, 1200 triangles) bent into a face-sized
# cap, 0.2 m wide and 0.3 m high, 6 cm deep; the lower 16 rows (336 vertices,
# the "chin" half) are flexible. Two vertices like mouth corners are offset,
# and a thin-plate-spline RBF pinned to zero on the rigid part carries the
# offset to the other flexible vertices, with rest and sin²-shaped
# deformation periods (peak 2 cm). Noise: σ = 1 mm per vertex and axis, also
# on the reference. The Table 1 notebook shows how much the size and the
# deformation model matter.

# %%
import numpy as np

import wcme
from wcme import measurements, plotting, synthetic, workbook

RANDOM_SEED = 3
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %%
sequence = synthetic.make_sequence(rng)
mesh, flexible = sequence.mesh, sequence.flexible

# %%
# NBVAL_CHECK_OUTPUT
print(
    f"{len(mesh.vertices)} vertices, {len(mesh.faces)} triangles, {flexible.sum()} flexible "
    f"({flexible.mean():.1%}), {sequence.n_frames} frames"
)
print(
    f"applied rotation within ±{np.abs(sequence.euler_deg).max():.2f}°, "
    f"translation within ±{np.abs(sequence.translation).max() * 1e3:.2f} mm, "
    f"peak deformation {sequence.amplitude.max() * 1e3:.0f} mm"
)

# %% [markdown]
# ## Fig. 3a: the test model
#
# Front view (x–y) and side view (z–y) with the rigid part blue and the
# flexible part red; the two offset vertices are marked, and the side view
# shows the deformation at its peak.

# %%
fig = plotting.synthetic_model_figure(sequence)
plotting.savefig("fig03_synthetic_motion_model", fig)

# %% [markdown]
# ## Fig. 3b: applied and estimated rotation
#
# WCME with the paper's settings (cos² weights, run until the residuals stop
# changing) on every frame against the noisy reference.

# %%
result = wcme.estimate(sequence.reference, sequence.frames)
errors = sequence.pose_errors(result)

# %%
fig = plotting.applied_and_estimated_figure(sequence, result)
plotting.savefig("fig03_synthetic_motion", fig)

# %% [markdown]
# The estimate follows the applied rotation closely enough that the curves
# overlap at this scale; the bottom panel shows the absolute error, which
# rises in the deformation periods (green), mostly about the x axis, and most
# where the deformation starts and ends (a few millimetres), not at its peak.

# %%
# NBVAL_CHECK_OUTPUT
at_rest = ~sequence.deformed
print("mean |error| [deg], x y z:  all frames", errors.iloc[:, :3].mean().round(4).tolist())
print("                            at rest   ", errors[at_rest].iloc[:, :3].mean().round(4).tolist())
print("                            deformed  ", errors[~at_rest].iloc[:, :3].mean().round(4).tolist())
print(
    f"largest |error| {errors.iloc[:, :3].to_numpy().max():.3f} deg against an applied range of "
    f"±{np.abs(sequence.euler_deg).max():.1f} deg"
)

# %%
measurements.record(
    "fig03_synthetic_motion",
    n_vertices=len(mesh.vertices),
    n_triangles=len(mesh.faces),
    n_flexible=int(flexible.sum()),
    max_applied_rotation_deg=float(np.abs(sequence.euler_deg).max()),
    wcme_mean_error_rot_x_deg=errors.iloc[:, 0].mean(),
    wcme_mean_error_rot_y_deg=errors.iloc[:, 1].mean(),
    wcme_mean_error_rot_z_deg=errors.iloc[:, 2].mean(),
    wcme_max_error_deg=errors.iloc[:, :3].to_numpy().max(),
    flexible_percent=100 * float(flexible.mean()),
    max_applied_translation_mm=float(np.abs(sequence.translation).max() * 1e3),
    **{
        f"wcme_{phase}_error_rot_{axis}_deg": part.iloc[:, i].mean()
        for phase, part in (("rest", errors[at_rest]), ("deformed", errors[~at_rest]))
        for i, axis in enumerate("xyz")
    },
    peak_deformation_mm=float(sequence.amplitude.max() * 1e3),
)
# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "fig03_synthetic_motion",
    """
* The generator gives the paper's counts exactly: {n_vertices} vertices, {n_triangles} triangles,
  {n_flexible} flexible ({flexible_percent:.1f} %), rotation within ±{max_applied_rotation_deg:.0f}°
  and translation within ±{max_applied_translation_mm:.0f} mm, sine-shaped and phase-shifted
  (Fig. 3a, 3b).
* As in the paper's Fig. 3b, the WCME rotation lies on the applied one on all three axes at the
  plot's scale: mean absolute errors of {wcme_mean_error_rot_x_deg:.2g}° (x),
  {wcme_mean_error_rot_y_deg:.2g}° (y) and {wcme_mean_error_rot_z_deg:.2g}° (z), the largest
  {wcme_max_error_deg:.2f}°.
* Unlike what Fig. 3b lets one see, the error is not uniform: at rest it is
  {wcme_rest_error_rot_x_deg:.2g} / {wcme_rest_error_rot_y_deg:.2g} / {wcme_rest_error_rot_z_deg:.2g}°
  (x / y / z); in the deformation periods {wcme_deformed_error_rot_x_deg:.2g} /
  {wcme_deformed_error_rot_y_deg:.2g} / {wcme_deformed_error_rot_z_deg:.2g}°, largest about x (the axis
  the chin deformation, mostly out of the model's plane, tilts the face about). The peaks sit where
  the deformation starts and ends, at amplitudes of a few millimetres, not at the
  {peak_deformation_mm:.0f} mm peak. Why, and how this depends on the direction of the deformation
  and the model's size, is in `table1_synthetic_errors`.
""",
)

# %%
workbook.print_versions()
