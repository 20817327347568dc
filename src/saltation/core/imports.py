"""Import paths ``"module:Qual.Name"``: one resolver for the scene registry and the code generator."""

from __future__ import annotations

import importlib


def import_object(path: str):
    """The object at ``"module:Qual.Name"`` (``"module.Qual.Name"`` split at the module) or ImportError."""
    mod, sep, qual = path.partition(":")
    if not sep or not mod or not qual:
        raise ImportError(f"{path!r} is not an import path of the form 'module:Name'")
    obj = importlib.import_module(mod)
    for part in qual.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ImportError(f"module {mod!r} has no attribute {qual!r}") from None
    return obj


def path_of(obj) -> str | None:
    """``"module:Qual.Name"`` when ``obj`` can be imported back by that path (else None: defined in
    ``__main__`` or inside a function)."""
    func = getattr(obj, "py_func", obj)
    mod = getattr(func, "__module__", None)
    qual = getattr(func, "__qualname__", "")
    if not mod or mod == "__main__" or "<locals>" in qual:
        return None
    try:
        found = import_object(f"{mod}:{qual}")
    except Exception:
        return None
    return f"{mod}:{qual}" if found is obj else None
