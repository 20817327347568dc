"""Campaigns: a parameter study as a file, run on local processes or a Dask cluster, summarised.

A campaign is a base scene, scene keys to sweep (the full product of their
values), optional seeds and variants, and fixed overrides (docs/campaigns.md);
its members are named by the digest of their resolved scene. This package runs
any such sweep into a folder (skipping what is done, resuming what was
interrupted), keeps a small record of each member and builds ``summary.nc``
along the campaign's dimensions. What the summary is read by, the statistics,
figures and tables of a study, plugs in through :class:`~.study.Study`, named
by the campaign file (``[campaign] study``; the package's own is the paper's,
``saltation.studies.paper``) and never imported here but by name.

>>> import tempfile
>>> from pathlib import Path
>>> from saltation.campaign import load_campaign
>>> tmp = tempfile.TemporaryDirectory()
>>> path = Path(tmp.name) / "friction.toml"
>>> _ = path.write_text('[campaign]\\nname = "friction"\\nseeds = [1, 2]\\n'
...                     '[sweep]\\n"contact.friction" = [0.3, 0.6]\\n[set]\\n"run.duration" = "1 s"\\n')
>>> c = load_campaign(path)
>>> [d.name for d in c.dims], [len(d.values) for d in c.dims], len(c.members)
(['friction', 'seed'], [2, 2], 4)
>>> m = c.members[0]
>>> m.params, m.file == f"runs/{m.digest}.nc"
({'friction': 0.3, 'seed': 1}, True)
>>> one = load_campaign(path, seeds=[2])     # as if the file said seeds = [2]: the seed-2 members, file for file
>>> [x.digest for x in one.members] == [x.digest for x in c.members if x.params["seed"] == 2]
True
>>> c.study                                   # the study its summary is made for ([campaign] study)
'paper'
>>> tmp.cleanup()

Running it (hours for the shipped ``paper`` campaign on a workstation)::

    from saltation.campaign import load_campaign, run_campaign, build_summary
    run_campaign(load_campaign("paper"), "paper-study")   # or dask="tcp://scheduler:8786", or dask="local"
    ds = build_summary("paper-study")                    # also written as paper-study/summary.nc
    load_study(ds.attrs["study"]).figures(["paper-study"], "paper-figures")   # the study's figures
"""

from .executors import DaskExecutor, ProcessExecutor, make_executor
from .runner import run_campaign, status
from .sources import open_summaries
from .spec import Campaign, Member, for_folder, load_campaign, member_digest, read_index
from .study import Command, Coordinate, Study, load_study
from .summary import build_summary, write_summary

__all__ = ["Campaign", "Member", "load_campaign", "for_folder", "member_digest", "read_index", "run_campaign",
           "status", "ProcessExecutor", "DaskExecutor", "make_executor", "build_summary", "write_summary",
           "open_summaries", "Study", "Command", "Coordinate", "load_study"]
