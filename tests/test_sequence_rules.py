"""The rules of the sequence estimator (wcme.sequence), each pinned by a test: the options it
accepts and the message that names each bad one, and the decisions of both methods that the
broader tests of the estimator leave open."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from scipy import signal
from scipy.ndimage import uniform_filter1d

import wcme
from wcme import motion, rigid, sequence, synthetic
from wcme.estimator import ConvergenceWarning
from wcme.options import WeightOptions
from wcme.sequence import SequenceOptions

from conftest import deforming_sequence, move, random_rigid

# --- the options: what is accepted, and the whole message naming what is not ----------------------


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(method="pca"), "method='pca' is not known; use one of ('energy', 'denoised')"),
        (dict(on_rejection="median"), "on_rejection='median' is not known; use 'denoised' or 'floor'"),
        (dict(rounds=0), "rounds=0 must be a whole number >= 1"),
        (dict(max_components=2.5), "max_components=2.5 must be a whole number >= 1"),
        (dict(noise_order=-1), "noise_order=-1 must be a whole number >= 0 (0: white noise)"),
        (
            dict(false_rejections=0.0),
            "false_rejections=0.0 must be a positive, finite expected count of rigid points beyond "
            "the cut (default 0.1)",
        ),
        (
            dict(rank=0),
            "rank=0 must be 'auto' (Gavish-Donoho threshold) or a whole number of components >= 1",
        ),
        (dict(offset="mode"), "offset='mode' is not known; use one of ('median', 'mean', 'none')"),
        (
            dict(final_fit="ransac"),
            "final_fit='ransac' is not known; use one of ('trimmed', 'least_squares', 'wcme')",
        ),
        (dict(passes=0), "passes=0 must be a whole number >= 1"),
        (
            dict(trim_factor=1.0),
            "trim_factor=1.0 must be a finite ratio > 1 (residual limit over the median residual "
            "of the chosen points)",
        ),
        (
            dict(smooth_frames=0.5),
            "smooth_frames=0.5 must be a whole number of frames >= 1 (1: no smoothing)",
        ),
        (dict(trim_iterations=0), "trim_iterations=0 must be a whole number >= 1"),
    ],
)
def test_each_bad_option_is_refused_with_its_whole_message(options, message):
    """The message names the option, its value, what is allowed and, where there is one, the default."""
    with pytest.raises(ValueError) as raised:
        SequenceOptions(**options)
    assert str(raised.value) == message


def test_the_false_rejections_message_gives_the_default_in_force():
    with pytest.raises(ValueError, match=r"\(default 0\.1\)$"):
        SequenceOptions(false_rejections=-1.0)
    assert sequence.DEFAULT_FALSE_REJECTIONS == 0.1


@pytest.mark.parametrize(
    "options",
    [
        dict(rounds=1),
        dict(max_components=1),
        dict(noise_order=0),
        dict(rank=1),
        dict(passes=1),
        dict(trim_iterations=1),
        dict(smooth_frames=1),
        dict(rounds=np.int64(2), max_components=np.int32(3), noise_order=np.int64(1), passes=np.int64(2)),
        dict(rank=np.int64(2)),
        dict(smooth_frames=3.0, trim_iterations=2.0),  # a float equal to a whole number is accepted
        dict(false_rejections=1e-9, trim_factor=1.0001),
    ],
)
def test_the_smallest_whole_numbers_and_numpy_integers_are_accepted(options):
    made = SequenceOptions(**options)
    for name, value in options.items():
        assert getattr(made, name) == value


@pytest.mark.parametrize(
    "name", ["rounds", "max_components", "noise_order", "rank", "passes", "smooth_frames", "trim_iterations"]
)
@pytest.mark.parametrize("value", [True, False])
def test_a_boolean_is_not_a_count(name, value):
    with pytest.raises(ValueError, match=f"^{name}="):
        SequenceOptions(**{name: value})


@pytest.mark.parametrize("name", ["rounds", "max_components", "noise_order", "rank", "passes"])
def test_a_numpy_boolean_is_not_a_count_either(name):
    with pytest.raises(ValueError, match=f"^{name}="):
        SequenceOptions(**{name: np.bool_(True)})


@pytest.mark.parametrize("name", ["rounds", "max_components", "noise_order", "passes", "rank"])
@pytest.mark.parametrize("value", [2.0, np.float64(3.0), "2"])
def test_counts_of_the_energy_test_and_passes_must_be_integers(name, value):
    """rounds, max_components, noise_order, passes and rank take an int, not a float equal to one."""
    with pytest.raises(ValueError, match=f"^{name}="):
        SequenceOptions(**{name: value})


@pytest.mark.parametrize(
    "options",
    [
        dict(false_rejections=np.nan),
        dict(false_rejections=np.inf),
        dict(false_rejections=-0.5),
        dict(trim_factor=np.inf),
        dict(trim_factor=np.nan),
        dict(trim_factor=0.5),
    ],
)
def test_rates_and_ratios_must_be_finite_and_in_range(options):
    name = next(iter(options))
    with pytest.raises(ValueError, match=f"^{name}="):
        SequenceOptions(**options)


def test_a_name_a_method_does_not_record_is_a_key_error_naming_it():
    denoised = SequenceOptions(method="denoised")
    with pytest.raises(KeyError) as raised:
        denoised["rounds"]
    assert raised.value.args == ("rounds",)
    energy = SequenceOptions()
    with pytest.raises(KeyError) as raised:
        energy["final_fit"]
    assert raised.value.args == ("final_fit",)


# --- method="energy": frames the chosen points cannot fit ------------------------------------------


def test_a_frame_with_too_few_chosen_points_keeps_its_first_pass_motion():
    """In a frame where fewer than three chosen points are present, the energy method keeps the
    first pass's motion, weights and rigid points (floor_hit); every other frame is fitted by
    least squares on the chosen points."""
    rng = np.random.default_rng(3)
    n_frames, n_points = 16, 30
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    rotation, translation = random_rigid(rng, n_frames)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(n_frames, n_points, 3))
    frames[:, :6] += np.sin(np.arange(n_frames))[:, None, None] * 0.01 * rng.normal(size=(1, 6, 3))
    frames[5, 8:] = np.nan  # frame 5 holds the six deforming points and two others only
    first = wcme.estimate(reference, frames)
    result = wcme.estimate_sequence(reference, frames, method="energy")
    chosen = result.rigid[0]
    assert not chosen[:6].any() and (chosen & ~np.isnan(frames[5, :, 0])).sum() < 3
    assert result.floor_hit[5] and not np.delete(result.floor_hit, 5).any()
    for name in ("rotation", "translation", "weights", "rigid"):
        np.testing.assert_array_equal(getattr(result, name)[5], getattr(first, name)[5], err_msg=name)
    others = np.delete(np.arange(n_frames), 5)
    np.testing.assert_array_equal(result.rigid[others], np.broadcast_to(chosen, (others.size, n_points)))
    np.testing.assert_array_equal(result.weights[others], result.rigid[others].astype(float))
    fitted_rotation, fitted_translation = rigid.kabsch(reference, frames[others], result.weights[others])
    np.testing.assert_allclose(result.rotation[others], fitted_rotation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.translation[others], fitted_translation, rtol=0, atol=1e-12)
    assert np.abs(result.rotation[others] - first.rotation[others]).max() > 1e-6


def test_the_floor_answer_fits_every_frame_on_the_floors_lowest_statistics():
    """on_rejection="floor" with min_rigid=3: when the data reject the noise model, every frame is
    fitted by least squares on the three points with the lowest statistics (three spread points
    are enough for a pose: no frame hits the floor)."""
    rng = np.random.default_rng(2)
    reference = rng.normal(scale=0.1, size=(30, 3))
    smooth = signal.lfilter([1.0], [1.0, -0.9], rng.normal(scale=0.001, size=(120, 30, 3)), axis=0)
    frames = reference + smooth  # noise smoothed in time: no point looks like white noise
    result = wcme.estimate_sequence(reference, frames, on_rejection="floor", min_rigid=3)
    assert result.outcome.noise_model_rejected and result.outcome.fallback is None
    lowest = np.zeros(30, bool)
    lowest[np.argsort(result.outcome.test.statistic)[:3]] = True
    np.testing.assert_array_equal(result.rigid, np.broadcast_to(lowest, result.rigid.shape))
    assert result.outcome.chosen_by_round[-1] == 3
    assert not result.floor_hit.any() and (result.status == "ok").all()
    fitted_rotation, fitted_translation = rigid.kabsch(reference, frames, result.weights)
    np.testing.assert_allclose(result.rotation, fitted_rotation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.translation, fitted_translation, rtol=0, atol=1e-12)


def test_two_frames_are_too_few_for_the_energy_test_and_three_are_enough():
    """With two frames the energy method answers with the first pass (no test is run); with three
    it runs the test."""
    rng = np.random.default_rng(5)
    reference = rng.normal(scale=0.1, size=(40, 3))
    rotation, translation = random_rigid(rng, 3)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-3, size=(3, 40, 3))
    two = wcme.estimate_sequence(reference, frames[:2])
    first = wcme.estimate(reference, frames[:2])
    assert two.outcome.test is None and two.outcome.chosen_by_round == ()
    for name in ("rotation", "translation", "weights", "rigid", "floor_hit"):
        np.testing.assert_array_equal(getattr(two, name), getattr(first, name), err_msg=name)
    three = wcme.estimate_sequence(reference, frames)
    assert three.outcome.test is not None and len(three.outcome.chosen_by_round) >= 1
    assert set(np.unique(three.weights)) <= {0.0, 1.0}


def test_weight_options_that_are_not_checked_ones_are_refused_with_how_to_build_them():
    with pytest.raises(TypeError) as raised:
        SequenceOptions(weight_options={"power": 2.0})
    assert str(raised.value) == (
        "weight_options={'power': 2.0} must be a wcme.options.WeightOptions; "
        "build it with wcme.options.check_options"
    )


def test_the_first_round_tests_the_first_pass_residuals_with_the_callers_options():
    """Round one of the energy method is energy_statistic on the first pass's residuals (frames
    mapped into the reference pose, minus the reference) with the caller's max_components,
    false_rejections, noise_order and remove_pose, and the floor min_rigid as its min_points."""
    reference, frames = deforming_sequence(7)
    options = dict(max_components=4, false_rejections=2.0, noise_order=1, remove_pose=True)
    result = wcme.estimate_sequence(
        reference, frames, rounds=1, min_rigid=20, on_rejection="floor", **options
    )
    first = wcme.estimate(reference, frames, min_rigid=20)
    residuals = rigid.apply(first.rotation, first.translation, frames) - reference
    direct = sequence.energy_statistic(
        residuals,
        np.zeros(frames.shape[:2], bool),
        sequence.rigid_motion_fields(reference),
        min_points=20,
        **options,
    )
    test = result.outcome.test
    np.testing.assert_allclose(test.statistic, direct.statistic, rtol=1e-9)
    np.testing.assert_allclose(test.cut, direct.cut, rtol=1e-12)
    np.testing.assert_array_equal(test.degrees_of_freedom, direct.degrees_of_freedom)
    assert test.components == direct.components
    assert result.outcome.chosen_by_round == (max(int((~direct.deforming).sum()), 20),)  # the floor: 20


def test_the_noise_model_is_rejected_only_when_fewer_points_than_the_floor_are_below_the_cut():
    """Exactly the floor's number of points below the cut is enough; one point fewer is a rejection,
    answered (on_rejection="floor") with the floor's number of points."""
    reference, frames = deforming_sequence(7)
    options = dict(rounds=1, remove_pose=False, on_rejection="floor")
    for floor in (18, 19):  # on these data, 18 points fall below the cut with either floor
        result = wcme.estimate_sequence(reference, frames, min_rigid=floor, **options)
        below = int((~result.outcome.test.deforming).sum())
        assert below == 18
        assert result.outcome.noise_model_rejected == (below < floor)
        assert result.outcome.chosen_by_round == (floor,)


