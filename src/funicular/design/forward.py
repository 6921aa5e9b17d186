"""The forward solve of a design: the equilibrium x*(p), and its factorised Hessian.

A model whose springs are all force-density springs is linear: one factorisation of
the q-weighted Laplacian gives x*, and it is the Hessian (times the 3×3 identity),
so the adjoint solves with it again. Any other model is solved by Newton on the
total potential energy, warm-started from the previous equilibrium (an optimiser
moves the parameters a little at a time); the exact Hessian at x* is factorised
once at the end, and that factorisation is the adjoint's. A start that Newton
cannot take on its own (the first solve, a step that breaks a tension-only net's
balance) goes through :func:`funicular.solvers.static.solve` with its damping and
continuation.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..analysis import load_scale
from ..assembly import (
    Springs,
    particles_spring_forces,
    springs_axial_forces,
    springs_tangent_blocks3,
    springs_vectors,
)
from ..elements import element_sets, general_sets, is_linear, refuse_constraints
from ..errors import SolverError
from ..linalg import Factorizer, pivoting_lu
from ..model import Model
from ..solvers.force_density import FDSystem, Incidence
from ..structure import BlockScatter, build_structure, element_tuples
from .parameters import Values, model_with

__all__ = ["DesignState", "Forward"]


class DesignState(NamedTuple):
    """An equilibrium and what the adjoint needs of it.

    Attributes
    ----------
    positions : (n, 3)
    vectors : (m, 3)
        Spring vectors x_j − x_i.
    lengths, forces : (m,)
    active : (m,) bool
        Springs that carry force (tension-only cables in compression are slack).
    reactions : (n, 3)
    dforce_dlength : (m,)
        ∂N/∂l: k for active springs (q for force-density ones), 0 for slack ones.
    solve : callable
        (..., n, 3) → (..., n, 3): H_FF⁻¹ on the free dofs, zero on restrained ones.
    product : callable
        (..., n, 3) → (..., n, 3): H w with the full (free and restrained) Hessian.
    converged : bool
    relative_residual : float
    iterations : int
        Newton iterations of this solve (0 for the linear one).
    """

    positions: np.ndarray
    vectors: np.ndarray
    lengths: np.ndarray
    forces: np.ndarray
    active: np.ndarray
    reactions: np.ndarray
    dforce_dlength: np.ndarray
    solve: Callable[[np.ndarray], np.ndarray]
    product: Callable[[np.ndarray], np.ndarray]
    converged: bool
    relative_residual: float
    iterations: int


def _backend_for_repeats(backend: str | None) -> str | None:
    """CHOLMOD, when present, for the many warm solves of an optimisation (unless asked).

    An optimisation factorises matrices of a few thousand unknowns hundreds of times,
    one after the other; PARDISO's threads cost more than they gain at that size (and
    far more on a loaded machine), where CHOLMOD's single-threaded simplicial factor
    does not.
    """
    from ..linalg import available_backends

    if backend is None and "cholmod" in available_backends():
        return "cholmod"
    return backend


class Forward:
    """Solves one model's equilibrium for changing values, warm-starting each time.

    Parameters
    ----------
    model : Model
        Topology, supports, masses, gravity and behaviours (values come per solve).
    backend : str, optional
        Sparse back end.
    tolerance : float
        Relative residual of the Newton solves (largest out-of-balance force over
        the total load).
    max_iterations : int
        Bound on the Newton iterations of one warm solve before the damped solver
        takes over.
    """

    def __init__(
        self,
        model: Model,
        *,
        backend: str | None = None,
        tolerance: float = 1e-13,
        max_iterations: int = 30,
    ) -> None:
        self.model = model
        self.backend = backend
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        #: the element sets beyond the spring table (their values are no parameters): each
        #: adds its energy, forces and Hessian blocks through its protocol
        self.others = general_sets(element_sets(model))
        refuse_constraints(self.others, "design by goals")
        self.linear = is_linear(model) and not self.others
        self.ends = model.springs_ends
        self.fixed = model.fixed
        self.weights = model.masses[:, None] * model.gravity[None, :]
        self.incidence = Incidence(self.ends, model.n_particles)
        self.scale = load_scale(model)
        self.last: np.ndarray | None = None  # the previous equilibrium: the next start
        self.solves = 0
        self.fallbacks = 0
        if self.linear:
            self.system = FDSystem(self.ends, self.fixed, backend=backend)
        else:
            self.structure = build_structure(self.ends, self.fixed, element_tuples(model))
            self.scatter = BlockScatter(self.structure)
            self.factorizer = Factorizer(_backend_for_repeats(backend))
            self.free = self.structure.free_dofs

    # ------------------------------------------------------------------ public
    def solve(self, values: Values) -> DesignState:
        """The equilibrium for ``values`` (restrained coordinates from ``values.positions``)."""
        self.solves += 1
        if self.linear:
            return self._linear(values)
        return self._elastic(values)

    def springs(self, values: Values) -> Springs:
        return Springs(
            ends=self.ends,
            k=values.k,
            rest_lengths=values.rest,
            behavior=self.model.springs_behavior,
            damping=self.model.springs_damping,
        )

    # ------------------------------------------------------------------ linear
    def _linear(self, values: Values) -> DesignState:
        q = values.q
        form = self.system.solve(q, values.positions, self.weights + values.loads)
        self.last = form.positions
        m = len(q)
        residual = float(np.abs(form.residuals).max(initial=0.0)) / self.scale

        def product(w: np.ndarray) -> np.ndarray:
            return self.incidence.gather(q[:, None] * self.incidence.diff(w))

        d = self.incidence.diff(form.positions)
        return DesignState(
            positions=form.positions,
            vectors=d,
            lengths=form.lengths,
            forces=form.forces,
            active=np.ones(m, bool),
            reactions=form.reactions,
            dforce_dlength=q.copy(),
            solve=form.factorization.solve,
            product=product,
            converged=residual <= 1e-9,
            relative_residual=residual,
            iterations=0,
        )

    # ----------------------------------------------------------------- elastic
    def _elastic(self, values: Values) -> DesignState:
        springs = self.springs(values)
        external = self.weights + values.loads
        start = self.last
        x = None
        if start is not None:
            x = self._newton(springs, external, np.where(self.fixed, values.positions, start))
        if x is None:
            self.fallbacks += 1
            x = self._damped(values, start)
        x, iterations = x
        return self._state(springs, external, x, iterations)

    def _evaluate(self, springs: Springs, external: np.ndarray, x: np.ndarray):
        d, lengths = springs_vectors(x, self.ends)
        forces, active = springs_axial_forces(lengths, springs)
        net = particles_spring_forces(len(x), self.ends, d, lengths, forces) + external
        e = lengths - springs.rest_lengths
        energy = 0.5 * float(np.sum(np.where(active, springs.k * e * e, 0.0)))
        energy -= float(np.sum(external.ravel()[self.free] * x.ravel()[self.free]))
        for s in self.others:
            net = net + s.forces(x)
            energy += float(s.energy(x))
        return energy, net, (d, lengths, forces, active, x)

    def _factor(self, springs: Springs, cache: tuple):
        d, lengths, forces, active, x = cache
        blocks = springs_tangent_blocks3(d, lengths, forces, active, springs, treatment="exact")
        data = self.scatter.data(blocks)
        others = [np.asarray(s.hessian_blocks(x, "exact"), float) for s in self.others]
        for t, b in enumerate(others):
            data += self.structure.scatter_tuples(t, b)
        matrix = self.structure.matrix(data)
        return self.factorizer.factor(matrix), matrix, (blocks, others)

    def _newton(self, springs: Springs, external: np.ndarray, x: np.ndarray):
        """Newton with the exact Hessian and a backtracking line search; None if it fails."""
        scale = self.scale
        free = self.free
        energy, net, cache = self._evaluate(springs, external, x)
        previous = np.inf
        for iteration in range(self.max_iterations + 1):
            g = -net.ravel()[free]
            residual = float(np.abs(g).max(initial=0.0))
            if residual <= self.tolerance * scale or (
                residual <= 1e-8 * scale and residual > 0.5 * previous
            ):
                return x, iteration
            if iteration == self.max_iterations:
                return None
            previous = residual
            fac, _, _ = self._factor(springs, cache)
            if not fac.positive_definite:
                return None
            step = -fac.solve(g)
            slope = float(g @ step)
            for alpha in (1.0, 0.5, 0.25, 0.125, 0.0625):
                trial = x.copy()
                trial.ravel()[free] += alpha * step
                t_energy, t_net, t_cache = self._evaluate(springs, external, trial)
                t_residual = float(np.abs(t_net.ravel()[free]).max(initial=0.0))
                noise = 1e-12 * (abs(energy) + abs(t_energy)) + 1e-300
                if t_energy <= energy + 1e-4 * alpha * slope or (
                    abs(t_energy - energy) <= noise and t_residual < residual
                ):
                    break
            else:
                return None
            x, energy, net, cache = trial, t_energy, t_net, t_cache
        return None

    def _damped(self, values: Values, start: np.ndarray | None):
        from ..solvers.convex import applies as convex_applies
        from ..solvers.static import solve

        model = model_with(self.model, values, start)
        result = solve(
            model,
            method="auto" if convex_applies(model) else "newton",
            tolerance=min(1e-9, 100 * self.tolerance),
            warm_start=None if start is None else model.positions,
            backend=_backend_for_repeats(self.backend),
            factor_threads=1,  # one of many small solves in a row (see _backend_for_repeats)
            check_stability=False,
        )
        if not np.all(np.isfinite(result.positions)):
            raise SolverError(f"the forward solve failed: {result.reason}")
        springs = self.springs(values)
        polished = self._newton(springs, self.weights + values.loads, result.positions)
        if polished is None:
            return result.positions, result.iterations
        return polished[0], result.iterations + polished[1]

    def _state(self, springs: Springs, external: np.ndarray, x: np.ndarray, iterations: int):
        _, net, cache = self._evaluate(springs, external, x)
        d, lengths, forces, active, _ = cache
        fac, matrix, (blocks, others) = self._factor(springs, cache)
        free = self.free
        n = len(x)
        if fac.positive_definite:
            inverse = fac.solve
        else:  # an unstable or compression-held equilibrium: solve the indefinite system
            inverse = pivoting_lu(matrix.tocsc(), 0.0)
            if inverse is None:
                raise SolverError(
                    "the Hessian at the equilibrium is singular: a mechanism makes the "
                    "form's sensitivities undefined"
                )

        def solve(rhs: np.ndarray) -> np.ndarray:
            lead = rhs.shape[:-2]
            flat = rhs.reshape((-1, 3 * n))[:, free].T
            out = np.zeros((flat.shape[1], 3 * n))
            if flat.size:
                out[:, free] = (
                    np.asarray(inverse(np.ascontiguousarray(flat))).reshape(len(free), -1).T
                )
            return out.reshape(lead + (n, 3))

        def product(w: np.ndarray) -> np.ndarray:
            t = np.einsum("sab,...sb->...sa", blocks, self.incidence.diff(w))
            out = self.incidence.gather(t)
            for s, b in zip(self.others, others, strict=True):
                out = out + _tuples_product(s, b, w)
            return out

        residual = float(np.abs(net.ravel()[free]).max(initial=0.0)) / self.scale
        self.last = x
        return DesignState(
            positions=x,
            vectors=d,
            lengths=lengths,
            forces=forces,
            active=active,
            reactions=np.where(self.fixed, -net, 0.0),
            dforce_dlength=np.where(active, springs.k, 0.0),
            solve=solve,
            product=product,
            converged=residual <= max(1e-9, 100 * self.tolerance),
            relative_residual=residual,
            iterations=int(iterations),
        )


def _tuples_product(s, blocks: np.ndarray, w: np.ndarray) -> np.ndarray:
    """H_s w (..., n, 3) of one element set's Hessian blocks (m, 3a, 3a) and ``w`` (..., n, 3)."""
    p = np.asarray(s.particles, np.int64).reshape(len(s), s.arity)
    lead = w.shape[:-2]
    local = w[..., p, :].reshape(lead + (len(s), 3 * s.arity))
    t = np.einsum("mab,...mb->...ma", blocks, local).reshape(lead + (len(s) * s.arity, 3))
    out = np.zeros(w.shape)
    np.add.at(out, (..., p.ravel(), slice(None)), t)
    return out
