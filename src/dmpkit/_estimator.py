"""The scikit-learn estimator conventions, shared by every learnable model of dmpkit.

A model's hyperparameters are the keyword arguments of its ``__init__``, stored unchanged under
the same names; :class:`ParamsMixin` reads them back from the signature. That is all
``sklearn.base.clone`` needs (``get_params`` / ``set_params``), so a model can be cloned, grid
searched or put in a pipeline when scikit-learn is installed, without dmpkit depending on it.
"""

from __future__ import annotations

import inspect
from typing import Any


class FittedMixin:
    """``check_fitted`` and ``n_dof_`` of a model whose fit sets its kernel weights ``weights_``."""

    _fit_hint = "call fit(t, y) before rollout"
    """What the error of an unfitted model tells the user to do."""

    _replay_params: tuple[str, ...] = ()
    """Hyperparameters the replay reads beside the learned weights: changing one of them with
    :meth:`ParamsMixin.set_params` after a fit leaves weights learned for other dynamics, so the
    model refuses to run until it is fitted again."""

    def check_fitted(self) -> None:
        """Raise ``ValueError`` unless the model has been fitted (or loaded from a file).

        Also when a hyperparameter of :attr:`_replay_params` was changed after the fit.
        """
        if not hasattr(self, "weights_"):
            raise ValueError(f"this {type(self).__name__} is not fitted yet: {self._fit_hint}")
        stale = self.__dict__.get("_stale_params")
        if stale:
            changes = ", ".join(f"{k} from {old!r} to {new!r}" for k, (old, new) in stale.items())
            raise ValueError(
                f"this {type(self).__name__} was fitted with other hyperparameters ({changes} "
                "since): its weights belong to the old ones; call fit again"
            )

    def __setattr__(self, name: str, value: Any) -> None:
        """Set an attribute; new weights (a fit, a loaded file) make the model current again."""
        if name == "weights_":
            self.__dict__.pop("_stale_params", None)
        object.__setattr__(self, name, value)

    @property
    def n_dof_(self) -> int:
        """Number of degrees of freedom of the fitted model."""
        self.check_fitted()
        return int(self.weights_.shape[0])


class ParamsMixin:
    """``get_params``, ``set_params`` and a ``__repr__`` that lists the non-default parameters."""

    @classmethod
    def _param_names(cls) -> list[str]:
        signature = inspect.signature(cls.__init__)
        names = []
        for name, parameter in signature.parameters.items():
            if name == "self":
                continue
            if parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD):
                raise TypeError(f"{cls.__name__}.__init__ must name every hyperparameter")
            names.append(name)
        return names

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """Return the hyperparameters, as given to ``__init__`` (or :meth:`set_params`).

        Parameters
        ----------
        deep : bool
            Also list the parameters of hyperparameters that are themselves estimators, as
            ``name__param``.
        """
        params = {}
        for name in self._param_names():
            value = getattr(self, name)
            if deep and hasattr(value, "get_params") and not isinstance(value, type):
                params.update((f"{name}__{k}", v) for k, v in value.get_params().items())
            params[name] = value
        return params

    def set_params(self, **params: Any):
        """Set hyperparameters by name (``name__param`` reaches into a nested estimator).

        Returns ``self``. Learned state (attributes ending in ``_``) is kept until the next
        ``fit``, as in scikit-learn; an unknown name raises ``ValueError``. A fitted model whose
        replay reads a changed hyperparameter (``_replay_params``, e.g. a DMP's formulation)
        refuses to run until it is fitted again: its weights were learned for the old value, and
        scikit-learn's convention is that only ``fit`` changes learned state, so neither a silent
        refit nor a replay of mismatched weights is done here.
        """
        replay = getattr(self, "_replay_params", ())
        fitted = "weights_" in self.__dict__
        valid = self._param_names()
        nested: dict[str, dict[str, Any]] = {}
        for key, value in params.items():
            name, _, sub = key.partition("__")
            if name not in valid:
                raise ValueError(
                    f"{type(self).__name__} has no parameter {name!r}; valid parameters are "
                    f"{', '.join(valid)}"
                )
            if sub:
                nested.setdefault(name, {})[sub] = value
            else:
                old = getattr(self, name)
                if fitted and name in replay and not _same(value, old):
                    stale = self.__dict__.setdefault("_stale_params", {})
                    first = stale.get(name, (old, None))[0]
                    if _same(value, first):
                        stale.pop(name)  # changed back: the weights belong to it again
                    else:
                        stale[name] = (first, value)
                setattr(self, name, value)
        for name, sub_params in nested.items():
            getattr(self, name).set_params(**sub_params)
        return self

    def __repr__(self) -> str:
        signature = inspect.signature(type(self).__init__)
        shown = []
        for name in self._param_names():
            value = getattr(self, name)
            default = signature.parameters[name].default
            if default is not inspect.Parameter.empty and _same(value, default):
                continue
            shown.append(f"{name}={value!r}")
        return f"{type(self).__name__}({', '.join(shown)})"


def _same(value: Any, default: Any) -> bool:
    """Whether a parameter still has its default (arrays compare by content)."""
    if value is default:
        return True
    try:
        return bool(type(value) is type(default) and value == default)
    except (TypeError, ValueError):
        return False


_NAME_FORBIDDEN = ',"\n\r#'


def check_dof_names(names: Any, n_dof: int, argument: str = "names") -> list[str]:
    """Validate one name per DOF: distinct non-empty strings that a CSV header can carry.

    Raises ``ValueError`` naming ``argument`` when the count differs from ``n_dof``, a name is
    empty, has spaces at its ends or one of ``, " # newline``, or two names are equal.
    """
    if isinstance(names, (str, bytes)) or not hasattr(names, "__len__"):
        raise TypeError(f"{argument} must be a sequence of strings, got {type(names).__name__}")
    names = list(names)
    if len(names) != n_dof:
        raise ValueError(
            f"{argument} must hold one name per DOF ({n_dof}), got {len(names)}: {names}"
        )
    for name in names:
        if not isinstance(name, str) or not name.strip():
            raise ValueError(f"{argument} must be non-empty strings, got {name!r}")
        if name != name.strip() or any(c in name for c in _NAME_FORBIDDEN):
            raise ValueError(
                f"{argument} must not contain commas, quotes, '#', line breaks or spaces at the "
                f"ends, got {name!r}"
            )
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"{argument} must be distinct; repeated: {', '.join(duplicates)}")
    return names


def default_dof_names(n_dof: int) -> list[str]:
    """Return the names used when none are given: ``y0, y1, ...``."""
    return [f"y{j}" for j in range(n_dof)]
