r"""Any robot: a MuJoCo model from an MJCF or URDF file, its controlled joints and its end effector.

:class:`Robot` holds a compiled ``MjModel`` (and the ``MjSpec`` it was compiled from), the joints a
primitive drives, in order, and the site at the end effector. The computed-torque controller, the
inverse kinematics, the execution loop and the renderer of this package take the model as they
always did (:meth:`Robot.controller`, :meth:`Robot.ik`, :meth:`Robot.loop`, :meth:`Robot.render`
only fill in the joints and the site).

Torque motors. :class:`~dmpkit.robot.control.ComputedTorqueController` (the "PD + feedforward"
servo of Schaal 2006 [1]_) writes a joint torque into ``ctrl``, so each controlled joint needs
one actuator whose ``ctrl`` is a torque. Robot files for MuJoCo [2]_ often drive their joints
with position servos instead (MuJoCo Menagerie's Panda: ``general`` actuators with
``gainprm = kp``, ``biasprm = (0, -kp, -kv)``, i.e.

.. math::

    f = k_p\, u - k_p\, q - k_v\, \dot q, \qquad |f| \le f_\max,

with the control :math:`u` a desired angle), and URDF files have no actuators at all (MuJoCo
compiles the joints' ``effort`` into ``actuatorfrcrange``). With ``motors="auto"`` (the default)
every controlled joint's actuator that is not a torque motor is rewritten in the ``MjSpec`` into
one, :math:`f = u`: fixed gain 1, no bias, no activation dynamics, the same gear, and the servo's
force range :math:`[-f_\max, f_\max]` as its ``ctrlrange`` (so the controller's torque limit is
the servo's). A controlled joint with no actuator gets a motor named ``<joint>_motor``, its
``ctrlrange`` the joint's ``actuatorfrcrange`` where one is set. The servo's own stiffness and
damping are dropped on purpose: the controller supplies both (its PD on the tracking error) and
the feedforward is the rigid-body inverse dynamics, which a servo's extra force would fight.

``package://`` mesh paths of a URDF file. ``package://NAME/rest`` is resolved as
``ROOT/rest``, where ``ROOT`` is ``package_roots[NAME]`` when given (a mapping), else the first of
the file's own folder, its parents and the folders of ``ROS_PACKAGE_PATH`` that is called
``NAME`` or holds a folder ``NAME``. The
resolved paths are written into the URDF text as absolute paths before MuJoCo compiles it
(with ``strippath`` off, which MuJoCo's URDF import otherwise turns on and so reduces every mesh
path to its file name). Visual meshes in formats MuJoCo cannot read (``.dae``) are dropped:
MuJoCo discards a URDF's visual elements by default anyway, and draws the collision geometry.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
   https://doi.org/10.1007/4-431-31381-8_23
.. [2] Todorov, E., Erez, T., Tassa, Y. (2012). MuJoCo: A physics engine for model-based control.
   IEEE/RSJ International Conference on Intelligent Robots and Systems (pp. 5026-5033).
   https://doi.org/10.1109/IROS.2012.6386109
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from dmpkit._validation import positive_float, vector

__all__ = ["MOTOR_MODES", "Robot", "resolve_package_path"]

#: ``Robot(motors=)``: rewrite servos and add missing motors (``"auto"``), or use the actuators
#: as they are (``"keep"``; a joint without a torque motor is then an error).
MOTOR_MODES = ("auto", "keep")
_SCALAR = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
_MESH_FORMATS = (".stl", ".obj", ".msh")


def _names(model: mujoco.MjModel, kind: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, kind, i) or "" for i in range(count)]


def _listing(names: Sequence[str]) -> str:
    shown = [n for n in names if n]
    return ", ".join(shown) if shown else "none"


def resolve_package_path(
    url: str, urdf: str | os.PathLike, package_roots: Mapping[str, str | os.PathLike] | None = None
) -> Path:
    """Return the file a ``package://NAME/rest`` path of the URDF file ``urdf`` names.

    ``package_roots[NAME]`` when given, else the first of the file's folder, its parents and the
    folders of ``ROS_PACKAGE_PATH`` that is called ``NAME`` or holds a folder ``NAME`` (and
    holds the file). A ``ValueError`` names the package and the folders searched when none
    does.
    """
    if not url.startswith("package://"):
        raise ValueError(f"mesh path {url!r} is not a package:// path")
    name, _, rest = url[len("package://") :].partition("/")
    if not name or not rest:
        raise ValueError(f"mesh path {url!r} must be package://NAME/PATH")
    roots = dict(package_roots or {})
    if name in roots:
        path = Path(roots[name]) / rest
        if not path.is_file():
            raise ValueError(f"{url}: no file {path} under package_roots[{name!r}]")
        return path
    start = Path(urdf).resolve().parent
    ros = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    for folder in (start, *start.parents, *ros):
        for root in (folder, folder / name):
            if root.name == name and (root / rest).is_file():
                return root / rest
    raise ValueError(
        f"{url}: package {name!r} not found in {start} or its parents or ROS_PACKAGE_PATH "
        f"(pass package_roots={{{name!r}: FOLDER}})"
    )


def _urdf_text(path: Path, package_roots) -> str:
    """Return the URDF file's text with absolute mesh paths and MuJoCo's ``strippath`` off."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{path}: not a readable URDF file ({exc})") from None
    for parent in list(root.iter()):
        for visual in [c for c in parent if c.tag == "visual"]:
            mesh = visual.find("geometry/mesh")
            if mesh is not None and Path(mesh.get("filename", "")).suffix.lower() not in (
                _MESH_FORMATS
            ):
                parent.remove(visual)  # MuJoCo reads no .dae; it draws the collision geometry
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            target = resolve_package_path(name, path, package_roots)
        elif name.startswith("file://"):
            target = Path(name[len("file://") :])
        else:
            target = path.parent / name
        mesh.set("filename", str(target.resolve()))
    ext = root.find("mujoco")
    if ext is None:
        ext = ET.SubElement(root, "mujoco")
    compiler = ext.find("compiler")
    if compiler is None:
        compiler = ET.SubElement(ext, "compiler")
    compiler.set("strippath", "false")
    return ET.tostring(root, encoding="unicode")


