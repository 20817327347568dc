"""The order of a campaign's bed samples: psi6 (:mod:`saltation.observe.packing`) of every settled bed in
``DIR/beds/``, per sample sigma_phi, mean ± SE over the seeds.

The beds are the campaign's own (``saltation campaign run`` settles them into ``DIR/beds/`` before any member
runs; the kept ``results/`` folders hold no beds, so this reads a folder that has run). Each bed file carries its
scene (the attribute ``scene``), from which the sample and the seed are read.

    >>> from saltation.studies.paper.bed_order import bed_order_table  # doctest: +SKIP
    >>> print(bed_order_table(["results/sleeping"]))  # doctest: +SKIP
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import xarray as xr

from ...core.errors import SceneError
from ...core.units import to_si
from ...observe.packing import bed_order
from .statistics import mean_se


def beds_of(folders) -> list[dict]:
    """One entry per bed file of ``folder/beds/*.nc``: sigma_phi, seed, file and its :func:`bed_order`."""
    out = []
    for folder in [folders] if isinstance(folders, (str, Path)) else folders:
        files = sorted((Path(folder) / "beds").glob("*.nc"))
        if not files:
            raise SceneError("campaign folder", str(folder),
                             "expected settled beds in its beds/ (run the campaign into it first)")
        for f in files:
            with xr.open_dataset(f) as ds:
                scene = tomllib.loads(ds.attrs["scene"])
                length = to_si(scene["domain"]["length"], "[length]")
                r = bed_order(ds["x"].values, ds["z"].values, ds["d"].values, length, ds["fixed"].values)
            out.append({"sigma_phi": float(scene["grains"]["size"].get("sigma_phi", 0.0)),
                        "seed": int(scene["grains"]["seed"]), "file": f.name, **r})
    return out


def bed_order_table(folders) -> str:
    """psi6 per sample sigma_phi as Markdown, mean ± SE over the beds (seeds)."""
    beds = beds_of(folders)
    lines = ["Hexagonal order psi6 of the settled beds (mobile grains with >= 2 neighbours within 1.1 contact "
             "distances), mean ± SE over the seeds:", "",
             "| sigma_phi | beds (seeds) | local order <abs(psi6)> | global order abs(<psi6>) | neighbours per grain |",
             "|---|---|---|---|---|"]
    for s in sorted({b["sigma_phi"] for b in beds}):
        sel = [b for b in beds if math.isclose(b["sigma_phi"], s)]
        seeds = ",".join(str(b["seed"]) for b in sorted(sel, key=lambda b: b["seed"]))
        cells = []
        for key, digits in (("psi6_local", 3), ("psi6_global", 3), ("mean_neighbours", 2)):
            m, se, _ = mean_se([b[key] for b in sel])
            cells.append(f"{m:.{digits}f}" + (f" ± {se:.{digits}f}" if math.isfinite(se) else ""))
        lines.append(f"| {s:g} | {len(sel)} ({seeds}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)
