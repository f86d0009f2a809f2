"""Argument checks shared by every public entry point.

Each check raises ``ValueError`` or ``TypeError`` whose message starts with the argument's name,
so a user sees which input was wrong before any numerics run.

Arguments that set a size (a number of samples, kernels or pixels) are checked against
:data:`MEMORY_LIMIT` before anything is allocated (:func:`check_memory`): an allocation that
would not fit is refused with a message that says how much it needs and which argument to change,
instead of a ``MemoryError`` (or the operating system killing the process) minutes later.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

import numpy as np

MEMORY_LIMIT = 4 * 1024**3
"""Largest working memory, in bytes, that one call may plan to allocate (4 GiB).

Every DMP workload dmpkit is built for fits far below it: a 30-DOF rollout of one million samples
(17 minutes at 1 kHz) needs about 0.7 GiB, the fit of a 10^5-sample demonstration with 500
kernels about 0.4 GiB. Above it a machine with 8 GiB (a laptop, a CI runner) starts swapping or
kills the process; a request that large is almost always a mistyped ``dt``, ``t_end`` or
``n_basis``. Raise it (``dmpkit._validation.MEMORY_LIMIT = ...``) for deliberate large jobs.
"""

MAX_BASIS = 10_000
"""Most kernels per DOF: more than any demonstration can constrain (a kernel needs about ten
samples, so 10^4 kernels already ask for 10^5 samples per DOF)."""

GAIN_RANGE = (1e-3, 1e5)
"""Accepted range of the dimensionless gains of a DMP (``alpha_z``, ``beta_z``, the phase and
goal gains; 25 in Schaal 2006). Replays stay within 2e-4 of the demonstration over all of it; at
1e-300 the spring constant ``alpha_z beta_z`` underflows to zero and the step matrices overflow."""

MIN_STEPS_PER_DURATION = 20
"""Fewest sampling steps in a discrete movement's duration. With 20 steps a replay is within 1 %
of the movement's amplitude of the finely sampled one; with 1 step it misses by a third, and a
duration of 1e-9 steps overshoots the goal 45-fold."""

TIME_RANGE = (1e-9, 1e9)
"""Accepted duration of a demonstration, in seconds (a nanosecond to 30 years). The exact step
matrices hold a sample step ``h`` through ``1 / h^3``; at 1e-300 s it underflows to zero, at
1e300 s the matrix exponential overflows."""

MIN_STEP_RATIO = 1e-12
"""Smallest step as a fraction of the time constant ``tau``. The exact step matrices hold the
inputs as cubics over the step, whose Taylor coefficients scale as ``1 / h^3``; below about
``1e-100`` they overflow, and long before that a movement would need more steps than fit in
memory. ``1e-12`` leaves every step matrix well inside double precision."""


def real_dtype(value: Any, name: str) -> None:
    """Refuse values that converting to float would change: complex, booleans and strings.

    ``np.asarray(..., dtype=float)`` drops an imaginary part (with only a ``ComplexWarning``),
    reads ``True`` as 1 and parses ``"1.5"``; every public entry point refuses them instead, as the
    NPZ reader refuses an array whose dtype is not integer or float.

    Raises
    ------
    TypeError
        ``value`` (or an array it converts to) holds complex numbers, booleans or strings.
    """
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be numeric, got a string")
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be numeric, got a bool")
    if isinstance(value, (complex, np.complexfloating)):
        raise TypeError(f"{name} must be real, got a complex number")
    if isinstance(value, (list, tuple, np.ndarray)):
        kind = value.dtype.kind if isinstance(value, np.ndarray) else _list_kind(value)
        if kind == "c":
            raise TypeError(
                f"{name} must be real, got complex values (their imaginary parts would be lost)"
            )
        if kind == "b":
            raise TypeError(f"{name} must be numeric, got booleans (use astype(float) if meant)")
        if kind in "USV":
            raise TypeError(f"{name} must be numeric, got strings")
        if kind == "O" and isinstance(value, np.ndarray):
            for item in value.ravel():
                if isinstance(item, _NOT_REAL):
                    raise TypeError(
                        f"{name} must be numeric, got an object array holding "
                        f"{type(item).__name__} values"
                    )


_NOT_REAL = (str, bytes, bool, np.bool_, complex, np.complexfloating)


def _list_kind(value: list | tuple) -> str:
    """Return the dtype kind numpy gives a nested list (``"O"`` for a ragged one)."""
    try:
        return np.asarray(value).dtype.kind
    except (TypeError, ValueError):
        return "O"


def as_float_array(value: Any, name: str, ndim: int | tuple[int, ...] | None = None) -> np.ndarray:
    """Convert ``value`` to a finite float64 array, checking its number of dimensions.

    Complex, boolean and string values are refused (:func:`real_dtype`), not cast.
    """
    if type(value) is not float and not (
        isinstance(value, np.ndarray) and value.dtype.kind in "iuf"
    ):
        real_dtype(value, name)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be numeric array-like, got {type(value).__name__}") from exc
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if arr.ndim not in allowed:
            raise ValueError(
                f"{name} must have {' or '.join(map(str, allowed))} dimension(s), "
                f"got shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def positive_float(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, checking that it is a finite positive real number."""
    # A plain float (the common case, e.g. a step's dt at every tick) skips the abstract check.
    if type(value) is not float and (
        isinstance(value, bool) or not isinstance(value, (Real, np.number))
    ):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out}")
    if out < 0 or (out == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {out}")
    return out


def positive_int(value: Any, name: str, minimum: int = 1) -> int:
    """Return ``value`` as an int, checking that it is an integer of at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def vector(value: Any, name: str, size: int) -> np.ndarray:
    """Return a finite vector of ``size`` entries, always a new array.

    Never the caller's, so a later change of the caller's array cannot reach the state it was
    stored in; a scalar is accepted when ``size == 1``.
    """
    arr = np.array(as_float_array(value, name, ndim=(0, 1)), dtype=float, ndmin=1)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have {size} entries (one per DOF), got shape {arr.shape}")
    return arr


def positive_vector(value: Any, name: str, size: int) -> np.ndarray:
    """Return a vector of ``size`` entries all > 0, a scalar applying to every entry (a new array).

    Raises
    ------
    ValueError
        The value is not finite, has another number of entries, or an entry is not > 0.
    """
    arr = np.array(as_float_array(value, name, ndim=(0, 1)), dtype=float, ndmin=1)
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.shape != (size,):
        raise ValueError(f"{name} must have {size} entries (one per DOF), got shape {arr.shape}")
    if np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0, got {arr.tolist()}")
    return arr


def flag(value: Any, name: str) -> bool:
    """Return ``value`` as a bool, refusing anything but ``True``, ``False`` (or numpy's)."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a bool (True or False), got {value!r}")
    return bool(value)


def choice(value: Any, name: str, options: tuple[str, ...]) -> str:
    """Check that ``value`` is one of ``options``."""
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, options))}, got {value!r}")
    return value


