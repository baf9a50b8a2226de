# The lint and type gate that .ci/run also runs (configuration in pyproject.toml).
# Local hooks run the tools of the test extra (pip install ".[test]"): nothing is downloaded.
#   pip install pre-commit && pre-commit install      # then every commit is checked
#   pre-commit run --all-files                         # the whole tree
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: mypy
        name: mypy (plant, protocol, engine strict; the rest without errors)
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
      - id: kernel-slots
        name: generated kernel slots are current
        entry: python -m artmouth.kernels.layout --check
        language: system
        files: ^artmouth/kernels/
        pass_filenames: false
