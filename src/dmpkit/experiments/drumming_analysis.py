"""Measurements of a drumming performance.

The sticks' contacts classified, the beats they played, timing, phase, landing points, tick times
and the tempo change.

References
----------
Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans and
humanoid robotics. In *Adaptive Motion of Animals and Machines*, Springer, 261-280.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmpkit.experiments.drumming_beats import assign_hits, beat_arm, relative_phase
from dmpkit.experiments.drumming_sim import (
    SWAY,
    TWO_PI,
    Performance,
    phase_offsets,
)
from dmpkit.experiments.realtime import tick_summary
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
from dmpkit.robot import STICK_RADIUS, humanoid_parts, playing_surfaces
from dmpkit.robot.builders import ARM_JOINT_NAMES
from dmpkit.robot.control import CONTROL_RATE

LEFT_ARM = frozenset(humanoid_parts()["left_arm"])


@dataclass(frozen=True)
class Hit:
    """A stick's contact with something, as the analysis sees it."""

    t: float
    stick: str
    target: str
    position: np.ndarray
    radial: float
    on_surface: bool
    tip: bool
    peak_force: float
    impulse: float
    duration: float
    touches: int = 1


def stick_hits(performance: Performance) -> list[Hit]:
    """Every contact of a stick, classified.

    ``on_surface``: the contact is on the face of the drum head or the cymbal (normal within 25
    degrees of vertical, point within a stick radius of the face's height, and inside the rim);
    ``tip``: the stick touched with its tip (the contact point within 1.5 stick radii of the tip
    site at the nearest tick), not its shaft.
    """
    log = performance.log
    surfaces = playing_surfaces(performance.model)
    hits = []
    for c in log.contacts:
        sticks = [g for g in (c.geom1, c.geom2) if g.endswith("_stick")]
        if not sticks:
            continue
        stick = sticks[0].removesuffix("_stick")
        target = c.other(sticks[0])
        point = c.peak_position if c.peak_position is not None else c.position
        k = min(int(np.searchsorted(log.t, c.t)), len(log.t) - 1)
        tip_site = log.sites[f"{stick}_stick_tip"][k]
        tip = bool(np.linalg.norm(point - tip_site) <= 1.5 * STICK_RADIUS + 2e-3)
        surface = surfaces.get(target)
        if surface is None:
            radial, on_surface = float("nan"), False
        else:
            radial = surface.radial_distance(point)
            vertical = c.normal is not None and abs(float(c.normal[2])) >= np.cos(np.radians(25))
            level = abs(surface.height(point)) <= STICK_RADIUS
            on_surface = bool(vertical and level and radial <= surface.radius - STICK_RADIUS)
        hits.append(
            Hit(
                c.t,
                stick,
                target,
                np.asarray(point, float),
                radial,
                on_surface,
                tip,
                c.peak_force,
                c.impulse,
                c.duration,
                c.touches,
            )
        )
    return hits


@dataclass
class BeatRecord:
    """One metronome beat of a performance and the hit that played it (if exactly one)."""

    index: int
    time: float
    arm: str
    expected: str
    hits: list[Hit]

    @property
    def hit(self) -> Hit | None:
        """The beat's hit, when exactly one hit was assigned to it."""
        return self.hits[0] if len(self.hits) == 1 else None

    @property
    def correct(self) -> bool:
        """Exactly one hit, by the beat's arm, on the pattern's instrument, on its face."""
        h = self.hit
        return bool(
            h is not None and h.stick == self.arm and h.target == self.expected and h.on_surface
        )


def beat_records(performance: Performance, n_beats: int) -> tuple[list[BeatRecord], list[Hit]]:
    """Return the first ``n_beats`` metronome beats with the hits assigned to them.

    A hit is assigned within a quarter of the shortest beat interval; the hits assigned to no beat
    are returned too.
    """
    hits = stick_hits(performance)
    tempo = performance.tempo
    times = tempo.beat_times(n_beats)
    tolerance = 0.25 * 60.0 / max(tempo.bpm, tempo.bpm_after)
    window = times[-1] + 0.5 * 60.0 / max(tempo.bpm, tempo.bpm_after) if n_beats else 0.0
    hits = [h for h in hits if h.t <= window]
    per_beat, stray = assign_hits([h.t for h in hits], times, tolerance)
    records = [
        BeatRecord(
            k,
            float(times[k]),
            beat_arm(k),
            performance.tracker.instrument(k),
            [hits[i] for i in per_beat[k]],
        )
        for k in range(n_beats)
    ]
    return records, [hits[i] for i in stray]


