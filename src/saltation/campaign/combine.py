"""Several summaries of one study, made with different seeds, as one summary along ``seed``.

A campaign's seeds (``campaign.seeds``) make a dimension ``seed`` of its summary; campaigns whose members
are the same scenes but for the seed (``paper`` and ``paper-onset``, say) have summaries that
:func:`combine` joins along it: the union of their cells and seeds, a member that none of them has
missing (``run_complete = 0``). The study's variables are computed again on the result
(:func:`.sources.open_summaries`).
"""

from __future__ import annotations

import tomllib

import numpy as np
import xarray as xr

from ..core.errors import SceneError
from .spec import SEED, SEED_KEY, flatten


def campaign_settings(ds) -> tuple | None:
    """(base scene, the [set] overrides) of the campaign a summary came from, or None when it does not say."""
    text = ds.attrs.get("campaign_toml", "")
    if not text:
        return None
    doc = tomllib.loads(text)
    fixed = flatten(doc.get("set", {}))
    fixed.pop(SEED_KEY, None)  # the seed is what may differ
    return doc.get("campaign", {}).get("scene", "paper") or "paper", sorted((k, repr(v)) for k, v in fixed.items())


def _name(ds) -> str:
    return str(ds.attrs.get("campaign", "?"))


def combine(datasets, drop=()) -> xr.Dataset:
    """Summaries of one study with different seeds as one summary along ``seed``: the union of their cells and
    seeds, NaN with ``run_complete = 0`` where none of them has the member. The variables ``drop`` (those a study
    computes from the others, :attr:`.study.Study.statistics_variables`) are left out; the study's
    :meth:`~.study.Study.summary_statistics` computes them again on the result (:func:`.sources.open_summaries`).
    One summary is returned as it is.

    Refused (:class:`SceneError`) unless they sweep the same dimensions over the same flow grid and diameter-bin
    width, come from campaigns with the same base scene and ``[set]`` (when they say), hold the same scalar
    coordinates (the keys their campaigns fix, but the seed), and agree on the digest of every member that more
    than one of them holds.
    """
    datasets = list(datasets)
    if len(datasets) == 1:
        return datasets[0]
    parts = []
    for ds in datasets:
        ds = ds.drop_vars([v for v in drop if v in ds.variables])
        if SEED not in ds.dims:
            if SEED not in ds.coords:
                raise SceneError("summary", _name(ds), "expected a seed coordinate (a summary.nc written by this "
                                                       "version) to combine it with other summaries")
            ds = ds.expand_dims(SEED)
        dims = [d for d in ds["run_complete"].dims if d != SEED] + [SEED]
        parts.append(ds.transpose(*dims, ...))
    first = parts[0]
    member_dims = list(first["run_complete"].dims)
    for p in parts[1:]:
        if sorted(p["run_complete"].dims) != sorted(member_dims):
            raise SceneError("summary", _name(p), f"expected the dimensions {', '.join(member_dims)} of "
                                                  f"{_name(first)} to combine them")
        if p.sizes["z"] != first.sizes["z"] or not np.allclose(p["z"].values, first["z"].values, rtol=0, atol=1e-12):
            raise SceneError("summary", _name(p), f"expected the flow grid of {_name(first)} to combine them")
        if p.attrs.get("diameter_bin_width_phi") != first.attrs.get("diameter_bin_width_phi"):
            raise SceneError("summary", _name(p), f"expected the diameter bins of {_name(first)} to combine them")
        a, b = campaign_settings(first), campaign_settings(p)
        if a is not None and b is not None and a != b:
            raise SceneError("summary", _name(p), f"expected the base scene and [set] of campaign {_name(first)} "
                                                  f"to combine them ({a} != {b})")
        for name in sorted(_scalars(first) | _scalars(p)):
            fixed = [name in _scalars(q) for q in (first, p)]
            if not (all(fixed) and _same(first[name], p[name])):
                raise SceneError("summary", _name(p), f"expected the same fixed {name} as {_name(first)}")
    parts = _union_variables(_common_bins(parts))
    aligned = xr.align(*parts, join="outer")
    out = aligned[0]
    for p in aligned[1:]:
        have = out["run_complete"].fillna(0) > 0
        new = p["run_complete"].fillna(0) > 0
        both = have & new
        if bool(both.any()):
            bad = both & (out["run_digest"] != p["run_digest"])
            if bool(bad.any()):
                idx = np.argwhere(bad.values)[0]
                at = " ".join(f"{d}={bad[d].values[i].item()}" for d, i in zip(bad.dims, idx))
                raise SceneError("summary", _name(p), f"expected the member {at} to be the same run as in "
                                                      f"{_name(out)} (another digest)")
        take = new & ~have
        out = out.assign({name: xr.where(take, p[name], var, keep_attrs=True) if set(member_dims) <= set(var.dims)
                          else var for name, var in out.data_vars.items()})
    out["run_complete"] = out["run_complete"].fillna(0).astype(np.int8)
    out["run_digest"] = out["run_digest"].where(out["run_complete"] > 0, "").astype(object)
    out = out.transpose(*member_dims, ...)
    out.attrs = dict(first.attrs)
    out.attrs.update({"campaign": " + ".join(_name(p) for p in parts), "combined_from": ", ".join(
        _name(p) for p in parts), "members": int(out["run_complete"].size),
        "members_complete": int(out["run_complete"].sum())})
    for name in member_dims:
        out[name].attrs.update(first[name].attrs)
    return out


