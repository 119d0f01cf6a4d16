"""The synthetic test of section 2.2: model, motion, deformation, noise, ground truth, Table 1 runs."""

import dataclasses
import warnings

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from wcme import baselines, synthetic, table1


@pytest.fixture(scope="module")
def sequence():
    return synthetic.make_sequence(np.random.default_rng(11), n_frames=200)


def test_model_has_the_papers_counts_and_about_half_flexible():
    mesh, flexible = synthetic.make_model()
    assert isinstance(mesh, trimesh.Trimesh)
    assert len(mesh.vertices) == 651 and len(mesh.faces) == 1200
    assert flexible.sum() == 336 and 0.45 < flexible.mean() < 0.55
    # Flexible is the lower ("chin") part; the rigid part is above it.
    assert mesh.vertices[flexible, 1].max() < mesh.vertices[~flexible, 1].min()
    # Every triangle is used once, faces point the same way (+z, towards the viewer).
    assert len(np.unique(np.sort(mesh.faces, axis=1), axis=0)) == 1200
    assert (mesh.face_normals[:, 2] > 0).all() or (mesh.face_normals[:, 2] < 0).all()
    extent = mesh.vertices.max(axis=0) - mesh.vertices.min(axis=0)
    np.testing.assert_allclose(extent[:2], [0.2, 0.3])


@settings(max_examples=20, deadline=None)
@given(n_cols=st.integers(2, 30), n_rows=st.integers(2, 30))
def test_grid_gives_two_triangles_per_cell(n_cols, n_rows):
    faces = synthetic.grid_faces(n_cols, n_rows)
    assert faces.shape == (2 * (n_cols - 1) * (n_rows - 1), 3)
    assert faces.min() == 0 and faces.max() == n_cols * n_rows - 1


def test_applied_motion_is_sine_shaped_within_the_papers_limits(sequence):
    assert np.abs(sequence.euler_deg).max() <= 10 + 1e-9
    assert np.abs(sequence.euler_deg).max() > 9.9
    assert np.abs(sequence.translation).max() <= 0.01 + 1e-12
    assert np.abs(sequence.translation).max() > 0.0099
    # Phase-shifted axes: no two axes move alike.
    correlation = np.corrcoef(sequence.euler_deg.T)
    assert (np.abs(correlation[np.triu_indices(3, 1)]) < 0.9).all()
    np.testing.assert_allclose(
        Rotation.from_euler("xyz", sequence.euler_deg, degrees=True).as_matrix(), sequence.rotation
    )


def test_frames_are_the_moved_deformed_model_plus_the_stated_noise(sequence):
    model = np.asarray(sequence.mesh.vertices)
    clean = np.einsum("fij,fnj->fni", sequence.rotation, model + sequence.deformation)
    clean += sequence.translation[:, None, :]
    noise = sequence.frames - clean
    assert abs(noise.std() - 0.001) < 2e-5
    assert abs(noise.mean()) < 2e-5
    assert abs(np.corrcoef(noise[..., 0].ravel(), noise[..., 1].ravel())[0, 1]) < 0.01
    reference_noise = sequence.reference - model
    assert abs(reference_noise.std() - 0.001) < 1e-4


def test_clean_reference_is_the_model():
    clean = synthetic.make_sequence(np.random.default_rng(0), n_frames=5, noisy_reference=False)
    np.testing.assert_array_equal(clean.reference, clean.mesh.vertices)


def test_same_generator_state_same_sequence_and_different_seeds_differ():
    a = synthetic.make_sequence(np.random.default_rng(3), n_frames=10)
    b = synthetic.make_sequence(np.random.default_rng(3), n_frames=10)
    c = synthetic.make_sequence(np.random.default_rng(4), n_frames=10)
    np.testing.assert_array_equal(a.frames, b.frames)
    np.testing.assert_array_equal(a.reference, b.reference)
    assert not np.allclose(a.frames, c.frames)


def test_deformation_ground_truth(sequence):
    amplitude = sequence.amplitude
    assert amplitude.max() == pytest.approx(0.02)
    assert (amplitude[:51] == 0).all() and (amplitude[51:100] > 0).all() and (amplitude[100:151] == 0).all()
    np.testing.assert_array_equal(sequence.deformed, amplitude > 0)
    # Only flexible vertices move, and only in deformed frames.
    assert not sequence.displaced[:, ~sequence.flexible].any()
    assert not sequence.displaced[~sequence.deformed].any()
    assert sequence.displaced[sequence.deformed][:, sequence.flexible].mean() > 0.95
    # The two handles move by exactly the amplitude; the thin-plate spline carries the
    # chin edge beyond them further (up to 1.8x), but never the rigid part.
    assert (sequence.displacement.max(axis=1) <= 1.8 * amplitude + 1e-12).all()
    assert (sequence.displacement.max(axis=1) >= amplitude - 1e-12).all()
    handle_moves = np.isclose(sequence.displacement, amplitude[:, None], rtol=1e-9, atol=0)
    assert (handle_moves[sequence.deformed].sum(axis=1) >= 2).all()


