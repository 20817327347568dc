"""Inputs a new user gets wrong: each is refused before any work with one line naming the key or file, the
value and what is expected (or, for a duration that is not a whole number of steps, reported plainly)."""

import json
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr

from saltation import SceneError, build_simulation, load_scene
from saltation.application.runs import duration_note
from saltation.cli import main

HEADER = "x,z,d,vx,vz,omega,fixed\n"
BASE = ["run.progress=false", "run.duration=1 ms"]  # the paper scene's composition: compiled once for many tests
#: a small generated bed (refused before it is placed)
SMALL = ["grains.count=10", "bed.fixed_count=10", "domain.length=2.5 mm", "bed.placement_height=3 mm",
         "bed.cache=false", *BASE]


def write(tmp_path, rows, header=HEADER, name="grains.csv"):
    f = tmp_path / name
    f.write_text(header + "".join(",".join(str(v) for v in r) + "\n" for r in rows))
    return f


def mobile(k=0, **kw):
    row = dict(x=0.001 + 0.0005 * k, z=0.001, d=2e-4, vx=0, vz=0, omega=0, fixed=0)
    row.update(kw)
    return tuple(row[c] for c in ("x", "z", "d", "vx", "vz", "omega", "fixed"))


def refused(capsys, *argv):
    """Run ``saltation run ARGV`` in-process; its exit status must be 2 with one line on stderr, returned."""
    capsys.readouterr()
    assert main(["run", *map(str, argv)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("saltation: error: "), captured.err
    assert "Traceback" not in captured.err
    return lines[0][len("saltation: error: "):]


def run_args(tmp_path, *overrides):
    out = ["-o", tmp_path / "out.nc"]
    for o in overrides:
        out += ["--set", o]
    return out


# -- grain files: bad fixed flags, NaN values, only fixed grains ------------------------------------------------------

@pytest.mark.parametrize("value", ["2", "0.5", "-1", "nan"])
def test_fixed_other_than_0_or_1_is_refused_naming_file_row_and_value(tmp_path, value, capsys):
    f = write(tmp_path, [mobile(0), mobile(1, fixed=value)])
    msg = refused(capsys, *run_args(tmp_path, f"grains.file={f}", *BASE))
    assert msg == (f'grains.file = "{f}": row 2: expected fixed = 0 (mobile) or 1 (fixed), '
                   f"got fixed = {float(value):g}")


def test_fixed_other_than_0_or_1_in_a_bed_netcdf_is_refused(tmp_path):
    f = tmp_path / "bed.nc"
    cols = {c: ("grain", np.array(v, float)) for c, v in
            zip(("x", "z", "d", "vx", "vz", "omega"), np.array([mobile(0)[:6], mobile(1)[:6]]).T)}
    xr.Dataset({**cols, "fixed": ("grain", np.array([0, 3], np.int8))}).to_netcdf(f, engine="netcdf4")
    with pytest.raises(SceneError) as info:
        build_simulation(load_scene(overrides=BASE + [f"grains.file={f}"]), observers=[], prepare_flow=False)
    assert str(info.value) == (f'grains.file = "{f}": grain 1: expected fixed = 0 (mobile) or 1 (fixed), '
                               "got fixed = 3")


@pytest.mark.parametrize("line,expected", [
    ("0.002,0.001,2e-4,0,0,0,true", 'row 2: expected fixed = 0 (mobile) or 1 (fixed), got "true"'),
    ("0.002,0.001,2e-4,0,,0,0", 'row 2: expected a number for vz, got ""'),
    ("0.002,0.001,2e-4,0,0,0", "row 2: expected 7 values, got 6"),
])
def test_an_unreadable_row_is_named_as_the_checks_name_rows(tmp_path, line, expected):
    f = tmp_path / "g.csv"
    f.write_text(HEADER + "0.001,0.001,2e-4,0,0,0,0\n\n# a comment line, not a row\n" + line + "\n")
    with pytest.raises(SceneError) as info:
        build_simulation(load_scene(overrides=BASE + [f"grains.file={f}"]), observers=[], prepare_flow=False)
    assert str(info.value) == f'grains.file = "{f}": {expected}'


@pytest.mark.parametrize("column,row", [("vx", 1), ("z", 3), ("omega", 2)])
def test_nan_in_a_grain_file_names_the_file_the_row_and_the_column(tmp_path, column, row, capsys):
    rows = [mobile(k) for k in range(3)]
    rows[row - 1] = mobile(row - 1, **{column: "nan"})
    f = write(tmp_path, rows)
    msg = refused(capsys, *run_args(tmp_path, f"grains.file={f}", *BASE))
    assert msg == f'grains.file = "{f}": row {row}: expected finite values, got {column} = nan'


def test_bad_diameter_and_position_name_the_file_and_the_row(tmp_path):
    f = write(tmp_path, [mobile(0), mobile(1, d=-2e-4)])
    with pytest.raises(SceneError, match=rf'^grains.file = "{f}": row 2: expected a positive diameter, got d = '):
        build_simulation(load_scene(overrides=BASE + [f"grains.file={f}"]), observers=[], prepare_flow=False)
    f = write(tmp_path, [mobile(0), mobile(1), mobile(2, x=0.03)])
    with pytest.raises(SceneError, match=rf'^grains.file = "{f}": row 3: expected 0 <= x < domain.length = 0.025 m, '
                                         r"got x = 0.03$"):
        build_simulation(load_scene(overrides=BASE + [f"grains.file={f}"]), observers=[], prepare_flow=False)


def test_a_grain_file_of_fixed_grains_only_is_refused(tmp_path, capsys):
    f = write(tmp_path, [mobile(k, fixed=1) for k in range(4)])
    msg = refused(capsys, *run_args(tmp_path, f"grains.file={f}", *BASE))
    assert msg == f'grains.file = "{f}": expected at least one mobile grain (fixed = 0); all 4 grains of the file are fixed'


# -- generated beds: no mobile grain, more grains than the domain holds ------------------------------------------------

@pytest.mark.parametrize("fixed,alone", [(0, "a scene without grains (bed.fixed_count = 0)"),
                                         (10, "bed.fixed_count = 10 fixed grains alone")])
def test_a_scene_without_a_mobile_grain_is_refused(tmp_path, fixed, alone, capsys):
    msg = refused(capsys, *run_args(tmp_path, *SMALL, "grains.count=0", f"bed.fixed_count={fixed}"))
    assert msg == (f"grains.count = 0: expected at least one mobile grain; {alone} would give no flux and no d50 "
                   "of the transported grains")
    assert not (tmp_path / "out.nc").exists()


def test_a_count_the_domain_cannot_hold_is_refused_as_grains_count(tmp_path, capsys):
    msg = refused(capsys, *run_args(tmp_path, "grains.count=1e8", "run.duration=1 ms"))
    assert msg.startswith("grains.count = 100000000.0: expected at most ")
    assert ("mobile grains of this sample: more cannot be placed in 45 % of the placement region, "
            "domain.length x bed.placement_height = 0.025 m x 0.07 m") in msg
    most = float(msg.split("at most ")[1].split()[0])
    assert 1e3 < most < 1e5  # 45 % of 0.025 m x 0.07 m holds some 2e4 grains of about 200 um
    assert "output.path" not in msg


def test_the_count_bound_does_not_refuse_a_count_that_fits():
    from saltation.application.build import refuse_grain_counts

    # the paper sample fills 45 % of a 0.05 m x 0.07 m region with some 52000 grains: 50000 are not refused
    # here (the placement decides), 200000 are
    refuse_grain_counts(load_scene(overrides=["grains.count=50000", "domain.length=5 cm"]))
    with pytest.raises(SceneError, match="^grains.count = 200000: expected at most"):
        refuse_grain_counts(load_scene(overrides=["grains.count=200000", "domain.length=5 cm"]))


def test_a_domain_whose_neighbour_grid_would_not_fit_is_refused_naming_domain_length(tmp_path, capsys):
    # 882 m of domain: cells of 250 um + 100 um, 2,520,000 columns x (0.2 m / 350 um + 1 = 572) rows = 1.4e9 cells
    msg = refused(capsys, *run_args(tmp_path, "domain.length=882 m", "run.duration=1 ms"))
    assert msg.startswith('domain.length = "882 m": gives a neighbour cell grid of about 2,520,000 x 572 cells of '
                          "350 um")
    longest = float(msg.split("expected a domain.length of at most ")[1].split()[0])
    assert longest == pytest.approx(2 ** 26 // 572 * 350e-6, rel=1e-3)  # 41.1 m
    assert not (tmp_path / "out.nc").exists()
    # the bound is where it says: just below it loads, just above it is refused; a lower domain loads a longer one
    load_scene(overrides=[f"domain.length={0.99 * longest} m"])
    with pytest.raises(SceneError, match="^domain.length = "):
        load_scene(overrides=[f"domain.length={1.01 * longest} m"])
    load_scene(overrides=["domain.length=300 m", "domain.height=2 cm", "flow.grid_spacing=0.2 mm",
                          "bed.placement_height=1 cm"])
    # without fixed grains the cells are sized by the sample's d50: finer grains, smaller cells, a shorter bound
    with pytest.raises(SceneError, match=r"cells of 200 um \(the sample's d50 \+ run.skin\)"):
        load_scene(overrides=[f"domain.length={0.99 * longest} m", "bed.fixed_count=0", "grains.size.d50=100 um"])


def test_the_disk_check_names_grains_count_too(tmp_path, monkeypatch):
    import shutil
    from collections import namedtuple

    from saltation.cli import _check_writable

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 10**6, 10**6))
    with pytest.raises(SceneError, match=r"^output.path = .*: expected at least \d+ MB free for the output and its "
                                         r"checkpoints of grains.count = 1500 grains; 1 MB are free$"):
        _check_writable(tmp_path / "out.nc", load_scene())


# -- overdamped grains: no contact time, no time step ------------------------------------------------------------------

def test_overdamped_monodisperse_sample_is_refused_naming_d50_the_law_and_the_bound(tmp_path, capsys):
    msg = refused(capsys, *run_args(tmp_path, *SMALL, "grains.size.distribution=monodisperse",
                                    "grains.size.d50=30 um", "bed.fixed_diameter=250 um"))
    assert msg.startswith('grains.size.d50 = "30 um": the sample\'s smallest grain, of 30 um, is overdamped under '
                          'contact.law = "linear-spring-dashpot" (damping ratio nu_n / (2 sqrt(k m_eff)) = 1.')
    assert (">= 1: no rebound and no finite contact time t_c), so run.time_step = 0.1 of t_c gives no time step; "
            "expected grains of at least 33.") in msg
    assert msg.endswith("um, a smaller contact.normal_damping, or run.time_step as a time")
    assert "inf" not in msg


def test_overdamped_fixed_row_and_grain_file_name_their_key(tmp_path):
    with pytest.raises(SceneError, match=r'^bed.fixed_diameter = "20 um": a fixed grain of 20 um is overdamped'):
        build_simulation(load_scene(overrides=SMALL + ["bed.fixed_diameter=20 um"]), observers=[])
    f = write(tmp_path, [mobile(0), mobile(1, d=25e-6), mobile(2)])
    with pytest.raises(SceneError, match=rf'^grains.file = "{f}": row 2 \(d = 25 um, the smallest grain of the file\) '
                                         r"is overdamped under contact.law"):
        build_simulation(load_scene(overrides=BASE + [f"grains.file={f}"]), observers=[], prepare_flow=False)


def test_the_smallest_stable_diameter_is_where_the_damping_ratio_is_one():
    import math

    from saltation.application.build import refuse_overdamped

    scene = load_scene()
    law = scene.laws["contact"]
    rho = scene.si["grains.density"]
    # zeta = nu_n / (2 sqrt(k m_eff)) = 1 with m_eff = rho pi d^3 / 12
    d1 = (law.normal_damping**2 / (4 * law.stiffness) * 12 / (math.pi * rho)) ** (1 / 3)
    assert 32e-6 < d1 < 34e-6
    refuse_overdamped(scene, law, d1 * 1.001, "k", "v", "it")  # finite contact time: nothing
    with pytest.raises(SceneError, match=f"at least {d1 * 1e6:.3g} um"):
        refuse_overdamped(scene, law, d1 * 0.9, "k", "v", "it")
    time_step = load_scene(overrides=["run.time_step=1 us"])  # a time, not a fraction of t_c: not refused here
    refuse_overdamped(time_step, law, d1 * 0.9, "k", "v", "it")


# -- scene values: NaN is not a length --------------------------------------------------------------------------------

@pytest.mark.parametrize("override,message", [
    ("domain.length=nan m", 'domain.length = "nan m": NaN is not a length; expected a finite length [length] > 0 m'),
    ("domain.length=inf m", 'domain.length = "inf m": expected a finite length [length] > 0 m, not an infinite one'),
    ("domain.gravity=nan m/s^2", 'domain.gravity = "nan m/s^2": NaN is not an acceleration; expected a finite '
                                 "acceleration [length]/[time]^2 >= 0 m/s^2"),
    ("run.time_step=nan s", 'run.time_step = "nan s": NaN is not a time; expected a finite time [time] > 0 s or a '
                            "fraction 0 < f <= 1 of the smallest contact time"),
])
def test_nan_is_not_a_length(override, message, tmp_path, capsys):
    with pytest.raises(SceneError) as info:
        load_scene(overrides=[override])
    assert str(info.value) == message
    assert refused(capsys, *run_args(tmp_path, override)) == message


# -- resumes ------------------------------------------------------------------------------------------------------------

def test_resume_of_a_folder_without_a_run_folder_or_run_json(tmp_path, capsys):
    assert refused(capsys, "--resume", tmp_path / "none") == (
        f'--resume = "{tmp_path / "none"}": expected a run folder (with scene.toml) written by saltation run')
    folder = tmp_path / "out.nc.checkpoints"
    folder.mkdir()
    (folder / "scene.toml").write_text(load_scene(overrides=SMALL).to_toml())
    assert refused(capsys, "--resume", folder) == (
        f'--resume = "{folder}": expected a run folder with run.json (it names the output file) beside '
        "scene.toml; this one has none")
    (folder / "run.json").write_text(json.dumps({"outptu": "x.nc"}))
    assert refused(capsys, "--resume", folder) == (
        f'--resume = "{folder / "run.json"}": expected {{"output": "<path of the run\'s output file>"}}, as '
        "saltation run writes it")
    (folder / "run.json").write_text("{not json")
    assert refused(capsys, "--resume", folder).startswith(f'--resume = "{folder / "run.json"}": cannot be read (')
    (folder / "run.json").write_text(json.dumps({"output": str(tmp_path / "out.nc")}))
    assert refused(capsys, "--resume", folder) == (
        f'--resume = "{folder}": expected a run folder with at least one valid checkpoint')


def fake_run_folder(tmp_path, scene, nm, n, nz, windows=2, rows=19):
    """A run folder of ``scene`` whose checkpoint has the array sizes of ``nm`` of ``n`` grains mobile, ``nz``
    flow cells, ``windows`` windows and ``rows`` rows per grain (the paper's laws keep 19; the sizes are all
    the checks look at)."""
    folder = tmp_path / "out.nc.checkpoints"
    folder.mkdir()
    (folder / "scene.toml").write_text(scene.to_toml())
    (folder / "run.json").write_text(json.dumps({"output": str(tmp_path / "out.nc")}))
    np.savez(folder / "checkpoint_000000000100.npz", step=np.array(100), nm=np.array(nm), G=np.zeros((rows, n)),
             u=np.zeros(nz + 1), l=np.zeros(nz), wtime=np.zeros(windows), Qg=np.zeros((windows, nm)),
             Qz=np.zeros((windows, nm, nz + 1)), stats=np.zeros(8, np.int64), start=np.zeros(n + 1, np.int64),
             nbl=np.zeros(0, np.int64), scalars=np.zeros(4))
    return folder


@pytest.mark.parametrize("edit,message", [
    ("flow.grid_spacing=0.4 mm", 'flow.grid_spacing = "0.4 mm": with domain.height = "0.2 m" gives a wind grid of 500 '
                                 "cells; the checkpoint being resumed holds 1000"),
    ("domain.height=0.1 m", 'flow.grid_spacing = "0.2 mm": with domain.height = "0.1 m" gives a wind grid of 500 '
                            "cells; the checkpoint being resumed holds 1000"),
    ("grains.count=12", "grains.count = 12: the checkpoint being resumed holds 10 mobile grains"),
    ("bed.fixed_count=8", "bed.fixed_count = 8: the checkpoint being resumed holds 10 fixed grains"),
    ('output.windows.early=["1 ms", "2 ms"]', 'output.windows = {transient = ["0 s", "end"], steady = ["2.5 s", '
                                             '"end"], early = ["1 ms", "2 ms"]}: gives 3 averaging windows; the '
                                             "checkpoint being resumed holds 2"),
    ("flow.turbulence=langevin", '--resume = "scene.toml": its laws keep 25 rows per grain; the checkpoint being '
                                 "resumed holds 19 (a law changed, or domain.x_boundary or run.sleep.enabled, which "
                                 "add rows of their own)"),
    ('domain.x_boundary="outflow"', '--resume = "scene.toml": its laws keep 22 rows per grain; the checkpoint being '
                                    "resumed holds 19 (a law changed, or domain.x_boundary or run.sleep.enabled, "
                                    "which add rows of their own)"),
])
def test_resume_after_scene_toml_was_edited_names_the_key(tmp_path, edit, message, capsys):
    folder = fake_run_folder(tmp_path, load_scene(overrides=SMALL + [edit]), nm=10, n=20, nz=1000)
    msg = refused(capsys, "--resume", folder)
    assert msg == message + "; expected the scene the run started with (was the run folder's scene.toml edited?)"


# -- a duration that is not a whole number of steps: said, not refused ------------------------------------------------

def test_duration_note_says_what_is_simulated():
    sim = SimpleNamespace(duration=1.0000003e-3, dt=1.719e-6, total_steps=int(round(1.0000003e-3 / 1.719e-6)))
    assert duration_note(sim, "1.0000003 ms") == (
        'run.duration = "1.0000003 ms" is not a whole number of time steps dt = 1.719e-06 s; simulating 582 steps '
        "= 0.001000458 s (+0.458 us; output attribute simulated_time_s)")
    assert duration_note(sim).startswith("run.duration = 0.0010000003 s is not")
    assert duration_note(SimpleNamespace(duration=1e-3, dt=1e-6, total_steps=1000)) is None
    assert duration_note(SimpleNamespace(duration=0.0, dt=1e-6, total_steps=0)) is None


def test_run_reports_the_rounded_duration_on_stderr(tmp_path, capsys):
    f = write(tmp_path, [mobile(0), mobile(2)] + [((k + 0.5) * 2.5e-4, 0.0, 2.5e-4, 0, 0, 0, 1) for k in range(100)])
    out = tmp_path / "out.nc"
    capsys.readouterr()
    assert main(["run", "-o", str(out), "--set", f"grains.file={f}", *sum((["--set", o] for o in BASE), []),
                 "--set", "run.duration=1.0000003 ms", "--set", "output.checkpoint_interval=0 s"]) == 0
    err = capsys.readouterr().err
    notes = [line for line in err.splitlines() if line.startswith("note: run.duration")]
    assert len(notes) == 1, err
    with xr.open_dataset(out) as ds:
        simulated = ds.attrs["simulated_time_s"]
    assert simulated != pytest.approx(1.0000003e-3, rel=1e-9)
    assert notes[0].startswith('note: run.duration = "1.0000003 ms" is not a whole number of time steps')
    assert f"steps = {simulated:.7g} s" in notes[0]


def test_a_real_run_folder_resumes_and_refuses_an_edited_grid(tmp_path, capsys):
    f = write(tmp_path, [mobile(0), mobile(2)] + [((k + 0.5) * 2.5e-4, 0.0, 2.5e-4, 0, 0, 0, 1) for k in range(100)])
    out = tmp_path / "out.nc"
    args = ["run", "-o", str(out), "--set", f"grains.file={f}", *sum((["--set", o] for o in BASE), [])]
    assert main([*args, "--set", "output.checkpoint_interval=0.4 ms", "--set", "output.keep_checkpoints=true"]) == 0
    folder = tmp_path / "out.nc.checkpoints"
    assert sorted(folder.glob("checkpoint_*.npz"))
    capsys.readouterr()
    assert main(["run", "--resume", str(folder)]) == 0  # the checks pass on a checkpoint as a run writes it
    assert "resuming from checkpoint_" in capsys.readouterr().err
    scene_toml = folder / "scene.toml"
    scene_toml.write_text(scene_toml.read_text().replace('grid_spacing = "0.2 mm"', 'grid_spacing = "0.25 mm"'))
    assert refused(capsys, "--resume", folder) == (
        'flow.grid_spacing = "0.25 mm": with domain.height = "0.2 m" gives a wind grid of 800 cells; the checkpoint '
        "being resumed holds 1000; expected the scene the run started with (was the run folder's scene.toml edited?)")
