"""wcme.facemesh: the protobuf text parser, MediaPipe's geometry file, scaled tracks, weighted Procrustes."""

from __future__ import annotations

import numpy as np
import pytest

import wcme
from wcme import baselines, datasets, facemesh
from wcme.facemesh import GeometryFileError, geometry_from_text, parse_text_proto

from conftest import move, random_rigid, rotation_error_degrees


def test_text_format_parser_reads_nested_repeated_fields_and_comments():
    text = """
    # a comment
    name: "quote \\" inside"   flag: true
    kind: FACE_LANDMARK_PIPELINE
    entry { id: 4 weight: 0.5 }  entry: { id: -7 weight: 1e-3 }
    mesh < values: [1, 2.5, -3] nested { deep: 1.0f } >
    """
    fields = parse_text_proto(text)
    assert fields["name"] == ['quote " inside'] and fields["flag"] == [True]
    assert fields["kind"] == ["FACE_LANDMARK_PIPELINE"]
    assert fields["entry"] == [{"id": [4], "weight": [0.5]}, {"id": [-7], "weight": [0.001]}]
    assert fields["mesh"] == [{"values": [1, 2.5, -3], "nested": [{"deep": [1.0]}]}]


@pytest.mark.parametrize(
    "text, message",
    [
        ("entry { id: 4 ", "ends inside a message"),
        ("entry id 4", "expected ':' or '{'"),
        ("id: 4 }", "expected a field name"),
        ("id: @", "line 1: cannot read"),
        ("\n\nid:", "line 3: field 'id' has no value"),
    ],
)
def test_text_format_errors_name_the_problem(text, message):
    with pytest.raises(GeometryFileError, match=message):
        parse_text_proto(text)


def small_geometry_text(
    vertices=4, indices=(0, 1, 2, 0, 2, 3), basis=((0, 0.5), (2, 0.25)), vertex_type="VERTEX_PT"
):
    entries = "\n".join(f"procrustes_landmark_basis {{ landmark_id: {i} weight: {w} }}" for i, w in basis)
    buffer = "\n".join(f"  vertex_buffer: {float(v)}" for v in range(5 * vertices))
    index = "\n".join(f"  index_buffer: {i}" for i in indices)
    return (
        f"input_source: FACE_LANDMARK_PIPELINE\n{entries}\ncanonical_mesh: {{\n"
        f"  vertex_type: {vertex_type}\n  primitive_type: TRIANGLE\n{buffer}\n{index}\n}}\n"
    )


def test_small_geometry_is_read_into_arrays():
    geometry = geometry_from_text(small_geometry_text())
    assert geometry.vertices.shape == (4, 3) and geometry.uv.shape == (4, 2)
    np.testing.assert_array_equal(geometry.vertices[1], [5, 6, 7])
    np.testing.assert_array_equal(geometry.uv[1], [8, 9])
    np.testing.assert_array_equal(geometry.triangles, [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(geometry.point_weights(4), [0.5, 0, 0.25, 0])
    # Two triangles sharing edge 0-2: every vertex lies on the open boundary.
    assert geometry.boundary_vertices().all()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(vertices=4, indices=(0, 1, 2, 0, 2)), "index_buffer holds 5 values"),
        (dict(indices=(0, 1, 9)), "refers to vertex 9 of a mesh with 4"),
        (dict(basis=((0, 0.5), (0, 0.2))), "must be distinct vertices"),
        (dict(basis=((1, -0.5),)), "must be positive"),
        (dict(basis=()), "no procrustes_landmark_basis"),
        (dict(vertex_type="VERTEX_PT_NORMAL"), "VERTEX_PT_NORMAL/TRIANGLE"),
    ],
)
def test_bad_geometry_is_refused(kwargs, message):
    with pytest.raises(GeometryFileError, match=message):
        geometry_from_text(small_geometry_text(**kwargs))


def test_truncated_vertex_buffer_is_refused():
    text = small_geometry_text().replace("  vertex_buffer: 19.0\n", "")
    with pytest.raises(GeometryFileError, match="vertex_buffer holds 19 numbers"):
        geometry_from_text(text)


def test_read_geometry_names_the_file(tmp_path):
    path = tmp_path / "broken.pbtxt"
    path.write_text("input_source: FACE_LANDMARK_PIPELINE\n")
    with pytest.raises(GeometryFileError, match="^broken.pbtxt: .*no procrustes_landmark_basis"):
        facemesh.read_geometry(path)


# --------------------------------------------------------------------------- the shared file


@pytest.fixture
def geometry():
    reason = datasets.missing_reason("grid-mediapipe")
    if reason is not None:
        pytest.skip(reason)
    return facemesh.load_geometry()


