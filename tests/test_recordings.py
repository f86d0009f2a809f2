"""Recordings from robots: ROS 2 bags, robomimic-layout HDF5 files, pandas DataFrames.

The bags are written in each test by rosbags' own writer (``rosbags.rosbag2.Writer``), in both
storages it supports (SQLite 3 and MCAP); the HDF5 files by h5py in robomimic's layout. The
joint angles in them are synthetic (minimum-jerk reaches made here). The one real recording is
a teleoperated Panda demonstration shipped inside robosuite 1.4.1's wheel (tests/data/README.md).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP, Trajectory
from dmpkit.cli import main
from dmpkit.data import bags, frames, hdf5
from dmpkit.data.bags import bag_topics, read_bag
from dmpkit.data.frames import trajectory_from_frame, trajectory_to_frame
from dmpkit.data.hdf5 import control_rate, hdf5_demos, read_hdf5
from dmpkit.data.io import FileFormatError, read_csv
from dmpkit.data.modelfile import load_model
from dmpkit.data.recordings import read_recording, recording_kind

pd = pytest.importorskip("pandas")
h5py = pytest.importorskip("h5py")
rosbag2 = pytest.importorskip("rosbags.rosbag2")
typesys = pytest.importorskip("rosbags.typesys")

REAL = Path(__file__).parent / "data" / "robosuite-1.4.1-wipe-panda-demo.hdf5"
JOINTS = ["shoulder", "elbow", "wrist"]
NS = 1_000_000_000
STORAGES = {"mcap": rosbag2.StoragePlugin.MCAP, "db3": rosbag2.StoragePlugin.SQLITE3}


def reach(n=120, rate=100.0):
    """A synthetic three-joint reach sampled at ``rate`` Hz (made here, not recorded)."""
    t = np.arange(n) / rate
    s = minimum_jerk(t / t[-1])
    y = np.c_[0.2 + 0.9 * s, -0.4 + 0.5 * s + 0.1 * np.sin(np.pi * s), 1.3 - 0.7 * s]
    return t, y


@pytest.fixture(scope="module")
def store():
    return typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)


def joint_state(store, stamp_ns, names, position):
    types = store.types
    return types["sensor_msgs/msg/JointState"](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](
                sec=stamp_ns // NS, nanosec=stamp_ns % NS
            ),
            frame_id="",
        ),
        name=list(names),
        position=np.asarray(position, dtype=float),
        velocity=np.zeros(0),
        effort=np.zeros(0),
    )


def write_bag(path, store, storage, messages, extra_topic=True):
    """Write ``messages``, a list of ``(log_ns, stamp_ns, names, positions)``, to /joint_states.

    They are written in the list's order, with the given log times; an extra String topic
    stands beside them.
    """
    kind = "sensor_msgs/msg/JointState"
    with rosbag2.Writer(path, version=9, storage_plugin=STORAGES[storage]) as writer:
        conn = writer.add_connection("/joint_states", kind, typestore=store)
        if extra_topic:
            chat = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
            text = store.types["std_msgs/msg/String"](data="hello")
            writer.write(chat, 1, store.serialize_cdr(text, "std_msgs/msg/String"))
        for log_ns, stamp_ns, names, position in messages:
            msg = joint_state(store, stamp_ns, names, position)
            writer.write(conn, log_ns, store.serialize_cdr(msg, kind))
    return path


def storage_file(folder: Path) -> Path:
    return next(p for p in folder.iterdir() if p.suffix in (".mcap", ".db3"))


def shuffled_messages(t, y, rng, t0_ns=1_700_000_000 * NS + 123_456_789):
    """The reach as messages, each listing the joints in its own order, written out of order."""
    stamps = t0_ns + np.rint(t * NS).astype(np.int64)
    messages = []
    for i, k in enumerate(rng.permutation(len(t))):
        order = rng.permutation(len(JOINTS))
        messages.append(
            (int(t0_ns + i * 7), int(stamps[k]), [JOINTS[j] for j in order], y[k, order])
        )
    return messages, stamps


# ---------------------------------------------------------------------- ROS 2 bags


@pytest.mark.parametrize("storage", sorted(STORAGES))
def test_bag_joint_states_out_of_order_and_reordered_names(tmp_path, store, storage):
    t, y = reach()
    rng = np.random.default_rng(3)
    messages, stamps = shuffled_messages(t, y, rng)
    assert [m[1] for m in messages] != sorted(m[1] for m in messages)  # really out of order
    folder = write_bag(tmp_path / "bag", store, storage, messages)
    expected_t = (stamps - stamps[0]).astype(float) / NS
    for target in (folder, storage_file(folder)):
        traj, names = read_bag(target, "/joint_states", joints=JOINTS, return_names=True)
        assert names == JOINTS
        np.testing.assert_array_equal(traj.t, expected_t)
        np.testing.assert_array_equal(traj.y, y)
        assert traj.yd is None and traj.ydd is None
        # Default: the joints of the first message in the bag, in its order.
        default, order = read_bag(target, return_names=True)
        assert order == list(messages[0][2])
        np.testing.assert_array_equal(default.y, y[:, [JOINTS.index(n) for n in order]])
    assert bag_topics(folder) == {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/chatter": "std_msgs/msg/String",
    }


@pytest.mark.parametrize("storage", sorted(STORAGES))
def test_bag_fit_learns_the_same_model_as_the_samples(tmp_path, store, storage):
    t, y = reach()
    messages, stamps = shuffled_messages(t, y, np.random.default_rng(5))
    folder = write_bag(tmp_path / "bag", store, storage, messages)
    demo = read_bag(folder, "/joint_states", joints=JOINTS)
    direct = DiscreteDMP(20).fit(Trajectory((stamps - stamps[0]) / NS, y), names=JOINTS)
    model = DiscreteDMP(20).fit(demo, names=JOINTS)
    np.testing.assert_array_equal(model.weights_, direct.weights_)
    np.testing.assert_allclose(model.rollout(dt=0.01).y[-1], y[-1], atol=1e-3 * np.ptp(y))


def test_bag_time_sources(tmp_path, store):
    t, y = reach(30)
    # Header stamps unset (zero), log times in the order of the samples but written shuffled.
    rng = np.random.default_rng(0)
    log = 5 * NS + np.rint(t * NS).astype(np.int64)
    messages = [(int(log[k]), 0, JOINTS, y[k]) for k in rng.permutation(len(t))]
    folder = write_bag(tmp_path / "bag", store, "mcap", messages)
    with pytest.raises(FileFormatError, match=r"unset \(zero\) header stamp.*time='log'"):
        read_bag(folder, "/joint_states")
    traj = read_bag(folder, "/joint_states", time="log")
    np.testing.assert_array_equal(traj.y, y)
    np.testing.assert_array_equal(traj.t, (log - log[0]) / NS)
    with pytest.raises(ValueError, match="time must be one of header, log"):
        read_bag(folder, "/joint_states", time="receive")


def test_bag_other_publishers_duplicates_and_partial_messages(tmp_path, store):
    t, y = reach(40)
    stamps = 2 * NS + np.rint(t * NS).astype(np.int64)
    messages = []
    for k in range(len(t)):
        messages.append((int(stamps[k]), int(stamps[k]), JOINTS, y[k]))
        if k % 4 == 0:  # a gripper on the same topic, and an effort-only message
            messages.append((int(stamps[k]) + 1, int(stamps[k]) + 1, ["finger"], [0.01 * k]))
            messages.append((int(stamps[k]) + 2, int(stamps[k]) + 2, JOINTS, []))
    messages.insert(10, messages[9])  # an exact repeat is dropped
    folder = write_bag(tmp_path / "a", store, "db3", messages)
    traj = read_bag(folder, "/joint_states")
    np.testing.assert_array_equal(traj.y, y)
    finger = read_bag(folder, "/joint_states", joints=["finger"])
    assert finger.n_samples == 10
    with pytest.raises(FileFormatError, match="no message holds the joints gripper"):
        read_bag(folder, "/joint_states", joints=["gripper"])

    clash = [*messages, (int(stamps[5]), int(stamps[5]), JOINTS, y[5] + 1.0)]
    folder = write_bag(tmp_path / "b", store, "db3", clash)
    with pytest.raises(FileFormatError, match=r"share the header time 2.0.* different positions"):
        read_bag(folder, "/joint_states")

    partial = [*messages, (int(stamps[-1]) + 9, int(stamps[-1]) + 9, JOINTS[:2], y[-1, :2])]
    folder = write_bag(tmp_path / "c", store, "db3", partial)
    with pytest.raises(FileFormatError, match="lacks the joints wrist"):
        read_bag(folder, "/joint_states")

    ragged = [*messages[:5], (int(stamps[-1]) + 9, int(stamps[-1]) + 9, JOINTS, y[-1, :2])]
    folder = write_bag(tmp_path / "d", store, "db3", ragged)
    with pytest.raises(FileFormatError, match="3 joint names and 2 positions"):
        read_bag(folder, "/joint_states")


def test_bag_topics_listed_when_absent_or_wrong(tmp_path, store):
    t, y = reach(10)
    messages = [(k + 1, k + 1, JOINTS, y[k]) for k in range(len(t))]
    folder = write_bag(tmp_path / "bag", store, "mcap", messages)
    with pytest.raises(FileFormatError) as info:
        read_bag(folder, "/joint_state")
    message = str(info.value)
    assert str(folder) in message and "'/joint_state'" in message
    assert "/joint_states (sensor_msgs/msg/JointState)" in message
    assert "/chatter (std_msgs/msg/String)" in message
    with pytest.raises(FileFormatError, match="'/chatter' holds std_msgs/msg/String, not sensor"):
        read_bag(folder, "/chatter")
    few = write_bag(tmp_path / "few", store, "mcap", messages[:2], extra_topic=False)
    with pytest.raises(FileFormatError, match="at least 3 samples are needed, got 2"):
        read_bag(few, "/joint_states")


def test_not_a_bag(tmp_path):
    bad = tmp_path / "noise.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + bytes(range(200)))
    with pytest.raises(FileFormatError, match=r"noise.mcap: not a readable ROS bag"):
        read_bag(bad, "/joint_states")
    with pytest.raises(FileNotFoundError):
        read_bag(tmp_path / "absent.mcap", "/joint_states")
    (tmp_path / "folder").mkdir()
    with pytest.raises(FileFormatError, match="not a ROS 2 bag folder"):
        read_bag(tmp_path / "folder", "/joint_states")


def test_ros1_bag_is_read_too(tmp_path, store):
    rosbag1 = pytest.importorskip("rosbags.rosbag1")
    ros1 = typesys.get_typestore(typesys.Stores.ROS1_NOETIC)
    t, y = reach(20)
    path = tmp_path / "old.bag"
    kind = "sensor_msgs/msg/JointState"
    with rosbag1.Writer(path) as writer:
        conn = writer.add_connection("/joint_states", kind, typestore=ros1)
        types = ros1.types
        for k in reversed(range(len(t))):  # written in reverse, sorted by stamp on reading
            stamp = 3 * NS + round(t[k] * NS)
            msg = types[kind](
                header=types["std_msgs/msg/Header"](
                    seq=k,
                    stamp=types["builtin_interfaces/msg/Time"](sec=stamp // NS, nanosec=stamp % NS),
                    frame_id="",
                ),
                name=JOINTS,
                position=y[k],
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            writer.write(conn, stamp, ros1.serialize_ros1(msg, kind))
    traj = read_bag(path, "/joint_states")
    np.testing.assert_array_equal(traj.y, y)
    np.testing.assert_allclose(traj.t, t, atol=1e-9)


# ---------------------------------------------------------------------- HDF5 (robomimic layout)


def write_robomimic(path, demos, control_freq=20):
    """An HDF5 file in robomimic's layout (data made here); ``demos`` maps names to arrays."""
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        if control_freq is not None:
            env_kwargs = {"control_freq": control_freq, "robots": ["Panda"]}
            data.attrs["env_args"] = json.dumps(
                {"env_name": "Lift", "type": 1, "env_kwargs": env_kwargs}
            )
        data.attrs["total"] = sum(len(q) for q in demos.values())
        for name, q in demos.items():
            group = data.create_group(name)
            group.attrs["num_samples"] = len(q)
            group.create_dataset("actions", data=np.diff(q, axis=0, prepend=q[:1])[:, :6])
            group.create_dataset("obs/robot0_joint_pos", data=q.astype(np.float32))
            group.create_dataset("obs/robot0_eef_pos", data=q[:, :3])
            group.create_dataset("obs/agentview_image", data=np.zeros((len(q), 4, 4, 3), np.uint8))
            group.create_dataset("dones", data=np.zeros(len(q), dtype=bool))
            group.create_dataset("rewards", data=np.zeros(len(q)))
        f.create_group("mask").create_dataset("train", data=np.array(list(demos), dtype="S"))
    return path


