"""The settings of the solvers, one frozen dataclass per solver.

:class:`NewtonOptions` (static equilibrium, :func:`funicular.solve`),
:class:`DynamicsOptions` (time integration, :func:`funicular.simulate` and the session)
and :class:`OptimizerOptions` (design by goals, :func:`funicular.optimize`) are where each
setting and its default are defined, and checked: a bad value raises
:class:`~funicular.errors.ModelError` naming the field. The solvers take one of them
(``options=``) or the same names as keywords, which build one; the command line and
the viewer build them from what the user gave.

Examples
--------
>>> NewtonOptions(max_iterations=50).tolerance
1e-09
>>> NewtonOptions(tolerance=0)
Traceback (most recent call last):
...
funicular.errors.ModelError: tolerance must be a positive number, got 0
>>> DynamicsOptions(dt=0.01).replace(drag=2.0).drag
2.0
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from ._validate import check_count, check_drag, check_dt
from .errors import ModelError

__all__ = [
    "DEFAULT",
    "MAX_TOLERANCE",
    "METHODS",
    "DynamicsOptions",
    "NewtonOptions",
    "OptimizerOptions",
    "method_name",
    "options_from",
    "tolerance_bound_message",
]

#: The largest relative residual that can still mean equilibrium. A tolerance above it is
#: refused, and no answer above it is reported converged, stable or of least energy.
MAX_TOLERANCE = 1e-2


#: The optimisers design by goals can run (:class:`OptimizerOptions`, the goals file).
METHODS = ("L-BFGS-B", "SLSQP", "trust-constr", "least-squares", "gauss-newton")


def method_name(value: Any, label: str = "'method'") -> str:
    """The name of an optimiser given in any case (l-bfgs-b, slsqp, trust-constr, least-squares)."""
    if isinstance(value, str):
        for name in METHODS:
            if value.lower() == name.lower():
                return name
    raise ModelError(
        f"{label}: unknown optimiser {value!r}; expected one of "
        + ", ".join(repr(m) for m in METHODS)
    )


#: Where a static solve starts when no form is given (:func:`funicular.solve`'s ``start``).
STARTS = ("drawn", "force-density")
#: How a static solve finds the form (:func:`funicular.solve`'s ``method``): the damped
#: Newton, the convex interior point (tension-only nets), or the interior point on the
#: convex relaxation followed by the damped Newton on the model itself.
SOLVE_METHODS = ("newton", "convex", "auto")

#: The time integrators by name, the default first (their classes:
#: :data:`funicular.solvers.dynamics.INTEGRATOR_CLASSES`, which hold the same names).
INTEGRATORS = ("implicit", "rk4", "semi-implicit")


def check_integrator(name: str) -> str:
    """Return ``name`` if it is a known integrator, else raise :class:`ModelError`."""
    if not isinstance(name, str) or name not in INTEGRATORS:
        raise ModelError(
            f"unknown integrator {name!r}; use " + ", ".join(repr(i) for i in INTEGRATORS)
        )
    return name


def tolerance_bound_message(
    tolerance: float, meaning: str = "a relative residual above that is not an equilibrium"
) -> str:
    """``must be at most 0.01 (MEANING), got 1e+308``: the refusal, worded after a name.

    >>> tolerance_bound_message(0.5)
    'must be at most 0.01 (a relative residual above that is not an equilibrium), got 0.5'
    """
    return f"must be at most {MAX_TOLERANCE:g} ({meaning}), got {tolerance:g}"


_T = TypeVar("_T", bound="_Options")


class _Default:
    """The default of a solver keyword: the value its options class defines."""

    def __repr__(self) -> str:
        return "DEFAULT"

    def __reduce__(self) -> str:
        return "DEFAULT"


#: A solver keyword's default: "the options class's default for this setting".
DEFAULT: Any = _Default()


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _is_integer(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _flag(value: Any, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ModelError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def _threads(value: Any, name: str) -> int | None:
    if value is None:
        return None
    if not _is_integer(value) or int(value) < 1:
        raise ModelError(f"{name} must be an integer >= 1 or None, got {value!r}")
    return int(value)


def _backend(value: Any) -> str | None:
    """A back end's name (None: the best available); whether it works is checked on use."""
    if value is not None and not isinstance(value, str):
        raise ModelError(f"backend must be a back end's name or None, got {value!r}")
    return value


