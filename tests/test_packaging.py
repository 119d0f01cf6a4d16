"""An installed copy of the package holds every sub-package, not only the top-level one."""

import fnmatch
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _packages_on_disk() -> list[str]:
    return sorted(
        ".".join(init.parent.relative_to(ROOT).parts) for init in (ROOT / "wcme").rglob("__init__.py")
    )


def _included(name: str, patterns: list[str]) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in patterns)


def test_every_sub_package_is_in_the_distribution():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    patterns = config["packages"]["find"]["include"]
    on_disk = _packages_on_disk()
    assert {"wcme", "wcme.capture", "wcme.studies"} <= set(on_disk)
    missing = [name for name in on_disk if not _included(name, patterns)]
    assert not missing, f"pyproject.toml's packages.find include= leaves out {missing}"


def test_the_rule_sees_a_left_out_package():
    # the check itself: a list naming the top-level package alone misses the sub-packages
    assert not _included("wcme.capture", ["wcme"])
    assert _included("wcme.capture", ["wcme", "wcme.*"])
