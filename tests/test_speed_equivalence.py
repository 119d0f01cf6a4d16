"""The fast, vectorised wcme.estimate equals the frame-by-frame reference loop, whatever the chunks."""

import warnings

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from test_estimator import UNSCREENED, collapsing_case

import wcme
from wcme import reference
from wcme.synthetic import make_sequence

from conftest import move, paper_like_case, random_rigid

FIELDS = ("weights", "rigid", "iterations", "converged", "floor_hit", "missing")

try:
    import numba  # noqa: F401

    BACKENDS = ["numba", "numpy"]
except ImportError:  # the numpy path alone
    BACKENDS = ["numpy"]


def assert_within(name, actual, desired, tolerance, trailing):
    """``actual`` within ``tolerance`` of ``desired`` (a scalar, or one per frame over the
    ``trailing`` axes after the frame), with NaNs in the same places."""
    tolerance = np.asarray(tolerance, float)
    tolerance = tolerance.reshape(tolerance.shape + (1,) * trailing) if tolerance.ndim else tolerance
    np.testing.assert_array_equal(np.isnan(actual), np.isnan(desired), err_msg=f"{name}: NaN places")
    gap = np.nan_to_num(np.abs(actual - desired))
    worst = tuple(int(i) for i in np.unravel_index(np.argmax(gap - tolerance), gap.shape))
    assert (gap <= tolerance).all(), (
        f"{name} {worst}: off by {gap[worst]:.3g}, allowed {np.broadcast_to(tolerance, gap.shape)[worst]:.3g}"
    )


def assert_same_estimate(fast, loop, atol=1e-9, residual_atol=1e-9, length=1.0):
    """Rotation within ``atol``, translation within ``length * atol`` (``length``: how far a
    rotation's change moves the points), residuals within ``residual_atol`` (each tolerance a
    scalar or one per frame; NaNs in the same places), the same rigid sets and iteration counts."""
    assert_within("rotation", fast.rotation, loop.rotation, atol, 2)
    assert_within("translation", fast.translation, loop.translation, length * np.asarray(atol), 1)
    np.testing.assert_array_equal(fast.rigid, loop.rigid)
    np.testing.assert_array_equal(fast.iterations, loop.iterations)
    np.testing.assert_array_equal(fast.converged, loop.converged)
    np.testing.assert_array_equal(fast.floor_hit, loop.floor_hit)
    np.testing.assert_array_equal(fast.missing, loop.missing)
    np.testing.assert_allclose(fast.weights, loop.weights, rtol=0, atol=1e-6)
    assert_within("residuals", fast.residuals, loop.residuals, residual_atol, 1)


def assert_identical(a, b):
    for name in ("rotation", "translation", "residuals") + FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize(
    "solver, backend",
    [("kabsch", b) for b in BACKENDS + ["auto"]] + [("linearised", "numpy"), ("linearised", "auto")],
)
def test_fast_path_equals_the_reference_loop_on_the_synthetic_sequence(solver, backend):
    sequence = make_sequence(np.random.default_rng(1), n_frames=60, rest_frames=10, deform_frames=20)
    fast = wcme.estimate(sequence.reference, sequence.frames, solver=solver, backend=backend)
    loop = reference.estimate(sequence.reference, sequence.frames, solver=solver)
    assert_same_estimate(fast, loop)
    assert fast.iterations.max() > 5 and (fast.n_rigid < 651).any()


@pytest.mark.parametrize("backend", BACKENDS)
def test_fast_path_equals_the_reference_loop_with_missing_points(rng, backend):
    ref, frames, _, _, _ = paper_like_case(rng, n_frames=12)
    frames = frames.copy()
    frames[2, rng.choice(651, 100, replace=False)] = np.nan
    frames[5, :30] = np.inf
    frames[9, 300:] = np.nan  # most of a frame missing
    ref = ref.copy()
    ref[7] = np.nan
    fast = wcme.estimate(ref, frames, backend=backend)
    assert_same_estimate(fast, reference.estimate(ref, frames))
    assert fast.missing[9, 300:].all() and np.isnan(fast.residuals[9, 300:]).all()
    assert (fast.weights[fast.missing] == 0).all() and not fast.rigid[fast.missing].any()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("min_rigid", [3, 12, 0.5])
