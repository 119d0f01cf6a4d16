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
not). The notebooks show both dependences (:func:`readings_runs`,
:func:`readings_table`, :func:`paper_distance`) instead of fixing them to
match Table 1.

The defaults stay face-sized (0.2 × 0.3 m) with the offsets about 30° from
the model's normal, the hardest of the plausible readings for WCME; the
rule is that a default is never chosen by how well it matches the paper's
numbers. Deformation fields whose interpolation system is ill-conditioned
(:func:`interpolation_condition` above :data:`MAX_CONDITION`) are refused,
since their values would rest on round-off.
"""
from __future__ import annotations

import inspect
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


#: The default direction of the handle offsets, degrees from +z towards the model's plane:
#: the offsets (∓0.3, -0.4, 0.87) normalised, "outward and down", mostly out of the plane.
DEFAULT_OFFSET_DIRECTION_DEG = float(np.degrees(np.arctan2(0.5, 0.87)))

#: Largest condition number accepted for the interpolation system of a deformation field.
MAX_CONDITION = 1e10

#: scipy's RBF kernels as functions of the scaled distance r (its documented definitions),
#: with the polynomial degree scipy adds by default.
_KERNELS = {
    "linear": (lambda r: -r, 0), "thin_plate_spline": (lambda r: _xlogx(r), 1),
    "cubic": (lambda r: r ** 3, 1), "quintic": (lambda r: -r ** 5, 2),
    "multiquadric": (lambda r: -np.sqrt(r ** 2 + 1), 0),
    "inverse_multiquadric": (lambda r: 1 / np.sqrt(r ** 2 + 1), -1),
    "inverse_quadratic": (lambda r: 1 / (r ** 2 + 1), -1), "gaussian": (lambda r: np.exp(-r ** 2), -1),
}


def _xlogx(r):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(r > 0, r ** 2 * np.log(np.where(r > 0, r, 1.0)), 0.0)


def interpolation_condition(sites, *, kernel: str = "thin_plate_spline", epsilon: float | None = None,
                            degree: int | None = None) -> float:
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
    return np.array([[-0.6 * np.sin(phi), -0.8 * np.sin(phi), np.cos(phi)],
                     [0.6 * np.sin(phi), -0.8 * np.sin(phi), np.cos(phi)]])


def deformation_field(mesh, flexible, *, handles=None, handle_offsets=None,
                      offset_direction_deg: float | None = None,
                      kernel: str = "thin_plate_spline", pin_rigid: bool = True,
                      epsilon: float | None = None, degree: int | None = None,
                      max_condition: float = MAX_CONDITION) -> np.ndarray:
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
        handles = [_nearest(vertices, (sign * 0.25 * span[0], middle_y), candidates)
                   for sign in (-1, 1)]
    handles = [int(h) for h in handles]
    if len(handles) != 2 or len(set(handles)) != 2 or not all(flexible[h] for h in handles):
        raise ValueError(f"handles={handles!r} must be two different flexible vertices")
    if handle_offsets is not None and offset_direction_deg is not None:
        raise ValueError("give either handle_offsets or offset_direction_deg, not both")
    if handle_offsets is None:
        handle_offsets = handle_offset_directions(
            DEFAULT_OFFSET_DIRECTION_DEG if offset_direction_deg is None else offset_direction_deg)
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
            "degree=-1") from None
    condition = interpolation_condition(sites, kernel=kernel, epsilon=epsilon, degree=degree)
    if not condition <= max_condition:
        raise ValueError(
            f"the RBF deformation with kernel={kernel!r}, epsilon={epsilon!r} on {len(sites)} sites "
            f"(pin_rigid={pin_rigid}) is ill-conditioned (condition number {condition:.1e} > "
            f"{max_condition:.0e}), so its values would rest on round-off; use a larger epsilon "
            "(a narrower kernel), fewer sites (pin_rigid=False) or the thin-plate spline")
    field = interpolator(vertices)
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

    def select_frames(self, index) -> "SyntheticSequence":
        """The same sequence restricted to some frames (a slice, indices or an (F,) mask).

        The reference, model and ground truth of the kept frames are unchanged,
        so the estimators see exactly those frames of the full sequence.
        """
        keep = np.arange(self.n_frames)[index]
        if keep.size == 0:
            raise ValueError(f"frame selection {index!r} keeps no frame of {self.n_frames}")
        return SyntheticSequence(
            mesh=self.mesh, flexible=self.flexible, reference=self.reference,
            frames=self.frames[keep], rotation=self.rotation[keep],
            translation=self.translation[keep], euler_deg=self.euler_deg[keep],
            amplitude=self.amplitude[keep], deformation=self.deformation[keep], noise=self.noise,
            params=dict(self.params, frames_selected=keep.tolist()))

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
                  pin_rigid: bool = True, epsilon: float | None = None, degree: int | None = None,
                  handles=None, handle_offsets=None, offset_direction_deg: float | None = None,
                  max_rotation_deg: float = 10.0,
                  max_translation: float = 0.01,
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
    field = deformation_field(mesh, flexible, handles=handles, handle_offsets=handle_offsets,
                              offset_direction_deg=offset_direction_deg, kernel=kernel,
                              pin_rigid=pin_rigid, epsilon=epsilon, degree=degree)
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
                  epsilon=epsilon, degree=degree,
                  offset_direction_deg=(DEFAULT_OFFSET_DIRECTION_DEG if offset_direction_deg is None
                                        and handle_offsets is None else offset_direction_deg),
                  max_rotation_deg=max_rotation_deg,
                  max_translation=max_translation,
                  rotation_period=rotation_period, translation_period=translation_period)
    model_defaults = {name: parameter.default
                      for name, parameter in inspect.signature(make_model).parameters.items()}
    params.update({**model_defaults, **model_options})
    return SyntheticSequence(mesh=mesh, flexible=flexible, reference=reference, frames=frames,
                             rotation=rotation, translation=translation, euler_deg=euler,
                             amplitude=amplitude, deformation=deformation, noise=noise,
                             params=params)


# ---------------------------------------------------------------------------
# Table 1 and its baselines: every estimator on the synthetic sequence.

#: The estimators compared on the synthetic test, by the names :func:`run_method` knows.
METHODS = ("wcme", "wcme_linearised", "oracle", "all_points", "irls_huber", "irls_tukey",
           "ransac", "lts")

#: The paper's Table 1: WCME's mean and max absolute error on its synthetic sequence.
PAPER_TABLE1 = pd.DataFrame(
    {"mean": [0.012, 0.013, 0.009, 0.00006, 0.00006, 0.00007],
     "max": [0.053, 0.065, 0.042, 0.00025, 0.00031, 0.00032]},
    index=pd.Index(TABLE1_COLUMNS, name="column"))


def run_method(method: str, sequence: SyntheticSequence, *, rng=None, **options):
    """Estimate the sequence's rigid motion with one named estimator.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`: ``"wcme"`` (closed-form solver),
        ``"wcme_linearised"`` (the paper's linearised solver), ``"oracle"``
        (least squares on the truly rigid vertices), ``"all_points"``,
        ``"irls_huber"``, ``"irls_tukey"``, ``"ransac"``, ``"lts"``.
    sequence : SyntheticSequence
    rng : numpy.random.Generator, optional
        For the randomised baselines (RANSAC, LTS).
    **options
        Passed to the estimator (e.g. ``gauss_newton_iterations``).

    Returns
    -------
    wcme.MotionEstimate
    """
    from . import baselines
    from .estimator import estimate

    reference, frames = sequence.reference, sequence.frames
    if method == "wcme":
        return estimate(reference, frames, **options)
    if method == "wcme_linearised":
        return estimate(reference, frames, solver="linearised", **options)
    if method == "oracle":
        return baselines.fit_oracle(reference, frames, sequence.rigid_mask, **options)
    if method == "all_points":
        return baselines.fit_all_points(reference, frames, **options)
    if method in ("irls_huber", "irls_tukey"):
        return baselines.fit_irls(reference, frames, loss=method.split("_")[1], **options)
    if method == "ransac":
        return baselines.fit_ransac(reference, frames, rng=rng, **options)
    if method == "lts":
        return baselines.fit_lts(reference, frames, rng=rng, **options)
    raise ValueError(f"method={method!r} is not known; use one of {METHODS}")


def run_methods(sequence: SyntheticSequence, methods=METHODS, *, rng=None) -> dict:
    """:func:`run_method` for several methods: ``{method: MotionEstimate}``.

    WCME's :class:`~wcme.ConvergenceWarning` is not shown (a frame or two of
    400 may reach the iteration cap); each result's ``converged`` says which.
    """
    import warnings

    from .estimator import ConvergenceWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return {method: run_method(method, sequence, rng=rng) for method in methods}


def error_statistics(sequence: SyntheticSequence, result) -> pd.DataFrame:
    """Table 1 for one estimate: mean and max absolute error per column.

    Returns
    -------
    pandas.DataFrame
        Index ``statistic`` (``mean``, ``max``), the six columns of
        :data:`TABLE1_COLUMNS` (degrees and metres).
    """
    errors = sequence.pose_errors(result)
    table = pd.DataFrame({"mean": errors.mean(), "max": errors.max()}).T
    table.index.name = "statistic"
    return table


def table1_runs(rng: np.random.Generator, *, n_seeds: int = 3, methods=METHODS,
                seeds_by_method: dict | None = None, frame_step_by_method: dict | None = None,
                method_options: dict | None = None, phase: str = "all",
                **sequence_options) -> pd.DataFrame:
    """Run every method on ``n_seeds`` noise draws of the synthetic sequence.

    Parameters
    ----------
    rng : numpy.random.Generator
        Spawns one independent generator per seed; each makes that seed's
        sequence (its noise) and then draws for the randomised baselines.
    n_seeds : int
        Noise draws of the sequence.
    methods : sequence of str
        Names of :func:`run_method`.
    seeds_by_method : dict of {method: int}, optional
        Run a (slow) method on only its first so many seeds.
    frame_step_by_method : dict of {method: int}, optional
        Run a (slow) method on every k-th frame only (frames 0, k, 2k, ...);
        the mean error over such frames estimates the full mean without bias,
        the max over them can only be lower than the full max.
    method_options : dict of {method: dict}, optional
        Options passed to that method's estimator.
    phase : {"all", "rest", "deformed"}
        Score every frame, or only the frames at rest (amplitude 0) or only
        the deformed ones (each frame is estimated on its own, so this is the
        same as picking those frames from a full run).
    **sequence_options
        Passed to :func:`make_sequence` (``width``, ``max_deformation`` ...).

    Returns
    -------
    pandas.DataFrame
        One row per method, seed and statistic (``mean``/``max``), with the six
        error columns, ``n_frames`` (frames the method was scored on) and
        ``not_converged`` (WCME frames that reached the iteration cap; their
        :class:`~wcme.ConvergenceWarning` is counted here instead of shown).
    """
    import warnings

    from .estimator import ConvergenceWarning

    seeds_by_method = seeds_by_method or {}
    frame_step_by_method = frame_step_by_method or {}
    method_options = method_options or {}
    unknown = (set(seeds_by_method) | set(frame_step_by_method) | set(method_options)) - set(methods)
    if unknown:
        raise ValueError(f"options are given for {sorted(unknown)}, which are not in methods={methods}")
    if int(n_seeds) < 1:
        raise ValueError(f"n_seeds={n_seeds!r} must be at least 1")
    if phase not in ("all", "rest", "deformed"):
        raise ValueError(f"phase={phase!r} is not known; use 'all', 'rest' or 'deformed'")
    parts = []
    for seed, seed_rng in enumerate(rng.spawn(int(n_seeds))):
        sequence = make_sequence(seed_rng, **sequence_options)
        if phase != "all":
            sequence = sequence.select_frames(sequence.deformed == (phase == "deformed"))
        for method in methods:
            if seed >= seeds_by_method.get(method, n_seeds):
                continue
            part = sequence.select_frames(slice(None, None, int(frame_step_by_method.get(method, 1))))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                result = run_method(method, part, rng=seed_rng, **method_options.get(method, {}))
            table = error_statistics(part, result).reset_index()
            table.insert(0, "seed", seed)
            table.insert(0, "method", method)
            table["n_frames"] = part.n_frames
            table["not_converged"] = int((~result.converged).sum())
            parts.append(table)
    return pd.concat(parts, ignore_index=True)


def summarise_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard deviation over seeds of :func:`table1_runs`.

    Returns
    -------
    pandas.DataFrame
        Index (``method``, ``statistic``, ``column``); columns ``mean``, ``sd``
        (over seeds; NaN for one seed), ``n_seeds`` and ``n_frames``.
    """
    long = runs.melt(id_vars=["method", "seed", "statistic", "n_frames"], value_vars=TABLE1_COLUMNS,
                     var_name="column", value_name="error")
    grouped = long.groupby(["method", "statistic", "column"], sort=False)
    summary = pd.DataFrame({"mean": grouped.error.mean(), "sd": grouped.error.std(ddof=1),
                            "n_seeds": grouped.seed.nunique(), "n_frames": grouped.n_frames.first()})
    return summary.sort_index()


