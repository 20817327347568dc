"""Names of the implementations a scene can ask for: built-ins, entry points, import paths.

One group per law slot (:data:`saltation.laws.slots.SLOTS`: each row names its group, its interface and
the scene key that names its law), and two more: ``integrators``
(:class:`~saltation.kernels.integrators.Integrator`, named by ``run.integrator``) and ``observers``
(:class:`~saltation.observe.observers.Observer`, named by ``[[observers]] name``). ``saltation plugins``
lists every group with its interface and scene key.

A group holds the built-in implementations, the classes installed packages
declare in the entry-point group ``saltation.<group>`` (``[project.entry-points."saltation.drag_laws"]
my-drag = "my_package.module:MyDrag"``) and, for integrators, every
``Integrator`` subclass defined at run time. An implementation is
registered under its class attribute ``name`` (the entry-point name when the
class has none). A scene may also name a class by import path
(``"my_package.module:MyDrag"``) without registering it.

Failures are kept apart: an entry point that cannot be imported (or is not a
subclass of the group's interface) gives a :class:`PluginWarning` naming the
entry point, its value and the error, and is skipped, so unrelated runs go
on. Two different classes under one name are an error (a
:class:`~saltation.core.errors.SceneError` naming both) as soon as that name is
asked for; ``saltation plugins`` lists both, and :func:`registered` refuses
the whole group.

Example
-------
>>> from saltation.scene import registry
>>> registry.resolve("drag_laws", "duran2012", "drag.law").__name__
'Duran2012Drag'
>>> registry.resolve("integrators", "velocity-verlet", "run.integrator").stages[0]
('kick', 0.5)
"""

from __future__ import annotations

import inspect
import warnings
from importlib import metadata

import attrs

from ..core.errors import SceneError
from ..core.imports import import_object
from ..core.units import si_unit
from ..core.version import __version__
from ..kernels import integrators
from ..kernels.integrators import Integrator
from ..laws.slots import SLOTS
from ..observe import observers
from ..observe.observers import Observer

#: the groups that are not law slots: their interface and the scene key that names an implementation
OTHER_GROUPS = {"integrators": (Integrator, "run.integrator"), "observers": (Observer, "observers[].name")}


def law_groups() -> dict[str, type]:
    """Plugin group -> interface, one per law slot (each interface a subclass of ``laws.base.Law``)."""
    return {s.group: s.interface for s in SLOTS}


def all_groups() -> tuple[str, ...]:
    """Every group, laws first; integrators and observers are not laws (no ``param`` fields)."""
    return (*law_groups(), *OTHER_GROUPS)


def scene_key(group: str) -> str:
    """The scene key that names an implementation of ``group``."""
    slot = SLOTS.by_group(group)
    if slot is not None:
        return slot.scene_key
    return OTHER_GROUPS[group][1]


class PluginWarning(UserWarning):
    """An installed plugin could not be registered (it is skipped; other runs are unaffected)."""


@attrs.frozen
class Implementation:
    """One registered class: its group and name, where it comes from and its import path."""

    group: str
    name: str
    cls: type
    origin: str  # "saltation 0.1.0 (built-in)", "saltation-hertz-mindlin 0.1.0 (entry point)", ...
    value: str  # "module:QualName"

    def describe_origin(self) -> str:
        return f"{self.origin}: {self.value}"


@attrs.frozen
class Problem:
    """An entry point that could not be registered: name, value, distribution, error."""

    group: str
    name: str
    value: str
    origin: str
    error: str

    def message(self) -> str:
        return (f"saltation plugin {self.name!r} = {self.value!r} in entry-point group saltation.{self.group} "
                f"({self.origin}): {self.error}")


def interface(group: str) -> type:
    """The base class every implementation of ``group`` derives from."""
    slot = SLOTS.by_group(group)
    if slot is not None:
        return slot.interface
    if group in OTHER_GROUPS:
        return OTHER_GROUPS[group][0]
    raise KeyError(f"unknown plugin group {group!r}; expected one of {', '.join(all_groups())}")


def _builtins(group: str) -> list[type]:
    slot = SLOTS.by_group(group)
    if slot is not None:
        return list(slot.builtins)
    if group == "integrators":
        # every subclass with a name, in definition order; a second class under a taken name is kept
        # apart by Integrator.__init_subclass__ and reported here as a conflict
        return list(integrators.INTEGRATORS.values()) + list(integrators.SHADOWED)
    if group == "observers":
        return list(observers.BUILTIN_OBSERVERS)
    raise KeyError(group)


