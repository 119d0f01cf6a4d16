"""The frame screen's quick pass changes nothing: statuses and usable points as the pairwise screen gives.

And its compiled path (:mod:`wcme._screen_kernel`, when numba imports) gives what its numpy path gives.
"""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import wcme
from wcme import motion, rigid
from wcme import screen as frame_screen

try:
    import numba  # noqa: F401

    PATHS = ["compiled", "numpy"]
except ImportError:  # the numpy path alone
    PATHS = ["numpy"]

needs_numba = pytest.mark.skipif("compiled" not in PATHS, reason="the compiled screen needs numba")


def _frames(rng, n_frames=60, n_points=80):
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    rotation = Rotation.random(n_frames, random_state=rng).as_matrix()
    frames = reference @ rotation.transpose(0, 2, 1) + rng.normal(scale=0.01, size=(n_frames, 1, 3))
    frames += rng.normal(scale=rng.choice([1e-4, 1e-2, 5e-2], size=(n_frames, 1, 1)), size=frames.shape)
    frames[3, 7] = 1e10  # a wild sample
    frames[5] *= 1000.0  # millimetres against metres
    frames[8] = 0.0  # a frame of zeros
    frames[11, :40] += 0.3  # half the points moved by more than the size
    frames[13, 2] = np.nan  # a missing point
    frames[17, 1:] = frames[17, :1]  # all points on one spot but the first
    return reference, frames


def _damaged(rng, n_points=80):
    """Reference and frames with every kind of damage, and point sets near and far from collinear."""
    reference, frames = _frames(rng, n_points=n_points)
    line = np.outer(rng.normal(size=n_points), [0.1, 0.05, 0.02])
    spreads = [1e-3, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 5e-7, 1e-7, 1e-8, 1e-10, 0.0]
    for k, spread in enumerate(spreads):  # spread ratios around rigid.DEGENERACY_RATIO
        frames[20 + k] = line + spread * rng.normal(scale=0.1, size=(n_points, 3))
        frames[40 + k] = frames[20 + k] + [1e3, -2e3, 5e2]  # the same far from the origin
    frames[31] = frames[30] * 1e-12  # tiny
    frames[32, :, 2] = 0.0  # flat (coplanar), not collinear
    frames[33, 2:] = np.nan  # fewer than 3 points
    frames[34] = np.nan  # no point
    frames[35, 0] = 1e99  # large, but below frame_screen.QUICK_PASS_BOUND
    frames[36, 0] = 2e100  # above it
    frames[37, 5, 1] = np.inf
    frames[38] += 1e5  # far from the origin
    frames[39, ::3] = frames[39, 0]  # a third of the points on one spot
    frames[52] *= 1.9  # just inside scale_tolerance = 2
    frames[53] *= 2.1  # just outside
    frames[54, :20] = np.nan  # not full, otherwise sound
    frames[55, 20:] = line[20:]  # not full after a missing point, partly on a line
    frames[55, :10] = np.nan
    return reference, frames


def _screen(reference, frames, **options):
    finite = np.isfinite(reference).all(axis=1)
    usable = motion.usable_points(frames, finite)
    return frame_screen.FrameScreen(reference, finite, **options).screen(frames, usable)


def _use(path, monkeypatch):
    """Make the screen take ``path``: "compiled" (the default when numba imports) or "numpy"."""
    if path == "numpy":
        monkeypatch.setattr(frame_screen, "_compiled_screen", lambda: None)
    assert (frame_screen._compiled_screen() is None) == (path == "numpy")


def _assert_same(a, b):
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.usable, b.usable)
    np.testing.assert_array_equal(a.wild, b.wild)


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("wild_factor, scale_tolerance", [(1.0, 2.0), (0.2, 1.2), (np.inf, np.inf)])
def test_quick_pass_gives_the_pairwise_screens_result(seed, wild_factor, scale_tolerance, path, monkeypatch):
    _use(path, monkeypatch)
    reference, frames = _frames(np.random.default_rng(seed))
    finite = np.isfinite(reference).all(axis=1)
    usable = np.isfinite(frames).all(axis=2) & finite
    screen = frame_screen.FrameScreen(
        reference, finite, wild_factor=wild_factor, scale_tolerance=scale_tolerance
    )
    quick = screen.screen(frames, usable)
    assert screen._quick_pass(frames, usable).sum() > 0  # the quick pass is taken on this data
    monkeypatch.setattr(
        screen, "_quick_pass", lambda frames, usable, measures=None: np.zeros(len(frames), bool)
    )
    pairwise = screen.screen(frames, usable)
    _assert_same(quick, pairwise)


@pytest.mark.parametrize("path", PATHS)
def test_quick_pass_never_passes_the_damaged_frames(path, monkeypatch):
    _use(path, monkeypatch)
    reference, frames = _frames(np.random.default_rng(0))
    finite = np.isfinite(reference).all(axis=1)
    usable = np.isfinite(frames).all(axis=2) & finite
    passed = frame_screen.FrameScreen(reference, finite)._quick_pass(frames, usable)
    assert not passed[[3, 5, 8, 11, 13, 17]].any()
    assert passed.sum() >= 20  # the frames of small noise


