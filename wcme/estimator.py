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

Before any fit every frame is screened (:class:`wcme.motion.FrameScreen`):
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
when numba imports) and a vectorised numpy pool of frames (see the notes
above ``_Pool``), both chunk by chunk on worker threads;
:mod:`wcme.reference` is the same loop one frame at a time, and the tests
check that all three agree.
"""
from __future__ import annotations

import os
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from . import rigid as _rigid
from . import motion as _motion
from .motion import (BadFrameWarning, FrameScreen, MotionEstimate, as_frames, check_reference,
                     reference_size, resolve_count, usable_points)

#: acos(√0.5) = π/4: the norm rule puts weight 0.5 at the mean residual for cos².
_ACOS_SQRT_HALF = float(np.arccos(np.sqrt(0.5)))


class ConvergenceWarning(UserWarning):
    """Some frames reached the iteration cap before their residuals settled."""


def wcme_weights(residuals, rigid, *, power=2.0, resolution=0.0):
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
    norm = mean / _ACOS_SQRT_HALF * np.pi
    x = residuals / norm[:, None]
    new_rigid = rigid & (x < 0.5)
    weights = np.where(new_rigid, np.cos(np.pi * np.where(new_rigid, x, 0.0)) ** power, 0.0)
    return weights, new_rigid


def _reweight(residuals, rigid, count, power, resolution, floored, weights, new_rigid):
    """The WCME weight rule into the given (F, N) buffers, as :func:`wcme.estimate` uses it.

    The rule of :func:`wcme_weights`, written for speed: ``residuals`` must be
    finite, and ``cos²(π x)`` is computed as ``1 / (1 + tan²(π x))`` (numpy's
    tan is vectorised, its cos is not), ``cos^p`` as its ``p/2``-th power.
    The weights agree with :func:`wcme_weights` to a few units in the last
    place and the rigid sets exactly (up to ties at that level).
    :mod:`wcme.reference` uses this function too.
    """
    np.maximum(residuals, resolution, out=floored)
    # mean residual over the rigid points, ē; norm = ē / acos(√0.5) · π
    mean = np.einsum("fn,fn->f", floored, rigid) / np.maximum(count, 1)
    norm = mean / _ACOS_SQRT_HALF * np.pi
    x = np.divide(floored, norm[:, None], out=floored)
    np.less(x, 0.5, out=new_rigid)
    new_rigid &= rigid
    np.multiply(x, np.pi, out=x)
    np.tan(x, out=x)  # any value where not rigid: the weight there is set to 0 below
    np.multiply(x, x, out=x)
    x += 1.0
    np.divide(new_rigid, x, out=weights)  # cos² = 1 / (1 + tan²), 0 where not rigid
    if power != 2.0:
        np.power(weights, power / 2.0, out=weights)
    return weights, new_rigid


#: Frames processed together by default (see ``chunk_size`` of :func:`estimate`).
DEFAULT_CHUNK_SIZE = 256

#: Cap on re-weighting iterations per frame, used by :func:`estimate`, the command
#: line and :mod:`wcme.headpose`. The AnimFace clips need up to about 1,000 (the
#: eyebrows clip 988 at a tolerance of 1e-9 m); a cap of 100 left up to 10 % of
#: their frames unsettled.
DEFAULT_MAX_ITERATIONS = 2000

#: Largest ``max_iterations`` accepted (a frame needing more has not converged).
MAX_ITERATIONS_LIMIT = 10_000_000

#: Default stopping tolerance, relative to the size of the reference
#: (:func:`wcme.motion.reference_size`, the RMS distance of its points to their
#: centroid): on a face of about 0.1 m this is 1e-9 m, the tolerance the
#: workbook used in metres before it was made unit-free.
DEFAULT_TOL = 1e-8

#: Largest weight exponent accepted: ``cos^p`` of points near twice the mean
#: residual underflows to 0 for much larger ``p``, leaving no weight to fit on.
MAX_POWER = 64.0


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))


def check_options(*, power, tol, max_iterations) -> tuple[float, float, int]:
    """Validate the options shared by the WCME estimators; returns them as float, float, int.

    Raises
    ------
    ValueError
        With a one-line reason: ``power`` not a number in (0, :data:`MAX_POWER`],
        ``tol`` not a finite number >= 0, ``max_iterations`` not a whole number
        in [1, :data:`MAX_ITERATIONS_LIMIT`].
    """
    if not _is_number(power) or not (0.0 < float(power) <= MAX_POWER):
        raise ValueError(f"power={power!r} must be a number in (0, {MAX_POWER:g}] (the exponent "
                         "of the cos^p weights; the paper uses 2)")
    if not _is_number(tol) or not (np.isfinite(float(tol)) and float(tol) >= 0.0):
        raise ValueError(f"tol={tol!r} must be a finite number >= 0 (relative to the size of the "
                         f"reference; default {DEFAULT_TOL:g})")
    if (not _is_number(max_iterations) or not np.isfinite(float(max_iterations))
            or float(max_iterations) != int(max_iterations)
            or not 1 <= int(max_iterations) <= MAX_ITERATIONS_LIMIT):
        raise ValueError(f"max_iterations={max_iterations!r} must be a whole number from 1 to "
                         f"{MAX_ITERATIONS_LIMIT:,} (default {DEFAULT_MAX_ITERATIONS})")
    return float(power), float(tol), int(max_iterations)


def check_min_rigid(min_rigid, n_points: int) -> None:
    """Reject a ``min_rigid`` count above the number of points (WCME would reduce to least squares)."""
    if (isinstance(min_rigid, (int, np.integer)) and not isinstance(min_rigid, (bool, np.bool_))
            and min_rigid > n_points):
        raise ValueError(f"min_rigid={min_rigid} is more than the {n_points} points of the "
                         f"reference, so no point could ever be dropped; give a count up to "
                         f"{n_points} or a fraction such as 0.1")


def estimate(
    reference,
    frames,
    *,
    power: float = 2.0,
    solver: str = "kabsch",
    gauss_newton_iterations: int = 2,
    tol: float = DEFAULT_TOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    min_rigid: int | float = 0.1,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    workers: int | None = None,
    progress=False,
    backend: str = "auto",
    wild_factor: float = _motion.WILD_FACTOR,
    scale_tolerance: float = _motion.SCALE_TOLERANCE,
) -> MotionEstimate:
    """Estimate the rigid motion of every frame onto the reference with WCME.

    Each frame is first screened (:class:`wcme.motion.FrameScreen`): frames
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
       of the reference (:func:`wcme.motion.reference_size`), so the result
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
        least-squares fit).
    chunk_size : int
        Frames worked on at once by each worker (default 256). With the numpy
        backend the working memory is about ``workers · chunk_size · N · 200``
        bytes (33 MB per worker for 651 points), whatever the length of the
        capture; the numba backend needs only a few arrays of ``N`` per worker
        and calls its kernel on at most 64 of the ``chunk_size`` frames at a
        time. The result is the same for every value.
    workers : int, optional
        Threads that fit frames at the same time, each with its own chunk
        (numpy releases the GIL in its loops, the numba kernel throughout).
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
        the first fit (default :data:`wcme.motion.WILD_FACTOR`, a change as
        large as the whole shape; ``numpy.inf`` turns this check off).
    scale_tolerance : float
        A frame whose median ratio of point distances to the reference's lies
        outside ``[1/scale_tolerance, scale_tolerance]`` gets status
        ``"scale mismatch"`` and no pose (default
        :data:`wcme.motion.SCALE_TOLERANCE`; ``numpy.inf`` turns it off).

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
    if solver not in _rigid.SOLVERS:
        raise ValueError(f"solver={solver!r} is not known; use one of {_rigid.SOLVERS}")
    power, tol, max_iterations = check_options(power=power, tol=tol,
                                               max_iterations=max_iterations)
    if not _is_number(wild_factor) or not float(wild_factor) > 0:
        raise ValueError(f"wild_factor={wild_factor!r} must be a positive number (or numpy.inf)")
    if not _is_number(scale_tolerance) or not float(scale_tolerance) > 1:
        raise ValueError(f"scale_tolerance={scale_tolerance!r} must be a number above 1 "
                         "(or numpy.inf)")
    if solver == "linearised" and int(gauss_newton_iterations) < 1:
        raise ValueError(
            f"gauss_newton_iterations={gauss_newton_iterations!r} must be at least 1; "
            "the paper uses 2"
        )
    if isinstance(chunk_size, (bool, np.bool_)) or int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size={chunk_size!r} must be a positive whole number of frames")
    chunk_size = int(chunk_size)
    if workers is not None and (isinstance(workers, (bool, np.bool_)) or int(workers) != workers
                                or workers < 1):
        raise ValueError(f"workers={workers!r} must be a positive whole number of threads or None")
    kernel = _numba_kernel(backend, solver)
    reference, finite_reference, scale = check_reference(_masked_as_nan(reference))
    check_min_rigid(min_rigid, int(finite_reference.sum()))
    frames, masked = _unmask(frames)
    frames = as_frames(frames, reference.shape[0])
    n_frames, n_points = frames.shape[:2]
    if masked is not None:
        masked = np.broadcast_to(masked, frames.shape).any(axis=2)

    # Screen every frame first (chunk by chunk): statuses of frames that cannot be fitted,
    # wild samples dropped (the robust start).
    missing = np.empty((n_frames, n_points), dtype=bool)
    status = np.empty(n_frames, dtype=f"<U{max(len(name) for name in _motion.STATUSES)}")
    screen = FrameScreen(reference, finite_reference, wild_factor=wild_factor,
                         scale_tolerance=scale_tolerance)
    for start in range(0, n_frames, chunk_size):
        stop = min(start + chunk_size, n_frames)
        usable = usable_points(frames[start:stop], finite_reference)
        if masked is not None:
            usable &= ~masked[start:stop]
        screened = screen.screen(frames[start:stop], usable)
        missing[start:stop] = ~screened.usable
        status[start:stop] = screened.status
    failed = np.isin(status, _motion.FAILED_STATUSES)
    floor = resolve_count(min_rigid, (~missing).sum(axis=1), "min_rigid")

    result = _Result(n_frames, n_points)
    problem = _Problem(
        reference=reference, finite_reference=finite_reference, frames=frames, missing=missing,
        floor=np.ascontiguousarray(floor, dtype=np.int64), power=power, solver=solver,
        gauss_newton_iterations=int(gauss_newton_iterations),
        tol=tol * reference_size(reference, finite_reference),
        max_iterations=max_iterations, resolution=64 * np.finfo(float).eps * scale,
    )
    fitted = np.flatnonzero(~failed)
    report = _progress_reporter(progress, n_frames)
    if failed.any():
        report(int(failed.sum()))
    source = _FrameSource(fitted)
    capacity = min(chunk_size, n_frames)
    n_workers = _worker_count(workers, n_frames, chunk_size)
    run = _run_pool if kernel is None else _run_kernel
    if n_workers == 1:
        run(problem, result, capacity, report, source)
    else:
        lock = threading.Lock()

        def locked_report(count):
            with lock:
                report(count)

        with ThreadPoolExecutor(n_workers) as executor:
            jobs = [executor.submit(run, problem, result, capacity, locked_report, source)
                    for _ in range(n_workers)]
            for job in jobs:
                job.result()
    report(None)

    result.converged[failed] = False
    unsettled = np.flatnonzero(~result.converged & ~failed)
    if unsettled.size:
        warnings.warn(
            f"{unsettled.size} of {n_frames} frames reached max_iterations={max_iterations} before "
            f"their residuals settled to tol={tol:g} of the reference's size (first: frame "
            f"{int(unsettled[0])}); raise max_iterations or tol",
            ConvergenceWarning,
            stacklevel=2,
        )
    status = _final_status(status, result.converged, result.floor_hit)
    _warn_bad_frames(status, stacklevel=3)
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
        options=dict(
            power=power, solver=solver, gauss_newton_iterations=gauss_newton_iterations,
            tol=tol, max_iterations=max_iterations, min_rigid=min_rigid, wild_factor=wild_factor,
            scale_tolerance=scale_tolerance,
        ),
        status=status,
    )


