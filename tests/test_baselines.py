"""The baselines: clean-data recovery, robustness where it is expected, and their errors."""
import numpy as np
import pytest

from wcme import baselines
from conftest import move, paper_like_case, random_rigid, rotation_error_degrees

METHODS = {
    "all_points": lambda r, f, rng: baselines.fit_all_points(r, f),
    "predefined": lambda r, f, rng: baselines.fit_points(r, f, np.arange(0, r.shape[0], 3)),
    "oracle": lambda r, f, rng: baselines.fit_oracle(r, f, np.ones(r.shape[0], bool)),
    "irls_huber": lambda r, f, rng: baselines.fit_irls(r, f, loss="huber"),
    "irls_tukey": lambda r, f, rng: baselines.fit_irls(r, f, loss="tukey"),
    "ransac": lambda r, f, rng: baselines.fit_ransac(r, f, rng=rng, n_trials=30),
    "lts": lambda r, f, rng: baselines.fit_lts(r, f, rng=rng, n_starts=3),
}


@pytest.mark.parametrize("name", METHODS)
def test_every_baseline_recovers_a_clean_rigid_motion(rng, name):
    reference = rng.normal(scale=0.1, size=(50, 3))
    rotation, translation = random_rigid(rng, 8)
    frames = move(reference, rotation, translation)
    result = METHODS[name](reference, frames, rng)
    np.testing.assert_allclose(result.rotation, rotation.transpose(0, 2, 1), atol=1e-9)
    np.testing.assert_allclose(result.compensate(frames), np.broadcast_to(reference, frames.shape),
                               atol=1e-9)


@pytest.mark.parametrize("name", ["irls_tukey", "ransac", "lts"])
def test_robust_baselines_beat_all_points_under_gross_outliers(rng, name):
    reference = rng.normal(scale=0.1, size=(80, 3))
    rotation, translation = random_rigid(rng, 10)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(10, 80, 3))
    frames[:, :20] += rng.normal(scale=0.05, size=(10, 20, 3))  # 25 % gross outliers
    plain = rotation_error_degrees(baselines.fit_all_points(reference, frames).rotation, rotation)
    robust = rotation_error_degrees(METHODS[name](reference, frames, rng).rotation, rotation)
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
