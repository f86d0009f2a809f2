"""The drumming humanoid's impact trigger needs a real contact: a swing through the air is no beat.

The trigger is the stick tip's measured vertical velocity turning upward while the stick touches
the drum or the cymbal (or did within ``TRIGGER_CONTACT_WINDOW``). With the instruments made
non-collidable the sticks swing through where they were: no trigger fires and the left arm never
moves to the cymbal, while the velocity alone (``require_contact=False``) still fires.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dmpkit.experiments.drumming_beats import PAPER_PATTERN, TempoProfile
from dmpkit.experiments.drumming_sim import TRIGGER_CONTACT_WINDOW, perform
from dmpkit.robot import humanoid_drummer_model

BARS = 1
TEMPO = TempoProfile(120.0, 120.0, change_at=1e9, ramp=1.0)
DURATION = 8 * BARS * 0.5 + 0.5


def scene_without_instruments() -> mujoco.MjModel:
    """The drummer scene with the drum and the cymbal in place but non-collidable."""
    model = humanoid_drummer_model()
    for name in ("drum", "cymbal"):
        gid = model.geom(name).id
        model.geom_contype[gid] = 0
        model.geom_conaffinity[gid] = 0
    return model


@pytest.mark.slow
def test_a_swing_through_the_air_triggers_nothing():
    gated = perform(PAPER_PATTERN, TEMPO, DURATION, model=scene_without_instruments())
    assert not gated.log.contacts  # the sticks met nothing
    assert gated.left_triggers == [] and gated.right_triggers == []
    assert gated.moves == []
    # The same swings through the air, judged by the velocity alone, fire on every stroke.
    ungated = perform(
        PAPER_PATTERN, TEMPO, DURATION, model=scene_without_instruments(), require_contact=False
    )
    assert not ungated.log.contacts
    assert len(ungated.left_triggers) >= 4 and len(ungated.right_triggers) >= 4
    assert ungated.moves


@pytest.mark.slow
def test_on_the_instruments_every_trigger_comes_with_its_sticks_contact():
    played = perform(PAPER_PATTERN, TEMPO, DURATION)
    for side in ("left", "right"):
        triggers = np.array(getattr(played, f"{side}_triggers"))
        contacts = [c for c in played.log.contacts if c.involves(f"{side}_stick")]
        assert triggers.size == len(contacts) >= 4  # one trigger per stroke, none lost
        for t, c in zip(triggers, contacts, strict=True):
            end = np.inf if c.t_end is None else c.t_end
            assert c.t <= t <= end + TRIGGER_CONTACT_WINDOW
    # Contacts are what decides: the velocity alone fires at the same ticks here.
    ungated = perform(PAPER_PATTERN, TEMPO, DURATION, require_contact=False)
    np.testing.assert_array_equal(played.left_triggers, ungated.left_triggers)
    assert len(played.moves) == len(ungated.moves)


def test_perform_checks_its_new_arguments():
    with pytest.raises(TypeError, match="require_contact"):
        perform(PAPER_PATTERN, TEMPO, 1.0, require_contact="yes")
    with pytest.raises(TypeError, match=r"model must be a mujoco\.MjModel"):
        perform(PAPER_PATTERN, TEMPO, 1.0, model="drummer.xml")


@pytest.mark.slow
def test_stroke_contacts_are_measured_touch_by_touch_and_a_stiffer_head_shortens_the_first():
    """The strokes' first touch, touches, dwell and rebound, on MuJoCo's default contact and on a
    stiff, bouncy one (restitution 0.8 at 1000 rad/s): what the simulation shows, not a target."""
    from dmpkit.experiments.drumming_analysis import stroke_contacts
    from dmpkit.robot.builders import restitution_solref

    stiff_model = humanoid_drummer_model(
        instrument_solref=restitution_solref(0.8, 1000.0), instrument_solimp=(0.99, 0.99, 0.001)
    )
    figures = {}
    for name, model in (("default", None), ("stiff", stiff_model)):
        played = perform(PAPER_PATTERN, TEMPO, DURATION, model=model, contact_merge_gap=0.0)
        s = stroke_contacts(played)
        strokes = s["first_touch_ms"]["n"]
        assert strokes == len(played.left_triggers) + len(played.right_triggers) >= 8
        assert s["rebound_ratio"]["n"] == strokes and s["impact_speed_m_s"]["min"] > 0.1
        assert s["first_touch_ms"]["max"] <= s["dwell_ms"]["min"]
        assert s["touches"]["mean"] > 1.0  # chatter: a stroke is several touches
        figures[name] = s
    assert figures["stiff"]["first_touch_ms"]["mean"] < figures["default"]["first_touch_ms"]["mean"]
    assert figures["stiff"]["rebound_ratio"]["mean"] > figures["default"]["rebound_ratio"]["mean"]


def test_instrument_contact_parameters_are_checked_and_written():
    from dmpkit.robot.humanoid import humanoid_drummer_mjcf

    text = humanoid_drummer_mjcf(instrument_solref=(0.01, 0.2), instrument_solimp=(0.9, 0.99, 1e-3))
    assert text.count('solref="0.01 0.2" solimp="0.9 0.99 0.001"') == 2  # drum and cymbal
    assert "solref" not in humanoid_drummer_mjcf()
    for bad in ((0.0, 1.0), (0.01,), (np.nan, 1.0)):
        with pytest.raises(ValueError, match="instrument_solref"):
            humanoid_drummer_mjcf(instrument_solref=bad)
    for bad in ((0.9, 1.5, 0.001), (0.9, 0.95), (0.9, 0.95, 0.0)):
        with pytest.raises(ValueError, match="instrument_solimp"):
            humanoid_drummer_mjcf(instrument_solimp=bad)
