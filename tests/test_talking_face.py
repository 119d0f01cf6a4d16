"""The generated talking face: size, units, script, pauses, head motion, determinism, ground truth."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wcme import deformation as dm
from wcme import talking_face as tf

FPS = 50  # a quarter of the paper's rate keeps the tests fast; the script is in seconds


@pytest.fixture(scope="module")
def sequence():
    return tf.make_sequence(np.random.default_rng(7), fps=FPS)


# --- the face ---------------------------------------------------------------------------


def test_face_is_a_face_sized_triangle_mesh_in_metres():
    face = tf.make_face()
    vertices = face.vertices
    extent = vertices.max(axis=0) - vertices.min(axis=0)
    assert 500 <= face.n_vertices <= 1500
    assert 0.13 <= extent[0] <= 0.17 and 0.18 <= extent[1] <= 0.22
    assert 0.03 <= extent[2] <= 0.1  # relief of a few centimetres
    assert face.faces.shape[1] == 3 and face.faces.max() == face.n_vertices - 1
    assert np.all(face.mesh.area_faces > 0)
    # Every triangle faces the camera (+z) in the frontal projection.
    normals_z = np.cross(
        vertices[face.faces[:, 1]] - vertices[face.faces[:, 0]],
        vertices[face.faces[:, 2]] - vertices[face.faces[:, 0]],
    )[:, 2]
    assert np.all(normals_z > 0)


def test_nose_tip_stands_out_and_the_lips_are_cut_apart():
    face = tf.make_face()
    vertices = face.vertices
    assert face.region[np.argmax(vertices[:, 2])] == "nose"
    # No triangle joins the upper and the lower lip.
    layout = face.layout
    corners = vertices[face.faces]
    spans = (
        (corners[:, :, 1].min(axis=1) < layout.mouth_y)
        & (corners[:, :, 1].max(axis=1) > layout.mouth_y)
        & (np.abs(corners[:, :, 0].mean(axis=1)) < layout.mouth_half_width)
    )
    assert not spans.any()


def test_regions_partition_the_vertices_and_sit_where_named():
    face = tf.make_face()
    masks = face.regions
    assert set(masks) == set(tf.REGIONS)
    assert np.array_equal(sum(mask.astype(int) for mask in masks.values()), np.ones(face.n_vertices))
    assert all(mask.sum() >= 10 for mask in masks.values())
    height = {name: face.vertices[mask, 1].mean() for name, mask in masks.items()}
    assert (
        height["forehead"]
        > height["brows"]
        > height["eyes"]
        > height["nose"]
        > height["lips"]
        > height["chin"]
    )
    assert face.upper_face.sum() == sum(masks[name].sum() for name in tf.UPPER_FACE)


@pytest.mark.parametrize("spacing, low, high", [(0.004, 1200, 2000), (0.0075, 400, 650)])
def test_spacing_sets_the_vertex_count(spacing, low, high):
    assert low <= tf.make_face(spacing=spacing).n_vertices <= high


def test_bad_inputs_say_what_is_wrong():
    with pytest.raises(ValueError, match="spacing"):
        tf.make_face(spacing=0.5)
    with pytest.raises(ValueError, match="region"):
        tf.make_face().mask("ears")
    with pytest.raises(ValueError, match="noise"):
        tf.make_sequence(np.random.default_rng(0), noise=-1.0)
    articulation = tf.make_articulation(tf.make_face())
    with pytest.raises(ValueError, match="articulator values"):
        articulation.deform(np.zeros((3, 4)))


# --- the articulation model ---------------------------------------------------------------


def test_jaw_opening_is_a_rotation_about_the_hinge_for_the_chin():
    face = tf.make_face()
    articulation = tf.make_articulation(face)
    angle = np.radians(5.0)
    moved = articulation.deform([[angle, 0, 0, 0, 0]])[0]
    full = articulation.jaw_weight == 1.0
    assert full.sum() > 20 and articulation.jaw_weight[face.mask("chin")].mean() > 0.9
    arm = face.vertices[full] - articulation.hinge
    expected = arm @ Rotation.from_rotvec([angle, 0, 0]).as_matrix().T - arm
    np.testing.assert_allclose(moved[full], expected, atol=1e-15)
    # The chin goes down; the upper face does not move.
    assert moved[face.mask("chin"), 1].mean() < -0.005
    assert np.abs(moved[face.mask("forehead", "brows", "eyes")]).max() == 0.0
    assert np.abs(moved[face.mask("nose")]).max() < 1e-4  # only the nose's base, barely


def test_brow_raise_reaches_the_forehead_a_little():
    face = tf.make_face()
    articulation = tf.make_articulation(face)
    moved = np.linalg.norm(articulation.deform([[0, 0, 0, 0, 0.001]])[0], axis=1)
    brows, forehead = moved[face.mask("brows")], moved[face.mask("forehead")]
    assert 0.0005 < brows.mean() and brows.max() <= 0.001 + 1e-12
    assert 0.0001 < forehead.mean() < 0.5 * brows.mean()
    assert np.abs(moved[face.mask("chin", "lips")]).max() < 1e-9


# --- the sequence --------------------------------------------------------------------------


def test_six_words_with_pauses_in_order(sequence):
    assert sequence.words == ("one", "two", "three", "four", "five", "six")
    spans = sequence.utterance_spans
    assert spans.shape == (6, 2) and np.array_equal(spans[:, 0], sequence.word_onsets)
    assert np.all(spans[:, 1] > spans[:, 0])
    gaps = (spans[1:, 0] - spans[:-1, 1]) / sequence.fps
    assert np.all((gaps > 0.7) & (gaps < 1.3))  # pauses of about a second
    assert sequence.word_onsets[0] > 0 and spans[-1, 1] < sequence.n_frames


def test_frame_zero_is_neutral_and_unmoved(sequence):
    assert np.abs(sequence.deformation[0]).max() == 0.0
    np.testing.assert_allclose(sequence.rotation[0], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(sequence.translation[0], 0.0, atol=1e-15)
    np.testing.assert_array_equal(sequence.reference, sequence.frames[0])


def test_pauses_return_near_neutral_with_the_set_residual(sequence):
    distance = sequence.true_distance.mean(axis=1)
    pauses, peaks = sequence.pause_mask(), sequence.peak_mask()
    assert pauses.sum() > 0.3 * sequence.n_frames
    np.testing.assert_allclose(distance[pauses].mean(), sequence.params["pause_residual"], rtol=0.05)
    for start, stop in sequence.utterance_spans:
        assert distance[start:stop].max() > 2 * sequence.params["pause_residual"]
    assert distance[peaks].mean() > 2.5 * distance[pauses].mean()


def test_deformation_grows_with_the_pause_residual_setting():
    quiet = tf.make_sequence(np.random.default_rng(1), fps=FPS, pause_residual=0.0)
    settled = quiet.true_distance[quiet.pause_mask()]
    assert settled.max() < 1e-6


def test_head_motion_is_small_smooth_and_within_bounds(sequence):
    euler = sequence.euler_deg
    bound = sequence.params["max_rotation_deg"]
    assert np.abs(euler).max() <= bound + 1e-9
    assert np.abs(euler).max(axis=0).min() > 0.9 * bound  # every axis moves
    _, _, _, pivot_shift = tf.head_motion(np.random.default_rng(3), 500)
    assert np.abs(pivot_shift).max() <= 0.01 + 1e-12
    # Smooth: no more than a few hundredths of a degree between frames at 50 fps.
    assert np.abs(np.diff(euler, axis=0)).max() < 0.2
    # The face moves about a centimetre or so, not more than a few.
    centre = sequence.frames.mean(axis=1)
    assert 0.003 < np.linalg.norm(centre - centre[0], axis=1).max() < 0.04


def test_frames_are_the_moved_deformed_face_plus_noise(sequence):
    model = sequence.face.vertices
    clean = (model + sequence.deformation) @ sequence.rotation.transpose(0, 2, 1) + sequence.translation[
        :, None, :
    ]
    noise = sequence.frames - clean
    assert abs(noise.std() - sequence.noise) < 0.05 * sequence.noise
    assert abs(noise.mean()) < 0.05 * sequence.noise


def test_same_generator_seed_gives_the_same_sequence_and_another_differs():
    first = tf.make_sequence(np.random.default_rng(11), fps=25)
    again = tf.make_sequence(np.random.default_rng(11), fps=25)
    other = tf.make_sequence(np.random.default_rng(12), fps=25)
    np.testing.assert_array_equal(first.frames, again.frames)
    np.testing.assert_array_equal(first.word_onsets, again.word_onsets)
    assert not np.array_equal(first.frames[:10], other.frames[:10])


def test_fps_changes_the_frame_count_not_the_script():
    slow = tf.make_sequence(np.random.default_rng(5), fps=25)
    fast = tf.make_sequence(np.random.default_rng(5), fps=100)
    assert abs((fast.n_frames - 1) / (slow.n_frames - 1) - 4) < 0.02
    np.testing.assert_allclose(fast.word_onsets / fast.fps, slow.word_onsets / slow.fps, atol=0.03)


# --- the ground truth ----------------------------------------------------------------------


def test_true_motion_compensates_exactly_on_noise_free_data():
    clean = tf.make_sequence(np.random.default_rng(2), fps=25, noise=0.0)
    residual = dm.compensated_deformation(clean.reference, clean.frames, clean.true_motion())
    np.testing.assert_allclose(residual, clean.deformation, atol=1e-15)


def test_lead_in_is_exactly_neutral(sequence):
    lead_in = sequence.lead_in_mask()
    assert lead_in.sum() > 0.1 * sequence.fps and not lead_in[0]
    assert np.abs(sequence.deformation[lead_in]).max() == 0.0


def test_word_at_names_the_word_or_the_pause(sequence):
    start, stop = sequence.utterance_spans[2]
    assert sequence.word_at(start) == "three" and sequence.word_at(stop - 1) == "three"
    assert sequence.word_at(stop) == "pause after three"
    assert sequence.word_at(0) == "lead-in"
    with pytest.raises(ValueError, match="outside"):
        sequence.word_at(sequence.n_frames)