@dataclass(frozen=True)
class _Options(ABC):
    """What every options class shares: checked on construction, replaced by name."""

    def __post_init__(self) -> None:
        for name, value in self._checked().items():
            object.__setattr__(self, name, value)

    @abstractmethod
    def _checked(self) -> dict[str, Any]:
        """Every setting, checked and normalised (what the constructor stores)."""

    def replace(self: _T, **changes: Any) -> _T:
        """A copy with ``changes`` (checked like the constructor's arguments)."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ModelError(f"{type(self).__name__} has no setting {unknown[0]!r}")
        return dataclasses.replace(self, **changes)

    def changed(self) -> dict[str, Any]:
        """The settings that differ from their defaults, by name (in field order)."""
        defaults = type(self)()
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != getattr(defaults, f.name)
        }

    def to_dict(self) -> dict[str, Any]:
        """Every setting by name."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class NewtonOptions(_Options):
    """The settings of the static solver (:func:`funicular.solve`).

    Attributes
    ----------
    tolerance : float
        Relative residual to reach: largest out-of-balance force over the total
        applied load (default 1e-9).
    max_iterations : int
        Bound on Newton iterations, all stages together (default 500).
    check_stability : bool
        Factorise the exact Hessian at the answer and escape saddles (default True).
    continuation : bool
        Stiffness continuation for stiff springs (default True).
    start : {"drawn", "force-density"}
        Where the iteration starts when no positions are given (default "drawn").
    backend : str or None
        Linear solver back end (default: the best available).
    blas_threads : int or None
        Threads of NumPy's and SciPy's BLAS during the solve (default 1; None leaves them).
    factor_threads : int or None
        Threads of the factorisation's BLAS (default None: one below 100 000 free degrees
        of freedom, every core from there on).
    method : {"newton", "convex", "auto"}
        How the form is found (default "newton"; :data:`SOLVE_METHODS`).
    """

    tolerance: float = 1e-9
    max_iterations: int = 500
    check_stability: bool = True
    continuation: bool = True
    start: str = "drawn"
    backend: str | None = None
    blas_threads: int | None = 1
    factor_threads: int | None = None
    method: str = "newton"

    def _checked(self) -> dict[str, Any]:
        tolerance, bound = self.tolerance, self.max_iterations
        if not isinstance(self.method, str) or self.method not in SOLVE_METHODS:
            names = ", ".join(repr(name) for name in SOLVE_METHODS)
            raise ModelError(f"method must be one of {names}, got {self.method!r}")
        if not (_is_number(tolerance) and math.isfinite(tolerance) and tolerance > 0):
            raise ModelError(f"tolerance must be a positive number, got {tolerance!r}")
        if tolerance > MAX_TOLERANCE:
            raise ModelError(f"tolerance {tolerance_bound_message(float(tolerance))}")
        if not (_is_integer(bound) and bound >= 1):
            raise ModelError(f"max_iterations must be an integer >= 1, got {bound!r}")
        if not isinstance(self.start, str) or self.start not in STARTS:
            names = " or ".join(repr(name) for name in STARTS)
            raise ModelError(f"start must be {names}, got {self.start!r}")
        return {
            "tolerance": float(tolerance),
            "max_iterations": int(bound),
            "check_stability": _flag(self.check_stability, "check_stability"),
            "continuation": _flag(self.continuation, "continuation"),
            "backend": _backend(self.backend),
            "blas_threads": _threads(self.blas_threads, "blas_threads"),
            "factor_threads": _threads(self.factor_threads, "factor_threads"),
        }


