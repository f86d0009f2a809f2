r"""The two-thirds power law and piecewise planarity of a 3-D (or 2-D) movement trace.

Pure analysis functions for any recorded or simulated endpoint trajectory, e.g. a fingertip
logged by :class:`dmpkit.robot.ExecutionLoop` or a recording read with
:func:`dmpkit.data.io.read_trajectory`. Along the curve ``r(t)``,

.. math::

    v = \lVert \dot r \rVert, \qquad
    \kappa = \frac{\lVert \dot r \times \ddot r \rVert}{\lVert \dot r \rVert^3}, \qquad
    R = 1 / \kappa,

and the two-thirds power law [3]_ ``A = k kappa^(2/3)`` between the angular velocity ``A = v / R``
and the curvature is, equivalently, ``v = k R^(1/3)``. The exponent and the velocity gain factor
are estimated by ordinary least squares on

.. math::

    \log v = \log k + \beta \log R

per cycle (the law predicts ``beta = 1/3``), with ``r^2`` as the goodness of fit. Samples near
inflection points, where the curvature vanishes and ``R`` diverges, are left out.

Schaal (2006) [1]_ and Schaal and Sternad [2]_ report both on rhythmic arm movements. Piecewise
planarity [4]_ is measured on figure-8 patterns: the cycle is split into its two lobes by
the sign of the curvature of its projection onto the best-fitting plane, a plane is fitted to
each lobe by principal components (its normal is the direction of least variance), and the
report gives each lobe's out-of-plane RMS over its size and the angle between the two normals.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006, pp. 261-280
   (section 3.2).
.. [2] S. Schaal and D. Sternad, "Origins and violations of the 2/3 power law in rhythmic
   three-dimensional arm movements," *Experimental Brain Research* 136, 2001, pp. 60-72.
.. [3] F. Lacquaniti, C. Terzuolo and P. Viviani, "The law relating the kinematic and figural
   aspects of drawing movements," *Acta Psychologica* 54, 1983, pp. 115-130.
.. [4] J. F. Soechting and C. A. Terzuolo, "Organization of arm movements in three-dimensional
   space. Wrist motion is piecewise planar," *Neuroscience* 23, 1987, pp. 53-61.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfiltfilt

from dmpkit._validation import as_float_array, positive_float, positive_int
from dmpkit.data.differentiation import differentiate, is_uniform
from dmpkit.data.trajectory import Trajectory, check_times

#: Samples whose curvature is below this fraction of the segment's median are taken to lie near
#: an inflection point and left out of the regression.
INFLECTION_THRESHOLD = 0.05


@dataclass(frozen=True)
class CurveKinematics:
    """Differential geometry of a sampled curve.

    Attributes
    ----------
    t : array (T,)
    position, velocity, acceleration : arrays (T, 3)
        Two-dimensional inputs are embedded in the plane ``z = 0``.
    speed : array (T,)
        Tangential velocity ``v``.
    curvature : array (T,)
        ``kappa`` (1 / length unit).
    radius : array (T,)
        Radius of curvature ``R = 1 / kappa`` (``inf`` where ``kappa = 0``).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    speed: np.ndarray
    curvature: np.ndarray
    radius: np.ndarray


@dataclass(frozen=True)
class PowerLawFit:
    """Log-log regression ``log v = log k + beta log R`` over one stretch of a movement.

    Attributes
    ----------
    beta : float
        Exponent (1/3 under the power law).
    k : float
        Velocity gain factor (length^(2/3) / s).
    r2 : float
        Coefficient of determination of the log-log fit.
    k_origin, r2_origin : float
        Gain and ``r^2`` of ``v = k R^{1/3}`` fitted through the origin (the straight line of
        a ``v`` against ``R^{1/3}`` plot, the visual check of the law).
    n_samples : int
        Samples used (inflection points excluded).
    t_start, t_end : float
        The stretch analysed.
    """

    beta: float
    k: float
    r2: float
    k_origin: float
    r2_origin: float
    n_samples: int
    t_start: float
    t_end: float