def _unmask(frames):
    """A ``numpy.ma`` array as (its data, its mask); anything else as (itself, None)."""
    if isinstance(frames, np.ma.MaskedArray):
        mask = np.ma.getmaskarray(frames)
        return np.asarray(frames.data, dtype=float), (mask if mask.any() else None)
    return frames, None


def _masked_as_nan(values):
    """A ``numpy.ma`` array with NaN at its masked entries (whole rows); anything else as is."""
    data, mask = _unmask(values)
    if mask is None:
        return data
    data = np.array(data, dtype=float, copy=True)
    data[np.broadcast_to(mask, data.shape).any(axis=-1)] = np.nan
    return data


def _final_status(screened, converged, floor_hit):
    """Status of every frame from the screen's and the loop's outcome (see :data:`wcme.motion.STATUSES`)."""
    status = np.array(screened, copy=True)
    fitted = ~np.isin(status, _motion.FAILED_STATUSES)
    status[fitted & (status == "")] = _motion.STATUS_OK
    status[fitted & floor_hit & (status == _motion.STATUS_OK)] = _motion.STATUS_FLOOR_HIT
    status[fitted & ~converged] = _motion.STATUS_NOT_CONVERGED
    return status


def _warn_bad_frames(status, stacklevel=2):
    """One :class:`wcme.motion.BadFrameWarning` counting the frames without pose or with wild samples."""
    counts = {name: int((status == name).sum())
              for name in _motion.FAILED_STATUSES + (_motion.STATUS_WILD,)}
    counts = {name: count for name, count in counts.items() if count}
    if counts:
        first = int(np.flatnonzero(np.isin(status, list(counts)))[0])
        warnings.warn(
            f"{sum(counts.values())} of {status.size} frames: "
            + ", ".join(f"{count} {name}" for name, count in counts.items())
            + f" (first: frame {first}); frames without a pose have NaN rotation and "
            "translation, see the result's status",
            BadFrameWarning, stacklevel=stacklevel + 1)


