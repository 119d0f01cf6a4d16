"""The options of estimate_sequence as one frozen, checked object, and its outcome as a record apart."""

from __future__ import annotations

import dataclasses
import inspect
import json

import numpy as np
import pytest

import wcme
from wcme import capture as cap
from wcme import cli, motion, sequence, stabilization
from wcme.options import WeightOptions, check_options

from conftest import move, random_rigid

#: Each option of SequenceOptions and the named constant that is its default.
DEFAULTS = {
    "method": sequence.DEFAULT_METHOD,
    "rounds": sequence.DEFAULT_ROUNDS,
    "max_components": sequence.DEFAULT_MAX_COMPONENTS,
    "false_rejections": sequence.DEFAULT_FALSE_REJECTIONS,
    "noise_order": sequence.DEFAULT_NOISE_ORDER,
    "remove_pose": sequence.DEFAULT_REMOVE_POSE,
    "on_rejection": sequence.DEFAULT_ON_REJECTION,
    "rank": sequence.DEFAULT_RANK,
    "offset": sequence.DEFAULT_OFFSET,
    "final_fit": sequence.DEFAULT_FINAL_FIT,
    "trim_factor": sequence.DEFAULT_TRIM_FACTOR,
    "trim_iterations": sequence.DEFAULT_TRIM_ITERATIONS,
    "passes": sequence.DEFAULT_PASSES,
    "smooth_frames": sequence.DEFAULT_SMOOTH_FRAMES,
}


def _sequence(seed=4, n_frames=12, n_points=30):
    rng = np.random.default_rng(seed)
    reference = rng.normal(scale=0.1, size=(n_points, 3))
    rotation, translation = random_rigid(rng, n_frames)
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-3, size=(n_frames, n_points, 3))
    frames[5:9, :4] += 0.01
    return reference, frames


def test_the_options_are_frozen_and_so_is_the_outcome():
    options = sequence.SequenceOptions()
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.rounds = 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.weight_options = WeightOptions(power=4.0)
    with pytest.raises(TypeError):
        options["rounds"] = 3  # a read-only mapping
    with pytest.raises(dataclasses.FrozenInstanceError):
        sequence.SequenceOutcome().fallback = "denoised"


def test_the_defaults_are_the_named_constants():
    options = sequence.SequenceOptions()
    assert {name: getattr(options, name) for name in DEFAULTS} == DEFAULTS
    assert options.weight_options == WeightOptions()
    parameters = inspect.signature(wcme.estimate_sequence).parameters
    for name, constant in DEFAULTS.items():
        assert parameters[name].default is constant, name
    assert sequence.DEFAULT_TRIM_FACTOR == sequence.MAXWELL_Q999_OVER_MEDIAN


@pytest.mark.parametrize(
    "name, value",
    [
        ("method", "pca"),
        ("rounds", 0),
        ("rounds", True),
        ("max_components", 2.5),
        ("false_rejections", np.inf),
        ("noise_order", -1),
        ("on_rejection", "median"),
        ("rank", 0),
        ("rank", "many"),
        ("offset", "mode"),
        ("final_fit", "ransac"),
        ("trim_factor", 1.0),
        ("trim_iterations", 0),
        ("passes", 0),
        ("smooth_frames", 0.5),
    ],
)
def test_each_bad_value_names_its_option(name, value):
    with pytest.raises(ValueError, match=f"^{name}="):
        sequence.SequenceOptions(**{name: value})


def test_the_weight_options_must_be_checked_ones():
    with pytest.raises(TypeError, match="weight_options=.*check_options"):
        sequence.SequenceOptions(weight_options={"power": 2.0})


