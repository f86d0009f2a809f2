r"""The RFWR estimator: :class:`RFWR`, a scikit-learn-style handle on the RFWR numerics.

Receptive Field Weighted Regression (Schaal & Atkeson 1998 [1]_) learns incrementally
(:meth:`RFWR.partial_fit`) or in epochs (:meth:`RFWR.fit`); the numerics are the functions of
:mod:`dmpkit.learning.rfwr_kernels`.

References
----------
.. [1] Schaal, S., Atkeson, C. G. (1998). Constructive incremental learning from only local
   information. Neural Computation, 10(8), 2047-2084.
"""

from __future__ import annotations

import numpy as np

from dmpkit._estimator import ParamsMixin
from dmpkit._jit import warm
from dmpkit._validation import as_float_array, choice, positive_float, positive_int
from dmpkit.learning.rfwr_fields import KERNELS, FieldStore, RFWRParams
from dmpkit.learning.rfwr_kernels import _update_until_event, rfwr_predict, rfwr_stream

INPUT_SPREAD = (1e-2, 1e2)
"""Range of an input's half-spread within which :class:`RFWR` leaves it unscaled by default."""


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
        largest magnitude, so ``fit(X, 1e300 * y)`` learns ``1e300`` times ``fit(X, y)``; for an
        input whose first batch spans a half-range outside :data:`INPUT_SPREAD` (1e-2 to 1e2),
        where ``init_D`` would make one field cover all of it or every sample a field of its
        own, the default is that half-range, so inputs in ``[0, 1e-3]`` are learned as well as
        inputs in ``[0, 1]``).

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
        _unit_interval(self.cutoff, "cutoff")  # used at prediction; checked with the others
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
            if self.norm_in is None:
                # init_D is meant for inputs spread over about [-1, 1]: inputs in [0, 1e-3]
                # would all fall in one initial field, which then predicts their mean.
                spread = (np.max(X, axis=0) - np.min(X, axis=0)) / 2.0
                far = (spread > 0) & ((spread < INPUT_SPREAD[0]) | (spread > INPUT_SPREAD[1]))
                self.params_.norm_in = np.where(far, spread, self.params_.norm_in)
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


def _unit_interval(value, name: str) -> float:
    """Return an activation threshold, a real number in ``[0, 1)``."""
    out = positive_float(value, name, allow_zero=True)
    if not out < 1.0:
        raise ValueError(f"{name} must be in [0, 1) (an activation), got {out:g}")
    return out


def _norm(value, name: str, size: int) -> np.ndarray:
    if value is None:
        return np.ones(size)
    arr = np.atleast_1d(as_float_array(value, name, ndim=(0, 1)))
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.shape != (size,) or np.any(arr <= 0):
        raise ValueError(f"{name} must be positive, one value per dimension ({size}), got {arr}")
    return arr
