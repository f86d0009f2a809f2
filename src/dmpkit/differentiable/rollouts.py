r"""Batched DMP, ProDMP and ProMP rollouts as pure JAX functions of their parameters.

A grid (:func:`dmp_grid`, :func:`promp_grid`) holds what does not depend on the parameters: the
phase and the normalised basis at the samples, the exact step matrices, the closed-form
operator. The rollouts take N parameter sets, weights (N, D, K), goals and starts (N, D),
durations (N,), and return positions, velocities and accelerations (N, T + 1, D); they are
differentiable in all of them.

**DMP.** Per DOF, the transformation system of the formulation (Ijspeert et al. 2013 [1]_)

.. math::

    \tau \dot y = z + u_y, \qquad \tau \dot z = \alpha_z (\beta_z (g - y) - z) + u_z,

with the forcing input :math:`u = A\, \mathrm{gate}(s) \frac{\sum_i \psi_i(s) w_i}
{\sum_i \psi_i(s)} + c\, s\, (g - y_0)` in :math:`u_y` or :math:`u_z`, as
:mod:`dmpkit.primitives.formulations` defines it. With :math:`\sigma = t / \tau` the system is
time invariant, and :math:`\tau` is proportional to the duration :math:`T`, so on the grid
:math:`t_k = k\, h\, T / n` the phase, the basis and the one-step propagators
:math:`[y, z]_{k+1} = \Phi [y, z]_k + \Gamma q_k` (the inputs held as cubic Hermite
polynomials, :mod:`dmpkit.numerics.linear`) are the same for every duration; the duration enters
through :math:`z_0 = \tau \dot y_0` and the outputs :math:`\dot y = (z + u_y) / \tau`,
:math:`\ddot y = (\mathrm{d}z/\mathrm{d}\sigma + \mathrm{d}u_y/\mathrm{d}\sigma) / \tau^2`.

**ProDMP.** The recursion is linear, so the positions are, per DOF (Li et al. 2023 [2]_),

.. math::

    y_k = A\, H_k w + a_k y_0 + b_k z_0 + c_k g + e_k\, c\, (g - y_0),

with :math:`H` (T + 1, K) the response to each gated kernel and :math:`a, b, c, e` the
responses to the boundary conditions and to the spring offset, computed once per grid:
one matrix product replaces the recursion.

**ProMP.** :math:`y(z) = \Phi(z) w`, :math:`\dot y = \Phi'(z) w / T`,
:math:`\ddot y = \Phi''(z) w / T^2` with the normalised Gaussian basis of
:mod:`dmpkit.numerics.basis` on the phase :math:`z = t / T` (Paraschos et al. 2013 [3]_).

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373. https://doi.org/10.1162/NECO_a_00393
.. [2] Li, G., Jin, Z., Volpp, M., Otto, F., Lioutikov, R., Neumann, G. (2023). ProDMP: a
   unified perspective on dynamic and probabilistic movement primitives. IEEE Robotics and
   Automation Letters, 8(4), 2325-2332. https://doi.org/10.1109/LRA.2023.3248443
.. [3] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
   primitives. Advances in Neural Information Processing Systems 26, 2616-2624.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from dmpkit._validation import positive_float
from dmpkit.numerics.basis import centres_in_time, gaussian_activations
from dmpkit.numerics.forcing import MIN_EXPONENT
from dmpkit.numerics.linear import hermite_step_matrices
from dmpkit.numerics.phase import phase_on_grid
from dmpkit.numerics.transformation import GOAL, U_Y, U_Z, transformation_matrices
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.primitives.discrete_transport import transport_weights
from dmpkit.primitives.formulations import get_formulation

__all__ = [
    "DMPGrid",
    "ProMPGrid",
    "Rollout",
    "dmp_grid",
    "dmp_rollout",
    "prodmp_rollout",
    "promp_grid",
    "promp_rollout",
]

MAX_SAMPLES = 10**6
"""Most samples a grid may have (its arrays are (samples, kernels))."""


class Rollout(NamedTuple):
    """Trajectories of N parameter sets: ``t`` (N, T + 1); ``y``, ``yd``, ``ydd`` (N, T + 1, D)."""

    t: jax.Array
    y: jax.Array
    yd: jax.Array
    ydd: jax.Array


@dataclass(frozen=True, eq=False)
class DMPGrid:
    """The parameter-free part of a batched DMP rollout; made by :func:`dmp_grid`.

    Attributes
    ----------
    formulation : str
    n_steps : int
        Steps of the grid (it has ``n_steps + 1`` samples).
    horizon : float
        The grid covers ``horizon`` durations.
    alpha_z, beta_z : float
    tau_per_duration : float
        ``tau / T``.
    velocity_form, amplitude_scaled : bool
        The forcing term enters ``tau dy/dt`` (``schaal2003``); it is scaled by ``g - y0``.
    spring : float
        ``c`` of the spring-cancelling offset ``c s (g - y0)`` (``hoffmann2009``; else 0).
    centres, widths : arrays (K,)
    transport : array (K,) or None
        The ``minjerk`` formulation's transport weights.
    fraction : array (T + 1,)
        Sample times divided by the duration.
    s, ds, gate, dgate : arrays (T + 1,)
        Phase, gate and their rates with respect to ``sigma = t / tau``.
    basis, dbasis : arrays (T + 1, K)
        The normalised kernels ``B_i(s)`` and ``dB_i/ds``.
    phi : array (2, 2)
    gamma : array (2, 12)
        One step's propagators in ``sigma``.
    operator : array (T + 1, 2, K + 4)
        ``(y, z)`` responses to each gated kernel, ``y0``, ``z0``, ``g`` and the spring offset
        (the ProDMP's closed form).
    """

    formulation: str
    n_steps: int
    horizon: float
    alpha_z: float
    beta_z: float
    tau_per_duration: float
    velocity_form: bool
    amplitude_scaled: bool
    spring: float
    centres: np.ndarray
    widths: np.ndarray
    transport: np.ndarray | None
    fraction: np.ndarray
    s: np.ndarray
    ds: np.ndarray
    gate: np.ndarray
    dgate: np.ndarray
    basis: np.ndarray
    dbasis: np.ndarray
    phi: np.ndarray
    gamma: np.ndarray
    operator: np.ndarray

    @property
    def n_basis(self) -> int:
        """Number of kernels ``K`` (columns of the weights)."""
        return int(self.centres.size)

    @property
    def stiffness(self) -> float:
        """``alpha_z beta_z``."""
        return self.alpha_z * self.beta_z


def _normalised_basis(s: np.ndarray, centres: np.ndarray, widths: np.ndarray):
    """``B_i(s)`` and ``dB_i/ds``, (T, K), with the exponent floor of the numpy forcing term."""
    d = s[:, None] - centres[None, :]
    psi = np.exp(np.maximum(-widths[None, :] * d * d, MIN_EXPONENT))
    dpsi = (-2.0 * widths[None, :]) * d * psi
    total = psi.sum(axis=1, keepdims=True)
    basis = psi / total
    dbasis = (dpsi - basis * dpsi.sum(axis=1, keepdims=True)) / total
    return basis, dbasis


def dmp_grid(
    dmp: DiscreteDMP | None = None, *, n_steps: int = 1000, horizon: float = 1.0
) -> DMPGrid:
    """Return the grid of a batched rollout of a :class:`~dmpkit.DiscreteDMP`'s formulation.

    Parameters
    ----------
    dmp : DiscreteDMP, optional
        The model whose hyperparameters (formulation, gains, convergence) and kernels are used:
        a fitted model's own kernels, else those its ``n_basis``, ``width_scale`` and
        ``hold_kernel`` make (default ``DiscreteDMP()``, 50 kernels of the ``minjerk``
        formulation).
    n_steps : int
        Steps of the grid, the same for every duration (``n_steps + 1`` samples).
    horizon : float
        The grid covers ``horizon`` times the duration (1: until the duration; more to watch
        the convergence, like ``rollout``'s ``t_end``).

    Returns
    -------
    DMPGrid
    """
    if dmp is None:
        dmp = DiscreteDMP()
    if not isinstance(dmp, DiscreteDMP):
        raise TypeError(f"dmp must be a DiscreteDMP, got {type(dmp).__name__}")
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)):
        raise TypeError(f"n_steps must be an int, got {type(n_steps).__name__}")
    if not 1 <= n_steps < MAX_SAMPLES:
        raise ValueError(f"n_steps must be in [1, {MAX_SAMPLES}), got {n_steps}")
    horizon = positive_float(horizon, "horizon")
    config = dmp.config
    if config.formulation not in ("minjerk", "ijspeert2013", "hoffmann2009", "schaal2003"):
        raise ValueError(f"formulation {config.formulation!r} has no differentiable rollout")
    form = get_formulation(config.formulation)
    system = config.phase_system
    if getattr(dmp, "centres_", None) is not None:
        centres, widths = np.array(dmp.centres_, float), np.array(dmp.widths_, float)
    else:
        held = bool(dmp.hold_kernel) and dmp.hold > 0 and dmp.learner != "rfwr"
        centres, widths = centres_in_time(
            system, dmp.n_basis, dmp.width_scale, config.convergence, int(held)
        )
        centres, widths = np.array(centres), np.array(widths)
    tau_1 = float(system.tau_for_duration(1.0, config.convergence))
    h = horizon / (n_steps * tau_1)  # one step in sigma = t / tau, the same for every duration
    states = phase_on_grid(system, n_steps, h, 1.0)
    rates = system.rates(states, 1.0)
    s, ds = system.phase(states), system.phase(rates)
    gate, dgate = system.gate(states), system.gate(rates)
    basis, dbasis = _normalised_basis(s, centres, widths)
    a, b = transformation_matrices(config.alpha_z, config.beta_z, 1.0)
    phi, gamma = hermite_step_matrices(a, b, h)
    transport = None
    if form.transport:
        transport = np.array(
            transport_weights(
                system, config.alpha_z, config.beta_z, config.convergence, centres, widths
            )
        )
    grid = DMPGrid(
        formulation=form.name, n_steps=int(n_steps), horizon=horizon, alpha_z=config.alpha_z,
        beta_z=config.beta_z, tau_per_duration=tau_1, velocity_form=form.velocity_form,
        amplitude_scaled=form.amplitude_scaled,
        spring=float(form.spring_coefficient(config.alpha_z * config.beta_z)),
        centres=centres, widths=widths, transport=transport,
        fraction=np.arange(n_steps + 1) * (horizon / n_steps), s=s, ds=ds, gate=gate,
        dgate=dgate, basis=basis, dbasis=dbasis, phi=phi, gamma=gamma,
        operator=np.zeros((0, 2, 0)),
    )
    object.__setattr__(grid, "operator", _operator(grid))
    return grid


def _operator(grid: DMPGrid) -> np.ndarray:
    """``(y, z)`` responses (T + 1, 2, K + 4): kernels, ``y0``, ``z0``, ``g``, spring offset."""
    k = grid.n_basis
    n = grid.s.size
    u = np.zeros((n, k + 4))
    du = np.zeros((n, k + 4))
    u[:, :k] = grid.gate[:, None] * grid.basis
    du[:, :k] = grid.dgate[:, None] * grid.basis + (grid.gate * grid.ds)[:, None] * grid.dbasis
    u[:, k + 3], du[:, k + 3] = grid.s, grid.ds
    goal = np.zeros(k + 4)
    goal[k + 2] = 1.0
    y0 = np.zeros(k + 4)
    y0[k] = 1.0
    z0 = np.zeros(k + 4)
    z0[k + 1] = 1.0
    y, z = _integrate(grid, u, du, jnp.asarray(goal), jnp.asarray(y0), jnp.asarray(z0))
    return np.stack([np.asarray(y), np.asarray(z)], axis=1)


def _integrate(grid: DMPGrid, u, du, goal, y0, z0):
    """Run the exact recursion over the grid; ``u``, ``du`` (T + 1, ...), the rest (...).

    Returns ``y`` and ``z`` (T + 1, ...).
    """
    channel = U_Y if grid.velocity_form else U_Z
    dtype = jnp.result_type(u)
    g = np.asarray(grid.gamma)
    c = 4 * channel
    # The goal's (constant) drive, and the forcing input's Hermite weights of each row.
    goal_drive = [
        jnp.asarray(g[r, 4 * GOAL] + g[r, 4 * GOAL + 2], dtype) * jnp.asarray(goal, dtype)
        for r in (0, 1)
    ]
    (g00, g01, g02, g03), (g10, g11, g12, g13) = (
        [jnp.asarray(g[r, c + i], dtype) for i in range(4)] for r in (0, 1)
    )
    (p00, p01), (p10, p11) = jnp.asarray(grid.phi, dtype)

    def step(carry, inputs):
        # The drive is formed inside the step, from the input at both ends of it: no (T, ...)
        # arrays of drives are materialised.
        y, z, u0, du0 = carry
        u1, du1 = inputs
        y_new = p00 * y + p01 * z + g00 * u0 + g01 * du0 + g02 * u1 + g03 * du1 + goal_drive[0]
        z_new = p10 * y + p11 * z + g10 * u0 + g11 * du0 + g12 * u1 + g13 * du1 + goal_drive[1]
        return (y_new, z_new, u1, du1), (y_new, z_new)

    u, du = jnp.asarray(u, dtype), jnp.asarray(du, dtype)
    shape = jnp.broadcast_shapes(jnp.shape(y0), jnp.shape(z0), jnp.shape(u)[1:])
    start = (
        jnp.broadcast_to(jnp.asarray(y0, dtype), shape),
        jnp.broadcast_to(jnp.asarray(z0, dtype), shape),
    )
    _, (ys, zs) = jax.lax.scan(step, (*start, u[0], du[0]), (u[1:], du[1:]))
    return jnp.concatenate([start[0][None], ys]), jnp.concatenate([start[1][None], zs])


def _is_traced(x) -> bool:
    return isinstance(x, jax.core.Tracer)


def _concrete_check(value, name: str, positive: bool = False) -> None:
    """Refuse non-finite (or non-positive) values, where they are known (not while tracing)."""
    if value is None or _is_traced(value):
        return
    array = np.asarray(value)
    if not np.all(np.isfinite(array)) or (positive and not np.all(array > 0)):
        raise ValueError(f"{name} must be {'positive and ' if positive else ''}finite")


def _batch(grid_k: int | None, weights, goals, starts, durations, start_velocities):
    """Check the shapes (and, outside tracing, the values); return them as JAX arrays."""
    _concrete_check(weights, "weights")
    _concrete_check(goals, "goals")
    _concrete_check(starts, "starts")
    _concrete_check(start_velocities, "start_velocities")
    _concrete_check(durations, "durations", positive=True)
    weights = jnp.asarray(weights)
    if weights.ndim != 3:
        raise ValueError(f"weights must have shape (N, D, K), got {weights.shape}")
    if not jnp.issubdtype(weights.dtype, jnp.floating):
        weights = weights.astype(float)
    n, d, k = weights.shape
    if grid_k is not None and k != grid_k:
        raise ValueError(f"weights must have {grid_k} columns (the grid's kernels), got {k}")
    dtype = weights.dtype
    out = [weights]
    for name, value in (("goals", goals), ("starts", starts), ("start_velocities",
                                                                start_velocities)):
        if value is None:
            out.append(None if name == "goals" else jnp.zeros((n, d), dtype))
            continue
        value = jnp.asarray(value, dtype)
        if value.shape != (n, d):
            raise ValueError(f"{name} must have shape {(n, d)} (N, D), got {value.shape}")
        out.append(value)
    durations = jnp.asarray(durations, dtype)
    if durations.shape != (n,):
        raise ValueError(f"durations must have shape ({n},) (N,), got {durations.shape}")
    return out[0], out[1], out[2], durations, out[3]


def _forcing(grid: DMPGrid, weights, goals, starts):
    """Return the forcing input and its sigma-rate (T + 1, N, D), the weights with transport."""
    dtype = weights.dtype
    span = goals - starts
    if grid.transport is not None:
        weights = weights + (span / grid.stiffness)[..., None] * jnp.asarray(grid.transport, dtype)
    amplitude = span if grid.amplitude_scaled else grid.stiffness
    # One product of the stacked basis (2 (T + 1), K) with the weights (K, N D).
    n, d, k = weights.shape
    stacked = jnp.asarray(np.concatenate([grid.basis, grid.dbasis]), dtype)
    both = (stacked @ weights.reshape(n * d, k).T).reshape(2, -1, n, d)
    shape, dshape = both[0], both[1]
    s, ds, gate, dgate = (jnp.asarray(v, dtype)[:, None, None]
                          for v in (grid.s, grid.ds, grid.gate, grid.dgate))
    u = gate * amplitude * shape + grid.spring * s * span
    du = amplitude * (dgate * shape + gate * ds * dshape) + grid.spring * ds * span
    return u, du, weights


def _outputs(grid: DMPGrid, y, z, u, du, goals, durations):
    """Velocities and accelerations from ``(y, z)`` and the forcing, (T + 1, N, D)."""
    tau = (grid.tau_per_duration * durations)[None, :, None]
    u_y = u if grid.velocity_form else 0.0
    du_y = du if grid.velocity_form else 0.0
    u_z = 0.0 if grid.velocity_form else u
    dz = grid.alpha_z * (grid.beta_z * (goals - y) - z) + u_z
    return (z + u_y) / tau, (dz + du_y) / tau**2


def _result(grid: DMPGrid, durations, y, yd, ydd) -> Rollout:
    t = durations[:, None] * jnp.asarray(grid.fraction, durations.dtype)
    return Rollout(t, *(jnp.moveaxis(a, 0, 1) for a in (y, yd, ydd)))


def dmp_rollout(
    grid: DMPGrid, weights, goals, starts, durations, start_velocities=None
) -> Rollout:
    r"""Roll N DMPs out by the exact recursion, as :meth:`DiscreteDMP.rollout` does.

    .. math::

        [y, z]_{k+1} = \Phi [y, z]_k + \Gamma q_k, \qquad
        z_0 = \tau \dot y_0 - u_y(0),

    with ``q_k`` the forcing input's and the goal's values and rates at both ends of step k.

    Parameters
    ----------
    grid : DMPGrid
        From :func:`dmp_grid`.
    weights : array (N, D, K)
        Kernel weights of each parameter set (a fitted model's ``weights_`` for one).
    goals, starts : arrays (N, D)
    durations : array (N,)
        Movement times ``T``; the samples are at ``grid.fraction * T``.
    start_velocities : array (N, D), optional
        Initial velocities (default zero).

    Returns
    -------
    Rollout
        ``t`` (N, T + 1) and ``y``, ``yd``, ``ydd`` (N, T + 1, D).

    Examples
    --------
    ``jax.jit(functools.partial(dmp_rollout, grid))`` compiles it for the grid; ``jax.grad``
    of a scalar function of its output differentiates it in every parameter.
    """
    weights, goals, starts, durations, velocities = _batch(
        grid.n_basis, weights, goals, starts, durations, start_velocities
    )
    if goals is None:
        raise ValueError("goals must be given, shape (N, D)")
    u, du, _ = _forcing(grid, weights, goals, starts)
    tau = (grid.tau_per_duration * durations)[:, None]
    z0 = tau * velocities - (u[0] if grid.velocity_form else 0.0)
    y, z = _integrate(grid, u, du, goals, starts, z0)
    yd, ydd = _outputs(grid, y, z, u, du, goals, durations)
    return _result(grid, durations, y, yd, ydd)


def prodmp_rollout(
    grid: DMPGrid, weights, goals, starts, durations, start_velocities=None
) -> Rollout:
    r"""Roll N DMPs out in closed form, as linear functions of weights and boundary conditions.

    .. math::

        \begin{pmatrix} y_k \\ z_k \end{pmatrix} = A\, H_k w + a_k y_0 + b_k z_0 + c_k g
        + e_k\, c\, (g - y_0),

    the ProDMP of Li et al. (2023) on the grid's operator (``grid.operator``): the same
    trajectories as :func:`dmp_rollout` (to rounding), by matrix products instead of a
    recursion. Arguments and result as for :func:`dmp_rollout`.
    """
    weights, goals, starts, durations, velocities = _batch(
        grid.n_basis, weights, goals, starts, durations, start_velocities
    )
    if goals is None:
        raise ValueError("goals must be given, shape (N, D)")
    dtype = weights.dtype
    u, du, effective = _forcing(grid, weights, goals, starts)
    span = goals - starts
    amplitude = span if grid.amplitude_scaled else grid.stiffness
    tau = (grid.tau_per_duration * durations)[:, None]
    z0 = tau * velocities - (u[0] if grid.velocity_form else 0.0)
    k = grid.n_basis
    op = jnp.asarray(grid.operator, dtype)

    def column(j):
        return jnp.moveaxis(op[:, :, j], 1, 0)[:, :, None, None]  # (2, T + 1, 1, 1)

    state = (
        jnp.einsum("tpk,ndk->ptnd", op[:, :, :k], effective) * amplitude
        + column(k) * starts
        + column(k + 1) * z0
        + column(k + 2) * goals
        + column(k + 3) * (grid.spring * span)
    )
    y, z = state[0], state[1]
    yd, ydd = _outputs(grid, y, z, u, du, goals, durations)
    return _result(grid, durations, y, yd, ydd)


@dataclass(frozen=True, eq=False)
class ProMPGrid:
    """The normalised Gaussian basis of a ProMP and its phase derivatives; :func:`promp_grid`.

    Attributes
    ----------
    fraction : array (T + 1,)
        The phase ``z = t / T`` at the samples.
    centres, widths : arrays (K,)
    basis, dbasis, ddbasis : arrays (T + 1, K)
        ``Phi(z)``, ``dPhi/dz``, ``d2Phi/dz2``.
    """

    fraction: np.ndarray
    centres: np.ndarray
    widths: np.ndarray
    basis: np.ndarray
    dbasis: np.ndarray
    ddbasis: np.ndarray

    @property
    def n_basis(self) -> int:
        """Number of kernels ``K``."""
        return int(self.centres.size)


def promp_grid(
    n_basis: int = 20,
    *,
    n_steps: int = 1000,
    centres=None,
    widths=None,
    width_scale: float = 0.55,
) -> ProMPGrid:
    r"""Return the normalised Gaussian basis of a ProMP on the phase ``z = t / T`` in [0, 1].

    .. math::

        \Phi_i(z) = \frac{\psi_i(z)}{\sum_j \psi_j(z)}, \qquad
        \psi_i(z) = \exp(-h_i (z - c_i)^2),

    with :func:`dmpkit.numerics.basis.gaussian_activations`, and its derivatives
    :math:`\Phi_i' = \Phi_i (g_i - m)`, :math:`g_i = -2 h_i (z - c_i)`, :math:`m = \sum_j \Phi_j
    g_j`, :math:`\Phi_i'' = \Phi_i' (g_i - m) + \Phi_i (-2 h_i - m')`.

    Parameters
    ----------
    n_basis : int
        Kernels (ignored when ``centres`` is given).
    n_steps : int
        Steps of the grid.
    centres, widths : arrays (K,), optional
        The kernels (default: ``n_basis`` centres equally spaced on [0, 1], each width
        ``h_i = 1 / (2 (width_scale * spacing)^2)``, the rule of
        :func:`~dmpkit.numerics.basis.centres_in_time`).
    width_scale : float
        Kernel standard deviation as a fraction of the spacing.
    """
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)):
        raise TypeError(f"n_steps must be an int, got {type(n_steps).__name__}")
    if not 1 <= n_steps < MAX_SAMPLES:
        raise ValueError(f"n_steps must be in [1, {MAX_SAMPLES}), got {n_steps}")
    if centres is None:
        if isinstance(n_basis, bool) or not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
            raise ValueError(f"n_basis must be an int >= 2, got {n_basis!r}")
        centres = np.linspace(0.0, 1.0, n_basis)
        spacing = 1.0 / (n_basis - 1)
        width_scale = positive_float(width_scale, "width_scale")
        widths = np.full(n_basis, 1.0 / (2.0 * (width_scale * spacing) ** 2))
    else:
        centres = np.asarray(centres, float)
        widths = np.asarray(widths, float) if widths is not None else None
        if centres.ndim != 1 or widths is None or widths.shape != centres.shape:
            raise ValueError("centres and widths must be given together, arrays of one shape (K,)")
        finite = np.all(np.isfinite(centres)) and np.all(np.isfinite(widths))
        if not (finite and np.all(widths > 0)):
            raise ValueError("centres must be finite and widths positive")
    z = np.arange(n_steps + 1) / n_steps
    psi = gaussian_activations(z, centres, widths)
    basis = psi / psi.sum(axis=1, keepdims=True)
    slope = -2.0 * widths[None, :] * (z[:, None] - centres[None, :])
    mean = np.sum(basis * slope, axis=1, keepdims=True)
    dbasis = basis * (slope - mean)
    dmean = np.sum(dbasis * slope, axis=1, keepdims=True) - 2.0 * (basis @ widths)[:, None]
    ddbasis = dbasis * (slope - mean) + basis * (-2.0 * widths[None, :] - dmean)
    return ProMPGrid(z, centres, widths, basis, dbasis, ddbasis)


def promp_rollout(grid: ProMPGrid, weights, durations) -> Rollout:
    r"""ProMP trajectories of N weight sets: :math:`y = \Phi w`, :math:`\dot y = \Phi' w / T`.

    .. math::

        y(z) = \Phi(z) w, \qquad \dot y = \Phi'(z) w / T, \qquad \ddot y = \Phi''(z) w / T^2

    Parameters
    ----------
    grid : ProMPGrid
        From :func:`promp_grid`.
    weights : array (N, D, K)
    durations : array (N,)

    Returns
    -------
    Rollout
    """
    weights, _, _, durations, _ = _batch(grid.n_basis, weights, None, None, durations, None)
    dtype = weights.dtype
    t_scale = durations[:, None, None]
    y = jnp.einsum("tk,ndk->ntd", jnp.asarray(grid.basis, dtype), weights)
    yd = jnp.einsum("tk,ndk->ntd", jnp.asarray(grid.dbasis, dtype), weights) / t_scale
    ydd = jnp.einsum("tk,ndk->ntd", jnp.asarray(grid.ddbasis, dtype), weights) / t_scale**2
    t = durations[:, None] * jnp.asarray(grid.fraction, dtype)
    return Rollout(t, y, yd, ydd)
