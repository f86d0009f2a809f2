"""Discrete-rhythmic coupling: the elbow experiment of Sternad, Dean and Schaal (SPEC 6, §3.3).

An elbow oscillates around a midpoint; at an auditory cue given at a random phase, the midpoint
shifts to a second target without the oscillation stopping. The model is the paper's
superposition ``theta = theta_o + theta_r``:

* rhythmic part ``theta_r``: a Matsuoka half-centre oscillator (SPEC 6.2), two mutually inhibiting
  neurons with adaptation,
  ``tau_r du_i/dt = -u_i - w y_j - beta v_i + u_0 + s_i``, ``tau_a dv_i/dt = -v_i + y_i``,
  ``y_i = max(0, u_i)``, and the joint angle ``theta_r = k_r (u_1 - u_2)`` (the membrane
  difference rather than SPEC 6.2's ``y_1 - y_2``: its velocity is continuous, which gives
  smooth kinematics; its phase is the same up to a constant);
* discrete part ``theta_o``: the rest-position shift of a discrete DMP
  (:func:`dmpkit.primitives.superposition.point_to_point_dmp`), started at the onset;
* coupling, **a reconstruction** (SPEC 6.2 [D]; the SDS00 equations are not available):

  (a) discrete -> rhythmic: the discrete speed inhibits the oscillator's tonic drive,
      ``s_1 = s_2 = -u_0 min(1, c_d |dtheta_o/dt| / v_max)``, and excites the agonist
      half-centre by ``c_b u_0 |dtheta_o/dt| / v_max`` (the flexor/extensor asymmetry);
  (b) rhythmic -> discrete: the GO signal is gated by the agonist half-centre: the discrete
      movement starts at the first instant, at least one reaction time after the cue, at which
      ``y_agonist > gate_threshold * max(y_agonist)``.

  With the coupling off the onset is the cue plus the reaction time (with a small jitter) and the
  oscillator does not see the discrete movement.

The three findings (SPEC 6.1) then follow and are measured here: onsets confined to a window of
phases (circular statistics of the onset phases), phase resetting (the oscillation's asymptotic
phase after the shift against the unperturbed extrapolation, over cue phases: the phase-resetting
curve) and the kinematics after the shift (the oscillation is suppressed during the shift and
recovers its amplitude afterwards). The gains are parameters (:class:`Coupling`); the values are
chosen to make the effects visible, not fitted to human data.

The phase of the oscillation is event based, as in the behavioural analyses: 0 at a maximum of
``theta_r`` (full extension of the oscillation), increasing linearly to ``2 pi`` at the next.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dmpkit._validation import positive_float, positive_int
from dmpkit.primitives.superposition import point_to_point_dmp

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class Matsuoka:
    """Parameters of the Matsuoka half-centre oscillator (SPEC 6.2).

    The defaults are SPEC 6.2's check values (``tau_r = 0.25``, ``tau_a = 0.625``,
    ``beta = w = 2.5``, ``u_0 = 1``, 2.5 rad/s) with both time constants divided by 3.2, for a
    period near 0.8 s, inside the 400-1000 ms range of the experiments; ``gain`` scales the
    output to an oscillation amplitude of about 0.5 rad.
    """

    tau_r: float = 0.25 / 3.2
    tau_a: float = 0.625 / 3.2
    beta: float = 2.5
    w: float = 2.5
    u0: float = 1.0
    gain: float = 0.5


@dataclass(frozen=True)
class Coupling:
    """Coupling gains (a reconstruction, SPEC 6.2 [D]).

    Attributes
    ----------
    inhibition : float
        ``c_d`` of (a): tonic drive suppressed by ``c_d |v| / v_max`` (clipped at full
        suppression).
    bias : float
        ``c_b`` of (a): extra drive of the agonist half-centre during the shift.
    gate_threshold : float
        (b): the onset waits until the agonist's output exceeds this fraction of its maximum.
    """

    inhibition: float = 1.5
    bias: float = 0.6
    gate_threshold: float = 0.5


@dataclass(frozen=True)
class ElbowTask:
    """The task: oscillation, shift, cues, reaction time.

    Attributes
    ----------
    start, target : float
        Midpoints before and after the shift (rad).
    shift_duration : float
        Duration of the discrete movement (s).
    reaction_time, reaction_jitter : float
        Minimum delay from cue to onset and the standard deviation of its jitter (s).
    n_trials : int
    settle_cycles : int
        Unperturbed cycles before the cue.
    after_cycles : int
        Cycles simulated after the onset; the asymptotic phase is measured over the last three.
    dt : float
        Integration step (RK4).
    seed : int
    """

    start: float = 0.0
    target: float = 0.6
    shift_duration: float = 0.4
    reaction_time: float = 0.15
    reaction_jitter: float = 0.01
    n_trials: int = 200
    settle_cycles: int = 3
    after_cycles: int = 8
    dt: float = 0.001
    seed: int = 0


@dataclass
class ElbowResult:
    """Outcome of one set of trials.

    Attributes
    ----------
    coupled : bool
    period : float
        The unperturbed oscillation's period (s).
    cue_phase, onset_phase : arrays (n_trials,)
        Phases (rad, [0, 2 pi)) of the cue and of the discrete onset.
    onset_time : array (n_trials,)
    phase_shift : array (n_trials,)
        Asymptotic phase after the shift minus the unperturbed extrapolation, wrapped to
        ``(-pi, pi]`` (positive: advanced).
    amplitude_before, amplitude_during, amplitude_after : arrays (n_trials,)
        Peak-to-peak / 2 of ``theta_r`` in the cycle before the onset, over the discrete movement,
        and in the last cycle.
    t : array (T,)
    theta, theta_velocity, theta_o : arrays (T, n_kept)
        Traces of the first kept trials.
    """

    coupled: bool
    period: float
    cue_phase: np.ndarray
    onset_phase: np.ndarray
    onset_time: np.ndarray
    phase_shift: np.ndarray
    amplitude_before: np.ndarray
    amplitude_during: np.ndarray
    amplitude_after: np.ndarray
    t: np.ndarray
    theta: np.ndarray
    theta_velocity: np.ndarray
    theta_o: np.ndarray
    final_midpoint: np.ndarray = field(default_factory=lambda: np.zeros(0))


# ---------------------------------------------------------------------- oscillator


def matsuoka_rates(
    u: np.ndarray, v: np.ndarray, inputs: np.ndarray, p: Matsuoka
) -> tuple[np.ndarray, np.ndarray]:
    """Time derivatives of the Matsuoka oscillator (SPEC 6.2).

    Parameters
    ----------
    u, v : arrays (2, ...)
        Membrane and adaptation states of the two neurons (trailing axes: trials).
    inputs : array (2, ...)
        ``s_i(t)``.
    """
    y = np.maximum(u, 0.0)
    du = (-u - p.w * y[::-1] - p.beta * v + p.u0 + inputs) / p.tau_r
    dv = (-v + y) / p.tau_a
    return du, dv


def _rk4(u, v, s0, s_half, s1, dt, p):
    k1u, k1v = matsuoka_rates(u, v, s0, p)
    k2u, k2v = matsuoka_rates(u + 0.5 * dt * k1u, v + 0.5 * dt * k1v, s_half, p)
    k3u, k3v = matsuoka_rates(u + 0.5 * dt * k2u, v + 0.5 * dt * k2v, s_half, p)
    k4u, k4v = matsuoka_rates(u + dt * k3u, v + dt * k3v, s1, p)
    return (
        u + dt / 6.0 * (k1u + 2 * k2u + 2 * k3u + k4u),
        v + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v),
    )


def _output(u, v, s, p):
    """``theta_r = k_r (u_1 - u_2)`` and its time derivative."""
    du, _ = matsuoka_rates(u, v, s, p)
    return p.gain * (u[0] - u[1]), p.gain * (du[0] - du[1])


def _maxima(x: np.ndarray, floor: float) -> np.ndarray:
    """Return the indices of strict local maxima of ``x`` (T,) above ``floor``."""
    inner = (x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] > floor)
    return np.flatnonzero(inner) + 1


def _refine(x: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Sub-sample peak positions by a parabola through three samples."""
    a, b, c = x[k - 1], x[k], x[k + 1]
    denom = a - 2 * b + c
    return k + np.where(denom < 0, 0.5 * (a - c) / np.where(denom < 0, denom, 1.0), 0.0)


