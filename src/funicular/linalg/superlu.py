"""SciPy's SuperLU as a symmetric factorisation: always available.

Run in symmetric mode without off-diagonal pivoting (an LDLᵀ in disguise), so that its
pivots are the inertia; the fill-reducing ordering of the first factorisation of a
pattern is reused for every later one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp

from .factorization import Factorization

__all__ = ["AVAILABLE", "available", "factor", "pivoting_lu"]

AVAILABLE = True


def available() -> bool:
    """Always True: SciPy is a dependency."""
    return True


def factor(symbolic: Any, A: sp.csc_matrix) -> tuple[Any, Factorization]:
    """Factorise ``A``; ``symbolic`` is the ordering of this pattern (None: find one).

    Returns the ordering to keep for the pattern (None when none was found) and the
    factorisation.
    """
    if symbolic is None:
        lu = _superlu(A, "MMD_AT_PLUS_A")
        # SuperLU's perm_c is such that A[order][:, order] is the matrix it factorised
        order = None if lu is None else np.argsort(lu.perm_c)
        return order, _result(lu, None)
    Ap = A[symbolic][:, symbolic]
    lu = _superlu(sp.csc_matrix(Ap), "NATURAL")
    return symbolic, _result(lu, symbolic)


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


def _result(lu: Any, perm: np.ndarray | None) -> Factorization:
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


def pivoting_lu(A: sp.csc_matrix, pivot_floor: float) -> Callable[[np.ndarray], np.ndarray] | None:
    """The solve of a square matrix ``A`` that may be indefinite, by an LU with pivoting.

    SuperLU with SciPy's default ordering and partial pivoting, for a matrix where neither
    Cholesky nor the symmetric mode of :func:`factor` applies: a symmetric one definite
    with neither sign (an unstable equilibrium's Hessian, a saddle-point KKT system) or
    one that is not symmetric (a Newton Jacobian); no inertia is known. None when ``A`` is
    singular: exactly, or with a pivot of magnitude at most ``pivot_floor``.
    """
    import scipy.sparse.linalg as spla  # here, not at import: only SuperLU needs it

    try:
        lu = spla.splu(A)
    except RuntimeError:  # exactly singular
        return None
    if not np.all(np.abs(lu.U.diagonal()) > pivot_floor):
        return None
    return lu.solve
