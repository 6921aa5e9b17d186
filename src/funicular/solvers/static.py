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

Precision: from 100 000 free degrees of freedom, the iterations still far from the
answer (relative residual above 1e-4) factorise in single precision where the back end
can (PARDISO): a damped step there only has to lower the energy. The last iterations and
the stability check factorise in double, so the answer is the double one.

Convergence is declared when the largest out-of-balance force on any free
degree of freedom is at most ``tolerance`` × the total applied load
Σ|m_i g + P_i|. A tolerance above :data:`MAX_TOLERANCE` (1e-2) is refused: a relative
residual above it is not an equilibrium, and whatever the route, an answer whose
relative residual is above it is never reported converged, stable or of least energy.
At the end the exact Hessian is factorised once more: a successful Cholesky proves a
strict local minimum (a stable equilibrium).
At a saddle the solver steps along the direction of negative curvature and
goes on, so the answer is never a saddle it could see.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis import load_scale
from ..elements import element_sets, is_linear, joined_pairs
from ..errors import ModelError, SolverError
from ..linalg import Factorizer, blas_limit
from ..model import Model
from ..options import DEFAULT, MAX_TOLERANCE, NewtonOptions, options_from, tolerance_bound_message
from ..results import FormState, Result, StaticReport, _from
from ..structure import Structure, build_structure, element_tuples, structure_of  # noqa: F401
from ._newton import Budget, NewtonRun, Problem, damped_newton, largest_load
from .force_density import FDSystem
from .starts import least_energy, sag_start

#: Free degrees of freedom from which a factorisation runs on every core by default.
_PARALLEL_FROM = 100_000

__all__ = [
    "MAX_TOLERANCE",
    "Equilibrium",
    "connected_parts",
    "solve",
    "tolerance_bound_message",
    "unsupported_particles",
    "within_bound",
]


@dataclass(frozen=True)
class Equilibrium(Result):
    """What :func:`solve` returns: the form (:attr:`state`) and the :attr:`report`.

    ``state`` is a :class:`~funicular.results.FormState` (positions, forces, lengths,
    reactions, residuals; no velocities), ``report`` a
    :class:`~funicular.results.StaticReport`. Besides the fields every result reads
    straight off (:class:`~funicular.results.Result`), the report's own read off too:

    Attributes
    ----------
    history : tuple of float
        Relative residual at the start of each iteration, and at the end of each
        stage. With stiffness continuation the first stages are the softened
        model's residuals; the jump where a stage hands over to a stiffer one is
        the stiffer springs feeling the stretch of the softer ones.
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
    least_energy : bool
        True when the answer is provably the equilibrium of least energy: converged,
        and no spring that resists compression is shorter than its rest length, where
        the energy is convex (:func:`funicular.solvers.starts.least_energy`). No form of
        the model has less energy, so no start can find a lower one (a start near a
        higher, compressed equilibrium, an arch pushed up, may still end there); where
        it is False, a net may have several low equilibria (a crumpled flap), and
        another start may find another one.
    """

    state: FormState
    report: StaticReport

    history = _from("report", "history", "Relative residual of each iteration.")
    stable = _from("report", "stable", "The answer is a verified strict energy minimum.")
    stability = _from("report", "stability", "How stability was checked, in words.")
    energy = _from("report", "energy", "Total potential energy at the answer.")
    roundoff_limited = _from("report", "roundoff_limited", "Round-off limits the residual.")
    unsupported = _from("report", "unsupported", "Particles with no equilibrium.")
    factorizations = _from("report", "factorizations", "Factorisations made.")
    least_energy = _from("report", "least_energy", "Provably the least-energy equilibrium.")


def _stopped_by(converged: bool, reason: str) -> str:
    """The machine-readable word for how a static solve ended."""
    if converged:
        return "converged"
    if reason.startswith("no equilibrium") or reason.startswith("the applied loads"):
        return "no_equilibrium"
    if reason.startswith("diverged") or "not finite" in reason:
        return "diverged"
    if reason.startswith("not converged within"):
        return "max_iterations"
    return "stalled"


