"""Ball bouncing on a racket as a task of ``dmpkit reproduce`` (Schaal 2006 [1]_, figure 4).

Four parts, each measured against the theory of :mod:`dmpkit.experiments.impact_map`:

1. **Stability, theory against simulation.** The racket acceleration at impact ``a*`` is swept
   across and beyond the predicted stable band ``-2 g (1 + alpha^2) / (1 + alpha)^2 < a* < 0``,
   for normal and reduced gravity, on the exact impact map and on a vertical-only MuJoCo ball and
   racket (:mod:`dmpkit.experiments.bouncing_vertical`). An orbit counts as stable when a small
   kick decays and the bouncing stays on the designed period-1 orbit for 100 bounces; the
   boundary is found by bisection and set beside the prediction, and the convergence rate
   identified from the response to kicks is set beside the eigenvalue modulus.
2. **The three strategies** (:mod:`dmpkit.experiments.racket_strategies`) under the same
   perturbations: ball-speed noise, a push, a wrong restitution in the controller.
3. **Amplitude changes** by re-parameterising only the oscillator (its amplitude ``r``, or ``r``
   and the period for a new height): the new apex against the prediction.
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

import itertools
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dmpkit._validation import positive_float, positive_int
from dmpkit.experiments.base import Artifact, Claim, ExperimentReport, ProgressCallback, stage
from dmpkit.experiments.impact_map import (
    ImpactSequence,
    design_sine,
    gravity,
    identify_rate,
    iterate_map,
    maximal_stability_band,
    orbit_residuals,
    restitution,
    sine_orbit_at_amplitude,
    spectral_radius,
    stable_band,
)
from dmpkit.experiments.racket_strategies import (
    ConstantVelocityController,
    MirrorLawController,
    OscillatorController,
    fit_oscillator,
    oscillator_racket,
    recovery_time,
    simulate_strategy,
)

#: Relative tolerance of the measured boundary (issue: within 5 %) and of the rate (10 %).
BOUNDARY_TOLERANCE = 0.05
RATE_TOLERANCE = 0.10


# ---------------------------------------------------------------------------------------------
# stability criterion and boundary search
def impact_phase_error(seq: ImpactSequence, design) -> float:
    """Phase (rad) of the last impact relative to the designed impact phase, wrapped."""
    dt = (seq.t[-1] - design.impact_time + 0.5 * design.period) % design.period
    return float((dt - 0.5 * design.period) * design.omega)


def classify(seq: ImpactSequence, design, n_bounces: int, *, phase_offset: float = 0.0,
             phase_tolerance: float | None = None) -> str:
    """Return what the bouncing did.

    ``"stable"`` (the kick decayed and the ball stays on the designed period-1 orbit),
    ``"period-2"``, ``"irregular"`` (bounded but neither), ``"left orbit"`` (period-1 again but on
    another orbit of the racket) or ``"lost"``. The last impact's phase must be within
    ``phase_tolerance`` of the designed one (after ``phase_offset``); by default within
    ``|theta|``, half the distance to the sine's other period-1 orbit at ``-theta``.
    """
    if phase_tolerance is None:
        phase_tolerance = max(abs(design.impact_phase), 0.02)
    if seq.lost or seq.n_bounces < n_bounces:
        return "lost"
    res = orbit_residuals(seq.t, seq.v, design.period, seq.g)
    norm = np.linalg.norm(res, axis=1)
    first, last = norm[:10].max(), norm[-10:].max()
    if last < 0.5 * first:
        if abs(impact_phase_error(seq, design) - phase_offset) <= phase_tolerance:
            return "stable"
        return "left orbit"
    tail = seq.t[-21:]
    two = np.abs(tail[2:] - tail[:-2] - 2 * design.period)
    if two.max() < 0.1 * np.abs(np.diff(tail) - design.period).max():
        return "period-2"
    return "irregular"


def bisect_boundary(stable_at, inside: float, outside: float, iterations: int):
    """Bisect between an ``inside`` (stable) and an ``outside`` (unstable) value of ``a*``.

    ``stable_at(a) -> bool``. Returns the final bracket ``(inside, outside)``.
    """
    for _ in range(iterations):
        mid = 0.5 * (inside + outside)
        if stable_at(mid):
            inside = mid
        else:
            outside = mid
    return inside, outside


@dataclass
class SweepPoint:
    """One ``a*`` of a simulated sweep: designed and measured acceleration at impact, outcome."""

    a_design: float
    a_measured: float
    outcome: str
    rate_predicted: float
    rate_measured: float


def exact_sweep(g, alpha, height, a_values, n_bounces, kick):
    """Return the exact map at each designed ``a*``: outcome and identified convergence rate."""
    out = []
    for a in a_values:
        d = design_sine(height, a, g=g, alpha=alpha)
        racket = d.racket()
        seq = iterate_map(racket, d.impact_time, d.v_star * (1 + kick), n_bounces, g=g,
                          alpha=alpha)
        outcome = classify(seq, d, n_bounces, phase_tolerance=0.02)
        rate = math.nan
        if outcome == "stable":
            runs = []
            for k in (kick, -kick):
                s = iterate_map(racket, d.impact_time, d.v_star * (1 + k), 40, g=g, alpha=alpha)
                runs.append(orbit_residuals(s.t, s.v, d.period, g))
            rate = identify_rate(runs, floor=1e-9)
        out.append(SweepPoint(a, a, outcome, spectral_radius(a, g=g, alpha=alpha), rate))
    return out


def exact_boundaries(g, alpha, height, n_bounces, kick, iterations):
    """Return the bisected boundaries of the stable band on the exact impact map."""
    lower, _ = stable_band(g, alpha)

    def stable_at(a):
        d = design_sine(height, a, g=g, alpha=alpha)
        seq = iterate_map(d.racket(), d.impact_time, d.v_star * (1 + kick), n_bounces, g=g,
                          alpha=alpha)
        return classify(seq, d, n_bounces, phase_tolerance=0.02) == "stable"

    lo = bisect_boundary(stable_at, 0.8 * lower, 1.3 * lower, iterations)
    hi = bisect_boundary(stable_at, 0.3 * lower, -0.2 * lower, iterations)
    return 0.5 * sum(lo), 0.5 * sum(hi)


def bifurcation_data(g, alpha, height, a_values, n_bounces, keep):
    """Return the ball velocity after impact over the last ``keep`` of ``n_bounces`` bounces.

    Per ``a*`` (NaN where the ball was lost), from a small kick off the designed orbit.
    """
    rows = np.full((len(a_values), keep), np.nan)
    for i, a in enumerate(a_values):
        d = design_sine(height, a, g=g, alpha=alpha)
        seq = iterate_map(d.racket(), d.impact_time, d.v_star * 1.01, n_bounces, g=g,
                          alpha=alpha, lost=lambda t, v, apex, h=height: apex > 6 * h)
        if seq.n_bounces >= n_bounces:
            rows[i] = seq.v[-keep:] / d.v_star
    return rows


# ---------------------------------------------------------------------------------------------
# MuJoCo vertical
def mujoco_stability(setup, g, height, n_bounces, kick, iterations, quick):
    """Drop-test restitution, boundary by bisection, a coarse sweep and identified rates."""
    from dmpkit.experiments.bouncing_vertical import drop_test, simulate_sine

    v_star = math.sqrt(2 * g * height)
    alpha = drop_test(setup, g, 2 * v_star / 1.5)
    lower, _ = stable_band(g, alpha)
    ref = design_sine(height, -0.5 * g, g=g, alpha=alpha)
    ref_seq = simulate_sine(setup, ref, 40, kick)
    offset = impact_phase_error(ref_seq, ref)
    measured_a = {}

    def run(a, k=kick, n=n_bounces):
        d = design_sine(height, a, g=g, alpha=alpha)
        seq = simulate_sine(setup, d, n, k)
        outcome = classify(seq, d, n, phase_offset=offset)
        if outcome == "stable":
            measured_a[a] = float(np.mean(seq.xdd[-10:]))
        return outcome, d, seq

    def stable_at(a):
        return run(a)[0] == "stable"

    def stable_small_kick(a):
        return run(a, 0.4 * kick)[0] == "stable"

    lo_in, lo_out = bisect_boundary(stable_at, 0.8 * lower, 1.25 * lower, iterations)
    result = {
        "alpha": alpha,
        "phase_offset": offset,
        "lower_design_bracket": (lo_in, lo_out),
        "lower_measured": measured_a.get(lo_in, math.nan),
    }
    if not quick:
        hi_in, hi_out = bisect_boundary(stable_small_kick, 0.4 * lower, -0.2 * lower,
                                        iterations)
        result["upper_design_bracket"] = (hi_in, hi_out)
        result["upper_measured"] = measured_a.get(hi_in, math.nan)
    sweep = []
    fractions = (1.4, 1.15, 0.95, 0.6, 0.3, -0.1) if not quick else ()
    for f in fractions:
        outcome = run(f * lower, n=60)[0]
        sweep.append(SweepPoint(f * lower, measured_a.get(f * lower, math.nan), outcome,
                                math.nan, math.nan))
    kicks = (0.03, -0.03) if quick else (0.04, 0.02, -0.02, -0.04)
    rates = [_identified(setup, g, height, f * lower, alpha, kicks, 16)
             for f in ((0.6,) if quick else (0.4, 0.6, 0.8, 0.95))]
    if not quick:
        # The same identification with a contact four times stiffer (2 ms), closer to the
        # instantaneous impact of the map, on a step that resolves it.
        stiff = type(setup)(setup.restitution, 4.0 * setup.contact_frequency, 1e-5)
        alpha_stiff = drop_test(stiff, g, 2 * v_star / 1.5)
        result["alpha_stiff"] = alpha_stiff
        result["rates_stiff"] = [
            _identified(stiff, g, height, f * stable_band(g, alpha_stiff)[0], alpha_stiff,
                        (0.04, 0.02, -0.02, -0.04), 12)
            for f in (0.6, 0.8)
        ]
    result["sweep"] = sweep
    result["rates"] = rates
    return result


def _identified(setup, g, height, a_star, alpha, kicks, n_bounces) -> SweepPoint:
    """Return the rate identified in MuJoCo from kicked runs on the sine designed for ``a_star``.

    With the predicted one at the measured acceleration at impact.
    """
    from dmpkit.experiments.bouncing_vertical import simulate_sine

    d = design_sine(height, a_star, g=g, alpha=alpha)
    runs, acc, floors = [], [], []
    for k in kicks:
        seq = simulate_sine(setup, d, n_bounces, k)
        res = orbit_residuals(seq.t, seq.v, d.period, g)
        runs.append(res)
        acc.append(np.mean(seq.xdd[-6:]))
        floors.append(np.median(np.linalg.norm(res[-6:], axis=1)))
    a_meas = float(np.mean(acc))
    return SweepPoint(d.a_star, a_meas, "stable", spectral_radius(a_meas, g=g, alpha=alpha),
                      identify_rate(runs, floor=2.0 * float(np.median(floors))))


# ---------------------------------------------------------------------------------------------
# strategies
def compare_strategies(g, alpha, height, n_bounces, seed):
    """Run the three strategies under noise, a push and a wrong restitution estimate."""
    design = design_sine(height, -0.5 * g, g=g, alpha=alpha)
    dmp = fit_oscillator(design)
    duration = (n_bounces + 5) * design.period
    racket = oscillator_racket(dmp, duration)
    from dmpkit.experiments.impact_map import period_one_orbits

    orbit = next(o for o in period_one_orbits(racket, design.period, g=g, alpha=alpha) if o.a < 0)
    apex_target = height
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal(n_bounces + 1) * 0.03 * design.v_star

    def controllers(alpha_hat):
        if alpha_hat == alpha:
            osc = OscillatorController(racket)
            start = orbit
        else:
            d_hat = design_sine(height, -0.5 * g, g=g, alpha=alpha_hat)
            osc_racket = oscillator_racket(fit_oscillator(d_hat), duration)
            osc = OscillatorController(osc_racket)
            orbits = period_one_orbits(osc_racket, d_hat.period, g=g, alpha=alpha_hat)
            start = next(o for o in orbits if o.a < 0)
        return {
            "oscillator": (osc, (start.t, start.x, start.v), start.x),
            "constant velocity": (
                ConstantVelocityController(design.v_star, g=g, alpha_hat=alpha_hat),
                (0.0, 0.0, design.v_star), 0.0),
            "mirror law": (
                MirrorLawController(design.v_star, g=g, alpha_hat=alpha_hat),
                (0.0, 0.0, design.v_star), 0.0),
        }

    apex_range = (0.25 * height, 4.0 * height + 0.5)
    k_push = 20
    results = {}
    for name, (ctrl, start, level) in controllers(alpha).items():
        noisy = simulate_strategy(ctrl, *start, n_bounces, g=g, alpha=alpha,
                                  perturb=lambda k, t, v: v + noise[k], apex_range=apex_range)
        ctrl_p = controllers(alpha)[name][0]
        pushed = simulate_strategy(ctrl_p, *start, 80, g=g, alpha=alpha,
                                   perturb=lambda k, t, v: v + 0.15 * design.v_star
                                   if k == k_push else v, apex_range=apex_range)
        steady = float(np.mean(pushed.apex[k_push - 5 : k_push]))
        results[name] = {
            "noise_bounces": noisy.n_bounces,
            "noise_lost": noisy.lost,
            "noise_apex_sd_mm": 1e3 * float(np.std(noisy.apex[5:])),
            "noise_accel": noisy.xdd[1:].copy(),
            "push_recovery_s": recovery_time(pushed, k_push, steady, 0.02 * height),
            "push_bounces": pushed.n_bounces,
            "push_apex": pushed.apex.copy(),
            "push_t": pushed.t - pushed.t[k_push],
            "level": level,
        }
    for alpha_hat in (0.8 * alpha, 1.2 * alpha):
        for name, (ctrl, start, level) in controllers(alpha_hat).items():
            seq = simulate_strategy(ctrl, *start, 100, g=g, alpha=alpha, apex_range=apex_range)
            key = f"alpha_hat_{alpha_hat:.2f}"
            results[name][key + "_bounces"] = seq.n_bounces
            results[name][key + "_apex_error_mm"] = 1e3 * float(
                np.mean(seq.apex[-10:] - level) - apex_target
            ) if seq.n_bounces >= 100 else math.nan
    return design, results


# ---------------------------------------------------------------------------------------------
# amplitude re-parameterisation
def amplitude_changes(g, alpha, height, factors, new_height, change_at, settle):
    """Change only the oscillator's parameters mid-run; new apex against the prediction."""
    from dmpkit.experiments.impact_map import period_one_orbits

    design = design_sine(height, -0.5 * g, g=g, alpha=alpha)
    dmp = fit_oscillator(design)
    r0 = float(dmp.amplitude_[0])
    rows = []
    traces = []
    for factor in factors:
        racket = oscillator_racket(dmp, change_at + settle, amplitude_change=(change_at,
                                                                               r0 * factor))
        orbit = next(o for o in period_one_orbits(racket, design.period, g=g, alpha=alpha)
                 if o.a < 0)
        n = int((change_at + settle) / design.period) - 2
        seq = iterate_map(racket, orbit.t, orbit.v, n, g=g, alpha=alpha)
        predicted = sine_orbit_at_amplitude(design, design.amplitude * factor)
        measured = float(np.mean(seq.apex[-10:]))
        rows.append({
            "factor": factor,
            "apex_before_m": float(np.mean(seq.apex[(seq.t < change_at)][-5:])),
            "apex_measured_m": measured,
            "apex_predicted_m": predicted.apex,
            "a_star_measured": float(np.mean(seq.xdd[-10:])),
            "a_star_predicted": predicted.a_star,
            "lost": seq.lost,
        })
        traces.append((f"r x {factor:g}", seq.t, seq.apex, predicted.apex))
    # New height: amplitude and period of the oscillator from the design recipe.
    new = design_sine(new_height, -0.5 * g, g=g, alpha=alpha)
    r_new = r0 * new.amplitude / design.amplitude
    racket = _two_stage_racket(dmp, change_at, settle, r_new, new.period)
    orbit = next(o for o in period_one_orbits(racket, design.period, g=g, alpha=alpha) if o.a < 0)
    n = int(change_at / design.period + settle / new.period) - 2
    seq = iterate_map(racket, orbit.t, orbit.v, n, g=g, alpha=alpha)
    rows.append({
        "factor": f"height {new_height:g} m (r and period)",
        "apex_before_m": float(np.mean(seq.apex[(seq.t < change_at)][-5:])),
        "apex_measured_m": float(np.mean(seq.apex[-10:])),
        "apex_predicted_m": new.apex,
        "a_star_measured": float(np.mean(seq.xdd[-10:])),
        "a_star_predicted": new.a_star,
        "lost": seq.lost,
    })
    traces.append((f"height {new_height:g} m", seq.t, seq.apex, new.apex))
    return design, rows, traces


