"""The simulated robot: MuJoCo's model and data, stepped and read out.

:class:`Physics` owns the physics of an execution loop, none of its control: it places the robot
in a state, advances the simulation by one physics step (``opt.timestep``), and reads the sensors
a controller tick needs (joint positions and velocities, site positions, site and body velocities
in the world frame) and the contacts of the current state with their normal forces.
:class:`ControlClock` says at which physics steps a controller tick falls when the physics step
does not divide the controller period.

A physics step is split into ``mj_step1`` (position and velocity stages: the kinematics, the
contacts and the sensors of the current state) and ``mj_step2`` (forces, acceleration,
integration) with every integrator but RK4, so a tick run between the two reads the state it
controls; RK4 has no split step and is advanced by ``mj_step`` in :meth:`Physics.end_step`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from dmpkit._validation import positive_float

__all__ = ["ControlClock", "Physics", "Touch", "contact_touches"]


@dataclass
class Touch:
    """The contact points of one geom pair in one physical state, summed.

    Attributes
    ----------
    force : float
        Sum of the normal forces of the pair's contact points (N), each clipped at zero.
    weighted_position : array (3,)
        Sum of the contact points weighted by their normal forces (N m).
    position : array (3,)
        The first contact point of the pair (world frame).
    normal : array (3,)
        Sum of the contact normals weighted by their forces, oriented from the geom with the
        smaller id to the other.
    """

    force: float
    weighted_position: np.ndarray
    position: np.ndarray
    normal: np.ndarray


def contact_touches(
    model: mujoco.MjModel, data: mujoco.MjData, force: np.ndarray | None = None
) -> dict[tuple[int, int], Touch]:
    """Return the contacts of ``data``'s current state, one :class:`Touch` per geom pair.

    Pairs are keyed by their geom ids in increasing order and listed in the order of their first
    contact point in ``data.contact``. The forces are those of ``mj_contactForce`` (the normal
    component of the contact frame), so ``data`` must hold a state whose constraint forces are
    computed, as after a physics step.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    force : array (6,), optional
        Scratch buffer for ``mj_contactForce``.
    """
    touching: dict[tuple[int, int], Touch] = {}
    if data.ncon == 0:
        return touching
    force = np.zeros(6) if force is None else force
    for i in range(data.ncon):
        c = data.contact[i]
        g1, g2 = int(c.geom1), int(c.geom2)
        pair, sign = ((g1, g2), 1.0) if g1 <= g2 else ((g2, g1), -1.0)
        mujoco.mj_contactForce(model, data, i, force)
        f = max(float(force[0]), 0.0)
        touch = touching.get(pair)
        if touch is None:
            touch = touching[pair] = Touch(0.0, np.zeros(3), c.pos.copy(), np.zeros(3))
        touch.force += f
        touch.weighted_position += f * c.pos
        touch.normal += sign * f * c.frame[:3]
    return touching


@dataclass
class ControlClock:
    """The controller's tick schedule on the simulation clock.

    Tick ``k`` is due at ``t0 + k * period``; it runs at the first physics state whose time is at
    or after that (within ``1e-9`` of a period, for rounding), ``delay`` seconds late.

    Attributes
    ----------
    t0 : float
        Time of tick 0 (s, simulation clock).
    period : float
        Controller period (s).
    tick : int
        Number of ticks run so far (the index of the next one).
    """

    t0: float
    period: float
    tick: int = 0

    def __post_init__(self) -> None:
        """Check the period."""
        self.period = positive_float(self.period, "period")

    @property
    def next_time(self) -> float:
        """Time (s) at which the next tick is due."""
        return self.t0 + self.tick * self.period

    def due(self, t: float) -> bool:
        """Whether the next tick runs in the physics state at time ``t``."""
        return t >= self.next_time - 1e-9 * self.period

    def delay(self, t: float) -> float:
        """How late (s) the next tick runs when it runs at time ``t``."""
        return t - self.next_time


class Physics:
    """A MuJoCo simulation advanced one physics step at a time, and its sensors.

    Parameters
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData, optional
        Live simulation data (default: a new one at the model's first keyframe, if any). Its
        derived quantities are brought up to date (``mj_forward``).

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    split : bool
        Whether a step is split into ``mj_step1`` and ``mj_step2`` (every integrator but RK4).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData | None = None) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise TypeError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
        if data is None:
            data = mujoco.MjData(model)
            if model.nkey > 0:
                mujoco.mj_resetDataKeyframe(model, data, 0)
        elif not isinstance(data, mujoco.MjData):
            raise TypeError(f"data must be a mujoco.MjData, got {type(data).__name__}")
        self.model = model
        self.data = data
        mujoco.mj_forward(model, data)
        self.split = int(model.opt.integrator) != int(mujoco.mjtIntegrator.mjINT_RK4)
        self._vel = np.zeros(6)
        self._force = np.zeros(6)

    # ------------------------------------------------------------------ stepping
    @property
    def t(self) -> float:
        """Simulation time (s)."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """The physics step (s), the model's ``opt.timestep``."""
        return float(self.model.opt.timestep)

    def begin_step(self) -> None:
        """Propagate positions and velocities of the current state (``mj_step1``, split steps)."""
        if self.split:
            mujoco.mj_step1(self.model, self.data)

    def end_step(self) -> float:
        """Finish the physics step begun by :meth:`begin_step`.

        Returns the time of the state the step started from: the state whose contacts the step's
        forward pass found (:meth:`touches` reads them afterwards). Positions and velocities are
        then those of the new state, their derived quantities (site and body positions) those of
        the old one until the next :meth:`begin_step`.
        """
        state_time = float(self.data.time)
        if self.split:
            mujoco.mj_step2(self.model, self.data)
        else:
            mujoco.mj_step(self.model, self.data)
        return state_time

    def touches(self) -> dict[tuple[int, int], Touch]:
        """Contacts of the last physics step, one :class:`Touch` per geom pair."""
        return contact_touches(self.model, self.data, self._force)

    def place(self, qpos_index, dof_index, q: np.ndarray, qd: np.ndarray) -> None:
        """Set positions and velocities at given addresses and recompute the derived state."""
        self.data.qpos[qpos_index] = q
        self.data.qvel[dof_index] = qd
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ sensors
    def id(self, kind: mujoco.mjtObj, name: str, what: str) -> int:
        """Return the id of a named object (``ValueError`` when the model has none).

        Parameters
        ----------
        kind : mujoco.mjtObj
            Object type (``mjOBJ_SITE``, ``mjOBJ_BODY``, ...).
        name : str
        what : str
            The type's name in messages ("site", "body").
        """
        if not isinstance(name, str):
            raise TypeError(f"name: a {what} name must be a string, got {type(name).__name__}")
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise ValueError(f"name: the model has no {what} {name!r}")
        return i

    def site_ids(self, names: Sequence[str], argument: str = "sites") -> dict[str, int]:
        """Return the ids of named sites (``ValueError`` naming ``argument`` for a missing one)."""
        ids = {}
        for name in names:
            sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
            if sid < 0:
                raise ValueError(f"{argument}: the model has no site {name!r}")
            ids[name] = sid
        return ids

    def site(self, name: str) -> np.ndarray:
        """Return the current world position of a site."""
        return self.data.site_xpos[self.id(mujoco.mjtObj.mjOBJ_SITE, name, "site")].copy()

    def body_position(self, name: str) -> np.ndarray:
        """Return the current world position of a body's frame origin."""
        return self.data.xpos[self.id(mujoco.mjtObj.mjOBJ_BODY, name, "body")].copy()

    def object_velocity(self, kind: mujoco.mjtObj, i: int, angular: bool = False) -> np.ndarray:
        """Velocity of object ``i`` of type ``kind`` in the world frame (``mj_objectVelocity``).

        Linear (m/s) at the object's frame origin, or angular (rad/s) with ``angular=True``.
        """
        mujoco.mj_objectVelocity(self.model, self.data, kind, i, self._vel, 0)
        return self._vel[:3].copy() if angular else self._vel[3:].copy()

    def site_velocity(self, name: str, *, angular: bool = False) -> np.ndarray:
        """Measured velocity of a site in the world frame, linear (m/s) or angular (rad/s)."""
        kind = mujoco.mjtObj.mjOBJ_SITE
        return self.object_velocity(kind, self.id(kind, name, "site"), angular)

    def body_velocity(self, name: str, *, angular: bool = False) -> np.ndarray:
        """Measured velocity of a body's frame origin in the world frame, linear or angular."""
        kind = mujoco.mjtObj.mjOBJ_BODY
        return self.object_velocity(kind, self.id(kind, name, "body"), angular)

    def geom_name(self, i: int) -> str:
        """Return the name of geom ``i``."""
        return self.model.geom(i).name