def _equilibrium(
    *,
    positions: np.ndarray,
    forces: np.ndarray,
    lengths: np.ndarray,
    reactions: np.ndarray,
    residuals: np.ndarray,
    converged: bool,
    reason: str,
    **report: Any,
) -> Equilibrium:
    """An :class:`Equilibrium` from the form's arrays and the report's fields."""
    state = FormState(positions, forces, lengths, reactions, residuals)
    by = _stopped_by(converged, reason)
    return Equilibrium(
        state, StaticReport(converged=converged, reason=reason, stopped_by=by, **report)
    )


def connected_parts(n: int, ends: np.ndarray) -> tuple[int, np.ndarray]:
    """The connected parts of ``n`` particles joined by springs ``ends`` (m, 2).

    Returns the number of parts and each particle's part (n,), parts numbered in
    the order of their lowest particle index (as ``scipy.sparse.csgraph`` numbers
    them). Each round hooks every root to the lowest root across its springs, all
    springs at once, then points every particle at its root: every part still
    touching another merges in each round, so there are O(log n) rounds of O(m)
    array work. NumPy rather than ``scipy.sparse.csgraph``, whose import takes in
    ``scipy.sparse.linalg`` and SciPy's dense linear algebra: a small solve run
    from the command line would wait for them.
    """
    parent = np.arange(n)
    u, v = np.asarray(ends, dtype=np.intp).T if len(ends) else (parent[:0], parent[:0])
    while True:
        pu, pv = parent[u], parent[v]
        differ = pu != pv
        if not differ.any():
            break
        u, v, pu, pv = u[differ], v[differ], pu[differ], pv[differ]
        np.minimum.at(parent, np.maximum(pu, pv), np.minimum(pu, pv))
        while True:  # point every particle at its root
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
    roots, labels = np.unique(parent, return_inverse=True)
    return len(roots), labels.reshape(-1)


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
    n_parts, labels = connected_parts(n, joined_pairs(model))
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


