r"""The forcing term of every discrete formulation, one sample at a time.

All three formulations of :mod:`dmpkit.primitives.formulations` share the form of Schaal (2006)
[1]_, Eq. 6, extended by the spring-cancelling term of Hoffmann et al. (2009) [2]_:

.. math::

    u = \mathrm{gate}(s)\, A\, \Phi(s) + c\, s\, (g - y_0), \qquad
    \Phi(s) = \frac{\sum_i \psi_i(s) w_i}{\sum_i \psi_i(s)},

with ``A`` the per-DOF amplitude (``g - y0``, or the stiffness for ``hoffmann2009``) and ``c`` the
spring-cancelling coefficient (``-alpha_z beta_z`` for ``hoffmann2009``, else 0). Its time
derivative, which the exact Hermite integration needs, follows from the chain rule with the
phase rates and the goal's rate. Two kernels evaluate it, each one source that numba compiles
when it is installed (and that runs as plain numpy or Python otherwise): :func:`forcing`,
vectorised over time, for a rollout's whole grid and for every step that is coupled or has a
moving goal, and :func:`forcing_sample`, plain loops over the active kernels of one sample,
inside :func:`free_running_step`, the compiled online step. Tests hold the two to rounding error.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
.. [2] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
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
    """Return the forcing input ``u`` and its time derivative at T phase values, arrays (T, D).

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


def floor_sums(centres: np.ndarray, widths: np.ndarray, weights_t: np.ndarray) -> np.ndarray:
    """Sum over all kernels that :func:`forcing_sample` needs far from every kernel, (3, D + 1).

    Rows: ``sum_i v_i``, ``sum_i h_i v_i`` and ``sum_i h_i c_i v_i`` with ``v_i`` the weights
    ``w_i`` (columns ``0 .. D - 1``) and 1 (column ``D``). With every kernel at the floor
    ``psi_i = p`` these give ``sum_i psi_i w_i = p sum_i w_i`` and
    ``sum_i psi_i' w_i = -2 p (s sum_i h_i w_i - sum_i h_i c_i w_i)``.
    """
    values = np.column_stack([weights_t, np.ones(centres.size)])
    return np.array(np.array([np.ones(centres.size), widths, widths * centres]) @ values, order="C")