def test_pinned_field_fades_into_the_rigid_part():
    mesh, flexible = synthetic.make_model()
    field = np.linalg.norm(synthetic.deformation_field(mesh, flexible), axis=1)
    rows = np.repeat(np.arange(31), 21)
    boundary_row = rows[flexible].max()  # the flexible row next to the rigid part
    assert field[rows == boundary_row].max() < 0.25 * field.max()
    assert field[~flexible].max() == 0


def test_unpinned_field_needs_a_decaying_kernel():
    mesh, flexible = synthetic.make_model()
    with pytest.raises(ValueError, match="gaussian"):
        synthetic.deformation_field(mesh, flexible, pin_rigid=False)
    field = synthetic.deformation_field(
        mesh, flexible, pin_rigid=False, kernel="gaussian", epsilon=20.0, degree=-1
    )
    assert np.abs(field[~flexible]).max() == 0
    assert np.linalg.norm(field, axis=1).max() == pytest.approx(1.0)


def test_select_frames_keeps_the_ground_truth_of_those_frames(sequence):
    part = sequence.select_frames(slice(3, None, 7))
    np.testing.assert_array_equal(part.frames, sequence.frames[3::7])
    np.testing.assert_array_equal(part.euler_deg, sequence.euler_deg[3::7])
    np.testing.assert_array_equal(part.reference, sequence.reference)
    with pytest.raises(ValueError, match="keeps no frame"):
        sequence.select_frames(slice(0, 0))


def test_pose_errors_vanish_for_an_exact_estimate():
    clean = synthetic.make_sequence(np.random.default_rng(0), n_frames=30, noise=0.0)
    result = baselines.fit_oracle(clean.reference, clean.frames, clean.rigid_mask)
    errors = clean.pose_errors(result)
    assert list(errors.columns) == synthetic.TABLE1_COLUMNS
    assert errors.to_numpy().max() < 1e-9
    assert clean.rotation_error_deg(result).max() < 1e-9


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="noise"):
        synthetic.make_sequence(np.random.default_rng(0), noise=-1)
    with pytest.raises(ValueError, match="flexible_fraction"):
        synthetic.make_model(flexible_fraction=1.0)
    with pytest.raises(ValueError, match="method"):
        table1.run_method("icp", synthetic.make_sequence(np.random.default_rng(0), n_frames=2))


def test_table1_runs_structure_and_slow_method_options():
    runs = table1.table1_runs(
        np.random.default_rng(0),
        n_seeds=2,
        methods=("wcme", "oracle", "lts"),
        seeds_by_method={"lts": 1},
        frame_step_by_method={"lts": 5},
        method_options={"lts": dict(n_starts=2)},
        n_frames=20,
    )
    counts = runs.groupby("method").seed.nunique()
    assert counts["wcme"] == 2 and counts["oracle"] == 2 and counts["lts"] == 1
    assert set(runs[runs.method == "lts"].n_frames) == {4}
    assert set(runs.statistic) == {"mean", "max"}
    means = runs[runs.statistic == "mean"].set_index(["method", "seed"])[synthetic.TABLE1_COLUMNS]
    maxima = runs[runs.statistic == "max"].set_index(["method", "seed"])[synthetic.TABLE1_COLUMNS]
    assert (means <= maxima).all().all()
    summary = table1.summarise_runs(runs)
    assert summary.loc[("lts", "mean", "rot x [deg]"), "n_seeds"] == 1
    table = table1.table1_beside_paper(summary)
    assert list(table.index) == synthetic.TABLE1_COLUMNS
    np.testing.assert_allclose(table[("mean", "paper")], table1.PAPER_TABLE1["mean"])
    assert list(table1.methods_table(summary).index) == ["wcme", "oracle", "lts"]
    with pytest.raises(ValueError, match="ransac"):
        table1.table1_runs(np.random.default_rng(0), methods=("wcme",), seeds_by_method={"ransac": 1})


def test_table1_runs_by_phase_are_the_frames_of_the_full_run():
    options = dict(n_seeds=1, methods=("oracle",), n_frames=120)
    rest = table1.table1_runs(np.random.default_rng(2), phase="rest", **options)
    full = synthetic.make_sequence(np.random.default_rng(2).spawn(1)[0], n_frames=120)
    at_rest = full.select_frames(~full.deformed)
    expected = table1.error_statistics(at_rest, table1.run_method("oracle", at_rest))
    np.testing.assert_allclose(
        rest.set_index("statistic").loc[["mean", "max"], synthetic.TABLE1_COLUMNS],
        expected.loc[["mean", "max"]],
    )
    assert rest.n_frames.iloc[0] == (~full.deformed).sum()
    with pytest.raises(ValueError, match="phase"):
        table1.table1_runs(np.random.default_rng(0), phase="peak", **options)


