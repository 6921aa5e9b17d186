"""Vectorised kernels: spring forces, energy and element stiffness blocks.

One concern per function, all over flat arrays (no per-spring Python loops).
Sign convention: an axial force N is positive in tension. A spring from
particle i to j with unit vector u = (x_j - x_i) / l pulls i with +N u and
j with -N u.

The element tangent stiffness (the Hessian of the spring energy with respect
to the end positions) is

    K_e = [[ K, -K], [-K, K]],   K = k_active u uᵀ + (N / l) (I - u uᵀ)

The second term is the geometric stiffness. For a spring in compression
(N < 0) it is negative and the total Hessian may be indefinite; the ``"pd"``
treatment drops that negative geometric part (keeps max(N, 0) / l), which
makes every block positive semi-definite. The static solver uses the exact
form whenever the damped system is positive definite and the ``"pd"`` form
otherwise (see :mod:`funicular.solvers.static`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import scipy.sparse as sp

from . import kernels
from .operations import Behavior

if TYPE_CHECKING:
    from .model import Model

TENSION_ONLY, COMPRESSION_ONLY = Behavior.TENSION_ONLY, Behavior.COMPRESSION_ONLY

__all__ = [
    "Springs",
    "springs_of",
    "springs_vectors",
    "springs_axial_forces",
    "springs_energy",
    "particles_spring_forces",
    "springs_stiffness_blocks",
    "springs_tangent_blocks3",
    "springs_damping_blocks",
    "springs_damping_forces",
    "Incidence",
    "SpringsAt",
    "particles_moving_spring_forces",
]

_TINY = 1e-300


class Springs(NamedTuple):
    """The springs' values as flat arrays (m,) plus their ends (m, 2)."""

    ends: np.ndarray
    k: np.ndarray
    rest_lengths: np.ndarray
    behavior: np.ndarray
    damping: np.ndarray


def springs_of(model: Model) -> Springs:
    """Gather the spring arrays of ``model`` (effective stiffness k = EA / L0 where EA given)."""
    return Springs(  # contiguous: what the compiled kernels (funicular.kernels) take
        ends=np.ascontiguousarray(model.springs_ends),
        k=np.ascontiguousarray(model.springs_k),
        rest_lengths=np.ascontiguousarray(model.springs_rest_lengths),
        behavior=np.ascontiguousarray(model.springs_behavior),
        damping=np.ascontiguousarray(model.springs_damping),
    )


