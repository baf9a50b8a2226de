"""Periodic regimes of the recorder model by harmonic balance and continuation (issue 31 item 1)."""
