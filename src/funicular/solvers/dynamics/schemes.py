"""The one place that knows the integrators by name, and builds them.

``INTEGRATORS`` lists the names the command line, the session and the live viewer
offer; :func:`make_integrator` builds one by name with the options that scheme takes.
:class:`Integrator` is the single switching object of earlier releases, kept for one
release on top of the classes.
"""

from __future__ import annotations

import math
from typing import Any

from ...errors import ModelError
from ...linalg import check_backend
from ...model import Model
from ...state import State
from .base import TimeIntegrator
from .explicit import ExplicitIntegrator
from .implicit_euler import ImplicitEulerIntegrator
from .rk4 import RK4Integrator
from .semi_implicit import SemiImplicitEulerIntegrator
from .system import MotionSystem, StepInfo, check_count, check_threads

__all__ = [
    "INTEGRATORS",
    "INTEGRATOR_CLASSES",
    "Integrator",
    "check_integrator",
    "integrator_class",
    "make_integrator",
    "stable_step",
]

INTEGRATOR_CLASSES: dict[str, type[TimeIntegrator]] = {
    cls.name: cls for cls in (ImplicitEulerIntegrator, RK4Integrator, SemiImplicitEulerIntegrator)
}
INTEGRATORS: tuple[str, ...] = tuple(INTEGRATOR_CLASSES)
"""The integrator names, the default (``"implicit"``) first."""


def check_integrator(name: str) -> str:
    """Return ``name`` if it is a known integrator, else raise :class:`ModelError`."""
    if not isinstance(name, str) or name not in INTEGRATOR_CLASSES:
        raise ModelError(
            f"unknown integrator {name!r}; use " + ", ".join(repr(i) for i in INTEGRATORS)
        )
    return name


def integrator_class(name: str) -> type[TimeIntegrator]:
    """The class of the integrator called ``name`` (one of :data:`INTEGRATORS`)."""
    return INTEGRATOR_CLASSES[check_integrator(name)]


def make_integrator(
    model: Model | MotionSystem,
    name: str = "implicit",
    *,
    drag: float | None = 0.0,
    backend: str | None = None,
    max_substeps: int = 1000,
    blas_threads: int | None = 1,
    factor_threads: int | None = None,
) -> TimeIntegrator:
    """Build the integrator called ``name`` for ``model`` (or a shared :class:`MotionSystem`).

    Every option is checked whichever scheme uses it, so that a bad value is refused the
    same way for all; each scheme receives the options it takes (``backend``,
    ``blas_threads`` and ``factor_threads`` the implicit one, ``max_substeps`` the
    explicit ones).

    Examples
    --------
    >>> from funicular.examples import chain
    >>> make_integrator(chain(4), "rk4").name
    'rk4'
    """
    cls = integrator_class(name)
    max_substeps = check_count(max_substeps, "max_substeps")
    blas_threads = check_threads(blas_threads, "blas_threads")
    factor_threads = check_threads(factor_threads, "factor_threads")
    backend = None if backend is None else check_backend(backend)
    if issubclass(cls, ImplicitEulerIntegrator):
        return cls(
            model,
            drag=drag,
            backend=backend,
            blas_threads=blas_threads,
            factor_threads=factor_threads,
        )
    assert issubclass(cls, ExplicitIntegrator)
    return cls(model, drag=drag, max_substeps=max_substeps)


def stable_step(model: Model, integrator: str = "rk4", *, drag: float = 0.0) -> float:
    """The largest step an explicit integrator takes without sub-stepping, at the drawn positions.

    ``inf`` for ``implicit`` (unconditionally stable) or a model with nothing to move.

    >>> from funicular.examples import chain
    >>> round(stable_step(chain(4, stiffness=100.0, rest_length=2.5)), 4)
    0.1251
    """
    cls = integrator_class(integrator)
    if not issubclass(cls, ExplicitIntegrator):
        return math.inf
    return cls(model, drag=drag).stable_step(model.positions)


class Integrator:
    """One object that switches between schemes (compatibility, kept for one release).

    Earlier releases had a single ``Integrator`` class that picked its scheme by name
    inside every step. This wrapper keeps that interface: it builds the schemes of
    :func:`make_integrator` on one shared :class:`MotionSystem` (so a switch with
    :meth:`set_integrator` keeps the structure and the implicit scheme's
    factorisation) and forwards everything else to the current one. New code builds
    the scheme it wants with :func:`make_integrator` or its class.

    Parameters
    ----------
    model : Model
    integrator : {"implicit", "rk4", "semi-implicit"}
    drag, backend, max_substeps, blas_threads, factor_threads
        As :func:`make_integrator`.
    """

    def __init__(
        self,
        model: Model,
        integrator: str = "implicit",
        *,
        drag: float = 0.0,
        backend: str | None = None,
        max_substeps: int = 1000,
        blas_threads: int | None = 1,
        factor_threads: int | None = None,
    ) -> None:
        self._options = {
            "backend": backend,
            "max_substeps": max_substeps,
            "blas_threads": blas_threads,
            "factor_threads": factor_threads,
        }
        check_integrator(integrator)
        self._schemes: dict[str, TimeIntegrator] = {}
        first = make_integrator(model, integrator, drag=drag, **self._options)
        self.system = first.system
        self._schemes[first.name] = first
        self._scheme = first
        # every scheme's options (checked by make_integrator), whichever is current
        self.backend = backend
        self.max_substeps = int(max_substeps)
        self.blas_threads = blas_threads
        self.factor_threads = factor_threads

    @property
    def name(self) -> str:
        """The current scheme's name."""
        return self._scheme.name

    @property
    def scheme(self) -> TimeIntegrator:
        """The current scheme."""
        return self._scheme

    def set_integrator(self, name: str) -> None:
        """Switch the scheme (structure kept)."""
        name = check_integrator(name)
        if name not in self._schemes:
            self._schemes[name] = make_integrator(self.system, name, drag=None, **self._options)
        self._scheme = self._schemes[name]

    def step(self, state: State, dt: float) -> tuple[State, StepInfo]:
        """One step of the current scheme (see :meth:`TimeIntegrator.step`)."""
        return self._scheme.step(state, dt)

    def __getattr__(self, attribute: str) -> Any:
        if attribute.startswith("__") or attribute in ("_scheme", "_schemes", "_options"):
            raise AttributeError(attribute)
        return getattr(self._scheme, attribute)
