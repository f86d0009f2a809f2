r"""Pose DMPs, periodic orientation, obstacle avoidance and a pose on the arm: ``dmpkit reproduce``.

The paper, Schaal (2006) [1]_, develops movement primitives per degree of freedom; a tool's
orientation, learned and replayed as a pose, is the later extension of Ude et al. (2014) [2]_ in
the formulation of Koutras and Doulgeri (2020) [3]_ (:class:`~dmpkit.primitives.cartesian.
CartesianDMP`), with the periodic orientation DMP of Abu-Dakka et al. (2021) [4]_
(:class:`~dmpkit.primitives.cartesian.PeriodicCartesianDMP`) and the obstacle terms of Hoffmann
et al. (2009) [5]_ and Park et al. (2008) [6]_ (:mod:`dmpkit.primitives.obstacles`). This
experiment measures them in four parts, on data it makes itself:

1. pose reproduction of demonstrations that turn by more than 180 deg, through the double-cover
   boundary of the quaternions, and a replay to a new goal pose read at 1.2 times the duration;
2. a periodic wiping orientation over many cycles (drift of its orbit), and the same oscillation
   carried by a moving rest pose;
3. obstacle avoidance over random start, goal and sphere layouts, steering angle against
   potential field;
4. the 7-DOF arm replaying a pose movement to a new goal pose through inverse kinematics with
   orientation, under computed-torque control at 420 Hz.

The demonstration makers (:func:`pose_demo`, :func:`wiping_demo`, :func:`obstacle_layouts`)
build the same kinds of data as the library's benchmark of these primitives.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In Adaptive Motion of Animals and Machines (pp. 261-280). Springer.
.. [2] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [3] Koutras, L., Doulgeri, Z. (2020). A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space. Conference on Robot Learning, PMLR 100.
.. [4] Abu-Dakka, F. J., Saveriano, M., Peternel, L. (2021). Periodic DMP formulation for
   quaternion trajectories. IEEE International Conference on Advanced Robotics.
.. [5] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
.. [6] Park, D.-H., Hoffmann, H., Pastor, P., Schaal, S. (2008). Movement reproduction and
   obstacle avoidance with dynamic movement primitives and potential fields. IEEE-RAS
   International Conference on Humanoid Robots, 91-98.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dmpkit._validation import positive_int
from dmpkit.experiments.base import Artifact, Claim, ExperimentReport, ProgressCallback, stage
from dmpkit.experiments.figure_style import ACCENT, BAD, DEMO, GOOD, PALETTE, REPLAY, new_figure
from dmpkit.numerics import quaternion as Q
from dmpkit.primitives.cartesian import CartesianDMP, PeriodicCartesianDMP
from dmpkit.primitives.obstacles import Obstacle, PotentialField, SteeringAngle
from dmpkit.primitives.obstacles import rollout as obstacle_rollout
from dmpkit.primitives.superposition import point_to_point_dmp

#: Replay step (s) of the open-loop parts.
DT = 0.002
#: Kernels per DOF of the discrete pose DMPs.
N_BASIS = 50
#: Total turns (deg) of the three pose demonstrations.
TURNS = (200.0, 270.0, 320.0)
#: The controller's tick budget (s): one period at 420 Hz.
TICK_BUDGET = 1.0 / 420.0
#: The arm's tool site.
SITE = "fingertip"
#: Targets of the issue these primitives were built for.
NORM_TARGET = 1e-12
GOAL_MM, GOAL_DEG = 1.0, 0.1
DRIFT_DEG = 0.1
#: The arm's new goal pose relative to the demonstrated one: a shift (m, world frame) and a turn
#: (rotation vector, rad, world frame) of 20 deg.
ARM_GOAL_SHIFT = np.array([-0.03, 0.03, -0.03])
ARM_GOAL_TURN = np.radians(20.0) * np.array([0.6, 0.0, 0.8])


# ---------------------------------------------------------------------- synthetic data


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Return the minimum-jerk profile ``10 s^3 - 15 s^4 + 6 s^5`` on ``s`` in [0, 1]."""
    s = np.asarray(s, float)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def pose_demo(turn_deg: float, n: int = 500, duration: float = 1.0, seed: int = 0):
    """Return a synthetic pose demonstration: a curved reach, the tool turning about a moving axis.

    The rotation vector grows along a minimum-jerk profile to ``turn_deg`` about z plus a smaller
    tilt, applied to a random initial orientation; the quaternions are returned with ``w >= 0``,
    so their sign flips where the turn passes 180 deg (the double-cover boundary).

    Returns
    -------
    t : array (n,)
    positions : array (n, 3)
    quaternions : array (n, 4)
    """
    n = positive_int(n, "n", minimum=10)
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, float(duration), n)
    m = minimum_jerk(t / t[-1])
    a, b = rng.uniform(0.1, 0.3, 2)
    p = np.c_[0.4 * m, a * np.sin(np.pi * m) + 0.1 * m, 0.1 * m - 0.2 * b * np.sin(2 * np.pi * m)]
    r = np.c_[0.3 * np.sin(np.pi * m) + 0.2 * m, 0.2 * m, np.radians(turn_deg) * m]
    q = Q.product(Q.exp(r), Q.exp(rng.normal(0.0, 0.3, 3)))
    return t, p, q * np.where(q[:, :1] < 0.0, -1.0, 1.0)


