"""Table 1 of the paper on the synthetic sequence: every estimator, its errors and their readings.

The experiment behind Table 1 (section 2.2): each method of :data:`METHODS`
fitted to noise draws of :func:`wcme.synthetic.make_sequence`, scored against
the ground truth (:func:`table1_runs`, :func:`summarise_runs`,
:func:`table1_beside_paper`); what the errors consist of (per frame, per
band of deformation amplitude, per offset of the vertices used); how they
move with the choices the paper leaves open (:func:`sensitivity`,
:func:`readings_runs`, :func:`readings_table`, :func:`paper_distance`).
Methods are fitted through the registry, :func:`wcme.methods.fit`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from . import baselines
from . import methods as registry
from .estimator import ConvergenceWarning, estimate
from .motion import MotionEstimate
from .synthetic import DEFAULT_OFFSET_DIRECTION_DEG, TABLE1_COLUMNS, SyntheticSequence, make_sequence

#: The study's name in the method registry: :data:`METHODS` (the estimators compared on the
#: synthetic test, in table order) and :data:`SLOW_METHODS` (those a quick run thins) are the
#: registry's entries with ``studies`` naming it, read on every access (:func:`__getattr__`).
STUDY = "table1"


def __getattr__(name: str):
    """``METHODS`` and ``SLOW_METHODS``: this study's methods and its slow ones, from :mod:`wcme.methods`."""
    if name == "METHODS":
        return registry.study(STUDY)
    if name == "SLOW_METHODS":
        return registry.slow(registry.study(STUDY))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: The paper's Table 1: WCME's mean and max absolute error on its synthetic sequence.
PAPER_TABLE1 = pd.DataFrame(
    {
        "mean": [0.012, 0.013, 0.009, 0.00006, 0.00006, 0.00007],
        "max": [0.053, 0.065, 0.042, 0.00025, 0.00031, 0.00032],
    },
    index=pd.Index(TABLE1_COLUMNS, name="column"),
)


def run_method(
    method: str, sequence: SyntheticSequence, *, rng: np.random.Generator | None = None, **options
) -> MotionEstimate:
    """Estimate the sequence's rigid motion with one named estimator.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`: ``"wcme"`` (closed-form solver),
        ``"wcme_linearised"`` (the paper's linearised solver), ``"oracle"``
        (least squares on the truly rigid vertices), ``"all_points"``,
        ``"irls_huber"``, ``"irls_tukey"``, ``"ransac"``, ``"lts"``.
    sequence : SyntheticSequence
    rng : numpy.random.Generator, optional
        For the randomised baselines (RANSAC, LTS).
    **options
        Passed to the estimator (e.g. ``gauss_newton_iterations``).

    Returns
    -------
    wcme.MotionEstimate
    """
    known = registry.study(STUDY)
    if method not in known:
        raise ValueError(f"method={method!r} is not known; use one of {known}")
    return registry.fit(
        method, sequence.reference, sequence.frames, rigid_mask=sequence.rigid_mask, rng=rng, **options
    )


