"""What the solvers return: a state and a report, one family for solve, simulate and optimize.

Every result (:class:`~funicular.solvers.static.Equilibrium`,
:class:`~funicular.solvers.dynamics.Simulation`,
:class:`~funicular.design.optimize.Optimization`) is a :class:`Result`: a
:class:`FormState` (positions, velocities where there are any, spring forces and lengths,
support reactions) and a :class:`Report` (converged, ``reason`` in words, iterations,
residual, relative residual, seconds, back end, and what stopped it), with
:meth:`Result.to_dict` for the result file. Each solver's report is a subclass of
:class:`Report` that adds that solver's own fields. The commonest fields read straight
off the result (``result.positions``, ``result.converged``), each delegating to the one
place that holds it.

Examples
--------
>>> from funicular import solve
>>> from funicular.examples import chain
>>> r = solve(chain(4))
>>> isinstance(r, Result), r.report.converged, r.state.velocities is None
(True, True, True)
>>> list(r.to_dict())[:3], r.to_dict()["stopped_by"]
(['converged', 'reason', 'iterations'], 'converged')
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "DynamicsReport",
    "FormState",
    "OptimizationReport",
    "Report",
    "Result",
    "StaticReport",
    "form_state",
]


def _plain(value: Any) -> Any:
    """``value`` as JSON-ready data: arrays and tuples as lists, NumPy scalars as Python's."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass(frozen=True)
class FormState:
    """A form of the model and what it carries.

    Attributes
    ----------
    positions : (n, 3) float
    forces : (m,) float
        Axial spring forces, + tension, − compression, 0 slack.
    lengths : (m,) float
        Spring lengths.
    reactions : (n, 3) float
        Support reactions per restrained axis (zero on free axes).
    residuals : (n, 3) float
        Out-of-balance forces on free axes (zero on restrained ones).
    velocities : (n, 3) float or None
        None for a static form.
    time : float or None
        Simulated time (s) of a moving form; None for a static one.
    """

    positions: np.ndarray
    forces: np.ndarray
    lengths: np.ndarray
    reactions: np.ndarray
    residuals: np.ndarray
    velocities: np.ndarray | None = None
    time: float | None = None


def form_state(
    model: Any,
    positions: np.ndarray,
    velocities: np.ndarray | None = None,
    time: float | None = None,
) -> FormState:
    """The :class:`FormState` of ``model`` at ``positions``, its forces computed afresh."""
    from .analysis import (
        particles_reactions,
        particles_residuals,
        springs_forces,
        springs_lengths,
    )

    p = np.asarray(positions, dtype=float)
    return FormState(
        positions=p,
        forces=springs_forces(model, p),
        lengths=springs_lengths(model, p),
        reactions=particles_reactions(model, p),
        residuals=particles_residuals(model, p),
        velocities=velocities,
        time=time,
    )


@dataclass(frozen=True)
class Report:
    """How a solver ended: the fields every solver reports.

    Attributes
    ----------
    converged : bool
        The solver reached what it was asked (an equilibrium, a settled state, the
        optimiser's tolerance with every constraint met).
    reason : str
        Why it stopped, in words.
    iterations : int
        Newton iterations, time steps or optimiser iterations.
    residual : float
        Largest out-of-balance force on any free degree of freedom at the end.
    relative_residual : float
        ``residual`` over the total applied load.
    seconds : float
        Wall time.
    backend : str or None
        Linear solver back end used (None where none was).
    stopped_by : str
        What stopped it, for a program to test (each solver lists its words).
    """

    converged: bool
    reason: str
    iterations: int
    residual: float
    relative_residual: float
    seconds: float
    backend: str | None = None
    stopped_by: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Every field by name, as JSON-ready data."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class StaticReport(Report):
    """What :func:`funicular.solve` adds to the :class:`Report`.

    ``stopped_by`` is ``"converged"``, ``"max_iterations"``, ``"stalled"``,
    ``"diverged"`` or ``"no_equilibrium"``.

    Attributes
    ----------
    history : tuple of float
        Relative residual at the start of each iteration, and at the end of each stage.
    stable : bool
        True when the answer's stability was verified (a strict energy minimum).
    stability : str
        How stability was checked, in words ("not checked" where it was not).
    energy : float
        Total potential energy at the answer.
    roundoff_limited : bool
        Round-off in the spring forces is of the order of the residual.
    unsupported : tuple of int
        Particles found to have no equilibrium (they fall), if any.
    factorizations : int
    least_energy : bool
        The answer is provably the equilibrium of least energy.
    method : str
        How the form was found: "newton", "convex" or "auto".
    energy_bound : float or None
        The convex relaxation's minimum, a lower bound on the energy of every
        equilibrium (None where it was not computed).
    certificate : str
        What the bound proves, in words ("least energy: proved ..." or the interval the
        least energy lies in; empty where no bound was computed).
    """

    history: tuple = ()
    stable: bool = False
    stability: str = "not checked"
    energy: float = 0.0
    roundoff_limited: bool = False
    unsupported: tuple = ()
    factorizations: int = 0
    least_energy: bool = False
    method: str = "newton"
    energy_bound: float | None = None
    certificate: str = ""


