"""A start for shape goals: the parameters that hold the target form in equilibrium.

When the position goals name every free coordinate, the target form x̂ is known in
full, and at that fixed geometry the equilibrium equations are *linear* in the
spring values and the loads: on every free dof

    Σ_s N_s u_s (gathered) = weights + loads,      N_s = a_s + b_s θ_s ,

with θ the rest length (N = k (l̂ − L)), the reciprocal rest length of a spring given
by EA (N = EA (l̂ / L − 1)), the stiffness (N = k (l̂ − L)), the force density
(N = q l̂) or a load component. One bounded sparse linear least-squares problem gives
the θ that balance x̂ best (exactly, when the target is reachable); x̂ is then an
equilibrium of those values, and the optimiser starts there instead of climbing to
it over hundreds of iterations. Support parameters keep their values (moving a
support changes the geometry, which is not linear). A tension-only spring that is a
parameter may not be asked to push (its rest length is bounded by l̂), one that is
not a parameter carries what its values give at x̂.

The start is a proposal: :func:`funicular.design.optimize` takes it only when the
equilibrium it reaches from x̂ has a lower loss than the designer's start.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import scipy.optimize as so
import scipy.sparse as sp

from ..assembly import COMPRESSION_ONLY, TENSION_ONLY, springs_axial_forces
from .goals import TargetPosition
from .parameters import ForceDensity, Load, Parameter, RestLength, Stiffness
from .problem import DesignProblem

__all__ = ["COLUMNS", "TargetStart", "target_form", "target_start"]

_REFINEMENTS = 8
_ACTIVE_SET_ROUNDS = 6


class TargetStart(NamedTuple):
    """The proposed start.

    Attributes
    ----------
    parameters : (P,) float
    positions : (n, 3) float
        The target form (restrained coordinates as the model has them): the forward
        solve's first guess.
    imbalance : float
        Largest out-of-balance force left at the target form, over the load scale
        (0 when the target is reachable).
    """

    parameters: np.ndarray
    positions: np.ndarray
    imbalance: float


def target_form(problem: DesignProblem) -> np.ndarray | None:
    """The target form if the position goals name every free coordinate, else None.

    A coordinate two goals name gets their weighted mean (weights over item counts,
    as in the loss).
    """
    model = problem.model
    free = ~model.fixed
    total = np.zeros((model.n_particles, 3))
    weight = np.zeros((model.n_particles, 3))
    for g in problem.design.goals:
        if not isinstance(g, TargetPosition) or g.weight <= 0:
            continue
        w = g.weight / len(g.index)
        rows, cols = g.index[:, None], g.axis_index[None, :]
        np.add.at(total, (rows, cols), w * g.target)
        np.add.at(weight, (rows, cols), w)
    if not np.all(weight[free] > 0):
        return None
    x = np.where(free, total / np.where(weight > 0, weight, 1.0), problem.base.positions)
    return x


class _Form(NamedTuple):
    """The target form and what every column builder reads of it."""

    problem: DesignProblem
    values: Any  # Values at the current parameters
    lengths: np.ndarray
    u: np.ndarray
    behavior: np.ndarray
    ea_spring: np.ndarray
    size: int  # rows of a column: 3 n


class _Column(NamedTuple):
    """One parameter's unknowns: their columns, bounds and which are 1/L (EA springs)."""

    matrix: sp.csc_matrix
    lower: np.ndarray
    upper: np.ndarray
    on_ea: np.ndarray | None  # None: the unknowns are the values themselves (loads)
    external: np.ndarray  # the external forces once this parameter's part is taken out
    springs: np.ndarray  # springs whose force the column carries (not constants)


def _load_column(form: _Form, e: Parameter, external: np.ndarray) -> _Column | None:
    """A load component is its own unknown: −1 on its dof."""
    external = external.copy()
    external[e.index, e.axis] -= form.values.loads[e.index, e.axis]
    dofs = 3 * e.index + e.axis
    col = sp.csc_matrix(
        (
            -np.ones(len(dofs)),
            (dofs, np.zeros(len(dofs), np.int64) if e.shared else np.arange(len(dofs))),
        ),  # fmt: skip
        shape=(form.size, e.size),
    )
    lower, upper = np.full(e.size, e.lower), np.full(e.size, e.upper)
    return _Column(col, lower, upper, None, external, np.zeros(0, np.int64))


