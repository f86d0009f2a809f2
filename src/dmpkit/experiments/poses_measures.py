"""The open-loop measurements of the poses experiment: reproduction, periodic drift, obstacles.

Parts 1 to 3 of :mod:`dmpkit.experiments.poses`, each a function that learns from the synthetic
data of :mod:`dmpkit.experiments.poses_data` and returns its measured figures: the reproduction
of pose demonstrations that turn through the double cover, the norm of the quaternion over many
online steps and a replay to a new goal pose
(:class:`~dmpkit.primitives.cartesian_discrete.CartesianDMP`, the orientation of Ude et al. (2014)
[1]_ in the formulation of Koutras and Doulgeri (2020) [2]_);
the drift of a periodic orientation over many cycles and the same oscillation around a moving rest
pose (:class:`~dmpkit.primitives.cartesian_periodic.PeriodicCartesianDMP`, Abu-Dakka et al. (2021)
[3]_); and obstacle avoidance with the steering angle of Hoffmann et al. (2009) [4]_ against the
potential field of Park et al. (2008) [5]_.

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [2] Koutras, L., Doulgeri, Z. (2020). A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space. Conference on Robot Learning, PMLR 100.
.. [3] Abu-Dakka, F. J., Saveriano, M., Peternel, L. (2021). Periodic DMP formulation for
   quaternion trajectories. IEEE International Conference on Advanced Robotics.
.. [4] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
.. [5] Park, D.-H., Hoffmann, H., Pastor, P., Schaal, S. (2008). Movement reproduction and
   obstacle avoidance with dynamic movement primitives and potential fields. IEEE-RAS
   International Conference on Humanoid Robots, 91-98.
"""

from __future__ import annotations

import numpy as np

from dmpkit.experiments.poses_data import minimum_jerk, obstacle_layouts, pose_demo, wiping_demo
from dmpkit.numerics import quaternion as Q
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP
from dmpkit.primitives.obstacles import Obstacle, PotentialField, SteeringAngle
from dmpkit.primitives.obstacles import rollout as obstacle_rollout
from dmpkit.primitives.superposition import point_to_point_dmp

#: Replay step (s) of the open-loop parts.
DT = 0.002
#: Kernels per DOF of the discrete pose DMPs.
N_BASIS = 50
#: Total turns (deg) of the three pose demonstrations.
TURNS = (200.0, 270.0, 320.0)


def angle_deg(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Return the rotation angle (deg) between the unit quaternions ``p`` and ``q`` (row-wise)."""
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
            "orientation_error_deg": float(np.max(angle_deg(out.quaternions[idx], q))),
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
        "goal_turn_deg": float(angle_deg(goal_q, dmp.goal_orientation_)),
        "goal_shift_mm": 1000 * float(np.linalg.norm(goal_p - dmp.goal_position_)),
        "duration_s": duration,
        "read_at_s": factor * duration,
        "position_error_mm": 1000 * float(np.linalg.norm(replay.positions[-1] - goal_p)),
        "orientation_error_deg": float(angle_deg(replay.quaternions[-1], goal_q)),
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
    drift = angle_deg(out.quaternions[:per], out.quaternions[-per - 1:-1])
    sel = np.arange(0, 200, 2)
    idx = np.round(t[sel] / dt).astype(int)
    return {
        "dmp": dmp,
        "cycles": cycles,
        "drift_deg": float(np.max(drift)),
        "reproduction_deg": float(np.max(angle_deg(out.quaternions[idx], q[sel]))),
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
        carried_err = max(carried_err, float(angle_deg(s.orientation, carried)))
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
        relative_drift_deg=float(np.max(angle_deg(rel[:per], rel[-per - 1:-1]))),
        rest_turn_deg=float(angle_deg(out["rest_q"][-1], out["rest_q"][0])),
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
