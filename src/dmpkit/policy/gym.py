r"""A gymnasium environment whose one action is a whole movement: a primitive's parameters.

:class:`EpisodicPrimitiveEnv` turns an ordinary (step-by-step) gymnasium environment into an
episodic one, the black-box view of a movement primitive used by policy search: ``reset``
returns the inner environment's first observation (the *context*), and one ``step(action)``
sets the primitive's searched parameters from ``action`` (a
:class:`~dmpkit.policy.parameters.PolicyParameters` vector: a DMP's forcing weights and
optionally its goal, a ProMP's mean weights), rolls the primitive out at the environment's
control step, runs the whole inner episode tracking that desired trajectory, and returns the
episode's summed reward with ``terminated=True``.

The desired joint trajectory ``q_d(t), \dot q_d(t)`` is tracked by a PD law on the joint
positions and velocities read from the simulator (``env.unwrapped.data.qpos``/``qvel`` of the
joints the actuators drive), applied once per environment step and clipped to the action space:

.. math::

    u_k = \operatorname{clip}\big(K_p (q_d(t_k) - q_k) + K_d (\dot q_d(t_k) - \dot q_k)\big),

which suits environments whose actions are joint torques (gymnasium's Reacher and Pusher).
With ``controller="position"`` the desired positions themselves are the actions, for
environments whose own controller takes position targets.

A DMP starts at the episode's initial joint positions; with ``relative=True`` (the default) its
goal and a ProMP's positions are offsets from them, so the action of zero weights (and zero goal)
holds the arm where the episode started. The idea of the wrapper follows the black-box movement
primitive environments of Otto et al. [1]_; the primitives are Schaal's DMP [2]_ and the ProMP
of Paraschos et al. [3]_.

gymnasium is imported by this module only: ``pip install 'dmpkit[gym]'``.

References
----------
.. [1] F. Otto, O. Celik, H. Zhou, H. Ziesche, N. A. Vien, G. Neumann, "Deep black-box
   reinforcement learning with movement primitives," in *Proceedings of the 6th Conference on
   Robot Learning* (CoRL), PMLR 205, 2023, pp. 1244-1265.
.. [2] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280, doi:10.1007/4-431-31381-8_23.
.. [3] A. Paraschos, C. Daniel, J. Peters, G. Neumann, "Probabilistic movement primitives,"
   in *Advances in Neural Information Processing Systems* 26, 2013, pp. 2616-2624.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from dmpkit._validation import positive_float, positive_int
from dmpkit.data.trajectory import Trajectory
from dmpkit.policy.parameters import PolicyParameters
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.primitives.probabilistic.promp import ProMP

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "dmpkit.policy.gym needs gymnasium with its MuJoCo environments: "
        f"pip install 'dmpkit[gym]' (gymnasium[mujoco]>=1.0) ({exc})"
    ) from None

CONTROLLERS = ("pd", "position")
"""How the desired trajectory becomes the inner environment's actions."""

ROLLOUT_SUBSTEPS = 10
"""The primitive is integrated at this fraction of the environment's step, then sampled."""


def rest_primitive(kind: str, n_dof: int, *, n_basis: int = 10, duration: float = 1.0):
    """Return a fitted primitive at rest: zero weights, start and goal at 0 (a search's start).

    Parameters
    ----------
    kind : {"dmp", "promp"}
        A :class:`~dmpkit.primitives.discrete.DiscreteDMP` or a
        :class:`~dmpkit.primitives.probabilistic.promp.ProMP`.
    n_dof : int
        Joints the primitive drives.
    n_basis : int
        Kernels per joint.
    duration : float
        The movement's duration in seconds.

    Returns
    -------
    DiscreteDMP or ProMP
        Fitted on a motionless demonstration, its weights set to exactly zero.
    """
    n_dof = positive_int(n_dof, "n_dof")
    duration = positive_float(duration, "duration")
    t = np.linspace(0.0, duration, 201)
    demo = Trajectory(t, np.zeros((t.size, n_dof)))
    if kind == "dmp":
        model = DiscreteDMP(n_basis).fit(demo)
    elif kind == "promp":
        model = ProMP(n_basis).fit([demo, demo])
    else:
        raise ValueError(f"kind must be 'dmp' or 'promp', got {kind!r}")
    model.weights_ = np.zeros_like(model.weights_)
    return model


def actuated_joints(model) -> tuple[np.ndarray, np.ndarray]:
    """Return the ``qpos`` and ``qvel`` addresses of the hinge/slide joints the actuators drive.

    Parameters
    ----------
    model : mujoco.MjModel
        The inner environment's model (``env.unwrapped.model``).
    """
    trn_type = np.asarray(model.actuator_trntype)
    if np.any(trn_type != 0):  # mjTRN_JOINT
        raise ValueError("joints: the actuators do not all drive joints; give joints= explicitly")
    ids = np.asarray(model.actuator_trnid)[:, 0]
    return np.asarray(model.jnt_qposadr)[ids], np.asarray(model.jnt_dofadr)[ids]


