"""Load a scene: TOML or dict -> checked, unit-resolved :class:`Scene`.

Every dimensional value is a string with units, parsed by pint and checked
against the dimension its key expects; dimensionless values are plain
numbers. Anything wrong raises one :class:`~saltation.core.errors.SceneError`
naming the key path, the value given and what was expected.

Example
-------
>>> from saltation.scene import load_scene
>>> scene = load_scene(overrides=["flow.shields=0.05", "run.duration=0.1 s"])
>>> round(scene.si["flow.shear_velocity"], 2)
0.52
>>> scene.tree["run"]["duration"]
'0.1 s'
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import attrs
import tomli_w

from ..core.errors import SceneError
from ..core.spec import Spec, check
from . import registry
from ..laws import shields
from ..laws.slots import SLOTS
from .schema import OPEN_SECTIONS, law_sections, schema_table, shorthand_sections

EXCLUSIVE = ("flow.shields", "flow.shear_velocity")
#: the top-level array of tables that names observers ([[observers]] name = "...", and their parameters)
OBSERVERS = "observers"


def all_sections() -> list[str]:
    """Every section a scene may hold, fixed ones and law slots' (:func:`~saltation.scene.schema.schema_table`)."""
    return list(schema_table())


def law_name_keys() -> dict[str, str]:
    """The scene key of each law section's name -> the section: a --set of it starts the section from the
    new law's defaults."""
    return {f"{section}.{key}": section for section, (key, _) in law_sections().items()}


@attrs.frozen
class NamedObserver:
    """An observer a scene names: its class and its checked parameters (SI); ``make()`` builds a new one."""

    cls: type
    kwargs: dict
    path: str

    def make(self):
        try:
            return self.cls(**self.kwargs)
        except TypeError as exc:
            raise SceneError(self.path, self.kwargs, f"cannot build {self.cls.__name__} from these parameters "
                                                     f"({exc})") from None


def default_scene_text() -> str:
    """The embedded paper scene (Theta = 0.04, sigma_phi = 0.5, 1500 + 100 grains, 5 s)."""
    return resources.files("saltation.scene").joinpath("paper.toml").read_text()


def parse_override(item: str) -> tuple[str, Any]:
    """``KEY=VALUE`` -> (KEY, value); VALUE is TOML, or a plain string where it is not valid TOML."""
    if "=" not in item:
        raise SceneError(item, item, "expected KEY=VALUE, e.g. run.duration=\"0.1 s\"")
    key, _, text = item.partition("=")
    key = key.strip()
    text = text.strip()
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text
    return key, value


def _expand_shorthands(tree: dict) -> dict:
    """``flow.turbulence = "langevin"`` -> ``[flow.turbulence] model = "langevin"`` (the slots' shorthands), in place."""
    for section in shorthand_sections():
        *parents, last = section.split(".")
        node = tree
        for part in parents:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and last in node and isinstance(node[last], str):
            node[last] = {law_sections()[section][0]: node[last]}
    return tree


def _shorthand_key(key: str, value) -> str:
    """An override of a shorthand section by a plain name sets its name key (``flow.turbulence.model``)."""
    if key in shorthand_sections() and not isinstance(value, dict):
        return f"{key}.{law_sections()[key][0]}"
    return key


def _set_path(tree: dict, key: str, value, origin: str):
    parts = key.split(".")
    if not all(parts):
        raise SceneError(key, value, "expected a dotted key such as flow.shields")
    node = tree
    for i, part in enumerate(parts[:-1]):
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise SceneError(".".join(parts[: i + 1]), nxt, f"is a value, cannot set {key} below it ({origin})")
        node = nxt
    node[parts[-1]] = value


def _del_path(tree: dict, key: str):
    parts = key.split(".")
    node = tree
    for part in parts[:-1]:
        node = node.get(part)
        if not isinstance(node, dict):
            return
    node.pop(parts[-1], None)


def _split_sections(tree: dict) -> dict[str, dict[str, Any]]:
    """Nested TOML tables -> {section path: {key: value}}, refusing unknown sections."""
    out: dict[str, dict[str, Any]] = {}
    sections = all_sections()

    def walk(node: dict, prefix: str):
        for key, val in node.items():
            if not isinstance(key, str) or not key:
                raise SceneError(prefix or "<scene>", key, "expected a non-empty key")
            path = f"{prefix}.{key}" if prefix else key
            if path == OBSERVERS:
                continue  # resolved by _observers
            if isinstance(val, dict) and path in sections:
                out.setdefault(path, {})
                walk(val, path)
            elif path in sections:
                raise SceneError(path, val, f"expected a table of keys [{path}], not a value")
            elif prefix == "":
                raise SceneError(path, val, f"unknown section; expected one of {', '.join(sections)}")
            else:
                out.setdefault(prefix, {})[key] = val

    if not isinstance(tree, dict):
        raise SceneError("<scene>", tree, "expected a table of sections")
    walk(tree, "")
    return out


