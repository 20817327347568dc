"""Names of the laws a scene can ask for.

One group per interface. Built-in laws are registered here; installed
packages add theirs through the entry-point groups ``saltation.<group>``
(e.g. ``saltation.drag_laws``). A scene may also name a law by import path
(``"mypackage.module:MyDrag"``).
"""

from __future__ import annotations

import importlib
import warnings
from importlib import metadata

from ..errors import SceneError
from . import contact, drag, flow, mixing, sizes

GROUPS = {
    "contact_laws": contact.ContactLaw,
    "drag_laws": drag.DragLaw,
    "flow_models": flow.FlowModel,
    "mixing_lengths": mixing.MixingLength,
    "size_distributions": sizes.SizeDistribution,
}

BUILTIN = {
    "contact_laws": [contact.LinearSpringDashpot],
    "drag_laws": [drag.Duran2012Drag, drag.NoDrag],
    "flow_models": [flow.MixingLengthFlow, flow.FrozenFlow, flow.NoFlow],
    "mixing_lengths": [mixing.Duran2012MixingLength],
    "size_distributions": [sizes.LogNormalPhi, sizes.Monodisperse],
}

_cache: dict[str, dict[str, type]] = {}


def registered(group: str) -> dict[str, type]:
    """name -> class for one group: built-ins plus installed entry points."""
    if group in _cache:
        return _cache[group]
    table = {cls.name: cls for cls in BUILTIN[group]}
    origin = {cls.name: f"saltation ({cls.__module__}:{cls.__qualname__})" for cls in BUILTIN[group]}
    try:
        eps = metadata.entry_points(group=f"saltation.{group}")
    except Exception:  # pragma: no cover - metadata backend failure
        eps = []
    for ep in eps:
        try:
            cls = ep.load()
        except Exception as exc:
            warnings.warn(f"saltation plugin {ep.name!r} ({ep.value}) in group {group} failed to load: {exc}",
                          stacklevel=2)
            continue
        name = getattr(cls, "name", "") or ep.name
        if name in table:
            raise SceneError(f"plugins.{group}.{name}", ep.value,
                             f"two implementations share this name: {origin[name]} and {ep.value}")
        table[name] = cls
        origin[name] = ep.value
    _cache[group] = table
    return table


def resolve(group: str, name: str, path: str) -> type:
    """The class a scene names (registered name or ``module:Class``)."""
    if not isinstance(name, str):
        raise SceneError(path, name, "expected the name of a law as a string")
    table = registered(group)
    if name in table:
        return table[name]
    if ":" in name:
        mod, _, qual = name.partition(":")
        try:
            obj = importlib.import_module(mod)
            for part in qual.split("."):
                obj = getattr(obj, part)
        except Exception as exc:
            raise SceneError(path, name, f"cannot import it ({type(exc).__name__}: {exc})") from None
        if not (isinstance(obj, type) and issubclass(obj, GROUPS[group])):
            raise SceneError(path, name, f"expected a subclass of {GROUPS[group].__name__}")
        return obj
    raise SceneError(path, name, f"expected one of {', '.join(sorted(table))} or an import path 'module:Class'")
