"""The hooks of the paper's study (:class:`saltation.campaign.study.Study`): its dimensions, its statistics, its
figures and its commands.

The campaigns shipped with the package name it (``[campaign] study = "paper"``), and it is the study of a
campaign that names none. It names the swept scene keys of the paper ``sigma_phi``, ``shields`` and
``shear_velocity``, holds ``sigma_phi`` and ``shields`` as scalar coordinates of a summary whose campaign
fixes them, adds the statistics over the seeds of :mod:`.statistics` to every summary, draws Figures 1-8
(:mod:`.figures`) and brings the commands ``findings``, ``tables``, ``flux-level``, ``d50-profile`` and
``sensitivity`` (:mod:`.commands`).

>>> from saltation.campaign.study import load_study
>>> paper = load_study("paper")
>>> type(paper).__name__, paper.dimensions["flow.shields"].name
('PaperStudy', 'shields')
>>> [c.name for c in paper.commands()]
['findings', 'tables', 'flux-level', 'd50-profile', 'sensitivity']
"""

from __future__ import annotations

from ...campaign.study import Command
from .summary_hooks import PaperSummary


class PaperStudy(PaperSummary):
    """Campmans & Wijnberg (2022): the statistics over the seeds (:class:`.summary_hooks.PaperSummary`), Figures 1-8,
    the findings, the tables."""

    figures_help = "Figures 1-8 of the paper"

    def figures(self, sources, outdir, formats=("png", "pdf")):
        from .figures import make_figures

        return make_figures(sources, outdir, formats=formats)

    def commands(self) -> list[Command]:
        from . import commands

        return commands.COMMANDS

    def exporters(self):
        from .aeolis_export import export_aeolis

        return {"aeolis": export_aeolis}
