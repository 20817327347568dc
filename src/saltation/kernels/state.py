"""The state of a run, declared once: :class:`Grains` (the user's arrays) and :class:`RunState` (the engine's).

:class:`Grains` is the plain, user-facing form (SI numpy arrays, one entry
per grain, mobile grains first). The engine packs it into one float64 array
``G[row, grain]`` (rows in :mod:`saltation.kernels.layout`) with the masses
``m = rho_p pi d^3 / 6`` and inertias ``I = m d^2 / 10`` of 3D spheres
(Sec. 2.1).

:data:`ARRAYS` declares every array of the compiled step in the order the
entry points take them. The code generator writes the signatures of
``run_chunk`` and the other entry points from it, the warm-up allocates it
at a toy size, and checkpoints save and restore the arrays it marks, so a new
array is one line here.

The rows of ``G`` are :func:`padded_columns` apart in memory, not ``n``: the
compiled step gets the whole padded array, Python code the view ``G[:, :n]``
(``RunState.G``). Rows a power-of-two multiple of 4 KiB apart (``n`` = 25,600
grains: 200 KiB) fall into the same sets of the caches, and a pass that reads
a grain's 19 rows at once evicts its own lines (docs/performance.md, The row
stride).

Example
-------
>>> import numpy as np
>>> from saltation.kernels.state import Grains, RunState, ARRAYS
>>> g = Grains(np.array([0.0, 1e-3]), np.zeros(2), np.full(2, 2e-4), np.zeros(2), np.zeros(2),
...            np.zeros(2), np.array([False, True]))
>>> st = RunState.allocate(g.pack(2650.0), nm=1, nz=4, windows=np.array([[0.0, 1.0]]))
>>> st.G.shape, st.u.shape, st.Qz.shape
((19, 2), (5,), (1, 1, 5))
>>> [a.name for a in ARRAYS][:3]
['G', 'n', 'nm']
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba.typed import List

from . import layout
from .layout import GrainLayout


def sphere_volume(d) -> np.ndarray:
    """Volumes [m^3] of spheres of diameters ``d`` [m]: ``pi / 6 * d^3`` (Sec. 2.1), the same bits on every machine.

    The cube is the C library's ``pow(d, 3)``, element by element (``math.pow``). numpy's ``d**3`` dispatches, on
    a CPU with AVX-512, to a SIMD power whose last bit differs from ``pow`` for 3-5 % of diameters, while on
    AVX2 it calls ``pow`` itself; a settling bed is chaotic in the masses, so those bits moved the beds by
    millimetres (docs/reproduction.md, "Bit for bit, and where not"). ``math.pow`` gives the AVX2 bits everywhere.

    >>> float(sphere_volume(np.array([2e-4]))[0]) == math.pi / 6.0 * math.pow(2e-4, 3.0)
    True
    """
    d = np.asarray(d, dtype=float)
    cube = np.fromiter((math.pow(x, 3.0) for x in d.ravel().tolist()), dtype=float, count=d.size)
    return math.pi / 6.0 * cube.reshape(d.shape)

COLUMNS = ("x", "z", "d", "vx", "vz", "omega", "fixed")


@attrs.define
class Grains:
    """Grain arrays in SI units; ``fixed`` grains never move."""

    x: np.ndarray
    z: np.ndarray
    d: np.ndarray
    vx: np.ndarray
    vz: np.ndarray
    omega: np.ndarray
    fixed: np.ndarray

    @property
    def count(self) -> int:
        return int(self.d.size)

    @property
    def mobile_count(self) -> int:
        return int(np.count_nonzero(~self.fixed))

    def ordered(self) -> "Grains":
        """Mobile grains first (stable order), as the engine requires."""
        order = np.argsort(self.fixed, kind="stable")
        return Grains(*(getattr(self, c)[order] for c in COLUMNS))

    def copy(self) -> "Grains":
        return Grains(*(np.array(getattr(self, c)) for c in COLUMNS))

    @classmethod
    def from_G(cls, G, nm):
        """The grains of an engine array, in the user's order (row ID); the grains of index ``nm`` on (in the
        user's order) are the fixed ones. ``G`` may hold some of the run's grains only (after an outflow
        boundary removed some, engine/outflow.py): they come in the order of their indices."""
        G = in_user_order(G)
        fixed = G[layout.ID] >= nm
        return cls(G[layout.X].copy(), G[layout.Z].copy(), G[layout.D].copy(), G[layout.VX].copy(),
                   G[layout.VZ].copy(), G[layout.OM].copy(), fixed)

    def pack(self, rho_p: float, grain_layout: GrainLayout | None = None) -> np.ndarray:
        """The engine's ``G`` array (mobile grains first), with the rows of ``grain_layout``."""
        lay = grain_layout or GrainLayout()
        g = self.ordered()
        n = g.count
        G = np.zeros((lay.nrows, n))
        G[layout.X] = g.x
        G[layout.Z] = g.z
        G[layout.VX] = np.where(g.fixed, 0.0, g.vx)
        G[layout.VZ] = np.where(g.fixed, 0.0, g.vz)
        G[layout.OM] = np.where(g.fixed, 0.0, g.omega)
        G[layout.D] = g.d
        vol = sphere_volume(g.d)
        m = rho_p * vol
        G[layout.VOL] = vol
        G[layout.M] = m
        G[layout.INV_M] = np.where(g.fixed, 0.0, 1.0 / m)
        G[layout.INV_I] = np.where(g.fixed, 0.0, 10.0 / (m * g.d**2))
        G[layout.XREF] = g.x
        G[layout.ZREF] = g.z + 1e6  # a displacement that forces a list build before the first force evaluation
        G[layout.ID] = np.arange(n)
        for row, value in lay.initial_values().items():
            G[row] = value
        for row, value in lay.initial_fixed_values().items():
            G[row, g.fixed] = value
        return G


