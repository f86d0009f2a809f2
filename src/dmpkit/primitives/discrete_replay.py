r"""Fitting a discrete DMP by its replay: the design matrix and the fit's linear operator.

For a fixed start, goal, duration and time grid the replay of the transformation system of
Ijspeert et al. (2013) [1]_ is an affine function of the weights: the positions are a linear
filter of the gated, normalised basis plus the responses to the start, start velocity, goal and
offset. :func:`replay_design` builds that design by one exact-filter pass per kernel, so the
weights that minimise the replay's position error are one linear least-squares problem; with the
derivatives computed linearly from the positions the whole fit is a linear map of the recording
(:func:`replay_fit_operator`).

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

import functools
import itertools
import threading
import warnings

import numpy as np

from dmpkit._jit import USE_NUMBA
from dmpkit.data.differentiation import (
    KEPT_GRID_SAMPLES,
    checked_transposed_derivatives,
    differentiate,
    is_uniform,
)
from dmpkit.data.trajectory import Trajectory
from dmpkit.learning.gcv import GCV_GRID, GcvSystem, best_weights, gcv_scores, solve_at
from dmpkit.learning.lwr import amplitude_factors, amplitude_sums, per_amplitude
from dmpkit.numerics.basis import normalized_design
from dmpkit.numerics.linear import (
    cached_hermite_step,
    gated_basis_filter,
    hermite_step_matrices,
    kernel_slope_mean,
    propagate,
)
from dmpkit.numerics.phase import (
    PhaseSystem,
    phase_at,
)
from dmpkit.numerics.transformation import (
    GOAL,
    U_Y,
    U_Z,
    input_contribution,
    step_matrices,
    step_matrices_for,
)
from dmpkit.primitives.discrete_plan import DegenerateAmplitudeWarning
from dmpkit.primitives.formulations import Formulation

DEFAULT_FORCING_WEIGHT = 1e-6
"""``DiscreteDMP``'s default ``forcing_weight``; with ``"gcv"`` the hold's forcing rows keep it."""
HOLD_SPACING = 4
"""The rows of the learned hold at the goal are this many demo sample steps apart."""
HOLD_FORCING_WEIGHT = 100.0
"""In the ``"replay"`` objective the forcing rows of the hold weigh this much more than those of
the recording (on LASA the largest drift from the goal after the duration falls from 90 % to 19 %
of the extent, that of the forcing fit being 38 %; the reproduction errors are unchanged)."""
HOLD_POSITION_WEIGHT = 1e-5
"""With a hold kernel, the ``"replay"`` objective's hold is position rows at the goal, each
weighing this much of a recording's row (on LASA, 50 kernels: the worst reproduction error falls
from 0.054 % to 0.049 % of the extent, the median from 0.0196 % to 0.0188 %, the largest drift
from the goal after the duration from 22 % to 15.5 %)."""
SAMPLES_PER_KERNEL = 10
"""A demonstration with fewer samples than this per kernel is fitted on rows interpolated onto
a finer grid, so the forcing term is constrained between its samples too."""


def _as_demos(t, y, yd, ydd) -> list[Trajectory]:
    """Normalise ``fit``'s arguments to a list of trajectories (derivatives as given)."""
    if isinstance(t, Trajectory) or (
        isinstance(t, (list, tuple)) and len(t) > 0 and isinstance(t[0], Trajectory)
    ):
        demos = [t] if isinstance(t, Trajectory) else list(t)
        for k, demo in enumerate(demos):
            if not isinstance(demo, Trajectory):
                raise TypeError(f"t[{k}] must be a Trajectory, got {type(demo).__name__}")
            demo.checked("t" if isinstance(t, Trajectory) else f"t[{k}]")
        if y is not None or yd is not None or ydd is not None:
            raise ValueError("y, yd and ydd must not be given together with Trajectory demos")
    elif isinstance(t, (list, tuple)) and len(t) == 0:
        raise ValueError("t must hold at least one demonstration, got an empty sequence")
    else:
        if y is None:
            raise ValueError("y is required when t is an array of times")
        demos = [Trajectory(t, y, yd, ydd)]
    for demo in demos:
        _warn_offset(demo)
    return demos


OFFSET_RESOLUTION = 1e-6
"""Coarsest resolution, as a fraction of a demonstration's extent, that the spacing of doubles at
its positions may have before ``fit`` warns (:func:`_warn_offset`)."""


def _warn_offset(demo: Trajectory) -> None:
    """Warn when the positions' offset leaves too little precision for their extent.

    A reach of extent 1 recorded at an offset of 1e12 is stored to one ulp, 1.2e-4, and its fit
    and replay in absolute coordinates lose more (3.8e-3 of the extent, measured on a
    minimum-jerk reach of 300 samples; 4.9e-6 at 1e9, where no warning is given).
    The warning fires where ``spacing(max |y|) / extent`` exceeds :data:`OFFSET_RESOLUTION`
    (an offset of about 8e9 for a unit extent).
    """
    extent = demo.extent
    offset = float(np.max(np.abs(demo.y)))
    if extent > 0 and np.spacing(offset) > OFFSET_RESOLUTION * extent:
        warnings.warn(
            f"the demonstration lies at an offset of {offset:.3g} for an extent of {extent:.3g}: "
            f"one double step there is {np.spacing(offset) / extent:.2g} of the extent, and the "
            "fit and replay lose accuracy; subtract the offset (e.g. the start) before fitting",
            RuntimeWarning,
            stacklevel=4,
        )


def _replay_objective(grams, rhss, replays, forcing_weight):
    """Return the normal equations of ``|e_replay|^2 / S_p + mu |e_forcing|^2 / S_f``.

    One set per demonstration.

    ``S_p`` and ``S_f`` are the summed traces of the replay and forcing Gram matrices, so
    ``mu`` (``forcing_weight``) is dimensionless; the result is scaled by ``S_p``.
    """
    mu = _forcing_scale([g for g, _ in replays], grams, forcing_weight)
    return (
        [gp + mu * gf for (gp, _), gf in zip(replays, grams, strict=True)],
        [rp + mu * rf for (_, rp), rf in zip(replays, rhss, strict=True)],
    )