def _two_stage_racket(dmp, change_at, settle, r_new, period_new):
    """Return the oscillator with a new amplitude and period from ``change_at`` (exact rollouts)."""
    from dmpkit.experiments.impact_map import SampledRacket

    dt = 0.001
    k_c = round(change_at / dt)
    first = dmp.rollout(t_end=k_c * dt, dt=dt)
    phase = 2.0 * math.pi * (k_c * dt) / dmp.period_
    second = dmp.rollout(t_end=settle, dt=dt, amplitude=r_new, period=period_new, phase=phase,
                         start=first.y[-1], start_velocity=first.yd[-1])
    t = np.concatenate([first.t, k_c * dt + second.t[1:]])
    cols = [np.concatenate([a[:, 0], b[1:, 0]]) for a, b in
            ((first.y, second.y), (first.yd, second.yd), (first.ydd, second.ydd))]
    return SampledRacket(t, *cols)


# ---------------------------------------------------------------------------------------------
# the arm
def arm_summary(run, design) -> dict:
    """Bounces, apex statistics, racket acceleration at impact and tick times of an arm run."""
    rows = run.impact_rows
    dt = float(run.notes["budget"])
    apex = []
    for a, b in itertools.pairwise(rows):
        apex.append(float(run.ball[a:b, 2].max()))
    # Racket vertical acceleration at contact onset: about 3 ticks before the ball is seen
    # rising again, by a central difference of the racket's measured velocity.
    onset = np.clip(rows - 3, 1, run.racket_velocity.shape[0] - 2)
    acc = (run.racket_velocity[onset + 1, 2] - run.racket_velocity[onset - 1, 2]) / (2 * dt)
    offset = run.ball[rows, :2] - run.racket[rows, :2]
    budget = dt
    return {
        "bounces": run.n_bounces,
        "simulated_s": run.duration,
        "lost_at_s": run.lost_at,
        "apex_mean_m": float(np.mean(apex)) if apex else math.nan,
        "apex_sd_mm": 1e3 * float(np.std(apex)) if apex else math.nan,
        "accel_at_impact_mean": float(np.mean(acc)) if acc.size else math.nan,
        "accel_at_impact_range": (float(acc.min()), float(acc.max())) if acc.size else None,
        "accel_at_impact": acc,
        "ball_offset_on_racket_max_mm": 1e3 * float(np.max(np.linalg.norm(offset, axis=1)))
        if offset.size else math.nan,
        "racket_travel_mm": 1e3 * float(np.max(np.linalg.norm(
            run.racket[rows, :2] - run.racket[rows[0], :2], axis=1))) if rows.size else 0.0,
        "tick_budget_ms": 1e3 * budget,
        "tick_wall_worst_ms": 1e3 * float(run.tick_time.max()),
        "tick_wall_p999_ms": 1e3 * float(np.percentile(run.tick_time, 99.9)),
        "tick_wall_mean_ms": 1e3 * float(run.tick_time.mean()),
        "tick_wall_over_budget": int(np.sum(run.tick_time > budget)),
        "tick_cpu_worst_ms": 1e3 * float(run.tick_cpu.max()),
        "tick_cpu_mean_ms": 1e3 * float(run.tick_cpu.mean()),
        "tick_cpu_over_budget": int(np.sum(run.tick_cpu > budget)),
        "ticks": int(run.tick_time.size),
        "wall_s": run.wall_time,
        "tick_parts_cpu_worst_ms": {
            k: 1e3 * float(v[:, 1].max()) for k, v in run.notes["parts"].items()
        },
    }


