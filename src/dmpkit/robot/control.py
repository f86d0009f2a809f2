r"""Computed-torque control: MuJoCo inverse dynamics as feedforward plus low-gain PD.

The servo law of the "PD + feedforward" controller of the SL simulation and control software
that ran the Sarcos humanoid of Schaal (2006) [1]_, Section 2.2:

.. math::

    u = u_\mathrm{ff} + K_P (q_d - q) + K_D (\dot q_d - \dot q), \qquad
    u_\mathrm{ff} = \mathrm{InvDyn}(q_d, \dot q_d, \ddot q_d),

then :math:`u \leftarrow \mathrm{clip}(u, -u_\max, u_\max)`, and :math:`u \leftarrow 0` if any
entry of :math:`u` is NaN.

``InvDyn`` is ``mujoco.mj_inverse`` evaluated on a *scratch* ``MjData`` of a private copy of the
model (never the live simulation data), with contacts disabled in that copy: the feedforward is the
rigid-body model of the robot, as SL's recursive Newton-Euler, and contacts are left to the
feedback. Joint damping, armature and friction loss of the model are part of the inverse.

Integrators. ``mj_inverse`` inverts the continuous-time equation ``M qacc + c = tau + passive +
constraint``. MuJoCo's ``implicitfast`` and ``implicit`` integrators (and ``Euler`` with implicit
joint damping) treat damping implicitly, so the velocity actually reached after one step differs
from ``qvel + h qacc``. With the ``mjENBL_INVDISCRETE`` flag ``mj_inverse`` reads ``qacc`` as the
discrete velocity change ``(qvel_next - qvel) / h`` of the integrator in use and returns the force
that produces it. :class:`ComputedTorqueController` sets that flag on its private model copy
whenever the integrator is not RK4 (which has no discrete inverse).

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from dmpkit._validation import as_float_array, positive_float, vector
from dmpkit.robot.models import joint_ids

#: The servo rate of Schaal (2006) (Hz): the Sarcos humanoid ran its controller at 420 Hz.
CONTROL_RATE = 420.0
_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


@dataclass(frozen=True)
class JointMap:
    """Where each controlled hinge lives in ``qpos``, ``qvel`` and ``ctrl``.

    Attributes
    ----------
    names : tuple of str
        Joint names, in controller order.
    qpos, dof, actuator : int arrays
        ``qpos`` address, ``qvel``/DOF address and actuator index of each joint.
    gear : float array
        Joint torque per unit of ``ctrl`` (actuator gear times gain): ``ctrl = torque / gear``.
    qpos_index, dof_index, actuator_index : slice or int array
        The same addresses as a slice where they are contiguous (cheaper to index with).
    """

    names: tuple[str, ...]
    qpos: np.ndarray
    dof: np.ndarray
    actuator: np.ndarray
    gear: np.ndarray
    qpos_index: slice | np.ndarray = field(init=False, repr=False, compare=False)
    dof_index: slice | np.ndarray = field(init=False, repr=False, compare=False)
    actuator_index: slice | np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Resolve the index arrays of the joints' positions, velocities and actuators."""
        for name in ("qpos", "dof", "actuator"):
            object.__setattr__(self, name + "_index", _index(getattr(self, name)))

    @property
    def size(self) -> int:
        """Number of controlled joints."""
        return len(self.names)

    def subset(self, names) -> np.ndarray:
        """Positions of ``names`` inside this map (a ``ValueError`` names an unknown joint)."""
        index = {n: k for k, n in enumerate(self.names)}
        try:
            return np.array([index[n] for n in names], dtype=int)
        except KeyError as exc:
            raise ValueError(f"joints: unknown joint {exc.args[0]!r}") from None


