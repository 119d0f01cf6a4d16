"""Beyond the paper: per-frame WCME against the whole-sequence methods, on the synthetic tests.

The study behind the ``beyond_sequence`` notebook. :func:`wcme.estimate_sequence`
chooses the rigid points from the whole sequence (``method="energy"``, the
default, or ``"denoised"``); here it is compared with per-frame WCME, a simple
per-point prior (:func:`wcme.prior.fit_with_prior`), the fit on all points and
the oracle (least squares on the truly rigid points), all from the method
registry (:mod:`wcme.methods`, study ``"sequence"``):

* the options of the sequence methods chosen on tuning seeds by one rule,
  the lowest worst ratio to the oracle (:func:`worst_ratio`, :func:`choose`);
* goal 1, the synthetic test at several offset directions and model widths
  (:func:`synthetic_table`, :func:`ratios_to_oracle`, :func:`models_table`);
* how far goal 1's reading moves by chance: the same statistic for sets as far from the
  truly rigid set as the default's, wrong at random with no bias (:func:`chance_band`);
* where the excess error sits, by band of deformation amplitude (:func:`band_ratios`);
* goal 2, the robustness study's grid of flexible fractions (:func:`grid_table`);
* the generated talking face (:func:`fit_all` with :data:`TALKING_FACE_METHODS`);
* the speed goal's reading, as ``benchmarks/speed.py`` recorded it (:func:`recorded_speed`);
* the recorded numbers (:func:`headline`).

Every statistic is one of the six of Table 1's rotation rows: the mean and
max absolute error of rot x, y and z over a sequence's frames.
"""

from __future__ import annotations

import inspect
import itertools
import json
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .. import methods as registry
from .. import robustness, synthetic, table1
from ..estimator import ConvergenceWarning
from ..motion import MotionEstimate
from ..paths import BENCHMARK_RESULTS, relative
from ..plotting import decorate, deformation_axis, mark_onsets
from ..sequence import estimate_sequence

#: The notebook's closing "what we found", filled in from its recorded numbers.
FINDINGS = """
* **Options, chosen by the rule on the tuning seeds**: `"energy"` {chosen_options} (worst ratio to the
  oracle {tuning_worst_ratio_chosen:.3g} there), `"denoised"` {chosen_options_denoised}
  ({tuning_worst_ratio_chosen_denoised:.3g}); the package defaults follow the rule: {rule_matches_defaults}.
* **Synthetic models (test seeds)**: the worst of the six ratios to the oracle over the three offset
  directions and two widths is {models_max_worst_ratio_sequence:.2f} for the default method (worst model:
  {models_worst_model_sequence}), {models_max_worst_ratio_denoised:.2f} for `"denoised"` and
  {models_max_worst_ratio_wcme:.2f} for per-frame WCME; the goal is {goal_ratio:.2g}, met: {goal1_met}. With
  its earlier search for the pose error (`pose_search="half"`) the energy test's worst is
  {models_max_worst_ratio_sequence_half:.2f} (per model: {models_worst_ratio_sequence_half}). Per
  model (direction_width): {models_worst_ratio_sequence}. On the default model the mean rot x error is
  {out_of_plane_mean_rot_x_ratio_sequence:.2f}x the oracle's (per-frame WCME
  {out_of_plane_mean_rot_x_ratio_wcme:.2f}x, `"denoised"` {out_of_plane_mean_rot_x_ratio_denoised:.2f}x). On
  the first test seed the test keeps {example_rigid_kept_share:.0%} of the truly rigid points and
  {example_flexible_kept_share:.0%} of the flexible ones: those whose offset fades to a fraction of the
  noise, which no statistic can tell from noise and which bias the fit less than the noise does.
* **How far the synthetic goal's reading moves by chance**: least squares on the truly rigid points less
  as many of
  them, drawn at random, as the default's set is off the truth (its flexible points kept plus its rigid
  points dropped, largest over the test seeds: {models_chance_points_off}) gives a median worst ratio of
  {chance_band_median_lowest:.2f}-{chance_band_median_highest:.2f} over the models and a
  {chance_band_quantile_percent} % quantile of
  {chance_band_quantile_lowest:.2f}-{chance_band_quantile_highest:.2f}
  ({chance_band_draws} draws per test sequence); such a set, wrong at random with no bias, meets the
  synthetic goal on
  its worst test seed in {chance_band_within_goal_lowest:.0%}-{chance_band_within_goal_highest:.0%} of the
  draws, and the default lies above that band (its {chance_band_quantile_percent} % quantile) on
  {chance_band_above_count} of {chance_band_models} models.
* **Robustness grid** ({grid_frames}-frame sequences, {grid_percent_low}-{grid_percent_goal} % flexible):
  worst ratio {grid_worst_ratio_sequence_out_of_plane:.2f} out of the plane and
  {grid_worst_ratio_sequence_in_plane:.2f} in it (`"denoised"` {grid_worst_ratio_denoised_out_of_plane:.2f}
  and {grid_worst_ratio_denoised_in_plane:.2f}, per-frame WCME {grid_worst_ratio_wcme_out_of_plane:.2f} and
  {grid_worst_ratio_wcme_in_plane:.2f}); the goal is {grid_goal_ratio:.2g}, met: {goal2_met}. By fraction
  out of the plane: {grid_worst_ratio_sequence_by_fraction_out_of_plane}; in the plane:
  {grid_worst_ratio_sequence_by_fraction_in_plane}. It first exceeds the goal at a flexible fraction of
  {grid_breakdown_fraction_sequence_out_of_plane:.2g} out of the plane and
  {grid_breakdown_fraction_sequence_in_plane:.2g} in it (nan: nowhere up to {grid_percent_beyond} %). With
  {grid_frames} frames the test has few degrees of freedom and the max over a few frames is noisy.
* **No hand thresholds**: the number of temporal components follows from the noise level estimated from the
  data (Gavish-Donoho, known noise), the cut from the noise-only F distribution at the stated error rate;
  the options were chosen on the tuning seeds above.
* **Talking face** (beside the goals): mean head-rotation error {talking_face_error_sequence_deg:.3g}°
  against {talking_face_error_wcme_deg:.3g}° for per-frame WCME, {talking_face_error_forehead_deg:.3g}° for
  the forehead fit and {talking_face_error_denoised_deg:.3g}° for `"denoised"` (the {prior_percent} % prior:
  {talking_face_error_prior_deg:.3g}°; `"denoised"` with a plain least-squares final fit:
  {talking_face_error_denoised_least_squares_deg:.3g}°).
* **Speed** (`benchmarks/speed.py`, timed on {speed_timed_on}): the default runs at
  {speed_share_sequence_best:.2f} of per-frame WCME's throughput in the best runs and
  {speed_share_sequence_median:.2f} in the median runs, on {speed_frames} frames x {speed_points} points
  (`"denoised"`: {speed_share_sequence_denoised:.2f}); the goal is at least {speed_goal_share:.2g} in both.
* **No collapse**: the fewest points used are {min_points_over_floor_synthetic:.2g}x the floor on the
  synthetic models and {min_points_over_floor_talking_face:.2g}x on the talking face.
"""

