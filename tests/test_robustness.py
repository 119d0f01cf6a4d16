"""The robustness sweep on a tiny grid: shapes, determinism, the oracle's ratio, the metrics."""

import math

import numpy as np
import pandas as pd
import pytest

from wcme import robustness
from wcme.synthetic import make_model


def tiny_design(**changes):
    options = dict(
        n_seeds=2,
        n_frames=6,
        rest_frames=2,
        deform_frames=2,
        flexible_fractions=(0.3, 0.6),
        noises=(0.001,),
        max_deformations=(0.0, 0.02),
        powers=(2, 8),
        ransac_trials=5,
        lts_starts=1,
    )
    options.update(changes)
    return robustness.StudyDesign(**options)


@pytest.fixture(scope="module")
def runs():
    return robustness.run_study(np.random.default_rng(7), tiny_design())


def test_settings_share_the_papers_setting():
    settings = tiny_design().settings()
    paper = (0.5, 0.001, 0.02)
    # 0.3 and 0.6 flexible, 0 deformation; the paper's setting serves noise, deformation and power
    assert set(settings) == {(0.3, 0.001, 0.02), (0.6, 0.001, 0.02), (0.5, 0.001, 0.0), paper}
    assert settings[paper] == [("noise", 0.001), ("max_deformation", 0.02), ("power", 2.0), ("power", 8.0)]
    assert tiny_design().n_sequences == 8


def test_table_shape_and_columns(runs):
    assert list(runs.columns) == ["factor", "value", "replicate", "method", *robustness.METRICS]
    n_methods = len(robustness.METHODS)
    per_replicate = {
        "flexible_fraction": 2 * n_methods,
        "noise": 1 * n_methods,
        "max_deformation": 2 * n_methods,
        "power": 2 * 3,
    }  # wcme, linearised, oracle
    assert runs.groupby("factor").size().to_dict() == {k: 2 * v for k, v in per_replicate.items()}
    assert set(runs.loc[runs["factor"] == "power", "method"]) == {"wcme", "wcme_linearised", "oracle"}
    assert not runs.duplicated(["factor", "value", "replicate", "method"]).any()


def test_same_rng_same_study(runs):
    again = robustness.run_study(np.random.default_rng(7), tiny_design())
    pd.testing.assert_frame_equal(runs, again)
    other = robustness.run_study(np.random.default_rng(8), tiny_design(n_seeds=1))
    assert not np.allclose(
        other["rot_error_deg"].to_numpy(), runs[runs["replicate"] == 0]["rot_error_deg"].to_numpy()
    )


def test_oracle_ratio_is_one_and_its_rigid_set_is_exact(runs):
    oracle = runs[runs["method"] == "oracle"]
    np.testing.assert_allclose(oracle["rot_ratio"], 1.0)
    np.testing.assert_allclose(oracle["tran_ratio"], 1.0)
    np.testing.assert_allclose(oracle["rigid_precision"], 1.0)
    assert (oracle["iterations"] == 0).all()


def test_metrics_are_in_range(runs):
    for column in ("rigid_precision", "rigid_recall", "used_fraction", "converged_fraction"):
        assert runs[column].between(0, 1).all(), column
    assert (runs["rot_error_deg"] > 0).all() and (runs["rot_error_max_deg"] >= runs["rot_error_deg"]).all()
    all_points = runs[runs["method"] == "all_points"]
    np.testing.assert_allclose(all_points["rigid_recall"], 1.0)
    np.testing.assert_allclose(all_points["used_fraction"], 1.0)


def test_without_deformation_everything_is_truly_rigid(runs):
    rest = runs[(runs["factor"] == "max_deformation") & (runs["value"] == 0.0)]
    np.testing.assert_allclose(rest["rigid_precision"], 1.0)
    assert rest["rot_error_deformed_deg"].isna().all()


def test_wcme_beats_all_points_at_the_papers_setting(runs):
    paper = runs[(runs["factor"] == "noise") & (runs["value"] == 0.001)]
    error = paper.groupby("method")["rot_error_deg"].median()
    assert error["wcme"] < 0.5 * error["all_points"]


def test_linearised_and_closed_form_agree(runs):
    power = runs[runs["factor"] == "power"].set_index(["value", "replicate", "method"])["rot_error_deg"]
    np.testing.assert_allclose(
        power.xs("wcme", level="method"), power.xs("wcme_linearised", level="method"), rtol=1e-3
    )


def test_summary_medians_and_spread(runs):
    summary = robustness.summarise(runs)
    assert (summary["n_seeds"] == 2).all()
    assert len(summary) == len(runs) // 2
    row = summary[
        (summary["factor"] == "flexible_fraction") & (summary["value"] == 0.3) & (summary["method"] == "wcme")
    ].iloc[0]
    values = runs[
        (runs["factor"] == "flexible_fraction") & (runs["value"] == 0.3) & (runs["method"] == "wcme")
    ]["rot_error_deg"]
    assert row["rot_error_deg_median"] == pytest.approx(values.median())
    assert row["rot_error_deg_min"] == values.min() and row["rot_error_deg_max"] == values.max()
    table = robustness.sweep(summary, "flexible_fraction", "rot_ratio")
    assert list(table.index) == [0.3, 0.6] and table.columns[0] == "wcme"
    with pytest.raises(ValueError, match="factor 'colour' is not in the summary"):
        robustness.sweep(summary, "colour", "rot_ratio")


