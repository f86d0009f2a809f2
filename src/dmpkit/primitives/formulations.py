"""The three discrete-DMP formulations, written as one linear transformation system.

Every formulation is, per DOF,

    tau dy/dt = z + u_y(t)
    tau dz/dt = alpha_z (beta_z (g - y) - z) + u_z(t)

with the forcing input ``u = A(g, y0) * gate(t) * Phi(s(t)) + O(g, y0, s(t))`` placed either in the
velocity equation (``u_y``, the paper's Eq. 4) or in the acceleration equation (``u_z``). Here
``Phi`` is the normalised basis average of Eq. 6, ``A`` an amplitude factor and ``O`` an offset:

============  ==============  ==============  ===============  ==========================
name          forcing enters  phase           amplitude A      offset O
============  ==============  ==============  ===============  ==========================
schaal2003    tau dy/dt       second order    g - y0           0
ijspeert2013  tau dz/dt       exponential     g - y0           0
hoffmann2009  tau dz/dt       exponential     alpha_z beta_z   -alpha_z beta_z (g - y0) s
============  ==============  ==============  ===============  ==========================

* ``schaal2003`` is Eq. 4-6 of the paper (SPEC 1.1): with the shared canonical system normalised
  to goal 1, the per-DOF gate ``v`` equals ``(g - y0) v_hat``.
* ``ijspeert2013`` is NC13 Eq. 2.1-2.3 (SPEC 1.5), gate ``x``.
* ``hoffmann2009`` is Hoffmann/Pastor 2009 (SPEC 1.6) with ``K = alpha_z beta_z`` and
  ``D = alpha_z`` (critically damped), forcing ``K f(s)`` with ``f(s) = s Phi(s)``; the offset
  cancels the spring's pull at ``t = 0`` and fades with ``s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmpkit.numerics.phase import ExponentialPhase, PhaseSystem, SecondOrderPhase

FORMULATIONS = ("schaal2003", "ijspeert2013", "hoffmann2009")


@dataclass(frozen=True)
class Formulation:
    """Where the forcing term enters, how it is scaled, and which phase drives it."""

    name: str
    velocity_form: bool
    amplitude_scaled: bool
    spring_cancelling: bool

    def make_phase(self, alpha_z: float, alpha_phase: float | None) -> PhaseSystem:
        """The canonical system of this formulation (defaults: alpha_v = alpha_z,
        alpha_x = alpha_z / 3, SPEC 1.4)."""
        if self.name == "schaal2003":
            return SecondOrderPhase(alpha=alpha_z if alpha_phase is None else alpha_phase)
        return ExponentialPhase(alpha=alpha_z / 3.0 if alpha_phase is None else alpha_phase)

    def amplitude(self, goal: np.ndarray, start: np.ndarray, stiffness: float) -> np.ndarray:
        """Per-DOF amplitude factor ``A``: ``g - y0`` or the stiffness ``alpha_z beta_z``."""
        if self.amplitude_scaled:
            return goal - start
        return np.full(np.shape(goal), stiffness)

    def spring_coefficient(self, stiffness: float) -> float:
        """``c`` of the weight-independent offset ``O = c s (g - y0)``: ``-alpha_z beta_z`` for
        the spring-cancelling form, else 0."""
        return -stiffness if self.spring_cancelling else 0.0

    def offset(
        self, goal: np.ndarray, start: np.ndarray, s: np.ndarray, stiffness: float
    ) -> np.ndarray:
        """The part ``O = c s (g - y0)`` of the forcing input that does not depend on the
        weights, shape ``s.shape + (D,)``."""
        return self.spring_coefficient(stiffness) * (goal - start) * np.asarray(s, float)[..., None]


_TABLE = {
    "schaal2003": Formulation("schaal2003", True, True, False),
    "ijspeert2013": Formulation("ijspeert2013", False, True, False),
    "hoffmann2009": Formulation("hoffmann2009", False, False, True),
}


def get_formulation(name: str) -> Formulation:
    """Look a formulation up by name, with an error that lists the known ones."""
    if not isinstance(name, str) or name not in _TABLE:
        raise ValueError(
            f"formulation must be one of {', '.join(map(repr, FORMULATIONS))}, got {name!r}"
        )
    return _TABLE[name]
