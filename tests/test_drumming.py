"""The drumming humanoid (paper section 2.2, Fig. 2): beat bookkeeping, the metronome, bad input,
and a short simulated performance measured against the pattern."""

import numpy as np
import pytest

from dmpkit.experiments.drumming_beats import (
    PAPER_PATTERN,
    BeatTracker,
    TempoProfile,
    assign_hits,
    bar_and_beat,
    beat_arm,
    relative_phase,
    validate_pattern,
)


# ---------------------------------------------------------------- bookkeeping (pure)
def test_beats_alternate_between_arms_and_the_left_arm_moves_at_beats_1_and_7():
    tracker = BeatTracker(PAPER_PATTERN)
    moves = {}
    for k in range(24):  # three bars, arms alternating, left first
        arm = "left" if k % 2 == 0 else "right"
        beat = tracker.impact(arm, 0.5 * k)
        assert beat == k and beat_arm(beat) == arm
        if arm == "left":
            target = tracker.left_move(beat)
            if target is not None:
                moves[beat] = target
    # Option B: to the cymbal at beat 1 (for 3, 5, 7), back to the drum at beat 7 (for 1).
    assert moves == {0: "cymbal", 6: "drum", 8: "cymbal", 14: "drum", 16: "cymbal", 22: "drum"}
    assert [bar_and_beat(b) for b in (0, 6, 8, 23)] == [(1, 1), (1, 7), (2, 1), (3, 8)]
    assert tracker.missed == []


def test_a_missed_impact_keeps_the_count_in_step_with_the_arms():
    tracker = BeatTracker(PAPER_PATTERN)
    assert tracker.impact("left", 0.0) == 0
    assert tracker.impact("right", 0.5) == 1
    # The left impact of beat 3 was not detected: the right one is still beat 4.
    assert tracker.impact("right", 1.5) == 3
    assert tracker.missed == [2]
    assert tracker.impact("left", 2.0) == 4


def test_other_patterns_move_the_arm_before_each_change_of_instrument():
    pattern = ("cymbal", "drum", "cymbal", "drum", "drum", "drum", "drum", "drum")
    tracker = BeatTracker(pattern)
    assert tracker.left_at == "cymbal"  # the arm starts where beat 1 is played
    targets = [tracker.left_move(b) for b in (0, 2, 4, 6, 8)]
    assert targets == [None, "drum", None, "cymbal", None]


@pytest.mark.parametrize(
    ("pattern", "message"),
    [
        (PAPER_PATTERN[:7], "8 beats"),
        ((*PAPER_PATTERN, "drum"), "8 beats"),
        (("drum",) * 7 + ("snare",), "unknown instrument 'snare'"),
        (("drum", "cymbal") + ("drum",) * 6, "right arm"),
    ],
)
def test_bad_patterns_are_refused(pattern, message):
    with pytest.raises(ValueError, match=message):
        validate_pattern(pattern)


def test_pattern_type_errors():
    with pytest.raises(TypeError, match="sequence"):
        validate_pattern("drumdrum")
    with pytest.raises(TypeError, match=r"pattern\[2\]"):
        validate_pattern(["drum", "drum", 3, "drum", "drum", "drum", "drum", "drum"])
    with pytest.raises(ValueError, match="arm"):
        BeatTracker(PAPER_PATTERN).impact("middle", 0.0)


@pytest.mark.parametrize("bad", [0.0, -120.0, float("nan"), float("inf")])
def test_tempo_must_be_positive_and_finite(bad):
    with pytest.raises(ValueError, match=r"tempo > 0|finite"):
        TempoProfile(bad, 150.0)
    with pytest.raises(ValueError, match="bpm_after"):
        TempoProfile(120.0, bad)


def test_metronome_counts_beats_through_a_smooth_tempo_change():
    tempo = TempoProfile(120.0, 150.0, change_at=4.0, ramp=3.0, lead=0.0)
    times = tempo.beat_times(40)
    np.testing.assert_allclose(tempo.beats(times), np.arange(40), atol=1e-10)
    intervals = np.diff(times)
    np.testing.assert_allclose(intervals[times[1:] <= 4.0], 0.5)
    np.testing.assert_allclose(intervals[times[:-1] >= 7.0], 0.4)
    assert np.all(np.diff(intervals) <= 1e-12)  # the beats only get closer
    # The beat count's derivative is the tempo (checked by differences).
    t = np.linspace(0.0, 10.0, 2001)
    rate = np.gradient(tempo.beats(t), t) * 60.0
    np.testing.assert_allclose(rate[1:-1], tempo.tempo(t)[1:-1], atol=0.05)


