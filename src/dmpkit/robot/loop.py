"""The execution loop: primitives drive a simulated robot through the computed-torque controller.

Every primitive is a *runner* (the house's online API, the protocol
:class:`~dmpkit.primitives.runner.Runner`): an object whose ``.step(dt, **kwargs)`` advances it
by ``dt`` and returns the desired ``(y, yd, ydd)``, which it keeps as ``y``, ``yd``, ``ydd``;
``DiscreteDMP(...).fit(...).start()`` gives one. A runner is *bound* to a set of joints. At
each controller tick (420 Hz by default):

1. the sensor events of :meth:`ExecutionLoop.on` are checked (a condition on a measured signal,
   e.g. the velocity zero crossing of a stick tip), then the tick callbacks run
   (``callback(loop)``); both read the simulated sensors (``loop.q``, ``loop.qd``,
   ``loop.site(...)``, ``loop.site_velocity(...)``, ``loop.body_velocity(...)``,
   ``loop.contacts``) and may bind or unbind runners, e.g. to trigger a discrete movement at an
   impact;
2. each bound runner steps by the controller period, with the keyword arguments its ``kwargs``
   function returns for this tick (coupling terms from the sensors, ``measured=`` for phase
   stopping, ...);
3. the outputs of all runners bound to a joint are *added* (the superposition
   ``theta = theta_o + theta_r`` of Schaal 2006, Section 2.1); a joint with no runner holds the
   posture it had when the loop was made;
4. the controller turns the desired state into torques, which are held (zero-order hold) over the
   physics steps until the next tick.

The physics step is the model's ``opt.timestep`` (1 ms in the models of this package) and need not
divide the controller period: a tick happens at the first physics step at or after ``k / rate``, and
the desired state is extrapolated over the delay (``q_d + delta qd_d + delta^2 qdd_d / 2``).
Contacts are checked after every physics step and merged per physical contact
(:class:`ContactEvent`, with onset, end, impulse and peak force).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from dmpkit._validation import choice, positive_float
from dmpkit.data.trajectory import Trajectory
from dmpkit.primitives.events import Snapshot
from dmpkit.primitives.runner import Runner
from dmpkit.robot.control import ComputedTorqueController


@dataclass
class ContactEvent:
    """One physical contact between two geoms, from its onset to its end.

    MuJoCo's soft contacts chatter: two geoms that hit touch, separate for a physics step or two
    and touch again. The loop merges touches of the same geom pair that are less than its
    ``contact_merge_gap`` apart into one event, so one hit is one event.

    Attributes
    ----------
    t : float
        Onset (s, simulation clock): the time of the first physics state with the contact.
    geom1, geom2 : str
        The geoms, in the order of their ids.
    position : array (3,)
        Contact point at the onset (world frame).
    normal_force : float
        Normal force at the onset (N).
    t_end : float or None
        Time of the first state without the contact after its last touch; ``None`` while the
        contact lasts.
    impulse : float
        Normal impulse ``sum_k F_k h`` over the physics steps of all touches (N s).
    peak_force : float
        Largest normal force (N), summed over the pair's contact points in one step.
    peak_position : array (3,)
        Contact point (force-weighted over the pair's points) at the peak force.
    normal : array (3,)
        Contact normal at the peak force, pointing from ``geom1`` to ``geom2``.
    touches : int
        Number of touches merged into this event.
    """

    t: float
    geom1: str
    geom2: str
    position: np.ndarray
    normal_force: float
    t_end: float | None = None
    impulse: float = 0.0
    peak_force: float = 0.0
    peak_position: np.ndarray | None = None
    normal: np.ndarray | None = None
    touches: int = 1

    @property
    def active(self) -> bool:
        """True while the contact lasts."""
        return self.t_end is None

    @property
    def duration(self) -> float:
        """``t_end - t`` (s); ``nan`` while the contact lasts."""
        return float("nan") if self.t_end is None else self.t_end - self.t

    def involves(self, geom: str) -> bool:
        """Return True when ``geom`` is one of the two geoms."""
        return geom in (self.geom1, self.geom2)

    def other(self, geom: str) -> str:
        """Return the geom touching ``geom`` (``ValueError`` when it is not in the contact)."""
        if geom == self.geom1:
            return self.geom2
        if geom == self.geom2:
            return self.geom1
        raise ValueError(f"geom: {geom!r} is not in the contact {self.geom1!r}-{self.geom2!r}")


@dataclass
class SensorEvent:
    """A condition on a measured signal, checked at the start of every tick, and its action.

    ``signal(loop) -> (y, yd)`` is the measured position and velocity (a site's position and
    linear velocity, joint angles and velocities, ...); the condition is one of
    :mod:`dmpkit.primitives.events` (``condition(before, after) -> bool`` on two
    :class:`~dmpkit.primitives.events.Snapshot`, taken at consecutive ticks), so
    ``VelocityZeroCrossing(2, "rising")`` on a stick tip fires at the bottom of a stroke as
    measured, not as planned. ``action(loop)`` runs in the tick that detects the condition, before
    the runners step. After firing, the event stays quiet for ``refractory`` seconds.
    """

    signal: Callable[[ExecutionLoop], tuple[np.ndarray, np.ndarray]]
    condition: Callable[[Snapshot, Snapshot], bool]
    action: Callable[[ExecutionLoop], object]
    refractory: float = 0.0
    once: bool = False
    name: str = ""
    times: list[float] = field(default_factory=list)
    last: Snapshot | None = None

    @property
    def active(self) -> bool:
        """Whether the event may still fire (not a ``once`` event that has fired)."""
        return not (self.once and self.times)

    def check(self, loop: ExecutionLoop) -> bool:
        """Take this tick's snapshot; fire the action if the condition holds.

        Returns whether it fired.
        """
        y, yd = self.signal(loop)
        now = Snapshot(loop.t, np.asarray(y, float), np.asarray(yd, float), None)
        before, self.last = self.last, now
        if before is None or not self.active:
            return False
        if self.times and now.t - self.times[-1] < self.refractory:
            return False
        if not self.condition(before, now):
            return False
        self.times.append(now.t)
        self.action(loop)
        return True


@dataclass
class Binding:
    """A runner driving some joints of the loop's controller."""

    runner: Runner
    joints: tuple[str, ...]
    index: np.ndarray
    kwargs: Callable[[ExecutionLoop], dict] | None = None
    fresh: bool = True


@dataclass
class ExecutionLog:
    """What one :meth:`ExecutionLoop.run` recorded, one row per controller tick.

    Attributes
    ----------
    t : array (T,)
        Tick times (s, simulation clock).
    q, qd : arrays (T, n)
        Measured joint positions and velocities (controller joint order, ``joint_names``).
    q_des, qd_des, qdd_des : arrays (T, n)
        Desired state sent to the controller.
    torque : array (T, n)
    qpos : array (T, nq)
        The full configuration (free bodies included), for rendering.
    sites : dict of str to array (T, 3)
        Recorded site positions.
    contacts : list of ContactEvent
        Contacts that began during the run, checked at every physics step, touches merged (one
        still lasting at the end of the run has ``t_end = None``).
    controller_time : array (T,)
        Wall time (s) of each tick's own work: runner steps, inverse dynamics and PD.
    wall_time, cpu_time, sim_time : float
        Wall-clock, process CPU and simulated duration of the run.
    site_velocities : dict of str to array (T, 3)
        Linear velocities (world frame, m/s) of the recorded sites.
    tick_time : array (T,)
        Wall time (s) of the whole tick: sensor events, callbacks and the controller's work.
    tick_cpu_time : array (T,)
        CPU time of this thread (s) for the same work: what the tick costs on a core of its
        own, without the time other processes take the core away (``time.thread_time``).
    """

    joint_names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    torque: np.ndarray
    qpos: np.ndarray
    sites: dict[str, np.ndarray]
    contacts: list[ContactEvent]
    controller_time: np.ndarray
    wall_time: float
    cpu_time: float
    sim_time: float
    site_velocities: dict[str, np.ndarray] = field(default_factory=dict)
    tick_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tick_cpu_time: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second (> 1: faster than real time)."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def cpu_real_time_factor(self) -> float:
        """Simulated seconds per second of this process's CPU time.

        The real-time factor on a core of its own, unaffected by other load on the machine.
        """
        return self.sim_time / self.cpu_time if self.cpu_time > 0 else float("inf")

    @property
    def tracking_error(self) -> np.ndarray:
        """``q_des - q`` at every tick, shape (T, n)."""
        return self.q_des - self.q

    def joint_trajectory(self) -> Trajectory:
        """Measured joint trajectory as a :class:`~dmpkit.Trajectory` (t, q, qd)."""
        return Trajectory(self.t, self.q, self.qd)

    def site_trajectory(self, name: str) -> Trajectory:
        """Cartesian trajectory of a recorded site."""
        if name not in self.sites:
            raise ValueError(f"name: site {name!r} was not recorded; recorded: {list(self.sites)}")
        return Trajectory(self.t, self.sites[name])


class TrajectoryRunner:
    """A recorded trajectory replayed as a runner.

    ``step(dt)`` returns the sample at ``t + dt``, linearly interpolated, and holds the last sample
    (at rest) after the end.
    """

    def __init__(self, trajectory: Trajectory) -> None:
        if not isinstance(trajectory, Trajectory):
            raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
        if trajectory.yd is None or trajectory.ydd is None:
            raise ValueError("trajectory must carry velocities and accelerations")
        self.trajectory = trajectory
        self.t = float(trajectory.t[0])
        self.y, self.yd, self.ydd = self._at(self.t)

    def _at(self, t: float):
        tr = self.trajectory
        if t >= tr.t[-1]:
            return tr.y[-1].copy(), np.zeros(tr.n_dof), np.zeros(tr.n_dof)
        return tuple(
            np.array([np.interp(t, tr.t, col) for col in arr.T]) for arr in (tr.y, tr.yd, tr.ydd)
        )

    def step(self, dt: float):
        """Advance by ``dt`` and return the sample ``(y, yd, ydd)`` there."""
        self.t += positive_float(dt, "dt")
        self.y, self.yd, self.ydd = self._at(self.t)
        return self.y.copy(), self.yd.copy(), self.ydd.copy()


NONFINITE_ACTIONS = ("raise", "stop")


class NonFiniteCommandError(FloatingPointError):
    """A bound runner commanded a NaN or infinite position, velocity or acceleration."""


class ExecutionLoop:
    """Runs bound primitives on a MuJoCo robot through a :class:`ComputedTorqueController`.

    Parameters
    ----------
    model : mujoco.MjModel
    controller : ComputedTorqueController, optional
        Default: ``ComputedTorqueController(model)`` (all actuated joints, 420 Hz, 2 Hz gains).
    data : mujoco.MjData, optional
        Live simulation data (default: a new one at the model's first keyframe, if any).
    sites : sequence of str
        Sites whose positions are recorded at every tick.
    callbacks : sequence of callables
        ``callback(loop)`` run at the start of every tick (after the sensor events of :meth:`on`).
    contact_merge_gap : float
        Touches of the same two geoms that separate for at most this long (s) are one physical
        contact (:class:`ContactEvent`). Default 10 ms, many times the chatter of MuJoCo's soft
        contacts at a 1 ms step and shorter than any two deliberate hits.
    on_nonfinite : {"raise", "stop"}
        What the first non-finite command of a bound runner does (a NaN from a runner would
        otherwise become zero torque and let the robot fall): ``"raise"``
        :class:`NonFiniteCommandError` (default), or ``"stop"``: warn once
        (``RuntimeWarning``), end :meth:`run` before that command is applied and record the
        reason in :attr:`stopped`.

    Notes
    -----
    With every integrator but RK4 a physics step is split (``mj_step1`` / ``mj_step2``): the tick
    runs after the positions and velocities of the current state are propagated, so
    :meth:`site`, :meth:`site_velocity` and :meth:`body_velocity` are those of the tick's own
    state. With RK4 (no split step) they are one physics step old.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        controller: ComputedTorqueController | None = None,
        *,
        data: mujoco.MjData | None = None,
        sites: Sequence[str] = (),
        callbacks: Sequence[Callable[[ExecutionLoop], None]] = (),
        contact_merge_gap: float = 0.01,
        on_nonfinite: str = "raise",
    ) -> None:
        self.on_nonfinite = choice(on_nonfinite, "on_nonfinite", NONFINITE_ACTIONS)
        self.stopped: str | None = None
        self.model = model
        self.controller = ComputedTorqueController(model) if controller is None else controller
        if self.controller.model is not model:
            raise ValueError("controller must be built for the same model as the loop")
        if data is None:
            data = mujoco.MjData(model)
            if model.nkey > 0:
                mujoco.mj_resetDataKeyframe(model, data, 0)
        self.data = data
        mujoco.mj_forward(model, data)
        self.site_ids = {}
        for name in sites:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
            if sid < 0:
                raise ValueError(f"sites: the model has no site {name!r}")
            self.site_ids[name] = sid
        self.callbacks = list(callbacks)
        self.bindings: list[Binding] = []
        jm = self.controller.joints
        self.hold = data.qpos[jm.qpos].copy()
        self.q_des = self.hold.copy()
        self.qd_des = np.zeros(jm.size)
        self.qdd_des = np.zeros(jm.size)
        self.tick = 0
        self._t0 = float(data.time)
        self.contacts: list[ContactEvent] = []
        self.contact_merge_gap = positive_float(
            contact_merge_gap, "contact_merge_gap", allow_zero=True
        )
        self._open: dict[tuple[int, int], ContactEvent] = {}
        self._closed: dict[tuple[int, int], ContactEvent] = {}
        self.events: list[SensorEvent] = []
        self._split = int(model.opt.integrator) != int(mujoco.mjtIntegrator.mjINT_RK4)
        self._vel = np.zeros(6)

    # ------------------------------------------------------------------ sensors
    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the controlled joints."""
        return self.controller.joints.names

    @property
    def t(self) -> float:
        """Simulation time (s)."""
        return float(self.data.time)

    @property
    def q(self) -> np.ndarray:
        """Measured positions of the controlled joints."""
        return self.data.qpos[self.controller.joints.qpos].copy()

    @property
    def qd(self) -> np.ndarray:
        """Measured velocities of the controlled joints."""
        return self.data.qvel[self.controller.joints.dof].copy()

    def joint_index(self, joints: Sequence[str]) -> np.ndarray:
        """Positions of named joints in the controller's joint vector."""
        return self.controller.joints.subset(joints)

    def site(self, name: str) -> np.ndarray:
        """Return the current world position of a site."""
        return self.data.site_xpos[self._id(mujoco.mjtObj.mjOBJ_SITE, name, "site")].copy()

    def site_velocity(self, name: str, *, angular: bool = False) -> np.ndarray:
        """Measured velocity of a site in the world frame.

        Linear (m/s) at the site, or angular (rad/s) with ``angular=True`` (``mj_objectVelocity``).
        """
        return self._velocity(mujoco.mjtObj.mjOBJ_SITE, name, "site", angular)

    def body_velocity(self, name: str, *, angular: bool = False) -> np.ndarray:
        """Measured velocity of a body's frame origin in the world frame.

        Linear (m/s), or angular (rad/s) with ``angular=True``.
        """
        return self._velocity(mujoco.mjtObj.mjOBJ_BODY, name, "body", angular)

    def _id(self, kind, name: str, what: str) -> int:
        if not isinstance(name, str):
            raise TypeError(f"name: a {what} name must be a string, got {type(name).__name__}")
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise ValueError(f"name: the model has no {what} {name!r}")
        return i

    def _velocity(self, kind, name: str, what: str, angular: bool) -> np.ndarray:
        mujoco.mj_objectVelocity(
            self.model, self.data, kind, self._id(kind, name, what), self._vel, 0
        )
        return self._vel[:3].copy() if angular else self._vel[3:].copy()

    @property
    def active_contacts(self) -> list[ContactEvent]:
        """The contacts that last now."""
        return list(self._open.values())

    # ------------------------------------------------------------------ state
    def set_state(self, q, qd=None, joints: Sequence[str] | None = None) -> None:
        """Place the robot at measured positions ``q`` (and velocities ``qd``, default zero).

        On ``joints`` (default all the loop's joints). The desired state and the held posture of
        those joints become the same, so nothing jumps at the next tick.
        """
        index = np.arange(self.controller.joints.size) if joints is None else self._joints(joints)
        q = np.asarray(q, float).reshape(-1)
        qd = np.zeros(index.size) if qd is None else np.asarray(qd, float).reshape(-1)
        for name, value in (("q", q), ("qd", qd)):
            if value.shape != (index.size,):
                raise ValueError(f"{name} must have {index.size} values, got {value.size}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be finite")
        jm = self.controller.joints
        self.data.qpos[jm.qpos[index]] = q
        self.data.qvel[jm.dof[index]] = qd
        mujoco.mj_forward(self.model, self.data)
        self.hold[index] = q
        self.q_des = self.q_des.copy()
        self.qd_des = self.qd_des.copy()
        self.qdd_des = self.qdd_des.copy()
        self.q_des[index], self.qd_des[index], self.qdd_des[index] = q, qd, 0.0

    def start_from(
        self, runner: Runner, joints: Sequence[str] | None = None, *, settle: float = 0.0
    ) -> None:
        """Start the robot in the current state of ``runner`` (its ``y`` and ``yd``).

        On ``joints`` (default all the loop's joints).

        With ``settle > 0`` the robot is placed at ``y`` at rest and held there for ``settle``
        seconds of simulation (bound runners paused, nothing recorded), so it starts from a
        physically settled state (contacts, gravity sag of the low-gain servo) rather than an
        exact one; the velocity ``yd`` is then only reached at the runner's first step.
        """
        y = getattr(runner, "y", None)
        if y is None:
            raise TypeError("runner must have a y attribute (its current position)")
        settle = positive_float(settle, "settle", allow_zero=True)
        yd = getattr(runner, "yd", None)
        self.set_state(y, None if settle > 0 or yd is None else yd, joints)
        if settle > 0:
            bindings, self.bindings = self.bindings, []
            try:
                self.run(settle)
            finally:
                self.bindings = bindings

    def _joints(self, joints: Sequence[str]) -> np.ndarray:
        if isinstance(joints, str):
            raise TypeError("joints must be a sequence of joint names, got a string")
        return self.joint_index(tuple(joints))

    # ------------------------------------------------------------------ events
    def on(
        self,
        condition: Callable[[Snapshot, Snapshot], bool],
        action: Callable[[ExecutionLoop], object],
        *,
        site: str | None = None,
        body: str | None = None,
        joints: Sequence[str] | None = None,
        signal: Callable[[ExecutionLoop], tuple[np.ndarray, np.ndarray]] | None = None,
        refractory: float = 0.0,
        once: bool = False,
        name: str = "",
    ) -> SensorEvent:
        """Run ``action(loop)`` at every tick in which ``condition`` holds on a measured signal.

        Exactly one source: a ``site`` or ``body`` (position and linear velocity, world frame),
        ``joints`` (measured angles and velocities, in the given order) or a ``signal(loop) ->
        (y, yd)`` of one's own. ``VelocityZeroCrossing(2, "rising")`` on a stick-tip site fires
        in the first tick after the tip's measured vertical velocity turns from downward to
        upward: the bottom of a stroke, the moment of impact (Schaal 2006, Section 2.2).
        """
        given = [x is not None for x in (site, body, joints, signal)]
        if sum(given) != 1:
            raise ValueError("give exactly one of site, body, joints or signal")
        if not callable(condition):
            raise TypeError("condition must be callable, condition(before, after) -> bool")
        if not callable(action):
            raise TypeError("action must be callable, action(loop)")
        if site is not None:
            self._id(mujoco.mjtObj.mjOBJ_SITE, site, "site")

            def signal(lp, _s=site):
                return lp.site(_s), lp.site_velocity(_s)

        elif body is not None:
            bid = self._id(mujoco.mjtObj.mjOBJ_BODY, body, "body")

            def signal(lp, _b=body, _i=bid):
                return lp.data.xpos[_i].copy(), lp.body_velocity(_b)

        elif joints is not None:
            index = self._joints(joints)

            def signal(lp, _i=index):
                return lp.q[_i], lp.qd[_i]

        elif not callable(signal):
            raise TypeError("signal must be callable, signal(loop) -> (y, yd)")
        event = SensorEvent(
            signal,
            condition,
            action,
            positive_float(refractory, "refractory", allow_zero=True),
            bool(once),
            name or type(condition).__name__,
        )
        self.events.append(event)
        return event

    # ------------------------------------------------------------------ primitives
    def bind(
        self,
        runner: Runner,
        joints: Sequence[str],
        *,
        kwargs: Callable[[ExecutionLoop], dict] | None = None,
    ) -> Binding:
        """Let ``runner`` drive ``joints`` from the next tick on.

        The runner's output at the tick it is bound is its current state (its ``y``, ``yd``,
        ``ydd`` attributes, when it has them); from the following tick it is stepped by the
        controller period. ``kwargs(loop)`` returns the keyword arguments of each step.
        """
        if not callable(getattr(runner, "step", None)):
            raise TypeError("runner must have a step(dt, ...) method")
        if isinstance(joints, str):
            raise TypeError("joints must be a sequence of joint names, got a string")
        joints = tuple(joints)
        binding = Binding(runner, joints, self.joint_index(joints), kwargs)
        self.bindings.append(binding)
        return binding

    def unbind(self, binding: Binding) -> None:
        """Stop a binding.

        Its joints hold the desired posture they last had if nothing else drives them.
        """
        self.bindings.remove(binding)
        driven = set()
        for b in self.bindings:
            driven.update(b.index.tolist())
        free = np.setdiff1d(binding.index, np.fromiter(driven, int, len(driven)))
        self.hold[free] = self.q_des[free]

    # ------------------------------------------------------------------ running
    def _desired(self) -> None:
        """Step every binding and superimpose their outputs (step 2-3 of the tick)."""
        period = self.controller.period
        n = self.controller.joints.size
        q = np.zeros(n)
        qd = np.zeros(n)
        qdd = np.zeros(n)
        driven = np.zeros(n, dtype=bool)
        for b in self.bindings:
            if b.fresh:
                b.fresh = False
                runner = b.runner
                y = getattr(runner, "y", None)
                if y is None:
                    y = self.data.qpos[self.controller.joints.qpos[b.index]]
                yd = getattr(runner, "yd", None)
                ydd = getattr(runner, "ydd", None)
                out = (
                    np.asarray(y, float),
                    np.zeros(b.index.size) if yd is None else np.asarray(yd, float),
                    np.zeros(b.index.size) if ydd is None else np.asarray(ydd, float),
                )
            else:
                extra = {} if b.kwargs is None else b.kwargs(self)
                out = b.runner.step(period, **extra)
            if not math.isfinite(float(np.sum(out[0]) + np.sum(out[1]) + np.sum(out[2]))):
                raise NonFiniteCommandError(
                    f"tick {self.tick} (t = {self.t:.6g} s): the {type(b.runner).__name__} bound "
                    f"to {', '.join(b.joints)} commanded a non-finite state (y = "
                    f"{np.asarray(out[0]).tolist()})"
                )
            q[b.index] += out[0]
            qd[b.index] += out[1]
            qdd[b.index] += out[2]
            driven[b.index] = True
        q[~driven] = self.hold[~driven]
        self.q_des, self.qd_des, self.qdd_des = q, qd, qdd

    def _check_contacts(self, now: float) -> None:
        """Update the contact events from the contacts of the state at time ``now``.

        Called after a physics step, whose forward pass found them and computed their forces.
        """
        model, data = self.model, self.data
        touching: dict[tuple[int, int], list] = {}
        force = np.zeros(6)
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            pair, sign = ((g1, g2), 1.0) if g1 <= g2 else ((g2, g1), -1.0)
            mujoco.mj_contactForce(model, data, i, force)
            f = max(float(force[0]), 0.0)
            entry = touching.setdefault(pair, [0.0, np.zeros(3), c.pos.copy(), np.zeros(3)])
            entry[0] += f
            entry[1] += f * c.pos
            entry[3] += sign * f * c.frame[:3]
        h = float(model.opt.timestep)
        for pair, (f, weighted, first_pos, normal) in touching.items():
            event = self._open.get(pair)
            if event is None:
                last = self._closed.pop(pair, None)
                if last is not None and now - last.t_end <= self.contact_merge_gap + 0.5 * h:
                    event = last
                    event.t_end = None
                    event.touches += 1
                else:
                    event = ContactEvent(
                        now, model.geom(pair[0]).name, model.geom(pair[1]).name, first_pos, f
                    )
                    self.contacts.append(event)
                self._open[pair] = event
            event.impulse += f * h
            if f > event.peak_force or event.peak_position is None:
                event.peak_force = f
                event.peak_position = weighted / f if f > 0 else first_pos
                norm = np.linalg.norm(normal)
                event.normal = normal / norm if norm > 0 else normal
        for pair in [p for p in self._open if p not in touching]:
            event = self._open.pop(pair)
            event.t_end = now
            self._closed[pair] = event

    def run(self, duration: float) -> ExecutionLog:
        """Simulate ``duration`` seconds; returns the log of this run."""
        duration = positive_float(duration, "duration")
        model, data, ctrl = self.model, self.data, self.controller
        period = ctrl.period
        h = model.opt.timestep
        t_end = data.time + duration
        rec = _Recorder(ctrl.joints.size, list(self.site_ids))
        n_contacts = len(self.contacts)
        wall0 = time.perf_counter()
        cpu0 = time.process_time()
        sim0 = data.time
        next_tick = self._t0 + self.tick * period
        while data.time < t_end - 0.5 * h:
            if self._split:
                mujoco.mj_step1(model, data)
            if data.time >= next_tick - 1e-9 * period:
                e0 = time.perf_counter()
                e0_cpu = time.thread_time()
                for event in self.events:
                    event.check(self)
                for fn in self.callbacks:
                    fn(self)
                c0 = time.perf_counter()
                try:
                    self._desired()
                except NonFiniteCommandError as exc:
                    if self.on_nonfinite == "raise":
                        raise
                    self.stopped = str(exc)
                    warnings.warn(f"run stopped: {exc}", RuntimeWarning, stacklevel=2)
                    break
                delay = data.time - (self._t0 + self.tick * period)
                q_des = self.q_des + delay * (self.qd_des + 0.5 * delay * self.qdd_des)
                qd_des = self.qd_des + delay * self.qdd_des
                torque = ctrl.apply(data, q_des, qd_des, self.qdd_des)
                c1 = time.perf_counter()
                rec.controller_time.append(c1 - c0)
                rec.tick_time.append(c1 - e0)
                rec.tick_cpu_time.append(time.thread_time() - e0_cpu)
                rec.add(self, torque)
                self.tick += 1
                next_tick = self._t0 + self.tick * period
            state_time = float(data.time)
            if self._split:
                mujoco.mj_step2(model, data)
            else:
                mujoco.mj_step(model, data)
            self._check_contacts(state_time)
        wall = time.perf_counter() - wall0
        return rec.log(self, wall, time.process_time() - cpu0, data.time - sim0, n_contacts)


@dataclass
class _Recorder:
    n: int
    site_names: list[str]
    rows: dict[str, list] = field(default_factory=dict)
    controller_time: list[float] = field(default_factory=list)
    tick_time: list[float] = field(default_factory=list)
    tick_cpu_time: list[float] = field(default_factory=list)

    def add(self, loop: ExecutionLoop, torque: np.ndarray) -> None:
        row = {
            "t": loop.t,
            "q": loop.q,
            "qd": loop.qd,
            "q_des": loop.q_des,
            "qd_des": loop.qd_des,
            "qdd_des": loop.qdd_des,
            "torque": torque,
            "qpos": loop.data.qpos.copy(),
        }
        for name in self.site_names:
            row["site:" + name] = loop.data.site_xpos[loop.site_ids[name]].copy()
            row["site_velocity:" + name] = loop.site_velocity(name)
        for key, value in row.items():
            self.rows.setdefault(key, []).append(value)

    def log(
        self, loop: ExecutionLoop, wall: float, cpu: float, sim: float, n_contacts: int
    ) -> ExecutionLog:
        def arr(key, width):
            values = self.rows.get(key, [])
            return np.array(values, dtype=float) if values else np.zeros((0, width))

        return ExecutionLog(
            joint_names=loop.joint_names,
            t=np.array(self.rows.get("t", []), dtype=float),
            q=arr("q", self.n),
            qd=arr("qd", self.n),
            q_des=arr("q_des", self.n),
            qd_des=arr("qd_des", self.n),
            qdd_des=arr("qdd_des", self.n),
            torque=arr("torque", self.n),
            qpos=arr("qpos", loop.model.nq),
            sites={name: arr("site:" + name, 3) for name in self.site_names},
            contacts=loop.contacts[n_contacts:],
            controller_time=np.array(self.controller_time),
            wall_time=wall,
            cpu_time=cpu,
            sim_time=sim,
            site_velocities={name: arr("site_velocity:" + name, 3) for name in self.site_names},
            tick_time=np.array(self.tick_time),
            tick_cpu_time=np.array(self.tick_cpu_time),
        )
