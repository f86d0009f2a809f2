"""The parts the execution loop is made of: physics stepping, runners bound to joints, recording.

The loop's trajectory is checked bit for bit against a plain MuJoCo loop written out here (split
physics step, tick at the first state at or after ``k / 420`` s, desired state extrapolated over
the delay, torques held until the next tick); the recorder against stacking every row; the
bindings' errors name what is wrong.
"""

import math

import mujoco
import numpy as np
import pytest

from dmpkit.robot import ComputedTorqueController, ExecutionLoop, arm_model, ball_bouncing_model
from dmpkit.robot import recording as recording_module
from dmpkit.robot.binding import Bindings, NonFiniteCommandError, joint_selection
from dmpkit.robot.physics import ControlClock, Physics, Touch, contact_touches
from dmpkit.robot.recording import ContactRecorder, TickRecorder


class Wave:
    """A runner: a sine wave around a posture, advanced by summing the steps."""

    def __init__(self, home, amplitude=0.2, frequency=1.5):
        self.home = np.asarray(home, float)
        self.a = amplitude * np.linspace(0.5, 1.0, self.home.size)
        self.w = 2 * math.pi * frequency
        self.t = 0.0
        self.y, self.yd, self.ydd = self._at(0.0)

    def _at(self, t):
        s, c = math.sin(self.w * t), math.cos(self.w * t)
        return self.home + self.a * s, self.a * self.w * c, -self.a * self.w**2 * s

    def step(self, dt):
        self.t += dt
        self.y, self.yd, self.ydd = self._at(self.t)
        return self.y, self.yd, self.ydd


