"""Where rollouts run: in this process, in worker processes, or on a Ray cluster.

A policy search hands a backend one :class:`Evaluator` (the cost function and the parameter
layout, shipped to each worker once per run) and a batch of jobs ``(theta, seed)``; the backend
returns the costs in job order. Sampling and the update itself always happen in the calling
process, and every rollout gets a seed derived from the search's seed, the update and the
sample's index, so the same seed gives the same learning curve on every backend.

A worker that dies (killed, out of memory, a crash inside a simulator) is replaced and its
rollouts are run again, up to ``max_retries`` times; an exception raised by the cost function
itself is a bug in the task, not a lost worker, and is raised at once.
"""

from __future__ import annotations

import inspect
import multiprocessing
import os
import pickle
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from dmpkit._validation import positive_int
from dmpkit.policy.parameters import PolicyParameters

Job = tuple[np.ndarray, int]
"""One rollout: the parameter vector and the rollout's seed."""


class RolloutError(RuntimeError):
    """A rollout could not be completed: its workers kept dying, or its cost was invalid."""


@dataclass(frozen=True)
class Evaluator:
    """The work of one rollout: set the parameters, run the cost function, check its value.

    The cost function is called as ``cost(model)`` or, when it takes a second argument (or a
    ``seed`` keyword), ``cost(model, seed)``, with the primitive whose searched parameters are
    ``theta``. It returns the total cost as a number, or a sequence whose first entry is the
    total and whose others are its components (kept in the search history).
    """

    cost: Callable[..., Any]
    parameters: PolicyParameters
    pass_seed: bool

    @classmethod
    def make(cls, cost: Callable[..., Any], parameters: PolicyParameters) -> Evaluator:
        """Check ``cost`` and decide how to call it."""
        if not callable(cost):
            raise TypeError(f"cost must be callable, got {type(cost).__name__}")
        return cls(cost, parameters, _takes_seed(cost))

    def __call__(self, theta: np.ndarray, seed: int) -> np.ndarray:
        """Return the costs of the rollout of the primitive with parameters ``theta``."""
        model = self.parameters.model(theta)
        value = self.cost(model, seed) if self.pass_seed else self.cost(model)
        return as_costs(value)

    def batch(self, jobs: Sequence[Job]) -> list[np.ndarray] | None:
        """Return the costs of all ``jobs`` from one batched rollout, or ``None``.

        Where the cost function offers ``batch_costs(model, arguments)`` (as
        :class:`~dmpkit.policy.tasks.ViapointTask` does) and takes no seed, and the searched
        parameters fit one batched rollout (:meth:`PolicyParameters.batch_arguments`), the
        costs of every job come from one rollout of the base model with all their parameters
        (one product with the shared response matrix instead of a rollout per job). Equal to
        the costs of one rollout per job to rounding.
        """
        batch_costs = getattr(self.cost, "batch_costs", None)
        if self.pass_seed or batch_costs is None or len(jobs) < 2:
            return None
        arguments = self.parameters.batch_arguments(np.array([theta for theta, _ in jobs]))
        if arguments is None:
            return None
        values = batch_costs(self.parameters.base_model, arguments)
        return [as_costs(v) for v in values]


def _takes_seed(cost: Callable[..., Any]) -> bool:
    try:
        signature = inspect.signature(cost)
    except (TypeError, ValueError):
        return False
    params = list(signature.parameters.values())
    if any(p.name == "seed" for p in params):
        return True
    positional = [
        p for p in params
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.VAR_POSITIONAL)
    ]
    return len(positional) >= 2 or any(p.kind == p.VAR_POSITIONAL for p in params)


def as_costs(value: Any) -> np.ndarray:
    """Return a cost function's result as a float vector: the total first, then any components.

    Raises
    ------
    ValueError
        If the result is empty, not numeric, or not finite (a NaN cost never enters an update).
    """
    try:
        costs = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(
            f"cost must return a number or a sequence of numbers, got {type(value).__name__}"
        ) from None
    if costs.ndim != 1 or costs.size == 0:
        raise ValueError(f"cost must return a number or a flat sequence, got shape {costs.shape}")
    if not np.all(np.isfinite(costs)):
        raise ValueError(f"cost returned a non-finite value {value!r}")
    return costs


class Backend(Protocol):
    """Runs a batch of rollouts and returns their costs in job order."""

    def run(self, evaluator: Evaluator, jobs: Sequence[Job]) -> list[np.ndarray]:
        """Evaluate every job; the result's entry ``k`` belongs to ``jobs[k]``."""
        ...

    def close(self) -> None:
        """Release workers."""
        ...


