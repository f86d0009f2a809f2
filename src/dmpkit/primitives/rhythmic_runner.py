r"""The online execution of a rhythmic DMP: :class:`RhythmicRunner`, advanced step by step.

A runner integrates the transformation system of a fitted
:class:`~dmpkit.primitives.rhythmic_dmp.RhythmicDMP` one step at a time with the exact
discretisation of :mod:`dmpkit.numerics.transformation` (the forcing held as a cubic Hermite
polynomial between steps), so its steps agree with the model's offline rollout to rounding; the
frequency, amplitude and baseline may change between steps (Ijspeert et al. 2013 [1]_).

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from dmpkit._jit import USE_NUMBA, warm
from dmpkit._validation import (
    MIN_STEP_RATIO,
    MIN_STEPS_PER_DURATION,
    STATE_LIMIT,
    TIME_RANGE,
    as_float_array,
    bounded_float,
    bounded_scalar,
    finite_learned,
    flag,
    positive_float,
    positive_vector,
    runner_step,
    state_vector,
    vector,
)
from dmpkit.numerics.forcing import periodic_constants, periodic_step, with_step
from dmpkit.numerics.periodic import (
    TWO_PI,
    dof_groups,
    grouped_periodic_shape,
)
from dmpkit.numerics.transformation import (
    GOAL,
    U_Z,
    outputs,
    step_map,
)
from dmpkit.primitives.limits import Limits, saturate

if TYPE_CHECKING:
    from dmpkit.primitives.rhythmic_dmp import RhythmicDMP

_LAYOUT = ("y", "z", (U_Z, "p0"), (U_Z, "m0"), (U_Z, "p1"), (U_Z, "m1"))
_MOVING_GOAL = ((GOAL, "p0"), (GOAL, "m0"), (GOAL, "p1"), (GOAL, "m1"))


def wrapped_phase(phase) -> float:
    """Return a phase (rad) wrapped to ``[0, 2 pi)``.

    The kernels are periodic, and an unwrapped phase of 1e17 has no fraction of a radian left in
    double precision.
    """
    return float(as_float_array(phase, "phase", ndim=0)) % TWO_PI


def resolve_modulation(
    dmp: RhythmicDMP,
    period: float | None = None,
    frequency: float | None = None,
    amplitude: np.ndarray | float | None = None,
    baseline: np.ndarray | None = None,
    phase_offsets: np.ndarray | None = None,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(tau, r, g, offsets)`` of a replay, the fitted model's values as defaults.

    Parameters
    ----------
    dmp : RhythmicDMP
        A fitted model.
    period, frequency : float, optional
        The period (s) or the frequency (Hz), not both; default the demonstration's period.
    amplitude : array (D,) or float, optional
        Amplitude ``r`` (> 0); default :attr:`RhythmicDMP.amplitude_`.
    baseline : array (D,), optional
        Baseline ``g``; default :attr:`RhythmicDMP.baseline_`.
    phase_offsets : array (D,), optional
        Offsets ``delta_j`` (default 0).
    """
    dmp.check_fitted()
    n = dmp.n_dof_
    if period is not None and frequency is not None:
        raise ValueError("give period or frequency, not both")
    if frequency is not None:
        period = 1.0 / positive_float(frequency, "frequency")
    period = dmp.period_ if period is None else positive_float(period, "period")
    r = dmp.amplitude_.copy() if amplitude is None else positive_vector(amplitude, "amplitude", n)
    g = dmp.baseline_.copy() if baseline is None else vector(baseline, "baseline", n)
    offsets = np.zeros(n) if phase_offsets is None else vector(phase_offsets, "phase_offsets", n)
    return period / TWO_PI, r, g, offsets


def initial_state(
    dmp: RhythmicDMP, start, start_velocity, phase: float, tau: float, r, g, offsets, dt=None
) -> tuple[np.ndarray, np.ndarray]:
    """Return the initial position and velocity; by default the limit cycle's at ``phase``.

    The limit cycle is computed on the caller's step ``dt`` when a whole number of steps spans
    the period (then the discrete orbit is exactly periodic), else on 512 steps.
    """
    n = r.size
    samples = 512
    if dt is not None:
        per = TWO_PI * tau / dt
        if 4 <= round(per) <= 2**17 and abs(per - round(per)) < 1e-9 * per:
            samples = round(per)
    if start is None or start_velocity is None:
        y_lc, yd_lc = dmp.limit_cycle_state(
            phase,
            period=TWO_PI * tau,
            amplitude=r,
            baseline=g,
            phase_offsets=offsets,
            samples=samples,
        )
    y0 = y_lc if start is None else vector(start, "start", n)
    yd0 = yd_lc if start_velocity is None else vector(start_velocity, "start_velocity", n)
    return y0, yd0