def test_fast_path_equals_the_reference_loop_at_the_floor(min_rigid, backend):
    ref, frame = collapsing_case()
    frames = np.stack([frame, ref, frame + 1e-5])
    fast = wcme.estimate(ref, frames, min_rigid=min_rigid, backend=backend, **UNSCREENED)
    loop = reference.estimate(ref, frames, min_rigid=min_rigid, **UNSCREENED)
    assert_same_estimate(fast, loop)
    if min_rigid != 3:
        assert fast.floor_hit[[0, 2]].all()


def line_and_outliers_case(rng, exact_line):
    """30 reference points on a line and 4 off it that move: the rigid set shrinks to the line.

    On a coordinate axis the line's spread ratio is exactly 0 (the floor holds
    the last valid set); on a slanted line it is at round-off level (about
    1e-8), where the compiled kernel hands the frame back to the numpy path.
    """
    t = np.linspace(-0.1, 0.1, 30)
    line = np.column_stack([t, 0 * t, 0 * t]) if exact_line else np.column_stack([t, 2 * t, t / 2])
    ref = np.vstack([line, rng.normal(scale=0.05, size=(4, 3))])
    frame = ref.copy()
    frame[30:] += rng.normal(scale=0.02, size=(4, 3))
    return ref, np.stack([frame, ref + 1e-3, frame])


def test_a_rigid_set_shrinking_to_a_line_hits_the_floor_in_every_backend():
    ref, frames = line_and_outliers_case(np.random.default_rng(5), exact_line=True)
    loop = reference.estimate(ref, frames, min_rigid=3)
    assert loop.floor_hit.tolist() == [True, False, True]
    for backend in BACKENDS:
        assert_same_estimate(wcme.estimate(ref, frames, min_rigid=3, backend=backend), loop)


def test_near_collinear_sets_give_the_numpy_result_with_numba():
    pytest.importorskip("numba")
    ref, frames = line_and_outliers_case(np.random.default_rng(5), exact_line=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.ConvergenceWarning)
        compiled = wcme.estimate(ref, frames, min_rigid=3, backend="numba")
        pool = wcme.estimate(ref, frames, min_rigid=3, backend="numpy")
        loop = reference.estimate(ref, frames, min_rigid=3)
    assert_same_estimate(compiled, pool, atol=1e-12)
    # A slanted line is caught as collinear like an axis-aligned one (floor hit).
    assert loop.floor_hit.tolist() == [True, False, True]
    assert_same_estimate(pool, loop)
    for name in ("rotation", "translation", "residuals") + FIELDS:  # frames 0, 2: handed back
        np.testing.assert_array_equal(
            getattr(compiled, name)[[0, 2]], getattr(pool, name)[[0, 2]], err_msg=name
        )


@pytest.mark.parametrize("backend", BACKENDS)
def test_fast_path_equals_the_reference_loop_at_the_iteration_cap(backend):
    ref, frame = collapsing_case()
    with pytest.warns(wcme.ConvergenceWarning):
        fast = wcme.estimate(ref, frame, max_iterations=2, min_rigid=3, backend=backend, **UNSCREENED)
    with pytest.warns(wcme.ConvergenceWarning):
        loop = reference.estimate(ref, frame, max_iterations=2, min_rigid=3, **UNSCREENED)
    assert_same_estimate(fast, loop)
    assert not fast.converged[0]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("power", [1.0, 4.0])
def test_fast_path_equals_the_reference_loop_for_other_powers(rng, power, backend):
    ref, frames, _, _, _ = paper_like_case(rng, n_frames=6)
    assert_same_estimate(
        wcme.estimate(ref, frames, power=power, backend=backend), reference.estimate(ref, frames, power=power)
    )


#: How closely the weights of two runs agree (relative round-off of the weight loop, with margin).
WEIGHT_ROUND_OFF = 1e-11


