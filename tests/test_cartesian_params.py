"""CartesianDMP's hyperparameters: named in its signature, so get_params/set_params/clone work."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from dmpkit import CartesianDMP, DiscreteDMP
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.experiments.poses import pose_demo


@pytest.fixture(scope="module")
def demo():
    return pose_demo(270.0, n=200)


def test_every_inner_hyperparameter_is_named_with_the_discrete_default():
    inner = inspect.signature(DiscreteDMP.__init__).parameters
    outer = inspect.signature(CartesianDMP.__init__).parameters
    # The pose DMP does not offer the discrete DMP's fast attractor (attractor_time) yet: its
    # orientation system has its own step; the CHANGELOG says so.
    offered = set(inner) - {"attractor_time"}
    assert set(outer) == offered | {"scaling"}
    for name, parameter in inner.items():
        if name in offered and name != "self":
            assert outer[name].default == parameter.default, name
    assert CartesianDMP().get_params()["alpha_z"] == DiscreteDMP().get_params()["alpha_z"]


def test_get_set_params_and_repr():
    dmp = CartesianDMP(20, "hoffmann2009", scaling="similarity", alpha_z=30.0)
    params = dmp.get_params()
    assert params["n_basis"] == 20 and params["formulation"] == "hoffmann2009"
    assert params["scaling"] == "similarity" and params["alpha_z"] == 30.0
    assert repr(dmp) == ("CartesianDMP(n_basis=20, formulation='hoffmann2009', "
                         "scaling='similarity', alpha_z=30.0)")
    assert dmp.set_params(hold=0.1, scaling="none") is dmp
    assert dmp.hold == 0.1 and dmp.scaling == "none"
    with pytest.raises(ValueError, match="no parameter 'gain'"):
        dmp.set_params(gain=1.0)


def test_the_inner_dmp_gets_the_hyperparameters(demo):
    dmp = CartesianDMP(20, alpha_z=30.0, ridge=1e-6).fit(*demo)
    assert dmp.dmp_.alpha_z == 30.0 and dmp.dmp_.ridge == 1e-6 and dmp.dmp_.n_basis == 20
    with pytest.raises(ValueError, match="learner"):
        CartesianDMP(learner="nope").fit(*demo)


@pytest.mark.slow
def test_sklearn_clone_gives_an_unfitted_equal_model(demo):
    base = pytest.importorskip("sklearn.base")
    dmp = CartesianDMP(20, alpha_z=30.0, scaling="similarity").fit(*demo)
    copy = base.clone(dmp)
    assert copy.get_params() == dmp.get_params() and not hasattr(copy, "dmp_")
    a, b = dmp.rollout(), copy.fit(*demo).rollout()
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.quaternions, b.quaternions)


def test_a_model_file_keeps_the_hyperparameters(demo, tmp_path):
    dmp = CartesianDMP(20, alpha_z=30.0, hold=0.2, scaling="similarity").fit(*demo)
    path = save_model(dmp, tmp_path / "pose.json")
    back = load_model(path)
    given = {"n_basis": 20, "alpha_z": 30.0, "hold": 0.2, "scaling": "similarity"}
    assert {k: back.get_params()[k] for k in given} == given
    # the file holds the resolved gains (beta_z = alpha_z / 4, ...): the same model
    assert back.beta_z == pytest.approx(7.5)
    assert np.allclose(back.rollout().positions, dmp.rollout().positions, atol=1e-12)
