"""Joints where two rods cross: rigid, scissor (turning about the joint's normal), or a
rotational spring between them.

A joint couples an edge of rod A (a0 → a1, frame particle g_a) and an edge of rod B
(b0 → b1, frame particle g_b) that meet at a particle the rods share. With t_a, t_b the
edges' tangents and n_a, n_b their frames' m1 (the laths' normals, the bolt's axis), the
relative orientation of the two edges has three angles. Two tilt the rods against each
other out of the joint's plane, n_a · t_b and n_b · t_a; every joint holds them at their
rest values. The third is the turn about the normal, ψ = atan2((t_a × t_b) · n_a,
t_a · t_b): a *scissor* joint leaves it free (the flat lattice shears into a shell), a
*spring* resists it with a stiffness k_ψ, a *rigid* joint holds it with the joint's own
stiffness. The energy is

    ½ k [(n_a · t_b − c̄₁)² + (n_b · t_a − c̄₂)²] + ½ k_ψ (ψ − ψ̄)²,

k a moment per radian (large against the rods' EI / ℓ: a joint stiffer than the laths),
the rest values from the drawn shape. Its forces and blocks are exact derivatives
(:mod:`funicular.elements._jet`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ModelError
from ._jet import atan2, cross, dot, sqrt, variables
from .base import psd_part
from .rods import Rods, _frame, _scale, _sub

__all__ = ["JOINT_KINDS", "Joints", "joint", "joint_measures"]

JOINT_KINDS = ("rigid", "scissor", "spring")


def joint_measures(points: list) -> tuple:
    """(n_a · t_b, n_b · t_a, ψ) of joints (a0, a1, g_a, b0, b1, g_b) given as six
    3-vectors of components (arrays or jets)."""
    a0, a1, ga, b0, b1, gb = points
    ea, eb = _sub(a1, a0), _sub(b1, b0)
    ta = _scale(ea, 1.0 / sqrt(dot(ea, ea)))
    tb = _scale(eb, 1.0 / sqrt(dot(eb, eb)))
    na = _frame(ga, a0, a1, ta)[0]
    nb = _frame(gb, b0, b1, tb)[0]
    psi = atan2(dot(cross(ta, tb), na), dot(ta, tb))
    return dot(na, tb), dot(nb, ta), psi


class Joints:
    """Joints between crossing rods (an :class:`ElementSet` of arity 6).

    Parameters
    ----------
    particles : (m, 6) int
        Each joint's (a0, a1, g_a, b0, b1, g_b).
    stiffness : (m,) float
        k, holding the tilts (> 0).
    turn : (m,) float
        k_ψ, resisting the turn about the normal (0: a scissor).
    rest : (m, 3) float
        Rest values (c̄₁, c̄₂, ψ̄).
    kinds : sequence of str, optional
        Each joint's kind (what a file and a report call it).
    """

    kind = "joint"
    reports = "moment"  # what member_forces gives (the command line's summary)
    file_block = "joints"
    arity = 6
    convex = False
    index = None

    def __init__(
        self, particles: Any, stiffness: Any, turn: Any, rest: Any, kinds: Any = None
    ) -> None:
        self.particles = np.asarray(particles, np.int64).reshape(-1, 6)
        m = len(self.particles)
        self.stiffness = np.broadcast_to(np.asarray(stiffness, float), (m,)).copy()
        self.turn = np.broadcast_to(np.asarray(turn, float), (m,)).copy()
        self.rest = np.broadcast_to(np.asarray(rest, float), (m, 3)).copy()
        self.kinds = tuple(kinds) if kinds is not None else ("spring",) * m
        for j in range(m):
            if not self.stiffness[j] > 0 or not np.isfinite(self.stiffness[j]):
                raise ModelError(
                    f"joint {j}: stiffness must be > 0, got {float(self.stiffness[j])!r}"
                )
            if not self.turn[j] >= 0 or not np.isfinite(self.turn[j]):
                raise ModelError(
                    f"joint {j}: turn stiffness must be >= 0, got {float(self.turn[j])!r}"
                )
            if self.kinds[j] not in JOINT_KINDS:
                raise ModelError(
                    f"joint {j}: kind must be one of {', '.join(JOINT_KINDS)}, "
                    f"got {self.kinds[j]!r}"
                )

    def __len__(self) -> int:
        return len(self.particles)

    def __repr__(self) -> str:
        return f"<Joints: {len(self)} joints>"

    def _energies(self, x: np.ndarray, order: int):
        c1, c2, psi = joint_measures(variables(np.asarray(x, float)[self.particles], order))
        d1, d2, dpsi = c1 - self.rest[:, 0], c2 - self.rest[:, 1], psi - self.rest[:, 2]
        return (d1 * d1 + d2 * d2) * (0.5 * self.stiffness) + dpsi * dpsi * (0.5 * self.turn)

    def energy(self, x: np.ndarray) -> float:
        """The joints' energy at ``x``."""
        return float(np.sum(self._energies(x, 0))) if len(self) else 0.0

    def forces(self, x: np.ndarray) -> np.ndarray:
        """Minus the energy gradient (n, 3)."""
        out = np.zeros((len(x), 3))
        if len(self):
            np.add.at(out, self.particles, -self._energies(x, 1).g.reshape(len(self), 6, 3))
        return out

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        """(m, 18, 18) exact Hessian blocks (``"pd"``: their positive semi-definite part)."""
        if not len(self):
            return np.zeros((0, 18, 18))
        h = self._energies(x, 2).h
        h = 0.5 * (h + h.transpose(0, 2, 1))
        return h if treatment == "exact" else psd_part(h)

    def moments(self, x: np.ndarray) -> np.ndarray:
        """(m,) the moment each joint carries about its normal, k_ψ (ψ − ψ̄)."""
        psi = joint_measures(variables(np.asarray(x, float)[self.particles], 0))[2]
        return self.turn * (psi - self.rest[:, 2])

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        """(m,) what a joint reports as its force: its moment about the normal."""
        return self.moments(x)

    def scaled(self, factor: float) -> Joints:
        """The joints with both stiffnesses times ``factor``."""
        return Joints(
            self.particles, self.stiffness * factor, self.turn * factor, self.rest, self.kinds
        )

    def attributes(self, j: int) -> list[tuple[str, float]]:
        """What defines joint ``j`` in a file."""
        names = ("stiffness", "turn", "tilt_a", "tilt_b", "angle")
        values = (self.stiffness[j], self.turn[j], *self.rest[j])
        return [(n, float(v)) for n, v in zip(names, values, strict=True)]

    @classmethod
    def concatenate(cls, *sets: Joints) -> Joints:
        """Several joint sets as one, in turn."""
        return cls(
            np.concatenate([s.particles for s in sets]),
            np.concatenate([s.stiffness for s in sets]),
            np.concatenate([s.turn for s in sets]),
            np.concatenate([s.rest for s in sets]),
            sum((s.kinds for s in sets), ()),
        )


