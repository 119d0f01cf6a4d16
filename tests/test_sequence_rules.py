"""The rules of the sequence estimator (wcme.sequence), each pinned by a test: the options it
accepts and the message that names each bad one, and the decisions of both methods that the
broader tests of the estimator leave open."""

from __future__ import annotations

import numpy as np
import pytest

from wcme import sequence
from wcme.sequence import SequenceOptions

# --- the options: what is accepted, and the whole message naming what is not ----------------------


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(method="pca"), "method='pca' is not known; use one of ('energy', 'denoised')"),
        (dict(on_rejection="median"), "on_rejection='median' is not known; use 'denoised' or 'floor'"),
        (dict(rounds=0), "rounds=0 must be a whole number >= 1"),
        (dict(max_components=2.5), "max_components=2.5 must be a whole number >= 1"),
        (dict(noise_order=-1), "noise_order=-1 must be a whole number >= 0 (0: white noise)"),
        (
            dict(false_rejections=0.0),
            "false_rejections=0.0 must be a positive, finite expected count of rigid points beyond "
            "the cut (default 0.1)",
        ),
        (
            dict(rank=0),
            "rank=0 must be 'auto' (Gavish-Donoho threshold) or a whole number of components >= 1",
        ),
        (dict(offset="mode"), "offset='mode' is not known; use one of ('median', 'mean', 'none')"),
        (
            dict(final_fit="ransac"),
            "final_fit='ransac' is not known; use one of ('trimmed', 'least_squares', 'wcme')",
        ),
        (dict(passes=0), "passes=0 must be a whole number >= 1"),
        (
            dict(trim_factor=1.0),
            "trim_factor=1.0 must be a finite ratio > 1 (residual limit over the median residual "
            "of the chosen points)",
        ),
        (
            dict(smooth_frames=0.5),
            "smooth_frames=0.5 must be a whole number of frames >= 1 (1: no smoothing)",
        ),
        (dict(trim_iterations=0), "trim_iterations=0 must be a whole number >= 1"),
    ],
)
def test_each_bad_option_is_refused_with_its_whole_message(options, message):
    """The message names the option, its value, what is allowed and, where there is one, the default."""
    with pytest.raises(ValueError) as raised:
        SequenceOptions(**options)
    assert str(raised.value) == message


def test_the_false_rejections_message_gives_the_default_in_force():
    with pytest.raises(ValueError, match=r"\(default 0\.1\)$"):
        SequenceOptions(false_rejections=-1.0)
    assert sequence.DEFAULT_FALSE_REJECTIONS == 0.1


@pytest.mark.parametrize(
    "options",
    [
        dict(rounds=1),
        dict(max_components=1),
        dict(noise_order=0),
        dict(rank=1),
        dict(passes=1),
        dict(trim_iterations=1),
        dict(smooth_frames=1),
        dict(rounds=np.int64(2), max_components=np.int32(3), noise_order=np.int64(1), passes=np.int64(2)),
        dict(rank=np.int64(2)),
        dict(smooth_frames=3.0, trim_iterations=2.0),  # a float equal to a whole number is accepted
        dict(false_rejections=1e-9, trim_factor=1.0001),
    ],
)
def test_the_smallest_whole_numbers_and_numpy_integers_are_accepted(options):
    made = SequenceOptions(**options)
    for name, value in options.items():
        assert getattr(made, name) == value


@pytest.mark.parametrize(
    "name", ["rounds", "max_components", "noise_order", "rank", "passes", "smooth_frames", "trim_iterations"]
)
@pytest.mark.parametrize("value", [True, False])
def test_a_boolean_is_not_a_count(name, value):
    with pytest.raises(ValueError, match=f"^{name}="):
        SequenceOptions(**{name: value})


@pytest.mark.parametrize("name", ["rounds", "max_components", "noise_order", "rank", "passes"])
def test_a_numpy_boolean_is_not_a_count_either(name):
    with pytest.raises(ValueError, match=f"^{name}="):
        SequenceOptions(**{name: np.bool_(True)})


@pytest.mark.parametrize("name", ["rounds", "max_components", "noise_order", "passes", "rank"])
@pytest.mark.parametrize("value", [2.0, np.float64(3.0), "2"])
def test_counts_of_the_energy_test_and_passes_must_be_integers(name, value):
    """rounds, max_components, noise_order, passes and rank take an int, not a float equal to one."""
    with pytest.raises(ValueError, match=f"^{name}="):
        SequenceOptions(**{name: value})


@pytest.mark.parametrize(
    "options",
    [
        dict(false_rejections=np.nan),
        dict(false_rejections=np.inf),
        dict(false_rejections=-0.5),
        dict(trim_factor=np.inf),
        dict(trim_factor=np.nan),
        dict(trim_factor=0.5),
    ],
)
def test_rates_and_ratios_must_be_finite_and_in_range(options):
    name = next(iter(options))
    with pytest.raises(ValueError, match=f"^{name}="):
        SequenceOptions(**options)
