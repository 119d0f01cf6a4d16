"""README shows the current summary of the ledger, stays short and names every notebook."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_summary_is_the_current_one():
    brief = ROOT / "figures" / "in_brief.md"
    if not brief.exists():
        pytest.skip("figures/in_brief.md has not been written yet (run python3 tasks.py figures)")
    start, end = "<!-- in-brief:start -->\n", "<!-- in-brief:end -->"
    shown = README[README.index(start) + len(start) : README.index(end)]
    assert shown.strip() == brief.read_text(encoding="utf-8").strip(), (
        "README's summary is stale: python3 tasks.py figures copies figures/in_brief.md between "
        "the in-brief markers"
    )


def test_readme_is_short_and_links_the_ledger():
    assert README.count("\n") < 250, "README should read in two minutes: keep it under 250 lines"
    from wcme import claims

    assert f"p < {claims.SIGNIFICANCE:g}" in README, (
        "README's ledger section names another significance level"
    )
    for link in ("figures/claims.md", "figures/goals.md", "docs/method.md", "docs/speed.md", "docs/data.md"):
        assert f"({link}" in README, f"README does not link {link}"


@pytest.mark.parametrize("notebook", sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb")))
def test_readme_maps_every_notebook(notebook):
    assert f"`{notebook}`" in README, f"README's figure map does not list notebooks/{notebook}"


def _speed_results():
    path = ROOT / "benchmarks" / "results.json"
    if not path.exists():
        pytest.skip("benchmarks/results.json has not been written yet (run python benchmarks/speed.py)")
    return json.loads(path.read_text(encoding="utf-8"))


def test_readme_quotes_the_last_speed_benchmark():
    """The speed page quotes benchmarks/results.json: rerun the benchmark, then update both."""
    results = _speed_results()
    speed = results["speed"]
    section = (ROOT / "docs" / "speed.md").read_text(encoding="utf-8")
    methods = speed["methods"]
    default = next(iter(methods))  # the default backend with its default workers
    loop = methods["per-frame loop (numpy SVD)"]
    quoted = [
        f"{methods[default]['frames_per_s']:,.0f} frames/s",
        f"{methods[default]['speed_up_over_per_frame_loop']:.1f}×",
        f"{loop['frames_per_s']:,.0f} frames/s",
    ]
    anderson = [name for name in methods if "anderson" in name and "workers=1" not in name]
    if anderson:
        quoted += [
            f"{methods[anderson[0]]['speed_up_over_per_frame_loop']:.1f}×",
            f"{speed['anderson']['fewer_iterations']:.2f} times fewer",
        ]
    sequence = results.get("sequence")
    if sequence:
        quoted.append(f"{sequence['methods']['wcme.estimate_sequence']['frames_per_s']:,.0f}")
    missing = [text for text in quoted if text not in section]
    assert not missing, f"docs/speed.md does not quote the last benchmark: {missing}"