def wiping_demo(n_periods: int = 3, period: float = 1.0, n: int = 200):
    """Return a synthetic wiping stroke: a figure 8, the tool tilting +-25 deg, twisting +-40 deg.

    Around a downward-pointing rest orientation (a half turn about x); ``n`` samples per period,
    quaternions with ``w >= 0``.
    """
    t = np.linspace(0.0, n_periods * period, n_periods * n, endpoint=False)
    ph = 2 * np.pi * t / period
    p = np.c_[0.5 + 0.15 * np.sin(ph), 0.08 * np.sin(2 * ph), 0.3 + 0.01 * np.cos(ph)]
    r = np.c_[np.radians(25) * np.sin(ph), np.radians(10) * np.cos(ph),
              np.radians(40) * np.sin(ph + 0.5)]
    q = Q.product(Q.exp(r), Q.exp(np.array([np.pi, 0.0, 0.0])))
    return t, p, q * np.where(q[:, :1] < 0.0, -1.0, 1.0)


def obstacle_layouts(n: int, seed: int = 1):
    """Random ``(start, goal, centre, radius)`` layouts with a free path around a sphere.

    Start and goal uniform in a 1 m cube, at least 0.4 m apart; a sphere of radius 3-10 cm centred
    near the middle of the straight line between them (so the unmodified movement runs into it);
    start and goal at least 2.5 radii outside it.
    """
    n = positive_int(n, "n")
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        start, goal = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
        if np.linalg.norm(goal - start) < 0.4:
            continue
        radius = rng.uniform(0.03, 0.1)
        centre = start + rng.uniform(0.35, 0.65) * (goal - start) + rng.normal(0, 0.3 * radius, 3)
        if min(np.linalg.norm(start - centre), np.linalg.norm(goal - centre)) < 2.5 * radius:
            continue
        out.append((start, goal, centre, radius))
    return out


def _degrees(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.degrees(Q.angle_between(p, q))


# ---------------------------------------------------------------------- 1. discrete poses


def reproduction(turns=TURNS, n_basis: int = N_BASIS) -> list[dict]:
    """Fit each pose demonstration and replay it: errors at the demonstration's samples.

    Position error as % of the largest extent of the demonstrated path, orientation error as the
    largest rotation angle (deg) between replay and demonstration.
    """
    rows = []
    for turn in turns:
        t, p, q = pose_demo(turn)
        dmp = CartesianDMP(n_basis).fit(t, p, q)
        out = dmp.rollout(dt=DT)
        idx = np.round(t / DT).astype(int)
        extent = float(np.max(np.ptp(p, axis=0)))
        flips = int(np.sum(np.sum(q[1:] * q[:-1], axis=1) < 0.0))
        rows.append({
            "turn_deg": turn,
            "position_error_pct": 100 * float(np.max(np.linalg.norm(out.positions[idx] - p,
                                                                    axis=1))) / extent,
            "orientation_error_deg": float(np.max(_degrees(out.quaternions[idx], q))),
            "sign_flips_in_demo": flips,
            "demo": (t, p, q),
            "replay": out,
            "dmp": dmp,
        })
    return rows


def norm_error(dmp: CartesianDMP, n_steps: int, dt: float = 0.001) -> float:
    """Largest ``| |q| - 1 |`` over ``n_steps`` online steps (the movement stretched to fit)."""
    runner = dmp.start(duration=0.5 * n_steps * dt)
    worst = 0.0
    for _ in range(n_steps):
        state = runner.step(dt)
        worst = max(worst, abs(float(np.linalg.norm(state.orientation)) - 1.0))
    return worst


def new_goal(dmp: CartesianDMP, duration: float = 2.0, factor: float = 1.2) -> dict:
    """Replay to a goal pose turned by about 40 deg and moved by 23 cm; errors at ``factor`` x T."""
    goal_q = Q.product(Q.exp(np.array([0.5, 0.3, -0.4])), dmp.goal_orientation_)
    goal_p = dmp.goal_position_ + np.array([0.1, -0.2, 0.05])
    replay = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, duration=duration,
                         t_end=factor * duration, dt=DT)
    return {
        "goal_turn_deg": float(_degrees(goal_q, dmp.goal_orientation_)),
        "goal_shift_mm": 1000 * float(np.linalg.norm(goal_p - dmp.goal_position_)),
        "duration_s": duration,
        "read_at_s": factor * duration,
        "position_error_mm": 1000 * float(np.linalg.norm(replay.positions[-1] - goal_p)),
        "orientation_error_deg": float(_degrees(replay.quaternions[-1], goal_q)),
        "norm_error": float(np.max(np.abs(np.linalg.norm(replay.quaternions, axis=1) - 1.0))),
        "replay": replay,
        "goal": (goal_p, goal_q),
    }


# ---------------------------------------------------------------------- 2. periodic


def periodic(cycles: int, dt: float = 0.005) -> dict:
    """Replay the learned wiping stroke for ``cycles`` periods around its fixed rest pose.

    Drift: the largest angle between the orientations of the first and of the last cycle at the
    same phase; reproduction: against the demonstration's first period.
    """
    t, p, q = wiping_demo()
    dmp = PeriodicCartesianDMP().fit(t, p, q, period=1.0)
    per = round(1.0 / dt)
    out = dmp.rollout(t_end=float(cycles), dt=dt)
    drift = _degrees(out.quaternions[:per], out.quaternions[-per - 1:-1])
    sel = np.arange(0, 200, 2)
    idx = np.round(t[sel] / dt).astype(int)
    return {
        "dmp": dmp,
        "cycles": cycles,
        "drift_deg": float(np.max(drift)),
        "reproduction_deg": float(np.max(_degrees(out.quaternions[idx], q[sel]))),
        "reproduction_mm": 1000 * float(np.max(np.linalg.norm(out.positions[idx] - p[sel],
                                                              axis=1))),
        "norm_error": float(np.max(np.abs(np.linalg.norm(out.quaternions, axis=1) - 1.0))),
        "first_cycle": out.quaternions[:per],
        "last_cycle": out.quaternions[-per - 1:-1],
        "demo": (t, p, q),
    }


