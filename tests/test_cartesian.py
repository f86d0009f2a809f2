"""Cartesian pose DMPs: quaternion algebra, discrete and periodic orientation, coupled arms."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from conftest import minimum_jerk
from dmpkit import CartesianDMP, CoupledRunner, PeriodicCartesianDMP, PoseTrajectory
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.numerics import quaternion as Q
from dmpkit.primitives.cartesian_coupling import RelativePoseCoupling
from dmpkit.primitives.cartesian_scaling import similarity


def pose_demo(turn_deg=270.0, n=400, duration=1.0, seed=0):
    """Synthetic: a curved reach turning by ``turn_deg`` about a drifting axis, quaternions with
    w >= 0 (so their sign flips where the turn passes 180 deg)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n)
    m = minimum_jerk(t / duration)
    p = np.c_[0.4 * m, 0.2 * np.sin(np.pi * m) + 0.1 * m, 0.1 * m - 0.05 * np.sin(2 * np.pi * m)]
    r = np.c_[0.3 * np.sin(np.pi * m) + 0.2 * m, 0.2 * m, np.radians(turn_deg) * m]
    q = Q.product(Q.exp(r), Q.exp(rng.normal(0.0, 0.3, 3)))
    return t, p, q * np.where(q[:, :1] < 0.0, -1.0, 1.0)


def wiping_demo(n_periods=3, period=1.0, n=200):
    """Synthetic wiping stroke: figure 8, tilting +-25 deg and twisting +-40 deg."""
    t = np.linspace(0.0, n_periods * period, n_periods * n, endpoint=False)
    ph = 2 * np.pi * t / period
    p = np.c_[0.5 + 0.15 * np.sin(ph), 0.08 * np.sin(2 * ph), 0.3 + 0.01 * np.cos(ph)]
    r = np.c_[np.radians(25) * np.sin(ph), np.radians(10) * np.cos(ph),
              np.radians(40) * np.sin(ph + 0.5)]
    q = Q.product(Q.exp(r), Q.exp(np.array([np.pi, 0.0, 0.0])))
    return t, p, q * np.where(q[:, :1] < 0.0, -1.0, 1.0)


@pytest.fixture(scope="module")
def demo():
    return pose_demo()


@pytest.fixture(scope="module")
def dmp(demo):
    return CartesianDMP(50).fit(*demo)


def degrees(p, q):
    return np.degrees(Q.angle_between(p, q))


# ---------------------------------------------------------------------- quaternion algebra

vectors = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)


