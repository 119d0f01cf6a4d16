"""The real-speech study's summaries: on small hand-made analyses, and on one real clip against the record."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from wcme import datasets, facemesh, measurements, workbook
from wcme.studies import speech_study


def fake_analysis(rng, n_frames=10, n_points=6):
    """A stand-in for :class:`wcme.facemesh.ClipAnalysis` with the fields the summaries read."""
    used = np.array([6, 6, 5, 3, 2, 2, 3, 5, 6, 6])[:n_frames]
    lips = np.array([1.0, 1.0, 2.0, 8.0, 10.0, 9.0, 7.0, 2.0, 1.0, 1.0])[:n_frames] * 1e-3
    wcme_result = SimpleNamespace(
        n_rigid=used,
        converged=np.ones(n_frames, bool),
        floor_hit=np.array([False] * (n_frames - 1) + [True]),
        weights=rng.uniform(size=(n_frames, n_points)),
        rigid=rng.uniform(size=(n_frames, n_points)) > 0.5,
        residuals=np.full((n_frames, n_points), 2e-3),
    )
    shift = np.zeros((n_frames, n_points, 3))
    shift[..., 0] = 1e-3
    return SimpleNamespace(
        results={"wcme": wcme_result},
        lip_opening=lips,
        reference_index=0,
        deformation={"wcme": shift, "mediapipe_procrustes": 2 * shift, "all_points": 3 * shift},
        still=np.arange(n_frames) < 4,
        rest_noise=np.tile([3e-3, 4e-3, 1e-3], (n_points, 1)),
        reference=rng.normal(size=(n_points, 3)),
        clip=SimpleNamespace(name="clip"),
    )


def test_used_summary_counts_the_extremes_of_the_lips(rng):
    summary = speech_study.used_summary(fake_analysis(rng), peak_share=0.2)
    assert summary["min used"] == 2 and summary["median used"] == 5.0
    assert summary["used, widest lips"] == 2.0  # the two widest openings (10, 9 mm) use 2 each
    assert summary["used, narrowest lips"] == 6.0
    assert summary["median change per frame"] == 1.0
    assert summary["floor hits"] == 1 and summary["converged"]
    assert summary["mean distance WCME [mm]"] == pytest.approx(1.0)
    assert summary["mean distance all [mm]"] == pytest.approx(3.0)


def test_fewer_points_at_wide_lips_is_a_negative_correlation(rng):
    correlation = speech_study.used_lips_correlation({"a": fake_analysis(rng)})
    assert correlation["a"] < -0.9
    flipped = fake_analysis(rng)
    flipped.lip_opening = -flipped.lip_opening
    assert speech_study.used_lips_correlation({"b": flipped})["b"] > 0.9


def test_noise_summary_per_axis_and_region(rng):
    regions = {"left": np.array([True, True, True, False, False, False]), "right": np.arange(6) >= 3}
    row = speech_study.noise_summary(fake_analysis(rng), regions)
    assert row["still frames"] == 4
    assert row["x, y per axis [mm]"] == pytest.approx(np.sqrt((9 + 16) / 2))
    assert row["depth z [mm]"] == pytest.approx(1.0)
    assert row["left [mm]"] == pytest.approx(np.sqrt(26)) == row["right [mm]"]


def test_floors_read_the_jitter_of_the_clip(rng):
    analysis = fake_analysis(rng)
    pose = pd.DataFrame(
        {"jitter [deg]": [0.1, 0.2, 0.3]},
        index=pd.MultiIndex.from_tuples(
            [("clip", "wcme"), ("clip", "mediapipe_procrustes"), ("clip", "all_points")],
            names=["clip", "method"],
        ),
    )
    weights = np.array([0.0, 0.0, 1.0, 1.0, 1.0, 0.0])
    row = speech_study.floors(analysis, pose, weights)
    assert (row["jitter WCME [deg]"], row["jitter all [deg]"]) == (0.1, 0.3)
    assert row["rest residual WCME [mm]"] == pytest.approx(2.0)
    # fewer points carry the same noise: a higher floor than on all of them
    assert row["floor MediaPipe-33 [deg]"] > row["floor all [deg]"] > 0


def test_reliance_shares_sum_to_one(rng):
    analyses = {"a": fake_analysis(rng), "b": fake_analysis(rng)}
    regions = {"top": np.arange(6) < 2, "bottom": np.arange(6) >= 2}
    weights = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 2.0])
    reliance, on_kept, kept_often = speech_study.weight_reliance(analyses, regions, weights)
    np.testing.assert_allclose(reliance.sum(axis=0), 1.0)
    assert reliance.loc["top", "MediaPipe-33"] == pytest.approx(0.5)
    assert reliance.loc["top", "all landmarks"] == pytest.approx(2 / 6)
    assert on_kept == pytest.approx(weights[kept_often >= 0.5].sum() / 4)


# --------------------------------------------------------------------------- one real clip


@pytest.fixture(scope="module")
def one_clip():
    reason = datasets.missing_reason("grid-mediapipe")
    if reason is not None:
        pytest.skip(reason)
    if "real_grid_speech" not in measurements.load():
        pytest.skip("no recorded real_grid_speech measurements; run python3 tasks.py figures")
    name = datasets.GRID_CLIPS[0]
    geometry = facemesh.load_geometry()
    clips = {name: facemesh.load_clip(name)}
    options = dict(
        reference_rule="lips_closed", max_iterations=2000, still_max_step_m=0.0005, still_min_run=6
    )
    return name, geometry, clips, speech_study.analyse_clips(clips, geometry, **options)


def test_one_clip_reproduces_its_recorded_numbers(one_clip):
    name, geometry, clips, analyses = one_clip
    regions = facemesh.mesh_regions(geometry)
    fig5 = pd.DataFrame({n: speech_study.used_summary(a, 0.2) for n, a in analyses.items()}).T
    per_clip = speech_study.per_clip_record(
        [name],
        fig5=fig5,
        correlation=speech_study.used_lips_correlation(analyses),
        levels=speech_study.level_table({"3-D": analyses}, regions),
        errors_mm=speech_study.reconstruction_errors_mm(analyses, range(0, 31)),
        first_below=speech_study.first_k_below(analyses, 0.3),
        pose=speech_study.compare_poses(analyses, 5.0),
        noise_table=pd.DataFrame({n: speech_study.noise_summary(a, regions) for n, a in analyses.items()}).T,
    )
    recorded = measurements.load()["real_grid_speech"]["per_clip"][name]
    assert workbook.rounded(per_clip[name]) == workbook.rounded(recorded)


def test_overview_and_first_steps_of_a_real_clip(one_clip):
    name, geometry, clips, analyses = one_clip
    overview = speech_study.clip_overview(clips)
    assert overview.loc[name, "frames"] == 75 and overview.loc[name, "sentence"] == clips[name].sentence
    steps = speech_study.first_steps_mm(analyses[name], facemesh.mesh_regions(geometry))
    assert set(steps) == {
        f"{r}: {k}" for r in ("forehead", "outline", "mouth") for k in ("0 -> 1 [mm]", "median step [mm]")
    }
    assert all(value > 0 for value in steps.values())
