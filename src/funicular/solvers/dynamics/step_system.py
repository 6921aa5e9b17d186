"""The implicit step's linear system: its matrix, conjugate gradients and refactorisation.

:class:`StepMatrix` is M + h C + h² K held per spring (products without a matrix,
blocks for a factorisation); :func:`pcg` solves it preconditioned by an earlier step's
factorisation; :class:`StepSolver` decides when that factorisation is renewed.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ... import kernels
from ...assembly import Incidence, SpringsAt
from ...errors import SolverError
from ...linalg import Factorization, Factorizer, blas_limit
from ...structure import BlockScatter, Structure

__all__ = [
    "PARALLEL_FROM",
    "SINGLE_FROM",
    "PCG_BUDGETS",
    "PCG_ITERATIONS",
    "PCG_TOLERANCE",
    "StepMatrix",
    "StepSolver",
    "pcg",
]

_TINY = 1e-300
PCG_ITERATIONS = 8
"""Conjugate-gradient iterations one solve may take before a fresh factorisation."""
PCG_BUDGETS = {"pardiso": 8, "cholmod": 16, "superlu": 16}
"""Conjugate-gradient iterations a factorisation may serve, per back end: about what one
of its factorisations costs in triangular solves (PARDISO factorises faster relative to
its solves than CHOLMOD and SuperLU do, so it rents less before it buys)."""
PCG_TOLERANCE = 5e-2
"""Inexact-Newton forcing term: the relative residual a step's linear solve reaches."""
PARALLEL_FROM = 4000
"""Free unknowns from which the step's factorisation runs on every core by default. Below,
one thread: a second one gains nothing there, and PARDISO's parallel factorisation sums
in an order that changes from run to run, so the last bits of a trajectory did too."""
SINGLE_FROM = 20_000
"""Free unknowns from which the step's factorisation is made in single precision where
the back end can (PARDISO). It only preconditions: the conjugate gradients run in double
and stop at :data:`PCG_TOLERANCE`, far above its 1e-6 to 1e-5 error, and each step's forces and
potential are evaluated in double, so the trajectory is the double one to within the
solves' tolerance. A smaller factor is faster to make and to solve with."""