def _path_of(cls) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _class_origin(cls) -> str:
    mod = cls.__module__
    if mod == "saltation" or mod.startswith("saltation."):
        return f"saltation {__version__} (built-in)"
    return f"defined in {mod}"


def _dist_of(ep) -> str:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "entry point"
    try:
        return f"{dist.name} {dist.version} (entry point)"
    except Exception:  # pragma: no cover - a broken metadata file
        return "entry point"


_scans: dict[str, tuple[list[Implementation], list[Problem]]] = {}


def refresh():
    """Forget what was read from the entry points (after installing a plugin in a running process)."""
    _scans.clear()


def _entry_points(group: str):
    try:
        return list(metadata.entry_points(group=f"saltation.{group}"))
    except Exception as exc:  # pragma: no cover - metadata backend failure
        warnings.warn(f"saltation plugins of group saltation.{group} cannot be listed: {exc}", PluginWarning,
                      stacklevel=3)
        return []


def _scan(group: str) -> tuple[list[Implementation], list[Problem]]:
    """The entry points of one group, loaded once per process (warnings for the ones that fail)."""
    if group in _scans:
        return _scans[group]
    base = interface(group)
    found: list[Implementation] = []
    problems: list[Problem] = []
    for ep in sorted(_entry_points(group), key=lambda e: (e.name, e.value)):
        origin = _dist_of(ep)
        try:
            cls = ep.load()
        except Exception as exc:
            problems.append(Problem(group, ep.name, ep.value, origin,
                                    f"it failed to import ({type(exc).__name__}: {exc}); it is skipped"))
            continue
        if not (isinstance(cls, type) and issubclass(cls, base)):
            problems.append(Problem(group, ep.name, ep.value, origin,
                                    f"it is not a subclass of {base.__module__}.{base.__qualname__}; it is skipped"))
            continue
        name = getattr(cls, "name", "") or ep.name
        if name != ep.name:
            problems.append(Problem(group, ep.name, ep.value, origin,
                                    f"its class says name = {name!r}, not the entry-point name {ep.name!r}; "
                                    f"it is registered as {name!r}"))
        found.append(Implementation(group, name, cls, origin, ep.value))
    for p in problems:
        warnings.warn(p.message(), PluginWarning, stacklevel=4)
    _scans[group] = (found, problems)
    return _scans[group]


def implementations(group: str) -> dict[str, list[Implementation]]:
    """name -> every distinct class registered under it (more than one: a conflict), built-ins first."""
    table: dict[str, list[Implementation]] = {}
    for cls in _builtins(group):
        table.setdefault(cls.name, [])
        if not any(impl.cls is cls for impl in table[cls.name]):
            table[cls.name].append(Implementation(group, cls.name, cls, _class_origin(cls), _path_of(cls)))
    for impl in _scan(group)[0]:
        same = table.setdefault(impl.name, [])
        if not any(other.cls is impl.cls for other in same):  # the same class reached twice is one entry
            same.append(impl)
    return table


def problems(group: str) -> list[Problem]:
    """The entry points of ``group`` that could not be registered."""
    return list(_scan(group)[1])


def _conflict(group: str, name: str, impls: list[Implementation]) -> str:
    listed = " and ".join(f"{impl.value} ({impl.origin})" for impl in impls)
    return (f"two implementations in saltation.{group} share the name {name!r}: {listed}; uninstall or "
            "rename one of them")


def registered(group: str) -> dict[str, type]:
    """name -> class for one group; a name registered by two different classes is a SceneError."""
    table = implementations(group)
    for name, impls in table.items():
        if len(impls) > 1:
            raise SceneError(f"plugins.{group}.{name}", impls[-1].value, _conflict(group, name, impls))
    return {name: impls[0].cls for name, impls in table.items()}