@settings(max_examples=60, deadline=None)
@given(vectors, vectors)
# |v|^2 of this rotation underflows to a subnormal: log(-q) once lost 0.07 % of its 2 pi turn.
@example(np.array([0.0, 0.0, 4.448609759504355e-161]), np.zeros(3))
@example(np.array([0.0, 0.0, 2.225073858507e-311]), np.zeros(3))  # 1 / |v| overflows
def test_exp_log_product_agree_with_pytransform3d(a, b):
    pr = pytest.importorskip("pytransform3d.rotations")
    qa, qb = Q.exp(a), Q.exp(b)
    ref = pr.quaternion_from_compact_axis_angle(a)
    assert min(np.abs(qa - ref).max(), np.abs(qa + ref).max()) < 1e-12
    assert abs(np.linalg.norm(qa) - 1.0) < 1e-15
    assert np.allclose(Q.product(qa, qb), pr.concatenate_quaternions(qa, qb), atol=1e-12)
    assert np.allclose(Q.to_matrix(qa), pr.matrix_from_quaternion(qa), atol=1e-12)
    assert np.allclose(Q.left_jacobian(a), pr.left_jacobian_SO3(a), atol=1e-10)
    # log inverts exp on its branch (|a| <= 3 < 2 pi), and -q is the other branch
    assert np.allclose(Q.log(qa), a, atol=1e-10)
    other = Q.log(-qa)
    assert np.allclose(Q.exp(other), -qa, atol=1e-12)
    assert np.allclose(Q.nearest_branch(other, a), a, atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(vectors.map(lambda v: v * 1.5), vectors, vectors)
def test_rates_match_finite_differences_of_the_quaternion(r, rd, rdd):
    h = 1e-5

    def q_at(t):
        return Q.exp(r + rd * t + 0.5 * rdd * t * t)

    def omega_at(t):
        qd = (q_at(t + h) - q_at(t - h)) / (2 * h)
        return 2 * Q.product(qd, Q.conjugate(q_at(t)))[1:]

    omega, alpha = Q.rates(r, rd, rdd)
    assert np.allclose(omega, omega_at(0.0), atol=1e-8)
    assert np.allclose(alpha, (omega_at(1e-4) - omega_at(-1e-4)) / 2e-4, atol=1e-5)
    back_rd, back_rdd = Q.log_rates(r, omega, alpha)
    assert np.allclose(back_rd, rd, atol=1e-9) and np.allclose(back_rdd, rdd, atol=1e-8)


def test_small_angle_series_join_the_closed_forms():
    below, above = Q._coefficients(Q._SMALL * (1 - 1e-9)), Q._coefficients(Q._SMALL * (1 + 1e-9))
    assert np.allclose(below, above, rtol=1e-9, atol=0)
    assert np.allclose(Q._coefficients(0.0), (0.5, 1 / 6, -1 / 12, -1 / 60))


def test_continuous_and_mean():
    q = Q.exp(np.outer(np.linspace(0, 5, 50), [0.0, 0.0, 1.0]))
    flipped = q * np.where(q[:, :1] < 0, -1.0, 1.0)
    assert np.allclose(Q.continuous(flipped), q)
    m = Q.mean(Q.product(Q.exp(np.array([[0.1, 0, 0], [-0.1, 0, 0]])), Q.exp([0, 0.5, 0])))
    assert degrees(m, Q.exp([0, 0.5, 0])) < 1e-10


def test_angle_between_is_accurate_for_tiny_angles():
    q = Q.exp(np.array([0.3, -0.2, 0.1]))
    assert np.isclose(Q.angle_between(Q.product(Q.exp([1e-9, 0, 0]), q), -q), 1e-9, rtol=1e-6)


# ---------------------------------------------------------------------- discrete poses


def test_reproduces_a_turn_beyond_180_degrees_through_the_double_cover(demo, dmp):
    t, p, q = demo
    assert np.degrees(np.linalg.norm(dmp.start_rotation_)) > 250  # learned the long way round
    assert np.any(np.sum(q[1:] * q[:-1], axis=1) < 0)  # the input flips sign on the way
    out = dmp.rollout(dt=0.0025)
    idx = np.round(t / 0.0025).astype(int)
    assert np.max(np.linalg.norm(out.positions[idx] - p, axis=1)) / np.ptp(p, axis=0).max() < 5e-3
    assert np.max(degrees(out.quaternions[idx], q)) < 1.0
    # the replay is continuous on S^3 (no sign jumps)
    assert np.min(np.sum(out.quaternions[1:] * out.quaternions[:-1], axis=1)) > 0.99


def test_q_and_minus_q_give_the_same_movement(demo, dmp):
    t, p, q = demo
    a = dmp.rollout(start_orientation=q[0], goal_orientation=q[-1])
    b = dmp.rollout(start_orientation=-q[0], goal_orientation=-q[-1])
    assert np.max(degrees(a.quaternions, b.quaternions)) < 1e-9
    flipped = CartesianDMP(50).fit(t, p, -q).rollout()
    assert np.max(degrees(a.quaternions, flipped.quaternions)) < 1e-9


def test_runner_steps_equal_the_rollout(dmp):
    out = dmp.rollout(dt=0.002, t_end=1.5)
    runner = dmp.start()
    for _ in range(1, out.n_samples):
        state = runner.step(0.002)
    assert np.allclose(state.position, out.positions[-1], atol=1e-10)
    assert degrees(state.orientation, out.quaternions[-1]) < 1e-8
    assert np.allclose(state.angular_velocity, out.angular_velocities[-1], atol=1e-8)


def test_outputs_are_consistent_rates_of_the_pose(dmp):
    out = dmp.rollout(dt=0.001)
    q, w = out.quaternions, out.angular_velocities
    qd = np.gradient(q, 0.001, axis=0)
    omega = 2 * Q.product(qd, Q.conjugate(q))[:, 1:]
    assert np.abs(omega[2:-2] - w[2:-2]).max() < 1e-3 * np.abs(w).max()
    alpha = np.gradient(w, 0.001, axis=0)
    assert np.abs(alpha[2:-2] - out.angular_accelerations[2:-2]).max() < 1e-2 * np.abs(
        alpha).max()
    assert np.allclose(np.gradient(out.positions, 0.001, axis=0)[2:-2], out.velocities[2:-2],
                       atol=1e-4)


@pytest.mark.slow
def test_quaternion_norm_stays_unit_over_10000_steps(dmp):
    runner = dmp.start(duration=2.0)
    worst = 0.0
    for _ in range(10_000):
        worst = max(worst, abs(np.linalg.norm(runner.step(0.001).orientation) - 1.0))
    assert worst <= 1e-12


def test_converges_exactly_to_a_new_goal_pose(dmp, demo):
    _, p, q = demo
    goal_q = Q.product(Q.exp([0.5, 0.3, -0.4]), q[-1])
    goal_p = p[-1] + [0.1, -0.2, 0.05]
    out = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, duration=1.0, t_end=12.0,
                      dt=0.01)
    assert np.linalg.norm(out.positions[-1] - goal_p) < 1e-6
    assert degrees(out.quaternions[-1], goal_q) < 1e-4


