"""Every model type a model file can hold, and the registry :mod:`dmpkit.data.modelfile` reads.

A model type says how one fitted model class is written to a model file and built back from one:
the expected entries of its ``hyperparameters`` and ``learned`` sections (each a :class:`Field`)
and a pair of functions ``encode(model) -> (hyperparameters, learned)`` and
``decode(hyperparameters, learned) -> model``.

This module sits in the io layer, above the primitives it describes: it imports them, they never
import it. The built-in types (:class:`~dmpkit.primitives.discrete.DiscreteDMP`,
:class:`~dmpkit.primitives.rhythmic_dmp.RhythmicDMP`,
:class:`~dmpkit.primitives.cartesian_discrete.CartesianDMP`,
:class:`~dmpkit.primitives.cartesian_periodic.PeriodicCartesianDMP`,
:class:`~dmpkit.primitives.probabilistic.promp.ProMP` and
:class:`~dmpkit.primitives.probabilistic.prodmp.ProDMP`) are registered when it is imported;
other classes plug in with :func:`register_model_type`.

Gains a model derives from others (``beta_z``, ``alpha_phase``, ``alpha_goal``, the rhythmic
kernel ``width``) are written resolved, so a file replays the same even if a later version
changes a default.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from dmpkit._validation import choice
from dmpkit.data.differentiation import METHODS
from dmpkit.learning.lwr import LEARNERS as DISCRETE_LEARNERS
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP
from dmpkit.primitives.cartesian_scaling import SCALINGS
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.primitives.discrete_transport import transport_weights
from dmpkit.primitives.formulations import FORMULATIONS, get_formulation
from dmpkit.primitives.probabilistic.prodmp import LINEAR_FORMULATIONS, ProDMP
from dmpkit.primitives.probabilistic.promp import ProMP
from dmpkit.primitives.rhythmic_dmp import AMPLITUDES, BASELINES, RhythmicDMP, width_scale_of
from dmpkit.primitives.rhythmic_dmp import LEARNERS as RHYTHMIC_LEARNERS


@dataclass(frozen=True)
class Field:
    """The expected type of one entry of a model file section.

    ``kind`` is ``"float"``, ``"int"``, ``"bool"``, ``"str"``, ``"array"`` or ``"json"`` (any
    plain JSON value with finite numbers, kept as read). An array's ``shape`` names its
    dimensions symbolically (e.g. ``("D", "K")``); every use of a name must have one length across
    the file. ``options`` restricts a string; ``positive`` requires values > 0, ``nonnegative``
    values >= 0. A key that is not ``required`` may be absent (the decoder then uses its default).
    """

    kind: str
    shape: tuple[str, ...] = ()
    options: tuple[str, ...] = ()
    positive: bool = False
    required: bool = True
    nonnegative: bool = False


@dataclass(frozen=True)
class ModelType:
    """How one model class is written to and read from a model file.

    ``encode(model)`` returns ``(hyperparameters, learned)`` as plain dicts of Python floats, ints,
    strings and nested lists; ``decode(hyperparameters, learned)`` builds a fitted model from
    checked values (arrays as float64 ``numpy`` arrays).
    """

    name: str
    cls: type
    hyperparameters: dict[str, Field]
    learned: dict[str, Field]
    encode: Callable[[Any], tuple[dict, dict]]
    decode: Callable[[dict, dict], Any]


MODEL_TYPES: dict[str, ModelType] = {}
"""The registered model types by name (the ``model_type`` entry of a file)."""


def register_model_type(model_type: ModelType) -> None:
    """Make a model class savable and loadable under ``model_type.name``.

    Parameters
    ----------
    model_type : ModelType
        The class, its file sections and its encoder and decoder.

    Raises
    ------
    ValueError
        Another model type is already registered under the same name.
    """
    if not isinstance(model_type, ModelType):
        raise TypeError(f"model_type must be a ModelType, got {type(model_type).__name__}")
    if model_type.name in MODEL_TYPES and MODEL_TYPES[model_type.name] != model_type:
        raise ValueError(f"model_type {model_type.name!r} is already registered")
    MODEL_TYPES[model_type.name] = model_type


def _plain(value: Any) -> Any:
    """Return a hyperparameter value as plain JSON data (arrays to nested lists)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _floats(values: Any) -> list:
    """Return an array-like as nested lists of Python floats."""
    return np.asarray(values, float).tolist()


