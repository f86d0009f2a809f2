r"""The periodic pose DMP: a position and an orientation oscillating around a rest pose.

:class:`PeriodicCartesianDMP` learns a periodic pose movement (the periodic quaternion DMP of
Abu-Dakka et al. [1]_, in the log coordinates of Ude et al. (2014) [2]_ around the intrinsic mean
orientation) with a six-DOF :class:`~dmpkit.primitives.rhythmic_dmp.RhythmicDMP`;
:class:`PeriodicCartesianRunner` steps it, around a fixed rest pose or one that moves (a discrete
:class:`~dmpkit.primitives.cartesian_runner.CartesianRunner` superposed).

References
----------
.. [1] Abu-Dakka, F. J., Saveriano, M., Peternel, L. (2021). Periodic DMP formulation for
   quaternion trajectories. IEEE International Conference on Advanced Robotics (ICAR).
.. [2] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
"""

from __future__ import annotations

import numpy as np

from dmpkit._jit import single_thread_blas
from dmpkit._validation import positive_float, vector
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.cartesian_pose import (
    MAX_DEMO_ROTATION,
    CartesianState,
    PoseTrajectory,
    chart_samples,
    pose_demonstration,
    pose_samples,
    unit_quaternion,
    world_rates,
)
from dmpkit.primitives.cartesian_runner import CartesianRunner
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
from dmpkit.primitives.rhythmic_runner import RhythmicRunner


class PeriodicCartesianDMP:
    """A rhythmic DMP of a pose: position and orientation oscillating around a rest pose.

    Parameters
    ----------
    n_basis : int
        Von Mises kernels per DOF.
    **options
        Further hyperparameters of :class:`~dmpkit.primitives.rhythmic_dmp.RhythmicDMP`
        (``alpha_z``, ``width``, ``learner``, ``ridge``, ...), checked there.

    Attributes
    ----------
    dmp_ : RhythmicDMP
        The fitted six-DOF rhythmic DMP on ``(p, r)``, ``r = 2 log(q m*)`` around the rest
        orientation ``m``.
    rest_position_ : array (3,)
        The rhythmic DMP's position baseline (the demonstration's mean position).
    rest_orientation_ : array (4,)
        The intrinsic mean ``m`` of the demonstration's orientations.
    period_ : float

    Notes
    -----
    Per DOF of ``x = (p, r)``, the rhythmic transformation system
    ``tau dz/dt = alpha_z (beta_z (g - x) - z) + f(phi)``, ``tau dx/dt = z``, ``tau dphi/dt = 1``
    of :mod:`dmpkit.primitives.rhythmic_dmp`; the orientation is ``Exp(r) m(t)`` around a rest
    orientation ``m(t)`` that may move (a superposed discrete :class:`CartesianDMP`), and the
    position ``p_rest(t) + p - g_p``. The oscillation is expressed in the world frame, as the
    position's is. With fixed parameters ``x`` converges to one periodic orbit, so the orientation
    repeats exactly, cycle after cycle.
    """

    def __init__(self, n_basis: int = 25, **options) -> None:
        self.n_basis = n_basis
        self.options = options

    def _inner(self) -> RhythmicDMP:
        dmp = RhythmicDMP(self.n_basis, **self.options)
        _ = dmp.config  # validates the inner hyperparameters
        return dmp

    def check_fitted(self) -> None:
        """Raise ``ValueError`` unless the model has been fitted (or loaded from a file)."""
        if not hasattr(self, "dmp_"):
            raise ValueError("this PeriodicCartesianDMP is not fitted yet: call fit first")

    def _rest_pose(self, rest_position, rest_orientation) -> tuple[np.ndarray, np.ndarray]:
        """Return the fixed rest pose of a replay: the arguments, checked, or the learned one."""
        p = self.rest_position_ if rest_position is None else vector(
            rest_position, "rest_position", 3)
        m = self.rest_orientation_ if rest_orientation is None else unit_quaternion(
            rest_orientation, "rest_orientation")
        return p, m

    @single_thread_blas
    def fit(
        self,
        t: np.ndarray | PoseTrajectory,
        positions: np.ndarray | None = None,
        quaternions: np.ndarray | None = None,
        velocities: np.ndarray | None = None,
        angular_velocities: np.ndarray | None = None,
        *,
        period: float | None = None,
    ) -> PeriodicCartesianDMP:
        """Learn a periodic pose movement (several periods; ``period`` estimated when missing).

        The rest orientation is the intrinsic mean of the demonstration's orientations; each
        orientation is mapped to its rotation vector from it (principal branch, made continuous).
        """
        inner = self._inner()
        demo, q = pose_demonstration(t, positions, quaternions, velocities, angular_velocities)
        rest = quat.mean(q)
        r = quat.unwrap(quat.principal_log(quat.product(q, quat.conjugate(rest))))
        if float(np.max(np.linalg.norm(r, axis=1))) > MAX_DEMO_ROTATION:
            raise ValueError("quaternions: the oscillation turns too far from its mean "
                             "orientation to be learned")
        inner.fit(demo.t, *chart_samples(demo, r), period=period)
        self.dmp_ = inner
        self.rest_position_ = inner.baseline_[:3].copy()
        self.rest_orientation_ = rest
        self.period_ = float(inner.period_)
        return self

    def start(
        self,
        *,
        period: float | None = None,
        amplitude: float = 1.0,
        rest_position: np.ndarray | None = None,
        rest_orientation: np.ndarray | None = None,
        rest: CartesianRunner | None = None,
        phase: float = 0.0,
    ) -> PeriodicCartesianRunner:
        """Return a :class:`PeriodicCartesianRunner` on the limit cycle at ``phase``.

        Parameters
        ----------
        period : float, optional
            New period (s).
        amplitude : float
            Factor on the demonstration's amplitudes, position and orientation alike.
        rest_position, rest_orientation : arrays (3,), (4,), optional
            A fixed rest pose (default: the demonstration's).
        rest : CartesianRunner, optional
            A discrete pose movement stepped along with the oscillation, whose pose is the moving
            rest pose (``rest_position`` and ``rest_orientation`` must then be omitted).
        phase : float
            Initial phase (rad).
        """
        self.check_fitted()
        scale = positive_float(amplitude, "amplitude")
        if rest is not None and (rest_position is not None or rest_orientation is not None):
            raise ValueError("give rest or a fixed rest_position/rest_orientation, not both")
        if rest is not None and not isinstance(rest, CartesianRunner):
            raise TypeError(f"rest must be a CartesianRunner, got {type(rest).__name__}")
        p, m = self._rest_pose(rest_position, rest_orientation)
        runner = self.dmp_.start(period=period, amplitude=self.dmp_.amplitude_ * scale,
                                 phase=phase)
        return PeriodicCartesianRunner(runner, self.dmp_.baseline_[:3], p, m, rest)

    def rollout(
        self,
        *,
        t_end: float | None = None,
        dt: float = 0.001,
        period: float | None = None,
        amplitude: float = 1.0,
        rest_position: np.ndarray | None = None,
        rest_orientation: np.ndarray | None = None,
        phase: float = 0.0,
    ) -> PoseTrajectory:
        """Replay the oscillation around a fixed rest pose (default one period).

        By the closed-form exact propagation of the rhythmic DMP.
        """
        self.check_fitted()
        scale = positive_float(amplitude, "amplitude")
        p, m = self._rest_pose(rest_position, rest_orientation)
        traj = self.dmp_.rollout(t_end=t_end, dt=dt, period=period,
                                 amplitude=self.dmp_.amplitude_ * scale, phase=phase)
        out = pose_samples(traj, m)
        return PoseTrajectory._from_checked(out.t, out.positions - self.dmp_.baseline_[:3] + p,
                              out.quaternions, out.velocities, out.angular_velocities,
                              out.accelerations, out.angular_accelerations)