def table1_beside_paper(summary: pd.DataFrame, *, method: str = "wcme",
                        oracle: str = "oracle") -> pd.DataFrame:
    """Table 1: one method's errors beside the paper's, and against the oracle.

    Returns
    -------
    pandas.DataFrame
        Index the six columns; for ``mean`` and ``max``: the paper's value,
        ours (mean over seeds) and its sd, ours over the paper's, and ours
        over the ``oracle`` method's (the truly rigid points' fit).
    """
    table = {}
    for statistic in ("mean", "max"):
        ours = summary.loc[(method, statistic)]
        reference = summary.loc[(oracle, statistic)]
        table[(statistic, "paper")] = PAPER_TABLE1[statistic]
        table[(statistic, "ours")] = ours["mean"]
        table[(statistic, "sd")] = ours["sd"]
        table[(statistic, "ours / paper")] = ours["mean"] / PAPER_TABLE1[statistic]
        table[(statistic, f"ours / {oracle}")] = ours["mean"] / reference["mean"]
    result = pd.DataFrame(table).reindex(TABLE1_COLUMNS)
    result.index.name = "column"
    return result


def methods_table(summary: pd.DataFrame, *, statistic: str = "mean") -> pd.DataFrame:
    """Every method's errors side by side, ``method × column``, mean over seeds."""
    table = summary.xs(statistic, level="statistic")["mean"].unstack("column")
    order = [m for m in METHODS if m in table.index] + [m for m in table.index if m not in METHODS]
    return table.reindex(index=order, columns=TABLE1_COLUMNS)


