"""Studies: what a campaign's summary is read by (statistics, figures, tables), plugged in through one interface.

The campaign machinery (files, members, runs, records, ``summary.nc``) runs any sweep and knows no
study. A *study* is a subclass of :class:`Study` that declares

- how it names and describes the scene keys it sweeps (:attr:`Study.dimensions`) and the scene keys
  that ``summary.nc`` holds as scalar coordinates where a campaign fixes them
  (:attr:`Study.fixed_coordinates`);
- the variables it adds to a summary (:meth:`Study.summary_statistics`, after every build and every
  combination of summaries; :attr:`Study.statistics_variables` names them);
- its figures (:meth:`Study.figures`, drawn by ``saltation campaign figures``) and its own commands
  (:meth:`Study.commands`: subcommands of ``saltation campaign``; a read-only one may make a block of a
  Markdown page, campaign/docblocks.py).

A campaign file names its study (``[campaign] study = "NAME"``, default :data:`DEFAULT_STUDY`, ``"none"``
for none), and so does its index ``campaign.json`` and its summary (attribute ``study``). A name is
looked up in the entry-point group :data:`GROUP` (``[project.entry-points."saltation.studies"]
NAME = "package.module:StudyClass"``), or it is an import path ``"package.module:StudyClass"``. Nothing in
the package imports a study but :func:`load_study`.

>>> from saltation.campaign.study import Study, load_study
>>> none = load_study("none")
>>> none.name, none.dimensions, none.commands()
('none', {}, [])
>>> isinstance(load_study(DEFAULT_STUDY), Study)
True
"""

from __future__ import annotations

import argparse
import warnings
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from ..core.errors import SceneError
from ..core.imports import import_object

#: The entry-point group of studies.
GROUP = "saltation.studies"
#: The study of a campaign (or an index, or a summary) that names none: the package's own.
DEFAULT_STUDY = "paper"
#: The name of no study: a summary without study variables, no figures, no commands.
NO_STUDY = "none"


class StudyWarning(UserWarning):
    """An installed study that cannot be loaded, or whose command clashes with another: skipped."""


@dataclass(frozen=True)
class Coordinate:
    """A name, units and long name for a scene key in the summary (a dimension or a scalar coordinate)."""

    name: str
    units: str
    long_name: str


@dataclass(frozen=True)
class Command:
    """A subcommand ``saltation campaign NAME`` of a study.

    ``add_arguments(parser)`` declares its arguments, ``run(args)`` runs it and returns the exit status.
    A ``read_only`` command only reads campaign folders and prints text, so a block of a page may be its
    output (``saltation campaign doc-blocks``), unless one of ``writing_options`` is given.
    """

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    read_only: bool = False
    writing_options: tuple[str, ...] = ()


class Study:
    """The hooks of a study; the base class is no study (its hooks change nothing)."""

    #: the name a campaign file gives in ``[campaign] study``
    name: str = NO_STUDY
    description: str = "no study: the summary holds the members' results only"
    #: scene key -> how a swept dimension of that key is named and described in the index and the summary
    dimensions: Mapping[str, Coordinate] = {}
    #: scene key -> the scalar coordinate ``summary.nc`` holds where every member has the same value
    fixed_coordinates: Mapping[str, Coordinate] = {}
    #: the variables :meth:`summary_statistics` adds (dropped before summaries are combined)
    statistics_variables: Collection[str] = ()
    #: one line for the help of ``saltation campaign figures``
    figures_help: str = ""

    def summary_statistics(self, ds):
        """``ds`` (a summary, or several combined along ``seed``) with the study's variables (re)computed."""
        return ds

    def figures(self, sources, outdir, formats=("png", "pdf")) -> list[Path]:
        """Draw the study's figures from ``sources`` (campaign folders, ``summary.nc`` files or Datasets, combined
        along ``seed``) into ``outdir``; the paths written."""
        raise SceneError("study", self.name, "has no figures")

    def commands(self) -> list[Command]:
        """The study's own subcommands of ``saltation campaign``."""
        return []

    def exporters(self) -> Mapping[str, Callable[..., Path]]:
        """The formats ``saltation export FORMAT DIR -o OUT`` writes for this study: name -> ``f(sources, out,
        **options)`` returning the main file written."""
        return {}


