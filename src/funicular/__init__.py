"""funicular: structural form finding with particle-spring systems.

Load or build a model, ``solve`` it, read positions, forces and reactions as
arrays:

>>> import funicular
>>> model = funicular.examples.grid(n=6, supports=((1, 1), (1, 5), (5, 1), (5, 5)))
>>> result = funicular.solve(model)
>>> result.converged, result.forces.shape
(True, (60,))
"""

from . import analysis, examples
from .errors import FunicularError, ModelError, SolverError
from .model import BEHAVIORS, Model
from .solvers.static import Equilibrium, solve
from .state import State

__version__ = "0.1.0"

__all__ = [
    "BEHAVIORS",
    "Equilibrium",
    "FunicularError",
    "Model",
    "ModelError",
    "SolverError",
    "State",
    "analysis",
    "examples",
    "solve",
    "__version__",
]