def test_rigid_set_composition_adds_up(sequence):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = table1.run_method("wcme", sequence)
    table = table1.rigid_set_composition(sequence, result)
    parts = table.drop(columns=["amplitude_mm", "used"]).sum(axis=1)
    np.testing.assert_array_equal(parts, table["used"])
    np.testing.assert_array_equal(table["used"], result.n_rigid)
    shares = table1.kept_share_by_offset(sequence, result, edges_mm=(0, 1, 10, 100))
    # Offsets below the noise are kept, offsets beyond ten noise levels almost never.
    assert shares.kept_share.iloc[0] > 0.9 and shares.kept_share.iloc[-1] < 0.01
    assert shares.vertex_frames.sum() == sequence.deformed.sum() * sequence.flexible.sum()


def test_small_offset_fits_end_at_the_all_points_fit(sequence):
    table = table1.small_offset_fits(sequence, thresholds_in_noise=(0, 1e9))
    oracle = baselines.fit_oracle(sequence.reference, sequence.frames, sequence.rigid_mask)
    every = baselines.fit_all_points(sequence.reference, sequence.frames)
    deformed = sequence.deformed
    np.testing.assert_allclose(
        table.deformed_error_deg,
        [
            sequence.rotation_error_deg(oracle)[deformed].mean(),
            sequence.rotation_error_deg(every)[deformed].mean(),
        ],
    )


def test_sensitivity_variants_share_the_noise():
    table = table1.sensitivity(np.random.default_rng(0), {"a": {}, "b": {}}, n_frames=20)
    np.testing.assert_allclose(table.xs("a").to_numpy(float), table.xs("b").to_numpy(float))
    assert (table.xs("oracle", level="method")["vs_oracle"] == 1).all()


def test_two_gauss_newton_passes_match_the_closed_form(sequence):
    gaps = table1.solver_gaps_deg(sequence.select_frames(slice(None, None, 10)), passes=(1, 2))
    assert gaps[2] < 1e-4 < gaps[1]


def test_offset_profile_counts_the_flexible_offsets_of_deformed_frames_by_band(sequence):
    # Three frames: one at rest, two deformed. The flexible vertices of the deformed frames are
    # offset by 0.5, 2 and 7 noise sigma (a quarter, a half, a quarter of them); the rest frame and
    # the rigid vertices get large offsets, which the profile must leave out.
    part = sequence.select_frames([0, 1, 2])
    flexible = np.flatnonzero(part.flexible)
    quarter = len(flexible) // 4
    offsets_in_noise = np.full(len(flexible), 2.0)
    offsets_in_noise[:quarter], offsets_in_noise[-quarter:] = 0.5, 7.0
    deformation = np.zeros_like(part.deformation)
    deformation[:, :, 0] = 50 * part.noise  # rigid vertices and the rest frame: far out
    deformation[1:, flexible, 0] = offsets_in_noise * part.noise
    built = dataclasses.replace(part, amplitude=np.array([0.0, 0.01, 0.02]), deformation=deformation)
    profile = table1.offset_profile(built)
    expected = np.array([quarter, len(flexible) - 2 * quarter, quarter]) / len(flexible)
    assert list(profile.index) == ["0-1σ", "1-5σ", "≥5σ"]
    np.testing.assert_allclose(profile.to_numpy(), expected, rtol=1e-12)


#: Every deformation model the notebooks use (the pinned thin-plate spline default at several
#: offset directions and sizes, the pinned local Gaussian bump, the unpinned Gaussian bump).
DEFORMATION_MODELS = {
    "thin-plate spline, default": ({}, {}),
    "thin-plate spline, out of plane": ({}, dict(offset_direction_deg=0.0)),
    "thin-plate spline, in plane": ({}, dict(offset_direction_deg=90.0)),
    "thin-plate spline, 1 m model": (dict(width=1.0, height=1.5), {}),
    "pinned Gaussian bump": ({}, dict(kernel="gaussian", epsilon=60.0, degree=-1)),
    "unpinned Gaussian bump": ({}, dict(kernel="gaussian", epsilon=20.0, degree=-1, pin_rigid=False)),
}