@needs_numba
@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize(
    "wild_factor, scale_tolerance", [(1.0, 2.0), (0.2, 1.2), (0.01, 1.05), (np.inf, np.inf)]
)
def test_the_compiled_and_numpy_screens_agree(seed, wild_factor, scale_tolerance, monkeypatch):
    reference, frames = _damaged(np.random.default_rng(seed))
    options = dict(wild_factor=wild_factor, scale_tolerance=scale_tolerance)
    compiled = _screen(reference, frames, **options)
    _use("numpy", monkeypatch)
    numpy_only = _screen(reference, frames, **options)
    _assert_same(compiled, numpy_only)
    if wild_factor == 1.0:  # the data holds every outcome
        assert set(compiled.status) == {"", *motion.FAILED_STATUSES, motion.STATUS_WILD}
    if wild_factor == np.inf:  # the frames near a line reach the spread ratio, on both sides of its threshold
        lines = np.r_[20:31, 40:51]
        flat = rigid.spread_ratio(frames[lines], np.ones(frames.shape[:2])[lines]) < rigid.DEGENERACY_RATIO
        np.testing.assert_array_equal(compiled.status[lines], np.where(flat, motion.STATUS_DEGENERATE, ""))
        assert 4 <= flat.sum() <= len(lines) - 4


@needs_numba
def test_the_compiled_screen_agrees_with_a_reference_with_missing_or_collinear_points(monkeypatch):
    rng = np.random.default_rng(7)
    reference, frames = _damaged(rng)
    cases = [reference.copy(), reference.copy()]
    cases[0][[0, 9, 40]] = np.nan  # frames are full only where they miss the same points
    frames[:, 9] = np.where(np.arange(len(frames))[:, None] % 2, np.nan, frames[:, 9])
    for spread in (1e-3, 1e-5, 1e-6, 1e-7):  # references spread around the threshold
        line = np.outer(rng.normal(size=reference.shape[0]), [0.1, 0.05, 0.02])
        cases.append(line + spread * rng.normal(scale=0.1, size=line.shape))
    last = []
    for case in cases:
        finite = np.isfinite(case).all(axis=1)
        moved = np.where(finite[:, None], case, 0.0) + rng.normal(scale=1e-4, size=frames.shape)
        sequence = np.concatenate([frames, moved[:20]])
        compiled = _screen(case, sequence)
        with monkeypatch.context() as patch:
            _use("numpy", patch)
            _assert_same(compiled, _screen(case, sequence))
        last.append(compiled.status[-1])
    assert last[2] == "" and last[-1] == motion.STATUS_DEGENERATE  # references spread 1e-3 and 1e-7


@pytest.mark.parametrize("path", PATHS)
def test_a_frame_left_on_a_line_by_a_dropped_wild_sample_is_degenerate(path, monkeypatch):
    """The spread ratios are those of the usable points after the wild samples are dropped."""
    _use(path, monkeypatch)
    rng = np.random.default_rng(0)
    reference = np.outer(np.linspace(-1, 1, 40), [0.1, 0.05, 0.02]) + 1e-9 * rng.normal(size=(40, 3))
    reference[7] = [0.0, 0.1, -0.05]  # the one point off the line
    frames = np.stack([reference + 1e-5 * rng.normal(size=reference.shape) for _ in range(4)])
    frames[1, 7] = 5.0  # a wild sample
    frames[2, 7] = np.nan
    screened = _screen(reference, frames)
    np.testing.assert_array_equal(
        screened.status, ["", motion.STATUS_DEGENERATE, motion.STATUS_DEGENERATE, ""]
    )
    np.testing.assert_array_equal(np.flatnonzero(screened.wild), [1 * 40 + 7])


@needs_numba
def test_the_compiled_measures_bound_what_numpy_computes():
    reference, frames = _damaged(np.random.default_rng(3))
    finite = np.isfinite(reference).all(axis=1)
    usable = motion.usable_points(frames, finite)
    screen = frame_screen.FrameScreen(reference, finite)
    measures = screen._measure(frames, usable)
    np.testing.assert_array_equal(measures.counts, usable.sum(axis=1))
    np.testing.assert_array_equal(measures.full, (usable == finite).all(axis=1) & (usable.sum(axis=1) >= 3))
    # the largest residual of the all-points fit, as rigid.kabsch and rigid.residual_norms give it
    # (where the rotation is well determined: not for points near a line)
    ratio = rigid.spread_ratio(np.where(usable[..., None], frames, 0.0), usable.astype(float))
    fitted = np.flatnonzero(np.isfinite(measures.largest) & (ratio > 0.01))
    assert fitted.size > 20 and not np.isfinite(measures.largest[36])  # 36: above QUICK_PASS_BOUND
    rotation, translation = rigid.kabsch(reference, frames[fitted], np.ones((fitted.size, len(reference))))
    largest = rigid.residual_norms(reference, frames[fitted], rotation, translation).max(axis=1)
    np.testing.assert_allclose(measures.largest[fitted], largest, rtol=1e-9, atol=1e-12 * screen.size)
    # a set shown not collinear has a spread ratio far above the threshold; every near one is not shown
    shown = measures.frame_spread
    assert (ratio[shown] >= frame_screen.CLEARLY_SPREAD * rigid.DEGENERACY_RATIO * (1 - 1e-6)).all()
    assert shown.sum() >= 25 and shown[20] and not shown[21:31].any()  # ratios 8e-4 and 9e-5 to 0
    assert not shown[40:51].any()  # (the same far from the origin)
    # the reference at the usable points of frames that are not full: one or 20 missing, 2 or no points left
    assert not measures.reference_spread[measures.full].any()
    np.testing.assert_array_equal(measures.reference_spread[[13, 54, 33, 34]], [True, True, False, False])


