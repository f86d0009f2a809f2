r"""The spatial scaling of a pose replay: the map from the learned movement to a new start and goal.

With ``scaling="similarity"`` a :class:`~dmpkit.primitives.cartesian_discrete.CartesianDMP` runs the
learned movement from the demonstration's own start to its goal and maps it by

.. math::

    y = g + S (x - g_\mathrm{demo}),

with ``S`` the rotation and scaling that takes the demonstrated displacement to the new one
(:func:`similarity`), separately for the position and for the rotation vector: the
frame-independent spatial scaling of Koutras and Doulgeri [1]_. :class:`PoseFrame` is that map
(the identity with ``scaling="none"``).

References
----------
.. [1] Koutras, L., Doulgeri, Z. (2020). A novel DMP formulation for global and frame independent
   spatial scaling in the task space. IEEE International Conference on Robot and Human
   Interactive Communication (RO-MAN).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SCALINGS = ("none", "similarity")
"""How a replay to a new start and goal maps the demonstration (see
:class:`~dmpkit.primitives.cartesian_discrete.CartesianDMP`)."""


def similarity(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    r"""Return the matrix ``S = (|b| / |a|) R`` with ``S a = b``.

    ``R`` is the smallest rotation taking the direction of ``a`` to that of ``b`` (about ``a x b``,
    Rodrigues' formula); the identity when ``a`` or ``b`` is shorter than ``tol``.

    .. math::

        R = I + [k]_\times + \frac{1 - c}{|k|^2} [k]_\times^2, \qquad
        k = \hat a \times \hat b, \quad c = \hat a \cdot \hat b,

    and, for opposite directions (``c = -1``), the half turn about an axis normal to ``a``.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if na < tol or nb < tol:
        return np.eye(3)
    ua, ub = a / na, b / nb
    k = np.cross(ua, ub)
    c = float(ua @ ub)
    sk = float(np.linalg.norm(k))
    if sk < 1e-12 and c < 0.0:
        normal = np.cross(ua, np.eye(3)[int(np.argmin(np.abs(ua)))])
        normal /= np.linalg.norm(normal)
        rot = 2.0 * np.outer(normal, normal) - np.eye(3)
    else:
        kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        rot = np.eye(3) + kx + (kx @ kx) * ((1.0 - c) / sk**2 if sk > 0.0 else 0.5)
    return (nb / na) * rot


@dataclass
class PoseFrame:
    """The map from the inner DMP's coordinates ``x`` to the replay's coordinates ``y``.

    ``y = goal + S (x - anchor)`` (``S`` block-diagonal over position and rotation vector), and
    the orientation's reference quaternion.
    """

    goal: np.ndarray
    anchor: np.ndarray
    scale: np.ndarray
    reference: np.ndarray
    start: np.ndarray
    demo: tuple[np.ndarray, np.ndarray]
    identity: bool

    @classmethod
    def make(cls, scaling, start, goal, demo_start, demo_goal, reference) -> PoseFrame:
        """Return the map of a replay from ``start`` to ``goal``.

        Parameters
        ----------
        scaling : {"none", "similarity"}
            The identity, or the similarity of the demonstrated displacement
            ``demo_goal - demo_start`` to the new ``goal - start``.
        start, goal, demo_start, demo_goal : arrays (6,)
            Position and rotation vector of the replay's and the demonstration's start and goal.
        reference : array (4,)
            The orientation's reference quaternion.
        """
        demo = (demo_start.copy(), demo_goal.copy())
        if scaling == "none":
            return cls(goal.copy(), goal.copy(), np.eye(6), reference, start.copy(), demo, True)
        scale = np.zeros((6, 6))
        scale[:3, :3] = similarity(demo_goal[:3] - demo_start[:3], goal[:3] - start[:3])
        scale[3:, 3:] = similarity(demo_goal[3:] - demo_start[3:], goal[3:] - start[3:])
        return cls(goal.copy(), demo_goal.copy(), scale, reference, start.copy(), demo, False)

    def with_goal(self, goal: np.ndarray) -> PoseFrame:
        """Return the map of the same movement to another goal."""
        return PoseFrame.make("none" if self.identity else "similarity", self.start, goal,
                              *self.demo, self.reference)

    def to_inner(self, y: np.ndarray, yd: np.ndarray | None = None):
        """``x`` (and ``dx/dt``) of a replay state."""
        if self.identity:
            return y, yd
        inv = np.linalg.inv(self.scale)
        return self.anchor + inv @ (y - self.goal), None if yd is None else inv @ yd

    def from_inner(self, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray):
        """``(y, dy/dt, d2y/dt2)`` (rows or sample arrays) of inner states."""
        if self.identity:
            return x, xd, xdd
        s = self.scale
        return self.goal + (x - self.anchor) @ s.T, xd @ s.T, xdd @ s.T
