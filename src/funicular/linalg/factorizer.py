"""One interface over the sparse back ends: factorise matrices of one pattern again and again."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from . import cholmod, pardiso, superlu
from .factorization import Factorization

__all__ = [
    "BACKENDS",
    "Factorizer",
    "available_backends",
    "check_backend",
    "default_backend",
    "fixed_pattern_factorizer",
]

BACKENDS = ("pardiso", "cholmod", "superlu")
"""Every back end's name, best first."""

_MODULES = {"pardiso": pardiso, "cholmod": cholmod, "superlu": superlu}
_NEEDS = {
    "pardiso": "the mkl wheel: pip install 'funicular[pardiso]'",
    "cholmod": "scikit-sparse: pip install 'funicular[fast]' (with Debian's libsuitesparse-dev)",
}


def available_backends() -> list[str]:
    """Names of the back ends that work on this machine, best first.

    Each back end's library is looked for (and loaded) the first time it is asked
    about, here or by :func:`default_backend`.
    """
    return [name for name in BACKENDS if _MODULES[name].available()]


def default_backend() -> str:
    """The best available back end.

    The back ends are asked best first, and those after the first that works are
    not: a process that uses PARDISO never loads CHOLMOD's library.
    """
    return next(name for name in BACKENDS if _MODULES[name].available())


def check_backend(backend: str | None) -> str:
    """The back end called ``backend`` (None: the best available) if it works here.

    Raises
    ------
    SolverError
        ``backend`` is unknown, or its library is not installed (the message says how).
    """
    backend = backend or default_backend()
    if backend not in BACKENDS:
        raise SolverError(
            f"unknown linear solver back end {backend!r}; use one of {', '.join(BACKENDS)}"
        )
    if not _MODULES[backend].available():
        raise SolverError(f"the {backend} back end needs {_NEEDS[backend]}")
    return backend


def fixed_pattern_factorizer(backend: str | None = None) -> Factorizer | cholmod.Simplicial:
    """A factoriser for the small matrices of one fixed pattern, refactorised again and again.

    CHOLMOD's simplicial LDLᵀ called directly (:class:`.cholmod.Simplicial`) where CHOLMOD
    is asked for, or by default wherever it is present (even where PARDISO is the best
    back end); else a :class:`Factorizer` of ``backend``. Either names its ``backend``,
    counts its ``factorizations`` and returns a :class:`Factorization` from ``factor(A)``.

    Raises
    ------
    SolverError
        As :func:`check_backend`.
    """
    if backend == "cholmod" or (backend is None and cholmod.available()):
        check_backend("cholmod")
        return cholmod.Simplicial()
    return Factorizer(backend)


class Factorizer:
    """Factorises symmetric matrices of one sparsity pattern again and again.

    The symbolic analysis (ordering, elimination tree) is kept while the pattern stays
    the same and redone when it changes, because the solvers refactorise the same
    structure's matrix with new values many times.

    Parameters
    ----------
    backend : {"pardiso", "cholmod", "superlu"}, optional
        Default: the best available.
    single : bool
        Factorise in single precision where the back end can (PARDISO; the others always
        factorise in double): for a factorisation used as a preconditioner, or for the
        steps of an iteration still far from its answer, whose solves need not be exact
        (their residual is single precision's 1e-7 times the matrix's conditioning,
        1e-6 to 1e-5 on stiffness matrices), never for an answer. Default
        False; :meth:`factor` may ask for either precision each time.
    """

    def __init__(self, backend: str | None = None, single: bool = False) -> None:
        self.backend = check_backend(backend)
        self.single = bool(single) and self.backend == "pardiso"
        self._module = _MODULES[self.backend]
        self._symbolic: Any = None
        self._symbolic_single: Any = None  # PARDISO's single-precision analysis, when used
        self._pattern: tuple[np.ndarray, np.ndarray] | None = None  # read-only or copies
        self.factorizations = 0

    def _same_pattern(self, A: sp.spmatrix) -> bool:
        """True when ``A`` has the sparsity pattern the kept symbolic analyses were made for
        (a new pattern drops them)."""
        pattern = self._pattern
        if (
            pattern is not None
            and _same_frozen(A.indptr, pattern[0])
            and _same_frozen(A.indices, pattern[1])
        ):  # the same read-only arrays (a Structure's): the same, sorted pattern
            return True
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
            self._symbolic = self._symbolic_single = None
            return False
        return True

    def factor(self, A: sp.spmatrix, single: bool | None = None) -> Factorization:
        """Factorise the symmetric matrix ``A`` (CSR or CSC, full storage).

        ``single``: this factorisation in single precision where the back end can (None:
        the factoriser's own choice); each precision keeps its own symbolic analysis.
        """
        self.factorizations += 1
        if A.shape[0] == 0:
            return Factorization(lambda b: np.zeros(0), True)
        A = _as_csc(A)
        same = self._same_pattern(A)
        wanted = self.single if single is None else bool(single)
        if wanted and self.backend == "pardiso":
            symbolic = self._symbolic_single if same else None
            self._symbolic_single, result = self._module.factor(symbolic, A, single=True)
        else:
            symbolic = self._symbolic if same else None
            self._symbolic, result = self._module.factor(symbolic, A)
        return result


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
