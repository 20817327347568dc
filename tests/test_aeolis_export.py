"""saltation export aeolis (studies/paper/aeolis_export.py, io/aeolis.py): the written model checked against
AeoLiS 3.0.1's keys and value syntax, without AeoLiS."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from saltation.cli import main

ROOT = Path(__file__).resolve().parents[1]
KEYS = {line.strip() for line in (ROOT / "tests" / "data" / "aeolis_3_0_1_keys.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")}


def _parse(path):
    """``key = value`` lines as AeoLiS reads them (inout.py: a value is T / F, an int, a float by -?[0-9.]+,
    None, a file, a list if it has spaces, else a string)."""
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("%")[0].strip()
        if not line:
            continue
        k, v = (s.strip() for s in line.split("=", 1))
        out[k] = v
    return out


def _number(v):
    assert re.match(r"^-?[\d\.]+$", v), f"{v!r} is not a number AeoLiS reads"
    return float(v)


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    out = tmp_path_factory.mktemp("aeolis") / "model"
    assert main(["export", "aeolis", str(ROOT / "results" / "paper"), "-o", str(out)]) == 0
    return out


def test_every_key_is_one_of_aeolis_3_0_1_and_every_file_it_names_exists(model):
    p = _parse(model / "aeolis.txt")
    assert len(KEYS) == 179 and set(p) <= KEYS, set(p) - KEYS  # 180 entries, one key twice
    for k in ("xgrid_file", "ygrid_file", "bed_file", "wind_file"):
        assert (model / p[k]).is_file()
    nx = int(p["nx"])
    x = np.loadtxt(model / p["xgrid_file"])
    assert x.size == nx + 1 and np.allclose(np.diff(x), _number(p["dx"]))
    assert np.loadtxt(model / p["ygrid_file"]).size == nx + 1 and p["ny"] == "0"
    assert p["method_transport"] == "bagnold" and p["process_transport"] == "T"


def test_the_fractions_the_transport_law_and_the_wind(model):
    p = _parse(model / "aeolis.txt")
    d = np.array([_number(v) for v in p["grain_size"].split()])
    w = np.array([_number(v) for v in p["grain_dist"].split()])
    assert d.size == w.size >= 5 and np.all(np.diff(d) > 0)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    # the widest sample of the paper campaign: its classes span 0.5 phi each around d50,b = 250 um
    assert d.min() < 100e-6 < 500e-6 < d.max()
    assert _number(p["layer_thickness"]) == pytest.approx(2 * 250e-6, rel=1e-9)
    from saltation.studies.paper.transport_law import fit_bagnold

    fit = fit_bagnold(ROOT / "results" / "paper")[0.5]
    assert _number(p["Cb"]) == pytest.approx(fit["cb"], rel=1e-12) and _number(p["bi"]) == 1.0
    # Aa: the fitted value, or exactly 0 where the fit sits at its bound (and the header says so)
    header = (model / "aeolis.txt").read_text().splitlines()[:4]
    if fit["aa_at_bound"]:
        assert _number(p["Aa"]) == 0.0 and any("Aa = 0 (at the fit's bound" in line for line in header)
    else:
        assert _number(p["Aa"]) == pytest.approx(fit["aa"], rel=1e-12)
    # the wind at z over roughness k gives back the u* of Theta = 0.04 (Eq. 16) as AeoLiS computes it
    t, u, direction = np.loadtxt(model / p["wind_file"]).T
    u_star = _number(p["kappa"]) * u[0] / math.log(_number(p["z"]) / _number(p["k"]))
    expect = math.sqrt(0.04 * (2700 - 1.225) * 9.81 * 250e-6 / 1.225)
    assert u_star == pytest.approx(expect, rel=1e-5) and set(direction) == {270.0}
    assert t[-1] == _number(p["tstop"]) and p["method_roughness"] == "constant"


def test_defaults_and_a_bad_sample_or_format(tmp_path, capsys):
    out = tmp_path / "d"
    assert main(["export", "aeolis", str(ROOT / "results" / "paper"), "-o", str(out), "--defaults"]) == 0
    p = _parse(out / "aeolis.txt")
    assert _number(p["Cb"]) == 1.5 and _number(p["Aa"]) == 0.085
    assert main(["export", "aeolis", str(ROOT / "results" / "paper"), "-o", str(out), "--sigma-phi", "0.7"]) == 2
    assert "--sigma-phi" in capsys.readouterr().err
    assert main(["export", "netlogo", str(ROOT / "results" / "paper"), "-o", str(out)]) == 2
    assert "expected one of the study's formats: aeolis" in capsys.readouterr().err


@pytest.mark.slow
def test_aeolis_runs_the_export_and_saturates_at_the_bagnold_flux_of_its_fractions(model, tmp_path):
    """With AeoLiS installed (``aeolis`` on the path, or SALTATION_AEOLIS naming it; skipped otherwise): the exported
    model runs, and downwind the flux saturates at sum_i w_i Cb rho_a/g (u* - u*th,i)^3 of its own fractions,
    computed here (within 2 %: the strip's last cell after the model's hour of wind)."""
    import os
    import shutil
    import subprocess

    import xarray as xr

    from saltation.studies.paper.transport_law import bagnold_flux

    exe = os.environ.get("SALTATION_AEOLIS") or shutil.which("aeolis")
    if not exe:
        pytest.skip("AeoLiS is not installed (python -m pip install '.[aeolis]', or set SALTATION_AEOLIS)")
    run = tmp_path / "run"
    shutil.copytree(model, run)
    assert _number(_parse(run / "aeolis.txt")["tstop"]) == 3600.0
    r = subprocess.run([exe, "run", "aeolis.txt"], cwd=run, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    p = _parse(run / "aeolis.txt")
    d = np.array([_number(v) for v in p["grain_size"].split()])
    w = np.array([_number(v) for v in p["grain_dist"].split()])
    u = np.loadtxt(run / p["wind_file"])[0, 1]
    u_star = _number(p["kappa"]) * u / math.log(_number(p["z"]) / _number(p["k"]))
    expect = bagnold_flux(u_star, d, w, _number(p["Cb"]), _number(p["Aa"]), _number(p["rhoa"]), _number(p["rhog"]))
    with xr.open_dataset(run / "aeolis.nc") as ds:
        q = ds["qs"].values[-1].sum(axis=-1).ravel()
    assert q[-1] == pytest.approx(expect, rel=0.02) and q[0] < 0.1 * q[-1]


def test_bi_is_written_as_given_and_refused_outside_0_to_1(tmp_path, capsys):
    """--bi reaches the model file (the key AeoLiS reads, and a header line naming it); a bi outside [0, 1] is
    refused naming --bi, before anything is written."""
    out = tmp_path / "m"
    assert main(["export", "aeolis", str(ROOT / "results" / "paper"), "-o", str(out), "--defaults", "--bi", "0.3"]) == 0
    text = (out / "aeolis.txt").read_text()
    assert _number(_parse(out / "aeolis.txt")["bi"]) == 0.3
    assert any(line.startswith("%") and "bi = 0.3" in line for line in text.splitlines())
    bad = tmp_path / "bad"
    assert main(["export", "aeolis", str(ROOT / "results" / "paper"), "-o", str(bad), "--defaults", "--bi", "1.5"]) == 2
    assert "--bi" in capsys.readouterr().err and not bad.exists()


def test_a_campaign_of_one_sample_exports_at_a_given_shear_velocity(tmp_path, capsys):
    """The bimodal probe (results/armouring-probe: no sigma_phi swept, four members over u*): its bed is one sample,
    its classes merged from the members' mean volume fractions (they sum to 1, three quarters coarse by volume as
    the campaign sets, within the draw of 600 grains), and --shear-velocity "0.4 m/s" gives AeoLiS's wind speed at
    10 m over k = 1 mm, u* ln(z / k) / kappa. A length for the speed, --sigma-phi on one sample, or no --defaults
    (nothing to fit Cb and Aa on) are refused naming the flag."""
    probe = str(ROOT / "results" / "armouring-probe")
    out = tmp_path / "b"
    assert main(["export", "aeolis", probe, "-o", str(out), "--defaults", "--shear-velocity", "0.4 m/s"]) == 0
    p = _parse(out / "aeolis.txt")
    d = np.array([_number(v) for v in p["grain_size"].split()])
    w = np.array([_number(v) for v in p["grain_dist"].split()])
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    assert w[d > 200e-6].sum() == pytest.approx(0.75, abs=0.05)
    wind = np.loadtxt(out / "wind.txt")
    assert wind[0, 1] == pytest.approx(0.4 * math.log(10.0 / 1e-3) / 0.41, rel=1e-5)
    for extra, flag in ((["--defaults", "--shear-velocity", "0.4 m"], "--shear-velocity"),
                        (["--defaults", "--sigma-phi", "0.5"], "--sigma-phi"), ([], "--defaults")):
        capsys.readouterr()
        assert main(["export", "aeolis", probe, "-o", str(tmp_path / "x"), *extra]) == 2
        assert flag in capsys.readouterr().err


def test_sheltering_writes_the_stress_ratio_aeolis_reads_but_has_no_default_for(tmp_path):
    """--sheltering switches on th_sheltering and writes m = 0.5: AeoLiS 3.0.1 reads m in compute_sheltering but
    its constants.py has it commented out, so a model without it stops with KeyError 'm' (found running it). m is
    the one key outside the 3.0.1 list, and only with --sheltering."""
    probe = str(ROOT / "results" / "armouring-probe")
    out = tmp_path / "s"
    assert main(["export", "aeolis", probe, "-o", str(out), "--defaults", "--shear-velocity", "0.4 m/s",
                 "--sheltering"]) == 0
    p = _parse(out / "aeolis.txt")
    assert p["th_sheltering"] == "T" and _number(p["m"]) == 0.5
    assert set(p) - KEYS == {"m"}
    plain = tmp_path / "p"
    assert main(["export", "aeolis", probe, "-o", str(plain), "--defaults", "--shear-velocity", "0.4 m/s"]) == 0
    q = _parse(plain / "aeolis.txt")
    assert q["th_sheltering"] == "F" and "m" not in q