# --- what estimate_sequence announces, and the rounds' early stop --------------------------------


def test_the_iteration_cap_and_bad_frames_are_announced_once_each_at_the_callers_line(warning_spy):
    """One ConvergenceWarning counting the frames with a pose that reached max_iterations and
    naming the first, and one BadFrameWarning; both point at the caller's line."""
    reference, frames = deforming_sequence(7)
    frames[0] *= 1000.0  # a scale mismatch: no pose
    line = sys._getframe().f_lineno + 1
    result = wcme.estimate_sequence(reference, frames, max_iterations=2)
    unsettled = np.flatnonzero(~result.converged & (result.status != motion.STATUS_SCALE))
    assert unsettled.size >= 2
    assert warning_spy.message(ConvergenceWarning) == (
        f"{unsettled.size} of {frames.shape[0]} frames reached max_iterations=2 in at least one WCME "
        f"pass (first: frame {unsettled[0]}); raise max_iterations or tol"
    )
    assert warning_spy.where(ConvergenceWarning) == (__file__, line)
    assert warning_spy.where(motion.BadFrameWarning) == (__file__, line)


def test_the_result_is_a_sequence_estimate_even_when_no_frame_got_a_pose():
    reference, frames = deforming_sequence(7, n_frames=4)
    with pytest.warns(motion.BadFrameWarning):
        result = wcme.estimate_sequence(reference, frames * 1000.0)
    assert result.method == "wcme_sequence"