def mark_failed(result, failed) -> None:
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


BACKENDS = ("auto", "numba", "numpy")


def _numba_kernel(backend, solver):
    """The compiled kernel :func:`wcme._kernel.wcme_frames`, or None for the numpy path."""
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r} is not known; use one of {BACKENDS}")
    if backend == "numpy" or (backend == "auto" and solver != "kabsch"):
        return None
    if solver != "kabsch":
        raise ValueError(f"backend='numba' runs solver='kabsch' only, not solver={solver!r}; "
                         "use backend='numpy' or 'auto' for it")
    try:
        from ._kernel import wcme_frames
    except ImportError as error:
        if backend == "auto":
            return None
        raise ValueError(f"backend='numba' needs numba ({error}); install it or use "
                         "backend='numpy'") from error
    return wcme_frames


#: Frames per call of the compiled kernel (its memory does not depend on it;
#: small batches keep the worker threads evenly loaded and the progress fine).
_KERNEL_BATCH = 64


def _run_kernel(problem, result, capacity, report, source):
    """Fit frames from ``source`` with the compiled kernel, a batch per call (it releases the GIL).

    Frames the kernel hands back (a changed rigid set whose collinearity it
    cannot decide exactly, see :func:`wcme._kernel._collinear`) are fitted
    again from the start by the numpy pool, which decides it with
    :func:`wcme.rigid.spread_ratio`.
    """
    from ._kernel import wcme_frames

    batch = max(1, min(capacity, _KERNEL_BATCH))
    deferred = np.zeros(batch, dtype=bool)
    while True:
        frames = source.take(batch)
        if not frames.size:
            return
        if int(frames[-1]) - int(frames[0]) + 1 == frames.size:  # consecutive: write in place
            part = slice(int(frames[0]), int(frames[-1]) + 1)
            out = result
        else:  # frames around a failed one: fit a gathered copy, then scatter
            part = slice(0, frames.size)
            out = _Result(frames.size, problem.frames.shape[1])
        # (a copy of the batch only when the frames are not contiguous: one compiled version)
        wcme_frames(np.ascontiguousarray(problem.frames[frames if out is not result else part]),
                    np.ascontiguousarray(problem.missing[frames]), problem.target_points,
                    problem.witnesses, np.ascontiguousarray(problem.floor[frames]), problem.power,
                    problem.resolution, problem.tol, problem.max_iterations, out.rotation[part],
                    out.translation[part], out.weights[part], out.rigid[part],
                    out.residuals[part], out.iterations[part], out.converged[part],
                    out.floor_hit[part], deferred[: frames.size])
        out.translation[part] += problem.reference_shift
        if out is not result:
            out.scatter(result, frames)
        again = frames[deferred[: frames.size]]
        report(frames.size - again.size)
        if again.size:
            _run_pool(problem, result, min(capacity, again.size), report, _FrameList(again))


