"""The talking-face notebooks' tables: Fig. 5a's distances and pose errors, the brow-raise sweep,
Fig. 6's region levels and the level that noise alone gives.

The sequence is :mod:`wcme.talking_face`'s generated face, analysed by
:func:`wcme.deformation.analyse`; these functions turn the results into the
tables of ``fig05a_deformation_error`` and ``fig06_deformation_map``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from wcme import baselines, deformation, talking_face


def distance_table(
    summaries: Mapping[str, pd.DataFrame],
    pose_error: Mapping[str, np.ndarray],
    pauses: np.ndarray,
    speaking: np.ndarray,
    before: np.ndarray,
) -> pd.DataFrame:
    """Fig. 5a in numbers: per method (columns) the vertex distances [mm] and rotation errors [deg].

    Parameters
    ----------
    summaries : dict of name -> pandas.DataFrame
        :func:`wcme.deformation.frame_distance_summary` per method (``mean [m]``, ``max [m]``).
    pose_error : dict of name -> (F,) array, degrees
        The rotation error per frame, for the methods that estimate a pose (others get NaN).
    pauses, speaking, before : (F,) bool arrays
        The frames between words, within words, and before the first word.
    """
    return pd.DataFrame(
        {
            name: {
                "mean distance, all frames [mm]": summary["mean [m]"].mean() * 1e3,
                "max distance, all frames [mm]": summary["max [m]"].mean() * 1e3,
                "mean distance, pauses [mm]": summary["mean [m]"][pauses].mean() * 1e3,
                "mean distance, before speaking [mm]": summary["mean [m]"][before].mean() * 1e3,
                "rotation error, all frames [deg]": pose_error[name].mean() if name in pose_error else np.nan,
                "rotation error, pauses [deg]": pose_error[name][pauses].mean()
                if name in pose_error
                else np.nan,
                "rotation error, speaking [deg]": pose_error[name][speaking].mean()
                if name in pose_error
                else np.nan,
                "rotation error, max [deg]": pose_error[name].max() if name in pose_error else np.nan,
            }
            for name, summary in summaries.items()
        }
    )


def brow_raise_sweep(
    seed: int,
    brow_raises: Sequence[float],
    predefined_regions: Sequence[str],
    *,
    fps: float,
    noise: float,
    pause_residual: float,
) -> dict[str, dict[str, float]]:
    """The rotation error [deg] of a fit on the predefined regions, per largest brow raise [m].

    Each raise gets a fresh sequence from ``numpy.random.default_rng(seed)``, so only the
    brow raise differs between them. Keys are the raise in mm (``"2 mm"``); values the mean
    error over all frames and over the speaking frames.
    """
    sweep = {}
    for brow_raise in brow_raises:
        varied = talking_face.make_sequence(
            np.random.default_rng(seed),
            fps=fps,
            noise=noise,
            pause_residual=pause_residual,
            maxima=dict(brow_raise=brow_raise),
        )
        forehead_fit = baselines.fit_points(
            varied.reference, varied.frames, varied.face.mask(*predefined_regions)
        )
        error = varied.rotation_error_deg(forehead_fit)
        sweep[f"{brow_raise * 1e3:g} mm"] = {
            "all frames [deg]": error.mean(),
            "speaking [deg]": error[varied.speaking_mask()].mean(),
        }
    return sweep


def region_table(
    level: np.ndarray, true_level: np.ndarray, level_mm: np.ndarray, regions: Mapping[str, np.ndarray]
) -> pd.DataFrame:
    """Fig. 6 per region: vertices, mean and max level after WCME and in truth, and the mean distance [mm].

    ``level`` and ``true_level`` are normalised maps (N,), ``level_mm`` the unnormalised map
    in mm; sorted by the mean level, highest first.
    """
    measured = deformation.region_summary(level, regions)
    truth = deformation.region_summary(true_level, regions)
    in_mm = deformation.region_summary(level_mm, regions)
    return pd.DataFrame(
        {
            "vertices": measured["vertices"],
            "mean level": measured["mean"],
            "max level": measured["max"],
            "true mean level": truth["mean"],
            "true max level": truth["max"],
            "mean distance [mm]": in_mm["mean"],
        }
    ).sort_values("mean level", ascending=False)


def levels_by_statistic(
    compensated: np.ndarray,
    regions: Mapping[str, np.ndarray],
    statistics: Sequence[str] = deformation.STATISTICS,
) -> pd.DataFrame:
    """The mean normalised level per region (rows) when a vertex's distances are summed by each statistic."""
    table = {}
    for statistic in statistics:
        other = deformation.deformation_map(compensated, statistic=statistic)
        table[statistic] = deformation.region_summary(other, regions)["mean"]
    return pd.DataFrame(table)


def noise_only_levels(
    seed: int,
    n_draws: int,
    *,
    fps: float,
    noise: float,
    statistic: str,
    scale_mm: float,
    region: str = "forehead",
) -> np.ndarray:
    """The level ``region`` gets from noise alone: the face without deformation, ``n_draws`` noise draws.

    Draw ``d`` uses ``numpy.random.default_rng([seed, d])``; each level is the region's mean
    unnormalised map [mm] over ``scale_mm`` (the deformed face's largest level), so it reads
    on the same scale as the normalised map.
    """
    no_deformation = {name: 0.0 for name in talking_face.default_maxima()}
    levels = []
    for draw in range(n_draws):
        quiet = talking_face.make_sequence(
            np.random.default_rng([seed, draw]),
            fps=fps,
            noise=noise,
            pause_residual=0.0,
            maxima=no_deformation,
        )
        quiet_mm = (
            deformation.deformation_map(
                deformation.analyse(quiet).deformation, statistic=statistic, normalise=False
            )
            * 1e3
        )
        levels.append(float(quiet_mm[quiet.face.mask(region)].mean() / scale_mm))
    return np.array(levels)


def monte_carlo_p(observed: float, null_levels: np.ndarray) -> float:
    """One-sided Monte-Carlo p of ``observed`` against levels drawn under the null: (1 + #{>=}) / (1 + n)."""
    return (1 + int((null_levels >= observed).sum())) / (1 + len(null_levels))
