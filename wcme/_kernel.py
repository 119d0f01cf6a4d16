"""The numba backend of :func:`wcme.estimate`: the whole WCME loop of a frame, compiled.

:func:`wcme_frames` runs, for each frame of a chunk, the same loop as
:mod:`wcme.reference` (closed-form weighted Kabsch solve, ``solver="kabsch"``)
with every per-iteration pass over the points in three tight loops:

1. the weight rule (as :func:`wcme._numpy_backend.reweight`; ``cos(π x)`` as a
   polynomial exact to round-off, so the loop vectorises);
2. the weighted moments (Σ w, Σ w x, Σ w y, Σ w x yᵀ), from which the 3 × 3
   cross-covariance about the weighted centroids follows, then the rotation
   by Newton's polar iteration (:func:`wcme._rotation.polar_rotation`; a 3 × 3 SVD with
   the reflection fix where the cross-covariance is nearly rank-deficient
   or its determinant is not positive);
3. the residuals of every usable point, the largest residual change (the
   stopping rule) and the sum of the floored residuals over the new rigid set
   (the mean ``ē`` of the next re-weighting).

The floor on the size of the rigid set is checked here; a changed rigid set
that might be collinear (no witness triangle, spread ratio below 1e-4) is
not decided here: the frame is handed back and :func:`wcme.estimate` fits
it again with the numpy path, which decides with
:func:`wcme.rigid.spread_ratio` exactly as :mod:`wcme.reference` does.

Coordinates are shifted as in the numpy path (the reference by the centroid
of its finite points, each frame by the centroid of its usable points); the
translation is shifted back at the end.

The kernel releases the GIL (``nogil=True``), so :func:`wcme.estimate` calls
it from its worker threads, a batch of frames per call; it is compiled on
first use and cached on disk (``cache=True``), so later processes load it.
:func:`run_kernel` drives it for :func:`wcme.estimate`. Importing this module needs numba
(an optional dependency), so :mod:`wcme.estimator` imports it only when the numba
backend is chosen.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ._backend import ACOS_SQRT_HALF, FrameList, Result
from ._numpy_backend import run_pool
from ._rotation import kabsch_rotation


@numba.njit(cache=True, nogil=True)
def _collinear(target, rigid, witnesses):
    """0 where the rigid set is clearly not collinear, -1 where in doubt.

    A set holding one of the ``witnesses`` (T, 3), triangles of reference
    points that prove a set is not collinear (see
    :func:`wcme._backend.witness_triangles`), is not; the others are not
    when their spread ratio (as :func:`wcme.rigid.spread_ratio`) is far above
    :data:`wcme.rigid.DEGENERACY_RATIO`. Near it the ratio is at the level of
    round-off (the square root of an eigenvalue ratio near ``eps``) and would
    not decide exactly as :func:`wcme.rigid.spread_ratio` does, so such frames
    are handed back (``deferred``) to the numpy path, which uses that function.
    """
    for k in range(witnesses.shape[0]):
        if rigid[witnesses[k, 0]] and rigid[witnesses[k, 1]] and rigid[witnesses[k, 2]]:
            return 0
    ratio = _spread_ratio(target, rigid)
    if ratio < _DOUBTFUL_RATIO:
        return -1
    return 0


@numba.njit(cache=True, nogil=True)
def _spread_ratio(target, rigid):
    """Second over first singular value of the centred rigid reference points.

    As :func:`wcme.rigid.spread_ratio` computes it, up to round-off.
    """
    n_points = target.shape[1]
    count = 0
    centre = np.zeros(3)
    for n in range(n_points):
        if rigid[n]:
            count += 1
            for i in range(3):
                centre[i] += target[i, n]
    if count == 0:
        return 0.0
    for i in range(3):
        centre[i] /= count
    scatter = np.zeros((3, 3))
    for n in range(n_points):
        if rigid[n]:
            for i in range(3):
                a = target[i, n] - centre[i]
                for j in range(3):
                    scatter[i, j] += a * (target[j, n] - centre[j])
    eigen = np.linalg.eigvalsh(scatter)  # ascending
    first = math.sqrt(max(eigen[2], 0.0))
    second = math.sqrt(max(eigen[1], 0.0))
    if first > 0.0:
        return second / first
    return 0.0


@numba.njit(cache=True, nogil=True)
def _solve(moments, rotation, translation):
    """Kabsch fit from the weighted moments into ``rotation`` (3, 3) and ``translation`` (3,).

    ``moments`` (16,): Σ w, Σ w x (3), Σ w y (3), Σ w x yᵀ (9, row-major),
    with x the shifted frame points and y the shifted reference. The rotation
    is :func:`wcme._rotation.kabsch_rotation`'s: Newton's polar iteration where it applies,
    else the SVD of the cross-covariance with the reflection fix (as
    :func:`wcme.rigid.kabsch`).
    """
    total = moments[0]
    source_centre = np.empty(3)
    target_centre = np.empty(3)
    for i in range(3):
        source_centre[i] = moments[1 + i] / total
        target_centre[i] = moments[4 + i] / total
    cross = np.empty((3, 3))  # H = Σ w (x - cx)(y - cy)ᵀ = Σ w x yᵀ - (Σ w x) cyᵀ
    for i in range(3):
        for j in range(3):
            cross[i, j] = moments[7 + 3 * i + j] - moments[1 + i] * target_centre[j]
    kabsch_rotation(cross, rotation)
    for i in range(3):
        translation[i] = target_centre[i] - (
            rotation[i, 0] * source_centre[0]
            + rotation[i, 1] * source_centre[1]
            + rotation[i, 2] * source_centre[2]
        )


#: Spread ratio below which the kernel does not decide collinearity itself.
_DOUBTFUL_RATIO = 1e-4  # a margin above wcme.rigid.DEGENERACY_RATIO (1e-6)

#: Taylor coefficients of cos(y) in z = y², (-1)^k / (2k)!, k = 0 … 11: on
#: 0 ≤ y ≤ π/2 the first term left out is below 1e-19, so the sum is cos(y)
#: to round-off (a few units in the last place).
_COS_COEFFICIENTS = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(12))


@numba.njit(cache=True, nogil=True)
def _reweight(residuals, rigid, resolution, factor, half_power, weights, new_rigid):
    """The weight rule into ``weights`` and ``new_rigid``; returns the size of the new rigid set.

    As :func:`wcme._numpy_backend.reweight`: ``x = max(e, resolution) / norm`` with
    ``norm = ē / acos(√0.5) · π`` (``factor = 1 / norm``), rigid where
    ``x < 0.5`` among the rigid points, ``w = cos^p(π x)`` there, else 0.
    ``cos(π x)`` is its Taylor polynomial on ``[0, π/2]`` (exact to round-off;
    a loop without branches or calls, which LLVM vectorises).
    """
    c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11 = _COS_COEFFICIENTS
    count = 0
    for n in range(residuals.shape[0]):
        x = max(residuals[n], resolution) * factor
        keep = rigid[n] & (x < 0.5)
        y = math.pi * min(x, 0.5)
        z = y * y
        c = c0 + z * (
            c1
            + z
            * (
                c2
                + z
                * (c3 + z * (c4 + z * (c5 + z * (c6 + z * (c7 + z * (c8 + z * (c9 + z * (c10 + z * c11))))))))
            )
        )
        weights[n] = c * c if keep else 0.0
        new_rigid[n] = keep
        count += np.int64(keep)
    if half_power != 1.0:
        for n in range(residuals.shape[0]):
            weights[n] = weights[n] ** half_power
    return count


# Reassociating the sums lets LLVM vectorise this loop; it changes only the
# rounding of the sums (as any other order of summation would).
@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _moments(weights, source, target, moments):
    """Σ w, Σ w x (3), Σ w y (3), Σ w x yᵀ (9, row-major) into ``moments`` (16,).

    ``source`` and ``target`` are (3, N): the shifted frame and reference.
    """
    m0 = m1 = m2 = m3 = m4 = m5 = m6 = 0.0
    m7 = m8 = m9 = m10 = m11 = m12 = m13 = m14 = m15 = 0.0
    for n in range(weights.shape[0]):
        w = weights[n]
        a0, a1, a2 = w * source[0, n], w * source[1, n], w * source[2, n]
        y0, y1, y2 = target[0, n], target[1, n], target[2, n]
        m0 += w
        m1 += a0
        m2 += a1
        m3 += a2
        m4 += w * y0
        m5 += w * y1
        m6 += w * y2
        m7 += a0 * y0
        m8 += a0 * y1
        m9 += a0 * y2
        m10 += a1 * y0
        m11 += a1 * y1
        m12 += a1 * y2
        m13 += a2 * y0
        m14 += a2 * y1
        m15 += a2 * y2
    moments[0], moments[1], moments[2], moments[3] = m0, m1, m2, m3
    moments[4], moments[5], moments[6], moments[7] = m4, m5, m6, m7
    moments[8], moments[9], moments[10], moments[11] = m8, m9, m10, m11
    moments[12], moments[13], moments[14], moments[15] = m12, m13, m14, m15


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _residuals(source, target, usable, rigid, rotation, translation, resolution, old, out):
    """Residuals into ``out`` (0 where not usable).

    Returns the largest change from ``old`` and Σ max(e, resolution) over the
    rigid points.
    """
    n_points = source.shape[1]
    change = 0.0
    floored_sum = 0.0
    r00, r01, r02 = rotation[0, 0], rotation[0, 1], rotation[0, 2]
    r10, r11, r12 = rotation[1, 0], rotation[1, 1], rotation[1, 2]
    r20, r21, r22 = rotation[2, 0], rotation[2, 1], rotation[2, 2]
    t0, t1, t2 = translation[0], translation[1], translation[2]
    # two loops: the first (distances) vectorises, which a loop with the reductions does not
    for n in range(n_points):
        x0, x1, x2 = source[0, n], source[1, n], source[2, n]
        d0 = r00 * x0 + r01 * x1 + r02 * x2 + t0 - target[0, n]
        d1 = r10 * x0 + r11 * x1 + r12 * x2 + t1 - target[1, n]
        d2 = r20 * x0 + r21 * x1 + r22 * x2 + t2 - target[2, n]
        out[n] = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    for n in range(n_points):
        value = out[n] if usable[n] else 0.0
        out[n] = value
        change = max(change, abs(value - old[n]))
        floored_sum += max(value, resolution) if rigid[n] else 0.0
    return change, floored_sum


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _residuals_and_trial(
    source,
    target,
    usable,
    rigid,
    rotation,
    translation,
    trial_rotation,
    trial_translation,
    resolution,
    old,
    out,
    trial_out,
):
    """:func:`_residuals` of a fit and, in the same pass, of a trial pose into ``trial_out``.

    Returns the largest change of the fit's residuals from ``old``, and
    Σ max(e, resolution) over the rigid points for the fit and for the trial.
    """
    n_points = source.shape[1]
    change = 0.0
    floored_sum = 0.0
    trial_sum = 0.0
    r00, r01, r02 = rotation[0, 0], rotation[0, 1], rotation[0, 2]
    r10, r11, r12 = rotation[1, 0], rotation[1, 1], rotation[1, 2]
    r20, r21, r22 = rotation[2, 0], rotation[2, 1], rotation[2, 2]
    t0, t1, t2 = translation[0], translation[1], translation[2]
    s00, s01, s02 = trial_rotation[0, 0], trial_rotation[0, 1], trial_rotation[0, 2]
    s10, s11, s12 = trial_rotation[1, 0], trial_rotation[1, 1], trial_rotation[1, 2]
    s20, s21, s22 = trial_rotation[2, 0], trial_rotation[2, 1], trial_rotation[2, 2]
    u0, u1, u2 = trial_translation[0], trial_translation[1], trial_translation[2]
    for n in range(n_points):
        x0, x1, x2 = source[0, n], source[1, n], source[2, n]
        y0, y1, y2 = target[0, n], target[1, n], target[2, n]
        d0 = r00 * x0 + r01 * x1 + r02 * x2 + t0 - y0
        d1 = r10 * x0 + r11 * x1 + r12 * x2 + t1 - y1
        d2 = r20 * x0 + r21 * x1 + r22 * x2 + t2 - y2
        e0 = s00 * x0 + s01 * x1 + s02 * x2 + u0 - y0
        e1 = s10 * x0 + s11 * x1 + s12 * x2 + u1 - y1
        e2 = s20 * x0 + s21 * x1 + s22 * x2 + u2 - y2
        value = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) if usable[n] else 0.0
        trial = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) if usable[n] else 0.0
        out[n] = value
        trial_out[n] = trial
        change = max(change, abs(value - old[n]))
        floored_sum += max(value, resolution) if rigid[n] else 0.0
        trial_sum += max(trial, resolution) if rigid[n] else 0.0
    return change, floored_sum, trial_sum


@numba.njit(cache=True, nogil=True)
def _pose_parameters(rotation, translation, length, sign_like, out):
    """The pose as 7 numbers into ``out``: a unit quaternion (w, x, y, z) and ``translation / length``.

    Of the two quaternions of the rotation, the one on the side of ``sign_like``
    (a previous quaternion, (4,)) is taken, so that nearby rotations get
    nearby parameters.
    """
    trace = rotation[0, 0] + rotation[1, 1] + rotation[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        w, x = 0.25 * s, (rotation[2, 1] - rotation[1, 2]) / s
        y, z = (rotation[0, 2] - rotation[2, 0]) / s, (rotation[1, 0] - rotation[0, 1]) / s
    elif rotation[0, 0] > rotation[1, 1] and rotation[0, 0] > rotation[2, 2]:
        s = 2.0 * math.sqrt(1.0 + rotation[0, 0] - rotation[1, 1] - rotation[2, 2])
        w, x = (rotation[2, 1] - rotation[1, 2]) / s, 0.25 * s
        y, z = (rotation[0, 1] + rotation[1, 0]) / s, (rotation[0, 2] + rotation[2, 0]) / s
    elif rotation[1, 1] > rotation[2, 2]:
        s = 2.0 * math.sqrt(1.0 + rotation[1, 1] - rotation[0, 0] - rotation[2, 2])
        w, x = (rotation[0, 2] - rotation[2, 0]) / s, (rotation[0, 1] + rotation[1, 0]) / s
        y, z = 0.25 * s, (rotation[1, 2] + rotation[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + rotation[2, 2] - rotation[0, 0] - rotation[1, 1])
        w, x = (rotation[1, 0] - rotation[0, 1]) / s, (rotation[0, 2] + rotation[2, 0]) / s
        y, z = (rotation[1, 2] + rotation[2, 1]) / s, 0.25 * s
    if w * sign_like[0] + x * sign_like[1] + y * sign_like[2] + z * sign_like[3] < 0.0:
        w, x, y, z = -w, -x, -y, -z
    out[0], out[1], out[2], out[3] = w, x, y, z
    for i in range(3):
        out[4 + i] = translation[i] / length


@numba.njit(cache=True, nogil=True)
def _pose_from_parameters(parameters, length, rotation, translation):
    """The rigid pose of 7 pose parameters (the quaternion normalised) into ``rotation``, ``translation``."""
    w, x, y, z = parameters[0], parameters[1], parameters[2], parameters[3]
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    rotation[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    rotation[0, 1] = 2.0 * (x * y - w * z)
    rotation[0, 2] = 2.0 * (x * z + w * y)
    rotation[1, 0] = 2.0 * (x * y + w * z)
    rotation[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    rotation[1, 2] = 2.0 * (y * z - w * x)
    rotation[2, 0] = 2.0 * (x * z - w * y)
    rotation[2, 1] = 2.0 * (y * z + w * x)
    rotation[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    for i in range(3):
        translation[i] = parameters[4 + i] * length


@numba.njit(cache=True, nogil=True)
def _anderson_step(inputs, outputs, pairs, out):
    """Anderson extrapolation (type II) of a fixed-point map from its last ``pairs`` evaluations.

    ``inputs[i]`` and ``outputs[i]`` (rows of (M + 1, 7) arrays, oldest first)
    are x_i and g(x_i). With f_i = g(x_i) - x_i, the differences ΔF, ΔG of
    consecutive f and g, and γ minimising |f_last - ΔF γ| (normal equations,
    a relative ridge of 1e-12 against round-off), ``out`` = g_last - ΔG γ.
    Returns False (``out`` untouched) with fewer than two pairs or a singular
    system.
    """
    k = pairs - 1
    if k < 1:
        return False
    n = inputs.shape[1]
    delta_f = np.empty((k, n))
    delta_g = np.empty((k, n))
    last = np.empty(n)
    for j in range(k):
        for i in range(n):
            delta_f[j, i] = (outputs[j + 1, i] - inputs[j + 1, i]) - (outputs[j, i] - inputs[j, i])
            delta_g[j, i] = outputs[j + 1, i] - outputs[j, i]
    for i in range(n):
        last[i] = outputs[k, i] - inputs[k, i]
    system = np.empty((k, k + 1))
    trace = 0.0
    for a in range(k):
        for b in range(k):
            total = 0.0
            for i in range(n):
                total += delta_f[a, i] * delta_f[b, i]
            system[a, b] = total
        total = 0.0
        for i in range(n):
            total += delta_f[a, i] * last[i]
        system[a, k] = total
        trace += system[a, a]
    if not trace > 0.0:
        return False
    for a in range(k):
        system[a, a] += 1e-12 * trace
    # Gaussian elimination with partial pivoting on the k x k system (k <= M, small)
    for col in range(k):
        pivot = col
        for row in range(col + 1, k):
            if abs(system[row, col]) > abs(system[pivot, col]):
                pivot = row
        if system[pivot, col] == 0.0:
            return False
        if pivot != col:
            for c in range(k + 1):
                system[col, c], system[pivot, c] = system[pivot, c], system[col, c]
        for row in range(col + 1, k):
            factor = system[row, col] / system[col, col]
            for c in range(col, k + 1):
                system[row, c] -= factor * system[col, c]
    gamma = np.empty(k)
    for row in range(k - 1, -1, -1):
        total = system[row, k]
        for c in range(row + 1, k):
            total -= system[row, c] * gamma[c]
        gamma[row] = total / system[row, row]
    for i in range(n):
        value = outputs[k, i]
        for j in range(k):
            value -= delta_g[j, i] * gamma[j]
        out[i] = value
    return True


@numba.njit(cache=True, nogil=True)
def _push_pair(inputs, outputs, pairs, x, g):
    """Append the pair (x, g(x)) to the history (dropping the oldest when full); returns its size."""
    capacity = inputs.shape[0]
    if pairs == capacity:
        for j in range(capacity - 1):
            for i in range(inputs.shape[1]):
                inputs[j, i] = inputs[j + 1, i]
                outputs[j, i] = outputs[j + 1, i]
        pairs -= 1
    for i in range(inputs.shape[1]):
        inputs[pairs, i] = x[i]
        outputs[pairs, i] = g[i]
    return pairs + 1


#: Rejected trials after which :func:`_anderson_loop` finishes a frame with plain steps.
MAX_REJECTED = 10


@numba.njit(cache=True, nogil=True)
def _anderson_scratch(n_points, depth):
    """Working arrays of :func:`_anderson_loop` (allocated once per kernel call)."""
    return (
        np.empty(n_points),
        np.empty(n_points),
        np.empty(n_points),
        np.empty(n_points),
        np.empty(n_points),
        np.empty(n_points, dtype=np.bool_),
        np.empty((max(depth, 0) + 1, 7)),
        np.empty((max(depth, 0) + 1, 7)),
    )


@numba.njit(cache=True, nogil=True)
def _anderson_loop(
    source,
    target,
    witnesses,
    guarded,
    usable,
    floor,
    count,
    floored_sum,
    resolution,
    scale,
    half_power,
    tol,
    max_iterations,
    length,
    rotation,
    translation,
    weights,
    rigid,
    residuals,
    scratch,
):
    """The WCME loop of one frame, accelerated by safeguarded Anderson extrapolation.

    On entry ``rotation``, ``translation``, ``weights``, ``rigid``, ``residuals``
    hold the all-points fit (iteration 0) and ``floored_sum`` its Σ max(e,
    resolution); on return they hold the last weighted fit. Returns
    (iterations, converged, floor_hit, deferred) as the plain loop of
    :func:`wcme_frames` does; ``iterations`` counts weighted fits, rejected
    trials included.

    The map iterated is the plain loop's: a state (a pose and the rigid set)
    gives residuals, the weight rule gives weights and a rigid set, and the
    weighted fit gives the next pose. While the rigid set does not change,
    the map is smooth in the pose, and its fixed point is approached by
    Anderson extrapolation (:func:`_anderson_step`) over the pose parameters
    (:func:`_pose_parameters`) of the last steps (as many as the history arrays in
    ``scratch`` hold: ``depth + 1``, from :func:`_anderson_scratch`): the next state
    is a *trial* pose. A trial is kept only if the step from it leaves the
    rigid set unchanged and moves the residuals by less than the step that
    produced it; otherwise the loop goes back to the last fit (a state of the
    plain loop), forgets the history and takes the plain step from there. The
    history is also forgotten whenever the rigid set changes, so the rigid
    set only ever changes in a plain step. Every state's residuals come from a
    rigid pose, and the stopping rule is the plain loop's, applied to the step
    from the current state: unchanged rigid set and no residual moved by more
    than ``tol``; the pose returned is then that step's weighted fit.
    """
    residuals_fit, residuals_new, residuals_trial, new_weights, spare, new_rigid, inputs, outputs = scratch
    rotation_new = np.empty((3, 3))
    translation_new = np.empty(3)
    rotation_state = np.empty((3, 3))  # the pose the state's residuals come from
    translation_state = np.empty(3)
    rotation_next = np.empty((3, 3))  # the next trial pose
    translation_next = np.empty(3)
    moments = np.empty(16)
    x = np.empty(7)
    g = np.empty(7)
    extrapolated = np.empty(7)
    quaternion = np.zeros(4)
    quaternion[0] = 1.0
    for i in range(3):
        translation_state[i] = translation[i]
        for j in range(3):
            rotation_state[i, j] = rotation[i, j]
    for n in range(residuals.shape[0]):
        residuals_fit[n] = residuals[n]
    fit_sum = floored_sum  # Σ max(e, resolution) of the last fit over its rigid set
    state_sum = floored_sum
    trial = False  # the state is a trial pose (else it is the last fit)
    pairs = 0
    previous_change = 0.0
    iterations = 0
    rejected = 0  # trials rejected; after MAX_REJECTED the frame finishes with plain steps
    converged = floor_hit = deferred = False
    while iterations < max_iterations:
        # 1. the weight rule, from the state's residuals
        mean = state_sum / max(count, 1)
        new_count = _reweight(residuals, rigid, resolution, scale / mean, half_power, new_weights, new_rigid)
        changed = new_count < count
        if trial and changed:  # a trial must not change the rigid set: back to the last fit
            _restore(residuals, residuals_fit, rotation_state, translation_state, rotation, translation)
            state_sum = fit_sum
            trial = False
            pairs = 0
            rejected += 1
            continue
        # 2. the floor on the rigid set (size, collinearity of a changed set)
        if new_count < floor:
            floor_hit = converged = True
            break
        if changed and guarded and _collinear(target, new_rigid, witnesses) < 0:
            deferred = True
            break
        # 3. the weighted fit; while the set is unchanged, a trial pose from the history
        _moments(new_weights, source, target, moments)
        _solve(moments, rotation_new, translation_new)
        iterations += 1
        have_trial = False
        if not changed:
            _pose_parameters(rotation_state, translation_state, length, quaternion, x)
            _pose_parameters(rotation_new, translation_new, length, x, g)
            for i in range(4):
                quaternion[i] = g[i]
            pairs = _push_pair(inputs, outputs, pairs, x, g)
            have_trial = rejected < MAX_REJECTED and _anderson_step(inputs, outputs, pairs, extrapolated)
            if have_trial:
                _pose_from_parameters(extrapolated, length, rotation_next, translation_next)
        if have_trial:
            change, new_sum, trial_sum = _residuals_and_trial(
                source,
                target,
                usable,
                new_rigid,
                rotation_new,
                translation_new,
                rotation_next,
                translation_next,
                resolution,
                residuals,
                residuals_new,
                residuals_trial,
            )
        else:
            change, new_sum = _residuals(
                source,
                target,
                usable,
                new_rigid,
                rotation_new,
                translation_new,
                resolution,
                residuals,
                residuals_new,
            )
        # 4. the stopping rule (the plain loop's, on the step from the state)
        if change <= tol and not changed:
            _accept(
                rotation,
                translation,
                weights,
                rigid,
                residuals_fit,
                rotation_new,
                translation_new,
                new_weights,
                new_rigid,
                residuals_new,
            )
            converged = True
            break
        if trial and change >= previous_change:  # the trial did not help: back to the last fit
            _restore(residuals, residuals_fit, rotation_state, translation_state, rotation, translation)
            state_sum = fit_sum
            trial = False
            pairs = 0
            rejected += 1
            continue
        _accept(
            rotation,
            translation,
            weights,
            rigid,
            residuals_fit,
            rotation_new,
            translation_new,
            new_weights,
            new_rigid,
            residuals_new,
        )
        count = new_count
        fit_sum = new_sum
        if changed:
            pairs = 0
        if have_trial:
            for n in range(residuals.shape[0]):
                residuals[n] = residuals_trial[n]
            for i in range(3):
                translation_state[i] = translation_next[i]
                for j in range(3):
                    rotation_state[i, j] = rotation_next[i, j]
            state_sum = trial_sum
            trial = True
            previous_change = change
        else:
            _restore(residuals, residuals_fit, rotation_state, translation_state, rotation, translation)
            state_sum = fit_sum
            trial = False
    for n in range(residuals.shape[0]):
        residuals[n] = residuals_fit[n]
    return iterations, converged, floor_hit, deferred


@numba.njit(cache=True, nogil=True)
def _restore(residuals, residuals_fit, rotation_state, translation_state, rotation, translation):
    """Make the last fit the state: its residuals and pose."""
    for n in range(residuals.shape[0]):
        residuals[n] = residuals_fit[n]
    for i in range(3):
        translation_state[i] = translation[i]
        for j in range(3):
            rotation_state[i, j] = rotation[i, j]


@numba.njit(cache=True, nogil=True)
def _accept(
    rotation,
    translation,
    weights,
    rigid,
    residuals_fit,
    rotation_new,
    translation_new,
    new_weights,
    new_rigid,
    residuals_new,
):
    """Make the new weighted fit the last fit (copies into the first five arrays)."""
    for i in range(3):
        translation[i] = translation_new[i]
        for j in range(3):
            rotation[i, j] = rotation_new[i, j]
    for n in range(weights.shape[0]):
        weights[n] = new_weights[n]
        rigid[n] = new_rigid[n]
        residuals_fit[n] = residuals_new[n]


@numba.njit(cache=True, nogil=True)
def wcme_frames(
    frames,
    missing,
    target,
    witnesses,
    floor,
    guarded,
    power,
    resolution,
    tol,
    max_iterations,
    depth,
    rotation_out,
    translation_out,
    weights_out,
    rigid_out,
    residuals_out,
    iterations_out,
    converged_out,
    floor_hit_out,
    deferred_out,
):
    """Fit every frame of a chunk with WCME (``solver="kabsch"``) into the ``*_out`` arrays.

    Parameters
    ----------
    frames : (K, N, 3) float array, metres (missing points may hold anything)
    missing : (K, N) bool array
    target : (3, N) float array, the reference shifted by the centroid of its
        finite points, 0 where not finite, metres
    witnesses : (T, 3) int array, triangles of points proving a set holding
        one is not collinear (:func:`wcme._backend.witness_triangles`)
    floor : (K,) int array, the smallest rigid set per frame
    guarded : bool
        Whether a changed rigid set is checked for collinearity (False: the
        paper's unguarded loop, ``min_rigid=0`` of :func:`wcme.estimate`).
    power, resolution, tol : float (resolution and tol in metres)
    max_iterations : int
    depth : int
        0: the plain loop; k > 0: the loop accelerated by Anderson
        extrapolation over the last ``k`` steps (:func:`_anderson_loop`).
    rotation_out (K, 3, 3), translation_out (K, 3), weights_out (K, N),
    rigid_out (K, N) bool, residuals_out (K, N), iterations_out (K,),
    converged_out (K,) bool, floor_hit_out (K,) bool, deferred_out (K,) bool
        Written. A deferred frame (a changed rigid set near collinear, see
        :func:`_collinear`) must be fitted again by the numpy path. The
        caller adds the reference's shift to ``translation_out``; residuals
        are 0 at missing points.
    """
    n_frames, n_points = frames.shape[0], frames.shape[1]
    scale = ACOS_SQRT_HALF / math.pi  # x = e / norm = e · scale / ē
    half_power = power / 2.0
    source = np.empty((3, n_points))
    usable = np.empty(n_points, dtype=np.bool_)
    weights = np.empty(n_points)
    new_weights = np.empty(n_points)
    rigid = np.empty(n_points, dtype=np.bool_)
    new_rigid = np.empty(n_points, dtype=np.bool_)
    residuals = np.empty(n_points)
    new_residuals = np.empty(n_points)
    moments = np.empty(16)
    rotation = np.empty((3, 3))
    translation = np.empty(3)
    new_rotation = np.empty((3, 3))
    new_translation = np.empty(3)
    scratch = _anderson_scratch(n_points, depth)
    length = 0.0  # RMS distance of the (shifted) reference points: the unit of the pose parameters
    for n in range(n_points):
        length += target[0, n] ** 2 + target[1, n] ** 2 + target[2, n] ** 2
    length = math.sqrt(length / max(n_points, 1)) if length > 0.0 else 1.0
    for f in range(n_frames):
        # shift the frame by the centroid of its usable points
        count = 0
        shift = np.zeros(3)
        for n in range(n_points):
            usable[n] = not missing[f, n]
            if usable[n]:
                count += 1
                for i in range(3):
                    shift[i] += frames[f, n, i]
        for i in range(3):
            shift[i] /= count
        for n in range(n_points):
            for i in range(3):
                source[i, n] = frames[f, n, i] - shift[i] if usable[n] else 0.0
            weights[n] = 1.0 if usable[n] else 0.0
            rigid[n] = usable[n]
            residuals[n] = 0.0
        # iteration 0: every usable point is rigid with weight 1
        _moments(weights, source, target, moments)
        _solve(moments, rotation, translation)
        _, floored_sum = _residuals(
            source, target, usable, rigid, rotation, translation, resolution, residuals, residuals
        )
        iterations = 0
        converged = False
        floor_hit = False
        deferred = False
        if depth > 0:
            iterations, converged, floor_hit, deferred = _anderson_loop(
                source,
                target,
                witnesses,
                guarded,
                usable,
                floor[f],
                count,
                floored_sum,
                resolution,
                scale,
                half_power,
                tol,
                max_iterations,
                length,
                rotation,
                translation,
                weights,
                rigid,
                residuals,
                scratch,
            )
        else:
            for _ in range(max_iterations):
                # 1. the weight rule (as wcme._numpy_backend.reweight)
                mean = floored_sum / max(count, 1)
                new_count = _reweight(
                    residuals, rigid, resolution, scale / mean, half_power, new_weights, new_rigid
                )
                changed = new_count < count
                # 2. the floor on the rigid set (size, collinearity of a changed set)
                if new_count < floor[f]:
                    floor_hit = converged = True
                    break
                if changed and guarded and _collinear(target, new_rigid, witnesses) < 0:
                    deferred = True
                    break
                # 3. the weighted fit and the residuals
                _moments(new_weights, source, target, moments)
                _solve(moments, new_rotation, new_translation)
                change, floored_sum = _residuals(
                    source,
                    target,
                    usable,
                    new_rigid,
                    new_rotation,
                    new_translation,
                    resolution,
                    residuals,
                    new_residuals,
                )
                rotation, new_rotation = new_rotation, rotation
                translation, new_translation = new_translation, translation
                residuals, new_residuals = new_residuals, residuals
                weights, new_weights = new_weights, weights
                rigid, new_rigid = new_rigid, rigid
                count = new_count
                iterations += 1
                # 4. the stopping rule
                if change <= tol and not changed:
                    converged = True
                    break
        # back from shifted coordinates: t = t' - R b (the caller adds the reference shift)
        for i in range(3):
            for j in range(3):
                rotation_out[f, i, j] = rotation[i, j]
            translation_out[f, i] = translation[i] - (
                rotation[i, 0] * shift[0] + rotation[i, 1] * shift[1] + rotation[i, 2] * shift[2]
            )
        for n in range(n_points):
            weights_out[f, n] = weights[n]
            rigid_out[f, n] = rigid[n]
            residuals_out[f, n] = residuals[n]
        iterations_out[f] = iterations
        converged_out[f] = converged
        floor_hit_out[f] = floor_hit
        deferred_out[f] = deferred


#: Frames per call of the compiled kernel (its memory does not depend on it;
#: small batches keep the worker threads evenly loaded and the progress fine).
KERNEL_BATCH = 64


def run_kernel(problem, result, capacity, report, source):
    """Fit frames from ``source`` with the compiled kernel, a batch per call (it releases the GIL).

    Frames the kernel hands back (a changed rigid set whose collinearity it
    cannot decide exactly, see :func:`wcme._kernel._collinear`) are fitted
    again from the start by the numpy pool, which decides it with
    :func:`wcme.rigid.spread_ratio` (with the plain loop: the pool has no
    extrapolation, so such a frame's fits are the plain loop's even with
    ``anderson_depth > 0``).
    """
    batch = max(1, min(capacity, KERNEL_BATCH))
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
            out = Result(frames.size, problem.frames.shape[1])
        # (a copy of the batch only when the frames are not contiguous: one compiled version)
        wcme_frames(
            np.ascontiguousarray(problem.frames[frames if out is not result else part]),
            np.ascontiguousarray(problem.missing[frames]),
            problem.target_points,
            problem.witnesses,
            np.ascontiguousarray(problem.floor[frames]),
            problem.guarded,
            problem.power,
            problem.resolution,
            problem.tol,
            problem.max_iterations,
            problem.anderson_depth,
            out.rotation[part],
            out.translation[part],
            out.weights[part],
            out.rigid[part],
            out.residuals[part],
            out.iterations[part],
            out.converged[part],
            out.floor_hit[part],
            deferred[: frames.size],
        )
        out.translation[part] += problem.reference_shift
        if out is not result:
            out.scatter(result, frames)
        again = frames[deferred[: frames.size]]
        report(frames.size - again.size)
        if again.size:
            run_pool(problem, result, min(capacity, again.size), report, FrameList(again))