def test_the_rounds_stop_when_the_chosen_set_no_longer_changes():
    reference, frames = deforming_sequence(10)
    result = wcme.estimate_sequence(reference, frames, rounds=5)
    rounds = result.outcome.chosen_by_round
    assert 2 <= len(rounds) < 5 and rounds[-1] == rounds[-2]


# --- method="denoised": what each step is given, and what it reports --------------------------------


def _spy(monkeypatch, name):
    """Record every call of ``wcme.sequence.NAME`` (args, kwargs, result), passing it through."""
    calls = []
    real = getattr(sequence, name)

    def spy(*args, **kwargs):
        result = real(*args, **kwargs)
        calls.append((args, kwargs, result))
        return result

    monkeypatch.setattr(sequence, name, spy)
    return calls


def test_the_denoised_selection_runs_on_the_denoised_frames_with_the_callers_options(monkeypatch):
    """The denoising is given the frames mapped into the reference pose with the first pass's
    motion, minus the reference, with the caller's rank and offset; the selection WCME runs on the
    reference plus the constant offsets and on that plus the low-rank displacement (NaN where a
    sample is missing); every WCME pass gets the caller's workers."""
    reference, frames = deforming_sequence(7)
    frames[3, 5] = np.nan
    denoisings = _spy(monkeypatch, "denoise_displacements")
    passes = _spy(monkeypatch, "estimate_with")
    wcme.estimate_sequence(
        reference,
        frames,
        method="denoised",
        rank=3,
        offset="mean",
        final_fit="wcme",
        smooth_frames=1,
        workers=1,
    )
    first = passes[0][2]
    (displacement, missing), options, (low_rank, constant, kept) = denoisings[0]
    np.testing.assert_allclose(
        np.where(missing[..., None], 0.0, displacement),
        np.nan_to_num(rigid.apply(first.rotation, first.translation, frames) - reference),
        rtol=0,
        atol=1e-15,
    )
    assert options == dict(rank=3, offset="mean") and kept == 3
    np.testing.assert_array_equal(missing, np.isnan(frames[..., 0]))
    selection_reference, selection_frames = passes[1][0][:2]
    np.testing.assert_allclose(selection_reference, reference + constant, rtol=0, atol=1e-15)
    expected = reference + constant + low_rank
    expected[3, 5] = np.nan
    np.testing.assert_allclose(selection_frames, expected, rtol=0, atol=1e-15)
    assert len(passes) == 3  # first pass, selection, the final WCME fit
    assert [kwargs.get("workers") for _, kwargs, _ in passes] == [1, 1, 1]


