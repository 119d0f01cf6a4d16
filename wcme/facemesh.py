"""MediaPipe's face mesh: its geometry file, landmark tracks made with it, and its head pose.

MediaPipe FaceMesh estimates 478 landmarks per video frame: the 468
vertices of MediaPipe's canonical face mesh (numbered as the mesh's
vertices) and 10 iris points. MediaPipe's face-geometry file
(``geometry_pipeline_metadata_landmarks.pbtxt``, protobuf text format,
Apache-2.0) holds the canonical mesh (vertices in centimetres, texture
coordinates, 898 triangles) and the ``procrustes_landmark_basis``: 33
landmarks with the weights MediaPipe's own pipeline uses in a weighted
Procrustes fit of the head pose. This module

* parses that file without a protobuf dependency (:func:`parse_text_proto`,
  :func:`read_geometry`, :func:`load_geometry`);
* reads the workbook's GRID landmark tracks with an approximate metric
  scale (:func:`metres_per_pixel`, :func:`load_clip`);
* fits MediaPipe-style weighted Procrustes head pose with the workbook's
  closed-form weighted Kabsch solve (:func:`fit_procrustes`, defined in
  :mod:`wcme.procrustes`);
* names regions of the canonical mesh for summaries (:func:`mesh_regions`).

What the tracks are: x and y are image pixels; z is the network's relative
depth put on x's scale. z is **not measured** and has no physical unit, so
any metric scale given to the tracks is approximate, and is exact in no
axis: it rests on an assumed face size (:data:`ASSUMED_EYE_CORNER_DISTANCE_M`).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from . import datasets, methods
from .baselines import fit_all_points
from .capture import Capture, read_npy
from .deformation import compensated_deformation
from .estimator import estimate
from .procrustes import fit_procrustes as fit_procrustes  # MediaPipe's head-pose rule, re-exported

#: Landmarks of a FaceMesh track with irises (``refine_landmarks=True``).
N_LANDMARKS = 478
#: Landmarks that are vertices of the canonical mesh (0-467); 468-477 are the irises.
N_MESH_VERTICES = 468
#: Nose tip.
NOSE_TIP = 1
#: Middle of the upper and of the lower inner lip (their distance is the lip opening).
UPPER_LIP, LOWER_LIP = 13, 14
#: Outer eye corners (image left = the talker's right eye, then the other).
OUTER_EYE_CORNERS = (33, 263)

#: Assumed distance between the outer eye corners of an adult face, metres (an assumption,
#: not a measurement: typical adult values are about 8.5-10 cm; MediaPipe's canonical mesh has
#: 8.9 cm). Used to give pixel tracks an approximate metric scale.
ASSUMED_EYE_CORNER_DISTANCE_M = 0.09

#: Canonical-mesh vertices at least this high (y, centimetres; the eye corners sit at 2.7 cm,
#: the point between the brows at 4.9 cm) form the forehead region.
FOREHEAD_ABOVE_CM = 5.0
#: Canonical-mesh vertices within this in-plane distance (centimetres) of the middle of the inner
#: lips (landmarks 13, 14) form the mouth region (the mouth corners are 2.5 cm from it).
MOUTH_RADIUS_CM = 2.6


class GeometryFileError(ValueError):
    """The face-geometry file cannot be parsed or does not hold what MediaPipe's schema says."""


# ---------------------------------------------------------------------------------------------
# Protobuf text format

_TOKEN = re.compile(
    r"""
    (?P<space>\s+|\#[^\n]*)
  | (?P<string>"(?:[^"\\\n]|\\.)*"|'(?:[^'\\\n]|\\.)*')
  | (?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?[fF]?)
  | (?P<name>[A-Za-z_][\w.]*|\[[\w./]+\])
  | (?P<punct>[:{}<>\[\],;])
""",
    re.VERBOSE,
)


