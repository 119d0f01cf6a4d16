"""The baselines: clean-data recovery, robustness where it is expected, and their errors."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wcme import baselines, methods

from conftest import move, paper_like_case, random_rigid, rotation_error_degrees

#: Smaller sizes of the randomised baselines, to keep the tests fast.
FAST_OPTIONS = {"ransac": {"n_trials": 30}, "lts": {"n_starts": 3}}


def fit_registered(name, reference, frames, rng):
    """Fit the registered method ``name`` with the inputs it may need (all points rigid, every 3rd chosen)."""
    n_points = reference.shape[0]
    # MediaPipe's fit takes fixed weights per point as its predefined input; the others point indices.
    chosen = np.ones(n_points) if name == "mediapipe_procrustes" else np.arange(0, n_points, 3)
    inputs = dict(rigid_mask=np.ones(n_points, bool), predefined=chosen, rng=rng)
    return methods.fit(name, reference, frames, **inputs, **FAST_OPTIONS.get(name, {}))


@pytest.mark.parametrize("name", methods.METHODS)
def test_every_registered_method_recovers_a_clean_rigid_motion(rng, name):
    reference = rng.normal(scale=0.1, size=(50, 3))
    rotation, translation = random_rigid(rng, 8)
    frames = move(reference, rotation, translation)
    result = fit_registered(name, reference, frames, rng)
    np.testing.assert_allclose(result.rotation, rotation.transpose(0, 2, 1), atol=1e-9)
    np.testing.assert_allclose(result.compensate(frames), np.broadcast_to(reference, frames.shape), atol=1e-9)


@pytest.mark.parametrize("name", ["irls_tukey", "ransac", "lts"])
def test_robust_baselines_beat_all_points_under_gross_outliers(rng, name):
    reference = rng.normal(scale=0.1, size=(80, 3))
    rotation, translation = random_rigid(rng, 10)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(10, 80, 3))
    frames[:, :20] += rng.normal(scale=0.05, size=(10, 20, 3))  # 25 % gross outliers
    plain = rotation_error_degrees(baselines.fit_all_points(reference, frames).rotation, rotation)
    robust = rotation_error_degrees(fit_registered(name, reference, frames, rng).rotation, rotation)
    assert np.median(robust) * 10 < np.median(plain)


def test_same_seed_same_ransac_and_lts(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=4)
    for fit in (baselines.fit_ransac, baselines.fit_lts):
        a = fit(reference, frames, rng=np.random.default_rng(5))
        b = fit(reference, frames, rng=np.random.default_rng(5))
        np.testing.assert_array_equal(a.rotation, b.rotation)


def test_oracle_uses_exactly_the_given_points(rng):
    reference, frames, _, _, rigid_truth = paper_like_case(rng, n_frames=3)
    result = baselines.fit_oracle(reference, frames, rigid_truth)
    np.testing.assert_array_equal(result.rigid, np.broadcast_to(rigid_truth, result.rigid.shape))
    assert result.method == "oracle"


def test_point_set_accepts_indices_and_masks(rng):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=2)
    indices = np.array([0, 10, 300, 650])
    mask = np.zeros(reference.shape[0], bool)
    mask[indices] = True
    a = baselines.fit_points(reference, frames, indices)
    b = baselines.fit_points(reference, frames, mask)
    np.testing.assert_array_equal(a.rotation, b.rotation)


@pytest.mark.parametrize(
    "points, message",
    [
        (np.array([0, 1]), "has 2 usable points"),
        (np.array([0.5, 1.0]), "list of point indices or a boolean mask"),
        (np.zeros(7, bool), "point mask of shape"),
        (np.array([0, 1, 999]), r"must lie in \[0, 651\)"),
    ],
)
def test_point_set_errors(rng, points, message):
    reference, frames, _, _, _ = paper_like_case(rng, n_frames=2)
    with pytest.raises(ValueError, match=message):
        baselines.fit_points(reference, frames, points)


def test_unknown_loss_is_named(rng):
    reference = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match="loss='cauchy'"):
        baselines.fit_irls(reference, reference, loss="cauchy")


# The fast pieces of RANSAC and LTS, each against an independent formula.


def _align(reference, frame, weights):
    """Weighted rigid fit ``reference ≈ frame @ R.T + t`` by scipy's ``Rotation.align_vectors``."""
    target_centre = np.average(reference, axis=0, weights=weights)
    source_centre = np.average(frame, axis=0, weights=weights)
    rotation, _ = Rotation.align_vectors(reference - target_centre, frame - source_centre, weights=weights)
    matrix = rotation.as_matrix()
    return matrix, target_centre - matrix @ source_centre


