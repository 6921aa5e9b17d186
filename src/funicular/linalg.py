"""Sparse symmetric factorisation behind one small interface.

Back ends, best first:

``pardiso``
    Intel MKL's PARDISO through its C interface (the ``mkl`` wheel: ``pip install
    funicular[pardiso]``, part of ``[fast]`` and ``[all]``): parallel supernodal
    Cholesky after a nested-dissection ordering, symbolic analysis once per sparsity
    pattern. On the 3·10⁵-unknown stiffness matrix of a 10⁵-particle grid (2-core Xeon
    with AVX-512) it factorises in 0.27 s and solves in 0.026 s, where CHOLMOD takes
    0.98 s and 0.053 s, both on the two cores (``benchmarks/bench_linalg.py``).
``cholmod``
    SuiteSparse CHOLMOD through scikit-sparse (``pip install funicular[fast]``,
    needs Debian's ``libsuitesparse-dev``): supernodal Cholesky, symbolic
    analysis done once per sparsity pattern.
``superlu``
    SciPy's SuperLU, always available. Run in symmetric mode without off-diagonal
    pivoting (an LDLᵀ in disguise), with the fill-reducing ordering of the first
    factorisation reused for every later one of the same pattern.

All report whether the matrix is positive definite: that is what the static
solver's stability check and its choice of Hessian rest on.

Examples
--------
>>> import numpy as np, scipy.sparse as sp
>>> f = Factorizer("superlu")
>>> A = sp.csr_matrix(np.array([[4.0, 1.0], [1.0, 3.0]]))
>>> fac = f.factor(A)
>>> fac.positive_definite, np.round(fac.solve(np.array([1.0, 2.0])), 6).tolist()
(True, [0.090909, 0.636364])
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os
import site
import sys
import threading
import warnings
import weakref
from ctypes.util import find_library
from typing import Any

import numpy as np
import scipy.sparse as sp

from .errors import SolverError

__all__ = [
    "Factorizer",
    "Factorization",
    "available_backends",
    "blas_limit",
    "default_backend",
]

try:  # pragma: no cover - depends on the machine
    from sksparse import cholmod as _cholmod
except Exception:  # ImportError, or a broken shared library
    _cholmod = None


_SUPERNODAL_FROM = 20000


def _load_pardiso() -> Any:
    """MKL's ``pardiso`` entry point from the ``mkl`` wheel's (or the system's) libmkl_rt."""
    candidates = []
    for base in (sys.prefix, site.USER_BASE):
        candidates += sorted(glob.glob(os.path.join(base, "lib", "libmkl_rt.so*")), key=len)
    found = find_library("mkl_rt")
    if found:
        candidates.append(found)
    for path in candidates:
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
        return function, set_local, get_max
    return None, None, None


try:  # pragma: no cover - depends on the machine
    _pardiso, _mkl_set_local_threads, _mkl_max_threads = _load_pardiso()
except Exception:
    _pardiso = _mkl_set_local_threads = _mkl_max_threads = None


_CONTROLLER: list = []


def blas_limit(threads: int | None, factor_threads: int | None = None):
    """A context limiting the BLAS/OpenMP thread pools (a no-op without threadpoolctl).

    NumPy's and SciPy's bundled OpenBLAS and the system one that CHOLMOD links
    keep a pool each; on a small machine two spinning pools fight over the cores
    and sparse factorisations get several times slower. ``threads`` limits the
    pools of Python wheels (NumPy, SciPy); ``factor_threads`` the system pools the
    sparse back end links (None: as ``threads``). With NumPy held to one thread,
    CHOLMOD's supernodal factorisation runs on every core without a fight.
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


def available_backends() -> list[str]:
    """Names of the back ends that work on this machine, best first."""
    names = ["pardiso"] if _pardiso is not None else []
    return names + (["cholmod"] if _cholmod is not None else []) + ["superlu"]


def default_backend() -> str:
    """The best available back end."""
    return available_backends()[0]


class Factorization:
    """A factorised matrix: ``solve(b)`` and whether the matrix was positive definite.

    ``positive_definite`` is False when the factorisation met a non-positive
    pivot; ``solve`` is then unavailable.
    """

    def __init__(self, solve: Any, positive_definite: bool, negative_pivots: int = 0) -> None:
        self._solve = solve
        self.positive_definite = positive_definite
        self.negative_pivots = negative_pivots

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve A x = b."""
        if self._solve is None:
            raise SolverError("the matrix is not positive definite; it has no factorisation to use")
        return self._solve(b)


class Factorizer:
    """Factorises symmetric matrices of one sparsity pattern again and again.

    Parameters
    ----------
    backend : {"pardiso", "cholmod", "superlu"}, optional
        Default: the best available.
    """

    def __init__(self, backend: str | None = None) -> None:
        backend = backend or default_backend()
        if backend not in BACKENDS:
            raise SolverError(
                f"unknown linear solver back end {backend!r}; use one of {', '.join(BACKENDS)}"
            )
        if backend not in available_backends():
            needs = {
                "pardiso": "the mkl wheel: pip install 'funicular[pardiso]'",
                "cholmod": "scikit-sparse: pip install 'funicular[fast]' "
                "(with Debian's libsuitesparse-dev)",
            }
            raise SolverError(f"the {backend} back end needs {needs[backend]}")
        self.backend = backend
        self._symbolic: Any = None
        self._mode = "supernodal"
        self._pattern: tuple[np.ndarray, np.ndarray] | None = None  # read-only or copies
        self.factorizations = 0

    def _same_pattern(self, A: sp.spmatrix) -> bool:
        """True when ``A`` has the sparsity pattern the symbolic analysis was made for."""
        pattern = self._pattern
        if (
            pattern is not None
            and _same_frozen(A.indptr, pattern[0])
            and _same_frozen(A.indices, pattern[1])
        ):  # the same read-only arrays (a Structure's): the same, sorted pattern
            return self._symbolic is not None
        A.sort_indices()
        same = (
            pattern is not None
            and pattern[0].shape == A.indptr.shape
            and pattern[1].shape == A.indices.shape
            and np.array_equal(pattern[0], A.indptr)
            and np.array_equal(pattern[1], A.indices)
        )
        if not same:
            frozen = not (A.indptr.flags.writeable or A.indices.flags.writeable)
            self._pattern = (A.indptr, A.indices) if frozen else (A.indptr.copy(), A.indices.copy())
            self._symbolic = None
            return False
        return self._symbolic is not None

    def factor(self, A: sp.spmatrix) -> Factorization:
        """Factorise the symmetric matrix ``A`` (CSR or CSC, full storage)."""
        self.factorizations += 1
        if A.shape[0] == 0:
            return Factorization(lambda b: np.zeros(0), True)
        A = _as_csc(A)
        if self.backend == "pardiso":
            return self._factor_pardiso(A)
        if self.backend == "cholmod":
            return self._factor_cholmod(A)
        return self._factor_superlu(A)

    # ------------------------------------------------------------ pardiso
    def _factor_pardiso(self, A: sp.csc_matrix) -> Factorization:
        if not self._same_pattern(A):
            self._symbolic = _PardisoHandle(A)
        handle: _PardisoHandle = self._symbolic
        upper = handle.upper(A.data)
        if not np.all(np.isfinite(upper)):
            return Factorization(None, False)
        generation = handle.factor(upper)
        if generation is None:
            return Factorization(None, False)

        def solve(b: np.ndarray) -> np.ndarray:
            return handle.solve(b, generation, upper)

        return Factorization(solve, True)

    # ------------------------------------------------------------ cholmod
    def _factor_cholmod(self, A: sp.csc_matrix) -> Factorization:
        assert _cholmod is not None
        if not self._same_pattern(A):
            # simplicial LDLᵀ is faster below ~2·10⁴ unknowns, supernodal LLᵀ above
            self._mode = "simplicial" if A.shape[0] < _SUPERNODAL_FROM else "supernodal"
            self._symbolic = _analyze(A, self._mode)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                factor = self._symbolic.cholesky(A)
        except _cholmod.CholmodNotPositiveDefiniteError:
            return Factorization(None, False)
        if self._mode == "simplicial":
            # LDLᵀ without pivoting: the signs of D are the inertia (Sylvester)
            pivots = factor.D()
            negative = int(np.sum(~(pivots > 0)))
            if negative:
                return Factorization(None, False, negative)
        return Factorization(factor.solve_A, True)

    # ------------------------------------------------------------ superlu
    def _factor_superlu(self, A: sp.csc_matrix) -> Factorization:
        if not self._same_pattern(A):
            lu = _superlu(A, "MMD_AT_PLUS_A")
            if lu is not None:
                # SuperLU's perm_c is such that A[order][:, order] is the matrix it factorised
                self._symbolic = np.argsort(lu.perm_c)
            return _superlu_result(lu, None)
        perm = self._symbolic
        Ap = A[perm][:, perm]
        lu = _superlu(sp.csc_matrix(Ap), "NATURAL")
        return _superlu_result(lu, perm)


BACKENDS = ("pardiso", "cholmod", "superlu")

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

    def __init__(self, A: sp.csc_matrix) -> None:
        self._lock = threading.Lock()  # one call into the instance at a time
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
        iparm[34] = 1  # zero-based indices
        self.generation = 0
        self.current = 0  # generation of the factorisation held now (0: none)
        self.threads = max(1, int(_mkl_max_threads()))  # as MKL's pool is limited now
        self._call(11, np.ones(len(self.ja)))
        weakref.finalize(self, _pardiso_release, self.pt, self.iparm, self.n, self.threads)

    def upper(self, data: np.ndarray) -> np.ndarray:
        if self.pad:
            data = np.append(data, 0.0)
        return np.ascontiguousarray(data[self.source], dtype=float)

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
        rhs = np.asfortranarray(b.reshape(self.n, -1))
        x = np.zeros_like(rhs, order="F")
        with self._lock:
            if self.current != generation:  # an older factorisation: make it again
                self.current = 0
                if self._call(22, upper) == -4:
                    raise SolverError("the matrix is not positive definite")
                self.current = generation
            self._call(33, upper, rhs, x, rhs.shape[1])
        return x.reshape(b.shape)


def _pardiso_phase(pt, iparm, n, threads, phase, values, ia, ja, b=None, x=None, nrhs=1) -> int:
    """One call of ``pardiso`` (real SPD matrix) on MKL's ``threads``; its error code."""
    error = ctypes.c_int32(0)
    one = ctypes.c_int32(1)
    previous = _mkl_set_local_threads(threads)
    try:
        _pardiso(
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
        _mkl_set_local_threads(previous)
    return error.value


def _pardiso_release(pt: np.ndarray, iparm: np.ndarray, n: int, threads: int) -> None:
    """Free a PARDISO instance's memory (phase -1)."""
    if _pardiso is None or not pt.any():
        return
    index = np.zeros(1, np.int32)
    _pardiso_phase(pt, iparm, n, threads, -1, np.zeros(1), index, index)


def _same_frozen(a: np.ndarray, kept: np.ndarray) -> bool:
    """True when ``a`` is (a view of) the read-only array ``kept``: same memory, same contents.

    ``kept`` is held by the factoriser, so its memory cannot be reused by another array.
    """
    return (
        not kept.flags.writeable
        and not a.flags.writeable
        and a.ctypes.data == kept.ctypes.data
        and a.shape == kept.shape
        and a.dtype == kept.dtype
        and a.strides == kept.strides
    )


def _as_csc(A: sp.spmatrix) -> sp.csc_matrix:
    """``A`` in CSC form; a symmetric CSR matrix is its own transpose, so its arrays are reused."""
    if A.format == "csr":
        return sp.csc_matrix((A.data, A.indices, A.indptr), shape=A.shape)
    return sp.csc_matrix(A)


def _analyze(A: sp.csc_matrix, mode: str) -> Any:
    """CHOLMOD's symbolic analysis: nested dissection (METIS) for supernodal factors.

    On the 3·10⁵-unknown stiffness matrix of a 10⁵-particle grid METIS leaves 26·10⁶
    entries in L against AMD's 32·10⁶, for about one more second of analysis per
    topology; a factorisation took 1.62 s against AMD's 1.95 s on one thread, and 0.98 s
    against 1.04 s with CHOLMOD's BLAS on both cores of a 2-core machine, in one run of
    ``benchmarks/bench_linalg.py``. CHOLMOD built without METIS falls back to its default
    ordering.
    """
    assert _cholmod is not None
    if mode == "supernodal":
        try:
            return _cholmod.analyze(A, mode=mode, ordering_method="metis")
        except _cholmod.CholmodError:
            pass
    return _cholmod.analyze(A, mode=mode)


def _superlu(A: sp.csc_matrix, permc: str) -> Any:
    import scipy.sparse.linalg as spla  # here, not at import: only SuperLU needs it

    try:
        return spla.splu(
            A,
            permc_spec=permc,
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
    except RuntimeError:  # exactly singular
        return None


def _superlu_result(lu: Any, perm: np.ndarray | None) -> Factorization:
    if lu is None:
        return Factorization(None, False)
    if not np.array_equal(lu.perm_r, lu.perm_c):
        # off-diagonal pivoting happened: inertia unknown, treat as not definite
        return Factorization(None, False)
    pivots = lu.U.diagonal()
    negative = int(np.sum(pivots <= 0))
    if negative or not np.all(np.isfinite(pivots)):
        return Factorization(None, False, negative)
    if perm is None:
        return Factorization(lu.solve, True)

    def solve(b: np.ndarray) -> np.ndarray:
        x = np.empty_like(b)
        x[perm] = lu.solve(b[perm])
        return x

    return Factorization(solve, True)
