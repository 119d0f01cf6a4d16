"""``python -m wcme``: the command line (see :mod:`wcme.cli`)."""

from .cli import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