@dataclass
class Robot:
    """A robot: a compiled MuJoCo model, the joints a primitive drives and its end-effector site.

    Build one with :meth:`from_file` (MJCF or URDF), :meth:`from_spec` or :meth:`from_model`; the
    constructor takes the parts as they are.

    Attributes
    ----------
    model : mujoco.MjModel
        The compiled model, with a torque motor on every controlled joint.
    joints : tuple of str
        The controlled joints, in the order of a primitive's degrees of freedom.
    site : str
        The end-effector site (inverse kinematics and the loop's recorded site).
    sites : tuple of str
        Further sites the loop records.
    spec : mujoco.MjSpec or None
        The spec the model was compiled from (after the motor changes), when known.
    source : str
        The file the robot was read from (or ``"<spec>"``, ``"<model>"``).
    motors : dict
        What was done to each controlled joint's actuator: ``"kept"``, ``"rewritten"`` (a servo
        turned into a torque motor) or ``"added"``.
    """

    model: mujoco.MjModel
    joints: tuple[str, ...]
    site: str
    sites: tuple[str, ...] = ()
    spec: mujoco.MjSpec | None = None
    source: str = "<model>"
    motors: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike,
        joints: Sequence[str] | None = None,
        site: str | None = None,
        *,
        sites: Sequence[str] = (),
        site_body: str | None = None,
        site_pos=(0.0, 0.0, 0.0),
        package_roots: Mapping[str, str | os.PathLike] | None = None,
        motors: str = "auto",
        timestep: float | None = None,
    ) -> Robot:
        """Read an MJCF (``.xml``) or URDF (``.urdf``) file.

        Parameters
        ----------
        path : str or path
            The robot file. URDF is recognised by its suffix or its ``<robot>`` root element.
        joints : sequence of str, optional
            Controlled joints, in order (default: every hinge and slide with an actuator on it,
            or every hinge and slide when the file has no actuators).
        site : str, optional
            End-effector site (default: the file's only site). With ``site_body`` it is added.
        sites : sequence of str
            Further sites to record.
        site_body : str, optional
            Add ``site`` to this body, at ``site_pos`` (m, in the body's frame), for files that
            have no site at the end effector.
        package_roots : mapping, optional
            Folder of each ROS package named by ``package://`` mesh paths (URDF only); by default
            each is found by searching upward from the file.
        motors : {"auto", "keep"}
            ``"auto"``: rewrite position servos into torque motors and add missing motors (see
            the module's text); ``"keep"``: use the actuators as they are.
        timestep : float, optional
            Physics step (s) to set instead of the file's. The controller ticks at most once
            per physics step, so a model stepped at 10 ms (gymnasium's Reacher and Pusher)
            is servoed at 100 Hz, not 420 Hz, unless given a step of 1 ms or so.
        """
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"robot: no file {path}")
        urdf = path.suffix.lower() == ".urdf"
        if not urdf:
            try:
                urdf = ET.parse(path).getroot().tag == "robot"
            except ET.ParseError as exc:
                raise ValueError(f"{path}: not a readable MJCF or URDF file ({exc})") from None
        try:
            if urdf:
                spec = mujoco.MjSpec.from_string(_urdf_text(path, package_roots))
            else:
                spec = mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:
            raise ValueError(f"{path}: {' '.join(str(exc).split())}") from None
        robot = cls.from_spec(
            spec, joints, site, sites=sites, site_body=site_body, site_pos=site_pos,
            motors=motors, source=str(path), timestep=timestep,
        )
        return robot

    @classmethod
    def from_spec(
        cls,
        spec: mujoco.MjSpec,
        joints: Sequence[str] | None = None,
        site: str | None = None,
        *,
        sites: Sequence[str] = (),
        site_body: str | None = None,
        site_pos=(0.0, 0.0, 0.0),
        motors: str = "auto",
        source: str = "<spec>",
        timestep: float | None = None,
    ) -> Robot:
        """Build from an ``MjSpec``, edited in place (motors and the added site).

        See :meth:`from_file` for the parameters.
        """
        if not isinstance(spec, mujoco.MjSpec):
            raise TypeError(f"spec must be a mujoco.MjSpec, got {type(spec).__name__}")
        if motors not in MOTOR_MODES:
            raise ValueError(f"motors must be one of {MOTOR_MODES}, got {motors!r}")
        prefix = f"{source}: " if source != "<spec>" else ""
        if timestep is not None:
            spec.option.timestep = positive_float(timestep, "timestep")
        if site_body is not None:
            if site is None:
                raise ValueError(f"{prefix}site_body needs the name of the site to add (site=)")
            body = spec.body(site_body)
            if body is None:
                names = [b.name for b in spec.bodies]
                raise ValueError(
                    f"{prefix}no body {site_body!r} to add site {site!r} to (bodies: "
                    f"{_listing(names)})"
                )
            body.add_site(name=site, pos=vector(site_pos, "site_pos", 3))
        model = _compile(spec, prefix)
        names = _choose_joints(model, joints, prefix)
        done = _motors(spec, model, names, motors, prefix)
        if any(v != "kept" for v in done.values()):
            model = _compile(spec, prefix)
        return cls._checked(model, names, site, sites, spec, source, done)

    @classmethod
    def from_model(
        cls,
        model: mujoco.MjModel,
        joints: Sequence[str] | None = None,
        site: str | None = None,
        *,
        sites: Sequence[str] = (),
    ) -> Robot:
        """Wrap a compiled model as it is, with no motor changes.

        Every controlled joint must already have a torque motor; build from the spec or the file
        to have servos rewritten.
        """
        if not isinstance(model, mujoco.MjModel):
            raise TypeError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
        names = _choose_joints(model, joints, "")
        done = _motors(None, model, names, "keep", "")
        return cls._checked(model, names, site, sites, None, "<model>", done)

    @classmethod
    def _checked(cls, model, names, site, sites, spec, source, done) -> Robot:
        from dmpkit.robot.control import actuated_joints

        prefix = f"{source}: " if not source.startswith("<") else ""
        available = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
        if site is None:
            if model.nsite != 1:
                raise ValueError(
                    f"{prefix}site: name the end-effector site (sites: {_listing(available)}; "
                    "or add one at a body: site_body=, --site-body)"
                )
            site = available[0]
        for name in (site, *sites):
            if name not in available:
                raise ValueError(
                    f"{prefix}no site {name!r} (sites: {_listing(available)}; or add one at a "
                    "body: site_body=, --site-body)"
                )
        actuated_joints(model, names)  # every joint has exactly one torque motor
        return cls(model, tuple(names), site, tuple(sites), spec, source, done)

    # ------------------------------------------------------------------ what it drives
    @property
    def n_joints(self) -> int:
        """Number of controlled joints."""
        return len(self.joints)

    @property
    def home(self) -> np.ndarray:
        """The controlled joints' angles at the model's first keyframe (else ``qpos0``)."""
        qpos = self.model.key_qpos[0] if self.model.nkey else self.model.qpos0
        adr = [self.model.jnt_qposadr[self.model.joint(j).id] for j in self.joints]
        return np.array(qpos[adr], dtype=float)

    @property
    def joint_range(self) -> np.ndarray:
        """``(n, 2)`` joint limits of the controlled joints (``-inf, inf`` where unlimited)."""
        out = np.tile([-np.inf, np.inf], (self.n_joints, 1))
        for k, name in enumerate(self.joints):
            j = self.model.joint(name).id
            if self.model.jnt_limited[j]:
                out[k] = self.model.jnt_range[j]
        return out

    def controller(self, **options):
        """Return a :class:`~dmpkit.robot.control.ComputedTorqueController` on the joints."""
        from dmpkit.robot.control import ComputedTorqueController

        return ComputedTorqueController(self.model, joints=self.joints, **options)

    def loop(self, controller=None, **options):
        """Return an :class:`~dmpkit.robot.loop.ExecutionLoop` recording the end-effector site."""
        from dmpkit.robot.loop import ExecutionLoop

        options.setdefault("sites", (self.site, *self.sites))
        return ExecutionLoop(
            self.model, self.controller() if controller is None else controller, **options
        )

    def ik(self, **options):
        """Return an :class:`~dmpkit.robot.ik.InverseKinematics` of the site on the joints."""
        from dmpkit.robot.ik import InverseKinematics

        return InverseKinematics(self.model, self.site, joints=self.joints, **options)

    def render(self, q=None, **options) -> np.ndarray:
        """One frame of the robot at joint angles ``q`` (default :attr:`home`), framed on it.

        Further keyword arguments go to :func:`~dmpkit.robot.render.render_qpos`
        (``width``, ``height``, ``camera``).
        """
        from dmpkit.robot.render import framing_camera, render_qpos

        qpos = (self.model.key_qpos[0] if self.model.nkey else self.model.qpos0).copy()
        q = self.home if q is None else vector(q, "q", self.n_joints)
        adr = [self.model.jnt_qposadr[self.model.joint(j).id] for j in self.joints]
        qpos[adr] = q
        camera = options.pop("camera", "iso")
        if not isinstance(camera, mujoco.MjvCamera):
            camera = framing_camera(self.model, qpos[None], camera)
        return render_qpos(self.model, qpos[None], camera=camera, **options)[0]