@needs_numba
def test_the_compiled_screen_leaves_sets_far_from_the_origin_to_numpy():
    rng = np.random.default_rng(11)
    reference = rng.normal(scale=0.1, size=(50, 3))
    frames = np.stack([reference + offset for offset in ([0.0, 0, 0], [10.0, 0, 0], [1e3, 0, 0])])
    finite = np.ones(50, bool)
    measures = frame_screen.FrameScreen(reference, finite)._measure(frames, np.ones((3, 50), bool))
    # about 100 RMS radii (kernel.FAR_FROM_ORIGIN) separate a shown set from one left to numpy
    np.testing.assert_array_equal(measures.frame_spread, [True, True, False])


def test_the_numpy_path_shows_no_set_spread_and_fits_as_before(monkeypatch):
    _use("numpy", monkeypatch)
    reference, frames = _frames(np.random.default_rng(2))
    finite = np.ones(len(reference), bool)
    usable = motion.usable_points(frames, finite)
    measures = frame_screen.FrameScreen(reference, finite)._measure(frames, usable)
    assert not measures.frame_spread.any() and not measures.reference_spread.any()
    full = np.flatnonzero(measures.full)
    points = frames[full][:, finite]  # (the very arrays of the quick pass before the compiled screen)
    rotation, translation = rigid.kabsch(reference[finite], points, np.ones(points.shape[:2]))
    largest = rigid.residual_norms(reference[finite], points, rotation, translation).max(axis=1)
    np.testing.assert_array_equal(measures.largest[full], largest)
    assert np.isinf(measures.largest[~measures.full]).all()


@pytest.mark.parametrize("path", PATHS)
def test_usable_points_are_the_finite_points_of_frame_and_reference(path, monkeypatch):
    _use(path, monkeypatch)
    rng = np.random.default_rng(5)
    frames = rng.normal(size=(6, 9, 3))
    frames[0, 1, 0] = np.nan
    frames[1, 2, 1] = np.inf
    frames[2, 3, 2] = -np.inf
    frames[3] = np.nan
    finite = np.ones(9, bool)
    finite[[4, 8]] = False
    expected = np.isfinite(frames).all(axis=2) & finite
    np.testing.assert_array_equal(motion.usable_points(frames, finite), expected)
    strided = np.repeat(frames, 2, axis=1)[:, ::2]  # not contiguous: numpy either way
    np.testing.assert_array_equal(motion.usable_points(strided, finite), expected)


def test_the_full_frames_reference_ratio_is_that_of_every_full_mask():
    """The ratio computed once in __init__ is bit for bit the one a batch of masks gets, anywhere in it."""
    reference, _ = _frames(np.random.default_rng(4), n_points=651)
    finite = np.ones(len(reference), bool)
    finite[[0, 100]] = False
    reference[~finite] = np.nan
    screen = frame_screen.FrameScreen(reference, finite)
    masks = np.tile(finite, (37, 1)).astype(float)
    masks[::5, 7] = 0.0  # other masks in between
    ratios = rigid.spread_ratio(screen.reference, masks)
    np.testing.assert_array_equal(ratios[masks[:, 7] > 0], screen._full_ratio)


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_the_screen_on_worker_threads_gives_the_serial_result(backend):
    reference, frames = _damaged(np.random.default_rng(9))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", motion.BadFrameWarning)
        serial = wcme.estimate(reference, frames, workers=1, backend=backend)
        threaded = wcme.estimate(reference, frames, workers=3, chunk_size=4, backend=backend)
    assert set(serial.status) >= {motion.STATUS_DEGENERATE, motion.STATUS_SCALE, motion.STATUS_WILD}
    for name in motion.PER_FRAME_FIELDS:
        np.testing.assert_array_equal(getattr(serial, name), getattr(threaded, name), err_msg=name)


def test_row_median_of_all_nan_rows_is_nan_without_a_warning():
    """The screen runs on worker threads, where warnings.catch_warnings cannot silence numpy's
    all-NaN warning reliably: the median must not raise it at all."""
    values = np.array([[1.0, 2.0, 3.0], [np.nan, 4.0, 6.0], [np.nan, np.nan, np.nan]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        median = frame_screen._row_nanmedian(values)
    np.testing.assert_array_equal(median[:2], [2.0, 5.0])
    assert np.isnan(median[2])
