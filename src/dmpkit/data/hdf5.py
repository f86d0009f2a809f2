"""Demonstrations from HDF5 files in robomimic's layout, read with ``h5py``.

robomimic (and robosuite's demonstration recorder, whose files robomimic converts in place)
keeps every demonstration of a data set as a group under ``data``::

    data                      attrs: total, env_args (JSON: env_name, type, env_kwargs)
    data/demo_0               attrs: num_samples, model_file
    data/demo_0/actions       (T, A)
    data/demo_0/states        (T, S)  flattened MuJoCo states
    data/demo_0/obs/robot0_joint_pos   (T, 7)  one dataset per observation
    data/demo_0/obs/...
    data/demo_1/...

:func:`read_hdf5` reads one dataset of one demonstration (``demo="demo_0"``,
``key="obs/robot0_joint_pos"``) as positions, one DOF per column, named after the dataset and
the column (``robot0_joint_pos_0``, ...). The samples are one control step apart: the step is
``1 / control_freq`` from the environment's arguments stored with the data
(``env_args["env_kwargs"]["control_freq"]``), or ``dt`` or ``rate`` when given (they take
precedence over the file); a file without a control frequency is refused unless one of them is
given. The ``h5py`` package (``pip install 'dmpkit[recordings]'``) is imported only when a
function here is called.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from functools import cache
from pathlib import Path

import numpy as np

from dmpkit._validation import positive_float
from dmpkit.data.io import FileFormatError
from dmpkit.data.trajectory import Trajectory

DATA_GROUP = "data"
_LISTED = 40


@cache
def _h5py():
    try:
        import h5py
    except ImportError as exc:
        raise ImportError(
            f"reading HDF5 files needs the h5py package: pip install 'dmpkit[recordings]' ({exc})"
        ) from None
    return h5py


def _natural(name: str) -> tuple:
    """Sort key that puts ``demo_2`` before ``demo_10``."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name))


def _listing(names: Sequence[str]) -> str:
    names = sorted(names, key=_natural)
    shown = ", ".join(names[:_LISTED])
    more = len(names) - _LISTED
    return (shown + (f" and {more} more" if more > 0 else "")) or "none"


def _open(path: Path):
    h5py = _h5py()
    if not path.exists():
        raise FileNotFoundError(2, "No such file or directory", str(path))
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        if isinstance(exc, (FileNotFoundError, PermissionError, IsADirectoryError)):
            raise
        raise FileFormatError(
            path, f"not a readable HDF5 file ({' '.join(str(exc).split())})"
        ) from None


def _data_group(path: Path, handle):
    h5py = _h5py()
    group = handle.get(DATA_GROUP)
    if not isinstance(group, h5py.Group):
        raise FileFormatError(
            path,
            f"no {DATA_GROUP!r} group, so not robomimic's layout (data/demo_0/...); the file's "
            f"top-level entries: {_listing(list(handle.keys()))}",
        )
    return group


def _demos(group) -> list[str]:
    h5py = _h5py()
    return sorted((k for k, v in group.items() if isinstance(v, h5py.Group)), key=_natural)


def _datasets(group) -> list[str]:
    h5py = _h5py()
    found: list[str] = []
    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            found.append(name)

    group.visititems(visit)
    return found


def hdf5_demos(path: str | os.PathLike) -> list[str]:
    """Return the names of the demonstrations (groups under ``data``), in natural order.

    Raises
    ------
    FileFormatError
        The file is not HDF5 or has no ``data`` group.
    """
    path = Path(path)
    with _open(path) as handle:
        return _demos(_data_group(path, handle))


def control_rate(path: str | os.PathLike) -> float | None:
    """Return the control frequency (Hz) stored with a robomimic file, or ``None``.

    It is ``env_kwargs["control_freq"]`` of the JSON attribute ``env_args`` of the ``data``
    group.

    Raises
    ------
    FileFormatError
        ``env_args`` is not a JSON object, or its control frequency is not a positive number.
    """
    path = Path(path)
    with _open(path) as handle:
        return _control_rate(path, _data_group(path, handle))


def _control_rate(path: Path, group) -> float | None:
    raw = group.attrs.get("env_args")
    if raw is None:
        return None
    if isinstance(raw, bytes):
        raw = raw.decode("utf-8", errors="replace")
    try:
        env_args = json.loads(str(raw))
    except json.JSONDecodeError as exc:
        raise FileFormatError(path, f"data.attrs['env_args'] is not JSON ({exc})") from None
    kwargs = env_args.get("env_kwargs") if isinstance(env_args, dict) else None
    if not isinstance(kwargs, dict) or "control_freq" not in kwargs:
        return None
    try:
        return positive_float(kwargs["control_freq"], "control_freq")
    except (TypeError, ValueError) as exc:
        raise FileFormatError(path, f"data.attrs['env_args'] env_kwargs: {exc}") from None


