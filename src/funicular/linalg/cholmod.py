"""SuiteSparse CHOLMOD through scikit-sparse (``pip install funicular[fast]``).

Needs Debian's ``libsuitesparse-dev``. Supernodal Cholesky after a nested-dissection
ordering for large matrices, simplicial LDLᵀ (whose pivots give the inertia) for small
ones; the symbolic analysis is done once per sparsity pattern.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

from .factorization import Factorization
from .threads import library_loaded

__all__ = ["SUPERNODAL_FROM", "Simplicial", "available", "factor"]


@functools.cache
def _cholmod() -> Any:
    """scikit-sparse's ``cholmod`` module, imported on the first call (None when unusable).

    Imported when first needed, not at import: a process that never asks for this
    back end never loads SuiteSparse.
    """
    try:  # pragma: no cover - depends on the machine
        from sksparse import cholmod
    except Exception:  # ImportError, or a broken shared library
        return None
    library_loaded()  # a thread limit in force now holds for the BLAS CHOLMOD links too
    return cholmod


def available() -> bool:
    """True when scikit-sparse's CHOLMOD imports here (imported on the first call)."""
    return _cholmod() is not None


def __getattr__(name: str) -> Any:
    if name == "AVAILABLE":  # the old module constant, now probed when first read
        return available()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


SUPERNODAL_FROM = 20000
"""Unknowns from which the supernodal factorisation is used (simplicial below)."""


class _Symbolic(NamedTuple):
    analysis: Any
    mode: str


def factor(symbolic: _Symbolic | None, A: sp.csc_matrix) -> tuple[_Symbolic, Factorization]:
    """Factorise ``A``; ``symbolic`` is this pattern's analysis (None: analyse it first)."""
    cholmod = _cholmod()
    assert cholmod is not None
    if symbolic is None:
        mode = "simplicial" if A.shape[0] < SUPERNODAL_FROM else "supernodal"
        symbolic = _Symbolic(_analyze(A, mode), mode)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = symbolic.analysis.cholesky(A)
    except cholmod.CholmodNotPositiveDefiniteError:
        return symbolic, Factorization(None, False)
    if symbolic.mode == "simplicial":
        # LDLᵀ without pivoting: the signs of D are the inertia (Sylvester)
        pivots = result.D()
        negative = int(np.sum(~(pivots > 0)))
        if negative:
            return symbolic, Factorization(None, False, negative)
    return symbolic, Factorization(result.solve_A, True)


def _analyze(A: sp.csc_matrix, mode: str) -> Any:
    """CHOLMOD's symbolic analysis: nested dissection (METIS) for supernodal factors.

    METIS leaves less fill than CHOLMOD's default (AMD) on the nets' grid-like
    patterns, for a longer analysis done once per topology (``benchmarks/bench_linalg.py``
    compares the two); CHOLMOD built without METIS falls back to its default ordering.
    """
    cholmod = _cholmod()
    assert cholmod is not None
    if mode == "supernodal":
        try:
            return cholmod.analyze(A, mode=mode, ordering_method="metis")
        except cholmod.CholmodError:
            pass
    return cholmod.analyze(A, mode=mode)


class Simplicial:
    """CHOLMOD's simplicial LDLᵀ of matrices of one fixed pattern, called directly.

    For the small matrices an optimiser factorises thousands of times (the force-density
    Laplacians): the symbolic analysis is made by the first :meth:`factor`, and each call
    after it only refactorises numerically, in place. :class:`~funicular.linalg.Factorizer`
    converts and checks its input each time, which at that size costs several times the
    factorisation itself. The caller keeps the pattern (one CSC matrix whose values it
    overwrites); each factorisation replaces the last, so a ``solve`` kept from an earlier
    one solves with the newest matrix.

    Attributes
    ----------
    backend : str
        ``"cholmod"``.
    factorizations : int
        Factorisations made so far.
    """

    backend = "cholmod"

    def __init__(self) -> None:
        self._symbolic: Any = None
        self.factorizations = 0

    def factor(self, A: sp.csc_matrix) -> Factorization:
        """Factorise ``A`` (CSC, full storage, always the same pattern)."""
        cholmod = _cholmod()
        assert cholmod is not None
        self.factorizations += 1
        if self._symbolic is None:
            self._symbolic = cholmod.analyze(A, mode="simplicial")
        try:
            self._symbolic.cholesky_inplace(A)
        except cholmod.CholmodNotPositiveDefiniteError:
            return Factorization(None, False)
        pivots = self._symbolic.D()  # LDLᵀ without pivoting: the signs of D are the inertia
        if not np.all(pivots > 0):
            return Factorization(None, False, int(np.sum(~(pivots > 0))))
        return Factorization(self._symbolic.solve_A, True)
