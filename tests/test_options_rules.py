"""The rules of the weight loop's options: both sides of every limit, which types count as
numbers and as counts, the options a result records, and the refusals with their whole messages."""

from __future__ import annotations

import numpy as np
import pytest

from wcme import options as opts


def _message(**options) -> str:
    with pytest.raises(ValueError) as caught:
        opts.check_options(**options)
    return str(caught.value)


@pytest.mark.parametrize(
    "name, accepted",
    [
        ("power", [opts.MAX_POWER, 1e-9, 1, np.float32(4.0), np.int64(3)]),
        ("tol", [0, 0.0, 1e-30, np.float64(1e-8)]),
        ("max_iterations", [1, opts.MAX_ITERATIONS_LIMIT, 5.0, np.int32(7)]),
        ("wild_factor", [1e-12, np.inf, 3]),
        ("scale_tolerance", [1.0 + 1e-9, np.inf, 2]),
        ("anderson_depth", [1, opts.MAX_ANDERSON_DEPTH, np.int64(2)]),
        ("min_rigid", [0, 1, 2, 3, np.int64(5), 1e-6, 0.5, 1 - 1e-9, np.float32(0.25)]),
        ("gauss_newton_iterations", [0, 1, 2]),
    ],
)
def test_the_values_at_and_inside_each_limit_are_accepted(name, accepted):
    for value in accepted:
        assert getattr(opts.check_options(**{name: value}), name) == value


@pytest.mark.parametrize(
    "name, refused",
    [
        ("power", [opts.MAX_POWER * (1 + 1e-12), 0, -1.0, np.inf, np.nan, True, np.bool_(True), "2", None]),
        ("tol", [-1e-30, np.inf, np.nan, True, np.bool_(False), "0", None]),
        ("max_iterations", [0, opts.MAX_ITERATIONS_LIMIT + 1, 2.5, np.inf, np.nan, True, "3", None]),
        ("wild_factor", [0, 0.0, -1.0, np.nan, True, "1", None]),
        ("scale_tolerance", [1, 1.0, 0.5, np.nan, True, "2", None]),
        ("anderson_depth", [0, opts.MAX_ANDERSON_DEPTH + 1, 3.0, True, np.bool_(True), "3", None]),
        ("min_rigid", [-1, 0.0, 1.0, -0.5, np.nan, True, np.bool_(True), False, "0.1", None]),
    ],
)
def test_the_values_beyond_each_limit_or_of_another_type_are_refused(name, refused):
    for value in refused:
        with pytest.raises(ValueError, match=rf"^{name}="):
            opts.check_options(**{name: value})


def test_the_linearised_solver_needs_a_gauss_newton_pass():
    assert opts.check_options(solver="linearised", gauss_newton_iterations=1).gauss_newton_iterations == 1
    for passes in (0, -1):
        with pytest.raises(ValueError, match="^gauss_newton_iterations="):
            opts.check_options(solver="linearised", gauss_newton_iterations=passes)
    assert opts.check_options(solver="kabsch", gauss_newton_iterations=-1).gauss_newton_iterations == -1


def test_the_named_choices_are_the_only_ones_accepted():
    for solver in ("kabsch", "linearised"):
        assert opts.check_options(solver=solver).solver == solver
    for acceleration in opts.ACCELERATIONS:
        assert opts.check_options(acceleration=acceleration).acceleration == acceleration
    for backend in opts.BACKENDS:
        assert opts.check_options(backend=backend).backend == backend
    for name, value in [("solver", "KABSCH"), ("acceleration", "Anderson"), ("backend", "NUMPY")]:
        with pytest.raises(ValueError, match=rf"^{name}="):
            opts.check_options(**{name: value})


def test_each_refusal_is_one_whole_message_naming_the_option_and_the_fix():
    assert _message(solver="svd") == "solver='svd' is not known; use one of ('kabsch', 'linearised')"
    assert _message(power=0.0) == (
        "power=0.0 must be a number in (0, 64] (the exponent of the cos^p weights; the paper uses 2)"
    )
    assert _message(tol=-1.0) == (
        "tol=-1.0 must be a finite number >= 0 (relative to the size of the reference; default 1e-08)"
    )
    assert _message(max_iterations=0) == (
        "max_iterations=0 must be a whole number from 1 to 10,000,000 (default 2000)"
    )
    assert _message(wild_factor=0.0) == "wild_factor=0.0 must be a positive number (or numpy.inf)"
    assert _message(scale_tolerance=1.0) == "scale_tolerance=1.0 must be a number above 1 (or numpy.inf)"
    assert _message(solver="linearised", gauss_newton_iterations=0) == (
        "gauss_newton_iterations=0 must be at least 1; the paper uses 2"
    )
    assert (
        _message(acceleration="fast") == "acceleration='fast' is not known; use one of ('anderson', 'none')"
    )
    assert _message(anderson_depth=0) == (
        "anderson_depth=0 must be a whole number from 1 to 8 (steps of history; default 3)"
    )
    assert _message(backend="gpu") == "backend='gpu' is not known; use one of ('auto', 'numba', 'numpy')"
    assert _message(min_rigid=-1) == "min_rigid=-1 must be a positive count or a fraction in (0, 1)"
    assert _message(min_rigid=1.5) == "min_rigid=1.5 must be a count (int >= 3) or a fraction in (0, 1)"
    names = ", ".join(opts.OPTION_NAMES)
    assert _message(powr=3.0, abc=1) == f"unknown option 'abc' of the weight loop; use one of {names}"


def test_a_count_or_fraction_takes_zero_only_when_asked():
    opts.check_count_or_fraction(0, "floor", zero=True)
    opts.check_count_or_fraction(1, "floor")
    opts.check_count_or_fraction(0.5, "floor")
    with pytest.raises(ValueError, match=r"^floor=0 must be a positive count"):
        opts.check_count_or_fraction(0, "floor")
    with pytest.raises(ValueError, match=r"^floor=-1 must be a positive count"):
        opts.check_count_or_fraction(-1, "floor", zero=True)


def test_the_floor_is_off_only_for_the_count_zero():
    assert not opts.check_options(min_rigid=0).guarded
    assert not opts.check_options(min_rigid=np.int64(0)).guarded
    for floor in (1, 3, 0.1, np.float64(0.5)):
        assert opts.check_options(min_rigid=floor).guarded


def test_the_recorded_options_follow_the_acceleration():
    plain = opts.check_options(acceleration="none", anderson_depth=5)
    assert "anderson_depth" not in plain and "backend" not in plain
    with pytest.raises(KeyError) as caught:
        plain["anderson_depth"]
    assert caught.value.args == ("anderson_depth",)  # the missing name, as a dict says it
    assert len(plain) == len(opts.OPTION_NAMES) - 2 == len(list(plain))
    accelerated = opts.check_options(acceleration="anderson", anderson_depth=5, backend="numba")
    assert list(accelerated) == [*plain, "anderson_depth"] and accelerated["anderson_depth"] == 5
    assert "backend" not in accelerated and len(accelerated) == len(plain) + 1
    assert all(accelerated[name] == getattr(accelerated, name) for name in accelerated)