@dataclass(frozen=True)
class PowerLawAnalysis:
    """The power law of a movement: one fit per cycle and one over all cycles together.

    Attributes
    ----------
    cycles : list of PowerLawFit
        One per whole cycle (a single entry when no period was given).
    pooled : PowerLawFit
        All used samples of all cycles in one regression.
    kinematics : CurveKinematics
    used : array (T,) of bool
        Samples that entered the regressions.
    """

    cycles: list[PowerLawFit]
    pooled: PowerLawFit
    kinematics: CurveKinematics
    used: np.ndarray

    @property
    def beta(self) -> np.ndarray:
        """Exponent of every cycle."""
        return np.array([c.beta for c in self.cycles])

    @property
    def r2(self) -> np.ndarray:
        """``r^2`` of every cycle."""
        return np.array([c.r2 for c in self.cycles])

    @property
    def k(self) -> np.ndarray:
        """Velocity gain factor of every cycle."""
        return np.array([c.k for c in self.cycles])


@dataclass(frozen=True)
class PlaneFit:
    """A plane fitted to points by principal components.

    Attributes
    ----------
    centre, normal : arrays (3,)
        The points' mean and the unit direction of least variance.
    rms : float
        Root-mean-square distance of the points from the plane.
    size : float
        Extent of the points along their first principal direction.
    n_points : int
    """

    centre: np.ndarray
    normal: np.ndarray
    rms: float
    size: float
    n_points: int

    @property
    def flatness(self) -> float:
        """Out-of-plane RMS over size (0 for a planar set)."""
        return self.rms / self.size


@dataclass(frozen=True)
class LobePlanarity:
    """Piecewise planarity of one cycle of a figure 8.

    Attributes
    ----------
    lobes : tuple of two PlaneFit
        The lobe of positive and the lobe of negative projected curvature.
    whole : PlaneFit
        One plane through the whole cycle.
    angle_deg : float
        Angle between the lobes' normals, in [0, 90] degrees.
    """

    lobes: tuple[PlaneFit, PlaneFit]
    whole: PlaneFit
    angle_deg: float


# ---------------------------------------------------------------------- geometry


def _points(y, name: str = "y") -> np.ndarray:
    """Positions as a finite (T, 3) array (2-D curves embedded at ``z = 0``)."""
    y = as_float_array(y, name, ndim=2)
    if y.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have 2 or 3 columns (x, y[, z]), got shape {y.shape}")
    if y.shape[1] == 2:
        y = np.column_stack([y, np.zeros(len(y))])
    return y


def _arguments(t, y):
    if isinstance(t, Trajectory):
        if y is not None:
            raise TypeError("y must not be given with a Trajectory")
        t, y = t.t, t.y
    if y is None:
        raise TypeError("y is required when t is an array of times")
    t = check_times(t, "t", min_samples=5)
    y = _points(y)
    if len(y) != len(t):
        raise ValueError(f"y must have one row per time in t ({len(t)}), got {len(y)}")
    return t, y