@pytest.mark.parametrize(
    "formulation, scaling",
    [("minjerk", "none"), ("minjerk", "similarity"), ("hoffmann2009", "similarity"),
     ("ijspeert2013", "none")],
)
def test_new_goal_within_a_tenth_degree_and_a_millimetre_at_1_2_durations(
    demo, formulation, scaling
):
    t, p, q = demo
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dmp = CartesianDMP(50, formulation, scaling=scaling).fit(t, p, q)
    goal_q = Q.product(Q.exp([0.5, 0.3, -0.4]), q[-1])
    goal_p = p[-1] + [0.1, -0.2, 0.05]
    out = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, duration=2.0, t_end=2.4)
    assert np.linalg.norm(out.positions[-1] - goal_p) < 1e-3
    assert degrees(out.quaternions[-1], goal_q) < 0.1


def test_hoffmann2009_without_similarity_scaling_arrives_late(demo):
    t, p, q = demo
    dmp = CartesianDMP(50, "hoffmann2009").fit(t, p, q)
    goal_q = Q.product(Q.exp([0.5, 0.3, -0.4]), q[-1])
    goal_p = p[-1] + [0.1, -0.2, 0.05]
    late = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, duration=2.0, t_end=2.4)
    assert np.linalg.norm(late.positions[-1] - goal_p) > 0.01
    settled = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, duration=2.0,
                          t_end=24.0, dt=0.01)
    assert np.linalg.norm(settled.positions[-1] - goal_p) < 1e-6


def test_similarity_replay_is_the_demonstration_turned_and_stretched(demo):
    t, p, q = demo
    dmp = CartesianDMP(50, scaling="similarity").fit(t, p, q)
    goal_p = p[-1] + [0.1, -0.2, 0.05]
    start_p = p[0] + [0.0, 0.05, -0.02]
    out = dmp.rollout(start_position=start_p, goal_position=goal_p, dt=0.005)
    own = dmp.rollout(dt=0.005)
    s = similarity(p[-1] - p[0], goal_p - start_p)
    assert np.allclose(s @ (p[-1] - p[0]), goal_p - start_p)
    rot = s / np.linalg.norm(s[:, 0])
    assert np.allclose(rot @ rot.T, np.eye(3)) and np.linalg.det(rot) > 0
    assert np.allclose(out.positions, goal_p + (own.positions - p[-1]) @ s.T, atol=1e-12)
    assert np.max(degrees(out.quaternions, own.quaternions)) < 1e-9  # orientation unchanged


def test_similarity_of_opposite_and_zero_displacements():
    a = np.array([0.0, 0.0, 2.0])
    s = similarity(a, -0.5 * a)
    assert np.allclose(s @ a, -0.5 * a) and np.isclose(abs(np.linalg.det(s)), 0.25**3 * 8)
    assert np.array_equal(similarity(np.zeros(3), a), np.eye(3))
    assert np.array_equal(similarity(a, np.zeros(3)), np.eye(3))