class Scene:
    """A checked scene: ``tree`` (every default filled, values as written) and ``si`` (SI floats).

    ``laws`` holds the law object of every slot (:data:`saltation.laws.slots.SLOTS`), by slot name
    (``laws["contact"]``); ``integrator`` the Integrator
    class of ``run.integrator``; ``observers`` the ``[[observers]]`` entries
    (:class:`NamedObserver`).
    """

    def __init__(self, tree: dict, si: dict, laws: dict, base_dir: Path, integrator: type | None = None,
                 observers: tuple = ()):
        self.tree = tree
        self.si = si
        self.laws = laws
        self.base_dir = base_dir
        self.integrator = integrator
        self.observers = tuple(observers)

    # -- derived quantities -------------------------------------------------
    @property
    def shear_velocity(self) -> float:
        """u_* [m/s], from flow.shear_velocity or from flow.shields through Eq. 16."""
        return self.si["flow.shear_velocity"]

    def to_toml(self) -> str:
        return tomli_w.dumps(self.tree)

    def to_dict(self) -> dict:
        return copy.deepcopy(self.tree)

    def digest(self, sections=None) -> str:
        """sha256 of the resolved tree (or of some of its sections)."""
        part = self.tree if sections is None else {k: self.tree.get(k) for k in sections}
        return hashlib.sha256(json.dumps(part, sort_keys=True, default=str).encode()).hexdigest()

    def grain_file(self) -> Path | None:
        f = self.tree["grains"]["file"]
        if not f:
            return None
        p = Path(f)
        return p if p.is_absolute() else (self.base_dir / p)

    def __repr__(self):
        return f"Scene(sigma_phi={self.tree['grains']['size'].get('sigma_phi')}, u_*={self.shear_velocity:.4g} m/s)"


def load_scene(source: str | Path | dict | None = None, overrides=(), *, text: str | None = None) -> Scene:
    """Load and check a scene.

    ``source`` is a TOML file path, a dict of the same structure, or None for
    the embedded paper scene; ``text`` may give TOML text directly.
    ``overrides`` are ``"KEY=VALUE"`` strings (as ``--set``) or (key, value)
    pairs; an override of ``flow.shields`` replaces ``flow.shear_velocity``
    and vice versa, and an override that switches a law (the name key of a
    law slot's section, e.g. ``contact.law``, or a slot's shorthand such as
    ``flow.turbulence``) drops the old law's parameters of the scene,
    so the new law starts from its own defaults plus what the overrides set.
    """
    base_dir = Path.cwd()
    if isinstance(source, dict):
        tree = copy.deepcopy(source)
    else:
        if text is None:
            if source is None:
                text = default_scene_text()
            else:
                path = Path(source)
                try:
                    text = path.read_text()
                except OSError as exc:
                    raise SceneError("<scene>", str(source), f"cannot read the file ({exc.strerror})") from None
                base_dir = path.resolve().parent
        try:
            tree = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError("<scene>", str(source or "<text>"), f"not valid TOML ({exc})") from None

    _expand_shorthands(tree)
    user = _split_sections(tree)
    if all(k in user.get("flow", {}) for k in ("shields", "shear_velocity")):
        raise SceneError("flow.shear_velocity", user["flow"]["shear_velocity"],
                         "give either flow.shields or flow.shear_velocity, not both")
    parsed = [parse_override(item) if isinstance(item, str) else tuple(item) for item in overrides]
    parsed = [(_shorthand_key(key, value), value) for key, value in parsed]
    names = law_name_keys()
    fixed_keys = schema_table()
    switched = {names[key] for key, value in parsed
                if key in names and value != user.get(names[key], {}).get(key.rpartition(".")[2])}
    for section in switched:  # a law switch: the old law's parameters go; fixed keys and sub-tables stay
        for key in list(user.get(section, {})):
            if key not in fixed_keys.get(section, {}):
                _del_path(tree, f"{section}.{key}")
    for key, value in parsed:
        if key in EXCLUSIVE:
            for other in EXCLUSIVE:
                _del_path(tree, other)
        _set_path(tree, key, value, "override")
    user = _split_sections(tree)
    return _resolve(user, base_dir, tree.get(OBSERVERS, []))