def _rest_length_column(form: _Form, e: Parameter, external: np.ndarray) -> _Column | None:
    """N = b θ + a: θ = L (b = −k, a = k l) or θ = 1/L on EA springs (b = EA l, a = −EA)."""
    s, values, lengths = e.index, form.values, form.lengths
    on_ea = form.ea_spring[s]
    if e.shared and on_ea.any() and not on_ea.all():
        return None
    lo, hi = np.full(len(s), e.lower), np.full(len(s), e.upper)
    ten, comp = form.behavior[s] == TENSION_ONLY, form.behavior[s] == COMPRESSION_ONLY
    cap = lengths[s]
    k = values.k[s]
    b = np.where(on_ea, values.ea[s] * lengths[s], -k)
    a = np.where(on_ea, -values.ea[s], k * lengths[s])
    # a tension-only spring whose every allowed rest length exceeds l is slack at
    # the target whatever its value (no force, no unknown); any other may not push
    # (L ≤ l, so 1/L ≥ 1/l on EA); compression-only likewise the other way round
    slack = (ten & (lo > cap)) | (comp & (hi < cap))
    b, a = np.where(slack, 0.0, b), np.where(slack, 0.0, a)
    ten, comp = ten & ~slack, comp & ~slack
    lo = np.where(on_ea, 1.0 / hi, np.where(comp, np.maximum(lo, cap), lo))
    hi = np.where(on_ea, 1.0 / e.lower, np.where(ten, np.minimum(hi, cap), hi))
    lo = np.where(on_ea & ten, np.maximum(lo, 1.0 / cap), lo)
    hi = np.where(on_ea & comp, np.minimum(hi, 1.0 / cap), hi)
    return _spring_column(form, e, external, b, a, lo, hi, on_ea)


def _stiffness_column(form: _Form, e: Parameter, external: np.ndarray) -> _Column | None:
    """N = k (l − L): b = l − L, a = 0; a cable slack at the target carries nothing."""
    s = e.index
    lo, hi = np.full(len(s), e.lower), np.full(len(s), e.upper)
    ten, comp = form.behavior[s] == TENSION_ONLY, form.behavior[s] == COMPRESSION_ONLY
    extension = form.lengths[s] - form.values.rest[s]
    slack = (ten & (extension < 0)) | (comp & (extension > 0))
    b, a = np.where(slack, 0.0, extension), np.zeros(len(s))
    return _spring_column(form, e, external, b, a, lo, hi, np.zeros(len(s), bool))


def _force_density_column(form: _Form, e: Parameter, external: np.ndarray) -> _Column | None:
    """N = q l: b = l, a = 0."""
    s = e.index
    lo, hi = np.full(len(s), e.lower), np.full(len(s), e.upper)
    b, a = form.lengths[s], np.zeros(len(s))
    return _spring_column(form, e, external, b, a, lo, hi, np.zeros(len(s), bool))


def _spring_column(form, e, external, b, a, lo, hi, on_ea) -> _Column | None:
    """The column of springs whose force is N = b θ + a, θ within [lo, hi]."""
    s, u, forward = e.index, form.u, form.problem.forward
    if e.shared:
        lo, hi = np.array([lo.max()]), np.array([hi.min()])
    if np.any(lo > hi):
        return None
    constant = np.zeros((len(form.lengths), 1))
    constant[s, 0] = a
    external = external - forward.incidence.gather(constant * u)
    owner = np.zeros(len(s), np.int64) if e.shared else np.arange(len(s))
    pull = b[:, None] * u[s]  # spring s's column: −pull at its end i, +pull at its end j
    i, j = forward.ends[s, 0], forward.ends[s, 1]
    rows = np.concatenate([3 * i[:, None] + np.arange(3), 3 * j[:, None] + np.arange(3)])
    data = np.concatenate([-pull, pull])
    cols = np.concatenate([np.repeat(owner, 3), np.repeat(owner, 3)])
    col = sp.csc_matrix((data.ravel(), (rows.ravel(), cols)), shape=(form.size, e.size))
    return _Column(col, lo, hi, on_ea, external, s)


