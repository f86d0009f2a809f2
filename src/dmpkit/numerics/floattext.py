r"""Doubles as the text Python's ``repr`` gives them, many at once: a compiled CSV row formatter.

``repr(x)`` is the shortest decimal that reads back to the same double (Steele and White 1990
[1]_; Gay 1990 [2]_). Formatting millions of cells one ``repr`` call at a time is the slow part of
writing a large CSV file, so :func:`format_rows` writes a whole table in one compiled pass.

For a double :math:`a = |x|` and a digit count :math:`n \in \{15, 16, 17\}` the candidate is
:math:`R = \operatorname{round}(a\, 10^{-q})` with :math:`q = \lfloor \log_{10} a \rfloor - n + 1`,
computed in double-double arithmetic (Dekker 1971 [3]_: about 104 bits, against an exactly rounded
table of powers of ten), and the first :math:`n` whose :math:`R\, 10^q` lies strictly inside the
interval of reals that round to :math:`a` (half a unit in the last place on each side) is taken,
trailing zeros dropped. Up to 15 digits at most one decimal of that length lies in the interval,
so it is the shortest; with 16 or 17 it is the nearest of that length, as ``repr`` chooses. A
candidate within :math:`10^{-9}` of the interval's edge is not trusted and the next length is
tried; 17 digits always read back (their rounding error is below half the smallest gap between
doubles). The text is laid out as ``repr`` does: exponent form when the decimal point sits
before the fourth zero after it or after the 16th digit, else fixed form with at least one digit
after the point.

References
----------
.. [1] Steele, G. L., White, J. L. (1990). How to print floating-point numbers accurately.
   PLDI '90, 112-126. https://doi.org/10.1145/93542.93559
.. [2] Gay, D. M. (1990). Correctly rounded binary-decimal and decimal-binary conversions.
   Numerical Analysis Manuscript 90-10, AT&T Bell Laboratories.
.. [3] Dekker, T. J. (1971). A floating-point technique for extending the available precision.
   Numerische Mathematik 18, 224-242. https://doi.org/10.1007/BF01397083
"""

from __future__ import annotations

import functools
import math
from fractions import Fraction

import numpy as np

from dmpkit._jit import jit

MAX_CELL_BYTES = 25
"""The longest text of one cell, ``-1.2345678901234567e-308``, and its separator."""
_LOWEST = -300
"""The table holds ``10^E`` for ``E`` from here to :data:`_HIGHEST`."""
_HIGHEST = 345
_SPLIT = 134217729.0  # 2^27 + 1, Dekker's splitter


@functools.lru_cache(maxsize=1)
def power_table() -> np.ndarray:
    """Return the rows ``hi, lo, e`` of ``10^E = (hi + lo) 2^e``, ``E`` from ``_LOWEST`` up.

    ``E`` runs from ``_LOWEST`` to ``_HIGHEST``.

    ``hi`` in [1, 2) and ``lo`` are the exactly rounded head and tail of the mantissa.
    """
    rows = np.empty((_HIGHEST - _LOWEST + 1, 3))
    for i, power in enumerate(range(_LOWEST, _HIGHEST + 1)):
        exact = Fraction(10) ** power
        e = exact.numerator.bit_length() - exact.denominator.bit_length()
        if Fraction(2) ** e > exact:
            e -= 1
        mantissa = exact / Fraction(2) ** e
        hi = float(mantissa)
        rows[i] = hi, float(mantissa - Fraction(hi)), e
    rows.setflags(write=False)
    return rows


@jit(inline=True)
def _two_product(a: float, b: float) -> tuple[float, float]:
    """Return ``p, e`` with ``p + e = a b`` exactly (Dekker's product)."""
    p = a * b
    t = _SPLIT * a
    a_hi = t - (t - a)
    a_lo = a - a_hi
    t = _SPLIT * b
    b_hi = t - (t - b)
    b_lo = b - b_hi
    e = ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo
    return p, e


