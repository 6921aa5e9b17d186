"""Design by goals: find the parameters whose exact equilibrium meets the goals.

:func:`optimize` drives an optimiser (L-BFGS-B, or :mod:`~funicular.design.gauss_newton`
where it suits, by default; SLSQP or trust-constr when there are constraints) over the
parameter vector of a
:class:`~funicular.design.problem.DesignProblem`: every evaluation is one forward
solve warm-started from the last equilibrium, every gradient one adjoint
back-solve. It reports after each iteration to a callback, stops when asked
(keeping the best point so far) and can start from an earlier optimisation.

``least-squares`` is SciPy's dogleg Gauss–Newton with rectangular trust regions
(``scipy.optimize.least_squares``, method ``dogbox``, bounds kept) on the goals' residuals, whose
Jacobian it never forms: LSMR applies it and its transpose, each product one
back-solve with the equilibrium's factorisation (:meth:`DesignProblem.jacobian_product`
forwards, the adjoint backwards). On shape matching and other goals a reachable
design meets exactly, it converges in a few outer iterations where a quasi-Newton
method takes hundreds; every goal must be a sum of squares (not ``load_path``) and
constraints need SLSQP or trust-constr.

Tension-only and compression-only springs that change state make the loss
non-smooth; an iteration at which the set of slack springs changes is counted,
and when the optimiser then gives up in a line search it is restarted from the
best point with a fresh curvature model (a bounded number of times), so a change
of state never stalls it silently.
"""

from __future__ import annotations

import dataclasses
import os
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import scipy.optimize as so
import scipy.sparse.linalg as spla

from ..errors import ModelError, SolverError
from ..linalg import blas_limit
from ..model import Model
from ..options import DEFAULT, OptimizerOptions, options_from
from ..results import FormState, OptimizationReport, Result, _from
from .goals import TargetPosition
from .goals_file import Design, method_name
from .parameters import model_with
from .problem import DesignProblem, Evaluation, compile_design

__all__ = ["Optimization", "Step", "loss_and_gradient", "optimize"]

_RESTARTS = 3
_EPS = float(np.finfo(float).eps)


class Step(NamedTuple):
    """What the callback receives after each iteration.

    Attributes
    ----------
    iteration : int
    loss : float
    worst : float
        The largest goal error (model units) over the position, force, length,
        equal_force and reaction goals.
    positions : (n, 3) float
        The equilibrium at this iteration.
    parameters : (P,) float
    seconds : float
        Since the optimisation started.
    state_changes : int
        Iterations so far at which a tension- or compression-only spring changed state.
    """

    iteration: int
    loss: float
    worst: float
    positions: np.ndarray
    parameters: np.ndarray
    seconds: float
    state_changes: int


@dataclass(frozen=True)
class Optimization(Result):
    """What :func:`optimize` returns.

    ``state`` is the optimised model's equilibrium form (a
    :class:`~funicular.results.FormState`), ``report`` an
    :class:`~funicular.results.OptimizationReport`: ``converged`` (the optimiser met
    its tolerance and every constraint is met), ``reason`` in words, ``stopped_by``,
    ``iterations`` (optimiser iterations), and SciPy's own message as
    ``optimizer_message``. Besides the fields every result reads straight off
    (:class:`~funicular.results.Result`) and the report's own (``loss``,
    ``loss_initial``, ``history``, ``evaluations``, ``method``, ``stopped``,
    ``state_changes``, ``restarts``, ``start_imbalance``), it holds:

    Attributes
    ----------
    model : Model
        The optimised model: its values are the parameters found, its positions the
        equilibrium (``funicular.solve`` on it reproduces the form).
    equilibrium : Equilibrium
        The optimised model's equilibrium, as :func:`funicular.solve` reports it.
    parameters : (P,) float
        The parameter vector found (the goals file's order).
    parameter_table : list of dict
        Per parameter entry: kind, selection, values, how many sit at a bound.
    goals : list of dict
        Per goal: kind, weight, loss term, worst error before and after (model units).
    constraints : list of dict
        Per constraint: met or violated, worst item and value, violation.
    """

    state: FormState
    report: OptimizationReport
    model: Model
    equilibrium: Any
    parameters: np.ndarray
    parameter_table: list
    goals: list
    constraints: list
    design: Design | None = field(default=None, repr=False)

    method = _from("report", "method", "The optimiser.")
    loss_initial = _from("report", "loss_initial", "Loss of the starting parameters.")
    loss = _from("report", "loss", "Loss of the final parameters.")
    history = _from("report", "history", "Loss at the start(s) and after each iteration.")
    evaluations = _from("report", "evaluations", "Forward solves.")
    stopped = _from("report", "stopped", "Stopped by the caller (the best point so far).")
    state_changes = _from("report", "state_changes", "Iterations that changed slack springs.")
    restarts = _from("report", "restarts", "Restarts after a change of state stalled it.")
    start_imbalance = _from("report", "start_imbalance", "Imbalance of a target-form start.")

    def _details(self) -> dict[str, Any]:
        """The ``optimization`` block of a result file: the report, and these."""
        return {
            "stopped": self.stopped,
            "goals": self.goals,
            "constraints": self.constraints,
            "parameters": self.parameter_table,
        }


