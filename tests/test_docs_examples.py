"""The runnable examples in the public modules' docstrings are executed (and so kept true)."""

import doctest
import importlib

import pytest

MODULES = ["saltation", "saltation.scene.loader", "saltation.laws.base", "saltation.scene.registry",
           "saltation.kernels.integrators", "saltation.observe.triggers", "saltation.engine.simulation",
           "saltation.campaign", "saltation.core.spec", "saltation.kernels.layout", "saltation.kernels.params",
           "saltation.kernels.state", "saltation.engine.coupler", "saltation.application.compose",
           "saltation.application.build", "saltation.application.runs", "saltation.observe.variables",
           "saltation.observe.observers", "saltation.laws.turbulence", "saltation.kernels.rng"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0, f"{name} has no example"
    assert result.failed == 0