def bounded_float(value: Any, name: str, low: float, high: float, why: str = "") -> float:
    """``value`` as a float in ``[low, high]``; ``why`` (a clause) explains the range."""
    out = positive_float(value, name, allow_zero=low == 0.0)
    if not low <= out <= high:
        reason = f" ({why})" if why else ""
        raise ValueError(f"{name} must be in [{low:g}, {high:g}]{reason}, got {out:g}")
    return out


def gain(value: Any, name: str) -> float:
    """Return a dimensionless gain within :data:`GAIN_RANGE`."""
    return bounded_float(value, name, *GAIN_RANGE, why="a dimensionless gain of the DMP")


def demo_duration(value: float, name: str = "the demonstration's duration") -> float:
    """Return a demonstration's duration within :data:`TIME_RANGE`."""
    return bounded_float(value, name, *TIME_RANGE, why="seconds")


def n_basis_count(value: Any, name: str = "n_basis") -> int:
    """Return a number of kernels per DOF, 1 to :data:`MAX_BASIS`."""
    n = positive_int(value, name)
    if n > MAX_BASIS:
        raise ValueError(
            f"{name} must be at most {MAX_BASIS} (more kernels than any demonstration can "
            f"constrain), got {n}"
        )
    return n


def check_memory(n_values: float, what: str, hint: str) -> None:
    """Refuse work that would hold ``n_values`` float64 numbers at once above the memory limit.

    The limit is :data:`MEMORY_LIMIT`; ``what`` names the work, ``hint`` which argument to change.
    """
    need = 8.0 * float(n_values)
    if not need <= MEMORY_LIMIT:
        raise ValueError(
            f"{what} would need about {_bytes(need)} of memory, more than the "
            f"{_bytes(MEMORY_LIMIT)} allowed; {hint}"
        )


