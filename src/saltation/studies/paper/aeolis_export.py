"""``saltation export aeolis DIR -o OUT``: a kept campaign as an AeoLiS 3.x model of a 1D strip of its bed.

What the model holds (``io/aeolis.py`` writes it; AeoLiS is not imported):

- the grain fractions: the bed's size classes of one sample (``--sigma-phi``, default the widest the campaign
  has; a campaign that sweeps no ``sigma_phi``, such as the bimodal bed of docs/armouring.md, is one sample,
  averaged over its members, and needs ``--defaults``) merged into classes 0.5 phi wide, each at its volume-weighted geometric-mean diameter, with the bed's
  volume fractions (``grain_size``, ``grain_dist``);
- the transport law: ``method_transport = bagnold`` with ``Cb`` and ``Aa`` fitted to the sample's steady flux
  (:mod:`.transport_law`; ``--defaults`` writes AeoLiS's own 1.5 and 0.085 instead) and the bed interaction
  parameter ``bi`` (``--bi``, default 1: the fractions weighted by the bed alone; it matters only away from
  saturation, in supply-limited runs, where :func:`.armouring.fit_bi` fits it); the fit's values and reduced
  chi-square are in the file's header;
- with ``--sheltering``, AeoLiS's roughness correction of the threshold by the fractions the wind cannot move
  (``th_sheltering``, Raupach et al. 1993 with AeoLiS's sigma 4.2 and beta 130, studies/paper/deflation.py) and
  its ``m`` (:data:`SHELTERING_M`: AeoLiS 3.0.1 has no default for it);
- the paper scene's densities (``rhog`` 2700, ``rhoa`` 1.225 kg/m^3, as the fit uses), gravity and the von
  Karman constant;
- a 1D grid: ``nx`` cells of ``dx`` (default 100 x 1 m), flat, with bed layers 2 d50,b thick
  (``layer_thickness``, the scale of an armour, not AeoLiS's centimetres);
- a steady wind for ``tstop`` (default 1 h) at the campaign's shear velocity for ``--shields`` (default 0.04,
  u* by Eq. 16 with the bed's d50,b), or at ``--shear-velocity`` (a speed with its unit, e.g. ``"0.4 m/s"``), given as the speed at ``z = 10 m`` over a roughness ``k = 1 mm``
  (``method_roughness = constant``: AeoLiS takes u* = kappa u_z / ln(z / k)), from 270 degrees nautical (along
  +x with ``alfa = 0``).

Every key written is one of AeoLiS 3.0.1's (``tests/test_aeolis_export.py`` checks them).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...core.errors import SceneError
from ...core.units import UnitParseError, to_si
from ...io.aeolis import write_model
from .statistics import SEED, with_seed
from .summaries import open_summaries
from .transport_law import AEOLIS_AA, AEOLIS_CB, fit_bagnold

#: The wind's measurement height [m] and the roughness [m] written (AeoLiS's defaults).
WIND_HEIGHT = 10.0
ROUGHNESS = 1e-3
KAPPA = 0.41
#: The stress ratio m of AeoLiS's sheltering (Raupach et al. 1993; studies/paper/deflation.py). AeoLiS 3.0.1 reads
#: it but has no default for it (``constants.py`` has it commented out), so ``th_sheltering`` alone stops with
#: KeyError 'm': the export writes it with the value of that comment.
SHELTERING_M = 0.5
#: Width of the exported size classes [phi].
CLASS_WIDTH_PHI = 0.5


def fractions(ds, sigma_phi: float | None) -> tuple[np.ndarray, np.ndarray, float]:
    """The bed's classes of one sample merged into :data:`CLASS_WIDTH_PHI` phi: (diameters [m], volume fractions
    summing to 1, d50,b [m]). ``sigma_phi`` None: a campaign of one sample (no ``sigma_phi`` dimension, e.g. the
    bimodal bed of docs/armouring.md), its fractions averaged over every member."""
    pick = {} if sigma_phi is None else {"sigma_phi": sigma_phi}
    vf = ds["bed_volume_fraction"].sel(pick)
    vf = vf.mean([k for k in vf.dims if k != "diameter"]).values
    d = ds["diameter"].values
    ok = np.isfinite(vf) & (vf > 0)
    d, vf = d[ok], vf[ok] / vf[ok].sum()
    phi = -np.log2(d / 1e-3)
    edges = np.floor(phi.min() / CLASS_WIDTH_PHI) * CLASS_WIDTH_PHI
    cls = np.floor((phi - edges) / CLASS_WIDTH_PHI + 1e-9).astype(int)
    sizes, dist = [], []
    for c in np.unique(cls):
        sel = cls == c
        w = vf[sel]
        sizes.append(float(np.exp(np.sum(w * np.log(d[sel])) / w.sum())))
        dist.append(float(w.sum()))
    order = np.argsort(sizes)
    d50 = float(np.nanmean(ds["d50_bed"].sel(pick).values))
    return np.asarray(sizes)[order], np.asarray(dist)[order], d50


def export_aeolis(sources, out, sigma_phi: float | None = None, shields: float = 0.04, defaults: bool = False,
                  bi: float = 1.0, shear_velocity: str | None = None, sheltering: bool = False, nx: int = 100, dx: float = 1.0, tstop: float = 3600.0, rho_p: float = 2700.0,
                  rho_a: float = 1.225, g: float = 9.81) -> Path:
    """Write the model folder ``out`` (see the module docstring); returns the path of ``aeolis.txt``."""
    if not (isinstance(bi, (int, float)) and 0.0 <= bi <= 1.0):
        raise SceneError("--bi", bi, "expected AeoLiS's bed interaction parameter, from 0 to 1")
    u_given = None
    if shear_velocity is not None:
        try:
            u_given = to_si(shear_velocity, "[length]/[time]")
        except UnitParseError as e:
            raise SceneError("--shear-velocity", shear_velocity, f"expected a speed, e.g. \"0.4 m/s\" ({e})") from None
        if not u_given > 0:
            raise SceneError("--shear-velocity", shear_velocity, "expected a positive speed")
    ds = with_seed(open_summaries(sources))
    if "sigma_phi" in ds.dims:
        samples = [float(v) for v in ds["sigma_phi"].values]
        s = max(samples) if sigma_phi is None else float(sigma_phi)
        if not any(math.isclose(s, v) for v in samples):
            raise SceneError("--sigma-phi", s, "expected one of the campaign's samples "
                                               f"({', '.join(f'{v:g}' for v in samples)})")
        s = next(v for v in samples if math.isclose(s, v))
    elif sigma_phi is not None:
        raise SceneError("--sigma-phi", sigma_phi, "this campaign has one sample (no sigma_phi swept); leave it out")
    elif not defaults:
        raise SceneError("--defaults", "", "a campaign of one sample cannot fit Cb and Aa over sigma_phi and Theta; "
                                           "give --defaults for AeoLiS's own")
    else:
        s = None
    d, w, d50 = fractions(ds, s)
    if defaults:
        cb, aa, note = AEOLIS_CB, AEOLIS_AA, "AeoLiS's default Cb and Aa (--defaults)"
    else:
        fit = fit_bagnold(sources).get(s)
        if fit is None:
            raise SceneError("--sigma-phi", s, "has fewer than three Shields numbers with two moving seeds to fit "
                                               "Cb and Aa on; give --defaults for AeoLiS's own")
        cb, aa = fit["cb"], fit["aa"]
        if fit["aa_at_bound"]:  # the fit's bound, Aa = 0: write it as 0, not as the optimiser's round-off above it
            aa, aa_text = 0.0, "Aa = 0 (at the fit's bound: no SE)"
        else:
            aa_text = f"Aa = {aa:.4g} +- {fit['aa_se']:.2g}"
        note = (f"Cb = {cb:.4g} +- {fit['cb_se']:.2g}, {aa_text} fitted to the steady flux "
                f"(reduced chi-square {fit['chi2_dof']:.3g}; studies/paper/transport_law.py)")
    u_star = u_given if u_given is not None else math.sqrt(shields * (rho_p - rho_a) * g * d50 / rho_a)
    shields = u_star**2 * rho_a / ((rho_p - rho_a) * g * d50)
    u_z = u_star * math.log(WIND_HEIGHT / ROUGHNESS) / KAPPA
    params = {
        "tstart": 0.0, "tstop": float(tstop), "dt": 60.0, "output_times": 60.0, "output_vars": ["zb", "qs", "mass"],
        "nx": int(nx), "ny": 0, "dx": float(dx),
        "process_wind": True, "process_transport": True, "process_bedupdate": True, "process_threshold": True,
        "th_grainsize": True, "th_bedslope": False, "th_moisture": False, "th_drylayer": False,
        "th_humidity": False, "th_salt": False, "th_sheltering": bool(sheltering),
        "g": g, "rhoa": rho_a, "rhog": rho_p, "kappa": KAPPA, "z": WIND_HEIGHT, "k": ROUGHNESS,
        "wind_convention": "nautical", "alfa": 0.0,
        "method_roughness": "constant", "method_transport": "bagnold", "Cb": float(cb), "Aa": float(aa),
        "bi": float(bi),
        "nlayers": 3, "layer_thickness": 2.0 * d50, "grain_size": list(d), "grain_dist": list(w),
    }
    if sheltering:
        params["m"] = SHELTERING_M
    sample = "the campaign's one sample" if s is None else f"sigma_phi = {s:g}"
    header = (f"AeoLiS 3.x model of a 1D strip of the bed of {sample} (d50,b = {d50 * 1e6:.1f} um) under "
              f"Theta = {shields:g}, u* = {u_star:.4f} m/s\n(written by saltation export aeolis from "
              f"{' '.join(str(x) for x in ([sources] if isinstance(sources, (str, Path)) else sources))})\n{note}\n"
              + (f"bi = {float(bi):g} (--bi)" if bi != 1.0
                 else "bi = 1 (the default; it matters away from saturation only)"))
    x = np.arange(nx + 1) * dx
    wind = [(0.0, u_z, 270.0), (float(tstop), u_z, 270.0)]
    return write_model(out, params, x, wind, header=header)
