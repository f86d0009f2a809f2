"""Headless pictures of the simulated robots: PNG frames, MP4 videos and animated GIFs.

Rendering uses ``mujoco.Renderer`` (offscreen OpenGL). On a machine without a display set
``MUJOCO_GL=egl`` before ``mujoco`` is first imported (importing :mod:`dmpkit.robot` first does it);
Debian needs the packages ``libegl1``, ``libegl-mesa0`` and ``libgl1-mesa-dri``. Images are
``uint8`` arrays of shape (height, width, 3); pictures are written with Pillow, MP4 videos with
``imageio-ffmpeg`` (part of the ``robot`` extra; without it videos fall back to GIF).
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


def camera_spec(preset: str | dict) -> dict:
    """Return the camera settings of a preset name, or of a dict over the ``"iso"`` preset."""
    if isinstance(preset, str):
        if preset not in CAMERA_PRESETS:
            raise ValueError(
                f"preset must be one of {', '.join(map(repr, CAMERA_PRESETS))}, got {preset!r}"
            )
        return dict(CAMERA_PRESETS[preset])
    if isinstance(preset, dict):
        return {**CAMERA_PRESETS["iso"], **preset}
    raise TypeError(f"preset must be a name or a dict, got {type(preset).__name__}")

def robot_bodies(model: mujoco.MjModel) -> tuple[str, ...]:
    """Names of the bodies of the model's moving kinematic trees.

    Every body whose root (the child of the world it hangs from) carries at least one degree of
    freedom somewhere below it. Static props welded to the world (a drum, a table) are left out.
    """
    dofs = np.zeros(model.nbody, dtype=int)
    for b in range(1, model.nbody):
        dofs[model.body_rootid[b]] += int(model.body_dofnum[b])
    return tuple(
        model.body(b).name for b in range(1, model.nbody) if dofs[model.body_rootid[b]] > 0
    )


def _subtree(model: mujoco.MjModel, names) -> np.ndarray:
    """Ids of the named bodies and all their descendants."""
    if isinstance(names, str):
        raise TypeError("bodies must be a sequence of body names, got a string")
    roots = set()
    for name in names:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise ValueError(f"bodies: the model has no body {name!r}")
        roots.add(b)
    keep = []
    for b in range(model.nbody):
        a = b
        while a > 0 and a not in roots:
            a = model.body_parentid[a]
        if a in roots:
            keep.append(b)
    return np.array(keep, dtype=int)


def framing_camera(
    model: mujoco.MjModel,
    qpos=None,
    preset: str | dict = "iso",
    *,
    bodies=None,
    sites=(),
    margin: float = 1.1,
):
    """Return a free camera aimed at the robot (or at given bodies and sites) that fits it in view.

    The framed points are the centres of the geoms of ``bodies`` and their subtrees (default
    :func:`robot_bodies`, the moving parts) with their bounding radii, and the ``sites``, over
    every configuration of ``qpos`` (one (nq,) configuration or a (T, nq) sequence; default the
    first keyframe, or zeros). The camera looks at the centre of their bounding box from the
    preset's direction, at the distance where the bounding sphere fills the vertical field of
    view times ``margin``. Planes (floors) are never framed.
    """
    spec = camera_spec(preset)
    margin = positive_float(margin, "margin")
    if qpos is None:
        qpos = model.key_qpos[0] if model.nkey > 0 else model.qpos0
    qpos = np.atleast_2d(as_float_array(qpos, "qpos"))
    if qpos.ndim != 2 or qpos.shape[1] != model.nq:
        raise ValueError(f"qpos must have {model.nq} values (model.nq) per configuration")
    ids = _subtree(model, robot_bodies(model) if bodies is None else bodies)
    geoms = np.array(
        [
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] in set(ids.tolist())
            and int(model.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_PLANE)
        ],
        dtype=int,
    )
    site_ids = []
    for name in [sites] if isinstance(sites, str) else sites:
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ValueError(f"sites: the model has no site {name!r}")
        site_ids.append(sid)
    if geoms.size == 0 and not site_ids:
        raise ValueError("nothing to frame: the bodies have no geoms and no sites were given")
    data = mujoco.MjData(model)
    lo, hi, points = np.full(3, np.inf), np.full(3, -np.inf), []
    for row in qpos:
        data.qpos[:] = row
        mujoco.mj_kinematics(model, data)
        centres = np.vstack([data.geom_xpos[geoms], data.site_xpos[site_ids]])
        radii = np.concatenate([model.geom_rbound[geoms], np.zeros(len(site_ids))])
        lo = np.minimum(lo, (centres - radii[:, None]).min(axis=0))
        hi = np.maximum(hi, (centres + radii[:, None]).max(axis=0))
        points.append((centres, radii))
    centre = 0.5 * (lo + hi)
    radius = max(float((np.linalg.norm(c - centre, axis=1) + r).max()) for c, r in points)
    fovy = np.deg2rad(float(model.vis.global_.fovy))
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth = float(spec["azimuth"])
    cam.elevation = float(spec["elevation"])
    cam.distance = margin * max(radius, 1e-3) / np.sin(0.5 * fovy)
    cam.lookat[:] = centre
    return cam


def make_camera(model: mujoco.MjModel, preset: str | dict = "iso", *, lookat=None):
    """Return a free ``mujoco.MjvCamera`` from a preset.

    The preset is a name of :data:`CAMERA_PRESETS` or a dict with ``azimuth``, ``elevation``,
    ``distance`` (in model extents) and optionally ``lookat``.
    """
    spec = camera_spec(preset)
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
        """Return the scene of ``data`` (kinematics must be current) as an (H, W, 3) uint8 image."""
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
        """Release the renderer's OpenGL context (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._egl is not None:
            self._egl.close()
            self._egl = None

    def __enter__(self) -> FrameRenderer:
        """Return this renderer, for a ``with`` block."""
        return self

    def __exit__(self, *exc) -> None:
        """Close the renderer at the end of a ``with`` block."""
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


