r"""Pose DMPs, periodic orientation, obstacle avoidance and a pose on the arm: ``dmpkit reproduce``.

The paper, Schaal (2006) [1]_, develops movement primitives per degree of freedom; a tool's
orientation, learned and replayed as a pose, is the later extension of Ude et al. (2014) [2]_ in
the formulation of Koutras and Doulgeri (2020) [3]_ (:class:`~dmpkit.primitives.cartesian_discrete.
CartesianDMP`), with the periodic orientation DMP of Abu-Dakka et al. (2021) [4]_
(:class:`~dmpkit.primitives.cartesian_periodic.PeriodicCartesianDMP`) and the obstacle terms of
Hoffmann et al. (2009) [5]_ and Park et al. (2008) [6]_ (:mod:`dmpkit.primitives.obstacles`). This
experiment measures them in four parts, on data it makes itself:

1. pose reproduction of demonstrations that turn by more than 180 deg, through the double-cover
   boundary of the quaternions, and a replay to a new goal pose read at 1.2 times the duration;
2. a periodic wiping orientation over many cycles (drift of its orbit), and the same oscillation
   carried by a moving rest pose;
3. obstacle avoidance over random start, goal and sphere layouts, steering angle against
   potential field;
4. the 7-DOF arm replaying a pose movement to a new goal pose through inverse kinematics with
   orientation, under computed-torque control at 420 Hz.

The synthetic demonstrations are made in :mod:`dmpkit.experiments.poses_data`, parts 1 to 3
measured in :mod:`dmpkit.experiments.poses_measures`, part 4 in
:mod:`dmpkit.experiments.poses_arm`, and the figures drawn in
:mod:`dmpkit.experiments.poses_figures`; their names are also importable from this module.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In Adaptive Motion of Animals and Machines (pp. 261-280). Springer.
.. [2] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [3] Koutras, L., Doulgeri, Z. (2020). A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space. Conference on Robot Learning, PMLR 100.
.. [4] Abu-Dakka, F. J., Saveriano, M., Peternel, L. (2021). Periodic DMP formulation for
   quaternion trajectories. IEEE International Conference on Advanced Robotics.
.. [5] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
.. [6] Park, D.-H., Hoffmann, H., Pastor, P., Schaal, S. (2008). Movement reproduction and
   obstacle avoidance with dynamic movement primitives and potential fields. IEEE-RAS
   International Conference on Humanoid Robots, 91-98.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dmpkit._validation import positive_int
from dmpkit.experiments.base import Artifact, Claim, ExperimentReport, ProgressCallback, stage
from dmpkit.experiments.poses_arm import (
    ARM_GOAL_SHIFT,
    ARM_GOAL_TURN,
    SITE,
    TICK_BUDGET,
    PoseOnArm,
    arm_replay,
)
from dmpkit.experiments.poses_data import minimum_jerk, obstacle_layouts, pose_demo, wiping_demo
from dmpkit.experiments.poses_figures import (
    plot_arm,
    plot_obstacles,
    plot_periodic,
    plot_reproduction,
)
from dmpkit.experiments.poses_measures import (
    DT,
    N_BASIS,
    TURNS,
    moving_rest,
    new_goal,
    norm_error,
    obstacle_trials,
    periodic,
    reproduction,
)
from dmpkit.experiments.settings import Setting

__all__ = [
    "ARM_GOAL_SHIFT",
    "ARM_GOAL_TURN",
    "DRIFT_DEG",
    "DT",
    "GOAL_DEG",
    "GOAL_MM",
    "NORM_TARGET",
    "N_BASIS",
    "SITE",
    "TICK_BUDGET",
    "TURNS",
    "PoseOnArm",
    "PosesExperiment",
    "arm_replay",
    "minimum_jerk",
    "moving_rest",
    "new_goal",
    "norm_error",
    "obstacle_layouts",
    "obstacle_trials",
    "periodic",
    "plot_arm",
    "plot_obstacles",
    "plot_periodic",
    "plot_reproduction",
    "pose_demo",
    "reproduction",
    "wiping_demo",
]

#: The design targets of these primitives (the paper has no pose primitives to quote).
NORM_TARGET = 1e-12
GOAL_MM, GOAL_DEG = 1.0, 0.1
DRIFT_DEG = 0.1


def _mm_deg(mm: float, deg: float) -> str:
    return f"{mm:.3f} mm, {deg:.4f} deg"


class PosesExperiment:
    """Cartesian pose DMPs, periodic orientation, obstacle avoidance and a pose on the arm.

    Parameters
    ----------
    quick : bool
        Fewer norm-check steps, periodic cycles and obstacle layouts, a shorter video.
    n_layouts : int, optional
        Random obstacle layouts (default 150, quick 25).
    cycles : int, optional
        Periodic cycles of the drift measurement (default 1,000, quick 200).
    arm : bool
        Run part 4 (the MuJoCo arm); without it the section has parts 1-3 only.
    video : bool
        Write the arm's video.
    seed : int
        Seed of the obstacle layouts.
    """

    name = "poses"
    title = "Cartesian pose DMPs: orientation, periodic wiping, obstacles, a pose on the arm"

    settings = (
        Setting("n_layouts", "int", None, "random obstacle layouts", low=1,
                default_text="150 (quick: 25)"),
        Setting("cycles", "int", None, "periodic cycles of the drift measurement", low=2,
                default_text="1000 (quick: 200)"),
        Setting("arm", "bool", True, "run part 4, the pose on the MuJoCo arm"),
        Setting("video", "bool", True, "write the arm's video"),
        Setting("seed", "int", 1, "seed of the obstacle layouts", low=0),
    )
    """What ``dmpkit reproduce poses --set NAME=VALUE`` may change."""
    seeds_setting = None

    def __init__(
        self,
        *,
        quick: bool = False,
        n_layouts: int | None = None,
        cycles: int | None = None,
        arm: bool = True,
        video: bool = True,
        seed: int = 1,
    ) -> None:
        self.quick = bool(quick)
        self.n_layouts = positive_int(25 if quick else 150, "n_layouts") if n_layouts is None \
            else positive_int(n_layouts, "n_layouts")
        self.cycles = (200 if quick else 1000) if cycles is None else positive_int(
            cycles, "cycles", minimum=2)
        self.norm_steps = 2000 if quick else 10_000
        if not isinstance(arm, bool) or not isinstance(video, bool):
            raise TypeError("arm and video must be True or False")
        self.arm = arm
        self.video = video
        if not isinstance(seed, int | np.integer) or isinstance(seed, bool):
            raise TypeError(f"seed must be an int, got {type(seed).__name__}")
        self.seed = int(seed)

    def run(
        self, out_dir: str | Path, *, progress: ProgressCallback | None = None
    ) -> ExperimentReport:
        """Measure the four parts, write the figures and the arm's video."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        stage(progress, "pose reproduction")
        rows = reproduction()
        base = rows[1]["dmp"]
        norm = norm_error(base, self.norm_steps)
        goal = new_goal(base)
        stage(progress, "periodic orientation")
        fixed = periodic(self.cycles)
        moving = moving_rest(fixed["dmp"], cycles=4 if self.quick else 8)
        stage(progress, "obstacle layouts")
        obst = obstacle_trials(self.n_layouts, self.seed)
        arm = None
        if self.arm:
            stage(progress, "the 7-DOF arm at 420 Hz")
            arm = arm_replay(video=out / "poses_arm.mp4" if self.video else None,
                             fps=15.0 if self.quick else 25.0)
            from dmpkit.robot.realtime import busy_core

            stage(progress, "the arm again, beside a busy-loop process on one core")
            with busy_core():
                arm["tick_times_loaded"] = arm_replay()["tick_times"]
        stage(progress, "figures")
        figures = [
            Artifact(plot_reproduction(rows, goal, out / "poses_reproduction.png"),
                     "Left: the 320 deg demonstration's quaternion (dots, given with w >= 0, so "
                     "it jumps to -q where the turn passes 180 deg) and the replay (lines, one "
                     "continuous branch). Right: the 270 deg movement replayed to its own goal "
                     "and to a goal pose 40 deg and 23 cm away, with the tool's axes."),
            Artifact(plot_periodic(fixed, moving, out / "poses_periodic.png"),
                     f"Left: cycle 1 and cycle {fixed['cycles']} of the learned wiping "
                     "orientation (they coincide). Right: the same stroke on a rest pose that "
                     "turns 90 deg about z and moves 20 cm in 2 s."),
            Artifact(plot_obstacles(obst["paths"], out / "poses_obstacles.png"),
                     "Three random layouts: the reach without a term runs through the sphere "
                     "(dashed); the steering-angle and potential-field terms go around it."),
        ]
        videos = []
        if arm is not None:
            figures.append(Artifact(
                plot_arm(arm, out / "poses_arm.png"),
                "The 7-DOF arm replaying a pose movement to a new goal pose (5 cm, 20 deg "
                "away) through IK with orientation at 420 Hz: path, fingertip pose error "
                "against the plan, and tick times against the 2.38 ms budget."))
            if arm["video"] is not None:
                videos.append(Artifact(Path(arm["video"]),
                                       "The arm replaying the pose movement to the new goal."))
        claims = self._claims(rows, norm, goal, fixed, moving, obst, arm)
        numbers = self._numbers(rows, norm, goal, fixed, moving, obst, arm)
        return ExperimentReport(
            name=self.name,
            title=self.title,
            paper_section="beyond the paper: orientation as a pose (Ude et al. 2014), "
                          "obstacle terms (Hoffmann et al. 2009, Park et al. 2008)",
            summary_html=self._summary(obst, arm),
            claims=claims,
            figures=figures,
            videos=videos,
            numbers=numbers,
            synthetic_data=(
                "All data are synthetic, made by this experiment: three pose demonstrations "
                "(a curved 0.4 m reach while the tool turns by 200, 270 or 320 deg about a "
                "drifting axis from a random orientation, quaternions given with w >= 0); a "
                "wiping stroke (figure 8 with +-25 deg tilt and +-40 deg twist, 3 periods); "
                f"{self.n_layouts} random start/goal/sphere layouts (seed {self.seed}); and, "
                "for the arm, the fingertip's pose along a joint-space minimum-jerk movement "
                "of the simulated arm."
            ),
        )

    def _claims(self, rows, norm, goal, fixed, moving, obst, arm) -> list[Claim]:
        repro = "; ".join(f"{r['turn_deg']:.0f} deg: {r['position_error_pct']:.2f} %, "
                          f"{r['orientation_error_deg']:.2f} deg" for r in rows)
        claims = [
            Claim("A demonstration turning beyond 180 deg, given with quaternion sign flips, is "
                  "learned as it turned",
                  "no paper claim (a measurement); design target: turns over 180 deg through "
                  "the double-cover boundary",
                  f"largest error at the demonstration's samples (position % of extent, "
                  f"orientation): {repro}", None,
                  f"{N_BASIS} kernels per DOF, replay at {1000 * DT:.0f} ms; the demonstrations "
                  f"flip sign {', '.join(str(r['sign_flips_in_demo']) for r in rows)} times."),
            Claim("The orientation stays on the unit sphere",
                  f"design target: | |q| - 1 | <= {NORM_TARGET:.0e} over 10,000 steps",
                  f"{norm:.1e} over {self.norm_steps:,} online steps", norm <= NORM_TARGET),
            Claim("A new goal pose is reached at 1.2 times the duration",
                  f"design target: within {GOAL_DEG} deg and {GOAL_MM:.0f} mm",
                  f"{_mm_deg(goal['position_error_mm'], goal['orientation_error_deg'])} at "
                  f"{goal['read_at_s']:.1f} s (goal {goal['goal_turn_deg']:.0f} deg and "
                  f"{goal['goal_shift_mm']:.0f} mm from the demonstrated one, duration "
                  f"{goal['duration_s']:.0f} s)",
                  goal["position_error_mm"] <= GOAL_MM
                  and goal["orientation_error_deg"] <= GOAL_DEG),
            Claim("A periodic orientation repeats without drift",
                  f"design target: orbit drift <= {DRIFT_DEG} deg over 1,000 cycles",
                  f"{fixed['drift_deg']:.1e} deg between cycle 1 and cycle {fixed['cycles']} "
                  f"(reproduction of the stroke {fixed['reproduction_deg']:.3f} deg, "
                  f"{fixed['reproduction_mm']:.2f} mm)",
                  fixed["drift_deg"] <= DRIFT_DEG if fixed["cycles"] >= 1000 else None,
                  "" if fixed["cycles"] >= 1000 else
                  "quick run: fewer cycles than the target's 1,000, so not judged."),
            Claim("The periodic orientation is superposed on a moving rest pose",
                  "no paper claim (a measurement); a design target",
                  f"distance from the fixed-rest stroke carried by the rest pose "
                  f"{moving['carried_error_deg']:.1e} deg; drift relative to the rest between "
                  f"cycle 1 and cycle {moving['cycles']}: {moving['relative_drift_deg']:.1e} deg "
                  f"(the rest turns {moving['rest_turn_deg']:.0f} deg and moves "
                  f"{moving['rest_shift_mm']:.0f} mm in the first 2 s)", None,
                  "The oscillation is a rotation in the world frame applied to the rest "
                  "orientation (q = Exp(r) m(t)), so q m(t)* repeats exactly while the rest "
                  "pose moves."),
        ]
        for name in ("steering angle", "potential field"):
            s = obst["summary"][name]
            claims.append(Claim(
                f"Obstacle avoidance ({name}): the movement never enters the sphere and reaches "
                "the goal within 1 %",
                "design target: every layout (no paper claim)",
                f"{s['success_pct']:.1f} % of {obst['n_layouts']} layouts succeed; "
                f"{s['entered_pct']:.1f} % enter the sphere; median path overhead "
                f"{s['median_overhead_pct']:.1f} % (without a term "
                f"{obst['summary']['none']['entered_pct']:.0f} % enter)",
                s["success_pct"] == 100.0,
                "Neither term guarantees avoidance; a failure of the potential field that never "
                "entered a sphere is a replay not yet within 1 % of the goal after 2 s."))
        if arm is not None:
            from dmpkit.experiments.realtime import real_time_claim

            claims.extend([
                Claim("A CartesianDMP drives the 7-DOF arm to a new goal pose through IK with "
                      "orientation",
                      "no paper claim (a measurement)",
                      "simulated fingertip vs plan: at most "
                      + _mm_deg(arm["max_position_error_mm"], arm["max_orientation_error_deg"])
                      + "; IK at most "
                      + _mm_deg(arm["ik_position_error_mm"], arm["ik_orientation_error_deg"])
                      + "; final vs new goal "
                      + _mm_deg(arm["final_position_error_mm"],
                                arm["final_orientation_error_deg"])
                      + " (the plan itself "
                      + _mm_deg(arm["plan_final_position_error_mm"],
                                arm["plan_final_orientation_error_deg"]) + ")",
                      None,
                      f"Goal {arm['goal_shift_mm']:.0f} mm and {arm['goal_turn_deg']:.0f} deg "
                      f"from the demonstrated one; computed-torque control at "
                      f"{arm['rate_hz']:.0f} Hz, read at 1.2 times the 1.5 s duration. The "
                      "residual at the end is the joint tracking error the movement left "
                      f"({arm['final_joint_error_rad']:.1e} rad, at most "
                      f"{arm['max_joint_error_rad']:.1e} rad), decaying slowly under the "
                      "controller's low-gain PD."),
                real_time_claim(
                    "The arm's computations run in real time at 420 Hz",
                    arm["tick_times"],
                    work="pose step, IK with orientation, Jacobian, inverse dynamics, PD"),
                real_time_claim(
                    "Beside a busy-loop process on one core, the arm's computations run in "
                    "real time at 420 Hz",
                    arm["tick_times_loaded"],
                    work="the same replay, run again while another process keeps one core busy",
                    note="Measured to show what other load does; the rule is the same."),
            ])
        return claims

    def _numbers(self, rows, norm, goal, fixed, moving, obst, arm) -> dict:
        numbers = {
            "reproduction": [{k: r[k] for k in ("turn_deg", "position_error_pct",
                                                 "orientation_error_deg", "sign_flips_in_demo")}
                             for r in rows],
            "norm_error": {"steps": self.norm_steps, "max_abs": norm},
            "new_goal": {k: goal[k] for k in ("goal_turn_deg", "goal_shift_mm", "duration_s",
                                              "read_at_s", "position_error_mm",
                                              "orientation_error_deg", "norm_error")},
            "periodic": {k: fixed[k] for k in ("cycles", "drift_deg", "reproduction_deg",
                                               "reproduction_mm", "norm_error")},
            "moving_rest": {k: moving[k] for k in ("cycles", "carried_error_deg",
                                                   "relative_drift_deg", "rest_turn_deg",
                                                   "rest_shift_mm", "norm_error")},
            "obstacles": {"n_layouts": obst["n_layouts"], **obst["summary"]},
        }
        if arm is not None:
            numbers["arm"] = {k: arm[k] for k in (
                "rate_hz", "ticks", "max_position_error_mm", "max_orientation_error_deg",
                "ik_position_error_mm", "ik_orientation_error_deg",
                "plan_final_position_error_mm", "plan_final_orientation_error_deg",
                "max_joint_error_rad", "final_joint_error_rad", "final_position_error_mm",
                "final_orientation_error_deg", "goal_shift_mm", "goal_turn_deg",
                "tick_times", "tick_times_loaded")}
        return numbers

    def _summary(self, obst, arm) -> str:
        text = (
            "<p>The paper's primitives are per degree of freedom; here a tool's pose is one "
            "primitive: a <code>CartesianDMP</code> learns the position and the goal-relative "
            "rotation vector <code>r = 2 log(q g*)</code> on one phase (Ude et al. 2014, in "
            "Koutras and Doulgeri's formulation), so a turn beyond 180 deg and quaternions given "
            "with either sign are learned as demonstrated. A <code>PeriodicCartesianDMP</code> "
            "learns a wiping stroke around its mean orientation and can ride on a moving rest "
            "pose. The obstacle terms are the steering angle of Hoffmann et al. (2009) and the "
            f"dynamic potential field of Park et al. (2008), on {obst['n_layouts']} random "
            "layouts of a straight minimum-jerk reach past a sphere (1 s movement read at "
            "2 s).</p>"
        )
        if arm is not None:
            text += (
                "<p>On the simulated 7-DOF arm, a pose movement (learned from the fingertip's "
                "pose along a joint-space movement) is replayed to a new goal pose: each "
                "420 Hz tick steps the pose, solves IK with orientation (warm-started), maps "
                "the pose's velocity through the site Jacobian, and the computed-torque "
                "controller tracks the result.</p>"
            )
        return text
