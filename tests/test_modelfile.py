"""JSON model files: exact round trips, strict refusals, and the model-type registry."""

from __future__ import annotations

import copy
import inspect
import json
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import minimum_jerk
from dmpkit import DiscreteDMP
from dmpkit.data.io import FileFormatError
from dmpkit.data.modelfile import (
    MODEL_TYPES,
    SCHEMA_VERSION,
    Field,
    ModelType,
    load_model,
    model_from_dict,
    model_to_dict,
    register_model_type,
    save_model,
)


def _demo():
    t = np.linspace(0.0, 1.2, 241)
    s = t / 1.2
    mj = minimum_jerk(s)
    y = np.c_[0.3 + 0.7 * mj, -0.2 + 0.4 * mj + 0.15 * np.sin(2 * np.pi * s)]
    return t, y


@pytest.fixture(scope="module")
def fitted():
    t, y = _demo()
    return DiscreteDMP(20).fit(t, y)


@pytest.mark.parametrize("formulation", ["hoffmann2009", "schaal2003", "ijspeert2013"])
@pytest.mark.parametrize("learner", ["ridge", "lwr"])
def test_loaded_model_replays_bit_for_bit(tmp_path, formulation, learner):
    t, y = _demo()
    model = DiscreteDMP(15, formulation, learner=learner, alpha_z=19.0).fit(t, y)
    loaded = load_model(save_model(model, tmp_path / "m.json"))
    for kwargs in ({}, {"goal": [1.3, 0.4], "duration": 0.7, "start": [0.1, 0.0]}):
        assert model.rollout(**kwargs) == loaded.rollout(**kwargs)
    a, b = model.start(filter_changes=True), loaded.start(filter_changes=True)
    for k in range(50):
        if k == 20:
            a.set_goal([0.9, 0.1])
            b.set_goal([0.9, 0.1])
        out_a = a.step(0.01, coupling=[0.1, -0.2])
        out_b = b.step(0.01, coupling=[0.1, -0.2])
        assert all(np.array_equal(u, v) for u, v in zip(out_a, out_b, strict=True))
    s0, u0 = model.forcing_term(t)
    s1, u1 = loaded.forcing_term(t)
    assert np.array_equal(s0, s1) and np.array_equal(u0, u1)
    assert model_to_dict(loaded) == model_to_dict(model)


@settings(max_examples=300)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_json_floats_round_trip_exactly(x):
    back = json.loads(json.dumps({"x": x}))["x"]
    assert back == x and np.signbit(back) == np.signbit(x)


def test_file_holds_every_gain_and_the_writing_version(tmp_path, fitted):
    from dmpkit import __version__

    data = json.loads(save_model(fitted, tmp_path / "m.json").read_text())
    assert data["format"] == "dmpkit-model"
    assert data["schema_version"] == SCHEMA_VERSION
    assert data["model_type"] == "DiscreteDMP"
    assert data["dmpkit_version"] == __version__
    h = data["hyperparameters"]
    assert h["beta_z"] == 25.0 / 4 and h["alpha_goal"] == 12.5
    assert h["alpha_phase"] == fitted.phase_system.alpha
    assert len(data["learned"]["centres"]) == 20
    assert np.shape(data["learned"]["weights"]) == (2, 20)


def test_every_hyperparameter_and_learned_attribute_is_saved(fitted):
    """Guards against drift: a new DiscreteDMP parameter or learned attribute must be saved."""
    data = model_to_dict(fitted)
    params = set(inspect.signature(DiscreteDMP.__init__).parameters) - {"self"}
    assert set(data["hyperparameters"]) == params
    learned = {k for k in vars(fitted) if k.endswith("_") and not k.startswith("_")}
    # "transport" (minjerk only) is derived from the kernels, written for readers without dmpkit.
    assert {k.rstrip("_") for k in learned} - {"dof_names"} == set(data["learned"]) - {"transport"}
    assert data["dof_names"] == fitted.dof_names_