def panda_reach(n=60):
    s = minimum_jerk(np.linspace(0, 1, n))
    start = np.array([0.0, 0.2, 0.0, -2.6, 0.0, 2.9, 0.8])
    return start + np.outer(s, [0.3, 1.0, 0.0, 1.1, -0.1, 0.1, -0.9])


def test_hdf5_robomimic_layout(tmp_path):
    q = panda_reach()
    path = write_robomimic(tmp_path / "demo.hdf5", {"demo_0": q, "demo_1": q[:40], "demo_10": q})
    assert hdf5_demos(path) == ["demo_0", "demo_1", "demo_10"]
    assert control_rate(path) == 20.0
    traj, names = read_hdf5(path, "demo_0", "obs/robot0_joint_pos", return_names=True)
    assert names == [f"robot0_joint_pos_{j}" for j in range(7)]
    np.testing.assert_array_equal(traj.y, q.astype(np.float32).astype(float))
    np.testing.assert_array_equal(traj.t, np.arange(len(q)) / 20.0)
    # An explicit step or rate takes precedence over the file's control frequency.
    np.testing.assert_array_equal(
        read_hdf5(path, "demo_1", "obs/robot0_eef_pos", dt=0.01).t, np.arange(40) * 0.01
    )
    np.testing.assert_array_equal(
        read_hdf5(path, "demo_1", "actions", rate=50).t, np.arange(40) / 50
    )
    picked, labels = read_hdf5(
        path, "demo_0", "obs/robot0_joint_pos", columns=[3, 0], return_names=True
    )
    assert labels == ["robot0_joint_pos_3", "robot0_joint_pos_0"]
    np.testing.assert_array_equal(picked.y, traj.y[:, [3, 0]])
    with pytest.raises(ValueError, match="dt or rate, not both"):
        read_hdf5(path, "demo_0", "actions", dt=0.05, rate=20)
    with pytest.raises(ValueError, match="rate must be"):
        read_hdf5(path, "demo_0", "actions", rate=-20)
    with pytest.raises(ValueError, match="out of range"):
        read_hdf5(path, "demo_0", "actions", columns=[6])


