"""The whole-sequence study on real faces: its fits, the energy test's summary and the goals' verdicts."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from wcme.studies import real_sequence_study

from conftest import move, random_rigid, rotation_error_degrees


def test_fit_clip_runs_every_method_on_a_rigid_clip(rng):
    reference = rng.normal(scale=0.05, size=(20, 3))
    rotation, translation = random_rigid(rng, 12, max_degrees=5.0)
    points = move(reference, rotation, translation) + rng.normal(scale=1e-5, size=(12, 20, 3))
    points[0] = reference
    rotation[0], translation[0] = np.eye(3), 0.0
    capture = SimpleNamespace(points=points, marker_indices=lambda names: np.arange(len(names)))
    methods = {"sequence": dict(), "denoised": dict(method="denoised")}
    results = real_sequence_study.fit_clip(
        capture, methods, reference_frame=0, max_iterations=200, skull=("a", "b", "c", "d")
    )
    assert set(results) == {"wcme", "predefined", "all_points", "sequence", "denoised"}
    for name, result in results.items():
        assert rotation_error_degrees(result.rotation, rotation).max() < 0.05, name


def test_energy_test_summary_reads_the_test():
    test = SimpleNamespace(
        components=3,
        deforming=np.array([True, False, True, False]),
        statistic=np.array([10.0, 4.0, 8.0, np.nan]),
        cut=np.array([2.0, 2.0, 2.0, 2.0]),
    )
    summary = real_sequence_study.energy_test_summary(
        SimpleNamespace(outcome=SimpleNamespace(test=test, fallback="denoised"))
    )
    assert summary == {
        "components": 3,
        "markers below the cut": 2,
        "lowest statistic / cut": 2.0,
        "answered by denoised": True,
    }
    assert not real_sequence_study.energy_test_summary(
        SimpleNamespace(outcome=SimpleNamespace(test=test, fallback=None))
    )["answered by denoised"]


def fake_tables(sequence_jitter):
    """One marker clip and two GRID clips; the default's jitter on the marker clip is ``sequence_jitter``."""
    methods = ["wcme", "sequence", "denoised", "sequence_ar2", "sequence_floor", "predefined", "all_points"]
    jitter = {"wcme": 1.0, "sequence": sequence_jitter, "denoised": 0.5, "predefined": 0.2}
    summary = pd.DataFrame(
        [
            {
                "jitter [deg]": jitter.get(m, 0.3),
                "median angle [deg]": 0.5 if m == "wcme" else 0.4,
                "median markers used": 20.0,
                "collapsed frames": 0,
                "min markers used": 10,
            }
            for m in methods
        ],
        index=pd.MultiIndex.from_product([["jaw"], methods], names=["clip", "method"]),
    )
    energy = pd.DataFrame(
        {("jaw", "sequence"): {"lowest statistic / cut": 3.0, "answered by denoised": True}}
    ).T
    grid_methods = ["sequence", "denoised", "sequence_floor", "wcme", "mediapipe_procrustes", "all_points"]
    grid_mean = pd.DataFrame(
        {"jitter [deg]": 1.0, "mean distance [mm]": 1.0, "median landmarks used": 100.0}, index=grid_methods
    )
    grid_mean.loc["sequence", "jitter [deg]"] = 0.5
    grid_mean.loc["denoised", "jitter [deg]"] = 1.2
    jitter_by_clip = pd.DataFrame(
        {"sequence": [0.5, 2.0], "mediapipe_procrustes": [1.0, 1.0]}, index=["g1", "g2"]
    )
    return summary, energy, grid_mean, jitter_by_clip


@pytest.mark.parametrize(("sequence_jitter", "met"), [(0.3, True), (1.5, False)])
def test_headline_verdicts_follow_the_tables(sequence_jitter, met):
    summary, energy, grid_mean, jitter_by_clip = fake_tables(sequence_jitter)
    headline = real_sequence_study.sequence_headline(
        summary,
        energy,
        {"jaw": 2},
        grid_mean,
        jitter_by_clip,
        {"g1": True, "g2": False},
        clips=("jaw",),
        n_markers={"jaw": 41},
        grid_clips=("g1", "g2"),
        jitter_cutoff_hz=5.0,
        stretch_jitter_ratio=1.5,
        noise_order=2,
    )
    assert headline["jaw_jitter_below_wcme"] is met and headline["animface_goal_met"] is met
    assert headline["jaw_jitter_over_skull"] == pytest.approx(sequence_jitter / 0.2)
    assert headline["jaw_min_markers_over_floor_sequence"] == pytest.approx(10 / 5)  # 10 % of 41 -> 5
    assert headline["grid_jitter_ratio_sequence"] == 0.5 and headline["grid_goal_met_sequence"]
    assert headline["grid_jitter_ratio_denoised"] == pytest.approx(1.2)
    assert not headline["grid_goal_met_denoised"]
    assert headline["grid_clips_jitter_no_worse_sequence"] == 1 and headline["grid_fallbacks"] == 1
