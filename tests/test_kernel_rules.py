"""The compiled weight loop's rules (wcme._kernel), each pinned on a small problem.

Its passes over the points (weight rule, moments, residuals), its collinearity check, the
pose parameters and the Anderson extrapolation are compared with the numpy code or the
formulas they implement; the whole loop with :mod:`wcme.reference` (the paper's loop, one
frame at a time) and with the numpy backend. The problems are small: the mutation tests
run this module interpreted.
"""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import wcme
from wcme import reference as reference_loop
from wcme import rigid as _rigid
from wcme._numpy_backend import reweight

from conftest import move, random_rigid

kernel = pytest.importorskip("wcme._kernel", reason="the compiled kernel needs numba (pip install numba)")

UNSCREENED = dict(wild_factor=np.inf, scale_tolerance=np.inf)


def assert_same_fit(fast, loop, atol=1e-9):
    """Same rigid sets, iteration counts and outcomes; poses, weights and residuals to round-off."""
    np.testing.assert_array_equal(fast.rigid, loop.rigid)
    np.testing.assert_array_equal(fast.iterations, loop.iterations)
    np.testing.assert_array_equal(fast.converged, loop.converged)
    np.testing.assert_array_equal(fast.floor_hit, loop.floor_hit)
    np.testing.assert_array_equal(fast.missing, loop.missing)
    np.testing.assert_allclose(fast.rotation, loop.rotation, rtol=0, atol=atol)
    np.testing.assert_allclose(fast.translation, loop.translation, rtol=0, atol=atol)
    np.testing.assert_allclose(fast.weights, loop.weights, rtol=0, atol=1e-6)
    np.testing.assert_allclose(fast.residuals, loop.residuals, rtol=0, atol=atol)


def small_problem(seed, n_points=14, n_frames=3, moved=4, noise=2e-4):
    """A few frames of a small shape, ``moved`` of its points displaced (non-rigid), noisy."""
    rng = np.random.default_rng(seed)
    ref = rng.normal(scale=0.05, size=(n_points, 3))
    rotation, translation = random_rigid(rng, n_frames, max_degrees=20, max_translation=0.05)
    frames = move(ref, rotation, translation) + rng.normal(scale=noise, size=(n_frames, n_points, 3))
    frames[:, :moved] += rng.normal(scale=0.01, size=(n_frames, moved, 3))
    return ref, frames


# --- the collinearity check: decide only far from the degeneracy ratio, else hand back


def test_spread_ratio_is_that_of_the_rigid_module(rng):
    points = rng.normal(size=(12, 3)) * [0.1, 0.03, 0.01] + [1.0, -2.0, 0.5]
    sets = [rng.random(12) < 0.6 for _ in range(10)] + [np.arange(12) < 3]
    for rigid in sets:
        expected = _rigid.spread_ratio(points, rigid[None].astype(float))[0]
        got = kernel._spread_ratio(np.ascontiguousarray(points.T), rigid)
        assert got == pytest.approx(expected, rel=1e-9)


def test_spread_ratio_of_an_empty_set_or_a_single_point_is_zero(rng):
    target = np.ascontiguousarray(rng.normal(size=(3, 6)))
    assert kernel._spread_ratio(target, np.zeros(6, dtype=bool)) == 0.0
    assert kernel._spread_ratio(target, np.arange(6) == 2) == 0.0
    same = np.ones((3, 6))  # six points at one place: no first singular value either
    assert kernel._spread_ratio(same, np.ones(6, dtype=bool)) == 0.0


def line_with_triangle():
    """Points 0-7 on a slanted line, 8 and 9 off it; the witness (2, 5, 8) holds one of them."""
    t = np.linspace(-0.1, 0.1, 8)
    line = np.column_stack([t, 2 * t, t / 2])
    points = np.vstack([line, [[0.05, -0.03, 0.02], [-0.04, 0.06, 0.01]]])
    target = np.ascontiguousarray((points - points.mean(axis=0)).T)
    witnesses = np.array([[0, 1, 9], [3, 4, 9], [2, 5, 8]], dtype=np.int64)  # (T, 3), T != 3 rows read
    return target, witnesses


def test_a_set_holding_a_witness_triangle_is_not_collinear():
    target, witnesses = line_with_triangle()
    rigid = np.zeros(10, dtype=bool)
    rigid[[2, 5, 8]] = True  # only the last witness, whole
    assert kernel._collinear(target, rigid, witnesses[[2, 0, 1]]) == 0
    assert kernel._collinear(target, rigid, witnesses) == 0


def test_a_line_holding_part_of_every_witness_is_handed_back():
    target, witnesses = line_with_triangle()
    line = np.arange(10) < 8  # the line holds two points of the last witness and of the first two
    assert kernel._spread_ratio(target, line) < 1e-6
    assert kernel._collinear(target, line, witnesses) == -1
    for k in range(3):  # one point of the witness (2, 5, 8) missing, whichever it is
        rigid = line.copy()
        rigid[[2, 5, 8][k]] = False
        rigid[[2, 5, 8][(k + 1) % 3]] = True
        rigid[[2, 5, 8][(k + 2) % 3]] = True
        if kernel._spread_ratio(target, rigid) < 1e-4:
            assert kernel._collinear(target, rigid, witnesses[2:]) == -1


def test_without_a_witness_a_spread_set_is_decided_and_a_doubtful_one_handed_back():
    target, witnesses = line_with_triangle()
    none = np.zeros((0, 3), dtype=np.int64)
    spread = np.ones(10, dtype=bool)
    assert kernel._spread_ratio(target, spread) > 1e-2
    assert kernel._collinear(target, spread, none) == 0
    # a line bent by a spread ratio of about 1e-5: above the degeneracy ratio (1e-6) but
    # within the margin (1e-4) where the kernel does not decide itself
    bent = target.copy()
    bent[2, 3] += 2e-6
    line = np.arange(10) < 8
    ratio = kernel._spread_ratio(bent, line)
    assert 1e-6 < ratio < 1e-4
    assert kernel._collinear(bent, line, none) == -1
    assert kernel._collinear(bent, line, witnesses[:2]) == -1