def test_hdf5_refusals_list_what_the_file_has(tmp_path):
    q = panda_reach()
    path = write_robomimic(tmp_path / "demo.hdf5", {"demo_2": q, "demo_10": q})
    with pytest.raises(FileFormatError, match=r"no demonstration 'demo_0'.*demo_2, demo_10$"):
        read_hdf5(path, "demo_0", "actions")
    with pytest.raises(FileFormatError, match=r"name the demonstration.*demo_2, demo_10"):
        read_hdf5(path, key="actions")
    with pytest.raises(FileFormatError) as info:
        read_hdf5(path, "demo_2", "obs/robot0_joint_vel")
    message = str(info.value)
    assert message.startswith(f"{path}: no dataset 'obs/robot0_joint_vel' in demo_2")
    for key in ("actions", "obs/robot0_joint_pos", "obs/robot0_eef_pos", "rewards"):
        assert key in message
    with pytest.raises(FileFormatError, match=r"name the dataset.*obs/robot0_joint_pos"):
        read_hdf5(path, "demo_2")
    with pytest.raises(FileFormatError, match=r"uint8 of shape \(60, 4, 4, 3\)"):
        read_hdf5(path, "demo_2", "obs/agentview_image")
    with pytest.raises(FileFormatError, match="demo_2/dones holds bool"):
        read_hdf5(path, "demo_2", "dones")

    bare = write_robomimic(tmp_path / "bare.hdf5", {"demo_0": q}, control_freq=None)
    assert control_rate(bare) is None
    with pytest.raises(FileFormatError, match=r"no control frequency.*--dt or --rate"):
        read_hdf5(bare, "demo_0", "actions")
    assert read_hdf5(bare, key="actions", rate=10).duration == pytest.approx(5.9)

    with h5py.File(tmp_path / "nan.h5", "w") as f:
        f.create_dataset("data/demo_0/obs/q", data=np.c_[q[:, 0], np.where(q[:, 1] > 1, np.nan, 0)])
    with pytest.raises(FileFormatError, match=r"NaN or inf in row \d+, column q_1"):
        read_hdf5(tmp_path / "nan.h5", "demo_0", "obs/q", rate=20)
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.create_dataset("episodes/0", data=q)
    with pytest.raises(FileFormatError, match=r"no 'data' group.*entries: episodes"):
        read_hdf5(tmp_path / "other.h5", "demo_0", "obs/q", rate=20)
    (tmp_path / "text.hdf5").write_text("not hdf5\n")
    with pytest.raises(FileFormatError, match=r"text.hdf5: not a readable HDF5 file"):
        read_hdf5(tmp_path / "text.hdf5", "demo_0", "actions", rate=20)


