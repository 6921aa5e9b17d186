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

from typing import NamedTuple

import numpy as np

from .model import COMPRESSION_ONLY, TENSION_ONLY, Model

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
    return Springs(
        ends=model.springs_ends,
        k=model.springs_k,
        rest_lengths=model.springs_rest_lengths,
        behavior=model.springs_behavior,
        damping=model.springs_damping,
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