def _forcing_scale(replay_grams, forcing_grams, forcing_weight: float) -> float:
    """Return ``mu = forcing_weight S_p / S_f`` of :func:`_replay_objective` (0 if ``S_f = 0``)."""
    scale_p = sum(np.trace(g) for g in replay_grams)
    scale_f = sum(np.trace(g) for g in forcing_grams)
    return forcing_weight * scale_p / scale_f if scale_f > 0 else 0.0


_POSITION = np.array([1.0, 0.0])
"""The position row of the transformation system's state ``(y, z)``."""


def replay_design(
    form: Formulation,
    system: PhaseSystem,
    alpha_z: float,
    beta_z: float,
    tau: float,
    times: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    start: np.ndarray,
    start_velocity: np.ndarray,
    goal: np.ndarray,
    transport: np.ndarray | None = None,
    *,
    states: np.ndarray | None = None,
    basis: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the replay's positions at ``times`` as an affine function of the weights.

    For a fixed start, goal and ``tau`` the transformation system is linear and the forcing input
    is linear in the weights, so the replay of DOF ``j`` is

    .. math::

        y_j(t_k) = y^{\mathrm{free}}_j(t_k) + A_j \sum_i M_{ki} w_{ji},

    with ``y_free`` the replay with every weight zero and column ``M_{:, i}`` the response of the
    transformation system to the gated basis function ``gate(t) B_i(s(t))`` alone. By
    superposition ``y_free`` is itself a combination of four responses shared by every DOF,

    .. math::

        y^{\mathrm{free}}_j = y_{0j}\, r_{y} + \tau \dot y_{0j}\, r_{z} + g_j\, r_{g}
        + (g_j - y_{0j})\, r_{O},

    to a unit start position, a unit start velocity, a unit goal and the formulation's unit
    offset ``O(s)`` (with the transport term, for ``minjerk``). The ``K + 4`` columns are one
    pass of the exact discretisation that :meth:`DiscreteDMP.rollout` uses (a linear filter,
    :func:`dmpkit.numerics.linear.propagate`) per run of equal steps, whatever the number of DOF.

    ``transport`` holds the weights ``v`` of a minimum-jerk transport term
    ``(g - y0) gate Phi(s; v)``, part of ``y_free`` (``minjerk`` formulation). ``states``
    (the phase states at ``times``, :func:`dmpkit.numerics.phase.phase_at`) and ``basis`` (the
    normalised basis rows ``B(s(t))``, :func:`dmpkit.numerics.basis.normalized_design` without a
    gate) may be passed when the caller has them already.

    Returns
    -------
    design : array (T, K)
        ``M``.
    free : array (T, D)
        ``y_free``.

    References
    ----------
    Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P. and Schaal, S. (2013). Dynamical
    movement primitives: learning attractor models for motor behaviors. *Neural Computation*
    25(2), 328-373.
    """
    design, free, _, _ = _replay_rows(
        form, system, alpha_z, beta_z, tau, times, centres, widths, start, start_velocity, goal,
        transport, states, basis,
    )
    return design, free


def _replay_rows(
    form, system, alpha_z, beta_z, tau, times, centres, widths, start, start_velocity, goal,
    transport, states, basis, n_recorded=None,
):
    """Return :func:`replay_design`'s ``design`` and ``free``, ``M^T M`` and the velocity response.

    The last is the replay's response to a unit ``tau * start_velocity``. The unit responses and
    ``M^T M`` depend on the grid alone and are kept for the last few grids
    (:class:`_ResponseCache`). Rows after the first ``n_recorded`` (the position hold) are
    scaled by ``sqrt(HOLD_POSITION_WEIGHT)``, as their targets must be (:func:`_held_targets`).
    """
    n_basis = centres.size
    responses, gram = _responses_and_gram(
        form, system, alpha_z, beta_z, tau, times, centres, widths, transport, states, basis,
        n_recorded,
    )
    unit = np.array([start, tau * start_velocity, goal, goal - start])
    return (
        responses[:, :n_basis], responses[:, n_basis:] @ unit, gram[:n_basis, :n_basis],
        responses[:, n_basis + 1],
    )


def free_start_velocity(
    design: np.ndarray, gram: np.ndarray, residual: np.ndarray, response: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Eliminate the start velocity from a replay objective (variable projection).

    The replay of DOF ``j`` is ``M w_j a_j + r c_j + b_j``, ``r`` the response to a unit
    ``c = tau * start_velocity``. Minimising over ``c_j`` for any weights leaves the objective
    on the design projected off ``r``,

    .. math::

        M^T P M = M^T M - \frac{q q^T}{r^T r}, \quad M^T P e_j = M^T e_j - q \frac{r^T e_j}{r^T r},
        \quad c_j = \frac{r^T e_j - q^T w_j a_j}{r^T r}, \quad q = M^T r,

    with ``e_j = y_j - b_j`` the recording minus the weight-free replay without the start
    velocity: the fit estimates the start velocity that reproduces the recording best rather
    than reading it off differentiated samples (at a recording's ends the least reliable).

    Parameters
    ----------
    design : array (T, K)
        ``M``.
    gram : array (K, K)
        ``M^T M``.
    residual : array (T, D)
        ``e``.
    response : array (T,)
        ``r``.

    Returns
    -------
    gram, rhs : arrays (K, K), (K, D)
        The projected normal equations.
    offset, slope : arrays (D,), (K,)
        ``c_j = offset_j - slope^T (w_j a_j)``.
    """
    norm = float(response @ response)
    q = design.T @ response
    offset = response @ residual / norm
    rhs = design.T @ residual - np.outer(q, offset)
    return _project_off(gram, q, norm), rhs, offset, q / norm


def _project_off(gram: np.ndarray, q: np.ndarray, norm: float) -> np.ndarray:
    """Return ``M^T P M = M^T M - q q^T / r^T r``, ``q = M^T r`` (:func:`free_start_velocity`)."""
    return gram - np.outer(q, q) / norm


def hold_row_weights(n_rows: int, n_hold: int) -> np.ndarray:
    """Return the forcing rows' weights: 1, and ``sqrt(HOLD_FORCING_WEIGHT)`` on the hold's.

    Squared residuals are weighted, so the hold's rows weigh :data:`HOLD_FORCING_WEIGHT` times
    the recording's.
    """
    rows = np.ones(n_rows)
    if n_hold:
        rows[n_rows - n_hold :] = np.sqrt(HOLD_FORCING_WEIGHT)
    return rows


def _held_targets(y: np.ndarray, n_hold: int) -> np.ndarray:
    """Return the replay rows' targets: the recording, then ``n_hold`` rows at its last sample.

    The hold's rows are scaled by ``sqrt(HOLD_POSITION_WEIGHT)``, as :func:`_replay_rows` scales
    their responses, so that their squared residuals weigh :data:`HOLD_POSITION_WEIGHT`.
    """
    if not n_hold:
        return y
    rest = np.broadcast_to(np.sqrt(HOLD_POSITION_WEIGHT) * y[-1], (n_hold, y.shape[1]))
    return np.concatenate([y, rest])


def _replay_forcing_rows(s, gate, target, basis, n_hold, position_hold):
    """Return the forcing rows of a ``"replay"`` fit whose last ``n_hold`` rows are its hold.

    With a position hold (a model with a hold kernel) the replay rows keep the goal and the
    forcing rows end with the recording; otherwise the hold's forcing rows weigh
    :data:`HOLD_FORCING_WEIGHT` times a recording's (:func:`hold_row_weights`).
    """
    if position_hold:
        keep = slice(0, gate.size - n_hold)
        return s[keep], gate[keep], target[keep], basis[keep]
    rows = hold_row_weights(gate.size, n_hold)
    return s, gate * rows, target * rows[:, None], basis


def _responses_and_gram(
    form, system, alpha_z, beta_z, tau, times, centres, widths, transport, states, basis,
    n_recorded=None,
):
    """Return the unit responses (T, K + 4) and their Gram matrix (K + 4, K + 4), kept per grid.

    Rows after the first ``n_recorded`` are scaled by ``sqrt(HOLD_POSITION_WEIGHT)``.
    """
    n_recorded = times.size if n_recorded is None else int(n_recorded)
    key = _grid_key(
        form, system, alpha_z, beta_z, tau, times, centres, widths, transport,
        n_recorded, HOLD_POSITION_WEIGHT if n_recorded < times.size else None,
    )
    cached = _RESPONSES.get(key)
    if cached is None:
        responses = _unit_responses(
            form, system, alpha_z, beta_z, tau, times, centres, widths, transport, states, basis
        )
        responses[n_recorded:] *= np.sqrt(HOLD_POSITION_WEIGHT)
        cached = (responses, responses.T @ responses)
        _RESPONSES.put(key, cached)
    return cached


def _grid_key(
    form, system, alpha_z, beta_z, tau, times, centres, widths, transport, *more
) -> tuple:
    """Return a kept array's key: what fixes the replay's responses on a grid, then ``more``."""
    return (
        form, system, float(alpha_z), float(beta_z), float(tau), times.tobytes(),
        centres.tobytes(), widths.tobytes(), None if transport is None else transport.tobytes(),
        *more,
    )


class _ResponseCache:
    """The arrays of the last few time grids, for repeated fits on one grid (thread-safe).

    Several demonstrations of one length and duration (or a model refitted on new data of the
    same grid) share their replay design and basis: only their combination with each start,
    goal and target differs. Entries above :data:`RESPONSE_CACHE_NUMBERS` numbers are not kept.
    """

    def __init__(self, entries: int) -> None:
        self._entries = entries
        self._store: dict = {}
        self._lock = threading.Lock()

    def get(self, key):
        with self._lock:
            value = self._store.pop(key, None)
            if value is not None:
                self._store[key] = value  # most recent last
            return value

    def put(self, key, value) -> None:
        """Keep ``value``, an array or a tuple of arrays, made read-only."""
        arrays = value if isinstance(value, tuple) else (value,)
        if sum(a.size for a in arrays) > RESPONSE_CACHE_NUMBERS:
            return
        for a in arrays:
            a.setflags(write=False)
        with self._lock:
            self._store[key] = value
            while len(self._store) > self._entries:
                self._store.pop(next(iter(self._store)))


RESPONSE_CACHE_NUMBERS = 500_000
"""Most numbers (4 MB) of one kept entry: e.g. a replay design of 9000 samples x 54 columns; the
two caches of 8 entries hold at most 64 MB."""
_RESPONSES = _ResponseCache(8)
_PHASE_ROWS = _ResponseCache(8)


def _phase_rows(system, tau, times, centres, widths) -> tuple[np.ndarray, np.ndarray]:
    """Return the phase states (T, n) and the normalised basis (T, K) at ``times``, read-only.

    Kept for the last few grids, like the replay design.
    """
    key = (system, float(tau), times.tobytes(), centres.tobytes(), widths.tobytes())
    rows = _PHASE_ROWS.get(key)
    if rows is None:
        states = phase_at(system, times, tau)
        rows = (states, normalized_design(system.phase(states), centres, widths))
        _PHASE_ROWS.put(key, rows)
    return rows


def _unit_responses(
    form, system, alpha_z, beta_z, tau, times, centres, widths, transport, states, basis
) -> np.ndarray:
    """Return the positions (T, K + 4) of :func:`replay_design`'s unit responses.

    The columns are the responses to each gated kernel, to a unit start, a unit start velocity, a
    unit goal and the unit offset, each by one pass of the exact linear filter.
    """
    n_basis = centres.size
    if states is None:
        states = phase_at(system, times, tau)
    rates = system.rates(states, tau)
    s, ds, gate, dgate = (
        np.ascontiguousarray(row)
        for row in (system.phase(states), system.phase(rates), system.gate(states),
                    system.gate(rates))
    )
    if basis is None:
        basis = normalized_design(s, centres, widths)
    basis = np.ascontiguousarray(basis)
    spring = form.spring_coefficient(alpha_z * beta_z)
    # The four other columns' inputs and rates: unit start, start velocity and goal (none), and
    # the offset, spring s plus the gated transport (g - y0) gate sum_i v_i B_i of minjerk.
    extra = np.zeros((times.size, 2, 4))
    extra[:, 0, 3], extra[:, 1, 3] = spring * s, spring * ds
    carried = np.zeros(n_basis) if transport is None else np.ascontiguousarray(transport, float)
    hermite = None
    if not USE_NUMBA:
        # gated_basis_filter forms these sample by sample; here as arrays (T, 2, K) and (T, 2, 4).
        # dB_i/ds = B_i (g_i - m), g_i = -2 h_i (s - c_i), m = sum_k B_k g_k.
        mean = kernel_slope_mean(s, basis, centres, widths)
        hermite = _gated_inputs(s, ds, gate, dgate, basis, centres, widths, mean)
        if transport is not None:
            # sum_i v_i B_i and sum_i v_i dB_i/ds = sum_i B_i g_i v_i - m sum_i B_i v_i.
            average = basis @ carried
            slope = kernel_slope_mean(s, basis, centres, widths * carried) - mean * average
            extra[:, 0, 3] += gate * average
            extra[:, 1, 3] += dgate * average + gate * ds * slope
    goal_row = np.zeros(n_basis + 4)
    goal_row[-2] = 1.0
    state = np.zeros((2, n_basis + 4))
    state[0, -4] = state[1, -3] = 1.0
    if form.velocity_form:
        state[1, :n_basis] -= gate[0] * basis[0]
        state[1, n_basis:] -= extra[0, 0]
        if USE_NUMBA:
            state[1, -1] -= gate[0] * (basis[0] @ carried)
    channel = U_Y if form.velocity_form else U_Z
    positions = np.empty((times.size, n_basis + 4))
    positions[0] = state[0]
    runs = _uniform_runs(times)
    per_step = len(runs) > MAX_RUNS
    if per_step:
        # Unevenly sampled (a recorder's timestamps): every step its own matrices, computed in
        # one batched call, and one pass over all samples.
        every_phi, every_gamma = step_matrices_for(alpha_z, beta_z, tau, np.diff(times))
        runs = [(0, times.size - 1)]
    for lo, hi in runs:
        if per_step:
            phi, gamma = every_phi, every_gamma
        else:
            one_phi, one_gamma = step_matrices(
                alpha_z, beta_z, tau, (times[hi] - times[lo]) / (hi - lo)
            )
            phi, gamma = one_phi[None], one_gamma[None]
        constant = (gamma[:, :, 4 * GOAL] + gamma[:, :, 4 * GOAL + 2])[:, :, None] * goal_row
        weights = np.ascontiguousarray(gamma[:, :, 4 * channel : 4 * channel + 4])
        rows = slice(lo, hi + 1)
        if USE_NUMBA:
            # One compiled pass over the samples, the kernels' inputs formed on the way.
            positions[lo + 1 : hi + 1] = gated_basis_filter(
                np.ascontiguousarray(phi), weights, constant, state, s[rows], ds[rows],
                gate[rows], dgate[rows], basis[rows], centres, widths, carried, extra[rows],
            )
            continue
        # input_contribution's product: (2, 4) x (4, C) per step, plus the constant goal.
        inputs = np.concatenate([hermite[rows], extra[rows]], axis=2)
        pairs = np.concatenate([inputs[:-1], inputs[1:]], axis=1)
        drive = weights @ pairs
        drive += constant
        if phi.shape[0] > 1:
            # A matrix per step: the recursion x_{k+1} = Phi_k x_k + drive_k, step by step.
            for k in range(hi - lo):
                state = phi[k] @ state + drive[k]
                positions[lo + 1 + k] = state[0]
        elif hi == runs[-1][1]:
            # The last run: its positions alone (no state to hand on).
            positions[lo + 1 : hi + 1] = propagate(phi[0], state, drive, output=_POSITION)[1:]
        else:
            run = propagate(phi[0], state, drive)
            positions[lo + 1 : hi + 1] = run[1:, 0]
            state = run[-1]
    return positions


MAX_RUNS = 8
"""A grid of more runs of equal steps than this gets one set of step matrices per step."""


def _gated_inputs(s, ds, gate, dgate, basis, centres, widths, mean) -> np.ndarray:
    """Return the gated kernels' inputs and rates (T, 2, K) (:func:`gated_basis_filter`'s).

    ``u_i = gate B_i`` and ``du_i/dt = dgate B_i + gate ds B_i (g_i - m)``.
    """
    hermite = np.empty((s.size, 2, centres.size))
    np.multiply(gate[:, None], basis, out=hermite[:, 0])
    slope = s[:, None] - centres
    slope *= -2.0 * widths
    slope -= mean[:, None]
    slope *= basis
    slope *= (gate * ds)[:, None]
    np.multiply(dgate[:, None], basis, out=hermite[:, 1])
    hermite[:, 1] += slope
    return hermite


def unit_times(t: np.ndarray, hold: float = 0.0) -> np.ndarray:
    """Return a recording's sample times on a unit duration, ``(t - t_0) / (t_{T-1} - t_0)``.

    With ``hold > 0`` the times of the learned hold at the goal follow (:func:`hold_times`).

    A grid of equal steps (to the relative tolerance of the replay's filter runs) becomes exactly
    ``linspace(0, 1, T)``. The replay of the transformation system depends on time only through
    ``t / tau``, and ``tau`` is proportional to the duration, so the fit's arrays on this grid with
    the ``tau`` of a unit duration are those of every recording with ``T`` equal steps, whatever
    its duration: one kept entry serves them all. That grid is returned read-only.
    """
    # An affine map keeps equal steps equal (to rounding, far below the runs' tolerance).
    if len(_uniform_runs(t)) == 1:
        return _even_unit_times(t.size, float(hold))
    return _with_hold((t - t[0]) / (t[-1] - t[0]), hold)


@functools.lru_cache(maxsize=16)
def _even_unit_times(n_samples: int, hold: float) -> np.ndarray:
    unit = _with_hold(np.linspace(0.0, 1.0, n_samples), hold)
    unit.setflags(write=False)
    return unit


def _with_hold(unit: np.ndarray, hold: float) -> np.ndarray:
    """Return unit-duration times followed by the hold's (:func:`hold_times`) when ``hold > 0``."""
    if not hold:
        return unit
    return np.concatenate([unit, hold_times(1.0, 1.0, unit.size, hold)])


def _uniform_runs(times: np.ndarray, rtol: float = 1e-9) -> tuple[tuple[int, int], ...]:
    """Index ranges ``(lo, hi)`` of ``times`` over which the step is constant.

    Kept for the last few grids of up to ``KEPT_GRID_SAMPLES`` samples (the fit asks on every
    call, for the recording and its unit grid).
    """
    times = np.ascontiguousarray(times, dtype=float)
    if times.size > KEPT_GRID_SAMPLES:
        return _runs_of_times(times, rtol)
    return _kept_runs(times.tobytes(), rtol)


@functools.lru_cache(maxsize=16)
def _kept_runs(times: bytes, rtol: float) -> tuple[tuple[int, int], ...]:
    return _runs_of_times(np.frombuffer(times), rtol)


def _runs_of_times(times: np.ndarray, rtol: float) -> tuple[tuple[int, int], ...]:
    steps = np.diff(times)
    breaks = np.flatnonzero(np.abs(np.diff(steps)) > rtol * steps[1:]) + 1
    edges = np.concatenate([[0], breaks, [steps.size]]).tolist()
    return tuple(itertools.pairwise(edges))


def _densify_rows(system, tau, times, n_recorded, dense, s, gate, target):
    """Regression rows of a coarsely sampled demonstration on ``dense`` uniform times.

    The phase and gate are exact at the new times; the forcing target, computed at the
    recorded samples, is interpolated by a cubic spline. A least-squares forcing term fitted only
    at a handful of samples is otherwise free to oscillate between them; rows at rest after the
    recording (``times[n_recorded:]``) are kept as they are.
    """
    t_dense = np.linspace(0.0, times[n_recorded - 1], dense)
    from scipy.interpolate import make_interp_spline

    spline = make_interp_spline(times[:n_recorded], target[:n_recorded], k=min(3, n_recorded - 1))
    states = phase_at(system, t_dense, tau)
    return (
        np.concatenate([system.phase(states), s[n_recorded:]]),
        np.concatenate([system.gate(states), gate[n_recorded:]]),
        np.concatenate([spline(t_dense), target[n_recorded:]]),
    )


def hold_times(t_last: float, duration: float, n_samples: int, hold: float) -> np.ndarray:
    """Sample times of the learned hold at the goal after a demonstration ending at ``t_last``.

    They cover ``hold`` times the demonstration's ``duration``, :data:`HOLD_SPACING` demo sample
    steps apart: the rest segment is smooth, so this sparser sampling constrains it as well.
    """
    step = HOLD_SPACING * duration / (n_samples - 1)
    # The count from the sample count alone: the same for every duration (unit_times).
    extra = max(1, round(hold * (n_samples - 1) / HOLD_SPACING))
    return t_last + step * np.arange(1, extra + 1)


def _hold_at_goal(demo: Trajectory, hold: float) -> Trajectory:
    """Return the demonstration followed by ``hold`` times its duration at rest at its end."""
    if hold == 0.0:
        return demo
    extra_t = hold_times(demo.t[-1], demo.duration, demo.n_samples, hold)
    t = np.concatenate([demo.t, extra_t])
    rest = np.zeros((extra_t.size, demo.n_dof))
    return Trajectory._from_checked(
        t,
        np.concatenate([demo.y, np.broadcast_to(demo.y[-1], rest.shape)]),
        np.concatenate([demo.yd, rest]),
        np.concatenate([demo.ydd, rest]),
    )


def _warn_degenerate(amplitude: np.ndarray, extent: np.ndarray) -> None:
    small = np.abs(amplitude) <= 1e-3 * np.maximum(extent, np.finfo(float).tiny)
    if np.any(small):
        warnings.warn(
            f"DOF {np.flatnonzero(small).tolist()}: goal equals start to 0.1 % of the extent; an "
            "amplitude-scaled formulation cannot represent this movement. Use "
            "formulation='minjerk' (the default) or 'hoffmann2009'.",
            DegenerateAmplitudeWarning,
            stacklevel=3,
        )


def _integrate_spring(
    demo: Trajectory, times: np.ndarray, goal: np.ndarray, alpha_z: float, beta_z: float, tau: float
) -> np.ndarray:
    """Return ``z_demo`` of ``tau dz/dt = alpha_z (beta_z (g - y_demo) - z)``.

    Exact for a cubic-Hermite interpolation of the demo through its positions and velocities.
    """
    k = alpha_z * beta_z
    a = np.array([[-alpha_z / tau]])
    b = np.array([[-k / tau, k / tau]])
    z0 = tau * demo.yd[0][None, :]
    steps = np.diff(times)
    g = np.broadcast_to(goal, (steps.size, goal.size))

    def contribution(gamma, lo, hi):
        quad = (demo.y[lo:hi], demo.yd[lo:hi], demo.y[lo + 1 : hi + 1], demo.yd[lo + 1 : hi + 1])
        rows = g[lo:hi]
        return input_contribution(gamma, [(0, quad), (1, (rows, None, rows, None))])

    if is_uniform(times):
        phi, gamma = cached_hermite_step(a, b, float(steps.mean()))
        return propagate(phi, z0, contribution(gamma, 0, steps.size))[:, 0]
    # Unevenly sampled: one step map per step, computed in one batched call.
    phi, gamma = hermite_step_matrices(a, b, steps)
    drive = contribution(gamma, 0, steps.size)[:, 0]
    z = np.empty((times.size, goal.size))
    z[0] = z0[0]
    for i in range(steps.size):
        z[i + 1] = phi[i, 0, 0] * z[i] + drive[i]
    return z



def _add_scaled(a: np.ndarray, x: np.ndarray, alpha: float) -> None:
    """Add ``alpha x`` to ``a`` in place, one pass (BLAS ``axpy``); both C-contiguous."""
    from scipy.linalg.blas import daxpy  # here: loading a model file needs no scipy.linalg

    result = daxpy(x.reshape(-1), a.reshape(-1), a=alpha)
    if not np.shares_memory(result, a):  # pragma: no cover - a copy was made
        a[...] = result.reshape(a.shape)


def _add_outer(a: np.ndarray, x: np.ndarray, y: np.ndarray, alpha: float) -> None:
    """Add ``alpha x y^T`` to ``a`` (m, n, C-contiguous) in place, one pass (BLAS ``ger``)."""
    from scipy.linalg.blas import dger

    result = dger(alpha, y, x, a=a.T, overwrite_a=1)
    if not np.shares_memory(result, a):  # pragma: no cover - a copy was made
        a[...] = result.T


_FIT_OPERATORS = _ResponseCache(8)


def replay_fit_operator(
    form: Formulation,
    system: PhaseSystem,
    alpha_z: float,
    beta_z: float,
    tau: float,
    times: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    transport: np.ndarray | None,
    hold: float,
    forcing_weight: float,
    ridge: float,
    method: str,
    position_hold: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Return the linear maps from a recording to the replay fit's weights and start velocity.

    With the derivatives computed from the positions by a linear method
    (:func:`~dmpkit.data.differentiation.transposed_derivatives`), every term of the replay
    objective is linear in the recording ``Y`` (T, D): the forcing target
    ``tau^2 D_2 Y + alpha_z tau D_1 Y + alpha_z beta_z (Y - 1 g^T) - O - carried (g - y0)^T``,
    the weight-free replay through the start ``y0 = Y_0`` and goal ``g = Y_{T-1}``, with the
    start velocity eliminated by projection (:func:`free_start_velocity`), and so the normal
    equations' right-hand side is :math:`A^T Y` with :math:`A` fixed by the grid. The fit is then

    .. math::

        W^T \operatorname{diag}(a) = (G + \lambda I)^{-1} A^T Y, \qquad
        \tau \dot y_0 = v^T Y - s^T W^T \operatorname{diag}(a),

    one product and one solve with a kept Cholesky factor per fit, for the acceleration-level
    formulations on one demonstration; ``G`` and ``lambda`` are those of the fit with the
    derivatives (:func:`replay_design`).

    Parameters
    ----------
    form, system, alpha_z, beta_z, tau, centres, widths, transport
        The model's formulation, phase system, gains, time constant, basis and transport
        weights (``None`` without transport).
    times : array (T,)
        The recording's sample times from 0.
    hold, forcing_weight, ridge : float
        The fit's hold at the goal, forcing-row weight and relative ridge.
    method : {"auto", "whittaker", "gradient"}
        How the velocities and accelerations follow from the positions.
    position_hold : bool
        The hold is replay rows at the goal weighing :data:`HOLD_POSITION_WEIGHT` (a model with
        a hold kernel) rather than forcing rows at rest weighing :data:`HOLD_FORCING_WEIGHT`.

    Returns
    -------
    factor : array (K, K)
        The lower Cholesky factor ``L`` of ``G + lambda I = L L^T``.
    design : array (K, T)
        ``A^T``: the weights of DOF ``j`` are ``(G + lambda I)^{-1} A^T Y[:, j] / a_j``.
    velocity, slope : arrays (T,), (K,)
        ``v`` and ``s`` of the start velocity.

    References
    ----------
    .. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
       movement primitives: learning attractor models for motor behaviors. Neural Computation,
       25(2), 328-373.
    """
    if form.velocity_form:
        raise ValueError(f"formulation {form.name!r} has no acceleration-level target")
    key = _grid_key(
        form, system, alpha_z, beta_z, tau, times, centres, widths, transport,
        float(hold), float(forcing_weight), float(ridge), method, bool(position_hold),
        HOLD_POSITION_WEIGHT if position_hold else HOLD_FORCING_WEIGHT,
    )
    cached = _FIT_OPERATORS.get(key)
    if cached is not None:
        return cached
    n, n_basis = times.size, centres.size
    duration = times[-1] - times[0]
    extended = times
    if hold:
        extended = np.concatenate([times, hold_times(times[-1], duration, n, hold)])
    every_state, every_basis = _phase_rows(system, tau, extended, centres, widths)
    # The hold is either the replay rows' to keep (a position hold) or the forcing rows'.
    position_hold = position_hold and extended.size > n
    replayed, forced = (extended.size, n) if position_hold else (n, extended.size)
    states, basis = every_state[:forced], every_basis[:forced]
    s, gate = system.phase(states), system.gate(states)
    rows = hold_row_weights(forced, forced - n)
    design = basis * (gate * rows)[:, None]
    gram_f = design.T @ design
    stiffness = alpha_z * beta_z
    # Forcing rows: tau^2 ydd + alpha_z tau yd + k y on the recording; the hold is at rest at g.
    recorded = design[:n]
    a_f = checked_transposed_derivatives(times, recorded, alpha_z * tau, tau**2, method)
    _add_scaled(a_f, recorded, stiffness)
    offset = form.spring_coefficient(stiffness) * s
    if transport is not None:
        offset = offset + gate * (basis @ transport)
    displaced = design.T @ (offset * rows)
    a_f[-1] -= stiffness * recorded.sum(axis=0) + displaced
    a_f[0] += displaced
    # Replay rows: D^T (Y - free), free = R [y0, tau yd0, g, g - y0].
    responses, gram_all = _responses_and_gram(
        form, system, alpha_z, beta_z, tau, extended[:replayed], centres, widths, transport,
        every_state[:replayed], every_basis[:replayed], n,
    )
    # The start velocity is fitted too: the replay design projected off its response r
    # (free_start_velocity), c = r^T (Y - free) / r^T r - slope^T W^T diag(a). Every product
    # of the responses' columns is an entry of their Gram matrix.
    kernels, response = responses[:, :n_basis], responses[:, n_basis + 1]
    norm = gram_all[n_basis + 1, n_basis + 1]
    q = gram_all[:n_basis, n_basis + 1]
    gram_p = _project_off(gram_all[:n_basis, :n_basis], q, norm)
    slope = q / norm
    free = gram_all[n_basis + 1, n_basis:] / norm
    # (M - r slope^T)^T R_unit, without forming the projected design.
    unit = gram_all[:n_basis, n_basis:] - np.outer(slope, free * norm)
    # _replay_objective's combination for one demonstration, |e_p|^2 + mu |e_f|^2, assembled in
    # a_f's array: A = (M - r slope^T) + mu A_f, with the start's and goal's columns.
    mu = _forcing_scale([gram_p], [gram_f], forcing_weight)
    combined = a_f
    combined *= mu
    combined += kernels[:n]
    _add_outer(combined, response[:n], slope, -1.0)
    combined[0] -= unit[:, 0] - unit[:, 3]
    combined[-1] -= unit[:, 2] + unit[:, 3]
    velocity = response[:n] / norm
    if replayed > n:
        # The hold's targets are the last sample, scaled as their rows are (_held_targets).
        root = np.sqrt(HOLD_POSITION_WEIGHT)
        held = response[n:].sum()
        combined[-1] += root * (kernels[n:].sum(axis=0) - slope * held)
        velocity[-1] += root * held / norm
    velocity[0] -= free[0] - free[3]
    velocity[-1] -= free[2] + free[3]
    gram = gram_p + mu * gram_f
    scale = np.trace(gram) / n_basis
    gram[np.diag_indices(n_basis)] += ridge * (scale if scale > 0 else 1.0)
    # A^T as a transposed view (K, T): the fit's product with the recording reads it as it is.
    cached = (np.linalg.cholesky(gram), combined.T, velocity, slope)
    _FIT_OPERATORS.put(key, cached)
    return cached


def forcing_target(
    form: Formulation,
    demo: Trajectory,
    times: np.ndarray,
    goal: np.ndarray,
    alpha_z: float,
    beta_z: float,
    tau: float,
) -> np.ndarray:
    r"""Return the forcing term that makes the transformation system follow ``demo`` (T, D).

    .. math::

        f_{target} = \tau^2 \ddot y - \alpha_z (\beta_z (g - y) - \tau \dot y)

    for the acceleration-level formulations, :math:`\tau \dot y - z_{demo}` for the velocity form
    of Schaal et al. (2003), :math:`z_{demo}` the spring's state along the demonstration
    (:func:`_integrate_spring`); before the formulation's offset and transport are taken off.
    Linear in the demonstration and the goal together.
    """
    if form.velocity_form:
        return tau * demo.yd - _integrate_spring(demo, times, goal, alpha_z, beta_z, tau)
    target = demo.ydd * tau**2
    target += (alpha_z * tau) * demo.yd
    target += (alpha_z * beta_z) * (demo.y - goal)
    return target


def target_response(
    form: Formulation,
    system: PhaseSystem,
    alpha_z: float,
    beta_z: float,
    tau: float,
    times: np.ndarray,
    n_recorded: int,
    responses: np.ndarray,
    projection: np.ndarray | None,
    derived: tuple[bool, bool],
    method: str,
    centres: np.ndarray,
    widths: np.ndarray,
    transport: np.ndarray | None,
) -> np.ndarray:
    """Return :func:`forcing_target` of the replay's kernel responses, as if each were a recording.

    ``responses`` (n_recorded, K) are the replay's positions per unit weight on the recorded
    samples of the grid ``times`` (with the hold's after them; the unit grid with its ``tau``,
    :func:`unit_times`, as the replay design's), less ``projection`` (n_recorded, K) where the
    fit estimates the start velocity (its answer to each weight, :func:`free_start_velocity`).
    The velocities and accelerations the fit derived from the positions (``derived``: whether
    ``yd``, ``ydd`` were) are derived from them by ``method`` too; those given with the
    demonstration do not depend on its positions and answer zero, as does the hold at the goal.
    The result, on the held demonstration's rows, is the target's derivative with respect to the
    recording in the directions the fit can move the replay (start and goal held). It depends on
    the grid alone (``tau`` times the duration, the target does not depend on the duration) and
    is kept for the last few grids with the arguments that fix it (``centres``, ``widths``,
    ``transport``: the basis and the transport of the responses).
    """
    key = _grid_key(
        form, system, alpha_z, beta_z, tau, times, centres, widths, transport,
        n_recorded, responses.shape, projection is None, tuple(derived), method,
    )
    kept = _ANSWERS.get(key)
    if kept is not None:
        return kept
    n_basis = responses.shape[1]
    if projection is not None:
        responses = responses - projection
    rows = np.zeros((3, times.size, n_basis))
    rows[0, :n_recorded] = responses
    if any(derived):
        yd, ydd = differentiate(times[:n_recorded], responses, method)
        if derived[0]:
            rows[1, :n_recorded] = yd
        if derived[1]:
            rows[2, :n_recorded] = ydd
    answer = Trajectory._from_checked(times, rows[0], rows[1], rows[2])
    kept = forcing_target(form, answer, times, np.zeros(n_basis), alpha_z, beta_z, tau)
    kept.flags.writeable = False
    _ANSWERS.put(key, kept)
    return kept


_ANSWERS = _ResponseCache(8)


def replay_gcv_weights(
    designs: list[np.ndarray],
    targets: list[np.ndarray],
    answers: list[np.ndarray],
    hold_rows: list[int],
    replays: list[tuple[np.ndarray, np.ndarray]],
    residual_norms: list[np.ndarray],
    amplitude: np.ndarray,
    ridge: float,
    n_rows: int,
    n_eliminated: int,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the weights (D, K) of a ``"replay"`` fit whose forcing weight GCV chooses, and it.

    The objective of :func:`_replay_objective` with the recording's forcing rows weighted by
    :math:`\mu_j = \lambda_j S_p / S_f` per DOF, :math:`\lambda_j` chosen on
    :data:`~dmpkit.learning.gcv.GCV_GRID` by generalised cross-validation of the replay's
    position error (:func:`~dmpkit.learning.gcv.gcv_scores`): positions whose noise the kernels
    can follow, given with smoothed derivatives, are fitted closer to the forcing target, clean
    ones closer to the positions. Up to :data:`DEFAULT_FORCING_WEIGHT` the hold's forcing rows
    keep the weight they have there; above it they weigh :data:`HOLD_FORCING_WEIGHT` times the
    recording's, as with a fixed weight (whose fit this then is), so the goal is never held less
    firmly than by the default. Each regime is one :class:`~dmpkit.learning.gcv.GcvSystem`.

    A DOF whose amplitude is zero in every demonstration (an amplitude-scaled formulation with
    its goal at its start) has no forcing term to fit: its weights are zero, as in
    :func:`~dmpkit.learning.lwr.solve_ridge`, and its weight is reported as the default.

    Parameters
    ----------
    designs, targets : lists of arrays (R, K), (R, D)
        Each demonstration's gated basis and forcing target, its last ``hold_rows`` rows the
        hold's (weighted as in :func:`hold_row_weights`).
    answers : list of arrays (R, K)
        Each demonstration's :func:`target_response` on the same rows (weighted alike): with it
        the effective number of parameters counts what the forcing rows take from the
        positions through the derivatives computed from them.
    replays : list of (array (K, K), array (K, D))
        Each demonstration's replay normal equations (start velocity projected off).
    residual_norms : list of arrays (D,)
        Each demonstration's squared norm of its weight-free replay residual (projected off).
    amplitude : array (n_demos, D)
        The formulation's amplitude ``a_dj``.
    ridge : float
        Relative ridge, as in :func:`~dmpkit.learning.lwr.solve_ridge`.
    n_rows : int
        The recorded samples of all demonstrations (the replay's rows that are data).
    n_eliminated : int
        Parameters outside the weights: each demonstration's start (its first sample, replayed
        exactly) and each start velocity the fit estimates.
    """
    recorded, held, answered = [], [], []
    for design, target, answer, n_hold in zip(designs, targets, answers, hold_rows, strict=True):
        keep = design.shape[0] - n_hold
        rows, rest = design[:keep], design[keep:]
        recorded.append((rows.T @ rows, rows.T @ target[:keep]))
        held.append((rest.T @ rest, rest.T @ target[keep:]))
        answered.append((rows.T @ answer[:keep], rest.T @ answer[keep:]))
    scale = _forcing_scale(
        [g for g, _ in replays], [g + h for (g, _), (h, _) in zip(recorded, held, strict=True)],
        1.0,
    )
    hold = DEFAULT_FORCING_WEIGHT * scale
    alpha, beta, shared = amplitude_factors(amplitude)
    groups = [np.arange(amplitude.shape[1])] if shared else [[j] for j in range(alpha.shape[1])]
    solved = np.empty((designs[0].shape[1], amplitude.shape[1]))
    chosen = np.empty(amplitude.shape[1])
    below = GCV_GRID <= DEFAULT_FORCING_WEIGHT
    for dofs in groups:
        a = alpha[:, dofs[0]]  # a_dj = alpha_dj beta_j: the fit solves for beta_j w_j
        if not np.any(a):
            # A zero amplitude in every demonstration: no forcing term to fit (zero weights).
            solved[:, dofs], chosen[dofs] = 0.0, DEFAULT_FORCING_WEIGHT
            continue
        data_gram, data_rhs = _summed(replays, a, dofs)
        recorded_gram, recorded_rhs = _summed(recorded, a, dofs)
        hold_gram, hold_rhs = _summed(held, a, dofs)
        recorded_answer = sum(ad**2 * r for ad, (r, _) in zip(a, answered, strict=True))
        hold_answer = sum(ad**2 * h for ad, (_, h) in zip(a, answered, strict=True))
        data = (data_gram, data_rhs, sum(r[dofs] for r in residual_norms), n_rows, n_eliminated)
        # Up to the default weight the hold keeps the default's weight; above it, its ratio to
        # the recording's forcing rows (HOLD_FORCING_WEIGHT): never weaker than the default's.
        regimes = (
            _gcv_system(
                data, (hold * hold_gram, hold * hold_rhs, hold * hold_answer),
                (scale * recorded_gram, scale * recorded_rhs, scale * recorded_answer), ridge,
            ),
            _gcv_system(
                data, (0.0, 0.0, 0.0),
                (scale * (recorded_gram + hold_gram), scale * (recorded_rhs + hold_rhs),
                 scale * (recorded_answer + hold_answer)), ridge,
            ),
        )
        scores = np.concatenate([
            gcv_scores(regimes[0], GCV_GRID[below])[0], gcv_scores(regimes[1], GCV_GRID[~below])[0]
        ])
        best = best_weights(scores)
        chosen[dofs] = GCV_GRID[best]
        for regime, where in zip(regimes, (below[best], ~below[best]), strict=True):
            if where.any():
                part = solve_at(regime, GCV_GRID[best])
                solved[:, np.asarray(dofs)[where]] = part[:, where]
    return per_amplitude(solved.T, beta), chosen


def _gcv_system(data, fixed, chosen, ridge: float) -> GcvSystem:
    """Return the :class:`~dmpkit.learning.gcv.GcvSystem` of a replay fit's terms.

    ``data``: the replay's Gram matrix, right-hand side, residual norms, rows and eliminated
    parameters; ``fixed``, ``chosen``: the Gram matrix, right-hand side and target response of
    the forcing rows of fixed and of chosen weight (scaled); the relative ridge on each part.
    """
    data_gram, data_rhs, norms, n_rows, n_eliminated = data
    eye = np.eye(data_gram.shape[0]) / data_gram.shape[0]
    fixed_gram = data_gram + fixed[0]
    return GcvSystem(
        data_gram, data_rhs, norms,
        fixed_gram + ridge * np.trace(fixed_gram) * eye, data_rhs + fixed[1],
        chosen[0] + ridge * np.trace(chosen[0]) * eye, chosen[1],
        n_rows=n_rows, n_eliminated=n_eliminated,
        fixed_response=data_gram + fixed[2], chosen_response=chosen[2],
    )


def _summed(pairs, a: np.ndarray, dofs) -> tuple[np.ndarray, np.ndarray]:
    """Return :func:`~dmpkit.learning.lwr.amplitude_sums` of ``(G_d, r_d)``, columns ``dofs``."""
    return amplitude_sums([g for g, _ in pairs], [r[:, dofs] for _, r in pairs], a)