def _bytes(n: float) -> str:
    if not np.isfinite(n):
        return "an unbounded amount"
    for unit, size in (("TiB", 1024**4), ("GiB", 1024**3), ("MiB", 1024**2)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1024:.3g} KiB"


def grid_steps(t_end: float, dt: float, n_dof: int, per_sample: int, what: str) -> int:
    """Return the number of steps ``floor(t_end / dt)`` of a sampled run.

    After checking that they fit in memory: ``per_sample`` float64 arrays of ``n_dof`` columns are
    held per sample.
    """
    ratio = t_end / dt
    check_memory(
        (ratio + 1.0) * per_sample * max(n_dof, 1),
        f"{what} of {t_end:g} s sampled every {dt:g} s ({ratio:.3g} samples of {n_dof} DOF)",
        "use a larger dt or a shorter t_end",
    )
    n_steps = int(np.floor(ratio + 1e-9))
    if n_steps < 1:
        raise ValueError(f"dt ({dt:g}) must be smaller than the rollout time ({t_end:g})")
    return n_steps


GRID_SNAP = 1e-5
"""Relative distance of ``t_end / dt`` from a whole number within which a grid ends at ``t_end``."""


def snapped_step(t_end: float, dt: float) -> tuple[float, bool]:
    """Return the step of a grid from 0 to ``t_end`` and whether it was adjusted.

    When ``t_end / dt`` lies within :data:`GRID_SNAP` (relative) of a whole number ``n`` but
    not within the ``1e-9`` that :func:`grid_steps` already rounds, e.g. a clip's step stored
    in single precision (``0.0333333015`` for 1/30 s), the step is ``t_end / n``: the grid keeps
    its last sample at ``t_end`` instead of dropping it, and its step differs from ``dt`` by at
    most ``1e-5`` of it.
    """
    ratio = t_end / dt
    whole = float(np.round(ratio))
    if whole >= 1.0 and 1e-9 < abs(ratio - whole) <= GRID_SNAP * whole:
        return t_end / whole, True
    return dt, False


def movement_grid(
    duration: float, dt: Any, t_end: Any, n_values: int, per_sample: int, what: str
) -> tuple[float, float, bool, int]:
    """Check a discrete movement's sampling grid; return ``(dt, t_end, snapped, n_steps)``.

    ``dt`` must be positive and the duration must span :data:`MIN_STEPS_PER_DURATION` steps of
    it; ``t_end`` (the duration when None) is the grid's end. The step is snapped to end the
    grid at ``t_end`` (:func:`snapped_step`) and the step count is checked against memory for
    ``per_sample`` arrays of ``n_values`` columns (:func:`grid_steps`).

    Raises
    ------
    ValueError
        If ``dt`` or ``t_end`` is not positive, the duration spans too few steps, or the grid
        does not fit in memory.
    """
    dt = positive_float(dt, "dt")
    t_end = duration if t_end is None else positive_float(t_end, "t_end")
    if duration < MIN_STEPS_PER_DURATION * dt:
        raise ValueError(
            f"duration ({duration:g} s) must span at least {MIN_STEPS_PER_DURATION} steps of "
            f"dt ({dt:g} s); use a smaller dt"
        )
    dt, snapped = snapped_step(t_end, dt)
    return dt, t_end, snapped, grid_steps(t_end, dt, n_values, per_sample, what)


def step_ratio(dt: float, tau: float, name: str = "dt") -> None:
    """Refuse a step shorter than :data:`MIN_STEP_RATIO` times ``tau``."""
    if not dt >= MIN_STEP_RATIO * tau:
        raise ValueError(
            f"{name} ({dt:g} s) must be at least {MIN_STEP_RATIO:g} of the time constant tau "
            f"({tau:g} s): a shorter step is below the resolution of the exact step matrices"
        )


