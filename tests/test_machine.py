"""What makes two machines one kind for a bit-for-bit check (core/machine.py, docs/reproduction.md "Bit for bit,
and where not"): numpy's SIMD targets and the C library, not the CPU's name."""

from saltation.core.machine import machine_kind, same_kind, simd_to_disable

ZEN1 = {"machine_cpu": "znver1", "machine_simd": "X86_V3", "machine_libc": "glibc 2.36"}
ZEN5 = {"machine_cpu": "znver5", "machine_simd": "X86_V3 X86_V4 AVX512_ICL", "machine_libc": "glibc 2.36"}


def test_a_kind_is_numpys_targets_and_the_c_library_not_the_cpu_name():
    """Two CPUs whose numpy dispatches to the same targets are one kind; the same CPU with AVX-512 switched on or
    off in numpy is two; another C library is another kind; a description without SIMD targets (records made before
    they were named) falls back to the CPU's name, and one without a machine gives None (bitwise by default)."""
    zen5_as_avx2 = {**ZEN5, "machine_simd": "X86_V3"}
    assert same_kind(ZEN1, zen5_as_avx2) is True
    assert same_kind(ZEN1, ZEN5) is False
    assert same_kind(ZEN1, {**ZEN1, "machine_libc": "musl 1.2"}) is False
    old = {"machine_cpu": "znver1", "machine_libc": "glibc 2.36"}
    assert same_kind(old, zen5_as_avx2) is False and same_kind(old, ZEN1) is True
    assert same_kind({}, ZEN1) is None


def test_the_targets_to_switch_off_are_those_the_other_machine_lacked():
    assert simd_to_disable(ZEN5, ZEN1) == "X86_V4 AVX512_ICL"
    assert simd_to_disable(ZEN1, ZEN5) is None  # nothing to switch off here gives AVX-512
    assert simd_to_disable(ZEN1, ZEN1) is None and simd_to_disable(ZEN1, {}) is None


def test_this_machine_names_the_targets_numpy_dispatches_to():
    """``machine_simd`` is the subset of numpy's dispatch targets that this CPU has and that are not switched off:
    an independent reading of numpy's own tables."""
    from numpy._core import _multiarray_umath as um

    want = [t for t in um.__cpu_dispatch__ if um.__cpu_features__.get(t)]
    assert sorted(machine_kind()["machine_simd"].split()) == sorted(want)


def test_the_rerun_chain_refuses_to_add_records_of_another_kind(tmp_path, monkeypatch):
    """benchmarks/rerun_ensemble.py adds records to the kept folders only on the kind of machine that made their
    newest record: on an AVX-512 numpy beside AVX2 records it names the setting that makes the two agree, on the same
    kind it lets the chain run, and a folder without records names no machine to keep to."""
    import importlib.util
    from pathlib import Path

    import netCDF4

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "rerun_ensemble.py"
    spec = importlib.util.spec_from_file_location("rerun_ensemble", path)
    chain = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(chain)
    folder = tmp_path / "kept"
    (folder / "records").mkdir(parents=True)
    assert chain.refuse_other_machine([folder]) is None
    with netCDF4.Dataset(folder / "records" / "a.nc", "w") as nc:
        nc.setncatts({"record": 1, **ZEN1})
    monkeypatch.setattr(chain, "machine_kind", lambda: ZEN5)
    why = chain.refuse_other_machine([folder, tmp_path / "absent"])
    assert why is not None and 'NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL"' in why and "a.nc" in why
    monkeypatch.setattr(chain, "machine_kind", lambda: {**ZEN5, "machine_simd": "X86_V3"})
    assert chain.refuse_other_machine([folder]) is None
    monkeypatch.setattr(chain, "machine_kind", lambda: {**ZEN1, "machine_libc": "musl 1.2"})
    assert "no setting here" in chain.refuse_other_machine([folder])


_VOLUMES = """
import sys
import numpy as np
from saltation.kernels.state import Grains
from saltation.kernels import layout
d = np.random.default_rng(7).uniform(6e-5, 1e-3, 20000)
z = np.zeros_like(d)
G = Grains(z, z, d, z, z, z, np.zeros(d.size, dtype=bool)).pack(2650.0)
sys.stdout.write(G[layout.VOL].tobytes().hex() + " " + G[layout.M].tobytes().hex())
"""


def test_the_grain_volumes_do_not_depend_on_numpys_simd_targets():
    """The packed volumes and masses (kernels/state.py, ``sphere_volume``) are the same bits with every numpy
    SIMD target of this CPU switched off as with all on: a settling bed is chaotic in the masses, so a last-bit
    difference here moved whole beds (docs/reproduction.md, "Bit for bit, and where not"). It catches a return to
    numpy's ``d**3`` only where numpy dispatches its power to a SIMD kernel of its own (AVX-512: 1,040 of these
    20,000 volumes differ there); on AVX2 both paths call ``pow``. Each volume is also the exact pi/6 d^3 to within
    the two roundings of pow and the product (checked in 40-digit decimals)."""
    import decimal
    import os
    import subprocess
    import sys

    import numpy as np

    targets = machine_kind()["machine_simd"]
    runs = []
    for disable in ("", targets):
        env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": disable}
        done = subprocess.run([sys.executable, "-c", _VOLUMES], env=env, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        runs.append(done.stdout)
    assert runs[0] == runs[1], f"the volumes depend on numpy's SIMD targets ({targets})"
    vol = np.frombuffer(bytes.fromhex(runs[0].split()[0]), dtype=float)
    d = np.random.default_rng(7).uniform(6e-5, 1e-3, 20000)
    ctx = decimal.Context(prec=40)
    pi6 = ctx.divide(decimal.Decimal("3.141592653589793238462643383279502884197"), 6)
    exact = np.array([float(ctx.multiply(pi6, ctx.power(decimal.Decimal(x), 3))) for x in d[:2000]])
    assert np.all(np.abs(vol[:2000] - exact) <= 3 * np.spacing(exact))
