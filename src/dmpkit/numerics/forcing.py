"""The forcing term of every discrete formulation, one sample at a time (paper Eq. 6).

All three formulations of :mod:`dmpkit.primitives.formulations` share the form

    u = gate * A * Phi(s) + c * s * (g - y0),     Phi(s) = sum_i psi_i w_i / sum_i psi_i

with ``A`` the per-DOF amplitude (``g - y0``, or the stiffness for ``hoffmann2009``) and ``c`` the
spring-cancelling coefficient (``-alpha_z beta_z`` for ``hoffmann2009``, else 0). Its time
derivative, which the exact Hermite integration needs, follows from the chain rule with the
phase rates and the goal's rate. Two kernels evaluate it, each one source that numba compiles
when it is installed (and that runs as plain numpy or Python otherwise): :func:`forcing`,
vectorised over time, for a rollout's whole grid and for every step that is coupled or has a
moving goal, and :func:`forcing_sample`, plain loops over the active kernels of one sample,
inside :func:`free_running_step`, the compiled online step. Tests hold the two to rounding error.
"""

from __future__ import annotations

import numpy as np

from dmpkit._jit import jit

MIN_EXPONENT = -40.0
"""Kernel exponents are floored here: ``exp(-40) ~ 4e-18`` of a kernel's peak is below double
precision relative to the kernels that matter, the normalisation never divides by zero, products
of two tails stay out of the subnormal range (where arithmetic slows down), and most kernels of a
sample are this far away, so their exponential need not be evaluated at all."""

RELEVANCE = 37.0
"""A kernel whose activation is below ``exp(-37) ~ 9e-17`` of the largest one at a phase value
changes no digit of the normalised weighted average there; :func:`forcing_sample` skips it."""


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
    ``psi_i' = -2 h_i (s - c_i) psi_i``, and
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
def forcing_sample(
    s: float,
    ds: float,
    gate: float,
    dgate: float,
    centres: np.ndarray,
    widths: np.ndarray,
    weights_t: np.ndarray,
    amplitude: np.ndarray,
    span: np.ndarray,
    spring: float,
    u: np.ndarray,
    du: np.ndarray,
) -> None:
    r""":func:`forcing` at one phase value with a fixed goal, written into ``u`` and ``du`` (D,).

    The per-sample form of the online step: plain loops over the kernels and DOF, accumulating
    only the kernels within ``exp(-RELEVANCE)`` of the largest activation (about ten of fifty at
    the default width); the others are below double precision relative to it. Where every kernel
    is at the floor ``exp(MIN_EXPONENT)`` all of them count, as in :func:`forcing`.
    ``weights_t`` is the weight matrix transposed, (K, D), so the inner loop runs along memory.

    .. math::

        u = \mathrm{gate}\, A\, \Phi(s) + c\, s\, (g - y_0), \qquad
        \dot u = A\, (\dot{\mathrm{gate}}\, \Phi + \mathrm{gate}\, \dot s\, \Phi'(s))
        + c\, \dot s\, (g - y_0)

    References
    ----------
    Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans and
    humanoid robotics. In *Adaptive Motion of Animals and Machines*, Springer, 261-280 (Eq. 6).
    """
    n_dof = weights_t.shape[1]
    n_kernels = centres.shape[0]
    exponents = np.empty(n_kernels)
    highest = MIN_EXPONENT
    for k in range(n_kernels):
        d = s - centres[k]
        exponents[k] = max(-widths[k] * d * d, MIN_EXPONENT)
        highest = max(highest, exponents[k])
    # Kernels below exp(-RELEVANCE) of the largest change no digit of the result.
    cutoff = max(highest - RELEVANCE, MIN_EXPONENT)
    for j in range(n_dof):
        u[j] = 0.0
        du[j] = 0.0
    total = 0.0
    dtotal = 0.0
    for k in range(n_kernels):
        if exponents[k] < cutoff:
            continue
        psi = np.exp(exponents[k])
        dpsi = -2.0 * widths[k] * (s - centres[k]) * psi
        total += psi
        dtotal += dpsi
        for j in range(n_dof):
            u[j] += psi * weights_t[k, j]
            du[j] += dpsi * weights_t[k, j]
    for j in range(n_dof):
        shape = u[j] / total
        dshape = (du[j] - shape * dtotal) / total
        u[j] = gate * amplitude[j] * shape + spring * s * span[j]
        du[j] = amplitude[j] * (dgate * shape + gate * ds * dshape) + spring * ds * span[j]


