"""The whole-sequence methods on real faces: the fits, tables and numbers of ``beyond_sequence_real``.

:func:`wcme.estimate_sequence` chooses the rigid points from a whole clip;
this module runs it beside per-frame WCME and the fixed-set fits on the
AnimFace marker clips and the GRID face-mesh clips, and condenses the
results into the notebook's tables and its numbers on record.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

import wcme
from wcme import baselines, deformation, facemesh, headpose, plotting
from wcme.motion import resolve_count

#: The notebook's closing "what we found", filled in from its recorded numbers.
FINDINGS = """
* **AnimFace jitter above {jitter_cutoff_hz:g} Hz** (RMS, degrees), default / `"denoised"` /
  per-frame WCME / skull markers: jaw {jaw_jitter_sequence_deg:.3g} / \
{jaw_jitter_sequence_denoised_deg:.3g} /
  {jaw_jitter_wcme_deg:.3g} / {jaw_jitter_skull_deg:.3g}, cheeks {cheeks_jitter_sequence_deg:.3g} /
  {cheeks_jitter_sequence_denoised_deg:.3g} / {cheeks_jitter_wcme_deg:.3g} / {cheeks_jitter_skull_deg:.3g},
  eyebrows {eyebrows_jitter_sequence_deg:.3g} / {eyebrows_jitter_sequence_denoised_deg:.3g} /
  {eyebrows_jitter_wcme_deg:.3g} / {eyebrows_jitter_skull_deg:.3g}. Below per-frame WCME's (jaw, cheeks,
  eyebrows): {jaw_jitter_below_wcme}, {cheeks_jitter_below_wcme}, {eyebrows_jitter_below_wcme}
  (`"denoised"`: {jaw_jitter_below_wcme_denoised}, {cheeks_jitter_below_wcme_denoised},
  {eyebrows_jitter_below_wcme_denoised}). Stretch, within {stretch_jitter_ratio:g}x the skull fit's:
  worst ratio {animface_worst_jitter_over_skull:.2f}, met: {animface_stretch_met} (`"denoised"`
  {animface_worst_jitter_over_skull_denoised:.2f}, {animface_stretch_met_denoised}).
* **AnimFace agreement with the skull fit** (median angle, degrees), default / `"denoised"` / per-frame
  WCME: jaw {jaw_median_angle_sequence_deg:.3g} / {jaw_median_angle_sequence_denoised_deg:.3g} /
  {jaw_median_angle_wcme_deg:.3g}, cheeks {cheeks_median_angle_sequence_deg:.3g} /
  {cheeks_median_angle_sequence_denoised_deg:.3g} / {cheeks_median_angle_wcme_deg:.3g}, eyebrows
  {eyebrows_median_angle_sequence_deg:.3g} / {eyebrows_median_angle_sequence_denoised_deg:.3g} /
  {eyebrows_median_angle_wcme_deg:.3g}; below per-frame WCME's: {jaw_angle_below_wcme},
  {cheeks_angle_below_wcme}, {eyebrows_angle_below_wcme} (`"denoised"`: {jaw_angle_below_wcme_denoised},
  {cheeks_angle_below_wcme_denoised}, {eyebrows_angle_below_wcme_denoised}). Both AnimFace goals met by \
the default:
  {animface_goal_met}; by `"denoised"`: {animface_goal_met_denoised}.
* **Why the energy test cannot choose here**: its noise model (white noise, independent from
  frame to frame and from marker to marker) does not hold on these markers. The lowest statistic
  of any marker is {jaw_lowest_statistic_over_cut:.3g}x (jaw), {cheeks_lowest_statistic_over_cut:.3g}x
  (cheeks) and {eyebrows_lowest_statistic_over_cut:.3g}x (eyebrows) the cut, so no marker passes it
  and the default answers with `"denoised"` (jaw, cheeks, eyebrows: {jaw_fallback},
  {cheeks_fallback}, {eyebrows_fallback}). Its own choice, the floor's markers with the lowest
  statistics (`on_rejection="floor"`), is a fixed set, hence a low jitter \