def run_methods(
    sequence: SyntheticSequence,
    methods: Sequence[str] | None = None,
    *,
    rng: np.random.Generator | None = None,
) -> dict:
    """:func:`run_method` for several methods (default :data:`METHODS`): ``{method: MotionEstimate}``.

    WCME's :class:`~wcme.ConvergenceWarning` is not shown (a frame or two of
    400 may reach the iteration cap); each result's ``converged`` says which.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        names = registry.study(STUDY) if methods is None else methods
        return {method: run_method(method, sequence, rng=rng) for method in names}


def error_statistics(sequence: SyntheticSequence, result: MotionEstimate) -> pd.DataFrame:
    """Table 1 for one estimate: mean and max absolute error per column.

    Returns
    -------
    pandas.DataFrame
        Index ``statistic`` (``mean``, ``max``), the six columns of
        :data:`TABLE1_COLUMNS` (degrees and metres).
    """
    errors = sequence.pose_errors(result)
    table = pd.DataFrame({"mean": errors.mean(), "max": errors.max()}).T
    table.index.name = "statistic"
    return table


def table1_runs(
    rng: np.random.Generator,
    *,
    n_seeds: int = 3,
    methods: Sequence[str] | None = None,
    seeds_by_method: dict | None = None,
    frame_step_by_method: dict | None = None,
    method_options: dict | None = None,
    phase: str = "all",
    **sequence_options,
) -> pd.DataFrame:
    """Run every method on ``n_seeds`` noise draws of the synthetic sequence.

    Parameters
    ----------
    rng : numpy.random.Generator
        Spawns one independent generator per seed; each makes that seed's
        sequence (its noise) and then draws for the randomised baselines.
    n_seeds : int
        Noise draws of the sequence.
    methods : sequence of str, optional
        Names of :func:`run_method` (default :data:`METHODS`).
    seeds_by_method : dict of {method: int}, optional
        Run a (slow) method on only its first so many seeds.
    frame_step_by_method : dict of {method: int}, optional
        Run a (slow) method on every k-th frame only (frames 0, k, 2k, ...);
        the mean error over such frames estimates the full mean without bias,
        the max over them can only be lower than the full max.
    method_options : dict of {method: dict}, optional
        Options passed to that method's estimator.
    phase : {"all", "rest", "deformed"}
        Score every frame, or only the frames at rest (amplitude 0) or only
        the deformed ones (each frame is estimated on its own, so this is the
        same as picking those frames from a full run).
    **sequence_options
        Passed to :func:`make_sequence` (``width``, ``max_deformation`` ...).

    Returns
    -------
    pandas.DataFrame
        One row per method, seed and statistic (``mean``/``max``), with the six
        error columns, ``n_frames`` (frames the method was scored on) and
        ``not_converged`` (WCME frames that reached the iteration cap; their
        :class:`~wcme.ConvergenceWarning` is counted here instead of shown).
    """
    methods = registry.study(STUDY) if methods is None else methods
    seeds_by_method = seeds_by_method or {}
    frame_step_by_method = frame_step_by_method or {}
    method_options = method_options or {}
    unknown = (set(seeds_by_method) | set(frame_step_by_method) | set(method_options)) - set(methods)
    if unknown:
        raise ValueError(f"options are given for {sorted(unknown)}, which are not in methods={methods}")
    if int(n_seeds) < 1:
        raise ValueError(f"n_seeds={n_seeds!r} must be at least 1")
    if phase not in ("all", "rest", "deformed"):
        raise ValueError(f"phase={phase!r} is not known; use 'all', 'rest' or 'deformed'")
    parts = []
    for seed, seed_rng in enumerate(rng.spawn(int(n_seeds))):
        sequence = make_sequence(seed_rng, **sequence_options)
        if phase != "all":
            sequence = sequence.select_frames(sequence.deformed == (phase == "deformed"))
        for method in methods:
            if seed >= seeds_by_method.get(method, n_seeds):
                continue
            part = sequence.select_frames(slice(None, None, int(frame_step_by_method.get(method, 1))))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                result = run_method(method, part, rng=seed_rng, **method_options.get(method, {}))
            table = error_statistics(part, result).reset_index()
            table.insert(0, "seed", seed)
            table.insert(0, "method", method)
            table["n_frames"] = part.n_frames
            table["not_converged"] = int((~result.converged).sum())
            parts.append(table)
    return pd.concat(parts, ignore_index=True)


def summarise_runs(runs: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard deviation over seeds of :func:`table1_runs`.

    Returns
    -------
    pandas.DataFrame
        Index (``method``, ``statistic``, ``column``); columns ``mean``, ``sd``
        (over seeds; NaN for one seed), ``n_seeds`` and ``n_frames``.
    """
    long = runs.melt(
        id_vars=["method", "seed", "statistic", "n_frames"],
        value_vars=TABLE1_COLUMNS,
        var_name="column",
        value_name="error",
    )
    grouped = long.groupby(["method", "statistic", "column"], sort=False)
    summary = pd.DataFrame(
        {
            "mean": grouped.error.mean(),
            "sd": grouped.error.std(ddof=1),
            "n_seeds": grouped.seed.nunique(),
            "n_frames": grouped.n_frames.first(),
        }
    )
    return summary.sort_index()


def table1_beside_paper(
    summary: pd.DataFrame, *, method: str = "wcme", oracle: str = "oracle"
) -> pd.DataFrame:
    """Table 1: one method's errors beside the paper's, and against the oracle.

    Returns
    -------
    pandas.DataFrame
        Index the six columns; for ``mean`` and ``max``: the paper's value,
        ours (mean over seeds) and its sd, ours over the paper's, and ours
        over the ``oracle`` method's (the truly rigid points' fit).
    """
    table = {}
    for statistic in ("mean", "max"):
        ours = summary.loc[(method, statistic)]
        reference = summary.loc[(oracle, statistic)]
        table[(statistic, "paper")] = PAPER_TABLE1[statistic]
        table[(statistic, "ours")] = ours["mean"]
        table[(statistic, "sd")] = ours["sd"]
        table[(statistic, "ours / paper")] = ours["mean"] / PAPER_TABLE1[statistic]
        table[(statistic, f"ours / {oracle}")] = ours["mean"] / reference["mean"]
    result = pd.DataFrame(table).reindex(TABLE1_COLUMNS)
    result.index.name = "column"
    return result


def methods_table(summary: pd.DataFrame, *, statistic: str = "mean") -> pd.DataFrame:
    """Every method's errors side by side, ``method × column``, mean over seeds."""
    table = summary.xs(statistic, level="statistic")["mean"].unstack("column")
    known = registry.study(STUDY)
    order = [m for m in known if m in table.index] + [m for m in table.index if m not in known]
    return table.reindex(index=order, columns=TABLE1_COLUMNS)


def frame_errors(sequence: SyntheticSequence, results: dict) -> pd.DataFrame:
    """Rotation error per frame of several estimates, beside the deformation amplitude.

    Parameters
    ----------
    sequence : SyntheticSequence
    results : dict of {name: MotionEstimate}

    Returns
    -------
    pandas.DataFrame
        Index ``frame``; ``amplitude_mm`` and one column per result: the angle
        of the residual rotation (degrees, :meth:`SyntheticSequence.rotation_error_deg`).
    """
    table = pd.DataFrame({"amplitude_mm": sequence.amplitude * 1e3})
    for name, result in results.items():
        table[name] = sequence.rotation_error_deg(result)
    table.index.name = "frame"
    return table