def _label(index: int, error: BaseException) -> str:
    return f"rollout {index}: {' '.join(str(error).split()) or type(error).__name__}"


class SerialBackend:
    """Every rollout in the calling process, one after the other (no overhead, no parallelism)."""

    def run(self, evaluator: Evaluator, jobs: Sequence[Job]) -> list[np.ndarray]:
        """Evaluate the jobs in order (in one batched rollout where :meth:`Evaluator.batch` can)."""
        try:
            batched = evaluator.batch(jobs)
        except ValueError:
            batched = None  # one rollout at a time names the rollout at fault
        if batched is not None:
            return batched
        out = []
        for k, (theta, seed) in enumerate(jobs):
            try:
                out.append(evaluator(theta, seed))
            except ValueError as exc:
                raise ValueError(_label(k, exc)) from exc
        return out

    def close(self) -> None:
        """Nothing to release."""

    def __enter__(self) -> SerialBackend:
        """Return this backend, for a ``with`` block."""
        return self

    def __exit__(self, *exc) -> None:
        """Close the backend at the end of a ``with`` block."""
        self.close()


# ------------------------------------------------------------------ local processes

_WORKER_EVALUATOR: Evaluator | None = None


def _init_worker(payload: bytes) -> None:
    global _WORKER_EVALUATOR
    _WORKER_EVALUATOR = pickle.loads(payload)


def _run_in_worker(theta: np.ndarray, seed: int) -> np.ndarray:
    assert _WORKER_EVALUATOR is not None
    return _WORKER_EVALUATOR(theta, seed)