class StepMatrix:
    """The step matrix M + h C + h² K of one Newton iterate, held per spring.

    Spring s adds the block B = a u uᵀ + g I + c u₀ u₀ᵀ as [[B, −B], [−B, B]] on its
    ends: a = h² (k − g'), g = h² g' with g' = max(N / l, 0) (the ``"pd"`` tangent of
    :func:`funicular.assembly.springs_stiffness_blocks`), c = h c_s along the spring's
    direction u₀ at the start of the step. A product needs no matrix (B δ = a (u · δ) u
    + g δ + c (u₀ · δ) u₀ with δ = p_j − p_i); :meth:`blocks` gives what the CSR
    assembly of a factorisation needs.

    ``extra``, when given, is the CSR data (on the structure's pattern) of h² times the
    ``"pd"`` Hessian of the element sets beyond the spring table; ``extra_matrix`` the
    CSR matrix of it, for products.
    """

    def __init__(
        self,
        at: SpringsAt,
        k: np.ndarray,
        h: float,
        diagonal: np.ndarray,
        u0: np.ndarray | None,
        damping: np.ndarray | None,
        incidence: Incidence,
        extra: np.ndarray | None = None,
        extra_matrix=None,
    ) -> None:
        self.diagonal = diagonal
        self.extra, self.extra_matrix = extra, extra_matrix
        self.u0, self.damping = u0, damping
        self._incidence = incidence
        self._fast = kernels.compiled(len(at.lengths))
        self._finite: bool | None = None
        if self._fast is not None:
            m = len(at.lengths)
            self.u, self.along, self.across = np.empty((3, m)), np.empty(m), np.empty(m)
            self._finite = bool(
                self._fast.step_coefficients(
                    at.vectors,
                    at.lengths,
                    at.axial,
                    at.active,
                    k,
                    h * h,
                    self.u,
                    self.along,
                    self.across,
                )
            )
            return
        lengths = np.maximum(at.lengths, _TINY)
        geometric = np.maximum(at.axial / lengths, 0.0)
        self.u = at.vectors / lengths
        self.along = h * h * (np.where(at.active, k, 0.0) - geometric)
        self.across = h * h * geometric

    def finite(self) -> bool:
        """True when every block is finite (three sums: one non-finite term makes them so)."""
        if self.extra is not None and not np.isfinite(self.extra).all():
            return False
        if self._finite is not None and self.damping is None:
            return self._finite
        total = float(np.sum(self.along)) + float(np.sum(self.across)) + float(np.sum(self.u))
        if self.damping is not None:
            total += float(np.sum(self.damping))
        return math.isfinite(total) or not self.non_finite().any()

    def non_finite(self) -> np.ndarray:
        """(m,) the springs whose block is not finite."""
        bad = ~(np.isfinite(self.along) & np.isfinite(self.across) & np.isfinite(self.u).all(0))
        if self.damping is not None:
            bad |= ~np.isfinite(self.damping)
        return bad

    def __matmul__(self, p: np.ndarray) -> np.ndarray:
        if self._fast is not None:
            incidence = self._incidence
            damped = self.damping is not None
            out = np.empty(len(p))
            self._fast.step_product(
                p,
                incidence.ends,
                incidence.free_index,
                self.u,
                self.along,
                self.across,
                self.u0 if damped else self.u,
                self.damping if damped else self.along,
                damped,
                self.diagonal,
                out,
            )
            if self.extra_matrix is not None:
                out += self.extra_matrix @ p
            return out
        delta = self._incidence.differences(p)
        along = np.einsum("ij,ij->j", self.u, delta)
        along *= self.along
        if self.damping is not None:
            damped = np.einsum("ij,ij->j", self.u0, delta)
            damped *= self.damping
        w = delta  # B δ in place of δ (one pass less over the springs' arrays)
        w *= self.across
        w += along * self.u
        if self.damping is not None:
            w += damped * self.u0
        out = self._incidence.sums(w)
        out += self.diagonal * p
        if self.extra_matrix is not None:
            out += self.extra_matrix @ p
        return out

    def blocks(self) -> tuple[np.ndarray, np.ndarray]:
        """The (m, 3, 3) blocks B and the diagonal (nf,), for ``BlockScatter.data``."""
        u = self.u.T
        blocks = self.along[:, None, None] * (u[:, :, None] * u[:, None, :])
        blocks[:, [0, 1, 2], [0, 1, 2]] += self.across[:, None]
        if self.damping is not None:
            u0 = self.u0.T
            blocks += self.damping[:, None, None] * (u0[:, :, None] * u0[:, None, :])
        return blocks, self.diagonal


def pcg(
    A,
    b: np.ndarray,
    precondition,
    tolerance: float,
    max_iterations: int,
    direction: np.ndarray | None = None,
):
    """Preconditioned conjugate gradients from the preconditioned right-hand side.

    ``direction``, when given, is one where the preconditioner is known to err (the
    correction of the last system solved with it): the start is first corrected along it
    by one Galerkin step, which costs a product with ``A`` and no preconditioner solve (a
    recycled Krylov vector), and kept when it lowers the residual.

    Returns (x, iterations, correction) with ``correction = x − precondition(b)`` (None
    when x is ``precondition(b)`` itself), or (None, iterations, None) when ``tolerance``
    (relative residual) was not reached within ``max_iterations``.
    """
    norm_b = float(np.linalg.norm(b))
    if norm_b == 0.0:
        return np.zeros_like(b), 0, None
    start = precondition(b)
    r = b - A @ start
    goal = tolerance * norm_b
    residual = float(np.linalg.norm(r))
    x = start
    if residual > goal and direction is not None:
        q = A @ direction
        curvature = float(direction @ q)
        if curvature > 0:
            gamma = float(direction @ r) / curvature
            r_along = r - gamma * q
            residual_along = float(np.linalg.norm(r_along))
            if residual_along < residual:
                x, r, residual = start + gamma * direction, r_along, residual_along
    if residual <= goal:
        return x, 0, None if x is start else x - start
    x = x.copy()
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    for k in range(1, max_iterations + 1):
        q = A @ p
        curvature = float(p @ q)
        if not curvature > 0:
            return None, k, None
        alpha = rz / curvature
        x += alpha * p
        r -= alpha * q
        if float(np.linalg.norm(r)) <= goal:
            return x, k, x - start
        z = precondition(r)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return None, max_iterations, None


