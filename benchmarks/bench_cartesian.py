"""Cartesian pose DMPs and obstacle avoidance (issue 16), beside movement_primitives 0.9.1.

Measures, in one run, on synthetic data made here (stated as such):

1. pose reproduction on three synthetic pose demonstrations that turn by 200-320 deg in total
   (through the double-cover boundary; the demonstrations' quaternions are given with w >= 0, so
   their sign flips on the way): position error as % of the largest extent and orientation error in
   degrees at the demonstration's samples, for dmpkit's ``CartesianDMP`` and movement_primitives'
   ``CartesianDMP`` (Ude et al. 2014, its default step functions), 50 kernels per DOF, with the
   online step time of each (minimum CPU time per step over repeated batches of 200 steps);
2. the quaternion norm error over 10,000 online steps;
3. a new goal pose (rotated 40 deg, moved 23 cm) at 1.2 x and 2 x the duration, for the default
   ``minjerk``, the ``hoffmann2009`` and the amplitude-scaled ``ijspeert2013`` formulation,
   without (the default) and with similarity scaling;
4. a periodic orientation (synthetic wiping stroke) replayed for 1,000 cycles: drift of the
   orientation orbit between the first and the last cycle;
5. obstacle avoidance on random start/goal/sphere layouts with a free path (default 1,000): share
   of replays that never enter the sphere and end within 1 % of the start-goal distance of the goal,
   path-length overhead over the replay without obstacle, for dmpkit's steering-angle and
   potential-field terms and movement_primitives' steering-angle term (its
   ``CouplingTermObstacleAvoidance3D``, point obstacles only: given the sphere's centre).

Runs in the environment it is started in (no thread variables, no pinning). Run:
``.venv/bin/python benchmarks/bench_cartesian.py`` (``--quick`` for 100 layouts and fewer repeats).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from _machine import cpu_description

from dmpkit.experiments.poses_data import minimum_jerk, pose_demo, wiping_demo
from dmpkit.experiments.poses_data import obstacle_layouts as layouts
from dmpkit.numerics import quaternion as Q
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP
from dmpkit.primitives.obstacles import Obstacle, PotentialField, SteeringAngle
from dmpkit.primitives.obstacles import rollout as rollout_with_terms
from dmpkit.primitives.superposition import point_to_point_dmp

DT = 0.002
N_BASIS = 50


def min_time(fn, repeats: int) -> float:
    """Minimum process CPU time of ``fn`` over ``repeats`` calls (as the other benchmarks)."""
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return float(np.min(times))


# ---------------------------------------------------------------------- 1-3 discrete poses


def reproduction(repeats: int):
    from movement_primitives.dmp import CartesianDMP as MPCartesianDMP

    rows = []
    for turn in (200.0, 270.0, 320.0):
        t, p, q = pose_demo(turn)
        extent = float(np.max(np.ptp(p, axis=0)))
        dmp = CartesianDMP(N_BASIS).fit(t, p, q)
        out = dmp.rollout(dt=DT)
        idx = np.round(t / DT).astype(int)
        ours = (100 * np.max(np.linalg.norm(out.positions[idx] - p, axis=1)) / extent,
                np.degrees(np.max(Q.angle_between(out.quaternions[idx], q))))
        mp = MPCartesianDMP(execution_time=t[-1], dt=DT, n_weights_per_dim=N_BASIS)
        mp.imitate(t, np.hstack([p, q]))
        mp.configure(start_y=np.r_[p[0], q[0]], goal_y=np.r_[p[-1], q[-1]])
        _, y_mp = mp.open_loop()
        n = min(len(y_mp), idx[-1] + 1)
        keep = idx < n
        theirs = (100 * np.max(np.linalg.norm(y_mp[idx[keep], :3] - p[keep], axis=1)) / extent,
                  np.degrees(np.max(Q.angle_between(y_mp[idx[keep], 3:], q[keep]))))
        runner = dmp.start()

        def ours_steps(runner=runner):
            for _ in range(200):
                runner.step(DT)

        mp.configure(start_y=np.r_[p[0], q[0]], goal_y=np.r_[p[-1], q[-1]])
        mp.reset()
        state = [np.r_[p[0], q[0]], np.zeros(6)]

        def mp_steps(mp=mp, state=state):
            for _ in range(200):
                state[0], state[1] = mp.step(state[0], state[1])

        step_ours = min_time(ours_steps, repeats) / 200 * 1e6
        step_mp = min_time(mp_steps, repeats) / 200 * 1e6
        rows.append((turn, *ours, *theirs, step_ours, step_mp))
    return rows


def norm_error(n_steps: int = 10_000) -> float:
    t, p, q = pose_demo(270.0)
    runner = CartesianDMP(N_BASIS).fit(t, p, q).start(duration=2.0)
    worst = 0.0
    for _ in range(n_steps):
        state = runner.step(0.001)
        worst = max(worst, abs(float(np.linalg.norm(state.orientation)) - 1.0))
    return worst


def new_goal():
    t, p, q = pose_demo(270.0)
    goal_q = Q.product(Q.exp(np.array([0.5, 0.3, -0.4])), q[-1])
    goal_p = p[-1] + np.array([0.1, -0.2, 0.05])
    out = {}
    for form, scaling in (("minjerk", "none"), ("minjerk", "similarity"),
                          ("hoffmann2009", "none"), ("hoffmann2009", "similarity"),
                          ("ijspeert2013", "none")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dmp = CartesianDMP(N_BASIS, form, scaling=scaling).fit(t, p, q)
        for factor in (1.2, 2.0):
            replay = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, duration=2.0,
                                 t_end=2.0 * factor, dt=DT)
            out[f"{form}, scaling={scaling}", factor] = (
                1000 * float(np.linalg.norm(replay.positions[-1] - goal_p)),
                float(np.degrees(Q.angle_between(replay.quaternions[-1], goal_q))),
            )
    return out


def periodic_drift(cycles: int = 1000):
    t, p, q = wiping_demo()
    dmp = PeriodicCartesianDMP().fit(t, p, q, period=1.0)
    dt = 0.005
    per = round(1.0 / dt)
    out = dmp.rollout(t_end=float(cycles), dt=dt)
    drift = np.degrees(np.max(Q.angle_between(out.quaternions[:per],
                                              out.quaternions[-per - 1:-1])))
    idx = np.arange(200) * round(1.0 / 200 / dt)
    repro = np.degrees(np.max(Q.angle_between(out.quaternions[idx], q[:200])))
    norm = float(np.max(np.abs(np.linalg.norm(out.quaternions, axis=1) - 1.0)))
    return float(drift), float(repro), norm


# ---------------------------------------------------------------------- 5 obstacles


def straight_dmp():
    """A 3-DOF minimum-jerk reach whose forcing scales with ``g - y0`` (``ijspeert2013``), so any
    start and goal give a straight minimum-jerk-like path."""
    return point_to_point_dmp(3, 30)


def path_length(y):
    return float(np.sum(np.linalg.norm(np.diff(y, axis=0), axis=1)))


def obstacle_trial(dmp, start, goal, centre, radius, term, t_end=2.0):
    replay = rollout_with_terms(dmp, [] if term is None else [term], start=start, goal=goal,
                                duration=1.0, dt=DT, t_end=t_end)
    inside = bool(np.any(np.linalg.norm(replay.y - centre, axis=1) < radius))
    reached = np.linalg.norm(replay.y[-1] - goal) <= 0.01 * np.linalg.norm(goal - start)
    return (not inside) and bool(reached), inside, path_length(replay.y)


def mp_trial(start, goal, centre, radius, t_end=2.0, avoid=True):
    from movement_primitives.dmp import DMP, CouplingTermObstacleAvoidance3D

    t = np.linspace(0.0, 1.0, 201)
    m = minimum_jerk(t)
    dmp = DMP(n_dims=3, execution_time=1.0, dt=DT, n_weights_per_dim=30)
    dmp.imitate(t, start + np.outer(m, goal - start))
    dmp.configure(start_y=start, goal_y=goal)
    term = CouplingTermObstacleAvoidance3D(centre) if avoid else None
    _, y = dmp.open_loop(run_t=t_end, coupling_term=term)
    inside = bool(np.any(np.linalg.norm(y - centre, axis=1) < radius))
    reached = np.linalg.norm(y[-1] - goal) <= 0.01 * np.linalg.norm(goal - start)
    return (not inside) and bool(reached), inside, path_length(y)


def obstacles(n_layouts: int):
    dmp = straight_dmp()
    results = {name: [] for name in ("none", "steering", "potential", "mp none", "mp steering")}
    for start, goal, centre, radius in layouts(n_layouts):
        sphere = Obstacle(centre, radius)
        base = obstacle_trial(dmp, start, goal, centre, radius, None)
        results["none"].append(base)
        for name, term in (("steering", SteeringAngle(sphere)),
                           ("potential", PotentialField(sphere))):
            ok, inside, length = obstacle_trial(dmp, start, goal, centre, radius, term)
            results[name].append((ok, inside, length / base[2] - 1.0))
        mp_base = mp_trial(start, goal, centre, radius, avoid=False)
        results["mp none"].append(mp_base)
        ok, inside, length = mp_trial(start, goal, centre, radius)
        results["mp steering"].append((ok, inside, length / mp_base[2] - 1.0))
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--layouts", type=int, default=None)
    args = parser.parse_args()
    repeats = 5 if args.quick else 21
    n_layouts = args.layouts or (100 if args.quick else 1000)
    print(cpu_description())
    print("\n1. pose reproduction (synthetic demos, 50 kernels/DOF, dt 2 ms)")
    print("turn deg | dmpkit pos % / ori deg | movement_primitives pos % / ori deg | "
          "step us dmpkit / mp")
    for row in reproduction(repeats):
        print(f"{row[0]:6.0f}   | {row[1]:.3f} / {row[2]:.3f} | {row[3]:.3f} / {row[4]:.3f} | "
              f"{row[5]:.1f} / {row[6]:.1f}")
    print(f"\n2. quaternion norm error over 10,000 steps: {norm_error():.2e}")
    print("\n3. new goal pose (40 deg, 23 cm away), error at k x the duration (mm, deg)")
    for (form, factor), (mm, deg) in new_goal().items():
        print(f"{form:36s} {factor:.1f}x: {mm:.3f} mm, {deg:.4f} deg")
    drift, repro, norm = periodic_drift()
    print(f"\n4. periodic orientation (synthetic wiping): drift over 1,000 cycles {drift:.2e} deg,"
          f" reproduction {repro:.3f} deg, norm error {norm:.1e}")
    print(f"\n5. obstacle avoidance, {n_layouts} random layouts (sphere radius 3-10 cm)")
    results = obstacles(n_layouts)
    print("term         | success % | enters sphere % | median path overhead %")
    for name, rows in results.items():
        arr = np.array(rows, float)
        overhead = "" if name.endswith("none") else f"{100 * np.median(arr[:, 2]):.1f}"
        print(f"{name:12s} | {100 * arr[:, 0].mean():8.1f}  | {100 * arr[:, 1].mean():10.1f}"
              f"      | {overhead}")


if __name__ == "__main__":
    main()