def _refused(tmp_path, data, *fragments, raw=None):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data) if raw is None else raw)
    with pytest.raises(FileFormatError) as info:
        load_model(path)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_refusals(tmp_path, fitted):
    good = model_to_dict(fitted)

    def edit(change):
        data = copy.deepcopy(good)
        change(data)
        return data

    _refused(tmp_path, edit(lambda d: d.update(schema_version=99)), "unknown schema_version 99")
    _refused(tmp_path, edit(lambda d: d.update(schema_version="1")), "unknown schema_version '1'")
    _refused(tmp_path, edit(lambda d: d.pop("dmpkit_version")), "missing key(s) 'dmpkit_version'")
    _refused(tmp_path, edit(lambda d: d.update(comment="hi")), "unexpected key(s) 'comment'")
    _refused(tmp_path, edit(lambda d: d["learned"].pop("goal")), "learned: missing key(s) 'goal'")
    _refused(
        tmp_path,
        edit(lambda d: d["hyperparameters"].update(seed=3)),
        "hyperparameters: unexpected key(s) 'seed'",
    )
    _refused(
        tmp_path,
        edit(lambda d: d["hyperparameters"].update(alpha_z="25")),
        "hyperparameters.alpha_z must be a number",
    )
    _refused(
        tmp_path,
        edit(lambda d: d["hyperparameters"].update(n_basis=True)),
        "hyperparameters.n_basis must be an integer",
    )
    _refused(
        tmp_path,
        edit(lambda d: d["hyperparameters"].update(formulation="mine")),
        "hyperparameters.formulation must be one of",
    )
    _refused(
        tmp_path, edit(lambda d: d["hyperparameters"].update(ridge=-1.0)), "ridge must be >= 0"
    )
    _refused(
        tmp_path,
        edit(lambda d: d["learned"].update(goal=[1.0, 2.0, 3.0])),
        "learned.goal has shape (3,)",
    )
    _refused(
        tmp_path,
        edit(lambda d: d["learned"]["weights"].pop()),
        "learned.start has shape (2,)",
    )
    _refused(
        tmp_path,
        edit(lambda d: d["learned"]["weights"][0].pop()),
        "ragged",
    )
    _refused(
        tmp_path,
        edit(lambda d: d["learned"].update(centres=[[0.5]])),
        "learned.centres must hold numbers",
    )
    _refused(
        tmp_path, edit(lambda d: d["learned"].update(widths=[])), "learned.widths must not be empty"
    )
    _refused(
        tmp_path, edit(lambda d: d["learned"].update(duration=None)), "learned.duration must be"
    )
    _refused(
        tmp_path,
        edit(lambda d: d.update(model_type="os.system")),
        "unknown model_type 'os.system'",
    )


def test_nan_and_inf_are_refused(tmp_path, fitted):
    text = json.dumps(model_to_dict(fitted))
    first = str(fitted.weights_[0, 0].item())
    assert first in text
    _refused(tmp_path, None, "NaN is not allowed", raw=text.replace(first, "NaN", 1))
    _refused(tmp_path, None, "Infinity is not allowed", raw=text.replace(first, "-Infinity", 1))
    _refused(
        tmp_path,
        None,
        "learned.weights contains NaN or infinite",
        raw=text.replace(first, "1e999", 1),
    )
    broken = DiscreteDMP(20).fit(*_demo())
    broken.weights_ = broken.weights_.copy()
    broken.weights_[1, 3] = np.nan
    with pytest.raises(ValueError, match=r"learned\.weights contains NaN"):
        save_model(broken, tmp_path / "never.json")
    assert not (tmp_path / "never.json").exists()


def test_foreign_and_broken_json_is_refused(tmp_path, fitted):
    _refused(tmp_path, {"name": "package.json"}, "not a dmpkit model file")
    _refused(tmp_path, [1, 2, 3], "not a dmpkit model file")
    _refused(tmp_path, None, "the file is empty", raw="")
    message = _refused(tmp_path, None, "not valid JSON", raw='{"format": "dmpkit-model",\n  oops}')
    assert "line 2" in message
    text = json.dumps(model_to_dict(fitted))
    _refused(tmp_path, None, "key 'format' appears twice", raw='{"format": 1, ' + text[1:])


