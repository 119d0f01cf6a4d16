"""Every verdict rule of the ledger can fail: fed the alternative its claim excludes, it does not say "holds".

Also: every recorded comparison with the paper is a ledger row or named as not a claim,
and the paper's values recorded beside the measurements are the ledger's.
"""

import math
from pathlib import Path

import pytest

from wcme import claims
from wcme.claims import AboveNoise, AgainstFloor, PassesNeeded, SignTest, Threshold, WithinFactor

ROOT = Path(__file__).resolve().parents[1]
MEASUREMENTS = ROOT / "figures" / "measurements"


def _recorded():
    if not (MEASUREMENTS / "table1_synthetic_errors.json").exists():
        pytest.skip("no recorded measurements yet (run python3 tasks.py figures)")
    from wcme import measurements

    return measurements.load()


# --- the new rules on the alternatives named in their claims --------------------------------


@pytest.mark.parametrize(
    "pairs, verdict",
    [
        ({"cos": (40, 40)}, "not resolved"),  # a tie
        ({"cos": (5, 0)}, "not resolved"),  # all wins, but five pairs cannot reach p < 0.05
        ({"cos": (6, 0)}, "holds"),  # the fewest all-win pairs that can
        ({"cos⁴": (136, 110)}, "not resolved"),  # Fig. 2's loop end against cos⁴: p = 0.11
        ({"cos": (117, 79), "cos⁸": (233, 96)}, "holds"),
        ({"cos": (117, 79), "cos⁴": (136, 110)}, "not resolved"),  # one comparison not significant
        ({"cos": (101, 1899), "cos⁴": (1978, 22)}, "differs"),  # cos beats cos²
        ({}, "not resolved"),
        ({"cos": (0, 0)}, "not resolved"),  # every pair tied
    ],
)
def test_sign_test_needs_significance_against_every_other(pairs, verdict):
    assert SignTest("cos² against the others").verdict(pairs) == verdict


def test_sign_test_p_values():
    assert claims.sign_test_p(136, 110) == pytest.approx(0.111, abs=0.001)
    assert claims.sign_test_p(5, 0) == pytest.approx(0.0625)
    assert claims.sign_test_p(0, 0) == 1.0
    with pytest.raises(ValueError, match="counts"):
        claims.sign_test_p(-1, 3)


def test_wins_losses_ignores_ties():
    assert claims.wins_losses([1.0, 2.0, 3.0, 4.0], [2.0, 1.0, 3.0, 5.0]) == (2, 1)
    with pytest.raises(ValueError, match="same length"):
        claims.wins_losses([1.0], [1.0, 2.0])


def test_above_noise_needs_the_level_above_the_noise_only_levels():
    noise = [0.102 + 0.0001 * k for k in range(39)]  # 0.102 ... 0.1058
    rule = AboveNoise("forehead level")
    assert rule.verdict((0.107, noise)) == "holds"  # above all 39: p = 1/40
    assert rule.verdict((0.104, noise)) == "not resolved"  # inside the noise-only spread
    assert rule.verdict((0.107, noise[:9])) == "not resolved"  # 9 draws cannot give p < 0.05
    assert rule.verdict(None) == "not resolved"
    assert AboveNoise("x", minimum=0.2).verdict((0.107, noise)) == "differs"
    with pytest.raises(ValueError, match="noise-only"):
        rule.verdict((0.1, []))


def test_passes_needed_refuses_one_pass():
    rule = claims.TWO_PASSES
    assert rule.verdict({1: 0.068, 2: 1.7e-6, 3: 8.8e-9}) == "holds"  # the recorded pattern
    # the alternative: one pass already as good, so two are not needed
    assert rule.verdict({1: 1e-6, 2: 1e-7}) == "partly"
    # a one-pass solve reported as the two-pass result
    assert rule.verdict({1: 0.068, 2: 0.068}) == "differs"
    with pytest.raises(ValueError, match="gaps at 1 and 2"):
        rule.verdict({2: 0.0})