_loaded: dict[str, Study] = {}


def _entry_points() -> dict[str, metadata.EntryPoint]:
    try:
        eps = metadata.entry_points(group=GROUP)
    except Exception:  # a broken distribution's metadata: no study from it
        return {}
    return {ep.name: ep for ep in sorted(eps, key=lambda e: (e.name, e.value))}


def installed() -> list[str]:
    """The names of the studies installed (entry-point group :data:`GROUP`), and ``"none"``."""
    return sorted({NO_STUDY, *_entry_points()})


def _instance(obj, what: str) -> Study:
    if isinstance(obj, type) and issubclass(obj, Study):
        obj = obj()
    if not isinstance(obj, Study):
        raise TypeError(f"{what} is not a subclass of {Study.__module__}.Study")
    return obj


def load_study(name: str | Study | None = None, path: str = "campaign.study") -> Study:
    """The study of a name (installed, see :func:`installed`), an import path ``"module:Class"``, a
    :class:`Study` (returned as it is), or None (:data:`DEFAULT_STUDY`). A name that is none of these is a
    :class:`SceneError` at ``path``."""
    if isinstance(name, Study):
        return name
    if name is None or name == "":
        name = DEFAULT_STUDY
    if not isinstance(name, str):
        raise SceneError(path, name, "expected the name of a study or an import path 'module:Class'")
    if name in _loaded:
        return _loaded[name]
    if name == NO_STUDY:
        study = Study()
    else:
        eps = _entry_points()
        try:
            if name in eps:
                study = _instance(eps[name].load(), f"entry point {name} = {eps[name].value!r}")
            elif ":" in name:
                study = _instance(import_object(name), name)
            else:
                raise SceneError(path, name, f"expected an installed study ({', '.join(installed())}; entry-point "
                                             f"group {GROUP}) or an import path 'module:Class'")
        except SceneError:
            raise
        except Exception as exc:
            raise SceneError(path, name, f"cannot load the study ({type(exc).__name__}: {exc})") from None
    _loaded[name] = study
    return study


def available_studies() -> list[Study]:
    """Every installed study that loads, in name order (one that does not gives a :class:`StudyWarning`)."""
    out = []
    for name in installed():
        if name == NO_STUDY:
            continue
        try:
            out.append(load_study(name))
        except SceneError as exc:
            warnings.warn(f"study {name!r} of {GROUP} is skipped: {exc}", StudyWarning, stacklevel=2)
    return out


def study_of(source) -> str:
    """The name of the study a campaign folder (its ``campaign.json``), a summary file or a Dataset was made
    for (:data:`DEFAULT_STUDY` where it names none)."""
    import json

    if isinstance(source, (str, Path)):
        path = Path(source)
        if path.is_dir() and (path / "campaign.json").is_file():
            try:
                return json.loads((path / "campaign.json").read_text()).get("study") or DEFAULT_STUDY
            except (OSError, ValueError):
                return DEFAULT_STUDY
        if path.is_dir():
            path = path / "summary.nc"
        if not path.is_file():
            return DEFAULT_STUDY
        import xarray as xr

        try:
            with xr.open_dataset(path, engine="netcdf4") as ds:
                return ds.attrs.get("study") or DEFAULT_STUDY
        except Exception:
            return DEFAULT_STUDY
    attrs = getattr(source, "attrs", {}) or {}
    return attrs.get("study") or DEFAULT_STUDY


def study_of_sources(sources, study=None) -> Study:
    """The study of ``sources`` (one or several; see :func:`study_of`): ``study`` when given, else the one they
    all name (a :class:`SceneError` when they name different ones)."""
    if study is not None:
        return load_study(study, "--study")
    if isinstance(sources, (str, Path)) or hasattr(sources, "attrs"):
        sources = [sources]
    names = list(dict.fromkeys(study_of(s) for s in sources))
    if len(names) > 1:
        raise SceneError("DIR", " ".join(str(s) for s in sources), f"expected summaries of one study; they name "
                                                                   f"{', '.join(names)}")
    return load_study(names[0] if names else None)
