"""The real-speech study: the per-clip summaries, figures and numbers on record of ``real_grid_speech``.

The clips are GRID sentences tracked by MediaPipe FaceMesh (:mod:`wcme.facemesh`
reads them and fits each clip three ways, :func:`wcme.facemesh.analyse_clip`);
this module condenses those analyses into the tables and figures of the
``real_grid_speech`` notebook (Fig. 5a, 5b, 6 and 7 of the paper on real
speech, the head pose, and the tracker's noise at rest). Distances are in
metres unless a name or column says ``mm``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from wcme import deformation, facemesh, headpose, plotting

#: The notebook's closing "what we found", filled in from its recorded numbers
#: (:func:`wcme.measurements.findings`).
FINDINGS = """
* **Data.** {n_clips} talkers, {n_landmarks} mesh landmarks each, on MediaPipe's canonical mesh
  ({n_triangles} triangles; {n_procrustes} weighted landmarks for its head pose). Millimetres
  rest on an assumed {eye_corner_distance_cm:g} cm between the outer eye corners; z is network
  depth scaled like x, not a measurement.
* **Fig. 5b (landmarks used).** WCME keeps at least {min_used_over_clips}-{max_min_used_over_clips}
  landmarks per clip (median {median_used_low:.0f}-{median_used_high:.0f} of {n_landmarks}).
  At the widest {peak_share:.0%} of lip openings it uses {used_widest_lips_mean:.0f} on average,
  at the narrowest {used_narrowest_lips_mean:.0f}; fewer at the peaks in
  {clips_fewer_used_at_widest} of {n_clips} clips (median Spearman correlation of used landmarks
  with the lip opening {spearman_used_lips_median:.2f}). The count is restless: it changes by a
  median {used_change_per_frame_median:.0f} landmarks from one frame to the next. The lip opening is \
only a rough measure of articulation
  (the closed lips of a "b" or a "p" are articulation too).
* **Fig. 5a (distance left).** Mean landmark distance after compensation: WCME
  {wcme_mean_distance_mm:.2f} mm, MediaPipe's {n_procrustes} weighted landmarks
  {mediapipe_mean_distance_mm:.2f} mm, all landmarks {all_mean_distance_mm:.2f} mm (means over
  clips; WCME / MediaPipe {wcme_to_mediapipe_distance_ratio:.2f}).
