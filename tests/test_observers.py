"""Observers declare what they write, and every declared variable reaches the output file with its units.

A user observer lives outside the package (a module written here, imported by path). It is passed
from Python, or named in a scene file as ``module:Class`` with its parameters (unit-checked like a
law's), and its variable arrives in the netCDF that ``saltation run`` writes.
"""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
import xarray as xr

from saltation import SceneError, SimulationError, build_simulation, load_scene
from saltation.kernels import layout

from conftest import grains, simulation

MODULE = textwrap.dedent('''
    import attrs
    import numpy as np
    from saltation.core.spec import param
    from saltation.observe.observers import Observer
    from saltation.observe.triggers import Periodic
    from saltation.observe.variables import Output


    @attrs.define(slots=False)
    class MaxHeight(Observer):
        """The height of the highest grain centre, every ``every`` of simulated time."""
        name = "max-height"
        reads = ("G",)
        outputs = (Output("max_height", ("max_height_time",), "m", "height of the highest grain centre"),
                   Output("max_height_time", ("max_height_time",), "s", "time of the max_height records"))
        record = ("heights", "times")
        every: float = param("1 ms", "[time]", "interval between records", minimum=0.0, exclusive_minimum=True)
        heights: list = attrs.field(factory=list, init=False)
        times: list = attrs.field(factory=list, init=False)

        def attach(self, sim):
            self.trigger = Periodic.every_time(self.every, sim.dt)

        def fire(self, sim):
            self.times.append(sim.time)
            self.heights.append(float(sim.G[1, :sim.nm].max()))

        def variables(self, sim):
            return {"max_height": np.array(self.heights), "max_height_time": np.array(self.times)}


    class Undeclared(Observer):
        def fire(self, sim):
            pass

        def variables(self, sim):
            return {"secret": np.zeros(3)}


    class ReadsNothingThere(Observer):
        reads = ("no_such_array",)

        def fire(self, sim):
            pass
''')

FALL = ["domain.gravity=9.81 m/s^2", "run.duration=10 ms"]