def in_user_order(G: np.ndarray) -> np.ndarray:
    """A copy of the engine's grain array ``G`` (or of some of its rows, the ID row last given as ``G``)
    with its columns in the user's order: sorted by row ID (with every grain of the run, column ``G[ID, k]``
    of the result is column ``k`` of ``G``)."""
    G = np.asarray(G)
    return G[:, np.argsort(G[layout.ID], kind="stable")]


def user_index(G: np.ndarray) -> np.ndarray:
    """For every engine column, the grain's index in the user's order (row ID as integers)."""
    return np.asarray(G[layout.ID]).astype(np.int64)


@attrs.frozen
class Array:
    """One argument of the compiled entry points.

    ``shape`` names sizes (``rows n nm n1 nz nz1 w work nstats``: n1 = n + 1,
    nz1 = nz + 1); kind ``scalar`` is an int, ``list`` the typed list of the
    Verlet list; ``checkpoint`` marks what a restart needs.
    """

    name: str
    shape: tuple
    dtype: str = "float64"
    kind: str = "array"
    checkpoint: bool = False
    doc: str = ""


#: every array of the compiled step, in argument order (after ``nsteps, step0``, before the parameters)
ARRAYS = (
    Array("G", ("rows", "n"), checkpoint=True, doc="grain state G[row, grain] (kernels.layout)"),
    Array("n", (), "int64", "scalar", doc="number of grains"),
    Array("nm", (), "int64", "scalar", doc="number of mobile grains (they come first)"),
    Array("start", ("n1",), "int64", checkpoint=True, doc="Verlet list: start[i] .. start[i+1] index nbl[0]"),
    Array("nbl", (), "int64", "list", checkpoint=True, doc="the Verlet list (a one-array typed list, grown in place)"),
    Array("u", ("nz1",), checkpoint=True, doc="wind speed on the nodes [m/s]"),
    Array("l", ("nz",), checkpoint=True, doc="mixing length on the half nodes [m]"),
    Array("Fx", ("nz1",), doc="Eq. 10 drag per node (scratch) [N/m^3 dz]"),
    Array("Phi", ("nz1",), doc="Eq. 11 volume fraction per node (scratch)"),
    Array("Fd", ("nz1",), doc="body force of the grains on the fluid [N/m^3] (scratch)"),
    Array("beta", ("nz1",), doc="implicit drag coefficient [kg/m^3/s] (spin-up only; zero in the run)"),
    Array("work", ("work", "nz1"), doc="flow-solver scratch"),
    Array("windows", ("w", 2), doc="averaging windows [start, end) [s]"),
    Array("wtime", ("w",), checkpoint=True, doc="sampled length of each window [s]"),
    Array("Qg", ("w", "nm"), checkpoint=True, doc="Eq. 14 accumulator per grain [m^3/m]"),
    Array("Qz", ("w", "nm", "nz1"), checkpoint=True, doc="Eq. 14 accumulator per grain and slab [m]"),
    Array("stats", ("nstats",), "int64", checkpoint=True, doc="status and counters (kernels.layout STATS)"),
)


#: bytes of a cache line
CACHE_LINE = 64


