"""Stability of ball bouncing: the impact map's stable band against the exact map and MuJoCo.

The racket acceleration at impact ``a*`` is swept across and beyond the predicted band
``-2 g (1 + alpha^2) / (1 + alpha)^2 < a* < 0`` of Schaal, Sternad and Atkeson [2]_ (the theory
behind Schaal 2006 [1]_, figure 4). An orbit counts as stable when a small kick decays and the
bouncing stays on the designed period-1 orbit for a given number of bounces
(:func:`classify`); boundaries are found by bisection (:func:`bisect_boundary`) on the exact map
and on the vertical MuJoCo ball and racket of :mod:`dmpkit.experiments.bouncing_vertical`, whose
own period-1 orbit and Jacobian also give its upper bound directly.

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
from dataclasses import dataclass

import numpy as np

from dmpkit.experiments.impact_map import (
    ImpactSequence,
    design_sine,
    identify_rate,
    iterate_map,
    orbit_residuals,
    spectral_radius,
    stable_band,
)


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
    speed_scatter = float(np.std(ref_seq.v[20:]) / ref.v_star)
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
        "speed_scatter": speed_scatter,
        "lower_design_bracket": (lo_in, lo_out),
        "lower_measured": measured_a.get(lo_in, math.nan),
    }
    if not quick:
        hi_in, hi_out = bisect_boundary(stable_small_kick, 0.4 * lower, -0.2 * lower,
                                        iterations)
        result["upper_design_bracket"] = (hi_in, hi_out)
        result["upper_measured"] = measured_a.get(hi_in, math.nan)
        # The simulator's own orbit, followed past where the kicked runs from the designed start
        # are lost, and the drop-test restitution against impact speed.
        result["upper_orbit"] = simulated_upper_bound(setup, g, height, alpha,
                                                      phase_offset=offset)
        speeds = (0.5, 1.0, 2.0, 2 * v_star / 1.5, 3.5)
        result["alpha_vs_speed"] = [(s, drop_test(setup, g, s)) for s in speeds]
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


def simulated_upper_bound(setup, g, height, alpha, *, phase_offset=0.0, step_fraction=0.02,
                          refine=5):
    """Follow the simulator's own period-1 orbit as ``a*`` rises to where it stops being stable.

    Starting from the sine designed for ``a* = 0.4`` times the lower bound (the orbit guessed at
    the designed impact shifted by ``phase_offset`` rad), the design's ``a*`` is raised in steps
    of ``step_fraction`` times the band's width; at each step the orbit is found by Newton's
    method on the simulator's return map (:func:`~dmpkit.experiments.bouncing_vertical.\
simulated_orbit`) from the previous one. The first design with no orbit or with an eigenvalue
    modulus of 1 or more ends the walk; ``refine`` bisection steps then narrow the bracket.

    Returns a dict: ``path`` (per design: ``a_design``, ``a_onset``, ``a_mid``, radius),
    ``last`` (the last stable :class:`~dmpkit.experiments.bouncing_vertical.SimulatedOrbit`),
    ``bracket`` (designed ``a*`` of the last stable and the first unstable step).
    """
    from dmpkit.experiments.bouncing_vertical import simulated_orbit

    lower, _ = stable_band(g, alpha)
    a = 0.4 * lower
    d = design_sine(height, a, g=g, alpha=alpha)
    guess = (d.impact_time + phase_offset / d.omega, -d.v_star)
    path = []

    def visit(a_design, start):
        des = design_sine(height, a_design, g=g, alpha=alpha)
        orbit = simulated_orbit(setup, des, start)
        ok = orbit is not None and orbit.spectral_radius < 1.0
        path.append({"a_design": a_design,
                     "a_onset": orbit.a_onset if orbit else math.nan,
                     "a_mid": orbit.a_mid if orbit else math.nan,
                     "radius": orbit.spectral_radius if orbit else math.nan})
        return ok, orbit

    ok, last = visit(a, guess)
    if not ok:
        return {"path": path, "last": None, "bracket": (math.nan, a)}
    step = step_fraction * abs(lower)
    good = a
    while True:
        ok, orbit = visit(good + step, (last.t_onset, last.v_in))
        if not ok:
            bad = good + step
            break
        good, last = good + step, orbit
        if good > abs(lower):
            return {"path": path, "last": last, "bracket": (good, math.nan)}
    for _ in range(refine):
        mid = 0.5 * (good + bad)
        ok, orbit = visit(mid, (last.t_onset, last.v_in))
        if ok:
            good, last = mid, orbit
        else:
            bad = mid
    return {"path": path, "last": last, "bracket": (good, bad)}
