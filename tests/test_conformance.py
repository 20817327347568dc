"""One conformance test over every registered law: declared units, a compiling kernel, and
compiled == plain-Python evaluation on random inputs."""

import math

import attrs
import numpy as np
import pytest

from saltation.scene import registry
from saltation.laws.base import Law
from saltation.core.units import ureg

LAWS = [(group, name, cls) for group in registry.law_groups() for name, cls in registry.registered(group).items()]


@pytest.mark.parametrize("group,name,cls", LAWS, ids=[f"{g}:{n}" for g, n, _ in LAWS])
def test_parameters_declare_units_and_defaults(group, name, cls):
    assert issubclass(cls, registry.law_groups()[group]) and issubclass(cls, Law)
    assert cls.name == name
    law = cls()
    assert attrs.has(cls)
    for pname, default, dim, doc in cls.describe_parameters():
        assert doc, f"{name}.{pname} has no description"
        if dim is not None:
            ureg.get_dimensionality(dim)  # a valid pint dimension
            assert isinstance(default, str), "dimensional defaults are written with units"
            q = ureg.Quantity(default)
            assert math.isclose(q.to_base_units().magnitude, getattr(law, pname), rel_tol=1e-12)
    p = law.parameters()
    fields = cls.parameter_fields()
    # the kernel parameters start with the declared ones, in order; a law may append derived values
    assert p.dtype == np.float64 and p.shape[0] >= len(fields)
    assert np.array_equal(p[: len(fields)], [float(getattr(law, f.name)) for f in fields])


CONTACT = [c for g, n, c in LAWS if g == "contact_laws"]
DRAG = [c for g, n, c in LAWS if g == "drag_laws"]
MIXING = [c for g, n, c in LAWS if g == "mixing_lengths"]
FLOW = [c for g, n, c in LAWS if g == "flow_models" and c.kind == "dynamic"]
TURBULENCE = [c for g, n, c in LAWS if g == "turbulence_models" and c.kernel is not None]


@pytest.mark.parametrize("cls", CONTACT, ids=lambda c: c.name)
def test_contact_kernel_compiled_equals_python(cls, rng):
    law = cls()
    p = law.parameters()
    for _ in range(200):
        args = (rng.uniform(0, 1e-5), rng.normal(0, 1), rng.normal(0, 1), rng.uniform(1e-10, 1e-6),
                rng.uniform(1e-5, 1e-3))
        assert np.allclose(cls.kernel(p, *args), law.evaluate(*args), rtol=1e-13, atol=0)


@pytest.mark.parametrize("cls", DRAG, ids=lambda c: c.name)
def test_drag_kernel_compiled_equals_python(cls, rng):
    law = cls()
    p = law.kernel_parameters(1.225, 1.4e-5)
    for _ in range(200):
        args = (rng.normal(0, 5), rng.normal(0, 2), rng.uniform(2e-5, 2e-3))
        assert np.allclose(cls.kernel(p, *args), law.evaluate(1.225, 1.4e-5, *args), rtol=1e-13, atol=0)


@pytest.mark.parametrize("cls", MIXING, ids=lambda c: c.name)
def test_mixing_kernel_compiled_equals_python(cls, rng):
    law = cls()
    n, dz = 200, 2e-4
    u = np.concatenate([[0.0], np.cumsum(rng.uniform(0, 0.2, n))])
    for steady in (True, False):
        a = np.zeros(n)
        cls.kernel(law.parameters(), u, a, dz, 1.4e-5, 0.4, steady)
        b = law.evaluate(u, dz, 1.4e-5, 0.4, steady)
        assert np.allclose(a, b, rtol=1e-13, atol=0)
        assert np.all(np.diff(a) >= 0) and np.all(a > 0)  # Eq. 8: l grows with height


@pytest.mark.parametrize("cls", FLOW, ids=lambda c: c.name)
def test_flow_kernel_compiled_equals_python(cls, rng):
    model = cls()
    n, dz = 200, 2e-4
    p = model.kernel_parameters(1.225, 1.4e-5, 0.4, dz)
    u = np.concatenate([[0.0], np.cumsum(rng.uniform(0, 0.2, n))])
    l = np.linspace(1e-5, 0.02, n)
    Fd = rng.uniform(0, 3, n + 1)
    beta = rng.uniform(0, 10, n + 1)
    a, b = u.copy(), u.copy()
    cls.kernel(p, a, l, Fd, beta, 1e-4, np.zeros((4, n + 1)))
    cls.kernel.py_func(p, b, l, Fd, beta, 1e-4, np.zeros((4, n + 1)))
    assert np.allclose(a, b, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("cls", TURBULENCE, ids=lambda c: c.name)
def test_turbulence_kernel_compiled_equals_python(cls, rng):
    law = cls()
    p = law.kernel_parameters(3)
    for k in range(200):
        state = (0.0, 0.0) if k % 10 == 0 else tuple(rng.normal(0, 1, 2))  # also a grain entering the turbulence
        args = (rng.uniform(1e-6, 1e-3), rng.uniform(1e-3, 1.0), rng.normal(0, 300), rng.uniform(1e-5, 0.05),
                rng.normal(0, 2), rng.normal(0, 1), rng.uniform(1e-4, 1.0), *state, *rng.normal(0, 1, 2))
        out = cls.kernel(p, *args)
        assert np.allclose(out, law.evaluate(*args, scene_seed=3), rtol=1e-12, atol=0)
        assert np.all(np.isfinite(out))


@pytest.mark.parametrize("name", list(registry.registered("size_distributions")))
def test_size_distributions_reproduce_d50(name):
    from saltation.laws.sizes import volume_median

    cls = registry.registered("size_distributions")[name]
    d = cls().sample(1500, np.random.default_rng(1))
    assert np.all(d > 0)
    assert volume_median(d) == pytest.approx(250e-6, rel=1e-12)
