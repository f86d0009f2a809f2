"""The execution loop: Cartesian targets through IK and DMPs under computed-torque control,
superposition, zero-order hold at 420 Hz, sensor-fed step arguments and contact events."""

import mujoco
import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP, Trajectory
from dmpkit.robot import (
    ComputedTorqueController,
    ExecutionLoop,
    InverseKinematics,
    TrajectoryRunner,
    arm_model,
    ball_bouncing_model,
    humanoid_drummer_model,
)

TARGETS = [
    [0.45, -0.25, 1.05],
    [0.35, 0.10, 1.25],
    [0.50, -0.05, 0.85],
    [0.25, -0.35, 1.40],
]



class Constant:
    """A stub runner with a constant output that records its step arguments."""

    def __init__(self, y):
        self.y = np.asarray(y, float)
        self.yd = np.zeros_like(self.y)
        self.ydd = np.zeros_like(self.y)
        self.calls = []

    def step(self, dt, **kwargs):
        self.calls.append((dt, kwargs))
        return self.y.copy(), self.yd.copy(), self.ydd.copy()


def test_arm_reaches_cartesian_targets_through_ik_and_discrete_dmps():
    """Learn one DMP from a minimum-jerk demo, replay it from wherever the arm is to the IK joint
    goal of each target in turn; the fingertip ends within 5 mm of every target."""
    model = arm_model()
    t = np.linspace(0.0, 1.0, 201)
    demo = model.key_qpos[0] + minimum_jerk(t / 1.0)[:, None] * np.full(7, 0.5)
    dmp = DiscreteDMP(n_basis=20, formulation="ijspeert2013").fit(t, demo)
    ik = InverseKinematics(model, "fingertip")
    loop = ExecutionLoop(model, sites=["fingertip"])
    errors = []
    for target in TARGETS:
        goal = ik(target)
        binding = loop.bind(dmp.start(start=loop.q_des, goal=goal, duration=0.7), loop.joint_names)
        log = loop.run(1.4)
        loop.unbind(binding)
        errors.append(np.linalg.norm(log.sites["fingertip"][-1] - target))
        # The fingertip really travelled (it is not already there at the start).
        assert np.linalg.norm(log.sites["fingertip"][0] - target) > 0.1
    assert max(errors) < 5e-3, errors
    assert loop.controller.n_saturated == 0


def test_outputs_on_one_joint_add_and_free_joints_hold():
    model = arm_model()
    loop = ExecutionLoop(model)
    hold = loop.q_des.copy()
    a = loop.bind(Constant([0.1, 1.0]), ["shoulder_flex", "elbow"])
    b = loop.bind(Constant([0.2]), ["elbow"])
    log = loop.run(0.05)
    np.testing.assert_allclose(log.q_des[-1, [0, 3]], [0.1, 1.2])
    free = [1, 2, 4, 5, 6]
    np.testing.assert_allclose(log.q_des[:, free], np.broadcast_to(hold[free], (len(log.t), 5)))
    loop.unbind(b)
    log = loop.run(0.02)
    np.testing.assert_allclose(log.q_des[-1, 3], 1.0)
    loop.unbind(a)
    log = loop.run(0.02)
    np.testing.assert_allclose(log.q_des[-1, [0, 3]], [0.1, 1.0])  # held where they were


@pytest.mark.parametrize("timestep", [1e-3, 2.5e-4])
def test_controller_runs_at_420_hz_with_physics_faster(timestep):
    model = arm_model(timestep=timestep)
    ctrl = ComputedTorqueController(model)
    loop = ExecutionLoop(model, ctrl)
    runner = Constant(loop.q_des)
    loop.bind(runner, loop.joint_names)
    log = loop.run(1.0)
    assert len(log.t) == ctrl.n_ticks == pytest.approx(420, abs=1)
    # Every tick after the first stepped the runner by exactly one controller period.
    assert {dt for dt, _ in runner.calls} == {1.0 / 420.0}
    # A tick lands on the first physics step at or after k / 420 s.
    k = np.arange(len(log.t))
    delay = log.t - k / 420.0
    assert np.all(delay > -1e-9) and np.all(delay < timestep + 1e-9)


