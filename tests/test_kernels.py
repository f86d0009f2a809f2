"""The step kernels, one call at a time: the compiled kernel equals its own plain source, and the
per-sample kernels equal the vectorised forcing term and step map they stand in for.

One kernel call is a short, well-conditioned computation (a few hundred products and sums), so
compiled and plain code may differ only by the rounding of a different summation order or fused
multiply-adds: a few ulps of the largest term. The tolerances below (1e-13 relative to the
largest entry) are that, with a margin of about ten. A forcing term's time derivative is the
difference of two sums (``(sum psi' w - Phi sum psi') / sum psi``) that cancel to about a
hundredth of either near a kernel's centre, so where two different summations of it are compared
the tolerance is 1e-12 of the result (measured: 1.6e-13 at worst).
"""

import numpy as np
import pytest

from dmpkit._jit import USE_NUMBA
from dmpkit.numerics.forcing import (
    MIN_EXPONENT,
    floor_sums,
    forcing,
    forcing_sample,
    free_running_rollout,
    free_running_step,
    periodic_constants,
    periodic_step,
    step_constants,
)
from dmpkit.numerics.periodic import periodic_shape, von_mises_centres
from dmpkit.numerics.phase import ExponentialPhase, SecondOrderPhase, phase_transition
from dmpkit.numerics.transformation import GOAL, U_Z, step_map

compiled_only = pytest.mark.skipif(not USE_NUMBA, reason="not compiled: only the plain source runs")


def _plain(func):
    return getattr(func, "py_func", func)


def _close(actual, desired, rtol=1e-13):
    """Equal to ``rtol`` of the largest magnitude in ``desired``."""
    scale = max(float(np.max(np.abs(desired))), 1e-300)
    np.testing.assert_allclose(actual, desired, rtol=0.0, atol=rtol * scale)


def _forcing_args(seed: int, n_samples: int = 40):
    rng = np.random.default_rng(seed)
    s, ds, gate, dgate = (rng.uniform(0, 1, n_samples) for _ in range(4))
    centres = np.linspace(0, 1, 20)
    widths = rng.uniform(50, 400, 20)
    weights = rng.normal(size=(3, 20))
    amplitude, span, dgoal = (rng.normal(size=3) for _ in range(3))
    return s, ds, gate, dgate, centres, widths, weights, amplitude, span, dgoal


@compiled_only
def test_compiled_forcing_equals_plain_source():
    args = (*_forcing_args(0), -156.25, 1.0)
    for a, b in zip(forcing(*args), _plain(forcing)(*args), strict=True):
        _close(a, b)


@pytest.mark.parametrize("spring", [0.0, -156.25])
def test_forcing_sample_equals_vectorised_forcing(spring):
    """Near the kernels, between them, at the edge of the floor and far outside."""
    s, ds, gate, dgate, centres, widths, weights, amplitude, span, _ = _forcing_args(2)
    widths = np.full(20, 2e3)
    weights_t = np.array(weights.T, order="C")
    sums = floor_sums(centres, widths, weights_t)
    # -0.1 and 1.1: the nearest kernel is exp(-20) down, so the floored ones still count.
    for phase in (*s[:10], -0.1, 1.1, -0.4, 1.5, 3.0):
        u_ref, du_ref = forcing(
            np.array([phase]), ds[:1], gate[:1], dgate[:1], centres, widths, weights, amplitude,
            span, np.zeros(3), spring, 1.0,
        )
        for kernel in {forcing_sample, _plain(forcing_sample)}:
            u, du = np.empty(3), np.empty(3)
            kernel(phase, ds[0], gate[0], dgate[0], centres, widths, weights_t, sums,
                   amplitude, span, spring, u, du)  # fmt: skip
            _close(u, u_ref[0])
            _close(du, du_ref[0], rtol=1e-12)
    far = -widths[0] * 3.0**2
    assert far < MIN_EXPONENT  # the last phase value above is beyond every kernel's reach