def moving_rest(dmp: PeriodicCartesianDMP, cycles: int = 8, dt: float = 0.002,
                shift_time: float = 2.0) -> dict:
    """Return the wiping oscillation carried by a rest pose that moves 20 cm and turns 90 deg.

    The rest pose is a discrete :class:`CartesianDMP` (minimum-jerk shift over ``shift_time``)
    stepped with the oscillation. Measured: the distance of the superposed orientation from the
    fixed-rest oscillation carried by the rest pose (the superposition's identity), and the drift
    of the orientation relative to the rest between the first and the last cycle.
    """
    t = np.linspace(0.0, 1.0, 101)
    m = minimum_jerk(t)
    rest_q = Q.product(Q.exp(np.outer(m, [0.0, 0.0, np.pi / 2])), dmp.rest_orientation_)
    shift = CartesianDMP(20).fit(t, dmp.rest_position_ + np.outer(m, [0.2, 0.0, 0.0]), rest_q)
    runner = dmp.start(rest=shift.start(duration=shift_time))
    fixed = dmp.start()
    n = round(cycles * dmp.period_ / dt)
    rows = {"t": [], "q": [], "p": [], "rest_q": [], "rest_p": [], "rel": []}
    carried_err = 0.0
    for k in range(n + 1):
        if k:
            runner.step(dt)
            fixed.step(dt)
        s, rest = runner.state, runner.rest.state
        carried = Q.product(Q.product(fixed.state.orientation,
                                      Q.conjugate(dmp.rest_orientation_)), rest.orientation)
        carried_err = max(carried_err, float(_degrees(s.orientation, carried)))
        rows["t"].append(k * dt)
        rows["q"].append(s.orientation)
        rows["p"].append(s.position)
        rows["rest_q"].append(rest.orientation)
        rows["rest_p"].append(rest.position)
        rows["rel"].append(Q.product(s.orientation, Q.conjugate(rest.orientation)))
    out = {k: np.array(v) for k, v in rows.items()}
    per = round(dmp.period_ / dt)
    rel = out["rel"]
    out.update(
        cycles=cycles,
        carried_error_deg=carried_err,
        relative_drift_deg=float(np.max(_degrees(rel[:per], rel[-per - 1:-1]))),
        rest_turn_deg=float(_degrees(out["rest_q"][-1], out["rest_q"][0])),
        rest_shift_mm=1000 * float(np.linalg.norm(out["rest_p"][-1] - out["rest_p"][0])),
        norm_error=float(np.max(np.abs(np.linalg.norm(out["q"], axis=1) - 1.0))),
    )
    return out


# ---------------------------------------------------------------------- 3. obstacles


def _path_length(y: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(y, axis=0), axis=1)))


def obstacle_trials(n_layouts: int, seed: int = 1, t_end: float = 2.0) -> dict:
    """Replay a straight minimum-jerk reach past a sphere with each obstacle term.

    Success: never inside the sphere and, at ``t_end`` (twice the 1 s movement), within 1 % of the
    start-goal distance of the goal. Overhead: path length over the replay without obstacle.
    """
    dmp = point_to_point_dmp(3, 30)
    results = {name: {"success": [], "entered": [], "overhead": []}
               for name in ("none", "steering angle", "potential field")}
    paths = []
    for start, goal, centre, radius in obstacle_layouts(n_layouts, seed):
        sphere = Obstacle(centre, radius)
        layout_paths = {}
        base_length = None
        for name, term in (("none", None), ("steering angle", SteeringAngle(sphere)),
                           ("potential field", PotentialField(sphere))):
            y = obstacle_rollout(dmp, [] if term is None else [term], start=start, goal=goal,
                                 duration=1.0, dt=DT, t_end=t_end).y
            inside = bool(np.any(np.linalg.norm(y - centre, axis=1) < radius))
            reached = np.linalg.norm(y[-1] - goal) <= 0.01 * np.linalg.norm(goal - start)
            length = _path_length(y)
            base_length = length if term is None else base_length
            results[name]["success"].append((not inside) and bool(reached))
            results[name]["entered"].append(inside)
            results[name]["overhead"].append(length / base_length - 1.0)
            layout_paths[name] = y
        if len(paths) < 3:
            paths.append(((start, goal, centre, radius), layout_paths))
    summary = {}
    for name, r in results.items():
        summary[name] = {
            "success_pct": 100 * float(np.mean(r["success"])),
            "entered_pct": 100 * float(np.mean(r["entered"])),
            "median_overhead_pct": 100 * float(np.median(r["overhead"])),
        }
    return {"n_layouts": n_layouts, "summary": summary, "paths": paths}


# ---------------------------------------------------------------------- 4. the arm


class PoseOnArm:
    """A :class:`~dmpkit.primitives.cartesian.CartesianRunner` driving an arm's joints.

    Each step: the pose's next sample, inverse kinematics with orientation (warm-started at the
    last solution), the joint velocity from the site Jacobian (least squares on the linear and
    angular velocity) and the joint acceleration by differencing it. Bound to an
    :class:`~dmpkit.robot.ExecutionLoop`, it is stepped once per controller tick.
    """

    def __init__(self, model, site: str, runner, q0: np.ndarray) -> None:
        import mujoco

        from dmpkit.robot import InverseKinematics

        self._mj = mujoco
        self.model, self.runner = model, runner
        self.ik = InverseKinematics(model, site, q0=q0, warm_start=True, restarts=0, max_iter=30)
        self.data = mujoco.MjData(model)
        self.sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        self.dofs = self.ik.chain.dof
        self._jac = np.zeros((6, model.nv))
        self.y = np.array(q0, float)
        self.yd = np.zeros_like(self.y)
        self.ydd = np.zeros_like(self.y)

    def step(self, dt: float):
        """Advance the pose by ``dt``; return the joints' position, velocity and acceleration."""
        mj = self._mj
        state = self.runner.step(dt)
        q = self.ik(state.position, state.orientation)
        self.data.qpos[:] = q
        mj.mj_kinematics(self.model, self.data)
        mj.mj_comPos(self.model, self.data)
        mj.mj_jacSite(self.model, self.data, self._jac[:3], self._jac[3:], self.sid)
        qd = np.linalg.lstsq(self._jac[:, self.dofs],
                             np.r_[state.velocity, state.angular_velocity], rcond=None)[0]
        self.ydd = (qd - self.yd) / dt
        self.y, self.yd = q, qd
        return q, qd, self.ydd


