"""Bed preparation (Sec. 2.5): fixed row, random placement, settling, caching.

1. ``bed.fixed_count`` fixed grains of ``bed.fixed_diameter`` with centres at
   z = 0 (or each raised by a random height up to ``bed.fixed_jitter``), evenly spaced over the periodic
   length.
2. ``grains.count`` mobile grains with sizes from ``grains.size``, placed at
   random without overlap above the fixed row and below
   ``bed.placement_height`` (largest first; a sample that cannot be placed is
   refused).
3. Settling in still air (``flow.model = "none"``, the scene's contact and
   drag laws; with ``bed.medium = "vacuum"`` no drag), velocity Verlet with a time step of 0.05 t_c of the smallest grain, one thread) until **no
   mobile grain moves faster than ``bed.rest_speed``** (default 1 mm/s),
   tested every 10 ms after ``bed.min_settle_time``; after
   ``bed.max_settle_time`` without rest the preparation fails. The bed starts
   at rest (velocities zeroed) unless ``bed.keep_velocities``.

The settled bed depends only on the *sample* (its key: sizes, seed, counts,
densities, domain length, gravity, fluid, contact and drag laws, the
settling settings), not on the wind or the run settings, so one bed serves
all Shields numbers of a sigma_phi, as in the paper. Beds are looked up in
the package data (``saltation/data/beds``) and then in the user cache
(``$SALTATION_CACHE/beds``), and stored in the user cache after settling.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib
import inspect
import json
import math
import pkgutil
import sys
import time as _time
from importlib import resources
from pathlib import Path

import attrs
import numpy as np

from ..core.errors import SceneError, SimulationError
from ..core.paths import cache_dir
from ..core.version import __version__
from ..engine.coupler import Coupler
from ..engine.settings import RunSettings
from ..engine.simulation import Simulation
from ..io.bedfile import read_bed, write_bed
from ..io.grainfile import read_grain_file
from ..kernels.integrators import VelocityVerlet
from ..kernels.layout import VX, VZ
from ..kernels.state import Grains
from ..laws.drag import NoDrag
from ..laws.flow import NoFlow
from ..laws.slots import SLOTS
from .compose import checked_time_step, coupler_for, settings_for

#: Scene keys that define a bed sample (its cache key).
SAMPLE_KEYS = ("domain.length", "domain.gravity", "fluid.density", "fluid.viscosity", "grains.count",
               "grains.density", "grains.seed", "bed.fixed_count", "bed.fixed_diameter", "bed.placement_height",
               "bed.rest_speed", "bed.min_settle_time", "bed.max_settle_time", "bed.medium", "bed.keep_velocities")
#: Sample keys whose default (0) means what every sample meant before they existed: in the key only when set.
SAMPLE_KEYS_IF_SET = ("bed.fixed_jitter",)

#: how a bed settles (step 3): a fixed fraction of the smallest contact time, velocity Verlet, a fixed list
#: skin (it orders the force sums), one thread: the settling numerics are part of the sample, not of the run
SETTLING_TIME_STEP = ("fraction", 0.05)
SETTLING_SKIN = 1e-4


#: The modules whose code settles a bed (with every module of the kernel and law layers): a change in
#: any of them gives every bed a new key, so a cached or shipped bed made by other code is not used.
SETTLING_MODULES = ("saltation.application.bed", "saltation.application.compose", "saltation.engine.coupler",
                    "saltation.engine.simulation", "saltation.engine.settings")
SETTLING_PACKAGES = ("saltation.kernels", "saltation.laws")


def _code_of(module) -> str:
    """The module's code without comments, formatting or docstrings (what changes what it computes)."""
    tree = ast.parse(inspect.getsource(module))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(getattr(body[0], "value", None), ast.Constant) and isinstance(body[0].value.value, str):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


