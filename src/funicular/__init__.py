"""funicular: structural form finding with particle-spring systems.

Load or build a model, ``solve`` it, read positions, forces and reactions as
arrays:

>>> import funicular
>>> model = funicular.examples.grid(n=6, supports=((1, 1), (1, 5), (5, 1), (5, 5)))
>>> result = funicular.solve(model)
>>> result.converged, result.forces.shape
(True, (60,))
"""

from .errors import FunicularError, ModelError, SolverError

__version__ = "0.1.0"

# Names resolved on first use, so that ``import funicular`` (and the command line's
# start, its --help) loads no NumPy or SciPy until something needs them.
_SUBMODULES = ("analysis", "examples")
_LAZY = {
    "BEHAVIORS": "funicular.model",
    "Behavior": "funicular.operations",
    "Equilibrium": "funicular.solvers.static",
    "Model": "funicular.model",
    "ModelBuilder": "funicular.builder",
    "State": "funicular.state",
    "solve": "funicular.solvers.static",
    "Optimization": "funicular.design",
    "Session": "funicular.session",
    "StopRules": "funicular.solvers.dynamics",
    "read_model": "funicular.io.model_file",
    "write_model": "funicular.io.model_file",
    "loss_and_gradient": "funicular.design",
    "optimize": "funicular.design",
    "simulate": "funicular.solvers.dynamics",
    "Simulation": "funicular.solvers.dynamics",
    "Result": "funicular.results",
    "Report": "funicular.results",
    "NewtonOptions": "funicular.options",
    "DynamicsOptions": "funicular.options",
    "OptimizerOptions": "funicular.options",
}
# the goal, parameter and constraint classes optimize takes
_DESIGN = (
    "TargetPosition", "TargetHeight", "TargetForce", "TargetLength", "EqualForce", "EqualLength",
    "TargetReaction", "LoadPath", "RestLength", "ForceDensity", "Stiffness", "SupportPosition",
    "Load", "ForceConstraint", "LengthConstraint", "PositionConstraint",
)  # fmt: skip
_LAZY.update(dict.fromkeys(_DESIGN, "funicular.design"))


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module 'funicular' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | set(_SUBMODULES))


__all__ = [
    "BEHAVIORS",
    "Behavior",
    "Equilibrium",
    "FunicularError",
    "Model",
    "ModelBuilder",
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
    "read_model",
    "simulate",
    "solve",
    "write_model",
    "__version__",
    *_DESIGN,
]
