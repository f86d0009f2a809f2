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
import importlib.util
import os
import sys
import threading
import warnings
from pathlib import Path


def _flag(name: str) -> bool:
    return os.environ.get(name, "") not in ("", "0")


# numba is imported when the first kernel is compiled, not with dmpkit (it takes longer to import
# than the rest of the package's start together); its own switch is read from the environment.
USE_NUMBA = (
    importlib.util.find_spec("numba") is not None
    and not _flag("DMPKIT_DISABLE_NUMBA")
    and not _flag("NUMBA_DISABLE_JIT")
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

    With numba the result is a :class:`Kernel`: numba is imported, and the kernel handed to it,
    when the kernel is first called or inspected.
    """
    if func is None:
        return lambda f: jit(f, inline=inline)
    if not USE_NUMBA:
        return func
    return Kernel(func, inline)


_announced = False


def _announce(dispatcher) -> None:
    """Say once per process, on standard error, that kernels are being compiled.

    Said when a kernel is about to run with no compiled specialisation and none in the disk
    cache: the first run on a machine (or after an upgrade of numba or dmpkit).
    """
    global _announced
    if _announced or dispatcher.signatures:
        return
    try:
        index = Path(dispatcher._cache._cache_file._index_path)
        if index.exists():
            return
    except AttributeError:  # numba's cache layout changed, or no disk cache: say it anyway
        pass
    _announced = True
    sys.stderr.write(
        f"dmpkit: compiling kernels, once (cached in {cache_directory()})\n"
    )
    sys.stderr.flush()


class Kernel:
    """A function numba compiles when it is first called (see :func:`jit`).

    Calls and attributes (``signatures``, ``py_func``, ...) go to the numba dispatcher, made on
    first use. Before it is made, every kernel the function calls by a global name is made too and
    bound in its module under that name, so numba compiles a caller against its callees'
    dispatchers; once made, every global name of a loaded dmpkit module that held the kernel is
    rebound to its dispatcher, so later calls pay nothing for the indirection.
    """

    def __init__(self, func, inline: bool) -> None:
        self.py_func = func
        self._inline = inline
        self._dispatcher = None
        functools.update_wrapper(self, func)

    def dispatcher(self):
        """Return numba's dispatcher of this kernel, made (not yet compiled) on first use."""
        if self._dispatcher is None:
            with _make_lock:
                if self._dispatcher is None:
                    self._dispatcher = _dispatcher(self.py_func, self._inline)
                    # Later calls by those names go straight to numba's dispatcher.
                    _rebind(self, self._dispatcher)
        return self._dispatcher

    def __call__(self, *args, **kwargs):
        dispatcher = self._dispatcher
        if dispatcher is None:
            dispatcher = self.dispatcher()
            _announce(dispatcher)
        return dispatcher(*args, **kwargs)

    def __getattr__(self, name):
        if name.startswith("__") or name in ("py_func", "_inline", "_dispatcher"):
            raise AttributeError(name)
        return getattr(self.dispatcher(), name)

    def __reduce__(self):
        # Pickled by reference, as a function is: its module's name for it (kernel or dispatcher).
        return _by_name, (self.py_func.__module__, self.py_func.__qualname__)


def _by_name(module: str, qualname: str):
    """Return the object a module holds under a (dotted) qualified name."""
    import importlib

    value = importlib.import_module(module)
    for part in qualname.split("."):
        value = getattr(value, part)
    return value


_make_lock = threading.RLock()


def _global_names(code) -> set[str]:
    names = set(code.co_names)
    for const in code.co_consts:
        if hasattr(const, "co_names"):
            names |= _global_names(const)
    return names


def _dispatcher(func, inline: bool):
    import numba
    from numba.core import config

    namespace = func.__globals__
    for name in _global_names(func.__code__):
        value = namespace.get(name)
        if isinstance(value, Kernel):
            namespace[name] = value.dispatcher()
    options = {"error_model": "numpy", "inline": "always" if inline else "never"}
    directory = cache_directory()
    if not _writable(directory):
        made = numba.njit(cache=False, **options)(func)
    else:
        # numba resolves a kernel's cache location when it is decorated, from config.CACHE_DIR.
        saved = config.CACHE_DIR
        config.CACHE_DIR = str(directory)
        try:
            made = _guard_cache(numba.njit(cache=True, **options)(func), directory)
        finally:
            config.CACHE_DIR = saved
    return made


def _rebind(kernel: Kernel, made) -> None:
    """Bind ``made`` wherever a loaded dmpkit module holds ``kernel`` under a global name."""
    for name, module in list(sys.modules.items()):
        if name == "dmpkit" or name.startswith("dmpkit."):
            namespace = getattr(module, "__dict__", {})
            for key, value in list(namespace.items()):
                if value is kernel:
                    namespace[key] = made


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
        if isinstance(kernel, Kernel):
            _announce(kernel.dispatcher())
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
