"""Old names that keep working for one release, with a :class:`DeprecationWarning`.

dmpkit renames a public name in two steps: the release that renames it accepts both, and the old
one warns, naming its replacement; the release after removes the old one. The warnings point at
the caller's line (``stacklevel``), so ``python -W error::DeprecationWarning`` finds every use.
"""

from __future__ import annotations

import warnings

REMOVAL = "the next release"
"""When the names deprecated in this release are removed."""


def warn_deprecated(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that ``old`` is deprecated in favour of ``new``.

    Parameters
    ----------
    old, new : str
        The deprecated spelling and the one to use, as a user writes them (e.g.
        ``"RhythmicRunner.baseline = ..."`` and ``"RhythmicRunner.set_baseline(...)"``).
    stacklevel : int
        Frames between the caller's line and this function (3: the user called a function that
        called this one).
    """
    warnings.warn(
        f"{old} is deprecated and will be removed in {REMOVAL}; use {new} instead",
        DeprecationWarning,
        stacklevel=stacklevel,
    )
