r"""Inverse kinematics of a site: damped least squares within the joint limits.

Each iteration solves the damped least-squares problem (Wampler [1]_; Nakamura and Hanafusa [2]_)

.. math::

    \Delta q = J^T (J J^T + \lambda^2 I)^{-1} e + (I - J^+ J)\, k_\mathrm{rest}
    (q_\mathrm{rest} - q)

for the task error ``e`` (position, and optionally orientation weighted by ``w_rot``), with
``J`` the site Jacobian from ``mujoco.mj_jacSite`` restricted to the IK joints, ``J^+`` the damped
pseudo-inverse above and the second term a null-space pull towards a rest posture. ``lambda``
adapts as in Levenberg-Marquardt (smaller after a step that reduces the error, larger after one that
does not). Joint limits are respected by projection: ``q`` is clipped to the range after each step
and a joint at a limit whose step points outwards is removed from the Jacobian (active set).

A target that is not reached to ``reach_tolerance`` is unreachable; the result then carries the
closest point found (the site position at the final posture), after a few restarts from other
postures to avoid local minima.

References
----------
.. [1] Wampler, C. W. (1986). Manipulator inverse kinematic solutions based on vector
   formulations and damped least-squares methods. IEEE Transactions on Systems, Man, and
   Cybernetics, 16(1), 93-101.
.. [2] Nakamura, Y., Hanafusa, H. (1986). Inverse kinematic solutions with singularity robustness
   for robot manipulator control. Journal of Dynamic Systems, Measurement, and Control, 108(3),
   163-171.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmpkit._validation import as_float_array, positive_float, positive_int, vector
from dmpkit.robot.models import joint_ids


@dataclass(frozen=True)
class IKResult:
    """The outcome of :func:`solve_ik`.

    Attributes
    ----------
    q : array (n,)
        Joint angles of the IK joints (the solution, or the closest posture found).
    reachable : bool
        Whether the target was reached to ``reach_tolerance`` (and the orientation to
        ``orientation_tolerance`` when one was asked for).
    position : array (3,)
        Site position at ``q``: the closest reachable point when ``reachable`` is False.
    position_error : float
        Distance (m) from ``position`` to the target.
    orientation_error : float
        Rotation angle (rad) from the site's orientation to the target's (0 without one).
    iterations : int
    """

    q: np.ndarray
    reachable: bool
    position: np.ndarray
    position_error: float
    orientation_error: float
    iterations: int


class UnreachableTargetError(ValueError):
    """A Cartesian target outside the workspace; ``result`` holds the closest reachable point."""

    def __init__(self, target: np.ndarray, result: IKResult) -> None:
        super().__init__(
            f"target {np.round(target, 4).tolist()} is unreachable: the closest reachable point is "
            f"{np.round(result.position, 4).tolist()}, {result.position_error * 1e3:.1f} mm away"
        )
        self.target = target
        self.result = result


@dataclass(frozen=True)
class _Chain:
    names: tuple[str, ...]
    qpos: np.ndarray
    dof: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def _chain(model: mujoco.MjModel, joints) -> _Chain:
    """Hinge and slide joints used by IK (default: all of them), with their limits."""
    scalar = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    if joints is None:
        ids = [j for j in range(model.njnt) if int(model.jnt_type[j]) in scalar]
    else:
        ids = joint_ids(model, joints)
        for name, j in zip(joints, ids, strict=True):
            if int(model.jnt_type[j]) not in scalar:
                raise ValueError(f"joints: joint {name!r} is not a hinge or slide")
    if not ids:
        raise ValueError("joints: the model has no hinge or slide joint")
    limited = model.jnt_limited[ids].astype(bool)
    rng = model.jnt_range[ids]
    return _Chain(
        names=tuple(model.joint(j).name for j in ids),
        qpos=model.jnt_qposadr[ids].astype(int),
        dof=model.jnt_dofadr[ids].astype(int),
        lower=np.where(limited, rng[:, 0], -np.inf),
        upper=np.where(limited, rng[:, 1], np.inf),
    )


def _site_id(model: mujoco.MjModel, site: str) -> int:
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise ValueError(f"site: the model has no site {site!r}")
    return sid


def _orientation_error(data: mujoco.MjData, sid: int, quat: np.ndarray) -> np.ndarray:
    """World-frame rotation vector taking the site's orientation to ``quat``."""
    current = np.empty(4)
    mujoco.mju_mat2Quat(current, data.site_xmat[sid])
    local = np.empty(3)
    mujoco.mju_subQuat(local, quat, current)  # current * exp(local) = quat, local in site frame
    return data.site_xmat[sid].reshape(3, 3) @ local


