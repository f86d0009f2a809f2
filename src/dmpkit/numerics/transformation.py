r"""The linear transformation system shared by every DMP, discretised exactly.

Per DOF, every discrete formulation (Schaal 2006 [1]_, Eq. 4; Ijspeert et al. 2013 [2]_,
Eq. 2.1; Hoffmann et al. 2009 [3]_) and the rhythmic DMP share the linear system

.. math::

    \tau \dot y = z + u_y(t), \qquad
    \tau \dot z = \alpha_z (\beta_z (g(t) - y) - z) + u_z(t),

where each formulation puts its forcing term into :math:`u_y` or :math:`u_z`.

The three inputs ``u_y``, ``u_z`` and ``g`` are held as cubic Hermite polynomials over each step
(:mod:`dmpkit.numerics.linear`), so one step is ``[y, z] <- Phi [y, z] + Gamma q`` with ``q`` the
inputs' values and derivatives at both ends. All DOF share ``Phi`` and ``Gamma``.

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
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from dmpkit.numerics.linear import cached_hermite_step, hermite_step_matrices


def transformation_matrices(alpha_z: float, beta_z: float, tau: float):
    """Return ``(A, B)`` of ``d[y, z]/dt = A [y, z] + B [u_y, u_z, g]``."""
    k = alpha_z * beta_z
    a = np.array([[0.0, 1.0], [-k, -alpha_z]]) / tau
    b = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, k]]) / tau
    return a, b


@lru_cache(maxsize=256)
def step_matrices(alpha_z: float, beta_z: float, tau: float, dt: float):
    """Exact one-step propagators ``(Phi, Gamma)`` for step ``dt`` (memoised)."""
    a, b = transformation_matrices(alpha_z, beta_z, tau)
    return cached_hermite_step(a, b, dt)


def step_matrices_for(alpha_z: float, beta_z: float, tau: float, steps: np.ndarray):
    """:func:`step_matrices` of each step length in ``steps`` (N,), stacked: (N, 2, 2), (N, 2, 12).

    One batched computation, for the steps of an unevenly sampled recording (not memoised).
    """
    a, b = transformation_matrices(alpha_z, beta_z, tau)
    return hermite_step_matrices(a, b, np.asarray(steps, dtype=float))


U_Y, U_Z, GOAL = 0, 1, 2
"""Input channels of the transformation system: ``tau dy/dt``, ``tau dz/dt`` and the goal."""


def input_contribution(gamma: np.ndarray, terms) -> np.ndarray:
    """``Gamma q`` for every step and DOF.

    Parameters
    ----------
    gamma : array (2, 12), or (N, 2, 12)
        One step's input gains for every step, or one per step (N steps: the entries of
        ``terms`` are then arrays (N, D)).
    terms : iterable of ``(channel, (value_start, rate_start, value_end, rate_end))``
        ``channel`` is :data:`U_Y`, :data:`U_Z` or :data:`GOAL`; each entry an array (..., D) or
        ``None`` for zero. Several terms on one channel add up.

    Returns
    -------
    array (..., 2, D)
    """
    columns, values = [], []
    for channel, quad in terms:
        for i, value in enumerate(quad):
            if value is not None:
                columns.append(4 * channel + i)
                values.append(value)
    stacked = np.stack(np.broadcast_arrays(*values))
    if gamma.ndim == 3:
        return np.einsum("npc,cnd->npd", gamma[:, :, columns], stacked)
    if stacked.ndim == 2:
        return gamma[:, columns] @ stacked
    return np.einsum("pc,c...d->...pd", gamma[:, columns], stacked)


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
    """Velocity and acceleration of the plan.

    ``dy/dt = (z + u_y)/tau`` and ``d2y/dt2 = (dz/dt + du_y/dt)/tau`` with ``dz/dt`` from the second
    equation.
    """
    yd = (z + u_y) / tau
    zd = (alpha_z * (beta_z * (goal - y) - z) + u_z) / tau
    return yd, (zd + du_y) / tau


_SLOTS = {"p0": (0,), "m0": (1,), "p1": (2,), "m1": (3,), "const": (0, 2)}


_PROBES = np.eye(14)
_PROBES.setflags(write=False)


@lru_cache(maxsize=64)
def _layout_columns(layout: tuple) -> np.ndarray:
    """Return the (14, len(layout)) 0/1 matrix that picks (sums, for ``"const"``) its rows.

    Column ``c`` selects the stacked vector's entries that entry ``c`` of ``layout`` multiplies:
    ``y``, ``z``, or an input's slots (0: ``p0``, 1: ``m0``, 2: ``p1``, 3: ``m1``; ``"const"``
    both values).
    """
    columns = np.zeros((14, len(layout)))
    for c, entry in enumerate(layout):
        if entry == "y":
            columns[0, c] = 1.0
        elif entry == "z":
            columns[1, c] = 1.0
        else:
            channel, slot = entry
            for i in _SLOTS[slot]:
                columns[2 + 4 * channel + i, c] = 1.0
    columns.setflags(write=False)
    return columns


@lru_cache(maxsize=256)
def step_map(
    alpha_z: float, beta_z: float, tau: float, dt: float, layout: tuple
) -> np.ndarray:
    """One step, state update and outputs together, as a single matrix.

    ``layout`` names the rows of the stacked vector ``V`` the caller will multiply: ``"y"``,
    ``"z"``, or ``(channel, slot)`` with slot ``"p0"``, ``"m0"``, ``"p1"``, ``"m1"`` (an input's
    value and rate at the start and end of the step) or ``"const"`` (an input held constant over
    the step). The returned matrix ``M`` (4, len(layout)) gives ``M @ V = [y1, z1, yd1, ydd1]``:
    the exact step of :func:`step_matrices` followed by :func:`outputs` at the end of the step,
    which are both linear. It is assembled from those two functions, so it cannot drift from the
    vectorised rollout that uses them directly.
    """
    phi, gamma = step_matrices(alpha_z, beta_z, tau, dt)
    full = np.zeros((4, 14))
    full[:2, :2] = phi
    full[:2, 2:] = gamma
    # outputs() is linear in (y, z, u_y, du_y, u_z, goal): evaluate it on unit vectors.
    probes = _PROBES
    y1, z1 = full[0], full[1]
    yd, ydd = outputs(
        y1, z1, probes[2 + 4 * U_Y + 2], probes[2 + 4 * U_Y + 3], probes[2 + 4 * U_Z + 2],
        probes[2 + 4 * GOAL + 2], alpha_z, beta_z, tau,
    )
    full[2], full[3] = yd, ydd
    out = full @ _layout_columns(layout)
    out.setflags(write=False)
    return out
