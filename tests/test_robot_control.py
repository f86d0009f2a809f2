"""Computed-torque control: inverse dynamics against the model, and feedforward against PD."""

import mujoco
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from conftest import minimum_jerk
from dmpkit import DiscreteDMP
from dmpkit.robot import (
    ComputedTorqueController,
    ExecutionLoop,
    arm_model,
    humanoid_drummer_model,
    pd_gains,
    uses_discrete_inverse,
)

INTEGRATORS = ["implicitfast", "implicit", "Euler", "RK4"]
_MODELS = {}


def _model(kind, integrator):
    key = (kind, integrator)
    if key not in _MODELS:
        build = arm_model if kind == "arm" else humanoid_drummer_model
        _MODELS[key] = build(integrator=integrator)
    return _MODELS[key]


def _random_state(model, ctrl, rng):
    jm = ctrl.joints
    lo, hi = model.jnt_range[[model.actuator_trnid[a, 0] for a in jm.actuator]].T
    q = rng.uniform(lo + 0.1, hi - 0.1)
    return q, rng.normal(0.0, 1.0, jm.size), rng.normal(0.0, 2.0, jm.size)


@pytest.mark.parametrize("kind", ["arm", "humanoid"])
@pytest.mark.parametrize("integrator", INTEGRATORS)
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_feedforward_torques_reproduce_the_desired_acceleration(kind, integrator, seed):
    """tau = InvDyn(q, qd, qdd) applied to the model gives back qdd: in continuous time for RK4
    (mj_forward's qacc), and as the integrator's actual velocity change over one step otherwise
    (MuJoCo's discrete inverse). Damping, armature and friction loss are all active."""
    model = _model(kind, integrator)
    ctrl = ComputedTorqueController(model, kp=0.0, kd=0.0, torque_limit=1e6)
    q, qd, qdd = _random_state(model, ctrl, np.random.default_rng(seed))
    data = mujoco.MjData(model)
    data.qpos[:] = q
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)
    assume(data.ncon == 0)  # the feedforward is the contact-free rigid-body model
    ctrl.apply(data, q, qd, qdd)
    if integrator == "RK4":
        assert not ctrl.discrete_inverse
        mujoco.mj_forward(model, data)
        achieved = data.qacc
    else:
        assert ctrl.discrete_inverse
        mujoco.mj_step(model, data)
        achieved = (data.qvel - qd) / model.opt.timestep
    np.testing.assert_allclose(achieved, qdd, atol=1e-8 * (1 + np.abs(qdd).max()))


def test_continuous_inverse_misses_the_implicit_step_that_the_discrete_one_hits():
    model = _model("arm", "implicitfast")
    q, qd, qdd = _random_state(model, ComputedTorqueController(model), np.random.default_rng(3))
    errors = {}
    for discrete in (False, True):
        ctrl = ComputedTorqueController(model, kp=0.0, kd=0.0, discrete_inverse=discrete)
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:] = q, qd
        ctrl.apply(data, q, qd, qdd)
        mujoco.mj_step(model, data)
        errors[discrete] = np.abs((data.qvel - qd) / model.opt.timestep - qdd).max()
    assert errors[True] < 1e-9 < 1e-3 < errors[False]


def test_discrete_inverse_selection_follows_the_integrator():
    assert uses_discrete_inverse(_model("arm", "implicitfast"))
    assert not uses_discrete_inverse(_model("arm", "RK4"))
    with pytest.raises(ValueError, match="discrete"):
        ComputedTorqueController(_model("arm", "RK4"), discrete_inverse=True)


def test_controller_never_touches_the_live_data():
    model = _model("arm", "implicitfast")
    ctrl = ComputedTorqueController(model)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    before = {k: getattr(data, k).copy() for k in ("qpos", "qvel", "qacc", "qfrc_inverse")}
    ctrl.torque(data, data.qpos + 0.1, data.qvel + 0.2, np.ones(model.nv))
    for key, value in before.items():
        np.testing.assert_array_equal(getattr(data, key), value)


def test_torques_are_clipped_and_nan_zeroed():
    model = _model("arm", "implicitfast")
    ctrl = ComputedTorqueController(model)
    data = mujoco.MjData(model)
    u = ctrl.torque(data, data.qpos + 5.0, data.qvel, np.zeros(7))
    np.testing.assert_allclose(np.abs(u), model.actuator_ctrlrange[:, 1])
    assert ctrl.n_saturated == 1
    q_bad = data.qpos.copy()
    q_bad[2] = np.nan
    u = ctrl.apply(data, q_bad, data.qvel, np.zeros(7))
    np.testing.assert_array_equal(u, 0.0)
    np.testing.assert_array_equal(data.ctrl, 0.0)
    assert ctrl.n_nan == 1


