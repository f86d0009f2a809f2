"""The drumming humanoid of Schaal (2006) [1]_ (figure 2) as a task of ``dmpkit reproduce``.

The 30-DOF humanoid drums with both arms in anti-phase, mainly with elbows and wrists, while the
rest of its body moves gently on the same oscillator; every joint is a rest position (discrete
DMP) plus an oscillation (rhythmic DMP) [1]_. The left arm plays the cymbal on beats 3, 5 and 7
of an 8-beat pattern; its discrete movements to the cymbal and back are triggered by the measured
velocity zero crossing of the left stick at impact. Half-way through, the tempo changes (120 to
150 beats a minute by default). The simulation (:mod:`dmpkit.experiments.drumming_sim`) runs
twice: with the rest positions planned in joint space and in Cartesian space (the left stick tip,
through inverse kinematics); beat bookkeeping is in :mod:`dmpkit.experiments.drumming_beats`.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
"""

from __future__ import annotations

import types
from pathlib import Path

import numpy as np

from dmpkit._validation import positive_int
from dmpkit.experiments.base import Artifact, Claim, ExperimentReport, ProgressCallback, stage
from dmpkit.experiments.drumming_analysis import (
    measure,
    stick_hits,
    stroke_contacts,
    tempo_step_jump,
)
from dmpkit.experiments.drumming_beats import (
    PAPER_PATTERN,
    TempoProfile,
    check_tempo,
    validate_pattern,
)
from dmpkit.experiments.drumming_figures import (
    plot_elbows,
    plot_landing,
    plot_tempo_change,
    plot_timing,
)
from dmpkit.experiments.drumming_sim import (
    STROKE,
    TRIGGER_CONTACT_WINDOW,
    Performance,
    perform,
    planned_contact_phase,
)
from dmpkit.experiments.realtime import real_time_claim
from dmpkit.experiments.settings import Setting
from dmpkit.robot.realtime import describe_ticks


