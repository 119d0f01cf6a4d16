"""A generated talking face with known ground truth (stand-in for the paper's capture, Fig. 5-7).

The paper analyses markers triangulated from a 200 fps mirror rig while a
person counts from "one" to "six" (section 2.3). That capture is not public,
so this module generates a sequence of the same kind, keeping everything a
real capture hides: the head pose of every frame, the deformation of every
vertex, and when each word starts and ends.

The pieces, each a function with named parameters:

* :func:`make_face` - a face-like triangulated surface in metres (about
  0.15 m wide and 0.2 m tall) with named regions (forehead, brows, eyes,
  nose, cheeks, lips, chin) as vertex masks;
* :class:`Articulation` / :func:`make_articulation` - a small articulation
  model giving per-vertex deformation from five articulator values: jaw
  opening (a rotation about a left-right hinge axis with a smooth falloff
  over chin, lower lip and cheeks), lip opening, lip rounding (negative:
  spreading), cheek raise and a slight brow raise that fades up into the
  forehead;
* :data:`COUNTING_SCRIPT` and :func:`articulator_tracks` - six words with
  pauses; in every pause the face settles to a rest posture a little off the
  neutral one (the paper saw about 0.5 mm remain);
* :func:`head_motion` - small smooth head motion about a pivot behind the face;
* :func:`make_sequence` - all of it together, with sensor noise, returning a
  :class:`TalkingFace` with the ground truth.

The rigid compensation of such a sequence and the analysis of what is left
(:func:`wcme.deformation.analyse`) live in :mod:`wcme.deformation`.

Coordinates: x to the subject's left (image right), y up, z out of the face
towards the camera; metres. The origin lies at the centre of the face's
outline in the x-y plane, at the depth of the outline's centre.
Nothing here is fitted to the paper's numbers; the defaults are plausible
values for an adult face, each documented where it is defined.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import trimesh
from numpy.typing import ArrayLike
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import Delaunay, cKDTree
from scipy.spatial.transform import Rotation

from .motion import MotionEstimate

#: Region names, in the order they are assigned (a vertex gets the first that claims it).
REGIONS = ("eyes", "lips", "brows", "forehead", "nose", "chin", "cheeks")
#: Regions counted as the upper face (above the nose's base, not moved by the jaw).
UPPER_FACE = ("forehead", "brows", "eyes")
#: Articulator names, in the column order of every articulator array.
ARTICULATORS = ("jaw", "lip_opening", "rounding", "cheek_raise", "brow_raise")


# --------------------------------------------------------------------------------------------
# The face surface
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FaceLayout:
    """Where the features of the face lie, metres (x left-right, y up; see the module docs).

    The defaults follow the usual adult proportions: the face split in thirds
    by the brows and the base of the nose, 63 mm between the pupils, a 50 mm
    wide mouth.
    """

    width: float = 0.15  #: widest extent in x (at the cheekbones)
    height: float = 0.20  #: hairline to chin
    chin_taper: float = 0.35  #: how much the outline narrows towards the chin (0: an ellipse)
    brow_y: float = 0.035  #: height of the brows
    eye_y: float = 0.018  #: height of the eye centres
    eye_x: float = 0.032  #: half the distance between the eye centres
    eye_half_width: float = 0.013  #: half-width of each eye opening (a hole in the mesh)
    eye_half_height: float = 0.005
    nose_bridge_y: float = 0.026  #: top of the nose
    nose_tip_y: float = -0.022  #: most protruding point of the nose
    nose_base_y: float = -0.033  #: base of the nose
    nose_height: float = 0.022  #: how far the nose tip stands out of the face
    nose_half_width: float = 0.017  #: half-width of the nose at its base
    mouth_y: float = -0.055  #: height of the lip line
    mouth_half_width: float = 0.025
    mouth_gap: float = 0.004  #: height of the slit between the lips (a cut in the mesh)
    lip_height: float = 0.013  #: height of each lip
    chin_y: float = -0.085  #: centre of the chin's bulge
    face_curvature_x: float = 9.0  #: z drop per x² (1/m): the sides recede ~5 cm at ±7.5 cm
    face_curvature_y: float = 2.0  #: z drop per y² (1/m)
    brow_ridge: float = 0.006  #: how far the brow ridge stands out
    eye_socket_depth: float = 0.009  #: how deep the eye sockets sink
    cheekbone_height: float = 0.005  #: how far the cheekbones stand out
    lip_protrusion: float = 0.008  #: how far the lips stand out
    chin_protrusion: float = 0.007  #: how far the chin stands out

    def half_width(self, y: ArrayLike) -> np.ndarray:
        """Half-width of the face's outline at height ``y`` (metres)."""
        v = np.clip(np.asarray(y, float) / (self.height / 2), -1.0, 1.0)
        upper = (1.0 - np.abs(v) ** 2.5) ** (1 / 2.5)  # a broad forehead
        lower = np.sqrt(1.0 - v**2) * (1.0 - self.chin_taper * np.abs(v))  # a narrower chin
        return self.width / 2 * np.where(v >= 0, upper, lower)

    def nose_width(self, y: ArrayLike) -> np.ndarray:
        """Half-width of the nose at height ``y``: narrow at the bridge, widest at the base."""
        share = np.clip(
            (self.nose_bridge_y - np.asarray(y, float)) / (self.nose_bridge_y - self.nose_base_y), 0.0, 1.0
        )
        return self.nose_half_width * (0.45 + 0.55 * share)

    def in_eye(self, x: ArrayLike, y: ArrayLike, scale: float = 1.0) -> np.ndarray:
        """Points within ``scale`` times an eye opening's ellipse, ``(N,)`` bool."""
        distance = ((np.abs(x) - self.eye_x) / (scale * self.eye_half_width)) ** 2 + (
            (y - self.eye_y) / (scale * self.eye_half_height)
        ) ** 2
        return distance <= 1.0

    def in_mouth_gap(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Points inside the slit between the lips, ``(N,)`` bool."""
        ratio = np.clip(1.0 - (x / self.mouth_half_width) ** 2, 0.0, None)
        return (np.abs(x) < self.mouth_half_width) & (
            np.abs(y - self.mouth_y) < self.mouth_gap / 2 * np.sqrt(ratio) + 1e-4
        )

    def depth(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Relief of the face, z in metres, at points ``(x, y)``."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        z = -self.face_curvature_x * x**2 - self.face_curvature_y * y**2
        # Nose: a ridge rising from the bridge to the tip, dropping back at the base.
        rise = np.clip((self.nose_bridge_y - y) / (self.nose_bridge_y - self.nose_tip_y), 0, 1)
        drop = np.exp(
            -(np.clip(self.nose_tip_y - y, 0, None) ** 2) / (0.5 * (self.nose_tip_y - self.nose_base_y)) ** 2
        )
        above_bridge = np.exp(-(np.clip(y - self.nose_bridge_y, 0, None) ** 2) / 0.008**2)
        nose_profile = self.nose_height * (0.25 + 0.75 * rise**1.5) * drop * above_bridge
        z = z + nose_profile * np.exp(-((x / self.nose_width(y)) ** 2))
        # Brow ridge, eye sockets, cheekbones, lips and chin.
        lateral = np.exp(-((x / 0.06) ** 6))
        z = z + self.brow_ridge * np.exp(-(((y - self.brow_y) / 0.009) ** 2)) * lateral
        z = z - self.eye_socket_depth * np.exp(
            -(((np.abs(x) - self.eye_x) / 0.016) ** 2) - ((y - self.eye_y) / 0.011) ** 2
        )
        z = z + self.cheekbone_height * np.exp(
            -(((np.abs(x) - 0.045) / 0.015) ** 2) - ((y + 0.005) / 0.015) ** 2
        )
        z = z + self.lip_protrusion * np.exp(
            -((x / self.mouth_half_width) ** 4) - ((y - self.mouth_y) / (1.1 * self.lip_height)) ** 2
        )
        z = z + self.chin_protrusion * np.exp(-((x / 0.02) ** 2) - ((y - self.chin_y) / 0.012) ** 2)
        return z


@dataclass(frozen=True)
class Face:
    """A face surface with named regions.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        The neutral face, metres (``process=False``: vertex order is kept).
    region : (N,) array of str
        The region of each vertex, one of :data:`REGIONS`.
    layout : FaceLayout
        Where the features lie.
    """

    mesh: trimesh.Trimesh
    region: np.ndarray
    layout: FaceLayout

    @property
    def vertices(self) -> np.ndarray:
        """``(N, 3)`` array, metres (a copy)."""
        return np.array(self.mesh.vertices, dtype=float)

    @property
    def faces(self) -> np.ndarray:
        """``(M, 3)`` int array of triangles."""
        return np.asarray(self.mesh.faces)

    @property
    def n_vertices(self) -> int:
        return len(self.mesh.vertices)

    def mask(self, *names: str) -> np.ndarray:
        """Vertices in any of the named regions, ``(N,)`` bool."""
        unknown = [name for name in names if name not in REGIONS]
        if unknown or not names:
            raise ValueError(f"region names {unknown or names!r} are not known; use some of {REGIONS}")
        return np.isin(self.region, names)

    @property
    def regions(self) -> dict[str, np.ndarray]:
        """Every region's vertex mask, ``{name: (N,) bool}``."""
        return {name: self.region == name for name in REGIONS}

    @property
    def upper_face(self) -> np.ndarray:
        """Vertices of the forehead, brows and eyes (:data:`UPPER_FACE`), ``(N,)`` bool."""
        return self.mask(*UPPER_FACE)


def _assign_regions(x, y, layout: FaceLayout) -> np.ndarray:
    region = np.full(x.shape, "cheeks", dtype=object)
    claimed = np.zeros(x.shape, bool)
    brow_low, brow_high = layout.brow_y - 0.007, layout.brow_y + 0.008
    lips = (
        (x / (layout.mouth_half_width + 0.006)) ** 2
        + ((y - layout.mouth_y) / (layout.lip_height + 0.002)) ** 2
    ) <= 1.0
    rules = {
        "eyes": layout.in_eye(x, y, scale=1.7),
        "lips": lips,
        "brows": (y >= brow_low) & (y <= brow_high) & (np.abs(x) >= 0.011) & (np.abs(x) <= 0.064),
        "forehead": y >= brow_low,  # above the brows, between them and the temples
        "nose": (y >= layout.nose_base_y) & (y < brow_low) & (np.abs(x) < layout.nose_width(y)),
        "chin": (y < layout.mouth_y - layout.lip_height) & (np.abs(x) < 0.04),
    }
    for name, rule in rules.items():
        take = rule & ~claimed
        region[take] = name
        claimed |= take
    return region.astype(str)


def _resample_closed(curve, spacing):
    """Points every ``spacing`` (about) along the closed polyline ``curve`` ``(M, 2)``."""
    closed = np.vstack([curve, curve[:1]])
    step = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    count = max(int(round(arc[-1] / spacing)), 3)
    where = np.linspace(0.0, arc[-1], count, endpoint=False)
    return np.column_stack([np.interp(where, arc, closed[:, 0]), np.interp(where, arc, closed[:, 1])])


def _boundaries(layout: FaceLayout, spacing: float):
    """Vertices along the outline, around both eye openings and along the lips' edges."""
    heights = np.linspace(-layout.height / 2, layout.height / 2, 2001)
    right = np.column_stack([layout.half_width(heights), heights])
    left = right[::-1] * [-1.0, 1.0]
    outline = _resample_closed(np.vstack([right, left[1:-1]]), spacing)
    angle = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    rings = []
    for side in (-1.0, 1.0):
        ellipse = np.column_stack(
            [
                side * layout.eye_x + layout.eye_half_width * np.cos(angle),
                layout.eye_y + layout.eye_half_height * np.sin(angle),
            ]
        )
        rings.append(_resample_closed(ellipse, 0.8 * spacing))
    across = np.linspace(-layout.mouth_half_width, layout.mouth_half_width, 401)
    opening = layout.mouth_gap / 2 * np.sqrt(np.clip(1 - (across / layout.mouth_half_width) ** 2, 0, 1))
    upper = np.column_stack([across, layout.mouth_y + opening])
    lower = np.column_stack([across[::-1], layout.mouth_y - opening[::-1]])
    rings.append(_resample_closed(np.vstack([upper, lower[1:-1]]), 0.8 * spacing))
    return np.vstack([outline] + rings)


def make_face(*, spacing: float = 0.0055, layout: FaceLayout | None = None) -> Face:
    """The neutral face: vertices on a hexagonal lattice over the outline, triangulated.

    The outline, relief and features come from ``layout``. Vertices run along
    the outline, around the eye openings and along the edges of the lips; the
    eye openings and the slit between the lips are holes in the mesh, so the
    lips can part. The 2-D layout is triangulated (Delaunay) and lifted to the
    face's relief.

    Parameters
    ----------
    spacing : float, metres
        Distance between neighbouring vertices. The default 5.5 mm gives
        about 850 vertices (the paper's test model had 651); 0.004 gives
        about 1500, 0.0075 about 500.
    layout : FaceLayout, optional
        Sizes and positions of the features; :class:`FaceLayout` defaults.

    Returns
    -------
    Face
    """
    layout = FaceLayout() if layout is None else layout
    if not 0.002 <= spacing <= 0.02:
        raise ValueError(f"spacing={spacing!r} m is not a vertex spacing for a face; use 0.002-0.02 m")
    row_step = spacing * np.sqrt(3) / 2
    rows = np.arange(-layout.height / 2, layout.height / 2 + 1e-12, row_step)
    lattice = []
    for index, y in enumerate(rows):
        offset = spacing / 2 if index % 2 else 0.0
        xs = np.arange(-layout.width / 2 - offset, layout.width / 2 + spacing, spacing) + offset
        lattice.append(np.column_stack([xs, np.full(xs.shape, y)]))
    lattice = np.vstack(lattice)
    boundary = _boundaries(layout, spacing)
    x, y = lattice[:, 0], lattice[:, 1]
    inside = (np.abs(x) < layout.half_width(y)) & ~layout.in_eye(x, y) & ~layout.in_mouth_gap(x, y)
    clear = cKDTree(boundary).query(lattice)[0] > 0.6 * spacing
    points = np.vstack([boundary, lattice[inside & clear]])
    triangles = Delaunay(points).simplices
    corners = points[triangles]  # (M, 3, 2)
    centroid = corners.mean(axis=1)
    keep = np.abs(centroid[:, 0]) < layout.half_width(centroid[:, 1])
    keep &= ~layout.in_eye(centroid[:, 0], centroid[:, 1], scale=0.999)
    crosses_lips = (
        (corners[:, :, 1].min(axis=1) < layout.mouth_y - 1e-9)
        & (corners[:, :, 1].max(axis=1) > layout.mouth_y + 1e-9)
        & (np.abs(centroid[:, 0]) < layout.mouth_half_width)
    )
    keep &= ~crosses_lips
    # No slivers (three nearly collinear boundary vertices): quality 1 for an equilateral triangle.
    side = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2)
    edge_a, edge_b = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    area = 0.5 * np.abs(edge_a[:, 0] * edge_b[:, 1] - edge_a[:, 1] * edge_b[:, 0])
    keep &= 4 * np.sqrt(3) * area / (side**2).sum(axis=1) > 0.15
    triangles = triangles[keep]
    used = np.unique(triangles)
    renumber = np.full(len(points), -1)
    renumber[used] = np.arange(used.size)
    points, triangles = points[used], renumber[triangles]
    x, y = points[:, 0], points[:, 1]
    vertices = np.column_stack([x, y, layout.depth(x, y)])
    # Orient every triangle towards the camera (+z).
    normal_z = np.cross(
        vertices[triangles[:, 1]] - vertices[triangles[:, 0]],
        vertices[triangles[:, 2]] - vertices[triangles[:, 0]],
    )[:, 2]
    triangles = np.where((normal_z < 0)[:, None], triangles[:, ::-1], triangles)
    mesh = trimesh.Trimesh(vertices=vertices, faces=triangles, process=False)
    return Face(mesh=mesh, region=_assign_regions(x, y, layout), layout=layout)


