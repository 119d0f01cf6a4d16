"""Compiled parts of the frame screen (:class:`wcme.screen.FrameScreen`): one pass per frame.

:func:`usable_points` is :func:`wcme.motion.usable_points` in one loop, and
:func:`measure_frames` gives, for each frame of a chunk, what the screen's
quick pass (:meth:`wcme.screen.FrameScreen._quick_pass`) and its collinearity
check need:

* the number of usable points, and whether the frame is *full* (its usable
  points are the reference's finite points);
* for full frames with every coordinate below a bound: the largest residual
  of the all-points fit (centroids, 3 × 3 cross-covariance and its Kabsch
  rotation, as :func:`wcme.rigid.kabsch`: by a Newton iteration for the
  polar factor, or an SVD with the reflection fix);
* whether the frame's usable points and, for frames that are not full, the
  reference points at the same positions are certainly not collinear: a
  lower bound, from the 3 × 3 scatter of the centred points, on their spread
  ratio (second over first singular value, :func:`wcme.rigid.spread_ratio`)
  far above the degeneracy threshold.

The values agree with numpy's up to round-off only; the screen uses them
where round-off cannot change a status (a margin on the residual; spread
ratios not shown far from the threshold are computed by
:func:`wcme.rigid.spread_ratio`).

Importing this module needs numba (an optional dependency), so
:mod:`wcme.screen` imports it only when it is used, and keeps the numpy path
for when numba does not import. The functions release the GIL
(``nogil=True``) and are compiled on first use and cached on disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ._rotation import kabsch_rotation


@numba.njit(cache=True, nogil=True)
def usable_points(frames, finite_reference, out):
    """Points finite in the frame and in the reference into ``out`` (F, N) bool."""
    for f in range(frames.shape[0]):
        for n in range(frames.shape[1]):
            out[f, n] = (
                finite_reference[n]
                and np.isfinite(frames[f, n, 0])
                and np.isfinite(frames[f, n, 1])
                and np.isfinite(frames[f, n, 2])
            )


#: A point set whose centroid lies farther from the origin than this many times the
#: RMS distance of its points to their centroid is never shown spread out here:
#: :func:`wcme.rigid.spread_ratio` centres the points as given, and its round-off
#: grows with that distance.
FAR_FROM_ORIGIN = 100.0


@numba.njit(cache=True, nogil=True)
def _clearly_spread(moments, centre, count, limit):
    """Whether the spread ratio of the points is certainly at least ``limit``.

    ``moments[:6]`` is the scatter ``S`` of ``count`` points about their
    centroid ``centre``. With ``λ1 ≥ λ2 ≥ λ3 ≥ 0`` its eigenvalues, ``c2 =
    λ1 λ2 + λ1 λ3 + λ2 λ3`` (the sum of its principal 2 × 2 minors) is at
    most ``3 λ1 λ2`` and ``λ1`` at most the trace, so the spread ratio
    ``√(λ2 / λ1)`` of :func:`wcme.rigid.spread_ratio` is at least
    ``√(c2 / 3) / trace``; this bound is compared with ``limit``. False when
    the scatter is not finite or the set lies far from the origin
    (:data:`FAR_FROM_ORIGIN`).
    """
    s00, s01, s02, s11, s12, s22 = moments[0], moments[1], moments[2], moments[3], moments[4], moments[5]
    trace = s00 + s11 + s22
    if count == 0 or not (trace > 0.0 and np.isfinite(trace)):
        return False
    offset = centre[0] * centre[0] + centre[1] * centre[1] + centre[2] * centre[2]
    if not (offset * count <= FAR_FROM_ORIGIN * FAR_FROM_ORIGIN * trace):
        return False
    minors = (s00 * s11 - s01 * s01) + (s00 * s22 - s02 * s02) + (s11 * s22 - s12 * s12)
    # (not (a < b): false for NaN)
    return minors >= 3.0 * (limit * trace) ** 2 and np.isfinite(minors)


#: Reassociating the sums lets LLVM vectorise the loops over the points; it
#: changes only their rounding (as any other order of summation would).
_FASTMATH = {"reassoc", "contract"}


@numba.njit(cache=True, nogil=True)
def _load(points, mask, bound, columns, weight):
    """Points (N, 3) where ``mask`` into ``columns`` (3, N), 0 elsewhere, and ``weight`` (N,) 1 or 0.

    Returns the number of points, whether every coordinate is below ``bound``
    (false for NaN) and the sums of the coordinates.
    """
    count = 0
    bounded = True
    c0 = c1 = c2 = 0.0
    for n in range(points.shape[0]):
        m = mask[n]
        x0 = points[n, 0] if m else 0.0
        x1 = points[n, 1] if m else 0.0
        x2 = points[n, 2] if m else 0.0
        count += m
        c0 += x0
        c1 += x1
        c2 += x2
        bounded &= (abs(x0) < bound) & (abs(x1) < bound) & (abs(x2) < bound)
        columns[0, n] = x0
        columns[1, n] = x1
        columns[2, n] = x2
        weight[n] = 1.0 if m else 0.0
    return count, bounded, c0, c1, c2


@numba.njit(cache=True, nogil=True)
def _same(mask, finite_reference):
    """Whether the bool arrays ``mask`` and ``finite_reference`` (N,) are equal."""
    differ = 0
    for n in range(mask.shape[0]):
        differ += mask[n] != finite_reference[n]
    return differ == 0


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _scatter(columns, weight, c0, c1, c2, moments):
    """Scatter of the points about ``c`` into ``moments[:6]`` (xx, xy, xz, yy, yz, zz)."""
    s00 = s01 = s02 = s11 = s12 = s22 = 0.0
    for n in range(columns.shape[1]):
        w = weight[n]
        a0 = (columns[0, n] - c0) * w
        a1 = (columns[1, n] - c1) * w
        a2 = (columns[2, n] - c2) * w
        s00 += a0 * a0
        s01 += a0 * a1
        s02 += a0 * a2
        s11 += a1 * a1
        s12 += a1 * a2
        s22 += a2 * a2
    moments[0], moments[1], moments[2], moments[3], moments[4], moments[5] = s00, s01, s02, s11, s12, s22


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _scatter_and_cross(columns, weight, c0, c1, c2, target, moments):
    """As :func:`_scatter`, and the cross-covariance with ``target`` (3, N) into ``moments[6:15]``."""
    s00 = s01 = s02 = s11 = s12 = s22 = 0.0
    h00 = h01 = h02 = h10 = h11 = h12 = h20 = h21 = h22 = 0.0
    for n in range(columns.shape[1]):
        w = weight[n]
        a0 = (columns[0, n] - c0) * w
        a1 = (columns[1, n] - c1) * w
        a2 = (columns[2, n] - c2) * w
        b0 = target[0, n]
        b1 = target[1, n]
        b2 = target[2, n]
        s00 += a0 * a0
        s01 += a0 * a1
        s02 += a0 * a2
        s11 += a1 * a1
        s12 += a1 * a2
        s22 += a2 * a2
        h00 += a0 * b0
        h01 += a0 * b1
        h02 += a0 * b2
        h10 += a1 * b0
        h11 += a1 * b1
        h12 += a1 * b2
        h20 += a2 * b0
        h21 += a2 * b1
        h22 += a2 * b2
    moments[0], moments[1], moments[2], moments[3], moments[4], moments[5] = s00, s01, s02, s11, s12, s22
    moments[6], moments[7], moments[8] = h00, h01, h02
    moments[9], moments[10], moments[11] = h10, h11, h12
    moments[12], moments[13], moments[14] = h20, h21, h22


@numba.njit(cache=True, nogil=True, fastmath=_FASTMATH)
def _squared_residuals(columns, weight, c0, c1, c2, target, rotation, out):
    """``|R (x - c) - y|²`` of every point into ``out`` (N,) (0 where the weight is 0)."""
    r00, r01, r02 = rotation[0, 0], rotation[0, 1], rotation[0, 2]
    r10, r11, r12 = rotation[1, 0], rotation[1, 1], rotation[1, 2]
    r20, r21, r22 = rotation[2, 0], rotation[2, 1], rotation[2, 2]
    for n in range(columns.shape[1]):
        w = weight[n]
        a0 = (columns[0, n] - c0) * w
        a1 = (columns[1, n] - c1) * w
        a2 = (columns[2, n] - c2) * w
        e0 = r00 * a0 + r01 * a1 + r02 * a2 - target[0, n]
        e1 = r10 * a0 + r11 * a1 + r12 * a2 - target[1, n]
        e2 = r20 * a0 + r21 * a1 + r22 * a2 - target[2, n]
        out[n] = e0 * e0 + e1 * e1 + e2 * e2


@numba.njit(cache=True, nogil=True)
def _largest_residual(moments, columns, weight, c0, c1, c2, target, cross, rotation, scratch):
    """Largest residual of the all-points fit of the points onto ``target``; inf when not finite.

    The fit (as :func:`wcme.rigid.kabsch`): the rotation of
    :func:`wcme._rotation.kabsch_rotation` (the weight loop's solve) from the
    cross-covariance ``moments[6:15]`` of the points centred on ``c`` with
    the centred reference ``target``; the residuals are those of the rigid motion ``y ≈ R (x - c) + cy``.
    """
    for i in range(3):
        for j in range(3):
            cross[i, j] = moments[6 + 3 * i + j]
            if not np.isfinite(cross[i, j]):
                return np.inf
    kabsch_rotation(cross, rotation)
    _squared_residuals(columns, weight, c0, c1, c2, target, rotation, scratch)
    largest = 0.0
    for n in range(scratch.shape[0]):
        # (not (a <= b): a NaN makes the result NaN)
        if not (scratch[n] <= largest):
            largest = scratch[n]
    largest = math.sqrt(largest)
    if not np.isfinite(largest):
        return np.inf
    return largest


@numba.njit(cache=True, nogil=True)
def measure_frames(
    frames,
    usable,
    finite_reference,
    reference,
    centred_reference,
    bound,
    spread_limit,
    counts,
    full,
    largest,
    frame_spread,
    reference_spread,
):
    """What the frame screen needs of each frame of a chunk, into the (F,) output arrays.

    Parameters
    ----------
    frames : (F, N, 3) array; read only where ``usable``
    usable : (F, N) bool array
    finite_reference : (N,) bool array
    reference : (N, 3) array, 0 where not finite
    centred_reference : (3, N) array, the reference minus the centroid of its
        finite points, 0 where not finite
    bound : float, a full frame with a usable coordinate of at least this size gets no fit
    spread_limit : float, see ``frame_spread``

    Outputs
    -------
    counts : int, usable points
    full : bool, the usable points are the finite reference points, and at least 3
    largest : the largest residual of the all-points fit of a full frame with
        every coordinate below ``bound``; ``inf`` for other frames or when the
        fit is not finite
    frame_spread : bool, the spread ratio of the frame's usable points is
        certainly at least ``spread_limit`` (:func:`_clearly_spread`)
    reference_spread : bool, for frames that are not full: that of the
        reference points where the frame is usable; False for full frames
    """
    n_points = frames.shape[1]
    columns = np.empty((3, n_points))
    weight = np.empty(n_points)
    scratch = np.empty(n_points)
    moments = np.empty(15)
    centre = np.empty(3)
    cross = np.empty((3, 3))
    rotation = np.empty((3, 3))
    for f in range(frames.shape[0]):
        mask = usable[f]
        count, bounded, c0, c1, c2 = _load(frames[f], mask, bound, columns, weight)
        counts[f] = count
        full[f] = count >= 3 and _same(mask, finite_reference)
        largest[f] = np.inf
        reference_spread[f] = False
        if count:
            c0, c1, c2 = c0 / count, c1 / count, c2 / count
        centre[0], centre[1], centre[2] = c0, c1, c2
        if full[f]:
            _scatter_and_cross(columns, weight, c0, c1, c2, centred_reference, moments)
            if bounded:
                largest[f] = _largest_residual(
                    moments, columns, weight, c0, c1, c2, centred_reference, cross, rotation, scratch
                )
        else:
            _scatter(columns, weight, c0, c1, c2, moments)
        frame_spread[f] = _clearly_spread(moments, centre, count, spread_limit)
        if not full[f]:
            count, bounded, c0, c1, c2 = _load(reference, mask, bound, columns, weight)
            if count:
                c0, c1, c2 = c0 / count, c1 / count, c2 / count
            centre[0], centre[1], centre[2] = c0, c1, c2
            _scatter(columns, weight, c0, c1, c2, moments)
            reference_spread[f] = _clearly_spread(moments, centre, count, spread_limit)
