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

import functools
import os
import threading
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
    be written the kernel is compiled without a disk cache. ``inline=True`` (``@jit(inline=True)``)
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
        return _numba.njit(cache=True, **options)(func)
    finally:
        _numba_config.CACHE_DIR = saved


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


# ---------------------------------------------------------------------- BLAS threads
_blas_lock = threading.Lock()
_blas_depth = 0
_blas_saved: list[tuple[object, int]] = []
_blas_libraries: list | None = None


def _blas_controllers() -> list:
    """Return the thread controls of every BLAS loaded in the process (numpy's, scipy's).

    scipy.linalg is imported first, so its own OpenBLAS (which numba's compiled products call
    too) is loaded when the libraries are listed. Without threadpoolctl: no controls.
    """
    global _blas_libraries
    if _blas_libraries is None:
        import scipy.linalg  # noqa: F401  (loads scipy's BLAS before the libraries are listed)

        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover - threadpoolctl is a dependency
            _blas_libraries = []
        else:
            _blas_libraries = [
                lib for lib in ThreadpoolController().lib_controllers if lib.user_api == "blas"
            ]
    return _blas_libraries


class _SingleThreadBlas:
    """Context manager and decorator: every BLAS of the process on one thread while it is held.

    Nested and concurrent holders share one limit: the first sets it, the last restores the
    thread counts it found.
    """

    def __enter__(self) -> None:
        global _blas_depth
        with _blas_lock:
            if _blas_depth == 0:
                _blas_saved.clear()
                for lib in _blas_controllers():
                    threads = lib.get_num_threads()
                    if threads != 1:
                        _blas_saved.append((lib, threads))
                        lib.set_num_threads(1)
            _blas_depth += 1

    def __exit__(self, *exc) -> None:
        global _blas_depth
        with _blas_lock:
            _blas_depth -= 1
            if _blas_depth == 0:
                for lib, threads in _blas_saved:
                    lib.set_num_threads(threads)
                _blas_saved.clear()

    def __call__(self, func):
        @functools.wraps(func)
        def limited(*args, **kwargs):
            with self:
                return func(*args, **kwargs)

        return limited


single_thread_blas = _SingleThreadBlas()
"""Run the small linear algebra of a fit or solve with every BLAS on one thread.

Use as ``with single_thread_blas:`` or as the decorator ``@single_thread_blas``. numpy and scipy
each bring their own OpenBLAS with its own thread pool; a product in one followed by a solve in
the other makes the two pools spin against each other (a Cholesky solve of 50 kernels and 30 DOF
took 0.034 ms alone and 11-76 ms right after a numpy product on a 2-core machine), and a pool of
several threads waits for any core another process keeps busy. dmpkit's fits are products of a
few thousand rows with tens of columns, where a second thread gains little: on one thread they
never wait. The user's own thread counts are restored on exit.
"""
