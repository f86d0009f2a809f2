r"""The state of an RFWR model: its hyperparameters and the arrays of its receptive fields.

:class:`RFWRParams` holds the resolved hyperparameters of Receptive Field Weighted Regression
(Schaal & Atkeson 1998 [1]_); :class:`FieldStore` keeps every receptive field's centre, metric,
local model and sufficient statistics in preallocated arrays, which the compiled update kernels of
:mod:`dmpkit.learning.rfwr_kernels` read and write in place.

References
----------
.. [1] Schaal, S., Atkeson, C. G. (1998). Constructive incremental learning from only local
   information. Neural Computation, 10(8), 2047-2084.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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