class _Stop(Exception):
    """Raised inside the objective to end the optimiser at once."""


def loss_and_gradient(
    model: Model,
    goals: Any,
    params: np.ndarray | None = None,
    *,
    parameters: Any = None,
    constraints: Any = None,
    backend: str | None = None,
) -> tuple[float, np.ndarray]:
    """The loss of ``goals`` at parameters ``params`` and its exact gradient.

    For users who drive their own optimiser. ``params`` defaults to the values the
    model has; its layout is the goals' parameter entries in order (a shared entry
    holds one value, any other one value per selected item).

    Parameters
    ----------
    model : Model
    goals : list of Goal, Design, dict or path
        Goal objects (with ``parameters``), a compiled design, a ``funicular-goals``
        document or a goals file.
    params : (P,) float, optional
    parameters, constraints : list, optional
        With a list of goals: the parameter and constraint objects.
    backend : str, optional

    Returns
    -------
    (float, (P,) ndarray)
    """
    design = compile_design(model, goals, parameters, constraints)
    problem = DesignProblem(model, design, backend=backend)
    p = problem.initial() if params is None else np.asarray(params, float)
    if p.shape != (problem.size,):
        raise ModelError(f"params must have shape ({problem.size},), got {p.shape}")
    return problem.loss_and_gradient(p)


def _worst(design: Design, e: Evaluation) -> float:
    scored = [g.worst(e.quantities) for g in design.goals if g.measures_error]
    return max(scored, default=0.0)


def _goal_report(design: Design, first: Evaluation, last: Evaluation) -> list[dict[str, Any]]:
    return [
        g.report(first.quantities, last.quantities, t0, t)
        for g, t0, t in zip(design.goals, first.terms, last.terms, strict=True)
    ]


def _check_finite(design: Design, e: Evaluation, where: str) -> None:
    """Refuse a loss that overflows: name the goal whose term is not a finite number."""
    for g, term in zip(design.goals, e.terms, strict=True):
        if not np.isfinite(term):
            raise ModelError(
                f"{g.label}: its loss term overflows {where} (weight {g.weight:g}); "
                "give it a smaller weight or a nearer target"
            )