def test_step_arguments_come_from_the_simulated_sensors():
    model = arm_model()
    loop = ExecutionLoop(model)
    seen = []
    runner = Constant(loop.q_des[:1])
    loop.bind(runner, ["shoulder_flex"], kwargs=lambda lp: {"measured": lp.q[:1]})
    loop.callbacks.append(lambda lp: seen.append(lp.t))
    loop.run(0.1)
    assert len(seen) == len(runner.calls) + 1  # the first tick uses the runner's state
    for (_, kwargs), t in zip(runner.calls, seen[1:], strict=True):
        assert set(kwargs) == {"measured"} and kwargs["measured"].shape == (1,)
        assert t > 0
    # A real DMP accepts the same arguments (phase stopping from the tracking error).
    t = np.linspace(0, 0.5, 101)
    dmp = DiscreteDMP(n_basis=10).fit(t, loop.q_des[:1] + 0.3 * minimum_jerk(t / 0.5)[:, None])
    loop.bind(
        dmp.start(start=loop.q_des[:1]),
        ["shoulder_flex"],
        kwargs=lambda lp: {"measured": lp.q[:1], "alpha_phase_stop": 10.0},
    )
    loop.run(0.1)


def test_stick_drum_contacts_are_recorded():
    model = humanoid_drummer_model()
    loop = ExecutionLoop(model, sites=["right_stick_tip", "left_stick_tip"])
    wrists = ["right_wrist_flex", "left_wrist_flex"]
    start = loop.q_des[loop.joint_index(wrists)]
    t = np.linspace(0.0, 0.3, 61)
    down = start - 0.5 * minimum_jerk(t / 0.3)[:, None]
    vel = -0.5 * np.gradient(minimum_jerk(t / 0.3), t)[:, None] * np.ones(2)
    acc = np.gradient(vel, t, axis=0)
    loop.bind(TrajectoryRunner(Trajectory(t, down, vel, acc)), wrists)
    log = loop.run(0.5)
    hits = {(c.geom1, c.geom2) for c in log.contacts}
    assert {tuple(sorted(("drum", f"{s}_stick"))) for s in ("right", "left")} <= {
        tuple(sorted(pair)) for pair in hits
    }
    for c in log.contacts:
        assert c.normal_force > 0 and 0 < c.t < 0.5
    # The tips stop on the drum head (contacts are soft: a few mm of penetration at most).
    top = model.body("drum").pos[2] + model.geom("drum").size[1]
    assert log.sites["right_stick_tip"][:, 2].min() > top - 0.02
    assert log.real_time_factor > 0


def test_ball_falls_on_a_racket_held_by_the_controller_and_bounces():
    model = ball_bouncing_model(restitution=0.5, ball_height=0.3)
    loop = ExecutionLoop(model, sites=["racket_center"])
    log = loop.run(0.6)
    racket_hits = [c for c in log.contacts if {c.geom1, c.geom2} == {"ball", "racket"}]
    assert len(racket_hits) >= 1
    first = racket_hits[0]
    assert first.t == pytest.approx(np.sqrt(2 * 0.3 / 9.81), abs=0.01)
    ball = model.joint("ball")
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "ball") == ball.id
    # After the bounce the ball rises to about e^2 of its drop height above the racket.
    z = log.qpos[:, ball.qposadr[0] + 2]
    after = log.t > first.t + 0.02
    rise = z[after].max() - z[log.t > first.t].min()
    assert rise == pytest.approx(0.25 * 0.3, rel=0.25)
    # The racket barely moved: the controller holds it.
    drift = np.linalg.norm(log.sites["racket_center"] - log.sites["racket_center"][0], axis=1)
    assert drift.max() < 5e-3


@pytest.mark.slow
def test_superposition_with_a_cartesian_rest_position_through_ik():
    """Rhythmic elbow/wrist oscillation around a rest position planned in Cartesian space and
    mapped through the IK callable (Schaal 2006, Fig. 1), run on the arm: after a shift of the
    rest position the fingertip oscillates around the new point."""
    from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
    from dmpkit.primitives.superposition import Superposition

    model = arm_model()
    t = np.linspace(0.0, 2.0, 801)
    wave = np.sin(2 * np.pi * t / 0.5)[:, None]
    amplitude = np.array([1e-3, 1e-3, 1e-3, 0.15, 1e-3, 0.2, 1e-3])
    rhythmic = RhythmicDMP().fit(t, wave * amplitude, period=0.5)
    ik = InverseKinematics(model, "fingertip")
    superposition = Superposition(rhythmic, ik=ik)
    x0, x1 = np.array([0.45, -0.1, 1.0]), np.array([0.40, -0.25, 1.15])
    runner = superposition.start(rest=x0, period=0.5)
    loop = ExecutionLoop(model, sites=["fingertip"])
    loop.data.qpos[:] = runner.y
    loop.data.qvel[:] = runner.yd
    loop.bind(runner, loop.joint_names)
    loop.run(0.2)
    runner.shift_rest(x1, duration=0.4)
    log = loop.run(1.1)
    assert np.sqrt(np.mean(log.tracking_error**2)) < 0.01
    data = mujoco.MjData(model)
    data.qpos[:] = runner.rest_joint
    mujoco.mj_kinematics(model, data)
    assert np.linalg.norm(data.site("fingertip").xpos - x1) < 1e-3
    last_period = log.t > log.t[-1] - 0.5
    tip = log.sites["fingertip"][last_period]
    assert np.linalg.norm(tip.mean(axis=0) - x1) < 0.01
    assert np.ptp(tip, axis=0).max() > 0.03  # and it does oscillate


