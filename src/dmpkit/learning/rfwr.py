r"""Receptive Field Weighted Regression (Schaal & Atkeson 1998 [1]_), incremental, numpy only.

RFWR approximates a function by a growing set of receptive fields (RFs). Each RF ``k`` has a
centre ``c_k``, fixed at creation, a distance metric ``D_k = M_k^T M_k`` learned by gradient
descent on a leave-one-out cost, and a local linear model fitted by weighted recursive least
squares. Prediction is the activation-weighted mean of the local models:

.. math::

    w_k = \exp\left(-\tfrac12 (x - c_k)^T D_k (x - c_k)\right), \qquad
    \hat y = \frac{\sum_k w_k\, y_k(x)}{\sum_k w_k} .

Two kinds of local model are supported:

* **affine** (the default, as in [1]_): ``y_k = B_k^T (x - xbar_k) + b0_k``;
* **regressor** ("slope times v"): when ``partial_fit`` is given ``regressor=r`` with
  one scalar per output, each output ``j`` of each RF is ``y_kj = b_kj r_j``: no centring, no
  offset. Activations still use ``x``. This keeps the form of Schaal's (2006) [2]_ Eq. 6 when RFWR
  learns a DMP forcing term (input the phase, regressor the gate times the amplitude).

Both are one computation: output ``j`` of an RF regresses ``y_j`` on its own regression vector
``z_j`` (``x - xbar`` for every output in the affine model, the scalar ``r_j`` in the regressor
model), with its own inverse covariance ``P_j``. In the affine case all ``P_j`` are equal and the
rules reduce exactly to the shared ``P`` of Schaal's reference implementation (``rfwr.m``).

The functions of this module are the numerics; :class:`RFWR` is a thin scikit-learn-style handle.
:func:`fit_forcing_rfwr` turns RFWR into a DMP learner with the output form of
:func:`dmpkit.learning.lwr.fit_lwr`. The per-sample update is written as plain loops over small
arrays; when numba is installed it is compiled (unless ``DMPKIT_DISABLE_NUMBA=1``), otherwise the
same source runs as ordinary Python, about 250 times slower. The optional meta learning of the
learning rates is Sutton's IDBD [3]_. See the RFWR page of the guide.

References
----------
.. [1] Schaal, S., Atkeson, C. G. (1998). Constructive incremental learning from only local
   information. Neural Computation, 10(8), 2047-2084.
.. [2] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
.. [3] Sutton, R. S. (1992). Adapting bias by gradient descent: an incremental version of
   delta-bar-delta. Proceedings of the Tenth National Conference on Artificial Intelligence
   (AAAI-92), 171-176.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dmpkit._estimator import ParamsMixin
from dmpkit._jit import jit, warm
from dmpkit._validation import as_float_array, choice, positive_float, positive_int

KERNELS = ("gaussian", "bisquare")

_FIELD_ARRAYS = (
    "centres",  # (K, n)       c_k (normalised input space)
    "M",  # (K, n, n)           upper-triangular Cholesky factor of D_k
    "D",  # (K, n, n)           distance metric
    "alpha",  # (K, n, n)       per-element learning rates of M
    "log_alpha",  # (K, n, n)   meta learning: b = log(alpha)
    "meta_h",  # (K, n, n)      meta learning: trace h of the IDBD rule
    "mean_x",  # (K, n)         weighted input mean xbar
    "var_z",  # (K, m, p)       weighted second moment of the regression vector (for the VIF)
    "b0",  # (K, m)             weighted output mean (affine model; 0 in the regressor model)
    "B",  # (K, m, p)           local slopes
    "P",  # (K, m, p, p)        inverse weighted covariance of the regression vector
    "H",  # (K, m, p)           memory trace H of the distance-metric gradient
    "R",  # (K, m, p, p)        memory trace R of the distance-metric gradient
    "sum_w",  # (K,)            discounted sum of activations W
    "sum_e_cv2",  # (K, m)      discounted weighted sum of squared leave-one-out errors
    "sum_e2",  # (K,)           discounted weighted sum of squared fitting errors
    "n_data",  # (K,)           discounted number of samples
    "lam",  # (K,)              forgetting factor lambda
    "trust",  # (K,)            trustworthy flag
    "n_updates",  # (K,)        samples that updated this RF (information only)
)


@dataclass
class RFWRParams:
    """Validated hyperparameters of one RFWR model (see :class:`RFWR` for their meaning)."""

    n_in: int
    n_out: int
    n_reg: int
    regressor_model: bool
    w_gen: float
    w_prune: float
    init_D: np.ndarray
    init_M: np.ndarray
    init_alpha: np.ndarray
    penalty: float
    lambda_init: float
    lambda_final: float
    tau_lambda: float
    init_P: float
    update_threshold: float
    diag_only: bool
    kernel: str
    update_D: bool
    meta: bool
    meta_rate: float
    norm_in: np.ndarray
    norm_out: np.ndarray
    metric_mask: np.ndarray = field(init=False)
    hyper: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        """Derive the packed hyperparameters and the mask of the metric's free elements."""
        self.hyper = _hyper(self)
        n = self.n_in
        self.metric_mask = (
            np.eye(n, dtype=bool) if self.diag_only else np.triu(np.ones((n, n), bool))
        )


class FieldStore:
    """The receptive fields of one RFWR model, stored as stacked arrays with spare capacity.

    Attribute ``name`` of :data:`_FIELD_ARRAYS` holds the first :attr:`size` RFs; the arrays
    grow by doubling when a field is added.
    """

    def __init__(self, n_in: int, n_out: int, n_reg: int, capacity: int = 16) -> None:
        self.size = 0
        self.n_in, self.n_out, self.n_reg = n_in, n_out, n_reg
        self._alloc(capacity)

    def _shapes(self) -> dict[str, tuple[int, ...]]:
        n, m, p = self.n_in, self.n_out, self.n_reg
        return {
            "centres": (n,),
            "M": (n, n),
            "D": (n, n),
            "alpha": (n, n),
            "log_alpha": (n, n),
            "meta_h": (n, n),
            "mean_x": (n,),
            "var_z": (m, p),
            "b0": (m,),
            "B": (m, p),
            "P": (m, p, p),
            "H": (m, p),
            "R": (m, p, p),
            "sum_w": (),
            "sum_e_cv2": (m,),
            "sum_e2": (),
            "n_data": (),
            "lam": (),
            "trust": (),
            "n_updates": (),
        }

    def _alloc(self, capacity: int) -> None:
        old = {name: getattr(self, name, None) for name in _FIELD_ARRAYS}
        for name, shape in self._shapes().items():
            dtype = bool if name == "trust" else (np.int64 if name == "n_updates" else float)
            arr = np.zeros((capacity, *shape), dtype=dtype)
            if old[name] is not None:
                arr[: self.size] = old[name][: self.size]
            setattr(self, name, arr)
        self.capacity = capacity

    def add(self, values: dict[str, np.ndarray]) -> None:
        """Append one RF; ``values`` maps every array name to the new RF's entry."""
        if self.size == self.capacity:
            self._alloc(2 * self.capacity)
        for name in _FIELD_ARRAYS:
            getattr(self, name)[self.size] = values[name]
        self.size += 1

    def delete(self, k: int) -> None:
        """Remove RF ``k``, keeping the order of the others."""
        for name in _FIELD_ARRAYS:
            arr = getattr(self, name)
            arr[k : self.size - 1] = arr[k + 1 : self.size]
        self.size -= 1

    def get(self, k: int) -> dict[str, np.ndarray]:
        """Return copies of every array of RF ``k``, by name."""
        return {name: np.copy(getattr(self, name)[k]) for name in _FIELD_ARRAYS}