def optimize(
    model: Model,
    goals: Any,
    *,
    parameters: Any = None,
    constraints: Any = None,
    method: str | None = DEFAULT,
    max_iterations: int | None = DEFAULT,
    tolerance: float | None = DEFAULT,
    callback: Callable[[Step], Any] | None = None,
    stop: threading.Event | Callable[[], bool] | None = None,
    warm_start: Optimization | np.ndarray | None = None,
    backend: str | None = DEFAULT,
    blas_threads: int | None = DEFAULT,
    target_start: bool = DEFAULT,
    options: OptimizerOptions | None = None,
    start: Optimization | np.ndarray | None = None,
) -> Optimization:
    """Find the parameters whose equilibrium best meets ``goals``.

    The settings are those of :class:`~funicular.options.OptimizerOptions` (where each
    default is defined): give them as keywords or as ``options``, not both.

    Parameters
    ----------
    model : Model
        The model as drawn; its values are the parameters' start.
    goals : list of Goal, Design, dict or path
        What to reach: goal objects (:class:`~funicular.design.goals.TargetHeight`,
        :class:`~funicular.design.goals.TargetForce` ...), a ``funicular-goals``
        document, a goals file or a compiled :class:`~funicular.design.goals_file.Design`.
    parameters : list of Parameter, optional
        With a list of goals: what the optimiser may change
        (:class:`~funicular.design.parameters.RestLength` ...), each with its bounds.
    constraints : list of Constraint, optional
        With a list of goals: hard bounds
        (:class:`~funicular.design.constraints.ForceConstraint` ...).
    method : {"L-BFGS-B", "SLSQP", "trust-constr", "least-squares", "gauss-newton"}, optional
        Default: the goals' choice, else SLSQP with constraints and without them
        gauss-newton where it suits (:func:`~funicular.design.gauss_newton.prefers_gauss_newton`),
        else L-BFGS-B.
        ``least-squares`` (Gauss–Newton with matrix-free Jacobian products) takes
        bounds only and goals that are sums of squares (every kind but load_path).
    max_iterations, tolerance : optional
        Override the goals' optimiser settings (default 1000 and 1e-12: the relative
        decrease of the loss below which the optimiser stops).
    callback : callable(Step), optional
        Called after every iteration, from the thread that runs the optimisation;
        returning True stops it.
    stop : threading.Event or callable, optional
        Checked at every evaluation; when set the optimisation ends with the best
        point so far (``stopped`` is True).
    warm_start : Optimization or (P,) array, optional
        Go on from here: the parameters (and equilibrium) of an earlier optimisation.
    backend : str, optional
        Sparse back end.
    blas_threads : int or None
        Threads for NumPy's and SciPy's BLAS pools while optimising (default 1: the
        optimiser's small dense products gain nothing from threads, and spinning pools
        on a small machine slow each iteration many times over); None leaves them.
    target_start : bool
        When the position goals name every free coordinate (shape matching), first
        solve for the parameters that hold that target form in equilibrium — one
        linear least-squares problem (:mod:`funicular.design.target_start`) — and
        start there if its equilibrium has a lower loss than the model's values
        (``report.start`` says which start was taken). Ignored with ``warm_start``.
    options : OptimizerOptions, optional
        All the settings at once (instead of the keywords).
    start : Optimization or (P,) array, optional
        The old name of ``warm_start`` (deprecated).

    Returns
    -------
    Optimization
    """
    settings = options_from(OptimizerOptions, options, locals())
    if start is not None:
        if warm_start is not None:
            raise ModelError("warm_start and start are one setting: give warm_start only")
        warnings.warn(
            "optimize(start=...) is now optimize(warm_start=...)", DeprecationWarning, stacklevel=2
        )
        warm_start = start
    with blas_limit(settings.blas_threads, os.cpu_count() or 1):
        what = (goals, parameters, constraints)
        return _optimize(model, what, settings, callback, stop, warm_start)


def _optimize(model, what, settings, callback, stop, start):
    started = time.perf_counter()
    design = compile_design(model, *what)  # (goals, parameters, constraints)
    method = settings.method or design.method or _default_method(design, model)
    method = method_name(method, "method")
    if design.constraints and method in ("L-BFGS-B", "least-squares", "gauss-newton"):
        raise ModelError(
            "constraints need a constrained optimiser (SLSQP or trust-constr); "
            f"{method} takes bounds only"
        )
    if method in ("least-squares", "gauss-newton"):
        for g in design.goals:
            if not g.is_least_squares:
                raise ModelError(
                    f"{g.label}: the {method} method needs every goal to be a sum of "
                    "squares, and a load path is not (use L-BFGS-B)"
                )
    iterations = settings.max_iterations
    iterations = int(design.max_iterations if iterations is None else iterations)
    tol = float(design.tolerance if settings.tolerance is None else settings.tolerance)
    problem = DesignProblem(model, design, backend=settings.backend)
    p0 = problem.initial()
    if isinstance(start, Optimization):
        design = _same_units(design, start.design)
        problem = DesignProblem(model, design, backend=settings.backend)
        if start.equilibrium is not None:
            problem.forward.last = np.asarray(start.equilibrium.positions, float)
        start = start.parameters
    if start is not None:
        p0 = np.asarray(start, float)
        if p0.shape != (problem.size,):
            raise ModelError(f"warm_start must have shape ({problem.size},), got {p0.shape}")
        p0 = np.clip(p0, problem.parameters.lower, problem.parameters.upper)
    first = problem.evaluate(p0)
    _check_finite(design, first, "at the start")
    run = _Run(problem, design, first, callback, stop, started)
    if start is not None:
        run.start_kind = "warm start"
    elif settings.target_start:
        p0 = run.take_target_start(p0)
    ending = run.minimize(method, p0, iterations, tol)
    return _finish(model, design, problem, run, method, ending, started)