def springs_vectors(positions: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spring vectors x_j - x_i (m, 3) and lengths (m,)."""
    d = positions[ends[:, 1]] - positions[ends[:, 0]]
    return d, np.sqrt(np.einsum("ij,ij->i", d, d))


def springs_axial_forces(lengths: np.ndarray, springs: Springs) -> tuple[np.ndarray, np.ndarray]:
    """Axial forces N (m,), + tension, and the mask of springs that carry force.

    ``tension_only`` springs shorter than their rest length are slack (N = 0);
    ``compression_only`` springs longer than their rest length likewise.
    """
    extension = lengths - springs.rest_lengths
    active = np.ones(len(lengths), bool)
    active &= ~((springs.behavior == TENSION_ONLY) & (extension < 0))
    active &= ~((springs.behavior == COMPRESSION_ONLY) & (extension > 0))
    return np.where(active, springs.k * extension, 0.0), active


def springs_energy(lengths: np.ndarray, springs: Springs) -> float:
    """Elastic energy Σ ½ k e² over the springs that carry force."""
    extension = lengths - springs.rest_lengths
    _, active = springs_axial_forces(lengths, springs)
    return float(0.5 * np.sum(np.where(active, springs.k * extension * extension, 0.0)))


def particles_spring_forces(
    n: int, ends: np.ndarray, vectors: np.ndarray, lengths: np.ndarray, forces: np.ndarray
) -> np.ndarray:
    """Sum of spring forces on each particle (n, 3); equals minus the energy gradient."""
    pull = (forces / np.maximum(lengths, _TINY))[:, None] * vectors  # N u
    out = np.zeros((n, 3))
    for axis in range(3):
        out[:, axis] = np.bincount(ends[:, 0], weights=pull[:, axis], minlength=n) - np.bincount(
            ends[:, 1], weights=pull[:, axis], minlength=n
        )
    return out


def _expand(block3: np.ndarray) -> np.ndarray:
    """(m, 3, 3) K -> (m, 6, 6) [[K, -K], [-K, K]]."""
    m = len(block3)
    out = np.empty((m, 6, 6))
    out[:, :3, :3] = block3
    out[:, 3:, 3:] = block3
    out[:, :3, 3:] = -block3
    out[:, 3:, :3] = -block3
    return out


def springs_tangent_blocks3(
    vectors: np.ndarray,
    lengths: np.ndarray,
    forces: np.ndarray,
    active: np.ndarray,
    springs: Springs,
    *,
    treatment: str = "exact",
) -> np.ndarray:
    """The 3×3 parts K (m, 3, 3) of the element tangent stiffness [[K, −K], [−K, K]].

    ``treatment="exact"`` is the true Hessian; ``"pd"`` keeps only the
    non-negative part of the geometric stiffness (positive semi-definite).
    """
    safe = np.maximum(lengths, _TINY)
    u = vectors / safe[:, None]
    geometric = forces / safe
    if treatment == "pd":
        geometric = np.maximum(geometric, 0.0)
    elif treatment != "exact":
        raise ValueError(f"unknown stiffness treatment {treatment!r}")
    axial = np.where(active, springs.k, 0.0)
    scaled = (axial - geometric)[:, None] * u
    block = scaled[:, :, None] * u[:, None, :]
    block.reshape(-1, 9)[:, ::4] += geometric[:, None]  # the diagonal entries 0, 4, 8
    return block


def springs_stiffness_blocks(vectors, lengths, forces, active, springs, **options) -> np.ndarray:
    """Element tangent stiffness blocks (m, 6, 6): :func:`springs_tangent_blocks3` expanded.

    Takes the same arguments (``treatment`` included) and returns [[K, −K], [−K, K]].
    """
    return _expand(springs_tangent_blocks3(vectors, lengths, forces, active, springs, **options))


def springs_damping_forces(
    vectors: np.ndarray, lengths: np.ndarray, velocities: np.ndarray, springs: Springs
) -> np.ndarray:
    """Damping force along each spring on the relative velocity (m,), + pulls the ends together.

    The force is c (u · (v_j - v_i)): positive while the spring lengthens, so it acts like
    extra tension and resists the motion.
    """
    safe = np.maximum(lengths, _TINY)
    u = vectors / safe[:, None]
    dv = velocities[springs.ends[:, 1]] - velocities[springs.ends[:, 0]]
    return springs.damping * np.einsum("ij,ij->i", u, dv)


def springs_damping_blocks(
    vectors: np.ndarray, lengths: np.ndarray, springs: Springs
) -> np.ndarray:
    """Blocks (m, 6, 6) of the damping matrix C (derivative of damping forces by velocity)."""
    safe = np.maximum(lengths, _TINY)
    u = vectors / safe[:, None]
    return _expand(springs.damping[:, None, None] * (u[:, :, None] * u[:, None, :]))


class Incidence:
    """Which particles each spring joins, as sparse ±1 matrices: gathers and scatters.

    ``G`` maps the flat positions (3n,) to the spring vectors x_j − x_i, one row per
    axis (3, m), so that per-spring arithmetic runs over contiguous rows; ``G_free`` is
    its restriction to the free unknowns ``free_dofs`` (nf,). Their transposes sum
    per-spring vectors onto the particles: one sparse product in place of six
    ``bincount`` calls, and the one gather every integrator's forces go through.

    Parameters
    ----------
    ends : (m, 2) int
        The springs' end particles.
    n_particles : int
    free_dofs : (nf,) int
        The flat indices 3 i + axis of the free unknowns.
    """

    def __init__(self, ends: np.ndarray, n_particles: int, free_dofs: np.ndarray) -> None:
        m = len(ends)
        self.m = m
        ends = np.ascontiguousarray(ends, np.int64).reshape(m, 2)
        self.ends = ends
        self.n_free = len(free_dofs)
        index = np.full(3 * n_particles, -1, np.int64)  # the free unknown of each coordinate
        index[free_dofs] = np.arange(len(free_dofs))
        self.free_index = index
        self.free_dofs = np.asarray(free_dofs, np.int64)
        axis = np.arange(3)[:, None, None]
        rows = np.broadcast_to(axis * m + np.arange(m)[None, :, None], (3, m, 2))
        columns = 3 * ends[None, :, :] + axis
        signs = np.broadcast_to(np.array([-1.0, 1.0]), (3, m, 2))
        shape = (3 * m, 3 * n_particles)
        gather = sp.csr_matrix((signs.ravel(), (rows.ravel(), columns.ravel())), shape=shape)
        self._gather = gather
        self._pulls = (-gather).T.tocsr()  # −Gᵀ: a spring pulls its first end along +pull
        self._gather_free = gather[:, free_dofs].tocsr()
        self._scatter_free = self._gather_free.T.tocsr()

    def vectors(self, x: np.ndarray) -> np.ndarray:
        """Spring vectors (3, m) of particle positions (or velocities) ``x`` (n, 3)."""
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


class SpringsAt(NamedTuple):
    """The springs at one set of positions: what a step, its tangent and the residual need."""

    positions: np.ndarray  # (n, 3)
    vectors: np.ndarray  # (3, m) x_j − x_i
    lengths: np.ndarray  # (m,)
    axial: np.ndarray  # (m,) + tension
    active: np.ndarray  # (m,) the springs that carry force
    energy: float  # Σ ½ k e² over them
    forces: np.ndarray  # (n, 3) spring forces on the particles

    @classmethod
    def of(cls, incidence: Incidence, springs: Springs, positions: np.ndarray) -> SpringsAt:
        """Evaluate the springs at ``positions`` (n, 3) (compiled when :mod:`.kernels` say so)."""
        fast = kernels.compiled(incidence.m)
        if fast is not None:
            m = incidence.m
            d = np.empty((3, m))
            lengths, axial = np.empty(m), np.empty(m)
            active = np.empty(m, bool)
            forces = np.empty((len(positions), 3))
            energy = fast.springs_at(
                np.ascontiguousarray(positions, float),
                incidence.ends,
                springs.k,
                springs.rest_lengths,
                springs.behavior,
                d,
                lengths,
                axial,
                active,
                forces,
            )
            return cls(positions, d, lengths, axial, active, float(energy), forces)
        d = incidence.vectors(positions)
        lengths = np.sqrt(np.einsum("ij,ij->j", d, d))
        axial, active = springs_axial_forces(lengths, springs)
        energy = 0.5 * float(axial @ (lengths - springs.rest_lengths))
        forces = incidence.forces(axial / np.maximum(lengths, _TINY) * d)
        return cls(positions, d, lengths, axial, active, energy, forces)


def particles_moving_spring_forces(
    incidence: Incidence, springs: Springs, positions: np.ndarray, velocities: np.ndarray
) -> np.ndarray:
    """Spring forces with their axial damping on each particle (n, 3), at ``positions``.

    The damping force c (u · (v_j − v_i)) acts along the spring like extra tension, so
    springs and dampers share one scatter (:meth:`Incidence.forces`).
    """
    fast = kernels.compiled(incidence.m)
    if fast is not None:
        forces = np.empty((len(positions), 3))
        fast.moving_spring_forces(
            np.ascontiguousarray(positions, float),
            np.ascontiguousarray(velocities, float),
            incidence.ends,
            springs.k,
            springs.rest_lengths,
            springs.behavior,
            springs.damping,
            bool(springs.damping.any()),
            forces,
        )
        return forces
    d = incidence.vectors(positions)
    lengths = np.sqrt(np.einsum("ij,ij->j", d, d))
    axial, _ = springs_axial_forces(lengths, springs)
    safe = np.maximum(lengths, _TINY)
    if springs.damping.any():
        relative = np.einsum("ij,ij->j", d / safe, incidence.vectors(velocities))
        axial = axial + springs.damping * relative
    return incidence.forces(axial / safe * d)
