"""The command's help is the reference that ``docs/stabilize.md`` shows ("Every option").

Every help text, metavar, choice list and description a user reads in ``--help`` is on that
page word for word (line breaks aside), for every command, so the page and the command cannot
drift apart. To update the page after changing the command, paste the output of
``COLUMNS=100 python -m wcme [COMMAND] --help`` into its blocks.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import pytest

from wcme import cli

DOCS = Path(__file__).resolve().parents[1] / "docs" / "stabilize.md"
BLOCK = re.compile(r"```text\n\$ python -m wcme (.*?)--help\n(.*?)\n```", re.S)

pytestmark = pytest.mark.skipif(
    sys.version_info[:2] >= (3, 13),
    reason="argparse lays out options otherwise from Python 3.13 on (one metavar per option); "
    "the page shows the layout of Python 3.11 and 3.12",
)


def documented() -> dict[tuple[str, ...], str]:
    """The help blocks of the page, by the command line that prints them."""
    return {tuple(args.split()): text for args, text in BLOCK.findall(DOCS.read_text(encoding="utf-8"))}


def commands() -> list[str]:
    parser = cli.build_parser()
    (subcommands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return list(subcommands.choices)


def help_of(args, capsys, monkeypatch) -> str:
    monkeypatch.setenv("COLUMNS", "100")
    with pytest.raises(SystemExit) as ended:
        cli.build_parser().parse_args([*args, "--help"])
    assert ended.value.code == 0
    return capsys.readouterr().out


def words(text: str) -> str:
    return " ".join(text.split())


def test_the_page_shows_the_help_of_the_program_and_of_every_command():
    assert sorted(documented()) == sorted([(), *((name,) for name in commands())])
    assert commands() == ["stabilize", "info"]


@pytest.mark.parametrize("args", [(), ("stabilize",), ("info",)], ids=["wcme", "stabilize", "info"])
def test_the_help_a_command_prints_is_the_one_on_the_page(args, capsys, monkeypatch):
    assert words(help_of(args, capsys, monkeypatch)) == words(documented()[args])


def test_the_comparison_sees_a_changed_word(capsys, monkeypatch):
    shown = documented()[("stabilize",)]
    assert words(shown.replace("no progress bar", "a progress bar")) != words(
        help_of(("stabilize",), capsys, monkeypatch)
    )
