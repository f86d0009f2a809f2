"""Any recording dmpkit reads, chosen by its suffix: trajectories, ROS bags, HDF5 demonstrations.

- ``.csv``, ``.npz``: :func:`dmpkit.data.io.read_trajectory` (no options);
- ``.mcap``, ``.db3``, ``.bag`` or a folder (a ROS 2 bag with ``metadata.yaml``):
  :func:`dmpkit.data.bags.read_bag`, options ``topic``, ``joints``, ``time``;
- ``.hdf5``, ``.h5``: :func:`dmpkit.data.hdf5.read_hdf5`, options ``demo``, ``key``, ``dt``,
  ``rate``.

The options of one kind of recording are refused for another, naming the option.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from dmpkit.data.bags import read_bag
from dmpkit.data.hdf5 import read_hdf5
from dmpkit.data.io import read_trajectory
from dmpkit.data.trajectory import Trajectory

BAG_SUFFIXES = (".mcap", ".db3", ".bag")
HDF5_SUFFIXES = (".hdf5", ".h5")
OPTIONS = {"bag": ("topic", "joints", "time"), "hdf5": ("demo", "key", "dt", "rate")}
DESCRIPTIONS = {
    "bag": "ROS bags (.mcap, .db3, .bag or a bag folder)",
    "hdf5": "HDF5 files (.hdf5, .h5)",
}


def recording_kind(path: str | os.PathLike) -> str:
    """Return ``"bag"``, ``"hdf5"`` or ``"trajectory"`` (CSV, NPZ) for a recording's path.

    A folder is a ROS 2 bag (it holds ``metadata.yaml``).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in BAG_SUFFIXES or path.is_dir():
        return "bag"
    if suffix in HDF5_SUFFIXES:
        return "hdf5"
    return "trajectory"


def misplaced_options(path: str | os.PathLike, options: dict[str, Any]) -> list[str]:
    """Return the given options (not ``None``) that do not apply to the recording at ``path``."""
    allowed = OPTIONS.get(recording_kind(path), ())
    return [k for k, v in options.items() if v is not None and k not in allowed]


def read_recording(
    path: str | os.PathLike, *, return_names: bool = False, **options: Any
) -> Trajectory | tuple[Trajectory, list[str]]:
    """Read a trajectory from any recording dmpkit knows, chosen by the path's suffix.

    Parameters
    ----------
    path : path-like
    return_names : bool
        Also return the DOF names.
    **options
        The reader's options: ``topic``, ``joints``, ``time`` for a ROS bag; ``demo``, ``key``,
        ``dt``, ``rate`` for an HDF5 file; none for CSV and NPZ. ``None`` means not given.

    Raises
    ------
    ValueError
        An option that does not apply to this kind of recording, or that no reader knows.
    """
    known = {k for opts in OPTIONS.values() for k in opts}
    unknown = sorted(set(options) - known)
    if unknown:
        raise TypeError(f"unknown recording options: {', '.join(unknown)}")
    wrong = misplaced_options(path, options)
    kind = recording_kind(path)
    if wrong:
        owner = next(k for k, opts in OPTIONS.items() if wrong[0] in opts)
        raise ValueError(
            f"{wrong[0]} applies to {DESCRIPTIONS[owner]}, not to {os.fspath(path)}"
        )
    given = {k: v for k, v in options.items() if v is not None}
    if kind == "bag":
        return read_bag(path, return_names=return_names, **given)
    if kind == "hdf5":
        return read_hdf5(path, return_names=return_names, **given)
    return read_trajectory(path, return_names=return_names)
