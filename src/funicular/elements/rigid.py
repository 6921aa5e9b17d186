"""Rigid links: members whose length is held exactly, as constraints with multipliers.

A link from particle a to b of length L adds no energy: it adds the constraint

    c(x) = |x_b − x_a| − L = 0,

and the static solver (:mod:`funicular.solvers.constrained`) finds the stationary point
of the Lagrangian Π(x) + Σ N c(x): its multiplier N is the link's axial force, + tension,
so that the link pulls b with −N u (u the unit vector from a to b) and a with +N u, as a
spring of that force would. The length is held to round-off, not approximately as a
stiff spring would hold it, and the force is the multiplier, not a stiffness times a
stretch. Because the force is not a function of the positions alone, it is found from the
balance of the particles (:func:`link_forces`): at an equilibrium the unique forces that
balance them (for links that are not redundant).

As an :class:`~funicular.elements.ElementSet` the links have no energy, force nor
Hessian of their own (all zero); they are there for the structure's sparsity (the
constrained solver scatters each link's curvature N (I − u uᵀ) / l into their slots), for
connectivity and for the files. A solver that does not hold constraints must refuse a
model that has them (:func:`constraint_sets`).

>>> links = RigidLinks([[0, 1]], [2.0])
>>> float(links.violations(np.array([[0, 0, 0], [2, 0, 0.0]]))[0])
0.0
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from ..errors import ModelError

__all__ = ["PenaltyLinks", "RigidLinks", "constraint_sets", "link_forces", "net_links", "penalised"]


class RigidLinks:
    """Links of fixed length between pairs of particles (constraints, not energy).

    Parameters
    ----------
    particles : (m, 2) int
        Each link's ends (a, b).
    lengths : (m,) float
        Each link's length L, > 0.
    """

    kind: ClassVar[str] = "rigid_link"
    file_block: ClassVar[str] = "rigid_links"
    arity: ClassVar[int] = 2
    convex: ClassVar[bool] = True  # no energy: a zero Hessian
    constraint: ClassVar[bool] = True
    index = None

    def __init__(
        self, particles: np.ndarray | Sequence[Sequence[int]], lengths: np.ndarray | Sequence[float]
    ) -> None:
        p = np.asarray(particles, np.int64).reshape(-1, 2)
        length = np.broadcast_to(np.asarray(lengths, float), (len(p),)).copy()
        for j in range(len(p)):
            if p[j, 0] == p[j, 1]:
                raise ModelError(f"rigid link {j}: its ends must differ, got {p[j].tolist()}")
            if not (np.isfinite(length[j]) and length[j] > 0):
                raise ModelError(
                    f"rigid link {j}: length must be a number > 0, got {float(length[j])!r}"
                )
        self.particles = p
        self.lengths = length

    def __len__(self) -> int:
        return len(self.particles)

    def __repr__(self) -> str:
        return f"<RigidLinks: {len(self)} links>"

    def vectors(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(m, 3) vectors from a to b and their lengths (m,)."""
        d = np.asarray(x, float)[self.particles[:, 1]] - np.asarray(x, float)[self.particles[:, 0]]
        return d, np.linalg.norm(d, axis=1)

    def violations(self, x: np.ndarray) -> np.ndarray:
        """(m,) c = l − L of each link at ``x``."""
        return self.vectors(x)[1] - self.lengths

    def energy(self, x: np.ndarray) -> float:
        """Zero: a link holds a length, it stores no energy."""
        return 0.0

    def forces(self, x: np.ndarray) -> np.ndarray:
        """Zero (n, 3): a link's force is a multiplier (:func:`link_forces`)."""
        return np.zeros((len(x), 3))

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        """Zero blocks (m, 6, 6): the constrained solver adds N ∇²c itself."""
        return np.zeros((len(self), 6, 6))

    def curvature_blocks(self, x: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """(m, 6, 6) blocks of Σ N ∇²c: [[G, −G], [−G, G]] with G = N (I − u uᵀ) / l."""
        d, length = self.vectors(x)
        u = d / length[:, None]
        g = (forces / length)[:, None, None] * (np.eye(3)[None] - np.einsum("mi,mj->mij", u, u))
        return np.block([[g, -g], [-g, g]])

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        """(m,) NaN: a link's force is not a function of the positions alone; the balance
        of the whole model gives it (:func:`link_forces`)."""
        return np.full(len(self), np.nan)

    def scaled(self, factor: float) -> RigidLinks:
        """The same links: they have no stiffness to scale."""
        return self

    def attributes(self, j: int) -> list[tuple[str, float]]:
        """Link ``j``'s length."""
        return [("length", float(self.lengths[j]))]


class PenaltyLinks:
    """Stiff springs standing in for rigid links: energy ½ k (l − L)² (the constrained
    solver's start, never its answer)."""

    kind: ClassVar[str] = "penalty_link"
    file_block: ClassVar[str] = "rigid_links"
    arity: ClassVar[int] = 2
    convex: ClassVar[bool] = False
    index = None

    def __init__(self, links: RigidLinks, stiffness: float) -> None:
        self.links = links
        self.particles = links.particles
        self.stiffness = float(stiffness)

    def __len__(self) -> int:
        return len(self.links)

    def energy(self, x: np.ndarray) -> float:
        c = self.links.violations(x)
        return 0.5 * self.stiffness * float(c @ c)

    def forces(self, x: np.ndarray) -> np.ndarray:
        d, length = self.links.vectors(x)
        pull = (self.stiffness * (length - self.links.lengths) / length)[:, None] * d
        out = np.zeros((len(x), 3))
        np.add.at(out, self.particles[:, 0], pull)
        np.add.at(out, self.particles[:, 1], -pull)
        return out

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        d, length = self.links.vectors(x)
        u = d / length[:, None]
        uu = np.einsum("mi,mj->mij", u, u)
        tension = self.stiffness * (length - self.links.lengths)
        if treatment != "exact":
            tension = np.maximum(tension, 0.0)
        k = self.stiffness * uu + (tension / length)[:, None, None] * (np.eye(3)[None] - uu)
        return np.block([[k, -k], [-k, k]])

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        return self.stiffness * self.links.violations(x)

    def scaled(self, factor: float) -> PenaltyLinks:
        return PenaltyLinks(self.links, self.stiffness * factor)

    def attributes(self, j: int) -> list[tuple[str, float]]:
        return self.links.attributes(j)


def penalised(model, stiffness: float):
    """A copy of ``model`` with each rigid link set replaced by :class:`PenaltyLinks` of
    ``stiffness`` (the same particle tuples: the same stiffness structure)."""
    from . import _EXTRA

    out = model.copy()
    out.__dict__[_EXTRA] = tuple(
        PenaltyLinks(s, stiffness) if getattr(s, "constraint", False) else s
        for s in model.__dict__.get(_EXTRA, ())
    )
    return out


def constraint_sets(sets: Sequence) -> tuple[RigidLinks, ...]:
    """The sets among ``sets`` that are constraints (rigid links), not energy."""
    return tuple(s for s in sets if getattr(s, "constraint", False))


def net_links(ends: np.ndarray | Sequence[Sequence[int]], positions: np.ndarray) -> RigidLinks:
    """Rigid links on ``ends`` (m, 2) with the lengths as drawn at ``positions``."""
    p = np.asarray(ends, np.int64).reshape(-1, 2)
    x = np.asarray(positions, float)
    return RigidLinks(p, np.linalg.norm(x[p[:, 1]] - x[p[:, 0]], axis=1))


def link_jacobian(links: RigidLinks, x: np.ndarray, n: int):
    """The constraints' Jacobian (m, 3n) as a sparse matrix: ∂c/∂x_b = u, ∂c/∂x_a = −u."""
    import scipy.sparse as sp

    d, length = links.vectors(x)
    u = d / length[:, None]
    m = len(links)
    rows = np.repeat(np.arange(m), 6)
    cols = (3 * links.particles[:, [0, 0, 0, 1, 1, 1]] + np.tile([0, 1, 2], 2)).ravel()
    values = np.concatenate([-u, u], axis=1).ravel()
    return sp.csr_matrix((values, (rows, cols)), shape=(m, 3 * n))


def link_forces(model, x: np.ndarray, net: np.ndarray | None = None) -> np.ndarray:
    """(k,) the forces of ``model``'s rigid links at ``x`` (all its link sets, in order).

    The forces N that balance the free particles: least squares of Jᵀ N = f on the free
    degrees of freedom, f the net force (n, 3) of the loads and every other element
    (``net``; default: the model's at ``x``). At an equilibrium they balance it exactly;
    where links are redundant (more than the form needs), the least of the balancing
    force sets.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from ..linalg import pivoting_lu
    from . import element_sets, internal_forces

    links = constraint_sets(element_sets(model))
    if not links:
        return np.zeros(0)
    x = np.asarray(x, float)
    n = model.n_particles
    free = np.flatnonzero(~model.fixed.ravel())
    if net is None:
        net = internal_forces(model, x) + model.external_forces
    net = np.asarray(net, float).ravel()[free]

    jac = sp.vstack([link_jacobian(s, x, n) for s in links]).tocsc()[:, free]
    if jac.shape[0] == 0 or len(free) == 0:
        return np.zeros(jac.shape[0])
    normal = (jac @ jac.T).tocsc()
    with np.errstate(all="ignore"):
        solve = pivoting_lu(normal, 0.0)
        # singular: redundant links (the least-squares forces below)
        forces = solve(jac @ net) if solve is not None else np.full(jac.shape[0], np.nan)
    if np.all(np.isfinite(forces)) and np.allclose(normal @ forces, jac @ net, rtol=1e-8):
        return np.atleast_1d(forces)
    limit = 20 * jac.shape[0] + 100
    return spla.lsqr(jac.T, net, atol=1e-15, btol=1e-15, iter_lim=limit)[0]


def links_from_block(entries: list, positions: np.ndarray) -> RigidLinks:
    """The model file's ``rigid_links`` block as a set: each entry
    ``{"ends": [a, b], "length": L}`` (L optional: the length as drawn).

    Raises
    ------
    ModelError
        An entry that is not an object, an end out of range, a length that is not a
        number > 0; the message names the link.
    """
    from .._validate import index, number
    from ..errors import quote

    n = len(positions)
    ends, lengths = [], []
    for j, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ModelError(f"rigid link {j}: must be an object, got {quote(entry)}")
        e = entry.get("ends")
        if not isinstance(e, list) or len(e) != 2:
            raise ModelError(f"rigid link {j}: 'ends' must be two particle indices, got {quote(e)}")
        ids = [index(v, f"rigid link {j}: end") for v in e]
        for i in ids:
            if not 0 <= i < n:
                raise ModelError(
                    f"rigid link {j}: end {i} is out of range (the model has {n} particles)"
                )
        ends.append(ids)
        if "length" in entry:
            lengths.append(number(entry["length"], f"rigid link {j}: length"))
        else:
            lengths.append(float(np.linalg.norm(positions[ids[1]] - positions[ids[0]])))
    return RigidLinks(np.asarray(ends, np.int64).reshape(-1, 2), lengths)


def links_block(links: RigidLinks) -> list[dict]:
    """The set as the model file's ``rigid_links`` entries."""
    return [
        {"ends": e, "length": length}
        for e, length in zip(links.particles.tolist(), links.lengths.tolist(), strict=True)
    ]
