"""The noise-model diagnosis of the whole-sequence study: what it reports on white noise, where the
energy test's model holds, and on noise smoothed in time, where it does not."""

from __future__ import annotations

import numpy as np
import pandas as pd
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


def test_the_quietest_points_rank_lowest_by_their_frame_difference_noise():
    """Five rigid points with less noise than the others: by the frame-difference level, as by
    their RMS, they are the five lowest (ranks 0-4, median 2)."""
    reference, frames, _, rigid = _clip(0.0)
    rng = np.random.default_rng(1)
    quiet = np.arange(35, 40)
    exact = baselines.fit_points(reference, frames, rigid)
    frames = frames.copy()
    frames[:, quiet] += rng.normal(scale=NOISE, size=(frames.shape[0], 5, 3))  # the others get more
    others = np.setdiff1d(np.arange(40), quiet)
    frames[:, others] += rng.normal(scale=2 * NOISE, size=(frames.shape[0], others.size, 3))
    found = real_sequence_study.noise_model_diagnosis(reference, frames, exact, points=quiet)
    assert found["points' rank by frame-difference noise"] == 2
    assert found["points' rank by RMS"] == 2


def test_the_record_of_the_diagnosis_names_every_clip_and_quantity():
    table = pd.DataFrame(
        {
            "jaw": {column: 2.0 for column in real_sequence_study.DIAGNOSIS_KEYS},
            "cheeks": {column: 3.0 for column in real_sequence_study.DIAGNOSIS_KEYS},
        }
    ).T
    table.loc["cheeks", "test noise level [mm]"] = 0.6
    table.loc["cheeks", "frame-difference noise level [mm]"] = 0.2
    record = real_sequence_study.diagnosis_headline(table)
    assert set(record) == {
        f"{clip}_{key}"
        for clip in ("jaw", "cheeks")
        for key in (*real_sequence_study.DIAGNOSIS_KEYS.values(), "noise_level_ratio")
    }
    assert record["cheeks_noise_level_ratio"] == pytest.approx(3.0)
    assert record["jaw_noise_components"] == 2 and isinstance(record["jaw_noise_components"], int)
    assert isinstance(record["jaw_noise_lag1"], float)