* **Fig. 6 (map).** On the mean of the clips the mouth region's level is
  {mean_map_mouth_level:.2f} against the forehead's {mean_map_forehead_level:.2f} and the face
  outline's {mean_map_outline_level:.2f}; the mouth is above the forehead in
  {clips_mouth_above_forehead} of {n_clips} clips, and in {clips_mouth_above_forehead_in_plane}
  of {n_clips} when fitting and mapping in the image plane only. The reference matters: with
  the first frame as the reference (the paper's choice) the mean forehead level rises from
  {lips_closed_forehead_level_mean:.2f} to {frame0_mean_map_forehead_level:.2f}, the outline's
  from {lips_closed_outline_level_mean:.2f} to {frame0_mean_map_outline_level:.2f}, and the mouth
  stays above the forehead in only {clips_mouth_above_forehead_frame0} of {n_clips} clips.
  MediaPipe's first frame is an outlier shape: the step from the first frame to the second is
  {first_step_forehead_ratio_mean:.1f} times the median later step on the forehead and
  {first_step_outline_ratio_mean:.1f} times on the outline (mouth: {first_step_mouth_ratio_mean:.1f}).
* **Noise at rest.** In the pauses the landmarks still move: RMS {rest_noise_forehead_mm_mean:.2f}
  mm on the forehead, {rest_noise_outline_mm_mean:.2f} mm on the outline,
  {rest_noise_rest_mm_mean:.2f} mm on the rest of the face (mouth {rest_noise_mouth_mm_mean:.2f}
  mm), {rest_noise_xy_per_axis_mm_mean:.2f} mm per image axis against
  {rest_noise_depth_mm_mean:.2f} mm in depth (all landmarks): the movement is larger in the image
  plane than in depth, so it is not only the network's depth. WCME drops any landmark whose
  residual passes twice the mean, so landmarks that move at rest are classed as deforming
  wherever they sit.
* **Fig. 7 (basis shapes).** Mean error per landmark {error_k0_mm_mean:.2f} mm with no shape,
  {error_k3_mm_mean:.2f} mm with {k_small} (paper {paper_error_k3_mm} mm) and {error_k8_mm_mean:.2f} mm
  with {k_large} (paper {paper_error_k8_mm} mm); below {threshold_mm:g} mm from k = \
{first_k_below_0p3mm_min} to
  {first_k_below_0p3mm_max} (median {first_k_below_0p3mm_median:g}). These are other data than the \
paper's, at an
  assumed scale, and with {n_frames} frames and the noise at rest above, much of what the
  later shapes rebuild is tracker noise: a close number here is no sign of the same face model.
* **Head pose.** WCME's rotation is a median {median_angle_wcme_mediapipe_deg:.2f}° from
  MediaPipe's {n_procrustes}-landmark fit (all landmarks: {median_angle_all_mediapipe_deg:.2f}°).
  WCME puts {wcme_weight_share_mouth:.0%} of its weight on the mouth region and
  {wcme_weight_share_forehead:.0%} on the forehead; MediaPipe puts
  {mediapipe_weight_share_mouth:.0%} and {mediapipe_weight_share_forehead:.0%}, and
  {mediapipe_weight_on_wcme_kept:.0%} of MediaPipe's weight sits on landmarks WCME keeps in at
  least half of the frames. Jitter above {jitter_cutoff_hz:g} Hz: WCME {jitter_wcme_deg_mean:.3f}°,
  MediaPipe {jitter_mediapipe_deg_mean:.3f}°, all landmarks {jitter_all_deg_mean:.3f}°: WCME's
  track is the roughest, its rigid set changing from frame to frame. In the image plane only
  (no network depth) WCME is a median {in_plane_median_angle_wcme_mediapipe_deg:.2f}° from
  MediaPipe's fit, with jitter {in_plane_jitter_wcme_deg_mean:.3f}° against
  {in_plane_jitter_mediapipe_deg_mean:.3f}°.
* **The bound.** Were the noise seen in the pauses independent from landmark to landmark, a fit
  on all landmarks would have a rotation error of {floor_all_deg_mean:.3f}° and MediaPipe's
  {n_procrustes} landmarks {floor_ratio_mediapipe_to_all:.1f} times more. Measured, the jitter of
  all landmarks is {jitter_over_floor_all:.0f} times their floor, MediaPipe's {n_procrustes}-landmark
  fit {jitter_over_floor_mediapipe:.1f} times its own, and MediaPipe's jitter is
  {jitter_ratio_mediapipe_to_all:.2f} times the all-landmark jitter. So much of the network's error is
  shared by many landmarks at once (or the head really moves this fast): a shared error looks
  like head motion to a rigid fit, and a rigid split cannot be more precise than that on such
  tracks.
"""

#: The paper's Fig. 7 values: mean error per vertex (mm) with 3 and with 8 basis shapes.
PAPER_FIG7_MM = {3: 0.42, 8: 0.26}


def footnote(eye_corner_distance_m: float) -> str:
    """The data credit and the scale assumption, as one line for under a figure."""
    return (
        "Data: GRID corpus, Cooke, Barker, Cunningham & Shao 2006, CC BY 4.0; face mesh: "
        f"MediaPipe, Apache-2.0. Scale: {eye_corner_distance_m * 100:g} cm between the outer "
        "eye corners (assumed); z is network depth, not measured."
    )


def millimetre_label(eye_corner_distance_m: float) -> str:
    """The unit label of every distance shown: millimetres at the assumed face size."""
    return f"mm (scale: {eye_corner_distance_m * 100:g} cm between the outer eye corners, assumed)"


def credit(fig: Figure, text: str) -> None:
    """Write ``text`` (the data credit and the scale assumption) under ``fig``."""
    fig.text(0.01, -0.01, text, fontsize=7, color="0.3", ha="left", va="top")


def analyse_clips(
    clips: Mapping[str, facemesh.LandmarkClip],
    geometry: facemesh.FaceGeometry,
    *,
    reference_rule: str,
    max_iterations: int,
    still_max_step_m: float,
    still_min_run: int,
    axes: tuple[int, ...] = (0, 1, 2),
) -> dict[str, facemesh.ClipAnalysis]:
    """:func:`wcme.facemesh.analyse_clip` on every clip with the same options, ``{clip name: analysis}``.

    ``axes=(0, 1)`` fits in the image plane only.
    """
    return {
        name: facemesh.analyse_clip(
            clip,
            geometry,
            reference_rule=reference_rule,
            max_iterations=max_iterations,
            still_max_step_m=still_max_step_m,
            still_min_run=still_min_run,
            axes=axes,
        )
        for name, clip in clips.items()
    }


def used_summary(analysis: facemesh.ClipAnalysis, peak_share: float) -> dict:
    """Fig. 5a/5b of one clip: the landmarks WCME uses, at the lips' extremes, and the distance left.

    Parameters
    ----------
    analysis : ClipAnalysis
        One clip fitted three ways (:func:`wcme.facemesh.analyse_clip`).
    peak_share : float
        The share of frames counted as the widest (and as the narrowest) lip openings.

    Returns
    -------
    dict
        The reference frame, the fewest / median landmarks used and their median change per
        frame, the mean number used at the widest and narrowest ``peak_share`` of lip openings,
        convergence and floor hits, and each method's mean landmark distance left [mm].
    """
    used = analysis.results["wcme"].n_rigid
    lips = analysis.lip_opening
    wide = lips >= np.quantile(lips, 1 - peak_share)
    narrow = lips <= np.quantile(lips, peak_share)
    distance = {
        name: 1000 * float(np.nanmean(deformation.vertex_distances(d)))
        for name, d in analysis.deformation.items()
    }
    return {
        "reference frame": analysis.reference_index,
        "min used": int(used.min()),
        "median change per frame": float(np.median(np.abs(np.diff(used)))),
        "median used": float(np.median(used)),
        "used, widest lips": float(used[wide].mean()),
        "used, narrowest lips": float(used[narrow].mean()),
        "converged": bool(analysis.results["wcme"].converged.all()),
        "floor hits": int(analysis.results["wcme"].floor_hit.sum()),
        "mean distance WCME [mm]": distance["wcme"],
        "mean distance MediaPipe-33 [mm]": distance["mediapipe_procrustes"],
        "mean distance all [mm]": distance["all_points"],
    }


def used_lips_correlation(analyses: Mapping[str, facemesh.ClipAnalysis]) -> pd.Series:
    """Per clip, the Spearman rank correlation of the landmarks WCME uses with the lip opening."""
    return pd.Series(
        {
            name: pd.Series(a.results["wcme"].n_rigid).corr(pd.Series(a.lip_opening), method="spearman")
            for name, a in analyses.items()
        },
        name="Spearman(used, lip opening)",
    )


def plot_fig5(analyses: Mapping[str, facemesh.ClipAnalysis], label_mm: str, credit_text: str) -> Figure:
    """Fig. 5a/5b per clip: distance left by WCME and MediaPipe-33 (left), landmarks used (right)."""
    fig, axes = plt.subplots(len(analyses), 2, figsize=(11, 2.0 * len(analyses)), sharex=True)
    for row, (name, analysis) in zip(axes, analyses.items()):
        time = analysis.clip.capture.times
        for method, colour in (
            ("wcme", plotting.COLORS["wcme"]),
            ("mediapipe_procrustes", plotting.COLORS["mediapipe_procrustes"]),
        ):
            table = deformation.frame_distance_summary(analysis.deformation[method]) * 1000
            row[0].plot(time, table["mean [m]"], color=colour, label=f"{facemesh.POSE_METHODS[method]}, mean")
            row[0].plot(
                time, table["max [m]"], color=colour, ls=":", label=f"{facemesh.POSE_METHODS[method]}, max"
            )
        row[1].plot(
            time,
            analysis.results["wcme"].n_rigid,
            color=plotting.COLORS["wcme"],
            label="landmarks used by WCME",
        )
        for ax in row:
            lips = ax.twinx()
            (lips_line,) = lips.plot(
                time, analysis.lip_opening * 1000, color="0.6", lw=0.8, label="lip opening (right axis)"
            )
            lips.set_ylabel("lips [mm]", color="0.5")
            lips.grid(False)
        plotting.decorate(
            row[0], title=f"{name}: {analysis.clip.sentence}", ylabel="distance [mm]", legend=False
        )
        plotting.decorate(row[1], ylabel="landmarks", legend=False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    handles = [h for ax in axes[0] for h in ax.get_legend_handles_labels()[0]] + [lips_line]
    fig.suptitle(f"Fig. 5a/5b on real speech; distances in {label_mm}", y=1.035)
    fig.tight_layout()
    fig.legend(
        handles,
        [h.get_label() for h in handles],
        loc="lower center",
        ncol=3,
        fontsize=8,
        bbox_to_anchor=(0.5, 0.985),
    )
    credit(fig, credit_text)
    return fig


def plot_fig6(
    maps: Mapping[str, np.ndarray],
    geometry: facemesh.FaceGeometry,
    sentences: Mapping[str, str],
    credit_text: str,
) -> Figure:
    """Fig. 6 per clip: each landmark's normalised deformation level on the canonical face.

    ``maps`` holds ``{panel name: (N,) levels in [0, 1]}``; a panel named after a clip in
    ``sentences`` gets its sentence under the name.
    """
    fig, axes = plt.subplots(2, 4, figsize=(12, 7))
    for ax, (name, level) in zip(axes.ravel(), maps.items()):
        artist = plotting.draw_mesh(
            ax, geometry.vertices, geometry.triangles, level, vmin=0, vmax=1, shading="flat"
        )
        ax.set_title(name if name not in sentences else f"{name}\n{sentences[name]}", fontsize=9)
        ax.axis("off")
    fig.colorbar(artist, ax=axes, shrink=0.6, label="normalised level of deformation")
    fig.suptitle("Fig. 6 on real speech: deformation left by WCME (canonical MediaPipe face)")
    credit(fig, credit_text)
    return fig


def region_levels(analysis: facemesh.ClipAnalysis, regions: Mapping[str, np.ndarray]) -> pd.Series:
    """The mean normalised deformation level left by WCME in each region (Fig. 6's map, summarised)."""
    level = deformation.deformation_map(analysis.deformation["wcme"])
    return deformation.region_summary(level, regions)["mean"]


def level_table(
    analyses_by_kind: Mapping[str, Mapping[str, facemesh.ClipAnalysis]], regions: Mapping[str, np.ndarray]
) -> pd.DataFrame:
    """Region levels (:func:`region_levels`) per analysis kind and clip, and whether mouth > forehead."""
    levels = pd.concat(
        {
            kind: pd.DataFrame({name: region_levels(a, regions) for name, a in analyses.items()}).T
            for kind, analyses in analyses_by_kind.items()
        },
        names=["analysis", "clip"],
    )
    levels["mouth > forehead"] = levels["mouth"] > levels["forehead"]
    return levels


def first_steps_mm(
    analysis: facemesh.ClipAnalysis,
    regions: Mapping[str, np.ndarray],
    names: Sequence[str] = ("forehead", "outline", "mouth"),
) -> dict[str, float]:
    """Per region in ``names``: the step from frame 0 to frame 1 and the median later step [mm].

    Both after WCME's compensation, mean over the region's landmarks
    (:func:`wcme.facemesh.first_step`).
    """
    compensated = analysis.results["wcme"].compensate(analysis.clip.mesh_points)
    row = {}
    for region in names:
        first, usual = facemesh.first_step(compensated, regions[region])
        row[f"{region}: 0 -> 1 [mm]"] = 1000 * first
        row[f"{region}: median step [mm]"] = 1000 * usual
    return row


def reconstruction_errors_mm(
    analyses: Mapping[str, facemesh.ClipAnalysis], ks: Sequence[int]
) -> pd.DataFrame:
    """Fig. 7 per clip: mean error per landmark [mm] rebuilding WCME's deformation from k basis shapes.

    Rows are ``ks``, columns the clips.
    """
    return pd.DataFrame(
        {
            name: deformation.reconstruction_error(
                a.deformation["wcme"], deformation.basis_shapes(a.deformation["wcme"]), ks=ks
            )
            * 1000
            for name, a in analyses.items()
        }
    )


def first_k_below(
    analyses: Mapping[str, facemesh.ClipAnalysis], threshold_mm: float
) -> dict[str, int | None]:
    """Per clip, the fewest basis shapes that bring the mean error below ``threshold_mm`` (None: never)."""
    return {
        name: deformation.first_k_below(
            a.deformation["wcme"], deformation.basis_shapes(a.deformation["wcme"]), threshold_mm / 1000
        )
        for name, a in analyses.items()
    }


def plot_fig7(errors_mm: pd.DataFrame, threshold_mm: float, label_mm: str, credit_text: str) -> Figure:
    """Fig. 7 per clip: reconstruction error against the number of basis shapes, with the paper's values."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for name in errors_mm.columns:
        ax.plot(errors_mm.index, errors_mm[name], lw=1, label=name)
    ax.plot(errors_mm.index, errors_mm.mean(axis=1), color="black", lw=2.5, label="mean")
    ax.axhline(threshold_mm, color="0.4", ls="--", lw=0.8)
    ax.plot(list(PAPER_FIG7_MM), list(PAPER_FIG7_MM.values()), "kx", ms=8, label="paper, Fig. 7")
    plotting.decorate(
        ax, title="Fig. 7 on real speech", xlabel="basis shapes k", ylabel="mean error per landmark [mm]"
    )
    ax.text(0.99, 0.98, label_mm, transform=ax.transAxes, ha="right", va="top", fontsize=7)
    credit(fig, credit_text)
    return fig


def compare_poses(analyses: Mapping[str, facemesh.ClipAnalysis], cutoff_hz: float) -> pd.DataFrame:
    """Every clip's head tracks against MediaPipe-33 (:func:`wcme.headpose.compare_methods`).

    Indexed by (clip, method).
    """
    return pd.concat(
        {
            name: headpose.compare_methods(
                a.results, a.clip.capture.frame_rate, against="mediapipe_procrustes", cutoff_hz=cutoff_hz
            )
            for name, a in analyses.items()
        },
        names=["clip", "method"],
    )


def weight_reliance(
    analyses: Mapping[str, facemesh.ClipAnalysis],
    regions: Mapping[str, np.ndarray],
    procrustes_weights: np.ndarray,
) -> tuple[pd.DataFrame, float, np.ndarray]:
    """Which landmarks each method relies on.

    Returns
    -------
    reliance : pandas.DataFrame
        Per region (rows), the share of each method's total weight: WCME's final weights
        summed over frames and clips, MediaPipe's 33 weights, and equal weights.
    mediapipe_on_kept : float
        The share of MediaPipe's weight on landmarks WCME keeps in at least half the frames.
    kept_often : (N,) array
        Per landmark, the share of frames WCME keeps it, averaged over the clips.
    """
    wcme_weights = np.sum([a.results["wcme"].weights.sum(axis=0) for a in analyses.values()], axis=0)
    kept_often = np.mean([a.results["wcme"].rigid.mean(axis=0) for a in analyses.values()], axis=0)
    reliance = pd.DataFrame(
        {
            "WCME": facemesh.weight_share_by_region(wcme_weights, regions),
            "MediaPipe-33": facemesh.weight_share_by_region(procrustes_weights, regions),
            "all landmarks": facemesh.weight_share_by_region(np.ones(len(procrustes_weights)), regions),
        }
    )
    mediapipe_on_kept = float(procrustes_weights[kept_often >= 0.5].sum() / procrustes_weights.sum())
    return reliance, mediapipe_on_kept, kept_often


def plot_pose(
    analyses: Mapping[str, facemesh.ClipAnalysis],
    geometry: facemesh.FaceGeometry,
    kept_often: np.ndarray,
    credit_text: str,
) -> Figure:
    """The angle between WCME and MediaPipe-33 per frame, the landmarks WCME keeps, MediaPipe's 33."""
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.6))
    clip_angles = {
        name: headpose.rotation_angle_between(a.results["wcme"], a.results["mediapipe_procrustes"])
        for name, a in analyses.items()
    }
    for name, angle in clip_angles.items():
        axes[0].plot(analyses[name].clip.capture.times, angle, lw=1, label=name)
    plotting.decorate(
        axes[0],
        title="WCME vs MediaPipe-33, per frame",
        xlabel="time [s]",
        ylabel="angle between rotations [deg]",
    )
    artist = plotting.draw_mesh(
        axes[1],
        geometry.vertices,
        geometry.triangles,
        kept_often,
        vmin=0,
        vmax=1,
        cmap="viridis",
        shading="flat",
    )
    fig.colorbar(artist, ax=axes[1], shrink=0.7, label="share of frames kept by WCME")
    axes[1].set_title("landmarks WCME relies on")
    plotting.draw_mesh(axes[2], geometry.vertices, geometry.triangles)
    ids = geometry.procrustes_ids
    axes[2].scatter(
        geometry.vertices[ids, 0],
        geometry.vertices[ids, 1],
        s=1500 * geometry.procrustes_weights,
        color=plotting.COLORS["predefined"],
        zorder=3,
    )
    axes[2].set_title("MediaPipe's 33 landmarks (size = weight)")
    for ax in axes[1:]:
        ax.axis("off")
    fig.tight_layout()
    credit(fig, credit_text)
    return fig


