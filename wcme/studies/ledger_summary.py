"""The claims ledger's summaries: what it records, its at-a-glance figure, the README's brief.

The claims and their rules are :mod:`wcme.claims`; this module only reads the
ledger that they produce (and the recorded measurements) and condenses it for
the ``claims_ledger`` notebook and ``figures/in_brief.md``.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from wcme import claims, plotting, workbook


def not_rerun(table: pd.DataFrame) -> dict[str, str]:
    """The ledger's notebooks that cannot run on this machine, each with the reason (how to get the data).

    Parameters
    ----------
    table : pandas.DataFrame
        The ledger (:func:`wcme.claims.ledger`), with its ``notebook`` column.
    """
    reasons = {notebook: workbook.missing_data(notebook) for notebook in table["notebook"].unique()}
    return {notebook: reason for notebook, reason in reasons.items() if reason}


def print_not_rerun(table: pd.DataFrame) -> None:
    """Print which notebooks' rows show recorded numbers not re-run here, and why."""
    missing = not_rerun(table)
    for notebook, reason in missing.items():
        count = int((table["notebook"] == notebook).sum())
        print(f"{notebook} ({count} claims): not re-run here, its recorded numbers are shown; {reason}")
    print(
        f"{'every other' if missing else 'every'} row's notebook can run here "
        "(python3 tasks.py figures re-runs it)"
    )


def print_disagreements(table: pd.DataFrame, verdicts=("differs", "not resolved", "partly")) -> None:
    """Print every claim with one of ``verdicts``: its label, the paper's value and the measured one."""
    for verdict in verdicts:
        rows = table[table["verdict"] == verdict]
        print(f"{verdict} ({len(rows)}):")
        for _, row in rows.iterrows():
            print(f"  {row['label']}: paper {row['paper']}, measured {row['measured']}")


def plot_at_a_glance(table: pd.DataFrame, goals: pd.DataFrame, recorded: dict) -> Figure:
    """Two panels: the verdicts per kind, and measured / paper's value for every numeric claim.

    The right panel shades the bands within which :data:`wcme.claims.PAPER_NUMBER`
    calls a number "holds" and "partly", on a log scale.
    """
    VERDICT_COLORS = claims.VERDICT_COLORS
    tallies = claims.tally(pd.concat([table, goals]))
    numeric = claims.numeric_comparisons(recorded)
    ratio = numeric["measured"] / numeric["paper"]
    fig, (ax_kind, ax) = plt.subplots(
        1,
        2,
        figsize=(12, 0.3 * len(numeric) + 1.5),
        gridspec_kw=dict(width_ratios=(1, 2.2)),
        layout="constrained",
    )
    left = np.zeros(len(tallies))
    for verdict in claims.VERDICTS:
        ax_kind.barh(tallies.index, tallies[verdict], left=left, color=VERDICT_COLORS[verdict], label=verdict)
        left += tallies[verdict].to_numpy()
    ax_kind.invert_yaxis()
    plotting.decorate(ax_kind, title="Verdicts per kind", xlabel="number of claims")
    ax_kind.legend(loc="lower right", fontsize=8)
    position = np.arange(len(numeric))
    ax.axvspan(
        1 / claims.PAPER_NUMBER.partly,
        claims.PAPER_NUMBER.partly,
        color=VERDICT_COLORS["partly"],
        alpha=0.1,
        label=f"partly: within ×{claims.PAPER_NUMBER.partly:.2f}",
    )
    ax.axvspan(
        1 / claims.PAPER_NUMBER.holds,
        claims.PAPER_NUMBER.holds,
        color=VERDICT_COLORS["holds"],
        alpha=0.15,
        label=f"holds: within ×{claims.PAPER_NUMBER.holds:g}",
    )
    ax.axvline(1, color="k", lw=0.8)
    for verdict, color in VERDICT_COLORS.items():
        chosen = (numeric["verdict"] == verdict).to_numpy()
        if chosen.any():
            ax.scatter(ratio[chosen], position[chosen], color=color, zorder=3, label=verdict)
    ax.set_yticks(position, numeric["label"])
    ax.yaxis.tick_right()
    ax.invert_yaxis()
    ax.set_xscale("log")
    low, high = min(ratio.min(), 0.25), max(ratio.max(), 4.0)
    ax.set_xlim(low / 1.3, high * 1.3)
    ticks = [t for t in (0.01, 0.03, 0.1, 0.3, 1, 3, 10, 30, 100) if low / 1.3 <= t <= high * 1.3]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.xaxis.set_minor_formatter(plt.NullFormatter())
    plotting.decorate(
        ax,
        title="Claims with a number in the paper: measured / paper's value",
        xlabel="measured / paper's value (log scale)",
    )
    ax.legend(loc="upper left", fontsize=8)
    return fig


