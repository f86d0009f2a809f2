"""The execution loop: primitives drive a simulated robot through the computed-torque controller.

Every primitive is a *runner* (the house's online API): an object whose
``.step(dt, **kwargs)`` advances it by ``dt`` and returns the desired ``(y, yd, ydd)``;
``DiscreteDMP(...).fit(...).start()`` gives one. A runner is *bound* to a set of joints. At
each controller tick (420 Hz by default):

1. the tick callbacks run (``callback(loop)``): they read the simulated sensors (``loop.q``,
   ``loop.qd``, ``loop.site(...)``, ``loop.contacts``) and may bind or unbind runners, e.g. to
   trigger a discrete movement at an impact;
2. each bound runner steps by the controller period, with the keyword arguments its ``kwargs``
   function returns for this tick (coupling terms from the sensors, ``measured=`` for phase
   stopping, ...);
3. the outputs of all runners bound to a joint are *added* (the paper's superposition
   ``theta = theta_o + theta_r``); a joint with no runner holds the posture it had when the loop
   was made;
4. the controller turns the desired state into torques, which are held (zero-order hold) over the
   physics steps until the next tick.

The physics step is the model's ``opt.timestep`` (1 ms in the models of this package) and need not
divide the controller period: a tick happens at the first physics step at or after ``k / rate``, and
the desired state is extrapolated over the delay (``q_d + delta qd_d + delta^2 qdd_d / 2``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from dmpkit._validation import positive_float
from dmpkit.data.trajectory import Trajectory
from dmpkit.robot.control import ComputedTorqueController


@dataclass(frozen=True)
class ContactEvent:
    """The onset of a contact between two geoms."""

    t: float
    geom1: str
    geom2: str
    position: np.ndarray
    normal_force: float


@dataclass
class Binding:
    """A runner driving some joints of the loop's controller."""

    runner: object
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
        Contact onsets, checked at every physics step.
    controller_time : array (T,)
        Wall time (s) of each tick's own work: runner steps, inverse dynamics and PD.
    wall_time, cpu_time, sim_time : float
        Wall-clock, process CPU and simulated duration of the run.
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

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second (> 1: faster than real time)."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def cpu_real_time_factor(self) -> float:
        """Simulated seconds per second of this process's CPU time: the real-time factor on a
        core of its own, unaffected by other load on the machine."""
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
    """A recorded trajectory replayed as a runner: ``step(dt)`` returns the sample at ``t + dt``,
    linearly interpolated, and holds the last sample (at rest) after the end."""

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
        self.t += positive_float(dt, "dt")
        self.y, self.yd, self.ydd = self._at(self.t)
        return self.y.copy(), self.yd.copy(), self.ydd.copy()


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
        ``callback(loop)`` run at the start of every tick.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        controller: ComputedTorqueController | None = None,
        *,
        data: mujoco.MjData | None = None,
        sites: Sequence[str] = (),
        callbacks: Sequence[Callable[[ExecutionLoop], None]] = (),
    ) -> None:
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
        self._active_pairs: set[tuple[int, int]] = set()

    # ------------------------------------------------------------------ sensors
    @property
    def joint_names(self) -> tuple[str, ...]:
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
        """Current world position of a site."""
        return self.data.site(name).xpos.copy()

    # ------------------------------------------------------------------ primitives
    def bind(
        self,
        runner,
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
        """Stop a binding; its joints hold the desired posture they last had if nothing else
        drives them."""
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
            q[b.index] += out[0]
            qd[b.index] += out[1]
            qdd[b.index] += out[2]
            driven[b.index] = True
        q[~driven] = self.hold[~driven]
        self.q_des, self.qd_des, self.qdd_des = q, qd, qdd

    def _check_contacts(self) -> None:
        data = self.data
        if data.ncon == 0:
            self._active_pairs = set()
            return
        pairs = set()
        force = np.zeros(6)
        for i in range(data.ncon):
            c = data.contact[i]
            pair = (int(min(c.geom1, c.geom2)), int(max(c.geom1, c.geom2)))
            pairs.add(pair)
            if pair not in self._active_pairs:
                mujoco.mj_contactForce(self.model, data, i, force)
                self.contacts.append(
                    ContactEvent(
                        float(data.time),
                        self.model.geom(pair[0]).name,
                        self.model.geom(pair[1]).name,
                        c.pos.copy(),
                        float(force[0]),
                    )
                )
        self._active_pairs = pairs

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
            if data.time >= next_tick - 1e-9 * period:
                for fn in self.callbacks:
                    fn(self)
                c0 = time.perf_counter()
                self._desired()
                delay = data.time - (self._t0 + self.tick * period)
                q_des = self.q_des + delay * (self.qd_des + 0.5 * delay * self.qdd_des)
                qd_des = self.qd_des + delay * self.qdd_des
                torque = ctrl.apply(data, q_des, qd_des, self.qdd_des)
                rec.controller_time.append(time.perf_counter() - c0)
                rec.add(self, torque)
                self.tick += 1
                next_tick = self._t0 + self.tick * period
            mujoco.mj_step(model, data)
            self._check_contacts()
        wall = time.perf_counter() - wall0
        return rec.log(self, wall, time.process_time() - cpu0, data.time - sim0, n_contacts)


@dataclass
class _Recorder:
    n: int
    site_names: list[str]
    rows: dict[str, list] = field(default_factory=dict)
    controller_time: list[float] = field(default_factory=list)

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
        )
