"""Speed of the robot layer on the 30-DOF drumming humanoid (issue 6).

Measures, for a DiscreteDMP driving every joint:

* the controller's own work per 420 Hz tick (DMP step, inverse dynamics, PD and clamps) against
  the 2.38 ms budget (target: at most 10 %);
* the whole simulated loop's real-time factor on one core (target: at least 3x), next to the
  physics alone (``mj_step`` with zero torques) as the peer figure.

Run: ``MUJOCO_GL=egl .venv/bin/python benchmarks/bench_robot.py`` (``--quick`` for a short run).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import mujoco
import numpy as np
from _machine import cpu_description

from dmpkit import DiscreteDMP
from dmpkit.robot import ComputedTorqueController, ExecutionLoop, humanoid_drummer_model

BUDGET = 1.0 / 420.0


def _demo(model, n_dof, duration=1.0, n=201):
    """A minimum-jerk movement of every joint by 0.2 rad from the drumming posture."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    return t, model.key_qpos[0][:n_dof] + 0.2 * shape[:, None] * np.ones(n_dof)


def _median_us(fn, repeats):
    times = np.empty(repeats)
    for k in range(repeats):
        t0 = time.perf_counter()
        fn()
        times[k] = time.perf_counter() - t0
    return float(np.median(times) * 1e6)


def main(quick: bool = False) -> dict[str, float]:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    repeats = 300 if quick else 2000
    sim_seconds = 2.0 if quick else 10.0
    model = humanoid_drummer_model()
    ctrl = ComputedTorqueController(model)
    n = ctrl.joints.size
    t, y = _demo(model, n)
    dmp = DiscreteDMP(n_basis=30).fit(t, y)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)

    # Per-tick pieces, each timed on its own (median over ticks).
    runner = dmp.start(duration=1e6)  # a very slow movement never finishes during the timing
    runner.step(BUDGET)  # warm the step-matrix cache
    q_des, qd_des, qdd_des = runner.y, runner.yd, runner.ydd
    dmp_us = _median_us(lambda: runner.step(BUDGET), repeats)
    singles = [DiscreteDMP(n_basis=30).fit(t, y[:, [j]]).start(duration=1e6) for j in range(n)]
    for r in singles:
        r.step(BUDGET)
    singles_us = _median_us(lambda: [r.step(BUDGET) for r in singles], max(repeats // 20, 20))
    inv_us = _median_us(lambda: ctrl.feedforward_torque(q_des, qd_des, qdd_des, data), repeats)
    pd = ComputedTorqueController(model, feedforward=False)
    pd_us = _median_us(lambda: pd.torque(data, q_des, qd_des, qdd_des), repeats)
    tick_us = _median_us(lambda: ctrl.apply(data, *runner.step(BUDGET)), repeats)

    # The whole loop: DMP on all 30 joints, controller at 420 Hz, physics at 1 kHz.
    loop = ExecutionLoop(model, ComputedTorqueController(model))
    long_dmp = DiscreteDMP(n_basis=30).fit(*_demo(model, n, duration=sim_seconds))
    loop.bind(long_dmp.start(), loop.joint_names)
    log = loop.run(sim_seconds)
    loop_tick_us = float(np.median(log.controller_time) * 1e6)

    physics = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, physics, 0)
    steps = round(sim_seconds / model.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, physics)
    physics_rtf = sim_seconds / (time.perf_counter() - t0)

    figures = {
        "dmp_step_30dof_us": dmp_us,
        "dmp_step_30x1dof_us": singles_us,
        "inverse_dynamics_us": inv_us,
        "pd_clip_us": pd_us,
        "tick_total_us": tick_us,
        "tick_in_loop_median_us": loop_tick_us,
        "tick_budget_fraction": tick_us * 1e-6 / BUDGET,
        "loop_real_time_factor": log.real_time_factor,
        "loop_cpu_real_time_factor": log.cpu_real_time_factor,
        "physics_only_real_time_factor": physics_rtf,
    }
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"# robot benchmark: {cpu_description()}, one core pinned, load average {load:.1f}; "
        f"mujoco {mujoco.__version__}, numpy {np.__version__}, "
        f"Python {platform.python_version()}"
    )
    print(
        f"# humanoid: nv={model.nv}, physics step {model.opt.timestep * 1e3:g} ms "
        f"({mujoco.mjtIntegrator(model.opt.integrator).name}), "
        f"controller 420 Hz (budget {BUDGET * 1e3:.3f} ms), "
        f"simulated {sim_seconds:g} s"
    )
    print("| quantity | value |")
    print("|---|---|")
    print(f"| DiscreteDMP step, one 30-DOF runner | {dmp_us:.0f} us |")
    print(f"| DiscreteDMP step, 30 one-DOF runners | {singles_us:.0f} us |")
    print(f"| inverse dynamics (mj_inverse on scratch data) | {inv_us:.1f} us |")
    print(f"| PD + clamps + NaN guard | {pd_us:.1f} us |")
    print(
        f"| whole tick (30-DOF DMP step + feedforward + PD) | {tick_us:.0f} us "
        f"= {100 * tick_us * 1e-6 / BUDGET:.1f} % of 2.38 ms (target <= 10 %) |"
    )
    print(f"| tick inside the running loop (median) | {loop_tick_us:.0f} us |")
    print(
        f"| whole loop real-time factor, wall clock | {log.real_time_factor:.2f}x (target >= 3x) |"
    )
    print(f"| whole loop real-time factor, process CPU time | {log.cpu_real_time_factor:.2f}x |")
    print(f"| physics alone (mj_step, zero torque) | {physics_rtf:.1f}x real time |")
    return figures


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="short run (smoke test)")
    main(parser.parse_args().quick)