({jaw_jitter_sequence_floor_deg:.3g},
  {cheeks_jitter_sequence_floor_deg:.3g}, {eyebrows_jitter_sequence_floor_deg:.3g}), but of these
  markers {jaw_skull_markers_kept}, {cheeks_skull_markers_kept} and {eyebrows_skull_markers_kept}
  are skull markers, and its median angles to the skull fit are {jaw_median_angle_sequence_floor_deg:.3g},
  {cheeks_median_angle_sequence_floor_deg:.3g} and {eyebrows_median_angle_sequence_floor_deg:.3g}; an
  AR({noise_order}) noise model gives {jaw_median_angle_sequence_ar_deg:.3g},
  {cheeks_median_angle_sequence_ar_deg:.3g} and {eyebrows_median_angle_sequence_ar_deg:.3g}. Choosing
  per segment (rigid in the pauses, moving in the words) would not change this: the lowest
  statistic is far beyond the cut on whole clips. With no ground truth the skull fit is a
  reference, not the truth.
* **Why the noise model fails on these markers**, checked under the skull-marker fit, where the
  skull markers are as rigid as the data make them (jaw, cheeks, eyebrows): every temporal component
  looked for is above the threshold ({jaw_noise_components}, {cheeks_noise_components} and
  {eyebrows_noise_components} of {jaw_noise_components_looked_for}), so the spectrum never reaches a
  noise floor; the test's noise level ({jaw_noise_level_test_mm:.2g}, {cheeks_noise_level_test_mm:.2g},
  {eyebrows_noise_level_test_mm:.2g} mm) is {jaw_noise_level_ratio:.2g}x, {cheeks_noise_level_ratio:.2g}x
  and {eyebrows_noise_level_ratio:.2g}x the level the frame-to-frame differences give
  ({jaw_noise_level_difference_mm:.2g}, {cheeks_noise_level_difference_mm:.2g},
  {eyebrows_noise_level_difference_mm:.2g} mm, the median over the markers); and what the leading
  components leave is correlated from one frame to the next (autocorrelation at one frame's lag
  {jaw_noise_lag1:.2f}, {cheeks_noise_lag1:.2f}, {eyebrows_noise_lag1:.2f}): the markers drift slowly
  against one another, which is no white noise. The skull markers' median statistic is
  {jaw_skull_statistic_over_cut:.2g}x, {cheeks_skull_statistic_over_cut:.2g}x and
  {eyebrows_skull_statistic_over_cut:.2g}x the cut; by their RMS they rank
  {jaw_skull_rank_by_rms:.0f}, {cheeks_skull_rank_by_rms:.0f} and {eyebrows_skull_rank_by_rms:.0f}
  (median, counted from the lowest, of {jaw_n_markers}), by the statistic only
  {jaw_skull_rank_by_statistic:.0f},
  {cheeks_skull_rank_by_statistic:.0f} and {eyebrows_skull_rank_by_statistic:.0f}, and by their
  frame-to-frame noise {jaw_skull_rank_by_difference_noise:.0f},
  {cheeks_skull_rank_by_difference_noise:.0f} and {eyebrows_skull_rank_by_difference_noise:.0f}: the
  statistic divides each marker's slow energy by its own fast noise.