def limit_cycle(p: Matsuoka, dt: float = 0.001, cycles: int = 12):
    """Run the free oscillator to its limit cycle and return ``(u, v, period)`` with the state
    at a maximum of ``theta_r`` (phase 0).
    """
    u = np.array([0.1, 0.0])
    v = np.zeros(2)
    zero = np.zeros(2)
    n = int(cycles * 12.0 * p.tau_a / dt)
    theta = np.empty(n)
    states = np.empty((n, 2, 2))
    for k in range(n):
        u, v = _rk4(u, v, zero, zero, zero, dt, p)
        theta[k] = p.gain * (u[0] - u[1])
        states[k] = u, v
    peaks = _maxima(theta, 0.5 * theta.max())
    if peaks.size < 4:
        raise ValueError("the Matsuoka parameters do not oscillate (check 1 + tau_r/tau_a < w)")
    exact = _refine(theta, peaks)
    period = float(np.mean(np.diff(exact[-4:]))) * dt
    last = peaks[-1]
    return states[last, 0].copy(), states[last, 1].copy(), period, float(exact[-1] - last) * dt


# ---------------------------------------------------------------------- the experiment


def simulate_trials(
    coupled: bool,
    task: ElbowTask | None = None,
    oscillator: Matsuoka | None = None,
    coupling: Coupling | None = None,
    *,
    keep_traces: int = 3,
) -> ElbowResult:
    """Simulate ``task.n_trials`` cued midpoint shifts, all trials at once (vectorised RK4).

    Every trial starts at phase 0 of the limit cycle; the cue comes at ``settle_cycles`` periods
    plus a uniformly random phase. See the module docstring for the model and the coupling.
    """
    task = ElbowTask() if task is None else task
    p = Matsuoka() if oscillator is None else oscillator
    c = Coupling() if coupling is None else coupling
    dt = positive_float(task.dt, "dt")
    n_trials = positive_int(task.n_trials, "n_trials")
    rng = np.random.default_rng(task.seed)
    u0, v0, period, peak_offset = limit_cycle(p, dt)
    # Phase 0 at the refined maximum: shift the clock so that t = 0 is (nearly) a peak.
    t0 = -peak_offset
    cue_phase = rng.uniform(0.0, TWO_PI, n_trials)
    cue_time = task.settle_cycles * period + cue_phase / TWO_PI * period
    delay = task.reaction_time + np.abs(rng.normal(0.0, task.reaction_jitter, n_trials))
    t_total = task.settle_cycles * period + period + delay.max() + (task.after_cycles + 1) * period
    n_steps = int(np.ceil(t_total / dt))
    t = t0 + np.arange(n_steps + 1) * dt

    # Unperturbed reference run: theta_r before any onset, and the agonist's output.
    u, v = u0.copy(), v0.copy()
    ref_u = np.empty((n_steps + 1, 2))
    ref_u[0] = u
    zero = np.zeros(2)
    for k in range(n_steps):
        u, v = _rk4(u, v, zero, zero, zero, dt, p)
        ref_u[k + 1] = u
    ref_theta = p.gain * (ref_u[:, 0] - ref_u[:, 1])
    ref_peaks = _refine(ref_theta, _maxima(ref_theta, 0.5 * ref_theta.max())) * dt + t0
    agonist = 0 if task.target >= task.start else 1
    y_ag = np.maximum(ref_u[:, agonist], 0.0)

    earliest = cue_time + delay
    k_earliest = np.ceil((earliest - t0) / dt).astype(int)
    if coupled and c.gate_threshold > 0:
        open_ = y_ag > c.gate_threshold * y_ag.max()
        nxt = _next_true(open_)
        k_onset = nxt[k_earliest]
    else:
        k_onset = k_earliest
    onset_time = t[k_onset]

    # The discrete movement's profile on a half-step grid (for RK4's midpoints).
    disc = point_to_point_dmp(1)
    move = disc.rollout(
        start=[task.start],
        start_velocity=[0.0],
        goal=[task.target],
        duration=task.shift_duration,
        dt=dt / 2,
        t_end=t_total,
    )
    prof_y, prof_v = move.y[:, 0], move.yd[:, 0]
    v_max = float(np.max(np.abs(prof_v)))

    def rest(k2: np.ndarray):
        """theta_o and its velocity at half-step index ``k2`` relative to each onset."""
        idx = np.clip(k2, 0, prof_y.size - 1)
        pos = np.where(k2 < 0, task.start, prof_y[idx])
        vel = np.where(k2 < 0, 0.0, prof_v[idx])
        return pos, vel

    def inputs(speed: np.ndarray) -> np.ndarray:
        s = np.zeros((2, speed.size))
        if coupled:
            rel = speed / v_max
            s -= p.u0 * np.minimum(1.0, c.inhibition * rel)
            s[agonist] += c.bias * p.u0 * rel
        return s

    u = np.repeat(u0[:, None], n_trials, axis=1)
    v = np.repeat(v0[:, None], n_trials, axis=1)
    kept = min(keep_traces, n_trials)
    theta_r = np.empty((n_steps + 1, n_trials))
    theta_tr = np.empty((n_steps + 1, kept))
    theta_vel = np.empty((n_steps + 1, kept))
    theta_o = np.empty((n_steps + 1, kept))
    for k in range(n_steps + 1):
        pos, vel = rest(2 * (k - k_onset))
        s_now = inputs(np.abs(vel))
        th, dth = _output(u, v, s_now, p)
        theta_r[k] = th
        theta_tr[k] = pos[:kept] + th[:kept]
        theta_vel[k] = vel[:kept] + dth[:kept]
        theta_o[k] = pos[:kept]
        if k == n_steps:
            break
        _, vel_half = rest(2 * (k - k_onset) + 1)
        _, vel_next = rest(2 * (k + 1 - k_onset))
        u, v = _rk4(u, v, s_now, inputs(np.abs(vel_half)), inputs(np.abs(vel_next)), dt, p)

    onset_phase = _event_phase(onset_time, ref_peaks, period)
    phase_shift = np.empty(n_trials)
    amp_before = np.empty(n_trials)
    amp_during = np.empty(n_trials)
    amp_after = np.empty(n_trials)
    amplitude = 0.5 * float(np.ptp(ref_theta))
    for i in range(n_trials):
        x = theta_r[:, i]
        peaks = _refine(x, _maxima(x, 0.5 * amplitude)) * dt + t0
        late = peaks[peaks > t[-1] - 3.5 * period][-3:]
        # Unperturbed peaks are at t_ref + k period; the shift is the lead of the late peaks.
        lead = (ref_peaks[0] - late) / period * TWO_PI
        phase_shift[i] = _circular_mean(lead)
        k_on = k_onset[i]
        k_per = round(period / dt)
        amp_before[i] = 0.5 * np.ptp(x[max(0, k_on - k_per) : k_on + 1])
        k_end = k_on + round(task.shift_duration / dt)
        amp_during[i] = 0.5 * np.ptp(x[k_on : k_end + 1])
        amp_after[i] = 0.5 * np.ptp(x[-k_per:])
    final_mid = np.full(n_trials, float(prof_y[-1]))
    return ElbowResult(
        coupled=bool(coupled),
        period=period,
        cue_phase=cue_phase,
        onset_phase=onset_phase,
        onset_time=onset_time,
        phase_shift=_wrap(phase_shift),
        amplitude_before=amp_before,
        amplitude_during=amp_during,
        amplitude_after=amp_after,
        t=t,
        theta=theta_tr,
        theta_velocity=theta_vel,
        theta_o=theta_o,
        final_midpoint=final_mid,
    )


