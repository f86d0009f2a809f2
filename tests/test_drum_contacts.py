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