def test_a_frame_is_not_converged_when_any_wcme_pass_reached_the_cap_there(monkeypatch):
    """converged is False in a frame where the first pass, the selection or the final WCME fit
    reached max_iterations (each pass standing in for one frame here), True elsewhere."""
    reference, frames = deforming_sequence(7, n_frames=12)
    real = sequence.estimate_with
    calls = []

    def capped(*args, **kwargs):
        result = real(*args, **kwargs)
        result.converged[len(calls) + 1] = False  # pass 0: frame 1, pass 1: frame 2, pass 2: frame 3
        calls.append(result)
        return result

    monkeypatch.setattr(sequence, "estimate_with", capped)
    with pytest.warns(ConvergenceWarning):
        result = wcme.estimate_sequence(
            reference, frames, method="denoised", final_fit="wcme", smooth_frames=1
        )
    assert len(calls) == 3
    np.testing.assert_array_equal(np.flatnonzero(~result.converged), [1, 2, 3])
    assert list(result.status[1:4]) == [motion.STATUS_NOT_CONVERGED] * 3


def test_two_frames_are_enough_for_the_denoised_method():
    """With a single frame the method is the first pass; from two frames on it denoises."""
    reference, frames = deforming_sequence(7, n_frames=2)
    result = wcme.estimate_sequence(reference, frames, method="denoised")
    assert len(result.outcome.components_kept) == 1