@pytest.mark.slow
@pytest.mark.parametrize("scaling", ["none", "similarity"])
def test_online_goal_change_and_state_overwrite(demo, scaling):
    t, p, q = demo
    dmp = CartesianDMP(50, scaling=scaling).fit(t, p, q)
    runner = dmp.start(filter_changes=scaling == "none")
    for _ in range(200):
        runner.step(0.005)
    goal_q = Q.product(Q.exp([0.0, 0.0, 0.6]), q[-1])
    runner.set_goal(p[-1] + 0.05, goal_q)
    previous = runner.orientation
    jumps = []
    for _ in range(2000):
        state = runner.step(0.005)
        jumps.append(degrees(state.orientation, previous))
        previous = state.orientation
    assert max(jumps) < 2.0  # no jump at the goal change
    assert degrees(runner.orientation, goal_q) < 1e-3
    runner.set_state(p[0], -q[0], np.zeros(3), np.zeros(3))
    assert degrees(runner.orientation, q[0]) < 1e-9


def test_given_velocities_are_used(demo):
    t, p, q = demo
    base = CartesianDMP(50).fit(t, p, q)
    q_dense = Q.continuous(q)
    omega = 2 * Q.product(np.gradient(q_dense, t, axis=0), Q.conjugate(q_dense))[:, 1:]
    vel = np.gradient(p, t, axis=0)
    with_rates = CartesianDMP(50).fit(t, p, q, vel, omega)
    a, b = base.rollout(), with_rates.rollout()
    assert np.max(degrees(a.quaternions, b.quaternions)) < 0.5


def test_pose_trajectory_input_and_fit_returns_self(demo):
    t, p, q = demo
    model = CartesianDMP(20)
    assert model.fit(PoseTrajectory(t, p, q)) is model


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda t, p, q: (t, p, q * 1.01), "unit quaternions"),
        (lambda t, p, q: (t, p, np.where(np.arange(q.size).reshape(q.shape) == 7, np.nan, q)),
         "NaN"),
        (lambda t, p, q: (t, p, q[:, :3]), "length 4"),
        (lambda t, p, q: (t, p, q[:-1]), r"shape \(400, 4\)"),
        (lambda t, p, q: (t, p[:, :2], q), r"positions must have shape \(400, 3\)"),
        (lambda t, p, q: (t[:-1], p, q), "positions must have shape"),
    ],
)
def test_bad_pose_input_raises_value_error(demo, change, match):
    with pytest.raises(ValueError, match=match):
        CartesianDMP(20).fit(*change(*demo))