def curvature(velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
    """Curvature ``kappa = |v x a| / |v|^3`` from velocity and acceleration rows (T, 3).

    Where the speed is zero the curvature is undefined and returned as NaN.
    """
    cross = np.cross(velocity, acceleration)
    speed = np.linalg.norm(velocity, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed > 0, np.linalg.norm(cross, axis=1) / speed**3, np.nan)


def curve_kinematics(
    t: np.ndarray | Trajectory,
    y: np.ndarray | None = None,
    *,
    differentiation: str = "savgol",
    window: int = 11,
    cutoff: float | None = None,
) -> CurveKinematics:
    """Tangential velocity, curvature and radius of curvature of a sampled curve.

    Parameters
    ----------
    t : array (T,) or Trajectory
        Sample times, or a trajectory whose positions are used.
    y : array (T, 3) or (T, 2)
        Positions.
    differentiation : str
        Method of :func:`dmpkit.data.differentiation.differentiate` (default Savitzky-Golay).
    window : int
        Savitzky-Golay window in samples.
    cutoff : float, optional
        Cut-off frequency (Hz) of a zero-phase second-order Butterworth low-pass applied to the
        positions first, for noisy recordings (needs uniform sampling).
    """
    t, y = _arguments(t, y)
    if cutoff is not None:
        cutoff = positive_float(cutoff, "cutoff")
        if not is_uniform(t):
            raise ValueError("cutoff needs uniformly sampled times t")
        rate = 1.0 / float(np.mean(np.diff(t)))
        if cutoff >= rate / 2:
            raise ValueError(f"cutoff must be below the Nyquist frequency {rate / 2:g} Hz")
        sos = butter(2, cutoff, fs=rate, output="sos")
        y = sosfiltfilt(sos, y, axis=0)
    yd, ydd = differentiate(t, y, method=differentiation, window=window)
    kappa = curvature(yd, ydd)
    with np.errstate(divide="ignore"):
        radius = np.where(kappa > 0, 1.0 / kappa, np.inf)
    return CurveKinematics(t, y, yd, ydd, np.linalg.norm(yd, axis=1), kappa, radius)


def fit_plane(points: np.ndarray) -> PlaneFit:
    r"""Least-squares plane through points (N, 3) by principal components.

    .. math::

        C = \frac{1}{N} \sum_i (p_i - \bar p)(p_i - \bar p)^T, \qquad
        n = e_{\min}(C), \qquad \mathrm{rms} = \sqrt{\lambda_{\min}(C)}
    """
    p = as_float_array(points, "points", ndim=2)
    if p.shape[1] != 3 or p.shape[0] < 3:
        raise ValueError(f"points must be (N >= 3, 3), got shape {p.shape}")
    centre = p.mean(axis=0)
    _, vectors = np.linalg.eigh(np.cov((p - centre).T, bias=True))
    size = float(np.ptp((p - centre) @ vectors[:, 2]))
    if size == 0.0:
        raise ValueError("points must not all coincide")
    normal = vectors[:, 0]
    # The distances themselves, not the square root of the eigenvalue, which loses precision.
    rms = float(np.sqrt(np.mean(((p - centre) @ normal) ** 2)))
    return PlaneFit(centre, normal, rms, size, len(p))


def normal_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (degrees, in [0, 90]) between two plane normals, whatever their signs."""
    c = abs(float(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.degrees(np.arccos(min(c, 1.0))))


# ---------------------------------------------------------------------- power law


def fit_power_law(
    speed: np.ndarray, radius: np.ndarray, t: np.ndarray | None = None
) -> PowerLawFit:
    r"""Regress ``log v`` on ``log R`` (and ``v`` on ``R^{1/3}`` through the origin).

    .. math::

        \beta = \frac{\mathrm{cov}(\log R, \log v)}{\mathrm{var}(\log R)}, \qquad
        \log k = \overline{\log v} - \beta\, \overline{\log R}, \qquad
        k_0 = \frac{\sum v R^{1/3}}{\sum R^{2/3}}
    """
    v = as_float_array(speed, "speed", ndim=1)
    r = np.asarray(radius, float)
    if r.shape != v.shape:
        raise ValueError(f"radius must have the shape of speed {v.shape}, got {r.shape}")
    if v.size < 3:
        raise ValueError(f"speed: at least 3 samples are needed for a fit, got {v.size}")
    if np.any(v <= 0) or np.any(~np.isfinite(r)) or np.any(r <= 0):
        raise ValueError("speed and radius must be positive and finite")
    lr, lv = np.log(r), np.log(v)
    sxx = float(np.sum((lr - lr.mean()) ** 2))
    if sxx <= 1e-24 * lr.size:
        raise ValueError("radius is constant over the samples: the exponent is undefined")
    beta = float(np.sum((lr - lr.mean()) * (lv - lv.mean())) / sxx)
    log_k = float(lv.mean() - beta * lr.mean())
    resid = lv - log_k - beta * lr
    syy = float(np.sum((lv - lv.mean()) ** 2))
    r2 = 1.0 - float(resid @ resid) / syy if syy > 0 else 1.0
    x = np.cbrt(r)
    k0 = float(v @ x / (x @ x))
    res0 = v - k0 * x
    r2_0 = 1.0 - float(res0 @ res0) / float(np.sum((v - v.mean()) ** 2))
    times = (np.nan, np.nan) if t is None else (float(t[0]), float(t[-1]))
    return PowerLawFit(beta, float(np.exp(log_k)), r2, k0, r2_0, int(v.size), *times)


def _segments(t: np.ndarray, period: float | None, trim: int) -> list[np.ndarray]:
    """Index arrays of the whole cycles (or of the whole trace) inside the trimmed samples."""
    inner = np.arange(trim, len(t) - trim)
    if inner.size < 5:
        raise ValueError(f"y: too few samples ({len(t)}) for differentiation windows of {trim}")
    if period is None:
        return [inner]
    span = t[inner[-1]] - t[inner[0]]
    n = int(np.floor(span / period + 1e-9))
    if n < 1:
        raise ValueError(
            f"y covers {t[-1] - t[0]:.4g} s ({span:.4g} s after trimming the ends), "
            f"fewer than one cycle of period {period:g} s"
        )
    t0 = t[inner[0]]
    out = []
    for i in range(n):
        sel = inner[(t[inner] >= t0 + i * period) & (t[inner] < t0 + (i + 1) * period)]
        if sel.size < 8:
            raise ValueError(f"period {period:g} s holds fewer than 8 samples; sample faster")
        out.append(sel)
    return out


def _regular(
    kin: CurveKinematics, index: np.ndarray, threshold: float, min_speed: float = 0.0
) -> np.ndarray:
    """Return the samples of ``index`` away from inflection points and stops."""
    kappa = kin.curvature[index]
    speed = kin.speed[index]
    ok = np.isfinite(kappa) & (speed > 0)
    if not np.any(ok):
        raise ValueError("y does not move: the speed is zero")
    ok &= speed >= min_speed * float(np.max(speed))
    extent = float(np.max(np.ptp(kin.position[index], axis=0)))
    typical = float(np.median(kappa[ok]))
    if extent == 0.0 or typical * extent < 1e-6:
        raise ValueError(
            "y is a straight line: its curvature vanishes, so the radius of curvature and the "
            "power law are undefined"
        )
    return index[ok & (kappa >= threshold * typical)]


def power_law(
    t: np.ndarray | Trajectory,
    y: np.ndarray | None = None,
    *,
    period: float | None = None,
    inflection_threshold: float = INFLECTION_THRESHOLD,
    min_speed: float = 0.0,
    differentiation: str = "savgol",
    window: int = 11,
    cutoff: float | None = None,
) -> PowerLawAnalysis:
    """Estimate the power law ``v = k R^beta`` of a movement, per cycle.

    Parameters
    ----------
    t : array (T,) or Trajectory
        Sample times, or a trajectory.
    y : array (T, 3) or (T, 2)
        Positions (any length unit; ``k`` carries it).
    period : float, optional
        Cycle duration (s) of a rhythmic movement: each whole cycle is fitted on its own. Without
        it the whole trace is one segment (a discrete movement, a handwriting sample).
    inflection_threshold : float
        Samples whose curvature is below this fraction of the segment's median curvature are
        near an inflection point (``R`` diverges there) and are left out.
    min_speed : float
        Samples slower than this fraction of the segment's peak speed are left out too (the
        start and the stop of a discrete movement, where ``log v`` diverges).
    differentiation, window, cutoff
        As for :func:`curve_kinematics`. The first and last ``window`` samples are dropped
        (edge effects of the derivatives).

    Returns
    -------
    PowerLawAnalysis

    Raises
    ------
    ValueError
        For non-finite positions, a straight line (no curvature), a trace shorter than one
        period, or a segment whose radius of curvature does not vary (a circle: the exponent
        is undefined).
    """
    t, y = _arguments(t, y)
    window = positive_int(window, "window", minimum=5)
    if period is not None:
        period = positive_float(period, "period")
    threshold = positive_float(inflection_threshold, "inflection_threshold", allow_zero=True)
    if threshold >= 1.0:
        raise ValueError(f"inflection_threshold must be below 1, got {threshold}")
    min_speed = positive_float(min_speed, "min_speed", allow_zero=True)
    if min_speed >= 1.0:
        raise ValueError(f"min_speed must be below 1, got {min_speed}")
    segments = _segments(t, period, window)
    kin = curve_kinematics(t, y, differentiation=differentiation, window=window, cutoff=cutoff)
    used = np.zeros(len(t), dtype=bool)
    fits = []
    for index in segments:
        keep = _regular(kin, index, threshold, min_speed)
        used[keep] = True
        fits.append(fit_power_law(kin.speed[keep], kin.radius[keep], t[index]))
    sel = np.flatnonzero(used)
    span = t[segments[0][0] : segments[-1][-1] + 1]
    pooled = fit_power_law(kin.speed[sel], kin.radius[sel], span)
    return PowerLawAnalysis(fits, pooled, kin, used)


# ---------------------------------------------------------------------- planarity


def _projected_curvature(kin: CurveKinematics, index: np.ndarray, normal: np.ndarray):
    """Signed curvature of the curve's projection onto the plane of ``normal``."""
    cross = np.cross(kin.velocity[index], kin.acceleration[index]) @ normal
    speed_in_plane = np.linalg.norm(np.cross(kin.velocity[index], normal), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed_in_plane > 0, cross / speed_in_plane**3, 0.0)