# --------------------------------------------------------------------------------------------
# The articulation model
# --------------------------------------------------------------------------------------------


def _smoothstep(value):
    value = np.clip(value, 0.0, 1.0)
    return value * value * (3.0 - 2.0 * value)


@dataclass(frozen=True)
class Articulation:
    """Per-vertex deformation from articulator values (the articulation model).

    ``deform(values)`` sums the displacement of every articulator:

    * ``jaw`` (radians): each vertex turns about the jaw hinge axis (the x
      axis through ``hinge``) by ``jaw_weight · angle``; positive opens;
    * ``lip_opening`` (metres): the lips part by this much at the centre
      (upper lip up, lower lip down); negative presses them together;
    * ``rounding`` (metres): the mouth corners move inwards and the lips
      forwards by about this much; negative spreads the lips;
    * ``cheek_raise`` (metres): the cheeks move up and slightly forwards;
    * ``brow_raise`` (metres): the brows move up, fading into the forehead.

    Attributes
    ----------
    hinge : (3,) array, metres
        A point on the jaw's hinge axis (the axis runs along x).
    jaw_weight : (N,) array in [0, 1]
    lip_field, rounding_field, cheek_field, brow_field : (N, 3) arrays
        Displacement per unit of each articulator, metres per metre.
    """

    hinge: np.ndarray
    jaw_weight: np.ndarray
    lip_field: np.ndarray
    rounding_field: np.ndarray
    cheek_field: np.ndarray
    brow_field: np.ndarray
    vertices: np.ndarray

    def deform(self, values: ArrayLike) -> np.ndarray:
        """Displacement of every vertex, ``(F, N, 3)``, metres, for ``values`` ``(F, 5)``.

        Columns of ``values`` in :data:`ARTICULATORS` order: jaw angle in
        radians, the others in metres.
        """
        values = np.atleast_2d(np.asarray(values, float))
        if values.ndim != 2 or values.shape[1] != len(ARTICULATORS):
            raise ValueError(
                f"articulator values have shape {values.shape}; they must be "
                f"(F, {len(ARTICULATORS)}) with columns {ARTICULATORS}"
            )
        angle = values[:, :1] * self.jaw_weight[None]  # (F, N)
        arm = self.vertices - self.hinge  # (N, 3)
        cos, sin = np.cos(angle), np.sin(angle)
        displacement = np.zeros((values.shape[0],) + self.vertices.shape)
        # Rotation about +x: y' = y cos - z sin, z' = y sin + z cos (positive opens the jaw).
        displacement[..., 1] = arm[:, 1] * (cos - 1) - arm[:, 2] * sin
        displacement[..., 2] = arm[:, 1] * sin + arm[:, 2] * (cos - 1)
        for column, field_ in zip(
            range(1, 5), (self.lip_field, self.rounding_field, self.cheek_field, self.brow_field), strict=True
        ):
            displacement += values[:, column, None, None] * field_[None]
        return displacement


