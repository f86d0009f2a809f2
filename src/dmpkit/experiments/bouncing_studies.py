"""The strategy comparison and the oscillator's amplitude changes of the bouncing experiment.

Both on the exact impact map (Schaal 2006 [1]_, section 3.1; Schaal, Sternad and Atkeson [2]_):
the three racket strategies under ball-speed noise, a push and a wrong restitution
(:func:`compare_strategies`), and the apex after re-parameterising only the rhythmic DMP
(:func:`amplitude_changes`).

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
.. [2] S. Schaal, D. Sternad and C. G. Atkeson, "One-handed juggling: a dynamical approach to a
   rhythmic movement task," *Journal of Motor Behavior* 28(2), 1996, pp. 165-183.
"""

from __future__ import annotations

import math

import numpy as np

from dmpkit.experiments.impact_map import (
    design_sine,
    iterate_map,
    period_one_orbits,
    sine_orbit_at_amplitude,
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


# ---------------------------------------------------------------------------------------------
# strategies
def compare_strategies(g, alpha, height, n_bounces, seed):
    """Run the three strategies under noise, a push and a wrong restitution estimate."""
    design = design_sine(height, -0.5 * g, g=g, alpha=alpha)
    dmp = fit_oscillator(design)
    duration = (n_bounces + 5) * design.period
    racket = oscillator_racket(dmp, duration)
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