def _tokens(text):
    position = 0
    line = 1
    while position < len(text):
        match = _TOKEN.match(text, position)
        if match is None:
            raise GeometryFileError(f"line {line}: cannot read {text[position : position + 20]!r}")
        kind = match.lastgroup
        value = match.group()
        if kind != "space":
            yield kind, value, line
        line += value.count("\n")
        position = match.end()


def _scalar(kind, value, line):
    if kind == "number":
        number = value.rstrip("fF")
        if re.fullmatch(r"[-+]?\d+", number):
            return int(number)
        return float(number)
    if kind == "string":
        return bytes(value[1:-1], "utf-8").decode("unicode_escape")
    if kind == "name":
        lowered = value.lower()
        if lowered in ("true", "t"):
            return True
        if lowered in ("false", "f"):
            return False
        if lowered in ("inf", "infinity", "-inf", "nan"):
            return float(lowered)
        return value  # an enum value
    raise GeometryFileError(f"line {line}: expected a value, found {value!r}")


def parse_text_proto(text: str) -> dict:
    """Parse protobuf text format into nested dicts of lists (no schema needed).

    Every field maps to the list of its values in file order (a field that
    appears once gives a one-element list): numbers become int or float,
    strings str, enum values their name (str), ``true``/``false`` bool, and
    messages (``name { ... }``, ``name: { ... }`` or ``name < ... >``) dicts
    of the same kind. ``#`` comments are skipped; ``[a, b]`` lists are read.

    Raises
    ------
    GeometryFileError
        Naming the line of the first thing that is not protobuf text format.
    """
    tokens = list(_tokens(text))
    position = 0

    def parse_message(closing):
        nonlocal position
        fields: dict[str, list] = {}
        while True:
            if position >= len(tokens):
                if closing is None:
                    return fields
                raise GeometryFileError(f"the text ends inside a message (a {closing!r} is missing)")
            kind, value, line = tokens[position]
            if closing is not None and kind == "punct" and value == closing:
                position += 1
                return fields
            if kind != "name":
                raise GeometryFileError(f"line {line}: expected a field name, found {value!r}")
            position += 1
            name = value
            if position >= len(tokens):
                raise GeometryFileError(f"line {line}: field {name!r} has no value")
            kind, value, line = tokens[position]
            colon = kind == "punct" and value == ":"
            if colon:
                position += 1
                if position >= len(tokens):
                    raise GeometryFileError(f"line {line}: field {name!r} has no value")
                kind, value, line = tokens[position]
            if kind == "punct" and value in "{<":
                position += 1
                fields.setdefault(name, []).append(parse_message("}" if value == "{" else ">"))
            elif not colon:
                raise GeometryFileError(f"line {line}: expected ':' or '{{' after {name!r}")
            elif kind == "punct" and value == "[":
                position += 1
                while True:
                    kind, value, line = tokens[position]
                    if kind == "punct" and value == "]":
                        position += 1
                        break
                    if kind == "punct" and value in "{<":
                        position += 1
                        fields.setdefault(name, []).append(parse_message("}" if value == "{" else ">"))
                    else:
                        fields.setdefault(name, []).append(_scalar(kind, value, line))
                        position += 1
                    if tokens[position][:2] == ("punct", ","):
                        position += 1
            else:
                fields.setdefault(name, []).append(_scalar(kind, value, line))
                position += 1
            if position < len(tokens) and tokens[position][0] == "punct" and tokens[position][1] in ",;":
                position += 1

    return parse_message(None)


# ---------------------------------------------------------------------------------------------
# The face-geometry file


