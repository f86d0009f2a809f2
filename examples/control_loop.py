"""Step a DMP inside a control loop, with a coupling term that steers it around an obstacle.

``dmp.start()`` returns a runner; each ``runner.step(dt, coupling=...)`` advances the movement by
``dt`` and returns the desired position, velocity and acceleration for the controller. The
coupling term is added to the transformation system (``tau dz/dt = ... + C``), here a repulsive
push away from a circular obstacle. A simulated robot (a point mass under PD control) follows the
plan, and its measured position feeds back through phase stopping.
"""

import numpy as np

from dmpkit import DiscreteDMP

t = np.linspace(0.0, 1.0, 501)
reach = 10 * t**3 - 15 * t**4 + 6 * t**5
dmp = DiscreteDMP().fit(t, np.c_[reach, 0.0 * reach])  # a straight stroke from (0,0) to (1,0)

obstacle, radius = np.array([0.5, 0.02]), 0.1


def repulsion(y: np.ndarray, gain: float = 3000.0) -> np.ndarray:
    """Return a push away from the obstacle that grows sharply near its surface."""
    away = y - obstacle
    distance = np.linalg.norm(away)
    return gain * np.exp(-10.0 * (distance - radius) / radius) * away / distance


for use_coupling in (False, True):
    runner = dmp.start()
    robot_y, robot_v = runner.y.copy(), runner.yd.copy()
    closest = np.inf
    dt = 0.002
    for _ in range(int(3.0 / dt)):
        coupling = repulsion(runner.y) if use_coupling else None
        y_des, yd_des, ydd_des = runner.step(
            dt, coupling=coupling, measured=robot_y, alpha_phase_stop=100.0
        )
        # The robot: computed-torque style tracking of the plan.
        accel = ydd_des + 400.0 * (y_des - robot_y) + 40.0 * (yd_des - robot_v)
        robot_v = robot_v + dt * accel
        robot_y = robot_y + dt * robot_v
        closest = min(closest, np.linalg.norm(robot_y - obstacle) - radius)
    label = "with coupling   " if use_coupling else "without coupling"
    print(
        f"{label}: closest approach to the obstacle {closest:+.3f}, "
        f"final position {robot_y.round(3)}"
    )