def _observers(entries) -> tuple[list, list]:
    """``[[observers]]`` -> (the entries as written, NamedObserver per entry)."""
    if isinstance(entries, dict):
        raise SceneError(OBSERVERS, entries, "expected an array of tables, written [[observers]] (two brackets), "
                                             "one per observer")
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise SceneError(OBSERVERS, entries, 'expected an array of tables: [[observers]] name = "module:Class"')
    named = []
    for k, entry in enumerate(entries):
        path = f"{OBSERVERS}[{k}]"
        params = dict(entry)
        if "name" not in params:
            raise SceneError(f"{path}.name", None, "expected the observer's registered name or 'module:Class'")
        cls = registry.resolve("observers", params.pop("name"), f"{path}.name")
        if cls.parameter_fields():
            kwargs = cls.check_parameters(params, path)
        else:  # an observer without declared parameters gets them as written
            kwargs = params
        named.append(NamedObserver(cls, kwargs, path))
    return [dict(e) for e in entries], named


def _resolve(user: dict[str, dict], base_dir: Path, observer_entries=None) -> Scene:
    resolved: dict[str, dict] = {}
    si: dict[str, Any] = {}
    laws: dict[str, Any] = {}
    table = schema_table()
    sections = law_sections()
    for section in table:
        given = dict(user.get(section, {}))
        fixed = table[section]
        out: dict[str, Any] = {}
        for key, spec in fixed.items():
            path = f"{section}.{key}"
            if key in given:
                raw = given.pop(key)
            elif spec.optional:
                continue
            else:
                raw = spec.default
            si[path] = check(path, raw, spec)
            out[key] = raw
        if section in OPEN_SECTIONS:
            for key, raw in given.items():
                path = f"{section}.{key}"
                si[path] = check(path, raw, Spec("window", None, ""))
                out[key] = raw
            given = {}
        if section in sections:
            name_key, group = sections[section]
            cls = registry.resolve(group, out[name_key], f"{section}.{name_key}")
            fields = {f.name: f for f in cls.parameter_fields()}
            unknown = [k for k in given if k not in fields]
            if unknown:
                expected = sorted(set(fixed) | set(fields))
                k = unknown[0]
                raise SceneError(f"{section}.{k}", given[k], f"unknown key; expected one of {', '.join(expected)}")
            law = cls.from_scene(given, section)
            laws[SLOTS.by_section(section).name] = law
            for name, default in cls.scene_defaults().items():
                out[name] = given.get(name, default)
                si[f"{section}.{name}"] = getattr(law, name)
            given = {}
        if given:
            k = next(iter(given))
            raise SceneError(f"{section}.{k}", given[k], f"unknown key; expected one of {', '.join(fixed)}")
        # nest into the resolved tree
        node = resolved
        parts = section.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node.setdefault(parts[-1], {}).update(out)

    if si["grains.density"] <= si["fluid.density"]:
        raise SceneError("grains.density", resolved["grains"]["density"],
                         f"expected a grain density above the fluid density ({resolved['fluid']['density']})")
    if "flow.shields" not in si and "flow.shear_velocity" not in si:
        spec = table["flow"]["shields"]
        si["flow.shields"] = check("flow.shields", spec.default, spec)
        resolved["flow"]["shields"] = spec.default
    # Eq. 16 (laws/shields.py), with the size law's d50,b (the fixed grains' diameter where the law sets none)
    d50 = laws["size"].median_diameter()
    d50 = si["bed.fixed_diameter"] if d50 is None else d50
    dens = (si["grains.density"], si["fluid.density"], si["domain.gravity"], d50)
    if "flow.shields" in si:
        u = shields.shear_velocity(si["flow.shields"], *dens)
        if math.isnan(u):
            if si["flow.shields"] != 0 and laws["flow"].has_grid:
                raise SceneError("flow.shields", resolved["flow"]["shields"],
                                 "cannot be converted to a shear velocity with zero gravity or fluid density; "
                                 "give flow.shear_velocity")
            u = 0.0
        si["flow.shear_velocity"] = u
    else:
        si["flow.shields"] = shields.shields_number(si["flow.shear_velocity"], *dens)
    si["flow.schedule"] = _schedule(resolved, si, dens)
    _cross_checks(resolved, si, d50)
    integrator = registry.resolve("integrators", resolved["run"]["integrator"], "run.integrator")
    written, named = _observers([] if observer_entries is None else observer_entries)
    if written:
        resolved[OBSERVERS] = written
    return Scene(resolved, si, laws, base_dir, integrator, named)


