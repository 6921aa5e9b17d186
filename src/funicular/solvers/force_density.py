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
import scipy.sparse.linalg as spla

from ..errors import SolverError
from ..linalg import Factorizer

__all__ = [
    "FDFactorization",
    "FDForm",
    "FDSystem",
    "force_density_form",
    "incidence",
    "solve_force_density_model",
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


def incidence(ends: np.ndarray, n: int) -> sp.csr_matrix:
    """The spring–particle incidence C (m, n): row s is −1 at end i, +1 at end j."""
    m = len(ends)
    rows = np.repeat(np.arange(m), 2)
    values = np.tile([-1.0, 1.0], m)
    return sp.csr_matrix((values, (rows, ends.reshape(-1))), shape=(m, n))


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

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.k, self.k))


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
        Sparse Cholesky back end (default: the best available).
    """

    def __init__(self, ends: np.ndarray, fixed: np.ndarray, *, backend: str | None = None) -> None:
        self.ends = np.asarray(ends, np.int64).reshape(-1, 2)
        self.fixed = np.asarray(fixed, bool)
        n = len(self.fixed)
        self.n = n
        self.incidence = incidence(self.ends, n)
        self.incidence_t = self.incidence.T.tocsr()
        self.backend = Factorizer(backend).backend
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
                [[axis], nodes, _Pattern(self.ends, nodes, n), Factorizer(backend), None]
            )

    def laplacian_product(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """L x (n, 3) for the q-weighted Laplacian over all particles."""
        return self.incidence_t @ (q[:, None] * (self.incidence @ x))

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
        d = self.incidence @ x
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


def _factor(pattern: _Pattern, data: np.ndarray, factorizer: Factorizer, sign, nodes):
    """A solve with L_FF: Cholesky of ±L_FF when definite, a pivoting LU otherwise."""
    for s in (sign, 1.0, -1.0) if sign in (1.0, -1.0) else (1.0, -1.0):
        fac = factorizer.factor(pattern.matrix(s * data))
        if fac.positive_definite:
            kind = "positive" if s > 0 else "negative"
            return (lambda b, f=fac, s=s: f.solve(b) * s), s, kind
    matrix = pattern.matrix(data).tocsc()
    try:
        lu = spla.splu(matrix)
    except RuntimeError:
        lu = None
    if lu is None or not np.all(np.abs(lu.U.diagonal()) > 1e-14 * np.abs(data).max(initial=1)):
        shown = ", ".join(str(int(i)) for i in nodes[:8]) + (", …" if len(nodes) > 8 else "")
        raise SolverError(
            "the force-density system is singular: some free particles (among "
            f"{shown}) are held by no support through springs, or the force densities cancel"
        )
    return lu.solve, 0.0, "indefinite"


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


_STABILITY = {
    "positive": (
        True,
        "verified: the q-weighted Laplacian is positive definite (a tension net: the unique "
        "equilibrium, a strict energy minimum)",
    ),
    "negative": (
        False,
        "a compression form standing up: every force density is negative and the q-weighted "
        "Laplacian is negative definite, so the form is the unique equilibrium, held in pure "
        "compression (an energy maximum, as for any pin-jointed strut network under fixed loads)",
    ),
    "indefinite": (
        False,
        "not verified: the force densities have both signs and the q-weighted Laplacian is "
        "indefinite (the unique equilibrium is a saddle of the energy)",
    ),
    "none": (True, "no free degrees of freedom"),
}


def solve_force_density_model(model, *, backend: str | None = None):
    """The :class:`~funicular.solvers.static.Equilibrium` of a model of force-density springs.

    One factorisation of the q-weighted Laplacian (no iteration); the report says so,
    and a q < 0 form is reported as the compression form standing up that it is.
    """
    import time

    from ..analysis import load_scale
    from .static import Equilibrium, unsupported_particles

    started = time.perf_counter()
    q = model.springs_force_density
    external = model.external_forces
    scale = load_scale(model)
    system = FDSystem(model.springs_ends, model.fixed, backend=backend)

    def result(x, forces, lengths, reactions, residuals, converged, reason, stable, stability):
        residual = float(np.abs(residuals).max(initial=0.0))
        free = ~model.fixed
        energy = 0.5 * float(np.sum(q * lengths**2)) - float(np.sum((external * x)[free]))
        return Equilibrium(
            positions=x,
            forces=forces,
            lengths=lengths,
            reactions=reactions,
            residuals=residuals,
            converged=converged,
            iterations=0 if not converged else 1,
            residual=residual,
            relative_residual=residual / scale,
            history=(residual / scale,),
            reason=reason,
            stable=stable,
            stability=stability,
            energy=energy,
            roundoff_limited=False,
            unsupported=tuple(unsupported),
            factorizations=sum(f.factorizations for *_, f, _ in system._groups),
            seconds=time.perf_counter() - started,
            backend=system.backend,
        )

    unsupported, message = unsupported_particles(model)
    x0 = model.positions.copy()
    if not unsupported:
        try:
            form = system.solve(q, model.positions, external)
        except SolverError as exc:
            message = f"no equilibrium: {exc}"
        else:
            stable, stability = _STABILITY[form.factorization.definiteness]
            return result(
                form.positions,
                form.forces,
                form.lengths,
                form.reactions,
                form.residuals,
                True,
                "solved: a force-density network is linear — one factorisation of the "
                "q-weighted Laplacian",
                stable,
                stability,
            )
    d = system.incidence @ x0
    lengths = np.sqrt(np.einsum("ij,ij->i", d, d))
    net = external - system.laplacian_product(q, x0)
    return result(
        x0,
        q * lengths,
        lengths,
        np.where(model.fixed, -net, 0.0),
        np.where(model.fixed, 0.0, net),
        False,
        message,
        False,
        "not checked: no equilibrium",
    )
