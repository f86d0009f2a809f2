"""The requested drawing patterns: ellipses and figure 8s in a plane in front of the arm.

The teacher data of the drawing experiment (:mod:`dmpkit.experiments.drawing`): each pattern of
Schaal (2006) [1]_, section 3.2, as a fingertip path in the world frame (:class:`DrawingPattern`),
the sizes and width/height ratios drawn (:func:`ellipse`, :func:`figure8`), and the same pattern
drawn by an ideal harmonic Cartesian generator (:func:`harmonic_trace`), the control condition
for which the two-thirds power law of Schaal and Sternad [2]_ holds exactly.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 3.2, Figs. 5 and 6).
.. [2] S. Schaal and D. Sternad, "Origins and violations of the 2/3 power law in rhythmic
   three-dimensional arm movements," *Experimental Brain Research* 136, 2001, pp. 60-72.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmpkit._validation import choice, positive_float, positive_int
from dmpkit.robot.control import CONTROL_RATE

KINDS = ("ellipse", "figure8")
PLANES = ("frontal", "oblique")
#: Centre of every pattern (m, world frame): in front of the right shoulder, at chest height.
PATTERN_CENTRE = (0.40, -0.12, 1.00)
#: Angle (deg) of the oblique plane about the vertical, from the frontal plane.
OBLIQUE_ANGLE = 45.0


@dataclass(frozen=True)
class DrawingPattern:
    """A requested fingertip pattern in a plane in front of the arm.

    Parameters
    ----------
    kind : {"ellipse", "figure8"}
        An ellipse ``u = W/2 cos phi, v = H/2 sin phi``, or an upright figure 8
        ``u = W/2 sin 2 phi, v = H/2 sin phi`` (two lobes, one above the other, node at the
        centre), with ``phi = 2 pi f t``.
    width, height : float
        Extents (m) along the plane's horizontal axis ``u`` and its vertical axis ``v``.
    plane : {"frontal", "oblique"}
        The frontal plane (normal along ``x``, the arm's forward direction) or that plane
        turned by :data:`OBLIQUE_ANGLE` about the vertical.
    frequency : float
        Cycles per second.
    centre : tuple of 3 floats
        Centre of the pattern in the world frame (m).
    """

    kind: str
    width: float
    height: float
    plane: str = "frontal"
    frequency: float = 1.0
    centre: tuple[float, float, float] = PATTERN_CENTRE

    def __post_init__(self) -> None:
        """Check the kind, plane, sizes, frequency and centre."""
        choice(self.kind, "kind", KINDS)
        choice(self.plane, "plane", PLANES)
        positive_float(self.width, "width")
        positive_float(self.height, "height")
        positive_float(self.frequency, "frequency")
        if np.shape(self.centre) != (3,):
            raise ValueError(f"centre must have 3 entries, got {self.centre!r}")

    @property
    def period(self) -> float:
        """Period of the pattern (s)."""
        return 1.0 / self.frequency

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the unit vectors ``u`` (horizontal) and ``v`` (vertical) of the plane."""
        a = np.radians(OBLIQUE_ANGLE if self.plane == "oblique" else 0.0)
        return np.array([np.sin(a), np.cos(a), 0.0]), np.array([0.0, 0.0, 1.0])

    def normal(self) -> np.ndarray:
        """Return the unit normal of the pattern's plane."""
        u, v = self.axes()
        return np.cross(u, v)

    def phase_at(self, t: np.ndarray) -> np.ndarray:
        """Return the phase ``2 pi f t`` wrapped to ``[0, 2 pi)`` at the times ``t`` (s)."""
        return np.mod(2.0 * np.pi * self.frequency * np.asarray(t, float), 2.0 * np.pi)

    def points(self, phase: np.ndarray) -> np.ndarray:
        """Fingertip targets (N, 3) at the pattern phases ``phase`` (rad)."""
        phase = np.asarray(phase, float)
        u, v = self.axes()
        if self.kind == "ellipse":
            a, b = 0.5 * self.width * np.cos(phase), 0.5 * self.height * np.sin(phase)
        else:
            a, b = 0.5 * self.width * np.sin(2.0 * phase), 0.5 * self.height * np.sin(phase)
        return np.asarray(self.centre) + a[:, None] * u + b[:, None] * v


# ---------------------------------------------------------------------- the conditions

#: Major axes (m, along the plane's horizontal) of the small, medium and large ellipses.
ELLIPSE_SIZES = (("small", 0.07), ("medium", 0.20), ("large", 0.50))
#: Minor over major axis of every ellipse.
ELLIPSE_ASPECT = 0.5
#: Height (m) of every figure 8 and its width/height ratios.
FIGURE8_HEIGHT = 0.30
FIGURE8_RATIOS = (("small", 0.25), ("medium", 0.5), ("large", 1.0))


#: Seconds of trace kept on either side of the analysed cycles (more than the analysis trims).
TRACE_MARGIN = 0.05


def ellipse(size: float, plane: str, frequency: float = 1.0) -> DrawingPattern:
    """Return an ellipse of major axis ``size`` (horizontal), minor ``ELLIPSE_ASPECT size``."""
    return DrawingPattern("ellipse", size, ELLIPSE_ASPECT * size, plane, frequency)


def figure8(ratio: float, frequency: float = 1.0) -> DrawingPattern:
    """Return a frontal figure 8 of height :data:`FIGURE8_HEIGHT` and width ``ratio`` times that."""
    return DrawingPattern("figure8", ratio * FIGURE8_HEIGHT, FIGURE8_HEIGHT, "frontal", frequency)


def harmonic_trace(
    pattern: DrawingPattern, cycles: int, rate: float = CONTROL_RATE
) -> tuple[np.ndarray, np.ndarray]:
    """Return the pattern drawn by an ideal harmonic Cartesian generator.

    Sampled at ``rate`` over ``cycles`` periods and :data:`TRACE_MARGIN` on either side.

    For an ellipse ``u = a cos wt, v = b sin wt`` the law is exact:
    ``v = w (a b)^{1/3} R^{1/3}`` (so ``beta = 1/3`` and ``k = w (ab)^{1/3}``).
    """
    cycles = positive_int(cycles, "cycles")
    rate = positive_float(rate, "rate")
    t = np.arange(round((cycles * pattern.period + 2 * TRACE_MARGIN) * rate) + 1) / rate
    t -= TRACE_MARGIN
    return t, pattern.points(2.0 * np.pi * pattern.frequency * t)
