r"""Two end effectors held at a relative pose: the bimanual coupling of pose movements.

:class:`RelativePoseCoupling` is a spring-damper on the error of the right pose from the left
pose composed with a relative pose, the coupling of two arms of Gams et al. [1]_;
:class:`CoupledRunner` steps two :class:`~dmpkit.primitives.cartesian_runner.CartesianRunner`
with it.

References
----------
.. [1] Gams, A., Nemec, B., Ijspeert, A. J., Ude, A. (2014). Coupling movement primitives:
   interaction with the environment and bimanual tasks. IEEE Transactions on Robotics 30(4),
   816-830.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dmpkit._validation import positive_float, vector
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.cartesian_pose import CartesianState, unit_quaternion
from dmpkit.primitives.cartesian_runner import CartesianRunner


@dataclass(frozen=True)
class RelativePoseCoupling:
    r"""A spring-damper between two end effectors that holds ``right = left * T_rel``.

    With ``T_rel = (d, q_d)`` given in the left effector's frame, the desired right pose is
    ``p* = p_l + R_l d``, ``q* = q_d`` applied after ``q_l`` (``q* = q_l q_d``), and the errors

    .. math::

        e_p = p^* - p_r, \quad e_o = 2 \log(q^* \bar q_r), \quad
        \dot e_p = v_l + \omega_l \times R_l d - v_r, \quad \dot e_o = \omega_l - \omega_r,

    give the coupling ``C = tau^2 (k e + c de/dt)`` (world frame, linear and angular), added to the
    right arm with the weight ``1 - leader_weight`` and subtracted from the left arm with
    ``leader_weight`` (0: the left arm leads and only the right one follows, as in the
    leader-follower coupling of Gams et al. 2014; 0.5: both yield equally).

    Parameters
    ----------
    relative_position : array (3,)
    relative_orientation : array (4,)
    stiffness : float
        ``k`` in 1/s^2.
    damping : float, optional
        ``c`` in 1/s (default ``2 sqrt(k)``, critical).
    leader_weight : float
        Share of the correction borne by the left arm, in ``[0, 1]``.
    """

    relative_position: np.ndarray
    relative_orientation: np.ndarray
    stiffness: float = 400.0
    damping: float | None = None
    leader_weight: float = 0.0

    def __post_init__(self) -> None:
        """Check the relative pose and the gains; the damping defaults to critical."""
        object.__setattr__(self, "relative_position",
                           vector(self.relative_position, "relative_position", 3))
        object.__setattr__(self, "relative_orientation",
                           unit_quaternion(self.relative_orientation, "relative_orientation"))
        k = positive_float(self.stiffness, "stiffness")
        c = 2.0 * np.sqrt(k) if self.damping is None else positive_float(
            self.damping, "damping", allow_zero=True)
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "damping", c)
        w = positive_float(self.leader_weight, "leader_weight", allow_zero=True)
        if w > 1.0:
            raise ValueError(f"leader_weight must be in [0, 1], got {w}")

    @classmethod
    def holding(cls, left: CartesianState, right: CartesianState, **options):
        """Return the coupling that keeps the relative pose the two states have now."""
        q_rel = quat.product(quat.conjugate(left.orientation), right.orientation)
        d = quat.rotate(quat.conjugate(left.orientation), right.position - left.position)
        return cls(d, q_rel, **options)

    def errors(self, left: CartesianState, right: CartesianState):
        """``(e_p, e_o, de_p/dt, de_o/dt)`` of the right pose from the desired one."""
        arm = quat.rotate(left.orientation, self.relative_position)
        desired = quat.product(left.orientation, self.relative_orientation)
        e_p = left.position + arm - right.position
        e_o = quat.principal_log(quat.product(desired, quat.conjugate(right.orientation)))
        de_p = left.velocity + quat.cross(left.angular_velocity, arm) - right.velocity
        de_o = left.angular_velocity - right.angular_velocity
        return e_p, e_o, de_p, de_o

    def __call__(self, left: CartesianState, right: CartesianState, tau_left: float,
                 tau_right: float) -> tuple[np.ndarray, np.ndarray]:
        """Coupling ``(C_left, C_right)``, arrays (6,) for :meth:`CartesianRunner.step`."""
        e_p, e_o, de_p, de_o = self.errors(left, right)
        pull = self.stiffness * np.concatenate([e_p, e_o]) + self.damping * np.concatenate(
            [de_p, de_o])
        w = self.leader_weight
        return -w * tau_left**2 * pull, (1.0 - w) * tau_right**2 * pull


class CoupledRunner:
    """Two :class:`CartesianRunner` stepped together, held at a relative pose.

    Accepted ranges: those of both runners (see :class:`CartesianRunner`); a step either
    refuses is refused before either steps, and within, every returned value is finite.

    Parameters
    ----------
    left, right : CartesianRunner
    coupling : RelativePoseCoupling, optional
        Default: hold the relative pose the two runners start with.
    """

    def __init__(self, left: CartesianRunner, right: CartesianRunner,
                 coupling: RelativePoseCoupling | None = None) -> None:
        for name, runner in (("left", left), ("right", right)):
            if not isinstance(runner, CartesianRunner):
                raise TypeError(f"{name} must be a CartesianRunner, got {type(runner).__name__}")
        self.left, self.right = left, right
        self.coupling = (RelativePoseCoupling.holding(left.state, right.state)
                         if coupling is None else coupling)

    def relative_error(self) -> tuple[float, float]:
        """Position (m) and orientation (rad) error of the right pose from the desired one."""
        e_p, e_o, _, _ = self.coupling.errors(self.left.state, self.right.state)
        return float(np.linalg.norm(e_p)), float(np.linalg.norm(e_o))

    def step(self, dt: float, *, terms_left: Sequence = (), terms_right: Sequence = ()):
        """Advance both by ``dt``; returns ``(left_state, right_state)``.

        ``dt`` must suit both runners (:class:`CartesianRunner`); it is checked against both
        before either steps.
        """
        dt = positive_float(dt, "dt")
        self.left.runner._check_step(dt)
        self.right.runner._check_step(dt)
        c_left, c_right = self.coupling(self.left.state, self.right.state, self.left.tau,
                                        self.right.tau)
        return (
            self.left.step(dt, coupling=c_left, terms=terms_left),
            self.right.step(dt, coupling=c_right, terms=terms_right),
        )