def padded_columns(n: int) -> int:
    """Columns of the engine's grain array for ``n`` grains: ``n`` rounded up to whole cache lines of float64, and
    to an odd number of lines, so that consecutive rows start in different sets of every power-of-two-set cache
    (the row stride shares no factor of two with the number of sets). At most 15 columns more than ``n``.

    >>> padded_columns(1600), padded_columns(25600), padded_columns(8)
    (1608, 25608, 8)
    """
    per_line = CACHE_LINE // 8
    lines = max(1, -(-n // per_line))
    if lines % 2 == 0:
        lines += 1
    return lines * per_line


def argument_list(params, extra=()) -> str:
    """``"G, n, nm, ..., sp, cp, dp, fp, mp"``: the argument list of every generated entry point, the state
    arrays then the parameter arrays ``params`` (``Composition.params()``: the run's, then each filled law
    slot's)."""
    return ", ".join([a.name for a in ARRAYS] + list(params) + list(extra))


class RunState:
    """The arrays of :data:`ARRAYS` for one run (attributes by name) and the step counter."""

    def __init__(self, **arrays):
        missing = [a.name for a in ARRAYS if a.name not in arrays]
        if missing:
            raise TypeError(f"RunState is missing {', '.join(missing)}")
        self.__dict__.update(arrays)
        self.step = 0
        #: the grain array the compiled step gets: ``G`` itself, or the padded array that ``G`` is a view of
        self.G_engine = arrays["G"]
        #: the grains of the run, those removed at an outflow boundary included (engine/outflow.py); ``n`` and
        #: ``nm`` count the grains the step still has, in the first ``n`` columns
        self.n0 = int(arrays["n"])
        self.nm0 = int(arrays["nm"])

    @classmethod
    def allocate(cls, G: np.ndarray, nm: int, nz: int, windows: np.ndarray) -> "RunState":
        """Zeroed arrays around a packed grain array ``G`` for ``nz`` flow cells and the averaging ``windows``."""
        n = G.shape[1]
        windows = np.asarray(windows, dtype=float).reshape(-1, 2)
        sizes = {"rows": G.shape[0], "n": n, "nm": nm, "n1": n + 1, "nz": nz, "nz1": nz + 1,
                 "w": windows.shape[0], "work": 4, "nstats": layout.NSTATS}
        arrays = {}
        for a in ARRAYS:
            if a.kind == "scalar":
                continue
            if a.kind == "list":
                nbl = List()
                nbl.append(np.empty(max(64, 16 * n), np.int64))
                arrays[a.name] = nbl
                continue
            shape = tuple(s if isinstance(s, int) else sizes[s] for s in a.shape)
            arrays[a.name] = np.zeros(shape, dtype=a.dtype)
        full = np.zeros((G.shape[0], padded_columns(n)))
        full[:, :n] = G
        arrays["G"] = full[:, :n]
        arrays["n"] = n
        arrays["nm"] = nm
        arrays["windows"] = windows.copy()
        state = cls(**arrays)
        state.G_engine = full
        return state

    @property
    def G_all(self) -> np.ndarray:
        """Every grain's column: the ``n`` the step has (mobile, then fixed), then those removed (engine/outflow.py),
        in the order they left, each with its state at removal."""
        return self.G_engine[:, : self.n0]

    def resize(self, n: int, nm: int):
        """The step keeps the first ``n`` columns (``nm`` mobile); ``G`` becomes their view."""
        self.n, self.nm = int(n), int(nm)
        self.G = self.G_engine[:, : self.n]

    def args(self) -> tuple:
        """The state arguments of the entry points, in :data:`ARRAYS` order (``G`` as :attr:`G_engine`)."""
        return tuple(self.G_engine if a.name == "G" else getattr(self, a.name) for a in ARRAYS)

    def checkpoint(self) -> dict:
        """Copies of the arrays a restart needs (the Verlet list as ``nbl``, its used part)."""
        out = {}
        for a in ARRAYS:
            if not a.checkpoint:
                continue
            if a.kind == "list":
                out[a.name] = self.nbl[0][: self.start[self.n]].copy()
            elif a.name == "G":
                out[a.name] = np.array(self.G_all)  # the removed grains' columns too
            else:
                out[a.name] = np.array(getattr(self, a.name))
        out["step"] = np.array(self.step)
        if self.n != self.n0:
            out["live"] = np.array([self.n, self.nm])
        return out

    def restore(self, saved: dict):
        """Put the arrays of :meth:`checkpoint` back (shapes must match)."""
        if "live" in saved:
            self.resize(*(int(v) for v in saved["live"]))
        else:
            self.resize(self.n0, self.nm0)
        for a in ARRAYS:
            if not a.checkpoint:
                continue
            value = saved[a.name]
            if a.kind == "list":
                nbr = np.asarray(value, np.int64)
                self.nbl[0] = np.concatenate([nbr, np.empty(max(64, nbr.size // 2), np.int64)])
            else:
                target = self.G_all if a.name == "G" else getattr(self, a.name)
                if target.shape != np.shape(value):
                    raise ValueError(f"checkpoint array {a.name} has shape {np.shape(value)}, expected {target.shape}")
                target[...] = value
        self.step = int(saved["step"])
