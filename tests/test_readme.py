"""README shows the current claims ledger and names every notebook."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_ledger_is_the_current_one():
    ledger = ROOT / "figures" / "claims.md"
    if not ledger.exists():
        pytest.skip("figures/claims.md has not been written yet (run python3 tasks.py figures)")
    start, end = "<!-- ledger:start -->\n", "<!-- ledger:end -->"
    shown = README[README.index(start) + len(start) : README.index(end)]
    assert shown.strip() == ledger.read_text(encoding="utf-8").strip(), (
        "README's ledger is stale: copy figures/claims.md between the ledger markers"
    )


@pytest.mark.parametrize("notebook", sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb")))
def test_readme_maps_every_notebook(notebook):
    assert f"`{notebook}`" in README, f"README's figure map does not list notebooks/{notebook}"


def _speed_results():
    path = ROOT / "benchmarks" / "results.json"
    if not path.exists():
        pytest.skip("benchmarks/results.json has not been written yet (run python benchmarks/speed.py)")
    return json.loads(path.read_text(encoding="utf-8"))


def test_readme_quotes_the_last_speed_benchmark():
    """README's Speed section quotes benchmarks/results.json: rerun the benchmark, then update both."""
    results = _speed_results()
    speed = results["speed"]
    section = README[README.index("## Speed") :]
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
    assert not missing, f"README's Speed section does not quote the last benchmark: {missing}"
