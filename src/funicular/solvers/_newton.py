"""Damped Newton iterations on one model's energy, as a loop of named steps.

:class:`Problem` evaluates the total potential energy, its gradient and its
tangent stiffness over the free degrees of freedom; :func:`damped_newton` runs
Levenberg–Marquardt-damped Newton iterations on it until a tolerance or an
iteration budget. One iteration is

1. the convergence test (:meth:`DampedNewton.stop`),
2. the choice of stiffness — exact or positive semi-definite (:meth:`DampedNewton.hessians`),
3. the damped factorisation (:meth:`DampedNewton.factor`),
4. the trial step and its energy test (:meth:`DampedNewton.trial`),
5. a backtrack along a descending step that overshoots (:meth:`DampedNewton.backtrack`),
6. the damping update — accept (:meth:`DampedNewton.accept`) or damp harder
   (:meth:`DampedNewton.reject`),
7. the runaway test (:meth:`DampedNewton.runaway`).

The static solver (:mod:`funicular.solvers.static`) strings these runs together
into stiffness stages and the stability check.
"""

from __future__ import annotations

import math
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
from ..elements import axial_part, element_sets, general_sets
from ..linalg import Factorization, Factorizer
from ..model import Model
from ..structure import BlockScatter, Structure

__all__ = [
    "Budget",
    "DampedNewton",
    "Evaluation",
    "NewtonRun",
    "Outcome",
    "Problem",
    "damped_newton",
    "largest_load",
]

_EPS = np.finfo(float).eps
#: Free degrees of freedom from which the iterations still far from the answer (relative
#: residual above :data:`ROUGH_ABOVE`) factorise in single precision where the back end
#: can (PARDISO): a damped step there need not be exact to 1e-15, the factorisation is
#: smaller and faster, and the last iterations (and the stability check) are double, so
#: the answer is the double one. Below it, every factorisation is double, and small nets
#: repeat their iterations to the last bit.
ROUGH_FROM = 100_000
#: Relative residual above which a large net's iteration factorises in single precision.
ROUGH_ABOVE = 1e-4


class Evaluation(NamedTuple):
    """What :meth:`Problem.evaluate` found at ``x``: the spring table's vectors (m, 3),
    lengths, axial forces and active mask, and the positions (for the other sets)."""

    vectors: np.ndarray
    lengths: np.ndarray
    forces: np.ndarray
    active: np.ndarray
    x: np.ndarray


