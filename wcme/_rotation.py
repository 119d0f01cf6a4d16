"""The compiled rotation solve: the Kabsch rotation of a 3 x 3 cross-covariance.

:func:`kabsch_rotation` is Newton's polar iteration (:func:`polar_rotation`)
where it applies, else the SVD with the reflection fix (:func:`svd_rotation`,
as :func:`wcme.rigid.kabsch`). The weight loop's kernel (:mod:`wcme._kernel`)
and the frame screen's (:mod:`wcme._screen_kernel`) both solve with it.
Importing this module needs numba (an optional dependency); the functions
release the GIL (``nogil=True``) and are compiled on first use and cached on
disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: :func:`polar_rotation` hands a cross-covariance back to the SVD when its
#: determinant is below this times the cube of its Frobenius norm (nearly
#: rank-deficient: collinear or planar rigid sets, where the SVD's reflection
#: fix may be needed and the rotation is least well determined) or not positive.
POLAR_DETERMINANT_RATIO = 1e-6

#: Newton steps after which :func:`polar_rotation` gives up (the SVD decides).
POLAR_MAX_STEPS = 40


@numba.njit(cache=True, nogil=True)
def polar_rotation(cross, rotation):
    """The rotation of the weighted Kabsch fit from its cross-covariance by Newton's polar iteration.

    For ``H = cross = U S Vᵀ`` with ``det H > 0`` the Kabsch rotation
    ``V Uᵀ`` is the orthogonal polar factor of ``Hᵀ``. It is reached by the
    scaled Newton iteration ``X ← (γ X + X⁻ᵀ / γ) / 2`` from ``X = Hᵀ``
    (Frobenius scaling ``γ = (‖X⁻¹‖ / ‖X‖)^½`` while far, unscaled once the
    step is below 1e-2; the inverse from cofactors), which converges
    quadratically; it stops after the first step below 1e-11, whose result is
    then at round-off. About ten times faster than a LAPACK 3 x 3 SVD called
    from numba, and equal to it to a few units of round-off (tested).

    Returns False, leaving ``rotation`` untouched, when ``det H`` is not above
    :data:`POLAR_DETERMINANT_RATIO` ``‖H‖³`` or the iteration does not settle
    in :data:`POLAR_MAX_STEPS` steps: then :func:`kabsch_rotation` takes the SVD.
    """
    x00, x01, x02 = cross[0, 0], cross[1, 0], cross[2, 0]  # X = Hᵀ
    x10, x11, x12 = cross[0, 1], cross[1, 1], cross[2, 1]
    x20, x21, x22 = cross[0, 2], cross[1, 2], cross[2, 2]
    norm = math.sqrt(
        x00 * x00
        + x01 * x01
        + x02 * x02
        + x10 * x10
        + x11 * x11
        + x12 * x12
        + x20 * x20
        + x21 * x21
        + x22 * x22
    )
    det = x00 * (x11 * x22 - x12 * x21) + x01 * (x12 * x20 - x10 * x22) + x02 * (x10 * x21 - x11 * x20)
    if not (norm > 0.0 and det > POLAR_DETERMINANT_RATIO * norm * norm * norm):
        return False
    scaled = True
    for _ in range(POLAR_MAX_STEPS):
        # cofactors: X⁻ᵀ = C / det X
        c00, c01, c02 = x11 * x22 - x12 * x21, x12 * x20 - x10 * x22, x10 * x21 - x11 * x20
        c10, c11, c12 = x02 * x21 - x01 * x22, x00 * x22 - x02 * x20, x01 * x20 - x00 * x21
        c20, c21, c22 = x01 * x12 - x02 * x11, x02 * x10 - x00 * x12, x00 * x11 - x01 * x10
        det = x00 * c00 + x01 * c01 + x02 * c02
        if not det > 0.0:
            return False
        gamma = 1.0
        if scaled:
            size = x00 * x00 + x01 * x01 + x02 * x02 + x10 * x10 + x11 * x11 + x12 * x12
            size += x20 * x20 + x21 * x21 + x22 * x22
            inverse = c00 * c00 + c01 * c01 + c02 * c02 + c10 * c10 + c11 * c11 + c12 * c12
            inverse = (inverse + c20 * c20 + c21 * c21 + c22 * c22) / (det * det)
            gamma = math.sqrt(math.sqrt(inverse / size))
        p, q = 0.5 * gamma, 0.5 / (gamma * det)
        y00, y01, y02 = p * x00 + q * c00, p * x01 + q * c01, p * x02 + q * c02
        y10, y11, y12 = p * x10 + q * c10, p * x11 + q * c11, p * x12 + q * c12
        y20, y21, y22 = p * x20 + q * c20, p * x21 + q * c21, p * x22 + q * c22
        step = (y00 - x00) ** 2 + (y01 - x01) ** 2 + (y02 - x02) ** 2
        step += (y10 - x10) ** 2 + (y11 - x11) ** 2 + (y12 - x12) ** 2
        step += (y20 - x20) ** 2 + (y21 - x21) ** 2 + (y22 - x22) ** 2
        x00, x01, x02, x10, x11, x12, x20, x21, x22 = y00, y01, y02, y10, y11, y12, y20, y21, y22
        if step < 1e-4:
            scaled = False
        if step < 1e-22:
            rotation[0, 0], rotation[0, 1], rotation[0, 2] = x00, x01, x02
            rotation[1, 0], rotation[1, 1], rotation[1, 2] = x10, x11, x12
            rotation[2, 0], rotation[2, 1], rotation[2, 2] = x20, x21, x22
            return True
    return False


@numba.njit(cache=True, nogil=True)
def kabsch_rotation(cross, rotation):
    """The Kabsch rotation of the cross-covariance ``cross`` (3, 3) into ``rotation``.

    :func:`polar_rotation` where it applies, else :func:`svd_rotation`; the
    weight loop's solve (:func:`wcme._kernel._solve`) and the frame screen's
    all-points fit (:mod:`wcme._screen_kernel`) both use it.
    """
    if not polar_rotation(cross, rotation):
        svd_rotation(cross, rotation)


@numba.njit(cache=True, nogil=True)
def svd_rotation(cross, rotation):
    """The Kabsch rotation from the SVD of the cross-covariance, with the reflection fix."""
    u, _, vt = np.linalg.svd(cross)
    # R = V diag(1, 1, d) Uᵀ, d = sign det(V Uᵀ) (no reflections)
    for i in range(3):
        for j in range(3):
            rotation[i, j] = vt[0, i] * u[j, 0] + vt[1, i] * u[j, 1] + vt[2, i] * u[j, 2]
    det = (
        rotation[0, 0] * (rotation[1, 1] * rotation[2, 2] - rotation[1, 2] * rotation[2, 1])
        - rotation[0, 1] * (rotation[1, 0] * rotation[2, 2] - rotation[1, 2] * rotation[2, 0])
        + rotation[0, 2] * (rotation[1, 0] * rotation[2, 1] - rotation[1, 1] * rotation[2, 0])
    )
    if det < 0.0:
        for i in range(3):
            for j in range(3):
                rotation[i, j] -= 2.0 * vt[2, i] * u[j, 2]