class DrummingExperiment:
    """Drumming on a drum and a cymbal with superposed discrete and rhythmic DMPs.

    Parameters
    ----------
    quick : bool
        3 bars (1 with Cartesian rest positions) and a short low-resolution video, instead of
        12 bars each.
    pattern : sequence of str
        The 8-beat pattern of instruments (``"drum"`` or ``"cymbal"``); the right arm plays the
        even beats and only the drum. Default: the cymbal on beats 3, 5, 7.
    tempo, tempo_after : float
        Tempo (beats a minute, > 0) before and after the change, which begins with the bar after
        the first third of the bars and lasts one bar.
    bars : int, optional
        Bars of 8 beats to play (at least 3).
    cartesian_bars : int, optional
        Bars played with the Cartesian rest position (0 to skip that variant).
    video : bool
        Render an MP4 (or GIF) and two frames.
    """

    name = "drumming"
    title = "Drumming humanoid: discrete and rhythmic primitives superposed"

    settings = (
        Setting("tempo_bpm", "float", 120.0, "tempo before the change (beats a minute)",
                low=0.0, open_low=True, param="tempo"),
        Setting("tempo_after_bpm", "float", 150.0, "tempo after the change (beats a minute)",
                low=0.0, open_low=True, param="tempo_after"),
        Setting("bars", "int", None, "bars of 8 beats played in joint space", low=3,
                default_text="12 (quick: 3)"),
        Setting("cartesian_bars", "int", None, "bars played with the Cartesian rest position "
                "(0: skip)", low=0, default_text="bars (quick: 2)"),
        Setting("video", "bool", True, "render the video and two frames"),
    )
    """What ``dmpkit reproduce drumming --set NAME=VALUE`` may change."""
    seeds_setting = None

    def __init__(
        self,
        *,
        quick: bool = False,
        pattern=PAPER_PATTERN,
        tempo: float = 120.0,
        tempo_after: float = 150.0,
        bars: int | None = None,
        cartesian_bars: int | None = None,
        video: bool = True,
    ) -> None:
        self.quick = bool(quick)
        self.pattern = validate_pattern(pattern)
        self.tempo = check_tempo(tempo, "tempo")
        self.tempo_after = check_tempo(tempo_after, "tempo_after")
        self.bars = positive_int((3 if quick else 12) if bars is None else bars, "bars", minimum=3)
        default_cart = 2 if quick else self.bars
        self.cartesian_bars = (
            default_cart
            if cartesian_bars is None
            else positive_int(cartesian_bars, "cartesian_bars", minimum=0)
        )
        self.video = bool(video)

    def tempo_profile(self, bars: int) -> TempoProfile:
        """Return the metronome for ``bars`` bars.

        The change starts after a third of them (at least one) and lasts one bar at the mean tempo.
        """
        change_bar = max(1, bars // 3)
        return TempoProfile(
            self.tempo,
            self.tempo_after,
            change_at=60.0 * 8 * change_bar / self.tempo,
            ramp=60.0 * 8 / (0.5 * (self.tempo + self.tempo_after)),
        )

    def contacts_study(self, bars: int = 2) -> tuple[dict, dict]:
        """Measure the strokes' contacts, and play the same bars with the instruments removed.

        ``bars`` bars at the steady tempo :attr:`tempo`, every touch recorded apart
        (:func:`~dmpkit.experiments.drumming_analysis.stroke_contacts`); then the same bars with
        the drum and the cymbal non-collidable, where the sticks swing through the air: the
        triggers and moves that still fire.
        """
        from dmpkit.robot import humanoid_drummer_model

        steady = TempoProfile(self.tempo, self.tempo, change_at=1e9, ramp=1.0)
        duration = 8 * bars * 60.0 / self.tempo + 0.5 * 60.0 / self.tempo
        played = perform(self.pattern, steady, duration, contact_merge_gap=0.0)
        strokes = stroke_contacts(played)
        strokes["bars"] = bars
        strokes["contact_parameters"] = "MuJoCo defaults (solref 0.02 1, solimp 0.9 0.95 0.001)"
        model = humanoid_drummer_model()
        for name in ("drum", "cymbal"):
            model.geom_contype[model.geom(name).id] = 0
            model.geom_conaffinity[model.geom(name).id] = 0
        air = perform(self.pattern, steady, duration, model=model)
        air_swing = {
            "bars": bars,
            "contacts": len(air.log.contacts),
            "triggers": len(air.left_triggers) + len(air.right_triggers),
            "moves": len(air.moves),
        }
        return strokes, air_swing

    def perform(self, planning: str = "joint", bars: int | None = None) -> Performance:
        """Simulate ``bars`` bars (default :attr:`bars`).

        The rest position is planned in ``"joint"`` or ``"cartesian"`` space.
        """
        bars = self.bars if bars is None else positive_int(bars, "bars")
        tempo = self.tempo_profile(bars)
        # The performance's lead-in is at most half a beat: this covers every beat of the bars.
        duration = float(
            TempoProfile(tempo.bpm, tempo.bpm_after, tempo.change_at, tempo.ramp, 0.5).beat_times(
                8 * bars + 1
            )[-1]
        )
        return perform(self.pattern, tempo, duration, planning=planning)

    def run(
        self, out_dir: str | Path, *, progress: ProgressCallback | None = None
    ) -> ExperimentReport:
        """Perform both variants, measure them, write four figures, two frames and a video."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        stage(progress, f"drumming {self.bars} bars, joint-space rest positions")
        performances = {"joint": self.perform("joint")}
        numbers = {"joint": measure(performances["joint"], 8 * self.bars)}
        if self.cartesian_bars > 0:
            stage(progress, f"drumming {self.cartesian_bars} bars, Cartesian rest positions")
            performances["cartesian"] = self.perform("cartesian", self.cartesian_bars)
            numbers["cartesian"] = measure(performances["cartesian"], 8 * self.cartesian_bars)
        joint = performances["joint"]
        numbers["tempo_step"] = tempo_step_jump(
            joint.dmp, joint.log.joint_names, self.tempo, self.tempo_after
        )
        contact_cymbal = planned_contact_phase(
            joint.dmp, joint.model, joint.log.joint_names, "cymbal"
        )
        stage(progress, "stick contacts, and swings through the air")
        numbers["strokes"], numbers["air_swing"] = self.contacts_study()
        numbers["planned_cymbal_lead_ms"] = (
            1e3 * (joint.contact_phase - contact_cymbal) / (2 * np.pi) * 120.0 / self.tempo
        )
        numbers["pattern"] = list(self.pattern)
        numbers["tempo_bpm"] = [self.tempo, self.tempo_after]
        numbers["stroke_amplitude_rad"] = STROKE
        stage(progress, "drumming figures")
        figures = [
            Artifact(
                plot_elbows(joint, out / "drumming_elbows.png", bars=2.0),
                "Fig. 2b reproduced: measured left and right elbow angles over the first two "
                "bars. Vertical lines are the metronome's beats (red drum, gold cymbal), markers "
                "the hits, the dashed line the left arm's rest position moved by the discrete "
                "DMP, shaded spans the discrete moves triggered at the left stick's measured "
                "velocity zero crossing.",
            ),
            Artifact(
                plot_timing(
                    performances,
                    8 * min(self.bars, self.cartesian_bars or self.bars),
                    out / "drumming_timing.png",
                ),
                "Hit time minus the metronome's beat for every beat (filled: joint-space rest "
                "positions, open: Cartesian) and the right arm's hits within the left arm's "
                "cycles (180° is anti-phase), across the tempo change (grey).",
            ),
            Artifact(
                plot_landing(performances, out / "drumming_landing.png"),
                "Top view of every stick contact on the drum head and the cymbal.",
            ),
            Artifact(
                plot_tempo_change(joint, out / "drumming_tempo_change.png"),
                "Desired accelerations across the tempo change, and their largest change from "
                "one 420 Hz tick to the next over all 30 joints.",
            ),
        ]
        videos = []
        if self.video:
            stage(progress, "drumming frames and video")
            figures.append(
                Artifact(
                    _frames(joint, out / "drumming_frames.png"),
                    "The humanoid at a drum hit (left) and a cymbal hit (right) of the left stick.",
                )
            )
            videos.append(
                Artifact(
                    _video(joint, out / "drumming.mp4", quick=self.quick),
                    "The first bars of the performance (joint-space rest positions), real time.",
                )
            )
        return ExperimentReport(
            name=self.name,
            title=self.title,
            paper_section="section 2.2, Fig. 2",
            summary_html=_summary(self, numbers),
            claims=_claims(self, numbers),
            figures=figures,
            videos=videos,
            numbers=numbers,
            synthetic_data=(
                "The drumming demonstration is synthetic: two cycles (1 s each) of a stroke made "
                "of four harmonics of a rectified sine (sharp bottom at the impact, flat top), "
                f"with amplitudes elbow {STROKE['elbow']} rad, wrist {STROKE['wrist_flex']} rad, "
                f"shoulder {STROKE['shoulder_flex']} rad, the same for both arms, plus gentle "
                "cosine sways of waist, neck and legs. No recorded human or robot data is used."
            ),
        )


def _hit_frame_rows(performance: Performance) -> list[int]:
    """Log rows of the first left-stick hit on the drum and the first on the cymbal."""
    log = performance.log
    rows = []
    for target in ("drum", "cymbal"):
        hits = [h for h in stick_hits(performance) if h.stick == "left" and h.target == target]
        if hits:
            rows.append(min(int(np.searchsorted(log.t, hits[0].t)), len(log.t) - 1))
    return rows


def _camera(performance: Performance, qpos):
    from dmpkit.robot import framing_camera

    return framing_camera(
        performance.model,
        qpos,
        {"azimuth": 205.0, "elevation": -22.0},
        bodies=["torso", "drum", "cymbal"],
        margin=0.9,
    )


def _frames(performance: Performance, path: Path) -> Path:
    from dmpkit.robot import render_qpos, save_png

    rows = _hit_frame_rows(performance)
    qpos = performance.log.qpos[rows]
    images = render_qpos(
        performance.model, qpos, camera=_camera(performance, qpos), width=480, height=360
    )
    return save_png(np.hstack(images), path)


def _video(performance: Performance, path: Path, *, quick: bool) -> Path:
    from dmpkit.robot import log_frames, save_video

    log = performance.log
    seconds = 2.0 if quick else 8.0
    keep = log.t <= seconds
    clip = types.SimpleNamespace(t=log.t[keep], qpos=log.qpos[keep])
    fps = 15.0 if quick else 25.0
    size = (320, 240) if quick else (480, 360)
    frames = log_frames(
        performance.model,
        clip,
        fps=fps,
        camera=_camera(performance, clip.qpos[:: max(1, len(clip.t) // 50)]),
        width=size[0],
        height=size[1],
    )
    return save_video(frames, path, fps=fps)


def _fmt(stats: dict, unit: str, digits: int = 1) -> str:
    return f"{stats['mean']:.{digits}f} ± {stats['sd']:.{digits}f} {unit}"


def _claims(exp: DrummingExperiment, numbers: dict) -> list[Claim]:
    j = numbers["joint"]
    claims = [
        Claim(
            "The arms drum in 180° anti-phase",
            "180° phase difference between the arms",
            f"{_fmt(j['relative_phase_deg'], '°')} (range {j['relative_phase_deg']['min']:.1f}"
            f"-{j['relative_phase_deg']['max']:.1f}°, {j['relative_phase_deg']['n']} cycles)",
            abs(j["relative_phase_deg"]["mean"] - 180.0) <= 5.0
            and j["relative_phase_deg"]["max"] - 180.0 <= 5.0
            and 180.0 - j["relative_phase_deg"]["min"] <= 5.0,
            "From hit times: the right hit's place in the left arm's cycle between two left "
            "hits; the done-when bound is 180 ± 5° for every cycle.",
        ),
        Claim(
            "The left arm hits the cymbal on beats 3, 5 and 7 of the 8-beat pattern",
            "cymbal on beats 3, 5, 7; drum otherwise",
            f"{j['right_instrument_pct']:.1f} % of {j['beats']} beats ({j['bars']} bars) on the "
            f"pattern's instrument; {j['right_arm_pct']:.1f} % by the beat's arm; lost "
            f"{len(j['beats_lost'])}, doubled {len(j['beats_doubled'])}",
            j["right_instrument_pct"] == 100.0
            and j["right_arm_pct"] == 100.0
            and not j["beats_lost"]
            and not j["beats_doubled"],
            "Instrument from the geom each stick contact touched; beats are the union of both "
            "arms' impacts (left 1, 3, 5, 7; right 2, 4, 6, 8).",
        ),
        Claim(
            "The discrete movement to the cymbal is triggered by the velocity zero crossing of "
            "the left stick at impact",
            "trigger at the measured velocity zero crossing",
            f"{j['left_triggers']} triggers from the measured tip velocity, "
            f"{j['triggers_without_contact']} without a contact in the 60 ms before; "
            f"{_fmt(j['trigger_lag_after_contact_ms'], 'ms')} after the contact's onset; "
            f"{j['moves']} moves, arriving {j['move_arrival_margin_ms']['min']:.0f} ms or more "
            "before the arm's next beat",
            j["triggers_without_contact"] == 0
            and j["moves"] > 0
            and j["move_arrival_margin_ms"]["min"] > 0,
            "The loop measures the stick tip's velocity (mj_objectVelocity) at every 420 Hz tick; "
            "the zero crossing from downward to upward counts only while the stick touches the "
            f"drum or the cymbal (or did within {1e3 * TRIGGER_CONTACT_WINDOW:.0f} ms).",
        ),
        _air_swing_claim(numbers["air_swing"]),
        _stroke_claim(numbers["strokes"]),
        Claim(
            "A steady drumming rhythm is kept while the discrete movements run",
            "steady rhythm (no figure given); done-when: hit timing SD ≤ 5 ms",
            f"hit - beat {_fmt(j['asynchrony_ms'], 'ms')}; drum "
            f"{_fmt(j['asynchrony_ms_by_instrument']['drum'], 'ms')}, cymbal "
            f"{_fmt(j['asynchrony_ms_by_instrument']['cymbal'], 'ms')}",
            j["asynchrony_ms"]["sd"] <= 5.0,
            _cymbal_note(exp, numbers),
        ),
        Claim(
            f"The tempo changes from {exp.tempo:g} to {exp.tempo_after:g} bpm mid-performance "
            "without a jump in joint acceleration and without a beat lost or doubled",
            "(not in the paper; asked of this reproduction)",
            f"largest change of any desired acceleration in one tick: "
            f"{j['acc_change_per_tick']['ramp_max']:.2f} rad/s² during the change, "
            f"{j['acc_change_per_tick']['steady_max']:.2f} rad/s² in steady drumming "
            f"(an abrupt change would jump {numbers['tempo_step']['step_jump']:.1f} rad/s² in "
            f"one tick); hit - beat SD before / during / after: "
            f"{j['asynchrony_ms_by_segment']['before']['sd']:.1f} / "
            f"{j['asynchrony_ms_by_segment']['during']['sd']:.1f} / "
            f"{j['asynchrony_ms_by_segment']['after']['sd']:.1f} ms",
            j["acc_change_per_tick"]["ramp_max"] <= j["acc_change_per_tick"]["steady_max"]
            and not j["beats_lost"]
            and not j["beats_doubled"],
            "The oscillator's period follows the metronome at every tick along a minimum-jerk "
            "tempo ramp of one bar; the period setter keeps position and velocity continuous.",
        ),
        Claim(
            "Every hit lands on the playing surface with the stick's tip",
            "(done-when: no rim or shaft contacts)",
            f"{j['hits_on_surface_with_tip']} of {j['hits']} contacts; closest to a rim: drum "
            f"{100 * j['rim_margin_m']['drum']['min']:.1f} cm, cymbal "
            f"{100 * j['rim_margin_m']['cymbal']['min']:.1f} cm inside",
            j["hits_on_surface_with_tip"] == j["hits"],
            "A contact counts when its normal is within 25° of vertical, its point at the face's "
            "height and inside the rim, and within 1.5 stick radii of the tip.",
        ),
        real_time_claim(
            "All computations run in real time at 420 Hz",
            j["ticks"],
            work="sensor events, callbacks, 30-DOF superposed DMP step, inverse dynamics, PD",
            note=f"Simulation {j['real_time_factor']:.1f}x real time (wall), "
            f"{j['cpu_real_time_factor']:.1f}x (process CPU, physics included).",
        ),
        Claim(
            "The arms drum mainly with elbow and wrist; the whole body moves on the same "
            "oscillator",
            "primarily elbow and wrist; entire body driven by oscillators",
            "right arm joint ranges (steady drumming): "
            + ", ".join(f"{k} {v:.3f}" for k, v in j["right_arm_joint_range_rad"].items())
            + " rad; body: "
            + ", ".join(f"{k} {v:.3f}" for k, v in j["body_joint_range_rad"].items()),
            None,
            "By construction of the synthetic stroke; measured angles.",
        ),
    ]
    if "cartesian" in numbers:
        c = numbers["cartesian"]
        claims.append(
            Claim(
                "The same performance with the discrete moves planned in Cartesian space (rest "
                "position of the left stick tip through IK)",
                "(the paper's superposition allows a Cartesian rest position)",
                f"{c['bars']} bars: {c['right_instrument_pct']:.1f} % beats on the pattern's "
                f"instrument, lost {len(c['beats_lost'])}, doubled {len(c['beats_doubled'])}; "
                f"hit - beat {_fmt(c['asynchrony_ms'], 'ms')}; relative phase "
                f"{_fmt(c['relative_phase_deg'], '°')}; {c['hits_on_surface_with_tip']} of "
                f"{c['hits']} contacts on the face; {c['ik_calls']} IK solves",
                c["right_instrument_pct"] == 100.0
                and not c["beats_lost"]
                and not c["beats_doubled"]
                and c["hits_on_surface_with_tip"] == c["hits"],
                "The rest position's joint velocity and acceleration are finite differences of "
                "IK (five solves a tick while it moves).",
            )
        )
        claims.append(
            real_time_claim(
                "The Cartesian variant's computations run in real time at 420 Hz",
                c["ticks"],
                work="as the joint-space run, plus five IK solves a tick while the left arm "
                "moves",
            )
        )
    return claims


#: A stick's stroke on a drum head: its first touch at most this long (ms) ...
STROKE_TOUCH_MAX_MS = 10.0
#: ... and the tip leaving the head upward at least this fraction of its impact speed.
STROKE_REBOUND_MIN = 0.3


def _air_swing_claim(air: dict) -> Claim:
    return Claim(
        "A swing through the air triggers nothing: the impact trigger needs a real contact",
        "(the paper triggers at the impact; issue 30: tested by removing the drum)",
        f"{air['bars']} bars with the drum and cymbal non-collidable: {air['contacts']} "
        f"contacts, {air['triggers']} triggers, {air['moves']} cymbal moves",
        air["contacts"] == 0 and air["triggers"] == 0 and air["moves"] == 0,
        "The same swings fire a trigger at every stroke when the velocity alone decides "
        "(perform(..., require_contact=False)).",
    )


def _stroke_claim(st: dict) -> Claim:
    first, rebound = st["first_touch_ms"], st["rebound_ratio"]
    return Claim(
        "The sticks strike the heads as sticks do: a contact of a few milliseconds with a "
        "rebound",
        f"(not given in the paper; thresholds fixed here: first touch ≤ {STROKE_TOUCH_MAX_MS:g}"
        f" ms, rebound ≥ {STROKE_REBOUND_MIN:g} of the impact speed)",
        f"{first['n']} strokes: first touch {_fmt(first, 'ms')}, "
        f"{_fmt(st['touches'], 'touches')}, on the head {_fmt(st['dwell_ms'], 'ms')}; impact "
        f"{_fmt(st['impact_speed_m_s'], 'm/s', 2)}, rebound {_fmt(rebound, '', 2).strip()}",
        bool(first["mean"] <= STROKE_TOUCH_MAX_MS and rebound["mean"] >= STROKE_REBOUND_MIN),
        f"Contact: {st['contact_parameters']}. The plan's stroke bottom lies below the head and "
        "the computed-torque controller presses the stick into it while the plan is there; "
        "stiffer, bouncier contacts (restitution 0.7-0.8 at 200-1000 rad/s) shorten the first "
        "touch to 28-56 ms but not the time on the head (about 170 ms at 120 bpm).",
    )


def _cymbal_note(exp: DrummingExperiment, numbers: dict) -> str:
    """Why the cymbal's hits differ in time from the drum's, from the measurements."""
    lag = numbers["joint"]["left_tip_lag_before_hits"]
    planned = numbers["planned_cymbal_lead_ms"]
    text = (
        f"The plan alone reaches the cymbal {abs(planned):.1f} ms "
        f"{'earlier' if planned > 0 else 'later'} than the drum head at {exp.tempo:g} bpm (the "
        "same learned stroke about another arm posture)."
    )
    if "cymbal" in lag and "drum" in lag:
        c, d = lag["cymbal"], lag["drum"]
        text += (
            f" 20 ms before a hit the left tip is {c['tip_error_mm'][2]:+.1f} mm from its plan "
            f"in height over the cymbal ({d['tip_error_mm'][2]:+.1f} mm over the drum); the "
            f"largest joint error there is {c['worst_joint']} "
            f"({c['worst_joint_error_mrad']:+.0f} mrad): the low-gain servo lags its plan "
            "after the move to the cymbal."
        )
    return text


def _summary(exp: DrummingExperiment, numbers: dict) -> str:
    j = numbers["joint"]
    cart = numbers.get("cartesian")
    text = (
        "<p>The simulated 30-DOF humanoid (fixed pelvis, two 7-DOF arms holding 0.40 m sticks, "
        "a drum and a cymbal whose face is level with the drum head) is driven at 420 Hz by "
        "computed torque (MuJoCo inverse dynamics plus low-gain PD) with physics at 1 kHz. One "
        "superposed movement drives all 30 joints: a rhythmic DMP (40 von Mises kernels per "
        "joint) learned from a synthetic two-cycle demonstration oscillates around a rest "
        "position moved by a discrete DMP, <code>θ = θ<sub>o</sub> + θ<sub>r</sub></code>. The "
        "right arm runs half a cycle behind the left on the one shared phase; waist, neck and "
        "legs sway on the same phase. The left stick's measured tip velocity turning upward "
        "counts an impact; beats are both arms' impacts, the left arm playing beats 1, 3, 5, 7. "
        "At the left impact of beat 1 a discrete DMP moves the left arm's rest position to the "
        "cymbal posture, at beat 7 back to the drum; each move lasts 0.6 arm periods. The "
        "oscillator's period follows a metronome whose tempo changes from "
        f"{exp.tempo:g} to {exp.tempo_after:g} bpm along a one-bar minimum-jerk ramp after the "
        f"first third of the {exp.bars} bars.</p>"
        f"<p>Measured: {j['right_instrument_pct']:.0f} % of {j['beats']} beats on the right "
        f"instrument, hits {_fmt(j['asynchrony_ms'], 'ms')} from the beat, relative phase "
        f"{_fmt(j['relative_phase_deg'], '°')}, {j['hits_on_surface_with_tip']}/{j['hits']} "
        "contacts with the tip on a playing face. The sticks do not bounce off: the low-gain "
        "servo presses each stick on the head for about "
        f"{j['contact_duration_ms']['mean']:.0f} ms (a dead stroke), because the plan's stroke "
        "goes below the head.</p>"
    )
    if cart:
        text += (
            "<p>With the rest position planned in Cartesian space the music is the same "
            f"({cart['right_instrument_pct']:.0f} % right instrument, "
            f"{_fmt(cart['asynchrony_ms'], 'ms')}), but each tick of a move needs five IK "
            "solves for the finite-difference derivatives of the rest position: "
            f"{describe_ticks(cart['ticks'])}.</p>"
        )
    text += (
        f"<p>Tick times (joint-space run): {describe_ticks(j['ticks'])}. Wall-clock tick times "
        "include other processes' work; the thread's CPU times do not.</p>"
    )
    return text