def _site_pose(model, data, sid: int, qpos: np.ndarray):
    import mujoco

    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[sid].copy())
    return data.site_xpos[sid].copy(), quat


def arm_replay(duration: float = 1.5, factor: float = 1.2, video: Path | None = None,
               fps: float = 20.0) -> dict:
    """Replay a pose movement on the 7-DOF arm to a new goal pose at 420 Hz.

    The demonstration (synthetic) is the fingertip's pose along a joint-space minimum-jerk movement
    from the arm's home posture; the replay's goal pose is moved by 5 cm and turned by 20 deg
    from the demonstrated one. The loop runs ``factor`` times the duration. Measured: the
    fingertip's pose against the planned pose at every tick (the simulated arm) and at the
    commanded joints (the IK), the final pose against the new goal, and the tick times.
    """
    import mujoco

    from dmpkit.robot import ComputedTorqueController, ExecutionLoop, arm_model

    model = arm_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    home = data.qpos.copy()
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, SITE)
    target = home + np.array([0.5, 0.3, -0.4, -0.5, 0.8, 0.3, -0.2])
    t = np.linspace(0.0, duration, 301)
    poses = [_site_pose(model, data, sid, home + s * (target - home))
             for s in minimum_jerk(t / duration)]
    p = np.array([a for a, _ in poses])
    q = Q.continuous(np.array([b for _, b in poses]))
    dmp = CartesianDMP(30).fit(t, p, q)
    goal_p = p[-1] + ARM_GOAL_SHIFT
    goal_q = Q.product(Q.exp(ARM_GOAL_TURN), q[-1])
    loop = ExecutionLoop(model, ComputedTorqueController(model), sites=[SITE])
    driver = PoseOnArm(model, SITE, dmp.start(goal_position=goal_p, goal_orientation=goal_q),
                       loop.q)
    loop.bind(driver, loop.joint_names)
    log = loop.run(factor * duration)
    period = loop.controller.period
    # The ticks fall on physics steps (the first at or after each k / 420 s): the plan is sampled
    # at the physics step, and read at each tick's own time.
    step = float(model.opt.timestep)
    plan = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, dt=step,
                       t_end=factor * duration + 2 * period)
    at = np.round(np.asarray(log.t) / step).astype(int)
    n = int(np.sum(at < len(plan.t)))
    at = at[:n]
    arm = [_site_pose(model, data, sid, row) for row in log.qpos[:n]]
    arm_p = np.array([a for a, _ in arm])
    arm_q = np.array([b for _, b in arm])
    # The joints commanded at tick k are the IK of the pose at k / 420 s (the runner's clock).
    commanded = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, dt=period,
                            t_end=(n - 1) * period)
    n_cmd = min(n, len(commanded.t))
    cmd_plan_p, cmd_plan_q = commanded.positions[:n_cmd], commanded.quaternions[:n_cmd]
    cmd = [_site_pose(model, data, sid, row) for row in log.q_des[:n_cmd]]
    cmd_p = np.array([a for a, _ in cmd])
    cmd_q = np.array([b for _, b in cmd])
    pos_err = 1000 * np.linalg.norm(arm_p - plan.positions[at], axis=1)
    ori_err = _degrees(arm_q, plan.quaternions[at])
    out = {
        "rate_hz": 1.0 / period,
        "ticks": len(log.t),
        "t": log.t[:n],
        "plan": plan,
        "arm_positions": arm_p,
        "position_error_mm": pos_err,
        "orientation_error_deg": ori_err,
        "max_position_error_mm": float(np.max(pos_err)),
        "max_orientation_error_deg": float(np.max(ori_err)),
        "ik_position_error_mm": 1000 * float(np.max(np.linalg.norm(cmd_p - cmd_plan_p,
                                                                   axis=1))),
        "ik_orientation_error_deg": float(np.max(_degrees(cmd_q, cmd_plan_q))),
        "plan_final_position_error_mm": 1000 * float(np.linalg.norm(plan.positions[at[-1]]
                                                                    - goal_p)),
        "plan_final_orientation_error_deg": float(_degrees(plan.quaternions[at[-1]], goal_q)),
        "max_joint_error_rad": float(np.max(np.abs(log.q - log.q_des))),
        "final_joint_error_rad": float(np.max(np.abs(log.q[-1] - log.q_des[-1]))),
        "final_position_error_mm": 1000 * float(np.linalg.norm(arm_p[-1] - goal_p)),
        "final_orientation_error_deg": float(_degrees(arm_q[-1], goal_q)),
        "goal_shift_mm": 1000 * float(np.linalg.norm(goal_p - p[-1])),
        "goal_turn_deg": float(_degrees(goal_q, q[-1])),
        "tick_time_s": np.asarray(log.tick_time),
        "tick_cpu_time_s": np.asarray(log.tick_cpu_time),
        "median_tick_ms": 1000 * float(np.median(log.tick_time)),
        "p95_tick_ms": 1000 * float(np.percentile(log.tick_time, 95)),
        "median_tick_cpu_ms": 1000 * float(np.median(log.tick_cpu_time)),
        "over_budget_pct": 100 * float(np.mean(np.asarray(log.tick_time) > TICK_BUDGET)),
        "demo_positions": p,
        "goal": (goal_p, goal_q),
        "video": None,
    }
    if video is not None:
        from dmpkit.robot.render import animate_log

        out["video"] = animate_log(model, log, video, fps=fps, camera="iso", width=400,
                                   height=300, bodies=("upper_arm",), sites=[SITE])
    return out