def test_pd_gains_set_the_requested_error_bandwidth():
    model = _model("arm", "implicitfast")
    ctrl = ComputedTorqueController(model, frequency=2.0)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((7, 7))
    mujoco.mj_fullM(model, data, full)
    w = 2 * np.pi * 2.0
    np.testing.assert_allclose(ctrl.kp, np.diag(full) * w**2)
    np.testing.assert_allclose(ctrl.kd, 2 * np.diag(full) * w)
    kp, kd = pd_gains(model, ctrl.joints, frequency=1.0, damping_ratio=0.5)
    np.testing.assert_allclose(kp, ctrl.kp / 4)
    np.testing.assert_allclose(kd, ctrl.kd / 4)


def test_bad_arguments_name_themselves():
    model = _model("arm", "implicitfast")
    with pytest.raises(ValueError, match="kp"):
        ComputedTorqueController(model, kp=[1.0, 2.0])
    with pytest.raises(ValueError, match="joints"):
        ComputedTorqueController(model, joints=["shoulder_flex", "no_such_joint"])
    with pytest.raises(ValueError, match="inverse_state"):
        ComputedTorqueController(model, inverse_state="both")
    with pytest.raises(ValueError, match="rate"):
        ComputedTorqueController(model, rate=-420.0)



@pytest.fixture(scope="module")
def fast_swing():
    """A DMP of a fast whole-arm swing: 0.5 s, up to 1.2 rad per joint (peak ~4.5 rad/s)."""
    model = _model("arm", "implicitfast")
    t = np.linspace(0.0, 0.5, 251)
    delta = np.array([1.2, 0.6, 0.5, -0.9, 0.5, 0.6, 0.3])
    y = model.key_qpos[0] + minimum_jerk(t / 0.5)[:, None] * delta
    return DiscreteDMP(n_basis=30).fit(t, y)


def _tracking_rms(dmp, *, feedforward, inverse_state="desired"):
    model = _model("arm", "implicitfast")
    ctrl = ComputedTorqueController(
        model, feedforward=feedforward, frequency=2.0, inverse_state=inverse_state
    )
    loop = ExecutionLoop(model, ctrl)
    loop.bind(dmp.start(), ctrl.joints.names)
    log = loop.run(0.8)
    assert ctrl.n_saturated == 0 and ctrl.n_nan == 0
    return float(np.sqrt(np.mean(log.tracking_error**2)))


def test_feedforward_tracks_a_fast_swing_ten_times_better_than_pd_alone(fast_swing):
    """PD plus inverse-dynamics feedforward: same low gains (2 Hz, critically damped), feedforward
    on and off."""
    with_ff = _tracking_rms(fast_swing, feedforward=True)
    pd_only = _tracking_rms(fast_swing, feedforward=False)
    assert with_ff < 5e-3  # rad
    assert pd_only > 10.0 * with_ff


def test_feedforward_at_the_measured_state_also_tracks(fast_swing):
    assert _tracking_rms(fast_swing, feedforward=True, inverse_state="measured") < 5e-3


URDF_LIKE = """<mujoco><worldbody><body>
  <joint name="a" type="hinge" axis="0 1 0" actuatorfrclimited="true" actuatorfrcrange="-2 2"
         frictionloss="0.3" damping="0.1"/>
  <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
  <body pos="0.3 0 0"><joint name="b" type="hinge" axis="0 1 0"/>
    <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/></body>
</body></worldbody>
<actuator><motor joint="a" gear="2" ctrlrange="-5 5"/>
  <motor joint="b" gear="3" ctrlrange="-1 1" forcelimited="true" forcerange="-0.5 0.5"/>
</actuator></mujoco>"""


def test_torque_limits_include_every_clamp_mujoco_applies():
    """A joint-level ``actuatorfrcrange`` (what URDF importers make of ``effort``) and an
    actuator ``forcerange`` clamp silently inside MuJoCo; the controller knows the real limit."""
    model = mujoco.MjModel.from_xml_string(URDF_LIKE)
    ctrl = ComputedTorqueController(model)
    np.testing.assert_allclose(ctrl.torque_limit, [2.0, 1.5])  # not 10 and 3
    data = mujoco.MjData(model)
    u = ctrl.apply(data, [1.0, 1.0], [0.0, 0.0], [0.0, 0.0])
    np.testing.assert_allclose(np.abs(u), [2.0, 1.5])
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qfrc_actuator, u)  # what was commanded is what acts
    assert ctrl.n_saturated == 1


def test_non_torque_actuators_are_refused():
    xml = URDF_LIKE.replace(
        '<motor joint="a" gear="2" ctrlrange="-5 5"/>', '<position joint="a" kp="10"/>'
    )
    with pytest.raises(ValueError, match="not a torque motor"):
        ComputedTorqueController(mujoco.MjModel.from_xml_string(xml))
