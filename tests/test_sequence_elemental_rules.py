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


def test_the_start_from_every_point_is_trimmed_also_when_its_half_is_exactly_the_floor(rng):
    """pose_search="half", one update, 41 points and min_points 21: the better half is 21 points,
    exactly min_points, and the start from every point still moves to it (the concentration
    step), not to the points below the cut, of which there are more here."""
    residuals = rng.normal(scale=1e-3, size=(10, 41, 3))
    time = np.linspace(0, 2 * np.pi, 10)
    residuals[:, :6] += 0.004 * np.sin(time)[:, None, None] * rng.normal(size=(1, 6, 3))
    reference = rng.normal(scale=0.1, size=(41, 3))
    fields = sequence.rigid_motion_fields(reference)
    # a pose error every point shares (a rotation about x in time with the deformation): as the
    # fit stands, fewer than min_points points are below the cut, so the start from every point
    # is the only one
    spin = np.cross([1.0, 0.0, 0.0], reference - reference.mean(axis=0))
    residuals += 0.02 * np.sin(time)[:, None, None] * spin
    missing = np.zeros((10, 41), bool)
    # 10 frames and 2 components looked for: the range finder's sketch spans every frame
    options = dict(pose_iterations=1, max_components=2, min_points=21, pose_search="half")
    test = sequence.energy_statistic(residuals, missing, fields, **options)
    k, cut = test.components, test.cut
    every = energy_by_the_rule(residuals, missing, fields, k, rigid=np.ones(41, bool))
    assert (every <= cut).sum() > 21  # the cut would keep more than the half
    half = np.zeros(41, bool)
    half[np.argsort(every)[:21]] = True
    assert (energy_by_the_rule(residuals, missing, fields, k) <= cut).sum() < 21
    halved = energy_by_the_rule(residuals, missing, fields, k, rigid=half)
    np.testing.assert_allclose(test.statistic, halved, rtol=1e-8)


def _search_by_the_rule(residuals, missing, fields, test, min_points, iterations=50):
    """The energy test's default search for the points taken as rigid, as the module notes state it,
    one start at a time with a full SVD: each start settles (the better half first where asked,
    then the points below the cut, never fewer than min_points), and the start leaving the most
    points below the cut wins (the first on a tie); the elemental starts compete as one, the best
    of them settled again from where it ended."""
    k, cut = test.components, test.cut
    n_points = cut.size
    half = int(np.ceil(n_points / 2))

    def lowest(values, count):
        chosen = np.zeros(n_points, bool)
        chosen[np.argsort(values)[:count]] = True
        return chosen

    def settle(rigid, trimming):
        trimming = trimming and half >= min_points
        values = energy_by_the_rule(residuals, missing, fields, k, rigid=rigid)
        for _ in range(iterations):
            if trimming:
                new = lowest(values, half)
                trimming = not (new == rigid).all()
            else:
                new = values <= cut
                if new.sum() < min_points:
                    new = lowest(values, min_points)
                if (new == rigid).all():
                    break
            rigid = new
            values = energy_by_the_rule(residuals, missing, fields, k, rigid=rigid)
        return rigid, values, int((values <= cut).sum())

    raw = energy_by_the_rule(residuals, missing, fields, k)
    settled = [settle(np.ones(n_points, bool), True)]
    if (raw <= cut).sum() >= min_points:
        settled.append(settle(raw <= cut, False))
    count = sequence.elemental_start_count(n_points, 1.0)
    ends = [settle(row, True) for row in sequence.elemental_sets(np.arange(n_points), n_points, count, 0)]
    best = max(ends, key=lambda end: end[2])
    settled.append(settle(best[0], False))
    return max(settled, key=lambda end: end[2])[1]


def test_the_default_search_ends_where_the_starts_settled_one_at_a_time_end():
    """The elemental starts are searched all at once (normal equations, shared bookkeeping); the
    statistic is the one the rule gives searching from each start on its own, here where the
    better half of every start is exactly min_points (41 points, min_points 21)."""
    rng = np.random.default_rng(53)
    residuals = rng.normal(scale=1e-3, size=(10, 41, 3))
    time = np.linspace(0, 2 * np.pi, 10)
    residuals[:, :14] += 0.004 * np.sin(time)[:, None, None] * rng.normal(size=(1, 14, 3))
    fields = sequence.rigid_motion_fields(rng.normal(scale=0.1, size=(41, 3)))
    missing = np.zeros((10, 41), bool)
    test = sequence.energy_statistic(residuals, missing, fields, max_components=2, min_points=21)
    expected = _search_by_the_rule(residuals, missing, fields, test, min_points=21)
    np.testing.assert_allclose(test.statistic, expected, rtol=1e-8)