* **GRID speech** (means over {grid_n_clips} clips): jitter default {grid_jitter_sequence_deg:.3g}°,
  `"denoised"` {grid_jitter_denoised_deg:.3g}°, per-frame WCME {grid_jitter_wcme_deg:.3g}°, MediaPipe's
  weights {grid_jitter_mediapipe_procrustes_deg:.3g}°, all landmarks {grid_jitter_all_points_deg:.3g}°;
  mean distance left {grid_distance_sequence_mm:.3g} / {grid_distance_denoised_mm:.3g} /
  {grid_distance_wcme_mm:.3g} / {grid_distance_mediapipe_procrustes_mm:.3g} /
  {grid_distance_all_points_mm:.3g} mm. Ratios to MediaPipe's, default: jitter
  {grid_jitter_ratio_sequence:.3g}, distance {grid_distance_ratio_sequence:.3g} (met:
  {grid_goal_met_sequence}; jitter no worse on {grid_clips_jitter_no_worse_sequence} of {grid_n_clips}
  clips); `"denoised"`: {grid_jitter_ratio_denoised:.3g}, {grid_distance_ratio_denoised:.3g} (met:
  {grid_goal_met_denoised}). On {grid_fallbacks} of {grid_n_clips} clips no landmark passes the cut
  and the default answers with `"denoised"`; the test's own floor choice
  ({grid_median_landmarks_sequence_floor:.3g} landmarks) gives jitter
  {grid_jitter_sequence_floor_deg:.3g}° and distance {grid_distance_sequence_floor_mm:.3g} mm.
* **No collapse**: {jaw_collapsed_frames_sequence}, {cheeks_collapsed_frames_sequence} and
  {eyebrows_collapsed_frames_sequence} frames more than {collapse_degrees:g}° from the skull fit; the \
fewest markers used
  are {jaw_min_markers_over_floor_sequence:.2g}x, {cheeks_min_markers_over_floor_sequence:.2g}x and
  {eyebrows_min_markers_over_floor_sequence:.2g}x the floor.
"""


def fit_clip(
    capture,
    sequence_methods: Mapping[str, dict],
    *,
    reference_frame: int,
    max_iterations: int,
    skull: Sequence[str],
) -> dict:
    """Every method on one marker clip, ``{method name: result}``, fitted onto frame ``reference_frame``.

    Per-frame WCME, the skull markers (``"predefined"``), all markers, and one
    :func:`wcme.estimate_sequence` per entry of ``sequence_methods`` (name: its options).
    """
    reference = capture.points[reference_frame]
    results = {
        "wcme": wcme.estimate(reference, capture.points, max_iterations=max_iterations),
        "predefined": baselines.fit_points(reference, capture.points, capture.marker_indices(skull)),
        "all_points": baselines.fit_all_points(reference, capture.points),
    }
    for name, options in sequence_methods.items():
        results[name] = wcme.estimate_sequence(
            reference, capture.points, max_iterations=max_iterations, **options
        )
    return results


def energy_test_summary(result) -> dict:
    """What the energy test of one :func:`wcme.estimate_sequence` result saw.

    The temporal components above the noise threshold, the points below the cut,
    the lowest statistic over the median cut, and whether the default answered
    with ``method="denoised"``.
    """
    test = result.outcome.test
    return {
        "components": test.components,
        "markers below the cut": int((~test.deforming).sum()),
        "lowest statistic / cut": float(np.nanmin(test.statistic) / np.nanmedian(test.cut)),
        "answered by denoised": result.outcome.fallback == "denoised",
    }


def plot_jitter_and_agreement(
    summary: pd.DataFrame,
    shown: Sequence[str],
    clips: Sequence[str],
    labels: Mapping[str, str],
    jitter_cutoff_hz: float,
) -> Figure:
    """Per clip and method: the head pose's jitter (top, log) and median angle to the skull fit (bottom)."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 7))
    for ax, column, scale, title in (
        (axes[0], "jitter [deg]", "log", f"Jitter of the head pose above {jitter_cutoff_hz:g} Hz"),
        (axes[1], "median angle [deg]", "linear", "Median angle to the skull-marker fit"),
    ):
        table = summary[column].unstack("method")[list(shown)].loc[list(clips)].rename(columns=labels)
        table.plot.bar(ax=ax, rot=0, logy=scale == "log", legend=ax is axes[0])
        plotting.decorate(ax, title=title, xlabel="clip", ylabel=column, legend=False)
    axes[0].legend(ncols=3, fontsize=8)
    fig.text(0.01, 0.0, "Data: AnimFace, Miguel Ramos Carretero, CC BY-SA 4.0", fontsize=8)
    fig.tight_layout()
    return fig