# --- the passes over the points


@pytest.mark.parametrize("power", [2.0, 1.0, 3.0])
def test_weight_rule_is_the_numpy_backend_s(rng, power):
    residuals = rng.exponential(0.002, size=40)
    residuals[:5] = 1e-7  # below the resolution: floored
    rigid = rng.random(40) < 0.8
    resolution = 1e-5
    count = int(rigid.sum())
    expected_weights, expected_rigid = np.empty((1, 40)), np.empty((1, 40), dtype=bool)
    reweight(
        residuals[None], rigid[None], np.array([count]), power, resolution, np.empty((1, 40)),
        expected_weights, expected_rigid,
    )  # fmt: skip
    floored = np.maximum(residuals, resolution)
    mean = floored[rigid].sum() / count
    scale = wcme._backend.ACOS_SQRT_HALF / np.pi
    weights, new_rigid = np.full(40, 7.0), np.zeros(40, dtype=bool)
    got = kernel._reweight(residuals, rigid, resolution, scale / mean, power / 2.0, weights, new_rigid)
    np.testing.assert_array_equal(new_rigid, expected_rigid[0])
    assert got == int(expected_rigid.sum())
    assert 0 < got < count  # some points leave the rigid set, some stay
    np.testing.assert_allclose(weights, expected_weights[0], rtol=1e-12, atol=1e-15)
    assert (weights[~new_rigid] == 0.0).all() and (weights[new_rigid] > 0).all()


def test_moments_are_the_weighted_sums(rng):
    weights = rng.uniform(0.0, 1.0, 9)
    source, target = rng.normal(size=(3, 9)), rng.normal(size=(3, 9))
    moments = np.full(16, np.nan)
    kernel._moments(weights, source, target, moments)
    expected = np.concatenate(
        [[weights.sum()], source @ weights, target @ weights, ((source * weights) @ target.T).ravel()]
    )
    np.testing.assert_allclose(moments, expected, rtol=1e-12, atol=1e-15)


def residual_case(rng, n_points=11):
    """A pose that maps the source near the target (residuals about 0.5), two points unusable."""
    rotation = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    translation = rng.normal(size=3)
    source = rng.normal(size=(3, n_points))
    target = rotation @ source + translation[:, None] + rng.normal(scale=0.3, size=(3, n_points))
    usable = np.ones(n_points, dtype=bool)
    usable[[1, 6]] = False
    rigid = usable.copy()
    rigid[[3, 8]] = False
    old = rng.uniform(0, 1, n_points)
    return source, target, usable, rigid, rotation, translation, old


def expected_residuals(source, target, usable, rigid, rotation, translation, resolution, old):
    distances = np.linalg.norm(rotation @ source + translation[:, None] - target, axis=0) * usable
    change = np.abs(distances - old).max()
    return distances, change, np.maximum(distances, resolution)[rigid].sum()


def test_residuals_are_distances_of_usable_points_with_the_largest_change_and_floored_sum(rng):
    source, target, usable, rigid, rotation, translation, old = residual_case(rng)
    resolution = 0.5  # floors some of the rigid points' residuals
    out = np.full(11, np.nan)
    change, floored = kernel._residuals(
        source, target, usable, rigid, rotation, translation, resolution, old, out
    )
    distances, expected_change, expected_sum = expected_residuals(
        source, target, usable, rigid, rotation, translation, resolution, old
    )
    assert (distances[rigid] < resolution).any()
    np.testing.assert_allclose(out, distances, rtol=1e-12, atol=0)
    assert out[~usable].tolist() == [0.0, 0.0]
    assert change == pytest.approx(expected_change, rel=1e-12)
    assert floored == pytest.approx(expected_sum, rel=1e-12)


def test_residuals_of_a_fit_and_a_trial_pose_in_one_pass(rng):
    source, target, usable, rigid, rotation, translation, old = residual_case(rng)
    trial_rotation = Rotation.from_rotvec(rng.normal(scale=0.05, size=3)).as_matrix() @ rotation
    trial_translation = translation + rng.normal(scale=0.05, size=3)
    resolution = 0.5
    out, trial_out = np.full(11, np.nan), np.full(11, np.nan)
    change, floored, trial_sum = kernel._residuals_and_trial(
        source, target, usable, rigid, rotation, translation, trial_rotation, trial_translation,
        resolution, old, out, trial_out,
    )  # fmt: skip
    distances, expected_change, expected_sum = expected_residuals(
        source, target, usable, rigid, rotation, translation, resolution, old
    )
    trial_distances, _, expected_trial_sum = expected_residuals(
        source, target, usable, rigid, trial_rotation, trial_translation, resolution, old
    )
    np.testing.assert_allclose(out, distances, rtol=1e-12, atol=0)
    np.testing.assert_allclose(trial_out, trial_distances, rtol=1e-12, atol=0)
    assert change == pytest.approx(expected_change, rel=1e-12)
    assert floored == pytest.approx(expected_sum, rel=1e-12)
    assert trial_sum == pytest.approx(expected_trial_sum, rel=1e-12)
    assert (distances[rigid] < resolution).any() and (trial_distances[rigid] < resolution).any()


# --- pose parameters (the coordinates of the extrapolation)


def turn(axis, angle):
    return Rotation.from_rotvec(angle * np.asarray(axis) / np.linalg.norm(axis))


