"""Gauss–Newton steps on the goals' residuals, bounds kept: a projected Levenberg–Marquardt.

Every goal but ``load_path`` is a sum of squares, so the loss is ‖r(p)‖² of a residual
vector r, and near the optimum its Hessian is close to 2 JᵀJ with J = ∂r/∂p. Each
outer iteration solves, on the parameters that are free to move,

    (JᵀJ + μ I) δ = −Jᵀ r ,

by conjugate gradients on these normal equations, truncated once the residual of the
inner solve is a fraction of the gradient (a Newton–CG forcing term). J is never
formed: J·v is one tangent back-solve with the equilibrium's factorisation
(:meth:`~funicular.design.problem.DesignProblem.jacobian_product`), Jᵀ·u one adjoint
back-solve with the same factorisation
(:meth:`~funicular.design.problem.DesignProblem.jacobian_transpose_product`), so an
inner iteration costs two triangular solves and no factorisation.

Bounds: a parameter at a bound whose gradient pushes it outwards is held there for
the iteration (the step is computed on the others), and the step is projected onto
the box, so every trial point lies inside the bounds. The damping μ is Nielsen's
rule: it falls after a step whose actual decrease of the loss agrees with the one the
linear model predicts and rises (doubling its factor) after a refused one; as μ grows
the step turns into a short projected steepest-descent step, which lowers the loss
wherever the projected gradient is not zero. A step is accepted only when the loss
falls, so the loss never rises between accepted iterates.

It stops when an accepted step lowers the loss by less than ``tolerance`` of itself
(or the next step, refused, was predicted to lower it by less than that or its
round-off),
when the step becomes smaller than ``tolerance`` of the parameters, when the gradient
(but for parameters it pushes against their bound) is below ``tolerance`` of the loss
(in the scaled parameters), at the iteration bound, or after a bounded
number of refused steps in a row (μ out of range: no step lowers the loss).

The functions work on the scaled parameters z = p / scale of
:mod:`funicular.design.optimize` and report each accepted step to it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg as sl

from ..errors import SolverError
from .goals import zero_cotangent

__all__ = [
    "GaussNewtonResult",
    "dense_jacobian",
    "gauss_newton",
    "minimize_design",
    "prefers_gauss_newton",
    "projected_gradient",
]

#: Refused steps in a row before the method gives up (μ grows at least 2× per refusal).
MAX_REFUSALS = 40

#: A decrease below this fraction of the loss is lost in its round-off.
ROUND_OFF = 1e-13

#: The largest Jacobian (residuals × parameters) formed densely; larger ones are applied.
DENSE_ENTRIES = 250_000

#: Rounds per step that send parameters whose step crosses a bound to that bound.
CAP_ROUNDS = 3

#: Inner conjugate-gradient iterations per step (and at most the number of free parameters).
MAX_INNER = 60


class GaussNewtonResult(NamedTuple):
    """How :func:`gauss_newton` ended.

    Attributes
    ----------
    message : str
        Why it stopped, in words.
    success : bool
        A convergence test was met (not the iteration bound, not a stall).
    status : int
        1 converged (loss), 2 converged (step), 3 converged (gradient),
        0 iteration bound, −1 no step lowers the loss, −2 stopped by the caller.
    z : (P,) float
        The last accepted point (scaled parameters).
    iterations : int
        Accepted steps.
    inner : int
        Conjugate-gradient iterations over all steps.
    """

    message: str
    success: bool
    status: int
    z: np.ndarray
    iterations: int
    inner: int


def projected_gradient(z: np.ndarray, g: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """P(z − g) − z: the gradient's part that the box ``[lb, ub]`` lets the point follow.

    >>> projected_gradient(np.array([0.0, 0.5]), np.array([1.0, 1.0]), np.zeros(2), np.ones(2))
    array([ 0. , -0.5])
    """
    return np.clip(z - g, lb, ub) - z


def _held(z: np.ndarray, g: np.ndarray, lb: np.ndarray, ub: np.ndarray, margin: float):
    """Parameters within ``margin`` of a bound that the gradient pushes towards it.

    Bertsekas' ε-active set: such a parameter takes a gradient step, which the box
    stops at the bound, rather than a curvature step that the projection would cut short.
    """
    return ((z <= lb + margin) & (g > 0)) | ((z >= ub - margin) & (g < 0))


def _cg(
    normal: Callable[[np.ndarray], np.ndarray],
    b: np.ndarray,
    free: np.ndarray,
    forcing: float,
    limit: int,
) -> tuple[np.ndarray, int]:
    """CG on ``normal(x) = b`` restricted to ``free``; stops at ``forcing``·‖b‖ or ``limit``."""
    x = np.zeros_like(b)
    size = float(np.abs(np.where(free, b, 0.0)).max(initial=0.0))
    if not size > 0:
        return x, 0
    r = np.where(free, b, 0.0) / size  # (scaled: the squares of a huge gradient do not overflow)
    d = r.copy()
    rr = float(r @ r)
    goal = (forcing**2) * rr
    count = 0
    for count in range(1, limit + 1):
        q = np.where(free, normal(d), 0.0)
        curvature = float(d @ q)
        if not curvature > 0:  # round-off: the operator is positive definite (μ > 0)
            count -= 1
            break
        alpha = rr / curvature
        x += alpha * d
        r -= alpha * q
        rr_new = float(r @ r)
        if rr_new <= goal:
            break
        d = r + (rr_new / rr) * d
        rr = rr_new
    return x * size, count


def _dense_step(jac: np.ndarray, b: np.ndarray, free: np.ndarray, mu: float) -> np.ndarray:
    """(J_FᵀJ_F + μ I) δ_F = b_F on ``free`` by Cholesky, δ zero elsewhere."""
    step = np.zeros(len(b))
    f = np.flatnonzero(free)
    if len(f):
        jf = jac[:, f]
        a = jf.T @ jf
        a[np.diag_indices_from(a)] += mu
        try:
            step[f] = sl.cho_solve(sl.cho_factor(a), b[f])
        except np.linalg.LinAlgError:  # μ below round-off of a singular JᵀJ: solve it anyway
            step[f] = np.linalg.lstsq(a, b[f], rcond=None)[0]
    return step


def gauss_newton(
    residuals: Callable[[np.ndarray], np.ndarray],
    jvp: Callable[[np.ndarray, np.ndarray], np.ndarray],
    vjp: Callable[[np.ndarray, np.ndarray], np.ndarray],
    z0: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    *,
    max_iterations: int,
    tolerance: float,
    accepted: Callable[[np.ndarray, float], Any] | None = None,
    jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
) -> GaussNewtonResult:
    """Minimise ‖r(z)‖² over the box ``[lb, ub]`` by projected Levenberg–Marquardt steps.

    Parameters
    ----------
    residuals : callable
        z → (R,) residuals; raises :class:`~funicular.errors.SolverError` where there is
        no equilibrium (the step is then refused). The point asked last is the one the
        products below are taken at.
    jvp, vjp : callable
        (z, v) → J(z)·v (R,) and (z, u) → J(z)ᵀ·u (P,), at the point last given to
        ``residuals``.
    z0 : (P,) float
        The start (clipped into the box).
    lb, ub : (P,) float
        The bounds (±inf where open).
    max_iterations : int
        Bound on the accepted steps (≥ 0).
    tolerance : float
        Relative decrease of the loss, and relative size of the step, below which it stops.
    accepted : callable, optional
        Called with (z, loss) after each accepted step; raising ``StopIteration`` ends the
        run (status −2).
    jacobian : callable, optional
        z → the dense (R, P) Jacobian at the point last given to ``residuals``. Given, each
        step is the exact damped Gauss–Newton step (a Cholesky solve of the normal
        equations on the free parameters) and the products use it; else the inner solve
        is conjugate gradients with ``jvp`` and ``vjp``.

    Returns
    -------
    GaussNewtonResult
    """
    lb = np.asarray(lb, float)
    ub = np.asarray(ub, float)
    z = np.clip(np.asarray(z0, float), lb, ub)
    r = residuals(z)
    loss = float(r @ r)
    mu: float | None = None
    nu = 2.0
    iterations = inner = refusals = 0
    noise = max(float(tolerance), ROUND_OFF)
    dense = None
    if jacobian is not None:
        dense = jacobian(z)

        def jvp(z, v):
            return dense @ v

        def vjp(z, u):
            return u @ dense

    g = vjp(z, r)
    while True:
        if loss == 0.0:
            return GaussNewtonResult(
                "converged: every residual is zero", True, 1, z, iterations, inner
            )
        pushing = np.where(_held(z, g, lb, ub, 0.0), 0.0, g)  # the bounds let it move so
        if float(np.abs(pushing).max(initial=0.0)) <= tolerance * loss:
            return GaussNewtonResult(
                f"converged: the gradient the bounds let act is below {tolerance:g} of the loss",
                True,
                3,
                z,
                iterations,
                inner,
            )
        if iterations >= max_iterations:
            return GaussNewtonResult(
                f"iteration limit {max_iterations} reached", False, 0, z, iterations, inner
            )
        unit = g / float(np.abs(g).max())  # (scaled: a huge loss's squares do not overflow)
        jg = jvp(z, unit)
        curvature = float(jg @ jg) / float(unit @ unit)  # JᵀJ along the gradient
        curvature = curvature if np.isfinite(curvature) and curvature > 0 else 1.0
        margin = min(1e-2, float(np.abs(projected_gradient(z, g / curvature, lb, ub)).max()))
        held = _held(z, g, lb, ub, margin)
        free = ~held
        gf = np.where(free, g, 0.0)
        if mu is None:
            mu = 1e-3 * curvature

        def normal(v, mu=mu, z=z):
            return vjp(z, jvp(z, v)) + mu * v

        # the step on the free parameters; one that would cross its bound is sent to the
        # bound instead, and the others' step solved again with it (a bounded few rounds)
        capped = np.zeros(len(z))
        for round_ in range(CAP_ROUNDS + 1):
            b = -gf
            if np.any(capped):
                b = b - vjp(z, jvp(z, capped))
            if dense is not None:
                step = _dense_step(dense, b, free, mu)
            else:
                norm = float(np.sqrt(np.where(free, b, 0.0) @ np.where(free, b, 0.0)))
                forcing = min(0.1, np.sqrt(norm / max(np.sqrt(loss), 1e-300)))
                step, count = _cg(normal, b, free, forcing, min(MAX_INNER, int(free.sum())))
                inner += count
            wanted = z + step
            crossing = free & ((wanted < lb) | (wanted > ub))
            if round_ == CAP_ROUNDS or not np.any(crossing):
                break
            capped[crossing] = np.clip(wanted, lb, ub)[crossing] - z[crossing]
            free = free & ~crossing
        # a held parameter takes a damped gradient step, which the box stops at its bound
        move = np.where(held, -g / (curvature + mu), np.where(free, step, capped))
        trial_z = np.clip(z + move, lb, ub)
        s = trial_z - z
        js = jvp(z, s)
        predicted = -float(2.0 * (r @ js) + js @ js)  # ‖r‖² − ‖r + J s‖²
        try:
            trial_r = residuals(trial_z)
            trial = float(trial_r @ trial_r)
        except SolverError:
            trial_r, trial = None, np.inf
        actual = loss - trial
        if trial_r is not None and np.isfinite(trial) and actual > 0 and predicted > 0:
            rho = actual / predicted
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            refusals = 0
            z, r, previous, loss = trial_z, trial_r, loss, trial
            iterations += 1
            if accepted is not None:
                try:
                    accepted(z, loss)
                except StopIteration:
                    return GaussNewtonResult(
                        "stopped by the caller", False, -2, z, iterations, inner
                    )
            if actual <= tolerance * previous:
                return GaussNewtonResult(
                    f"converged: the last step lowered the loss by less than {tolerance:g} "
                    "of itself",
                    True,
                    1,
                    z,
                    iterations,
                    inner,
                )
            if float(np.abs(s).max()) <= tolerance * (float(np.abs(z).max()) + tolerance):
                return GaussNewtonResult(
                    f"converged: the step was smaller than {tolerance:g} of the parameters",
                    True,
                    2,
                    z,
                    iterations,
                    inner,
                )
            if jacobian is not None:
                dense = jacobian(z)
            g = vjp(z, r)
            continue
        refusals += 1
        if refusals == 1 and float(np.abs(s).max()) <= noise * (float(np.abs(z).max()) + noise):
            residuals(z)  # the products' point again: the last accepted one
            return GaussNewtonResult(
                f"converged: the next step, smaller than {noise:g} of the parameters, did not "
                "lower the loss (it is flat to round-off there)",
                True,
                2,
                z,
                iterations,
                inner,
            )
        if refusals == 1 and trial_r is not None and 0.0 < predicted <= noise * loss:
            residuals(z)  # the products' point again: the last accepted one
            return GaussNewtonResult(
                f"converged: the next step would lower the loss by less than {noise:g} of "
                "itself, and did not lower it",
                True,
                1,
                z,
                iterations,
                inner,
            )
        if refusals > MAX_REFUSALS or not np.isfinite(mu * nu):
            residuals(z)  # the products' point again: the last accepted one
            return GaussNewtonResult(
                f"stalled: {MAX_REFUSALS} steps in a row did not lower the loss (it is not "
                "smooth there, or the tolerance is below its round-off)",
                False,
                -1,
                z,
                iterations,
                inner,
            )
        mu *= nu
        nu *= 2.0
        if dense is None:
            residuals(z)  # the factorisation of the accepted point, for the next products


def dense_jacobian(problem: Any, p: np.ndarray, chunk: int = 128) -> np.ndarray:
    """d(residuals)/dp (R, P) of a DesignProblem: one adjoint per residual, in blocks."""
    e = problem.evaluate(p)
    n, m = problem.model.n_particles, problem.model.n_springs
    rows = problem.n_residuals
    blocks = []
    for first in range(0, rows, chunk):
        last = min(rows, first + chunk)
        unit = np.eye(rows)[first:last]
        cot = zero_cotangent(n, m, (last - first,))
        start = 0
        for g in problem.design.goals:
            stop = start + g.n_residuals
            g.add_residual_cotangent(unit[:, start:stop], cot)
            start = stop
        blocks.append(problem._pull(e, cot))
    return np.vstack(blocks) if blocks else np.zeros((0, problem.size))


def prefers_gauss_newton(design: Any, model: Any) -> bool:
    """Whether ``gauss-newton`` is the default method for ``design`` (without constraints).

    Where it measured faster than L-BFGS-B (``benchmarks/bench_optimize.py``): a
    force-density model (a smooth loss: no spring changes state) whose goals are all sums
    of squares, with a Jacobian small enough to form (residuals × parameters at most
    :data:`DENSE_ENTRIES`) or only position goals (shape matching, whose residuals vanish
    at the optimum, where Gauss–Newton converges fastest). On larger nets with force or
    length goals that no design meets the truncated inner solves cost more than
    L-BFGS-B's many cheap iterations.
    """
    from .goals import TargetPosition

    goals = design.goals
    if not goals or not model.is_force_density or not all(g.is_least_squares for g in goals):
        return False
    rows = sum(g.n_residuals for g in goals)
    if rows * design.parameters.size <= DENSE_ENTRIES:
        return True
    return all(isinstance(g, TargetPosition) for g in goals)


def minimize_design(run: Any, z: np.ndarray, bounds: Any, budget: int, tol: float):
    """:func:`gauss_newton` on an optimisation's design (``run``: optimize's state).

    ``run.problem`` gives the residuals and the products, ``run.scale`` the scaling of
    the parameters, ``run.iterate`` is told of every accepted step; returns the
    :class:`GaussNewtonResult` (its ``message`` and ``success`` are what optimize reads).
    """
    problem, scale = run.problem, run.scale

    def residuals(z):
        run._check_stop()
        return problem.residuals(z * scale)

    def jvp(z, v):
        return problem.jacobian_product(z * scale, v * scale)

    def vjp(z, u):
        return problem.jacobian_transpose_product(z * scale, u) * scale

    return gauss_newton(
        residuals,
        jvp,
        vjp,
        z,
        bounds.lb,
        bounds.ub,
        max_iterations=max(int(budget), 0),
        tolerance=tol,
        accepted=lambda z, loss: run.iterate(z),
        jacobian=(
            (lambda z: dense_jacobian(problem, z * scale) * scale)
            if problem.n_residuals * problem.size <= DENSE_ENTRIES
            else None
        ),
    )