@jit(inline=True)
def _scaled(m: float, ex: int, power: int, table: np.ndarray) -> tuple[float, float]:
    """Return ``m 2^ex 10^power`` as a double-double ``(hi, lo)``."""
    row = power - _LOWEST
    p, e = _two_product(m, table[row, 0])
    e += m * table[row, 1]
    hi = p + e
    lo = e - (hi - p)
    shift = ex + int(table[row, 2])
    return math.ldexp(hi, shift), math.ldexp(lo, shift)


@jit(inline=True)
def _digits_of(a: float, table: np.ndarray) -> tuple[int, int, bool]:
    """Return ``(R, q, sure)``: ``a = R 10^q`` to the fewest digits (15 to 17) that read back.

    One double-double product gives ``a 10^(16 - k) = W + f`` (``W`` an integer of 17 digits,
    ``0 <= f < 1``); the 15- and 16-digit candidates are ``W`` divided by 100 and 10, rounded.
    ``sure`` is False where the text may differ from ``repr``'s (though it reads back): a
    subnormal ``a``, a candidate within rounding of a decimal tie or of the interval's edge
    (where an exact tie reads back to ``a`` when its last bit is even).
    """
    sure = a >= 2.2250738585072014e-308
    m, ex = math.frexp(a)
    k = math.floor((ex - 1) * 0.30102999566398120)
    hi, lo = _scaled(m, ex, 16 - k, table)
    for _ in range(4):
        if hi < 1e16:
            k -= 1
        elif hi >= 1e17:
            k += 1
        else:
            break
        hi, lo = _scaled(m, ex, 16 - k, table)
    step = math.floor(lo)
    whole = np.int64(hi) + np.int64(step)
    frac = lo - step
    ulp_exponent = ex - 53 if sure else -1074
    row = 16 - k - _LOWEST
    # Half the gap to the neighbouring doubles, in units of 10^(k - 16) (a quarter below a power
    # of two, where the gap below is half the gap above).
    half = math.ldexp(table[row, 0], int(table[row, 2]) + ulp_exponent - 1)
    below_half = half * 0.5 if (m == 0.5 and sure) else half
    for n in (15, 16):
        # The n-digit candidate: W / 100 or W / 10 rounded (constant divisors, for speed).
        if n == 15:
            digits, rest, scale = whole // 100, (whole % 100) + frac, 100.0
        else:
            digits, rest, scale = whole // 10, (whole % 10) + frac, 10.0
        tie = 0.5 * scale
        if abs(rest - tie) < 1e-9:
            sure = False
        if rest > tie or (rest == tie and digits % 2 == 1):
            digits += 1
            rest -= scale
        edge = below_half if rest > 0 else half
        if abs(rest) < edge * (1.0 - 1e-9):
            # (Rounded up to 10^n it is the same value: the trailing zeros are dropped.)
            return digits, k - n + 1, sure
        if abs(rest) <= edge * (1.0 + 1e-9):
            sure = False
    if abs(frac - 0.5) < 1e-9:
        sure = False
    if frac > 0.5 or (frac == 0.5 and whole % 2 == 1):
        whole += 1
    return whole, k - 16, sure


