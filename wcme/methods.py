"""The estimators of rigid head motion, by name: what runs, how it is labelled and coloured.

One registry, :data:`METHODS`, maps each method name to a :class:`Method`:
the estimator it calls (with any fixed options), the label tables and plots
use, and its colour (:data:`wcme.plotting.COLORS` takes its method colours
from here). Table 1 (:mod:`wcme.table1`), the robustness study
(:mod:`wcme.robustness`) and the head-pose comparison on real captures
(:mod:`wcme.headpose`) all fit through :func:`fit`.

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

import importlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike

from .baselines import fit_all_points, fit_irls, fit_lts, fit_oracle, fit_points, fit_ransac
from .estimator import NO_FLOOR, estimate
from .motion import MotionEstimate

#: The inputs beyond reference and frames that a method may need (see the module docs).
CONTEXT_INPUTS = ("rigid_mask", "predefined", "rng")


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
    estimator : callable or str
        ``estimator(reference, frames, [rigid_mask | predefined,] **options)``
        returning a :class:`~wcme.MotionEstimate`; or ``"module:attribute"``
        naming such a function in a module that itself uses this registry
        (resolved on the first fit, so the two modules do not import each
        other).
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
    """

    name: str
    label: str
    color: str
    estimator: Callable[..., MotionEstimate] | str
    options: Mapping[str, object] = field(default_factory=dict)
    needs: tuple[str, ...] = ()
    context_labels: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.needs) - set(CONTEXT_INPUTS))
        if unknown:
            raise ValueError(
                f"method {self.name!r} needs unknown inputs {unknown}; use some of {CONTEXT_INPUTS}"
            )
        if "rigid_mask" in self.needs and "predefined" in self.needs:
            raise ValueError(
                f"method {self.name!r} needs both rigid_mask and predefined; an estimator takes one point set"
            )

    def resolve(self) -> Callable[..., MotionEstimate]:
        """The estimator function (importing it when given as ``"module:attribute"``)."""
        if callable(self.estimator):
            return self.estimator
        module, _, attribute = self.estimator.partition(":")
        return getattr(importlib.import_module(module), attribute)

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
        return self.resolve()(reference, frames, *arguments, **keywords)


def _registry(*methods: Method) -> Mapping[str, Method]:
    return MappingProxyType({method.name: method for method in methods})


#: Every method the workbook compares, by name (read-only).
METHODS: Mapping[str, Method] = _registry(
    Method(
        "wcme",
        "WCME",
        "tab:green",
        estimate,
        context_labels={"capture": "WCME (floor 10 %)", "landmarks": "WCME"},
    ),
    Method("wcme_linearised", "WCME (linearised)", "tab:green", estimate, options={"solver": "linearised"}),
    Method("wcme_min3", "WCME (floor 3)", "tab:olive", estimate, options={"min_rigid": 3}),
    Method("wcme_no_floor", "WCME, no floor (paper's loop)", "tab:red", estimate, options=NO_FLOOR),
    Method("oracle", "oracle (truly rigid)", "black", fit_oracle, needs=("rigid_mask",)),
    Method(
        "predefined",
        "predefined set",
        "tab:blue",
        fit_points,
        needs=("predefined",),
        context_labels={"capture": "predefined markers"},
    ),
    Method(
        "all_points",
        "all points",
        "tab:gray",
        fit_all_points,
        context_labels={"capture": "all markers", "landmarks": "all 468 landmarks"},
    ),
    # A predefined set with fixed weights: its ``predefined`` input is the (N,) weights per point.
    Method(
        "mediapipe_procrustes",
        "MediaPipe's 33 weighted landmarks",
        "tab:blue",
        "wcme.facemesh:fit_procrustes",
        needs=("predefined",),
    ),
    Method("irls_huber", "IRLS Huber", "tab:orange", fit_irls, options={"loss": "huber"}),
    Method("irls_tukey", "IRLS Tukey", "tab:purple", fit_irls, options={"loss": "tukey"}),
    Method("ransac", "RANSAC", "tab:brown", fit_ransac, needs=("rng",)),
    Method("lts", "LTS", "tab:pink", fit_lts, needs=("rng",)),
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
