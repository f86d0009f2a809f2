"""The tennis forehand of Schaal's (2006) [1]_ imitation example, a ``dmpkit reproduce`` task.

A synthetic teacher (:mod:`dmpkit.experiments.tennis_teacher`) demonstrates a forehand on the
humanoid; one 10-DOF discrete DMP learns it; for each ball of a grid of contact points and
speeds the swing is re-aimed (:mod:`dmpkit.experiments.tennis_sim`): the predicted crossing of
the hitting plane becomes a joint goal by IK and the contact time sets the temporal scaling.
Every swing runs on the simulated humanoid under computed-torque control at 420 Hz with the ball
in flight; the same balls are played with the teacher's swing unchanged as the baseline.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 2.2, Fig. 3).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dmpkit._validation import as_float_array
from dmpkit.experiments.base import Artifact, Claim, ExperimentReport, ProgressCallback, stage
from dmpkit.experiments.realtime import PAPER, real_time_claim, tick_summary
from dmpkit.experiments.settings import Setting
from dmpkit.experiments.tennis_sim import (
    AIM_JOINTS,
    TennisScene,
    TrialResult,
    compare_designs,
    launch_for,
    measure_trial,
)
from dmpkit.experiments.tennis_teacher import CONTACT_SPEED, KEY_TIMES, SWING_JOINTS
from dmpkit.robot.realtime import RULE

#: Teacher joints whose range in the demonstration is below this (rad) are left out of the shape
#: correlation: their correlation measures the sensor noise, not the swing's shape.
MOVING_RANGE = 0.1


@dataclass
class Trial:
    """One ball: where it crosses, how fast, and what the re-aimed and the baseline swing did."""

    dy: float
    dz: float
    speed: float
    reaimed: TrialResult | None
    refused: str
    baseline: TrialResult


def _grid(values, name: str) -> np.ndarray:
    arr = np.atleast_1d(as_float_array(values, name, ndim=(0, 1)))
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must hold at least one finite value")
    return arr


class TennisExperiment:
    """The forehand taught to the humanoid and re-aimed at new balls.

    Parameters
    ----------
    quick : bool
        A 3 x 2 grid at one ball speed instead of 5 x 3 at three speeds.
    lateral, height : sequences of float, optional
        Offsets (m) of the contact points from the teacher's, sideways (``y``) and in height.
    speeds : sequence of float, optional
        Horizontal ball speeds (m/s).
    reaction_time : float
        Delay between the throw and the swing's start (s).
    seed : int
        Seed of the teacher's sensor noise.
    """

    name = "tennis"
    title = "Imitation learning: a tennis forehand re-aimed at new balls"

    settings = (
        Setting("lateral", "floats", None, "sideways offsets of the contact points (m)",
                default_text="-0.25,-0.125,0,0.125,0.25 (quick: -0.25,0,0.25)"),
        Setting("height", "floats", None, "height offsets of the contact points (m)",
                default_text="-0.15,0,0.15 (quick: -0.15,0.15)"),
        Setting("speeds", "floats", None, "horizontal ball speeds (m/s)", low=0.0,
                open_low=True, default_text="6,7.5,9 (quick: 7.5)"),
        Setting("reaction_time", "float", 0.1, "delay from the throw to the swing's start (s)",
                low=0.0),
        Setting("seed", "int", 0, "seed of the teacher's sensor noise", low=0),
    )
    """What ``dmpkit reproduce tennis --set NAME=VALUE`` may change."""
    seeds_setting = None

    def __init__(
        self,
        *,
        quick: bool = False,
        lateral=None,
        height=None,
        speeds=None,
        reaction_time: float = 0.1,
        seed: int = 0,
    ) -> None:
        if quick:
            default = ((-0.25, 0.0, 0.25), (-0.15, 0.15), (7.5,))
        else:
            default = (np.linspace(-0.25, 0.25, 5), (-0.15, 0.0, 0.15), (6.0, 7.5, 9.0))
        self.lateral = _grid(default[0] if lateral is None else lateral, "lateral")
        self.height = _grid(default[1] if height is None else height, "height")
        self.speeds = _grid(default[2] if speeds is None else speeds, "speeds")
        if np.any(self.speeds <= 0):
            raise ValueError(f"speeds must be positive ball speeds (m/s), got {self.speeds}")
        reaction_time = float(reaction_time)
        if not np.isfinite(reaction_time) or reaction_time < 0:
            raise ValueError(f"reaction_time must be >= 0 s, got {reaction_time}")
        self.reaction_time = reaction_time
        self.seed = int(seed)
        self.quick = bool(quick)

    # ------------------------------------------------------------------ running
    def _trials(self, scene: TennisScene, progress) -> tuple[list[Trial], dict]:
        trials, logs = [], {}
        baseline_plan = scene.demo_swing()
        for speed in self.speeds:
            stage(progress, f"balls at {speed:g} m/s")
            for dz in self.height:
                for dy in self.lateral:
                    ball = launch_for(scene, dy, dz, speed)
                    reaimed, refused = None, ""
                    try:
                        aim = scene.aim(ball)
                    except ValueError as exc:
                        refused = str(exc)
                    else:
                        log = scene.play(aim.plan, ball)
                        reaimed = measure_trial(scene, aim.plan, log)
                        logs[(dy, dz, speed)] = (aim, log)
                    base_log = scene.play(baseline_plan, ball)
                    baseline = measure_trial(scene, baseline_plan, base_log)
                    logs[("baseline", dy, dz, speed)] = base_log
                    trials.append(Trial(dy, dz, float(speed), reaimed, refused, baseline))
        return trials, logs

    def run(
        self, out_dir: str | Path, *, progress: ProgressCallback | None = None
    ) -> ExperimentReport:
        """Teach, learn, re-aim over the grid, simulate every swing, measure, draw."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        stage(progress, "teacher demonstration and learning")
        scene = TennisScene(reaction_time=self.reaction_time, seed=self.seed)
        t_learn = time.perf_counter() - t0
        trials, logs = self._trials(scene, progress)
        t_trials = time.perf_counter() - t0 - t_learn
        stage(progress, "follow-through designs")
        designs = self._designs(scene)
        stage(progress, "figures and video")
        numbers = self._numbers(scene, trials, logs, designs)
        numbers["runtime_s"] = {"learning": t_learn, "trials": t_trials}
        from dmpkit.experiments import tennis_figures as figs

        nominal = self._nominal_key(logs)
        if self.quick:
            video, slow = {"fps": 12.0, "slow_motion": 1.0, "size": 240}, "in real time"
        else:
            video, slow = {"fps": 25.0, "slow_motion": 2.0, "size": 320}, "2x slow motion"
        figures = [
            Artifact(
                figs.plot_joint_angles(scene, logs, nominal, out / "tennis_joints.png"),
                "Fig. 3, joint angles: the teacher's recorded angles (grey, synthetic) and the "
                "robot's measured angles (colour) for the ball nearest the teacher's contact "
                "point and for one far from it, on normalised time.",
            ),
            Artifact(
                figs.plot_racket_paths(scene, logs, out / "tennis_racket.png"),
                "Fig. 3, racket path: the teacher's racket centre (grey) and the robot's for "
                "every re-aimed swing (colour), seen from above and from the front; crosses: "
                "the balls' predicted crossing points.",
            ),
            Artifact(
                figs.render_frames(scene, logs, nominal, out / "tennis_frames.png"),
                "Fig. 3, frames: the teacher's postures (top, rendered on the humanoid) and the "
                "robot's simulated swing at the same normalised times (bottom).",
            ),
            Artifact(
                figs.plot_grid(self, trials, out / "tennis_grid.png"),
                "Contact error over the grid of contact points, re-aimed (top) and the "
                "teacher's swing unchanged (bottom); o hit, x miss, - refused by the limit "
                "check.",
            ),
        ]
        videos = [
            Artifact(
                figs.save_trial_video(
                    scene, *logs[nominal], out / "tennis_swing.mp4", **video
                ),
                "The re-aimed forehand for the ball nearest the teacher's contact point, on the "
                "simulated "
                f"humanoid (computed-torque control at 420 Hz), {slow}.",
            )
        ]
        claims = self._claims(numbers)
        return ExperimentReport(
            name=self.name,
            title=self.title,
            paper_section="section 2.2, Fig. 3",
            summary_html=self._summary(scene, numbers),
            claims=claims,
            figures=figures,
            videos=videos,
            numbers=numbers,
            synthetic_data=(
                "The teacher's demonstration is synthetic (no human forehand recording was "
                "available): four key postures of the right arm and torso, a joint-space guide "
                "through them and a Cartesian racket path made of minimum-jerk segments "
                "(Flash & Hogan 1985), turned into joint angles by inverse kinematics of the "
                "shoulder and elbow, sampled at 200 Hz with Gaussian sensor noise of "
                f"{scene.demo.noise_std:g} rad. The balls are thrown in simulation from a "
                "launcher 8 m in front of the hitting plane."
            ),
        )

    def _nominal_key(self, logs: dict) -> tuple:
        keys = [k for k in logs if k[0] != "baseline"]
        if not keys:
            raise RuntimeError("no re-aimed swing was executed: every ball was refused")
        mid = float(np.median(self.speeds))
        return min(keys, key=lambda k: (abs(k[0]) + abs(k[1]), abs(k[2] - mid)))

    def _designs(self, scene: TennisScene) -> dict:
        rows = {"via-point": [], "chained": []}
        for speed in self.speeds:
            for dz in self.height:
                for dy in self.lateral:
                    try:
                        found = compare_designs(scene, launch_for(scene, dy, dz, speed))
                    except ValueError:
                        continue
                    for d in found:
                        rows[d.design].append(
                            [d.joint_margin, d.torque_ratio, d.acceleration_jump,
                             d.contact_velocity_error]
                        )
        out = {}
        for design, values in rows.items():
            v = np.array(values, float).reshape(-1, 4)
            out[design] = {
                "n": int(v.shape[0]),
                "within_limits": int(np.sum((v[:, 0] >= 0) & (v[:, 1] <= 1.0))),
                "joint_margin_min_rad": float(v[:, 0].min()) if v.size else None,
                "torque_ratio_median": float(np.median(v[:, 1])) if v.size else None,
                "torque_ratio_max": float(v[:, 1].max()) if v.size else None,
                "acceleration_jump_max": float(v[:, 2].max()) if v.size else None,
                "contact_velocity_error_max": float(v[:, 3].max()) if v.size else None,
            }
        return out

    # ------------------------------------------------------------------ numbers and claims
    def _numbers(self, scene: TennisScene, trials: list[Trial], logs: dict, designs) -> dict:
        moving = np.ptp(scene.demo.q_clean, axis=0) >= MOVING_RANGE
        executed = [t.reaimed for t in trials if t.reaimed is not None]
        base = [t.baseline for t in trials]

        def summary(results: list[TrialResult], n_total: int) -> dict:
            hits = [r for r in results if r.hit]
            err = np.array([r.contact_error for r in results])
            timing = np.array([r.timing_error for r in hits])
            directions = np.array([r.direction for r in hits]).reshape(-1, 2)
            speeds = np.array([np.linalg.norm(r.outgoing) for r in hits])
            corr = np.array([r.correlation[moving] for r in results]).reshape(-1, moving.sum())
            return {
                "n_balls": n_total,
                "n_swung": len(results),
                "n_hit": len(hits),
                "hit_rate": len(hits) / n_total if n_total else 0.0,
                "n_touched": sum(r.touched for r in results),
                "contact_error_median_m": float(np.median(err)) if err.size else None,
                "contact_error_hits_median_m": (
                    float(np.median([r.contact_error for r in hits])) if hits else None
                ),
                "contact_error_max_m": float(err.max()) if err.size else None,
                "timing_error_median_abs_s": (
                    float(np.median(np.abs(timing))) if timing.size else None
                ),
                "timing_error_max_abs_s": float(np.abs(timing).max()) if timing.size else None,
                "tracking_error_median_m": (
                    float(np.median([r.tracking_error for r in results])) if results else None
                ),
                "outgoing_azimuth_deg": _spread(directions[:, 0]),
                "outgoing_elevation_deg": _spread(directions[:, 1]),
                "outgoing_speed_m_s": _spread(speeds),
                "joint_margin_min_rad": min((r.joint_margin for r in results), default=None),
                "saturated_ticks_total": int(sum(r.saturated_ticks for r in results)),
                "torque_ratio_max": max((r.torque_ratio for r in results), default=None),
                "correlation_mean_min": float(np.nanmin(corr.mean(axis=1))) if corr.size else None,
                "correlation_mean_median": (
                    float(np.nanmedian(corr.mean(axis=1))) if corr.size else None
                ),
                "correlation_joint_min": float(np.nanmin(corr)) if corr.size else None,
            }

        reaimed_logs = [v[1] for k, v in logs.items() if k[0] != "baseline"]
        tick_cpu = np.concatenate([log.tick_cpu_time for log in reaimed_logs] + [np.zeros(0)])
        tick_wall = np.concatenate([log.tick_time for log in reaimed_logs] + [np.zeros(0)])
        cpu_factor = (float(np.median([log.cpu_real_time_factor for log in reaimed_logs]))
                      if reaimed_logs else None)
        period = scene.controller.period
        per_ball = [
            {
                "dy_m": t.dy,
                "dz_m": t.dz,
                "speed_m_s": t.speed,
                "refused": t.refused,
                "reaimed": None if t.reaimed is None else _trial_numbers(t.reaimed),
                "baseline": _trial_numbers(t.baseline),
            }
            for t in trials
        ]
        demo = scene.demo
        tilt = [
            float(np.degrees(np.arccos(np.clip(aim.normal @ scene.teacher_normal, -1.0, 1.0))))
            for k, (aim, _) in ((k, v) for k, v in logs.items() if k[0] != "baseline")
        ]
        by_speed = {
            f"{speed:g}": {
                "reaimed": float(np.mean([t.reaimed is not None and t.reaimed.hit
                                          for t in trials if t.speed == speed])),
                "baseline": float(np.mean([t.baseline.hit for t in trials if t.speed == speed])),
            }
            for speed in self.speeds
        }
        return {
            "hit_rate_by_speed": by_speed,
            "face_normal_change_deg": _spread(np.array(tilt)),
            "grid": {
                "lateral_m": self.lateral,
                "height_m": self.height,
                "speeds_m_s": self.speeds,
                "reaction_time_s": scene.t_start,
            },
            "teacher": {
                "samples": demo.t.size,
                "rate_hz": 1.0 / float(np.mean(np.diff(demo.t))),
                "duration_s": demo.duration,
                "contact_time_s": demo.contact_time,
                "key_times_s": KEY_TIMES,
                "contact_racket_speed_m_s": CONTACT_SPEED,
                "noise_std_rad": demo.noise_std,
                "ik_error_max_m": float(demo.ik_error.max()),
                "contact_racket_m": scene.teacher_racket,
                "contact_ball_m": scene.nominal_ball,
                "moving_joints": [j for j, m in zip(SWING_JOINTS, moving, strict=True) if m],
            },
            "reaimed": summary(executed, len(trials)),
            "baseline": summary(base, len(trials)),
            "refused": [
                {"dy_m": t.dy, "dz_m": t.dz, "speed_m_s": t.speed, "reason": t.refused}
                for t in trials
                if t.reaimed is None
            ],
            "controller": {
                "period_s": period,
                "ticks": tick_summary(tick_cpu, tick_wall, period) if tick_cpu.size else None,
                "cpu_real_time_factor_median": cpu_factor,
            },
            "follow_through_designs": designs,
            "aim_joints": list(AIM_JOINTS),
            "balls": per_ball,
        }

    def _claims(self, n: dict) -> list[Claim]:
        r, b = n["reaimed"], n["baseline"]
        ctrl = n["controller"]
        d = n["follow_through_designs"]
        err = r["contact_error_median_m"]
        claims = [
            Claim(
                "The learned DMP re-aimed by IK (goal) and temporal scaling (tau) hits new "
                "balls",
                "re-used for different targets and speeds (no figure given)",
                f"{r['n_hit']}/{r['n_balls']} hit ({100 * r['hit_rate']:.0f} %) re-aimed; "
                f"the teacher's swing unchanged hits {b['n_hit']}/{b['n_balls']} "
                f"({100 * b['hit_rate']:.0f} %)",
                r["hit_rate"] >= 0.9,
                f"{len(n['refused'])} ball(s) refused before the swing by the limit check "
                "(counted as misses).",
            ),
            Claim(
                "The racket meets the ball at the face's centre",
                "target: median contact error <= 2 cm",
                "median contact error "
                + ("-" if err is None else f"{100 * err:.2f} cm")
                + f" re-aimed (baseline {_cm(b['contact_error_median_m'])}), timing error "
                f"median {_ms(r['timing_error_median_abs_s'])}",
                None if err is None else err <= 0.02,
                "Contact error: distance on the face from its centre to the first contact "
                "point; for a miss, the closest approach of the ball's centre to the racket "
                "centre.",
            ),
            Claim(
                "Every executed swing stays within the joint and torque limits",
                "swings within the robot's limits",
                f"smallest joint-limit margin {_rad(r['joint_margin_min_rad'])}, "
                f"{r['saturated_ticks_total']} saturated controller ticks, largest torque "
                f"{_pct(r['torque_ratio_max'])} of its limit",
                None if r["joint_margin_min_rad"] is None else (
                    r["joint_margin_min_rad"] >= 0 and r["saturated_ticks_total"] == 0
                ),
            ),
            Claim(
                "The re-aimed swing keeps the teacher's joint-angle shape",
                "target: correlation >= 0.95 after time normalisation",
                f"correlation (mean over the {len(n['teacher']['moving_joints'])} moving "
                f"joints) at least {_num(r['correlation_mean_min'])}, median "
                f"{_num(r['correlation_mean_median'])}; lowest single joint "
                f"{_num(r['correlation_joint_min'])}",
                None if r["correlation_mean_min"] is None else r["correlation_mean_min"] >= 0.95,
                "Joints that move less than 0.1 rad in the demonstration are left out.",
            ),
            real_time_claim(
                "The servo loop runs in real time at 420 Hz",
                ctrl["ticks"],
                work="the swing's DMP step, the trigger callback, inverse dynamics, PD; every "
                "tick of every re-aimed trial",
                note=f"The whole simulation (physics at 2 kHz included) runs "
                f"{ctrl['cpu_real_time_factor_median']:.1f}x faster than real time per CPU "
                "second (median over the trials).",
            ) if ctrl["ticks"] is not None else Claim(
                "The servo loop runs in real time at 420 Hz", PAPER,
                "no trial was executed", None, RULE),
            Claim(
                "The hit ball leaves forwards",
                "a forehand returns the ball (no figure given)",
                _direction(r),
                None,
                "Azimuth from the forward direction towards the robot's left, elevation above "
                "the horizontal, mean and standard deviation over the re-aimed hits; the face "
                "is frictionless, so the ball leaves along the face normal and the racket's "
                "velocity.",
            ),
            Claim(
                "Follow-through design: one DMP with a via-point at contact rather than two "
                "chained DMPs",
                "follow-through continues past the contact as learned",
                f"via-point: {d['via-point']['within_limits']}/{d['via-point']['n']} plans "
                "within limits, largest acceleration jump "
                f"{_num(d['via-point']['acceleration_jump_max'], 0)} rad/s^2, joint velocity "
                f"at contact within {_num(d['via-point']['contact_velocity_error_max'], 2)} "
                f"rad/s of the teacher's; chained: {d['chained']['within_limits']}/"
                f"{d['chained']['n']}, jump {_num(d['chained']['acceleration_jump_max'], 0)} "
                f"rad/s^2 at the junction (torque up to {_pct(d['chained']['torque_ratio_max'])}"
                " of a limit), velocity within "
                f"{_num(d['chained']['contact_velocity_error_max'], 2)} rad/s",
                None,
                "Measured on the plans (inverse dynamics of the planned swing), no simulation.",
            ),
        ]
        return claims

    def _summary(self, scene: TennisScene, n: dict) -> str:
        g = n["grid"]
        tilt = _num(n["face_normal_change_deg"] and n["face_normal_change_deg"]["max"], 0)
        speeds = ", ".join(f"{v:g}" for v in g["speeds_m_s"])
        paragraphs = [
            "A synthetic teacher demonstrates a forehand on the humanoid (right arm and torso, "
            "10 joints); one 10-DOF discrete DMP learns it from the recorded angles (with "
            "sensor noise) and their smoothed derivatives, the fit weighing the two per joint "
            "by generalised cross-validation (forcing_weight='gcv'). With the library's fixed "
            "default weight the replay follows the sensor noise of the angles, with "
            "accelerations up to six times the smoothed teacher's.",
            "For each new ball the robot predicts where and when the ball crosses the hitting "
            "plane (a parabola from the ball's initial state) and places the racket centre so "
            "the ball meets the face's centre. IK of torso, shoulder and elbow turns that point "
            "into a joint goal (the wrist keeps the teacher's contact angles, so the face turns "
            f"only with the arm, by {tilt} degrees at most), and the DMP's duration is set so "
            "the contact falls at the predicted time.",
            "The DMP's goal is placed so the swing passes that joint goal at contact and then "
            "follows through as learned. The swing is affine in the goal, so one extra "
            "rollout gives the goal exactly, and the same relation tells which contact "
            "postures keep the whole swing 0.02 rad inside the joint limits: the IK searches "
            "only those. A plan that would still leave the limits, or need more than 90 % of "
            "a torque limit (inverse dynamics of the plan), is refused before the swing.",
            f"Each swing starts from the ready posture {1000 * g['reaction_time_s']:.0f} ms "
            "after the throw and runs on the simulated humanoid under computed-torque control "
            "at 420 Hz with the ball in flight (MuJoCo, 0.5 ms step, coefficient of "
            f"restitution 0.75). Grid: {len(g['lateral_m'])} x {len(g['height_m'])} contact "
            f"points, {len(g['speeds_m_s'])} ball speed(s) ({speeds} m/s). Baseline: the same "
            "balls played with the teacher's swing unchanged (its goal and duration).",
        ]
        return "".join(f"<p>{p}</p>" for p in paragraphs)


