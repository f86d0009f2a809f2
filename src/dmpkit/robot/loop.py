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

:class:`ExecutionLoop` composes parts of one job each, and this module gives their public names
under the import path they always had: the simulation and its sensors
(:mod:`dmpkit.robot.physics`: :class:`~dmpkit.robot.physics.Physics`, the tick schedule
:class:`~dmpkit.robot.physics.ControlClock`, contact read-out), the runners bound to joints
(:mod:`dmpkit.robot.binding`: :class:`Binding`, :class:`~dmpkit.robot.binding.Bindings`,
:class:`TrajectoryRunner`, :class:`NonFiniteCommandError`) and what a run records
(:mod:`dmpkit.robot.recording`: :class:`ExecutionLog`, :class:`ContactEvent`, the per-tick
:class:`~dmpkit.robot.recording.TickRecorder` and the
:class:`~dmpkit.robot.recording.ContactRecorder`). An experiment is a task object on top: it
builds a loop, binds its runners and reads the sensors from a callback or a sensor event.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from dmpkit._validation import choice, positive_float, positive_int
from dmpkit.primitives.events import Snapshot
from dmpkit.primitives.runner import Runner
from dmpkit.robot.binding import (
    Binding,
    Bindings,
    NonFiniteCommandError,
    TrajectoryRunner,
    joint_selection,
)
from dmpkit.robot.control import ComputedTorqueController
from dmpkit.robot.physics import ControlClock, Physics
from dmpkit.robot.realtime import TickTimes
from dmpkit.robot.recording import ContactEvent, ContactRecorder, ExecutionLog, TickRecorder
from dmpkit.robot.triggers import SensorEvent, measured_signal

__all__ = [
    "NONFINITE_ACTIONS",
    "Binding",
    "ContactEvent",
    "ExecutionLog",
    "ExecutionLoop",
    "NonFiniteCommandError",
    "SensorEvent",
    "TrajectoryRunner",
]

#: What the first non-finite command of a bound runner does (``ExecutionLoop(on_nonfinite=)``).
NONFINITE_ACTIONS = ("raise", "stop")

MAX_LOG_ROWS = 1 << 20
"""Most ticks a run keeps in its log by default (the last ones): 41 minutes at 420 Hz, about
0.9 GiB for the 7-joint arm (0.37 MiB per simulated second). A longer run goes on; its log
holds the last :data:`MAX_LOG_ROWS` ticks."""


