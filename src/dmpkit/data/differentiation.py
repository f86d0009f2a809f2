r"""Velocities and accelerations from sampled positions.

The two smoothing methods minimise the same objective, in units where the demonstration lasts 1
and each DOF spans 1,

.. math::

    \sum_i \left(y_i - f(t_i)\right)^2 + \lambda \int f''(t)^2\, dt, \qquad
    \lambda = n b^4 \quad (n \text{ samples}),

so their equivalent kernel has a bandwidth of about ``b`` times the duration whatever the
sampling rate. The default ``b = 0.003`` removes sample-to-sample noise and the recording
glitches at a demo's ends (LASA's first samples jump) while leaving the movement itself
untouched.

* ``method="whittaker"`` (the default, ``"auto"``, any sampling) solves the discretised objective,
  the Whittaker-Henderson smoother [1]_: ``(I + lam D^T W D) f = y`` with ``D`` the second divided
  differences on the sample times and ``W`` their quadrature weights, a pentadiagonal system
  solved for every DOF at once; velocities and accelerations are second-order differences of the
  smoothed ``f``.
* ``method="spline"`` fits scipy's cubic smoothing spline to the same objective and
  differentiates it analytically (about ten times slower).
* ``method="savgol"`` (uniform sampling) differentiates a cubic fitted to a sliding window
  (Savitzky-Golay [2]_).
* ``method="gradient"`` is second-order finite differences, exact for clean data but
  noise-amplifying (what most DMP libraries use).

References
----------
.. [1] Eilers, P. H. C. (2003). A perfect smoother. Analytical Chemistry, 75(14), 3631-3636.
.. [2] Savitzky, A., Golay, M. J. E. (1964). Smoothing and differentiation of data by simplified
   least squares procedures. Analytical Chemistry, 36(8), 1627-1639.
"""

from __future__ import annotations

import functools

import numpy as np

from dmpkit._jit import USE_NUMBA, jit
from dmpkit._validation import choice, positive_float, positive_int
from dmpkit.data.trajectory import Trajectory, check_times

METHODS = ("auto", "whittaker", "spline", "savgol", "gradient")


def is_uniform(t: np.ndarray, rtol: float = 1e-6) -> bool:
    """Whether the samples are equally spaced: every step within ``rtol`` of their mean."""
    dt = np.diff(t)
    if dt.size == 0:
        return True
    mean = dt.mean()
    # The largest |dt_i - mean| is at the longest or the shortest step (rounding is monotone).
    return bool(dt.max() - mean <= rtol * mean and mean - dt.min() <= rtol * mean)


def whittaker_smooth(u: np.ndarray, z: np.ndarray, lam: float) -> np.ndarray:
    r"""Minimise ``sum_i (z_i - f_i)^2 + lam sum_i w_i (f''_i)^2`` over the samples ``f``.

    ``f''_i`` is the second divided difference at the interior sample ``i`` and
    ``w_i = (u_{i+1} - u_{i-1}) / 2`` its quadrature weight, so the penalty approximates
    ``lam int f''^2``. The normal equations

    .. math::

        \left(I + \lambda D^T W D\right) f = z

    are pentadiagonal and positive definite (:func:`whittaker_band`), solved for every column of
    ``z`` at once by the banded Cholesky factor (:func:`banded_cholesky`,
    :func:`cholesky_solve`; LAPACK's banded Cholesky where numba is not installed).

    References
    ----------
    Eilers, P. H. C. (2003). A perfect smoother. Analytical Chemistry, 75(14), 3631-3636.
    """
    return pentadiagonal_solve(whittaker_band(np.ascontiguousarray(u, dtype=float), float(lam)), z)


