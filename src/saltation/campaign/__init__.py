"""Campaigns: a parameter study as a file, run on local processes or a Dask cluster, summarised, plotted.

A campaign is a base scene, scene keys to sweep (the full product of their
values), optional seeds and fixed overrides (docs/campaigns.md). The shipped
``paper`` campaign is the paper's 6 x 7 study: ``sigma_phi`` in 0 ... 0.5 and
Theta in 0.01 ... 0.07, 5 s each, with three seeds of every bed sample;
``paper-onset`` adds seeds 4 ... 8 where the onset is decided (sigma_phi <= 0.2,
Theta <= 0.05). The statistics over the seeds are in :mod:`.ensemble`.

>>> from saltation.campaign import load_campaign
>>> paper = load_campaign("paper")
>>> [d.name for d in paper.dims], [len(d.values) for d in paper.dims], len(paper.members)
(['sigma_phi', 'shields', 'seed'], [6, 7, 3], 126)
>>> m = paper.members[0]
>>> m.params, m.file == f"runs/{m.digest}.nc"
({'sigma_phi': 0.0, 'shields': 0.01, 'seed': 1}, True)
>>> len({m.sample for m in paper.members})  # one bed per (sigma_phi, seed), shared by its seven Theta
18
>>> len(load_campaign("paper-onset").members)  # 3 sigma_phi x 5 Theta x 5 seeds
75

Running it (hours on a workstation)::

    from saltation.campaign import run_campaign, build_summary, make_figures
    run_campaign(paper, "paper-study")            # or dask="tcp://scheduler:8786", or dask="local"
    ds = build_summary("paper-study")             # also written as paper-study/summary.nc
    make_figures("paper-study", "paper-figures")  # Figures 1-8, PNG and PDF, error bars over the seeds
    make_figures(["paper-study", "onset-study"], "paper-figures")  # with paper-onset's seeds added
"""

from .executors import DaskExecutor, ProcessExecutor, make_executor
from .figures import make_figures
from .runner import run_campaign, status
from .spec import Campaign, Member, load_campaign, member_digest, read_index
from .summary import build_summary, write_summary

__all__ = ["Campaign", "Member", "load_campaign", "member_digest", "read_index", "run_campaign", "status",
           "ProcessExecutor", "DaskExecutor", "make_executor", "build_summary", "write_summary", "make_figures"]
