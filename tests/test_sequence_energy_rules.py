"""The rules of the energy test (wcme.sequence.energy_statistic), each pinned on a small input whose
right answer follows from the rule as the module notes state it: the noise level and the component
threshold, each point's mean, degrees of freedom and F cut, the statistic, and the removal of the
current fit's pose error (its two starts and how the points taken as rigid settle)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from wcme import sequence

from conftest import EXACT
from conftest import energy_by_the_rule as _by_the_rule


def _orthonormal_beside(fixed, count, rng):
    """``count`` orthonormal columns orthogonal to the columns of ``fixed``."""
    basis, _ = np.linalg.qr(np.hstack([fixed, rng.normal(size=(fixed.shape[0], count))]))
    return basis[:, fixed.shape[1] :]


def _exact_spectrum(rng, n_frames, n_points, singular):
    """Residuals (F, N, 3) whose time-mean is zero and that hold no rigid field, with exactly
    the given singular values: what the test sees after its mean removal and projection."""
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    fields = sequence.rigid_motion_fields(reference)
    time = _orthonormal_beside(np.ones((n_frames, 1)) / np.sqrt(n_frames), len(singular), rng)
    space = _orthonormal_beside(fields, len(singular), rng)
    matrix = (time * np.asarray(singular)) @ space.T
    return matrix.reshape(n_frames, n_points, 3), fields


def _looked_for(n_frames, n_points, max_components):
    return max(1, min(max_components, n_frames - 2, 3 * n_points - 7))


def _known_noise_threshold(n_frames, n_points, noise_level):
    small, large = sorted((n_frames, 3 * n_points - 6))
    return sequence.gavish_donoho_known_noise_factor(small / large) * np.sqrt(large) * noise_level


def _planted(rng, n_frames=40, n_points=40, n_deforming=6, size=0.004, noise=0.001):
    """White noise on every point and a slow deformation (two time courses) on the first points:
    the residuals, the reference's rigid fields, and the time courses."""
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    residuals = rng.normal(scale=noise, size=(n_frames, n_points, 3))
    time = np.linspace(0, 2 * np.pi, n_frames)
    courses = np.stack([np.sin(time), np.cos(2 * time)], axis=1)
    residuals[:, :n_deforming] += size * np.einsum(
        "fc,cnd->fnd", courses, rng.normal(size=(2, n_deforming, 3))
    )
    return residuals, sequence.rigid_motion_fields(reference), reference, courses


# --- the noise level and the component threshold ----------------------------------------------------


@pytest.mark.parametrize(
    "n_frames, n_points",
    [
        (20, 12),  # max_components (16) bounds the components looked for
        (10, 12),  # F - 2 does
        (20, 4),  # 3N - 7 does
        (3, 12),  # three frames: one component looked for
        (7, 4),  # one degree of freedom left on each side: (F - 1 - K)(3N - 6 - K) = 1
    ],
)
def test_a_component_just_above_the_known_noise_threshold_is_kept_and_one_just_below_is_not(
    rng, n_frames, n_points
):
    """The noise level is the energy outside the K = max(1, min(max_components, F - 2, 3N - 7))
    components looked for, per degree of freedom left, σ² = E_out / ((F - 1 - K)(3N - 6 - K))
    (each point's mean taken out leaves F - 1 per column); a
    component is kept when its singular value exceeds λ*(β) √n σ (Gavish-Donoho, known noise;
    β = m / n of the F x (3N - 6) matrix). Built with an exact spectrum: the K leading values at
    0.1 % above and below that threshold, the rest equal."""
    looked_for = _looked_for(n_frames, n_points, 16)
    rank = min(n_frames - 1, 3 * n_points - 6)
    tail = np.full(rank - looked_for, 1e-3)
    level = np.sqrt(np.sum(tail**2) / ((n_frames - 1 - looked_for) * (3 * n_points - 6 - looked_for)))
    threshold = _known_noise_threshold(n_frames, n_points, level)
    factors = [3.0, 1.001, 0.999] if looked_for > 1 else [1.001]
    factors += list(np.linspace(0.99, 1.05e-3 / threshold, max(looked_for - 3, 0)))
    assert min(factors) * threshold > tail.max()  # the leading values are the largest
    residuals, fields = _exact_spectrum(
        rng, n_frames, n_points, np.concatenate([np.multiply(factors, threshold), tail])
    )
    test = sequence.energy_statistic(
        residuals, np.zeros((n_frames, n_points), bool), fields, max_components=16
    )
    assert test.noise_level == pytest.approx(level, rel=1e-9)
    assert test.components == int(np.sum(np.asarray(factors) > 1))