def actuated_joints(model: mujoco.MjModel, joints=None) -> JointMap:
    """Return the hinge/slide joints driven by a joint-transmission actuator (all by default).

    Parameters
    ----------
    model : mujoco.MjModel
    joints : sequence of str, optional
        Joint names to control, in the order wanted; each must have exactly one actuator acting
        on it through a joint transmission.
    """
    by_joint: dict[int, list[int]] = {}
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT):
            by_joint.setdefault(int(model.actuator_trnid[a, 0]), []).append(a)
    if joints is None:
        ids = sorted(by_joint)
    else:
        ids = joint_ids(model, joints)
    for j in ids:
        if len(by_joint.get(j, [])) != 1:
            raise ValueError(
                f"joints: joint {model.joint(j).name!r} needs exactly one joint actuator, "
                f"has {len(by_joint.get(j, []))}"
            )
        if int(model.jnt_type[j]) not in _SCALAR_JOINTS:
            raise ValueError(f"joints: joint {model.joint(j).name!r} is not a hinge or slide")
        a = by_joint[j][0]
        plain = (
            int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE)
            and int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
            and int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
        )
        if not plain:
            raise ValueError(
                f"joints: the actuator of joint {model.joint(j).name!r} is not a torque motor "
                "(no activation dynamics, fixed gain, no bias), so ctrl is not a torque"
            )
    act = np.array([by_joint[j][0] for j in ids], dtype=int)
    return JointMap(
        names=tuple(model.joint(j).name for j in ids),
        qpos=np.array([model.jnt_qposadr[j] for j in ids], dtype=int),
        dof=np.array([model.jnt_dofadr[j] for j in ids], dtype=int),
        actuator=act,
        gear=model.actuator_gear[act, 0] * model.actuator_gainprm[act, 0],
    )


def torque_limits(model: mujoco.MjModel, joints: JointMap) -> np.ndarray:
    """Return the joint torque each actuator can really deliver.

    The tightest of its ``ctrlrange`` (times gear and gain), its ``forcerange`` (times gear) and the
    joint's ``actuatorfrcrange`` (the joint-level clamp that URDF importers produce from
    ``effort``), ``inf`` where none is set. MuJoCo applies all three silently, so the controller
    clips to this limit itself and counts the ticks where it does.
    """
    act = joints.actuator
    limit = np.full(joints.size, np.inf)
    ctrl = np.max(np.abs(model.actuator_ctrlrange[act]), axis=1) * np.abs(joints.gear)
    limit = np.where(model.actuator_ctrllimited[act].astype(bool), np.minimum(limit, ctrl), limit)
    force = np.max(np.abs(model.actuator_forcerange[act]), axis=1) * np.abs(
        model.actuator_gear[act, 0]
    )
    limit = np.where(model.actuator_forcelimited[act].astype(bool), np.minimum(limit, force), limit)
    jnt = model.actuator_trnid[act, 0]
    # The joint clamp applies to the total actuator force, |qfrc| <= max(|lo|, |hi|) here.
    joint = np.max(np.abs(model.jnt_actfrcrange[jnt]), axis=1)
    return np.where(model.jnt_actfrclimited[jnt].astype(bool), np.minimum(limit, joint), limit)


def uses_discrete_inverse(model: mujoco.MjModel) -> bool:
    """Return whether the model's integrator needs ``mjENBL_INVDISCRETE`` for ``mj_inverse``.

    That flag makes ``mj_inverse`` match one physics step of ``implicit``, ``implicitfast``, and
    ``Euler`` with implicit damping on.
    """
    integrator = model.opt.integrator
    if integrator == mujoco.mjtIntegrator.mjINT_RK4:
        return False
    if integrator == mujoco.mjtIntegrator.mjINT_EULER:
        eulerdamp_off = model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
        return bool(np.any(model.dof_damping > 0)) and not eulerdamp_off
    return True


def inverse_dynamics_model(model: mujoco.MjModel, *, discrete: bool | None = None):
    """Return a private copy of ``model`` for feedforward.

    Contacts off, ``mjENBL_INVDISCRETE`` on when ``discrete`` (default
    :func:`uses_discrete_inverse`).
    """
    inv = copy.deepcopy(model)
    inv.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    discrete = uses_discrete_inverse(model) if discrete is None else bool(discrete)
    if discrete:
        if model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            raise ValueError("discrete: MuJoCo has no discrete inverse for the RK4 integrator")
        inv.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_INVDISCRETE
    else:
        inv.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    return inv


def inverse_dynamics(
    model: mujoco.MjModel,
    scratch: mujoco.MjData,
    joints: JointMap,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
) -> np.ndarray:
    """Joint torques ``tau = M(q) qdd + c(q, qd) - passive(q, qd) - constraint``.

    Writes ``q``, ``qd``, ``qdd`` into the controlled entries of ``scratch`` (the other entries keep
    what ``scratch`` holds), runs ``mj_inverse`` and returns ``qfrc_inverse`` of the controlled
    DOFs. ``scratch`` must belong to ``model`` and must not be the live simulation data.
    """
    scratch.qpos[joints.qpos_index] = q
    scratch.qvel[joints.dof_index] = qd
    if joints.size < model.nv:
        scratch.qacc[:] = 0.0
    scratch.qacc[joints.dof_index] = qdd
    mujoco.mj_inverse(model, scratch)
    return scratch.qfrc_inverse[joints.dof_index].copy()