def test_smoothing_over_two_frames_averages_each_weight_with_its_neighbour():
    """smooth_frames=2, the smallest window that smooths: the weights are the chosen sets averaged
    over two frames (scipy's uniform_filter1d, as for any window)."""
    rng = np.random.default_rng(7)
    reference = rng.normal(scale=0.1, size=(30, 3))
    rotation, translation = random_rigid(rng, 24)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(24, 30, 3))
    frames[5:9, :3] += 0.02  # three points deform in a burst: the chosen sets change in time
    raw = wcme.estimate_sequence(reference, frames, method="denoised", smooth_frames=1)
    smoothed = wcme.estimate_sequence(reference, frames, method="denoised", smooth_frames=2)
    assert not (raw.weights == raw.weights[:1]).all()
    expected = uniform_filter1d(raw.weights, size=2, axis=0, mode="nearest")
    np.testing.assert_allclose(smoothed.weights, expected, atol=1e-12)


def test_the_trim_may_stop_exactly_at_the_floor():
    """Of 40 chosen points 8 are displaced far beyond the noise: with a floor of 32 the trim drops
    all 8 (exactly the floor is allowed), with a floor of 33 it keeps the set it had."""
    rng = np.random.default_rng(4)
    reference = rng.normal(scale=0.1, size=(40, 3))
    rotation, translation = random_rigid(rng, 3)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(3, 40, 3))
    frames[:, :8] += 0.01
    chosen = np.ones((3, 40), bool)
    missing = np.zeros((3, 40), bool)

    def trimmed(floor):
        return sequence._final_fit(
            reference, frames, chosen, missing, "trimmed", WeightOptions(), None, np.full(3, floor), 2.62, 10
        ).rigid

    np.testing.assert_array_equal(trimmed(32), np.arange(40) >= 8 + np.zeros((3, 1)))
    np.testing.assert_array_equal(trimmed(33), chosen)


def test_the_denoised_reference_frame_keeps_its_points_whatever_the_round_off():
    """As for the energy method (test_sequence): the trim compares residuals raised to the data's
    resolution, so a frame equal to the reference up to a few ulps keeps the same points."""
    seq = synthetic.make_sequence(np.random.default_rng(5), n_frames=40)
    frames = seq.frames.copy()
    sets = []
    for seed in range(4):
        ulps = np.random.default_rng(seed).integers(-4, 5, size=seq.reference.shape)
        frames[0] = seq.reference + ulps * np.spacing(np.abs(seq.reference))
        sets.append(
            wcme.estimate_sequence(seq.reference, frames, method="denoised", smooth_frames=1).rigid[0]
        )
    assert sets[0].sum() > 0.5 * sets[0].size
    for chosen in sets[1:]:
        np.testing.assert_array_equal(chosen, sets[0])


def test_the_unknown_noise_threshold_uses_the_cubic_term_of_omega():
    """ω(β) = 0.56 β³ - 0.95 β² + 1.82 β + 1.43: at β = 1/2, 2.1725; a value at 2.16 times the
    median is below it, one at 2.18 times above."""
    assert sequence.gavish_donoho_rank([2.16, 1.0, 1.0, 1.0, 1.0], (50, 100)) == 0
    assert sequence.gavish_donoho_rank([2.18, 1.0, 1.0, 1.0, 1.0], (50, 100)) == 1


def test_a_point_missing_from_the_reference_is_never_among_the_floors_points():
    """on_rejection="floor": the floor's points are the lowest statistics among the points the
    reference has."""
    rng = np.random.default_rng(2)
    reference = rng.normal(scale=0.1, size=(30, 3))
    smooth = signal.lfilter([1.0], [1.0, -0.9], rng.normal(scale=0.001, size=(120, 30, 3)), axis=0)
    frames = reference + smooth
    holed = reference.copy()
    holed[7] = np.nan
    result = wcme.estimate_sequence(holed, frames, on_rejection="floor", min_rigid=3)
    assert result.outcome.noise_model_rejected
    statistic = np.where(np.arange(30) == 7, np.inf, result.outcome.test.statistic)
    lowest = np.zeros(30, bool)
    lowest[np.argsort(statistic)[:3]] = True
    np.testing.assert_array_equal(result.rigid, np.broadcast_to(lowest, result.rigid.shape))


