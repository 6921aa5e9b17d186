"""The model prepared for time integration: what every integrator reads and measures.

A :class:`MotionSystem` holds the flat arrays of the equations of motion on the free
degrees of freedom (springs, inertia, loads, drag), the
:class:`~funicular.structure.Structure` of the model's topology and the spring
:class:`~funicular.assembly.Incidence` every force goes through. Integrators share one
system, so a switch of scheme keeps the structure; value edits go through
:meth:`MotionSystem.update` and keep it too.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ... import kernels
from ..._validate import MAX_DT, check_count, check_drag, check_dt  # noqa: F401
from ...analysis import load_scale
from ...assembly import (
    Incidence,
    SpringsAt,
    particles_moving_spring_forces,
    springs_axial_forces,
    springs_vectors,
)
from ...elements import axial_part, element_sets, general_sets, refuse_constraints
from ...errors import ModelError
from ...model import Model
from ...structure import Structure, build_structure, element_tuples
from ..static import unsupported_particles

__all__ = [
    "MotionSystem",
    "StepInfo",
    "NonFinite",
    "dynamic_masses",
    "check_drag",
    "check_dt",
    "check_count",
    "check_threads",
]

_TINY = 1e-300
_MASS_FLOOR = 1e-3


class StepInfo(NamedTuple):
    """What one step reports (all measured at the new state)."""

    max_speed: float
    max_displacement: float
    relative_residual: float
    kinetic_energy: float
    substeps: int


class NonFinite(Exception):
    """A step produced a NaN or an infinity on ``particles``; the step is rejected."""

    def __init__(self, particles: list[int]) -> None:
        super().__init__(particles)
        self.particles = particles


def dynamic_masses(masses: np.ndarray) -> np.ndarray:
    """Inertia of each particle for dynamics: ``max(m_i, 1e-3 × mean positive mass)``.

    A massless free particle would accelerate without bound; gravity still acts on the
    true mass, so the equilibrium the motion settles to is unchanged.

    >>> dynamic_masses(np.array([0.0, 2.0, 4.0])).tolist()
    [0.003, 2.0, 4.0]
    """
    masses = np.asarray(masses, float)
    positive = masses[masses > 0]
    if positive.size:
        peak = float(positive.max())  # the mean of scaled masses cannot overflow
        floor = _MASS_FLOOR * float(np.mean(positive / peak)) * peak
    else:
        floor = _MASS_FLOOR
    return np.maximum(masses, floor)


def check_threads(value: int | None, name: str) -> int | None:
    """A thread count: an integer >= 1, or None (leave the pools as they are)."""
    if value is None:
        return None
    if (
        isinstance(value, (bool, np.bool_))
        or not isinstance(value, (int, np.integer))
        or int(value) < 1
    ):
        raise ModelError(f"{name} must be an integer >= 1 or None, got {value!r}")
    return int(value)


class MotionSystem:
    """The equations of motion of one model on its free degrees of freedom.

    ``M a = f_springs(x) + f_damping(x, v) − c_drag v + m g + P``, with the inertia of
    :func:`dynamic_masses`. Built once per model; :meth:`update` takes new values and
    rebuilds the structure only when the topology or the supports changed
    (``structure_builds`` counts the builds).

    Parameters
    ----------
    model : Model
    drag : float
        Viscous drag on every free particle (force per unit speed).
    """

    def __init__(self, model: Model, *, drag: float = 0.0) -> None:
        self.drag = check_drag(drag)
        self.structure: Structure | None = None
        self.structure_builds = 0
        self.update(model)

    # ---------------------------------------------------------------- set-up
    def update(self, model: Model, *, topology: bool | None = None) -> None:
        """Take the values of ``model``; rebuild the structure only if topology/supports changed.

        ``topology=None`` checks; ``False`` promises they did not change.
        """
        self.model = model
        sets = element_sets(model)
        self.springs = axial_part(sets, model.n_springs)
        #: the element sets beyond the spring table, evaluated through their protocol
        self.others = general_sets(sets)
        refuse_constraints(self.others, "the time integrators")
        tuples = element_tuples(model)
        self.masses = dynamic_masses(model.masses)
        self.free = ~model.fixed
        with np.errstate(over="ignore", invalid="ignore"):
            self.external = model.external_forces
        bad = ~np.isfinite(self.external).all(axis=1)
        if bad.any():
            raise ModelError(
                f"particle {int(np.argmax(bad))}: its load (mass × gravity plus point load) "
                "overflows to infinity; choose smaller units"
            )
        with np.errstate(over="ignore", invalid="ignore"):
            self.scale = load_scale(model)
        if not math.isfinite(self.scale):
            raise ModelError(
                "the total applied load overflows to infinity (masses × gravity plus point "
                "loads); choose smaller units"
            )
        rebuild = (
            self.structure is None
            or topology is True
            or (
                topology is None
                and not self.structure.matches(model.springs_ends, model.fixed, tuples)
            )
        )
        if rebuild:
            self.structure = build_structure(model.springs_ends, model.fixed, tuples)
            self.structure_builds += 1
            self.incidence = Incidence(
                model.springs_ends, self.structure.n_particles, self.structure.free_dofs
            )
        structure = self.structure
        assert structure is not None
        free_dofs = self.free_dofs = structure.free_dofs
        self.fixed_dofs = np.flatnonzero(model.fixed.ravel())
        self.mass_free = np.repeat(self.masses, 3)[free_dofs]
        self.external_free = self.external.ravel()[free_dofs]
        self.movable = np.flatnonzero(self.free.any(axis=1))
        self._movable_masses = self.masses[self.movable]
        # per particle: Σ c_s over its springs (for the stable-step bound)
        self._damping_sum = np.bincount(
            model.springs_ends.ravel(),
            weights=np.repeat(self.springs.damping, 2),
            minlength=model.n_particles,
        )
        self.last: SpringsAt | None = None  # the last evaluation, valid for this model
        self.last_static: np.ndarray | None = None  # its out-of-balance force (nf,)
        self._falling: list[int] | None = None

    def set_drag(self, drag: float) -> None:
        """Change the particle drag coefficient."""
        self.drag = check_drag(drag)

    @property
    def free_falling(self) -> list[int]:
        """Particles that no support holds against a net load (computed once per model)."""
        if self._falling is None:
            with np.errstate(over="ignore"):
                self._falling = unsupported_particles(self.model)[0]
        return self._falling

    # ---------------------------------------------------------------- forces
    def springs_at(self, positions: np.ndarray) -> SpringsAt:
        """The springs at ``positions``: the last step's evaluation when it was made there."""
        last = self.last
        if last is not None and (
            (last.positions is positions and not positions.flags.writeable)
            or np.array_equal(last.positions, positions)
        ):
            return last
        return self.evaluate(positions)

    def evaluate(self, positions: np.ndarray) -> SpringsAt:
        """Every element set at ``positions``: the spring table by the spring kernels, its
        ``energy`` and ``forces`` joined by those of the other sets (their protocol)."""
        at = SpringsAt.of(self.incidence, self.springs, positions)
        if not self.others:
            return at
        forces, energy = at.forces, at.energy
        for s in self.others:
            forces = forces + s.forces(positions)
            energy += float(s.energy(positions))
        return at._replace(forces=forces, energy=energy)

    def others_blocks(self, positions: np.ndarray, treatment: str) -> list[np.ndarray]:
        """The Hessian blocks (m_t, 3a, 3a) of each set beyond the spring table."""
        return [np.asarray(s.hessian_blocks(positions, treatment), float) for s in self.others]

    def remember(self, at: SpringsAt, static: np.ndarray) -> None:
        """Keep the evaluation a step ended on (and its out-of-balance force) for the next."""
        self.last = at
        self.last_static = static

    def static_net(self, x: np.ndarray) -> np.ndarray:
        """Spring forces plus loads on the free unknowns (nf,): the out-of-balance force at rest."""
        return self.springs_at(x).forces.reshape(-1)[self.free_dofs] + self.external_free

    def axial_forces(self, positions: np.ndarray) -> np.ndarray:
        """(m,) axial spring forces at ``positions`` (+ tension)."""
        return self.springs_at(positions).axial.copy()

    def accelerations(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(n, 3) accelerations of the free unknowns (zero on supported axes) at (x, v)."""
        total = particles_moving_spring_forces(self.incidence, self.springs, x, v) + self.external
        for s in self.others:
            total = total + s.forces(x)
        if self.drag:
            total = total - self.drag * v
        a = total / self.masses[:, None]
        return np.where(self.free, a, 0.0)

    def rate_bound(self, x: np.ndarray) -> float:
        """ρ: an upper bound on |λ| of the linearised first-order system at ``x``.

        Block Gershgorin on M⁻¹K and M⁻¹C: ``ω² = max_i (2 / M_i) Σ_{s∋i} (k_s + |N_s| /
        l_s)``, ``γ = max_i (2 Σ_{s∋i} c_s + c_drag) / M_i`` and ``ρ = (γ + √(γ² + 4ω²)) /
        2`` (for a chain of equal masses ω is exact: 2√(k/m)). A set beyond the spring
        table adds, on each of its particles, the Frobenius norms of its exact Hessian
        blocks in that particle's rows (a bound on their spectral norms).
        """
        springs = self.springs
        n = self.model.n_particles
        movable = self.movable
        fast = kernels.compiled(len(springs.k))
        if len(springs.k) == 0:
            omega2 = 0.0
        elif fast is not None:
            per_particle = np.empty(n)
            fast.stiffness_sums(
                np.ascontiguousarray(x, float),
                springs.ends,
                springs.k,
                springs.rest_lengths,
                springs.behavior,
                per_particle,
            )
            omega2 = float(np.max(2 * per_particle[movable] / self.masses[movable], initial=0.0))
        else:
            _, lengths = springs_vectors(x, springs.ends)
            axial, active = springs_axial_forces(lengths, springs)
            geometric = np.abs(axial) / np.maximum(lengths, _TINY)
            per_spring = np.where(active, springs.k, 0.0) + geometric
            per_particle = np.bincount(
                springs.ends.ravel(), weights=np.repeat(per_spring, 2), minlength=n
            )
            omega2 = float(np.max(2 * per_particle[movable] / self.masses[movable], initial=0.0))
        if self.others:
            rows = self._others_row_norms(x)
            per = (2 * per_particle if len(springs.k) else 0.0) + rows
            omega2 = float(np.max(per[movable] / self.masses[movable], initial=0.0))
        gamma = float(
            np.max((2 * self._damping_sum[movable] + self.drag) / self.masses[movable], initial=0.0)
        )
        return 0.5 * (gamma + math.sqrt(gamma * gamma + 4 * omega2))

    def _others_row_norms(self, x: np.ndarray) -> np.ndarray:
        """(n,) per particle: Σ ‖H_ab‖_F over the 3×3 blocks of its rows, every other set."""
        out = np.zeros(self.model.n_particles)
        for s, blocks in zip(self.others, self.others_blocks(x, "exact"), strict=True):
            a = s.arity
            p = np.asarray(s.particles, np.int64).reshape(len(s), a)
            b = blocks.reshape(len(s), a, 3, a, 3)
            norms = np.sqrt(np.einsum("mixjy,mixjy->mij", b, b))
            out += np.bincount(p.ravel(), weights=norms.sum(axis=2).ravel(), minlength=len(out))
        return out

    # --------------------------------------------------------------- measure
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
        movable = self.movable  # per-particle values are taken from these (not rows of (n, 3))
        if static is None:
            static = self.static_net(x)
        fast = kernels.compiled(len(self.springs.k))
        if fast is not None:
            speed2, moved2, energy, residual = fast.measure(
                np.ascontiguousarray(x, float),
                np.ascontiguousarray(v, float),
                x if x_before is None else np.ascontiguousarray(x_before, float),
                x_before is not None,
                movable,
                self._movable_masses,
                static,
            )
            return StepInfo(math.sqrt(speed2), math.sqrt(moved2), residual / self.scale, energy, 1)
        squares = np.einsum("ij,ij->i", v, v)[movable]
        max_speed = math.sqrt(float(squares.max(initial=0.0)))
        if x_before is None:
            max_disp = 0.0
        else:
            dx = x - x_before
            max_disp = math.sqrt(float(np.einsum("ij,ij->i", dx, dx)[movable].max(initial=0.0)))
        residual = float(np.abs(static).max(initial=0.0))
        energy = 0.5 * float(self._movable_masses @ squares)
        return StepInfo(max_speed, max_disp, residual / self.scale, energy, 1)

    def damping_sources(self) -> tuple[bool, bool]:
        """(drag, spring dampers): which physical damping this system has."""
        return self.drag > 0, bool(self.springs.damping.any())
