r"""The ProMP's stochastic feedback controller for a double integrator.

A ProMP gives the joint Gaussian of the state :math:`x_t = (y_t, \dot y_t)` at consecutive
times, :math:`x_t = \Psi_t w`. Paraschos et al. (2013) [1]_ derive a time-varying linear
controller with Gaussian noise, :math:`u_t = K_t x_t + k_t + \epsilon_t`, under which a known
linear system reproduces that distribution. Here the system is the double integrator of the
positions, driven by an acceleration held over each step ``dt`` (exact discretisation),

.. math::

    x_{t+\Delta} = F x_t + G u_t, \qquad
    F = \begin{pmatrix} I & \Delta I \\ 0 & I \end{pmatrix}, \quad
    G = \begin{pmatrix} \tfrac12 \Delta^2 I \\ \Delta I \end{pmatrix},

and the controller matches the ProMP's regression of :math:`x_{t+\Delta}` on :math:`x_t`,

.. math::

    C_t = \Psi_t \Sigma_w \Psi_{t+\Delta}^T, \quad \Sigma_t = \Psi_t \Sigma_w \Psi_t^T, \quad
    K_t = G^+ (C_t^T \Sigma_t^{-1} - F), \quad
    k_t = G^+ (\mu_{t+\Delta} - C_t^T \Sigma_t^{-1} \mu_t), \quad
    \Sigma_{u,t} = G^+ (\Sigma_{t+\Delta} - C_t^T \Sigma_t^{-1} C_t) G^{+T},

the discrete-time form of the paper's equations 11-13 (``G^+`` the pseudo-inverse).

References
----------
.. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
   primitives. Advances in Neural Information Processing Systems 26 (NIPS 2013), 2616-2624.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from dmpkit._validation import as_float_array


def double_integrator(n_dof: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Return ``F`` (2D, 2D) and ``G`` (2D, D) of the double integrator with a held acceleration."""
    eye, zero = np.eye(n_dof), np.zeros((n_dof, n_dof))
    return np.block([[eye, dt * eye], [zero, eye]]), np.vstack([0.5 * dt * dt * eye, dt * eye])


def feedback_gains(operators: np.ndarray, mean: np.ndarray, covariance: np.ndarray, dt: float):
    """Return the gains ``K`` (T-1, D, 2D), offsets ``k`` (T-1, D) and noise ``Sigma_u``.

    ``operators`` (T, 2D, P) map the weights to the state (positions, then velocities) at the
    ``T`` times ``dt`` apart; ``mean`` and ``covariance`` are the weights' distribution.
    """
    n_states = operators.shape[1]
    f, g = double_integrator(n_states // 2, dt)
    pinv = np.linalg.pinv(g)
    gains, offsets, noises = [], [], []
    for now, nxt in itertools.pairwise(operators):
        sigma = now @ covariance @ now.T
        cross = now @ covariance @ nxt.T
        regression = np.linalg.solve(sigma, cross).T
        gains.append(pinv @ (regression - f))
        offsets.append(pinv @ (nxt @ mean - regression @ (now @ mean)))
        rest = nxt @ covariance @ nxt.T - regression @ cross
        noise = pinv @ rest @ pinv.T
        noises.append(0.5 * (noise + noise.T))
    return np.array(gains), np.array(offsets), np.array(noises)


@dataclass(frozen=True)
class FeedbackController:
    """A time-varying stochastic controller ``u_k = K_k x_k + k_k + eps_k`` on a grid.

    Attributes
    ----------
    times : array (T,)
        The grid, ``dt`` apart; the controls act between consecutive times.
    gains : array (T-1, D, 2D)
    offsets : array (T-1, D)
    noise : array (T-1, D, D)
        Covariance of ``eps_k``.
    dt : float
    """

    times: np.ndarray
    gains: np.ndarray
    offsets: np.ndarray
    noise: np.ndarray
    dt: float

    def control(self, step: int, state, rng=None) -> np.ndarray:
        """Return the accelerations (N, D) at grid step ``step`` for states (N, 2D), noise drawn."""
        if not 0 <= step < self.gains.shape[0]:
            raise ValueError(f"step must be in [0, {self.gains.shape[0]}), got {step}")
        state = np.atleast_2d(as_float_array(state, "state"))
        if state.shape[-1] != self.gains.shape[2]:
            raise ValueError(
                f"state must have {self.gains.shape[2]} entries (positions, velocities), "
                f"got shape {state.shape}"
            )
        u = state @ self.gains[step].T + self.offsets[step]
        if rng is not None:
            from scipy.linalg import eigh  # here: loading a model file needs none
            values, vectors = eigh(self.noise[step])
            root = vectors * np.sqrt(np.clip(values, 0.0, None))
            u = u + np.random.default_rng(rng).standard_normal(u.shape) @ root.T
        return u

    def simulate(self, initial, rng=None) -> np.ndarray:
        """Run the double integrator under the controller from states (N, 2D): (T, N, 2D)."""
        rng = np.random.default_rng(rng)
        x = np.atleast_2d(as_float_array(initial, "initial")).copy()
        f, g = double_integrator(self.gains.shape[1], self.dt)
        out = [x.copy()]
        for step in range(self.gains.shape[0]):
            x = x @ f.T + self.control(step, x, rng) @ g.T
            out.append(x.copy())
        return np.array(out)