def test_hits_assigned_to_beats_find_lost_doubled_and_stray_hits():
    beats = np.array([0.0, 0.5, 1.0, 1.5])
    hits = [0.004, 0.498, 0.51, 1.49, 1.2]
    per_beat, stray = assign_hits(hits, beats, 0.1)
    assert per_beat == [[0], [1, 2], [], [3]]
    assert stray == [4]


def test_relative_phase_in_beats_is_unbiased_by_a_tempo_change():
    tempo = TempoProfile(120.0, 150.0, change_at=2.0, ramp=2.0, lead=0.0)
    times = tempo.beat_times(20)
    left, right = times[0::2], times[1::2]
    in_beats = relative_phase(left, right, tempo.beats)
    np.testing.assert_allclose(in_beats, 180.0, atol=1e-8)
    in_seconds = relative_phase(left, right)
    assert in_seconds.max() > 181.0  # a shortening cycle puts its middle late in time


# ---------------------------------------------------------------- the experiment's input
def test_experiment_parameters_are_validated():
    from dmpkit.experiments.drumming import DrummingExperiment

    with pytest.raises(ValueError, match="8 beats"):
        DrummingExperiment(pattern=PAPER_PATTERN[:4])
    with pytest.raises(ValueError, match="unknown instrument 'gong'"):
        DrummingExperiment(pattern=("gong", *PAPER_PATTERN[1:]))
    with pytest.raises(ValueError, match=r"^tempo must be a tempo > 0"):
        DrummingExperiment(tempo=0)
    with pytest.raises(ValueError, match=r"^tempo_after must be a tempo > 0"):
        DrummingExperiment(tempo_after=-150)
    with pytest.raises(ValueError, match=r"^tempo must be"):
        DrummingExperiment(tempo="fast")
    with pytest.raises(ValueError, match="bars"):
        DrummingExperiment(bars=2)


def test_synthetic_stroke_has_its_bottom_at_phase_zero_and_mean_zero():
    from dmpkit.experiments.drumming_sim import stroke_waveform

    phi = np.linspace(-np.pi, np.pi, 4001)
    w, dw, ddw = stroke_waveform(phi)
    assert w.min() == pytest.approx(-1.0) and phi[np.argmin(w)] == pytest.approx(0.0)
    assert abs(w[:-1].mean()) < 1e-12
    np.testing.assert_allclose(np.gradient(w, phi)[1:-1], dw[1:-1], atol=1e-4)
    np.testing.assert_allclose(np.gradient(dw, phi)[1:-1], ddw[1:-1], atol=1e-3)


def test_cymbal_face_is_level_with_the_drum_head_and_clear_of_its_rim():
    from dmpkit.robot import humanoid_drummer_model, playing_surfaces

    s = playing_surfaces(humanoid_drummer_model())
    assert s["cymbal"].centre[2] == pytest.approx(s["drum"].centre[2], abs=1e-3)
    gap = np.linalg.norm(s["cymbal"].centre[:2] - s["drum"].centre[:2])
    assert gap - s["cymbal"].radius - s["drum"].radius > 0.05


# ---------------------------------------------------------------- a simulated performance
@pytest.fixture(scope="module")
def performance():
    from dmpkit.experiments.drumming import DrummingExperiment

    exp = DrummingExperiment(bars=3, video=False)
    return exp.perform("joint")


@pytest.mark.slow
def test_performance_plays_the_pattern_in_anti_phase_on_the_playing_surfaces(performance):
    from dmpkit.experiments.drumming_analysis import beat_records, measure

    numbers = measure(performance, 24)
    records, stray = beat_records(performance, 24)
    assert not stray
    for r in records:  # each beat: one hit, by its arm, on the pattern's instrument
        assert r.correct, (r.index, r.hits)
    assert numbers["right_instrument_pct"] == 100.0
    assert not numbers["beats_lost"] and not numbers["beats_doubled"]
    assert abs(numbers["relative_phase_deg"]["mean"] - 180.0) < 5.0
    assert numbers["asynchrony_ms"]["sd"] < 10.0
    assert numbers["hits_on_surface_with_tip"] == numbers["hits"]
    # The tempo changed (120 -> 150 bpm) and the hits followed: the last beats are 0.4 s apart.
    hits = [r.hit.t for r in records[-6:]]
    np.testing.assert_allclose(np.diff(hits), 0.4, atol=0.01)