def test_mediapipe_geometry_file(geometry):
    assert geometry.input_source == "FACE_LANDMARK_PIPELINE"
    assert geometry.vertices.shape == (468, 3) and geometry.uv.shape == (468, 2)
    assert geometry.triangles.shape == (898, 3)
    assert np.unique(geometry.triangles).size == 468  # every vertex is used
    assert geometry.procrustes_ids.size == 33
    assert geometry.procrustes_weights.min() == pytest.approx(0.005197994410992)
    assert geometry.procrustes_weights.max() == pytest.approx(0.120625205338001)
    assert geometry.procrustes_weights.sum() == pytest.approx(1.055, abs=1e-6)
    assert list(geometry.procrustes_ids[:4]) == [4, 6, 10, 33]
    # The canonical face is in centimetres: its outer eye corners are 8.9 cm apart, nose tip in front.
    corners = geometry.vertices[list(facemesh.OUTER_EYE_CORNERS)]
    assert np.linalg.norm(corners[0] - corners[1]) == pytest.approx(8.89, abs=0.01)
    assert geometry.vertices[facemesh.NOSE_TIP, 2] > corners[:, 2].max()


def test_regions_of_the_canonical_mesh(geometry):
    regions = facemesh.mesh_regions(geometry)
    assert regions["mouth"][[13, 14, 61, 291]].all() and not regions["mouth"][[10, 33, 1]].any()
    assert regions["forehead"][[10, 151]].all() and not regions["forehead"][[1, 13, 33]].any()
    assert regions["outline"][[10, 152, 234, 454]].all()  # top, chin, the two sides
    assert (
        sum(
            mask.astype(int)
            for mask in [regions["rest"], regions["forehead"] | regions["mouth"] | regions["outline"]]
        ).max()
        == 1
    )


def test_grid_clip_gets_the_assumed_eye_corner_distance(geometry):
    clip = facemesh.load_clip("bbaf2n")
    assert clip.sentence == "bin blue at f two now"
    assert clip.capture.points.shape == (75, 478, 3) and clip.capture.frame_rate == 25.0
    assert clip.mesh_points.shape == (75, 468, 3)
    # README: median interocular distance 66.44 px, so 0.09 m / 66.44 px.
    assert clip.metres_per_pixel == pytest.approx(0.09 / 66.44, rel=1e-3)
    corners = clip.capture.points[:, list(facemesh.OUTER_EYE_CORNERS), :2]
    assert np.median(np.linalg.norm(corners[:, 0] - corners[:, 1], axis=1)) == pytest.approx(0.09)


# --------------------------------------------------------------------------- scale and Procrustes


def test_metres_per_pixel_and_lip_opening():
    points = np.zeros((3, 478, 3))
    points[:, 263, 0] = [60.0, 70.0, 80.0]
    points[:, 33, 2] = 1000.0  # depth does not count
    points[:, 14, 1] = [0.0, 5.0, 10.0]
    assert facemesh.metres_per_pixel(points) == pytest.approx(0.09 / 70.0)
    assert facemesh.metres_per_pixel(points, eye_corner_distance_m=0.1) == pytest.approx(0.1 / 70.0)
    np.testing.assert_allclose(facemesh.lip_opening(points), [0, 5, 10])
    with pytest.raises(ValueError, match="must be a positive length"):
        facemesh.metres_per_pixel(points, eye_corner_distance_m=0)
    with pytest.raises(ValueError, match="missing or coincide"):
        facemesh.metres_per_pixel(np.zeros((3, 478, 3)))


def test_fit_procrustes_recovers_a_rigid_motion_with_fixed_weights(rng):
    reference = rng.normal(scale=0.05, size=(40, 3))
    rotation, translation = random_rigid(rng, 6)
    frames = move(reference, rotation, translation)
    frames[:, 20:] += rng.normal(scale=0.02, size=(6, 20, 3))  # points off the basis deform
    weights = np.zeros(40)
    weights[:20] = rng.uniform(0.1, 1.0, 20)
    result = facemesh.fit_procrustes(reference, frames, weights)
    assert rotation_error_degrees(result.rotation, rotation).max() < 1e-9
    assert result.method == "mediapipe_procrustes" and (result.n_rigid == 20).all()
    # Equal weights give the fit on those points.
    equal = facemesh.fit_procrustes(reference, frames, (weights > 0).astype(float))
    plain = baselines.fit_points(reference, frames, np.arange(20))
    np.testing.assert_allclose(equal.rotation, plain.rotation, atol=1e-12)


