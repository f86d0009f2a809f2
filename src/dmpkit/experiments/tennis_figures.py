"""Figures and the video of the tennis experiment (matplotlib without pyplot, MuJoCo rendering)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dmpkit.experiments.figure_style import ACCENT, DEMO, PALETTE, REPLAY, new_figure
from dmpkit.experiments.tennis_teacher import KEY_TIMES, SWING_JOINTS
from dmpkit.robot.render import framing_camera, render_qpos, save_video

#: Camera of the frames and the video: in front of the robot, to its right, a little above.
CAMERA = {"azimuth": 145.0, "elevation": -12.0}


def _swing_window(aim, log):
    plan = aim.plan
    keep = (log.t >= plan.t_start) & (log.t <= plan.t_start + plan.duration)
    return keep, (log.t[keep] - plan.t_start) / plan.duration


def _far_key(logs: dict, nominal: tuple) -> tuple:
    same = [k for k in logs if k[0] != "baseline" and k[2] == nominal[2] and k != nominal]
    if not same:
        return nominal
    return max(same, key=lambda k: np.hypot(k[0], k[1]) + 0.01 * (k[1] < 0))


def plot_joint_angles(scene, logs: dict, nominal: tuple, path: Path) -> Path:
    """Teacher vs robot joint angles on normalised time (the joint-angle panels of figure 3)."""
    demo = scene.demo
    u_demo = (demo.t - demo.t[0]) / demo.duration
    far = _far_key(logs, nominal)
    fig = new_figure(12, 5)
    axes = fig.subplots(2, 5, sharex=True)
    u_contact = scene.swing.demo_contact / scene.swing.demo_duration
    for j, ax in enumerate(axes.ravel()):
        ax.plot(u_demo, demo.q[:, j], color=DEMO, lw=2.5, label="teacher (synthetic)")
        for key, colour in ((nominal, REPLAY), (far, ACCENT)):
            aim, log = logs[key]
            keep, u = _swing_window(aim, log)
            label = (
                f"robot, ball {100 * key[0]:+.0f} cm sideways, {100 * key[1]:+.0f} cm up, "
                f"{key[2]:g} m/s"
            )
            ax.plot(u, log.q[keep, scene.swing_index[j]], color=colour, lw=1.2, label=label)
        ax.axvline(u_contact, color="#5f6368", lw=0.8, ls=":")
        ax.set_title(SWING_JOINTS[j].replace("right_", "r. "))
        if j % 5 == 0:
            ax.set_ylabel("angle (rad)")
        if j >= 5:
            ax.set_xlabel("normalised time")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3)
    fig.suptitle("Forehand: teacher and robot joint angles (dotted: contact)")
    fig.savefig(path, dpi=100, facecolor="white")
    return Path(path)


def plot_racket_paths(scene, logs: dict, path: Path) -> Path:
    """Plot the racket-centre paths of the teacher and of every re-aimed swing (top, front)."""
    demo = scene.demo
    fig = new_figure(11, 4.5)
    top, front = fig.subplots(1, 2)
    speeds = sorted({k[2] for k in logs if k[0] != "baseline"})
    for key, (aim, log) in ((k, v) for k, v in logs.items() if k[0] != "baseline"):
        keep, _ = _swing_window(aim, log)
        rc = log.sites["racket_center"][keep]
        colour = PALETTE[speeds.index(key[2]) % len(PALETTE)]
        top.plot(rc[:, 0], rc[:, 1], color=colour, lw=0.7, alpha=0.6)
        front.plot(rc[:, 1], rc[:, 2], color=colour, lw=0.7, alpha=0.6)
        b = aim.ball_at_contact
        top.plot(b[0], b[1], "x", color="k", ms=4)
        front.plot(b[1], b[2], "x", color="k", ms=4)
    for ax, (a, b) in ((top, (0, 1)), (front, (1, 2))):
        ax.plot(demo.racket[:, a], demo.racket[:, b], color=DEMO, lw=3, label="teacher")
        ax.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x forward (m)")
    top.set_ylabel("y left (m)")
    top.set_title("from above")
    front.set_xlabel("y left (m)")
    front.set_ylabel("z up (m)")
    front.set_title("from the front (robot's view)")
    top.legend(loc="best")
    fig.suptitle("Racket-centre paths: teacher (grey) and re-aimed swings (one colour per speed)")
    fig.savefig(path, dpi=100, facecolor="white")
    return Path(path)


def render_frames(scene, logs: dict, nominal: tuple, path: Path, size: int = 240) -> Path:
    """Frames of the teacher (top) and of the robot's swing (bottom) at the key phases."""
    aim, log = logs[nominal]
    model = scene.model
    demo = scene.demo
    phases = np.array([KEY_TIMES[0], KEY_TIMES[1], 0.5 * (KEY_TIMES[1] + KEY_TIMES[2]),
                       KEY_TIMES[2], 0.5 * (KEY_TIMES[2] + KEY_TIMES[3]), KEY_TIMES[3]])
    u = phases / demo.duration
    teacher = np.tile(log.qpos[0], (u.size, 1))
    adr = scene._adr
    for k, uk in enumerate(u):
        teacher[k, adr] = [np.interp(uk * demo.duration, demo.t, col) for col in demo.q_clean.T]
    ball = model.joint("ball").qposadr[0]
    teacher[:, ball : ball + 3] = (6.0, -0.6, -1.0)  # the teacher has no ball: out of view
    rows = np.clip(
        np.searchsorted(log.t, aim.plan.t_start + u * aim.plan.duration), 0, log.t.size - 1
    )
    robot = log.qpos[rows]
    camera = framing_camera(model, np.vstack([teacher, robot]), CAMERA, bodies=("pelvis",),
                            margin=1.05)
    images = render_qpos(model, np.vstack([teacher, robot]), camera=camera, width=size,
                         height=size)
    names = ("ready", "backswing", "forward swing", "contact", "follow-through", "finish")
    fig = new_figure(2.0 * u.size, 4.4)
    axes = fig.subplots(2, u.size)
    for k in range(u.size):
        for r, label in ((0, "teacher"), (1, "robot")):
            ax = axes[r, k]
            ax.imshow(images[r * u.size + k])
            ax.set_xticks([])
            ax.set_yticks([])
            ax.grid(False)
            if r == 0:
                ax.set_title(names[k])
            if k == 0:
                ax.set_ylabel(label)
    fig.savefig(path, dpi=100, facecolor="white")
    return Path(path)