def made_up_summary(ratios):
    rows = [
        {"factor": "flexible_fraction", "value": value, "method": method, "rot_ratio_median": ratio}
        for method, series in ratios.items()
        for value, ratio in zip((0.1, 0.3, 0.5, 0.8), series, strict=True)
    ]
    return pd.DataFrame(rows)


def test_breakdown_is_where_the_ratio_first_leaves_the_neighbourhood():
    summary = made_up_summary(
        {
            "wcme": (1.2, 1.4, 1.9, 6.0),  # leaves at 0.8
            "lts": (1.5, 2.5, 1.5, 3.0),  # leaves at 0.3 (and comes back once)
            "oracle": (1.0, 1.0, 1.0, 1.0),  # never
            "all_points": (4.0, 8.0, 9.0, 1.9),  # outside from the start
            "predefined": (1.5, 1.9, 2.0, 0.7),  # at the limit is still inside: never
        }
    )
    points = robustness.breakdown_points(summary, neighbourhood=2.0)
    assert points["wcme"] == 0.8 and points["lts"] == 0.3 and points["all_points"] == 0.1
    assert math.isnan(points["oracle"]) and math.isnan(points["predefined"])
    assert robustness.breakdown_points(summary, neighbourhood=7.0)["all_points"] == 0.3
    with pytest.raises(ValueError, match="neighbourhood"):
        robustness.breakdown_points(summary, neighbourhood=0.5)


def test_rigid_set_scores():
    classed = np.array([[True, True, False, False]])
    truth = np.array([[True, False, True, False]])
    assert robustness.rigid_set_scores(classed, truth) == (0.5, 0.5)
    assert robustness.rigid_set_scores(truth, truth) == (1.0, 1.0)
    with pytest.raises(ValueError, match="differ"):
        robustness.rigid_set_scores(classed, truth[:, :3])


def test_predefined_set_is_the_top_rows():
    mesh, flexible = make_model()
    mask = robustness.predefined_mask(mesh, 8)
    assert mask.sum() == 8 * 21
    assert not (mask & flexible).any()
    assert (mask & make_model(flexible_fraction=0.8)[1]).sum() == 2 * 21  # overlaps at 80 %
    with pytest.raises(ValueError, match="top_rows"):
        robustness.predefined_mask(mesh, 40)


def test_rigid_truth_uses_the_tolerance():
    design = tiny_design()
    sequence = robustness.make_study_sequence(
        0, design, flexible_fraction=0.5, noise=0.001, max_deformation=0.02
    )
    strict = robustness.rigid_truth(sequence, 0.0)
    loose = robustness.rigid_truth(sequence, 0.001)
    assert (loose >= strict).all() and loose.sum() > strict.sum()
    assert strict[:, sequence.rigid_mask].all()


@pytest.mark.parametrize(
    "changes, message",
    [
        (dict(n_seeds=0), "n_seeds"),
        (dict(methods=("wcme", "magic")), "magic"),
        (dict(solvers=("newton",)), "newton"),
        (dict(noises=()), "noises is empty"),
        (dict(flexible_fractions=(0.0, 0.5)), "strictly between 0 and 1"),
        (dict(rigid_tolerance=-1.0), "rigid_tolerance"),
    ],
)
def test_bad_designs_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        tiny_design(**changes)


def test_unknown_method_is_named():
    design = tiny_design()
    sequence = robustness.make_study_sequence(
        0, design, flexible_fraction=0.5, noise=0.001, max_deformation=0.02
    )
    with pytest.raises(ValueError, match="method 'magic' is not known"):
        robustness.fit_method("magic", sequence, design)


def test_rounded_keeps_significant_digits():
    table = pd.DataFrame({"a": [0.000123456, 12345.678, 0.0, float("nan")], "b": ["x", "y", "z", "w"]})
    out = robustness.rounded(table, 3)
    assert out["a"].iloc[0] == 0.000123 and out["a"].iloc[1] == 12300.0 and out["a"].iloc[2] == 0.0
    assert math.isnan(out["a"].iloc[3]) and list(out["b"]) == list(table["b"])


def test_full_design_is_larger():
    quick, full = robustness.quick_design(), robustness.full_design()
    assert full.n_sequences > 3 * quick.n_sequences
    assert full.n_frames >= 200 and full.ransac_trials == 200


def test_progress_bar_goes_to_stderr_only_when_asked(capsys):
    design = tiny_design(n_seeds=1, methods=("wcme", "oracle"), powers=(2,))
    robustness.run_study(np.random.default_rng(0), design)
    assert capsys.readouterr().err == ""
    robustness.run_study(np.random.default_rng(0), design, progress=True)
    assert "robustness study" in capsys.readouterr().err
