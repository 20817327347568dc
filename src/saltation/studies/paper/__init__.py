"""The paper's study: Campmans & Wijnberg (2022) on the campaigns ``paper``, ``paper-onset``, ``turbulence``, ...

Its hook object is :class:`~saltation.studies.paper.study.PaperStudy` (entry point ``paper`` of the group
``saltation.studies``); its modules are named after what they compute:

=====================  ===================================================================================
module                 computes
=====================  ===================================================================================
``statistics``         who transports, onset fractions, means over the seeds with standard errors (the
                       variables it adds to every summary), summaries combined along ``seed``
``tables``             the Markdown tables of those per (sigma_phi, Theta)
``figures``            Figures 1-8 of the paper
``findings``           the paper's findings, each decided by a stated statistic
``flux_level``         the steady flux against the wind-tunnel data of Creyssels et al. (2009)
``height_profiles``    d50,t(z) and q(z) binned above the bed, and the test for a minimum of d50,t(z)
``sensitivity``        the variants of a campaign against its reference, in units of the seed noise
``profiles``           integrals and fits of a flux profile q(z) (shared by the three above)
``reference``          the wind-tunnel data and the densities assumed to scale them
``summaries``          the summaries of campaign folders with the study's statistics
``summary_hooks``      what the study adds to a summary (:class:`PaperSummary`: names, fixed coordinates,
                       statistics); ``study`` adds its figures and commands (:class:`PaperStudy`)
``commands``           its subcommands of ``saltation campaign`` (findings, tables, flux-level, ...)
=====================  ===================================================================================
"""

from .study import PaperStudy

__all__ = ["PaperStudy"]