# ---------------------------------------------------------------------------
# The fast path. Frames are fitted in a pool of up to ``chunk_size`` slots; a
# slot whose frame has stopped is parked (its result written out, its weights
# frozen) and refilled with the next frame. Every quantity of a frame is
# computed from that frame's row alone (row-wise reductions, one small matrix
# product per frame), so the result does not depend on which slot or chunk a
# frame is in.
#
# Coordinates are shifted for accuracy: the reference by the centroid of its
# points, each frame by the centroid of its usable points. A fit in shifted
# coordinates has the same rotation, and the translation is shifted back.
# The weighted moments of a frame come from one product of (4, N) by (N, 4):
#   [x; 1] · diag(w) · [y, 1]  =  [[Σ w x yᵀ, Σ w x], [Σ w yᵀ, Σ w]],
# and the residuals from one product [R | t] · [x; 1].
# ---------------------------------------------------------------------------


@dataclass
class _Problem:
    reference: np.ndarray  # (N, 3), NaN rows where not finite
    finite_reference: np.ndarray  # (N,) bool
    frames: np.ndarray  # (F, N, 3), not copied
    missing: np.ndarray  # (F, N) bool
    floor: np.ndarray  # (F,) int
    power: float
    solver: str
    gauss_newton_iterations: int
    tol: float
    max_iterations: int
    resolution: float

    def __post_init__(self):
        finite = self.finite_reference
        self.reference_shift = self.reference[finite].mean(axis=0)
        shifted = np.where(finite[:, None], self.reference - self.reference_shift, 0.0)
        self.target_rows = np.ascontiguousarray(shifted.T)  # (3, N)
        self.target_points = self.target_rows  # (3, N), for the compiled kernel
        self.target_ext = np.column_stack([shifted, np.ones(len(shifted))])  # (N, 4)
        # [1, y, y yᵀ (upper)] per point: the moments of any subset, for a quick spread test
        upper = np.triu_indices(3)
        self.target_powers = np.column_stack(
            [finite.astype(float), shifted, (shifted[:, :, None] * shifted[:, None, :])[:, upper[0], upper[1]]])
        # a few points per frame whose residual change is a lower bound of the largest one
        n_points = len(shifted)
        self.sample_points = np.unique(np.linspace(0, n_points - 1, min(n_points, 32)).astype(int))
        self.witnesses = np.ascontiguousarray(_witness_triangles(shifted, finite), dtype=np.int64)

    def collinear(self, rigid):
        """Whether each (k, N) rigid set is collinear, exactly as :func:`wcme.rigid.spread_ratio` decides.

        A set holding a witness triangle is not (see :func:`_witness_triangles`);
        the others get a quick estimate from the moments of the shifted
        reference, and only sets it cannot clear by a wide margin go to the
        exact test.
        """
        result = np.zeros(len(rigid), dtype=bool)
        if len(self.witnesses):
            held = rigid[:, self.witnesses].all(axis=2).any(axis=1)
            rest = np.flatnonzero(~held)
            if rest.size:
                result[rest] = self._collinear_screened(rigid[rest])
            return result
        return self._collinear_screened(rigid)

    def _collinear_screened(self, rigid):

        moments = (rigid[:, None, :].astype(float) @ self.target_powers)[:, 0]  # (k, 10)
        count = moments[:, 0]
        centre = moments[:, 1:4] / count[:, None]
        second = np.empty((len(count), 3, 3))
        upper = np.triu_indices(3)
        second[:, upper[0], upper[1]] = moments[:, 4:]
        second[:, upper[1], upper[0]] = moments[:, 4:]
        scatter = second - count[:, None, None] * centre[:, :, None] * centre[:, None, :]
        eigen = np.linalg.eigvalsh(scatter)
        with np.errstate(invalid="ignore", divide="ignore"):
            clear = eigen[:, 1] > 1e-8 * eigen[:, 2]  # spread ratio above 1e-4, far from 1e-9
        result = np.zeros(len(count), dtype=bool)
        doubtful = np.flatnonzero(~clear)
        if doubtful.size:
            result[doubtful] = (_rigid.spread_ratio(self.reference, rigid[doubtful])
                                < _rigid.DEGENERACY_RATIO)
        return result


