"""Where a study's summary comes from: a campaign folder, a ``summary.nc``, a Dataset, or several combined along
``seed`` (:func:`open_summaries`), with the variables of its study (campaign/study.py). A kept folder of records
without a ``summary.nc`` is summarised in memory."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from ..core.errors import SceneError
from .combine import combine
from .study import Study, study_of_sources


#: summaries built in memory from folders without a summary.nc, by folder, with the state of the files they
#: were built from (the index and every record and output): rebuilt when any of them changes
_BUILT: dict = {}


def _folder_state(folder: Path) -> tuple:
    files = [folder / "campaign.json", *sorted((folder / "records").glob("*.nc")),
             *sorted((folder / "runs").glob("*.nc"))]
    return tuple((p.name, p.stat().st_mtime_ns, p.stat().st_size) for p in files if p.is_file())


def _built_summary(folder: Path, study: Study) -> xr.Dataset:
    """The summary of a campaign folder that has no summary.nc, built in memory from its records and outputs
    (:func:`~saltation.campaign.summary.build_summary`), once per state of its files."""
    from .summary import build_summary

    key = (folder.resolve(), study.name)
    state = _folder_state(folder)
    hit = _BUILT.get(key)
    if hit is None or hit[0] != state:
        _BUILT[key] = (state, build_summary(folder, study=study))
    return _BUILT[key][1]


def open_summaries(sources, study=None) -> xr.Dataset:
    """One summary from a campaign folder or a ``summary.nc`` (or a Dataset), or several combined along ``seed``
    (:func:`.combine.combine`), with the variables of ``study`` (a :class:`~.study.Study` or its name; default:
    the study the sources name) computed again. A campaign folder without a ``summary.nc`` (a kept folder of
    records, ``results/paper``) is summarised in memory from its records and outputs."""
    if isinstance(sources, (str, Path, xr.Dataset)):
        sources = [sources]
    sources = list(sources)
    study = study_of_sources(sources, study)
    datasets = []
    for src in sources:
        if isinstance(src, xr.Dataset):
            datasets.append(src)
            continue
        path = Path(src)
        if path.is_dir() and not (path / "summary.nc").is_file() and (path / "campaign.json").is_file():
            datasets.append(_built_summary(path, study))
            continue
        if path.is_dir():
            path = path / "summary.nc"
        if not path.is_file():
            raise SceneError("DIR", str(src), "expected a campaign folder (with its campaign.json, and a summary.nc "
                                              "or member records or outputs), or a summary.nc")
        with xr.open_dataset(path, engine="netcdf4") as ds:
            datasets.append(ds.load())
    return study.summary_statistics(combine(datasets, drop=study.statistics_variables))