def plain_loop(model, duration):
    """The execution loop written out with MuJoCo calls: rows of (t, qpos, qvel, torque)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    ctrl = ComputedTorqueController(model)
    jm = ctrl.joints
    runner = Wave(data.qpos[jm.qpos])
    split = int(model.opt.integrator) != int(mujoco.mjtIntegrator.mjINT_RK4)
    h, period, t_end = model.opt.timestep, ctrl.period, data.time + duration
    tick, rows = 0, []
    while data.time < t_end - 0.5 * h:
        if split:
            mujoco.mj_step1(model, data)
        due = tick * period
        if data.time >= due - 1e-9 * period:
            q, qd, qdd = (runner.y, runner.yd, runner.ydd) if tick == 0 else runner.step(period)
            delay = data.time - due
            torque = ctrl.apply(
                data, q + delay * (qd + 0.5 * delay * qdd), qd + delay * qdd, qdd
            )
            rows.append((data.time, data.qpos.copy(), data.qvel[jm.dof].copy(), torque))
            tick += 1
        if split:
            mujoco.mj_step2(model, data)
        else:
            mujoco.mj_step(model, data)
    return [np.array(column) for column in zip(*rows, strict=True)]


@pytest.mark.parametrize(
    ("integrator", "timestep"), [("implicitfast", 1e-3), ("implicitfast", 7e-4), ("RK4", 1e-3)]
)
def test_loop_trajectory_equals_a_plain_mujoco_loop_bit_for_bit(integrator, timestep):
    """7e-4 s does not divide the 1/420 s period (ticks land late); RK4 steps unsplit."""
    model = arm_model(integrator=integrator, timestep=timestep)
    t, qpos, qd, torque = plain_loop(model, 0.15)
    loop = ExecutionLoop(model)
    loop.bind(Wave(loop.q_des), loop.joint_names)
    log = loop.run(0.15)
    assert len(t) == len(log.t) >= 60
    for ours, plain in ((log.t, t), (log.qpos, qpos), (log.qd, qd), (log.torque, torque)):
        assert np.array_equal(ours, plain)
    assert np.ptp(log.q[:, -1]) > 0.05  # the wave really moved the arm


def test_control_clock_schedules_ticks_at_the_first_state_at_or_after_k_over_rate():
    clock = ControlClock(0.5, 1 / 420)
    assert clock.due(0.5) and clock.delay(0.5) == 0.0
    clock.tick = 3
    assert not clock.due(0.5 + 2.9 / 420)
    assert clock.due(0.5 + 3 / 420 - 1e-13)  # rounding below the due time still counts
    assert clock.delay(0.5 + 3.25 / 420) == pytest.approx(0.25 / 420)
    with pytest.raises(ValueError, match="period"):
        ControlClock(0.0, 0.0)


def test_physics_places_steps_and_reads_sensors():
    model = arm_model()
    physics = Physics(model)
    np.testing.assert_array_equal(physics.data.qpos, model.key_qpos[0])  # the first keyframe
    jm = ComputedTorqueController(model).joints
    physics.place(jm.qpos, jm.dof, model.key_qpos[0] + 0.1, np.full(jm.size, 0.5))
    tip = physics.site("fingertip")
    v = physics.site_velocity("fingertip")
    physics.begin_step()
    start = physics.end_step()
    assert start == 0.0 and physics.t == pytest.approx(model.opt.timestep)
    physics.begin_step()  # the new state's kinematics
    # The measured tip velocity is the rate of change of its position (one 1 ms step).
    np.testing.assert_allclose((physics.site("fingertip") - tip) / physics.t, v, rtol=0.05)
    assert physics.body_velocity("hand", angular=True).shape == (3,)
    with pytest.raises(ValueError, match="no site 'nose'"):
        physics.site("nose")
    with pytest.raises(ValueError, match="sites: the model has no site 'nose'"):
        physics.site_ids(["fingertip", "nose"])
    with pytest.raises(TypeError, match="must be a string"):
        physics.site(3)
    with pytest.raises(TypeError, match=r"model must be a mujoco\.MjModel"):
        Physics("arm")


def test_contact_touches_sum_the_points_of_each_pair():
    """A ball resting on the racket the controller holds: one contact, which carries the ball's
    weight (the mean normal force over half a second, from the recorded impulse)."""
    model = ball_bouncing_model(restitution=0.5, ball_height=0.0)
    loop = ExecutionLoop(model)
    loop.run(0.5)
    touching = loop.physics.touches()
    ball, racket = model.geom("ball").id, model.geom("racket").id
    pair = (min(ball, racket), max(ball, racket))
    assert list(touching) == [pair] and touching[pair].force > 0
    [event] = loop.contacts
    assert {event.geom1, event.geom2} == {"ball", "racket"} and event.active
    before = event.impulse
    loop.run(0.5)
    weight = model.body("ball").mass[0] * 9.81
    assert (event.impulse - before) / 0.5 == pytest.approx(weight, rel=0.01)
    assert contact_touches(model, mujoco.MjData(model)) == {}


def test_contact_recorder_merges_touches_within_the_gap():
    names = {0: "drum", 1: "stick"}.__getitem__
    rec = ContactRecorder(0.01, 1e-3, names)
    touch = Touch(2.0, np.array([0.0, 0.0, 2.0]), np.zeros(3), np.array([0.0, 0.0, 4.0]))
    strong = Touch(6.0, np.array([0.6, 0.0, 6.0]), np.zeros(3), np.array([0.0, 0.0, 1.0]))
    for k, touching in enumerate([{(0, 1): touch}, {}, {(0, 1): strong}, {}, {}]):
        rec.update(k * 1e-3, touching)
    assert len(rec.events) == 1
    event = rec.events[0]
    assert (event.geom1, event.geom2, event.touches) == ("drum", "stick", 2)
    assert event.t == 0.0 and event.t_end == pytest.approx(3e-3)
    assert event.impulse == pytest.approx(8e-3) and event.peak_force == 6.0
    np.testing.assert_allclose(event.peak_position, [0.1, 0.0, 1.0])
    np.testing.assert_allclose(event.normal, [0.0, 0.0, 1.0])
    rec.update(0.02, {(0, 1): touch})  # 17 ms after the end: a new contact
    assert len(rec.events) == 2 and rec.active == [rec.events[1]]
    with pytest.raises(ValueError, match="contact_merge_gap"):
        ContactRecorder(-1.0, 1e-3, names)


def test_tick_recorder_gives_the_rows_stacked_across_chunks(monkeypatch):
    monkeypatch.setattr(recording_module, "CHUNK", 4)
    rng = np.random.default_rng(3)
    rows = []
    rec = TickRecorder(2, 5, ["tip"], capacity=3)
    for k in range(11):
        row = (k * 0.1, *rng.normal(size=(6, 2)), rng.normal(size=5), rng.normal(size=(2, 3)))
        rows.append(row)
        t, q, qd, qa, qb, qc, torque, qpos, site = row
        rec.add(t, q, qd, (qa, qb, qc), torque, qpos, [(site[0], site[1])], (k, 2 * k, 3 * k))
    assert rec.allocations == 3  # 3 rows, then two chunks of 4
    log = rec.log(("a", "b"), [], 1.0, 1.0, 1.1)
    columns = [np.array(c) for c in zip(*rows, strict=True)]
    for ours, stacked in zip(
        (log.t, log.q, log.qd, log.q_des, log.qd_des, log.qdd_des, log.torque, log.qpos),
        columns, strict=False,
    ):
        assert np.array_equal(ours, stacked)
    assert np.array_equal(log.sites["tip"], columns[8][:, 0])
    assert np.array_equal(log.site_velocities["tip"], columns[8][:, 1])
    assert np.array_equal(log.tick_cpu_time, 3.0 * np.arange(11))
    # A very long run starts with at most MAX_CAPACITY rows (here 8) and grows from there.
    monkeypatch.setattr(recording_module, "MAX_CAPACITY", 8)
    long = TickRecorder(2, 5, capacity=10**12)
    for t, q, qd, qa, qb, qc, torque, qpos, _ in rows[:10]:
        long.add(t, q, qd, (qa, qb, qc), torque, qpos)
    assert long.allocations == 2 and np.array_equal(long.log((), [], 0, 0, 0).q, columns[1][:10])


def test_a_run_writes_into_arrays_allocated_before_it(monkeypatch):
    """The rows a run needs are allocated once, from its duration, whatever the physics step."""
    made = []
    original = recording_module.TickRecorder.log

    def keep(self, *args):
        made.append(self.allocations)
        return original(self, *args)

    monkeypatch.setattr(recording_module.TickRecorder, "log", keep)
    for timestep in (1e-3, 7e-4, 2.5e-4):
        loop = ExecutionLoop(arm_model(timestep=timestep), sites=["fingertip"])
        for duration in (0.01, 0.3, 1 / 420, 0.25):
            log = loop.run(duration)
            assert len(log.t) >= 1 and log.sites["fingertip"].shape == (len(log.t), 3)
    assert made == [1] * 12


def test_a_run_stopped_at_its_first_tick_logs_empty_arrays():
    class Bad:
        y = np.full(7, np.nan)

        def step(self, dt):
            return self.y, self.y, self.y

    model = arm_model()
    loop = ExecutionLoop(model, sites=["fingertip"], on_nonfinite="stop")
    loop.bind(Bad(), loop.joint_names)
    with pytest.warns(RuntimeWarning, match="run stopped: tick 0"):
        log = loop.run(0.1)
    assert log.t.shape == (0,) and log.q.shape == (0, 7) and log.qpos.shape == (0, model.nq)
    assert log.sites["fingertip"].shape == (0, 3) and log.tick_time.shape == (0,)


class Constant:
    def __init__(self, y):
        self.y = np.asarray(y, float)

    def step(self, dt):
        return self.y, 0 * self.y, 0 * self.y


def test_binding_errors_name_what_is_wrong():
    loop = ExecutionLoop(arm_model())
    with pytest.raises(ValueError, match="joints: unknown joint 'knee'"):
        loop.bind(Constant([0.0]), ["knee"])
    with pytest.raises(ValueError, match="'elbow' named more than once"):
        loop.bind(Constant([0.0, 0.0]), ["elbow", "elbow"])
    with pytest.raises(ValueError, match="joints: no joint named"):
        loop.bind(Constant([]), [])
    with pytest.raises(TypeError, match="got a string"):
        loop.bind(Constant([0.0]), "elbow")
    with pytest.raises(TypeError, match="step"):
        loop.bind(object(), ["elbow"])
    with pytest.raises(TypeError, match="kwargs must be callable"):
        loop.bind(Constant([0.0]), ["elbow"], kwargs={"measured": 1})
    with pytest.raises(ValueError, match="runner: its y has 2 values for the 1 joints elbow"):
        loop.bind(Constant([0.0, 1.0]), ["elbow"])
    binding = loop.bind(Constant([1.0]), ["elbow"])
    loop.unbind(binding)
    with pytest.raises(ValueError, match="binding: not bound"):
        loop.unbind(binding)


def test_a_runner_output_of_the_wrong_size_is_a_value_error_at_its_step():
    class Grows(Constant):
        def step(self, dt):
            return np.zeros(3), np.zeros(3), np.zeros(3)

    loop = ExecutionLoop(arm_model())
    loop.bind(Grows([0.5, 0.5]), ["elbow", "shoulder_flex"])
    with pytest.raises(ValueError, match=r"Grows returned y has 3 values for the 2 joints elbow"):
        loop.run(0.01)


def test_bindings_superimpose_and_hold_without_a_simulation():
    jm = ComputedTorqueController(arm_model()).joints
    bindings = Bindings(jm, np.arange(7.0))
    a = bindings.bind(Constant([1.0, 2.0]), ["elbow", "shoulder_flex"])
    bindings.bind(Constant([10.0]), ["elbow"])
    never = [].__getitem__
    bindings.step(0.01, None, never)
    bindings.step(0.01, None, never)
    elbow, shoulder = joint_selection(jm, ["elbow", "shoulder_flex"])
    expected = np.arange(7.0)
    expected[[elbow, shoulder]] = [11.0, 2.0]
    np.testing.assert_array_equal(bindings.q_des, expected)
    bindings.unbind(a)  # the shoulder holds where it was driven
    bindings.step(0.01, None, never)
    assert bindings.q_des[shoulder] == 2.0 and bindings.q_des[elbow] == 10.0
    bindings.bind(Constant([np.inf]), ["wrist_flex"])
    with pytest.raises(NonFiniteCommandError, match=r"tick 7 .* wrist_flex"):
        bindings.step(0.01, None, never, tick=7)
    # Two bindings of one runner to the same joints are told apart by identity.
    runner = Constant([0.3])
    first, second = (bindings.bind(runner, ["wrist_dev"]) for _ in range(2))
    bindings.unbind(second)
    assert bindings.items[-1] is first
    with pytest.raises(ValueError, match="hold must have 7 values"):
        Bindings(jm, np.zeros(3))