def ledger_headline(table: pd.DataFrame, goals: pd.DataFrame, recorded: dict) -> dict:
    """The ledger's numbers on record: the tallies, Table 1's verdicts per reading, the noise floor's side.

    Parameters
    ----------
    table, goals : pandas.DataFrame
        The ledger and the goals (:func:`wcme.claims.ledger`, :func:`wcme.claims.goals`).
    recorded : dict
        Every notebook's recorded measurements (:func:`wcme.measurements.load`).

    Returns
    -------
    dict
        Keyword arguments for :func:`wcme.measurements.record` under ``claims_ledger``.
    """
    by_label = table.set_index("label")
    default_rows = by_label[by_label.index.str.match(r"Table 1, (mean|max) ")]
    consistent_rows = by_label[by_label.index.str.startswith("Table 1 (paper-consistent, held out)")]
    chose_rows = consistent_rows[consistent_rows.claim.str.contains("this entry chose the reading")]
    judged_rows = consistent_rows.drop(index=chose_rows.index)
    floor_rows = by_label[by_label.index.str.endswith("against the face-sized noise floor")]
    generated = table[table["stable_over_seeds"] != claims.REAL_DATA]
    table1_values = recorded["table1_synthetic_errors"]
    kind_tally = claims.tally(pd.concat([table, goals]))
    defined = {claim.label: claim for claim in claims.default_claims()}

    def verdict_of(label):
        return by_label.loc[label, "verdict"]

    def side_of_floor(component):
        row = floor_rows.loc[f"Table 1, {component} against the face-sized noise floor"]
        return {"holds": "above", "differs": "below", "not resolved": "within"}[row.verdict]

    return dict(
        **{
            f"n_{kind.replace('-', '')}{'' if verdict == 'total' else '_' + verdict.replace(' ', '_')}": int(
                n
            )
            for kind, row in kind_tally.iterrows()
            for verdict, n in row.items()
        },
        **{
            f"default_table1_{verdict.replace(' ', '_')}": int((default_rows.verdict == verdict).sum())
            for verdict in claims.VERDICTS
        },
        **{
            f"consistent_judged_{verdict.replace(' ', '_')}": int((judged_rows.verdict == verdict).sum())
            for verdict in claims.VERDICTS
        },
        consistent_chose_holds=int((chose_rows.verdict == "holds").sum()),
        n_consistent_judged=len(judged_rows),
        n_consistent_chose=len(chose_rows),
        consistent_unstable=int((consistent_rows.stable_over_seeds == "no").sum()),
        n_table1_rows=len(default_rows),
        paper_consistent_reading=table1_values["paper_consistent_reading"],
        default_reading=table1_values["default_reading"],
        **{f"floor_side_{c}": side_of_floor(c.replace("_", " ")) for c in claims.COMPONENT_NAMES},
        n_generated=len(generated),
        n_stable=int((generated.stable_over_seeds == "yes").sum()),
        n_unstable=int((generated.stable_over_seeds == "no").sum()),
        n_one_seed=int(generated.stable_over_seeds.str.startswith("n/a").sum()),
        unstable_claims="; ".join(generated.loc[generated.stable_over_seeds == "no", "label"]) or "none",
        fig2_iteration_verdict=verdict_of("Fig. 2: cos² lowest (iteration axis, paired)"),
        fig2_offset_verdict=verdict_of("Fig. 2: cos² lowest (offset axis, paired)"),
        fig2_iteration_tests=by_label.loc["Fig. 2: cos² lowest (iteration axis, paired)", "measured"],
        fig2_extremes_verdict=verdict_of("Fig. 2: cos and cos⁸ worse than cos²"),
        cos2_3d_verdict=verdict_of("3-D: cos² the best weight power"),
        cos2_3d_tests=claims.sign_tests_text(
            defined["3-D: cos² the best weight power"].measure(recorded["beyond_robustness"])
        ),
        gauss_newton_verdict=verdict_of("Two Gauss-Newton passes suffice"),
        gauss_newton_measured=by_label.loc["Two Gauss-Newton passes suffice", "measured"],
        forehead_verdict=verdict_of("Fig. 6: forehead deforms too"),
        fig7_first_k_verdict=verdict_of("Fig. 7: below 0.3 mm from k = 8"),
        forehead_measured=by_label.loc["Fig. 6: forehead deforms too", "measured"],
        oracle_ratio_verdict=verdict_of("Synthetic: WCME / oracle rotation error"),
        oracle_ratio_range=by_label.loc["Synthetic: WCME / oracle rotation error", "verdict_range"],
        significance=claims.SIGNIFICANCE,
    )