def _compile(spec: mujoco.MjSpec, prefix: str) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise ValueError(f"{prefix}{' '.join(str(exc).split())}") from None


def _choose_joints(model: mujoco.MjModel, joints, prefix: str) -> list[str]:
    """Return the controlled joints: given (each checked) or every actuated hinge/slide."""
    available = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    if joints is None:
        actuated = {
            int(model.actuator_trnid[a, 0])
            for a in range(model.nu)
            if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
        }
        scalar = [j for j in range(model.njnt) if int(model.jnt_type[j]) in _SCALAR]
        ids = [j for j in scalar if j in actuated] or scalar
        if not ids:
            raise ValueError(f"{prefix}the model has no hinge or slide joints")
        return [available[j] for j in ids]
    if isinstance(joints, str):
        joints = [joints]
    names = list(joints)
    if not names:
        raise ValueError(f"{prefix}joints: give at least one joint")
    if len(set(names)) != len(names):
        raise ValueError(f"{prefix}joints: repeated joint in {names}")
    for name in names:
        if name not in available:
            raise ValueError(f"{prefix}no joint {name!r} (joints: {_listing(available)})")
        if int(model.jnt_type[model.joint(name).id]) not in _SCALAR:
            raise ValueError(f"{prefix}joint {name!r} is not a hinge or slide")
    return names


