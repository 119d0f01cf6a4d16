"""The options of the weight loop: one checked, frozen object with the defaults of wcme.options.

Also: the ``power`` a caller gives reaches the loop of every backend, and every
``power`` parameter of the package defaults to :data:`wcme.options.DEFAULT_POWER`.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import warnings

import numpy as np
import pytest

import wcme
from wcme import options as opts
from wcme import reference as plain_loop
from wcme import stepwise

from conftest import paper_like_case

try:
    import numba  # noqa: F401

    BACKENDS = ["numpy", "numba"]
except ImportError:  # pragma: no cover - numba is in environment.txt
    BACKENDS = ["numpy"]


def test_check_options_returns_the_defaults_when_nothing_is_given():
    checked = opts.check_options()
    assert isinstance(checked, opts.WeightOptions)
    assert checked.power == opts.DEFAULT_POWER == 2.0
    assert checked.tol == opts.DEFAULT_TOL and checked.max_iterations == opts.DEFAULT_MAX_ITERATIONS
    assert checked.min_rigid == opts.DEFAULT_MIN_RIGID and checked.solver == opts.DEFAULT_SOLVER
    assert checked.wild_factor == opts.WILD_FACTOR and checked.scale_tolerance == opts.SCALE_TOLERANCE
    assert checked.acceleration == opts.DEFAULT_ACCELERATION and checked.backend == opts.DEFAULT_BACKEND
    assert checked.anderson_depth == opts.DEFAULT_ANDERSON_DEPTH
    assert wcme.estimator.check_options is opts.check_options  # the old import path
    assert set(opts.OPTION_NAMES) == {item.name for item in dataclasses.fields(opts.WeightOptions)}


def test_the_options_are_frozen_and_converted():
    checked = opts.check_options(power=4, tol=0, max_iterations=12.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        checked.power = 3.0
    assert (type(checked.power), type(checked.tol), type(checked.max_iterations)) == (float, float, int)
    changed = dataclasses.replace(checked, power=8)
    assert changed.power == 8.0 and checked.power == 4.0


def test_an_unknown_option_is_named_with_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown option 'powr'.*power, solver"):
        opts.check_options(powr=3.0)


@pytest.mark.parametrize(
    "name, value, hint",
    [
        ("power", 0.0, r"\(0, 64\]"),
        ("power", True, "paper uses 2"),
        ("power", 100.0, r"\(0, 64\]"),
        ("tol", -1.0, "finite number >= 0"),
        ("tol", np.nan, "finite number >= 0"),
        ("max_iterations", 0, "whole number from 1"),
        ("max_iterations", 2.5, "whole number from 1"),
        ("solver", "svd", "use one of"),
        ("min_rigid", -1, "positive count or a fraction"),
        ("min_rigid", 1.5, r"fraction in \(0, 1\)"),
        ("min_rigid", True, r"fraction in \(0, 1\)"),
        ("wild_factor", 0.0, "positive number"),
        ("scale_tolerance", 1.0, "above 1"),
        ("acceleration", "fast", "use one of"),
        ("anderson_depth", 0, "whole number from 1 to 8"),
        ("backend", "gpu", "use one of"),
    ],
)
def test_a_bad_value_is_named_with_how_to_fix_it(name, value, hint):
    with pytest.raises(ValueError, match=rf"^{name}=.*{hint}"):
        opts.check_options(**{name: value})
    with pytest.raises(ValueError, match=rf"^{name}="):
        opts.WeightOptions(**{name: value})  # the object cannot be built unchecked either


def test_gauss_newton_passes_are_checked_for_the_linearised_solver_only():
    assert opts.check_options(gauss_newton_iterations=0).gauss_newton_iterations == 0
    with pytest.raises(ValueError, match="^gauss_newton_iterations=0 must be at least 1"):
        opts.check_options(solver="linearised", gauss_newton_iterations=0)


def test_the_options_read_as_a_mapping_of_what_shaped_the_result():
    plain = opts.check_options(power=4.0)
    assert plain["power"] == 4.0 and plain.get("tol") == opts.DEFAULT_TOL and plain.get("nothing", 7) == 7
    assert list(plain.keys()) == [
        "power",
        "solver",
        "gauss_newton_iterations",
        "tol",
        "max_iterations",
        "min_rigid",
        "wild_factor",
        "scale_tolerance",
        "acceleration",
    ]
    assert "backend" not in plain and "anderson_depth" not in plain
    with pytest.raises(KeyError):
        plain["backend"]
    accelerated = opts.check_options(acceleration="anderson", anderson_depth=5)
    assert accelerated["anderson_depth"] == 5 and len(accelerated) == len(plain) + 1
    assert dict(plain) == {name: getattr(plain, name) for name in plain}


def test_the_floor_option_tells_whether_the_loop_is_guarded():
    assert opts.check_options().guarded and opts.check_options(min_rigid=3).guarded
    assert not opts.check_options(**opts.NO_FLOOR).guarded


@pytest.fixture(scope="module")
def case():
    reference, frames, *_ = paper_like_case(np.random.default_rng(7), n_frames=12)
    return reference, frames


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_default_power_is_the_named_default_and_a_given_power_reaches_the_loop(case, backend):
    reference, frames = case
    default = wcme.estimate(reference, frames, backend=backend)
    named = wcme.estimate(reference, frames, backend=backend, power=opts.DEFAULT_POWER)
    fourth = wcme.estimate(reference, frames, backend=backend, power=4.0)
    assert isinstance(default.options, opts.WeightOptions) and default.options == named.options
    assert default.options["power"] == opts.DEFAULT_POWER and fourth.options.power == 4.0
    for name in ("weights", "rigid", "rotation", "iterations"):
        np.testing.assert_array_equal(getattr(default, name), getattr(named, name))
    # cos^4 weights are not the cos^2 ones: the power reached the loop ...
    rigid = default.rigid & fourth.rigid
    assert np.abs(default.weights - fourth.weights)[rigid].max() > 0.01
    # ... and it is the same cos^4 loop as the frame-by-frame reference
    expected = plain_loop.estimate(reference, frames, power=4.0)
    np.testing.assert_array_equal(fourth.rigid, expected.rigid)
    np.testing.assert_allclose(fourth.weights, expected.weights, rtol=0, atol=1e-6)


def test_the_sequence_and_the_history_pass_the_power_on(case):
    reference, frames = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        two = wcme.estimate_sequence(reference, frames, method="denoised", final_fit="wcme", smooth_frames=1)
        four = wcme.estimate_sequence(
            reference, frames, method="denoised", final_fit="wcme", smooth_frames=1, power=4.0
        )
    assert two.options["power"] == opts.DEFAULT_POWER and four.options["power"] == 4.0
    assert np.abs(two.weights - four.weights).max() > 0.01
    history = stepwise.frame_history(reference, frames[3], power=4.0, max_iterations=5)
    assert isinstance(history.options, opts.WeightOptions)
    assert history.options.power == 4.0 and history.options["max_iterations"] == 5
    capped = wcme.estimate(reference, frames[3], power=4.0, max_iterations=history.n_iterations)
    np.testing.assert_allclose(history.weights[-1], capped.weights[0], rtol=0, atol=1e-12)


def test_estimate_with_wants_checked_options(case):
    reference, frames = case
    with pytest.raises(TypeError, match="check_options"):
        wcme.estimator.estimate_with(reference, frames, {"power": 2.0})
    given = wcme.estimator.estimate_with(reference, frames, opts.check_options(power=4.0))
    np.testing.assert_array_equal(given.weights, wcme.estimate(reference, frames, power=4.0).weights)


def _package_functions():
    for info in pkgutil.iter_modules(wcme.__path__):
        module = importlib.import_module(f"wcme.{info.name}")
        for name, member in vars(module).items():
            if inspect.isfunction(member) and member.__module__ == module.__name__:
                yield f"{module.__name__}.{name}", member


def test_every_power_parameter_defaults_to_the_named_default():
    checked, literal = [], []
    for name, function in _package_functions():
        parameter = inspect.signature(function).parameters.get("power")
        if parameter is None or parameter.default is inspect.Parameter.empty:
            continue
        checked.append(name)
        # the very object of wcme.options, not an equal literal typed again
        if parameter.default is not opts.DEFAULT_POWER:
            literal.append(f"{name} (power={parameter.default!r})")
    assert len(checked) >= 8, checked
    assert not literal, "power defaults not taken from wcme.options.DEFAULT_POWER: " + ", ".join(literal)
