"""The paired study of sleeping grains (docs/accuracy.md, Sleeping grains): each metric on - off, per cell.

    python benchmarks/sleeping_study.py DIR [--markdown FILE] [--paused START END]

``DIR`` is the folder of ``saltation campaign run sleeping -o DIR``. For every member pair (the same
sigma_phi, Theta and seed, ``run.sleep.enabled`` false and true) it reads the two outputs (``runs/<digest>.nc``)
and computes the metrics below; per cell (sigma_phi, Theta) the paired differences on - off over the seeds
where both transport (the onset fraction over all seeds), their mean, the 90 % interval of a two one-sided
test (``studies/paper/verdicts.py: paired_equivalence``) and the verdict against the margin stated in
docs/accuracy.md before the runs. Relative margins are taken on the cell's mean with sleeping off.

Metrics of one run (steady window):

- ``Q``: ``total_flux`` [m^2/s];
- ``d50t``: ``d50_transport`` [m] (Eq. 15);
- ``share_above_2cm``: the part of ``flux_profile`` more than 2 cm above the bed surface ``bed_surface_z``;
- ``d50t_0_5mm``, ``d50t_1_2cm``, ``d50t_3_5cm``: d50,t of the band above ``bed_surface_z``, the
  flux-weighted mean of the node medians ``d50_transport_profile`` in it (weights ``flux_profile``);
- ``surface_d50``: at the last snapshot, the volume median of the mobile grains whose tops lie within
  2 d50,b of ``bed_surface_z``;
- ``transports``: steady scaled flux ``Q / (d50,b sqrt(g' d50,b))`` above 1e-4 (the campaigns' criterion);
- ``wall``: ``wall_time_run_s``, the run's wall time (the speed: wall off / on per pair whose two members
  ran on one CPU, ``machine_cpu``, its median per cell, beside the mean share of grains awake over the second
  half of the run with sleeping on). ``--paused START END`` (ISO times, as ``campaign.log`` writes them) leaves
  out of the speed the pairs with a member that was running in that interval (its end in the log minus its
  wall time).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr

from saltation.campaign.records import has_record, record_path
from saltation.laws.sizes import volume_median
from saltation.studies.paper.statistics import TRANSPORT_THRESHOLD
from saltation.studies.paper.verdicts import paired_equivalence

#: metric -> (margin, relative to the cell's mean off?) as stated in docs/accuracy.md before the runs
MARGINS = {"Q": (0.05, True), "d50t": (0.03, True), "share_above_2cm": (0.02, False),
           "d50t_0_5mm": (0.03, True), "d50t_1_2cm": (0.03, True), "d50t_3_5cm": (0.03, True),
           "surface_d50": (0.03, True)}
ONSET_MARGIN = 0.1
BANDS = {"d50t_0_5mm": (0.0, 0.005), "d50t_1_2cm": (0.01, 0.02), "d50t_3_5cm": (0.03, 0.05)}
SLEEP_KEY = "run.sleep.enabled"


def _band_d50(h, q, d50, lo, hi):
    sel = (h >= lo) & (h < hi) & np.isfinite(d50) & (q > 0)
    return float(np.sum(q[sel] * d50[sel]) / np.sum(q[sel])) if sel.any() else math.nan


def _flux_metrics(ds, zb: float) -> dict:
    """Q, d50,t, the share of Q above 2 cm and the banded d50,t of the steady window, from a member's output or
    record (the same variables in both), with the bed surface ``zb`` [m]."""
    w = "steady"
    h = ds["z"].values - zb
    q = ds["flux_profile"].sel(window=w).values
    d50z = ds["d50_transport_profile"].sel(window=w).values
    total = np.sum(np.clip(q, 0, None))
    out = {"Q": float(ds["total_flux"].sel(window=w)), "d50t": float(ds["d50_transport"].sel(window=w)),
           "share_above_2cm": float(np.sum(np.clip(q[h > 0.02], 0, None)) / total) if total > 0 else math.nan}
    for name, (lo, hi) in BANDS.items():
        out[name] = _band_d50(h, q, d50z, lo, hi)
    return out


def _surface_d50(ds, z_last, zb: float) -> float:
    """The volume median of the mobile grains whose tops (``z_last`` + d/2, the last snapshot) lie within 2 d50,b
    of the bed surface ``zb``."""
    d = ds["grain_diameter"].values
    near = (ds["grain_fixed"].values == 0) & (np.abs(z_last + 0.5 * d - zb) <= 2 * float(ds["d50_bed"]))
    return float(volume_median(d[near])) if near.any() else math.nan


def metrics_of_record(path: Path) -> dict:
    """The metrics of one member's record (``records/<digest>.nc``, what the repository keeps, campaign/records.py):
    the same numbers as :func:`metrics` from the same variables, but the surface d50 only where the record keeps
    the last snapshot (seed 1: a "light" record has no grain variables) and no share of grains awake."""
    with xr.open_dataset(path) as ds:
        zb = float(ds["bed_surface_z"])
        out = _flux_metrics(ds, zb)
        kept = "snapshot_z" in ds and "grain" in ds.dims
        out["surface_d50"] = _surface_d50(ds, ds["snapshot_z"].values, zb) if kept else math.nan
        out["transports"] = float(ds["scaled_flux"].sel(window="steady")) > TRANSPORT_THRESHOLD
        out["wall"] = float(ds["wall_time_run"])
        out["machine"] = str(ds.attrs.get("machine_cpu", ""))
        out["awake"] = math.nan
    return out


def metrics(path: Path) -> dict:
    """The metrics of one member's output (module docstring)."""
    with xr.open_dataset(path) as ds:
        zb = float(ds.attrs["bed_surface_z"])
        out = _flux_metrics(ds, zb)
        out["surface_d50"] = _surface_d50(ds, ds["grain_z"].isel(snapshot=-1).values, zb)
        d50b = float(ds["d50_bed"])
        g_red = 9.81 * (1 - float(ds.attrs.get("fluid_density", 1.225)) / float(ds.attrs.get("grain_density", 2650.0)))
        out["transports"] = out["Q"] / (d50b * math.sqrt(g_red * d50b)) > TRANSPORT_THRESHOLD
        out["wall"] = float(ds.attrs["wall_time_run_s"])
        out["machine"] = str(ds.attrs.get("machine_cpu", ""))
        out["awake"] = float(ds["awake_fraction"].values[-max(1, ds["awake_fraction"].size // 2):].mean())
    return out


def _running_in(folder: Path, start: str, end: str) -> set:
    """Digests of the members whose run (as campaign.log records it) overlapped the interval [start, end]."""
    lo, hi = datetime.datetime.fromisoformat(start), datetime.datetime.fromisoformat(end)
    out = set()
    for line in (folder / "campaign.log").read_text().splitlines():
        e = json.loads(line)
        if e.get("event") != "run":
            continue
        t1 = datetime.datetime.fromisoformat(e["time"])
        t0 = t1 - datetime.timedelta(seconds=float(e["wall_s"]))
        if t0 < hi and t1 > lo:
            out.add(e["digest"])
    return out


def pairs(folder: Path) -> dict:
    """(sigma_phi, shields) -> {seed: (metrics off, metrics on)} of the complete pairs in ``folder``."""
    index = json.loads((folder / "campaign.json").read_text())
    runs = {}
    digests = {}
    for m in index["members"]:
        p = {k: v for k, v in m["overrides"]}
        f = folder / m["file"]
        if not f.exists():  # the output is not kept (a clone of the repository): the member's record
            f = record_path(folder, m["digest"])
            if not has_record(folder, m["digest"]):
                continue
        with xr.open_dataset(f) as ds:
            if not int(ds.attrs.get("complete", 0)) and not int(ds.attrs.get("record", 0)):
                continue
            scene = tomllib.loads(ds.attrs["scene"])  # the resolved scene: the keys the campaign did not sweep
        cell = (float(scene["grains"]["size"]["sigma_phi"]), float(scene["flow"]["shields"]))
        seed = int(p["grains.seed"])
        runs.setdefault(cell, {}).setdefault(seed, {})[bool(p[SLEEP_KEY])] = f
        digests[f] = m["digest"]
    out = {}
    for cell, seeds in sorted(runs.items()):
        for seed, both in sorted(seeds.items()):
            if False in both and True in both:
                a, b = (metrics_of_record(f) if f.parent.name == "records" else metrics(f)
                        for f in (both[False], both[True]))
                a["digest"], b["digest"] = digests[both[False]], digests[both[True]]
                out.setdefault(cell, {})[seed] = (a, b)
    return out


def report(folder: Path, paused: tuple | None = None) -> str:
    lines = ["| sigma_phi | Theta | metric | seeds | mean off | mean on - off | 90 % interval | margin | verdict |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (sig, th), seeds in pairs(folder).items():
        offs = [a for a, _ in seeds.values()]
        ons = [b for _, b in seeds.values()]
        frac_off = np.mean([a["transports"] for a in offs])
        frac_on = np.mean([b["transports"] for b in ons])
        verdict = "inside" if abs(frac_on - frac_off) <= ONSET_MARGIN else "outside"
        skip = _running_in(folder, *paused) if paused else set()
        # a pair times the two settings only where one CPU ran both members
        timed = [(a, b) for a, b in seeds.values() if a["digest"] not in skip and b["digest"] not in skip
                 and a["machine"] == b["machine"]]
        ratio = np.median([a["wall"] / b["wall"] for a, b in timed]) if timed else math.nan
        awake = np.mean([b["awake"] for b in ons])
        lines.append(f"| {sig:g} | {th:g} | speed (wall off / on, median over the {len(timed)} pairs run on one "
                     f"machine; share awake, second half) | {len(offs)} | | {ratio:.2f}x; {awake:.2f} | | | |")
        lines.append(f"| {sig:g} | {th:g} | onset fraction | {len(offs)} | {frac_off:.2f} | {frac_on - frac_off:+.2f} "
                     f"| | ±{ONSET_MARGIN} | {verdict} |")
        both = [(a, b) for a, b in seeds.values() if a["transports"] and b["transports"]]
        for name, (margin, relative) in MARGINS.items():
            a = np.array([x[name] for x, _ in both])
            b = np.array([y[name] for _, y in both])
            ref = float(np.nanmean(a)) if np.isfinite(a).any() else math.nan
            m = margin * abs(ref) if relative else margin
            r = paired_equivalence(b, a, m) if len(a) else {"mean": math.nan, "low": math.nan, "high": math.nan,
                                                            "verdict": "undecided", "n": 0}
            lines.append(f"| {sig:g} | {th:g} | {name} | {r['n']} | {ref:.4g} | {r['mean']:+.3g} | "
                         f"[{r['low']:+.3g}, {r['high']:+.3g}] | ±{m:.3g} | {r['verdict']} |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folder", type=Path)
    p.add_argument("--markdown", type=Path, default=None, help="also write the table here")
    p.add_argument("--paused", nargs=2, default=None, metavar=("START", "END"),
                   help="leave the pairs with a member running in this interval out of the speed")
    a = p.parse_args(argv)
    text = report(a.folder, tuple(a.paused) if a.paused else None)
    print(text)
    if a.markdown:
        a.markdown.write_text(text + "\n")


if __name__ == "__main__":
    main()
