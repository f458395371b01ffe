"""pitsim: vehicle dynamics of the Precision Immobilization Technique (PIT).

Implements Zhou, Lu & Peng, "Vehicle dynamics in response to the maneuver of
precision immobilization technique": the pursuer's ramp steering on a bicycle
model (Eqs. 1-2), the 4-DOF vehicle model (Eqs. 3-6), the light-impact collision
model (Eqs. 7-14) and the post-impact motion with successive contacts.

The public API is what ``__all__`` lists (the README and the API reference show it).
"""

from importlib import metadata as _metadata

from pitsim.config import ConfigError, Scenario, Vehicle, load_scenario, load_vehicle
from pitsim.metrics import Metrics
from pitsim.results import BatchResult, Contact, StudyResult, grid, monte_carlo, open_study
from pitsim.simulation import Result, SimulationError, Track, simulate, simulate_batch

__all__ = [
    "BatchResult",
    "ConfigError",
    "Contact",
    "Metrics",
    "Result",
    "Scenario",
    "SimulationError",
    "StudyResult",
    "Track",
    "Vehicle",
    "grid",
    "load_scenario",
    "load_vehicle",
    "monte_carlo",
    "open_study",
    "simulate",
    "simulate_batch",
]
try:
    __version__ = _metadata.version("pitsim")
except _metadata.PackageNotFoundError:  # a source tree that was not installed
    __version__ = "0+unknown"
