"""The figures of ``dmpkit demo``: the gallery of shapes, the close-up and each scenario.

Each function returns one matplotlib figure in the report's style
(:mod:`dmpkit.interface.figures`) for a section of :mod:`dmpkit.interface.demo`: every shape's
demonstrations and replays, one shape up close with its forcing term and phase, replays to new
goals, from new starts and at new durations, the recovery from a push, a goal that jumps (raw
and filtered), and the formulations replayed to a mirrored goal, the generalisation of the
movement primitives of Schaal (2006) [1]_.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
"""

from __future__ import annotations

import warnings

import numpy as np

from dmpkit.data.trajectory import Trajectory
from dmpkit.interface import figures as F
from dmpkit.interface.demo_shapes import (
    HORIZON,
    N_BASIS,
    ShapeResult,
    run_goal_jump,
    run_push,
)
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.primitives.formulations import FORMULATIONS


def _ring(centre: np.ndarray, radius: float, n: int) -> np.ndarray:
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False) + np.pi / n
    return centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


# ---------------------------------------------------------------------- figures


def fig_gallery(results: list[ShapeResult]):
    """Return the figure of every shape's demonstrations and replays."""
    n = len(results)
    cols = min(6, n)
    rows = int(np.ceil(n / cols))
    fig = F.new_figure(2.0 * cols, 2.0 * rows)
    for k, res in enumerate(results):
        ax = fig.add_subplot(rows, cols, k + 1)
        for demo in res.demos:
            ax.plot(demo.y[:, 0], demo.y[:, 1], color=F.DEMO, lw=2.4, alpha=0.6)
        for replay in res.replays:
            ax.plot(replay.y[:, 0], replay.y[:, 1], color=F.REPLAY, lw=0.9)
        ax.plot(0, 0, "*", color=F.ACCENT, ms=7, zorder=5)
        ax.set_title(f"{res.name}  {100 * np.median(res.errors):.2f} %", fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
        for side in ("left", "bottom"):
            ax.spines[side].set_visible(False)
    return fig


def fig_closeup(res: ShapeResult):
    """Return the close-up figure of one shape: path, positions, velocities, accelerations."""
    demo, model, replay = res.demos[0], res.models[0], res.replays[0]
    fig = F.new_figure(11, 6.2)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.1, 1.6])
    ax = fig.add_subplot(grid[:, 0])
    ax.plot(demo.y[:, 0], demo.y[:, 1], color=F.DEMO, lw=4, label="demonstration")
    ax.plot(replay.y[:, 0], replay.y[:, 1], color=F.REPLAY, lw=1.5, label="DMP replay")
    ax.plot(*demo.y[0], "o", color="#202124", ms=5)
    ax.plot(*demo.y[-1], "*", color=F.ACCENT, ms=11, label="goal")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{res.name}: path")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.legend(loc="best")
    ax_y = fig.add_subplot(grid[0, 1])
    ax_v = fig.add_subplot(grid[1, 1], sharex=ax_y)
    ax_f = fig.add_subplot(grid[2, 1], sharex=ax_y)
    for j, axis in enumerate("xy"):
        color = F.PALETTE[j]
        ax_y.plot(demo.t, demo.y[:, j], color=F.DEMO, lw=3.5)
        ax_y.plot(replay.t, replay.y[:, j], color=color, lw=1.3, label=axis)
        ax_v.plot(demo.t, demo.yd[:, j], color=F.DEMO, lw=3.5)
        ax_v.plot(replay.t, replay.yd[:, j], color=color, lw=1.3, label=axis)
    s, u = model.forcing_term(replay.t)
    for j, axis in enumerate("xy"):
        ax_f.plot(replay.t, u[:, j], color=F.PALETTE[j], lw=1.3, label=f"u_{axis}")
    ax_s = ax_f.twinx()
    ax_s.plot(replay.t, s, color=F.ACCENT, lw=1.6, ls="--", label="phase s")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_ylabel("phase s", color=F.ACCENT)
    ax_s.spines["right"].set_visible(True)
    ax_s.grid(False)
    ax_y.set_title("positions (grey: demonstration)")
    ax_y.set_ylabel("mm")
    ax_y.legend(loc="upper right", ncol=2)
    ax_v.set_title("velocities")
    ax_v.set_ylabel("mm/s")
    ax_f.set_title("forcing term and phase")
    ax_f.set_ylabel("forcing [mm/s²]")
    ax_f.set_xlabel("time [s]")
    ax_f.legend(loc="upper right", ncol=2)
    return fig