def solve(
    model: Model,
    *,
    tolerance: float = DEFAULT,
    max_iterations: int = DEFAULT,
    warm_start: np.ndarray | Equilibrium | None = None,
    structure: Structure | None = None,
    backend: str | None = DEFAULT,
    progress: Callable[[int, float], None] | None = None,
    check_stability: bool = DEFAULT,
    continuation: bool = DEFAULT,
    blas_threads: int | None = DEFAULT,
    factor_threads: int | None = DEFAULT,
    start: str = DEFAULT,
    method: str = DEFAULT,
    options: NewtonOptions | None = None,
    positions: np.ndarray | None = None,
) -> Equilibrium:
    """Find the static equilibrium (the hanging form) of ``model``.

    The settings are those of :class:`~funicular.options.NewtonOptions` (where each
    default is defined): give them as keywords or as ``options``, not both. A model
    whose springs are all force-density springs is linear, and the settings of the
    iteration do not apply to it: ``warm_start``, ``tolerance``, ``max_iterations``,
    ``check_stability``, ``continuation`` and ``start`` other than their defaults are
    refused by name.

    Parameters
    ----------
    model : Model
    tolerance : float
        Relative residual to reach: largest out-of-balance force over the
        total applied load (default 1e-9), at most :data:`MAX_TOLERANCE`.
    max_iterations : int
        Bound on Newton iterations, all stages together (default 500). The
        solver never runs longer.
    warm_start : (n, 3) float or Equilibrium, optional
        Start from this form, or from an earlier answer's (default: the model's drawn
        positions, or the form ``start`` names).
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
        Threads for the BLAS that the sparse factorisation links (default: one
        below 100 000 free degrees of freedom, every core from there on: a small
        factorisation gains little from a second thread and loses much when that
        thread has to wait for a busy core).
    start : {"drawn", "force-density"}
        Where the iteration starts when no ``positions`` are given: the drawn form
        (default), or the drawn plan with the sag of the same network at unit force
        density under the loads, scaled to least energy
        (:func:`funicular.solvers.starts.sag_start`; one factorisation of the network's
        Laplacian per loaded axis, shared where the restraints agree). From the sag a
        soft net needs far fewer iterations, and a large irregular net can need more.
        Where a net has several equilibria, the two starts may end in different ones;
        ``least_energy`` in the answer says when it is provably the lowest of them all.
    method : {"newton", "convex", "auto"}
        How the form is found (default "newton"): the damped Newton with stiffness
        continuation; the interior point of :mod:`funicular.solvers.convex` (a net of
        tension-only springs and force-density members of q > 0, else refused); or
        ``"auto"``, that interior point on the convex relaxation, then the damped Newton
        on the model itself from there, with a lower bound on the energy of every
        equilibrium in the report (``energy_bound``, ``certificate``).
    options : NewtonOptions, optional
        All the settings at once (instead of the keywords).
    positions : (n, 3) float, optional
        The old name of ``warm_start`` (deprecated).

    Returns
    -------
    Equilibrium
        The form (``state``) and the :class:`~funicular.results.StaticReport`. A model
        with rigid links is solved by Newton on its KKT system
        (:mod:`funicular.solvers.constrained`; its report adds the links' forces). A model
        whose springs are all force-density springs is linear: it is solved by one
        factorisation of the q-weighted Laplacian (:mod:`funicular.solvers.force_density`),
        and the report says so.

    Raises
    ------
    ModelError
        A setting is out of range or does not apply to the model (the message names
        it), or ``warm_start`` is not a form of the model.

    Examples
    --------
    A mass hung by three springs (the paper's Fig. 1 family):

    >>> from funicular import ModelBuilder, solve
    >>> m = ModelBuilder()
    >>> a = m.add_particle([0, 0, 0], fixed=True)
    >>> b = m.add_particle([1, 0, 0])
    >>> c = m.add_particle([2, 0, 0], mass=3.0)
    >>> d = m.add_particle([3, 0, 0], fixed=True)
    >>> for i, j in [(a, b), (b, c), (c, d)]:
    ...     _ = m.add_spring(i, j, stiffness=1e3)
    >>> r = solve(m.build())
    >>> r.converged, r.stable, r.relative_residual < 1e-9
    (True, True, True)
    """
    settings = options_from(NewtonOptions, options, locals())
    name = "warm_start"
    if positions is not None:
        if warm_start is not None:
            raise ModelError("warm_start and positions are one setting: give warm_start only")
        warnings.warn(
            "solve(positions=...) is now solve(warm_start=...)", DeprecationWarning, stacklevel=2
        )
        warm_start, name = positions, "positions"
    if isinstance(warm_start, Result):
        warm_start = warm_start.state.positions
    positions = None
    if warm_start is not None:
        positions = _checked_positions(model, warm_start, name)
        if settings.start != "drawn":
            raise ModelError(
                f"start={settings.start!r} and {name} are two starts: give one of them, not both"
            )
    factor_threads = settings.factor_threads
    if factor_threads is None:
        free = model.fixed.size - int(np.count_nonzero(model.fixed))
        factor_threads = (os.cpu_count() or 1) if free >= _PARALLEL_FROM else 1
    cores = factor_threads
    if is_linear(model):  # linear: one factorisation
        _refuse_iteration_settings(settings, None if positions is None else name)
        with blas_limit(settings.blas_threads, cores):
            return within_bound(_solve_force_density(model, backend=settings.backend))
    factorizer = Factorizer(settings.backend)  # its library loaded before the limit: limited alike
    with blas_limit(settings.blas_threads, cores):
        if any(getattr(s, "constraint", False) for s in element_sets(model)):
            # rigid links: Newton on the KKT system (loaded only for a model that has them)
            from .constrained import StaticParts, solve_constrained

            args = {"positions": positions, "factorizer": factorizer, "progress": progress}
            parts = StaticParts(Equilibrium, solve, unsupported_particles, within_bound)
            return solve_constrained(model, settings, **args, static=parts)
        return _solve(
            model,
            settings,
            positions=positions,
            structure=structure,
            factorizer=factorizer,
            progress=progress,
        )


