r"""Rhythmic (limit-cycle) DMPs: learn a periodic movement, replay it, modulate it online.

A :class:`RhythmicDMP` is the rhythmic DMP of Ijspeert, Nakanishi and Schaal [1]_ in the
acceleration form of Ijspeert et al. (2013) [2]_, per DOF :math:`j`:

.. math::

    \tau \dot z_j &= \alpha_z (\beta_z (g_j - y_j) - z_j) + f_j, \qquad
    \tau \dot y_j = z_j, \qquad \tau \dot\phi = 1, \qquad
    \tau = \frac{\mathrm{period}}{2\pi}, \\
    f_j &= r_j \frac{\sum_i \psi_i(\phi_j) w_{ji}}{\sum_i \psi_i(\phi_j)}, \qquad
    \phi_j = m_j \phi + \delta_j,

with von Mises kernels ``psi_i`` (:mod:`dmpkit.numerics.periodic`), baseline ``g_j``, amplitude
``r_j``, a fixed phase offset ``delta_j`` and an integer frequency ratio ``m_j`` of each DOF on the
one shared phase. The transformation system is the one every DMP of dmpkit uses
(:mod:`dmpkit.numerics.transformation`), discretised exactly with the forcing held as a cubic
Hermite polynomial whose derivative ``df_j/dt = r_j m_j dPhi/dphi dphi/dt`` is analytic, so
offline :meth:`RhythmicDMP.rollout` and online :class:`RhythmicRunner` steps agree to rounding.

For fixed weights the system is a stable linear filter driven by a periodic input, so its state
converges to one periodic orbit whatever the initial state (the limit cycle). The online
learner follows Gams et al. [3]_: an adaptive frequency oscillator for the frequency and
per-kernel recursive least squares for the waveform.

The family lives in three modules of one job each, and this module gives all of their public
names under the import path they always had:

- :mod:`dmpkit.primitives.rhythmic_dmp`: :class:`RhythmicDMP` (fit, rollout, limit cycle) and
  its frozen configuration :class:`RhythmicConfig`;
- :mod:`dmpkit.primitives.rhythmic_runner`: :class:`RhythmicRunner`, the online execution;
- :mod:`dmpkit.primitives.rhythmic_online`: :class:`OnlineRhythmicLearner`.

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Schaal, S. (2003). Learning attractor landscapes for
   learning motor primitives. Advances in Neural Information Processing Systems 15,
   1547-1554. MIT Press.
.. [2] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
.. [3] Gams, A., Ijspeert, A. J., Schaal, S., Lenarcic, J. (2009). On-line learning and
   modulation of periodic movements with nonlinear dynamical systems. Autonomous Robots, 27(1),
   3-23.
"""

from __future__ import annotations

from dmpkit.primitives.rhythmic_dmp import (
    AMPLITUDES,
    BASELINES,
    LEARNERS,
    RhythmicConfig,
    RhythmicDMP,
    kernel_width,
    width_scale_of,
)
from dmpkit.primitives.rhythmic_online import OnlineRhythmicLearner
from dmpkit.primitives.rhythmic_runner import RhythmicRunner

__all__ = [
    "AMPLITUDES",
    "BASELINES",
    "LEARNERS",
    "OnlineRhythmicLearner",
    "RhythmicConfig",
    "RhythmicDMP",
    "RhythmicRunner",
    "kernel_width",
    "width_scale_of",
]
