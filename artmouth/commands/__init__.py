"""The command line's sub-commands, one module each, thin over the library (the CLI layer).

``protocol`` (list, validate, run), ``files`` (inspect, export, recover), ``analyze``,
``report`` (and ``reproduce``), ``design`` (and ``identify``); :mod:`.oneline` turns user
errors into one ``error:`` line. The top-level group is :mod:`artmouth.cli`.
"""