def plot_grid(experiment, trials, path: Path) -> Path:
    """Contact error maps over the grid: one column per speed, re-aimed and baseline rows."""
    lat, hgt, speeds = experiment.lateral, experiment.height, experiment.speeds
    fig = new_figure(3.4 * speeds.size + 0.8, 5.2)
    axes = np.atleast_2d(fig.subplots(2, speeds.size, squeeze=False))
    vmax = 10.0
    image = None
    for c, speed in enumerate(speeds):
        for r, which in enumerate(("re-aimed", "baseline")):
            ax = axes[r, c]
            err = np.full((hgt.size, lat.size), np.nan)
            for t in (t for t in trials if t.speed == speed):
                i, j = int(np.argmin(np.abs(hgt - t.dz))), int(np.argmin(np.abs(lat - t.dy)))
                res = t.reaimed if which == "re-aimed" else t.baseline
                if res is None:
                    ax.text(j, i, "-", ha="center", va="center", fontsize=14)
                    continue
                err[i, j] = 100 * res.contact_error
                ax.text(j, i, "o" if res.hit else "x", ha="center", va="center", fontsize=11,
                        color="white" if err[i, j] > 0.6 * vmax else "black")
            image = ax.imshow(err, origin="lower", cmap="viridis", vmin=0, vmax=vmax,
                              aspect="auto")
            ax.set_xticks(range(lat.size), [f"{100 * v:+g}" for v in lat])
            ax.set_yticks(range(hgt.size), [f"{100 * v:+g}" for v in hgt])
            ax.grid(False)
            ax.set_title(f"{which}, {speed:g} m/s")
            if r == 1:
                ax.set_xlabel("sideways offset (cm, + towards the body)")
            if c == 0:
                ax.set_ylabel("height offset (cm)")
    if image is not None:
        fig.colorbar(image, ax=axes, label="contact error (cm)", shrink=0.8)
    fig.savefig(path, dpi=100, facecolor="white")
    return Path(path)


def save_trial_video(
    scene, aim, log, path: Path, *, fps: float = 25.0, slow_motion: float = 2.0, size: int = 320
) -> Path:
    """Return a video of one trial from 0.1 s before the swing to its end.

    ``slow_motion`` times slower than real time (MP4 where available, else GIF).
    """
    model = scene.model
    t0 = max(float(log.t[0]), aim.plan.t_start - 0.1)
    times = np.arange(t0, log.t[-1], 1.0 / (fps * slow_motion))
    rows = np.clip(np.searchsorted(log.t, times), 0, log.t.size - 1)
    camera = framing_camera(model, log.qpos[rows], CAMERA, bodies=("pelvis",), margin=1.05)
    frames = render_qpos(model, log.qpos[rows], camera=camera, width=size, height=size)
    return save_video(frames, path, fps=fps)
