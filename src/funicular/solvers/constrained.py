"""Static equilibrium with rigid links: Newton on the constrained problem (KKT system).

A model with rigid links (:mod:`funicular.elements.rigid`) is in equilibrium at a
stationary point of the Lagrangian

    ℒ(x, N) = Π(x) + Σ_j N_j c_j(x),     c_j = |x_b − x_a| − L_j,

Π the total potential energy of every other element and the loads. Each Newton step
solves the saddle-point (KKT) system on the free degrees of freedom

    [ W   Jᵀ ] [ Δx ]     [ ∇Π + Jᵀ N ]
    [ J   0  ] [ ΔN ] = − [ c         ]

with W = ∇²Π + Σ N_j ∇²c_j (each link adds N (I − u uᵀ) / l, the geometric stiffness of a
member of force N) and J the constraints' Jacobian, by a sparse LU factorisation with
partial pivoting (SuperLU): the system is indefinite. The step is taken in full where it
lowers the merit ‖∇ℒ‖ / load + ‖c / L‖, else halved (at most 30 times). The iteration
starts from the form with the links as stiff springs
(:class:`~funicular.elements.rigid.PenaltyLinks`, a strain of about 1e-3 under the total
load), found by the ordinary static solver, and from their forces; it ends when the
out-of-balance force is within ``tolerance`` of the total load and every link's length is
within :data:`LENGTH_TOLERANCE` of L, relative. A link whose two ends are supported in
every direction is held by its supports: it takes no part and reports no force (its
length must be theirs).

Stability: the equilibrium is a strict minimum of Π on the links' constraint surface when
the reduced Hessian Zᵀ W Z (Z a basis of the tangent space, J Z = 0) is positive
definite. It is checked by a Cholesky factorisation of W + ρ JᵀJ (the static solver's
back ends): where that succeeds, so does the reduced one, since zᵀ(W + ρJᵀJ)z = zᵀWz for
J z = 0. Where it fails and the problem is small (at most :data:`DENSE_REDUCED` free
degrees of freedom), the reduced Hessian is formed on a null-space basis and its lowest
eigenvalue gives the verdict: a saddle, a mechanism, or a minimum after all.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ..analysis import load_scale
from ..elements import element_sets, general_sets
from ..elements.rigid import constraint_sets, link_jacobian, penalised
from ..errors import ModelError
from ..linalg import Factorizer, pivoting_lu
from ..model import Model
from ..options import NewtonOptions
from ..results import FormState, StaticReport
from ..structure import structure_of
from ._newton import Problem

__all__ = [
    "DENSE_REDUCED",
    "LENGTH_TOLERANCE",
    "ConstrainedReport",
    "solve_constrained",
]

#: A link's length is held when |l − L| ≤ this × L (or, where that is larger, 16 ε times
#: the largest coordinate: the round-off of a length computed from coordinates).
LENGTH_TOLERANCE = 1e-13
#: Free degrees of freedom up to which a failed Cholesky is followed by the dense reduced
#: Hessian's eigenvalues.
DENSE_REDUCED = 3000


class _Links:
    """Every rigid link of a model as one table, and where each set's blocks go."""

    def __init__(self, model: Model) -> None:
        others = general_sets(element_sets(model))
        self.sets = constraint_sets(others)
        self.slots = [t for t, s in enumerate(others) if getattr(s, "constraint", False)]
        self.sizes = [len(s) for s in self.sets]
        self.lengths = np.concatenate([s.lengths for s in self.sets])
        self.n = model.n_particles
        #: links whose two ends are supported in every direction: their supports hold
        #: them, they take no part in the solve and report no force
        held = model.fixed.all(axis=1)
        self.held = np.concatenate([held[s.particles].all(axis=1) for s in self.sets])

    def raw_violations(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate([s.violations(x) for s in self.sets])

    def violations(self, x: np.ndarray) -> np.ndarray:
        """l − L of each link, zero for those their supports hold."""
        return np.where(self.held, 0.0, self.raw_violations(x))

    def jacobian(self, x: np.ndarray):
        import scipy.sparse as sp

        return sp.vstack([link_jacobian(s, x, self.n) for s in self.sets]).tocsr()

    def curvature(self, structure, x: np.ndarray, forces: np.ndarray) -> np.ndarray:
        data = np.zeros(structure.nnz)
        start = 0
        for t, s, size in zip(self.slots, self.sets, self.sizes, strict=True):
            blocks = s.curvature_blocks(x, forces[start : start + size])
            data += structure.scatter_tuples(t, blocks)
            start += size
        return data


@dataclasses.dataclass(frozen=True)
class ConstrainedReport(StaticReport):
    """A :class:`~funicular.results.StaticReport` with the rigid links' results.

    Attributes
    ----------
    link_forces : tuple of float
        Each link's force (its multiplier), + tension, in the order of the model's link
        sets.
    link_error : float
        The largest |l − L| / L over the links at the answer.
    """

    link_forces: tuple = ()
    link_error: float = 0.0


class StaticParts(NamedTuple):
    """What the constrained solve takes from :mod:`funicular.solvers.static`: the result
    type, the damped Newton's ``solve`` (its stiff-spring start), the unsupported-particle
    check and the tolerance bound."""

    equilibrium: type
    solve: Callable[..., Any]
    unsupported_particles: Callable[[Model], tuple[list[int], str]]
    within_bound: Callable[[Any], Any]


def solve_constrained(
    model: Model,
    settings: NewtonOptions,
    *,
    positions: np.ndarray | None,
    factorizer: Factorizer,
    progress,
    static: StaticParts,
):
    """The equilibrium of a model with rigid links (what :func:`funicular.solve` returns
    for one): an :class:`~funicular.solvers.static.Equilibrium` whose report is a
    :class:`ConstrainedReport`. ``static``: the static solver's parts it builds on (handed
    in by :func:`funicular.solve`, which calls this one: no import circle).

    Raises
    ------
    ModelError
        A link whose two ends are supported in every direction at a distance that is not
        its length.
    """
    Equilibrium, solve, unsupported_particles, within_bound = static

    started = time.perf_counter()
    links = _Links(model)
    structure = structure_of(model)
    free = structure.free_dofs
    off = links.held & (np.abs(links.raw_violations(model.positions)) > 1e-9 * links.lengths)
    if off.any():
        j = int(np.argmax(off))
        apart = float(links.lengths[j] + links.raw_violations(model.positions)[j])
        raise ModelError(
            f"rigid link {j}: both its ends are supported in every direction, {apart:.12g} "
            f"apart, which is not its length {float(links.lengths[j]):.12g}"
        )
    problem = Problem(model, structure)
    scale = load_scale(model)
    x = np.array(model.positions if positions is None else positions, float)
    history: list[float] = []
    iterations = start_factorizations = 0

    def answer(x, forces, converged, reason, stable=False, stability="not checked"):
        energy, net, cache = problem.evaluate(x)
        jac = links.jacobian(x)
        total = net - (jac.T @ forces).reshape(-1, 3)
        residuals = np.where(model.fixed, 0.0, total)
        residual = float(np.abs(residuals).max(initial=0.0))
        error = float(np.max(np.abs(links.raw_violations(x)) / links.lengths, initial=0.0))
        converged = bool(converged) and math.isfinite(residual)
        report = ConstrainedReport(
            converged=converged,
            reason=reason,
            iterations=iterations,
            residual=residual,
            relative_residual=residual / scale,
            seconds=time.perf_counter() - started,
            backend=factorizer.backend,
            stopped_by="converged" if converged else _stopped(reason),
            history=tuple(history),
            stable=bool(stable),
            stability=stability,
            energy=float(energy),
            unsupported=tuple(falling),
            factorizations=factorizer.factorizations + start_factorizations,
            least_energy=False,
            link_forces=tuple(float(f) for f in forces),
            link_error=error,
        )
        state = FormState(x, cache[2], cache[1], np.where(model.fixed, -total, 0.0), residuals)
        return within_bound(Equilibrium(state, report))

    falling, message = unsupported_particles(model)
    nothing = np.zeros(len(links.lengths))
    if falling:
        return answer(x, nothing, False, message, stability="not checked: no equilibrium")
    if not (np.all(np.isfinite(model.external_forces)) and math.isfinite(scale)):
        return answer(x, nothing, False, f"the applied loads overflow floating point ({scale:.3g})")

    # the start: the links as stiff springs, unless a warm start already holds them
    stiffness = 1e3 * max(scale, 1e-300) / float(np.median(links.lengths))
    error0 = float(np.max(np.abs(links.violations(x)) / links.lengths, initial=0.0))
    if positions is None or error0 > 1e-6:
        soft = penalised(model, stiffness)
        start = solve(
            soft,
            warm_start=positions,
            tolerance=1e-6,
            check_stability=False,
            backend=factorizer.backend,
            max_iterations=settings.max_iterations,
            continuation=settings.continuation,
            start=settings.start if positions is None else "drawn",
            blas_threads=None,
        )
        iterations += start.iterations
        start_factorizations = start.factorizations
        x = start.positions.copy()
        forces = stiffness * links.violations(x)
    else:
        from ..elements.rigid import link_forces

        forces = link_forces(model, x)

    def merit(x, forces):
        _, net, _ = problem.evaluate(x)
        g = -net.ravel()[free] + links.jacobian(x)[:, free].T @ forces
        c = links.violations(x)
        return float(np.linalg.norm(g)) / scale + float(np.linalg.norm(c / links.lengths)), g, c

    current, g, c = merit(x, forces)
    reason = ""
    converged = False
    while True:
        rel = float(np.abs(g).max(initial=0.0)) / scale
        history.append(rel)
        if progress is not None:
            progress(iterations, rel)
        # within the tolerance, or the round-off of the coordinates where that is larger
        floor = 16 * np.finfo(float).eps * float(np.abs(x).max(initial=0.0))
        held = bool(np.all(np.abs(c) <= np.maximum(LENGTH_TOLERANCE * links.lengths, floor)))
        if math.isfinite(rel) and rel <= settings.tolerance and held:
            converged, reason = True, "converged"
            break
        if iterations >= settings.max_iterations:
            reason = f"not converged within {iterations} iterations"
            break
        step = _kkt_step(problem, links, x, forces, g, c, free)
        iterations += 1
        if step is None:
            reason = "the KKT system is singular (redundant links, or a mechanism they leave)"
            break
        dx, new_forces = step
        for halving in range(31):
            alpha = 0.5**halving
            trial = x.copy()
            trial.ravel()[free] += alpha * dx
            t_forces = forces + alpha * (new_forces - forces)
            t_merit, t_g, t_c = merit(trial, t_forces)
            if t_merit < current or (halving == 0 and t_merit <= current * (1 + 1e-12)):
                break
        else:
            reason = "no step lowers the residual any more (stalled)"
            break
        x, forces, current, g, c = trial, t_forces, t_merit, t_g, t_c
    if not converged:
        return answer(x, forces, False, reason)
    if not settings.check_stability:
        return answer(x, forces, True, "converged")
    stable, stability = _stability(problem, links, x, forces, free, factorizer, scale)
    return answer(x, forces, True, "converged", stable, stability)


def _stopped(reason: str) -> str:
    if reason.startswith("no equilibrium") or reason.startswith("the applied loads"):
        return "no_equilibrium"
    if reason.startswith("not converged within"):
        return "max_iterations"
    return "stalled"


def _lagrangian_hessian(problem: Problem, links: _Links, x: np.ndarray, forces: np.ndarray):
    _, _, cache = problem.evaluate(x)
    structure = problem.structure
    data = problem.hessian(cache, "exact") + links.curvature(structure, x, forces)
    return structure.matrix(data)


def _kkt_step(problem, links, x, forces, g, c, free):
    """(Δx on the free dofs, the new forces) of one Newton step, or None (singular)."""
    import scipy.sparse as sp

    w = _lagrangian_hessian(problem, links, x, forces)
    jac = links.jacobian(x)[:, free]
    held = sp.diags(-links.held.astype(float))  # a held link's row: N = 0
    kkt = sp.bmat([[w, jac.T], [jac, held]], format="csc")
    rhs = np.concatenate([-(g - jac.T @ forces), -c])
    with np.errstate(all="ignore"):
        solve = pivoting_lu(kkt, 0.0)
        if solve is None:
            return None
        solution = solve(rhs)
    if not np.all(np.isfinite(solution)):
        return None
    nf = len(free)
    return solution[:nf], solution[nf:]


def _stability(problem, links, x, forces, free, factorizer, scale):
    """The verdict on the reduced Hessian (see the module's docstring)."""
    w = _lagrangian_hessian(problem, links, x, forces)
    jac = links.jacobian(x)[:, free].tocsr()
    diagonal = float(np.abs(w.diagonal()).max(initial=0.0))
    rho = 1e4 * max(diagonal, scale / float(np.median(links.lengths)), 1e-300)
    augmented = (w + rho * (jac.T @ jac)).tocsr()
    augmented.sort_indices()
    if factorizer.factor(augmented).positive_definite:
        return True, (
            "verified: the Hessian of the Lagrangian is positive definite on the links' "
            "tangent space (a strict minimum under the links)"
        )
    if len(free) > DENSE_REDUCED:
        return False, "not verified: W + ρ JᵀJ is not positive definite"
    import scipy.linalg as sla

    basis = sla.null_space(jac.toarray())
    if basis.shape[1] == 0:
        return True, "verified: the links leave no motion (the form is held by them alone)"
    reduced = basis.T @ (w @ basis)
    values = np.linalg.eigvalsh(0.5 * (reduced + reduced.T))
    lowest = float(values[0])
    if lowest < -1e-9 * max(diagonal, 1e-300):
        return False, f"a saddle: the reduced Hessian has a negative eigenvalue {lowest:.3g}"
    if lowest <= 1e-9 * max(diagonal, 1e-300):
        return False, (
            f"not verified: the reduced Hessian is singular (lowest eigenvalue {lowest:.3g}): "
            "a mechanism the links leave makes the minimum neutral"
        )
    return True, (
        f"verified: the reduced Hessian is positive definite (lowest eigenvalue {lowest:.3g})"
    )