class Problem:
    """Energy, gradient and Hessian of one model over its free dofs: the sum over the
    model's element sets (:func:`funicular.elements.element_sets`).

    The two-particle axial sets are evaluated together as one spring table by the spring
    kernels (:mod:`funicular.assembly`) and scattered by :class:`BlockScatter`; every
    other set through its protocol (energy, forces, Hessian blocks over its particle
    tuples, scattered into the structure's slots for them). ``stiffness_factor`` scales
    every set's stiffness (a continuation stage); ``scatter`` reuses the block scatter of
    another problem on the same structure.
    """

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
        sets = element_sets(model)
        springs = axial_part(sets, model.n_springs)
        others = general_sets(sets)
        if stiffness_factor != 1.0:
            springs = springs._replace(k=springs.k * stiffness_factor)
            others = tuple(s.scaled(stiffness_factor) for s in others)
        self.springs: Springs = springs
        self.others = others
        #: whether every set beyond the spring table has a convex energy (an exact Hessian
        #: that may be indefinite otherwise, as with compressed springs)
        self.others_convex = all(s.convex for s in others)
        if len(structure.tuple_slots) != len(others):
            raise ValueError(
                f"the structure has slots for {len(structure.tuple_slots)} further element "
                f"sets, the model has {len(others)}: build it with structure_of(model)"
            )
        self.external = model.external_forces
        self.free = structure.free_dofs
        self.n = model.n_particles
        ends = springs.ends.ravel()
        self._k_max = float(np.max(springs.k, initial=0.0))
        self._degree_max = int(np.bincount(ends, minlength=1).max(initial=0)) if len(ends) else 0
        self._load_max = largest_load(self)

    def evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray, Evaluation]:
        """Energy, net force per particle (n, 3) and the :class:`Evaluation` at ``x``."""
        d, lengths = springs_vectors(x, self.springs.ends)
        forces, active = springs_axial_forces(lengths, self.springs)
        e = lengths - self.springs.rest_lengths
        energy = 0.5 * float(np.sum(np.where(active, self.springs.k * e * e, 0.0)))
        for s in self.others:
            energy += float(s.energy(x))
        energy -= float(np.sum(self.external.ravel()[self.free] * x.ravel()[self.free]))
        net = particles_spring_forces(self.n, self.springs.ends, d, lengths, forces) + self.external
        for s in self.others:
            net = net + s.forces(x)
        return energy, net, Evaluation(d, lengths, forces, active, x)

    def hessian(self, cache: tuple, treatment: str, forces: np.ndarray | None = None) -> np.ndarray:
        """Tangent stiffness data; ``forces`` replaces N in the geometric stiffness if given."""
        d, lengths, actual, active, x = cache
        forces = actual if forces is None else forces
        blocks = springs_tangent_blocks3(
            d, lengths, forces, active, self.springs, treatment=treatment
        )
        data = self.scatter.data(blocks)
        for t, s in enumerate(self.others):
            data += self.structure.scatter_tuples(t, s.hessian_blocks(x, treatment))
        return data

    def noise(self, x: np.ndarray, cache: tuple) -> float:
        """Round-off floor of the out-of-balance force on the worst dof.

        A coordinate is stored to about ε·|x|, so a length carries an error of that
        size and a force k (l − L) one of k·ε·|x|; the springs meeting at a particle
        add theirs like independent errors (root of the sum of squares).
        """
        d, lengths, forces, active, _ = cache
        ends = self.springs.ends
        size = np.maximum(np.abs(x[ends[:, 0]]).max(axis=1), np.abs(x[ends[:, 1]]).max(axis=1))
        size = np.maximum(size, lengths)
        per_spring = _EPS * (np.abs(forces) + np.where(active, self.springs.k, 0.0) * size)
        squares = np.bincount(ends.ravel(), weights=np.repeat(per_spring**2, 2), minlength=self.n)
        squares = squares.astype(float)  # no springs: bincount's integer zeros
        squares += (_EPS * np.linalg.norm(self.external, axis=1)) ** 2
        return float(np.sqrt(squares.max(initial=0.0)))

    def noise_bound(self, x: np.ndarray, cache: tuple) -> float:
        """An upper bound on :meth:`noise` from a few maxima, without its per-spring sums.

        Every spring's share is at most ε (max |N| + max k · max(|x|, l)), a particle has
        at most the largest degree of them, and its load is at most the largest load: a
        residual above this bound is above the floor, and :meth:`noise` need not run.
        """
        _, lengths, forces, _, _ = cache
        size = max(float(np.abs(x).max(initial=0.0)), float(np.max(lengths, initial=0.0)))
        per_spring = _EPS * (float(np.abs(forces).max(initial=0.0)) + self._k_max * size)
        squares = self._degree_max * per_spring**2 + (_EPS * self._load_max) ** 2
        return (1.0 + 1e-9) * math.sqrt(squares)


class Budget:
    """Iteration bound shared by all stages of one solve."""

    def __init__(self, max_iterations: int) -> None:
        self.max_iterations = int(max_iterations)
        self.iterations = 0

    @property
    def spent(self) -> bool:
        return self.iterations >= self.max_iterations


class NewtonRun(NamedTuple):
    """What every damped Newton run of one solve shares, passed down as one.

    ``tolerance`` is the relative residual to reach (a continuation stage replaces it
    with its own), ``budget`` the iterations left to all runs, ``progress`` the
    per-iteration callback and ``history`` the list each iteration's relative residual
    joins.
    """

    tolerance: float
    budget: Budget
    factorizer: Factorizer
    progress: Callable[[int, float], None] | None
    history: list[float]


class Outcome(NamedTuple):
    """How one run of :func:`damped_newton` ended."""

    status: str  # converged | max_iterations | stalled | diverged
    x: np.ndarray
    energy: float
    cache: tuple
    reason: str
    roundoff: bool
    unsupported: tuple