def test_real_robosuite_panda_demonstration():
    # Seven joint angles of a teleoperated Panda, from the flattened MuJoCo state
    # [time, qpos (7), qvel (7)] that robosuite recorded every control step.
    assert hdf5_demos(REAL) == ["demo_1"]
    q, names = read_hdf5(REAL, key="states", rate=20, columns=slice(1, 8), return_names=True)
    assert q.n_dof == 7 and q.n_samples == 174 and names[0] == "states_1"
    # The recorded simulation clock (column 0) agrees with the control-step times.
    clock = read_hdf5(REAL, key="states", rate=20, columns=[0]).y[:, 0]
    np.testing.assert_allclose(clock - clock[0], q.t, atol=1e-9)
    # The recorded velocities (columns 8-14) are those of the angles, within discretisation.
    qd = read_hdf5(REAL, key="states", rate=20, columns=slice(8, 15)).y
    slope = np.gradient(q.y, q.t, axis=0)
    corr = [np.corrcoef(slope[:, j], qd[:, j])[0, 1] for j in range(7)]
    assert min(corr) > 0.9, corr
    # A DMP learned from it replays the recorded joint path.
    model = DiscreteDMP(60).fit(q, names=names)
    replay = model.rollout(dt=0.05, t_end=q.duration)
    error = np.max(np.abs(replay.y[: q.n_samples] - q.y)) / q.extent
    assert error < 0.01, error  # measured: 0.0033 of the largest joint range