_POSITIVE = Field("float", positive=True)


# ---------------------------------------------------------------------- DiscreteDMP

# Every constructor argument is a hyperparameter of the file. Arguments newer than this table
# (e.g. a learner's options) are written as plain JSON values and may be absent from older files,
# in which case the constructor's default applies.
_DISCRETE_KNOWN = {
    "n_basis": Field("int", positive=True),
    "formulation": Field("str", options=FORMULATIONS),
    "learner": Field("str", options=DISCRETE_LEARNERS),
    "alpha_z": _POSITIVE,
    "beta_z": _POSITIVE,
    "alpha_phase": _POSITIVE,
    "alpha_goal": _POSITIVE,
    "width_scale": _POSITIVE,
    "ridge": Field("float"),
    "convergence": _POSITIVE,
    "differentiation": Field("str", options=METHODS),
    "hold_kernel": Field("bool", required=False),
}
_DISCRETE_NAMES = tuple(
    p for p in inspect.signature(DiscreteDMP.__init__).parameters if p != "self"
)
_DISCRETE_STATE = ("centres", "widths", "weights", "start", "goal", "start_velocity")


def _encode_discrete(model: DiscreteDMP) -> tuple[dict, dict]:
    """Write a fitted :class:`DiscreteDMP` (its derived gains resolved)."""
    h, state = _discrete_sections(model)
    config = model.config
    if get_formulation(config.formulation).transport:
        # Derived from the kernels and gains (a fit of its own), written for readers that replay
        # the file without dmpkit, e.g. the C++ runner; loading recomputes it.
        state["transport"] = _floats(transport_weights(
            config.phase_system, config.alpha_z, config.beta_z, config.convergence,
            model.centres_, model.widths_,
        ))
    return h, state


def _discrete_sections(model: DiscreteDMP) -> tuple[dict, dict]:
    """Return the file sections of a fitted :class:`DiscreteDMP`, less the transport term.

    What ``dmpkit info`` prints: the transport term is a fit of its own (compiled kernels).
    """
    if not hasattr(model, "weights_"):
        raise ValueError("model is not fitted yet: call fit before saving it")
    model.check_fitted()  # and not changed since (set_params of a replay hyperparameter)
    h = {name: _plain(getattr(model, name)) for name in _DISCRETE_NAMES}
    config = model.config
    for name in ("alpha_z", "beta_z", "alpha_phase", "alpha_goal", "width_scale", "ridge",
                 "convergence"):
        h[name] = float(getattr(config, name))
    # attractor_time is written into the resolved gains above (alpha_z, beta_z), not twice.
    h["attractor_time"] = None
    if model.learner != "rfwr":  # fewer kernels where the samples determine fewer
        h["n_basis"] = model.n_basis_
    state = {name: _floats(getattr(model, name + "_")) for name in _DISCRETE_STATE}
    state["duration"] = float(model.duration_)
    if hasattr(model, "forcing_weight_"):
        state["forcing_weight"] = _floats(model.forcing_weight_)
    return h, state