def _reference_step(system, phase, dt, tau, weights, fixed, spring, state):
    """The step the kernel stands in for: exact phase transition, vectorised forcing, step map."""
    phi, offset = phase_transition(system, dt / tau)
    new = phi @ phase + offset
    rates = system.rates(new, tau)
    centres, widths = np.linspace(1, 0.01, weights.shape[1]), np.full(weights.shape[1], 300.0)
    u, du = forcing(
        np.atleast_1d(system.phase(new)), np.atleast_1d(system.phase(rates)),
        np.atleast_1d(system.gate(new)), np.atleast_1d(system.gate(rates)), centres, widths,
        weights, fixed[0], fixed[1], np.zeros(fixed.shape[1]), spring, 1.0,
    )  # fmt: skip
    layout = ("y", "z", (U_Z, "p0"), (U_Z, "m0"), (U_Z, "p1"), (U_Z, "m1"), (GOAL, "const"))
    step = step_map(25.0, 6.25, tau, dt, layout)
    out = step @ np.array([state[0], state[1], state[2], state[3], u[0], du[0], fixed[2]])
    return new, out, u[0], du[0], (centres, widths), step


@pytest.mark.parametrize("system", [SecondOrderPhase(25.0), ExponentialPhase(25.0 / 3.0)])
def test_step_kernel_equals_forcing_and_step_map(system):
    rng = np.random.default_rng(1)
    weights = rng.normal(size=(4, 10))
    fixed = rng.normal(size=(3, 4))
    state = rng.normal(size=(4, 4))
    phase = np.array([0.3, 0.5])[: system.n_state]
    tau, dt, spring = 0.4, 0.002, -156.25
    new, out, u1, du1, basis, step = _reference_step(
        system, phase, dt, tau, weights, fixed, spring, state
    )
    gate_index = 1 if system.n_state == 2 else 0
    phi, offset = phase_transition(system, dt / tau)
    a, b = system.matrices
    pack = np.column_stack([phi, offset, a, b])
    params = np.array([tau, gate_index, spring, 1.0])
    weights_t = np.array(weights.T, order="C")
    sums = floor_sums(*basis, weights_t)
    constants = step_constants(pack, np.array(basis), weights_t, sums, fixed, params, step)
    for kernel in {free_running_step, _plain(free_running_step)}:
        ph, st = phase.copy(), state.copy()
        result = kernel(ph, constants, st)
        _close(ph, new)
        _close(result, out[[0, 2, 3]])
        _close(st, np.array([out[0], out[1], u1, du1]))
    # The rollout kernel is that step, repeated: its first sample is the step's.
    for kernel in {free_running_rollout, _plain(free_running_rollout)}:
        ph, st, rows = phase.copy(), state.copy(), np.full((3, 6, 4), -7.0)
        kernel(ph, constants, st, rows)
        assert np.all(rows[:, 0] == -7.0)  # the start row is the caller's
        _close(rows[:, 1], out[[0, 2, 3]])
        again = phase.copy(), state.copy()
        for k in range(1, 6):
            _close(rows[:, k], free_running_step(again[0], constants, again[1]))


@compiled_only
def test_compiled_step_equals_plain_source():
    rng = np.random.default_rng(3)
    pack = rng.normal(size=(2, 6))
    basis = np.array([np.linspace(0, 1, 10), np.full(10, 80.0)])
    weights_t = rng.normal(size=(10, 4))
    sums = floor_sums(basis[0], basis[1], weights_t)
    fixed = rng.normal(size=(3, 4))
    step = rng.normal(size=(4, 7))
    params = np.array([2.0, 1.0, 0.0, 1.0])
    phase, state = np.array([0.3, 0.7]), rng.normal(size=(4, 4))
    constants = step_constants(pack, basis, weights_t, sums, fixed, params, step)
    outs = []
    for kernel in (free_running_step, _plain(free_running_step)):
        ph, st = phase.copy(), state.copy()
        outs.append((kernel(ph, constants, st), ph, st))
    for a, b in zip(*outs, strict=True):
        _close(a, b)


def _periodic_case(seed: int):
    rng = np.random.default_rng(seed)
    centres, widths = von_mises_centres(12)
    basis = np.array([centres, widths, np.cos(centres), np.sin(centres)])
    weights = rng.normal(size=(5, 12))
    # Two DOF on the shared phase, one at twice its frequency, one shifted.
    dof_phase = np.array([[1.0, 1.0, 2.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.4, 0.0]])
    fixed = np.array([rng.uniform(0.5, 2.0, 5), rng.normal(size=5)])
    step = np.array(
        step_map(25.0, 6.25, 0.2, 0.003, ("y", "z", (U_Z, "p0"), (U_Z, "m0"), (U_Z, "p1"),
                                          (U_Z, "m1"), (GOAL, "const"))),
        order="C",
    )  # fmt: skip
    return basis, weights, dof_phase, fixed, step, rng.normal(size=(7, 5))