# ---------------------------------------------------------------------- figures


#: Colours of the x, y and z axes of a drawn tool frame (red, green, blue).
_AXIS_COLOURS = (PALETTE[4], PALETTE[2], PALETTE[0])


def _triads(ax, positions, quaternions, every: int, length: float) -> None:
    """Draw the tool's x (red), y (green) and z (blue) axes at every ``every``-th sample."""
    for k in range(0, len(positions), every):
        rot = Q.to_matrix(quaternions[k])
        for axis, colour in zip(range(3), _AXIS_COLOURS, strict=True):
            a = positions[k]
            b = a + length * rot[:, axis]
            ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color=colour, lw=1.0)


def _equal_axes(ax, points: np.ndarray) -> None:
    """Give a 3-D axes the same scale on x, y and z around ``points``."""
    mid = 0.5 * (points.min(axis=0) + points.max(axis=0))
    half = 0.55 * float(np.max(np.ptp(points, axis=0)))
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, strict=True):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))


def plot_reproduction(rows: list[dict], goal: dict, path: Path) -> Path:
    """Quaternion components of the 320 deg demonstration and its replay; the new-goal replay."""
    fig = new_figure(11, 4.2)
    ax = fig.add_subplot(1, 2, 1)
    row = rows[-1]
    t, _, q = row["demo"]
    out = row["replay"]
    for i, (name, colour) in enumerate(zip("wxyz", ("#202124", *_AXIS_COLOURS),
                                           strict=True)):
        ax.plot(t[::8], q[::8, i], ".", color=colour, ms=3, label=f"demo {name}")
        ax.plot(out.t, out.quaternions[:, i], "-", color=colour, lw=1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("quaternion component")
    ax.set_title(f"{row['turn_deg']:.0f} deg turn: demo (dots, w >= 0) and replay (lines)")
    ax.legend(fontsize=7, ncol=2)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    base = rows[1]["replay"]
    replay = goal["replay"]
    ax3.plot(*base.positions.T, color=DEMO, lw=1.8, label="replay to the demonstrated goal")
    ax3.plot(*replay.positions.T, color=REPLAY, lw=1.8, label="replay to the new goal")
    ax3.scatter(*base.positions[-1], color=DEMO, marker="*", s=60)
    ax3.scatter(*goal["goal"][0], color=REPLAY, marker="*", s=60)
    _triads(ax3, base.positions, base.quaternions, 125, 0.04)
    _triads(ax3, replay.positions, replay.quaternions, 240, 0.04)
    _equal_axes(ax3, np.vstack([base.positions, replay.positions]))
    ax3.set_title("new goal pose (tool axes along the path)", fontsize=9)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.legend(fontsize=7, loc="upper left")
    fig.savefig(path, dpi=110, facecolor="white")
    return path


def plot_periodic(fixed: dict, moving: dict, path: Path) -> Path:
    """First and last cycle of the fixed-rest oscillation; the orientation over a moving rest."""
    fig = new_figure(11, 4)
    axes = fig.subplots(1, 2)
    rest = fixed["dmp"].rest_orientation_
    phase = np.linspace(0.0, 1.0, len(fixed["first_cycle"]), endpoint=False)
    for cycle, style, label in ((fixed["first_cycle"], "-", "cycle 1"),
                                (fixed["last_cycle"], "--", f"cycle {fixed['cycles']}")):
        r = np.degrees(Q.principal_log(Q.product(cycle, Q.conjugate(rest))))
        for i, colour in enumerate(_AXIS_COLOURS):
            axes[0].plot(phase, r[:, i], style, color=colour, lw=1.2,
                         label=f"{label}, r{'xyz'[i]}")
    axes[0].set_xlabel("phase (cycles)")
    axes[0].set_ylabel("rotation from the rest orientation (deg)")
    axes[0].set_title(f"wiping orientation, drift {fixed['drift_deg']:.1e} deg", fontsize=9)
    axes[0].legend(fontsize=7, ncol=2)
    t = moving["t"]
    ref = moving["rest_q"][0]
    for series, style, label in ((moving["q"], "-", "tool"), (moving["rest_q"], "--", "rest")):
        r = np.degrees(Q.unwrap(Q.principal_log(Q.product(series, Q.conjugate(ref)))))
        for i, colour in enumerate(_AXIS_COLOURS):
            axes[1].plot(t, r[:, i], style, color=colour, lw=1.0, label=f"{label} r{'xyz'[i]}")
    axes[1].set_xlabel("t (s)")
    axes[1].set_ylabel("rotation from the initial rest orientation (deg)")
    axes[1].set_title("the same stroke on a rest pose turning 90 deg and moving 20 cm",
                      fontsize=9)
    axes[1].legend(fontsize=7, ncol=2)
    fig.savefig(path, dpi=110, facecolor="white")
    return path


def plot_obstacles(paths: list, path: Path) -> Path:
    """Plot a few layouts: the replay without a term, with the steering angle, with the field."""
    fig = new_figure(12, 4.2)
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
    colours = {"none": DEMO, "steering angle": REPLAY, "potential field": ACCENT}
    for k, ((start, goal, centre, radius), ys) in enumerate(paths):
        ax = fig.add_subplot(1, len(paths), k + 1, projection="3d")
        s = centre[:, None, None] + radius * sphere
        ax.plot_wireframe(s[0], s[1], s[2], color=BAD, lw=0.4, alpha=0.6)
        for name, y in ys.items():
            ax.plot(*y.T, color=colours[name], lw=1.0 if name == "none" else 1.6,
                    ls="--" if name == "none" else "-", label=name)
        ax.scatter(*start, color="#202124", s=12)
        ax.scatter(*goal, color="#202124", marker="*", s=40)
        _equal_axes(ax, np.vstack(list(ys.values())))
        ax.set_title(f"layout {k + 1}: sphere r = {100 * radius:.0f} cm", fontsize=9)
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.savefig(path, dpi=110, facecolor="white")
    return path


def plot_arm(arm: dict, path: Path) -> Path:
    """Fingertip path, pose errors against the plan over time and the tick times."""
    fig = new_figure(13, 4)
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    plan = arm["plan"]
    ax3.plot(*arm["demo_positions"].T, color=DEMO, lw=1, label="demonstration")
    ax3.plot(*plan.positions.T, color=REPLAY, lw=1.5, label="plan to the new goal")
    ax3.plot(*arm["arm_positions"].T, ":", color="#202124", lw=1.2, label="simulated fingertip")
    _triads(ax3, plan.positions, plan.quaternions, 180, 0.012)
    _equal_axes(ax3, np.vstack([arm["demo_positions"], plan.positions]))
    ax3.set_title("fingertip pose on the 7-DOF arm", fontsize=9)
    ax3.legend(fontsize=7, loc="upper left")
    ax = fig.add_subplot(1, 3, 2)
    ax.plot(arm["t"], arm["position_error_mm"], color=REPLAY, label="position (mm)")
    ax.plot(arm["t"], arm["orientation_error_deg"], color=ACCENT,
            label="orientation (deg)")
    ax.set_xlabel("t (s)")
    ax.set_title("simulated fingertip vs planned pose", fontsize=9)
    ax.legend(fontsize=8)
    ax = fig.add_subplot(1, 3, 3)
    ax.hist(1000 * arm["tick_time_s"], bins=40, color=GOOD, alpha=0.8, label="wall")
    ax.hist(1000 * arm["tick_cpu_time_s"], bins=40, color=DEMO, alpha=0.6,
            label="thread CPU")
    ax.axvline(1000 * TICK_BUDGET, color=BAD, ls="--", label="budget 2.38 ms")
    ax.set_xlabel("tick time (ms)")
    ax.set_ylabel("ticks")
    ax.set_title("tick: pose step, IK, Jacobian, inverse dynamics", fontsize=9)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110, facecolor="white")
    return path


