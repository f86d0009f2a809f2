r"""The four discrete-DMP formulations, written as one linear transformation system.

Every formulation is, per DOF,

.. math::

    \tau \dot y = z + u_y(t), \qquad
    \tau \dot z = \alpha_z (\beta_z (g - y) - z) + u_z(t),

with the forcing input :math:`u = A(g, y_0)\, \mathrm{gate}(t)\, \Phi(s(t)) + O(g, y_0, s(t))`
placed either in the velocity equation (:math:`u_y`, Eq. 4 of Schaal 2006 [1]_) or in the
acceleration equation (:math:`u_z`). Here :math:`\Phi` is the normalised basis average of Eq. 6
of [1]_, :math:`A` an amplitude factor and :math:`O` an offset:

============  ==============  ==============  ===============  ==========================
name          forcing enters  phase           amplitude A      offset O
============  ==============  ==============  ===============  ==========================
schaal2003    tau dy/dt       second order    g - y0           0
ijspeert2013  tau dz/dt       exponential     g - y0           0
hoffmann2009  tau dz/dt       exponential     alpha_z beta_z   -alpha_z beta_z (g - y0) s
minjerk       tau dz/dt       exponential     alpha_z beta_z   (g - y0) gate Phi_m(s)
============  ==============  ==============  ===============  ==========================

* ``schaal2003`` is Eq. 4-6 of Schaal (2006) [1]_: with the shared canonical system normalised to
  goal 1, the per-DOF gate ``v`` equals ``(g - y0) v_hat``.
* ``ijspeert2013`` is Eq. 2.1-2.3 of Ijspeert et al. (2013) [2]_, gate ``x``.
* ``hoffmann2009`` is Hoffmann et al. (2009) [3]_ with ``K = alpha_z beta_z`` and ``D = alpha_z``
  (critically damped), forcing ``K f(s)`` with ``f(s) = s Phi(s)``; the offset cancels the
  spring's pull at ``t = 0`` and fades with ``s``.
* ``minjerk`` keeps ``hoffmann2009``'s goal-independent learned term and replaces its offset by
  one that carries the displacement ``g - y0`` along the minimum-jerk profile
  ``m(u) = 10 u^3 - 15 u^4 + 6 u^5``, ``u = t / T`` (Flash and Hogan [4]_): ``Phi_m`` is the
  kernel average whose replay from 0 to 1 is ``m`` (the weights an ``ijspeert2013`` DMP learns
  from that unit step, on the same kernels), so the replay to a moved goal is the demonstration
  plus ``((g - y0) - (g_d - y0_d)) m(t / T)``: it arrives at the duration ``T``, not later,
  keeps the shape's orientation, and its extra acceleration is a minimum-jerk move's.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
.. [2] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
.. [3] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
.. [4] Flash, T., Hogan, N. (1985). The coordination of arm movements: an experimentally
   confirmed mathematical model. Journal of Neuroscience, 5(7), 1688-1703.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmpkit.numerics.phase import ExponentialPhase, PhaseSystem, SecondOrderPhase

FORMULATIONS = ("schaal2003", "ijspeert2013", "hoffmann2009", "minjerk")


@dataclass(frozen=True)
class Formulation:
    """Where the forcing term enters, how it is scaled, and which phase drives it."""

    name: str
    velocity_form: bool
    amplitude_scaled: bool
    spring_cancelling: bool
    transport: bool = False
    """Whether the displacement ``g - y0`` is carried by the fixed minimum-jerk term."""

    def make_phase(self, alpha_z: float, alpha_phase: float | None) -> PhaseSystem:
        """Return the canonical system of this formulation.

        Defaults: ``alpha_v = alpha_z``, ``alpha_x = alpha_z / 3``.
        """
        if self.name == "schaal2003":
            return SecondOrderPhase(alpha=alpha_z if alpha_phase is None else alpha_phase)
        return ExponentialPhase(alpha=alpha_z / 3.0 if alpha_phase is None else alpha_phase)

    def amplitude(self, goal: np.ndarray, start: np.ndarray, stiffness: float) -> np.ndarray:
        """Per-DOF amplitude factor ``A``: ``g - y0`` or the stiffness ``alpha_z beta_z``."""
        if self.amplitude_scaled:
            return goal - start
        return np.full(np.shape(goal), stiffness)

    def spring_coefficient(self, stiffness: float) -> float:
        """``c`` of the weight-independent offset ``O = c s (g - y0)``.

        ``-alpha_z beta_z`` for the spring-cancelling form, else 0.
        """
        return -stiffness if self.spring_cancelling else 0.0

    def offset(
        self, goal: np.ndarray, start: np.ndarray, s: np.ndarray, stiffness: float
    ) -> np.ndarray:
        """Return the part ``O = c s (g - y0)`` of the forcing input that ignores the weights.

        Shape ``s.shape + (D,)``.
        """
        return self.spring_coefficient(stiffness) * (goal - start) * np.asarray(s, float)[..., None]


_TABLE = {
    "schaal2003": Formulation("schaal2003", True, True, False),
    "ijspeert2013": Formulation("ijspeert2013", False, True, False),
    "hoffmann2009": Formulation("hoffmann2009", False, False, True),
    "minjerk": Formulation("minjerk", False, False, False, transport=True),
}


def get_formulation(name: str) -> Formulation:
    """Look a formulation up by name, with an error that lists the known ones."""
    if not isinstance(name, str) or name not in _TABLE:
        raise ValueError(
            f"formulation must be one of {', '.join(map(repr, FORMULATIONS))}, got {name!r}"
        )
    return _TABLE[name]