@functools.cache
def settling_code() -> str:
    """Digest of the code that settles a bed: the package version, :data:`SETTLING_MODULES` and every module
    of :data:`SETTLING_PACKAGES` (docstrings and comments left out)."""
    names = set(SETTLING_MODULES)
    for pkg in SETTLING_PACKAGES:
        mod = importlib.import_module(pkg)
        names.update(f"{pkg}.{m.name}" for m in pkgutil.iter_modules(mod.__path__))
    text = __version__ + "".join(f"\0{name}\0{_code_of(importlib.import_module(name))}" for name in sorted(names))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def sample_key(scene) -> str:
    """Hash of everything that defines the settled bed: the scene values that make the sample (SI values,
    12 significant digits) and the code that settles it (:func:`settling_code`)."""
    def norm(v):
        if isinstance(v, float):
            return float(f"{v:.12g}")
        if isinstance(v, tuple):
            return [norm(x) for x in v]
        return v

    items = {k: norm(scene.si[k]) for k in SAMPLE_KEYS}
    for k in SAMPLE_KEYS_IF_SET:  # keys added later: in the key only where they change the sample
        if scene.si[k]:
            items[k] = norm(scene.si[k])
    for slot in SLOTS:  # the laws that shape the bed (the slots marked sample): their names and parameters
        if not slot.sample:
            continue
        sec = slot.section
        for k, v in sorted(scene.si.items()):
            if k.startswith(sec + "."):
                items[k] = norm(v)
        items[slot.scene_key] = _lookup(scene.tree, sec)[slot.name_key]
    items["grains.rotation"] = scene.tree["grains"]["rotation"]
    items["contact.floor"] = scene.tree["contact"]["floor"]
    items["settling_code"] = settling_code()
    text = json.dumps(items, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _lookup(tree, dotted):
    node = tree
    for part in dotted.split("."):
        node = node[part]
    return node


def fixed_row(count: int, d: float, Lx: float, jitter: float = 0.0, rng=None) -> Grains:
    """The fixed grains: centres evenly spaced over [0, Lx), at z = 0, or with ``jitter`` > 0 each raised by a
    height drawn uniformly from [0, jitter] by ``rng`` (``bed.fixed_jitter``: a rough bottom row)."""
    x = (np.arange(count) + 0.5) * Lx / max(count, 1)
    z = np.zeros(count) if jitter <= 0.0 else rng.uniform(0.0, jitter, count)
    zero = np.zeros(count)
    return Grains(x, z, np.full(count, d), zero.copy(), zero.copy(), zero.copy(), np.ones(count, bool))


def place_random(d, Lx, z_low, z_high, rng, key="grains.count", max_tries=20000) -> tuple[np.ndarray, np.ndarray]:
    """Random sequential placement of circles of diameters ``d`` without overlap (periodic x).

    Centres lie in ``[z_low + d/2, z_high - d/2]``. Largest grains first.
    """
    n = d.size
    x = np.empty(n)
    z = np.empty(n)
    area = float(np.sum(np.pi * d**2 / 4))
    avail = Lx * (z_high - z_low)
    if n and area > 0.45 * avail:
        raise SceneError(key, n, f"cannot place these grains: their area {area:.3g} m^2 exceeds 45 % of the "
                                 f"placement region {avail:.3g} m^2; raise bed.placement_height")
    order = np.argsort(-d, kind="stable")
    placed = 0
    px = np.empty(n)
    pz = np.empty(n)
    pr = np.empty(n)
    for i in order:
        r = 0.5 * d[i]
        lo, hi = z_low + r, z_high - r
        if hi < lo:
            raise SceneError("bed.placement_height", f"{z_high} m", f"expected room for a grain of {d[i]:.3g} m")
        for _ in range(max_tries):
            xi = rng.uniform(0.0, Lx)
            zi = rng.uniform(lo, hi)
            dx = px[:placed] - xi
            dx -= Lx * np.round(dx / Lx)
            dz = pz[:placed] - zi
            if not np.any(dx * dx + dz * dz < (pr[:placed] + r) ** 2):
                break
        else:
            raise SceneError(key, n, "cannot place the grains without overlap; raise bed.placement_height")
        px[placed], pz[placed], pr[placed] = xi, zi, r
        x[i], z[i] = xi, zi
        placed += 1
    return x, z


def smallest_diameter(scene) -> float:
    """The smallest diameter [m] a generated bed of the scene will hold, fixed grains included (what sets
    the time step); nan without grains."""
    d = sample_diameters(scene)
    sizes = list(d)
    if scene.si["bed.fixed_count"]:
        sizes.append(scene.si["bed.fixed_diameter"])
    return float(min(sizes)) if sizes else math.nan


def refuse_unstable_time_step(scene, contact=None):
    """Refuse an unstable ``run.time_step`` for the bed a scene would generate, before settling it
    (a SceneError); nothing for a scene with a grain file or without grains."""
    if scene.grain_file() is not None:
        return
    d_min = smallest_diameter(scene)
    if math.isfinite(d_min):
        checked_time_step(scene, contact or scene.laws["contact"], d_min)


def _streams(seed: int):
    """The two random streams of a bed seed: the size draw, then the placement."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(2)]


def _jitter_stream(seed: int):
    """The third random stream of a bed seed: the fixed row's heights (``bed.fixed_jitter``); the first two
    (:func:`_streams`) are the same with or without it."""
    return np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(3)[2])


def sample_diameters(scene) -> np.ndarray:
    """The mobile grains' diameters [m] of the scene's sample (the first random stream of the seed).

    The draw is memoised per (size law, count, seed) (a law is a frozen value): a campaign asks for each
    member's smallest diameter, and the portable powers of a draw take tens of milliseconds."""
    law, count, seed = scene.laws["size"], int(scene.si["grains.count"]), int(scene.si["grains.seed"])
    try:
        d = _drawn_diameters(law, count, seed)
    except TypeError:  # a user's law that is not hashable: drawn every time
        d = _draw_diameters(law, count, seed)
    d = d.copy()
    if d.size and not np.all(np.isfinite(d) & (d > 0)):
        raise SceneError("grains.size", scene.tree["grains"]["size"], "expected positive diameters")
    return d


def _draw_diameters(law, count: int, seed: int) -> np.ndarray:
    return np.asarray(law.sample(count, _streams(seed)[0]), dtype=float)


_drawn_diameters = functools.lru_cache(maxsize=256)(_draw_diameters)


def unsettled_sample(scene) -> Grains:
    """Fixed row plus randomly placed mobile grains (steps 1–2), reproducible from ``grains.seed``."""
    si = scene.si
    d = sample_diameters(scene)
    place_rng = _streams(scene.si["grains.seed"])[1]
    Lx = si["domain.length"]
    dfix = si["bed.fixed_diameter"]
    nfix = int(si["bed.fixed_count"])
    if nfix and nfix * dfix > Lx * (1 + 1e-9):
        raise SceneError("bed.fixed_count", nfix, f"expected at most {int(Lx / dfix)} fixed grains of "
                                                  f"{dfix:.3g} m in domain.length = {Lx:.3g} m")
    jitter = si["bed.fixed_jitter"] if nfix else 0.0
    x, z = place_random(d, Lx, 0.5 * dfix + jitter if nfix else 0.0, si["bed.placement_height"], place_rng)
    zero = np.zeros(d.size)
    mobile = Grains(x, z, d, zero.copy(), zero.copy(), zero.copy(), np.zeros(d.size, bool))
    fixed = fixed_row(nfix, dfix, Lx, jitter, _jitter_stream(si["grains.seed"]) if jitter > 0.0 else None)
    return Grains(*(np.concatenate([getattr(mobile, c), getattr(fixed, c)]) for c in
                    ("x", "z", "d", "vx", "vz", "omega", "fixed")))


def settling_coupler(scene) -> Coupler:
    """The composition a bed settles with: the laws of the slots that shape the bed (contact, drag; none for
    ``bed.medium = "vacuum"``), every other slot's default law, no flow, velocity Verlet, one thread, no
    sleeping grains."""
    laws = {s.name: scene.laws[s.name] if s.sample else s.default() for s in SLOTS}
    laws["flow"] = NoFlow()
    if scene.tree["bed"]["medium"] == "vacuum":
        laws["drag"] = NoDrag()
    return coupler_for(scene, threads=1, laws=laws, integrator=VelocityVerlet, sleep=False)


def settling_settings(scene, d_min: float) -> RunSettings:
    """The run settings a bed settles with: the scene's, with the settling time step and skin, in still air,
    without sleeping grains."""
    settings = settings_for(scene, d_min, time_step_choice=SETTLING_TIME_STEP)
    return attrs.evolve(settings, skin=SETTLING_SKIN, shear_velocity=0.0, sleep=None)


def settle(scene, grains: Grains, progress: bool = True) -> tuple[Grains, float]:
    """Step 3: settle in still air (``bed.medium``: or in vacuum, no drag) until at rest; returns the bed and the
    settling time [s]. The velocities are zeroed unless ``bed.keep_velocities``."""
    d_min = float(grains.d.min()) if grains.count else scene.si["bed.fixed_diameter"]
    sim = Simulation(settling_coupler(scene), grains, settling_settings(scene, d_min), observers=[],
                     prepare_flow=False)
    si = scene.si
    chunk = max(1, int(round(0.01 / sim.dt)))
    tmin, tmax, vrest = si["bed.min_settle_time"], si["bed.max_settle_time"], si["bed.rest_speed"]
    t0 = _time.perf_counter()
    while True:
        sim.advance(chunk)
        vmax = float(np.max(np.hypot(sim.G[VX, :sim.nm], sim.G[VZ, :sim.nm]), initial=0.0))
        if progress:
            sys.stderr.write(f"\rsettling bed: t = {sim.time:.2f} s  max speed {vmax:.2e} m/s "
                             f"(rest below {vrest:.1e})  wall {_time.perf_counter() - t0:.0f} s   ")
            sys.stderr.flush()
        if sim.time >= tmin and vmax < vrest:
            break
        if sim.time > tmax:
            raise SimulationError(f"bed not at rest after bed.max_settle_time = {tmax} s (max speed {vmax:.3g} m/s "
                                  f"> bed.rest_speed = {vrest:.3g} m/s)")
    if progress:
        sys.stderr.write("\n")
    g = sim.grains()
    if not scene.tree["bed"]["keep_velocities"]:
        g.vx[:] = 0.0
        g.vz[:] = 0.0
        g.omega[:] = 0.0
    return g, sim.time


def cache_paths(key: str):
    pkg = resources.files("saltation") / "data" / "beds" / f"{key}.nc"
    user = cache_dir() / "beds" / f"{key}.nc"
    return Path(str(pkg)), user


def prepare_bed(scene, progress: bool = True) -> tuple[Grains, dict]:
    """Generate and settle the bed of a scene (no cache); returns (grains, info)."""
    t0 = _time.perf_counter()
    g = unsettled_sample(scene)
    g, t_settle = settle(scene, g, progress=progress)
    info = {"sample_key": sample_key(scene), "settling_code": settling_code(), "settle_time_s": t_settle, "rest_speed_m_per_s":
            scene.si["bed.rest_speed"], "wall_time_s": _time.perf_counter() - t0}
    return g, info


def bed_for_scene(scene, progress: bool | None = None) -> Grains:
    """The grains a run starts from: ``grains.file``, a cached bed, or a freshly settled one."""
    f = scene.grain_file()
    if f is not None:
        return read_grain_file(f)
    progress = scene.tree["run"]["progress"] if progress is None else progress
    key = sample_key(scene)
    if scene.tree["bed"]["cache"]:
        for path in cache_paths(key):
            if path.exists():
                return read_bed(path)
    g, info = prepare_bed(scene, progress=progress)
    if scene.tree["bed"]["cache"]:
        user = cache_paths(key)[1]
        user.parent.mkdir(parents=True, exist_ok=True)
        write_bed(user, g, scene, info)
    return g