def _periodic_shapes(phase, basis, weights, dof_phase):
    shape, dshape = np.empty(5), np.empty(5)
    for j in range(5):
        a, b = periodic_shape(dof_phase[0, j] * phase + dof_phase[1, j], basis[0], basis[1],
                              weights[j : j + 1])  # fmt: skip
        shape[j], dshape[j] = a[0], dof_phase[0, j] * b[0]
    return np.array([shape, dshape])


def test_periodic_step_equals_periodic_shape_and_step_map():
    basis, weights, dof_phase, fixed, step, state = _periodic_case(4)
    phase0, rate = 5.9, 1.0 / 0.2
    phase1 = phase0 + 0.003 * rate
    before = _periodic_shapes(phase0, basis, weights, dof_phase)
    after = _periodic_shapes(phase1, basis, weights, dof_phase)
    r, g = fixed
    rows = np.array([state[0], state[1], r * before[0], r * before[1] * rate, r * after[0],
                     r * after[1] * rate, g])  # fmt: skip
    expected = step @ rows
    constants = periodic_constants(basis, weights, dof_phase, fixed, step)
    for kernel in {periodic_step, _plain(periodic_step)}:
        shapes = before.copy()
        out = kernel(phase1, rate, constants, state, shapes)
        _close(shapes, after)
        _close(out[:4], expected)
        _close(out[4:], expected[[0, 2, 3]])


@compiled_only
def test_compiled_periodic_step_equals_plain_source():
    basis, weights, dof_phase, fixed, step, state = _periodic_case(5)
    shapes = _periodic_shapes(1.0, basis, weights, dof_phase)
    constants = periodic_constants(basis, weights, dof_phase, fixed, step)
    outs = []
    for kernel in (periodic_step, _plain(periodic_step)):
        buf = shapes.copy()
        outs.append((kernel(1.02, 1.0, constants, state, buf), buf))
    for a, b in zip(*outs, strict=True):
        _close(a, b)


def test_small_expm_is_the_matrix_exponential_for_one_matrix_and_a_stack():
    """Compiled and plain source alike, against scipy's expm; a stack is each of its matrices."""
    from scipy.linalg import expm

    from dmpkit.numerics.linear import _expm_stack, small_expm

    rng = np.random.default_rng(11)
    stack = rng.normal(size=(6, 5, 5)) * np.array([0.01, 0.1, 0.5, 1.0, 3.0, 10.0])[:, None, None]
    one = small_expm(stack[3])
    assert one.shape == (5, 5)
    _close(one, expm(stack[3]))
    together = small_expm(stack)
    for m, e in zip(stack, together, strict=True):
        # The stack shares the largest norm's squarings: rounding of a few more products.
        _close(e, expm(m), rtol=1e-11)
    for kernel in {_expm_stack, _plain(_expm_stack)}:
        _close(kernel(np.ascontiguousarray(stack[3:4]))[0], one)


def test_normalised_basis_rows_compiled_plain_and_array_form_agree():
    """The compiled rows (exponentials only above the floor), their plain source and the array
    form of ``gaussian_activations``: one sum order against another, rounding only."""
    from dmpkit.numerics.basis import gaussian_activations, normalized_design, normalized_rows
    from dmpkit.numerics.forcing import MIN_EXPONENT

    rng = np.random.default_rng(5)
    centres = np.exp(-3.0 * np.linspace(0.0, 1.0, 30))
    widths = 1.0 / (2.0 * (0.55 * np.abs(np.gradient(centres))) ** 2)
    # Phase values inside, between and far outside the kernels (rows at the floor).
    s = np.concatenate([rng.uniform(0.0, 1.0, 200), [0.0, 1.0, -5.0, 7.0]])
    gate = rng.uniform(0.0, 2.0, s.size)
    psi = gaussian_activations(s, centres, widths)
    expected = psi / psi.sum(axis=1, keepdims=True) * gate[:, None]
    assert np.any(psi == np.exp(MIN_EXPONENT))  # the floor is exercised
    for kernel in {normalized_rows, _plain(normalized_rows)}:
        rows = kernel(s, centres, widths, gate, np.empty((s.size, centres.size)))
        _close(rows, expected)
    _close(normalized_design(s, centres, widths, gate), expected)
    _close(normalized_design(s, centres, widths), expected / gate[:, None])