class StepSolver:
    """Solves step systems on one structure, renewing the factorisation when it is worth it.

    Conjugate gradients preconditioned by the last factorisation come first (the step
    matrix changes little from one step to the next); a fresh factorisation is made when
    they do not reach a relative residual of :data:`PCG_TOLERANCE` within
    :data:`PCG_ITERATIONS`, or once the iterations since the last factorisation add up to
    the back end's budget in :data:`PCG_BUDGETS` (the rent-or-buy rule). This is an inexact
    Newton step with forcing term 0.05: the step is backward Euler's to within 5 % of its
    correction, of the order of backward Euler's own O(h) error at display-rate steps;
    the integrator's line search keeps every step dissipative and a settled form is the
    exact equilibrium (the out-of-balance force is evaluated exactly). When conjugate
    gradients are needed, the start is first corrected along the last correction made
    with this factorisation (see :func:`pcg`): a stale factorisation errs in much the
    same direction from one step to the next. The rule counts iterations, not seconds,
    so that a run is reproducible on one back end.

    Parameters
    ----------
    structure : Structure
    backend : str, optional
        Sparse back end (see :class:`funicular.linalg.Factorizer`).
    blas_threads, factor_threads : int or None
        NumPy's BLAS threads during a factorisation, and the factorisation's own pool
        (None: one thread below :data:`PARALLEL_FROM` free unknowns, the same to the last
        bit from run to run, and every core from there on).
    """

    def __init__(
        self,
        structure: Structure,
        backend: str | None,
        blas_threads: int | None,
        factor_threads: int | None,
    ) -> None:
        self.structure = structure
        self.blas_threads = blas_threads
        self.factor_threads = factor_threads
        self._factorizer = Factorizer(backend, single=structure.n_free >= SINGLE_FROM)
        self._assembly = BlockScatter(structure)
        self._preconditioner: Factorization | None = None
        self._spent = 0
        self._recycled: np.ndarray | None = None  # where the preconditioner errs (see pcg)
        self.pcg_iterations = 0

    @property
    def factorizations(self) -> int:
        """Sparse factorisations made on this structure."""
        return self._factorizer.factorizations

    @property
    def backend(self) -> str:
        """The sparse back end in use."""
        return self._factorizer.backend

    @property
    def single(self) -> bool:
        """True when its factorisations are made in single precision (see :data:`SINGLE_FROM`)."""
        return self._factorizer.single

    def default_threads(self) -> int:
        """The factorisation's threads when none were asked for (see :data:`PARALLEL_FROM`)."""
        return (os.cpu_count() or 1) if self.structure.n_free >= PARALLEL_FROM else 1

    def matrix(self, A: StepMatrix):
        """The assembled CSR matrix of ``A`` on the structure's free unknowns."""
        data = self._assembly.data(*A.blocks())
        if A.extra is not None:
            data = data + A.extra
        return self.structure.matrix(data)

    def solve(self, A: StepMatrix, b: np.ndarray) -> np.ndarray:
        """x with A x ≈ b to :data:`PCG_TOLERANCE` (after a fresh factorisation, to its precision).

        Raises
        ------
        SolverError
            The step matrix is not positive definite.
        """
        budget = PCG_BUDGETS[self._factorizer.backend]
        if self._preconditioner is not None and self._spent < budget:
            x, iterations, correction = pcg(
                A,
                b,
                self._preconditioner.solve,
                PCG_TOLERANCE,
                PCG_ITERATIONS,
                self._recycled,
            )
            self.pcg_iterations += iterations
            self._spent += iterations
            if x is not None:
                if correction is not None:
                    self._recycled = correction
                return x
        matrix = self.matrix(A)
        cores = self.factor_threads or self.default_threads()
        with blas_limit(self.blas_threads, cores):
            fac = self._factorizer.factor(matrix)
        if not fac.positive_definite:
            raise SolverError("implicit: the step matrix M + hC + h²K is not positive definite")
        self._preconditioner = fac
        self._spent = 0
        self._recycled = None
        return fac.solve(b)