def grid_comparison(
    geometry: facemesh.FaceGeometry,
    clip_names: Sequence[str],
    sequence_methods: Mapping[str, dict],
    *,
    eye_corner_distance_m: float,
    reference_rule: str,
    max_iterations: int,
    jitter_cutoff_hz: float,
) -> tuple[pd.DataFrame, dict[str, bool]]:
    """Every method on every GRID clip: jitter, mean landmark distance left [mm], landmarks used.

    Per clip, :func:`wcme.facemesh.analyse_clip`'s three fits and one
    :func:`wcme.estimate_sequence` per entry of ``sequence_methods``, all onto the
    clip's reference frame.

    Returns
    -------
    table : pandas.DataFrame
        Indexed by (clip, method): ``jitter [deg]`` (above ``jitter_cutoff_hz``),
        ``mean distance [mm]`` and ``median landmarks used``.
    fallback : dict
        Per clip, whether the default sequence method answered with ``method="denoised"``.
    """
    grid_rows, grid_fallback = [], {}
    for name in clip_names:
        clip = facemesh.load_clip(name, eye_corner_distance_m=eye_corner_distance_m)
        analysis = facemesh.analyse_clip(
            clip, geometry, reference_rule=reference_rule, max_iterations=max_iterations
        )
        points = np.array(clip.mesh_points, float)
        grid_results = dict(analysis.results)
        for method_name, options in sequence_methods.items():
            grid_results[method_name] = wcme.estimate_sequence(
                analysis.reference, points, max_iterations=max_iterations, **options
            )
        grid_fallback[name] = grid_results["sequence"].outcome.fallback == "denoised"
        pose = headpose.compare_methods(
            grid_results, clip.capture.frame_rate, against="mediapipe_procrustes", cutoff_hz=jitter_cutoff_hz
        )
        for method_name, result in grid_results.items():
            left = deformation.compensated_deformation(analysis.reference, points, result)
            grid_rows.append(
                {
                    "clip": name,
                    "method": method_name,
                    "jitter [deg]": pose.loc[method_name, "jitter [deg]"],
                    "mean distance [mm]": 1000 * float(np.nanmean(deformation.vertex_distances(left))),
                    "median landmarks used": pose.loc[method_name, "median markers used"],
                }
            )
    return pd.DataFrame(grid_rows).set_index(["clip", "method"]), grid_fallback


