"""Optional compilation of hot numerical kernels with numba.

A kernel is written once, in plain numpy that numba also understands, and decorated with
:func:`jit`. Where numba is installed (the ``fast`` extra) it is compiled on first use and cached
on disk; without numba, or with ``DMPKIT_DISABLE_NUMBA=1``, the very same source runs as Python.
"""

from __future__ import annotations

import os

try:
    from numba import njit as _njit
except ImportError:  # pragma: no cover - exercised where numba is absent
    _njit = None

USE_NUMBA = _njit is not None and os.environ.get("DMPKIT_DISABLE_NUMBA", "") in ("", "0")


def jit(func):
    """Compile ``func`` with numba when available, else return it unchanged."""
    return _njit(cache=True)(func) if USE_NUMBA else func