#: One column builder per parameter class that is linear at a fixed geometry (a support
#: moves the geometry, so it has none and keeps its value).
COLUMNS: dict[type, Callable[[_Form, Parameter, np.ndarray], _Column | None]] = {
    RestLength: _rest_length_column,
    Stiffness: _stiffness_column,
    ForceDensity: _force_density_column,
    Load: _load_column,
}


def _builder(e: Parameter):
    for kind in type(e).__mro__:
        if kind in COLUMNS:
            return COLUMNS[kind]
    return None


def target_start(problem: DesignProblem, p: np.ndarray) -> TargetStart | None:
    """Parameters that best balance the target form, starting from ``p``; None if none apply.

    None when the goals do not fix the target form, when no parameter is a spring
    value or a load, or when a shared rest-length entry mixes springs given by EA
    with others (no single linear unknown).
    """
    x = target_form(problem)
    if x is None:
        return None
    parameters = problem.parameters
    if not any(_builder(e) is not None for e in parameters.entries):
        return None
    forward = problem.forward
    values = parameters.apply(problem.base, p)
    x = np.where(problem.model.fixed, values.positions, x)
    d = forward.incidence.diff(x)
    lengths = np.linalg.norm(d, axis=1)
    u = d / np.maximum(lengths, 1e-300)[:, None]
    form = _Form(
        problem, values, lengths, u, problem.model.springs_behavior, ~np.isnan(values.ea),
        3 * len(x),
    )  # fmt: skip

    # the springs and loads that are not parameters: their forces at x are constants
    fixed_spring = np.ones(problem.model.n_springs, bool)
    external = forward.weights + values.loads
    columns, lower, upper, slots = [], [], [], []
    for e, start in zip(parameters.entries, parameters.offsets[:-1], strict=True):
        builder = _builder(e)
        if builder is None:
            continue
        column = builder(form, e, external)
        if column is None:
            return None
        external = column.external
        fixed_spring[column.springs] = False
        columns.append(column.matrix)
        lower.append(column.lower)
        upper.append(column.upper)
        slots.append((e, start, column.on_ea))

    springs = forward.springs(values)
    forces, _ = springs_axial_forces(lengths, springs)
    held = np.where(fixed_spring, forces, 0.0)
    rhs = (external - forward.incidence.gather(held[:, None] * u)).ravel()
    free = np.flatnonzero(~problem.model.fixed.ravel())
    matrix = sp.hstack(columns, format="csr")[free]
    rhs = rhs[free]
    lo, hi = np.concatenate(lower), np.concatenate(upper)
    # scale every column to unit length so that stiffness-sized and load-sized unknowns mix
    norms = np.sqrt(np.asarray(matrix.multiply(matrix).sum(axis=0))).ravel()
    norms = np.where(norms > 0, norms, 1.0)
    scaled = matrix @ sp.diags(1.0 / norms)
    slo, shi = lo * norms, hi * norms
    scaled_theta = _least_squares(scaled, rhs, slo, shi, _theta(slots, p) * norms, forward.backend)
    if scaled_theta is None:
        return None
    theta = np.clip(scaled_theta / norms, lo, hi)
    if not np.all(np.isfinite(theta)):
        return None
    out = np.asarray(p, float).copy()
    at = 0
    for e, start, on_ea in slots:
        part = theta[at : at + e.size]
        at += e.size
        if on_ea is not None and on_ea.any():
            part = np.where(on_ea, 1.0 / part, part)
        out[start : start + e.size] = part
    out = np.clip(out, parameters.lower, parameters.upper)
    imbalance = float(np.abs(matrix @ theta - rhs).max(initial=0.0)) / forward.scale
    return TargetStart(out, x, imbalance)