#: The README's summary (``figures/in_brief.md``), filled in from the recorded measurements.
IN_BRIEF = """\
**The tally.** {l[n_paper]} claims of the paper on its own kind of data: {l[n_paper_holds]} hold,
{l[n_paper_partly]} partly, {l[n_paper_differs]} differ, {l[n_paper_not_resolved]} not resolved.
{l[n_standin]} of its claims measured on stand-in real data: {l[n_standin_holds]} hold,
{l[n_standin_partly]} partly, {l[n_standin_differs]} differ, {l[n_standin_not_resolved]} not
resolved. {l[n_goal]} goals of the workbook beyond the paper: {l[n_goal_holds]} hold,
{l[n_goal_partly]} partly, {l[n_goal_differs]} differ. "Not resolved": a paired comparison not
significant at p < {l[significance]:g} (sign test), or a level not distinguishable from what noise
alone gives.

- **Synthetic test (Table 1).** The paper leaves the model's size and the direction and size of
  its deformation open; the Table 1 notebook measures {t[n_readings]} readings. At face size
  ({t[model_width_m]:g} × {t[model_height_m]:g} m, {t[noise_mm]:g} mm noise) least squares on all
  points of the *undeformed* model already errs by {t[noise_floor_mean_rot_x]:.3f} /
  {t[noise_floor_mean_rot_y]:.3f} / {t[noise_floor_mean_rot_z]:.3f}° (x / y / z): the paper's
  {t[paper_mean_rot_x]:g} / {t[paper_mean_rot_y]:g} / {t[paper_mean_rot_z]:g}° are
  {l[floor_side_rot_x]} / {l[floor_side_rot_y]} / {l[floor_side_rot_z]} that floor on every noise draw
  ("within": between the draws' floors); its translation means \
({t[paper_mean_tran_x]:.0e} / {t[paper_mean_tran_y]:.0e} /
  {t[paper_mean_tran_z]:.0e} m) are {l[floor_side_tran_x]} / {l[floor_side_tran_y]} /
  {l[floor_side_tran_z]} the floor ({t[noise_floor_mean_tran_x]:.1e} / {t[noise_floor_mean_tran_y]:.1e}
  / {t[noise_floor_mean_tran_z]:.1e} m). On the default reading WCME is
  {t[wcme_over_oracle_mean_rot_x]:.1f}× a fit on the truly rigid vertices about x. The reading
  closest to the paper's mean rotation errors ({l[paper_consistent_reading]}, chosen on one noise
  draw) matches {l[consistent_judged_holds]} of the {l[n_consistent_judged]} other entries on the
  held-out draws.
- **Fig. 2 (line fitting), on paired trials.** "cos² lowest" at the loop's end:
  {l[fig2_iteration_verdict]} ({l[fig2_iteration_tests]}). With the outliers' offset on the x axis the paired
  order pooled over the offsets is {f[offset_paired_order]} ({l[fig2_offset_verdict]};
  {offset_orders}).
- **Two Gauss-Newton passes**: {l[gauss_newton_verdict]}; the gap to the closed-form solve is
  {gap_1:.0e}° after one pass and {gap_2:.0e}° after two.
- **Talking face (Fig. 5-7, a generated stand-in for the paper's capture).** WCME's head pose
  error is {a[wcme_pose_error_deg]:.3f}° against {a[predefined_pose_error_deg]:.3f}° for the
  forehead points. At the fewest vertices used, {b[min_used_forehead_fraction]:.0%} of them are on
  the forehead ({b[min_used_upper_face_fraction]:.0%} on the upper face), and
  {b[frames_using_all_vertices]} of {b[n_frames]} frames use all {b[n_vertices]} vertices (in a pause
  at most {b[used_in_pauses_max]}). The forehead's deformation level is
  {g[forehead_level]:.4f} against {g[noise_only_forehead_level]:.4f} from noise alone (at most
  {g[noise_only_forehead_level_max]:.4f} over {g[noise_only_draws]} draws): {l[forehead_verdict]}. The
  eigen reconstruction flattens at the noise floor ({e[noise_floor_mm]:.2f} mm): {e[error_k8_mm]:.3f} mm
  at k = 8, so "below 0.3 mm from 8 eigenvectors on" {l[fig7_first_k_verdict]}.
- **Real markers (AnimFace, stand-in).** WCME agrees with a fit on the five skull markers to
  {r[jaw_median_angle_to_skull_deg]:.2f} / {r[cheeks_median_angle_to_skull_deg]:.2f} /
  {r[eyebrows_median_angle_to_skull_deg]:.2f}° (median; jaw / cheeks / eyebrows). Without a floor on
  the rigid set the loop collapses in {r[jaw_collapsed_frames_no_floor]} frames of the jaw clip and
  {r[cheeks_collapsed_frames_no_floor]} of the cheeks clip, with the default floor in
  {r[jaw_collapsed_frames_wcme]} and {r[cheeks_collapsed_frames_wcme]}.
- **Real speech (GRID, {s[n_clips]} talkers, MediaPipe meshes, stand-in).** WCME's rotation is a
  median {s[median_angle_wcme_mediapipe_deg]:.2f}° from MediaPipe's own {s[n_procrustes]}-landmark
  fit. The tracker's movement at rest (RMS, mm) is {rest_noise_text}. The jitter of a fit on all
  landmarks is {s[jitter_over_floor_all]:.0f}× the floor independent noise would set, that of
  MediaPipe's {s[n_procrustes]} weighted landmarks {s[jitter_over_floor_mediapipe]:.1f}× its own.
- **Robustness (synthetic, paper's setting).** WCME is {o[rot_ratio_paper_setting_wcme]:.2f}× the
  oracle and {o[wcme_over_predefined_rot_error]:.2f}× a predefined rigid set. "cos² is the best
  weight", on {o[n_paired_seeds]} paired seeds: {l[cos2_3d_verdict]} (cos² against the others:
  {l[cos2_3d_tests]}).
- **Rigid points from the whole sequence (beyond the paper, goals).** `wcme.estimate_sequence`
  (one rigid set for the whole sequence, from a per-point energy test) is within {q[goal_ratio]:g}× of
  the oracle on {models_within} of the {models_count} synthetic models (worst
  {q[models_max_worst_ratio_sequence]:.3g}×, per-frame WCME's worst {q[models_max_worst_ratio_wcme]:.3g}×)
  and brings the talking face's head-rotation error to {q[talking_face_error_sequence_deg]:.3f}°
  (per-frame WCME {q[talking_face_error_wcme_deg]:.3f}°).
"""


