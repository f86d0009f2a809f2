"""Figures and the video of the ball-bouncing experiment (matplotlib, Agg; MuJoCo rendering)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

_COLOURS = {"oscillator": "tab:blue", "constant velocity": "tab:gray", "mirror law": "tab:red"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_stability(exact: dict, sim: dict, path: Path) -> Path:
    """Predicted and measured convergence rates against a*, one panel per gravity."""
    from dmpkit.experiments.impact_map import spectral_radius, stable_band

    plt = _plt()
    fig, axes = plt.subplots(1, len(exact), figsize=(5.2 * len(exact), 3.8), squeeze=False)
    for ax, (cond, e) in zip(axes[0], exact.items(), strict=True):
        g = e["g"]
        lo, hi = e["band"]
        mlo, mhi = e["maximal"]
        ax.axvspan(lo, hi, color="tab:green", alpha=0.12, lw=0)
        ax.axvspan(mlo, mhi, color="tab:green", alpha=0.22, lw=0)
        a = np.linspace(1.5 * lo, -0.3 * lo, 400)
        ax.plot(a, [spectral_radius(x, g=g, alpha=e["alpha"]) for x in a], "-", color="k",
                lw=1.2, label=f"predicted |λ|max, α = {e['alpha']:g}")
        pts = [p for p in e["sweep"] if math.isfinite(p.rate_measured)]
        ax.plot([p.a_design for p in pts], [p.rate_measured for p in pts], "o", ms=4,
                color="tab:blue", label="exact map, identified")
        s = sim[cond]
        sp = [p for p in s["rates"] if math.isfinite(p.rate_measured)]
        ax.plot([p.a_measured for p in sp], [p.rate_measured for p in sp], "s", ms=6,
                mfc="none", color="tab:orange", label="MuJoCo, 8 ms contact")
        stiff = [p for p in s.get("rates_stiff", []) if math.isfinite(p.rate_measured)]
        if stiff:
            ax.plot([p.a_measured for p in stiff], [p.rate_measured for p in stiff], "^",
                    ms=6, mfc="none", color="tab:purple", label="MuJoCo, 2 ms contact")
        alpha_sim = s["alpha"]
        aa = np.linspace(1.5 * lo, -0.3 * lo, 300)
        ax.plot(aa, [spectral_radius(x, g=g, alpha=alpha_sim) for x in aa], ":",
                color="tab:orange", lw=1, label=f"predicted, α = {alpha_sim:.3f}")
        walk = s.get("upper_orbit")
        if walk and walk["path"]:
            pts = sorted((p["a_mid"], p["radius"]) for p in walk["path"]
                         if math.isfinite(p["radius"]))
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "x", ms=5, color="tab:red",
                    label="MuJoCo's own orbit (Newton), a* at mid-contact")
            if walk["last"] is not None:
                ax.axvline(walk["last"].a_mid, color="tab:red", lw=1, ls="--")
        ax.axvline(e["lower"], color="tab:blue", lw=1, ls="--")
        ax.axvline(e["upper"], color="tab:blue", lw=1, ls="--")
        if math.isfinite(s["lower_measured"]):
            ax.axvline(s["lower_measured"], color="tab:orange", lw=1, ls="--")
        ax.axvline(stable_band(g, s["alpha"])[0], color="tab:orange", lw=0.6, ls=":")
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_ylim(0, 1.8)
        ax.set_xlim(a[0], a[-1])
        ax.set_xlabel("racket acceleration at impact a* (m/s²)")
        ax.set_ylabel("convergence rate per bounce")
        ax.set_title(f"{cond} gravity, g = {g:.2f} m/s²")
    axes[0][0].legend(fontsize=7, loc="upper center")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_bifurcation(exact: dict, path: Path) -> Path:
    """Plot the bifurcation diagram of the ball's velocity against ``a*`` (PNG at ``path``)."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(exact), figsize=(5.2 * len(exact), 3.6), squeeze=False)
    for ax, (cond, e) in zip(axes[0], exact.items(), strict=True):
        lo, hi = e["band"]
        ax.axvspan(lo, hi, color="tab:green", alpha=0.12, lw=0)
        a = np.repeat(e["bif_a"], e["bif"].shape[1])
        ax.plot(a, e["bif"].ravel(), ".", ms=1.5, color="k", alpha=0.6)
        lost = np.all(np.isnan(e["bif"]), axis=1)
        ax.plot(e["bif_a"][lost], np.full(lost.sum(), 0.05), "x", color="tab:red", ms=3,
                label="ball lost")
        ax.axvline(lo, color="tab:green", lw=1)
        ax.set_ylim(0, 2.0)
        ax.set_xlabel("designed a* (m/s²)")
        ax.set_ylabel("v after impact / v*")
        ax.set_title(f"{cond} gravity (exact map)")
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_strategy_histogram(strat: dict, path: Path) -> Path:
    """Plot the histogram of the racket acceleration at impact under noise, per strategy."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 3.4))
    values = np.concatenate([r["noise_accel"] for r in strat.values()])
    bins = np.linspace(min(values.min(), -1.0) - 0.5, max(values.max(), 1.0) + 0.5, 60)
    for name, r in strat.items():
        ax.hist(r["noise_accel"], bins=bins, alpha=0.6, color=_COLOURS.get(name), label=name)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("racket acceleration at impact (m/s²)")
    ax.set_ylabel("impacts")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_push(strat: dict, path: Path) -> Path:
    """Plot the apex height after a push, per strategy."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 3.2))
    for name, r in strat.items():
        ax.plot(r["push_t"], r["push_apex"] - r["level"], ".-", ms=3, color=_COLOURS.get(name),
                label=f"{name} (recovery {r['push_recovery_s']:.2f} s)")
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set_xlim(-3, 10)
    ax.set_xlabel("time after the push (s)")
    ax.set_ylabel("apex above impact level (m)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_amplitude(traces, path: Path) -> Path:
    """Plot the apex height during amplitude changes of the oscillator, with the prediction."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 3.2))
    for k, (label, t, apex, predicted) in enumerate(traces):
        line = ax.plot(t, apex, ".-", ms=2, lw=0.8, label=label, color=f"C{k}")[0]
        ax.axhline(predicted, ls="--", lw=0.8, color=line.get_color())
    ax.set_xlabel("time (s)")
    ax.set_ylabel("apex height (m)")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_arm(tracked, open_loop, summary: dict, path: Path) -> Path:
    """Plot the arm runs: ball height, racket and impact positions, with tracking on and off."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(14.0, 3.6))
    for run, label, colour in ((tracked, "tracking on", "tab:blue"),
                               (open_loop, "tracking off", "tab:red")):
        rows = run.impact_rows
        apex = [run.ball[a:b, 2].max() for a, b in itertools.pairwise(rows)]
        axes[0].plot(run.t[rows[:-1]], apex, ".", ms=3, color=colour,
                     label=f"{label}: {run.n_bounces} bounces")
        keep = run.t < run.lost_at if math.isfinite(run.lost_at) else slice(None)
        axes[1].plot(run.ball[keep, 0], run.ball[keep, 1], lw=0.6, color=colour,
                     label=f"ball, {label}")
        axes[1].plot(run.racket[keep, 0], run.racket[keep, 1], lw=0.6, ls="--", color=colour,
                     alpha=0.6)
        axes[1].plot(run.ball[rows, 0], run.ball[rows, 1], ".", ms=3, color=colour)
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("ball apex (m)")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("x (m)")
    axes[1].set_ylabel("y (m)")
    axes[1].set_title("ball (solid, dots at impacts) and racket (dashed), top view, until the "
                      "ball falls", fontsize=8)
    axes[1].axis("equal")
    axes[1].legend(fontsize=7)
    budget = summary["tick_times"]["budget_ms"]
    axes[2].hist(1e3 * tracked.tick_cpu, bins=80, color="tab:blue", alpha=0.7, label="CPU")
    axes[2].hist(1e3 * tracked.tick_time, bins=80, color="tab:gray", alpha=0.5,
                 label="wall clock")
    axes[2].axvline(budget, color="tab:red", lw=1, label=f"budget {budget:.2f} ms")
    axes[2].set_yscale("log")
    axes[2].set_xlabel("work per tick (ms)")
    axes[2].set_ylabel("ticks")
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def arm_video(
    run, path: Path, *, seconds: float = 12.0, fps: float = 12.0, size=(480, 360)
) -> Path:
    """Return a video (MP4, else GIF) of the first ``seconds`` of an arm run.

    At about ``fps`` frames per second, framed on the arm and ball.
    """
    from dmpkit.robot.bouncing_models import ball_bouncing_model
    from dmpkit.robot.render import framing_camera, render_qpos, save_video

    model = ball_bouncing_model()
    dt = float(run.notes["frame_dt"])
    every = max(1, round(1.0 / (fps * dt)))
    n = min(run.qpos.shape[0], int(seconds / dt))
    qpos = run.qpos[:n:every]
    camera = framing_camera(model, qpos, "side", bodies=("forearm", "ball"))
    frames = render_qpos(model, qpos, camera=camera, width=size[0], height=size[1])
    return save_video(frames, path.with_suffix(".mp4"), fps=1.0 / (dt * every))
