r"""Unit quaternions and rotation vectors: the few maps an orientation DMP needs.

Quaternions are ``(w, x, y, z)`` arrays (scalar first, as MuJoCo and movement_primitives write
them), batched over leading axes. A rotation by the angle ``theta`` about the unit axis ``n`` is
the quaternion ``q = (cos(theta / 2), sin(theta / 2) n)`` and the rotation vector
``r = theta n``; ``q`` and ``-q`` are the same rotation (the double cover of SO(3) by the unit
sphere S^3).

The orientation DMPs of :mod:`dmpkit.primitives.cartesian_discrete` run their linear transformation
system on the rotation vector of an orientation relative to a reference,

.. math::

    q(t) = \operatorname{Exp}(r(t)) \otimes q_\mathrm{ref}, \qquad
    r = 2 \log(q \otimes \bar q_\mathrm{ref}),

and need, besides products and the exponential and logarithmic maps, the left Jacobian of SO(3)
that turns the rate of ``r`` into the world-frame angular velocity,
``omega = J_l(r) dr/dt`` [2]_, and its time derivative for the angular acceleration. Ude et al.
[1]_ formulate the orientation DMP this way; :func:`mean` averages orientations as Markley et al.
[3]_ discuss.

Why no library: ``pytransform3d`` (a dependency of movement_primitives) and ``numpy-quaternion``
both offer products and exp/log maps, but neither the time derivative of the left Jacobian nor the
rotation-vector branch selection (``r + 2 pi k r / |r|``) used to keep a goal-relative rotation
vector continuous through the double-cover boundary; ``pytransform3d`` checks its input on every
call (tens of microseconds, per step of a 1 kHz loop) and ``numpy-quaternion`` is a compiled
extension. The functions here are a few lines each, vectorised over samples, and keep the core's
imports at numpy. The tests check them against ``pytransform3d`` where it is installed.

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [2] Sola, J., Deray, J., Atchuthan, D. (2018). A micro Lie theory for state estimation in
   robotics. arXiv:1812.01537 (the left Jacobian of SO(3), Eq. 143-146).
.. [3] Markley, F. L., Cheng, Y., Crassidis, J. L., Oshman, Y. (2007). Averaging quaternions.
   Journal of Guidance, Control, and Dynamics 30(4), 1193-1197.
"""

from __future__ import annotations

import numpy as np

from dmpkit._jit import jit
from dmpkit._validation import as_float_array

UNIT_TOLERANCE = 1e-6
"""Largest accepted deviation of an input quaternion's norm from 1 (it is then renormalised)."""

_SMALL = 0.1
"""Below this rotation angle (rad) the Jacobian coefficients use their Taylor series."""

TWO_PI = 2.0 * np.pi


def unit_quaternions(value, name: str, n: int | None = None) -> np.ndarray:
    """Return the validated unit quaternions ``(..., 4)``, renormalised to rounding error.

    Raises ``ValueError`` naming ``name`` for NaN or infinite entries, a last axis that is not 4
    long, ``n`` rows expected and another number given, or a norm further than
    :data:`UNIT_TOLERANCE` from 1 (a non-unit quaternion is not an orientation; dividing it by its
    norm would hide a wrong input).
    """
    q = as_float_array(value, name)
    if q.ndim == 0 or q.shape[-1] != 4:
        raise ValueError(f"{name} must hold quaternions (w, x, y, z) along its last axis of "
                         f"length 4, got shape {q.shape}")
    if n is not None and (q.ndim != 2 or q.shape[0] != n):
        raise ValueError(f"{name} must have shape ({n}, 4), got {q.shape}")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    bad = np.abs(norm - 1.0) > UNIT_TOLERANCE
    if np.any(bad):
        where = np.flatnonzero(bad.ravel())[0]
        raise ValueError(
            f"{name} must be unit quaternions; entry {where} has norm {norm.ravel()[where]:.9g}"
        )
    return q / norm


@jit
def _product_kernel(p, q, out):
    for i in range(p.shape[0]):
        pw, px, py, pz = p[i, 0], p[i, 1], p[i, 2], p[i, 3]
        qw, qx, qy, qz = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        out[i, 0] = pw * qw - px * qx - py * qy - pz * qz
        out[i, 1] = pw * qx + px * qw + py * qz - pz * qy
        out[i, 2] = pw * qy - px * qz + py * qw + pz * qx
        out[i, 3] = pw * qz + px * qy - py * qx + pz * qw


