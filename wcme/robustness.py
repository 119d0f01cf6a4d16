"""Beyond the paper: how WCME and the robust estimators hold up, one factor at a time.

A Monte Carlo study on the synthetic test model (:mod:`wcme.synthetic`).
From the paper's setting (half the vertices flexible, σ = 1 mm noise, 20 mm
peak deformation, ``cos²`` weights, closed-form solver) one factor at a time
is swept:

* the fraction of flexible vertices;
* the noise σ;
* the peak deformation amplitude;
* the weight power ``p`` of WCME, with each solver (closed form and the
  paper's linearised one).

Every method of :data:`METHODS` is fitted to the same sequences (the same
noise draw for every value of a factor within a replicate: common random
numbers, so differences between values are not noise of the draw), and
:func:`sequence_metrics` scores each fit against the ground truth:

* rotation error (angle of the residual rotation, degrees) and translation
  error (of the head pose, millimetres), per frame, then averaged;
* the ratio of each error to the oracle's (the least-squares fit on the
  truly rigid vertices) on the same sequence;
* precision and recall of the set of vertices a method classed rigid,
  against a per-frame truth: a vertex is truly rigid in a frame when its
  deformation there is at most ``rigid_tolerance`` (default 1 mm, the
  paper's noise σ). Vertices of the rigid part never deform, so they are
  always truly rigid; a flexible vertex counts as rigid while it moves less
  than the tolerance (at rest, and where the deformation fades out);
* iterations to converge (re-weighting iterations of WCME and IRLS,
  concentration steps of LTS, 0 for the one-shot fits).

:func:`breakdown_points` turns the flexible-fraction sweep into one number
per method: the smallest swept fraction at which the method's median
rotation-error ratio to the oracle exceeds a stated ``neighbourhood``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
import trimesh
from numpy.typing import ArrayLike
from tqdm import tqdm

from . import methods
from .estimator import ConvergenceWarning
from .motion import MotionEstimate
from .options import DEFAULT_POWER
from .synthetic import SyntheticSequence, make_sequence

#: The study's name in the method registry: :data:`METHODS` (the methods compared, in the order
#: of tables and legends), :data:`METHOD_LABELS` (their names in tables and plots, with WCME's
#: linearised solver of the power sweep) and :data:`METHOD_STYLES` (their line styles) come from
#: :mod:`wcme.methods` on every access (:func:`__getattr__`).
STUDY = "robustness"

#: The WCME variant of the power sweep that is not a method of its own here (the other solver).
SOLVER_VARIANTS = ("wcme_linearised",)


def __getattr__(name: str):
    """``METHODS``, ``METHOD_LABELS`` and ``METHOD_STYLES`` of this study, from :mod:`wcme.methods`."""
    if name == "METHODS":
        return methods.study(STUDY)
    if name == "METHOD_LABELS":
        return methods.labels((*methods.study(STUDY), *SOLVER_VARIANTS))
    if name == "METHOD_STYLES":
        return methods.styles((*methods.study(STUDY), *SOLVER_VARIANTS))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _study_methods() -> tuple[str, ...]:
    return methods.study(STUDY)


#: The swept factors: column name in the results, label with unit, and the
#: scale from the stored value (metres or a fraction) to the label's unit.
FACTORS = {
    "flexible_fraction": ("flexible vertices [%]", 100.0),
    "noise": ("noise σ [mm]", 1000.0),
    "max_deformation": ("peak deformation [mm]", 1000.0),
    "power": ("weight power p (cos^p)", 1.0),
}

#: The paper's setting (section 2.2), which every sweep starts from.
PAPER_SETTING = {"flexible_fraction": 0.5, "noise": 0.001, "max_deformation": 0.02, "power": 2}

#: Metrics of :func:`sequence_metrics`, in table order.
METRICS = (
    "rot_error_deg",
    "rot_error_max_deg",
    "rot_error_deformed_deg",
    "tran_error_mm",
    "rot_ratio",
    "tran_ratio",
    "rigid_precision",
    "rigid_recall",
    "used_fraction",
    "iterations",
    "converged_fraction",
)


@dataclass(frozen=True)
class StudyDesign:
    """What the study sweeps and how large it is.

    Attributes
    ----------
    n_seeds : int
        Monte Carlo replicates (independent noise draws) per setting.
    n_frames, rest_frames, deform_frames : int
        Length of each sequence and of its alternating rest and deformation
        periods (:func:`wcme.synthetic.amplitude_wave`); the sequence starts
        at rest, so it covers both.
    flexible_fractions : tuple of float
        Swept share of flexible grid rows (the model rounds it to whole rows).
    noises : tuple of float, metres
        Swept noise σ per vertex and axis.
    max_deformations : tuple of float, metres
        Swept peak offset of the two handle vertices (0: no deformation).
    powers : tuple of float
        Swept WCME weight powers ``p``.
    solvers : tuple of str
        WCME solvers compared in the power sweep.
    methods : tuple of str
        Methods fitted in the other sweeps (a subset of :data:`METHODS`;
        the oracle is always fitted, since every ratio needs it).
    predefined_top_rows : int
        The predefined set is this many top grid rows (the "forehead"); 8 of
        31 rows by default, 168 vertices: truly rigid while at most 23 of 31
        rows (74 %) are flexible, overlapping the flexible part beyond.
    rigid_tolerance : float, metres
        A vertex is truly rigid in a frame when it deforms by at most this
        much there (default 1 mm, the paper's noise σ).
    ransac_trials, lts_starts : int
        Minimal sets tried by RANSAC and random starts of LTS per frame
        (their defaults are 200 and 10; the quick study uses 50 and 3 to stay
        fast: with half the vertices deforming, 50 random 3-point sets miss
        an all-rigid one with probability 0.875^50 ≈ 0.1 %).
    motion_periods : float
        Periods of the sine rotation and translation, in sequences: 1 means
        one full ±10° rotation cycle per sequence (translation: 4/3 cycles),
        so that even short sequences cover the paper's range of motion.
    sequence_options : dict
        Any other option of :func:`wcme.synthetic.make_sequence` (model size ...).
    """

    n_seeds: int = 5
    n_frames: int = 24
    rest_frames: int = 6
    deform_frames: int = 6
    flexible_fractions: tuple = (0.1, 0.3, 0.5, 0.65, 0.8)
    noises: tuple = (0.0001, 0.0003, 0.001, 0.003)
    max_deformations: tuple = (0.0, 0.005, 0.01, 0.02, 0.05)
    powers: tuple = (1, 2, 4, 8)
    solvers: tuple = ("kabsch", "linearised")
    methods: tuple = field(default_factory=_study_methods)
    predefined_top_rows: int = 8
    rigid_tolerance: float = 0.001
    ransac_trials: int = 50
    lts_starts: int = 3
    motion_periods: float = 1.0
    sequence_options: dict = field(default_factory=dict)

    def __post_init__(self):
        if int(self.n_seeds) < 1:
            raise ValueError(f"n_seeds={self.n_seeds!r} must be at least 1")
        known = methods.study(STUDY)
        unknown = sorted(set(self.methods) - set(known))
        if unknown:
            raise ValueError(f"methods {unknown} are not known; use some of {known}")
        unknown = sorted(set(self.solvers) - {"kabsch", "linearised"})
        if unknown:
            raise ValueError(f"solvers {unknown} are not known; use 'kabsch' and/or 'linearised'")
        for name in ("flexible_fractions", "noises", "max_deformations", "powers"):
            if len(getattr(self, name)) == 0:
                raise ValueError(f"{name} is empty; give at least one value to sweep")
        if not all(0 < value < 1 for value in self.flexible_fractions):
            raise ValueError("every flexible fraction must lie strictly between 0 and 1")
        if not self.rigid_tolerance >= 0:
            raise ValueError(f"rigid_tolerance={self.rigid_tolerance!r} must be a distance >= 0 m")
        if self.motion_periods <= 0:
            raise ValueError(f"motion_periods={self.motion_periods!r} must be positive")

    @property
    def n_sequences(self) -> int:
        """Sequences the study makes (shared settings counted once)."""
        return len(self.settings()) * int(self.n_seeds)

    def settings(self) -> dict[tuple, list[tuple]]:
        """Each distinct sequence setting and the (factor, value) labels it serves.

        Returns
        -------
        dict
            ``(flexible_fraction, noise, max_deformation) -> [(factor, value), ...]``;
            the paper's setting also serves every ``("power", p)``.
        """
        paper = (PAPER_SETTING["flexible_fraction"], PAPER_SETTING["noise"], PAPER_SETTING["max_deformation"])
        settings: dict[tuple, list[tuple]] = {}
        for position, factor in enumerate(("flexible_fraction", "noise", "max_deformation")):
            for value in getattr(self, factor + "s"):
                setting = list(paper)
                setting[position] = float(value)
                settings.setdefault(tuple(setting), []).append((factor, float(value)))
        settings.setdefault(paper, []).extend(("power", float(p)) for p in self.powers)
        return settings


def quick_design(**changes) -> StudyDesign:
    """The default study, sized to run in under a minute here: 5 seeds × 24 frames.

    Each sequence has two rest and two deformation periods of 6 frames. More
    seeds of fewer frames, because much of the spread is between sequences:
    the noisy reference biases every frame of a sequence alike.
    """
    return replace(StudyDesign(), **changes)


def full_design(**changes) -> StudyDesign:
    """The full-size study: 10 seeds of 200 frames, finer grids, the baselines' default sizes.

    Takes of the order of an hour here (RANSAC and LTS dominate).
    """
    return replace(
        StudyDesign(
            n_seeds=10,
            n_frames=200,
            rest_frames=25,
            deform_frames=25,
            flexible_fractions=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8),
            noises=(0.0001, 0.0002, 0.0005, 0.001, 0.002, 0.003),
            max_deformations=(0.0, 0.002, 0.005, 0.01, 0.02, 0.03, 0.05, 0.08),
            ransac_trials=200,
            lts_starts=10,
        ),
        **changes,
    )


def predefined_mask(mesh: trimesh.Trimesh, top_rows: int) -> np.ndarray:
    """The predefined point set: the ``top_rows`` highest grid rows (largest y), ``(N,)`` bool.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The test model (grid vertices, rows at distinct y).
    top_rows : int
        Rows to take, counted from the top (the model's "forehead").
    """
    heights = np.unique(np.round(np.asarray(mesh.vertices)[:, 1], 12))
    if not 1 <= int(top_rows) <= heights.size:
        raise ValueError(f"top_rows={top_rows!r} must lie between 1 and the {heights.size} grid rows")
    return np.round(np.asarray(mesh.vertices)[:, 1], 12) >= heights[-int(top_rows)]


def make_study_sequence(
    seed: int, design: StudyDesign, *, flexible_fraction: float, noise: float, max_deformation: float
) -> SyntheticSequence:
    """One sequence of the study, its noise drawn from ``numpy.random.default_rng(seed)``."""
    period = design.motion_periods * design.n_frames
    return make_sequence(
        np.random.default_rng(seed),
        n_frames=design.n_frames,
        rest_frames=design.rest_frames,
        deform_frames=design.deform_frames,
        noise=noise,
        max_deformation=max_deformation,
        rotation_period=period,
        translation_period=0.75 * period,
        flexible_fraction=flexible_fraction,
        **design.sequence_options,
    )


def fit_method(
    name: str,
    sequence: SyntheticSequence,
    design: StudyDesign,
    *,
    seed: int = 0,
    power: float = DEFAULT_POWER,
    solver: str = "kabsch",
) -> MotionEstimate:
    """Fit one method of :data:`METHODS` to a sequence.

    Parameters
    ----------
    name : str
        One of :data:`METHODS`; ``power`` and ``solver`` apply to ``"wcme"``.
    sequence : SyntheticSequence
    design : StudyDesign
        Supplies the predefined set and the sizes of RANSAC and LTS.
    seed : int
        Seeds the random minimal sets of RANSAC and LTS.

    Returns
    -------
    MotionEstimate
    """
    known = methods.study(STUDY)
    if name not in known:
        raise ValueError(f"method {name!r} is not known; use one of {known}")
    options = {
        "wcme": {"power": power},
        "ransac": {"n_trials": design.ransac_trials},
        "lts": {"n_starts": design.lts_starts},
    }.get(name, {})
    if name == "wcme" and solver != "kabsch":
        name = f"wcme_{solver}"
    predefined = predefined_mask(sequence.mesh, design.predefined_top_rows) if name == "predefined" else None
    return methods.fit(
        name,
        sequence.reference,
        sequence.frames,
        rigid_mask=sequence.rigid_mask,
        predefined=predefined,
        rng=np.random.default_rng(seed),
        **options,
    )


def rigid_truth(sequence: SyntheticSequence, tolerance: float) -> np.ndarray:
    """Truly rigid vertices per frame: deformation at most ``tolerance`` metres, ``(F, N)`` bool."""
    return np.linalg.norm(sequence.deformation, axis=2) <= tolerance


def rigid_set_scores(classed_rigid: ArrayLike, truly_rigid: ArrayLike) -> tuple[float, float]:
    """Precision and recall of a rigid set, pooled over every frame and vertex.

    Parameters
    ----------
    classed_rigid, truly_rigid : (F, N) bool arrays

    Returns
    -------
    precision : float
        Share of the vertices classed rigid that are truly rigid.
    recall : float
        Share of the truly rigid vertices that were classed rigid.
    """
    classed_rigid = np.asarray(classed_rigid, bool)
    truly_rigid = np.asarray(truly_rigid, bool)
    if classed_rigid.shape != truly_rigid.shape:
        raise ValueError(
            f"rigid sets of shapes {classed_rigid.shape} and {truly_rigid.shape} "
            "differ; pass two (F, N) masks of the same sequence"
        )
    hits = np.count_nonzero(classed_rigid & truly_rigid)
    classed, true = np.count_nonzero(classed_rigid), np.count_nonzero(truly_rigid)
    return (hits / classed if classed else math.nan, hits / true if true else math.nan)


def translation_errors(sequence: SyntheticSequence, result: MotionEstimate) -> np.ndarray:
    """Distance between estimated and true head-pose translation per frame, ``(F,)``, metres."""
    _, translation = result.pose()
    return np.linalg.norm(translation - sequence.translation, axis=1)


def sequence_metrics(
    sequence: SyntheticSequence, result: MotionEstimate, *, rigid_tolerance: float = 0.001
) -> dict:
    """Score one fit against the truth (ratios to the oracle are added by :func:`run_study`).

    Returns
    -------
    dict
        ``rot_error_deg`` (mean over frames), ``rot_error_max_deg``,
        ``rot_error_deformed_deg`` (mean over frames with deformation, NaN
        when there are none), ``tran_error_mm`` (mean), ``rigid_precision``,
        ``rigid_recall``, ``used_fraction`` (vertices classed rigid / all),
        ``iterations`` (mean per frame), ``converged_fraction``.
    """
    rotation = sequence.rotation_error_deg(result)
    deformed = sequence.amplitude > 0
    precision, recall = rigid_set_scores(result.rigid, rigid_truth(sequence, rigid_tolerance))
    return {
        "rot_error_deg": float(rotation.mean()),
        "rot_error_max_deg": float(rotation.max()),
        "rot_error_deformed_deg": float(rotation[deformed].mean()) if deformed.any() else math.nan,
        "tran_error_mm": float(1000 * translation_errors(sequence, result).mean()),
        "rigid_precision": precision,
        "rigid_recall": recall,
        "used_fraction": float(result.rigid.mean()),
        "iterations": float(result.iterations.mean()),
        "converged_fraction": float(result.converged.mean()),
    }


def _fits_for(labels, design):
    """The (method name, fit options) pairs one setting needs, keyed by result name."""
    wanted = {}
    if any(factor != "power" for factor, _ in labels):
        wanted.update({name: (name, {}) for name in design.methods})
    wanted["oracle"] = ("oracle", {})
    for factor, value in labels:
        if factor == "power":
            for solver in design.solvers:
                key = ("wcme" if solver == "kabsch" else f"wcme_{solver}", value)
                wanted[key] = ("wcme", {"power": value, "solver": solver})
    return wanted


def run_study(
    rng: np.random.Generator, design: StudyDesign | None = None, *, progress: bool = False
) -> pd.DataFrame:
    """Run every setting of the design for every replicate and score every method.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws one seed per replicate; a replicate's sequences all use that
        seed (common random numbers across the values of a factor).
    design : StudyDesign, optional
        Default :func:`quick_design`.
    progress : bool
        Show a tqdm progress bar on stderr (one step per sequence).

    Returns
    -------
    pandas.DataFrame
        One row per factor, value, replicate and method, with the columns
        ``factor, value, replicate, method`` and :data:`METRICS`. In the
        ``power`` sweep the methods are ``wcme`` (closed form),
        ``wcme_linearised`` and ``oracle``; ``rot_ratio``/``tran_ratio`` are
        the errors divided by the oracle's on the same sequence.
    """
    design = quick_design() if design is None else design
    seeds = [int(s) for s in rng.integers(0, 2**32, size=int(design.n_seeds))]
    settings = design.settings()
    rows = []
    bar = tqdm(
        total=len(settings) * len(seeds), disable=not progress, desc="robustness study", unit="sequence"
    )
    with warnings.catch_warnings(), bar:
        # Frames that hit WCME's iteration cap are counted in converged_fraction.
        warnings.simplefilter("ignore", ConvergenceWarning)
        for replicate, seed in enumerate(seeds):
            for (fraction, noise, deformation), labels in settings.items():
                sequence = make_study_sequence(
                    seed, design, flexible_fraction=fraction, noise=noise, max_deformation=deformation
                )
                scores = {
                    key: sequence_metrics(
                        sequence,
                        fit_method(name, sequence, design, seed=seed, **options),
                        rigid_tolerance=design.rigid_tolerance,
                    )
                    for key, (name, options) in _fits_for(labels, design).items()
                }
                oracle = scores["oracle"]
                for factor, value in labels:
                    for key, score in scores.items():
                        if factor == "power":
                            if key == "oracle":
                                method = "oracle"
                            elif isinstance(key, tuple) and key[1] == value:
                                method = key[0]
                            else:
                                continue
                        elif isinstance(key, tuple):
                            continue
                        else:
                            method = key
                        rows.append(
                            {
                                "factor": factor,
                                "value": value,
                                "replicate": replicate,
                                "method": method,
                                **score,
                                "rot_ratio": score["rot_error_deg"] / oracle["rot_error_deg"],
                                "tran_ratio": score["tran_error_mm"] / oracle["tran_error_mm"],
                            }
                        )
                bar.update()
    table = pd.DataFrame(rows)
    return table[["factor", "value", "replicate", "method", *METRICS]]


def summarise(runs: pd.DataFrame, metrics: tuple[str, ...] = METRICS) -> pd.DataFrame:
    """Median and spread over replicates of each metric, per factor, value and method.

    Returns
    -------
    pandas.DataFrame
        Columns ``factor, value, method, n_seeds`` and, for each metric,
        ``<metric>_median``, ``<metric>_min``, ``<metric>_max`` (the spread
        is the full range over the replicates).
    """
    grouped = runs.groupby(["factor", "value", "method"], sort=False)[list(metrics)]
    parts = {"median": grouped.median(), "min": grouped.min(), "max": grouped.max()}
    table = pd.concat({stat: part for stat, part in parts.items()}, axis=1)
    table.columns = [f"{metric}_{stat}" for stat, metric in table.columns]
    ordered = [f"{metric}_{stat}" for metric in metrics for stat in parts]
    table = table[ordered]
    table.insert(0, "n_seeds", grouped.size())
    return table.reset_index()


def sweep(summary: pd.DataFrame, factor: str, metric: str, stat: str = "median") -> pd.DataFrame:
    """One factor's sweep as a table: values down, methods across, ``<metric>_<stat>`` inside."""
    if factor not in set(summary["factor"]):
        raise ValueError(f"factor {factor!r} is not in the summary; it has {sorted(set(summary['factor']))}")
    part = summary[summary["factor"] == factor]
    table = part.pivot(index="value", columns="method", values=f"{metric}_{stat}")
    order = [m for m in (*methods.study(STUDY), *SOLVER_VARIANTS) if m in table.columns]
    table = table[order]
    table.index.name = factor
    return table


def breakdown_points(
    summary: pd.DataFrame, *, neighbourhood: float = 3.0, metric: str = "rot_ratio"
) -> pd.Series:
    """Flexible fraction at which each method leaves the oracle's neighbourhood.

    Parameters
    ----------
    summary : pandas.DataFrame
        From :func:`summarise`, with the ``flexible_fraction`` sweep.
    neighbourhood : float
        A method is in the oracle's neighbourhood while its median error
        ratio to the oracle is at most this. Default 3: on the package's
        synthetic model WCME is already at about 2-2.5 times the oracle's
        error at the paper's setting (the deformation fades into the rigid
        part), so a factor 2 would call the paper's own setting a breakdown.
    metric : str
        The ratio to judge (``rot_ratio`` or ``tran_ratio``).

    Returns
    -------
    pandas.Series
        Per method, the smallest swept flexible fraction at which its median
        ratio exceeds ``neighbourhood`` (scanning up from the smallest; a
        method may come back later, since the oracle itself degrades as the
        rigid part shrinks); NaN when it never does within the swept range.
        The smallest swept fraction means: outside already there.
    """
    if not neighbourhood >= 1:
        raise ValueError(f"neighbourhood={neighbourhood!r} must be a ratio >= 1 (1: the oracle's error)")
    ratios = sweep(summary, "flexible_fraction", metric)
    outside = ratios > neighbourhood
    points = {
        method: (float(outside.index[outside[method].to_numpy()][0]) if outside[method].any() else math.nan)
        for method in ratios.columns
    }
    series = pd.Series(points, name=f"breakdown flexible fraction ({metric} > {neighbourhood:g})")
    series.index.name = "method"
    return series


def rounded(table: pd.DataFrame, digits: int = 4) -> pd.DataFrame:
    """Copy with every float rounded to ``digits`` significant digits (stable CSV output)."""

    def round_value(value):
        if isinstance(value, float) and math.isfinite(value) and value != 0:
            return float(f"{value:.{digits}g}")
        return value

    return table.apply(lambda column: column.map(round_value) if column.dtype.kind == "f" else column)


# ---------------------------------------------------------------------------------------------
# Reading the study: the paper's setting, paired replicates and the headline numbers

#: The columns of the table at the paper's setting (:func:`at_paper_setting`).
SETTING_COLUMNS = (
    "rot_error_deg",
    "rot_ratio",
    "tran_error_mm",
    "rigid_precision",
    "rigid_recall",
    "used_fraction",
    "iterations",
    "converged_fraction",
)


def paper_setting_rows(summary: pd.DataFrame) -> pd.DataFrame:
    """The rows of :func:`summarise` at the paper's setting (the noise sweep at σ = 1 mm), by method."""
    rows = summary[(summary["factor"] == "noise") & (summary["value"] == PAPER_SETTING["noise"])]
    return rows.set_index("method")


def paper_value(summary: pd.DataFrame, method: str, metric: str) -> float:
    """The median over seeds of ``metric`` for ``method`` at the paper's setting."""
    return float(paper_setting_rows(summary).loc[method, f"{metric}_median"])


def at_paper_setting(summary: pd.DataFrame, columns: tuple[str, ...] = SETTING_COLUMNS) -> pd.DataFrame:
    """Medians over seeds of ``columns`` at the paper's setting, one row per method (by its label)."""
    rows = paper_setting_rows(summary)[[f"{column}_median" for column in columns]]
    return rows.set_axis(list(columns), axis=1).rename(
        index=methods.labels((*methods.study(STUDY), *SOLVER_VARIANTS))
    )


def breakdown_table(summary: pd.DataFrame, neighbourhoods: tuple[float, ...]) -> pd.DataFrame:
    """:func:`breakdown_points` for several neighbourhoods, as text (``"none"``: no breakdown in the sweep).

    Rows are the methods' labels, columns ``"≤ k× oracle"``, entries the
    flexible fraction in whole percent.
    """
    points = {f"≤ {n:g}× oracle": breakdown_points(summary, neighbourhood=n) for n in neighbourhoods}
    labels = methods.labels((*methods.study(STUDY), *SOLVER_VARIANTS))
    table = pd.DataFrame(points).rename(index=labels)
    return table.map(lambda v: "none" if math.isnan(v) else f"{100 * v:.0f} %")


def per_replicate(
    runs: pd.DataFrame, factor: str, value: float, method: str, metric: str = "rot_error_deg"
) -> list[float]:
    """One metric per replicate (seed), in replicate order: the paired values of a comparison.

    Parameters
    ----------
    runs : pandas.DataFrame
        :func:`run_study`'s rows.
    factor, value : the setting (e.g. ``"power", 2.0``).
    method : str
    metric : str
        A column of ``runs``.
    """
    chosen = runs[(runs.factor == factor) & (runs.value == value) & (runs.method == method)]
    return chosen.sort_values("replicate")[metric].astype(float).tolist()


def count_lower(first: list[float], second: list[float]) -> int:
    """How many pairs have the first value strictly below the second (the sign test's count)."""
    if len(first) != len(second):
        raise ValueError(f"the two lists pair values, but have {len(first)} and {len(second)} entries")
    return sum(a < b for a, b in zip(first, second))


def _finite_or_none(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def headline(
    summary: pd.DataFrame,
    design: StudyDesign,
    paired_runs: pd.DataFrame,
    *,
    neighbourhood: float,
    n_paired_seeds: int,
) -> dict:
    """The study's recorded numbers, by key (what ``measurements.record("beyond_robustness", ...)`` keeps).

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`summarise` of the study's runs.
    design : StudyDesign
        The study's design (its sizes are recorded).
    paired_runs : pandas.DataFrame
        :func:`run_study` rows of the paired check at the paper's setting.
    neighbourhood : float
        The breakdown criterion (times the oracle's error).
    n_paired_seeds : int
        Replicates of the paired check.
    """
    points = breakdown_points(summary, neighbourhood=neighbourhood)
    power_ratio_wcme = sweep(summary, "power", "rot_ratio")["wcme"]
    deformation_ratio = sweep(summary, "max_deformation", "rot_ratio")
    solver_gap = sweep(summary, "power", "rot_error_deg").pipe(
        lambda t: (t["wcme_linearised"] / t["wcme"] - 1).abs().max()
    )
    setting = ("noise", PAPER_SETTING["noise"])
    values = {
        "n_seeds": design.n_seeds,
        "n_frames": design.n_frames,
        "neighbourhood": neighbourhood,
        "rigid_tolerance_mm": 1000 * design.rigid_tolerance,
        **{f"breakdown_flexible_fraction_{m}": _finite_or_none(v) for m, v in points.items()},
        **{
            f"rot_ratio_paper_setting_{m}": paper_value(summary, m, "rot_ratio") for m in methods.study(STUDY)
        },
        "wcme_rigid_precision": paper_value(summary, "wcme", "rigid_precision"),
        "wcme_rigid_recall": paper_value(summary, "wcme", "rigid_recall"),
        "wcme_iterations": paper_value(summary, "wcme", "iterations"),
        "wcme_rot_ratio_no_deformation": float(deformation_ratio.loc[0.0, "wcme"]),
        "wcme_over_predefined_rot_error": (
            paper_value(summary, "wcme", "rot_error_deg")
            / paper_value(summary, "predefined", "rot_error_deg")
        ),
        "wcme_best_power": float(power_ratio_wcme.idxmin()),
        "n_paired_seeds": n_paired_seeds,
        **{
            f"wcme_rot_error_power{p:g}_per_seed_deg": per_replicate(paired_runs, "power", p, "wcme")
            for p in power_ratio_wcme.index
        },
        "wcme_rot_error_paper_setting_per_seed_deg": per_replicate(paired_runs, *setting, "wcme"),
        "predefined_rot_error_paper_setting_per_seed_deg": per_replicate(paired_runs, *setting, "predefined"),
        **{f"wcme_rot_ratio_power{p:g}": float(r) for p, r in power_ratio_wcme.items()},
        "linearised_vs_closed_form_max_relative_gap": float(solver_gap),
        "wcme_rot_error_paper_setting_deg": paper_value(summary, "wcme", "rot_error_deg"),
        "oracle_rot_error_paper_setting_deg": paper_value(summary, "oracle", "rot_error_deg"),
        "predefined_rot_error_paper_setting_deg": paper_value(summary, "predefined", "rot_error_deg"),
        "breakdown_limit": neighbourhood,
    }
    for factor in ("flexible_fraction", "noise", "max_deformation"):
        ratio = sweep(summary, factor, "rot_ratio")
        for end, position in (("lowest", 0), ("highest", -1)):
            values[f"{end}_{factor}_value"] = float(ratio.index[position] * FACTORS[factor][1])
            values[f"{end}_{factor}_wcme_rot_ratio"] = float(ratio["wcme"].iloc[position])
            values[f"{end}_{factor}_all_points_rot_ratio"] = float(ratio["all_points"].iloc[position])
    return values
