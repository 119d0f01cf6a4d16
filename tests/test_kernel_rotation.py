"""The compiled kernel's closed-form rotation (Newton's polar iteration) equals the SVD's Kabsch rotation."""

import numpy as np
import pytest

from wcme._numpy_backend import kabsch_rotation

from conftest import cross_covariance

kernel = pytest.importorskip("wcme._kernel", reason="the compiled kernel needs numba (pip install numba)")
rotation_solve = pytest.importorskip(
    "wcme._rotation", reason="the compiled kernel needs numba (pip install numba)"
)


def svd_kabsch(cross):
    """The numpy backend's Kabsch rotation of one cross-covariance (batched SVD with the reflection fix)."""
    return kabsch_rotation(np.asarray(cross)[None])[0]


@pytest.mark.parametrize("scale", [1e-9, 1.0, 1e6])
def test_polar_rotation_equals_the_svd_rotation(rng, scale):
    for _ in range(300):
        singular = np.sort(10.0 ** rng.uniform(-2, 0, 3))[::-1]
        cross = cross_covariance(rng, singular, scale=scale)
        rotation = np.full((3, 3), np.nan)
        assert rotation_solve.polar_rotation(cross, rotation)
        np.testing.assert_allclose(rotation, svd_kabsch(cross), rtol=0, atol=1e-13)
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), rtol=0, atol=1e-14)


@pytest.mark.parametrize(
    "singular, proper",
    [
        ([1.0, 0.5, 0.2], False),  # det H < 0: the reflection fix is needed
        ([1.0, 0.3, 0.0], True),  # planar rigid set: rank 2
        ([1.0, 0.0, 0.0], True),  # collinear: rank 1
        ([1.0, 1e-4, 1e-4], True),  # nearly collinear: below the determinant ratio
        ([0.0, 0.0, 0.0], True),
    ],
)
def test_polar_rotation_hands_hard_cases_to_the_svd(rng, singular, proper):
    cross = cross_covariance(rng, singular, proper=proper)
    rotation = np.full((3, 3), 7.0)
    assert not rotation_solve.polar_rotation(cross, rotation)
    assert (rotation == 7.0).all()  # untouched
    moments = np.zeros(16)
    moments[0] = 1.0
    moments[7:] = cross.ravel()  # centroids 0: the cross-covariance is Σ w x yᵀ
    translation = np.empty(3)
    kernel._solve(moments, rotation, translation)
    # where H is rank-deficient the best rotation is not unique: compare the fit's objective,
    # trace(R H) (the weighted least squares cost is a constant minus twice it), and properness
    np.testing.assert_allclose(np.trace(rotation @ cross), np.trace(svd_kabsch(cross) @ cross), atol=1e-12)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rotation), 1.0, atol=1e-12)


def test_solve_fits_a_rigid_motion_exactly(rng):
    source = rng.normal(size=(3, 40))
    angle = 0.3
    true = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    shift = np.array([0.1, -0.2, 0.05])
    target = true @ source + shift[:, None]
    weights = rng.uniform(0.1, 1.0, 40)
    moments = np.empty(16)
    kernel._moments(weights, source, target, moments)
    rotation, translation = np.empty((3, 3)), np.empty(3)
    kernel._solve(moments, rotation, translation)
    np.testing.assert_allclose(rotation, true, rtol=0, atol=1e-13)
    np.testing.assert_allclose(translation, shift, rtol=0, atol=1e-13)