def _decode_discrete(h: dict, state: dict) -> DiscreteDMP:
    """Build a fitted :class:`DiscreteDMP` from checked file sections."""
    options = {k: v for k, v in h.items() if k not in ("n_basis", "formulation")}
    # A file from before the hold kernel was fitted without one: refitting it gives its model.
    options.setdefault("hold_kernel", False)
    model = DiscreteDMP(h["n_basis"], h["formulation"], **options)
    # The model's own checks of its hyperparameters (ridge >= 0, convergence < 1, ...).
    _ = model.config
    if model.learner != "rfwr":  # RFWR grows its own fields; the other learners have n_basis
        held = model._has_hold_kernel()  # (the layout itself needs scipy's expm)
        expected = int(h["n_basis"]) + int(held)
        if state["weights"].shape[1] != expected:
            raise ValueError(
                f"weights must have {expected} columns (n_basis {h['n_basis']}"
                f"{' and the hold kernel' if held else ''}), got {state['weights'].shape[1]}"
            )
    for name in _DISCRETE_STATE:
        setattr(model, name + "_", state[name])
    model.duration_ = state["duration"]
    if "forcing_weight" in state:
        model.forcing_weight_ = state["forcing_weight"]
    return model


DISCRETE_TYPE = ModelType(
    "DiscreteDMP",
    DiscreteDMP,
    {name: _DISCRETE_KNOWN.get(name, Field("json", required=False)) for name in _DISCRETE_NAMES},
    {
        "centres": Field("array", ("K",)),
        "widths": Field("array", ("K",), positive=True),
        "weights": Field("array", ("D", "K")),
        "start": Field("array", ("D",)),
        "goal": Field("array", ("D",)),
        "start_velocity": Field("array", ("D",)),
        "duration": _POSITIVE,
        # Files from before it: the fit's forcing weight of each DOF is not known.
        "forcing_weight": Field("array", ("D",), required=False, nonnegative=True),
        # The minjerk formulation's transport weights, for readers without dmpkit (the C++
        # runner); files from before it lack them, and loading ignores them.
        "transport": Field("array", ("K",), required=False),
    },
    _encode_discrete,
    _decode_discrete,
)
"""How a fitted :class:`~dmpkit.primitives.discrete.DiscreteDMP` is written and read."""


# ---------------------------------------------------------------------- RhythmicDMP


def _encode_rhythmic(model: RhythmicDMP) -> tuple[dict, dict]:
    """Write a fitted :class:`RhythmicDMP` (``beta_z`` and the kernel ``width`` resolved).

    The file keeps the absolute von Mises width ``h`` under ``width`` (what replays the model,
    whatever the default scale), and the estimators under ``baseline`` and ``amplitude``.
    """
    model.check_fitted()
    config = model.config
    h = {
        "n_basis": int(model.n_basis),
        "alpha_z": config.alpha_z,
        "beta_z": config.beta_z,
        "width": config.width,
        "baseline": model.baseline_estimate,
        "amplitude": model.amplitude_estimate,
        "learner": model.learner,
        "ridge": float(model.ridge),
        "min_periodicity": float(model.min_periodicity),
        "differentiation": model.differentiation,
    }
    if model.frequency_ratios is not None:
        h["frequency_ratios"] = [int(m) for m in model.frequency_ratios]
    state = {
        "centres": _floats(model.centres_),
        "widths": _floats(model.widths_),
        "weights": _floats(model.weights_),
        "period": float(model.period_),
        "baseline": _floats(model.baseline_),
        "amplitude": _floats(model.amplitude_),
        "frequency_ratios": _floats(model.frequency_ratios_),
    }
    if np.isfinite(model.periodicity_):
        state["periodicity"] = float(model.periodicity_)
    return h, state


def _rhythmic_params(h: dict) -> dict:
    """Return the keywords of :class:`RhythmicDMP` for a file's hyperparameters.

    The file's absolute ``width`` becomes ``width_scale``; ``baseline`` and ``amplitude`` are the
    estimators ``baseline_estimate`` and ``amplitude_estimate``.
    """
    params = {k: v for k, v in h.items() if k not in ("width", "baseline", "amplitude")}
    params["width_scale"] = width_scale_of(int(h["n_basis"]), float(h["width"]))
    params["baseline_estimate"] = h["baseline"]
    params["amplitude_estimate"] = h["amplitude"]
    return params


