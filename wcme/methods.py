"""The estimators of rigid head motion, by name: what runs, how it is labelled, drawn and studied.

One registry, :data:`METHODS`, maps each method name to a :class:`Method`:
the estimator it calls (with any fixed options), the label tables use, its
plot style (colour, line style, line width, marker), whether it is slow,
and the studies that compare it. Everything else reads it:

* the studies' method lists, in table order (:func:`study`):
  Table 1 (:data:`wcme.table1.METHODS`), the robustness study
  (:data:`wcme.robustness.METHODS`) and the whole-sequence study
  (:data:`wcme.studies.sequence_study.METHODS`);
* the slow methods a quick run thins (:func:`slow`);
* labels (:func:`labels`), colours (:func:`colors`, and so
  :data:`wcme.plotting.COLORS`) and line styles (:func:`styles`);
* the baseline tests, which fit every registered method.

Adding a method is one :func:`register` call (an entry below) and its
estimator function; CONTRIBUTING.md has the recipe. Table 1, the robustness
study, the head-pose comparison on real captures (:mod:`wcme.headpose`) and
the whole-sequence study all fit through :func:`fit`.

Every estimator is called as ``estimator(reference, frames, **options)``
plus the inputs it needs beyond the points (:attr:`Method.needs`):

* ``rigid_mask`` - the truly rigid points, known only for generated data
  (the oracle);
* ``predefined`` - a chosen point set, e.g. forehead or skull markers
  (indices, an ``(N,)`` or ``(F, N)`` mask);
* ``rng`` - a :class:`numpy.random.Generator` for the randomised baselines.

:func:`fit` takes all three as keywords and passes each method only what it
needs, so one call site can fit many methods with the same inputs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import matplotlib.colors as mcolors
import numpy as np
from numpy.typing import ArrayLike

from .baselines import fit_all_points, fit_irls, fit_lts, fit_oracle, fit_points, fit_ransac
from .estimator import NO_FLOOR, estimate
from .motion import MotionEstimate
from .prior import fit_with_prior
from .procrustes import fit_procrustes
from .sequence import estimate_sequence

#: The inputs beyond reference and frames that a method may need (see the module docs).
CONTEXT_INPUTS = ("rigid_mask", "predefined", "rng")

#: The studies a method can take part in (keys of :attr:`Method.studies`):
#: Table 1 on the synthetic test (:mod:`wcme.table1`), the robustness study
#: (:mod:`wcme.robustness`) and the whole-sequence study (:mod:`wcme.studies.sequence_study`).
STUDIES = ("table1", "robustness", "sequence")


@dataclass(frozen=True)
class Method:
    """One named estimator of rigid motion.

    Attributes
    ----------
    name : str
        The key in :data:`METHODS` and in result dictionaries.
    label : str
        Name shown in tables and legends.
    color : str
        Matplotlib colour of the method in every figure.
    estimator : callable
        ``estimator(reference, frames, [rigid_mask | predefined,] **options)``
        returning a :class:`~wcme.MotionEstimate`.
    options : mapping
        Fixed keyword options of the estimator (e.g. ``solver="linearised"``);
        options given to :meth:`fit` override them.
    needs : tuple of str
        Inputs of :data:`CONTEXT_INPUTS` the estimator takes. ``rigid_mask``
        and ``predefined`` are passed as the third positional argument,
        ``rng`` as a keyword.
    context_labels : mapping of str -> str
        Labels for a particular setting, e.g. ``{"capture": "all markers"}``
        on real marker captures (see :func:`labels`).
    linestyle, linewidth, marker : optional
        Matplotlib line style, width (points) and marker of the method's
        lines; ``None`` leaves matplotlib's default (see :attr:`style`).
    slow : bool
        The method is slow (tens of milliseconds per frame): quick runs of a
        study fit it on fewer seeds and frames (:func:`slow`).
    studies : mapping of str -> int
        The studies of :data:`STUDIES` that compare the method, each with the
        method's position in that study's tables (lowest first; equal
        positions keep the registry's order).
    """

    name: str
    label: str
    color: str
    estimator: Callable[..., MotionEstimate]
    options: Mapping[str, object] = field(default_factory=dict)
    needs: tuple[str, ...] = ()
    context_labels: Mapping[str, str] = field(default_factory=dict)
    linestyle: str | None = None
    linewidth: float | None = None
    marker: str | None = None
    slow: bool = False
    studies: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a method needs a name (a non-empty string), not {self.name!r}")
        if not isinstance(self.label, str) or not self.label.strip():
            raise ValueError(
                f"method {self.name!r} has no label; give the name tables and legends show, e.g. label='LTS'"
            )
        if not isinstance(self.color, str) or not mcolors.is_color_like(self.color):
            raise ValueError(
                f"method {self.name!r} has colour {self.color!r}, which matplotlib does not know; "
                "give its plot colour, e.g. color='tab:pink'"
            )
        if not callable(self.estimator):
            raise ValueError(
                f"method {self.name!r} has estimator {self.estimator!r}; give the function itself "
                "(imported normally), called as estimator(reference, frames, ...)"
            )
        unknown = sorted(set(self.studies) - set(STUDIES))
        if unknown:
            raise ValueError(f"method {self.name!r} names unknown studies {unknown}; use some of {STUDIES}")
        unknown = sorted(set(self.needs) - set(CONTEXT_INPUTS))
        if unknown:
            raise ValueError(
                f"method {self.name!r} needs unknown inputs {unknown}; use some of {CONTEXT_INPUTS}"
            )
        if "rigid_mask" in self.needs and "predefined" in self.needs:
            raise ValueError(
                f"method {self.name!r} needs both rigid_mask and predefined; an estimator takes one point set"
            )

    @property
    def style(self) -> dict[str, object]:
        """Matplotlib keywords of the method's lines: ``color`` and any of ``ls``, ``lw``, ``marker`` set."""
        style: dict[str, object] = {"color": self.color}
        for key, value in (("ls", self.linestyle), ("lw", self.linewidth), ("marker", self.marker)):
            if value is not None:
                style[key] = value
        return style

    def fit(
        self,
        reference: ArrayLike,
        frames: ArrayLike,
        *,
        rigid_mask: ArrayLike | None = None,
        predefined: ArrayLike | None = None,
        rng: np.random.Generator | None = None,
        **options,
    ) -> MotionEstimate:
        """Estimate the rigid motion of ``frames`` relative to ``reference``.

        Parameters
        ----------
        reference : (N, 3) array, metres
        frames : (F, N, 3) array, metres; NaN marks a missing point
        rigid_mask : (N,) or (F, N) bool array, optional
            The truly rigid points (used by methods that need it: the oracle).
        predefined : int indices, (N,) or (F, N) bool mask, optional
            A chosen point set (used by the predefined-set fit).
        rng : numpy.random.Generator, optional
            For randomised methods (RANSAC, LTS); they default to a fixed seed.
        **options
            Passed to the estimator, over :attr:`options`.

        Returns
        -------
        MotionEstimate
        """
        given = {"rigid_mask": rigid_mask, "predefined": predefined}
        arguments = []
        for name in ("rigid_mask", "predefined"):
            if name in self.needs:
                if given[name] is None:
                    raise ValueError(
                        f"method {self.name!r} fits on a given point set; pass "
                        f"{name}=... (point indices or a boolean mask)"
                    )
                arguments.append(given[name])
        keywords = {**self.options, **options}
        if "rng" in self.needs:
            keywords["rng"] = rng
        return self.estimator(reference, frames, *arguments, **keywords)


_REGISTRY: dict[str, Method] = {}

#: Every method the workbook compares, by name, in registration order (a read-only view
#: of the registry: :func:`register` adds to it).
METHODS: Mapping[str, Method] = MappingProxyType(_REGISTRY)


def register(method: Method) -> Method:
    """Add ``method`` to :data:`METHODS`; returns it.

    The :class:`Method` has been checked when it was made (a label, a colour
    matplotlib knows, a callable estimator, known inputs and studies); here
    its name must be new.
    """
    if not isinstance(method, Method):
        raise TypeError(f"register takes a wcme.methods.Method, not {type(method).__name__}")
    if method.name in _REGISTRY:
        raise ValueError(f"a method called {method.name!r} is registered already; choose another name")
    _REGISTRY[method.name] = method
    return method


register(
    Method(
        "wcme",
        "WCME",
        "tab:green",
        estimate,
        context_labels={"capture": "WCME (floor 10 %)", "landmarks": "WCME", "sequence": "per-frame WCME"},
        linewidth=2.5,
        studies={"table1": 0, "robustness": 0, "sequence": 0},
    )
)
register(
    Method(
        "wcme_linearised",
        "WCME (linearised)",
        "tab:green",
        estimate,
        options={"solver": "linearised"},
        linestyle="--",
        linewidth=1.5,
        studies={"table1": 1},
    )
)
register(Method("wcme_min3", "WCME (floor 3)", "tab:olive", estimate, options={"min_rigid": 3}))
register(Method("wcme_no_floor", "WCME, no floor (paper's loop)", "tab:red", estimate, options=NO_FLOOR))
register(
    Method(
        "oracle",
        "oracle (truly rigid)",
        "black",
        fit_oracle,
        needs=("rigid_mask",),
        context_labels={"sequence": "oracle"},
        linewidth=1,
        studies={"table1": 2, "robustness": 2, "sequence": 5},
    )
)
register(
    Method(
        "predefined",
        "predefined set",
        "tab:blue",
        fit_points,
        needs=("predefined",),
        context_labels={"capture": "predefined markers", "sequence": "forehead points"},
        studies={"robustness": 3},
    )
)
register(
    Method(
        "all_points",
        "all points",
        "tab:gray",
        fit_all_points,
        context_labels={"capture": "all markers", "landmarks": "all 468 landmarks"},
        studies={"table1": 3, "robustness": 1, "sequence": 4},
    )
)
# A predefined set with fixed weights: its ``predefined`` input is the (N,) weights per point.
register(
    Method(
        "mediapipe_procrustes",
        "MediaPipe's 33 weighted landmarks",
        "tab:blue",
        fit_procrustes,
        needs=("predefined",),
    )
)
register(
    Method(
        "irls_huber",
        "IRLS Huber",
        "tab:orange",
        fit_irls,
        options={"loss": "huber"},
        studies={"table1": 4, "robustness": 4},
    )
)
register(
    Method(
        "irls_tukey",
        "IRLS Tukey",
        "tab:purple",
        fit_irls,
        options={"loss": "tukey"},
        linestyle="--",
        studies={"table1": 5, "robustness": 5},
    )
)
register(
    Method(
        "ransac",
        "RANSAC",
        "tab:brown",
        fit_ransac,
        needs=("rng",),
        slow=True,
        studies={"table1": 6, "robustness": 6},
    )
)
register(
    Method(
        "lts",
        "LTS",
        "tab:pink",
        fit_lts,
        needs=("rng",),
        linewidth=2,
        slow=True,
        studies={"table1": 7, "robustness": 7},
    )
)
# The whole-sequence methods of :func:`wcme.estimate_sequence` (its ``method`` names,
# :data:`wcme.sequence.METHODS`; ``"sequence_half"``: the energy test with its earlier search for
# the pose error, ``pose_search="half"``) and a simple per-point prior beside them.
register(
    Method(
        "sequence",
        "estimate_sequence (energy, default)",
        "tab:purple",
        estimate_sequence,
        options={"method": "energy"},
        studies={"sequence": 1},
    )
)
register(
    Method(
        "denoised",
        "estimate_sequence (denoised)",
        "tab:olive",
        estimate_sequence,
        options={"method": "denoised"},
        studies={"sequence": 2},
    )
)
register(
    Method(
        "sequence_half",
        "estimate_sequence (energy, pose_search='half')",
        "mediumorchid",
        estimate_sequence,
        options={"method": "energy", "pose_search": "half"},
        studies={"sequence": 2},
    )
)
register(
    Method(
        "prior_90",
        "prior (90 %)",
        "tab:cyan",
        fit_with_prior,
        options={"share": 0.9},
        studies={"sequence": 3},
    )
)


def get(name: str) -> Method:
    """The :class:`Method` called ``name``; a clear error for an unknown name."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ValueError(f"method={name!r} is not known; use one of {tuple(METHODS)}") from None


def check(names: Iterable[str]) -> tuple[str, ...]:
    """``names`` as a tuple, after checking that each is a method of :data:`METHODS`."""
    names = tuple(names)
    unknown = [name for name in names if name not in METHODS]
    if unknown:
        raise ValueError(f"methods {unknown} are not known; use some of {tuple(METHODS)}")
    return names


def fit(name: str, reference: ArrayLike, frames: ArrayLike, **inputs) -> MotionEstimate:
    """Fit the method called ``name``: ``get(name).fit(reference, frames, **inputs)``.

    See :meth:`Method.fit` for ``rigid_mask``, ``predefined``, ``rng`` and
    the estimator options.
    """
    return get(name).fit(reference, frames, **inputs)


def labels(names: Iterable[str] | None = None, *, context: str | None = None) -> dict[str, str]:
    """Labels of ``names`` (default: every method), ``{name: label}``, in the given order.

    Parameters
    ----------
    names : iterable of str, optional
    context : str, optional
        A setting with its own wording (``"capture"``: real marker captures);
        a method without a label for it keeps its usual one.
    """
    names = tuple(METHODS) if names is None else check(names)
    return {name: METHODS[name].context_labels.get(context, METHODS[name].label) for name in names}


def colors(names: Iterable[str] | None = None) -> dict[str, str]:
    """Colours of ``names`` (default: every method), ``{name: colour}``."""
    names = tuple(METHODS) if names is None else check(names)
    return {name: METHODS[name].color for name in names}


def styles(names: Iterable[str] | None = None) -> dict[str, dict[str, object]]:
    """Line styles of ``names`` (default: every method): ``{name: Method.style}``."""
    names = tuple(METHODS) if names is None else check(names)
    return {name: METHODS[name].style for name in names}


def study(name: str) -> tuple[str, ...]:
    """The methods the study ``name`` (one of :data:`STUDIES`) compares, in its table order.

    Read from the registry on every call, so a method registered later appears.
    """
    if name not in STUDIES:
        raise ValueError(f"study={name!r} is not known; use one of {STUDIES}")
    members = [
        (method.studies[name], position, method.name)
        for position, method in enumerate(METHODS.values())
        if name in method.studies
    ]
    return tuple(method for _, _, method in sorted(members))


def slow(names: Iterable[str] | None = None) -> tuple[str, ...]:
    """The slow methods (:attr:`Method.slow`) among ``names`` (default: every method), in order."""
    names = tuple(METHODS) if names is None else check(names)
    return tuple(name for name in names if METHODS[name].slow)