def frame_errors(sequence: SyntheticSequence, results: dict) -> pd.DataFrame:
    """Rotation error per frame of several estimates, beside the deformation amplitude.

    Parameters
    ----------
    sequence : SyntheticSequence
    results : dict of {name: MotionEstimate}

    Returns
    -------
    pandas.DataFrame
        Index ``frame``; ``amplitude_mm`` and one column per result: the angle
        of the residual rotation (degrees, :meth:`SyntheticSequence.rotation_error_deg`).
    """
    table = pd.DataFrame({"amplitude_mm": sequence.amplitude * 1e3})
    for name, result in results.items():
        table[name] = sequence.rotation_error_deg(result)
    table.index.name = "frame"
    return table


def error_by_phase(table: pd.DataFrame) -> pd.DataFrame:
    """Mean of :func:`frame_errors` columns at rest, while deformed, and over all frames."""
    values = table.drop(columns="amplitude_mm")
    deformed = table["amplitude_mm"] > 0
    return pd.DataFrame({"at rest": values[~deformed].mean(), "deformed": values[deformed].mean(),
                         "all frames": values.mean()}).T


def mean_by_amplitude(table: pd.DataFrame, *, edges_mm=(0, 1, 2, 3, 5, 8, 12, 16, 20)) -> pd.DataFrame:
    """Mean of a per-frame table's columns per band of deformation amplitude.

    ``table`` is indexed by frame and has an ``amplitude_mm`` column, like
    :func:`frame_errors` or :func:`rigid_set_composition`.

    Rest frames (amplitude 0) form their own row ``"rest"``; the deformed
    frames are binned by ``edges_mm`` (left-closed bands; the last band
    includes its upper edge).

    Returns
    -------
    pandas.DataFrame
        Index the band labels; ``frames`` (count) and the mean of every other column.
    """
    values = table.drop(columns="amplitude_mm")
    amplitude = table["amplitude_mm"].to_numpy()
    edges = np.asarray(edges_mm, float)
    rows, labels = [], []
    rest = amplitude == 0
    if rest.any():
        rows.append(dict(frames=int(rest.sum()), **values[rest].mean().to_dict()))
        labels.append("rest")
    for i, (low, high) in enumerate(zip(edges[:-1], edges[1:])):
        last = i == len(edges) - 2
        band = (amplitude > 0) & (amplitude >= low) & ((amplitude <= high) if last else (amplitude < high))
        if band.any():
            rows.append(dict(frames=int(band.sum()), **values[band].mean().to_dict()))
            labels.append(f"{low:g}-{high:g} mm")
    return pd.DataFrame(rows, index=pd.Index(labels, name="amplitude"))