@pytest.mark.parametrize("name", DEFORMATION_MODELS)
def test_deformation_fields_do_not_rest_on_round_off(name):
    model_options, field_options = DEFORMATION_MODELS[name]
    mesh, flexible = synthetic.make_model(**model_options)
    field = synthetic.deformation_field(mesh, flexible, **field_options)
    rng = np.random.default_rng(5)
    for _ in range(3):
        moved = trimesh.Trimesh(
            np.asarray(mesh.vertices) + rng.normal(scale=1e-12, size=mesh.vertices.shape),
            mesh.faces,
            process=False,
        )
        changed = synthetic.deformation_field(moved, flexible, **field_options)
        assert np.abs(changed - field).max() < 1e-9 * np.abs(field).max(), name


def test_an_ill_conditioned_field_is_refused():
    mesh, flexible = synthetic.make_model()
    with pytest.raises(ValueError, match="ill-conditioned"):
        synthetic.deformation_field(mesh, flexible, kernel="gaussian", epsilon=20.0, degree=-1)
    sites = np.asarray(mesh.vertices)[~flexible]
    assert synthetic.interpolation_condition(sites, kernel="gaussian", epsilon=20.0, degree=-1) > 1e15
    assert synthetic.interpolation_condition(sites, kernel="gaussian", epsilon=60.0, degree=-1) < 1e6


def test_default_handles_lie_on_one_row_mirrored():
    mesh, flexible = synthetic.make_model()
    field = synthetic.deformation_field(mesh, flexible)
    vertices = np.asarray(mesh.vertices)
    handles = np.flatnonzero(
        np.isclose(np.linalg.norm(field, axis=1), 1.0) & (np.abs(np.abs(vertices[:, 0]) - 0.05) < 1e-9)
    )
    assert len(handles) == 2
    assert vertices[handles[0], 1] == vertices[handles[1], 1]


def test_offset_direction_runs_from_out_of_plane_to_in_plane():
    out, inside = synthetic.handle_offset_directions(0.0), synthetic.handle_offset_directions(90.0)
    np.testing.assert_allclose(out, [[0, 0, 1], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(inside[:, 2], 0, atol=1e-15)
    np.testing.assert_allclose(inside, [[-0.6, -0.8, 0], [0.6, -0.8, 0]], atol=1e-15)
    default = synthetic.handle_offset_directions()
    explicit = np.array([[-0.3, -0.4, 0.87], [0.3, -0.4, 0.87]])
    np.testing.assert_allclose(
        default, explicit / np.linalg.norm(explicit, axis=1, keepdims=True), atol=1e-15
    )
    mesh, flexible = synthetic.make_model()
    with pytest.raises(ValueError, match="not both"):
        synthetic.deformation_field(mesh, flexible, handle_offsets=explicit, offset_direction_deg=10.0)
    sequence = synthetic.make_sequence(np.random.default_rng(0), n_frames=100, offset_direction_deg=90.0)
    assert sequence.params["offset_direction_deg"] == 90.0
    assert np.abs(sequence.deformation[..., :2]).max() > 0.01
    assert np.abs(sequence.deformation[..., 2]).max() < 1e-12


def test_readings_table_has_the_stated_columns_and_rows():
    runs = table1.readings_runs(
        3,
        widths=(0.2, 1.0),
        directions_deg=(0.0, 90.0),
        peaks_mm=(20.0,),
        n_seeds=2,
        frame_step=20,
        n_frames=100,
    )
    floor = table1.noise_floor_runs(3, n_seeds=2, frame_step=20, n_frames=100)
    table = table1.readings_table(runs, floor, paper_consistent="1 m, φ 90°, 20 mm")
    assert tuple(table.columns) == table1.READINGS_COLUMNS
    assert table.columns[4:8].tolist() == ["rot_x_mean", "rot_x_max", "rot_y_mean", "rot_y_max"]
    assert list(table.reading) == [
        "0.2 m, φ 0°, 20 mm",
        "0.2 m, φ 90°, 20 mm",
        "1 m, φ 0°, 20 mm",
        "1 m, φ 90°, 20 mm",
        "noise floor",
        "paper-consistent",
    ]
    assert table.loc[table.reading == "noise floor", "rot_x_mean_ratio"].isna().all()
    # out of plane, WCME trails the oracle about x far more than in the plane
    assert table.rot_x_mean_ratio[0] > 2 * table.rot_x_mean_ratio[1]
    # rotation errors shrink with the model's size
    assert table.rot_y_mean[2] < table.rot_y_mean[0] / 2
    distance = table1.paper_distance(table)
    exact = table.iloc[[0]].copy()
    for entry in ("rot_x_mean", "rot_y_mean", "rot_z_mean", "rot_x_max", "rot_y_max", "rot_z_max"):
        exact[entry] = table1.paper_value(entry)
    assert table1.paper_distance(exact).iloc[0] == pytest.approx(0.0, abs=1e-12)
    assert (distance > 0).all()
    with pytest.raises(ValueError, match="not a reading"):
        table1.readings_table(runs, floor, paper_consistent="2 m, φ 0°, 20 mm")
