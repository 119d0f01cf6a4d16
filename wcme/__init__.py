"""WCME reproduction workbook: Rurainsky's Weight Compensated Motion Estimation.

The package does the computing; the notebooks in ``notebooks/`` call it.
Importing it prints nothing and changes no global state.
"""
from .estimator import ConvergenceWarning, estimate, wcme_weights
from .motion import MotionEstimate

__all__ = ["ConvergenceWarning", "MotionEstimate", "estimate", "wcme_weights"]
__version__ = "0.1.0"
