"""Learned models in JSON files: save, load, and a registry of model types.

A model file is plain data::

    {
      "format": "dmpkit-model",
      "schema_version": 2,
      "model_type": "DiscreteDMP",
      "dmpkit_version": "0.1.0",
      "dof_names": ["q0", "q1"],
      "hyperparameters": {"n_basis": 50, "formulation": "hoffmann2009", "alpha_z": 25.0, ...},
      "learned": {"centres": [...], "widths": [...], "weights": [[...], ...],
                  "start": [...], "goal": [...], "start_velocity": [...], "duration": 1.0}
    }

Gains that a model derives from others (``beta_z``, ``alpha_phase``, ``alpha_goal``) are written
resolved, so a file replays the same even if a later version changes a default. Floats are
written by :mod:`json`, which uses ``repr``: every double reads back bit for bit, so a loaded model
replays exactly the trajectory of the saved one.

``dof_names`` (schema 2) holds one name per DOF (from a CSV header or ``fit(..., names=...)``),
or ``null`` for a model without names; replays written by the command line use them as their
columns. Files of schema 1, which had no names, still load (their DOF get the default names).

Loading is strict and executes nothing: the file must be JSON, carry ``"format": "dmpkit-model"``
and a known schema version, name a registered model type, and hold exactly the expected keys with
the expected types and shapes; NaN and infinite numbers are refused. The class that is built is
looked up in :data:`MODEL_TYPES`, never imported by a name found in the file.

The model types themselves (every built-in one, the :class:`Field` and :class:`ModelType`
schema and the registry) live in :mod:`dmpkit.data.modeltypes`, which this module imports, so
every built-in type is known as soon as this module is. Other model types plug in with
:func:`register_model_type`, describing their sections with :class:`Field` so the same checks
apply.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from dmpkit._estimator import check_dof_names, default_dof_names
from dmpkit.data.io import FileFormatError, atomic_write, read_text
from dmpkit.data.jsonfile import check_keys, is_json_number, json_floats, parse_json, short_repr
from dmpkit.data.modeltypes import MODEL_TYPES, Field, ModelType, register_model_type

__all__ = [
    "FORMAT",
    "MODEL_TYPES",
    "READABLE_VERSIONS",
    "SCHEMA_VERSION",
    "Field",
    "ModelType",
    "load_model",
    "model_from_dict",
    "model_to_dict",
    "register_model_type",
    "save_model",
]

FORMAT = "dmpkit-model"
SCHEMA_VERSION = 2
READABLE_VERSIONS = (1, 2)
TOP_KEYS_V1 = (
    "format",
    "schema_version",
    "model_type",
    "dmpkit_version",
    "hyperparameters",
    "learned",
)
TOP_KEYS = (*TOP_KEYS_V1[:4], "dof_names", *TOP_KEYS_V1[4:])


def _model_type_of(model: Any) -> ModelType:
    for entry in MODEL_TYPES.values():
        if type(model) is entry.cls:
            return entry
    known = ", ".join(sorted(MODEL_TYPES))
    raise TypeError(
        f"model must be one of the registered types ({known}), got {type(model).__name__}"
    )


# ---------------------------------------------------------------------- dict <-> model


def model_to_dict(model: Any) -> dict:
    """Return the JSON-ready dict of a fitted model (see the module docstring)."""
    from dmpkit._version import __version__  # here: reading a file needs no package metadata

    entry = _model_type_of(model)
    hyper, learned = entry.encode(model)
    names = getattr(model, "dof_names_", None)
    data = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "model_type": entry.name,
        "dmpkit_version": __version__,
        "dof_names": None if names is None else [str(n) for n in names],
        "hyperparameters": hyper,
        "learned": learned,
    }
    # Check what we write with the reader's rules, so no file is written that cannot be loaded.
    _check_document(data, "model")
    return data


def model_from_dict(data: Any, source: str = "model") -> Any:
    """Build a fitted model from a dict made by :func:`model_to_dict` (checked strictly).

    ``source`` names the origin in error messages (:func:`load_model` passes the file name).
    Raises :class:`~dmpkit.data.io.FileFormatError` (a ``ValueError``).
    """
    return _from_dict(data, source, _check_replay)


def _from_dict(data: Any, source: str, check) -> Any:
    entry, hyper, learned = _check_document(data, source)
    try:
        model = entry.decode(hyper, learned)
        check(model)
    except (TypeError, ValueError) as exc:
        raise FileFormatError(source, f"invalid {entry.name}: {exc}") from None
    names = data.get("dof_names")
    if names is None and data["schema_version"] == 1 and hasattr(model, "weights_"):
        names = default_dof_names(len(np.atleast_2d(model.weights_)))
    if names is not None:
        model.dof_names_ = names
    return model


def _check_forcing(model: Any) -> None:
    """Check a decoded discrete model's forcing term on the coarse grid with plain numpy.

    The check of ``dmpkit info``, which replays nothing (every load has checked that the file's
    numbers are finite): the forcing input ``u`` and its rate, evaluated by the uncompiled source
    of the replay's own kernel on 100 steps of the duration (the grid of :func:`_check_replay`),
    must be finite, refused with the replay's own messages. The transport term of the
    ``minjerk`` form (a property of the kernel layout, not of the file's weights) and the
    integration are left to the replay that
    :func:`load_model` runs. Other model types get :func:`_check_replay`.
    """
    from dmpkit.primitives.discrete import DiscreteDMP

    if type(model) is not DiscreteDMP:
        _check_replay(model)
        return
    from dmpkit.numerics.forcing import forcing
    from dmpkit.numerics.linear import _expm_stack
    from dmpkit.primitives.discrete_plan import _Plan
    from dmpkit.primitives.discrete_runner import _check_forcing as check_finite
    from dmpkit.primitives.formulations import get_formulation

    config = model.config
    plan = _Plan(
        form=get_formulation(config.formulation), system=config.phase_system,
        alpha_z=config.alpha_z, beta_z=config.beta_z, goal_gain=config.alpha_goal,
        convergence=config.convergence, centres=model.centres_, widths=model.widths_,
        weights=model.weights_,
    )
    tau = plan.tau_for(model.duration_)
    # The free-running phase at the grid's times, stepped exactly by the matrix exponential of
    # one step (the uncompiled source of the replay's kernel, so numba is not loaded).
    a, b = plan.system.matrices
    offset = -np.linalg.solve(a, b)
    step = getattr(_expm_stack, "py_func", _expm_stack)(
        np.ascontiguousarray(a[None] * (model.duration_ / 100.0 / tau))
    )[0]
    states = np.empty((101, offset.size))
    states[0] = plan.system.initial_state()
    for k in range(100):
        states[k + 1] = step @ (states[k] - offset) + offset
    rates = plan.system.rates(states, tau)
    goal, start = model.goal_, model.start_
    system = plan.system
    s, ds, gate, dgate = (
        np.ascontiguousarray(v)
        for v in (
            system.phase(states), system.phase(rates), system.gate(states), system.gate(rates)
        )
    )
    with np.errstate(all="ignore"):
        u, du = getattr(forcing, "py_func", forcing)(
            s, ds, gate, dgate, plan.centres, plan.widths, plan.weights,
            plan.amplitude(goal, start), goal - start, np.zeros(goal.size), plan.spring, 0.0,
        )
    check_finite(u, du, plan, goal, start)


def _check_replay(model: Any) -> None:
    """Replay a decoded model on a coarse grid (100 steps of its duration or period).

    Values that pass every check one by one but together give a non-finite movement (kernels so
    narrow that all vanish between their centres, weights near the largest double) are refused when
    the file is loaded, not in the middle of a later rollout.
    """
    if hasattr(model, "duration_") and hasattr(model, "rollout"):
        model.rollout(dt=model.duration_ / 100.0)
    elif hasattr(model, "period_") and hasattr(model, "frequency_ratios_"):
        model.rollout(dt=model.period_ / (100.0 * float(np.max(model.frequency_ratios_))))


def save_model(model: Any, path: str | os.PathLike) -> Path:
    """Write a fitted model to a JSON file and return its path."""
    data = model_to_dict(model)
    text = json.dumps(data, indent=1, allow_nan=False)
    # Complete or not at all: a failed write leaves the previous file as it was.
    return atomic_write(path, text + "\n")


def load_model(path: str | os.PathLike) -> Any:
    """Read a model written by :func:`save_model`.

    Raises
    ------
    FileFormatError
        The file is not JSON, not a dmpkit model, of an unknown schema version or model type, has
        a missing or extra key, a value of the wrong type or shape, or a NaN/infinite number.
    """
    return _load(path, _check_replay)


def _load(path: str | os.PathLike, check) -> Any:
    """Read a model file as :func:`load_model` does, the decoded model checked by ``check``."""
    path = Path(path)
    text = read_text(path)
    if not text.strip():
        raise FileFormatError(path, "the file is empty")
    try:
        data = parse_json(text)
    except json.JSONDecodeError as exc:
        raise FileFormatError(
            path, f"not valid JSON: {exc.msg} (column {exc.colno})", exc.lineno
        ) from None
    except RecursionError:
        raise FileFormatError(path, "not a model file: its JSON is nested too deeply") from None
    except ValueError as exc:
        raise FileFormatError(path, " ".join(str(exc).split())) from None
    return _from_dict(data, str(path), check)


# ---------------------------------------------------------------------- checks


def _check_document(data: Any, source: str) -> tuple[ModelType, dict, dict]:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise FileFormatError(
            source, f'not a dmpkit model file (expected a JSON object with "format": "{FORMAT}")'
        )
    version = data.get("schema_version")
    if type(version) is not int or version not in READABLE_VERSIONS:
        raise FileFormatError(
            source,
            f"unknown schema_version {version!r}; this dmpkit reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}",
        )
    if version == 1 and "dof_names" in data:
        raise FileFormatError(
            source, "schema_version 1 has no 'dof_names' (names came with version 2)"
        )
    _check_keys(data, TOP_KEYS_V1 if version == 1 else TOP_KEYS, "", source)
    name = data["model_type"]
    if not isinstance(name, str) or name not in MODEL_TYPES:
        raise FileFormatError(
            source, f"unknown model_type {name!r}; known: {', '.join(sorted(MODEL_TYPES))}"
        )
    if not isinstance(data["dmpkit_version"], str):
        raise FileFormatError(source, "dmpkit_version must be a string")
    entry = MODEL_TYPES[name]
    dims: dict[str, int] = {}
    hyper = _check_section(
        data["hyperparameters"], entry.hyperparameters, "hyperparameters", source, dims
    )
    learned = _check_section(data["learned"], entry.learned, "learned", source, dims)
    if data.get("dof_names") is not None:
        try:
            check_dof_names(data["dof_names"], _dof_count(data["dof_names"], dims), "dof_names")
        except (TypeError, ValueError) as exc:
            raise FileFormatError(source, str(exc)) from None
    return entry, hyper, learned


def _dof_count(names: Any, dims: dict[str, int]) -> int:
    """Return the number of DOF the file's arrays give (their ``D`` dimension), else the names'."""
    if "D" in dims:
        return dims["D"]
    return len(names) if isinstance(names, list) else 0


def _check_keys(section: Any, expected, where: str, source: str, optional=()) -> None:
    """Check keys with :func:`~dmpkit.data.jsonfile.check_keys`; raise :class:`FileFormatError`."""
    try:
        check_keys(section, expected, where, optional)
    except ValueError as exc:
        raise FileFormatError(source, str(exc)) from None


def _check_section(
    section: Any, spec: dict[str, Field], where: str, source: str, dims: dict[str, int]
) -> dict:
    optional = [k for k, f in spec.items() if not f.required]
    _check_keys(section, spec, where, source, optional)
    out = {}
    for key, field in spec.items():
        if key not in section:
            continue
        label = f"{where}.{key}"
        try:
            out[key] = _check_value(section[key], field, label, dims)
        except ValueError as exc:
            raise FileFormatError(source, str(exc)) from None
    return out


def _check_int(value: Any, field: Field, label: str, dims: dict[str, int]) -> int:
    """Check an integer field (no bool, no float), positive where required, within 2^53."""
    if type(value) is not int:
        raise ValueError(f"{label} must be an integer, got {short_repr(value)}")
    if field.positive and value <= 0:
        raise ValueError(f"{label} must be > 0, got {short_repr(value)}")
    if abs(value) > 2**53:
        raise ValueError(f"{label} is out of range, got {short_repr(value)}")
    return value


def _check_bool(value: Any, field: Field, label: str, dims: dict[str, int]) -> bool:
    """Check a JSON ``true`` or ``false``."""
    if type(value) is not bool:
        raise ValueError(f"{label} must be true or false, got {short_repr(value)}")
    return value


def _check_str(value: Any, field: Field, label: str, dims: dict[str, int]) -> str:
    """Check a string field, one of the field's options where it has them."""
    if not isinstance(value, str):
        raise ValueError(f"{label} must be a string, got {value!r}")
    if field.options and value not in field.options:
        raise ValueError(
            f"{label} must be one of {', '.join(map(repr, field.options))}, got {value!r}"
        )
    return value


def _check_float(value: Any, field: Field, label: str, dims: dict[str, int]) -> float:
    """Check a finite number, positive where required, and return it as a float."""
    if not is_json_number(value):
        raise ValueError(f"{label} must be a number, got {short_repr(value)}")
    try:
        value = float(value)
    except OverflowError:
        raise ValueError(f"{label} is too large for a float ({short_repr(value)})") from None
    if not math.isfinite(value):
        raise ValueError(f"{label} must be finite, got {value!r}")
    if field.positive and value <= 0:
        raise ValueError(f"{label} must be > 0, got {value!r}")
    return value


def _check_json(value: Any, field: Field, label: str, dims: dict[str, int]) -> Any:
    """Check plain JSON data (see :func:`_check_plain`)."""
    _check_plain(value, label)
    return value


def _check_array(value: Any, field: Field, label: str, dims: dict[str, int]) -> np.ndarray:
    """Check a finite array whose named axes agree with the other arrays' (``dims``)."""
    arr = json_floats(value, label, len(field.shape), finite=False)
    for axis, name in enumerate(field.shape):
        size = arr.shape[axis]
        if size == 0:
            raise ValueError(f"{label} must not be empty (shape {arr.shape})")
        if dims.setdefault(name, size) != size:
            raise ValueError(
                f"{label} has shape {arr.shape}: axis {axis} ({name}) should have length "
                f"{dims[name]} to match the other arrays"
            )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{label} contains NaN or infinite values")
    if field.positive and np.any(arr <= 0):
        raise ValueError(f"{label} must be > 0 everywhere")
    if field.nonnegative and np.any(arr < 0):
        raise ValueError(f"{label} must be >= 0 everywhere")
    return arr


_CHECKERS = {
    "int": _check_int,
    "bool": _check_bool,
    "str": _check_str,
    "float": _check_float,
    "json": _check_json,
    "array": _check_array,
}


def _check_value(value: Any, field: Field, label: str, dims: dict[str, int]) -> Any:
    """Check one value read from a model file against its field, by the field's kind."""
    checker = _CHECKERS.get(field.kind)
    if checker is None:
        raise ValueError(f"{label}: unknown field kind {field.kind!r}")
    return checker(value, field, label, dims)

MAX_DEPTH = 32
"""Deepest nesting of lists and objects accepted in a plain-JSON hyperparameter."""


def _check_plain(value: Any, label: str, depth: int = 0) -> None:
    """Plain JSON data: null, booleans, strings, finite numbers, lists and objects of these."""
    if depth > MAX_DEPTH:
        raise ValueError(f"{label} is nested more than {MAX_DEPTH} levels deep")
    if value is None or isinstance(value, (bool, str)):
        return
    if is_json_number(value):
        try:
            finite = math.isfinite(value)
        except OverflowError:
            raise ValueError(f"{label} contains a number too large for a float") from None
        if not finite:
            raise ValueError(f"{label} contains a non-finite number")
        return
    if isinstance(value, list):
        for item in value:
            _check_plain(item, label, depth + 1)
        return
    if isinstance(value, dict):
        for item in value.values():
            _check_plain(item, label, depth + 1)
        return
    raise ValueError(f"{label} holds an unsupported value {value!r}")
