"""Implicit (backward) Euler, linearised as Baraff & Witkin's step, with a line search.

Baraff & Witkin, "Large steps in cloth simulation" (1998)::

    (M + h C + h² K) Δv = h (f − h K v),   v' = v + Δv,   x' = x + h v'

with K = −∂f/∂x the tangent stiffness (the ``"pd"`` treatment of
:func:`funicular.assembly.springs_stiffness_blocks`, which keeps the system positive
definite) and C the damping matrix (spring damping plus drag). The system is solved by
:class:`~funicular.solvers.dynamics.step_system.StepSolver` on the same
:class:`~funicular.structure.Structure` and scatter as the static solver. Stable for
stiff springs at a display-rate step; it damps (numerically) what it cannot resolve.
"""

from __future__ import annotations

import numpy as np

from ... import kernels
from ...assembly import SpringsAt
from ...model import Model
from .base import TimeIntegrator
from .step_system import StepMatrix, StepSolver
from .system import MotionSystem, NonFinite, check_threads

__all__ = ["ImplicitEulerIntegrator"]

_TINY = 1e-300
_NEWTON_ITERATIONS = 10
_EPS = float(np.finfo(float).eps)


class ImplicitEulerIntegrator(TimeIntegrator):
    """Backward Euler as the minimum of the incremental potential, Newton from x.

    ``h² Φ(y) = ½ |y − x − h v|²_M + h² (E(y) − f_ext · y) + ½ h |y − x|²_(C + c_drag I)``

    Its first Newton step from ``x`` is exactly the linearised (Baraff–Witkin) step; it
    is kept when it lowers Φ enough (Armijo), which is the normal case: one linear solve
    and one evaluation of the springs per step (the evaluation at the accepted point is
    where the next step starts, and gives the measurement its out-of-balance force).
    Otherwise the step is halved until Φ falls, and Newton goes on (at most 10
    iterations): large steps of a violently moving net stay dissipative instead of
    overshooting.

    Parameters
    ----------
    model : Model or MotionSystem
    drag : float, optional
        Viscous drag on every free particle (None keeps a shared system's).
    backend : str, optional
        Sparse back end (see :class:`funicular.linalg.Factorizer`).
    blas_threads : int or None
        During a step, limit the BLAS / OpenMP thread pools to this many threads
        (default 1) when ``threadpoolctl`` is installed; None leaves them. Two pools
        (NumPy's and the sparse back end's) spinning against each other on a small,
        shared machine slow a step down; ``benchmarks/bench_dynamics.py`` compares both.
    factor_threads : int or None
        Threads of the sparse factorisation's pool (and PARDISO's solves, which keep the
        count they were analysed with) while ``blas_threads`` holds NumPy's; default None:
        one thread below 4,000 free unknowns (a trajectory is then the same to the last bit
        from run to run), every core from there on. Use 1 beside other busy threads (the
        live viewer's server and its browser): a parallel solve then waits on a
        descheduled thread.
    """

    name = "implicit"
    damps_numerically = True

    def __init__(
        self,
        model: Model | MotionSystem,
        *,
        drag: float | None = 0.0,
        backend: str | None = None,
        blas_threads: int | None = 1,
        factor_threads: int | None = None,
    ) -> None:
        self.blas_threads = check_threads(blas_threads, "blas_threads")
        self.factor_threads = check_threads(factor_threads, "factor_threads")
        self.backend = backend
        super().__init__(model, drag=drag)
        self._solver = self._new_solver()

    def _new_solver(self) -> StepSolver:
        structure = self.system.structure
        assert structure is not None
        return StepSolver(structure, self.backend, self.blas_threads, self.factor_threads)

    @property
    def solver(self) -> StepSolver:
        """The step systems' solver of the current structure (a new one after a rebuild)."""
        if self._solver.structure is not self.system.structure:
            self._solver = self._new_solver()
        return self._solver

    @property
    def factorizations(self) -> int:
        """Sparse factorisations done since the structure was (re)built."""
        return self.solver.factorizations

    @property
    def pcg_iterations(self) -> int:
        """Conjugate-gradient iterations since the structure was (re)built."""
        return self.solver.pcg_iterations

    def _step_threads(self) -> int | None:
        return self.blas_threads

    def _advance(self, x: np.ndarray, v: np.ndarray, h: float):
        system = self.system
        springs, incidence = system.springs, system.incidence
        fixed = system.fixed_dofs
        y = x
        support_motion = h * v.reshape(-1)[fixed]
        if support_motion.any():  # supports move with their prescribed velocity
            y = x.copy()
            y.reshape(-1)[fixed] += support_motion
        potential = _IncrementalPotential(system, x, v, h)
        xf = potential.xf
        yf = xf  # y moves from x on the supports only
        at = system.springs_at(y)
        value, grad, static = potential(at, yf, system.last_static if at is system.last else None)
        diagonal = system.mass_free + h * system.drag
        iterations = _NEWTON_ITERATIONS if system.structure.n_free else 0  # else nothing moves
        for iteration in range(iterations):
            extra, bad_others = _others_stiffness(system, at.positions, h)
            matrix = StepMatrix(
                at, springs.k, h, diagonal, potential.u0, potential.damping, incidence, *extra
            )
            if bad_others:
                raise NonFinite(bad_others)
            if not (matrix.finite() and np.isfinite(grad).all()):
                raise NonFinite(_springs_particles(springs.ends, matrix.non_finite()))
            step = -self.solver.solve(matrix, grad)
            found = _line_search(potential, y, yf, value, grad, step)
            if found is None:
                break  # Φ is at its minimum to round-off
            alpha, (y, yf, value, grad, static, at) = found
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
        system.remember(at, static)  # the next step starts here unless the state is changed
        return y, v_new, 1, static


