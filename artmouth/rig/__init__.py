"""The physical world the controller acts on: parameters, models, simulated rig."""

from artmouth.plant.parameters import RigParameters, load_rig_parameters
from artmouth.rig.interface import Rig
from artmouth.rig.simulated import SimulatedRig

__all__ = ["Rig", "RigParameters", "SimulatedRig", "load_rig_parameters"]