#: The study's name in the method registry: :data:`METHODS` (the methods compared, in table
#: order), :data:`LABELS` and :data:`COLORS` come from :mod:`wcme.methods` (:func:`__getattr__`).
STUDY = "sequence"

#: Table 1's rotation columns, whose mean and max are the six statistics.
AXES = ("rot x [deg]", "rot y [deg]", "rot z [deg]")

#: Fits of the talking-face comparison that are registered methods with particular inputs or
#: options: ``{key: (method name, options)}``; ``"forehead"`` fits the face's forehead points.
TALKING_FACE_VARIANTS = {
    "forehead": ("predefined", {}),
    "denoised_least_squares": ("denoised", {"final_fit": "least_squares"}),
}

#: Labels of the variants that the registry's labels do not give.
VARIANT_LABELS = {"denoised_least_squares": "denoised, final_fit='least_squares'"}

#: The fits of the talking-face comparison, in table order.
TALKING_FACE_METHODS = ("wcme", "sequence", "denoised", "prior_90", "denoised_least_squares", "forehead")

#: The methods of the robustness grid and the band table (the oracle is the reference of both).
GRID_METHODS = ("wcme", "sequence", "denoised", "oracle")


def __getattr__(name: str):
    """``METHODS``, ``LABELS`` and ``COLORS`` of this study, read from :mod:`wcme.methods`."""
    if name == "METHODS":
        return registry.study(STUDY)
    if name == "LABELS":
        return {**registry.labels(registry.study(STUDY), context=STUDY), **_variant_labels()}
    if name == "COLORS":
        colours = registry.colors(registry.study(STUDY))
        return {**colours, **{key: registry.get(m).color for key, (m, _) in TALKING_FACE_VARIANTS.items()}}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _variant_labels() -> dict[str, str]:
    return {
        key: VARIANT_LABELS.get(key) or registry.labels([name], context=STUDY)[name]
        for key, (name, _) in TALKING_FACE_VARIANTS.items()
    }


def axis_errors(sequence, result: MotionEstimate) -> pd.Series:
    """Mean and max absolute error per rotation axis, a Series of 6 (degrees), index (statistic, axis)."""
    errors = sequence.pose_errors(result)[list(AXES)]
    return pd.concat({"mean": errors.mean(), "max": errors.max()})


def fit_one(name: str, sequence, *, predefined=None) -> MotionEstimate:
    """Fit the registered method (or talking-face variant) ``name`` to a generated sequence.

    The truly rigid points (for the oracle) come from the sequence when it has
    them; ``predefined`` is the point set of ``"forehead"`` (default: the
    talking face's forehead region).
    """
    method, options = TALKING_FACE_VARIANTS.get(name, (name, {}))
    if name == "forehead" and predefined is None:
        predefined = sequence.face.mask("forehead")
    return registry.fit(
        method,
        sequence.reference,
        sequence.frames,
        rigid_mask=getattr(sequence, "rigid_mask", None),
        predefined=predefined,
        **options,
    )