def _scalars(ds) -> set:
    """The names of the scalar coordinates of a summary (the keys its campaign fixes), but the seed."""
    return {str(n) for n, c in ds.coords.items() if c.ndim == 0 and n != SEED}


def _same(a, b) -> bool:
    x, y = a.values.item(), b.values.item()
    try:
        return float(x) == float(y)
    except (TypeError, ValueError):
        return x == y


def _union_variables(parts):
    """Every summary with the data variables of all of them: a variable a summary lacks (a summary made from light
    records has no variables over grains or wind records, campaign/records.py) is added to it as missing values,
    over its own member dimensions and the other dimensions of the first summary that has it."""
    source = {}
    for p in parts:
        for name in p.data_vars:
            source.setdefault(name, p)
    out = []
    for p in parts:
        add = {}
        for name, src in source.items():
            if name in p.data_vars:
                continue
            t = src[name]
            coords = {d: (p[d].values if d in p.dims else src[d].values) for d in t.dims}
            text = t.dtype.kind in "OUS"
            data = np.full(tuple(len(c) for c in coords.values()), "" if text else np.nan,
                           dtype=object if text else float)
            add[name] = xr.DataArray(data, dims=t.dims, coords=coords, attrs=t.attrs)
        out.append(p.assign(add) if add else p)
    return out


def _common_bins(parts):
    """Put every summary on the union of their diameter bins (matched by their index k, centre = 2^-k w mm);
    a bin a summary lacks holds none of its grains."""
    if any("diameter" not in p.dims for p in parts):
        return parts
    width = float(parts[0].attrs.get("diameter_bin_width_phi", 0.1))
    table = {}
    for p in parts:
        keys = np.rint(p["diameter_phi"].values / width).astype(int)
        for j, k in enumerate(keys):
            table.setdefault(int(k), (float(p["diameter"].values[j]), float(p["diameter_lower"].values[j]),
                                      float(p["diameter_upper"].values[j]), float(p["diameter_phi"].values[j])))
    order = sorted(table, key=lambda k: table[k][0])
    centres = [table[k][0] for k in order]
    out = []
    for p in parts:
        keys = np.rint(p["diameter_phi"].values / width).astype(int)
        p = p.drop_vars(["diameter_lower", "diameter_upper", "diameter_phi"]).assign_coords(
            diameter=[table[int(k)][0] for k in keys])
        done = p["run_complete"].fillna(0) > 0
        filled = p.reindex(diameter=centres)
        for name in ("bed_volume_fraction", "bed_area_fraction", "bed_grain_count", "transport_fraction"):
            if name in filled:
                missing = ~filled["diameter"].isin(p["diameter"].values)
                filled[name] = filled[name].where(~(missing & done), 0.0)
        filled = filled.assign_coords(diameter_lower=("diameter", [table[k][1] for k in order]),
                                      diameter_upper=("diameter", [table[k][2] for k in order]),
                                      diameter_phi=("diameter", [table[k][3] for k in order]))
        for c in ("diameter", "diameter_lower", "diameter_upper", "diameter_phi"):
            filled[c].attrs.update(parts[0][c].attrs)
        out.append(filled)
    return out
