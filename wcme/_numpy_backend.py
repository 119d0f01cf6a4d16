"""The numpy backend of :func:`wcme.estimate`: a vectorised pool of frames.

Frames are fitted in a pool of up to ``chunk_size`` slots; a
slot whose frame has stopped is parked (its result written out, its weights
frozen) and refilled with the next frame. Every quantity of a frame is
computed from that frame's row alone (row-wise reductions, one small matrix
product per frame), so the result does not depend on which slot or chunk a
frame is in.

Coordinates are shifted for accuracy: the reference by the centroid of its
points, each frame by the centroid of its usable points. A fit in shifted
coordinates has the same rotation, and the translation is shifted back.
The weighted moments of a frame come from one product of (4, N) by (N, 4):
  [x; 1] · diag(w) · [y, 1]  =  [[Σ w x yᵀ, Σ w x], [Σ w yᵀ, Σ w]],
and the residuals from one product [R | t] · [x; 1].

:func:`run_pool` fits frames handed out by a :class:`wcme._backend.FrameSource`
(or a :class:`wcme._backend.FrameList`) into a :class:`wcme._backend.Result`;
:class:`wcme._backend.Problem` holds what every frame shares (the contract of
both backends, :mod:`wcme._backend`). :func:`reweight` is the weight rule as
both this backend and :mod:`wcme.reference` compute it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ._backend import ACOS_SQRT_HALF


def reweight(residuals, rigid, count, power, resolution, floored, weights, new_rigid):
    """The WCME weight rule into the given (F, N) buffers, as :func:`wcme.estimate` uses it.

    The rule of :func:`wcme.wcme_weights`, written for speed: ``residuals`` must be
    finite, and ``cos²(π x)`` is computed as ``1 / (1 + tan²(π x))`` (numpy's
    tan is vectorised, its cos is not), ``cos^p`` as its ``p/2``-th power.
    The weights agree with :func:`wcme_weights` to a few units in the last
    place and the rigid sets exactly (up to ties at that level).
    :mod:`wcme.reference` uses this function too.
    """
    np.maximum(residuals, resolution, out=floored)
    # mean residual over the rigid points, ē; norm = ē / acos(√0.5) · π
    mean = np.einsum("fn,fn->f", floored, rigid) / np.maximum(count, 1)
    norm = mean / ACOS_SQRT_HALF * np.pi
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


def fit_moments(problem, points, weighted, initial_rotation):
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
        rotation = kabsch_rotation(cross)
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
            rhs = np.stack(
                [
                    turned[:, 1, 2] - turned[:, 2, 1],
                    turned[:, 2, 0] - turned[:, 0, 2],
                    turned[:, 0, 1] - turned[:, 1, 0],
                ],
                axis=1,
            )
            normal = trace[:, None, None] * eye - rotation @ scatter @ rotation.transpose(0, 2, 1)
            delta = np.linalg.solve(normal, rhs[..., None])[..., 0]
            rotation = Rotation.from_rotvec(delta).as_matrix() @ rotation
    translation = target_centre - (rotation @ source_centre[..., None])[..., 0]
    return rotation, translation


def kabsch_rotation(cross):
    """The proper rotation R maximising tr(R H) for each cross-covariance H, (S, 3, 3).

    With H = U Σ Vᵀ (batched SVD) the answer is R = V D Uᵀ, D = diag(1, 1, d),
    d = sign det(V Uᵀ) on the smallest singular value (no reflections).
    """
    u, _, vt = np.linalg.svd(cross)
    v = vt.transpose(0, 2, 1)
    ut = u.transpose(0, 2, 1)
    v[:, :, 2] *= np.where(np.linalg.det(v @ ut) < 0, -1.0, 1.0)[:, None]
    return v @ ut


def fit_residuals(points, usable, rotation, translation, mapped, out):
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


class Pool:
    """The frames being fitted, one per slot; every array has the slots as first axis."""

    #: Per-slot state: arrays moved together when the pool shrinks.
    STATE = (
        "frame",
        "live",
        "points",
        "source_shift",
        "usable",
        "rigid",
        "count",
        "weighted",
        "residuals",
        "rotation",
        "translation",
        "iterations",
        "floor",
    )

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
        # A slot never loaded repeats a harmless fit (weights 1 on zero points: H = 0, no NaN);
        # with weights 0 its centroids would be 0 / 0, and LAPACK may refuse a NaN matrix.
        self.weighted[:, 3] = 1.0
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
        rotation, translation = fit_moments(problem, points, weighted, initial)
        residuals = fit_residuals(
            points,
            usable,
            rotation,
            translation,
            np.empty((len(slots), 3, usable.shape[1])),
            np.empty(usable.shape),
        )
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
        result.translation[frames] = (
            self.translation[slots]
            + problem.reference_shift
            - (rotation @ self.source_shift[slots][..., None])[..., 0]
        )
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
        weights, rigid = reweight(
            self.residuals,
            self.rigid,
            self.count,
            problem.power,
            problem.resolution,
            self.floored,
            weighted[:, 3],
            self.new_rigid,
        )
        count = rigid.sum(axis=1)
        changed = count < self.count
        too_few = count < self.floor
        stop = too_few
        check = np.flatnonzero(changed & ~too_few & self.live & problem.guarded)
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
        rotation, translation = fit_moments(problem, self.points, weighted, self.rotation)
        residuals = fit_residuals(
            self.points, self.usable, rotation, translation, self.mapped, self.new_residuals
        )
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


def run_pool(problem, result, capacity, report, source):
    """Fit frames from ``source``: keep the pool full while frames are left, then let it drain."""
    with np.errstate(divide="ignore", invalid="ignore"):
        pool = Pool(problem, capacity)
        while True:
            parked = np.flatnonzero(~pool.live)
            if parked.size >= max(1, pool.capacity // 16):
                # in batches of at most a quarter of the pool, which bounds the temporaries
                for start in range(0, parked.size, max(16, pool.capacity // 4)):
                    batch = parked[start : start + max(16, pool.capacity // 4)]
                    frames = source.take(batch.size)
                    if frames.size:
                        pool.load(batch[: frames.size], frames)
                parked = np.flatnonzero(~pool.live)
            if parked.size == pool.capacity:
                return
            if source.exhausted and parked.size > pool.capacity // 4:
                pool.shrink()
            report(pool.step(result))
