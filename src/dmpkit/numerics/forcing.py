"""The forcing term of every discrete formulation, one sample at a time (paper Eq. 6).

All three formulations of :mod:`dmpkit.primitives.formulations` share the form

    u = gate * A * Phi(s) + c * s * (g - y0),     Phi(s) = sum_i psi_i w_i / sum_i psi_i

with ``A`` the per-DOF amplitude (``g - y0``, or the stiffness for ``hoffmann2009``) and ``c`` the
spring-cancelling coefficient (``-alpha_z beta_z`` for ``hoffmann2009``, else 0). Its time
derivative, which the exact Hermite integration needs, follows from the chain rule with the
phase rates and the goal's rate. :func:`forcing_at` is the single implementation: online steps
call it once per step and :func:`forcing_on_grid` loops it over a rollout's time grid, so both
evaluate the same arithmetic. Both are compiled with numba when it is installed.
"""

from __future__ import annotations

import numpy as np

from dmpkit._jit import jit

MIN_EXPONENT = -200.0
"""Kernel exponents are floored here (exp(-200) ~ 1e-87): far below any kernel's influence, never
zero, and products of two tails stay out of the subnormal range, where arithmetic slows down."""


@jit
def forcing_at(
    s: float,
    ds: float,
    gate: float,
    dgate: float,
    centres: np.ndarray,
    widths: np.ndarray,
    weights: np.ndarray,
    amplitude: np.ndarray,
    span: np.ndarray,
    dgoal: np.ndarray,
    spring: float,
    amplitude_rate: float,
):
    """Forcing input ``u`` (D,) and its time derivative at one phase value.

    Parameters
    ----------
    s, ds, gate, dgate : float
        Phase, its rate, gate and its rate.
    centres, widths : arrays (K,)
        ``c_i`` and ``h_i`` of ``psi_i = exp(-h_i (s - c_i)^2)``.
    weights : array (D, K)
    amplitude : array (D,)
        ``A``.
    span, dgoal : arrays (D,)
        ``g - y0`` and ``dg/dt``.
    spring : float
        ``c`` above.
    amplitude_rate : float
        1 if ``A = g - y0`` (so ``dA/dt = dg/dt``), 0 if ``A`` is constant.

    Notes
    -----
    ``dPhi/ds = (sum psi_i' w_i - Phi sum psi_i') / sum psi_i`` with
    ``psi_i' = -2 h_i (s - c_i) psi_i`` (SPEC 1.1), and
    ``du/dt = A (dgate Phi + gate ds dPhi/ds) + dA/dt gate Phi + c (ds (g - y0) + s dg/dt)``.
    """
    d = s - centres
    psi = np.exp(np.maximum(-widths * d * d, MIN_EXPONENT))
    dpsi = (-2.0 * widths) * d * psi
    total = np.sum(psi)
    shape = np.dot(weights, psi) / total
    dshape = (np.dot(weights, dpsi) - shape * np.sum(dpsi)) / total
    u = (gate * amplitude) * shape + (spring * s) * span
    du = (
        amplitude * (dgate * shape + (gate * ds) * dshape)
        + (amplitude_rate * gate) * (dgoal * shape)
        + spring * (ds * span + s * dgoal)
    )
    return u, du


@jit
def forcing_on_grid(
    s: np.ndarray,
    ds: np.ndarray,
    gate: np.ndarray,
    dgate: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    weights: np.ndarray,
    amplitude: np.ndarray,
    span: np.ndarray,
    spring: float,
):
    """:func:`forcing_at` at every sample of a free-running phase (fixed goal); arrays (T, D)."""
    n = s.shape[0]
    u = np.empty((n, weights.shape[0]))
    du = np.empty((n, weights.shape[0]))
    still = np.zeros(weights.shape[0])
    for k in range(n):
        u[k], du[k] = forcing_at(
            s[k], ds[k], gate[k], dgate[k], centres, widths, weights, amplitude, span, still,
            spring, 0.0,
        )
    return u, du


@jit
def free_running_step(
    phase: np.ndarray,
    phase_transition: np.ndarray,
    phase_offset: np.ndarray,
    phase_matrix: np.ndarray,
    phase_input: np.ndarray,
    tau_phase: float,
    gate_index: int,
    centres: np.ndarray,
    widths: np.ndarray,
    weights: np.ndarray,
    amplitude: np.ndarray,
    span: np.ndarray,
    spring: float,
    amplitude_rate: float,
    step_map: np.ndarray,
    yz: np.ndarray,
    u0: np.ndarray,
    du0: np.ndarray,
    goal: np.ndarray,
):
    """One online step of an uncoupled discrete DMP with a fixed goal, in one call.

    The phase advances by its exact transition (``x1 = Phi_p x0 + b_p``), the forcing is
    evaluated at the new phase with its rate from ``tau dx/dt = A_p x + b_p`` (:func:`forcing_at`),
    and ``step_map`` (:func:`dmpkit.numerics.transformation.step_map` for the layout ``y, z,
    (u: p0, m0, p1, m1), (goal: const)``) gives ``[y1, z1, yd1, ydd1]``.

    Returns the new phase, the (4, D) result and the forcing input and rate at the step's end.
    """
    new = np.dot(phase_transition, phase) + phase_offset
    rates = (np.dot(phase_matrix, new) + phase_input) / tau_phase
    u1, du1 = forcing_at(
        new[0], rates[0], new[gate_index], rates[gate_index], centres, widths, weights,
        amplitude, span, np.zeros(span.shape[0]), spring, amplitude_rate,
    )
    rows = np.empty((7, span.shape[0]))
    rows[0] = yz[0]
    rows[1] = yz[1]
    rows[2] = u0
    rows[3] = du0
    rows[4] = u1
    rows[5] = du1
    rows[6] = goal
    return new, np.dot(step_map, rows), u1, du1
