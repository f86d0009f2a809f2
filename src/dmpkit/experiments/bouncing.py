"""Ball bouncing on a racket as a task of ``dmpkit reproduce`` (Schaal 2006 [1]_, figure 4).

Four parts, each measured against the theory of :mod:`dmpkit.experiments.impact_map`; this
module runs them and writes the report, the parts live in their own modules:

1. **Stability, theory against simulation.** The racket acceleration at impact ``a*`` is swept
   across and beyond the predicted stable band ``-2 g (1 + alpha^2) / (1 + alpha)^2 < a* < 0``,
   for normal and reduced gravity, on the exact impact map and on a vertical-only MuJoCo ball and
   racket (:mod:`dmpkit.experiments.bouncing_vertical`). An orbit counts as stable when a small
   kick decays and the bouncing stays on the designed period-1 orbit for 100 bounces; the
   boundary is found by bisection and set beside the prediction, and the convergence rate
   identified from the response to kicks is set beside the eigenvalue modulus
   (:mod:`dmpkit.experiments.bouncing_stability`).
2. **The three strategies** (:mod:`dmpkit.experiments.racket_strategies`) under the same
   perturbations: ball-speed noise, a push, a wrong restitution in the controller
   (:mod:`dmpkit.experiments.bouncing_studies`).
3. **Amplitude changes** by re-parameterising only the oscillator (its amplitude ``r``, or ``r``
   and the period for a new height): the new apex against the prediction (also
   :mod:`dmpkit.experiments.bouncing_studies`).
4. **The arm** (:mod:`dmpkit.experiments.bouncing_arm`): the 7-DOF arm with a racket in MuJoCo,
   joint-space oscillation from a rhythmic DMP, rest posture following the ball, at 420 Hz.

The stability analysis of the impact map and the negative racket acceleration at impact follow
Schaal, Sternad and Atkeson [2]_ and Sternad et al. [3]_.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
.. [2] S. Schaal, D. Sternad and C. G. Atkeson, "One-handed juggling: a dynamical approach to a
   rhythmic movement task," *Journal of Motor Behavior* 28(2), 1996, pp. 165-183.
.. [3] D. Sternad, M. Duarte, H. Katsumata and S. Schaal, "Bouncing a ball: tuning into dynamic
   stability," *Journal of Experimental Psychology: Human Perception and Performance* 27(5),
   2001, pp. 1163-1184.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from dmpkit._validation import positive_float, positive_int
from dmpkit.experiments.base import Artifact, Claim, ExperimentReport, ProgressCallback, stage
from dmpkit.experiments.bouncing_stability import (
    SweepPoint,
    bifurcation_data,
    bisect_boundary,
    classify,
    exact_boundaries,
    exact_sweep,
    impact_phase_error,
    mujoco_stability,
)
from dmpkit.experiments.bouncing_studies import amplitude_changes, compare_strategies
from dmpkit.experiments.impact_map import (
    design_sine,
    gravity,
    maximal_stability_band,
    restitution,
    stable_band,
)
from dmpkit.experiments.settings import Setting

#: The stability study's functions, kept importable from this module.
__all__ = [
    "BOUNDARY_TOLERANCE",
    "RATE_TOLERANCE",
    "BouncingExperiment",
    "SweepPoint",
    "amplitude_changes",
    "arm_summary",
    "bifurcation_data",
    "bisect_boundary",
    "classify",
    "compare_strategies",
    "exact_boundaries",
    "exact_sweep",
    "impact_phase_error",
    "mujoco_stability",
]

#: Relative tolerance of the measured boundary (issue: within 5 %) and of the rate (10 %).
BOUNDARY_TOLERANCE = 0.05
RATE_TOLERANCE = 0.10


def _orbit_numbers(walk) -> dict | None:
    """Return the numbers of a :func:`simulated_upper_bound` walk for ``results.json``."""
    if walk is None:
        return None
    last = walk["last"]
    return {
        "design_bracket": walk["bracket"],
        "a_mid": last.a_mid if last else None,
        "a_onset": last.a_onset if last else None,
        "spectral_radius": last.spectral_radius if last else None,
        "path": walk["path"],
    }


def _upper_bound_claim(cond: str, exact: dict, sim: dict, predicted_lower: float) -> Claim:
    """Return the claim on the upper bound a* < 0: exact map, and MuJoCo's own orbit followed."""
    tolerance = BOUNDARY_TOLERANCE * abs(predicted_lower)
    kicked = sim.get("upper_measured", math.nan)
    walk = sim.get("upper_orbit")
    last = walk["last"] if walk else None
    exact_ok = abs(exact["upper"]) < tolerance
    if last is None:
        measured = f"exact map {exact['upper']:+.2f} m/s²; MuJoCo not run (quick)"
        holds = bool(exact_ok) if walk is None else False
    else:
        measured = (
            f"exact map {exact['upper']:+.2f} m/s²; MuJoCo, its own orbit followed: stable up "
            f"to a* = {last.a_mid:+.2f} m/s² at mid-contact ({last.a_onset:+.2f} at contact "
            f"onset), largest |λ| {last.spectral_radius:.2f} there, no period-1 orbit past it; "
            f"kicked runs started on the designed orbit: lost from {kicked:+.2f} m/s²"
        )
        holds = bool(exact_ok and abs(last.a_mid) < tolerance)
    speeds = sim.get("alpha_vs_speed") or []
    offset_text = ""
    if last is not None:
        des = design_sine(exact["height"], walk["bracket"][0], g=exact["g"],
                          alpha=sim["alpha"])
        shift = (last.t_onset - des.impact_time) * des.omega
        offset_text = f", {(shift + math.pi) % (2 * math.pi) - math.pi:+.2f} rad at the bound"
    alpha_text = ", ".join(f"{a:.3f} at {v:.1f} m/s" for v, a in speeds)
    return Claim(
        f"Upper bound a* < 0 ({cond} gravity)",
        "0 m/s² (an eigenvalue crosses +1)",
        measured,
        holds,
        "Tolerance: 5 % of the band's width. Exact map: bisection with the 100-bounce criterion "
        "(past 0 a kick sends the ball to the sine's other, accelerating, period-1 orbit; the "
        "0.02 rad phase tolerance resolves the bound to about 0.1 m/s²). MuJoCo: the period-1 "
        "orbit of the simulator's own return map, found by Newton's method and its Jacobian by "
        "finite differences, followed as the designed a* rises; its largest eigenvalue "
        "modulus tends to 1 and the orbit ends (a fold) where the racket acceleration at the "
        "middle of the 8 ms contact reaches 0, the theory's bound. The bisection of kicked runs "
        "started on the designed orbit stops earlier because the soft contact moves MuJoCo's "
        f"orbit away from the design ({sim['phase_offset']:+.2f} rad in impact phase at "
        f"a* = -g/2{offset_text}); near the bound the orbit's basin (bounded by the "
        "accelerating orbit it merges with) shrinks below that offset and below the "
        "per-bounce scatter of the time-stepped contact (speed after impact "
        f"{100 * sim.get('speed_scatter', math.nan):.1f} % SD on the settled orbit). Drop-test "
        f"restitution against impact speed: {alpha_text or 'not run (quick)'}; a speed-dependent "
        "restitution changes how the outgoing speed depends on the incoming one, not on the "
        "impact time, so it cannot move the +1 crossing, which needs that dependence on time "
        "to vanish.",
    )


