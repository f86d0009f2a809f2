"""The compiled kernels are the plain-numpy source run by numba: both must give the same numbers."""

import numpy as np
import pytest

from dmpkit._jit import USE_NUMBA
from dmpkit.numerics.forcing import forcing, free_running_step


def _plain(func):
    return getattr(func, "py_func", func)


@pytest.mark.skipif(not USE_NUMBA, reason="numba not installed: only the plain source exists")
def test_compiled_forcing_equals_plain_source():
    rng = np.random.default_rng(0)
    s, ds, gate, dgate = (rng.uniform(0, 1, 40) for _ in range(4))
    centres = np.linspace(0, 1, 20)
    widths = rng.uniform(50, 400, 20)
    weights = rng.normal(size=(3, 20))
    amplitude, span, dgoal = (rng.normal(size=3) for _ in range(3))
    args = (s, ds, gate, dgate, centres, widths, weights, amplitude, span, dgoal, -156.25, 1.0)
    for a, b in zip(forcing(*args), _plain(forcing)(*args), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)


@pytest.mark.skipif(not USE_NUMBA, reason="numba not installed: only the plain source exists")
def test_compiled_step_equals_plain_source():
    rng = np.random.default_rng(1)
    pack = rng.normal(size=(2, 6))
    basis = np.array([np.linspace(0, 1, 10), np.full(10, 80.0)])
    weights = rng.normal(size=(4, 10))
    fixed = rng.normal(size=(3, 4))
    step = rng.normal(size=(4, 7))
    yz, u0, du0 = rng.normal(size=(2, 4)), rng.normal(size=4), rng.normal(size=4)
    args = (np.array([0.3, 0.7]), pack, 2.0, 1, basis, weights, fixed, 0.0, 1.0, step, yz, u0, du0)
    for a, b in zip(free_running_step(*args), _plain(free_running_step)(*args), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
