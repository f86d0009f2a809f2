"""Learning a discrete DMP while the demonstration is being recorded.

A :class:`StreamingDMP` is fed one sample ``(t, y, yd, ydd)`` at a time and keeps the forcing-term
fit of a :class:`~dmpkit.primitives.discrete.DiscreteDMP` up to date. The movement's expected
duration must be known when recording starts, because it fixes ``tau`` and so the phase of every
sample (SPEC 1.3). Two incremental learners are offered:

* ``"lwr"``: DCP07's incremental per-kernel regression (SPEC 1.2),
  ``S2_i <- lambda S2_i + psi_i xi^2``, ``Sf_i <- lambda Sf_i + psi_i xi f``,
  ``w_i = Sf_i / (S2_i + eps)``, on the fixed kernels of the DMP. The goal need not be known: the
  target is affine in the goal, ``f_t = a_t + g b_t``, so the sums of ``a`` and ``b`` are kept
  apart and combined with the goal when weights are asked for (by default the latest sample, which
  is the batch fit's goal once the recording ends). With ``lambda = 1`` the result equals
  ``DiscreteDMP(learner="lwr").fit`` on the whole recording.
* ``"rfwr"``: one :func:`~dmpkit.learning.rfwr.RFWR` update per sample (input the phase,
  regressor gate times amplitude), growing its own receptive fields. The target needs the goal,
  which must then be given up front.

The velocity-form ``schaal2003`` target ``tau yd - z_demo`` is streamed too: ``z_demo`` is
integrated sample by sample with the same exact cubic-Hermite step as the batch fit.
"""

from __future__ import annotations

import copy

import numpy as np

from dmpkit._validation import as_float_array, choice, positive_float, vector
from dmpkit.learning.rfwr import RFWR
from dmpkit.numerics.basis import centres_in_time, gaussian_activations
from dmpkit.numerics.linear import cached_hermite_step
from dmpkit.numerics.phase import phase_at
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.primitives.formulations import get_formulation

STREAM_LEARNERS = ("lwr", "rfwr")