@jit
def whittaker_band(u: np.ndarray, lam: float) -> np.ndarray:
    r"""Return the Whittaker smoother's matrix ``I + lam D^T W D`` in upper banded storage.

    Row ``k`` of ``D`` is the second divided difference at the interior sample ``k + 1``, with
    the steps ``l = u_{k+1} - u_k`` and ``r = u_{k+2} - u_{k+1}``,

    .. math::

        (D f)_k = \frac{2 f_k}{l (l + r)} - \frac{2 f_{k+1}}{l r}
            + \frac{2 f_{k+2}}{r (l + r)}, \qquad W_{kk} = \lambda \frac{l + r}{2},

    so ``A = I + D^T W D`` is pentadiagonal; ``band[2 - o, j] = A[j - o, j]`` for ``o = 0, 1, 2``
    (LAPACK's upper banded storage). The middle coefficient is minus the sum of the outer two, so
    constants and straight lines are not penalised.
    """
    n = u.size
    band = np.zeros((3, n))
    for j in range(n):
        band[2, j] = 1.0
    for k in range(n - 2):
        left = u[k + 1] - u[k]
        right = u[k + 2] - u[k + 1]
        c0 = 2.0 / (left * (left + right))
        c2 = 2.0 / (right * (left + right))
        c1 = -(c0 + c2)
        weight = lam * (left + right) / 2.0
        w0, w1, w2 = weight * c0, weight * c1, weight * c2
        band[2, k] += w0 * c0
        band[1, k + 1] += w0 * c1
        band[0, k + 2] += w0 * c2
        band[2, k + 1] += w1 * c1
        band[1, k + 2] += w1 * c2
        band[2, k + 2] += w2 * c2
    return band