@pytest.mark.parametrize("collinear", [False, True])
def test_a_frame_with_three_chosen_points_is_fitted_on_them_unless_they_are_collinear(collinear):
    """A frame where exactly three chosen points are present is fitted by least squares on them
    (not floor_hit, whatever the first pass did in its frames); if the three lie on a line, the
    frame keeps its first-pass motion (floor_hit). The deforming points are at rest in that
    frame, so its first-pass motion holds for the three (and the test keeps them)."""
    rng = np.random.default_rng(3)
    n_frames, n_points = 16, 30
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    if collinear:
        reference[22] = (reference[20] + reference[21]) / 2
    rotation, translation = random_rigid(rng, n_frames)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(n_frames, n_points, 3))
    frames[:, :6] += np.sin(np.arange(n_frames) - 5)[:, None, None] * 0.01 * rng.normal(size=(1, 6, 3))
    present = np.isin(np.arange(n_points), [0, 1, 2, 3, 4, 5, 20, 21, 22])
    frames[5, ~present] = np.nan  # frame 5: the six deforming points and three others
    first = wcme.estimate(reference, frames)
    result = wcme.estimate_sequence(reference, frames, method="energy")
    chosen = result.rigid[0]
    assert not chosen[:6].any() and chosen[20:23].all()
    assert first.floor_hit[5] != result.floor_hit[5]  # not the first pass's decision
    np.testing.assert_array_equal(np.flatnonzero(result.floor_hit), [5] if collinear else [])
    if collinear:
        np.testing.assert_array_equal(result.rotation[5], first.rotation[5])
    else:
        fitted, _ = rigid.kabsch(reference, frames[5:6], result.weights[5:6])
        np.testing.assert_allclose(result.rotation[5], fitted[0], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(result.weights[5], chosen & present)


def test_a_point_that_cannot_be_judged_is_never_among_the_floors_points():
    """on_rejection="floor": a point present in two frames only has no statistic (NaN), and the
    floor's points are the lowest statistics among the others."""
    rng = np.random.default_rng(2)
    reference = rng.normal(scale=0.1, size=(30, 3))
    smooth = signal.lfilter([1.0], [1.0, -0.9], rng.normal(scale=0.001, size=(120, 30, 3)), axis=0)
    frames = reference + smooth
    frames[2:, 7] = np.nan
    result = wcme.estimate_sequence(reference, frames, on_rejection="floor", min_rigid=3)
    statistic = result.outcome.test.statistic
    assert result.outcome.noise_model_rejected and np.isnan(statistic[7])
    lowest = np.zeros(30, bool)
    lowest[np.argsort(np.nan_to_num(statistic, nan=np.inf))[:3]] = True
    assert not lowest[7]
    np.testing.assert_array_equal(result.rigid.any(axis=0), lowest)


def test_collinear_chosen_points_fit_no_frame_of_a_complete_sequence():
    """No point missing, and the chosen points (the three rigid ones) on a line: no frame can be
    fitted on them, so every frame keeps its first-pass motion (floor_hit)."""
    rng = np.random.default_rng(2)
    reference = rng.normal(scale=0.1, size=(10, 3))
    reference[2] = (reference[0] + reference[1]) / 2
    rotation, translation = random_rigid(rng, 40)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-4, size=(40, 10, 3))
    t = np.arange(40)[:, None, None]
    frames[:, 3:] += 0.01 * (
        np.sin(t / 3) * rng.normal(size=(1, 7, 3)) + np.cos(t / 5) * rng.normal(size=(1, 7, 3))
    )
    first = wcme.estimate(reference, frames, min_rigid=3)
    result = wcme.estimate_sequence(reference, frames, min_rigid=3, on_rejection="floor")
    assert not result.outcome.noise_model_rejected and result.outcome.chosen_by_round[-1] == 3
    np.testing.assert_array_equal(~result.outcome.test.deforming, np.arange(10) < 3)
    assert result.floor_hit.all()
    np.testing.assert_array_equal(result.rotation, first.rotation)


def test_the_weight_loop_s_acceleration_is_checked_and_reaches_every_pass(monkeypatch):
    """``acceleration`` is a weight-loop option like the others: an unknown one is refused by
    name, and the one given is what every WCME pass runs with (and what the estimate records)."""
    reference, frames = deforming_sequence(7)
    with pytest.raises(ValueError, match="acceleration"):
        wcme.estimate_sequence(reference, frames, acceleration="fastest")
    passes = _spy(monkeypatch, "estimate_with")
    result = wcme.estimate_sequence(reference, frames, method="denoised", acceleration="anderson")
    assert len(passes) >= 2 and all(args[2].acceleration == "anderson" for args, _, _ in passes)
    assert result.options["acceleration"] == "anderson"
