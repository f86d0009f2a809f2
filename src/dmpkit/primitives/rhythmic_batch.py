r"""Many rollouts of one rhythmic DMP at once: the replay as one product with its weights.

For a fixed period, phase and time grid the transformation system of the rhythmic DMP of
Ijspeert et al. (2013) [1]_ is linear and its forcing input ``r Phi(m phi + delta; w)`` is linear
in the weights, so the replay of DOF ``j`` of member ``n`` is

.. math::

    x_{nj}(t) = \sum_i r_{nj} w_{nji}\, R_i(t) + g_{nj}\, R_g(t) + y_{0,nj}\, R_y(t)
        + \tau \dot y_{0,nj}\, R_z(t),

``R_i`` the response to the normalised kernel ``B_i(m_j phi + delta_j)`` alone (shared by the DOF
of one frequency ratio and phase offset), ``R_g, R_y, R_z`` those to a unit baseline, start and
start velocity (times ``tau``). The default start, the limit cycle's state at the initial phase,
is itself linear in the weights and the baseline, ``x_0 = (I - \Phi^M)^{-1} c``, ``c`` the state
after one period from rest: its map is computed once per kernel too. A batch of periods is not
one product (each period has its own grid).

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

import numpy as np

from dmpkit._validation import grid_steps, positive_float, step_ratio
from dmpkit.data.trajectory import Trajectory, TrajectoryBatch
from dmpkit.numerics.linear import propagate
from dmpkit.numerics.periodic import TWO_PI, dof_groups, periodic_shape
from dmpkit.numerics.transformation import GOAL, U_Z, input_contribution, outputs, step_matrices
from dmpkit.primitives.discrete_batch import _batched, _check_finite
from dmpkit.primitives.rhythmic_runner import resolve_modulation, wrapped_phase


def _unit_run(centres, widths, ratio, offset, phases, tau, dt, alpha_z, beta_z, state):
    """Return the states (T, 2, K + 3) and forcing (T, K + 3) of the unit columns on a grid.

    Columns: each kernel (unit amplitude), a unit baseline, a unit start, a unit ``tau yd0``.
    """
    n_basis = centres.size
    basis, dbasis = periodic_shape(ratio * phases + offset, centres, widths, np.eye(n_basis))
    f = np.zeros((phases.size, n_basis + 3))
    df = np.zeros_like(f)
    f[:, :n_basis], df[:, :n_basis] = basis, ratio * dbasis / tau
    goal = np.zeros(n_basis + 3)
    goal[n_basis] = 1.0
    g_row = np.broadcast_to(goal, (phases.size - 1, goal.size))
    phi, gamma = step_matrices(alpha_z, beta_z, tau, dt)
    drive = input_contribution(
        gamma, ((U_Z, (f[:-1], df[:-1], f[1:], df[1:])), (GOAL, (g_row, None, g_row, None)))
    )
    return propagate(phi, state, drive), f, goal, phi


def _cycle_samples(tau: float, dt: float) -> int:
    """Return the steps of the limit-cycle map, as the rollout's initial state takes them."""
    per = TWO_PI * tau / dt
    if 4 <= round(per) <= 2**17 and abs(per - round(per)) < 1e-9 * per:
        return round(per)
    return 512