def _edge_at(rod: Rods, i: int) -> tuple[int, int, int]:
    """The edge of ``rod`` leaving its point ``i`` (the one arriving, at its last point)
    and that edge's frame particle."""
    n = len(rod.nodes)
    if not 0 <= i < n:
        raise ModelError(f"a joint names point {i} of a rod of {n} points")
    e = i if i < n - 1 else i - 1
    return int(rod.nodes[e]), int(rod.nodes[e + 1]), int(rod.ghosts[e])


def joint(
    rod_a: Rods,
    i: int,
    rod_b: Rods,
    j: int,
    kind: str = "scissor",
    *,
    stiffness: float | None = None,
    turn: float = 0.0,
) -> Joints:
    """A joint where point ``i`` of ``rod_a`` and point ``j`` of ``rod_b`` (rods made by
    :func:`~funicular.elements.rods.add_rod`, sharing that particle) cross.

    Parameters
    ----------
    kind : str
        ``"scissor"`` (turns freely about the normal), ``"spring"`` (resists the turn with
        ``turn``), ``"rigid"`` (holds it with ``stiffness``).
    stiffness : float, optional
        k holding the tilts (default 100 × the larger of the two rods' EI / ℓ there).
    turn : float
        k_ψ of a ``"spring"`` joint (> 0).

    Raises
    ------
    ModelError
        The two points are not one particle, an unknown kind, a bad stiffness.
    """
    if kind not in JOINT_KINDS:
        raise ModelError(f"joint kind must be one of {', '.join(JOINT_KINDS)}, got {kind!r}")
    edges = (*_edge_at(rod_a, i), *_edge_at(rod_b, j))
    if int(rod_a.nodes[i]) != int(rod_b.nodes[j]):
        raise ModelError(
            f"a joint joins rods at one particle: point {i} of the first rod is particle "
            f"{int(rod_a.nodes[i])}, point {j} of the second is {int(rod_b.nodes[j])}"
        )
    if kind == "spring" and not turn > 0:
        raise ModelError(f"a spring joint needs a turn stiffness > 0, got {turn!r}")
    particles = np.array(edges)
    if stiffness is None:
        stiffness = 100.0 * max(float(np.max(r.EI / r.length[:, None])) for r in (rod_a, rod_b))
    where = {**rod_a.rest, **rod_b.rest}
    rest = np.array([where[p] for p in particles])[None]
    measures = joint_measures(variables(rest, 0))
    turn_k = {"scissor": 0.0, "spring": turn, "rigid": stiffness}[kind]
    return Joints(
        particles[None], stiffness, turn_k, np.array([float(v[0]) for v in measures]), (kind,)
    )


def joints_from_entries(entries: Any) -> Joints:
    """The ``joints`` block of a model file: one object per joint with its ``particles``
    (6), ``kind``, ``stiffness``, ``turn`` and ``rest`` (3: the tilts and the angle).

    Raises
    ------
    ModelError
        Naming the entry: not an object, a missing or bad value.
    """
    from .rods import _numbers_of, _particles_of

    if not isinstance(entries, list):
        raise ModelError(f"'joints' must be a list, got {type(entries).__name__}")
    particles, kinds, stiffness, turn, rest = [], [], [], [], []
    for j, entry in enumerate(entries):
        what = f"joint {j}"
        if not isinstance(entry, dict):
            raise ModelError(f"{what}: must be an object, got {type(entry).__name__}")
        for key in ("kind", "stiffness", "turn", "rest"):
            if key not in entry:
                raise ModelError(f"{what}: {key!r} is missing")
        particles.append(_particles_of(entry, 6, what))
        kinds.append(entry["kind"] if isinstance(entry["kind"], str) else repr(entry["kind"]))
        stiffness.append(_numbers_of(entry, "stiffness", 1, what))
        turn.append(_numbers_of(entry, "turn", 1, what))
        rest.append(_numbers_of(entry, "rest", 3, what))
    m = len(entries)
    return Joints(
        np.array(particles, np.int64).reshape(m, 6),
        np.array(stiffness, float),
        np.array(turn, float),
        np.array(rest, float).reshape(m, 3),
        kinds,
    )


def joints_entries(joints: Joints) -> list[dict[str, Any]]:
    """``joints`` as the model file's ``joints`` block."""
    return [
        {
            "particles": joints.particles[j].tolist(),
            "kind": joints.kinds[j],
            "stiffness": float(joints.stiffness[j]),
            "turn": float(joints.turn[j]),
            "rest": joints.rest[j].tolist(),
        }
        for j in range(len(joints))
    ]