def rigid_set_composition(sequence: SyntheticSequence, result, *,
                          edges_in_noise=(1.0, 3.0, 10.0)) -> pd.DataFrame:
    """Which vertices an estimate used, per frame: truly rigid ones, and flexible ones by offset.

    Parameters
    ----------
    sequence : SyntheticSequence
    result : MotionEstimate
        Its ``rigid`` mask is the set of vertices used.
    edges_in_noise : sequence of float
        Bin edges of the flexible vertices' offset, in units of the noise σ.

    Returns
    -------
    pandas.DataFrame
        Index ``frame``; ``amplitude_mm``, ``used``, ``rigid used`` (truly
        rigid vertices used) and one column per offset bin, e.g.
        ``"flexible 1-3σ used"``; ``used`` is the sum of the others.
    """
    used = np.asarray(result.rigid, bool)
    if used.shape != (sequence.n_frames, len(sequence.flexible)):
        raise ValueError(f"result covers {used.shape} frames × vertices but the sequence has "
                         f"{(sequence.n_frames, len(sequence.flexible))}; pass the estimate of this sequence")
    scale = sequence.noise if sequence.noise > 0 else 1.0
    offset = sequence.displacement / scale
    edges = [0.0, *[float(e) for e in edges_in_noise], np.inf]
    table = pd.DataFrame({"amplitude_mm": sequence.amplitude * 1e3, "used": used.sum(axis=1),
                          "rigid used": (used & sequence.rigid_mask).sum(axis=1)})
    for low, high in zip(edges[:-1], edges[1:]):
        label = f"flexible {low:g}-{high:g}σ used" if np.isfinite(high) else f"flexible ≥{low:g}σ used"
        in_bin = sequence.flexible & (offset >= low) & (offset < high)
        table[label] = (used & in_bin).sum(axis=1)
    table.index.name = "frame"
    return table