def finite_output(value: Any, name: str, source: str) -> np.ndarray:
    """Check the output of a user-supplied callable.

    A finite float array. ``source`` names the callable in the message (e.g. ``"ik(x)"``).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{source} must return numbers, got {type(value).__name__}") from exc
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr.ravel()))
        raise ValueError(
            f"{source} returned a non-finite {name} (entries {bad[:5].tolist()}: "
            f"{arr.ravel()[bad[:5]].tolist()})"
        )
    return arr


STATE_LIMIT = 1e100
"""Largest magnitude of a runner's state and of the values set on it (positions, velocities,
goals, amplitudes, coupling terms, learned weights). Far beyond any physical unit, and far enough
below the float64 limit (1.8e308) that the transformation system's outputs stay finite for every
accepted gain and time constant: ``alpha_z beta_z (g - y) / tau^2`` is at most about 1e123 at the
shortest accepted duration. ``1e308`` itself overflows to ``inf`` in the first step."""

MAX_PYTHON_STEPS = 2_000_000
"""Most steps a rollout may take one Python-level iteration at a time (a sequence, obstacle
avoidance). A step costs 10 to 50 microseconds, so the bound is one to two minutes of work; a
request beyond it is almost always a mistyped ``dt`` or ``t_end``. The compiled rollouts are bound
by :data:`MEMORY_LIMIT` alone."""


def state_vector(value: Any, name: str, size: int) -> np.ndarray:
    """Return a vector of ``size`` entries of magnitude at most :data:`STATE_LIMIT` (a new array).

    As :func:`vector`, for the values a runner holds or adds to its state.
    """
    arr = vector(value, name, size)
    if not np.abs(arr).max() <= STATE_LIMIT:
        raise ValueError(
            f"{name} must have entries of magnitude at most {STATE_LIMIT:g}, got "
            f"{float(np.abs(arr).max()):g}"
        )
    return arr


def bounded_scalar(value: Any, name: str) -> float:
    """Return a real number of magnitude at most :data:`STATE_LIMIT` (e.g. a coupling term)."""
    out = float(as_float_array(value, name, ndim=0))
    if not abs(out) <= STATE_LIMIT:
        raise ValueError(f"{name} must have a magnitude of at most {STATE_LIMIT:g}, got {out:g}")
    return out


def finite_learned(arrays: dict[str, Any]) -> None:
    """Refuse a model whose learned arrays were changed to NaN, inf or a huge value after its fit.

    ``arrays`` maps each attribute's name (e.g. ``"weights_"``) to its value.
    """
    for name, value in arrays.items():
        arr = np.asarray(value, dtype=float)
        if arr.size and not np.abs(arr).max() <= STATE_LIMIT:
            bad = np.flatnonzero(~(np.abs(arr.ravel()) <= STATE_LIMIT))
            raise ValueError(
                f"the model's {name} holds NaN, inf or entries above {STATE_LIMIT:g} (flat "
                f"indices {bad[:5].tolist()}): it was changed after the fit; refit the model"
            )


def python_steps(n_steps: float, what: str, hint: str) -> None:
    """Refuse a run of more than :data:`MAX_PYTHON_STEPS` Python-level steps."""
    if not n_steps <= MAX_PYTHON_STEPS:
        raise ValueError(
            f"{what} would take {n_steps:.3g} steps, more than the {MAX_PYTHON_STEPS:g} a "
            f"step-by-step rollout allows (about a minute of work); {hint}"
        )


def runner_step(dt: float, tau: float, longest: float, what: str) -> None:
    """Refuse a runner's step ``dt`` below the step matrices' resolution or above ``longest``.

    ``longest`` is the longest step that resolves the movement (a twentieth of a discrete
    movement's duration, of a rhythmic one's fastest cycle), as the rollouts require; ``what``
    names it in the message.
    """
    step_ratio(dt, tau)
    if not dt <= longest:
        raise ValueError(
            f"dt ({dt:g} s) must be at most {longest:g} s, {what}: a longer step does not "
            f"resolve the movement (the rollout refuses it too); take several shorter steps"
        )
