# The checks CI runs before the tests (.ci/run), on every commit: pre-commit install
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff
      - id: ruff-format
  - repo: local
    hooks:
      - id: mypy
        name: mypy (the core's public API)
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
