"""Sleeping grains: a grain at rest leaves the step until something wakes it (``[run.sleep]``).

Most mobile grains of a bed under transport lie below its top layers, at rest, in contacts whose forces
balance their weight. With ``run.sleep.enabled`` such a grain *sleeps*:

- **Falling asleep.** A mobile grain is quiet in a step when it is within ``distance`` [m] of where its last
  step that was not quiet left it, its speed ``|v| + |w| d/2`` is below ``speed`` [m/s] and its drag below
  ``drag`` of its weight ``m g`` (a grain the wind works on stays awake: near the threshold the wind sets
  the exposed grains of the surface creeping for longer than any count of quiet steps, and a bed put to
  sleep before it ignites never does; at Theta = 0.02 the drag on an exposed grain is about 0.04 m g, deep in
  the bed below 1e-4 m g); after ``steps``
  quiet steps in a row it sleeps, with ``v = w = 0``, where it is. A distance and not a speed alone: under
  impacts the grains of a bed vibrate (the paper bed at Theta 0.04, 0.2-0.3 s: median 4-13 mm/s below the
  surface, moving about 0.4 um in 25 steps), so no speed threshold a bed grain stays under for long is also
  one that tells rest from slow creep.
- **Asleep.** It is held like a fixed grain: not integrated, its position kept. Its contacts with other
  sleeping or fixed grains are skipped; the force of a contact with an awake grain acts on the awake grain
  only. It keeps its share of Phi (Eq. 11) and its drag on the wind (Eq. 3-5, deposited by Eq. 10), so the
  bed still takes the wind's stress.
- **Waking.** It wakes, from the next step on, when a listed awake neighbour (a contact, or a grain within the
  Verlet skin) moves faster than ``wake_speed`` [m/s] (an overlap with it changes at most at that speed: an
  impact, or a grain rolling in), or when its drag has changed by more than ``wake_force`` of its weight
  ``m g`` since it fell asleep (a rising wind, a wind schedule, the turbulent fluctuations).

Which grains sleep is part of the grain state (rows :data:`SLEEP_ROWS`), so it is checkpointed and a resume
is bit for bit; the run's output records the share of mobile grains awake (``awake_fraction(time)``). With
``run.sleep.enabled = false`` (the default) the compiled step has none of this: it is the step without
sleeping, bit for bit. Sleeping changes the numbers (a held grain feels no force), so its defaults are decided
by the speed-against-error study of docs/accuracy.md. The settling of a bed never sleeps.

Needs the fused step (``run.fuse_passes = true``, an integrator with one force stage).

Example
-------
>>> from saltation.engine.sleeping import Sleeping
>>> s = Sleeping()
>>> s.steps, s.wake_force
(1000, 0.1)
>>> [f.name for f in Sleeping.grain_state]
['awake', 'quiet', 'wake', 'fdx', 'x0', 'z0']
"""

from __future__ import annotations

from typing import ClassVar

import attrs

from ..laws.base import GrainField

#: the rows of the grain state a step with sleeping grains adds (kernels/loops.py: SLEEP_AWAKE ...)
SLEEP_ROWS = (
    GrainField("awake", "1", "1 for an awake mobile grain, 0 for a sleeping one (or a fixed one)", 1.0,
               initial_fixed=0.0),
    GrainField("quiet", "1", "quiet steps in a row (speed and acceleration below the sleep thresholds)"),
    GrainField("wake", "1", "1: wake at the end of the step (a listed awake neighbour moved too fast)"),
    GrainField("fdx", "N", "the drag F_x (Eq. 3) when the grain fell asleep"),
    GrainField("x0", "m", "x where the grain's last step that was not quiet left it"),
    GrainField("z0", "m", "z where the grain's last step that was not quiet left it"),
)


@attrs.frozen
class Sleeping:
    """The thresholds of sleeping grains, SI (module docstring; scene section ``[run.sleep]``)."""

    #: the rows of the grain state it adds (GrainLayout.of_laws reads ``grain_state``)
    grain_state: ClassVar[tuple] = SLEEP_ROWS

    distance: float = 5e-6  # m
    speed: float = 0.1  # m/s
    drag: float = 0.01  # fraction of the weight m g
    steps: int = 1000
    wake_speed: float = 0.1  # m/s
    wake_force: float = 0.1  # fraction of the weight m g

    def parameters(self) -> dict:
        """The :class:`~saltation.kernels.params.SimParams` fields they set."""
        return {"sleep_distance": self.distance, "sleep_speed": self.speed, "sleep_drag": self.drag,
                "sleep_steps": self.steps,
                "wake_speed": self.wake_speed, "wake_force": self.wake_force}
