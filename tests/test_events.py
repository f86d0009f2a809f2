"""EventRunner forwards the wrapped runner's state without shadowing it."""

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP
from dmpkit.primitives.events import EventRunner


def test_event_runner_refuses_to_shadow_the_runners_state():
    t = np.linspace(0.0, 1.0, 200)
    y = minimum_jerk(t)[:, None]
    wrapped = EventRunner(DiscreteDMP(20).fit(t, y).start())
    with pytest.raises(AttributeError, match="set_state"):
        wrapped.y = np.array([0.5])
    wrapped.set_state(np.array([0.25]))
    np.testing.assert_allclose(wrapped.y, [0.25])
    wrapped.step(0.01)
    assert wrapped.runner.t == pytest.approx(0.01)
