"""The discrete-rhythmic coupling experiment as a task of ``dmpkit reproduce``.

Schaal [1]_ explains the findings of the oscillation-and-shift experiments of Sternad and colleagues
[2]_ by a coupling between a discrete and a rhythmic movement primitive. The model and its analyses
live in :mod:`dmpkit.experiments.discrete_rhythmic`; this module runs both conditions (coupling on
and off), sets the three findings the paper explains beside the measurements, and writes the
figures.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
.. [2] D. Sternad, A. de Rugy, T. Pataky and W. J. Dessing, "Interaction of discrete and
   rhythmic movements over a wide range of periods," *Experimental Brain Research* 147, 2002,
   pp. 162-174.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from dmpkit._validation import positive_int
from dmpkit.experiments.base import (
    Artifact,
    Claim,
    ExperimentReport,
    ProgressCallback,
    stage,
)
from dmpkit.experiments.discrete_rhythmic import (
    Coupling,
    ElbowTask,
    circular_statistics,
    phase_resetting_curve,
    plot_onset_histograms,
    plot_phase_resetting,
    plot_trial,
    simulate_trials,
)
from dmpkit.experiments.settings import Setting


class CouplingExperiment:
    """Elbow oscillation with a discrete shift of its midpoint, coupled and uncoupled.

    Parameters
    ----------
    quick : bool
        60 trials per condition at a 2 ms step instead of 200 at 1 ms.
    n_trials : int, optional
        Trials per condition (overrides ``quick``'s choice).
    coupling : Coupling, optional
        Coupling gains of the coupled condition.
    seed : int
        Seed of the cue phases and reaction-time jitter.
    """

    name = "coupling"
    title = "Discrete and rhythmic movement: coupling and phase resetting"

    settings = (
        Setting("n_trials", "int", None, "trials per condition", low=1, attr="task.n_trials",
                default_text="200 (quick: 60)"),
        Setting("seed", "int", 0, "seed of the cue phases and reaction-time jitter", low=0,
                attr="task.seed"),
    )
    """What ``dmpkit reproduce coupling --set NAME=VALUE`` may change."""
    seeds_setting = None

    def __init__(
        self,
        *,
        quick: bool = False,
        n_trials: int | None = None,
        coupling: Coupling | None = None,
        seed: int = 0,
    ) -> None:
        base = ElbowTask(n_trials=60, dt=0.002, seed=seed) if quick else ElbowTask(seed=seed)
        if n_trials is not None:
            base = replace(base, n_trials=positive_int(n_trials, "n_trials"))
        if coupling is not None and not isinstance(coupling, Coupling):
            raise TypeError(f"coupling must be a Coupling, got {type(coupling).__name__}")
        self.task = base
        self.coupling = coupling

    def run(
        self, out_dir: str | Path, *, progress: ProgressCallback | None = None
    ) -> ExperimentReport:
        """Simulate both conditions, measure the three findings, write three figures."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        stage(progress, "coupled trials")
        on = simulate_trials(True, self.task, coupling=self.coupling)
        stage(progress, "uncoupled trials")
        off = simulate_trials(False, self.task, coupling=self.coupling)
        stage(progress, "figures")
        figures = [
            Artifact(
                plot_onset_histograms(on, off, out / "onset_phase.png"),
                "Onset phase of the discrete shift over random cue phases, with and without "
                "coupling.",
            ),
            Artifact(
                plot_phase_resetting(on, off, out / "phase_resetting.png"),
                "Phase-resetting curve: the oscillation's asymptotic phase shift against the "
                "cue phase (dots: trials, circles: bin means).",
            ),
            Artifact(
                plot_trial(on, out / "trial.png"),
                "One coupled trial: the oscillation is suppressed during the shift of its "
                "midpoint and recovers afterwards.",
            ),
        ]
        s_on, s_off = circular_statistics(on.onset_phase), circular_statistics(off.onset_phase)
        _, prc_mean, prc_length = phase_resetting_curve(on)
        shift_on = float(np.median(np.abs(on.phase_shift)))
        shift_off = float(np.max(np.abs(off.phase_shift)))
        during = float(np.median(on.amplitude_during / on.amplitude_before))
        after = float(np.median(on.amplitude_after / on.amplitude_before))
        claims = [
            Claim(
                "The discrete onset is confined to a window of phases of the oscillation",
                "restricted set of onset phases",
                f"resultant length {s_on.resultant_length:.2f} coupled (Rayleigh p = "
                f"{s_on.rayleigh_p:.1e}), {s_off.resultant_length:.2f} uncoupled (p = "
                f"{s_off.rayleigh_p:.2f})",
                s_on.rayleigh_p < 1e-3 and s_off.rayleigh_p > 0.01,
                "Onset phases are uniform without coupling, so the window comes from the "
                "coupling alone.",
            ),
            Claim(
                "The oscillation shows phase resetting after the shift",
                "phase resetting",
                f"median |phase shift| {shift_on:.2f} rad coupled, at most {shift_off:.1e} rad "
                "uncoupled",
                shift_on > 0.3 and shift_off < 1e-3,
            ),
            Claim(
                "Kinematics after the shift: the oscillation is suppressed during the discrete "
                "movement and recovers",
                "oscillation continues after the shift (not terminated and restarted)",
                f"amplitude during the shift {100 * during:.0f} % of before, after it "
                f"{100 * after:.0f} %",
                during < 0.6 and abs(after - 1.0) < 0.05,
            ),
        ]
        summary = (
            "<p>An elbow oscillates about a midpoint (a Matsuoka half-centre oscillator); at a "
            "cue given at a random phase, a discrete DMP shifts the midpoint to a second target "
            "and the joint angle is their sum, the paper's superposition "
            "<code>θ = θ<sub>o</sub> + θ<sub>r</sub></code>. The coupling is a reconstruction, "
            "since its equations are not published: the discrete speed inhibits the "
            "oscillator's drive, and the oscillator's agonist half-centre gates the discrete "
            f"movement's start. {self.task.n_trials} trials per condition, period "
            f"{on.period * 1000:.0f} ms.</p>"
        )
        numbers = {
            "n_trials": self.task.n_trials,
            "period_s": on.period,
            "onset_resultant_length": {"coupled": s_on.resultant_length,
                                       "uncoupled": s_off.resultant_length},
            "onset_rayleigh_p": {"coupled": s_on.rayleigh_p, "uncoupled": s_off.rayleigh_p},
            "onset_mean_phase_rad": s_on.mean,
            "median_abs_phase_shift_rad": {"coupled": shift_on, "uncoupled_max": shift_off},
            "phase_resetting_curve_rad": prc_mean,
            "phase_resetting_consistency": prc_length,
            "amplitude_ratio_during_shift": during,
            "amplitude_ratio_after_shift": after,
        }
        return ExperimentReport(
            name=self.name,
            title=self.title,
            paper_section="section 3.3",
            summary_html=summary,
            claims=claims,
            figures=figures,
            numbers=numbers,
        )
