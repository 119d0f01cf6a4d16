"""WCME reproduction workbook: Rurainsky's Weight Compensated Motion Estimation.

The package does the computing; the notebooks in ``notebooks/`` call it.
Importing it prints nothing and changes no global state.
"""

from .capture import Capture, CaptureError, read_capture
from .estimator import ConvergenceWarning, estimate, wcme_weights
from .motion import STATUSES, BadFrameWarning, MotionEstimate
from .options import DEFAULT_MAX_ITERATIONS, DEFAULT_POWER, DEFAULT_TOL, WeightOptions, check_options
from .sequence import estimate_sequence

__all__ = ["ConvergenceWarning", "MotionEstimate", "estimate", "wcme_weights"]
__all__ += ["BadFrameWarning", "DEFAULT_MAX_ITERATIONS", "DEFAULT_POWER", "DEFAULT_TOL", "STATUSES"]
__all__ += ["WeightOptions", "check_options"]
__all__ += ["Capture", "CaptureError", "read_capture", "estimate_sequence"]
__version__ = "0.1.0"
