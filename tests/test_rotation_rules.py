"""The rules of the compiled rotation solve (wcme._rotation), each pinned by a test: the SVD
path's reflection fix, the polar iteration's step cap, and its scaling, which makes the number
of Newton steps independent of the units of the cross-covariance."""

import numpy as np
import pytest

from wcme._numpy_backend import kabsch_rotation

from conftest import cross_covariance

rotation_solve = pytest.importorskip(
    "wcme._rotation", reason="the compiled rotation solve needs numba (pip install numba)"
)


def _python(function):
    """The function as Python (a numba dispatcher's py_func): it reads the module's constants when called."""
    return getattr(function, "py_func", function)


@pytest.mark.parametrize("proper", [True, False])
def test_svd_rotation_is_the_proper_rotation_of_the_kabsch_fit(rng, proper):
    # with det H < 0 the SVD's V Uᵀ is a reflection: the fix flips the last singular direction
    for _ in range(100):
        cross = cross_covariance(rng, np.sort(rng.uniform(0.01, 1.0, 3))[::-1], proper=proper)
        rotation = np.full((3, 3), np.nan)
        rotation_solve.svd_rotation(cross, rotation)
        np.testing.assert_allclose(np.linalg.det(rotation), 1.0, atol=1e-12)
        np.testing.assert_allclose(rotation, kabsch_rotation(cross[None])[0], rtol=0, atol=1e-12)


def test_polar_rotation_gives_up_after_its_step_cap(rng, monkeypatch):
    cross = cross_covariance(rng, [1.0, 0.5, 0.2])
    rotation = np.full((3, 3), 7.0)
    monkeypatch.setattr(rotation_solve, "POLAR_MAX_STEPS", 1)  # one Newton step never settles
    assert not _python(rotation_solve.polar_rotation)(cross, rotation)
    assert (rotation == 7.0).all()  # untouched: the SVD decides


@pytest.mark.parametrize("scale", [1e-12, 1e-6, 1.0, 1e6, 1e12])
def test_scaled_polar_iteration_settles_in_few_steps_whatever_the_units(rng, monkeypatch, scale):
    # Frobenius-scaled Newton needs at most about 9 steps for conditions up to 1e5 (Higham,
    # Functions of Matrices, sec. 8.9); unscaled Newton needs about log2(scale) steps more
    monkeypatch.setattr(rotation_solve, "POLAR_MAX_STEPS", 10)
    polar = _python(rotation_solve.polar_rotation)
    for _ in range(50):
        singular = [1.0, 10.0 ** rng.uniform(-2.5, 0), 10.0 ** rng.uniform(-2.5, 0)]
        cross = cross_covariance(rng, singular, scale=scale)
        rotation = np.full((3, 3), np.nan)
        assert polar(cross, rotation)
        np.testing.assert_allclose(rotation, kabsch_rotation(cross[None])[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("scale", [1e-3, 1e3])
def test_frobenius_scaling_maps_a_scaled_rotation_to_it_in_one_step(rng, monkeypatch, scale):
    # for X = s Q (Q a rotation) γ = (‖X⁻¹‖ / ‖X‖)^½ = 1 / s, so (γ X + X⁻ᵀ / γ) / 2 = Q: one step
    # reaches the polar factor and the next, of size zero, stops the iteration
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    monkeypatch.setattr(rotation_solve, "POLAR_MAX_STEPS", 2)
    rotation = np.full((3, 3), np.nan)
    assert _python(rotation_solve.polar_rotation)(scale * q.T, rotation)
    np.testing.assert_allclose(rotation, q, rtol=0, atol=1e-14)
