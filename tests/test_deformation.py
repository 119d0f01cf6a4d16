"""Deformation analysis: compensation, distances, the deformation map, basis shapes."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wcme
from wcme import deformation as dm
from wcme import talking_face as tf

from conftest import move, random_rigid


@pytest.fixture(scope="module")
def talking():
    """A short noisy talking face, compensated by WCME."""
    sequence = tf.make_sequence(np.random.default_rng(3), fps=25)
    result = wcme.estimate(sequence.reference, sequence.frames)
    return sequence, dm.compensated_deformation(sequence.reference, sequence.frames, result)


def low_rank_sequence(rng, n_frames=40, n_points=30, rank=4):
    coefficients = rng.normal(size=(n_frames, rank))
    shapes = rng.normal(size=(rank, n_points * 3))
    return (coefficients @ shapes).reshape(n_frames, n_points, 3) * 1e-3


# --- compensation and distances ------------------------------------------------------------


def test_compensation_of_a_known_rigid_motion_is_exact_without_noise(rng):
    face = tf.make_face(spacing=0.008)
    reference = face.vertices
    rotation, translation = random_rigid(rng, 12, max_degrees=5.0)
    frames = move(reference, rotation, translation)
    result = wcme.estimate(reference, frames)
    residual = dm.compensated_deformation(reference, frames, result)
    assert np.abs(residual).max() < 1e-12
    summary = dm.frame_distance_summary(residual)
    assert list(summary.columns) == ["max [m]", "mean [m]"] and len(summary) == 12
    assert summary.to_numpy().max() < 1e-12


def test_compensation_with_the_true_motion_returns_the_true_deformation():
    clean = tf.make_sequence(np.random.default_rng(4), fps=20, noise=0.0)
    residual = dm.compensated_deformation(clean.reference, clean.frames, clean.true_motion())
    np.testing.assert_allclose(residual, clean.deformation, atol=1e-15)


def test_compensated_deformation_rejects_a_foreign_reference(rng):
    reference = rng.normal(size=(10, 3))
    frames = np.repeat(reference[None], 3, axis=0)
    result = wcme.estimate(reference, frames)
    with pytest.raises(ValueError, match="reference"):
        dm.compensated_deformation(reference[:5], frames, result)


def test_distances_are_vertex_lengths_and_skip_missing():
    deformation = np.zeros((2, 3, 3))
    deformation[0, 0] = [0.003, 0.004, 0.0]  # 5 mm
    deformation[1, 2] = [0.0, 0.0, 0.002]
    deformation[1, 1] = np.nan
    distances = dm.vertex_distances(deformation)
    np.testing.assert_allclose(distances[0], [0.005, 0.0, 0.0])
    summary = dm.frame_distance_summary(deformation)
    np.testing.assert_allclose(summary["max [m]"], [0.005, 0.002])
    np.testing.assert_allclose(summary["mean [m]"], [0.005 / 3, 0.001])
    with pytest.raises(ValueError, match=r"\(F, N, 3\)"):
        dm.vertex_distances(np.zeros((4, 3)))


# --- the deformation map ---------------------------------------------------------------------


def test_deformation_map_is_highest_where_the_articulation_moves_most(talking):
    sequence, deformation = talking
    level = dm.deformation_map(deformation)
    assert level.max() == pytest.approx(1.0) and level.min() >= 0
    movement = sequence.true_distance.mean(axis=0)
    assert level[np.argmax(movement)] > 0.85
    top = level >= np.quantile(level, 0.95)
    assert sequence.face.mask("chin", "lips")[top].mean() > 0.8
    regions = dm.region_summary(level, sequence.face.regions)
    assert regions.loc["chin", "mean"] > 3 * regions.loc["forehead", "mean"]
    assert regions.loc["lips", "mean"] > 3 * regions.loc["eyes", "mean"]
    # Ranked like the true movement (noise flattens the still regions, so a rank correlation).
    ranks = pd.Series(level).rank().corr(pd.Series(movement).rank())
    assert ranks > 0.6


def test_deformation_map_statistics_and_units():
    deformation = np.zeros((4, 2, 3))
    deformation[:, 0, 0] = [0.001, 0.001, 0.001, 0.005]
    np.testing.assert_allclose(dm.deformation_map(deformation, normalise=False), [0.002, 0.0])
    np.testing.assert_allclose(
        dm.deformation_map(deformation, statistic="max", normalise=False), [0.005, 0.0]
    )
    np.testing.assert_allclose(
        dm.deformation_map(deformation, statistic="rms", normalise=False), [np.sqrt((3e-6 + 25e-6) / 4), 0.0]
    )
    with pytest.raises(ValueError, match="statistic"):
        dm.deformation_map(deformation, statistic="median")
    with pytest.raises(ValueError, match="zero everywhere"):
        dm.deformation_map(np.zeros((2, 2, 3)))


def test_region_summary_checks_mask_shapes():
    table = dm.region_summary(np.array([1.0, 2.0, 3.0]), {"a": np.array([1, 1, 0], bool)})
    assert table.loc["a", "mean"] == 1.5 and table.loc["a", "max"] == 2.0
    assert table.loc["a", "vertices"] == 2
    with pytest.raises(ValueError, match="region 'b'"):
        dm.region_summary(np.zeros(3), {"b": np.ones(4, bool)})


# --- basis shapes ------------------------------------------------------------------------------


@pytest.mark.parametrize("centre", [False, True])
def test_reconstruction_error_falls_with_k_and_is_zero_at_full_rank(rng, centre):
    deformation = low_rank_sequence(rng) + rng.normal(scale=2e-4, size=(40, 30, 3))
    basis = dm.basis_shapes(deformation, centre=centre)
    errors = dm.reconstruction_error(deformation, basis)
    assert errors.index[0] == 0 and errors.index[-1] == basis.shapes.shape[0]
    assert np.all(np.diff(errors.to_numpy()) <= 1e-15)
    assert errors.iloc[-1] < 1e-15
    assert errors.iloc[0] > 5 * errors.iloc[5]  # rank 4 (+1 for an offset), then noise
    np.testing.assert_allclose(basis.explained_variance_ratio.sum(), 1.0)
    np.testing.assert_allclose(basis.reconstruct(0), np.broadcast_to(basis.mean, deformation.shape))


def test_centring_puts_the_mean_in_the_basis(rng):
    deformation = low_rank_sequence(rng) + 0.002  # a constant offset on every vertex
    plain, centred = dm.basis_shapes(deformation), dm.basis_shapes(deformation, centre=True)
    np.testing.assert_allclose(centred.mean, deformation.mean(axis=0))
    assert np.abs(plain.mean).max() == 0.0
    # The centred basis needs one shape fewer for the same rank-plus-offset data.
    assert dm.reconstruction_error(deformation, centred, [4]).iloc[0] < 1e-15
    assert dm.reconstruction_error(deformation, plain, [5]).iloc[0] < 1e-15
    assert dm.reconstruction_error(deformation, plain, [4]).iloc[0] > 1e-6


@pytest.mark.parametrize("n_frames", [20, 200])  # wide and tall matrices
def test_gram_route_agrees_with_the_svd(rng, n_frames):
    deformation = low_rank_sequence(rng, n_frames=n_frames, n_points=20, rank=6) + rng.normal(
        scale=1e-4, size=(n_frames, 20, 3)
    )
    exact = dm.basis_shapes(deformation)
    fast = dm.basis_shapes(deformation, method="gram")
    rank = fast.shapes.shape[0]
    np.testing.assert_allclose(fast.singular_values, exact.singular_values[:rank], rtol=1e-8)
    for k in (1, 3, 6, rank):
        np.testing.assert_allclose(fast.reconstruct(k), exact.reconstruct(k), atol=1e-12)
    with pytest.raises(ValueError, match="method"):
        dm.basis_shapes(deformation, method="qr")


def test_basis_shapes_reject_missing_points_and_bad_k(rng):
    deformation = low_rank_sequence(rng)
    broken = deformation.copy()
    broken[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        dm.basis_shapes(broken)
    basis = dm.basis_shapes(deformation)
    with pytest.raises(ValueError, match="rank"):
        basis.reconstruct(basis.shapes.shape[0] + 1)
    with pytest.raises(ValueError, match="rank"):
        dm.reconstruction_error(deformation, basis, [0, 10_000])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rank=st.integers(1, 6), threshold_mm=st.floats(0.01, 2.0))
def test_first_k_below_matches_a_scan_of_every_k(seed, rank, threshold_mm):
    rng = np.random.default_rng(seed)
    deformation = low_rank_sequence(rng, n_frames=15, n_points=8, rank=rank) + rng.normal(
        scale=1e-4, size=(15, 8, 3)
    )
    basis = dm.basis_shapes(deformation)
    errors = dm.reconstruction_error(deformation, basis)
    threshold = threshold_mm * 1e-3
    expected = int(errors.index[np.argmax(errors.to_numpy() < threshold)])
    assert dm.first_k_below(deformation, basis, threshold) == expected
    np.testing.assert_allclose(
        dm.reconstruction_error_at(deformation, basis, expected), errors[expected], rtol=1e-12, atol=1e-18
    )
    with pytest.raises(ValueError, match="threshold"):
        dm.first_k_below(deformation, basis, 0.0)


def test_first_k_below_is_none_when_even_full_rank_misses(rng):
    deformation = low_rank_sequence(rng, n_frames=6, n_points=4, rank=2)
    basis = dm.basis_shapes(deformation)
    assert dm.first_k_below(deformation, basis, 1e-300) is None
    assert dm.first_k_below(deformation, basis, 1.0) == 0


# --- compensating a talking face (the Fig. 5-7 analysis) -----------------------------------


@pytest.fixture(scope="module")
def sequence():
    return tf.make_sequence(np.random.default_rng(7), fps=50)


@pytest.fixture(scope="module")
def compensated(sequence):
    return dm.analyse(sequence)


def test_wcme_recovers_the_head_pose_and_beats_the_forehead_fit_while_speaking(sequence, compensated):
    wcme_error = sequence.rotation_error_deg(compensated.wcme)
    forehead_error = sequence.rotation_error_deg(compensated.predefined)
    speaking = sequence.speaking_mask()
    assert wcme_error.mean() < 0.1 and wcme_error.max() < 0.5  # degrees
    assert wcme_error[speaking].mean() < forehead_error[speaking].mean()
    assert sequence.translation_error(compensated.wcme).mean() < 0.0005
    assert compensated.predefined_mask.sum() == sequence.face.mask("forehead").sum()


def test_wcme_uses_fewest_vertices_at_peak_deformation(sequence, compensated):
    used = compensated.wcme.n_rigid
    assert used[sequence.pause_mask()].mean() > used[sequence.peak_mask()].mean()
    lowest = compensated.wcme.rigid[np.argmin(used)]
    assert not (lowest & sequence.face.mask("chin")).any()
    assert (lowest & sequence.face.mask("forehead")).sum() > 0.9 * sequence.face.mask("forehead").sum()
