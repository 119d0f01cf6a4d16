"""The compiled weight loop's Anderson safeguard, pinned on problems where it matters: a trial
pose whose step does not shrink the change is rejected (back to the last fit), so the
accelerated loop settles in frames where keeping such trials makes it wander."""

import warnings

import numpy as np
import pytest

import wcme

from conftest import move, random_rigid

pytest.importorskip(
    "numba",
    reason="acceleration='anderson' runs in the numba backend; install numba (environment.txt) to test it",
)


def _heavy_tailed_problem(seed):
    """Few points (6-39), rotations up to 30°, Student-t noise: many rigid-set changes."""
    rng = np.random.default_rng(seed)
    n_points = int(rng.integers(6, 40))
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    rotation, translation = random_rigid(rng, 20, max_degrees=30)
    degrees_of_freedom = [1.0, 1.5, 2, 3][seed % 4]
    scale = [0.001, 0.005, 0.02][seed % 3]
    noise = rng.standard_t(degrees_of_freedom, size=(20, n_points, 3)) * scale
    return reference, move(reference, rotation, translation) + noise


#: Problems on which the plain loop settles in every frame within the cap below, and the
#: accelerated loop without its safeguard does not (found by trying the first 300 seeds).
SEEDS = (34, 38, 49, 57, 92)


@pytest.mark.parametrize("seed", SEEDS)
def test_accelerated_loop_settles_where_the_plain_loop_does(seed):
    reference, frames = _heavy_tailed_problem(seed)
    options = dict(tol=1e-12, max_iterations=200)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # wild samples, floor hits: not what is tested here
        plain = wcme.estimate(reference, frames, acceleration="none", **options)
        fast = wcme.estimate(reference, frames, acceleration="anderson", **options)
    assert plain.converged.all()
    assert fast.converged.all()