def _path_panel(ax, res: ShapeResult, title: str):
    demo = res.demos[0]
    ax.plot(demo.y[:, 0], demo.y[:, 1], color=F.DEMO, lw=4, alpha=0.7)
    ax.set_title(title)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xticks([])
    ax.set_yticks([])


def _ring_replays(results: list[ShapeResult], moved: str):
    """Replays from six points on a ring around the demonstrated start or goal (``moved``).

    The ring's radius is 30 % (goals) or 25 % (starts) of the demonstration's extent; each point
    and its replay share a colour, and the fixed end is drawn in black (start) or orange (goal).
    """
    fig = F.new_figure(3.6 * len(results), 3.6)
    for k, res in enumerate(results):
        ax = fig.add_subplot(1, len(results), k + 1)
        _path_panel(ax, res, res.name)
        model, demo = res.models[0], res.demos[0]
        if moved == "goal":
            centre, radius, marker, size = model.goal_, 0.3, "*", 9
        else:
            centre, radius, marker, size = model.start_, 0.25, "o", 5
        for i, point in enumerate(_ring(centre, radius * demo.extent, 6)):
            color = F.PALETTE[i % len(F.PALETTE)]
            r = model.rollout(
                **{moved: point}, dt=model.duration_ / 400, t_end=HORIZON * model.duration_
            )
            ax.plot(r.y[:, 0], r.y[:, 1], color=color, lw=1.3)
            ax.plot(*point, marker, color=color, ms=size)
        if moved == "goal":
            ax.plot(*model.start_, "o", color="#202124", ms=5)
        else:
            ax.plot(*model.goal_, "*", color=F.ACCENT, ms=11)
    return fig


def fig_new_goals(results: list[ShapeResult]):
    """Return the figure of replays to new goals."""
    return _ring_replays(results, "goal")


def fig_new_starts(results: list[ShapeResult]):
    """Return the figure of replays from new starts."""
    return _ring_replays(results, "start")


def fig_durations(res: ShapeResult):
    """Return the figure of replays at half, the same and twice the duration."""
    model = res.models[0]
    scales = (0.5, 1.0, 2.0)
    fig = F.new_figure(11, 3.6)
    grid = fig.add_gridspec(1, 2, width_ratios=[1, 2])
    ax_p = fig.add_subplot(grid[0, 0])
    _path_panel(ax_p, res, f"{res.name}: the path stays")
    ax_v = fig.add_subplot(grid[0, 1])
    for i, scale in enumerate(scales):
        duration = scale * model.duration_
        r = model.rollout(duration=duration, dt=duration / 500)
        label = f"{duration:.2f} s ({scale:g}×)"
        ax_p.plot(r.y[:, 0], r.y[:, 1], color=F.PALETTE[i], lw=1.2, ls=("-", "--", ":")[i])
        ax_v.plot(r.t, np.linalg.norm(r.yd, axis=1), color=F.PALETTE[i], lw=1.5, label=label)
    ax_v.set_title("speed |ẏ|: the timing scales")
    ax_v.set_xlabel("time [s]")
    ax_v.set_ylabel("mm/s")
    ax_v.legend(title="duration")
    return fig