ROTATIONS = {  # one per branch of the quaternion extraction
    "trace positive": turn([0.3, -0.2, 0.1], 0.4),
    "x largest": turn([0.9, 0.3, 0.2], 0.9 * np.pi),
    "y largest": turn([0.2, 0.9, 0.3], 0.9 * np.pi),
    "z largest": turn([0.3, 0.2, 0.9], 0.9 * np.pi),
}


@pytest.mark.parametrize("name", ROTATIONS)
def test_pose_parameters_are_the_quaternion_on_the_side_of_the_last_and_the_scaled_translation(name):
    rotation = ROTATIONS[name]
    matrix = rotation.as_matrix()
    assert (np.trace(matrix) > 0) == (name == "trace positive")
    x, y, z, w = rotation.as_quat()
    quaternion = np.array([w, x, y, z])
    translation = np.array([0.3, -0.6, 0.9])
    for sign in (1.0, -1.0):
        like = sign * quaternion + np.array([0.05, -0.02, 0.03, 0.01])
        out = np.full(7, np.nan)
        kernel._pose_parameters(matrix, translation, 3.0, like, out)
        np.testing.assert_allclose(out[:4], sign * quaternion, rtol=0, atol=1e-14)
        np.testing.assert_allclose(out[4:], translation / 3.0, rtol=0, atol=1e-15)
        back, shift = np.empty((3, 3)), np.empty(3)
        kernel._pose_from_parameters(out, 3.0, back, shift)
        np.testing.assert_allclose(back, matrix, rtol=0, atol=1e-14)
        np.testing.assert_allclose(shift, translation, rtol=0, atol=1e-15)


def test_a_pose_from_parameters_normalises_the_quaternion():
    rotation = Rotation.from_rotvec([0.4, 0.1, -0.7])
    x, y, z, w = rotation.as_quat()
    parameters = np.concatenate([2.5 * np.array([w, x, y, z]), [1.0, 2.0, -3.0]])
    matrix, translation = np.empty((3, 3)), np.empty(3)
    kernel._pose_from_parameters(parameters, 0.5, matrix, translation)
    np.testing.assert_allclose(matrix, rotation.as_matrix(), rtol=0, atol=1e-14)
    np.testing.assert_allclose(translation, [0.5, 1.0, -1.5], rtol=0, atol=1e-15)


# --- Anderson extrapolation and its history


def anderson_formula(inputs, outputs):
    """g_last - ΔG γ with γ = argmin |f_last - ΔF γ| (normal equations, ridge 1e-12 of the trace)."""
    f = outputs - inputs
    delta_f, delta_g = np.diff(f, axis=0), np.diff(outputs, axis=0)
    system = delta_f @ delta_f.T
    system += 1e-12 * np.trace(system) * np.eye(len(system))
    gamma = np.linalg.solve(system, delta_f @ f[-1])
    return outputs[-1] - delta_g.T @ gamma


@pytest.mark.parametrize("pairs", [2, 3, 5])
def test_anderson_step_is_the_least_squares_extrapolation(rng, pairs):
    inputs, outputs = rng.normal(size=(6, 7)), rng.normal(size=(6, 7))
    out = np.full(7, np.nan)
    assert kernel._anderson_step(inputs, outputs, pairs, out)
    np.testing.assert_allclose(out, anderson_formula(inputs[:pairs], outputs[:pairs]), rtol=1e-9, atol=1e-12)


def test_anderson_step_ridge_is_relative_to_the_trace_of_the_whole_system(rng):
    """Two nearly equal differences (smallest eigenvalue about the ridge, 1e-12 of the trace):
    the extrapolation is the ridged least-squares one, neither the bare nor a smaller ridge."""
    d, e = rng.normal(size=7), rng.normal(size=7)
    d /= np.linalg.norm(d)
    e -= (e @ d) * d
    e /= np.linalg.norm(e)
    f0 = rng.normal(size=7)
    f = np.array([f0, f0 + d, f0 + 2 * d + 1.4e-6 * e])  # ΔF = [d, d + δe]
    inputs = rng.normal(size=(3, 7))
    outputs = inputs + f
    out = np.empty(7)
    assert kernel._anderson_step(inputs, outputs, 3, out)
    expected = anderson_formula(inputs, outputs)
    np.testing.assert_allclose(out, expected, rtol=1e-3, atol=0)
    delta_f = np.diff(f, axis=0)
    system = delta_f @ delta_f.T
    for ridge in (0.5e-12, 2e-12):  # half or twice the ridge moves the result well beyond that
        gamma = np.linalg.solve(system + ridge * np.trace(system) * np.eye(2), delta_f @ f[-1])
        other = outputs[-1] - np.diff(outputs, axis=0).T @ gamma
        assert np.abs(other - expected).max() > 0.1 * np.abs(expected).max()


def test_anderson_step_finds_the_fixed_point_of_an_affine_map(rng):
    """With as many differences as dimensions, one step lands on the fixed point of g(x) = A x + b."""
    a = rng.normal(scale=0.3, size=(7, 7))
    b = rng.normal(size=7)
    inputs = rng.normal(size=(8, 7))
    outputs = inputs @ a.T + b
    out = np.empty(7)
    assert kernel._anderson_step(inputs, outputs, 8, out)
    np.testing.assert_allclose(out, np.linalg.solve(np.eye(7) - a, b), rtol=0, atol=1e-6)


