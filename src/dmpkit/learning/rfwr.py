"""Receptive Field Weighted Regression (Schaal & Atkeson 1998), incremental and pure numpy.

RFWR approximates a function by a growing set of receptive fields (RFs). Each RF ``k`` has a
centre ``c_k``, fixed at creation, a distance metric ``D_k = M_k^T M_k`` learned by gradient
descent on a leave-one-out cost, and a local linear model fitted by weighted recursive least
squares. Prediction is the activation-weighted mean of the local models (SPEC 3.1):

    w_k = exp(-1/2 (x - c_k)^T D_k (x - c_k)),     y_hat = sum_k w_k y_k(x) / sum_k w_k.

Two kinds of local model are supported:

* **affine** (the default, SPEC 3.1): ``y_k = B_k^T (x - xbar_k) + b0_k``;
* **regressor** (SPEC 1.2, "slope times v"): when ``partial_fit`` is given ``regressor=r`` with
  one scalar per output, each output ``j`` of each RF is ``y_kj = b_kj r_j``: no centring, no
  offset. Activations still use ``x``. This keeps the form of the paper's Eq. 6 when RFWR learns a
  DMP forcing term (input the phase, regressor the gate times the amplitude).

Both are one computation: output ``j`` of an RF regresses ``y_j`` on its own regression vector
``z_j`` (``x - xbar`` for every output in the affine model, the scalar ``r_j`` in the regressor
model), with its own inverse covariance ``P_j``. In the affine case all ``P_j`` are equal and the
rules reduce exactly to RFWR02's shared ``P``.

The functions of this module are the numerics; :class:`RFWR` is a thin scikit-learn-style handle.
:func:`fit_forcing_rfwr` turns RFWR into a DMP learner with the output form of
:func:`dmpkit.learning.lwr.fit_lwr`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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

    def __post_init__(self) -> None:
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
        return {name: np.copy(getattr(self, name)[k]) for name in _FIELD_ARRAYS}


# ---------------------------------------------------------------------------- pure numerics


def rf_activations(
    x: np.ndarray, centres: np.ndarray, M: np.ndarray, kernel: str = "gaussian"
) -> np.ndarray:
    """Activations of receptive fields at inputs ``x`` (SPEC 3.1).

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


def anneal_forgetting(lam: np.ndarray, tau_lambda: float, lambda_final: float) -> np.ndarray:
    """One step of the forgetting-factor schedule ``lambda <- tau_l lambda + lambda_f (1 - tau_l)``
    (SPEC 3.2 step 6)."""
    return tau_lambda * lam + lambda_final * (1.0 - tau_lambda)