def _next_true(mask: np.ndarray) -> np.ndarray:
    """For each index, the first index >= it where ``mask`` holds (last index if none)."""
    n = mask.size
    out = np.full(n, n - 1)
    nxt = n - 1
    for k in range(n - 1, -1, -1):
        if mask[k]:
            nxt = k
        out[k] = nxt
    return out


def _event_phase(times: np.ndarray, peaks: np.ndarray, period: float) -> np.ndarray:
    """Event-based phase of ``times``: ``2 pi (t - last peak) / period``, in ``[0, 2 pi)``."""
    idx = np.searchsorted(peaks, times, side="right") - 1
    idx = np.clip(idx, 0, peaks.size - 1)
    return np.mod((times - peaks[idx]) / period * TWO_PI, TWO_PI)


def _wrap(x: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(x)))


def _circular_mean(x: np.ndarray) -> float:
    return float(np.angle(np.mean(np.exp(1j * np.asarray(x)))))


# ---------------------------------------------------------------------- statistics


@dataclass(frozen=True)
class CircularStats:
    """Circular statistics of a sample of angles.

    Attributes
    ----------
    mean : float
        Circular mean (rad).
    resultant_length : float
        ``R = |mean(exp(i theta))|`` in [0, 1]; 1 when all angles coincide.
    variance : float
        Circular variance ``1 - R``.
    rayleigh_p : float
        p-value of Rayleigh's test of uniformity (small: not uniform), with the usual
        finite-sample correction.
    """

    mean: float
    resultant_length: float
    variance: float
    rayleigh_p: float