class _IncrementalPotential:
    """Φ (times h²) of one step from (x, v), its gradient and the out-of-balance force."""

    def __init__(self, system: MotionSystem, x: np.ndarray, v: np.ndarray, h: float) -> None:
        self.system, self.x, self.h = system, x, h
        free = system.free_dofs
        fast = kernels.compiled(system.incidence.m)
        if fast is not None:
            self.xf, self.target = np.empty(len(free)), np.empty(len(free))
            fast.start_point(x, v, free, h, self.xf, self.target)
        else:
            self.xf = x.reshape(-1)[free]
            self.target = self.xf + h * v.reshape(-1)[free]
        springs = system.springs
        self.damping: np.ndarray | None = None
        self.u0: np.ndarray | None = None
        if springs.damping.any():
            start = system.springs_at(x)
            self.u0 = start.vectors / np.maximum(start.lengths, _TINY)
            self.damping = h * springs.damping

    def __call__(
        self, at: SpringsAt, yf: np.ndarray, static: np.ndarray | None = None
    ) -> tuple[float, np.ndarray, np.ndarray]:
        """Φ, its gradient and the out-of-balance force at rest, at ``at``.

        ``static``: that force when known; ``yf is xf`` at the start (no drag term).
        """
        system, h = self.system, self.h
        external = system.external_free
        fast = kernels.compiled(system.incidence.m)
        if fast is not None:
            grad = np.empty(len(yf))
            known = static is not None
            if static is None:
                static = np.empty(len(yf))
            drag = system.drag
            value = fast.potential(
                yf,
                self.xf,
                self.target,
                system.mass_free,
                at.forces,
                system.free_dofs,
                external,
                h,
                drag,
                bool(drag) and yf is not self.xf,
                at.energy,
                grad,
                static,
                known,
            )
            if self.damping is not None:
                incidence = system.incidence
                value += fast.damping_terms(
                    at.positions,
                    self.x,
                    incidence.ends,
                    incidence.free_index,
                    self.u0,
                    self.damping,
                    grad,
                )
            return float(value), grad, static
        ahead = yf - self.target
        inertia = system.mass_free * ahead
        value = 0.5 * float(inertia @ ahead) + h * h * (at.energy - float(external @ yf))
        if static is None:
            static = at.forces.reshape(-1)[system.free_dofs] + external
        grad = inertia - (h * h) * static
        drag = system.drag
        if drag and yf is not self.xf:
            dyf = yf - self.xf
            value += 0.5 * h * drag * float(dyf @ dyf)
            grad += (h * drag) * dyf
        if self.damping is not None:
            incidence = system.incidence
            rel = np.einsum("ij,ij->j", self.u0, incidence.vectors(at.positions - self.x))
            value += 0.5 * float(self.damping @ (rel * rel))
            grad += incidence.sums(self.damping * rel * self.u0)
        return value, grad, static


