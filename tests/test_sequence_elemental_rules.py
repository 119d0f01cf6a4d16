"""The elemental starts of the energy test's pose search, and the rules around them that the
mutation run asked for: the sets themselves, their count at its edges, a set that leaves a rigid
field free, and where the rounds of the earlier search stop."""

from __future__ import annotations

import numpy as np
import pytest

import wcme
from wcme import sequence

from conftest import EXACT, deforming_sequence, energy_by_the_rule


def test_every_elemental_set_holds_three_distinct_candidates():
    """Drawn without replacement within a set, among the candidates only: with five candidates
    and 2,000 sets, a draw with replacement would repeat a point in some set."""
    candidates = np.array([1, 4, 5, 8, 9])
    sets = sequence.elemental_sets(candidates, 12, 2000, seed=0)
    assert sets.shape == (2000, 12) and sets.dtype == bool
    np.testing.assert_array_equal(sets.sum(axis=1), np.full(2000, sequence.ELEMENTAL_SIZE))
    assert not sets[:, np.setdiff1d(np.arange(12), candidates)].any()
    assert len({row.tobytes() for row in sets}) == 10  # every one of the C(5, 3) sets is drawn


def test_the_elemental_sets_follow_the_seed():
    """The same seed gives the same sets (a generator seeded from (seed, 1)); another seed others."""
    candidates = np.arange(3, 40)
    first = sequence.elemental_sets(candidates, 40, 50, seed=3)
    np.testing.assert_array_equal(first, sequence.elemental_sets(candidates, 40, 50, seed=3))
    generator = np.random.default_rng((3, 1))
    expected = np.zeros((50, 40), bool)
    for row in expected:
        row[generator.choice(candidates, 3, replace=False)] = True
    np.testing.assert_array_equal(first, expected)
    assert (first != sequence.elemental_sets(candidates, 40, 50, seed=4)).any()


@pytest.mark.parametrize(
    "n_points, false_rejections, count",
    [
        (1, 0.5, 6),  # one point: the error rate is q itself, ⌈log 0.5 / log(7/8)⌉ = 6
        (8, 7.5, 1),  # the formula's own answer is one start (log(15/16) / log(7/8) < 1)
        (8, 8.0, 1),  # an error rate of one: one start
    ],
)
def test_the_start_count_at_its_edges(n_points, false_rejections, count):
    assert sequence.elemental_start_count(n_points, false_rejections) == count


def test_a_collinear_elemental_set_leaves_a_field_free_and_the_search_goes_on():
    """Half of the reference points on one line (exact coordinates): a set of three of them
    cannot fix the rotation about that line, its normal equations are singular and the pose is
    their least-norm solution; the search ends, as always, on the pose fitted to the points below
    the cut."""
    rng = np.random.default_rng(5)
    line = np.column_stack([np.arange(20.0) / 100, np.zeros(20), np.zeros(20)])
    reference = np.vstack([line, rng.normal(scale=0.1, size=(20, 3))])
    fields = sequence.rigid_motion_fields(reference)
    residuals = rng.normal(scale=1e-3, size=(40, 40, 3))
    residuals[:, 34:] += 0.01 * np.sin(np.linspace(0, 6, 40))[:, None, None] * rng.normal(size=(1, 6, 3))
    missing = np.zeros((40, 40), bool)
    sets = sequence.elemental_sets(np.arange(40), 40, sequence.elemental_start_count(40, 1.0), seed=0)
    assert (sets[:, :20].sum(axis=1) == 3).any()  # a set of three points on the line is drawn
    test = sequence.energy_statistic(residuals, missing, fields, max_components=EXACT)
    below = ~test.deforming
    assert below.sum() >= 3
    expected = energy_by_the_rule(residuals, missing, fields, test.components, rigid=below)
    np.testing.assert_allclose(test.statistic, expected, rtol=1e-8)


def test_the_earlier_search_stops_its_rounds_when_the_set_repeats():
    """pose_search="half" has no stop at a cycle; its rounds stop when a round chooses the set of
    the round before, not at the cap."""
    reference, frames = deforming_sequence(7)
    rounds = wcme.estimate_sequence(reference, frames, rounds=5, pose_search="half").outcome.chosen_by_round
    assert 2 <= len(rounds) < 5 and rounds[-1] == rounds[-2]