# ---------------------------------------------------------------------- the experiment


def _mm_deg(mm: float, deg: float) -> str:
    return f"{mm:.3f} mm, {deg:.4f} deg"


class PosesExperiment:
    """Cartesian pose DMPs, periodic orientation, obstacle avoidance and a pose on the arm.

    Parameters
    ----------
    quick : bool
        Fewer norm-check steps, periodic cycles and obstacle layouts, a shorter video.
    n_layouts : int, optional
        Random obstacle layouts (default 150, quick 25).
    cycles : int, optional
        Periodic cycles of the drift measurement (default 1,000, quick 200).
    arm : bool
        Run part 4 (the MuJoCo arm); without it the section has parts 1-3 only.
    video : bool
        Write the arm's video.
    seed : int
        Seed of the obstacle layouts.
    """

    name = "poses"
    title = "Cartesian pose DMPs: orientation, periodic wiping, obstacles, a pose on the arm"

    def __init__(
        self,
        *,
        quick: bool = False,
        n_layouts: int | None = None,
        cycles: int | None = None,
        arm: bool = True,
        video: bool = True,
        seed: int = 1,
    ) -> None:
        self.quick = bool(quick)
        self.n_layouts = positive_int(25 if quick else 150, "n_layouts") if n_layouts is None \
            else positive_int(n_layouts, "n_layouts")
        self.cycles = (200 if quick else 1000) if cycles is None else positive_int(
            cycles, "cycles", minimum=2)
        self.norm_steps = 2000 if quick else 10_000
        if not isinstance(arm, bool) or not isinstance(video, bool):
            raise TypeError("arm and video must be True or False")
        self.arm = arm
        self.video = video
        if not isinstance(seed, int | np.integer) or isinstance(seed, bool):
            raise TypeError(f"seed must be an int, got {type(seed).__name__}")
        self.seed = int(seed)

    def run(
        self, out_dir: str | Path, *, progress: ProgressCallback | None = None
    ) -> ExperimentReport:
        """Measure the four parts, write the figures and the arm's video."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        stage(progress, "pose reproduction")
        rows = reproduction()
        base = rows[1]["dmp"]
        norm = norm_error(base, self.norm_steps)
        goal = new_goal(base)
        stage(progress, "periodic orientation")
        fixed = periodic(self.cycles)
        moving = moving_rest(fixed["dmp"], cycles=4 if self.quick else 8)
        stage(progress, "obstacle layouts")
        obst = obstacle_trials(self.n_layouts, self.seed)
        arm = None
        if self.arm:
            stage(progress, "the 7-DOF arm at 420 Hz")
            arm = arm_replay(video=out / "poses_arm.mp4" if self.video else None,
                             fps=15.0 if self.quick else 25.0)
        stage(progress, "figures")
        figures = [
            Artifact(plot_reproduction(rows, goal, out / "poses_reproduction.png"),
                     "Left: the 320 deg demonstration's quaternion (dots, given with w >= 0, so "
                     "it jumps to -q where the turn passes 180 deg) and the replay (lines, one "
                     "continuous branch). Right: the 270 deg movement replayed to its own goal "
                     "and to a goal pose 40 deg and 23 cm away, with the tool's axes."),
            Artifact(plot_periodic(fixed, moving, out / "poses_periodic.png"),
                     f"Left: cycle 1 and cycle {fixed['cycles']} of the learned wiping "
                     "orientation (they coincide). Right: the same stroke on a rest pose that "
                     "turns 90 deg about z and moves 20 cm in 2 s."),
            Artifact(plot_obstacles(obst["paths"], out / "poses_obstacles.png"),
                     "Three random layouts: the reach without a term runs through the sphere "
                     "(dashed); the steering-angle and potential-field terms go around it."),
        ]
        videos = []
        if arm is not None:
            figures.append(Artifact(
                plot_arm(arm, out / "poses_arm.png"),
                "The 7-DOF arm replaying a pose movement to a new goal pose (5 cm, 20 deg "
                "away) through IK with orientation at 420 Hz: path, fingertip pose error "
                "against the plan, and tick times against the 2.38 ms budget."))
            if arm["video"] is not None:
                videos.append(Artifact(Path(arm["video"]),
                                       "The arm replaying the pose movement to the new goal."))
        claims = self._claims(rows, norm, goal, fixed, moving, obst, arm)
        numbers = self._numbers(rows, norm, goal, fixed, moving, obst, arm)
        return ExperimentReport(
            name=self.name,
            title=self.title,
            paper_section="beyond the paper: orientation as a pose (Ude et al. 2014), "
                          "obstacle terms (Hoffmann et al. 2009, Park et al. 2008)",
            summary_html=self._summary(obst, arm),
            claims=claims,
            figures=figures,
            videos=videos,
            numbers=numbers,
            synthetic_data=(
                "All data are synthetic, made by this experiment: three pose demonstrations "
                "(a curved 0.4 m reach while the tool turns by 200, 270 or 320 deg about a "
                "drifting axis from a random orientation, quaternions given with w >= 0); a "
                "wiping stroke (figure 8 with +-25 deg tilt and +-40 deg twist, 3 periods); "
                f"{self.n_layouts} random start/goal/sphere layouts (seed {self.seed}); and, "
                "for the arm, the fingertip's pose along a joint-space minimum-jerk movement "
                "of the simulated arm."
            ),
        )

    def _claims(self, rows, norm, goal, fixed, moving, obst, arm) -> list[Claim]:
        repro = "; ".join(f"{r['turn_deg']:.0f} deg: {r['position_error_pct']:.2f} %, "
                          f"{r['orientation_error_deg']:.2f} deg" for r in rows)
        claims = [
            Claim("A demonstration turning beyond 180 deg, given with quaternion sign flips, is "
                  "learned as it turned",
                  "no paper claim (a measurement); the issue asks for turns over 180 deg through "
                  "the double-cover boundary",
                  f"largest error at the demonstration's samples (position % of extent, "
                  f"orientation): {repro}", None,
                  f"{N_BASIS} kernels per DOF, replay at {1000 * DT:.0f} ms; the demonstrations "
                  f"flip sign {', '.join(str(r['sign_flips_in_demo']) for r in rows)} times."),
            Claim("The orientation stays on the unit sphere",
                  f"issue's target: | |q| - 1 | <= {NORM_TARGET:.0e} over 10,000 steps",
                  f"{norm:.1e} over {self.norm_steps:,} online steps", norm <= NORM_TARGET),
            Claim("A new goal pose is reached at 1.2 times the duration",
                  f"issue's target: within {GOAL_DEG} deg and {GOAL_MM:.0f} mm",
                  f"{_mm_deg(goal['position_error_mm'], goal['orientation_error_deg'])} at "
                  f"{goal['read_at_s']:.1f} s (goal {goal['goal_turn_deg']:.0f} deg and "
                  f"{goal['goal_shift_mm']:.0f} mm from the demonstrated one, duration "
                  f"{goal['duration_s']:.0f} s)",
                  goal["position_error_mm"] <= GOAL_MM
                  and goal["orientation_error_deg"] <= GOAL_DEG),
            Claim("A periodic orientation repeats without drift",
                  f"issue's target: orbit drift <= {DRIFT_DEG} deg over 1,000 cycles",
                  f"{fixed['drift_deg']:.1e} deg between cycle 1 and cycle {fixed['cycles']} "
                  f"(reproduction of the stroke {fixed['reproduction_deg']:.3f} deg, "
                  f"{fixed['reproduction_mm']:.2f} mm)",
                  fixed["drift_deg"] <= DRIFT_DEG if fixed["cycles"] >= 1000 else None,
                  "" if fixed["cycles"] >= 1000 else
                  "quick run: fewer cycles than the target's 1,000, so not judged."),
            Claim("The periodic orientation is superposed on a moving rest pose",
                  "no paper claim (a measurement); the issue asks for it",
                  f"distance from the fixed-rest stroke carried by the rest pose "
                  f"{moving['carried_error_deg']:.1e} deg; drift relative to the rest between "
                  f"cycle 1 and cycle {moving['cycles']}: {moving['relative_drift_deg']:.1e} deg "
                  f"(the rest turns {moving['rest_turn_deg']:.0f} deg and moves "
                  f"{moving['rest_shift_mm']:.0f} mm in the first 2 s)", None,
                  "The oscillation is a rotation in the world frame applied to the rest "
                  "orientation (q = Exp(r) m(t)), so q m(t)* repeats exactly while the rest "
                  "pose moves."),
        ]
        for name in ("steering angle", "potential field"):
            s = obst["summary"][name]
            claims.append(Claim(
                f"Obstacle avoidance ({name}): the movement never enters the sphere and reaches "
                "the goal within 1 %",
                "issue's target: every layout (no paper claim)",
                f"{s['success_pct']:.1f} % of {obst['n_layouts']} layouts succeed; "
                f"{s['entered_pct']:.1f} % enter the sphere; median path overhead "
                f"{s['median_overhead_pct']:.1f} % (without a term "
                f"{obst['summary']['none']['entered_pct']:.0f} % enter)",
                s["success_pct"] == 100.0,
                "Neither term guarantees avoidance; a failure of the potential field that never "
                "entered a sphere is a replay not yet within 1 % of the goal after 2 s."))
        if arm is not None:
            claims.extend([
                Claim("A CartesianDMP drives the 7-DOF arm to a new goal pose through IK with "
                      "orientation",
                      "no paper claim (a measurement)",
                      "simulated fingertip vs plan: at most "
                      + _mm_deg(arm["max_position_error_mm"], arm["max_orientation_error_deg"])
                      + "; IK at most "
                      + _mm_deg(arm["ik_position_error_mm"], arm["ik_orientation_error_deg"])
                      + "; final vs new goal "
                      + _mm_deg(arm["final_position_error_mm"],
                                arm["final_orientation_error_deg"])
                      + " (the plan itself "
                      + _mm_deg(arm["plan_final_position_error_mm"],
                                arm["plan_final_orientation_error_deg"]) + ")",
                      None,
                      f"Goal {arm['goal_shift_mm']:.0f} mm and {arm['goal_turn_deg']:.0f} deg "
                      f"from the demonstrated one; computed-torque control at "
                      f"{arm['rate_hz']:.0f} Hz, read at 1.2 times the 1.5 s duration. The "
                      "residual at the end is the joint tracking error the movement left "
                      f"({arm['final_joint_error_rad']:.1e} rad, at most "
                      f"{arm['max_joint_error_rad']:.1e} rad), decaying slowly under the "
                      "controller's low-gain PD."),
                Claim("The tick (pose step, IK, Jacobian, inverse dynamics) fits the 420 Hz "
                      "budget",
                      f"issue's target: within {1000 * TICK_BUDGET:.2f} ms",
                      f"median {arm['median_tick_ms']:.2f} ms wall ({arm['median_tick_cpu_ms']:.2f}"
                      f" ms thread CPU), 95th percentile {arm['p95_tick_ms']:.2f} ms, "
                      f"{arm['over_budget_pct']:.1f} % of ticks over budget",
                      arm["median_tick_ms"] < 1000 * TICK_BUDGET,
                      "Wall-clock times depend on the machine and its load."),
            ])
        return claims

    def _numbers(self, rows, norm, goal, fixed, moving, obst, arm) -> dict:
        numbers = {
            "reproduction": [{k: r[k] for k in ("turn_deg", "position_error_pct",
                                                 "orientation_error_deg", "sign_flips_in_demo")}
                             for r in rows],
            "norm_error": {"steps": self.norm_steps, "max_abs": norm},
            "new_goal": {k: goal[k] for k in ("goal_turn_deg", "goal_shift_mm", "duration_s",
                                              "read_at_s", "position_error_mm",
                                              "orientation_error_deg", "norm_error")},
            "periodic": {k: fixed[k] for k in ("cycles", "drift_deg", "reproduction_deg",
                                               "reproduction_mm", "norm_error")},
            "moving_rest": {k: moving[k] for k in ("cycles", "carried_error_deg",
                                                   "relative_drift_deg", "rest_turn_deg",
                                                   "rest_shift_mm", "norm_error")},
            "obstacles": {"n_layouts": obst["n_layouts"], **obst["summary"]},
        }
        if arm is not None:
            numbers["arm"] = {k: arm[k] for k in (
                "rate_hz", "ticks", "max_position_error_mm", "max_orientation_error_deg",
                "ik_position_error_mm", "ik_orientation_error_deg",
                "plan_final_position_error_mm", "plan_final_orientation_error_deg",
                "max_joint_error_rad", "final_joint_error_rad", "final_position_error_mm",
                "final_orientation_error_deg", "goal_shift_mm", "goal_turn_deg",
                "median_tick_ms", "p95_tick_ms", "median_tick_cpu_ms", "over_budget_pct")}
        return numbers

    def _summary(self, obst, arm) -> str:
        text = (
            "<p>The paper's primitives are per degree of freedom; here a tool's pose is one "
            "primitive: a <code>CartesianDMP</code> learns the position and the goal-relative "
            "rotation vector <code>r = 2 log(q g*)</code> on one phase (Ude et al. 2014, in "
            "Koutras and Doulgeri's formulation), so a turn beyond 180 deg and quaternions given "
            "with either sign are learned as demonstrated. A <code>PeriodicCartesianDMP</code> "
            "learns a wiping stroke around its mean orientation and can ride on a moving rest "
            "pose. The obstacle terms are the steering angle of Hoffmann et al. (2009) and the "
            f"dynamic potential field of Park et al. (2008), on {obst['n_layouts']} random "
            "layouts of a straight minimum-jerk reach past a sphere (1 s movement read at "
            "2 s).</p>"
        )
        if arm is not None:
            text += (
                "<p>On the simulated 7-DOF arm, a pose movement (learned from the fingertip's "
                "pose along a joint-space movement) is replayed to a new goal pose: each "
                "420 Hz tick steps the pose, solves IK with orientation (warm-started), maps "
                "the pose's velocity through the site Jacobian, and the computed-torque "
                "controller tracks the result.</p>"
            )
        return text