def _theta(slots: list, p: np.ndarray) -> np.ndarray:
    """The unknowns θ at the current parameters (1/L on springs given by EA)."""
    parts = []
    for e, start, on_ea in slots:
        part = np.asarray(p[start : start + e.size], float)
        if on_ea is not None and on_ea.any():
            part = np.where(on_ea, 1.0 / part, part)
        parts.append(part)
    return np.concatenate(parts)


def _least_squares(A, b, lower, upper, current, backend) -> np.ndarray | None:
    """min ‖A θ − b‖ within the bounds, nearest ``current`` where A leaves θ free.

    The normal equations (AᵀA + μI) θ = Aᵀb + μ θ₀ with a tiny μ (AᵀA is singular
    when some values act on no free coordinate; μ keeps those at their current
    values), factorised, with proximal refinement. A value whose bounds meet is no
    unknown. When values leave their bounds they are held at the bound they crossed
    and the rest solved again (a bounded number of rounds: an active set that only
    grows). Unless that balances exactly, SciPy's bounded ``lsq_linear`` is asked too
    and the better of the two answers.
    """
    A = sp.csc_matrix(A)
    held = lower >= upper  # bounds that meet: the value is given
    theta = np.where(held, lower, np.clip(current, lower, upper))
    found = None
    for _ in range(_ACTIVE_SET_ROUNDS):
        loose = ~held
        if not loose.any():
            found = theta
            break
        rhs = b - A[:, held] @ theta[held] if held.any() else b
        part = _normal_solve(A[:, loose], rhs, theta[loose], backend)
        if part is None:
            break
        theta = theta.copy()
        theta[loose] = part
        low, high = theta < lower, theta > upper
        if not (low.any() or high.any()):
            found = theta
            break
        theta = np.clip(theta, lower, upper)
        held = held | low | high
    scale = max(float(np.abs(b).max(initial=0.0)), 1e-300)
    if found is not None and (
        not held.any() or np.abs(A @ found - b).max(initial=0.0) <= 1e-12 * scale
    ):
        return found  # the unbounded answer, or a bounded one that balances exactly
    loose = ~(lower >= upper)
    out = np.where(loose, 0.0, lower)
    rhs = b - A[:, ~loose] @ out[~loose] if (~loose).any() else b
    result = so.lsq_linear(
        A[:, loose], rhs, bounds=(lower[loose], upper[loose]), method="trf", lsq_solver="lsmr",
        lsmr_tol="auto", max_iter=200, lsmr_maxiter=2000,
    )  # fmt: skip
    if not np.all(np.isfinite(result.x)):
        return found
    out[loose] = result.x
    if found is not None and np.abs(A @ found - b).max() <= np.abs(A @ out - b).max():
        return found
    return out


def _normal_solve(A, b, current, backend) -> np.ndarray | None:
    """The regularised normal equations' solution, refined; None if it cannot be had."""
    from ..linalg import Factorizer

    normal = (A.T @ A).tocsc()
    mu = 1e-10 * max(float(normal.diagonal().max(initial=0.0)), 1e-300)
    try:
        fac = Factorizer(backend).factor(normal + mu * sp.identity(normal.shape[0], format="csc"))
    except Exception:  # noqa: BLE001 — a back end that cannot take it: the bounded solve only
        return None
    if not fac.positive_definite:
        return None
    theta = np.asarray(fac.solve(A.T @ b + mu * current), float).ravel()
    # proximal refinement: each step removes μ's pull where A does act (a bounded number
    # of back-solves; the directions A leaves free stay at ``current``)
    best = np.abs(A @ theta - b).max(initial=0.0)
    for _ in range(_REFINEMENTS):
        trial = theta + np.asarray(fac.solve(A.T @ (b - A @ theta)), float).ravel()
        misfit = np.abs(A @ trial - b).max(initial=0.0)
        if not misfit < best:
            break
        theta, best = trial, misfit
    return theta if np.all(np.isfinite(theta)) else None
