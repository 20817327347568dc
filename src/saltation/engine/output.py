"""A run as an xarray Dataset: the engine's own variables, every observer's declared ones, and the run's
attributes (docs/output.md lists them all).

Every variable carries its units and long name; the engine's are :data:`CORE_OUTPUTS`, the coordinates
:data:`COORDINATES`, and an observer declares its own (``outputs``, :class:`~saltation.observe.variables.Output`).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..core.errors import SimulationError
from ..kernels import layout
from ..kernels.layout import D
from ..laws.sizes import volume_median
from ..observe.variables import Output, resolve_values

#: the engine's own outputs (the observers add theirs)
CORE_OUTPUTS = (
    Output("grain_diameter", ("grain",), "m", "grain diameter"),
    Output("grain_fixed", ("grain",), "1", "1 for a fixed grain, 0 for a mobile one"),
    Output("d50_bed", (), "m", "median diameter of the mobile grains by volume"),
    Output("mixing_length", ("z_half",), "m", "mixing length on the half nodes at the end of the run"),
    Output("initial_wind_speed", ("z",), "m/s", "wind profile at the start of the coupled run (after Sec. 2.3)"),
)
#: the coordinates of every run
COORDINATES = (
    Output("z", ("z",), "m", "height of the flow-grid nodes above the fixed-row centres"),
    Output("z_half", ("z_half",), "m", "height of the half nodes of the flow grid"),
    Output("grain", ("grain",), "1", "grain index (mobile grains first)"),
    Output("window", ("window",), "1", "averaging window"),
    Output("time", ("time",), "s", "simulated time of the profile records"),
    Output("snapshot", ("snapshot",), "1", "snapshot index"),
)


def check_declarations(observers):
    """Refuse two observers (or an observer and the engine) that declare the same output."""
    declared = {o.name: "the engine" for o in CORE_OUTPUTS}
    for ob in observers:
        for out in getattr(ob, "outputs", ()):
            if out.name in declared:
                raise SimulationError(f"observer {type(ob).__name__} declares the output {out.name!r}, which "
                                      f"{declared[out.name]} writes already; give it another name")
            declared[out.name] = f"observer {type(ob).__name__}"


def variables(sim) -> dict:
    """Every output variable of ``sim``: the engine's own, then each observer's declared ones."""
    nm, n = sim.mobile_count, sim.grain_count  # every grain of the run, those removed at an outflow included
    d = sim.user_rows([D])[0]
    core = {"grain_diameter": d, "grain_fixed": (np.arange(n) >= nm).astype(np.int8),
            "d50_bed": np.array(volume_median(d[:nm]) if nm else np.nan), "mixing_length": sim.state.l.copy()}
    if sim.u_initial is not None:
        core["initial_wind_speed"] = sim.u_initial
    out = resolve_values("Simulation", CORE_OUTPUTS, core)
    for ob in sim.observers:
        got = resolve_values(type(ob).__name__, getattr(ob, "outputs", ()), ob.variables(sim))
        clash = sorted(set(got) & set(out))
        if clash:
            raise SimulationError(f"observer {type(ob).__name__} writes {', '.join(clash)}, which another "
                                  "observer (or the engine) writes already")
        out.update(got)
    return out


def attributes(sim, complete: bool) -> dict:
    """The attributes of the run's Dataset: its state, its numbers, its counters and its wall times."""
    stats = sim.stats
    return {
        "title": "saltation run" if complete else f"saltation run (incomplete: up to t = {sim.time:.6g} s)",
        "complete": int(bool(complete)),
        "simulated_time_s": float(sim.time),
        **sim.metadata,
        "time_step": sim.dt,
        "time_step_units": "s",
        "contact_time_smallest": sim.t_c,
        "stability_limit": sim.dt_limit,
        "shear_velocity": sim.u_star,
        "bed_surface_z": float(sim.z_bed),
        "initial_flow_spinup_time_s": float(sim.spinup_time),
        "initial_flow_residual": float(sim.initial_residual),
        "initial_bed_drag": float(sim.initial_bed_drag),
        **({"initial_flow_note": sim.initial_note} if getattr(sim, "initial_note", None) else {}),
        "steps": int(sim.step),
        "neighbour_rebuilds": int(stats[layout.ST_REBUILDS]),
        "deep_overlaps": int(stats[layout.ST_DEEP]),
        "largest_deep_overlap": float(stats[layout.ST_DEEPMAX]) * 1e-6,
        "wall_time_run_s": float(sim.timings.get("run", np.nan)),
        "wall_time_initial_flow_s": float(sim.timings.get("initial_flow", np.nan)),
        "wall_time_checkpoints_s": float(sim.timings.get("checkpoints", 0.0)),
        "compiled_step": getattr(sim.module, "COMPOSITION_KEY", ""),
        **_outflow_attributes(sim),
        "conventions": "units are SI; see docs/output.md",
    }


def _outflow_attributes(sim) -> dict:
    """With the outflow boundary: its numbers, the mass that left and why the run stopped (engine/outflow.py)."""
    if sim.outflow is None:
        return {}
    return {"x_boundary": "outflow", "outflow_fraction": float(sim.outflow.fraction),
            "outflow_stop": float(sim.outflow.stop), "mobile_mass_initial": sim.mobile_mass0,
            "mobile_mass_initial_units": "kg/m", "grains_removed": int(sim.grain_count - sim.n),
            "stopped_early": sim.stopped}


def dataset(sim, complete: bool = True) -> xr.Dataset:
    """``sim`` as a Dataset: every variable with its units, the metadata and :func:`attributes` as attributes."""
    vs = variables(sim)
    coords = {"z": sim.z.copy(), "z_half": (np.arange(sim.nz) + 0.5) * sim.dz, "grain": np.arange(sim.grain_count),
              "window": np.array(sim.window_names, dtype=object)}
    if "time" in vs:
        coords["time"] = vs.pop("time").data
    if "snapshot_time" in vs:
        coords["snapshot"] = np.arange(len(vs["snapshot_time"].data))
    meta = {c.name: c for c in COORDINATES}
    ds = xr.Dataset({name: (v.dims, v.data, {"units": v.units, "long_name": v.long_name}) for name, v in vs.items()},
                    coords={k: (k, v, meta[k].attrs()) for k, v in coords.items()})
    ds.attrs.update(attributes(sim, complete))
    return ds