def fig_push(res: ShapeResult):
    """Return the figure of a push in the middle of the movement."""
    model, demo = res.models[0], res.demos[0]
    pushed, p_from, p_to, dt = run_push(model, demo)
    nominal = model.rollout(dt=dt, t_end=HORIZON * model.duration_)
    fig = F.new_figure(11, 4.0)
    grid = fig.add_gridspec(1, 2, width_ratios=[1, 1.6])
    ax = fig.add_subplot(grid[0, 0])
    ax.plot(nominal.y[:, 0], nominal.y[:, 1], color=F.DEMO, lw=4, alpha=0.7, label="undisturbed")
    ax.plot(pushed[:, 0], pushed[:, 1], color=F.REPLAY, lw=1.4, label="pushed")
    ax.annotate("", xy=p_to, xytext=p_from, arrowprops=dict(arrowstyle="-|>", color=F.BAD, lw=2))
    ax.plot(*model.goal_, "*", color=F.ACCENT, ms=11)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{res.name}: push at t = {model.duration_ / 2:.2f} s")
    ax.legend(loc="best")
    ax_d = fig.add_subplot(grid[0, 1])
    t_push = np.r_[np.arange(251) * dt, np.arange(250, round(500 * HORIZON) + 1) * dt]
    for curve, label, color in (
        (nominal.y, "undisturbed", F.DEMO),
        (pushed, "pushed", F.REPLAY),
    ):
        times = nominal.t if curve is nominal.y else t_push
        ax_d.plot(
            times, np.linalg.norm(curve - model.goal_, axis=1), color=color, lw=2, label=label
        )
    ax_d.axvline(model.duration_ / 2, color=F.BAD, lw=1, ls="--")
    ax_d.set_title("distance to the goal")
    ax_d.set_xlabel("time [s]")
    ax_d.set_ylabel("mm")
    ax_d.legend()
    return fig


def fig_goal_jump(res: ShapeResult):
    """Return the figure of a goal that jumps during the movement."""
    model, demo = res.models[0], res.demos[0]
    new_goal = model.goal_ + 0.35 * demo.extent * np.array([1.0, -0.6])
    fig = F.new_figure(11, 4.0)
    grid = fig.add_gridspec(1, 2, width_ratios=[1, 1.6])
    ax = fig.add_subplot(grid[0, 0])
    ax_a = fig.add_subplot(grid[0, 1])
    nominal = model.rollout(dt=model.duration_ / 500, t_end=HORIZON * model.duration_)
    ax.plot(nominal.y[:, 0], nominal.y[:, 1], color=F.DEMO, lw=4, alpha=0.7, label="no jump")
    _, _, ydd_nominal = run_goal_jump(model, None, False)
    for goal_filter, color, label in ((False, F.BAD, "raw goal"), (True, F.REPLAY, "filtered")):
        t, y, ydd = run_goal_jump(model, new_goal, goal_filter)
        ax.plot(y[:, 0], y[:, 1], color=color, lw=1.4, label=f"jump, {label}")
        change = np.linalg.norm(ydd - ydd_nominal, axis=1)
        ax_a.plot(t, change, color=color, lw=1.6, label=label)
    ax.plot(*model.goal_, "*", color=F.DEMO, ms=11)
    ax.plot(*new_goal, "*", color=F.ACCENT, ms=13)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{res.name}: goal moves at t = {0.4 * model.duration_:.2f} s")
    ax.legend(loc="best")
    ax_a.axvline(0.4 * model.duration_, color=F.ACCENT, lw=1, ls="--")
    ax_a.set_title("change of the planned acceleration |ÿ − ÿ_no jump|")
    ax_a.set_xlabel("time [s]")
    ax_a.set_ylabel("mm/s²")
    ax_a.legend()
    return fig


def fig_formulations(res: ShapeResult):
    """Return the figure of the four formulations replayed to a goal mirrored through the start."""
    demo = Trajectory(res.demos[0].t, res.demos[0].y)
    start, goal = demo.y[0], demo.y[-1]
    # Mirror the goal through the start along x: (g - y0) changes sign in x.
    mirrored = np.array([2 * start[0] - goal[0], goal[1]])
    fig = F.new_figure(11, 3.6)
    for k, name in enumerate(FORMULATIONS):
        ax = fig.add_subplot(1, len(FORMULATIONS), k + 1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = DiscreteDMP(N_BASIS, name).fit(demo)
        same = model.rollout(dt=model.duration_ / 400)
        moved = model.rollout(goal=mirrored, dt=model.duration_ / 400)
        ax.plot(demo.y[:, 0], demo.y[:, 1], color=F.DEMO, lw=4, alpha=0.7)
        ax.plot(same.y[:, 0], same.y[:, 1], color=F.REPLAY, lw=1.2)
        ax.plot(moved.y[:, 0], moved.y[:, 1], color=F.ACCENT, lw=1.4)
        ax.plot(*mirrored, "*", color=F.ACCENT, ms=11)
        ax.plot(*start, "o", color="#202124", ms=5)
        ax.set_title(name)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xticks([])
        ax.set_yticks([])
    return fig