def sequence_headline(
    summary: pd.DataFrame,
    energy_tests: pd.DataFrame,
    skull_kept: Mapping[str, int],
    grid_mean: pd.DataFrame,
    jitter_by_clip: pd.DataFrame,
    grid_fallback: Mapping[str, bool],
    *,
    clips: Sequence[str],
    n_markers: Mapping[str, int],
    grid_clips: Sequence[str],
    jitter_cutoff_hz: float,
    stretch_jitter_ratio: float,
    noise_order: int,
) -> dict:
    """The notebook's numbers on record, and the goals' verdicts, from its tables.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`wcme.headpose.compare_clips` of the marker clips, by (clip, method).
    energy_tests : pandas.DataFrame
        :func:`energy_test_summary` by (clip, method).
    skull_kept : dict
        Per marker clip, the skull markers among the floor choice's markers.
    grid_mean, jitter_by_clip : pandas.DataFrame
        :func:`grid_comparison`'s table averaged over the clips per method, and its
        jitter per clip (rows) and method (columns).
    grid_fallback : dict
        :func:`grid_comparison`'s fallbacks.
    clips, n_markers, grid_clips
        The marker clips, their marker counts (for the floor) and the GRID clips.
    jitter_cutoff_hz, stretch_jitter_ratio, noise_order
        The study's parameters, recorded as used; ``noise_order`` names the
        ``sequence_ar<order>`` method.
    """
    headline = {}
    for clip in clips:
        rows = summary.loc[clip]
        floor = resolve_count(0.1, np.array([n_markers[clip]]), "min_rigid")[0]
        for method in ("sequence", "denoised"):
            suffix = "" if method == "sequence" else "_denoised"
            headline.update(
                {
                    f"{clip}_jitter_sequence{suffix}_deg": rows.loc[method, "jitter [deg]"],
                    f"{clip}_median_angle_sequence{suffix}_deg": rows.loc[method, "median angle [deg]"],
                    f"{clip}_median_markers_sequence{suffix}": rows.loc[method, "median markers used"],
                    f"{clip}_jitter_below_wcme{suffix}": bool(
                        rows.loc[method, "jitter [deg]"] < rows.loc["wcme", "jitter [deg]"]
                    ),
                    f"{clip}_angle_below_wcme{suffix}": bool(
                        rows.loc[method, "median angle [deg]"] < rows.loc["wcme", "median angle [deg]"]
                    ),
                    f"{clip}_jitter_over_skull{suffix}": float(
                        rows.loc[method, "jitter [deg]"] / rows.loc["predefined", "jitter [deg]"]
                    ),
                }
            )
        headline.update(
            {
                f"{clip}_jitter_wcme_deg": rows.loc["wcme", "jitter [deg]"],
                f"{clip}_jitter_skull_deg": rows.loc["predefined", "jitter [deg]"],
                f"{clip}_median_angle_wcme_deg": rows.loc["wcme", "median angle [deg]"],
                f"{clip}_median_markers_wcme": rows.loc["wcme", "median markers used"],
                f"{clip}_collapsed_frames_sequence": int(rows.loc["sequence", "collapsed frames"]),
                f"{clip}_min_markers_over_floor_sequence": float(
                    rows.loc["sequence", "min markers used"] / floor
                ),
                f"{clip}_jitter_sequence_ar_deg": rows.loc[f"sequence_ar{noise_order}", "jitter [deg]"],
                f"{clip}_median_angle_sequence_ar_deg": rows.loc[
                    f"sequence_ar{noise_order}", "median angle [deg]"
                ],
                f"{clip}_skull_markers_kept": skull_kept[clip],
                f"{clip}_fallback": bool(energy_tests.loc[(clip, "sequence"), "answered by denoised"]),
                f"{clip}_jitter_sequence_floor_deg": rows.loc["sequence_floor", "jitter [deg]"],
                f"{clip}_median_angle_sequence_floor_deg": rows.loc["sequence_floor", "median angle [deg]"],
                f"{clip}_lowest_statistic_over_cut": float(
                    energy_tests.loc[(clip, "sequence"), "lowest statistic / cut"]
                ),
            }
        )
    for suffix in ("", "_denoised"):
        headline[f"animface_goal_met{suffix}"] = bool(
            all(
                headline[f"{c}_jitter_below_wcme{suffix}"] and headline[f"{c}_angle_below_wcme{suffix}"]
                for c in clips
            )
        )
        headline[f"animface_worst_jitter_over_skull{suffix}"] = max(
            headline[f"{c}_jitter_over_skull{suffix}"] for c in clips
        )
        headline[f"animface_stretch_met{suffix}"] = bool(
            headline[f"animface_worst_jitter_over_skull{suffix}"] <= stretch_jitter_ratio
        )
    for method in ("sequence", "denoised", "sequence_floor", "wcme", "mediapipe_procrustes", "all_points"):
        headline[f"grid_jitter_{method}_deg"] = float(grid_mean.loc[method, "jitter [deg]"])
        headline[f"grid_distance_{method}_mm"] = float(grid_mean.loc[method, "mean distance [mm]"])
    for method in ("sequence", "denoised"):
        headline[f"grid_jitter_ratio_{method}"] = (
            headline[f"grid_jitter_{method}_deg"] / headline["grid_jitter_mediapipe_procrustes_deg"]
        )
        headline[f"grid_distance_ratio_{method}"] = (
            headline[f"grid_distance_{method}_mm"] / headline["grid_distance_mediapipe_procrustes_mm"]
        )
        headline[f"grid_goal_met_{method}"] = bool(
            headline[f"grid_jitter_ratio_{method}"] <= 1 and headline[f"grid_distance_ratio_{method}"] <= 1
        )
    headline["grid_clips_jitter_no_worse_sequence"] = int(
        (jitter_by_clip["sequence"] <= jitter_by_clip["mediapipe_procrustes"]).sum()
    )
    headline["grid_median_landmarks_sequence_floor"] = float(
        grid_mean.loc["sequence_floor", "median landmarks used"]
    )
    headline["grid_fallbacks"] = int(sum(grid_fallback.values()))
    headline["grid_n_clips"] = len(grid_clips)
    headline["jitter_cutoff_hz"] = jitter_cutoff_hz
    headline["stretch_jitter_ratio"] = stretch_jitter_ratio
    headline["noise_order"] = noise_order
    return headline