class LocalBackend:
    """Rollouts in worker processes on this machine (the default; nothing to install).

    Parameters
    ----------
    n_workers : int, optional
        Worker processes (default: the CPUs available to this process). With one worker the
        rollouts still run in a separate process, so a crash cannot take the search down.
    max_retries : int
        How often a rollout whose worker died is run again before :class:`RolloutError`.
    start_method : {"spawn", "forkserver", "fork"}
        How workers start. ``spawn`` (default) is safe with threads and simulators in the
        parent; the cost function must then be importable (defined at module level).

    Notes
    -----
    The evaluator (the cost function with its task and the primitive) is pickled once and
    sent to each worker when it starts; a pool lives as long as the evaluator stays the same,
    so a search's updates reuse warm workers.
    """

    def __init__(
        self, n_workers: int | None = None, *, max_retries: int = 2, start_method: str = "spawn"
    ) -> None:
        if n_workers is None:
            n_workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
                os.cpu_count() or 1
            )
        self.n_workers = positive_int(n_workers, "n_workers")
        self.max_retries = positive_int(max_retries, "max_retries", minimum=0)
        if start_method not in multiprocessing.get_all_start_methods():
            raise ValueError(
                f"start_method must be one of {multiprocessing.get_all_start_methods()}, got "
                f"{start_method!r}"
            )
        self.start_method = start_method
        self._pool: ProcessPoolExecutor | None = None
        self._payload: bytes | None = None
        self.restarts = 0

    def _ensure_pool(self, payload: bytes) -> ProcessPoolExecutor:
        if self._pool is None or payload != self._payload:
            self.close()
            self._pool = ProcessPoolExecutor(
                max_workers=self.n_workers,
                mp_context=multiprocessing.get_context(self.start_method),
                initializer=_init_worker,
                initargs=(payload,),
            )
            self._payload = payload
        return self._pool

    def run(self, evaluator: Evaluator, jobs: Sequence[Job]) -> list[np.ndarray]:
        """Evaluate the jobs on the workers; rerun those whose worker died."""
        try:
            payload = pickle.dumps(evaluator)
        except Exception as exc:  # pickling errors have many types
            raise TypeError(
                "cost: the cost function and its task must be picklable to run in worker "
                f"processes (define it at module level), got {exc}"
            ) from exc
        results: list[np.ndarray | None] = [None] * len(jobs)
        attempts = [0] * len(jobs)
        pending = list(range(len(jobs)))
        while pending:
            pool = self._ensure_pool(payload)
            futures = {pool.submit(_run_in_worker, *jobs[k]): k for k in pending}
            lost: list[int] = []
            remaining = set(futures)
            while remaining:
                done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
                for future in done:
                    k = futures[future]
                    try:
                        results[k] = future.result()
                    except BrokenProcessPool:
                        lost.append(k)
                    except ValueError as exc:
                        self.close()
                        raise ValueError(_label(k, exc)) from exc
            if lost:
                self.close()
                self.restarts += 1
                for k in lost:
                    attempts[k] += 1
                    if attempts[k] > self.max_retries:
                        hint = "" if self.start_method == "fork" else (
                            f"; workers start with {self.start_method!r} and import the main "
                            "module again: a script must run its search under "
                            "`if __name__ == '__main__':`"
                        )
                        raise RolloutError(
                            f"rollout {k}: its worker process died {attempts[k]} times "
                            f"(max_retries={self.max_retries}){hint}"
                        )
            pending = sorted(lost)
        return results  # type: ignore[return-value]

    def close(self) -> None:
        """Stop the worker processes."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            self._payload = None

    def __enter__(self) -> LocalBackend:
        """Return this backend, for a ``with`` block."""
        return self

    def __exit__(self, *exc) -> None:
        """Close the backend at the end of a ``with`` block."""
        self.close()


# ------------------------------------------------------------------ Ray


def _ray_rollout(evaluator: Evaluator, theta: np.ndarray, seed: int) -> np.ndarray:
    return evaluator(theta, seed)


class RayBackend:
    """Rollouts as Ray tasks: on this machine (``ray.init()``) or on an existing cluster.

    Parameters
    ----------
    address : str, optional
        Address of a running cluster (``"auto"``, ``"ray://head:10001"``); ``None`` starts a
        local Ray instance when none is running.
    num_cpus : int, optional
        CPUs of a local instance (ignored with ``address``).
    max_retries : int
        How often Ray reruns a rollout whose worker died (Ray's task retries on system failures;
        an exception of the cost function is not retried).
    init_kwargs : dict, optional
        More keyword arguments for ``ray.init`` (e.g. a ``runtime_env`` that installs dmpkit on
        the cluster's workers).

    Notes
    -----
    The cost function is sent by reference to its module, which Ray's workers must be able to
    import (on a cluster: ``init_kwargs={"runtime_env": {"py_modules": [...]}}`` or a
    ``working_dir``). The evaluator is put into Ray's object store once per batch and shared by
    its tasks; each
    task builds its own primitive (and, in a simulated task, its own MuJoCo model and data) in
    its worker. Install with ``pip install 'dmpkit[ray]'``.
    """

    def __init__(
        self,
        address: str | None = None,
        *,
        num_cpus: int | None = None,
        max_retries: int = 3,
        init_kwargs: dict | None = None,
    ) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ImportError(
                f"the Ray backend needs Ray: pip install 'dmpkit[ray]' ({exc})"
            ) from None
        self._ray = ray
        self.max_retries = positive_int(max_retries, "max_retries", minimum=0)
        if num_cpus is not None:
            num_cpus = positive_int(num_cpus, "num_cpus")
        self._started_here = False
        if not ray.is_initialized():
            kwargs = {"include_dashboard": False, "log_to_driver": False}
            kwargs.update(init_kwargs or {})
            if address is not None:
                ray.init(address=address, **kwargs)
            else:
                ray.init(num_cpus=num_cpus, **kwargs)
            self._started_here = True
        self._remote = ray.remote(max_retries=self.max_retries, retry_exceptions=False)(
            _ray_rollout
        )

    def run(self, evaluator: Evaluator, jobs: Sequence[Job]) -> list[np.ndarray]:
        """Evaluate the jobs as Ray tasks."""
        ray = self._ray
        ref = ray.put(evaluator)
        futures = [self._remote.remote(ref, theta, seed) for theta, seed in jobs]
        out = []
        for k, future in enumerate(futures):
            try:
                out.append(ray.get(future))
            except ray.exceptions.RayTaskError as exc:
                cause = exc.cause if isinstance(exc.cause, BaseException) else exc
                if isinstance(cause, ValueError):
                    raise ValueError(_label(k, cause)) from cause
                raise
            except (ray.exceptions.WorkerCrashedError, ray.exceptions.RayError) as exc:
                raise RolloutError(
                    f"rollout {k}: its Ray worker died more than max_retries="
                    f"{self.max_retries} times ({type(exc).__name__})"
                ) from exc
        return out

    def close(self) -> None:
        """Shut down the local Ray instance if this backend started it."""
        if self._started_here and self._ray.is_initialized():
            self._ray.shutdown()
        self._started_here = False

    def __enter__(self) -> RayBackend:
        """Return this backend, for a ``with`` block."""
        return self

    def __exit__(self, *exc) -> None:
        """Close the backend at the end of a ``with`` block."""
        self.close()


def rollout_seed(seed: int, update: int, index: int) -> int:
    """Return the seed of rollout ``index`` in update ``update`` of the search seeded ``seed``."""
    sequence = np.random.SeedSequence(entropy=seed, spawn_key=(1, update, index))
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def sample_rng(seed: int, update: int) -> np.random.Generator:
    """Return the random generator that draws the samples of update ``update``."""
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(0, update)))