def _same_units(design: Design, earlier: Design | None) -> Design:
    """``design`` with the goals' scales of ``earlier`` where it has the same goals.

    Going on from an earlier optimisation of a model whose equilibrium has changed,
    the scales stay those of the first start, so that the losses go on from the
    same numbers.
    """
    if earlier is None or len(earlier.goals) != len(design.goals):
        return design
    pairs = list(zip(design.goals, earlier.goals, strict=True))
    if any(type(g) is not type(e) or not np.array_equal(g.index, e.index) for g, e in pairs):
        return design
    return dataclasses.replace(design, goals=[g.with_unit(e.unit) for g, e in pairs])


def _default_method(design: Design, model: Model) -> str:
    from .gauss_newton import prefers_gauss_newton

    if design.constraints:
        return "SLSQP"
    return "gauss-newton" if prefers_gauss_newton(design, model) else "L-BFGS-B"


class _Run:
    """The state of one optimisation: scaling, best point, history, state changes."""

    def __init__(self, problem, design, first, callback, stop, started) -> None:
        self.problem = problem
        self.design = design
        self.first = first
        self.callback = callback
        self.stop = stop
        self.started = started
        # the optimiser works on z = p / scale and loss / loss0, both near 1; each entry is
        # scaled by its values' typical size (one scale per entry: its slots share units)
        p0 = first.p
        parameters = problem.parameters
        self.scale = np.ones(len(p0))
        for e, start, stop in zip(
            parameters.entries, parameters.offsets[:-1], parameters.offsets[1:], strict=True
        ):
            size = float(np.median(np.abs(p0[start:stop])))
            if not size > 0:
                lo, hi = float(np.min(e.lower)), float(np.max(e.upper))
                size = hi - lo if np.isfinite(hi - lo) and hi > lo else 1.0
            self.scale[start:stop] = size
        # every method sees the loss relative to the start's: SciPy's tolerances on the
        # objective (L-BFGS-B's ftol is relative only above 1) then read as "the loss
        # changed by less than tol of itself", whatever the goals' scales make of its size
        self.loss_scale = 1.0
        if first.loss > 0 and np.isfinite(first.loss):
            self.loss_scale = first.loss
        self.history = [first.loss]
        self.iterations = 0
        self.state_changes = 0
        self.restarts = 0
        self.stopped = False
        self.best = first
        self.active = first.state.active.copy()
        self.feasibility = 1e-9
        self.start_kind = "model"
        self.imbalance: float | None = None

    def target_met(self) -> bool:
        """The start balances the target form and the goals are position goals only: loss 0."""
        return (
            self.start_kind == "target form"
            and self.imbalance is not None
            and self.imbalance <= 1e-9
            and all(isinstance(g, TargetPosition) for g in self.design.goals)
        )

    def take_target_start(self, p0: np.ndarray) -> np.ndarray:
        """Start from the parameters that balance the target form, if they do better."""
        from .target_start import target_start

        proposal = target_start(self.problem, p0)
        if proposal is None:
            return p0
        forward = self.problem.forward
        forward.last = proposal.positions
        try:
            e = self.problem.evaluate(proposal.parameters)
        except SolverError:
            e = None
        if (
            e is None
            or not e.loss < self.first.loss
            or self._feasible(e) > self._feasible(self.first)
        ):
            forward.last = self.first.state.positions
            return p0
        self.best = e
        self.history.append(e.loss)
        self.active = e.state.active.copy()
        self.start_kind = "target form"
        self.imbalance = proposal.imbalance
        return e.p.copy()

    # scaled functions -------------------------------------------------
    def p(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(z, float) * self.scale

    def _stop_requested(self) -> bool:
        s = self.stop
        if s is not None and (s.is_set() if hasattr(s, "is_set") else s()):
            self.stopped = True
        return self.stopped

    def _check_stop(self) -> None:
        """Inside an evaluation: end the optimiser at once."""
        if self._stop_requested():
            raise _Stop

    def fun(self, z):
        self._check_stop()
        e = self.problem.evaluate(self.p(z))
        return e.loss / self.loss_scale

    def jac(self, z):
        return self.problem.gradient(self.p(z)) * self.scale / self.loss_scale

    def fun_and_jac(self, z):
        try:
            return self.fun(z), self.jac(z)
        except SolverError:
            # no equilibrium there (a force-density system gone singular): an infinitely bad
            # point, so that the line search steps back from it
            return np.inf, np.zeros(len(z))

    def cons(self, z):
        self._check_stop()
        return self.problem.constraint_rows(self.p(z))

    def cons_jac(self, z):
        return self.problem.constraint_jacobian(self.p(z)) * self.scale[None, :]

    def _feasible(self, e: Evaluation) -> float:
        if not self.design.constraints:
            return 0.0
        rows = np.concatenate([c.rows(e.quantities) for c in self.design.constraints])
        return max(0.0, -float(rows.min(initial=0.0)))

    def iterate(self, z) -> None:
        """After each accepted iteration: history, best, state changes, callback."""
        e = self.problem.evaluate(self.p(z))
        self.iterations += 1
        self.history.append(e.loss)
        if not np.array_equal(e.state.active, self.active):
            self.state_changes += 1
            self.active = e.state.active.copy()
        v, vb = self._feasible(e), self._feasible(self.best)
        if (v <= self.feasibility and (vb > self.feasibility or e.loss <= self.best.loss)) or (
            v < vb and vb > self.feasibility
        ):
            self.best = e
        if self.callback is not None:
            step = Step(
                iteration=self.iterations,
                loss=e.loss,
                worst=_worst(self.design, e),
                positions=e.state.positions,
                parameters=e.p,
                seconds=time.perf_counter() - self.started,
                state_changes=self.state_changes,
            )
            if self.callback(step) is True:
                self.stopped = True
        if self._stop_requested():
            raise StopIteration  # after an iteration: SciPy's own way to end it

    # the optimiser ----------------------------------------------------
    def minimize(self, method: str, p0: np.ndarray, iterations: int, tol: float) -> _Ending:
        z = p0 / self.scale
        lower, upper = self.problem.parameters.lower, self.problem.parameters.upper
        bounds = so.Bounds(lower / self.scale, upper / self.scale)
        while True:
            budget = iterations - self.iterations
            changes_before = self.state_changes

            def callback(intermediate_result):
                self.iterate(intermediate_result.x)

            try:
                res = self._call(method, z, bounds, budget, tol, callback)
            except _Stop:
                return _STOPPED
            if self.stopped:
                return _STOPPED
            z = self.best.p / self.scale
            message, success = str(res.message), bool(res.success)
            if method == "trust-constr" and res.status in (1, 2):
                success = True
            upper_reason = message.upper()
            stalled = not success and ("ABNORMAL" in upper_reason or "LINE SEARCH" in upper_reason)
            if stalled and self.target_met():
                return _Ending(
                    "the target form is an equilibrium of the parameters found (out of balance "
                    f"by {self.imbalance:.1e} of the load scale): every goal is met, and no "
                    "step lowers the loss further",
                    True,
                    "target_met",
                    message,
                )
            if (
                stalled
                and self.state_changes > changes_before
                and self.restarts < _RESTARTS
                and self.iterations < iterations
            ):
                self.restarts += 1  # a change of state broke the curvature model: start afresh
                continue
            spent = self.iterations >= iterations
            status = int(getattr(res, "status", 0) or 0)
            how = _Stopping(method, status, tol, iterations, _falling(self.history))
            return _ending(message, success, stalled, spent, how)

    def _call(self, method, z, bounds, budget, tol, callback):
        self.problem.evaluate(self.p(z))
        if method == "least-squares":
            return self._least_squares(z, bounds, budget, tol)
        if method == "gauss-newton":
            from .gauss_newton import minimize_design

            return minimize_design(self, z, bounds, budget, tol)
        if method == "L-BFGS-B":
            return so.minimize(
                self.fun_and_jac,
                z,
                jac=True,
                method="L-BFGS-B",
                bounds=bounds,
                callback=callback,
                options={"maxiter": max(budget, 1), "ftol": tol, "gtol": tol},
            )
        constraints = []
        if self.design.constraints:
            if method == "SLSQP":
                constraints = [{"type": "ineq", "fun": self.cons, "jac": self.cons_jac}]
            else:
                constraints = [so.NonlinearConstraint(self.cons, 0.0, np.inf, jac=self.cons_jac)]
        if method == "SLSQP":
            return so.minimize(
                self.fun_and_jac,
                z,
                jac=True,
                method="SLSQP",
                bounds=bounds,
                constraints=constraints,
                callback=callback,
                options={"maxiter": max(budget, 1), "ftol": tol},
            )
        return so.minimize(
            self.fun_and_jac,
            z,
            jac=True,
            hess=so.BFGS(),
            method="trust-constr",
            bounds=bounds,
            constraints=constraints,
            callback=callback,
            options={"maxiter": max(budget, 1), "gtol": tol, "xtol": tol},
        )

    def _least_squares(self, z, bounds, budget, tol):
        """Gauss–Newton in box trust regions, its Jacobian applied by back-solves."""
        problem = self.problem
        root = np.sqrt(self.loss_scale)
        size, rows = problem.size, problem.n_residuals
        calls = [0]

        def fun(z):
            self._check_stop()
            try:
                return problem.residuals(self.p(z)) / root
            except SolverError:
                return np.full(rows, np.inf)  # no equilibrium there: the step is refused

        def jac(z):
            if calls[0]:  # SciPy asks for the Jacobian once per accepted step, the last too
                self.iterate(z)
                if self.iterations - start >= budget:
                    raise _Budget
            calls[0] += 1
            p = self.p(z)
            return spla.LinearOperator(
                (rows, size),
                matvec=lambda v: problem.jacobian_product(p, np.ravel(v) * self.scale) / root,
                rmatvec=lambda u: (
                    problem.jacobian_transpose_product(p, np.ravel(u)) * self.scale / root
                ),
                dtype=float,
            )

        start = self.iterations
        try:
            res = so.least_squares(
                fun,
                np.clip(z, bounds.lb, bounds.ub),
                jac=jac,
                bounds=(bounds.lb, bounds.ub),
                method="dogbox",  # bounds as an active set: far faster than TRF's
                tr_solver="lsmr",  # scaling when they are inactive, as in most designs
                x_scale=1.0,
                ftol=max(tol, _EPS),  # SciPy takes no tolerance below machine epsilon
                xtol=max(tol, _EPS),
                gtol=max(tol, _EPS),
                max_nfev=4 * budget + 10,
            )
        except _Budget:
            return _Result(f"reached max_iterations ({budget})", False, 0)
        except StopIteration:
            return _Result("stopped by the caller", False, 0)
        return _Result(str(res.message), bool(res.status > 0), int(res.status))


class _Ending(NamedTuple):
    """How the optimiser ended: our words, success, the rule, and SciPy's own message."""

    reason: str
    success: bool
    stopped_by: str
    message: str


_STOPPED = _Ending(
    "stopped by the caller; the result is the best point so far", False, "caller", ""
)


class _Stopping(NamedTuple):
    """What the words of an ending need: the method, its status, tolerance, bound, trend."""

    method: str
    status: int
    tol: float
    bound: int
    falling: float | None  # the loss's mean fall per iteration at the end (a fraction)


def _falling(history: list[float], last: int = 10) -> float | None:
    """The loss's mean relative fall per iteration over its ``last`` iterations (None: no data)."""
    h = [float(v) for v in history if np.isfinite(v)]
    k = min(last, len(h) - 1)
    if k < 1 or not h[-1 - k] > 0:
        return None
    return 1.0 - (max(h[-1], 0.0) / h[-1 - k]) ** (1.0 / k)


def _percent(fraction: float) -> str:
    """A fraction as a percentage with two significant digits: 0.003 -> '0.3 %'."""
    return f"{100.0 * fraction:.2g} %"


def _converged_words(message: str, how: _Stopping) -> str:
    """Which test ended a converged run, in words (SciPy's message read, never shown)."""
    tol, upper = f"{how.tol:g}", message.upper()
    if how.method == "least-squares":
        return {
            1: f"converged: the loss's gradient fell below {tol}",
            2: f"converged: the loss changed by less than {tol} of itself",
            3: f"converged: the step changed the parameters by less than {tol} of themselves",
            4: f"converged: the loss changed by less than {tol} of itself and the step "
            "was as small",
        }.get(how.status, f"converged: the loss changed by less than {tol} of itself")
    if how.method == "trust-constr":
        if how.status == 2:
            return f"converged: the step fell below {tol} (the parameters scaled to 1)"
        return f"converged: the gradient of the loss and constraints fell below {tol}"
    if "GRADIENT" in upper:
        return (
            f"converged: the loss's gradient fell below {tol} (the loss measured against "
            "its start value, the parameters scaled to 1)"
        )
    return f"converged: the loss changed by less than {tol} of its start value in an iteration"


def _ending(message: str, success: bool, stalled: bool, spent: bool, how: _Stopping) -> _Ending:
    """The :class:`_Ending` of an optimiser that returned ``message``, in our words."""
    if success:
        return _Ending(_converged_words(message, how), True, "converged", message)
    if spent:
        reason = f"iteration limit {how.bound} reached"
        if how.falling is not None and how.falling > 0:
            reason += f": the loss was still falling by {_percent(how.falling)} per iteration"
        elif how.falling is not None:
            reason += ": the loss had stopped falling"
        return _Ending(reason, False, "max_iterations", message)
    if stalled:
        return _Ending(
            "stalled: no step along the search direction lowered the loss (the loss is not "
            "smooth there, or the tolerance is below its round-off)",
            False,
            "optimizer",
            message,
        )
    return _Ending(
        "the optimiser stopped short of its tolerance (the result file keeps its own "
        "message as optimizer_message)",
        False,
        "optimizer",
        message,
    )


class _Budget(Exception):
    """The least-squares iterations reached their bound."""


class _Result(NamedTuple):
    message: str
    success: bool
    status: int


def _finish(model, design, problem, run, method, ending, started) -> Optimization:
    from ..solvers.static import solve

    best = run.best
    last = best  # the point shown as best, not a fresh solve (which may find another form)
    _check_finite(design, last, "at the result")
    values = design.parameters.written(model, last.values)
    optimised = model_with(model, values, last.state.positions)
    warm = None if optimised.is_force_density else last.state.positions  # linear: no start
    equilibrium = solve(optimised, warm_start=warm, backend=problem.forward.backend)
    constraints = [c.report(last.quantities) for c in design.constraints]
    met = all(c["met"] for c in constraints)
    reason = ending.reason
    if run.state_changes:
        reason += (
            f" ({run.state_changes} iteration(s) changed which springs are slack"
            + (f"; restarted {run.restarts} time(s)" if run.restarts else "")
            + ")"
        )
    if not met:
        bad = [str(c["constraint"]) for c in constraints if not c["met"]]
        reason += "; constraint(s) violated: " + ", ".join(bad)
    report = OptimizationReport(
        converged=bool(ending.success and met and not run.stopped),
        reason=reason,
        iterations=run.iterations,
        residual=equilibrium.residual,
        relative_residual=equilibrium.relative_residual,
        seconds=time.perf_counter() - started,
        backend=equilibrium.backend,
        stopped_by="caller" if run.stopped else ending.stopped_by,
        method=method,
        loss_initial=run.first.loss,
        loss=last.loss,
        history=tuple(run.history),
        evaluations=problem.evaluations,
        optimizer_message=ending.message,
        state_changes=run.state_changes,
        restarts=run.restarts,
        start=run.start_kind,
        start_imbalance=run.imbalance,
    )
    return Optimization(
        state=equilibrium.state,
        report=report,
        model=optimised,
        equilibrium=equilibrium,
        parameters=best.p.copy(),
        parameter_table=design.parameters.table(best.p),
        goals=_goal_report(design, run.first, last),
        constraints=constraints,
        design=design,
    )
