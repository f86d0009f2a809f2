"""Policy search over a primitive's parameters: PI^BB and CMA-ES behind one interface.

PI^BB is the method of Stulp and Sigaud [1]_, CMA-ES that of Hansen and Ostermeier [2]_.

Both methods keep a Gaussian search distribution over the parameter vector ``theta`` of
:class:`~dmpkit.policy.parameters.PolicyParameters`. An *update* draws ``n_samples`` vectors,
rolls them out (on any backend of :mod:`dmpkit.policy.backends`) together with one evaluation
rollout of the current mean, and moves the distribution towards the cheap samples. The history
keeps, per update, the distribution, the samples, their costs and the mean's cost (the learning
curve); a search saves its whole state to JSON and resumes from it.

References
----------
.. [1] F. Stulp and O. Sigaud, "Path integral policy improvement with covariance matrix
   adaptation," in *Proceedings of the 29th International Conference on Machine Learning*
   (ICML), 2012.
.. [2] N. Hansen and A. Ostermeier, "Completely derandomized self-adaptation in evolution
   strategies," *Evolutionary Computation* 9(2), 2001, pp. 159-195.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dmpkit._validation import positive_float, positive_int
from dmpkit._version import __version__
from dmpkit.data.io import atomic_write, read_text
from dmpkit.data.jsonfile import check_keys, json_floats, parse_json
from dmpkit.data.modelfile import model_from_dict, model_to_dict
from dmpkit.policy.backends import (
    Backend,
    Evaluator,
    SerialBackend,
    rollout_seed,
    sample_rng,
)
from dmpkit.policy.parameters import PolicyParameters
from dmpkit.policy.pibb import COVARIANCE_UPDATES, pibb_update

FORMAT = "dmpkit-policy-search"
SCHEMA_VERSION = 1
MAX_FULL_COVARIANCE = 64
"""Above this many parameters the history keeps only the covariance's diagonal."""


@dataclass(frozen=True)
class UpdateRecord:
    """What one update saw and did.

    Attributes
    ----------
    update : int
        Index of the update (0 for the first).
    mean, covariance : arrays
        The search distribution the samples were drawn from (the covariance as a matrix, or
        its diagonal when there are more than :data:`MAX_FULL_COVARIANCE` parameters).
    samples : array (N, P)
        The rolled-out parameter vectors.
    costs : array (N, C)
        Their costs: column 0 the total, the others the cost function's components.
    mean_cost : array (C,)
        The cost of the distribution's mean (the learning curve's point of this update).
    """

    update: int
    mean: np.ndarray
    covariance: np.ndarray
    samples: np.ndarray
    costs: np.ndarray
    mean_cost: np.ndarray

    def to_json(self) -> dict:
        """Plain JSON data."""
        return {
            "update": self.update,
            "mean": self.mean.tolist(),
            "covariance": self.covariance.tolist(),
            "samples": self.samples.tolist(),
            "costs": self.costs.tolist(),
            "mean_cost": self.mean_cost.tolist(),
        }

    @classmethod
    def from_json(cls, data: Any, where: str) -> UpdateRecord:
        """Read a record written by :meth:`to_json`, checking every field."""
        check_keys(data, ("update", "mean", "covariance", "samples", "costs", "mean_cost"), where)
        return cls(
            int(data["update"]),
            json_floats(data["mean"], f"{where}.mean", 1),
            json_floats(data["covariance"], f"{where}.covariance", (1, 2)),
            json_floats(data["samples"], f"{where}.samples", 2),
            json_floats(data["costs"], f"{where}.costs", 2),
            json_floats(data["mean_cost"], f"{where}.mean_cost", 1),
        )