def error_by_phase(table: pd.DataFrame) -> pd.DataFrame:
    """Mean of :func:`frame_errors` columns at rest, while deformed, and over all frames."""
    values = table.drop(columns="amplitude_mm")
    deformed = table["amplitude_mm"] > 0
    return pd.DataFrame(
        {
            "at rest": values[~deformed].mean(),
            "deformed": values[deformed].mean(),
            "all frames": values.mean(),
        }
    ).T


def mean_by_amplitude(
    table: pd.DataFrame, *, edges_mm: Sequence[float] = (0, 1, 2, 3, 5, 8, 12, 16, 20)
) -> pd.DataFrame:
    """Mean of a per-frame table's columns per band of deformation amplitude.

    ``table`` is indexed by frame and has an ``amplitude_mm`` column, like
    :func:`frame_errors` or :func:`rigid_set_composition`.

    Rest frames (amplitude 0) form their own row ``"rest"``; the deformed
    frames are binned by ``edges_mm`` (left-closed bands; the last band
    includes its upper edge).

    Returns
    -------
    pandas.DataFrame
        Index the band labels; ``frames`` (count) and the mean of every other column.
    """
    values = table.drop(columns="amplitude_mm")
    amplitude = table["amplitude_mm"].to_numpy()
    edges = np.asarray(edges_mm, float)
    rows, labels = [], []
    rest = amplitude == 0
    if rest.any():
        rows.append(dict(frames=int(rest.sum()), **values[rest].mean().to_dict()))
        labels.append("rest")
    for i, (low, high) in enumerate(zip(edges[:-1], edges[1:])):
        last = i == len(edges) - 2
        band = (amplitude > 0) & (amplitude >= low) & ((amplitude <= high) if last else (amplitude < high))
        if band.any():
            rows.append(dict(frames=int(band.sum()), **values[band].mean().to_dict()))
            labels.append(f"{low:g}-{high:g} mm")
    return pd.DataFrame(rows, index=pd.Index(labels, name="amplitude"))


def rigid_set_composition(
    sequence: SyntheticSequence, result: MotionEstimate, *, edges_in_noise: Sequence[float] = (1.0, 3.0, 10.0)
) -> pd.DataFrame:
    """Which vertices an estimate used, per frame: truly rigid ones, and flexible ones by offset.

    Parameters
    ----------
    sequence : SyntheticSequence
    result : MotionEstimate
        Its ``rigid`` mask is the set of vertices used.
    edges_in_noise : sequence of float
        Bin edges of the flexible vertices' offset, in units of the noise σ.

    Returns
    -------
    pandas.DataFrame
        Index ``frame``; ``amplitude_mm``, ``used``, ``rigid used`` (truly
        rigid vertices used) and one column per offset bin, e.g.
        ``"flexible 1-3σ used"``; ``used`` is the sum of the others.
    """
    used = np.asarray(result.rigid, bool)
    if used.shape != (sequence.n_frames, len(sequence.flexible)):
        raise ValueError(
            f"result covers {used.shape} frames × vertices but the sequence has "
            f"{(sequence.n_frames, len(sequence.flexible))}; pass the estimate of this sequence"
        )
    scale = sequence.noise if sequence.noise > 0 else 1.0
    offset = sequence.displacement / scale
    edges = [0.0, *[float(e) for e in edges_in_noise], np.inf]
    table = pd.DataFrame(
        {
            "amplitude_mm": sequence.amplitude * 1e3,
            "used": used.sum(axis=1),
            "rigid used": (used & sequence.rigid_mask).sum(axis=1),
        }
    )
    for low, high in zip(edges[:-1], edges[1:]):
        label = f"flexible {low:g}-{high:g}σ used" if np.isfinite(high) else f"flexible ≥{low:g}σ used"
        in_bin = sequence.flexible & (offset >= low) & (offset < high)
        table[label] = (used & in_bin).sum(axis=1)
    table.index.name = "frame"
    return table


def kept_share_by_offset(
    sequence: SyntheticSequence, result: MotionEstimate, *, edges_mm: Sequence[float] | None = None
) -> pd.DataFrame:
    """Share of flexible vertices an estimate kept, by their offset, over the deformed frames.

    Parameters
    ----------
    sequence, result
        As for :func:`rigid_set_composition`.
    edges_mm : sequence of float, optional
        Bin edges of the offset in millimetres (default 0, 0.5, 1, 2, ..., 64).

    Returns
    -------
    pandas.DataFrame
        One row per bin: ``low_mm``, ``high_mm``, ``vertex_frames`` (flexible
        vertex-frames in the bin) and ``kept_share``.
    """
    edges = (
        np.array([0, 0.5, 1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 64.0])
        if edges_mm is None
        else np.asarray(edges_mm, float)
    )
    deformed = sequence.deformed
    offset = sequence.displacement[deformed][:, sequence.flexible] * 1e3
    kept = np.asarray(result.rigid, bool)[deformed][:, sequence.flexible]
    rows = []
    for low, high in zip(edges[:-1], edges[1:]):
        in_bin = (offset >= low) & (offset < high)
        rows.append(
            dict(
                low_mm=low,
                high_mm=high,
                vertex_frames=int(in_bin.sum()),
                kept_share=float(kept[in_bin].mean()) if in_bin.any() else np.nan,
            )
        )
    return pd.DataFrame(rows)