def _witness_triangles(points, finite, n_cells: int = 4):
    """Triangles of reference points whose presence proves a set is not collinear, (T, 3) indices.

    For a set holding a triangle T, the second eigenvalue of the set's centred
    scatter is at least T's own (the centroid minimises the scatter), and the
    first at most the trace of the scatter of all points; so the set's spread
    ratio is at least sqrt(λ₂(T) / trace(all)). Only triangles that keep this
    bound above 1e-4 (far above the 1e-9 degeneracy threshold) are kept. One
    triangle is built, from points far apart, in each cell of an
    ``n_cells × n_cells`` grid over the two main axes of the points, so that
    some survive when parts of the face drop out of the rigid set.
    """
    index = np.flatnonzero(finite)
    if index.size < 3:
        return np.zeros((0, 3), dtype=int)
    centred = points[index] - points[index].mean(axis=0)
    total = (centred ** 2).sum()
    axes = np.linalg.svd(centred, full_matrices=False)[2][:2]
    coordinates = centred @ axes.T  # (n, 2): position along the two main axes
    edges = [np.quantile(coordinates[:, k], np.linspace(0, 1, n_cells + 1)[1:-1]) for k in (0, 1)]
    cell = np.searchsorted(edges[0], coordinates[:, 0]) * n_cells + np.searchsorted(edges[1], coordinates[:, 1])
    triangles = []
    for number in range(n_cells * n_cells):
        members = index[cell == number]
        if members.size < 3:
            continue
        p = points[members]
        a = np.argmax(((p - p.mean(axis=0)) ** 2).sum(axis=1))
        b = np.argmax(((p - p[a]) ** 2).sum(axis=1))
        line = (p[b] - p[a]) / max(np.linalg.norm(p[b] - p[a]), 1e-300)
        offset = (p - p[a]) - ((p - p[a]) @ line)[:, None] * line
        c = np.argmax((offset ** 2).sum(axis=1))
        triangle = p[[a, b, c]]
        centred = triangle - triangle.mean(axis=0)
        second = np.linalg.eigvalsh(centred.T @ centred)[1]
        if len({a, b, c}) == 3 and second > 1e-8 * total:
            triangles.append(members[[a, b, c]])
    return np.array(triangles, dtype=int).reshape(-1, 3)


