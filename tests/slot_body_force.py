"""A law slot defined outside the package (tests/test_slots.py): a body force on every mobile grain.

Its interface, two laws, a kernel and the loops it adds to the compiled step. The row of the slot table
that declares it is in tests/test_slots.py; nothing in ``saltation`` names it.

Kernel signature (numba ``njit``, SI floats)::

    fx, fz = kernel(p, m)

the force [N] on a grain of mass ``m`` [kg]; ``p`` is the law's parameters.
"""

import abc

import attrs
import numba
from numba import prange

from saltation.kernels.integrators import STAGE_KINDS as _BASE_STAGES
from saltation.kernels.layout import FX, FZ, M
from saltation.laws.base import Law, param



@numba.njit(cache=True, error_model="numpy")
def constant_body_force_kernel(p, m):
    """A force (p[0], p[1]) [N], whatever the grain."""
    return p[0], p[1]


# <template>
# Names the generated module defines before this source (the flags, and the slot's kernel bound by the
# code generator); here only so that the module compiles on its own (the code generator leaves them out).
from saltation.kernels.loops import CACHE, PARALLEL  # noqa: E402, F401

body_force_kernel = constant_body_force_kernel
# </template>


class BodyForce(Law, abc.ABC):
    """Interface: a force on each mobile grain, added to its contact and fluid forces."""

    kernel = None


@attrs.frozen
class NoBodyForce(BodyForce):
    """No body force (compiles nothing in)."""

    name = "none"
    kernel = None


@attrs.frozen
class ConstantBodyForce(BodyForce):
    """The same force on every mobile grain."""

    name = "constant"
    kernel = constant_body_force_kernel

    fx: float = param("0 N", "[mass]*[length]/[time]^2", "horizontal force on each mobile grain")
    fz: float = param("0 N", "[mass]*[length]/[time]^2", "vertical force on each mobile grain")


#: the force stage with the body force added after every other force
STAGE_KINDS = {"force": _BASE_STAGES["force"] + ("add_body_force(G, nm, bp)",)}


@numba.njit(cache=CACHE, error_model="numpy", parallel=PARALLEL)
def add_body_force(G, nm, bp):
    """The slot's kernel for every mobile grain, added to its force."""
    for i in prange(nm):
        fx, fz = body_force_kernel(bp, G[M, i])
        G[FX, i] += fx
        G[FZ, i] += fz
