"""pitsim: vehicle dynamics of the Precision Immobilization Technique (PIT).

Implements Zhou, Lu & Peng, "Vehicle dynamics in response to the maneuver of
precision immobilization technique": the pursuer's ramp steering on a bicycle
model (Eqs. 1-2), the 4-DOF vehicle model (Eqs. 3-6), the light-impact collision
model (Eqs. 7-14) and the post-impact motion with successive contacts.
"""

from importlib import metadata as _metadata

from pitsim.config import Scenario, Vehicle, load_scenario, load_vehicle
from pitsim.simulate import Result, simulate

__all__ = ["Result", "Scenario", "Vehicle", "load_scenario", "load_vehicle", "simulate"]
try:
    __version__ = _metadata.version("pitsim")
except _metadata.PackageNotFoundError:  # a source tree that was not installed
    __version__ = "0+unknown"