def circular_statistics(angles: np.ndarray) -> CircularStats:
    """Mean direction, resultant length, circular variance and Rayleigh's test (Zar's
    approximation ``p = exp(sqrt(1 + 4 n + 4 (n^2 - (n R)^2)) - (1 + 2 n))``).
    """
    a = np.asarray(angles, float)
    n = a.size
    if n == 0:
        raise ValueError("angles must not be empty")
    m = np.mean(np.exp(1j * a))
    r = float(np.abs(m))
    nr = n * r
    p = float(np.exp(np.sqrt(1 + 4 * n + 4 * (n**2 - nr**2)) - (1 + 2 * n)))
    return CircularStats(float(np.angle(m)), r, 1.0 - r, min(1.0, p))


def phase_resetting_curve(
    result: ElbowResult, n_bins: int = 12
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phase shift over cue phase: bin centres, circular mean shift and resultant length per bin."""
    edges = np.linspace(0.0, TWO_PI, n_bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    mean = np.full(n_bins, np.nan)
    length = np.full(n_bins, np.nan)
    which = np.clip(np.digitize(result.cue_phase, edges) - 1, 0, n_bins - 1)
    for b in range(n_bins):
        sel = result.phase_shift[which == b]
        if sel.size:
            z = np.mean(np.exp(1j * sel))
            mean[b], length[b] = np.angle(z), np.abs(z)
    return centres, mean, length


# ---------------------------------------------------------------------- figures


def plot_onset_histograms(on: ElbowResult, off: ElbowResult, path: str | Path) -> Path:
    """Onset-phase histograms with and without coupling (polar), saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, subplot_kw={"projection": "polar"}, figsize=(8, 4))
    bins = np.linspace(0, TWO_PI, 25)
    for ax, res, title in ((axes[0], on, "coupling on"), (axes[1], off, "coupling off")):
        stats = circular_statistics(res.onset_phase)
        ax.hist(res.onset_phase, bins=bins, color="C0" if res.coupled else "C7")
        ax.set_title(f"{title}\nR = {stats.resultant_length:.2f}", fontsize=10)
        ax.set_yticklabels([])
    fig.suptitle("Discrete onset phase (0 = peak of the oscillation)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_phase_resetting(on: ElbowResult, off: ElbowResult, path: str | Path) -> Path:
    """Return the phase-resetting curve: asymptotic phase shift over cue phase, saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for res, label, colour in ((on, "coupling on", "C0"), (off, "coupling off", "C7")):
        ax.plot(res.cue_phase, res.phase_shift, ".", color=colour, alpha=0.4, label=label)
        centres, mean, _ = phase_resetting_curve(res)
        ax.plot(centres, mean, "o", color=colour, markersize=7, markeredgecolor="k")
    ax.set_xlabel("cue phase (rad)")
    ax.set_ylabel("phase shift after the shift (rad)")
    ax.set_xlim(0, TWO_PI)
    ax.set_ylim(-np.pi, np.pi)
    ax.legend()
    ax.set_title("Phase-resetting curve")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_trial(result: ElbowResult, path: str | Path, index: int = 0) -> Path:
    """One trial's position and velocity, with the midpoint and the onset, saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    t = result.t
    a1.plot(t, result.theta[:, index], label="theta")
    a1.plot(t, result.theta_o[:, index], "--", label="midpoint theta_o")
    a2.plot(t, result.theta_velocity[:, index])
    for ax in (a1, a2):
        ax.axvline(result.onset_time[index], color="k", lw=0.8)
    a1.set_ylabel("position (rad)")
    a2.set_ylabel("velocity (rad/s)")
    a2.set_xlabel("time (s)")
    a1.legend(loc="upper left")
    a1.set_title(f"One trial ({'coupled' if result.coupled else 'uncoupled'})")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def make_figures(directory: str | Path, task: ElbowTask | None = None) -> list[Path]:
    """Run both conditions and write the three figures into ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    on = simulate_trials(True, task)
    off = simulate_trials(False, task)
    return [
        plot_onset_histograms(on, off, directory / "onset_phase_histograms.png"),
        plot_phase_resetting(on, off, directory / "phase_resetting_curve.png"),
        plot_trial(on, directory / "trial_coupled.png"),
    ]