@dataclass(frozen=True)
class DynamicsOptions(_Options):
    """The settings of time integration (:func:`funicular.simulate`, the session).

    Attributes
    ----------
    integrator : {"implicit", "rk4", "semi-implicit"}
        One of :data:`~funicular.solvers.dynamics.INTEGRATORS` (default "implicit").
    dt : float
        Time step (s, default 1/30).
    drag : float
        Viscous drag on every particle (force per unit speed, default 0).
    kinetic_damping : bool
        Reset velocities whenever the kinetic energy passes a peak (default False).
    backend : str or None
        Sparse back end of the implicit integrator.
    max_substeps : int
        Bound on the sub-steps of one explicit step (default 1000).
    blas_threads, factor_threads : int or None
        BLAS threads during implicit steps (default 1), and the factorisation's
        (default None: one for a small net, every core for a large one).
    """

    integrator: str = "implicit"
    dt: float = 1 / 30
    drag: float = 0.0
    kinetic_damping: bool = False
    backend: str | None = None
    max_substeps: int = 1000
    blas_threads: int | None = 1
    factor_threads: int | None = None

    def _checked(self) -> dict[str, Any]:

        return {
            "integrator": check_integrator(self.integrator),
            "dt": check_dt(self.dt),
            "drag": check_drag(self.drag),
            "kinetic_damping": _flag(self.kinetic_damping, "kinetic_damping"),
            "backend": _backend(self.backend),
            "max_substeps": check_count(self.max_substeps, "max_substeps"),
            "blas_threads": _threads(self.blas_threads, "blas_threads"),
            "factor_threads": _threads(self.factor_threads, "factor_threads"),
        }


@dataclass(frozen=True)
class OptimizerOptions(_Options):
    """The settings of design by goals (:func:`funicular.optimize`).

    Attributes
    ----------
    method : {"L-BFGS-B", "SLSQP", "trust-constr", "least-squares", "gauss-newton"} or None
        Default None: the goals' choice, else SLSQP with constraints and without them
        gauss-newton where it suits (see ``design.gauss_newton.prefers_gauss_newton``),
        else L-BFGS-B.
    max_iterations : int or None
        Bound on optimiser iterations (default None: the goals', else 1000).
    tolerance : float or None
        Relative decrease of the loss below which the optimiser stops (default None:
        the goals', else 1e-12).
    backend : str or None
        Sparse back end.
    blas_threads : int or None
        Threads of NumPy's and SciPy's BLAS while optimising (default 1).
    target_start : bool
        Start from the parameters that hold the shape goals' target form when they do
        better (default True).
    """

    method: str | None = None
    max_iterations: int | None = None
    tolerance: float | None = None
    backend: str | None = None
    blas_threads: int | None = 1
    target_start: bool = True

    def _checked(self) -> dict[str, Any]:
        bound, tolerance = self.max_iterations, self.tolerance
        if bound is not None and not (_is_integer(bound) and bound >= 1):
            raise ModelError(f"max_iterations must be an integer >= 1, got {bound!r}")
        if tolerance is not None and not (
            _is_number(tolerance) and math.isfinite(tolerance) and tolerance > 0
        ):
            raise ModelError(f"tolerance must be a positive number, got {tolerance!r}")
        return {
            "method": None if self.method is None else method_name(self.method, "method"),
            "max_iterations": None if bound is None else int(bound),
            "tolerance": None if tolerance is None else float(tolerance),
            "backend": _backend(self.backend),
            "blas_threads": _threads(self.blas_threads, "blas_threads"),
            "target_start": _flag(self.target_start, "target_start"),
        }


def options_from(cls: type[_T], options: _T | None, keywords: Mapping[str, Any]) -> _T:
    """``options`` (or the defaults of ``cls``) with the settings given in ``keywords``.

    ``keywords`` maps names to values (a solver passes its ``locals()``): those that are
    settings of ``cls`` and not :data:`DEFAULT` were given. Giving both ``options`` and
    a keyword is refused, naming the keyword: two places would set one setting.
    """
    names = [f.name for f in dataclasses.fields(cls)]
    given = {n: keywords[n] for n in names if n in keywords and keywords[n] is not DEFAULT}
    if options is None:
        return cls(**given)
    if not isinstance(options, cls):
        raise ModelError(f"options must be a {cls.__name__}, got {type(options).__name__}")
    if given:
        name = next(iter(given))
        raise ModelError(f"{name} is given twice: as a keyword and in options; give one")
    return options
