"""pytest plugin for the mutation run (docs/testing.md): with ``NUMBA_DISABLE_JIT=1`` numba's decorators
return the plain function, which has no ``py_func``; the laws' ``evaluate`` and some tests call it. This
plugin, loaded before the package (``-p nojit``), makes ``numba.njit`` and ``numba.jit`` return the function
with ``py_func`` set to itself, so that the interpreted run takes the same paths as the compiled one.
It does nothing when the JIT is on."""

import numba

if numba.config.DISABLE_JIT:
    def _plain(*args, **kwargs):
        def wrap(func):
            func.py_func = func
            return func

        if len(args) == 1 and callable(args[0]) and not kwargs:
            return wrap(args[0])
        return wrap

    numba.njit = _plain
    numba.jit = _plain