@pytest.fixture
def usermod(tmp_path, monkeypatch):
    (tmp_path / "usermod.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("usermod", None)
    import usermod

    return usermod


def _free_fall(z0, t):
    """z(t) of a grain falling from rest in vacuum (reduced gravity g (1 - rho_f/rho_p), here rho_f = 0)."""
    return z0 - 0.5 * 9.81 * t**2


def test_observer_passed_from_python_gets_its_variable_into_the_dataset_and_file(usermod, tmp_path):
    ob = usermod.MaxHeight(every=1e-3)
    sim = simulation(grains([0.01], [0.05], [250e-6]), *FALL, "fluid.density=0 kg/m^3", observers=[ob])
    ds = sim.run()
    assert ds["max_height"].attrs["units"] == "m"
    t = ds["max_height_time"].values
    period = round(1e-3 / sim.dt)  # whole steps (Periodic.every_time)
    assert t.size == sim.total_steps // period and t.size >= 9
    np.testing.assert_allclose(t, np.arange(1, t.size + 1) * period * sim.dt, rtol=1e-12)
    # the recorded heights are the grain's free fall (independent closed form; position Verlet is exact
    # for constant acceleration up to round-off)
    np.testing.assert_allclose(ds["max_height"].values, _free_fall(0.05, t), rtol=0, atol=1e-12)
    from saltation.io.netcdf import write_dataset

    path = write_dataset(ds, tmp_path / "run.nc")
    with xr.open_dataset(path) as back:
        assert back["max_height"].attrs == {"units": "m", "long_name": "height of the highest grain centre"}
        np.testing.assert_array_equal(back["max_height"].values, ds["max_height"].values)


def test_observer_named_in_a_scene_file_reaches_the_file_of_saltation_run(usermod, tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(textwrap.dedent('''
        [domain]
        length = "5 mm"
        [grains]
        count = 20
        [bed]
        fixed_count = 20
        placement_height = "5 mm"
        cache = false
        min_settle_time = "0.01 s"
        max_settle_time = "0.5 s"
        [flow]
        model = "none"
        [run]
        duration = "4 ms"
        progress = false

        [[observers]]
        name = "usermod:MaxHeight"
        every = "0.5 ms"
    '''))
    env_path = f"{tmp_path}"
    r = subprocess.run([sys.executable, "-m", "saltation", "run", str(scene), "-o", str(tmp_path / "out.nc")],
                       capture_output=True, text=True, timeout=600,
                       env={**__import__("os").environ, "PYTHONPATH": env_path + ":" +
                            __import__("os").environ.get("PYTHONPATH", "")})
    assert r.returncode == 0, r.stderr
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert ds["max_height"].attrs["units"] == "m"
        period = round(0.5e-3 / ds.attrs["time_step"])  # whole steps (Periodic.every_time)
        assert ds.sizes["max_height_time"] == ds.attrs["steps"] // period >= 7  # 4 ms every 0.5 ms
        # the highest centre of the settled bed, never above the placement height
        assert 0 < float(ds["max_height"].max()) < 5e-3
        # the same numbers as the grains' own snapshots at t = 0 (the recorder and the snapshots agree)
        top0 = float(ds["grain_z"].isel(snapshot=0).where(ds["grain_fixed"] == 0).max())
        assert float(ds["max_height"][0]) == pytest.approx(top0, abs=5e-5)  # 0.5 ms of settling at most


def test_scene_observer_parameters_are_unit_checked(usermod):
    tree = {"observers": [{"name": "usermod:MaxHeight", "every": "1 m"}]}
    with pytest.raises(SceneError, match=r"observers\[0\]\.every = \"1 m\": expected a time"):
        load_scene(tree)
    with pytest.raises(SceneError, match=r"observers\[0\]\.often"):
        load_scene({"observers": [{"name": "usermod:MaxHeight", "often": "1 ms"}]})
    with pytest.raises(SceneError, match=r"observers\[0\]\.name"):
        load_scene({"observers": [{"name": "usermod:NoSuchObserver"}]})
    s = load_scene({"observers": [{"name": "usermod:MaxHeight", "every": "2 ms"}]})
    (named,) = s.observers
    assert named.make().every == pytest.approx(2e-3)
    # the resolved scene keeps the entry as written, so a run folder's scene.toml names it again
    assert load_scene(text=s.to_toml()).observers[0].kwargs == named.kwargs


def test_an_undeclared_variable_is_an_error_not_dropped(usermod):
    sim = simulation(grains([0.01], [0.05], [250e-6]), *FALL, observers=[usermod.Undeclared()])
    with pytest.raises(SimulationError, match="Undeclared returned the variable 'secret' without declaring it"):
        sim.run()


def test_an_observer_that_reads_what_does_not_exist_is_refused_at_attach(usermod):
    sim = simulation(grains([0.01], [0.05], [250e-6]), *FALL, observers=[usermod.ReadsNothingThere()])
    with pytest.raises(SimulationError, match="reads 'no_such_array'"):
        sim.run(duration=1e-4)
    assert sim.step == 0  # refused before any step


def test_every_built_in_variable_has_units_in_the_file(tmp_path):
    """Nothing the engine or the default observers write lacks units or a long name."""
    sc = load_scene(overrides=["grains.count=10", "bed.fixed_count=10", "domain.length=2.5 mm", "flow.model=none",
                               "run.duration=0.5 ms", "bed.cache=false", "bed.placement_height=3 mm",
                               "run.progress=false", "bed.max_settle_time=0.5 s", "bed.min_settle_time=0.01 s"])
    ds = build_simulation(sc).run()
    for name in ds.variables:
        assert ds[name].attrs.get("units") is not None and ds[name].attrs.get("long_name"), name
    assert ds["grain_x"].shape == (ds.sizes["snapshot"], ds.sizes["grain"])
    assert int(layout.X) == 0


def test_two_observers_writing_one_name_are_refused_before_any_step():
    from saltation.observe.observers import ProfileRecorder

    sim = simulation(grains([0.01], [0.05], [250e-6]), *FALL,
                     observers=[ProfileRecorder(interval=1e-3), ProfileRecorder(interval=2e-3)])
    with pytest.raises(SimulationError, match="declares the output 'time', which observer ProfileRecorder writes"):
        sim.run()
    assert sim.step == 0


def test_observers_written_as_one_table_get_a_message_that_says_so():
    with pytest.raises(SceneError, match=r"expected an array of tables, written \[\[observers\]\]"):
        load_scene({"observers": {"name": "profiles"}})
