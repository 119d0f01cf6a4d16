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
# # Fig. 7: reconstruction from the first k eigenvectors
#
# **The paper's claim (Fig. 7, section 3).** The compensated deformation of
# the counting sequence is decomposed into basis shapes (eigenvectors). A
# face at a frame of high deformation is rebuilt from the first 1, 2, 3 and
# 8 of them; over the whole sequence the mean reconstruction error per
# vertex is 0.42 mm with 3 eigenvectors and 0.26 mm with 8, and below
# 0.3 mm from 8 on, so eight basis shapes suffice.
#
# **Our stand-in.** The generated talking face of `fig05a_deformation_error`
# (same seed and parameters), compensated by WCME. Our numbers depend on the
# generated model: five articulators drive the deformation (so it is close
# to rank five, plus the reference's noise) and the sensor noise is 0.2 mm
# per axis. They are not a reproduction of a capture we do not have; they
# show what the analysis gives on a sequence whose make-up is known.
#
# **Centred or not.** The paper does not say. We decompose the deformation
# as it is, relative to the first frame (not centred): then k = 0 is the
# reference face and a reconstruction from k eigenvectors uses exactly k
# shapes. Centring (PCA about the mean deformation) adds the mean shape on
# top of the k eigenvectors; its numbers are shown beside ours.

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from wcme import deformation, measurements, plotting, talking_face, workbook
from wcme.studies import face_figures

RANDOM_SEED = 5
rng = np.random.default_rng(RANDOM_SEED)
plotting.use_style()

# %%
SEQUENCE = talking_face.WORKBOOK_SEQUENCE  # shared by the Fig. 5-7 notebooks (the paper: 200 fps)
FRAMES_PER_SECOND, NOISE, PAUSE_RESIDUAL = SEQUENCE["fps"], SEQUENCE["noise"], SEQUENCE["pause_residual"]
CENTRE = False  # our choice (see above); the other is shown too
SHOWN_KS = (1, 2, 3, 8)  # the paper's panels
K_MAX = 20  # error curve from k = 0 to this
THRESHOLD = 0.0003  # m, the paper's "below 0.3 mm"
ENLARGE = 3  # displacements drawn this many times enlarged
PAPER_ERRORS_MM = {3: 0.42, 8: 0.26}
NOISE_LEVELS = (0.0001, 0.0002, 0.0003)  # m, for the sensitivity study
SENSITIVITY_FPS = 25  # a shorter run for the sensitivity study
SENSITIVITY_K_MAX = 10

# %%
sequence = talking_face.make_sequence(rng, fps=FRAMES_PER_SECOND, noise=NOISE, pause_residual=PAUSE_RESIDUAL)
face = sequence.face
compensated = deformation.analyse(sequence)
measured = compensated.deformation
print(f"{face.n_vertices} vertices, {sequence.n_frames} frames at {sequence.fps:g} fps")

# %% [markdown]
# Basis shapes of the compensated deformation, both ways (the Gram route is
# the SVD computed from the smaller Gram matrix; same shapes, faster).

# %%
bases = {
    centre: deformation.basis_shapes(measured, centre=centre, method="gram")
    for centre in (CENTRE, not CENTRE)
}
errors = {
    centre: deformation.reconstruction_error(measured, basis, ks=range(K_MAX + 1))
    for centre, basis in bases.items()
}
first_below = {
    centre: deformation.first_k_below(measured, basis, THRESHOLD) for centre, basis in bases.items()
}
noise_floor = NOISE * np.sqrt(8 / np.pi)  # mean length of one frame's noise vector

# %% [markdown]
# ## How the error floor depends on the noise
# The same generated face at three noise levels (a shorter run at
# 25 fps, compensated with the true head motion to isolate the noise; the
# mean error per vertex does not depend on the frame count for small k).

# %%
sensitivity, sensitivity_curves = {}, {}
for level in NOISE_LEVELS:
    varied = talking_face.make_sequence(
        np.random.default_rng(RANDOM_SEED), fps=SENSITIVITY_FPS, noise=level, pause_residual=PAUSE_RESIDUAL
    )
    varied_deformation = deformation.compensated_deformation(
        varied.reference, varied.frames, varied.true_motion()
    )
    varied_basis = deformation.basis_shapes(varied_deformation, centre=CENTRE, method="gram")
    curve_k = deformation.reconstruction_error(
        varied_deformation, varied_basis, ks=range(SENSITIVITY_K_MAX + 1)
    )
    sensitivity_curves[level] = curve_k
    sensitivity[f"{level * 1e3:g} mm"] = {
        **{f"k = {k} [mm]": curve_k[k] * 1e3 for k in SHOWN_KS},
        "noise floor [mm]": level * np.sqrt(8 / np.pi) * 1e3,
    }

