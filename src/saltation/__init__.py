"""saltation: wind-blown sand grain by grain (Campmans & Wijnberg 2022).

A discrete element model of polydisperse grains coupled two-way to a 1D
turbulent boundary layer. The public API:

>>> import saltation
>>> scene = saltation.load_scene(overrides=["run.duration=0.01 s"])
>>> scene.tree["grains"]["size"]["sigma_phi"]
0.5
"""

__version__ = "0.1.0"

from .errors import SaltationError, SceneError, SimulationError  # noqa: E402
from .scene import Scene, load_scene  # noqa: E402
from .coupling.coupler import Coupler, Simulation  # noqa: E402
from .dem.state import Grains  # noqa: E402
from .laws.contact import ContactLaw  # noqa: E402
from .laws.drag import DragLaw  # noqa: E402
from .laws.flow import FlowModel  # noqa: E402
from .laws.mixing import MixingLength  # noqa: E402
from .laws.sizes import SizeDistribution  # noqa: E402

__all__ = ["__version__", "load_scene", "Scene", "Simulation", "Coupler", "Grains", "ContactLaw", "DragLaw",
           "FlowModel", "MixingLength", "SizeDistribution", "SaltationError", "SceneError", "SimulationError"]
