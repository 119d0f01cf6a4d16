"""WCME reproduction workbook: Rurainsky's Weight Compensated Motion Estimation.

The package does the computing; the notebooks in ``notebooks/`` call it.
Importing it prints nothing and changes no global state.
"""

from .capture import Capture, CaptureError, read_capture
from .estimator import DEFAULT_MAX_ITERATIONS, DEFAULT_TOL, ConvergenceWarning, estimate, wcme_weights
from .motion import STATUSES, BadFrameWarning, MotionEstimate
from .sequence import estimate_sequence

__all__ = ["ConvergenceWarning", "MotionEstimate", "estimate", "wcme_weights"]
__all__ += ["BadFrameWarning", "DEFAULT_MAX_ITERATIONS", "DEFAULT_TOL", "STATUSES"]
__all__ += ["Capture", "CaptureError", "read_capture", "estimate_sequence"]
__version__ = "0.1.0"