def in_brief(m: dict) -> str:
    """The README's summary: :data:`IN_BRIEF` filled in from every notebook's recorded measurements ``m``."""
    table1_values = m["table1_synthetic_errors"]
    speech = m["real_grid_speech"]
    regions = {"mouth": "mouth", "outline": "outline", "forehead": "forehead", "rest": "elsewhere"}
    rest_noise = sorted(regions, key=lambda r: -speech[f"rest_noise_{r}_mm_mean"])
    rest_noise_text = ", ".join(f"{regions[r]} {speech[f'rest_noise_{r}_mm_mean']:.2f}" for r in rest_noise)
    sequence = m["beyond_sequence"]
    offset_orders = m["fig02_line_fitting"]["offset_orders"]
    offset_orders_text = (
        f"the same at every offset, {min(offset_orders, key=float)}-{max(offset_orders, key=float)} σ"
        if len(set(offset_orders.values())) == 1
        else "at each offset: "
        + "; ".join(f"{k} σ: {offset_orders[k]}" for k in sorted(offset_orders, key=float))
    )
    return IN_BRIEF.format(
        l=m["claims_ledger"],
        t=table1_values,
        f=m["fig02_line_fitting"],
        a=m["fig05a_deformation_error"],
        b=m["fig05b_vertices_used"],
        g=m["fig06_deformation_map"],
        e=m["fig07_eigen_reconstruction"],
        r=m["real_animface_markers"],
        s=speech,
        o=m["beyond_robustness"],
        q=sequence,
        rest_noise_text=rest_noise_text,
        offset_orders=offset_orders_text,
        gap_1=table1_values["gauss_newton_gap_deg"]["1"],
        gap_2=table1_values["gauss_newton_gap_deg"]["2"],
        models_within=sum(
            ratio <= sequence["goal_ratio"] for ratio in sequence["models_worst_ratio_sequence"].values()
        ),
        models_count=len(sequence["models_worst_ratio_sequence"]),
    )
