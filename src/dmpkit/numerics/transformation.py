"""The linear transformation system shared by every DMP, discretised exactly.

Per DOF (SPEC 1.1, 1.5, 1.6, 2.1):

    tau dy/dt = z + u_y(t)
    tau dz/dt = alpha_z (beta_z (g(t) - y) - z) + u_z(t)

The three inputs ``u_y``, ``u_z`` and ``g`` are held as cubic Hermite polynomials over each step
(:mod:`dmpkit.numerics.linear`), so one step is ``[y, z] <- Phi [y, z] + Gamma q`` with ``q`` the
inputs' values and derivatives at both ends. All DOF share ``Phi`` and ``Gamma``.
"""

from __future__ import annotations

import numpy as np

from dmpkit.numerics.linear import cached_hermite_step


def transformation_matrices(alpha_z: float, beta_z: float, tau: float):
    """``(A, B)`` of ``d[y, z]/dt = A [y, z] + B [u_y, u_z, g]``."""
    k = alpha_z * beta_z
    a = np.array([[0.0, 1.0], [-k, -alpha_z]]) / tau
    b = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, k]]) / tau
    return a, b


def step_matrices(alpha_z: float, beta_z: float, tau: float, dt: float):
    """Exact one-step propagators ``(Phi, Gamma)`` for step ``dt`` (memoised)."""
    a, b = transformation_matrices(alpha_z, beta_z, tau)
    return cached_hermite_step(a, b, dt)


def input_contribution(gamma: np.ndarray, inputs) -> np.ndarray:
    """``Gamma q`` for every step and DOF.

    Parameters
    ----------
    gamma : array (2, 12)
    inputs : sequence of three ``(value_start, rate_start, value_end, rate_end)`` tuples, for
        ``u_y``, ``u_z`` and ``g``; each entry an array (..., D) or ``None`` for an input that is
        identically zero.

    Returns
    -------
    array (..., 2, D)
    """
    total = None
    for j, quad in enumerate(inputs):
        if quad is None:
            continue
        for i, value in enumerate(quad):
            if value is None:
                continue
            term = gamma[:, 4 * j + i, None] * np.asarray(value)[..., None, :]
            total = term if total is None else total + term
    return total


def outputs(
    y: np.ndarray,
    z: np.ndarray,
    u_y: np.ndarray,
    du_y: np.ndarray,
    u_z: np.ndarray,
    goal: np.ndarray,
    alpha_z: float,
    beta_z: float,
    tau: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of the plan: ``dy/dt = (z + u_y)/tau`` and
    ``d2y/dt2 = (dz/dt + du_y/dt)/tau`` with ``dz/dt`` from the second equation."""
    yd = (z + u_y) / tau
    zd = (alpha_z * (beta_z * (goal - y) - z) + u_z) / tau
    return yd, (zd + du_y) / tau