def kept_share_by_offset(sequence: SyntheticSequence, result, *, edges_mm=None) -> pd.DataFrame:
    """Share of flexible vertices an estimate kept, by their offset, over the deformed frames.

    Parameters
    ----------
    sequence, result
        As for :func:`rigid_set_composition`.
    edges_mm : sequence of float, optional
        Bin edges of the offset in millimetres (default 0, 0.5, 1, 2, ..., 64).

    Returns
    -------
    pandas.DataFrame
        One row per bin: ``low_mm``, ``high_mm``, ``vertex_frames`` (flexible
        vertex-frames in the bin) and ``kept_share``.
    """
    edges = np.array([0, 0.5, 1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 64.0]) if edges_mm is None else \
        np.asarray(edges_mm, float)
    deformed = sequence.deformed
    offset = sequence.displacement[deformed][:, sequence.flexible] * 1e3
    kept = np.asarray(result.rigid, bool)[deformed][:, sequence.flexible]
    rows = []
    for low, high in zip(edges[:-1], edges[1:]):
        in_bin = (offset >= low) & (offset < high)
        rows.append(dict(low_mm=low, high_mm=high, vertex_frames=int(in_bin.sum()),
                         kept_share=float(kept[in_bin].mean()) if in_bin.any() else np.nan))
    return pd.DataFrame(rows)


