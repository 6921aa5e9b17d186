"""The one place that knows the integrators by name, and builds them.

``INTEGRATORS`` lists the names the command line, the session and the live viewer
offer; :func:`make_integrator` builds one by name with the options that scheme takes.
:class:`Integrator` is the single switching object of earlier releases, kept for one
release on top of the classes.
"""

from __future__ import annotations

import math
from typing import Any

from ...linalg import check_backend
from ...model import Model
from ...options import DEFAULT, INTEGRATORS, DynamicsOptions, check_integrator, options_from
from ...state import State
from .base import TimeIntegrator
from .explicit import ExplicitIntegrator
from .implicit_euler import ImplicitEulerIntegrator
from .rk4 import RK4Integrator
from .semi_implicit import SemiImplicitEulerIntegrator
from .system import MotionSystem, StepInfo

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
assert tuple(INTEGRATOR_CLASSES) == INTEGRATORS, "the options name every integrator class"


def integrator_class(name: str) -> type[TimeIntegrator]:
    """The class of the integrator called ``name`` (one of :data:`INTEGRATORS`)."""
    return INTEGRATOR_CLASSES[check_integrator(name)]


def make_integrator(
    model: Model | MotionSystem,
    name: str = DEFAULT,
    *,
    drag: float | None = DEFAULT,
    backend: str | None = DEFAULT,
    max_substeps: int = DEFAULT,
    blas_threads: int | None = DEFAULT,
    factor_threads: int | None = DEFAULT,
    options: DynamicsOptions | None = None,
) -> TimeIntegrator:
    """Build the integrator called ``name`` for ``model`` (or a shared :class:`MotionSystem`).

    The settings are those of :class:`~funicular.options.DynamicsOptions` (its
    ``integrator`` is ``name``; ``dt`` and ``kinetic_damping`` belong to the run, not the
    integrator), as keywords or ``options``. Every option is checked whichever scheme
    uses it, so that a bad value is refused the same way for all; each scheme receives
    the options it takes (``backend``, ``blas_threads`` and ``factor_threads`` the
    implicit one, ``max_substeps`` the explicit ones). ``drag=None`` keeps a shared
    system's drag.

    Examples
    --------
    >>> from funicular.examples import chain
    >>> make_integrator(chain(4), "rk4").name
    'rk4'
    """
    keep_drag = drag is None
    given = {**locals(), "integrator": name, "drag": DEFAULT if keep_drag else drag}
    settings = options_from(DynamicsOptions, options, given)
    cls = integrator_class(settings.integrator)
    backend = None if settings.backend is None else check_backend(settings.backend)
    drag = None if keep_drag else settings.drag
    if issubclass(cls, ImplicitEulerIntegrator):
        return cls(
            model,
            drag=drag,
            backend=backend,
            blas_threads=settings.blas_threads,
            factor_threads=settings.factor_threads,
        )
    assert issubclass(cls, ExplicitIntegrator)
    return cls(model, drag=drag, max_substeps=settings.max_substeps)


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
        integrator: str = DEFAULT,
        *,
        drag: float = DEFAULT,
        backend: str | None = DEFAULT,
        max_substeps: int = DEFAULT,
        blas_threads: int | None = DEFAULT,
        factor_threads: int | None = DEFAULT,
        options: DynamicsOptions | None = None,
    ) -> None:
        settings = options_from(DynamicsOptions, options, locals())
        self._settings = settings
        self._schemes: dict[str, TimeIntegrator] = {}
        first = make_integrator(model, options=settings)
        self.system = first.system
        self._schemes[first.name] = first
        self._scheme = first
        # every scheme's options (checked by make_integrator), whichever is current
        self.backend = settings.backend
        self.max_substeps = settings.max_substeps
        self.blas_threads = settings.blas_threads
        self.factor_threads = settings.factor_threads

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
            shared = self._settings.replace(integrator=name)
            self._schemes[name] = make_integrator(self.system, drag=None, options=shared)
        self._scheme = self._schemes[name]

    def step(self, state: State, dt: float) -> tuple[State, StepInfo]:
        """One step of the current scheme (see :meth:`TimeIntegrator.step`)."""
        return self._scheme.step(state, dt)

    def __getattr__(self, attribute: str) -> Any:
        if attribute.startswith("__") or attribute in ("_scheme", "_schemes", "_settings"):
            raise AttributeError(attribute)
        return getattr(self._scheme, attribute)
