"""Joint trajectories from ROS bags: ``sensor_msgs/JointState`` topics read with ``rosbags``.

A ROS 2 bag is a folder holding ``metadata.yaml`` and one or more storage files, either SQLite 3
(``.db3``) or MCAP (``.mcap``); :func:`read_bag` opens the folder or a storage file on its own
(and a ROS 1 ``.bag`` file too). It needs no ROS installation: the ``rosbags`` package reads the
storage and deserialises the messages (``pip install 'dmpkit[recordings]'``); it is imported
only when a function here is called, so the rest of dmpkit imports without it.

Each ``JointState`` message carries a header stamp, the joint names and their positions (and
optionally velocities and efforts). The reader keeps the joints' names as the DOF names and
puts each message's positions into one fixed joint order, whatever order the message lists them
in. Samples are ordered by the header stamp, the time the driver sampled the joints, by default;
``time="log"`` orders them by the time the recorder received them instead (for publishers that
leave the stamp unset). Messages on the topic that carry none of the chosen joints (a gripper
publishing on the same topic as the arm, or velocity-only messages) are skipped; a message that
carries some of the chosen joints but not all is refused, as is a repeated time with different
positions. Times are seconds from the first sample, computed from the integer nanoseconds so
no precision is lost to the epoch offset. Velocities and efforts are not read: ``fit``
differentiates the positions as it does for a CSV file without velocity columns.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from dmpkit._estimator import check_dof_names
from dmpkit.data.io import FileFormatError
from dmpkit.data.trajectory import Trajectory

JOINT_STATE = "sensor_msgs/msg/JointState"
TIME_SOURCES = ("header", "log")
_NS = 1_000_000_000


@cache
def _rosbags():
    """Return rosbags' ``AnyReader`` and a ROS 2 type store (for bags without definitions)."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise ImportError(
            "reading ROS bags needs the rosbags package: pip install 'dmpkit[recordings]' "
            f"({exc})"
        ) from None
    return AnyReader, get_typestore(Stores.ROS2_HUMBLE)


@dataclass(frozen=True)
class _Message:
    header_ns: int
    log_ns: int
    names: tuple[str, ...]
    position: np.ndarray


def bag_topics(path: str | os.PathLike) -> dict[str, str]:
    """Return the topics of a bag and their message types, ``{topic: type}``.

    Raises
    ------
    FileFormatError
        The path is not a readable bag.
    """
    with _open(Path(path)) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def read_bag(
    path: str | os.PathLike,
    topic: str | None = None,
    *,
    joints: Sequence[str] | None = None,
    time: str = "header",
    return_names: bool = False,
) -> Trajectory | tuple[Trajectory, list[str]]:
    """Read the joint positions of a ``sensor_msgs/JointState`` topic as a trajectory.

    Parameters
    ----------
    path : path-like
        A ROS 2 bag folder (``metadata.yaml`` with ``.db3`` or ``.mcap`` storage), an ``.mcap``
        or ``.db3`` file on its own, or a ROS 1 ``.bag`` file.
    topic : str, optional
        The topic, e.g. ``"/joint_states"``. Default: the bag's only ``JointState`` topic.
    joints : sequence of str, optional
        The joints to keep, in this order (the trajectory's DOF). Default: those of the first
        message with positions, in its order.
    time : {"header", "log"}
        Order and time the samples by the messages' header stamps (the default) or by the
        times the recorder logged them.
    return_names : bool
        Also return the DOF names (the joint names).

    Returns
    -------
    Trajectory or (Trajectory, list of str)
        Positions only, with times in seconds from the first sample.

    Raises
    ------
    FileFormatError
        The bag cannot be read; the topic is absent (the message lists the bag's topics) or not
        ``JointState``; a message's names and positions differ in length, repeat a name or hold
        some of the chosen joints but not all; a joint asked for is in no message; header
        stamps are unset (zero) with ``time="header"``; two samples share a time with different
        positions; fewer than 3 samples remain.
    ImportError
        ``rosbags`` is not installed.

    Examples
    --------
    >>> demo, names = read_bag("run.mcap", "/joint_states", return_names=True)  # doctest: +SKIP
    """
    if time not in TIME_SOURCES:
        raise ValueError(f"time must be one of {', '.join(TIME_SOURCES)}, got {time!r}")
    if joints is not None:
        joints = check_dof_names(joints, len(list(joints)), "joints")
    path = Path(path)
    messages, topic = _joint_states(path, topic)
    names, rows, stamps = _select(path, topic, messages, joints, time)
    order = np.argsort(np.array(stamps, dtype=np.int64), kind="stable")
    stamps = [stamps[k] for k in order]
    rows = [rows[k] for k in order]
    keep = [0]
    for k in range(1, len(stamps)):
        if stamps[k] != stamps[keep[-1]]:
            keep.append(k)
        elif not np.array_equal(rows[k], rows[keep[-1]]):
            raise FileFormatError(
                path,
                f"{topic}: two messages share the {time} time {_seconds(stamps[k])} s with "
                "different positions"
                + (" (are the header stamps set? time='log' orders by the recorder's clock)"
                   if time == "header" else ""),
            )
    if len(keep) < 3:
        raise FileFormatError(
            path, f"{topic}: at least 3 samples are needed, got {len(keep)}"
        )
    first = stamps[keep[0]]
    t = np.array([stamps[k] - first for k in keep], dtype=float) / _NS
    y = np.array([rows[k] for k in keep], dtype=float)
    if not np.all(np.isfinite(y)):
        bad = int(np.argwhere(~np.isfinite(y))[0, 1])
        raise FileFormatError(path, f"{topic}: joint {names[bad]!r} has NaN or inf positions")
    traj = Trajectory(t, y)
    return (traj, names) if return_names else traj


