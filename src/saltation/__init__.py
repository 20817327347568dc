"""saltation: wind-blown sand grain by grain (Campmans & Wijnberg 2022).

A discrete element model of polydisperse grains coupled two-way to a 1D
turbulent boundary layer. The public API:

>>> import saltation
>>> scene = saltation.load_scene(overrides=["run.duration=0.01 s"])
>>> scene.tree["grains"]["size"]["sigma_phi"]
0.5

A scene runs in one call, ``saltation.run_scene(scene)`` (the output
Dataset), or in two, ``sim = saltation.build_simulation(scene)`` then
``sim.run()``; ``saltation.application.runs.run_to_file`` writes the netCDF
with checkpoints, as ``saltation run`` does. The engine itself,
``Simulation(coupler, grains, settings, observers)``, knows no scene.
"""

from .core.version import __version__
from .core.errors import SaltationError, SceneError, SimulationError
from .scene import Scene, load_scene
from .engine.coupler import Coupler
from .engine.settings import RunSettings
from .engine.simulation import Simulation
from .kernels.state import Grains
from .laws.contact import ContactLaw
from .laws.drag import DragLaw
from .laws.flow import FlowModel
from .laws.mixing import MixingLength
from .laws.sizes import SizeDistribution
from .laws.turbulence import TurbulenceModel
from .observe.observers import Observer
from .application.build import build_simulation, run_scene

__all__ = ["__version__", "load_scene", "Scene", "build_simulation", "run_scene", "Simulation", "RunSettings",
           "Coupler", "Grains", "Observer", "ContactLaw", "DragLaw", "FlowModel", "MixingLength",
           "SizeDistribution", "TurbulenceModel", "SaltationError", "SceneError", "SimulationError"]