class _Result:
    def __init__(self, n_frames, n_points):
        self.rotation = np.zeros((n_frames, 3, 3))
        self.translation = np.zeros((n_frames, 3))
        self.weights = np.zeros((n_frames, n_points))
        self.rigid = np.zeros((n_frames, n_points), dtype=bool)
        self.residuals = np.zeros((n_frames, n_points))
        self.iterations = np.zeros(n_frames, dtype=int)
        self.converged = np.zeros(n_frames, dtype=bool)
        self.floor_hit = np.zeros(n_frames, dtype=bool)

    FIELDS = ("rotation", "translation", "weights", "rigid", "residuals", "iterations",
              "converged", "floor_hit")

    def scatter(self, result, frames):
        """Copy this result's rows into ``result`` at the given frame indices."""
        for name in self.FIELDS:
            getattr(result, name)[frames] = getattr(self, name)



def _worker_count(workers, n_frames, chunk_size):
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
        if k is not None:
            done[0] += k
            progress(done[0], n_frames)
    return report


def _fit_moments(problem, points, weighted, initial_rotation):
    """Weighted fit of each slot in shifted coordinates: rotation (S, 3, 3), translation (S, 3).

    ``points`` is (S, 7, N): shifted frame coordinates, a row of ones and the
    shifted reference. ``weighted`` is an (S, 4, N) buffer whose last row holds
    the weights; its first three rows are overwritten with ``w · x``.
    """
    np.multiply(points[:, :3], weighted[:, 3:4], out=weighted[:, :3])
    moments = weighted @ problem.target_ext  # (S, 4, 4)
    total = moments[:, 3, 3]
    source_centre = moments[:, :3, 3] / total[:, None]
    target_centre = moments[:, 3, :3] / total[:, None]
    # H = Σ w (x - cx)(y - cy)ᵀ
    cross = moments[:, :3, :3] - moments[:, :3, 3, None] * target_centre[:, None, :]
    if problem.solver == "kabsch":
        rotation = _kabsch_rotation(cross)
    else:
        # Gauss-Newton on the moments: with p = R x̃, Σ w p pᵀ = R S Rᵀ and
        # Σ w p × ỹ is the axial vector of R H - (R H)ᵀ.
        second = weighted[:, :3, :] @ points[:, :3, :].transpose(0, 2, 1)  # Σ w x xᵀ
        scatter = second - moments[:, :3, 3, None] * source_centre[:, None, :]
        trace = np.trace(scatter, axis1=1, axis2=2)
        rotation = np.array(initial_rotation, dtype=float, copy=True)
        eye = np.eye(3)
        for _ in range(problem.gauss_newton_iterations):
            turned = rotation @ cross
            rhs = np.stack([turned[:, 1, 2] - turned[:, 2, 1], turned[:, 2, 0] - turned[:, 0, 2],
                            turned[:, 0, 1] - turned[:, 1, 0]], axis=1)
            normal = trace[:, None, None] * eye - rotation @ scatter @ rotation.transpose(0, 2, 1)
            delta = np.linalg.solve(normal, rhs[..., None])[..., 0]
            rotation = Rotation.from_rotvec(delta).as_matrix() @ rotation
    translation = target_centre - (rotation @ source_centre[..., None])[..., 0]
    return rotation, translation


def _kabsch_rotation(cross):
    """The proper rotation R maximising tr(R H) for each cross-covariance H, (S, 3, 3).

    With H = U Σ Vᵀ (batched SVD) the answer is R = V D Uᵀ, D = diag(1, 1, d),
    d = sign det(V Uᵀ) on the smallest singular value (no reflections).
    """
    u, _, vt = np.linalg.svd(cross)
    v = vt.transpose(0, 2, 1)
    ut = u.transpose(0, 2, 1)
    v[:, :, 2] *= np.where(np.linalg.det(v @ ut) < 0, -1.0, 1.0)[:, None]
    return v @ ut