def sensitivity(rng: np.random.Generator, variants: dict, *, methods=("wcme", "oracle", "all_points"),
                **common_options) -> pd.DataFrame:
    """Mean rotation error of some methods over variants of the synthetic sequence.

    Every variant is made from the same seed (a copy of ``rng``'s state), so
    the variants differ only in their options.

    Parameters
    ----------
    rng : numpy.random.Generator
        Not advanced; each variant uses a generator in the same state.
    variants : dict of {label: dict}
        Options of :func:`make_sequence` per variant (over ``common_options``).
    methods : sequence of str
        Names of :func:`run_method`.
    **common_options
        Options shared by every variant (e.g. ``n_frames``).

    Returns
    -------
    pandas.DataFrame
        One row per variant and method: the mean rotation error angle in
        degrees at rest, deformed and over all frames, the method's fewest
        used vertices in a frame (``min_used``), and ``vs_oracle`` (the
        all-frames error over the oracle's, when the oracle is among the
        methods). Frames that reach WCME's iteration cap are not warned about.
    """
    rows = []
    state = rng.bit_generator.state
    for label, options in variants.items():
        variant_rng = np.random.Generator(type(rng.bit_generator)())
        variant_rng.bit_generator.state = state
        sequence = make_sequence(variant_rng, **{**common_options, **options})
        results = run_methods(sequence, methods, rng=variant_rng)
        phases = error_by_phase(frame_errors(sequence, results))
        for method in methods:
            row = dict(variant=label, method=method, **{k: phases.loc[k, method] for k in phases.index})
            row["min_used"] = int(results[method].n_rigid.min())
            rows.append(row)
    table = pd.DataFrame(rows).set_index(["variant", "method"])
    if "oracle" in methods:
        oracle = table.xs("oracle", level="method")["all frames"]
        per_row = oracle.reindex(table.index.get_level_values("variant")).to_numpy()
        table["vs_oracle"] = table["all frames"] / per_row
    return table


def solver_gaps_deg(sequence: SyntheticSequence, *, passes=(1, 2, 3), **options) -> dict:
    """Largest rotation gap between WCME's linearised and closed-form solvers.

    For each number of Gauss-Newton passes, WCME is run with the paper's
    linearised solver and compared frame by frame with the closed-form run.

    Returns
    -------
    dict of {passes: float}
        Max over frames of the angle between the two rotations, degrees.
    """
    from .estimator import estimate

    closed = estimate(sequence.reference, sequence.frames, **options).rotation
    gaps = {}
    for count in passes:
        linear = estimate(sequence.reference, sequence.frames, solver="linearised",
                          gauss_newton_iterations=int(count), **options).rotation
        between = np.einsum("fji,fjk->fik", linear, closed)
        gaps[int(count)] = float(np.degrees(Rotation.from_matrix(between).magnitude()).max())
    return gaps


def small_offset_fits(sequence: SyntheticSequence, *, thresholds_in_noise=(1, 2, 3, 5, 8)) -> pd.DataFrame:
    """What keeping the slightly displaced flexible vertices costs a least-squares fit.

    For each threshold ``k``, a least-squares fit per frame on the truly rigid
    vertices plus the flexible vertices whose offset in that frame is below
    ``k`` noise σ (an oracle that cannot tell small offsets from noise).

    Returns
    -------
    pandas.DataFrame
        One row per threshold: ``threshold_sigma``, the mean rotation error
        angle in degrees over the deformed frames (``deformed_error_deg``) and
        the mean number of vertices used there (``used``).
    """
    from . import baselines

    scale = sequence.noise if sequence.noise > 0 else 1.0
    offset = sequence.displacement / scale
    deformed = sequence.deformed
    if not deformed.any():
        raise ValueError("the sequence has no deformed frame; make it with max_deformation > 0")
    rows = []
    for k in thresholds_in_noise:
        mask = sequence.rigid_mask[None, :] | (sequence.flexible[None, :] & (offset < float(k)))
        result = baselines.fit_points(sequence.reference, sequence.frames, mask,
                                      method=f"rigid + offset < {k:g} sigma")
        rows.append(dict(threshold_sigma=float(k),
                         deformed_error_deg=float(sequence.rotation_error_deg(result)[deformed].mean()),
                         used=float(mask[deformed].sum(axis=1).mean())))
    return pd.DataFrame(rows)


def offset_profile(sequence: SyntheticSequence, *, edges_in_noise=(1.0, 5.0)) -> pd.Series:
    """Share of flexible vertex-frames (deformed frames) per band of offset, in noise σ."""
    scale = sequence.noise if sequence.noise > 0 else 1.0
    offset = sequence.displacement[sequence.deformed][:, sequence.flexible] / scale
    edges = [0.0, *[float(e) for e in edges_in_noise], np.inf]
    shares = {}
    for low, high in zip(edges[:-1], edges[1:]):
        label = f"{low:g}-{high:g}σ" if np.isfinite(high) else f"≥{low:g}σ"
        shares[label] = float(((offset >= low) & (offset < high)).mean())
    return pd.Series(shares, name="share of flexible vertex-frames")


