"""The Simulation: one run of a composed step over a grain state, with its observers.

The engine knows no scene and no file. It takes a :class:`~saltation.engine.coupler.Coupler`,
the grains, the run's settings as SI numbers (:class:`RunSettings`) and observers; it
prepares the initial flow (Sec. 2.3), advances the compiled step in chunks between
observer firings, diagnoses a failure (and hands it to ``on_failure``) and returns the run
as an xarray Dataset built from the variables its observers declare. Building one from a
scene is the application layer's job (:func:`saltation.application.build.build_simulation`).

Example
-------
>>> from saltation import load_scene, build_simulation
>>> scene = load_scene(overrides=["grains.count=20", "bed.fixed_count=20", "domain.length=5 mm",
...                               "flow.model=none", "run.duration=1 ms", "bed.cache=false",
...                               "bed.placement_height=5 mm", "run.progress=false",
...                               "bed.max_settle_time=0.5 s", "bed.min_settle_time=0.01 s"])
>>> sim = build_simulation(scene)
>>> ds = sim.run()
>>> round(sim.time, 4), int(ds.sizes["grain"])
(0.001, 40)
"""

from __future__ import annotations

import math
import time as _time

import attrs
import numba
import numpy as np
import xarray as xr

from ..core.errors import SimulationError
from ..kernels import layout
from ..kernels.layout import D, FDA, FDX, OM, VOL, VX, VZ, X, Z
from ..kernels.params import SimParams
from ..kernels.slabs import deposit
from ..kernels.state import ARRAYS, Grains, RunState, user_index
from ..laws.flow import steady_profile
from ..laws.sizes import volume_median
from ..observe.fluxes import FluxAverages
from ..observe.variables import Output, Variable, resolve_values
from .coupler import Coupler


@attrs.frozen
class InitialFlow:
    """How the wind starts (Sec. 2.3, docs/physics.md): ``mode`` steady or published, and its numbers (SI)."""

    mode: str = "steady"
    bed_fraction: float = 0.3
    spinup_steps: int = 300
    time_step: float = 1.0
    tolerance: float = 1e-6
    max_time: float = 1000.0


@attrs.frozen
class RunSettings:
    """The numbers of one run, SI. ``dt`` is decided by the caller (the application checks it against
    the stability limit ``dt_limit`` of a contact of duration ``t_c``)."""

    dt: float
    duration: float
    length: float
    height: float
    dz: float
    nz: int
    gravity: float = 9.81
    fluid_density: float = 1.225
    grain_density: float = 2650.0
    viscosity: float = 1.4e-5
    shear_velocity: float = 0.0
    skin: float = 1e-4
    skin_steps: int = 0
    phi_max: float = 0.95
    flow_every: int = 1
    sample_every: int = 1
    max_overlap: float = math.inf
    max_speed: float = math.inf
    overlap_stop: bool = True
    sort_grains: bool = True
    windows: tuple = (("transient", 0.0, math.inf),)
    initial: InitialFlow = InitialFlow()
    t_c: float = math.nan
    dt_limit: float = math.nan
    seed: int = 0  # the scene's grains.seed: keys the random stream of a stochastic law (kernels.rng)

    def params(self, d_min: float, flow=None) -> SimParams:
        """The compiled step's parameters (reduced gravity ``g (1 - rho_f/rho_p)``, Eq. 1 with Eq. 4)."""
        return SimParams(dt=self.dt, lx=self.length, g=self.gravity * (1.0 - self.fluid_density / self.grain_density),
                         skin=self.skin, dz=self.dz, ztop=self.height, nz=self.nz, phimax=self.phi_max,
                         flowevery=self.flow_every, ustar=self.shear_velocity, nu=self.viscosity,
                         sample=self.sample_every, maxoverlap=self.max_overlap, maxspeed=self.max_speed,
                         dmin=d_min, horizon=self.skin_steps * self.dt, overlapstop=self.overlap_stop,
                         newton=getattr(flow, "stress_form", "mixing-length") == "mixing-length",
                         topfree=getattr(flow, "top_boundary", "stress") == "velocity", sort=self.sort_grains)


