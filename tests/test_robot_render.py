"""One tiny headless frame, a PNG and a GIF (rendering needs EGL; see docs/robot.md).

``MUJOCO_GL`` must be set before mujoco is first imported: scripts/test.sh sets it for the whole
suite, and this module sets it for a run of this file alone.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import ctypes.util

import mujoco
import numpy as np
import pytest
from PIL import Image

from dmpkit.robot import (
    CAMERA_PRESETS,
    arm_model,
    make_camera,
    render_frame,
    save_gif,
    save_png,
)


def _egl_missing() -> bool:
    """Only a machine without an EGL library at all may skip; anything else must render."""
    return os.environ.get("MUJOCO_GL", "egl") == "egl" and ctypes.util.find_library("EGL") is None


@pytest.mark.slow
@pytest.mark.skipif(
    _egl_missing(),
    reason="no libEGL on this machine (install libegl1, "
    "libegl-mesa0 and libgl1-mesa-dri, as scripts/test.sh does)",
)
def test_tiny_frame_png_and_gif(tmp_path):
    model = arm_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    frame = render_frame(model, data, camera="front", width=32, height=24)
    assert frame.shape == (24, 32, 3) and frame.dtype == np.uint8
    assert frame.std() > 1.0  # a scene, not a blank buffer
    png = save_png(frame, tmp_path / "arm.png")
    np.testing.assert_array_equal(np.asarray(Image.open(png).convert("RGB")), frame)
    gif = save_gif([frame, frame[::-1].copy()], tmp_path / "arm.gif", fps=10)
    with Image.open(gif) as im:
        assert im.n_frames == 2


def test_camera_presets_and_bad_names():
    model = arm_model()
    for name in CAMERA_PRESETS:
        cam = make_camera(model, name)
        assert cam.distance > 0
    cam = make_camera(model, {"azimuth": 30.0, "lookat": [0, 0, 1]})
    np.testing.assert_allclose(cam.lookat, [0, 0, 1])
    with pytest.raises(ValueError, match="preset"):
        make_camera(model, "fisheye")
    with pytest.raises(TypeError, match="uint8"):
        save_png(np.zeros((4, 4, 3)), "unused.png")


def test_framing_camera_aims_at_the_robot_not_the_model_centre():
    from dmpkit.robot import framing_camera, humanoid_drummer_model, robot_bodies

    model = humanoid_drummer_model()
    bodies = robot_bodies(model)
    assert "pelvis" in bodies and "right_hand" in bodies
    assert "drum" not in bodies and "cymbal" not in bodies  # static props are left out
    cam = framing_camera(model, preset="front")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_kinematics(model, data)
    robot = [model.body(b).id for b in bodies]
    lo, hi = data.xpos[robot].min(axis=0), data.xpos[robot].max(axis=0)
    assert np.all(cam.lookat >= lo - 0.05) and np.all(cam.lookat <= hi + 0.05)
    # The robot's whole height fits the vertical field of view.
    half = np.deg2rad(model.vis.global_.fovy) / 2
    assert cam.distance * np.tan(half) >= 0.5 * (hi[2] - lo[2])
    # Framing the hands and the instruments gives a smaller, different view.
    near = framing_camera(model, preset="front", bodies=["right_hand", "left_hand", "drum"])
    assert near.distance < cam.distance
    with pytest.raises(ValueError, match="no body"):
        framing_camera(model, bodies=["tail"])


@pytest.mark.skipif(_egl_missing(), reason="no libEGL on this machine")
def test_video_is_mp4_when_imageio_ffmpeg_is_installed_else_gif(tmp_path):
    from dmpkit.robot import mp4_available, save_video

    frames = [np.full((24, 32, 3), k * 40, dtype=np.uint8) for k in range(5)]
    path = save_video(frames, tmp_path / "clip.mp4", fps=10)
    assert path.exists() and path.stat().st_size > 0
    if mp4_available():
        assert path.suffix == ".mp4"
        assert path.read_bytes()[4:8] == b"ftyp"  # an ISO media file
    else:
        assert path.suffix == ".gif"
    assert save_video(frames, tmp_path / "clip.gif").suffix == ".gif"
    if mp4_available():
        from dmpkit.robot import save_mp4

        with pytest.raises(ValueError, match="even"):
            save_mp4([np.zeros((5, 5, 3), np.uint8)], tmp_path / "odd.mp4")