class _Trial(NamedTuple):
    """A candidate step and what it does to the energy."""

    step: np.ndarray
    x: np.ndarray
    energy: float
    net: np.ndarray
    cache: tuple
    g: np.ndarray
    predicted: float
    actual: float
    good: bool
    backtracked: float


def largest_load(problem: Problem) -> float:
    """Largest load on one particle, |m_i g + P_i|."""
    return float(np.linalg.norm(problem.external, axis=1).max(initial=0.0))


def damped_newton(
    problem: Problem,
    x: np.ndarray,
    run: NewtonRun,
    warm: bool = False,
    hint: np.ndarray | None = None,
) -> Outcome:
    """Levenberg–Marquardt-damped Newton iterations until ``run.tolerance`` or the budget.

    The geometric stiffness uses the spring forces of the *linearised* previous
    step (a mixed, force-and-displacement linearisation) rather than k (l − L)
    recomputed at the new positions: with stiff springs a small error in length
    makes the recomputed force, and so the geometric stiffness, far too large,
    which shrinks Newton's steps along the net's soft (inextensional) modes.
    Both agree at equilibrium, so quadratic convergence is kept. ``hint`` seeds
    those forces (e.g. with the physical forces of a previous continuation stage).
    A ``warm`` start (near an equilibrium) tries Newton's full step first.
    """
    newton = DampedNewton(problem, x, run, warm, hint)
    while True:
        done = newton.stop()
        if done is not None:
            return done
        accepted = newton.iterate()
        run.budget.iterations += 1
        if not accepted:
            return newton.stopped("no step decreases the energy any more (stalled)")
        done = newton.runaway()
        if done is not None:
            return done