def pd_gains(
    model: mujoco.MjModel,
    joints: JointMap,
    q: np.ndarray | None = None,
    *,
    frequency: float = 2.0,
    damping_ratio: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Return low PD gains from a closed-loop error bandwidth.

    .. math::

        K_{P,i} = m_{ii}\, \omega^2, \qquad K_{D,i} = 2 \zeta\, m_{ii}\, \omega, \qquad
        \omega = 2 \pi f,

    with :math:`m_{ii}` the diagonal of the joint-space inertia (armature included) at posture
    ``q`` (default the model's ``qpos0``): each joint's error dynamics, decoupled, is then
    :math:`\ddot e + 2 \zeta \omega \dot e + \omega^2 e = 0`.
    """
    frequency = positive_float(frequency, "frequency")
    damping_ratio = positive_float(damping_ratio, "damping_ratio", allow_zero=True)
    data = mujoco.MjData(model)
    if q is not None:
        data.qpos[joints.qpos] = vector(q, "q", joints.size)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    diag = np.diag(full)[joints.dof]
    w = 2.0 * np.pi * frequency
    return diag * w**2, 2.0 * damping_ratio * diag * w


class ComputedTorqueController:
    """The "PD + feedforward" servo of SL on a MuJoCo model.

    Parameters
    ----------
    model : mujoco.MjModel
    joints : sequence of str, optional
        Controlled joints (default: every joint with a joint actuator).
    kp, kd : float or arrays, optional
        PD gains per joint; default :func:`pd_gains` with ``frequency`` and ``damping_ratio``.
    frequency, damping_ratio : float
        Closed-loop error bandwidth (Hz) and damping of the default gains (2 Hz, 1).
    feedforward : bool
        Add the inverse-dynamics torque (``False``: PD alone, for comparison).
    rate : float
        Controller rate in Hz (420, that of Schaal 2006); used by the execution loop.
    inverse_state : {"desired", "measured"}
        Evaluate ``M`` and ``c`` at the desired state (the default, as SL does) or at the measured
        one (classic computed torque), always with the desired acceleration.
    discrete_inverse : bool, optional
        Use MuJoCo's discrete inverse (default: :func:`uses_discrete_inverse`).
    torque_limit : float or array, optional
        Symmetric torque limit per joint; default :func:`torque_limits` (``ctrlrange``,
        ``forcerange`` and the joint's ``actuatorfrcrange``, whichever is tightest).

    Attributes
    ----------
    joints : JointMap
    n_ticks, n_saturated, n_nan : int
        Ticks computed, ticks where some torque was clipped, ticks zeroed by the NaN guard.
    last_feedforward, last_torque : arrays
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        joints=None,
        kp=None,
        kd=None,
        frequency: float = 2.0,
        damping_ratio: float = 1.0,
        feedforward: bool = True,
        rate: float = CONTROL_RATE,
        inverse_state: str = "desired",
        discrete_inverse: bool | None = None,
        torque_limit=None,
    ) -> None:
        if inverse_state not in ("desired", "measured"):
            raise ValueError(
                f"inverse_state must be 'desired' or 'measured', got {inverse_state!r}"
            )
        self.model = model
        self.joints = actuated_joints(model, joints)
        n = self.joints.size
        default_kp, default_kd = pd_gains(
            model, self.joints, frequency=frequency, damping_ratio=damping_ratio
        )
        self.kp = default_kp if kp is None else _per_joint(kp, "kp", n)
        self.kd = default_kd if kd is None else _per_joint(kd, "kd", n)
        self.feedforward = bool(feedforward)
        self.rate = positive_float(rate, "rate")
        self.inverse_state = inverse_state
        self.inverse_model = inverse_dynamics_model(model, discrete=discrete_inverse)
        self.scratch = mujoco.MjData(self.inverse_model)
        if torque_limit is None:
            self.torque_limit = torque_limits(model, self.joints)
        else:
            self.torque_limit = _per_joint(torque_limit, "torque_limit", n)
        self.n_ticks = self.n_saturated = self.n_nan = 0
        self.last_feedforward = np.zeros(n)
        self.last_torque = np.zeros(n)

    @property
    def period(self) -> float:
        """Controller period ``1 / rate`` (s): 2.38 ms at 420 Hz."""
        return 1.0 / self.rate

    @property
    def discrete_inverse(self) -> bool:
        """Whether the feedforward uses MuJoCo's discrete inverse."""
        return bool(self.inverse_model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_INVDISCRETE)

    def feedforward_torque(self, q, qd, qdd, data: mujoco.MjData | None = None) -> np.ndarray:
        """Return ``InvDyn(q, qd, qdd)`` evaluated on the scratch data.

        The uncontrolled DOFs (e.g. a free ball) are copied from ``data`` when given. ``q``,
        ``qd`` and ``qdd`` hold one finite value per controlled joint (a scalar applies to
        all); a NaN or an inf is refused with a ``ValueError`` naming the argument (the servo
        loop's :meth:`torque` guards its own inputs instead).
        """
        n = self.joints.size
        q, qd, qdd = (
            _joint_values(value, name, n) for value, name in ((q, "q"), (qd, "qd"), (qdd, "qdd"))
        )
        return self._feedforward(q, qd, qdd, data)

    def _feedforward(self, q, qd, qdd, data: mujoco.MjData | None) -> np.ndarray:
        """:meth:`feedforward_torque` unchecked (the servo tick checks its sum afterwards)."""
        if data is not None and self.joints.size < self.model.nv:
            self.scratch.qpos[:] = data.qpos
            self.scratch.qvel[:] = data.qvel
        return inverse_dynamics(self.inverse_model, self.scratch, self.joints, q, qd, qdd)

    def torque(self, data: mujoco.MjData, q_des, qd_des, qdd_des) -> np.ndarray:
        """Return the clipped, NaN-guarded servo torque for the live state in ``data``."""
        jm = self.joints
        q, qd = data.qpos[jm.qpos_index], data.qvel[jm.dof_index]
        u = self.kp * (q_des - q) + self.kd * (qd_des - qd)
        if self.feedforward:
            if self.inverse_state == "desired":
                ff = self._feedforward(q_des, qd_des, qdd_des, data)
            else:
                ff = self._feedforward(q, qd, qdd_des, data)
            u = u + ff
            self.last_feedforward = ff
        self.n_ticks += 1
        if not math.isfinite(u.sum()):  # a NaN or an inf anywhere makes the sum non-finite
            self.n_nan += 1
            u = np.zeros_like(u)
        if (np.abs(u) > self.torque_limit).any():
            self.n_saturated += 1
            u = np.minimum(np.maximum(u, -self.torque_limit), self.torque_limit)
        self.last_torque = u
        return u

    def apply(self, data: mujoco.MjData, q_des, qd_des, qdd_des) -> np.ndarray:
        """Compute :meth:`torque` and write it into ``data.ctrl``; returns the torque."""
        u = self.torque(data, q_des, qd_des, qdd_des)
        data.ctrl[self.joints.actuator_index] = u / self.joints.gear
        return u


def _joint_values(value, name: str, n: int) -> np.ndarray:
    """``value`` as ``n`` finite joint values (a scalar applies to every joint)."""
    arr = as_float_array(value, name, ndim=(0, 1))
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(
            f"{name} must have {n} entries (one per controlled joint), got shape {arr.shape}"
        )
    return arr


def _index(addresses: np.ndarray) -> slice | np.ndarray:
    """``addresses`` as a slice when they are consecutive, else unchanged."""
    if addresses.size and np.array_equal(
        addresses, np.arange(addresses[0], addresses[0] + addresses.size)
    ):
        return slice(int(addresses[0]), int(addresses[0]) + addresses.size)
    return addresses


def _per_joint(value, name: str, n: int) -> np.ndarray:
    """Return a finite, non-negative value per joint; a scalar applies to every joint."""
    arr = np.atleast_1d(as_float_array(value, name, ndim=(0, 1)))
    if arr.size == 1:
        arr = np.full(n, arr[0])
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have {n} entries, got shape {arr.shape}")
    if np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0, got {arr.min()}")
    return arr