def test_fit_procrustes_refuses_bad_weights_and_too_few_points(rng):
    reference = rng.normal(size=(10, 3))
    frames = np.repeat(reference[None], 3, axis=0)
    with pytest.raises(ValueError, match=r"must be \(10,\), finite and non-negative"):
        facemesh.fit_procrustes(reference, frames, np.ones(9))
    weights = np.zeros(10)
    weights[:3] = 1.0
    frames[1, 2] = np.nan
    with pytest.raises(ValueError, match="frame 1 has 2 usable points of positive weight"):
        facemesh.fit_procrustes(reference, frames, weights)


def test_read_clip_scales_pixels(tmp_path, rng):
    pixels = rng.normal(scale=20.0, size=(4, 478, 3)).astype(np.float32)
    np.save(tmp_path / "talk.npy", pixels)
    clip = facemesh.read_clip(tmp_path / "talk.npy", frame_rate=30.0)
    scale = facemesh.metres_per_pixel(pixels.astype(float))
    np.testing.assert_allclose(clip.capture.points, pixels.astype(float) * scale)
    assert clip.name == "talk" and clip.capture.frame_rate == 30.0
    np.save(tmp_path / "short.npy", pixels[:, :468])
    with pytest.raises(wcme.CaptureError, match="has 468 points per frame but 478 are expected"):
        facemesh.read_clip(tmp_path / "short.npy", frame_rate=30.0)


# --------------------------------------------------------------------------- analysis helpers


def test_reference_frame_rules():
    lips = np.array([3.0, 1.0, 0.2, 5.0])
    assert facemesh.reference_frame(lips, "first") == 0
    assert facemesh.reference_frame(lips, "lips_closed") == 2
    with pytest.raises(ValueError, match="rule='middle' is not known"):
        facemesh.reference_frame(lips, "middle")


def test_still_frames_picks_the_longest_calm_run():
    lips = np.array([0, 5, 5.1, 5.0, 9, 1, 1.05, 1.1, 1.0, 1.02, 7.0])
    np.testing.assert_array_equal(
        np.flatnonzero(facemesh.still_frames(lips, max_step=0.2, min_run=3)), [5, 6, 7, 8, 9]
    )
    assert not facemesh.still_frames(lips, max_step=0.2, min_run=6).any()


def test_rest_noise_is_the_rms_about_the_mean(rng):
    compensated = np.zeros((6, 2, 3))
    compensated[:, 0, 1] = [1, -1, 1, -1, 100, 100]
    noise = facemesh.rest_noise(compensated, np.array([1, 1, 1, 1, 0, 0], bool))
    np.testing.assert_allclose(noise, [[0, 1, 0], [0, 0, 0]])
    with pytest.raises(ValueError, match="at least 2 frames"):
        facemesh.rest_noise(compensated, np.array([1, 0, 0, 0, 0, 0], bool))


def test_rotation_noise_floor_matches_a_simulation(rng):
    reference = rng.normal(scale=0.05, size=(30, 3))
    weights = rng.uniform(0.2, 1.0, 30)
    sigma = np.column_stack([np.full(30, 0.001), np.full(30, 0.001), np.full(30, 0.003)])
    predicted = facemesh.rotation_noise_floor_deg(reference, weights, sigma)
    frames = reference + rng.normal(size=(4000, 30, 3)) * sigma
    fitted = facemesh.fit_procrustes(reference, frames, weights)
    from scipy.spatial.transform import Rotation

    measured = np.sqrt(np.mean(np.degrees(Rotation.from_matrix(fitted.rotation).magnitude()) ** 2))
    assert measured == pytest.approx(predicted, rel=0.05)


def test_weight_share_by_region():
    regions = {"a": np.array([1, 1, 0], bool), "b": np.array([0, 0, 1], bool)}
    assert facemesh.weight_share_by_region(np.array([1.0, 1.0, 2.0]), regions) == {"a": 0.5, "b": 0.5}
    assert facemesh.weight_share_by_region(np.array([[1.0, 0, 0], [0, 0, 3.0]]), regions) == {
        "a": 0.25,
        "b": 0.75,
    }


def test_first_step_against_the_usual_step():
    frames = np.zeros((5, 3, 3))
    frames[1:, :2, 0] = 2.0  # frame 0 differs by 2, later frames are still
    frames[2:, :2, 1] = [[0.1], [0.2], [0.3]]  # then steps of 0.1
    first, usual = facemesh.first_step(frames, np.array([True, True, False]))
    assert first == pytest.approx(2.0) and usual == pytest.approx(0.1)
    with pytest.raises(ValueError, match="needs"):
        facemesh.first_step(frames[:2], np.array([True, True, False]))