def test_the_mapping_lists_what_each_method_records():
    weights = check_options(power=4.0, min_rigid=5)
    energy = sequence.SequenceOptions(weight_options=weights)
    assert list(energy) == list(sequence.ENERGY_OPTIONS + sequence.RECORDED_WEIGHT_OPTIONS)
    assert energy["power"] == 4.0 and energy["min_rigid"] == 5 and energy["rounds"] == sequence.DEFAULT_ROUNDS
    assert "final_fit" not in energy and "on_rejection" not in energy and "backend" not in energy
    denoised = dataclasses.replace(energy, method="denoised")
    assert list(denoised) == list(sequence.DENOISED_OPTIONS + sequence.RECORDED_WEIGHT_OPTIONS)
    assert denoised["final_fit"] == "trimmed" and "rounds" not in denoised
    with pytest.raises(KeyError):
        denoised["rounds"]


@pytest.mark.parametrize("method", sequence.METHODS)
def test_the_result_holds_its_options_and_its_outcome(method):
    reference, frames = _sequence()
    result = wcme.estimate_sequence(reference, frames, method=method, power=4.0)
    assert isinstance(result.options, sequence.SequenceOptions)
    assert result.options.method == method and result.options.weight_options.power == 4.0
    outcome = result.outcome
    assert isinstance(outcome, sequence.SequenceOutcome) and outcome.fallback is None
    if method == "energy":
        assert outcome.test is not None and len(outcome.chosen_by_round) >= 1
        assert outcome.components_kept == ()
    else:
        assert outcome.test is None and outcome.chosen_by_round == ()
        assert len(outcome.components_kept) == sequence.DEFAULT_PASSES
    # nothing of the outcome is among the options
    assert not {"test", "chosen_by_round", "noise_model_rejected", "fallback", "components_kept"} & set(
        result.options
    )


@pytest.mark.parametrize("method", sequence.METHODS)
def test_frames_without_a_pose_keep_the_outcome(method):
    reference, frames = _sequence()
    frames = frames.copy()
    frames[3] *= 1000.0  # a scale mismatch: no pose
    with pytest.warns(motion.BadFrameWarning):
        result = wcme.estimate_sequence(reference, frames, method=method)
    assert result.status[3] == motion.STATUS_SCALE
    assert isinstance(result.outcome, sequence.SequenceOutcome)
    assert (result.outcome.test is not None) == (method == "energy")


def test_a_frame_range_keeps_the_options_and_the_outcome():
    reference, frames = _sequence()
    result = wcme.estimate_sequence(reference, frames)
    part = stabilization.frame_range(result, 2, 6)
    assert part.rotation.shape[0] == 4
    assert part.options is result.options and part.outcome is result.outcome


def test_stabilize_sequence_writes_its_archive_with_the_options(tmp_path, capsys):
    rng = np.random.default_rng(2)
    reference = rng.uniform(-0.08, 0.08, (30, 3))
    rotation, translation = random_rigid(rng, 24, max_degrees=8)
    rotation[0], translation[0] = np.eye(3), 0.0
    frames = move(reference, rotation, translation) + rng.normal(scale=1e-5, size=(24, 30, 3))
    capture = wcme.Capture(points=frames, marker_names=[f"m{i}" for i in range(30)], frame_rate=50.0)
    source = cap.write_csv(tmp_path / "take.csv", capture)
    code = cli.main(["stabilize", str(source), "-o", str(tmp_path / "seq"), "-q", "--sequence"])
    assert code == 0, capsys.readouterr().err
    archive = np.load(tmp_path / "seq.npz")
    assert str(archive["method"]) == "wcme_sequence"
    options = json.loads(str(archive["options"]))
    assert options["sequence"] is True and options["power"] == wcme.options.DEFAULT_POWER
    expected = wcme.estimate_sequence(capture.points[0], cap.read_capture(source).points)
    np.testing.assert_array_equal(archive["rigid_mask"], expected.rigid)


def test_the_weight_loop_options_are_checked_before_the_methods_own():
    reference, frames = _sequence()
    with pytest.raises(ValueError, match="^power=0"):
        wcme.estimate_sequence(reference, frames, power=0, rounds=0)
    with pytest.raises(ValueError, match="^rounds=0"):
        wcme.estimate_sequence(reference, frames[:, :2], rounds=0)  # before the input's check