def arm_summary(run, design) -> dict:
    """Bounces, apex, acceleration at impact and tick times of an arm run (see ``bouncing_arm``)."""
    from dmpkit.experiments.bouncing_arm import arm_summary as summary

    return summary(run, design)


class BouncingExperiment:
    """Ball bouncing: the impact map's stability band against simulation, and more.

    Also the three strategies, amplitude changes, and the 7-DOF arm with a racket.

    Parameters
    ----------
    quick : bool
        A shorter version for CI (under ~20 s): coarser sweeps, fewer bisection steps, the
        MuJoCo sweep and upper bound left out, 8 s of arm bouncing instead of 110 s.
    alpha : float
        Coefficient of restitution of the exact map and the strategies (0.5).
    g_reduced : float
        The reduced gravity condition as a fraction of 9.81 m/s^2 (0.6).
    height : float
        Bounce height above the impact point in the stability study (m).
    arm_duration : float, optional
        Seconds of arm bouncing with tracking (default 110, quick 8).
    seed : int
        Seed of the ball-speed noise.
    """

    name = "bouncing"
    title = "Ball bouncing on a racket: dynamic stability, three strategies, the arm"

    settings = (
        Setting("alpha", "float", 0.5, "coefficient of restitution of the exact map and the "
                "strategy and amplitude studies (the MuJoCo contacts keep their own)", low=0.0,
                high=1.0, open_low=True, open_high=True),
        Setting("g_reduced", "float", 0.6, "reduced gravity as a fraction of 9.81 m/s^2",
                low=0.0, high=1.0, open_low=True, open_high=True),
        Setting("height", "float", 0.2, "bounce height above the impact point (m)", low=0.0,
                open_low=True),
        Setting("arm_duration", "float", None, "seconds of arm bouncing with tracking",
                low=0.0, open_low=True, default_text="110 (quick: 8)"),
        Setting("seed", "int", 0, "seed of the ball-speed noise", low=0),
    )
    """What ``dmpkit reproduce bouncing --set NAME=VALUE`` may change."""
    seeds_setting = None

    def __init__(
        self,
        *,
        quick: bool = False,
        alpha: float = 0.5,
        g_reduced: float = 0.6,
        height: float = 0.2,
        arm_duration: float | None = None,
        seed: int = 0,
    ) -> None:
        self.quick = bool(quick)
        self.alpha = restitution(alpha)
        frac = positive_float(g_reduced, "g_reduced")
        if not frac < 1.0:
            raise ValueError(f"g_reduced must be a fraction of normal gravity below 1, got {frac}")
        self.g_reduced = frac
        self.gravities = {"normal": 9.81, "reduced": gravity(9.81 * frac)}
        self.height = positive_float(height, "height")
        default = 8.0 if self.quick else 110.0
        self.arm_duration = default if arm_duration is None else positive_float(
            arm_duration, "arm_duration")
        self.seed = positive_int(seed, "seed", minimum=0)

    def run(
        self, out_dir: str | Path, *, progress: ProgressCallback | None = None
    ) -> ExperimentReport:
        """Run every part, write the figures and the video into ``out_dir``."""
        from dmpkit.experiments import bouncing_figures as figs

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        quick = self.quick
        timings = {}
        numbers: dict = {"alpha": self.alpha, "gravity": self.gravities, "height_m": self.height}
        claims: list[Claim] = []

        exact, sim = self._stability(progress, claims, numbers, timings)
        strat = self._strategies(progress, claims, numbers, timings)
        amp_traces = self._amplitude(progress, claims, numbers, timings)
        tracked, open_loop, on, alpha_arm, arm_design = self._arm(
            progress, claims, numbers, timings)

        # figures and video ------------------------------------------------------------------
        stage(progress, "figures and video")
        t0 = time.perf_counter()
        figures = [
            Artifact(figs.plot_stability(exact, sim, out / "bouncing_stability.png"),
                     "Convergence rate per bounce against a*: predicted |λ|max (line), "
                     "identified from kicks on the exact map (dots) and in MuJoCo (squares), "
                     "and of MuJoCo's own period-1 orbit (Newton, crosses) at its mid-contact "
                     "a* up to where that orbit ends (red dashed line); "
                     "shaded: stable band (light) and band of maximal stability (dark); "
                     "vertical lines: measured boundaries."),
            Artifact(figs.plot_bifurcation(exact, out / "bouncing_bifurcation.png"),
                     "Ball speed after impact over the last 40 of many bounces against a* "
                     "(exact map): one branch inside the band, period doubling past the lower "
                     "bound, then chaos and loss; past 0 the designed orbit is not kept."),
            Artifact(figs.plot_strategy_histogram(strat, out / "bouncing_strategies.png"),
                     "Racket acceleration at impact per strategy under ball-speed noise "
                     "(after Fig. 4 of the paper)."),
            Artifact(figs.plot_push(strat, out / "bouncing_push.png"),
                     "Apex height after a +15 % push, per strategy."),
            Artifact(figs.plot_amplitude(amp_traces, out / "bouncing_amplitude.png"),
                     "Apex height when only the oscillator is re-parameterised at t = 10 s "
                     "(dashed: predicted new apex)."),
            Artifact(figs.plot_arm(tracked, open_loop, on, out / "bouncing_arm.png"),
                     "The arm: apex of every bounce with and without rest-position tracking, "
                     "the ball's and racket's horizontal paths, and tick times against the "
                     "budget."),
        ]
        videos = [Artifact(figs.arm_video(tracked, out / "bouncing_arm",
                                          seconds=2.0 if quick else 8.0,
                                          fps=8.0 if quick else 10.0,
                                          size=(320, 240)),
                           "The arm bouncing the ball with rest-position tracking.")]
        timings["figures_s"] = time.perf_counter() - t0
        numbers["timings_s"] = timings
        summary = (
            "<p>Vertical ball bouncing: the exact impact map (impact times by root finding), "
            "its period-1 orbits and Jacobian, against a vertical-only MuJoCo ball and racket "
            "whose soft contact has a drop-test restitution. The racket is a sine designed "
            "for a bounce of "
            f"{self.height:g} m and a chosen acceleration at impact a*. Gravity "
            f"{self.gravities['normal']:g} and {self.gravities['reduced']:.2f} m/s² (the "
            "paper's two conditions; the reduced value is our choice, 0.6 g). Then the three "
            "strategies of the paper on the exact map, amplitude changes of the oscillator, "
            "and the 7-DOF arm: a joint-space rhythmic DMP for the up-down movement, a "
            "discrete DMP moving the Cartesian rest pose under the ball, computed-torque "
            f"control at 420 Hz. Arm: α = {alpha_arm:.3f} by drop test, racket amplitude "
            f"{1e3 * arm_design.amplitude:.0f} mm, designed a* = {arm_design.a_star:.2f} m/s²."
            "</p>"
        )
        return ExperimentReport(
            name=self.name,
            title=self.title,
            paper_section="section 3.1, Fig. 4",
            summary_html=summary,
            claims=claims,
            figures=figures,
            videos=videos,
            numbers=numbers,
            synthetic_data=(
                "The racket oscillations are learned from synthetic demonstrations: one period "
                "of the designed sine (and, for the arm, that sine mapped to three joints). "
                "The ball-speed noise is Gaussian, 3 % of the orbit speed per bounce."
            ),
        )


    def _stability(self, progress, claims: list[Claim], numbers: dict, timings: dict):
        """Run part 1 (stable band: exact map and MuJoCo); return both results."""
        from dmpkit.experiments.bouncing_vertical import VerticalSetup
        quick = self.quick
        # 1. theory against the exact map and MuJoCo ----------------------------------------
        stage(progress, "stability: exact map")
        t0 = time.perf_counter()
        exact = {}
        n_sweep = 13 if quick else 41
        for cond, g in self.gravities.items():
            lower, _ = stable_band(g, self.alpha)
            a_values = np.linspace(1.5 * lower, -0.3 * lower, n_sweep)
            sweep = exact_sweep(g, self.alpha, self.height, a_values, 100, 0.01)
            lo, hi = exact_boundaries(g, self.alpha, self.height, 100, 0.01, 7 if quick else 12)
            bif_a = np.linspace(1.6 * lower, -0.2 * lower, 40 if quick else 160)
            bif = bifurcation_data(g, self.alpha, self.height, bif_a, 150 if quick else 400, 40)
            exact[cond] = {"g": g, "alpha": self.alpha, "height": self.height, "sweep": sweep,
                           "lower": lo, "upper": hi,
                           "band": stable_band(g, self.alpha),
                           "maximal": maximal_stability_band(g, self.alpha),
                           "bif_a": bif_a, "bif": bif}
        timings["exact_map_s"] = time.perf_counter() - t0

        stage(progress, "stability: MuJoCo vertical ball and racket")
        t0 = time.perf_counter()
        setup = VerticalSetup()
        sim = {}
        for cond, g in self.gravities.items():
            sim[cond] = mujoco_stability(setup, g, self.height, 40 if quick else 100, 0.05,
                                         3 if quick else 6, quick)
        timings["mujoco_vertical_s"] = time.perf_counter() - t0

        for cond, g in self.gravities.items():
            e, s = exact[cond], sim[cond]
            pred = e["band"][0]
            pred_sim = stable_band(g, s["alpha"])[0]
            err_exact = abs(e["lower"] / pred - 1)
            sim_lower = s["lower_measured"]
            err_sim = abs(sim_lower / pred_sim - 1) if math.isfinite(sim_lower) else math.nan
            claims.append(Claim(
                f"Stable bouncing needs a decelerating racket: lower bound ({cond} gravity, "
                f"g = {g:.2f} m/s²)",
                f"−2g(1+α²)/(1+α)² = {pred:.2f} m/s² (α = {self.alpha:g}); "
                f"{pred_sim:.2f} m/s² for the MuJoCo contact (α = {s['alpha']:.3f}, drop test)",
                f"exact map {e['lower']:.2f} m/s² ({100 * err_exact:.1f} %); MuJoCo "
                f"{sim_lower:.2f} m/s² ({100 * err_sim:.1f} %)",
                bool(err_exact < BOUNDARY_TOLERANCE and err_sim < BOUNDARY_TOLERANCE),
                "Boundary by bisection on a*: the most negative a* at which a kick decays and "
                "the ball stays on the designed period-1 orbit for 100 bounces. MuJoCo's a* is "
                "the racket acceleration measured at contact onset on the settled orbit (its "
                "soft contact moves the orbit by a few ms from the design).",
            ))
            claims.append(_upper_bound_claim(cond, e, s, pred))
            rates = [p for p in e["sweep"] if math.isfinite(p.rate_measured)]
            worst = max(abs(p.rate_measured / p.rate_predicted - 1) for p in rates)
            claims.append(Claim(
                f"Convergence after a kick at the rate of the eigenvalue modulus ({cond}, "
                "exact map)",
                "|λ|max of the Jacobian at the orbit",
                f"worst difference {100 * worst:.1f} % over {len(rates)} stable a* from "
                f"{min(p.a_design for p in rates):.1f} to {max(p.a_design for p in rates):.1f}"
                " m/s²",
                bool(worst < RATE_TOLERANCE),
                "Rate identified by a least-squares fit of r(n+1) = M r(n) to the orbit "
                "residuals after ±1 % kicks (its spectral radius).",
            ))
            srates = [p for p in s["rates"] if math.isfinite(p.rate_measured)]
            sworst = max((abs(p.rate_measured / p.rate_predicted - 1) for p in srates),
                         default=math.nan)
            stiff = [p for p in s.get("rates_stiff", []) if math.isfinite(p.rate_measured)]
            stiff_worst = max((abs(p.rate_measured / p.rate_predicted - 1) for p in stiff),
                              default=math.nan)

            def listing(points):
                return ", ".join(f"a* {p.a_measured:.1f}: {p.rate_measured:.3f} vs "
                                 f"{p.rate_predicted:.3f}" for p in points)

            claims.append(Claim(
                f"Convergence after a kick at the rate of the eigenvalue modulus ({cond}, "
                "MuJoCo)",
                "|λ|max at the measured a* and the drop-test α",
                f"8 ms contact: {listing(srates)} (worst {100 * sworst:.0f} %)"
                + (f"; 2 ms contact: {listing(stiff)} (worst {100 * stiff_worst:.0f} %)"
                   if stiff else ""),
                bool(stiff and stiff_worst < RATE_TOLERANCE),
                "Identified as on the exact map, from four kicks (±2 %, ±4 %). The default "
                "soft contact lasts 8 ms, 2 % of a period; over it the racket's acceleration "
                "changes (its jerk is -ω² times its velocity, about -150 m/s³), which enters "
                "the map's Jacobian and moves det J, and so the rate, away from α². With a "
                "contact four times stiffer (2 ms, 10 µs steps) the rate approaches the "
                "prediction; the boundary, which needs no rate, agrees with either contact."
                if stiff else "Quick run: only the default contact.",
            ))
        numbers["stability"] = {
            cond: {
                "predicted_lower": exact[cond]["band"][0],
                "maximal_band": exact[cond]["maximal"],
                "exact_lower": exact[cond]["lower"],
                "exact_upper": exact[cond]["upper"],
                "exact_sweep": [
                    {"a": p.a_design, "outcome": p.outcome, "rate_pred": p.rate_predicted,
                     "rate_meas": p.rate_measured} for p in exact[cond]["sweep"]
                ],
                "mujoco": {
                    "alpha_drop_test": sim[cond]["alpha"],
                    "predicted_lower": stable_band(self.gravities[cond], sim[cond]["alpha"])[0],
                    "lower_measured": sim[cond]["lower_measured"],
                    "lower_design_bracket": sim[cond]["lower_design_bracket"],
                    "upper_measured_kicked_from_design": sim[cond].get("upper_measured"),
                    "upper_orbit": _orbit_numbers(sim[cond].get("upper_orbit")),
                    "alpha_vs_impact_speed": sim[cond].get("alpha_vs_speed"),
                    "phase_offset_rad": sim[cond]["phase_offset"],
                    "sweep": [{"a_design": p.a_design, "a_measured": p.a_measured,
                               "outcome": p.outcome} for p in sim[cond]["sweep"]],
                    "rates": [{"a_measured": p.a_measured, "rate_pred": p.rate_predicted,
                               "rate_meas": p.rate_measured} for p in sim[cond]["rates"]],
                    "alpha_stiff_contact": sim[cond].get("alpha_stiff"),
                    "rates_stiff_contact": [
                        {"a_measured": p.a_measured, "rate_pred": p.rate_predicted,
                         "rate_meas": p.rate_measured}
                        for p in sim[cond].get("rates_stiff", [])
                    ],
                },
            }
            for cond in self.gravities
        }
        past = {cond: sorted({p.outcome for p in exact[cond]["sweep"]
                              if p.a_design < exact[cond]["band"][0]}) for cond in exact}
        above = {cond: sorted({p.outcome for p in exact[cond]["sweep"] if p.a_design > 0})
                 for cond in exact}
        numbers["past_bounds"] = {"below_lower": past, "above_upper": above}
        claims.append(Claim(
            "What happens past each bound",
            "below: period doubling; above: the orbit is unstable",
            "exact map below the lower bound: " + "; ".join(
                f"{c}: {', '.join(v)}" for c, v in past.items()) + ". Above 0: " + "; ".join(
                f"{c}: {', '.join(v)}" for c, v in above.items()),
            bool(all("period-2" in v for v in past.values())
                 and all(v and "stable" not in v for v in above.values())),
            "See the bifurcation diagram: period 2, then a cascade, then the ball is lost "
            "(its apex exceeds six times the height or it stays on the racket).",
        ))

        return exact, sim

    def _strategies(self, progress, claims: list[Claim], numbers: dict, timings: dict):
        """Run part 2 (the three strategies); return their results."""
        quick = self.quick
        # 2. strategies ----------------------------------------------------------------------
        stage(progress, "strategies")
        t0 = time.perf_counter()
        g = self.gravities["normal"]
        _s_design, strat = compare_strategies(g, self.alpha, 0.3, 100 if quick else 200,
                                             self.seed)
        timings["strategies_s"] = time.perf_counter() - t0
        signs = {name: float(np.median(r["noise_accel"])) for name, r in strat.items()}
        claims.append(Claim(
            "The three strategies differ in the racket acceleration at impact",
            "oscillator a* < 0; constant velocity a* = 0; mirror law a* > 0 (Fig. 4: humans "
            "hit with a* < 0)",
            ", ".join(f"{n}: median {v:+.2f} m/s²" for n, v in signs.items()),
            bool(signs["oscillator"] < -0.5 and abs(signs["constant velocity"]) < 1e-6
                 and signs["mirror law"] > 0.5),
            "Under 3 % ball-speed noise per bounce; the feedback strategies are given the "
            "ball's true state after each impact (perfect perception), the oscillator "
            "nothing.",
        ))
        claims.append(Claim(
            "Open-loop oscillation bounces stably without seeing the ball",
            "dynamically stable, open loop",
            ", ".join(
                f"{n}: {r['noise_bounces']} bounces, apex SD {r['noise_apex_sd_mm']:.1f} mm, "
                f"push recovery {r['push_recovery_s']:.2f} s" for n, r in strat.items()),
            bool(not strat["oscillator"]["noise_lost"]
                 and math.isfinite(strat["oscillator"]["push_recovery_s"])),
            "Recovery: time after a +15 % kick until every apex stays within 2 % of the height "
            "of the steady apex. The feedback strategies correct within a bounce or two with "
            "perfect perception; the oscillator needs no perception at all.",
        ))
        wrong = []
        for n, r in strat.items():
            for key in sorted(k for k in r if k.endswith("_bounces") and k.startswith("alpha")):
                a_hat = key.split("_")[2]
                err = r[key.replace("_bounces", "_apex_error_mm")]
                wrong.append(f"{n}, α̂ = {a_hat}: {r[key]} bounces"
                             + (f", apex off by {err:+.0f} mm" if math.isfinite(err) else ""))
        claims.append(Claim(
            "A wrong restitution in the controller",
            "(not reported in the paper)",
            "; ".join(wrong),
            None,
            f"True α = {self.alpha:g}, the controllers assume 0.8 α and 1.2 α. The oscillator's "
            "period fixes the bounce height, so it keeps its height while an orbit exists; with "
            "α overestimated the designed racket is too slow for the real ball at this a* and no "
            "orbit exists. The feedback strategies keep bouncing with a biased height.",
        ))
        numbers["strategies"] = {
            n: {k: v for k, v in r.items() if k not in ("noise_accel", "push_apex", "push_t")}
            | {"accel_at_impact_median": float(np.median(r["noise_accel"]))}
            for n, r in strat.items()
        }

        return strat

    def _amplitude(self, progress, claims: list[Claim], numbers: dict, timings: dict):
        """Run part 3 (amplitude changes of the oscillator); return the traces."""
        quick = self.quick
        g = self.gravities["normal"]
        # 3. amplitude -----------------------------------------------------------------------
        stage(progress, "amplitude changes")
        t0 = time.perf_counter()
        _a_design, amp_rows, amp_traces = amplitude_changes(
            g, self.alpha, 0.3, (0.95, 1.1, 1.25), 0.4, 10.0, 10.0 if quick else 25.0)
        timings["amplitude_s"] = time.perf_counter() - t0
        amp_err = max(abs(r["apex_measured_m"] - r["apex_predicted_m"]) for r in amp_rows)
        claims.append(Claim(
            "Amplitude changes by re-parameterising only the oscillator",
            "new apex as the orbit of the re-parameterised oscillation predicts",
            "; ".join(f"{r['factor']}: {r['apex_measured_m']:.3f} m vs {r['apex_predicted_m']:.3f}"
                      f" m" for r in amp_rows),
            bool(amp_err < 0.005),
            "With the period fixed the bounce height above the impact point is g T²/8, so a new "
            "r moves the impact point (and a*); a new height needs r and the period, from the "
            "design recipe. Exact map on the rhythmic DMP's racket.",
        ))
        numbers["amplitude"] = amp_rows

        return amp_traces

    def _arm(self, progress, claims: list[Claim], numbers: dict, timings: dict):
        """Run part 4 (the arm with and without tracking); return its runs and design."""
        from dmpkit.experiments.bouncing_arm import arm_drop_test, run_arm
        from dmpkit.experiments.realtime import real_time_claim
        quick = self.quick
        g = self.gravities["normal"]
        # 4. the arm -------------------------------------------------------------------------
        stage(progress, "arm: drop test and bouncing")
        t0 = time.perf_counter()
        alpha_arm = arm_drop_test(height=0.35)
        arm_design = design_sine(0.35, -0.5 * g, g=g, alpha=alpha_arm)
        tracked = run_arm(arm_design, self.arm_duration, tracking=True, alpha=alpha_arm)
        open_loop = run_arm(arm_design, 8.0 if quick else 60.0, tracking=False,
                            alpha=alpha_arm)
        timings["arm_s"] = time.perf_counter() - t0
        on, off = arm_summary(tracked, arm_design), arm_summary(open_loop, arm_design)
        numbers["arm"] = {"alpha_drop_test": alpha_arm, "design_amplitude_m":
                          arm_design.amplitude, "design_a_star": arm_design.a_star,
                          "tracking": {k: v for k, v in on.items() if k != "accel_at_impact"},
                          "open_loop": {k: v for k, v in off.items() if k != "accel_at_impact"}}
        need = 200 if not quick else int(self.arm_duration / arm_design.period) - 2
        claims.append(Claim(
            "The arm keeps the ball up with the rest posture following it",
            "≥ 200 consecutive bounces (≥ 100 s) in 3-D" if not quick else
            "(quick run: the whole short run)",
            f"{on['bounces']} bounces in {on['simulated_s']:.0f} s, apex SD "
            f"{on['apex_sd_mm']:.1f} mm, racket acceleration at impact "
            f"{on['accel_at_impact_mean']:.2f} m/s² (range {on['accel_at_impact_range'][0]:.1f}"
            f" to {on['accel_at_impact_range'][1]:.1f}); open loop: {off['bounces']} bounces "
            + (f"before the ball fell ({off['lost_at_s']:.1f} s)"
               if math.isfinite(off["lost_at_s"]) else "and still bouncing"),
            bool(on["bounces"] >= need and not math.isfinite(on["lost_at_s"])),
            "The rest pose (racket position and a small face tilt) is moved by a discrete DMP "
            "to where the ball will land; the tilt, which sends the ball back to the centre, is "
            "our addition (a frictionless racket can only push along its normal).",
        ))
        claims.append(real_time_claim(
            "The arm's computations run in real time at 420 Hz",
            on["tick_times"],
            work="ball tracker callback, Cartesian rest update, rhythmic DMP step, inverse "
            "dynamics, PD; the tracking run",
            note="The Cartesian rest pose is mapped to joints by one compiled damped "
            "least-squares update per tick (no IK solve, no iteration).",
        ))

        return tracked, open_loop, on, alpha_arm, arm_design