def test_subset_fits_equal_scipy_align_vectors(rng):
    reference = rng.normal(scale=0.1, size=(12, 3))
    rotation, translation = random_rigid(rng, 3)
    frames = move(reference, rotation, translation) + rng.normal(scale=0.01, size=(3, 12, 3))
    subsets = np.stack([rng.permutation(12)[:3] for _ in range(3 * 5)]).reshape(3, 5, 3)
    weights = rng.uniform(0, 1, (3, 5, 12)) * (rng.random((3, 5, 12)) < 0.7)
    weights[..., :3] += 0.5  # at least three points in every set
    triples_r, triples_t = baselines._kabsch_triples(reference, frames, subsets)
    sets_r, sets_t = baselines._kabsch_sets(reference, frames, weights)
    for f in range(3):
        for s in range(5):
            chosen = np.zeros(12)
            chosen[subsets[f, s]] = 1.0
            expected_r, expected_t = _align(reference, frames[f], chosen)
            np.testing.assert_allclose(triples_r[f, s], expected_r, atol=1e-10)
            np.testing.assert_allclose(triples_t[f, s], expected_t, atol=1e-10)
            expected_r, expected_t = _align(reference, frames[f], weights[f, s])
            np.testing.assert_allclose(sets_r[f, s], expected_r, atol=1e-10)
            np.testing.assert_allclose(sets_t[f, s], expected_t, atol=1e-10)


def test_set_residuals_are_the_distances_after_each_fit(rng):
    reference = rng.normal(size=(7, 3))
    frames = rng.normal(size=(2, 7, 3))
    rotation = Rotation.random(2 * 4, random_state=1).as_matrix().reshape(2, 4, 3, 3)
    translation = rng.normal(size=(2, 4, 3))
    out = baselines._set_residuals(
        np.ascontiguousarray(reference.T),
        np.ascontiguousarray(frames.transpose(0, 2, 1)),
        rotation,
        translation,
    )
    for f in range(2):
        for s in range(4):
            mapped = frames[f] @ rotation[f, s].T + translation[f, s]
            np.testing.assert_allclose(out[f, s], np.linalg.norm(mapped - reference, axis=1), rtol=1e-13)


def test_row_medians_equal_numpy_median_of_the_finite_values(rng):
    values = rng.random((4, 3, 9))
    counts = np.array([9, 8, 5, 1])  # odd and even counts
    for f, count in enumerate(counts):
        values[f, :, count:] = np.inf  # missing points sort last
        values[f] = rng.permuted(values[f], axis=1)
    out = baselines._row_medians(values, counts)
    for f in range(4):
        for s in range(3):
            row = values[f, s]
            assert out[f, s] == np.median(row[np.isfinite(row)])


def test_smallest_selection_equals_a_stable_sort(rng):
    # Few distinct values, so ties are common; brute force: the first h of a stable sort.
    residuals = rng.integers(0, 4, (5, 6, 7)).astype(float)
    residuals[0, 0, 3:] = np.inf
    h = np.array([1, 3, 4, 7, 2])
    chosen = baselines._smallest(residuals, h)
    for f in range(5):
        for s in range(6):
            expected = np.zeros(7, bool)
            expected[np.argsort(residuals[f, s], kind="stable")[: h[f]]] = True
            np.testing.assert_array_equal(chosen[f, s], expected)


def _outlier_case(rng, noise):
    reference = rng.normal(scale=0.1, size=(60, 3))
    rotation, translation = random_rigid(rng, 5)
    frames = move(reference, rotation, translation) + rng.normal(scale=noise, size=(5, 60, 3))
    outliers = np.zeros(60, bool)
    outliers[rng.choice(60, 15, replace=False)] = True
    frames[:, outliers] += rng.choice([-1, 1], (5, 15, 3)) * rng.uniform(0.03, 0.06, (5, 15, 3))
    return reference, frames, rotation, outliers


def test_ransac_keeps_exactly_the_points_that_move_rigidly(rng):
    reference, frames, rotation, outliers = _outlier_case(rng, noise=0.0)
    result = baselines.fit_ransac(reference, frames, rng=np.random.default_rng(3), n_trials=50)
    np.testing.assert_array_equal(result.rigid, np.broadcast_to(~outliers, result.rigid.shape))
    np.testing.assert_allclose(result.rotation, rotation.transpose(0, 2, 1), atol=1e-9)


def test_ransac_with_a_threshold_is_least_squares_on_the_points_within_it(rng):
    reference, frames, _, outliers = _outlier_case(rng, noise=1e-4)
    result = baselines.fit_ransac(
        reference, frames, rng=np.random.default_rng(3), n_trials=50, threshold=2e-3
    )
    np.testing.assert_array_equal(result.rigid, np.broadcast_to(~outliers, result.rigid.shape))
    for f in range(frames.shape[0]):
        expected_r, expected_t = _align(reference, frames[f], (~outliers).astype(float))
        np.testing.assert_allclose(result.rotation[f], expected_r, atol=1e-10)
        np.testing.assert_allclose(result.translation[f], expected_t, atol=1e-10)


def test_lts_keeps_h_rigid_points_and_recovers_the_motion(rng):
    reference, frames, rotation, outliers = _outlier_case(rng, noise=0.0)
    result = baselines.fit_lts(reference, frames, rng=np.random.default_rng(3), keep=0.5, n_starts=5)
    np.testing.assert_array_equal(result.rigid.sum(axis=1), 30)  # h = ceil(0.5 · 60)
    assert not (result.rigid & outliers).any()
    np.testing.assert_allclose(result.rotation, rotation.transpose(0, 2, 1), atol=1e-9)
