"""The interface every integrator has: built once per model, one step at a time.

The shape is warp.sim's (an integrator object built once, then
``simulate(model, state_in, state_out, dt)`` per step). Here a
:class:`~funicular.state.State` is immutable, so :meth:`TimeIntegrator.step` takes
``state_in`` and ``dt`` and returns ``state_out`` with what the step measured; the
model lives in the integrator's :class:`~funicular.solvers.dynamics.system.MotionSystem`
and value edits reach it through :meth:`TimeIntegrator.update`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ...linalg import blas_limit
from ...model import Model
from ...state import State
from ...structure import Structure
from .system import MotionSystem, NonFinite, StepInfo, check_dt

__all__ = ["TimeIntegrator"]


class TimeIntegrator(ABC):
    """Advances a model's state by one time step.

    Subclasses set ``name`` (the name :data:`~funicular.solvers.dynamics.INTEGRATORS`
    lists), ``damps_numerically`` (True when the scheme itself removes energy, so that
    a model without physical damping still comes to rest) and implement
    :meth:`_advance`.

    Parameters
    ----------
    model : Model or MotionSystem
        The model, or a system another integrator already prepared (shared: its
        structure, drag and last evaluation).
    drag : float, optional
        Viscous drag on every free particle (force per unit speed); with a shared
        system, None keeps its drag.

    Examples
    --------
    >>> from funicular.examples import chain
    >>> from funicular.solvers.dynamics import make_integrator
    >>> from funicular.state import initial_state
    >>> model = chain(6)
    >>> integrator = make_integrator(model, "implicit", drag=2.0)  # once per model
    >>> state = initial_state(model)
    >>> for _ in range(3):
    ...     state, info = integrator.step(state, 1 / 30)
    >>> round(state.time, 6), info.max_speed > 0
    (0.1, True)
    """

    name: ClassVar[str] = ""
    damps_numerically: ClassVar[bool] = False

    def __init__(self, model: Model | MotionSystem, *, drag: float | None = 0.0) -> None:
        if isinstance(model, MotionSystem):
            self.system = model
            if drag is not None:
                self.system.set_drag(drag)
        else:
            self.system = MotionSystem(model, drag=0.0 if drag is None else drag)

    # ------------------------------------------------------------ the model
    @property
    def model(self) -> Model:
        """The model whose values the integrator uses."""
        return self.system.model

    @property
    def structure(self) -> Structure | None:
        """The :class:`~funicular.structure.Structure` of the model's topology."""
        return self.system.structure

    @property
    def structure_builds(self) -> int:
        """Structures built since the integrator (or its shared system) was made."""
        return self.system.structure_builds

    @property
    def drag(self) -> float:
        """The particle drag coefficient."""
        return self.system.drag

    @property
    def free(self) -> np.ndarray:
        """(n, 3) bool: the free axes of every particle."""
        return self.system.free

    @property
    def free_falling(self) -> list[int]:
        """Particles that no support holds against a net load."""
        return self.system.free_falling

    @property
    def factorizations(self) -> int:
        """Sparse factorisations done since the structure was built (0 for explicit schemes)."""
        return 0

    @property
    def pcg_iterations(self) -> int:
        """Conjugate-gradient iterations since the structure was built (0 for explicit ones)."""
        return 0

    def update(self, model: Model, *, topology: bool | None = None) -> None:
        """Take the values of ``model`` (see :meth:`MotionSystem.update`)."""
        self.system.update(model, topology=topology)

    def set_drag(self, drag: float) -> None:
        """Change the particle drag coefficient."""
        self.system.set_drag(drag)

    def measure(
        self,
        x: np.ndarray,
        v: np.ndarray,
        x_before: np.ndarray | None = None,
        static: np.ndarray | None = None,
    ) -> StepInfo:
        """Speeds, displacement, residual and kinetic energy (see :meth:`MotionSystem.measure`)."""
        return self.system.measure(x, v, x_before, static)

    def axial_forces(self, positions: np.ndarray) -> np.ndarray:
        """(m,) axial spring forces at ``positions`` (+ tension)."""
        return self.system.axial_forces(positions)

    def rate_bound(self, x: np.ndarray) -> float:
        """ρ, a bound on the rates of the linearised system (:meth:`MotionSystem.rate_bound`)."""
        return self.system.rate_bound(x)

    # ------------------------------------------------------------------ step
    def step(self, state: State, dt: float) -> tuple[State, StepInfo]:
        """One step of length ``dt`` from ``state``: the new state and what it measured.

        Raises
        ------
        ModelError
            ``dt`` is not a finite number > 0.
        SolverError
            The scheme cannot take this step (an explicit step would need more than
            ``max_substeps`` sub-steps; an implicit step matrix is not positive definite).
        NonFinite
            A non-finite value appeared (the state is left as it was; it names the
            particles). :func:`~funicular.solvers.dynamics.simulate` turns it into its
            stop reason.
        """
        dt = check_dt(dt)
        x0 = np.asarray(state.positions)
        v0 = np.asarray(state.velocities)
        # measure() inside too: its dot products are BLAS calls, which fighting pools slow
        with np.errstate(all="ignore"), blas_limit(self._step_threads()):
            x, v, substeps, static = self._advance(x0, v0, dt)
            if not (np.isfinite(x).all() and np.isfinite(v).all()):
                bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
                raise NonFinite(np.flatnonzero(bad).tolist())
            info = self.system.measure(x, v, x0, static)
        x.setflags(write=False)  # both are new arrays of this step: the state keeps them
        v.setflags(write=False)
        return State(x, v, float(state.time + dt)), info._replace(substeps=substeps)

    def _step_threads(self) -> int | None:
        """BLAS threads during a step (None: leave the pools as they are)."""
        return None

    @abstractmethod
    def _advance(
        self, x: np.ndarray, v: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray, int, np.ndarray | None]:
        """New positions and velocities (fresh arrays), sub-steps taken, and the
        out-of-balance force at the new positions when the scheme computed it (else None)."""
        ...