def make_articulation(
    face: Face,
    *,
    hinge: Sequence[float] = (0.0, -0.005, -0.085),
    cheek_falloff_top: float = 0.0,
    jaw_line_y: float = -0.08,
    forehead_falloff: float = 0.02,
    brow_half_width: float = 0.065,
    upper_lip_share: float = 0.5,
    rounding_protrusion: float = 0.8,
    cheek_centre: Sequence[float] = (0.042, -0.025),
    cheek_size: Sequence[float] = (0.018, 0.02),
    cheek_forward: float = 0.3,
) -> Articulation:
    """The articulation model of ``face``.

    Parameters
    ----------
    face : Face
    hinge : (3,) metres
        A point on the jaw's hinge axis (left-right, along x). Default: about
        the temporomandibular joints, 8.5 cm behind and just below the level
        of the eye-nose midpoint; then the chin is ~11 cm from the axis and
        moves ~1 cm for 5° of opening.
    cheek_falloff_top : float, metres
        Height at which the jaw's pull on the cheeks has faded to zero
        (default 0: about the cheekbones).
    jaw_line_y : float, metres
        Height below which the cheeks move fully with the jaw.
    forehead_falloff : float, metres
        Length over which the brow raise fades upwards into the forehead
        (exponentially). Default 2 cm: the lower forehead moves about half as
        much as the brows, the hairline a few per cent, so even the forehead
        deforms a little (the paper's Fig. 6 remark).
    brow_half_width : float, metres
        Lateral extent of the brow raise.
    upper_lip_share : float in [0, 1]
        Share of the lip opening taken by the upper lip (the lower lip takes
        the rest); default half each.
    rounding_protrusion : float
        Forward (z) motion of the lips per unit of inward motion of the
        corners when rounding.
    cheek_centre : (x, y) metres
        Centre of each cheek raise (mirrored in x): the cheek apples.
    cheek_size : (x, y) metres
        Gaussian widths of the cheek raise.
    cheek_forward : float
        Forward (z) motion of the cheeks per unit of upward motion.
    """
    if not 0 <= upper_lip_share <= 1:
        raise ValueError(f"upper_lip_share={upper_lip_share!r} must lie between 0 and 1")
    layout = face.layout
    vertices = face.vertices
    x, y = vertices[:, 0], vertices[:, 1]
    hw = layout.mouth_half_width
    # Jaw: near the midline the lower lip and chin move fully and the upper lip not at all
    # (the slit between the lips separates them); laterally the weight fades from the jaw
    # line up to the cheekbones.
    lateral = _smoothstep((np.abs(x) - 0.5 * hw) / (1.5 * hw))
    central = (y < layout.mouth_y).astype(float)
    cheek = _smoothstep((cheek_falloff_top - y) / (cheek_falloff_top - jaw_line_y))
    jaw_weight = (1 - lateral) * central + lateral * cheek
    jaw_weight = jaw_weight * (y < cheek_falloff_top)
    # Lips: opening parts them vertically; rounding pulls the corners in and pushes forward.
    lip_band = np.exp(-(((y - layout.mouth_y) / layout.lip_height) ** 2))
    along = np.exp(-((x / (1.1 * hw)) ** 4))
    side = np.where(y >= layout.mouth_y, upper_lip_share, upper_lip_share - 1.0)
    lip_field = np.zeros_like(vertices)
    lip_field[:, 1] = side * lip_band * along
    mouth = np.exp(-((x / (1.4 * hw)) ** 2) - ((y - layout.mouth_y) / (1.6 * layout.lip_height)) ** 2)
    rounding_field = np.zeros_like(vertices)
    rounding_field[:, 0] = -(x / hw) * mouth
    rounding_field[:, 2] = rounding_protrusion * mouth
    # Cheeks: the cheek apples rise and come forward (smiling, spreading).
    apple = np.exp(
        -(((np.abs(x) - cheek_centre[0]) / cheek_size[0]) ** 2) - ((y - cheek_centre[1]) / cheek_size[1]) ** 2
    )
    cheek_field = np.zeros_like(vertices)
    cheek_field[:, 1] = apple
    cheek_field[:, 2] = cheek_forward * apple
    # Brows: up, fading exponentially into the forehead and quickly towards the eyes.
    above = np.exp(-np.clip(y - layout.brow_y, 0, None) / forehead_falloff)
    below = np.exp(-((np.clip(layout.brow_y - y, 0, None) / 0.008) ** 2))
    brow_lateral = np.exp(-((np.abs(x) / brow_half_width) ** 6))
    brow_field = np.zeros_like(vertices)
    brow_field[:, 1] = np.where(y >= layout.brow_y, above, below) * brow_lateral
    return Articulation(
        hinge=np.asarray(hinge, float),
        jaw_weight=jaw_weight,
        lip_field=lip_field,
        rounding_field=rounding_field,
        cheek_field=cheek_field,
        brow_field=brow_field,
        vertices=vertices,
    )