def _checked_positions(model: Model, positions: Any, name: str) -> np.ndarray:
    """``positions`` as a float copy of shape (n, 3), or :class:`ModelError` naming ``name``
    (the same on every model kind)."""
    try:
        x = np.array(positions, dtype=float, copy=True)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be numbers, got {type(positions).__name__}") from None
    if x.shape != model.positions.shape:
        raise ModelError(f"{name} must have shape {model.positions.shape}, got {x.shape}")
    if not np.isfinite(x).all():
        i = int(np.argmax(~np.isfinite(x).all(axis=1)))
        raise ModelError(f"{name}: particle {i} has a non-finite position")
    return x


#: Why each setting of the iteration does not apply to a force-density model.
_NOT_FOR_FORCE_DENSITY = {
    "warm_start": "it is linear, and one factorisation finds its form from any start",
    "positions": "it is linear, and one factorisation finds its form from any start",
    "tolerance": "one factorisation solves it to round-off, with no iterations to stop",
    "max_iterations": "one factorisation solves it, with no iterations to bound",
    "check_stability": "its stability is read off the one factorisation it takes",
    "continuation": "it has no stiffness to soften: its springs are force densities",
    "start": "it is linear, and one factorisation finds its form from any start",
}


def _refuse_iteration_settings(settings: NewtonOptions, start_form: str | None) -> None:
    """Refuse, by name, a setting the linear force-density solve would ignore
    (``start_form``: the keyword a start form was given by, if one was)."""
    given = [name for name in settings.changed() if name in _NOT_FOR_FORCE_DENSITY]
    if start_form is not None:
        given.insert(0, start_form)
    if given:
        name = given[0]
        raise ModelError(
            f"{name} does not apply to a force-density model: {_NOT_FOR_FORCE_DENSITY[name]}"
        )


def within_bound(result: Equilibrium) -> Equilibrium:
    """``result``, claiming no equilibrium, stability nor least energy above the bound.

    Whatever route found it, an answer whose relative residual is above
    :data:`MAX_TOLERANCE` (or not a number) is not an equilibrium: it is reported
    not converged, not verified stable and not of least energy, and its reason (for
    a claimed convergence) and stability (for a claimed minimum) say why. An answer
    within the bound, or one that claims none of these, is returned as it is.
    """
    relative = result.relative_residual
    claims = result.converged or result.stable or result.least_energy
    if relative <= MAX_TOLERANCE or not claims:
        return result
    words = f"relative residual {relative:.3g} is above {MAX_TOLERANCE:g}"
    report = result.report
    reason = f"not an equilibrium: {words}" if report.converged else report.reason
    report = dataclasses.replace(
        report,
        converged=False,
        stopped_by=_stopped_by(False, reason),
        stable=False,
        stability=f"not verified: not an equilibrium ({words})"
        if report.stable
        else report.stability,
        least_energy=False,
        reason=reason,
    )
    return dataclasses.replace(result, report=report)


_FD_STABILITY = {
    "positive": (
        True,
        "verified: the q-weighted Laplacian is positive definite (a tension net: the unique "
        "equilibrium, a strict energy minimum)",
    ),
    "negative": (
        True,
        "verified as a compression form standing up: every force density is negative and the "
        "q-weighted Laplacian is negative definite — the form is the unique equilibrium, the "
        "inversion of the hanging net with −q, whose Laplacian is positive definite (a strict "
        "energy minimum)",
    ),
    "indefinite": (
        False,
        "not verified: the force densities have both signs and the q-weighted Laplacian is "
        "indefinite (the unique equilibrium is a saddle of the energy)",
    ),
    "none": (True, "no free degrees of freedom"),
}


