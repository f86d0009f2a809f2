r"""Position, velocity and acceleration limits of a stepped movement: :class:`Limits`.

A runner started with limits
(:meth:`DiscreteDMP.start <dmpkit.primitives.discrete.DiscreteDMP.start>` ``limits=``) takes
its step as without them and then saturates the new state, per DOF, in this order (``y_0, v_0``
the state before the step, ``y_1, v_1, a_1`` the step's proposal):

.. math::

    v &= \operatorname{clip}(v_1,\ v_0 - a_{\max} \Delta t,\ v_0 + a_{\max} \Delta t), \qquad
    v \leftarrow \operatorname{clip}(v, -v_{\max}, v_{\max}), \\
    y &= y_1 \ \text{(or } y_0 + \tfrac12 (v_0 + v) \Delta t \text{ where } v \ne v_1),
    \qquad y \leftarrow \operatorname{clip}(y, y_{lo}, y_{hi}),

a DOF held at a position bound has no velocity towards it (the bound wins over the
acceleration limit: a DOF that reaches it stops within the step), and the acceleration reported is
``a_1`` clipped to ``a_max``, or ``(v - v_0) / dt`` where the velocity was saturated. The
saturated state *is* the runner's state: the transformation system continues from it, so its
spring pulls the DOF on towards the goal as soon as the limit allows (a goal outside the
position bounds is held at the bound). The phase is not held by the limits themselves; with
``phase_stop`` > 0 it is slowed as by phase stopping (Ijspeert et al. 2013 [1]_, Section 3.2),
by ``1 + phase_stop |e|^2`` with ``e`` the previous step's saturation, ``e = (y_1 - y) +
tau (v_1 - v)`` (the position the proposal is ahead by, and the way its extra velocity carries
over the time constant), so the forcing term waits for a saturated DOF instead of running ahead
of it.

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373. https://doi.org/10.1162/NECO_a_00393
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dmpkit._validation import STATE_LIMIT, as_float_array, bounded_float

__all__ = ["Limits", "saturate"]


@dataclass(frozen=True)
class Limits:
    """Limits of the commanded state of a stepped runner (see the module).

    Parameters
    ----------
    position : (lo, hi), optional
        Lower and upper position bounds, each a number or one per DOF, ``lo < hi``.
    velocity : float or array (D,), optional
        Largest speed ``v_max`` (> 0).
    acceleration : float or array (D,), optional
        Largest acceleration ``a_max`` (> 0), which also bounds the velocity's change per step.
    phase_stop : float
        Gain of the phase's slowing while saturated (default 0: the phase runs on).
    """

    position: tuple[Any, Any] | None = None
    velocity: Any = None
    acceleration: Any = None
    phase_stop: float = 0.0

    def resolved(self, n_dof: int) -> tuple:
        """Return ``(lo, hi, vmax, amax, phase_stop)`` as arrays (D,) (None where unlimited).

        Raises
        ------
        ValueError
            A bound of the wrong shape, not finite, ``lo >= hi``, or a non-positive rate limit.
        """
        lo = hi = vmax = amax = None
        if self.position is not None:
            if not isinstance(self.position, (tuple, list)) or len(self.position) != 2:
                raise ValueError("limits.position must be a pair (lo, hi)")
            lo, hi = (_per_dof(v, f"limits.position[{k}]", n_dof)
                      for k, v in enumerate(self.position))
            if not np.all(lo < hi):
                raise ValueError(
                    f"limits.position: lo must be below hi, got {lo.tolist()} and {hi.tolist()}"
                )
        if self.velocity is not None:
            vmax = _per_dof(self.velocity, "limits.velocity", n_dof, positive=True)
        if self.acceleration is not None:
            amax = _per_dof(self.acceleration, "limits.acceleration", n_dof, positive=True)
        stop = bounded_float(self.phase_stop, "limits.phase_stop", 0.0, STATE_LIMIT)
        return lo, hi, vmax, amax, stop


def _per_dof(value, name: str, n_dof: int, positive: bool = False) -> np.ndarray:
    arr = as_float_array(value, name)
    if arr.ndim == 0:
        arr = np.full(n_dof, float(arr))
    if arr.shape != (n_dof,):
        raise ValueError(f"{name} must be a number or {n_dof} numbers, got shape {arr.shape}")
    if not np.all(np.abs(arr) <= STATE_LIMIT):
        raise ValueError(f"{name} must be finite and at most {STATE_LIMIT:g} in magnitude")
    if positive and not np.all(arr > 0):
        raise ValueError(f"{name} must be > 0, got {arr.tolist()}")
    return arr


def saturate(bounds: tuple, dt: float, y0, v0, y1, v1, a1):
    """Return the saturated ``(y, v, a)`` of a step's proposal and whether any DOF saturated.

    ``bounds`` as :meth:`Limits.resolved` returns them; the rule is the module's.
    """
    lo, hi, vmax, amax, _ = bounds
    v = v1.copy()
    if amax is not None:
        v = np.clip(v, v0 - amax * dt, v0 + amax * dt)
    if vmax is not None:
        v = np.clip(v, -vmax, vmax)
    rate_limited = v != v1
    y = np.where(rate_limited, y0 + 0.5 * (v0 + v) * dt, y1)
    if lo is not None:
        below, above = y < lo, y > hi
        y = np.clip(y, lo, hi)
        v = np.where(below, np.maximum(v, 0.0), np.where(above, np.minimum(v, 0.0), v))
        rate_limited = rate_limited | below | above
    a = np.where(rate_limited, (v - v0) / dt, a1)
    if amax is not None:
        a = np.clip(a, -amax, amax)
    saturated = bool(np.any(rate_limited) or np.any(a != a1))
    return y, v, a, saturated
