"""Studies on the campaign machinery: one package each, plugged in through :class:`saltation.campaign.study.Study`.

A study reads the summaries of its campaigns (the statistics it adds to them, its figures, tables and
findings) and lives apart from the machinery that runs them: ``saltation.campaign`` and everything below
it never import a study; they find it by name (entry-point group ``saltation.studies``) or by import path
(:func:`saltation.campaign.study.load_study`), as a campaign file names it (``[campaign] study``).

- :mod:`saltation.studies.paper`: the study of Campmans & Wijnberg (2022), the figures, findings and
  statistics over the seeds of the shipped campaigns.
"""
