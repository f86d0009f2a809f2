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

The implementation is in four modules of one job each, and this module gives all of their
public names under the import path they always had: the model's state
(:mod:`dmpkit.learning.rfwr_fields`: :class:`RFWRParams`, :class:`FieldStore`), the numerics
(:mod:`dmpkit.learning.rfwr_kernels`: activations, updates, prediction), a thin
scikit-learn-style handle (:mod:`dmpkit.learning.rfwr_estimator`: :class:`RFWR`) and the DMP
learner (:mod:`dmpkit.learning.rfwr_dmp`: :func:`fit_forcing_rfwr`, with the output form of
:func:`dmpkit.learning.lwr.fit_lwr`). The per-sample update is written as plain loops over small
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

from dmpkit.learning.rfwr_dmp import fit_forcing_rfwr
from dmpkit.learning.rfwr_estimator import RFWR, compile_kernels
from dmpkit.learning.rfwr_fields import KERNELS, FieldStore, RFWRParams
from dmpkit.learning.rfwr_kernels import (
    anneal_forgetting,
    metric_gradient,
    new_field,
    rf_activations,
    rfwr_predict,
    rfwr_step,
    rfwr_stream,
)

__all__ = [
    "KERNELS",
    "RFWR",
    "FieldStore",
    "RFWRParams",
    "anneal_forgetting",
    "compile_kernels",
    "fit_forcing_rfwr",
    "metric_gradient",
    "new_field",
    "rf_activations",
    "rfwr_predict",
    "rfwr_step",
    "rfwr_stream",
]