def _dls(
    model, data, chain, sid, target, quat, q, *, w_rot, rest, rest_gain, tol, max_iter, damping
):
    """Damped least-squares iterations from ``q``; returns (q, position error, rot error, iters)."""
    n = chain.qpos.size
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))

    def error(qv):
        data.qpos[chain.qpos] = qv
        mujoco.mj_kinematics(model, data)
        e_p = target - data.site_xpos[sid]
        if quat is None:
            return e_p, np.zeros(3)
        return e_p, _orientation_error(data, sid, quat)

    e_p, e_r = error(q)
    cost = e_p @ e_p + w_rot**2 * (e_r @ e_r)
    lam = damping
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 (the count is returned)
        if np.sqrt(e_p @ e_p) < tol and np.sqrt(e_r @ e_r) < tol:
            break
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        if quat is None:
            jac, e = jacp[:, chain.dof], e_p
        else:
            jac = np.vstack([jacp[:, chain.dof], w_rot * jacr[:, chain.dof]])
            e = np.concatenate([e_p, w_rot * e_r])
        accepted = False
        while lam < 1e6:
            free = np.ones(n, dtype=bool)
            for _ in range(n):  # drop joints at a limit that the step pushes outwards
                jf = jac * free
                inv = jf.T @ np.linalg.inv(jf @ jf.T + lam**2 * np.eye(jf.shape[0]))
                dq = inv @ e
                if rest is not None:
                    # The pull fades out near the target so the last steps are pure DLS.
                    gain = rest_gain * min(1.0, np.sqrt(cost) / 1e-2)
                    dq += (np.eye(n) - inv @ jf) @ (gain * (rest - q) * free)
                out = ((q >= chain.upper - 1e-12) & (dq > 0)) | (
                    (q <= chain.lower + 1e-12) & (dq < 0)
                )
                if not np.any(out & free):
                    break
                free &= ~out
            norm = np.linalg.norm(dq)
            if norm > 0.5:
                dq *= 0.5 / norm
            q_new = np.clip(q + dq, chain.lower, chain.upper)
            ep_new, er_new = error(q_new)
            cost_new = ep_new @ ep_new + w_rot**2 * (er_new @ er_new)
            if cost_new < cost:
                q, e_p, e_r, cost = q_new, ep_new, er_new, cost_new
                lam = max(lam * 0.5, 1e-6)
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            error(q)  # leave data at the best posture
            break
    return q, float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r)), it


def solve_ik(
    model: mujoco.MjModel,
    site: str,
    position,
    quat=None,
    *,
    joints=None,
    q0=None,
    rest=None,
    rest_gain: float = 0.05,
    orientation_weight: float = 0.3,
    tol: float = 1e-5,
    reach_tolerance: float = 1e-3,
    orientation_tolerance: float = 1e-2,
    max_iter: int = 200,
    damping: float = 1e-2,
    restarts: int = 8,
    seed: int = 0,
    data: mujoco.MjData | None = None,
) -> IKResult:
    """Joint angles that put ``site`` at ``position`` (and orientation ``quat``), within limits.

    Parameters
    ----------
    model : mujoco.MjModel
    site : str
        Name of the site to place.
    position : array (3,)
        Target position in the world frame (m).
    quat : array (4,), optional
        Target orientation as a unit quaternion ``(w, x, y, z)``.
    joints : sequence of str, optional
        Joints IK may move (default: every hinge and slide); the others keep ``data``'s values.
    q0 : array (n,), optional
        Initial guess (default: the values in ``data``, or the model's ``qpos0``).
    rest : array (n,), optional
        Posture the redundant DOFs are pulled towards in the null space (default ``q0``).
    rest_gain : float
        Gain of that null-space pull per iteration.
    orientation_weight : float
        Metres per radian in the stacked error.
    tol : float
        Convergence tolerance of the iterations (m and rad).
    reach_tolerance, orientation_tolerance : float
        Errors up to which the target counts as reached (1 mm, 0.01 rad).
    max_iter, restarts, seed : int
        Iterations per attempt; attempts from random postures when the first fails; their seed.
    damping : float
        Initial damping ``lambda``.
    data : mujoco.MjData, optional
        Scratch data to work in (never the live simulation data); one is made when omitted.

    Returns
    -------
    IKResult
    """
    sid = _site_id(model, site)
    chain = joints if isinstance(joints, _Chain) else _chain(model, joints)
    target = vector(position, "position", 3)
    if quat is not None:
        quat = vector(quat, "quat", 4)
        norm = np.linalg.norm(quat)
        if norm < 1e-9:
            raise ValueError("quat must be a non-zero quaternion")
        quat = quat / norm
    tol = positive_float(tol, "tol")
    reach_tolerance = positive_float(reach_tolerance, "reach_tolerance")
    orientation_tolerance = positive_float(orientation_tolerance, "orientation_tolerance")
    max_iter = positive_int(max_iter, "max_iter")
    restarts = positive_int(restarts, "restarts", minimum=0)
    w_rot = positive_float(orientation_weight, "orientation_weight")
    damping = positive_float(damping, "damping")
    rest_gain = positive_float(rest_gain, "rest_gain", allow_zero=True)
    if data is None:
        data = mujoco.MjData(model)
    n = chain.qpos.size
    if q0 is None:
        q0 = data.qpos[chain.qpos].copy()
    q0 = np.clip(vector(q0, "q0", n), chain.lower, chain.upper)
    rest = q0.copy() if rest is None else vector(rest, "rest", n)

    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(chain.lower), chain.lower, -np.pi)
    hi = np.where(np.isfinite(chain.upper), chain.upper, np.pi)
    best = None
    total = 0
    for attempt in range(restarts + 1):
        start = q0 if attempt == 0 else rng.uniform(lo, hi)
        q, ep, er, it = _dls(
            model,
            data,
            chain,
            sid,
            target,
            quat,
            start,
            w_rot=w_rot,
            rest=rest if rest_gain > 0 else None,
            rest_gain=rest_gain,
            tol=tol,
            max_iter=max_iter,
            damping=damping,
        )
        total += it
        score = ep + w_rot * er
        if best is None or score < best[0]:
            best = (score, q, ep, er)
        if ep <= 10.0 * tol and (quat is None or er <= 10.0 * tol):
            break  # converged; otherwise a restart may find a better (or the only) solution
    _, q, ep, er = best
    data.qpos[chain.qpos] = q
    mujoco.mj_kinematics(model, data)
    reachable = ep <= reach_tolerance and (quat is None or er <= orientation_tolerance)
    return IKResult(
        q=q.copy(),
        reachable=bool(reachable),
        position=data.site_xpos[sid].copy(),
        position_error=ep,
        orientation_error=er,
        iterations=total,
    )