def stroke_contacts(performance: Performance, gap: float = 0.05) -> dict[str, dict]:
    r"""Return what the strokes' contacts with the instruments look like: duration and rebound.

    The touches of one stick with one instrument less than ``gap`` seconds apart are one stroke
    (the performance must keep its touches apart: ``perform(..., contact_merge_gap=0)``). For
    each stroke: the first touch's duration, the touches, the dwell (first onset to last end),
    and the rebound ratio of the first touch,

    .. math::

        e = \frac{\dot z_\text{tip}(t_\text{sep})}{-\dot z_\text{tip}(t_\text{on})}

    with the tip's measured vertical velocity at the last tick before the onset and the first
    tick after the first touch ends (a stick bouncing off a head: ``e`` about its coefficient
    of restitution; a stick pressed into the head: about 0).

    Returns
    -------
    dict
        ``first_touch_ms``, ``touches``, ``dwell_ms``, ``impact_speed_m_s``, ``rebound_ratio``:
        each ``{"n", "mean", "sd", "min", "max"}`` over the strokes.
    """
    log = performance.log
    events = sorted(
        (
            c
            for c in log.contacts
            if c.t_end is not None
            and any(c.involves(f"{s}_stick") for s in ("left", "right"))
            and any(c.involves(i) for i in ("drum", "cymbal"))
        ),
        key=lambda c: c.t,
    )
    strokes: list[list] = []
    for c in events:
        same = [s for s in strokes if (s[0].geom1, s[0].geom2) == (c.geom1, c.geom2)]
        if same and c.t - same[-1][-1].t_end < gap:
            same[-1].append(c)
        else:
            strokes.append([c])
    first, touches, dwell, speed, ratio = [], [], [], [], []
    for s in strokes:
        c = s[0]
        stick = c.geom1 if c.geom1.endswith("_stick") else c.geom2
        vz = log.site_velocities[f"{stick}_tip"][:, 2]
        k_on = int(np.searchsorted(log.t, c.t)) - 1
        k_sep = int(np.searchsorted(log.t, c.t_end))
        first.append(1e3 * c.duration)
        touches.append(sum(e.touches for e in s))
        dwell.append(1e3 * (s[-1].t_end - c.t))
        if 0 <= k_on and k_sep < vz.size and vz[k_on] < 0:
            speed.append(-vz[k_on])
            ratio.append(vz[k_sep] / -vz[k_on])
    return {
        "first_touch_ms": _stats(first),
        "touches": _stats(touches),
        "dwell_ms": _stats(dwell),
        "impact_speed_m_s": _stats(speed),
        "rebound_ratio": _stats(ratio),
    }


def _stats(values) -> dict[str, float]:
    v = np.asarray(values, float)
    if v.size == 0:
        return {
            "n": 0,
            "mean": float("nan"),
            "sd": float("nan"),
            "min": float("nan"),
            "max": float("nan"),
        }
    return {
        "n": int(v.size),
        "mean": float(v.mean()),
        "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0,
        "min": float(v.min()),
        "max": float(v.max()),
    }