# ---------------------------------------------------------------------------
# Table 1 under the plausible readings of what the paper leaves unstated.

#: Short names of Table 1's columns, as used in table1_readings.csv.
COMPONENTS = ("rot_x", "rot_y", "rot_z", "tran_x", "tran_y", "tran_z")

#: Columns of figures/table1_readings.csv, in order.
READINGS_COLUMNS = (
    "reading", "width_m", "offset_direction_deg", "peak_mm",
    *[f"{c}_{s}" for c in COMPONENTS for s in ("mean", "max")],
    *[f"{c}_{s}_ratio" for c in COMPONENTS for s in ("mean", "max")],
)


def reading_label(width: float, offset_direction_deg: float, peak_mm: float) -> str:
    """A reading's name, e.g. ``"0.2 m, φ 30°, 20 mm"``."""
    return f"{width:g} m, φ {offset_direction_deg:.0f}°, {peak_mm:g} mm"


def readings_runs(seed: int, *, widths=(0.2, 0.5, 0.7, 1.0),
                  directions_deg=(0.0, DEFAULT_OFFSET_DIRECTION_DEG, 60.0, 90.0),
                  peaks_mm=(10.0, 20.0, 40.0), n_seeds: int = 3, frame_step: int = 2,
                  height_ratio: float = 1.5, methods=("wcme", "oracle"),
                  **sequence_options) -> pd.DataFrame:
    """Table 1's errors for every combination of model width, offset direction and peak.

    Parameters
    ----------
    seed : int
        Seed ``s`` of noise draw ``k`` is ``numpy.random.default_rng([seed, k])``;
        every reading uses the same draws (common random numbers), so readings
        differ only in what they change.
    widths : sequence of float, metres
        Model widths; the height is ``height_ratio`` times the width.
    directions_deg : sequence of float, degrees
        Offset directions φ (:func:`handle_offset_directions`).
    peaks_mm : sequence of float, millimetres
        Peak handle offsets (``max_deformation``).
    n_seeds : int
        Noise draws per reading.
    frame_step : int
        Score every ``frame_step``-th frame only (each frame is estimated on
        its own, so this thins the sample without changing any estimate).
    methods : sequence of str
        Names of :func:`run_method`.
    **sequence_options
        Passed to :func:`make_sequence` (``n_frames``, ``noise`` ...).

    Returns
    -------
    pandas.DataFrame
        One row per reading, seed and method: ``reading``, ``width_m``,
        ``offset_direction_deg``, ``peak_mm``, ``seed``, ``method`` and
        ``<component>_mean`` / ``<component>_max`` (degrees, metres).
    """
    if int(n_seeds) < 1 or int(frame_step) < 1:
        raise ValueError(f"n_seeds={n_seeds!r} and frame_step={frame_step!r} must be at least 1")
    rows = []
    for k in range(int(n_seeds)):
        for width in widths:
            for direction in directions_deg:
                for peak in peaks_mm:
                    sequence = make_sequence(
                        np.random.default_rng([int(seed), k]), width=float(width),
                        height=height_ratio * float(width), offset_direction_deg=float(direction),
                        max_deformation=float(peak) * 1e-3, **sequence_options)
                    part = sequence.select_frames(slice(None, None, int(frame_step)))
                    results = run_methods(part, methods)
                    for method, result in results.items():
                        stats = error_statistics(part, result)
                        row = dict(reading=reading_label(width, direction, peak), width_m=float(width),
                                   offset_direction_deg=float(direction), peak_mm=float(peak), seed=k,
                                   method=method)
                        for name, column in zip(COMPONENTS, TABLE1_COLUMNS):
                            row[f"{name}_mean"] = stats.loc["mean", column]
                            row[f"{name}_max"] = stats.loc["max", column]
                        rows.append(row)
    return pd.DataFrame(rows)