def _decode_rhythmic(h: dict, state: dict) -> RhythmicDMP:
    """Build a fitted :class:`RhythmicDMP` from checked file sections."""
    model = RhythmicDMP(**_rhythmic_params(h))
    config = model.config
    ratios = state["frequency_ratios"]
    if np.any(ratios != np.round(ratios)):
        raise ValueError("frequency_ratios must be integers")
    model.centres_ = state["centres"]
    model.widths_ = state["widths"]
    model.weights_ = state["weights"]
    model.period_ = state["period"]
    model.baseline_ = state["baseline"]
    model.amplitude_ = state["amplitude"]
    model.frequency_ratios_ = ratios.astype(int)
    config.ratios_for(ratios.size)
    model.periodicity_ = state.get("periodicity", float("nan"))
    return model


RHYTHMIC_TYPE = ModelType(
    "RhythmicDMP",
    RhythmicDMP,
    {
        "n_basis": Field("int", positive=True),
        "alpha_z": _POSITIVE,
        "beta_z": _POSITIVE,
        "width": _POSITIVE,
        "frequency_ratios": Field("json", required=False),
        "baseline": Field("str", options=BASELINES),
        "amplitude": Field("str", options=AMPLITUDES),
        "learner": Field("str", options=RHYTHMIC_LEARNERS),
        "ridge": Field("float"),
        "min_periodicity": Field("float"),
        "differentiation": Field("str", options=METHODS),
    },
    {
        "centres": Field("array", ("K",)),
        "widths": Field("array", ("K",), positive=True),
        "weights": Field("array", ("D", "K")),
        "period": _POSITIVE,
        "baseline": Field("array", ("D",)),
        "amplitude": Field("array", ("D",), positive=True),
        "frequency_ratios": Field("array", ("D",), positive=True),
        "periodicity": Field("float", required=False),
    },
    _encode_rhythmic,
    _decode_rhythmic,
)
"""How a fitted :class:`~dmpkit.primitives.rhythmic_dmp.RhythmicDMP` is written and read."""


# ---------------------------------------------------------------------- pose DMPs

# A pose DMP is written as its inner DMP's entries (hyperparameters and learned arrays) plus the
# reference poses.
_POSE = ("start_position", "goal_position", "start_orientation", "goal_orientation",
         "start_rotation")


def _pose_fields(names) -> dict[str, Field]:
    return {name: Field("array", ("Q",) if "orientation" in name else ("P",)) for name in names}


def _six_rows(inner) -> None:
    if inner.weights_.shape[0] != 6:
        raise ValueError("weights must have 6 rows (position and rotation vector)")


def _encode_cartesian(model: CartesianDMP) -> tuple[dict, dict]:
    """Write a fitted :class:`CartesianDMP`: its inner DMP, the scaling and the poses."""
    model.check_fitted()
    h, state = _encode_discrete(model.dmp_)
    h.pop("attractor_time")  # not a hyperparameter of the pose DMP
    h["scaling"] = choice(model.scaling, "scaling", SCALINGS)
    state.update({name: _floats(getattr(model, name + "_")) for name in _POSE})
    return h, state


def _decode_cartesian(h: dict, state: dict) -> CartesianDMP:
    """Build a fitted :class:`CartesianDMP` from checked file sections."""
    scaling = h.get("scaling", "none")
    h = {k: v for k, v in h.items() if k != "scaling"}
    inner = _decode_discrete(h, {k: v for k, v in state.items() if k not in _POSE})
    _six_rows(inner)
    options = {k: v for k, v in h.items() if k not in ("n_basis", "formulation")}
    options.setdefault("hold_kernel", inner.hold_kernel)
    model = CartesianDMP(h["n_basis"], h["formulation"], scaling=scaling, **options)
    model.dmp_ = inner
    for name in _POSE:
        value = state[name]
        if "orientation" in name:
            value = quat.unit_quaternions(value, name)
        setattr(model, name + "_", value)
    model.duration_ = float(inner.duration_)
    return model


