"""Figures of the drawing experiment: the power law, the figure 8s, the exponents, the reaches.

Each function draws one figure of :mod:`dmpkit.experiments.drawing` with matplotlib (Agg) into a
PNG file and returns its path: the robot panels of Figs. 5 and 6 of Schaal (2006) [1]_
(:func:`plot_power_law`, :func:`plot_figure8`), the distribution of exponents beside the LASA
handwriting demonstrations (:func:`plot_beta_distribution`) and the reach sequences
(:func:`plot_sequence`).

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 3.2, Figs. 5 and 6).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dmpkit.experiments.drawing_sim import DRAWING_JOINTS, SITE, DrawingTrial, SequenceTrial
from dmpkit.experiments.power_law import PowerLawAnalysis

_SIZE_COLOURS = {"small": "C0", "medium": "C2", "large": "C3"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path) -> Path:
    plt = _pyplot()
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_power_law(
    trials: dict[str, list[DrawingTrial]], analyses: dict[str, list[PowerLawAnalysis]], path
) -> Path:
    """Plot figure 5 (robot panels): ``v`` against ``R^{1/3}`` for three sizes in each plane.

    With the law's line through the origin fitted to each size.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(trials), figsize=(5.2 * len(trials), 4.4))
    for ax, plane in zip(np.atleast_1d(axes), trials, strict=True):
        for trial, analysis in zip(trials[plane], analyses[plane], strict=True):
            kin, used = analysis.kinematics, analysis.used
            x = np.cbrt(kin.radius[used] * 100.0)
            v = kin.speed[used] * 100.0
            colour = _SIZE_COLOURS.get(trial.label, "k")
            fit = analysis.pooled
            ax.plot(x, v, ".", ms=1.5, color=colour,
                    label=f"{trial.label} ({trial.pattern.width * 100:.0f} cm): "
                    f"β = {fit.beta:.3f}, r² = {fit.r2:.3f}")
            xs = np.linspace(0.0, x.max() * 1.05, 2)
            ax.plot(xs, fit.k_origin * 100.0 ** (2.0 / 3.0) * xs, "--", color=colour, lw=0.8)
        ax.set_xlim(left=0.0)
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("R$^{1/3}$ (cm$^{1/3}$)")
        ax.set_ylabel("tangential velocity v (cm/s)")
        ax.set_title(f"robot, {plane} plane")
        ax.legend(fontsize=7, loc="upper left", markerscale=6)
    return _save(fig, path)


def _edge_on_axes(lobes) -> tuple[np.ndarray, np.ndarray]:
    """Image axes of the view along ``n1 x n2``, in which both lobe planes appear as lines."""
    n1, n2 = lobes[0].normal, lobes[1].normal
    if n1 @ n2 < 0:
        n2 = -n2
    view = np.cross(n1, n2)
    view /= np.linalg.norm(view)
    across = n1 + n2
    across -= (across @ view) * view
    across /= np.linalg.norm(across)
    return np.cross(view, across), across


