"""The frame screen's quick pass changes nothing: statuses and usable points as the pairwise screen gives."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wcme import motion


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


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("wild_factor, scale_tolerance", [(1.0, 2.0), (0.2, 1.2), (np.inf, np.inf)])
def test_quick_pass_gives_the_pairwise_screens_result(seed, wild_factor, scale_tolerance, monkeypatch):
    reference, frames = _frames(np.random.default_rng(seed))
    finite = np.isfinite(reference).all(axis=1)
    usable = np.isfinite(frames).all(axis=2) & finite
    screen = motion.FrameScreen(reference, finite, wild_factor=wild_factor, scale_tolerance=scale_tolerance)
    quick = screen.screen(frames, usable)
    assert screen._quick_pass(frames, usable).sum() > 0  # the quick pass is taken on this data
    monkeypatch.setattr(screen, "_quick_pass", lambda frames, usable: np.zeros(len(frames), bool))
    pairwise = screen.screen(frames, usable)
    np.testing.assert_array_equal(quick.status, pairwise.status)
    np.testing.assert_array_equal(quick.usable, pairwise.usable)
    np.testing.assert_array_equal(quick.wild, pairwise.wild)


def test_quick_pass_never_passes_the_damaged_frames():
    reference, frames = _frames(np.random.default_rng(0))
    finite = np.isfinite(reference).all(axis=1)
    usable = np.isfinite(frames).all(axis=2) & finite
    passed = motion.FrameScreen(reference, finite)._quick_pass(frames, usable)
    assert not passed[[3, 5, 8, 11, 13, 17]].any()
    assert passed.sum() >= 20  # the frames of small noise
