"""The talking-face notebooks' tables: Fig. 5a's distances, the brow-raise sweep, Fig. 6's levels and p."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from wcme.studies import talking_face_study


def test_distance_table_splits_frames_and_leaves_pose_free_methods_empty():
    summary = pd.DataFrame({"mean [m]": [1e-3, 2e-3, 3e-3, 4e-3], "max [m]": [2e-3, 4e-3, 6e-3, 8e-3]})
    pauses = np.array([True, False, True, False])
    before = np.array([True, False, False, False])
    table = talking_face_study.distance_table(
        {"WCME": summary, "truth": summary}, {"WCME": np.array([0.1, 0.2, 0.3, 0.4])}, pauses, ~pauses, before
    )
    assert table.loc["mean distance, all frames [mm]", "WCME"] == pytest.approx(2.5)
    assert table.loc["mean distance, pauses [mm]", "WCME"] == pytest.approx(2.0)
    assert table.loc["mean distance, before speaking [mm]", "WCME"] == pytest.approx(1.0)
    assert table.loc["rotation error, speaking [deg]", "WCME"] == pytest.approx(0.3)
    assert table.loc["rotation error, max [deg]", "WCME"] == pytest.approx(0.4)
    assert np.isnan(table.loc["rotation error, all frames [deg]", "truth"])


def test_a_larger_brow_raise_tilts_the_forehead_fit_more():
    sweep = talking_face_study.brow_raise_sweep(
        5, (0.0, 0.004), ("forehead",), fps=25, noise=0.0002, pause_residual=0.0
    )
    assert list(sweep) == ["0 mm", "4 mm"]
    assert sweep["4 mm"]["speaking [deg]"] > sweep["0 mm"]["speaking [deg]"]


def test_region_table_is_sorted_by_level():
    regions = {"a": np.array([True, True, False]), "b": np.array([False, False, True])}
    table = talking_face_study.region_table(
        np.array([0.1, 0.3, 1.0]), np.array([0.0, 0.0, 1.0]), np.array([1.0, 3.0, 10.0]), regions
    )
    assert list(table.index) == ["b", "a"]
    assert table.loc["a", "mean level"] == pytest.approx(0.2) and table.loc[
        "a", "max level"
    ] == pytest.approx(0.3)
    assert table.loc["a", "mean distance [mm]"] == pytest.approx(2.0) and table.loc["b", "vertices"] == 1


def test_levels_by_statistic_has_a_column_per_statistic(rng):
    compensated = rng.normal(scale=1e-3, size=(5, 4, 3))
    regions = {"left": np.array([True, True, False, False]), "right": np.array([False, False, True, True])}
    table = talking_face_study.levels_by_statistic(compensated, regions, ("mean", "max"))
    assert list(table.columns) == ["mean", "max"] and list(table.index) == ["left", "right"]
    assert ((table > 0) & (table <= 1)).all().all()


def test_monte_carlo_p_counts_the_null_draws_at_or_above():
    null = np.array([0.1, 0.2, 0.3, 0.4])
    assert talking_face_study.monte_carlo_p(0.35, null) == pytest.approx(2 / 5)
    assert talking_face_study.monte_carlo_p(1.0, null) == pytest.approx(1 / 5)  # the smallest p: 1 / (1 + n)
    assert talking_face_study.monte_carlo_p(0.0, null) == 1.0


def test_noise_only_levels_repeat_for_the_same_seed_and_scale_with_it():
    kwargs = dict(fps=25, noise=0.0002, statistic="mean")
    first = talking_face_study.noise_only_levels(5, 2, scale_mm=1.0, **kwargs)
    again = talking_face_study.noise_only_levels(5, 2, scale_mm=2.0, **kwargs)
    assert first.shape == (2,) and first[0] != first[1]
    np.testing.assert_allclose(again, first / 2)
    assert (first > 0).all()