def _solve_force_density(model: Model, *, backend: str | None = None) -> Equilibrium:
    """The :class:`Equilibrium` of a model of force-density springs (:func:`solve`'s route).

    One factorisation of the q-weighted Laplacian (no iteration); the report says so,
    and a q < 0 form is reported as the compression form standing up that it is.
    """
    started = time.perf_counter()
    q = model.springs_force_density
    external = model.external_forces
    scale = load_scale(model)
    system = FDSystem(model.springs_ends, model.fixed, backend=backend)

    def result(x, forces, lengths, reactions, residuals, converged, reason, stable, stability):
        residual = float(np.abs(residuals).max(initial=0.0))
        free = ~model.fixed
        energy = 0.5 * float(np.sum(q * lengths**2)) - float(np.sum((external * x)[free]))
        return _equilibrium(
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
            factorizations=system.factorizations,
            seconds=time.perf_counter() - started,
            backend=system.backend,
            # all q > 0: the energy is a convex quadratic, its one equilibrium the lowest
            least_energy=converged and stability == _FD_STABILITY["positive"][1],
        )

    unsupported, message = unsupported_particles(model)
    x0 = model.positions.copy()
    if not unsupported:
        try:
            form = system.solve(q, model.positions, external)
        except SolverError as exc:
            message = f"no equilibrium: {exc}"
        else:
            stable, stability = _FD_STABILITY[form.factorization.definiteness]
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
    d = system.incidence.diff(x0)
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


class _Result:
    """What a solve has so far (counts, history, timing) and how to report it."""

    def __init__(self, model: Model, problem: Problem, factorizer: Factorizer) -> None:
        self.started = time.perf_counter()
        self.model, self.problem, self.factorizer = model, problem, factorizer
        self.scale = load_scale(model)
        self.history: list[float] = []
        self.iterations = 0
        self.start_factorizations = 0  # those of the start (not the tangent's)

    def equilibrium(
        self,
        x: np.ndarray,
        converged: bool,
        reason: str,
        stable: bool = False,
        stability: str = "not checked",
        unsupported: Sequence[int] = (),
        roundoff: bool = False,
    ) -> Equilibrium:
        model = self.model
        energy, net, cache = self.problem.evaluate(x)
        residuals = np.where(model.fixed, 0.0, net)
        residual = float(np.abs(residuals).max(initial=0.0))
        relative = residual / self.scale
        # never "converged" on a residual that is not a finite number within tolerance
        converged = bool(converged) and math.isfinite(residual) and math.isfinite(relative)
        lowest = converged and least_energy(self.problem, cache[1])
        answer = _equilibrium(
            positions=x,
            forces=cache[2],
            lengths=cache[1],
            reactions=np.where(model.fixed, -net, 0.0),
            residuals=residuals,
            converged=converged,
            iterations=int(self.iterations),
            residual=residual,
            relative_residual=relative,
            history=tuple(self.history),
            reason=reason,
            stable=bool(stable),
            stability=stability,
            energy=float(energy),
            roundoff_limited=bool(roundoff),
            unsupported=tuple(unsupported),
            factorizations=self.factorizer.factorizations + self.start_factorizations,
            seconds=time.perf_counter() - self.started,
            backend=self.factorizer.backend,
            least_energy=lowest,
        )
        return within_bound(answer)


def _solve(
    model: Model,
    settings: NewtonOptions,
    *,
    positions: np.ndarray | None,
    structure: Structure | None,
    factorizer: Factorizer,
    progress: Callable[[int, float], None] | None,
) -> Equilibrium:
    structure = structure_of(model, structure)
    problem = Problem(model, structure)
    x = np.array(model.positions if positions is None else positions, dtype=float, copy=True)
    result = _Result(model, problem, factorizer)

    loads = model.external_forces
    if not (np.all(np.isfinite(loads)) and math.isfinite(result.scale)):
        return result.equilibrium(
            x,
            False,
            "the applied loads overflow floating point (their total "
            f"Σ|m g + P| is {result.scale:.3g}): scale loads and stiffnesses down together",
        )
    falling, message = unsupported_particles(model)
    if falling:
        return result.equilibrium(
            x, False, message, stability="not checked: no equilibrium", unsupported=falling
        )
    if structure.n_free == 0:
        result.history.append(0.0)
        return result.equilibrium(x, True, "converged", True, "no free degrees of freedom")

    run = NewtonRun(
        settings.tolerance, Budget(settings.max_iterations), factorizer, progress, result.history
    )
    # a start already near equilibrium (a found form read back, a re-solve) is refined
    # directly, Newton first; a drawn start far from it goes through the stages
    _, net0, _ = problem.evaluate(x)
    start_residual = float(np.abs(net0.ravel()[structure.free_dofs]).max(initial=0.0))
    warm, hint = start_residual <= 1e-2 * largest_load(problem), None
    if settings.start == "force-density" and positions is None and not warm:
        x, result.start_factorizations = sag_start(problem, x, factorizer.backend)
    if settings.method != "newton":
        from .convex import solve_from_convex

        answer = solve_from_convex(problem, x, run, result, settings, warm, _refine_and_verify)
        if answer is not None:  # None: the damped Newton's route below
            return answer
    if settings.continuation and positions is None and not warm:
        x, warm, hint = _stiffness_stages(problem, x, run, result)
    return _refine_and_verify(problem, x, run, result, warm, hint, settings.check_stability)