def pentadiagonal_solve(band: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Solve ``A f = z`` for a symmetric positive definite pentadiagonal ``A``, every column.

    ``band`` is LAPACK's upper banded storage, ``band[2 - k, j] = A[j - k, j]``; ``z`` is (T, D).
    The factor is :func:`banded_cholesky`, the substitutions :func:`cholesky_solve` (LAPACK's
    banded Cholesky where numba is not installed).
    """
    factor = _factor(np.ascontiguousarray(band, dtype=float))
    return _solve(factor, np.array(z, dtype=float, order="C"))


@jit
def banded_cholesky(band: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Return the Cholesky factor ``A = L L^T`` of a pentadiagonal ``A`` by its three diagonals.

    ``band`` is LAPACK's upper banded storage, ``band[2 - k, j] = A[j - k, j]``. ``L`` is lower
    triangular with two subdiagonals,

    .. math::

        L_{i,i-2} = \frac{A_{i-2,i}}{L_{i-2,i-2}}, \quad
        L_{i,i-1} = \frac{A_{i-1,i} - L_{i,i-2} L_{i-1,i-2}}{L_{i-1,i-1}}, \quad
        L_{ii} = \sqrt{A_{ii} - L_{i,i-1}^2 - L_{i,i-2}^2};

    returned as ``(1 / L_ii, L_{i,i-1}, L_{i,i-2})``, arrays of length ``T`` (zero where the
    subdiagonal is outside the matrix).

    References
    ----------
    Golub, G. H. and Van Loan, C. F. (2013). *Matrix Computations*, 4th ed., Johns Hopkins
    University Press, section 4.3 (banded Cholesky).
    """
    n = band.shape[1]
    diag = np.empty(n)
    sub1 = np.zeros(n)
    sub2 = np.zeros(n)
    for i in range(n):
        if i >= 2:
            sub2[i] = band[0, i] / diag[i - 2]
        if i >= 1:
            sub1[i] = (band[1, i] - sub2[i] * sub1[i - 1]) / diag[i - 1]
        diag[i] = np.sqrt(band[2, i] - sub1[i] ** 2 - sub2[i] ** 2)
    return 1.0 / diag, sub1, sub2


@jit
def cholesky_solve(
    inverse_diag: np.ndarray, sub1: np.ndarray, sub2: np.ndarray, f: np.ndarray
) -> np.ndarray:
    r"""Solve ``L L^T x = f`` in place for the factor of :func:`banded_cholesky`; return ``f``.

    One forward substitution ``L g = f`` and one backward ``L^T x = g`` along the rows of ``f``
    (T, D, C-contiguous), each row's DOF contiguous in memory (LAPACK's banded solve goes column
    by column instead),

    .. math::

        g_i = \frac{f_i - L_{i,i-1} g_{i-1} - L_{i,i-2} g_{i-2}}{L_{ii}}, \qquad
        x_i = \frac{g_i - L_{i+1,i} x_{i+1} - L_{i+2,i} x_{i+2}}{L_{ii}}.
    """
    n, m = f.shape
    for i in range(min(n, 2)):
        for j in range(m):
            value = f[i, j]
            if i == 1:
                value -= sub1[1] * f[0, j]
            f[i, j] = value * inverse_diag[i]
    for i in range(2, n):
        a, b, d = sub1[i], sub2[i], inverse_diag[i]
        for j in range(m):
            f[i, j] = (f[i, j] - a * f[i - 1, j] - b * f[i - 2, j]) * d
    for i in range(n - 1, max(n - 3, -1), -1):
        for j in range(m):
            value = f[i, j]
            if i == n - 2:
                value -= sub1[n - 1] * f[n - 1, j]
            f[i, j] = value * inverse_diag[i]
    for i in range(n - 3, -1, -1):
        a, b, d = sub1[i + 1], sub2[i + 2], inverse_diag[i]
        for j in range(m):
            f[i, j] = (f[i, j] - a * f[i + 1, j] - b * f[i + 2, j]) * d
    return f


def smoothing_weight(n_samples: int, bandwidth: float) -> float:
    """Return ``lambda = n b^4``: the smoothers' penalty weight for a bandwidth ``b``."""
    return n_samples * bandwidth**4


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
    method : {"auto", "whittaker", "spline", "savgol", "gradient"}
        ``"auto"`` is ``"whittaker"``.
    window : int
        Savitzky-Golay window length in samples (odd; shrunk for short signals).
    bandwidth : float
        Smoothing bandwidth of ``"whittaker"`` and ``"spline"`` as a fraction of the duration
        (``b`` above).
    """
    t = check_times(t)
    method = choice(method, "method", METHODS)
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    y = np.ascontiguousarray(y)
    if method == "auto":
        method = "whittaker"
    if method == "savgol":
        if not is_uniform(t):
            raise ValueError("method 'savgol' needs uniformly sampled times t")
        window = positive_int(window, "window", minimum=5)
        window = min(window | 1, (len(t) - 1) | 1 if len(t) % 2 == 0 else len(t))
        order = min(3, window - 1)
        h = float(np.mean(np.diff(t)))
        from scipy.signal import savgol_filter

        yd = savgol_filter(y, window, order, deriv=1, delta=h, axis=0, mode="interp")
        ydd = savgol_filter(y, window, order, deriv=2, delta=h, axis=0, mode="interp")
        return yd, ydd
    if method == "whittaker":
        bandwidth = positive_float(bandwidth, "bandwidth")
        duration = t[-1] - t[0]
        scale = _dof_scale(y)
        bands, factor = _grid_operators(t, smoothing_weight(len(t), bandwidth))
        smooth = _solve(factor, y / scale)
        yd = _gradient(bands, smooth)
        ydd = _gradient(bands, yd)
        return yd * (scale / duration), ydd * (scale / duration**2)
    if method == "spline":
        bandwidth = positive_float(bandwidth, "bandwidth")
        duration = t[-1] - t[0]
        unit_t = (t - t[0]) / duration
        scale = _dof_scale(y)
        from scipy.interpolate import make_smoothing_spline

        spline = make_smoothing_spline(unit_t, y / scale, lam=smoothing_weight(len(t), bandwidth))
        return (
            spline.derivative(1)(unit_t) * (scale / duration),
            spline.derivative(2)(unit_t) * (scale / duration**2),
        )
    # A scalar spacing takes numpy's uniform-grid formula, which is cheaper than the general one.
    spacing = float(np.mean(np.diff(t))) if is_uniform(t) else t
    yd = np.gradient(y, spacing, axis=0, edge_order=2)
    return yd, np.gradient(yd, spacing, axis=0, edge_order=2)


LINEAR_METHODS = ("auto", "whittaker", "gradient")
"""The methods :func:`transposed_derivatives` has the transposed operators of."""


def gradient_bands(spacing: float | np.ndarray, n: int) -> np.ndarray:
    """Return ``np.gradient``'s second-order operator ``G`` on ``n`` samples by its columns' bands.

    ``spacing`` is what ``np.gradient`` takes: one step for all samples, or the sample
    coordinates. ``bands[o + 2, j] = G[j + o, j]`` for ``o = -2 ... 2`` (zero outside the matrix),
    from the steps by :func:`gradient_step_bands`.
    """
    n = positive_int(n, "n", minimum=3)
    if np.ndim(spacing) == 0:
        steps = np.full(n - 1, positive_float(spacing, "spacing"))
    else:
        coordinates = np.asarray(spacing, dtype=float)
        if coordinates.shape != (n,):
            raise ValueError(f"spacing must be a step or {n} coordinates, got {coordinates.shape}")
        steps = np.diff(coordinates)
    return gradient_step_bands(steps)


@jit
def gradient_step_bands(steps: np.ndarray) -> np.ndarray:
    r"""Return the second-order gradient ``G`` on samples with ``steps`` by its columns' bands.

    ``bands[o + 2, j] = G[j + o, j]`` for ``o = -2 ... 2`` (zero outside the matrix), ``G`` the
    operator ``np.gradient(f, x, edge_order=2)`` applies: the derivative at sample ``i`` of the
    parabola through three samples. In the interior, with ``h_- = x_i - x_{i-1}`` and
    ``h_+ = x_{i+1} - x_i``,

    .. math::

        (G f)_i = -\frac{h_+ f_{i-1}}{h_- (h_- + h_+)} + \frac{(h_+ - h_-) f_i}{h_- h_+}
            + \frac{h_- f_{i+1}}{h_+ (h_- + h_+)},

    and at the ends the one-sided parabola through the three first (last) samples,

    .. math::

        (G f)_0 = -\frac{(2 h_1 + h_2) f_0}{h_1 (h_1 + h_2)} + \frac{(h_1 + h_2) f_1}{h_1 h_2}
            - \frac{h_1 f_2}{h_2 (h_1 + h_2)}

    (``h_1, h_2`` the first two steps; mirrored at the last sample). On equal steps ``h`` these
    are the central difference ``(f_{i+1} - f_{i-1}) / 2h`` and ``(-3 f_0 + 4 f_1 - f_2) / 2h``.

    References
    ----------
    Fornberg, B. (1988). Generation of finite difference formulas on arbitrarily spaced grids.
    Mathematics of Computation, 51(184), 699-706.
    """
    n = steps.size + 1
    bands = np.zeros((5, n))
    h1, h2 = steps[0], steps[1]
    bands[2, 0] = -(2.0 * h1 + h2) / (h1 * (h1 + h2))
    bands[1, 1] = (h1 + h2) / (h1 * h2)
    bands[0, 2] = -h1 / (h2 * (h1 + h2))
    for i in range(1, n - 1):
        h1, h2 = steps[i - 1], steps[i]
        bands[3, i - 1] = -h2 / (h1 * (h1 + h2))
        bands[2, i] = (h2 - h1) / (h1 * h2)
        bands[1, i + 1] = h1 / (h2 * (h1 + h2))
    h1, h2 = steps[n - 3], steps[n - 2]
    bands[4, n - 3] = h2 / (h1 * (h1 + h2))
    bands[3, n - 2] = -(h2 + h1) / (h1 * h2)
    bands[2, n - 1] = (2.0 * h2 + h1) / (h2 * (h1 + h2))
    return bands


@jit
def apply_gradient(bands: np.ndarray, f: np.ndarray) -> np.ndarray:
    r"""Return ``G f`` for the banded ``G`` of :func:`gradient_step_bands`, ``f`` (n, D).

    Row ``i`` of ``G`` reaches the samples ``i - 1 ... i + 1`` (the first or last three at the
    ends): :math:`(G f)_i = \sum_{k} G_{ik} f_k` with ``G[i, k] = bands[i - k + 2, k]``.
    """
    n, m = f.shape
    out = np.empty((n, m))
    for i in range(n):
        lo, hi = max(0, i - 2), min(n, i + 3)
        if 0 < i < n - 1:
            lo, hi = i - 1, i + 2
        for j in range(m):
            value = 0.0
            for k in range(lo, hi):
                value += bands[i - k + 2, k] * f[k, j]
            out[i, j] = value
    return out


@jit
def transposed_gradient(
    bands: np.ndarray, x: np.ndarray, scale: np.ndarray, shift: np.ndarray
) -> np.ndarray:
    r"""Return ``scale * G^T x + shift * x``, column ``j`` of ``x`` (n, K) scaled by entry ``j``.

    ``G`` is the banded gradient of :func:`gradient_step_bands`,
    :math:`(G^T x)_k = \sum_{o=-2}^{2} G_{k+o,k}\, x_{k+o}` with ``G[k + o, k] = bands[o + 2, k]``;
    away from the first and last three samples only ``o = -1, 0, 1`` are non-zero.
    """
    n, m = x.shape
    out = np.empty((n, m))
    for k in range(n):
        if 3 <= k < n - 3:
            below, centre, above = bands[1, k], bands[2, k], bands[3, k]
            for j in range(m):
                value = below * x[k - 1, j] + centre * x[k, j] + above * x[k + 1, j]
                out[k, j] = scale[j] * value + shift[j] * x[k, j]
        else:
            lo, hi = max(-2, -k), min(3, n - k)
            for j in range(m):
                value = 0.0
                for o in range(lo, hi):
                    value += bands[o + 2, k] * x[k + o, j]
                out[k, j] = scale[j] * value + shift[j] * x[k, j]
    return out


def banded_gradient_rows(bands: np.ndarray, f: np.ndarray) -> np.ndarray:
    """:func:`apply_gradient` by five shifted products over whole rows (numpy, no loop kernel)."""
    n = f.shape[0]
    out = np.zeros((n, f.shape[1]))
    for o in range(-2, 3):
        # Rows i = k + o of G reach sample k with G[k + o, k] = bands[o + 2, k].
        lo, hi = max(0, o), min(n, n + o)
        out[lo:hi] += bands[o + 2, lo - o : hi - o, None] * f[lo - o : hi - o]
    return out


def banded_transposed_gradient_rows(
    bands: np.ndarray, x: np.ndarray, scale: np.ndarray, shift: np.ndarray
) -> np.ndarray:
    """:func:`transposed_gradient` by five shifted products over whole rows (numpy)."""
    n = x.shape[0]
    out = bands[2][:, None] * x
    for o in (-2, -1, 1, 2):
        lo, hi = max(0, -o), min(n, n - o)
        out[lo:hi] += bands[o + 2, lo:hi, None] * x[lo + o : hi + o]
    out *= scale
    out += shift * x
    return out


# Without numba the loop kernels above would run as Python, one sample and column at a time:
# the plain path takes their whole-row (numpy) and LAPACK forms, tested against them.
def _lapack_factor(band: np.ndarray) -> np.ndarray:
    from scipy.linalg import cholesky_banded  # imported here: not needed to import dmpkit.data

    return cholesky_banded(band)


def _lapack_solve(factor: np.ndarray, f: np.ndarray) -> np.ndarray:
    from scipy.linalg import cho_solve_banded

    return cho_solve_banded((factor, False), f, check_finite=False)


_factor = banded_cholesky if USE_NUMBA else _lapack_factor
"""The Whittaker matrix's Cholesky factor: :func:`banded_cholesky`'s diagonals, or LAPACK's."""
_solve = (lambda factor, f: cholesky_solve(*factor, f)) if USE_NUMBA else _lapack_solve
_gradient = apply_gradient if USE_NUMBA else banded_gradient_rows
_transposed_gradient = transposed_gradient if USE_NUMBA else banded_transposed_gradient_rows


KEPT_GRID_SAMPLES = 20_000
"""Longest time grid whose operators are kept for the next call on it (about 70 bytes a sample)."""


def _grid_operators(
    t: np.ndarray, lam: float | None
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """Return the gradient bands and the Whittaker factor (``None`` without ``lam``) of ``t``.

    Both act on the unit-duration times ``(t - t_0) / (t_{T-1} - t_0)``, the bands as
    ``np.gradient`` with a scalar spacing (every step the mean one) on a uniform grid. All are
    read-only. The last few grids' are kept, keyed by the times themselves, so repeated calls on
    one grid (a fit's operator and its refits, the demonstrations of one recorder) compute them
    once.
    """
    if t.size > KEPT_GRID_SAMPLES:
        return _unit_grid_operators(t, lam)
    return _kept_grid_operators(t.tobytes(), lam)


@functools.lru_cache(maxsize=8)
def _kept_grid_operators(times: bytes, lam: float | None):
    return _unit_grid_operators(np.frombuffer(times), lam)


def _unit_grid_operators(t: np.ndarray, lam: float | None):
    unit_t = (t - t[0]) / (t[-1] - t[0])
    if is_uniform(t):
        bands = gradient_step_bands(np.full(t.size - 1, 1.0 / (t.size - 1)))
    else:
        bands = gradient_step_bands(np.diff(unit_t))
    bands.setflags(write=False)
    if lam is None:
        return bands, None
    factor = _factor(whittaker_band(unit_t, lam))
    for a in factor if isinstance(factor, tuple) else (factor,):
        a.setflags(write=False)
    return bands, factor


def _dof_scale(y: np.ndarray) -> np.ndarray:
    """Return each DOF's range of values (1 where it is constant), the smoothers' unit."""
    scale = column_ranges(y) if USE_NUMBA else np.ptp(y, axis=0)
    return np.where(scale > 0, scale, 1.0)


@jit
def column_ranges(y: np.ndarray) -> np.ndarray:
    """Return ``max - min`` of every column of ``y`` (T, D): ``np.ptp(y, axis=0)``."""
    n, m = y.shape
    low = y[0].copy()
    high = y[0].copy()
    for i in range(1, n):
        for j in range(m):
            value = y[i, j]
            if value < low[j]:
                low[j] = value
            elif value > high[j]:
                high[j] = value
    return high - low


def transposed_derivatives(
    t: np.ndarray,
    x: np.ndarray,
    first: float | np.ndarray,
    second: float | np.ndarray,
    method: str = "auto",
    bandwidth: float = 0.003,
) -> np.ndarray:
    r"""Return ``(first * D_1 + second * D_2)^T x`` for the derivative operators of ``method``.

    :func:`differentiate` is linear in the positions for the methods of
    :data:`LINEAR_METHODS`: ``yd = D_1 y`` and ``ydd = D_2 y`` with, on the times
    ``u = (t - t_0) / T`` of a unit duration,

    .. math::

        D_1 = \frac{1}{T} G S, \qquad D_2 = \frac{1}{T^2} G G S,

    ``G`` the second-order gradient (:func:`gradient_bands`) and ``S`` the Whittaker smoother
    [1]_ (symmetric; the identity for ``"gradient"``). A least-squares fit whose targets are
    linear in the derivatives needs ``D^T x`` for its design columns ``x`` (T, K), not the
    derivatives of every DOF.

    Parameters
    ----------
    t : array (T,)
        Sample times.
    x : array (T, K)
        Columns to transform.
    first, second : float or array (K,)
        Coefficients of the velocity and acceleration operators, one for all columns or one
        per column.
    method : {"auto", "whittaker", "gradient"}
    bandwidth : float
        The smoother's bandwidth, as in :func:`differentiate`.

    References
    ----------
    .. [1] Eilers, P. H. C. (2003). A perfect smoother. Analytical Chemistry, 75(14), 3631-3636.
    """
    t = check_times(t)
    method = choice(method, "method", LINEAR_METHODS)
    x = np.ascontiguousarray(x, dtype=float)
    if x.ndim != 2 or x.shape[0] != t.size:
        raise ValueError(f"x must have shape ({t.size}, K), got {x.shape}")
    return checked_transposed_derivatives(
        t, x, first, second, method, positive_float(bandwidth, "bandwidth")
    )


def checked_transposed_derivatives(
    t: np.ndarray, x: np.ndarray, first, second, method: str, bandwidth: float = 0.003
) -> np.ndarray:
    """:func:`transposed_derivatives` for arguments already checked (``x`` C-contiguous (T, K)).

    For a caller whose times come from a checked trajectory, inside a fit.
    """
    first, second = (np.broadcast_to(np.asarray(c, float), x.shape[1:]) for c in (first, second))
    smooth = method != "gradient"
    lam = smoothing_weight(t.size, bandwidth) if smooth else None
    duration = t[-1] - t[0]
    bands, factor = _grid_operators(t, lam)
    inner = _transposed_gradient(bands, x, second / duration**2, first / duration)
    out = _transposed_gradient(bands, inner, np.ones(x.shape[1]), np.zeros(x.shape[1]))
    if not smooth:
        return out
    return _solve(factor, out)


def with_derivatives(trajectory: Trajectory, method: str = "auto") -> Trajectory:
    """Return ``trajectory`` with missing ``yd``/``ydd`` filled in.

    By :func:`dmpkit.data.differentiation.differentiate`; given ones are kept.
    """
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    trajectory.checked("trajectory")
    if trajectory.yd is not None and trajectory.ydd is not None:
        return trajectory
    yd, ydd = differentiate(trajectory.t, trajectory.y, method)
    return Trajectory._from_checked(
        trajectory.t,
        trajectory.y,
        yd if trajectory.yd is None else trajectory.yd,
        ydd if trajectory.ydd is None else trajectory.ydd,
    )
