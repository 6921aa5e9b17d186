"""The force-density method: a network whose springs have force q·l is linear.

A spring with force density q pulls its ends with the force q (x_j − x_i): a spring
of zero rest length and stiffness q. Equilibrium of every free degree of freedom,

    L_FF x_F = p_F − L_FS x_S ,      L = Cᵀ diag(q) C ,

is one linear system per axis over the particles free on that axis, with the
q-weighted Laplacian L of the network (C the spring–particle incidence). Where the
supports restrain all three axes of their particles the three axes share one matrix
and one factorisation; per-axis supports (a roller) give each distinct set of free
particles its own. The factorisation is kept: the adjoint of the design module
solves with it again (the Laplacian is symmetric, so Lᵀ λ = b is the same solve).

q > 0 everywhere makes L_FF positive definite (a hanging tension net, Schek's
cable nets); q < 0 everywhere makes it negative definite — a compression form
standing up — and −L_FF is factorised by Cholesky; mixed signs are factorised as
they are when definite and by a pivoting LU otherwise.

Examples
--------
A two-bar cable under a point load, both ends held:

>>> import numpy as np
>>> x = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
>>> fixed = np.array([[1, 1, 1], [0, 0, 0], [1, 1, 1]], bool)
>>> loads = np.array([[0.0, 0, 0], [0, 0, -1], [0, 0, 0]])
>>> form = force_density_form(
...     positions=x, fixed=fixed, ends=np.array([[0, 1], [1, 2]]),
...     q=np.array([1.0, 1.0]), loads=loads, backend="superlu")
>>> form.positions[1].round(6).tolist(), form.reactions[[0, 2], 2].round(6).tolist()
([1.0, 0.0, -0.5], [0.5, 0.5])
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from ..linalg import fixed_pattern_factorizer, pivoting_lu

__all__ = [
    "FDFactorization",
    "FDForm",
    "FDSystem",
    "force_density_form",
    "Incidence",
]


class FDFactorization:
    """The q-weighted Laplacian factorised over each axis's free particles.

    ``solve(rhs)`` solves L_FF u = rhs_F axis by axis for an (n, 3) right-hand side
    (or a stack (..., n, 3) of them) and returns u with zeros on restrained dofs.
    ``definiteness`` is ``"positive"``, ``"negative"`` or ``"indefinite"`` (the worst
    over the axes' matrices), ``"none"`` when no degree of freedom is free.
    """

    def __init__(self, free: np.ndarray, groups: list, definiteness: str, backend: str) -> None:
        self.free = free
        self._groups = groups  # [(axes, free particle indices, solve over them)]
        self.definiteness = definiteness
        self.backend = backend

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """u with L_FF u_F = rhs_F on every axis; zero on restrained dofs."""
        rhs = np.asarray(rhs, float)
        out = np.zeros_like(rhs)
        if rhs.ndim == 2:
            for axes, nodes, solve in self._groups:
                if len(axes) == 3:  # supports on all axes: one solve with three columns
                    out[nodes] = solve(rhs[nodes])
                elif len(nodes):
                    out[np.ix_(nodes, axes)] = solve(rhs[np.ix_(nodes, axes)])
            return out
        for axes, nodes, solve in self._groups:
            if not len(nodes):
                continue
            block = rhs[..., nodes, :][..., axes]  # (..., k, a)
            lead = block.shape[:-2]
            flat = np.moveaxis(block, -2, 0).reshape(len(nodes), -1)
            solved = solve(flat).reshape((len(nodes),) + lead + (len(axes),))
            solved = np.moveaxis(solved, 0, -2)
            for c, a in enumerate(axes):
                out[..., nodes, a] = solved[..., c]
        return out


class FDForm(NamedTuple):
    """What :func:`force_density_form` returns.

    Attributes
    ----------
    positions : (n, 3) float
        The equilibrium form (restrained coordinates as given).
    forces : (m,) float
        Axial forces q·l, + tension.
    lengths : (m,) float
    reactions : (n, 3) float
        Support reactions on restrained axes (zero on free ones).
    residuals : (n, 3) float
        Out-of-balance forces on free axes (round-off of the solve).
    factorization : FDFactorization
        The factorised Laplacian, for further solves with the same q (the adjoint).
    """

    positions: np.ndarray
    forces: np.ndarray
    lengths: np.ndarray
    reactions: np.ndarray
    residuals: np.ndarray
    factorization: FDFactorization


class Incidence:
    """The spring–particle incidence C (row s: −1 at end i, +1 at end j) as two kernels.

    ``diff(x)`` is C x (spring vectors x_j − x_i) and ``gather(v)`` is Cᵀ v (each
    spring's value added at end j, subtracted at end i), for (..., n, 3) and
    (..., m, 3) arrays: a gather and one ``bincount``, cheaper than a SciPy sparse
    product for the small systems an optimiser solves thousands of times.
    """

    def __init__(self, ends: np.ndarray, n: int) -> None:
        self.ends = np.asarray(ends, np.int64).reshape(-1, 2)
        self.n = int(n)
        i, j = self.ends[:, 0], self.ends[:, 1]
        self._first, self._second = np.ascontiguousarray(i), np.ascontiguousarray(j)
        axes = np.arange(3)
        self._scatter = np.concatenate(
            [(3 * j[:, None] + axes).ravel(), (3 * i[:, None] + axes).ravel()]
        )

    def diff(self, x: np.ndarray) -> np.ndarray:
        """C x: (..., m, 3) spring vectors of (..., n, 3) positions."""
        # np.take along an axis copies rows without fancy indexing's general machinery
        return np.take(x, self._second, axis=-2) - np.take(x, self._first, axis=-2)

    def gather(self, v: np.ndarray) -> np.ndarray:
        """Cᵀ v: (..., n, 3) sums at the particles of (..., m, 3) spring vectors."""
        size = 3 * self.n
        if v.ndim == 2:
            flat = v.ravel()
            weights = np.concatenate([flat, -flat])
            return np.bincount(self._scatter, weights, minlength=size).reshape(self.n, 3)
        lead = v.shape[:-2]
        batch = int(np.prod(lead))
        flat = v.reshape(batch, -1)
        index = (self._scatter[None, :] + size * np.arange(batch)[:, None]).ravel()
        weights = np.concatenate([flat, -flat], axis=1).ravel()
        out = np.bincount(index, weights, minlength=size * batch)
        return out.reshape(lead + (self.n, 3))


class _Pattern:
    """CSR pattern of L_FF over one set of free particles and the scatter of q into it."""

    def __init__(self, ends: np.ndarray, free_nodes: np.ndarray, n: int) -> None:
        index = np.full(n, -1, np.int64)
        index[free_nodes] = np.arange(len(free_nodes))
        k = len(free_nodes)
        a, b = index[ends[:, 0]], index[ends[:, 1]]
        both = (a >= 0) & (b >= 0)
        rows = np.concatenate([a[both], b[both], np.arange(k)])
        cols = np.concatenate([b[both], a[both], np.arange(k)])
        keys = np.unique(rows * max(k, 1) + cols)
        self.k = k
        indptr = np.zeros(k + 1, np.int64)
        indptr[1:] = np.cumsum(np.bincount(keys // max(k, 1), minlength=k))
        indptr = indptr.astype(np.int32)
        indices = (keys % max(k, 1)).astype(np.int32)
        indptr.setflags(write=False)
        indices.setflags(write=False)
        self.indptr, self.indices, self.nnz = indptr, indices, len(keys)
        self._matrix: sp.csc_matrix | None = None
        self.off_springs = np.flatnonzero(both)
        self.off_slots = np.concatenate(
            [
                np.searchsorted(keys, a[both] * max(k, 1) + b[both]),
                np.searchsorted(keys, b[both] * max(k, 1) + a[both]),
            ]
        )
        diagonal = np.searchsorted(keys, np.arange(k) * max(k, 1) + np.arange(k))
        # every spring adds q to the diagonal of each of its ends that is free here
        self.diag_springs = np.concatenate([np.flatnonzero(a >= 0), np.flatnonzero(b >= 0)])
        self.diag_slots = diagonal[np.concatenate([a[a >= 0], b[b >= 0]])]

    def data(self, q: np.ndarray) -> np.ndarray:
        out = np.bincount(self.diag_slots, weights=q[self.diag_springs], minlength=self.nnz)
        qo = q[self.off_springs]
        out[self.off_slots] -= np.concatenate([qo, qo])
        return out

    def matrix(self, data: np.ndarray) -> sp.csc_matrix:
        """L_FF with ``data`` (a symmetric CSR pattern read as CSC: the same matrix).

        One matrix object is kept and its values overwritten: building a SciPy matrix
        costs more than factorising a small Laplacian.
        """
        if self._matrix is None:
            self._matrix = sp.csc_matrix(
                (data.copy(), self.indices, self.indptr), shape=(self.k, self.k)
            )
        else:
            self._matrix.data[:] = data
        return self._matrix


class FDSystem:
    """The force-density problem of one topology and one set of supports.

    Built once (index maps, sparsity patterns, symbolic factorisations), then
    :meth:`solve` for any force densities, restrained positions and loads: what an
    optimiser that changes only values calls again and again.

    Parameters
    ----------
    ends : (m, 2) int
    fixed : (n, 3) bool
    backend : {"pardiso", "cholmod", "superlu"}, optional
        Sparse Cholesky back end (default: CHOLMOD where present, else the best available;
        :func:`~funicular.linalg.fixed_pattern_factorizer`).
    """

    def __init__(self, ends: np.ndarray, fixed: np.ndarray, *, backend: str | None = None) -> None:
        self.ends = np.asarray(ends, np.int64).reshape(-1, 2)
        self.fixed = np.asarray(fixed, bool)
        n = len(self.fixed)
        self.n = n
        self.incidence = Incidence(self.ends, n)
        self._groups = []  # [(axes, free nodes, pattern, factorizer, last sign tried)]
        free = ~self.fixed
        seen: dict[bytes, int] = {}
        for axis in range(3):
            key = free[:, axis].tobytes()
            if key in seen:
                self._groups[seen[key]][0].append(axis)
                continue
            seen[key] = len(self._groups)
            nodes = np.flatnonzero(free[:, axis])
            self._groups.append(
                [
                    [axis],
                    nodes,
                    _Pattern(self.ends, nodes, n),
                    fixed_pattern_factorizer(backend),
                    None,
                ]
            )
        self.backend = self._groups[0][3].backend

    @property
    def factorizations(self) -> int:
        """Factorisations made so far, over every group of axes."""
        return sum(group[3].factorizations for group in self._groups)

    def laplacian_product(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """L x (n, 3) for the q-weighted Laplacian over all particles."""
        return self.incidence.gather(q[:, None] * self.incidence.diff(x))

    def solve(self, q: np.ndarray, positions: np.ndarray, loads: np.ndarray) -> FDForm:
        """The equilibrium for force densities ``q`` (m,), supports at ``positions``.

        ``positions`` (n, 3) gives the restrained coordinates (free ones are ignored);
        ``loads`` (n, 3) are the external forces on the particles.
        """
        q = np.asarray(q, float)
        x = np.array(positions, dtype=float, copy=True)
        p = np.asarray(loads, float)
        free = ~self.fixed
        held = np.where(free, 0.0, x)
        rhs = p - self.laplacian_product(q, held)
        groups, worst = [], "none" if self.fixed.all() else "positive"
        for group in self._groups:
            axes, nodes, pattern, factorizer, sign = group
            if not len(nodes):
                continue
            data = pattern.data(q)
            solve, sign, kind = _factor(pattern, data, factorizer, sign, nodes)
            group[4] = sign
            groups.append((axes, nodes, solve))
            if kind == "indefinite" or (kind == "negative" and worst == "positive"):
                worst = kind
        factorization = FDFactorization(free, groups, worst, self.backend)
        x = np.where(free, factorization.solve(rhs), x)
        if not np.all(np.isfinite(x)):
            raise SolverError("the force-density system is singular: no unique equilibrium")
        d = self.incidence.diff(x)
        lengths = np.sqrt(np.einsum("ij,ij->i", d, d))
        net = p - self.laplacian_product(q, x)
        return FDForm(
            positions=x,
            forces=q * lengths,
            lengths=lengths,
            reactions=np.where(free, 0.0, -net),
            residuals=np.where(free, net, 0.0),
            factorization=factorization,
        )


def _factor(pattern: _Pattern, data: np.ndarray, factorizer, sign, nodes):
    """A solve with L_FF: Cholesky of ±L_FF when definite, a pivoting LU otherwise."""
    for s in (sign, 1.0, -1.0) if sign in (1.0, -1.0) else (1.0, -1.0):
        fac = factorizer.factor(pattern.matrix(data if s > 0 else -data))
        if fac.positive_definite:
            kind = "positive" if s > 0 else "negative"
            return (fac.solve if s > 0 else (lambda b, f=fac.solve: -f(b))), s, kind
    solve = pivoting_lu(pattern.matrix(data).copy(), 1e-14 * np.abs(data).max(initial=1))
    if solve is None:
        shown = ", ".join(str(int(i)) for i in nodes[:8]) + (", …" if len(nodes) > 8 else "")
        raise SolverError(
            "the force-density system is singular: some free particles (among "
            f"{shown}) are held by no support through springs, or the force densities cancel"
        )
    return solve, 0.0, "indefinite"


def force_density_form(
    *,
    positions: np.ndarray,
    fixed: np.ndarray,
    ends: np.ndarray,
    q: np.ndarray,
    loads: np.ndarray,
    backend: str | None = None,
) -> FDForm:
    """The equilibrium of a force-density network: one linear solve.

    Parameters
    ----------
    positions : (n, 3) float
        Particle coordinates; the restrained ones are the supports' positions, the
        free ones are ignored (the answer does not depend on a start).
    fixed : (n, 3) bool
        Restraint per axis.
    ends : (m, 2) int
        The particles each spring joins.
    q : (m,) float
        Force densities (force per unit length): + tension, − compression.
    loads : (n, 3) float
        External forces on the particles (weights included).
    backend : {"pardiso", "cholmod", "superlu"}, optional
        Sparse back end (default: the best available).

    Returns
    -------
    FDForm
        positions, forces q·l, lengths, reactions, residuals and the factorisation.

    Raises
    ------
    SolverError
        When the system is singular (a part of the network held by no support).
    """
    return FDSystem(ends, fixed, backend=backend).solve(q, positions, loads)