#: the authors' bed-surface threshold of the published start (their code; the paper says 0.3)
PUBLISHED_BED_FRACTION = 0.4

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


class Simulation:
    """One run: a coupler's compiled step over a grain state, observers, the initial flow.

    ``metadata`` becomes attributes of the output Dataset (the scene, the
    seed...). ``on_failure(sim, before)`` is called with the state before the
    failing chunk when the run fails, before the error is raised; what it
    returns (a path) is named in the error. ``prepare_flow=False`` skips the
    initial flow of Sec. 2.3 (the wind starts at zero).
    """

    def __init__(self, coupler: Coupler, grains: Grains, settings: RunSettings, observers=(), *,
                 metadata: dict | None = None, prepare_flow: bool = True, on_failure=None, resume: dict | None = None,
                 start_check=None):
        self.coupler = coupler
        self.settings = settings
        self.module = coupler.compile()
        grains = grains.ordered()
        self.grains0 = grains
        self.dt, self.t_c, self.dt_limit = settings.dt, settings.t_c, settings.dt_limit
        self.duration = settings.duration
        self.total_steps = int(round(self.duration / self.dt))
        self.nz, self.dz = settings.nz, settings.dz
        self.z = np.arange(self.nz + 1) * self.dz
        self.u_star = settings.shear_velocity
        G = grains.pack(settings.grain_density, coupler.layout)
        d_min = float(grains.d.min()) if grains.count else 0.0
        self.params = attrs.evolve(settings.params(d_min, coupler.flow),
                                   ranges=numba.get_num_threads() if coupler.parallel else 1)
        self.sp = self.params.pack()
        self.cp, self.dp, self.fp, self.mp = coupler.law_parameters(settings.fluid_density, settings.viscosity,
                                                                     self.u_star, self.dz, seed=settings.seed)
        self.window_names = [w[0] for w in settings.windows]
        windows = np.array([[w[1], w[2]] for w in settings.windows], dtype=float).reshape(-1, 2)
        self.state = RunState.allocate(G, grains.mobile_count, self.nz, windows)
        self.metadata = dict(metadata or {})
        self.on_failure = on_failure
        self.observers = [FluxAverages()] + list(observers)
        self.timings = {}
        self.z_bed = math.nan
        self.spinup_time = 0.0
        self.u_initial = None
        self.initial_residual = math.nan  # of the discrete steady equations at the start, rho_f u*^2/dz
        self.initial_bed_drag = math.nan  # drag of the resting bed on the starting wind, rho_f u*^2
        self._last_good = None
        self._dataset = None  # (step, complete) and the Dataset last built for it
        self._initial_forces(start_check)
        if prepare_flow and resume is None and coupler.flow_kind > 0:
            self.initial_flow()
        if resume is not None:
            self.restore(resume)

    # -- state ------------------------------------------------------------------------
    @property
    def step(self) -> int:
        return self.state.step

    @step.setter
    def step(self, value: int):
        self.state.step = int(value)

    @property
    def time(self) -> float:
        return self.step * self.dt

    @property
    def wind(self) -> np.ndarray:
        return self.state.u

    def args(self) -> tuple:
        """The arguments of every compiled entry point: the state arrays, then the parameter arrays."""
        return (*self.state.args(), self.sp, self.cp, self.dp, self.fp, self.mp)

    def state_arrays(self) -> dict:
        """Everything the next step depends on, plus the records so far (see saltation.io.checkpoint)."""
        st = self.state.checkpoint()
        st["nm"] = np.array(self.nm)
        st["scalars"] = np.array([self.z_bed, self.spinup_time, self.initial_residual, self.initial_bed_drag])
        if self.u_initial is not None:
            st["u_initial"] = self.u_initial
        for k, ob in enumerate(self.observers):
            for name, value in ob.get_state().items():
                st[f"obs{k}_{name}"] = value
        return st

    def restore(self, st: dict):
        """Put a checkpoint's state back (the arrays must match this run's shapes)."""
        self.state.restore(st)
        self.z_bed, self.spinup_time, self.initial_residual, self.initial_bed_drag = (float(v) for v in st["scalars"])
        self.u_initial = st.get("u_initial")
        for k, ob in enumerate(self.observers):
            names = [n[len(f"obs{k}_"):] for n in st if n.startswith(f"obs{k}_")]
            if names:
                ob.set_state({n: st[f"obs{k}_{n}"] for n in names})

    def grains(self) -> Grains:
        """The grains now, in the user's order."""
        return Grains.from_G(self.G, self.nm)

    def user_index(self) -> np.ndarray:
        """For every column of the engine's array ``G``, the grain's index in the user's order (the engine
        renumbers the grains in cell order at each list build, ``run.sort_grains``)."""
        return user_index(self.G)

    def user_rows(self, rows) -> np.ndarray:
        """The rows ``rows`` (indices of ``kernels.layout``) of ``G`` with the grains in the user's order."""
        G = self.G
        out = np.empty((len(rows), self.n))
        out[:, user_index(G)] = G[list(rows)]
        return out

    def volume_fraction(self) -> np.ndarray:
        """Eq. 11 on the flow grid now."""
        Fx = np.zeros(self.nz + 1)
        Phi = np.zeros(self.nz + 1)
        G = self.G
        deposit(G[Z], G[D], G[FDX], G[VOL], self.n, self.params.lx, self.dz, self.nz, Fx, Phi)
        return Phi

    def instantaneous_flux(self) -> float:
        """``sum_i V_i u_x,i / (d_i Lx)`` over the mobile grains [m^2/s]."""
        G, nm = self.G, self.nm
        return float(np.sum(G[VOL, :nm] * G[VX, :nm] / G[D, :nm]) / self.params.lx)

    def kinetic_energy(self) -> float:
        G, nm = self.G, self.nm
        m = G[layout.M, :nm]
        inertia = m * G[D, :nm] ** 2 / 10.0
        return float(0.5 * np.sum(m * (G[VX, :nm] ** 2 + G[VZ, :nm] ** 2)) + 0.5 * np.sum(inertia * G[OM, :nm] ** 2))

    # -- set-up -------------------------------------------------------------------------
    def _initial_forces(self, check=None):
        """Forces at the current state (the list is rebuilt); no drag is pending for the wind afterwards."""
        ok = self.module.forces(*self.args())
        self.G[FDA] = 0.0
        if check is not None:
            check(self)
        if not ok:
            self._fail()

    def bed_surface(self, fraction: float | None = None) -> float:
        """z_b of the paper's steady start (Sec. 2.3): the highest node where Phi exceeds ``fraction``
        (default: the settings' bed fraction) [m]."""
        fraction = self.settings.initial.bed_fraction if fraction is None else fraction
        phi = self.volume_fraction()
        above = np.flatnonzero(phi > fraction)
        return float(self.z[above[-1]]) if above.size else 0.0

    def bed_surface_published(self) -> float:
        """z_b of the authors' published code: walking up from the floor, the first node with Phi <= 0.4 [m]."""
        phi = self.volume_fraction()
        below = np.flatnonzero(phi <= PUBLISHED_BED_FRACTION)
        return float(self.z[below[0]]) if below.size else float(self.z[-1])

    def steady_residual(self) -> tuple[float, float]:
        """(largest momentum residual of the discrete steady Eq. 6 over every node, in rho_f u*^2/dz;
        drag of the grains on the fluid, in rho_f u*^2) for the wind now and the grains at rest."""
        G = self.G
        saved = G[[VX, VZ, OM]].copy()
        G[[VX, VZ, OM]] = 0.0
        worst, bed = self.module.steady_residual(*self.args())
        G[[VX, VZ, OM]] = saved
        stress = self.settings.fluid_density * self.u_star**2
        if stress <= 0.0:
            return math.nan, math.nan
        return float(worst * self.dz / stress), float(bed / stress)

    def initial_flow(self):
        """Sec. 2.3: the particle-free profile over a wall at z_b, then the flow with the grains held fixed.

        ``steady`` (the paper): spin-up with the split implicit drag (``kernels.loops.spinup``) until
        every node's momentum residual of the discrete steady equations is below
        ``initial.tolerance`` rho_f u*^2/dz. ``published`` (the authors' code): z_b where Phi first
        drops to 0.4 from the floor, then ``initial.spinup_steps`` steps of the DEM time step with
        the explicit drag of the coupled scheme.
        """
        init = self.settings.initial
        t0 = _time.perf_counter()
        self.z_bed = self.bed_surface_published() if init.mode == "published" else self.bed_surface()
        u, l = steady_profile(self.nz, self.dz, self.z_bed, self.u_star, self.settings.viscosity, self.coupler.mixing)
        self.state.u[:] = u
        self.state.l[:] = l
        if self.coupler.flow_kind == 2 and self.u_star > 0.0:
            G = self.G
            saved = G[[VX, VZ, OM]].copy()
            G[[VX, VZ, OM]] = 0.0
            if init.mode == "published":
                steps = int(init.spinup_steps)
                self.module.spinup_flow(*self.args(), self.dt, steps, False)
                self.spinup_time = steps * self.dt
            else:
                dt_s = init.time_step
                check = max(1, int(round(0.05 / dt_s)))  # the residual is tested every 0.05 s or every step
                elapsed = 0.0
                exact = self.params.newton  # the residual of steady_residual is the flow model's own
                while True:
                    before = self.state.u.copy()
                    self.module.spinup_flow(*self.args(), dt_s, check, True)
                    elapsed += check * dt_s
                    if exact:
                        residual, _ = self.steady_residual()
                    else:  # rho_f du/dt of the last chunk, the residual of the march's own equations, in
                        # rho_f u*^2/dz
                        change = np.max(np.abs(self.state.u - before)) / (check * dt_s)
                        residual = change * self.dz / self.u_star**2
                    if residual < init.tolerance:
                        break
                    if elapsed > init.max_time:
                        raise SimulationError(
                            f"initial flow not steady after {elapsed:.2f} s of spin-up (momentum residual "
                            f"{residual:.2e} rho_f u*^2/dz > flow.initial.tolerance = {init.tolerance:g}); raise "
                            "flow.initial.max_time or the tolerance")
                self.spinup_time = elapsed
            G[[VX, VZ, OM]] = saved
            self.state.beta[:] = 0.0  # the implicit drag is a spin-up device only: the coupled run is explicit
        self.u_initial = self.state.u.copy()
        if self.coupler.flow_kind == 2 and self.params.newton:
            self.initial_residual, self.initial_bed_drag = self.steady_residual()
        self.timings["initial_flow"] = _time.perf_counter() - t0
        self._initial_forces()

    # -- running ------------------------------------------------------------------------
    def _fail(self):
        """Raise a SimulationError that names the grain, the step, the time and the quantity."""
        st = self.stats
        code = int(st[layout.ST_STATUS])
        i = int(st[layout.ST_GRAIN])
        step = self.step + int(st[layout.ST_STEPS])
        G = self.G
        ids = user_index(G)
        where = (f"grain {ids[i]} (d = {G[D, i] * 1e6:.1f} um) at step {step} (t = {step * self.dt:.6g} s), "
                 f"x = {G[X, i]:.4g} m, z = {G[Z, i]:.4g} m, v = ({G[VX, i]:.4g}, {G[VZ, i]:.4g}) m/s")
        hint = f"try a smaller run.time_step (now {self.dt:.3g} s = {self.dt / self.t_c:.3g} t_c)"
        if code == layout.NOT_FINITE:
            what = f"non-finite state of {where}"
        elif code == layout.OVERLAP:
            j = int(st[layout.ST_OTHER])
            what = (f"overlap beyond run.max_overlap = {self.params.maxoverlap:g} of the contact distance "
                    f"(d_i + d_j)/2 between {where} and grain {ids[j]} (d = {G[D, j] * 1e6:.1f} um)")
            hint = ("the grains are about to pass through each other: the contact is too soft for this impact "
                    "(raise contact.stiffness) or the time step too long; " + hint)
        elif code == layout.BELOW_FLOOR:
            what = f"grain centre below the floor: {where}"
        elif code == layout.TOO_FAST:
            what = f"energy jump: speed above run.max_speed = {self.params.maxspeed:g} m/s of {where}"
        else:  # pragma: no cover
            what = f"status {code} at {where}"
        raise SimulationError(f"{what}; {hint}" + self._failure_note())

    def _failure_note(self) -> str:
        if self.on_failure is None:
            return ""
        try:
            saved = self.on_failure(self, self._last_good or {})
        except Exception:  # the diagnosis must reach the user even when saving it fails
            return ""
        return f"; state saved to {saved}" if saved else ""

    def advance(self, nsteps: int):
        """Advance ``nsteps`` compiled steps (no observers)."""
        done = self.module.run_chunk(nsteps, self.step, *self.args())
        if self.stats[layout.ST_STATUS] != layout.OK:
            self._fail()
        self.step += int(done)

    def _check_reads(self, ob):
        known = {a.name for a in ARRAYS}
        for name in getattr(ob, "reads", ()):
            if name not in known and not hasattr(self, name):
                raise SimulationError(f"observer {type(ob).__name__} reads {name!r}, which is neither a state "
                                      f"array ({', '.join(sorted(known))}) nor an attribute of the Simulation")

    def run(self, duration: float | None = None, max_chunk: int = 50_000) -> xr.Dataset:
        """Run to ``duration`` [s] (default: the settings' duration); returns the output Dataset."""
        if duration is not None:
            self.duration = duration
            self.total_steps = int(round(duration / self.dt))
        t0 = _time.perf_counter()
        declared = {o.name: "the engine" for o in CORE_OUTPUTS}
        for ob in self.observers:
            self._check_reads(ob)
            for out in getattr(ob, "outputs", ()):
                if out.name in declared:
                    raise SimulationError(f"observer {type(ob).__name__} declares the output {out.name!r}, which "
                                          f"{declared[out.name]} writes already; give it another name")
                declared[out.name] = f"observer {type(ob).__name__}"
            ob.attach(self)
        while self.step < self.total_steps:
            nxt = [ob.trigger.next_after(self.step) for ob in self.observers if ob.trigger is not None]
            nxt = [s for s in nxt if s is not None]
            target = min([self.total_steps, self.step + max_chunk] + nxt)
            self._last_good = {"G": self.G.copy(), "u": self.state.u.copy(), "step": np.array(self.step)}
            self.advance(target - self.step)
            u = self.state.u
            if not np.all(np.isfinite(u)):
                j = int(np.flatnonzero(~np.isfinite(u))[0])
                raise SimulationError(f"non-finite wind at node {j} (z = {self.z[j]:.4g} m) by step {self.step} "
                                      f"(t = {self.time:.6g} s); try a smaller run.time_step or flow.update_interval"
                                      + self._failure_note())
            for ob in self.observers:
                if ob.trigger is not None and ob.trigger.next_after(target - 1) == target:
                    ob.fire(self)
        self.timings["run"] = _time.perf_counter() - t0
        for ob in self.observers:
            ob.finish(self)
        return self.dataset()

    # -- output -------------------------------------------------------------------------
    def variables(self) -> dict[str, Variable]:
        """Every output variable: the engine's own, then each observer's declared ones."""
        G, nm, n = self.G, self.nm, self.n
        core = {"grain_diameter": self.user_rows([D])[0], "grain_fixed": (np.arange(n) >= nm).astype(np.int8),
                "d50_bed": np.array(volume_median(G[D, :nm]) if nm else np.nan), "mixing_length": self.state.l.copy()}
        if self.u_initial is not None:
            core["initial_wind_speed"] = self.u_initial
        out = resolve_values("Simulation", CORE_OUTPUTS, core)
        for ob in self.observers:
            got = resolve_values(type(ob).__name__, getattr(ob, "outputs", ()), ob.variables(self))
            clash = sorted(set(got) & set(out))
            if clash:
                raise SimulationError(f"observer {type(ob).__name__} writes {', '.join(clash)}, which another "
                                      "observer (or the engine) writes already")
            out.update(got)
        return out

    def dataset(self, complete: bool = True) -> xr.Dataset:
        """The run as a Dataset: every variable with its units, the metadata as attributes.

        ``complete=False`` marks a Dataset written during the run (at a
        checkpoint): its attribute ``complete`` is 0 and its title says up to
        which time it goes.
        """
        key = (self.step, bool(complete))
        if self._dataset is not None and self._dataset[0] == key:
            return self._dataset[1]
        variables = self.variables()
        coords = {"z": self.z.copy(), "z_half": (np.arange(self.nz) + 0.5) * self.dz, "grain": np.arange(self.n),
                  "window": np.array(self.window_names, dtype=object)}
        if "time" in variables:
            coords["time"] = variables.pop("time").data
        if "snapshot_time" in variables:
            coords["snapshot"] = np.arange(len(variables["snapshot_time"].data))
        meta = {c.name: c for c in COORDINATES}
        ds = xr.Dataset({name: (v.dims, v.data, {"units": v.units, "long_name": v.long_name})
                         for name, v in variables.items()},
                        coords={k: (k, v, meta[k].attrs()) for k, v in coords.items()})
        stats = self.stats
        ds.attrs.update({
            "title": "saltation run" if complete else f"saltation run (incomplete: up to t = {self.time:.6g} s)",
            "complete": int(bool(complete)),
            "simulated_time_s": float(self.time),
            **self.metadata,
            "time_step": self.dt,
            "time_step_units": "s",
            "contact_time_smallest": self.t_c,
            "stability_limit": self.dt_limit,
            "shear_velocity": self.u_star,
            "bed_surface_z": float(self.z_bed),
            "initial_flow_spinup_time_s": float(self.spinup_time),
            "initial_flow_residual": float(self.initial_residual),
            "initial_bed_drag": float(self.initial_bed_drag),
            "steps": int(self.step),
            "neighbour_rebuilds": int(stats[layout.ST_REBUILDS]),
            "deep_overlaps": int(stats[layout.ST_DEEP]),
            "largest_deep_overlap": float(stats[layout.ST_DEEPMAX]) * 1e-6,
            "wall_time_run_s": float(self.timings.get("run", np.nan)),
            "wall_time_initial_flow_s": float(self.timings.get("initial_flow", np.nan)),
            "wall_time_checkpoints_s": float(self.timings.get("checkpoints", 0.0)),
            "compiled_step": getattr(self.module, "COMPOSITION_KEY", ""),
            "conventions": "units are SI; see docs/output.md",
        })
        self._dataset = (key, ds)
        return ds


def _state_property(name):
    return property(lambda self: getattr(self.state, name), doc=f"the state array {name} (kernels.state.ARRAYS)")


for _a in ARRAYS:  # sim.G, sim.u, sim.n ... read the RunState (declared once, in kernels.state)
    setattr(Simulation, _a.name, _state_property(_a.name))
