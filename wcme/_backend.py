"""The contract between :func:`wcme.estimate` and its two backends, and what they share.

:class:`Problem` holds what every frame of one call shares (the shifted
reference, the options of the weight loop, the witness triangles of
:func:`witness_triangles`); :class:`Result` is the per-frame arrays a backend
fills (:data:`wcme.status.FIT_FIELDS`); :class:`FrameSource` (thread-safe) and
:class:`FrameList` (one worker) hand out the frames to fit. A backend is a
function ``run(problem, result, capacity, report, source)``: the numpy pool
(:func:`wcme._numpy_backend.run_pool`) and the compiled kernel
(:func:`wcme._kernel.run_kernel`).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from . import rigid as _rigid
from .status import FIT_FIELDS

#: acos(√0.5) = π/4: the norm rule puts weight 0.5 at the mean residual for cos².
ACOS_SQRT_HALF = float(np.arccos(np.sqrt(0.5)))


@dataclass
class Problem:
    """What every frame of one call of :func:`wcme.estimate` shares: the inputs and the loop's options."""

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
    anderson_depth: int = 0  # 0: the plain loop; k > 0: Anderson extrapolation over k steps
    guarded: bool = True  # False: a changed rigid set is not checked for collinearity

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
            [
                finite.astype(float),
                shifted,
                (shifted[:, :, None] * shifted[:, None, :])[:, upper[0], upper[1]],
            ]
        )
        # a few points per frame whose residual change is a lower bound of the largest one
        n_points = len(shifted)
        self.sample_points = np.unique(np.linspace(0, n_points - 1, min(n_points, 32)).astype(int))
        self.witnesses = np.ascontiguousarray(witness_triangles(shifted, finite), dtype=np.int64)

    def collinear(self, rigid):
        """Whether each (k, N) rigid set is collinear, exactly as :func:`wcme.rigid.spread_ratio` decides.

        A set holding a witness triangle is not (see :func:`witness_triangles`);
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
            result[doubtful] = _rigid.spread_ratio(self.reference, rigid[doubtful]) < _rigid.DEGENERACY_RATIO
        return result


def witness_triangles(points, finite, n_cells: int = 4):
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
    total = (centred**2).sum()
    axes = np.linalg.svd(centred, full_matrices=False)[2][:2]
    coordinates = centred @ axes.T  # (n, 2): position along the two main axes
    edges = [np.quantile(coordinates[:, k], np.linspace(0, 1, n_cells + 1)[1:-1]) for k in (0, 1)]
    cell = np.searchsorted(edges[0], coordinates[:, 0]) * n_cells + np.searchsorted(
        edges[1], coordinates[:, 1]
    )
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
        c = np.argmax((offset**2).sum(axis=1))
        triangle = p[[a, b, c]]
        centred = triangle - triangle.mean(axis=0)
        second = np.linalg.eigvalsh(centred.T @ centred)[1]
        if len({a, b, c}) == 3 and second > 1e-8 * total:
            triangles.append(members[[a, b, c]])
    return np.array(triangles, dtype=int).reshape(-1, 3)


class Result:
    """The per-frame arrays a backend fills, (F, ...) each (:data:`wcme.status.FIT_FIELDS`)."""

    def __init__(self, n_frames, n_points):
        self.rotation = np.zeros((n_frames, 3, 3))
        self.translation = np.zeros((n_frames, 3))
        self.weights = np.zeros((n_frames, n_points))
        self.rigid = np.zeros((n_frames, n_points), dtype=bool)
        self.residuals = np.zeros((n_frames, n_points))
        self.iterations = np.zeros(n_frames, dtype=int)
        self.converged = np.zeros(n_frames, dtype=bool)
        self.floor_hit = np.zeros(n_frames, dtype=bool)

    FIELDS = FIT_FIELDS

    def scatter(self, result, frames):
        """Copy this result's rows into ``result`` at the given frame indices."""
        for name in self.FIELDS:
            getattr(result, name)[frames] = getattr(self, name)


class FrameSource:
    """Hands out the next of the given frame indices to the pools (thread-safe)."""

    def __init__(self, frames):
        self.frames = np.asarray(frames, dtype=np.int64)
        self.next = 0
        self.lock = threading.Lock()

    def take(self, count):
        with self.lock:
            start = self.next
            self.next = min(start + count, self.frames.size)
            return self.frames[start : self.next]

    @property
    def exhausted(self):
        return self.next >= self.frames.size


class FrameList:
    """Hands out the given frame indices (one worker only), as :class:`FrameSource` does."""

    def __init__(self, frames):
        self.frames = np.asarray(frames)
        self.next = 0

    def take(self, count):
        start = self.next
        self.next = min(start + count, self.frames.size)
        return self.frames[start : self.next]

    @property
    def exhausted(self):
        return self.next >= self.frames.size
