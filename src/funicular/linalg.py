"""Sparse symmetric factorisation behind one small interface.

Back ends, best first:

``cholmod``
    SuiteSparse CHOLMOD through scikit-sparse (``pip install funicular[fast]``,
    needs Debian's ``libsuitesparse-dev``): supernodal Cholesky, symbolic
    analysis done once per sparsity pattern.
``superlu``
    SciPy's SuperLU, always available. Run in symmetric mode without off-diagonal
    pivoting (an LDLᵀ in disguise), with the fill-reducing ordering of the first
    factorisation reused for every later one of the same pattern.

Both report whether the matrix is positive definite: that is what the static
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
import warnings
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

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
    return (["cholmod"] if _cholmod is not None else []) + ["superlu"]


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
    backend : {"cholmod", "superlu"}, optional
        Default: the best available.
    """

    def __init__(self, backend: str | None = None) -> None:
        backend = backend or default_backend()
        if backend not in ("cholmod", "superlu"):
            raise SolverError(f"unknown linear solver back end {backend!r}; use cholmod or superlu")
        if backend not in available_backends():
            raise SolverError(
                "the cholmod back end needs scikit-sparse: pip install 'funicular[fast]' "
                "(with Debian's libsuitesparse-dev)"
            )
        self.backend = backend
        self._symbolic: Any = None
        self._mode = "supernodal"
        self._pattern: tuple[np.ndarray, np.ndarray] | None = None
        self.factorizations = 0

    def _same_pattern(self, A: sp.spmatrix) -> bool:
        """True when ``A`` has the sparsity pattern the symbolic analysis was made for."""
        A.sort_indices()
        pattern = self._pattern
        same = (
            pattern is not None
            and pattern[0].shape == A.indptr.shape
            and pattern[1].shape == A.indices.shape
            and np.array_equal(pattern[0], A.indptr)
            and np.array_equal(pattern[1], A.indices)
        )
        if not same:
            self._pattern = (A.indptr.copy(), A.indices.copy())
            self._symbolic = None
            return False
        return self._symbolic is not None

    def factor(self, A: sp.spmatrix) -> Factorization:
        """Factorise the symmetric matrix ``A`` (CSR or CSC, full storage)."""
        self.factorizations += 1
        if A.shape[0] == 0:
            return Factorization(lambda b: np.zeros(0), True)
        A = _as_csc(A)
        if self.backend == "cholmod":
            return self._factor_cholmod(A)
        return self._factor_superlu(A)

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


def _as_csc(A: sp.spmatrix) -> sp.csc_matrix:
    """``A`` in CSC form; a symmetric CSR matrix is its own transpose, so its arrays are reused."""
    if A.format == "csr":
        return sp.csc_matrix((A.data, A.indices, A.indptr), shape=A.shape)
    return sp.csc_matrix(A)


def _analyze(A: sp.csc_matrix, mode: str) -> Any:
    """CHOLMOD's symbolic analysis: nested dissection (METIS) for supernodal factors.

    On the 3·10⁵-unknown stiffness matrix of a 10⁵-particle grid METIS leaves 26·10⁶
    entries in L against AMD's 32·10⁶, for about one more second of analysis per
    topology; with CHOLMOD's BLAS on both cores of a 2-core machine a factorisation took
    1.78 s against AMD's 2.36 s (on one thread both about 2.9 s), in one run of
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
