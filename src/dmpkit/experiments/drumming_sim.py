"""The drumming humanoid in simulation.

The synthetic stroke, the superposed primitives and the controller's events (measurements:
:mod:`dmpkit.experiments.drumming_analysis`).

Every joint of the 30-DOF humanoid is driven by one superposed movement (Schaal 2006, Section 2.1),
``theta = theta_o + theta_r``: a rhythmic DMP learned from a synthetic two-cycle demonstration
oscillates around a rest position ``theta_o`` that a discrete DMP moves. Both arms play the same
learned stroke, the right arm's DOFs half a cycle later on the one shared phase, so the arms are
in anti-phase; waist, neck and legs sway gently on the same phase. The left arm's rest position
moves between the drum and the cymbal, triggered by the measured velocity zero crossing of the
left stick tip at impact (:meth:`dmpkit.robot.ExecutionLoop.on`); the rest position is planned in
joint space, or in Cartesian space (the left stick tip) and mapped through inverse kinematics.

References
----------
Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans and
humanoid robotics. In *Adaptive Motion of Animals and Machines*, Springer, 261-280.

Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P. and Schaal, S. (2013). Dynamical
movement primitives: learning attractor models for motor behaviors. *Neural Computation* 25,
328-373.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from dmpkit._validation import choice, positive_float
from dmpkit.data.trajectory import Trajectory
from dmpkit.experiments.drumming_beats import BeatTracker, TempoProfile
from dmpkit.primitives.events import VelocityZeroCrossing
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
from dmpkit.primitives.superposition import Superposition, point_to_point_dmp
from dmpkit.robot import (
    CYMBAL_POSTURE,
    DRUM_POSTURE,
    STICK_RADIUS,
    ExecutionLog,
    ExecutionLoop,
    InverseKinematics,
    humanoid_drummer_model,
    humanoid_parts,
    playing_surfaces,
)

PLANNING = ("joint", "cartesian")
#: Kernels per joint of the rhythmic DMP. The stroke's sharp bottom needs more than the usual
#: 25: with 25 the learned wrist acceleration ripples by 4 rad/s^2 (of 13) about the
#: demonstration's, with 40 by 0.2 rad/s^2.
N_BASIS = 40
#: Touches of a stick and an instrument this close (s) are one physical contact.
CONTACT_MERGE_GAP = 0.05
#: An impact trigger needs the stick to have touched an instrument this recently (s): the
#: measured zero crossing of a stroke that met no drum or cymbal (a swing through the air)
#: triggers nothing.
TRIGGER_CONTACT_WINDOW = 0.02
INSTRUMENTS = ("drum", "cymbal")
TWO_PI = 2.0 * np.pi

#: Stroke amplitude (rad) of each arm joint in the synthetic demonstration: elbow and wrist do
#: the work, the shoulder follows a little.
STROKE = {"elbow": 0.10, "wrist_flex": 0.13, "shoulder_flex": 0.02}
#: Gentle movements of the rest of the body on the same phase: (amplitude in rad, harmonic).
#: Harmonic 1 sways once per arm cycle, harmonic 2 bobs on every beat.
SWAY = {
    "waist_rot": (0.03, 1),
    "waist_flex": (0.012, 2),
    "neck_pan": (0.05, 1),
    "neck_tilt": (0.03, 2),
    "right_hip_flex": (0.015, 2),
    "left_hip_flex": (0.015, 2),
    "right_knee": (0.03, 2),
    "left_knee": (0.03, 2),
    "right_ankle": (0.015, 2),
    "left_ankle": (0.015, 2),
}
#: Joints the Cartesian rest position moves (through IK of the left stick tip).
LEFT_REACH = ("left_shoulder_flex", "left_shoulder_abd", "left_humeral_rot", "left_elbow")
_HARMONICS = np.arange(1, 5)


def stroke_waveform(phase) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Return the synthetic stroke, its first and second derivative with respect to the phase.

    Four harmonics of the rectified sine (a stick bouncing off a head):

    .. math::

        w(\varphi) = -\frac{1}{c} \sum_{n=1}^{4} \frac{\cos n\varphi}{4n^2 - 1}, \qquad
        c = \sum_{n=1}^{4} \frac{1}{4n^2 - 1}

    so ``w(0) = -1`` is the sharp bottom of the stroke (the impact), the top at ``pi`` is flat,
    and the mean over a cycle is 0.
    """
    phi = np.asarray(phase, float)[..., None]
    coef = 1.0 / (4.0 * _HARMONICS**2 - 1.0)
    c = coef.sum()
    w = -(coef * np.cos(_HARMONICS * phi)).sum(axis=-1) / c
    dw = (coef * _HARMONICS * np.sin(_HARMONICS * phi)).sum(axis=-1) / c
    ddw = (coef * _HARMONICS**2 * np.cos(_HARMONICS * phi)).sum(axis=-1) / c
    return w, dw, ddw