def sensitivity(
    rng: np.random.Generator,
    variants: dict,
    *,
    methods: Sequence[str] = ("wcme", "oracle", "all_points"),
    **common_options,
) -> pd.DataFrame:
    """Mean rotation error of some methods over variants of the synthetic sequence.

    Every variant is made from the same seed (a copy of ``rng``'s state), so
    the variants differ only in their options.

    Parameters
    ----------
    rng : numpy.random.Generator
        Not advanced; each variant uses a generator in the same state.
    variants : dict of {label: dict}
        Options of :func:`make_sequence` per variant (over ``common_options``).
    methods : sequence of str
        Names of :func:`run_method`.
    **common_options
        Options shared by every variant (e.g. ``n_frames``).

    Returns
    -------
    pandas.DataFrame
        One row per variant and method: the mean rotation error angle in
        degrees at rest, deformed and over all frames, the method's fewest
        used vertices in a frame (``min_used``), and ``vs_oracle`` (the
        all-frames error over the oracle's, when the oracle is among the
        methods). Frames that reach WCME's iteration cap are not warned about.
    """
    rows = []
    state = rng.bit_generator.state
    for label, options in variants.items():
        variant_rng = np.random.Generator(type(rng.bit_generator)())
        variant_rng.bit_generator.state = state
        sequence = make_sequence(variant_rng, **{**common_options, **options})
        results = run_methods(sequence, methods, rng=variant_rng)
        phases = error_by_phase(frame_errors(sequence, results))
        for method in methods:
            row = dict(variant=label, method=method, **{k: phases.loc[k, method] for k in phases.index})
            row["min_used"] = int(results[method].n_rigid.min())
            rows.append(row)
    table = pd.DataFrame(rows).set_index(["variant", "method"])
    if "oracle" in methods:
        oracle = table.xs("oracle", level="method")["all frames"]
        per_row = oracle.reindex(table.index.get_level_values("variant")).to_numpy()
        table["vs_oracle"] = table["all frames"] / per_row
    return table


def solver_gaps_deg(sequence: SyntheticSequence, *, passes: Sequence[int] = (1, 2, 3), **options) -> dict:
    """Largest rotation gap between WCME's linearised and closed-form solvers.

    For each number of Gauss-Newton passes, WCME is run with the paper's
    linearised solver and compared frame by frame with the closed-form run.

    Returns
    -------
    dict of {passes: float}
        Max over frames of the angle between the two rotations, degrees.
    """
    closed = estimate(sequence.reference, sequence.frames, **options).rotation
    gaps = {}
    for count in passes:
        linear = estimate(
            sequence.reference,
            sequence.frames,
            solver="linearised",
            gauss_newton_iterations=int(count),
            **options,
        ).rotation
        between = np.einsum("fji,fjk->fik", linear, closed)
        gaps[int(count)] = float(np.degrees(Rotation.from_matrix(between).magnitude()).max())
    return gaps


def small_offset_fits(
    sequence: SyntheticSequence, *, thresholds_in_noise: Sequence[float] = (1, 2, 3, 5, 8)
) -> pd.DataFrame:
    """What keeping the slightly displaced flexible vertices costs a least-squares fit.

    For each threshold ``k``, a least-squares fit per frame on the truly rigid
    vertices plus the flexible vertices whose offset in that frame is below
    ``k`` noise σ (an oracle that cannot tell small offsets from noise).

    Returns
    -------
    pandas.DataFrame
        One row per threshold: ``threshold_sigma``, the mean rotation error
        angle in degrees over the deformed frames (``deformed_error_deg``) and
        the mean number of vertices used there (``used``).
    """
    scale = sequence.noise if sequence.noise > 0 else 1.0
    offset = sequence.displacement / scale
    deformed = sequence.deformed
    if not deformed.any():
        raise ValueError("the sequence has no deformed frame; make it with max_deformation > 0")
    rows = []
    for k in thresholds_in_noise:
        mask = sequence.rigid_mask[None, :] | (sequence.flexible[None, :] & (offset < float(k)))
        result = baselines.fit_points(
            sequence.reference, sequence.frames, mask, method=f"rigid + offset < {k:g} sigma"
        )
        rows.append(
            dict(
                threshold_sigma=float(k),
                deformed_error_deg=float(sequence.rotation_error_deg(result)[deformed].mean()),
                used=float(mask[deformed].sum(axis=1).mean()),
            )
        )
    return pd.DataFrame(rows)


