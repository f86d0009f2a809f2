"""Beat bookkeeping of the drumming humanoid.

The 8-beat pattern, the metronome, and the assignment of measured hits to beats.

Paper section 2.2: the two arms drum in anti-phase and the left arm hits the cymbal on beats 3, 5
and 7 of an 8-beat pattern, moving there by a discrete movement triggered at the velocity zero
crossing of the left stick at impact. Schaal (2006) does not say how beats are counted. Here the
beats are the union of both arms' impacts: in anti-phase the arms alternate, so the left arm plays
the odd beats 1, 3, 5, 7 and the right arm the even beats 2, 4, 6, 8, and the beat rate is twice the
arm frequency. At the left impact of a beat the arm moves, if needed, to the instrument of its next
beat (two beats later): with the paper's pattern it goes to the cymbal at beat 1 and back to the
drum at beat 7.

Everything here is pure (no simulation): it is used by the experiment's controller at run time
and by its analysis afterwards.

References
----------
Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans and
humanoid robotics. In *Adaptive Motion of Animals and Machines*, Springer, 261-280.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from dmpkit._validation import positive_float

#: Instruments the humanoid can play.
INSTRUMENTS = ("drum", "cymbal")
#: Beats per bar.
BAR = 8
#: The pattern of Schaal (2006): the cymbal on beats 3, 5 and 7, the drum otherwise.
PAPER_PATTERN = ("drum", "drum", "cymbal", "drum", "cymbal", "drum", "cymbal", "drum")
ARMS = ("left", "right")


def validate_pattern(pattern: Sequence[str]) -> tuple[str, ...]:
    """Check an 8-beat pattern of instrument names and return it as a tuple.

    Beat ``k`` (0-based) is played by :func:`beat_arm` ``(k)``; the right arm has no cymbal
    posture, so its beats (2, 4, 6, 8) must be ``"drum"``.

    Raises
    ------
    TypeError
        If ``pattern`` is a string or holds something other than strings.
    ValueError
        If it does not have 8 beats, names an unknown instrument, or puts the right arm on the
        cymbal.
    """
    if isinstance(pattern, str) or not isinstance(pattern, Sequence):
        raise TypeError(
            f"pattern must be a sequence of {BAR} instrument names, got {type(pattern).__name__}"
        )
    pattern = tuple(pattern)
    if len(pattern) != BAR:
        raise ValueError(f"pattern must have {BAR} beats, got {len(pattern)}")
    for k, name in enumerate(pattern):
        if not isinstance(name, str):
            raise TypeError(f"pattern[{k}] must be an instrument name, got {type(name).__name__}")
        if name not in INSTRUMENTS:
            raise ValueError(
                f"pattern[{k}]: unknown instrument {name!r}; choose from {', '.join(INSTRUMENTS)}"
            )
        if beat_arm(k) == "right" and name != "drum":
            raise ValueError(
                f"pattern[{k}] (beat {k + 1}) is the right arm's and must be 'drum': only the "
                "left arm reaches the cymbal"
            )
    return pattern


def beat_arm(beat: int) -> str:
    """Return the arm playing beat ``beat`` (0-based, counted over the whole performance).

    The left on even beats (1, 3, 5, 7 of a bar), the right on odd ones.
    """
    return "left" if int(beat) % 2 == 0 else "right"


def bar_and_beat(beat: int) -> tuple[int, int]:
    """``(bar, beat in bar)`` of a 0-based beat, both 1-based as a musician counts."""
    beat = int(beat)
    return beat // BAR + 1, beat % BAR + 1


@dataclass
class BeatTracker:
    """Counts the measured impacts of both arms into beats and says when the left arm must move.

    Each impact is given the next beat that belongs to its arm: when the arms alternate this is
    simply the next beat; when an arm's impact was not detected the skipped beat is recorded in
    :attr:`missed` and counting stays in step with the arms.

    Parameters
    ----------
    pattern : sequence of str
        The 8-beat pattern (:func:`validate_pattern`).

    Attributes
    ----------
    hits : list of (float, str, int)
        ``(time, arm, beat)`` of every impact counted.
    missed : list of int
        Beats skipped because their arm's impact was not seen.
    left_at : str
        The instrument the left arm is at (or moving to).
    """

    pattern: Sequence[str]
    hits: list[tuple[float, str, int]] = field(default_factory=list)
    missed: list[int] = field(default_factory=list)
    next_beat: int = 0

    def __post_init__(self) -> None:
        """Check the pattern and start the left arm at the instrument of beat 1."""
        self.pattern = validate_pattern(self.pattern)
        self.left_at = self.pattern[0]

    def impact(self, arm: str, t: float) -> int:
        """Count an impact of ``arm`` at time ``t``; returns its beat (0-based)."""
        if arm not in ARMS:
            raise ValueError(f"arm must be 'left' or 'right', got {arm!r}")
        beat = self.next_beat
        if beat_arm(beat) != arm:
            self.missed.append(beat)
            beat += 1
        self.hits.append((float(t), arm, beat))
        self.next_beat = beat + 1
        return beat

    def instrument(self, beat: int) -> str:
        """Return the instrument the pattern gives beat ``beat``."""
        return self.pattern[int(beat) % BAR]

    def left_move(self, beat: int) -> str | None:
        """At the left impact of ``beat``.

        The instrument to move the left arm to for its next beat (``beat + 2``), or ``None`` when it
        is already there. Updates :attr:`left_at`.
        """
        if beat_arm(beat) != "left":
            raise ValueError(f"beat {beat} is the right arm's")
        target = self.instrument(beat + 2)
        if target == self.left_at:
            return None
        self.left_at = target
        return target


def check_tempo(value, name: str) -> float:
    """Return a tempo in beats a minute: a finite number > 0 (``ValueError`` naming ``name``)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{name} must be a tempo > 0 beats a minute, got {value!r}")
    if not value > 0:
        raise ValueError(f"{name} must be a tempo > 0 beats a minute, got {value!r}")
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