def read_hdf5(
    path: str | os.PathLike,
    demo: str | None = None,
    key: str | None = None,
    *,
    dt: float | None = None,
    rate: float | None = None,
    columns: Sequence[int] | slice | None = None,
    return_names: bool = False,
) -> Trajectory | tuple[Trajectory, list[str]]:
    r"""Read one dataset of one demonstration of a robomimic-layout HDF5 file as a trajectory.

    The sample times are :math:`t_k = k / f` for the control frequency :math:`f` (``rate``, or
    the file's ``control_freq``), or :math:`t_k = k\,\Delta t` for a given ``dt``,
    :math:`k = 0, \dots, T - 1`.

    Parameters
    ----------
    path : path-like
    demo : str, optional
        The demonstration's group under ``data``, e.g. ``"demo_0"``. Default: the file's only
        demonstration.
    key : str
        The dataset's path inside the demonstration, e.g. ``"obs/robot0_joint_pos"``,
        ``"actions"``, ``"states"``: real numbers of shape (T,) or (T, D).
    dt, rate : float, optional
        The sample step (s) or rate (Hz); at most one. Default: the file's control frequency.
    columns : sequence of int or slice, optional
        The columns to keep (e.g. ``slice(1, 8)`` for the seven arm joint angles of a Panda's
        flattened MuJoCo state ``[time, qpos, qvel]``). Default: all.
    return_names : bool
        Also return the DOF names, ``<dataset>_<column>`` (``robot0_joint_pos_0``, ...).

    Returns
    -------
    Trajectory or (Trajectory, list of str)
        Positions only; times in seconds from the first sample.

    Raises
    ------
    FileFormatError
        The file is not HDF5 or has no ``data`` group; the demonstration or the dataset is absent
        (the message lists those the file has); the dataset is not real numbers of one or two
        dimensions, or holds NaN or inf; no time step is known; fewer than 3 samples.
    ValueError
        Both ``dt`` and ``rate``, a step that is not positive, or columns out of range.
    ImportError
        ``h5py`` is not installed.

    Examples
    --------
    >>> demo = read_hdf5("demo.hdf5", "demo_0", "obs/robot0_joint_pos")  # doctest: +SKIP
    """
    if dt is not None and rate is not None:
        raise ValueError("give dt or rate, not both")
    if dt is not None:
        dt = positive_float(dt, "dt")
    if rate is not None:
        rate = positive_float(rate, "rate")
    path = Path(path)
    with _open(path) as handle:
        group = _data_group(path, handle)
        demos = _demos(group)
        if demo is None:
            if len(demos) != 1:
                raise FileFormatError(
                    path, f"name the demonstration (demo, --demo); the file's: {_listing(demos)}"
                )
            demo = demos[0]
        if demo not in demos:
            raise FileFormatError(
                path, f"no demonstration {demo!r} under data; the file's: {_listing(demos)}"
            )
        datasets = _datasets(group[demo])
        if key is None or key.strip("/") not in datasets:
            what = "name the dataset (key, --key)" if key is None else f"no dataset {key!r}"
            raise FileFormatError(
                path, f"{what} in {demo}; its datasets: {_listing(datasets)}"
            )
        key = key.strip("/")
        dataset = group[demo][key]
        where = f"{demo}/{key}"
        if dataset.dtype.kind not in "iuf" or dataset.ndim not in (1, 2):
            raise FileFormatError(
                path,
                f"{where} holds {dataset.dtype} of shape {dataset.shape}; a trajectory needs "
                "real numbers of shape (T,) or (T, D)",
            )
        values = np.asarray(dataset[()], dtype=float)
        if dt is None and rate is None:
            rate = _control_rate(path, group)
            if rate is None:
                raise FileFormatError(
                    path,
                    "no control frequency in the file (data.attrs['env_args'] has no "
                    "env_kwargs.control_freq): give the sample step or rate (dt or rate, "
                    "--dt or --rate)",
                )
    if values.ndim == 1:
        values = values[:, None]
        labels = [key.rsplit("/", 1)[-1]]
    else:
        labels = [f"{key.rsplit('/', 1)[-1]}_{j}" for j in range(values.shape[1])]
    if columns is not None:
        picked = _columns(columns, values.shape[1])
        values = values[:, picked]
        labels = [labels[j] for j in picked]
    if not np.all(np.isfinite(values)):
        row, col = (int(v) for v in np.argwhere(~np.isfinite(values))[0])
        raise FileFormatError(path, f"{where}: NaN or inf in row {row}, column {labels[col]}")
    n = values.shape[0]
    if n < 3:
        raise FileFormatError(path, f"{where}: at least 3 samples are needed, got {n}")
    t = np.arange(n) / rate if rate is not None else np.arange(n) * dt
    traj = Trajectory(t, values)
    return (traj, labels) if return_names else traj


def _columns(columns: Sequence[int] | slice, width: int) -> list[int]:
    if isinstance(columns, slice):
        picked = list(range(width))[columns]
    else:
        if isinstance(columns, (str, bytes)) or not hasattr(columns, "__iter__"):
            raise TypeError(f"columns must be a slice or a sequence of int, got {columns!r}")
        picked = []
        for c in columns:
            if isinstance(c, bool) or not isinstance(c, (int, np.integer)):
                raise TypeError(f"columns must be integers, got {c!r}")
            if not -width <= c < width:
                raise ValueError(f"columns: {c} is out of range for a dataset of {width} columns")
            picked.append(int(c) % width)
    if not picked:
        raise ValueError(f"columns selects none of the dataset's {width} columns")
    if len(set(picked)) != len(picked):
        raise ValueError(f"columns must be distinct, got {picked}")
    return picked
