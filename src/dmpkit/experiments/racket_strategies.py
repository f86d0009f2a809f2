"""The three racket strategies of Schaal's (2006) [1]_ ball-bouncing study, for the 1-D task.

Each controller plans the racket's trajectory for the coming flight from what it sees just after
an impact (the time, the ball's height and velocity), and the flight is then resolved exactly by
:func:`dmpkit.experiments.impact_map.next_impact`:

* :class:`OscillatorController`: open loop, the racket follows a periodic trajectory produced by a
  rhythmic DMP, designed to hit with a negative acceleration ``a* < 0`` (dynamically stable
  bouncing, the DMP strategy) [1]_ [2]_;
* :class:`ConstantVelocityController`: the impact is planned at a fixed height with the racket
  velocity that restores the ball's energy, at zero racket acceleration (``a* = 0``) [3]_;
* :class:`MirrorLawController`: the racket mirrors the ball, ``x_P = -kappa x_B`` with
  ``kappa = kappa_0 + kappa_1 (E* - E)`` and ball energy ``E = g x_B + xd_B^2 / 2``, so it hits
  while accelerating upwards (``a* = kappa g > 0``) [4]_.

The feedback controllers are given the ball's true state after each impact (perfect perception);
the oscillator sees nothing.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006 (section 3.1).
.. [2] S. Schaal, D. Sternad and C. G. Atkeson, "One-handed juggling: a dynamical approach to a
   rhythmic movement task," *Journal of Motor Behavior* 28(2), 1996, pp. 165-183.
.. [3] A. A. Rizzi and D. E. Koditschek, "Further progress in robot juggling: solvable mirror
   laws," *Proc. IEEE ICRA*, 1994 (and the energy-restoring impact planning it discusses).
.. [4] M. Buehler, D. E. Koditschek and P. J. Kindlmann, "Planning and control of robotic
   juggling and catching tasks," *International Journal of Robotics Research* 13(2), 1994.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dmpkit._validation import positive_float, positive_int
from dmpkit.experiments.impact_map import (
    BallLost,
    ImpactSequence,
    SampledRacket,
    SineDesign,
    gravity,
    next_impact,
    restitution,
)
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP


# ---------------------------------------------------------------------------------------------
# the oscillator: a rhythmic DMP learned from a designed sine
def fit_oscillator(design: SineDesign, *, n_basis: int = 50) -> RhythmicDMP:
    """Return a one-DOF :class:`RhythmicDMP` learned from one period of the designed sine.

    The racket sine is a synthetic demonstration, sampled at 1 ms.
    """
    t = np.linspace(0.0, design.period, 1001)
    x, xd, xdd = design.racket()(t)
    return RhythmicDMP(n_basis).fit(t, x[:, None], xd[:, None], xdd[:, None], period=design.period)


def oscillator_racket(
    dmp: RhythmicDMP,
    duration: float,
    *,
    dt: float = 0.001,
    amplitude_change: tuple[float, float] | None = None,
) -> SampledRacket:
    """Return the racket trajectory the rhythmic DMP produces open loop over ``duration`` seconds.

    The DMP starts on its limit cycle at phase 0.

    ``amplitude_change = (time, r)`` gives the oscillator the new amplitude ``r`` from ``time``
    on (the rollout continues from the state and phase it had): re-parameterising only the
    oscillator.
    """
    duration = positive_float(duration, "duration")
    dt = positive_float(dt, "dt")
    if amplitude_change is None:
        return SampledRacket.from_trajectory(dmp.rollout(t_end=duration, dt=dt))
    t_c = positive_float(amplitude_change[0], "amplitude_change time")
    r_new = positive_float(amplitude_change[1], "amplitude_change amplitude")
    k_c = max(1, round(t_c / dt))
    first = dmp.rollout(t_end=k_c * dt, dt=dt)
    phase = 2.0 * math.pi * (k_c * dt) / dmp.period_
    second = dmp.rollout(
        t_end=duration - k_c * dt,
        dt=dt,
        amplitude=r_new,
        phase=phase,
        start=first.y[-1],
        start_velocity=first.yd[-1],
    )
    t = np.concatenate([first.t, k_c * dt + second.t[1:]])
    cols = [np.concatenate([a[:, 0], b[1:, 0]]) for a, b in
            ((first.y, second.y), (first.yd, second.yd), (first.ydd, second.ydd))]
    return SampledRacket(t, *cols)


# ---------------------------------------------------------------------------------------------
# controllers
class OscillatorController:
    """Open loop: the same racket trajectory whatever the ball does (the DMP strategy)."""

    name = "oscillator (DMP, a* < 0)"

    def __init__(self, racket) -> None:
        if not callable(racket):
            raise TypeError("racket must be callable, racket(t) -> (x, xd, xdd)")
        self.racket = racket

    def plan(self, t: float, x: float, v: float):
        """Return the fixed racket trajectory, whatever the ball does."""
        return self.racket


@dataclass(frozen=True)
class _Quintic:
    """A quintic from (x0, v0, a0) at t0 to (x1, v1, 0) at t1, then constant velocity v1."""

    t0: float
    t1: float
    coef: np.ndarray
    x1: float
    v1: float

    def __call__(self, t):
        t = np.asarray(t, float)
        s = np.clip(t - self.t0, 0.0, self.t1 - self.t0)
        c = self.coef
        x = np.polyval(c, s)
        xd = np.polyval(np.polyder(c), s)
        xdd = np.polyval(np.polyder(c, 2), s)
        after = t > self.t1
        x = np.where(after, self.x1 + self.v1 * (t - self.t1), x)
        xd = np.where(after, self.v1, xd)
        xdd = np.where(after, 0.0, xdd)
        return x, xd, xdd


def _quintic(t0, x0, v0, a0, t1, x1, v1, a1) -> np.ndarray:
    """Coefficients (highest power first) of the quintic meeting both end states."""
    d = t1 - t0
    m = np.array(
        [
            [d**5, d**4, d**3],
            [5 * d**4, 4 * d**3, 3 * d**2],
            [20 * d**3, 12 * d**2, 6 * d],
        ]
    )
    rhs = np.array(
        [x1 - (x0 + v0 * d + 0.5 * a0 * d * d), v1 - (v0 + a0 * d), a1 - a0]
    )
    c5, c4, c3 = np.linalg.solve(m, rhs)
    return np.array([c5, c4, c3, 0.5 * a0, v0, x0])


class ConstantVelocityController:
    r"""Plans each impact at height ``level`` with the racket velocity for the target speed.

    That velocity restores the ball to the target speed, at zero acceleration.

    From the ball's velocity ``v_n`` after impact at ``level``, the ball returns after
    ``2 v_n / g`` with ``-v_n``; the racket velocity giving ``v* `` after the next impact under
    the controller's restitution estimate ``alpha_hat`` is

    .. math:: \dot x_P = \frac{v^* - \hat\alpha v_n}{1 + \hat\alpha}.

    The racket reaches it on a quintic from its state at the last impact and keeps that velocity
    through the impact.
    """

    name = "constant velocity (a* = 0)"

    def __init__(self, v_star: float, *, g: float, alpha_hat: float, level: float = 0.0) -> None:
        self.v_star = positive_float(v_star, "v_star")
        self.g = gravity(g)
        self.alpha_hat = restitution(alpha_hat, "alpha_hat")
        self.level = float(level)
        self._state = (0.0, 0.0)

    def plan(self, t: float, x: float, v: float):
        """Plan the next impact from the state ``(x, v)`` of the ball just after impact at ``t``."""
        g, a = self.g, self.alpha_hat
        drop = max(x - self.level, 0.0)
        flight = (max(v, 0.0) + math.sqrt(max(v, 0.0) ** 2 + 2.0 * g * drop)) / g
        t_hit = t + flight
        v_in = v - g * flight
        xd_hit = (self.v_star + a * v_in) / (1.0 + a)
        v0, a0 = self._state
        coef = _quintic(t, x, v0, a0, t_hit, self.level, xd_hit, 0.0)
        self._state = (xd_hit, 0.0)
        return _Quintic(t, t_hit, coef, self.level, xd_hit)


@dataclass(frozen=True)
class _MirrorFlight:
    """``x_P = level - kappa (x_B(t) - level)`` for one ballistic flight of the ball."""

    t0: float
    x0: float
    v0: float
    g: float
    kappa: float
    level: float

    def __call__(self, t):
        s = np.asarray(t, float) - self.t0
        xb = self.x0 + self.v0 * s - 0.5 * self.g * s * s
        vb = self.v0 - self.g * s
        k = self.kappa
        return self.level - k * (xb - self.level), -k * vb, k * self.g + 0.0 * s


class MirrorLawController:
    """The mirror law: ``x_P = -kappa x_B`` about the impact level.

    With ``kappa = kappa_0 + kappa_1 (E* - E)`` and ``E = g x_B + xd_B^2 / 2``.

    ``kappa_0 = (1 - alpha_hat) / (1 + alpha_hat)`` returns a ball of the target energy to it;
    ``kappa_1`` feeds the energy error back (default: half the deadbeat gain
    ``1 / ((1 + alpha_hat) v*^2)``).
    """

    name = "mirror law (a* > 0)"

    def __init__(
        self,
        v_star: float,
        *,
        g: float,
        alpha_hat: float,
        kappa1: float | None = None,
        level: float = 0.0,
    ) -> None:
        self.v_star = positive_float(v_star, "v_star")
        self.g = gravity(g)
        self.alpha_hat = restitution(alpha_hat, "alpha_hat")
        self.kappa0 = (1.0 - self.alpha_hat) / (1.0 + self.alpha_hat)
        deadbeat = 1.0 / ((1.0 + self.alpha_hat) * self.v_star**2)
        self.kappa1 = 0.5 * deadbeat if kappa1 is None else positive_float(kappa1, "kappa1")
        self.level = float(level)

    def plan(self, t: float, x: float, v: float):
        """Return the racket of the next flight by the mirror law, from the ball after impact."""
        energy = self.g * (x - self.level) + 0.5 * v * v
        target = 0.5 * self.v_star**2
        kappa = max(self.kappa0 + self.kappa1 * (target - energy), 0.0)
        return _MirrorFlight(t, x, v, self.g, kappa, self.level)


# ---------------------------------------------------------------------------------------------
# simulation
def simulate_strategy(
    controller,
    t0: float,
    x0: float,
    v0: float,
    n_bounces: int,
    *,
    g: float,
    alpha: float,
    perturb: Callable[[int, float, float], float] | None = None,
    apex_range: tuple[float, float] | None = None,
) -> ImpactSequence:
    """Bounce a ball with ``controller`` for ``n_bounces`` impacts (exact flights).

    ``perturb(k, t, v) -> v`` changes the ball's velocity right after impact ``k`` (before the
    controller sees it). The ball is lost when it does not leave the racket or, with
    ``apex_range = (lo, hi)``, when an apex falls outside it.
    """
    g, alpha = gravity(g), restitution(alpha)
    n_bounces = positive_int(n_bounces, "n_bounces")
    t, x, v = float(t0), float(x0), float(v0)
    rows = []
    racket = controller.plan(t, x, v)
    _, xd0, xdd0 = (float(c) for c in racket(t))
    rows.append((t, v, math.nan, x, xd0, xdd0))
    reason = ""
    for k in range(1, n_bounces + 1):
        try:
            t_new, v_new = next_impact(racket, t, v, g=g, alpha=alpha, x=x)
        except BallLost as exc:
            reason = str(exc)
            break
        except ValueError as exc:
            reason = f"the ball was lost: {exc}"
            break
        xp, xdp, xddp = (float(c) for c in racket(t_new))
        v_in = v - g * (t_new - t)
        if perturb is not None:
            v_new = float(perturb(k, t_new, v_new))
        rows.append((t_new, v_new, v_in, xp, xdp, xddp))
        t, x, v = t_new, xp, v_new
        apex = x + max(v, 0.0) ** 2 / (2.0 * g)
        if apex_range is not None and not apex_range[0] <= apex <= apex_range[1]:
            reason = f"the ball was lost: apex {apex:.3f} m after impact {k}"
            break
        racket = controller.plan(t, x, v)
    arr = np.array(rows, float)
    return ImpactSequence(
        *(arr[:, i].copy() for i in range(6)), g=g, lost=bool(reason), reason=reason
    )


def recovery_time(seq: ImpactSequence, k_push: int, reference: float, tolerance: float) -> float:
    """Return the seconds from impact ``k_push`` until every later apex is near ``reference``.

    The flight it disturbs is included; near means within ``tolerance`` (``inf`` if it never
    settles, 0 if it never left).
    """
    apex = seq.apex
    if k_push >= apex.size:
        return math.inf
    off = np.abs(apex - reference) > tolerance
    off[:k_push] = False
    last = np.nonzero(off)[0]
    if last.size == 0:
        return 0.0
    k = int(last[-1]) + 1
    if k >= apex.size:
        return math.inf
    return float(seq.t[k] - seq.t[k_push])