def test_a_contact_event_from_the_simulation_triggers_a_discrete_movement():
    """A callback watches the simulated contacts; at the first stick-drum impact it binds a
    discrete DMP that lifts the wrist back up, started from the current plan."""
    model = humanoid_drummer_model()
    loop = ExecutionLoop(model, sites=["right_stick_tip"])
    wrist = ["right_wrist_flex"]
    start = loop.q_des[loop.joint_index(wrist)]
    t = np.linspace(0.0, 0.25, 51)
    s = minimum_jerk(t / 0.25)[:, None]
    stroke = DiscreteDMP(n_basis=15).fit(t, start - 0.5 * s)
    lift = DiscreteDMP(n_basis=15).fit(t, start - 0.5 + 0.5 * s)
    down = loop.bind(stroke.start(), wrist)
    fired = []

    def on_impact(lp):
        if fired or not any("right_stick" in (c.geom1, c.geom2) for c in lp.contacts):
            return
        fired.append(lp.t)
        lp.unbind(down)
        here = lp.q_des[lp.joint_index(wrist)]
        lp.bind(lift.start(start=here, goal=start, duration=0.25), wrist)

    loop.callbacks.append(on_impact)
    log = loop.run(0.8)
    assert len(fired) == 1
    impact = next(c for c in log.contacts if "right_stick" in (c.geom1, c.geom2))
    assert impact.t <= fired[0] < impact.t + 1.5 / 420.0  # acted on within a tick
    top = model.body("drum").pos[2] + model.geom("drum").size[1]
    tip_z = log.sites["right_stick_tip"][:, 2]
    assert tip_z[-1] > top + 0.03  # lifted back above the head
    assert tip_z[log.t < fired[0]].max() > top + 0.03  # and started above it


def _press_stick(gap):
    """The right wrist presses the stick into the drum head (a 0.3 s stroke, then held): the
    soft contact chatters at first, then rests."""
    model = humanoid_drummer_model()
    loop = ExecutionLoop(model, sites=["right_stick_tip"], contact_merge_gap=gap)
    wrist = ["right_wrist_flex"]
    start = loop.q_des[loop.joint_index(wrist)]
    t = np.linspace(0.0, 0.3, 301)
    down = start - 0.6 * minimum_jerk(t / 0.3)[:, None]
    vel = np.gradient(down, t, axis=0)
    loop.bind(TrajectoryRunner(Trajectory(t, down, vel, np.gradient(vel, t, axis=0))), wrist)
    return loop


def test_contact_touches_merge_into_one_physical_contact_with_end_impulse_and_peak():
    raw = _press_stick(0.0).run(0.6).contacts
    loop = _press_stick(0.02)
    merged = loop.run(0.6).contacts
    assert len(raw) >= 2  # the pressed stick leaves and touches the head again
    assert len(merged) == 1 and merged[0].touches == len(raw)
    hit = merged[0]
    assert {hit.geom1, hit.geom2} == {"drum", "right_stick"} and hit.other("drum") == "right_stick"
    # Merging keeps the onset, the peak and the total impulse of the touches.
    assert hit.t == raw[0].t
    assert hit.peak_force == pytest.approx(max(c.peak_force for c in raw))
    assert hit.impulse == pytest.approx(sum(c.impulse for c in raw))
    assert hit.peak_force >= hit.normal_force > 0
    # Every touch that ended has an end after its onset; the stick still rests on the head.
    for c in raw[:-1]:
        assert c.t < c.t_end and c.impulse > 0
    assert hit.active and loop.active_contacts == [hit]
    # The normal points from the drum (geom1) up into the stick, at a point on the head.
    top = loop.model.body("drum").pos[2] + loop.model.geom("drum").size[1]
    assert hit.normal == pytest.approx(np.array([0, 0, 1.0]) * np.sign(hit.normal[2]), abs=1e-6)
    assert hit.peak_position[2] == pytest.approx(top, abs=5e-3)


