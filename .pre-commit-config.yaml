# Hooks run the project's own tools from the environment (`pip install -e '.[test]'`), so they
# work offline and use the same ruff version as CI.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types: [python]
      - id: quick-tests
        name: quick tests (-m "not slow")
        entry: python -m pytest -q -m "not slow" -x
        language: system
        pass_filenames: false
        stages: [pre-push]