def test_against_floor_needs_every_draw_on_one_side():
    rule = AgainstFloor("paper / floor")
    assert rule.verdict((6e-5, [5e-5, 4e-5])) == "holds"
    assert rule.verdict((6e-5, [9.5e-5, 4.1e-5, 3.7e-5])) == "not resolved"  # tran x
    assert rule.verdict((0.012, [0.0248, 0.0239, 0.0263])) == "differs"  # rot x
    with pytest.raises(ValueError, match="at least one"):
        rule.verdict((1.0, []))


# --- every rule of every row, fed the alternative it excludes --------------------------------


def alternatives(rule, paper):
    """Measured values the claim excludes, for which the rule must not say "holds"."""
    if isinstance(rule, WithinFactor):
        return [paper * rule.partly * 1.01, paper / (rule.holds * 1.01), None]
    if isinstance(rule, Threshold):
        # just on the wrong side of the holds limit, and a tie with it when the limit is strict
        beyond = rule.holds * (1.01 if rule.direction == "below" else 0.99)
        values = [beyond - 1e-9 if rule.direction == "above" else beyond + 1e-9, None]
        return values + ([rule.holds] if rule.strict else [])
    if isinstance(rule, SignTest):
        return [{"a": (50, 50)}, {"a": (5, 0)}, {"a": (20, 80), "b": (80, 20)}]
    if isinstance(rule, AboveNoise):
        noise = [0.1 + 0.001 * k for k in range(39)]
        return [(0.1 + 0.0195, noise), (0.2, noise[:5])]
    if isinstance(rule, PassesNeeded):
        return [{rule.passes - 1: 0.0, rule.passes: 0.0}, {rule.passes - 1: 1.0, rule.passes: 1.0}]
    if isinstance(rule, AgainstFloor):
        return [(1.0, [0.5, 2.0]), (1.0, [1.5, 2.0])]
    raise AssertionError(f"no alternative written for {type(rule).__name__}: add one to this test")


def a_holding_value(rule, paper):
    """A measured value for which the rule says "holds" (so it is not a rule that never holds)."""
    if isinstance(rule, WithinFactor):
        return paper
    if isinstance(rule, Threshold):
        return rule.holds * (0.5 if rule.direction == "below" else 2.0) + (
            0 if rule.holds else (-1 if rule.direction == "below" else 1)
        )
    if isinstance(rule, SignTest):
        return {"a": (60, 10)}
    if isinstance(rule, AboveNoise):
        return (max(1.0, rule.minimum), [0.1] * 39)
    if isinstance(rule, PassesNeeded):
        return {rule.passes - 1: 2 * rule.negligible + 1, rule.passes: 0.0}
    if isinstance(rule, AgainstFloor):
        return (2.0, [1.0, 1.5])
    raise AssertionError(f"no holding value written for {type(rule).__name__}: add one to this test")


ALL_ROWS = [*claims.default_claims(), *claims.default_goals()]


@pytest.mark.parametrize("row", ALL_ROWS, ids=[row.label or row.source for row in ALL_ROWS])
def test_every_rule_can_fail_and_can_hold(row):
    paper = None if isinstance(row.paper, str) else row.paper
    for value in alternatives(row.rule, paper):
        assert row.rule.verdict(value, paper) != "holds", (row.label, value)
    assert row.rule.verdict(a_holding_value(row.rule, paper), paper) == "holds", row.label


