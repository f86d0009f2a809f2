"""The vertical ball-and-racket task simulated in MuJoCo, for comparison with the exact impact map.

The scene (:func:`dmpkit.robot.bouncing_models.vertical_bouncing_model`) has a ball and a heavy
racket on vertical slide joints; the racket rides a joint spring, so started on the designed sine it
keeps
to it with no control, and a whole run is one call of MuJoCo's ``rollout`` (no Python per
physics step). Impacts are read off the recorded states: contact onset and release are where the
ball-racket gap crosses zero (interpolated between physics steps), touches less than 2 ms apart
are one impact, and the ball's velocity after an impact is its release velocity taken back
ballistically to the onset, so that ``(t_n, v_n)`` is the state of the impact map. The racket
acceleration of an impact is taken at the middle of the contact (onset and release averaged), the
effective instant of a soft impact: the racket's acceleration changes by several per cent over
the few milliseconds the contact lasts.

The contact is MuJoCo's soft contact with the ``solref`` of
:func:`dmpkit.robot.builders.restitution_solref`; its effective coefficient of restitution is
measured by a drop test (:func:`drop_test`) and that value is used in all predictions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from dmpkit.experiments.impact_map import ImpactSequence, SineDesign, orbit_residuals
from dmpkit.robot.bouncing_models import vertical_bouncing_model

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass(frozen=True)
class VerticalSetup:
    """Simulation settings of the vertical scene.

    Nominal restitution, contact natural frequency (rad/s) and physics step (s).
    """

    restitution: float = 0.5
    contact_frequency: float = 400.0
    timestep: float = 0.0001

    def model(self, g: float, racket_frequency: float = 0.0) -> mujoco.MjModel:
        """Return the compiled vertical scene for gravity ``g`` (and a racket frequency)."""
        return vertical_bouncing_model(
            restitution=self.restitution,
            contact_frequency=self.contact_frequency,
            timestep=self.timestep,
            gravity=g,
            racket_frequency=racket_frequency,
        )


def _roll(model: mujoco.MjModel, qpos, qvel, t0: float, nstep: int) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    data.time = t0
    state = np.empty(mujoco.mj_stateSize(model, _STATE))
    mujoco.mj_getState(model, data, state, _STATE)
    out, _ = rollout.rollout(model, data, state[None], nstep=int(nstep))
    return out[0]


def impacts_from_states(states: np.ndarray, g: float, merge: float = 0.002):
    """Return the impacts ``(t_n, v_n, x_n, release times)`` from rollout states.

    The states are rows ``[time, racket_z, ball_z, racket_vz, ball_vz]``.
    """
    t, zr, zb, _vr, vb = (states[:, i] for i in range(5))
    gap = zb - zr
    inside = gap < 0.0
    on = np.nonzero(inside[1:] & ~inside[:-1])[0] + 1
    off = np.nonzero(~inside[1:] & inside[:-1])[0] + 1
    if on.size == 0:
        return (np.zeros(0),) * 4
    off = off[off > on[0]]
    n = min(on.size, off.size)
    on, off = on[:n], off[:n]

    def cross(k):
        g0, g1 = gap[k - 1], gap[k]
        return t[k - 1] + (t[k] - t[k - 1]) * g0 / (g0 - g1)

    t_on, t_off = cross(on), cross(off)
    first = np.concatenate([[0], np.nonzero(t_on[1:] - t_off[:-1] > merge)[0] + 1])
    last = np.append(first[1:] - 1, n - 1)
    t_imp = t_on[first]
    t_rel = t_off[last]
    v_rel = vb[off[last]] + g * (t[off[last]] - t_rel)
    v_imp = v_rel + g * (t_rel - t_imp)
    w = (t_imp - t[on[first] - 1]) / (t[on[first]] - t[on[first] - 1])
    x_imp = zr[on[first] - 1] * (1 - w) + zr[on[first]] * w
    return t_imp, v_imp, x_imp, t_rel


def drop_test(setup: VerticalSetup, g: float, speed: float) -> float:
    """Return the effective coefficient of restitution.

    The ball hits the resting racket at ``speed``; the ratio of its speeds after (taken back to
    the onset) and before is returned.
    """
    model = setup.model(g)
    h = 0.01
    states = _roll(model, [0.0, h], [0.0, -speed], 0.0, int(0.1 / setup.timestep))
    t_imp, v_imp, _, _ = impacts_from_states(states, g)
    if t_imp.size == 0:
        raise RuntimeError("drop test: the ball never reached the racket")
    v_in = -speed - g * t_imp[0]
    return float(v_imp[0] / -v_in)


def simulate_sine(
    setup: VerticalSetup, design: SineDesign, n_bounces: int, kick: float
) -> ImpactSequence:
    """Bounce the ball ``n_bounces`` times on the designed sine.

    Starting on the orbit with the ball's velocity after the first impact multiplied by
    ``1 + kick``.
    """
    g = design.g
    model = setup.model(g, design.omega)
    x, xd, _ = (float(c) for c in design.racket()(design.impact_time))
    nstep = math.ceil((n_bounces + 2.0) * design.period / setup.timestep)
    states = _roll(
        model, [x, x + 1e-9], [xd, design.v_star * (1.0 + kick)], design.impact_time, nstep
    )
    t_imp, v_imp, x_imp, t_rel = impacts_from_states(states, g)
    t = np.concatenate([[design.impact_time], t_imp])
    v = np.concatenate([[design.v_star * (1.0 + kick)], v_imp])
    xs = np.concatenate([[x], x_imp])
    mid = np.concatenate([[design.impact_time], 0.5 * (t_imp + t_rel)])
    acc = np.asarray(design.racket()(mid)[2], float)
    keep = slice(0, n_bounces + 1)
    t, v, xs, acc = t[keep], v[keep], xs[keep], acc[keep]
    xd_all = np.asarray(design.racket()(t)[1], float)
    short = np.diff(t) < 0.25 * design.period
    lost = bool(np.any(short)) or t.size < n_bounces + 1
    if np.any(short):
        k = int(np.argmax(short)) + 1
        t, v, xs, acc, xd_all = t[:k], v[:k], xs[:k], acc[:k], xd_all[:k]
    v_in = np.concatenate([[math.nan], v[:-1] - g * np.diff(t)])
    return ImpactSequence(
        t, v, v_in, xs, xd_all, acc, g=g, lost=lost,
        reason="the ball stopped bouncing (flights shorter than a quarter period)" if lost else "",
    )


def residual_ratio(seq: ImpactSequence, period: float, window: int = 10) -> float:
    """Return the largest orbit residual over the last ``window`` bounces over the first's.

    Below 1 the perturbation decays; a period-2 or lost ball stays >= 1.
    """
    res = np.linalg.norm(orbit_residuals(seq.t, seq.v, period, seq.g), axis=1)
    if res.size < 2 * window:
        return math.inf
    return float(res[-window:].max() / res[:window].max())


@dataclass(frozen=True)
class SimulatedOrbit:
    """A period-1 orbit of the simulated ball and racket, found on the simulator's own map.

    Attributes
    ----------
    t_onset : float
        Contact onset time of the orbit's impact (s, within the first racket period or near it).
    v_in : float
        Ball velocity just before the contact (m/s, negative).
    t_release : float
        End of the contact (s).
    eigenvalues : array (2,)
        Eigenvalues of the simulator's return map at the orbit (finite differences).
    a_onset, a_mid : float
        Racket acceleration at contact onset and at the middle of the contact (m/s^2).
    """

    t_onset: float
    v_in: float
    t_release: float
    eigenvalues: np.ndarray
    a_onset: float
    a_mid: float

    @property
    def spectral_radius(self) -> float:
        """Largest eigenvalue modulus (< 1: stable)."""
        return float(np.max(np.abs(self.eigenvalues)))


def return_map(setup: VerticalSetup, design: SineDesign, t_onset: float, v_in: float,
               model: mujoco.MjModel | None = None):
    """One bounce of the simulation: ``(t_n, v_n) -> (t_{n+1} - T, v_{n+1})`` and the release.

    The state is the contact onset time and the ball's velocity just before it. The ball starts
    0.5 ms before the onset on the ballistic path that meets the racket at ``t_onset``; the next
    onset and the velocity before it are read off the states (:func:`impacts_from_states`).
    Returns ``(state, t_release)`` or ``None`` when there is no second impact.
    """
    g = design.g
    model = setup.model(g, design.omega) if model is None else model
    lead = 5e-4
    x_onset = float(design.racket()(t_onset)[0])
    x, xd, _ = (float(c) for c in design.racket()(t_onset - lead))
    ball = x_onset - v_in * lead - 0.5 * g * lead**2
    states = _roll(model, [x, ball], [xd, v_in + g * lead], t_onset - lead,
                   math.ceil(1.3 * design.period / setup.timestep))
    t_imp, v_imp, _, t_rel = impacts_from_states(states, g)
    if t_imp.size < 2:
        return None
    nxt = np.array([t_imp[1] - design.period, v_imp[0] - g * (t_imp[1] - t_imp[0])])
    return nxt, float(t_rel[0])


def simulated_orbit(setup: VerticalSetup, design: SineDesign, guess, *, iterations: int = 12,
                    steps=(2e-5, 2e-4)) -> SimulatedOrbit | None:
    """Find the simulator's own period-1 orbit near ``guess = (t_onset, v_in)`` by Newton's method.

    The Jacobian of :func:`return_map` is taken by central differences (``steps`` in s and m/s);
    its eigenvalues at the orbit are the simulator's counterpart of the impact map's, with the
    soft contact's duration and its time-step scatter in them. Returns ``None`` where Newton's
    method does not converge (no orbit near the guess: past a fold of the orbit family).
    """
    model = setup.model(design.g, design.omega)
    z = np.array(guess, float)
    h = np.asarray(steps, float)
    jac = np.eye(2)
    for _ in range(iterations):
        here = return_map(setup, design, *z, model=model)
        if here is None:
            return None
        for k in range(2):
            e = np.zeros(2)
            e[k] = h[k]
            plus = return_map(setup, design, *(z + e), model=model)
            minus = return_map(setup, design, *(z - e), model=model)
            if plus is None or minus is None:
                return None
            jac[:, k] = (plus[0] - minus[0]) / (2.0 * h[k])
        try:
            dz = np.linalg.solve(jac - np.eye(2), z - here[0])
        except np.linalg.LinAlgError:
            return None
        z = z + dz
        if abs(dz[0]) < 1e-7 and abs(dz[1]) < 1e-6:
            break
    else:
        return None
    here = return_map(setup, design, *z, model=model)
    if here is None or not np.all(np.abs(here[0] - z) < [1e-5, 1e-4]):
        return None
    t_rel = here[1]
    racket = design.racket()
    return SimulatedOrbit(float(z[0]), float(z[1]), t_rel, np.linalg.eigvals(jac),
                          float(racket(z[0])[2]), float(racket(0.5 * (z[0] + t_rel))[2]))
