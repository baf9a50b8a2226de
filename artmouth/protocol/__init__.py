"""What to do: the protocol schema (pydantic), loading with one-line errors, planning and dry-run."""