def test_anderson_step_gives_up_with_one_pair_or_no_change(rng):
    inputs = rng.integers(-5, 5, size=(4, 7)).astype(float)
    outputs = rng.normal(size=(4, 7))
    out = np.full(7, 5.0)
    assert not kernel._anderson_step(inputs, outputs, 1, out)
    assert not kernel._anderson_step(inputs, outputs, 0, out)
    same = inputs + rng.integers(-5, 5, size=7)  # f the same at every x (exactly): ΔF = 0
    assert not kernel._anderson_step(inputs, same, 4, out)
    assert (out == 5.0).all()  # untouched


def test_history_appends_pairs_and_drops_the_oldest_when_full():
    inputs, outputs = np.zeros((3, 7)), np.zeros((3, 7))
    pairs = 0
    for k in range(5):
        pairs = kernel._push_pair(inputs, outputs, pairs, np.full(7, float(k)), np.full(7, 10.0 + k))
        assert pairs == min(k + 1, 3)
    assert inputs[:, 0].tolist() == [2.0, 3.0, 4.0] and (inputs == inputs[:, :1]).all()
    assert outputs[:, 0].tolist() == [12.0, 13.0, 14.0] and (outputs == outputs[:, :1]).all()


@pytest.mark.parametrize("depth", [0, 3])
def test_scratch_holds_point_arrays_and_a_history_of_depth_plus_one(depth):
    scratch = kernel._anderson_scratch(5, depth)
    assert len(scratch) == 8
    assert [item.shape for item in scratch[:6]] == [(5,)] * 6
    assert [item.dtype for item in scratch[:6]] == [np.float64] * 5 + [np.bool_]
    assert scratch[6].shape == scratch[7].shape == (depth + 1, 7)


def test_restore_makes_the_last_fit_the_state_and_accept_makes_the_new_fit_the_last(rng):
    residuals, fit_residuals = rng.normal(size=4), rng.normal(size=4)
    rotation, translation = rng.normal(size=(3, 3)), rng.normal(size=3)
    state_rotation, state_translation = np.zeros((3, 3)), np.zeros(3)
    kernel._restore(residuals, fit_residuals, state_rotation, state_translation, rotation, translation)
    assert (residuals == fit_residuals).all()
    assert (state_rotation == rotation).all() and (state_translation == translation).all()
    new = [rng.normal(size=(3, 3)), rng.normal(size=3), rng.normal(size=4), rng.random(4) < 0.5]
    new.append(rng.normal(size=4))
    last = [np.zeros((3, 3)), np.zeros(3), np.zeros(4), np.zeros(4, dtype=bool), np.zeros(4)]
    rotation_last, translation_last, weights_last, rigid_last, residuals_last = last
    kernel._accept(rotation_last, translation_last, weights_last, rigid_last, residuals_last, *new)
    for got, expected in zip(last, new):
        np.testing.assert_array_equal(got, expected)


# --- the whole loop, frame by frame, as the paper's loop (wcme.reference)


@pytest.mark.parametrize("power", [2.0, 3.0])
def test_plain_loop_is_the_paper_s_loop(power):
    ref, frames = small_problem(1)
    frames[1, 9] = np.nan  # a missing point
    options = dict(power=power, min_rigid=3, **UNSCREENED)
    fast = wcme.estimate(ref, frames, backend="numba", **options)
    assert_same_fit(fast, reference_loop.estimate(ref, frames, **options))
    assert fast.converged.all() and (fast.iterations > 2).all()
    assert not fast.rigid[:, :4].any() and fast.rigid[:, 4:].sum() >= 8  # the displaced points leave


