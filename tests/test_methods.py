"""The method registry: every method known, each dispatching to its estimator with its inputs."""

import matplotlib.colors as mcolors
import numpy as np
import pytest

import wcme
from wcme import baselines, estimate, headpose, methods, plotting, robustness, synthetic, table1


@pytest.fixture(scope="module")
def sequence():
    return synthetic.make_sequence(
        np.random.default_rng(3), n_frames=8, rest_frames=2, deform_frames=2, noise=0.001
    )


def same_motion(first, second):
    np.testing.assert_array_equal(first.rotation, second.rotation)
    np.testing.assert_array_equal(first.translation, second.translation)
    np.testing.assert_array_equal(first.rigid, second.rigid)
    assert first.method == second.method


def test_every_method_the_studies_name_is_registered_with_a_label_and_a_colour():
    named = {*table1.METHODS, *robustness.METHODS, *headpose.CAPTURE_METHODS}
    assert named <= set(methods.METHODS)
    for name, method in methods.METHODS.items():
        assert method.name == name and method.label
        assert mcolors.is_color_like(method.color), name
    assert len(set(methods.labels().values())) == len(methods.METHODS)  # no two alike


def test_plot_colours_and_study_labels_come_from_the_registry():
    for name, method in methods.METHODS.items():
        assert plotting.COLORS[name] == method.color
    assert plotting.COLORS["huber"] == methods.get("irls_huber").color
    assert robustness.METHOD_LABELS["lts"] == "LTS"
    assert headpose.METHOD_LABELS["all_points"] == "all markers"  # the capture's wording
    assert list(headpose.METHOD_LABELS) == list(headpose.CAPTURE_METHODS)


def test_fit_calls_the_estimator_with_its_fixed_and_given_options(sequence):
    reference, frames = sequence.reference, sequence.frames
    same_motion(
        methods.fit("wcme_linearised", reference, frames, power=4),
        estimate(reference, frames, solver="linearised", power=4),
    )
    # Options given to fit override the entry's fixed ones.
    same_motion(
        methods.fit("wcme_min3", reference, frames, min_rigid=50),
        estimate(reference, frames, min_rigid=50),
    )
    same_motion(
        methods.fit("irls_tukey", reference, frames),
        baselines.fit_irls(reference, frames, loss="tukey"),
    )
    same_motion(
        methods.fit("wcme_no_floor", reference, frames),
        headpose.estimate_without_floor(reference, frames),
    )


def test_point_sets_and_generators_go_only_to_the_methods_that_take_them(sequence):
    reference, frames, truth = sequence.reference, sequence.frames, sequence.rigid_mask
    chosen = np.flatnonzero(truth)[:20]
    inputs = dict(rigid_mask=truth, predefined=chosen)
    same_motion(
        methods.fit("oracle", reference, frames, **inputs),
        baselines.fit_oracle(reference, frames, truth),
    )
    same_motion(
        methods.fit("predefined", reference, frames, **inputs),
        baselines.fit_points(reference, frames, chosen),
    )
    same_motion(
        methods.fit("all_points", reference, frames, **inputs, rng=np.random.default_rng(1)),
        baselines.fit_all_points(reference, frames),
    )
    same_motion(
        methods.fit("ransac", reference, frames, rng=np.random.default_rng(5), n_trials=20),
        baselines.fit_ransac(reference, frames, rng=np.random.default_rng(5), n_trials=20),
    )


def test_missing_inputs_and_unknown_names_are_named(sequence):
    with pytest.raises(ValueError, match="'oracle' fits on a given point set; pass rigid_mask"):
        methods.fit("oracle", sequence.reference, sequence.frames)
    with pytest.raises(ValueError, match="method='icp' is not known"):
        methods.fit("icp", sequence.reference, sequence.frames)
    with pytest.raises(ValueError, match=r"methods \['icp'\] are not known"):
        methods.labels(["wcme", "icp"])
    with pytest.raises(ValueError, match="needs unknown inputs"):
        methods.Method("x", "x", "black", estimate, needs=("weights",))