def test_pure_white_noise_gives_its_level_and_no_component(rng):
    """White noise of level σ: σ is found to a few per cent, and no component is above the
    threshold, so no point is beyond the cut (infinite) and every statistic is 0."""
    residuals = rng.normal(scale=0.002, size=(150, 60, 3))
    fields = sequence.rigid_motion_fields(rng.normal(scale=0.1, size=(60, 3)))
    test = sequence.energy_statistic(residuals, np.zeros((150, 60), bool), fields)
    assert test.noise_level == pytest.approx(0.002, rel=0.05)
    assert test.components == 0 and np.isinf(test.cut).all() and not test.deforming.any()
    np.testing.assert_array_equal(test.statistic, 0.0)
    np.testing.assert_array_equal(test.degrees_of_freedom[:, 0], 0.0)
    np.testing.assert_array_equal(test.degrees_of_freedom[:, 1], 3.0 * (150 - 1))


# --- each point's mean, degrees of freedom and cut -------------------------------------------------


def test_degrees_of_freedom_and_cut_follow_the_frames_each_point_is_present_in(rng):
    """A point present in F_n frames has (3k, 3 (F_n - 1 - k)) degrees of freedom, and its cut is
    the F distribution's upper false_rejections / N quantile for them; a point with too few frames
    (F_n - 1 - k <= 0) cannot be judged: NaN statistic and cut, and it counts as deforming."""
    residuals, fields, *_ = _planted(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    missing[:12, 10] = True
    missing[::2, 11] = True
    missing[2:, 12] = True  # present in two frames only
    missing[3:, 13] = True  # three
    missing[4:, 14] = True  # four: with k = 1, 2 or 3 components one of 12-14 has F_n - 1 - k = 0
    test = sequence.energy_statistic(residuals, missing, fields, false_rejections=2.0)
    k = test.components
    assert k >= 1
    counts = (~missing).sum(axis=0)
    np.testing.assert_array_equal(test.degrees_of_freedom[:, 0], 3.0 * k)
    np.testing.assert_array_equal(test.degrees_of_freedom[:, 1], 3.0 * (counts - 1 - k))
    judged = counts - 1 - k > 0
    assert (counts - 1 - k == 0).any() and (counts - 1 - k < 0).any()  # both sides of the limit
    expected = stats.f.isf(2.0 / 40, 3 * k, 3 * (counts[judged] - 1 - k))
    np.testing.assert_allclose(test.cut[judged], expected, rtol=1e-12)
    assert np.isnan(test.cut[~judged]).all() and np.isnan(test.statistic[~judged]).all()
    assert test.deforming[~judged].all() and judged.sum() >= 37
    assert np.isfinite(test.statistic[judged]).all()


def test_a_point_with_no_energy_outside_the_components_cannot_be_judged(rng):
    """A point whose residual is exactly zero has no noise to compare with: NaN, not rigid."""
    residuals, fields, *_ = _planted(rng)
    residuals[:, 20] = 0.0
    test = sequence.energy_statistic(residuals, np.zeros(residuals.shape[:2], bool), fields)
    assert test.components >= 1
    assert np.isnan(test.statistic[20]) and np.isnan(test.cut[20]) and test.deforming[20]
    assert np.isfinite(np.delete(test.cut, 20)).all()


def test_a_points_mean_is_taken_over_the_frames_where_it_is_present(rng):
    """Adding a constant to a point in the frames where it is present, and any value where it is
    missing, changes nothing: the mean removed is over its own frames (a point present in one
    frame is then all mean, and contributes nothing)."""
    residuals, fields, *_ = _planted(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    missing[:15, 8] = True
    missing[1:, 9] = True  # present in frame 0 only
    missing[::3, 30] = True
    shifted = residuals.copy()
    shifted[:, [8, 9, 30, 31]] += [0.05, -0.03, 0.02]
    shifted[missing] = 7.0
    base = sequence.energy_statistic(residuals, missing, fields, remove_pose=False)
    moved = sequence.energy_statistic(shifted, missing, fields, remove_pose=False)
    assert base.components >= 1 and moved.components == base.components
    np.testing.assert_allclose(moved.statistic, base.statistic, rtol=1e-9, equal_nan=True)
    assert moved.noise_level == pytest.approx(base.noise_level, rel=1e-9)


# --- the statistic and the F law ------------------------------------------------------------------


def test_the_statistic_is_the_energy_inside_the_components_over_the_energy_outside(rng):
    """remove_pose=False: each point's energy in the k kept components over 3k, over its energy
    outside them over 3 (F_n - 1 - k), with missing samples left out of both."""
    residuals, fields, *_ = _planted(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    missing[10:22, 25] = True
    test = sequence.energy_statistic(residuals, missing, fields, remove_pose=False, max_components=EXACT)
    assert test.components >= 1
    expected = _by_the_rule(residuals, missing, fields, test.components)
    np.testing.assert_allclose(test.statistic, expected, rtol=1e-8)


def test_under_white_noise_the_share_beyond_the_cut_is_the_false_rejections_rate(rng):
    """For rigid points with white noise the statistic is F-distributed, so with
    false_rejections = 0.1 N about a tenth of them lie beyond the cut (binomial bounds); a point
    with a planted deformation of a few noise levels in one component is beyond it."""
    residuals, fields, _, courses = _planted(rng, n_frames=200, n_points=160, n_deforming=10)
    n_points = residuals.shape[1]
    # one point, one coordinate, the deformation's first time course, one noise level at its peak
    residuals[:, 12, 0] += 0.001 * courses[:, 0]
    test = sequence.energy_statistic(
        residuals, np.zeros((200, n_points), bool), fields, false_rejections=0.1 * n_points
    )
    rigid = np.arange(n_points) > 12
    beyond = int(test.deforming[rigid].sum())
    low, high = stats.binom.ppf(0.001, 147, 0.1), stats.binom.isf(0.001, 147, 0.1)
    assert low <= beyond <= high  # 147 rigid points, each beyond the cut with probability 0.1
    assert test.deforming[:10].all() and test.deforming[12]
    few = sequence.energy_statistic(residuals, np.zeros((200, n_points), bool), fields, false_rejections=0.1)
    assert few.deforming[rigid].sum() <= 2 and few.deforming[:10].all()


# --- the pose error of the current fit ------------------------------------------------------------


def _with_pose_error(rng, n_frames=40, n_points=40, n_deforming=6):
    """Noise and a deformation as in _planted, plus the pose error it causes in a fit: a small
    rotation about x that follows the deformation's first time course, shared by every point."""
    residuals, fields, reference, courses = _planted(rng, n_frames, n_points, n_deforming)
    spin = np.cross([1.0, 0.0, 0.0], reference - reference.mean(axis=0))  # ω × v for ω = e_x
    return residuals + 0.02 * courses[:, :1, None] * spin, fields


def test_the_pose_error_shared_by_the_rigid_points_is_removed_before_the_test(rng):
    """A pose error every point shares makes points far from its axis look deforming when the
    energy is measured as it is (remove_pose=False); removed (the default), only the deforming
    points are beyond the cut."""
    residuals, fields = _with_pose_error(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    raw = sequence.energy_statistic(residuals, missing, fields, remove_pose=False)
    removed = sequence.energy_statistic(residuals, missing, fields)
    assert raw.deforming[6:].sum() >= 10
    assert removed.deforming[:6].all() and removed.deforming[6:].sum() <= 1


@pytest.mark.parametrize("pose_search", sequence.POSE_SEARCHES)
def test_the_points_taken_as_rigid_settle_on_those_below_the_cut(rng, pose_search):
    """At the end, the pose error removed is the one fitted to the points below the cut: the
    statistics are those the rule gives with that set (the set no longer changes), with either
    search."""
    residuals, fields = _with_pose_error(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    test = sequence.energy_statistic(
        residuals, missing, fields, max_components=EXACT, pose_search=pose_search
    )
    below = ~test.deforming
    expected = _by_the_rule(residuals, missing, fields, test.components, rigid=below)
    np.testing.assert_allclose(test.statistic, expected, rtol=1e-8)


def test_too_few_points_below_the_cut_fit_the_pose_to_the_lowest_statistics(rng):
    """When fewer than min_points points lie below the cut, the pose error is fitted to the
    min_points points with the lowest statistics (and the set settles there)."""
    residuals, fields = _with_pose_error(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    test = sequence.energy_statistic(residuals, missing, fields, min_points=38, max_components=EXACT)
    assert (~test.deforming).sum() < 38
    lowest = np.zeros(40, bool)
    lowest[np.argsort(test.statistic)[:38]] = True
    expected = _by_the_rule(residuals, missing, fields, test.components, rigid=lowest)
    np.testing.assert_allclose(test.statistic, expected, rtol=1e-8)


def test_without_updates_the_start_that_leaves_more_points_below_the_cut_is_taken(rng):
    """pose_search="half", pose_iterations=0: the two starts as they are, the pose fitted to
    every point or to the points below the cut before any removal; the one leaving more points
    below the cut wins."""
    residuals, fields = _with_pose_error(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    test = sequence.energy_statistic(
        residuals, missing, fields, pose_iterations=0, max_components=EXACT, pose_search="half"
    )
    k = test.components
    raw = _by_the_rule(residuals, missing, fields, k)
    every = _by_the_rule(residuals, missing, fields, k, rigid=np.ones(40, bool))
    trusting = _by_the_rule(residuals, missing, fields, k, rigid=raw <= test.cut)
    assert (every <= test.cut).sum() != (trusting <= test.cut).sum()
    best = max([every, trusting], key=lambda values: (values <= test.cut).sum())
    np.testing.assert_allclose(test.statistic, best, rtol=1e-8)


@pytest.mark.parametrize("min_points", [3, 21])
def test_the_first_update_from_every_point_takes_the_half_with_the_lowest_statistics(rng, min_points):
    """pose_search="half", pose_iterations=1: the start from every point moves once, to the half
    (rounded up) of the points with the lowest statistics, also when that half is exactly
    min_points; the other start (if it holds min_points), to the points below the cut (at least
    min_points)."""
    residuals, fields = _with_pose_error(rng, n_points=41)
    missing = np.zeros(residuals.shape[:2], bool)
    test = sequence.energy_statistic(
        residuals,
        missing,
        fields,
        pose_iterations=1,
        max_components=EXACT,
        min_points=min_points,
        pose_search="half",
    )
    k = test.components
    cut = test.cut

    def lowest(values, count):
        chosen = np.zeros(41, bool)
        chosen[np.argsort(values)[:count]] = True
        return chosen

    every = _by_the_rule(residuals, missing, fields, k, rigid=np.ones(41, bool))
    halved = _by_the_rule(residuals, missing, fields, k, rigid=lowest(every, 21))
    raw = _by_the_rule(residuals, missing, fields, k)
    candidates = [halved]
    if (raw <= cut).sum() >= min_points:
        trusting = _by_the_rule(residuals, missing, fields, k, rigid=raw <= cut)
        below = trusting <= cut
        candidates.append(
            _by_the_rule(
                residuals,
                missing,
                fields,
                k,
                rigid=below if below.sum() >= min_points else lowest(trusting, min_points),
            )
        )
    best = max(candidates, key=lambda values: (values <= cut).sum())
    np.testing.assert_allclose(test.statistic, best, rtol=1e-8)


def test_measured_as_it_is_the_statistic_ignores_the_pose_options(rng):
    residuals, fields = _with_pose_error(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    options = dict(remove_pose=False, max_components=EXACT)
    raw = sequence.energy_statistic(residuals, missing, fields, **options)
    other = sequence.energy_statistic(residuals, missing, fields, pose_iterations=0, min_points=30, **options)
    np.testing.assert_array_equal(raw.statistic, other.statistic)
    np.testing.assert_allclose(
        raw.statistic, _by_the_rule(residuals, missing, fields, raw.components), rtol=1e-8
    )


# --- noise_order > 0 ------------------------------------------------------------------------------


def test_whitening_loses_the_first_frames_and_each_missing_samples_successors(rng):
    """noise_order=p: a frame's whitened residual needs the p frames before it, so the degrees of
    freedom count the frames t >= p where the point is present at t, t - 1, ..., t - p."""
    residuals, fields, *_ = _planted(rng)
    missing = np.zeros(residuals.shape[:2], bool)
    missing[30, 5] = True
    missing[[20, 21, 35], 30] = True
    for order in (1, 2):
        test = sequence.energy_statistic(residuals, missing, fields, noise_order=order)
        k = test.components
        assert k >= 1
        kept = np.ones((40 - order, 40), bool)
        for lag in range(order + 1):
            kept &= ~missing[order - lag : 40 - lag]
        np.testing.assert_array_equal(test.degrees_of_freedom[:, 1], 3.0 * (kept.sum(axis=0) - 1 - k))
        # frames 20, 21 and 35 missing: 20-22 and 35-36 lost (p = 1), 20-23 and 35-37 (p = 2)
        assert kept.sum(axis=0)[30] == 40 - order - (5 if order == 1 else 7)


def test_a_whitened_frame_that_reaches_a_missing_sample_counts_in_no_energy(rng):
    """noise_order=1 with missing samples: the whitened residual x_t - φ x_(t-1) of a point is
    left out (zero) wherever x_t or x_(t-1) is missing, in the components as in the point's
    energy, as its degrees of freedom leave those frames out."""
    residuals, fields, *_ = _planted(rng)
    residuals[1:] += 0.5 * residuals[:-1]  # noise correlated in time
    missing = np.zeros(residuals.shape[:2], bool)
    missing[[10, 25], 3] = True
    missing[17, 12] = True
    test = sequence.energy_statistic(
        residuals, missing, fields, noise_order=1, remove_pose=False, max_components=EXACT
    )
    present = ~missing
    counts = present.sum(axis=0)
    mean = np.where(present[..., None], residuals, 0.0).sum(axis=0) / counts[:, None]
    matrix = np.where(present[..., None], residuals - mean, 0.0).reshape(40, -1)
    projected = matrix - (matrix @ fields) @ fields.T
    u, _, _ = np.linalg.svd(projected, full_matrices=False)
    looked_for = _looked_for(40, 40, EXACT)
    noise = projected - u[:, :looked_for] @ (u[:, :looked_for].T @ projected)
    phi = np.sum(noise[1:] * noise[:-1]) / np.sum(noise * noise)
    keep = present[1:] & present[:-1]
    whitened = np.where(np.repeat(keep, 3, axis=1), matrix[1:] - phi * matrix[:-1], 0.0)
    projected = whitened - (whitened @ fields) @ fields.T
    u, _, _ = np.linalg.svd(projected, full_matrices=False)
    k = test.components
    assert k >= 1
    inside = (u[:, :k].T @ whitened).T.reshape(40, 3 * k)
    energy = (inside**2).sum(axis=1)
    outside = (whitened.reshape(39, 40, 3) ** 2).sum(axis=(0, 2)) - energy
    expected = (energy / (3 * k)) / (outside / (3 * (keep.sum(axis=0) - 1 - k)))
    np.testing.assert_allclose(test.statistic, expected, rtol=1e-8)


def test_whitening_applies_the_yule_walker_filter_of_what_the_components_leave(rng):
    """noise_order=1 on complete data: the residuals are passed through x_t - φ x_(t-1), with φ the
    lag-1 autocorrelation, pooled over all points, of the residual matrix without its rigid fields
    and its leading components; the test then runs on them (as with white noise)."""
    residuals, fields, *_ = _planted(rng)
    residuals[1:] += 0.5 * residuals[:-1]  # noise correlated in time
    missing = np.zeros(residuals.shape[:2], bool)
    test = sequence.energy_statistic(
        residuals, missing, fields, noise_order=1, remove_pose=False, max_components=EXACT
    )
    matrix = (residuals - residuals.mean(axis=0)).reshape(40, -1)
    projected = matrix - (matrix @ fields) @ fields.T
    u, _, _ = np.linalg.svd(projected, full_matrices=False)
    looked_for = _looked_for(40, 40, EXACT)
    noise = projected - u[:, :looked_for] @ (u[:, :looked_for].T @ projected)
    phi = np.sum(noise[1:] * noise[:-1]) / np.sum(noise * noise)
    whitened = (matrix[1:] - phi * matrix[:-1]).reshape(39, 40, 3)
    projected = whitened.reshape(39, -1) - (whitened.reshape(39, -1) @ fields) @ fields.T
    u, _, _ = np.linalg.svd(projected, full_matrices=False)
    k = test.components
    assert k >= 1
    inside = (u[:, :k].T @ whitened.reshape(39, -1)).T.reshape(40, 3 * k)
    energy = (inside**2).sum(axis=1)
    outside = (whitened**2).sum(axis=(0, 2)) - energy
    expected = (energy / (3 * k)) / (outside / (3 * (39 - 1 - k)))
    np.testing.assert_allclose(test.statistic, expected, rtol=1e-8)


# --- the defaults ----------------------------------------------------------------------------------


def test_the_defaults_of_the_energy_test(rng):
    """Called without options, the test is the documented one: max_components 16 (the sequence
    method's default), false_rejections 1 (where the largest of N noise statistics is expected to
    fall), white noise (noise_order 0), the pose error removed with the elemental search, the
    range finder's seed 0, and
    three points below the cut enough to fit the pose (a rigid field needs three). Built where
    each matters: 120 frames (more than the finder's sketch), 12 points of which 3 are rigid."""
    residuals, fields, *_ = _planted(rng, n_frames=120, n_points=12, n_deforming=9, size=0.003)
    missing = np.zeros(residuals.shape[:2], bool)
    documented = dict(
        max_components=16,
        false_rejections=1.0,
        noise_order=0,
        remove_pose=True,
        seed=0,
        pose_search="elemental",
    )
    default = sequence.energy_statistic(residuals, missing, fields)
    explicit = sequence.energy_statistic(residuals, missing, fields, min_points=3, **documented)
    assert sequence.DEFAULT_MAX_COMPONENTS == 16
    assert (~default.deforming).sum() == 3
    np.testing.assert_array_equal(default.statistic, explicit.statistic)
    np.testing.assert_array_equal(default.cut, explicit.cut)
    assert default.noise_level == explicit.noise_level and default.components == explicit.components


# --- the rigid fields and the range finder ---------------------------------------------------------


def test_a_point_missing_from_the_reference_has_no_rigid_field(rng):
    """NaN rows count as zero: the point's three rows of the fields are 0, and the other rows span
    the six fields of the reference without that point."""
    reference = rng.normal(scale=0.1, size=(12, 3))
    holed = reference.copy()
    holed[4] = np.nan
    fields = sequence.rigid_motion_fields(holed)
    np.testing.assert_allclose(fields.T @ fields, np.eye(6), atol=1e-12)
    np.testing.assert_array_equal(fields.reshape(12, 3, 6)[4], 0.0)
    rest = np.delete(fields.reshape(12, 3, 6), 4, axis=0).reshape(-1, 6)
    alone = sequence.rigid_motion_fields(np.delete(reference, 4, axis=0))
    np.testing.assert_allclose(rest @ rest.T, alone @ alone.T, atol=1e-12)


def test_the_range_finder_is_the_documented_one(rng):
    """Ω: max_components + 8 Gaussian columns from numpy.random.default_rng(seed) (seed 0 by
    default), one power iteration by default, then the SVD of the projected matrix; on a matrix
    wider than the sketch the result depends on each of these, and is reproducible."""
    matrix = rng.normal(size=(60, 80)) + np.outer(np.sin(np.arange(60)), rng.normal(size=80))

    def documented(components, seed, power_iterations):
        omega = np.random.default_rng(seed).standard_normal((80, components + 8))
        basis, _ = np.linalg.qr(matrix @ omega)
        for _ in range(power_iterations):
            basis, _ = np.linalg.qr(matrix @ (matrix.T @ basis))
        u, s, _ = np.linalg.svd(basis.T @ matrix, full_matrices=False)
        return (basis @ u)[:, :components], s[:components]

    for call, (seed, power) in [
        (dict(), (0, 1)),
        (dict(seed=3), (3, 1)),
        (dict(power_iterations=0), (0, 0)),
        (dict(seed=5, power_iterations=2), (5, 2)),
    ]:
        vectors, values = sequence.leading_components(matrix, 4, **call)
        expected_vectors, expected_values = documented(4, seed, power)
        np.testing.assert_allclose(values, expected_values, rtol=1e-10, err_msg=str(call))
        np.testing.assert_allclose(np.abs(vectors), np.abs(expected_vectors), atol=1e-10, err_msg=str(call))


@pytest.mark.parametrize("noise_order", [0, 1])
def test_the_seed_is_the_range_finders(rng, noise_order):
    """The seed reaches the range finder (before and after whitening): on a matrix wider than its
    sketch, another seed gives other components, the same seed the same."""
    residuals, fields, *_ = _planted(rng, n_frames=120)
    missing = np.zeros(residuals.shape[:2], bool)

    def run(seed):
        return sequence.energy_statistic(residuals, missing, fields, noise_order=noise_order, seed=seed)

    np.testing.assert_array_equal(run(3).statistic, run(3).statistic)
    assert run(3).noise_level != run(0).noise_level


@pytest.mark.parametrize(
    "n_frames, n_points, max_components",
    [
        (40, 40, EXACT),  # max_components bounds the components looked for after whitening
        (12, 12, 16),  # F' - 2 does (F' = F - 1 frames whitened)
        (20, 4, 16),  # 3N - 7 does
        (4, 12, 16),  # three whitened frames: one component looked for
    ],
)
def test_after_whitening_the_noise_level_and_threshold_are_those_of_the_whitened_frames(
    rng, n_frames, n_points, max_components
):
    """noise_order=1: the noise level, the components looked for and the threshold are computed
    again on the whitened frames (F' = F - 1 of them) as for white noise: K' = max(1, min(
    max_components, F' - 2, 3N - 7)), σ² = E_out / ((F' - K')(3N - 6 - K')), λ*(β) √n σ."""
    residuals, fields, *_ = _planted(rng, n_frames=n_frames, n_points=n_points, n_deforming=2)
    residuals[1:] += 0.5 * residuals[:-1]
    missing = np.zeros(residuals.shape[:2], bool)
    test = sequence.energy_statistic(residuals, missing, fields, noise_order=1, max_components=max_components)
    matrix = (residuals - residuals.mean(axis=0)).reshape(n_frames, -1)
    projected = matrix - (matrix @ fields) @ fields.T
    u, _, _ = np.linalg.svd(projected, full_matrices=False)
    first = _looked_for(n_frames, n_points, max_components)
    noise = projected - u[:, :first] @ (u[:, :first].T @ projected)
    phi = np.sum(noise[1:] * noise[:-1]) / np.sum(noise * noise)
    whitened = matrix[1:] - phi * matrix[:-1]
    projected = whitened - (whitened @ fields) @ fields.T
    singular = np.linalg.svd(projected, compute_uv=False)
    looked_for = _looked_for(n_frames - 1, n_points, max_components)
    outside = np.sum(projected**2) - np.sum(singular[:looked_for] ** 2)
    level = np.sqrt(outside / ((n_frames - 1 - looked_for) * (3 * n_points - 6 - looked_for)))
    assert test.noise_level == pytest.approx(level, rel=1e-8)
    threshold = _known_noise_threshold(n_frames - 1, n_points, level)
    assert test.components == int(np.sum(singular[:looked_for] > threshold))


def test_whitening_uses_the_seed_in_both_range_finders(rng):
    """noise_order=1 on a sequence longer than the finder's sketch: the components before and
    after whitening both come from the range finder with the caller's seed."""
    residuals, fields, *_ = _planted(rng, n_frames=120)
    residuals[1:] += 0.5 * residuals[:-1]
    missing = np.zeros(residuals.shape[:2], bool)
    test = sequence.energy_statistic(residuals, missing, fields, noise_order=1, seed=3)
    matrix = (residuals - residuals.mean(axis=0)).reshape(120, -1)
    projected = matrix - (matrix @ fields) @ fields.T
    vectors, _ = sequence.leading_components(projected, 16, seed=3)
    noise = projected - vectors @ (vectors.T @ projected)
    phi = np.sum(noise[1:] * noise[:-1]) / np.sum(noise * noise)
    whitened = matrix[1:] - phi * matrix[:-1]
    projected = whitened - (whitened @ fields) @ fields.T
    _, singular = sequence.leading_components(projected, 16, seed=3)
    level = np.sqrt((np.sum(projected**2) - np.sum(singular**2)) / ((119 - 16) * (114 - 16)))
    assert test.noise_level == pytest.approx(level, rel=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_small_rotation_about_each_axis_is_a_rigid_field(rng, axis):
    """The fields hold the infinitesimal rotation ω × (v - centroid) about x, y and z alike."""
    reference = rng.normal(scale=0.1, size=(20, 3))
    fields = sequence.rigid_motion_fields(reference)
    motion = np.cross(np.eye(3)[axis], reference - reference.mean(axis=0)).ravel()
    assert np.linalg.norm(motion - fields @ (fields.T @ motion)) < 1e-12 * np.linalg.norm(motion)


def test_the_known_noise_factor_is_the_documented_formula_off_the_square_case():
    """λ*(β) = √(2(β + 1) + 8β / (β + 1 + √(β² + 14β + 1))), here at β = 1/2 and 1/10."""
    for beta in (0.5, 0.1):
        expected = np.sqrt(2 * (beta + 1) + 8 * beta / (beta + 1 + np.sqrt(beta**2 + 14 * beta + 1)))
        assert sequence.gavish_donoho_known_noise_factor(beta) == pytest.approx(expected, rel=1e-12)
