"""The paper's synthetic test (section 2.2, Fig. 3a, Fig. 4), with its ground truth.

The paper gives: a test model of 651 vertices and 1200 triangles, about half
of them flexible; sine-shaped rotation and translation on all three axes,
phase-shifted, within ±10° and ±0.01 m; deformation by offsetting two
vertices and interpolating the rest with a radial basis function, its
amplitude a wave (Fig. 4, green); Gaussian noise of σ = 0.001 m per vertex and
axis. Everything else is a named parameter of :func:`make_sequence` with a
default documented there. The choice that matters most is the model's
physical size (rotation errors scale with 1/size); the notebooks show that
dependence instead of fixing it to match Table 1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import trimesh
from scipy.interpolate import RBFInterpolator
from scipy.spatial.transform import Rotation

#: Column names of Table 1, in the paper's order.
TABLE1_COLUMNS = ["rot x [deg]", "rot y [deg]", "rot z [deg]", "tran x [m]", "tran y [m]", "tran z [m]"]


def grid_faces(n_cols: int, n_rows: int) -> np.ndarray:
    """Triangles of an ``n_rows × n_cols`` vertex grid (row-major), two per cell, ``(M, 3)``."""
    index = np.arange(n_rows * n_cols).reshape(n_rows, n_cols)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    return np.concatenate([np.column_stack([a, c, b]), np.column_stack([b, c, d])])


def make_model(*, n_cols: int = 21, n_rows: int = 31, width: float = 0.2, height: float = 0.3,
               depth: float = 0.06, flexible_fraction: float = 0.5):
    """The test model: a face-like cap on an ``n_rows × n_cols`` grid (Fig. 3a).

    Parameters
    ----------
    n_cols, n_rows : int
        Grid size; 21 × 31 gives the paper's 651 vertices and 1200 triangles.
    width, height : float, metres
        Extent in x and y. The paper does not state the size; 0.2 × 0.3 m is
        face-sized (the paper's Table 1 errors fit a model nearer a metre).
    depth : float, metres
        Bulge of the cap in z at its centre (an elliptic paraboloid).
    flexible_fraction : float in (0, 1)
        Share of grid rows, from the bottom (the "chin"), that deform; 0.5
        gives 16 of 31 rows, 336 of 651 vertices.

    Returns
    -------
    mesh : trimesh.Trimesh
        Vertices in grid order (``process=False``), metres.
    flexible : (N,) bool array
    """
    if n_cols < 2 or n_rows < 2:
        raise ValueError(f"the grid needs at least 2 × 2 vertices; got {n_rows} × {n_cols}")
    if not 0 < flexible_fraction < 1:
        raise ValueError(f"flexible_fraction={flexible_fraction!r} must lie strictly between 0 and 1")
    if not (width > 0 and height > 0):
        raise ValueError(f"width and height must be positive lengths in metres; got {width}, {height}")
    u, v = np.meshgrid(np.linspace(-0.5, 0.5, n_cols), np.linspace(-0.5, 0.5, n_rows))
    x, y = u.ravel() * width, v.ravel() * height
    z = depth * (1 - (2 * u.ravel()) ** 2 * 0.6 - (2 * v.ravel()) ** 2 * 0.4)
    vertices = np.column_stack([x, y, z])
    mesh = trimesh.Trimesh(vertices=vertices, faces=grid_faces(n_cols, n_rows), process=False)
    n_flexible_rows = int(np.clip(np.floor(flexible_fraction * n_rows + 0.5), 1, n_rows - 1))
    rows = np.repeat(np.arange(n_rows), n_cols)
    flexible = rows < n_flexible_rows
    return mesh, flexible


def amplitude_wave(n_frames: int, *, rest_frames: int = 50, deform_frames: int = 50,
                   max_deformation: float = 0.02, start_with_rest: bool = True) -> np.ndarray:
    """Deformation amplitude per frame (Fig. 4, green): rests and sin²-shaped bursts.

    Parameters
    ----------
    n_frames : int
    rest_frames, deform_frames : int
        Lengths of the alternating rest and deformation periods.
    max_deformation : float, metres
        Peak offset of the two handle vertices.
    start_with_rest : bool

    Returns
    -------
    (F,) array, metres, zero in rest periods.
    """
    if rest_frames < 0 or deform_frames < 1:
        raise ValueError("rest_frames must be >= 0 and deform_frames >= 1")
    cycle = rest_frames + deform_frames
    phase = (np.arange(n_frames) + (0 if start_with_rest else rest_frames)) % cycle - rest_frames
    burst = np.where(phase >= 0, np.sin(np.pi * np.clip(phase, 0, None) / deform_frames) ** 2, 0.0)
    return max_deformation * burst


def deformation_field(mesh, flexible, *, handles=None, handle_offsets=None,
                      kernel: str = "thin_plate_spline", pin_rigid: bool = True) -> np.ndarray:
    """Per-vertex offset for a unit handle offset, ``(N, 3)``, metres per metre of amplitude.

    Two handle vertices of the flexible part get the given offsets; every
    other vertex is interpolated by :class:`scipy.interpolate.RBFInterpolator`.
    With ``pin_rigid`` the rigid vertices are interpolation sites of zero
    offset, so the deformation fades smoothly from the handles to the rigid
    part (the rigid part only moves rigidly either way).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    flexible : (N,) bool array
    handles : pair of int, optional
        Vertex indices; by default the flexible vertices nearest to
        (±0.25 width, middle of the flexible rows), like two mouth corners.
    handle_offsets : (2, 3) array, optional
        Offset directions (unit amplitude); default outward and down,
        mirrored left/right: (∓0.3, -0.4, 0.87) normalised.
    kernel : str
        RBF kernel name for scipy (default the thin-plate spline).
    pin_rigid : bool
        Interpolate with zero offset at every rigid vertex.
    """
    vertices = np.asarray(mesh.vertices)
    flexible = np.asarray(flexible, bool)
    if handles is None:
        span = vertices.max(axis=0) - vertices.min(axis=0)
        middle_y = np.median(vertices[flexible, 1])
        targets = [(-0.25 * span[0], middle_y), (0.25 * span[0], middle_y)]
        candidates = np.flatnonzero(flexible)
        handles = [int(candidates[np.argmin((vertices[candidates, 0] - tx) ** 2
                                            + (vertices[candidates, 1] - ty) ** 2)])
                   for tx, ty in targets]
    handles = [int(h) for h in handles]
    if len(handles) != 2 or len(set(handles)) != 2 or not all(flexible[h] for h in handles):
        raise ValueError(f"handles={handles!r} must be two different flexible vertices")
    if handle_offsets is None:
        handle_offsets = np.array([[-0.3, -0.4, 0.87], [0.3, -0.4, 0.87]])
    handle_offsets = np.asarray(handle_offsets, float)
    if handle_offsets.shape != (2, 3):
        raise ValueError(f"handle_offsets must have shape (2, 3); got {handle_offsets.shape}")
    handle_offsets = handle_offsets / np.linalg.norm(handle_offsets, axis=1, keepdims=True)
    sites, values = vertices[handles], handle_offsets
    if pin_rigid:
        sites = np.vstack([vertices[~flexible], sites])
        values = np.vstack([np.zeros(((~flexible).sum(), 3)), values])
    field = RBFInterpolator(sites, values, kernel=kernel)(vertices)
    field[~flexible] = 0.0
    field[handles] = handle_offsets
    return field


def sine_motion(n_frames: int, *, max_rotation_deg: float = 10.0, max_translation: float = 0.01,
                rotation_period: float = 200.0, translation_period: float = 150.0,
                rotation_phases=(0.0, 2 * np.pi / 3, 4 * np.pi / 3),
                translation_phases=(np.pi / 3, np.pi, 5 * np.pi / 3)):
    """Sine-shaped rigid motion on all three axes, phase-shifted (Fig. 3b, blue).

    Returns
    -------
    rotation : (F, 3, 3) array
        Extrinsic x-y-z Euler angles ``max_rotation_deg · sin(2π f / period + phase)``.
    translation : (F, 3) array, metres
    euler_deg : (F, 3) array, the applied angles
    """
    frame = np.arange(n_frames)[:, None]
    euler = max_rotation_deg * np.sin(2 * np.pi * frame / rotation_period + np.asarray(rotation_phases))
    translation = max_translation * np.sin(2 * np.pi * frame / translation_period
                                           + np.asarray(translation_phases))
    rotation = Rotation.from_euler("xyz", euler, degrees=True).as_matrix()
    return rotation, translation, euler


@dataclass(frozen=True)
class SyntheticSequence:
    """A synthetic test sequence and its ground truth.

    ``frames[f] = rotation[f] @ (model + amplitude[f] · field) + translation[f] + noise``

    Attributes
    ----------
    mesh : trimesh.Trimesh
        The undeformed model (651 vertices, 1200 triangles by default).
    flexible : (N,) bool array
        Vertices that deform (red in Fig. 3a); the rest only move rigidly.
    reference : (N, 3) array, metres
        The reference shape given to the estimators (the model, plus noise
        when ``noisy_reference``).
    frames : (F, N, 3) array, metres
    rotation : (F, 3, 3) array
        Applied rotation (model → frame).
    translation : (F, 3) array, metres
    euler_deg : (F, 3) array
        Applied extrinsic x-y-z angles.
    amplitude : (F,) array, metres
        Handle offset per frame (Fig. 4, green).
    deformation : (F, N, 3) array, metres
        Offsets in model coordinates, before the rigid motion.
    noise : float, metres
    params : dict
        Every parameter the sequence was made with.
    """

    mesh: trimesh.Trimesh
    flexible: np.ndarray
    reference: np.ndarray
    frames: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    euler_deg: np.ndarray
    amplitude: np.ndarray
    deformation: np.ndarray
    noise: float
    params: dict

    @property
    def rigid_mask(self) -> np.ndarray:
        """The truly rigid vertices, ``(N,)`` (blue in Fig. 3a)."""
        return ~self.flexible

    @property
    def displaced(self) -> np.ndarray:
        """Vertices with a non-zero deformation in each frame, ``(F, N)`` bool."""
        return np.linalg.norm(self.deformation, axis=2) > 0

    def pose_errors(self, result) -> pd.DataFrame:
        """Absolute error of the estimated head pose per frame, Table 1's six columns.

        Rotation errors compare extrinsic x-y-z Euler angles in degrees;
        translation errors the pose translation in metres.
        """
        rotation, translation = result.pose()
        euler = Rotation.from_matrix(rotation).as_euler("xyz", degrees=True)
        data = np.column_stack([np.abs(euler - self.euler_deg), np.abs(translation - self.translation)])
        table = pd.DataFrame(data, columns=TABLE1_COLUMNS)
        table.index.name = "frame"
        return table

    def rotation_error_deg(self, result) -> np.ndarray:
        """Angle of the residual rotation between estimate and truth per frame, ``(F,)`` degrees."""
        residual = np.einsum("fij,fjk->fik", result.rotation, self.rotation)
        return np.degrees(Rotation.from_matrix(residual).magnitude())


def make_sequence(rng: np.random.Generator, *, n_frames: int = 400, noise: float = 0.001,
                  noisy_reference: bool = True, max_deformation: float = 0.02,
                  rest_frames: int = 50, deform_frames: int = 50, kernel: str = "thin_plate_spline",
                  pin_rigid: bool = True, handles=None, handle_offsets=None,
                  max_rotation_deg: float = 10.0, max_translation: float = 0.01,
                  rotation_period: float = 200.0, translation_period: float = 150.0,
                  **model_options) -> SyntheticSequence:
    """Make the paper's synthetic test sequence (section 2.2).

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness (the noise).
    n_frames : int
        Frames to estimate (default 400: four rest and four deformation periods).
    noise : float, metres
        Standard deviation of the Gaussian noise per vertex and axis (paper: 0.001).
    noisy_reference : bool
        Whether the reference carries its own noise, as the paper's first
        frame would (default True); False gives the estimators the clean model.
    max_deformation : float, metres
        Peak offset of the two handle vertices (paper: not stated; 0.02).
    rest_frames, deform_frames : int
        Lengths of the rest and deformation periods of the amplitude wave.
    kernel, pin_rigid, handles, handle_offsets
        The deformation field, see :func:`deformation_field`.
    max_rotation_deg, max_translation, rotation_period, translation_period
        The rigid motion, see :func:`sine_motion` (paper: ±10°, ±0.01 m).
    **model_options
        Passed to :func:`make_model` (``width``, ``height``, ``flexible_fraction`` ...).
    """
    if not noise >= 0:
        raise ValueError(f"noise={noise!r} must be a non-negative standard deviation in metres")
    if int(n_frames) < 1:
        raise ValueError(f"n_frames={n_frames!r} must be at least 1")
    mesh, flexible = make_model(**model_options)
    model = np.asarray(mesh.vertices)
    field = deformation_field(mesh, flexible, handles=handles, handle_offsets=handle_offsets,
                              kernel=kernel, pin_rigid=pin_rigid)
    amplitude = amplitude_wave(n_frames, rest_frames=rest_frames, deform_frames=deform_frames,
                               max_deformation=max_deformation)
    rotation, translation, euler = sine_motion(
        n_frames, max_rotation_deg=max_rotation_deg, max_translation=max_translation,
        rotation_period=rotation_period, translation_period=translation_period)
    deformation = amplitude[:, None, None] * field[None]
    shapes = model[None] + deformation
    frames = np.einsum("fij,fnj->fni", rotation, shapes) + translation[:, None, :]
    frames = frames + rng.normal(scale=noise, size=frames.shape)
    reference = model + (rng.normal(scale=noise, size=model.shape) if noisy_reference else 0.0)
    params = dict(n_frames=n_frames, noise=noise, noisy_reference=noisy_reference,
                  max_deformation=max_deformation, rest_frames=rest_frames,
                  deform_frames=deform_frames, kernel=kernel, pin_rigid=pin_rigid,
                  max_rotation_deg=max_rotation_deg, max_translation=max_translation,
                  rotation_period=rotation_period, translation_period=translation_period,
                  **model_options)
    return SyntheticSequence(mesh=mesh, flexible=flexible, reference=reference, frames=frames,
                             rotation=rotation, translation=translation, euler_deg=euler,
                             amplitude=amplitude, deformation=deformation, noise=noise,
                             params=params)
