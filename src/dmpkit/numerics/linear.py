"""Exact discretisation of the linear systems that carry every DMP.

The transformation system of each formulation and the linear canonical systems are linear
time-invariant ODEs ``dx/dt = A x + B u(t)``. Over one step of length ``h`` each input is held as
the cubic Hermite polynomial through its values and derivatives at both ends of the step, which the
forcing term provides analytically, and integrate the result exactly with one matrix exponential
(Van Loan's block method). The local error is that of the Hermite interpolant, O(h^5) per step, so a
1 ms step tracks a tolerance-1e-10 reference integration to far below 1e-6 of the movement.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from dmpkit._jit import jit

TAYLOR_NORM = 0.5
""":func:`small_expm` halves its argument until its infinity norm is at most this."""
TAYLOR_TERMS = 20
"""Most Taylor terms :func:`small_expm` sums: at norm 1/2 the remainder after 20 terms is
below ``0.5**21 / 21!``, far under double precision."""


def small_expm(m: np.ndarray) -> np.ndarray:
    r"""Matrix exponential of a small matrix by scaling and squaring of its Taylor series.

    .. math::

        e^{M} = \left(e^{M / 2^s}\right)^{2^s}, \qquad
        e^{X} = \sum_{k \ge 0} X^k / k!, \quad \|X\|_\infty \le 1/2

    Only matrix products of the small matrix are used, no LAPACK solve: computed in an online
    step (a new step length), a threaded LAPACK call can wait milliseconds for a worker thread on
    a busy machine, which a product of matrices this size never does. The series stops once a
    term no longer changes the sum. ``m`` may be a stack (N, n, n) of matrices, each
    exponentiated with the squarings the largest norm needs; one compiled call where numba is
    installed (a new step length in an online step then costs microseconds).

    References
    ----------
    Moler, C. and Van Loan, C. (2003). Nineteen dubious ways to compute the exponential of a
    matrix, twenty-five years later. *SIAM Review* 45(1), 3-49 (methods 1 and 3).
    """
    m = np.asarray(m, dtype=float)
    if m.ndim == 2:
        return _expm_stack(np.ascontiguousarray(m)[None])[0]
    return _expm_stack(np.ascontiguousarray(m))


@jit
def _expm_stack(m: np.ndarray) -> np.ndarray:
    """:func:`small_expm` of each matrix of the stack ``m`` (N, n, n), C-contiguous."""
    n_matrices, n = m.shape[0], m.shape[1]
    norm = 0.0
    for i in range(n_matrices):
        for r in range(n):
            row = 0.0
            for c in range(n):
                row += abs(m[i, r, c])
            norm = max(norm, row)
    squarings = int(np.ceil(np.log2(norm / TAYLOR_NORM))) if norm > TAYLOR_NORM else 0
    out = np.empty_like(m)
    for i in range(n_matrices):
        x = m[i] / 2.0**squarings
        term = np.eye(n)
        result = np.eye(n)
        for k in range(1, TAYLOR_TERMS + 1):
            term = np.dot(term, x) / k
            result += term
            if not np.any(np.abs(term) > 1e-17 * np.abs(result)):
                break
        for _ in range(squarings):
            result = np.dot(result, result)
        out[i] = result
    return out


def hermite_to_taylor(h: float | np.ndarray) -> np.ndarray:
    """Return the matrix from cubic-Hermite data to the derivatives at the interval's start.

    It maps ``(p0, p0', p1, p1')`` on ``[0, h]`` to ``(p, p', p'', p''')`` at ``s = 0``.

    With ``p(s) = c0 + c1 s + c2 s^2 + c3 s^3``, the Hermite conditions give
    ``c2 = (3 (p1 - p0)/h - 2 p0' - p1')/h`` and ``c3 = (2 (p0 - p1)/h + p0' + p1')/h^2``; the
    returned rows are ``(c0, c1, 2 c2, 6 c3)``. For an array of N step lengths, a stack
    (N, 4, 4).
    """
    h = np.asarray(h, dtype=float)
    rows = np.zeros((*h.shape, 4, 4))
    rows[..., 0, 0] = rows[..., 1, 1] = 1.0
    inverse = 1.0 / h
    inverse2 = inverse * inverse
    rows[..., 2, 0], rows[..., 2, 1] = -6.0 * inverse2, -4.0 * inverse
    rows[..., 2, 2], rows[..., 2, 3] = 6.0 * inverse2, -2.0 * inverse
    rows[..., 3, 0], rows[..., 3, 1] = 12.0 * inverse2 * inverse, 6.0 * inverse2
    rows[..., 3, 2], rows[..., 3, 3] = -12.0 * inverse2 * inverse, 6.0 * inverse2
    return rows


def hermite_step_matrices(
    a: np.ndarray, b: np.ndarray, h: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Exact one-step propagators of ``dx/dt = A x + B u`` with cubic-Hermite inputs.

    Parameters
    ----------
    a : array (n, n)
        System matrix ``A``.
    b : array (n, m)
        Input matrix ``B``; each of the m inputs is a cubic on the step.
    h : float or array (N,)
        Step length, or N step lengths: their propagators in one batched computation (e.g. one
        per step of an unevenly sampled recording).

    Returns
    -------
    phi : array (n, n), or (N, n, n)
        State transition ``exp(A h)``.
    gamma : array (n, 4 m), or (N, n, 4 m)
        Input gain: ``x(h) = phi x(0) + gamma @ q`` where, for input j, ``q[4j:4j+4]`` is
        ``(u_j(0), u_j'(0), u_j(h), u_j'(h))``.

    Notes
    -----
    Each input is generated by a chain of four integrators whose initial state is the Taylor data
    ``(u, u', u'', u''')`` at the start of the step; ``expm`` of the block matrix
    ``[[A, B E], [0, N]]`` then gives both propagators at once.
    """
    n, m = b.shape
    return _propagators(hermite_generator(a, b), n, m, h)


