"""README shows the current claims ledger and names every notebook."""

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
