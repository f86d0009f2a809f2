r"""Ball bouncing on a racket, vertically: the exact impact map and its local stability.

This is the analysis behind the ball-bouncing study of Schaal (2006) [3]_, Section 3.1.

A ball flies ballistically under gravity ``g`` and is hit by a racket whose height is a given
function of time, ``x_P(t)``, infinitely heavy, with coefficient of restitution ``alpha``. With
``v_n`` the ball's velocity just after impact ``n`` at time ``t_n``, the *exact* impact map is

.. math::

    x_P(t_n) + v_n (t_{n+1} - t_n) - \tfrac{g}{2} (t_{n+1} - t_n)^2 = x_P(t_{n+1}),

    v_{n+1} = (1 + \alpha)\, \dot x_P(t_{n+1}) - \alpha \left(v_n - g (t_{n+1} - t_n)\right),

with ``t_{n+1}`` the first root after ``t_n`` (found here by scanning and Brent's method). For a
racket of period ``T`` a period-1 orbit has flight time ``T``, ball speed ``v* = g T / 2`` and
racket velocity at impact ``xd* = v* (1 - alpha) / (1 + alpha)``; the racket acceleration at
impact ``a*`` is free. Linearising the map about the orbit gives

.. math::

    J = \begin{pmatrix} 1 & (1+\alpha)/g \\ (1+\alpha) a^* &
        \alpha^2 + (1+\alpha)^2 a^*/g \end{pmatrix},\qquad \det J = \alpha^2,

so the orbit is stable iff :math:`|\operatorname{tr} J| < 1 + \alpha^2`, i.e.

.. math::

    -\frac{2 g (1 + \alpha^2)}{(1 + \alpha)^2} < a^* < 0,

the racket must be *decelerating* at impact [1]_ [2]_. The eigenvalues are complex with the
smallest possible modulus ``alpha`` (fastest convergence) for
:math:`-g < a^* < -g (1-\alpha)^2/(1+\alpha)^2`, the band of maximal local stability.
Past the lower bound an eigenvalue crosses -1 (the orbit period-doubles); past the upper bound one
crosses +1 (the orbit is a saddle and the ball leaves it).

References
----------
.. [1] S. Schaal, D. Sternad and C. G. Atkeson, "One-handed juggling: a dynamical approach to a
   rhythmic movement task," *Journal of Motor Behavior* 28(2), 1996, pp. 165-183.
.. [2] D. Sternad, M. Duarte, H. Katsumata and S. Schaal, "Bouncing a ball: tuning into dynamic
   stability," *Journal of Experimental Psychology: Human Perception and Performance* 27(5),
   2001, pp. 1163-1184.
.. [3] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 3.1, Fig. 4).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import brentq

from dmpkit._validation import as_float_array, positive_float, positive_int

Racket = Callable[[float | np.ndarray], tuple]
"""A racket trajectory: ``racket(t) -> (x, xd, xdd)`` at time(s) ``t`` (scalar or array)."""


# ---------------------------------------------------------------------------------------------
# parameters
def restitution(alpha, name: str = "alpha") -> float:
    """Return a coefficient of restitution, checked to lie in the open interval (0, 1)."""
    a = positive_float(alpha, name)
    if not 0.0 < a < 1.0:
        raise ValueError(f"{name} (coefficient of restitution) must be in (0, 1), got {a}")
    return a


def gravity(g, name: str = "g") -> float:
    """Return a gravitational acceleration, checked to be > 0 (m/s^2, pointing down)."""
    return positive_float(g, name)


def _racket(racket) -> Racket:
    if not callable(racket):
        raise TypeError(f"racket must be callable, racket(t) -> (x, xd, xdd); got {racket!r:.60}")
    return racket


# ---------------------------------------------------------------------------------------------
# rackets
@dataclass(frozen=True)
class SineRacket:
    """``x_P(t) = offset + amplitude sin(omega t + phase)`` with its derivatives."""

    amplitude: float
    omega: float
    offset: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        """Check the amplitude and the angular frequency."""
        positive_float(self.amplitude, "amplitude", allow_zero=True)
        positive_float(self.omega, "omega")

    @property
    def period(self) -> float:
        """Period ``2 pi / omega`` (s)."""
        return 2.0 * math.pi / self.omega

    def __call__(self, t):
        """Return the racket position, velocity and acceleration at times ``t``."""
        arg = self.omega * np.asarray(t, float) + self.phase
        s, c = np.sin(arg), np.cos(arg)
        a = self.amplitude
        return self.offset + a * s, a * self.omega * c, -a * self.omega**2 * s


class SampledRacket:
    """A racket trajectory given by samples (e.g. a DMP rollout).

    Position and velocity as a cubic Hermite spline through ``(t, x, xd)``, acceleration linearly
    interpolated.

    Outside the sampled span the racket holds its last (or first) position at rest.
    """

    def __init__(self, t, x, xd, xdd) -> None:
        t = as_float_array(t, "t", ndim=1)
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise ValueError("t must hold at least two strictly increasing times")
        x, xd, xdd = (as_float_array(v, n, ndim=1) for v, n in ((x, "x"), (xd, "xd"), (xdd, "xdd")))
        if not x.shape == xd.shape == xdd.shape == t.shape:
            raise ValueError("t, x, xd and xdd must have the same length")
        self.t, self.x, self.xd, self.xdd = t, x, xd, xdd
        self._spline = CubicHermiteSpline(t, x, xd, extrapolate=False)

    @classmethod
    def from_trajectory(cls, trajectory, dof: int = 0) -> SampledRacket:
        """Return the racket of one DOF of a :class:`~dmpkit.data.trajectory.Trajectory`."""
        if trajectory.yd is None or trajectory.ydd is None:
            raise ValueError("trajectory must carry velocities and accelerations")
        return cls(
            trajectory.t, trajectory.y[:, dof], trajectory.yd[:, dof], trajectory.ydd[:, dof]
        )

    def __call__(self, t):
        """Return the racket position, velocity and acceleration at times ``t``."""
        t = np.asarray(t, float)
        tc = np.clip(t, self.t[0], self.t[-1])
        x = self._spline(tc)
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        xd = np.where(inside, self._spline(tc, 1), 0.0)
        xdd = np.where(inside, np.interp(tc, self.t, self.xdd), 0.0)
        return x, xd, xdd


# ---------------------------------------------------------------------------------------------
# the exact map
class BallLost(ValueError):
    """The ball does not leave the racket after an impact (it rests on it or chatters)."""


def _first_root(gap, t0: float, step: float, horizon: float) -> float | None:
    """First root of ``gap`` in ``(t0, t0 + horizon]`` where ``gap`` goes from > 0 to <= 0."""
    chunk = 256
    start = t0
    end = t0 + horizon
    # The gap is zero at t0 itself: begin just after it.
    first = t0 + min(step, horizon) * 1e-6
    if gap(first) <= 0.0:
        return None
    prev_t, prev_g = first, gap(first)
    while start < end:
        ts = start + step * np.arange(1, chunk + 1)
        ts = ts[ts <= end + 1e-15]
        if ts.size == 0:
            break
        gs = gap(ts)
        below = np.nonzero(gs <= 0.0)[0]
        if below.size:
            k = int(below[0])
            lo, g_lo = (prev_t, prev_g) if k == 0 else (ts[k - 1], gs[k - 1])
            hi = ts[k]
            if gs[k] == 0.0:
                return float(hi)
            if g_lo <= 0.0:  # pragma: no cover - guarded by construction
                return float(lo)
            return float(brentq(gap, lo, hi, xtol=1e-14, rtol=4 * np.finfo(float).eps))
        prev_t, prev_g = ts[-1], gs[-1]
        start = ts[-1]
    return math.inf


def next_impact(
    racket: Racket,
    t: float,
    v: float,
    *,
    g: float = 9.81,
    alpha: float = 0.5,
    x: float | None = None,
    horizon: float | None = None,
    resolution: float | None = None,
) -> tuple[float, float]:
    """One step of the exact impact map: ``(t_n, v_n) -> (t_{n+1}, v_{n+1})``.

    Parameters
    ----------
    racket : callable
        ``racket(t) -> (x, xd, xdd)``, vectorised over ``t``.
    t, v : float
        Time of the impact and the ball's velocity just after it (m/s, up positive).
    g : float
        Gravity (> 0, m/s^2).
    alpha : float
        Coefficient of restitution in (0, 1).
    x : float, optional
        Ball height at ``t`` (default: the racket's, ``racket(t)[0]``).
    horizon : float, optional
        Longest flight searched (default ``max(10 s, 20 v / g)``).
    resolution : float, optional
        Scan step of the root search (default ``1/64`` of the ballistic flight time
        ``2 (v - xd_P) / g``, at most 10 ms): a root is bracketed when the gap changes sign
        between two scan points, so a racket that touches the ball between them and leaves
        again is missed.

    Returns
    -------
    (t_next, v_next) : tuple of float

    Raises
    ------
    ValueError
        For bad parameters, or if the racket never meets the ball within ``horizon``.
    BallLost
        If the ball does not leave the racket (``v`` not above the racket's velocity).
    """
    racket = _racket(racket)
    g = gravity(g)
    alpha = restitution(alpha)
    t = float(as_float_array(t, "t", ndim=0))
    v = float(as_float_array(v, "v", ndim=0))
    xp0, xdp0, _ = (float(c) for c in racket(t))
    x0 = xp0 if x is None else float(as_float_array(x, "x", ndim=0))
    if x0 < xp0 - 1e-9:
        raise ValueError(f"x: the ball ({x0}) starts below the racket ({xp0})")
    rel = v - xdp0
    if x0 <= xp0 + 1e-15 and rel <= 1e-12:
        raise BallLost(
            f"the ball does not leave the racket at t = {t:.6g} s: its velocity {v:.6g} m/s is "
            f"not above the racket's {xdp0:.6g} m/s"
        )
    horizon = max(10.0, 20.0 * abs(v) / g) if horizon is None else positive_float(
        horizon, "horizon"
    )
    flight = max(2.0 * max(rel, 0.0) / g, math.sqrt(2.0 * max(x0 - xp0, 0.0) / g), 1e-4)
    step = min(flight / 64.0, 0.01) if resolution is None else positive_float(
        resolution, "resolution"
    )

    def gap(tt):
        s = np.asarray(tt, float) - t
        return x0 + v * s - 0.5 * g * s * s - racket(tt)[0]

    t_next = _first_root(gap, t, step, horizon)
    if t_next is None:
        raise BallLost(f"the racket is above the ball just after t = {t:.6g} s")
    if not math.isfinite(t_next):
        raise ValueError(
            f"racket: it never meets the ball within {horizon:g} s after t = {t:.6g} s "
            "(a racket must come back up to the falling ball)"
        )
    _, xdp, _ = racket(t_next)
    v_in = v - g * (t_next - t)
    return t_next, float((1.0 + alpha) * float(xdp) - alpha * v_in)


@dataclass
class ImpactSequence:
    """Successive impacts of a ball on a racket.

    Attributes
    ----------
    t, v : arrays (N,)
        Impact times and the ball's velocity just after each impact (the first row is the
        initial condition).
    v_in : array (N,)
        Ball velocity just before each impact (``nan`` for the initial condition).
    x, xd, xdd : arrays (N,)
        Racket position, velocity and acceleration at each impact.
    lost : bool
        Whether the sequence ended because the ball was lost.
    reason : str
        Why it ended early (empty when all bounces were made).
    """

    t: np.ndarray
    v: np.ndarray
    v_in: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    g: float
    lost: bool = False
    reason: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def n_bounces(self) -> int:
        """Impacts after the initial condition."""
        return int(self.t.size - 1)

    @property
    def apex(self) -> np.ndarray:
        """Apex height of each flight after an impact: ``x_n + v_n^2 / (2 g)`` (for ``v > 0``)."""
        return self.x + np.maximum(self.v, 0.0) ** 2 / (2.0 * self.g)

    @property
    def flight_times(self) -> np.ndarray:
        """Flight times between successive impacts (s)."""
        return np.diff(self.t)


def iterate_map(
    racket: Racket,
    t0: float,
    v0: float,
    n_bounces: int,
    *,
    g: float = 9.81,
    alpha: float = 0.5,
    perturb: Callable[[int, float, float], float] | None = None,
    lost: Callable[[float, float, float], bool] | None = None,
    resolution: float | None = None,
) -> ImpactSequence:
    """Iterate :func:`next_impact` ``n_bounces`` times from ``(t0, v0)``.

    ``perturb(k, t, v) -> v`` may change the ball's velocity after impact ``k`` (noise, a push);
    ``lost(t, v, apex) -> bool`` declares the ball lost (besides the ball staying on the racket).
    """
    racket = _racket(racket)
    g = gravity(g)
    alpha = restitution(alpha)
    n_bounces = positive_int(n_bounces, "n_bounces", minimum=0)
    rows = []
    x0, xd0, xdd0 = (float(c) for c in racket(float(t0)))
    t, v = float(t0), float(v0)
    if perturb is not None:
        v = float(perturb(0, t, v))
    rows.append((t, v, math.nan, x0, xd0, xdd0))
    reason = ""
    for k in range(1, n_bounces + 1):
        try:
            t_new, v_new = next_impact(racket, t, v, g=g, alpha=alpha, resolution=resolution)
        except BallLost as exc:
            reason = str(exc)
            break
        v_in = v - g * (t_new - t)
        if perturb is not None:
            v_new = float(perturb(k, t_new, v_new))
        xp, xdp, xddp = (float(c) for c in racket(t_new))
        rows.append((t_new, v_new, v_in, xp, xdp, xddp))
        t, v = t_new, v_new
        if lost is not None and lost(t, v, xp + max(v, 0.0) ** 2 / (2 * g)):
            reason = f"the ball was lost after impact {k} (t = {t:.3f} s)"
            break
    arr = np.array(rows, float)
    return ImpactSequence(
        *(arr[:, i].copy() for i in (0, 1, 2, 3, 4, 5)), g=g, lost=bool(reason), reason=reason
    )


# ---------------------------------------------------------------------------------------------
# period-1 orbits and their stability
@dataclass(frozen=True)
class Orbit:
    """A period-1 orbit of the ball on the racket.

    Impact time (within one racket period), ball speed after impact, racket position, velocity
    and acceleration at impact.
    """

    t: float
    v: float
    x: float
    xd: float
    a: float


def orbit_speeds(period: float, g: float, alpha: float) -> tuple[float, float]:
    """Return the ball speed after impact and the racket velocity at impact of a period-1 orbit.

    For the period ``T``: ``v* = g T / 2`` and ``xd* = v* (1 - alpha) / (1 + alpha)``.
    """
    period = positive_float(period, "period")
    g, alpha = gravity(g), restitution(alpha)
    v = 0.5 * g * period
    return v, v * (1.0 - alpha) / (1.0 + alpha)


def period_one_orbits(
    racket: Racket, period: float, *, g: float = 9.81, alpha: float = 0.5, samples: int = 2048
) -> list[Orbit]:
    """Return the period-1 orbits of a racket of period ``period``.

    Impact phases where the racket's velocity is ``xd*`` and the ball, launched there, first meets
    the racket one period later.

    The phases are the roots of ``xd_P(t) = xd*`` in one period (bracketed on ``samples``
    points and refined by Brent's method); each candidate is checked with :func:`next_impact`.
    """
    racket = _racket(racket)
    g, alpha = gravity(g), restitution(alpha)
    period = positive_float(period, "period")
    samples = positive_int(samples, "samples", minimum=8)
    v_star, xd_star = orbit_speeds(period, g, alpha)
    ts = np.linspace(0.0, period, samples + 1)
    f = np.asarray(racket(ts)[1], float) - xd_star
    out = []
    for k in range(samples):
        if f[k] == 0.0 or f[k] * f[k + 1] < 0.0:
            tk = ts[k] if f[k] == 0.0 else brentq(
                lambda s: float(racket(s)[1]) - xd_star, ts[k], ts[k + 1], xtol=1e-14
            )
            try:
                t_next, _ = next_impact(racket, tk, v_star, g=g, alpha=alpha)
            except ValueError:
                continue
            if abs(t_next - tk - period) < 1e-7 * period:
                x, xd, a = (float(c) for c in racket(tk))
                out.append(Orbit(float(tk), v_star, x, xd, a))
    return out


def orbit_jacobian(a_star: float, *, g: float = 9.81, alpha: float = 0.5) -> np.ndarray:
    r"""Jacobian of the exact impact map at a period-1 orbit, in the state ``(t_n, v_n)``.

    .. math::

        J = \begin{pmatrix} 1 & (1+\alpha)/g \\ (1+\alpha) a^* &
            \alpha^2 + (1+\alpha)^2 a^*/g \end{pmatrix}

    It follows from implicit differentiation of the flight equation, using ``g T = 2 v*`` and
    ``v* + xd* = 2 v* / (1 + alpha)`` [1]_.

    References
    ----------
    .. [1] S. Schaal, D. Sternad and C. G. Atkeson, *J. Motor Behavior* 28(2), 1996.
    """
    g, alpha = gravity(g), restitution(alpha)
    a = float(as_float_array(a_star, "a_star", ndim=0))
    return np.array(
        [[1.0, (1.0 + alpha) / g], [(1.0 + alpha) * a, alpha**2 + (1.0 + alpha) ** 2 * a / g]]
    )


def orbit_eigenvalues(a_star: float, *, g: float = 9.81, alpha: float = 0.5) -> np.ndarray:
    """Eigenvalues of :func:`orbit_jacobian` (complex array of 2)."""
    return np.linalg.eigvals(orbit_jacobian(a_star, g=g, alpha=alpha)).astype(complex)


def spectral_radius(a_star: float, *, g: float = 9.81, alpha: float = 0.5) -> float:
    """Largest eigenvalue modulus at the orbit.

    The per-bounce rate at which perturbations decay (< 1: stable).
    """
    return float(np.max(np.abs(orbit_eigenvalues(a_star, g=g, alpha=alpha))))


def numerical_jacobian(
    racket: Racket, orbit: Orbit, *, g: float = 9.81, alpha: float = 0.5, step: float = 1e-6
) -> np.ndarray:
    """Jacobian of the exact map at ``orbit`` by central differences of :func:`next_impact`.

    The time column is the change of the next impact time relative to ``t_n + T``: the state is
    ``(t_n, v_n)`` and the racket is periodic.
    """
    step = positive_float(step, "step")
    cols = []
    for dt, dv in ((step, 0.0), (0.0, step)):
        plus = np.array(next_impact(racket, orbit.t + dt, orbit.v + dv, g=g, alpha=alpha))
        minus = np.array(next_impact(racket, orbit.t - dt, orbit.v - dv, g=g, alpha=alpha))
        cols.append((plus - minus) / (2.0 * step))
    return np.column_stack(cols)


def stable_band(g: float = 9.81, alpha: float = 0.5) -> tuple[float, float]:
    r"""Return the racket accelerations at impact for which the period-1 orbit is stable.

    .. math:: -\frac{2 g (1 + \alpha^2)}{(1 + \alpha)^2} < a^* < 0
    """
    g, alpha = gravity(g), restitution(alpha)
    return -2.0 * g * (1.0 + alpha**2) / (1.0 + alpha) ** 2, 0.0


def maximal_stability_band(g: float = 9.81, alpha: float = 0.5) -> tuple[float, float]:
    r"""Return the accelerations where both eigenvalues are complex with modulus ``alpha``.

    That modulus is the smallest possible, since ``det J = alpha^2``:

    .. math:: -g < a^* < -g \frac{(1 - \alpha)^2}{(1 + \alpha)^2}
    """
    g, alpha = gravity(g), restitution(alpha)
    return -g, -g * (1.0 - alpha) ** 2 / (1.0 + alpha) ** 2


# ---------------------------------------------------------------------------------------------
# design recipe
@dataclass(frozen=True)
class SineDesign:
    """A sinusoidal racket ``x_P = offset + A sin(omega t)`` with a period-1 orbit.

    The orbit has the wanted height and impact acceleration (see :func:`design_sine`).
    """

    height: float
    a_star: float
    g: float
    alpha: float
    amplitude: float
    omega: float
    impact_phase: float
    v_star: float
    racket_velocity: float
    offset: float = 0.0

    @property
    def period(self) -> float:
        """Period ``2 pi / omega`` of the racket (s)."""
        return 2.0 * math.pi / self.omega

    @property
    def impact_time(self) -> float:
        """First impact time of the orbit, ``theta / omega`` in ``[0, T)``."""
        return (self.impact_phase % (2.0 * math.pi)) / self.omega

    @property
    def impact_height(self) -> float:
        """Racket height at impact."""
        return self.offset + self.amplitude * math.sin(self.impact_phase)

    @property
    def apex(self) -> float:
        """Apex height of the orbit (the impact height plus ``height``)."""
        return self.impact_height + self.height

    @property
    def gamma(self) -> float:
        """Dimensionless racket acceleration ``A omega^2 / g``.

        The map depends only on it and ``alpha`` up to scaling.
        """
        return self.amplitude * self.omega**2 / self.g

    def racket(self) -> SineRacket:
        """Return the racket of this design as a :class:`SineRacket`."""
        return SineRacket(self.amplitude, self.omega, self.offset)


def design_sine(
    height: float, a_star: float, *, g: float = 9.81, alpha: float = 0.5, offset: float = 0.0
) -> SineDesign:
    r"""Return the amplitude, frequency and impact phase of a sine racket for a wanted bounce.

    The bounce rises ``height`` above the impact point, with racket acceleration ``a_star`` at
    impact.

    .. math::

        T = \sqrt{8 h / g},\quad \omega = 2\pi/T,\quad v^* = g T / 2,\quad
        \dot x^* = v^* \frac{1 - \alpha}{1 + \alpha},

        A = \sqrt{(\dot x^*/\omega)^2 + (a^*/\omega^2)^2},\quad
        A \omega \cos\theta = \dot x^*,\quad -A \omega^2 \sin\theta = a^*.
    """
    height = positive_float(height, "height")
    g, alpha = gravity(g), restitution(alpha)
    a = float(as_float_array(a_star, "a_star", ndim=0))
    period = math.sqrt(8.0 * height / g)
    omega = 2.0 * math.pi / period
    v_star, xd_star = orbit_speeds(period, g, alpha)
    amplitude = math.hypot(xd_star / omega, a / omega**2)
    theta = math.atan2(-a / omega**2, xd_star / omega)
    return SineDesign(
        height, a, g, alpha, amplitude, omega, theta, v_star, xd_star, float(offset)
    )


def sine_orbit_at_amplitude(design: SineDesign, amplitude: float) -> SineDesign:
    """Return the decelerating orbit of the same sine period with a new amplitude ``A``.

    The impact velocity is fixed by the period, so ``cos theta = xd* / (A omega)`` and the impact
    acceleration becomes ``a* = -A omega^2 sin theta`` (``A`` must exceed ``xd* / omega``).
    """
    amplitude = positive_float(amplitude, "amplitude")
    c = design.racket_velocity / (amplitude * design.omega)
    if c >= 1.0:
        raise ValueError(
            f"amplitude: {amplitude} m is too small to reach the impact velocity "
            f"{design.racket_velocity:.3f} m/s at this period (needs > "
            f"{design.racket_velocity / design.omega:.4f} m)"
        )
    theta = math.acos(c)
    a = -amplitude * design.omega**2 * math.sin(theta)
    return SineDesign(
        design.height, a, design.g, design.alpha, amplitude, design.omega, theta,
        design.v_star, design.racket_velocity, design.offset,
    )


# ---------------------------------------------------------------------------------------------
# measuring stability from a sequence of impacts
def orbit_residuals(times, velocities, period: float, g: float) -> np.ndarray:
    """How far each impact is from a period-1 orbit: ``(g (t_n - t_{n-1} - T), v_n - v_{n-1})``.

    Both components vanish on any period-1 orbit of period ``T`` and are linear in the deviation
    from it near one, so they decay at the rate of the map's eigenvalues; they need no knowledge
    of where the orbit is (useful for a simulated ball whose soft contact shifts it).
    Returns an array (N - 1, 2) for N impacts.
    """
    t = as_float_array(times, "times", ndim=1)
    v = as_float_array(velocities, "velocities", ndim=1)
    if t.shape != v.shape:
        raise ValueError("times and velocities must have the same length")
    return np.column_stack([g * (np.diff(t) - period), np.diff(v)])


def decay_rate(
    residuals, *, floor: float = 1e-9, skip: int = 1, max_points: int | None = None
) -> tuple[float, int]:
    """Per-bounce geometric rate of ``|residual_n|``.

    ``exp`` of the least-squares slope of ``log |r_n|`` against ``n``, over the bounces from
    ``skip`` until the norm first drops below ``floor`` (the noise floor of the measurement).
    Returns ``(rate, points used)``; ``(nan, n)`` when fewer than three points lie above the floor.
    """
    r = np.linalg.norm(np.atleast_2d(as_float_array(residuals, "residuals")), axis=-1)
    if r.ndim == 0:
        r = np.atleast_1d(r)
    r = r[skip:]
    below = np.nonzero(r < floor)[0]
    end = int(below[0]) if below.size else r.size
    if max_points is not None:
        end = min(end, max_points)
    if end < 3:
        return math.nan, end
    n = np.arange(end)
    slope = np.polyfit(n, np.log(r[:end]), 1)[0]
    return float(math.exp(slope)), end


def identify_rate(residual_runs, *, floor: float = 0.0) -> float:
    """Return the spectral radius of the linear map ``r_{n+1} = M r_n`` fitted to residuals.

    Fitted by least squares to the residual sequences of one or more runs (pairs where both norms
    exceed ``floor``).

    Near a period-1 orbit the residuals of :func:`orbit_residuals` obey
    ``r_{n+1} = P J P^{-1} r_n`` with ``P = diag(g, 1)``, so the fitted ``M`` has the
    eigenvalues of the map's Jacobian: this measures the convergence rate from a simulated
    response without knowing where the orbit is.
    """
    xs, ys = [], []
    for run in residual_runs:
        r = np.atleast_2d(as_float_array(run, "residual_runs", ndim=2))
        norm = np.linalg.norm(r, axis=1)
        ok = (norm[:-1] > floor) & (norm[1:] > floor)
        xs.append(r[:-1][ok])
        ys.append(r[1:][ok])
    x = np.concatenate(xs) if xs else np.zeros((0, 2))
    y = np.concatenate(ys) if ys else np.zeros((0, 2))
    if x.shape[0] < 3:
        return math.nan
    m, *_ = np.linalg.lstsq(x, y, rcond=None)
    return float(np.max(np.abs(np.linalg.eigvals(m.T))))
