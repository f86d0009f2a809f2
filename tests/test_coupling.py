"""Discrete-rhythmic coupling: the elbow oscillation-and-shift experiment of Sternad et al. (2002),
as Schaal (2006) explains it. Statistics, not pictures."""

from __future__ import annotations

import numpy as np
import pytest

from dmpkit.experiments.discrete_rhythmic import (
    Coupling,
    ElbowTask,
    Matsuoka,
    circular_statistics,
    limit_cycle,
    make_figures,
    phase_resetting_curve,
    simulate_trials,
)

# Every test here runs a simulation or a subprocess: the quick subset (-m "not slow") skips them.
pytestmark = pytest.mark.slow

TASK = ElbowTask(n_trials=120, dt=0.002, seed=1)


@pytest.fixture(scope="module")
def coupled():
    return simulate_trials(True, TASK)


@pytest.fixture(scope="module")
def uncoupled():
    return simulate_trials(False, TASK)


def test_circular_statistics_known_cases():
    same = circular_statistics(np.full(50, 1.0))
    assert same.resultant_length == pytest.approx(1.0)
    assert same.mean == pytest.approx(1.0)
    even = circular_statistics(np.linspace(0, 2 * np.pi, 60, endpoint=False))
    assert even.resultant_length < 1e-12
    assert even.rayleigh_p == pytest.approx(1.0)
    with pytest.raises(ValueError, match="angles"):
        circular_statistics([])


def test_matsuoka_frequency_matches_the_formula():
    p = Matsuoka(tau_r=0.25, tau_a=0.625, beta=2.5, w=2.5, u0=1.0)
    _, _, period, _ = limit_cycle(p, dt=0.004, cycles=6)
    ratio = ((p.tau_r + p.tau_a) * p.beta - p.tau_r * p.w) / (p.tau_r * p.w)
    formula = np.sqrt(ratio) / p.tau_a
    assert formula == pytest.approx(2.53, abs=0.01)
    assert 2 * np.pi / period == pytest.approx(formula, rel=0.03)


def test_period_in_the_experimental_range(coupled):
    assert 0.4 < coupled.period < 1.0


def test_onsets_confined_to_a_phase_window_with_coupling(coupled, uncoupled):
    on = circular_statistics(coupled.onset_phase)
    off = circular_statistics(uncoupled.onset_phase)
    assert on.resultant_length > 0.5
    assert on.rayleigh_p < 1e-10
    assert off.resultant_length < 0.25
    assert off.rayleigh_p > 0.01
    # Cue phases themselves are uniform in both conditions.
    assert circular_statistics(coupled.cue_phase).rayleigh_p > 0.01


def test_phase_resetting(coupled, uncoupled):
    # Coupled: the oscillation's asymptotic phase differs from the unperturbed extrapolation.
    assert np.median(np.abs(coupled.phase_shift)) > 0.5
    # Uncoupled: the oscillator never sees the discrete movement.
    assert np.max(np.abs(uncoupled.phase_shift)) < 1e-3
    centres, mean, length = phase_resetting_curve(coupled)
    assert centres.size == 12
    assert np.all(np.isfinite(mean))
    assert np.all(np.abs(mean) > 0.3)
    # Within a bin of cue phases the reset is reproducible.
    assert np.median(length) > 0.9


def test_kinematics_after_the_shift(coupled, uncoupled):
    # The oscillation is suppressed during the discrete movement, then recovers its amplitude.
    assert np.all(coupled.amplitude_during < 0.6 * coupled.amplitude_before)
    np.testing.assert_allclose(coupled.amplitude_after, coupled.amplitude_before, rtol=0.02)
    assert np.median(uncoupled.amplitude_during) > 0.6 * np.median(uncoupled.amplitude_before)
    # The midpoint arrives at the target.
    np.testing.assert_allclose(coupled.final_midpoint, TASK.target, atol=1e-3)
    late = coupled.theta[-round(coupled.period / TASK.dt) :, 0]
    assert abs(0.5 * (late.max() + late.min()) - TASK.target) < 0.15


def test_no_gating_gives_uniform_onsets_even_with_inhibition():
    res = simulate_trials(
        True,
        ElbowTask(n_trials=60, dt=0.002, seed=2, after_cycles=3),
        coupling=Coupling(gate_threshold=0.0),
    )
    assert circular_statistics(res.onset_phase).rayleigh_p > 0.01
    assert np.median(np.abs(res.phase_shift)) > 0.3


def test_figures_are_written(tmp_path):
    paths = make_figures(tmp_path, ElbowTask(n_trials=12, dt=0.004, after_cycles=3))
    assert len(paths) == 3
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