def test_the_claims_named_alternatives_do_not_hold():
    """The alternatives the ledger's critics named, fed through the rows' own rules."""
    by_label = {row.label: row for row in claims.default_claims()}
    # Fig. 5b: the upper face (forehead, brows, eyes, nose) in place of the forehead
    forehead = by_label["Fig. 5b: the last used are on the forehead"]
    assert forehead.rule.verdict(0.614) != "holds"
    # Fig. 5b: no frame uses every vertex
    assert by_label["Fig. 5b: all vertices sometimes used"].rule.verdict(0) == "differs"
    # Fig. 6: a forehead level the same as the eyes' and nose's, which do not move
    noise = [0.102 + 0.0001 * k for k in range(39)]
    assert by_label["Fig. 6: forehead deforms too"].rule.verdict((0.105, noise)) == "not resolved"
    # Fig. 2: the loop's end with cos⁴ at 136 wins, 110 losses
    cos2 = by_label["Fig. 2: cos² lowest (iteration axis, paired)"]
    assert cos2.rule.verdict({"cos": (117, 79), "cos⁴": (136, 110), "cos⁸": (233, 96)}) == "not resolved"
    # Sec. 2.1: one Gauss-Newton pass reported as two
    passes = by_label["Two Gauss-Newton passes suffice"]
    assert passes.rule.verdict({1: 0.068, 2: 0.068}) != "holds"


# --- nothing left out --------------------------------------------------------------------


def test_every_recorded_comparison_is_a_row_or_named_as_not_a_claim():
    missing = claims.unaccounted_comparisons(_recorded())
    assert not missing, (
        "these recorded comparisons are neither read by a ledger row or goal nor named in "
        f"wcme.claims.NOT_CLAIMS with a reason: {missing}"
    )


def test_a_new_comparison_is_flagged():
    recorded = {"fig04_vertex_counts": {"used_over_paper_ratio": 0.9, "n_vertices": 651}}
    assert claims.unaccounted_comparisons(recorded) == [("fig04_vertex_counts", "used_over_paper_ratio")]


def test_every_not_claim_has_a_reason_and_matches_something():
    recorded = _recorded()
    for notebook_pattern, key_pattern, reason in claims.NOT_CLAIMS:
        assert len(reason) > 20, key_pattern
        import re

        assert any(
            re.fullmatch(notebook_pattern, notebook) and any(re.fullmatch(key_pattern, k) for k in values)
            for notebook, values in recorded.items()
        ), f"NOT_CLAIMS entry ({notebook_pattern}, {key_pattern}) matches no recorded key: remove it"


def test_recorded_paper_values_are_the_ledgers():
    recorded = _recorded()
    table1 = recorded["table1_synthetic_errors"]
    for (column, _, mean, maximum), name in zip(claims.TABLE1, claims.COMPONENT_NAMES):
        assert math.isclose(table1[f"paper_mean_{name}"], mean), column
        assert math.isclose(table1[f"paper_max_{name}"], maximum), column
    by_label = {row.label: row for row in claims.default_claims()}
    k3 = by_label["Fig. 7, error with 3 eigenvectors [mm]"].paper
    k8 = by_label["Fig. 7, error with 8 eigenvectors [mm]"].paper
    for notebook in ("fig07_eigen_reconstruction", "real_animface_markers", "real_grid_speech"):
        assert recorded[notebook]["paper_error_k3_mm"] == k3 and recorded[notebook]["paper_error_k8_mm"] == k8
    assert (
        by_label["Fig. 5a: residual in pauses [mm]"].paper
        == recorded["fig05a_deformation_error"]["paper_pause_residual_mm"]
    )
    assert claims.FIRST_K_BELOW.holds == recorded["fig07_eigen_reconstruction"]["paper_first_k_below"]


def test_goals_are_declared_like_claims_and_kept_apart():
    goal_rows = claims.default_goals()
    assert goal_rows and all(row.kind == claims.GOAL for row in goal_rows)
    assert all(row.kind in claims.KINDS for row in claims.default_claims())
    with pytest.raises(ValueError, match="kind"):
        claims.Claim("x", "Fig. 0", 1.0, "nb", ("x",), lambda v: v["x"], claims.PAPER_NUMBER, kind="other")
    with pytest.raises(ValueError, match="stand-in"):
        claims.Claim(
            "x", "Fig. 0", 1.0, "nb", ("x",), lambda v: v["x"], claims.PAPER_NUMBER, data="real", kind="paper"
        )