@dataclass(frozen=True)
class DynamicsReport(Report):
    """What :func:`funicular.simulate` adds to the :class:`Report`.

    ``converged`` is ``settled``; ``iterations`` the steps taken. ``stopped_by`` is
    ``"max_speed"``, ``"max_displacement"``, ``"relative_residual"`` (the settle limits
    that held, joined by ``+``), ``"max_time"``, ``"max_steps"``, ``"non_finite"`` or
    ``"stopped"`` (a session stopped from outside).

    Attributes
    ----------
    time : float
        Simulated time at the end (s).
    max_speed : float
        Largest particle speed at the end.
    kinetic_energy : float
        Kinetic energy at the end.
    substeps : int
        Largest number of sub-steps an explicit integrator split a step into.
    free_falling : tuple of int
        Particles no support holds against a net load.
    """

    time: float = 0.0
    max_speed: float = 0.0
    kinetic_energy: float = 0.0
    substeps: int = 1
    free_falling: tuple = ()

    @property
    def settled(self) -> bool:
        """The settle limits held in equilibrium (the same as ``converged``)."""
        return self.converged

    @property
    def steps(self) -> int:
        """Steps taken (sub-steps not counted; the same as ``iterations``)."""
        return self.iterations


@dataclass(frozen=True)
class OptimizationReport(Report):
    """What :func:`funicular.optimize` adds to the :class:`Report`.

    ``reason`` is in our words; SciPy's own message is ``optimizer_message``.
    ``stopped_by`` is ``"converged"``, ``"max_iterations"``, ``"caller"`` (a callback or
    stop flag), ``"target_met"`` or ``"optimizer"`` (the optimiser gave up; its message
    says why). The residual fields are those of the optimised model's equilibrium.

    Attributes
    ----------
    method : str
    loss_initial, loss : float
        Loss of the starting and of the final parameters.
    history : tuple of float
        Loss of the model's values, then of the target-form start when it was taken,
        then after each iteration.
    evaluations : int
        Forward solves.
    optimizer_message : str
        The optimiser's (SciPy's) own message, as it gave it.
    state_changes : int
        Iterations at which a tension- or compression-only spring changed state.
    restarts : int
        Restarts after a change of state stalled the optimiser.
    start : str
        ``"model"`` (the model's values), ``"warm start"`` (an earlier optimisation's) or
        ``"target form"`` (the parameters that balance the shape goals' target form).
    start_imbalance : float or None
        For a target-form start: the out-of-balance force left at the target form, over
        the load scale.
    """

    method: str = ""
    loss_initial: float = 0.0
    loss: float = 0.0
    history: tuple = ()
    evaluations: int = 0
    optimizer_message: str = ""
    state_changes: int = 0
    restarts: int = 0
    start: str = "model"
    start_imbalance: float | None = None

    @property
    def stopped(self) -> bool:
        """Stopped by the caller; the result is the best point so far."""
        return self.stopped_by == "caller"


def _from(part: str, name: str, doc: str) -> property:
    """A read-only attribute of the result that is ``result.<part>.<name>``."""

    def get(self: Any) -> Any:
        return getattr(getattr(self, part), name)

    get.__name__ = name
    return property(get, doc=doc)


@dataclass(frozen=True)
class Result:
    """A solver's answer: the :class:`FormState` and the :class:`Report`.

    The state's arrays and the report's common fields read straight off the result.
    """

    state: FormState
    report: Report

    positions = _from("state", "positions", "The form's positions (n, 3).")
    forces = _from("state", "forces", "Axial spring forces (m,).")
    lengths = _from("state", "lengths", "Spring lengths (m,).")
    reactions = _from("state", "reactions", "Support reactions (n, 3).")
    residuals = _from("state", "residuals", "Out-of-balance forces on free axes (n, 3).")
    velocities = _from("state", "velocities", "Velocities (n, 3); None for a static form.")
    converged = _from("report", "converged", "The solver reached what it was asked.")
    reason = _from("report", "reason", "Why the solver stopped, in words.")
    stopped_by = _from("report", "stopped_by", "What stopped the solver, for a program.")
    iterations = _from("report", "iterations", "Iterations (or steps) taken.")
    residual = _from("report", "residual", "Largest out-of-balance force at the end.")
    relative_residual = _from("report", "relative_residual", "Residual over the total load.")
    seconds = _from("report", "seconds", "Wall time.")
    backend = _from("report", "backend", "Linear solver back end used.")

    def to_dict(self) -> dict[str, Any]:
        """The report's fields by name, and the state's under ``"state"``, as JSON-ready data.

        What the result file writes (:func:`funicular.io.result.result_document`): the
        report's fields at its top level, the state as its particles and springs.
        """
        state = {
            f.name: _plain(getattr(self.state, f.name)) for f in dataclasses.fields(self.state)
        }
        return {**self.report.to_dict(), **self._details(), "state": state}

    def _details(self) -> dict[str, Any]:
        """What a result adds to its report's fields in :meth:`to_dict` (nothing here)."""
        return {}