def posture_vector(joint_names, posture: dict[str, float]) -> np.ndarray:
    """Return a posture dict (joint -> angle, missing 0) as a vector in ``joint_names`` order."""
    unknown = set(posture) - set(joint_names)
    if unknown:
        raise ValueError(f"posture: unknown joints {sorted(unknown)}")
    return np.array([posture.get(n, 0.0) for n in joint_names])


def synthetic_demonstration(
    joint_names, *, period: float = 1.0, cycles: int = 2, samples_per_cycle: int = 250
) -> Trajectory:
    """Return a made-up demonstration of drumming: ``cycles`` cycles of the stroke at ``period``.

    Both arms make the stroke of :data:`STROKE` (elbow, wrist, a little shoulder) in phase, about
    the drumming posture; the replay puts the right arm half a cycle later. The body joints of
    :data:`SWAY` move gently; the rest hold the posture. Positions, velocities and accelerations
    are exact (analytic derivatives of :func:`stroke_waveform` and the sway's cosines).
    """
    period = positive_float(period, "period")
    n = int(cycles) * int(samples_per_cycle)
    t = np.arange(n + 1) * period / samples_per_cycle
    phi = TWO_PI * t / period
    rate = TWO_PI / period
    w, dw, ddw = stroke_waveform(phi)
    names = list(joint_names)
    base = posture_vector(names, DRUM_POSTURE)
    y = np.tile(base, (t.size, 1))
    yd = np.zeros_like(y)
    ydd = np.zeros_like(y)
    for side in ("left", "right"):
        for joint, amp in STROKE.items():
            j = names.index(f"{side}_{joint}")
            y[:, j] += amp * w
            yd[:, j] = amp * dw * rate
            ydd[:, j] = amp * ddw * rate**2
    for joint, (amp, h) in SWAY.items():
        j = names.index(joint)
        y[:, j] += amp * np.cos(h * phi)
        yd[:, j] = -amp * h * rate * np.sin(h * phi)
        ydd[:, j] = -amp * (h * rate) ** 2 * np.cos(h * phi)
    return Trajectory(t, y, yd, ydd)


def planned_contact_phase(
    dmp: RhythmicDMP, model: mujoco.MjModel, joint_names, instrument: str = "drum"
) -> float:
    """Return the phase (in ``(-pi, 0]``) at which the planned left stick tip reaches an instrument.

    The learned limit cycle around the instrument's posture (``DRUM_POSTURE`` or
    ``CYMBAL_POSTURE``) is replayed over the half cycle before the stroke's bottom (phase 0); the
    left tip's height from forward kinematics crosses the playing face (plus the stick's radius)
    on the way down at this phase. Aligning the drum's with the metronome's beats makes the plan
    hit on the beat; what the robot adds is its own lag.
    """
    choice(instrument, "instrument", ("drum", "cymbal"))
    names = list(joint_names)
    samples = 2000
    period = dmp.period_
    cycle = dmp.rollout(
        t_end=0.5 * period,
        dt=0.5 * period / samples,
        phase=-np.pi,
        baseline=np.zeros(len(names)),
        phase_offsets=phase_offsets(names),
    )
    rest = posture_vector(names, DRUM_POSTURE if instrument == "drum" else CYMBAL_POSTURE)
    head = playing_surfaces(model)[instrument].centre[2] + STICK_RADIUS
    data = mujoco.MjData(model)
    site = model.site("left_stick_tip").id
    heights = np.empty(cycle.n_samples)
    for k, q in enumerate(cycle.y):
        data.qpos[: len(names)] = rest + q
        mujoco.mj_kinematics(model, data)
        heights[k] = data.site_xpos[site, 2]
    below = np.flatnonzero(heights <= head)
    if below.size == 0:
        raise ValueError("the planned stroke never reaches the drum head")
    k = int(below[0])
    if k == 0:
        return -np.pi
    frac = (heights[k - 1] - head) / (heights[k - 1] - heights[k])
    phase = -np.pi + (k - 1 + frac) * np.pi / samples
    return float(phase)