def test_measured_site_velocity_and_a_trigger_on_its_zero_crossing():
    """The stroke's plan only goes down and stops; the measured tip velocity turns upward when
    the stick hits the head and rebounds: the event sees the measurement, not the plan."""
    from dmpkit.primitives.events import VelocityZeroCrossing

    loop = _press_stick(0.02)
    seen = []
    event = loop.on(
        VelocityZeroCrossing(2, "rising"),
        lambda lp: seen.append((lp.t, lp.site_velocity("right_stick_tip")[2])),
        site="right_stick_tip",
        refractory=0.05,
    )
    log = loop.run(0.6)
    assert np.all(np.diff(log.q_des[:, loop.joint_index(["right_wrist_flex"])[0]]) <= 1e-12)
    onset = log.contacts[0].t
    assert event.times and onset < event.times[0] < onset + 0.05
    assert all(v >= 0 for _, v in seen)
    assert np.all(np.diff(event.times) >= 0.05)  # the refractory time holds
    # Logged velocities agree with differentiated positions away from the impact.
    v = log.site_velocities["right_stick_tip"]
    fd = np.gradient(log.sites["right_stick_tip"], log.t, axis=0)
    free = log.t < onset - 0.01
    np.testing.assert_allclose(v[free][2:], fd[free][2:], atol=0.02 * np.abs(v).max())
    assert loop.body_velocity("right_hand").shape == (3,)
    assert loop.site_velocity("right_stick_tip", angular=True).shape == (3,)
    with pytest.raises(ValueError, match="no site"):
        loop.site_velocity("nose")
    with pytest.raises(ValueError, match="exactly one"):
        loop.on(VelocityZeroCrossing(0), print)


def test_site_and_body_signals_read_the_loops_own_measurements():
    """The triggers' signals resolve their site or body once; they read what the loop reads."""
    from dmpkit.robot.triggers import measured_signal

    loop = _press_stick(0.02)
    loop.run(0.2)
    site = measured_signal(loop.physics, loop.controller.joints, site="right_stick_tip")(loop)
    np.testing.assert_array_equal(site[0], loop.site("right_stick_tip"))
    np.testing.assert_array_equal(site[1], loop.site_velocity("right_stick_tip"))
    body = measured_signal(loop.physics, loop.controller.joints, body="right_hand")(loop)
    np.testing.assert_array_equal(body[0], loop.physics.body_position("right_hand"))
    np.testing.assert_array_equal(body[1], loop.body_velocity("right_hand"))
    assert np.any(body[1] != 0.0)
    with pytest.raises(ValueError, match="no body"):
        measured_signal(loop.physics, loop.controller.joints, body="nose")


def test_loop_starts_from_a_runners_state_or_settles_to_it():
    from dmpkit.primitives.rhythmic_dmp import RhythmicDMP

    model = arm_model()
    t = np.linspace(0.0, 1.0, 401)
    wave = np.sin(2 * np.pi * t / 0.5)[:, None] * np.array([0.0, 0.0, 0.0, 0.3, 0, 0.2, 0])
    runner = RhythmicDMP().fit(t, model.key_qpos[0] + wave, period=0.5).start(period=0.5)
    loop = ExecutionLoop(model)
    loop.start_from(runner)
    np.testing.assert_allclose(loop.q, runner.y)
    np.testing.assert_allclose(loop.qd, runner.yd)
    np.testing.assert_allclose(loop.q_des, runner.y)
    loop.bind(runner, loop.joint_names)
    log = loop.run(0.5)
    # No start-up transient: the robot tracks from the first tick.
    assert np.abs(log.tracking_error).max() < 0.01
    # Settling: placed at the posture at rest, held, then at rest there.
    settled = ExecutionLoop(model)
    settled.start_from(runner, settle=0.3)
    assert settled.t == pytest.approx(0.3, abs=2e-3)
    assert np.abs(settled.qd).max() < 0.05
    np.testing.assert_allclose(settled.q, runner.y, atol=0.02)
    with pytest.raises(ValueError, match="q must have"):
        settled.set_state([0.0, 1.0])