def _residuals(points, usable, rotation, translation, mapped, out):
    """Distance of every point to the reference after the fit, (S, N); 0 where not usable.

    ``[R | t | -I] @ [x; 1; y]`` gives ``R x + t - y`` in one product per slot.
    ``mapped`` is an (S, 3, N) buffer, ``out`` an (S, N) one.
    """
    n_slots = len(rotation)
    transform = np.empty((n_slots, 3, 7))
    transform[:, :, :3] = rotation
    transform[:, :, 3] = translation
    transform[:, :, 4:] = -np.eye(3)
    np.matmul(transform, points, out=mapped)
    np.einsum("sin,sin->sn", mapped, mapped, out=out)
    np.sqrt(out, out=out)
    if not usable.all():
        out *= usable
    return out


class _Pool:
    """The frames being fitted, one per slot; every array has the slots as first axis."""

    #: Per-slot state: arrays moved together when the pool shrinks.
    STATE = ("frame", "live", "points", "source_shift", "usable", "rigid", "count", "weighted",
             "residuals", "rotation", "translation", "iterations", "floor")

    def __init__(self, problem, capacity):
        n_points = problem.frames.shape[1]
        self.problem = problem
        self.capacity = capacity
        self.frame = np.full(capacity, -1)  # frame index per slot
        self.live = np.zeros(capacity, dtype=bool)  # still iterating (else parked)
        # shifted frame coordinates, a row of ones, the shifted reference
        self.points = np.zeros((capacity, 7, n_points))
        self.points[:, 3] = 1.0
        self.points[:, 4:] = problem.target_rows
        self.source_shift = np.zeros((capacity, 3))
        self.usable = np.zeros((capacity, n_points), dtype=bool)
        self.rigid = np.zeros((capacity, n_points), dtype=bool)
        self.count = np.zeros(capacity, dtype=int)  # size of the rigid set
        self.weighted = np.zeros((capacity, 4, n_points))  # w x of the last fit; row 3: w
        self.residuals = np.zeros((capacity, n_points))
        self.rotation = np.broadcast_to(np.eye(3), (capacity, 3, 3)).copy()
        self.translation = np.zeros((capacity, 3))
        self.iterations = np.zeros(capacity, dtype=int)
        self.floor = np.full(capacity, 3)
        self._buffers()

    def _buffers(self):
        shape = self.residuals.shape
        self.spare_weighted = np.zeros(self.weighted.shape)
        self.mapped = np.empty((shape[0], 3, shape[1]))
        self.floored = np.empty(shape)
        self.new_residuals = np.empty(shape)
        self.new_rigid = np.empty(shape, dtype=bool)

    def load(self, slots, frame_indices):
        """Put frames into parked slots and make their first, all-points fit."""
        problem = self.problem
        usable = ~problem.missing[frame_indices]
        complete = usable.all()
        counts = usable.sum(axis=1)
        points = np.empty((len(slots), 7, usable.shape[1]))
        coordinates = points[:, :3]
        coordinates[...] = problem.frames[frame_indices].transpose(0, 2, 1)
        if not complete:
            coordinates[np.broadcast_to(~usable[:, None, :], coordinates.shape)] = 0.0
        shift = coordinates.sum(axis=2) / counts[:, None]
        coordinates -= shift[:, :, None]
        if not complete:
            coordinates *= usable[:, None, :]
        points[:, 3] = 1.0
        points[:, 4:] = problem.target_rows
        weighted = np.empty((len(slots), 4, usable.shape[1]))
        weighted[:, 3] = usable
        initial = np.broadcast_to(np.eye(3), (len(slots), 3, 3))
        rotation, translation = _fit_moments(problem, points, weighted, initial)
        residuals = _residuals(points, usable, rotation, translation,
                               np.empty((len(slots), 3, usable.shape[1])), np.empty(usable.shape))
        self.frame[slots] = frame_indices
        self.live[slots] = True
        self.points[slots] = points
        self.source_shift[slots] = shift
        self.usable[slots] = usable
        self.rigid[slots] = usable
        self.count[slots] = counts
        self.weighted[slots] = weighted
        self.residuals[slots] = residuals
        self.rotation[slots] = rotation
        self.translation[slots] = translation
        self.iterations[slots] = 0
        self.floor[slots] = problem.floor[frame_indices]

    def finish(self, slots, result, *, converged, floor_hit):
        """Write the current fit of these slots out and park them."""
        problem = self.problem
        frames = self.frame[slots]
        rotation = self.rotation[slots]
        result.rotation[frames] = rotation
        # back from shifted coordinates: t = t' + a - R b
        result.translation[frames] = (self.translation[slots] + problem.reference_shift
                                      - (rotation @ self.source_shift[slots][..., None])[..., 0])
        result.weights[frames] = self.weighted[slots, 3]
        result.rigid[frames] = self.rigid[slots]
        result.residuals[frames] = self.residuals[slots]
        result.iterations[frames] = self.iterations[slots]
        result.converged[frames] = converged
        result.floor_hit[frames] = floor_hit
        self.live[slots] = False

    def shrink(self):
        """Drop the parked slots (when no frames are left to load)."""
        keep = np.flatnonzero(self.live)
        for name in self.STATE:
            setattr(self, name, getattr(self, name)[keep])
        self.capacity = keep.size
        self._buffers()

    def step(self, result):
        """One re-weighting pass over every slot; returns how many frames finished."""
        problem = self.problem
        weighted = self.spare_weighted
        weights, rigid = _reweight(self.residuals, self.rigid, self.count, problem.power,
                                   problem.resolution, self.floored, weighted[:, 3],
                                   self.new_rigid)
        count = rigid.sum(axis=1)
        changed = count < self.count
        too_few = count < self.floor
        stop = too_few
        check = np.flatnonzero(changed & ~too_few & self.live)
        if check.size:
            stop = too_few.copy()
            stop[check] = problem.collinear(rigid[check])
        at_floor = np.flatnonzero(stop & self.live)
        if at_floor.size:
            self.finish(at_floor, result, converged=True, floor_hit=True)
        frozen = np.flatnonzero(~self.live)
        if frozen.size:  # parked slots repeat their last fit (valid, and never read)
            weights[frozen] = self.weighted[frozen, 3]
            rigid[frozen] = self.rigid[frozen]
            count[frozen] = self.count[frozen]
        rotation, translation = _fit_moments(problem, self.points, weighted, self.rotation)
        residuals = _residuals(self.points, self.usable, rotation, translation, self.mapped,
                               self.new_residuals)
        # Stopping rule: unchanged rigid set and no residual moved by more than tol.
        # The change at a few sample points is a lower bound of the largest change;
        # only where it is within tol is the largest change computed.
        candidates = self.live & ~changed
        cols = problem.sample_points
        sampled = np.abs(residuals[:, cols] - self.residuals[:, cols]).max(axis=1)
        rows = np.flatnonzero(candidates & (sampled <= problem.tol))
        settled = rows[np.abs(residuals[rows] - self.residuals[rows]).max(axis=1) <= problem.tol]
        # the new state becomes the current one; the old arrays are the next buffers
        self.new_residuals, self.residuals = self.residuals, residuals
        self.spare_weighted, self.weighted = self.weighted, weighted
        self.new_rigid, self.rigid = self.rigid, rigid
        self.count = count
        self.rotation, self.translation = rotation, translation
        self.iterations += self.live
        if settled.size:
            self.finish(settled, result, converged=True, floor_hit=False)
        capped = np.flatnonzero(self.live & (self.iterations >= problem.max_iterations))
        if capped.size:
            self.finish(capped, result, converged=False, floor_hit=False)
        return at_floor.size + settled.size + capped.size


