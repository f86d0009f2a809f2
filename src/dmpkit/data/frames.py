"""Trajectories as pandas DataFrames, in the columns of dmpkit's CSV files.

:func:`trajectory_to_frame` gives one row per sample and the columns ``t``, one per DOF (named
after the DOF), then ``yd_<name>`` and ``ydd_<name>`` where the trajectory has velocities and
accelerations: the layout of :func:`dmpkit.data.io.write_csv`, so ``frame.to_csv(path,
index=False)`` writes a file :func:`dmpkit.data.io.read_csv` reads. :func:`trajectory_from_frame`
reads that layout back (columns in any order); the time is a column (``time="t"``, the default,
or any other name) or, with ``time=None``, the frame's index. Times held as datetimes become
seconds from the first sample; timedeltas become seconds. A round trip gives back the same
arrays bit for bit and the same names. ``pandas`` (``pip install 'dmpkit[recordings]'``) is
imported only when a function here is called.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from typing import Any

import numpy as np

from dmpkit._estimator import check_dof_names, default_dof_names
from dmpkit.data.io import ACCELERATION_PREFIX, VELOCITY_PREFIX, derivative_columns
from dmpkit.data.trajectory import Trajectory

_NS = 1_000_000_000


@cache
def _pandas():
    try:
        import pandas
    except ImportError as exc:
        raise ImportError(
            f"DataFrames need the pandas package: pip install 'dmpkit[recordings]' ({exc})"
        ) from None
    return pandas


def trajectory_to_frame(trajectory: Trajectory, names: Sequence[str] | None = None) -> Any:
    """Return a trajectory as a DataFrame with the columns of dmpkit's CSV files.

    Parameters
    ----------
    trajectory : Trajectory
    names : sequence of str, optional
        One name per DOF (default ``y0, y1, ...``); neither ``t`` nor ``yd_``/``ydd_``-prefixed.

    Returns
    -------
    pandas.DataFrame
        Columns ``t``, the names, then ``yd_<name>``, ``ydd_<name>`` where present; a default
        integer index.

    Examples
    --------
    >>> frame = trajectory_to_frame(demo, ["shoulder", "elbow"])  # doctest: +SKIP
    """
    pd = _pandas()
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    names = _names(names, trajectory.n_dof)
    columns: dict[str, np.ndarray] = {"t": trajectory.t.copy()}
    for prefix, values in (
        ("", trajectory.y),
        (VELOCITY_PREFIX, trajectory.yd),
        (ACCELERATION_PREFIX, trajectory.ydd),
    ):
        if values is not None:
            for j, name in enumerate(names):
                columns[prefix + name] = values[:, j].copy()
    return pd.DataFrame(columns)


def _names(names: Sequence[str] | None, n_dof: int) -> list[str]:
    if names is None:
        return default_dof_names(n_dof)
    names = check_dof_names(names, n_dof)
    for name in names:
        if name == "t" or name.startswith((VELOCITY_PREFIX, ACCELERATION_PREFIX)):
            raise ValueError(
                f"names must not be 't' nor start with {VELOCITY_PREFIX!r} or "
                f"{ACCELERATION_PREFIX!r}, got {name!r}"
            )
    return names


def trajectory_from_frame(
    frame: Any, time: str | None = "t", *, return_names: bool = False
) -> Trajectory | tuple[Trajectory, list[str]]:
    """Return the trajectory held in a DataFrame (the layout of :func:`trajectory_to_frame`).

    Parameters
    ----------
    frame : pandas.DataFrame
        One row per sample. Every column but the time is a position, named after its DOF,
        unless its name starts with ``yd_`` (that DOF's velocity) or ``ydd_`` (its
        acceleration); velocities and accelerations are optional, but given for every DOF
        when given.
    time : str or None
        The time column (default ``"t"``), or ``None`` for the frame's index. Numbers are
        seconds; datetimes become seconds from the first sample, timedeltas seconds.
    return_names : bool
        Also return the DOF names (the position columns' names).

    Returns
    -------
    Trajectory or (Trajectory, list of str)

    Raises
    ------
    TypeError
        ``frame`` is not a DataFrame, a column label is not a string, or a column is not
        numeric.
    ValueError
        The time column is absent (the message lists the columns), no position column,
        velocity or acceleration columns for unknown or only some DOF, missing values (NaN),
        time that does not strictly increase, fewer than 3 rows.
    """
    pd = _pandas()
    if not isinstance(frame, pd.DataFrame):
        raise TypeError(f"frame must be a pandas DataFrame, got {type(frame).__name__}")
    labels = list(frame.columns)
    for label in labels:
        if not isinstance(label, str):
            raise TypeError(
                f"frame's column labels must be strings (DOF names), got {label!r} "
                f"({type(label).__name__})"
            )
    if len(set(labels)) != len(labels):
        raise ValueError(f"frame's column labels must be distinct, got {labels}")
    if time is None:
        t = _seconds(pd, frame.index, "the frame's index")
    else:
        if time not in labels:
            raise ValueError(
                f"frame has no time column {time!r}; its columns: {', '.join(labels)} "
                "(time=None takes the index)"
            )
        t = _seconds(pd, frame[time], f"column {time!r}")
        labels.remove(time)
    names = [c for c in labels if not c.startswith((VELOCITY_PREFIX, ACCELERATION_PREFIX))]
    if not names:
        raise ValueError(f"frame has no position column besides the time (columns: {labels})")
    arrays = {"y": _values(frame, names)}
    for key, cols in derivative_columns(labels, names).items():
        arrays[key] = _values(frame, cols)
    traj = Trajectory(t, **arrays)
    return (traj, names) if return_names else traj


def _values(frame, columns: list[str]) -> np.ndarray:
    """Return the columns as one float array, refusing non-numeric columns and missing values."""
    out = np.empty((len(frame), len(columns)))
    for j, name in enumerate(columns):
        column = frame[name]
        if column.dtype.kind not in "iuf":
            raise TypeError(f"column {name!r} must hold real numbers, got dtype {column.dtype}")
        values = column.to_numpy(dtype=float)
        if not np.all(np.isfinite(values)):
            row = int(np.argmax(~np.isfinite(values)))
            raise ValueError(
                f"column {name!r} has a missing or non-finite value ({values[row]!r}) in row "
                f"{frame.index[row]!r}"
            )
        out[:, j] = values
    return out


def _seconds(pd, values, what: str) -> np.ndarray:
    """Return times in seconds: numbers as they are, datetimes from the first, timedeltas."""
    dtype = values.dtype
    if dtype.kind in "Mm" or isinstance(dtype, pd.DatetimeTZDtype):
        missing = np.asarray(pd.isna(values))
        if missing.any():
            raise ValueError(f"{what} has a missing time (NaT) in row {int(np.argmax(missing))}")
    if dtype.kind == "M" or isinstance(dtype, pd.DatetimeTZDtype):
        ns = np.asarray(pd.DatetimeIndex(values).as_unit("ns").asi8, dtype=np.int64)
        return (ns - ns[0]).astype(float) / _NS if ns.size else ns.astype(float)
    if dtype.kind == "m":
        ns = np.asarray(pd.TimedeltaIndex(values).as_unit("ns").asi8, dtype=np.int64)
        return ns.astype(float) / _NS
    if dtype.kind not in "iuf":
        raise TypeError(f"{what} must hold times (numbers, datetimes), got dtype {dtype}")
    return np.array(values, dtype=float)