def phase_offsets(joint_names) -> np.ndarray:
    """``pi`` for the right arm's DOFs (anti-phase), 0 for the others."""
    right = set(humanoid_parts()["right_arm"])
    return np.array([np.pi if n in right else 0.0 for n in joint_names])


@dataclass
class _CachedIK:
    """``ik(x) -> q`` of the whole body.

    The drumming posture with the left arm's reach joints from IK of the left stick tip; the last
    few solutions are remembered (a resting rest position asks for the same point at every tick).
    """

    ik: InverseKinematics
    base: np.ndarray
    index: np.ndarray
    cache: dict = field(default_factory=dict)
    calls: int = 0

    def __call__(self, x) -> np.ndarray:
        key = np.asarray(x, float).tobytes()
        q = self.cache.get(key)
        if q is None:
            self.calls += 1
            q = self.base.copy()
            q[self.index] = self.ik(x)
            if len(self.cache) > 16:
                self.cache.clear()
            self.cache[key] = q
        return q.copy()


@dataclass
class Performance:
    """What one simulated performance produced (see :func:`perform`)."""

    planning: str
    model: mujoco.MjModel
    log: ExecutionLog
    tempo: TempoProfile
    tracker: BeatTracker
    moves: list[tuple[float, float, str]]
    left_triggers: list[float]
    right_triggers: list[float]
    rest_left_elbow: np.ndarray
    demo: Trajectory
    dmp: RhythmicDMP
    contact_phase: float
    ik_calls: int = 0
    saturated_ticks: int = 0