def lobe_planarity(
    t: np.ndarray | Trajectory,
    y: np.ndarray | None = None,
    *,
    period: float | None = None,
    inflection_threshold: float = INFLECTION_THRESHOLD,
    differentiation: str = "savgol",
    window: int = 11,
    cutoff: float | None = None,
) -> list[LobePlanarity]:
    """Plane fits of the two lobes of a figure 8, per cycle.

    Each cycle is projected onto its best-fitting plane; the projection's signed curvature
    changes sign at the two inflection points near the node of the 8, so its sign assigns every
    sample to a lobe (samples with curvature below ``inflection_threshold`` of the median are
    left out, as in :func:`power_law`). A plane is then fitted to each lobe in 3-D
    (:func:`fit_plane`).

    Parameters
    ----------
    t, y, period, inflection_threshold, differentiation, window, cutoff
        As for :func:`power_law`.

    Returns
    -------
    list of LobePlanarity
        One per whole cycle (one for the whole trace without ``period``). The first lobe is the
        one of positive curvature about the normal of the first cycle's plane, so lobes keep
        their identity from cycle to cycle.

    Raises
    ------
    ValueError
        For bad input as :func:`power_law`, or a cycle without two lobes (a curve whose
        projected curvature does not change sign, e.g. an ellipse).
    """
    t, y = _arguments(t, y)
    window = positive_int(window, "window", minimum=5)
    if period is not None:
        period = positive_float(period, "period")
    threshold = positive_float(inflection_threshold, "inflection_threshold", allow_zero=True)
    segments = _segments(t, period, window)
    kin = curve_kinematics(t, y, differentiation=differentiation, window=window, cutoff=cutoff)
    reference = None
    out = []
    for index in segments:
        whole = fit_plane(kin.position[index])
        normal = whole.normal
        if reference is None:
            reference = normal
        elif normal @ reference < 0:
            normal = -normal
        signed = _projected_curvature(kin, index, normal)
        typical = float(np.median(np.abs(signed)))
        if typical * whole.size < 1e-6:
            raise ValueError("y is a straight line: its curvature vanishes")
        strong = np.abs(signed) >= threshold * typical
        lobes = []
        for side in (signed > 0, signed < 0):
            sel = index[side & strong]
            if sel.size < 5:
                raise ValueError(
                    "y has no two lobes in a cycle: the curvature of its projection does not "
                    "change sign (not a figure 8)"
                )
            lobes.append(fit_plane(kin.position[sel]))
        angle = normal_angle(lobes[0].normal, lobes[1].normal)
        out.append(LobePlanarity((lobes[0], lobes[1]), whole, angle))
    return out