class PeriodicCartesianRunner:
    """An oscillating pose in progress, optionally around a moving rest pose.

    The rhythmic runner (:attr:`runner`) may be modulated as usual (``runner.period``,
    ``runner.amplitude``); :meth:`step` returns the superposed pose.

    Accepted ranges: those of the rhythmic runner (a step of at most a twentieth of the fastest
    DOF's cycle, a period in ``[1e-9, 1e9]`` s, states and coupling terms of magnitude at most
    ``1e100``) and of the rest pose's runner; anything outside is refused with a ``ValueError``,
    and within, every returned value is finite. Each state returned is made of new arrays.
    """

    def __init__(self, runner: RhythmicRunner, baseline: np.ndarray, rest_position: np.ndarray,
                 rest_orientation: np.ndarray, rest: CartesianRunner | None = None) -> None:
        self.runner = runner
        self._baseline = np.array(baseline, float)
        self.rest = rest
        self._fixed = CartesianState(np.array(rest_position, float),
                                     np.array(rest_orientation, float), *np.zeros((4, 3)))
        self._state = self._combine(runner.y, runner.z / runner.tau, np.zeros(6), self._rest())

    def _rest(self) -> CartesianState:
        return self._fixed if self.rest is None else self.rest.state

    def _combine(self, y, yd, ydd, rest: CartesianState) -> CartesianState:
        r = y[3:]
        omega, alpha = world_rates(r, yd[3:], ydd[3:], rest.angular_velocity,
                                   rest.angular_acceleration)
        return CartesianState(
            rest.position + y[:3] - self._baseline,
            quat.product(quat.exp(r), rest.orientation),
            rest.velocity + yd[:3],
            omega,
            rest.acceleration + ydd[:3],
            alpha,
        )

    @property
    def state(self) -> CartesianState:
        """The current pose and its rates."""
        return self._state

    @property
    def phase(self) -> float:
        """The rhythmic phase, wrapped to ``[0, 2 pi)``."""
        return self.runner.phase

    @property
    def total_phase(self) -> float:
        """The unwrapped rhythmic phase."""
        return self.runner.total_phase

    def step(self, dt: float, *, coupling: np.ndarray | None = None) -> CartesianState:
        """Advance the oscillation (and the moving rest pose) by ``dt``.

        ``coupling`` (6,) is added to the rhythmic system's ``tau dz/dt`` of ``(p, r)``.
        """
        y, yd, ydd = self.runner.step(dt, coupling=coupling)
        rest = self._fixed if self.rest is None else self.rest.step(dt)
        self._state = self._combine(y, yd, ydd, rest)
        return self._state
