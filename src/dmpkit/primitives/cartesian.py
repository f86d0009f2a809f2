r"""Cartesian pose DMPs: a position and a unit-quaternion orientation on one phase.

Discrete (:class:`CartesianDMP`) and periodic (:class:`PeriodicCartesianDMP`) pose primitives,
and the coupling that keeps two end effectors at a relative pose (:class:`CoupledRunner`).

The orientation is represented, as in Ude et al. (2014) [1]_, by the logarithmic map of the
rotation relative to a reference orientation ``q_ref`` (the goal, or the rest orientation of an
oscillation),

.. math::

    r = 2 \log(q \otimes \bar q_\mathrm{ref}) \in \mathbb{R}^3, \qquad
    q = \operatorname{Exp}(r) \otimes q_\mathrm{ref}.

Ude et al. integrate the angular velocity, ``tau deta/dt = alpha_z (beta_z 2 log(g q*) - eta) +
f``, ``tau dq/dt = eta q / 2``; the goal-relative error then obeys the spring only to first order.
Here the transformation system acts on ``r`` itself (the formulation of Koutras and Doulgeri
[2]_): ``r`` is one more point-attractor DOF of the position DMP, so position and orientation
share the phase, the basis, the learner, the exact discretisation and the convergence guarantee of
:class:`dmpkit.primitives.discrete.DiscreteDMP`, and their coupling terms. The orientation is
``Exp(r) q_ref`` at every step, never integrated, so it stays on the unit sphere to rounding
error. For a periodic movement the same chart around the rest orientation carries a
:class:`dmpkit.primitives.rhythmic.RhythmicDMP` (the periodic quaternion DMP of Abu-Dakka et al.
[3]_, written in the same log coordinates).

The double cover: demonstration quaternions are first made continuous on S^3 (a sample given as
``-q`` is flipped), and the goal-relative rotation vectors are unwrapped backwards from the goal
(``r + 2 pi k r / |r|``, the branches of one rotation), so a demonstration that turns by more than
180 deg (up to, but not including, 360 deg relative to its goal) is learned as it turned, not the
short way round. A new start is put on the branch nearest the demonstration's, so ``q0`` and
``-q0`` replay the same movement.

With ``scaling="similarity"`` a replay to a new start and goal rotates and scales the learned
movement as a whole, the frame-independent spatial scaling of Koutras and Doulgeri [5]_.

Two arms are coupled through their relative pose (:class:`RelativePoseCoupling`), as in the
bimanual coupling of Gams et al. [4]_.

Each part lives in a module of its own, and every name is importable from this one: the pose
types and rates (:mod:`dmpkit.primitives.cartesian_pose`), the spatial scaling
(:mod:`dmpkit.primitives.cartesian_scaling`), the discrete pose DMP
(:mod:`dmpkit.primitives.cartesian_discrete`) and its runner
(:mod:`dmpkit.primitives.cartesian_runner`), the periodic pose DMP
(:mod:`dmpkit.primitives.cartesian_periodic`) and the coupling of two effectors
(:mod:`dmpkit.primitives.cartesian_coupling`).

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [2] Koutras, L., Doulgeri, Z. (2020). A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space. Conference on Robot Learning (CoRL 2019),
   PMLR 100.
.. [3] Abu-Dakka, F. J., Saveriano, M., Peternel, L. (2021). Periodic DMP formulation for
   quaternion trajectories. IEEE International Conference on Advanced Robotics (ICAR).
.. [4] Gams, A., Nemec, B., Ijspeert, A. J., Ude, A. (2014). Coupling movement primitives:
   interaction with the environment and bimanual tasks. IEEE Transactions on Robotics 30(4),
   816-830.
.. [5] Koutras, L., Doulgeri, Z. (2020). A novel DMP formulation for global and frame independent
   spatial scaling in the task space. IEEE International Conference on Robot and Human
   Interactive Communication (RO-MAN).
"""


from dmpkit.primitives.cartesian_coupling import CoupledRunner, RelativePoseCoupling
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP, PeriodicCartesianRunner
from dmpkit.primitives.cartesian_pose import (
    MAX_DEMO_ROTATION,
    CartesianState,
    PoseTrajectory,
    world_rates,
)
from dmpkit.primitives.cartesian_runner import CartesianRunner
from dmpkit.primitives.cartesian_scaling import SCALINGS, similarity

__all__ = [
    "MAX_DEMO_ROTATION",
    "SCALINGS",
    "CartesianDMP",
    "CartesianRunner",
    "CartesianState",
    "CoupledRunner",
    "PeriodicCartesianDMP",
    "PeriodicCartesianRunner",
    "PoseTrajectory",
    "RelativePoseCoupling",
    "similarity",
    "world_rates",
]