def batch_rollout(
    dmp, weights=None, amplitude=None, baseline=None, start=None, start_velocity=None, *,
    t_end=None, dt=0.001, period=None, frequency=None, phase=0.0, phase_offsets=None,
) -> Trajectory | TrajectoryBatch:
    """Return the rollouts of ``dmp`` with weights (N, D, K), amplitudes, baselines (N, D).

    Arguments as for :meth:`RhythmicDMP.rollout
    <dmpkit.primitives.rhythmic_dmp.RhythmicDMP.rollout>`; any of ``weights``, ``amplitude``,
    ``baseline``, ``start`` and ``start_velocity`` may carry a leading batch axis of one length
    ``N``. Returns a :class:`TrajectoryBatch` when one does, else a :class:`Trajectory`.
    """
    dmp.check_fitted()
    for name, value in (("period", period), ("frequency", frequency)):
        if value is not None and np.ndim(value) != 0:
            raise ValueError(
                f"{name} must be one number in a batched rollout: each period has its own grid "
                "and its own responses; call rollout once per period"
            )
    tau, r_default, g_default, offsets = resolve_modulation(
        dmp, period, frequency, None, None, phase_offsets
    )
    n_dof, n_basis = dmp.weights_.shape
    given = {
        "weights": dmp.weights_ if weights is None else _batched(weights, "weights", n_dof, 2),
        "amplitude": r_default if amplitude is None else _batched(
            np.full(n_dof, amplitude) if np.ndim(amplitude) == 0 else amplitude, "amplitude",
            n_dof, 1,
        ),
        "baseline": g_default if baseline is None else _batched(baseline, "baseline", n_dof, 1),
    }
    for name, value in (("start", start), ("start_velocity", start_velocity)):
        if value is not None:
            given[name] = _batched(value, name, n_dof, 1)
    if given["weights"].shape[-1] != n_basis:
        raise ValueError(f"weights must have {n_basis} columns, got {given['weights'].shape}")
    if np.any(given["amplitude"] <= 0):
        raise ValueError("amplitude must be positive")
    sizes = {
        k: v.shape[0] for k, v in given.items() if v.ndim == (3 if k == "weights" else 2)
    }
    if len(set(sizes.values())) > 1:
        raise ValueError(f"the batched arguments must share their first length, got {sizes}")
    n = next(iter(sizes.values())) if sizes else 1
    dt = positive_float(dt, "dt")
    from dmpkit.primitives.rhythmic_dmp import _check_resolution

    _check_resolution(TWO_PI * tau, dmp.frequency_ratios_, dt, "the rollout")
    step_ratio(dt, tau)
    t_end = TWO_PI * tau if t_end is None else positive_float(t_end, "t_end")
    n_steps = grid_steps(t_end, dt, n * n_dof, 3, "a batch of rollouts")
    phase = wrapped_phase(phase)
    alpha_z, beta_z = dmp._gains()
    a = given["amplitude"].reshape(-1, n_dof)[..., None] * given["weights"].reshape(
        -1, n_dof, n_basis
    )
    a = np.broadcast_to(a, (n, n_dof, n_basis))
    g = np.broadcast_to(given["baseline"], (n, n_dof))
    grid = phase + np.arange(n_steps + 1) * (dt / tau)
    samples = _cycle_samples(tau, dt)
    cycle = phase + np.arange(samples + 1) * (TWO_PI / samples)
    out = np.empty((3, n_steps + 1, n, n_dof))
    width = n_basis + 3
    for ratio, offset, cols in dof_groups(dmp.frequency_ratios_, offsets):
        coef = np.zeros((n, cols.size, width))
        coef[..., :n_basis], coef[..., n_basis] = a[:, cols], g[:, cols]
        if "start" not in given or "start_velocity" not in given:
            # The limit cycle's state at the phase: (I - Phi^M)^{-1} (one period from rest).
            run, _, _, phi_m = _unit_run(
                dmp.centres_, dmp.widths_, ratio, offset, cycle, tau, TWO_PI * tau / samples,
                alpha_z, beta_z, np.zeros((2, width)),
            )
            power = np.linalg.matrix_power(phi_m, samples)
            cycle_map = np.linalg.solve(np.eye(2) - power, run[-1])[:, : n_basis + 1]
            held = coef[..., : n_basis + 1] @ cycle_map.T  # (n, cols, 2): y0, tau yd0
        for k, name in ((0, "start"), (1, "start_velocity")):
            if name in given:
                value = np.broadcast_to(given[name], (n, n_dof))[:, cols]
                coef[..., n_basis + 1 + k] = value * (tau if k else 1.0)
            else:
                coef[..., n_basis + 1 + k] = held[..., k]
        state = np.zeros((2, width))
        state[0, n_basis + 1] = state[1, n_basis + 2] = 1.0
        run, f, goal, _ = _unit_run(
            dmp.centres_, dmp.widths_, ratio, offset, grid, tau, dt, alpha_z, beta_z, state
        )
        zero = np.zeros_like(f)
        yd, ydd = outputs(run[:, 0], run[:, 1], zero, zero, f, goal, alpha_z, beta_z, tau)
        responses = np.stack([run[:, 0], yd, ydd])
        with np.errstate(over="ignore", invalid="ignore"):
            product = responses.reshape(-1, width) @ coef.reshape(-1, width).T
        out[..., cols] = product.reshape(3, n_steps + 1, n, cols.size)
        _check_finite(out[..., cols].transpose(0, 2, 1, 3), coef, responses)
    view = out.transpose(0, 2, 1, 3)
    result = TrajectoryBatch._from_checked(np.arange(n_steps + 1) * dt, *view)
    return result if sizes else result[0]
