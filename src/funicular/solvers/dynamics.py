"""Time integration: watch the particles fall into equilibrium.

Equations of motion on the free degrees of freedom (supports are removed
dofs, exactly as in the static solver)::

    M a = f_springs(x) + f_damping(x, v) − c_drag v + m g + P

``f_damping`` acts along each spring on the relative velocity of its ends
(coefficient ``springs_damping``, force per unit relative speed); ``c_drag``
is viscous drag on every particle (the surrounding medium, force per unit
speed). Time is physical: seconds in the model's mass and stiffness units.

Integrators
-----------
``implicit``
    Linearised backward Euler (Baraff & Witkin, "Large steps in cloth
    simulation", 1998)::

        (M + h C + h² K) Δv = h (f − h K v),   v' = v + Δv,   x' = x + h v'

    with K = −∂f/∂x the tangent stiffness (the ``"pd"`` treatment of
    :func:`funicular.assembly.springs_stiffness_blocks`, which keeps the
    system positive definite) and C the damping matrix (spring damping plus
    drag). The system is solved by conjugate gradients preconditioned with a
    sparse Cholesky factorisation of an earlier step's matrix (on the same
    :class:`~funicular.structure.Structure` and scatter as the static solver),
    refactorised when it no longer serves; products with the matrix come
    straight from the springs, so it is assembled only for a factorisation.
    Stable for stiff springs at a display-rate step; it damps (numerically)
    what it cannot resolve.
``rk4``
    Classical explicit Runge–Kutta, as in the Processing particle-spring
    library the paper used. Conditionally stable: see *Stable step*.
``semi-implicit``
    Symplectic (semi-implicit) Euler, v' = v + h a(x, v), x' = x + h v':
    the cheap explicit option; energy oscillates but does not drift.

Stable step
-----------
The largest rate of the linearised system is bounded by block Gershgorin on
M⁻¹K and M⁻¹C: with ``ω² = max_i (2 / M_i) Σ_{s∋i} (k_s + |N_s| / l_s)`` and
``γ = max_i (2 Σ_{s∋i} c_s + c_drag) / M_i`` every eigenvalue λ of the
first-order system has ``|λ| ≤ ρ = (γ + √(γ² + 4ω²)) / 2`` (for a chain of
equal masses ω is exact: 2√(k/m)). RK4 is stable for ``h ρ ≤ 2.78``
(≈ 2.8/ω_max). Symplectic Euler is linearly stable up to ``h ω = 2``, but
near that limit the nonlinear coupling of a swinging net pumps energy into
the stiff modes, so it keeps ``h ρ ≤ 1.4``. A step ``dt`` larger than
``0.9 × limit / ρ`` is split into equal sub-steps, at most
``max_substeps`` of them, beyond which
:class:`~funicular.errors.SolverError` says so (use ``implicit`` then).
The estimate is refreshed every step (geometric stiffness changes).

Massless particles
------------------
A free particle of zero mass has no inertia and would accelerate without
bound. For dynamics every particle's inertia is ``max(m_i, m_floor)`` with
``m_floor = 1e-3 ×`` the mean of the positive masses (1e-3 if there are
none); gravity still acts on the true mass, so the static equilibrium the
motion settles to is unchanged.

Stop rules
----------
See :class:`StopRules`. Every run is bounded (time or step limit); a run that
ends on its limit while settle limits were asked for says "never settled" and
names free-falling particles (parts that no support holds against a net
load). A step that produces a non-finite value is rejected and the run stops
at once, naming the step and the particles: the state never holds a NaN.

Examples
--------
>>> from funicular.examples import chain
>>> from funicular.solvers.dynamics import StopRules, simulate
>>> run = simulate(chain(6), drag=2.0, stop=StopRules(max_speed=1e-4, max_time=60))
>>> run.settled, run.stopped_by
(True, 'max_speed')
"""

from __future__ import annotations

import math
import os
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ..analysis import load_scale
from ..assembly import (
    particles_spring_forces,
    springs_axial_forces,
    springs_damping_forces,
    springs_of,
    springs_vectors,
)
from ..errors import ModelError, SolverError
from ..linalg import Factorizer, blas_limit
from ..model import Model
from ..state import State
from ..structure import BlockScatter, Structure, build_structure
from .static import unsupported_particles

__all__ = [
    "INTEGRATORS",
    "DEFAULT_MAX_STEPS",
    "StopRules",
    "Frames",
    "Simulation",
    "StepInfo",
    "Integrator",
    "simulate",
    "dynamic_masses",
    "stable_step",
]

INTEGRATORS = ("implicit", "rk4", "semi-implicit")
DEFAULT_MAX_STEPS = 100_000
"""Step limit applied when a :class:`StopRules` gives neither a time nor a step limit."""

_TINY = 1e-300
_MASS_FLOOR = 1e-3
_RK4_LIMIT = 2.78
_SYMPLECTIC_LIMIT = 1.4
_SAFETY = 0.9
_NEWTON_ITERATIONS = 10
_PCG_ITERATIONS = 8
# conjugate-gradient iterations a factorisation may serve before the next, per back end:
# about what one factorisation costs in triangular solves (PARDISO factorises ~3.6x faster
# than CHOLMOD for the same solves; bench_dynamics at 10⁴ / 10⁵ particles with PARDISO:
# 103 / 9.0 steps/s with 16, 119 / 10.0 with 8, 115 / 9.5 with 4)
_PCG_BUDGETS = {"pardiso": 8, "cholmod": 16, "superlu": 16}
_PCG_TOLERANCE = 5e-2  # inexact Newton forcing term (see Stepper._solve)
_EPS = float(np.finfo(float).eps)


