"""The weighted rigid solvers: exact recovery and agreement of the two solvers."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from wcme import rigid

from conftest import move, random_rigid


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_points=st.integers(3, 60))
def test_kabsch_recovers_any_rotation_from_noise_free_points(seed, n_points):
    rng = np.random.default_rng(seed)
    reference = rng.normal(size=(n_points, 3))
    rotation = Rotation.random(4, random_state=seed).as_matrix()
    translation = rng.normal(size=(4, 3))
    frames = move(reference, rotation, translation)
    weights = rng.uniform(0.1, 1.0, size=(4, n_points))
    found_rotation, found_translation = rigid.kabsch(reference, frames, weights)
    # compensation is the inverse of the applied motion
    np.testing.assert_allclose(found_rotation, rotation.transpose(0, 2, 1), atol=1e-9)
    np.testing.assert_allclose(
        rigid.apply(found_rotation, found_translation, frames),
        np.broadcast_to(reference, frames.shape),
        atol=1e-9,
    )
    assert np.allclose(np.linalg.det(found_rotation), 1.0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_linearised_recovers_rotations_up_to_10_degrees(seed):
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.1, size=(30, 3))
    rotation, translation = random_rigid(rng, 5, max_degrees=10.0)
    frames = move(reference, rotation, translation)
    weights = np.ones((5, 30))
    found, _ = rigid.linearised(reference, frames, weights, gauss_newton_iterations=4)
    np.testing.assert_allclose(found, rotation.transpose(0, 2, 1), atol=1e-12)


def test_two_gauss_newton_passes_are_close_and_more_passes_converge(rng):
    reference = rng.normal(scale=0.1, size=(200, 3))
    rotation, translation = random_rigid(rng, 50, max_degrees=10.0)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-3, size=(50, 200, 3))
    weights = rng.uniform(0, 1, size=(50, 200))
    closed, _ = rigid.kabsch(reference, frames, weights)
    gaps = []
    for passes in (1, 2, 4):
        found, _ = rigid.linearised(reference, frames, weights, gauss_newton_iterations=passes)
        gaps.append(np.degrees(Rotation.from_matrix(found @ closed.transpose(0, 2, 1)).magnitude()).max())
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[1] < 1e-3  # degrees, after the paper's two passes
    assert gaps[2] < 1e-9


def test_kabsch_never_returns_a_reflection(rng):
    # A planar point set mirrored: the best proper rotation, not the reflection.
    reference = np.column_stack([rng.normal(size=(20, 2)), np.zeros(20)])
    mirrored = reference * np.array([1, 1, -1]) + rng.normal(scale=0.01, size=(20, 3))
    found, _ = rigid.kabsch(reference, mirrored[None], np.ones((1, 20)))
    assert np.linalg.det(found[0]) == pytest.approx(1.0)


def test_unknown_solver_is_named():
    with pytest.raises(ValueError, match="solver='svd'"):
        rigid.fit(np.zeros((3, 3)), np.zeros((1, 3, 3)), np.ones((1, 3)), solver="svd")


def test_spread_ratio_flags_collinear_points():
    line = np.column_stack([np.arange(5.0), 2 * np.arange(5.0), np.zeros(5)])
    plane = np.column_stack([np.arange(5.0), np.arange(5.0) ** 2, np.zeros(5)])
    ratio = rigid.spread_ratio(np.stack([line, plane]), np.ones((2, 5)))
    assert ratio[0] < 1e-12 and ratio[1] > 0.01
