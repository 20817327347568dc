"""The project's own exceptions.

Every error a user can provoke through a scene, a grain file or the command
line is a :class:`SaltationError`; the CLI prints its one-line message and
exits with status 2 instead of showing a traceback.
"""

from __future__ import annotations

import json


class SaltationError(Exception):
    """Base class of every error the package raises on purpose."""


class SceneError(SaltationError, ValueError):
    """A scene value is missing, unknown, of the wrong unit or non-physical.

    The message always names the key path, the value given and what was
    expected, e.g. ``flow.shear_velocity = "0.4 m": expected a velocity [length]/[time]``.
    """

    def __init__(self, path: str, value, expected: str):
        self.path = path
        self.value = value
        self.expected = expected
        super().__init__(f"{path} = {_show(value)}: {expected}")


class SimulationError(SaltationError, RuntimeError):
    """The time integration failed (non-finite state, runaway overlap...)."""


def _show(value) -> str:
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_show(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return repr(value)
