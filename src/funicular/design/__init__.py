"""Design by goals: inverse form finding with exact adjoint gradients.

parameters (rest lengths, stiffnesses, force densities, support coordinates,
loads) → the forward solve (linear force density, or Newton warm-started) →
goals (a loss on positions, forces, lengths, reactions, load path) → the adjoint
(one back-solve with the forward solve's factorisation) → a SciPy optimiser. The
optimiser sees only a parameter vector; the goals see only an equilibrium.

>>> import funicular
>>> from funicular.design import optimize
>>> model = funicular.examples.build("cable-net", n=5)
>>> goals = {"format": "funicular-goals", "version": 1,
...          "parameters": [{"kind": "force_density", "springs": "all", "min": 0.1}],
...          "goals": [{"kind": "force", "springs": {"group": "boundary"}, "target": 20.0}]}
>>> result = optimize(model, goals)
>>> bool(result.converged), bool(result.goals[0]["worst"] < 1e-4)
(True, True)

The same design from Python, with one object per goal and parameter:

>>> from funicular.design import ForceDensity, TargetForce
>>> again = optimize(model, [TargetForce(group="boundary", target=20.0)],
...                  parameters=[ForceDensity(springs="all", min=0.1)])
>>> again.history == result.history
True
"""

from .constraints import Constraint, ForceConstraint, LengthConstraint, PositionConstraint
from .goals import (
    EqualForce,
    EqualLength,
    Goal,
    LoadPath,
    TargetForce,
    TargetHeight,
    TargetLength,
    TargetPosition,
    TargetReaction,
)
from .goals_file import GOALS_FORMAT, METHODS, Design, design_from_dict, design_of, read_goals
from .optimize import Optimization, Step, loss_and_gradient, optimize
from .parameters import ForceDensity, Load, Parameter, RestLength, Stiffness, SupportPosition
from .problem import DesignProblem

__all__ = [
    "GOALS_FORMAT",
    "METHODS",
    "Constraint",
    "Design",
    "DesignProblem",
    "EqualForce",
    "EqualLength",
    "ForceConstraint",
    "ForceDensity",
    "Goal",
    "LengthConstraint",
    "Load",
    "LoadPath",
    "Optimization",
    "Parameter",
    "PositionConstraint",
    "RestLength",
    "Step",
    "Stiffness",
    "SupportPosition",
    "TargetForce",
    "TargetHeight",
    "TargetLength",
    "TargetPosition",
    "TargetReaction",
    "design_from_dict",
    "design_of",
    "loss_and_gradient",
    "optimize",
    "read_goals",
]
