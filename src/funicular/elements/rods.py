"""Rods: beams along chains of particles that bend about two axes and twist.

A rod is a chain of centreline particles x_0 … x_N; its edges e_i = x_{i+1} − x_i carry
a *material frame* (t_i, m1_i, m2_i): t_i the edge's unit tangent, m1_i the unit
direction from the edge's midpoint to the edge's *frame particle* g_i (a massless
particle beside the edge, Umetani et al.'s ghost point), taken perpendicular to t_i,
and m2_i = t_i × m1_i. The rotation of g_i about its edge is the edge's twist angle, so
the degrees of freedom stay positions only (3 per particle) and every solver takes rods
as it takes springs. ``docs/elements.md`` gives the reasons for this choice.

One element per interior vertex i joins (x_{i-1}, x_i, x_{i+1}, g_{i-1}, g_i). With
the discrete curvature binormal κb = 2 t_{i-1} × t_i / (1 + t_{i-1} · t_i) (Bergou et al.
2008), its material curvatures in either edge's frame κ^j = (κb · m1_j, κb · m2_j) and
the twist τ, the angle from the parallel transport of m1_{i-1} onto edge i to m1_i,
its energy is (ℓ the vertex's rest Voronoi length)

    Σ_j [EI1 (κ1^j − κ̄1^j)² + EI2 (κ2^j − κ̄2^j)²] / (4ℓ) + GJ (τ − τ̄)² / (2ℓ)
    + ½ Σ_g k_g [((g − mid) · t)² + (|(g − mid)⊥| − a)²],

the last term holding each frame particle at its arm a from its edge's midpoint (it
pins the two directions of g that do not change the frame; at equilibrium it is zero).
EI1 resists bending about m1, EI2 about m2; κ̄, τ̄ are the rest curvature and twist.
The axial stiffness is the centreline's springs (EA / L), in the spring table. Forces
and Hessian blocks are exact derivatives of this energy (:mod:`funicular.elements._jet`).

>>> from funicular import ModelBuilder, solve
>>> from funicular.elements import with_elements
>>> b = ModelBuilder()
>>> rod = add_rod(b, [[0.1 * i, 0, 0] for i in range(11)], EI=1.0, GJ=1.0, EA=1e4,
...               start="clamped")
>>> b.add_load(rod.nodes[-1], [0, 0, -0.1])  # P L² / EI = 0.1
>>> r = solve(with_elements(b.build(), rod))
>>> r.converged, round(float(r.positions[rod.nodes[-1], 2]), 3)  # P L³ / 3 EI = 0.033
(True, -0.033)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ModelError
from ._jet import atan2, cross, dot, sqrt, variables
from .base import psd_part

__all__ = ["ENDS", "Rods", "add_rod", "buckling_mode", "place_rod", "rod_measures"]

ENDS = ("free", "pinned", "fork", "clamped")
"""How a rod's end is held: free; pinned (the end particle fixed, free to turn and to
twist); fork (pinned, its twist held); clamped (the end particle fixed, its tangent and
frame held)."""

_FIELDS = ("EI", "GJ", "length", "curvature", "twist", "hold", "arm", "modulus")


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def _frame(g, p, q, t):
    """m1, m2 of an edge p→q of tangent t from its frame particle g; the offsets along t
    and across it (what the hold term pins)."""
    d = _sub(g, _scale(_add(p, q), 0.5))
    along = dot(d, t)
    across = _sub(d, _scale(t, along))
    r = sqrt(dot(across, across))
    m1 = _scale(across, 1.0 / r)
    return m1, cross(t, m1), along, r


def rod_measures(points: list) -> dict[str, Any]:
    """The curvatures, twist and frame-particle offsets of elements (a, b, c, g_a, g_b)
    given as five 3-vectors of components (arrays (m,) or jets).

    Returns a dict: ``curvature`` (κ1⁰, κ2⁰, κ1¹, κ2¹), ``twist`` τ, ``along`` and
    ``across`` (each frame particle's offset along its edge and its distance from it).
    """
    a, b, c, ga, gb = points
    e0, e1 = _sub(b, a), _sub(c, b)
    t0 = _scale(e0, 1.0 / sqrt(dot(e0, e0)))
    t1 = _scale(e1, 1.0 / sqrt(dot(e1, e1)))
    m1a, m2a, along_a, across_a = _frame(ga, a, b, t0)
    m1b, m2b, along_b, across_b = _frame(gb, b, c, t1)
    chi = 1.0 + dot(t0, t1)
    beta = cross(t0, t1)
    kb = _scale(beta, 2.0 / chi)
    curvature = (dot(kb, m1a), dot(kb, m2a), dot(kb, m1b), dot(kb, m2b))
    # parallel transport of m1a from edge a to edge b: the rotation taking t0 to t1
    u = _add(_add(_scale(m1a, dot(t0, t1)), cross(beta, m1a)), _scale(beta, dot(beta, m1a) / chi))
    twist = atan2(dot(cross(u, m1b), t1), dot(u, m1b))
    return {
        "curvature": curvature,
        "twist": twist,
        "along": (along_a, along_b),
        "across": (across_a, across_b),
    }


class Rods:
    """Rod elements: one per interior vertex of each rod (an :class:`ElementSet`).

    Parameters
    ----------
    particles : (m, 5) int
        Each element's (x_{i-1}, x_i, x_{i+1}, g_{i-1}, g_i).
    EI : (m, 2) float
        Bending stiffness about m1 and about m2 (>= 0).
    GJ : (m,) float
        Torsional stiffness (>= 0).
    length : (m,) float
        The vertex's rest Voronoi length ℓ (> 0).
    curvature : (m, 4) float
        Rest curvatures κ̄1, κ̄2 in the frame of edge i-1, then of edge i.
    twist : (m,) float
        Rest twist τ̄ (radians).
    hold : (m, 2) float
        Stiffness holding g_{i-1}, g_i at their arms (0 where another element holds it).
    arm : (m, 2) float
        The frame particles' distances from their edges' midpoints (> 0).
    modulus : (m, 2) float, optional
        Elastic section moduli I1 / c1, I2 / c2 for the extreme-fibre stress (NaN: none).
    """

    kind = "rod"
    reports = "moment"  # what member_forces gives (the command line's summary)
    file_block = "rods"
    arity = 5
    convex = False
    index = None

    def __init__(
        self,
        particles: Any,
        EI: Any,
        GJ: Any,
        length: Any,
        curvature: Any = None,
        twist: Any = None,
        hold: Any = None,
        arm: Any = None,
        modulus: Any = None,
    ) -> None:
        self.particles = np.asarray(particles, np.int64).reshape(-1, 5)
        m = len(self.particles)

        def column(value: Any, shape: tuple, default: float) -> np.ndarray:
            if value is None:
                return np.full(shape, default)
            return np.broadcast_to(np.asarray(value, float), shape).copy()

        self.EI = column(EI, (m, 2), 0.0)
        self.GJ = column(GJ, (m,), 0.0)
        self.length = column(length, (m,), 1.0)
        self.curvature = column(curvature, (m, 4), 0.0)
        self.twist = column(twist, (m,), 0.0)
        self.hold = column(hold, (m, 2), 0.0)
        self.arm = column(arm, (m, 2), 1.0)
        self.modulus = column(modulus, (m, 2), np.nan)
        for name, values, low in (
            ("EI", self.EI, 0.0),
            ("GJ", self.GJ, 0.0),
            ("hold", self.hold, 0.0),
        ):
            _check(values, name, lambda v, low=low: v >= low, ">= 0")
        _check(self.length, "length", lambda v: v > 0, "> 0")
        _check(self.arm, "arm", lambda v: v > 0, "> 0")
        _check(self.curvature, "curvature", lambda v: np.abs(v) < np.inf, "finite")
        _check(self.twist, "twist", lambda v: np.abs(v) < np.pi, "in (-pi, pi)")

    def __len__(self) -> int:
        return len(self.particles)

    def __repr__(self) -> str:
        return f"<Rods: {len(self)} rod elements>"

    @classmethod
    def concatenate(cls, *sets: Rods) -> Rods:
        """The elements of several rod sets as one set, in turn."""
        return cls(
            np.concatenate([s.particles for s in sets]),
            **{f: np.concatenate([getattr(s, f) for s in sets]) for f in _FIELDS},
        )

    def _energies(self, x: np.ndarray, order: int):
        """Each element's energy as a jet of ``order`` (0: plain values)."""
        points = variables(np.asarray(x, float)[self.particles], order)
        got = rod_measures(points)
        quarter = 0.25 / self.length
        total = 0.0
        for j in range(4):
            d = got["curvature"][j] - self.curvature[:, j]
            total = total + d * d * (self.EI[:, j % 2] * quarter)
        d = got["twist"] - self.twist
        total = total + d * d * (0.5 * self.GJ / self.length)
        for slot in range(2):
            along = got["along"][slot]
            off = got["across"][slot] - self.arm[:, slot]
            total = total + (along * along + off * off) * (0.5 * self.hold[:, slot])
        return total

    def energy(self, x: np.ndarray) -> float:
        """The rods' bending, twisting and frame-holding energy at ``x``."""
        if not len(self):
            return 0.0
        return float(np.sum(self._energies(x, 0)))

    def forces(self, x: np.ndarray) -> np.ndarray:
        """Minus the energy gradient (n, 3)."""
        out = np.zeros((len(x), 3))
        if len(self):
            g = self._energies(x, 1).g.reshape(len(self), 5, 3)
            np.add.at(out, self.particles, -g)
        return out

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        """(m, 15, 15) exact Hessian blocks (``"pd"``: their positive semi-definite part)."""
        if not len(self):
            return np.zeros((0, 15, 15))
        h = self._energies(x, 2).h
        h = 0.5 * (h + h.transpose(0, 2, 1))
        return h if treatment == "exact" else psd_part(h)

    def moments(self, x: np.ndarray) -> np.ndarray:
        """(m, 3) bending moments about m1 and m2 and the torque at each element's vertex:
        EI (κ − κ̄) / ℓ averaged over the two edges' frames, and GJ (τ − τ̄) / ℓ."""
        got = rod_measures(variables(np.asarray(x, float)[self.particles], 0))
        k = np.stack(got["curvature"], axis=1) - self.curvature
        m1 = 0.5 * (k[:, 0] + k[:, 2]) * self.EI[:, 0] / self.length
        m2 = 0.5 * (k[:, 1] + k[:, 3]) * self.EI[:, 1] / self.length
        torque = (got["twist"] - self.twist) * self.GJ / self.length
        return np.stack([m1, m2, torque], axis=1)

    def stresses(self, x: np.ndarray) -> np.ndarray:
        """(m,) extreme-fibre bending stress |M1| / W1 + |M2| / W2 (NaN without moduli).

        Exact at the corner fibre of doubly symmetric rectangles and I-sections; an upper
        bound for a tube (whose extreme fibre sees √(M1² + M2²) / W)."""
        m = self.moments(x)
        return np.abs(m[:, 0]) / self.modulus[:, 0] + np.abs(m[:, 1]) / self.modulus[:, 1]

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        """(m,) what an element reports as its force: the magnitude of its bending moment."""
        m = self.moments(x)
        return np.hypot(m[:, 0], m[:, 1])

    def polylines(self, x: np.ndarray) -> list:
        """What the drawing exports write (:func:`funicular.elements.polylines`): each
        element from its vertex x_i to x_{i+1} (from x_{i-1} where no element draws that
        edge), so that every centreline edge is drawn once, with the vertex's moments
        ``M1``, ``M2``, its ``torque`` and ``stress`` (where the section gives one) as
        attributes; the frame particles are not drawn."""
        from .base import Polyline

        p = self.particles
        moments, stresses = self.moments(x), self.stresses(x)
        ahead = {(int(a), int(b)) for a, b in p[:, 1:3]}  # the edges drawn from a vertex
        lines = []
        for j in range(len(self)):
            starts = (int(p[j, 0]), int(p[j, 1])) not in ahead  # no element draws x_{i-1}–x_i
            path = p[j, :3] if starts else p[j, 1:3]
            report = [("M1", moments[j, 0]), ("M2", moments[j, 1]), ("torque", moments[j, 2])]
            if not np.isnan(stresses[j]):
                report.append(("stress", stresses[j]))
            force = float(np.hypot(moments[j, 0], moments[j, 1]))
            pairs = self.attributes(j) + [(k, float(v)) for k, v in report]
            lines.append(Polyline(self.kind, j, path, force, pairs))
        return lines

    def scaled(self, factor: float) -> Rods:
        """The rods with EI, GJ and the holds times ``factor``."""
        out = Rods(self.particles, **{f: getattr(self, f) for f in _FIELDS})
        out.EI, out.GJ, out.hold = self.EI * factor, self.GJ * factor, self.hold * factor
        return out

    def attributes(self, j: int) -> list[tuple[str, float]]:
        """What defines element ``j`` in a file."""
        pairs = [("EI1", self.EI[j, 0]), ("EI2", self.EI[j, 1]), ("GJ", self.GJ[j])]
        pairs += [("length", self.length[j]), ("twist", self.twist[j])]
        pairs += [(f"curvature{i}", self.curvature[j, i]) for i in range(4)]
        pairs += [("hold_a", self.hold[j, 0]), ("hold_b", self.hold[j, 1])]
        pairs += [("arm_a", self.arm[j, 0]), ("arm_b", self.arm[j, 1])]
        pairs += [(f"modulus{i + 1}", self.modulus[j, i]) for i in range(2)]
        return [(name, float(v)) for name, v in pairs if not np.isnan(v)]


def _check(values: np.ndarray, name: str, ok, words: str) -> None:
    bad = np.flatnonzero(~np.all(ok(values).reshape(len(values), -1), axis=1))
    if len(bad):
        j = int(bad[0])
        raise ModelError(
            f"rod element {j}: {name} must be {words}, got {np.asarray(values[j]).tolist()}"
        )


def _normal_for(tangent: np.ndarray) -> np.ndarray:
    """A direction not parallel to ``tangent``: +z, or +y for an edge close to vertical."""
    z = np.array([0.0, 0.0, 1.0])
    return z if abs(tangent @ z) < 0.9 * np.linalg.norm(tangent) else np.array([0.0, 1.0, 0.0])


def add_rod(
    builder,
    points: Sequence[Sequence[float]],
    *,
    EI: float | None = None,
    EI2: float | None = None,
    GJ: float | None = None,
    EA: float | None = None,
    section=None,
    normal: Sequence[float] | None = None,
    mass: float | Sequence[float] = 0.0,
    start: str = "free",
    end: str = "free",
    natural: bool = False,
    shared: dict[int, int] | None = None,
) -> Rods:
    """Add a rod along ``points`` to ``builder``: its particles, centreline springs, frame
    particles and supports; return its elements (add them with ``with_elements``).

    Parameters
    ----------
    builder : ModelBuilder
    points : (N + 1, 3) floats
        The centreline, at least 2 points (a rod of one edge has no element).
    EI, EI2, GJ, EA : float
        Stiffnesses: EI about m1, EI2 about m2 (default EI), torsion, axial. Or give
        ``section`` (:class:`~funicular.elements.sections.Section`) instead.
    normal : 3 floats, optional
        The direction m1 points to (its part across each edge); default +z, or +y along
        a steep first edge.
    mass : float or N + 1 floats
        Lumped mass of each centreline particle.
    start, end : str
        How the ends are held, one of :data:`ENDS`.
    natural : bool
        True: the drawn shape is the rest shape (rest curvature and twist from it);
        False: the rest shape is straight and untwisted.
    shared : dict of int to int, optional
        Points that are particles already in ``builder`` (another rod's, where two rods
        cross): point index to particle index. Such a point takes no mass here.

    Raises
    ------
    ModelError
        Fewer than two points, coincident or folded-back points, an unknown end, a
        stiffness given twice or missing.
    """
    x = np.asarray(points, float)
    if x.ndim != 2 or x.shape[1] != 3 or len(x) < 2 or not np.isfinite(x).all():
        raise ModelError(f"a rod needs at least 2 finite points (x, y, z), got shape {x.shape}")
    for name, value in (("start", start), ("end", end)):
        if value not in ENDS:
            raise ModelError(f"rod {name} must be one of {', '.join(ENDS)}, got {value!r}")
    if section is not None:
        if any(v is not None for v in (EI, EI2, GJ, EA)):
            raise ModelError("give a rod either a section or its stiffnesses, not both")
        EA, EI, EI2, GJ = section.EA, section.EI1, section.EI2, section.GJ
    if EI is None or GJ is None or EA is None:
        raise ModelError("a rod needs EI, GJ and EA (or a section)")
    EI2 = EI if EI2 is None else EI2
    edges = np.diff(x, axis=0)
    h = np.linalg.norm(edges, axis=1)
    if (h <= 0).any():
        raise ModelError(f"rod points {int(np.argmin(h))} and {int(np.argmin(h)) + 1} coincide")
    tangents = edges / h[:, None]
    if (np.einsum("ij,ij->i", tangents[1:], tangents[:-1]) <= -0.5).any():
        raise ModelError("a rod may not fold back on itself (a turn of more than 120°)")
    masses = np.broadcast_to(np.asarray(mass, float), (len(x),))
    shared = {} if shared is None else dict(shared)
    for i, particle in shared.items():
        if not (0 <= i < len(x)) or not (0 <= particle < builder.n_particles):
            raise ModelError(
                f"rod point {i} cannot share particle {particle}: the rod has {len(x)} "
                f"points and the builder {builder.n_particles} particles"
            )
    nodes = np.array(
        [
            shared[i] if i in shared else builder.add_particle(p, mass=float(w))
            for i, (p, w) in enumerate(zip(x, masses, strict=True))
        ]
    )
    where = dict(zip(nodes.tolist(), x, strict=True))  # each new particle's position
    for i in range(len(x) - 1):
        builder.add_spring(int(nodes[i]), int(nodes[i + 1]), EA=EA)
    up = _normal_for(tangents[0]) if normal is None else np.asarray(normal, float)
    arm = float(np.median(h))

    def ghost_at(p: np.ndarray, q: np.ndarray, fixed: bool = False) -> int:
        t = (q - p) / np.linalg.norm(q - p)
        across = up - (up @ t) * t
        if np.linalg.norm(across) < 1e-6:
            raise ModelError("a rod's normal is parallel to one of its edges")
        g = 0.5 * (p + q) + arm * across / np.linalg.norm(across)
        i = builder.add_particle(g, mass=0.0, fixed=fixed)
        where[i] = g
        return i

    ghosts = np.array([ghost_at(x[i], x[i + 1]) for i in range(len(x) - 1)])
    k_hold = max(EI, EI2, GJ) / (arm**2 * arm)
    rows: list[tuple] = []  # (particles, EI1, EI2, GJ, length, hold_a, hold_b)
    for i in range(1, len(x) - 1):
        hold_a = k_hold if i == 1 else 0.0  # g_{i-1} held by the element that sees it first
        rows.append(
            (
                (nodes[i - 1], nodes[i], nodes[i + 1], ghosts[i - 1], ghosts[i]),
                EI,
                EI2,
                GJ,
                0.5 * (h[i - 1] + h[i]),
                hold_a,
                k_hold,
            )
        )
    if len(x) == 2:  # one edge: no bending element; hold its frame particle alone
        rows.append(None)

    def phantom(at_start: bool) -> tuple:
        """A fixed edge beyond the end, with a fixed frame particle: what a fork or a
        clamp turns against."""
        i, j = (0, 1) if at_start else (len(x) - 1, len(x) - 2)
        beyond = x[i] + (x[i] - x[j])
        p = builder.add_particle(beyond, mass=0.0, fixed=True)
        where[p] = beyond
        g = ghost_at(beyond, x[i]) if at_start else ghost_at(x[i], beyond)
        builder.fix(g)
        phantoms.append((p, g, int(nodes[i]), int(nodes[j])))
        return p, g, 0.5 * h[0 if at_start else -1]

    extra: list[tuple] = []
    phantoms: list[tuple] = []
    for at_start, how in ((True, start), (False, end)):
        i = 0 if at_start else len(x) - 1
        if how in ("pinned", "fork", "clamped"):
            builder.fix(int(nodes[i]))
        if how in ("fork", "clamped"):
            p, g, ell = phantom(at_start)
            stiff = (EI, EI2) if how == "clamped" else (0.0, 0.0)
            hold_own = k_hold if len(x) == 2 else 0.0
            if at_start:
                tup = (p, nodes[0], nodes[1], g, ghosts[0])
                extra.append((tup, *stiff, GJ, ell, 0.0, hold_own))
            else:
                tup = (nodes[-2], nodes[-1], p, ghosts[-1], g)
                extra.append((tup, *stiff, GJ, ell, hold_own if not extra else 0.0, 0.0))
    rows = [r for r in rows if r is not None] + extra
    if not rows:
        raise ModelError("a rod of one edge needs a fork or clamped end to hold its frame")
    particles = np.array([r[0] for r in rows], np.int64)
    out = Rods(
        particles,
        EI=[[r[1], r[2]] for r in rows],
        GJ=[r[3] for r in rows],
        length=[r[4] for r in rows],
        hold=[[r[5], r[6]] for r in rows],
        arm=arm,
        modulus=None if section is None else [section.W1, section.W2],
    )
    rest = np.array([where[i] for i in particles.ravel()]).reshape(-1, 5, 3)
    got = rod_measures(variables(rest, 0))
    if natural:
        out.curvature = np.stack(got["curvature"], axis=1)
        out.twist = np.asarray(got["twist"], float)
    out.nodes, out.ghosts, out.phantoms, out.normal = nodes, ghosts, phantoms, up
    out.rest = where  # the particles' drawn positions, by index
    return out


def place_rod(model, rod: Rods, centreline: Any, normal: Any = None, tangents: Any = None):
    """``model`` with ``rod`` (made by :func:`add_rod`) drawn along ``centreline``: its
    particles there, each frame particle at its arm from its edge's midpoint towards
    ``normal`` (default the rod's), the fixed edge beyond a fork or clamped end along
    ``tangents`` (the rod's direction at its start and at its end; default continuing
    the end edges: what a clamp then holds). The
    rest shape stays as it was: a start far from it, or the form of supports moved. The
    element sets ``model`` carries stay with it."""
    x = np.asarray(centreline, float)
    if x.shape != (len(rod.nodes), 3) or not np.isfinite(x).all():
        raise ModelError(
            f"a rod of {len(rod.nodes)} particles needs {len(rod.nodes)} points (x, y, z), "
            f"got shape {x.shape}"
        )
    up = rod.normal if normal is None else np.asarray(normal, float)
    arm = float(rod.arm[0, 0])
    positions = np.array(model.positions, float)
    positions[rod.nodes] = x

    def ghost(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        t = (q - p) / np.linalg.norm(q - p)
        across = up - (up @ t) * t
        return 0.5 * (p + q) + arm * across / np.linalg.norm(across)

    for i, g in enumerate(rod.ghosts):
        positions[g] = ghost(x[i], x[i + 1])
    for p, g, end, inner in rod.phantoms:
        at_start = end == rod.nodes[0]
        beyond = 2 * positions[end] - positions[inner]
        if tangents is not None:
            t = np.asarray(tangents[0 if at_start else 1], float)
            step = np.linalg.norm(positions[end] - positions[inner]) / np.linalg.norm(t)
            beyond = positions[end] + (-step if at_start else step) * t
        positions[p] = beyond
        positions[g] = ghost(beyond, positions[end]) if at_start else ghost(positions[end], beyond)
    return model.replace(positions=positions)  # it carries the rods and joints


def buckling_mode(model, positions: np.ndarray) -> tuple[float, np.ndarray]:
    """The lowest eigenvalue of the exact Hessian of ``model``'s energy at ``positions``
    over its free coordinates, and its eigenvector as displacements (n, 3) (zero on
    fixed axes), scaled to a largest component of 1. Negative: the form is unstable and
    buckles along the vector."""
    from ..solvers._newton import Problem
    from ..structure import structure_of

    problem = Problem(model, structure_of(model))
    x = np.asarray(positions, float)
    cache = problem.evaluate(x)[2]
    h = problem.structure.matrix(problem.hessian(cache, "exact")).toarray()
    values, vectors = np.linalg.eigh(0.5 * (h + h.T))
    mode = np.zeros(x.size)
    mode[problem.free] = vectors[:, 0]
    mode /= mode[np.argmax(np.abs(mode))]
    return float(values[0]), mode.reshape(x.shape)


# ------------------------------------------------------------------ the model file
_ENTRY = {"EI": 2, "GJ": 1, "length": 1, "curvature": 4, "twist": 1, "hold": 2, "arm": 2}
_OPTIONAL = {"curvature", "twist", "hold", "arm"}


def _numbers_of(entry: dict, key: str, size: int, what: str) -> Any:
    from .._validate import number

    value = entry[key]
    if size == 1:
        return number(value, f"{what}: {key!r}")
    if not isinstance(value, list) or len(value) != size:
        raise ModelError(f"{what}: {key!r} must be {size} finite numbers, got {value!r}"[:200])
    return [number(v, f"{what}: {key!r}") for v in value]


def _particles_of(entry: dict, size: int, what: str) -> list[int]:
    from .._validate import index

    value = entry.get("particles")
    if not isinstance(value, list) or len(value) != size:
        raise ModelError(f"{what}: 'particles' must be {size} particle indices"[:200])
    return [index(v, f"{what}: particle") for v in value]


def rods_from_entries(entries: Any) -> Rods:
    """The ``rods`` block of a model file as a set: one object per element with its
    ``particles`` (5), ``EI`` (2), ``GJ``, ``length`` and optionally ``curvature`` (4),
    ``twist``, ``hold`` (2), ``arm`` (2), ``modulus`` (2).

    Raises
    ------
    ModelError
        Naming the entry: not an object, a missing or bad value.
    """
    if not isinstance(entries, list):
        raise ModelError(f"'rods' must be a list, got {type(entries).__name__}")
    columns: dict[str, list] = {"particles": [], "modulus": [], **{k: [] for k in _ENTRY}}
    for j, entry in enumerate(entries):
        what = f"rod element {j}"
        if not isinstance(entry, dict):
            raise ModelError(f"{what}: must be an object, got {type(entry).__name__}")
        unknown = sorted(set(entry) - {"particles", "modulus", *_ENTRY})
        if unknown:
            raise ModelError(f"{what}: unknown attribute {unknown[0]!r}"[:200])
        columns["particles"].append(_particles_of(entry, 5, what))
        for key, size in _ENTRY.items():
            if key not in entry:
                if key in _OPTIONAL:
                    columns[key].append(None)
                    continue
                raise ModelError(f"{what}: {key!r} is missing")
            columns[key].append(_numbers_of(entry, key, size, what))
        modulus = entry.get("modulus")
        columns["modulus"].append(
            [np.nan, np.nan] if modulus is None else _numbers_of(entry, "modulus", 2, what)
        )
    defaults = {"curvature": [0.0] * 4, "twist": 0.0, "hold": [0.0, 0.0], "arm": [1.0, 1.0]}
    values = {
        k: [defaults[k] if v is None else v for v in columns[k]] for k in (*_ENTRY, "modulus")
    }
    m = len(entries)
    shaped = {}
    for k, v in values.items():
        size = _ENTRY.get(k, 2)
        shaped[k] = np.array(v, float).reshape((m, size) if size > 1 else (m,))
    return Rods(np.array(columns["particles"], np.int64).reshape(m, 5), **shaped)


def rods_entries(rods: Rods) -> list[dict[str, Any]]:
    """``rods`` as the model file's ``rods`` block (:func:`rods_from_entries` reads it)."""
    out = []
    for j in range(len(rods)):
        entry: dict[str, Any] = {
            "particles": rods.particles[j].tolist(),
            "EI": rods.EI[j].tolist(),
            "GJ": float(rods.GJ[j]),
            "length": float(rods.length[j]),
            "curvature": rods.curvature[j].tolist(),
            "twist": float(rods.twist[j]),
            "hold": rods.hold[j].tolist(),
            "arm": rods.arm[j].tolist(),
        }
        if not np.isnan(rods.modulus[j]).any():
            entry["modulus"] = rods.modulus[j].tolist()
        out.append(entry)
    return out