@jit(inline=True)
def _write_exponent(exponent: int, out: np.ndarray, at: int) -> int:
    """Write ``e+XX`` / ``e-XX`` (two digits at least) from ``at``; return the next position."""
    out[at] = 101  # 'e'
    out[at + 1] = 45 if exponent < 0 else 43
    at += 2
    exponent = abs(exponent)
    if exponent >= 100:
        out[at] = 48 + exponent // 100
        at += 1
    out[at] = 48 + (exponent // 10) % 10
    out[at + 1] = 48 + exponent % 10
    return at + 2


@jit(inline=True)
def _write_cell(
    x: float, table: np.ndarray, out: np.ndarray, at: int, digits: np.ndarray
) -> tuple[int, bool]:
    """Write ``repr(x)`` of a finite ``x`` into ``out`` from ``at`` (``digits``: scratch, 17).

    Return the next position and whether the text is surely ``repr``'s (:func:`_digits_of`).
    """
    if x < 0 or (x == 0 and math.copysign(1.0, x) < 0):
        out[at] = 45  # '-'
        at += 1
    a = abs(x)
    if a == 0:
        out[at], out[at + 1], out[at + 2] = 48, 46, 48  # '0.0'
        return at + 3, True
    whole, q, sure = _digits_of(a, table)
    while whole % 10 == 0:
        whole //= 10
        q += 1
    nd = 0
    while whole > 0:
        digits[nd] = 48 + whole % 10
        whole //= 10
        nd += 1
    # digits[nd - 1] is the leading digit; the value is 0.d1 d2 ... * 10^point.
    point = q + nd
    if point <= -4 or point > 16:
        out[at] = digits[nd - 1]
        at += 1
        if nd > 1:
            out[at] = 46
            at += 1
            for i in range(nd - 2, -1, -1):
                out[at] = digits[i]
                at += 1
        return _write_exponent(point - 1, out, at), sure
    if point <= 0:
        out[at], out[at + 1] = 48, 46
        at += 2
        for _ in range(-point):
            out[at] = 48
            at += 1
        for i in range(nd - 1, -1, -1):
            out[at] = digits[i]
            at += 1
        return at, sure
    for i in range(nd):
        if i == point:
            out[at] = 46
            at += 1
        out[at] = digits[nd - 1 - i]
        at += 1
    if point >= nd:
        for _ in range(point - nd):
            out[at] = 48
            at += 1
        out[at], out[at + 1] = 46, 48
        at += 2
    return at, sure


@jit
def _format_rows(
    values: np.ndarray, table: np.ndarray, out: np.ndarray, starts: np.ndarray,
    unsure: np.ndarray,
) -> int:
    """Write the rows of ``values`` (finite) as CSV lines into ``out``; return the bytes written.

    ``starts`` (R + 1) receives each line's first byte; ``unsure`` (R) marks the lines whose
    text may differ from ``repr``'s (:func:`_digits_of`).
    """
    at = 0
    n_rows, n_cols = values.shape
    digits = np.empty(17, dtype=np.uint8)
    for i in range(n_rows):
        starts[i] = at
        unsure[i] = False
        for j in range(n_cols):
            at, sure = _write_cell(values[i, j], table, out, at, digits)
            if not sure:
                unsure[i] = True
            out[at] = 44 if j < n_cols - 1 else 10  # ',' or newline
            at += 1
    starts[n_rows] = at
    return at


def format_rows(values: np.ndarray) -> bytes:
    r"""Return the rows of ``values`` (R, C), finite doubles, as CSV lines of ``repr`` texts.

    The text is ``repr`` of every cell, the cells of a row joined by commas and each row ended by
    a newline (see the module docstring), written in one compiled pass; the rare lines the pass
    is unsure of (subnormal numbers, exact ties) are written by ``repr`` itself.
    """
    values = np.ascontiguousarray(values, dtype=float)
    if values.ndim != 2:
        raise ValueError(f"values must be a table (R, C), got shape {values.shape}")
    out = np.empty(values.size * MAX_CELL_BYTES, dtype=np.uint8)
    starts = np.empty(values.shape[0] + 1, dtype=np.int64)
    unsure = np.empty(values.shape[0], dtype=np.bool_)
    n = _format_rows(values, power_table(), out, starts, unsure)
    text = out[:n]
    redo = np.flatnonzero(unsure)
    if redo.size == 0:
        return text.tobytes()
    pieces, done = [], 0
    for row in redo.tolist():
        pieces.append(text[done : starts[row]].tobytes())
        pieces.append((",".join(map(repr, values[row].tolist())) + "\n").encode())
        done = starts[row + 1]
    pieces.append(text[done:].tobytes())
    return b"".join(pieces)