def _stiffness_stages(
    problem: Problem,
    x: np.ndarray,
    run: NewtonRun,
    result: _Result,
) -> tuple[np.ndarray, bool, np.ndarray | None]:
    """Stiffness continuation: the form with softer springs, stiffened stage by stage.

    Returns the last stage's form, whether it is warm (a stage converged) and its
    spring forces, the hint for the next run's geometric stiffness.
    """
    warm, hint = False, None
    factor = _first_stage(problem)
    for _stage in range(12):
        if factor >= 0.3:
            break
        stage = Problem(problem.model, problem.structure, factor, problem.scatter)
        # each stage to 1 % of the largest particle load (not of the total load, which
        # for a big net would let a stage stop before it started)
        stage_tolerance = 1e-2 * largest_load(stage) / result.scale
        out = damped_newton(stage, x, run._replace(tolerance=stage_tolerance), warm, hint)
        if out.status == "diverged":
            break  # let the real problem report it
        x, warm, hint = out.x, True, out.cache[2]
        elastic = stage.springs.rest_lengths > 0  # force-density springs have no strain
        scale_k = stage.springs.k[elastic] * stage.springs.rest_lengths[elastic]
        strain = float(np.max(np.abs(hint[elastic]) / scale_k, initial=0.0))
        # stiffen so that the largest strain drops to ~5 %, then 100x per stage
        factor *= max(100.0, strain / 0.05)
    return x, warm, hint


def _refine_and_verify(
    problem: Problem,
    x: np.ndarray,
    run: NewtonRun,
    result: _Result,
    warm: bool,
    hint: np.ndarray | None,
    check_stability: bool,
) -> Equilibrium:
    """Newton on the model itself to ``run.tolerance``, then the stability check.

    At a saddle the form steps off along the negative curvature and Newton goes
    on, at most three times.
    """
    escapes = 0
    while True:
        out = damped_newton(problem, x, run, warm, hint)
        hint = None
        x = out.x
        result.iterations = run.budget.iterations
        if out.status != "converged":
            stable, stability = False, "not checked"
            if out.roundoff and check_stability:  # an equilibrium to working precision
                stable, stability, _ = _stability(problem, out.cache, run.factorizer)
            return result.equilibrium(
                x,
                False,
                out.reason,
                stable,
                stability,
                unsupported=out.unsupported,
                roundoff=out.roundoff,
            )
        if not check_stability:
            return result.equilibrium(x, True, "converged")
        stable, stability, direction = _stability(problem, out.cache, run.factorizer)
        if stable or direction is None or escapes >= 3:
            return result.equilibrium(x, True, "converged", stable, stability)
        escapes += 1  # a saddle: step along the negative curvature and carry on
        x = _escape(problem, x, out.energy, direction)


def _first_stage(problem: Problem) -> float:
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


def _stability(problem: Problem, cache: tuple, factorizer: Factorizer):
    """Cholesky of the exact Hessian; on failure the lowest-curvature direction."""
    structure = problem.structure
    h = structure.matrix(problem.hessian(cache, "exact"))
    if factorizer.factor(h).positive_definite:
        return (
            True,
            "verified: the exact Hessian is positive definite (a strict energy minimum)",
            None,
        )
    import scipy.sparse.linalg as spla  # only here: a slow import a stable answer never needs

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


def _escape(problem: Problem, x: np.ndarray, energy: float, direction: np.ndarray) -> np.ndarray:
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
