"""Figures of the poses experiment: reproduction, periodic wiping, obstacles, the arm.

Each function draws one figure of :mod:`dmpkit.experiments.poses` in the house style
(:func:`dmpkit.experiments.figure_style.new_figure`) into a PNG file and returns its path: pose
reproduction through the double cover and the replay to a new goal pose (the orientation of Ude
et al. (2014) [1]_, :func:`plot_reproduction`), the periodic orientation over many cycles and
around a moving rest pose (:func:`plot_periodic`), obstacle avoidance (:func:`plot_obstacles`) and
the pose on the arm (:func:`plot_arm`).

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dmpkit.experiments.figure_style import ACCENT, BAD, DEMO, GOOD, PALETTE, REPLAY, new_figure
from dmpkit.experiments.poses_arm import TICK_BUDGET
from dmpkit.numerics import quaternion as Q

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
