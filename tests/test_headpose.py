"""Head-pose comparison helpers: angles between estimates, jitter, the loop without a floor."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import wcme
from wcme import headpose
from wcme.baselines import fit_all_points, fit_points

from conftest import move, random_rigid


def test_rotation_angle_between_known_rotations():
    angles = np.radians([0, 10, 90, 180])
    first = Rotation.from_rotvec(angles[:, None] * [0.0, 0.0, 1.0]).as_matrix()
    second = np.broadcast_to(np.eye(3), first.shape)
    np.testing.assert_allclose(headpose.rotation_angle_between(first, second), [0, 10, 90, 180], atol=1e-9)
    with pytest.raises(ValueError, match="same frames"):
        headpose.rotation_angle_between(first, second[:2])


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_rotation_angle_is_symmetric_and_invariant_to_a_common_rotation(seed):
    rng = np.random.default_rng(seed)
    a = Rotation.random(5, random_state=rng.integers(2**31)).as_matrix()
    b = Rotation.random(5, random_state=rng.integers(2**31)).as_matrix()
    common = Rotation.random(random_state=rng.integers(2**31)).as_matrix()
    forward = headpose.rotation_angle_between(a, b)
    np.testing.assert_allclose(forward, headpose.rotation_angle_between(b, a), atol=1e-8)
    np.testing.assert_allclose(forward, headpose.rotation_angle_between(a @ common, b @ common), atol=1e-6)


def test_high_frequency_rms_of_sinusoids():
    rate = 60.0
    t = np.arange(600) / rate  # 10 s, an integer number of periods of both tones
    slow = 2.0 * np.sin(2 * np.pi * 0.5 * t)
    fast = 0.1 * np.sin(2 * np.pi * 12.0 * t)
    tracks = np.column_stack([slow, slow + fast, 3.0 + fast])
    rms = headpose.high_frequency_rms(tracks, rate, cutoff_hz=5.0)
    np.testing.assert_allclose(rms, [0.0, 0.1 / np.sqrt(2), 0.1 / np.sqrt(2)], atol=2e-3)
    # A straight drift is not jitter.
    assert headpose.high_frequency_rms(5 * t, rate, cutoff_hz=5.0) < 1e-9
    # White noise: about the share of its power above the cutoff (here half the band).
    noise = np.random.default_rng(0).normal(size=20000)
    assert headpose.high_frequency_rms(noise, rate, cutoff_hz=15.0) == pytest.approx(np.sqrt(0.5), rel=0.05)
    with pytest.raises(ValueError, match="Nyquist"):
        headpose.high_frequency_rms(slow, rate, cutoff_hz=30.0)
    with pytest.raises(ValueError, match="NaN"):
        headpose.high_frequency_rms(np.r_[slow[:-1], np.nan], rate)


def test_pose_angles_are_the_applied_motion(rng):
    reference = rng.uniform(-0.1, 0.1, (20, 3))
    rotation, translation = random_rigid(rng, 10)
    result = fit_all_points(reference, move(reference, rotation, translation))
    np.testing.assert_allclose(
        headpose.pose_angles(result), Rotation.from_matrix(rotation).as_euler("xyz", degrees=True), atol=1e-8
    )


def test_loop_without_floor_matches_wcme_when_the_floor_is_not_reached(rng):
    reference = rng.uniform(-0.1, 0.1, (30, 3))
    rotation, translation = random_rigid(rng, 8)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(8, 30, 3))
    frames[:, :6] += 0.02  # six markers deform
    guarded = wcme.estimate(reference, frames, min_rigid=3, max_iterations=1000)
    unguarded = headpose.estimate_without_floor(reference, frames)
    assert not guarded.floor_hit.any()
    np.testing.assert_allclose(unguarded.rotation, guarded.rotation, atol=1e-12)
    np.testing.assert_array_equal(unguarded.rigid, guarded.rigid)
    assert unguarded.options["min_rigid"] == 0


def test_loop_without_floor_can_shrink_below_three_points():
    # Points whose residuals keep splitting: the rigid set runs down without a floor.
    rng = np.random.default_rng(3)
    reference = rng.uniform(-0.1, 0.1, (12, 3))
    frames = reference[None] + rng.standard_exponential(size=(40, 12, 1)) ** 3 * rng.normal(
        scale=0.01, size=(40, 12, 3)
    )
    unguarded = headpose.estimate_without_floor(reference, frames)
    guarded = wcme.estimate(reference, frames, min_rigid=3, max_iterations=1000)
    assert unguarded.n_rigid.min() < 3
    assert guarded.n_rigid[~guarded.failed].min() >= 3
    # both backends run the same unguarded loop (on sets of one or two points the rotation is
    # not determined and may wander at round-off level without settling: compared elsewhere)
    with pytest.warns(wcme.ConvergenceWarning):
        numpy_backend = wcme.estimate(reference, frames, backend="numpy", **wcme.estimator.NO_FLOOR)
    np.testing.assert_array_equal(numpy_backend.rigid, unguarded.rigid)
    np.testing.assert_array_equal(numpy_backend.floor_hit, unguarded.floor_hit)
    determined = unguarded.n_rigid >= 3
    np.testing.assert_array_equal(numpy_backend.iterations[determined], unguarded.iterations[determined])
    # a frame stops at the floor only when no point would stay rigid: it keeps at least one
    assert unguarded.n_rigid.min() >= 1
    settled = unguarded.converged & ~unguarded.floor_hit
    assert settled.any()


def test_compare_clips_stacks_compare_methods_per_clip():
    rng = np.random.default_rng(3)
    reference = rng.normal(scale=0.05, size=(12, 3))
    frames = reference + rng.normal(scale=1e-4, size=(80, 12, 3))
    fits = {
        "all_points": fit_all_points(reference, frames),
        "predefined": fit_points(reference, frames, np.arange(6)),
    }
    table = headpose.compare_clips({"a": fits, "b": fits}, {"a": 60.0, "b": 30.0}, against="predefined")
    assert list(table.index.get_level_values("clip").unique()) == ["a", "b"]
    single = headpose.compare_methods(fits, 30.0, against="predefined")
    pd.testing.assert_frame_equal(table.loc["b"], single)
    with pytest.raises(ValueError, match="frame rate"):
        headpose.compare_clips({"a": fits}, {}, against="predefined")