def measure(performance: Performance, n_beats: int) -> dict:
    """Return every figure of a performance over its first ``n_beats`` beats.

    See the experiment's report for what each means.
    """
    log = performance.log
    tempo = performance.tempo
    records, stray = beat_records(performance, n_beats)
    played = [r for r in records if r.hit is not None]
    lost = [r.index for r in records if not r.hits]
    doubled = [r.index for r in records if len(r.hits) > 1]
    asyn = np.array([1e3 * (r.hit.t - r.time) for r in played])
    instrument = np.array([r.hit.target for r in played])
    ramp = (tempo.change_at, tempo.change_at + tempo.ramp)
    times = np.array([r.time for r in played])
    segment = np.where(times < ramp[0], "before", np.where(times <= ramp[1], "during", "after"))
    left = [r.hit.t for r in played if r.hit.stick == "left"]
    right = [r.hit.t for r in played if r.hit.stick == "right"]
    rel = relative_phase(left, right, tempo.beats)
    all_hits = stick_hits(performance)
    off_surface = [h for h in all_hits if not (h.on_surface and h.tip)]
    surfaces = playing_surfaces(performance.model)
    margins = {
        name: [surfaces[name].radius - h.radial for h in all_hits if h.target == name]
        for name in ("drum", "cymbal")
    }
    # Every trigger of the left arm's moves should come from a real impact: a contact of the
    # left stick that began at most 60 ms before it.
    onsets = np.array([h.t for h in all_hits if h.stick == "left"])
    lags = []
    for t in performance.left_triggers:
        before = onsets[onsets <= t + 1e-9]
        lags.append(1e3 * (t - before.max()) if before.size else float("inf"))
    lags = np.array(lags)
    # Each move must arrive before the left arm's next beat.
    beat_times = np.array([r.time for r in records])
    arrival = []
    for t0, dur, _ in performance.moves:
        nxt = beat_times[(beat_times > t0) & (np.arange(len(records)) % 2 == 0)]
        if nxt.size:
            arrival.append(1e3 * (nxt[0] - (t0 + dur)))
    qdd = log.qdd_des
    jump = np.abs(np.diff(qdd, axis=0)).max(axis=1)
    tt = log.t[1:]
    in_ramp = (tt >= ramp[0]) & (tt <= ramp[1])
    steady = (tt > 1.0) & ~in_ramp
    names = list(log.joint_names)
    segment_ranges = {}
    drum_only = _steady_window(performance)
    for joint in ARM_JOINT_NAMES:
        j = names.index(f"right_{joint}")
        segment_ranges[joint] = float(np.ptp(log.q[drum_only, j])) if drum_only.any() else 0.0
    body = {n: float(np.ptp(log.q[:, names.index(n)])) for n in SWAY}
    return {
        "beats": n_beats,
        "bars": n_beats // 8,
        "beats_played_once": len(played),
        "beats_lost": lost,
        "beats_doubled": doubled,
        "stray_contacts": len(stray),
        "correct_beats": int(sum(r.correct for r in records)),
        "correct_beats_pct": 100.0 * sum(r.correct for r in records) / max(n_beats, 1),
        "right_instrument_pct": 100.0
        * sum(r.hit is not None and r.hit.target == r.expected for r in records)
        / max(n_beats, 1),
        "right_arm_pct": 100.0
        * sum(r.hit is not None and r.hit.stick == r.arm for r in records)
        / max(n_beats, 1),
        "asynchrony_ms": _stats(asyn),
        "asynchrony_ms_by_instrument": {
            name: _stats(asyn[instrument == name]) for name in ("drum", "cymbal")
        },
        "asynchrony_ms_by_segment": {
            name: _stats(asyn[segment == name]) for name in ("before", "during", "after")
        },
        "relative_phase_deg": _stats(rel),
        "hits": len(all_hits),
        "hits_on_surface_with_tip": len(all_hits) - len(off_surface),
        "off_surface_contacts": [
            {"t": h.t, "stick": h.stick, "target": h.target, "radial": h.radial, "tip": h.tip}
            for h in off_surface
        ],
        "rim_margin_m": {name: _stats(v) for name, v in margins.items()},
        "contact_duration_ms": _stats([1e3 * h.duration for h in all_hits if h.duration > 0]),
        "peak_force_n": _stats([h.peak_force for h in all_hits]),
        "touches_per_contact": _stats([h.touches for h in all_hits]),
        "left_triggers": len(performance.left_triggers),
        "trigger_lag_after_contact_ms": _stats(lags[np.isfinite(lags)]),
        "triggers_without_contact": int(np.sum(~(lags <= 60.0))),
        "tracker_missed_beats": list(performance.tracker.missed),
        "moves": len(performance.moves),
        "move_arrival_margin_ms": _stats(arrival),
        "ticks": tick_summary(log.tick_cpu_time, log.tick_time, 1.0 / CONTROL_RATE),
        "real_time_factor": log.real_time_factor,
        "cpu_real_time_factor": log.cpu_real_time_factor,
        "sim_time_s": log.sim_time,
        "ik_calls": performance.ik_calls,
        "acc_change_per_tick": {
            "ramp_max": float(jump[in_ramp].max()) if in_ramp.any() else float("nan"),
            "steady_max": float(jump[steady].max()) if steady.any() else float("nan"),
        },
        "right_arm_joint_range_rad": segment_ranges,
        "body_joint_range_rad": body,
        "tracking_error_rms_rad": float(np.sqrt(np.mean(log.tracking_error**2))),
        "saturated_ticks": performance.saturated_ticks,
        "contact_phase_rad": performance.contact_phase,
        "left_tip_lag_before_hits": tip_lag_before_hits(performance),
    }