def _encode_periodic(model: PeriodicCartesianDMP) -> tuple[dict, dict]:
    """Write a fitted :class:`PeriodicCartesianDMP`: its inner DMP and the rest orientation."""
    model.check_fitted()
    h, state = _encode_rhythmic(model.dmp_)
    state["rest_orientation"] = _floats(model.rest_orientation_)
    return h, state


def _decode_periodic(h: dict, state: dict) -> PeriodicCartesianDMP:
    """Build a fitted :class:`PeriodicCartesianDMP` from checked file sections."""
    inner = _decode_rhythmic(h, {k: v for k, v in state.items() if k != "rest_orientation"})
    _six_rows(inner)
    params = _rhythmic_params(h)
    model = PeriodicCartesianDMP(params.pop("n_basis"), **params)
    model.dmp_ = inner
    model.rest_position_ = inner.baseline_[:3].copy()
    model.rest_orientation_ = quat.unit_quaternions(state["rest_orientation"], "rest_orientation")
    model.period_ = float(inner.period_)
    return model


CARTESIAN_TYPE = ModelType(
    "CartesianDMP",
    CartesianDMP,
    {**DISCRETE_TYPE.hyperparameters, "scaling": Field("str", options=SCALINGS, required=False)},
    {**DISCRETE_TYPE.learned, **_pose_fields(_POSE)},
    _encode_cartesian,
    _decode_cartesian,
)
"""How a fitted :class:`~dmpkit.primitives.cartesian_discrete.CartesianDMP` is written and read."""

PERIODIC_CARTESIAN_TYPE = ModelType(
    "PeriodicCartesianDMP",
    PeriodicCartesianDMP,
    RHYTHMIC_TYPE.hyperparameters,
    {**RHYTHMIC_TYPE.learned, **_pose_fields(("rest_orientation",))},
    _encode_periodic,
    _decode_periodic,
)
"""How a fitted :class:`~dmpkit.primitives.cartesian_periodic.PeriodicCartesianDMP` is written and
read."""

# ---------------------------------------------------------------------- ProMP and ProDMP

_NONNEGATIVE = Field("float", nonnegative=True)


def _covariance(value: np.ndarray, size: int, name: str) -> np.ndarray:
    """Check a weight covariance read from a file: (size, size), symmetric, not indefinite."""
    if value.shape != (size, size):
        raise ValueError(f"{name} must have shape ({size}, {size}) (D K + extra), got "
                         f"{value.shape}")
    if not np.array_equal(value, value.T):
        raise ValueError(f"{name} must be symmetric")
    lowest = float(np.linalg.eigvalsh(value).min())
    if lowest < -1e-9 * max(float(np.abs(np.diag(value)).max()), 1e-300):
        raise ValueError(f"{name} must be positive semi-definite (an eigenvalue is {lowest:g})")
    return value


def _check_nonnegative(h: dict) -> None:
    for name in ("ridge", "covariance_ridge"):
        if h[name] < 0:
            raise ValueError(f"{name} must be >= 0, got {h[name]!r}")


def _encode_promp(model: ProMP) -> tuple[dict, dict]:
    """Write a fitted :class:`ProMP`: its mean weights and their full covariance."""
    model.check_fitted()
    h = {
        "n_basis": int(model.n_basis),
        "width_scale": float(model.width_scale),
        "ridge": float(model.ridge),
        "covariance_ridge": float(model.covariance_ridge),
    }
    state = {
        "centres": _floats(model.centres_),
        "widths": _floats(model.widths_),
        "weights": _floats(model.weights_),
        "weight_covariance": _floats(model.weight_covariance_),
        "duration": float(model.duration_),
        "n_demos": int(model.n_demos_),
    }
    return h, state


def _decode_promp(h: dict, state: dict) -> ProMP:
    """Build a fitted :class:`ProMP` from checked file sections."""
    _check_nonnegative(h)
    model = ProMP(h["n_basis"], width_scale=h["width_scale"], ridge=h["ridge"],
                  covariance_ridge=h["covariance_ridge"])
    model.centres_, model.widths_ = state["centres"], state["widths"]
    model.weights_ = state["weights"]
    model.weight_covariance_ = _covariance(
        state["weight_covariance"], model.weights_.size, "weight_covariance"
    )
    model.duration_ = state["duration"]
    model.n_demos_ = state["n_demos"]
    return model


