r"""Learning a discrete DMP while the demonstration is being recorded.

A :class:`StreamingDMP` is fed one sample ``(t, y, yd, ydd)`` at a time and keeps the forcing-term
fit of a :class:`~dmpkit.primitives.discrete.DiscreteDMP` up to date. The movement's expected
duration must be known when recording starts, because it fixes ``tau`` and so the phase of every
sample. Two incremental learners are offered:

* ``"lwr"``: the incremental per-kernel regression of Schaal's reference implementation and of
  Ijspeert et al. [1]_,

  .. math::

      S^2_i \leftarrow \lambda S^2_i + \psi_i \xi^2, \qquad
      S^f_i \leftarrow \lambda S^f_i + \psi_i \xi f, \qquad
      w_i = \frac{S^f_i}{S^2_i + \epsilon},

  on the fixed kernels of the DMP. The goal need not be known: the
  target is affine in the goal, ``f_t = a_t + g b_t``, so the sums of ``a`` and ``b`` are kept
  apart and combined with the goal when weights are asked for (by default the latest sample, which
  is the batch fit's goal once the recording ends). With ``lambda = 1`` the result equals
  ``DiscreteDMP(learner="lwr").fit`` on the whole recording, for recordings with at least
  ``SAMPLES_PER_KERNEL`` (10) samples per kernel; the batch fit interpolates rows between the
  samples of coarser ones, which a stream cannot do ahead of time.
* ``"rfwr"``: one :class:`~dmpkit.learning.rfwr.RFWR` update per row [2]_ (input the phase,
  regressor gate times amplitude), growing its own receptive fields. The target needs the goal,
  which must then be given up front. RFWR adapts its distance metrics and forgetting factors by a
  fixed step per update, so the number of updates per second of movement, not only the data,
  decides what it learns: fed every sample, a synthesised 10 s two-DOF reach recorded at 1e4
  samples collapsed to one field spanning the whole movement (122 % of the extent off) where 1e3
  samples gave 7.6 %. The
  samples are therefore averaged over time bins of ``duration / RFWR_ROWS`` (phase, gate and
  target alike) and each bin is one update: at most :data:`RFWR_ROWS` updates per expected
  duration whatever the sampling rate. A recording sampled more coarsely gives one row per
  sample, as before.

The velocity-form ``schaal2003`` target ``tau yd - z_demo`` is streamed too: ``z_demo`` is
integrated sample by sample with the same exact cubic-Hermite step as the batch fit.

A stream keeps only its sufficient statistics (the per-kernel sums, the last two samples, the
spring state): its memory does not grow with the length of the recording. The regression rows
themselves (:meth:`StreamingDMP.regression_rows`) are kept only on request (``keep_rows=True``).

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
.. [2] Schaal, S., Atkeson, C. G. (1998). Constructive incremental learning from only local
   information. Neural Computation, 10(8), 2047-2084.
"""

from __future__ import annotations

import copy

import numpy as np

from dmpkit._validation import as_float_array, choice, positive_float, vector
from dmpkit.learning.rfwr import RFWR, compile_kernels
from dmpkit.numerics.basis import gaussian_activations, normalized_design
from dmpkit.numerics.linear import cached_hermite_step
from dmpkit.numerics.phase import phase_at
from dmpkit.primitives.discrete import DiscreteDMP, hold_times, transport_weights
from dmpkit.primitives.formulations import get_formulation

STREAM_LEARNERS = ("lwr", "rfwr")
CHUNK = 256
"""Most samples :meth:`StreamingDMP.update` queues before absorbing them in one pass."""
RFWR_ROWS = 1000
"""Most RFWR updates per expected duration of a :class:`StreamingDMP` (samples closer in time are
averaged into one row)."""


