"""The AnimFace marker study's tables and numbers on record, on small hand-made inputs."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from wcme import baselines
from wcme.studies import marker_study

from conftest import move, random_rigid

CLIPS = ("jaw", "cheeks")


def fake_capture(rng, n_frames=8, n_markers=6):
    points = rng.normal(scale=0.05, size=(n_frames, n_markers, 3))
    return SimpleNamespace(
        points=points,
        times=np.arange(n_frames) / 100.0,
        frame_rate=100.0,
        n_frames=n_frames,
        n_markers=n_markers,
        source="clip.c3d",
        missing=np.zeros((n_frames, n_markers), bool),
    )


def test_clip_overview_describes_each_capture(rng):
    overview = marker_study.clip_overview({clip: fake_capture(rng) for clip in CLIPS})
    assert list(overview.index) == list(CLIPS)
    assert overview.loc["jaw", "seconds"] == 0.08 and overview.loc["jaw", "markers"] == 6


def test_residual_per_frame_is_the_mean_over_markers_in_mm(rng):
    captures = {clip: fake_capture(rng) for clip in CLIPS}
    residuals = rng.uniform(size=(8, 6)) * 1e-3
    results = {
        clip: {
            m: SimpleNamespace(residuals=residuals * (i + 1))
            for i, m in enumerate(("wcme", "predefined", "all_points"))
        }
        for clip in CLIPS
    }
    table = marker_study.residual_per_frame(captures, results, CLIPS)
    np.testing.assert_allclose(table["jaw"]["predefined"], residuals.mean(axis=1) * 2000)
    assert list(table["cheeks"].index) == list(captures["cheeks"].times)


def test_map_table_names_the_most_deformed_markers():
    names = np.array(["a", "b", "c", "d", "e"])
    levels = {"jaw": np.array([0.1, 1.0, 0.5, 0.7, 0.0])}
    used = {"jaw": np.array([1.0, 0.0, 0.5, 0.5, 1.0])}
    table = marker_study.map_table(names, levels, used, np.array([0, 4]), ("jaw",))
    assert table.loc["jaw", "most deformed"] == "b, d, c"
    assert table.loc["jaw", "skull markers' mean level"] == 0.05
    assert table.loc["jaw", "skull markers' share used"] == 1.0
    assert table.loc["jaw", "other markers' share used"] == pytest.approx(1 / 3, abs=1e-3)


def test_reconstruction_errors_fall_with_more_shapes(rng):
    compensated = {clip: rng.normal(scale=1e-3, size=(10, 6, 3)) for clip in CLIPS}
    errors = marker_study.reconstruction_errors_mm(compensated, range(0, 11))
    assert list(errors.columns) == list(CLIPS)
    assert (errors.diff().dropna() <= 1e-12).all().all()
    assert errors.loc[10].max() == pytest.approx(0.0, abs=1e-9) and errors.loc[0].min() > 0.5


def test_jitter_sensitivity_tells_a_shaking_head_from_a_steady_one(rng):
    n_frames = 200
    drift = np.linspace(0, 5, n_frames)[:, None]
    steady = Rotation.from_euler("x", drift, degrees=True).as_matrix()
    shaky = Rotation.from_euler("x", drift + rng.normal(scale=0.5, size=(n_frames, 1)), degrees=True)
    results = {
        "jaw": {
            "steady": SimpleNamespace(pose=lambda: (steady, None)),
            "shaky": SimpleNamespace(pose=lambda: (shaky.as_matrix(), None)),
        }
    }
    captures = {"jaw": SimpleNamespace(frame_rate=100.0)}
    table = marker_study.jitter_sensitivity(captures, results, ("steady", "shaky"), ("jaw",), (2.0, 10.0))
    assert list(table.columns) == [("jaw", "2 Hz"), ("jaw", "10 Hz")]
    assert (table.loc["shaky"] > 10 * table.loc["steady"]).all()


def test_headline_reads_each_method_of_each_clip():
    methods = ["wcme", "wcme_min3", "wcme_no_floor", "predefined", "all_points"]
    columns = {
        "median angle [deg]": 1.0,
        "p95 angle [deg]": 2.0,
        "floor hits": 3,
        "min markers used": 4,
        "median markers used": 5.0,
        "collapsed frames": 0,
        "mean residual [mm]": 0.5,
        "jitter [deg]": 0.1,
    }
    rows = [{**columns, "collapsed frames": 7 if m == "wcme_no_floor" else 0} for m in methods]
    summary = pd.DataFrame(
        rows, index=pd.MultiIndex.from_product([["jaw"], methods], names=["clip", "method"])
    )
    errors = pd.DataFrame({"jaw": np.linspace(1.0, 0.1, 10)})
    headline = marker_study.marker_headline(
        summary,
        errors,
        {"jaw": 6},
        ("jaw",),
        jitter_cutoff_hz=5.0,
        collapse_degrees=10.0,
        low_min_rigid=3,
        threshold_mm=0.3,
    )
    assert headline["jaw_collapsed_frames_no_floor"] == 7 and headline["jaw_collapsed_frames_wcme"] == 0
    assert headline["jaw_error_k3_mm"] == errors.loc[3, "jaw"] and headline["jaw_first_k_below_0p3mm"] == 6
    assert headline["threshold_mm"] == 0.3 and headline["paper_error_k8_mm"] == 0.26


def test_compare_with_skull_measures_every_method_against_the_skull_fit(rng):

    reference = rng.normal(scale=0.05, size=(10, 3))
    rotation, translation = random_rigid(rng, 80, max_degrees=3.0)
    frames = move(reference, rotation, translation)
    results = {
        "jaw": {
            "predefined": baselines.fit_points(reference, frames, np.arange(5)),
            "all_points": baselines.fit_all_points(reference, frames),
        }
    }
    captures = {"jaw": SimpleNamespace(frame_rate=100.0), "unused": SimpleNamespace(frame_rate=1.0)}
    table = marker_study.compare_with_skull(results, captures, ("jaw",), cutoff_hz=5.0, collapse_degrees=10.0)
    assert list(table.index.names) == ["clip", "method"]
    assert table.loc[("jaw", "all_points"), "median angle [deg]"] < 1e-6
    assert table.loc[("jaw", "all_points"), "collapsed frames"] == 0
