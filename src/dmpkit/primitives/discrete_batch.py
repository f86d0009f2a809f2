r"""Many rollouts of one discrete DMP at once: the replay as one product with its weights.

For a fixed duration and time grid the transformation system of Ijspeert et al. (2013) [1]_ is
linear, and its forcing input ``gate A Phi(s; w) + O(s) (g - y0)`` is linear in the weights: the
replay of DOF ``j`` of member ``n`` is, by superposition,

.. math::

    x_{nj}(t) = \sum_i A_{nj} w_{nji}\, R_i(t) + y_{0,nj}\, R_y(t)
        + \tau \dot y_{0,nj}\, R_z(t) + g_{nj}\, R_g(t) + (g_{nj} - y_{0,nj})\, R_O(t),

with ``x`` any of the position, velocity and acceleration, ``R_i`` the response to the gated
basis function ``gate(t) B_i(s(t))`` alone and ``R_y, R_z, R_g, R_O`` the responses to a unit
start, a unit start velocity (times ``tau``), a unit goal and the formulation's unit offset (with
the minimum-jerk transport term). The ``K + 4`` responses depend on the model's grid alone; a
batch of ``N`` weight sets, starts and goals is then one product of the shared response matrix
(``T x (K + 4)``, for positions, velocities and accelerations) with the ``N D`` coefficient
vectors. A batch of durations is not: each duration has its own grid of phases and its own
responses.

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

import numpy as np

from dmpkit._validation import (
    movement_grid,
    step_ratio,
)
from dmpkit.data.trajectory import Trajectory, TrajectoryBatch
from dmpkit.numerics.basis import normalized_design
from dmpkit.numerics.linear import kernel_slope_mean, propagate
from dmpkit.numerics.phase import phase_on_grid
from dmpkit.numerics.transformation import (
    GOAL,
    U_Y,
    U_Z,
    input_contribution,
    outputs,
    step_matrices,
)
from dmpkit.primitives.discrete_plan import _Plan
from dmpkit.primitives.discrete_replay import _gated_inputs, _ResponseCache

_ROLLOUT_RESPONSES = _ResponseCache(4)


def rollout_responses(plan: _Plan, tau: float, dt: float, n_steps: int) -> np.ndarray:
    r"""Return the responses (3, T, K + 4) of the rollout on the grid ``k dt``, ``k = 0..n_steps``.

    Rows: positions, velocities and accelerations. Columns: each gated kernel's response with a
    unit amplitude, then the responses to a unit start, a unit ``tau * start_velocity``, a unit
    goal and the unit offset (module docstring). One pass of the exact step of
    :meth:`DiscreteDMP.rollout <dmpkit.primitives.discrete.DiscreteDMP.rollout>` over every
    column together; the result is read-only and kept for the last few grids.

    .. math::

        x_{k+1} = \Phi x_k + \Gamma q_k, \qquad \dot y = (z + u_y) / \tau, \qquad
        \ddot y = (\alpha_z (\beta_z (g - y) - z) + u_z + \tau \dot u_y) / \tau^2
    """
    centres, widths, transport = plan.centres, plan.widths, plan.transport
    key = (
        plan.form, plan.system, float(plan.alpha_z), float(plan.beta_z), float(tau), float(dt),
        int(n_steps), centres.tobytes(), widths.tobytes(),
        None if transport is None else transport.tobytes(),
    )
    kept = _ROLLOUT_RESPONSES.get(key)
    if kept is not None:
        return kept
    system, n_basis = plan.system, centres.size
    states = phase_on_grid(system, n_steps, dt, tau)
    rates = system.rates(states, tau)
    s, ds, gate, dgate = (
        np.ascontiguousarray(v)
        for v in (system.phase(states), system.phase(rates), system.gate(states),
                  system.gate(rates))
    )
    basis = normalized_design(s, centres, widths)
    mean = kernel_slope_mean(s, basis, centres, widths)
    inputs = np.zeros((s.size, 2, n_basis + 4))
    inputs[:, :, :n_basis] = _gated_inputs(s, ds, gate, dgate, basis, centres, widths, mean)
    # The unit offset: c s, plus the gated transport gate sum_i v_i B_i of minjerk.
    inputs[:, 0, -1], inputs[:, 1, -1] = plan.spring * s, plan.spring * ds
    if transport is not None:
        average = basis @ transport
        slope = kernel_slope_mean(s, basis, centres, widths * transport) - mean * average
        inputs[:, 0, -1] += gate * average
        inputs[:, 1, -1] += dgate * average + gate * ds * slope
    u, du = inputs[:, 0], inputs[:, 1]
    goal = np.zeros(n_basis + 4)
    goal[-2] = 1.0
    vel = plan.form.velocity_form
    phi, gamma = step_matrices(plan.alpha_z, plan.beta_z, tau, dt)
    g_row = np.broadcast_to(goal, (n_steps, goal.size))
    drive = input_contribution(
        gamma,
        [(U_Y if vel else U_Z, (u[:-1], du[:-1], u[1:], du[1:])),
         (GOAL, (g_row, None, g_row, None))],
    )
    state = np.zeros((2, n_basis + 4))
    state[0, -4] = state[1, -3] = 1.0
    if vel:
        state[1] -= u[0]
    yz = propagate(phi, state, drive)
    zero = np.zeros_like(u)
    yd, ydd = outputs(
        yz[:, 0], yz[:, 1], u if vel else zero, du if vel else zero, zero if vel else u, goal,
        plan.alpha_z, plan.beta_z, tau,
    )
    kept = np.stack([yz[:, 0], yd, ydd])
    _ROLLOUT_RESPONSES.put(key, kept)
    return kept


def _batched(value, name: str, n_dof: int, extra_dims: int) -> np.ndarray:
    """Return ``value`` as a float array of ``extra_dims`` trailing shape, a batch or not."""
    raw = np.asarray(value)
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be an array of real numbers, got dtype {raw.dtype}")
    arr = raw.astype(float, copy=False)
    if arr.ndim not in (extra_dims, extra_dims + 1) or arr.shape[arr.ndim - extra_dims] != n_dof:
        shape = "(D, K)" if extra_dims == 2 else "(D,)"
        raise ValueError(
            f"{name} must have shape {shape} or (N, {shape[1:]}, D = {n_dof}; got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def batch_rollout(
    dmp, weights=None, start=None, start_velocity=None, goal=None, duration=None,
    dt: float = 0.001, t_end: float | None = None,
) -> Trajectory | TrajectoryBatch:
    """Return the rollouts of ``dmp`` with weights (N, D, K), starts, goals (N, D), batched or not.

    Arguments as for :meth:`DiscreteDMP.rollout <dmpkit.primitives.discrete.DiscreteDMP.rollout>`;
    any of ``weights``, ``start``, ``start_velocity`` and ``goal`` may carry a leading batch axis
    of one length ``N``, the others are shared. Returns a :class:`TrajectoryBatch` when one does,
    else the :class:`Trajectory` of the model with these weights. The affine form serves the
    unlimited case: limits (:mod:`dmpkit.primitives.limits`) and phase stopping act in the
    stepped runner.
    """
    from dmpkit.primitives.discrete_runner import resolve_movement

    dmp.check_fitted()
    plan = dmp._plan()
    n_dof, n_basis = plan.weights.shape
    if duration is not None and np.ndim(duration) != 0:
        raise ValueError(
            "duration must be one number in a batched rollout: each duration has its own grid "
            "of phases and its own responses, so a batch of durations is no single product; "
            "call rollout once per duration"
        )
    default_start, default_velocity, default_goal, duration = resolve_movement(
        dmp, None, None, None, duration
    )
    given = {
        "weights": (plan.weights if weights is None else
                    _batched(weights, "weights", n_dof, 2)),
        "start": default_start if start is None else _batched(start, "start", n_dof, 1),
        "goal": default_goal if goal is None else _batched(goal, "goal", n_dof, 1),
        "start_velocity": (default_velocity if start_velocity is None else
                           _batched(start_velocity, "start_velocity", n_dof, 1)),
    }
    if given["weights"].shape[-1] != n_basis:
        raise ValueError(
            f"weights must have {n_basis} columns (one per kernel), got {given['weights'].shape}"
        )
    sizes = {
        name: value.shape[0] for name, value in given.items()
        if value.ndim == (3 if name == "weights" else 2)
    }
    if len(set(sizes.values())) > 1:
        raise ValueError(f"the batched arguments must share their first length, got {sizes}")
    batched = bool(sizes)
    n = next(iter(sizes.values())) if batched else 1
    if n < 1:
        raise ValueError("a batch must hold at least one member, got 0")
    w = np.broadcast_to(given["weights"], (n, n_dof, n_basis))
    y0, v0, g = (np.broadcast_to(given[k], (n, n_dof)) for k in ("start", "start_velocity", "goal"))
    if start_velocity is None and plan.form.amplitude_scaled:
        # Each member's default start velocity scaled with its amplitude (resolve_movement).
        from dmpkit.primitives.discrete_runner import amplitude_ratio

        v0 = v0 * amplitude_ratio(
            dmp.goal_ - dmp.start_, g - y0, np.abs(dmp.start_) + np.abs(dmp.goal_)
        )
    dt, t_end, snapped, n_steps = movement_grid(
        duration, dt, t_end, n * n_dof, 3, "a batch of rollouts"
    )
    tau = plan.tau_for(duration)
    step_ratio(dt, tau)
    responses = rollout_responses(plan, tau, dt, n_steps)
    # The coefficients of every response per member and DOF: A w, y0, tau yd0, g, g - y0.
    coef = np.empty((n, n_dof, n_basis + 4))
    with np.errstate(over="ignore", invalid="ignore"):
        out = _product(plan, responses, coef, w, y0, v0, g, tau)
    _check_finite(out, coef, responses)
    t = np.arange(n_steps + 1) * dt
    if snapped:
        t[-1] = t_end
    result = TrajectoryBatch._from_checked(t, out[0], out[1], out[2])
    return result if batched else result[0]


def _product(plan, responses, coef, w, y0, v0, g, tau) -> np.ndarray:
    """Fill the coefficients (N, D, K + 4) and return the responses' product with them."""
    n, n_dof, width = coef.shape
    n_basis = width - 4
    np.multiply(plan.form.amplitude(g, y0, plan.stiffness)[..., None], w, out=coef[..., :n_basis])
    coef[..., n_basis], coef[..., n_basis + 1] = y0, tau * v0
    coef[..., n_basis + 2], coef[..., n_basis + 3] = g, g - y0
    # One product (3T, K + 4) x (K + 4, N D); the members' arrays are views (N, T, D) of it
    # (a stack of N small products, or a copy into (N, T, D) order, takes twice as long).
    return (responses.reshape(-1, width) @ coef.reshape(-1, width).T).reshape(
        3, responses.shape[1], n, n_dof
    ).transpose(0, 2, 1, 3)


def _check_finite(out: np.ndarray, coef: np.ndarray, responses: np.ndarray) -> None:
    """Refuse a batch whose values overflow (cheap bound first, the arrays only if it fails)."""
    bound = float(np.abs(coef).max()) * float(np.abs(responses).sum(axis=-1).max())
    if bound < 1e300 or np.all(np.isfinite(out)):
        return
    members = np.flatnonzero(~np.all(np.isfinite(out), axis=(0, 2, 3)))
    raise ValueError(
        f"the rollouts of batch members {members[:5].tolist()} overflow: their weights, starts "
        "or goals are too large"
    )
