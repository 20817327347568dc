"""Looking at a run: the VTK series for ParaView (output.vtk, export-vtk), the figures (plot), the animation."""

import contextlib
import io
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest
import xarray as xr
from PIL import Image

from saltation import load_scene
from saltation.cli import main
from saltation.application import bed as bedmod
from saltation.io.vtk import POINT_DATA, read_collection
from saltation.viz.plots import FIGURES

#: 120 mobile + 20 fixed grains over 5 mm under a strong wind, 10 ms with a snapshot every 2 ms
SCENE = ["grains.count=120", "bed.fixed_count=20", "domain.length=5 mm", "bed.placement_height=12 mm",
         "flow.shields=0.06", "run.duration=10 ms", "run.progress=false", "output.snapshot_interval=2 ms",
         "output.profile_interval=1 ms", "output.windows.steady=[\"5 ms\", \"end\"]",
         "output.checkpoint_interval=0 s", "bed.min_settle_time=0.05 s", "bed.max_settle_time=2 s",
         "output.vtk=true"]


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    """A run made by ``saltation run`` with ``output.vtk = true``: (path of run.nc, its Dataset)."""
    cache = tmp_path_factory.mktemp("beds")
    orig = bedmod.cache_paths
    bedmod.cache_paths = lambda key: (cache / "pkg" / f"{key}.nc", cache / f"{key}.nc")
    try:
        path = tmp_path_factory.mktemp("out") / "run.nc"
        args = ["run", "-o", str(path)]
        for s in SCENE:
            args += ["--set", s]
        with contextlib.redirect_stdout(io.StringIO()) as out:
            assert main(args) == 0
        assert f"{path.with_name('run.vtk') / 'run.pvd'}: 5 snapshots for ParaView\n" in out.getvalue()
    finally:
        bedmod.cache_paths = orig
    # loaded and closed: holding a netCDF-4 file with string variables open while it is opened again
    # crashes HDF5 (pydata/xarray#8289)
    yield path, xr.load_dataset(path, engine="netcdf4")


def expected_point_data(ds, k):
    n = ds.sizes["grain"]
    zero = np.zeros(n)
    d = ds["grain_diameter"].values
    return {
        "diameter": d,
        "radius": d / 2,
        "velocity": np.column_stack([ds["grain_vx"].values[k], zero, ds["grain_vz"].values[k]]),
        "angular_velocity": np.column_stack([zero, ds["grain_omega"].values[k], zero]),
        "fixed": ds["grain_fixed"].values,
        "grain_index": np.arange(n),
    }


def test_output_vtk_is_off_by_default():
    assert load_scene().tree["output"]["vtk"] is False


def test_run_with_output_vtk_writes_the_snapshots_for_paraview(run_file):
    path, ds = run_file
    folder = path.with_name("run.vtk")
    entries = read_collection(folder / "run.pvd")
    times = ds["snapshot_time"].values
    # t = 0, 2, 4, 6, 8 ms (the end, 6589 steps, is not a whole number of snapshot periods)
    assert len(times) == ds.sizes["snapshot"] == 5
    assert [t for t, _ in entries] == list(times)  # written with repr: exact
    assert sorted(p.name for p in folder.iterdir()) == sorted(["run.pvd"] + [f for _, f in entries])
    for k, (_, name) in enumerate(entries):
        mesh = meshio.read(folder / name)
        x, z = ds["grain_x"].values[k], ds["grain_z"].values[k]
        assert mesh.points.shape == (ds.sizes["grain"], 3)
        assert np.array_equal(mesh.points, np.column_stack([x, np.zeros_like(x), z]))
        assert list(mesh.point_data) == list(POINT_DATA)
        for key, want in expected_point_data(ds, k).items():
            assert np.array_equal(mesh.point_data[key], want), (name, key)
        assert [c.type for c in mesh.cells] == ["vertex"]
        # the header, read without meshio: an XML grid with one point per grain
        piece = ET.parse(folder / name).getroot().find("./UnstructuredGrid/Piece")
        assert int(piece.get("NumberOfPoints")) == ds.sizes["grain"]
    # the grains moved between the first and the last snapshot (the files are not all the same)
    first, last = (meshio.read(folder / entries[i][1]) for i in (0, -1))
    assert not np.array_equal(first.points, last.points)


def test_export_vtk_command_writes_the_same_files_and_drops_stale_ones(run_file, tmp_path, capsys):
    path, ds = run_file
    out = tmp_path / "paraview"
    out.mkdir()
    (out / "run_0099.vtu").write_text("left from a longer run")
    (out / "notes.txt").write_text("not ours")
    assert main(["export-vtk", str(path), "-o", str(out)]) == 0
    assert "5 snapshots of 140 grains" in capsys.readouterr().out
    assert not (out / "run_0099.vtu").exists()
    assert (out / "notes.txt").exists()
    auto = path.with_name("run.vtk")
    for _, name in read_collection(out / "run.pvd"):
        assert (out / name).read_bytes() == (auto / name).read_bytes()


def test_plot_writes_every_figure(run_file, tmp_path, capsys):
    path, ds = run_file
    assert main(["plot", str(path), "-o", str(tmp_path)]) == 0
    assert capsys.readouterr().err == ""
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(f"{f}.{ext}" for f in FIGURES for ext in ("png", "pdf"))
    for f in FIGURES:
        png = tmp_path / f"{f}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        with Image.open(png) as im:
            im.verify()
        with Image.open(png) as im:
            assert im.width > 300 and im.height > 200
            colours = im.convert("RGB").getcolors(maxcolors=1 << 20)
            assert len(colours) > 20, f  # something drawn, not a blank page
        assert (tmp_path / f"{f}.pdf").read_bytes()[:5] == b"%PDF-"


