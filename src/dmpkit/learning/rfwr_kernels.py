r"""The numerics of RFWR (Schaal & Atkeson 1998 [1]_): activations, updates, prediction.

Pure functions on a :class:`~dmpkit.learning.rfwr_fields.FieldStore`: receptive field
activations, the leave-one-out gradient of the distance metric, the per-sample update of every
field (compiled with numba when it is installed, the same source running as plain Python
otherwise), the creation and pruning of fields, and prediction. The optional meta learning of the
learning rates is Sutton's IDBD [2]_.

References
----------
.. [1] Schaal, S., Atkeson, C. G. (1998). Constructive incremental learning from only local
   information. Neural Computation, 10(8), 2047-2084.
.. [2] Sutton, R. S. (1992). Adapting bias by gradient descent: an incremental version of
   delta-bar-delta. Proceedings of the Tenth National Conference on Artificial Intelligence
   (AAAI-92), 171-176.
"""

from __future__ import annotations

import numpy as np

from dmpkit._jit import jit
from dmpkit.learning.rfwr_fields import FieldStore, RFWRParams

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
def _update_field(  # noqa: C901 - one compiled update of one RF, the steps of the published rule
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