def offset_profile(sequence: SyntheticSequence, *, edges_in_noise: Sequence[float] = (1.0, 5.0)) -> pd.Series:
    """Share of flexible vertex-frames (deformed frames) per band of offset, in noise σ."""
    scale = sequence.noise if sequence.noise > 0 else 1.0
    offset = sequence.displacement[sequence.deformed][:, sequence.flexible] / scale
    edges = [0.0, *[float(e) for e in edges_in_noise], np.inf]
    shares = {}
    for low, high in zip(edges[:-1], edges[1:]):
        label = f"{low:g}-{high:g}σ" if np.isfinite(high) else f"≥{low:g}σ"
        shares[label] = float(((offset >= low) & (offset < high)).mean())
    return pd.Series(shares, name="share of flexible vertex-frames")


# Table 1 under the plausible readings of what the paper leaves unstated.

#: Short names of Table 1's columns, as used in table1_readings.csv.
COMPONENTS = ("rot_x", "rot_y", "rot_z", "tran_x", "tran_y", "tran_z")

#: Columns of figures/table1_readings.csv, in order.
READINGS_COLUMNS = (
    "reading",
    "width_m",
    "offset_direction_deg",
    "peak_mm",
    *[f"{c}_{s}" for c in COMPONENTS for s in ("mean", "max")],
    *[f"{c}_{s}_ratio" for c in COMPONENTS for s in ("mean", "max")],
)


def reading_label(width: float, offset_direction_deg: float, peak_mm: float) -> str:
    """A reading's name, e.g. ``"0.2 m, φ 30°, 20 mm"``."""
    return f"{width:g} m, φ {offset_direction_deg:.0f}°, {peak_mm:g} mm"


def readings_runs(
    seed: int,
    *,
    widths: Sequence[float] = (0.2, 0.5, 0.7, 1.0),
    directions_deg: Sequence[float] = (0.0, DEFAULT_OFFSET_DIRECTION_DEG, 60.0, 90.0),
    peaks_mm: Sequence[float] = (10.0, 20.0, 40.0),
    n_seeds: int = 3,
    frame_step: int = 2,
    height_ratio: float = 1.5,
    methods: Sequence[str] = ("wcme", "oracle"),
    **sequence_options,
) -> pd.DataFrame:
    """Table 1's errors for every combination of model width, offset direction and peak.

    Parameters
    ----------
    seed : int
        Seed ``s`` of noise draw ``k`` is ``numpy.random.default_rng([seed, k])``;
        every reading uses the same draws (common random numbers), so readings
        differ only in what they change.
    widths : sequence of float, metres
        Model widths; the height is ``height_ratio`` times the width.
    directions_deg : sequence of float, degrees
        Offset directions φ (:func:`handle_offset_directions`).
    peaks_mm : sequence of float, millimetres
        Peak handle offsets (``max_deformation``).
    n_seeds : int
        Noise draws per reading.
    frame_step : int
        Score every ``frame_step``-th frame only (each frame is estimated on
        its own, so this thins the sample without changing any estimate).
    methods : sequence of str
        Names of :func:`run_method`.
    **sequence_options
        Passed to :func:`make_sequence` (``n_frames``, ``noise`` ...).

    Returns
    -------
    pandas.DataFrame
        One row per reading, seed and method: ``reading``, ``width_m``,
        ``offset_direction_deg``, ``peak_mm``, ``seed``, ``method`` and
        ``<component>_mean`` / ``<component>_max`` (degrees, metres).
    """
    if int(n_seeds) < 1 or int(frame_step) < 1:
        raise ValueError(f"n_seeds={n_seeds!r} and frame_step={frame_step!r} must be at least 1")
    rows = []
    for k in range(int(n_seeds)):
        for width in widths:
            for direction in directions_deg:
                for peak in peaks_mm:
                    sequence = make_sequence(
                        np.random.default_rng([int(seed), k]),
                        width=float(width),
                        height=height_ratio * float(width),
                        offset_direction_deg=float(direction),
                        max_deformation=float(peak) * 1e-3,
                        **sequence_options,
                    )
                    part = sequence.select_frames(slice(None, None, int(frame_step)))
                    results = run_methods(part, methods)
                    for method, result in results.items():
                        stats = error_statistics(part, result)
                        row = dict(
                            reading=reading_label(width, direction, peak),
                            width_m=float(width),
                            offset_direction_deg=float(direction),
                            peak_mm=float(peak),
                            seed=k,
                            method=method,
                        )
                        for name, column in zip(COMPONENTS, TABLE1_COLUMNS):
                            row[f"{name}_mean"] = stats.loc["mean", column]
                            row[f"{name}_max"] = stats.loc["max", column]
                        rows.append(row)
    return pd.DataFrame(rows)


def noise_floor_runs(
    seed: int,
    *,
    n_seeds: int = 3,
    frame_step: int = 2,
    width: float = 0.2,
    height: float = 0.3,
    **sequence_options,
) -> pd.DataFrame:
    """Least squares on all points of the undeformed sequence: what any estimator faces.

    With no deformation every vertex is rigid, so the all-points fit is the
    best unbiased rigid fit the data allow: its errors are the noise floor
    of the pose at this model size and noise. Same seeds and layout as
    :func:`readings_runs` (``method`` is ``"all_points"``, ``peak_mm`` 0).
    """
    return readings_runs(
        seed,
        widths=(width,),
        directions_deg=(DEFAULT_OFFSET_DIRECTION_DEG,),
        peaks_mm=(0.0,),
        n_seeds=n_seeds,
        frame_step=frame_step,
        height_ratio=height / width,
        methods=("all_points",),
        **sequence_options,
    )