class PolicySearch:
    """Common machinery of :class:`PIBB` and :class:`CMAES` (not used directly)."""

    method = ""

    def __init__(
        self,
        parameters: PolicyParameters,
        *,
        covariance: float | np.ndarray = 1.0,
        n_samples: int = 10,
        seed: int = 0,
    ) -> None:
        if not isinstance(parameters, PolicyParameters):
            raise TypeError(
                f"parameters must be a PolicyParameters, got {type(parameters).__name__}"
            )
        self.parameters = parameters
        self.n_samples = positive_int(n_samples, "n_samples", minimum=2)
        self.seed = positive_int(seed, "seed", minimum=0)
        self.initial_covariance = as_covariance(covariance, parameters.size)
        self.mean = parameters.initial.copy()
        self.covariance = self.initial_covariance.copy()
        self.history: list[UpdateRecord] = []
        self.final_mean_cost: np.ndarray | None = None

    # -------------------------------------------------------------- what subclasses provide
    def _ask(self, update: int) -> np.ndarray:
        raise NotImplementedError

    def _tell(self, samples: np.ndarray, costs: np.ndarray) -> None:
        raise NotImplementedError

    def settings(self) -> dict:
        """Return the method's settings as JSON data (with which :meth:`load` rebuilds it)."""
        raise NotImplementedError

    # -------------------------------------------------------------- the loop
    @property
    def n_updates(self) -> int:
        """Updates done so far."""
        return len(self.history)

    def run(
        self,
        cost: Callable[..., Any],
        n_updates: int,
        *,
        backend: Backend | None = None,
        callback: Callable[[PolicySearch, UpdateRecord], None] | None = None,
    ) -> PolicySearch:
        """Do ``n_updates`` more updates with the cost function ``cost``.

        Parameters
        ----------
        cost : callable
            ``cost(model)`` or ``cost(model, seed)`` -> a number, or a sequence whose first
            entry is the total cost (see :class:`~dmpkit.policy.backends.Evaluator`).
        n_updates : int
            How many updates to add to the history.
        backend : Backend, optional
            Where rollouts run (default: in this process).
        callback : callable, optional
            Called as ``callback(search, record)`` after every update (e.g. to save the state).

        Returns
        -------
        PolicySearch
            ``self``, for chaining.

        Raises
        ------
        ValueError
            If a rollout's cost is not finite: the update is not applied.
        """
        n_updates = positive_int(n_updates, "n_updates", minimum=0)
        evaluator = Evaluator.make(cost, self.parameters)
        backend = SerialBackend() if backend is None else backend
        for _ in range(n_updates):
            u = self.n_updates
            samples = self._ask(u)
            jobs = [(s, rollout_seed(self.seed, u, k)) for k, s in enumerate(samples)]
            jobs.append((self.mean.copy(), rollout_seed(self.seed, u, self.n_samples)))
            results = backend.run(evaluator, jobs)
            costs = _stack(results, f"update {u}")
            record = UpdateRecord(
                u, self.mean.copy(), _recorded(self.covariance), samples, costs[:-1], costs[-1]
            )
            self._tell(samples, costs[:-1, 0])
            self.history.append(record)
            if callback is not None:
                callback(self, record)
        final = backend.run(
            evaluator, [(self.mean.copy(), rollout_seed(self.seed, self.n_updates, 0))]
        )
        self.final_mean_cost = _stack(final, "final evaluation")[0]
        return self

    # -------------------------------------------------------------- results
    @property
    def learning_curve(self) -> np.ndarray:
        """Cost of the mean before each update and after the last, shape (updates + 1, C)."""
        rows = [r.mean_cost for r in self.history]
        if self.final_mean_cost is not None:
            rows.append(self.final_mean_cost)
        return np.array(rows) if rows else np.zeros((0, 1))

    @property
    def rollouts(self) -> np.ndarray:
        """Rollouts done before each point of :attr:`learning_curve` (samples, no evaluations)."""
        return np.arange(len(self.learning_curve)) * self.n_samples

    def model(self) -> Any:
        """Return the primitive at the distribution's mean."""
        return self.parameters.model(self.mean)

    # -------------------------------------------------------------- files
    def to_dict(self) -> dict:
        """Return the whole state as JSON data (see :meth:`save`)."""
        return {
            "format": FORMAT,
            "schema_version": SCHEMA_VERSION,
            "method": self.method,
            "dmpkit_version": __version__,
            "settings": self.settings(),
            "seed": self.seed,
            "n_samples": self.n_samples,
            "initial_covariance": self.initial_covariance.tolist(),
            "parameters": list(self.parameters.names),
            "model": model_to_dict(self.parameters.base_model),
            "mean": self.mean.tolist(),
            "covariance": self.covariance.tolist(),
            "history": [r.to_json() for r in self.history],
            "final_mean_cost": (
                None if self.final_mean_cost is None else self.final_mean_cost.tolist()
            ),
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the state to a JSON file (atomically: a failed write keeps the old file)."""
        return atomic_write(path, json.dumps(self.to_dict(), allow_nan=False))


class PIBB(PolicySearch):
    """PI^BB: reward-weighted averaging of Gaussian samples [1]_.

    Parameters
    ----------
    parameters : PolicyParameters
        The primitive and the parameters to search; the search starts at their learned values.
    covariance : float, array (P,) or array (P, P)
        Initial exploration: a variance for every parameter, one per parameter, or a full
        covariance (symmetric positive definite).
    n_samples : int
        Rollouts per update (at least 2).
    eliteness : float
        ``h`` of the exponential weighting (10 in the published experiments).
    covariance_update : {"decay", "adapt", "none"}
        ``decay``: multiply by ``decay`` after each update; ``adapt``: reward-weighted
        covariance matrix adaptation with ``learning_rate`` and the floor ``min_std``.
    decay, learning_rate, min_std : float
        See :func:`~dmpkit.policy.pibb.pibb_update`.
    seed : int
        Seed of the samples and of every rollout.

    References
    ----------
    .. [1] F. Stulp and O. Sigaud, "Path integral policy improvement with covariance matrix
       adaptation," in *Proceedings of the 29th International Conference on Machine Learning*
       (ICML), 2012.
    """

    method = "PIBB"

    def __init__(
        self,
        parameters: PolicyParameters,
        *,
        covariance: float | np.ndarray = 1.0,
        n_samples: int = 10,
        eliteness: float = 10.0,
        covariance_update: str = "decay",
        decay: float = 0.9,
        learning_rate: float = 0.5,
        min_std: float = 0.0,
        seed: int = 0,
    ) -> None:
        super().__init__(parameters, covariance=covariance, n_samples=n_samples, seed=seed)
        self.eliteness = positive_float(eliteness, "eliteness")
        if covariance_update not in COVARIANCE_UPDATES:
            raise ValueError(
                f"covariance_update must be one of {', '.join(COVARIANCE_UPDATES)}, got "
                f"{covariance_update!r}"
            )
        self.covariance_update = covariance_update
        self.decay = _unit_interval(decay, "decay")
        self.learning_rate = _unit_interval(learning_rate, "learning_rate")
        self.min_std = positive_float(min_std, "min_std", allow_zero=True)

    def settings(self) -> dict:
        """Return the PI^BB settings."""
        return {
            "eliteness": self.eliteness,
            "covariance_update": self.covariance_update,
            "decay": self.decay,
            "learning_rate": self.learning_rate,
            "min_std": self.min_std,
        }

    def _ask(self, update: int) -> np.ndarray:
        rng = sample_rng(self.seed, update)
        lower = np.linalg.cholesky(self.covariance)
        return self.mean + rng.standard_normal((self.n_samples, self.mean.size)) @ lower.T

    def _tell(self, samples: np.ndarray, costs: np.ndarray) -> None:
        mean, cov, _ = pibb_update(
            self.mean,
            self.covariance,
            samples,
            costs,
            eliteness=self.eliteness,
            covariance_update=self.covariance_update,
            decay=self.decay,
            learning_rate=self.learning_rate,
            min_std=self.min_std,
        )
        self.mean = mean
        # Keep the covariance factorisable: a sample set that collapses the adapted
        # covariance is refused here rather than at the next draw.
        self.covariance = as_covariance(cov, mean.size, name="updated covariance")


class CMAES(PolicySearch):
    """CMA-ES from the ``cma`` package [2]_, searching the same parameters as :class:`PIBB`.

    The search runs in whitened coordinates: ``theta = theta_0 + L z`` with ``L`` the Cholesky
    factor of the initial covariance, so CMA-ES starts at ``z = 0`` with step size 1 and the
    initial exploration equals that of a PI^BB search with the same covariance. The recorded
    covariance is CMA-ES's ``sigma^2 L C L^T``.

    Parameters
    ----------
    parameters, covariance, n_samples, seed
        As for :class:`PIBB` (``n_samples`` is CMA-ES's population size).
    options : dict, optional
        More options of ``cma.CMAEvolutionStrategy`` (e.g. ``{"CMA_diagonal": True}``).

    References
    ----------
    .. [2] N. Hansen and A. Ostermeier, "Completely derandomized self-adaptation in evolution
       strategies," *Evolutionary Computation* 9(2), 2001, pp. 159-195.
    """

    method = "CMAES"

    def __init__(
        self,
        parameters: PolicyParameters,
        *,
        covariance: float | np.ndarray = 1.0,
        n_samples: int = 10,
        seed: int = 0,
        options: dict | None = None,
    ) -> None:
        super().__init__(parameters, covariance=covariance, n_samples=n_samples, seed=seed)
        try:
            import cma
        except ImportError as exc:
            raise ImportError(f"CMA-ES needs the cma package: pip install cma ({exc})") from None
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"options must be a dict, got {type(options).__name__}")
        self.options = dict(options or {})
        reserved = {"popsize", "seed", "verbose"} & set(self.options)
        if reserved:
            raise ValueError(f"options: {sorted(reserved)} are set by CMAES itself")
        self._lower = np.linalg.cholesky(self.initial_covariance)
        opts = {
            "popsize": self.n_samples,
            "seed": int(np.random.SeedSequence(self.seed).generate_state(1)[0] % 2**31) or 1,
            "verbose": -9,
            "tolfun": 0.0,
            "tolx": 0.0,
            "tolfunhist": 0.0,
            "tolflatfitness": 10**9,
            "tolstagnation": 10**9,
        }
        opts.update(self.options)
        self._es = cma.CMAEvolutionStrategy(np.zeros(parameters.size), 1.0, opts)
        self._asked: np.ndarray | None = None

    def settings(self) -> dict:
        """Return the CMA-ES options given by the user."""
        return {"options": self.options}

    def _ask(self, update: int) -> np.ndarray:
        z = np.array(self._es.ask())
        self._asked = z
        return self.parameters.initial + z @ self._lower.T

    def _tell(self, samples: np.ndarray, costs: np.ndarray) -> None:
        assert self._asked is not None
        self._es.tell(list(self._asked), [float(c) for c in costs])
        self._asked = None
        self.mean = self.parameters.initial + self._lower @ np.asarray(self._es.mean)
        cov = self._es.sigma**2 * self._lower @ np.asarray(self._es.sm.covariance_matrix)
        self.covariance = cov @ self._lower.T

    def _replay(self, history: list[UpdateRecord]) -> None:
        """Rebuild CMA-ES's internal state by telling it the recorded generations again."""
        for record in history:
            samples = self._ask(record.update)
            if not np.allclose(samples, record.samples, rtol=1e-9, atol=1e-12):
                raise ValueError(
                    f"history: update {record.update}'s samples differ from those this "
                    "CMA-ES draws again (another seed, option or cma version); cannot resume"
                )
            self._tell(record.samples, record.costs[:, 0])
            self.history.append(record)


# ------------------------------------------------------------------ loading


def load_search(path: str | os.PathLike) -> PolicySearch:
    """Read a search saved by :meth:`PolicySearch.save`, ready to :meth:`~PolicySearch.run` on.

    Raises
    ------
    ValueError
        For a file that is not a dmpkit policy-search state, or whose fields are malformed.
    """
    path = Path(path)
    text = read_text(path)
    try:
        data = parse_json(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"{path}: not a JSON document ({exc})") from None
    except ValueError as exc:  # NaN, Infinity or a key given twice
        raise ValueError(f"{path}: {exc}") from None
    return search_from_dict(data, str(path))


def search_from_dict(data: Any, source: str = "state") -> PolicySearch:
    """Rebuild a search from :meth:`PolicySearch.to_dict`'s data."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{source}: not a dmpkit policy-search state (format is not {FORMAT!r})")
    if data.get("schema_version") != SCHEMA_VERSION:
        raise ValueError(
            f"{source}: schema_version {data.get('schema_version')!r} is not supported "
            f"(this dmpkit reads {SCHEMA_VERSION})"
        )
    keys = (
        "format", "schema_version", "method", "dmpkit_version", "settings", "seed", "n_samples",
        "initial_covariance", "parameters", "model", "mean", "covariance", "history",
        "final_mean_cost",
    )
    check_keys(data, keys, source)
    model = model_from_dict(data["model"], f"{source}: model")
    names = data["parameters"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ValueError(f"{source}: parameters must be a list of names")
    parameters = PolicyParameters(model, names)
    settings = data["settings"]
    if not isinstance(settings, dict):
        raise ValueError(f"{source}: settings must be an object")
    common = {
        "covariance": json_floats(data["initial_covariance"], f"{source}.initial_covariance", 2),
        "n_samples": data["n_samples"],
        "seed": data["seed"],
    }
    history = [
        UpdateRecord.from_json(r, f"{source}.history[{i}]")
        for i, r in enumerate(_list(data["history"], f"{source}.history"))
    ]
    try:
        if data["method"] == "PIBB":
            search: PolicySearch = PIBB(parameters, **common, **settings)
            search.history = history
            search.mean = json_floats(data["mean"], f"{source}.mean", 1)
            search.covariance = as_covariance(
                json_floats(data["covariance"], f"{source}.covariance", 2), parameters.size
            )
        elif data["method"] == "CMAES":
            search = CMAES(parameters, **common, **settings)
            search._replay(history)
        else:
            raise ValueError(f"method must be PIBB or CMAES, got {data['method']!r}")
    except TypeError as exc:
        raise ValueError(f"{source}: settings do not fit the method ({exc})") from None
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    if search.mean.shape != (parameters.size,):
        raise ValueError(f"{source}: mean has the wrong length")
    final = data["final_mean_cost"]
    search.final_mean_cost = None if final is None else json_floats(final, f"{source}.final", 1)
    return search


# ------------------------------------------------------------------ helpers


def as_covariance(value: Any, size: int, name: str = "covariance") -> np.ndarray:
    """Return a covariance matrix from a variance, a vector of variances or a matrix.

    Raises
    ------
    ValueError
        If the value has the wrong shape, is not finite, not symmetric or not positive definite.
    """
    cov = np.asarray(value, dtype=float)
    if cov.ndim == 0:
        cov = np.full(size, float(cov))
    if cov.ndim == 1:
        if cov.shape != (size,):
            raise ValueError(f"{name} must have {size} variances, got {cov.size}")
        cov = np.diag(cov)
    if cov.shape != (size, size):
        raise ValueError(f"{name} must be a ({size}, {size}) matrix, got shape {cov.shape}")
    if not np.all(np.isfinite(cov)):
        raise ValueError(f"{name} must be finite")
    scale = max(float(np.max(np.abs(cov))), np.finfo(float).tiny)
    if np.max(np.abs(cov - cov.T)) > 1e-10 * scale:
        raise ValueError(f"{name} must be symmetric")
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        raise ValueError(f"{name} must be positive definite") from None
    return 0.5 * (cov + cov.T)


def _recorded(cov: np.ndarray) -> np.ndarray:
    return cov.copy() if cov.shape[0] <= MAX_FULL_COVARIANCE else np.diag(cov).copy()


def _unit_interval(value: Any, name: str) -> float:
    value = positive_float(value, name)
    if value > 1.0:
        raise ValueError(f"{name} must be in (0, 1], got {value}")
    return value


def _stack(results: list[np.ndarray], where: str) -> np.ndarray:
    widths = {r.size for r in results}
    if len(widths) != 1:
        raise ValueError(
            f"{where}: the cost function returned {sorted(widths)} components in different "
            "rollouts; it must return the same number every time"
        )
    return np.array(results)


def _list(value: Any, where: str) -> list:
    if not isinstance(value, list):
        raise ValueError(f"{where}: expected a list")
    return value