@dataclass(frozen=True)
class FaceGeometry:
    """MediaPipe's canonical face mesh and its weighted Procrustes landmark basis.

    Attributes
    ----------
    vertices : (468, 3) array, centimetres
        The canonical face (MediaPipe's schema gives its unit as cm); y up,
        z towards the viewer. Vertex i is landmark i of FaceMesh tracks.
    uv : (468, 2) array
        Texture coordinates.
    triangles : (898, 3) int array
        Vertex numbers of each triangle.
    procrustes_ids : (33,) int array
        Landmarks of MediaPipe's weighted Procrustes head-pose fit.
    procrustes_weights : (33,) array
        Their weights (positive; they need not sum to 1).
    input_source : str
        The file's ``input_source`` (``FACE_LANDMARK_PIPELINE``).
    """

    vertices: np.ndarray
    uv: np.ndarray
    triangles: np.ndarray
    procrustes_ids: np.ndarray
    procrustes_weights: np.ndarray
    input_source: str

    @property
    def n_vertices(self) -> int:
        return self.vertices.shape[0]

    def point_weights(self, n_points: int = N_MESH_VERTICES) -> np.ndarray:
        """MediaPipe's Procrustes weight of every landmark, ``(n_points,)`` (0 off the basis)."""
        if self.procrustes_ids.max() >= n_points:
            raise ValueError(
                f"n_points={n_points} is too few for landmark {self.procrustes_ids.max()} "
                "of the Procrustes basis"
            )
        weights = np.zeros(int(n_points))
        weights[self.procrustes_ids] = self.procrustes_weights
        return weights

    def boundary_vertices(self) -> np.ndarray:
        """Vertices on the mesh's open edges (edges of one triangle only), ``(N,)`` bool."""
        edges = np.sort(
            np.concatenate([self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]]),
            axis=1,
        )
        unique, counts = np.unique(edges, axis=0, return_counts=True)
        mask = np.zeros(self.n_vertices, bool)
        mask[unique[counts == 1].ravel()] = True
        return mask


def _single(fields, name, where, kinds):
    values = fields.get(name)
    if not values or len(values) != 1 or not isinstance(values[0], kinds):
        raise GeometryFileError(f"{where}: needs exactly one {name!r}; found {values!r:.60}")
    return values[0]


def geometry_from_text(text: str, where: str = "the geometry file") -> FaceGeometry:
    """Build a :class:`FaceGeometry` from the text of a face-geometry file (see :func:`read_geometry`)."""
    fields = parse_text_proto(text)
    source = _single(fields, "input_source", where, str)
    basis = fields.get("procrustes_landmark_basis", [])
    if not basis:
        raise GeometryFileError(f"{where}: holds no procrustes_landmark_basis entries")
    ids, weights = [], []
    for entry in basis:
        if not isinstance(entry, dict):
            raise GeometryFileError(f"{where}: a procrustes_landmark_basis entry is not a message")
        ids.append(_single(entry, "landmark_id", where, int))
        weights.append(float(_single(entry, "weight", where, (int, float))))
    mesh = _single(fields, "canonical_mesh", where, dict)
    vertex_type = _single(mesh, "vertex_type", where, str)
    primitive = _single(mesh, "primitive_type", where, str)
    if vertex_type != "VERTEX_PT" or primitive != "TRIANGLE":
        raise GeometryFileError(
            f"{where}: the mesh is {vertex_type}/{primitive}; VERTEX_PT/TRIANGLE "
            "(x, y, z, u, v per vertex; triangles) is what this reader handles"
        )
    buffer = np.asarray(mesh.get("vertex_buffer", []), float)
    index = np.asarray(mesh.get("index_buffer", []))
    if buffer.size == 0 or buffer.size % 5:
        raise GeometryFileError(
            f"{where}: vertex_buffer holds {buffer.size} numbers; a VERTEX_PT "
            "mesh needs 5 per vertex (truncated file?)"
        )
    if index.size == 0 or index.size % 3 or index.dtype.kind not in "iu":
        raise GeometryFileError(
            f"{where}: index_buffer holds {index.size} values; triangles need "
            "whole vertex numbers, 3 per triangle (truncated file?)"
        )
    vertices = buffer.reshape(-1, 5)
    triangles = index.reshape(-1, 3).astype(int)
    n_vertices = vertices.shape[0]
    if triangles.min() < 0 or triangles.max() >= n_vertices:
        raise GeometryFileError(
            f"{where}: index_buffer refers to vertex {triangles.max()} of a mesh with {n_vertices}"
        )
    ids = np.asarray(ids, int)
    weights = np.asarray(weights, float)
    if ids.min() < 0 or ids.max() >= n_vertices or len(set(ids.tolist())) != ids.size:
        raise GeometryFileError(
            f"{where}: the Procrustes landmark ids must be distinct vertices of the mesh (0-{n_vertices - 1})"
        )
    if not (np.isfinite(weights).all() and (weights > 0).all()):
        raise GeometryFileError(f"{where}: the Procrustes weights must be positive numbers")
    if not np.isfinite(vertices).all():
        raise GeometryFileError(f"{where}: vertex_buffer holds a value that is not finite")
    return FaceGeometry(
        vertices=vertices[:, :3].copy(),
        uv=vertices[:, 3:].copy(),
        triangles=triangles,
        procrustes_ids=ids,
        procrustes_weights=weights,
        input_source=source,
    )


