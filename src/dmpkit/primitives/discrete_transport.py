r"""The minimum-jerk transport of a discrete DMP: kernel weights that carry a moved goal.

The ``minjerk`` formulation adds ``(g - y0)`` times a fixed forcing term whose replay from 0 to
a unit goal is the minimum-jerk step of Flash and Hogan (1985) [1]_. Its weights are fitted once
per basis and phase system (:func:`transport_weights`) by the replay objective, so a goal moved
anywhere is reached along a minimum-jerk path at the demonstration's duration, in the
transformation system of Ijspeert et al. (2013) [2]_.

References
----------
.. [1] Flash, T., Hogan, N. (1985). The coordination of arm movements: an experimentally
   confirmed mathematical model. Journal of Neuroscience, 5(7), 1688-1703.
.. [2] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from dmpkit.learning.lwr import RegressionBlock, gram_blocks, solve_ridge
from dmpkit.numerics.phase import (
    PhaseSystem,
    phase_at,
)
from dmpkit.primitives.discrete_replay import _replay_objective, replay_design
from dmpkit.primitives.formulations import get_formulation

TRANSPORT_SAMPLES = 1000
"""Samples per unit duration on which the minimum-jerk transport weights are fitted."""
TRANSPORT_HOLD = 0.5
"""The transport is also fitted to stay at 1 for this fraction of the duration after it."""
TRANSPORT_FORCING_WEIGHT = 1.0
"""``forcing_weight`` of the transport's replay fit: its forcing target is exact, so it weighs as
much as the replay (of the settings tried, the smallest error at the duration, 6e-5)."""


def minimum_jerk_step(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Return the minimum-jerk step from 0 to 1 over ``u`` in [0, 1] and its first two derivatives.

    .. math::

        m(u) = 10 u^3 - 15 u^4 + 6 u^5, \qquad m = 1 \text{ for } u > 1

    References
    ----------
    Flash, T. and Hogan, N. (1985). The coordination of arm movements: an experimentally
    confirmed mathematical model. *Journal of Neuroscience* 5(7), 1688-1703.
    """
    u = np.clip(u, 0.0, 1.0)
    m = u**3 * (10.0 + u * (-15.0 + 6.0 * u))
    dm = 30.0 * u**2 * (1.0 - u) ** 2
    ddm = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return m, dm, ddm


def transport_forcing(
    u: np.ndarray, tau: float, alpha_z: float, beta_z: float, duration: float
) -> np.ndarray:
    r"""Return the forcing input that moves the transformation system along the minimum-jerk step.

    The step ``m(t / T)`` goes from 0 to 1 exactly, at ``u = t / T``:

    .. math::

        f_m = \tau^2 \ddot m + \alpha_z \tau \dot m - \alpha_z \beta_z (1 - m)
    """
    m, dm, ddm = minimum_jerk_step(u)
    rate = tau / duration
    return rate**2 * ddm + alpha_z * rate * dm - alpha_z * beta_z * (1.0 - m)


def transport_weights(
    system: PhaseSystem,
    alpha_z: float,
    beta_z: float,
    convergence: float,
    centres: np.ndarray,
    widths: np.ndarray,
) -> np.ndarray:
    r"""Return the weights ``v`` (K,) whose forcing term moves a DMP along the minimum-jerk step.

    With the forcing term ``gate Phi(s; v)``, the replay from 0 to goal 1 over the duration ``T``
    is ``m(t / T)`` (:func:`minimum_jerk_step`) and stays at 1 afterwards.

    They are the weights the ``ijspeert2013`` form learns from that unit step, with its exact
    derivatives and the replay objective (:data:`TRANSPORT_FORCING_WEIGHT`), on the given
    kernels; by the system's time invariance one set serves every duration. The replay of the
    step then ends within about 1e-4 of 1 at the duration (50 kernels) and stays within about
    0.15 % of it afterwards. Memoised on the kernels and gains.

    .. math::

        f_{target}(t) = \tau^2 \ddot m + \alpha_z \tau \dot m - \alpha_z \beta_z (1 - m)
    """
    return _transport_cached(
        system, float(alpha_z), float(beta_z), float(convergence),
        tuple(np.asarray(centres, float)), tuple(np.asarray(widths, float)),
    )


@lru_cache(maxsize=32)
def _transport_cached(system, alpha_z, beta_z, convergence, centres, widths) -> np.ndarray:
    centres, widths = np.array(centres), np.array(widths)
    times = np.arange(round(TRANSPORT_SAMPLES * (1.0 + TRANSPORT_HOLD)) + 1) / TRANSPORT_SAMPLES
    tau = system.tau_for_duration(1.0, convergence)
    m = minimum_jerk_step(times)[0]
    target = transport_forcing(times, tau, alpha_z, beta_z, 1.0)
    states = phase_at(system, times, tau)
    block = RegressionBlock(system.phase(states), system.gate(states), np.ones(1), target[:, None])
    grams, rhss = gram_blocks([block], centres, widths)
    design, free = replay_design(
        get_formulation("ijspeert2013"), system, alpha_z, beta_z, tau, times, centres, widths,
        np.zeros(1), np.zeros(1), np.ones(1),
    )
    replays = [(design.T @ design, design.T @ (m[:, None] - free))]
    grams, rhss = _replay_objective(grams, rhss, replays, TRANSPORT_FORCING_WEIGHT)
    weights = solve_ridge(grams, rhss, np.ones((1, 1)), 1e-10)[0]
    weights.setflags(write=False)
    return weights
