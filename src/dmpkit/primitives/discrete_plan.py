r"""The resolved configuration of a discrete DMP, read by its replay and its online steps.

:class:`DiscreteConfig` is the frozen, validated view of the hyperparameters of a
:class:`~dmpkit.primitives.discrete.DiscreteDMP`; the plan adds the fitted weights and the
phase system, resolved once so that a rollout and every online step read the same constants
of the model of Ijspeert et al. (2013) [1]_.

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from dmpkit._validation import (
    positive_float,
)
from dmpkit.numerics.forcing import (
    floor_sums,
    forcing,
)
from dmpkit.numerics.phase import (
    PhaseSystem,
)
from dmpkit.primitives.formulations import Formulation


@dataclass(frozen=True)
class DiscreteConfig:
    """The validated hyperparameters of a :class:`DiscreteDMP`, with their defaults resolved.

    Returned by :attr:`DiscreteDMP.config`: a snapshot (changing the model's hyperparameters
    afterwards does not change it) of what the model computes with.

    Attributes
    ----------
    formulation : str
        Name of the transformation system's formulation.
    alpha_z, beta_z : float
        Transformation gains (``beta_z`` resolved to ``alpha_z / 4`` when not given).
    alpha_phase : float
        Gain of the canonical system (resolved from the formulation when not given).
    alpha_goal : float
        Gain of the goal filter (resolved to ``alpha_z / 2`` when not given).
    convergence : float
        Fraction of its way the phase has covered at the end of the duration.
    width_scale, ridge : float
        Kernel width relative to the centre spacing; regularisation of the ridge learner.
    phase_system : PhaseSystem
        The canonical system these gains make.
    """

    formulation: str
    alpha_z: float
    beta_z: float
    alpha_phase: float
    alpha_goal: float
    convergence: float
    width_scale: float
    ridge: float
    phase_system: PhaseSystem

    def tau_for(self, duration: float) -> float:
        """Return the temporal scaling ``tau`` of a movement of ``duration`` seconds.

        At ``duration`` the phase has covered the fraction ``convergence`` of its way.
        """
        duration = positive_float(duration, "duration")
        return self.phase_system.tau_for_duration(duration, self.convergence)


class DegenerateAmplitudeWarning(UserWarning):
    """A DOF's goal (nearly) equals its start under an amplitude-scaled formulation."""


@dataclass(frozen=True)
class _Plan:
    """A fitted model's validated configuration, resolved once for fast replay and stepping."""

    form: Formulation
    system: PhaseSystem
    alpha_z: float
    beta_z: float
    goal_gain: float
    convergence: float
    centres: np.ndarray
    widths: np.ndarray
    weights: np.ndarray
    transport: np.ndarray | None = None
    """Weights ``v`` (K,) of the minimum-jerk transport term, for the ``minjerk`` form."""

    def __post_init__(self) -> None:
        # One memory layout for the compiled kernels: a C- and an F-ordered weight matrix (the
        # fit's, and a moved goal's) are two specialisations of a kernel, and the second one
        # would compile (seconds) at its first use, e.g. at a goal change inside a control loop.
        object.__setattr__(self, "weights", np.ascontiguousarray(self.weights, dtype=float))

    @property
    def stiffness(self) -> float:
        return self.alpha_z * self.beta_z

    def tau_for(self, duration: float) -> float:
        return self.system.tau_for_duration(duration, self.convergence)

    @cached_property
    def basis(self) -> np.ndarray:
        """Centres and widths stacked, shape (2, K)."""
        return np.array([self.centres, self.widths])

    @cached_property
    def weights_t(self) -> np.ndarray:
        """The weights transposed, (K, D), a writable C-ordered copy for the step kernel."""
        return np.array(self.weights.T, order="C")

    @cached_property
    def floor_sums(self) -> np.ndarray:
        """The kernel sums the step kernel uses far from every kernel (:func:`floor_sums`)."""
        return floor_sums(self.centres, self.widths, self.weights_t)

    @property
    def spring(self) -> float:
        """Coefficient ``c`` of the spring-cancelling offset ``c s (g - y0)``."""
        return self.form.spring_coefficient(self.stiffness)

    @property
    def amplitude_rate(self) -> float:
        """1 where the amplitude is ``g - y0`` (it moves with the goal), else 0."""
        return 1.0 if self.form.amplitude_scaled else 0.0

    def amplitude(self, goal: np.ndarray, start: np.ndarray) -> np.ndarray:
        return self.form.amplitude(goal, start, self.stiffness)

    def for_goal(self, goal: np.ndarray, start: np.ndarray) -> _Plan:
        """Return the plan of a movement from ``start`` to ``goal``.

        With a transport term the weights of DOF ``j`` become ``w_j + (g_j - y0_j) v / K``, so
        that ``K gate Phi(s; w_j) + (g_j - y0_j) gate Phi(s; v)`` is one kernel average; other
        plans are returned as they are.
        """
        if self.transport is None:
            return self
        span = (goal - start) / self.stiffness
        return replace(self, weights=self.weights + np.outer(span, self.transport), transport=None)

    def forcing_on_grid(self, states, rates, goal, start):
        """Return the forcing input and its rate, arrays (T, D), along a free-running phase."""
        plan = self.for_goal(goal, start)
        system = plan.system
        s, ds, gate, dgate = (
            np.ascontiguousarray(v)
            for v in (
                system.phase(states),
                system.phase(rates),
                system.gate(states),
                system.gate(rates),
            )
        )
        return forcing(
            s, ds, gate, dgate, plan.centres, plan.widths, plan.weights,
            plan.amplitude(goal, start), goal - start, np.zeros(goal.size), plan.spring, 0.0,
        )


