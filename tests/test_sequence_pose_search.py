"""Where the energy test's search for the points the pose error is fitted to starts
(``pose_search``): the elemental starts of the default, their count, and the earlier
``"half"`` kept as an option."""

import inspect
import warnings

import numpy as np
import pytest

import wcme
from wcme import rigid, sequence, synthetic

from conftest import deforming_sequence


def _first_pass_test_inputs(seed, **model):
    """The first round's inputs of the energy test on one synthetic sequence: its residuals after
    per-frame WCME, the rigid fields, the floor, and the truly rigid points."""
    data = synthetic.make_sequence(np.random.default_rng(seed), **model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        first = wcme.estimate(data.reference, data.frames)
    residuals = rigid.apply(first.rotation, first.translation, data.frames) - data.reference
    missing = np.zeros(data.frames.shape[:2], bool)
    fields = sequence.rigid_motion_fields(data.reference)
    floor = int(np.ceil(0.1 * data.reference.shape[0]))
    return residuals, missing, fields, floor, data.rigid_mask


#: Offsets straight out of the plane on the 0.7 m model, seed 1 (a tuning seed of ``beyond_sequence``):
#: per-frame WCME is tens of times the oracle there, and the search from every point goes wrong.
OUT_OF_PLANE = dict(offset_direction_deg=0.0, width=0.7, height=1.05)


@pytest.fixture(scope="module")
def out_of_plane_first_round():
    return _first_pass_test_inputs(1, **OUT_OF_PLANE)


def test_the_default_is_the_elemental_search_and_half_stays_an_option():
    assert sequence.DEFAULT_POSE_SEARCH == "elemental"
    assert sequence.POSE_SEARCHES == ("elemental", "half")
    assert inspect.signature(wcme.estimate_sequence).parameters["pose_search"].default == "elemental"
    assert inspect.signature(sequence.energy_statistic).parameters["pose_search"].default == "elemental"
    assert sequence.SequenceOptions().pose_search == "elemental"
    assert "pose_search" in sequence.ENERGY_OPTIONS


def test_the_start_count_makes_missing_every_rigid_set_as_unlikely_as_a_false_rejection():
    """m is the fewest sets of three points of which all hold a deforming point (half of the points
    deforming) with probability at most false_rejections / N: 66 for 651 points and 0.1."""
    assert (sequence.ELEMENTAL_SIZE, sequence.ELEMENTAL_CONTAMINATION) == (3, 0.5)
    for n_points, false_rejections in ((651, 0.1), (41, 0.1), (468, 1.0), (10_000, 0.1)):
        count = sequence.elemental_start_count(n_points, false_rejections)
        miss = false_rejections / n_points
        assert (7 / 8) ** count <= miss < (7 / 8) ** (count - 1)
    assert sequence.elemental_start_count(651, 0.1) == 66
    assert sequence.elemental_start_count(5, 10.0) == 1  # an error rate of one or more: one start


def test_half_settles_on_a_mix_where_the_elemental_starts_find_the_rigid_points(out_of_plane_first_round):
    """With the first pass far off, the better half of the pose fitted to every point mixes rigid and
    deforming points, and fewer than half of the rigid points fall below the cut; an elemental start
    of rigid points only finds (nearly) all of them, and only a few deforming ones."""
    residuals, missing, fields, floor, rigid_mask = out_of_plane_first_round
    tests = {
        search: sequence.energy_statistic(
            residuals, missing, fields, false_rejections=0.1, min_points=floor, pose_search=search
        )
        for search in sequence.POSE_SEARCHES
    }
    half_kept = ~tests["half"].deforming
    elemental_kept = ~tests["elemental"].deforming
    assert half_kept[rigid_mask].sum() < 0.5 * rigid_mask.sum()
    assert half_kept[~rigid_mask].sum() >= 0.25 * half_kept.sum()  # a mix
    assert elemental_kept[rigid_mask].mean() >= 0.99
    assert elemental_kept[~rigid_mask].mean() < 0.1
    # the same cut and components: only the search differs
    np.testing.assert_array_equal(tests["half"].cut, tests["elemental"].cut)
    assert tests["half"].components == tests["elemental"].components


def test_the_elemental_search_never_leaves_fewer_points_below_the_cut_than_half():
    """Its starts include those of ``"half"``, and the start leaving the most points below the cut is
    kept (the first on a tie: the same statistic as ``"half"`` when no elemental start does better)."""
    for seed, model in ((0, OUT_OF_PLANE), (2, {}), (3, dict(offset_direction_deg=90.0))):
        residuals, missing, fields, floor, _ = _first_pass_test_inputs(seed, n_frames=120, **model)
        half, elemental = (
            sequence.energy_statistic(residuals, missing, fields, min_points=floor, pose_search=search)
            for search in ("half", "elemental")
        )
        assert (~elemental.deforming).sum() >= (~half.deforming).sum()
        if (~elemental.deforming).sum() == (~half.deforming).sum():
            np.testing.assert_array_equal(elemental.statistic, half.statistic)


def test_the_elemental_starts_follow_the_seed_and_are_reproducible(out_of_plane_first_round):
    residuals, missing, fields, floor, _ = out_of_plane_first_round
    one, again = (
        sequence.energy_statistic(residuals, missing, fields, min_points=floor, seed=4) for _ in range(2)
    )
    np.testing.assert_array_equal(one.statistic, again.statistic)


def test_estimate_sequence_passes_the_search_on(out_of_plane_first_round):
    """Round one of estimate_sequence is energy_statistic with the caller's pose_search."""
    data = synthetic.make_sequence(np.random.default_rng(1), **OUT_OF_PLANE)
    residuals, missing, fields, floor, _ = out_of_plane_first_round
    for search in sequence.POSE_SEARCHES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = wcme.estimate_sequence(
                data.reference, data.frames, rounds=1, pose_search=search, on_rejection="floor"
            )
        direct = sequence.energy_statistic(
            residuals, missing, fields, false_rejections=0.1, min_points=floor, pose_search=search
        )
        np.testing.assert_allclose(result.outcome.test.statistic, direct.statistic, rtol=1e-9)
        assert result.options["pose_search"] == search


@pytest.mark.parametrize("call", ["options", "energy_statistic"])
def test_an_unknown_search_is_refused_by_name(call, out_of_plane_first_round):
    with pytest.raises(ValueError, match="^pose_search='random'"):
        if call == "options":
            sequence.SequenceOptions(pose_search="random")
        else:
            residuals, missing, fields, floor, _ = out_of_plane_first_round
            sequence.energy_statistic(residuals, missing, fields, pose_search="random")


def test_the_rounds_stop_at_a_cycle_after_the_refit_on_the_repeated_set():
    """Round 1 chooses a set, round 2 another of the same size, round 3 the first again: the
    rounds stop there (not at the cap), with the fit on the repeated set."""
    # on these data two rigid points near the cut enter and leave the chosen set in alternate
    # rounds of the default search
    reference, frames = deforming_sequence(10)
    by_rounds = {r: wcme.estimate_sequence(reference, frames, rounds=r) for r in (1, 2, 5)}
    first_set, second_set = by_rounds[1].rigid[0], by_rounds[2].rigid[0]
    assert first_set.sum() == second_set.sum() and (first_set != second_set).any()
    stopped = by_rounds[5]
    assert stopped.outcome.chosen_by_round == (first_set.sum(),) * 3
    np.testing.assert_array_equal(stopped.rigid, by_rounds[1].rigid)
    np.testing.assert_allclose(stopped.rotation, by_rounds[1].rotation, rtol=0, atol=1e-12)
    # the earlier search has no such stop (and settles differently on these data)
    half = wcme.estimate_sequence(reference, frames, rounds=5, pose_search="half")
    assert half.outcome.chosen_by_round[-1] == half.outcome.chosen_by_round[-2]
