"""The tennis forehand: teacher, ball flight, re-aiming, simulated swings and bad input."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dmpkit.experiments.tennis_ball import (
    GRAVITY,
    BallState,
    MissesHittingZoneError,
    ball_position,
    launch_state,
    predict_crossing,
)
from dmpkit.experiments.tennis_sim import (
    CONTACT_STANDOFF,
    TennisScene,
    launch_for,
    measure_trial,
)
from dmpkit.experiments.tennis_swing import plan_via_point, swing_timing, via_point_goal
from dmpkit.experiments.tennis_teacher import (
    SWING_JOINTS,
    make_teacher_demo,
    minimum_jerk_path,
    quintic,
)
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.robot.humanoid import TENNIS_BALL_RADIUS, humanoid_tennis_model
from dmpkit.robot.ik import UnreachableTargetError

# Every test here runs a simulation or a subprocess: the quick subset (-m "not slow") skips them.
pytestmark = pytest.mark.slow

LATERAL = np.linspace(-0.25, 0.25, 5)
HEIGHT = (-0.15, 0.0, 0.15)


@pytest.fixture(scope="module")
def scene() -> TennisScene:
    return TennisScene()


# ---------------------------------------------------------------------- teacher
def test_quintic_meets_its_boundary_conditions_and_is_minimum_jerk_at_rest():
    t = np.linspace(0.0, 0.8, 81)
    p, v, a = quintic([0.0, 1.0], [0.5, 0.0], [0.0, 2.0], [1.0, -1.0], [2.0, 0.0], [0.0, 0.0],
                      0.8, t)
    np.testing.assert_allclose(p[[0, -1]], [[0.0, 1.0], [1.0, -1.0]], atol=1e-12)
    np.testing.assert_allclose(v[[0, -1]], [[0.5, 0.0], [2.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(a[[0, -1]], [[0.0, 2.0], [0.0, 0.0]], atol=1e-10)
    # At rest at both ends: Flash & Hogan's 10 s^3 - 15 s^4 + 6 s^5 profile.
    p, _, _ = quintic([0.0], [0.0], [0.0], [2.0], [0.0], [0.0], 0.8, t)
    s = t / 0.8
    np.testing.assert_allclose(p[:, 0], 2.0 * (10 * s**3 - 15 * s**4 + 6 * s**5), atol=1e-12)


def test_minimum_jerk_path_passes_its_knots_with_their_velocities():
    knots = [0.0, 0.5, 1.2]
    pos = [[0.0], [1.0], [0.2]]
    vel = [[0.0], [3.0], [0.0]]
    t = np.array([0.0, 0.5, 1.2])
    np.testing.assert_allclose(minimum_jerk_path(knots, pos, vel, t), pos, atol=1e-12)
    h = 1e-6
    slope = (minimum_jerk_path(knots, pos, vel, [0.5 + h]) - minimum_jerk_path(
        knots, pos, vel, [0.5 - h])) / (2 * h)
    assert slope[0, 0] == pytest.approx(3.0, rel=1e-5)
    with pytest.raises(ValueError, match="knot_times"):
        minimum_jerk_path([0.0, 0.0], pos[:2], vel[:2], t)


def test_teacher_demo_is_a_noisy_recording_of_an_ik_solution_within_the_limits(scene):
    demo = scene.demo
    assert 100 <= 1.0 / np.mean(np.diff(demo.t)) <= 500
    assert demo.ik_error.max() < 2e-3  # the racket follows its minimum-jerk path
    noise = demo.q - demo.q_clean
    assert 0.5 * demo.noise_std < noise.std() < 1.5 * demo.noise_std
    model = scene.model
    ids = [model.joint(j).id for j in SWING_JOINTS]
    lo, hi = model.jnt_range[ids, 0], model.jnt_range[ids, 1]
    assert np.all(demo.q_clean >= lo) and np.all(demo.q_clean <= hi)
    # A smooth human-like movement: no joint faster than 8 rad/s.
    assert np.abs(np.gradient(demo.q_clean, demo.t, axis=0)).max() < 8.0
    with pytest.raises(ValueError, match="rate"):
        make_teacher_demo(model, rate=50.0)


# ---------------------------------------------------------------------- ball flight
def _simulate_ball(model, state: BallState, t_end: float):
    """The ball alone in flight (the robot frozen at its keyframe); times and positions."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    qa, va = model.joint("ball").qposadr[0], model.joint("ball").dofadr[0]
    data.qpos[qa : qa + 3] = state.position
    data.qvel[va : va + 3] = state.velocity
    frozen = data.qpos[:qa].copy()
    times, pos = [data.time], [data.qpos[qa : qa + 3].copy()]
    while data.time < t_end:
        mujoco.mj_step(model, data)
        data.qpos[:qa] = frozen
        data.qvel[:va] = 0.0
        times.append(data.time)
        pos.append(data.qpos[qa : qa + 3].copy())
    return np.array(times), np.array(pos)