# --------------------------------------------------------------------------------------------
# The script: counting from "one" to "six"
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Word:
    """One spoken word: its keyframes of articulator values.

    ``keyframes`` holds ``(time after onset in s, {articulator: share})``;
    each share is a fraction of the articulator's maximum (see
    :func:`make_sequence`), missing articulators are 0, and the gesture is
    added to the rest posture (blended from the one before the word to the
    one after it). The first and last keyframes should be empty; the last
    keyframe's time is the word's duration.
    """

    text: str
    keyframes: tuple


#: A rough viseme reading of each number: jaw opening, lip opening (< 0: lips pressed, as in
#: /f/ and /v/), rounding (> 0) or spreading (< 0), cheek raise, each a share of its maximum,
#: added on top of the rest posture. The jaw shares follow typical chin drops while counting
#: (about 8 mm for "one" and "four", 12 mm for "five", 4-5 mm for the others). The brows
#: rise once per word on their own schedule (see articulator_tracks). One word a row.
COUNTING_SCRIPT = (
    Word("one", ((0.0, {}), (0.08, dict(rounding=0.9, jaw=0.2)),
                 (0.22, dict(jaw=0.65, rounding=0.2, lip_opening=0.5)),
                 (0.36, dict(jaw=0.3, lip_opening=0.1)), (0.48, {}))),
    Word("two", ((0.0, {}), (0.06, dict(jaw=0.2)),
                 (0.2, dict(rounding=1.0, jaw=0.35, lip_opening=0.2)),
                 (0.38, dict(rounding=0.8, jaw=0.25)), (0.5, {}))),
    Word("three", ((0.0, {}), (0.08, dict(jaw=0.25, lip_opening=0.3)),
                   (0.16, dict(rounding=0.4, jaw=0.25)),
                   (0.3, dict(rounding=-0.8, cheek_raise=0.8, jaw=0.35, lip_opening=0.2)),
                   (0.48, dict(rounding=-0.5, cheek_raise=0.5, jaw=0.15)), (0.58, {}))),
    Word("four", ((0.0, {}), (0.07, dict(lip_opening=-0.6, jaw=0.15)),
                  (0.22, dict(jaw=0.65, rounding=0.6, lip_opening=0.4)),
                  (0.4, dict(jaw=0.4, rounding=0.5)), (0.52, {}))),
    Word("five", ((0.0, {}), (0.07, dict(lip_opening=-0.6, jaw=0.15)),
                  (0.22, dict(jaw=1.0, lip_opening=0.7)),
                  (0.34, dict(jaw=0.45, rounding=-0.5, cheek_raise=0.5)),
                  (0.44, dict(lip_opening=-0.5, jaw=0.15)), (0.56, {}))),
    Word("six", ((0.0, {}), (0.07, dict(jaw=0.2, rounding=-0.5, cheek_raise=0.3)),
                 (0.2, dict(jaw=0.4, rounding=-0.7, cheek_raise=0.7, lip_opening=0.3)),
                 (0.3, dict(jaw=0.25)), (0.42, dict(jaw=0.2, rounding=-0.5)), (0.54, {}))),
)  # fmt: skip