def noise_floor_runs(seed: int, *, n_seeds: int = 3, frame_step: int = 2, width: float = 0.2,
                     height: float = 0.3, **sequence_options) -> pd.DataFrame:
    """Least squares on all points of the undeformed sequence: what any estimator faces.

    With no deformation every vertex is rigid, so the all-points fit is the
    best unbiased rigid fit the data allow: its errors are the noise floor
    of the pose at this model size and noise. Same seeds and layout as
    :func:`readings_runs` (``method`` is ``"all_points"``, ``peak_mm`` 0).
    """
    return readings_runs(seed, widths=(width,), directions_deg=(DEFAULT_OFFSET_DIRECTION_DEG,),
                         peaks_mm=(0.0,), n_seeds=n_seeds, frame_step=frame_step,
                         height_ratio=height / width, methods=("all_points",), **sequence_options)


def readings_table(runs: pd.DataFrame, noise_floor: pd.DataFrame | None = None,
                   paper_consistent: str | None = None) -> pd.DataFrame:
    """``figures/table1_readings.csv``: mean over seeds per reading, WCME / oracle per component.

    Parameters
    ----------
    runs : pandas.DataFrame
        :func:`readings_runs` with the methods ``wcme`` and ``oracle``.
    noise_floor : pandas.DataFrame, optional
        :func:`noise_floor_runs`; appended as the row ``"noise floor"`` (its
        ratio columns are empty: there is no WCME in it).
    paper_consistent : str, optional
        A reading of ``runs`` repeated as the row ``"paper-consistent"``.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`READINGS_COLUMNS`, one row per reading.
    """
    keys = ["reading", "width_m", "offset_direction_deg", "peak_mm"]
    errors = [f"{c}_{s}" for c in COMPONENTS for s in ("mean", "max")]
    mean = runs.groupby(keys + ["method"], sort=False)[errors].mean().reset_index()
    wcme = mean[mean.method == "wcme"].drop(columns="method").set_index(keys)
    oracle = mean[mean.method == "oracle"].drop(columns="method").set_index(keys)
    if wcme.empty or oracle.empty:
        raise ValueError("runs need both the 'wcme' and the 'oracle' method; run readings_runs with both")
    ratio = (wcme / oracle.reindex(wcme.index)).add_suffix("_ratio")
    table = pd.concat([wcme, ratio], axis=1).reset_index()
    extra = []
    if noise_floor is not None:
        floor = noise_floor.groupby(keys, sort=False)[errors].mean().reset_index()
        floor["reading"] = "noise floor"
        extra.append(floor)
    if paper_consistent is not None:
        if paper_consistent not in set(table.reading):
            raise ValueError(f"paper_consistent={paper_consistent!r} is not a reading of the runs")
        chosen = table[table.reading == paper_consistent].copy()
        chosen["reading"] = "paper-consistent"
        extra.append(chosen)
    table = pd.concat([table, *extra], ignore_index=True)
    return table.reindex(columns=list(READINGS_COLUMNS))


def paper_distance(table: pd.DataFrame, *, columns=("rot_x_mean", "rot_y_mean", "rot_z_mean",
                                                    "rot_x_max", "rot_y_max", "rot_z_max")) -> pd.Series:
    """How far each reading's errors are from the paper's Table 1: RMS of log10(ours / paper).

    The default compares the six rotation entries (mean and max per axis):
    0 is an exact match, 0.1 about 26 % off on average, 1 a factor of ten.
    Translation is left out because the paper's rigid translation depends on
    where the model's origin is, which it does not give either.

    Returns
    -------
    pandas.Series indexed like ``table``.
    """
    paper = {f"{c}_{s}": PAPER_TABLE1.loc[column, s]
             for c, column in zip(COMPONENTS, TABLE1_COLUMNS) for s in ("mean", "max")}
    logs = np.log10(table[list(columns)].astype(float) / pd.Series({c: paper[c] for c in columns}))
    return np.sqrt((logs ** 2).mean(axis=1)).rename("paper_distance")


def paper_value(component_statistic: str) -> float:
    """The paper's Table 1 value of e.g. ``"rot_x_mean"`` (degrees or metres)."""
    component, statistic = component_statistic.rsplit("_", 1)
    if component not in COMPONENTS or statistic not in ("mean", "max"):
        raise ValueError(f"{component_statistic!r} is not a Table 1 entry like 'rot_x_mean'")
    return float(PAPER_TABLE1.loc[TABLE1_COLUMNS[COMPONENTS.index(component)], statistic])
