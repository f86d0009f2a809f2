"""Figures of the drumming experiment (matplotlib's object API, no pyplot state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dmpkit.experiments.drumming_analysis import beat_records, stick_hits
from dmpkit.experiments.drumming_sim import Performance
from dmpkit.robot import playing_surfaces

COLOURS = {"drum": "#b03030", "cymbal": "#c99a10", "left": "#1f5fa8", "right": "#2b8a3e"}


def _figure(width: float, height: float, rows: int = 1, cols: int = 1, **kwargs):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    axes = fig.subplots(rows, cols, squeeze=False, **kwargs)
    return fig, axes


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=110, facecolor="white")
    return path


def plot_elbows(performance: Performance, path: str | Path, bars: float = 2.0) -> Path:
    """Plot figure 2b: left and right elbow angles over the first ``bars`` bars.

    With the metronome's beats (coloured by the pattern's instrument), the hits, the left arm's rest
    position and its discrete moves to and from the cymbal.
    """
    log = performance.log
    names = list(log.joint_names)
    n_beats = round(8 * bars)
    records, _ = beat_records(performance, n_beats + 1)
    t_end = records[-1].time
    keep = log.t <= t_end
    fig, axes = _figure(9.0, 4.2)
    ax = axes[0, 0]
    for side in ("left", "right"):
        j = names.index(f"{side}_elbow")
        ax.plot(log.t[keep], log.q[keep, j], color=COLOURS[side], lw=1.4, label=f"{side} elbow")
    rest = performance.rest_left_elbow[: keep.sum()]
    ax.plot(log.t[keep], rest, "--", color=COLOURS["left"], lw=1.0, label="left rest position")
    for r in records[:-1]:
        ax.axvline(r.time, color=COLOURS[r.expected], lw=0.8, alpha=0.5)
        ax.text(
            r.time,
            1.0,
            str(r.index % 8 + 1),
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=7,
        )
        for h in r.hits:
            k = min(int(np.searchsorted(log.t, h.t)), len(log.t) - 1)
            j = names.index(f"{h.stick}_elbow")
            ax.plot(
                h.t,
                log.q[k, j],
                "v" if h.target == "drum" else "*",
                color=COLOURS[h.target],
                ms=8 if h.target == "cymbal" else 6,
            )
    for t0, dur, target in performance.moves:
        if t0 < t_end:
            ax.axvspan(t0, t0 + dur, color=COLOURS["cymbal"], alpha=0.12)
            ax.text(
                t0 + dur / 2,
                0.02,
                f"to {target}",
                transform=ax.get_xaxis_transform(),
                ha="center",
                fontsize=7,
            )
    ax.set_xlim(0, t_end)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("elbow angle (rad)")
    ax.set_title(
        "Left and right elbow (measured), beats 1-8 numbered; ▼ drum, ★ cymbal; "
        "shaded: discrete moves",
        fontsize=9,
        pad=14,
    )
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    return _save(fig, path)


def plot_timing(performances: dict[str, Performance], n_beats: int, path: str | Path) -> Path:
    """Plot hit time minus metronome beat for every beat and the arms' relative phase.

    Top: hit minus beat; bottom: the right arm's phase in the left arm's cycle; for each planning
    variant, with the tempo on a second axis.
    """
    from dmpkit.experiments.drumming_beats import relative_phase

    fig, axes = _figure(9.0, 5.6, 2, 1, sharex=True)
    top, bottom = axes[0, 0], axes[1, 0]
    markers = {"joint": "o", "cartesian": "s"}
    for planning, perf in performances.items():
        records, _ = beat_records(perf, n_beats)
        played = [r for r in records if r.hit is not None]
        for instrument in ("drum", "cymbal"):
            sel = [r for r in played if r.hit.target == instrument]
            top.plot(
                [r.time for r in sel],
                [1e3 * (r.hit.t - r.time) for r in sel],
                markers[planning],
                color=COLOURS[instrument],
                ms=3.5,
                mfc="none" if planning == "cartesian" else COLOURS[instrument],
                label=f"{instrument} ({planning} rest)",
            )
        left = [r.hit.t for r in played if r.hit.stick == "left"]
        right = [r.hit.t for r in played if r.hit.stick == "right"]
        rel = relative_phase(left, right, perf.tempo.beats)
        bottom.plot(
            np.sort(right)[: rel.size] if rel.size else [],
            rel,
            markers[planning],
            ms=3.5,
            color="k",
            mfc="none" if planning == "cartesian" else "k",
            label=f"{planning} rest",
        )
    perf = next(iter(performances.values()))
    tempo = perf.tempo
    t = np.linspace(0, perf.log.t[-1], 400)
    twin = top.twinx()
    twin.plot(t, tempo.tempo(t), color="0.5", lw=1.0)
    twin.set_ylabel("tempo (bpm)", color="0.4")
    for ax in (top, bottom):
        ax.axvspan(tempo.change_at, tempo.change_at + tempo.ramp, color="0.85", alpha=0.5)
    top.axhline(0, color="k", lw=0.6)
    top.set_ylabel("hit - beat (ms)")
    top.legend(fontsize=7, loc="lower left", ncol=2)
    bottom.axhline(180, color="k", lw=0.6)
    bottom.set_ylabel("right in left cycle (deg)")
    bottom.set_xlabel("time (s); grey: tempo change")
    bottom.legend(fontsize=7)
    return _save(fig, path)


def plot_landing(performances: dict[str, Performance], path: str | Path) -> Path:
    """Plot where the sticks touched: a top view of the drum head and the cymbal.

    Every contact is marked (filled: tip on the face; crosses: anything else).
    """
    perf = next(iter(performances.values()))
    surfaces = playing_surfaces(perf.model)
    fig, axes = _figure(5.4, 5.4)
    ax = axes[0, 0]
    for name, surface in surfaces.items():
        circle = np.linspace(0, 2 * np.pi, 200)
        cx, cy = surface.centre[:2]
        ax.fill(
            cx + surface.radius * np.cos(circle),
            cy + surface.radius * np.sin(circle),
            color=COLOURS[name],
            alpha=0.15,
        )
        ax.plot(
            cx + surface.radius * np.cos(circle),
            cy + surface.radius * np.sin(circle),
            color=COLOURS[name],
            lw=1.5,
        )
        ax.text(cx, cy + surface.radius + 0.02, name, ha="center", fontsize=8)
    markers = {"joint": "o", "cartesian": "s"}
    for planning, p in performances.items():
        for h in stick_hits(p):
            good = h.on_surface and h.tip
            ax.plot(
                h.position[0],
                h.position[1],
                markers[planning] if good else "x",
                color=COLOURS[h.stick],
                ms=3,
                mfc="none" if planning == "cartesian" else COLOURS[h.stick],
            )
    ax.set_aspect("equal")
    ax.invert_xaxis()
    ax.set_xlabel("x (m), forward away from the robot")
    ax.set_ylabel("y (m), robot's left")
    ax.set_title("Stick contacts (blue left, green right; ○ joint, □ Cartesian rest)", fontsize=9)
    return _save(fig, path)


def plot_tempo_change(performance: Performance, path: str | Path) -> Path:
    """Plot the desired acceleration of both elbows and wrists across the tempo change.

    Also the tick-to-tick change of the desired acceleration of all joints.
    """
    log = performance.log
    tempo = performance.tempo
    names = list(log.joint_names)
    window = (log.t > tempo.change_at - 2.0) & (log.t < tempo.change_at + tempo.ramp + 2.0)
    fig, axes = _figure(9.0, 4.8, 2, 1, sharex=True)
    for joint in ("left_elbow", "right_elbow", "left_wrist_flex", "right_wrist_flex"):
        axes[0, 0].plot(log.t[window], log.qdd_des[window, names.index(joint)], lw=0.9, label=joint)
    change = np.abs(np.diff(log.qdd_des, axis=0)).max(axis=1)
    axes[1, 0].plot(log.t[1:][window[1:]], change[window[1:]], color="k", lw=0.8)
    for ax in axes[:, 0]:
        ax.axvspan(tempo.change_at, tempo.change_at + tempo.ramp, color="0.85", alpha=0.6)
    axes[0, 0].set_ylabel("desired acc. (rad/s²)")
    axes[0, 0].legend(fontsize=7, ncol=4, loc="upper left")
    axes[1, 0].set_ylabel("max |Δ acc.| per tick")
    axes[1, 0].set_xlabel(f"time (s); grey: {tempo.bpm:g} → {tempo.bpm_after:g} bpm")
    return _save(fig, path)
