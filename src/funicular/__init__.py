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

# Names whose modules a plain ``import funicular`` need not load: resolved on first use.
_LAZY = {
    "Optimization": "funicular.design",
    "Session": "funicular.session",
    "StopRules": "funicular.solvers.dynamics",
    "loss_and_gradient": "funicular.design",
    "optimize": "funicular.design",
    "simulate": "funicular.solvers.dynamics",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'funicular' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "BEHAVIORS",
    "Equilibrium",
    "FunicularError",
    "Model",
    "ModelError",
    "Optimization",
    "Session",
    "SolverError",
    "State",
    "StopRules",
    "analysis",
    "examples",
    "loss_and_gradient",
    "optimize",
    "simulate",
    "solve",
    "__version__",
]