# ---------------------------------------------------------------------------- pure numerics


def rf_activations(
    x: np.ndarray, centres: np.ndarray, M: np.ndarray, kernel: str = "gaussian"
) -> np.ndarray:
    """Return the activations of receptive fields at inputs ``x``.

    ``w = exp(-q/2)`` (Gaussian) or ``(1 - q/2)^2`` for ``q/2 <= 1``, else 0 (bisquare), with
    ``q = (x - c)^T D (x - c) = |M (x - c)|^2``.

    Parameters
    ----------
    x : array (N, n) or (n,)
        Normalised inputs.
    centres : array (K, n)
    M : array (K, n, n)
        Cholesky factors of the distance metrics.

    Returns
    -------
    array (N, K) (or (K,) for a single input)
    """
    x = np.asarray(x, float)
    diff = x[..., None, :] - centres  # (..., K, n)
    md = np.einsum("kij,...kj->...ki", M, diff)
    half_q = 0.5 * np.einsum("...ki,...ki->...k", md, md)
    if kernel == "gaussian":
        return np.exp(-half_q)
    return np.where(half_q <= 1.0, (1.0 - np.minimum(half_q, 1.0)) ** 2, 0.0)


def anneal_forgetting(lam, tau_lambda: float, lambda_final: float):
    """Return one step of the forgetting-factor schedule.

    ``lambda <- tau_l lambda + lambda_f (1 - tau_l)``, applied after each update of an RF.
    """
    return tau_lambda * lam + lambda_final * (1.0 - tau_lambda)


_anneal = jit(anneal_forgetting)