def noise_summary(analysis: facemesh.ClipAnalysis, regions: Mapping[str, np.ndarray]) -> dict:
    """The tracker's movement at rest in one clip [mm]: per image axis, in depth, and 3-D per region.

    ``analysis.rest_noise`` is each landmark's RMS movement per axis in the longest
    stretch of still lips, after WCME's compensation.
    """
    noise = analysis.rest_noise * 1000
    total = np.linalg.norm(noise, axis=1)
    row = {
        "still frames": int(analysis.still.sum()),
        "x, y per axis [mm]": float(np.sqrt(np.mean(noise[:, :2] ** 2, axis=1)).mean()),
        "depth z [mm]": float(noise[:, 2].mean()),
    }
    row.update({f"{region} [mm]": float(total[mask].mean()) for region, mask in regions.items()})
    return row


def floors(analysis: facemesh.ClipAnalysis, pose: pd.DataFrame, procrustes_weights: np.ndarray) -> dict:
    """Each method's rotation-noise floor at rest against its measured jitter, for one clip.

    Parameters
    ----------
    analysis : ClipAnalysis
        One clip fitted three ways.
    pose : pandas.DataFrame
        :func:`compare_poses` of the clips, indexed by (clip, method), with ``jitter [deg]``.
    procrustes_weights : (N,) array
        MediaPipe's head-pose weights on every landmark (zero off its 33).

    Returns
    -------
    dict
        The first-order floor of the rotation error for independent noise of the size seen
        at rest (:func:`wcme.facemesh.rotation_noise_floor_deg`; WCME with its mean weights in
        the pause) [deg], each method's jitter [deg], and WCME's mean residual at rest [mm].
    """
    noise = analysis.rest_noise
    wcme_rest = analysis.results["wcme"].weights[analysis.still].mean(axis=0)
    return {
        "floor WCME [deg]": facemesh.rotation_noise_floor_deg(analysis.reference, wcme_rest, noise),
        "floor MediaPipe-33 [deg]": facemesh.rotation_noise_floor_deg(
            analysis.reference, procrustes_weights, noise
        ),
        "floor all [deg]": facemesh.rotation_noise_floor_deg(
            analysis.reference, np.ones(len(procrustes_weights)), noise
        ),
        "jitter WCME [deg]": pose.loc[(analysis.clip.name, "wcme"), "jitter [deg]"],
        "jitter MediaPipe-33 [deg]": pose.loc[(analysis.clip.name, "mediapipe_procrustes"), "jitter [deg]"],
        "jitter all [deg]": pose.loc[(analysis.clip.name, "all_points"), "jitter [deg]"],
        "rest residual WCME [mm]": 1000
        * float(np.nanmean(analysis.results["wcme"].residuals[analysis.still])),
    }


