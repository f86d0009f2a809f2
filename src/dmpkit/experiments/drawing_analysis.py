"""Measures of the drawn patterns and of the reach sequences.

What the drawing experiment (:mod:`dmpkit.experiments.drawing`) reads off a trace, beside the
power law and the lobes' planes of :mod:`dmpkit.experiments.power_law`: whether an ellipse's two
halves lie on one line of ``v`` against ``R^{1/3}`` or on two branches, as Schaal and Sternad [2]_
found for large patterns (:func:`branch_gain_difference`); how flat the halves of a figure 8 are
(:func:`half_flatness`); the power law of the human LASA handwriting demonstrations
(:func:`lasa_power_law`); and how continuous a sequence of reaches is at its joins
(:func:`join_jumps`, :func:`sequence_measures`), the sequencing of Schaal (2006) [1]_.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 3.2).
.. [2] S. Schaal and D. Sternad, "Origins and violations of the 2/3 power law in rhythmic
   three-dimensional arm movements," *Experimental Brain Research* 136, 2001, pp. 60-72.
"""

from __future__ import annotations

import numpy as np

from dmpkit.experiments.drawing_sim import DRAWING_JOINTS, SITE, DrawingTrial, SequenceTrial
from dmpkit.experiments.power_law import PowerLawAnalysis, fit_plane, power_law
from dmpkit.robot.control import CONTROL_RATE


def branch_gain_difference(analysis: PowerLawAnalysis, phase: np.ndarray) -> float:
    """How far apart the two halves of an ellipse lie in ``v`` against ``R^{1/3}``.

    The cycle is split in halves at the two ends of the major axis (``phi = 0, pi``) and again
    at the ends of the minor axis (``phi = pi/2, 3 pi/2``); for each split the gain
    ``k_0 = sum v R^{1/3} / sum R^{2/3}`` is fitted to each half through the origin. Returns
    the larger relative difference ``|k_a / k_b - 1|`` of the two splits: 0 on the single line
    of the law, large where the plot shows two branches.
    """
    kin, used = analysis.kinematics, analysis.used
    v, x = kin.speed[used], np.cbrt(kin.radius[used])
    ph = phase[used]
    out = 0.0
    for shift in (0.0, 0.5 * np.pi):
        half = np.mod(ph - shift, 2.0 * np.pi) < np.pi
        ka = float(v[half] @ x[half] / (x[half] @ x[half]))
        kb = float(v[~half] @ x[~half] / (x[~half] @ x[~half]))
        out = max(out, abs(ka / kb - 1.0))
    return out


def half_flatness(trial: DrawingTrial, shift: float) -> float:
    """Return the mean flatness of the two half-cycles of every cycle of a figure 8.

    The halves are ``[shift, shift + pi)`` and the rest of the cycle (the lobes for ``shift = 0``;
    halves that cross the node for ``shift = pi / 2``).
    """
    period = trial.pattern.period
    cycle = np.floor((trial.t - trial.t[0]) / period + 1e-9).astype(int)
    half = np.mod(trial.phase - shift, 2.0 * np.pi) < np.pi
    values = []
    for c in np.unique(cycle):
        if np.sum(cycle == c) < 0.9 * period * CONTROL_RATE:
            continue
        for side in (half, ~half):
            values.append(fit_plane(trial.fingertip[(cycle == c) & side]).flatness)
    return float(np.mean(values))


# ---------------------------------------------------------------------- sequencing

def join_jumps(t: np.ndarray, x: np.ndarray, join_times: np.ndarray, window: int = 2) -> dict:
    """Tick-to-tick changes of a signal at the joins, beside the largest change elsewhere.

    ``d_k = max_j |x_{k+1, j} - x_{k, j}|``; at each join the largest ``d_k`` within ``window``
    ticks of it, elsewhere the largest ``d_k`` more than ``window`` ticks from every join (and
    after the first ticks). A jump at a join stands out as a change larger than any of the
    smooth movement's; a continuous join is no larger.
    """
    d = np.max(np.abs(np.diff(x, axis=0)), axis=1)
    near = np.zeros(d.size, dtype=bool)
    near[: window + 1] = True
    at = []
    for tj in join_times:
        j = int(np.searchsorted(t, tj - 1e-9))
        lo, hi = max(j - window, 0), min(j + window + 1, d.size)
        near[lo:hi] = True
        at.append(float(d[lo:hi].max()))
    elsewhere = float(d[~near].max())
    peak = float(np.max(np.abs(x)))
    return {
        "at_joins": at,
        "elsewhere_max": elsewhere,
        "ratio": max(at) / elsewhere,
        "at_joins_over_peak": max(at) / peak,
    }


def sequence_measures(trial: SequenceTrial) -> dict:
    """Return the continuity at the joins and the fingertip's distance to each target.

    Continuity of the desired and measured joint velocity and acceleration, and of the measured
    fingertip velocity and acceleration.
    """
    log = trial.log
    dt = float(np.mean(np.diff(log.t)))
    tip = log.sites[SITE]
    tip_v = log.site_velocities[SITE]
    idx = np.array([log.joint_names.index(j) for j in DRAWING_JOINTS])
    qdd = np.gradient(log.qd[:, idx], dt, axis=0)
    tip_a = np.gradient(tip_v, dt, axis=0)
    signals = {
        "desired_joint_velocity": log.qd_des[:, idx],
        "desired_joint_acceleration": log.qdd_des[:, idx],
        "measured_joint_velocity": log.qd[:, idx],
        "measured_joint_acceleration": qdd,
        "measured_fingertip_velocity": tip_v,
        "measured_fingertip_acceleration": tip_a,
    }
    jumps = {k: join_jumps(log.t, v, trial.join_times) for k, v in signals.items()}
    reach_times = np.concatenate([trial.join_times, [log.t[-1]]])
    at_reach, closest = [], []
    bounds = np.concatenate([[0.0], trial.join_times, [log.t[-1] + 1.0]])
    for i, (target, tr) in enumerate(zip(trial.targets, reach_times, strict=True)):
        k = int(np.searchsorted(log.t, tr - 1e-9))
        k = min(k, len(log.t) - 1)
        at_reach.append(float(np.linalg.norm(tip[k] - target)))
        seg = (log.t >= bounds[i]) & (log.t < bounds[min(i + 2, bounds.size - 1)])
        closest.append(float(np.min(np.linalg.norm(tip[seg] - target, axis=1))))
    return {
        "jumps": jumps,
        "target_error_at_join_m": at_reach,
        "closest_approach_m": closest,
        "join_times_s": trial.join_times,
    }


def lasa_power_law(min_speed: float = 0.1) -> dict[str, list[PowerLawAnalysis]]:
    """Return the power law of every demonstration of every LASA handwriting shape.

    2-D, one segment per demonstration, the final stop left out by ``min_speed``.
    """
    from dmpkit.data.lasa import load_shape, shape_names

    return {
        name: [power_law(d.t, d.y, min_speed=min_speed) for d in load_shape(name)]
        for name in shape_names()
    }