def _schedule(tree: dict, si: dict, dens: tuple) -> tuple:
    """``[flow.schedule]`` as ((time [s], u_* [m/s]), ...): its Shields numbers through Eq. 16 (laws/shields.py)."""
    times, numbers = si["flow.schedule.times"], si["flow.schedule.shields"]
    if len(times) != len(numbers):
        raise SceneError("flow.schedule.shields", tree["flow"]["schedule"]["shields"],
                         f"expected one Shields number per time of flow.schedule.times ({len(times)})")
    out = []
    for k, (t, theta) in enumerate(zip(times, numbers)):
        u = shields.shear_velocity(theta, *dens)
        if math.isnan(u):
            raise SceneError(f"flow.schedule.shields[{k}]", theta, "cannot be converted to a shear velocity with "
                                                                   "zero gravity or fluid density")
        out.append((t, u))
    return tuple(out)


def _cross_checks(tree: dict, si: dict, d50: float):
    """Keys that are fine alone but not together (``d50``: the sample's d50,b [m], the fixed grains' diameter where
    the size law sets none)."""
    if tree["domain"]["x_boundary"] == "periodic":
        for key, default in (("outflow_fraction", 1.0), ("outflow_stop", 0.5)):
            if si[f"domain.{key}"] != default:
                raise SceneError(f"domain.{key}", tree["domain"][key],
                                 'acts only with domain.x_boundary = "outflow" (the periodic domain loses no grain); '
                                 f'set domain.x_boundary = "outflow", or leave domain.{key} at {default:g}')
    _check_cell_grid(tree, si, d50)
    if si["flow.grid_spacing"] > si["domain.height"]:
        raise SceneError("flow.grid_spacing", tree["flow"]["grid_spacing"],
                         f"expected a grid spacing no larger than domain.height = {tree['domain']['height']}")
    if not tree["grains"]["file"] and si["grains.count"] > 0 and si["domain.height"] < si["bed.placement_height"]:
        raise SceneError("domain.height", tree["domain"]["height"],
                         f"expected a domain at least as high as bed.placement_height = "
                         f"{tree['bed']['placement_height']}, below which the bed's grains are placed")


#: The most cells the neighbour grid of a scene may need (kernels/neighbours.py: cells ``max d + run.skin`` wide
#: and high, over the domain's length and, at most 4096 rows, its height): 2^26 cells hold their counts and
#: offsets in about 1 GiB.
MAX_NEIGHBOUR_CELLS = 2 ** 26


def neighbour_cells(si: dict, d50: float) -> tuple[int, int, float, str]:
    """An upper bound of the neighbour cell grid a scene's generated grains get (kernels/neighbours.py:
    ``_cell_grid``): ``(columns, rows, cell, what)``. The real cells are ``max d + run.skin`` wide, and the largest
    grain is at least ``bed.fixed_diameter`` where there are fixed grains and at least the sample's d50 ``d50``
    [m] (half the mobile volume is coarser), so ``cell`` = that diameter + the skin is no larger than the real cell
    and the counts are no smaller than the real ones; the rows are taken over ``domain.height`` (the grains'
    height span, at most 4096 rows). ``what`` names the diameter used."""
    fixed = si["bed.fixed_diameter"] if si["bed.fixed_count"] > 0 else 0.0
    d, what = (fixed, "bed.fixed_diameter") if fixed >= d50 else (d50, "the sample's d50")
    cut = d + si["run.skin"]
    return math.floor(si["domain.length"] / cut), min(4096, math.floor(si["domain.height"] / cut) + 1), cut, what


def _check_cell_grid(tree: dict, si: dict, d50: float):
    """Refuse a domain whose neighbour cell grid would not fit in memory (a domain of hundreds of metres: the grid
    is as long as the domain, however few grains it holds), naming ``domain.length`` (:func:`neighbour_cells`).
    A scene of a grain file is not checked here: its diameters are known once the file is read."""
    if tree["grains"]["file"]:
        return
    columns, rows, cut, what = neighbour_cells(si, d50)
    if columns * rows > MAX_NEIGHBOUR_CELLS:
        longest = MAX_NEIGHBOUR_CELLS // rows * cut
        raise SceneError("domain.length", tree["domain"]["length"],
                         f"gives a neighbour cell grid of about {columns:,} x {rows:,} cells of "
                         f"{cut * 1e6:.0f} um ({what} + run.skin) over domain.length x domain.height, "
                         f"more than the {MAX_NEIGHBOUR_CELLS:,} that fit in about 1 GiB; expected a domain.length "
                         f"of at most {longest:.3g} m at this domain.height, or a lower domain.height")
