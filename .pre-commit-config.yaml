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
      - id: wire-format
        name: the generated wire format (C headers, wire.py block, docs tables) is current
        entry: python -m artmouth.firmware.wire_gen --check
        language: system
        files: ^(artmouth/firmware/wire|artmouth/kernels/law\.py|firmware/src/|docs/wire-protocol\.md)
        pass_filenames: false