class DampedNewton:
    """The state of one damped Newton run: the iterate, its forces and the damping λ."""

    def __init__(
        self,
        problem: Problem,
        x: np.ndarray,
        run: NewtonRun,
        warm: bool,
        hint: np.ndarray | None,
    ) -> None:
        self.problem, self.tolerance, self.budget = problem, run.tolerance, run.budget
        self.factorizer, self.progress, self.history = run.factorizer, run.progress, run.history
        self.structure = problem.structure
        self.free = problem.free
        self.scale = load_scale(problem.model)
        self.x = x.copy()
        self.energy, self.net, self.cache = problem.evaluate(self.x)
        self.g = -self.net.ravel()[self.free]  # energy gradient on the free dofs
        springs = problem.springs
        self.k_scale = float(np.median(springs.k)) if len(springs.k) else 1.0
        self.length_scale = float(np.median(springs.rest_lengths)) if len(springs.k) else 1.0
        self.f_max = (
            float(np.abs(problem.external).max(initial=0.0)) or self.k_scale * self.length_scale
        )
        # a cold start takes its first step ~ one rest length under the largest load;
        # a warm start (near an equilibrium) tries Newton's full step first
        self.lam_floor = 1e-14 * self.k_scale
        self.lam = self.lam_floor if warm else self.f_max / self.length_scale
        self.nu = 2.0
        self.extent = float(np.ptp(self.x, axis=0).max(initial=0.0)) + self.length_scale
        self.start = self.x.copy()
        self.n_hat = self.cache[2] if hint is None else np.asarray(hint, float)
        self.previous = np.inf
        self.residual = np.inf
        self.exact_ok = True
        self.work_scale = float(
            np.abs(problem.external.ravel()[self.free] * self.x.ravel()[self.free]).sum()
        )
        self.rough = len(self.free) >= ROUGH_FROM

    # -- outcomes --------------------------------------------------------------------

    def outcome(self, status: str, reason: str = "", roundoff: bool = False, unsupported=()):
        return Outcome(
            status, self.x, self.energy, self.cache, reason, roundoff, tuple(unsupported)
        )

    def stopped(self, default: str) -> Outcome:
        """Stop short of the tolerance: say whether round-off is why."""
        noise = self.problem.noise(self.x, self.cache)
        if math.isfinite(noise) and self.residual <= 100 * noise:
            why = (
                f"round-off limits the residual: {self.residual:.3g} against a floor of about "
                f"{noise:.3g} (the tolerance asks {self.tolerance * self.scale:.3g})"
            )
            return self.outcome("stalled", why, roundoff=True)
        return self.outcome("max_iterations" if self.budget.spent else "stalled", default)

    # -- the named steps -------------------------------------------------------------

    def stop(self) -> Outcome | None:
        """Convergence test at the current iterate; None to go on iterating.

        Converged means a finite residual at most ``tolerance`` × the (finite) total
        load: an overflowing load or a non-finite force never passes.
        """
        residual = float(np.abs(self.g).max(initial=0.0))
        self.residual = residual
        rel = residual / self.scale
        self.history.append(rel)
        if self.progress is not None:
            self.progress(self.budget.iterations, rel)
        finite = math.isfinite(residual) and math.isfinite(self.scale)
        if finite and rel <= self.tolerance:
            return self.outcome("converged", "converged")
        if not finite:
            return self.outcome(
                "diverged",
                f"the out-of-balance force is not finite ({residual:.3g} against a total load "
                f"of {self.scale:.3g})",
            )
        if (
            residual > 0.5 * self.previous
            and residual <= self.problem.noise_bound(self.x, self.cache)
            and residual <= self.problem.noise(self.x, self.cache)
        ):
            return self.stopped("round-off reached")  # at the floor and no longer improving
        self.previous = residual
        if self.budget.spent:
            return self.stopped(f"not converged within {self.budget.iterations} iterations")
        return None

    def hessians(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The stiffness stage: the exact Hessian and, without compression, the same as "pd".

        Exact when it is definite (Newton); the "pd" variant otherwise. Without
        compression the two are the same; after a failure the exact one is tried
        only every fourth iteration until near the end.
        """
        compressed = bool(np.any(self.n_hat < 0)) or not self.problem.others_convex
        rel = self.residual / self.scale
        try_exact = not compressed or self.exact_ok or rel < 1e-3 or self.budget.iterations % 4 == 0
        h_exact = self.problem.hessian(self.cache, "exact", self.n_hat) if try_exact else None
        return h_exact, (None if compressed else h_exact)

    def factor(
        self, attempt: int, h_exact: np.ndarray | None, h_pd: np.ndarray | None
    ) -> tuple[Factorization | None, np.ndarray, np.ndarray | None]:
        """Factorise H + λI: (factorisation or None when not definite, H used, "pd" H).

        Once the exact Hessian has failed in this iteration, the retries at larger
        damping use the "pd" one: a second failure would cost a factorisation each.
        """
        structure, fac, used = self.structure, None, None
        if h_exact is not None and (attempt == 0 or self.exact_ok):
            used = h_exact
            fac = self._factor(structure.matrix(_shifted(structure, h_exact, self.lam)))
            self.exact_ok = fac.positive_definite
        if fac is None or not fac.positive_definite:
            if h_pd is None:
                h_pd = self.problem.hessian(self.cache, "pd", self.n_hat)
            if h_pd is not h_exact or fac is None:
                used = h_pd
                fac = self._factor(structure.matrix(_shifted(structure, h_pd, self.lam)))
        return (fac if fac.positive_definite else None), used, h_pd

    def _factor(self, matrix) -> Factorization:
        """One factorisation: single precision while a large net is far from its answer."""
        single = self.rough and self.residual > ROUGH_ABOVE * self.scale
        return self.factorizer.factor(matrix, single=single)

    def trial(self, step: np.ndarray, used: np.ndarray) -> _Trial:
        """The full step: its energy against the quadratic model's prediction."""
        problem, free = self.problem, self.free
        trial = self.x.copy()
        trial.ravel()[free] += step
        t_energy, t_net, t_cache = problem.evaluate(trial)
        t_g = -t_net.ravel()[free]
        predicted = -float(self.g @ step + 0.5 * step @ (self.structure.matrix(used) @ step))
        actual = self.energy - t_energy
        # round-off of the energy: each spring's ½k e² is off by about |N|·ε·|x|
        cache, x = self.cache, self.x
        energy_floor = 10 * _EPS * float(np.sum(np.abs(cache[2]) * (np.abs(x).max() + cache[1])))
        noise = 1e3 * _EPS * (abs(self.energy) + abs(t_energy) + self.work_scale) + energy_floor
        t_residual = float(np.abs(t_g).max(initial=0.0))
        good = actual > 0 and predicted > 0
        if not good and abs(actual) <= noise and t_residual < self.residual:
            good, actual = True, predicted  # below energy round-off: judge by the residual
        return _Trial(step, trial, t_energy, t_net, t_cache, t_g, predicted, actual, good, 0.0)

    def backtrack(self, full: _Trial) -> _Trial:
        """A descending step too long for the quadratic model: halve it (no new factorisation)."""
        slope = -float(self.g @ full.step)
        t = full
        for alpha in (0.5, 0.25, 0.125):
            trial = self.x.copy()
            trial.ravel()[self.free] += alpha * full.step
            t_energy, t_net, t_cache = self.problem.evaluate(trial)
            t = t._replace(x=trial, energy=t_energy, net=t_net, cache=t_cache)
            if self.energy - t_energy >= 1e-4 * alpha * slope:
                t_g = -t_net.ravel()[self.free]
                return t._replace(g=t_g, good=True, step=alpha * full.step, backtracked=alpha)
        return t

    def accept(self, t: _Trial) -> None:
        """Take the step and update λ from how well the quadratic model predicted it."""
        if t.backtracked:
            # the quadratic model was too optimistic by about 1/alpha: damp that
            # much more next time (not less, as the ratio rule would for alpha = 1)
            self.lam = max(self.lam / t.backtracked, self.lam_floor)
        else:
            rho = t.actual / t.predicted if t.predicted > 0 else 1.0
            self.lam *= max(0.1, 1 - (2 * rho - 1) ** 3)
            if self.lam < self.lam_floor:
                self.lam = 0.0
        self.nu = 2.0
        self.n_hat = _linearised_forces(self.problem, self.x, self.cache, t.step, self.free)
        self.x, self.energy, self.net, self.cache, self.g = t.x, t.energy, t.net, t.cache, t.g

    def reject(self, floor: float) -> None:
        """Damp harder after a failed attempt (λ at least ``floor``)."""
        self.lam = max(self.lam * self.nu, self.lam_floor, floor)

    def iterate(self) -> bool:
        """One iteration: damped attempts until a step is accepted (True) or 60 fail."""
        h_exact, h_pd = self.hessians()
        indefinite = 1e-8 * self.k_scale  # λ floor after a factorisation that is not definite
        overshoot = 1e-3 * self.f_max / self.length_scale  # λ floor after an energy increase
        for attempt in range(60):
            fac, used, h_pd = self.factor(attempt, h_exact, h_pd)
            step = -fac.solve(self.g) if fac is not None else None
            if step is None or not np.all(np.isfinite(step)):
                self.reject(indefinite)
                self.nu *= 2
                continue
            t = self.trial(step, used)
            if not t.good and t.predicted > 0:
                t = self.backtrack(t)
            if t.good and np.isfinite(t.energy):
                self.accept(t)
                return True
            self.reject(overshoot)
            self.nu = min(self.nu * 2, 1e6)
        return False

    def runaway(self) -> Outcome | None:
        """A form that runs off to infinity has no equilibrium: say which particles go."""
        if float(np.abs(self.x).max(initial=0.0)) > 1e8 * self.extent:
            far = np.argsort(-np.linalg.norm(self.x - self.start, axis=1))[:8].tolist()
            why = (
                "diverged: the form runs away (a mechanism with no equilibrium?); "
                f"particles moving furthest: {far}"
            )
            return self.outcome("diverged", why, unsupported=far)
        return None


def _linearised_forces(
    problem: Problem, x: np.ndarray, cache: tuple, step: np.ndarray, free: np.ndarray
) -> np.ndarray:
    """Spring forces k (l + u·Δ − L) predicted by the linearisation of the step just taken."""
    d, lengths, _, _, _ = cache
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
