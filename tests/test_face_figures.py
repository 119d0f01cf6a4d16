"""The talking-face figure panels' one computation: a frame's reconstruction error per number of shapes."""

from __future__ import annotations

import numpy as np
import pytest

from wcme import deformation
from wcme.studies import face_figures


def test_shown_frame_errors_fall_to_zero_with_every_shape(rng):
    measured = rng.normal(scale=1e-3, size=(6, 5, 3))
    basis = deformation.basis_shapes(measured)
    errors = face_figures.shown_frame_errors_mm(basis, measured, 2, ks=(0, 1, 6))
    assert errors[0] == pytest.approx(np.linalg.norm(measured[2], axis=1).mean() * 1e3)
    assert errors[0] > errors[1] > errors[6]
    assert errors[6] == pytest.approx(0.0, abs=1e-9)
