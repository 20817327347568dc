"""The engine: the :class:`~saltation.engine.coupler.Coupler` (laws and integrator composed into one
compiled step) and the :class:`~saltation.engine.simulation.Simulation` that advances it, with its
initial flow (Sec. 2.3), observers and failure diagnosis. It knows nothing of scenes or files."""