def perform(
    pattern,
    tempo: TempoProfile,
    duration: float,
    *,
    planning: str = "joint",
    move_fraction: float = 0.6,
    demo_period: float = 1.0,
    require_contact: bool = True,
    model: mujoco.MjModel | None = None,
    contact_merge_gap: float = CONTACT_MERGE_GAP,
) -> Performance:
    """Simulate the drumming humanoid for ``duration`` seconds.

    Parameters
    ----------
    pattern : sequence of str
        The 8-beat pattern (validated by :class:`BeatTracker`).
    tempo : TempoProfile
        The metronome; the oscillator's period follows it at every tick (two beats a cycle).
    duration : float
        Simulated time (s).
    planning : {"joint", "cartesian"}
        Where the rest position is planned: joint space (drum and cymbal postures), or the left
        stick tip's position mapped through IK of the left arm's reach joints.
    move_fraction : float
        Duration of a discrete move to or from the cymbal as a fraction of the arm period at its
        start (it begins at an impact and must arrive before the arm's next one).
    demo_period : float
        Period of the synthetic demonstration (s).
    require_contact : bool
        An impact trigger needs a real contact: the stick tip's measured vertical velocity turns
        upward while its stick touches the drum or the cymbal, or did within
        :data:`TRIGGER_CONTACT_WINDOW`. Without it (``False``) the velocity alone triggers, and a
        swing through the air counts as a beat.
    model : mujoco.MjModel, optional
        The drummer scene (default :func:`dmpkit.robot.humanoid_drummer_model`); e.g. one with
        the instruments made non-collidable, or other contact parameters.
    contact_merge_gap : float
        Touches of the same pair this close (s) are recorded as one contact event (0: every
        touch its own event, as :func:`dmpkit.experiments.drumming_analysis.stroke_contacts`
        needs to see a stroke's first touch and its rebound).
    """
    choice(planning, "planning", PLANNING)
    if not isinstance(require_contact, bool):
        raise TypeError(f"require_contact must be True or False, got {require_contact!r}")
    if model is not None and not isinstance(model, mujoco.MjModel):
        raise TypeError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
    duration = positive_float(duration, "duration")
    move_fraction = positive_float(move_fraction, "move_fraction")
    if move_fraction >= 1.0:
        raise ValueError(f"move_fraction must be < 1 (one arm period), got {move_fraction}")
    tracker = BeatTracker(pattern)
    model = humanoid_drummer_model() if model is None else model
    # A stick touching the same instrument again within 50 ms is its stroke's chatter (the same
    # stick's next stroke comes at least 0.8 s later).
    loop = ExecutionLoop(
        model, sites=["left_stick_tip", "right_stick_tip"], contact_merge_gap=contact_merge_gap
    )
    names = loop.joint_names
    demo = synthetic_demonstration(names, period=demo_period)
    dmp = RhythmicDMP(n_basis=N_BASIS).fit(demo, period=demo_period)
    drum_q = posture_vector(names, DRUM_POSTURE)
    cymbal_q = posture_vector(names, CYMBAL_POSTURE)
    arm_period = 120.0 / float(tempo.tempo(0.0))
    # The plan's left tip reaches the head at the contact phase; it is put on the beats (beat 0
    # sounds after tempo.lead beats, and the phase advances pi per beat).
    # It starts between the right stick's leaving the head and the left's reaching it: both
    # planned tips are above their instruments (the plan is below the head for phases within
    # |contact| of the stroke's bottom).
    contact = planned_contact_phase(dmp, model, names)
    tempo = replace(tempo, lead=0.5 * (np.pi - 2.0 * abs(contact)) / np.pi)
    start = {"period": arm_period, "phase_offsets": phase_offsets(names)}
    start["phase"] = contact - np.pi * tempo.lead
    ik_calls = None
    if planning == "joint":
        discrete = point_to_point_dmp(len(names))
        superposition = Superposition(dmp, discrete)
        rests = {"drum": drum_q, "cymbal": cymbal_q}
        first = rests[tracker.left_at]
    else:
        index = loop.joint_index(LEFT_REACH)
        ik = _CachedIK(InverseKinematics(model, "left_stick_tip", joints=LEFT_REACH), drum_q, index)
        discrete = point_to_point_dmp(3)
        superposition = Superposition(dmp, discrete, ik=ik)
        rests = {name: _tip_at(model, q) for name, q in (("drum", drum_q), ("cymbal", cymbal_q))}
        first = rests[tracker.left_at]
        ik_calls = ik
    _warm_up(discrete, first, loop.controller.period)
    runner = superposition.start(rest=first, **start)
    loop.start_from(runner)
    loop.bind(runner, names)
    elbow = names.index("left_elbow")
    moves: list[tuple[float, float, str]] = []
    rest_trace: list[float] = []

    def follow_metronome(lp: ExecutionLoop) -> None:
        # The coming step covers [t - P, t]: its period is the metronome's at the midpoint.
        mid = lp.t - 0.5 * lp.controller.period
        runner.rhythmic.set_period(120.0 / float(tempo.tempo(max(mid, 0.0))))
        rest_trace.append(float(runner.rest_joint[elbow]))
        _finish_move(runner)

    def on_left(lp: ExecutionLoop) -> None:
        beat = tracker.impact("left", lp.t)
        target = tracker.left_move(beat)
        if target is not None:
            move = move_fraction * runner.rhythmic.period
            runner.shift_rest(rests[target], duration=move)
            moves.append((lp.t, move, target))

    def on_right(lp: ExecutionLoop) -> None:
        tracker.impact("right", lp.t)

    # An impact is the measured bottom of a stroke: the tip's vertical velocity turns from
    # downward to upward. A refractory time of a quarter arm period ignores the stick's small
    # rebounds on the head.
    # With require_contact, the crossing counts only while the stick touches an instrument (or
    # did within TRIGGER_CONTACT_WINDOW): the contact the loop records, not the plan.
    refractory = 0.25 * 120.0 / max(tempo.bpm, tempo.bpm_after)
    left = loop.on(
        _impact_condition(loop, "left_stick", require_contact), on_left,
        site="left_stick_tip", refractory=refractory,
    )
    right = loop.on(
        _impact_condition(loop, "right_stick", require_contact), on_right,
        site="right_stick_tip", refractory=refractory,
    )
    loop.callbacks.append(follow_metronome)
    log = loop.run(duration)
    return Performance(
        planning=planning,
        model=model,
        log=log,
        tempo=tempo,
        tracker=tracker,
        moves=moves,
        left_triggers=list(left.times),
        right_triggers=list(right.times),
        rest_left_elbow=np.array(rest_trace),
        demo=demo,
        dmp=dmp,
        contact_phase=contact,
        ik_calls=0 if ik_calls is None else ik_calls.calls,
        saturated_ticks=int(loop.controller.n_saturated),
    )