def rotation_tolerance(points, weights, atol=1e-9):
    """Per frame, how far two correct fits' rotations may differ: ``atol``, or more where the
    weighted point set is nearly collinear. There the rotation about the line is fixed only by
    the small second singular value s₂ of the weighted, centred points (each point scaled by the
    square root of its weight), and round-off of the weights moves it by about that round-off
    over s₂ / s₁."""
    weights = np.asarray(weights, dtype=float)
    centre = (weights[..., None] * points).sum(axis=-2) / weights.sum(axis=-1)[..., None]
    spread = np.sqrt(weights)[..., None] * (points - centre[..., None, :])
    singular = np.linalg.svd(spread, compute_uv=False)
    return np.maximum(atol, WEIGHT_ROUND_OFF / (singular[..., 1] / singular[..., 0]))


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    noise=st.sampled_from([0.0, 1e-4, 1e-3]),
    n_points=st.integers(8, 80),
    backend=st.sampled_from(BACKENDS),
)
@example(seed=131073, noise=1e-4, n_points=8, backend=BACKENDS[0])  # a frame left with 2 weighted points
def test_fast_path_equals_the_reference_loop_on_random_problems(seed, noise, n_points, backend):
    rng = np.random.default_rng(seed)
    ref = rng.normal(scale=0.1, size=(n_points, 3))
    rotation, translation = random_rigid(rng, 5)
    frames = move(ref, rotation, translation) + rng.normal(scale=noise, size=(5, n_points, 3))
    frames[:, : n_points // 4] += 0.01 * rng.normal(size=(5, n_points // 4, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.ConvergenceWarning)
        fast = wcme.estimate(ref, frames, min_rigid=3, backend=backend)
        loop = reference.estimate(ref, frames, min_rigid=3)
    tolerance = rotation_tolerance(ref, loop.weights)  # per frame, in radians
    length = max(1.0, np.linalg.norm(ref, axis=1).max())  # a rotation's change moves points this far
    assert_same_estimate(fast, loop, atol=tolerance, residual_atol=length * tolerance, length=length)


@pytest.mark.parametrize("solver, backend", [("kabsch", b) for b in BACKENDS] + [("linearised", "numpy")])
def test_chunked_and_unchunked_results_are_identical(solver, backend):
    sequence = make_sequence(np.random.default_rng(2), n_frames=70, rest_frames=10, deform_frames=15)
    frames = sequence.frames.copy()
    frames[3, :50] = np.nan
    whole = wcme.estimate(sequence.reference, frames, solver=solver, chunk_size=1000, backend=backend)
    for chunk_size in (1, 7, 32, 100):
        chunked = wcme.estimate(
            sequence.reference, frames, solver=solver, chunk_size=chunk_size, backend=backend
        )
        assert_identical(chunked, whole)


@pytest.mark.parametrize("backend", BACKENDS)
def test_threads_give_identical_results(backend):
    sequence = make_sequence(np.random.default_rng(4), n_frames=90, rest_frames=10, deform_frames=20)
    one = wcme.estimate(sequence.reference, sequence.frames, chunk_size=16, workers=1, backend=backend)
    for workers in (2, 3):
        assert_identical(
            wcme.estimate(
                sequence.reference, sequence.frames, chunk_size=16, workers=workers, backend=backend
            ),
            one,
        )


def test_the_numba_and_numpy_backends_agree_on_a_longer_sequence():
    pytest.importorskip("numba")
    sequence = make_sequence(np.random.default_rng(6), n_frames=300)
    frames = sequence.frames.copy()
    frames[10:20, 100:160] = np.nan
    compiled = wcme.estimate(sequence.reference, frames, backend="numba", workers=2, chunk_size=40)
    assert_same_estimate(compiled, wcme.estimate(sequence.reference, frames, backend="numpy"), atol=1e-12)
    assert_identical(compiled, wcme.estimate(sequence.reference, frames))  # auto: numba


def test_bad_backend_is_named(rng):
    ref = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match="backend='gpu' is not known"):
        wcme.estimate(ref, ref + 0.01, backend="gpu")
    if "numba" in BACKENDS:
        with pytest.raises(ValueError, match="solver='kabsch' only"):
            wcme.estimate(ref, ref + 0.01, solver="linearised", backend="numba")