def read_geometry(path: str | Path) -> FaceGeometry:
    """Read MediaPipe's ``geometry_pipeline_metadata_landmarks.pbtxt``.

    Raises
    ------
    GeometryFileError
        Naming the file and what is wrong: not protobuf text, a missing or
        repeated field, a mesh that is not VERTEX_PT triangles, buffers of
        the wrong length, triangle or landmark numbers outside the mesh,
        weights that are not positive.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file; check the path")
    try:
        return geometry_from_text(path.read_text(encoding="utf-8"), where=path.name)
    except GeometryFileError as error:
        message = str(error)
        raise GeometryFileError(
            message if message.startswith(path.name) else f"{path.name}: {message}"
        ) from None


def load_geometry() -> FaceGeometry:
    """MediaPipe's face geometry from the ``grid-mediapipe`` dataset.

    The file is found and hash-checked by :mod:`wcme.datasets`.
    """
    return read_geometry(datasets.fetch(datasets.GRID_GEOMETRY_FILE))


def mesh_regions(
    geometry: FaceGeometry,
    *,
    forehead_above_cm: float = FOREHEAD_ABOVE_CM,
    mouth_radius_cm: float = MOUTH_RADIUS_CM,
) -> dict[str, np.ndarray]:
    """Regions of the canonical mesh, as ``(468,)`` bool masks, chosen by position on the canonical face.

    * ``"forehead"``: vertices with canonical y >= ``forehead_above_cm``;
    * ``"mouth"``: vertices within ``mouth_radius_cm`` (in x, y) of the middle
      of landmarks 13 and 14;
    * ``"outline"``: vertices on the mesh's open boundary
      (:meth:`FaceGeometry.boundary_vertices`; MediaPipe's mesh closes the
      eyes and the mouth, so this is the outline of the face);
    * ``"rest"``: the others.
    """
    vertices = geometry.vertices
    forehead = vertices[:, 1] >= forehead_above_cm
    lips = vertices[[UPPER_LIP, LOWER_LIP], :2].mean(axis=0)
    mouth = np.linalg.norm(vertices[:, :2] - lips, axis=1) <= mouth_radius_cm
    outline = geometry.boundary_vertices()
    rest = ~(forehead | mouth | outline)
    return {"forehead": forehead, "mouth": mouth, "outline": outline, "rest": rest}


# ---------------------------------------------------------------------------------------------
# Landmark tracks


def metres_per_pixel(
    points: ArrayLike,
    *,
    eye_corner_distance_m: float = ASSUMED_EYE_CORNER_DISTANCE_M,
    eye_corners: tuple[int, int] = OUTER_EYE_CORNERS,
    axes: tuple[int, ...] = (0, 1),
) -> float:
    """Approximate metric scale of pixel landmark tracks from an assumed eye-corner distance.

    The median over frames of the distance between the outer eye corners,
    in the image plane (``axes``, default x and y: z is not measured), is
    set equal to ``eye_corner_distance_m``.

    Parameters
    ----------
    points : (F, N, 3) array, pixels
    eye_corner_distance_m : float, metres
        The assumed distance (default :data:`ASSUMED_EYE_CORNER_DISTANCE_M`).
    eye_corners : pair of int
        Landmark numbers of the outer eye corners.
    axes : tuple of int
        Coordinates the distance is measured in.

    Returns
    -------
    float, metres per pixel (approximate: it is only as right as the assumption).
    """
    if not (np.isfinite(eye_corner_distance_m) and eye_corner_distance_m > 0):
        raise ValueError(
            f"eye_corner_distance_m={eye_corner_distance_m!r} must be a positive length in metres"
        )
    points = np.asarray(points, float)
    first, second = eye_corners
    if points.ndim != 3 or points.shape[1] <= max(first, second):
        raise ValueError(f"points of shape {points.shape} do not hold landmarks {first} and {second}")
    gap = points[:, first, list(axes)] - points[:, second, list(axes)]
    distance = np.linalg.norm(gap, axis=1)
    distance = distance[np.isfinite(distance)]
    if distance.size == 0 or not np.median(distance) > 0:
        raise ValueError(
            f"landmarks {first} and {second} are missing or coincide in every frame; the "
            "scale cannot be set from them"
        )
    return float(eye_corner_distance_m / np.median(distance))


def lip_opening(points: ArrayLike, *, axes: tuple[int, ...] = (0, 1)) -> np.ndarray:
    """Distance between the middle of the upper and lower inner lip (landmarks 13, 14) per frame, ``(F,)``.

    In the unit of ``points``; measured in the image plane by default (``axes``).
    """
    points = np.asarray(points, float)
    return np.linalg.norm(points[:, UPPER_LIP, list(axes)] - points[:, LOWER_LIP, list(axes)], axis=1)


@dataclass(frozen=True)
class LandmarkClip:
    """A FaceMesh landmark track with its approximate metric scale.

    Attributes
    ----------
    name : str
        Clip name (the GRID file name, which spells the sentence).
    sentence : str
    capture : Capture
        The 478 landmarks in approximate metres (pixels × ``metres_per_pixel``,
        z on x's scale), at the video's frame rate.
    metres_per_pixel : float
        The scale used (from the assumed eye-corner distance).
    eye_corner_distance_m : float
        The assumption it rests on, metres.
    """

    name: str
    sentence: str
    capture: Capture
    metres_per_pixel: float
    eye_corner_distance_m: float

    @property
    def mesh_points(self) -> np.ndarray:
        """The 468 mesh landmarks (irises left out), ``(F, 468, 3)``, approximate metres."""
        return self.capture.points[:, :N_MESH_VERTICES]


def read_clip(
    path: str | Path,
    *,
    frame_rate: float,
    name: str | None = None,
    sentence: str = "",
    eye_corner_distance_m: float = ASSUMED_EYE_CORNER_DISTANCE_M,
) -> LandmarkClip:
    """Read a FaceMesh ``.npy`` track (``(F, 478, 3)``, pixels) and scale it to approximate metres.

    The scale comes from :func:`metres_per_pixel` with ``eye_corner_distance_m``.
    """
    pixels = read_npy(
        path,
        frame_rate=frame_rate,
        units=1.0,
        n_points=N_LANDMARKS,
        marker_names=[f"lm{i}" for i in range(N_LANDMARKS)],
    )
    scale = metres_per_pixel(pixels.points, eye_corner_distance_m=eye_corner_distance_m)
    capture = dataclasses.replace(pixels, points=pixels.points * scale)
    return LandmarkClip(
        name=name or Path(path).stem,
        sentence=sentence,
        capture=capture,
        metres_per_pixel=scale,
        eye_corner_distance_m=float(eye_corner_distance_m),
    )


def load_clip(clip: str, *, eye_corner_distance_m: float = ASSUMED_EYE_CORNER_DISTANCE_M) -> LandmarkClip:
    """A GRID clip of the ``grid-mediapipe`` dataset (``"bbaf2n"`` ...), at 25 fps, approximate metres."""
    return read_clip(
        datasets.fetch(datasets.grid_file_name(clip)),
        frame_rate=datasets.GRID_FRAME_RATE,
        name=clip,
        sentence=datasets.grid_sentence(clip),
        eye_corner_distance_m=eye_corner_distance_m,
    )


# ---------------------------------------------------------------------------------------------
# Analysis of a tracked clip

REFERENCE_RULES = ("first", "lips_closed")


def reference_frame(lip_opening: ArrayLike, rule: str = "lips_closed") -> int:
    """The frame used as the reference shape, by a stated rule.

    Parameters
    ----------
    lip_opening : (F,) array
        Lip opening per frame (:func:`lip_opening`).
    rule : {"first", "lips_closed"}
        ``"first"``: frame 0 (the paper's choice). ``"lips_closed"``: the
        frame with the smallest lip opening (the closest to a neutral mouth;
        a clip may start with the lips apart).
    """
    if rule not in REFERENCE_RULES:
        raise ValueError(f"rule={rule!r} is not known; use one of {REFERENCE_RULES}")
    lip_opening = np.asarray(lip_opening, float)
    if rule == "first":
        return 0
    return int(np.nanargmin(lip_opening))


def still_frames(lip_opening: ArrayLike, *, max_step: float, min_run: int) -> np.ndarray:
    """The longest run of frames in which the lip opening barely changes, ``(F,)`` bool.

    A frame belongs to a still stretch when the lip opening changes by at most
    ``max_step`` from the frame before; the longest stretch of at least
    ``min_run`` frames is returned (all False when there is none). Still
    lips are a sign of a pause in speech, not a proof: the rest of the face
    (eyes, brows) may still move.

    Parameters
    ----------
    lip_opening : (F,) array, in the unit of ``max_step``
    max_step : float
        Largest change per frame that counts as still.
    min_run : int
        Fewest frames of a still stretch.
    """
    lip_opening = np.asarray(lip_opening, float)
    calm = np.abs(np.diff(lip_opening)) <= max_step  # step f -> f + 1
    best_start, best_length, start = 0, 0, None
    for index, value in enumerate(np.append(calm, False)):
        if value and start is None:
            start = index
        elif not value and start is not None:
            length = index - start + 1  # steps start..index-1 join frames start..index
            if length > best_length:
                best_start, best_length = start, length
            start = None
    mask = np.zeros(lip_opening.size, bool)
    if best_length >= int(min_run):
        mask[best_start : best_start + best_length] = True
    return mask


def rest_noise(compensated: ArrayLike, frames_mask: ArrayLike) -> np.ndarray:
    """How much each point moves over a set of frames after compensation, per axis, ``(N, 3)``.

    The RMS over the chosen frames of each coordinate's deviation from its
    mean over those frames. Over a pause in speech this is the tracker's own
    non-rigid noise (plus whatever the face does at rest, such as blinks).

    Parameters
    ----------
    compensated : (F, N, 3) array, metres
        Frames with the head motion removed (e.g. ``MotionEstimate.compensate``).
    frames_mask : (F,) bool array, at least 2 frames chosen
    """
    compensated = np.asarray(compensated, float)
    frames_mask = np.asarray(frames_mask, bool)
    if frames_mask.shape != compensated.shape[:1] or frames_mask.sum() < 2:
        raise ValueError(f"frames_mask must be ({compensated.shape[0]},) bool with at least 2 frames chosen")
    chosen = compensated[frames_mask]
    return np.sqrt(np.nanmean((chosen - np.nanmean(chosen, axis=0)) ** 2, axis=0))


def rotation_noise_floor_deg(reference: ArrayLike, weights: ArrayLike, noise: ArrayLike) -> float:
    """RMS rotation error a weighted rigid fit gets from point noise alone, degrees (first order).

    For small rotations the weighted least-squares rotation vector is
    ``δ = A⁻¹ Σ w p × n`` with ``A = Σ w (|p|² I - p pᵀ)`` (``p`` the points
    about their weighted centre, ``n`` their noise), so its covariance is
    ``A⁻¹ (Σ w² [p]× diag(σ²) [p]×ᵀ) A⁻¹``; the result is the square root of
    its trace. No estimator that uses these points with these weights can
    be steadier than this when the noise is independent between points.

    Parameters
    ----------
    reference : (N, 3) array, metres
    weights : (N,) array, non-negative (at least 3 positive, not collinear)
    noise : (N, 3) array, metres
        Standard deviation of each point's coordinates (e.g. :func:`rest_noise`).
    """
    reference = np.asarray(reference, float)
    weights = np.asarray(weights, float)
    noise = np.asarray(noise, float)
    used = weights > 0
    if used.sum() < 3:
        raise ValueError("at least 3 points need a positive weight")
    points, w, sigma = reference[used], weights[used], noise[used]
    points = points - (w[:, None] * points).sum(axis=0) / w.sum()
    cross = np.zeros((points.shape[0], 3, 3))
    cross[:, 0, 1], cross[:, 0, 2], cross[:, 1, 2] = -points[:, 2], points[:, 1], -points[:, 0]
    cross -= cross.transpose(0, 2, 1)
    normal = np.einsum("n,nji,njk->ik", w, cross, cross)  # Σ w [p]×ᵀ [p]×
    spread = np.einsum("n,nij,nj,nkj->ik", w**2, cross, sigma**2, cross)
    inverse = np.linalg.inv(normal)
    covariance = inverse @ spread @ inverse
    return float(np.degrees(np.sqrt(np.trace(covariance))))


def weight_share_by_region(weights: ArrayLike, regions: Mapping[str, ArrayLike]) -> dict[str, float]:
    """Share of the total weight a head-pose fit gives each region.

    Parameters
    ----------
    weights : (N,) or (F, N) array
        Per-point weights (per frame: summed over frames).
    regions : dict of name -> (N,) bool array
    """
    weights = np.asarray(weights, float)
    totals = weights.sum(axis=0) if weights.ndim == 2 else weights
    total = totals.sum()
    if not total > 0:
        raise ValueError("the weights sum to zero")
    return {name: float(totals[np.asarray(mask, bool)].sum() / total) for name, mask in regions.items()}


#: Head-pose estimators compared on landmark tracks, in table order, with their labels there
#: (names and labels from the registry :mod:`wcme.methods`).
POSE_METHODS = methods.labels(("wcme", "mediapipe_procrustes", "all_points"), context="landmarks")


@dataclass(frozen=True)
class ClipAnalysis:
    """Head pose and deformation of one tracked clip (see :func:`analyse_clip`).

    Attributes
    ----------
    clip : LandmarkClip
    reference_index : int
        The frame used as the reference shape.
    lip_opening : (F,) array, approximate metres
    reference : (468, 3) array, approximate metres
    results : dict of method -> MotionEstimate
        Keys of :data:`POSE_METHODS`.
    deformation : dict of method -> (F, 468, 3) array, approximate metres
        What each method's compensation leaves.
    still : (F,) bool array
        The longest still stretch of the lips (:func:`still_frames`).
    rest_noise : (468, 3) array, approximate metres
        Per-axis movement of each landmark over ``still`` after WCME's compensation.
    """

    clip: LandmarkClip
    reference_index: int
    lip_opening: np.ndarray
    reference: np.ndarray
    results: dict
    deformation: dict
    still: np.ndarray
    rest_noise: np.ndarray


def analyse_clip(
    clip: LandmarkClip,
    geometry: FaceGeometry,
    *,
    reference_rule: str = "lips_closed",
    max_iterations: int = 2000,
    still_max_step_m: float = 0.0005,
    still_min_run: int = 6,
    axes: tuple[int, ...] = (0, 1, 2),
    **wcme_options,
) -> ClipAnalysis:
    """Fit the head pose of a clip's 468 mesh landmarks three ways and keep what each leaves.

    The methods (:data:`POSE_METHODS`): :func:`wcme.estimate`; the fixed
    weights of MediaPipe's Procrustes basis (:func:`fit_procrustes`); an
    unweighted fit on all 468 landmarks (:func:`wcme.baselines.fit_all_points`).
    Every frame is fitted onto the reference frame chosen by ``reference_rule``.

    Parameters
    ----------
    clip : LandmarkClip
    geometry : FaceGeometry
    reference_rule : {"first", "lips_closed"}
        See :func:`reference_frame`.
    max_iterations : int
        WCME's iteration cap.
    still_max_step_m, still_min_run : float (metres), int
        The still stretch of the lips (:func:`still_frames`).
    axes : tuple of int
        Coordinates used, default all three; ``(0, 1)`` fits in the image
        plane only (z set to 0), a check that needs no network depth.
    **wcme_options
        Passed to :func:`wcme.estimate` (e.g. ``power``, ``min_rigid``).
    """
    points = np.array(clip.mesh_points, float)
    dropped = [axis for axis in range(3) if axis not in axes]
    points[..., dropped] = 0.0
    lips = lip_opening(clip.capture.points)
    index = reference_frame(lips, reference_rule)
    reference = points[index]
    results = {
        "wcme": estimate(reference, points, max_iterations=max_iterations, **wcme_options),
        "mediapipe_procrustes": fit_procrustes(reference, points, geometry.point_weights()),
        "all_points": fit_all_points(reference, points),
    }
    deformation = {
        name: compensated_deformation(reference, points, result) for name, result in results.items()
    }
    still = still_frames(lips, max_step=still_max_step_m, min_run=still_min_run)
    noise = (
        rest_noise(results["wcme"].compensate(points), still)
        if still.sum() >= 2
        else np.full(points.shape[1:], np.nan)
    )
    return ClipAnalysis(
        clip=clip,
        reference_index=index,
        lip_opening=lips,
        reference=reference,
        results=results,
        deformation=deformation,
        still=still,
        rest_noise=noise,
    )


def first_step(compensated: ArrayLike, mask: ArrayLike) -> tuple[float, float]:
    """How far a group of points moves from frame 0 to frame 1, against the usual frame step.

    A tracker that finds the face afresh in the first frame and tracks it
    afterwards can give the first frame a shape of its own; a step 0 -> 1
    several times the usual one shows it (and makes frame 0 a poor reference).

    Parameters
    ----------
    compensated : (F, N, 3) array, metres, F >= 3
        Frames with the head motion removed.
    mask : (N,) bool array
        The points to average over (e.g. a region of :func:`mesh_regions`).

    Returns
    -------
    first : float, metres
        Mean distance the chosen points move from frame 0 to frame 1.
    usual : float, metres
        Median over the later steps (f -> f + 1, f >= 1) of the same mean.
    """
    compensated = np.asarray(compensated, float)
    mask = np.asarray(mask, bool)
    if compensated.ndim != 3 or compensated.shape[0] < 3 or mask.shape != compensated.shape[1:2]:
        raise ValueError(f"compensated of shape {compensated.shape} needs (F >= 3, N, 3) and mask (N,)")
    steps = np.linalg.norm(np.diff(compensated[:, mask], axis=0), axis=2).mean(axis=1)
    return float(steps[0]), float(np.median(steps[1:]))