# %% [markdown]
# ## The face rebuilt at a frame of high deformation
# The frame with the largest mean vertex distance after compensation (the
# paper shows its frame 1975). Grey: rebuilt from k eigenvectors; red
# wireframe: the compensated original. The panels show only the lower face
# (below `LOWER_FACE_BELOW_M`, the mouth and chin, where the deformation is;
# the upper face barely moves), displacements drawn enlarged.

# %%
shown_frame = int(np.argmax(deformation.frame_distance_summary(measured)["mean [m]"]))
basis = bases[CENTRE]
neutral_cm = sequence.reference * 100
original_cm = neutral_cm + ENLARGE * measured[shown_frame] * 100
LOWER_FACE_BELOW_M = 0.0  # metres: the top panels show the vertices with y below this
lower_face = face.vertices[:, 1] < LOWER_FACE_BELOW_M
lower_triangles = face.faces[lower_face[face.faces].all(axis=1)]

# %%
fig = plt.figure(figsize=(12, 8.5))
grid = fig.add_gridspec(2, 4, height_ratios=[1, 1.1])
for column, k in enumerate(SHOWN_KS):
    face_figures.draw_rebuilt_face(
        fig.add_subplot(grid[0, column]),
        basis,
        k,
        shown_frame,
        measured,
        sequence.reference,
        lower_triangles,
        enlarge=ENLARGE,
        sequence_error_mm=errors[CENTRE][k] * 1e3,
    )
face_figures.draw_error_curves(
    fig.add_subplot(grid[1, :2]), errors, CENTRE, PAPER_ERRORS_MM, THRESHOLD, noise_floor
)
face_figures.draw_noise_sensitivity(
    fig.add_subplot(grid[1, 2:]), sensitivity_curves, PAPER_ERRORS_MM, THRESHOLD, SENSITIVITY_FPS
)
fig.suptitle(
    f"Fig. 7: the face at frame {shown_frame} ({sequence.word_at(shown_frame)!r}) rebuilt from "
    f"k eigenvectors (grey) against the original (red), displacements ×{ENLARGE}; "
    f"top: the lower face only (y < {LOWER_FACE_BELOW_M * 100:g} cm)",
    fontsize=10,
)
fig.tight_layout()
plotting.savefig("fig07_eigen_reconstruction")
# %% [markdown]
# ## Headline numbers

# %%
# NBVAL_CHECK_OUTPUT
comparison = pd.DataFrame(
    {
        "paper [mm]": {k: PAPER_ERRORS_MM.get(k, np.nan) for k in (0,) + SHOWN_KS},
        "ours, not centred [mm]": {k: errors[False][k] * 1e3 for k in (0,) + SHOWN_KS},
        "ours, centred [mm]": {k: errors[True][k] * 1e3 for k in (0,) + SHOWN_KS},
    }
)
comparison.index.name = "k"
print(comparison.map(lambda value: f"{value:.3g}").to_string())
print(
    f"first k below 0.3 mm: not centred {first_below[False]}, centred {first_below[True]} "
    f"(paper: 8); rank {basis.shapes.shape[0]}"
)
print(
    f"noise floor {noise_floor * 1e3:.3f} mm; energy in the first 5 shapes "
    f"{bases[CENTRE].explained_variance_ratio[:5].sum():.4f}"
)

# %% [markdown]
# Beyond the first few shapes, each further one mostly fits noise, and the
# noise is spread over every frame: the k at which the curve crosses 0.3 mm
# then grows with the number of frames. Every second frame only:

# %%
half = measured[::2]
half_first_below = deformation.first_k_below(
    half, deformation.basis_shapes(half, centre=CENTRE, method="gram"), THRESHOLD
)

# %%
# NBVAL_CHECK_OUTPUT
print(
    f"first k below 0.3 mm with {len(half)} frames: {half_first_below} "
    f"(with {len(measured)} frames: {first_below[CENTRE]})"
)
print(f"sensitivity to the noise (true compensation, {SENSITIVITY_FPS} fps):")
print(pd.DataFrame(sensitivity).map(lambda value: f"{value:.3g}").to_string())

