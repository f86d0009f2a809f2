"""The ``Trajectory`` type: sampled times with positions, velocities and accelerations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmpkit._validation import as_float_array


def check_times(t: np.ndarray, name: str = "t", min_samples: int = 3) -> np.ndarray:
    """Validate a time vector: 1-D, finite, at least ``min_samples`` long, strictly increasing."""
    t = as_float_array(t, name, ndim=1)
    if t.shape[0] < min_samples:
        raise ValueError(f"{name} must hold at least {min_samples} samples, got {t.shape[0]}")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(
            f"{name} must be strictly increasing; sample {k + 1} ({t[k + 1]!r}) does not "
            f"follow sample {k} ({t[k]!r})"
        )
    return t


def _as_samples(values, name: str, n_samples: int, n_dof: int | None) -> np.ndarray:
    arr = as_float_array(values, name, ndim=(1, 2))
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.shape[1] == 0:
        raise ValueError(
            f"{name} must have at least one column (one per DOF), got shape {arr.shape}"
        )
    if arr.shape[0] != n_samples:
        raise ValueError(
            f"{name} must have one row per time sample ({n_samples}), got shape {arr.shape}"
        )
    if n_dof is not None and arr.shape[1] != n_dof:
        raise ValueError(f"{name} must have {n_dof} columns (one per DOF), got shape {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A sampled multi-DOF trajectory.

    Parameters
    ----------
    t : array of shape (T,)
        Strictly increasing sample times in seconds (need not be uniform).
    y : array of shape (T, D) or (T,)
        Positions; a 1-D array is one DOF.
    yd, ydd : arrays of shape (T, D), optional
        Velocities and accelerations. ``None`` means unknown (``fit`` then differentiates ``y``).
    """

    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray | None = None
    ydd: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Check and store the arrays: increasing finite times, one row per sample."""
        t = check_times(self.t)
        y = _as_samples(self.y, "y", t.shape[0], None)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "y", y)
        for name in ("yd", "ydd"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _as_samples(value, name, t.shape[0], y.shape[1]))

    @classmethod
    def _from_checked(cls, t, y, yd=None, ydd=None) -> Trajectory:
        """Return a trajectory from arrays already validated and shaped (for derived data)."""
        obj = object.__new__(cls)
        for name, value in (("t", t), ("y", y), ("yd", yd), ("ydd", ydd)):
            object.__setattr__(obj, name, value)
        return obj

    def checked(self, name: str = "the trajectory") -> Trajectory:
        """Return ``self`` after checking its arrays again (they may have changed in place).

        The fields cannot be reassigned, but their arrays can be written to
        (``traj.y[:] = np.nan``); every fit checks its demonstrations with this first, so such a
        change is refused naming the array instead of failing deep in the numerics.

        Raises
        ------
        ValueError
            An array holds NaN or inf, or the times are no longer strictly increasing.
        """
        for field in ("t", "y", "yd", "ydd"):
            arr = getattr(self, field)
            if arr is not None and not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"{name}.{field} contains NaN or inf (changed after the Trajectory was made)"
                )
        if np.any(np.diff(self.t) <= 0):
            raise ValueError(f"{name}.t must be strictly increasing (changed after construction)")
        return self

    @property
    def n_samples(self) -> int:
        """Number of time samples T."""
        return int(self.t.shape[0])

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom D."""
        return int(self.y.shape[1])

    @property
    def duration(self) -> float:
        """Time from the first to the last sample."""
        return float(self.t[-1] - self.t[0])

    @property
    def start(self) -> np.ndarray:
        """Position at the first sample."""
        return self.y[0].copy()

    @property
    def end(self) -> np.ndarray:
        """Position at the last sample."""
        return self.y[-1].copy()

    @property
    def extent(self) -> float:
        """Largest range of any DOF, the length scale of the movement."""
        return float(np.max(np.ptp(self.y, axis=0)))

    def __len__(self) -> int:
        """Return the number of samples."""
        return self.n_samples

    def __eq__(self, other: object) -> bool:
        """Return whether both trajectories hold equal arrays."""
        if not isinstance(other, Trajectory):
            return NotImplemented

        def same(a, b):
            if a is None or b is None:
                return a is None and b is None
            return a.shape == b.shape and bool(np.array_equal(a, b))

        return all(same(getattr(self, k), getattr(other, k)) for k in ("t", "y", "yd", "ydd"))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class TrajectoryBatch:
    """Many trajectories on one time grid: the result of a batched rollout.

    ``batch[n]`` is the :class:`Trajectory` of member ``n`` (views of the batch's arrays);
    iterating yields them in order. The arrays of a batched rollout are views (N, T, D) of one
    block (3, T, N, D), the layout of its single matrix product: not C-contiguous.

    Parameters
    ----------
    t : array of shape (T,)
        The shared sample times.
    y, yd, ydd : arrays of shape (N, T, D)
        Positions, velocities and accelerations of the ``N`` members.
    """

    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    ydd: np.ndarray

    def __post_init__(self) -> None:
        """Check the shapes: one time grid, three arrays (N, T, D) of finite values."""
        t = check_times(self.t)
        arrays = {}
        for name in ("y", "yd", "ydd"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim != 3 or value.shape[1] != t.size:
                raise ValueError(f"{name} must have shape (N, {t.size}, D), got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be finite")
            arrays[name] = value
        if not arrays["y"].shape == arrays["yd"].shape == arrays["ydd"].shape:
            raise ValueError("y, yd and ydd must have one shape (N, T, D)")
        object.__setattr__(self, "t", t)
        for name, value in arrays.items():
            object.__setattr__(self, name, value)

    @classmethod
    def _from_checked(cls, t, y, yd, ydd) -> TrajectoryBatch:
        """Return a batch from arrays already validated and shaped."""
        obj = object.__new__(cls)
        for name, value in (("t", t), ("y", y), ("yd", yd), ("ydd", ydd)):
            object.__setattr__(obj, name, value)
        return obj

    @property
    def n_members(self) -> int:
        """Number of trajectories N."""
        return int(self.y.shape[0])

    @property
    def n_samples(self) -> int:
        """Number of time samples T."""
        return int(self.t.shape[0])

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom D."""
        return int(self.y.shape[2])

    def __len__(self) -> int:
        """Return the number of members N."""
        return self.n_members

    def __getitem__(self, index: int) -> Trajectory:
        """Return member ``index`` as a :class:`Trajectory`."""
        if not isinstance(index, (int, np.integer)):
            raise TypeError(f"index must be an integer, got {type(index).__name__}")
        if not -self.n_members <= index < self.n_members:
            raise IndexError(f"index {index} is out of range for a batch of {self.n_members}")
        return Trajectory._from_checked(self.t, self.y[index], self.yd[index], self.ydd[index])

    def __iter__(self):
        """Yield the members' trajectories in order."""
        return (self[n] for n in range(self.n_members))
