"""The rules of the frame screen (:mod:`wcme.screen`), each pinned by a small case.

The size the screen measures distances in, the row median it takes, the anchors it
measures distances to, the point count below which a frame is too few points, and
the defaults of its limits.
"""

import warnings

import numpy as np
import pytest

from wcme import motion, options
from wcme import screen as frame_screen
from wcme.status import STATUS_WIDTH


def _screen(reference, frames, **kwargs):
    finite = np.isfinite(reference).all(axis=1)
    usable = motion.usable_points(frames, finite)
    return frame_screen.FrameScreen(reference, finite, **kwargs).screen(frames, usable)


# --- reference_size: RMS distance of the finite points to their centroid ----------------------


def test_reference_size_is_the_rms_distance_to_the_centroid_of_the_finite_points():
    reference = np.array([[0.0, 0, 0], [2.0, 0, 0], [np.nan, 0, 0], [0.0, 4, 0], [9.0, 9, 9]])
    finite = np.array([True, True, False, True, False])
    points = reference[finite]
    expected = np.sqrt(((points - points.mean(axis=0)) ** 2).sum(axis=1).mean())
    assert frame_screen.reference_size(reference, finite) == pytest.approx(expected, rel=1e-12)
    # two points: half their distance
    two = np.array([[0.0, 0, 0], [0.0, 0, 3.0]])
    assert frame_screen.reference_size(two, np.ones(2, bool)) == pytest.approx(1.5, rel=1e-12)


@pytest.mark.parametrize("n_finite", [0, 1])
def test_reference_size_is_zero_below_two_finite_points(n_finite):
    reference = np.array([[1.0, 2, 3], [4.0, 5, 6], [7.0, 8, 9]])
    finite = np.arange(3) < n_finite
    assert frame_screen.reference_size(reference, finite) == 0.0


def test_reference_size_takes_a_list_and_returns_a_float():
    size = frame_screen.reference_size([[0, 0, 0], [0, 0, 2]], np.ones(2, bool))
    assert type(size) is float and size == pytest.approx(1.0, rel=1e-12)


# --- the row median ---------------------------------------------------------------------------


