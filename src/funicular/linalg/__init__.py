"""Sparse symmetric factorisation behind one small interface.

Back ends, best first (one module each):

``pardiso`` (:mod:`.pardiso`)
    Intel MKL's PARDISO through its C interface (the ``mkl`` wheel: ``pip install
    funicular[pardiso]``, part of ``[fast]`` and ``[all]``): parallel supernodal
    Cholesky after a nested-dissection ordering, symbolic analysis once per sparsity
    pattern.
``cholmod`` (:mod:`.cholmod`)
    SuiteSparse CHOLMOD through scikit-sparse (``pip install funicular[fast]``,
    needs Debian's ``libsuitesparse-dev``): supernodal Cholesky, symbolic
    analysis done once per sparsity pattern.
``superlu`` (:mod:`.superlu`)
    SciPy's SuperLU, always available. Run in symmetric mode without off-diagonal
    pivoting (an LDLᵀ in disguise), with the fill-reducing ordering of the first
    factorisation reused for every later one of the same pattern.

All report whether the matrix is positive definite: that is what the static
solver's stability check and its choice of Hessian rest on. A back end's library is
looked for when the back end is first asked about (:func:`available_backends`,
:func:`default_backend`, a :class:`Factorizer` naming it), never at import, and the
default is found by asking best first: a command pays only for the library it uses.
``benchmarks/bench_linalg.py`` measures them side by side.

Every factorisation of the package is made here: :class:`Factorizer` for the solvers'
stiffness matrices, :func:`fixed_pattern_factorizer` for the small matrices of one
pattern refactorised thousands of times (the force-density Laplacians), and
:func:`pivoting_lu` for a matrix definite with neither sign or not symmetric (KKT
and Jacobian systems).

Examples
--------
>>> import numpy as np, scipy.sparse as sp
>>> f = Factorizer("superlu")
>>> A = sp.csr_matrix(np.array([[4.0, 1.0], [1.0, 3.0]]))
>>> fac = f.factor(A)
>>> fac.positive_definite, np.round(fac.solve(np.array([1.0, 2.0])), 6).tolist()
(True, [0.090909, 0.636364])
"""

from .factorization import Factorization
from .factorizer import (
    BACKENDS,
    Factorizer,
    available_backends,
    check_backend,
    default_backend,
    fixed_pattern_factorizer,
)
from .superlu import pivoting_lu
from .threads import blas_limit

__all__ = [
    "BACKENDS",
    "Factorizer",
    "Factorization",
    "available_backends",
    "blas_limit",
    "check_backend",
    "default_backend",
    "fixed_pattern_factorizer",
    "pivoting_lu",
]
