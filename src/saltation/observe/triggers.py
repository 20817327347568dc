"""When observers fire: triggers in steps, composable.

A trigger answers ``next_after(step)``: the first step index > ``step`` at
which it fires (``None`` for never). The run loop advances compiled chunks
up to the nearest firing among its observers, so Python wakes only there.

Example
-------
>>> from saltation.observe.triggers import Periodic, Or, At
>>> t = Or(Periodic(100), At([150]))
>>> t.next_after(0), t.next_after(100), t.next_after(150)
(100, 150, 200)
"""

from __future__ import annotations

import math


class Trigger:
    def next_after(self, step: int):  # pragma: no cover - interface
        raise NotImplementedError

    def __or__(self, other):
        return Or(self, other)


class Periodic(Trigger):
    """Every ``period`` steps, starting at ``phase`` (default: at multiples of the period)."""

    def __init__(self, period: int, phase: int = 0):
        if period < 1:
            raise ValueError("period must be >= 1 step")
        self.period = int(period)
        self.phase = int(phase)

    @classmethod
    def every_time(cls, interval: float, dt: float):
        """Every ``interval`` seconds of simulated time (rounded to whole steps, at least one)."""
        return cls(max(1, int(round(interval / dt))))

    def next_after(self, step):
        k = math.floor((step - self.phase) / self.period) + 1
        return self.phase + k * self.period


class At(Trigger):
    """At the listed steps."""

    def __init__(self, steps):
        self.steps = sorted(int(s) for s in steps)

    def next_after(self, step):
        for s in self.steps:
            if s > step:
                return s
        return None


class Or(Trigger):
    """Whenever any of the triggers fires."""

    def __init__(self, *triggers):
        self.triggers = triggers

    def next_after(self, step):
        cand = [t.next_after(step) for t in self.triggers]
        cand = [c for c in cand if c is not None]
        return min(cand) if cand else None
