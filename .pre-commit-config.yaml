# `pre-commit install` once; then every commit runs what `make lint` runs, on the project's own venv
# (make install), so the hooks use the versions pyproject.toml pins.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format
        language: system
        types: [python]
      - id: lint-imports
        name: import contracts
        entry: .venv/bin/lint-imports --no-cache
        language: system
        pass_filenames: false
        types: [python]