def resolve(group: str, name: str, path: str) -> type:
    """The class a scene names at ``path`` (registered name or ``module:Class``)."""
    if not isinstance(name, str):
        raise SceneError(path, name, "expected the name of an implementation as a string")
    table = implementations(group)
    if name in table:
        impls = table[name]
        if len(impls) > 1:
            raise SceneError(path, name, _conflict(group, name, impls))
        return impls[0].cls
    base = interface(group)
    if ":" in name:
        try:
            obj = import_object(name)
        except Exception as exc:
            raise SceneError(path, name, f"cannot import it ({type(exc).__name__}: {exc})") from None
        if not (isinstance(obj, type) and issubclass(obj, base)):
            raise SceneError(path, name, f"expected a subclass of {base.__name__}")
        return obj
    raise SceneError(path, name, f"expected one of {', '.join(table)} or an import path 'module:Class'")


# -- the listing of `saltation plugins` ----------------------------------------------------------

def _first_line(cls) -> str:
    doc = inspect.getdoc(cls) or ""
    return doc.strip().split("\n\n")[0].replace("\n", " ")


def _law_parameters(cls) -> list[str]:
    lines = []
    for f in cls.parameter_fields():
        spec = f.metadata["saltation"]
        dim = spec.dimension
        default = spec.default
        shown = f'"{default}"' if isinstance(default, str) else ("true" if default is True else
                                                                   "false" if default is False else repr(default))
        if dim is not None:
            unit = f"[{si_unit(dim)}]"
        elif isinstance(default, bool):
            unit = "[true/false]"
        else:
            unit = "[-]"
        bounds = []
        if spec.minimum is not None:
            bounds.append(f"{'>' if spec.exclusive_minimum else '>='} {spec.minimum:g}")
        if spec.maximum is not None:
            bounds.append(f"<= {spec.maximum:g}")
        if spec.kind == "int":
            bounds.append("integer")
        tail = f" ({', '.join(bounds)})" if bounds else ""
        lines.append(f"{f.name} = {shown}  {unit}  {spec.doc}{tail}")
    return lines


def _integrator_lines(cls) -> list[str]:
    parts = []
    for st in cls.stages:
        parts.append(st[0] if len(st) == 1 else f"{st[0]} {st[1]:g}")
    return [f"stages: {' | '.join(parts)}"]


def _observer_lines(cls) -> list[str]:
    if cls.parameter_fields():  # declared with param: unit-checked scene parameters, listed below
        names = ", ".join(f.name for f in cls.parameter_fields())
        return [f"arguments: {names} (keywords; in a scene, keys of its [[observers]] entry)"] + _law_parameters(cls)
    try:
        sig = inspect.signature(cls.__init__)
    except (TypeError, ValueError):  # pragma: no cover
        return []
    params = [p for p in list(sig.parameters.values())[1:] if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    if not params:
        return ["arguments: none"]
    shown = [p.name if p.default is p.empty else f"{p.name}={p.default!r}" for p in params]
    return [f"arguments: {', '.join(shown)} (see its docstring for units)"]


def listing(groups=None) -> tuple[str, bool]:
    """The text of ``saltation plugins``: every implementation per group with its origin and parameters,
    then the problems; and whether there were none."""
    groups = list(all_groups() if groups is None else groups)
    out: list[str] = []
    trouble: list[str] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PluginWarning)  # reported below instead
        for group in groups:
            base = interface(group)
            named = f"scene key {scene_key(group)}"
            out.append(f"saltation.{group}  (interface {base.__module__}.{base.__qualname__}; {named})")
            for name, impls in implementations(group).items():
                for impl in impls:
                    flag = "  ** CONFLICT **" if len(impls) > 1 else ""
                    out.append(f"  {name}{flag}")
                    out.append(f"      from {impl.describe_origin()}")
                    if _first_line(impl.cls):
                        out.append(f"      {_first_line(impl.cls)}")
                    if SLOTS.by_group(group) is not None:
                        details = _law_parameters(impl.cls) or ["no parameters"]
                    elif group == "integrators":
                        details = _integrator_lines(impl.cls)
                    else:
                        details = _observer_lines(impl.cls)
                    out.extend(f"      {line}" for line in details)
                if len(impls) > 1:
                    trouble.append(_conflict(group, name, impls))
            for p in problems(group):
                trouble.append(p.message())
            out.append("")
    if trouble:
        out.append("problems:")
        out.extend(f"  {t}" for t in trouble)
    else:
        out.append("no problems: every installed plugin loaded and every name is unique")
    return "\n".join(out) + "\n", not trouble