def plot_rest_noise(
    analyses: Mapping[str, facemesh.ClipAnalysis],
    geometry: facemesh.FaceGeometry,
    label_mm: str,
    credit_text: str,
) -> Figure:
    """The tracker's movement at rest on the canonical face, in 3-D and in depth, mean of the clips."""
    rest_total = np.mean([np.linalg.norm(a.rest_noise, axis=1) for a in analyses.values()], axis=0) * 1000
    rest_depth = np.mean([a.rest_noise[:, 2] for a in analyses.values()], axis=0) * 1000
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    top = float(np.percentile(rest_total, 98))
    for ax, values, title in ((axes[0], rest_total, "3-D"), (axes[1], rest_depth, "depth (z) only")):
        artist = plotting.draw_mesh(
            ax, geometry.vertices, geometry.triangles, values, vmin=0, vmax=top, cmap="magma", shading="flat"
        )
        ax.set_title(f"movement at rest, {title}\n(mean of the clips)")
        ax.axis("off")
    fig.colorbar(artist, ax=axes, shrink=0.7, label="RMS movement in the pause [mm]")
    fig.suptitle(f"The tracker's own movement at rest; {label_mm}", fontsize=10)
    credit(fig, credit_text)
    return fig


def per_clip_record(
    names: Sequence[str],
    *,
    fig5: pd.DataFrame,
    correlation: pd.Series,
    levels: pd.DataFrame,
    errors_mm: pd.DataFrame,
    first_below: Mapping[str, int | None],
    pose: pd.DataFrame,
    noise_table: pd.DataFrame,
) -> dict[str, dict]:
    """Each clip's numbers on record, from the study's tables.

    Parameters
    ----------
    names : sequence of str
        The clips, in order.
    fig5, correlation, levels, errors_mm, first_below, pose, noise_table
        The tables of :func:`used_summary`, :func:`used_lips_correlation`, :func:`level_table`,
        :func:`reconstruction_errors_mm`, :func:`first_k_below`, :func:`compare_poses` and
        :func:`noise_summary`, over the clips.
    """
    return {
        name: {
            "min_used": int(fig5.loc[name, "min used"]),
            "median_used": float(fig5.loc[name, "median used"]),
            "spearman_used_lips": float(correlation[name]),
            "forehead_level": float(levels.loc[("3-D", name), "forehead"]),
            "mouth_level": float(levels.loc[("3-D", name), "mouth"]),
            "outline_level": float(levels.loc[("3-D", name), "outline"]),
            "error_k3_mm": float(errors_mm.loc[3, name]),
            "error_k8_mm": float(errors_mm.loc[8, name]),
            "first_k_below_0p3mm": first_below[name],
            "median_angle_wcme_mediapipe_deg": float(pose.loc[(name, "wcme"), "median angle [deg]"]),
            "median_angle_all_mediapipe_deg": float(pose.loc[(name, "all_points"), "median angle [deg]"]),
            "rest_noise_forehead_mm": float(noise_table.loc[name, "forehead [mm]"]),
            "rest_noise_mouth_mm": float(noise_table.loc[name, "mouth [mm]"]),
        }
        for name in names
    }