def _is_motor(model: mujoco.MjModel, a: int) -> bool:
    return (
        int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE)
        and int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
        and int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
    )


def _motors(spec, model: mujoco.MjModel, names: list[str], mode: str, prefix: str) -> dict:
    """Give every joint in ``names`` one torque motor (in ``spec``); returns what was done."""
    by_joint: dict[int, list[int]] = {}
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT):
            by_joint.setdefault(int(model.actuator_trnid[a, 0]), []).append(a)
    done = {}
    for name in names:
        j = model.joint(name).id
        acts = by_joint.get(j, [])
        if len(acts) > 1:
            listed = _listing([model.actuator(a).name for a in acts])
            raise ValueError(
                f"{prefix}joint {name!r} has {len(acts)} actuators ({listed}); keep one"
            )
        if acts and _is_motor(model, acts[0]):
            done[name] = "kept"
            continue
        if mode == "keep":
            what = (
                "has no actuator"
                if not acts
                else f"is driven by actuator {model.actuator(acts[0]).name!r}, not a torque motor"
            )
            raise ValueError(
                f"{prefix}joint {name!r} {what} (use motors='auto', or Robot.from_file / "
                "from_spec to have one made)"
            )
        if acts:
            a = acts[0]
            act = spec.actuators[a]
            forcelimited = bool(model.actuator_forcelimited[a])
            force = model.actuator_forcerange[a].copy()
            gear = float(model.actuator_gear[a, 0])
            _make_motor(act, gear, force if forcelimited else None)
            done[name] = "rewritten"
        else:
            limited = bool(model.jnt_actfrclimited[j])
            act = spec.add_actuator(name=f"{name}_motor", target=name)
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            _make_motor(act, 1.0, model.jnt_actfrcrange[j].copy() if limited else None)
            done[name] = "added"
    if any(v == "added" for v in done.values()):
        n_new = sum(v == "added" for v in done.values())
        for key in spec.keys:  # keyframes' ctrl must match the new actuator count
            ctrl = np.asarray(key.ctrl, float)
            if ctrl.size:
                key.ctrl = np.concatenate([ctrl, np.zeros(n_new)])
    return done


def _make_motor(act, gear: float, force) -> None:
    """Turn an ``MjsActuator`` into a torque motor ``f = ctrl`` with ``ctrlrange = force``."""
    act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_NONE
    gain = np.zeros(len(act.gainprm))
    gain[0] = 1.0
    act.gainprm = gain
    act.biasprm = np.zeros(len(act.biasprm))
    act.dynprm = np.zeros(len(act.dynprm))
    act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
    gears = np.zeros(6)
    gears[0] = gear
    act.gear = gears
    if force is None:
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    else:
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = np.asarray(force, float)
