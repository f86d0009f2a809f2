"""scikit-learn conventions of the estimators: get_params / set_params, repr and clone."""

import numpy as np
import pytest

from dmpkit.learning.rfwr import RFWR
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP

ESTIMATORS = [
    (DiscreteDMP, {"n_basis": 30, "formulation": "ijspeert2013", "rfwr_params": {"w_gen": 0.2}}),
    (RhythmicDMP, {"n_basis": 12, "frequency_ratios": [1, 2]}),
    (RFWR, {"w_gen": 0.2, "init_D": np.array([10.0, 20.0])}),
]


@pytest.mark.parametrize(("cls", "params"), ESTIMATORS)
def test_get_params_returns_the_constructor_arguments(cls, params):
    est = cls(**params)
    got = est.get_params()
    for name, value in params.items():
        assert got[name] is value
    defaults = cls()
    assert set(got) == set(defaults.get_params())


@pytest.mark.parametrize(("cls", "params"), ESTIMATORS)
def test_set_params_round_trip_and_unknown_name(cls, params):
    est = cls()
    assert est.set_params(**params) is est
    assert all(est.get_params()[k] is v for k, v in params.items())
    with pytest.raises(ValueError, match="no parameter 'bogus'"):
        est.set_params(bogus=1)


def test_repr_lists_only_what_differs_from_the_defaults():
    assert repr(DiscreteDMP()) == "DiscreteDMP()"
    assert repr(DiscreteDMP(20, learner="lwr")) == "DiscreteDMP(n_basis=20, learner='lwr')"
    assert repr(RhythmicDMP(ridge=1e-6)) == "RhythmicDMP(ridge=1e-06)"
    assert repr(RFWR(meta=True)) == "RFWR(meta=True)"


@pytest.mark.parametrize(("cls", "params"), ESTIMATORS)
def test_sklearn_clone_copies_parameters_not_state(cls, params):
    base = pytest.importorskip("sklearn.base")
    est = cls(**params)
    est.fitted_marker_ = 1
    twin = base.clone(est)
    assert type(twin) is cls and twin is not est
    assert not hasattr(twin, "fitted_marker_")
    for name, value in params.items():
        np.testing.assert_equal(twin.get_params()[name], value)


def test_cloned_dmp_learns_the_same_movement():
    base = pytest.importorskip("sklearn.base")
    t = np.linspace(0.0, 1.0, 201)
    y = np.column_stack([np.sin(np.pi * t) ** 2, t**3])
    dmp = DiscreteDMP(20).fit(t, y)
    twin = base.clone(dmp).fit(t, y)
    np.testing.assert_allclose(twin.weights_, dmp.weights_, rtol=0, atol=0)