def test_bad_replay_input_raises_value_error(dmp, demo):
    with pytest.raises(ValueError, match="goal_orientation must be unit"):
        dmp.rollout(goal_orientation=[1.0, 0.2, 0.0, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        dmp.rollout(start_orientation=[np.nan, 0, 0, 1])
    with pytest.raises(ValueError, match="goal_position must have 3"):
        dmp.rollout(goal_position=[0.0, 1.0])
    with pytest.raises(ValueError, match="together"):
        dmp.rollout(start_velocity=np.zeros(3))
    with pytest.raises(ValueError, match="together"):
        t, p, q = demo
        CartesianDMP(20).fit(t, p, q, velocities=np.zeros_like(p))
    with pytest.raises(ValueError, match="not fitted"):
        CartesianDMP().rollout()
    with pytest.raises(ValueError, match="turns"):
        t, p, q = pose_demo(400.0)
        CartesianDMP(20).fit(t, p, q)


def test_model_file_round_trip(dmp, tmp_path):
    path = save_model(dmp, tmp_path / "pose.json")
    loaded = load_model(path)
    assert isinstance(loaded, CartesianDMP)
    a, b = dmp.rollout(), loaded.rollout()
    assert np.array_equal(a.quaternions, b.quaternions)
    scaled = CartesianDMP(20, scaling="similarity").fit(*pose_demo())
    again = load_model(save_model(scaled, tmp_path / "scaled.json"))
    assert again.scaling == "similarity"
    goal = scaled.goal_position_ + 0.1
    assert np.array_equal(again.rollout(goal_position=goal).positions,
                          scaled.rollout(goal_position=goal).positions)
    periodic = PeriodicCartesianDMP().fit(*wiping_demo(), period=1.0)
    back = load_model(save_model(periodic, tmp_path / "wipe.json"))
    assert np.array_equal(back.rollout().quaternions, periodic.rollout().quaternions)


# ---------------------------------------------------------------------- periodic orientation


@pytest.fixture(scope="module")
def wiping():
    t, p, q = wiping_demo()
    return (t, p, q), PeriodicCartesianDMP().fit(t, p, q, period=1.0)


def test_periodic_orientation_reproduces_the_stroke(wiping):
    (t, p, q), dmp = wiping
    out = dmp.rollout(dt=0.005, t_end=1.0)
    idx = np.arange(200)
    sel = np.round(t[idx] / 0.005).astype(int)
    assert np.max(degrees(out.quaternions[sel], q[idx])) < 0.5
    assert np.max(np.linalg.norm(out.positions[sel] - p[idx], axis=1)) < 2e-3


@pytest.mark.slow
def test_periodic_orientation_orbit_does_not_drift_over_1000_cycles(wiping):
    _, dmp = wiping
    dt = 0.01
    out = dmp.rollout(dt=dt, t_end=1000.0)
    per = round(1.0 / dt)
    drift = degrees(out.quaternions[:per], out.quaternions[-per - 1:-1])
    assert np.max(drift) <= 0.1
    assert np.max(np.abs(np.linalg.norm(out.quaternions, axis=1) - 1)) <= 1e-12


@pytest.mark.slow
def test_periodic_runner_around_a_moving_rest_pose(wiping):
    _, dmp = wiping
    t = np.linspace(0.0, 1.0, 101)
    m = minimum_jerk(t)
    turn = np.outer(m, [0.0, 0.0, np.pi / 2])
    rest_q = Q.product(Q.exp(turn), dmp.rest_orientation_)
    shift = CartesianDMP(20).fit(t, dmp.rest_position_ + np.outer(m, [0.2, 0.0, 0.0]), rest_q)
    runner = dmp.start(rest=shift.start(duration=2.0))
    fixed = dmp.start()
    states = [runner.state]
    for _ in range(1500):
        states.append(runner.step(0.002))
        fixed.step(0.002)
    # the oscillation is the fixed one carried by the moving rest pose ...
    rest = runner.rest.state
    carried = Q.product(Q.product(fixed.state.orientation, Q.conjugate(dmp.rest_orientation_)),
                        rest.orientation)
    assert degrees(states[-1].orientation, carried) < 1e-9
    assert np.allclose(states[-1].position,
                       fixed.state.position - dmp.rest_position_ + rest.position, atol=1e-12)
    # ... which has turned by 90 deg and moved by 20 cm
    assert degrees(rest.orientation, rest_q[-1]) < 0.5
    assert np.allclose(rest.position, dmp.rest_position_ + np.array([0.2, 0, 0]), atol=2e-3)
    # the reported angular velocity is the rate of the superposed orientation
    qs = np.array([s.orientation for s in states])
    omega = 2 * Q.product(np.gradient(qs, 0.002, axis=0), Q.conjugate(qs))[:, 1:]
    reported = np.array([s.angular_velocity for s in states])
    assert np.abs(omega[5:-5] - reported[5:-5]).max() < 1e-2 * np.abs(reported).max()


# ---------------------------------------------------------------------- coupled arms


@pytest.mark.slow
def test_relative_pose_coupling_holds_two_hands_on_one_object(demo):
    t, p, q = demo
    offset = np.array([0.0, 0.3, 0.0])
    left = CartesianDMP(30).fit(t, p, q)
    right = CartesianDMP(30).fit(t, p + Q.rotate(q, offset), q)
    # the right arm replays to a goal inconsistent with the left one's by 5 cm and 10 deg
    bad_goal = p[-1] + Q.rotate(q[-1], offset) + [0.05, 0.0, 0.0]
    bad_q = Q.product(Q.exp([0.0, 0.17, 0.0]), q[-1])

    def run(coupled):
        lr = left.start()
        rr = right.start(goal_position=bad_goal, goal_orientation=bad_q)
        runner = CoupledRunner(
            lr, rr, RelativePoseCoupling(offset, [1.0, 0, 0, 0], stiffness=2000.0)
        )
        worst = (0.0, 0.0)
        for _ in range(600):
            if coupled:
                runner.step(0.002)
            else:
                lr.step(0.002)
                rr.step(0.002)
            e = runner.relative_error()
            worst = (max(worst[0], e[0]), max(worst[1], e[1]))
        return worst

    free, held = run(False), run(True)
    assert free[0] > 0.04 and np.degrees(free[1]) > 8
    assert held[0] < 0.2 * free[0] and held[1] < 0.2 * free[1]


def test_relative_pose_coupling_checks_its_input():
    with pytest.raises(ValueError, match="relative_orientation must be unit"):
        RelativePoseCoupling([0, 0, 0], [2.0, 0, 0, 0])
    with pytest.raises(ValueError, match="leader_weight"):
        RelativePoseCoupling([0, 0, 0], [1.0, 0, 0, 0], leader_weight=2.0)
    with pytest.raises(TypeError, match="left must be a CartesianRunner"):
        CoupledRunner(object(), object())


# ---------------------------------------------------------------------- robot loop


class PoseOnArm:
    """A CartesianRunner driving an arm's joints: IK of the pose (warm-started at the last
    solution), joint velocity from the site Jacobian, acceleration by differencing it."""

    def __init__(self, model, site, runner, q0):
        import mujoco

        from dmpkit.robot import InverseKinematics

        self.mujoco = mujoco
        self.model, self.runner = model, runner
        self.ik = InverseKinematics(model, site, q0=q0, warm_start=True, restarts=0, max_iter=30)
        self.data = mujoco.MjData(model)
        self.sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        self.dofs = self.ik.chain.dof
        self.y = np.array(q0, float)
        self.yd = np.zeros_like(self.y)
        self.ydd = np.zeros_like(self.y)

    def step(self, dt):
        mj = self.mujoco
        state = self.runner.step(dt)
        q = self.ik(state.position, state.orientation)
        self.data.qpos[:] = q
        mj.mj_kinematics(self.model, self.data)
        mj.mj_comPos(self.model, self.data)
        jacp, jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        mj.mj_jacSite(self.model, self.data, jacp, jacr, self.sid)
        jac = np.vstack([jacp, jacr])[:, self.dofs]
        qd = np.linalg.lstsq(jac, np.r_[state.velocity, state.angular_velocity], rcond=None)[0]
        self.ydd = (qd - self.yd) / dt
        self.y, self.yd = q, qd
        return q, qd, self.ydd


@pytest.mark.slow
def test_cartesian_dmp_drives_the_7_dof_arm_at_420_hz():
    mujoco = pytest.importorskip("mujoco")
    from dmpkit.robot import ExecutionLoop, arm_model

    model = arm_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    home = data.qpos.copy()
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "fingertip")

    def pose(q):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[sid])
        return data.site_xpos[sid].copy(), quat

    # Synthetic demonstration: the fingertip pose along a joint-space minimum-jerk movement.
    target = home + np.array([0.5, 0.3, -0.4, -0.5, 0.8, 0.3, -0.2])
    t = np.linspace(0.0, 1.5, 301)
    poses = [pose(home + minimum_jerk(s) * (target - home)) for s in t / 1.5]
    p = np.array([a for a, _ in poses])
    q = Q.continuous(np.array([b for _, b in poses]))
    dmp = CartesianDMP(30).fit(t, p, q)
    loop = ExecutionLoop(model, sites=["fingertip"])
    driver = PoseOnArm(model, "fingertip", dmp.start(), loop.q)
    loop.bind(driver, loop.joint_names)
    log = loop.run(2.0)
    assert loop.controller.period == pytest.approx(1 / 420)
    plan = dmp.rollout(dt=1 / 420, t_end=2.0)
    n = min(len(plan.t), len(log.t))
    # the commanded joints put the fingertip at the planned pose (IK within 0.1 mm, 0.01 rad) ...
    for k in range(0, n, 40):
        commanded_p, commanded_q = pose(log.q_des[k])
        assert np.linalg.norm(commanded_p - plan.positions[k]) < 1e-4
        assert Q.angle_between(commanded_q, plan.quaternions[k]) < 1e-2
    # ... and the simulated arm follows it (computed torque, 420 Hz) within 5 mm and 1 deg
    assert np.max(np.linalg.norm(log.sites["fingertip"][:n] - plan.positions[:n], axis=1)) < 5e-3
    final_p, final_q = pose(log.qpos[-1])
    assert np.linalg.norm(final_p - p[-1]) < 5e-3
    assert degrees(final_q, q[-1]) < 1.0
    # within budget: a tick (pose step, IK, Jacobian, inverse dynamics) takes less than 1/420 s
    assert np.median(log.tick_time) < 1 / 420