@pytest.mark.slow
def test_cymbal_moves_are_triggered_by_the_measured_zero_crossing_at_impact(performance):
    """Every left trigger comes from the measured tip velocity turning upward after the left
    stick hit something (not from the plan, whose bottom is 20 ms later than the contact)."""
    from dmpkit.experiments.drumming_analysis import stick_hits

    left_onsets = np.array([h.t for h in stick_hits(performance) if h.stick == "left"])
    assert len(performance.left_triggers) == left_onsets.size
    lag = np.array(performance.left_triggers) - left_onsets
    assert np.all(lag > 0) and np.all(lag < 0.05)
    # A move starts at the triggers of beats 1 and 7: the 1st, 4th, 5th, 8th... left trigger (the
    # run ends half a beat after the third bar, with the next bar's beat 1).
    starts = [t for t, _, _ in performance.moves]
    triggers = np.array(performance.left_triggers)
    np.testing.assert_allclose(starts, triggers[[0, 3, 4, 7, 8, 11, 12]])
    assert [target for _, _, target in performance.moves] == ["cymbal", "drum"] * 3 + ["cymbal"]
    # Chatter is merged: one contact per stroke (25 strokes), some of several touches.
    assert len(performance.log.contacts) == 25
    assert max(c.touches for c in performance.log.contacts) > 1


@pytest.mark.slow
def test_tempo_change_has_no_acceleration_jump(performance):
    from dmpkit.experiments.drumming_analysis import measure, tempo_step_jump

    numbers = measure(performance, 24)
    change = numbers["acc_change_per_tick"]
    assert change["ramp_max"] <= change["steady_max"] * 1.001
    abrupt = tempo_step_jump(performance.dmp, performance.log.joint_names, 120.0, 150.0)
    assert abrupt["step_jump"] > 3.0 * abrupt["steady_max"]  # what the ramp avoids


@pytest.mark.slow
def test_quick_report_from_the_registry_has_every_artefact(tmp_path):
    import json

    from dmpkit.experiments.base import jsonable
    from dmpkit.experiments.registry import make_experiment
    from dmpkit.robot.realtime import RULE, real_time_holds

    report = make_experiment("drumming", quick=True).run(tmp_path)
    # Every claim holds but the real-time ones, which depend on the machine's load, and the
    # strokes' (a few milliseconds with a rebound), which the simulation does not meet (issue 30).
    failed = [
        (c.statement, c.measured)
        for c in report.claims
        if c.holds is False
        and "real time at 420 Hz" not in c.statement
        and "a few milliseconds with a rebound" not in c.statement
    ]
    assert not failed
    (stroke,) = [c for c in report.claims if "a few milliseconds" in c.statement]
    strokes = report.numbers["strokes"]
    assert stroke.holds is (
        strokes["first_touch_ms"]["mean"] <= 10.0 and strokes["rebound_ratio"]["mean"] >= 0.3
    )
    assert strokes["first_touch_ms"]["n"] >= 8 and f"{strokes['first_touch_ms']['n']} strokes" \
        in stroke.measured
    assert report.numbers["air_swing"] == {"bars": 2, "contacts": 0, "triggers": 0, "moves": 0}
    # The real-time claims are judged by the one rule on every tick of their run.
    for key, start in (("joint", "All computations"), ("cartesian", "The Cartesian variant")):
        ticks = report.numbers[key]["ticks"]
        assert abs(ticks["ticks"] - 420 * report.numbers[key]["sim_time_s"]) <= 2
        (c,) = [c for c in report.claims if c.statement.startswith(start)]
        assert c.holds is real_time_holds(ticks) and c.note.startswith(RULE)
        assert f"{ticks['misses']} deadline misses" in c.measured
    for artifact in report.figures + report.videos:
        assert artifact.path.exists() and artifact.path.stat().st_size > 1000
    assert report.videos[0].path.suffix in (".mp4", ".gif")
    assert "synthetic" in report.synthetic_data
    json.dumps(jsonable(report.numbers))  # strict JSON for results.json