def readings_table(
    runs: pd.DataFrame, noise_floor: pd.DataFrame | None = None, paper_consistent: str | None = None
) -> pd.DataFrame:
    """``figures/table1_readings.csv``: mean over seeds per reading, WCME / oracle per component.

    Parameters
    ----------
    runs : pandas.DataFrame
        :func:`readings_runs` with the methods ``wcme`` and ``oracle``.
    noise_floor : pandas.DataFrame, optional
        :func:`noise_floor_runs`; appended as the row ``"noise floor"`` (its
        ratio columns are empty: there is no WCME in it).
    paper_consistent : str, optional
        A reading of ``runs`` repeated as the row ``"paper-consistent"``.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`READINGS_COLUMNS`, one row per reading.
    """
    keys = ["reading", "width_m", "offset_direction_deg", "peak_mm"]
    errors = [f"{c}_{s}" for c in COMPONENTS for s in ("mean", "max")]
    mean = runs.groupby(keys + ["method"], sort=False)[errors].mean().reset_index()
    wcme = mean[mean.method == "wcme"].drop(columns="method").set_index(keys)
    oracle = mean[mean.method == "oracle"].drop(columns="method").set_index(keys)
    if wcme.empty or oracle.empty:
        raise ValueError("runs need both the 'wcme' and the 'oracle' method; run readings_runs with both")
    ratio = (wcme / oracle.reindex(wcme.index)).add_suffix("_ratio")
    table = pd.concat([wcme, ratio], axis=1).reset_index()
    extra = []
    if noise_floor is not None:
        floor = noise_floor.groupby(keys, sort=False)[errors].mean().reset_index()
        floor["reading"] = "noise floor"
        extra.append(floor)
    if paper_consistent is not None:
        if paper_consistent not in set(table.reading):
            raise ValueError(f"paper_consistent={paper_consistent!r} is not a reading of the runs")
        chosen = table[table.reading == paper_consistent].copy()
        chosen["reading"] = "paper-consistent"
        extra.append(chosen)
    table = pd.concat([table, *extra], ignore_index=True)
    return table.reindex(columns=list(READINGS_COLUMNS))


def paper_distance(
    table: pd.DataFrame,
    *,
    columns: Sequence[str] = (
        "rot_x_mean",
        "rot_y_mean",
        "rot_z_mean",
        "rot_x_max",
        "rot_y_max",
        "rot_z_max",
    ),
) -> pd.Series:
    """How far each reading's errors are from the paper's Table 1: RMS of log10(ours / paper).

    The default compares the six rotation entries (mean and max per axis):
    0 is an exact match, 0.1 about 26 % off on average, 1 a factor of ten.
    Translation is left out because the paper's rigid translation depends on
    where the model's origin is, which it does not give either.

    Returns
    -------
    pandas.Series indexed like ``table``.
    """
    paper = {
        f"{c}_{s}": PAPER_TABLE1.loc[column, s]
        for c, column in zip(COMPONENTS, TABLE1_COLUMNS)
        for s in ("mean", "max")
    }
    logs = np.log10(table[list(columns)].astype(float) / pd.Series({c: paper[c] for c in columns}))
    return np.sqrt((logs**2).mean(axis=1)).rename("paper_distance")


def paper_value(component_statistic: str) -> float:
    """The paper's Table 1 value of e.g. ``"rot_x_mean"`` (degrees or metres)."""
    component, statistic = component_statistic.rsplit("_", 1)
    if component not in COMPONENTS or statistic not in ("mean", "max"):
        raise ValueError(f"{component_statistic!r} is not a Table 1 entry like 'rot_x_mean'")
    return float(PAPER_TABLE1.loc[TABLE1_COLUMNS[COMPONENTS.index(component)], statistic])


#: Background colour of a value in :func:`table1_html` by its verdict; any other verdict gets
#: :data:`OTHER_VERDICT_COLOUR` and is named in the cell.
VERDICT_COLOURS = {"holds": "#d7eed8", "partly": "#fbe7bf", "not resolved": "#e1e4f5", "differs": "#f6d3d3"}
OTHER_VERDICT_COLOUR = "#e6e6e6"

#: How the claims ledger labels a Table 1 number ("Table 1 (paper-consistent, held out), mean rot x
#: [deg]").
_LEDGER_LABEL = (
    r"Table 1(?P<consistent> \(paper-consistent(?:, held out)?\))?, (?P<stat>mean|max) "
    r"(?P<kind>rot|tran) (?P<axis>[xyz])(?: \[[^\]]*\])?$"
)


