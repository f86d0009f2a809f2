"""Figures of trajectories and models (matplotlib, without pyplot's global state).

Every function returns a :class:`matplotlib.figure.Figure`; :func:`png_bytes` renders one.
"""

from __future__ import annotations

from collections.abc import Sequence

from matplotlib.figure import Figure

from dmpkit.data.trajectory import Trajectory
from dmpkit.experiments.figure_style import (  # noqa: F401 (the style's names, kept importable here)
    ACCENT,
    BAD,
    DEMO,
    GOOD,
    PALETTE,
    REPLAY,
    STYLE,
    new_figure,
    png_bytes,
)


def _dof_label(names: Sequence[str] | None, j: int) -> str:
    return names[j] if names is not None and j < len(names) else f"y{j}"


def plot_overview(
    trajectories: Sequence[tuple[str, Trajectory]],
    models: Sequence[tuple[str, object]] = (),
    names: Sequence[str] | None = None,
    bands: Sequence[tuple] = (),
) -> Figure:
    """Plot trajectories and model replays: positions and velocities against time, and more.

    Also the path of the first two DOF, and each model's phase and forcing term.

    Parameters
    ----------
    trajectories : sequence of (label, Trajectory)
        Recorded or replayed trajectories (e.g. a demo); drawn dashed grey for the first, coloured
        for the others.
    models : sequence of (label, DiscreteDMP)
        Fitted models; each is replayed with its defaults and drawn solid, and its phase and
        forcing term get their own panels.
    names : sequence of str, optional
        DOF names for the legends.
    bands : sequence of (label, t, mean, sd)
        Distributions over trajectories (a ProMP's or ProDMP's): each DOF's ``mean +- 2 sd``
        (arrays (T,), (T, D), (T, D)) shaded on the positions.
    """
    curves = list(trajectories)
    replays = [(label, model.rollout()) for label, model in models]
    every = [*curves, *replays]
    if not every:
        raise ValueError("trajectories or models: give at least one to plot")
    n_dof = every[0][1].n_dof
    two_d = n_dof >= 2
    rows = 2 + ((1 if two_d else 2) if models else 0)
    cols = 2 if two_d else 1
    fig = new_figure(11 if two_d else 7, 2.8 * rows)
    grid = fig.add_gridspec(rows, cols, width_ratios=[1.6, 1] if two_d else None)
    ax_y = fig.add_subplot(grid[0, 0])
    ax_v = fig.add_subplot(grid[1, 0], sharex=ax_y)
    styles = []
    for k in range(len(curves)):
        styles.append(
            dict(color=DEMO, ls="--", lw=2.0)
            if k == 0
            else dict(color=PALETTE[(k + 3) % len(PALETTE)], lw=1.2)
        )
    for k, _ in enumerate(replays):
        styles.append(dict(color=PALETTE[k % len(PALETTE)], lw=1.4))
    for (label, traj), style in zip(every, styles, strict=True):
        for j in range(traj.n_dof):
            alpha = 1.0 if j == 0 else 0.55
            tag = f"{label} {_dof_label(names, j)}" if traj.n_dof > 1 else label
            ax_y.plot(traj.t, traj.y[:, j], alpha=alpha, label=tag, **style)
            if traj.yd is not None:
                ax_v.plot(traj.t, traj.yd[:, j], alpha=alpha, **style)
    for k, (label, t, mean, sd) in enumerate(bands):
        color = PALETTE[(k + 1) % len(PALETTE)]
        for j in range(mean.shape[1]):
            ax_y.fill_between(t, mean[:, j] - 2 * sd[:, j], mean[:, j] + 2 * sd[:, j],
                              color=color, alpha=0.2, lw=0, label=label if j == 0 else None)
    ax_y.set_ylabel("position")
    ax_y.set_title("Positions")
    ax_v.set_ylabel("velocity")
    ax_v.set_title("Velocities")
    ax_v.set_xlabel("time [s]")
    ax_y.legend(loc="best", ncol=2)
    if two_d:
        ax_p = fig.add_subplot(grid[0:2, 1])
        for (label, traj), style in zip(every, styles, strict=True):
            ax_p.plot(traj.y[:, 0], traj.y[:, 1], label=label, **style)
            ax_p.plot(*traj.y[0, :2], "o", color=style["color"], ms=4)
            ax_p.plot(*traj.y[-1, :2], "*", color=style["color"], ms=8)
        ax_p.set_aspect("equal", adjustable="datalim")
        ax_p.set_xlabel(_dof_label(names, 0))
        ax_p.set_ylabel(_dof_label(names, 1))
        ax_p.set_title("Path (o start, * end)")
        ax_p.legend(loc="best")
    if models:
        ax_f = fig.add_subplot(grid[2, 0], sharex=ax_y)
        ax_s = fig.add_subplot(grid[2, 1] if two_d else grid[3, 0], sharex=ax_f)
        for k, (label, model) in enumerate(models):
            t = replays[k][1].t
            s, u = model.forcing_term(t)
            color = PALETTE[k % len(PALETTE)]
            for j in range(u.shape[1]):
                ax_f.plot(
                    t,
                    u[:, j],
                    color=color,
                    alpha=1.0 if j == 0 else 0.55,
                    lw=1.2,
                    label=f"{label} {_dof_label(names, j)}",
                )
            ax_s.plot(t, s, color=color, lw=1.4, label=label)
        ax_f.set_title("Forcing term u(t)")
        ax_f.set_xlabel("time [s]")
        ax_f.legend(loc="best", ncol=2)
        ax_s.set_title("Phase s(t)")
        ax_s.set_xlabel("time [s]")
        ax_s.set_ylim(-0.05, 1.05)
    return fig