def _forward(part: str, name: str, doc: str, *, settable: bool = True) -> property:
    """Return a property that reads (and sets) attribute ``name`` of the loop's ``part``."""

    def get(self):
        return getattr(getattr(self, part), name)

    def put(self, value):
        setattr(getattr(self, part), name, value)

    return property(get, put if settable else None, doc=doc)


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
    max_log_rows : int or None
        Most ticks one :meth:`run` keeps in its log: the last ones (a ring buffer), so a run
        meant to last hours holds bounded memory; :attr:`ExecutionLog.dropped_ticks` counts the
        others. Default :data:`MAX_LOG_ROWS` (2^20 ticks, 41 minutes at 420 Hz, about 0.9 GiB
        for the 7-joint arm); None keeps every tick. The contact events (:attr:`contacts`)
        are bounded by the same number.

    Attributes
    ----------
    physics : Physics
        The simulation: stepping and sensors.
    binder : Bindings
        The bound runners, the held posture and the desired state.
    clock : ControlClock
        The controller's tick schedule.
    contact_recorder : ContactRecorder
        The contact events of all runs so far.
    events : list of SensorEvent
        The sensor events of :meth:`on`.
    stopped : str or None
        Why the last :meth:`run` stopped early (``on_nonfinite="stop"``), else None.
    timing : TickTimes
        Thread CPU and wall-clock time of each tick's work in the last :meth:`run` (events,
        callbacks, runners, controller; not the physics step), the measure of
        :mod:`dmpkit.robot.realtime`.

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
        max_log_rows: int | None = MAX_LOG_ROWS,
    ) -> None:
        self.max_log_rows = None if max_log_rows is None else positive_int(
            max_log_rows, "max_log_rows"
        )
        self.on_nonfinite = choice(on_nonfinite, "on_nonfinite", NONFINITE_ACTIONS)
        self.stopped: str | None = None
        self.model = model
        self.controller = ComputedTorqueController(model) if controller is None else controller
        if self.controller.model is not model:
            raise ValueError("controller must be built for the same model as the loop")
        self.physics = Physics(model, data)
        self.data = self.physics.data
        self.site_ids = self.physics.site_ids(sites)
        self.callbacks = list(callbacks)
        jm = self.controller.joints
        self.binder = Bindings(jm, self.data.qpos[jm.qpos])
        self.clock = ControlClock(float(self.data.time), self.controller.period)
        self.contact_recorder = ContactRecorder(
            contact_merge_gap, self.physics.timestep, self.physics.geom_name,
            max_events=self.max_log_rows,
        )
        self.events: list[SensorEvent] = []
        self.timing = TickTimes(max_rows=self.max_log_rows)

    # ------------------------------------------------------------------ composed state
    bindings = _forward("binder", "items", "The bound runners, in the order they step.")
    hold = _forward("binder", "hold", "Posture held by the joints no runner drives.")
    q_des = _forward(
        "binder", "q_des",
        "Desired joint positions of the last tick (before the extrapolation over its delay).",
    )
    qd_des = _forward("binder", "qd_des", "Desired joint velocities of the last tick.")
    qdd_des = _forward("binder", "qdd_des", "Desired joint accelerations of the last tick.")
    tick = _forward("clock", "tick", "Number of controller ticks run so far.", settable=False)

    @property
    def contacts(self) -> list[ContactEvent]:
        """Every contact event since the loop was made, in the order of onset."""
        return self.contact_recorder.events

    @property
    def contact_merge_gap(self) -> float:
        """Longest separation (s) of two touches that are one physical contact."""
        return self.contact_recorder.merge_gap

    @contact_merge_gap.setter
    def contact_merge_gap(self, value: float) -> None:
        self.contact_recorder.merge_gap = positive_float(
            value, "contact_merge_gap", allow_zero=True
        )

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
        return self.physics.site(name)

    def site_velocity(self, name: str, *, angular: bool = False) -> np.ndarray:
        """Measured velocity of a site in the world frame.

        Linear (m/s) at the site, or angular (rad/s) with ``angular=True`` (``mj_objectVelocity``).
        """
        return self.physics.site_velocity(name, angular=angular)

    def body_velocity(self, name: str, *, angular: bool = False) -> np.ndarray:
        """Measured velocity of a body's frame origin in the world frame.

        Linear (m/s), or angular (rad/s) with ``angular=True``.
        """
        return self.physics.body_velocity(name, angular=angular)

    @property
    def active_contacts(self) -> list[ContactEvent]:
        """The contacts that last now."""
        return self.contact_recorder.active

    # ------------------------------------------------------------------ state
    def set_state(self, q, qd=None, joints: Sequence[str] | None = None) -> None:
        """Place the robot at measured positions ``q`` (and velocities ``qd``, default zero).

        On ``joints`` (default all the loop's joints). The desired state and the held posture of
        those joints become the same, so nothing jumps at the next tick.
        """
        jm = self.controller.joints
        index = np.arange(jm.size) if joints is None else joint_selection(jm, joints)
        q = np.asarray(q, float).reshape(-1)
        qd = np.zeros(index.size) if qd is None else np.asarray(qd, float).reshape(-1)
        for name, value in (("q", q), ("qd", qd)):
            if value.shape != (index.size,):
                raise ValueError(f"{name} must have {index.size} values, got {value.size}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be finite")
        self.physics.place(jm.qpos[index], jm.dof[index], q, qd)
        self.binder.place(index, q, qd)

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
        if not callable(condition):
            raise TypeError("condition must be callable, condition(before, after) -> bool")
        if not callable(action):
            raise TypeError("action must be callable, action(loop)")
        signal = measured_signal(
            self.physics, self.controller.joints, site=site, body=body, names=joints,
            signal=signal,
        )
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
        A ``ValueError`` names unknown or repeated joints and a runner whose ``y`` has not one
        value per joint.
        """
        return self.binder.bind(runner, joints, kwargs)

    def unbind(self, binding: Binding) -> None:
        """Stop a binding.

        Its joints hold the desired posture they last had if nothing else drives them.
        """
        self.binder.unbind(binding)

    # ------------------------------------------------------------------ running
    def _measured(self, index: np.ndarray) -> np.ndarray:
        """Measured positions of the controller's joints ``index``."""
        return self.data.qpos[self.controller.joints.qpos[index]]

    def _tick(self, rec: TickRecorder) -> NonFiniteCommandError | None:
        """Run one controller tick: events, callbacks, runners, controller, one logged row.

        Returns the error that stops the run (``on_nonfinite="stop"``), else None.
        """
        data, ctrl = self.data, self.controller
        self.timing.begin()
        for event in self.events:
            event.check(self)
        for fn in self.callbacks:
            fn(self)
        c0 = time.perf_counter()
        try:
            self.binder.step(ctrl.period, self, self._measured, self.tick, self.t)
        except NonFiniteCommandError as exc:
            if self.on_nonfinite == "raise":
                raise
            return exc
        b = self.binder
        delay = self.clock.delay(data.time)
        q_des = b.q_des + delay * (b.qd_des + 0.5 * delay * b.qdd_des)
        qd_des = b.qd_des + delay * b.qdd_des
        torque = ctrl.apply(data, q_des, qd_des, b.qdd_des)
        c1 = time.perf_counter()
        wall, cpu = self.timing.end()
        times = (c1 - c0, wall, cpu)
        jm = ctrl.joints
        site_kind = mujoco.mjtObj.mjOBJ_SITE
        rec.add(
            self.t,
            data.qpos[jm.qpos],
            data.qvel[jm.dof],
            (b.q_des, b.qd_des, b.qdd_des),
            torque,
            data.qpos,
            [
                (data.site_xpos[sid], self.physics.object_velocity(site_kind, sid))
                for sid in self.site_ids.values()
            ],
            times,
        )
        self.clock.tick += 1
        return None

    def run(self, duration: float) -> ExecutionLog:
        """Simulate ``duration`` seconds; returns the log of this run."""
        duration = positive_float(duration, "duration")
        physics, data, clock = self.physics, self.data, self.clock
        h = physics.timestep
        t_end = data.time + duration
        rec = TickRecorder(
            self.controller.joints.size,
            self.model.nq,
            list(self.site_ids),
            capacity=int(min(duration / clock.period, 1e9)) + 2,
            max_rows=self.max_log_rows,
        )
        self.timing.reset(int(min(duration / clock.period, 1e9)) + 2)
        n_contacts = self.contact_recorder.n_events
        wall0 = time.perf_counter()
        cpu0 = time.process_time()
        sim0 = data.time
        while data.time < t_end - 0.5 * h:
            physics.begin_step()
            if clock.due(data.time):
                stop = self._tick(rec)
                if stop is not None:
                    self.stopped = str(stop)
                    warnings.warn(f"run stopped: {stop}", RuntimeWarning, stacklevel=2)
                    break
            state_time = physics.end_step()
            self.contact_recorder.update(state_time, physics.touches())
        wall = time.perf_counter() - wall0
        return rec.log(
            self.joint_names,
            self.contact_recorder.since(n_contacts),
            wall,
            time.process_time() - cpu0,
            data.time - sim0,
        )
