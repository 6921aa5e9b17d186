"""Thread-pool limits around dense work: NumPy's BLAS against the sparse back end's."""

from __future__ import annotations

import contextlib

__all__ = ["blas_limit"]

_CONTROLLER: list = []


def blas_limit(threads: int | None, factor_threads: int | None = None):
    """A context limiting the BLAS/OpenMP thread pools (a no-op without threadpoolctl).

    NumPy's and SciPy's bundled OpenBLAS and the system one that CHOLMOD links
    keep a pool each; on a small machine two spinning pools fight over the cores.
    ``threads`` limits the pools of Python wheels (NumPy, SciPy); ``factor_threads``
    the system pools the sparse back end links (None: as ``threads``). With NumPy
    held to one thread, a supernodal factorisation runs on every core without a
    fight. ``threads=None`` leaves every pool as it is.
    """
    if threads is None:
        return contextlib.nullcontext()
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController

            _CONTROLLER.append(ThreadpoolController())
        except Exception:  # not installed, or it cannot inspect this process
            _CONTROLLER.append(None)
    controller = _CONTROLLER[0]
    if controller is None:
        return contextlib.nullcontext()
    factor_threads = threads if factor_threads is None else factor_threads
    if factor_threads == threads:
        return controller.limit(limits=threads)
    wheels, system = [], []
    for pool in controller.lib_controllers:
        path = str(pool.filepath)
        (wheels if "site-packages" in path or "dist-packages" in path else system).append(path)
    stack = contextlib.ExitStack()
    for paths, limit in ((wheels, threads), (system, factor_threads)):
        if paths:
            stack.enter_context(controller.select(filepath=paths).limit(limits=limit))
    return stack
