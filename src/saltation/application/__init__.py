"""The application layer: a Simulation built from a scene (grains, bed preparation, default observers,
threads) and one run-to-file used by the ``saltation run`` command and by campaign members."""
