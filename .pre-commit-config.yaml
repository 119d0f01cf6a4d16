# Checks run on every commit: `pre-commit install` once (pre-commit is pinned in
# environment.txt), then `git commit` runs them on the staged files; `pre-commit run
# --all-files` runs them on everything.
#
# Every hook is `repo: local` with `language: system`: it runs `python -m TOOL` with the
# project's virtual environment active (`. .venv/bin/activate`; any `python3 tasks.py` job
# makes .venv), so the hook's version is the one pinned in environment.txt (ruff==0.17.5,
# jupytext==1.19.7) and committing never downloads anything. Outside the environment the
# hooks stop with "No module named ruff".
minimum_pre_commit_version: "4.0.0"
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check (environment.txt's ruff)
        entry: python -m ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: ruff-format
        name: ruff format (environment.txt's ruff)
        entry: python -m ruff format --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      # The py:percent script is the source: its code goes into the paired .ipynb (outputs
      # kept), as `python3 tasks.py figures` does before executing; the script is not rewritten.
      - id: jupytext-sync
        name: jupytext sync of notebooks/*.py into their .ipynb (environment.txt's jupytext)
        entry: python -m jupytext --quiet --to ipynb --update
        language: system
        files: ^notebooks/[^/]+\.py$
        require_serial: true
