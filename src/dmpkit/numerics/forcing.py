"""The forcing term of every discrete formulation, one sample at a time (paper Eq. 6).

All three formulations of :mod:`dmpkit.primitives.formulations` share the form

    u = gate * A * Phi(s) + c * s * (g - y0),     Phi(s) = sum_i psi_i w_i / sum_i psi_i

with ``A`` the per-DOF amplitude (``g - y0``, or the stiffness for ``hoffmann2009``) and ``c`` the
spring-cancelling coefficient (``-alpha_z beta_z`` for ``hoffmann2009``, else 0). Its time
derivative, which the exact Hermite integration needs, follows from the chain rule with the
phase rates and the goal's rate. :func:`forcing` is the single implementation, vectorised over
time: a rollout calls it on its whole grid, an online step on one sample. It is compiled with
numba when numba is installed, and runs as plain numpy otherwise.
"""

from __future__ import annotations

import numpy as np

from dmpkit._jit import jit

MIN_EXPONENT = -40.0
"""Kernel exponents are floored here: ``exp(-40) ~ 4e-18`` of a kernel's peak is below double
precision relative to the kernels that matter, the normalisation never divides by zero, products
of two tails stay out of the subnormal range (where arithmetic slows down), and most kernels of a
sample are this far away, so their exponential need not be evaluated at all."""


@jit
def forcing(
    s: np.ndarray,
    ds: np.ndarray,
    gate: np.ndarray,
    dgate: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    weights: np.ndarray,
    amplitude: np.ndarray,
    span: np.ndarray,
    dgoal: np.ndarray,
    spring: float,
    amplitude_rate: float,
):
    """Forcing input ``u`` and its time derivative at T phase values, arrays (T, D).

    Parameters
    ----------
    s, ds, gate, dgate : arrays (T,)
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
    d = s[:, None] - centres[None, :]
    psi = np.exp(np.maximum(-widths[None, :] * d * d, MIN_EXPONENT))
    dpsi = (-2.0 * widths[None, :]) * d * psi
    total = np.sum(psi, axis=1)[:, None]
    weights_t = np.ascontiguousarray(weights.T)
    shape = np.dot(psi, weights_t) / total
    dshape = (np.dot(dpsi, weights_t) - shape * np.sum(dpsi, axis=1)[:, None]) / total
    s_, ds_ = s[:, None], ds[:, None]
    gate_, dgate_ = gate[:, None], dgate[:, None]
    u = gate_ * amplitude * shape + spring * s_ * span
    du = (
        amplitude * (dgate_ * shape + gate_ * ds_ * dshape)
        + amplitude_rate * gate_ * dgoal * shape
        + spring * (ds_ * span + s_ * dgoal)
    )
    return u, du


@jit
def free_running_step(
    phase: np.ndarray,
    phase_pack: np.ndarray,
    tau_phase: float,
    gate_index: int,
    basis: np.ndarray,
    weights: np.ndarray,
    fixed: np.ndarray,
    spring: float,
    amplitude_rate: float,
    step_map: np.ndarray,
    yz: np.ndarray,
    u0: np.ndarray,
    du0: np.ndarray,
):
    """One online step of an uncoupled discrete DMP with a fixed goal, in one call.

    The phase advances by its exact transition ``x1 = Phi_p x0 + b_p``; the forcing is evaluated
    at the new phase with the rate from ``tau dx/dt = A x + b`` (:func:`forcing`); ``step_map``
    (:func:`dmpkit.numerics.transformation.step_map` for the layout ``y, z, (u: p0, m0, p1, m1),
    (goal: const)``) then gives ``[y1, z1, yd1, ydd1]``.

    Parameters
    ----------
    phase_pack : array (n, 2 n + 2)
        ``[Phi_p | b_p | A | b]`` of the phase system.
    basis : array (2, K)
        Kernel centres and widths.
    fixed : array (3, D)
        Amplitude ``A``, span ``g - y0`` and goal ``g``.

    Returns
    -------
    phase1 : array (n,)
    result : array (4, D)
        ``y1, z1, yd1, ydd1``.
    u1, du1 : arrays (D,)
    """
    n = phase.shape[0]
    # The phase has one or two states: plain loops, cheap compiled or not.
    new = np.empty(n)
    rates = np.empty(n)
    for i in range(n):
        acc = phase_pack[i, n]
        for j in range(n):
            acc += phase_pack[i, j] * phase[j]
        new[i] = acc
    for i in range(n):
        acc = phase_pack[i, 2 * n + 1]
        for j in range(n):
            acc += phase_pack[i, n + 1 + j] * new[j]
        rates[i] = acc / tau_phase
    u, du = forcing(
        new[0:1], rates[0:1], new[gate_index : gate_index + 1], rates[gate_index : gate_index + 1],
        basis[0], basis[1], weights, fixed[0], fixed[1], np.zeros(fixed.shape[1]), spring,
        amplitude_rate,
    )
    rows = np.empty((7, fixed.shape[1]))
    rows[0] = yz[0]
    rows[1] = yz[1]
    rows[2] = u0
    rows[3] = du0
    rows[4] = u[0]
    rows[5] = du[0]
    rows[6] = fixed[2]
    return new, np.dot(step_map, rows), u[0], du[0]
