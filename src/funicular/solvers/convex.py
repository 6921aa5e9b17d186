"""The convex relaxation of a hanging net, solved by a primal–dual interior-point method.

With every spring's compression switched off the total potential energy is convex:

    Π_r(x) = Σ_s ½ k_s max(l_s − L_s, 0)²  +  Σ_q ½ q l_q²  −  Σ_i f_i · x_i .

A tension-only spring's energy is min { ½ k t² : t ≥ 0, l ≤ L + t }, so the minimum of
Π_r is the second-order cone program

    min  Σ_s ½ k_s t_s² + Σ_q ½ q l_q² − fᵀx   s.t.  ‖x_j − x_i‖ ≤ L_s + t_s,  t_s ≥ 0

(one 4-dimensional cone and one non-negative slack per spring). Force-density members
of q > 0 enter as the quadratic ½ q l²; a compression-only member contributes nothing;
an elastic spring enters by its tension branch. Supports remove their coordinates, per
axis, and their fixed positions enter each spring's cone as a constant.

The method is Mehrotra's predictor–corrector with Nesterov–Todd scaling (the scheme of
Vandenberghe's conic QP solver). Each spring's own unknown t_s appears in that spring's
two cones only, so it is eliminated spring by spring: every Newton system is a 3×3 block
per spring scattered into the stiffness pattern the static solver assembles
(:class:`~funicular.structure.BlockScatter`), factorised once per iteration (the
predictor and the corrector share it) by :class:`~funicular.linalg.Factorizer`, which
keeps the symbolic analysis. The interior point stops at a relative KKT residual of
:data:`IPM_TOLERANCE`; the damped Newton of :mod:`funicular.solvers._newton` on the same
convex energy then takes the form to the tolerance asked for, in a few steps from there.

Since Π_r ≤ Π pointwise for the model's own energy Π (dropping a compressive branch
never raises the energy), min Π_r is a lower bound on the energy of every equilibrium of
the model. Where no spring that resists compression is shorter than its rest length at
that minimum, Π = Π_r there: the minimum is an equilibrium of the model and the lowest
one (:func:`certificate`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..analysis import load_scale
from ..assembly import Springs
from ..elements import element_sets, general_sets
from ..errors import ModelError
from ..linalg import Factorizer
from ..model import COMPRESSION_ONLY, ELASTIC, TENSION_ONLY, Model
from ..structure import Structure
from ._newton import Budget, NewtonRun, Problem, damped_newton
from .convex_cones import InteriorPoint, cone_step, jnorm, jordan, mat, orthant_step, scaling

__all__ = [
    "IPM_TOLERANCE",
    "applies",
    "solve_from_convex",
    "MAX_IPM_ITERATIONS",
    "ConvexMinimum",
    "certificate",
    "convex_minimum",
    "convex_problem",
    "pushing_springs",
    "relaxed_springs",
    "relaxed_unsupported",
]

#: Relative KKT residual (stationarity over the total load, cone residual over the
#: length scale, duality gap over the energy scale) at which the interior point hands
#: over to the Newton polish.
IPM_TOLERANCE = 1e-8
#: Bound on interior-point iterations (a path-following method needs a few dozen).
MAX_IPM_ITERATIONS = 200
_STEP = 0.99  # fraction of the longest step that stays inside the cones
_ACTIVE_ROUNDS = 8  # bound on the taut/slack corrections of the polish
_STALL = 8  # iterations without a tenth off the best KKT residual that end it


class ConvexMinimum(NamedTuple):
    """What :func:`convex_minimum` found.

    Attributes
    ----------
    positions : (n, 3) float
        The minimiser of the relaxed energy Π_r.
    energy : float
        Π_r there: a lower bound on the energy of every equilibrium of the model.
    converged : bool
        The interior point reached :data:`IPM_TOLERANCE` and the polish the tolerance.
    reason : str
        How it ended, in words.
    iterations : int
        Interior-point iterations.
    polish_iterations : int
        Newton iterations of the polish.
    factorizations : int
        Factorisations of both.
    kkt : float
        The interior point's relative KKT residual at its last iterate.
    history : tuple of float
        Its relative KKT residual at each iteration.
    """

    positions: np.ndarray
    energy: float
    converged: bool
    reason: str
    iterations: int
    polish_iterations: int
    factorizations: int
    kkt: float
    history: tuple


def relaxed_springs(model: Model) -> Springs:
    """The model's spring table with every compressive branch dropped.

    Elastic springs become tension-only, compression-only members get zero stiffness
    (they contribute nothing), tension-only springs and force-density members of q > 0
    stay as they are.

    Raises
    ------
    ModelError
        The model holds a force-density member of q ≤ 0 (a concave energy: no convex
        relaxation bounds it from below), or elements other than springs and
        force-density members.
    """
    others = general_sets(element_sets(model))
    if others:
        raise ModelError(
            f"the convex solver cannot take the model's {len(others[0])} {others[0].kind!r} "
            "elements (only springs and force-density members)"
        )
    fd = model.springs_is_force_density
    q = model.springs_force_density
    bad = np.flatnonzero(fd & ~(q > 0))
    if len(bad):
        raise ModelError(
            f"the convex solver needs force densities q > 0: spring {int(bad[0])} has "
            f"q = {float(q[bad[0]]):g} (a compressed force-density member has no convex "
            "relaxation)"
        )
    k = np.array(model.springs_k, dtype=float)
    behavior = np.array(model.springs_behavior, copy=True)
    k[(behavior == COMPRESSION_ONLY) & ~fd] = 0.0
    behavior[(behavior == ELASTIC) & ~fd] = TENSION_ONLY
    return Springs(
        ends=np.ascontiguousarray(model.springs_ends),
        k=np.ascontiguousarray(k),
        rest_lengths=np.ascontiguousarray(model.springs_rest_lengths),
        behavior=np.ascontiguousarray(behavior),
        damping=np.ascontiguousarray(model.springs_damping),
    )


def convex_problem(model: Model, structure: Structure) -> Problem:
    """The :class:`~funicular.solvers._newton.Problem` of the relaxed energy Π_r
    (:func:`relaxed_springs`) on ``structure``: what the polish iterates on."""
    problem = Problem(model, structure)
    problem.springs = relaxed_springs(model)
    return problem


def pushing_springs(model: Model) -> np.ndarray:
    """Indices of the springs whose compressive branch the relaxation drops: elastic
    springs and compression-only members (force-density members excluded)."""
    behavior = model.springs_behavior
    fd = model.springs_is_force_density
    return np.flatnonzero(((behavior == ELASTIC) | (behavior == COMPRESSION_ONLY)) & ~fd)


def certificate(model: Model, minimum: ConvexMinimum, energy: float | None) -> tuple[bool, str]:
    """Whether the convex minimum proves the least energy, and the words for it.

    Proved when no spring that resists compression is shorter than its rest length at
    the minimum (the model's energy equals the relaxed one there) and the answer's
    ``energy`` is that minimum's; otherwise the interval [bound, ``energy``] in which the
    least energy of every equilibrium lies (``energy`` None: no equilibrium found).
    """
    bound = minimum.energy
    if not minimum.converged:
        return False, "least energy: not bounded (the convex minimum was not found)"
    pushing = pushing_springs(model)
    x = minimum.positions
    ends = model.springs_ends[pushing]
    lengths = np.linalg.norm(x[ends[:, 1]] - x[ends[:, 0]], axis=1)
    rest = model.springs_rest_lengths[pushing]
    short = lengths < rest * (1.0 - 1e-12)
    scale = max(abs(bound), 1e-300)
    if not short.any() and energy is not None and energy <= bound + 1e-9 * scale:
        return True, f"least energy: proved (the convex minimum {bound:.10g} is an equilibrium)"
    if energy is None:
        return False, f"least energy: at least {bound:.10g} (no equilibrium found)"
    slack = int(short.sum())
    return False, (
        f"least energy: between {bound:.10g} and {energy:.10g} "
        f"({slack} spring{'s' if slack != 1 else ''} that push slack at the convex minimum)"
    )


def convex_minimum(
    model: Model,
    structure: Structure,
    factorizer: Factorizer,
    *,
    start: np.ndarray | None = None,
    tolerance: float = 1e-9,
    budget: Budget | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> ConvexMinimum:
    """The minimum of the relaxed energy Π_r of ``model`` (see the module's notes).

    The interior point starts strictly inside the cones at ``start`` (default the drawn
    positions) and stops at :data:`IPM_TOLERANCE` or after :data:`MAX_IPM_ITERATIONS`;
    the damped Newton on Π_r then takes the form to ``tolerance`` (relative residual, as
    :func:`funicular.solve`'s) within ``budget``'s iterations. ``progress(iteration,
    relative KKT residual)`` is called once per interior-point iteration, then once per
    Newton iteration.

    The model's unsupported parts are the caller's to refuse
    (:func:`funicular.solvers.static.unsupported_particles`), and the relaxation's:
    :func:`relaxed_unsupported`.

    Raises
    ------
    ModelError
        As :func:`relaxed_springs`.
    """
    springs = relaxed_springs(model)
    ip = InteriorPoint(model, structure, springs, factorizer)
    budget = budget if budget is not None else Budget(500)
    x0 = np.array(model.positions if start is None else start, dtype=float)
    x = x0.ravel()[structure.free_dofs].copy()
    t, s, u, s_o, u_o = ip.start(x)
    degree = 2 * len(t)
    energy_scale = ip.load * ip.length + 1e-300
    history: list[float] = []
    reason, kkt, done = "", math.inf, False
    iterations = 0
    for iterations in range(MAX_IPM_ITERATIONS + 1):  # noqa: B007 - read after the loop
        res = ip.residuals(x, t, s, u, s_o, u_o)
        r_x, r_t, r_p, r_po = res
        gap = float(np.einsum("ij,ij->", s, u) + s_o @ u_o)
        dual = max(float(np.abs(r_x).max(initial=0.0)), float(np.abs(r_t).max(initial=0.0)))
        primal = max(float(np.abs(r_p).max(initial=0.0)), float(np.abs(r_po).max(initial=0.0)))
        kkt = max(dual / ip.load, primal / ip.length, gap / energy_scale)
        history.append(kkt)
        if not math.isfinite(kkt):
            reason = "the interior point's iterate is not finite"
            break
        if kkt <= IPM_TOLERANCE or degree == 0:
            done = True
            break
        if iterations == MAX_IPM_ITERATIONS:
            reason = f"the interior point did not converge within {MAX_IPM_ITERATIONS} iterations"
            break
        if len(history) > 2 * _STALL and min(history[-_STALL:]) > 0.9 * min(history[:-_STALL]):
            reason = f"the interior point stalled at a relative KKT residual of {kkt:.3g}"
            break
        if not (jnorm(s).min() > 0 and jnorm(u).min() > 0):
            reason = (
                f"the interior point reached the cones' boundary in round-off at a relative "
                f"KKT residual of {kkt:.3g}"
            )
            break
        if progress is not None:
            progress(iterations, kkt)
        mu = gap / degree
        sc = scaling(s, u, s_o, u_o)
        system = ip.factor(sc)
        lam, lam_o = sc.lam, sc.lam_o
        # predictor: the affine direction
        aff = ip.step(sc, system, res, -jordan(lam, lam), -(lam_o**2))
        dx, dt, ds, du, ds_o, du_o = aff
        alpha = min(
            1.0,
            cone_step(s, ds),
            cone_step(u, du),
            orthant_step(s_o, ds_o),
            orthant_step(u_o, du_o),
        )
        gap_aff = float(
            np.einsum("ij,ij->", s + alpha * ds, u + alpha * du)
            + (s_o + alpha * ds_o) @ (u_o + alpha * du_o)
        )
        sigma = min(1.0, max(0.0, gap_aff / gap)) ** 3
        # corrector: centring and the second-order term
        e = np.zeros_like(lam)
        e[:, 0] = 1.0
        cross = jordan(mat(sc.w_inv, ds), mat(sc.w, du))
        r_c = -jordan(lam, lam) - cross + sigma * mu * e
        r_co = -(lam_o**2) - (ds_o / sc.w_o) * (du_o * sc.w_o) + sigma * mu
        dx, dt, ds, du, ds_o, du_o = ip.step(sc, system, res, r_c, r_co)
        alpha = min(
            1.0,
            _STEP
            * min(
                cone_step(s, ds),
                cone_step(u, du),
                orthant_step(s_o, ds_o),
                orthant_step(u_o, du_o),
            ),
        )
        x, t = x + alpha * dx, t + alpha * dt
        s, u = s + alpha * ds, u + alpha * du
        s_o, u_o = s_o + alpha * ds_o, u_o + alpha * du_o
    budget.iterations += iterations
    positions = ip.positions(x)
    problem = convex_problem(model, structure)
    polish, converged = 0, False
    if not math.isfinite(kkt):  # start the polish from the start instead
        positions = x0
    before = budget.iterations
    run = NewtonRun(tolerance, budget, factorizer, progress, [])
    out = None
    if math.isfinite(kkt):
        out = _active_set_polish(ip, problem, positions, u[:, 0], run)
    if out is None or out.status != "converged":
        start_x = positions if out is None else out.x
        out = damped_newton(problem, start_x, run, warm=math.isfinite(kkt))
    polish = budget.iterations - before
    positions, converged, energy = out.x, out.status == "converged", float(out.energy)
    ipm = (
        f"the interior point in {iterations} iterations"
        if done
        else f"the interior point ({reason})"
    )
    if converged:
        reason = f"converged: the convex minimum by {ipm} and {polish} Newton iterations"
    else:
        reason = f"the convex minimum not found: after {ipm}, the Newton polish: {out.reason}"
    return ConvexMinimum(
        positions=positions,
        energy=energy,
        converged=converged,
        reason=reason,
        iterations=iterations,
        polish_iterations=polish,
        factorizations=factorizer.factorizations,
        kkt=kkt,
        history=tuple(history),
    )


def _active_set_polish(ip: InteriorPoint, problem: Problem, x: np.ndarray, forces, run):
    """Newton on the smooth energy of the springs the interior point found taut.

    The relaxed energy has a kink wherever a spring is just taut, and many springs of a
    stiff net are within round-off of it: a damped Newton there crawls. The interior
    point's duals are the spring forces, so they tell the taut springs (a force above
    1e-6 of the largest) from the slack ones; on that set the energy is a smooth sum of
    quadratics and Newton converges fast. The answer is the relaxed minimum when every
    taut spring ends no shorter than its rest length and every slack one no longer;
    otherwise None (the caller goes on with the relaxed energy itself).
    """
    taut = forces > 1e-6 * float(np.max(forces, initial=0.0))
    springs = problem.springs
    smooth = Problem(problem.model, problem.structure, scatter=problem.scatter)
    hint = np.zeros(ip.m_all)
    hint[ip.cone] = np.where(taut, forces, 0.0)
    for _round in range(_ACTIVE_ROUNDS):
        behavior = springs.behavior.copy()
        k = springs.k.copy()
        behavior[ip.cone[taut]] = ELASTIC
        k[ip.cone[~taut]] = 0.0
        smooth.springs = springs._replace(behavior=behavior, k=k)
        out = damped_newton(smooth, x, run, warm=True, hint=hint)
        if out.status != "converged":
            return None
        x, hint = out.x, None
        stretch = out.cache[1][ip.cone] - ip.rest
        wrong = (taut & (stretch < 0)) | (~taut & (stretch > 0))
        if not wrong.any():
            # the relaxed energy's own evaluation at the answer (the same forces)
            energy, _, cache = problem.evaluate(out.x)
            return out._replace(energy=energy, cache=cache)
        taut = taut ^ wrong  # a compressed taut spring goes slack, a stretched slack one taut
    return None


def relaxed_unsupported(model: Model) -> tuple[list[int], str]:
    """Particles the relaxation leaves falling: parts held only through compression-only
    members (which it drops) that carry a net load along an axis nothing restrains.

    Returns the particles (sorted) and a sentence naming them, both empty if none.
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    keep = ~((model.springs_behavior == COMPRESSION_ONLY) & ~model.springs_is_force_density)
    n = model.n_particles
    ends = model.springs_ends[keep]
    graph = sp.coo_matrix((np.ones(len(ends)), (ends[:, 0], ends[:, 1])), shape=(n, n))
    n_parts, labels = connected_components(graph, directed=False)
    restrained = np.zeros((n_parts, 3), bool)
    np.logical_or.at(restrained, labels, model.fixed)
    net = np.zeros((n_parts, 3))
    np.add.at(net, labels, model.external_forces)
    falls = (~restrained) & (np.abs(net) > 1e-12 * load_scale(model))
    bad = np.flatnonzero(falls.any(axis=1))
    if not len(bad):
        return [], ""
    particles = np.flatnonzero(np.isin(labels, bad)).tolist()
    listed = ", ".join(str(i) for i in particles[:8]) + (", …" if len(particles) > 8 else "")
    return particles, (
        f"the convex relaxation has no minimum: {len(particles)} particle"
        f"{'s' if len(particles) != 1 else ''} ({listed}) held only through "
        "compression-only members, which it drops, fall under their loads"
    )


def _own_relaxation(model: Model) -> str:
    """Empty when ``model`` is its own convex relaxation (every spring tension-only or a
    force-density member of q > 0, no other elements), else why not, naming a spring."""
    others = general_sets(element_sets(model))
    if others:
        return f"the model holds {len(others[0])} {others[0].kind!r} elements"
    fd = model.springs_is_force_density
    pushing = pushing_springs(model)
    if len(pushing):
        i = int(pushing[0])
        kind = "elastic" if model.springs_behavior[i] == ELASTIC else "compression-only"
        return f"spring {i} is {kind} (it pushes when shorter than its rest length)"
    bad = np.flatnonzero(fd & ~(model.springs_force_density > 0))
    if len(bad):
        return f"spring {int(bad[0])} is a force-density member of q <= 0"
    return ""


def applies(model: Model) -> bool:
    """True when ``model`` is a net the convex route solves as it is: springs all
    tension-only or force-density members of q > 0 (not all force densities: that model
    is linear), and no other elements. What the session, sweeps and the design's forward
    solves pass ``method="auto"`` for."""
    return model.n_springs > 0 and not model.is_force_density and not _own_relaxation(model)


def solve_from_convex(
    problem: Problem, x: np.ndarray, run: NewtonRun, result, settings, warm, refine
):
    """The ``convex`` and ``auto`` routes of :func:`funicular.solve` (its ``_solve``).

    ``convex``: the model must be its own relaxation (a tension-only net); its minimum is
    the answer, checked for stability like the damped Newton's. ``auto``: the minimum of
    the relaxation, then the damped Newton on the model itself from there and the
    stability check. Where the minimum was found, the report holds it as
    ``energy_bound`` with the :func:`certificate`. None where the damped Newton's own
    route applies instead (``auto`` on a model with no convex relaxation or whose
    relaxation has no minimum, or from a start already near an equilibrium, ``warm``);
    its report then says ``method`` "newton". ``refine(problem, x, run, result, warm, hint,
    check_stability)`` is the static solver's Newton-and-stability-check stage.

    Raises
    ------
    ModelError
        ``convex`` on a model that is not its own relaxation (the message names a spring).
    """
    model, method = problem.model, settings.method
    why = _own_relaxation(model)
    if method == "convex" and why:
        raise ModelError(
            f"method 'convex' solves tension-only nets, and {why}: use method 'auto' "
            "(the convex relaxation, then the damped Newton on the model)"
        )
    relaxable = not general_sets(element_sets(model)) and not np.any(
        model.springs_is_force_density & ~(model.springs_force_density > 0)
    )
    # a part held only through compression-only members: the relaxation has no minimum
    falling = relaxable and bool(relaxed_unsupported(model)[0])
    if warm or not relaxable or falling:
        return None
    minimum = convex_minimum(
        model,
        problem.structure,
        run.factorizer,
        start=x,
        tolerance=run.tolerance,
        budget=run.budget,
        progress=run.progress,
    )
    run.history.extend(minimum.history)
    if not minimum.converged and method == "convex":
        result.iterations = run.budget.iterations
        return _marked(result.equilibrium(minimum.positions, False, minimum.reason), method)
    start = minimum.positions if minimum.converged else x
    answer = refine(problem, start, run, result, minimum.converged, None, settings.check_stability)
    energy = answer.energy if answer.converged else None
    proved, words = certificate(model, minimum, energy)
    report = dataclasses.replace(
        answer.report,
        method=method,
        energy_bound=minimum.energy if minimum.converged else None,
        certificate=words,
        least_energy=bool(answer.report.least_energy or (proved and answer.converged)),
    )
    if method == "convex" and answer.converged:
        report = dataclasses.replace(report, reason=minimum.reason)
    return dataclasses.replace(answer, report=report)


def _marked(answer, method: str):
    """``answer`` with its report's ``method`` set."""
    return dataclasses.replace(answer, report=dataclasses.replace(answer.report, method=method))