def _line_search(potential, y, yf, value, grad, step):
    """Halve the Newton step until Φ falls enough (Armijo): (alpha, the new iterate), or
    None when no step lowers Φ beyond round-off. A full step that overflows is reported
    (:class:`NonFinite`), not hidden by shortening."""
    system = potential.system
    free = system.free_dofs
    slope = float(grad @ step)
    alpha = 1.0
    fast = kernels.compiled(system.incidence.m)
    for _ in range(30):
        if fast is not None:
            t_yf, trial = np.empty(len(yf)), np.empty(y.shape)
            fast.trial_point(y, free, yf, step, alpha, t_yf, trial)
        else:
            t_yf = yf + alpha * step
            trial = y.copy()
            trial.reshape(-1)[free] = t_yf
        t_at = system.evaluate(trial)
        t_value, t_grad, t_static = potential(t_at, t_yf)
        if alpha == 1.0 and not (np.isfinite(t_value) and np.isfinite(t_grad).all()):
            n = system.model.n_particles
            raise NonFinite(_overflowing(trial, y, t_grad, t_at, free, system.springs.ends, n))
        noise = 1e3 * _EPS * (abs(value) + abs(t_value))
        if np.isfinite(t_value) and (t_value <= value + 1e-4 * alpha * slope + noise):
            return alpha, (trial, t_yf, t_value, t_grad, t_static, t_at)
        alpha *= 0.5
    return None


def _others_stiffness(system: MotionSystem, positions: np.ndarray, h: float):
    """((CSR data, CSR matrix) of h² times the ``"pd"`` Hessian of the element sets beyond
    the spring table, or (None, None) where there are none; the particles of elements whose
    blocks are not finite)."""
    if not system.others:
        return (None, None), []
    structure = system.structure
    data = np.zeros(structure.nnz)
    bad: set[int] = set()
    for t, (s, blocks) in enumerate(
        zip(system.others, system.others_blocks(positions, "pd"), strict=True)
    ):
        broken = ~np.isfinite(blocks.reshape(len(s), -1)).all(axis=1)
        if broken.any():
            p = np.asarray(s.particles, np.int64).reshape(len(s), s.arity)
            bad.update(p[broken].ravel().tolist())
            continue
        data += structure.scatter_tuples(t, blocks)
    data *= h * h
    return (data, structure.matrix(data)), sorted(bad)


def _overflowing(trial, y, t_grad, t_at, free, ends, n) -> list[int]:
    """The particles a full Newton step made non-finite (or moved furthest, failing that)."""
    bad = ~np.isfinite(trial).all(axis=1)
    if not bad.any():
        g = np.zeros(3 * n)
        g[free] = ~np.isfinite(t_grad)
        bad = g.reshape(n, 3).any(axis=1)
        bad[_springs_particles(ends, ~np.isfinite(t_at.lengths))] = True
    if not bad.any():
        bad = np.abs(trial - y).max(axis=1) >= np.abs(trial - y).max()
    return np.flatnonzero(bad).tolist()


def _springs_particles(ends: np.ndarray, bad: np.ndarray) -> list[int]:
    """Particles at the ends of the springs flagged in ``bad`` (any shape starting with m)."""
    flagged = bad.reshape(len(ends), -1).any(axis=1)
    return sorted(set(ends[flagged].ravel().tolist()))