# %%
measurements.record(
    "fig07_eigen_reconstruction",
    **{f"error_k{k}_mm": errors[CENTRE][k] * 1e3 for k in SHOWN_KS},
    first_k_below_0p3mm=first_below[CENTRE],
    **{f"centred_error_k{k}_mm": errors[True][k] * 1e3 for k in SHOWN_KS},
    centred_first_k_below_0p3mm=first_below[True],
    first_k_below_0p3mm_half_frames=half_first_below,
    error_k0_mm=errors[CENTRE][0] * 1e3,
    noise_floor_mm=noise_floor * 1e3,
    centred=CENTRE,
    shown_frame=shown_frame,
    n_frames=sequence.n_frames,
    fps=sequence.fps,
    noise_m=NOISE,
    **{
        f"noise_{level * 1e3:g}mm_error_k8_mm".replace(".", "p"): sensitivity_curves[level][8] * 1e3
        for level in NOISE_LEVELS
    },
    **{f"paper_error_k{k}_mm": v for k, v in PAPER_ERRORS_MM.items()},
    paper_first_k_below=8,
    threshold_mm=THRESHOLD * 1e3,
    k_shown=list(SHOWN_KS),
    k_reference=0,
    noise_levels_low_mm=min(NOISE_LEVELS) * 1e3,
    noise_levels_high_mm=max(NOISE_LEVELS) * 1e3,
    shown_word=str(sequence.word_at(shown_frame)),
    **{
        f"shown_frame_error_k{k}_mm": error
        for k, error in face_figures.shown_frame_errors_mm(
            bases[CENTRE], measured, shown_frame, SHOWN_KS
        ).items()
    },
    energy_first_5_shapes=float(bases[CENTRE].explained_variance_ratio[:5].sum()),
    k3_over_floor=errors[CENTRE][3] / noise_floor,
    floor_over_sigma=float(np.sqrt(8 / np.pi)),
    paper_k8_implied_noise_mm=PAPER_ERRORS_MM[8] / np.sqrt(8 / np.pi),
)
# %% [markdown]
# ## What we found

# %%
measurements.findings(
    "fig07_eigen_reconstruction",
    """
* **Ours beside the paper's numbers** (mean reconstruction error per vertex over the whole sequence,
  not centred): k = {k_shown[0]}: {error_k1_mm:.3f} mm, k = {k_shown[1]}: {error_k2_mm:.3f} mm, **k = {k_shown[2]}: {error_k3_mm:.3f} mm
  (paper {paper_error_k3_mm:g} mm)**, **k = {k_shown[3]}: {error_k8_mm:.3f} mm (paper {paper_error_k8_mm:g} mm)**.
  The face rebuilt at frame {shown_frame} ("{shown_word}") errs by {shown_frame_error_k1_mm:.2f},
  {shown_frame_error_k2_mm:.2f}, {shown_frame_error_k3_mm:.2f} and {shown_frame_error_k8_mm:.2f} mm
  with {k_shown[0]}, {k_shown[1]}, {k_shown[2]} and {k_shown[3]} eigenvectors.
* **Our curve falls faster and then stays higher.** The generated deformation comes from five
  articulators: the first five shapes carry {energy_first_5_shapes:.1%} of the energy, and at k = {k_shown[2]}
  the error is {k3_over_floor:.3f} times the noise floor (the mean length of a noise vector, {floor_over_sigma:.3f} σ = {noise_floor_mm:.3f} mm), which is
  above {threshold_mm:g} mm, so the paper's "below {threshold_mm:g} mm from k = {paper_first_k_below}
  on" does not hold here. The curve first drops below {threshold_mm:g} mm at
  k = {first_k_below_0p3mm}; that counts shapes that fit noise, not deformation: it falls to
  {first_k_below_0p3mm_half_frames} when we keep every second frame.
* **What the paper's numbers suggest.** At {noise_levels_low_mm:g} mm of noise our error at k = {k_shown[3]} is
  {noise_0p1mm_error_k8_mm:.3f} mm, at {noise_levels_high_mm:g} mm it is {noise_0p3mm_error_k8_mm:.3f} mm,
  and the floor is always {floor_over_sigma:.2f} σ. If the paper's noise were isotropic and Gaussian,
  its {paper_error_k8_mm:g} mm at k = {k_shown[3]} would put the noise at about {paper_k8_implied_noise_mm:.2f} mm
  per axis or less. Its slower fall from k = {k_shown[2]} to k = {k_shown[3]} suggests a real face with more independent
  modes of deformation than our five articulators. Both are readings of its numbers, not something we
  can check.
* **Centring.** We do not centre, so a k-shape reconstruction holds exactly k shapes and k = {k_reference} is the
  reference face. Centring only helps at small k, where its mean shape acts as an extra one
  ({centred_error_k1_mm:.3f} mm at k = {k_shown[0]}, {centred_error_k2_mm:.3f} mm at k = {k_shown[1]}); at k = {k_shown[2]} the two are
  {centred_error_k3_mm:.3f} and {error_k3_mm:.3f} mm, and centred the curve first drops below
  {threshold_mm:g} mm at k = {centred_first_k_below_0p3mm}.
""",
)

# %%
workbook.print_versions()
