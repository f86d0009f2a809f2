"""Resampling a trajectory onto a new time grid, and extending it to rest.

:func:`resample` interpolates with the highest-order Hermite polynomial the trajectory's
derivatives allow: quintic through positions, velocities and accelerations
(:func:`quintic_hermite`), cubic Hermite through positions and velocities, a cubic spline through
positions alone. :func:`extend_to_rest` appends a quintic that brings the last sample to rest,
with continuous velocity and acceleration.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dmpkit._validation import as_float_array, positive_float
from dmpkit.data.differentiation import with_derivatives
from dmpkit.data.trajectory import Trajectory

if TYPE_CHECKING:
    from scipy.interpolate import PPoly

__all__ = ["extend_to_rest", "quintic_hermite", "resample"]


def quintic_hermite(t: np.ndarray, y: np.ndarray, yd: np.ndarray, ydd: np.ndarray) -> PPoly:
    """Return the piecewise quintic through positions, velocities and accelerations at every sample.

    On ``[t_i, t_i + h]`` with ``u = (t - t_i) / h``, ``p(u) = sum_k a_k u^k`` where
    ``a_0 = y_i``, ``a_1 = h yd_i``, ``a_2 = h^2 ydd_i / 2`` and, with ``P = y_{i+1} - y_i``,
    ``V0, V1 = h yd_i, h yd_{i+1}``, ``A0, A1 = h^2 ydd_i, h^2 ydd_{i+1}``:
    ``a_3 = 10 P - 6 V0 - 4 V1 - (3 A0 - A1) / 2``,
    ``a_4 = -15 P + 8 V0 + 7 V1 + (3 A0 - 2 A1) / 2``,
    ``a_5 = 6 P - 3 V0 - 3 V1 - (A0 - A1) / 2``
    (the unique quintic matching value, slope and curvature at both ends).
    """
    h = np.diff(t)[:, None]
    p = y[1:] - y[:-1]
    v0, v1 = h * yd[:-1], h * yd[1:]
    a0, a1 = h**2 * ydd[:-1], h**2 * ydd[1:]
    coef = [
        y[:-1],
        v0,
        a0 / 2.0,
        10.0 * p - 6.0 * v0 - 4.0 * v1 - (3.0 * a0 - a1) / 2.0,
        -15.0 * p + 8.0 * v0 + 7.0 * v1 + (3.0 * a0 - 2.0 * a1) / 2.0,
        6.0 * p - 3.0 * v0 - 3.0 * v1 - (a0 - a1) / 2.0,
    ]
    # PPoly wants coefficients of (t - t_i)^k, highest power first.
    c = np.stack([coef[k] / h**k for k in range(5, -1, -1)])
    from scipy.interpolate import PPoly

    return PPoly(c, t, extrapolate=False)


def extend_to_rest(trajectory: Trajectory, duration: float) -> Trajectory:
    """Append ``duration`` seconds in which the movement comes to rest at its last position.

    A DMP assumes a demonstration that ends at rest at its goal (Schaal 2006; Ijspeert et al. 2013);
    recordings cut while still moving teach it a forcing term that keeps pushing after the end. The
    appended samples follow the quintic from the last ``(y, yd, ydd)`` to ``(y_end, 0, 0)`` (see
    :func:`quintic_hermite`), at the trajectory's mean sampling step (``duration`` is rounded to a
    whole number of steps). Missing ``yd``/``ydd`` are differentiated first.
    """
    duration = positive_float(duration, "duration")
    traj = with_derivatives(trajectory)
    step = traj.duration / (traj.n_samples - 1)
    n = max(round(duration / step), 1)
    t_tail = traj.t[-1] + step * np.arange(1, n + 1)
    t_end = t_tail[-1]
    rest = np.zeros_like(traj.yd[-1])
    poly = quintic_hermite(
        np.array([traj.t[-1], t_end]),
        np.stack([traj.y[-1], traj.y[-1]]),
        np.stack([traj.yd[-1], rest]),
        np.stack([traj.ydd[-1], rest]),
    )
    return Trajectory(
        np.r_[traj.t, t_tail],
        np.r_[traj.y, poly(t_tail)],
        np.r_[traj.yd, poly(t_tail, 1)],
        np.r_[traj.ydd, poly(t_tail, 2)],
    )


def resample(trajectory: Trajectory, t_new: np.ndarray) -> Trajectory:
    """Interpolate ``trajectory`` onto the times ``t_new`` (inside its time span).

    The interpolant uses every derivative the trajectory carries, and the returned derivatives
    are the interpolant's own, so ``yd`` is exactly ``dy/dt`` of the returned curve:

    * ``yd`` and ``ydd`` given: the quintic Hermite interpolant through ``(y, yd, ydd)`` at every
      sample (C2); ``y``, ``yd``, ``ydd`` are it and its first two derivatives.
    * only ``yd``: the cubic Hermite interpolant through ``(y, yd)`` (C1); ``y`` and ``yd``.
    * no ``yd``: the not-a-knot cubic spline through ``y``; ``y`` only.

    At the original sample times the result reproduces the given samples to rounding error.

    Parameters
    ----------
    trajectory : Trajectory
    t_new : array (M,)
        Strictly increasing times within ``[t[0], t[-1]]``.
    """
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    t_new = as_float_array(t_new, "t_new", ndim=1)
    if t_new.size < 3 or np.any(np.diff(t_new) <= 0):
        raise ValueError("t_new must be strictly increasing with at least 3 samples")
    t = trajectory.t
    if t_new[0] < t[0] or t_new[-1] > t[-1]:
        raise ValueError(
            f"t_new must lie within the trajectory's time span [{float(t[0])!r}, "
            f"{float(t[-1])!r}], got [{float(t_new[0])!r}, {float(t_new[-1])!r}]"
        )
    y, yd, ydd = trajectory.y, trajectory.yd, trajectory.ydd
    if yd is not None and ydd is not None:
        poly = quintic_hermite(t, y, yd, ydd)
        return Trajectory(t_new, poly(t_new), poly(t_new, 1), poly(t_new, 2))
    if yd is not None:
        from scipy.interpolate import CubicHermiteSpline

        spline = CubicHermiteSpline(t, y, yd, axis=0)
        return Trajectory(t_new, spline(t_new), spline.derivative(1)(t_new))
    from scipy.interpolate import CubicSpline

    return Trajectory(t_new, CubicSpline(t, y, axis=0)(t_new))