# ---------------------------------------------------------------------- DataFrames


@pytest.mark.parametrize("derivatives", [(), ("yd",), ("yd", "ydd")])
def test_frame_round_trip_is_exact(tmp_path, derivatives):
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(1e-3, 0.1, 25)) - 0.3
    arrays = {k: rng.normal(size=(25, 2)) * 10.0 ** rng.integers(-8, 8) for k in derivatives}
    traj = Trajectory(t, rng.normal(size=(25, 2)) / 3.0, **arrays)
    frame = trajectory_to_frame(traj, ["hip", "knee"])
    expected = ["t", "hip", "knee"] + [
        f"{k}_{n}" for k in derivatives for n in ("hip", "knee")
    ]
    assert list(frame.columns) == expected
    back, names = trajectory_from_frame(frame, return_names=True)
    assert back == traj and names == ["hip", "knee"]
    # Columns in any order (the DOF in the order of the position columns).
    swapped, names = trajectory_from_frame(frame[expected[::-1]], return_names=True)
    assert names == ["knee", "hip"]
    assert swapped == Trajectory(
        traj.t, *(None if a is None else a[:, ::-1] for a in (traj.y, traj.yd, traj.ydd))
    )
    # The frame's CSV is a dmpkit CSV.
    frame.to_csv(tmp_path / "f.csv", index=False)
    assert read_csv(tmp_path / "f.csv") == traj
    assert list(trajectory_to_frame(traj).columns)[:3] == ["t", "y0", "y1"]


