"""acceleration="anderson": the same weight loop and stopping rule, fewer weighted fits.

Counts of weighted fits, not timings (the speed is measured in benchmarks/speed.py).
"""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_estimator import UNSCREENED, collapsing_case

import wcme
from wcme import reference as plain_loop
from wcme import synthetic

pytest.importorskip(
    "numba",
    reason="acceleration='anderson' runs in the numba backend; install numba (environment.txt) to test it",
)


@pytest.fixture(scope="module")
def default_sequence():
    """The synthetic test as wcme.synthetic makes it by default (400 frames, 651 vertices)."""
    return synthetic.make_sequence(np.random.default_rng(0))


def _angle_degrees(first, second):
    return np.degrees(Rotation.from_matrix(first.rotation @ second.rotation.transpose(0, 2, 1)).magnitude())


def test_tight_tolerance_same_rigid_sets_and_rotations_with_half_the_fits(default_sequence):
    """At tol=1e-12 both loops get close to the fixed point: same sets, rotations within 1e-7°,
    and the accelerated loop needs at most half the weighted fits of the plain one."""
    seq = default_sequence
    plain = plain_loop.estimate(seq.reference, seq.frames, tol=1e-12)
    fast = wcme.estimate(seq.reference, seq.frames, tol=1e-12, acceleration="anderson")
    np.testing.assert_array_equal(fast.rigid, plain.rigid)
    np.testing.assert_array_equal(fast.status, plain.status)
    assert _angle_degrees(fast, plain).max() < 1e-7
    assert 2 * fast.iterations.sum() <= plain.iterations.sum()
    assert fast.converged.all()


def test_default_tolerance_same_rigid_sets_fewer_fits(default_sequence):
    """At the default tolerance the rigid sets are the same, the poses differ by what the
    tolerance leaves open (each loop stops within about 1e-6° of the fixed point), and the
    accelerated loop needs at least 1.75 times fewer weighted fits (measured: 1.81)."""
    seq = default_sequence
    plain = plain_loop.estimate(seq.reference, seq.frames)
    fast = wcme.estimate(seq.reference, seq.frames, acceleration="anderson")
    exact = wcme.estimate(seq.reference, seq.frames, tol=1e-14, max_iterations=100_000)
    np.testing.assert_array_equal(fast.rigid, plain.rigid)
    np.testing.assert_array_equal(exact.rigid, plain.rigid)
    assert _angle_degrees(fast, plain).max() < 1e-5
    # the accelerated loop is no farther from the fixed point than the plain one's bound
    assert _angle_degrees(fast, exact).max() <= 2 * _angle_degrees(plain, exact).max()
    assert 1.75 * fast.iterations.sum() <= plain.iterations.sum()


def test_the_plain_option_is_the_plain_loop(default_sequence):
    seq = default_sequence
    frames = seq.frames[:60]
    plain = plain_loop.estimate(seq.reference, frames)
    for backend in ("numba", "numpy"):
        result = wcme.estimate(seq.reference, frames, acceleration="none", backend=backend)
        np.testing.assert_array_equal(result.iterations, plain.iterations)
        np.testing.assert_array_equal(result.rigid, plain.rigid)
        np.testing.assert_allclose(result.rotation, plain.rotation, atol=1e-13)


def test_floor_and_statuses_as_the_plain_loop():
    """A frame whose rigid set halves at every step ends at the floor in both loops, on the
    same set (every step there changes the set, so no extrapolated pose is ever taken)."""
    reference, frame = collapsing_case()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = wcme.estimate(reference, frame, **UNSCREENED)
        fast = wcme.estimate(reference, frame, acceleration="anderson", **UNSCREENED)
    assert plain.floor_hit[0] and fast.floor_hit[0]
    np.testing.assert_array_equal(fast.rigid, plain.rigid)
    np.testing.assert_array_equal(fast.iterations, plain.iterations)
    np.testing.assert_array_equal(fast.status, plain.status)


def test_noise_free_frames_exact(rng):
    from conftest import move, random_rigid

    reference = rng.normal(scale=0.1, size=(50, 3))
    rotation, translation = random_rigid(rng, 10)
    result = wcme.estimate(reference, move(reference, rotation, translation), acceleration="anderson")
    np.testing.assert_allclose(result.rotation, rotation.transpose(0, 2, 1), atol=1e-12)


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(acceleration="fast"), "acceleration='fast' is not known"),
        (dict(acceleration="anderson", anderson_depth=0), "anderson_depth=0 must be"),
        (dict(acceleration="anderson", anderson_depth=2.5), "anderson_depth=2.5 must be"),
        (dict(acceleration="anderson", backend="numpy"), "numba backend only"),
        (dict(acceleration="anderson", solver="linearised"), "numba backend only"),
    ],
)
def test_bad_options_are_named(rng, options, message):
    reference = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match=message):
        wcme.estimate(reference, reference[None], **options)
