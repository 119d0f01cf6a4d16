"""The commit checks (.pre-commit-config.yaml) run the environment's pinned tools, offline."""

from __future__ import annotations

import re

import yaml

from wcme.paths import REPO_ROOT

CONFIG = REPO_ROOT / ".pre-commit-config.yaml"


def _pins() -> dict:
    text = (REPO_ROOT / "environment.txt").read_text(encoding="utf-8")
    return {name.lower(): version for name, version in re.findall(r"(?m)^([A-Za-z0-9_.-]+)==(\S+)$", text)}


def test_every_hook_is_local_and_runs_a_tool_of_environment_txt():
    config = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))
    pins = _pins()
    hooks = [hook for repo in config["repos"] for hook in repo["hooks"]]
    assert all(repo["repo"] == "local" for repo in config["repos"])
    assert {hook["id"] for hook in hooks} == {"ruff", "ruff-format", "jupytext-sync"}
    for hook in hooks:
        assert hook["language"] == "system", hook["id"]
        tool = re.fullmatch(r"python -m (\S+) .*", hook["entry"]).group(1)
        assert tool in pins, f"{hook['id']} runs {tool}, which environment.txt does not pin"
    assert "pre_commit" in pins or "pre-commit" in pins


def test_the_versions_the_config_names_are_the_pinned_ones():
    named = dict(re.findall(r"(ruff|jupytext)==(\S+?)[,)]", CONFIG.read_text(encoding="utf-8")))
    pins = _pins()
    assert named and all(pins[tool] == version for tool, version in named.items()), (named, pins)


def test_the_notebook_hook_takes_the_scripts_only():
    config = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))
    (hook,) = [h for repo in config["repos"] for h in repo["hooks"] if h["id"] == "jupytext-sync"]
    pattern = re.compile(hook["files"])
    assert pattern.search("notebooks/claims_ledger.py")
    assert not pattern.search("notebooks/claims_ledger.ipynb") and not pattern.search("wcme/cli.py")