def backward_derivative(
    t_past: np.ndarray, v_past: np.ndarray, t: np.ndarray, v: np.ndarray
) -> np.ndarray:
    """Return the derivative of ``v`` at the times ``t`` from the current and earlier samples only.

    Second-order backward differences on a non-uniform grid: with ``h1 = t_k-1 - t_k-2`` and
    ``h2 = t_k - t_k-1``, ``v'_k = v_k-2 h2 / (h1 (h1 + h2)) - v_k-1 (h1 + h2) / (h1 h2)
    + v_k (h1 + 2 h2) / (h2 (h1 + h2))``; a first-order difference at the second sample and 0 at
    the first (a demonstration starts at rest).

    Parameters
    ----------
    t_past, v_past : arrays (P,), (P, D)
        Up to two earlier samples (the history), oldest first.
    t, v : arrays (N,), (N, D)
        The new samples.

    Returns
    -------
    array (N, D)
    """
    times = np.concatenate([t_past, t])
    values = np.concatenate([v_past, v])
    out = np.zeros_like(values)
    if times.size > 1:
        out[1] = (values[1] - values[0]) / (times[1] - times[0])
    if times.size > 2:
        h1 = (times[1:-1] - times[:-2])[:, None]
        h2 = (times[2:] - times[1:-1])[:, None]
        out[2:] = (
            values[:-2] * h2 / (h1 * (h1 + h2))
            - values[1:-1] * (h1 + h2) / (h1 * h2)
            + values[2:] * (h1 + 2 * h2) / (h2 * (h1 + h2))
        )
    return out[t_past.size :]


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
    keep_rows : bool
        Also keep every regression row, for :meth:`regression_rows` (memory then grows with the
        stream); by default only the sufficient statistics of the fit are kept.

    Attributes
    ----------
    n_samples_ : int

    Notes
    -----
    :meth:`update` checks each sample at once and absorbs samples in chunks of up to
    :data:`CHUNK` (one vectorised :meth:`extend`), so the Python cost per sample is that of its
    checks; every result (:meth:`forcing_basis`, :meth:`to_dmp`, ...) absorbs the pending
    samples first, and the result is the same as absorbing them one by one.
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
        keep_rows: bool = False,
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
        # A copy: the caller's array may change later; the stream's goal must not.
        self.goal = None if goal is None else np.array(as_float_array(goal, "goal", ndim=(0, 1)))
        self.rfwr_params = dict(rfwr_params or {})
        if learner == "rfwr":
            compile_kernels()  # before the first sample, not inside the stream
        self.keep_rows = bool(keep_rows)
        self.hold = positive_float(getattr(dmp, "hold", 0.0), "hold", allow_zero=True)
        self.form = get_formulation(dmp.formulation)
        self.system = dmp.phase_system
        self.alpha_z = positive_float(dmp.alpha_z, "alpha_z")
        self.beta_z = self.alpha_z / 4.0 if dmp.beta_z is None else float(dmp.beta_z)
        self.stiffness = self.alpha_z * self.beta_z
        self.tau = dmp.tau_for(self.duration)
        # The batch fit's kernels, with its hold kernel where it has one.
        self.centres, self.widths, _ = dmp._kernel_layout(dmp._config())
        self._absorbed = 0
        self._pending: list[tuple] = []

    @property
    def n_samples_(self) -> int:
        """Samples streamed so far."""
        return self._absorbed + len(self.__dict__.get("_pending", ()))

    def __getstate__(self) -> dict:
        """Return the state to pickle, with the queued samples absorbed first."""
        self._flush()
        return self.__dict__.copy()

    # ------------------------------------------------------------------ streaming
    def update(
        self,
        t: float,
        y: np.ndarray,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
    ) -> StreamingDMP:
        """Add one sample of the demonstration.

        Parameters
        ----------
        t : float
            Sample time, increasing from sample to sample (the first sample is the start): the
            time itself, not the step since the previous sample, as for ``fit(t, y)`` and for
            :meth:`OnlineRhythmicLearner.update
            <dmpkit.primitives.rhythmic_online.OnlineRhythmicLearner.update>`.
        y : array (D,)
            Position.
        yd, ydd : arrays (D,), optional
            Velocity and acceleration. When missing they are estimated from the samples so far by
            second-order backward differences (:func:`backward_derivative`; no look-ahead, so
            the estimate lags and is noisier than the batch fit's differentiation). Give both or
            neither for a consistent stream.

        Returns
        -------
        self
        """
        t = float(as_float_array(t, "t", ndim=0))
        sample = [t, np.array(as_float_array(y, "y", ndim=(0, 1)), ndmin=1)]
        for name, value in (("yd", yd), ("ydd", ydd)):
            sample.append(
                None if value is None
                else np.array(as_float_array(value, name, ndim=(0, 1)), ndmin=1)
            )
        pending = self._pending
        first = pending[0] if pending else None
        n_dof = self.n_dof if self._absorbed else (first[1].size if first else sample[1].size)
        for name, arr in zip(("y", "yd", "ydd"), sample[1:], strict=True):
            if arr is not None and arr.shape != (n_dof,):
                raise ValueError(f"{name} must have {n_dof} entries (one per DOF), got {arr.shape}")
        last = pending[-1][0] if pending else (self._t_last if self._absorbed else -np.inf)
        if not t > last:
            raise ValueError(f"t must increase from sample to sample, got {t} after {last}")
        if first is not None and (first[2] is None, first[3] is None) != (
            sample[2] is None,
            sample[3] is None,
        ):
            self._flush()  # a chunk gives derivatives for all of its rows or for none
        self._pending.append(tuple(sample))
        if len(self._pending) >= CHUNK:
            self._flush()
        return self

    def _flush(self) -> None:
        """Absorb the samples :meth:`update` has checked and queued."""
        pending = self.__dict__.get("_pending")
        if not pending:
            return
        self._pending = []
        columns = list(zip(*pending, strict=True))
        derivatives = [None if col[0] is None else np.array(col) for col in columns[2:]]
        self._absorb(np.array(columns[0]), np.array(columns[1]), *derivatives)

    def extend(
        self,
        t: np.ndarray,
        y: np.ndarray,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
    ) -> StreamingDMP:
        """Add a chunk of consecutive samples: the same as :meth:`update` on each row in turn.

        Parameters
        ----------
        t : array (N,)
        y : array (N, D)
        yd, ydd : arrays (N, D), optional
        """
        self._flush()
        return self._absorb(t, y, yd, ydd)

    def _absorb(self, t, y, yd, ydd) -> StreamingDMP:
        t = as_float_array(t, "t", ndim=1)
        y = as_float_array(y, "y", ndim=2)
        if t.size == 0:
            raise ValueError("t must hold at least one sample, got an empty chunk")
        if self._absorbed and y.shape[1:] != (self.n_dof,):
            raise ValueError(f"y must have {self.n_dof} DOF per row, got shape {y.shape}")
        if y.shape[0] != t.size:
            raise ValueError(f"y must have one row per time ({t.size}), got shape {y.shape}")
        t_hist, y_hist, yd_hist = self._history if self._absorbed else (t[:0], y[:0], y[:0])
        if yd is None:
            yd = backward_derivative(t_hist, y_hist, t, y)
        yd = as_float_array(yd, "yd", ndim=2)
        if ydd is None and not self.form.velocity_form:
            ydd = backward_derivative(t_hist, yd_hist, t, yd)
        if self._absorbed == 0:
            self._start(float(t[0]), y[0], yd[0])
        previous = self._t_last if self._absorbed else -np.inf
        steps = np.diff(np.concatenate([[previous], t]))
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0))
            before = previous if k == 0 else t[k - 1]
            raise ValueError(f"t must increase from sample to sample, got {t[k]} after {before}")
        for name, arr in (("y", y), ("yd", yd)):
            if arr.shape != (t.size, self.n_dof):
                raise ValueError(
                    f"{name} must have shape ({t.size}, {self.n_dof}) (one row per sample, "
                    f"y must have {self.n_dof} DOF), got {arr.shape}"
                )
        if ydd is not None:
            ydd = as_float_array(ydd, "ydd", ndim=2)
            if ydd.shape != y.shape:
                raise ValueError(f"ydd must have shape {y.shape}, got {ydd.shape}")
        states = phase_at(self.system, t - self._t0, self.tau)
        s, gate = self.system.phase(states), self.system.gate(states)
        a, b = self._target_parts(t - self._t0, s, y, yd, ydd)
        self._add_rows(s, gate, a, b, t - self._t0)
        self._t_last = float(t[-1])
        self._y_last, self._yd_last = y[-1].copy(), yd[-1].copy()
        self._history = (
            np.concatenate([t_hist, t])[-2:],
            np.concatenate([y_hist, y])[-2:],
            np.concatenate([yd_hist, yd])[-2:],
        )
        self._absorbed += t.size
        return self

    def _start(self, t: float, y: np.ndarray, yd: np.ndarray) -> None:
        self.n_dof = y.size
        if self.goal is not None:
            self.goal = vector(self.goal, "goal", self.n_dof)
        self._t0 = t
        self._start_y = y.copy()
        self._start_yd = yd.copy()
        self._z_a = None
        self._z_b = 0.0
        n_basis = self.centres.size
        self._rows: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self._s2 = np.zeros(n_basis)
        self._sa = np.zeros((self.n_dof, n_basis))
        self._sb = np.zeros(n_basis)
        if self.learner == "rfwr":
            params = {"init_D": 3e4, "init_alpha": 5.0, "w_gen": 0.2, **self.rfwr_params}
            self._rfwr = RFWR(**params)
            # The open time bin: its index and the sums (count, s, gate, target) of its samples.
            self._bin = (-1, 0, 0.0, 0.0, np.zeros(self.n_dof))

    def _target_parts(self, elapsed, s, y, yd, ydd) -> tuple[np.ndarray, np.ndarray]:
        """``target - offset = a + g b`` for each sample (the batch fit's target).

        ``a`` (N, D), ``b`` (N,).
        """
        k, az, tau = self.stiffness, self.alpha_z, self.tau
        if self.form.velocity_form:
            z_a, z_b = self._advance_spring(elapsed, y, yd)
            return tau * yd - z_a, -z_b
        a = tau**2 * ydd + k * y + az * tau * yd
        # Minus the offset O = c s (g - y0): its y0 part joins a, its g part joins b.
        c = self.form.spring_coefficient(k)
        offset = c * s
        if self.form.transport:
            # And the minimum-jerk transport (g - y0) q as the batch fit subtracts it, on the
            # time-spaced kernels (gate = s on the exponential phase).
            carried = transport_weights(
                self.system, az, self.beta_z, self.template.convergence, self.centres, self.widths
            )
            offset = offset + normalized_design(s, self.centres, self.widths, s) @ carried
        return a + self._start_y * offset[:, None], -k - offset

    def _advance_spring(self, elapsed, y, yd) -> tuple[np.ndarray, np.ndarray]:
        """Integrate ``z_demo = z_a + g z_b`` of ``tau dz/dt = alpha_z (beta_z (g - y) - z)``.

        By the exact step for cubic-Hermite inputs (as the batch fit); ``z_a`` carries ``y`` and
        ``z(0) = tau yd(0)``, ``z_b`` the goal.
        """
        k, tau = self.stiffness, self.tau
        a = np.array([[-self.alpha_z / tau]])
        b = np.array([[-k / tau, k / tau]])
        z_a = np.empty_like(y)
        z_b = np.empty(elapsed.size)
        for i in range(elapsed.size):
            if self._z_a is None:
                self._z_a = tau * yd[i]
            else:
                phi, gamma = self._spring_step(a, b, float(elapsed[i] - self._elapsed))
                # Columns of gamma: input 0 is y (value and slope at both ends), input 1 the goal.
                y_lo, yd_lo = (self._y_last, self._yd_last) if i == 0 else (y[i - 1], yd[i - 1])
                quad = np.stack([y_lo, yd_lo, y[i], yd[i]])
                self._z_a = phi[0, 0] * self._z_a + gamma[0, :4] @ quad
                self._z_b = phi[0, 0] * self._z_b + gamma[0, 4] + gamma[0, 6]
            self._elapsed = float(elapsed[i])
            z_a[i], z_b[i] = self._z_a, self._z_b
        return z_a, z_b

    def _spring_step(self, a: np.ndarray, b: np.ndarray, h: float):
        """Return the step matrices for a step ``h``.

        The previous step's are reused when ``h`` equals it to 1e-9 (uniform sampling whose steps
        differ only by rounding).
        """
        cached = getattr(self, "_step", None)
        if cached is None or abs(h - cached[0]) > 1e-9 * cached[0]:
            cached = (h, *cached_hermite_step(a, b, h))
            self._step = cached
        return cached[1], cached[2]

    def _add_rows(
        self, s: np.ndarray, gate: np.ndarray, a: np.ndarray, b: np.ndarray, elapsed: np.ndarray
    ) -> None:
        if self.keep_rows:
            self._rows.append((s, gate, a, b))
        if self.learner == "lwr":
            # S <- lambda S + row, once per row in order: older rows carry lambda^(age).
            decay = self.forgetting ** np.arange(s.size - 1, -1, -1, dtype=float)
            psi = gaussian_activations(s, self.centres, self.widths) * decay[:, None]
            total = self.forgetting**s.size
            self._s2 = total * self._s2 + gate**2 @ psi
            self._sa = total * self._sa + (a * gate[:, None]).T @ psi
            self._sb = total * self._sb + (gate * b) @ psi
            return
        # Time bins of duration / RFWR_ROWS: every bin but the last is complete and becomes one
        # row (the means of its samples); the last stays open for the next samples.
        index = np.floor(elapsed * (RFWR_ROWS / self.duration)).astype(np.int64)
        open_index, count, s_sum, gate_sum, target_sum = self._bin
        target = a + b[:, None] * self.goal
        if open_index >= 0:
            index = np.concatenate([[open_index], index])
            weights = np.concatenate([[count], np.ones(s.size)])
            s = np.concatenate([[s_sum], s])
            gate = np.concatenate([[gate_sum], gate])
            target = np.concatenate([target_sum[None, :], target])
        else:
            weights = np.ones(s.size)
        starts = np.flatnonzero(np.concatenate([[True], index[1:] != index[:-1]]))
        sums = [np.add.reduceat(v, starts, axis=0) for v in (weights, s, gate, target)]
        self._bin = (int(index[-1]), *(v[-1] for v in sums))
        if starts.size > 1:
            self._fit_rfwr(self._rfwr, *(v[:-1] for v in sums))

    def _fit_rfwr(self, model: RFWR, count, s_sum, gate_sum, target_sum) -> None:
        """One RFWR update per time bin, with the means of its samples."""
        amp = self.form.amplitude(self.goal, self._start_y, self.stiffness)
        s, gate, target = s_sum / count, gate_sum / count, target_sum / count[:, None]
        model.partial_fit(s[:, None], target, regressor=gate[:, None] * amp)

    # ------------------------------------------------------------------ results
    def _goal_now(self) -> np.ndarray:
        return self._y_last if self.goal is None else self.goal

    def _completed(self) -> StreamingDMP:
        """Return this stream as ``DiscreteDMP.fit`` would see the recording if it ended now.

        Followed, when the DMP's ``hold`` is positive, by the rest rows of
        :func:`~dmpkit.primitives.discrete.hold_times`. The stream itself is left unchanged.
        """
        self._flush()
        if self.n_samples_ == 0:
            raise ValueError("no sample yet: call update(t, y, yd, ydd) first")
        if self.hold == 0.0 or self.n_samples_ < 2:
            return self
        done = copy.deepcopy(self)
        done.hold = 0.0
        times = hold_times(self._t_last, self._t_last - self._t0, self.n_samples_, self.hold)
        rest = np.zeros((times.size, self.n_dof))
        done.extend(times, np.broadcast_to(self._y_last, rest.shape), rest, rest)
        return done

    def regression_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the rows ``(s, xi, target)`` of the samples so far, with the current goal.

        The phase, the regressor gate times amplitude and the target minus the formulation's offset,
        as ``DiscreteDMP.fit`` regresses them (arrays (T,), (T, D), (T, D)), including the rows at
        rest that the DMP's ``hold`` adds after the end. Needs ``keep_rows=True``.
        """
        if not self.keep_rows:
            raise ValueError(
                "regression_rows needs StreamingDMP(..., keep_rows=True): by default a stream "
                "keeps only the sufficient statistics of its fit, not its rows"
            )
        done = self._completed()
        if done is not self:
            return done.regression_rows()
        goal = self._goal_now()
        amp = self.form.amplitude(goal, self._start_y, self.stiffness)
        s, gate, a, b = (np.concatenate(parts) for parts in zip(*self._rows, strict=True))
        return s, gate[:, None] * amp, a + b[:, None] * goal

    def forcing_basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the current ``(centres, widths, weights)`` of the forcing term.

        As if the recording ended now, see :meth:`regression_rows`.
        """
        done = self._completed()
        if done is not self:
            return done.forcing_basis()
        if self.learner == "rfwr":
            model = self._rfwr
            if self._bin[1] > 0:  # the open bin's row, on a copy: the stream goes on unchanged
                model = copy.deepcopy(model)
                self._fit_rfwr(model, *(np.array([v]) for v in self._bin[1:]))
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
        """Return a fitted :class:`DiscreteDMP` with the forcing term learned so far.

        With the recorded start, the goal (given, or the latest sample), the first velocity and
        the expected duration. Refused below 3 samples, as ``DiscreteDMP.fit`` refuses them.
        """
        if self.n_samples_ < 3:
            raise ValueError(
                f"to_dmp needs at least 3 samples, got {self.n_samples_}: a shorter recording "
                "fixes no movement (DiscreteDMP.fit refuses it too)"
            )
        centres, widths, weights = self.forcing_basis()
        dmp = copy.deepcopy(self.template)
        if self.learner == "rfwr":
            # Its kernels are RFWR's own fields, as DiscreteDMP(learner="rfwr") would fit them.
            dmp.set_params(learner="rfwr")
            if dmp.objective == "replay" or dmp.forcing_weight == "gcv":
                dmp.set_params(objective="auto", forcing_weight=1e-6)
        dmp.centres_, dmp.widths_, dmp.weights_ = centres, widths, weights
        dmp.start_ = self._start_y.copy()
        dmp.goal_ = self._goal_now().copy()
        dmp.start_velocity_ = self._start_yd.copy()
        dmp.duration_ = self.duration
        return dmp
