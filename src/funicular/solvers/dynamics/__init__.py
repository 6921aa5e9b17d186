"""Time integration: watch the particles fall into equilibrium.

Equations of motion on the free degrees of freedom (supports are removed
dofs, exactly as in the static solver)::

    M a = f_springs(x) + f_damping(x, v) − c_drag v + m g + P

``f_damping`` acts along each spring on the relative velocity of its ends
(coefficient ``springs_damping``, force per unit relative speed); ``c_drag``
is viscous drag on every particle (the surrounding medium, force per unit
speed). Time is physical: seconds in the model's mass and stiffness units.
Every integrator evaluates the springs through the same kernels
(:class:`funicular.assembly.Incidence`, :class:`funicular.assembly.SpringsAt`), compiled
by numba where :mod:`funicular.kernels` selects them, NumPy otherwise.

Integrators
-----------
One class per scheme, built once per model, with one interface
(:class:`~.base.TimeIntegrator`: ``step(state, dt) -> (state, info)``,
``update(model)`` for value edits), the shape of warp.sim's integrators.
:data:`INTEGRATORS` names them and :func:`make_integrator` builds one by name.

``implicit`` — :class:`ImplicitEulerIntegrator`
    Linearised backward Euler (Baraff & Witkin, 1998) with a line search on the
    incremental potential; its linear systems are solved by
    :class:`~.step_system.StepSolver` (conjugate gradients preconditioned by an
    earlier factorisation). Stable for stiff springs at a display-rate step; it damps
    (numerically) what it cannot resolve.
``rk4`` — :class:`RK4Integrator`
    Classical explicit Runge–Kutta, as in the Processing particle-spring library the
    paper used. Conditionally stable: see :func:`stable_step`.
``semi-implicit`` — :class:`SemiImplicitEulerIntegrator`
    Symplectic Euler, v' = v + h a(x, v), x' = x + h v': the cheap explicit option;
    energy oscillates but does not drift.

Modules: :mod:`.system` (the model prepared for integration, measurement),
:mod:`.base` (the interface), :mod:`.implicit_euler` and :mod:`.step_system` (the
implicit step and its linear algebra), :mod:`.explicit`, :mod:`.rk4`,
:mod:`.semi_implicit`, :mod:`.schemes` (names and factory), :mod:`.simulation`
(stop rules, the recorder, :func:`simulate`).

Examples
--------
>>> from funicular.examples import chain
>>> from funicular.solvers.dynamics import StopRules, simulate
>>> run = simulate(chain(6), drag=2.0, stop=StopRules(max_speed=1e-4, max_time=60))
>>> run.settled, run.stopped_by
(True, 'max_speed')
"""

from .base import TimeIntegrator
from .explicit import ExplicitIntegrator
from .implicit_euler import ImplicitEulerIntegrator
from .rk4 import RK4Integrator
from .schemes import (
    INTEGRATOR_CLASSES,
    INTEGRATORS,
    Integrator,
    check_integrator,
    integrator_class,
    make_integrator,
    stable_step,
)
from .semi_implicit import SemiImplicitEulerIntegrator
from .simulation import (
    DEFAULT_MAX_STEPS,
    EQUILIBRIUM_RESIDUAL,
    Frames,
    Recorder,
    Simulation,
    StopRules,
    run_steps,
    simulate,
)
from .system import MotionSystem, StepInfo, check_drag, check_dt, dynamic_masses

__all__ = [
    "INTEGRATORS",
    "INTEGRATOR_CLASSES",
    "DEFAULT_MAX_STEPS",
    "EQUILIBRIUM_RESIDUAL",
    "StopRules",
    "Frames",
    "Simulation",
    "StepInfo",
    "TimeIntegrator",
    "ExplicitIntegrator",
    "ImplicitEulerIntegrator",
    "RK4Integrator",
    "SemiImplicitEulerIntegrator",
    "MotionSystem",
    "Integrator",
    "make_integrator",
    "integrator_class",
    "check_integrator",
    "check_drag",
    "check_dt",
    "simulate",
    "run_steps",
    "Recorder",
    "dynamic_masses",
    "stable_step",
]