def product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Return the Hamilton product ``p q`` (broadcast over leading axes).

    It is the rotation ``q`` followed by ``p``.
    """
    p, q = np.broadcast_arrays(np.asarray(p, float), np.asarray(q, float))
    out = np.empty(p.shape)
    _product_kernel(np.ascontiguousarray(p.reshape(-1, 4)), np.ascontiguousarray(q.reshape(-1, 4)),
                    out.reshape(-1, 4))
    return out


def conjugate(q: np.ndarray) -> np.ndarray:
    """``q*``, the inverse of a unit quaternion."""
    out = np.array(q, float, copy=True)
    out[..., 1:] *= -1.0
    return out


def exp(r: np.ndarray) -> np.ndarray:
    r"""Return the unit quaternion of the rotation vector ``r``.

    :math:`\operatorname{Exp}(r) = (\cos(|r|/2), \sin(|r|/2)\, r / |r|)`.

    Unit to rounding error for every ``r`` (no renormalisation is needed or done), so an
    orientation computed from a rotation vector never leaves the unit sphere.
    """
    r = np.asarray(r, float)
    half = 0.5 * np.sqrt(np.sum(r * r, axis=-1))
    out = np.empty((*r.shape[:-1], 4))
    out[..., 0] = np.cos(half)
    # sin(h) / (2 h) -> 1/2 as h -> 0; np.sinc(x) = sin(pi x) / (pi x).
    out[..., 1:] = (0.5 * np.sinc(half / np.pi))[..., None] * r
    return out


def _direction(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the norm over the last axis and the unit vector, exact for tiny entries.

    ``|v|^2`` underflows to a subnormal below ``1e-154`` and loses digits, and ``1 / |v|``
    overflows below ``1e-308``; the unit vector of a zero vector is zero.
    """
    m = np.max(np.abs(v), axis=-1)
    safe = np.where(m > 0.0, m, 1.0)[..., None]
    scaled = v / safe
    n = np.linalg.norm(scaled, axis=-1)
    unit = scaled / np.where(n > 0.0, n, 1.0)[..., None]
    return m * n, unit


def log(q: np.ndarray) -> np.ndarray:
    """Rotation vector of ``q`` with angle ``2 atan2(|v|, w)`` in ``[0, 2 pi]``.

    The sign of ``q`` is respected: ``log(-q)`` has the angle ``2 pi - theta`` about the same
    axis, the other branch of the same rotation (for ``-1``, ``2 pi`` about x).
    :func:`principal_log` takes the shorter one.
    """
    q = np.asarray(q, float)
    w = q[..., 0]
    v = q[..., 1:]
    s, unit = _direction(v)
    angle = 2.0 * np.arctan2(s, w)
    # Near the identity (s -> 0, w -> 1) the rotation vector is 2 v / w to first order.
    small = (s < 1e-12) & (w > 0.0)
    out = np.where(
        small[..., None], (2.0 / np.where(small, w, 1.0))[..., None] * v, angle[..., None] * unit
    )
    # -1 is the full turn 2 pi about any axis; one is picked (x) so that Exp(log(-1)) = -1.
    full_turn = (s == 0.0) & (w < 0.0)
    if np.any(full_turn):
        out[full_turn] = [TWO_PI, 0.0, 0.0]
    return out


def principal_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector of the rotation ``q`` with angle in ``[0, pi]`` (``q`` and ``-q`` alike)."""
    q = np.asarray(q, float)
    sign = np.where(q[..., :1] < 0.0, -1.0, 1.0)
    return log(sign * q)


def nearest_branch(r: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Return the rotation vector of the same rotation as ``r`` that is nearest to ``reference``.

    The rotation vectors of one rotation are ``r + 2 pi k r / |r|`` for integer ``k``; the one
    nearest to ``reference`` has ``|r| + 2 pi k`` nearest to the projection of ``reference`` on the
    axis. (For ``r = 0`` the branches are the spheres ``|r| = 2 pi k``, and the axis is taken from
    ``reference``.)
    """
    r = np.asarray(r, float)
    reference = np.broadcast_to(np.asarray(reference, float), r.shape)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    ref_norm = np.linalg.norm(reference, axis=-1, keepdims=True)
    tiny = angle < 1e-12
    axis = np.where(
        tiny,
        reference / np.where(ref_norm > 0.0, ref_norm, 1.0),
        r / np.where(tiny, 1.0, angle),
    )
    along = np.sum(axis * reference, axis=-1, keepdims=True)
    k = np.round((along - angle) / TWO_PI)
    return (angle + TWO_PI * k) * axis