def _positive_or_none(value: float | int | None, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ModelError(f"stop rule {name} must be a number, got {value!r}")
    if not (math.isfinite(float(value)) and float(value) > 0):
        raise ModelError(f"stop rule {name} must be a finite number > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class StopRules:
    """When a run stops.

    Settle limits (all that are given must hold at once, checked after each
    step): ``max_speed`` (largest particle speed), ``max_displacement``
    (largest particle movement in the last step), ``relative_residual``
    (largest out-of-balance force over the total applied load).

    Bounds: ``max_time`` (simulated seconds; the last step is shortened to
    land on it) and ``max_steps``. When neither is given, ``max_steps`` is
    :data:`DEFAULT_MAX_STEPS`, so every run ends.

    Examples
    --------
    >>> StopRules(max_speed=1e-3).bounds
    (None, 100000)
    """

    max_speed: float | None = None
    max_displacement: float | None = None
    relative_residual: float | None = None
    max_time: float | None = None
    max_steps: int | None = None

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_displacement", "relative_residual", "max_time"):
            object.__setattr__(self, name, _positive_or_none(getattr(self, name), name))
        steps = self.max_steps
        if steps is not None:
            if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
                raise ModelError(f"stop rule max_steps must be an integer >= 1, got {steps!r}")
            object.__setattr__(self, "max_steps", int(steps))

    @property
    def bounds(self) -> tuple[float | None, int | None]:
        """(max_time, max_steps) in force: at least one is not None."""
        if self.max_time is None and self.max_steps is None:
            return None, DEFAULT_MAX_STEPS
        return self.max_time, self.max_steps

    @property
    def settle_limits(self) -> dict[str, float]:
        """The settle limits that were given, by name."""
        return {
            name: getattr(self, name)
            for name in ("max_speed", "max_displacement", "relative_residual")
            if getattr(self, name) is not None
        }


class Frames(NamedTuple):
    """Recorded snapshots: ``times (k,)`` and ``positions (k, n, 3)``."""

    times: np.ndarray
    positions: np.ndarray


class StepInfo(NamedTuple):
    """What one step reports (all measured at the new state)."""

    max_speed: float
    max_displacement: float
    relative_residual: float
    kinetic_energy: float
    substeps: int


class Simulation(NamedTuple):
    """What :func:`simulate` (and :meth:`funicular.session.Session.run`) return.

    Attributes
    ----------
    state : State
        The last (finite) state.
    stop_reason : str
        Why the run stopped, in words.
    settled : bool
        True when the settle limits of the :class:`StopRules` were met.
    steps : int
        Steps taken (sub-steps not counted).
    time : float
        Simulated time at the end (s).
    max_speed : float
        Largest particle speed at the end.
    relative_residual : float
        Largest out-of-balance force over the total applied load at the end.
    frames : Frames or None
        Recorded snapshots, when recording was asked for.
    free_falling : tuple of int
        Particles no support holds against a net load (they fall forever).
    stopped_by : str
        Which rule stopped the run: ``"max_speed"``, ``"max_displacement"``,
        ``"relative_residual"`` (the settle limits that held, joined by ``+``),
        ``"max_time"``, ``"max_steps"``, ``"non_finite"`` or ``"stopped"``
        (a session stopped from outside).
    kinetic_energy : float
        Kinetic energy at the end.
    substeps : int
        Largest number of sub-steps an explicit integrator split a step into.
    seconds : float
        Wall time of the run.
    """

    state: State
    stop_reason: str
    settled: bool
    steps: int
    time: float
    max_speed: float
    relative_residual: float
    frames: Frames | None
    free_falling: tuple
    stopped_by: str = ""
    kinetic_energy: float = 0.0
    substeps: int = 1
    seconds: float = 0.0


def dynamic_masses(masses: np.ndarray) -> np.ndarray:
    """Inertia of each particle for dynamics: ``max(m_i, 1e-3 × mean positive mass)``.

    >>> dynamic_masses(np.array([0.0, 2.0, 4.0])).tolist()
    [0.003, 2.0, 4.0]
    """
    masses = np.asarray(masses, float)
    positive = masses[masses > 0]
    floor = _MASS_FLOOR * (float(positive.mean()) if positive.size else 1.0)
    return np.maximum(masses, floor)


class _NonFinite(Exception):
    def __init__(self, particles: list[int]) -> None:
        super().__init__(particles)
        self.particles = particles


class Integrator:
    """Advances a model's state by one time step; owns the structure and factoriser.

    Value changes (positions of supports, stiffness, rest lengths, masses,
    loads, damping) go through :meth:`update` and keep the structure;
    topology or support changes rebuild it (``structure_builds`` counts).

    Parameters
    ----------
    model : Model
    integrator : {"implicit", "rk4", "semi-implicit"}
    drag : float
        Viscous drag on every free particle (force per unit speed).
    backend : str, optional
        Sparse back end for ``implicit`` (see :class:`funicular.linalg.Factorizer`).
    max_substeps : int
        Bound on the sub-steps of an explicit step.
    blas_threads : int or None
        During an implicit step, limit the BLAS / OpenMP thread pools to this
        many threads (default 1) when ``threadpoolctl`` is installed; None leaves
        them. NumPy's and CHOLMOD's OpenBLAS pools spinning against each other
        on a small, shared machine made steps ten times slower
        (``benchmarks/bench_dynamics.py`` measures both). A refactorisation of the
        step matrix, the one call that is dense work, lets the pool the sparse
        factorisation links use ``factor_threads`` (NumPy's stays limited): a 10⁵-particle
        factorisation is then about 1.65× faster with CHOLMOD and with PARDISO alike
        (``benchmarks/bench_linalg.py``). PARDISO keeps the thread count it was
        analysed with for its solves too (MKL's own setting, not the pool limit):
        the step's triangular solves run on those threads as well.
    factor_threads : int or None
        Threads for the sparse factorisation's pool (and PARDISO's solves) while
        ``blas_threads`` holds NumPy's (default None: every core). On a machine shared
        with other busy threads — the live viewer's server and its browser — use 1: a
        parallel solve then waits on a descheduled thread (10⁴ particles with the viewer
        on two cores: 7 steps/s with two PARDISO threads, 28 with one, 24 with CHOLMOD,
        whose solves are serial anyway).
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
        self.name = check_integrator(integrator)
        self.drag = check_drag(drag)
        if isinstance(max_substeps, bool) or int(max_substeps) < 1:
            raise ModelError(f"max_substeps must be an integer >= 1, got {max_substeps!r}")
        self.max_substeps = int(max_substeps)
        self.blas_threads = _threads(blas_threads, "blas_threads")
        self.factor_threads = _threads(factor_threads, "factor_threads")
        self.backend = backend
        self.structure: Structure | None = None
        self.structure_builds = 0
        self._factorizer: Factorizer | None = None
        self.update(model)

    # ---------------------------------------------------------------- set-up
    def update(self, model: Model, *, topology: bool | None = None) -> None:
        """Take the values of ``model``; rebuild the structure only if topology/supports changed.

        ``topology=None`` checks; ``False`` promises they did not change.
        """
        self.model = model
        self.springs = springs_of(model)
        self.masses = dynamic_masses(model.masses)
        self.external = model.external_forces
        self.free = ~model.fixed
        self.scale = load_scale(model)
        rebuild = (
            self.structure is None
            or topology is True
            or (topology is None and not self.structure.matches(model.springs_ends, model.fixed))
        )
        if rebuild:
            self.structure = build_structure(model.springs_ends, model.fixed)
            self.structure_builds += 1
            self._factorizer = Factorizer(self.backend)
            self._assembly = BlockScatter(self.structure)
            self._incidence = _Incidence(self.structure, model.springs_ends)
            self._preconditioner = None
            self._pcg_spent = 0
            self._recycled: np.ndarray | None = None  # where the preconditioner errs (see _pcg)
        free_dofs = self._free_dofs = self.structure.free_dofs
        self._fixed_dofs = np.flatnonzero(model.fixed.ravel())
        self._mass_free = np.repeat(self.masses, 3)[free_dofs]
        self._external_free = self.external.ravel()[free_dofs]
        self._movable = np.flatnonzero(self.free.any(axis=1))
        self._movable_masses = self.masses[self._movable]
        # per particle: Σ c_s over its springs (for the stable-step bound)
        self._damping_sum = np.bincount(
            model.springs_ends.ravel(),
            weights=np.repeat(self.springs.damping, 2),
            minlength=model.n_particles,
        )
        self._springs_at: _SpringsAt | None = None  # the last evaluation, valid for this model
        self._static: np.ndarray | None = None  # its out-of-balance force (nf,)
        self.pcg_iterations = 0
        self._falling: list[int] | None = None

    @property
    def free_falling(self) -> list[int]:
        """Particles that no support holds against a net load (computed once per model)."""
        if self._falling is None:
            with np.errstate(over="ignore"):
                self._falling = unsupported_particles(self.model)[0]
        return self._falling

    def set_drag(self, drag: float) -> None:
        """Change the particle drag coefficient."""
        self.drag = check_drag(drag)

    def set_integrator(self, name: str) -> None:
        """Switch the integrator (structure kept)."""
        self.name = check_integrator(name)

    @property
    def factorizations(self) -> int:
        """Sparse factorisations done since the structure was (re)built."""
        return 0 if self._factorizer is None else self._factorizer.factorizations

    # ---------------------------------------------------------------- forces
    def _total_forces(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """All forces on the particles (n, 3): springs with their damping, drag and loads."""
        springs = self.springs
        d, lengths = springs_vectors(x, springs.ends)
        axial, _ = springs_axial_forces(lengths, springs)
        if springs.damping.any():  # along the spring, like extra tension: one pass for both
            axial = axial + springs_damping_forces(d, lengths, v, springs)
        n = self.model.n_particles
        total = particles_spring_forces(n, springs.ends, d, lengths, axial) + self.external
        return total - self.drag * v if self.drag else total

    def _springs(self, positions: np.ndarray) -> _SpringsAt:
        """The springs at ``positions``: the last step's evaluation when it was made there."""
        last = self._springs_at
        if last is not None and (
            (last.positions is positions and not positions.flags.writeable)
            or np.array_equal(last.positions, positions)
        ):
            return last
        return _SpringsAt.of(self._incidence, self.springs, positions)

    def _static_net(self, x: np.ndarray) -> np.ndarray:
        """Spring forces plus loads on the free unknowns (nf,): the out-of-balance force at rest."""
        return self._springs(x).forces.reshape(-1)[self._free_dofs] + self._external_free

    def axial_forces(self, positions: np.ndarray) -> np.ndarray:
        """(m,) axial spring forces at ``positions`` (+ tension)."""
        return self._springs(positions).axial.copy()

    def _accelerations(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        total = self._total_forces(x, v)
        a = total / self.masses[:, None]
        return np.where(self.free, a, 0.0)

    def rate_bound(self, x: np.ndarray) -> float:
        """ρ: an upper bound on |λ| of the linearised system at ``x`` (see module notes)."""
        springs = self.springs
        n = self.model.n_particles
        if len(springs.k) == 0:
            omega2 = 0.0
        else:
            _, lengths = springs_vectors(x, springs.ends)
            axial, active = springs_axial_forces(lengths, springs)
            geometric = np.abs(axial) / np.maximum(lengths, _TINY)
            per_spring = np.where(active, springs.k, 0.0) + geometric
            per_particle = np.bincount(
                springs.ends.ravel(), weights=np.repeat(per_spring, 2), minlength=n
            )
            movable = self.free.any(axis=1)
            omega2 = float(np.max(2 * per_particle[movable] / self.masses[movable], initial=0.0))
        movable = self.free.any(axis=1)
        gamma = float(
            np.max((2 * self._damping_sum[movable] + self.drag) / self.masses[movable], initial=0.0)
        )
        return 0.5 * (gamma + math.sqrt(gamma * gamma + 4 * omega2))

    # ------------------------------------------------------------------ step
    def step(self, state: State, dt: float) -> tuple[State, StepInfo]:
        """One step of length ``dt`` from ``state``.

        Raises
        ------
        SolverError
            An explicit step would need more than ``max_substeps`` sub-steps,
            or a non-finite value appeared (the state is left as it was; the
            message names the particles).
        """
        x0 = np.asarray(state.positions)
        v0 = np.asarray(state.velocities)
        substeps = 1
        implicit = self.name == "implicit"
        # measure() inside too: its dot products are BLAS calls, which fighting pools slow
        with np.errstate(all="ignore"), blas_limit(self.blas_threads if implicit else None):
            if implicit:
                x, v = self._implicit(x0, v0, dt)
            else:
                limit = _RK4_LIMIT if self.name == "rk4" else _SYMPLECTIC_LIMIT
                rho = self.rate_bound(x0)
                h_stable = _SAFETY * limit / rho if rho > 0 else math.inf
                substeps = max(1, math.ceil(dt / h_stable - 1e-9)) if math.isfinite(h_stable) else 1
                if substeps > self.max_substeps:
                    raise SolverError(
                        f"{self.name}: the step dt = {dt:.4g} s is {dt / h_stable:.4g} times the "
                        f"stable step {h_stable:.4g} s (≈ {limit:g}/ρ with the rate bound "
                        f"ρ = {rho:.4g} 1/s from stiffness and mass), more than max_substeps = "
                        f"{self.max_substeps}; use a smaller dt, softer springs or the implicit "
                        "integrator"
                    )
                h = dt / substeps
                x, v = x0, v0
                for _ in range(substeps):
                    if self.name == "rk4":
                        x, v = self._rk4(x, v, h)
                    else:
                        x, v = self._symplectic(x, v, h)
                    if not (np.isfinite(x).all() and np.isfinite(v).all()):
                        break
            if not (np.isfinite(x).all() and np.isfinite(v).all()):
                bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
                raise _NonFinite(np.flatnonzero(bad).tolist())
            static = self._static if implicit else self._static_net(x)
            info = self.measure(x, v, x0, static)
        x.setflags(write=False)  # both are new arrays of this step: the state keeps them
        v.setflags(write=False)
        return State(x, v, float(state.time + dt)), info._replace(substeps=substeps)

    def measure(
        self,
        x: np.ndarray,
        v: np.ndarray,
        x_before: np.ndarray | None = None,
        static: np.ndarray | None = None,
    ) -> StepInfo:
        """Speeds, displacement, residual and kinetic energy of a state.

        ``static`` is the out-of-balance force on the free unknowns (nf,) when known.
        """
        movable = self._movable  # per-particle values are taken from these (not rows of (n, 3))
        squares = np.einsum("ij,ij->i", v, v)[movable]
        max_speed = math.sqrt(float(squares.max(initial=0.0)))
        if x_before is None:
            max_disp = 0.0
        else:
            dx = x - x_before
            max_disp = math.sqrt(float(np.einsum("ij,ij->i", dx, dx)[movable].max(initial=0.0)))
        if static is None:
            static = self._static_net(x)
        residual = float(np.abs(static).max(initial=0.0))
        energy = 0.5 * float(self._movable_masses @ squares)
        return StepInfo(max_speed, max_disp, residual / self.scale, energy, 1)

    def _implicit(self, x: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Backward Euler as the minimum of the incremental potential, Newton from x.

        h² Φ(y) = ½ |y − x − h v|²_M + h² (E(y) − f_ext · y) + ½ h |y − x|²_(C + c_drag I)

        Its first Newton step from ``x`` is exactly the linearised (Baraff–Witkin)
        step; it is kept when it lowers Φ enough (Armijo), which is the normal
        case: one linear solve and one evaluation of the springs per step (the
        evaluation at the accepted point is where the next step starts, and gives
        :meth:`measure` its out-of-balance force). Otherwise the step is halved until
        Φ falls, and Newton goes on (at most ``_NEWTON_ITERATIONS``): large steps of
        a violently moving net stay dissipative instead of overshooting.
        """
        structure = self.structure
        assert structure is not None and self._factorizer is not None
        springs = self.springs
        incidence = self._incidence
        n = self.model.n_particles
        free, fixed = self._free_dofs, self._fixed_dofs
        y = x
        support_motion = h * v.reshape(-1)[fixed]
        if support_motion.any():  # supports move with their prescribed velocity
            y = x.copy()
            y.reshape(-1)[fixed] += support_motion
        xf = x.reshape(-1)[free]
        target = xf + h * v.reshape(-1)[free]
        mass = self._mass_free
        external = self._external_free
        drag = self.drag
        damping, u0 = None, None
        if springs.damping.any():
            start = self._springs(x)
            u0 = start.vectors / np.maximum(start.lengths, _TINY)
            damping = h * springs.damping

        def objective(
            at: _SpringsAt, yf: np.ndarray, static: np.ndarray | None = None
        ) -> tuple[float, np.ndarray, np.ndarray]:
            """Φ (times h²), its gradient and the out-of-balance force at rest, at ``at``.

            ``static``: that force when known; ``yf is xf`` at the start (no drag term).
            """
            ahead = yf - target
            inertia = mass * ahead
            value = 0.5 * float(inertia @ ahead) + h * h * (at.energy - float(external @ yf))
            if static is None:
                static = at.forces.reshape(-1)[free] + external
            grad = inertia - (h * h) * static
            if drag and yf is not xf:
                dyf = yf - xf
                value += 0.5 * h * drag * float(dyf @ dyf)
                grad += (h * drag) * dyf
            if damping is not None:
                rel = np.einsum("ij,ij->j", u0, incidence.vectors(at.positions - x))
                value += 0.5 * float(damping @ (rel * rel))
                grad += incidence.sums(damping * rel * u0)
            return value, grad, static

        yf = xf  # y moves from x on the supports only
        at = self._springs(y)
        value, grad, static = objective(at, yf, self._static if at is self._springs_at else None)
        diagonal = mass + h * drag
        iterations = _NEWTON_ITERATIONS if structure.n_free else 0  # else nothing moves freely
        for iteration in range(iterations):
            system = _StepMatrix(at, springs.k, h, diagonal, u0, damping, incidence)
            if not (system.finite() and np.isfinite(grad).all()):
                raise _NonFinite(_springs_particles(springs.ends, system.non_finite()))
            step = -self._solve(system, grad)
            slope = float(grad @ step)
            alpha, accepted = 1.0, False
            for _ in range(30):
                t_yf = yf + alpha * step
                trial = y.copy()
                trial.reshape(-1)[free] = t_yf
                t_at = _SpringsAt.of(incidence, springs, trial)
                t_value, t_grad, t_static = objective(t_at, t_yf)
                if alpha == 1.0 and not (np.isfinite(t_value) and np.isfinite(t_grad).all()):
                    # the step itself overflows: report it here, do not hide it by shortening
                    bad = ~np.isfinite(trial).all(axis=1)
                    if not bad.any():
                        g = np.zeros(3 * n)
                        g[free] = ~np.isfinite(t_grad)
                        bad = g.reshape(n, 3).any(axis=1)
                        bad[_springs_particles(springs.ends, ~np.isfinite(t_at.lengths))] = True
                    if not bad.any():
                        bad = np.abs(trial - y).max(axis=1) >= np.abs(trial - y).max()
                    raise _NonFinite(np.flatnonzero(bad).tolist())
                noise = 1e3 * _EPS * (abs(value) + abs(t_value))
                if np.isfinite(t_value) and (t_value <= value + 1e-4 * alpha * slope + noise):
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted:
                break  # Φ is at its minimum to round-off
            y, yf, value, grad, static, at = trial, t_yf, t_value, t_grad, t_static, t_at
            if alpha == 1.0:
                if iteration == 0:
                    break  # the linearised (Baraff–Witkin) step lowered Φ enough: keep it
                moved = float(np.abs(yf - xf).max(initial=0.0))
                if float(np.abs(step).max(initial=0.0)) <= 1e-6 * moved:
                    break  # Newton has converged on the backward-Euler step
        if y is x:
            y = x.copy()  # the new state owns its arrays
        v_new = (y - x) / h
        v_new.reshape(-1)[fixed] = v.reshape(-1)[fixed]
        self._springs_at = at  # the next step starts here unless the state is changed
        self._static = static  # the out-of-balance force at y, for measure()
        return y, v_new

    def _solve(self, A: _StepMatrix, b: np.ndarray) -> np.ndarray:
        """Solve the step system A x = b.

        Conjugate gradients preconditioned by the last factorisation first (the step matrix
        changes little from one step to the next); a fresh factorisation when that does not
        reach a relative residual of ``_PCG_TOLERANCE`` within ``_PCG_ITERATIONS``, or once
        the iterations since the last factorisation add up to the back end's budget in
        ``_PCG_BUDGETS`` (about what one of its factorisations costs in triangular solves:
        the rent-or-buy rule). This is an inexact Newton step with forcing term 0.05: the
        linear system is solved to 5 % of its right-hand side, which is usually the stale
        factorisation's solve itself (no conjugate-gradient iteration at all). When it is
        not, the start is first corrected along the last correction made with this
        factorisation (see :func:`_pcg`): the factorisation errs in much the same direction
        from one step to the next, and that one product with the matrix often takes the
        place of an iteration's triangular solve (over 150 steps of a falling 10⁴-particle
        net: 102 iterations and 5 factorisations instead of 120 and 7). The step is then
        backward Euler's to within 5 % of its correction — of the order of backward Euler's
        own O(h) error at display-rate steps — the line search on Φ still keeps every step
        dissipative, and a settled form is the exact equilibrium (the out-of-balance force
        is evaluated exactly). Measured on a falling 40×40 grid at dt = 1/30 s after 2 s:
        backward Euler is 1.3 % of the span away from a 1/240 s reference with a 1e-3
        forcing term and 2.1 % with 0.05, while 0.05 makes a 10⁴-particle step about 2×
        faster. The rule counts iterations, not seconds, so a run is reproducible (on one
        back end).
        """
        assert self._factorizer is not None
        budget = _PCG_BUDGETS[self._factorizer.backend]
        if self._preconditioner is not None and self._pcg_spent < budget:
            x, iterations, correction = _pcg(
                A,
                b,
                self._preconditioner.solve,
                _PCG_TOLERANCE,
                _PCG_ITERATIONS,
                self._recycled,
            )
            self.pcg_iterations += iterations
            self._pcg_spent += iterations
            if x is not None:
                if correction is not None:
                    self._recycled = correction
                return x
        assert self._factorizer is not None and self.structure is not None
        matrix = self.structure.matrix(self._assembly.data(*A.blocks()))
        cores = self.factor_threads or os.cpu_count() or 1
        with blas_limit(self.blas_threads, cores):
            fac = self._factorizer.factor(matrix)
        if not fac.positive_definite:
            raise SolverError("implicit: the step matrix M + hC + h²K is not positive definite")
        self._preconditioner = fac
        self._pcg_spent = 0
        self._recycled = None
        return fac.solve(b)

    def _rk4(self, x: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        fixed_v = np.where(self.free, 0.0, v)  # supports move with their prescribed velocity
        a1 = self._accelerations(x, v)
        x2, v2 = x + 0.5 * h * v, v + 0.5 * h * a1
        a2 = self._accelerations(x2, v2)
        x3, v3 = x + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = self._accelerations(x3, v3)
        x4, v4 = x + h * v3, v + h * a3
        a4 = self._accelerations(x4, v4)
        x_new = x + (h / 6) * (v + 2 * v2 + 2 * v3 + v4)
        v_new = v + (h / 6) * (a1 + 2 * a2 + 2 * a3 + a4)
        v_new = np.where(self.free, v_new, fixed_v)
        return x_new, v_new

    def _symplectic(self, x: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        v_new = v + h * self._accelerations(x, v)
        return x + h * v_new, v_new


def _threads(value: int | None, name: str) -> int | None:
    if value is not None and (isinstance(value, bool) or int(value) < 1):
        raise ModelError(f"{name} must be an integer >= 1 or None, got {value!r}")
    return None if value is None else int(value)


def check_integrator(name: str) -> str:
    """Return ``name`` if it is a known integrator, else raise :class:`ModelError`."""
    if name not in INTEGRATORS:
        raise ModelError(
            f"unknown integrator {name!r}; use " + ", ".join(repr(i) for i in INTEGRATORS)
        )
    return name


def check_drag(drag: float) -> float:
    """A drag coefficient must be a finite number >= 0."""
    if isinstance(drag, bool) or not isinstance(drag, (int, float, np.integer, np.floating)):
        raise ModelError(f"drag must be a number, got {drag!r}")
    if not (math.isfinite(float(drag)) and drag >= 0):
        raise ModelError(f"drag must be a finite number >= 0, got {drag!r}")
    return float(drag)


def check_dt(dt: float) -> float:
    """A time step must be a finite number > 0."""
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
        raise ModelError(f"dt must be a number, got {dt!r}")
    if not (math.isfinite(float(dt)) and dt > 0):
        raise ModelError(f"dt must be a finite number > 0, got {dt!r}")
    return float(dt)


def stable_step(model: Model, integrator: str = "rk4", *, drag: float = 0.0) -> float:
    """The largest step an explicit integrator takes without sub-stepping, at the drawn positions.

    ``inf`` for ``implicit`` (unconditionally stable) or a model with nothing to move.

    >>> from funicular.examples import chain
    >>> round(stable_step(chain(4, stiffness=100.0, rest_length=2.5)), 4)
    0.1251
    """
    check_integrator(integrator)
    if integrator == "implicit":
        return math.inf
    stepper = Integrator(model, integrator, drag=drag)
    rho = stepper.rate_bound(model.positions)
    limit = _RK4_LIMIT if integrator == "rk4" else _SYMPLECTIC_LIMIT
    return _SAFETY * limit / rho if rho > 0 else math.inf


class _Incidence:
    """Which particles each spring joins, as sparse ±1 matrices: gathers and scatters.

    ``G`` maps the flat positions (3n,) to the spring vectors x_j − x_i, one row per
    axis (3, m), so that per-spring arithmetic runs over contiguous rows; ``G_free`` is
    its restriction to the free unknowns (nf,). Their transposes sum per-spring vectors
    onto the particles: one sparse product in place of six ``bincount`` calls.
    """

    def __init__(self, structure: Structure, ends: np.ndarray) -> None:
        m = len(ends)
        self.m = m
        ends = np.asarray(ends, np.int64).reshape(m, 2)
        axis = np.arange(3)[:, None, None]
        rows = np.broadcast_to(axis * m + np.arange(m)[None, :, None], (3, m, 2))
        columns = 3 * ends[None, :, :] + axis
        signs = np.broadcast_to(np.array([-1.0, 1.0]), (3, m, 2))
        shape = (3 * m, 3 * structure.n_particles)
        gather = sp.csr_matrix((signs.ravel(), (rows.ravel(), columns.ravel())), shape=shape)
        self._gather = gather
        self._pulls = (-gather).T.tocsr()  # −Gᵀ: a spring pulls its first end along +pull
        self._gather_free = gather[:, structure.free_dofs].tocsr()
        self._scatter_free = self._gather_free.T.tocsr()

    def vectors(self, x: np.ndarray) -> np.ndarray:
        """Spring vectors (3, m) of particle positions (or displacements) ``x`` (n, 3)."""
        return (self._gather @ x.reshape(-1)).reshape(3, self.m)

    def forces(self, pull: np.ndarray) -> np.ndarray:
        """(n, 3) sums of per-spring pulls (3, m), each pulling its first end along +pull."""
        return (self._pulls @ pull.reshape(-1)).reshape(-1, 3)

    def differences(self, p: np.ndarray) -> np.ndarray:
        """p_j − p_i (3, m) of values ``p`` (nf,) on the free unknowns (fixed ones zero)."""
        return (self._gather_free @ p).reshape(3, self.m)

    def sums(self, w: np.ndarray) -> np.ndarray:
        """Gᵀ w on the free unknowns (nf,): + w on each spring's second end, − w on its first."""
        return self._scatter_free @ w.reshape(-1)


class _SpringsAt(NamedTuple):
    """The springs at one set of positions: what a step, its tangent and the residual need."""

    positions: np.ndarray  # (n, 3)
    vectors: np.ndarray  # (3, m) x_j − x_i
    lengths: np.ndarray  # (m,)
    axial: np.ndarray  # (m,) + tension
    active: np.ndarray  # (m,) the springs that carry force
    energy: float  # Σ ½ k e² over them
    forces: np.ndarray  # (n, 3) spring forces on the particles

    @classmethod
    def of(cls, incidence: _Incidence, springs, positions: np.ndarray) -> _SpringsAt:
        d = incidence.vectors(positions)
        lengths = np.sqrt(np.einsum("ij,ij->j", d, d))
        axial, active = springs_axial_forces(lengths, springs)
        energy = 0.5 * float(axial @ (lengths - springs.rest_lengths))
        forces = incidence.forces(axial / np.maximum(lengths, _TINY) * d)
        return cls(positions, d, lengths, axial, active, energy, forces)


class _StepMatrix:
    """The step matrix M + h C + h² K of one Newton iterate, held per spring.

    Spring s adds the block B = a u uᵀ + g I + c u₀ u₀ᵀ as [[B, −B], [−B, B]] on its
    ends: a = h² (k − g'), g = h² g' with g' = max(N / l, 0) (the ``"pd"`` tangent of
    :func:`funicular.assembly.springs_stiffness_blocks`), c = h c_s along the spring's
    direction u₀ at the start of the step. A product needs no matrix (B δ = a (u · δ) u
    + g δ + c (u₀ · δ) u₀ with δ = p_j − p_i); :meth:`blocks` gives what the CSR
    assembly of a factorisation needs.
    """

    def __init__(
        self,
        at: _SpringsAt,
        k: np.ndarray,
        h: float,
        diagonal: np.ndarray,
        u0: np.ndarray | None,
        damping: np.ndarray | None,
        incidence: _Incidence,
    ) -> None:
        lengths = np.maximum(at.lengths, _TINY)
        geometric = np.maximum(at.axial / lengths, 0.0)
        self.u = at.vectors / lengths
        self.along = h * h * (np.where(at.active, k, 0.0) - geometric)
        self.across = h * h * geometric
        self.diagonal = diagonal
        self.u0, self.damping = u0, damping
        self._incidence = incidence

    def finite(self) -> bool:
        """True when every block is finite (three sums: one non-finite term makes them so)."""
        total = float(np.sum(self.along)) + float(np.sum(self.across)) + float(np.sum(self.u))
        if self.damping is not None:
            total += float(np.sum(self.damping))
        return math.isfinite(total) or not self.non_finite().any()

    def non_finite(self) -> np.ndarray:
        """(m,) the springs whose block is not finite."""
        bad = ~(np.isfinite(self.along) & np.isfinite(self.across) & np.isfinite(self.u).all(0))
        if self.damping is not None:
            bad |= ~np.isfinite(self.damping)
        return bad

    def __matmul__(self, p: np.ndarray) -> np.ndarray:
        delta = self._incidence.differences(p)
        along = np.einsum("ij,ij->j", self.u, delta)
        along *= self.along
        if self.damping is not None:
            damped = np.einsum("ij,ij->j", self.u0, delta)
            damped *= self.damping
        w = delta  # B δ in place of δ (one pass less over the springs' arrays)
        w *= self.across
        w += along * self.u
        if self.damping is not None:
            w += damped * self.u0
        out = self._incidence.sums(w)
        out += self.diagonal * p
        return out

    def blocks(self) -> tuple[np.ndarray, np.ndarray]:
        """The (m, 3, 3) blocks B and the diagonal (nf,), for ``BlockScatter.data``."""
        u = self.u.T
        blocks = self.along[:, None, None] * (u[:, :, None] * u[:, None, :])
        blocks[:, [0, 1, 2], [0, 1, 2]] += self.across[:, None]
        if self.damping is not None:
            u0 = self.u0.T
            blocks += self.damping[:, None, None] * (u0[:, :, None] * u0[:, None, :])
        return blocks, self.diagonal


def _pcg(
    A,
    b: np.ndarray,
    precondition,
    tolerance: float,
    max_iterations: int,
    direction: np.ndarray | None = None,
):
    """Preconditioned conjugate gradients from the preconditioned right-hand side.

    ``direction``, when given, is one where the preconditioner is known to err (the
    correction of the last system solved with it): the start is first corrected along it
    by one Galerkin step, which costs a product with ``A`` and no preconditioner solve (a
    recycled Krylov vector), and kept when it lowers the residual.

    Returns (x, iterations, correction) with ``correction = x − precondition(b)`` (None
    when x is ``precondition(b)`` itself), or (None, iterations, None) when ``tolerance``
    (relative residual) was not reached within ``max_iterations``.
    """
    norm_b = float(np.linalg.norm(b))
    if norm_b == 0.0:
        return np.zeros_like(b), 0, None
    start = precondition(b)
    r = b - A @ start
    goal = tolerance * norm_b
    residual = float(np.linalg.norm(r))
    x = start
    if residual > goal and direction is not None:
        q = A @ direction
        curvature = float(direction @ q)
        if curvature > 0:
            gamma = float(direction @ r) / curvature
            r_along = r - gamma * q
            residual_along = float(np.linalg.norm(r_along))
            if residual_along < residual:
                x, r, residual = start + gamma * direction, r_along, residual_along
    if residual <= goal:
        return x, 0, None if x is start else x - start
    x = x.copy()
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    for k in range(1, max_iterations + 1):
        q = A @ p
        curvature = float(p @ q)
        if not curvature > 0:
            return None, k, None
        alpha = rz / curvature
        x += alpha * p
        r -= alpha * q
        if float(np.linalg.norm(r)) <= goal:
            return x, k, x - start
        z = precondition(r)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return None, max_iterations, None


def _springs_particles(ends: np.ndarray, bad: np.ndarray) -> list[int]:
    """Particles at the ends of the springs flagged in ``bad`` (any shape starting with m)."""
    flagged = bad.reshape(len(ends), -1).any(axis=1)
    return sorted(set(ends[flagged].ravel().tolist()))


def _non_finite_reason(step: int, t: float, particles: Sequence[int]) -> str:
    listed = ", ".join(str(i) for i in particles[:10]) + (", …" if len(particles) > 10 else "")
    return (
        f"non-finite values (NaN or infinity) appeared at step {step} (t = {t:.6g} s) on "
        f"particle{'s' if len(particles) != 1 else ''} {listed}; the step was rejected and the "
        "state is the last finite one (the step is too large for the stiffness, or a load or "
        "stiffness overflows)"
    )


class _Recorder:
    """Keeps frames every ``every`` steps and/or at the given times."""

    def __init__(self, every: int | None, times: Sequence[float] | None) -> None:
        if every is not None and (isinstance(every, bool) or int(every) < 1):
            raise ModelError(f"record_every must be an integer >= 1, got {every!r}")
        self.every = None if every is None else int(every)
        wanted = [] if times is None else [float(t) for t in times]
        for t in wanted:
            if not (math.isfinite(t) and t >= 0):
                raise ModelError(f"record_times must be finite times >= 0, got {t!r}")
        self.times = sorted(set(wanted))
        self.enabled = self.every is not None or bool(self.times)
        self._t: list[float] = []
        self._x: list[np.ndarray] = []
        self._next = 0

    def next_time(self, after: float) -> float | None:
        while self._next < len(self.times) and self.times[self._next] < after - 1e-12:
            self._next += 1
        return self.times[self._next] if self._next < len(self.times) else None

    def offer(self, state: State, step: int, final: bool = False) -> None:
        if not self.enabled:
            return
        t = state.time
        keep = self.every is not None and (step % self.every == 0 or final)
        while self._next < len(self.times) and abs(self.times[self._next] - t) <= 1e-9 * max(1, t):
            keep = True
            self._next += 1
        if keep and not (self._t and self._t[-1] == t):
            self._t.append(t)
            self._x.append(np.array(state.positions))

    def frames(self) -> Frames | None:
        if not self.enabled:
            return None
        if not self._x:
            return Frames(np.zeros(0), np.zeros((0, 0, 3)))
        return Frames(np.array(self._t), np.stack(self._x))


def run_steps(
    stepper: Integrator,
    state: State,
    *,
    dt: float,
    stop: StopRules,
    kinetic_damping: bool = False,
    recorder: _Recorder | None = None,
    progress: Callable[[State, StepInfo], None] | None = None,
    before_step: Callable[[], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    get_stepper: Callable[[], tuple[Integrator, State, float]] | None = None,
) -> Simulation:
    """The bounded stepping loop shared by :func:`simulate` and the session."""
    started = _time.perf_counter()
    dt = check_dt(dt)
    max_time, max_steps = stop.bounds
    limits = stop.settle_limits
    recorder = recorder or _Recorder(None, None)
    start_time = state.time
    info = stepper.measure(np.asarray(state.positions), np.asarray(state.velocities))
    recorder.offer(state, 0)
    steps = 0
    substeps = 1
    previous_energy = info.kinetic_energy
    reason, by = "", ""

    while True:
        if before_step is not None:
            before_step()  # edits apply between steps
        if get_stepper is not None:
            stepper, state, dt = get_stepper()
        t = state.time
        if max_steps is not None and steps >= max_steps:
            by, reason = "max_steps", f"step limit of {max_steps} steps reached at t = {t:.6g} s"
            break
        if max_time is not None and t - start_time >= max_time - 1e-9 * max(1.0, max_time):
            by, reason = "max_time", f"time limit of {max_time:.6g} s reached after {steps} steps"
            break
        if should_stop is not None and should_stop():
            by, reason = "stopped", f"stopped at t = {t:.6g} s after {steps} steps"
            break
        # the step ends at t + dt, or exactly on a record time or the time limit within it
        target = t + dt
        slack = 1e-9 * max(1.0, abs(target))
        landing = recorder.next_time(t + slack) if recorder.times else None
        if landing is not None and landing <= target + slack:
            target = landing
        if max_time is not None and start_time + max_time <= target + slack:
            target = min(target, start_time + max_time)
        h = target - t
        try:
            new, info = stepper.step(state, h)
        except _NonFinite as exc:
            by, reason = "non_finite", _non_finite_reason(steps + 1, target, exc.particles)
            break
        new = new._replace(time=target)
        steps += 1
        substeps = max(substeps, info.substeps)
        reset = False
        if kinetic_damping:
            if info.kinetic_energy < previous_energy:
                reset = True
                # past a peak of kinetic energy: take the motion out (dynamic relaxation)
                new = State.of(new.positions, np.where(stepper.free, 0.0, new.velocities), new.time)
                info = info._replace(max_speed=0.0, kinetic_energy=0.0)
                previous_energy = 0.0
            else:
                previous_energy = info.kinetic_energy
        state = new
        recorder.offer(state, steps)
        if progress is not None:
            progress(state, info)
        settle = limits and not reset  # a kinetic-damping reset zeroes the speed: not a sign
        if settle and all(getattr(info, name) <= value for name, value in limits.items()):
            by = "+".join(limits)
            shown = ", ".join(
                f"{name.replace('_', ' ')} {getattr(info, name):.3g} ≤ {value:.3g}"
                for name, value in limits.items()
            )
            reason = f"settled: {shown} at t = {state.time:.6g} s after {steps} steps"
            break

    if get_stepper is not None:
        stepper, state, dt = get_stepper()
    falling = stepper.free_falling
    settled = by not in ("max_steps", "max_time", "non_finite", "stopped", "")
    if by in ("max_steps", "max_time") and limits:
        reason += "; never settled"
        if falling:
            listed = ", ".join(str(i) for i in falling[:10]) + (", …" if len(falling) > 10 else "")
            reason += f"; free-falling (no support holds them): particles {listed}"
    recorder.offer(state, steps, final=True)
    final = stepper.measure(np.asarray(state.positions), np.asarray(state.velocities))
    return Simulation(
        state=state,
        stop_reason=reason,
        settled=settled,
        steps=steps,
        time=float(state.time),
        max_speed=final.max_speed,
        relative_residual=final.relative_residual,
        frames=recorder.frames(),
        free_falling=tuple(falling),
        stopped_by=by,
        kinetic_energy=final.kinetic_energy,
        substeps=substeps,
        seconds=_time.perf_counter() - started,
    )


def simulate(
    model: Model,
    *,
    integrator: str = "implicit",
    dt: float = 1 / 30,
    drag: float = 0.0,
    kinetic_damping: bool = False,
    stop: StopRules | None = None,
    record_every: int | None = None,
    record_times: Sequence[float] | None = None,
    state: State | None = None,
    progress: Callable[[State, StepInfo], None] | None = None,
    backend: str | None = None,
    max_substeps: int = 1000,
    blas_threads: int | None = 1,
    factor_threads: int | None = None,
) -> Simulation:
    """Integrate the motion of ``model`` from rest (or ``state``) until a stop rule holds.

    Parameters
    ----------
    model : Model
        Spring damping comes from ``model.springs_damping``.
    integrator : {"implicit", "rk4", "semi-implicit"}
    dt : float
        Time step (s); explicit integrators sub-step it when it is above their
        stable step (see the module notes).
    drag : float
        Viscous drag on every particle (force per unit speed).
    kinetic_damping : bool
        Reset velocities to zero whenever the kinetic energy passes a peak.
    stop : StopRules, optional
        Default: ``StopRules()`` (only the default step limit).
    record_every : int, optional
        Keep a frame every this many steps (and the first and last).
    record_times : sequence of float, optional
        Keep frames at exactly these times (steps are shortened to land on them).
    state : State, optional
        Start here (default: the drawn positions at rest, t = 0).
    progress : callable(state, info), optional
        Called after every step.
    backend : str, optional
        Sparse back end for ``implicit``.
    max_substeps : int
        Bound on sub-steps of one explicit step (default 1000).
    blas_threads, factor_threads : int or None
        BLAS threads during implicit steps, and the factorisation's (see :class:`Integrator`).

    Returns
    -------
    Simulation
    """
    stop = StopRules() if stop is None else stop
    if not isinstance(stop, StopRules):
        raise ModelError(f"stop must be a StopRules, got {type(stop).__name__}")
    model.validate()
    dt = check_dt(dt)
    stepper = Integrator(
        model,
        integrator,
        drag=drag,
        backend=backend,
        max_substeps=max_substeps,
        blas_threads=blas_threads,
        factor_threads=factor_threads,
    )
    if state is None:
        state = State.of(model.positions)
    else:
        state = _check_state(state, model)
    recorder = _Recorder(record_every, record_times)
    return run_steps(
        stepper,
        state,
        dt=dt,
        stop=stop,
        kinetic_damping=kinetic_damping,
        recorder=recorder,
        progress=progress,
    )


def _check_state(state: State, model: Model) -> State:
    x = np.asarray(state.positions, float)
    v = np.asarray(state.velocities, float)
    shape = (model.n_particles, 3)
    if x.shape != shape or v.shape != shape:
        raise ModelError(
            f"state must hold positions and velocities of shape {shape}, "
            f"got {x.shape} and {v.shape}"
        )
    bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
    if bad.any():
        i = int(np.argmax(bad))
        raise ModelError(f"state: particle {i} has a non-finite position or velocity")
    if not math.isfinite(float(state.time)):
        raise ModelError(f"state: time must be finite, got {state.time!r}")
    return State.of(x, v, float(state.time))
