"""The plant as a description: parameters with units and bounds, the valve's flow law, the static model.

Pure computation below the controllers (which take their operating points from it)
and the simulator (which integrates it): ``regulate`` and ``rig`` both import it,
it imports neither.
"""

from artmouth.plant.parameters import RigParameters, load_rig_parameters

__all__ = ["RigParameters", "load_rig_parameters"]
