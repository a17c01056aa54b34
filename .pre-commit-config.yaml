# pre-commit install  — then ruff and mypy run on every commit, as .ci/run runs them.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff
      - id: ruff-format
  - repo: local
    hooks:
      - id: mypy
        name: mypy
        entry: python .ci/mypy.py
        language: system
        pass_filenames: false
        types: [python]