def fit_all(sequence, names: Iterable[str] | None = None) -> dict[str, MotionEstimate]:
    """Every method's :class:`~wcme.MotionEstimate` on one sequence, ``{name: result}``.

    ``names`` defaults to :data:`METHODS`. WCME's convergence warnings are not
    shown (each result's ``converged`` counts them).
    """
    names = registry.study(STUDY) if names is None else tuple(names)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return {name: fit_one(name, sequence) for name in names}


# ---------------------------------------------------------------------------------------------
# Choosing the options of the sequence methods


def package_defaults() -> dict:
    """The defaults of :func:`wcme.estimate_sequence`'s keyword options, ``{option: default}``."""
    return {
        name: p.default
        for name, p in inspect.signature(estimate_sequence).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def oracle_errors(sequences: Mapping[int, object]) -> dict[int, pd.Series]:
    """:func:`axis_errors` of the oracle on each sequence, ``{seed: Series}``."""
    return {seed: axis_errors(s, fit_one("oracle", s)) for seed, s in sequences.items()}


def worst_ratio(options: dict, sequences: Mapping[int, object], oracle: Mapping[int, pd.Series]) -> float:
    """Worst ratio to the oracle over the six statistics and the sequences, of
    ``estimate_sequence(..., **options)``.

    Parameters
    ----------
    options : dict
        Options of :func:`wcme.estimate_sequence`.
    sequences : dict of {seed: SyntheticSequence}
    oracle : dict of {seed: Series}
        :func:`oracle_errors` of ``sequences``.
    """
    ratios = [
        axis_errors(s, estimate_sequence(s.reference, s.frames, **options)) / oracle[seed]
        for seed, s in sequences.items()
    ]
    return float(pd.concat(ratios).max())


def choose(
    candidates: Sequence[dict], sequences: Mapping[int, object], oracle: Mapping[int, pd.Series]
) -> tuple[dict, pd.Series, float]:
    """The rule: the candidate with the lowest :func:`worst_ratio` (the first listed on a tie).

    Returns
    -------
    chosen : dict
        The chosen options.
    table : pandas.Series
        Every candidate's worst ratio, by its options (``method`` left out).
    worst : float
        The chosen candidate's worst ratio.
    """
    scores = {tuple(sorted(o.items())): worst_ratio(o, sequences, oracle) for o in candidates}
    table = pd.Series(
        {", ".join(f"{k}={v}" for k, v in key if k != "method"): v for key, v in scores.items()},
        name="worst ratio to the oracle (tuning seeds)",
    )
    return dict(min(scores, key=scores.get)), table, min(scores.values())


def sensitivity(variants: Mapping[str, dict], sequences, oracle) -> pd.Series:
    """:func:`worst_ratio` of each named set of options, a Series by name (not part of any choice)."""
    return pd.Series(
        {name: worst_ratio(options, sequences, oracle) for name, options in variants.items()},
        name="worst ratio to the oracle (tuning seeds)",
    )


def rule_matches_defaults(energy_chosen: dict, denoised_chosen: dict) -> bool:
    """Whether :func:`wcme.estimate_sequence`'s defaults are the options the rule chose
    (``"energy"`` the default method, its final fit trimmed, its offset the median)."""
    defaults = package_defaults()
    expected = {
        "method": "energy",
        **energy_chosen,
        "final_fit": "trimmed",
        "offset": "median",
        **{k: v for k, v in denoised_chosen.items() if k != "method"},
    }
    return all(defaults[k] == v for k, v in expected.items())


# ---------------------------------------------------------------------------------------------
# Goal 1: the synthetic test at several models


def synthetic_table(seeds: Iterable[int], **sequence_options) -> pd.DataFrame:
    """Rows (seed, method), columns the six statistics and the fewest points used.

    One :func:`wcme.synthetic.make_sequence` per seed (``default_rng(seed)``),
    every method of :data:`METHODS` fitted to it.
    """
    return synthetic_fits(seeds, **sequence_options)[0]


def synthetic_fits(seeds: Iterable[int], **sequence_options) -> tuple[pd.DataFrame, dict]:
    """:func:`synthetic_table` and what it was computed from, without fitting twice.

    Returns
    -------
    table : pandas.DataFrame
        :func:`synthetic_table`.
    fits : dict of {seed: (SyntheticSequence, {method: MotionEstimate})}
        Each seed's sequence and every method's result on it (for
        :func:`chance_band`, which needs the default method's chosen points).
    """
    rows, fits = {}, {}
    for seed in seeds:
        sequence = synthetic.make_sequence(np.random.default_rng(seed), **sequence_options)
        fits[seed] = (sequence, fit_all(sequence))
        for name, result in fits[seed][1].items():
            rows[(seed, name)] = pd.concat(
                [axis_errors(sequence, result), pd.Series({("min points used", ""): result.n_rigid.min()})]
            )
    table = pd.DataFrame(rows).T
    table.index.names = ["seed", "method"]
    return table, fits


def ratios_to_oracle(table: pd.DataFrame) -> pd.DataFrame:
    """Each method's statistics over the oracle's on the same seed (points used dropped)."""
    stats = table.loc[:, ["mean", "max"]]
    return stats.div(stats.xs("oracle", level="method"), level="seed")


def models(directions_deg: Mapping[str, float], widths_m: Sequence[float]) -> dict:
    """Goal 1's models: ``{(direction label, width): make_sequence options}`` (height 1.5 × width)."""
    return {
        (direction, width): dict(offset_direction_deg=angle, width=width, height=1.5 * width)
        for (direction, angle), width in itertools.product(directions_deg.items(), widths_m)
    }


def models_table(model_ratios: Mapping[tuple, pd.DataFrame]) -> pd.DataFrame:
    """The worst of the six ratios over the seeds, per model (rows) and method (columns)."""
    goal = pd.DataFrame(
        {key: ratio.max(axis=1).groupby(level="method").max() for key, ratio in model_ratios.items()}
    ).T.loc[:, list(registry.study(STUDY))]
    goal.index.names = ["offset direction", "width [m]"]
    return goal


def by_method(ratio: pd.DataFrame, how: str) -> pd.DataFrame:
    """A model's ratios pooled over the seeds (``how``: ``"mean"`` or ``"max"``), one row per method."""
    return getattr(ratio.groupby(level="method"), how)().loc[list(registry.study(STUDY))]


# ---------------------------------------------------------------------------------------------
# How far goal 1's ratio moves by chance


def points_off(chosen, rigid_mask) -> int:
    """How many points a chosen set differs from the truly rigid set by: the flexible points it
    keeps plus the rigid points it drops.

    Parameters
    ----------
    chosen : (N,) or (F, N) bool array
        The points chosen (per frame for ``(F, N)``, as :attr:`wcme.MotionEstimate.rigid`);
        with a set per frame, the largest difference over the frames.
    rigid_mask : (N,) bool array
        The truly rigid points.
    """
    chosen, rigid = np.asarray(chosen), np.asarray(rigid_mask)
    if chosen.dtype != bool or rigid.dtype != bool:
        raise ValueError("chosen and rigid_mask must be boolean masks of the points (True: rigid)")
    if rigid.ndim != 1 or chosen.ndim not in (1, 2) or chosen.shape[-1] != rigid.shape[0]:
        raise ValueError(
            f"chosen has shape {chosen.shape} and rigid_mask {rigid.shape}: expected (N,) or (F, N) "
            "and (N,), with the same number of points N"
        )
    return int(np.max((chosen != rigid).sum(axis=-1)))


def chance_ratios(
    sequence, m: int, draws: int, rng: np.random.Generator, oracle: pd.Series | None = None
) -> np.ndarray:
    """The worst of the six ratios to the oracle of least squares on the truly rigid points
    less ``m`` of them drawn at random, ``(draws,)``.

    The fit is the oracle's estimator (the registry's ``"predefined"`` least squares) on the
    thinned set; the oracle is the same fit on every truly rigid point, so ``m=0`` gives 1.
    ``oracle``: its :func:`axis_errors` on ``sequence`` when already fitted (else fitted here).
    """
    rigid = np.flatnonzero(sequence.rigid_mask)
    if not 0 <= m <= rigid.size - 3:
        raise ValueError(
            f"m={m} points cannot be removed from {rigid.size} rigid points: "
            f"a rigid fit keeps at least 3, so m must be in 0..{rigid.size - 3}"
        )
    if oracle is None:
        oracle = axis_errors(sequence, fit_one("oracle", sequence))
    ratios = np.empty(draws)
    for draw in range(draws):
        kept = np.asarray(sequence.rigid_mask, dtype=bool).copy()
        kept[rng.choice(rigid, size=m, replace=False)] = False
        fit = registry.fit("predefined", sequence.reference, sequence.frames, predefined=kept)
        ratios[draw] = float((axis_errors(sequence, fit) / oracle).max())
    return ratios


def chance_band(
    fits: Mapping[object, Mapping[int, tuple]],
    *,
    method: str = "sequence",
    draws: int = 20,
    quantile: float = 0.9,
    seed: int = 0,
    goal: float | None = None,
) -> pd.DataFrame:
    """Goal 1's ratio against how far it moves by chance: per model, the worst ratio of
    ``method`` beside the same statistic for sets as far from the truth, wrong at random.

    On each sequence, ``m`` = :func:`points_off` of the set ``method`` chose (its flexible
    points kept plus its rigid points dropped); then ``draws`` times, least squares on the
    truly rigid points less ``m`` of them at random (:func:`chance_ratios`): a set as far from
    the truth as the method's, wrong among the rigid points only, so with no bias added. The
    band is what the statistic does by the thinning alone.

    Parameters
    ----------
    fits : dict of {model: {seed: (SyntheticSequence, {method: MotionEstimate})}}
        Per model, :func:`synthetic_fits`' second output (``"oracle"`` among the methods).
    method : str
        The method whose chosen sets set ``m`` (default: the default method, ``"sequence"``).
    draws : int
        Random sets per sequence.
    quantile : float in (0, 1)
        The band's high quantile.
    seed : int
        Seeds the draws: one generator per model and sequence, spawned in order from
        ``numpy.random.SeedSequence(seed)``.
    goal : float, optional
        Goal 1's ratio: when given, also the share of the draws whose worst over the seeds
        is within it (column ``band within goal``).

    Returns
    -------
    pandas.DataFrame
        One row per model: ``method`` (its worst of the six ratios over the seeds, goal 1's
        reading), ``points off`` (the largest ``m`` over the seeds), ``band median`` and
        ``band quantile`` (over the draws and seeds, of each draw's worst of the six ratios),
        ``band quantile, worst seed`` (over the draws, of the worst over the seeds: the band of
        goal 1's reading itself), ``above band`` (``method``'s worst above that last one) and,
        with ``goal``, ``band within goal``.
    """
    if isinstance(draws, bool) or not isinstance(draws, (int, np.integer)) or draws < 1:
        raise ValueError(f"draws={draws!r} must be a positive whole number of random sets per sequence")
    if not 0.0 < quantile < 1.0:
        raise ValueError(f"quantile={quantile!r} must lie strictly between 0 and 1 (e.g. 0.9)")
    if not fits:
        raise ValueError("fits is empty: pass {model: synthetic_fits(seeds, ...)[1]} for at least one model")
    rows = {}
    for model_seed, (model, by_seed) in zip(np.random.SeedSequence(seed).spawn(len(fits)), fits.items()):
        if not by_seed:
            raise ValueError(f"model {model!r} has no sequences: give it at least one seed's fits")
        worst, offs, band = [], [], []
        for sequence_seed, (sequence, results) in zip(model_seed.spawn(len(by_seed)), by_seed.values()):
            missing = [name for name in (method, "oracle") if name not in results]
            if missing:
                raise ValueError(
                    f"model {model!r}: the fits have no {missing}: fit them (synthetic_fits fits every "
                    f"method of the study) or choose method= among {sorted(results)}"
                )
            oracle = axis_errors(sequence, results["oracle"])
            worst.append(float((axis_errors(sequence, results[method]) / oracle).max()))
            offs.append(points_off(results[method].rigid, sequence.rigid_mask))
            band.append(
                chance_ratios(sequence, offs[-1], draws, np.random.default_rng(sequence_seed), oracle)
            )
        band = np.array(band)  # (seeds, draws)
        rows[model] = {
            method: max(worst),
            "points off": max(offs),
            "band median": float(np.median(band)),
            "band quantile": float(np.quantile(band, quantile)),
            "band quantile, worst seed": float(np.quantile(band.max(axis=0), quantile)),
        }
        rows[model]["above band"] = bool(rows[model][method] > rows[model]["band quantile, worst seed"])
        if goal is not None:
            rows[model]["band within goal"] = float(np.mean(band.max(axis=0) <= goal))
    table = pd.DataFrame(rows).T
    floats = [c for c in table.columns if c not in ("points off", "above band")]
    return table.astype({**dict.fromkeys(floats, float), "points off": int, "above band": bool})


def chance_band_headline(band: pd.DataFrame) -> dict:
    """:func:`chance_band`'s recorded numbers, dicts keyed by :func:`model_name` (as
    ``models_worst_ratio_sequence``) and their range over the models.

    Keys: ``models_chance_band_median``, ``models_chance_band_quantile`` (the band's quantile
    over draws and seeds), ``models_chance_band_worst_seed_quantile``, ``models_chance_points_off``,
    ``models_above_chance_band``, with ``goal`` ``models_chance_band_within_goal``; and
    ``chance_band_median_lowest`` / ``_highest``, ``chance_band_quantile_lowest`` / ``_highest``,
    (with ``goal``) ``chance_band_within_goal_lowest`` / ``_highest``, ``chance_band_above_count``,
    ``chance_band_models``.
    """
    columns = {
        "models_chance_band_median": "band median",
        "models_chance_band_quantile": "band quantile",
        "models_chance_band_worst_seed_quantile": "band quantile, worst seed",
        "models_chance_points_off": "points off",
        "models_above_chance_band": "above band",
        "models_chance_band_within_goal": "band within goal",
    }
    values = {
        key: {model_name(m): v for m, v in zip(band.index, band[column].tolist())}
        for key, column in columns.items()
        if column in band
    }
    for key, column in (
        ("median", "band median"),
        ("quantile", "band quantile"),
        ("within_goal", "band within goal"),
    ):
        if column not in band:
            continue
        values[f"chance_band_{key}_lowest"] = float(band[column].min())
        values[f"chance_band_{key}_highest"] = float(band[column].max())
    values["chance_band_above_count"] = int(band["above band"].sum())
    values["chance_band_models"] = len(band)
    return values


def band_ratios(seeds: Iterable[int], bands_mm: Sequence[float]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Mean rotation error by band of deformation amplitude over the oracle's in the same frames.

    Pooled over one default sequence per seed; methods of :data:`GRID_METHODS`.

    Returns
    -------
    by_band : pandas.DataFrame
        :func:`wcme.table1.mean_by_amplitude` of the pooled frames (with ``frames``).
    ratio : pandas.DataFrame
        Each method's mean error over the oracle's, per band.
    """
    tables = []
    for seed in seeds:
        sequence = synthetic.make_sequence(np.random.default_rng(seed))
        tables.append(table1.frame_errors(sequence, fit_all(sequence, GRID_METHODS)))
    by_band = table1.mean_by_amplitude(pd.concat(tables, ignore_index=True), edges_mm=bands_mm)
    return by_band, by_band.drop(columns=["frames", "oracle"]).div(by_band["oracle"], axis=0)


# ---------------------------------------------------------------------------------------------
# Goal 2: the robustness grid


def grid_table(
    grid_seed: int,
    fractions: Sequence[float],
    directions: Mapping[str, float | None],
    *,
    noise: float = 0.001,
    max_deformation: float = 0.02,
) -> pd.DataFrame:
    """Worst ratio to the oracle over the six statistics on the robustness study's grid.

    Parameters
    ----------
    grid_seed : int
        Seeds the replicates' seeds (as the robustness notebook does): one per
        replicate of :func:`wcme.robustness.quick_design`.
    fractions : sequence of float
        Flexible fractions.
    directions : dict of {label: offset direction in degrees, or None for the default}
    noise, max_deformation : float, metres
        The paper's setting.

    Returns
    -------
    pandas.DataFrame
        One row per direction, fraction, replicate and method (per-frame WCME
        and the two sequence methods), column ``worst ratio``.
    """
    design = robustness.quick_design()
    seeds = [int(s) for s in np.random.default_rng(grid_seed).integers(0, 2**32, design.n_seeds)]
    rows = []
    for (direction, angle), fraction, (replicate, seed) in itertools.product(
        directions.items(), fractions, enumerate(seeds)
    ):
        design_here = robustness.quick_design(sequence_options={"offset_direction_deg": angle})
        sequence = robustness.make_study_sequence(
            seed, design_here, flexible_fraction=fraction, noise=noise, max_deformation=max_deformation
        )
        stats = {
            name: axis_errors(sequence, result) for name, result in fit_all(sequence, GRID_METHODS).items()
        }
        for name in GRID_METHODS[:-1]:
            rows.append(
                {
                    "offsets": direction,
                    "flexible fraction": fraction,
                    "replicate": replicate,
                    "method": name,
                    "worst ratio": float((stats[name] / stats["oracle"]).max()),
                }
            )
    return pd.DataFrame(rows)


def breakdown_fraction(grid: pd.DataFrame, direction: str, method: str, goal: float) -> float:
    """The smallest flexible fraction where the worst ratio over the replicates exceeds ``goal``
    (NaN: nowhere in the grid)."""
    by_fraction = grid.groupby(["offsets", "method", "flexible fraction"])["worst ratio"].max()
    fractions = sorted(set(grid["flexible fraction"]))
    over = [f for f in fractions if by_fraction[direction, method, f] > goal]
    return float(min(over)) if over else float("nan")


# ---------------------------------------------------------------------------------------------
# The recorded numbers


def model_name(key: tuple) -> str:
    """A model's key in the measurements: ``(direction label, width)`` -> ``"30deg_0.2m"``."""
    direction, width = key
    return f"{direction.split('°')[0]}deg_{width:g}m"


def worst_by_seed(ratio: pd.DataFrame, method: str, seeds: Iterable[int]) -> dict[str, float]:
    """The worst of the six ratios of ``method`` on each seed, ``{str(seed): ratio}``."""
    return {str(seed): float(ratio.loc[(seed, method)].max()) for seed in seeds}


def recorded_speed(path: Path | str = BENCHMARK_RESULTS) -> dict:
    """The speed goal's reading: ``estimate_sequence``'s throughput over ``estimate``'s.

    Timings belong to a benchmark, not to a notebook (they move with the
    machine and its load): this reads what ``benchmarks/speed.py`` measured
    in one run of both, on its synthetic sequence, and says when.

    Returns
    -------
    dict
        ``speed_share_sequence`` (the default method's throughput over
        ``wcme.estimate``'s: the lower of the best runs' ratio,
        ``speed_share_sequence_best``, and the median runs',
        ``speed_share_sequence_median``), ``speed_share_sequence_denoised`` (best runs),
        ``speed_frames``, ``speed_points``, ``speed_timed_on`` (the date) and
        ``speed_goal_share`` (the goal the benchmark judged it against).
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(
            f"{relative(path)} does not exist: run `python benchmarks/speed.py` (or with "
            "`--sequence-only --write` to time estimate_sequence alone)"
        )
    results = json.loads(path.read_text(encoding="utf-8"))
    timing = results.get("sequence")
    if not timing or "machine" not in timing:
        raise ValueError(
            f"{relative(path)} has no dated estimate_sequence timing: run "
            "`python benchmarks/speed.py --sequence-only --write`"
        )
    seconds = {name: row["seconds"] for name, row in timing["methods"].items()}
    per_frame = seconds["wcme.estimate"]
    best = per_frame / seconds["wcme.estimate_sequence"]
    median = {name: row.get("median_seconds", row["seconds"]) for name, row in timing["methods"].items()}
    median_share = median["wcme.estimate"] / median["wcme.estimate_sequence"]
    return {
        "speed_share_sequence": min(best, median_share),
        "speed_share_sequence_best": best,
        "speed_share_sequence_median": median_share,
        "speed_share_sequence_denoised": per_frame / seconds['wcme.estimate_sequence, method="denoised"'],
        "speed_frames": int(timing["n_frames"]),
        "speed_points": int(timing["n_points"]),
        "speed_timed_on": str(timing["machine"]["date"]),
        "speed_goal_share": float(timing["goal_share"]),
    }


def headline(
    *,
    goals: Mapping[str, float],
    chosen: Mapping[str, tuple[dict, float]],
    rule_matches: bool,
    goal1: pd.DataFrame,
    model_tables: Mapping[tuple, pd.DataFrame],
    default_ratio: pd.DataFrame,
    in_plane_ratio: pd.DataFrame,
    test_seeds: Sequence[int],
    band_ratio: pd.DataFrame,
    grid: pd.DataFrame,
    goal_grid_fraction: float,
    face_errors: pd.DataFrame,
    face_results: Mapping[str, MotionEstimate],
    floors: Mapping[str, int],
    example_kept_shares: tuple[float, float],
) -> dict:
    """The study's recorded numbers, by key (what ``measurements.record("beyond_sequence", ...)`` keeps).

    Parameters
    ----------
    goals : dict
        ``{"goal_ratio": ..., "grid_goal_ratio": ...}``: goal 1's and goal 2's ratios.
    chosen : dict
        ``{"energy": (options, tuning worst ratio), "denoised": (...)}`` from :func:`choose`.
    rule_matches : bool
        :func:`rule_matches_defaults`.
    goal1 : pandas.DataFrame
        :func:`models_table`.
    model_tables : dict
        :func:`synthetic_table` per model.
    default_ratio, in_plane_ratio : pandas.DataFrame
        :func:`ratios_to_oracle` of the default model and the in-plane one.
    test_seeds : sequence of int
    band_ratio : pandas.DataFrame
        :func:`band_ratios`' ratio table.
    grid : pandas.DataFrame
        :func:`grid_table`.
    goal_grid_fraction : float
        Goal 2 holds up to this flexible fraction.
    face_errors : pandas.DataFrame
        Rotation error per frame (rows) of each talking-face fit (columns).
    face_results : dict
        The talking-face fits.
    floors : dict
        ``{"synthetic": ..., "talking_face": ...}``: the rigid floor in points.
    example_kept_shares : (float, float)
        Shares of truly rigid and of flexible points the default method kept on the example.
    """
    goal_ratio, grid_goal_ratio = goals["goal_ratio"], goals["grid_goal_ratio"]
    (energy_chosen, energy_worst), (denoised_chosen, denoised_worst) = chosen["energy"], chosen["denoised"]
    summary_out = by_method(default_ratio, "mean")
    worst_out, worst_in = by_method(default_ratio, "max"), by_method(in_plane_ratio, "max")
    grid_goal_worst = (
        grid[grid["flexible fraction"] <= goal_grid_fraction]
        .groupby(["offsets", "method"])["worst ratio"]
        .max()
    )
    by_fraction = grid.groupby(["offsets", "method", "flexible fraction"])["worst ratio"].max()
    fractions = sorted(set(grid["flexible fraction"]))
    values = {
        "goal_ratio": goal_ratio,
        "grid_goal_ratio": grid_goal_ratio,
        "chosen_options": ", ".join(f"{k}={v}" for k, v in energy_chosen.items()),
        "chosen_options_denoised": ", ".join(f"{k}={v}" for k, v in denoised_chosen.items() if k != "method"),
        "rule_matches_defaults": bool(rule_matches),
        "tuning_worst_ratio_chosen": float(energy_worst),
        "tuning_worst_ratio_chosen_denoised": float(denoised_worst),
        "models_worst_model_sequence": model_name(goal1["sequence"].idxmax()),
        "goal1_met": bool(goal1["sequence"].max() <= goal_ratio),
        "goal2_met": bool(
            max(grid_goal_worst["out of plane", "sequence"], grid_goal_worst["in plane", "sequence"])
            <= grid_goal_ratio
        ),
    }
    for method in ("sequence", "denoised", "wcme"):
        values[f"models_worst_ratio_{method}"] = {model_name(k): float(v) for k, v in goal1[method].items()}
        values[f"models_max_worst_ratio_{method}"] = float(goal1[method].max())
        values[f"band_ratio_{method}"] = {band: float(v) for band, v in band_ratio[method].items()}
        values[f"in_plane_worst_ratio_{method}"] = float(worst_in.loc[method].max())
        values[f"out_of_plane_mean_rot_x_ratio_{method}"] = float(
            summary_out.loc[method, ("mean", "rot x [deg]")]
        )
        for direction in ("out of plane", "in plane"):
            key = direction.replace(" ", "_")
            values[f"grid_worst_ratio_{method}_{key}"] = float(grid_goal_worst[direction, method])
    # the energy test with its earlier search for the pose error, on goal 1's models only
    values["models_worst_ratio_sequence_half"] = {
        model_name(k): float(v) for k, v in goal1["sequence_half"].items()
    }
    values["models_max_worst_ratio_sequence_half"] = float(goal1["sequence_half"].max())
    for method, key in (
        ("sequence", "sequence"),
        ("denoised", "denoised"),
        ("wcme", "wcme"),
        ("prior_90", "prior"),
    ):
        values[f"out_of_plane_worst_ratio_{key}"] = float(worst_out.loc[method].max())
    values["out_of_plane_worst_ratio_sequence_by_seed"] = worst_by_seed(default_ratio, "sequence", test_seeds)
    values["in_plane_worst_ratio_sequence_by_seed"] = worst_by_seed(in_plane_ratio, "sequence", test_seeds)
    for direction in ("out of plane", "in plane"):
        key = direction.replace(" ", "_")
        values[f"grid_beyond_worst_ratio_sequence_{key}"] = float(
            by_fraction[direction, "sequence", fractions[-1]]
        )
        values[f"grid_breakdown_fraction_sequence_{key}"] = breakdown_fraction(
            grid, direction, "sequence", grid_goal_ratio
        )
        values[f"grid_worst_ratio_sequence_by_fraction_{key}"] = {
            f"{f:g}": float(by_fraction[direction, "sequence", f]) for f in fractions
        }
    for name, key in (
        ("sequence", "sequence"),
        ("denoised", "denoised"),
        ("wcme", "wcme"),
        ("forehead", "forehead"),
        ("prior_90", "prior"),
        ("denoised_least_squares", "denoised_least_squares"),
    ):
        values[f"talking_face_error_{key}_deg"] = float(face_errors[name].mean())
    values["talking_face_max_error_sequence_deg"] = float(face_errors["sequence"].max())
    values["talking_face_max_error_wcme_deg"] = float(face_errors["wcme"].max())
    values["min_points_over_floor_synthetic"] = float(
        min(
            (table.xs("sequence", level="method")[("min points used", "")] / floors["synthetic"]).min()
            for table in model_tables.values()
        )
    )
    values["min_points_over_floor_talking_face"] = float(
        face_results["sequence"].n_rigid.min() / floors["talking_face"]
    )
    values["example_rigid_kept_share"], values["example_flexible_kept_share"] = map(
        float, example_kept_shares
    )
    return values


# ---------------------------------------------------------------------------------------------
# Figures


def sequence_study_figure(sequence, results: dict, grid, *, grid_goal_ratio: float) -> Figure:
    """Left: rot x error per frame of each method on one sequence, with the deformation amplitude.
    Right: worst ratio to the oracle over the robustness grid (median over seeds, bars their range).

    Parameters
    ----------
    sequence : wcme.synthetic.SyntheticSequence
    results : dict of {name: MotionEstimate}
        ``"wcme"``, ``"denoised"``, ``"sequence"`` and ``"oracle"`` on ``sequence``.
    grid : pandas.DataFrame
        :func:`wcme.studies.sequence_study.grid_table`.
    grid_goal_ratio : float
        Goal 2's ratio, drawn as a dotted line.
    """
    labels, colours = __getattr__("LABELS"), __getattr__("COLORS")  # this study's, from the registry
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for name in ("wcme", "denoised", "sequence", "oracle"):
        series = sequence.pose_errors(results[name])["rot x [deg]"]
        axes[0].plot(series.index, series, lw=0.9, label=labels[name], color=colours[name])
    twin = deformation_axis(
        axes[0], np.arange(sequence.n_frames), 1000 * sequence.amplitude, ylabel="handle offset [mm]"
    )
    axes[0].set_zorder(twin.get_zorder() + 1)
    axes[0].patch.set_visible(False)
    decorate(
        axes[0],
        title="Synthetic test (default offsets): rot x error",
        xlabel="frame",
        ylabel="absolute error [deg]",
    )
    for (direction, name), style in zip(
        itertools.product(("out of plane", "in plane"), ("wcme", "sequence", "denoised")),
        ("-o", "-s", "-^", "--o", "--s", "--^"),
    ):
        part = grid[(grid.offsets == direction) & (grid.method == name)].groupby("flexible fraction")
        median, low, high = (
            part["worst ratio"].median(),
            part["worst ratio"].min(),
            part["worst ratio"].max(),
        )
        axes[1].errorbar(
            100 * median.index,
            median,
            yerr=[median - low, high - median],
            fmt=style,
            capsize=3,
            ms=4,
            label=f"{labels[name]}, {direction}",
            color=colours[name],
        )
    axes[1].axhline(grid_goal_ratio, color="black", ls=":", lw=0.8, label=f"goal ({grid_goal_ratio:g}x)")
    decorate(
        axes[1],
        title="Robustness grid: worst ratio to the oracle",
        xlabel="flexible vertices [%]",
        ylabel="worst of the 6 ratios",
        yscale="log",
    )
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    return fig


def talking_face_errors_figure(face, face_errors, names: Sequence[str]) -> Figure:
    """Head rotation error against the truth per frame of the talking face, one line per fit in ``names``,
    with the word onsets marked."""
    labels, colours = __getattr__("LABELS"), __getattr__("COLORS")  # this study's, from the registry
    fig, ax = plt.subplots(figsize=(10, 3.6))
    for name in names:
        ax.plot(face_errors.index, face_errors[name], lw=0.8, label=labels[name], color=colours[name])
    mark_onsets(ax, face.time[face.word_onsets], face.words)
    decorate(
        ax,
        title="Talking face: head rotation error against the truth",
        xlabel="time [s]",
        ylabel="angle [deg]",
    )
    fig.tight_layout()
    return fig
