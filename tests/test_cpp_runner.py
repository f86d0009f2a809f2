"""The C++ runner (cpp/) against the Python runners, step by step, on every model type.

The C++ stepper (cpp/tests/stepper.cpp) is built with CMake and the system compiler into a
temporary folder; models are written with :func:`dmpkit.data.modelfile.save_model`, stepped
10,000 times by both, and every state compared. Skipped only where cmake or a C++ compiler is
missing (scripts/test.sh installs both).

The discrete models are learned from a LASA handwriting demonstration (recorded data); the
rhythmic and pose demonstrations are synthesised here (sums of sinusoids and minimum-jerk
profiles), labelled as such.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP

ROOT = Path(__file__).resolve().parents[1]
N_STEPS = 10_000
FACTORS = (1.0, 1.5, 0.75)  # the "modulated" scenario's step lengths, in turn
TOLERANCE = 1e-12  # of the movement's extent: positions, orientations and velocities
ACCELERATION_TOLERANCE = 1e-11  # of the acceleration's extent (rounding amplified by 1/tau^2)

pytestmark = pytest.mark.skipif(
    shutil.which("cmake") is None
    or not any(shutil.which(c) for c in ("c++", "g++", "clang++")),
    reason="cmake or a C++ compiler is not installed",
)


@pytest.fixture(scope="module")
def stepper(tmp_path_factory) -> Path:
    build = tmp_path_factory.mktemp("cpp-build")
    subprocess.run(
        ["cmake", "-S", str(ROOT / "cpp"), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"],
        check=True, capture_output=True, text=True,
    )
    done = subprocess.run(
        ["cmake", "--build", str(build)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return build / "dmpkit_stepper"



def _lasa():
    from dmpkit.data.lasa import load_shape

    return load_shape("Angle")[0]


def _models() -> dict:
    """Every model type of the file format (DiscreteDMP in each formulation)."""
    models = {}
    demo = _lasa()
    for form in ("schaal2003", "ijspeert2013", "hoffmann2009", "minjerk"):
        models[f"discrete-{form}"] = DiscreteDMP(30, form).fit(demo.t, demo.y)
    # Synthesised: a two-DOF oscillation with a second harmonic.
    tp = np.linspace(0.0, 4.0, 801)
    yr = np.c_[np.sin(2 * np.pi * tp) + 0.3 * np.cos(4 * np.pi * tp), 0.5 * np.cos(2 * np.pi * tp)]
    models["rhythmic"] = RhythmicDMP(16).fit(tp, yr)
    # Synthesised: a pose moving along minimum-jerk profiles.
    t = np.linspace(0.0, 1.2, 241)
    mj = minimum_jerk(t / 1.2)
    pos = np.c_[0.3 + 0.2 * mj, 0.1 * mj, 0.5 - 0.1 * mj]
    q = quat.exp(np.c_[0.4 * mj, -0.3 * mj, 0.2 * mj + 0.1])
    models["cartesian"] = CartesianDMP(20).fit(t, pos, q)
    models["cartesian-similarity"] = CartesianDMP(20, "ijspeert2013", scaling="similarity").fit(
        t, pos, q
    )
    # Synthesised: a periodic pose (circle and wobble).
    posp = np.c_[0.3 + 0.1 * np.sin(2 * np.pi * tp), 0.1 * np.cos(2 * np.pi * tp), 0.5 + 0 * tp]
    rp = np.c_[0.2 * np.sin(2 * np.pi * tp), 0.1 * np.cos(2 * np.pi * tp), 0.05 + 0 * tp]
    models["periodic-cartesian"] = PeriodicCartesianDMP(16).fit(tp, posp, quat.exp(rp))
    return models


@pytest.fixture(scope="module")
def model_files(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("models")
    return {name: save_model(m, folder / f"{name}.json") for name, m in _models().items()}


def _pose(t, s):
    return np.r_[t, s.position, s.orientation, s.velocity, s.angular_velocity, s.acceleration,
                 s.angular_acceleration]


def _step_lengths(scenario: str, dt: float, n: int) -> list[float]:
    return [dt * FACTORS[k % 3] if scenario == "modulated" else dt for k in range(n)]


def _discrete_states(model, mod: bool, steps: list[float]) -> list:
    r = model.start(filter_changes=mod)
    goal = model.goal_ + 0.3 * np.arange(1, model.n_dof_ + 1)
    coupling = 2.0 - np.arange(model.n_dof_, dtype=float)
    rows = [np.r_[r.t, r.y, r.yd, r.ydd]]
    for k, h in enumerate(steps):
        kw = {}
        if mod:
            if k == 2000:
                r.set_goal(goal)
            if k == 6000:
                r.set_duration(1.5 * r.duration)
            if 3000 <= k < 4000:
                kw["coupling"] = coupling
            if 3500 <= k < 4500:
                kw["phase_coupling"] = 0.2
            if 5000 <= k < 5500:
                kw.update(measured=r.y + 0.05, alpha_phase_stop=10.0, alpha_pull=1.0)
        y, yd, ydd = r.step(h, **kw)
        rows.append(np.r_[r.t, y, yd, ydd])
    return rows


def _rhythmic_states(model, mod: bool, steps: list[float]) -> list:
    r = model.start()
    coupling = 3.0 - np.arange(model.n_dof_, dtype=float)
    rows = [np.r_[r.t, r.y, r.yd, r.ydd]]
    for k, h in enumerate(steps):
        kw = {}
        if mod:
            if k == 2000:
                r.set_amplitude(1.5 * model.amplitude_)
            if k == 3000:
                r.set_baseline(model.baseline_ + 0.2)
            if k == 4000:
                r.set_period(0.8 * r.period)
            if 5000 <= k < 6000:
                kw["coupling"] = coupling
            if 6000 <= k < 7000:
                kw["phase_coupling"] = 0.1
        y, yd, ydd = r.step(h, **kw)
        rows.append(np.r_[r.t, y, yd, ydd])
    return rows


def _pose_states(model, mod: bool, steps: list[float]) -> list:
    cartesian = isinstance(model, CartesianDMP)
    similarity = cartesian and model.scaling == "similarity"
    if cartesian:
        r = model.start(filter_changes=mod and not similarity)
        goal_position = model.goal_position_ + np.array([0.1, -0.05, 0.02])
        goal_orientation = quat.product(
            quat.exp(np.array([0.1, 0.2, -0.1])), model.goal_orientation_
        )
    else:
        r = model.start()
    coupling = np.array([1.0, -0.5, 0.2, 0.3, -0.2, 0.1])
    rows = [_pose(0.0, r.state)]
    t = 0.0
    for k, h in enumerate(steps):
        kw = {}
        if mod:
            if cartesian and k == 2000 and not similarity:
                r.set_goal(goal_position, goal_orientation)
            if cartesian and 3500 <= k < 4500:
                kw["phase_coupling"] = 0.2
            if 3000 <= k < 4000:
                kw["coupling"] = coupling
        state = r.step(h, **kw)
        t += h
        rows.append(_pose(t, state))
    return rows


def python_states(path: Path, scenario: str, dt: float, n: int) -> np.ndarray:
    """The Python runner's states on the stepper's schedule (cpp/tests/stepper.cpp)."""
    model = load_model(path)
    steps = _step_lengths(scenario, dt, n)
    mod = scenario == "modulated"
    if isinstance(model, DiscreteDMP):
        return np.array(_discrete_states(model, mod, steps))
    if isinstance(model, RhythmicDMP):
        return np.array(_rhythmic_states(model, mod, steps))
    return np.array(_pose_states(model, mod, steps))


def _run(stepper: Path, path: Path, scenario: str, dt: float, out: Path):
    return subprocess.run(
        [str(stepper), str(path), scenario, repr(dt), str(N_STEPS), str(out)],
        capture_output=True, text=True,
    )


def _groups(width: int) -> dict:
    if width == 20:  # t, position, orientation, linear and angular velocity, accelerations
        return {"position": (slice(1, 4), TOLERANCE), "orientation": (slice(4, 8), TOLERANCE),
                "velocity": (slice(8, 11), TOLERANCE),
                "angular velocity": (slice(11, 14), TOLERANCE),
                "acceleration": (slice(14, 17), ACCELERATION_TOLERANCE),
                "angular acceleration": (slice(17, 20), ACCELERATION_TOLERANCE)}
    d = (width - 1) // 3
    return {"y": (slice(1, 1 + d), TOLERANCE), "yd": (slice(1 + d, 1 + 2 * d), TOLERANCE),
            "ydd": (slice(1 + 2 * d, width), ACCELERATION_TOLERANCE)}


MODEL_NAMES = ("discrete-schaal2003", "discrete-ijspeert2013", "discrete-hoffmann2009",
               "discrete-minjerk", "rhythmic", "cartesian", "cartesian-similarity",
               "periodic-cartesian")


@pytest.mark.parametrize("scenario", ["free", "modulated"])
@pytest.mark.parametrize("name", MODEL_NAMES)
def test_cpp_steps_match_the_python_runner(stepper, model_files, tmp_path, name, scenario):
    path = model_files[name]
    model = load_model(path)
    # 10,000 steps over twice the movement (discrete) or ten periods (rhythmic).
    span = 2.0 * model.duration_ if hasattr(model, "duration_") else 10.0 * model.period_
    dt = span / N_STEPS
    out = tmp_path / "cpp.txt"
    done = _run(stepper, path, scenario, dt, out)
    assert done.returncode == 0, done.stderr
    # No heap allocation inside any of the 10,000 steps (operator new is counted there).
    assert done.stdout.split() == ["allocations_in_steps", "0"]
    cpp = np.loadtxt(out)
    py = python_states(path, scenario, dt, N_STEPS)
    assert cpp.shape == py.shape == (N_STEPS + 1, py.shape[1])
    assert np.all(np.isfinite(cpp))
    np.testing.assert_allclose(cpp[:, 0], py[:, 0], rtol=0, atol=1e-12 * py[-1, 0])
    for what, (cols, tolerance) in _groups(py.shape[1]).items():
        extent = np.max(np.ptp(py[:, cols], axis=0))
        assert extent > 0.0
        error = np.max(np.abs(cpp[:, cols] - py[:, cols]))
        assert error <= tolerance * extent, f"{what}: {error / extent:.3g} of the extent"


def test_comparison_detects_a_changed_model(stepper, model_files, tmp_path):
    """The comparison can fail: a weight changed in the file moves the C++ replay."""
    data = json.loads(model_files["discrete-ijspeert2013"].read_text())
    data["learned"]["weights"][0][10] += 1e-6 * (1.0 + abs(data["learned"]["weights"][0][10]))
    changed = tmp_path / "changed.json"
    changed.write_text(json.dumps(data))
    dt = 2.0 * data["learned"]["duration"] / N_STEPS
    assert _run(stepper, changed, "free", dt, tmp_path / "cpp.txt").returncode == 0
    cpp = np.loadtxt(tmp_path / "cpp.txt")
    py = python_states(model_files["discrete-ijspeert2013"], "free", dt, N_STEPS)
    d = (py.shape[1] - 1) // 3
    extent = np.max(np.ptp(py[:, 1 : 1 + d], axis=0))
    assert np.max(np.abs(cpp[:, 1 : 1 + d] - py[:, 1 : 1 + d])) > TOLERANCE * extent


def _edited(path: Path, tmp_path: Path, edit) -> Path:
    data = json.loads(path.read_text())
    edit(data)
    out = tmp_path / "edited.json"
    out.write_text(json.dumps(data))
    return out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("format"), "not a model file"),
        (lambda d: d.update(schema_version=3), "schema_version"),
        (lambda d: d.update(model_type="MyDMP"), "unknown model_type"),
        (lambda d: d["learned"].pop("goal"), "missing key learned.goal"),
        (lambda d: d["learned"].update(extra=1.0), "unknown key learned.extra"),
        (lambda d: d["learned"]["goal"].append(0.0), "learned.goal"),
        (lambda d: d["learned"]["weights"][1].pop(), "learned.weights"),
        (lambda d: d["learned"].update(duration=-1.0), "learned.duration must be > 0"),
        (lambda d: d["learned"].update(duration="long"), "learned.duration must be a number"),
        (lambda d: d["hyperparameters"].update(formulation="x"), "formulation"),
        (lambda d: d["learned"].pop("transport"), "learned.transport is missing"),
    ],
)
def test_cpp_reader_refuses_bad_files(stepper, model_files, tmp_path, edit, message):
    bad = _edited(model_files["discrete-minjerk"], tmp_path, edit)
    done = _run(stepper, bad, "free", 0.001, tmp_path / "out.txt")
    assert done.returncode == 1
    assert message in done.stderr and "edited.json" in done.stderr


@pytest.mark.parametrize(
    "text",
    ['{"a": 1, "a": 2}', '{"a": NaN}', '{"a": Infinity}', '{"a": 1e999}', '{"a": 1} x',
     '{"a": [1, 2,]}', '[' * 100 + ']' * 100, '{"a": "\u0001"}'],
)
def test_cpp_json_reader_is_strict(stepper, tmp_path, text):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    done = _run(stepper, bad, "free", 0.001, tmp_path / "out.txt")
    assert done.returncode == 1 and "bad.json: not a model file" in done.stderr


def test_files_without_transport_weights_still_load(model_files, tmp_path):
    """Minjerk files written before they carried the transport weights load and replay alike."""
    path = model_files["discrete-minjerk"]
    data = json.loads(path.read_text())
    assert len(data["learned"]["transport"]) == len(data["learned"]["centres"])
    old = tmp_path / "old.json"
    data["learned"].pop("transport")
    old.write_text(json.dumps(data))
    assert load_model(old).rollout() == load_model(path).rollout()