def _spread(values: np.ndarray) -> dict | None:
    values = np.asarray(values, float)
    if values.size == 0:
        return None
    return {"mean": float(values.mean()), "std": float(values.std()),
            "min": float(values.min()), "max": float(values.max())}


def _trial_numbers(r: TrialResult) -> dict:
    return {
        "hit": r.hit,
        "touched": r.touched,
        "contact_error_m": r.contact_error,
        "timing_error_s": r.timing_error,
        "tracking_error_m": r.tracking_error,
        "outgoing_m_s": r.outgoing,
        "joint_margin_rad": r.joint_margin,
        "saturated_ticks": r.saturated_ticks,
        "torque_ratio": r.torque_ratio,
        "correlation": r.correlation,
    }


def _direction(r: dict) -> str:
    az, el, sp = r["outgoing_azimuth_deg"], r["outgoing_elevation_deg"], r["outgoing_speed_m_s"]
    if az is None:
        return "no hit"
    return (
        f"azimuth {az['mean']:.0f} +- {az['std']:.0f} deg, elevation {el['mean']:.0f} +- "
        f"{el['std']:.0f} deg, speed {sp['mean']:.1f} +- {sp['std']:.1f} m/s"
    )


def _num(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _cm(value) -> str:
    return "-" if value is None else f"{100 * value:.1f} cm"


def _ms(value) -> str:
    return "-" if value is None else f"{1000 * value:.1f} ms"


def _rad(value) -> str:
    return "-" if value is None else f"{value:.3f} rad"


def _pct(value) -> str:
    return "-" if value is None else f"{100 * value:.0f} %"
