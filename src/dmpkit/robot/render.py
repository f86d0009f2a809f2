"""Headless pictures of the simulated robots: PNG frames and animated GIFs.

Rendering uses ``mujoco.Renderer`` (offscreen OpenGL). On a machine without a display set
``MUJOCO_GL=egl`` before ``mujoco`` is first imported (importing :mod:`dmpkit.robot` first does it);
Debian needs the packages ``libegl1``, ``libegl-mesa0`` and ``libgl1-mesa-dri``. Images are
``uint8`` arrays of shape (height, width, 3); files are written with Pillow.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from dmpkit._validation import as_float_array, positive_float, positive_int

#: Camera presets: azimuth and elevation (degrees) and distance in units of the model's extent,
#: looking at the model's centre (``model.stat.center``) unless a ``lookat`` is given.
CAMERA_PRESETS: dict[str, dict[str, float]] = {
    "front": {"azimuth": 180.0, "elevation": -10.0, "distance": 1.6},
    "side": {"azimuth": 90.0, "elevation": -10.0, "distance": 1.6},
    "back": {"azimuth": 0.0, "elevation": -15.0, "distance": 1.6},
    "top": {"azimuth": 180.0, "elevation": -89.0, "distance": 1.8},
    "iso": {"azimuth": 135.0, "elevation": -25.0, "distance": 1.7},
}


def make_camera(model: mujoco.MjModel, preset: str | dict = "iso", *, lookat=None):
    """A free ``mujoco.MjvCamera`` from a preset name of :data:`CAMERA_PRESETS` or a dict with
    ``azimuth``, ``elevation``, ``distance`` (in model extents) and optionally ``lookat``."""
    if isinstance(preset, str):
        if preset not in CAMERA_PRESETS:
            raise ValueError(
                f"preset must be one of {', '.join(map(repr, CAMERA_PRESETS))}, got {preset!r}"
            )
        spec = dict(CAMERA_PRESETS[preset])
    elif isinstance(preset, dict):
        spec = {**CAMERA_PRESETS["iso"], **preset}
    else:
        raise TypeError(f"preset must be a name or a dict, got {type(preset).__name__}")
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth = float(spec["azimuth"])
    cam.elevation = float(spec["elevation"])
    cam.distance = positive_float(spec["distance"], "distance") * float(model.stat.extent)
    target = spec.get("lookat", lookat)
    cam.lookat[:] = model.stat.center if target is None else as_float_array(target, "lookat")
    return cam


class FrameRenderer:
    """An offscreen renderer for one model; use as a context manager to free the GL context.

    Parameters
    ----------
    model : mujoco.MjModel
    width, height : int
        Frame size in pixels (at most the model's offscreen buffer, 1280 x 960 in this package's
        models).
    camera : str or dict
        Default camera (see :func:`make_camera`).
    """

    def __init__(
        self, model: mujoco.MjModel, width: int = 480, height: int = 360, camera="iso"
    ) -> None:
        self.model = model
        self.width = positive_int(width, "width")
        self.height = positive_int(height, "height")
        self.camera = (
            make_camera(model, camera) if not isinstance(camera, mujoco.MjvCamera) else camera
        )
        self._renderer = None
        self._egl = None
        try:
            if _needs_own_egl():
                self._egl = _EGLTarget(model, self.width, self.height)
            else:
                self._renderer = mujoco.Renderer(model, self.height, self.width)
        except Exception as exc:
            raise RuntimeError(
                "offscreen rendering failed. On a machine without a display set MUJOCO_GL=egl "
                "before mujoco is first imported (importing dmpkit.robot first does it) and "
                "install libegl1, libegl-mesa0 and libgl1-mesa-dri; mujoco was imported with "
                f"MUJOCO_GL={_backend_at_import()!r}. Cause: {exc}"
            ) from exc

    def render(self, data: mujoco.MjData, camera=None) -> np.ndarray:
        """The scene of ``data`` (kinematics must be current) as an (H, W, 3) uint8 image."""
        if camera is None:
            cam = self.camera
        elif isinstance(camera, mujoco.MjvCamera):
            cam = camera
        else:
            cam = make_camera(self.model, camera)
        if self._egl is not None:
            return self._egl.render(data, cam)
        self._renderer.update_scene(data, camera=cam)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._egl is not None:
            self._egl.close()
            self._egl = None

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def render_frame(
    model: mujoco.MjModel, data: mujoco.MjData, *, camera="iso", width=480, height=360
) -> np.ndarray:
    """One image of the current state of ``data``."""
    with FrameRenderer(model, width, height, camera) as renderer:
        return renderer.render(data)


def render_qpos(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    *,
    camera="iso",
    width: int = 480,
    height: int = 360,
) -> list[np.ndarray]:
    """Images of a sequence of full configurations ``qpos`` (T, nq)."""
    qpos = as_float_array(qpos, "qpos", ndim=2)
    if qpos.shape[1] != model.nq:
        raise ValueError(f"qpos must have {model.nq} columns (model.nq), got {qpos.shape[1]}")
    data = mujoco.MjData(model)
    frames = []
    with FrameRenderer(model, width, height, camera) as renderer:
        for row in qpos:
            data.qpos[:] = row
            mujoco.mj_kinematics(model, data)
            frames.append(renderer.render(data))
    return frames


def save_png(frame: np.ndarray, path: str | Path) -> Path:
    """Write one (H, W, 3) uint8 image as PNG."""
    path = Path(path)
    Image.fromarray(_as_image(frame, "frame")).save(path, format="PNG")
    return path


def save_gif(frames: Iterable[np.ndarray], path: str | Path, *, fps: float = 25.0) -> Path:
    """Write frames as an endlessly looping animated GIF at ``fps`` frames per second."""
    images = [Image.fromarray(_as_image(f, "frames")) for f in frames]
    if not images:
        raise ValueError("frames must hold at least one image")
    fps = positive_float(fps, "fps")
    path = Path(path)
    images[0].save(
        path,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=max(round(1000.0 / fps), 20),
        loop=0,
    )
    return path


def animate_log(
    model: mujoco.MjModel,
    log,
    path: str | Path,
    *,
    fps: float = 25.0,
    camera="iso",
    width: int = 320,
    height: int = 240,
) -> Path:
    """An animated GIF of an :class:`~dmpkit.robot.loop.ExecutionLog` (its recorded ``qpos``),
    subsampled to ``fps``."""
    fps = positive_float(fps, "fps")
    t = np.asarray(log.t)
    if t.size == 0:
        raise ValueError("log holds no ticks")
    times = np.arange(t[0], t[-1] + 1e-12, 1.0 / fps)
    rows = np.clip(np.searchsorted(t, times), 0, t.size - 1)
    frames = render_qpos(model, log.qpos[rows], camera=camera, width=width, height=height)
    return save_gif(frames, path, fps=fps)


def _needs_own_egl() -> bool:
    """True on a Linux machine without a display where mujoco was imported with its default
    (GLFW) backend, because ``MUJOCO_GL`` was set too late or not at all: ``mujoco.Renderer``
    would then fail, so an EGL context is made directly (``mujoco.egl``)."""
    if sys.platform != "linux" or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return False
    return _backend_at_import().lower().strip() in ("", "glfw", "enable", "enabled", "on", "1")


class _EGLTarget:
    """Offscreen rendering through an EGL context made here, with MuJoCo's public rendering
    calls (``mjv_updateScene``, ``mjr_render``, ``mjr_readPixels``)."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        from mujoco.egl import GLContext

        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(
                f"width x height must fit the model's offscreen buffer "
                f"({model.vis.global_.offwidth} x {model.vis.global_.offheight})"
            )
        self.model = model
        self.context = GLContext(width, height)
        self.context.make_current()
        self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.mjr)
        self.scene = mujoco.MjvScene(model, maxgeom=10000)
        self.option = mujoco.MjvOption()
        self.perturb = mujoco.MjvPerturb()
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.pixels = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData, camera: mujoco.MjvCamera) -> np.ndarray:
        self.context.make_current()
        mujoco.mjv_updateScene(
            self.model,
            data,
            self.option,
            self.perturb,
            camera,
            mujoco.mjtCatBit.mjCAT_ALL.value,
            self.scene,
        )
        mujoco.mjr_render(self.rect, self.scene, self.mjr)
        mujoco.mjr_readPixels(self.pixels, None, self.rect, self.mjr)
        return np.flipud(self.pixels).copy()  # OpenGL rows run bottom-up

    def close(self) -> None:
        self.mjr.free()
        self.context.free()


def _backend_at_import() -> str:
    """The ``MUJOCO_GL`` value mujoco read when it was imported (for error messages)."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:
        return os.environ.get("MUJOCO_GL", "")
    return str(getattr(gl_context, "_MUJOCO_GL", os.environ.get("MUJOCO_GL", "")))


def _as_image(frame, name: str) -> np.ndarray:
    arr = np.asarray(frame)
    if arr.ndim != 3 or arr.shape[2] not in (3, 4):
        raise ValueError(f"{name} must be (H, W, 3) or (H, W, 4) images, got shape {arr.shape}")
    if arr.dtype != np.uint8:
        raise TypeError(f"{name} must be uint8 images, got {arr.dtype}")
    return arr
