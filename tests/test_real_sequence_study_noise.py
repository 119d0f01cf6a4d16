"""The noise-model diagnosis of the whole-sequence study: what it reports on white noise, where the
energy test's model holds, and on noise smoothed in time, where it does not."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from wcme import baselines
from wcme.studies import real_sequence_study

from conftest import random_rigid

NOISE = 0.0005


def _clip(smoothing, seed=7, n_points=40, n_frames=200, deforming=5):
    """Points moved rigidly, ``deforming`` of them by a slow wave, with white noise of level NOISE
    passed through an AR(1) filter of coefficient ``smoothing`` (0: white) and rescaled to NOISE."""
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    noise = signal.lfilter([1.0], [1.0, -smoothing], rng.normal(size=(n_frames, n_points, 3)), axis=0)
    noise *= NOISE / noise.std()
    shape = np.zeros((n_points, 3))
    shape[:deforming] = rng.normal(scale=0.005, size=(deforming, 3))
    wave = np.sin(np.linspace(0, 4 * np.pi, n_frames))[:, None, None]
    rotation, translation = random_rigid(rng, n_frames)
    shapes = reference + wave * shape + noise
    frames = np.einsum("fij,fnj->fni", rotation, shapes) + translation[:, None, :]
    rigid = np.arange(deforming, n_points)
    return reference, frames, baselines.fit_points(reference, frames, rigid), rigid


def test_on_white_noise_the_levels_agree_and_nothing_carries_over_to_the_next_frame():
    reference, frames, fit, rigid = _clip(0.0)
    found = real_sequence_study.noise_model_diagnosis(reference, frames, fit, points=rigid)
    assert found["components"] < found["components looked for"]
    assert found["test noise level [mm]"] == pytest.approx(1000 * NOISE, rel=0.1)
    assert found["frame-difference noise level [mm]"] == pytest.approx(1000 * NOISE, rel=0.1)
    assert abs(found["lag-1 autocorrelation"]) < 0.05
    assert found["points below the cut"] >= 30
    assert found["points' statistic / cut"] < 1
    assert found["points' rank by RMS"] >= 5  # the five deforming points have the largest RMS


def test_on_noise_smoothed_in_time_the_diagnosis_shows_what_the_test_cannot_see():
    """AR(1) noise of coefficient 0.95: every component looked for is above the threshold, the
    frame differences see a fraction of the noise level, what the leading components leave is
    correlated from frame to frame, and even the rigid points' statistics are beyond the cut."""
    reference, frames, fit, rigid = _clip(0.95)
    found = real_sequence_study.noise_model_diagnosis(reference, frames, fit, points=rigid)
    assert found["components"] == found["components looked for"]
    assert found["frame-difference noise level [mm]"] < 0.5 * 1000 * NOISE
    assert found["lag-1 autocorrelation"] > 0.3
    assert found["points' statistic / cut"] > 1
    assert "points' rank by statistic" in found


def test_without_points_the_diagnosis_reports_no_ranks():
    reference, frames, fit, _ = _clip(0.0, n_frames=60)
    found = real_sequence_study.noise_model_diagnosis(reference, frames, fit)
    assert not any(key.startswith("points'") for key in found)
    assert found["noise level max / min"] >= 1
