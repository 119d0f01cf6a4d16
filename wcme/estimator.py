"""Weight Compensated Motion Estimation (WCME), the paper's section 2.1.

For each frame, WCME fits a rigid transform onto the reference by weighted
least squares and re-weights the points from the residuals of the previous
fit, so that deforming points drop out of the rigid fit:

* iteration 0: every usable point is rigid with weight 1;
* iteration i > 0: with ``e`` the residual distances of the previous fit and
  ``ē`` their mean over the points rigid now, ``norm = ē / acos(√0.5) · π``
  (= 4 ē) and ``x = e / norm``; a point with ``x ≥ 0.5`` (``e ≥ 2 ē``) is
  non-rigid (weight 0), the others get ``w = cos^p(π x)`` (the paper: p = 2,
  so a point at the mean residual gets weight 0.5);
* stop when the residuals no longer change between two iterations (here: no
  residual moved by more than ``tol`` times the size of the reference, the
  RMS distance of its points to their centroid, so the rule has no unit,
  *and* the rigid set did not change, so a step that drops a point, which
  changes ``ē``, is never the last).

Before any fit every frame is screened (:class:`wcme.screen.FrameScreen`):
frames with too few or degenerate points, or at another scale than the
reference, get a status and a NaN pose instead of an exception, and wild
samples are dropped so that the all-points first fit starts from a sane
point set (the robust start; the alternative, reporting such frames as
failed, would lose frames that a single glitch makes unusable).

Two guards that the paper does not need on its data but real data does
(see ``docs/method.md``, "The traps"):

* a floor on the rigid set: when fewer than ``min_rigid`` points would stay
  rigid (or they would be collinear), the last valid set is kept and the
  frame stops (reported in ``floor_hit``);
* residuals below the numerical resolution of the data are treated as equal,
  so a frame identical to the reference or noise-free data gives the exact
  transform instead of dividing by zero.

:func:`estimate` is written for speed, with two backends: a compiled numba
kernel that runs each frame's whole loop (:mod:`wcme._kernel`, the default
when numba imports) and a vectorised numpy pool of frames
(:mod:`wcme._numpy_backend`), both chunk by chunk on worker threads;
:mod:`wcme.reference` is the same loop one frame at a time, and the tests
check that all three agree.
"""

from __future__ import annotations

import os
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import ArrayLike

from . import motion as _motion
from ._backend import ACOS_SQRT_HALF, FrameSource, Problem, Result
from ._numpy_backend import run_pool
from .motion import (
    BadFrameWarning,
    FrameScreen,
    MotionEstimate,
    as_frames,
    check_reference,
    reference_size,
    residual_resolution,
    resolve_count,
    usable_points,
)
from .options import (
    ACCELERATIONS,
    BACKENDS,
    DEFAULT_ACCELERATION,
    DEFAULT_ANDERSON_DEPTH,
    DEFAULT_BACKEND,
    DEFAULT_GAUSS_NEWTON_ITERATIONS,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_MIN_RIGID,
    DEFAULT_POWER,
    DEFAULT_SOLVER,
    DEFAULT_TOL,
    MAX_ANDERSON_DEPTH,
    MAX_ITERATIONS_LIMIT,
    MAX_POWER,
    NO_FLOOR,
    SCALE_TOLERANCE,
    WILD_FACTOR,
    WeightOptions,
    check_options,
)

#: The names of this module; the defaults, limits and the options object come from
#: :mod:`wcme.options` and are importable from here too.
__all__ = [
    "ACCELERATIONS",
    "BACKENDS",
    "DEFAULT_ANDERSON_DEPTH",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_POWER",
    "DEFAULT_TOL",
    "MAX_ANDERSON_DEPTH",
    "MAX_ITERATIONS_LIMIT",
    "MAX_POWER",
    "NO_FLOOR",
    "ConvergenceWarning",
    "WeightOptions",
    "check_min_rigid",
    "check_options",
    "estimate",
    "estimate_with",
    "final_status",
    "mark_failed",
    "masked_as_nan",
    "unmask",
    "wcme_weights",
    "warn_bad_frames",
    "worker_count",
]


class ConvergenceWarning(UserWarning):
    """Some frames reached the iteration cap before their residuals settled."""