def test_the_study_dispatch_matches_the_estimators_it_names(sequence):
    design = robustness.quick_design(n_seeds=1, ransac_trials=20, lts_starts=2)
    reference, frames = sequence.reference, sequence.frames
    same_motion(
        robustness.fit_method("wcme", sequence, design, power=4, solver="linearised"),
        estimate(reference, frames, power=4, solver="linearised"),
    )
    same_motion(
        robustness.fit_method("lts", sequence, design, seed=9),
        baselines.fit_lts(reference, frames, rng=np.random.default_rng(9), n_starts=2),
    )
    top = robustness.predefined_mask(sequence.mesh, design.predefined_top_rows)
    same_motion(
        robustness.fit_method("predefined", sequence, design),
        baselines.fit_points(reference, frames, top),
    )


@pytest.fixture
def toy_method():
    """A throw-away method registered for one test (removed again afterwards)."""
    toy = methods.Method(
        "toy",
        "toy estimator",
        "tab:cyan",
        baselines.fit_all_points,
        marker="x",
        slow=True,
        studies={"table1": 100, "robustness": 100},
    )
    methods.register(toy)
    try:
        yield toy
    finally:
        methods._REGISTRY.pop("toy", None)


def test_a_registered_method_joins_the_studies_lists_and_has_a_style(toy_method):
    assert table1.METHODS[-1] == "toy" and robustness.METHODS[-1] == "toy"
    assert "toy" not in methods.study("sequence")
    assert "toy" in table1.SLOW_METHODS
    assert robustness.METHOD_STYLES["toy"] == {"color": "tab:cyan", "marker": "x"}
    assert robustness.METHOD_LABELS["toy"] == "toy estimator"
    assert "toy" in robustness.quick_design().methods
    with pytest.raises(ValueError, match="'toy' is registered already"):
        methods.register(toy_method)
    with pytest.raises(TypeError, match="register takes a wcme.methods.Method"):
        methods.register({"name": "dict"})


def test_the_studies_keep_their_table_order():
    assert table1.METHODS[:4] == ("wcme", "wcme_linearised", "oracle", "all_points")
    assert robustness.METHODS[:4] == ("wcme", "all_points", "oracle", "predefined")
    assert table1.SLOW_METHODS == ("ransac", "lts")
    with pytest.raises(ValueError, match="study='fig9' is not known"):
        methods.study("fig9")


@pytest.mark.parametrize(
    "fields, message",
    [
        (dict(label=""), "has no label"),
        (dict(color=""), "has colour .., which matplotlib does not know"),
        (dict(color="not-a-colour"), "which matplotlib does not know"),
        (dict(estimator="wcme.facemesh:fit_procrustes"), "give the function itself"),
        (dict(studies={"table2": 0}), r"unknown studies \['table2'\]"),
    ],
)
def test_an_entry_without_a_label_or_style_is_refused(fields, message):
    entry = dict(name="bad", label="bad", color="black", estimator=estimate)
    entry.update(fields)
    with pytest.raises(ValueError, match=message):
        methods.Method(**entry)
    assert "bad" not in methods.METHODS


def test_every_whole_sequence_method_is_registered():
    from wcme import sequence

    registered = {
        m.options.get("method") for m in methods.METHODS.values() if m.estimator is wcme.estimate_sequence
    }
    assert registered == set(sequence.METHODS)


def test_fit_with_prior_drops_points_rigid_in_too_few_frames(sequence):
    from wcme.prior import fit_with_prior

    frames = sequence.frames.copy()
    result = fit_with_prior(sequence.reference, sequence.frames, share=1.0)
    first = estimate(sequence.reference, sequence.frames)
    dropped = first.rigid.mean(axis=0) < 1.0
    assert dropped.any()
    assert not result.rigid[:, dropped].any()  # a dropped point is missing, never rigid
    np.testing.assert_array_equal(sequence.frames, frames)  # the input is not modified
    same_motion(fit_with_prior(sequence.reference, sequence.frames, share=0.0), first)
    with pytest.raises(ValueError, match="share=1.5 must be a share"):
        fit_with_prior(sequence.reference, sequence.frames, share=1.5)


def test_fit_procrustes_is_one_function_under_both_names():
    from wcme import facemesh, procrustes

    assert facemesh.fit_procrustes is procrustes.fit_procrustes
    assert methods.get("mediapipe_procrustes").estimator is procrustes.fit_procrustes