def mp4_available() -> bool:
    """Return whether MP4 videos can be written (``imageio-ffmpeg`` and its ffmpeg installed)."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return False
    return True


def save_mp4(frames: Iterable[np.ndarray], path: str | Path, *, fps: float = 25.0) -> Path:
    """Write frames as an H.264 MP4 video (``imageio-ffmpeg``).

    Frame sizes must be even and equal (H.264 in ``yuv420p``). Raises ``RuntimeError`` without
    ``imageio-ffmpeg``.
    """
    fps = positive_float(fps, "fps")
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise RuntimeError(
            "MP4 needs imageio-ffmpeg: pip install 'dmpkit[robot]' (or save_gif)"
        ) from exc
    path = Path(path)
    writer = None
    size = None
    try:
        for frame in frames:
            img = np.ascontiguousarray(_as_image(frame, "frames")[:, :, :3])
            if size is None:
                size = (img.shape[1], img.shape[0])
                if size[0] % 2 or size[1] % 2:
                    raise ValueError(f"frames must have an even width and height, got {size}")
                writer = imageio_ffmpeg.write_frames(
                    str(path), size, fps=fps, macro_block_size=2, ffmpeg_log_level="error"
                )
                writer.send(None)
            elif (img.shape[1], img.shape[0]) != size:
                raise ValueError("frames must all have the same size")
            writer.send(img)
    finally:
        if writer is not None:
            writer.close()
    if size is None:
        raise ValueError("frames must hold at least one image")
    return path


def save_video(frames: Iterable[np.ndarray], path: str | Path, *, fps: float = 25.0) -> Path:
    """Write frames as a video.

    MP4 where :func:`mp4_available`, else an animated GIF next to it (same name, suffix ``.gif``). A
    path ending in ``.gif`` always gives a GIF. Returns the path written.
    """
    path = Path(path)
    frames = list(frames)
    if path.suffix.lower() != ".gif" and mp4_available():
        return save_mp4(frames, path.with_suffix(".mp4"), fps=fps)
    return save_gif(frames, path.with_suffix(".gif"), fps=fps)


def log_frames(
    model: mujoco.MjModel,
    log,
    *,
    fps: float = 25.0,
    camera="iso",
    width: int = 320,
    height: int = 240,
    frame: bool = True,
    bodies=None,
    sites=(),
) -> list[np.ndarray]:
    """Images of an :class:`~dmpkit.robot.loop.ExecutionLog` (its recorded ``qpos``) at ``fps``.

    With ``frame`` (default) a preset camera is aimed by :func:`framing_camera` at the robot (or
    ``bodies`` and ``sites``) over the whole log, instead of the model's centre.
    """
    fps = positive_float(fps, "fps")
    t = np.asarray(log.t)
    if t.size == 0:
        raise ValueError("log holds no ticks")
    times = np.arange(t[0], t[-1] + 1e-12, 1.0 / fps)
    rows = np.clip(np.searchsorted(t, times), 0, t.size - 1)
    if frame and not isinstance(camera, mujoco.MjvCamera):
        camera = framing_camera(model, log.qpos[rows], camera, bodies=bodies, sites=sites)
    return render_qpos(model, log.qpos[rows], camera=camera, width=width, height=height)


def animate_log(
    model: mujoco.MjModel,
    log,
    path: str | Path,
    *,
    fps: float = 25.0,
    camera="iso",
    width: int = 320,
    height: int = 240,
    frame: bool = True,
    bodies=None,
    sites=(),
) -> Path:
    """Return a video of an :class:`~dmpkit.robot.loop.ExecutionLog` subsampled to ``fps``.

    MP4 or GIF as :func:`save_video` decides from ``path``; framing as :func:`log_frames`. Returns
    the path written.
    """
    frames = log_frames(
        model,
        log,
        fps=fps,
        camera=camera,
        width=width,
        height=height,
        frame=frame,
        bodies=bodies,
        sites=sites,
    )
    return save_video(frames, path, fps=fps)


def _needs_own_egl() -> bool:
    """Return whether mujoco runs on a Linux machine without a display with its GLFW backend.

    True when mujoco was imported with its default (GLFW) backend there, because ``MUJOCO_GL`` was
    set too late or not at all: ``mujoco.Renderer`` would then fail, so an EGL context is made
    directly (``mujoco.egl``).
    """
    if sys.platform != "linux" or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return False
    return _backend_at_import().lower().strip() in ("", "glfw", "enable", "enabled", "on", "1")


class _EGLTarget:
    """Offscreen rendering through an EGL context made here.

    With MuJoCo's public rendering calls (``mjv_updateScene``, ``mjr_render``,
    ``mjr_readPixels``).
    """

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
    """Return the ``MUJOCO_GL`` value mujoco read when it was imported (for error messages)."""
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