def hermite_generator(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return ``[[A, B E], [0, N]]`` (n + 4 m, n + 4 m) of :func:`hermite_step_matrices`.

    ``E`` feeds input ``j`` into the first of its chain of four integrators, ``N`` the chain.
    """
    n, m = b.shape
    size = n + 4 * m
    big = np.zeros((size, size))
    big[:n, :n] = a
    big[:n, n + 4 * np.arange(m)] = b
    chain = np.arange(n, size - 1)
    chain = chain[(chain - n) % 4 != 3]
    big[chain, chain + 1] = 1.0
    return big


def _propagators(generator: np.ndarray, n: int, m: int, h: float | np.ndarray):
    """``(phi, gamma)`` of :func:`hermite_step_matrices` from the step's generator."""
    e = small_expm(generator * (h if np.ndim(h) == 0 else np.asarray(h, float)[:, None, None]))
    # (..., n, m, 4) Taylor gains of each input times its (4, 4) Hermite-to-Taylor map.
    taylor = e[..., :n, n:].reshape((*e.shape[:-2], n, m, 4))
    h2t = hermite_to_taylor(h)[..., None, :, :]
    gamma = (taylor @ h2t).reshape((*e.shape[:-2], n, 4 * m))
    return e[..., :n, :n], gamma


@lru_cache(maxsize=64)
def _kept_generator(a_key: bytes, b_key: bytes, shape: tuple) -> np.ndarray:
    generator = hermite_generator(
        np.frombuffer(a_key).reshape(shape[0], shape[0]), np.frombuffer(b_key).reshape(shape)
    )
    generator.setflags(write=False)
    return generator


@lru_cache(maxsize=256)
def _cached_step(a_key: bytes, b_key: bytes, shape: tuple, h: float):
    # The generator is kept per system: a new step length (an online step with a measured dt)
    # costs the exponential and the Hermite map only.
    phi, gamma = _propagators(_kept_generator(a_key, b_key, shape), shape[0], shape[1], h)
    phi.setflags(write=False)
    gamma.setflags(write=False)
    return phi, gamma


def cached_hermite_step(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`hermite_step_matrices`, memoised on the (small) matrices and the step length."""
    a, b = (np.ascontiguousarray(m, dtype=float) for m in (a, b))
    return _cached_step(a.tobytes(), b.tobytes(), b.shape, float(h))


def propagate(
    phi: np.ndarray, x0: np.ndarray, inputs: np.ndarray, output: np.ndarray | None = None
) -> np.ndarray:
    """Run the recursion ``x[k+1] = phi @ x[k] + inputs[k]`` for all k at once.

    Parameters
    ----------
    phi : array (n, n)
        Transition matrix.
    x0 : array (n, ...)
        Initial state; trailing axes (DOF) are carried along.
    inputs : array (K, n, ...)
        Per-step input contributions.
    output : array (n,), optional
        Return only the output ``c @ x[k]`` of this row ``c`` (e.g. the position of a
        transformation system): it obeys the same scalar recursion, so one component is filtered
        instead of ``n``.

    Returns
    -------
    array (K + 1, n, ...), or (K + 1, ...) with ``output``
        The states ``x[0] ... x[K]``, or their outputs.

    Notes
    -----
    By Cayley-Hamilton every state component obeys the scalar recursion
    ``sum_i a_i x[k+n-i] = sum_j M_j inputs[k+j]`` with ``a`` the characteristic polynomial of
    ``phi`` and ``M_j = sum_{i <= n-1-j} a_i phi^(n-1-i-j)``. That recursion is an IIR filter, which
    ``scipy.signal.lfilter`` runs in compiled code over every component and DOF together; the first
    ``n`` states seed its initial conditions.
    """
    n = phi.shape[0]
    k_steps = inputs.shape[0]
    head = np.empty((min(n, k_steps) + 1, *x0.shape))
    head[0] = x0
    for k in range(head.shape[0] - 1):
        head[k + 1] = phi @ head[k] + inputs[k]
    if output is not None:
        output = np.asarray(output, float)
        head = np.tensordot(output, head, axes=(0, 1))
    if k_steps <= n:
        return head
    a = characteristic_polynomial(phi)
    powers = [np.eye(n)]
    for _ in range(n - 1):
        powers.append(phi @ powers[-1])
    length = k_steps - n
    drive = np.zeros((length, *head.shape[1:]))
    for j in range(n):
        m_j = sum(a[i] * powers[n - 1 - i - j] for i in range(n - j))
        window = inputs[j + 1 : j + 1 + length]
        if output is not None:
            # c M_j inputs[k + j], without the other components.
            m_j = output @ m_j
        drive += window @ m_j.T if window.ndim == 2 else m_j @ window
    # Transposed direct form II state that reproduces the n outputs already known, x[1..n].
    zi = np.zeros((n, *head.shape[1:]))
    for i in range(n):
        zi[i] = -sum(a[r] * head[n + 1 + i - r] for r in range(i + 1, n + 1))
    out = np.empty((k_steps + 1, *head.shape[1:]))
    out[: n + 1] = head
    from scipy.signal import lfilter

    out[n + 1 :], _ = lfilter([1.0], a, drive, axis=0, zi=zi)
    return out


def kernel_slope_mean(
    s: np.ndarray, basis: np.ndarray, centres: np.ndarray, widths: np.ndarray
) -> np.ndarray:
    r"""Return ``m(s) = sum_k B_k(s) g_k(s)``, the mean log-slope of the normalised kernels.

    With Gaussian kernels ``psi_k = exp(-h_k (s - c_k)^2)``, ``g_k = psi_k' / psi_k =
    -2 h_k (s - c_k)`` and the normalised basis ``B_k = psi_k / sum_l psi_l`` has the derivative

    .. math::

        \frac{dB_i}{ds} = B_i \left(g_i - m\right), \qquad
        m = \sum_k B_k g_k = -2 \left(s \sum_k B_k h_k - \sum_k B_k h_k c_k\right),

    the last form two matrix-vector products of the basis rows (T, K).
    """
    return -2.0 * (s * (basis @ widths) - basis @ (widths * centres))


@jit
def gated_basis_filter(
    phi: np.ndarray, gamma: np.ndarray, constant: np.ndarray, state: np.ndarray,
    s: np.ndarray, ds: np.ndarray, gate: np.ndarray, dgate: np.ndarray, basis: np.ndarray,
    centres: np.ndarray, widths: np.ndarray, carried: np.ndarray, extra: np.ndarray,
) -> np.ndarray:
    r"""Run a two-state exact step map driven by each gated kernel; return the positions.

    .. math::

        x_{k+1} = \Phi x_k + \Gamma \begin{pmatrix} u_k & \dot u_k & u_{k+1} & \dot u_{k+1}
        \end{pmatrix}^T + c,

    with ``x = (y, z)`` and ``Phi, Gamma, c`` those of step ``k`` (one set for every step of an
    evenly sampled run, or one per step), for ``K`` columns whose input is one gated kernel,
    ``u_i = gate B_i(s)`` and ``du_i/dt = \dot{gate} B_i + gate \dot s B_i (g_i - m)`` with
    ``g_i = -2 h_i (s - c_i)`` and ``m = sum_k B_k g_k`` (:func:`kernel_slope_mean`), formed
    sample by sample, followed by ``E`` columns with the inputs ``extra``; the last of those
    also receives the gated weighted average ``gate sum_i v_i B_i`` of the weights ``carried``
    (``v``), with the rate ``\dot{gate} sum_i v_i B_i + gate \dot s (sum_i v_i B_i g_i -
    m sum_i v_i B_i)``. The compiled counterpart of :func:`propagate` with ``output = (1, 0)``
    on those inputs: one pass over the samples, without the (T, 2, K) array of inputs and rates.

    Parameters
    ----------
    phi : array (S, 2, 2)
        Transition matrix of a step: ``S = 1`` for all, or ``S = T - 1``, one per step.
    gamma : array (S, 2, 4)
        The input's Hermite weights ``(u_k, u_k', u_{k+1}, u_{k+1}')`` of a step.
    constant : array (S, 2, K + E)
        A constant drive per column (e.g. the goal's) of a step.
    state : array (2, K + E)
        ``x_0``; updated in place to the last state.
    s, ds, gate, dgate : arrays (T,)
        Phase, its rate, gate and its rate at the samples.
    basis : array (T, K)
        The normalised kernels ``B(s)`` at the samples.
    centres, widths : arrays (K,)
        The kernels' ``c`` and ``h``.
    carried : array (K,)
        ``v`` (zeros: nothing is added).
    extra : array (T, 2, E)
        ``extra[k, 0]`` the other columns' inputs at sample ``k``, ``extra[k, 1]`` their rates.

    Returns
    -------
    array (T - 1, K + E)
        The positions ``y_1 ... y_{T-1}``.
    """
    n_steps = s.size - 1
    n_basis = basis.shape[1]
    n_columns = state.shape[1]
    last_column = n_columns - 1
    positions = np.empty((n_steps, n_columns))
    u = np.empty((2, n_columns))
    du = np.empty((2, n_columns))
    slopes = np.empty(n_basis)
    stride = 1 if phi.shape[0] > 1 else 0  # a step's matrices: its own, or the one set
    for k in range(n_steps + 1):
        row = k % 2
        mean = 0.0
        average = 0.0
        average_slope = 0.0
        for j in range(n_basis):
            b = basis[k, j]
            g = -2.0 * widths[j] * (s[k] - centres[j])
            slopes[j] = g
            mean += b * g
            average += b * carried[j]
            average_slope += b * g * carried[j]
        rate = gate[k] * ds[k]
        for j in range(n_basis):
            b = basis[k, j]
            u[row, j] = gate[k] * b
            du[row, j] = dgate[k] * b + rate * b * (slopes[j] - mean)
        for j in range(n_basis, n_columns):
            u[row, j] = extra[k, 0, j - n_basis]
            du[row, j] = extra[k, 1, j - n_basis]
        u[row, last_column] += gate[k] * average
        du[row, last_column] += dgate[k] * average + rate * (average_slope - mean * average)
        if k == 0:
            continue
        last = 1 - row
        q = (k - 1) * stride
        p00, p01, p10, p11 = phi[q, 0, 0], phi[q, 0, 1], phi[q, 1, 0], phi[q, 1, 1]
        g00, g01, g02, g03 = gamma[q, 0, 0], gamma[q, 0, 1], gamma[q, 0, 2], gamma[q, 0, 3]
        g10, g11, g12, g13 = gamma[q, 1, 0], gamma[q, 1, 1], gamma[q, 1, 2], gamma[q, 1, 3]
        for j in range(n_columns):
            y, z = state[0, j], state[1, j]
            y_next = (
                p00 * y + p01 * z + g00 * u[last, j] + g01 * du[last, j]
                + g02 * u[row, j] + g03 * du[row, j] + constant[q, 0, j]
            )
            z_next = (
                p10 * y + p11 * z + g10 * u[last, j] + g11 * du[last, j]
                + g12 * u[row, j] + g13 * du[row, j] + constant[q, 1, j]
            )
            state[0, j], state[1, j] = y_next, z_next
            positions[k - 1, j] = y_next
    return positions


def characteristic_polynomial(phi: np.ndarray) -> np.ndarray:
    """Coefficients ``[1, a_1, ..., a_n]`` of ``det(lambda I - phi)``.

    The 1x1 and 2x2 cases use the trace and determinant directly: a critically damped system has a
    double eigenvalue, which an eigenvalue-based ``np.poly`` resolves only to sqrt(machine epsilon).
    """
    n = phi.shape[0]
    if n == 1:
        return np.array([1.0, -phi[0, 0]])
    if n == 2:
        return np.array([1.0, -np.trace(phi), np.linalg.det(phi)])
    return np.real(np.poly(phi))
