"""The summaries the paper's study reads: campaign folders, ``summary.nc`` files or Datasets, several combined
along ``seed``, with the study's statistics (:func:`saltation.campaign.sources.open_summaries`)."""

from __future__ import annotations

from ...campaign.sources import open_summaries as open_campaign_summaries
from .summary_hooks import PaperSummary


def open_summaries(sources):
    """One summary of ``sources`` (see :func:`saltation.campaign.sources.open_summaries`), with the paper's
    statistics (:mod:`.statistics`) whatever study the sources name."""
    return open_campaign_summaries(sources, study=PaperSummary())