def test_loading_executes_nothing(tmp_path, fitted, monkeypatch):
    """A model file cannot name a class or module to import: only registered types load."""
    import builtins

    data = model_to_dict(fitted)
    data["model_type"] = "builtins.eval"
    real_import = builtins.__import__
    seen = []

    def spy(name, *args, **kwargs):
        seen.append(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", spy)
    with pytest.raises(FileFormatError, match="unknown model_type"):
        model_from_dict(data)
    assert not any("builtins" in name or "eval" in name for name in seen)


def test_unfitted_and_foreign_models_cannot_be_saved(tmp_path):
    with pytest.raises(ValueError, match="not fitted"):
        save_model(DiscreteDMP(), tmp_path / "m.json")
    with pytest.raises(TypeError, match="registered types"):
        save_model(object(), tmp_path / "m.json")


@dataclass
class _Toy:
    gain: float
    table_: np.ndarray | None = None
    extra: object = None


def test_registry_accepts_a_new_model_type(tmp_path):
    entry = ModelType(
        "Toy",
        _Toy,
        {"gain": Field("float", positive=True), "extra": Field("json", required=False)},
        {"table": Field("array", ("N", "M"))},
        lambda m: (
            {"gain": m.gain, "extra": {"a": [1, 2.5], "b": None}},
            {"table": m.table_.tolist()},
        ),
        lambda h, s: _Toy(h["gain"], s["table"], h.get("extra", "default")),
    )
    register_model_type(entry)
    try:
        toy = _Toy(2.5, np.arange(6.0).reshape(2, 3) / 7)
        path = save_model(toy, tmp_path / "toy.json")
        back = load_model(path)
        assert back.gain == 2.5 and np.array_equal(back.table_, toy.table_)
        assert back.extra == {"a": [1, 2.5], "b": None}
        # A key that is not required may be missing (an older file): the default applies.
        data = json.loads(path.read_text())
        del data["hyperparameters"]["extra"]
        assert model_from_dict(data).extra == "default"
        data["hyperparameters"]["extra"] = {"a": [1e999]}
        with pytest.raises(FileFormatError, match="extra contains a non-finite number"):
            model_from_dict(data)
        del data["hyperparameters"]["gain"]
        with pytest.raises(FileFormatError, match="missing key"):
            model_from_dict(data)
        with pytest.raises(ValueError, match="already registered"):
            register_model_type(ModelType("Toy", dict, {}, {}, lambda m: ({}, {}), lambda h, s: {}))
    finally:
        MODEL_TYPES.pop("Toy")


# ---------------------------------------------------------------------- DOF names


def test_dof_names_round_trip_through_fit_file_and_replay_csv(tmp_path):
    from dmpkit.cli import main
    from dmpkit.data.io import read_trajectory, write_trajectory

    t, y = _demo()
    model = DiscreteDMP(15).fit(t, y, names=["shoulder", "elbow"])
    assert model.dof_names_ == ["shoulder", "elbow"]
    loaded = load_model(save_model(model, tmp_path / "m.json"))
    assert loaded.dof_names_ == ["shoulder", "elbow"]
    assert DiscreteDMP(15).fit(t, y).dof_names_ == ["y0", "y1"]

    from dmpkit import Trajectory

    write_trajectory(tmp_path / "demo.csv", Trajectory(t, y), ["q0", "q1"])
    assert main(["fit", str(tmp_path / "demo.csv"), "-o", str(tmp_path / "q.json")]) == 0
    assert load_model(tmp_path / "q.json").dof_names_ == ["q0", "q1"]
    out = tmp_path / "replay.csv"
    assert main(["rollout", str(tmp_path / "q.json"), "--dt", "0.01", "-o", str(out)]) == 0
    replay, names = read_trajectory(out, return_names=True)
    assert names == ["q0", "q1"]
    np.testing.assert_array_equal(replay.y, load_model(tmp_path / "q.json").rollout(dt=0.01).y)


def test_bad_dof_names_are_refused():
    t, y = _demo()
    with pytest.raises(ValueError, match=r"names must hold one name per DOF \(2\), got 3"):
        DiscreteDMP(10).fit(t, y, names=["a", "b", "c"])
    with pytest.raises(ValueError, match="names must be distinct; repeated: a"):
        DiscreteDMP(10).fit(t, y, names=["a", "a"])
    with pytest.raises(ValueError, match="must not contain commas"):
        DiscreteDMP(10).fit(t, y, names=["a,b", "c"])
    with pytest.raises(TypeError, match="names must be a sequence of strings"):
        DiscreteDMP(10).fit(t, y, names="ab")


def test_dof_names_in_the_file_are_checked(tmp_path, fitted):
    good = model_to_dict(fitted)
    for names, fragment in (
        (["a"], "dof_names must hold one name per DOF (2), got 1"),
        (["a", "a"], "dof_names must be distinct"),
        (["a", 3], "dof_names must be non-empty strings, got 3"),
        ("ab", "dof_names must be a sequence of strings"),
    ):
        data = copy.deepcopy(good)
        data["dof_names"] = names
        _refused(tmp_path, data, fragment)
    data = copy.deepcopy(good)
    del data["dof_names"]
    _refused(tmp_path, data, "missing key(s) 'dof_names'")
    data = copy.deepcopy(good)
    data["dof_names"] = None
    path = tmp_path / "nameless.json"
    path.write_text(json.dumps(data))
    assert not hasattr(load_model(path), "dof_names_")


def _schema_1(data):
    old = copy.deepcopy(data)
    old["schema_version"] = 1
    del old["dof_names"]
    return old


def test_files_of_schema_1_still_load_and_replay_the_same(tmp_path, fitted):
    path = tmp_path / "v1.json"
    path.write_text(json.dumps(_schema_1(model_to_dict(fitted))))
    loaded = load_model(path)
    assert loaded.dof_names_ == ["y0", "y1"]
    assert loaded.rollout() == fitted.rollout()
    # Saving again writes the current schema.
    assert model_to_dict(loaded)["schema_version"] == SCHEMA_VERSION == 2


def test_malformed_schema_1_files_are_refused(tmp_path, fitted):
    old = _schema_1(model_to_dict(fitted))
    with_names = copy.deepcopy(old)
    with_names["dof_names"] = ["a", "b"]
    _refused(tmp_path, with_names, "schema_version 1 has no 'dof_names'")
    missing = copy.deepcopy(old)
    del missing["learned"]["weights"]
    _refused(tmp_path, missing, "learned: missing key(s) 'weights'")
    _refused(tmp_path, dict(old, schema_version=0), "reads versions 1, 2")
