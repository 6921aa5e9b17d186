"""Thread-pool limits around dense work: NumPy's BLAS against the sparse back end's."""

from __future__ import annotations

import contextlib
import sys
import threading
from typing import Any

__all__ = ["blas_limit", "library_loaded", "look_at_pools"]

_LOCK = threading.RLock()
_CONTROLLER: list = []  # threadpoolctl's view of the loaded pools (None: not usable), once
_STALE = [False]  # a back end loaded its library after the controller looked
#: Modules whose import loads a BLAS of its own after NumPy's: SciPy's OpenBLAS comes with
#: scipy.linalg (imported late, by scipy.sparse.linalg's eigen-solvers, say).
_LATE_BLAS = ("scipy.linalg._fblas",)
_SEEN: list[tuple[bool, ...]] = []  # which of them were imported when the controller looked


def _late_blas() -> tuple[bool, ...]:
    return tuple(name in sys.modules for name in _LATE_BLAS)


_OPEN: list[_Limit] = []  # the limits in force now, outermost first


def _controller() -> Any:
    """threadpoolctl's controller over the pools loaded now (None without threadpoolctl).

    Made once and made again after a back end has loaded its library, or a module that
    brings its own BLAS has been imported, so that the pools of a library loaded late
    are seen too.
    """
    late = _late_blas()
    if _CONTROLLER and _CONTROLLER[0] is not None and (_STALE[0] or _SEEN != [late]):
        _CONTROLLER.clear()
    if not _CONTROLLER:
        _SEEN[:] = [late]
        try:
            from threadpoolctl import ThreadpoolController

            _CONTROLLER.append(ThreadpoolController())
        except Exception:  # not installed, or it cannot inspect this process
            _CONTROLLER.append(None)
        _STALE[0] = False
    return _CONTROLLER[0]


class _Limit:
    """One ``blas_limit`` block: the pools it limited and how to give them back."""

    def __init__(self, threads: int, factor_threads: int) -> None:
        self.threads = threads
        self.factor_threads = factor_threads
        self.stack = contextlib.ExitStack()
        self.limited: set[str] = set()  # the pools' library paths

    def take_in(self, controller: Any) -> None:
        """Limit the pools of ``controller`` this block has not limited yet."""
        wheels, system = [], []
        for pool in controller.lib_controllers:
            path = str(pool.filepath)
            if path in self.limited:
                continue
            self.limited.add(path)
            wheel = "site-packages" in path or "dist-packages" in path
            (wheels if wheel else system).append(path)
        for paths, limit in ((wheels, self.threads), (system, self.factor_threads)):
            if paths:
                self.stack.enter_context(controller.select(filepath=paths).limit(limits=limit))

    def __enter__(self) -> _Limit:
        with _LOCK:
            controller = _controller()
            if controller is not None:
                self.take_in(controller)
            _OPEN.append(self)
        return self

    def __exit__(self, *exc: object) -> None:
        with _LOCK:
            _OPEN.remove(self)
            self.stack.close()


def library_loaded() -> None:
    """A back end has just loaded its library: the limits in force take in its pools.

    The back ends load their libraries when first used, often inside a
    :func:`blas_limit` block (a solve's); its limits then hold for the new pools as for
    those loaded before it began.
    """
    with _LOCK:
        _STALE[0] = True
        if not _OPEN:
            return
        controller = _controller()
        if controller is not None:
            for limit in _OPEN:  # outermost first: the innermost limit holds
                limit.take_in(controller)


def look_at_pools() -> None:
    """Find the thread pools loaded now, here, so that a limit in another thread need not.

    threadpoolctl's search walks every loaded library with a system call or more each;
    a thread that starts it while other threads keep the interpreter busy waits for the
    interpreter at every call, for seconds. A thread about to start work that others
    will crowd (a session's background thread under editing threads) has its starter
    call this first.
    """
    with _LOCK:
        _controller()


def blas_limit(threads: int | None, factor_threads: int | None = None):
    """A context limiting the BLAS/OpenMP thread pools (a no-op without threadpoolctl).

    NumPy's and SciPy's bundled OpenBLAS and the system one that CHOLMOD links
    keep a pool each; on a small machine two spinning pools fight over the cores.
    ``threads`` limits the pools of Python wheels (NumPy, SciPy); ``factor_threads``
    the system pools the sparse back end links (None: as ``threads``), including
    those of a back end whose library is loaded inside the block. With NumPy
    held to one thread, a supernodal factorisation runs on every core without a
    fight. ``threads=None`` leaves every pool as it is.
    """
    if threads is None:
        return contextlib.nullcontext()
    return _Limit(threads, threads if factor_threads is None else factor_threads)
