"""artmouth: a regulated-pressure artificial mouth for wind-instrument acoustics.

The package is organised along the data flow of a run:
``protocol`` (what to do) -> ``rig`` (the physical world, simulated by default) with
``regulate`` (the controllers) -> ``io`` (MCAP logs) -> ``acoustics`` (analysis)
-> ``report`` (figures).
"""

__version__ = "0.1.0"
