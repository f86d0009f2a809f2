"""The fit's kept per-grid arrays, the positions-only filter and the compiled banded solve.

Each is checked against the computation it replaces: a fit that reuses a grid's replay design
and basis gives the weights of a fit that builds them afresh, the output row of ``propagate`` is
the position component of the full state, and the Whittaker solve agrees with LAPACK's banded
Cholesky.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solveh_banded

from conftest import minimum_jerk
from dmpkit import DiscreteDMP
from dmpkit.data.differentiation import pentadiagonal_solve
from dmpkit.numerics.linear import propagate
from dmpkit.numerics.transformation import step_matrices
from dmpkit.primitives import discrete_replay as discrete


def _demo(seed: int, n: int = 400, dof: int = 3):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.2, n)
    u = t[:, None] / t[-1]
    shape = minimum_jerk(u)
    y = rng.normal(size=dof) * shape + 0.2 * np.sin(np.pi * u) * rng.normal(size=dof)
    return t, y


def _clear_kept() -> None:
    for cache in (discrete._RESPONSES, discrete._PHASE_ROWS, discrete._FIT_OPERATORS):
        cache._store.clear()


@pytest.mark.parametrize("formulation", ["minjerk", "hoffmann2009", "schaal2003", "ijspeert2013"])
def test_refit_on_a_kept_grid_gives_the_fresh_weights(formulation):
    """Demo B fitted after demo A on the same grid (arrays reused) equals B fitted alone."""
    t, a = _demo(0)
    _, b = _demo(1)
    _clear_kept()
    fresh = DiscreteDMP(20, formulation).fit(t, b).weights_
    _clear_kept()
    DiscreteDMP(20, formulation).fit(t, a)
    assert len(discrete._RESPONSES._store) == 1
    reused = DiscreteDMP(20, formulation).fit(t, b).weights_
    np.testing.assert_array_equal(reused, fresh)


def test_kept_arrays_are_read_only_and_bounded():
    _clear_kept()
    for k in range(12):
        t, y = _demo(2, n=400 + k)
        DiscreteDMP(10).fit(t, y)
    assert len(discrete._RESPONSES._store) == 8
    responses, gram = next(iter(discrete._RESPONSES._store.values()))
    with pytest.raises(ValueError):
        responses[0, 0] = 1.0
    with pytest.raises(ValueError):
        gram[0, 0] = 1.0


@pytest.mark.parametrize("velocities", [False, True])
def test_one_kept_grid_serves_every_duration(velocities):
    """Equal steps: recordings of one sample count share the kept arrays, whatever the duration.

    The weights of a fit on a stretched grid, reusing the arrays kept for the first duration,
    equal those of the same fit with nothing kept.
    """
    t, y = _demo(4)
    stretched = 2.7 * t
    yd = np.gradient(y, stretched, axis=0) if velocities else None
    _clear_kept()
    fresh = DiscreteDMP(20).fit(stretched, y, yd)
    _clear_kept()
    DiscreteDMP(20).fit(t, y, None if yd is None else yd * 2.7)
    kept = len(discrete._RESPONSES._store) + len(discrete._FIT_OPERATORS._store)
    reused = DiscreteDMP(20).fit(stretched, y, yd)
    assert len(discrete._RESPONSES._store) + len(discrete._FIT_OPERATORS._store) == kept
    np.testing.assert_array_equal(reused.weights_, fresh.weights_)
    np.testing.assert_array_equal(reused.start_velocity_, fresh.start_velocity_)


def test_unit_times_are_exact_on_equal_steps_and_kept_otherwise():
    np.testing.assert_array_equal(
        discrete.unit_times(np.linspace(0.3, 7.9, 501)), np.linspace(0.0, 1.0, 501)
    )
    uneven = np.cumsum(np.r_[0.0, np.random.default_rng(5).uniform(0.5, 1.5, 300)]) + 2.0
    unit = discrete.unit_times(uneven)
    np.testing.assert_allclose(unit, (uneven - 2.0) / (uneven[-1] - 2.0), rtol=0, atol=1e-15)
    assert unit[0] == 0.0 and unit[-1] == 1.0


def test_propagate_output_row_is_the_state_component():
    phi, _ = step_matrices(25.0, 6.25, 0.4, 0.002)
    rng = np.random.default_rng(3)
    x0, inputs = rng.normal(size=(2, 7)), rng.normal(size=(300, 2, 7))
    full = propagate(phi, x0, inputs)
    row = np.array([0.3, -1.2])
    alone = propagate(phi, x0, inputs, output=row)
    assert alone.shape == (301, 7)
    expected = np.einsum("j,kjc->kc", row, full)
    np.testing.assert_allclose(alone, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("n", [1, 2, 3, 50, 1000])
def test_pentadiagonal_solve_matches_lapack(n):
    rng = np.random.default_rng(n)
    band = np.zeros((3, n))
    band[2] = 3.0 + rng.random(n)
    band[1, 1:] = -1.0 + 0.2 * rng.random(n - 1)
    band[0, 2:] = 0.3 * rng.random(max(n - 2, 0))
    z = rng.normal(size=(n, 4))
    np.testing.assert_allclose(pentadiagonal_solve(band, z), solveh_banded(band, z), atol=1e-12)


def test_the_hold_has_one_row_count_per_sample_count_whatever_the_duration():
    """The unit grid's hold and the recording's hold have equal rows (rounding of a duration
    once gave one more), so a fit with given velocities works at every duration."""
    for n in range(100, 160):
        for duration in (0.37, 1.9, 2.3, 7.7):
            for hold in (0.3, 0.7):
                assert discrete.hold_times(3.0, duration, n, hold).size == discrete.hold_times(
                    1.0, 1.0, n, hold
                ).size
    t = np.linspace(0.0, 2.3, 281)
    y = np.c_[np.sin(t), t**2]
    DiscreteDMP(10).fit(t, y, np.c_[np.cos(t), 2 * t])
