"""What the campaign tests share: the miniature campaign file, a fresh bed cache that shares the compiled
steps, and a campaign file of one sweep."""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from saltation.campaign import load_campaign, run_campaign
from saltation.campaign.executors import ProcessExecutor
from saltation.campaign.runner import Log
from saltation.core.paths import cache_dir
from saltation.core.errors import SceneError

MINI = Path(__file__).parent / "data" / "mini_campaign.toml"
WALL = ("wall_time_run", "wall_time_initial_flow", "wall_time_checkpoints")
#: Deadlines [s] for the commands run in a subprocess: one refused at once, one that computes (a bed, runs).
QUICK, LONG = 120, 900


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A fresh bed cache (so every bed is settled here) that shares the compiled steps of the real cache."""
    real = cache_dir() / "numba"
    real.mkdir(parents=True, exist_ok=True)
    root = tmp_path_factory.mktemp("cache")
    (root / "numba").symlink_to(real, target_is_directory=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SALTATION_CACHE", str(root))  # inherited by the spawned workers
        yield root


@pytest.fixture(scope="module")
def mini():
    return load_campaign(MINI)


def _campaign_file(tmp_path, sweep):
    text = MINI.read_text().split("[sweep]")[0] + "[sweep]\n" + sweep + "\n" + \
        "[set]" + MINI.read_text().split("[set]")[1]
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def _campaign_of(folder):
    from saltation.campaign.spec import read_index

    spec = folder / "campaign.toml"
    spec.write_text(read_index(folder)["campaign_toml"])
    return load_campaign(spec)


#: the member dimensions of a summary, and the dimensions of each variable the findings use
MEMBER = ("sigma_phi", "shields")
FINDINGS_USE = {"total_flux": MEMBER + ("window",), "d50_transport": MEMBER + ("window",),
                "scaled_flux": MEMBER + ("window",), "mass_flux": MEMBER + ("window",),
                "d50_bed": MEMBER, "bed_surface_z": MEMBER, "run_complete": MEMBER,
                "flux_profile": MEMBER + ("window", "z"), "d50_transport_profile": MEMBER + ("window", "z")}