def metric_gradient(
    w: np.ndarray,
    dx: np.ndarray,
    M: np.ndarray,
    D: np.ndarray,
    dj1_dw: np.ndarray,
    big_w: np.ndarray,
    penalty: float,
    n_out: int,
    mask: np.ndarray,
    kernel: str = "gaussian",
    d2j1_dw2: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Gradient ``dJ/dM`` of the penalised leave-one-out cost for a batch of RFs (SPEC 3.3).

    ``dq/dM_nm = 2 (x - c)_m (M (x - c))_n``; ``dw/dM = -w/2 dq/dM`` (Gaussian) or
    ``-sqrt(w) dq/dM`` (bisquare); ``dJ2/dM = 4 (gamma/n_in) M D``;
    ``dJ/dM = dw/dM dJ1/dw / n_out + (w/W') dJ2/dM``, restricted to ``mask`` (the upper triangle,
    or the diagonal with ``diag_only``).

    With ``d2j1_dw2`` also the diagonal second derivative ``d2J/dM2`` used by meta learning
    (RFWR02 ``dist_derivatives``): ``d2w/dM_nm^2 = (dw/dM_nm)^2/w - w (x - c)_m^2`` (Gaussian;
    bisquare ``(dw/dM)^2/(2w) - 2 sqrt(w) (x - c)_m^2``) and
    ``d2J2/dM_nm^2 = 2 (gamma/n_in) (2 D_mm + 2 sum_i M_ni^2 + 2 M_nm^2)`` (diagonal metric:
    ``2 (gamma/n_in) (2 D_nn + 4 M_nn^2)``).

    Parameters
    ----------
    w, dj1_dw, big_w : arrays (A,)
        Activations, ``dJ1/dw`` and ``W' = lambda W + w``.
    dx : array (A, n)
        ``x - c``.
    M, D : arrays (A, n, n)
    penalty : float
        ``gamma`` (divided by ``n_in`` here).

    Returns
    -------
    grad : array (A, n, n)
    second : array (A, n, n) or None
    """
    n_in = dx.shape[1]
    gamma = penalty / n_in
    md = np.einsum("aij,aj->ai", M, dx)
    dq = 2.0 * md[:, :, None] * dx[:, None, :]
    sw = w[:, None, None]
    dw_dm = (-0.5 * sw if kernel == "gaussian" else -np.sqrt(sw)) * dq
    dj2_dm = 4.0 * gamma * (M @ D)
    ratio = (w / big_w)[:, None, None]
    grad = np.where(mask, dw_dm * (dj1_dw / n_out)[:, None, None] + ratio * dj2_dm, 0.0)
    if d2j1_dw2 is None:
        return grad, None
    dx2 = (dx * dx)[:, None, :]
    if kernel == "gaussian":
        d2w = dw_dm**2 / sw - sw * dx2
    else:
        d2w = dw_dm**2 / (2.0 * sw) - 2.0 * np.sqrt(sw) * dx2
    d_mm = np.diagonal(D, axis1=1, axis2=2)[:, None, :]
    if mask.all() or not np.array_equal(mask, np.eye(n_in, dtype=bool)):
        rows = np.sum(np.triu(M) ** 2, axis=2)[:, :, None]
        d2j2 = 2.0 * gamma * (2.0 * d_mm + 2.0 * rows + 2.0 * M**2)
    else:
        d2j2 = 2.0 * gamma * (2.0 * d_mm + 4.0 * M**2)
    second = (d2w * dj1_dw[:, None, None] + dw_dm**2 * d2j1_dw2[:, None, None]) / n_out
    second = np.where(mask, second + ratio * d2j2, 0.0)
    return grad, second


def meta_step(
    log_alpha: np.ndarray,
    meta_h: np.ndarray,
    grad: np.ndarray,
    second: np.ndarray,
    tm: np.ndarray,
    meta_rate: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Second-order adaptation of the learning rates (IDBD on ``b = log alpha``, SPEC 3.3).

    ``b <- b - clip(meta_rate tm dJ/dM * h, +-0.1)``, ``b`` clipped to ``[-10, 10]``,
    ``alpha = e^b``, ``h <- h max(0, 1 - alpha d2J/dM2 tm) - alpha dJ/dM tm``.

    Returns
    -------
    log_alpha, alpha, meta_h : arrays (A, n, n)
    """
    t = tm[:, None, None]
    log_alpha = np.clip(log_alpha - np.clip(meta_rate * t * grad * meta_h, -0.1, 0.1), -10, 10)
    alpha = np.exp(log_alpha)
    meta_h = meta_h * np.maximum(0.0, 1.0 - alpha * second * t) - alpha * grad * t
    return log_alpha, alpha, meta_h


def update_fields(
    store: FieldStore,
    idx: np.ndarray,
    w: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    r: np.ndarray | None,
    prm: RFWRParams,
) -> None:
    """Update the RFs ``idx`` (activations ``w``) with one normalised sample (SPEC 3.2-3.3).

    Implements, vectorised over the RFs, in this order: the weighted means; weighted RLS with
    forgetting (``e_cv`` before, ``e`` after the update); the VIF trustworthiness test; the
    distance-metric step with the transient multiplier and the cautious halving of learning
    rates (skipped while every VIF exceeds 5); the statistics ``W`` and ``n_data``; the annealing
    of ``lambda``.
    """
    s = {name: getattr(store, name)[idx] for name in _FIELD_ARRAYS}
    lam = s["lam"]
    wl = s["sum_w"] * lam
    den = wl + w
    # 1. weighted means
    mean_x = (wl[:, None] * s["mean_x"] + w[:, None] * x) / den[:, None]
    if prm.regressor_model:
        z = np.broadcast_to(r[None, :, None], (idx.size, prm.n_out, 1))
        y_t = np.broadcast_to(y, (idx.size, prm.n_out))
        b0 = s["b0"]
    else:
        b0 = (wl[:, None] * s["b0"] + w[:, None] * y) / den[:, None]
        z = np.broadcast_to((x - mean_x)[:, None, :], (idx.size, prm.n_out, prm.n_in))
        y_t = y - b0
    var_z = (wl[:, None, None] * s["var_z"] + w[:, None, None] * z * z) / den[:, None, None]
    # 2. weighted recursive least squares with forgetting
    P, B = s["P"], s["B"]
    pz = np.einsum("amij,amj->ami", P, z)
    e_cv = y_t - np.einsum("amp,amp->am", B, z)
    zpz = np.einsum("amp,amp->am", pz, z)
    gain = (lam[:, None] / w[:, None] + zpz)[..., None, None]
    P = (P - pz[..., :, None] * pz[..., None, :] / gain) / lam[:, None, None, None]
    pz = np.einsum("amij,amj->ami", P, z)
    zpz_new = np.einsum("amp,amp->am", pz, z)
    B = B + w[:, None, None] * pz * e_cv[..., None]
    e = y_t - np.einsum("amp,amp->am", B, z)
    # 3. trustworthiness by the variance inflation factor
    vif = np.diagonal(P, axis1=-2, axis2=-1) * var_z
    vif_max = vif.reshape(idx.size, -1).max(axis=1)
    trust = s["trust"] | ((vif_max < 10.0) & (s["n_data"] > 2 * prm.n_reg))
    # 4. distance metric (skipped while every VIF component exceeds 5)
    M, D, alpha = s["M"], s["D"], s["alpha"]
    log_alpha, meta_h = s["log_alpha"], s["meta_h"]
    sum_e_cv2, sum_e2, H, R = s["sum_e_cv2"], s["sum_e2"], s["H"], s["R"]
    active = vif.reshape(idx.size, -1).min(axis=1) <= 5.0
    if prm.update_D and np.any(active):
        a = np.flatnonzero(active)
        wa, la = w[a], lam[a]
        e_cv_a, e_a, z_a, pz_a = e_cv[a], e[a], z[a], pz[a]
        h = wa[:, None] * zpz_new[a]
        big_w = s["sum_w"][a] * la + wa
        new_e_cv2 = la[:, None] * sum_e_cv2[a] + wa[:, None] * e_cv_a**2
        new_e2 = la * sum_e2[a] + wa * np.einsum("am,am->a", e_a, e_a)
        total_e = new_e_cv2.sum(axis=1)
        tm = (new_e2 / (total_e + 1e-10)) ** 4
        e_cv2 = np.einsum("am,am->a", e_cv_a, e_cv_a)
        trace_h = np.einsum("amp,am,amp->a", pz_a, e_a, H[a])
        trace_r = np.einsum("amp,amq,ampq->a", pz_a, pz_a, R[a])
        dj1_dw = -total_e / big_w**2 + (e_cv2 - 2.0 * trace_h - 2.0 * trace_r) / big_w
        dx = x - s["centres"][a]
        d2j1 = None
        if prm.meta:
            zpz_a = zpz_new[a]
            h_sum = np.einsum(
                "amp,am,amp,am->a", pz_a, e_a, H[a], -1.0 / big_w[:, None] - 2 * zpz_a
            )
            d2j1 = (
                -e_cv2 / big_w**2
                - 2.0 / big_w * h_sum
                + 2.0 / big_w * np.einsum("am,am,am->a", e_a, e_a, zpz_a)
                - (e_cv2 - 2.0 * trace_h) / big_w**2
                + 2.0 * total_e / big_w**3
            )
        grad, second = metric_gradient(
            wa,
            dx,
            M[a],
            D[a],
            dj1_dw,
            big_w,
            prm.penalty,
            prm.n_out,
            prm.metric_mask,
            prm.kernel,
            d2j1,
        )
        if prm.meta:
            log_alpha[a], alpha[a], meta_h[a] = meta_step(
                log_alpha[a], meta_h[a], grad, second, tm, prm.meta_rate
            )
        step = alpha[a] * grad * tm[:, None, None]
        max_m = np.abs(M[a]).reshape(a.size, -1).max(axis=1)
        too_big = step > 0.1 * max_m[:, None, None]
        alpha[a] = np.where(too_big, 0.5 * alpha[a], alpha[a])
        step = np.where(too_big, 0.0, step)
        M[a] = M[a] - step
        D[a] = np.einsum("aki,akj->aij", M[a], M[a])
        coef_h = (wa[:, None] / (1.0 - h)) * tm[:, None]
        H[a] = la[:, None, None] * H[a] + coef_h[..., None] * z_a * e_cv_a[..., None]
        coef_r = (wa[:, None] ** 2 * e_cv_a**2 / (1.0 - h)) * tm[:, None]
        R[a] = la[:, None, None, None] * R[a] + coef_r[..., None, None] * (
            z_a[..., :, None] * z_a[..., None, :]
        )
        sum_e_cv2[a] = new_e_cv2
        sum_e2[a] = new_e2
    # 5. statistics, 6. annealing of the forgetting factor
    s.update(
        mean_x=mean_x,
        var_z=var_z,
        b0=b0,
        P=P,
        B=B,
        trust=trust,
        M=M,
        D=D,
        alpha=alpha,
        log_alpha=log_alpha,
        meta_h=meta_h,
        H=H,
        R=R,
        sum_e_cv2=sum_e_cv2,
        sum_e2=sum_e2,
        sum_w=wl + w,
        n_data=s["n_data"] * lam + 1.0,
        lam=anneal_forgetting(lam, prm.tau_lambda, prm.lambda_final),
        n_updates=s["n_updates"] + 1,
    )
    for name in _FIELD_ARRAYS:
        getattr(store, name)[idx] = s[name]


def new_field(
    x: np.ndarray, y: np.ndarray, prm: RFWRParams, template: dict[str, np.ndarray] | None
) -> dict[str, np.ndarray]:
    """A fresh RF centred on ``x`` (SPEC 3.4): metric and learning rates from ``template`` (a
    trustworthy neighbour) or the initial values; ``P = init_P I``, ``B = 0``, ``b0 = y``,
    empty traces, ``lambda = lambda_init``."""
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
    """One RFWR update with a normalised sample ``(x, y)`` (regressor ``r``): SPEC 3.2-3.4.

    Every RF with activation above ``update_threshold`` is updated; then an RF is added at ``x``
    if no activation exceeds ``w_gen``, or, if the two largest activations both exceed
    ``w_prune``, the narrower of the two (larger sum of ``D`` entries) is deleted. Activations
    are those before the update, as in RFWR02.

    Returns
    -------
    event : {"add", "prune", None}
    w_max : float
        The largest activation.
    """
    K = store.size
    if K:
        w = rf_activations(x, store.centres[:K], store.M[:K], prm.kernel)
        idx = np.flatnonzero(w > prm.update_threshold)
        if idx.size:
            update_fields(store, idx, w[idx], x, y, r, prm)
        order = np.argsort(w)
        k_max = int(order[-1])
        w_max = float(w[k_max])
    else:
        w_max, k_max = 0.0, -1
    if w_max <= prm.w_gen:
        template = None
        if K and w_max > 0.1 * prm.w_gen and store.trust[k_max]:
            template = store.get(k_max)
        store.add(new_field(x, y, prm, template))
        return "add", w_max
    if K >= 2 and w[order[-2]] > prm.w_prune:
        a, b = int(order[-1]), int(order[-2])
        narrower = a if store.D[a].sum() > store.D[b].sum() else b
        store.delete(narrower)
        return "prune", w_max
    return None, w_max


def rfwr_predict(
    store: FieldStore,
    x: np.ndarray,
    r: np.ndarray | None,
    prm: RFWRParams,
    cutoff: float,
    *,
    return_confidence: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Predictions for normalised inputs ``x`` (N, n): the activation-weighted mean of the
    trustworthy local models with ``w > cutoff`` (SPEC 3.1), 0 where none qualifies.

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


class RFWR:
    """Receptive Field Weighted Regression (Schaal & Atkeson 1998), an incremental learner.

    Defaults are those of Schaal's RFWR02 code (SPEC 3.5).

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
        Initial learning rate of every metric element (250, the "safe learning rate" of RFWR02's
        test script).
    penalty : float
        Smoothness penalty ``gamma`` on the distance metric, divided by the input dimension (1e-7,
        the RFWR02 test value).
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
        Adapt the learning rates by second-order meta learning (IDBD, SPEC 3.3; off, as in
        RFWR02). Faster, and by RFWR02's own note numerically more delicate.
    meta_rate : float
        Meta learning rate (250).
    norm_in, norm_out : float or array, optional
        Inputs and outputs are divided by these before learning (default 1).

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
            If given, the local models are ``y_j = b_j * regressor_j`` (no centring, no offset;
            SPEC 1.2); must then be given at every call and at prediction.

        Returns
        -------
        self
        """
        X, y, regressor = self._check_data(X, y, regressor)
        if not hasattr(self, "params_"):
            self.params_ = self._make_params(X.shape[1], y.shape[1], regressor is not None)
            self.store_ = FieldStore(X.shape[1], y.shape[1], self.params_.n_reg)
            self.n_samples_seen_ = 0
            self.n_added_ = 0
            self.n_pruned_ = 0
        p = self.params_
        xn = X / p.norm_in
        yn = y / p.norm_out
        for i in range(xn.shape[0]):
            event, _ = rfwr_step(
                self.store_, xn[i], yn[i], None if regressor is None else regressor[i], p
            )
            if event == "add":
                self.n_added_ += 1
            elif event == "prune":
                self.n_pruned_ += 1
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
        for name in ("params_", "store_"):
            if hasattr(self, name):
                delattr(self, name)
        X, y, regressor = self._check_data(X, y, regressor)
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
        return self._fitted_store().size

    @property
    def n_features_in_(self) -> int:
        self._fitted_store()
        return self.params_.n_in

    @property
    def n_outputs_(self) -> int:
        self._fitted_store()
        return self.params_.n_out

    @property
    def uses_regressor_(self) -> bool:
        self._fitted_store()
        return self.params_.regressor_model

    @property
    def centres_(self) -> np.ndarray:
        st = self._fitted_store()
        return st.centres[: st.size] * self.params_.norm_in

    @property
    def distance_metrics_(self) -> np.ndarray:
        st = self._fitted_store()
        scale = 1.0 / self.params_.norm_in
        return st.D[: st.size] * scale[:, None] * scale[None, :]

    @property
    def trustworthy_(self) -> np.ndarray:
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
        st = self._fitted_store()
        return st.lam[: st.size].copy()

    @property
    def n_data_(self) -> np.ndarray:
        st = self._fitted_store()
        return st.n_data[: st.size].copy()


def _rows(arr: np.ndarray, name: str, single: bool, n: int) -> np.ndarray:
    """Reshape targets or regressors to (N, m): one sample takes a scalar or (m,), a batch
    (N,) or (N, m)."""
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
    the regressor, no offset; SPEC 1.2). The learned model is exactly the forcing term of paper
    Eq. 6 in the form :class:`~dmpkit.primitives.discrete.DiscreteDMP` evaluates,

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
        Hyperparameters of :class:`RFWR`. Defaults here differ from the general ones where the
        phase needs it: ``init_D=3e5`` (initial fields of standard deviation 0.0018 in ``s``,
        as narrow as 50 time-equidistant kernels at the end of the movement), ``init_alpha=5``
        (the leave-one-out cost, on noisy recorded accelerations, widens fields; a slow rate keeps
        them local), ``w_gen=0.2`` and ``norm_out`` the targets' standard deviations.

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
    params = {"init_D": 3e5, "init_alpha": 5.0, "w_gen": 0.2}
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