def _seconds(ns: int) -> str:
    return f"{ns // _NS}.{ns % _NS:09d}"


@contextmanager
def _open(path: Path):
    """Yield an open rosbags reader of ``path``; closed on leaving."""
    anyreader, typestore = _rosbags()
    if not path.exists():
        raise FileNotFoundError(errno.ENOENT, "no such file or folder", str(path))
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise FileFormatError(path, "not a ROS 2 bag folder (it has no metadata.yaml)")
    try:
        reader = anyreader([path], default_typestore=typestore)
        reader.open()
    except OSError:
        raise
    except Exception as exc:  # rosbags raises its own error types for every storage
        raise FileFormatError(path, f"not a readable ROS bag ({_one_line(exc)})") from None
    try:
        yield reader
    finally:
        reader.close()


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _joint_states(path: Path, topic: str | None) -> tuple[list[_Message], str]:
    """Every message of the JointState topic, in the bag's order, and the topic's name."""
    with _open(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        listing = ", ".join(f"{name} ({kind})" for name, kind in sorted(types.items()))
        if topic is None:
            found = sorted(name for name, kind in types.items() if kind == JOINT_STATE)
            if len(found) != 1:
                raise FileFormatError(
                    path,
                    f"{'no' if not found else 'several'} {JOINT_STATE} topics; name one with "
                    f"topic (--topic); the bag's topics: {listing or 'none'}",
                )
            topic = found[0]
        if topic not in types:
            raise FileFormatError(
                path, f"no topic {topic!r}; the bag's topics: {listing or 'none'}"
            )
        if types[topic] != JOINT_STATE:
            raise FileFormatError(
                path, f"topic {topic!r} holds {types[topic]}, not {JOINT_STATE}"
            )
        connections = [c for c in reader.connections if c.topic == topic]
        messages = []
        try:
            for connection, log_ns, raw in reader.messages(connections=connections):
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = msg.header.stamp
                messages.append(
                    _Message(
                        int(stamp.sec) * _NS + int(stamp.nanosec),
                        int(log_ns),
                        tuple(str(n) for n in msg.name),
                        np.asarray(msg.position, dtype=float),
                    )
                )
        except OSError:
            raise
        except Exception as exc:
            raise FileFormatError(
                path, f"{topic}: a message cannot be read ({_one_line(exc)})"
            ) from None
    return messages, topic


def _select(
    path: Path,
    topic: str,
    messages: list[_Message],
    joints: list[str] | None,
    time: str,
) -> tuple[list[str], list[np.ndarray], list[int]]:
    """Return the chosen joints, each kept message's positions in their order, and its time."""
    rows, stamps = [], []
    seen: set[str] = set()
    for k, msg in enumerate(messages):
        if msg.position.size == 0:
            continue  # velocities or efforts only
        where = f"{topic}: message {k} (stamp {_seconds(msg.header_ns)} s)"
        if len(msg.names) != msg.position.size:
            raise FileFormatError(
                path, f"{where} has {len(msg.names)} joint names and {msg.position.size} positions"
            )
        index = {name: j for j, name in enumerate(msg.names)}
        if len(index) != len(msg.names):
            raise FileFormatError(path, f"{where} names a joint twice: {list(msg.names)}")
        seen.update(index)
        if joints is None:
            try:
                joints = check_dof_names(list(msg.names), len(msg.names), "joints")
            except ValueError as exc:
                raise FileFormatError(path, f"{where}: {exc}") from None
        present = [j for j in joints if j in index]
        if not present:
            continue  # another publisher's joints on the same topic
        if len(present) != len(joints):
            missing = [j for j in joints if j not in index]
            raise FileFormatError(
                path, f"{where} lacks the joints {', '.join(missing)} (it has {list(msg.names)})"
            )
        if time == "header" and msg.header_ns == 0:
            raise FileFormatError(
                path,
                f"{where} has an unset (zero) header stamp; time='log' (--time log) orders the "
                "samples by the time the recorder logged them",
            )
        rows.append(msg.position[[index[j] for j in joints]])
        stamps.append(msg.header_ns if time == "header" else msg.log_ns)
    if not rows:
        if joints is not None and seen:
            absent = [j for j in joints if j not in seen]
            raise FileFormatError(
                path,
                f"{topic}: no message holds the joints {', '.join(absent)}; the topic's joints: "
                f"{', '.join(sorted(seen))}",
            )
        raise FileFormatError(path, f"{topic}: no message with joint positions")
    return list(joints), rows, stamps
