"""Grain files (``grains.file``): CSV in SI units replaces generation; bad files are refused clearly."""

import numpy as np
import pytest

from saltation import SceneError, build_simulation, load_scene

HEADER = "x,z,d,vx,vz,omega,fixed\n"
BASE = ["flow.model=none", "run.progress=false", "run.duration=1 ms"]


def write(tmp_path, rows, header=HEADER):
    f = tmp_path / "grains.csv"
    f.write_text(header + "".join(",".join(str(v) for v in r) + "\n" for r in rows))
    return f


def test_csv_grains_are_used_as_given(tmp_path):
    rows = [(0.001 * (k + 1), 0.001, 2e-4, 0.1 * k, 0.0, 0.0, 0) for k in range(5)]
    rows += [(0.00025 * (k + 0.5), 0.0, 2.5e-4, 0, 0, 0, 1) for k in range(100)]
    f = write(tmp_path, rows)
    sim = build_simulation(load_scene(overrides=BASE + [f"grains.file={f}"]), observers=[], prepare_flow=False)
    assert sim.nm == 5 and sim.n == 105
    g = sim.grains()
    assert np.allclose(g.vx[:5], [0.0, 0.1, 0.2, 0.3, 0.4])


@pytest.mark.parametrize("rows,header,match", [
    ([(0.001, 0.001, 2e-4, 0, 0, 0)], "x,z,d,vx,vz,omega\n", "missing fixed"),
    ([(0.001, "nan", 2e-4, 0, 0, 0, 0)], HEADER, "row 1: expected finite values, got z = nan"),
    ([(0.001, 0.001, -2e-4, 0, 0, 0, 0)], HEADER, "expected a positive diameter"),
    ([(0.03, 0.001, 2e-4, 0, 0, 0, 0)], HEADER, "expected 0 <= x < domain.length"),
    ([(0.001, 0.001, 2e-4, 0, 0, 0, 0), (0.00105, 0.001, 2e-4, 0, 0, 0, 0)], HEADER, "start overlapping by 75.0%"),
])
def test_bad_grain_files_are_refused(tmp_path, rows, header, match):
    f = write(tmp_path, rows, header)
    with pytest.raises(SceneError, match=match):
        build_simulation(load_scene(overrides=BASE + [f"grains.file={f}"]), observers=[], prepare_flow=False)


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(SceneError, match="grains.file = .*expected an existing grain file"):
        build_simulation(load_scene(overrides=BASE + [f"grains.file={tmp_path / 'none.csv'}"]), observers=[])


def test_bed_command_writes_a_bed_that_runs_take(tmp_path):
    import subprocess
    import sys

    scene = tmp_path / "tiny.toml"
    scene.write_text('[grains]\ncount = 40\n[bed]\nfixed_count = 20\nplacement_height = "6 mm"\n'
                     'min_settle_time = "0.05 s"\n[domain]\nlength = "5 mm"\n')
    bed = tmp_path / "bed.nc"
    r = subprocess.run([sys.executable, "-m", "saltation", "bed", str(scene), "-o", str(bed)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "40 mobile + 20 fixed grains, settled after" in r.stdout
    out = tmp_path / "run.nc"
    r = subprocess.run([sys.executable, "-m", "saltation", "run", str(scene), "--set", f"grains.file={bed}",
                        "--set", "run.duration=2 ms", "--set", "run.progress=false", "-o", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "Q_transient" in r.stdout and "d50,t" in r.stdout  # the steady window is empty in 2 ms
    import xarray as xr

    with xr.open_dataset(out) as ds:
        assert int(ds.sizes["grain"]) == 60