# ---------------------------------------------------------------------------------------------
# the experiment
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
        from dmpkit.experiments.bouncing_arm import arm_drop_test, run_arm
        from dmpkit.experiments.bouncing_vertical import VerticalSetup

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        quick = self.quick
        timings = {}
        numbers: dict = {"alpha": self.alpha, "gravity": self.gravities, "height_m": self.height}
        claims: list[Claim] = []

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
            exact[cond] = {"g": g, "alpha": self.alpha, "sweep": sweep, "lower": lo, "upper": hi,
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
            upper_sim = s.get("upper_measured", math.nan)
            claims.append(Claim(
                f"Upper bound a* < 0 ({cond} gravity)",
                "0 m/s² (an eigenvalue crosses +1)",
                f"exact map {e['upper']:+.2f} m/s²; MuJoCo "
                + (f"{upper_sim:+.2f} m/s²" if math.isfinite(upper_sim) else "not run (quick)"),
                bool(abs(e["upper"]) < BOUNDARY_TOLERANCE * abs(pred)
                     and (not math.isfinite(upper_sim)
                          or abs(upper_sim) < BOUNDARY_TOLERANCE * abs(pred))),
                "Tolerance: 5 % of the band's width. Past 0 the orbit is a saddle: a kick sends "
                "the ball to the sine's other period-1 orbit (a* < 0). Towards 0 the orbit's "
                "basin shrinks to nothing (it merges with that saddle), so in MuJoCo the 2 % "
                "kick and the contact's scatter lose the ball before a* reaches 0: the "
                "measured upper bound is the last a* at which it stayed.",
            ))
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
                    "upper_measured": sim[cond].get("upper_measured"),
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
        claims.append(Claim(
            "The control loop runs at 420 Hz within budget",
            f"tick ≤ {on['tick_budget_ms']:.2f} ms",
            f"work per tick (callback, both runners, controller): CPU worst "
            f"{on['tick_cpu_worst_ms']:.2f} ms, mean {on['tick_cpu_mean_ms']:.3f} ms, "
            f"{on['tick_cpu_over_budget']} of {on['ticks']} over budget; wall-clock worst "
            f"{on['tick_wall_worst_ms']:.2f} ms ({on['tick_wall_over_budget']} over budget, "
            f"99.9th percentile {on['tick_wall_p999_ms']:.2f} ms)",
            bool(on["tick_cpu_over_budget"] == 0),
            "The Cartesian rest pose is mapped to joints by one Jacobian update per tick, no IK "
            "solve. CPU time is the thread's own; wall-clock times include preemption by other "
            f"processes (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at "
            "the end of the run).",
        ))

        # figures and video ------------------------------------------------------------------
        stage(progress, "figures and video")
        t0 = time.perf_counter()
        figures = [
            Artifact(figs.plot_stability(exact, sim, out / "bouncing_stability.png"),
                     "Convergence rate per bounce against a*: predicted |λ|max (line), "
                     "identified from kicks on the exact map (dots) and in MuJoCo (squares); "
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
