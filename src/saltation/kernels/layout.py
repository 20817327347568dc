"""The grain-state layout and the status slots, declared once.

Grain state is one float64 array ``G[row, grain]``: mobile grains first
(``0 .. nm-1``), fixed grains after them (``nm .. n-1``, inverse mass and
inertia zero), each part in the order of the flow's cells (renumbered at each
neighbour-list build; row ``ID`` holds each column's index in the user's order). All values SI. The rows of every scene are :data:`BASE_ROWS`;
a law that declares per-grain state (``Law.grain_state``, a tuple of
:class:`~saltation.laws.base.GrainField`) adds one row per field after them,
and only in the scenes that use that law (:class:`GrainLayout`).

Each row name is also a module constant (``X = 0``, ``Z = 1`` ...), which is
what the loops index with; numba treats them as compile-time constants.

Example
-------
>>> from saltation.kernels.layout import GrainLayout, NROWS, X, VX
>>> (X, VX, NROWS)
(0, 2, 19)
>>> from saltation.laws.base import GrainField
>>> lay = GrainLayout((("drag", GrainField("ut", "m/s", "turbulent velocity")),))
>>> lay.nrows, lay.extra_rows()
(20, {'DRAG_UT': 19})
"""

from __future__ import annotations

import attrs

#: (name, SI unit, meaning) of the rows every scene has, in row order.
BASE_ROWS = (
    ("X", "m", "horizontal position, in [0, Lx)"),
    ("Z", "m", "height of the centre above the fixed-row centres"),
    ("VX", "m/s", "horizontal velocity"),
    ("VZ", "m/s", "vertical velocity"),
    ("OM", "rad/s", "angular velocity about y"),
    ("FX", "N", "horizontal force of the current step"),
    ("FZ", "N", "vertical force of the current step"),
    ("TQ", "N m", "torque about y of the current step"),
    ("D", "m", "diameter"),
    ("INV_M", "1/kg", "inverse mass (0 for a fixed grain)"),
    ("INV_I", "1/(kg m^2)", "inverse moment of inertia (0 for a fixed grain)"),
    ("M", "kg", "mass rho_p pi d^3/6"),
    ("FDX", "N", "horizontal drag of the current step (what Eq. 10 deposits)"),
    ("XREF", "m", "x at the last neighbour-list build"),
    ("ZREF", "m", "z at the last neighbour-list build"),
    ("VOL", "m^3", "volume pi d^3/6"),
    ("FDA", "N", "drag FDX summed over the DEM steps since the last flow update"),
    ("SKN", "m", "the grain's own Verlet skin, set at each list build"),
    ("ID", "1", "the grain's index in the user's order (mobile grains first); the engine keeps the grains "
                "in cell order (run.sort_grains), so G's columns are a permutation of the user's grains"),
)
NROWS = len(BASE_ROWS)
globals().update({name: k for k, (name, _, _) in enumerate(BASE_ROWS)})
X: int
Z: int
VX: int
VZ: int
OM: int
FX: int
FZ: int
TQ: int
D: int
INV_M: int
INV_I: int
M: int
FDX: int
XREF: int
ZREF: int
VOL: int
FDA: int
SKN: int
ID: int

#: slots of the int64 ``stats`` array the compiled step reports through.
#: ST_DEEP: contact evaluations with an overlap beyond max_overlap (counted, and a stop with SP_OVERLAPSTOP);
#: ST_DEEPMAX: the largest such overlap as a fraction of the contact distance, in millionths
STATS = ("ST_STATUS", "ST_GRAIN", "ST_REBUILDS", "ST_STEPS", "ST_PAIRS", "ST_OTHER", "ST_DEEP", "ST_DEEPMAX")
NSTATS = len(STATS)
globals().update({name: k for k, name in enumerate(STATS)})
ST_STATUS: int
ST_GRAIN: int
ST_REBUILDS: int
ST_STEPS: int
ST_PAIRS: int
ST_OTHER: int
ST_DEEP: int
ST_DEEPMAX: int

#: status codes: why a chunk stopped early (the grain in ST_GRAIN, its partner in ST_OTHER)
STATUS_CODES = ("OK", "NOT_FINITE", "OVERLAP", "BELOW_FLOOR", "TOO_FAST")
globals().update({name: k for k, name in enumerate(STATUS_CODES)})
OK: int
NOT_FINITE: int
OVERLAP: int
BELOW_FLOOR: int
TOO_FAST: int


@attrs.frozen
class GrainLayout:
    """The rows of one scene's grain array: :data:`BASE_ROWS`, then the fields its laws declare.

    ``fields`` is a tuple of (slot, GrainField) pairs, slot being the kernel
    slot of the law that declares the field (``"drag"``, ``"contact"`` ...).
    """

    fields: tuple = ()

    @classmethod
    def of_laws(cls, laws: dict) -> "GrainLayout":
        """The layout for the laws of one composition (slot -> law object or class)."""
        out = []
        for slot, law in laws.items():
            for f in getattr(law, "grain_state", ()):
                out.append((slot, f))
        return cls(tuple(out))

    @property
    def nrows(self) -> int:
        return NROWS + len(self.fields)

    def extra_rows(self) -> dict[str, int]:
        """Module constant name -> row index of every declared field (``DRAG_UT`` -> 18)."""
        return {f"{slot.upper()}_{f.name.upper()}": NROWS + k for k, (slot, f) in enumerate(self.fields)}

    def initial_values(self) -> dict[int, float]:
        """Row index -> the value the field starts with."""
        return {NROWS + k: f.initial for k, (_, f) in enumerate(self.fields)}

    def initial_fixed_values(self) -> dict[int, float]:
        """Row index -> the value the field starts with on the fixed grains, where it differs from
        :meth:`initial_values`."""
        return {NROWS + k: f.initial_fixed for k, (_, f) in enumerate(self.fields) if f.initial_fixed is not None}

    def describe(self) -> list[tuple[str, str, str]]:
        """(name, unit, meaning) of every row, base rows first."""
        extra = [(n, f.units, f.doc) for n, (_, f) in zip(self.extra_rows(), self.fields)]
        return list(BASE_ROWS) + extra
