"""What the paper's study adds to a campaign's summary: the names of its dimensions, its fixed coordinates and its
statistics over the seeds (the summary hooks of :class:`saltation.campaign.study.Study`; the whole study, with its
figures and commands, is :class:`.study.PaperStudy`)."""

from __future__ import annotations

from ...campaign.study import Coordinate, Study


class PaperSummary(Study):
    """The paper's study as the summary sees it: ``sigma_phi``, ``shields`` and ``shear_velocity`` named, ``sigma_phi``
    and ``shields`` fixed where the campaign fixes them, the statistics of :mod:`.statistics` added."""

    name = "paper"
    description = ("Campmans & Wijnberg (2022): transport over beds of sigma_phi 0 ... 0.5 under Theta 0.01 ... 0.07, "
                   "with the statistics over the seeds")
    dimensions = {
        "grains.size.sigma_phi": Coordinate("sigma_phi", "1", "standard deviation of the bed's log-normal size "
                                                              "distribution in phi units (sigma_phi, Sec. 2.4)"),
        "flow.shields": Coordinate("shields", "1", "Shields number Theta of the wind (Eq. 16)"),
        "flow.shear_velocity": Coordinate("shear_velocity", "m/s", "shear velocity u_* of the wind"),
    }
    fixed_coordinates = {
        "grains.size.sigma_phi": Coordinate("sigma_phi", "1", "standard deviation of the bed's size distribution in "
                                                              "phi units (fixed)"),
        "flow.shields": Coordinate("shields", "1", "Shields number Theta of the wind (Eq. 16; fixed)"),
    }

    @property
    def statistics_variables(self):
        from .statistics import VARIABLES

        return tuple(VARIABLES)

    def summary_statistics(self, ds):
        from .statistics import add_statistics

        return add_statistics(ds)
