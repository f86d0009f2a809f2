"""Velocities and accelerations from sampled positions.

``method="spline"`` (the default, any sampling) fits a cubic smoothing spline to each DOF and
differentiates it analytically. It minimises ``sum_i (y_i - f(t_i))^2 + lam int f''(t)^2 dt`` in
units where the demonstration lasts 1 and each DOF spans 1, with ``lam = n b^4`` for ``n``
samples, so the spline's equivalent kernel has a bandwidth of about ``b`` times the duration
whatever the sampling rate. The default ``b = 0.003`` removes sample-to-sample noise and the
recording glitches at a demo's ends (LASA's first samples jump) while leaving the movement itself
untouched. ``method="savgol"`` (uniform sampling) differentiates a cubic fitted to a sliding window
(Savitzky-Golay). ``method="gradient"`` is second-order finite differences, exact for clean data
but noise-amplifying (what most DMP libraries use).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import make_smoothing_spline
from scipy.signal import savgol_filter

from dmpkit._validation import choice, positive_float, positive_int
from dmpkit.data.trajectory import Trajectory, check_times

METHODS = ("auto", "spline", "savgol", "gradient")


def is_uniform(t: np.ndarray, rtol: float = 1e-6) -> bool:
    """Whether the samples are equally spaced to a relative tolerance."""
    dt = np.diff(t)
    return bool(np.all(np.abs(dt - dt.mean()) <= rtol * dt.mean()))


def differentiate(
    t: np.ndarray,
    y: np.ndarray,
    method: str = "auto",
    window: int = 11,
    bandwidth: float = 0.003,
) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of ``y`` (shape (T, D)) sampled at ``t``.

    Parameters
    ----------
    t : array (T,)
    y : array (T, D)
    method : {"auto", "spline", "savgol", "gradient"}
        ``"auto"`` is ``"spline"``.
    window : int
        Savitzky-Golay window length in samples (odd; shrunk for short signals).
    bandwidth : float
        Smoothing-spline bandwidth as a fraction of the duration (``b`` above).
    """
    t = check_times(t)
    method = choice(method, "method", METHODS)
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    if method == "auto":
        method = "spline"
    if method == "savgol":
        if not is_uniform(t):
            raise ValueError("method 'savgol' needs uniformly sampled times t")
        window = positive_int(window, "window", minimum=5)
        window = min(window | 1, (len(t) - 1) | 1 if len(t) % 2 == 0 else len(t))
        order = min(3, window - 1)
        h = float(np.mean(np.diff(t)))
        yd = savgol_filter(y, window, order, deriv=1, delta=h, axis=0, mode="interp")
        ydd = savgol_filter(y, window, order, deriv=2, delta=h, axis=0, mode="interp")
        return yd, ydd
    if method == "spline":
        bandwidth = positive_float(bandwidth, "bandwidth")
        duration = t[-1] - t[0]
        unit_t = (t - t[0]) / duration
        scale = np.ptp(y, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        spline = make_smoothing_spline(unit_t, y / scale, lam=len(t) * bandwidth**4)
        return (
            spline.derivative(1)(unit_t) * (scale / duration),
            spline.derivative(2)(unit_t) * (scale / duration**2),
        )
    # A scalar spacing takes numpy's uniform-grid formula, which is cheaper than the general one.
    spacing = float(np.mean(np.diff(t))) if is_uniform(t) else t
    yd = np.gradient(y, spacing, axis=0, edge_order=2)
    return yd, np.gradient(yd, spacing, axis=0, edge_order=2)


def with_derivatives(trajectory: Trajectory, method: str = "auto") -> Trajectory:
    """``trajectory`` with missing ``yd``/``ydd`` filled by
    :func:`dmpkit.data.differentiation.differentiate` (given ones are kept)."""
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    if trajectory.yd is not None and trajectory.ydd is not None:
        return trajectory
    yd, ydd = differentiate(trajectory.t, trajectory.y, method)
    return Trajectory._from_checked(
        trajectory.t,
        trajectory.y,
        yd if trajectory.yd is None else trajectory.yd,
        ydd if trajectory.ydd is None else trajectory.ydd,
    )
