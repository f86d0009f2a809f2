"""The primitives' public configuration: validated, resolved, frozen; and ``check_fitted``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dmpkit import DiscreteDMP, RhythmicDMP
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP
from dmpkit.primitives.discrete import DiscreteConfig
from dmpkit.primitives.rhythmic_dmp import RhythmicConfig


def test_discrete_config_resolves_the_documented_defaults():
    config = DiscreteDMP(10, alpha_z=20.0).config
    assert isinstance(config, DiscreteConfig)
    assert config.beta_z == 5.0 and config.alpha_goal == 10.0
    # The formulation's canonical system: alpha_x = alpha_z / 3 for the exponential phase.
    assert config.alpha_phase == pytest.approx(20.0 / 3.0)
    given = DiscreteDMP(10, beta_z=3.0, alpha_phase=2.0, alpha_goal=7.0).config
    assert (given.beta_z, given.alpha_phase, given.alpha_goal) == (3.0, 2.0, 7.0)


def test_discrete_config_tau_matches_the_model():
    dmp = DiscreteDMP(10, convergence=0.99)
    assert dmp.config.tau_for(1.7) == dmp.tau_for(1.7)
    # At the duration the phase has covered the fraction `convergence` of its way.
    system = dmp.config.phase_system
    tau = dmp.config.tau_for(1.0)
    assert system.tau_for_duration(1.0, 0.99) == tau


def test_configs_are_frozen_snapshots():
    dmp = DiscreteDMP(10)
    config = dmp.config
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.alpha_z = 1.0
    dmp.alpha_z = 30.0
    assert config.alpha_z == 25.0 and dmp.config.alpha_z == 30.0
    rhythmic = RhythmicDMP(8).config
    with pytest.raises(dataclasses.FrozenInstanceError):
        rhythmic.width = 1.0
    with pytest.raises(ValueError, match="read-only"):
        rhythmic.centres[0] = 1.0


def test_rhythmic_config_resolves_gains_basis_and_ratios():
    config = RhythmicDMP(16, alpha_z=20.0).config
    assert isinstance(config, RhythmicConfig)
    assert config.beta_z == 5.0 and config.n_basis == 16
    assert np.allclose(config.centres, 2 * np.pi * np.arange(16) / 16)
    assert np.all(config.widths == config.width) and config.width > 0
    assert np.array_equal(config.ratios_for(3), [1, 1, 1])
    ratios = RhythmicDMP(8, frequency_ratios=[1, 2]).config
    assert ratios.frequency_ratios == (1, 2)
    assert np.array_equal(ratios.ratios_for(2), [1, 2])
    with pytest.raises(ValueError, match="frequency_ratios must have 3 entries"):
        ratios.ratios_for(3)


@pytest.mark.parametrize(
    ("model", "message"),
    [
        (DiscreteDMP(10, width_scale=0.01), "width_scale"),
        (DiscreteDMP(10, convergence=1.5), "convergence"),
        (DiscreteDMP(10, alpha_z=-1.0), "alpha_z"),
        (RhythmicDMP(8, alpha_z=0.0), "alpha_z"),
        (RhythmicDMP(8, width_scale=0.01), "width_scale"),
        (RhythmicDMP(8, frequency_ratios=[1, 0]), "frequency_ratios"),
        (RhythmicDMP(8, frequency_ratios=[1.5]), "frequency_ratios"),
    ],
)
def test_config_refuses_bad_hyperparameters_by_name(model, message):
    with pytest.raises(ValueError, match=message):
        _ = model.config


@pytest.mark.parametrize(
    "model", [DiscreteDMP(5), RhythmicDMP(5), CartesianDMP(5), PeriodicCartesianDMP(5)]
)
def test_check_fitted_names_the_class(model):
    with pytest.raises(ValueError, match=f"{type(model).__name__} is not fitted"):
        model.check_fitted()


def test_check_fitted_passes_once_fitted():
    t = np.linspace(0.0, 1.0, 101)
    dmp = DiscreteDMP(10).fit(t, np.c_[t**2])
    assert dmp.check_fitted() is None