class InverseKinematics:
    """IK of one site as a callable ``ik(point) -> q``.

    Parameters
    ----------
    model : mujoco.MjModel
    site : str
    joints : sequence of str, optional
        Joints IK may move (default: every hinge and slide).
    q0 : array (n,), optional
        Initial guess and rest posture (default: the model's ``qpos0``, or its first keyframe
        when it has one).
    warm_start : bool
        Start each solve from the last reachable solution instead of ``q0``. Off by default, so
        that ``ik`` is a function of the target alone (the same point always gives the same
        joints, and nearby points give nearby joints): a redundant arm started from wherever it
        was last drifts along its self-motion manifold, which ruins derivatives of ``ik`` taken
        by finite differences (as the superposition's Cartesian rest position does).
    **options
        Further keyword arguments of :func:`solve_ik` (``tol``, ``reach_tolerance``, ...).

    Examples
    --------
    >>> ik = InverseKinematics(arm_model(), "fingertip")   # doctest: +SKIP
    >>> q = ik([0.4, -0.1, 1.0])                            # doctest: +SKIP
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site: str,
        *,
        joints=None,
        q0=None,
        warm_start: bool = False,
        **options,
    ):
        self.model = model
        self.warm_start = bool(warm_start)
        self.site = site
        _site_id(model, site)
        self.chain = _chain(model, joints)
        self.data = mujoco.MjData(model)
        if model.nkey > 0:
            mujoco.mj_resetDataKeyframe(model, self.data, 0)
        if q0 is not None:
            self.data.qpos[self.chain.qpos] = vector(q0, "q0", self.chain.qpos.size)
        self.rest = self.data.qpos[self.chain.qpos].copy()
        self.last_q = self.rest.copy()
        self.options = options

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the chain's joints."""
        return self.chain.names

    def solve(self, position, quat=None) -> IKResult:
        """Solve with :func:`solve_ik` from ``q0`` (or the last solution with ``warm_start``).

        The result is returned, never raised.
        """
        result = solve_ik(
            self.model,
            self.site,
            position,
            quat,
            joints=self.chain,
            q0=self.last_q if self.warm_start else self.rest,
            rest=self.rest,
            data=self.data,
            **self.options,
        )
        if result.reachable:
            self.last_q = result.q.copy()
        return result

    def __call__(self, position, quat=None) -> np.ndarray:
        """Joint vector for a Cartesian point; :class:`UnreachableTargetError` if out of reach."""
        result = self.solve(position, quat)
        if not result.reachable:
            raise UnreachableTargetError(as_float_array(position, "position"), result)
        return result.q