def table1_verdicts(values: dict) -> dict:
    """The claims ledger's verdict on each of our Table 1 numbers, from the notebook's measurements.

    Evaluates the Table 1 claims of :func:`wcme.claims.default_claims` (the rows of
    ``figures/claims.csv``) on ``values``, the measurements the Table 1 notebook
    recorded, so the verdicts are the ledger's, under its current rules.

    Returns
    -------
    dict
        ``{(reading, entry): verdict}``, ``reading`` ``"default"`` or
        ``"paper-consistent"``, ``entry`` like ``"rot_x_mean"``.
    """
    import re

    from . import claims as ledger

    found = {}
    for claim in ledger.default_claims():
        match = re.match(_LEDGER_LABEL, claim.label or "")
        if claim.notebook != ledger.TABLE1_NOTEBOOK or match is None:
            continue
        reading = "paper-consistent" if match["consistent"] else "default"
        entry = f"{match['kind']}_{match['axis']}_{match['stat']}"
        found[reading, entry] = claim.evaluate(values)["verdict"]
    return found


def table1_html(values: dict) -> str:
    """Table 1 laid out as in the paper, ours beside the paper's, as an HTML table.

    Rows: rotation (degrees) and translation (metres); columns: the mean and
    the maximum absolute error, each for x, y and z. Each cell lists the
    paper's value, ours on the default reading, ours on the paper-consistent
    reading and the noise floor (least squares on all points of the undeformed
    face-sized sequence); our two values are coloured by the claims ledger's
    verdict on them (:func:`table1_verdicts`, colours :data:`VERDICT_COLOURS`).

    Parameters
    ----------
    values : dict
        The measurements the Table 1 notebook recorded
        (``wcme.measurements.load()["table1_synthetic_errors"]``).

    Returns
    -------
    str
        A self-contained HTML table (inline styles) with a colour key.
    """
    import html

    missing = [
        key for key in ("readings", "paper_consistent_reading", "default_reading") if key not in values
    ]
    if missing:
        raise KeyError(f"the Table 1 measurements lack {', '.join(missing)}; re-run table1_synthetic_errors")
    verdicts = table1_verdicts(values)
    readings = values["readings"]
    chosen = readings[values["paper_consistent_reading"]]
    floor = readings.get("noise floor", {})
    units = {"rot": ("deg", "rotation [deg]"), "tran": ("m", "translation [m]")}

    def number(value) -> str:
        return "—" if value is None or not np.isfinite(value) else f"{value:.3g}"

    def line(name, value, verdict=None) -> str:
        style = "display:flex;justify-content:space-between;gap:0.6em;padding:0 0.2em"
        if verdict is not None:
            style += f";background:{VERDICT_COLOURS.get(verdict, OTHER_VERDICT_COLOUR)}"
            name += f" ({verdict})" if verdict not in ("holds", "partly", "differs") else ""
        shown = f'<span style="color:#555">{html.escape(name)}</span><span>{number(value)}</span>'
        title = f' title="{html.escape(verdict)}"' if verdict is not None else ""
        return f'<div class="table1-{name.split()[0]}" style="{style}"{title}>{shown}</div>'

    cell = "border:1px solid #bbb;padding:0.2em 0.3em;vertical-align:top;font-size:0.85em;min-width:9em"
    head = "border:1px solid #bbb;padding:0.2em 0.4em;background:#f3f3f3"
    rows = []
    for kind, (unit, title) in units.items():
        cells = []
        for stat in ("mean", "max"):
            for axis in "xyz":
                entry = f"{kind}_{axis}_{stat}"
                cells.append(
                    f'<td style="{cell}" data-entry="{entry}">'
                    + line("paper", paper_value(entry))
                    + line(
                        "default",
                        values.get(f"wcme_{stat}_{kind}_{axis}_{unit}"),
                        verdicts.get(("default", entry), "no verdict"),
                    )
                    + line(
                        "paper-consistent",
                        chosen.get(entry),
                        verdicts.get(("paper-consistent", entry), "no verdict"),
                    )
                    + line("noise floor", floor.get(entry))
                    + "</td>"
                )
        rows.append(f'<tr><th style="{head}">{title}</th>{"".join(cells)}</tr>')
    key = " ".join(
        f'<span style="background:{colour};padding:0 0.4em">{html.escape(verdict)}</span>'
        for verdict, colour in VERDICT_COLOURS.items()
    )
    caption = (
        "Table 1: WCME's absolute error on the synthetic sequence. Per cell: the paper's value; ours on "
        f"the default reading ({html.escape(str(values['default_reading']))}); ours on the "
        f"paper-consistent reading ({html.escape(str(values['paper_consistent_reading']))}); the noise "
        "floor (least squares on all points of the undeformed face-sized sequence)."
    )
    return (
        '<table class="table1" style="border-collapse:collapse">'
        f'<caption style="caption-side:top;text-align:left;padding-bottom:0.4em">{caption}<br>'
        f"Our values are coloured by the ledger's verdict: {key}</caption>"
        f'<thead><tr><th style="{head}"></th><th style="{head}" colspan="3">mean absolute error</th>'
        f'<th style="{head}" colspan="3">maximum absolute error</th></tr>'
        f'<tr><th style="{head}"></th>'
        + "".join(f'<th style="{head}">{axis}</th>' for _ in range(2) for axis in "xyz")
        + f"</tr></thead><tbody>{''.join(rows)}</tbody></table>"
    )


# ---------------------------------------------------------------------------------------------
# Vertices WCME uses per frame (Fig. 4)


