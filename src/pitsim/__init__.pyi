# The public API of pitsim, declared once: pitsim/__init__.py loads each name on first use
# from this list (lazy_loader.attach_stub), type checkers and the API reference read it here.
# Each name is loaded from the module that defines it, so that `pitsim.Scenario` loads the
# configuration only; the facade pitsim.api re-exports the same objects (tests/test_api.py
# checks that its __all__ is this one and that the objects are the same).
from .api import grid as grid
from .api import monte_carlo as monte_carlo
from .api import reconstruct as reconstruct
from .config import ConfigError as ConfigError
from .config import Scenario as Scenario
from .config import Vehicle as Vehicle
from .config import load_scenario as load_scenario
from .config import load_vehicle as load_vehicle
from .metrics import Metrics as Metrics
from .results import BatchResult as BatchResult
from .results import Contact as Contact
from .results import StudyResult as StudyResult
from .results import open_study as open_study
from .simulation import Result as Result
from .simulation import SimulationError as SimulationError
from .simulation import Track as Track
from .simulation import simulate as simulate
from .simulation import simulate_batch as simulate_batch

__version__: str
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
    "reconstruct",
    "simulate",
    "simulate_batch",
]
