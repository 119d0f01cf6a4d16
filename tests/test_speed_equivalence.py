"""The fast, vectorised wcme.estimate equals the frame-by-frame reference loop, whatever the chunks."""
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import wcme
from wcme import reference
from wcme.synthetic import make_sequence
from conftest import move, paper_like_case, random_rigid
from test_estimator import collapsing_case

FIELDS = ("weights", "rigid", "iterations", "converged", "floor_hit", "missing")


def assert_same_estimate(fast, loop, atol=1e-9):
    """Rotation and translation within ``atol``, the same rigid sets and iteration counts."""
    np.testing.assert_allclose(fast.rotation, loop.rotation, rtol=0, atol=atol)
    np.testing.assert_allclose(fast.translation, loop.translation, rtol=0, atol=atol)
    np.testing.assert_array_equal(fast.rigid, loop.rigid)
    np.testing.assert_array_equal(fast.iterations, loop.iterations)
    np.testing.assert_array_equal(fast.converged, loop.converged)
    np.testing.assert_array_equal(fast.floor_hit, loop.floor_hit)
    np.testing.assert_array_equal(fast.missing, loop.missing)
    np.testing.assert_allclose(fast.weights, loop.weights, rtol=0, atol=1e-6)
    np.testing.assert_allclose(fast.residuals, loop.residuals, rtol=0, atol=1e-9)


def assert_identical(a, b):
    for name in ("rotation", "translation", "residuals") + FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("solver", ["kabsch", "linearised"])
def test_fast_path_equals_the_reference_loop_on_the_synthetic_sequence(solver):
    sequence = make_sequence(np.random.default_rng(1), n_frames=60, rest_frames=10,
                             deform_frames=20)
    fast = wcme.estimate(sequence.reference, sequence.frames, solver=solver)
    loop = reference.estimate(sequence.reference, sequence.frames, solver=solver)
    assert_same_estimate(fast, loop)
    assert fast.iterations.max() > 5 and (fast.n_rigid < 651).any()


def test_fast_path_equals_the_reference_loop_with_missing_points(rng):
    ref, frames, _, _, _ = paper_like_case(rng, n_frames=12)
    frames = frames.copy()
    frames[2, rng.choice(651, 100, replace=False)] = np.nan
    frames[5, :30] = np.inf
    ref = ref.copy()
    ref[7] = np.nan
    assert_same_estimate(wcme.estimate(ref, frames), reference.estimate(ref, frames))


@pytest.mark.parametrize("min_rigid", [3, 12, 0.5])
def test_fast_path_equals_the_reference_loop_at_the_floor(min_rigid):
    ref, frame = collapsing_case()
    frames = np.stack([frame, ref, frame + 1e-5])
    fast = wcme.estimate(ref, frames, min_rigid=min_rigid)
    loop = reference.estimate(ref, frames, min_rigid=min_rigid)
    assert_same_estimate(fast, loop)


def test_fast_path_equals_the_reference_loop_at_the_iteration_cap():
    ref, frame = collapsing_case()
    with pytest.warns(wcme.ConvergenceWarning):
        fast = wcme.estimate(ref, frame, max_iterations=2, min_rigid=3)
    with pytest.warns(wcme.ConvergenceWarning):
        loop = reference.estimate(ref, frame, max_iterations=2, min_rigid=3)
    assert_same_estimate(fast, loop)
    assert not fast.converged[0]


@pytest.mark.parametrize("power", [1.0, 4.0])
def test_fast_path_equals_the_reference_loop_for_other_powers(rng, power):
    ref, frames, _, _, _ = paper_like_case(rng, n_frames=6)
    assert_same_estimate(wcme.estimate(ref, frames, power=power),
                         reference.estimate(ref, frames, power=power))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), noise=st.sampled_from([0.0, 1e-4, 1e-3]),
       n_points=st.integers(8, 80))