def unwrap(r: np.ndarray, reverse: bool = False) -> np.ndarray:
    """Rotation vectors ``(T, 3)`` made continuous along a trajectory by branch selection.

    Each sample is replaced by its branch nearest to the previous sample (the next one with
    ``reverse``, which keeps the last sample as given: a goal-relative trajectory stays 0 at its
    goal).
    """
    out = np.array(r, float, copy=True)
    order = range(out.shape[0] - 2, -1, -1) if reverse else range(1, out.shape[0])
    step = 1 if reverse else -1
    for i in order:
        out[i] = nearest_branch(out[i], out[i + step])
    return out


def continuous(q: np.ndarray) -> np.ndarray:
    """Quaternions ``(T, 4)`` with signs flipped so consecutive samples are in one hemisphere.

    Sensors and converters often return ``q`` or ``-q`` at will (e.g. ``w >= 0``); the flipped
    samples are the same rotations, but a trajectory through them is discontinuous on S^3.
    """
    q = np.array(q, float, copy=True)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0.0, -1.0, 1.0))])
    return q * flips[:, None]


def angle_between(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Return the rotation angle (rad, in ``[0, pi]``) between the orientations ``p`` and ``q``.

    The same for ``-p`` or ``-q``. Computed as ``2 atan2(|v|, |w|)`` of ``p q*``, accurate to
    rounding for small angles (``arccos`` of the dot product loses half the digits there).
    """
    rel = product(p, conjugate(q))
    return 2.0 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions."""
    q = np.asarray(q, float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Return the vectors ``v`` rotated by ``q``."""
    return np.einsum("...ij,...j->...i", to_matrix(q), np.asarray(v, float))


def mean(q: np.ndarray, iterations: int = 50) -> np.ndarray:
    """Return the intrinsic (Karcher) mean of orientations ``(T, 4)``.

    The ``m`` at which the rotation vectors ``principal_log(q_k m*)`` average to zero, by
    fixed-point iteration from the eigenvector mean of Markley et al. (2007).
    """
    q = np.asarray(q, float)
    _, vectors = np.linalg.eigh(q.T @ q)
    m = vectors[:, -1]
    for _ in range(iterations):
        step = principal_log(product(q, conjugate(m))).mean(axis=0)
        m = product(exp(step), m)
        if np.linalg.norm(step) < 1e-15:
            break
    return m / np.linalg.norm(m)


# ---------------------------------------------------------------------- Jacobians


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``u x v`` along the last axis (``np.cross`` costs ten times more on single vectors)."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    v0, v1, v2 = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0], axis=-1)


@jit
def _coefficients(t: float):
    """Return ``a = (1 - cos t) / t^2``, ``b = (t - sin t) / t^3`` and ``a' / t``, ``b' / t``.

    ``1 - cos t`` is computed as ``2 sin^2(t / 2)``; below :data:`_SMALL` the Taylor series are
    used (the closed forms cancel there: ``b'`` loses ``60 eps / t^4`` of its digits); their
    truncation error there is under 1e-16.
    """
    t2 = t * t
    if t < _SMALL:
        t4 = t2 * t2
        a = 0.5 - t2 / 24.0 + t4 / 720.0 - t4 * t2 / 40320.0 + t4 * t4 / 3628800.0
        b = 1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t4 * t2 / 362880.0 + t4 * t4 / 39916800.0
        da = -1.0 / 12.0 + t2 / 180.0 - t4 / 6720.0 + t4 * t2 / 453600.0
        db = -1.0 / 60.0 + t2 / 1260.0 - t4 / 60480.0 + t4 * t2 / 4989600.0
        return a, b, da, db
    one_minus_cos = 2.0 * np.sin(0.5 * t) ** 2
    sin = np.sin(t)
    a = one_minus_cos / t2
    b = (t - sin) / (t2 * t)
    da = (t * sin - 2.0 * one_minus_cos) / (t2 * t2)
    db = (one_minus_cos * t - 3.0 * (t - sin)) / (t2 * t2 * t)
    return a, b, da, db


@jit
def _rates_kernel(r, rd, rdd, omega, alpha):
    """``omega = J_l(r) rd`` and ``alpha = J_l(r) rdd + (dJ_l/dt) rd`` row by row."""
    for i in range(r.shape[0]):
        x, y, z = r[i, 0], r[i, 1], r[i, 2]
        u, v, w = rd[i, 0], rd[i, 1], rd[i, 2]
        a, b, da, db = _coefficients(np.sqrt(x * x + y * y + z * z))
        # c1 = r x rd, c2 = r x c1
        c1x, c1y, c1z = y * w - z * v, z * u - x * w, x * v - y * u
        c2x, c2y, c2z = y * c1z - z * c1y, z * c1x - x * c1z, x * c1y - y * c1x
        omega[i, 0] = u + a * c1x + b * c2x
        omega[i, 1] = v + a * c1y + b * c2y
        omega[i, 2] = w + a * c1z + b * c2z
        p, q, s = rdd[i, 0], rdd[i, 1], rdd[i, 2]
        e1x, e1y, e1z = y * s - z * q, z * p - x * s, x * q - y * p
        e2x, e2y, e2z = y * e1z - z * e1y, z * e1x - x * e1z, x * e1y - y * e1x
        # rd x c1
        f1x, f1y, f1z = v * c1z - w * c1y, w * c1x - u * c1z, u * c1y - v * c1x
        dot = x * u + y * v + z * w  # theta dtheta/dt
        alpha[i, 0] = p + a * e1x + b * e2x + da * dot * c1x + db * dot * c2x + b * f1x
        alpha[i, 1] = q + a * e1y + b * e2y + da * dot * c1y + db * dot * c2y + b * f1y
        alpha[i, 2] = s + a * e1z + b * e2z + da * dot * c1z + db * dot * c2z + b * f1z


@jit
def _jacobian_kernel(r, out):
    for i in range(r.shape[0]):
        x, y, z = r[i, 0], r[i, 1], r[i, 2]
        a, b, _, _ = _coefficients(np.sqrt(x * x + y * y + z * z))
        k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        out[i] = np.eye(3) + a * k + b * (k @ k)


def _rows3(v) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(v, float).reshape(-1, 3))


def rates(r: np.ndarray, rd: np.ndarray, rdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the world-frame angular velocity and acceleration of ``Exp(r(t)) q_ref``.

    For a fixed ``q_ref``:

    .. math::

        \omega = J_l(r)\,\dot r, \qquad
        \dot\omega = J_l(r)\,\ddot r + \dot J_l\,\dot r, \qquad
        J_l(r) = I + a(\theta) [r]_\times + b(\theta) [r]_\times^2,

    with ``theta = |r|``, ``a = (1 - cos theta) / theta^2``, ``b = (theta - sin theta) /
    theta^3``, and, as ``dtheta/dt = (r . rd) / theta`` and ``[rd] rd = 0``,
    ``dJ_l/dt rd = a' dtheta [r] rd + b' dtheta [r]^2 rd + b [rd][r] rd``.
    """
    shape = np.shape(r)
    r3, rd3, rdd3 = _rows3(r), _rows3(rd), _rows3(rdd)
    omega, alpha = np.empty_like(r3), np.empty_like(r3)
    _rates_kernel(r3, rd3, rdd3, omega, alpha)
    return omega.reshape(shape), alpha.reshape(shape)


def angular_velocity(r: np.ndarray, rd: np.ndarray) -> np.ndarray:
    """``omega = J_l(r) dr/dt`` (:func:`rates`)."""
    return rates(r, rd, np.zeros(np.shape(rd)))[0]


def angular_acceleration(r: np.ndarray, rd: np.ndarray, rdd: np.ndarray) -> np.ndarray:
    """``d/dt (J_l(r) dr/dt)`` (:func:`rates`)."""
    return rates(r, rd, rdd)[1]


def log_rates(
    r: np.ndarray, omega: np.ndarray, alpha: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """Return the rates ``(dr/dt, d2r/dt2)`` of the rotation vector.

    From the world-frame angular velocity and acceleration: the inverses of :func:`angular_velocity`
    and :func:`angular_acceleration` (singular at ``|r| = 2 pi k``, ``k >= 1``).
    """
    r, omega = np.asarray(r, float), np.asarray(omega, float)
    jac = left_jacobian(r)
    rd = np.linalg.solve(jac, omega[..., None])[..., 0]
    if alpha is None:
        return rd, None
    rest = rates(r, rd, np.zeros_like(rd))[1]
    rdd = np.linalg.solve(jac, (np.asarray(alpha, float) - rest)[..., None])[..., 0]
    return rd, rdd


def left_jacobian(r: np.ndarray) -> np.ndarray:
    """Return the left Jacobian ``J_l(r)`` of SO(3), shape ``(..., 3, 3)``."""
    r3 = _rows3(r)
    out = np.empty((r3.shape[0], 3, 3))
    _jacobian_kernel(r3, out)
    return out.reshape((*np.shape(r)[:-1], 3, 3))
