"""The output contract: one self-describing netCDF file per run (see docs/output.md).

The engine returns a run as an xarray Dataset whose every variable carries the ``units`` and
``long_name`` its observer declared; the application adds the resolved scene as TOML, the package
version and the seed as attributes. :data:`VARIABLES` is the table of every built-in output
variable, assembled from those declarations (it is what docs/output.md documents).
:func:`write_dataset` writes to a temporary name and renames, so a file with the final name is
always complete; :class:`NetCDFWriter` is the observer that writes a run's file when it ends.
"""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from ..core.atomic import replacing
from ..engine.output import COORDINATES, CORE_OUTPUTS
from ..observe.fluxes import FluxAverages
from ..observe.observers import BUILTIN_OBSERVERS, Observer


def _table() -> dict[str, tuple[str, str]]:
    table = {}
    for group in (COORDINATES, CORE_OUTPUTS, FluxAverages.outputs,
                  *(cls.outputs for cls in BUILTIN_OBSERVERS)):
        for out in group:
            table.setdefault(out.name, (out.units, out.long_name))
    return table


#: name -> (units, long_name) of every variable and coordinate the built-in observers and the engine write
VARIABLES = _table()


def write_dataset(ds: xr.Dataset, path) -> Path:
    """Write atomically (:func:`saltation.core.atomic.replacing`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
    return path


class NetCDFWriter(Observer):
    """Writes the run's Dataset to ``path`` when the run ends (and, through :meth:`write_partial`, at
    checkpoints with ``complete = 0``). ``dataset`` holds the last Dataset written."""

    name = "netcdf"

    def __init__(self, path):
        self.path = Path(path)
        self.dataset = None

    def fire(self, sim):  # pragma: no cover - no trigger
        pass

    def write_partial(self, sim):
        write_dataset(sim.dataset(complete=False), self.path)

    def finish(self, sim):
        self.dataset = sim.dataset()
        write_dataset(self.dataset, self.path)