def test_frame_time_from_index_or_named_column():
    t = np.linspace(0.0, 2.0, 11)
    y = np.sin(t)
    frame = pd.DataFrame({"angle": y}, index=pd.Index(t, name="seconds"))
    np.testing.assert_array_equal(trajectory_from_frame(frame, time=None).t, t)
    stamps = pd.to_datetime(1_700_000_000 * NS + np.arange(11) * 200_000_000, utc=True)
    frame = pd.DataFrame({"stamp": stamps, "angle": y})
    np.testing.assert_allclose(
        trajectory_from_frame(frame, time="stamp").t, np.arange(11) * 0.2, rtol=0, atol=1e-15
    )
    lags = pd.to_timedelta(np.arange(11) * 250, unit="ms")
    np.testing.assert_array_equal(
        trajectory_from_frame(pd.DataFrame({"angle": y}, index=lags), time=None).t,
        np.arange(11) * 0.25,
    )


def test_frame_refusals():
    frame = pd.DataFrame({"t": [0.0, 0.1, 0.2], "x": [1.0, np.nan, 2.0]})
    with pytest.raises(ValueError, match=r"column 'x' has a missing .* row 1"):
        trajectory_from_frame(frame)
    with pytest.raises(ValueError, match=r"no time column 'time'; its columns: t, x"):
        trajectory_from_frame(frame, time="time")
    with pytest.raises(TypeError, match="column 'x' must hold real numbers"):
        trajectory_from_frame(pd.DataFrame({"t": [0.0, 1.0, 2.0], "x": ["a", "b", "c"]}))
    with pytest.raises(TypeError, match="labels must be strings"):
        trajectory_from_frame(pd.DataFrame(np.ones((3, 2))), time=None)
    with pytest.raises(ValueError, match="missing yd_y"):
        trajectory_from_frame(
            pd.DataFrame({"t": [0.0, 1, 2], "x": [0.0, 1, 2], "y": [0.0, 1, 2], "yd_x": [1.0] * 3})
        )
    with pytest.raises(ValueError, match="strictly increasing"):
        trajectory_from_frame(pd.DataFrame({"t": [0.0, 2.0, 1.0], "x": [0.0, 1, 2]}))
    with pytest.raises(TypeError, match="pandas DataFrame"):
        trajectory_from_frame({"t": [0, 1, 2], "x": [0, 1, 2]})
    traj = Trajectory(np.arange(3.0), np.zeros((3, 1)))
    with pytest.raises(ValueError, match="must not be 't'"):
        trajectory_to_frame(traj, ["t"])
    with pytest.raises(ValueError, match="one name per DOF"):
        trajectory_to_frame(traj, ["a", "b"])


# ---------------------------------------------------------------------- dispatch and CLI


def run(*argv) -> int:
    return main([str(a) for a in argv])


def test_recording_kind_and_misplaced_options(tmp_path, store):
    assert recording_kind("a.MCAP") == "bag" and recording_kind("x.db3") == "bag"
    assert recording_kind("demo.h5") == "hdf5" and recording_kind("demo.csv") == "trajectory"
    assert recording_kind(tmp_path) == "bag"
    with pytest.raises(ValueError, match=r"topic applies to ROS bags .* not to demo.csv"):
        read_recording("demo.csv", topic="/joint_states")
    with pytest.raises(ValueError, match="key applies to HDF5 files"):
        read_recording("x.mcap", key="actions")
    with pytest.raises(TypeError, match="unknown recording options: colour"):
        read_recording("x.mcap", colour="red")