class RhythmicRunner:
    """An oscillation of a :class:`RhythmicDMP` in progress, advanced by :meth:`step`.

    Made by :meth:`RhythmicDMP.start` or, with the same keywords, ``RhythmicRunner(dmp, ...)``.
    Frequency (:meth:`set_period`, :meth:`set_frequency`), amplitude (:meth:`set_amplitude`) and
    baseline (:meth:`set_baseline`) may be changed between steps; the state is read-only
    (:attr:`y`, :attr:`yd`, :attr:`ydd`, :attr:`z`) and overwritten by :meth:`set_state`. The
    state ``(y, z)`` is continuous, and a frequency change rescales ``z = tau dy/dt`` so that the
    velocity is continuous too. Amplitude and baseline move to their new values through a
    first-order filter (unless ``filter_changes`` is False), so the acceleration stays continuous
    as well. The new orbit is then reached with the transformation system's time constant,
    ``2 tau / alpha_z``.

    Accepted ranges: a step ``dt`` from ``1e-12 tau`` (the step matrices' resolution) to a
    twentieth of the fastest DOF's cycle, ``period / (20 max(frequency_ratios_))`` (the longest
    step :meth:`RhythmicDMP.rollout` accepts; a longer one is refused, not sub-stepped); a period
    in ``[1e-9, 1e9]`` s; positions, velocities, amplitudes, baselines and coupling terms of
    magnitude at most ``1e100`` (:data:`~dmpkit._validation.STATE_LIMIT`), and a model whose
    learned arrays are finite and within that bound. Anything outside is refused with a
    ``ValueError``; within, every returned value is finite. The arrays returned are the caller's:
    changing them never changes the runner.

    Parameters
    ----------
    dmp : RhythmicDMP
        A fitted model; the runner keeps a copy.
    period, frequency, amplitude, baseline, phase, phase_offsets, start, start_velocity :
        As for :meth:`RhythmicDMP.rollout`.
    filter_changes : bool
        Approach new amplitudes and baselines through the first-order filter (default).
    alpha_filter : float, optional
        Its gain ``alpha`` (default ``alpha_z / 2``).
    limits : Limits, optional
        Position, velocity and acceleration limits applied after every step
        (:mod:`dmpkit.primitives.limits`); a runner with limits takes the general step.
    """

    def __init__(
        self,
        dmp: RhythmicDMP,
        *,
        period: float | None = None,
        frequency: float | None = None,
        amplitude: np.ndarray | float | None = None,
        baseline: np.ndarray | None = None,
        phase: float = 0.0,
        phase_offsets: np.ndarray | None = None,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        filter_changes: bool = True,
        alpha_filter: float | None = None,
        limits: Limits | None = None,
    ) -> None:
        tau, r, g, offsets = resolve_modulation(
            dmp, period, frequency, amplitude, baseline, phase_offsets
        )
        phase = wrapped_phase(phase)
        _check_oscillation(dmp, tau, r, g, start, start_velocity)
        y0, yd0 = initial_state(dmp, start, start_velocity, phase, tau, r, g, offsets)
        alpha = (
            dmp.config.alpha_z / 2.0
            if alpha_filter is None
            else positive_float(alpha_filter, "alpha_filter")
        )
        filter_changes = flag(filter_changes, "filter_changes")
        if limits is not None and not isinstance(limits, Limits):
            raise TypeError(f"limits must be a Limits, got {type(limits).__name__}")
        self._bounds = None if limits is None else limits.resolved(r.size)
        self._build(dmp, tau, r, g, offsets, phase, y0, yd0, alpha if filter_changes else None)

    def _build(self, dmp, tau, amplitude, baseline, phase_offsets, phase, y, yd, alpha) -> None:
        """Set up the runner from resolved arguments (``alpha`` None: no filter)."""
        # A snapshot: refitting or editing the model does not reach a movement in progress.
        dmp = copy.deepcopy(dmp)
        self.dmp = dmp
        # Limits (dmpkit.primitives.limits) set by __init__, kept by reset.
        self._bounds = getattr(self, "_bounds", None)
        self._saturation = np.zeros(y.size)
        self._started = (
            tau, amplitude.copy(), baseline.copy(), phase_offsets.copy(), phase, y.copy(),
            yd.copy(), alpha,
        )
        config = dmp.config
        self.alpha_z, self.beta_z = config.alpha_z, config.beta_z
        self._alpha_filter = alpha
        self._tau = tau
        self._fastest_ratio = float(np.max(dmp.frequency_ratios_))
        self._r = amplitude.copy()
        self._r_target = amplitude.copy()
        self._r_moving = False
        self._g = baseline.copy()
        self._g_target = baseline.copy()
        self._g_moving = False
        self.phase_offsets = phase_offsets.copy()
        self._groups = dof_groups(dmp.frequency_ratios_, self.phase_offsets)
        self._kernels = (dmp.centres_, dmp.widths_, dmp.weights_, dmp.frequency_ratios_)
        self._last_shape: tuple[float, np.ndarray, np.ndarray] | None = None
        self.cycles = int(np.floor(phase / TWO_PI))
        self._phase = phase - TWO_PI * self.cycles
        self.t = 0.0
        # Rows y, z, yd, ydd (and y, yd, ydd again: what step hands out). A rows array is never
        # written once built: a step or a change of state makes a new one.
        self._rows = np.zeros((7, y.size))
        self._rows[0] = y
        self._rows[1] = tau * yd
        self._coupling = np.zeros(self.n_dof)
        # The free-running step kernel's constant arrays and its buffer of the shape at the
        # current phase (rows Phi and m dPhi/dphi), which it advances in place.
        self._basis = np.array(
            [dmp.centres_, dmp.widths_, np.cos(dmp.centres_), np.sin(dmp.centres_)]
        )
        self._weights = np.array(dmp.weights_, dtype=float, order="C")
        self._dof_phase = np.array(
            [np.asarray(dmp.frequency_ratios_, dtype=float), self.phase_offsets], order="C"
        )
        self._shapes = np.empty((2, self.n_dof))
        self._shapes_valid = False
        self._zero = np.zeros(self.n_dof)
        self._fast_key = None
        self._refresh()
        # Compile the step kernel now (or load it from the cache), never inside a control tick.
        warm(periodic_step, self._warm_arguments)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return int(self._rows.shape[1])

    def _replace_row(self, index: int, value) -> None:
        rows = self._rows.copy()
        rows[index] = value
        self._rows = rows

    @property
    def y(self) -> np.ndarray:
        """Desired position (read-only; :meth:`set_state` overwrites it)."""
        return self._rows[0].copy()

    @property
    def z(self) -> np.ndarray:
        """Scaled velocity ``z = tau dy/dt`` (read-only)."""
        return self._rows[1].copy()

    @property
    def yd(self) -> np.ndarray:
        """Desired velocity (read-only; :meth:`set_state` overwrites it)."""
        return self._rows[2].copy()

    @property
    def ydd(self) -> np.ndarray:
        """Desired acceleration (read-only: the transformation system's output)."""
        return self._rows[3].copy()

    @property
    def phase(self) -> float:
        """The shared phase, wrapped to ``[0, 2 pi)``."""
        return self._phase

    @property
    def total_phase(self) -> float:
        """The unwrapped shared phase, ``phase + 2 pi cycles``."""
        return self._phase + TWO_PI * self.cycles

    @property
    def tau(self) -> float:
        """Time constant ``tau = period / (2 pi)``."""
        return self._tau

    @property
    def filter_changes(self) -> bool:
        """Whether new amplitudes and baselines are approached through the filter."""
        return self._alpha_filter is not None

    @property
    def alpha_filter(self) -> float | None:
        """Gain ``alpha`` of the filter (None without it)."""
        return self._alpha_filter

    @property
    def period(self) -> float:
        """Period in s (read-only; :meth:`set_period` changes it)."""
        return TWO_PI * self._tau

    def set_period(self, period: float) -> None:
        """Change the period (s), keeping position and velocity continuous.

        ``z = tau dy/dt`` is rescaled with ``tau``; the phase runs on at the new rate. The period
        must lie in ``[1e-9, 1e9]`` s; it also bounds the step (at most a twentieth of the
        fastest DOF's cycle).
        """
        tau = bounded_float(period, "period", *TIME_RANGE, why="seconds") / TWO_PI
        if tau == self._tau:
            return  # e.g. a metronome that sets the period at every tick
        self._replace_row(1, self.z * (tau / self._tau))
        self._tau = tau
        # Amplitude and baseline stay: the step kernel's constants need a new step map only.
        self._refresh(constants=False)

    @property
    def frequency(self) -> float:
        """Frequency in Hz (read-only; :meth:`set_frequency` changes it)."""
        return 1.0 / self.period

    def set_frequency(self, frequency: float) -> None:
        """Change the frequency (Hz): :meth:`set_period` of ``1 / frequency``."""
        self.set_period(1.0 / positive_float(frequency, "frequency"))

    @property
    def amplitude(self) -> np.ndarray:
        """Amplitude ``r`` of each DOF now (read-only; :meth:`set_amplitude` changes it)."""
        return self._r.copy()

    def set_amplitude(self, amplitude) -> None:
        """Move the amplitude ``r`` (> 0, one per DOF or one for all).

        With ``filter_changes`` it is the target ``R`` of ``tau dr/dt = alpha (R - r)``
        (:attr:`amplitude_target`); without, ``r`` jumps to it.
        """
        self._r_target = _bounded(
            positive_vector(amplitude, "amplitude", self.n_dof), "amplitude"
        )
        self._r_moving = self._alpha_filter is not None
        if self._alpha_filter is None:
            self._r = self._r_target.copy()
            self._refresh()

    @property
    def baseline(self) -> np.ndarray:
        """Baseline ``g`` of each DOF now (read-only; :meth:`set_baseline` changes it)."""
        return self._g.copy()

    def set_baseline(self, baseline) -> None:
        """Move the baseline ``g``, the oscillation's attractor (the discrete DMP's goal).

        With ``filter_changes`` it is the target ``G`` of ``tau dg/dt = alpha (G - g)``
        (:attr:`baseline_target`); without, ``g`` jumps to it.
        """
        self._g_target = state_vector(baseline, "baseline", self.n_dof)
        self._g_moving = self._alpha_filter is not None
        if self._alpha_filter is None:
            self._g = self._g_target.copy()
            self._refresh()

    @property
    def amplitude_target(self) -> np.ndarray:
        """Amplitude the filtered modulation is heading for, (D,)."""
        return self._r_target.copy()

    @property
    def baseline_target(self) -> np.ndarray:
        """Baseline the filtered modulation is heading for, (D,)."""
        return self._g_target.copy()

    def set_state(self, y: np.ndarray, yd: np.ndarray | None = None) -> None:
        """Overwrite the position (and velocity), e.g. with a measured state or a push.

        Both are checked before either is set: a rejected call leaves the runner as it was.
        """
        y = state_vector(y, "y", self.n_dof)
        yd = None if yd is None else state_vector(yd, "yd", self.n_dof)
        rows = self._rows.copy()
        rows[0] = y
        if yd is not None:
            rows[1] = self._tau * yd
        self._rows = rows
        self._refresh()

    def reset(self) -> None:
        """Go back to the oscillation as started: ``t = 0``, the initial phase and state.

        Period, amplitude, baseline and state are those the runner was started with (changes
        since are undone).
        """
        dmp = self.dmp
        self._build(dmp, *self._started)

    def set_phase(self, phase: float) -> None:
        """Move the oscillation to ``phase`` (rad) on its limit cycle.

        The phase is set (wrapped to ``[0, 2 pi)``; :attr:`cycles` and :attr:`t` are kept) and
        the state is the limit cycle's at that phase for the period, amplitude and baseline now
        in effect (:meth:`RhythmicDMP.limit_cycle_state`): the state of a replay started
        there, as :meth:`RhythmicDMP.start` with ``phase=`` sets it.
        """
        phase = wrapped_phase(phase)
        y, yd = initial_state(
            self.dmp, None, None, phase, self._tau, self._r, self._g, self.phase_offsets
        )
        self._phase = phase
        self._shapes_valid = False
        self._last_shape = None
        self._fast_key = None
        rows = self._rows.copy()
        rows[0] = y
        rows[1] = self._tau * yd
        self._rows = rows
        self._refresh()

    def _refresh(self, constants: bool = True) -> None:
        """Recompute the outputs after a change of state or parameters.

        ``constants=False``: amplitude and baseline are unchanged (the step kernel's constants
        are kept but for their step map).
        """
        self._f = self._forcing(self._phase, 1.0 / self._tau, self._r, 0.0)[0]
        yd, ydd = self._outputs(self._coupling)
        rows = self._rows.copy()
        rows[2], rows[3] = yd, ydd
        self._rows = rows
        if constants:
            self._fixed = np.array([self._r, self._g])
            self._fast_key = None  # the step kernel's constants hold amplitude and baseline

    def _constants(self, dt: float, previous: np.ndarray | None = None) -> np.ndarray:
        """Return the free-running step kernel's packed constants (:func:`periodic_constants`).

        Its step map has the layout ``y, z, f: p0, m0, p1, m1, goal: const``. ``previous``: the
        constants of another step length or period with this amplitude and baseline, of which
        only the step map is replaced (:func:`with_step`).
        """
        step = step_map(self.alpha_z, self.beta_z, self._tau, dt, (*_LAYOUT, (GOAL, "const")))
        if previous is not None:
            return with_step(previous, step)
        return periodic_constants(self._basis, self._weights, self._dof_phase, self._fixed, step)

    def _warm_arguments(self) -> tuple:
        """Arguments of the step kernel of the types a step passes, on a copy of the buffer."""
        return (
            self._phase, 1.0 / self._tau, self._constants(self._tau), self._rows,
            self._shapes.copy(),
        )

    def _free_step(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Take a step without coupling or moving modulation, as one compiled kernel call."""
        key = (dt, self._tau)
        if key != self._fast_key:
            self._check_step(dt)
            # A new dt or period with the same amplitude and baseline: a new step map only.
            self._fast = self._constants(dt, None if self._fast_key is None else self._fast)
            self._fast_key = key
        shapes = self._shapes
        if not self._shapes_valid:
            # The shape at the current phase, as the last step outside the kernel left it.
            _, shapes[0], shapes[1] = self._last_shape
            self._shapes_valid = True
        rate = 1.0 / self._tau
        new_phase = self._phase + dt * rate
        out = periodic_step(new_phase, rate, self._fast, self._rows, shapes)
        self._rows = out
        if new_phase >= TWO_PI:
            wraps = int(np.floor(new_phase / TWO_PI))
            new_phase -= TWO_PI * wraps
            self.cycles += wraps
        self._phase = new_phase
        self._coupling = self._zero
        self.t += dt
        return out[4], out[5], out[6]

    def _check_step(self, dt: float) -> None:
        """Refuse a step outside ``[1e-12 tau, period / (20 max ratio)]`` (see the class)."""
        longest = TWO_PI * self._tau / self._fastest_ratio / MIN_STEPS_PER_DURATION * (1 + 1e-12)
        if not MIN_STEP_RATIO * self._tau <= dt <= longest:
            runner_step(
                dt, self._tau, longest,
                f"a twentieth of the fastest DOF's cycle (period {TWO_PI * self._tau:.4g} s / "
                f"frequency ratio {self._fastest_ratio:g})",
            )

    def _forcing(self, phase: float, rate: float, r: np.ndarray, dr) -> tuple[np.ndarray, ...]:
        """``f = r Phi`` and ``df/dt = dr/dt Phi + r m dPhi/dphi dphi/dt``."""
        last = self._last_shape
        if self._shapes_valid and phase == self._phase:
            # The step kernel left the shape at the current phase in its buffer.
            shape, dshape = self._shapes[0], self._shapes[1]
        elif last is not None and last[0] == phase:
            shape, dshape = last[1], last[2]
        else:
            shape, dshape = grouped_periodic_shape(np.asarray(phase), self._groups, *self._kernels)
            self._last_shape = (phase, shape, dshape)
        rate_term = r * dshape * rate
        return r * shape, rate_term if dr is None else dr * shape + rate_term

    def _filtered(self, value, target, moving, dt):
        """Exact first-order filter over ``dt``: values and rates at both ends."""
        if not moving:
            return value, None, value, None
        rate = self._alpha_filter / self._tau
        decay = np.exp(-rate * dt)
        d0 = rate * (target - value)
        return value, d0, target + (value - target) * decay, d0 * decay

    def _outputs(self, coupling: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        zero = np.zeros(self.n_dof)
        return outputs(
            self.y,
            self.z,
            zero,
            zero,
            self._f + coupling,
            self._g,
            self.alpha_z,
            self.beta_z,
            self._tau,
        )

    def step(
        self,
        dt: float,
        *,
        coupling: np.ndarray | None = None,
        phase_coupling: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance by ``dt`` and return the new desired ``(y, yd, ydd)``.

        Parameters
        ----------
        dt : float
            Step length (> 0); may change from step to step.
        coupling : array (D,), optional
            Term added to ``tau dz/dt``, held over the step.
        phase_coupling : float
            ``C_c`` of ``tau dphi/dt = 1 + C_c``, held over the step (e.g. for synchronisation).
        """
        if not (type(dt) is float and 0.0 < dt < np.inf):
            dt = positive_float(dt, "dt")
        if (
            USE_NUMBA
            and coupling is None
            and phase_coupling == 0.0
            and not self._r_moving
            and not self._g_moving
            and self._bounds is None
        ):
            return self._free_step(dt)
        self._check_step(dt)
        n = self.n_dof
        c_t = np.zeros(n) if coupling is None else state_vector(coupling, "coupling", n)
        c_phase = (
            0.0
            if phase_coupling == 0.0
            else bounded_scalar(phase_coupling, "phase_coupling")
        )
        rate = (1.0 + c_phase) / self._tau
        if self._bounds is not None and self._bounds[4] > 0.0:
            # Phase stopping by the previous step's saturation (dmpkit.primitives.limits).
            error = self._saturation
            rate /= min(1.0 + self._bounds[4] * float(error @ error), STATE_LIMIT)
        r0, dr0, r1, dr1 = self._filtered(self._r, self._r_target, self._r_moving, dt)
        g_quad = self._filtered(self._g, self._g_target, self._g_moving, dt)
        f0, df0 = self._forcing(self._phase, rate, r0, dr0)
        new_phase = self._phase + dt * rate
        f1, df1 = self._forcing(new_phase, rate, r1, dr1)
        if coupling is not None:
            f0, f1 = f0 + c_t, f1 + c_t
        # One matrix gives the exact step and the outputs at its end (step_map).
        layout = _LAYOUT
        rows = [self._rows[0], self._rows[1], f0, df0, f1, df1]
        if g_quad[1] is None:
            layout += ((GOAL, "const"),)
            rows.append(g_quad[0])
        else:
            layout += _MOVING_GOAL
            rows += list(g_quad)
        result = step_map(self.alpha_z, self.beta_z, self._tau, dt, layout) @ np.array(rows)
        if self._bounds is not None:
            y, v, a, saturated = saturate(
                self._bounds, dt, self._rows[0], self._rows[2], result[0], result[2], result[3]
            )
            self._saturation = (result[0] - y) + self._tau * (result[2] - v)
            if saturated:
                # The saturated state is the runner's (z = tau dy/dt).
                result[0], result[1], result[2], result[3] = y, self._tau * v, v, a
        self._r, self._g = r1, g_quad[2]
        self._fixed = np.array([self._r, self._g])
        self._fast_key = None  # the step kernel's constants hold amplitude and baseline
        self._r_moving = self._r_moving and not np.array_equal(r1, self._r_target)
        self._g_moving = self._g_moving and not np.array_equal(self._g, self._g_target)
        wraps = int(np.floor(new_phase / TWO_PI))
        self._phase = new_phase - TWO_PI * wraps
        if wraps and self._last_shape is not None:
            # The kernels are 2 pi periodic: the shape at the wrapped phase is the same.
            self._last_shape = (self._phase, *self._last_shape[1:])
        self.cycles += wraps
        self.t += dt
        self._f = f1 - c_t if coupling is not None else f1
        self._coupling = c_t
        self._shapes_valid = False
        rows = np.empty((7, n))
        rows[:4] = result
        rows[4:] = result[[0, 2, 3]]
        self._rows = rows
        return rows[4], rows[5], rows[6]


def _bounded(values: np.ndarray, name: str) -> np.ndarray:
    """``values`` after checking their magnitude (:func:`~dmpkit._validation.state_vector`)."""
    return state_vector(values, name, values.size)


def _check_oscillation(dmp, tau, amplitude, baseline, start, start_velocity) -> None:
    """Refuse an oscillation outside the runner's accepted ranges (see :class:`RhythmicRunner`)."""
    finite_learned({"weights_": dmp.weights_, "centres_": dmp.centres_, "widths_": dmp.widths_})
    bounded_float(TWO_PI * tau, "period", *TIME_RANGE, why="seconds")
    _bounded(amplitude, "amplitude")
    _bounded(baseline, "baseline")
    n = amplitude.size
    for name, value in (("start", start), ("start_velocity", start_velocity)):
        if value is not None:
            state_vector(value, name, n)