@pytest.mark.parametrize("speed", [6.0, 9.0])
def test_ball_flight_prediction_matches_the_simulated_ball(scene, speed):
    ball = launch_for(scene, 0.1, -0.1, speed)
    crossing = predict_crossing(ball, scene.plane_x, radius=TENNIS_BALL_RADIUS)
    t, p = _simulate_ball(scene.model, ball, crossing.t + 0.02)
    # Along the flight, within the semi-implicit Euler lag g h t / 2 (plus a margin).
    h = scene.model.opt.timestep
    err = np.linalg.norm(ball_position(ball, t) - p, axis=1)
    assert err.max() <= 9.81 * h * t[-1] / 2 * 1.05 + 1e-6
    # Where and when the simulated ball crosses the plane.
    k = int(np.nonzero(p[:, 0] <= scene.plane_x)[0][0])
    w = (p[k - 1, 0] - scene.plane_x) / (p[k - 1, 0] - p[k, 0])
    t_sim = t[k - 1] + w * (t[k] - t[k - 1])
    p_sim = p[k - 1] + w * (p[k] - p[k - 1])
    assert abs(t_sim - crossing.t) < 1e-4
    np.testing.assert_allclose(p_sim, crossing.position, atol=4e-3)
    np.testing.assert_allclose(
        crossing.position[1:], scene.nominal_ball[1:] + np.array([0.1, -0.1]), atol=1e-9
    )


def test_launch_state_passes_through_its_target():
    target = np.array([0.4, -0.6, 1.1])
    ball = launch_state(target, 7.0, distance=8.0, height=1.0)
    crossing = predict_crossing(ball, 0.4)
    assert crossing.t == pytest.approx(8.0 / 7.0)
    np.testing.assert_allclose(crossing.position, target, atol=1e-12)
    np.testing.assert_allclose(crossing.velocity[2], ball.velocity[2] + GRAVITY[2] * crossing.t)


# ---------------------------------------------------------------------- re-aiming
@pytest.mark.parametrize("bounded", [False, True])
def test_ik_of_every_contact_point_of_the_grid(scene, bounded):
    model = scene.model
    ids = [model.joint(j).id for j in SWING_JOINTS]
    lo, hi = model.jnt_range[ids, 0], model.jnt_range[ids, 1]
    if bounded:  # the ranges that keep a 7.5 m/s ball's swing away from the joint limits
        t_contact = predict_crossing(launch_for(scene, 0.0, 0.0, 7.5), scene.plane_x).t
        lo, hi = scene.swing_bounds(t_contact)
    for dz in HEIGHT:
        for dy in LATERAL:
            ball_point = scene.nominal_ball + np.array([0.0, dy, dz])
            q, target, _ = scene.contact_posture(ball_point, bounds=(lo, hi) if bounded else None)
            rc, n = scene.racket_pose(q)
            assert np.linalg.norm(rc - target) < 1e-3
            # The ball's centre sits in front of the face's centre, along its normal.
            np.testing.assert_allclose(rc + CONTACT_STANDOFF * n, ball_point, atol=2e-3)
            assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
            # The face still faces the incoming ball (it comes from +x).
            assert n[0] > 0.7


def test_via_point_goal_puts_any_dmp_through_its_via_point():
    t = np.linspace(0.0, 1.0, 201)
    y = np.column_stack([np.sin(3 * t), t**2 - 0.5 * t])
    dmp = DiscreteDMP(30).fit(t, y)
    q_via = np.array([0.4, -0.3])
    goal = via_point_goal(dmp, y[0], 1.4, 0.9, q_via)
    r = dmp.rollout(start=y[0], start_velocity=np.zeros(2), goal=goal, duration=1.4, dt=0.9 / 450,
                    t_end=0.9)
    np.testing.assert_allclose(r.y[-1], q_via, atol=1e-9)