@dataclass(frozen=True)
class ScriptTiming:
    """When each word is spoken, in frames.

    Attributes
    ----------
    onsets : (W,) int array
        First frame of each word (the paper's dashed lines in Fig. 5a).
    ends : (W,) int array
        Frame after each word's last keyframe.
    n_frames : int
    """

    onsets: np.ndarray
    ends: np.ndarray
    n_frames: int


def articulator_tracks(
    rng: np.random.Generator,
    articulation: Articulation,
    *,
    script: Sequence[Word] = COUNTING_SCRIPT,
    fps: float = 200.0,
    lead_silence: float = 0.4,
    pause: float = 1.0,
    tail_silence: float = 1.0,
    timing_jitter: float = 0.1,
    amplitude_jitter: float = 0.1,
    coarticulation: float = 0.03,
    maxima: dict[str, float] | None = None,
    pause_residual: float = 0.0005,
    brow_rise: float = 0.12,
    brow_hold: float = 0.12,
    brow_fall: float = 0.2,
) -> tuple[np.ndarray, ScriptTiming]:
    """Articulator values per frame for the script, and when each word is spoken.

    Between keyframes the values are linear, then smoothed by a Gaussian of
    ``coarticulation`` seconds (neighbouring sounds blend). After every word
    the face settles to a rest posture of its own, a random small mix of
    articulators scaled so that its mean vertex displacement is
    ``pause_residual``; before the first word it is exactly neutral, so the
    first frame can be the reference.

    Parameters
    ----------
    rng : numpy.random.Generator
        Jitter of timing and amplitudes, and the rest postures.
    articulation : Articulation
        Used to scale the rest postures.
    script : sequence of Word
    fps : float
        Frames per second (the paper: 200).
    lead_silence, pause, tail_silence : float, seconds
        Neutral lead-in, nominal pause between words (the paper's sequence
        reached frame 1975 within a word at 200 fps, so it ran about ten
        seconds; 1 s pauses give 9.5 s), and rest after the last word.
    timing_jitter, amplitude_jitter : float
        Relative spread (uniform, ±) of each pause length and each word's
        duration, and of each word's articulator amplitudes.
    coarticulation : float, seconds
        Standard deviation of the smoothing Gaussian.
    maxima : dict, optional
        Maximum of each articulator (see :func:`make_sequence`).
    pause_residual : float, metres
        Mean vertex displacement of each pause's rest posture (the paper saw
        about 0.5 mm remain between the words).
    brow_rise, brow_hold, brow_fall : float, seconds
        The brows rise from the word's onset, hold, and fall back (once per word).

    Returns
    -------
    values : (F, 5) array
        Articulators in :data:`ARTICULATORS` order (jaw in radians, others metres).
    timing : ScriptTiming
    """
    maxima = default_maxima() if maxima is None else {**default_maxima(), **maxima}
    if fps <= 0:
        raise ValueError(f"fps={fps!r} must be a positive frame rate")
    if not script:
        raise ValueError("the script is empty; give at least one Word")
    scale = np.array(
        [
            np.radians(maxima["jaw_deg"]),
            maxima["lip_opening"],
            maxima["rounding"],
            maxima["cheek_raise"],
            maxima["brow_raise"],
        ]
    )

    def jitter(spread, size=None):
        return 1.0 + rng.uniform(-spread, spread, size)

    def rest_posture():
        # Shares of each articulator's maximum: the jaw (which moves most vertices) always
        # takes part, so no single small articulator has to carry the whole residual.
        shares = np.array(
            [rng.uniform(0.5, 1.0), rng.uniform(0.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(0.0, 1.0)]
        )
        values = np.append(shares * scale[:4], 0.0)
        # The model is linear but for the jaw's rotation, so a few rescalings settle the size.
        for _ in range(3):
            size = np.linalg.norm(articulation.deform(values)[0], axis=1).mean()
            values = values * (pause_residual / size) if size > 0 else values
        return values

    times, knots = [0.0, lead_silence], [np.zeros(5), np.zeros(5)]
    onsets, ends, brow_events = [], [], []
    now, rest = lead_silence, np.zeros(5)
    for number, word in enumerate(script):
        stretch = jitter(timing_jitter)
        amplitude = scale * jitter(amplitude_jitter, 5)
        onsets.append(now)
        brow_events.append((now, jitter(amplitude_jitter)))
        next_rest = rest_posture() if pause_residual > 0 else np.zeros(5)
        keyframes = word.keyframes
        duration = keyframes[-1][0]
        for offset, shares in keyframes:
            # The word's gestures ride on a blend from this rest posture to the next.
            blend = offset / duration
            base = (1 - blend) * rest + blend * next_rest
            gesture = np.array([shares.get(name, 0.0) for name in ARTICULATORS]) * amplitude
            times.append(now + offset * stretch)
            knots.append(base + gesture)
        now = times[-1]
        ends.append(now)
        rest = next_rest
        now += (pause if number < len(script) - 1 else tail_silence) * jitter(timing_jitter)
        times.append(now)
        knots.append(rest)
    n_frames = int(np.ceil(now * fps)) + 1
    clock = np.arange(n_frames) / fps
    knots = np.array(knots)
    values = np.column_stack([np.interp(clock, times, knots[:, column]) for column in range(5)])
    values = gaussian_filter1d(values, coarticulation * fps, axis=0, mode="nearest")
    # The brows: a plateau-shaped raise once per word (sin² rise and fall).
    brow = np.zeros(n_frames)
    for onset, size in brow_events:
        t = clock - onset
        rise = np.sin(np.pi / 2 * np.clip(t / brow_rise, 0, 1)) ** 2
        fall = np.cos(np.pi / 2 * np.clip((t - brow_rise - brow_hold) / brow_fall, 0, 1)) ** 2
        brow += np.where(t >= 0, rise * fall, 0.0) * size * scale[4]
    values[:, 4] = brow
    values[clock < lead_silence - 4 * coarticulation] = 0.0  # exactly neutral before speaking
    timing = ScriptTiming(
        onsets=np.round(np.array(onsets) * fps).astype(int),
        ends=np.round(np.array(ends) * fps).astype(int),
        n_frames=n_frames,
    )
    return values, timing


def default_maxima() -> dict[str, float]:
    """Articulator maxima used by :func:`make_sequence` (jaw in degrees, others metres).

    ``jaw_deg`` 5°: the chin drops about 1 cm (plus the rest posture) on the
    widest vowel ("five");
    ``lip_opening`` 3 mm; ``rounding`` 5 mm at the mouth corners;
    ``cheek_raise`` 2 mm; ``brow_raise`` 1 mm (slight: the paper's remark that
    even the forehead deforms a little).
    """
    return dict(jaw_deg=5.0, lip_opening=0.003, rounding=0.005, cheek_raise=0.002, brow_raise=0.001)


# --------------------------------------------------------------------------------------------
# Head motion
# --------------------------------------------------------------------------------------------


def head_motion(
    rng: np.random.Generator,
    n_frames: int,
    *,
    fps: float = 200.0,
    max_rotation_deg: float = 3.0,
    max_translation: float = 0.01,
    pivot: Sequence[float] = (0.0, -0.07, -0.09),
    frequencies: tuple[float, float] = (0.05, 0.4),
    n_components: int = 3,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Small smooth head motion, starting at rest (identity) in frame 0.

    Each Euler angle and each translation of the pivot is a sum of
    ``n_components`` sines with random frequencies and phases, shifted to
    start at zero and scaled so its largest absolute value is the bound.
    The head turns about ``pivot`` (roughly the top of the neck), so the face
    itself moves a little more than the pivot.

    Parameters
    ----------
    rng : numpy.random.Generator
    n_frames : int
    fps : float
    max_rotation_deg : float, degrees
        Largest absolute extrinsic x-y-z Euler angle on each axis.
    max_translation : float, metres
        Largest absolute displacement of the pivot on each axis.
    pivot : (3,) metres
        Centre of the head's rotation in model coordinates.
    frequencies : (low, high), Hz
        Range of the sine frequencies.
    n_components : int

    Returns
    -------
    rotation : (F, 3, 3) array
    translation : (F, 3) array, metres
        The pose: ``frame = model @ rotation.T + translation``.
    euler_deg : (F, 3) array
    pivot_shift : (F, 3) array, metres
    """
    if max_rotation_deg < 0 or max_translation < 0:
        raise ValueError("max_rotation_deg and max_translation must be non-negative bounds")
    clock = np.arange(int(n_frames)) / fps

    def smooth(size):
        frequency = rng.uniform(*frequencies, (n_components, 6))
        phase = rng.uniform(0, 2 * np.pi, (n_components, 6))
        weight = rng.uniform(0.5, 1.0, (n_components, 6))
        signal = (
            weight[None] * np.sin(2 * np.pi * frequency[None] * clock[:, None, None] + phase[None])
        ).sum(axis=1)
        signal = signal - signal[:1]
        top = np.abs(signal).max(axis=0)
        return signal / np.where(top > 0, top, 1.0)

    signal = smooth(n_frames)
    euler = max_rotation_deg * signal[:, :3]
    pivot_shift = max_translation * signal[:, 3:]
    rotation = Rotation.from_euler("xyz", euler, degrees=True).as_matrix()
    pivot = np.asarray(pivot, float)
    translation = pivot - rotation @ pivot + pivot_shift
    return rotation, translation, euler, pivot_shift


# --------------------------------------------------------------------------------------------
# The sequence
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TalkingFace:
    """A generated talking-face sequence and its ground truth.

    ``frames[f] = (model + deformation[f]) @ rotation[f].T + translation[f] + noise``

    Attributes
    ----------
    face : Face
        The neutral face and its regions.
    articulation : Articulation
    reference : (N, 3) array, metres
        Frame 0, the reference given to the estimators (noisy like every frame).
    frames : (F, N, 3) array, metres
    rotation : (F, 3, 3) array
        True head pose (model → frame); the identity in frame 0.
    translation : (F, 3) array, metres
    euler_deg : (F, 3) array
        True extrinsic x-y-z angles.
    deformation : (F, N, 3) array, metres
        True deformation in model coordinates (zero in frame 0).
    articulators : pandas.DataFrame
        Articulator values per frame (columns ``jaw [deg]``, ``lip_opening [m]``, ...).
    words : tuple of str
    word_onsets : (W,) int array, frames
    utterance_spans : (W, 2) int array, frames ``[start, stop)`` of each word
    fps : float
    noise : float, metres
    params : dict
    """

    face: Face
    articulation: Articulation
    reference: np.ndarray
    frames: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    euler_deg: np.ndarray
    deformation: np.ndarray
    articulators: pd.DataFrame
    words: tuple
    word_onsets: np.ndarray
    utterance_spans: np.ndarray
    fps: float
    noise: float
    params: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return self.frames.shape[0]

    @property
    def time(self) -> np.ndarray:
        """Time of each frame, ``(F,)`` seconds."""
        return np.arange(self.n_frames) / self.fps

    @property
    def true_distance(self) -> np.ndarray:
        """Length of each vertex's true deformation, ``(F, N)``, metres."""
        return np.linalg.norm(self.deformation, axis=2)

    def speaking_mask(self) -> np.ndarray:
        """Frames within a word, ``(F,)`` bool."""
        mask = np.zeros(self.n_frames, bool)
        for start, stop in self.utterance_spans:
            mask[start:stop] = True
        return mask

    def pause_mask(self, settle: float = 0.15) -> np.ndarray:
        """Frames of the pauses after each word, once the face has settled, ``(F,)`` bool.

        Parameters
        ----------
        settle : float, seconds
            Frames this soon after a word's end, or before the next onset,
            are left out (the face is still moving there).
        """
        margin = int(round(settle * self.fps))
        mask = np.zeros(self.n_frames, bool)
        stops = list(self.word_onsets[1:]) + [self.n_frames]
        for (_, end), stop in zip(self.utterance_spans, stops, strict=True):
            mask[min(end + margin, stop) : max(stop - margin, end)] = True
        return mask

    def word_at(self, frame: int) -> str:
        """What happens at ``frame``: the word spoken, ``"lead-in"`` or ``"pause after <word>"``."""
        frame = int(frame)
        if not 0 <= frame < self.n_frames:
            raise ValueError(f"frame {frame} is outside the sequence's {self.n_frames} frames")
        for word, (start, stop) in zip(self.words, self.utterance_spans, strict=True):
            if start <= frame < stop:
                return word
        before = np.flatnonzero(self.utterance_spans[:, 1] <= frame)
        return f"pause after {self.words[before[-1]]}" if before.size else "lead-in"

    def lead_in_mask(self, settle: float = 0.15) -> np.ndarray:
        """Frames of the neutral lead-in: after frame 0, up to ``settle`` s before the first word.

        The face is exactly neutral there, so these frames differ from the
        reference by head motion and noise only.
        """
        mask = np.zeros(self.n_frames, bool)
        mask[1 : max(int(self.word_onsets[0]) - int(round(settle * self.fps)), 1)] = True
        return mask

    def peak_mask(self, fraction: float = 0.8) -> np.ndarray:
        """Frames near each word's peak, ``(F,)`` bool.

        A frame is a peak frame when its true mean vertex displacement is at
        least ``fraction`` of the largest within the same word.
        """
        if not 0 < fraction <= 1:
            raise ValueError(f"fraction={fraction!r} must lie in (0, 1]")
        mean = self.true_distance.mean(axis=1)
        mask = np.zeros(self.n_frames, bool)
        for start, stop in self.utterance_spans:
            top = mean[start:stop].max()
            mask[start:stop] = mean[start:stop] >= fraction * top
        return mask

    def true_motion(self) -> MotionEstimate:
        """The exact compensation (inverse of the true pose) as a :class:`MotionEstimate`.

        Compensating the frames with it leaves the true deformation plus the
        noise; every vertex has weight 1 (method ``"truth"``).
        """
        rotation = self.rotation.transpose(0, 2, 1)
        translation = -np.einsum("fij,fj->fi", rotation, self.translation)
        mapped = self.frames @ self.rotation + translation[:, None, :]
        shape = self.frames.shape[:2]
        return MotionEstimate(
            rotation=rotation,
            translation=translation,
            weights=np.ones(shape),
            rigid=np.ones(shape, bool),
            residuals=np.linalg.norm(mapped - self.reference, axis=2),
            iterations=np.zeros(shape[0], int),
            converged=np.ones(shape[0], bool),
            floor_hit=np.zeros(shape[0], bool),
            missing=np.zeros(shape, bool),
            method="truth",
        )

    def rotation_error_deg(self, result: MotionEstimate) -> np.ndarray:
        """Angle between the estimated and the true head rotation per frame, ``(F,)`` degrees."""
        residual = np.einsum("fij,fjk->fik", result.rotation, self.rotation)
        return np.degrees(Rotation.from_matrix(residual).magnitude())

    def translation_error(self, result: MotionEstimate) -> np.ndarray:
        """Distance between the estimated and the true pose translation per frame, ``(F,)`` metres."""
        _, translation = result.pose()
        return np.linalg.norm(translation - self.translation, axis=1)


#: The counting sequence that the Fig. 5a, 5b, 6 and 7 notebooks share, so they
#: analyse the same frames: 100 frames per second (half the paper's 200, to keep
#: each notebook fast), 0.2 mm sensor noise per axis, pauses settling 0.5 mm off
#: neutral. ``make_sequence(rng, **WORKBOOK_SEQUENCE)``.
WORKBOOK_SEQUENCE = dict(fps=100, noise=0.0002, pause_residual=0.0005)


def make_sequence(
    rng: np.random.Generator,
    *,
    fps: float = 200.0,
    noise: float = 0.0002,
    spacing: float = 0.0055,
    layout: FaceLayout | None = None,
    maxima: dict[str, float] | None = None,
    pause: float = 1.0,
    pause_residual: float = 0.0005,
    max_rotation_deg: float = 3.0,
    max_translation: float = 0.01,
    pivot: Sequence[float] = (0.0, -0.07, -0.09),
    articulation_options: dict | None = None,
    script: Sequence[Word] = COUNTING_SCRIPT,
    **track_options: float,
) -> TalkingFace:
    """Generate a face counting from "one" to "six", with ground truth.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness: timing and amplitude jitter, rest
        postures, head motion (in that order), then the noise.
    fps : float
        Frames per second (paper: 200). Halving it halves the frames (and
        the run time) with the same script.
    noise : float, metres
        Standard deviation of the sensor noise per vertex and axis, added to
        every frame including the reference (default 0.2 mm, "a few tenths
        of a millimetre" for triangulated markers). The mean length of the
        noise vector is ``noise · √(8/π) ≈ 1.6 noise``; the difference of two
        noisy frames has mean length ``≈ 2.26 noise`` (0.45 mm by default).
    spacing : float, metres
        Vertex spacing of :func:`make_face` (default: about 800 vertices).
    layout : FaceLayout, optional
    maxima : dict, optional
        Overrides of :func:`default_maxima` (jaw 5°, lips 3 mm, rounding
        5 mm, cheeks 2 mm, brows 1 mm).
    pause : float, seconds
        Nominal pause between the words (default 1 s, about the paper's
        sequence length).
    pause_residual : float, metres
        Mean vertex displacement of the rest posture in each pause (paper:
        about 0.5 mm remained; here it is an input, and the notebooks
        measure what WCME sees).
    max_rotation_deg, max_translation, pivot
        Head motion, see :func:`head_motion` (defaults: 3°, 1 cm).
    articulation_options : dict, optional
        Passed to :func:`make_articulation`.
    script : sequence of Word
    **track_options
        Passed to :func:`articulator_tracks` (``lead_silence``,
        ``coarticulation``, ``timing_jitter`` ...).
    """
    if not noise >= 0:
        raise ValueError(f"noise={noise!r} must be a non-negative standard deviation in metres")
    face = make_face(spacing=spacing, layout=layout)
    articulation = make_articulation(face, **(articulation_options or {}))
    maxima = {**default_maxima(), **(maxima or {})}
    values, timing = articulator_tracks(
        rng,
        articulation,
        script=script,
        fps=fps,
        pause=pause,
        maxima=maxima,
        pause_residual=pause_residual,
        **track_options,
    )
    rotation, translation, euler, _ = head_motion(
        rng,
        timing.n_frames,
        fps=fps,
        max_rotation_deg=max_rotation_deg,
        max_translation=max_translation,
        pivot=pivot,
    )
    model = face.vertices
    deformation = articulation.deform(values)
    frames = (model[None] + deformation) @ rotation.transpose(0, 2, 1) + translation[:, None, :]
    frames = frames + rng.normal(scale=noise, size=frames.shape)
    articulators = pd.DataFrame(values, columns=[f"{name} [m]" for name in ARTICULATORS])
    articulators = articulators.rename(columns={"jaw [m]": "jaw [deg]"})
    articulators["jaw [deg]"] = np.degrees(articulators["jaw [deg]"])
    articulators.index.name = "frame"
    params = dict(
        fps=fps,
        noise=noise,
        spacing=spacing,
        maxima=maxima,
        pause=pause,
        pause_residual=pause_residual,
        max_rotation_deg=max_rotation_deg,
        max_translation=max_translation,
        pivot=tuple(pivot),
        articulation_options=dict(articulation_options or {}),
        **track_options,
    )
    return TalkingFace(
        face=face,
        articulation=articulation,
        reference=frames[0].copy(),
        frames=frames,
        rotation=rotation,
        translation=translation,
        euler_deg=euler,
        deformation=deformation,
        articulators=articulators,
        words=tuple(word.text for word in script),
        word_onsets=timing.onsets,
        utterance_spans=np.column_stack([timing.onsets, timing.ends]),
        fps=fps,
        noise=noise,
        params=params,
    )
