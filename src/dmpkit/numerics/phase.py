r"""Phase (canonical) systems shared by all DOF of a discrete DMP.

Two systems are provided, both linear so they can be stepped exactly:

* :class:`SecondOrderPhase`, the canonical system of Schaal (2006) [1]_, Eq. 5, integrated once
  with goal 1, from :math:`x = v = 0`:

  .. math::

      \tau \dot v = \alpha_v (\beta_v (1 - x) - v), \qquad \tau \dot x = v .

  The phase :math:`s = x` rises from 0 to 1 and :math:`v` gates the forcing term. Because Eq. 5
  is linear with zero initial conditions, the per-DOF canonical system with goal :math:`g` is
  :math:`g` times this one.
* :class:`ExponentialPhase`, the first-order system of Ijspeert et al. (2013) [2]_, Eq. 2.2,
  from :math:`x = 1`; the phase :math:`s = x` and the gate :math:`x` decay to 0:

  .. math::

      \tau \dot x = -\alpha_x x .

Both accept a phase coupling term :math:`C_c` added to the equation of :math:`x` and a slow-down
factor :math:`1 + \alpha_{px} \lVert \tilde y - y \rVert^2` for phase stopping [2]_, which
divides every time derivative of the phase.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
.. [2] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from dmpkit._validation import positive_float
from dmpkit.numerics.linear import cached_hermite_step, propagate


def critical_convergence_u(fraction: float = 0.95) -> float:
    r"""Return the dimensionless time at which a critically damped system has converged.

    The time :math:`u = \alpha t / (2 \tau)` at which a critically damped second-order system
    started at rest has covered ``fraction`` of its way is the root of

    .. math::

        (1 + u) e^{-u} = 1 - \mathrm{fraction},

    :math:`u = 4.743865` for 95 %, found with the Lambert W function.
    """
    remaining = 1.0 - fraction
    from scipy.special import lambertw

    return float(np.real(-1.0 - lambertw(-remaining / np.e, k=-1)))


@dataclass(frozen=True)
class SecondOrderPhase:
    r"""The canonical system of Schaal (2006), equation 5, with goal 1.

    .. math::

        \tau \dot v = \alpha_v (\beta_v (1 - x) - v), \qquad \tau \dot x = v,
        \qquad x(0) = v(0) = 0.

    Parameters
    ----------
    alpha : float
        ``alpha_v`` (default 25, the transformation system's ``alpha_z`` in Schaal's reference
        implementation).
    beta : float, optional
        ``beta_v``; default ``alpha / 4``, critical damping.
    """

    alpha: float = 25.0
    beta: float | None = None

    kind = "second_order"
    n_state = 2

    def __post_init__(self) -> None:
        """Check the gains (positive and finite)."""
        positive_float(self.alpha, "phase alpha")
        if self.beta is not None:
            positive_float(self.beta, "phase beta")

    @property
    def beta_value(self) -> float:
        """``beta_v``: the given value, else ``alpha / 4`` (critical damping)."""
        return self.alpha / 4.0 if self.beta is None else float(self.beta)

    @cached_property
    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` of ``tau d[x, v]/dt = A [x, v] + b``, with b holding the unit goal."""
        ab = self.alpha * self.beta_value
        return np.array([[0.0, 1.0], [-ab, -self.alpha]]), np.array([0.0, ab])

    def initial_state(self) -> np.ndarray:
        """Return the state ``[x, v] = [0, 0]`` at the start of a movement."""
        return np.zeros(2)

    def tau_for_duration(self, duration: float, fraction: float = 0.95) -> float:
        """Return ``tau`` such that the phase reaches ``fraction`` at ``duration``.

        ``tau = alpha T / (2 u95)`` for the critically damped case.
        """
        if self.beta is not None and not np.isclose(self.beta, self.alpha / 4.0):
            return _tau_by_root(self, duration, fraction)
        return self.alpha * duration / (2.0 * critical_convergence_u(fraction))

    @staticmethod
    def phase(state: np.ndarray) -> np.ndarray:
        """Return the basis variable ``s = x`` (``x / g`` in Schaal's (2006) per-DOF notation)."""
        return state[..., 0]

    @staticmethod
    def gate(state: np.ndarray) -> np.ndarray:
        """Return the gating term ``v`` of Schaal's (2006) equation 6, for goal 1."""
        return state[..., 1]

    def rates(self, state: np.ndarray, tau: float, coupling: float = 0.0) -> np.ndarray:
        """``d state/dt``, with the coupling ``C_c`` added to the ``x`` equation."""
        a, b = self.matrices
        d = state @ a.T + b
        d[..., 0] += coupling
        return d / tau