def test_a_reaimed_swing_reaches_its_joint_goal_at_contact_and_hits(scene):
    ball = launch_for(scene, 0.125, -0.15, 7.5)
    aim = scene.aim(ball)
    plan = aim.plan
    np.testing.assert_allclose(plan.contact_error(), 0.0, atol=1e-4)  # sampled at 2 ms
    # The duration follows the contact time: the demonstrated contact, time-scaled.
    scale = swing_timing(scene.swing, plan.t_start, plan.t_contact)
    assert plan.duration == pytest.approx(scale * scene.swing.demo_duration)
    log = scene.play(plan, ball)
    q_meas = np.array([np.interp(plan.t_contact, log.t, col) for col in log.q.T])
    q_meas = q_meas[scene.swing_index]
    assert np.abs(q_meas - plan.q_contact).max() < 0.02
    result = measure_trial(scene, plan, log)
    assert result.hit
    assert result.contact_error < 0.02
    assert abs(result.timing_error) < 0.005
    assert result.outgoing[0] > 0  # returned towards the thrower
    assert result.saturated_ticks == 0 and result.joint_margin > 0
    assert np.all(result.correlation[2:] > 0.95)


def test_the_teachers_swing_unchanged_misses_a_ball_it_was_not_aimed_at(scene):
    ball = launch_for(scene, 0.25, 0.15, 9.0)
    plan = scene.demo_swing()
    result = measure_trial(scene, plan, scene.play(plan, ball))
    assert not result.hit
    assert result.contact_error > 0.1


# ---------------------------------------------------------------------- bad input
def test_a_ball_that_never_reaches_the_hitting_zone_is_refused(scene):
    away = BallState([8.0, -0.6, 1.0], [3.0, 0.0, 2.0])
    with pytest.raises(MissesHittingZoneError, match=r"never reaches the hitting zone.*moves away"):
        scene.aim(away)
    short = BallState([8.0, -0.6, 1.0], [-2.0, 0.0, 0.0])
    with pytest.raises(MissesHittingZoneError, match="lands on the floor"):
        scene.aim(short)
    past = BallState([0.0, -0.6, 1.0], [-5.0, 0.0, 0.0])
    with pytest.raises(MissesHittingZoneError, match="past the hitting plane"):
        predict_crossing(past, 0.4)


def test_an_unreachable_contact_point_is_refused_with_the_closest_point(scene):
    with pytest.raises(UnreachableTargetError, match=r"unreachable.*closest reachable point"):
        scene.contact_posture(scene.nominal_ball + np.array([0.0, -1.5, 0.0]))
    ball = launch_state([scene.plane_x, -2.0, 1.0], 7.5)
    with pytest.raises(UnreachableTargetError):
        scene.aim(ball)


def test_a_negative_or_zero_ball_speed_is_refused():
    with pytest.raises(ValueError, match="speed must be a positive ball speed"):
        launch_state([0.4, -0.6, 1.0], -3.0)
    with pytest.raises(ValueError, match="speed"):
        launch_state([0.4, -0.6, 1.0], 0.0)
    from dmpkit.experiments.tennis import TennisExperiment

    with pytest.raises(ValueError, match="speeds must be positive"):
        TennisExperiment(speeds=[7.5, -1.0])


def test_a_ball_too_fast_for_the_torque_limits_is_refused_not_swung(scene):
    with pytest.raises(ValueError, match="torque limit"):
        scene.aim(launch_for(scene, 0.0, 0.0, 25.0))
    with pytest.raises(ValueError, match="t_contact"):
        plan_via_point(scene.swing, scene.swing.contact, 1.0, 0.9)


def test_model_has_a_racket_and_a_free_ball():
    model = humanoid_tennis_model()
    assert model.nu == 30 and model.nq == 37
    assert model.joint("ball").type == mujoco.mjtJoint.mjJNT_FREE
    assert model.npair == 1
    assert {model.geom(model.pair_geom1[0]).name, model.geom(model.pair_geom2[0]).name} == {
        "ball", "racket"
    }


def test_the_experiment_reports_claims_figures_video_and_numbers(tmp_path):
    from dmpkit.experiments.base import jsonable
    from dmpkit.experiments.tennis import TennisExperiment

    report = TennisExperiment(quick=True, lateral=[0.0], height=[0.0]).run(tmp_path)
    assert report.name == "tennis" and report.synthetic_data
    assert all(a.path.exists() for a in report.figures + report.videos)
    n = report.numbers
    assert n["reaimed"]["n_hit"] == 1 and n["baseline"]["n_balls"] == 1
    assert n["reaimed"]["contact_error_median_m"] < 0.02
    assert set(n["follow_through_designs"]) == {"via-point", "chained"}
    assert report.claims[0].holds is True
    jsonable(n)  # every number has a JSON form