def noise_model_diagnosis(
    reference,
    frames,
    result,
    *,
    points: Sequence[int] | None = None,
    max_components: int = wcme.sequence.DEFAULT_MAX_COMPONENTS,
    false_rejections: float = wcme.sequence.DEFAULT_FALSE_REJECTIONS,
    min_points: int = 3,
) -> dict:
    """What the energy test's noise model assumes, checked on one clip's residuals.

    The residuals are the frames mapped into the reference pose by ``result``'s motion (any
    :class:`wcme.motion.MotionEstimate`, for instance a fit on a reference set of points),
    minus the reference, minus each point's mean. The noise model of
    :func:`wcme.sequence.energy_statistic` (``noise_order=0``) holds when the components
    above its threshold are fewer than it looks for, its noise level agrees with the level
    of the frame-to-frame differences (``√(mean Δ² / 2)``, which white noise gives and slow
    motion does not reach), and what the leading components leave has no correlation from
    one frame to the next.

    Parameters
    ----------
    reference : (N, 3) array, metres
    frames : (F, N, 3) array, metres; NaN marks a missing point
    result : MotionEstimate
        The motion the residuals are taken under.
    points : int indices, optional
        A set of points to report on (for instance the skull markers): their statistics over
        the cut and their ranks. Only reported; the test is run on all points.
    max_components, false_rejections, min_points
        Those of :func:`wcme.sequence.energy_statistic`.

    Returns
    -------
    dict
        ``components`` and ``components looked for``; ``test noise level [mm]`` and the
        median over the points of the ``frame-difference noise level [mm]``; the spread of
        the latter over the points (``noise level max / min``); the ``lag-1
        autocorrelation`` (pooled over the points) of what the leading components leave;
        ``points below the cut`` and ``lowest statistic / cut``; with ``points``, the
        ``points' statistic / cut`` (median), their median rank by the statistic
        (``points' rank by statistic``, 0 the lowest), by the residual's RMS and by the
        frame-difference noise level.
    """
    frames = np.asarray(frames, float)
    reference = np.asarray(reference, float)
    present = np.isfinite(frames).all(axis=2) & np.isfinite(reference).all(axis=1)
    filled = np.where(present[..., None], frames, 0.0)
    residuals = wcme.rigid.apply(result.rotation, result.translation, filled) - np.nan_to_num(reference)
    fields = wcme.sequence.rigid_motion_fields(reference)
    test = wcme.sequence.energy_statistic(
        residuals,
        ~present,
        fields,
        max_components=max_components,
        false_rejections=false_rejections,
        min_points=min_points,
    )
    n_frames, n_points = present.shape
    counts = np.maximum(present.sum(axis=0), 1)
    centred = np.where(present[..., None], residuals, 0.0)
    centred = np.where(present[..., None], centred - centred.sum(axis=0) / counts[:, None], 0.0)
    both = present[1:] & present[:-1]
    steps = np.where(both[..., None], np.diff(centred, axis=0), 0.0)
    level = np.sqrt((steps**2).sum(axis=(0, 2)) / np.maximum(both.sum(axis=0), 1) / 3 / 2)
    matrix = centred.reshape(n_frames, -1)
    projected = matrix - (matrix @ fields) @ fields.T
    looked_for = int(max(1, min(max_components, n_frames - 2, 3 * n_points - 7)))
    vectors, _ = wcme.sequence.leading_components(projected, looked_for)
    left = (projected - vectors @ (vectors.T @ projected)).reshape(n_frames, n_points, 3)
    left = np.where(present[..., None], left, 0.0)
    lag = float(
        np.einsum("fnc,fnc->", left[1:] * both[..., None], left[:-1]) / np.einsum("fnc,fnc->", left, left)
    )
    ratio = test.statistic / test.cut
    judged = np.isfinite(ratio)
    positive = level[level > 0]
    summary = {
        "components": test.components,
        "components looked for": looked_for,
        "test noise level [mm]": 1000 * test.noise_level,
        "frame-difference noise level [mm]": 1000 * float(np.median(level)),
        "noise level max / min": float(positive.max() / positive.min()) if positive.size else np.nan,
        "lag-1 autocorrelation": lag,
        "points below the cut": int((~test.deforming).sum()),
        "lowest statistic / cut": float(np.nanmin(ratio)) if judged.any() else np.nan,
    }
    if points is not None:
        chosen = np.asarray(points, int)
        rms = np.sqrt((centred**2).sum(axis=(0, 2)) / counts)
        by_statistic = np.argsort(np.argsort(np.where(judged, ratio, np.inf)))
        summary.update(
            {
                "points' statistic / cut": float(np.nanmedian(ratio[chosen])),
                "points' rank by statistic": float(np.median(by_statistic[chosen])),
                "points' rank by RMS": float(np.median(np.argsort(np.argsort(rms))[chosen])),
                "points' rank by frame-difference noise": float(
                    np.median(np.argsort(np.argsort(level))[chosen])
                ),
            }
        )
    return summary


