r"""DMPs as policies improved by trial and error: a task of ``dmpkit reproduce``.

Schaal [1]_ introduces movement primitives as parameterised policies
:math:`\dot x = \pi(x, \alpha, t)` whose parameters :math:`\alpha` are learned: imitation
gives a first guess, and trial and error improves it where the demonstration was not good
enough. This experiment does both on two tasks:

* the via-point task of black-box policy search [2]_: a reach learned from a minimum-jerk
  demonstration must pass through a point the demonstration misses, smoothly; PI^BB (with
  covariance decay and with covariance adaptation) and CMA-ES search the forcing-term weights;
* a robot task in MuJoCo (see :mod:`dmpkit.experiments.policy_robot`), where the imitated
  movement falls short on the simulated robot and trials on the robot improve it.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
.. [2] F. Stulp and O. Sigaud, "Robot skill learning: from reinforcement learning to evolution
   strategies," *Paladyn, Journal of Behavioral Robotics* 4(1), 2013, pp. 49-61.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dmpkit._validation import positive_int
from dmpkit.experiments.base import Artifact, Claim, ExperimentReport, ProgressCallback, stage
from dmpkit.experiments.policy_robot import run_robot_task
from dmpkit.experiments.settings import Setting
from dmpkit.policy import CMAES, PIBB, PolicyParameters, ViapointTask
from dmpkit.primitives.discrete import DiscreteDMP

START, GOAL, VIAPOINT, DURATION = (1.8, 2.0), (4.0, 3.0), (3.0, 3.0), 0.5


def viapoint_setup() -> tuple[DiscreteDMP, ViapointTask]:
    """Return the imitated reach and the via-point task (the setting of dmpbbo's demonstration)."""
    t = np.linspace(0.0, DURATION, 101)
    s = t / DURATION
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    y0, g = np.array(START), np.array(GOAL)
    dmp = DiscreteDMP(10).fit(t, y0 + (g - y0) * mj[:, None])
    task = ViapointTask(
        VIAPOINT, viapoint_radius=0.1, acceleration_weight=5e-5, goal=GOAL,
        goal_time=1.1 * DURATION, duration_factor=1.5, dt=0.01,
    )
    return dmp, task


METHODS = {
    "PI^BB, covariance decay": lambda p, s: PIBB(p, covariance=1.0, decay=0.9, seed=s),
    "PI^BB, covariance adaptation": lambda p, s: PIBB(
        p, covariance=1.0, covariance_update="adapt", learning_rate=0.5, min_std=0.03, seed=s
    ),
    "CMA-ES": lambda p, s: CMAES(p, covariance=1.0, seed=s),
}


class PolicySearchExperiment:
    """Improve imitated DMPs by trial and error: the via-point task and a robot task.

    Parameters
    ----------
    quick : bool
        Two seeds and 20 updates instead of ten seeds and 40.
    n_seeds, n_updates : int, optional
        Override ``quick``'s choice.
    robot : bool
        Also run the robot task (default True).
    """

    name = "policy"
    title = "DMPs as policies: improvement by trial and error"

    settings = (
        Setting("n_seeds", "int", None, "seeded searches per task", low=1,
                default_text="10 (quick: 2)"),
        Setting("n_updates", "int", None, "updates per search", low=1,
                default_text="40 (quick: 20)"),
        Setting("robot", "bool", True, "also run the robot task"),
    )
    """What ``dmpkit reproduce policy --set NAME=VALUE`` may change."""
    seeds_setting = "n_seeds"

    def __init__(
        self,
        *,
        quick: bool = False,
        n_seeds: int | None = None,
        n_updates: int | None = None,
        robot: bool = True,
    ) -> None:
        self.quick = bool(quick)
        self.n_seeds = (2 if quick else 10) if n_seeds is None else positive_int(n_seeds, "n_seeds")
        self.n_updates = (20 if quick else 40) if n_updates is None else positive_int(
            n_updates, "n_updates"
        )
        self.robot = bool(robot)

    def run(
        self, out_dir: str | Path, *, progress: ProgressCallback | None = None
    ) -> ExperimentReport:
        """Run the searches and write the learning curves and the improved paths."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        dmp, task = viapoint_setup()
        params = PolicyParameters(dmp, ["weights"])
        curves, best = {}, {}
        for name, make in METHODS.items():
            stage(progress, f"via-point: {name}")
            runs = [make(params, s).run(task, self.n_updates) for s in range(self.n_seeds)]
            curves[name] = np.array([r.learning_curve[:, 0] for r in runs])
            best[name] = runs[0].model()
        stage(progress, "figures")
        figures = [
            Artifact(
                plot_learning_curves(curves, params.initial.size, out / "viapoint_curves.png"),
                "Via-point task: cost of the search distribution's mean over rollouts (median "
                "and range over seeds), for PI^BB with covariance decay and adaptation and for "
                "CMA-ES.",
            ),
            Artifact(
                plot_paths(dmp, best, task, out / "viapoint_paths.png"),
                "The imitated reach (grey) and the reaches after the searches (first seed), "
                "with the via-point and its radius; solid up to the cost's horizon of 1.5 "
                "durations, dotted after it, where the attractor still brings each to its goal "
                "(the cost has no goal term, as in dmpbbo's demonstration).",
            ),
        ]
        start_cost = float(task(dmp)[0])
        final = {name: np.median(c[:, -1]) for name, c in curves.items()}
        via_after = {name: float(task(m)[1]) for name, m in best.items()}
        claims = [
            Claim(
                "Trial and error improves the imitated movement where the demonstration was "
                "not good enough",
                "parameters of a DMP policy can be learned by trial and error after imitation",
                "via-point cost " + ", ".join(
                    f"{name}: {start_cost:.3f} → {c:.4f}" for name, c in final.items()
                ) + f" (median of {self.n_seeds} seeds, {self.n_updates} updates of 10 rollouts)",
                all(c < 0.2 * start_cost for c in final.values()),
            ),
            Claim(
                "The improved movement passes through the via-point",
                "(task goal)",
                ", ".join(f"{n}: {1000 * d:.1f} mm outside the radius" for n, d in
                          via_after.items()),
                all(d < 0.01 for d in via_after.values()),
            ),
        ]
        numbers = {
            "viapoint": {
                "start_cost": start_cost,
                "n_seeds": self.n_seeds,
                "n_updates": self.n_updates,
                "n_samples": 10,
                "median_final_cost": final,
                "learning_curves_median": {n: np.median(c, axis=0) for n, c in curves.items()},
                "viapoint_distance_after": via_after,
            }
        }
        summary = (
            "<p>The paper writes a movement primitive as a policy "
            "<code>ẋ = π(x, α, t)</code> whose parameters α are learned. Here imitation gives "
            "the first α (a 2-D reach learned from a minimum-jerk demonstration, 10 kernels per "
            "DOF) and black-box policy search improves it on a cost the demonstration does not "
            "meet: pass within 0.1 of the via-point (3, 3) with little acceleration (the task "
            "of dmpbbo's demonstration, with its cost). Each update rolls out 10 samples of a "
            "Gaussian over the 20 forcing-term weights plus one rollout of the mean; the curve "
            "is the mean's cost. <code>benchmarks/bench_policy.py</code> runs dmpbbo's own PI^BB "
            "on the same task.</p>"
        )
        if self.robot:
            section = run_robot_task(out, quick=self.quick, progress=progress)
            claims.extend(section.claims)
            figures.extend(section.figures)
            numbers["robot"] = section.numbers
            summary += section.summary_html
        return ExperimentReport(
            name=self.name,
            title=self.title,
            paper_section="section 2.1, Eq. 1-3",
            summary_html=summary,
            claims=claims,
            figures=figures,
            numbers=numbers,
        )


def plot_learning_curves(curves: dict[str, np.ndarray], n_params: int, path: Path) -> Path:
    """Median and range over seeds of each method's learning curve, saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (name, c) in enumerate(curves.items()):
        x = np.arange(c.shape[1]) * 10
        ax.plot(x, np.median(c, axis=0), color=f"C{k}", label=name)
        ax.fill_between(x, c.min(axis=0), c.max(axis=0), color=f"C{k}", alpha=0.15)
    ax.set_yscale("log")
    ax.set_xlabel("rollouts")
    ax.set_ylabel("cost of the mean")
    ax.set_title(f"Via-point task: {n_params} weights searched")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_paths(dmp: DiscreteDMP, best: dict, task: ViapointTask, path: Path) -> Path:
    """Return the imitated path and the improved ones in the plane, saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(*task.rollout(dmp).y.T, color="0.6", lw=3, label="imitation")
    for k, (name, model) in enumerate(best.items()):
        ax.plot(*task.rollout(model).y.T, color=f"C{k}", label=name)
        # After the cost's horizon the attractor still brings the movement to its goal.
        late = model.rollout(dt=task.dt, t_end=4 * model.duration_)
        keep = late.t >= task.duration_factor * model.duration_
        ax.plot(*late.y[keep].T, color=f"C{k}", ls=":")
    via = np.array(task.viapoint)
    ax.add_patch(plt.Circle(via, task.viapoint_radius, fill=False, ls="--", color="k"))
    ax.plot(*via, "k+", ms=12)
    ax.set_aspect("equal")
    ax.set_xlabel("y1")
    ax.set_ylabel("y2")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
