"""The notebooks' shared cells: tables saved under figures/, versions, the deformation axis."""

from importlib.metadata import version

import matplotlib.collections as mcollections
import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import pandas as pd
import pytest

import wcme
from wcme import paths, plotting, workbook


@pytest.fixture
def repository(tmp_path, monkeypatch):
    """A stand-in repository root, so the tests never write into the real figures/."""
    monkeypatch.setattr(paths, "REPO_ROOT", tmp_path)
    monkeypatch.setattr(paths, "FIGURES", tmp_path / "figures")
    return tmp_path


def test_save_table_writes_the_csv_and_prints_a_repository_path(repository, capsys):
    table = pd.DataFrame({"a": [1.23456789, 2.0], "b": ["x", "y"]})
    assert workbook.save_table(table, "demo", index=False, float_format="%.3g") is None
    assert capsys.readouterr().out == "saved figures/demo.csv\n"
    assert (repository / "figures" / "demo.csv").read_text().splitlines() == ["a,b", "1.23,x", "2,y"]


def test_save_text_and_bad_inputs(repository, capsys):
    workbook.save_text("# ledger\n", "demo")
    assert capsys.readouterr().out == "saved figures/demo.md\n"
    assert (repository / "figures" / "demo.md").read_text() == "# ledger\n"
    with pytest.raises(TypeError, match="pass a pandas DataFrame"):
        workbook.save_table([[1, 2]], "demo")
    with pytest.raises(ValueError, match="plain file stem"):
        workbook.save_table(pd.DataFrame({"a": [1]}), "../demo")


def test_versions_name_the_installed_packages_and_one_workbook_version(capsys):
    found = workbook.versions(("numpy", "no-such-package-here"))
    assert found["numpy"] == version("numpy")
    assert found["no-such-package-here"] == "not installed"
    # The installed metadata takes its version from wcme.__version__ (one source).
    assert found["wcme"] == wcme.__version__ == version("wcme")
    workbook.print_versions()
    line = capsys.readouterr().out
    assert line.startswith("python ") and f"wcme {wcme.__version__}" in line and "\n" == line[-1]


@pytest.mark.parametrize("fill", [True, False])
def test_deformation_axis_draws_on_a_second_axis_in_the_deformation_colour(fill):
    fig, ax = plt.subplots()
    twin = plotting.deformation_axis(ax, [0, 1, 2], [0.0, 2.0, 1.0], ylabel="amp [mm]", fill=fill)
    try:
        assert twin is not ax and twin.get_shared_x_axes().joined(ax, twin)
        assert twin.get_ylabel() == "amp [mm]"
        colour = mcolors.to_rgba(plotting.COLORS["deformation"])
        assert twin.yaxis.label.get_color() == plotting.COLORS["deformation"]
        if fill:
            (shade,) = [c for c in twin.collections if isinstance(c, mcollections.PolyCollection)]
            assert tuple(shade.get_facecolor()[0][:3]) == pytest.approx(colour[:3])
            assert not twin.lines
        else:
            (line,) = twin.lines
            assert list(line.get_ydata()) == [0.0, 2.0, 1.0]
        assert not ax.lines and not ax.collections  # the first axis is left alone
        assert not any(gridline.get_visible() for gridline in twin.get_ygridlines())
    finally:
        plt.close(fig)


def test_rounded_keeps_significant_digits_inside_containers():
    assert workbook.rounded({"a": 1.234567, "b": [0.000123456, 2], "c": "x"}) == {
        "a": 1.235,
        "b": [0.0001235, 2],
        "c": "x",
    }
    assert workbook.rounded((3.14159,), digits=2) == (3.1,)


def test_print_headline_aligns_names_and_rounds(capsys):
    workbook.print_headline({"short": 1.23456, "a_longer_name": {"k": 9.87654}})
    assert capsys.readouterr().out.splitlines() == [
        "short          1.235",
        "a_longer_name  {'k': 9.877}",
    ]
