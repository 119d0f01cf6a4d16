"""The options of the WCME weight loop: their defaults, their limits and one frozen object that holds them.

Every estimator built on the weight loop (:func:`wcme.estimate`, the
frame-by-frame :func:`wcme.reference.estimate`, :func:`wcme.estimate_sequence`,
:func:`wcme.stepwise.frame_history`) takes its defaults from here, checks its
options with :func:`check_options` and passes on the :class:`WeightOptions`
it returns (:func:`wcme.estimator.estimate_with`), so an option such as
``power`` can be followed by name from a call down to the loop: ``power`` →
:attr:`WeightOptions.power` → ``Problem.power`` (:mod:`wcme._backend`) →
the weight rule of the numpy pool (:func:`wcme._numpy_backend.reweight`) or
the compiled kernel's argument (:func:`wcme._kernel.run_kernel`).

The only wcme import is :data:`wcme.rigid.SOLVERS` (a module with no wcme
imports of its own), so this module sits at the bottom of the package.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from .rigid import SOLVERS

#: Default exponent ``p`` of the weight function ``cos^p(π x)``: the paper's choice
#: (section 2.1; it compares 1, 4 and 8 in Fig. 2).
DEFAULT_POWER = 2.0

#: Largest weight exponent accepted: ``cos^p`` of points near twice the mean
#: residual underflows to 0 for much larger ``p``, leaving no weight to fit on.
MAX_POWER = 64.0

#: Default stopping tolerance, relative to the size of the reference
#: (:func:`wcme.screen.reference_size`, the RMS distance of its points to their
#: centroid): on a face of about 0.1 m a residual change of 1e-9 m.
DEFAULT_TOL = 1e-8

#: Cap on re-weighting iterations per frame, used by :func:`wcme.estimate`, the command
#: line and :mod:`wcme.headpose`. The AnimFace clips need up to about 1,000 (the
#: eyebrows clip 988 at a tolerance of 1e-9 m); a cap of 100 left up to 10 % of
#: their frames unsettled.
DEFAULT_MAX_ITERATIONS = 2000

#: Largest ``max_iterations`` accepted (a frame needing more has not converged).
MAX_ITERATIONS_LIMIT = 10_000_000

#: Default floor on the rigid set: a tenth of each frame's usable points (at least 3).
DEFAULT_MIN_RIGID = 0.1

#: Default rigid solve of each weighted fit (one of :data:`wcme.rigid.SOLVERS`).
DEFAULT_SOLVER = "kabsch"

#: Gauss-Newton passes of the linearised solver per weighted fit (the paper's 2).
DEFAULT_GAUSS_NEWTON_ITERATIONS = 2

#: How much larger or smaller a frame's point distances may be than the reference's
#: (median ratio over point pairs) before the frame is a "scale mismatch". A rigid
#: motion keeps every distance, and facial deformation changes them by a few per cent.
SCALE_TOLERANCE = 2.0

#: Default of ``wild_factor``: a sample whose median change of distance to the
#: other points exceeds this many reference sizes (RMS distance of the reference
#: points to their centroid) is dropped as a wild sample before the first fit.
WILD_FACTOR = 1.0

#: Ways of running the weight loop (see ``acceleration`` of :func:`wcme.estimate`).
ACCELERATIONS = ("anderson", "none")

#: Default way of running the weight loop: the plain loop, the paper's. Not Anderson
#: extrapolation, although it needs fewer fits: on the AnimFace clips the accelerated loop
#: ends on other rigid sets in some frames (see ``acceleration`` of :func:`wcme.estimate`).
DEFAULT_ACCELERATION = "none"

#: Steps of history of the Anderson extrapolation (see ``anderson_depth`` of :func:`wcme.estimate`):
#: on the synthetic test (400 frames, default ``tol``) depths 1, 2, 3 and 5 gave 13.9, 13.0,
#: 12.4 and 12.5 weighted fits per frame (the plain loop 22.4); 3 is the smallest near the best
#: (at ``tol=1e-10`` depth 4 needs 4 % fewer fits than 3; at the default 1 % more).
DEFAULT_ANDERSON_DEPTH = 3

#: Largest ``anderson_depth`` accepted (the pose has 6 degrees of freedom).
MAX_ANDERSON_DEPTH = 8

#: How the weight loop can run (see ``backend`` of :func:`wcme.estimate`).
BACKENDS = ("auto", "numba", "numpy")

#: Default backend: numba when it imports and the solver is ``"kabsch"``, else numpy.
DEFAULT_BACKEND = "auto"

#: Options of :func:`wcme.estimate` that make it the paper's loop as printed: no floor on the rigid
#: set (``min_rigid=0``) and no screen of wild samples or scale (the paper has neither).
NO_FLOOR = {"min_rigid": 0, "wild_factor": np.inf, "scale_tolerance": np.inf}


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _is_count(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def check_count_or_fraction(value, name: str, *, zero: bool = False) -> None:
    """Reject a count-or-fraction option that is neither a positive count nor a fraction in (0, 1).

    ``zero=True`` also accepts the count 0 (``min_rigid=0``: no floor).
    """
    if _is_count(value):
        if value < 1 and not (zero and value == 0):
            raise ValueError(f"{name}={value!r} must be a positive count or a fraction in (0, 1)")
    elif not (_is_number(value) and 0.0 < float(value) < 1.0):
        raise ValueError(f"{name}={value!r} must be a count (int >= 3) or a fraction in (0, 1)")


@dataclass(frozen=True)
class WeightOptions(Mapping):
    """The options of one run of the WCME weight loop, checked (see :func:`check_options`).

    Frozen: a run's options cannot change after it started. It is also a
    read-only mapping (``options["power"]``, ``options.get("tol")``,
    ``dict(options)``) over the options that shaped the result:
    ``anderson_depth`` is listed only with ``acceleration="anderson"`` and
    ``backend`` not at all (every backend gives the same result).

    Attributes
    ----------
    power : float
        Exponent ``p`` of the weights ``cos^p(π x)`` (paper, section 2.1:
        2; Fig. 2 compares 1, 2, 4 and 8). Default :data:`DEFAULT_POWER`; in
        (0, :data:`MAX_POWER`].
    solver : {"kabsch", "linearised"}
        The weighted rigid fit: closed form, or the paper's linearised
        rotation with Gauss-Newton passes. Default :data:`DEFAULT_SOLVER`.
    gauss_newton_iterations : int
        Passes of the linearised solver per weighted fit (paper: 2; at least
        1 when ``solver="linearised"``). Default
        :data:`DEFAULT_GAUSS_NEWTON_ITERATIONS`.
    tol : float
        The stopping rule (the paper: the residuals are "the same" in two
        iterations): no residual changed by more than ``tol`` times the size
        of the reference, and the rigid set did not change. Finite, >= 0.
        Default :data:`DEFAULT_TOL`.
    max_iterations : int
        Cap on re-weighting iterations per frame, 1 to
        :data:`MAX_ITERATIONS_LIMIT`. Default :data:`DEFAULT_MAX_ITERATIONS`.
    min_rigid : int or float
        Floor on the rigid set (not in the paper): a count, or a fraction in
        (0, 1) of each frame's usable points (at least 3); ``0``: no floor,
        the paper's loop as printed. Default :data:`DEFAULT_MIN_RIGID`.
    wild_factor : float
        The robust start (not in the paper): samples whose median change of
        distance to the other points exceeds this many reference sizes are
        dropped before the first fit; positive, ``numpy.inf`` turns it off.
        Default :data:`WILD_FACTOR`.
    scale_tolerance : float
        Frames whose point distances are more than this many times larger or
        smaller than the reference's get status ``"scale mismatch"`` (not in
        the paper); above 1, ``numpy.inf`` turns it off. Default
        :data:`SCALE_TOLERANCE`.
    acceleration : {"none", "anderson"}
        The plain loop (the paper's), or Anderson extrapolation of its fixed
        point (numba backend only). Default :data:`DEFAULT_ACCELERATION`.
    anderson_depth : int
        Steps of history of the extrapolation, 1 to :data:`MAX_ANDERSON_DEPTH`.
        Default :data:`DEFAULT_ANDERSON_DEPTH`.
    backend : {"auto", "numba", "numpy"}
        How the loop runs; every backend gives the same result. Default
        :data:`DEFAULT_BACKEND`.
    """

    power: float = DEFAULT_POWER
    solver: str = DEFAULT_SOLVER
    gauss_newton_iterations: int = DEFAULT_GAUSS_NEWTON_ITERATIONS
    tol: float = DEFAULT_TOL
    max_iterations: int = DEFAULT_MAX_ITERATIONS
    min_rigid: int | float = DEFAULT_MIN_RIGID
    wild_factor: float = WILD_FACTOR
    scale_tolerance: float = SCALE_TOLERANCE
    acceleration: str = DEFAULT_ACCELERATION
    anderson_depth: int = DEFAULT_ANDERSON_DEPTH
    backend: str = DEFAULT_BACKEND

    def __post_init__(self):
        if self.solver not in SOLVERS:
            raise ValueError(f"solver={self.solver!r} is not known; use one of {SOLVERS}")
        power, tol, max_iterations = self.power, self.tol, self.max_iterations
        if not _is_number(power) or not (0.0 < float(power) <= MAX_POWER):
            raise ValueError(
                f"power={power!r} must be a number in (0, {MAX_POWER:g}] (the exponent "
                "of the cos^p weights; the paper uses 2)"
            )
        if not _is_number(tol) or not (np.isfinite(float(tol)) and float(tol) >= 0.0):
            raise ValueError(
                f"tol={tol!r} must be a finite number >= 0 (relative to the size of the "
                f"reference; default {DEFAULT_TOL:g})"
            )
        if (
            not _is_number(max_iterations)
            or not np.isfinite(float(max_iterations))
            or float(max_iterations) != int(max_iterations)
            or not 1 <= int(max_iterations) <= MAX_ITERATIONS_LIMIT
        ):
            raise ValueError(
                f"max_iterations={max_iterations!r} must be a whole number from 1 to "
                f"{MAX_ITERATIONS_LIMIT:,} (default {DEFAULT_MAX_ITERATIONS})"
            )
        object.__setattr__(self, "power", float(power))
        object.__setattr__(self, "tol", float(tol))
        object.__setattr__(self, "max_iterations", int(max_iterations))
        if not _is_number(self.wild_factor) or not float(self.wild_factor) > 0:
            raise ValueError(f"wild_factor={self.wild_factor!r} must be a positive number (or numpy.inf)")
        if not _is_number(self.scale_tolerance) or not float(self.scale_tolerance) > 1:
            raise ValueError(
                f"scale_tolerance={self.scale_tolerance!r} must be a number above 1 (or numpy.inf)"
            )
        if self.solver == "linearised" and int(self.gauss_newton_iterations) < 1:
            raise ValueError(
                f"gauss_newton_iterations={self.gauss_newton_iterations!r} must be at least 1; "
                "the paper uses 2"
            )
        if self.acceleration not in ACCELERATIONS:
            raise ValueError(f"acceleration={self.acceleration!r} is not known; use one of {ACCELERATIONS}")
        if not _is_count(self.anderson_depth) or not 1 <= self.anderson_depth <= MAX_ANDERSON_DEPTH:
            raise ValueError(
                f"anderson_depth={self.anderson_depth!r} must be a whole number from 1 to "
                f"{MAX_ANDERSON_DEPTH} (steps of history; default {DEFAULT_ANDERSON_DEPTH})"
            )
        if self.backend not in BACKENDS:
            raise ValueError(f"backend={self.backend!r} is not known; use one of {BACKENDS}")
        check_count_or_fraction(self.min_rigid, "min_rigid", zero=True)

    @property
    def guarded(self) -> bool:
        """Whether the rigid set has a floor (``min_rigid`` is not the count 0, the paper's loop)."""
        return not (_is_count(self.min_rigid) and self.min_rigid == 0)

    def _recorded(self) -> tuple[str, ...]:
        names = [item.name for item in fields(self) if item.name not in ("anderson_depth", "backend")]
        if self.acceleration == "anderson":
            names.append("anderson_depth")
        return tuple(names)

    def __getitem__(self, name):
        if name not in self._recorded():
            raise KeyError(name)
        return getattr(self, name)

    def __iter__(self):
        return iter(self._recorded())

    def __len__(self):
        return len(self._recorded())


#: Names :func:`check_options` accepts.
OPTION_NAMES = tuple(item.name for item in fields(WeightOptions))


def check_options(**options) -> WeightOptions:
    """Check the options of the weight loop and return them as a :class:`WeightOptions`.

    Parameters
    ----------
    **options
        Any of :data:`OPTION_NAMES` (``power``, ``tol``, ``max_iterations``,
        ``min_rigid`` ...); the others take their defaults (see
        :class:`WeightOptions`).

    Raises
    ------
    ValueError
        With a one-line reason naming the option: an unknown name, ``power``
        not a number in (0, :data:`MAX_POWER`], ``tol`` not a finite number
        >= 0, ``max_iterations`` not a whole number in [1,
        :data:`MAX_ITERATIONS_LIMIT`], and so on for every option.
    """
    unknown = sorted(set(options) - set(OPTION_NAMES))
    if unknown:
        raise ValueError(
            f"unknown option {unknown[0]!r} of the weight loop; use one of {', '.join(OPTION_NAMES)}"
        )
    return WeightOptions(**options)