def wcme_counts(sequence: SyntheticSequence) -> np.ndarray:
    """Vertices WCME uses in each frame of ``sequence``: ``(F,)`` int, from :func:`run_methods`."""
    return run_methods(sequence, ("wcme",))["wcme"].n_rigid


def counts_by_amplitude(
    sequence: SyntheticSequence,
    counts: np.ndarray,
    amplitudes: Sequence[float],
    *,
    seed: int,
    n_frames: int = 100,
) -> dict:
    """WCME's vertex counts per frame for other peak amplitudes of the deformation.

    Parameters
    ----------
    sequence : SyntheticSequence
        The main sequence; a peak equal to its own reuses it and ``counts``.
    counts : (F,) int array
        WCME's counts on ``sequence``.
    amplitudes : sequence of float, metres
        Peak amplitudes.
    seed : int
        Seeds each other peak's sequence (the same noise for every peak).
    n_frames : int
        Frames of each other peak's sequence.

    Returns
    -------
    dict of {amplitude: (amplitude per frame, counts per frame)}
    """
    result = {}
    for amplitude in amplitudes:
        if np.isclose(amplitude, sequence.params["max_deformation"]):  # the main sequence, its counts
            result[amplitude] = (sequence.amplitude, counts)
            continue
        variant = make_sequence(np.random.default_rng(seed), n_frames=n_frames, max_deformation=amplitude)
        result[amplitude] = (variant.amplitude, wcme_counts(variant))
    return result


def count_ratios(sequence: SyntheticSequence) -> tuple[float, float]:
    """Fig. 4's two claims as numbers: mean count deformed / at rest, and fewest count / truly rigid count."""
    counts = wcme_counts(sequence)
    rest = ~sequence.deformed
    return (
        float(counts[~rest].mean() / counts[rest].mean()),
        float(counts.min() / sequence.rigid_mask.sum()),
    )


# ---------------------------------------------------------------------------------------------
# The recorded numbers of Table 1's study

#: Measurement keys of Table 1's columns (``rot x [deg]`` -> ``rot_x_deg``).
COLUMN_KEYS = dict(
    zip(TABLE1_COLUMNS, ["rot_x_deg", "rot_y_deg", "rot_z_deg", "tran_x_m", "tran_y_m", "tran_z_m"])
)


def recorded_errors(summary: pd.DataFrame, runs: pd.DataFrame) -> dict:
    """Every method's errors by key: mean over seeds (``wcme_mean_rot_x_deg`` ...) and, under
    ``per_seed``, the value of each seed in seed order.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`summarise_runs` of ``runs``.
    runs : pandas.DataFrame
        :func:`table1_runs`.
    """
    values = {
        f"{method}_{statistic}_{COLUMN_KEYS[column]}": row["mean"]
        for (method, statistic, column), row in summary.iterrows()
    }
    values["per_seed"] = {
        f"{method}_{statistic}_{COLUMN_KEYS[column]}": part.sort_values("seed")[column].tolist()
        for (method, statistic), part in runs.groupby(["method", "statistic"])
        for column in TABLE1_COLUMNS
    }
    return values


def oracle_ratio_values(ratios: pd.DataFrame) -> dict:
    """WCME / oracle per Table 1 row and statistic, by key (``wcme_over_oracle_mean_rot_x`` ...).

    ``ratios`` has Table 1's columns as index and ``mean``, ``max`` as columns.
    """
    return {
        f"wcme_over_oracle_{stat}_{c}": ratios.loc[column, stat]
        for c, column in zip(COMPONENTS, TABLE1_COLUMNS)
        for stat in ("mean", "max")
    }


def recorded_readings(by_reading: pd.DataFrame, reading_runs: pd.DataFrame, entries: Sequence[str]) -> dict:
    """Each reading's recorded numbers, ``{reading: {entry: value, ...}}``.

    For every reading of :func:`readings_table` (indexed by reading) but the
    paper-consistent row: WCME's ``entries`` (mean over seeds), their ratios
    to the oracle (not for the noise floor) and the oracle's mean errors
    (where the oracle ran).
    """
    components = [entry.rsplit("_", 1)[0] for entry in entries if entry.endswith("_mean")]
    oracle = reading_runs[reading_runs.method == "oracle"]
    oracle_by_reading = oracle.groupby("reading")[[f"{c}_mean" for c in components]].mean()
    return {
        reading: {
            **{entry: row[entry] for entry in entries},
            **{f"{entry}_ratio": row[f"{entry}_ratio"] for entry in entries if reading != "noise floor"},
            **(
                {f"oracle_{c}_mean": oracle_by_reading.loc[reading, f"{c}_mean"] for c in components}
                if reading in oracle_by_reading.index
                else {}
            ),
        }
        for reading, row in by_reading.drop(index="paper-consistent").iterrows()
    }


def per_seed_entries(
    reading_runs: pd.DataFrame, reading: str, methods: Sequence[str], entries: Sequence[str]
) -> dict:
    """One reading's ``entries`` per seed, in seed order, for each method, keyed ``"<method>_<entry>"``."""
    chosen = reading_runs[reading_runs.reading == reading].sort_values("seed")
    return {
        f"{method}_{entry}": chosen[chosen.method == method][entry].tolist()
        for method in methods
        for entry in entries
    }