#: The columns of :func:`noise_model_diagnosis` that :func:`diagnosis_headline` records, by key suffix.
DIAGNOSIS_KEYS = {
    "markers": "n_markers",
    "components": "noise_components",
    "components looked for": "noise_components_looked_for",
    "test noise level [mm]": "noise_level_test_mm",
    "frame-difference noise level [mm]": "noise_level_difference_mm",
    "noise level max / min": "noise_level_spread",
    "lag-1 autocorrelation": "noise_lag1",
    "points' statistic / cut": "skull_statistic_over_cut",
    "points' rank by statistic": "skull_rank_by_statistic",
    "points' rank by RMS": "skull_rank_by_rms",
    "points' rank by frame-difference noise": "skull_rank_by_difference_noise",
}


#: The keys of :func:`diagnosis_headline` that are counts.
WHOLE_NUMBERS = ("n_markers", "noise_components", "noise_components_looked_for")


def diagnose_clips(captures, results, clips, *, reference_frame: int, skull: Sequence[str]) -> pd.DataFrame:
    """:func:`noise_model_diagnosis` of every clip under its skull-marker fit, the skull markers reported.

    The skull-marker fit (``results[clip]["predefined"]``, from :func:`fit_clip`) is
    the motion under which the skull markers are as rigid as this data can make
    them: if the noise model held anywhere, it would hold for them there.
    """
    rows = {}
    for clip in clips:
        capture = captures[clip]
        rows[clip] = {
            "markers": capture.n_markers,
            **noise_model_diagnosis(
                capture.points[reference_frame],
                capture.points,
                results[clip]["predefined"],
                points=capture.marker_indices(skull),
            ),
        }
    return pd.DataFrame(rows).T


def diagnosis_headline(table: pd.DataFrame) -> dict:
    """:func:`diagnose_clips`' numbers by key (``<clip>_<DIAGNOSIS_KEYS value>``), for the record."""
    return {
        **{
            f"{clip}_{key}": (int(row[column]) if key in WHOLE_NUMBERS else float(row[column]))
            for clip, row in table.iterrows()
            for column, key in DIAGNOSIS_KEYS.items()
        },
        **{
            f"{clip}_noise_level_ratio": float(
                row["test noise level [mm]"] / row["frame-difference noise level [mm]"]
            )
            for clip, row in table.iterrows()
        },
    }
