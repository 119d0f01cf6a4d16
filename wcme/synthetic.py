"""The paper's synthetic test (section 2.2, Fig. 3a, Fig. 4), with its ground truth.

The paper gives: a test model of 651 vertices and 1200 triangles, about half
of them flexible; sine-shaped rotation and translation on all three axes,
phase-shifted, within ±10° and ±0.01 m; deformation by offsetting two
vertices and interpolating the rest with a radial basis function, its
amplitude a wave (Fig. 4, green); Gaussian noise of σ = 0.001 m per vertex and
axis. Everything else is a named parameter of :func:`make_sequence` with a
default documented there. Two choices matter most: the model's physical
size (rotation errors scale with 1/size) and the direction of the two
handle offsets (``offset_direction_deg``: out of the model's plane a
deformation looks like a tilt about x to a rigid fit, in the plane it does
not). The notebooks show both dependences (:func:`wcme.table1.readings_runs`,
:func:`wcme.table1.readings_table`, :func:`wcme.table1.paper_distance`)
instead of fixing them to match Table 1; the Table 1 experiment itself is
:mod:`wcme.table1`.

The defaults stay face-sized (0.2 × 0.3 m) with the offsets about 30° from
the model's normal, the hardest of the plausible readings for WCME; the
rule is that a default is never chosen by how well it matches the paper's
numbers. Deformation fields whose interpolation system is ill-conditioned
(:func:`interpolation_condition` above :data:`MAX_CONDITION`) are refused,
since their values would rest on round-off.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
import trimesh
from numpy.typing import ArrayLike
from scipy.interpolate import RBFInterpolator
from scipy.spatial.transform import Rotation

from .motion import MotionEstimate

#: Column names of Table 1, in the paper's order.
TABLE1_COLUMNS = ["rot x [deg]", "rot y [deg]", "rot z [deg]", "tran x [m]", "tran y [m]", "tran z [m]"]


def grid_faces(n_cols: int, n_rows: int) -> np.ndarray:
    """Triangles of an ``n_rows × n_cols`` vertex grid (row-major), two per cell, ``(M, 3)``."""
    index = np.arange(n_rows * n_cols).reshape(n_rows, n_cols)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    return np.concatenate([np.column_stack([a, c, b]), np.column_stack([b, c, d])])


def make_model(
    *,
    n_cols: int = 21,
    n_rows: int = 31,
    width: float = 0.2,
    height: float = 0.3,
    depth: float = 0.06,
    flexible_fraction: float = 0.5,
) -> tuple[trimesh.Trimesh, np.ndarray]:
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


def amplitude_wave(
    n_frames: int,
    *,
    rest_frames: int = 50,
    deform_frames: int = 50,
    max_deformation: float = 0.02,
    start_with_rest: bool = True,
) -> np.ndarray:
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


#: The default direction of the handle offsets, degrees from +z towards the model's plane:
#: the offsets (∓0.3, -0.4, 0.87) normalised, "outward and down", mostly out of the plane.
DEFAULT_OFFSET_DIRECTION_DEG = float(np.degrees(np.arctan2(0.5, 0.87)))

#: Largest condition number accepted for the interpolation system of a deformation field.
MAX_CONDITION = 1e10

#: scipy's RBF kernels as functions of the scaled distance r (its documented definitions),
#: with the polynomial degree scipy adds by default.
_KERNELS = {
    "linear": (lambda r: -r, 0),
    "thin_plate_spline": (lambda r: _xlogx(r), 1),
    "cubic": (lambda r: r**3, 1),
    "quintic": (lambda r: -(r**5), 2),
    "multiquadric": (lambda r: -np.sqrt(r**2 + 1), 0),
    "inverse_multiquadric": (lambda r: 1 / np.sqrt(r**2 + 1), -1),
    "inverse_quadratic": (lambda r: 1 / (r**2 + 1), -1),
    "gaussian": (lambda r: np.exp(-(r**2)), -1),
}


def _xlogx(r):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(r > 0, r**2 * np.log(np.where(r > 0, r, 1.0)), 0.0)


def interpolation_condition(
    sites: ArrayLike,
    *,
    kernel: str = "thin_plate_spline",
    epsilon: float | None = None,
    degree: int | None = None,
) -> float:
    """Condition number of the RBF interpolation system on ``sites`` (N, 3), metres.

    The system scipy's :class:`~scipy.interpolate.RBFInterpolator` solves:
    the kernel matrix bordered by the added polynomial (its monomials on the
    sites centred and scaled to unit half-range, as scipy does). Above about
    1e10 the interpolated field depends on round-off: a change of the
    vertices far below any physical scale changes it visibly.
    """
    if kernel not in _KERNELS:
        raise ValueError(f"kernel={kernel!r} is not one of scipy's RBF kernels {sorted(_KERNELS)}")
    function, default_degree = _KERNELS[kernel]
    degree = default_degree if degree is None else int(degree)
    sites = np.asarray(sites, float)
    distance = np.linalg.norm(sites[:, None] - sites[None], axis=2)
    matrix = function((1.0 if epsilon is None else float(epsilon)) * distance)
    if degree >= 0:
        low, high = sites.min(axis=0), sites.max(axis=0)
        scaled = (sites - (low + high) / 2) / np.where(high > low, (high - low) / 2, 1.0)
        columns = [np.ones(len(sites))]
        if degree >= 1:
            columns += list(scaled.T)
        if degree >= 2:
            columns += [scaled[:, i] * scaled[:, j] for i in range(3) for j in range(i, 3)]
        poly = np.column_stack(columns)
        size = poly.shape[1]
        matrix = np.block([[matrix, poly], [poly.T, np.zeros((size, size))]])
    return float(np.linalg.cond(matrix))


def _nearest(points, target, candidates) -> int:
    """Index of the candidate nearest to ``target`` (x, y); ties (within 1e-9 of the spread) go
    to the lowest index, so a change of the vertices far below the grid spacing never flips it."""
    distance = np.hypot(points[candidates, 0] - target[0], points[candidates, 1] - target[1])
    scale = np.ptp(points[:, :2]) or 1.0
    return int(candidates[np.flatnonzero(distance <= distance.min() + 1e-9 * scale)[0]])


def handle_offset_directions(offset_direction_deg: float = DEFAULT_OFFSET_DIRECTION_DEG) -> np.ndarray:
    """The two handles' unit offsets for a direction φ, ``(2, 3)``.

    ``cos φ · ẑ + sin φ · (∓0.6, -0.8, 0)``: φ = 0° pushes both handles
    straight out of the model's plane (+z), φ = 90° moves them in the plane,
    outward and down, mirrored left/right; the default φ ≈ 29.9° is the
    offset (∓0.3, -0.4, 0.87) normalised.
    """
    phi = np.radians(float(offset_direction_deg))
    if not np.isfinite(phi):
        raise ValueError(f"offset_direction_deg={offset_direction_deg!r} must be a finite angle in degrees")
    return np.array(
        [
            [-0.6 * np.sin(phi), -0.8 * np.sin(phi), np.cos(phi)],
            [0.6 * np.sin(phi), -0.8 * np.sin(phi), np.cos(phi)],
        ]
    )


def deformation_field(
    mesh: trimesh.Trimesh,
    flexible: ArrayLike,
    *,
    handles: Sequence[int] | None = None,
    handle_offsets: ArrayLike | None = None,
    offset_direction_deg: float | None = None,
    kernel: str = "thin_plate_spline",
    pin_rigid: bool = True,
    epsilon: float | None = None,
    degree: int | None = None,
    max_condition: float = MAX_CONDITION,
) -> np.ndarray:
    """Per-vertex offset for a unit handle offset, ``(N, 3)``, metres per metre of amplitude.

    Two handle vertices of the flexible part get the given offsets; every
    other vertex is interpolated by :class:`scipy.interpolate.RBFInterpolator`.
    With ``pin_rigid`` the rigid vertices are interpolation sites of zero
    offset, so the deformation fades smoothly from the handles to the rigid
    part (the rigid part only moves rigidly either way). The thin-plate
    spline extrapolates past the handles: on the default model the chin edge
    moves up to about 1.7 times the handle offset.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    flexible : (N,) bool array
    handles : pair of int, optional
        Vertex indices; by default the flexible vertices nearest to
        (±0.25 width, middle of the flexible rows), like two mouth corners
        (ties go to the lower index, so both handles lie on one grid row).
    handle_offsets : (2, 3) array, optional
        Offset directions (unit amplitude). Give either these or
        ``offset_direction_deg``, not both.
    offset_direction_deg : float, degrees, optional
        Angle φ of both offsets from +z (out of the model's plane) towards
        the plane, see :func:`handle_offset_directions`; default
        :data:`DEFAULT_OFFSET_DIRECTION_DEG` (≈ 29.9°, mostly out of plane).
        The paper does not say which way its two vertices move.
    kernel : str
        RBF kernel name for scipy (default the thin-plate spline).
    pin_rigid : bool
        Interpolate with zero offset at every rigid vertex (default). With
        False the two handles are the only sites: the offset then spreads
        from them by the kernel alone and is cut off at the rigid part. Two
        sites are too few for the thin-plate spline's linear polynomial; use
        a decaying kernel, e.g. ``kernel="gaussian", epsilon=20.0, degree=-1``.
    epsilon : float, 1/metres, optional
        Shape parameter of the kernel (scipy's ``epsilon``; needed for
        kernels that are not scale-free, such as ``"gaussian"``).
    degree : int, optional
        Degree of scipy's added polynomial (its default for the kernel when
        None; -1 for none, so that a Gaussian field decays to zero).
    max_condition : float
        Refuse fields whose interpolation system has a larger condition
        number (:func:`interpolation_condition`): their values rest on
        round-off. A Gaussian pinned to the 315 rigid vertices of the
        default grid at ε = 20/m has about 1e18.

    Raises
    ------
    ValueError
        For bad handles or offsets, and for an ill-conditioned interpolation.
    """
    vertices = np.asarray(mesh.vertices)
    flexible = np.asarray(flexible, bool)
    if handles is None:
        span = vertices.max(axis=0) - vertices.min(axis=0)
        middle_y = np.median(vertices[flexible, 1])
        candidates = np.flatnonzero(flexible)
        handles = [_nearest(vertices, (sign * 0.25 * span[0], middle_y), candidates) for sign in (-1, 1)]
    handles = [int(h) for h in handles]
    if len(handles) != 2 or len(set(handles)) != 2 or not all(flexible[h] for h in handles):
        raise ValueError(f"handles={handles!r} must be two different flexible vertices")
    if handle_offsets is not None and offset_direction_deg is not None:
        raise ValueError("give either handle_offsets or offset_direction_deg, not both")
    if handle_offsets is None:
        handle_offsets = handle_offset_directions(
            DEFAULT_OFFSET_DIRECTION_DEG if offset_direction_deg is None else offset_direction_deg
        )
    handle_offsets = np.asarray(handle_offsets, float)
    if handle_offsets.shape != (2, 3):
        raise ValueError(f"handle_offsets must have shape (2, 3); got {handle_offsets.shape}")
    handle_offsets = handle_offsets / np.linalg.norm(handle_offsets, axis=1, keepdims=True)
    sites, values = vertices[handles], handle_offsets
    if pin_rigid:
        sites = np.vstack([vertices[~flexible], sites])
        values = np.vstack([np.zeros(((~flexible).sum(), 3)), values])
    options = {"kernel": kernel}
    if epsilon is not None:
        options["epsilon"] = float(epsilon)
    if degree is not None:
        options["degree"] = int(degree)
    try:
        interpolator = RBFInterpolator(sites, values, **options)
    except ValueError as error:
        raise ValueError(
            f"the RBF deformation with kernel={kernel!r}, epsilon={epsilon!r}, degree={degree!r} "
            f"on {len(sites)} sites (pin_rigid={pin_rigid}) cannot be built: {error}. Without "
            "pinning only the two handles are sites; use e.g. kernel='gaussian', epsilon=20.0, "
            "degree=-1"
        ) from None
    condition = interpolation_condition(sites, kernel=kernel, epsilon=epsilon, degree=degree)
    if not condition <= max_condition:
        raise ValueError(
            f"the RBF deformation with kernel={kernel!r}, epsilon={epsilon!r} on {len(sites)} sites "
            f"(pin_rigid={pin_rigid}) is ill-conditioned (condition number {condition:.1e} > "
            f"{max_condition:.0e}), so its values would rest on round-off; use a larger epsilon "
            "(a narrower kernel), fewer sites (pin_rigid=False) or the thin-plate spline"
        )
    field = interpolator(vertices)
    field[~flexible] = 0.0
    field[handles] = handle_offsets
    return field


def sine_motion(
    n_frames: int,
    *,
    max_rotation_deg: float = 10.0,
    max_translation: float = 0.01,
    rotation_period: float = 200.0,
    translation_period: float = 150.0,
    rotation_phases: Sequence[float] = (0.0, 2 * np.pi / 3, 4 * np.pi / 3),
    translation_phases: Sequence[float] = (np.pi / 3, np.pi, 5 * np.pi / 3),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    translation = max_translation * np.sin(
        2 * np.pi * frame / translation_period + np.asarray(translation_phases)
    )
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
        Every parameter the sequence was made with, the model's included
        (``width``, ``height`` ... with their defaults when not given).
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
    def n_frames(self) -> int:
        return self.frames.shape[0]

    @property
    def displacement(self) -> np.ndarray:
        """Length of each vertex's deformation offset per frame, ``(F, N)``, metres."""
        return np.linalg.norm(self.deformation, axis=2)

    @property
    def displaced(self) -> np.ndarray:
        """Vertices with a non-zero deformation in each frame, ``(F, N)`` bool."""
        return self.displacement > 0

    @property
    def deformed(self) -> np.ndarray:
        """Frames with a non-zero deformation amplitude, ``(F,)`` bool."""
        return self.amplitude > 0

    def select_frames(self, index: slice | ArrayLike) -> SyntheticSequence:
        """The same sequence restricted to some frames (a slice, indices or an (F,) mask).

        The reference, model and ground truth of the kept frames are unchanged,
        so the estimators see exactly those frames of the full sequence.
        """
        keep = np.arange(self.n_frames)[index]
        if keep.size == 0:
            raise ValueError(f"frame selection {index!r} keeps no frame of {self.n_frames}")
        return SyntheticSequence(
            mesh=self.mesh,
            flexible=self.flexible,
            reference=self.reference,
            frames=self.frames[keep],
            rotation=self.rotation[keep],
            translation=self.translation[keep],
            euler_deg=self.euler_deg[keep],
            amplitude=self.amplitude[keep],
            deformation=self.deformation[keep],
            noise=self.noise,
            params=dict(self.params, frames_selected=keep.tolist()),
        )

    def pose_errors(self, result: MotionEstimate) -> pd.DataFrame:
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

    def rotation_error_deg(self, result: MotionEstimate) -> np.ndarray:
        """Angle of the residual rotation between estimate and truth per frame, ``(F,)`` degrees."""
        residual = np.einsum("fij,fjk->fik", result.rotation, self.rotation)
        return np.degrees(Rotation.from_matrix(residual).magnitude())