PROMP_TYPE = ModelType(
    "ProMP",
    ProMP,
    {
        "n_basis": Field("int", positive=True),
        "width_scale": _POSITIVE,
        "ridge": _NONNEGATIVE,
        "covariance_ridge": _NONNEGATIVE,
    },
    {
        "centres": Field("array", ("K",)),
        "widths": Field("array", ("K",), positive=True),
        "weights": Field("array", ("D", "K")),
        "weight_covariance": Field("array", ("P", "P")),
        "duration": _POSITIVE,
        "n_demos": Field("int", positive=True),
    },
    _encode_promp,
    _decode_promp,
)
"""How a fitted :class:`~dmpkit.primitives.probabilistic.promp.ProMP` is written and read."""

_PRODMP_HYPER = ("n_basis", "formulation", "alpha_z", "width_scale", "ridge", "hold",
                 "covariance_ridge")


def _encode_prodmp(model: ProDMP) -> tuple[dict, dict]:
    """Write a fitted :class:`ProDMP`: the mean DMP's state and the covariance of (w, g)."""
    model.check_fitted()
    h = {name: _plain(getattr(model, name)) for name in _PRODMP_HYPER}
    for name in _PRODMP_HYPER[2:]:
        h[name] = float(h[name])
    state = {
        name: _floats(getattr(model, name + "_"))
        for name in ("centres", "widths", "weights", "goal", "start", "start_velocity",
                     "covariance")
    }
    state["duration"] = float(model.duration_)
    state["n_demos"] = int(model.n_demos_)
    return h, state


def _decode_prodmp(h: dict, state: dict) -> ProDMP:
    """Build a fitted :class:`ProDMP` from checked file sections."""
    _check_nonnegative(h)
    model = ProDMP(h["n_basis"], h["formulation"],
                   **{k: h[k] for k in _PRODMP_HYPER[2:]})
    # The DMP's own checks of its hyperparameters.
    _ = model._dmp_template().config
    for name in ("centres", "widths", "weights", "goal", "start", "start_velocity"):
        setattr(model, name + "_", state[name])
    size = model.weights_.size + model.goal_.size
    model.covariance_ = _covariance(state["covariance"], size, "covariance")
    model.duration_ = state["duration"]
    model.n_demos_ = state["n_demos"]
    return model


PRODMP_TYPE = ModelType(
    "ProDMP",
    ProDMP,
    {
        "n_basis": Field("int", positive=True),
        "formulation": Field("str", options=LINEAR_FORMULATIONS),
        "alpha_z": _POSITIVE,
        "width_scale": _POSITIVE,
        "ridge": _NONNEGATIVE,
        "hold": _NONNEGATIVE,
        "covariance_ridge": _NONNEGATIVE,
    },
    {
        "centres": Field("array", ("K",)),
        "widths": Field("array", ("K",), positive=True),
        "weights": Field("array", ("D", "K")),
        "goal": Field("array", ("D",)),
        "start": Field("array", ("D",)),
        "start_velocity": Field("array", ("D",)),
        "covariance": Field("array", ("P", "P")),
        "duration": _POSITIVE,
        "n_demos": Field("int", positive=True),
    },
    _encode_prodmp,
    _decode_prodmp,
)
"""How a fitted :class:`~dmpkit.primitives.probabilistic.prodmp.ProDMP` is written and read."""

BUILTIN_TYPES = (
    DISCRETE_TYPE, RHYTHMIC_TYPE, CARTESIAN_TYPE, PERIODIC_CARTESIAN_TYPE, PROMP_TYPE, PRODMP_TYPE,
)
"""The model types dmpkit registers itself, in the order they are registered."""

for _entry in BUILTIN_TYPES:
    register_model_type(_entry)
del _entry
