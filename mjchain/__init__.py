"""mjchain: universal controllers for 3-D chained nonholonomic systems, checked in physics.

The public API is small; modules are named by concept (`mjchain.transform`,
`mjchain.references`, `mjchain.controllers`, `mjchain.scenario`, `mjchain.modes`, …).
"""

from .api import load_run as load_run
from .api import run as run
from .baselines import Kanayama as Kanayama
from .baselines import Polar as Polar
from .baselines import Switching as Switching
from .controllers import Gains as Gains
from .controllers import UniversalController as UniversalController
from .controllers import control_law as control_law
from .errors import ArgumentError as ArgumentError
from .errors import MjchainError as MjchainError
from .plugin import PLUGIN_API as PLUGIN_API
from .plugin import Pose as Pose
from .plugin import Robot as Robot
from .references import Circle as Circle
from .references import Line as Line
from .references import Point as Point
from .references import Segments as Segments
from .result import ModeResult as ModeResult
from .result import TimeSeries as TimeSeries
from .run_result import RunResult as RunResult
from .scenario import Scenario as Scenario
from .scenario import load_scenario as load_scenario
from .version import __version__ as __version__  # the one source is pyproject.toml
from .yamlsafe import ScenarioError as ScenarioError

__all__ = [
    "PLUGIN_API",
    "ArgumentError",
    "Circle",
    "Gains",
    "Kanayama",
    "Line",
    "MjchainError",
    "ModeResult",
    "Point",
    "Polar",
    "Pose",
    "Robot",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "Segments",
    "Switching",
    "TimeSeries",
    "UniversalController",
    "__version__",
    "control_law",
    "load_run",
    "load_scenario",
    "run",
]
