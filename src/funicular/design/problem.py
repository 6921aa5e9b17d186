"""A design as a function of its parameter vector: loss, gradient, constraint rows.

:class:`DesignProblem` is what an optimiser calls: for a vector ``p`` it applies the
values, solves the equilibrium (warm-started from the last one), evaluates the goals
and, when asked, the gradient by one adjoint back-solve. The last evaluation is
kept, so that a method asking for the loss, its gradient and the constraints at the
same point solves once.
"""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np

from ..errors import ModelError
from ..model import Model
from .adjoint import slot_gradients, slot_tangents
from .forward import DesignState, Forward
from .goals import Quantities, zero_cotangent
from .goals_file import Design, design_from_dict, design_of, read_goals
from .parameters import Values, values_of

__all__ = ["DesignProblem", "Evaluation", "compile_design"]


class Evaluation(NamedTuple):
    """One point of the design space, solved.

    Attributes
    ----------
    p : (P,) float
    values : Values
    state : DesignState
    quantities : Quantities
    loss : float
    terms : (G,) float
        Each goal's term of the loss.
    """

    p: np.ndarray
    values: Values
    state: DesignState
    quantities: Quantities
    loss: float
    terms: np.ndarray


def compile_design(
    model: Model, goals: Any, parameters: Any = None, constraints: Any = None
) -> Design:
    """A :class:`Design` from a Design, a goals document (dict), a goals file path, or a
    list of goal objects with ``parameters`` (and ``constraints``) beside it.
    """
    if isinstance(goals, (list, tuple)):
        if parameters is None:
            raise ModelError(
                "parameters: a list of goals needs parameters=[...] beside it, naming at "
                "least one value the optimiser may change"
            )
        return design_of(model, goals, parameters, () if constraints is None else constraints)
    if parameters is not None or constraints is not None:
        raise ModelError(
            "parameters and constraints go with a list of goal objects; a goals file or "
            "document names its own"
        )
    if isinstance(goals, Design):
        return goals
    if isinstance(goals, dict):
        return design_from_dict(goals, model)
    if isinstance(goals, (str, os.PathLike)):
        return read_goals(goals, model)
    raise TypeError(
        "goals must be a list of goal objects, a Design, a goals document or a file path, "
        f"got {goals!r}"
    )


class DesignProblem:
    """Loss, gradient and constraints of one design over its parameter vector.

    Parameters
    ----------
    model : Model
        The model as drawn: the parameters' initial values and everything else.
    design : Design
    backend : str, optional
        Sparse back end of the forward and adjoint solves.
    """

    def __init__(self, model: Model, design: Design, *, backend: str | None = None) -> None:
        self.model = model
        self.design = design
        self.parameters = design.parameters
        self.forward = Forward(model, backend=backend)
        self.base = values_of(model)
        self.kinds = self.parameters.kinds()
        self.evaluations = 0
        self.gradients = 0
        self._last: Evaluation | None = None
        self._last_gradient: np.ndarray | None = None
        self._jacobian: tuple[bytes, np.ndarray] | None = None

    @property
    def size(self) -> int:
        return self.parameters.size

    def initial(self) -> np.ndarray:
        """The parameters as the model has them (clipped to the bounds)."""
        return self.parameters.initial(self.model)

    def evaluate(self, p: np.ndarray) -> Evaluation:
        """Solve and evaluate the goals at ``p`` (the last point is cached)."""
        p = np.asarray(p, float)
        last = self._last
        if last is not None and np.array_equal(last.p, p):
            return last
        values = self.parameters.apply(self.base, p)
        state = self.forward.solve(values)
        q = Quantities(state.positions, state.forces, state.lengths, state.reactions)
        with np.errstate(over="ignore"):  # an overflowing term is inf, which optimize refuses
            terms = np.array([g.loss(q) for g in self.design.goals])
        self.evaluations += 1
        self._last = Evaluation(p.copy(), values, state, q, float(terms.sum()), terms)
        self._last_gradient = None
        return self._last

    def loss(self, p: np.ndarray) -> float:
        return self.evaluate(p).loss

    def gradient(self, p: np.ndarray) -> np.ndarray:
        """dL/dp by the adjoint (one back-solve with the forward solve's factorisation)."""
        e = self.evaluate(p)
        if self._last_gradient is None:
            n, m = self.model.n_particles, self.model.n_springs
            cot = zero_cotangent(n, m)
            for g in self.design.goals:
                g.add_cotangent(e.quantities, cot)
            self._last_gradient = self._pull(e, cot)
            self.gradients += 1
        return self._last_gradient

    def loss_and_gradient(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        return self.loss(p), self.gradient(p)

    # ---------------------------------------------------------- least squares
    @property
    def n_residuals(self) -> int:
        return sum(g.n_residuals for g in self.design.goals)

    def residuals(self, p: np.ndarray) -> np.ndarray:
        """(r,) residuals whose squares sum to the loss (every goal a sum of squares)."""
        q = self.evaluate(p).quantities
        parts = [g.residuals(q) for g in self.design.goals]
        return np.concatenate(parts) if parts else np.zeros(0)

    def jacobian_product(self, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """d(residuals)/dp · v: one forward-mode back-solve with the equilibrium's factor."""
        e = self.evaluate(p)
        dq = slot_tangents(self.forward, e.state, e.values, self.parameters.push(v))
        parts = [g.residual_tangent(dq) for g in self.design.goals]
        return np.concatenate(parts) if parts else np.zeros(0)

    def jacobian_transpose_product(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(d(residuals)/dp)ᵀ · u: one adjoint back-solve."""
        e = self.evaluate(p)
        n, m = self.model.n_particles, self.model.n_springs
        cot = zero_cotangent(n, m)
        start = 0
        for g in self.design.goals:
            stop = start + g.n_residuals
            g.add_residual_cotangent(np.asarray(u[start:stop], float), cot)
            start = stop
        return self._pull(e, cot)

    # ------------------------------------------------------------ constraints
    @property
    def n_constraint_rows(self) -> int:
        return sum(c.n_rows for c in self.design.constraints)

    def constraint_rows(self, p: np.ndarray) -> np.ndarray:
        """All constraint rows at ``p`` (each must be ≥ 0)."""
        q = self.evaluate(p).quantities
        parts = [c.rows(q) for c in self.design.constraints]
        return np.concatenate(parts) if parts else np.zeros(0)

    def constraint_jacobian(self, p: np.ndarray, chunk: int = 256) -> np.ndarray:
        """d(rows)/dp (R, P): one adjoint per row, solved in blocks of ``chunk``."""
        key = np.asarray(p, float).tobytes()
        if self._jacobian is not None and self._jacobian[0] == key:
            return self._jacobian[1]
        e = self.evaluate(p)
        n, m = self.model.n_particles, self.model.n_springs
        blocks = []
        for c in self.design.constraints:
            cot = c.cotangents(n, m)
            for start in range(0, len(cot.forces), chunk):
                part = Quantities(*(a[start : start + chunk] for a in cot))
                blocks.append(self._pull(e, part))
        jac = np.vstack(blocks) if blocks else np.zeros((0, self.size))
        self._jacobian = (key, jac)
        return jac

    def _pull(self, e: Evaluation, cotangent: Quantities) -> np.ndarray:
        slots = slot_gradients(self.forward, e.state, e.values, cotangent, self.kinds)
        return self.parameters.pull(slots)