@jit
def free_running_step(
    phase: np.ndarray,
    phase_pack: np.ndarray,
    basis: np.ndarray,
    weights_t: np.ndarray,
    fixed: np.ndarray,
    params: np.ndarray,
    step_map: np.ndarray,
    state: np.ndarray,
) -> np.ndarray:
    """One online step of an uncoupled discrete DMP with a fixed goal, in one call.

    The phase advances by its exact transition ``x1 = Phi_p x0 + b_p``; the forcing is evaluated
    at the new phase with the rate from ``tau dx/dt = A x + b`` (:func:`forcing_sample`);
    ``step_map`` (:func:`dmpkit.numerics.transformation.step_map` for the layout ``y, z,
    (u: p0, m0, p1, m1), (goal: const)``) then gives ``[y1, z1, yd1, ydd1]``.

    Parameters
    ----------
    phase : array (n,)
        Phase state, advanced in place.
    phase_pack : array (n, 2 n + 2)
        ``[Phi_p | b_p | A | b]`` of the phase system.
    basis : array (2, K)
        Kernel centres and widths.
    weights_t : array (K, D)
        Weights, transposed.
    fixed : array (3, D)
        Amplitude ``A``, span ``g - y0`` and goal ``g``.
    params : array (4,)
        ``tau`` of the phase, the index of the gate in the phase state, the spring-cancelling
        coefficient ``c`` and the amplitude-rate flag (1 if ``A = g - y0``; the goal is fixed
        here, so it does not enter).
    step_map : array (4, 7)
    state : array (4, D)
        ``y, z, u, du/dt`` at the start of the step, replaced in place by those at its end.

    Returns
    -------
    array (3, D)
        ``y1, yd1, ydd1``, a new array.
    """
    n = phase.shape[0]
    n_dof = state.shape[1]
    tau_phase = params[0]
    gate_index = int(params[1])
    # The phase has one or two states: plain loops, cheap compiled or not.
    old = phase.copy()
    for i in range(n):
        acc = phase_pack[i, n]
        for j in range(n):
            acc += phase_pack[i, j] * old[j]
        phase[i] = acc
    s = phase[0]
    gate = phase[gate_index]
    ds = phase_pack[0, 2 * n + 1]
    dgate = phase_pack[gate_index, 2 * n + 1]
    for j in range(n):
        ds += phase_pack[0, n + 1 + j] * phase[j]
        dgate += phase_pack[gate_index, n + 1 + j] * phase[j]
    out = np.empty((3, n_dof))
    # u1 and du1 go to the rows of yd1 and ydd1 until those are known.
    forcing_sample(
        s, ds / tau_phase, gate, dgate / tau_phase, basis[0], basis[1], weights_t, fixed[0],
        fixed[1], params[2], out[1], out[2],
    )
    for j in range(n_dof):
        u1 = out[1, j]
        du1 = out[2, j]
        rows = (state[0, j], state[1, j], state[2, j], state[3, j], u1, du1, fixed[2, j])
        for i in range(4):
            acc = 0.0
            for c in range(7):
                acc += step_map[i, c] * rows[c]
            if i == 0:
                out[0, j] = acc
                state[0, j] = acc
            elif i == 1:
                state[1, j] = acc
            else:
                out[i - 1, j] = acc
        state[2, j] = u1
        state[3, j] = du1
    return out