class _FrameSource:
    """Hands out the next of the given frame indices to the pools (thread-safe)."""

    def __init__(self, frames):
        self.frames = np.asarray(frames, dtype=np.int64)
        self.next = 0
        self.lock = threading.Lock()

    def take(self, count):
        with self.lock:
            start = self.next
            self.next = min(start + count, self.frames.size)
            return self.frames[start:self.next]

    @property
    def exhausted(self):
        return self.next >= self.frames.size


class _FrameList:
    """Hands out the given frame indices (one worker only), as :class:`_FrameSource` does."""

    def __init__(self, frames):
        self.frames = np.asarray(frames)
        self.next = 0

    def take(self, count):
        start = self.next
        self.next = min(start + count, self.frames.size)
        return self.frames[start: self.next]

    @property
    def exhausted(self):
        return self.next >= self.frames.size


def _run_pool(problem, result, capacity, report, source):
    """Fit frames from ``source``: keep the pool full while frames are left, then let it drain."""
    with np.errstate(divide="ignore", invalid="ignore"):
        pool = _Pool(problem, capacity)
        while True:
            parked = np.flatnonzero(~pool.live)
            if parked.size >= max(1, pool.capacity // 16):
                # in batches of at most a quarter of the pool, which bounds the temporaries
                for start in range(0, parked.size, max(16, pool.capacity // 4)):
                    batch = parked[start: start + max(16, pool.capacity // 4)]
                    frames = source.take(batch.size)
                    if frames.size:
                        pool.load(batch[: frames.size], frames)
                parked = np.flatnonzero(~pool.live)
            if parked.size == pool.capacity:
                return
            if source.exhausted and parked.size > pool.capacity // 4:
                pool.shrink()
            report(pool.step(result))