class StreamingDMP:
    """Incremental fit of a discrete DMP's forcing term from a stream of samples.

    Parameters
    ----------
    dmp : DiscreteDMP
        Supplies the hyperparameters (formulation, gains, ``n_basis``, ``width_scale``,
        ``convergence``); it is not modified.
    duration : float
        Expected duration of the demonstration, which fixes ``tau``.
    learner : {"lwr", "rfwr"}
    goal : array (D,), optional
        The demonstration's goal. Required for ``"rfwr"``; for ``"lwr"`` the latest sample is used
        when omitted.
    forgetting : float
        ``lambda`` of the incremental LWR sums (1: no forgetting, the batch result).
    rfwr_params : dict, optional
        Hyperparameters of the RFWR model. Defaults: ``init_D=3e4``, ``init_alpha=5``,
        ``w_gen=0.2``: wider initial fields than :func:`~dmpkit.learning.rfwr.fit_forcing_rfwr`
        uses, because a single pass in time order gives each field only the samples of its own
        stretch of the movement, and a field is used only once it is trustworthy.

    Attributes
    ----------
    n_samples_ : int
    """

    def __init__(
        self,
        dmp: DiscreteDMP,
        duration: float,
        *,
        learner: str = "lwr",
        goal: np.ndarray | None = None,
        forgetting: float = 1.0,
        rfwr_params: dict | None = None,
    ) -> None:
        if not isinstance(dmp, DiscreteDMP):
            raise TypeError(f"dmp must be a DiscreteDMP, got {type(dmp).__name__}")
        self.template = copy.deepcopy(dmp)
        self.duration = positive_float(duration, "duration")
        self.learner = choice(learner, "learner", STREAM_LEARNERS)
        self.forgetting = positive_float(forgetting, "forgetting")
        if self.forgetting > 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {self.forgetting}")
        if learner == "rfwr" and goal is None:
            raise ValueError("goal is required by the 'rfwr' learner: its targets depend on it")
        self.goal = None if goal is None else as_float_array(goal, "goal", ndim=(0, 1))
        self.rfwr_params = dict(rfwr_params or {})
        self.form = get_formulation(dmp.formulation)
        self.system = dmp.phase_system
        self.alpha_z = positive_float(dmp.alpha_z, "alpha_z")
        self.beta_z = self.alpha_z / 4.0 if dmp.beta_z is None else float(dmp.beta_z)
        self.stiffness = self.alpha_z * self.beta_z
        self.tau = dmp.tau_for(self.duration)
        self.centres, self.widths = centres_in_time(
            self.system, dmp.n_basis, dmp.width_scale, dmp.convergence
        )
        self.n_samples_ = 0

    # ------------------------------------------------------------------ streaming
    def update(
        self,
        t: float,
        y: np.ndarray,
        yd: np.ndarray,
        ydd: np.ndarray | None = None,
    ) -> StreamingDMP:
        """Add one sample of the demonstration.

        Parameters
        ----------
        t : float
            Sample time, increasing from sample to sample (the first sample is the start).
        y, yd : arrays (D,)
            Position and velocity.
        ydd : array (D,), optional
            Acceleration; required by the acceleration-form formulations.

        Returns
        -------
        self
        """
        t = float(as_float_array(t, "t", ndim=0))
        if self.n_samples_ == 0:
            y = np.atleast_1d(as_float_array(y, "y", ndim=(0, 1)))
            self._start(t, y)
        elif t <= self._t_last:
            raise ValueError(f"t must increase from sample to sample, got {t} after {self._t_last}")
        y = vector(y, "y", self.n_dof)
        yd = vector(yd, "yd", self.n_dof)
        if self.n_samples_ == 0:
            self._start_yd = yd.copy()
        if self.form.velocity_form:
            ydd = None if ydd is None else vector(ydd, "ydd", self.n_dof)
        elif ydd is None:
            raise ValueError(f"ydd is required by the {self.form.name!r} formulation")
        else:
            ydd = vector(ydd, "ydd", self.n_dof)
        elapsed = t - self._t0
        state = phase_at(self.system, np.array([elapsed]), self.tau)
        s = float(self.system.phase(state)[0])
        gate = float(self.system.gate(state)[0])
        a, b = self._target_parts(elapsed, s, y, yd, ydd)
        self._add_row(s, gate, a, b)
        self._t_last = t
        self._y_last, self._yd_last = y, yd
        self.n_samples_ += 1
        return self

    def _start(self, t: float, y: np.ndarray) -> None:
        self.n_dof = y.size
        if self.goal is not None:
            self.goal = vector(self.goal, "goal", self.n_dof)
        self._t0 = t
        self._start_y = y.copy()
        self._z_a = None
        self._z_b = 0.0
        n_basis = self.centres.size
        self._rows: list[tuple[float, float, np.ndarray, float]] = []
        self._s2 = np.zeros(n_basis)
        self._sa = np.zeros((self.n_dof, n_basis))
        self._sb = np.zeros(n_basis)
        if self.learner == "rfwr":
            params = {"init_D": 3e4, "init_alpha": 5.0, "w_gen": 0.2, **self.rfwr_params}
            self._rfwr = RFWR(**params)

    def _target_parts(self, elapsed, s, y, yd, ydd) -> tuple[np.ndarray, float]:
        """``target - offset = a + g b`` for this sample (the batch fit's target, SPEC 1.2)."""
        k, az, tau = self.stiffness, self.alpha_z, self.tau
        y0 = self._start_y
        if self.form.velocity_form:
            self._advance_spring(elapsed, y, yd)
            return tau * yd - self._z_a, -self._z_b
        a = tau**2 * ydd + k * y + az * tau * yd
        b = -k
        if self.form.spring_cancelling:
            a = a - k * y0 * s
            b = b + k * s
        return a, b

    def _advance_spring(self, elapsed: float, y: np.ndarray, yd: np.ndarray) -> None:
        """``z_demo = z_a + g z_b`` of ``tau dz/dt = alpha_z (beta_z (g - y) - z)`` by the exact
        step for cubic-Hermite inputs; ``z_a`` carries ``y`` and ``z(0) = tau yd(0)``, ``z_b`` the
        goal."""
        if self._z_a is None:
            self._z_a = self.tau * yd
            self._elapsed = elapsed
            return
        k, tau = self.stiffness, self.tau
        a = np.array([[-self.alpha_z / tau]])
        b = np.array([[-k / tau, k / tau]])
        phi, gamma = cached_hermite_step(a, b, elapsed - self._elapsed)
        # Columns of gamma: input 0 is y (value and slope at both ends), input 1 the goal.
        g_y, g_g = gamma[0, :4], gamma[0, 4:]
        quad = np.stack([self._y_last, self._yd_last, y, yd])
        self._z_a = phi[0, 0] * self._z_a + g_y @ quad
        self._z_b = phi[0, 0] * self._z_b + g_g @ np.array([1.0, 0.0, 1.0, 0.0])
        self._elapsed = elapsed

    def _add_row(self, s: float, gate: float, a: np.ndarray, b: float) -> None:
        self._rows.append((s, gate, a, b))
        if self.learner == "lwr":
            lam = self.forgetting
            psi = gaussian_activations(np.array(s), self.centres, self.widths)
            self._s2 = lam * self._s2 + psi * gate**2
            self._sa = lam * self._sa + np.outer(a * gate, psi)
            self._sb = lam * self._sb + psi * gate * b
            return
        goal = self.goal
        amp = self.form.amplitude(goal, self._start_y, self.stiffness)
        self._rfwr.partial_fit(np.array([s]), a + goal * b, regressor=gate * amp)

    # ------------------------------------------------------------------ results
    def _goal_now(self) -> np.ndarray:
        return self._y_last if self.goal is None else self.goal

    def regression_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rows ``(s, xi, target)`` of the samples so far, with the current goal: the phase,
        the regressor gate times amplitude and the target minus the formulation's offset, as
        ``DiscreteDMP.fit`` regresses them (arrays (T,), (T, D), (T, D))."""
        if self.n_samples_ == 0:
            raise ValueError("no sample yet: call update(t, y, yd, ydd) first")
        goal = self._goal_now()
        amp = self.form.amplitude(goal, self._start_y, self.stiffness)
        s = np.array([row[0] for row in self._rows])
        gate = np.array([row[1] for row in self._rows])
        a = np.array([row[2] for row in self._rows])
        b = np.array([row[3] for row in self._rows])
        return s, gate[:, None] * amp, a + b[:, None] * goal

    def forcing_basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The current ``(centres, widths, weights)`` of the forcing term."""
        if self.n_samples_ == 0:
            raise ValueError("no sample yet: call update(t, y, yd, ydd) first")
        if self.learner == "rfwr":
            model = self._rfwr
            keep = model.trustworthy_
            if not np.any(keep):
                raise ValueError("RFWR has no trustworthy receptive field yet: stream more samples")
            c = model.centres_[keep, 0]
            order = np.argsort(c)
            widths = 0.5 * model.distance_metrics_[keep, 0, 0]
            weights = model.slopes_[keep, :, 0].T
            return c[order], widths[order], weights[:, order]
        goal = self._goal_now()
        amp = self.form.amplitude(goal, self._start_y, self.stiffness)
        num = amp[:, None] * (self._sa + goal[:, None] * self._sb[None, :])
        den = amp[:, None] ** 2 * self._s2[None, :] + 1e-10
        return self.centres.copy(), self.widths.copy(), num / den

    def to_dmp(self) -> DiscreteDMP:
        """A fitted :class:`DiscreteDMP` with the forcing term learned so far, the recorded start,
        the goal (given, or the latest sample), the first velocity and the expected duration."""
        centres, widths, weights = self.forcing_basis()
        dmp = copy.deepcopy(self.template)
        dmp.centres_, dmp.widths_, dmp.weights_ = centres, widths, weights
        dmp.start_ = self._start_y.copy()
        dmp.goal_ = self._goal_now().copy()
        dmp.start_velocity_ = self._start_yd.copy()
        dmp.duration_ = self.duration
        return dmp
