"""The method page's defaults are the code's: a changed default fails here until the page says so."""

import inspect
import json
import re
from pathlib import Path

import pytest

import wcme
from wcme import claims, linefit

ROOT = Path(__file__).resolve().parents[1]
PAGE = (ROOT / "docs" / "method.md").read_text(encoding="utf-8")
FLAT = " ".join(PAGE.split())


def _quoted(name):
    found = re.findall(rf"`{name}=([^`]+)`", PAGE)
    assert found, f"docs/method.md does not give {name}="
    return found


@pytest.mark.parametrize("name", ["power", "tol", "max_iterations", "min_rigid", "gauss_newton_iterations"])
def test_estimator_defaults_are_the_codes(name):
    default = inspect.signature(wcme.estimate).parameters[name].default
    for value in _quoted(name):
        assert float(value) == float(default), f"docs/method.md gives {name}={value}; the code {default!r}"


def test_line_fitting_setup_is_the_notebooks():
    recorded = ROOT / "figures" / "measurements" / "fig02_line_fitting.json"
    if not recorded.exists():
        pytest.skip("fig02_line_fitting has not run yet (python3 tasks.py figures)")
    values = json.loads(recorded.read_text(encoding="utf-8"))
    for name in ("n_trials", "n_points", "n_outliers"):
        assert [int(v) for v in _quoted(name)] == [int(values[name])], name
    assert float(_quoted("noise")[0]) == inspect.signature(linefit.make_samples).parameters["noise"].default


def test_the_ledger_section_names_the_levels_the_code_uses():
    assert f"`wcme.claims.SIGNIFICANCE` = {claims.SIGNIFICANCE:g}" in FLAT
    assert f"below {claims.TWO_PASSES.negligible * 100:g} % of the error" in FLAT
    assert f"the smallest p is {claims.sign_test_p(5, 0):g}" in FLAT
    assert all(verdict in FLAT for verdict in claims.VERDICTS)
    colours = {"tab:green": "green", "tab:orange": "orange", "tab:red": "red", "tab:gray": "grey"}
    for verdict, colour in claims.VERDICT_COLORS.items():
        assert f"{verdict} ({colours[colour]})" in FLAT