def test_fast_path_equals_the_reference_loop_on_random_problems(seed, noise, n_points):
    rng = np.random.default_rng(seed)
    ref = rng.normal(scale=0.1, size=(n_points, 3))
    rotation, translation = random_rigid(rng, 5)
    frames = move(ref, rotation, translation) + rng.normal(scale=noise, size=(5, n_points, 3))
    frames[:, : n_points // 4] += 0.01 * rng.normal(size=(5, n_points // 4, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.ConvergenceWarning)
        fast = wcme.estimate(ref, frames, min_rigid=3)
        loop = reference.estimate(ref, frames, min_rigid=3)
    assert_same_estimate(fast, loop)


@pytest.mark.parametrize("solver", ["kabsch", "linearised"])
def test_chunked_and_unchunked_results_are_identical(solver):
    sequence = make_sequence(np.random.default_rng(2), n_frames=70, rest_frames=10,
                             deform_frames=15)
    frames = sequence.frames.copy()
    frames[3, :50] = np.nan
    whole = wcme.estimate(sequence.reference, frames, solver=solver, chunk_size=1000)
    for chunk_size in (1, 7, 32):
        chunked = wcme.estimate(sequence.reference, frames, solver=solver, chunk_size=chunk_size)
        assert_identical(chunked, whole)


def test_threads_give_identical_results():
    sequence = make_sequence(np.random.default_rng(4), n_frames=90, rest_frames=10,
                             deform_frames=20)
    one = wcme.estimate(sequence.reference, sequence.frames, chunk_size=16, workers=1)
    for workers in (2, 3):
        assert_identical(wcme.estimate(sequence.reference, sequence.frames, chunk_size=16,
                                       workers=workers), one)


def test_progress_callback_counts_every_frame(rng):
    ref, frames, _, _, _ = paper_like_case(rng, n_frames=9)
    calls = []
    wcme.estimate(ref, frames, chunk_size=4, progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (9, 9)
    assert all(total == 9 for _, total in calls)
    assert [done for done, _ in calls] == sorted(done for done, _ in calls)


@pytest.mark.parametrize("option", ["chunk_size", "workers"])
@pytest.mark.parametrize("value", [0, -3, 2.5, True])
def test_bad_chunk_size_or_workers_is_named(rng, option, value):
    ref = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match=option):
        wcme.estimate(ref, ref + 0.01, **{option: value})


def test_errors_name_the_first_bad_frame_across_chunks(rng):
    ref = rng.normal(size=(6, 3))
    frames = np.stack([ref] * 10)
    frames[6, :4] = np.nan
    frames[8, :5] = np.nan
    with pytest.raises(ValueError, match=r"frame 6 has only 2 usable points.*\(2 frames"):
        wcme.estimate(ref, frames, chunk_size=3)


@pytest.mark.parametrize("power", [1.0, 2.0, 4.0, 8.0])
def test_the_weight_rule_is_cos_to_the_power_p(rng, power):
    residuals = np.abs(rng.normal(scale=1e-3, size=(5, 40)))
    rigid = rng.random((5, 40)) > 0.2
    weights, new_rigid = wcme.wcme_weights(residuals, rigid, power=power, resolution=1e-15)
    mean = np.where(rigid, residuals, 0).sum(axis=1) / rigid.sum(axis=1)
    x = residuals / (4 * mean[:, None])
    expected_rigid = rigid & (x < 0.5)
    np.testing.assert_array_equal(new_rigid, expected_rigid)
    expected = np.where(expected_rigid, np.cos(np.pi * np.minimum(x, 0.5)) ** power, 0.0)
    np.testing.assert_allclose(weights, expected, rtol=1e-13, atol=1e-15)
    assert (weights[~expected_rigid] == 0).all()
    # the fast path's version of the rule (cos² as 1 / (1 + tan²)) agrees
    for frame in range(5):
        fast_weights, fast_rigid = reference.weight_rule(residuals[frame], rigid[frame], power,
                                                          1e-15)
        np.testing.assert_array_equal(fast_rigid, new_rigid[frame])
        np.testing.assert_allclose(fast_weights, weights[frame], rtol=1e-13, atol=1e-15)


def test_a_step_that_drops_a_point_is_never_the_last():
    """Stopping rule: the rigid set must be unchanged, not only the residuals."""
    sequence = make_sequence(np.random.default_rng(3), n_frames=40)
    result = wcme.estimate(sequence.reference, sequence.frames)
    # Re-weighting the final residuals keeps the final rigid set (it has settled).
    _, again = wcme.wcme_weights(np.nan_to_num(result.residuals), result.rigid,
                                 resolution=64 * np.finfo(float).eps * 0.2)
    settled = result.converged & ~result.floor_hit
    np.testing.assert_array_equal(again[settled], result.rigid[settled])


@pytest.mark.parametrize("name", ["fit_ransac", "fit_lts"])
def test_fast_ransac_and_lts_equal_their_first_versions(rng, name):
    from wcme import baselines

    ref, frames, _, _, _ = paper_like_case(rng, n_frames=6)
    frames = frames.copy()
    frames[1, :40] = np.nan
    options = dict(n_trials=40) if name == "fit_ransac" else dict(n_starts=4)
    fast = getattr(baselines, name)(ref, frames, rng=np.random.default_rng(7), **options)
    first = getattr(reference, name)(ref, frames, rng=np.random.default_rng(7), **options)
    np.testing.assert_array_equal(fast.weights, first.weights)
    np.testing.assert_array_equal(fast.iterations, first.iterations)
    np.testing.assert_allclose(fast.rotation, first.rotation, rtol=0, atol=1e-12)


def test_witness_triangles_prove_sets_are_not_collinear(rng):
    from wcme import rigid
    from wcme.estimator import _witness_triangles

    points = rng.normal(size=(200, 3)) * np.array([0.1, 0.15, 0.02])
    triangles = _witness_triangles(points, np.ones(200, bool))
    assert len(triangles) >= 8
    for triangle in triangles:
        keep = np.zeros(200, bool)
        keep[triangle] = True
        keep[rng.choice(200, 20)] = True  # any set holding the triangle
        assert rigid.spread_ratio(points, keep[None].astype(float))[0] > 1e-4
    line = np.column_stack([np.arange(50.0), 2 * np.arange(50.0), np.zeros(50)])
    assert len(_witness_triangles(line, np.ones(50, bool))) == 0