@pytest.mark.parametrize("storage", sorted(STORAGES))
def test_cli_fit_from_a_bag(tmp_path, store, storage, capsys):
    t, y = reach()
    messages, _ = shuffled_messages(t, y, np.random.default_rng(11))
    folder = write_bag(tmp_path / "bag", store, storage, messages)
    single = storage_file(folder)
    for i, source in enumerate((single, folder)):
        out = tmp_path / f"m{i}.json"
        argv = ["fit", source, "--topic", "/joint_states", "--joints", *JOINTS, "-o", out]
        assert run(*argv, "--basis", "20") == 0
        model = load_model(out)
        assert model.dof_names_ == JOINTS
        np.testing.assert_allclose(model.goal_, y[-1])
    assert run("fit", single, "--topic", "/joint_state", "-o", tmp_path / "x.json") == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("dmpkit fit: error: ")
    assert str(single) in err and "'/joint_state'" in err and "/joint_states (" in err
    assert run("fit", single, "--demo", "demo_0", "-o", tmp_path / "x.json") == 1
    assert "--demo applies to HDF5 files" in capsys.readouterr().err


def test_cli_fit_from_hdf5(tmp_path, capsys):
    q = panda_reach()
    path = write_robomimic(tmp_path / "demo.hdf5", {"demo_0": q, "demo_1": q})
    out = tmp_path / "m.json"
    argv = ["fit", path, "--demo", "demo_0", "--key", "obs/robot0_joint_pos", "-o", out]
    assert run(*argv, "--basis", "20") == 0
    model = load_model(out)
    assert model.dof_names_[0] == "robot0_joint_pos_0" and model.weights_.shape == (7, 20)
    assert model.duration_ == pytest.approx((len(q) - 1) / 20)
    assert run("fit", path, "--demo", "demo_9", "--key", "actions", "-o", out) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no demonstration 'demo_9'" in err and "demo_0, demo_1" in err
    assert run("fit", path, "--demo", "demo_0", "--key", "obs/joints", "-o", out) == 1
    err = capsys.readouterr().err
    assert "no dataset 'obs/joints' in demo_0" in err and "obs/robot0_joint_pos" in err
    assert run("fit", REAL, "--key", "joint_torques", "-o", out) == 1
    assert "--dt or --rate" in capsys.readouterr().err
    assert run("fit", REAL, "--key", "joint_torques", "--rate", "20", "-o", out) == 0
    assert run("fit", tmp_path / "demo.csv", "--topic", "/js", "-o", out) == 1
    assert "--topic applies to ROS bags" in capsys.readouterr().err


# ---------------------------------------------------------------------- optional imports


def test_missing_packages_name_the_extra(monkeypatch, tmp_path):
    for module, blocked, call in (
        (bags, "rosbags", lambda: read_bag(tmp_path / "x.mcap", "/joint_states")),
        (hdf5, "h5py", lambda: read_hdf5(tmp_path / "x.hdf5", "demo_0", "actions")),
        (frames, "pandas", lambda: trajectory_to_frame(Trajectory([0, 1, 2], [0, 1, 2]))),
    ):
        cached = {"bags": bags._rosbags, "hdf5": hdf5._h5py, "frames": frames._pandas}
        loader = cached[module.__name__.rsplit(".", 1)[-1]]
        loader.cache_clear()
        with monkeypatch.context() as patch:
            for name in list(sys.modules):
                if name == blocked or name.startswith(blocked + "."):
                    patch.delitem(sys.modules, name)
            patch.setitem(sys.modules, blocked, None)
            with pytest.raises(ImportError, match=r"pip install 'dmpkit\[recordings\]'"):
                call()
        loader.cache_clear()


@pytest.mark.slow
def test_the_core_and_the_cli_import_without_the_recording_packages(tmp_path):
    code = (
        "import sys\n"
        "for name in ('rosbags', 'h5py', 'pandas'):\n"
        "    sys.modules[name] = None\n"
        "import dmpkit, dmpkit.cli, dmpkit.data.recordings, dmpkit.data.frames\n"
        "from dmpkit.data.io import write_csv\n"
        "import numpy as np\n"
        "t = np.linspace(0, 1, 50)\n"
        f"write_csv({str(tmp_path / 'd.csv')!r}, dmpkit.Trajectory(t, t**2))\n"
        f"sys.exit(dmpkit.cli.main(['fit', {str(tmp_path / 'd.csv')!r}, '-o', "
        f"{str(tmp_path / 'm.json')!r}, '--basis', '10']))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "m.json").exists()
