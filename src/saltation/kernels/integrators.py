"""Time integrators as sequences of stages.

A stage is ``("kick", h)`` (``v += h dt F/m``, ``w += h dt T/I``),
``("drift", h)`` (``x += h dt v``) or ``("force",)`` (all forces at the
current state: contacts, fluid, gravity, and the flow update when due). The code
generator (:mod:`saltation.kernels.codegen`) turns the sequence into straight
code inside the compiled step, each stage from its template in
:data:`STAGE_KINDS`, so a new scheme is a subclass with a new
``stages`` tuple, registered by name: defining the subclass registers it
(:data:`INTEGRATORS`), an installed package may declare it in the
entry-point group ``saltation.integrators``, and ``run.integrator`` also
takes an import path ``"module:Class"``; all three go through
:func:`saltation.scene.registry.resolve` (group ``integrators``).

Forces that depend on velocity (damping, drag) are evaluated with the
velocity available at the force stage: the half-step velocity in velocity
Verlet, the start-of-step velocity in position Verlet. Both schemes are
second order for conservative forces and first order in the damping.

Example
-------
>>> from saltation.kernels.integrators import INTEGRATORS
>>> INTEGRATORS["velocity-verlet"].stages
(('kick', 0.5), ('drift', 1.0), ('force',), ('kick', 0.5))
"""

from __future__ import annotations

from typing import ClassVar

#: stage kind -> the lines of the compiled step it becomes (``{h}`` is the stage's fraction of dt).
#: The force stage evaluates every force at the current state and, when due, the flow update.
STAGE_KINDS = {
    "kick": ("kick(G, nm, {h!r} * dt)",),
    "drift": ("drift(G, nm, {h!r} * dt, Lx)",),
    "force": ("if not grain_forces(G, n, nm, start, nbl, u, sp, cp, dp, stats):",
              "    stats[ST_STEPS] = s",
              "    return s",
              "if FLOW_KIND == 2 and step % every == 0:",
              "    flow_update(G, n, u, l, Fx, Phi, Fd, beta, work, sp, fp, mp, every * dt, float(every))",
              *("    " + line for line in ("if SLEEP:", "    held_drag(G, n, u, sp, dp)"))),
}
#: the last lines of the force stage: with sleeping grains, the held grains' drag in the new wind
#: (kernels/loops.py: held_drag); an optional slot that changes the drag after the flow update (the
#: turbulence model) takes them off and puts them after its own update, so the pass is made once
HELD_DRAG = STAGE_KINDS["force"][-2:]


#: the call of the force stage that the fused step replaces, and what replaces it (kernels/loops.py, "the fused
#: step"); the floor moves into the pass after the force stage
FORCE_CALL = "grain_forces(G, n, nm, start, nbl, u, sp, cp, dp, stats)"
FUSED_FORCE_CALL = "fused_forces(G, n, nm, start, nbl, u, sp, cp, dp, stats, dt)"
#: stage kind -> its per-grain line in the fused step (grain ``i``; the same arithmetic as :data:`STAGE_KINDS`)
PER_GRAIN = {"kick": "_kick_one(G, i, {h!r} * dt)", "drift": "_drift_one(G, i, {h!r} * dt, Lx)"}


def fused_stage_code(stages, kinds=None) -> tuple[list[str], list[str], list[str]] | None:
    """The fused step of a stage sequence: (the lines of the step, the bodies of ``_before_forces`` and
    ``_after_forces`` as lines), or None where it cannot be fused: not exactly one force stage, a kick or
    drift template replaced (by an optional slot's ``STAGE_KINDS``), or a force template without the
    base call to ``grain_forces``. The step then runs one loop per stage (:func:`stage_code`)."""
    kinds = STAGE_KINDS if kinds is None else kinds
    if sum(st[0] == "force" for st in stages) != 1:
        return None
    if any(st[0] != "force" and (st[0] not in PER_GRAIN or kinds[st[0]] != STAGE_KINDS[st[0]]) for st in stages):
        return None
    force = kinds["force"]
    if sum(FORCE_CALL in line for line in force) != 1:
        return None
    k = next(i for i, st in enumerate(stages) if st[0] == "force")

    def per_grain(part):
        return [PER_GRAIN[st[0]].format(h=float(st[1]) if len(st) > 1 else 1.0) for st in part] or ["return"]

    step = [line.replace(FORCE_CALL, FUSED_FORCE_CALL) for line in force]
    step.append("after_pass(G, nm, cp, dt, Lx, sp, u, dp)")
    return step, per_grain(stages[:k]), per_grain(stages[k + 1:])


def stage_code(stages, kinds=None) -> list[str]:
    """The straight-line code of one step from a stage sequence (templates of :data:`STAGE_KINDS`, or of
    ``kinds``: the loops of an optional law slot, its row's ``loops`` in ``laws.slots.SLOTS``, replace the force stage)."""
    kinds = STAGE_KINDS if kinds is None else kinds
    lines = []
    for st in stages:
        template = kinds[st[0]]
        h = float(st[1]) if len(st) > 1 else 1.0
        lines.extend(line.format(h=h) for line in template)
    return lines


class Integrator:
    """Base class: ``name`` and ``stages``; forces are always evaluated once before the first step."""

    name: ClassVar[str] = ""
    stages: ClassVar[tuple] = ()

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        for st in cls.stages:
            if st[0] not in STAGE_KINDS:
                raise TypeError(f"{cls.__name__}: unknown stage {st!r}")
        if cls.name:
            old = INTEGRATORS.get(cls.name)
            if old is None or (old.__module__, old.__qualname__) == (cls.__module__, cls.__qualname__):
                INTEGRATORS[cls.name] = cls  # new, or the same class defined again (a reloaded module)
            else:
                SHADOWED.append(cls)  # another class under a taken name: a conflict, reported by the registry


#: name -> the Integrator subclass defined under it (the registry adds the entry points)
INTEGRATORS: dict[str, type[Integrator]] = {}
#: subclasses whose name was already taken by another class (two classes, one name: an error when used)
SHADOWED: list[type[Integrator]] = []


class VelocityVerlet(Integrator):
    """Kick–drift–kick (velocity Verlet)."""

    name = "velocity-verlet"
    stages = (("kick", 0.5), ("drift", 1.0), ("force",), ("kick", 0.5))


class PositionVerlet(Integrator):
    """Drift–kick–drift (position Verlet), the scheme of the authors' published code."""

    name = "position-verlet"
    stages = (("drift", 0.5), ("force",), ("kick", 1.0), ("drift", 0.5))


class SymplecticEuler(Integrator):
    """Force, kick, drift: first order, cheapest; for convergence studies."""

    name = "symplectic-euler"
    stages = (("force",), ("kick", 1.0), ("drift", 1.0))