def plot_figure8(trials: list[DrawingTrial], planarity: list, path) -> Path:
    """Plot figure 6 (robot panels): planar projections of the figure 8s.

    And each seen along the intersection of its lobes' planes, where the two planes appear
    edge-on as two lines.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(2, len(trials), figsize=(3.4 * len(trials), 6.6))
    for col, (trial, cycles) in enumerate(zip(trials, planarity, strict=True)):
        p = (trial.fingertip - np.asarray(trial.pattern.centre)) * 100.0
        upper = np.sin(trial.phase) >= 0
        top, side = axes[0, col], axes[1, col]
        top.plot(p[upper, 1], p[upper, 2], ".", ms=1, color="C0")
        top.plot(p[~upper, 1], p[~upper, 2], ".", ms=1, color="C1")
        req = (trial.pattern.points(np.linspace(0, 2 * np.pi, 200))
               - np.asarray(trial.pattern.centre)) * 100.0
        top.plot(req[:, 1], req[:, 2], "k:", lw=0.8, label="requested")
        top.set_aspect("equal", adjustable="datalim")
        top.set_title(f"{trial.label} W/H = {trial.pattern.width / trial.pattern.height:.2f}")
        top.set_xlabel("y (cm), frontal projection")
        top.set_ylabel("z (cm)")
        top.legend(fontsize=7, loc="lower right")
        first = cycles[0]
        e1, e2 = _edge_on_axes(first.lobes)
        side.plot(p[upper] @ e1, p[upper] @ e2, ".", ms=1, color="C0")
        side.plot(p[~upper] @ e1, p[~upper] @ e2, ".", ms=1, color="C1")
        side.set_aspect("equal", adjustable="datalim")
        side.set_title(
            f"lobe planes {np.mean([c.angle_deg for c in cycles]):.1f}° apart", fontsize=9
        )
        side.set_xlabel("along the lobes' planes (cm)")
        side.set_ylabel("across (cm)")
    fig.suptitle("Figure 8s drawn by joint oscillations (blue: upper lobe, orange: lower lobe)")
    return _save(fig, path)


def plot_beta_distribution(
    lasa_beta: np.ndarray, control_beta: np.ndarray, arm_beta: dict[str, float], path
) -> Path:
    """Exponents of the LASA handwriting demonstrations, the harmonic control and the arm."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    ax.hist(lasa_beta, bins=np.linspace(-0.1, 0.7, 33), color="C7",
            label=f"LASA handwriting ({lasa_beta.size} demonstrations)")
    ax.axvline(1.0 / 3.0, color="k", lw=1, label="1/3 (power law)")
    for i, (name, beta) in enumerate(arm_beta.items()):
        ax.axvline(beta, color=f"C{i % 10}", ls="--", lw=1, label=f"arm, {name}: {beta:.3f}")
    ax.plot(control_beta, np.zeros_like(control_beta), "k^", ms=8,
            label="harmonic control", clip_on=False)
    ax.set_xlabel("exponent β of v = k R$^β$")
    ax.set_ylabel("count")
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_sequence(trials: list[SequenceTrial], path) -> Path:
    """Reach sequences on the arm.

    Fingertip paths, and one joint's desired and measured velocity and acceleration around the
    joins.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(3, len(trials), figsize=(4.2 * len(trials), 8.5), squeeze=False)
    j = DRAWING_JOINTS.index("shoulder_flex")
    for col, trial in enumerate(trials):
        log = trial.log
        tip = log.sites[SITE] * 100.0
        path_ax, vel_ax, acc_ax = axes[:, col]
        path_ax.plot(tip[:, 1], tip[:, 2], "-", color="C0", lw=1)
        path_ax.plot(trial.targets[:, 1] * 100, trial.targets[:, 2] * 100, "kx", ms=7)
        for i, target in enumerate(trial.targets):
            path_ax.annotate(str(i + 1), target[1:] * 100, fontsize=8,
                             xytext=(4, 4), textcoords="offset points")
        path_ax.set_aspect("equal")
        path_ax.set_title(
            f"{trial.name}: overlap {trial.sequence.overlap:g} s, "
            f"blend {trial.sequence.blend:g} s", fontsize=9
        )
        path_ax.set_xlabel("fingertip y (cm)")
        path_ax.set_ylabel("z (cm)")
        k = log.joint_names.index("shoulder_flex")
        dt = float(np.mean(np.diff(log.t)))
        vel_ax.plot(log.t, log.qd_des[:, k], color="C0", label="desired")
        vel_ax.plot(log.t, log.qd[:, k], color="C1", ls="--", label="measured")
        acc_ax.plot(log.t, log.qdd_des[:, k], color="C0", label="desired")
        acc_ax.plot(log.t, np.gradient(log.qd[:, k], dt), color="C1", ls="--", lw=0.8,
                    label="measured")
        for ax in (vel_ax, acc_ax):
            for tj in trial.join_times:
                ax.axvline(tj, color="k", lw=0.5, ls=":")
            ax.legend(fontsize=7)
        vel_ax.set_ylabel(f"{DRAWING_JOINTS[j]} velocity (rad/s)")
        acc_ax.set_ylabel("acceleration (rad/s²)")
        acc_ax.set_xlabel("time (s); dotted: joins")
    return _save(fig, path)
