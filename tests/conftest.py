"""Shared fixtures: small, fast, deterministic test problems; the notebooks' order and data skips."""

from __future__ import annotations

import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from tqdm import tqdm

# Progress bars in the tests share a lock within this process only. tqdm's default lock also
# holds a semaphore shared with every process forked from this one (a mutation run forks one per
# mutant): a process killed while writing a bar would leave it taken, and every later bar in
# every fork would wait for it forever.
tqdm.set_lock(threading.RLock())


def random_rigid(rng, n_frames, max_degrees=10.0, max_translation=0.01):
    """Random rotations within ``max_degrees`` of identity and translations within a box."""
    axes = rng.normal(size=(n_frames, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.radians(rng.uniform(-max_degrees, max_degrees, n_frames))
    rotation = Rotation.from_rotvec(axes * angles[:, None]).as_matrix()
    translation = rng.uniform(-max_translation, max_translation, (n_frames, 3))
    return rotation, translation


def move(reference, rotation, translation):
    """Frames = reference moved by each (rotation, translation): (F, N, 3)."""
    return np.einsum("fij,nj->fni", rotation, reference) + translation[:, None, :]


def deforming_sequence(seed, n_frames=40, n_points=30, n_deforming=12):
    """Rigid points with noise (1 mm), the first ``n_deforming`` moved by one slow wave (about
    1 cm): the reference and the frames of a small sequence for the whole-sequence methods."""
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    rotation, translation = random_rigid(rng, n_frames)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-3, size=(n_frames, n_points, 3))
    wave = np.sin(np.arange(n_frames) / 3.0)[:, None, None] * 0.01 * rng.normal(size=(1, n_deforming, 3))
    frames[:, :n_deforming] += wave
    return reference, frames


#: Components looked for in the tests that compare with a full SVD: with F <= max_components + 8
#: the range finder's sketch spans every frame, so its components are the SVD's to round-off.
EXACT = 32


def energy_by_the_rule(residuals, missing, fields, components, rigid=None):
    """Each point's F ratio as the module notes state it, with a full SVD: the residual minus the
    point's mean over its frames; components from the residual matrix without its rigid fields;
    energy inside the first ``components`` (minus the pose error fitted to ``rigid``) over 3k,
    over the energy outside them over 3 (F_n - 1 - k)."""
    present = ~missing
    counts = present.sum(axis=0)
    mean = np.where(present[..., None], residuals, 0.0).sum(axis=0) / np.maximum(counts, 1)[:, None]
    values = np.where(present[..., None], residuals - mean, 0.0)
    matrix = values.reshape(len(values), -1)
    u, _, _ = np.linalg.svd(matrix - (matrix @ fields) @ fields.T, full_matrices=False)
    inside = (u[:, :components].T @ matrix).T  # (3N, k)
    outside = (values**2).sum(axis=(0, 2)) - (inside**2).reshape(-1, 3 * components).sum(axis=1)
    if rigid is not None:
        rows = np.repeat(rigid, 3)
        pose, *_ = np.linalg.lstsq(fields[rows], inside[rows], rcond=None)
        inside = inside - fields @ pose
    energy = (inside**2).reshape(-1, 3 * components).sum(axis=1)
    return (energy / (3 * components)) / (outside / (3 * (counts - 1 - components)))


def rotation_error_degrees(estimated_compensation, applied_rotation):
    """Angle of R_est @ R_applied, which is the identity for a perfect estimate."""
    product = np.einsum("fij,fjk->fik", estimated_compensation, applied_rotation)
    return np.degrees(Rotation.from_matrix(product).magnitude())


def load_tasks():
    """``tasks.py`` (the workbook's jobs) as a fresh module, for the tests of its jobs."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "wcme_tasks", Path(__file__).resolve().parents[1] / "tasks.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def cross_covariance(rng, singular, proper=True, scale=1.0):
    """H = U S Vᵀ with the given singular values, random U, V (det H > 0 when ``proper``)."""
    u, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    v, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(u) * np.linalg.det(v) < 0:
        v[:, 0] *= -1
    if not proper:
        v[:, 2] *= -1
    return scale * (u * np.asarray(singular)) @ v.T


@pytest.fixture
def rng():
    return np.random.default_rng(20260101)


@pytest.fixture
def small_capture(rng):
    """12 markers moving rigidly over 10 frames at 50 Hz (three deform a little from frame 5 on), as
    a :class:`wcme.Capture`: a capture small enough for the command's and stabilize's rule tests."""
    import wcme

    reference = rng.uniform(-0.08, 0.08, (12, 3))
    rotation, translation = random_rigid(rng, 10, max_degrees=5)
    rotation[0], translation[0] = np.eye(3), 0.0
    frames = move(reference, rotation, translation)
    frames[5:, :3] += 0.004
    frames += rng.normal(scale=1e-5, size=frames.shape)
    return wcme.Capture(points=frames, marker_names=[f"m{i}" for i in range(12)], frame_rate=50.0)


def paper_like_case(rng, n_frames=120, deformation=0.02, noise=0.001):
    """The paper's 651-vertex test model (face-sized) with a *separable* deformation.

    Rest periods alternate with periods of full deformation (no ramps), and
    every flexible vertex then moves by at least half the amplitude (10 mm),
    well above the noise, so rigid and non-rigid points can be told apart.
    Where they cannot, WCME does not separate them: see
    ``test_moderate_deformation_is_not_separated`` and
    ``test_smooth_falloff_case``.

    Returns reference (N, 3), frames (F, N, 3), applied rotation (F, 3, 3),
    translation (F, 3), and the truly rigid mask (N,).
    """
    from wcme.synthetic import make_model

    mesh, flexible = make_model()
    reference = np.asarray(mesh.vertices)
    x, y = reference[:, 0], reference[:, 1]
    bump = 0.5 + 0.5 * np.exp(-((x / 0.06) ** 2 + ((y + 0.08) / 0.05) ** 2))
    amplitude = deformation * ((np.arange(n_frames) // 20) % 2 == 1)
    offsets = amplitude[:, None, None] * (bump * flexible)[None, :, None] * np.array([0.2, -0.6, 1.0])
    rotation, translation = random_rigid(rng, n_frames)
    frames = move(reference, rotation, translation)
    frames += np.einsum("fij,fnj->fni", rotation, offsets)
    frames += rng.normal(scale=noise, size=frames.shape)
    return reference, frames, rotation, translation, ~flexible


def is_mutation_wrapper(frame) -> bool:
    """A frame of the wrapper a mutation tool (mutmut) puts around each function it mutates."""
    return "mutmut" in Path(frame.f_code.co_filename).parts


class WarningSpy:
    """Stands in for ``warnings.warn`` so that a warning points where it would without a mutation
    tool's wrappers: its ``stacklevel`` counts frames up from the caller, not counting wrapper
    frames, and the warning is then issued by Python's own ``warnings.warn`` (so filters apply).
    The warnings issued while it is in place are recorded in ``caught``."""

    def __init__(self, warn, caught):
        self.warn, self.caught = warn, caught

    def __call__(self, message, category=UserWarning, stacklevel=1, **options):
        frame, level = sys._getframe(1), 1  # level 1: the caller of warnings.warn
        for _ in range(stacklevel - 1):
            frame, level = frame.f_back, level + 1
            while frame is not None and is_mutation_wrapper(frame):
                frame, level = frame.f_back, level + 1
        self.warn(message, category, stacklevel=level + 1, **options)  # + 1: this frame

    def of(self, category):
        """The (message, file, line) of each warning of ``category``."""
        return [
            (str(w.message), w.filename, w.lineno) for w in self.caught if issubclass(w.category, category)
        ]

    def where(self, category):
        """The (file, line) of the one warning of ``category``."""
        found = self.of(category)
        assert len(found) == 1, found
        return found[0][1:]

    def message(self, category):
        """The text of the one warning of ``category``."""
        found = self.of(category)
        assert len(found) == 1, found
        return found[0][0]


@pytest.fixture
def warning_spy(monkeypatch):
    """A :class:`WarningSpy` in place of ``warnings.warn`` for the test, recording every warning."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spy = WarningSpy(warnings.warn, caught)
        monkeypatch.setattr(warnings, "warn", spy)
        yield spy
        monkeypatch.undo()


def pytest_collection_modifyitems(config, items):
    """nbval: run the ledger's notebook last, and skip notebooks whose real data is missing.

    The claims ledger reads what the other notebooks recorded, so its cells
    move after every other item (:data:`wcme.workbook.RUN_LAST`). The cells of
    a notebook whose metadata ``wcme.requires_data`` names a dataset that is
    not available here are skipped with the one-line reason of
    :func:`wcme.workbook.missing_data` (how to get the data).
    """
    from wcme.workbook import RUN_LAST, missing_data

    reasons = {}
    for item in items:
        path = getattr(item, "path", None)
        if path is None or path.suffix != ".ipynb":
            continue
        if path not in reasons:
            reasons[path] = missing_data(path)
        if reasons[path]:
            item.add_marker(pytest.mark.skip(reason=f"{path.name}: {reasons[path]}"))
    items.sort(
        key=lambda item: (
            getattr(item, "path", None) is not None
            and item.path.suffix == ".ipynb"
            and item.path.stem in RUN_LAST
        )
    )
