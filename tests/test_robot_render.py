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