def test_row_median_of_full_partial_and_empty_rows():
    values = np.array(
        [
            [1.0, 5.0, 3.0, 4.0],  # full: median of four
            [np.nan, 7.0, 1.0, np.nan],  # partial
            [np.nan, np.nan, np.nan, np.nan],  # empty
            [2.0, 2.0, 8.0, 9.0],
        ]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        median = frame_screen._row_nanmedian(values)
    np.testing.assert_array_equal(median[[0, 1, 3]], [3.5, 4.0, 5.0])
    assert np.isnan(median[2]) and median.shape == (4,)


def test_row_median_of_only_partial_rows_and_of_only_full_rows():
    partial = np.array([[np.nan, 1.0, 2.0], [3.0, np.nan, 5.0]])
    np.testing.assert_array_equal(frame_screen._row_nanmedian(partial), [1.5, 4.0])
    full = np.array([[1.0, 2.0, 9.0], [3.0, 4.0, 5.0]])
    np.testing.assert_array_equal(frame_screen._row_nanmedian(full), [2.0, 4.0])
    empty = np.full((2, 3), np.nan)
    assert np.isnan(frame_screen._row_nanmedian(empty)).all()


# --- anchors and the stored reference -------------------------------------------------------


def test_anchors_are_up_to_sixteen_finite_points_spread_over_the_index_range():
    assert frame_screen.SCREEN_ANCHORS == 16
    rng = np.random.default_rng(0)
    reference = rng.normal(size=(40, 3))
    finite = np.ones(40, bool)
    finite[[0, 5, 39]] = False
    reference[~finite] = np.nan
    screen = frame_screen.FrameScreen(reference, finite)
    anchors = screen.anchors
    indices = np.flatnonzero(finite)
    expected = indices[np.unique(np.linspace(0, indices.size - 1, 16).round().astype(int))]
    np.testing.assert_array_equal(anchors, expected)
    assert anchors[0] == indices[0] and anchors[-1] == indices[-1] and anchors.size == 16
    # missing reference points are stored as zeros, and the distances are to the anchors
    np.testing.assert_array_equal(screen.reference[~finite], 0.0)
    np.testing.assert_array_equal(screen.reference[finite], reference[finite])
    np.testing.assert_allclose(
        screen.reference_distance,
        np.linalg.norm(screen.reference[:, None] - screen.reference[anchors][None], axis=2),
    )
    np.testing.assert_array_equal(screen.self_anchor, np.arange(40)[:, None] == anchors[None])


def test_every_finite_point_is_an_anchor_when_there_are_at_most_sixteen():
    reference = np.random.default_rng(1).normal(size=(12, 3))
    finite = np.ones(12, bool)
    finite[3] = False
    screen = frame_screen.FrameScreen(reference, finite)
    np.testing.assert_array_equal(screen.anchors, np.flatnonzero(finite))


def test_a_reference_with_no_finite_point_has_no_anchor_and_every_frame_is_too_few():
    reference = np.full((5, 3), np.nan)
    finite = np.zeros(5, bool)
    screen = frame_screen.FrameScreen(reference, finite)
    assert screen.anchors.size == 0 and screen.size == 0.0
    frames = np.random.default_rng(2).normal(size=(2, 5, 3))
    result = screen.screen(frames, motion.usable_points(frames, finite))
    np.testing.assert_array_equal(result.status, [motion.STATUS_TOO_FEW] * 2)


# --- defaults and the point count -------------------------------------------------------------


def test_the_limits_default_to_the_options_defaults_and_are_stored_as_numbers():
    reference = np.random.default_rng(3).normal(size=(6, 3))
    screen = frame_screen.FrameScreen(reference, np.ones(6, bool))
    assert screen.wild_factor == options.WILD_FACTOR and type(screen.wild_factor) is float
    assert screen.scale_tolerance == options.SCALE_TOLERANCE and type(screen.scale_tolerance) is float
    assert screen.minimum_points == 3 and type(screen.minimum_points) is int
    given = frame_screen.FrameScreen(
        reference, np.ones(6, bool), wild_factor=2, scale_tolerance=3, minimum_points=4.0
    )
    assert (given.wild_factor, given.scale_tolerance, given.minimum_points) == (2.0, 3.0, 4)
    assert type(given.wild_factor) is float and type(given.minimum_points) is int


@pytest.mark.parametrize("minimum_points", [3, 5])
def test_a_frame_with_fewer_than_the_minimum_of_points_is_too_few(minimum_points):
    rng = np.random.default_rng(4)
    reference = rng.normal(scale=0.1, size=(8, 3))
    frames = np.repeat(reference[None], 3, axis=0) + 1e-6 * rng.normal(size=(3, 8, 3))
    frames[0, minimum_points:] = np.nan  # exactly the minimum
    frames[1, minimum_points - 1 :] = np.nan  # one fewer
    result = _screen(reference, frames, minimum_points=minimum_points)
    np.testing.assert_array_equal(result.status, ["", motion.STATUS_TOO_FEW, ""])
    assert not result.wild.any()
    np.testing.assert_array_equal(result.usable, np.isfinite(frames).all(axis=2))


def test_the_screen_returns_new_arrays_and_leaves_its_inputs_alone():
    rng = np.random.default_rng(5)
    reference = rng.normal(scale=0.1, size=(20, 3))
    frames = np.repeat(reference[None], 2, axis=0) + 1e-6 * rng.normal(size=(2, 20, 3))
    frames[1, 4] = 7.0  # a wild sample
    finite = np.ones(20, bool)
    usable = motion.usable_points(frames, finite)
    before = usable.copy()
    result = frame_screen.FrameScreen(reference, finite).screen(frames, usable)
    np.testing.assert_array_equal(usable, before)
    np.testing.assert_array_equal(result.status, ["", motion.STATUS_WILD])
    assert result.status.dtype == np.dtype(f"<U{STATUS_WIDTH}")
    expected = before.copy()
    expected[1, 4] = False
    np.testing.assert_array_equal(result.usable, expected)
    np.testing.assert_array_equal(result.wild, before & ~expected)


# --- the median ratio of step 2: self pairs count as 1, its interval is closed ----------------


def _tetrahedron_frame(low, high):
    """A regular tetrahedron of side 1 and a frame of it whose pairs are 3 at ``low``, 3 at ``high``.

    Points 0-2 form a triangle of side ``low``, point 3 sits ``high`` from each: the 16
    point-anchor ratios are 6 times ``low``, 6 times ``high`` and the 4 self pairs, which
    decide the median.
    """
    reference = np.array([[1.0, 1, 1], [1.0, -1, -1], [-1.0, 1, -1], [-1.0, -1, 1]]) / np.sqrt(8.0)
    corners = (
        low / np.sqrt(3.0) * np.array([[1.0, 0, 0], [-0.5, np.sqrt(0.75), 0], [-0.5, -np.sqrt(0.75), 0]])
    )
    apex = [0.0, 0.0, np.sqrt(high**2 - low**2 / 3.0)]
    return reference, np.vstack([corners, apex])[None]


@pytest.mark.parametrize("scale_tolerance", [2.0, 1.5])
def test_a_point_paired_with_itself_counts_as_ratio_one_in_the_median(scale_tolerance):
    reference, frames = _tetrahedron_frame(0.1, 10.0)
    # the frame's ratios are 0.1 and 10, so only the self pairs (ratio 1) put the median inside
    result = _screen(reference, frames, wild_factor=np.inf, scale_tolerance=scale_tolerance)
    np.testing.assert_array_equal(result.status, [""])


@pytest.mark.parametrize("factor", [2.0, 0.5])
def test_a_frame_exactly_at_the_scale_tolerance_is_fitted(factor):
    """The scale check refuses ratios outside ``[1/scale_tolerance, scale_tolerance]``, ends included."""
    reference = np.random.default_rng(6).normal(scale=0.1, size=(30, 3))
    frames = reference[None] * factor  # a power of two: every ratio is exactly the factor
    assert _screen(reference, frames, wild_factor=np.inf).status[0] == ""
    assert _screen(reference, frames * 1.01, wild_factor=np.inf).status[0] == (
        motion.STATUS_SCALE if factor > 1 else ""
    )
    assert _screen(reference, frames * 0.99, wild_factor=np.inf).status[0] == (
        motion.STATUS_SCALE if factor < 1 else ""
    )


def test_missing_points_take_no_part_in_the_ratios_or_the_changes():
    """Only pairs of a usable point and a usable anchor are measured (missing points are not at 0)."""
    rng = np.random.default_rng(8)
    reference = rng.normal(scale=0.1, size=(16, 3))
    frames = reference[None] + [5.0, -3.0, 2.0]  # far from the origin
    frames[0, 1::2] = np.nan  # half the points, and of the anchors, missing
    result = _screen(reference, frames)
    np.testing.assert_array_equal(result.status, [""])
    assert not result.wild.any()


def test_samples_near_the_largest_float_are_dropped_without_a_warning():
    """Distances that overflow are infinite changes, not numpy warnings (the screen runs on threads)."""
    rng = np.random.default_rng(0)
    reference = rng.normal(scale=0.1, size=(16, 3))
    frames = np.repeat(reference[None], 2, axis=0) + 1e-6 * rng.normal(size=(2, 16, 3))
    frames[1, 3] = 1.7e308  # their difference overflows
    frames[1, 4] = -1.7e308
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = _screen(reference, frames)
    np.testing.assert_array_equal(result.status, ["", motion.STATUS_WILD])
    np.testing.assert_array_equal(np.flatnonzero(result.wild), [16 + 3, 16 + 4])


# --- after the wild samples are dropped; what the quick pass may skip -------------------------


@pytest.mark.parametrize("minimum_points", [10, 11])
def test_a_frame_left_with_too_few_points_by_its_wild_samples_is_too_few(minimum_points):
    """Each frame's points are counted again after its own wild samples are dropped."""
    rng = np.random.default_rng(10)
    reference = rng.normal(scale=0.1, size=(12, 3))
    frames = np.repeat(reference[None], 2, axis=0)
    frames[0, [1, 4]] += [[3.0, 0, 0], [0, -4.0, 0]]  # two wild samples: 10 points left
    frames[1, 2] += [0, 0, 5.0]  # one: 11 points left
    result = _screen(reference, frames, minimum_points=minimum_points)
    expected = [motion.STATUS_TOO_FEW if minimum_points > 10 else motion.STATUS_WILD, motion.STATUS_WILD]
    np.testing.assert_array_equal(result.status, expected)
    np.testing.assert_array_equal(np.flatnonzero(result.wild), [1, 4, 12 + 2])


def test_the_quick_pass_leaves_a_small_wild_sample_to_the_pairwise_screen():
    """A sample moved by less than the reference's size, but more than wild_factor times it."""
    rng = np.random.default_rng(12)
    reference = rng.normal(scale=0.1, size=(30, 3))
    frames = reference[None].copy()
    frames[0, 9] += [0.02, 0.0, 0.0]
    result = _screen(reference, frames, wild_factor=0.01)
    np.testing.assert_array_equal(result.status, [motion.STATUS_WILD])
    np.testing.assert_array_equal(np.flatnonzero(result.wild), [9])


@pytest.mark.parametrize("factor", [2.5, 10.0])
def test_the_quick_pass_leaves_a_frame_at_another_scale_to_the_pairwise_screen(factor):
    reference = np.random.default_rng(13).normal(scale=0.1, size=(30, 3))
    result = _screen(reference, reference[None] * factor, wild_factor=np.inf)
    np.testing.assert_array_equal(result.status, [motion.STATUS_SCALE])


# --- the quick pass's bound, where it is tight --------------------------------------------------


def _two_clusters(sizes, spread, seed):
    """Points in two small clusters 1 m apart on the x axis: pair distances are ~0 or ~1 m."""
    rng = np.random.default_rng(seed)
    side = np.arange(sum(sizes)) < sizes[0]
    centres = np.where(side[:, None], [-0.5, 0.0, 0.0], [0.5, 0.0, 0.0])
    return centres, centres + spread * rng.normal(size=centres.shape)


@pytest.mark.parametrize("scale_tolerance, factor", [(2.0, 0.48), (1.5, 0.65)])
def test_a_frame_just_smaller_than_the_scale_tolerance_allows_is_a_scale_mismatch(scale_tolerance, factor):
    """Scaled by a factor just below ``1 / scale_tolerance``: a frame whose pair distances sit near
    the bound of the quick pass (half the pairs nearly the largest distance), and still a scale
    mismatch; the wild-sample check is off so that only the scale check decides."""
    _, reference = _two_clusters((15, 15), 0.002, seed=20)
    result = _screen(reference, reference[None] * factor, wild_factor=np.inf, scale_tolerance=scale_tolerance)
    np.testing.assert_array_equal(result.status, [motion.STATUS_SCALE])


def test_a_frame_whose_short_pairs_shrink_is_a_scale_mismatch_when_they_are_the_majority():
    """The median ratio decides, not a large minority of pairs at ratio 1: of the 121 point-anchor
    pairs of this layout (11 points, 3 and 8 in two clusters), 59 (the 11 self pairs and the pairs
    across the clusters) keep their length and 62 (within a cluster) shrink to 0.3."""
    centres, reference = _two_clusters((3, 8), 0.01, seed=1)
    frames = (centres + 0.3 * (reference - centres))[None]
    screen = frame_screen.FrameScreen(reference, np.ones(11, bool), wild_factor=np.inf)
    assert screen._self_pairs + screen._pair_distances.size == 121
    result = screen.screen(frames, np.ones((1, 11), bool))
    np.testing.assert_array_equal(result.status, [motion.STATUS_SCALE])


# --- step 4: collinear in the reference or in the frame, at the points left -------------------


@pytest.mark.parametrize("path", ["compiled", "numpy"])
def test_points_collinear_in_the_reference_are_degenerate_even_when_the_frame_spreads_them(path, monkeypatch):
    """Collinear in the reference at the frame's usable points (after dropping its wild samples) is
    degenerate, though the frame's own points are not collinear; a frame keeping a point off the
    line passes."""
    if path == "numpy":
        monkeypatch.setattr(frame_screen, "_compiled_screen", lambda: None)
    elif frame_screen._compiled_screen() is None:
        pytest.skip("the compiled screen needs numba (environment.txt)")
    rng = np.random.default_rng(3)
    reference = np.outer(np.linspace(-1, 1, 12), [0.1, 0.05, 0.02])
    reference[[3, 8]] += [[0.0, 0.08, -0.1], [0.05, -0.1, 0.0]]  # the two points off the line
    frames = np.repeat(reference[None], 5, axis=0) + 0.02 * rng.normal(size=(5, 12, 3))
    frames[0, [3, 8]] = np.nan  # both off-line points missing
    frames[1, 3] = np.nan  # one missing, the other wild
    frames[1, 8] += [3.0, 0.0, 0.0]
    frames[2, 8] += [3.0, 0.0, 0.0]  # one wild, one left off the line
    frames[3, 3] += [0.0, 3.0, 0.0]  # both wild
    frames[3, 8] += [3.0, 0.0, 0.0]
    frames[4] = reference + 1e-4 * rng.normal(size=(12, 3))
    result = _screen(reference, frames, wild_factor=1.0, scale_tolerance=np.inf)
    degenerate, wild = motion.STATUS_DEGENERATE, motion.STATUS_WILD
    np.testing.assert_array_equal(result.status, [degenerate, degenerate, wild, degenerate, ""])
    np.testing.assert_array_equal(np.flatnonzero(result.wild), [12 + 8, 24 + 8, 36 + 3, 36 + 8])
    # a reference on a line: a full frame spread about it is degenerate too
    line = np.outer(np.linspace(-1, 1, 12), [0.1, 0.05, 0.02])
    frames = line[None] + 0.02 * rng.normal(size=(1, 12, 3))
    result = _screen(line, frames, wild_factor=1.0, scale_tolerance=np.inf)
    np.testing.assert_array_equal(result.status, [degenerate])
    assert not result.wild.any()


@pytest.mark.parametrize("path", ["compiled", "numpy"])
def test_points_collinear_in_the_frame_are_degenerate_even_when_the_reference_spreads_them(path, monkeypatch):
    """The frame's own usable points on a line (after dropping its wild samples) are degenerate,
    whether the frame is full, misses points or lost a wild sample."""
    if path == "numpy":
        monkeypatch.setattr(frame_screen, "_compiled_screen", lambda: None)
    elif frame_screen._compiled_screen() is None:
        pytest.skip("the compiled screen needs numba (environment.txt)")
    rng = np.random.default_rng(4)
    line = np.outer(np.linspace(-1, 1, 12), [0.1, 0.05, 0.02])
    reference = line + 0.01 * rng.normal(size=line.shape)  # spread about the line
    frames = np.repeat(line[None], 4, axis=0)  # on it: changes of ~0.01, well below the size
    frames[1, 5] = np.nan  # not full
    frames[2, 5] += [0.0, 3.0, 0.0]  # a wild sample off the line; the rest on it
    frames[3] = reference + 1e-4 * rng.normal(size=(12, 3))
    result = _screen(reference, frames, wild_factor=1.0, scale_tolerance=np.inf)
    degenerate = motion.STATUS_DEGENERATE
    np.testing.assert_array_equal(result.status, [degenerate, degenerate, degenerate, ""])
    np.testing.assert_array_equal(np.flatnonzero(result.wild), [24 + 5])


@pytest.mark.parametrize("unit", [1.0, 1000.0, 1e-3])
def test_the_screen_gives_the_same_result_in_any_length_unit(unit):
    """The same frames and reference in metres, millimetres or kilometres get the same statuses
    and wild samples: the screen's limits are relative to the reference's size."""
    rng = np.random.default_rng(12)
    reference = rng.normal(scale=0.1, size=(30, 3))
    frames = np.repeat(reference[None], 3, axis=0) + 1e-6 * rng.normal(size=(3, 30, 3))
    frames[1, 9] += [0.02, 0.0, 0.0]  # a small wild sample (for wild_factor 0.01)
    frames[2] *= 2.5  # another scale
    expected = [("", motion.STATUS_WILD, motion.STATUS_SCALE), [39]]
    for wild_factor in (0.01, np.inf):
        result = _screen(reference * unit, frames * unit, wild_factor=wild_factor)
        status = list(expected[0]) if wild_factor < 1 else ["", "", motion.STATUS_SCALE]
        np.testing.assert_array_equal(result.status, status)
        np.testing.assert_array_equal(np.flatnonzero(result.wild), expected[1] if wild_factor < 1 else [])


def test_a_scale_tolerance_of_one_refuses_every_other_scale_without_a_warning():
    """scale_tolerance=1 allows no change of scale (its quick pass divides by 1 - 1/1 = 0 silently)."""
    rng = np.random.default_rng(14)
    reference = rng.normal(scale=0.1, size=(20, 3))
    frames = np.stack([reference * 1.01, reference * 0.99])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = _screen(reference, frames, wild_factor=np.inf, scale_tolerance=1.0)
    np.testing.assert_array_equal(result.status, [motion.STATUS_SCALE] * 2)