@dataclass(frozen=True)
class ExponentialPhase:
    r"""First-order canonical system of Ijspeert et al. (2013), equation 2.2.

    .. math::

        \tau \dot x = -\alpha_x x, \qquad x(0) = 1.

    Parameters
    ----------
    alpha : float
        ``alpha_x``; default ``25 / 3``, as in Ijspeert et al. (2013).
    """

    alpha: float = 25.0 / 3.0

    kind = "exponential"
    n_state = 1

    def __post_init__(self) -> None:
        """Check the gain (positive and finite)."""
        positive_float(self.alpha, "phase alpha")

    @cached_property
    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` of ``tau dx/dt = A x + b``: ``A = -alpha``, ``b = 0``."""
        return np.array([[-self.alpha]]), np.array([0.0])

    def initial_state(self) -> np.ndarray:
        """Return the state ``x = 1`` at the start of a movement."""
        return np.ones(1)

    def tau_for_duration(self, duration: float, fraction: float = 0.95) -> float:
        """Return ``tau`` with ``x(T) = 1 - fraction``: ``alpha T / ln(1 / (1 - fraction))``."""
        return self.alpha * duration / np.log(1.0 / (1.0 - fraction))

    @staticmethod
    def phase(state: np.ndarray) -> np.ndarray:
        """Return the basis variable ``s = x``."""
        return state[..., 0]

    @staticmethod
    def gate(state: np.ndarray) -> np.ndarray:
        """Return the gating term, ``x`` itself."""
        return state[..., 0]

    def rates(self, state: np.ndarray, tau: float, coupling: float = 0.0) -> np.ndarray:
        """Return ``dx/dt``, with the coupling ``C_c`` added."""
        a, _ = self.matrices
        return (state @ a.T + coupling) / tau


PhaseSystem = SecondOrderPhase | ExponentialPhase


def _tau_by_root(system: PhaseSystem, duration: float, fraction: float) -> float:
    """``tau`` for a general (not critically damped) second-order phase, found numerically."""
    from scipy.optimize import brentq

    def reached(log_tau: float) -> float:
        tau = np.exp(log_tau)
        return float(system.phase(phase_at(system, np.array([duration]), tau))[0]) - fraction

    return float(np.exp(brentq(reached, np.log(duration) - 10, np.log(duration) + 10)))


def phase_at(system: PhaseSystem, times: np.ndarray, tau: float) -> np.ndarray:
    """Exact free-running phase state at arbitrary (possibly non-uniform) ``times``.

    Returns an array of shape ``(len(times), n_state)``. The affine system is solved through the
    matrix exponential, batched over the times.
    """
    from scipy.linalg import expm

    a, b = system.matrices
    offset = -np.linalg.solve(a, b)
    x0 = system.initial_state() - offset
    mats = expm(a[None, :, :] * (np.asarray(times, float)[:, None, None] / tau))
    return mats @ x0 + offset


def phase_on_grid(system: PhaseSystem, n_steps: int, dt: float, tau: float) -> np.ndarray:
    """Return the free-running phase at ``k dt`` for ``k = 0..n_steps``.

    The grid is built by the same exact step that :func:`step_phase` uses, so that offline
    rollouts and online stepping agree to rounding.
    """
    phi, offset = phase_transition(system, dt / tau)
    inputs = np.broadcast_to(offset, (n_steps, system.n_state))
    return propagate(phi, system.initial_state(), inputs)


def step_phase(
    system: PhaseSystem, state: np.ndarray, dt: float, tau: float, coupling: float = 0.0
) -> np.ndarray:
    """Advance the phase exactly by ``dt``, holding the coupling term ``C_c`` constant.

    ``tau`` here is the effective time constant, already multiplied by any phase-stopping factor.
    """
    phi, offset = phase_transition(system, dt / tau)
    new = phi @ state + offset
    if coupling:
        a, _ = system.matrices
        unit = np.zeros(system.n_state)
        unit[0] = 1.0
        new = new + (phi - np.eye(system.n_state)) @ np.linalg.solve(a, unit) * coupling
    return new


@lru_cache(maxsize=256)
def phase_transition(system: PhaseSystem, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition matrix and constant input of the affine phase system over ``h = dt / tau``."""
    a, b = system.matrices
    phi, gamma = cached_hermite_step(a, b[:, None], h)
    # A constant input of 1 is the Hermite data (1, 0, 1, 0).
    return phi, gamma @ np.array([1.0, 0.0, 1.0, 0.0])