def _impact_condition(loop: ExecutionLoop, stick: str, require_contact: bool):
    """Return the impact trigger's ``condition(before, after)``: a zero crossing (and contact).

    The tip's vertical velocity turns from downward to upward; with ``require_contact`` also the
    stick geom ``stick`` touches the drum or the cymbal in this tick or did within
    :data:`TRIGGER_CONTACT_WINDOW` (the loop's contact events, which it records from the
    physics).
    """
    crossing = VelocityZeroCrossing(2, "rising")
    if not require_contact:
        return crossing

    def struck(before, after) -> bool:
        return crossing(before, after) and touched(loop, stick, after.t)

    return struck


def touched(loop: ExecutionLoop, stick: str, t: float) -> bool:
    """Whether the geom ``stick`` touches an instrument at ``t`` or did within the window.

    The loop's contact events are in the order of onset, so only the last few can still last or
    have ended within :data:`TRIGGER_CONTACT_WINDOW` (one per stick and instrument).
    """
    for c in reversed(loop.contacts[-8:]):
        if not c.involves(stick) or c.other(stick) not in INSTRUMENTS or c.t > t + 1e-9:
            continue
        if c.t_end is None or t - c.t_end <= TRIGGER_CONTACT_WINDOW + 1e-9:
            return True
    return False


def _warm_up(discrete, rest, dt: float) -> None:
    """Compile the discrete move's step kernels before the run, on a runner of its own.

    The first move's first step would otherwise compile them inside a servo tick (a one-off
    30-40 ms); a controller compiles before it starts.
    """
    rest = np.asarray(rest, float)
    discrete.start(start=rest, start_velocity=np.zeros_like(rest), goal=rest + 0.01,
                   duration=0.3).step(dt)


def _finish_move(runner, tolerance: float = 1e-4, speed: float = 1e-3) -> None:
    """End a rest-position movement that has arrived.

    Once the discrete runner is within ``tolerance`` of its goal (rad or m) and slower than
    ``speed`` (per s), which happens at its nominal duration, the rest position is set to the goal
    and the runner dropped. The rest position is then constant again, and its IK is asked once, not
    at every tick while the discrete DMP creeps about its goal by fractions of a millimetre.
    """
    disc = runner.discrete
    if disc is None:
        return
    goal = disc.goal_target
    if (
        np.max(np.abs(runner.rest - goal)) < tolerance
        and np.max(np.abs(runner.rest_velocity)) < speed
    ):
        runner.discrete = None
        runner.rest = goal.copy()
        runner.rest_velocity = np.zeros_like(goal)
        runner.rest_acceleration = np.zeros_like(goal)


def _tip_at(model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    """Left stick tip position at the joint vector ``q`` (controller order = model order)."""
    data = mujoco.MjData(model)
    data.qpos[: q.size] = q
    mujoco.mj_kinematics(model, data)
    return data.site("left_stick_tip").xpos.copy()
