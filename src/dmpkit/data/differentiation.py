"""Velocities and accelerations from sampled positions.

``method="savgol"`` (uniform sampling) fits a cubic to a sliding window and differentiates it
(Savitzky-Golay), which averages out sensor noise while leaving smooth motion unbiased to third
order. ``method="spline"`` fits a cubic smoothing spline whose smoothing is chosen by generalised
cross-validation, for any sampling. ``method="gradient"`` is second-order finite differences,
exact for clean data but noise-amplifying. ``"auto"`` picks Savitzky-Golay for uniform times and
the smoothing spline otherwise.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import make_smoothing_spline
from scipy.signal import savgol_filter

from dmpkit._validation import choice, positive_int
from dmpkit.data.trajectory import check_times

METHODS = ("auto", "savgol", "spline", "gradient")


def is_uniform(t: np.ndarray, rtol: float = 1e-6) -> bool:
    """Whether the samples are equally spaced to a relative tolerance."""
    dt = np.diff(t)
    return bool(np.all(np.abs(dt - dt.mean()) <= rtol * dt.mean()))


def differentiate(
    t: np.ndarray, y: np.ndarray, method: str = "auto", window: int = 11
) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of ``y`` (shape (T, D)) sampled at ``t``.

    Parameters
    ----------
    t : array (T,)
    y : array (T, D)
    method : {"auto", "savgol", "spline", "gradient"}
    window : int
        Savitzky-Golay window length in samples (odd; shrunk for short signals).
    """
    t = check_times(t)
    method = choice(method, "method", METHODS)
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    uniform = is_uniform(t)
    if method == "auto":
        method = "savgol" if uniform else "spline"
    if method == "savgol":
        if not uniform:
            raise ValueError("method 'savgol' needs uniformly sampled times t")
        window = positive_int(window, "window", minimum=5)
        window = min(window | 1, (len(t) - 1) | 1 if len(t) % 2 == 0 else len(t))
        order = min(3, window - 1)
        h = float(np.mean(np.diff(t)))
        yd = savgol_filter(y, window, order, deriv=1, delta=h, axis=0, mode="interp")
        ydd = savgol_filter(y, window, order, deriv=2, delta=h, axis=0, mode="interp")
        return yd, ydd
    if method == "spline":
        if len(t) < 5:
            raise ValueError("method 'spline' needs at least 5 samples")
        yd = np.empty_like(y)
        ydd = np.empty_like(y)
        for j in range(y.shape[1]):
            spline = make_smoothing_spline(t, y[:, j])
            yd[:, j] = spline.derivative(1)(t)
            ydd[:, j] = spline.derivative(2)(t)
        return yd, ydd
    yd = np.gradient(y, t, axis=0, edge_order=2)
    return yd, np.gradient(yd, t, axis=0, edge_order=2)