class EpisodicPrimitiveEnv(gymnasium.Env):
    """One step = one episode of the inner environment, driven by a movement primitive.

    Parameters
    ----------
    env : gymnasium.Env
        The inner environment (MuJoCo based for the ``"pd"`` controller, which reads
        ``env.unwrapped.data``). Its episode length is its ``TimeLimit`` (or ``n_steps``).
    primitive : DiscreteDMP or ProMP
        A fitted primitive with one DOF per tracked joint (e.g. :func:`rest_primitive`); its
        duration is the movement's.
    parameters : sequence of str
        What the action sets (:data:`~dmpkit.policy.parameters.SEARCHABLE`): ``("weights",)``
        or ``("weights", "goal")`` for a DMP, ``("weights",)`` for a ProMP (its mean weights);
        either may add ``"duration"`` (searched as its logarithm). Not ``"start"``: a DMP
        starts at the episode's initial joint positions.
    controller : {"pd", "position"}
        ``"pd"``: torques from the PD law of the module docstring; ``"position"``: the desired
        positions are the actions.
    p_gain, d_gain : float or array (D,)
        ``K_p`` and ``K_d`` of the PD law, in the units of the inner action.
    joints : sequence of int, optional
        ``qpos`` addresses of the tracked joints (default: those the actuators drive, whose
        ``qvel`` addresses are then used for velocities).
    relative : bool
        The DMP's goal and the ProMP's positions are offsets from the initial joint positions.
    n_steps : int, optional
        Inner steps per episode (default the inner environment's ``max_episode_steps``).

    Attributes
    ----------
    parameters : PolicyParameters
        The layout of the action (``parameters.model(action)`` is the primitive it runs).
    action_space : gymnasium.spaces.Box
        Unbounded, of shape ``(parameters.size,)``.
    observation_space
        The inner environment's.
    """

    metadata = {"render_modes": []}  # noqa: RUF012 - gymnasium's class attribute

    def __init__(
        self,
        env: gymnasium.Env,
        primitive: Any,
        parameters: Sequence[str] = ("weights",),
        *,
        controller: str = "pd",
        p_gain: float | np.ndarray = 1.0,
        d_gain: float | np.ndarray = 0.1,
        joints: Sequence[int] | None = None,
        relative: bool = True,
        n_steps: int | None = None,
    ) -> None:
        if not isinstance(env, gymnasium.Env):
            raise TypeError(f"env must be a gymnasium.Env, got {type(env).__name__}")
        if not isinstance(env.action_space, spaces.Box):
            raise TypeError(
                f"env: the action space must be a Box, got {type(env.action_space).__name__}"
            )
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
        self.env = env
        if "start" in ([parameters] if isinstance(parameters, str) else list(parameters)):
            raise ValueError(
                "parameters: a DMP's start is the episode's initial joint positions, not searched"
            )
        self.parameters = PolicyParameters(primitive, parameters)
        self.controller = controller
        self.relative = bool(relative)
        self._kind = type(primitive).__name__
        if self._kind not in ("DiscreteDMP", "ProMP"):
            raise TypeError(f"primitive must be a DiscreteDMP or a ProMP, got {self._kind}")
        n_dof = int(np.asarray(primitive.weights_).shape[0])
        inner = env.unwrapped
        if joints is None:
            self._qpos, self._qvel = actuated_joints(inner.model)
        else:
            self._qpos = np.asarray(joints, dtype=int).ravel()
            starts = np.asarray(inner.model.jnt_qposadr)
            unknown = [int(a) for a in self._qpos if a not in starts]
            if unknown:
                raise ValueError(
                    f"joints: {unknown} are not the qpos address of a joint "
                    f"(the model's joints start at {starts.tolist()})"
                )
            self._qvel = np.asarray(inner.model.jnt_dofadr)[
                [int(np.flatnonzero(starts == a)[0]) for a in self._qpos]
            ]
        if self._qpos.size != n_dof:
            raise ValueError(
                f"primitive: it has {n_dof} DOF, the environment tracks {self._qpos.size} joints"
            )
        width = env.action_space.shape[0]
        if width != n_dof:
            raise ValueError(
                f"env: its action has {width} entries, the primitive {n_dof} DOF"
            )
        self.p_gain = _gains(p_gain, n_dof, "p_gain")
        self.d_gain = _gains(d_gain, n_dof, "d_gain")
        limit = getattr(env.spec, "max_episode_steps", None) if env.spec else None
        steps = n_steps if n_steps is not None else limit
        if steps is None:
            raise ValueError("n_steps: the environment has no time limit; give n_steps")
        self.n_steps = positive_int(steps, "n_steps")
        self.dt = positive_float(inner.dt, "env.unwrapped.dt")
        self.observation_space = env.observation_space
        size = self.parameters.size
        self.action_space = spaces.Box(-np.inf, np.inf, (size,), dtype=np.float64)
        self._obs: Any = None
        self._q0: np.ndarray | None = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset the inner environment; its first observation is the context."""
        super().reset(seed=seed)
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = obs
        self._q0 = self._joint_state()[0].copy()
        return obs, info

    def step(self, action):
        """Run one whole inner episode with the primitive whose parameters are ``action``.

        Returns
        -------
        tuple
            ``(last observation, summed reward, True, False, info)``; ``info`` holds the
            per-step ``rewards``, the ``desired`` and ``actual`` joint positions, the inner
            ``actions`` and ``steps`` (fewer than ``n_steps`` if the inner episode ended).

        Raises
        ------
        ValueError
            If ``action`` does not have the shape of :attr:`action_space` or is not finite.
        """
        action = np.asarray(action, dtype=float)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape} "
                f"({', '.join(self.parameters.names)} of the {self._kind}), got {action.shape}"
            )
        if not np.all(np.isfinite(action)):
            raise ValueError("action must be finite")
        return self.run_primitive(self.parameters.model(action))

    def close(self) -> None:
        """Close the inner environment."""
        self.env.close()

    # ------------------------------------------------------------------ the episode
    def desired_trajectory(self, primitive: Any) -> Trajectory:
        """Return the joint trajectory to track from the episode's initial joint positions.

        Sampled at the ``n_steps + 1`` instants ``k dt`` of the inner episode; after the
        primitive's duration a ProMP holds its last position.
        """
        if self._q0 is None:
            raise RuntimeError("call reset() before step()")
        q0 = self._q0
        fine = self.dt / ROLLOUT_SUBSTEPS
        t_end = self.n_steps * self.dt
        if self._kind == "DiscreteDMP":
            goal = primitive.goal_ + q0 if self.relative else primitive.goal_
            traj = primitive.rollout(start=q0, goal=goal, dt=fine, t_end=t_end)
            y, yd = traj.y, traj.yd
        else:
            traj = primitive.rollout(dt=fine)
            hold = self.n_steps * ROLLOUT_SUBSTEPS + 1 - len(traj.t)
            y = np.vstack([traj.y, np.repeat(traj.y[-1:], max(hold, 0), axis=0)])
            yd = np.vstack([traj.yd, np.zeros((max(hold, 0), traj.y.shape[1]))])
            if self.relative:
                y = y + q0
        idx = np.arange(self.n_steps + 1) * ROLLOUT_SUBSTEPS
        t = np.arange(self.n_steps + 1) * self.dt
        return Trajectory(t, y[idx], yd[idx])

    def run_primitive(self, primitive: Any):
        """Run one inner episode tracking ``primitive`` (as :meth:`step`, given the primitive)."""
        desired = self.desired_trajectory(primitive)
        low, high = self.env.action_space.low, self.env.action_space.high
        rewards, actual, actions = [], [], []
        obs, info = self._obs, {}
        for k in range(self.n_steps):
            q, qd = self._joint_state()
            actual.append(q.copy())
            if self.controller == "pd":
                u = self.p_gain * (desired.y[k] - q) + self.d_gain * (desired.yd[k] - qd)
            else:
                u = desired.y[k + 1]
            u = np.clip(u, low, high).astype(self.env.action_space.dtype)
            actions.append(u)
            obs, reward, terminated, truncated, info = self.env.step(u)
            rewards.append(float(reward))
            if terminated or truncated:
                break
        rewards = np.asarray(rewards)
        out = {
            "rewards": rewards,
            "desired": desired.y[: len(rewards)],
            "actual": np.asarray(actual),
            "actions": np.asarray(actions),
            "steps": len(rewards),
            "last_info": info,
        }
        return obs, float(rewards.sum()), True, False, out

    def _joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        data = self.env.unwrapped.data
        return np.asarray(data.qpos)[self._qpos], np.asarray(data.qvel)[self._qvel]


class EpisodeCost:
    """The cost of a primitive on an :class:`EpisodicPrimitiveEnv`: minus the episode's return.

    A cost function for :class:`~dmpkit.policy.search.PIBB` and
    :class:`~dmpkit.policy.search.CMAES`, searching the environment's own
    :attr:`EpisodicPrimitiveEnv.parameters`.

    Parameters
    ----------
    env : EpisodicPrimitiveEnv
        Where the episodes run.
    context_seed : int, optional
        Reset every episode with this seed (one fixed context: the same target every time);
        ``None`` resets with each rollout's own seed, so the search optimises the expected return
        over the environment's initial states.
    """

    def __init__(self, env: EpisodicPrimitiveEnv, context_seed: int | None = None) -> None:
        if not isinstance(env, EpisodicPrimitiveEnv):
            raise TypeError(f"env must be an EpisodicPrimitiveEnv, got {type(env).__name__}")
        self.env = env
        self.context_seed = (
            None if context_seed is None else positive_int(context_seed, "context_seed", 0)
        )

    def __call__(self, model: Any, seed: int) -> float:
        """Return ``-R`` of one episode of ``model`` (reset with the context or rollout seed)."""
        self.env.reset(seed=seed if self.context_seed is None else self.context_seed)
        return -self.env.run_primitive(model)[1]


def _gains(value: Any, size: int, name: str) -> np.ndarray:
    try:
        gains = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or {size} numbers") from None
    if not np.all(np.isfinite(gains)) or np.any(gains < 0):
        raise ValueError(f"{name} must be finite and non-negative")
    return gains
