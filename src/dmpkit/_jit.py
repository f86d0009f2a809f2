"""Optional compilation of hot numerical kernels with numba.

A kernel is written once, in plain numpy and loops that numba also understands, and decorated with
:func:`jit`. Where numba is installed (the ``fast`` extra) it is compiled on first use and cached
on disk; without numba, with ``DMPKIT_DISABLE_NUMBA=1`` or with numba's own
``NUMBA_DISABLE_JIT=1``, the very same source runs as Python.

The on-disk cache goes to a per-user directory (:func:`cache_directory`), never into the installed
package. Runners compile (or load from that cache) every kernel they step with before their
``start`` returns, by calling :func:`warm` with their own arguments, so no compilation can land in
a control tick.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

try:
    import numba as _numba
    from numba.core import config as _numba_config
except ImportError:  # pragma: no cover - exercised where numba is absent
    _numba = None
    _numba_config = None


def _flag(name: str) -> bool:
    return os.environ.get(name, "") not in ("", "0")


USE_NUMBA = (
    _numba is not None
    and not _flag("DMPKIT_DISABLE_NUMBA")
    and not _numba_config.DISABLE_JIT
)
"""Whether :func:`jit` compiles (numba importable and neither switch set)."""


def cache_directory() -> Path:
    """Where compiled kernels are cached.

    ``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/dmpkit/numba`` (``~/.cache/dmpkit/numba``
    without ``XDG_CACHE_HOME``).
    """
    explicit = os.environ.get("NUMBA_CACHE_DIR", "")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME", "") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "dmpkit" / "numba"


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(directory, os.W_OK)


def jit(func=None, *, inline: bool = False):
    """Compile ``func`` with numba when available, else return it unchanged.

    The compiled kernel is cached in :func:`cache_directory`. Numba's own fallback, the
    ``__pycache__`` folder beside the source, is never used: where the per-user directory cannot
    be written the kernel is compiled without a disk cache, and where writing the cache fails
    (a full disk, a file-size limit) the kernel is compiled without it, with one warning per
    process (:func:`_guard_cache`). ``inline=True`` (``@jit(inline=True)``)
    marks a small kernel that other kernels call once per sample: numba inlines it into its
    callers, which saves the call and the reference counting of its array arguments.
    """
    if func is None:
        return lambda f: jit(f, inline=inline)
    if not USE_NUMBA:
        return func
    options = {"error_model": "numpy", "inline": "always" if inline else "never"}
    directory = cache_directory()
    if not _writable(directory):
        return _numba.njit(cache=False, **options)(func)
    # numba resolves a kernel's cache location when it is decorated, from config.CACHE_DIR.
    saved = _numba_config.CACHE_DIR
    _numba_config.CACHE_DIR = str(directory)
    try:
        return _guard_cache(_numba.njit(cache=True, **options)(func), directory)
    finally:
        _numba_config.CACHE_DIR = saved


_CACHE_WARNED = []
"""Holds ``True`` once a failed cache write has been warned about (one warning per process)."""


def _guard_cache(dispatcher, directory: Path):
    """Make a failed write of ``dispatcher``'s disk cache compile without the cache instead.

    numba's cache writer lets an ``OSError`` (``ENOSPC``, ``EFBIG`` under ``ulimit -f``, ...)
    escape from the first call of the kernel, after the kernel was compiled. The write is wrapped:
    on such an error the cache of that kernel is disabled, the compiled kernel is used, and a
    warning naming the directory is given once.
    """
    cache = getattr(dispatcher, "_cache", None)
    save = getattr(cache, "save_overload", None)
    if save is None:  # pragma: no cover - a numba without the cache interface
        return dispatcher

    def save_overload(sig, data):
        try:
            save(sig, data)
        except OSError as exc:
            cache.disable()
            if not _CACHE_WARNED:
                _CACHE_WARNED.append(True)
                warnings.warn(
                    f"cannot write the compiled-kernel cache in {directory} ({exc.strerror or exc}"
                    "): compiling without it (set NUMBA_CACHE_DIR to a writable directory)",
                    stacklevel=2,
                )

    cache.save_overload = save_overload
    return dispatcher


def warm(kernel, arguments) -> None:
    """Compile ``kernel`` (or load it from the cache) by calling it once on ``arguments()``.

    ``arguments`` is a function returning the argument tuple, called only when the kernel has not
    been compiled in this process yet. Callers build it from the very arrays they will step with,
    so the compiled specialisation (dtype, dimension, memory layout, writability) is the one the
    loop uses. The kernel must not mutate its arguments. Without numba this does nothing.
    """
    if USE_NUMBA and not kernel.signatures:
        kernel(*arguments())


def signatures(kernel) -> int:
    """Return the number of compiled specialisations of ``kernel`` (0 without numba)."""
    return len(kernel.signatures) if USE_NUMBA else 0