def tip_lag_before_hits(performance: Performance, lead: float = 0.02) -> dict[str, dict]:
    """How far the left stick tip is from its plan just before its hits, per instrument.

    ``lead`` seconds before each left-stick contact, the measured tip position minus the tip's
    position at the desired joint angles (forward kinematics), in mm (x, y, z), averaged over
    the hits on each instrument; and the left-arm joint with the largest tracking error there
    (mrad).
    """
    log = performance.log
    model = performance.model
    data = mujoco.MjData(model)
    adr = np.array([model.joint(n).qposadr[0] for n in log.joint_names])
    site = model.site("left_stick_tip").id
    rows: dict[str, list] = {"drum": [], "cymbal": []}
    joints: dict[str, list] = {"drum": [], "cymbal": []}
    for h in stick_hits(performance):
        if h.stick != "left" or h.target not in rows:
            continue
        k = int(np.searchsorted(log.t, h.t - lead))
        data.qpos[adr] = log.q_des[k]
        mujoco.mj_kinematics(model, data)
        rows[h.target].append(1e3 * (log.sites["left_stick_tip"][k] - data.site_xpos[site]))
        joints[h.target].append(1e3 * (log.q[k] - log.q_des[k]))
    out = {}
    left_arm = np.array([n.startswith("left_") and n in LEFT_ARM for n in log.joint_names])
    for name, values in rows.items():
        if not values:
            continue
        err = np.where(left_arm, np.mean(joints[name], axis=0), 0.0)
        worst = int(np.argmax(np.abs(err)))
        out[name] = {
            "tip_error_mm": np.mean(values, axis=0).tolist(),
            "worst_joint": log.joint_names[worst],
            "worst_joint_error_mrad": float(err[worst]),
        }
    return out


def _steady_window(performance: Performance) -> np.ndarray:
    """Ticks before the tempo change and after the first second (the right arm only drums)."""
    t = performance.log.t
    return (t > 1.0) & (t < min(performance.tempo.change_at, t[-1]))


def tempo_step_jump(
    dmp: RhythmicDMP, joint_names, bpm: float, bpm_after: float, rate: float = 420.0
) -> dict[str, float]:
    """Return what an abrupt tempo change would do to the desired accelerations, for comparison.

    The learned oscillation runs one cycle at ``bpm`` (two beats a cycle), then its period is
    set to that of ``bpm_after`` in one tick, half-way between two impacts. Returns the largest
    tick-to-tick change of the desired acceleration over all joints in that tick
    (``step_jump``) and over the steady cycle before it (``steady_max``), in rad/s^2.
    """
    names = list(joint_names)
    runner = dmp.start(
        period=120.0 / bpm, baseline=np.zeros(len(names)), phase_offsets=phase_offsets(names)
    )
    dt = 1.0 / rate
    last = runner.ydd.copy()
    steady = 0.0
    while runner.total_phase < TWO_PI + 0.5 * np.pi:
        _, _, acc = runner.step(dt)
        steady = max(steady, float(np.abs(acc - last).max()))
        last = acc
    runner.set_period(120.0 / bpm_after)
    _, _, acc = runner.step(dt)
    return {"step_jump": float(np.abs(acc - last).max()), "steady_max": steady}
