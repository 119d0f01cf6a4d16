"""What an estimate records of every frame: the names of its per-frame arrays and the frame statuses.

A low module with no wcme imports: the result type (:mod:`wcme.motion`), the
frame screen (:mod:`wcme.screen`) and the backend contract
(:mod:`wcme._backend`) all take these names from here.
"""

from __future__ import annotations

#: The frame was fitted and its stopping rule met.
STATUS_OK = "ok"
#: Fitted; WCME kept the last rigid set because fewer than ``min_rigid`` points would stay.
STATUS_FLOOR_HIT = "floor hit"
#: Fitted, but the weights had not settled at ``max_iterations``: the pose is the last iterate.
STATUS_NOT_CONVERGED = "not converged"
#: Fitted after samples far from where the rest of the frame puts them were dropped as missing.
STATUS_WILD = "wild samples dropped"
#: No pose: fewer than 3 usable points (finite in the frame and the reference).
STATUS_TOO_FEW = "too few points"
#: No pose: the usable points are collinear or coincide (e.g. a frame of zeros).
STATUS_DEGENERATE = "degenerate"
#: No pose: the frame's distances between points are not those of the reference
#: (more than :data:`wcme.options.SCALE_TOLERANCE` times larger or smaller), e.g. mixed units.
STATUS_SCALE = "scale mismatch"

#: Every status, best first.
STATUSES = (
    STATUS_OK,
    STATUS_FLOOR_HIT,
    STATUS_WILD,
    STATUS_NOT_CONVERGED,
    STATUS_TOO_FEW,
    STATUS_DEGENERATE,
    STATUS_SCALE,
)
#: Statuses of frames that got no pose (NaN rotation and translation).
FAILED_STATUSES = (STATUS_TOO_FEW, STATUS_DEGENERATE, STATUS_SCALE)
#: Statuses that need attention (``wcme stabilize --on-bad-frame fail`` stops on them).
BAD_STATUSES = (STATUS_WILD, STATUS_NOT_CONVERGED) + FAILED_STATUSES

#: Width of the string type that holds any status.
STATUS_WIDTH = max(len(name) for name in STATUSES)

#: The per-frame arrays every estimator fills (first axis: frames).
FIT_FIELDS = (
    "rotation",
    "translation",
    "weights",
    "rigid",
    "residuals",
    "iterations",
    "converged",
    "floor_hit",
)
#: Every per-frame array of a :class:`wcme.motion.MotionEstimate`.
PER_FRAME_FIELDS = (*FIT_FIELDS, "missing", "status")
