"""Static equilibrium: damped Newton on the total potential energy.

The total potential energy of the network is

    Π(x) = Σ_s ½ k_s (l_s - L_s)²  −  Σ_i f_i · x_i ,     f_i = m_i g + P_i

(only springs that carry force contribute: slack cables and struts drop out).
Its stationary points are the equilibria; its minima the stable ones.

Each iteration solves the Levenberg–Marquardt system

    (H + λ I) Δx = −∇Π

on the free degrees of freedom (supports remove theirs, per axis). With
λ = m / h² this is one step of implicit Euler with time step h (Baraff &
Witkin's "large steps"), so λ → 0 is Newton and large λ is a short, heavily
damped dynamic step — which is what takes a flat net from its drawn start
to its hanging form. λ adapts to the ratio of actual to predicted energy
decrease (Nielsen's rule); rejected steps raise it.

Hessian treatment: H is the exact Hessian (tension springs' geometric
stiffness included) whenever H + λI is positive definite — that gives
Newton's quadratic convergence at a stable equilibrium. When it is not (a
compressed spring's negative geometric stiffness outweighs the rest), the
iteration uses the positive semi-definite variant that keeps only
max(N, 0) / l of the geometric stiffness, a descent direction in every case.

Convergence is declared when the largest out-of-balance force on any free
degree of freedom is at most ``tolerance`` × the total applied load
Σ|m_i g + P_i|. At the end the exact Hessian is factorised once more: a
successful Cholesky proves a strict local minimum (a stable equilibrium).
At a saddle the solver steps along the direction of negative curvature and
goes on, so the answer is never a saddle it could see.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from ..analysis import load_scale
from ..assembly import (
    Springs,
    particles_spring_forces,
    springs_axial_forces,
    springs_of,
    springs_tangent_blocks3,
    springs_vectors,
)
from ..linalg import Factorizer, blas_limit
from ..model import Model
from ..structure import BlockScatter, Structure, build_structure

__all__ = ["Equilibrium", "solve", "unsupported_particles"]

_EPS = np.finfo(float).eps


class Equilibrium(NamedTuple):
    """What :func:`solve` returns.

    Attributes
    ----------
    positions : (n, 3) float
        The equilibrium (hanging) form.
    forces : (m,) float
        Axial spring forces, + tension, − compression, 0 slack.
    lengths : (m,) float
        Spring lengths at equilibrium.
    reactions : (n, 3) float
        Support reactions per restrained axis (zero on free axes).
    residuals : (n, 3) float
        Out-of-balance forces on free axes (zero on restrained ones).
    converged : bool
    iterations : int
        Newton iterations taken (factorisations may be more: rejected steps).
    residual : float
        Largest out-of-balance force on any free dof.
    relative_residual : float
        ``residual`` / total applied load.
    history : tuple of float
        Relative residual at the start of each iteration, and at the end of each
        stage. With stiffness continuation the first stages are the softened
        model's residuals; the jump where a stage hands over to a stiffer one is
        the stiffer springs feeling the stretch of the softer ones.
    reason : str
        Why the iteration stopped, in words.
    stable : bool
        True when a Cholesky factorisation of the exact Hessian succeeded at
        the answer: a verified strict minimum of the energy.
    stability : str
        How stability was checked, in words.
    energy : float
        Total potential energy at the answer.
    roundoff_limited : bool
        True when floating-point round-off in the spring forces is of the
        order of the residual, so the tolerance could not be reached.
    unsupported : tuple of int
        Particles found to have no equilibrium (they fall), if any.
    factorizations : int
    seconds : float
        Wall time of the solve.
    backend : str
        Linear solver back end used.
    """

    positions: np.ndarray
    forces: np.ndarray
    lengths: np.ndarray
    reactions: np.ndarray
    residuals: np.ndarray
    converged: bool
    iterations: int
    residual: float
    relative_residual: float
    history: tuple
    reason: str
    stable: bool
    stability: str
    energy: float
    roundoff_limited: bool
    unsupported: tuple
    factorizations: int
    seconds: float
    backend: str


def unsupported_particles(model: Model) -> tuple[list[int], str]:
    """Particles that cannot be in equilibrium because nothing holds them.

    A connected part of the network (through springs) that is restrained on
    no particle along an axis, yet carries a net load along it, falls forever.

    Returns
    -------
    particles : list of int
        The particles of such parts (sorted), empty if none.
    message : str
        A sentence naming the parts, empty if none.
    """
    n = model.n_particles
    if n == 0:
        return [], ""
    ends = model.springs_ends
    graph = sp.coo_matrix((np.ones(len(ends)), (ends[:, 0], ends[:, 1])), shape=(n, n))
    n_parts, labels = csgraph.connected_components(graph, directed=False)
    forces = model.external_forces
    scale = load_scale(model)
    restrained = np.zeros((n_parts, 3), bool)
    np.logical_or.at(restrained, labels, model.fixed)
    net = np.zeros((n_parts, 3))
    np.add.at(net, labels, forces)
    falls = (~restrained) & (np.abs(net) > 1e-12 * scale)
    bad_parts = np.flatnonzero(falls.any(axis=1))
    if bad_parts.size == 0:
        return [], ""
    particles = np.flatnonzero(np.isin(labels, bad_parts)).tolist()
    words = []
    for part in bad_parts[:5]:
        members = np.flatnonzero(labels == part)
        axes = "".join("xyz"[a] for a in range(3) if falls[part, a])
        listed = ", ".join(str(i) for i in members[:8]) + (", …" if len(members) > 8 else "")
        words.append(
            f"{len(members)} particle{'s' if len(members) != 1 else ''} ({listed}) "
            f"restrained in no {'/'.join(axes)} direction under a net load "
            f"{np.round(net[part], 6).tolist()}"
        )
    more = f" and {bad_parts.size - 5} more parts" if bad_parts.size > 5 else ""
    return particles, "no equilibrium: " + "; ".join(words) + more + " — they fall forever"


class _Problem:
    """Energy, gradient and Hessian of one model over its free dofs."""

    def __init__(
        self,
        model: Model,
        structure: Structure,
        stiffness_factor: float = 1.0,
        scatter: BlockScatter | None = None,
    ) -> None:
        self.model = model
        self.structure = structure
        self.scatter = BlockScatter(structure) if scatter is None else scatter
        springs = springs_of(model)
        if stiffness_factor != 1.0:
            springs = springs._replace(k=springs.k * stiffness_factor)
        self.springs: Springs = springs
        self.external = model.external_forces
        self.free = structure.free_dofs
        self.n = model.n_particles

    def evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray, tuple]:
        d, lengths = springs_vectors(x, self.springs.ends)
        forces, active = springs_axial_forces(lengths, self.springs)
        e = lengths - self.springs.rest_lengths
        energy = 0.5 * float(np.sum(np.where(active, self.springs.k * e * e, 0.0)))
        energy -= float(np.sum(self.external.ravel()[self.free] * x.ravel()[self.free]))
        net = particles_spring_forces(self.n, self.springs.ends, d, lengths, forces) + self.external
        return energy, net, (d, lengths, forces, active)

    def hessian(self, cache: tuple, treatment: str, forces: np.ndarray | None = None) -> np.ndarray:
        """Tangent stiffness data; ``forces`` replaces N in the geometric stiffness if given."""
        d, lengths, actual, active = cache
        forces = actual if forces is None else forces
        blocks = springs_tangent_blocks3(
            d, lengths, forces, active, self.springs, treatment=treatment
        )
        return self.scatter.data(blocks)

    def noise(self, x: np.ndarray, cache: tuple) -> float:
        """Round-off floor of the out-of-balance force on the worst dof.

        A coordinate is stored to about ε·|x|, so a length carries an error of that
        size and a force k (l − L) one of k·ε·|x|; the springs meeting at a particle
        add theirs like independent errors (root of the sum of squares).
        """
        d, lengths, forces, active = cache
        ends = self.springs.ends
        size = np.maximum(np.abs(x[ends[:, 0]]).max(axis=1), np.abs(x[ends[:, 1]]).max(axis=1))
        size = np.maximum(size, lengths)
        per_spring = _EPS * (np.abs(forces) + np.where(active, self.springs.k, 0.0) * size)
        squares = np.bincount(ends.ravel(), weights=np.repeat(per_spring**2, 2), minlength=self.n)
        squares += (_EPS * np.linalg.norm(self.external, axis=1)) ** 2
        return float(np.sqrt(squares.max(initial=0.0)))


def solve(
    model: Model,
    *,
    tolerance: float = 1e-9,
    max_iterations: int = 500,
    positions: np.ndarray | None = None,
    structure: Structure | None = None,
    backend: str | None = None,
    progress: Callable[[int, float], None] | None = None,
    check_stability: bool = True,
    continuation: bool = True,
    blas_threads: int | None = 1,
    factor_threads: int | None = None,
) -> Equilibrium:
    """Find the static equilibrium (the hanging form) of ``model``.

    Parameters
    ----------
    model : Model
    tolerance : float
        Relative residual to reach: largest out-of-balance force over the
        total applied load (default 1e-9).
    max_iterations : int
        Bound on Newton iterations, all stages together (default 500). The
        solver never runs longer.
    positions : (n, 3) float, optional
        Start (default: the model's drawn positions).
    structure : Structure, optional
        Reuse a structure built for this topology.
    backend : {"pardiso", "cholmod", "superlu"}, optional
        Linear solver back end (default: the best available).
    progress : callable(iteration, relative_residual), optional
        Called once per iteration.
    check_stability : bool
        Factorise the exact Hessian at the answer and escape saddles (default True).
    continuation : bool
        For stiff springs, first find the form with softer ones — soft enough
        that an estimate of the largest spring force (twice the total load over
        the springs meeting the supports) stretches them by 50 % — then stiffen:
        the next stage brings the largest strain down to about 5 %, each later
        one stiffens 100×, each starting from the last form (default True).
        Skipped when the start is already near equilibrium. Softening every
        spring by c is the same as multiplying every load by 1/c, so this is
        load stepping in reverse; the last stage is the model itself, solved to
        ``tolerance``.
    blas_threads : int or None
        Threads for NumPy's and SciPy's BLAS pools during the solve (default 1: on a
        small machine their pools and CHOLMOD's fight over the cores); None leaves
        every pool alone.
    factor_threads : int or None
        Threads for the BLAS that the sparse factorisation links (default: every
        core; with NumPy held to one thread nothing competes with it).

    Returns
    -------
    Equilibrium
        A model whose springs are all force-density springs is linear: it is solved
        by one factorisation of the q-weighted Laplacian
        (:mod:`funicular.solvers.force_density`), whatever the start, and the report
        says so.

    Examples
    --------
    A mass hung by three springs (the paper's Fig. 1 family):

    >>> from funicular import Model, solve
    >>> m = Model()
    >>> a = m.add_particle([0, 0, 0], fixed=True)
    >>> b = m.add_particle([1, 0, 0])
    >>> c = m.add_particle([2, 0, 0], mass=3.0)
    >>> d = m.add_particle([3, 0, 0], fixed=True)
    >>> for i, j in [(a, b), (b, c), (c, d)]:
    ...     _ = m.add_spring(i, j, stiffness=1e3)
    >>> r = solve(m)
    >>> r.converged, r.stable, r.relative_residual < 1e-9
    (True, True, True)
    """
    cores = factor_threads if factor_threads is not None else (os.cpu_count() or 1)
    if model.is_force_density:  # linear: one factorisation, no start, no iteration
        from .force_density import solve_force_density_model

        with blas_limit(blas_threads, cores):
            return solve_force_density_model(model, backend=backend)
    with blas_limit(blas_threads, cores):
        return _solve(
            model,
            tolerance=tolerance,
            max_iterations=max_iterations,
            positions=positions,
            structure=structure,
            backend=backend,
            progress=progress,
            check_stability=check_stability,
            continuation=continuation,
        )


def _solve(
    model: Model,
    *,
    tolerance: float,
    max_iterations: int,
    positions: np.ndarray | None,
    structure: Structure | None,
    backend: str | None,
    progress: Callable[[int, float], None] | None,
    check_stability: bool,
    continuation: bool,
) -> Equilibrium:
    started = time.perf_counter()
    if not (isinstance(tolerance, (int, float)) and tolerance > 0 and math.isfinite(tolerance)):
        raise ValueError(f"tolerance must be a positive number, got {tolerance!r}")
    if int(max_iterations) < 0:
        raise ValueError(f"max_iterations must be >= 0, got {max_iterations!r}")
    if structure is None or not structure.matches(model.springs_ends, model.fixed):
        structure = build_structure(model.springs_ends, model.fixed)
    factorizer = Factorizer(backend)
    problem = _Problem(model, structure)
    x = np.array(model.positions if positions is None else positions, dtype=float, copy=True)
    if x.shape != model.positions.shape:
        raise ValueError(f"positions must have shape {model.positions.shape}, got {x.shape}")
    scale = load_scale(model)
    history: list[float] = []
    iterations = 0

    def finish(
        converged, reason, stable=False, stability="not checked", unsupported=(), roundoff=False
    ):
        energy, net, cache = problem.evaluate(x)
        residuals = np.where(model.fixed, 0.0, net)
        residual = float(np.abs(residuals).max(initial=0.0))
        return Equilibrium(
            positions=x,
            forces=cache[2],
            lengths=cache[1],
            reactions=np.where(model.fixed, -net, 0.0),
            residuals=residuals,
            converged=bool(converged),
            iterations=int(iterations),
            residual=residual,
            relative_residual=residual / scale,
            history=tuple(history),
            reason=reason,
            stable=bool(stable),
            stability=stability,
            energy=float(energy),
            roundoff_limited=bool(roundoff),
            unsupported=tuple(unsupported),
            factorizations=factorizer.factorizations,
            seconds=time.perf_counter() - started,
            backend=factorizer.backend,
        )

    falling, message = unsupported_particles(model)
    if falling:
        return finish(False, message, stability="not checked: no equilibrium", unsupported=falling)
    if structure.n_free == 0:
        history.append(0.0)
        return finish(True, "converged", True, "no free degrees of freedom")

    budget = _Budget(max_iterations)
    # a start already near equilibrium (a found form read back, a re-solve) is refined
    # directly, Newton first; a drawn start far from it goes through the stages
    _, net0, _ = problem.evaluate(x)
    start_residual = float(np.abs(net0.ravel()[structure.free_dofs]).max(initial=0.0))
    warm, hint = start_residual <= 1e-2 * _largest_load(problem), None
    if continuation and positions is None and not warm:
        factor = _first_stage(problem)
        for _stage in range(12):
            if factor >= 0.3:
                break
            stage = _Problem(model, structure, factor, problem.scatter)
            # each stage to 1 % of the largest particle load (not of the total load, which
            # for a big net would let a stage stop before it started)
            stage_tolerance = 1e-2 * _largest_load(stage) / scale
            out = _newton(
                stage,
                x,
                stage_tolerance,
                budget,
                factorizer,
                progress,
                history,
                warm=warm,
                hint=hint,
            )
            if out.status == "diverged":
                break  # let the real problem report it
            x, warm, hint = out.x, True, out.cache[2]
            elastic = stage.springs.rest_lengths > 0  # force-density springs have no strain
            scale_k = stage.springs.k[elastic] * stage.springs.rest_lengths[elastic]
            strain = float(np.max(np.abs(hint[elastic]) / scale_k, initial=0.0))
            # stiffen so that the largest strain drops to ~5 %, then 100x per stage
            factor *= max(100.0, strain / 0.05)
    escapes = 0
    while True:
        out = _newton(
            problem, x, tolerance, budget, factorizer, progress, history, warm=warm, hint=hint
        )
        hint = None
        x = out.x
        iterations = budget.iterations
        if out.status != "converged":
            stable, stability = False, "not checked"
            if out.roundoff and check_stability:  # an equilibrium to working precision
                stable, stability, _ = _stability(problem, out.cache, factorizer)
            return finish(
                False,
                out.reason,
                stable,
                stability,
                unsupported=out.unsupported,
                roundoff=out.roundoff,
            )
        if not check_stability:
            return finish(True, "converged")
        stable, stability, direction = _stability(problem, out.cache, factorizer)
        if stable or direction is None or escapes >= 3:
            return finish(True, "converged", stable, stability)
        escapes += 1  # a saddle: step along the negative curvature and carry on
        x = _escape(problem, x, out.energy, direction)


class _Budget:
    """Iteration bound shared by all stages of one solve."""

    def __init__(self, max_iterations: int) -> None:
        self.max_iterations = int(max_iterations)
        self.iterations = 0

    @property
    def spent(self) -> bool:
        return self.iterations >= self.max_iterations


class _Outcome(NamedTuple):
    status: str  # converged | max_iterations | stalled | diverged
    x: np.ndarray
    energy: float
    cache: tuple
    reason: str
    roundoff: bool
    unsupported: tuple


def _largest_load(problem: _Problem) -> float:
    return float(np.linalg.norm(problem.external, axis=1).max(initial=0.0))


def _first_stage(problem: _Problem) -> float:
    """Stiffness factor of the first continuation stage (>= 0.3 means no stages).

    The largest spring force is estimated as twice the total load shared by the
    springs that meet the supports; the first stage softens the springs until that
    force stretches them by 50 %.
    """
    springs = problem.springs
    if len(springs.k) == 0:
        return 1.0
    weight = float(np.linalg.norm(problem.external, axis=1).sum())
    if weight == 0:
        return 1.0
    fixed = problem.model.fixed.any(axis=1)
    at_supports = int(np.sum(fixed[springs.ends].any(axis=1)))
    force = 2.0 * weight / max(at_supports, 1)
    stiffness = float(np.median(springs.k * springs.rest_lengths))
    return min(1.0, 2.0 * force / stiffness)


def _newton(
    problem: _Problem,
    x: np.ndarray,
    tolerance: float,
    budget: _Budget,
    factorizer: Factorizer,
    progress: Callable[[int, float], None] | None,
    history: list[float],
    warm: bool = False,
    hint: np.ndarray | None = None,
) -> _Outcome:
    """Levenberg–Marquardt-damped Newton iterations until ``tolerance`` or the budget.

    The geometric stiffness uses the spring forces of the *linearised* previous
    step (a mixed, force-and-displacement linearisation) rather than k (l − L)
    recomputed at the new positions: with stiff springs a small error in length
    makes the recomputed force, and so the geometric stiffness, far too large,
    which shrinks Newton's steps along the net's soft (inextensional) modes.
    Both agree at equilibrium, so quadratic convergence is kept. ``hint`` seeds
    those forces (e.g. with the physical forces of a previous continuation stage).
    """
    structure = problem.structure
    free = problem.free
    scale = load_scale(problem.model)
    x = x.copy()
    energy, net, cache = problem.evaluate(x)
    g = -net.ravel()[free]  # energy gradient on the free dofs
    springs = problem.springs
    k_scale = float(np.median(springs.k)) if len(springs.k) else 1.0
    length_scale = float(np.median(springs.rest_lengths)) if len(springs.k) else 1.0
    f_max = float(np.abs(problem.external).max(initial=0.0)) or k_scale * length_scale
    # a cold start takes its first step ~ one rest length under the largest load;
    # a warm start (near an equilibrium) tries Newton's full step first
    lam_floor = 1e-14 * k_scale
    lam = lam_floor if warm else f_max / length_scale
    nu = 2.0
    extent = float(np.ptp(x, axis=0).max(initial=0.0)) + length_scale
    start = x.copy()
    n_hat = cache[2] if hint is None else np.asarray(hint, float)
    previous = np.inf
    exact_ok = True
    work_scale = float(np.abs(problem.external.ravel()[free] * x.ravel()[free]).sum())

    def outcome(status, reason="", roundoff=False, unsupported=()):
        return _Outcome(status, x, energy, cache, reason, roundoff, tuple(unsupported))

    def stopped(default: str) -> _Outcome:
        noise = problem.noise(x, cache)
        if residual <= 100 * noise:
            why = (
                f"round-off limits the residual: {residual:.3g} against a floor of about "
                f"{noise:.3g} (the tolerance asks {tolerance * scale:.3g})"
            )
            return outcome("stalled", why, roundoff=True)
        return outcome("max_iterations" if budget.spent else "stalled", default)

    while True:
        residual = float(np.abs(g).max(initial=0.0))
        rel = residual / scale
        history.append(rel)
        if progress is not None:
            progress(budget.iterations, rel)
        if rel <= tolerance:
            return outcome("converged", "converged")
        if residual > 0.5 * previous and residual <= problem.noise(x, cache):
            return stopped("round-off reached")  # at the floor and no longer improving
        previous = residual
        if budget.spent:
            return stopped(f"not converged within {budget.iterations} iterations")
        # round-off of the energy: each spring's ½k e² is off by about |N|·ε·|x|
        energy_floor = 10 * _EPS * float(np.sum(np.abs(cache[2]) * (np.abs(x).max() + cache[1])))
        # exact Hessian when it is definite (Newton); the "pd" variant otherwise. Without
        # compression the two are the same; after a failure try "pd" first until near the end
        compressed = bool(np.any(n_hat < 0))
        try_exact = not compressed or exact_ok or rel < 1e-3 or budget.iterations % 4 == 0
        h_exact = problem.hessian(cache, "exact", n_hat) if try_exact else None
        h_pd = None if compressed else h_exact
        accepted = False
        for attempt in range(60):
            fac = None
            # once the exact Hessian has failed in this iteration, the retries at larger
            # damping use the "pd" one: a second failure would cost a factorisation each
            if h_exact is not None and (attempt == 0 or exact_ok):
                used = h_exact
                fac = factorizer.factor(structure.matrix(_shifted(structure, h_exact, lam)))
                exact_ok = fac.positive_definite
            if fac is None or not fac.positive_definite:
                if h_pd is None:
                    h_pd = problem.hessian(cache, "pd", n_hat)
                if h_pd is not h_exact or fac is None:
                    used = h_pd
                    fac = factorizer.factor(structure.matrix(_shifted(structure, h_pd, lam)))
                if not fac.positive_definite:
                    lam = max(lam * nu, lam_floor, 1e-8 * k_scale)
                    nu *= 2
                    continue
            step = -fac.solve(g)
            if not np.all(np.isfinite(step)):
                lam = max(lam * nu, lam_floor, 1e-8 * k_scale)
                nu *= 2
                continue
            trial = x.copy()
            trial.ravel()[free] += step
            t_energy, t_net, t_cache = problem.evaluate(trial)
            t_g = -t_net.ravel()[free]
            predicted = -float(g @ step + 0.5 * step @ (structure.matrix(used) @ step))
            actual = energy - t_energy
            noise = 1e3 * _EPS * (abs(energy) + abs(t_energy) + work_scale) + energy_floor
            t_residual = float(np.abs(t_g).max(initial=0.0))
            good = actual > 0 and predicted > 0
            backtracked = 0.0
            if not good and abs(actual) <= noise and t_residual < residual:
                good, actual = True, predicted  # below energy round-off: judge by the residual
            if not good and predicted > 0:
                # the direction descends but the step is too long for the quadratic model:
                # backtrack along it (no new factorisation) before damping harder
                slope = -float(g @ step)
                for alpha in (0.5, 0.25, 0.125):
                    trial = x.copy()
                    trial.ravel()[free] += alpha * step
                    t_energy, t_net, t_cache = problem.evaluate(trial)
                    if energy - t_energy >= 1e-4 * alpha * slope:
                        t_g = -t_net.ravel()[free]
                        good, step, backtracked = True, alpha * step, alpha
                        break
            if good and np.isfinite(t_energy):
                if backtracked:
                    # the quadratic model was too optimistic by about 1/alpha: damp that
                    # much more next time (not less, as the ratio rule would for alpha = 1)
                    lam = max(lam / backtracked, lam_floor)
                else:
                    rho = actual / predicted if predicted > 0 else 1.0
                    lam *= max(0.1, 1 - (2 * rho - 1) ** 3)
                    if lam < lam_floor:
                        lam = 0.0
                nu = 2.0
                n_hat = _linearised_forces(problem, x, cache, step, free)
                x, energy, net, cache, g = trial, t_energy, t_net, t_cache, t_g
                accepted = True
                break
            lam = max(lam * nu, lam_floor, 1e-3 * f_max / length_scale)
            nu = min(nu * 2, 1e6)
        budget.iterations += 1
        if not accepted:
            return stopped("no step decreases the energy any more (stalled)")
        if float(np.abs(x).max(initial=0.0)) > 1e8 * extent:
            far = np.argsort(-np.linalg.norm(x - start, axis=1))[:8].tolist()
            why = (
                "diverged: the form runs away (a mechanism with no equilibrium?); "
                f"particles moving furthest: {far}"
            )
            return outcome("diverged", why, unsupported=far)


def _linearised_forces(
    problem: _Problem, x: np.ndarray, cache: tuple, step: np.ndarray, free: np.ndarray
) -> np.ndarray:
    """Spring forces k (l + u·Δ − L) predicted by the linearisation of the step just taken."""
    d, lengths, _, _ = cache
    delta = np.zeros(x.size)
    delta[free] = step
    delta = delta.reshape(-1, 3)
    ends = problem.springs.ends
    u = d / np.maximum(lengths, 1e-300)[:, None]
    dl = np.einsum("ij,ij->i", u, delta[ends[:, 1]] - delta[ends[:, 0]])
    return springs_axial_forces(lengths + dl, problem.springs)[0]


def _shifted(structure: Structure, data: np.ndarray, lam: float) -> np.ndarray:
    """CSR data of H + λ I from that of H."""
    out = data.copy()
    out[structure.diagonal_slots] += lam
    return out


def _stability(problem: _Problem, cache: tuple, factorizer: Factorizer):
    """Cholesky of the exact Hessian; on failure the lowest-curvature direction."""
    structure = problem.structure
    h = structure.matrix(problem.hessian(cache, "exact"))
    if factorizer.factor(h).positive_definite:
        return (
            True,
            "verified: the exact Hessian is positive definite (a strict energy minimum)",
            None,
        )
    try:
        values, vectors = spla.eigsh(h.tocsc(), k=1, which="SA", tol=1e-8, maxiter=20 * h.shape[0])
        lowest, direction = float(values[0]), vectors[:, 0]
    except Exception:  # eigsh did not converge: report, do not hang
        return False, "not verified: the exact Hessian is not positive definite", None
    diag_scale = float(np.abs(h.diagonal()).max(initial=1.0))
    if lowest < -1e-9 * diag_scale:
        return False, f"a saddle: the Hessian has a negative eigenvalue {lowest:.3g}", direction
    return (
        False,
        f"not verified: the Hessian is singular (lowest eigenvalue {lowest:.3g}): "
        "a mechanism or a free rigid motion makes the minimum neutral",
        None,
    )


def _escape(problem: _Problem, x: np.ndarray, energy: float, direction: np.ndarray) -> np.ndarray:
    """Move off a saddle along ``direction`` to the lower of the two sides."""
    free = problem.free
    length_scale = float(np.median(problem.springs.rest_lengths))
    unit = direction / np.abs(direction).max()
    best, best_energy = x, energy
    for sign in (1.0, -1.0):
        for amplitude in (0.1, 0.01, 0.001):
            trial = x.copy()
            trial.ravel()[free] += sign * amplitude * length_scale * unit
            t_energy = problem.evaluate(trial)[0]
            if t_energy < best_energy:
                best, best_energy = trial, t_energy
    return best