def halving_case():
    """Residuals that double from point to point: each re-weighting drops a few points."""
    rng = np.random.default_rng(3)
    ref = rng.normal(scale=0.05, size=(16, 3))
    directions = rng.normal(size=(16, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return ref, ref + directions * (1e-4 * 2.0 ** np.arange(16))[:, None]


@pytest.mark.parametrize("min_rigid", [6, 16])
def test_plain_loop_stops_at_the_floor_as_the_paper_s_loop(min_rigid):
    """The fit returned is the last one above the floor (the all-points fit when the first step is below)."""
    ref, frame = halving_case()
    options = dict(min_rigid=min_rigid, **UNSCREENED)
    fast = wcme.estimate(ref, frame, backend="numba", **options)
    assert_same_fit(fast, reference_loop.estimate(ref, frame, **options))
    assert fast.floor_hit[0] and fast.converged[0] and fast.n_rigid[0] >= min_rigid
    if min_rigid == 16:
        assert fast.iterations[0] == 0 and (fast.weights == 1.0).all()


def test_plain_loop_at_the_iteration_cap_is_not_converged():
    ref, frames = small_problem(2, n_frames=2)
    options = dict(max_iterations=2, min_rigid=3, **UNSCREENED)
    with pytest.warns(wcme.ConvergenceWarning):
        fast = wcme.estimate(ref, frames, backend="numba", **options)
    with pytest.warns(wcme.ConvergenceWarning):
        loop = reference_loop.estimate(ref, frames, **options)
    assert_same_fit(fast, loop)
    assert fast.iterations.tolist() == [2, 2] and not fast.converged.any()


def line_and_movers():
    """12 reference points on a slanted line and 4 off it that move: the rigid set shrinks to the line."""
    rng = np.random.default_rng(5)
    t = np.linspace(-0.1, 0.1, 12)
    ref = np.vstack([np.column_stack([t, 2 * t, t / 2]), rng.normal(scale=0.05, size=(4, 3))])
    frame = ref.copy()
    frame[12:] += rng.normal(scale=0.02, size=(4, 3))
    return ref, np.stack([ref + 1e-3, frame])


def spy_on_hand_back(monkeypatch):
    """The frames the kernel hands back to the numpy pool, one list per hand-back."""
    handed = []
    run_pool = kernel.run_pool

    def spy(problem, result, capacity, report, source):
        handed.append(source.frames.tolist())
        return run_pool(problem, result, capacity, report, source)

    monkeypatch.setattr(kernel, "run_pool", spy)
    return handed


@pytest.mark.parametrize("acceleration", ["none", "anderson"])
def test_a_near_collinear_rigid_set_is_fitted_again_by_the_numpy_path(monkeypatch, acceleration):
    """A rigid set shrinking to a slanted line (spread ratio at round-off) is not decided by the
    kernel, plain or accelerated: that frame is handed back and refitted by the numpy path (its
    plain loop); the other is the kernel's (with the plain loop, the same fit to round-off)."""
    ref, frames = line_and_movers()
    options = dict(min_rigid=3, **UNSCREENED)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.ConvergenceWarning)
        pool = wcme.estimate(ref, frames, backend="numpy", **options)
        handed = spy_on_hand_back(monkeypatch)
        fast = wcme.estimate(ref, frames, backend="numba", acceleration=acceleration, **options)
    assert handed == [[1]]
    if acceleration == "none":
        assert_same_fit(fast, pool, atol=1e-12)
    for name in ("rotation", "translation", "residuals", "weights", "rigid", "iterations", "converged"):
        np.testing.assert_array_equal(getattr(fast, name)[1], getattr(pool, name)[1], err_msg=name)
    assert fast.floor_hit.tolist() == [False, True]


def test_unguarded_loop_never_hands_a_frame_back(monkeypatch):
    """min_rigid=0 (the paper's loop): no floor and no collinearity check, so the kernel fits every frame."""
    ref, frames = line_and_movers()
    handed = spy_on_hand_back(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.ConvergenceWarning)
        fast = wcme.estimate(ref, frames, backend="numba", min_rigid=0, **UNSCREENED)
    assert handed == []
    assert not fast.floor_hit.any() and fast.n_rigid[1] <= 12


def test_frames_around_a_failed_frame_and_over_several_batches_get_their_own_fits():
    ref, frames = small_problem(6, n_frames=5)
    frames[2, 2:] = np.nan  # too few points: no pose, the kernel gets frames 0, 1, 3, 4
    with pytest.warns(wcme.BadFrameWarning):
        fast = wcme.estimate(ref, frames, backend="numba", chunk_size=3, workers=1, **UNSCREENED)
    with pytest.warns(wcme.BadFrameWarning):
        pool = wcme.estimate(ref, frames, backend="numpy", **UNSCREENED)
    assert_same_fit(fast, pool)
    assert np.isnan(fast.rotation[2]).all() and np.isfinite(fast.rotation[[0, 1, 3, 4]]).all()
    np.testing.assert_array_equal(fast.rigid[[0, 1, 3, 4]], pool.rigid[[0, 1, 3, 4]])


# --- the accelerated loop: the plain loop's fixed point, in fewer fits


@pytest.mark.parametrize("depth", [1, 4])
def test_accelerated_loop_settles_on_the_plain_loop_s_fit_in_fewer_fits(depth):
    ref, frames = small_problem(10, n_points=16, n_frames=3, moved=3)
    options = dict(tol=1e-12, min_rigid=3, **UNSCREENED)
    plain = wcme.estimate(ref, frames, **options)
    fast = wcme.estimate(ref, frames, acceleration="anderson", anderson_depth=depth, **options)
    assert plain.converged.all() and fast.converged.all()
    assert_same_fit_but_iterations(fast, plain)
    assert (fast.iterations < plain.iterations).all()


def assert_same_fit_but_iterations(fast, plain):
    np.testing.assert_array_equal(fast.rigid, plain.rigid)
    np.testing.assert_array_equal(fast.floor_hit, plain.floor_hit)
    np.testing.assert_allclose(fast.rotation, plain.rotation, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fast.translation, plain.translation, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fast.weights, plain.weights, rtol=0, atol=1e-8)
    np.testing.assert_allclose(fast.residuals, plain.residuals, rtol=0, atol=1e-10)


@pytest.mark.parametrize("min_rigid", [6, 16])
def test_accelerated_loop_keeps_the_floor_and_the_iteration_cap(min_rigid):
    """At a floor hit, even at the first step, the fit returned is the last one above the floor."""
    ref, frame = halving_case()
    options = dict(min_rigid=min_rigid, acceleration="anderson", **UNSCREENED)
    fast = wcme.estimate(ref, frame, **options)
    plain = wcme.estimate(ref, frame, min_rigid=min_rigid, **UNSCREENED)
    assert fast.floor_hit[0] and fast.converged[0]
    assert_same_fit_but_iterations(fast, plain)
    if min_rigid == 16:  # the first re-weighting drops points: the all-points fit is returned
        assert fast.iterations[0] == 0 and (fast.weights == 1.0).all()
        return
    with pytest.warns(wcme.ConvergenceWarning):
        capped = wcme.estimate(ref, frame, max_iterations=2, **options)
    assert capped.iterations[0] == 2 and not capped.converged[0]


@pytest.mark.parametrize("depth", [1, 4])
def test_accelerated_loop_takes_the_same_path_in_any_unit(depth):
    """The pose parameters measure translation in the reference's RMS size, so the extrapolation
    is unit-free: a capture scaled by 1024 (exact in binary) takes the same steps, scaled."""
    ref, frames = small_problem(10, n_points=16, n_frames=3, moved=3)
    options = dict(tol=1e-12, min_rigid=3, acceleration="anderson", anderson_depth=depth, **UNSCREENED)
    metres = wcme.estimate(ref, frames, **options)
    scaled = wcme.estimate(1024.0 * ref, 1024.0 * frames, **options)
    np.testing.assert_array_equal(scaled.iterations, metres.iterations)
    np.testing.assert_array_equal(scaled.rotation, metres.rotation)
    np.testing.assert_array_equal(scaled.translation, 1024.0 * metres.translation)
    np.testing.assert_array_equal(scaled.weights, metres.weights)


def test_a_capture_far_from_the_origin_is_fitted_as_precisely_as_near_it():
    """Each frame is shifted by the centroid of its usable points before the fit, as in the numpy path."""
    ref, frames = small_problem(8, n_frames=2)
    frames = frames + np.array([1e8, -2e8, 5e7])
    frames[1, 5] = np.nan  # the centroid is of the usable points only
    options = dict(min_rigid=3, **UNSCREENED)
    fast = wcme.estimate(ref, frames, backend="numba", **options)
    pool = wcme.estimate(ref, frames, backend="numpy", **options)
    np.testing.assert_array_equal(fast.rigid, pool.rigid)
    np.testing.assert_array_equal(fast.iterations, pool.iterations)
    np.testing.assert_allclose(fast.rotation, pool.rotation, rtol=0, atol=1e-11)
    np.testing.assert_allclose(fast.residuals, pool.residuals, rtol=0, atol=1e-11)
    np.testing.assert_allclose(fast.translation, pool.translation, rtol=1e-14, atol=0)


def accelerated_loop(frame, ref, depth, tol, max_iterations, floor, resolution, power=2.0):
    """The accelerated loop as its docstring states it, one frame, every point usable.

    The weight rule, fit and residuals are the kernel's parts (pinned by the tests above);
    the extrapolation is :func:`anderson_formula`. Returns the kernel's outputs.
    """
    target = np.ascontiguousarray((ref - ref.mean(axis=0)).T)
    shift = frame.mean(axis=0)
    source = np.ascontiguousarray((frame - shift).T)
    n = len(ref)
    usable = np.ones(n, dtype=bool)
    length = np.sqrt((target**2).sum() / n)
    scale = wcme._backend.ACOS_SQRT_HALF / np.pi

    def fit(weights):
        moments, rotation, translation = np.empty(16), np.empty((3, 3)), np.empty(3)
        kernel._moments(weights, source, target, moments)
        kernel._solve(moments, rotation, translation)
        return rotation, translation

    def residuals_of(pose, rigid, old):
        out = np.empty(n)
        change, total = kernel._residuals(source, target, usable, rigid, *pose, resolution, old, out)
        return out, change, total

    def parameters(pose, like):
        out = np.empty(7)
        kernel._pose_parameters(*pose, length, like, out)
        return out

    weights, rigid = np.ones(n), usable.copy()
    fit_pose = fit(weights)
    fit_residuals, _, fit_sum = residuals_of(fit_pose, rigid, np.zeros(n))
    count = n
    state_pose, state_residuals, state_sum = fit_pose, fit_residuals, fit_sum
    trial, history, previous, iterations, rejected = False, [], 0.0, 0, 0
    like = np.array([1.0, 0.0, 0.0, 0.0])
    converged = floor_hit = False
    while iterations < max_iterations:
        new_weights, new_rigid = np.empty(n), np.empty(n, dtype=bool)
        new_count = kernel._reweight(
            state_residuals, rigid, resolution, scale * count / state_sum, power / 2, new_weights, new_rigid
        )
        changed = new_count < count
        if trial and changed:  # back to the last fit, the history forgotten
            state_pose, state_residuals, state_sum = fit_pose, fit_residuals, fit_sum
            trial, history, rejected = False, [], rejected + 1
            continue
        if new_count < floor:
            floor_hit = converged = True
            break
        new_pose = fit(new_weights)
        iterations += 1
        extrapolated = None
        if not changed:
            x = parameters(state_pose, like)
            g = parameters(new_pose, x)
            like = g[:4]
            history = (history + [(x, g)])[-(depth + 1) :]
            if rejected < kernel.MAX_REJECTED and len(history) >= 2:
                extrapolated = anderson_formula(
                    np.array([p[0] for p in history]), np.array([p[1] for p in history])
                )
        new_residuals, change, new_sum = residuals_of(new_pose, new_rigid, state_residuals)
        if change <= tol and not changed:
            fit_pose, weights, rigid, fit_residuals = new_pose, new_weights, new_rigid, new_residuals
            converged = True
            break
        if trial and change >= previous:  # the trial did not help
            state_pose, state_residuals, state_sum = fit_pose, fit_residuals, fit_sum
            trial, history, rejected = False, [], rejected + 1
            continue
        fit_pose, weights, rigid, fit_residuals = new_pose, new_weights, new_rigid, new_residuals
        count, fit_sum = new_count, new_sum
        if changed:
            history = []
        if extrapolated is not None:
            rotation, translation = np.empty((3, 3)), np.empty(3)
            kernel._pose_from_parameters(extrapolated, length, rotation, translation)
            state_pose = (rotation, translation)
            state_residuals, _, state_sum = residuals_of(state_pose, new_rigid, state_residuals)
            trial, previous = True, change
        else:
            state_pose, state_residuals, state_sum = fit_pose, fit_residuals, fit_sum
            trial = False
    rotation, translation = fit_pose
    return (
        rotation,
        translation - rotation @ shift,
        weights,
        rigid,
        fit_residuals,
        iterations,
        converged,
        floor_hit,
    )


def even_noise_problem(seed=21):
    """Every point displaced by 1 mm in a random direction: the first re-weightings keep them all."""
    rng = np.random.default_rng(seed)
    ref = rng.normal(scale=0.05, size=(16, 3))
    rotation, translation = random_rigid(rng, 3, max_degrees=20, max_translation=0.05)
    directions = rng.normal(size=(3, 16, 3))
    directions /= np.linalg.norm(directions, axis=2, keepdims=True)
    return ref, move(ref, rotation, translation) + 1e-3 * directions


@pytest.mark.parametrize("depth", [1, 2, 5])
@pytest.mark.parametrize("case", ["displaced 10", "displaced 13", "even noise", "turned 170 degrees"])
def test_accelerated_loop_is_the_safeguarded_extrapolation_its_docstring_states(depth, case):
    if case == "even noise":
        ref, frames = even_noise_problem()
    elif case == "turned 170 degrees":  # quaternions far from (1, 0, 0, 0), each on the side of the last
        ref, frames = small_problem(10, n_points=16, n_frames=3, moved=3)
        frames = frames @ turn([0.9, -0.3, 0.3], np.radians(170.0)).as_matrix().T
    else:
        ref, frames = small_problem(int(case.split()[1]), n_points=16, n_frames=3, moved=3)
    n_frames, n_points = frames.shape[:2]
    tol, max_iterations, floor, resolution = 1e-13, 60, 3, 1e-12
    out = [
        np.empty((n_frames, 3, 3)), np.empty((n_frames, 3)), np.empty((n_frames, n_points)),
        np.empty((n_frames, n_points), dtype=bool), np.empty((n_frames, n_points)),
        np.empty(n_frames, dtype=np.int64), np.empty(n_frames, dtype=bool), np.empty(n_frames, dtype=bool),
    ]  # fmt: skip
    deferred = np.empty(n_frames, dtype=bool)
    target = np.ascontiguousarray((ref - ref.mean(axis=0)).T)
    kernel.wcme_frames(
        frames, np.zeros((n_frames, n_points), dtype=bool), target, np.zeros((0, 3), dtype=np.int64),
        np.full(n_frames, floor), False, 2.0, resolution, tol, max_iterations, depth, *out, deferred,
    )  # fmt: skip
    assert not deferred.any()
    for f in range(n_frames):
        expected = accelerated_loop(frames[f], ref, depth, tol, max_iterations, floor, resolution)
        rotation, translation, weights, rigid, residuals, iterations, converged, floor_hit = expected
        assert out[5][f] == iterations and out[6][f] == converged and out[7][f] == floor_hit
        np.testing.assert_array_equal(out[3][f], rigid)
        np.testing.assert_allclose(out[0][f], rotation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[1][f], translation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[2][f], weights, rtol=0, atol=1e-9)
        np.testing.assert_allclose(out[4][f], residuals, rtol=0, atol=1e-12)


# --- rules pinned by the mutation tests: the edges of each rule


def test_a_witness_counts_only_when_all_three_of_its_points_are_in_the_set():
    """A line holding two points of a witness triangle (the third, off the line, not in the set)
    is handed back, whichever of the triangle's three places that third point holds."""
    target, _ = line_with_triangle()
    line = np.arange(10) < 8
    for witness in ([8, 2, 5], [2, 8, 5], [2, 5, 8]):
        assert kernel._collinear(target, line, np.array([witness], dtype=np.int64)) == -1
        whole = line.copy()
        whole[8] = True
        assert kernel._collinear(target, whole, np.array([witness], dtype=np.int64)) == 0


def test_a_point_at_half_the_norm_leaves_the_rigid_set():
    """x = max(e, resolution) / norm: rigid where x < 0.5, so a point at exactly x = 0.5 leaves
    the set (weight 0) and one a unit of round-off below it stays."""
    factor = 0.5  # 1 / norm
    residuals = np.array([1.0, np.nextafter(1.0, 0.0), 0.2])  # x = 0.5, just below 0.5, 0.1
    weights, new_rigid = np.full(3, 7.0), np.zeros(3, dtype=bool)
    count = kernel._reweight(residuals, np.ones(3, dtype=bool), 1e-9, factor, 1.0, weights, new_rigid)
    assert new_rigid.tolist() == [False, True, True] and count == 2
    assert weights[0] == 0.0 and 0.0 < weights[1] < 1e-30


def test_weight_is_the_squared_cosine_to_round_off_up_to_the_edge_of_the_rigid_set():
    """With p = 2 the weight is cos²(π x); its polynomial holds cos(π x) to round-off of 1 over the
    whole rigid range 0 <= x < 0.5, also where the cosine is small (near the edge)."""
    x = np.concatenate([np.linspace(0.0, 0.49, 50), 0.5 - np.geomspace(1e-2, 1e-6, 30)])
    weights, new_rigid = np.empty(x.size), np.empty(x.size, dtype=bool)
    resolution = 1e-300  # no floor: x = residual / norm with norm = 1
    kernel._reweight(x, np.ones(x.size, dtype=bool), resolution, 1.0, 1.0, weights, new_rigid)
    assert new_rigid.all()
    np.testing.assert_allclose(np.sqrt(weights), np.cos(np.pi * x), rtol=0, atol=2e-15)


@pytest.mark.parametrize("power", [4.0, 1.0])
def test_weight_is_the_cosine_to_the_power_p(power):
    """w = cos^p(π x): for p = 4, the square of p = 2's weight; for p = 1, its square root."""
    x = np.linspace(0.0, 0.45, 10)
    rigid = np.ones(10, dtype=bool)
    squared, weights = np.empty(10), np.empty(10)
    kernel._reweight(x, rigid, 1e-300, 1.0, 1.0, squared, np.empty(10, dtype=bool))
    kernel._reweight(x, rigid, 1e-300, 1.0, power / 2.0, weights, np.empty(10, dtype=bool))
    np.testing.assert_allclose(weights, squared ** (power / 2.0), rtol=1e-14, atol=0)
    np.testing.assert_allclose(weights, np.cos(np.pi * x) ** power, rtol=1e-12, atol=1e-15)


HALF_TURNS = {  # axes with zero or tiny components: a quaternion component 0 or nearly so
    "0.7 half turn near the z axis": turn([1e-6, 0.0, 1.0], 0.7 * np.pi),
    "half turn about (1, 0, 1)": turn([1.0, 0.0, 1.0], np.pi),
    "half turn about (-1, 0, 1)": turn([-1.0, 0.0, 1.0], np.pi),
    "half turn about (0, 1, 1)": turn([0.0, 1.0, 1.0], np.pi),
    "half turn about (1, 1, 0)": turn([1.0, 1.0, 0.0], np.pi),
    "half turn about z": turn([0.0, 0.0, 1.0], np.pi),
}


@pytest.mark.parametrize("name", HALF_TURNS)
def test_pose_parameters_are_precise_for_turns_with_a_quaternion_component_near_zero(name):
    """The quaternion is read off its largest component, so a rotation whose quaternion has zero
    or tiny components (large turns about an axis in a coordinate plane) is as precise as any."""
    rotation = HALF_TURNS[name]
    x, y, z, w = rotation.as_quat()
    quaternion = np.array([w, x, y, z])
    out = np.full(7, np.nan)
    kernel._pose_parameters(rotation.as_matrix(), np.zeros(3), 1.0, quaternion, out)
    np.testing.assert_allclose(out[:4], quaternion, rtol=0, atol=1e-13)


@pytest.mark.parametrize("name", ROTATIONS)
def test_pose_parameters_take_the_side_of_the_last_quaternion_by_their_dot_product(rng, name):
    """Of q and -q, the one whose dot product with the previous (unit) quaternion is positive,
    for previous quaternions in every direction (nearly orthogonal ones included)."""
    rotation = ROTATIONS[name]
    x, y, z, w = rotation.as_quat()
    quaternion = np.array([w, x, y, z])
    likes = rng.normal(size=(200, 4))
    likes /= np.linalg.norm(likes, axis=1, keepdims=True)
    for like in likes:
        out = np.full(7, np.nan)
        kernel._pose_parameters(rotation.as_matrix(), np.zeros(3), 1.0, like, out)
        side = 1.0 if quaternion @ like > 0 else -1.0
        np.testing.assert_allclose(out[:4], side * quaternion, rtol=0, atol=1e-14)


@pytest.mark.parametrize("acceleration", ["none", "anderson"])
def test_a_rigid_set_that_shrinks_but_stays_spread_is_fitted_by_the_kernel(monkeypatch, acceleration):
    """Only a changed rigid set that might be collinear is handed back: a spread one is not."""
    ref, frames = small_problem(1)
    handed = spy_on_hand_back(monkeypatch)
    fast = wcme.estimate(ref, frames, backend="numba", acceleration=acceleration, min_rigid=3, **UNSCREENED)
    assert handed == []
    assert fast.converged.all() and not fast.rigid[:, :4].any()  # the displaced points left the set


@pytest.mark.parametrize("acceleration", ["none", "anderson"])
def test_tol_zero_stops_once_no_residual_changes_at_all(acceleration):
    """tol=0: converged when a step changes no residual (a step equal to the one before, bit for
    bit). The rigid points of these frames fit to round-off (below the resolution), so their
    weights, then the fit, stop changing exactly."""
    rng = np.random.default_rng(4)
    ref = rng.normal(scale=0.05, size=(12, 3))
    rotation, translation = random_rigid(rng, 2, max_degrees=20, max_translation=0.05)
    frames = move(ref, rotation, translation)
    frames[:, :3] += rng.normal(scale=0.01, size=(2, 3, 3))  # three points move: they leave the set
    options = dict(tol=0.0, max_iterations=50, min_rigid=3, **UNSCREENED)
    fast = wcme.estimate(ref, frames, backend="numba", acceleration=acceleration, **options)
    assert fast.converged.all() and (fast.iterations < 50).all()
    assert not fast.rigid[:, :3].any() and fast.rigid[:, 3:].all()


def record_progress():
    calls = []
    return calls, lambda done, total: calls.append((done, total))


def test_progress_counts_each_frame_once_a_handed_back_frame_included():
    """The kernel reports the frames it fitted; a frame it hands back is reported by the numpy
    pool when refitted: the count reaches the number of frames, never more."""
    ref, frames = line_and_movers()
    calls, progress = record_progress()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wcme.ConvergenceWarning)
        wcme.estimate(ref, frames, backend="numba", min_rigid=3, progress=progress, workers=1, **UNSCREENED)
    assert calls == [(1, 2), (2, 2)]


@pytest.mark.parametrize("chunk_size", [1, 2])
def test_kernel_is_called_on_at_most_chunk_size_frames_and_each_batch_gets_its_own_fits(
    monkeypatch, chunk_size
):
    """The numba backend calls its kernel on at most ``chunk_size`` (and 64) frames at a time,
    reports progress after each call, and frames over several consecutive batches get the fits
    the numpy backend gives them."""
    ref, frames = small_problem(6, n_frames=5)
    sizes, kernel_frames = [], kernel.wcme_frames

    def spy(batch, *args):
        sizes.append(batch.shape[0])
        return kernel_frames(batch, *args)

    monkeypatch.setattr(kernel, "wcme_frames", spy)
    calls, progress = record_progress()
    options = dict(chunk_size=chunk_size, workers=1, **UNSCREENED)
    fast = wcme.estimate(ref, frames, backend="numba", progress=progress, **options)
    pool = wcme.estimate(ref, frames, backend="numpy", **UNSCREENED)
    assert sizes == [chunk_size] * (5 // chunk_size) + [5 % chunk_size] * (5 % chunk_size > 0)
    assert [done for done, _ in calls] == np.cumsum(sizes).tolist()
    assert_same_fit(fast, pool)