def make_sequence(
    rng: np.random.Generator,
    *,
    n_frames: int = 400,
    noise: float = 0.001,
    noisy_reference: bool = True,
    max_deformation: float = 0.02,
    rest_frames: int = 50,
    deform_frames: int = 50,
    kernel: str = "thin_plate_spline",
    pin_rigid: bool = True,
    epsilon: float | None = None,
    degree: int | None = None,
    handles: Sequence[int] | None = None,
    handle_offsets: ArrayLike | None = None,
    offset_direction_deg: float | None = None,
    max_rotation_deg: float = 10.0,
    max_translation: float = 0.01,
    rotation_period: float = 200.0,
    translation_period: float = 150.0,
    **model_options,
) -> SyntheticSequence:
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
    kernel, pin_rigid, epsilon, degree, handles, handle_offsets
        The deformation field, see :func:`deformation_field` (default: a
        thin-plate spline pinned to zero on the rigid part, so the offset
        fades from the handles to the rigid part).
    offset_direction_deg : float, degrees, optional
        Direction φ of the two handle offsets, from +z (0°, straight out of
        the model's plane) towards the plane (90°), see
        :func:`handle_offset_directions`; default
        :data:`DEFAULT_OFFSET_DIRECTION_DEG` (≈ 29.9°). The paper does not
        state it; it decides how much the deformation looks like a tilt
        about x to a rigid fit (``table1_synthetic_errors`` shows it).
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
    field = deformation_field(
        mesh,
        flexible,
        handles=handles,
        handle_offsets=handle_offsets,
        offset_direction_deg=offset_direction_deg,
        kernel=kernel,
        pin_rigid=pin_rigid,
        epsilon=epsilon,
        degree=degree,
    )
    amplitude = amplitude_wave(
        n_frames, rest_frames=rest_frames, deform_frames=deform_frames, max_deformation=max_deformation
    )
    rotation, translation, euler = sine_motion(
        n_frames,
        max_rotation_deg=max_rotation_deg,
        max_translation=max_translation,
        rotation_period=rotation_period,
        translation_period=translation_period,
    )
    deformation = amplitude[:, None, None] * field[None]
    shapes = model[None] + deformation
    frames = np.einsum("fij,fnj->fni", rotation, shapes) + translation[:, None, :]
    frames = frames + rng.normal(scale=noise, size=frames.shape)
    reference = model + (rng.normal(scale=noise, size=model.shape) if noisy_reference else 0.0)
    params = dict(
        n_frames=n_frames,
        noise=noise,
        noisy_reference=noisy_reference,
        max_deformation=max_deformation,
        rest_frames=rest_frames,
        deform_frames=deform_frames,
        kernel=kernel,
        pin_rigid=pin_rigid,
        epsilon=epsilon,
        degree=degree,
        offset_direction_deg=(
            DEFAULT_OFFSET_DIRECTION_DEG
            if offset_direction_deg is None and handle_offsets is None
            else offset_direction_deg
        ),
        max_rotation_deg=max_rotation_deg,
        max_translation=max_translation,
        rotation_period=rotation_period,
        translation_period=translation_period,
    )
    model_defaults = {
        name: parameter.default for name, parameter in inspect.signature(make_model).parameters.items()
    }
    params.update({**model_defaults, **model_options})
    return SyntheticSequence(
        mesh=mesh,
        flexible=flexible,
        reference=reference,
        frames=frames,
        rotation=rotation,
        translation=translation,
        euler_deg=euler,
        amplitude=amplitude,
        deformation=deformation,
        noise=noise,
        params=params,
    )