@jit
def metric_gradient(
    w: float,
    dx: np.ndarray,
    M: np.ndarray,
    D: np.ndarray,
    dj1_dw: float,
    d2j1_dw2: float,
    big_w: float,
    penalty: float,
    n_out: int,
    mask: np.ndarray,
    gaussian: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Return the gradient ``dJ/dM`` of one RF's penalised leave-one-out cost and its curvature.

    The diagonal second derivative comes with the gradient, as in ``dist_derivatives`` of the
    reference implementation, following Schaal and Atkeson (1998).

    ``dq/dM_nm = 2 (x - c)_m (M (x - c))_n``; ``dw/dM = -w/2 dq/dM`` (Gaussian) or
    ``-sqrt(w) dq/dM`` (bisquare); ``dJ2/dM = 4 (gamma/n_in) M D``;
    ``dJ/dM = dw/dM dJ1/dw / n_out + (w/W') dJ2/dM``. Second derivative, for meta learning:
    ``d2w/dM_nm^2 = (dw/dM_nm)^2/w - w (x - c)_m^2`` (bisquare
    ``(dw/dM)^2/(2w) - 2 sqrt(w) (x - c)_m^2``),
    ``d2J2/dM_nm^2 = 2 (gamma/n_in) (2 D_mm + 2 sum_i M_ni^2 + 2 M_nm^2)`` (diagonal metric:
    ``2 (gamma/n_in) (2 D_nn + 4 M_nn^2)``), and
    ``d2J/dM^2 = (d2w/dM^2 dJ1/dw + (dw/dM)^2 d2J1/dw^2) / n_out + (w/W') d2J2/dM^2``.
    Only the entries where ``mask`` holds (upper triangle, or diagonal) are non-zero.

    Parameters
    ----------
    w, dj1_dw, d2j1_dw2, big_w : float
        Activation, ``dJ1/dw``, ``d2J1/dw2`` and ``W' = lambda W + w``.
    dx : array (n,)
        ``x - c``.
    M, D : arrays (n, n)
    penalty : float
        ``gamma`` (divided by ``n_in`` here).
    """
    n = dx.shape[0]
    gamma = penalty / n
    diag = True
    for a in range(n):
        for b in range(n):
            if a != b and mask[a, b]:
                diag = False
    md = np.zeros(n)
    for a in range(n):
        for b in range(n):
            md[a] += M[a, b] * dx[b]
    grad = np.zeros((n, n))
    second = np.zeros((n, n))
    ratio = w / big_w
    for a in range(n):
        row = 0.0
        for i in range(n):
            row += M[a, i] * M[a, i]
        for b in range(n):
            if not mask[a, b]:
                continue
            dq = 2.0 * md[a] * dx[b]
            dw = -0.5 * w * dq if gaussian else -np.sqrt(w) * dq
            md_ab = 0.0
            for i in range(n):
                md_ab += M[a, i] * D[i, b]
            grad[a, b] = dw * dj1_dw / n_out + ratio * 4.0 * gamma * md_ab
            if gaussian:
                d2w = dw * dw / w - w * dx[b] * dx[b]
            else:
                d2w = dw * dw / (2.0 * w) - 2.0 * np.sqrt(w) * dx[b] * dx[b]
            if diag:
                d2j2 = 2.0 * gamma * (2.0 * D[b, b] + 4.0 * M[a, b] * M[a, b])
            else:
                d2j2 = 2.0 * gamma * (2.0 * D[b, b] + 2.0 * row + 2.0 * M[a, b] * M[a, b])
            second[a, b] = (d2w * dj1_dw + dw * dw * d2j1_dw2) / n_out + ratio * d2j2
    return grad, second


@jit
def _update_field(
    k, w, x, y, r, use_r, centres, M, D, alpha, log_alpha, meta_h, mean_x, var_z, b0, B, P, H, R,
    sum_w, sum_e_cv2, sum_e2, n_data, lam, trust, n_updates, mask, hp,
):  # fmt: skip
    """Update RF ``k`` (activation ``w``) with one normalised sample (Schaal & Atkeson 1998).

    In order: the weighted means; weighted RLS with forgetting (``e_cv`` before, ``e`` after the
    update); the VIF trustworthiness test; the distance-metric step with the transient multiplier,
    optional meta learning and the cautious halving of learning rates (skipped while every VIF
    exceeds 5); the statistics ``W`` and ``n_data``; the annealing of ``lambda``.
    ``hp`` packs the hyperparameters (see :func:`_hyper`).
    """
    n = x.shape[0]
    m = y.shape[0]
    p = B.shape[2]
    penalty, tau_lambda, lambda_final, n_reg = hp[0], hp[1], hp[2], hp[3]
    gaussian, update_d, meta, meta_rate = hp[4] > 0, hp[5] > 0, hp[6] > 0, hp[7]
    la = lam[k]
    wl = sum_w[k] * la
    den = wl + w
    # 1. weighted means
    for i in range(n):
        mean_x[k, i] = (wl * mean_x[k, i] + w * x[i]) / den
    if not use_r:
        for j in range(m):
            b0[k, j] = (wl * b0[k, j] + w * y[j]) / den
    # 2. weighted recursive least squares, one regression vector z_j per output
    z = np.zeros((m, p))
    pz = np.zeros((m, p))
    zpz = np.zeros(m)
    e_cv = np.zeros(m)
    e = np.zeros(m)
    vif_max = 0.0
    vif_min = np.inf
    for j in range(m):
        if use_r:
            z[j, 0] = r[j]
            yt = y[j]
        else:
            for i in range(n):
                z[j, i] = x[i] - mean_x[k, i]
            yt = y[j] - b0[k, j]
        old = np.zeros(p)
        pred = 0.0
        quad = 0.0
        for a in range(p):
            var_z[k, j, a] = (wl * var_z[k, j, a] + w * z[j, a] * z[j, a]) / den
            for b in range(p):
                old[a] += P[k, j, a, b] * z[j, b]
            pred += B[k, j, a] * z[j, a]
        for a in range(p):
            quad += z[j, a] * old[a]
        e_cv[j] = yt - pred
        gain = la / w + quad
        for a in range(p):
            for b in range(p):
                P[k, j, a, b] = (P[k, j, a, b] - old[a] * old[b] / gain) / la
        for a in range(p):
            acc = 0.0
            for b in range(p):
                acc += P[k, j, a, b] * z[j, b]
            pz[j, a] = acc
            zpz[j] += z[j, a] * acc
        pred = 0.0
        for a in range(p):
            B[k, j, a] += w * pz[j, a] * e_cv[j]
            pred += B[k, j, a] * z[j, a]
        e[j] = yt - pred
        # 3. variance inflation factors
        for a in range(p):
            vif = P[k, j, a, a] * var_z[k, j, a]
            vif_max = max(vif_max, vif)
            vif_min = min(vif_min, vif)
    if vif_max < 10.0 and n_data[k] > 2.0 * n_reg:
        trust[k] = True
    # 4. distance metric
    if update_d and vif_min <= 5.0:
        big_w = wl + w
        total_e = 0.0
        e_cv2 = 0.0
        e2 = 0.0
        for j in range(m):
            sum_e_cv2[k, j] = la * sum_e_cv2[k, j] + w * e_cv[j] * e_cv[j]
            total_e += sum_e_cv2[k, j]
            e_cv2 += e_cv[j] * e_cv[j]
            e2 += e[j] * e[j]
        sum_e2[k] = la * sum_e2[k] + w * e2
        tm = (sum_e2[k] / (total_e + 1e-10)) ** 4
        trace_h = 0.0
        trace_r = 0.0
        h_meta = 0.0
        e2_quad = 0.0
        for j in range(m):
            e2_quad += e[j] * e[j] * zpz[j]
            for a in range(p):
                t = pz[j, a] * e[j] * H[k, j, a]
                trace_h += t
                h_meta += t * (-1.0 / big_w - 2.0 * zpz[j])
                for b in range(p):
                    trace_r += pz[j, a] * pz[j, b] * R[k, j, a, b]
        dj1 = -total_e / big_w**2 + (e_cv2 - 2.0 * trace_h - 2.0 * trace_r) / big_w
        d2j1 = (
            -e_cv2 / big_w**2
            - 2.0 / big_w * h_meta
            + 2.0 / big_w * e2_quad
            - (e_cv2 - 2.0 * trace_h) / big_w**2
            + 2.0 * total_e / big_w**3
        )
        dx = x - centres[k]
        grad, second = metric_gradient(
            w, dx, M[k], D[k], dj1, d2j1, big_w, penalty, m, mask, gaussian
        )
        max_m = 0.0
        for a in range(n):
            for b in range(n):
                max_m = max(max_m, abs(M[k, a, b]))
        for a in range(n):
            for b in range(n):
                if not mask[a, b]:
                    continue
                if meta:
                    change = meta_rate * tm * grad[a, b] * meta_h[k, a, b]
                    change = min(max(change, -0.1), 0.1)
                    log_alpha[k, a, b] = min(max(log_alpha[k, a, b] - change, -10.0), 10.0)
                    alpha[k, a, b] = np.exp(log_alpha[k, a, b])
                    keep = max(0.0, 1.0 - alpha[k, a, b] * second[a, b] * tm)
                    meta_h[k, a, b] = meta_h[k, a, b] * keep - alpha[k, a, b] * grad[a, b] * tm
                step = alpha[k, a, b] * grad[a, b] * tm
                if step > 0.1 * max_m:
                    alpha[k, a, b] *= 0.5
                    step = 0.0
                M[k, a, b] -= step
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for i in range(n):
                    acc += M[k, i, a] * M[k, i, b]
                D[k, a, b] = acc
        for j in range(m):
            h = w * zpz[j]
            coef_h = w / (1.0 - h) * tm
            coef_r = w * w * e_cv[j] * e_cv[j] / (1.0 - h) * tm
            for a in range(p):
                H[k, j, a] = la * H[k, j, a] + coef_h * z[j, a] * e_cv[j]
                for b in range(p):
                    R[k, j, a, b] = la * R[k, j, a, b] + coef_r * z[j, a] * z[j, b]
    # 5. statistics, 6. annealing
    sum_w[k] = wl + w
    n_data[k] = n_data[k] * la + 1.0
    lam[k] = _anneal(la, tau_lambda, lambda_final)
    n_updates[k] += 1


@jit
def _update_all(
    x, y, r, use_r, size, centres, M, D, alpha, log_alpha, meta_h, mean_x, var_z, b0, B, P, H, R,
    sum_w, sum_e_cv2, sum_e2, n_data, lam, trust, n_updates, mask, hp, threshold,
):  # fmt: skip
    """Update every RF above ``threshold`` at ``x``.

    Returns the activations of the first ``size`` RFs at ``x`` (before any update) and the two
    largest activations with their indices.
    """
    n = x.shape[0]
    gaussian = hp[4] > 0
    w_max, w_second = 0.0, 0.0
    k_max, k_second = -1, -1
    for k in range(size):
        q = 0.0
        for a in range(n):
            acc = 0.0
            for b in range(n):
                acc += M[k, a, b] * (x[b] - centres[k, b])
            q += acc * acc
        if gaussian:
            w = np.exp(-0.5 * q)
        else:
            w = (1.0 - 0.5 * q) ** 2 if 0.5 * q <= 1.0 else 0.0
        if w > w_max:
            w_second, k_second = w_max, k_max
            w_max, k_max = w, k
        elif w > w_second:
            w_second, k_second = w, k
        if w > threshold:
            _update_field(
                k, w, x, y, r, use_r, centres, M, D, alpha, log_alpha, meta_h, mean_x, var_z, b0,
                B, P, H, R, sum_w, sum_e_cv2, sum_e2, n_data, lam, trust, n_updates, mask, hp,
            )  # fmt: skip
    return w_max, k_max, w_second, k_second


@jit
def _update_until_event(
    X, Y, R_in, use_r, start, size, centres, M, D, alpha, log_alpha, meta_h, mean_x, var_z, b0, B,
    P, H, R, sum_w, sum_e_cv2, sum_e2, n_data, lam, trust, n_updates, mask, hp, threshold, w_gen,
    w_prune,
):  # fmt: skip
    """Update with samples ``start, start + 1, ...`` until one calls for adding or pruning an RF.

    Returns the index of that sample (``len(X)`` if none) and its two largest activations with
    their RF indices; the caller adds or prunes and resumes after it.
    """
    for i in range(start, X.shape[0]):
        w_max, k_max, w_second, k_second = _update_all(
            X[i], Y[i], R_in[i], use_r, size, centres, M, D, alpha, log_alpha, meta_h, mean_x,
            var_z, b0, B, P, H, R, sum_w, sum_e_cv2, sum_e2, n_data, lam, trust, n_updates, mask,
            hp, threshold,
        )  # fmt: skip
        if w_max <= w_gen or w_second > w_prune:
            return i, w_max, k_max, w_second, k_second
    return X.shape[0], 0.0, -1, 0.0, -1


def compile_kernels() -> None:
    """Compile the per-sample update kernels (or load them from the cache) now.

    A learner fed in a control loop (:class:`dmpkit.primitives.streaming.StreamingDMP`) calls
    this before its first sample, so no compilation lands inside a tick. Without numba it does
    nothing.
    """

    def arguments():
        prm = RFWR()._make_params(1, 1, False)
        st = FieldStore(1, 1, prm.n_reg)
        x = np.zeros((1, 1))
        return (
            x, x, x, False, 0, 0, st.centres, st.M, st.D, st.alpha, st.log_alpha, st.meta_h,
            st.mean_x, st.var_z, st.b0, st.B, st.P, st.H, st.R, st.sum_w, st.sum_e_cv2,
            st.sum_e2, st.n_data, st.lam, st.trust, st.n_updates, prm.metric_mask, prm.hyper,
            float(prm.update_threshold), float(prm.w_gen), float(prm.w_prune),
        )  # fmt: skip

    warm(_update_until_event, arguments)


def _hyper(prm: RFWRParams) -> np.ndarray:
    """Hyperparameters of the update kernel packed in one float array."""
    return np.array(
        [
            prm.penalty,
            prm.tau_lambda,
            prm.lambda_final,
            float(prm.n_reg),
            1.0 if prm.kernel == "gaussian" else 0.0,
            1.0 if prm.update_D else 0.0,
            1.0 if prm.meta else 0.0,
            prm.meta_rate,
        ]
    )


def new_field(
    x: np.ndarray, y: np.ndarray, prm: RFWRParams, template: dict[str, np.ndarray] | None
) -> dict[str, np.ndarray]:
    """Return a fresh RF centred on ``x``.

    Metric and learning rates from ``template`` (a trustworthy neighbour) or the initial values; ``P
    = init_P I``, ``B = 0``, ``b0 = y``, empty traces, ``lambda = lambda_init``.
    """
    m, p = prm.n_out, prm.n_reg
    if template is None:
        M, D, alpha = prm.init_M.copy(), prm.init_D.copy(), prm.init_alpha.copy()
    else:
        M, D, alpha = template["M"], template["D"], template["alpha"]
    return {
        "centres": x.copy(),
        "M": M,
        "D": D,
        "alpha": alpha,
        "log_alpha": np.log(alpha + 1e-10),
        "meta_h": np.zeros_like(alpha),
        "mean_x": x.copy(),
        "var_z": np.zeros((m, p)),
        "b0": np.zeros(m) if prm.regressor_model else y.copy(),
        "B": np.zeros((m, p)),
        "P": np.broadcast_to(prm.init_P * np.eye(p), (m, p, p)).copy(),
        "H": np.zeros((m, p)),
        "R": np.zeros((m, p, p)),
        "sum_w": 0.0,
        "sum_e_cv2": np.zeros(m),
        "sum_e2": 0.0,
        "n_data": 0.0,
        "lam": prm.lambda_init,
        "trust": False,
        "n_updates": 0,
    }


def rfwr_step(
    store: FieldStore, x: np.ndarray, y: np.ndarray, r: np.ndarray | None, prm: RFWRParams
) -> tuple[str | None, float]:
    """Update the model with one normalised sample ``(x, y)`` (regressor ``r``).

    Every RF with activation above ``update_threshold`` is updated; then an RF is added at ``x``
    if no activation exceeds ``w_gen``, or, if the two largest activations both exceed
    ``w_prune``, the narrower of the two (larger sum of ``D`` entries) is deleted. Activations
    are those before the update, as in the reference implementation.

    Returns
    -------
    event : {"add", "prune", None}
        What happened to the set of RFs.
    w_max : float
        The largest activation.
    """
    rows = (x[None, :], y[None, :], (y if r is None else r)[None, :])
    index, w_max, k_max, w_second, k_second = _run_kernel(store, rows, r is not None, 0, prm)
    if index == 1:
        return None, w_max
    return _add_or_prune(store, x, y, prm, w_max, k_max, w_second, k_second), w_max


def rfwr_stream(
    store: FieldStore, X: np.ndarray, Y: np.ndarray, R: np.ndarray | None, prm: RFWRParams
) -> tuple[int, int]:
    """:func:`rfwr_step` for every row of ``X`` (N, n), ``Y`` (N, m), ``R`` (N, m) in order.

    Samples are processed inside the compiled kernel until one needs an RF added or pruned,
    which is done here before resuming. Returns the numbers of RFs added and pruned.
    """
    use_r = R is not None
    rows = (X, Y, R if use_r else Y)
    added = pruned = 0
    start = 0
    while start < X.shape[0]:
        index, w_max, k_max, w_second, k_second = _run_kernel(store, rows, use_r, start, prm)
        if index == X.shape[0]:
            break
        event = _add_or_prune(store, X[index], Y[index], prm, w_max, k_max, w_second, k_second)
        added += event == "add"
        pruned += event == "prune"
        start = index + 1
    return added, pruned


def _run_kernel(store: FieldStore, rows, use_r: bool, start: int, prm: RFWRParams):
    st = store
    X, Y, R = rows
    return _update_until_event(
        X, Y, R, use_r, start, st.size, st.centres, st.M, st.D, st.alpha, st.log_alpha, st.meta_h,
        st.mean_x, st.var_z, st.b0, st.B, st.P, st.H, st.R, st.sum_w, st.sum_e_cv2, st.sum_e2,
        st.n_data, st.lam, st.trust, st.n_updates, prm.metric_mask, prm.hyper,
        prm.update_threshold, prm.w_gen, prm.w_prune,
    )  # fmt: skip


def _add_or_prune(store, x, y, prm, w_max, k_max, w_second, k_second) -> str:
    """Add an RF at ``x`` or prune the narrower of the two most active RFs.

    A new RF copies a trustworthy neighbour's metric when one is active above ``0.1 w_gen``.
    """
    if w_max <= prm.w_gen:
        template = None
        if k_max >= 0 and w_max > 0.1 * prm.w_gen and store.trust[k_max]:
            template = store.get(k_max)
        store.add(new_field(x, y, prm, template))
        return "add"
    narrower = k_max if store.D[k_max].sum() > store.D[k_second].sum() else k_second
    store.delete(narrower)
    return "prune"


def rfwr_predict(
    store: FieldStore,
    x: np.ndarray,
    r: np.ndarray | None,
    prm: RFWRParams,
    cutoff: float,
    *,
    return_confidence: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Predictions for normalised inputs ``x`` (N, n).

    The activation-weighted mean of the trustworthy local models with ``w > cutoff``, 0
    where none qualifies.

    The confidence, when asked for, is the standard deviation of the mixture of the local
    predictive distributions, each with the variance ``sum_e_cv2 / W`` of its leave-one-out
    errors: ``sqrt(sum_k w_k (sigma_k^2 + y_k^2) / sum_k w_k - y_hat^2)`` [D].
    """
    K = store.size
    keep = np.flatnonzero(store.trust[:K])
    n_out = prm.n_out
    if keep.size == 0:
        zeros = np.zeros((x.shape[0], n_out))
        return zeros, (np.full_like(zeros, np.inf) if return_confidence else None)
    w = rf_activations(x, store.centres[keep], store.M[keep], prm.kernel)
    w = np.where(w > cutoff, w, 0.0)
    if prm.regressor_model:
        local = store.B[keep][None, :, :, 0] * r[:, None, :]  # (N, K, m)
    else:
        dxm = x[:, None, :] - store.mean_x[keep][None]
        local = np.einsum("kmp,nkp->nkm", store.B[keep], dxm) + store.b0[keep][None]
    total = w.sum(axis=1)
    safe = np.where(total > 0, total, 1.0)
    pred = np.einsum("nk,nkm->nm", w, local) / safe[:, None]
    pred = np.where(total[:, None] > 0, pred, 0.0)
    if not return_confidence:
        return pred, None
    sw = store.sum_w[keep]
    sigma2 = store.sum_e_cv2[keep] / np.where(sw > 0, sw, 1.0)[:, None]
    second = np.einsum("nk,nkm->nm", w, local**2 + sigma2[None]) / safe[:, None]
    conf = np.sqrt(np.maximum(second - pred**2, 0.0))
    conf = np.where(total[:, None] > 0, conf, np.inf)
    return pred, conf


# ---------------------------------------------------------------------------- estimator


class RFWR(ParamsMixin):
    r"""Receptive Field Weighted Regression (Schaal & Atkeson 1998), an incremental learner.

    Each receptive field :math:`k` weighs an input by its activation and predicts with its own
    local linear model; the prediction is their activation-weighted mean,

    .. math::

        w_k = \exp\left(-\tfrac12 (x - c_k)^T D_k (x - c_k)\right), \qquad
        \hat y = \frac{\sum_k w_k\, (B_k^T (x - \bar x_k) + b_{0,k})}{\sum_k w_k},

    each local model fitted by weighted recursive least squares with forgetting and each
    distance metric :math:`D_k = M_k^T M_k` by gradient descent on a penalised leave-one-out
    cost.

    Defaults are those of Schaal's reference implementation (``rfwr.m``, 2002) of Schaal and
    Atkeson (1998).

    Parameters
    ----------
    w_gen : float
        A new RF is created at a sample where no RF is active more than this (0.1).
    w_prune : float
        When two RFs are both active more than this at a sample, the narrower one is removed (0.9).
    init_D : float, array (n,) or (n, n)
        Initial distance metric, a multiple of the identity for a scalar (25, for inputs in about
        [-1, 1] after normalisation).
    init_alpha : float
        Initial learning rate of every metric element (250, the "safe learning rate" of the
        reference implementation's test script).
    penalty : float
        Smoothness penalty ``gamma`` on the distance metric, divided by the input dimension (1e-7,
        the reference implementation's test value).
    lambda_init, lambda_final, tau_lambda : float
        Forgetting factor schedule ``lambda <- tau lambda + lambda_final (1 - tau)`` from
        ``lambda_init`` (0.999, 0.9999, 0.99999).
    init_P : float
        Initial inverse covariance of the RLS, ``init_P * I`` (1e10).
    update_threshold : float
        RFs with activation at most this are not updated (0.001).
    cutoff : float
        RFs with activation at most this do not contribute to predictions (0.001).
    diag_only : bool
        Learn only the diagonal of the metric (False: the full upper-triangular factor).
    kernel : {"gaussian", "bisquare"}
    update_D : bool
        Adapt the distance metrics (True); False keeps every RF at its initial metric.
    meta : bool
        Adapt the learning rates by second-order meta learning (IDBD; off, as in
        the reference implementation). Faster, and by that code's own note numerically more
        delicate.
    meta_rate : float
        Meta learning rate (250).
    norm_in, norm_out : float or array, optional
        Inputs and outputs are divided by these before learning (default 1; for an output whose
        first batch is larger than 1e100 or smaller than 1e-100 in magnitude, where squares and
        products of the statistics would overflow or underflow, the default is that batch's
        largest magnitude, so ``fit(X, 1e300 * y)`` learns ``1e300`` times ``fit(X, y)``).

    Attributes
    ----------
    n_receptive_fields_ : int
    centres_ : array (K, n)
        Centres, in the user's input units.
    distance_metrics_ : array (K, n, n)
        Metrics ``D`` in the user's input units: ``w = exp(-1/2 (x - c)^T D (x - c))``.
    trustworthy_ : array (K,) of bool
    n_features_in_, n_outputs_ : int
    n_samples_seen_ : int
    n_added_, n_pruned_ : int
    uses_regressor_ : bool
        Whether the local models are ``slope * regressor`` (see :meth:`partial_fit`).
    """

    def __init__(
        self,
        *,
        w_gen: float = 0.1,
        w_prune: float = 0.9,
        init_D: float | np.ndarray = 25.0,
        init_alpha: float = 250.0,
        penalty: float = 1e-7,
        lambda_init: float = 0.999,
        lambda_final: float = 0.9999,
        tau_lambda: float = 0.99999,
        init_P: float = 1e10,
        update_threshold: float = 0.001,
        cutoff: float = 0.001,
        diag_only: bool = False,
        kernel: str = "gaussian",
        update_D: bool = True,
        meta: bool = False,
        meta_rate: float = 250.0,
        norm_in: float | np.ndarray | None = None,
        norm_out: float | np.ndarray | None = None,
    ) -> None:
        self.w_gen = w_gen
        self.w_prune = w_prune
        self.init_D = init_D
        self.init_alpha = init_alpha
        self.penalty = penalty
        self.lambda_init = lambda_init
        self.lambda_final = lambda_final
        self.tau_lambda = tau_lambda
        self.init_P = init_P
        self.update_threshold = update_threshold
        self.cutoff = cutoff
        self.diag_only = diag_only
        self.kernel = kernel
        self.update_D = update_D
        self.meta = meta
        self.meta_rate = meta_rate
        self.norm_in = norm_in
        self.norm_out = norm_out

    # ------------------------------------------------------------------ configuration
    def _make_params(self, n_in: int, n_out: int, regressor_model: bool) -> RFWRParams:
        w_gen = positive_float(self.w_gen, "w_gen")
        w_prune = positive_float(self.w_prune, "w_prune")
        if not w_gen < 1.0 or not w_prune <= 1.0 or w_prune <= w_gen:
            raise ValueError(
                f"w_gen and w_prune must satisfy 0 < w_gen < w_prune <= 1, got {w_gen}, {w_prune}"
            )
        for name in ("lambda_init", "lambda_final", "tau_lambda"):
            value = positive_float(getattr(self, name), name)
            if value > 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {value}")
        init_D = _metric(self.init_D, n_in)
        try:
            init_M = np.linalg.cholesky(init_D).T
        except np.linalg.LinAlgError as exc:
            raise ValueError("init_D must be symmetric positive definite") from exc
        if self.diag_only:
            init_M = np.diag(np.sqrt(np.diag(init_D)))
            init_D = init_M.T @ init_M
        alpha = positive_float(self.init_alpha, "init_alpha")
        if not isinstance(self.diag_only, (bool, np.bool_)):
            raise TypeError(f"diag_only must be a bool, got {type(self.diag_only).__name__}")
        if not isinstance(self.update_D, (bool, np.bool_)):
            raise TypeError(f"update_D must be a bool, got {type(self.update_D).__name__}")
        return RFWRParams(
            n_in=n_in,
            n_out=n_out,
            n_reg=1 if regressor_model else n_in,
            regressor_model=regressor_model,
            w_gen=w_gen,
            w_prune=w_prune,
            init_D=init_D,
            init_M=init_M,
            init_alpha=np.full((n_in, n_in), alpha),
            penalty=positive_float(self.penalty, "penalty", allow_zero=True),
            lambda_init=float(self.lambda_init),
            lambda_final=float(self.lambda_final),
            tau_lambda=float(self.tau_lambda),
            init_P=positive_float(self.init_P, "init_P"),
            update_threshold=positive_float(self.update_threshold, "update_threshold"),
            diag_only=bool(self.diag_only),
            kernel=choice(self.kernel, "kernel", KERNELS),
            update_D=bool(self.update_D),
            meta=bool(self.meta),
            meta_rate=positive_float(self.meta_rate, "meta_rate"),
            norm_in=_norm(self.norm_in, "norm_in", n_in),
            norm_out=_norm(self.norm_out, "norm_out", n_out),
        )

    def _check_data(self, X, y, regressor):
        X = as_float_array(X, "X", ndim=(1, 2))
        y = as_float_array(y, "y", ndim=(0, 1, 2))
        fitted = hasattr(self, "params_")
        single = X.ndim == 1
        if single:
            X = X[None, :]
        if X.shape[0] == 0 or X.shape[1] == 0:
            raise ValueError("X is an empty batch: it must hold at least one sample")
        n = X.shape[0]
        y = _rows(y, "y", single, n)
        if regressor is not None:
            regressor = _rows(
                as_float_array(regressor, "regressor", ndim=(0, 1, 2)), "regressor", single, n
            )
            if regressor.shape[1] == 1:
                regressor = np.broadcast_to(regressor, y.shape)
            if regressor.shape != y.shape:
                raise ValueError(
                    f"regressor must have one value per sample and output, shape {y.shape}, "
                    f"got {regressor.shape}"
                )
        if fitted:
            p = self.params_
            if X.shape[1] != p.n_in:
                raise ValueError(f"X must have {p.n_in} feature(s), got shape {X.shape}")
            if y.shape[1] != p.n_out:
                raise ValueError(f"y must have {p.n_out} output(s), got shape {y.shape}")
            if (regressor is not None) != p.regressor_model:
                want = "with" if p.regressor_model else "without"
                raise ValueError(f"this RFWR was trained {want} a regressor; pass it consistently")
        return X, y, regressor

    # ------------------------------------------------------------------ learning
    def partial_fit(
        self, X: np.ndarray, y: np.ndarray, regressor: np.ndarray | None = None
    ) -> RFWR:
        """Update the model with samples, one after the other, in the given order.

        Parameters
        ----------
        X : array (N, n) or (n,)
            Inputs (a 1-D array is one sample, or N scalar samples for a 1-input model already
            fitted).
        y : array (N, m), (N,) or scalar
        regressor : array (N, m), (N,) or scalar, optional
            If given, the local models are ``y_j = b_j * regressor_j`` (no centring, no
            offset); must then be given at every call and at prediction.

        Returns
        -------
        self
        """
        X, y, regressor = self._check_data(X, y, regressor)
        if not hasattr(self, "params_"):
            self.params_ = self._make_params(X.shape[1], y.shape[1], regressor is not None)
            if self.norm_out is None:
                scale = np.max(np.abs(y), axis=0)
                extreme = (scale > 1e100) | ((scale > 0) & (scale < 1e-100))
                self.params_.norm_out = np.where(extreme, scale, self.params_.norm_out)
            self.store_ = FieldStore(X.shape[1], y.shape[1], self.params_.n_reg)
            self.n_samples_seen_ = 0
            self.n_added_ = 0
            self.n_pruned_ = 0
        p = self.params_
        xn = np.ascontiguousarray(X / p.norm_in)
        yn = np.ascontiguousarray(y / p.norm_out)
        r = None if regressor is None else np.ascontiguousarray(regressor, dtype=float)
        added, pruned = rfwr_stream(self.store_, xn, yn, r, p)
        self.n_added_ += added
        self.n_pruned_ += pruned
        self.n_samples_seen_ += xn.shape[0]
        return self

    def fit(
        self,
        X: np.ndarray,
        y: np.ndarray,
        regressor: np.ndarray | None = None,
        *,
        epochs: int = 20,
        random_state: int | np.random.Generator | None = None,
    ) -> RFWR:
        """Learn from scratch: ``epochs`` passes over the data, each in a fresh random order."""
        epochs = positive_int(epochs, "epochs")
        # Check the data and the hyperparameters before the fitted state is dropped: a refused
        # call leaves a fitted model as it was.
        fitted = {k: self.__dict__.pop(k) for k in ("params_", "store_") if k in self.__dict__}
        try:
            X, y, regressor = self._check_data(X, y, regressor)
            self._make_params(X.shape[1], y.shape[1], regressor is not None)
        except BaseException:
            self.__dict__.update(fitted)
            raise
        rng = np.random.default_rng(random_state)
        for _ in range(epochs):
            order = rng.permutation(X.shape[0])
            self.partial_fit(X[order], y[order], None if regressor is None else regressor[order])
        return self

    # ------------------------------------------------------------------ prediction
    def predict(
        self,
        X: np.ndarray,
        regressor: np.ndarray | None = None,
        *,
        return_confidence: bool = False,
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Predict at inputs ``X`` (N, n) or one input (n,).

        Returns an array (N, m) (or (m,) for a single input), and with ``return_confidence``
        also the confidence (standard deviation, same shape; ``inf`` where no trustworthy RF is
        active).
        """
        if not hasattr(self, "params_"):
            raise ValueError("this RFWR has seen no data yet: call fit or partial_fit first")
        p = self.params_
        X_arr = as_float_array(X, "X", ndim=(1, 2))
        single = X_arr.ndim == 1
        if single:
            X_arr = X_arr[None, :]
        if X_arr.shape[0] == 0:
            raise ValueError("X is an empty batch: it must hold at least one sample")
        if X_arr.shape[1] != p.n_in:
            raise ValueError(f"X must have {p.n_in} feature(s), got shape {X_arr.shape}")
        if p.regressor_model:
            if regressor is None:
                raise ValueError("regressor is required: this RFWR was trained with one")
            r = _rows(
                as_float_array(regressor, "regressor", ndim=(0, 1, 2)),
                "regressor",
                single,
                X_arr.shape[0],
            )
            if r.shape[1] not in (1, p.n_out):
                raise ValueError(f"regressor must have {p.n_out} column(s), got shape {r.shape}")
            r = np.broadcast_to(r, (X_arr.shape[0], p.n_out))
        elif regressor is not None:
            raise ValueError("regressor must be None: this RFWR was trained without one")
        else:
            r = None
        pred, conf = rfwr_predict(
            self.store_,
            X_arr / p.norm_in,
            r,
            p,
            positive_float(self.cutoff, "cutoff", allow_zero=True),
            return_confidence=return_confidence,
        )
        pred = pred * p.norm_out
        if single:
            pred = pred[0]
        if not return_confidence:
            return pred
        conf = conf * p.norm_out
        return pred, (conf[0] if single else conf)

    # ------------------------------------------------------------------ learned state
    def _fitted_store(self) -> FieldStore:
        if not hasattr(self, "store_"):
            raise ValueError("this RFWR has seen no data yet: call fit or partial_fit first")
        return self.store_

    @property
    def n_receptive_fields_(self) -> int:
        """Number of receptive fields."""
        return self._fitted_store().size

    @property
    def n_features_in_(self) -> int:
        """Number of inputs."""
        self._fitted_store()
        return self.params_.n_in

    @property
    def n_outputs_(self) -> int:
        """Number of outputs."""
        self._fitted_store()
        return self.params_.n_out

    @property
    def uses_regressor_(self) -> bool:
        """Whether the local models are regressor models ``y_j = b_j r_j``."""
        self._fitted_store()
        return self.params_.regressor_model

    @property
    def centres_(self) -> np.ndarray:
        """Centres of the receptive fields in user units, (K, n)."""
        st = self._fitted_store()
        return st.centres[: st.size] * self.params_.norm_in

    @property
    def distance_metrics_(self) -> np.ndarray:
        """Distance metrics ``D_k`` in user units, (K, n, n)."""
        st = self._fitted_store()
        scale = 1.0 / self.params_.norm_in
        return st.D[: st.size] * scale[:, None] * scale[None, :]

    @property
    def trustworthy_(self) -> np.ndarray:
        """Whether each receptive field has passed the trustworthiness test, (K,)."""
        st = self._fitted_store()
        return st.trust[: st.size].copy()

    @property
    def slopes_(self) -> np.ndarray:
        """Local slopes in user units: (K, m, p), for the regressor model ``y_j = b_j r_j``."""
        st = self._fitted_store()
        p = self.params_
        slopes = st.B[: st.size] * p.norm_out[None, :, None]
        if not p.regressor_model:
            slopes = slopes / p.norm_in[None, None, :]
        return slopes

    @property
    def forgetting_factors_(self) -> np.ndarray:
        """Current forgetting factor ``lambda`` of each receptive field, (K,)."""
        st = self._fitted_store()
        return st.lam[: st.size].copy()

    @property
    def n_data_(self) -> np.ndarray:
        """Effective number of samples each receptive field has seen, (K,)."""
        st = self._fitted_store()
        return st.n_data[: st.size].copy()


def _rows(arr: np.ndarray, name: str, single: bool, n: int) -> np.ndarray:
    """Reshape targets or regressors to (N, m).

    One sample takes a scalar or (m,), a batch (N,) or (N, m).
    """
    if single:
        if arr.ndim > 1:
            raise ValueError(f"{name} for a single sample must be a scalar or 1-D, got {arr.shape}")
        out = arr.reshape(1, -1)
    else:
        if arr.ndim == 0:
            raise ValueError(f"{name} must have one row per sample ({n}), got a scalar")
        out = arr[:, None] if arr.ndim == 1 else arr
    if out.shape[0] != n:
        raise ValueError(f"{name} must have one row per sample of X ({n}), got shape {arr.shape}")
    if out.shape[1] == 0:
        raise ValueError(f"{name} must have at least one output, got shape {arr.shape}")
    return out


def _metric(value, n: int) -> np.ndarray:
    arr = as_float_array(value, "init_D", ndim=(0, 1, 2))
    if arr.ndim == 0:
        arr = positive_float(float(arr), "init_D") * np.eye(n)
    elif arr.ndim == 1:
        if arr.shape != (n,) or np.any(arr <= 0):
            raise ValueError(f"init_D as a vector must have {n} positive entries, got {arr}")
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise ValueError(f"init_D must be ({n}, {n}), got shape {arr.shape}")
    return arr.copy()


def _norm(value, name: str, size: int) -> np.ndarray:
    if value is None:
        return np.ones(size)
    arr = np.atleast_1d(as_float_array(value, name, ndim=(0, 1)))
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.shape != (size,) or np.any(arr <= 0):
        raise ValueError(f"{name} must be positive, one value per dimension ({size}), got {arr}")
    return arr


# ---------------------------------------------------------------------------- DMP learner


def fit_forcing_rfwr(
    s: np.ndarray,
    xi: np.ndarray,
    target: np.ndarray,
    *,
    epochs: int = 2,
    random_state: int | np.random.Generator | None = 0,
    **rfwr_params,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Learn a DMP forcing term with RFWR; return it as a normalised Gaussian basis.

    One RFWR model with input the phase ``s`` learns all DOF at once: the receptive fields are
    shared, and each field's local model of DOF ``j`` is ``target_j ~ b_kj xi_j`` (slope times
    the regressor, no offset). The learned model is exactly the forcing term of Schaal (2006),
    Eq. 6, in the form :class:`~dmpkit.primitives.discrete.DiscreteDMP` evaluates,

        forcing_j(s) = xi_j * sum_k psi_k(s) w_jk / sum_k psi_k(s),
        psi_k(s) = exp(-h_k (s - c_k)^2),   h_k = D_k / 2,   w_jk = b_kj,

    over the trustworthy fields (RFWR's own prediction, without its activation cutoff).

    Parameters
    ----------
    s : array (T,)
        Phase of every regression row (rows of several demonstrations stacked).
    xi : array (T, D)
        Regressor: gate times amplitude of the formulation.
    target : array (T, D)
        Forcing target minus the formulation's offset.
    epochs : int
        Passes over the rows, each in a fresh random order (2).
    random_state : int or Generator, optional
        Seed of the orders (0: reproducible).
    **rfwr_params
        Hyperparameters of :class:`RFWR`. Defaults here differ from the general ones where the phase
        needs it: ``init_D=3e5`` (initial fields of standard deviation 0.0018 in ``s``, as narrow as
        50 time-equidistant kernels near the end of the movement), ``w_gen=0.3`` (more overlap),
        ``init_alpha=1`` and ``norm_out`` the targets' standard deviations. On recorded
        demonstrations (LASA) the leave-one-out cost, fed by noisy accelerations, widens the fields
        and costs reproduction accuracy, so the metric is adapted slowly; the penalty stays at the
        small test value of the reference implementation (a larger one widens the fields further).

    Returns
    -------
    centres : array (K,)
    widths : array (K,)
        ``h_k``.
    weights : array (D, K)
    """
    s = as_float_array(s, "s", ndim=1)
    xi = as_float_array(xi, "xi", ndim=(1, 2))
    target = as_float_array(target, "target", ndim=(1, 2))
    if xi.ndim == 1:
        xi = xi[:, None]
    if target.ndim == 1:
        target = target[:, None]
    if s.size == 0:
        raise ValueError("s must hold at least one row, got an empty array")
    if xi.shape[0] != s.size or target.shape != xi.shape:
        raise ValueError(
            f"xi and target must both have shape (len(s), D) = ({s.size}, D), got {xi.shape} "
            f"and {target.shape}"
        )
    params = {"init_D": 3e5, "init_alpha": 1.0, "w_gen": 0.3}
    scale = np.std(target, axis=0)
    params["norm_out"] = np.where(scale > 0, scale, 1.0)
    params.update(rfwr_params)
    model = RFWR(**params).fit(s[:, None], target, xi, epochs=epochs, random_state=random_state)
    keep = model.trustworthy_
    if not np.any(keep):
        raise ValueError(
            "RFWR found no trustworthy receptive field: give more rows, more epochs or a wider "
            "init_D"
        )
    centres = model.centres_[keep, 0]
    widths = 0.5 * model.distance_metrics_[keep, 0, 0]
    weights = model.slopes_[keep, :, 0].T
    order = np.argsort(centres)
    return centres[order], widths[order], weights[:, order]