def test_progress_callback_counts_every_frame(rng):
    ref, frames, _, _, _ = paper_like_case(rng, n_frames=9)
    calls = []
    wcme.estimate(ref, frames, chunk_size=4, progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (9, 9)
    calls = []
    wcme.estimate(
        ref, frames, chunk_size=4, backend="numpy", progress=lambda done, total: calls.append((done, total))
    )
    assert calls[-1] == (9, 9)
    assert all(total == 9 for _, total in calls)
    assert [done for done, _ in calls] == sorted(done for done, _ in calls)
    # called only when frames finished: every call reports progress
    done = [d for d, _ in calls]
    assert all(later > earlier for earlier, later in zip([0] + done, done))


def test_numpy_pool_never_solves_a_nan_matrix(rng, monkeypatch):
    """Slots of the numpy pool that no frame reaches (fewer frames to fit than slots, e.g. when
    the screen fails some) must not form 0/0 centroids: LAPACK may refuse a NaN matrix
    ("SVD did not converge") or return NaN, depending on the build."""
    from wcme import _numpy_backend

    solve = _numpy_backend.kabsch_rotation

    def checked(cross):
        assert np.isfinite(cross).all(), "a NaN cross-covariance reached the SVD"
        return solve(cross)

    monkeypatch.setattr(_numpy_backend, "kabsch_rotation", checked)
    ref, frames, _, _, _ = paper_like_case(rng, n_frames=12)
    frames = frames.copy()
    # two degenerate frames: 10 frames for 12 slots, too few left empty for the pool to shrink
    frames[[1, 4]] = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = wcme.estimate(ref, frames, backend="numpy", workers=1)
    assert (result.status[[1, 4]] == "degenerate").all()
    assert np.isfinite(result.rotation[result.status == "ok"]).all()


@pytest.mark.parametrize("option", ["chunk_size", "workers"])
@pytest.mark.parametrize("value", [0, -3, 2.5, True])
def test_bad_chunk_size_or_workers_is_named(rng, option, value):
    ref = rng.normal(size=(10, 3))
    with pytest.raises(ValueError, match=option):
        wcme.estimate(ref, ref + 0.01, **{option: value})


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_frames_get_the_same_status_across_chunks_and_backends(rng, backend):
    ref = rng.normal(size=(6, 3))
    frames = np.stack([ref] * 10) + rng.normal(scale=1e-3, size=(10, 6, 3))
    frames[6, :4] = np.nan
    frames[8, :5] = np.nan
    frames[3] = 0.0  # a frame of zeros
    with pytest.warns(wcme.motion.BadFrameWarning, match=r"3 of 10 frames.*\(first: frame 3\)"):
        fast = wcme.estimate(ref, frames, chunk_size=3, backend=backend)
    with pytest.warns(wcme.motion.BadFrameWarning):
        loop = reference.estimate(ref, frames)
    assert fast.status[[3, 6, 8]].tolist() == ["degenerate", "too few points", "too few points"]
    np.testing.assert_array_equal(fast.status, loop.status)
    good = ~fast.failed
    assert good.sum() == 7 and np.isfinite(fast.rotation[good]).all()
    assert np.isnan(fast.rotation[~good]).all() and np.isnan(loop.rotation[~good]).all()
    np.testing.assert_allclose(fast.rotation[good], loop.rotation[good], atol=1e-9)
    np.testing.assert_array_equal(fast.rigid, loop.rigid)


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
        fast_weights, fast_rigid = reference.weight_rule(residuals[frame], rigid[frame], power, 1e-15)
        np.testing.assert_array_equal(fast_rigid, new_rigid[frame])
        np.testing.assert_allclose(fast_weights, weights[frame], rtol=1e-13, atol=1e-15)


def test_a_step_that_drops_a_point_is_never_the_last():
    """Stopping rule: the rigid set must be unchanged, not only the residuals."""
    sequence = make_sequence(np.random.default_rng(3), n_frames=40)
    result = wcme.estimate(sequence.reference, sequence.frames)
    # Re-weighting the final residuals keeps the final rigid set (it has settled).
    _, again = wcme.wcme_weights(
        np.nan_to_num(result.residuals), result.rigid, resolution=64 * np.finfo(float).eps * 0.2
    )
    settled = result.converged & ~result.floor_hit
    np.testing.assert_array_equal(again[settled], result.rigid[settled])


def test_witness_triangles_prove_sets_are_not_collinear(rng):
    from wcme import rigid
    from wcme._backend import witness_triangles as _witness_triangles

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
