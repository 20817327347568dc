"""The Shields number and the shear velocity (Eq. 16).

``Theta = rho_f u_*^2 / ((rho_p - rho_f) g d50,b)``: the scene gives the wind either as a Shields number
(``flow.shields``) or as a shear velocity (``flow.shear_velocity``); the other follows from the bed's median
diameter ``d50,b`` [m], the grain and fluid densities [kg/m^3] and gravity [m/s^2].

Example
-------
>>> from saltation.laws.shields import shear_velocity, shields_number
>>> u = shear_velocity(0.04, 2700.0, 1.225, 9.81, 250e-6)
>>> round(u, 4), round(shields_number(u, 2700.0, 1.225, 9.81, 250e-6), 6)
(0.4649, 0.04)
"""

from __future__ import annotations

import math


def buoyant_weight_scale(rho_p: float, rho_f: float, g: float, d: float) -> float:
    """``(rho_p - rho_f) g d`` [Pa], the denominator of Eq. 16."""
    return (rho_p - rho_f) * g * d


def shear_velocity(theta: float, rho_p: float, rho_f: float, g: float, d: float) -> float:
    """u_* [m/s] of the Shields number ``theta`` (Eq. 16 solved for u_*); NaN where it is undefined (zero
    gravity or fluid density)."""
    scale = buoyant_weight_scale(rho_p, rho_f, g, d)
    if rho_f <= 0.0 or scale <= 0.0:
        return math.nan
    return math.sqrt(theta * scale / rho_f)


def shields_number(u_star: float, rho_p: float, rho_f: float, g: float, d: float) -> float:
    """Theta of the shear velocity ``u_star`` [m/s] (Eq. 16); NaN where it is undefined."""
    scale = buoyant_weight_scale(rho_p, rho_f, g, d)
    return rho_f * u_star * u_star / scale if scale > 0.0 else math.nan