def test_plot_of_a_run_without_profile_records_leaves_those_figures_out(run_file, tmp_path, capsys):
    path, ds = run_file
    slim = ds.drop_vars(["wind_speed", "volume_fraction", "flux", "time"])
    src = tmp_path / "slim.nc"
    slim.to_netcdf(src)
    assert main(["plot", str(src), "--format", "png"]) == 0
    written = sorted(p.stem for p in (tmp_path / "slim.plots").iterdir())
    assert written == ["d50_profile", "flux_profile", "size_distribution"]
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all("left out" in line for line in err)


def test_animation_has_one_frame_per_snapshot(run_file, tmp_path, capsys):
    path, ds = run_file
    gif = tmp_path / "grains.gif"
    assert main(["animate", str(path), "-o", str(gif), "--fps", "5"]) == 0
    n = ds.sizes["snapshot"]
    assert f"frame {n}/{n}" in capsys.readouterr().err  # progress on stderr
    with Image.open(gif) as im:
        assert im.n_frames == n
        im.seek(0)
        a = np.asarray(im.convert("RGB"))
        im.seek(n - 1)
        b = np.asarray(im.convert("RGB"))
        assert im.info["duration"] == 200  # 5 frames/s
    assert a.shape == b.shape and not np.array_equal(a, b)
    assert not list(tmp_path.glob("*.tmp*"))  # the temporary file was renamed


def test_animation_as_mp4(run_file, tmp_path, monkeypatch, capsys):
    path, _ = run_file
    from matplotlib import animation

    if shutil.which("ffmpeg") and animation.writers.is_available("ffmpeg"):
        out = tmp_path / "grains.mp4"
        assert main(["animate", str(path), "-o", str(out), "-q"]) == 0
        assert out.stat().st_size > 1000
    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    assert main(["animate", str(path), "-o", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    mp4 = tmp_path / "x.mp4"
    assert err == [f'saltation: error: -o = "{mp4}": expected ffmpeg on the PATH to write .mp4 (not found); '
                   'write a .gif instead']
    assert main(["animate", str(path), "-o", str(tmp_path / "x.avi")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith("expected an animation file name ending in .gif or .mp4")


@pytest.fixture
def not_runs(tmp_path):
    text = tmp_path / "notes.nc"
    text.write_text("a text file with a netCDF name\n")
    other = tmp_path / "bed.nc"
    xr.Dataset({"x": ("grain", np.zeros(3))}, attrs={"title": "saltation settled bed"}).to_netcdf(other)
    return {"missing": tmp_path / "absent.nc", "text": text, "other": other, "folder": tmp_path}


EXPECTED = {"missing": "expected an existing run file (no such file)",
            "text": "expected a netCDF run file written by saltation run (",
            "other": 'expected a run file written by saltation run (title "saltation run"); this netCDF has '
                     'title "saltation settled bed"',
            "folder": "expected a run file, not a folder"}


@pytest.mark.parametrize("command", ["plot", "animate", "export-vtk"])
@pytest.mark.parametrize("case", list(EXPECTED))
def test_bad_input_is_one_line_and_status_2(command, case, not_runs, capsys, tmp_path):
    out = tmp_path / ("out.gif" if command == "animate" else "out")
    assert main([command, str(not_runs[case]), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f'saltation: error: "{not_runs[case]}": ')
    assert EXPECTED[case] in err[0]
    assert not out.exists()


@pytest.mark.parametrize("command", ["animate", "export-vtk"])
def test_a_run_without_snapshots_cannot_be_animated_or_exported(run_file, tmp_path, capsys, command):
    path, ds = run_file
    slim = ds.drop_vars(["grain_x", "grain_z", "grain_vx", "grain_vz", "grain_omega", "snapshot_time",
                         "snapshot"])
    src = tmp_path / "nosnap.nc"
    slim.to_netcdf(src)
    assert main([command, str(src)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expected the variables snapshot_time, grain_x" in err[0]


def test_exit_status_of_the_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "saltation", "plot", str(tmp_path / "none.nc")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f'saltation: error: "{tmp_path / "none.nc"}": expected an existing run file (no such file)']


def test_bad_zmax_and_fps(run_file, capsys, tmp_path):
    path, _ = run_file
    assert main(["animate", str(path), "-o", str(tmp_path / "a.gif"), "--zmax", "3 s"]) == 2
    assert capsys.readouterr().err.strip() == (
        'saltation: error: --zmax = "3 s": expected a length [length] > 0 m, e.g. "20 mm"')
    assert main(["animate", str(path), "-o", str(tmp_path / "a.gif"), "--fps", "0"]) == 2
    assert "--fps = 0.0: expected a frame rate > 0" in capsys.readouterr().err


def test_without_the_extras_the_commands_say_what_to_install(run_file, tmp_path, monkeypatch, capsys):
    path, _ = run_file
    monkeypatch.setitem(sys.modules, "meshio", None)  # import meshio -> ImportError
    out = tmp_path / "r.nc"
    # output.vtk: refused before any work (no bed, no initial flow, no output)
    assert main(["run", "--set", "output.vtk=true", "-o", str(out)]) == 2
    assert not out.exists()
    assert main(["export-vtk", str(path), "-o", str(tmp_path / "v")]) == 2
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["plot", str(path), "-o", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["saltation: error: writing VTK files needs meshio: python -m pip install 'saltation[vtk]'"] * 2 + [
        "saltation: error: plotting needs matplotlib: python -m pip install 'saltation[plot]'"]
    assert not (tmp_path / "v").exists() and not (tmp_path / "p").exists()