def wcme_weights(
    residuals: ArrayLike, rigid: ArrayLike, *, power: float = DEFAULT_POWER, resolution: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """One WCME re-weighting step: weights and rigid set from residuals.

    Parameters
    ----------
    residuals : (F, N) array, metres
        Distances after the previous fit (any value where not ``rigid``-eligible).
    rigid : (F, N) bool array
        Points rigid now; the mean residual ``ē`` is taken over these, and
        only these can stay rigid.
    power : float
        Exponent ``p`` of the weight function ``cos^p`` (paper: 2).
    resolution : float, metres
        Residuals below this are raised to it (numerical round-off floor).

    Returns
    -------
    weights : (F, N) array in [0, 1]
    new_rigid : (F, N) bool array
    """
    residuals = np.maximum(np.where(rigid, residuals, 0.0), resolution)
    count = rigid.sum(axis=1)
    mean = np.where(rigid, residuals, 0.0).sum(axis=1) / np.maximum(count, 1)
    norm = mean / ACOS_SQRT_HALF * np.pi
    x = residuals / norm[:, None]
    new_rigid = rigid & (x < 0.5)
    weights = np.where(new_rigid, np.cos(np.pi * np.where(new_rigid, x, 0.0)) ** power, 0.0)
    return weights, new_rigid


#: Frames processed together by default (see ``chunk_size`` of :func:`estimate`).
DEFAULT_CHUNK_SIZE = 256


def check_min_rigid(min_rigid: int | float, n_points: int) -> None:
    """Reject a ``min_rigid`` count above the number of points (WCME would reduce to least squares)."""
    if (
        isinstance(min_rigid, (int, np.integer))
        and not isinstance(min_rigid, (bool, np.bool_))
        and min_rigid > n_points
    ):
        raise ValueError(
            f"min_rigid={min_rigid} is more than the {n_points} points of the "
            f"reference, so no point could ever be dropped; give a count up to "
            f"{n_points} or a fraction such as 0.1"
        )


def estimate(
    reference,
    frames,
    *,
    power: float = DEFAULT_POWER,
    solver: str = DEFAULT_SOLVER,
    gauss_newton_iterations: int = DEFAULT_GAUSS_NEWTON_ITERATIONS,
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    min_rigid: int | float = DEFAULT_MIN_RIGID,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    workers: int | None = None,
    progress=False,
    backend: str = DEFAULT_BACKEND,
    wild_factor: float = WILD_FACTOR,
    scale_tolerance: float = SCALE_TOLERANCE,
    acceleration: str = DEFAULT_ACCELERATION,
    anderson_depth: int = DEFAULT_ANDERSON_DEPTH,
) -> MotionEstimate:
    """Estimate the rigid motion of every frame onto the reference with WCME.

    Each frame is first screened (:class:`wcme.screen.FrameScreen`): frames
    with fewer than 3 usable points, coinciding or collinear points, or point
    distances at another scale than the reference's get their status and a
    NaN pose, and wild samples (far from where the frame's other points put
    them) are dropped as missing, so that no single sample can steer the first
    fit (the robust start). Every other frame is fitted on its usable points
    with weight 1, then re-weighted
    (:func:`wcme_weights`) and re-fitted until it stops. One pass of the loop:

    1. new weights and rigid set from the last fit's residuals;
    2. the floor: if fewer than ``min_rigid`` points (or collinear ones) would
       stay rigid, the last fit is kept and the frame stops (``floor_hit``);
    3. the weighted fit, warm-started from the last rotation for the
       linearised solver, and the residuals of every usable point;
    4. the stopping rule: the frame stops when the rigid set was not changed
       by step 1 *and* no residual moved by more than ``tol`` times the size
       of the reference (:func:`wcme.screen.reference_size`), so the result
       does not depend on the unit; it also stops after ``max_iterations``
       passes (``converged`` False, status ``"not converged"``, with a warning).

    The rigid set can only shrink, and when it shrinks the mean residual that
    the weights are scaled by changes, so a step that drops a point is never
    the last one even when the fit barely moved (dropping a point of nearly
    zero weight moves it very little). :mod:`wcme.reference` is the same loop
    written one frame at a time, and gives the same result.

    The status of every frame is in ``status`` of the result (see
    :data:`wcme.motion.STATUSES`); frames that got no pose or had wild
    samples are announced by a :class:`wcme.motion.BadFrameWarning`.

    Frames are independent and processed ``chunk_size`` at a time, so the
    extra memory is bounded by ``chunk_size``, not by the number of frames,
    and the result does not depend on ``chunk_size``.

    Parameters
    ----------
    reference : (N, 3) array, metres
        The reference shape (the paper uses the first frame).
    frames : (F, N, 3) array or a single (N, 3) frame, metres
        Points in the same order as ``reference``; NaN marks a missing point,
        which gets weight 0 and is reported in ``missing`` (so do masked
        entries of a ``numpy.ma`` array). Not copied (and never modified)
        when it is a float64 array.
    power : float
        Exponent ``p`` of the weight function ``cos^p(π x)``; the paper chose
        2 and compared 1, 4 and 8 (Fig. 2). The norm rule (zero weight at
        twice the mean residual) is the same for every ``p``. Must lie in
        (0, :data:`MAX_POWER`].
    solver : {"kabsch", "linearised"}
        How each weighted fit is solved: closed form, or the paper's
        linearised rotation with Gauss-Newton passes.
    gauss_newton_iterations : int
        Passes of the linearised solver per weighted fit (paper: 2). Every
        weighted fit after the first starts from the previous estimate.
    tol : float, relative to the reference's size (no unit)
        The paper stops when the residuals are "the same" in two iterations;
        here, when no residual changed by more than ``tol`` times the RMS
        distance of the reference points to their centroid and the rigid set
        did not change (step 4 above). Default :data:`DEFAULT_TOL`.
    max_iterations : int
        Cap on re-weighting iterations per frame (default
        :data:`DEFAULT_MAX_ITERATIONS`, at most :data:`MAX_ITERATIONS_LIMIT`);
        frames that reach it are reported in ``converged`` and ``status``, and
        a :class:`ConvergenceWarning` is issued.
    min_rigid : int or float
        Floor on the rigid set: a count (>= 3), or a fraction of each frame's
        usable points (rounded up, at least 3). Default 0.1: on 41 real
        markers this is 5, and on the 651-vertex test model 66. When fewer
        points would stay rigid, the last valid set is kept. A count above
        the number of points is an error (it would make WCME a plain
        least-squares fit). ``0``: no floor at all, the paper's loop as
        printed (for comparison only): the rigid set may shrink to one
        point and is never checked for collinearity, and a frame stops
        (``floor_hit``, keeping the last set) only when no point would stay
        rigid; with two or fewer rigid points the rotation is not
        determined, which is what the floor prevents.
    chunk_size : int
        Frames worked on at once by each worker (default 256). With the numpy
        backend the working memory is about ``workers · chunk_size · N · 200``
        bytes (33 MB per worker for 651 points), whatever the length of the
        capture; the numba backend needs only a few arrays of ``N`` per worker
        and calls its kernel on at most 64 of the ``chunk_size`` frames at a
        time. The result is the same for every value.
    workers : int, optional
        Threads that screen, then fit, frames at the same time, each with its
        own chunk (numpy releases the GIL in its loops, the numba kernels
        throughout).
        Default: one per CPU core, at most 4 and at most one per
        ``chunk_size`` frames. The result is the
        same for every value.
    progress : bool or callable
        ``True`` shows a tqdm progress bar over the frames; a callable is
        called as ``progress(frames_done, n_frames)`` whenever frames finish.
        Off by default.
    backend : {"auto", "numba", "numpy"}
        How the loop runs. ``"numba"``: a compiled kernel
        (:mod:`wcme._kernel`) runs each frame's whole loop with the passes
        over the points fused, one chunk of frames per call on the worker
        threads (``solver="kabsch"`` only; compiled on first use, about 4 s here,
        and cached on disk for later processes). ``"numpy"``: the vectorised
        pool of frames described below. ``"auto"`` (default): numba when it
        can be imported and the solver is ``"kabsch"``, else numpy. Both give
        the result of :mod:`wcme.reference` (the tests check this).
    wild_factor : float
        The robust start: a sample whose median change of distance to the
        other points exceeds ``wild_factor`` reference sizes is dropped before
        the first fit (default :data:`wcme.options.WILD_FACTOR`, a change as
        large as the whole shape; ``numpy.inf`` turns this check off).
    acceleration : {"none", "anderson"}
        ``"none"`` (default): the plain loop above, the paper's. ``"anderson"``:
        the same map and the same stopping rule, its fixed point approached by
        safeguarded Anderson extrapolation over the pose (numba backend only;
        :func:`wcme._kernel._anderson_loop`): an extrapolated pose is kept
        only when the step from it leaves the rigid set unchanged and moves
        the residuals less than the step before, the history starts anew
        whenever the rigid set changes (so the set only changes in plain
        steps), and after 10 rejected trials a frame finishes with plain
        steps. ``iterations`` counts every weighted fit, rejected trials
        included. On the synthetic test (400 frames) it ends on the same
        rigid sets in every frame with 12.35 fits per frame instead of
        22.39 (1.81x). At the default ``tol`` the rotations differ by up to
        2e-6 degrees, what the tolerance leaves open: each loop stops about
        1e-6 degrees from the exact fixed point, so agreement to 1e-7
        degrees can only be asked for at finer tolerances. There the
        accelerated loop gains more, since each further decade costs the
        plain loop 3.6 fits and it about 1.3: 1.99x at ``tol=1e-10``, 2.04x
        at 1e-11 and 2.08x at 1e-12, with the same rigid sets and rotations
        within 2e-8, 2e-9 and 2e-10 degrees of the plain loop
        (``benchmarks/speed.py`` reports this sweep). What it cannot shorten is
        the path of the rigid set (6.5 of the plain loop's 22.4 fits on
        average come before the set's last change), since the set only
        changes in plain steps. On the AnimFace marker clips, where the rigid
        set runs down to the floor, the path of the loop matters and it ends
        on other rigid sets in 17 of 1590 (jaw), 59 of 1499 (cheeks) and 2 of
        902 (eyebrows) frames. Hence the default (rule: the plain loop unless
        the accelerated one ends on the same rigid sets on the synthetic test
        *and* the real clips).
    anderson_depth : int
        Steps of history of the extrapolation (default
        :data:`DEFAULT_ANDERSON_DEPTH`, at most :data:`MAX_ANDERSON_DEPTH`);
        used only with ``acceleration="anderson"``.
    scale_tolerance : float
        A frame whose median ratio of point distances to the reference's lies
        outside ``[1/scale_tolerance, scale_tolerance]`` gets status
        ``"scale mismatch"`` and no pose (default
        :data:`wcme.options.SCALE_TOLERANCE`; ``numpy.inf`` turns it off).

    Returns
    -------
    MotionEstimate
        ``reference ≈ frames[f] @ rotation[f].T + translation[f]``.

    Raises
    ------
    ValueError
        For mismatched shapes or an invalid option (bad frames are not an
        error: they get their status).
    """
    options = check_options(
        power=power,
        solver=solver,
        gauss_newton_iterations=gauss_newton_iterations,
        tol=tol,
        max_iterations=max_iterations,
        min_rigid=min_rigid,
        wild_factor=wild_factor,
        scale_tolerance=scale_tolerance,
        acceleration=acceleration,
        anderson_depth=anderson_depth,
        backend=backend,
    )
    return estimate_with(
        reference, frames, options, chunk_size=chunk_size, workers=workers, progress=progress, stacklevel=2
    )


def estimate_with(
    reference,
    frames,
    options: WeightOptions,
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    workers: int | None = None,
    progress=False,
    stacklevel: int = 1,
) -> MotionEstimate:
    """:func:`estimate` with its weight-loop options given as one checked :class:`WeightOptions`.

    For callers that check the options once and pass them on
    (:func:`wcme.estimate_sequence` runs the loop several times with the same
    options): ``estimate(reference, frames, power=p, ...)`` is
    ``estimate_with(reference, frames, check_options(power=p, ...))``.
    ``chunk_size``, ``workers`` and ``progress`` are as in :func:`estimate`
    (they change how the work is run, never the result). ``stacklevel``: the
    warnings name the code this many calls above this function (1: its caller).
    """
    if not isinstance(options, WeightOptions):
        raise TypeError(
            f"options={options!r} must be a WeightOptions; build it with "
            "wcme.options.check_options(power=..., tol=...)"
        )
    if isinstance(chunk_size, (bool, np.bool_)) or int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size={chunk_size!r} must be a positive whole number of frames")
    chunk_size = int(chunk_size)
    if workers is not None and (
        isinstance(workers, (bool, np.bool_)) or int(workers) != workers or workers < 1
    ):
        raise ValueError(f"workers={workers!r} must be a positive whole number of threads or None")
    kernel = _numba_kernel(options.backend, options.solver)
    if options.acceleration == "anderson" and kernel is None:
        raise ValueError(
            "acceleration='anderson' runs in the numba backend only (solver='kabsch' "
            "with numba installed); use acceleration='none' for the numpy backend"
        )
    reference, finite_reference, scale = check_reference(masked_as_nan(reference))
    check_min_rigid(options.min_rigid, int(finite_reference.sum()))
    frames, masked = unmask(frames)
    frames = as_frames(frames, reference.shape[0])
    n_frames, n_points = frames.shape[:2]
    if masked is not None:
        masked = np.broadcast_to(masked, frames.shape).any(axis=2)

    # Screen every frame first (chunk by chunk, on the worker threads): statuses of frames that
    # cannot be fitted, wild samples dropped (the robust start).
    missing = np.empty((n_frames, n_points), dtype=bool)
    status = np.empty(n_frames, dtype=f"<U{max(len(name) for name in _motion.STATUSES)}")
    screen = FrameScreen(
        reference, finite_reference, wild_factor=options.wild_factor, scale_tolerance=options.scale_tolerance
    )

    def screen_chunk(start):
        stop = min(start + chunk_size, n_frames)
        usable = usable_points(frames[start:stop], finite_reference)
        if masked is not None:
            usable &= ~masked[start:stop]
        screened = screen.screen(frames[start:stop], usable)
        missing[start:stop] = ~screened.usable
        status[start:stop] = screened.status

    n_workers = worker_count(workers, n_frames, chunk_size)
    if n_workers == 1:
        for start in range(0, n_frames, chunk_size):
            screen_chunk(start)
    else:  # each chunk writes its own rows, so the result does not depend on the order
        with ThreadPoolExecutor(n_workers) as executor:
            for _ in executor.map(screen_chunk, range(0, n_frames, chunk_size)):
                pass
    failed = np.isin(status, _motion.FAILED_STATUSES)
    guarded = options.guarded
    floor = (
        resolve_count(options.min_rigid, (~missing).sum(axis=1), "min_rigid")
        if guarded
        else np.ones(n_frames, dtype=int)
    )

    result = Result(n_frames, n_points)
    problem = Problem(
        reference=reference,
        finite_reference=finite_reference,
        frames=frames,
        missing=missing,
        floor=np.ascontiguousarray(floor, dtype=np.int64),
        power=options.power,
        solver=options.solver,
        gauss_newton_iterations=int(options.gauss_newton_iterations),
        tol=options.tol * reference_size(reference, finite_reference),
        max_iterations=options.max_iterations,
        resolution=residual_resolution(scale),
        anderson_depth=options.anderson_depth if options.acceleration == "anderson" else 0,
        guarded=guarded,
    )
    fitted = np.flatnonzero(~failed)
    report = _progress_reporter(progress, n_frames)
    if failed.any():
        report(int(failed.sum()))
    source = FrameSource(fitted)
    capacity = min(chunk_size, n_frames)
    run = run_pool if kernel is None else kernel
    if n_workers == 1:
        run(problem, result, capacity, report, source)
    else:
        lock = threading.Lock()

        def locked_report(count):
            with lock:
                report(count)

        with ThreadPoolExecutor(n_workers) as executor:
            jobs = [
                executor.submit(run, problem, result, capacity, locked_report, source)
                for _ in range(n_workers)
            ]
            for job in jobs:
                job.result()
    report(None)

    result.converged[failed] = False
    unsettled = np.flatnonzero(~result.converged & ~failed)
    if unsettled.size:
        warnings.warn(
            f"{unsettled.size} of {n_frames} frames reached max_iterations={options.max_iterations} before "
            f"their residuals settled to tol={options.tol:g} of the reference's size (first: frame "
            f"{int(unsettled[0])}); raise max_iterations or tol",
            ConvergenceWarning,
            stacklevel=stacklevel + 1,
        )
    status = final_status(status, result.converged, result.floor_hit)
    warn_bad_frames(status, stacklevel=stacklevel + 1)
    mark_failed(result, failed)
    result.residuals[missing] = np.nan
    return MotionEstimate(
        rotation=result.rotation,
        translation=result.translation,
        weights=result.weights,
        rigid=result.rigid,
        residuals=result.residuals,
        iterations=result.iterations,
        converged=result.converged,
        floor_hit=result.floor_hit,
        missing=missing,
        method="wcme",
        options=options,
        status=status,
    )


def unmask(frames: ArrayLike) -> np.ndarray:
    """A ``numpy.ma`` array as (its data, its mask); anything else as (itself, None)."""
    if isinstance(frames, np.ma.MaskedArray):
        mask = np.ma.getmaskarray(frames)
        return np.asarray(frames.data, dtype=float), (mask if mask.any() else None)
    return frames, None


def masked_as_nan(values: ArrayLike) -> np.ndarray:
    """A ``numpy.ma`` array with NaN at its masked entries (whole rows); anything else as is."""
    data, mask = unmask(values)
    if mask is None:
        return data
    data = np.array(data, dtype=float, copy=True)
    data[np.broadcast_to(mask, data.shape).any(axis=-1)] = np.nan
    return data


def final_status(screened: np.ndarray, converged: np.ndarray, floor_hit: np.ndarray) -> np.ndarray:
    """Status of every frame from the screen's and the loop's outcome (see :data:`wcme.motion.STATUSES`)."""
    status = np.array(screened, copy=True)
    fitted = ~np.isin(status, _motion.FAILED_STATUSES)
    status[fitted & (status == "")] = _motion.STATUS_OK
    status[fitted & floor_hit & (status == _motion.STATUS_OK)] = _motion.STATUS_FLOOR_HIT
    status[fitted & ~converged] = _motion.STATUS_NOT_CONVERGED
    return status


def warn_bad_frames(status: np.ndarray, stacklevel: int = 2) -> None:
    """One :class:`wcme.motion.BadFrameWarning` counting the frames without pose or with wild samples."""
    counts = {name: int((status == name).sum()) for name in _motion.FAILED_STATUSES + (_motion.STATUS_WILD,)}
    counts = {name: count for name, count in counts.items() if count}
    if counts:
        first = int(np.flatnonzero(np.isin(status, list(counts)))[0])
        warnings.warn(
            f"{sum(counts.values())} of {status.size} frames: "
            + ", ".join(f"{count} {name}" for name, count in counts.items())
            + f" (first: frame {first}); frames without a pose have NaN rotation and "
            "translation, see the result's status",
            BadFrameWarning,
            stacklevel=stacklevel + 1,
        )


def mark_failed(result: Result, failed: np.ndarray) -> None:
    """Give the ``failed`` frames (F,) bool a NaN pose, no weights and no rigid points, in place."""
    if not np.any(failed):
        return
    result.rotation[failed] = np.nan
    result.translation[failed] = np.nan
    result.weights[failed] = 0.0
    result.rigid[failed] = False
    result.residuals[failed] = np.nan
    result.iterations[failed] = 0
    result.converged[failed] = False
    result.floor_hit[failed] = False


def _numba_kernel(backend, solver):
    """The driver of the compiled kernel, :func:`wcme._kernel.run_kernel`, or None for the numpy path.

    numba is an optional dependency, so :mod:`wcme._kernel` is imported here,
    only when the numba backend is chosen.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r} is not known; use one of {BACKENDS}")
    if backend == "numpy" or (backend == "auto" and solver != "kabsch"):
        return None
    if solver != "kabsch":
        raise ValueError(
            f"backend='numba' runs solver='kabsch' only, not solver={solver!r}; "
            "use backend='numpy' or 'auto' for it"
        )
    try:
        from ._kernel import run_kernel
    except ImportError as error:
        if backend == "auto":
            return None
        raise ValueError(
            f"backend='numba' needs numba ({error}); install it or use backend='numpy'"
        ) from error
    return run_kernel


def worker_count(workers: int | None, n_frames: int, chunk_size: int) -> int:
    """Threads to use: ``workers``, or by default one per core (at most 4) with a full chunk each."""
    if workers is None:
        return max(1, min(os.cpu_count() or 1, 4, n_frames // chunk_size))
    return int(workers)


def _progress_reporter(progress, n_frames):
    """A function ``report(k)`` telling that ``k`` more frames finished (``None``: all done)."""
    if progress is False or progress is None:
        return lambda k: None
    if progress is True:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_frames, unit="frame", desc="wcme")

        def report(k):
            if k is None:
                bar.close()
            else:
                bar.update(k)

        return report
    if not callable(progress):
        raise ValueError(f"progress={progress!r} must be True, False or a callable(done, total)")
    done = [0]

    def report(k):
        if k:  # only when frames finished (a step of the numpy pool may finish none)
            done[0] += k
            progress(done[0], n_frames)

    return report