@jit(inline=True)
def forcing_sample(
    s: float,
    ds: float,
    gate: float,
    dgate: float,
    centres: np.ndarray,
    widths: np.ndarray,
    weights_t: np.ndarray,
    floor_sums: np.ndarray,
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
    is near the floor ``exp(MIN_EXPONENT)`` (before the first kernel, after the last) the floored
    kernels count as in :func:`forcing`, through the sums of :func:`floor_sums`, so that a sample
    far from every kernel costs O(D). ``weights_t`` is the weight matrix transposed, (K, D), so the
    inner loop runs along memory.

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
    highest = MIN_EXPONENT
    for k in range(n_kernels):
        d = s - centres[k]
        highest = max(highest, -widths[k] * d * d)
    total = 0.0
    dtotal = 0.0
    if highest - RELEVANCE >= MIN_EXPONENT:
        # Kernels below exp(-RELEVANCE) of the largest change no digit of the result.
        for j in range(n_dof):
            u[j] = 0.0
            du[j] = 0.0
        for k in range(n_kernels):
            d = s - centres[k]
            exponent = -widths[k] * d * d
            if exponent < highest - RELEVANCE:
                continue
            psi = np.exp(exponent)
            dpsi = -2.0 * widths[k] * d * psi
            total += psi
            dtotal += dpsi
            for j in range(n_dof):
                u[j] += psi * weights_t[k, j]
                du[j] += dpsi * weights_t[k, j]
    else:
        # Every kernel at the floor, plus what the few above it add to that.
        floor = np.exp(MIN_EXPONENT)
        for j in range(n_dof):
            u[j] = floor * floor_sums[0, j]
            du[j] = -2.0 * floor * (s * floor_sums[1, j] - floor_sums[2, j])
        total = floor * floor_sums[0, n_dof]
        dtotal = -2.0 * floor * (s * floor_sums[1, n_dof] - floor_sums[2, n_dof])
        for k in range(n_kernels):
            d = s - centres[k]
            exponent = -widths[k] * d * d
            if exponent <= MIN_EXPONENT:
                continue
            psi = np.exp(exponent) - floor
            dpsi = -2.0 * widths[k] * d * psi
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


_HEADER = 7
"""Entries of :func:`step_constants` before its phase pack: ``n, K, D`` and the 4 ``params``."""


def step_constants(
    phase_pack: np.ndarray,
    basis: np.ndarray,
    weights_t: np.ndarray,
    sums: np.ndarray,
    fixed: np.ndarray,
    params: np.ndarray,
    step_map: np.ndarray,
) -> np.ndarray:
    """Everything :func:`free_running_step` holds fixed over a movement, packed in one array.

    One argument crosses from Python into the compiled kernel instead of seven: numba checks the
    type of every argument of every call, which costs about as much as the step itself.

    Parameters
    ----------
    phase_pack : array (n, 2 n + 2)
        ``[Phi_p | b_p | A | b]`` of the phase system: its exact transition over the step and its
        rate matrices ``tau dx/dt = A x + b``.
    basis : array (2, K)
        Kernel centres and widths.
    weights_t : array (K, D)
        Weights, transposed.
    sums : array (3, D + 1)
        :func:`floor_sums` of the kernels and weights.
    fixed : array (3, D)
        Amplitude ``A``, span ``g - y0`` and goal ``g``.
    params : array (4,)
        ``tau`` of the phase, the index of the gate in the phase state, the spring-cancelling
        coefficient ``c`` and the amplitude-rate flag (1 if ``A = g - y0``; the goal is fixed
        here, so it does not enter).
    step_map : array (4, 7)
        :func:`dmpkit.numerics.transformation.step_map` for the layout ``y, z,
        (u: p0, m0, p1, m1), (goal: const)``.
    """
    n, k, d = phase_pack.shape[0], basis.shape[1], weights_t.shape[1]
    parts = (phase_pack, basis, weights_t, sums, fixed, step_map)
    return np.concatenate([[n, k, d], params, *(np.ravel(p) for p in parts)]).astype(float)


def with_step(
    constants: np.ndarray, step_map: np.ndarray, phase_pack: np.ndarray | None = None
) -> np.ndarray:
    """Return a copy of packed constants with another step's map (and phase transition).

    For :func:`step_constants` a new step length changes only the phase system's transition in
    ``phase_pack`` (its rate matrices stay) and the ``step_map``; for :func:`periodic_constants`
    (``phase_pack`` ``None``) a new step length or period changes the ``step_map`` alone. Both
    packs end with the step map; the kernels, weights, amplitude and goal are copied as they are.
    """
    out = constants.copy()
    if phase_pack is not None:
        out[_HEADER : _HEADER + phase_pack.size] = phase_pack.ravel()
    out[out.size - step_map.size :] = step_map.ravel()
    return out


@jit(inline=True)
def _step_views(c):
    """Return the arrays of :func:`step_constants`, as views of the packed array."""
    n, k, d = int(c[0]), int(c[1]), int(c[2])
    params = c[3:_HEADER]
    o = _HEADER
    pack = c[o : o + n * (2 * n + 2)].reshape((n, 2 * n + 2))
    o += n * (2 * n + 2)
    basis = c[o : o + 2 * k].reshape((2, k))
    o += 2 * k
    weights_t = c[o : o + k * d].reshape((k, d))
    o += k * d
    sums = c[o : o + 3 * (d + 1)].reshape((3, d + 1))
    o += 3 * (d + 1)
    fixed = c[o : o + 3 * d].reshape((3, d))
    o += 3 * d
    step_map = c[o : o + 28].reshape((4, 7))
    return pack, basis, weights_t, sums, fixed, params, step_map


@jit
def free_running_step(phase: np.ndarray, constants: np.ndarray, state: np.ndarray) -> np.ndarray:
    """One online step of an uncoupled discrete DMP with a fixed goal, in one call.

    The phase advances by its exact transition ``x1 = Phi_p x0 + b_p``; the forcing is evaluated
    at the new phase with the rate from ``tau dx/dt = A x + b`` (:func:`forcing_sample`);
    the step map then gives ``[y1, z1, yd1, ydd1]``.

    Parameters
    ----------
    phase : array (n,)
        Phase state, advanced in place.
    constants : array
        :func:`step_constants` of the movement and the step length.
    state : array (4, D)
        ``y, z, u, du/dt`` at the start of the step, replaced in place by those at its end.

    Returns
    -------
    array (3, D)
        ``y1, yd1, ydd1``, a new array.
    """
    pack, basis, weights_t, sums, fixed, params, step_map = _step_views(constants)
    out = np.empty((3, state.shape[1]))
    _advance(phase, pack, basis, weights_t, sums, fixed, params, step_map, state, out[0],
             out[1], out[2])  # fmt: skip
    return out


@jit(inline=True)
def _advance(phase, phase_pack, basis, weights_t, sums, fixed, params, step_map, state, y, yd, ydd):
    """Run the body of :func:`free_running_step`, writing ``y1, yd1, ydd1`` into the rows given."""
    n = phase.shape[0]
    n_dof = state.shape[1]
    tau_phase = params[0]
    gate_index = int(params[1])
    # The phase has one or two states: its transition written out, no temporary array.
    x0 = phase[0]
    x1 = phase[1] if n == 2 else 0.0
    phase[0] = phase_pack[0, n] + phase_pack[0, 0] * x0 + (phase_pack[0, 1] * x1 if n == 2 else 0.0)
    if n == 2:
        phase[1] = phase_pack[1, n] + phase_pack[1, 0] * x0 + phase_pack[1, 1] * x1
    s = phase[0]
    gate = phase[gate_index]
    ds = phase_pack[0, 2 * n + 1]
    dgate = phase_pack[gate_index, 2 * n + 1]
    for j in range(n):
        ds += phase_pack[0, n + 1 + j] * phase[j]
        dgate += phase_pack[gate_index, n + 1 + j] * phase[j]
    # u1 and du1 go to the rows of yd1 and ydd1 until those are known.
    forcing_sample(
        s, ds / tau_phase, gate, dgate / tau_phase, basis[0], basis[1], weights_t, sums,
        fixed[0], fixed[1], params[2], yd, ydd,
    )
    for j in range(n_dof):
        u1 = yd[j]
        du1 = ydd[j]
        y0, z0, u0, du0, g = state[0, j], state[1, j], state[2, j], state[3, j], fixed[2, j]
        y1 = _row(step_map, 0, y0, z0, u0, du0, u1, du1, g)
        z1 = _row(step_map, 1, y0, z0, u0, du0, u1, du1, g)
        yd[j] = _row(step_map, 2, y0, z0, u0, du0, u1, du1, g)
        ydd[j] = _row(step_map, 3, y0, z0, u0, du0, u1, du1, g)
        y[j] = y1
        state[0, j] = y1
        state[1, j] = z1
        state[2, j] = u1
        state[3, j] = du1


@jit(inline=True)
def _row(m, i, a0, a1, a2, a3, a4, a5, a6):
    """Row ``i`` of the step map times the seven values of one DOF, summed in column order."""
    acc = m[i, 0] * a0
    acc += m[i, 1] * a1
    acc += m[i, 2] * a2
    acc += m[i, 3] * a3
    acc += m[i, 4] * a4
    acc += m[i, 5] * a5
    acc += m[i, 6] * a6
    return acc


def periodic_constants(
    basis: np.ndarray,
    weights: np.ndarray,
    dof_phase: np.ndarray,
    fixed: np.ndarray,
    step_map: np.ndarray,
) -> np.ndarray:
    """Pack everything :func:`periodic_step` holds fixed into one array.

    See :func:`step_constants`; the arguments are those of :func:`periodic_step`'s Parameters.
    """
    k, d = basis.shape[1], weights.shape[0]
    parts = (basis, weights, dof_phase, fixed, step_map)
    return np.concatenate([[k, d], *(np.ravel(p) for p in parts)]).astype(float)


@jit
def periodic_step(
    phase1: float, rate: float, constants: np.ndarray, state: np.ndarray, shapes: np.ndarray
) -> np.ndarray:
    r"""One online step of a free-running rhythmic DMP with fixed amplitude and baseline.

    Each DOF ``j`` sees the phase ``phi_j = m_j phi + delta_j`` and the von Mises kernels
    ``psi_i = exp(h_i (cos(phi_j - c_i) - 1))``; its forcing is ``f_j = r_j Phi(phi_j)`` with
    ``df_j/dt = r_j m_j Phi'(phi_j) dphi/dt``, the weighted average of
    :func:`dmpkit.numerics.periodic.periodic_shape` written as plain loops (DOF on one phase share
    one evaluation of the kernels). ``step_map`` (layout ``y, z, (u_z: p0, m0, p1, m1),
    (goal: const)``) then gives ``[y1, z1, yd1, ydd1]``.

    .. math::

        \Phi(\varphi) = \frac{\sum_i \psi_i(\varphi) w_i}{\sum_i \psi_i(\varphi)}, \qquad
        \Phi'(\varphi) = \frac{\sum_i \psi_i' w_i - \Phi \sum_i \psi_i'}{\sum_i \psi_i}, \qquad
        \psi_i' = -h_i \sin(\varphi - c_i)\, \psi_i

    Parameters
    ----------
    phase1 : float
        The shared phase at the end of the step (unwrapped).
    rate : float
        ``dphi/dt`` over the step.
    constants : array
        :func:`periodic_constants` of the following five arrays.
    basis : array (4, K)
        Kernel centres ``c_i``, widths ``h_i``, ``cos c_i`` and ``sin c_i`` (the kernels take
        ``cos(phi - c_i)`` and ``sin(phi - c_i)`` by the angle-difference identities, so a phase
        costs one sine and one cosine, not one per kernel).
    weights : array (D, K)
    dof_phase : array (2, D)
        Frequency ratios ``m_j`` and phase offsets ``delta_j``.
    fixed : array (2, D)
        Amplitude ``r`` and baseline ``g``.
    step_map : array (4, 7)
    state : array (n, D), n >= 2
        Rows ``y`` and ``z`` at the start of the step (further rows are not read).
    shapes : array (2, D)
        ``Phi(phi_j)`` and ``m_j Phi'(phi_j)`` at the start of the step, replaced in place by
        those at its end.

    Returns
    -------
    array (7, D)
        A new array: ``y1, z1, yd1, ydd1``, and ``y1, yd1, ydd1`` again (rows the caller may hand
        out while it keeps the first ones as its state).

    References
    ----------
    Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P. and Schaal, S. (2013). Dynamical
    movement primitives: learning attractor models for motor behaviors. *Neural Computation*
    25(2), 328-373 (Eq. 2.9-2.11).
    """
    n_kernels, n_dof = int(constants[0]), int(constants[1])
    o = 2
    basis = constants[o : o + 4 * n_kernels].reshape((4, n_kernels))
    o += 4 * n_kernels
    weights = constants[o : o + n_dof * n_kernels].reshape((n_dof, n_kernels))
    o += n_dof * n_kernels
    dof_phase = constants[o : o + 2 * n_dof].reshape((2, n_dof))
    o += 2 * n_dof
    fixed = constants[o : o + 2 * n_dof].reshape((2, n_dof))
    o += 2 * n_dof
    step_map = constants[o : o + 28].reshape((4, 7))
    psi = np.empty(n_kernels)
    dpsi = np.empty(n_kernels)
    out = np.empty((7, n_dof))
    total = 1.0
    dtotal = 0.0
    last = np.nan
    for j in range(n_dof):
        ratio = dof_phase[0, j]
        phi = ratio * phase1 + dof_phase[1, j]
        if phi != last:
            total = 0.0
            dtotal = 0.0
            cos_phi = np.cos(phi)
            sin_phi = np.sin(phi)
            for k in range(n_kernels):
                cos_d = cos_phi * basis[2, k] + sin_phi * basis[3, k]
                sin_d = sin_phi * basis[2, k] - cos_phi * basis[3, k]
                psi[k] = np.exp(basis[1, k] * (cos_d - 1.0))
                dpsi[k] = -basis[1, k] * sin_d * psi[k]
                total += psi[k]
                dtotal += dpsi[k]
            last = phi
        acc = 0.0
        dacc = 0.0
        for k in range(n_kernels):
            acc += psi[k] * weights[j, k]
            dacc += dpsi[k] * weights[j, k]
        shape1 = acc / total
        dshape1 = ratio * ((dacc - shape1 * dtotal) / total)
        r = fixed[0, j]
        f0 = r * shapes[0, j]
        df0 = r * shapes[1, j] * rate
        f1 = r * shape1
        df1 = r * dshape1 * rate
        rows = (state[0, j], state[1, j], f0, df0, f1, df1, fixed[1, j])
        for i in range(4):
            acc = 0.0
            for c in range(7):
                acc += step_map[i, c] * rows[c]
            out[i, j] = acc
        out[4, j] = out[0, j]
        out[5, j] = out[2, j]
        out[6, j] = out[3, j]
        shapes[0, j] = shape1
        shapes[1, j] = dshape1
    return out


@jit
def free_running_rollout(
    phase: np.ndarray, constants: np.ndarray, state: np.ndarray, out: np.ndarray
) -> None:
    """:func:`free_running_step` ``out.shape[1] - 1`` times, a whole open-loop replay in one call.

    Arguments as for :func:`free_running_step` (``phase`` and ``state`` are advanced in place);
    ``out`` (3, N + 1, D) receives ``y``, ``yd`` and ``ydd`` after each of the N steps in its
    rows ``1 ... N`` (row 0, the start, is the caller's): one contiguous array, which the
    compiled loop writes faster than a view that leaves out its first row.
    """
    pack, basis, weights_t, sums, fixed, params, step_map = _step_views(constants)
    for k in range(1, out.shape[1]):
        _advance(phase, pack, basis, weights_t, sums, fixed, params, step_map, state,
                 out[0, k], out[1, k], out[2, k])  # fmt: skip
