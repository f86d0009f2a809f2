r"""Trial and error on the robot: the imitated forehand learns to hit balls it misses.

Schaal (2006) [2]_ writes a movement primitive as a parameterised policy; here the parameters of
the imitated one are improved by trial and error.

The forehand the tennis humanoid learns from its (synthetic) teacher hits only the balls that
come where the teacher's did; the tennis experiment re-aims it with a model of the ball's flight
and inverse kinematics. This task does without both: the swing DMP's joint goal and its duration
(11 parameters) are improved by PI^BB [1]_ from trials on the simulated robot alone, each trial a
throw and a swing in MuJoCo under computed-torque control. The cost of a trial is

.. math::

    J = \begin{cases}
        d_{face} + 0.05 \min\left(1, \max\left(0, 1 - v_x / v_0\right)\right)
            & \text{the ball touched the racket,} \\
        0.1 + d_{min} & \text{a miss,} \\
        1 & \text{a swing outside the limits (not executed),}
    \end{cases}

in metres: ``d_face`` is the distance on the racket face from its centre to the contact,
``v_x`` the ball's speed forwards after it (a return at ``v_0 = 2`` m/s or more costs nothing
more, one that goes sideways or back up to 5 cm), ``d_min`` the ball's closest approach to the
racket centre; a swing that would leave the joint limits or need more than 90 % of a torque
limit is refused before it runs.

References
----------
.. [1] F. Stulp and O. Sigaud, "Path integral policy improvement with covariance matrix
   adaptation," in *Proceedings of the 29th International Conference on Machine Learning*
   (ICML), 2012.
.. [2] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dmpkit.experiments.base import Artifact, Claim, ProgressCallback, stage
from dmpkit.experiments.tennis_sim import TennisScene, launch_for, measure_trial
from dmpkit.experiments.tennis_swing import SwingPlan, check_plan, validate_plan
from dmpkit.experiments.tennis_teacher import SWING_JOINTS
from dmpkit.policy import PIBB, LocalBackend, PolicyParameters, SerialBackend

DIRECTION_PENALTY = 0.05
FORWARD_SPEED = 2.0
MISS_PENALTY = 0.1
LIMIT_PENALTY = 1.0
PLAN_DT = 0.005

_SCENES: dict[tuple[float, int], TennisScene] = {}


def scene_for(reaction_time: float = 0.1, seed: int = 0) -> TennisScene:
    """Return the tennis scene, built once per process (it learns the teacher's swing)."""
    key = (float(reaction_time), int(seed))
    if key not in _SCENES:
        _SCENES[key] = TennisScene(reaction_time=reaction_time, seed=seed)
    return _SCENES[key]


def swing_plan(scene: TennisScene, dmp) -> SwingPlan:
    """Return the swing of ``dmp`` (goal and duration as searched) from the ready posture.

    Its contact is at the teacher's time scaled by the duration.
    """
    d = float(dmp.duration_)
    n = max(int(np.ceil(d / PLAN_DT)), 1)
    ready = scene.swing.ready
    traj = dmp.rollout(
        start=ready, start_velocity=np.zeros(ready.size), goal=dmp.goal_, duration=d,
        dt=d / n, t_end=d,
    )
    t_contact = scene.swing.demo_contact * d / scene.swing.demo_duration
    k = int(np.argmin(np.abs(traj.t - t_contact)))
    return SwingPlan(
        "trial", scene.t_start, scene.t_start + t_contact, traj.y[k].copy(),
        (np.asarray(dmp.goal_, float).copy(),), (d,), traj,
    )


@dataclass(frozen=True)
class ForehandTrial:
    """One throw at the contact offset ``(dy, dz)`` (m) at ``speed`` (m/s) and one swing.

    Called as ``trial(dmp)`` with the swing DMP; returns ``[J, d, hit, outside]``: the cost of the
    module docstring, the contact or closest-approach distance, 1 for a hit (touched and returned
    forwards) and 1 for a swing refused at the limits. Picklable: each worker process builds its
    own scene and MuJoCo data.
    """

    dy: float
    dz: float
    speed: float
    reaction_time: float = 0.1

    def __call__(self, dmp) -> np.ndarray:
        """Return the cost terms of the swing of ``dmp`` on the tennis scene."""
        scene = scene_for(self.reaction_time)
        plan = swing_plan(scene, dmp)
        try:
            validate_plan(check_plan(scene.model, plan, scene.hold), torque_headroom=0.9)
        except ValueError:
            return np.array([LIMIT_PENALTY, 0.0, 0.0, 1.0])
        ball = launch_for(scene, self.dy, self.dz, self.speed)
        result = measure_trial(scene, plan, scene.play(plan, ball))
        d = float(result.contact_error)
        if result.touched:
            forward = float(result.outgoing[0]) if np.isfinite(result.outgoing[0]) else 0.0
            cost = d + DIRECTION_PENALTY * min(1.0, max(0.0, 1.0 - forward / FORWARD_SPEED))
        else:
            cost = MISS_PENALTY + d
        return np.array([cost, d, float(result.hit), 0.0])


@dataclass
class RobotSection:
    """What the robot task adds to the policy experiment's report."""

    claims: list[Claim] = field(default_factory=list)
    figures: list[Artifact] = field(default_factory=list)
    numbers: dict = field(default_factory=dict)
    summary_html: str = ""


def run_robot_task(
    out: Path, *, quick: bool = False, progress: ProgressCallback | None = None
) -> RobotSection:
    """Improve the imitated forehand on balls the teacher's swing misses."""
    balls = [ForehandTrial(-0.25, -0.15, 6.0)] if quick else [
        ForehandTrial(0.25, 0.15, 9.0),
        ForehandTrial(-0.25, -0.15, 6.0),
    ]
    n_updates, n_samples = (4, 6) if quick else (20, 10)
    stage(progress, "robot: the teacher's swing")
    scene = scene_for()
    params = PolicyParameters(scene.swing.dmp, ["goal", "duration"])
    # Exploration: 0.1 rad on each joint goal, 10 % on the duration, decaying by 0.9 an update.
    variance = np.r_[np.full(len(SWING_JOINTS), 0.1**2), 0.1**2]
    backend = SerialBackend() if quick else LocalBackend(2)
    runs = []
    try:
        for k, ball in enumerate(balls):
            stage(progress, f"robot: ball {k + 1} of {len(balls)}, {n_updates} updates")
            search = PIBB(params, covariance=variance, n_samples=n_samples, decay=0.9, seed=k)
            search.run(ball, n_updates, backend=backend)
            runs.append(search)
    finally:
        backend.close()
    curves = [s.learning_curve for s in runs]
    path = out / "robot_curves.png"
    plot_robot_curves(balls, runs, n_samples, path)
    before = [float(c[0, 1]) for c in curves]
    after = [float(c[-1, 1]) for c in curves]
    hit_after = [bool(c[-1, 2] == 1.0) for c in curves]
    hit_before = [bool(c[0, 2] == 1.0) for c in curves]
    # Share of the last update's trials that hit, and the best trial of the whole search.
    last_hits = [float(np.mean(s.history[-1].costs[:, 2])) for s in runs]
    best = [
        min((float(c), bool(h)) for r in s.history for c, h in zip(r.costs[:, 0], r.costs[:, 2],
                                                                  strict=True))
        for s in runs
    ]
    label = [f"({b.dy:+.2f}, {b.dz:+.2f}) m at {b.speed:g} m/s" for b in balls]
    claims = [
        Claim(
            "On the robot, trial and error improves an imitated movement that misses",
            "imitation gives the first guess; trial and error improves it",
            "; ".join(
                f"ball {lab}: {100 * b:.1f} cm → {100 * a:.1f} cm, the mean "
                f"{'hits' if h else 'misses'} (the imitation {'hit' if h0 else 'missed'}); "
                f"{100 * lh:.0f} % of the last update's trials hit"
                for lab, b, a, h, h0, lh in zip(label, before, after, hit_after, hit_before,
                                                last_hits, strict=True)
            ) + f"; {n_updates} updates of {n_samples} trials",
            all(a < 0.5 * b for a, b in zip(after, before, strict=True)),
            "Contact error: on the face for a touch, closest approach for a miss; a hit is a "
            "touch returned forwards. No ball-flight model and no inverse kinematics: only the "
            "outcomes of the trials.",
        )
    ]
    numbers = {
        "balls": [{"dy": b.dy, "dz": b.dz, "speed": b.speed} for b in balls],
        "n_updates": n_updates,
        "n_samples": n_samples,
        "contact_error_before_m": before,
        "contact_error_after_m": after,
        "hit_before": hit_before,
        "hit_after": hit_after,
        "last_update_hit_share": last_hits,
        "best_trial": [{"cost": c, "hit": h} for c, h in best],
        "learning_curves": [c[:, 0] for c in curves],
        "duration_after_s": [float(s.model().duration_) for s in runs],
        "goal_change_rad": [
            np.abs(s.model().goal_ - scene.swing.dmp.goal_).max() for s in runs
        ],
    }
    summary = (
        "<p><b>On the robot.</b> The tennis humanoid's forehand, learned from its teacher, "
        "misses balls that do not come where the teacher's did. Instead of re-aiming it with "
        "a flight model and inverse kinematics (the tennis section), PI^BB improves the swing "
        "DMP's joint goal and duration (11 parameters, starting at the imitation) from the "
        "outcomes of trials in MuJoCo alone: each trial is a throw and a swing under "
        "computed-torque control at 420 Hz. Its cost is the distance of the contact from the "
        "face's centre plus up to 5 cm for a ball not returned forwards, or 10 cm plus the "
        "closest approach for a miss (a swing outside the joint or torque limits is refused "
        f"and costs 1 m). {n_samples} trials per update, "
        f"{'in this process' if quick else 'on two local worker processes'}.</p>"
    )
    figure = Artifact(
        path,
        "Robot task: contact error of the search mean per update for each ball (the "
        "imitation at update 0); dotted: the contact or closest-approach distance alone.",
    )
    return RobotSection(claims, [figure], numbers, summary)


def plot_robot_curves(balls, runs, n_samples: int, path: Path) -> Path:
    """Learning curves of the robot task, saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (ball, search) in enumerate(zip(balls, runs, strict=True)):
        c = search.learning_curve
        x = np.arange(c.shape[0]) * n_samples
        ax.plot(x, 100 * c[:, 0], color=f"C{k}",
                label=f"ball ({ball.dy:+.2f}, {ball.dz:+.2f}) m, {ball.speed:g} m/s")
        ax.plot(x, 100 * c[:, 1], color=f"C{k}", ls=":")
    ax.set_xlabel("trials on the robot")
    ax.set_ylabel("cost of the mean (cm)")
    ax.set_yscale("log")
    ax.legend()
    ax.set_title("Forehand improved by trial and error")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