def minimum_jerk(u: np.ndarray) -> np.ndarray:
    """``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` on ``[0, 1]``, 0 before and 1 after."""
    # One plain float (the metronome at every control tick): float arithmetic, no array.
    u = min(max(u, 0.0), 1.0) if type(u) is float else np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


@dataclass(frozen=True)
class TempoProfile:
    r"""A metronome whose tempo changes smoothly from ``bpm`` to ``bpm_after``.

    .. math::

        b(t) = b_0 + (b_1 - b_0)\, s\!\left(\frac{t - t_c}{T}\right), \qquad
        n(t) = \int_0^t \frac{b(t')}{60}\, dt'

    with the minimum-jerk ramp ``s`` of duration ``T`` from ``t_c`` on, so the tempo and its
    first two derivatives are continuous; ``n(t)`` counts beats (closed form with
    ``int_0^u s = 5u^4/2 - 3u^5 + u^6``). Beat ``k`` sounds at ``n(t) = k + lead``.

    Parameters
    ----------
    bpm, bpm_after : float
        Tempo before and after the change (beats a minute, > 0).
    change_at : float
        Start of the change (s); ``inf`` for a constant tempo.
    ramp : float
        Duration of the change (s, > 0).
    lead : float
        Beats before beat 0 (the performance starts ``lead`` beats before its first beat).
    """

    bpm: float = 120.0
    bpm_after: float = 150.0
    change_at: float = float("inf")
    ramp: float = 2.0
    lead: float = 0.5

    def __post_init__(self) -> None:
        """Check the tempi and the time of the change."""
        for name in ("bpm", "bpm_after"):
            check_tempo(getattr(self, name), name)
        if not self.change_at >= 0:
            raise ValueError(f"change_at must be >= 0 s, got {self.change_at!r}")
        positive_float(self.ramp, "ramp")
        positive_float(self.lead, "lead", allow_zero=True)

    def tempo(self, t) -> np.ndarray:
        """Tempo (beats a minute) at times ``t``."""
        one = type(t) is float  # one time, as the metronome asks at every control tick
        u = ((t if one else np.asarray(t, float)) - self.change_at) / self.ramp
        tempo = self.bpm + (self.bpm_after - self.bpm) * minimum_jerk(u)
        return np.float64(tempo) if one else tempo

    def beats(self, t) -> np.ndarray:
        """Beats elapsed since ``t = 0``, ``n(t)``."""
        t = np.asarray(t, float)
        u = np.clip((t - self.change_at) / self.ramp, 0.0, None)
        inside = np.minimum(u, 1.0)
        ramp_integral = inside**4 * (2.5 - 3.0 * inside + inside**2) + np.maximum(u - 1.0, 0.0)
        return (self.bpm * t + (self.bpm_after - self.bpm) * self.ramp * ramp_integral) / 60.0

    def beat_times(self, count: int) -> np.ndarray:
        """Return the times of beats ``0 .. count - 1`` (s).

        Solutions of ``n(t) = k + lead`` by Newton's method (``n`` is increasing and smooth, ``n' =
        b / 60``).
        """
        k = np.arange(int(count), dtype=float) + self.lead
        t = 60.0 * k / self.bpm
        for _ in range(50):
            step = (self.beats(t) - k) * 60.0 / self.tempo(t)
            t = t - step
            if np.all(np.abs(step) < 1e-13):
                break
        return t

    def duration_of(self, beats: float) -> float:
        """Return the time at which ``beats`` beats (after the lead) have sounded."""
        return float(self.beat_times(int(np.ceil(beats)) + 1)[-1])


def assign_hits(hit_times, beat_times, tolerance: float) -> tuple[list[list[int]], list[int]]:
    """Match measured hits to metronome beats.

    Each hit goes to the nearest beat if it is within ``tolerance`` seconds of it.

    Returns
    -------
    per_beat : list of lists of int
        For every beat, the indices of its hits (empty: lost; two or more: doubled).
    stray : list of int
        Hits near no beat.
    """
    hits = np.asarray(hit_times, float)
    beats = np.asarray(beat_times, float)
    tolerance = positive_float(tolerance, "tolerance")
    per_beat: list[list[int]] = [[] for _ in beats]
    stray = []
    for i, t in enumerate(hits):
        if beats.size == 0:
            stray.append(i)
            continue
        k = int(np.argmin(np.abs(beats - t)))
        if abs(beats[k] - t) <= tolerance:
            per_beat[k].append(i)
        else:
            stray.append(i)
    return per_beat, stray


def relative_phase(left_times, right_times, clock=None) -> np.ndarray:
    r"""Relative phase (degrees) of the right arm's hits within the left arm's cycles.

    For a right hit at ``t_R`` between consecutive left hits ``t_L < t_R < t_L'``:

    .. math:: \Delta\phi = 360^\circ \, \frac{c(t_R) - c(t_L)}{c(t_L') - c(t_L)}

    with the clock ``c`` (default the time itself; :meth:`TempoProfile.beats` measures in beats,
    so that a cycle shortening during a tempo change does not bias the phase). 180 degrees is
    exact anti-phase.
    """
    clock = (lambda t: t) if clock is None else clock
    left = np.sort(np.asarray(left_times, float))
    out = []
    for t in np.asarray(right_times, float):
        i = np.searchsorted(left, t)
        if 0 < i < left.size:
            a, b, c = (float(clock(x)) for x in (left[i - 1], t, left[i]))
            out.append(360.0 * (b - a) / (c - a))
    return np.array(out)