def speech_headline(
    clips: Mapping[str, facemesh.LandmarkClip],
    geometry: facemesh.FaceGeometry,
    *,
    per_clip: dict[str, dict],
    maps: Mapping[str, np.ndarray],
    regions: Mapping[str, np.ndarray],
    fig5: pd.DataFrame,
    correlation: pd.Series,
    levels: pd.DataFrame,
    errors_mm: pd.DataFrame,
    first_below: Mapping[str, int | None],
    pose_in_plane: pd.DataFrame,
    bounds: pd.DataFrame,
    noise_table: pd.DataFrame,
    first_steps: pd.DataFrame,
    reliance: pd.DataFrame,
    mediapipe_on_kept: float,
    eye_corner_distance_m: float,
    jitter_cutoff_hz: float,
    peak_share: float,
) -> dict:
    """The study's headline numbers on record: means and ranges over the clips, and ``per_clip``.

    The tables are the study's (:func:`used_summary`, :func:`level_table`,
    :func:`reconstruction_errors_mm`, :func:`compare_poses`, :func:`floors`,
    :func:`noise_summary`, :func:`first_steps_mm`, :func:`weight_reliance`), over
    ``clips``; ``maps`` holds Fig. 6's levels with a ``"mean of the clips"`` panel.
    The parameters are recorded as they were used.
    """
    names = list(clips)
    mean_map_levels = deformation.region_summary(maps["mean of the clips"], regions)["mean"]
    finite_k = [k for k in first_below.values() if k is not None]
    headline = {
        "n_clips": len(names),
        "n_frames": int(clips[names[0]].capture.n_frames),
        "n_landmarks": int(geometry.n_vertices),
        "n_triangles": int(len(geometry.triangles)),
        "n_procrustes": int(geometry.procrustes_ids.size),
        "eye_corner_distance_m": eye_corner_distance_m,
        "eye_corner_distance_cm": eye_corner_distance_m * 100,
        "jitter_cutoff_hz": jitter_cutoff_hz,
        "peak_share": peak_share,
        "min_used_over_clips": int(fig5["min used"].min()),
        "max_min_used_over_clips": int(fig5["min used"].max()),
        "median_used_low": float(fig5["median used"].min()),
        "median_used_high": float(fig5["median used"].max()),
        "used_widest_lips_mean": float(fig5["used, widest lips"].mean()),
        "used_narrowest_lips_mean": float(fig5["used, narrowest lips"].mean()),
        "clips_fewer_used_at_widest": int((fig5["used, widest lips"] < fig5["used, narrowest lips"]).sum()),
        "spearman_used_lips_median": float(correlation.median()),
        "used_change_per_frame_median": float(fig5["median change per frame"].median()),
        "wcme_mean_distance_mm": float(fig5["mean distance WCME [mm]"].mean()),
        "mediapipe_mean_distance_mm": float(fig5["mean distance MediaPipe-33 [mm]"].mean()),
        "all_mean_distance_mm": float(fig5["mean distance all [mm]"].mean()),
        "mean_map_mouth_level": float(mean_map_levels["mouth"]),
        "mean_map_forehead_level": float(mean_map_levels["forehead"]),
        "mean_map_outline_level": float(mean_map_levels["outline"]),
        "clips_mouth_above_forehead": int(levels.loc["3-D", "mouth > forehead"].sum()),
        "clips_mouth_above_forehead_in_plane": int(levels.loc["image plane", "mouth > forehead"].sum()),
        "clips_mouth_above_forehead_frame0": int(levels.loc["frame 0 reference", "mouth > forehead"].sum()),
        "error_k0_mm_mean": float(errors_mm.loc[0].mean()),
        "error_k3_mm_mean": float(errors_mm.loc[3].mean()),
        "error_k8_mm_mean": float(errors_mm.loc[8].mean()),
        "first_k_below_0p3mm_median": float(np.median(finite_k)) if len(finite_k) == len(names) else None,
        "first_k_below_0p3mm_min": int(min(finite_k)) if finite_k else None,
        "first_k_below_0p3mm_max": int(max(finite_k)) if len(finite_k) == len(names) else None,
        "median_angle_wcme_mediapipe_deg": float(
            np.median([per_clip[name]["median_angle_wcme_mediapipe_deg"] for name in names])
        ),
        "median_angle_all_mediapipe_deg": float(
            np.median([per_clip[name]["median_angle_all_mediapipe_deg"] for name in names])
        ),
        "in_plane_median_angle_wcme_mediapipe_deg": float(
            np.median([pose_in_plane.loc[(name, "wcme"), "median angle [deg]"] for name in names])
        ),
        "in_plane_jitter_wcme_deg_mean": float(
            np.mean([pose_in_plane.loc[(name, "wcme"), "jitter [deg]"] for name in names])
        ),
        "in_plane_jitter_mediapipe_deg_mean": float(
            np.mean([pose_in_plane.loc[(name, "mediapipe_procrustes"), "jitter [deg]"] for name in names])
        ),
        "jitter_wcme_deg_mean": float(bounds["jitter WCME [deg]"].mean()),
        "jitter_mediapipe_deg_mean": float(bounds["jitter MediaPipe-33 [deg]"].mean()),
        "jitter_all_deg_mean": float(bounds["jitter all [deg]"].mean()),
        "floor_wcme_deg_mean": float(bounds["floor WCME [deg]"].mean()),
        "floor_mediapipe_deg_mean": float(bounds["floor MediaPipe-33 [deg]"].mean()),
        "floor_all_deg_mean": float(bounds["floor all [deg]"].mean()),
        "rest_noise_xy_per_axis_mm_mean": float(noise_table["x, y per axis [mm]"].mean()),
        "rest_noise_depth_mm_mean": float(noise_table["depth z [mm]"].mean()),
        "first_step_forehead_ratio_mean": float(
            (first_steps["forehead: 0 -> 1 [mm]"] / first_steps["forehead: median step [mm]"]).mean()
        ),
        "first_step_outline_ratio_mean": float(
            (first_steps["outline: 0 -> 1 [mm]"] / first_steps["outline: median step [mm]"]).mean()
        ),
        "first_step_mouth_ratio_mean": float(
            (first_steps["mouth: 0 -> 1 [mm]"] / first_steps["mouth: median step [mm]"]).mean()
        ),
        "frame0_mean_map_forehead_level": float(levels.loc["frame 0 reference", "forehead"].mean()),
        "frame0_mean_map_outline_level": float(levels.loc["frame 0 reference", "outline"].mean()),
        "frame0_mean_map_mouth_level": float(levels.loc["frame 0 reference", "mouth"].mean()),
        "lips_closed_forehead_level_mean": float(levels.loc["3-D", "forehead"].mean()),
        "lips_closed_outline_level_mean": float(levels.loc["3-D", "outline"].mean()),
        "lips_closed_mouth_level_mean": float(levels.loc["3-D", "mouth"].mean()),
        "jitter_over_floor_all": float((bounds["jitter all [deg]"] / bounds["floor all [deg]"]).mean()),
        "jitter_over_floor_mediapipe": float(
            (bounds["jitter MediaPipe-33 [deg]"] / bounds["floor MediaPipe-33 [deg]"]).mean()
        ),
        "floor_ratio_mediapipe_to_all": float(
            (bounds["floor MediaPipe-33 [deg]"] / bounds["floor all [deg]"]).mean()
        ),
        "jitter_ratio_mediapipe_to_all": float(
            (bounds["jitter MediaPipe-33 [deg]"] / bounds["jitter all [deg]"]).mean()
        ),
        "wcme_to_mediapipe_distance_ratio": float(
            fig5["mean distance WCME [mm]"].mean() / fig5["mean distance MediaPipe-33 [mm]"].mean()
        ),
        "rest_noise_forehead_mm_mean": float(noise_table["forehead [mm]"].mean()),
        "rest_noise_mouth_mm_mean": float(noise_table["mouth [mm]"].mean()),
        "rest_noise_outline_mm_mean": float(noise_table["outline [mm]"].mean()),
        "rest_noise_rest_mm_mean": float(noise_table["rest [mm]"].mean()),
        "wcme_weight_share_forehead": float(reliance.loc["forehead", "WCME"]),
        "wcme_weight_share_mouth": float(reliance.loc["mouth", "WCME"]),
        "mediapipe_weight_share_forehead": float(reliance.loc["forehead", "MediaPipe-33"]),
        "mediapipe_weight_share_mouth": float(reliance.loc["mouth", "MediaPipe-33"]),
        "mediapipe_weight_on_wcme_kept": mediapipe_on_kept,
        "paper_error_k3_mm": PAPER_FIG7_MM[3],
        "paper_error_k8_mm": PAPER_FIG7_MM[8],
        "per_clip": per_clip,
    }
    return headline


def clip_overview(clips: Mapping[str, facemesh.LandmarkClip]) -> pd.DataFrame:
    """One row per clip: its sentence, frames, missing samples, the scale and the widest lip opening."""
    return pd.DataFrame(
        {
            name: {
                "sentence": clip.sentence,
                "frames": clip.capture.n_frames,
                "missing samples": int(clip.capture.missing.sum()),
                "mm per pixel": round(1000 * clip.metres_per_pixel, 3),
                "lip opening max [mm]": round(1000 * facemesh.lip_opening(clip.capture.points).max(), 1),
            }
            for name, clip in clips.items()
        }
    ).T
