"""Intel MKL's PARDISO through its C interface (``pip install funicular[pardiso]``).

The ``mkl`` wheel (x86-64) or a system libmkl_rt provides it: a parallel supernodal
Cholesky after a nested-dissection ordering (METIS), with the symbolic analysis once per
sparsity pattern. Each instance pins MKL's thread count for all its phases. A
single-precision instance (``iparm[27]``) factorises and solves in float32, for a
factorisation used as a preconditioner: its solves leave a residual of 1e-6 to 1e-5 on
stiffness matrices, not 1e-15.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import os
import site
import sys
import threading
import weakref
from collections.abc import Iterator
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from .factorization import Factorization
from .threads import library_loaded

__all__ = ["available", "factor"]


def _candidates() -> Iterator[str]:
    """Paths of libmkl_rt to try, the ``mkl`` wheel's first, then the system's.

    The system search (``ctypes.util.find_library``, which runs ``ldconfig``) is made
    only when no wheel's library works.
    """
    for base in (sys.prefix, site.USER_BASE):
        if base is None:  # no user base (Python started with -S)
            continue
        folder = os.path.join(base, "lib")
        try:
            names = [name for name in os.listdir(folder) if name.startswith("libmkl_rt.so")]
        except OSError:  # no such folder
            continue
        yield from sorted((os.path.join(folder, name) for name in names), key=len)
    from ctypes.util import find_library

    found = find_library("mkl_rt")
    if found:
        yield found


def _load_pardiso() -> Any:
    """MKL's ``pardiso`` entry point from the ``mkl`` wheel's (or the system's) libmkl_rt."""
    for path in _candidates():
        try:
            library = ctypes.CDLL(path)
            function = library.pardiso
            set_local = library.MKL_Set_Num_Threads_Local
            get_max = library.MKL_Get_Max_Threads
        except (OSError, AttributeError):
            continue
        # pardiso(pt, maxfct, mnum, mtype, phase, n, a, ia, ja, perm, nrhs, iparm, msglvl,
        # b, x, error): the 32-bit integer interface
        pointer, int32 = ctypes.c_void_p, ctypes.POINTER(ctypes.c_int32)
        function.argtypes = (
            [pointer]
            + [int32] * 5
            + [pointer] * 4
            + [int32, pointer, int32, pointer, pointer, int32]
        )
        function.restype = None
        # PARDISO crashes when MKL's thread count changes between the phases of one
        # instance (a thread pool limit around the solves but not the factorisation):
        # each instance pins its count with MKL's thread-local setting
        set_local.argtypes, set_local.restype = [ctypes.c_int], ctypes.c_int
        get_max.argtypes, get_max.restype = [], ctypes.c_int
        _choose_threading_layer(library)
        return function, set_local, get_max
    return None, None, None


_MKL_THREADING_GNU = 3  # MKL's code for the GNU OpenMP threading layer (mkl_service.h)


def _choose_threading_layer(library: ctypes.CDLL) -> None:
    """Run MKL on GNU's OpenMP runtime where CHOLMOD may share the process.

    Called before MKL's first call, which fixes its threading layer. CHOLMOD's system
    OpenBLAS brings GNU's OpenMP runtime (libgomp); MKL joins it rather than loading
    Intel's as a second runtime in the same process, whichever back end loads first,
    so PARDISO's threads (and its rounding) do not depend on the order the back ends
    were first used in. Without scikit-sparse installed MKL keeps its default; the
    user's ``MKL_THREADING_LAYER`` always wins.
    """
    if os.environ.get("MKL_THREADING_LAYER") or importlib.util.find_spec("sksparse") is None:
        return
    try:
        choose = library.MKL_Set_Threading_Layer
    except AttributeError:  # an MKL without the run-time choice
        return
    choose.argtypes, choose.restype = [ctypes.c_int], ctypes.c_int
    choose(_MKL_THREADING_GNU)


@functools.cache
def _library() -> tuple[Any, Any, Any]:
    """MKL's entry points (pardiso, set local threads, max threads), looked up on the first
    call (``None`` each when MKL is missing).

    Looked up when first needed, not at import: a process that never asks for this
    back end never searches for or loads MKL.
    """
    try:  # pragma: no cover - depends on the machine
        entry_points = _load_pardiso()
    except Exception:
        return None, None, None
    if entry_points[0] is not None:
        library_loaded()  # a thread limit in force now holds for MKL's pool too
    return entry_points


def available() -> bool:
    """True when MKL's PARDISO can be loaded here (found and loaded on the first call)."""
    return _library()[0] is not None


def __getattr__(name: str) -> Any:
    if name == "AVAILABLE":  # the old module constant, now probed when first read
        return available()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# PARDISO's error codes (MKL reference, "pardiso"), for messages
_PARDISO_ERRORS = {
    -1: "input inconsistent",
    -2: "not enough memory",
    -3: "reordering problem",
    -5: "unclassified internal error",
    -6: "reordering failed",
    -7: "diagonal matrix is singular",
    -8: "32-bit integer overflow",
    -9: "not enough memory for out-of-core",
    -10: "error opening out-of-core files",
    -11: "read/write error with out-of-core files",
    -12: "wrong pardiso_64 call",
    -13: "interrupted by the mkl_progress function",
    -15: "internal error in the iterative refinement with the Schur complement",
}


class _PardisoHandle:
    """One PARDISO instance for one sparsity pattern: analysis once, then factor and solve.

    PARDISO works on the upper triangle in CSR form with every diagonal entry stored;
    a symmetric matrix's CSC arrays read as CSR describe the same matrix, so the upper
    triangle is a fixed gather from ``A.data`` (a missing diagonal entry gathers a zero).
    The instance holds one numerical factorisation at a time. A :class:`Factorization`
    remembers which one it is; solving with an older one factorises its matrix again
    first (correct, and never needed by the solvers, which solve with the latest).
    """

    def __init__(self, A: sp.csc_matrix, single: bool = False) -> None:
        self._lock = threading.Lock()  # one call into the instance at a time
        self.single = bool(single)
        self.dtype = np.float32 if self.single else np.float64
        n = A.shape[0]
        indptr, indices = A.indptr, A.indices
        rows = np.repeat(np.arange(n), np.diff(indptr))
        keep = indices >= rows
        source = np.flatnonzero(keep)
        r, c = rows[keep], indices[keep]
        has_diagonal = np.zeros(n, bool)
        has_diagonal[r[r == c]] = True
        missing = np.flatnonzero(~has_diagonal)
        if missing.size:  # a structural zero on the diagonal: gathered from a zero
            r = np.concatenate([r, missing])
            c = np.concatenate([c, missing])
            source = np.concatenate([source, np.full(missing.size, len(A.data))])
        order = np.lexsort((c, r))
        self.n = n
        self.source = source[order]
        self.pad = bool(missing.size)
        self.ia = np.zeros(n + 1, np.int32)
        self.ia[1:] = np.cumsum(np.bincount(r, minlength=n))
        self.ja = np.ascontiguousarray(c[order], dtype=np.int32)
        self.pt = np.zeros(64, np.int64)  # PARDISO's internal memory pointers
        self.iparm = np.zeros(64, np.int32)
        iparm = self.iparm  # 1-based numbers in MKL's documentation, 0-based here
        iparm[0] = 1  # use the values below, not the defaults
        iparm[1] = 2  # nested-dissection ordering (METIS)
        iparm[7] = 0  # iterative refinement only after perturbed pivots (none for SPD)
        iparm[9] = 8  # pivot perturbation 1e-8 (unused by the SPD Cholesky)
        iparm[27] = 1 if self.single else 0  # single precision: values, b and x in float32
        iparm[34] = 1  # zero-based indices
        self.generation = 0
        self.current = 0  # generation of the factorisation held now (0: none)
        self.threads = max(1, int(_library()[2]()))  # as MKL's pool is limited now
        self._call(11, np.ones(len(self.ja), self.dtype))
        weakref.finalize(
            self, _pardiso_release, self.pt, self.iparm, self.n, self.threads, self.dtype
        )

    def upper(self, data: np.ndarray) -> np.ndarray:
        if self.pad:
            data = np.append(data, 0.0)
        return np.ascontiguousarray(data[self.source], dtype=self.dtype)

    def _call(self, phase: int, values: np.ndarray, b=None, x=None, nrhs: int = 1) -> int:
        error = _pardiso_phase(
            self.pt, self.iparm, self.n, self.threads, phase, values, self.ia, self.ja, b, x, nrhs
        )
        if error not in (0, -4):
            words = _PARDISO_ERRORS.get(error, "unknown error")
            raise SolverError(f"PARDISO phase {phase} failed: error {error} ({words})")
        return error

    def factor(self, upper: np.ndarray) -> int | None:
        """Numerical factorisation; its generation, or None when not positive definite."""
        with self._lock:
            self.generation += 1
            self.current = 0
            if self._call(22, upper) == -4:  # a zero or negative pivot
                return None
            self.current = self.generation
            return self.generation

    def solve(self, b: np.ndarray, generation: int, upper: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        rhs = np.asfortranarray(b.reshape(self.n, -1), dtype=self.dtype)
        x = np.zeros_like(rhs, order="F")
        with self._lock:
            if self.current != generation:  # an older factorisation: make it again
                self.current = 0
                if self._call(22, upper) == -4:
                    raise SolverError("the matrix is not positive definite")
                self.current = generation
            self._call(33, upper, rhs, x, rhs.shape[1])
        return x.reshape(b.shape).astype(float, copy=False)


def _pardiso_phase(pt, iparm, n, threads, phase, values, ia, ja, b=None, x=None, nrhs=1) -> int:
    """One call of ``pardiso`` (real SPD matrix) on MKL's ``threads``; its error code."""
    pardiso, set_local_threads, _ = _library()
    error = ctypes.c_int32(0)
    one = ctypes.c_int32(1)
    previous = set_local_threads(threads)
    try:
        pardiso(
            pt.ctypes.data,
            ctypes.byref(one),
            ctypes.byref(one),
            ctypes.byref(ctypes.c_int32(2)),  # real symmetric positive definite
            ctypes.byref(ctypes.c_int32(phase)),
            ctypes.byref(ctypes.c_int32(n)),
            values.ctypes.data,
            ia.ctypes.data,
            ja.ctypes.data,
            None,
            ctypes.byref(ctypes.c_int32(nrhs)),
            iparm.ctypes.data,
            ctypes.byref(ctypes.c_int32(0)),
            None if b is None else b.ctypes.data,
            None if x is None else x.ctypes.data,
            ctypes.byref(error),
        )
    finally:
        set_local_threads(previous)
    return error.value


def _pardiso_release(
    pt: np.ndarray, iparm: np.ndarray, n: int, threads: int, dtype: Any = np.float64
) -> None:
    """Free a PARDISO instance's memory (phase -1)."""
    if _library()[0] is None or not pt.any():
        return
    index = np.zeros(1, np.int32)
    _pardiso_phase(pt, iparm, n, threads, -1, np.zeros(1, dtype), index, index)


def factor(
    symbolic: _PardisoHandle | None, A: sp.csc_matrix, single: bool = False
) -> tuple[Any, Factorization]:
    """Factorise ``A``; ``symbolic`` is this pattern's PARDISO instance (None: make one).

    ``single`` makes a new instance factorise in single precision (see the module).
    """
    handle = _PardisoHandle(A, single) if symbolic is None else symbolic
    upper = handle.upper(A.data)
    if not np.all(np.isfinite(upper)):
        return handle, Factorization(None, False)
    generation = handle.factor(upper)
    if generation is None:
        return handle, Factorization(None, False)

    def solve(b: np.ndarray) -> np.ndarray:
        return handle.solve(b, generation, upper)

    return handle, Factorization(solve, True)
